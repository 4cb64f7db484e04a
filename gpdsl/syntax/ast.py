"""The typed AST of gpdsl programs.

Two halves, as in the seed chapter:

* **Expression trees** (:class:`Expr` and its subclasses): the genotype of a tree
  controller. Nodes are immutable, know their :class:`Type` and their children,
  and compare and hash structurally. Every pass over them (equality, hashing,
  ``repr``, :func:`walk`, :func:`fold`) uses an explicit stack, so trees tens of
  thousands of levels deep work. A *path* (a tuple of child indices) addresses
  any node, and so any edge: the GA operators cut and graft along paths.
* **Declarations** (:class:`Creature`, :class:`Controller`, :class:`Sequence`,
  defined in :mod:`gpdsl.syntax.decls` and re-exported here): shallow frozen
  dataclasses. A :class:`Sequence` is its list of integer
  op-codes, numbered as in the chapter's Figure 6.1 (see :class:`OpTable`).

Source positions and comments never take part in equality or hashing.

Canonical constants: a negative number is one :class:`Num` with a negative
value (``-1.5`` parses to ``Num(-1.5)``, not to a negation of ``1.5``); a negation
of a literal is written ``-(1.5)``. Constants are always finite.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import Any, TypeVar

from gpdsl.errors import Pos

__all__ = [
    "Type", "Expr", "Num", "Bool", "Sensor", "Ref", "Unary", "Binary", "If",
    "UNARY_NUM_OPS", "UNARY_BOOL_OPS", "ARITH_OPS", "COMPARE_OPS", "LOGIC_OPS",
    "BINARY_FAMILIES", "SENSORS", "SENSOR_TYPES", "SENSOR_ARGS", "CLOCK",
    # re-exported from gpdsl.syntax.decls:
    "Point", "Bone", "Joint", "Spring", "Claw", "AngularSpring", "Motor", "Setting",
    "Part", "NamedPart", "ActivePart", "Creature", "Assign", "Let", "Controller",
    "Sequence", "OpTable", "Command", "Module", "Decl", "SETTINGS", "STATES",
    "walk", "fold", "get", "replace", "size", "depth", "dump", "Path", "refs",
    "substitute", "needed_lets",
]

Path = tuple[int, ...]


class Type(enum.Enum):
    """The two types of the expression language."""

    NUM = "Num"
    BOOL = "Bool"

    def __repr__(self) -> str:
        return f"Type.{self.name}"


# --- operator families (the seed's Figure 6.2) -------------------------------

UNARY_NUM_OPS: tuple[str, ...] = ("-", "sin", "cos", "sqrt", "log", "exp")
UNARY_BOOL_OPS: tuple[str, ...] = ("not",)
ARITH_OPS: tuple[str, ...] = ("+", "-", "*", "/", "**")
COMPARE_OPS: tuple[str, ...] = (">", ">=", "<", "<=")
LOGIC_OPS: tuple[str, ...] = ("and", "or", "xor")
#: Mutation changes a binary operator only within its family.
BINARY_FAMILIES: tuple[tuple[str, ...], ...] = (ARITH_OPS, COMPARE_OPS, LOGIC_OPS)

_UNARY_SIG: dict[str, tuple[Type, Type]] = {
    **{op: (Type.NUM, Type.NUM) for op in UNARY_NUM_OPS},
    "not": (Type.BOOL, Type.BOOL),
}
#: op -> (operand type, result type)
_BINARY_SIG: dict[str, tuple[Type, Type]] = {
    **{op: (Type.NUM, Type.NUM) for op in ARITH_OPS},
    **{op: (Type.NUM, Type.BOOL) for op in COMPARE_OPS},
    **{op: (Type.BOOL, Type.BOOL) for op in LOGIC_OPS},
}

# --- sensors (the seed's Figure 6.3) ------------------------------------------

#: ``time`` is the clock, gpdsl's terminal beyond the chapter: the seconds since
#: the evaluation started, written bare (``sin(time * 6.0)``), a sensor of no part.
SENSORS: tuple[str, ...] = ("contact", "angle", "elevation", "azimuth", "time")
SENSOR_TYPES: dict[str, Type] = {
    "contact": Type.BOOL,
    "angle": Type.NUM,
    "elevation": Type.NUM,
    "azimuth": Type.NUM,
    "time": Type.NUM,
}
#: The clock's sensor kind (see :data:`SENSORS`).
CLOCK = "time"
#: The kind of part each argument of a sensor names.
SENSOR_ARGS: dict[str, tuple[str, ...]] = {
    "contact": ("bone",),
    "angle": ("joint",),
    "elevation": ("bone",),
    "azimuth": ("bone", "bone"),
    "time": (),
}


class Expr:
    """Base of all expression-tree nodes.

    Subclasses are frozen slotted dataclasses. ``children`` lists the subtrees
    in a fixed order (the order of path indices); :meth:`with_children` rebuilds
    the node around new subtrees.
    """

    __slots__ = ()
    _hash: int | None
    pos: Pos | None

    @property
    def type(self) -> Type:  # pragma: no cover - every concrete node defines it
        raise TypeError(f"{type(self).__name__} is an abstract expression node")

    @property
    def children(self) -> tuple[Expr, ...]:
        return ()

    def with_children(self, children: tuple[Expr, ...]) -> Expr:
        assert not children
        return self

    def _label(self) -> tuple[Any, ...]:
        """Everything but the children that equality looks at."""
        # pragma: no cover - every concrete node defines it
        raise TypeError(f"{type(self).__name__} is an abstract expression node")

    # Structural equality and hashing, iterative so deep trees work.
    def __eq__(self, other: object) -> bool:
        if self is other:
            return True
        if not isinstance(other, Expr):
            return NotImplemented
        stack: list[tuple[Expr, Expr]] = [(self, other)]
        while stack:
            a, b = stack.pop()
            if a is b:
                continue
            if type(a) is not type(b):
                return False
            ha, hb = a._hash, b._hash
            if ha is not None and hb is not None and ha != hb:
                return False
            if a._label() != b._label():
                return False
            stack.extend(zip(a.children, b.children))
        return True

    def __ne__(self, other: object) -> bool:
        eq = self.__eq__(other)
        return eq if eq is NotImplemented else not eq

    def __hash__(self) -> int:
        h = self._hash
        if h is not None:
            return h
        # Post-order over the nodes whose hash is not cached yet.
        stack: list[tuple[Expr, bool]] = [(self, False)]
        while stack:
            node, ready = stack.pop()
            if node._hash is not None:
                continue
            kids = node.children
            if ready or not kids:
                value = hash((node._label(), *(k._hash for k in kids)))
                object.__setattr__(node, "_hash", value)
            else:
                stack.append((node, True))
                stack.extend((k, False) for k in kids if k._hash is None)
        assert self._hash is not None
        return self._hash

    def __repr__(self) -> str:
        return dump(self)


def _num_label(value: float) -> tuple[str, float, float]:
    # copysign tells -0.0 from 0.0, which == does not.
    return ("Num", value, math.copysign(1.0, value))


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Num(Expr):
    """A number constant (always finite)."""

    value: float
    pos: Pos | None = field(default=None, compare=False)
    _hash: int | None = field(default=None, init=False, compare=False)

    @property
    def type(self) -> Type:
        return Type.NUM

    def _label(self) -> tuple[Any, ...]:
        return _num_label(self.value)


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Bool(Expr):
    """``true`` or ``false``."""

    value: bool
    pos: Pos | None = field(default=None, compare=False)
    _hash: int | None = field(default=None, init=False, compare=False)

    @property
    def type(self) -> Type:
        return Type.BOOL

    def _label(self) -> tuple[Any, ...]:
        return ("Bool", self.value)


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Sensor(Expr):
    """A variable terminal: ``contact(bone)``, ``angle(joint)``, ``elevation(bone)``,
    ``azimuth(bone, bone)``, or the clock ``time`` (no part: ``args`` is empty).
    ``args`` are part names, resolved by the checker."""

    kind: str
    args: tuple[str, ...]
    pos: Pos | None = field(default=None, compare=False)
    _hash: int | None = field(default=None, init=False, compare=False)

    @property
    def type(self) -> Type:
        return SENSOR_TYPES[self.kind]

    def _label(self) -> tuple[Any, ...]:
        return ("Sensor", self.kind, self.args)


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Ref(Expr):
    """A reference to a shared subexpression, ``let name = ...``, of the same
    controller. A leaf: its value is the let's, computed once per control tick.
    It carries the let's type so that every pass typing a tree (the printer's
    layout, the GA's typed cuts) needs no table of lets; the parser sets it
    from the let, and the checker verifies it."""

    name: str
    type: Type  # a field here, where the other nodes compute it
    pos: Pos | None = field(default=None, compare=False)
    _hash: int | None = field(default=None, init=False, compare=False)

    def _label(self) -> tuple[Any, ...]:
        return ("Ref", self.name, self.type)


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Unary(Expr):
    """``not x``, ``-x`` or a math function ``sin cos sqrt log exp``."""

    op: str
    operand: Expr
    pos: Pos | None = field(default=None, compare=False)
    _hash: int | None = field(default=None, init=False, compare=False)

    @property
    def type(self) -> Type:
        return _UNARY_SIG[self.op][1]

    @property
    def operand_type(self) -> Type:
        return _UNARY_SIG[self.op][0]

    @property
    def children(self) -> tuple[Expr, ...]:
        return (self.operand,)

    def with_children(self, children: tuple[Expr, ...]) -> Expr:
        (operand,) = children
        return Unary(self.op, operand, self.pos)

    def _label(self) -> tuple[Any, ...]:
        return ("Unary", self.op)


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Binary(Expr):
    """A comparator, a logical operator or a math operator with two operands."""

    op: str
    left: Expr
    right: Expr
    pos: Pos | None = field(default=None, compare=False)
    _hash: int | None = field(default=None, init=False, compare=False)

    @property
    def type(self) -> Type:
        return _BINARY_SIG[self.op][1]

    @property
    def operand_type(self) -> Type:
        return _BINARY_SIG[self.op][0]

    @property
    def family(self) -> tuple[str, ...]:
        for fam in BINARY_FAMILIES:
            if self.op in fam:
                return fam
        raise KeyError(self.op)  # pragma: no cover - constructor ops are known

    @property
    def children(self) -> tuple[Expr, ...]:
        return (self.left, self.right)

    def with_children(self, children: tuple[Expr, ...]) -> Expr:
        left, right = children
        return Binary(self.op, left, right, self.pos)

    def _label(self) -> tuple[Any, ...]:
        return ("Binary", self.op)


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class If(Expr):
    """``if cond then a else b``: Boolean-if when the branches are Bool,
    arithmetic-if when they are Num. Only the taken branch is evaluated."""

    cond: Expr
    then: Expr
    orelse: Expr
    pos: Pos | None = field(default=None, compare=False)
    _hash: int | None = field(default=None, init=False, compare=False)

    @property
    def type(self) -> Type:
        node: Expr = self.then
        while isinstance(node, If):  # a loop, not recursion: if-chains can be deep
            node = node.then
        return node.type

    @property
    def children(self) -> tuple[Expr, ...]:
        return (self.cond, self.then, self.orelse)

    def with_children(self, children: tuple[Expr, ...]) -> Expr:
        cond, then, orelse = children
        return If(cond, then, orelse, self.pos)

    def _label(self) -> tuple[Any, ...]:
        return ("If",)


# --- passes over trees ----------------------------------------------------------

T = TypeVar("T")


def walk(tree: Expr) -> Iterator[tuple[Path, Expr]]:
    """Every ``(path, node)`` of ``tree`` in pre-order (root first, path ``()``)."""
    stack: list[tuple[Path, Expr]] = [((), tree)]
    while stack:
        path, node = stack.pop()
        yield path, node
        kids = node.children
        for i in range(len(kids) - 1, -1, -1):
            stack.append(((*path, i), kids[i]))


def fold(tree: Expr, fn: Callable[[Expr, list[T]], T]) -> T:
    """Bottom-up fold: ``fn(node, [results of its children])``, without recursion."""
    results: list[T] = []
    stack: list[tuple[Expr, bool]] = [(tree, False)]
    while stack:
        node, ready = stack.pop()
        kids = node.children
        if ready or not kids:
            n = len(kids)
            if n:
                args = results[-n:]
                del results[-n:]
            else:
                args = []
            results.append(fn(node, args))
        else:
            stack.append((node, True))
            for k in reversed(kids):
                stack.append((k, False))
    return results[0]


def get(tree: Expr, path: Path) -> Expr:
    """The subtree at ``path``."""
    node = tree
    for i in path:
        node = node.children[i]
    return node


def replace(tree: Expr, path: Path, new: Expr) -> Expr:
    """A copy of ``tree`` with the subtree at ``path`` replaced by ``new``.

    Only the nodes along the path are rebuilt; the rest is shared.
    """
    spine = [tree]
    for i in path:
        spine.append(spine[-1].children[i])
    node = new
    for parent, i in zip(reversed(spine[:-1]), reversed(path)):
        kids = list(parent.children)
        kids[i] = node
        node = parent.with_children(tuple(kids))
    return node


def size(tree: Expr) -> int:
    """Number of nodes."""
    count = 0
    stack = [tree]
    while stack:
        node = stack.pop()
        count += 1
        stack.extend(node.children)
    return count


def depth(tree: Expr) -> int:
    """Length of the longest root-to-leaf path, counted in nodes (a leaf has depth 1)."""
    best = 0
    stack: list[tuple[Expr, int]] = [(tree, 1)]
    while stack:
        node, d = stack.pop()
        if d > best:
            best = d
        for k in node.children:
            stack.append((k, d + 1))
    return best


def refs(tree: Expr) -> Iterator[Ref]:
    """Every :class:`Ref` of ``tree``, in pre-order."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, Ref):
            yield node
        else:
            stack.extend(reversed(node.children))


