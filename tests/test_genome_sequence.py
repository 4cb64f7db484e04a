"""Sequence-of-commands operators (seed chapter 6.3.1): properties and examples."""

from __future__ import annotations

import dataclasses
from collections import Counter

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl
import gpdsl.strategies as gs
from gpdsl.genome import Limits, cross_sequences, mutate_sequence, random_code
from gpdsl.genome.sequence import MUTATIONS, applicable_mutations
from gpdsl.syntax import ast as A
from gpdsl.types import check_controller
from tests.conftest import examples

seeds = st.integers(0, 2**32 - 1)

WALKER = """
creature walker {
    bone thigh (0, 20) -> (10, 10)
    bone shin (10, 10) -> (10, 0)
    joint knee thigh.end shin.start
    spring s1 thigh.mid shin.mid
    claw foot shin.end
    motor m1 knee
}
"""
ONE_CLAW = """
creature hand {
    bone palm (0, 10) -> (10, 10)
    claw grip palm.end
}
"""
STILL = """
creature still {
    bone rock (0, 10) -> (10, 10)
}
"""


def body(source: str, name: str) -> tuple[A.Creature, A.OpTable]:
    creature = gpdsl.parse(source).creature(name)
    assert creature is not None
    return creature, A.OpTable.of(creature)



@st.composite
def parents(draw: st.DrawFn) -> tuple[A.Creature, A.Sequence, A.Sequence]:
    creature = draw(gs.creatures())
    mom = draw(gs.sequences(creature, name="mom"))
    dad = draw(gs.sequences(creature, name="dad"))
    return creature, mom, dad


def snapshot(seq: A.Sequence) -> tuple[str, tuple[int, ...], A.OpTable]:
    return gpdsl.format(seq), seq.codes, seq.table


def assert_valid_child(child: A.Sequence, parent: A.Sequence, creature: A.Creature) -> None:
    table = A.OpTable.of(creature)
    assert child.table == table == parent.table
    assert all(type(c) is int and 0 <= c <= table.nop for c in child.codes)
    assert (child.name, child.creature, child.every) == (parent.name, parent.creature,
                                                          parent.every)
    check_controller(child, creature)


def assert_round_trips(creature: A.Creature, *children: A.Sequence) -> None:
    # Long names: the strategies' names have at most 8 characters, so no clash.
    renamed = [dataclasses.replace(c, name=f"child_number_{i}") for i, c in enumerate(children)]
    module = A.Module((creature, *renamed))
    assert gpdsl.parse(gpdsl.format(module)) == module
    gpdsl.check(module)


# --- crossover ---------------------------------------------------------------------

@settings(max_examples=examples(1000))
@given(parents(), seeds)
def test_crossover_children_are_valid_and_reproducible(family, seed):
    creature, mom, dad = family
    before = snapshot(mom), snapshot(dad)
    bro, sis = cross_sequences(mom, dad, np.random.default_rng(seed))
    assert (snapshot(mom), snapshot(dad)) == before
    assert_valid_child(bro, mom, creature)
    assert_valid_child(sis, dad, creature)
    again = cross_sequences(mom, dad, np.random.default_rng(seed))
    assert [s.codes for s in again] == [bro.codes, sis.codes]
    assert_round_trips(creature, bro, sis)


@settings(max_examples=examples(1000))
@given(parents(), seeds)
def test_crossover_is_one_point_and_conserves_op_codes(family, seed):
    _, mom, dad = family
    bro, sis = cross_sequences(mom, dad, np.random.default_rng(seed))
    assert Counter(mom.codes + dad.codes) == Counter(bro.codes + sis.codes)
    # Some cut i of mom and j of dad explains both children at once.
    m, d = mom.codes, dad.codes
    cuts = [
        (i, len(d) - (len(bro.codes) - i)) for i in range(len(m) + 1)
    ]
    assert any(
        0 <= j <= len(d) and bro.codes == m[:i] + d[j:] and sis.codes == d[:j] + m[i:]
        for i, j in cuts
    )


@settings(max_examples=examples(1000))
@given(parents(), seeds, st.integers(1, 50))
def test_crossover_respects_max_length(family, seed, max_length):
    _, mom, dad = family
    limits = Limits(max_length=max_length)
    bro, sis = cross_sequences(mom, dad, np.random.default_rng(seed), limits)
    for child, parent in ((bro, mom), (sis, dad)):
        assert len(child.codes) <= max_length or child is parent
        if len(parent.codes) <= max_length:
            assert len(child.codes) <= max_length


