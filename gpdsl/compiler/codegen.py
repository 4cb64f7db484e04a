"""Tree controllers to fast Python callables.

Controllers run hundreds of times per simulated second for every individual
of every generation, so this is the hot path. The generated function is the
Python a careful person would write by hand: each shared subexpression (a
``let``) computed once into a local before the trees, each subtree one
expression where it can be (see :mod:`gpdsl.compiler.analysis` for where
overflow tests go and why skipping the others is exact), sensors read once,
and ``if`` compiled to Python's conditional expression or ``if`` statement, so
only the taken branch is evaluated.

Why not one big expression, as DEAP's ``gp.compile`` does? Python's parser
refuses expressions nested ~200 deep, and trees here can be 10,000 deep. An
expression deeper than :data:`~gpdsl.compiler.analysis.MAX_EXPR_DEPTH` is cut
into statements with temporaries (allocated in Sethi-Ullman order, so a
controller needs few); ``if`` statements nested deeper than
:data:`MAX_BLOCK_DEPTH` move their branches into helper functions. So any depth
compiles.

Safety: the generated text is built from the AST alone. It contains only
identifiers the generator makes up (``v``, ``s3``, ``t0``, ``l1``, ``_h2``,
``_sin``: a let is the local ``l{j}``, never its own name), fixed operator
templates, ``True``/``False`` and ``repr`` of floats checked to be finite. Sensors are passed by position; no part name, sensor kind or
operator string from a source file is ever pasted into code, and the code runs
with empty ``__builtins__``.
"""

from __future__ import annotations

import builtins
import functools
import itertools
import math
import threading
import types
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from gpdsl import semantics as S
from gpdsl.compiler.analysis import Info, analyse, guarded, template, usable, wrap
from gpdsl.compiler.interpret import SensorKey, sensor_key
from gpdsl.syntax import ast as A

__all__ = ["compile", "compile_trees", "generate", "CompiledController", "clear_cache",
           "MAX_BLOCK_DEPTH", "MAX_TABLE", "CACHE_SIZE"]

#: Deepest nesting of generated ``if`` blocks before branches become helper
#: functions (CPython's tokenizer stops at 100 indentation levels).
MAX_BLOCK_DEPTH = 50
#: The largest table of state tuples a controller picks its result from, so
#: that the hot path builds no tuple (3**5 * 2**4 = 3888 fits).
MAX_TABLE = 4096
#: Compiled trees kept for reuse: GA offspring often repeat a parent's trees.
CACHE_SIZE = 2048

_M = repr(S.MAX)
#: NaN and +-inf fail both comparisons, and comparing allocates nothing: the
#: cheapest finiteness test CPython has.
_FINITE = f"-{_M} <= {{0}} <= {_M}"


def _clamp(r: float) -> float:
    # Only +-inf gets here: finite operands of + - * / never make NaN.
    return S.finite(r)


#: The only globals generated code sees.
_GLOBALS: dict[str, Any] = {
    "__builtins__": {},
    "_sin": math.sin, "_cos": math.cos, "_sqrt": math.sqrt, "_log": math.log,
    "_exp": math.exp, "_abs": builtins.abs, "_sexp": S.exp, "_pow": S.pow_finite,
    "_add": S.add, "_sub": S.sub, "_mul": S.mul, "_div": S.div,
    "_num": S.num, "_clamp": _clamp,
}


