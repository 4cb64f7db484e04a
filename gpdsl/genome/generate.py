"""Random genotypes: typed ramped half-and-half trees and random sequences.

Trees follow the seed chapter's strict structure (6.1.2): every node has its
arity and its type, so a generated tree always passes the type checker. The
primitives are the chapter's Figure 6.2 operators and Figure 6.3 terminals:

* ``Num`` functions: ``- sin cos sqrt log exp`` (one operand), ``+ - * / **``
  (two), arithmetic ``if`` (Bool, Num, Num); terminals: a number constant,
  ``angle(joint)`` for every joint, ``elevation(bone)`` for every bone, and,
  beyond the chapter when asked for (``clock``), the clock ``time``, which
  enters as the oscillator ``sin(time * c)`` (:func:`oscillator`) where it fits;
* ``Bool`` functions: ``> >= < <=`` (two Nums), ``and or xor`` (two Bools),
  ``not``, Boolean ``if``; terminals: ``true``, ``false``, ``contact(bone)``.

**It never dead-ends.** Both types always have a terminal (constants need no
body part), so the generator can close a branch at any depth, for any
creature, even one without joints. (DEAP's typed ``genFull`` raises instead
when a type has no terminal, or no function, at the depth it needs.)

Choices, all uniform and all from the ``numpy.random.Generator`` passed in:

* a function node: uniformly among the primitives of the type (12 for Num,
  9 for Bool) that fit the size limit;
* a terminal: a constant with probability 1/2 (or 1 when the body has no
  sensor of that type), else one of the type's sensors uniformly (and of the
  references to lets :func:`random_tree` is given);
* a number constant: :func:`random_constant`;
* *grow* closes a branch below the root with probability
  :data:`GROW_TERMINAL` at each level above the depth bound; its root is a
  function whenever the depth bound allows one.

Trees are built iteratively (an explicit stack of open slots), so a depth
limit in the thousands is as safe as the customary 17.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gpdsl.genome.limits import DEFAULT_LIMITS, Limits
from gpdsl.syntax import ast as A
from gpdsl.syntax.ast import Type

__all__ = [
    "random_tree", "random_controller", "random_sequence", "ramped_half_and_half",
    "random_constant", "sensor_terminals", "oscillator", "METHODS", "GROW_TERMINAL",
]

#: The two tree-building methods of ramped half-and-half (Koza 1992, 6.2).
METHODS: tuple[str, ...] = ("grow", "full")

#: Probability that *grow* makes a node below the root a terminal (when deeper
#: levels are still allowed). With the Num functions' mean arity of 19/12 this
#: keeps the expected tree size small and finite whatever the depth bound.
GROW_TERMINAL = 0.5


@dataclass(frozen=True, slots=True)
class _Function:
    kind: str  # "unary" | "binary" | "if"
    op: str | None
    args: tuple[Type, ...]


_FUNCTIONS: dict[Type, tuple[_Function, ...]] = {
    Type.NUM: (
        *(_Function("unary", op, (Type.NUM,)) for op in A.UNARY_NUM_OPS),
        *(_Function("binary", op, (Type.NUM, Type.NUM)) for op in A.ARITH_OPS),
        _Function("if", None, (Type.BOOL, Type.NUM, Type.NUM)),
    ),
    Type.BOOL: (
        *(_Function("binary", op, (Type.NUM, Type.NUM)) for op in A.COMPARE_OPS),
        *(_Function("binary", op, (Type.BOOL, Type.BOOL)) for op in A.LOGIC_OPS),
        _Function("unary", "not", (Type.BOOL,)),
        _Function("if", None, (Type.BOOL, Type.BOOL, Type.BOOL)),
    ),
}


def random_constant(rng: np.random.Generator) -> float:
    """A random number constant, drawn from an even mixture of two scales:

    * uniform on [-2, 2], rounded to 2 decimals: the *actuator* scale (a
      three-state component's tree switches state at -1 and +1);
    * uniform on [-180, 180], rounded to 1 decimal: the *angle* scale (sensors
      read degrees).

    Rounding keeps evolved programs readable; negative zero never appears.
    Constant mutation (:func:`gpdsl.genome.tree.mutate_tree`) redraws from this
    same distribution until the value differs.
    """
    if rng.random() < 0.5:
        value = round(float(rng.uniform(-2.0, 2.0)), 2)
    else:
        value = round(float(rng.uniform(-180.0, 180.0)), 1)
    return value + 0.0  # -0.0 + 0.0 is 0.0


#: The clock as a sensor terminal (:func:`sensor_terminals` with ``clock``).
CLOCK = A.Sensor(A.CLOCK, ())


def sensor_terminals(creature: A.Creature, type: Type, clock: bool = False
                     ) -> tuple[A.Sensor, ...]:
    """The variable terminals of ``type`` over ``creature`` (Figure 6.3, 2D):
    ``angle`` of every joint and ``elevation`` of every bone for Num,
    ``contact`` of every bone for Bool; in declaration order. With ``clock``
    (beyond the chapter), Num also has ``time``, first."""
    bones = [b.name for b in creature.parts(A.Bone)]
    if type is Type.BOOL:
        return tuple(A.Sensor("contact", (b,)) for b in bones)
    joints = [j.name for j in creature.parts(A.Joint)]
    return (*((CLOCK,) if clock else ()),
            *(A.Sensor("angle", (j,)) for j in joints),
            *(A.Sensor("elevation", (b,)) for b in bones))


#: Nodes of :func:`oscillator`'s tree.
OSCILLATOR_SIZE = 4


#: Angular frequencies of random oscillators, in radians per second: periods from
#: 0.4 s (two ticks of the trees' default 0.2 s period, the fastest a tick can
#: show) to about 3 s.
OSCILLATOR_FREQUENCIES = (2.0, 16.0)


def oscillator(rng: np.random.Generator) -> A.Expr:
    """``sin(time * w)``: how the clock enters a random tree when there is room for
    it (the bare ``time`` otherwise), ``w`` uniform on
    :data:`OSCILLATOR_FREQUENCIES` to one decimal, with a random sign (``-w`` is
    the same wave half a period later: the other legs of a trot).

    Karl Sims' creatures had oscillators among their primitives. A bare clock in
    a random tree mostly ends up as a ramp (``-0.94 - time``) that holds one
    state for good, and ``sin(time * c)`` with the usual constants is either
    slower than a stride (``|c| <= 2``) or, read every 0.2 s, aliased noise
    (``|c|`` up to 180); neither was used by evolution's bests
    (``docs/experiments.md``). It is an ordinary tree: crossover and mutation
    take it apart and put it together like any other.
    """
    low, high = OSCILLATOR_FREQUENCIES
    w = round(float(rng.uniform(low, high)), 1)
    if rng.random() < 0.5:
        w = -w
    return A.Unary("sin", A.Binary("*", CLOCK, A.Num(w)))


def _terminal(type: Type, sensors: tuple[A.Expr, ...], rng: np.random.Generator) -> A.Expr:
    if sensors and rng.random() < 0.5:
        return sensors[int(rng.integers(len(sensors)))]
    if type is Type.NUM:
        return A.Num(random_constant(rng))
    return A.Bool(bool(rng.random() < 0.5))


def _build(creature: A.Creature, type: Type, rng: np.random.Generator, depth: int,
           method: str, limits: Limits,
           sensors: dict[Type, tuple[A.Expr, ...]]) -> A.Expr:
    max_depth = min(depth, limits.max_depth)
    # Pre-order pass: fill open slots, remembering each node's constructor;
    # then a reversed pass assembles them bottom-up. Both are loops, no recursion.
    made: list[A.Expr | _Function] = []
    nodes = 0  # nodes in ``made`` (an oscillator is three more than its one item)
    slots: list[tuple[Type, int]] = [(type, 1)]
    while slots:
        t, d = slots.pop()
        want_function = d < max_depth and (
            method == "full" or d == 1 or rng.random() >= GROW_TERMINAL)
        fn: _Function | None = None
        if want_function:
            # used nodes + this one + every open slot's minimum of one node
            room = limits.max_size - (nodes + 1 + len(slots))
            fits = [f for f in _FUNCTIONS[t] if len(f.args) <= room]
            if fits:
                fn = fits[int(rng.integers(len(fits)))]
        if fn is None:
            leaf = _terminal(t, sensors[t], rng)
            if leaf is CLOCK and d + 2 <= limits.max_depth \
                    and nodes + OSCILLATOR_SIZE + len(slots) <= limits.max_size:
                leaf = oscillator(rng)
            made.append(leaf)
            nodes += A.size(leaf)
            continue
        nodes += 1
        made.append(fn)
        for arg in reversed(fn.args):
            slots.append((arg, d + 1))
    done: list[A.Expr] = []
    for item in reversed(made):
        if isinstance(item, A.Expr):
            done.append(item)
            continue
        kids = [done.pop() for _ in item.args]
        if item.kind == "unary":
            assert item.op is not None
            done.append(A.Unary(item.op, kids[0]))
        elif item.kind == "binary":
            assert item.op is not None
            done.append(A.Binary(item.op, kids[0], kids[1]))
        else:
            done.append(A.If(kids[0], kids[1], kids[2]))
    (tree,) = done
    return tree


def _check_method(method: str) -> None:
    if method not in METHODS:
        raise ValueError(f"unknown generation method {method!r}; expected 'grow' or 'full'")


def random_tree(creature: A.Creature, type: Type, rng: np.random.Generator, depth: int,
                method: str = "grow", limits: Limits = DEFAULT_LIMITS,
                refs: tuple[A.Ref, ...] = (), *, clock: bool = False) -> A.Expr:
    """A random well-typed tree of ``type`` over ``creature``'s sensors.

    ``depth`` bounds the tree's depth in nodes (a lone leaf has depth 1), and is
    itself capped at ``limits.max_depth``. *full* puts every leaf at exactly
    that depth; *grow* (Koza's) closes each branch early with probability
    :data:`GROW_TERMINAL` per level, so its trees have depth between 2 and
    ``depth`` (1 if ``depth`` is 1). Either way the tree has at most
    ``limits.max_size`` nodes: once the next function node would break that
    bound, the remaining open slots get terminals (so a *full* tree may be cut
    short by a tight size limit). ``clock`` adds ``time`` to the Num terminals
    (as :func:`oscillator` where the limits leave room for it).

    ``refs`` (references to lets the tree will be able to see) are variable
    terminals too, drawn like the sensors of their type; without them the draws
    are exactly those of a tree without lets.
    """
    _check_method(method)
    if depth < 1:
        raise ValueError(f"tree depth must be at least 1, found {depth}")
    sensors: dict[Type, tuple[A.Expr, ...]] = {
        t: (*sensor_terminals(creature, t, clock), *(r for r in refs if r.type is t))
        for t in Type}
    return _build(creature, type, rng, depth, method, limits, sensors)


def random_controller(creature: A.Creature, rng: np.random.Generator, min_depth: int = 2,
                      max_depth: int = 6, *, name: str = "random",
                      depth: int | None = None, method: str | None = None,
                      every: float | None = None,
                      limits: Limits = DEFAULT_LIMITS, clock: bool = False) -> A.Controller:
    """A random tree controller: one tree per active component of ``creature``
    (in :attr:`~gpdsl.syntax.ast.Creature.active` order), of the component's
    root type (:func:`gpdsl.types.root_type`: Bool for a claw, Num otherwise).

    Unless given, the controller's ``depth`` is drawn uniformly from
    ``min_depth .. max_depth`` and its ``method`` from *grow*/*full*; all its
    trees share them, as one individual of a ramped half-and-half population.
    ``clock`` adds ``time`` to the Num terminals.
    """
    from gpdsl.types import root_type

    if not 1 <= min_depth <= max_depth:
        raise ValueError(f"need 1 <= min_depth <= max_depth, found {min_depth}, {max_depth}")
    if depth is None:
        depth = int(rng.integers(min_depth, max_depth + 1))
    if method is None:
        method = METHODS[int(rng.integers(2))]
    _check_method(method)
    sensors: dict[Type, tuple[A.Expr, ...]] = {
        t: sensor_terminals(creature, t, clock) for t in Type}
    assigns = tuple(
        A.Assign(p.name, _build(creature, root_type(p), rng, depth, method, limits, sensors))
        for p in creature.active
    )
    return A.Controller(name, creature.name, assigns, every)


def ramped_half_and_half(creature: A.Creature, rng: np.random.Generator, n: int,
                         min_depth: int = 2, max_depth: int = 6, *,
                         name: str = "random", every: float | None = None,
                         limits: Limits = DEFAULT_LIMITS, unique: bool = True,
                         tries: int = 20, clock: bool = False) -> list[A.Controller]:
    """``n`` random tree controllers by ramped half-and-half (Koza 1992, 6.2).

    Individual ``k`` is built with depth ``min_depth + k % D`` (``D`` depths in
    the ramp) and method *grow* when ``(k // D)`` is even, *full* otherwise, so
    every depth gets as many *grow* as *full* individuals (give or take one).
    It is named ``f"{name}{k}"``.

    With ``unique``, an individual whose trees repeat an earlier one's is
    redrawn, up to ``tries`` times (a small body at small depths has few
    distinct trees; after that the duplicate is kept rather than loop).
    """
    if n < 0:
        raise ValueError(f"population size must be zero or positive, found {n}")
    if not 1 <= min_depth <= max_depth:
        raise ValueError(f"need 1 <= min_depth <= max_depth, found {min_depth}, {max_depth}")
    ramp = max_depth - min_depth + 1
    population: list[A.Controller] = []
    seen: set[tuple[A.Assign, ...]] = set()  # membership only, never iterated
    for k in range(n):
        depth = min_depth + k % ramp
        method = METHODS[(k // ramp) % 2]
        for _ in range(max(1, tries)):
            ctl = random_controller(creature, rng, name=f"{name}{k}", depth=depth,
                                    method=method, every=every, limits=limits,
                                    clock=clock)
            if not unique or ctl.assigns not in seen:
                break
        seen.add(ctl.assigns)
        population.append(ctl)
    return population


def random_sequence(creature: A.Creature, rng: np.random.Generator, min_length: int = 1,
                    max_length: int = 32, *, name: str = "random",
                    every: float | None = None,
                    limits: Limits = DEFAULT_LIMITS) -> A.Sequence:
    """A random sequence of commands (6.1.1): a length drawn uniformly from
    ``min_length .. max_length`` (capped at ``limits.max_length``), each op-code
    uniform over ``range(N + 1)`` as in :func:`gpdsl.genome.sequence.random_code`
    ("nothing" with probability ``1 / (N + 1)``)."""
    top = min(max_length, limits.max_length)
    if not 0 <= min_length <= top:
        raise ValueError(f"need 0 <= min_length <= max_length (and limits.max_length), "
                         f"found {min_length}, {top}")
    table = A.OpTable.of(creature)
    length = int(rng.integers(min_length, top + 1))
    codes = tuple(int(c) for c in rng.integers(len(table) + 1, size=length))
    return A.Sequence(name, creature.name, table, codes, every)