def test_crossover_of_empty_sequences_gives_empty_children():
    creature = gpdsl.parse(WALKER).creature("walker")
    table = A.OpTable.of(creature)
    empty = A.Sequence("e", "walker", table, ())
    bro, sis = cross_sequences(empty, empty, np.random.default_rng(0))
    assert bro.codes == sis.codes == ()


def test_crossover_can_change_lengths():
    creature = gpdsl.parse(WALKER).creature("walker")
    table = A.OpTable.of(creature)
    mom = A.Sequence("mom", "walker", table, (0, 1, 2, 3, 4, 5))
    dad = A.Sequence("dad", "walker", table, (6, 7))
    lengths = {len(cross_sequences(mom, dad, np.random.default_rng(s))[0].codes)
               for s in range(200)}
    assert lengths == set(range(0, 9))


def test_crossover_refuses_parents_of_different_bodies():
    module = gpdsl.parse(WALKER + ONE_CLAW)
    a = A.Sequence("a", "walker", A.OpTable.of(module.creature("walker")), (0,))
    b = A.Sequence("b", "hand", A.OpTable.of(module.creature("hand")), (0,))
    with pytest.raises(ValueError, match="different commands"):
        cross_sequences(a, b, np.random.default_rng(0))


# --- mutation ----------------------------------------------------------------------

def classify(parent: tuple[int, ...], child: tuple[int, ...]) -> set[str]:
    """Which of the four methods could have turned parent into child."""
    found = set()
    if len(child) == len(parent) + 1:
        if any(child[:i] + child[i + 1:] == parent for i in range(len(child))):
            found.add("create")
    elif len(child) == len(parent) - 1:
        if any(parent[:i] + parent[i + 1:] == child for i in range(len(parent))):
            found.add("destroy")
    elif len(child) == len(parent):
        diff = [i for i in range(len(parent)) if parent[i] != child[i]]
        if not diff or (len(diff) == 2 and child[diff[0]] == parent[diff[1]]
                        and child[diff[1]] == parent[diff[0]]):
            found.add("swap")
        if len(diff) == 1:
            found.add("flip")
    return found


@settings(max_examples=examples(1000))
@given(st.data(), seeds)
def test_mutation_children_are_valid_and_reproducible(data, seed):
    creature = data.draw(gs.creatures())
    seq = data.draw(gs.sequences(creature, name="mom"))
    before = snapshot(seq)
    child = mutate_sequence(seq, np.random.default_rng(seed))
    assert snapshot(seq) == before
    assert_valid_child(child, seq, creature)
    assert mutate_sequence(seq, np.random.default_rng(seed)).codes == child.codes
    assert classify(seq.codes, child.codes), (seq.codes, child.codes)
    assert_round_trips(creature, child)


@settings(max_examples=examples(1000))
@given(st.data(), seeds, st.sampled_from(MUTATIONS))
def test_each_forced_method_does_what_it_says(data, seed, method):
    creature = data.draw(gs.creatures())
    seq = data.draw(gs.sequences(creature))
    if method not in applicable_mutations(seq):
        with pytest.raises(ValueError, match="cannot"):
            mutate_sequence(seq, np.random.default_rng(seed), method=method)
        return
    child = mutate_sequence(seq, np.random.default_rng(seed), method=method)
    assert method in classify(seq.codes, child.codes)
    if method == "flip":
        assert child.codes != seq.codes  # a flip always changes its op-code
    assert_valid_child(child, seq, creature)


@settings(max_examples=examples(1000))
@given(st.data(), seeds, st.integers(1, 45))
def test_mutation_respects_max_length(data, seed, max_length):
    creature = data.draw(gs.creatures())
    seq = data.draw(gs.sequences(creature))
    limits = Limits(max_length=max_length)
    child = mutate_sequence(seq, np.random.default_rng(seed), limits)
    assert len(child.codes) <= max_length or child is seq
    if len(seq.codes) <= max_length:
        assert len(child.codes) <= max_length


def test_empty_sequence_always_grows_by_one_code():
    _, table = body(WALKER, "walker")
    empty = A.Sequence("e", "walker", table, ())
    for s in range(50):
        child = mutate_sequence(empty, np.random.default_rng(s))
        assert len(child.codes) == 1 and 0 <= child.codes[0] <= table.nop


