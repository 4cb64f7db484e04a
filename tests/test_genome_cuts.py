"""The crossover variants of gpdsl.genome.tree.Cuts: properties for every
combination, at the ci profile's counts, and examples of what each changes."""

from __future__ import annotations

import itertools
from pathlib import Path
from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl
from gpdsl.genome import CHAPTER_CUTS, Cuts, Limits, cross_controllers, cross_trees
from gpdsl.genome.tree import crossover_points
from gpdsl.syntax import ast as A
from gpdsl.types import check_controller, check_expr
from tests.conftest import examples
from tests.test_genome_tree import controller_parents, expr, fits, labels, tree_parents

WALKER_SRC = open(Path(__file__).resolve().parent.parent / "creatures" / "walker.gp",
                  encoding="utf-8").read()
ALL_CUTS = [Cuts(root, shared, internal) for root, shared, internal in itertools.product(
    (False, True), (False, True), (None, 0.0, 0.9, 1.0))]
cuts = st.sampled_from(ALL_CUTS)
seeds = st.integers(0, 2**32 - 1)


@settings(max_examples=examples(1000))
@given(tree_parents(), seeds, cuts)
def test_every_variant_swaps_one_typed_subtree(family, seed, variant):
    creature, t, mom, dad = family
    before = A.dump(mom), A.dump(dad)
    bro, sis = cross_trees(mom, dad, np.random.default_rng(seed), cuts=variant)
    assert (A.dump(mom), A.dump(dad)) == before  # parents unchanged
    assert check_expr(bro, creature) is t and check_expr(sis, creature) is t
    again = cross_trees(mom, dad, np.random.default_rng(seed), cuts=variant)
    assert (again[0], again[1]) == (bro, sis)
    cut = crossover_points(mom, dad, np.random.default_rng(seed), variant)
    if cut is None:
        assert bro is mom and sis is dad
        return
    pm, pd = cut
    if not variant.root:
        assert pm and pd
    sub_m, sub_d = A.get(mom, pm), A.get(dad, pd)
    assert sub_m.type is sub_d.type
    assert bro == A.replace(mom, pm, sub_d) and sis == A.replace(dad, pd, sub_m)
    assert labels(mom) + labels(dad) == labels(bro) + labels(sis)


@settings(max_examples=examples(1000))
@given(tree_parents(), seeds, cuts, st.integers(1, 8), st.integers(1, 40))
def test_every_variant_keeps_the_limits(family, seed, variant, max_depth, max_size):
    _, _, mom, dad = family
    limits = Limits(max_depth=max_depth, max_size=max_size)
    bro, sis = cross_trees(mom, dad, np.random.default_rng(seed), limits, variant)
    for child, parent in ((bro, mom), (sis, dad)):
        assert fits(child, limits) or child is parent
        if fits(parent, limits):
            assert fits(child, limits)


@settings(max_examples=examples(1000))
@given(controller_parents(), seeds, cuts)
def test_every_variant_crosses_each_component_with_itself(family, seed, variant):
    creature, mom, dad = family
    before = gpdsl.format(mom), gpdsl.format(dad)
    bro, sis = cross_controllers(mom, dad, np.random.default_rng(seed), cuts=variant)
    assert (gpdsl.format(mom), gpdsl.format(dad)) == before
    check_controller(bro, creature)
    check_controller(sis, creature)
    for a in mom.assigns:
        if (labels(a.expr) + labels(dad.tree(a.target))
                != labels(bro.tree(a.target)) + labels(sis.tree(a.target))):
            # only when a child's graft named a let it lacks: it kept its parent's tree
            assert bro.tree(a.target) is a.expr or sis.tree(a.target) is dad.tree(a.target)


ACROSS = [Cuts(c.root, c.shared, c.internal, across=True) for c in ALL_CUTS]


@settings(max_examples=examples(1000))
@given(controller_parents(), seeds, st.sampled_from(ACROSS), st.integers(1, 8),
       st.integers(1, 40))
def test_across_components_children_are_typed_parents_unchanged_limits_kept(
        family, seed, variant, max_depth, max_size):
    creature, mom, dad = family
    limits = Limits(max_depth=max_depth, max_size=max_size)
    before = gpdsl.format(mom), gpdsl.format(dad)
    bro, sis = cross_controllers(mom, dad, np.random.default_rng(seed), limits, variant)
    assert (gpdsl.format(mom), gpdsl.format(dad)) == before  # parents unchanged
    check_controller(bro, creature)
    check_controller(sis, creature)
    assert [a.target for a in bro.assigns] == [a.target for a in mom.assigns]
    assert [a.target for a in sis.assigns] == [a.target for a in dad.assigns]
    assert (bro.every, sis.every) == (mom.every, dad.every)
    for child, parent in ((bro, mom), (sis, dad)):
        for a in child.assigns:
            own = parent.tree(a.target)
            assert fits(a.expr, limits) or a.expr is own
            if fits(own, limits):
                assert fits(a.expr, limits)
            # Each tree keeps its root's type: the component's type (the trees
            # may read lets, so the controller's check above is what types them).
            assert a.expr.type is own.type
    again = cross_controllers(mom, dad, np.random.default_rng(seed), limits, variant)
    assert again == (bro, sis)


