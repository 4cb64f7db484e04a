"""Hypothesis strategies for well-typed gpdsl programs.

In the style of ``hypothesis.extra.numpy``: each function returns a strategy,
and they compose. Use them to fuzz your own GP operators::

    from hypothesis import given
    import gpdsl.strategies as gs

    @given(gs.creatures().flatmap(lambda c: gs.controllers(c).map(lambda k: (c, k))))
    def test_my_operator_keeps_types(pair):
        creature, controller = pair
        ...

Trees are generated under a *size budget* (a depth limit alone explodes) and
are typed by construction. They shrink well: towards leaves, constants towards
``0.0`` and ``false``, sensors towards the first part. Controllers sometimes
have shared subexpressions (``let``), used as leaves by the later lets and the
trees; they shrink towards none.
"""

from __future__ import annotations

from typing import Any

from hypothesis import strategies as st

from gpdsl.syntax import ast as A
from gpdsl.syntax.ast import Type
from gpdsl.syntax.parser import KEYWORDS

__all__ = [
    "expressions", "controllers", "sequences", "creatures", "sensor_states",
    "numbers", "names", "SensorKey",
]

#: A sensor reading is addressed by (sensor kind, part name), e.g. ("angle", "neck").
SensorKey = tuple[str, str]

#: Finite floats, biased to values that matter: small integers, halves, signed zeros.
numbers: st.SearchStrategy[float] = st.one_of(
    st.integers(-10, 10).map(float),
    st.sampled_from([0.5, -0.5, -0.0, 1e-300, 1e300, 45.0, 90.0]),
    st.floats(allow_nan=False, allow_infinity=False),
)

#: Valid part/declaration names (never a keyword).
names: st.SearchStrategy[str] = st.from_regex(r"[a-z][a-z0-9_]{0,7}", fullmatch=True).filter(
    lambda s: s not in KEYWORDS
)


def _sensor_leaves(creature: A.Creature, typ: Type) -> list[A.Sensor]:
    bones = [p.name for p in creature.parts(A.Bone)]
    joints = [p.name for p in creature.parts(A.Joint)]
    if typ is Type.BOOL:
        return [A.Sensor("contact", (b,)) for b in bones]
    return [A.Sensor("angle", (j,)) for j in joints] + [
        A.Sensor("elevation", (b,)) for b in bones
    ] + [A.Sensor(A.CLOCK, ())]


@st.composite
def _tree(draw: Any, creature: A.Creature, typ: Type, max_depth: int, max_size: int,
          sensors: bool, refs: tuple[A.Ref, ...] = ()) -> A.Expr:
    budget = [draw(st.integers(1, max_size))]
    leaves: dict[Type, list[A.Expr]] = {
        t: [*(_sensor_leaves(creature, t) if sensors else []),
            *(r for r in refs if r.type is t)] for t in Type}

    def leaf(t: Type) -> A.Expr:
        options = leaves[t]
        # index 0 (a constant) first, so shrinking ends at constants
        if options and draw(st.booleans()):
            return draw(st.sampled_from(options))
        if t is Type.NUM:
            return A.Num(draw(numbers))
        return A.Bool(draw(st.booleans()))

    def node(t: Type, depth: int) -> A.Expr:
        if depth >= max_depth or budget[0] <= 1 or not draw(st.booleans()):
            budget[0] -= 1
            return leaf(t)
        budget[0] -= 1
        if t is Type.NUM:
            kind = draw(st.sampled_from(("unary", "binary", "if")))
            if kind == "unary":
                return A.Unary(draw(st.sampled_from(A.UNARY_NUM_OPS)), node(Type.NUM, depth + 1))
            if kind == "binary":
                op = draw(st.sampled_from(A.ARITH_OPS))
                return A.Binary(op, node(Type.NUM, depth + 1), node(Type.NUM, depth + 1))
            return A.If(node(Type.BOOL, depth + 1), node(Type.NUM, depth + 1),
                        node(Type.NUM, depth + 1))
        kind = draw(st.sampled_from(("compare", "logic", "not", "if")))
        if kind == "compare":
            op = draw(st.sampled_from(A.COMPARE_OPS))
            return A.Binary(op, node(Type.NUM, depth + 1), node(Type.NUM, depth + 1))
        if kind == "logic":
            op = draw(st.sampled_from(A.LOGIC_OPS))
            return A.Binary(op, node(Type.BOOL, depth + 1), node(Type.BOOL, depth + 1))
        if kind == "not":
            return A.Unary("not", node(Type.BOOL, depth + 1))
        return A.If(node(Type.BOOL, depth + 1), node(Type.BOOL, depth + 1),
                    node(Type.BOOL, depth + 1))

    return node(typ, 1)


