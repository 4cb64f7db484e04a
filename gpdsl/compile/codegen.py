"""Tree controllers to fast Python callables.

Controllers run hundreds of times per simulated second for every individual
of every generation, so this is the hot path. The generated function is
straight-line Python: one statement per operator node, results in a handful
of temporaries, the protected operators inlined (``a / b if b else 1.0``, an
overflow test after ``+ - * /``) and ``if`` compiled to a real ``if``
statement, so only the taken branch runs.

Why not one big expression, as DEAP's ``gp.compile`` does? Python's parser
refuses expressions nested ~200 deep, and trees here can be 10,000 deep.
Straight-line code has no nesting except at ``if``; where ``if`` blocks would
nest deeper than :data:`MAX_BLOCK_DEPTH`, the branches move into helper
functions, so any depth compiles. Temporaries are allocated in Sethi-Ullman
order (bigger subtree first), so a controller needs O(log n) of them.

Safety: the generated text is built from the AST alone. It contains only
identifiers the generator makes up (``v``, ``s3``, ``t0``, ``_h2``, ``_sin``),
fixed operator templates, ``True``/``False`` and ``repr`` of floats checked to
be finite. Sensors are passed by position; no part name, sensor kind or
operator string from a source file is ever pasted into code, and the code runs
with empty ``__builtins__``.

The results agree bitwise with :func:`gpdsl.compile.interpret.interpret`
(property-tested): what is inlined matches :mod:`gpdsl.semantics` exactly on
finite operands, which are the only ones an evaluation produces.
"""

from __future__ import annotations

import builtins
import math
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from gpdsl import semantics as S
from gpdsl.compile.interpret import SensorKey, sensor_key
from gpdsl.syntax import ast as A

__all__ = ["compile", "compile_trees", "CompiledController", "MAX_BLOCK_DEPTH",
           "clear_cache"]

#: Deepest nesting of generated ``if`` blocks before branches become helper
#: functions (CPython's tokenizer stops at 100 indentation levels).
MAX_BLOCK_DEPTH = 50
#: Compiled trees kept for reuse: GA offspring often repeat a parent's trees.
CACHE_SIZE = 2048

_M = repr(S.MAX)
_OVERFLOW = f"if {{0}} > {_M} or {{0}} < -{_M}: {{0}} = _clamp({{0}})"

# Templates: {0}, {1} are operands, always a temporary, a sensor variable or a
# literal, so using one twice costs nothing and has no side effects.
_UNARY: dict[str, str] = {
    "-": "-{0}",
    "sin": "_sin({0})",
    "cos": "_cos({0})",
    "sqrt": "_sqrt(_abs({0}))",
    "log": "(_log(_abs({0})) if {0} else 0.0)",
    "exp": f"(_exp({{0}}) if {{0}} < {S.EXP_SAFE!r} else _sem_exp({{0}}))",
    "not": "not {0}",
}
#: Binary templates; True when the result must be tested for overflow.
_BINARY: dict[str, tuple[str, bool]] = {
    "+": ("{0} + {1}", True),
    "-": ("{0} - {1}", True),
    "*": ("{0} * {1}", True),
    "/": ("({0} / {1} if {1} else 1.0)", True),
    "**": ("_pow({0}, {1})", False),
    ">": ("{0} > {1}", False),
    ">=": ("{0} >= {1}", False),
    "<": ("{0} < {1}", False),
    "<=": ("{0} <= {1}", False),
    "and": ("({0} and {1})", False),
    "or": ("({0} or {1})", False),
    "xor": ("({0} is not {1})", False),
}
_STATE = {
    A.Type.NUM: "(0 if {0} < -1.0 else 2 if {0} > 1.0 else 1)",
    A.Type.BOOL: "(0 if {0} else 1)",
}


def _clamp(r: float) -> float:
    # Only +-inf gets here: finite operands of + - * / never make NaN.
    return S.finite(r)


#: The only globals generated code sees.
_GLOBALS: dict[str, Any] = {
    "__builtins__": {},
    "_sin": math.sin, "_cos": math.cos, "_sqrt": math.sqrt, "_log": math.log,
    "_exp": math.exp, "_abs": builtins.abs, "_float": float, "_type": type,
    "_sem_exp": S.exp, "_pow": S.pow, "_num": S.num, "_clamp": _clamp,
}


def _literal(node: A.Expr) -> str:
    if isinstance(node, A.Bool):
        if type(node.value) is not bool:
            raise TypeError(f"Bool constant is not a bool: {node.value!r}")
        return "True" if node.value else "False"
    value = node.value  # type: ignore[attr-defined]
    if type(value) is not float or not math.isfinite(value):
        raise ValueError(f"Num constants must be finite floats, found {value!r}")
    text = repr(value)
    return f"({text})" if text.startswith("-") else text


