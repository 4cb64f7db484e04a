"""Expression-tree operators (seed chapter 6.3.2): properties and examples."""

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
    Limits, cross_controllers, cross_trees, crossover_points, mutate_controller, mutate_tree,
)
from gpdsl.genome.tree import _mutate_node, _parts  # one node's mutation on its own
from gpdsl.genome.tree import lets_scope, refs_fit
from gpdsl.syntax import ast as A
from gpdsl.syntax.ast import Type
from gpdsl.types import check_controller, check_expr
from tests.conftest import examples

seeds = st.integers(0, 2**32 - 1)

WALKER = """
creature walker {
    bone thigh (0, 20) -> (10, 10)
    bone shin (10, 10) -> (10, 0)
    bone foot (10, 0) -> (15, 0)
    joint knee thigh.end shin.start
    joint ankle shin.end foot.start
    spring s1 thigh.mid shin.mid
    claw toe foot.end
    motor m1 knee
}
creature stick {
    bone only (0, 10) -> (10, 10)
    claw grip only.end
}
"""
MODULE = gpdsl.parse(WALKER)
CREATURE = MODULE.creature("walker")
STICK = MODULE.creature("stick")


def expr(text: str) -> A.Expr:
    return gpdsl.parse(f"controller t for walker {{ s1 = {text} }}").decls[0].assigns[0].expr


@st.composite
def tree_parents(draw: st.DrawFn) -> tuple[A.Creature, Type, A.Expr, A.Expr]:
    creature = draw(gs.creatures())
    t = draw(st.sampled_from(list(Type)))
    return (creature, t, draw(gs.expressions(creature, t)),
            draw(gs.expressions(creature, t)))


@st.composite
def controller_parents(draw: st.DrawFn) -> tuple[A.Creature, A.Controller, A.Controller]:
    creature = draw(gs.creatures())
    return (creature, draw(gs.controllers(creature, name="mom")),
            draw(gs.controllers(creature, name="dad")))


def labels(tree: A.Expr) -> Counter:
    """The multiset of nodes, each by what it is apart from its children."""
    return Counter(node._label() for _, node in A.walk(tree))


def kinds(tree: A.Expr) -> Counter:
    """The multiset of node kinds mutation must keep: a sensor's kind, an
    operator's signature or family."""
    def kind(node: A.Expr) -> tuple:
        if isinstance(node, A.Sensor):
            return ("Sensor", node.kind)
        if isinstance(node, A.Unary):
            return ("Unary", node.operand_type, node.type)
        if isinstance(node, A.Binary):
            return ("Binary", node.family)
        return (type(node).__name__, node.type)
    return Counter(kind(node) for _, node in A.walk(tree))


def fits(tree: A.Expr, limits: Limits) -> bool:
    return A.depth(tree) <= limits.max_depth and A.size(tree) <= limits.max_size


def assert_round_trips(creature: A.Creature, *children: A.Controller) -> None:
    # Long names: the strategies' names have at most 8 characters, so no clash.
    renamed = [dataclasses.replace(c, name=f"child_number_{i}") for i, c in enumerate(children)]
    module = A.Module((creature, *renamed))
    assert gpdsl.parse(gpdsl.format(module)) == module
    gpdsl.check(module)


# --- tree crossover ----------------------------------------------------------------

@settings(max_examples=examples(1000))
@given(tree_parents(), seeds)
def test_tree_crossover_swaps_one_typed_edge(family, seed):
    creature, t, mom, dad = family
    before = A.dump(mom), A.dump(dad)
    bro, sis = cross_trees(mom, dad, np.random.default_rng(seed))
    assert (A.dump(mom), A.dump(dad)) == before
    assert check_expr(bro, creature) is t and check_expr(sis, creature) is t
    again = cross_trees(mom, dad, np.random.default_rng(seed))
    assert A.dump(again[0]) == A.dump(bro) and A.dump(again[1]) == A.dump(sis)

    cut = crossover_points(mom, dad, np.random.default_rng(seed))
    if cut is None:
        assert bro is mom and sis is dad
        mom_types = {n.type for p, n in A.walk(mom) if p}
        dad_types = {n.type for p, n in A.walk(dad) if p}
        assert not mom_types or not mom_types <= dad_types
        return
    pm, pd = cut
    assert pm and pd  # edges, never the root
    sub_m, sub_d = A.get(mom, pm), A.get(dad, pd)
    assert sub_m.type is sub_d.type
    # The parents here are small, so the default limits never bind.
    assert bro == A.replace(mom, pm, sub_d) and sis == A.replace(dad, pd, sub_m)
    assert Counter([A.get(bro, pm), A.get(sis, pd)]) == Counter([sub_d, sub_m])
    assert labels(mom) + labels(dad) == labels(bro) + labels(sis)