def expressions(creature: A.Creature, type: Type = Type.NUM, *, max_depth: int = 6,
                max_size: int = 40, sensors: bool = True, refs: tuple[A.Ref, ...] = ()
                ) -> st.SearchStrategy[A.Expr]:
    """Well-typed expression trees of ``type`` over ``creature``'s sensors and the
    references ``refs`` (to lets the caller defines)."""
    return _tree(creature, type, max_depth, max_size, sensors, tuple(refs))


#: Let names: never a part name of :func:`creatures` (whose names end in digits
#: after ``p``, ``class_``, ``__dunder`` or ``import``), sometimes Python words.
_LET_NAMES = ("x", "back", "def_", "_t", "None_")


@st.composite
def _controller(draw: Any, creature: A.Creature, name: str, max_depth: int, max_size: int,
                max_lets: int) -> A.Controller:
    from gpdsl.types import root_type

    lets: list[A.Let] = []
    refs: list[A.Ref] = []
    for i in range(draw(st.integers(0, max_lets))):
        typ = draw(st.sampled_from(list(Type)))
        lname = f"{_LET_NAMES[i % len(_LET_NAMES)]}{i}"
        body = draw(_tree(creature, typ, max_depth, max_size, True, tuple(refs)))
        lets.append(A.Let(lname, body))
        refs.append(A.Ref(lname, body.type))
    assigns = tuple(
        A.Assign(p.name, draw(_tree(creature, root_type(p), max_depth, max_size, True,
                                    tuple(refs))))
        for p in creature.active)
    every = draw(st.none() | st.sampled_from([0.05, 0.1, 0.25]))
    return A.Controller(name, creature.name, assigns, every, tuple(lets))


def controllers(creature: A.Creature, *, name: str = "evolved", max_depth: int = 6,
                max_size: int = 30, max_lets: int = 3) -> st.SearchStrategy[A.Controller]:
    """Tree controllers: one well-typed tree per active component of ``creature``,
    and up to ``max_lets`` lets (shared subexpressions), each of a random type,
    that the later lets and the trees may use as leaves (a let may be unused)."""
    return _controller(creature, name, max_depth, max_size, max_lets)


def sequences(creature: A.Creature, *, name: str = "evolved", max_length: int = 40,
              ) -> st.SearchStrategy[A.Sequence]:
    """Sequences of op-codes for ``creature``, "nothing" codes included."""
    table = A.OpTable.of(creature)
    codes = st.lists(st.integers(0, table.nop + 3), max_size=max_length)
    every = st.none() | st.sampled_from([0.1, 0.25, 0.5])
    return st.builds(
        lambda cs, ev: A.Sequence(name, creature.name, table, tuple(cs), ev), codes, every
    )


_STYLES = ("p", "class_", "__dunder", "import")
_CREATURE_NAMES = st.sampled_from(("c", "worm", "lambda", "__import__")) | names
_WHERE = ("start", "mid", "end")