def _needs(trees: Sequence[A.Expr]) -> dict[int, int]:
    """Temporaries each internal node needs (Sethi-Ullman), keyed by id()."""
    need: dict[int, int] = {}
    for tree in trees:
        stack: list[tuple[A.Expr, bool]] = [(tree, False)]
        while stack:
            node, ready = stack.pop()
            kids = node.children
            if not kids or id(node) in need:
                continue
            if not ready:
                stack.append((node, True))
                stack.extend((k, False) for k in kids)
                continue
            ks = [need.get(id(k), 0) for k in kids]
            if isinstance(node, A.Binary) and ks[0] and ks[1]:
                hi, lo = max(ks), min(ks)
                need[id(node)] = hi if hi > lo else hi + 1
            else:
                need[id(node)] = max(1, *ks)
    return need


class _Emitter:
    """Writes the functions of one controller; one instance per compilation."""

    def __init__(self, sensors: dict[SensorKey, int]) -> None:
        self.sensors = sensors
        self.params = ", ".join(f"s{i}" for i in range(len(sensors)))
        self.lines: list[str] = []
        self.helpers: list[tuple[str, A.Expr]] = []
        self.need: dict[int, int] = {}

    def operand(self, node: A.Expr, slot: int) -> str:
        if isinstance(node, A.Sensor):
            return f"s{self.sensors[sensor_key(node)]}"
        if not node.children:
            return _literal(node)
        return f"t{slot}"

    def helper(self, node: A.Expr) -> str:
        name = f"_h{len(self.helpers)}"
        self.helpers.append((name, node))
        return f"{name}({self.params})"

    def branch(self, node: A.Expr, slot: int) -> str:
        """A branch too deep to nest: a leaf inline, anything else a helper call."""
        return self.operand(node, slot) if not node.children else self.helper(node)

    def emit(self, root: A.Expr, slot: int, depth: int) -> None:
        """Append statements computing internal node ``root`` into ``t{slot}``."""
        out = self.lines
        need = self.need
        # A task is a node to expand (slot, block depth) or a line to write.
        todo: list[tuple[A.Expr | None, int, int, str]] = [(root, slot, depth, "")]
        while todo:
            node, k, d, text = todo.pop()
            pad = "    " * d
            if node is None:
                out.append(pad + text)
                continue
            target = f"t{k}"
            if isinstance(node, A.Unary):
                x = node.operand
                todo.append((None, k, d, f"{target} = " + _UNARY[node.op].format(
                    self.operand(x, k))))
                if x.children:
                    todo.append((x, k, d, ""))
            elif isinstance(node, A.Binary):
                template, checked = _BINARY[node.op]
                a, b = node.left, node.right
                ka = kb = k
                if a.children and b.children:
                    if need[id(b)] > need[id(a)]:
                        ka = k + 1
                    else:
                        kb = k + 1
                if checked:
                    todo.append((None, k, d, _OVERFLOW.format(target)))
                todo.append((None, k, d, f"{target} = " + template.format(
                    self.operand(a, ka), self.operand(b, kb))))
                # Stack: the child pushed last is computed first, into slot k.
                first, second = (b, a) if ka > kb else (a, b)
                if second.children:
                    todo.append((second, k + 1 if first.children else k, d, ""))
                if first.children:
                    todo.append((first, k, d, ""))
            elif isinstance(node, A.If):
                c, t, e = node.cond, node.then, node.orelse
                cond = self.operand(c, k)
                if not t.children and not e.children:
                    todo.append((None, k, d, f"{target} = {self.operand(t, k)} if {cond} "
                                 f"else {self.operand(e, k)}"))
                elif d + 1 >= MAX_BLOCK_DEPTH:
                    todo.append((None, k, d, f"{target} = {self.branch(t, k)} if {cond} "
                                 f"else {self.branch(e, k)}"))
                else:
                    # Pushed in reverse: "if c:", then-branch, "else:", else-branch.
                    for branch, head in ((e, "else:"), (t, f"if {cond}:")):
                        if branch.children:
                            todo.append((branch, k, d + 1, ""))
                        else:
                            todo.append((None, k, d + 1,
                                         f"{target} = {self.operand(branch, k)}"))
                        todo.append((None, k, d, head))
                if c.children:
                    todo.append((c, k, d, ""))
            else:
                raise TypeError(f"not an expression node: {type(node).__name__}")


def _sensor_order(trees: Sequence[A.Expr]) -> dict[SensorKey, int]:
    """Distinct sensors in order of first appearance (pre-order, tree by tree)."""
    found: dict[SensorKey, int] = {}
    for tree in trees:
        stack = [tree]
        while stack:
            node = stack.pop()
            if isinstance(node, A.Sensor):
                found.setdefault(sensor_key(node), len(found))
            else:
                stack.extend(reversed(node.children))
    return found