@settings(max_examples=examples(1000))
@given(tree_parents(), seeds, st.integers(1, 8), st.integers(1, 40))
def test_tree_crossover_respects_limits(family, seed, max_depth, max_size):
    _, _, mom, dad = family
    limits = Limits(max_depth=max_depth, max_size=max_size)
    bro, sis = cross_trees(mom, dad, np.random.default_rng(seed), limits)
    for child, parent in ((bro, mom), (sis, dad)):
        assert fits(child, limits) or child is parent
        if fits(parent, limits):
            assert fits(child, limits)


def test_tree_crossover_without_a_compatible_edge_copies():
    mom = expr("sin(1.0)")  # its only edge holds a Num
    only_bool = gpdsl.parse("controller t for walker { toe = not true }").decls[0].assigns[0].expr
    assert crossover_points(mom, only_bool, np.random.default_rng(0)) is None
    bro, sis = cross_trees(mom, only_bool, np.random.default_rng(0))
    assert bro is mom and sis is only_bool
    leaf = expr("1.0")  # a lone node has no edge
    dad = expr("angle(knee) * 2.0")
    assert cross_trees(leaf, dad, np.random.default_rng(0)) == (leaf, dad)


def test_tree_crossover_example():
    mom = expr("angle(knee) + 1.0")
    dad = expr("if contact(foot) then 5.0 else elevation(shin)")
    seen = set()
    for s in range(200):
        bro, sis = cross_trees(mom, dad, np.random.default_rng(s))
        seen.add((gpdsl.format(bro).strip(), gpdsl.format(sis).strip()))
    # Mom's edges hold Nums only, so dad's Bool condition is never taken.
    assert seen == {
        ("5.0 + 1.0", "if contact(foot) then angle(knee) else elevation(shin)"),
        ("elevation(shin) + 1.0", "if contact(foot) then 5.0 else angle(knee)"),
        ("angle(knee) + 5.0", "if contact(foot) then 1.0 else elevation(shin)"),
        ("angle(knee) + elevation(shin)", "if contact(foot) then 5.0 else 1.0"),
    }


# --- controller crossover (Algorithm 4) --------------------------------------------

@settings(max_examples=examples(1000))
@given(controller_parents(), seeds)
def test_controller_crossover_crosses_each_component_with_itself(family, seed):
    creature, mom, dad = family
    before = gpdsl.format(mom), gpdsl.format(dad)
    bro, sis = cross_controllers(mom, dad, np.random.default_rng(seed))
    assert (gpdsl.format(mom), gpdsl.format(dad)) == before
    check_controller(bro, creature)
    check_controller(sis, creature)
    assert (bro.name, bro.every, sis.name, sis.every) == (mom.name, mom.every, dad.name,
                                                          dad.every)
    assert cross_controllers(mom, dad, np.random.default_rng(seed)) == (bro, sis)
    # Algorithm 4: CrossTrees on each component's pair, in order, one generator.
    rng = np.random.default_rng(seed)
    for a in mom.assigns:
        b, s = cross_trees(a.expr, dad.tree(a.target), rng)
        # a child whose graft names a let its parent lacks keeps its parent's tree
        kept = refs_fit(b, lets_scope(mom)), refs_fit(s, lets_scope(dad))
        b = b if kept[0] else a.expr
        s = s if kept[1] else dad.tree(a.target)
        assert bro.tree(a.target) == b and sis.tree(a.target) == s
        # never a node from another component's trees
        both = labels(a.expr) + labels(dad.tree(a.target))
        if all(kept):
            assert both == labels(bro.tree(a.target)) + labels(sis.tree(a.target))
        else:
            assert labels(bro.tree(a.target)) <= both and labels(sis.tree(a.target)) <= both
    assert (bro.lets, sis.lets) == (mom.lets, dad.lets)
    assert_round_trips(creature, bro, sis)