def test_single_code_sequence_never_swaps():
    _, table = body(WALKER, "walker")
    one = A.Sequence("one", "walker", table, (3,))
    assert applicable_mutations(one) == ("destroy", "create", "flip")
    seen = Counter(len(mutate_sequence(one, np.random.default_rng(s)).codes)
                   for s in range(300))
    assert set(seen) == {0, 1, 2}  # destroy, flip, create all happen
    with pytest.raises(ValueError, match="cannot swap"):
        mutate_sequence(one, np.random.default_rng(0), method="swap")


def test_full_sequence_never_grows():
    _, table = body(WALKER, "walker")
    full = A.Sequence("full", "walker", table, (0, 1, 2, 3))
    limits = Limits(max_length=4)
    assert "create" not in applicable_mutations(full, limits)
    for s in range(100):
        assert len(mutate_sequence(full, np.random.default_rng(s), limits).codes) <= 4


def test_body_without_active_components_only_has_nothing():
    _, table = body(STILL, "still")
    assert len(table) == 0
    seq = A.Sequence("s", "still", table, (0, 0))
    assert applicable_mutations(seq) == ("swap", "destroy", "create")
    grown = mutate_sequence(seq, np.random.default_rng(0), method="create")
    assert grown.codes == (0, 0, 0) and table.nop == 0


def test_methods_are_chosen_uniformly():
    _, table = body(WALKER, "walker")
    seq = A.Sequence("s", "walker", table, (0, 1, 2, 3, 4, 5, 6))
    rng = np.random.default_rng(7)
    counts = Counter(len(mutate_sequence(seq, rng).codes) - len(seq.codes)
                     for _ in range(8000))
    # +1 create, -1 destroy, 0 swap or flip: 1/4, 1/4, 1/2
    assert abs(counts[1] / 8000 - 0.25) < 0.03
    assert abs(counts[-1] / 8000 - 0.25) < 0.03
    assert abs(counts[0] / 8000 - 0.5) < 0.03


def test_nothing_probability_of_a_new_code():
    _, table = body(ONE_CLAW, "hand")  # N = 2 valid codes
    rng = np.random.default_rng(11)
    draws = Counter(random_code(table, rng) for _ in range(9000))
    assert sorted(draws) == [0, 1, 2] and table.nop == 2
    for code in (0, 1, 2):
        assert abs(draws[code] / 9000 - 1 / 3) < 0.03


def test_flip_always_changes_and_reaches_nothing_with_probability_one_over_n():
    _, table = body(WALKER, "walker")  # N = 3 + 2 + 3 = 8
    assert len(table) == 8
    seq = A.Sequence("s", "walker", table, (5,))
    rng = np.random.default_rng(3)
    new = Counter(mutate_sequence(seq, rng, method="flip").codes[0] for _ in range(8000))
    assert 5 not in new and sorted(new) == [0, 1, 2, 3, 4, 6, 7, 8]
    assert abs(new[table.nop] / 8000 - 1 / 8) < 0.02
    nothing = A.Sequence("s", "walker", table, (table.nop,))
    flipped = {mutate_sequence(nothing, np.random.default_rng(s), method="flip").codes[0]
               for s in range(200)}
    assert flipped == set(range(8))  # from "nothing", always a valid command


def test_every_position_can_be_chosen():
    _, table = body(WALKER, "walker")
    parent = (0, 1, 2, 3, 4)  # distinct codes, so a destroy or flip shows where it hit
    seq = A.Sequence("s", "walker", table, parent)
    hit: dict[str, Counter] = {m: Counter() for m in MUTATIONS}
    for s in range(1500):
        method = MUTATIONS[s % 4]
        child = mutate_sequence(seq, np.random.default_rng(s), method=method).codes
        if method == "create":
            where = [i for i in range(len(child)) if child[:i] + child[i + 1:] == parent]
            hit[method][where[-1]] += 1  # a code equal to its neighbour: the rightmost
        elif method == "destroy":
            hit[method][next(i for i in range(5) if parent[:i] + parent[i + 1:] == child)] += 1
        else:
            for i in range(5):
                hit[method][i] += parent[i] != child[i]
    assert set(hit["create"]) == set(range(6))  # before each code, and at the end
    for method in ("destroy", "flip", "swap"):
        assert set(hit[method]) == set(range(5))
        assert min(hit[method].values()) > 0.5 * max(hit[method].values())


def test_unknown_method_is_an_error():
    _, table = body(WALKER, "walker")
    with pytest.raises(ValueError, match="unknown sequence mutation"):
        mutate_sequence(A.Sequence("s", "walker", table, (1,)), np.random.default_rng(0),
                        method="shuffle")


def test_limits_must_be_positive():
    with pytest.raises(ValueError, match="max_length"):
        Limits(max_length=0)
