"""Random generation: typed ramped half-and-half and random sequences."""

from __future__ import annotations

import dataclasses
from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl
import gpdsl.strategies as gs
from gpdsl.genome import (
    Limits, random_constant, random_controller, random_sequence, random_tree,
    ramped_half_and_half,
)
from gpdsl.genome.generate import GROW_TERMINAL, sensor_terminals
from gpdsl.syntax import ast as A
from gpdsl.syntax.ast import Type
from gpdsl.types import check_controller, check_expr, root_type
from tests.conftest import examples

seeds = st.integers(0, 2**32 - 1)
methods = st.sampled_from(("grow", "full"))

BODIES = gpdsl.parse("""
creature walker {
    bone thigh (0, 20) -> (10, 10)
    bone shin (10, 10) -> (10, 0)
    joint knee thigh.end shin.start
    spring s1 thigh.mid shin.mid
    claw toe shin.end
    motor m1 knee
}
creature stick {
    bone only (0, 10) -> (10, 10)
    claw grip only.end
    claw grip2 only.start
}
creature rock {
    bone stone (0, 10) -> (10, 10)
}
""")
WALKER = BODIES.creature("walker")
STICK = BODIES.creature("stick")  # no joints
ROCK = BODIES.creature("rock")  # no active components


def leaf_depths(tree: A.Expr) -> set[int]:
    return {len(p) + 1 for p, node in A.walk(tree) if not node.children}


def assert_round_trips(creature: A.Creature, *children: A.Controller | A.Sequence) -> None:
    renamed = [dataclasses.replace(c, name=f"child_number_{i}") for i, c in enumerate(children)]
    module = A.Module((creature, *renamed))
    assert gpdsl.parse(gpdsl.format(module)) == module
    gpdsl.check(module)


@settings(max_examples=examples(1000))
@given(gs.creatures(), st.sampled_from(list(Type)), seeds, st.integers(1, 6), methods)
def test_random_trees_are_typed_and_shaped_by_their_method(creature, t, seed, depth, method):
    tree = random_tree(creature, t, np.random.default_rng(seed), depth, method)
    assert check_expr(tree, creature) is t
    assert A.dump(random_tree(creature, t, np.random.default_rng(seed), depth, method)) == \
        A.dump(tree)
    depths = leaf_depths(tree)
    if method == "full":  # a full depth-6 tree has at most 364 nodes: no size cut
        assert depths == {depth}
    else:
        assert max(depths) <= depth
        assert A.depth(tree) >= min(depth, 2)  # grow's root is a function
    sensors = set(sensor_terminals(creature, Type.NUM) + sensor_terminals(creature, Type.BOOL))
    for _, node in A.walk(tree):
        if isinstance(node, A.Sensor):
            assert node in sensors
        if isinstance(node, A.Num):
            assert node.value == round(node.value, 2) and abs(node.value) <= 180.0


@settings(max_examples=examples(1000))
@given(gs.creatures(), st.sampled_from(list(Type)), seeds, st.integers(1, 12), methods,
       st.integers(1, 10), st.integers(1, 60))
def test_generation_respects_limits(creature, t, seed, depth, method, max_depth, max_size):
    limits = Limits(max_depth=max_depth, max_size=max_size)
    tree = random_tree(creature, t, np.random.default_rng(seed), depth, method, limits)
    assert check_expr(tree, creature) is t
    assert A.depth(tree) <= min(depth, max_depth)
    assert A.size(tree) <= max_size


@settings(max_examples=examples(1000))
@given(gs.creatures(), seeds, st.integers(1, 4), st.integers(0, 3), st.data())
def test_random_controllers_pass_the_checker(creature, seed, min_depth, spread, data):
    max_depth = min_depth + spread
    every = data.draw(st.none() | st.sampled_from([0.05, 0.1]))
    ctl = random_controller(creature, np.random.default_rng(seed), min_depth, max_depth,
                            name="gen", every=every)
    check_controller(ctl, creature)
    assert [a.target for a in ctl.assigns] == [p.name for p in creature.active]
    for a, part in zip(ctl.assigns, creature.active):
        assert a.expr.type is root_type(part)
        assert A.depth(a.expr) <= max_depth
    assert ctl == random_controller(creature, np.random.default_rng(seed), min_depth,
                                    max_depth, name="gen", every=every)
    assert_round_trips(creature, ctl)