def generate(trees: Sequence[A.Expr], *, raw: bool = False) -> tuple[tuple[SensorKey, ...],
                                                                        tuple[bool, ...], str]:
    """Python source for ``trees``: ``(sensors, sensor_is_bool, text)``.

    The text defines ``_run(v)``, returning the actuator states (or with
    ``raw`` the root values) of the trees for sensor values ``v``.
    """
    order = _sensor_order(trees)
    sensors = tuple(order)
    is_bool = tuple(A.SENSOR_TYPES[key[0]] is A.Type.BOOL for key in sensors)
    em = _Emitter(order)
    em.need = _needs(trees)
    body = em.lines
    if sensors:
        body.append(f"    {em.params}, = v")
    for i, flag in enumerate(is_bool):
        body.append(f"    s{i} = True if s{i} else False" if flag else
                    f"    if _type(s{i}) is not _float or s{i} - s{i}: s{i} = _num(s{i})")
    results = []
    for i, tree in enumerate(trees):
        # Tree i computes into t{i} and up, so earlier roots t0..t{i-1} survive.
        if tree.children:
            em.emit(tree, i, 1)
        value = em.operand(tree, i)
        results.append(value if raw else _STATE[tree.type].format(value))
    body.append(f"    return ({', '.join(results)}{',' if len(results) == 1 else ''})")
    parts = ["def _run(v):", *body]
    done = 0
    while done < len(em.helpers):
        name, node = em.helpers[done]
        done += 1
        em.lines = [f"def {name}({em.params}):"]
        em.emit(node, 0, 1)
        em.lines.append("    return t0")
        parts += em.lines
    return sensors, is_bool, "\n".join(parts) + "\n"


def _build(trees: tuple[A.Expr, ...], raw: bool) -> tuple[tuple[SensorKey, ...],
                                                          Callable[..., tuple[Any, ...]], str]:
    key = (raw, trees)
    hit = _CACHE.get(key)
    if hit is not None:
        _CACHE.move_to_end(key)
        return hit
    sensors, _, text = generate(trees, raw=raw)
    namespace = dict(_GLOBALS)
    exec(builtins.compile(text, "<gpdsl controller>", "exec"), namespace)  # noqa: S102
    entry = (sensors, namespace["_run"], text)
    _CACHE[key] = entry
    if len(_CACHE) > CACHE_SIZE:
        _CACHE.popitem(last=False)
    return entry


_CACHE: OrderedDict[tuple[bool, tuple[A.Expr, ...]],
                    tuple[tuple[SensorKey, ...], Callable[..., tuple[Any, ...]], str]] = \
    OrderedDict()


def clear_cache() -> None:
    """Forget compiled trees (tests and benchmarks that time compilation use it)."""
    _CACHE.clear()


class CompiledController:
    """A controller as a Python callable: sensor values in, actuator states out.

    ``ctl(values)`` (or the faster ``ctl.states(values)``) takes the readings
    of :attr:`sensors`, in that order, and returns one state index per
    component of :attr:`components` (see :func:`gpdsl.semantics.actuator_state`).
    """

    __slots__ = ("sensors", "components", "states", "source", "trees", "_roots")

    def __init__(self, trees: tuple[A.Expr, ...], components: tuple[str, ...]) -> None:
        self.trees = trees
        self.components = components
        sensors, states, source = _build(trees, raw=False)
        #: The distinct sensors the controller reads, in a deterministic order.
        self.sensors: tuple[SensorKey, ...] = sensors
        #: The generated function itself: ``states(values) -> tuple[int, ...]``.
        self.states: Callable[[Sequence[float | bool]], tuple[int, ...]] = states
        #: The generated Python text (for inspection; never read back from disk).
        self.source: str = source
        self._roots: Callable[[Sequence[float | bool]], tuple[float | bool, ...]] | None = None

    def __call__(self, values: Sequence[float | bool]) -> tuple[int, ...]:
        return self.states(values)

    def roots(self, values: Sequence[float | bool]) -> tuple[float | bool, ...]:
        """The raw root value of every tree (finite floats and bools)."""
        if self._roots is None:
            self._roots = _build(self.trees, raw=True)[1]
        return self._roots(values)

    def from_state(self, state: Mapping[SensorKey, float | bool]) -> tuple[int, ...]:
        """Actuator states for a whole sensor state (a mapping by sensor key)."""
        return self.states([state[k] for k in self.sensors])

    def __repr__(self) -> str:
        return (f"CompiledController(components={self.components!r}, "
                f"sensors={self.sensors!r})")


def compile_trees(trees: Sequence[A.Expr], components: Sequence[str] | None = None
                  ) -> CompiledController:
    """Compile well-typed trees (no creature needed; no type check is done)."""
    trees = tuple(trees)
    names = tuple(components) if components is not None else tuple(
        f"tree{i}" for i in range(len(trees)))
    return CompiledController(trees, names)


def compile(controller: A.Controller, creature: A.Creature, *,  # noqa: A001
            check: bool = True) -> CompiledController:
    """Compile a tree controller for ``creature``.

    Type-checks it first (a :class:`~gpdsl.errors.DslTypeError` if it does not
    fit the creature) unless ``check=False``, for callers such as the GA whose
    trees are well-typed by construction.
    """
    if isinstance(controller, A.Sequence):
        raise TypeError("gpdsl.compile takes a tree controller; a sequence of commands "
                        "is played by the simulator directly")
    if check:
        from gpdsl.types import check_controller

        check_controller(controller, creature)
    names = tuple(p.name for p in creature.active)
    return CompiledController(tuple(controller.tree(n) for n in names), names)