@st.composite
def _creature(draw: Any, name: str | None, max_bones: int) -> A.Creature:
    # Choices are drawn as small integers from cached strategies: building a
    # fresh sampled_from per draw made creatures the slowest part of the suite.
    def pick(n: int) -> int:
        return draw(st.integers(0, n - 1)) if n > 1 else 0

    cname = name or draw(_CREATURE_NAMES)
    n = draw(st.integers(1, max_bones))
    # Part names: short, unique, shrinking to a plain scheme; sometimes Python
    # keywords and dunder names, which are ordinary names in gpdsl.
    style = _STYLES[pick(len(_STYLES))]
    pool = (f"{style}{i}" for i in range(10_000))
    bones: list[A.Bone] = []
    joints: list[A.Joint] = []
    for i in range(n):
        if i == 0:
            start = (float(draw(st.integers(-200, 200))), float(draw(st.integers(10, 100))))
        else:
            # Attach each new bone at the end or start of an earlier one: a tree body.
            parent = bones[pick(len(bones))]
            where = ("start", "end")[pick(2)]
            start = parent.start if where == "start" else parent.end
        # Never zero length; shrinks to a 10 cm bone pointing along +x.
        dx = float(draw(st.integers(10, 200))) * (-1.0 if draw(st.booleans()) else 1.0)
        end = (start[0] + dx, start[1] + draw(st.integers(-50, 50)) / 2)
        mass = (None, 0.5, 1.0, 2.0)[pick(4)]
        bone = A.Bone(next(pool), start, end, mass=mass)
        if i > 0:
            joints.append(A.Joint(next(pool), A.Point(parent.name, where),
                                  A.Point(bone.name, "start"),
                                  limit=(None, (-90.0, 90.0))[pick(2)]))
        bones.append(bone)

    def point() -> A.Point:
        return A.Point(bones[pick(len(bones))].name, _WHERE[pick(3)])

    active: list[A.Part] = []
    if n >= 2:
        for _ in range(draw(st.integers(0, 3))):
            ia = pick(n)
            ib = (ia + 1 + pick(n - 1)) % n
            active.append(A.Spring(next(pool), A.Point(bones[ia].name, "mid"),
                                   A.Point(bones[ib].name, "mid"),
                                   stiffness=(None, 300.0)[pick(2)]))
    for _ in range(draw(st.integers(0, 3))):
        active.append(A.Claw(next(pool), point()))
    if joints:
        for _ in range(draw(st.integers(0, 2))):
            active.append(A.AngularSpring(next(pool), joints[pick(len(joints))].name,
                                          angles=(None, (-30.0, 0.0, 30.0))[pick(2)]))
        for _ in range(draw(st.integers(0, 2))):
            active.append(A.Motor(next(pool), joints[pick(len(joints))].name))
    # Shuffle the active parts (declaration order sets the op-code order).
    shuffled: list[A.Part] = []
    while active:
        shuffled.append(active.pop(pick(len(active))))
    settings = [A.Setting("floor_friction", 0.9)] if draw(st.booleans()) else []
    return A.Creature(cname, (*bones, *joints, *shuffled, *settings))


def creatures(*, name: str | None = None, max_bones: int = 5) -> st.SearchStrategy[A.Creature]:
    """Valid creatures: a tree of jointed bones with springs, claws, angular springs
    and motors. Every generated creature passes the type checker."""
    return _creature(name, max_bones)


#: Num sensor readings, extremes and non-finite values included.
extreme_floats: st.SearchStrategy[float] = st.one_of(
    st.floats(),  # includes nan and +-inf
    st.sampled_from([float("inf"), float("-inf"), float("nan"), 1e308, -1e308, 0.0, -0.0,
                     5e-324, 709.0, 710.0, -745.0]),
    st.floats(-360.0, 360.0),
)


def sensor_states(creature: A.Creature, *, finite: bool = False
                  ) -> st.SearchStrategy[dict[SensorKey, float | bool]]:
    """A reading for every sensor of ``creature``: ``("contact", bone)`` is a bool,
    ``("angle", joint)``, ``("elevation", bone)`` and the clock ``("time", "")``
    are floats (by default also +-inf, NaN and +-1e308, which a total semantics
    must survive)."""
    num = st.floats(-1e6, 1e6) if finite else extreme_floats
    fields: dict[SensorKey, st.SearchStrategy[Any]] = {}
    for b in creature.parts(A.Bone):
        fields[("contact", b.name)] = st.booleans()
        fields[("elevation", b.name)] = num
    for j in creature.parts(A.Joint):
        fields[("angle", j.name)] = num
    # The clock reads non-negative finite seconds in a world; a total semantics
    # survives any float there too.
    fields[(A.CLOCK, "")] = st.floats(0.0, 3600.0) if finite else extreme_floats
    return st.fixed_dictionaries(fields)