def _states(types_: Sequence[A.Type], values: Sequence[str]) -> str:
    """The return expression mapping root values (atomic texts) to the tuple of
    actuator states (``semantics.actuator_state``): a constant tuple, picked
    from :func:`_table`, rather than a new tuple per call."""
    arities = [3 if t is A.Type.NUM else 2 for t in types_]
    if len(values) == 1:
        (v,) = values
        if arities[0] == 3:
            return f"(0,) if {v} < -1.0 else (2,) if {v} > 1.0 else (1,)"
        return f"(0,) if {v} else (1,)"
    if not values or math.prod(arities) > MAX_TABLE:
        items = [f"(0 if {v} < -1.0 else 2 if {v} > 1.0 else 1)" if a == 3 else
                 f"(0 if {v} else 1)" for a, v in zip(arities, values)]
        return f"({', '.join(items)}{',' if len(items) == 1 else ''})"
    terms = []
    stride = 1
    for a, v in reversed(list(zip(arities, values))):
        terms.append(f"(0 if {v} < -1.0 else {2 * stride} if {v} > 1.0 else {stride})"
                     if a == 3 else f"(0 if {v} else {stride})")
        stride *= a
    return f"_TAB[{' + '.join(reversed(terms))}]"


@functools.cache
def _table(arities: tuple[int, ...]) -> tuple[tuple[int, ...], ...]:
    """Every state tuple, in the order :func:`_states` indexes them."""
    return tuple(itertools.product(*(range(a) for a in arities)))


class _Emitter:
    """Writes the functions of one controller; one instance per compilation."""

    def __init__(self, sensors: dict[SensorKey, int], info: dict[int, Info]) -> None:
        self.sensor_params = [f"s{i}" for i in range(len(sensors))]
        self.params = ", ".join(self.sensor_params)
        #: how many let locals (l0, l1, ...) exist where code is being written:
        #: a helper takes those as parameters, and only those (the others are
        #: not assigned yet when a let's own body calls it)
        self.visible = 0
        self.info = info
        self.lines: list[str] = []
        self.helpers: list[tuple[str, A.Expr, int]] = []

    def helper_params(self, visible: int) -> str:
        return ", ".join([*self.sensor_params, *(f"l{j}" for j in range(visible))])

    def helper(self, node: A.Expr) -> str:
        name = f"_h{len(self.helpers)}"
        self.helpers.append((name, node, self.visible))
        return f"{name}({self.helper_params(self.visible)})"

    def emit(self, root: A.Expr, slot: int, depth: int) -> None:
        """Append statements computing ``root`` into ``t{slot}``, exactly."""
        out, info = self.lines, self.info
        # A task is a node to compute into t{k} at block depth d, or a line.
        todo: list[tuple[A.Expr | None, int, int, str]] = []

        def into(node: A.Expr, k: int, d: int) -> None:
            i = info[id(node)]
            if not i.inline:
                todo.append((node, k, d, ""))
                return
            if i.pending:  # pushed first, written second
                todo.append((None, k, d, f"if not {_FINITE.format(f't{k}')}: t{k} = {i.slow}"))
            todo.append((None, k, d, f"t{k} = {i.fast}"))

        into(root, slot, depth)
        while todo:
            node, k, d, text = todo.pop()
            if node is None:
                out.append("    " * d + text)
                continue
            while isinstance(node, A.If) and info[id(node.cond)].value is not None:
                node = node.then if info[id(node.cond)].value else node.orelse  # folded
            target = f"t{k}"
            kids = node.children
            ks = [info[id(c)] for c in kids]
            if isinstance(node, A.If):
                c, t, e = kids
                cond = ks[0].fast if ks[0].inline else target
                if d + 1 >= MAX_BLOCK_DEPTH:
                    then, orelse = (wrap(i) if i.inline and not i.pending else self.helper(n)
                                    for i, n in zip(ks[1:], (t, e)))
                    todo.append((None, k, d, f"{target} = {then} if {cond} else {orelse}"))
                else:
                    # Pushed in reverse: "if c:", then-branch, "else:", else-branch.
                    into(e, k, d + 1)
                    todo.append((None, k, d, "else:"))
                    into(t, k, d + 1)
                    todo.append((None, k, d, f"if {cond}:"))
                if not ks[0].inline:
                    into(c, k, d)
                continue
            fast, _, atomic = template(node)
            if info[id(node)].overflow:  # its operands are exact: only +-inf can come
                todo.append((None, k, d, f"if not {_FINITE.format(target)}: "
                             f"{target} = _clamp({target})"))
            # Children that go into temporaries: the neediest first, into t{k}.
            stored = [n for n, i in enumerate(ks) if not usable(i, n, atomic)]
            stored.sort(key=lambda n: -(ks[n].need or 1))
            slots = {n: k + rank for rank, n in enumerate(stored)}
            texts = [f"t{slots[n]}" if n in slots else wrap(i) for n, i in enumerate(ks)]
            todo.append((None, k, d, f"{target} = " + fast.format(*texts)))
            for n in reversed(stored):
                into(kids[n], slots[n], d)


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