@settings(max_examples=examples(1000))
@given(controller_parents(), seeds, st.integers(1, 8), st.integers(1, 30))
def test_controller_crossover_respects_limits(family, seed, max_depth, max_size):
    _, mom, dad = family
    limits = Limits(max_depth=max_depth, max_size=max_size)
    bro, sis = cross_controllers(mom, dad, np.random.default_rng(seed), limits)
    for child, parent in ((bro, mom), (sis, dad)):
        for a in parent.assigns:
            tree = child.tree(a.target)
            assert fits(tree, limits) or tree is a.expr
            if fits(a.expr, limits):
                assert fits(tree, limits)


def test_controller_crossover_refuses_mismatched_parents():
    a = gpdsl.parse("controller a for walker { s1 = 1.0 toe = true m1 = 2.0 }").decls[0]
    b = gpdsl.parse("controller b for walker { s1 = 1.0 toe = true }").decls[0]
    with pytest.raises(ValueError, match="one tree per component"):
        cross_controllers(a, b, np.random.default_rng(0))


# --- mutation ----------------------------------------------------------------------

@settings(max_examples=examples(1000))
@given(tree_parents(), seeds, st.sampled_from([0.0, 0.05, 0.2, 0.5, 1.0]))
def test_tree_mutation_keeps_type_size_depth_and_kinds(family, seed, p_mut):
    creature, t, tree, _ = family
    before = A.dump(tree)
    child = mutate_tree(tree, creature, np.random.default_rng(seed), p_mut)
    assert A.dump(tree) == before
    assert check_expr(child, creature) is t
    assert A.size(child) == A.size(tree) and A.depth(child) == A.depth(tree)
    assert kinds(child) == kinds(tree)
    assert A.dump(mutate_tree(tree, creature, np.random.default_rng(seed), p_mut)) == \
        A.dump(child)
    if p_mut == 0.0:
        assert child is tree
    small = Limits(max_depth=4, max_size=12)
    limited = mutate_tree(tree, creature, np.random.default_rng(seed), p_mut, small)
    assert A.dump(limited) == A.dump(child)  # same draws, and never over a limit it met
    if fits(tree, small):
        assert fits(limited, small)


@settings(max_examples=examples(1000))
@given(controller_parents(), seeds, st.sampled_from([0.0, 0.1, 0.3, 1.0]))
def test_controller_mutation_is_well_typed_and_reproducible(family, seed, p_mut):
    creature, ctl, _ = family
    before = gpdsl.format(ctl)
    child = mutate_controller(ctl, creature, np.random.default_rng(seed), p_mut)
    assert gpdsl.format(ctl) == before
    check_controller(child, creature)
    assert child == mutate_controller(ctl, creature, np.random.default_rng(seed), p_mut)
    assert [a.target for a in child.assigns] == [a.target for a in ctl.assigns]
    assert [lt.name for lt in child.lets] == [lt.name for lt in ctl.lets]
    rng = np.random.default_rng(seed)
    for lt in ctl.lets:  # the let bodies first, then the trees
        assert child.let(lt.name).expr == mutate_tree(lt.expr, creature, rng, p_mut)
    for a in ctl.assigns:
        assert child.tree(a.target) == mutate_tree(a.expr, creature, rng, p_mut)
    assert_round_trips(creature, child)


def test_every_node_mutates_at_p_one():
    tree = expr("if contact(thigh) then angle(knee) else 2.0")
    for s in range(100):
        got = mutate_tree(tree, CREATURE, np.random.default_rng(s), 1.0)
        assert isinstance(got, A.If)
        # then and else swapped, each mutated: the constant changed value,
        # the joint angle points to the other joint, the contact to another bone.
        assert isinstance(got.then, A.Num) and got.then.value != 2.0
        assert got.orelse == A.Sensor("angle", ("ankle",))
        assert got.cond.kind == "contact" and got.cond.args[0] in ("shin", "foot")