@settings(max_examples=examples(1000))
@given(gs.creatures(), seeds, st.integers(0, 12), st.integers(1, 3), st.integers(0, 3))
def test_ramped_half_and_half_population(creature, seed, n, min_depth, spread):
    max_depth = min_depth + spread
    pop = ramped_half_and_half(creature, np.random.default_rng(seed), n, min_depth, max_depth)
    assert len(pop) == n
    assert [c.name for c in pop] == [f"random{k}" for k in range(n)]
    ramp = spread + 1
    for k, ctl in enumerate(pop):
        check_controller(ctl, creature)
        depth = min_depth + k % ramp
        for a in ctl.assigns:
            if (k // ramp) % 2:  # full
                assert leaf_depths(a.expr) == {depth}
            else:
                assert A.depth(a.expr) <= depth
    again = ramped_half_and_half(creature, np.random.default_rng(seed), n, min_depth,
                                 max_depth)
    assert again == pop
    if pop:
        assert_round_trips(creature, *pop)


@settings(max_examples=examples(1000))
@given(gs.creatures(), seeds, st.integers(0, 10), st.integers(0, 30))
def test_random_sequences_are_canonical(creature, seed, min_length, extra):
    max_length = min_length + extra
    seq = random_sequence(creature, np.random.default_rng(seed), min_length, max_length,
                          every=0.25)
    table = A.OpTable.of(creature)
    assert seq.table == table
    assert min_length <= len(seq.codes) <= max_length
    assert all(type(c) is int and 0 <= c <= table.nop for c in seq.codes)
    check_controller(seq, creature)
    again = random_sequence(creature, np.random.default_rng(seed), min_length, max_length,
                            every=0.25)
    assert again.codes == seq.codes
    assert_round_trips(creature, seq)


# --- never dead-ends -----------------------------------------------------------------

@pytest.mark.parametrize("method", ["grow", "full"])
@pytest.mark.parametrize("t", list(Type))
def test_no_joints_never_dead_ends(method, t):
    assert not STICK.parts(A.Joint)
    for s in range(30):
        tree = random_tree(STICK, t, np.random.default_rng(s), 7, method)
        assert check_expr(tree, STICK) is t
        if method == "full":
            assert leaf_depths(tree) == {7}
        for _, node in A.walk(tree):
            assert not (isinstance(node, A.Sensor) and node.kind == "angle")


def test_full_trees_at_the_depth_limit_are_cut_by_size_not_refused():
    limits = Limits()  # depth 17: a full ternary tree would have millions of nodes
    tree = random_tree(WALKER, Type.NUM, np.random.default_rng(1), 17, "full", limits)
    assert check_expr(tree, WALKER) is Type.NUM
    assert A.size(tree) <= limits.max_size and A.depth(tree) <= 17


def test_body_without_active_components_gets_an_empty_controller():
    ctl = random_controller(ROCK, np.random.default_rng(0))
    assert ctl.assigns == ()
    check_controller(ctl, ROCK)
    pop = ramped_half_and_half(ROCK, np.random.default_rng(0), 3)
    assert len(pop) == 3  # duplicates are kept once no distinct one can be found
    seq = random_sequence(ROCK, np.random.default_rng(0), 5, 5)
    assert seq.codes == (0, 0, 0, 0, 0)  # only "nothing"
    check_controller(seq, ROCK)


def test_grow_and_full_and_every_depth_are_ramped_evenly():
    pop = ramped_half_and_half(WALKER, np.random.default_rng(0), 40, 2, 6)
    full = Counter()
    for k, ctl in enumerate(pop):
        if all(leaf_depths(a.expr) == {2 + k % 5} for a in ctl.assigns):
            full[2 + k % 5] += 1
    # 8 individuals per depth, 4 of them full (grow may happen to be full too at depth 2)
    assert all(full[d] >= 4 for d in range(3, 7))
    assert len({c.assigns for c in pop}) == 40  # unique


def test_grow_closes_branches_at_its_documented_rate():
    rng = np.random.default_rng(2)
    closed = total = 0
    for _ in range(400):
        tree = random_tree(WALKER, Type.NUM, rng, 3, "grow")
        for path, node in A.walk(tree):
            if len(path) == 1:  # depth 2: may close or open
                total += 1
                closed += not node.children
    assert abs(closed / total - GROW_TERMINAL) < 0.05


def test_constants_mix_the_actuator_and_angle_scales():
    rng = np.random.default_rng(4)
    values = [random_constant(rng) for _ in range(4000)]
    small = [v for v in values if abs(v) <= 2.0]
    assert 0.47 < len(small) / 4000 < 0.56  # half, plus the angle draws below 2
    assert min(values) >= -180.0 and max(values) <= 180.0
    assert all(str(v) != "-0.0" for v in values)


def test_nothing_has_probability_one_over_n_plus_one_in_random_sequences():
    table = A.OpTable.of(STICK)  # two claws: N = 4
    seq = random_sequence(STICK, np.random.default_rng(9), 8000, 8000, limits=Limits(
        max_length=8000))
    share = Counter(seq.codes)[table.nop] / 8000
    assert abs(share - 1 / 5) < 0.02


def test_bad_generation_arguments_are_errors():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="method"):
        random_tree(WALKER, Type.NUM, rng, 3, "half")
    with pytest.raises(ValueError, match="depth"):
        random_tree(WALKER, Type.NUM, rng, 0)
    with pytest.raises(ValueError, match="min_depth"):
        random_controller(WALKER, rng, 5, 2)
    with pytest.raises(ValueError, match="min_length"):
        random_sequence(WALKER, rng, 10, 5)
    with pytest.raises(ValueError, match="max_depth"):
        Limits(max_depth=0)