def generate(trees: Sequence[A.Expr], *, raw: bool = False, lets: Sequence[A.Let] = ()
             ) -> tuple[tuple[SensorKey, ...], str]:
    """Python source for ``trees``: ``(sensors, text)``.

    The text defines ``_run(v)``, returning the actuator states (or with
    ``raw`` the root values) of the trees for sensor values ``v``, and the
    helper functions ``_run`` calls where ``if`` blocks would nest too deep.

    The ``lets`` the trees use are computed first, once each, in order, into
    the locals ``l0``, ``l1``, ...; every reference reads its local (unused
    lets are not computed at all, and a constant let is folded into its uses).
    """
    lets = A.needed_lets(list(lets), trees)
    bodies = [lt.expr for lt in lets]
    order = _sensor_order([*bodies, *trees])
    sensors = tuple(order)
    guard = guarded([*bodies, *trees], order)
    info = analyse(trees, order, guard, lets)
    em = _Emitter(order, info)
    body = em.lines
    if sensors:
        body.append(f"    {em.params}, = v")
    for i in sorted(guard):
        body.append(f"    if not {_FINITE.format(f's{i}')}: s{i} = _num(s{i})")
    for j, lt in enumerate(lets):
        em.visible = j
        root = info[id(lt.expr)]
        if root.value is not None:
            continue  # its references are the constant itself
        if root.inline and not root.pending:
            body.append(f"    l{j} = {root.fast}")
        else:
            em.emit(lt.expr, 0, 1)
            body.append(f"    l{j} = t0")
    em.visible = len(lets)
    values = []
    for i, tree in enumerate(trees):
        # Tree i computes into t{i} and up, so earlier roots t0..t{i-1} survive.
        root = info[id(tree)]
        if root.atomic and not root.pending:
            values.append(root.fast)
        elif raw and root.inline and not root.pending:
            values.append(wrap(root))
        else:
            em.emit(tree, i, 1)
            values.append(f"t{i}")
    if raw:
        body.append(f"    return ({', '.join(values)}{',' if len(values) == 1 else ''})")
    else:
        body.append("    return " + _states([t.type for t in trees], values))
    parts = ["def _run(v):", *body]
    done = 0
    while done < len(em.helpers):
        name, node, visible = em.helpers[done]
        done += 1
        em.visible = visible  # its own helpers see what it sees
        em.lines = [f"def {name}({em.helper_params(visible)}):"]
        em.emit(node, 0, 1)
        em.lines.append("    return t0")
        parts += em.lines
    return sensors, "\n".join(parts) + "\n"


@dataclass(frozen=True, slots=True)
class _Code:
    sensors: tuple[SensorKey, ...]
    code: types.CodeType  # of _run
    namespace: dict[str, Any]  # _run's globals: the runtime names and the helpers
    source: str


#: Keyed by the trees themselves: structural hashing and equality, so a tree
#: rebuilt by crossover equal to one seen before is not compiled again.
_CACHE: OrderedDict[tuple[bool, tuple[A.Let, ...], tuple[A.Expr, ...]], _Code] = \
    OrderedDict()
_CACHE_LOCK = threading.Lock()