def test_variables_point_to_another_part_of_the_same_kind():
    for text, kind, others in (("elevation(shin)", "elevation", {"thigh", "foot"}),
                               ("angle(knee)", "angle", {"ankle"})):
        tree = expr(text)
        seen = {mutate_tree(tree, CREATURE, np.random.default_rng(s), 1.0).args[0]
                for s in range(100)}
        kinds_seen = {mutate_tree(tree, CREATURE, np.random.default_rng(s), 1.0).kind
                      for s in range(100)}
        assert seen == others and kinds_seen == {kind}
    lonely = gpdsl.parse("controller t for stick { grip = contact(only) }").decls[0]
    assert mutate_controller(lonely, STICK, np.random.default_rng(0), 1.0) == lonely


def test_constants_take_new_values_and_booleans_flip():
    values = [mutate_tree(expr("2.0"), CREATURE, np.random.default_rng(s), 1.0).value
              for s in range(400)]
    assert 2.0 not in values and len(set(values)) > 300
    assert all(-180.0 <= v <= 180.0 and v == round(v, 2) for v in values)
    small = [v for v in values if abs(v) <= 2.0]
    assert 120 < len(small) < 280  # about half from the actuator scale [-2, 2]
    flipped = gpdsl.parse("controller t for walker { toe = true }").decls[0].assigns[0].expr
    assert mutate_tree(flipped, CREATURE, np.random.default_rng(0), 1.0) == A.Bool(False)


def test_unary_operators_change_within_their_signature():
    seen = Counter(mutate_tree(expr("sin(1.5)"), CREATURE, np.random.default_rng(s), 1.0).op
                   for s in range(300))
    assert set(seen) == set(A.UNARY_NUM_OPS) - {"sin"}
    not_tree = gpdsl.parse("controller t for walker { toe = not true }").decls[0].assigns[0].expr
    got = mutate_tree(not_tree, CREATURE, np.random.default_rng(0), 1.0)
    assert got == A.Unary("not", A.Bool(False))  # not stays, its operand flips


def test_binary_operators_change_within_their_family_and_or_swap():
    rng_seeds = range(600)
    tree = A.Binary("+", A.Sensor("angle", ("knee",)), A.Sensor("elevation", ("foot",)))
    outcomes = Counter()
    for s in rng_seeds:
        # p_mut = 1 would also move the sensors; mutate the root alone.
        got = _mutate_node(tree, np.random.default_rng(s), _parts(CREATURE))
        assert got.op in A.ARITH_OPS
        swapped = got.left == tree.right and got.right == tree.left
        assert swapped or (got.left == tree.left and got.right == tree.right)
        outcomes[(got.op != "+", swapped)] += 1
    assert set(outcomes) == {(True, False), (False, True), (True, True)}
    for key in outcomes:
        assert abs(outcomes[key] / 600 - 1 / 3) < 0.07
    for op, family in (("<", A.COMPARE_OPS), ("xor", A.LOGIC_OPS)):
        text = "1.0 < 2.0" if op == "<" else "true xor false"
        t = gpdsl.parse(f"controller t for walker {{ toe = {text} }}").decls[0].assigns[0].expr
        ops = {mutate_tree(t, CREATURE, np.random.default_rng(s), 1.0).op for s in range(100)}
        assert ops == set(family)  # the old op only when the operands swapped alone


def test_if_swaps_its_branches():
    tree = expr("if contact(thigh) then angle(knee) else 2.0")
    got = _mutate_node(tree, np.random.default_rng(0), _parts(CREATURE))
    assert got == expr("if contact(thigh) then 2.0 else angle(knee)")


def test_mutation_rate_is_per_node():
    tree = expr(" + ".join(f"{i}.0" for i in range(1, 201)))  # 200 distinct constants
    child = mutate_tree(tree, CREATURE, np.random.default_rng(5), 0.1)
    old = {float(i) for i in range(1, 201)}
    changed = sum(1 for _, n in A.walk(child) if isinstance(n, A.Num) and n.value not in old)
    assert 8 < changed < 35  # about 10% of them


def test_bad_mutation_probability_is_an_error():
    with pytest.raises(ValueError, match="p_mut"):
        mutate_tree(expr("1.0"), CREATURE, np.random.default_rng(0), 1.5)
