"""Genetic operators over lets (gpdsl.genome.shared): well-typed children in
scope and within the limits, parents unchanged, one child per seed, and for
encapsulate and inline, the same values."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl
import gpdsl.strategies as gs
from gpdsl.compiler.interpret import interpret, let_values
from gpdsl.genome import shared as SH
from gpdsl.genome.generate import random_tree
from gpdsl.genome.limits import Limits, controller_fits
from gpdsl.syntax import ast as A
from gpdsl.syntax.ast import Type
from gpdsl.types import check_controller
from tests.conftest import examples

seeds = st.integers(0, 2**32 - 1)
SMALL = Limits(max_depth=5, max_size=15)


@st.composite
def families(draw: st.DrawFn) -> tuple[A.Creature, A.Controller, A.Controller, list[dict]]:
    creature = draw(gs.creatures(max_bones=4).filter(lambda c: bool(c.active)))
    mom = draw(gs.controllers(creature, name="mom", max_lets=4))
    dad = draw(gs.controllers(creature, name="dad", max_lets=4))
    states = draw(st.lists(gs.sensor_states(creature), min_size=1, max_size=3))
    return creature, mom, dad, states


def snapshot(ctl: A.Controller) -> tuple:
    """Everything of a controller, bit for bit (dump writes floats with repr)."""
    return (ctl.name, ctl.creature, repr(ctl.every),
            [(lt.name, A.dump(lt.expr)) for lt in ctl.lets],
            [(a.target, A.dump(a.expr)) for a in ctl.assigns])


def values(ctl: A.Controller, state: dict) -> list[float | bool]:
    env = let_values(ctl.lets, state)
    return [interpret(a.expr, state, env) for a in ctl.assigns]


def assert_good_child(creature: A.Creature, parent: A.Controller, child: A.Controller,
                      limits: Limits | None = None) -> None:
    check_controller(child, creature)
    assert SH.scope_ok(child)
    assert (child.name, child.creature, child.every) == (parent.name, parent.creature,
                                                         parent.every)
    assert [a.target for a in child.assigns] == [a.target for a in parent.assigns]
    if limits is not None and controller_fits(parent, limits):
        assert controller_fits(child, limits)
    module = A.Module((creature, child))
    assert gpdsl.parse(gpdsl.format(module)) == module


Op = Callable[[A.Creature, A.Controller, np.random.Generator, Limits], A.Controller]

UNARY_OPS: dict[str, Op] = {
    "encapsulate": lambda c, k, rng, lim: SH.encapsulate(k, c, rng, lim),
    "inline": lambda c, k, rng, lim: SH.inline(k, rng, lim),
    "repoint": lambda c, k, rng, lim: SH.repoint(k, rng),
    "point_mutate": lambda c, k, rng, lim: SH.point_mutate(k, c, rng, 0.3, lim),
    "subtree_mutate": lambda c, k, rng, lim: SH.subtree_mutate(k, c, rng, lim),
}


@pytest.mark.parametrize("name", list(UNARY_OPS))
@settings(max_examples=examples(1000))
@given(family=families(), seed=seeds, small=st.booleans())
def test_one_parent_operators_give_good_children(name: str, family, seed: int,
                                                 small: bool) -> None:
    creature, mom, _, states = family
    op = UNARY_OPS[name]
    limits = SMALL if small else Limits()
    before = snapshot(mom)
    child = op(creature, mom, np.random.default_rng(seed), limits)
    assert snapshot(mom) == before  # the parent is unchanged
    assert_good_child(creature, mom, child, limits)
    again = op(creature, mom, np.random.default_rng(seed), limits)
    assert snapshot(again) == snapshot(child)  # one child per seed
    if name in ("encapsulate", "inline"):  # these only rename what is computed
        for state in states:
            assert values(child, state) == values(mom, state)


@settings(max_examples=examples(1000))
@given(family=families(), seed=seeds, small=st.booleans())
def test_let_crossover_gives_good_children(family, seed: int, small: bool) -> None:
    creature, mom, dad, _ = family
    limits = SMALL if small else Limits()
    before = snapshot(mom), snapshot(dad)
    bro, sis = SH.let_crossover(mom, dad, np.random.default_rng(seed), limits)
    assert (snapshot(mom), snapshot(dad)) == before
    assert_good_child(creature, mom, bro, limits)
    assert_good_child(creature, dad, sis, limits)
    assert bro.assigns == mom.assigns and sis.assigns == dad.assigns  # only lets change
    assert [lt.name for lt in bro.lets] == [lt.name for lt in mom.lets]
    b2, s2 = SH.let_crossover(mom, dad, np.random.default_rng(seed), limits)
    assert (snapshot(b2), snapshot(s2)) == (snapshot(bro), snapshot(sis))


# --- examples ---------------------------------------------------------------------------

WALKER = gpdsl.check(gpdsl.load("creatures/walker.gp"))
CREATURE = WALKER.creatures[0]
TROT = WALKER.decls[1]
assert isinstance(TROT, A.Controller)


def test_encapsulate_shares_every_equal_subtree_in_scope() -> None:
    # Draw until the condition itself is named: all eight trees then use it.
    for seed in range(200):
        child = SH.encapsulate(TROT, CREATURE, np.random.default_rng(seed))
        if child.lets[0].expr == A.Binary("<", A.Sensor("angle", ("fl_hip",)), A.Num(-90.0)):
            break
    else:  # pragma: no cover
        pytest.fail("no seed named the condition")
    (lt,) = child.lets
    assert lt.name == "shared0"
    ref = A.Ref("shared0", Type.BOOL)
    assert child.tree("fr_foot") == ref and child.tree("bl_foot") == ref
    assert sum(1 for a in child.assigns for r in A.refs(a.expr)) == 6  # >= is not <
    assert gpdsl.format(child).count("angle(fl_hip) < -90.0") == 1


def test_a_fresh_name_avoids_parts_lets_and_reserved_words() -> None:
    body = CREATURE.body + (A.Bone("shared0", (0.0, 0.0), (1.0, 0.0)),)
    creature = dataclasses.replace(CREATURE, body=body)
    ctl = dataclasses.replace(TROT, lets=(A.Let("shared1", A.Num(1.0)),))
    child = SH.encapsulate(ctl, creature, np.random.default_rng(0))
    assert {lt.name for lt in child.lets} == {"shared1", "shared2"}


def test_encapsulate_stops_at_max_lets_and_needs_a_function_node() -> None:
    full = SH.encapsulate(TROT, CREATURE, np.random.default_rng(0), max_lets=0)
    assert full is TROT
    leaves = A.Controller("k", "walker", tuple(A.Assign(a.target, A.Bool(True) if
                          a.expr.type is Type.BOOL else A.Num(0.0)) for a in TROT.assigns))
    assert SH.encapsulate(leaves, CREATURE, np.random.default_rng(0)) is leaves


def test_inline_drops_a_let_at_its_last_use() -> None:
    one = A.Controller("k", "walker", tuple(
        A.Assign(a.target, A.Ref("c", Type.BOOL) if a.target == "fl_foot" else a.expr)
        for a in TROT.assigns), 0.4, (A.Let("c", A.Sensor("contact", ("back",))),))
    child = SH.inline(one, np.random.default_rng(0))
    assert child.lets == () and child.tree("fl_foot") == A.Sensor("contact", ("back",))
    assert SH.inline(TROT, np.random.default_rng(0)) is TROT  # no reference


def test_inline_refuses_to_break_the_depth_limit() -> None:
    deep = A.Unary("-", A.Unary("-", A.Unary("-", A.Sensor("angle", ("fl_hip",)))))
    ctl = dataclasses.replace(TROT, assigns=tuple(
        A.Assign(a.target, A.Unary("-", A.Unary("-", A.Ref("d", Type.NUM))))
        if a.target == "fl" else a for a in TROT.assigns), lets=(A.Let("d", deep),))
    tight = Limits(max_depth=4)
    assert controller_fits(ctl, tight)
    assert SH.inline(ctl, np.random.default_rng(0), tight) is ctl


def test_repoint_needs_another_let_of_the_type() -> None:
    ctl = dataclasses.replace(TROT, lets=(
        A.Let("a", A.Sensor("contact", ("back",))), A.Let("n", A.Num(1.0)),
        A.Let("b", A.Unary("not", A.Ref("a", Type.BOOL)))), assigns=tuple(
        A.Assign(a.target, A.Ref("b", Type.BOOL)) if a.target == "fl_foot" else a
        for a in TROT.assigns))
    child = SH.repoint(ctl, np.random.default_rng(0))
    # b's own 'a' has no other Bool let above it, so only fl_foot's 'b' can move
    assert child.tree("fl_foot") == A.Ref("a", Type.BOOL)
    assert child.let("b") == ctl.let("b")
    lone = dataclasses.replace(ctl, lets=ctl.lets[:2], assigns=tuple(
        A.Assign(a.target, A.Ref("a", Type.BOOL)) if a.target == "fl_foot" else a
        for a in TROT.assigns))
    assert SH.repoint(lone, np.random.default_rng(0)) is lone


def test_let_crossover_needs_lets_of_one_type_and_one_creature() -> None:
    assert SH.let_crossover(TROT, TROT, np.random.default_rng(0)) == (TROT, TROT)
    other = dataclasses.replace(TROT, creature="crank")
    with pytest.raises(ValueError, match="different bodies"):
        SH.let_crossover(TROT, other, np.random.default_rng(0))


def test_random_trees_use_the_references_they_are_given() -> None:
    refs = (A.Ref("r", Type.NUM), A.Ref("q", Type.BOOL))
    found = set()
    for seed in range(50):
        tree = random_tree(CREATURE, Type.NUM, np.random.default_rng(seed), 4, "full",
                           refs=refs)
        found |= {r.name for r in A.refs(tree)}
    assert found == {"r", "q"}
    # Without references the draws are those of a tree without lets.
    a = random_tree(CREATURE, Type.NUM, np.random.default_rng(7), 5)
    b = random_tree(CREATURE, Type.NUM, np.random.default_rng(7), 5, refs=())
    assert A.dump(a) == A.dump(b)


def test_limits_count_let_bodies_as_trees_and_references_as_one_node() -> None:
    big = A.Binary("+", A.Sensor("angle", ("fl_hip",)), A.Num(1.0))  # 3 nodes
    ctl = dataclasses.replace(TROT, lets=(A.Let("s", big),), assigns=tuple(
        A.Assign(a.target, A.Ref("s", Type.NUM)) if a.expr.type is Type.NUM else
        A.Assign(a.target, A.Bool(True)) for a in TROT.assigns))
    assert controller_fits(ctl, Limits(max_size=3))
    assert not controller_fits(ctl, Limits(max_size=2))  # the let body is too big


def test_deep_trees_need_no_recursion() -> None:
    deep: A.Expr = A.Sensor("angle", ("fl_hip",))
    for i in range(5000):
        deep = A.Binary("+", deep, A.Num(float(i % 7)))
    ctl = dataclasses.replace(TROT, assigns=tuple(
        A.Assign(a.target, deep) if a.target == "fl" else a for a in TROT.assigns))
    huge = Limits(max_depth=10_000, max_size=100_000)
    child = SH.encapsulate(ctl, CREATURE, np.random.default_rng(3), huge)
    assert child.lets and SH.scope_ok(child)
    back = SH.inline(child, np.random.default_rng(3), huge)
    assert SH.scope_ok(back)
    assert SH.scope_ok(SH.repoint(child, np.random.default_rng(3)))
    assert SH.scope_ok(SH.point_mutate(child, CREATURE, np.random.default_rng(3), 0.01, huge))
    assert SH.scope_ok(SH.subtree_mutate(child, CREATURE, np.random.default_rng(3), huge))