def _build(trees: tuple[A.Expr, ...], raw: bool, lets: tuple[A.Let, ...] = ()) -> _Code:
    key = (raw, lets, trees)
    with _CACHE_LOCK:
        hit = _CACHE.get(key)
        if hit is not None:
            _CACHE.move_to_end(key)
            return hit
    sensors, text = generate(trees, raw=raw, lets=lets)
    namespace = dict(_GLOBALS)
    namespace["_TAB"] = _table(tuple(3 if t.type is A.Type.NUM else 2 for t in trees))
    exec(builtins.compile(text, "<gpdsl controller>", "exec"), namespace)  # noqa: S102  # gen-ok: AST-built code only
    entry = _Code(sensors, namespace["_run"].__code__, namespace, text)
    with _CACHE_LOCK:
        _CACHE[key] = entry
        if len(_CACHE) > CACHE_SIZE:
            _CACHE.popitem(last=False)
    return entry


def _function(entry: _Code, name: str) -> Callable[..., Any]:
    return types.FunctionType(entry.code, entry.namespace, name)


def clear_cache() -> None:
    """Forget compiled trees (for benchmarks that time compilation)."""
    with _CACHE_LOCK:
        _CACHE.clear()


class CompiledController(Protocol):
    """What :func:`compile` returns: the generated function itself, so that the
    hot path, ``ctl(values)``, is one plain Python call with no wrapper.

    ``values`` are the readings of :attr:`sensors`, in that order: a ``float``
    for a Num sensor (NaN and +-inf included: they read as
    :func:`gpdsl.semantics.num` says) and a ``bool`` for a contact sensor, as
    the simulator's sensor reader returns them. For other number types use
    :meth:`from_state`, which converts.
    """

    #: The distinct sensors the controller reads, in order of first appearance.
    sensors: tuple[SensorKey, ...]
    #: Names of the creature's active components, one per tree, in op-code order.
    components: tuple[str, ...]
    #: The trees, in :attr:`components` order.
    trees: tuple[A.Expr, ...]
    #: The lets the trees' references name (computed once per call).
    lets: tuple[A.Let, ...]
    #: The generated Python text (for inspection; never read back from disk).
    source: str

    def __call__(self, values: Sequence[float | bool]) -> tuple[int, ...]:
        """One actuator state index per component (``semantics.actuator_state``)."""

    def roots(self, values: Sequence[float | bool]) -> tuple[float | bool, ...]:
        """The raw root value of every tree: finite floats and bools."""

    def from_state(self, state: Mapping[SensorKey, object]) -> tuple[int, ...]:
        """Actuator states for a sensor state (a mapping by sensor key, any number
        types)."""


def compile_trees(trees: Sequence[A.Expr], components: Sequence[str] | None = None,
                  lets: Sequence[A.Let] = ()) -> CompiledController:
    """Compile well-typed trees (no creature needed, no type check done), with
    the ``lets`` their references name."""
    trees = tuple(trees)
    lets = tuple(lets)
    names = tuple(components) if components is not None else tuple(
        f"tree{i}" for i in range(len(trees)))
    if len(names) != len(trees):
        raise ValueError(f"{len(trees)} trees but {len(names)} component names")
    entry = _build(trees, False, lets)
    fn: Any = _function(entry, "compiled_controller")
    sensors = entry.sensors
    convert = tuple(S.truth if A.SENSOR_TYPES[k[0]] is A.Type.BOOL else S.num for k in sensors)

    def roots(values: Sequence[float | bool]) -> tuple[float | bool, ...]:
        # Compiled on first use (most callers never ask), then called directly.
        raw = _function(_build(trees, True, lets), "compiled_roots")
        fn.roots = raw
        return raw(values)

    def from_state(state: Mapping[SensorKey, object]) -> tuple[int, ...]:
        return fn([c(state[k]) for c, k in zip(convert, sensors)])

    fn.sensors, fn.components, fn.trees, fn.source = sensors, names, trees, entry.source
    fn.lets = lets
    fn.roots, fn.from_state = roots, from_state
    return fn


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
    return compile_trees([controller.tree(n) for n in names], names, controller.lets)