def substitute(tree: Expr, env: dict[str, Expr]) -> Expr:
    """``tree`` with every :class:`Ref` named in ``env`` replaced by its value
    there (the let's body, usually). Only the nodes above a replaced reference
    are rebuilt; a tree with nothing to replace comes back as it is."""
    if not env:
        return tree

    def step(node: Expr, kids: list[Expr]) -> Expr:
        if isinstance(node, Ref):
            return env.get(node.name, node)
        if any(k is not c for k, c in zip(kids, node.children)):
            return node.with_children(tuple(kids))
        return node

    return fold(tree, step)


def needed_lets(lets: tuple[Let, ...] | list[Let], trees: Iterable[Expr]
                ) -> tuple[Let, ...]:
    """The lets that ``trees`` need, directly or through other lets, in order."""
    need = {r.name for tree in trees for r in refs(tree)}
    keep = []
    for lt in reversed(lets):
        if lt.name in need:
            keep.append(lt)
            need.discard(lt.name)  # an earlier let of the same name is shadowed
            need.update(r.name for r in refs(lt.expr))
    return tuple(reversed(keep))


def _dump_leaf(node: Expr) -> str:
    if isinstance(node, Num):
        return f"Num({node.value!r})"
    if isinstance(node, Bool):
        return f"Bool({node.value!r})"
    if isinstance(node, Sensor):
        return f"Sensor({node.kind!r}, {node.args!r})"
    if isinstance(node, Ref):
        return f"Ref({node.name!r}, {node.type!r})"
    return type(node).__name__ + "()"


def dump(tree: Expr) -> str:
    """An unambiguous constructor-style string of ``tree`` (``repr`` of floats, so
    ``-0.0`` and ``0.0`` differ). Iterative."""

    def step(node: Expr, kids: list[str]) -> str:
        if isinstance(node, Unary):
            return f"Unary({node.op!r}, {kids[0]})"
        if isinstance(node, Binary):
            return f"Binary({node.op!r}, {kids[0]}, {kids[1]})"
        if isinstance(node, If):
            return f"If({kids[0]}, {kids[1]}, {kids[2]})"
        return _dump_leaf(node)

    return fold(tree, step)


# Declarations live in their own module; they are part of the AST's public face.
from gpdsl.syntax.decls import (  # noqa: E402
    SETTINGS, STATES, ActivePart, AngularSpring, Assign, Bone, Claw, Command, Controller,
    Creature, Decl, Joint, Let, Module, Motor, NamedPart, OpTable, Part, Point, Sequence,
    Setting, Spring,
)