def test_across_components_spreads_a_condition_to_other_components():
    module = gpdsl.parse(WALKER_SRC + """
controller mom for walker {
    fl = 1.0  fr = 1.0  bl = 1.0  br = 1.0
    fl_foot = true  fr_foot = true  bl_foot = true  br_foot = true
}
controller dad for walker {
    fl = 1.0  fr = 1.0  bl = 1.0  br = 1.0
    fl_foot = angle(fl_hip) < -90.0  fr_foot = false  bl_foot = false  br_foot = false
}
""")
    mom, dad = module.find("mom"), module.find("dad")
    spread = {"within": set(), "across": set()}
    for seed in range(200):
        for name, variant in (("within", Cuts(root=True)), ("across", Cuts(root=True,
                                                                          across=True))):
            bro, _ = cross_controllers(mom, dad, np.random.default_rng(seed), cuts=variant)
            spread[name] |= {a.target for a in bro.assigns if "angle" in gpdsl.format(a.expr)}
    # Within components, only fl_foot can ever receive dad's condition; across
    # components, every claw's tree does (and the springs' its Num sensor).
    assert spread["within"] == {"fl_foot"}
    assert {"fl_foot", "fr_foot", "bl_foot", "br_foot"} <= spread["across"]


@settings(max_examples=examples(1000))
@given(tree_parents(), seeds, st.booleans(), st.sampled_from([None, 0.9]))
def test_shared_cuts_give_up_only_when_the_trees_share_no_type(family, seed, root, internal):
    _, _, mom, dad = family
    variant = Cuts(root=root, shared=True, internal=internal)
    start = 0 if root else 1
    mom_types = {n.type for i, (_, n) in enumerate(A.walk(mom)) if i >= start}
    dad_types = {n.type for i, (_, n) in enumerate(A.walk(dad)) if i >= start}
    cut = crossover_points(mom, dad, np.random.default_rng(seed), variant)
    assert (cut is None) == (not (mom_types & dad_types))


def test_the_chapter_gives_up_where_shared_cuts_do_not():
    mom = expr("if contact(foot) then 1.0 else 2.0")  # edges: a Bool and two Nums
    dad = expr("sin(angle(knee))")  # edges: Nums only
    gave_up = sum(crossover_points(mom, dad, np.random.default_rng(s)) is None
                  for s in range(300))
    assert 60 < gave_up < 140  # mom's Bool edge, one time in three
    shared = Cuts(shared=True)
    assert all(crossover_points(mom, dad, np.random.default_rng(s), shared) is not None
               for s in range(300))


def test_root_crossover_includes_the_root_and_changes_root_kinds():
    mom = expr("angle(knee) + 1.0")
    dad = expr("if contact(foot) then 5.0 else elevation(shin)")
    variant = Cuts(root=True)
    cuts_seen = Counter()
    roots = set()
    for s in range(400):
        pm, pd = crossover_points(mom, dad, np.random.default_rng(s), variant)
        cuts_seen[(pm == (), pd == ())] += 1
        bro, sis = cross_trees(mom, dad, np.random.default_rng(s), cuts=variant)
        roots.add(type(bro).__name__)
    assert cuts_seen[(True, True)] > 0  # a whole-tree exchange
    assert cuts_seen[(True, False)] > 0 and cuts_seen[(False, True)] > 0
    assert {"Binary", "If", "Num", "Sensor"} <= roots  # bro's root kind changes
    # A one-node tree takes part at all only through its root.
    leaf = expr("1.0")
    assert crossover_points(leaf, dad, np.random.default_rng(0)) is None
    bro, sis = cross_trees(leaf, dad, np.random.default_rng(0), cuts=variant)
    assert (bro, sis) != (leaf, dad)


@pytest.mark.parametrize("internal, want_inner", [(1.0, True), (0.0, False)])
def test_koza_bias_picks_internal_or_leaf_cuts(internal, want_inner):
    mom = expr("(angle(knee) + 1.0) * (elevation(shin) - 2.0)")
    dad = expr("sin(angle(ankle)) / (3.0 + elevation(foot))")
    variant = Cuts(internal=internal)
    for s in range(200):
        pm, pd = crossover_points(mom, dad, np.random.default_rng(s), variant)
        assert bool(A.get(mom, pm).children) is want_inner
        assert bool(A.get(dad, pd).children) is want_inner


def test_koza_bias_at_ninety_percent():
    mom = expr(" + ".join(f"{i}.0" for i in range(1, 21)))  # 19 internal, 20 leaves
    inner = 0
    for s in range(1000):
        pm, _ = crossover_points(mom, mom, np.random.default_rng(s), Cuts(internal=0.9))
        inner += bool(A.get(mom, pm).children)
    assert 860 < inner < 940
    uniform = sum(bool(A.get(mom, crossover_points(mom, mom, np.random.default_rng(s))[0])
                       .children) for s in range(1000))
    assert 400 < uniform < 560  # 18 of 38 edges are internal


def test_chapter_cuts_draw_as_gpdsl_0_1_did():
    # Resumed runs of gpdsl 0.1 depend on it: the chapter's rule, the same draws.
    mom = expr("if contact(foot) then angle(knee) * 2.0 else sin(elevation(shin))")
    dad = expr("angle(ankle) - (if contact(thigh) then 1.0 else 3.0)")
    for s in range(100):
        rng = np.random.default_rng(s)
        m_nodes = [n for _, n in A.walk(mom)]
        km = int(rng.integers(1, len(m_nodes)))
        want = m_nodes[km].type
        d_nodes = list(A.walk(dad))
        compatible = [k for k in range(1, len(d_nodes)) if d_nodes[k][1].type is want]
        expected = None
        if compatible:
            kd = compatible[int(rng.integers(len(compatible)))]
            expected = (list(A.walk(mom))[km][0], d_nodes[kd][0])
        assert crossover_points(mom, dad, np.random.default_rng(s), CHAPTER_CUTS) == expected


def test_internal_must_be_a_probability():
    with pytest.raises(ValueError, match="probability"):
        Cuts(internal=1.5)
