"""Shared by the compiler's tests: bitwise comparison, a test body, deep trees."""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Iterator, Mapping

from gpdsl.syntax import ast as A

CREATURE = """
creature probe {
  bone a (0, 10) -> (20, 10)
  bone b (20, 10) -> (40, 10)
  joint j a.end b.start
  spring s a.mid b.mid
  claw k a.end
}
"""

J, EA, EB = A.Sensor("angle", ("j",)), A.Sensor("elevation", ("a",)), A.Sensor("elevation", ("b",))
CA, CB = A.Sensor("contact", ("a",)), A.Sensor("contact", ("b",))

#: Sensor states with the readings a total semantics must survive.
STATES: list[dict[tuple[str, str], float | bool]] = [
    {("angle", "j"): j, ("elevation", "a"): ea, ("elevation", "b"): eb,
     ("contact", "a"): ca, ("contact", "b"): cb}
    for j, ea, eb, ca, cb in [
        (1.0, 2.0, -3.0, True, False), (math.nan, math.inf, -math.inf, False, True),
        (-1e308, 1e308, 0.5, True, True), (0.5, -0.0, 5e-324, False, False),
        (45.0, -90.0, 179.5, True, False),
    ]
]


def same(a: object, b: object) -> bool:
    """Equal as the same type and the same bits (so -0.0 differs from 0.0)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, float):
        return struct.pack("<d", a) == struct.pack("<d", b)  # type: ignore[arg-type]
    return a == b


def chain(step: Callable[[A.Expr, int], A.Expr], leaf: A.Expr, depth: int) -> A.Expr:
    """A tree ``depth`` nodes deep: ``step`` wraps the tree so far, ``depth - 1`` times."""
    node = leaf
    for i in range(depth - 1):
        node = step(node, i)
    return node


def deep_trees(depth: int) -> Iterator[tuple[str, A.Expr]]:
    """Num trees of many shapes, each at least ``depth`` nodes deep."""
    yield "unary", chain(lambda n, i: A.Unary(("sin", "-", "sqrt", "log", "cos", "exp")[i % 6],
                                              n), J, depth)
    yield "left-deep", chain(lambda n, i: A.Binary("+*-/"[i % 4], n, A.Num(1.5)), J, depth)
    yield "right-deep", chain(lambda n, i: A.Binary("+*-/"[i % 4], A.Binary("*", J, EA), n),
                              EB, depth)
    yield "if-then", chain(lambda n, i: A.If(CA if i % 2 else A.Unary("not", CB), n,
                                             A.Num(float(i))), J, depth)
    yield "if-else", chain(lambda n, i: A.If(A.Binary(">", J, A.Num(float(i % 7))),
                                             A.Binary("+", J, A.Num(1.0)), n), EA, depth)
    yield "if-cond", A.If(chain(lambda n, i: A.If(n, A.Binary("<", J, EA), CB), CA, depth),
                          J, EA)
    yield "not", A.If(chain(lambda n, i: A.Unary("not", n), CA, depth), J, EA)
    yield "overflowing", chain(lambda n, i: A.Binary("*", n, A.Num(2.0)), J, depth)
    yield "pow", chain(lambda n, i: A.Binary("**", n, A.Num(1.01)), EB, depth)
    yield "logic", A.If(chain(lambda n, i: A.Binary(("xor", "and", "or")[i % 3], n,
                                                    A.Binary(">", J, A.Num(float(i)))),
                              CA, depth), J, EA)


class CountingState(Mapping[tuple[str, str], object]):
    """A sensor state that records which readings were taken."""

    def __init__(self, values: Mapping[tuple[str, str], object]) -> None:
        self._data = dict(values)
        self.read: list[tuple[str, str]] = []

    def __getitem__(self, key: tuple[str, str]) -> object:
        self.read.append(key)
        return self._data[key]

    def __iter__(self) -> Iterator[tuple[str, str]]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)
