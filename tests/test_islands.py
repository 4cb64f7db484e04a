"""Islands (issue 18, item 2): one population bred as several groups that breed
among themselves and pass their best around a ring every few generations."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl.strategies as gs
from gpdsl.evolution import rundir as R
from gpdsl.evolution.breed import Individual, Tally, canonical, next_generation, normalise
from gpdsl.evolution.engine import evolve
from gpdsl.evolution.islands import blocks, migrates
from gpdsl.evolution.options import CHAPTER, Options, OptionError
from gpdsl.syntax import ast as A
from tests.conftest import examples
from tests.evolve_support import SMALL, write_program


@settings(max_examples=examples(500))
@given(st.integers(1, 500), st.integers(1, 40))
def test_blocks_cover_the_population_in_order_and_evenly(n: int, k: int) -> None:
    parts = blocks(n, k)
    assert len(parts) == k
    assert [i for b in parts for i in b] == list(range(n))
    sizes = [len(b) for b in parts]
    assert max(sizes) - min(sizes) <= 1 and sizes == sorted(sizes, reverse=True)


@st.composite
def _island_case(draw: st.DrawFn) -> tuple[A.Creature, list[Individual], Options, int, int]:
    creature = draw(gs.creatures(max_bones=3))
    islands = draw(st.integers(2, 4))
    elitism = draw(st.integers(0, 2))
    migrants = draw(st.integers(1, 2))
    n = islands * (elitism + migrants + 2) + draw(st.integers(0, 5))
    genome = draw(st.sampled_from(["tree", "sequence"]))
    strategy: st.SearchStrategy[A.Controller | A.Sequence] = (
        gs.controllers(creature, max_size=8) if genome == "tree"
        else gs.sequences(creature, max_length=8))
    pop = []
    for i in range(n):
        g = normalise(draw(strategy), creature)
        fitness = draw(st.sampled_from([-1e6, 0.0, 1.5]) | st.floats(-100, 100))
        pop.append(Individual(R.individual_name(0, i), g, canonical(g), "random", (),
                              fitness=fitness, invalid="exploded" if fitness == -1e6 else None))
    options = Options(population=n, elitism=elitism, islands=islands, migrants=migrants,
                      migration_interval=draw(st.integers(1, 4)),
                      tournament=draw(st.integers(1, 3)))
    return creature, pop, options, draw(st.integers(1, 12)), draw(st.integers(0, 2**32))


@settings(max_examples=examples(300))
@given(_island_case())
def test_islands_breed_apart_and_migrants_come_from_the_island_before(
        case: tuple[A.Creature, list[Individual], Options, int, int]) -> None:
    creature, pop, options, generation, seed = case
    texts = [ind.text for ind in pop]
    names = [R.individual_name(generation, i) for i in range(options.population)]
    kids = next_generation(pop, creature, options, np.random.default_rng(seed), names,
                           Tally(), generation=generation)
    again = next_generation(pop, creature, options, np.random.default_rng(seed), names,
                            generation=generation)
    assert [ind.text for ind in pop] == texts  # parents unchanged
    assert [(k.text, k.op, k.parents) for k in kids] == \
        [(k.text, k.op, k.parents) for k in again]  # same seed, same children
    assert [k.name for k in kids] == names
    parts = blocks(len(pop), options.islands)
    island_of = {pop[i].name: k for k, b in enumerate(parts) for i in b}
    for k, b in enumerate(parts):
        here = [kids[i] for i in b]
        for kid in here:
            homes = {island_of[p] for p in kid.parents}
            if kid.op == "migrant":
                assert homes == {(k - 1) % options.islands}
                source = next(p for p in pop if p.name == kid.parents[0])
                assert kid.text == source.text and source.invalid is None
            else:
                assert homes == {k}, (kid.op, kid.parents)
        migrants = [kid for kid in here if kid.op == "migrant"]
        if migrates(options, generation):
            before = [pop[i] for i in parts[k - 1]]
            valid = {p.text for p in before if p.invalid is None}
            assert len(migrants) == min(options.migrants, len(valid))
            best = max((p for p in before if p.invalid is None), key=lambda p: p.fitness,
                       default=None)
            if best is not None:
                assert migrants[0].text == best.text or \
                    next(p for p in pop if p.name == migrants[0].parents[0]).fitness \
                    == best.fitness
        else:
            assert migrants == []
        elites = [kid for kid in here if kid.op == "elite"]
        assert here[:len(elites)] == elites  # elites first, then migrants, then children


def test_migration_happens_every_interval_only_with_islands() -> None:
    four = Options(population=40, islands=4, migration_interval=5)
    assert [g for g in range(16) if migrates(four, g)] == [5, 10, 15]
    assert not any(migrates(Options(population=40), g) for g in range(16))


@pytest.mark.parametrize(("options", "message"), [
    ({"islands": 0}, "islands must be between 1 and 999"),
    ({"islands": 20, "population": 40}, "islands (20) leaves 2 individuals an island"),
    ({"migration_interval": 0}, "migration_interval must be at least 1"),
    ({"migrants": 0}, "migrants must be at least 1"),
])
def test_bad_island_options_are_refused(options: dict, message: str) -> None:
    with pytest.raises(OptionError, match=message.replace("(", r"\(").replace(")", r"\)")):
        Options(**options)


@pytest.mark.parametrize(("keys", "off"), [
    (("clock",), False), (("lets",), False),
    (("islands", "migration_interval", "migrants"), 1),
])
def test_options_beyond_the_chapter_are_off_for_it_and_for_old_runs(keys: tuple[str, ...],
                                                                    off: object) -> None:
    """--clock, --lets and --islands: the chapter's value, and what a run.json
    written before the option existed is read with (as if it were never there)."""
    old = Options().for_genome("tree").to_json()
    for key in keys:
        del old[key]
    assert getattr(Options.from_json(old), keys[0]) == off == CHAPTER[keys[0]]
    assert getattr(Options().for_genome("sequence"), keys[0]) == off


def test_a_run_with_islands_records_migrants_and_resumes_identically(tmp_path: Path) -> None:
    program = write_program(tmp_path)
    opts = {**SMALL, "population": 12, "generations": 5}
    whole, part = tmp_path / "whole", tmp_path / "part"
    evolve(program, "walker", "tree", out=whole, workers=1, islands=2, migration_interval=2,
           **opts)
    lineage = [json.loads(line) for line in
               R.lineage_path(whole, 2).read_text(encoding="utf-8").splitlines()]
    assert sum(e["op"] == "migrant" for e in lineage) == 2
    assert not any(json.loads(line)["op"] == "migrant" for line in
                   R.lineage_path(whole, 3).read_text(encoding="utf-8").splitlines())
    evolve(program, "walker", "tree", out=part, workers=1, islands=2, migration_interval=2,
           **{**opts, "generations": 3})
    subprocess.run([sys.executable, "-m", "gpdsl", "evolve", "--resume", str(part),
                    "--generations", "5", "-q", "--workers", "1"], check=True)
    from tests.evolve_support import snapshot

    assert snapshot(part) == snapshot(whole)
