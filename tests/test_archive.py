"""Stepping stones (issue 18, item 2): behaviour measures of every evaluation,
and a MAP-Elites archive over them (pyribs) that parents are drawn from."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl
import gpdsl.strategies as gs
from gpdsl.evolution import rundir as R
from gpdsl.evolution.archive import CELLS, Archive
from gpdsl.evolution.breed import Individual, canonical, next_generation, normalise
from gpdsl.evolution.engine import evolve
from gpdsl.evolution.options import CHAPTER, Options, OptionError
from gpdsl.world.behaviour import MEASURES
from gpdsl.world.simulate import evaluate
from tests.conftest import examples
from tests.evolve_support import SMALL, snapshot, write_program
from tests.world_support import example

pytest.importorskip("ribs")

# --- the measures ---------------------------------------------------------------------


def test_the_measures_tell_the_walkers_gaits_apart_and_repeat_exactly() -> None:
    m = example("walker")
    creature = m.creature("walker")
    seen = {}
    for name in ("trot", "march", "pace"):
        r = evaluate(creature, m.find(name))
        assert r.measures is not None and len(r.measures) == len(MEASURES)
        height, contact = r.measures
        assert 0.5 < height < 1.2 and 0.0 < contact < 1.0
        assert evaluate(creature, m.find(name)).measures == r.measures
        assert r.to_dict()["measures"] == dict(zip(MEASURES, r.measures))
        seen[name] = r.measures
    # One archive cell each: the archive keeps all three.
    archive = Archive()
    assert len({archive.cell(m) for m in seen.values()}) == 3


def test_a_creature_that_lies_still_has_every_bone_on_the_floor() -> None:
    m = gpdsl.check(gpdsl.parse(
        "creature plank {\n    bone a (0.0, 0.0) -> (40.0, 0.0)\n"
        "    bone b (40.0, 0.0) -> (80.0, 0.0)\n    joint j a.end b.start\n"
        "    spring s a.mid b.mid\n}\n"
        "controller still for plank {\n    s = 0.0\n}\n"))
    r = evaluate(m.creature("plank"), m.find("still"))
    assert r.measures is not None
    height, contact = r.measures
    assert contact == 1.0 and math.isclose(height, 1.0, abs_tol=0.05)


def test_an_invalid_evaluation_has_no_measures(monkeypatch: pytest.MonkeyPatch) -> None:
    import os

    from gpdsl.world import actuators as act

    monkeypatch.setattr(act, "CLAW_STRENGTH", math.inf)  # the glitch the guard catches
    m = gpdsl.check(gpdsl.load(os.path.join(os.path.dirname(__file__), "data",
                                            "adversarial.gp")))
    r = evaluate(m.creature("aframe"), m.find("fell"))
    assert r.exploded and r.measures is None and r.to_dict()["measures"] is None


# --- the archive ------------------------------------------------------------------------


_TROT = example("walker").find("trot")


def _ind(i: int, fitness: float, measures: tuple[float, float] | None,
         invalid: str | None = None) -> Individual:
    return Individual(f"g0000i{i:04d}", _TROT, f"text {i}", "random", (), fitness=fitness,
                      invalid=invalid, measures=measures)


measure = st.tuples(st.floats(-0.5, 3.0, allow_nan=False), st.floats(-0.2, 1.2,
                                                                     allow_nan=False))
offers = st.lists(st.lists(st.tuples(st.floats(-1e3, 1e3, allow_nan=False), measure,
                                     st.booleans()), max_size=30), min_size=1, max_size=5)


def test_cells_are_a_grid_of_0_05_over_the_measures_ranges() -> None:
    archive = Archive()
    assert CELLS == (50, 20) and archive.cells == 1000
    assert archive.cell((0.0, 0.0)) == 0 and archive.cell((0.07, 0.12)) == 1 * 20 + 2
    # Beyond the ranges: the edge cells.
    assert archive.cell((9.0, -1.0)) == 49 * 20 and archive.cell((-1.0, 2.0)) == 19


@settings(max_examples=examples(200), deadline=None)
@given(offers)
def test_each_cell_keeps_the_fittest_valid_individual_ever_offered(batches) -> None:
    archive = Archive()
    best: dict[int, float] = {}
    i = 0
    for g, batch in enumerate(batches):
        inds = []
        for fitness, m, valid in batch:
            inds.append(_ind(i, fitness, m if valid else None, None if valid else "floor"))
            if valid:
                c = archive.cell(m)
                best[c] = max(best.get(c, -math.inf), fitness)
            i += 1
        archive.offer(inds, g)
        assert len(archive) == len(best)
    elites = archive.elites()
    assert [e.cell for e in elites] == sorted(best)
    for e in elites:
        assert e.fitness == best[e.cell] == e.individual.fitness
        assert archive.cell(e.measures) == e.cell and e.individual.measures == e.measures


@settings(max_examples=examples(100), deadline=None)
@given(offers, st.integers(0, 2**32 - 1))
def test_a_saved_archive_is_rebuilt_exactly_and_draws_the_same_parents(batches,
                                                                       seed) -> None:
    archive = Archive()
    made: dict[int, list[Individual]] = {}
    i = 0
    for g, batch in enumerate(batches):
        made[g] = [_ind(i + k, f, m) for k, (f, m, _) in enumerate(batch)]
        i += len(batch)
        archive.offer(made[g], g)
    saved = json.loads(json.dumps(archive.to_json()))
    again = Archive.from_json(saved, lambda g: made[g])
    assert again.to_json() == archive.to_json()
    if len(archive):
        a, b = np.random.default_rng(seed), np.random.default_rng(seed)
        assert [archive.pick(a).name for _ in range(5)] == \
            [again.pick(b).name for _ in range(5)]


@pytest.mark.parametrize(("entry", "message"), [
    ({"cell": 0, "measures": [0.0, 0.0], "fitness": 1.0, "generation": 0,
      "name": "g0000i0099"}, "not in generation 0"),
    ({"cell": 5, "measures": [0.0, 0.0], "fitness": 1.0, "generation": 0,
      "name": "g0000i0001"}, "cell does not match"),
    ({"cell": 0, "measures": "high", "fitness": 1.0, "generation": 0,
      "name": "g0000i0001"}, "bad archive entry"),
])
def test_a_damaged_saved_archive_is_refused(entry: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        Archive.from_json([entry], lambda g: [_ind(1, 1.0, (0.0, 0.0))])


# --- in evolution -----------------------------------------------------------------------


def test_archive_parents_is_a_probability_and_off_for_the_chapter_and_old_runs() -> None:
    with pytest.raises(OptionError, match="archive_parents must be a probability"):
        Options(archive_parents=1.5)
    old = Options().for_genome("tree").to_json()
    del old["archive_parents"]
    assert Options.from_json(old).archive_parents == 0.0 == CHAPTER["archive_parents"]
    assert Options().archive_parents == 0.0


@st.composite
def _breeding_case(draw: st.DrawFn):
    creature = draw(gs.creatures(max_bones=3))
    genome = draw(st.sampled_from(["tree", "sequence"]))
    strategy = (gs.controllers(creature, max_size=8) if genome == "tree"
                else gs.sequences(creature, max_length=8))

    def individuals(g: int, n: int) -> list[Individual]:
        out = []
        for i in range(n):
            geno = normalise(draw(strategy), creature)
            out.append(Individual(R.individual_name(g, i), geno, canonical(geno), "random",
                                  (), fitness=draw(st.floats(-100, 100)),
                                  measures=(draw(st.floats(0, 2)), draw(st.floats(0, 1)))))
        return out

    old = individuals(0, draw(st.integers(1, 6)))
    pop = individuals(1, draw(st.integers(4, 10)))
    rate = draw(st.sampled_from([0.0, 0.3, 1.0]))
    options = Options(population=len(pop), elitism=draw(st.integers(0, 2)),
                      archive_parents=rate)
    return creature, old, pop, options, draw(st.integers(0, 2**32))


@settings(max_examples=examples(200), deadline=None)
@given(_breeding_case())
def test_breeding_draws_parents_from_the_archive_at_its_rate(case) -> None:
    creature, old, pop, options, seed = case
    archive = Archive()
    archive.offer(old, 0)
    names = [R.individual_name(2, i) for i in range(options.population)]
    texts = [ind.text for ind in pop]

    def breed(with_archive: bool, opts: Options = options) -> list[Individual]:
        return next_generation(pop, creature, opts, np.random.default_rng(seed), names,
                               generation=2, archive=archive if with_archive else None)

    kids = breed(True)
    assert [(k.text, k.parents) for k in kids] == [(k.text, k.parents) for k in breed(True)]
    assert [ind.text for ind in pop] == texts  # parents unchanged
    elite_names = {e.individual.name for e in archive.elites()}
    from_archive = [p for k in kids if k.op != "elite" for p in k.parents
                    if p.startswith("g0000")]
    assert set(from_archive) <= elite_names
    if options.archive_parents == 0.0:
        # No archive parent, and not one draw more than breeding without an archive.
        assert from_archive == []
        assert [k.text for k in kids] == [k.text for k in breed(False)]
    if options.archive_parents == 1.0:
        assert all(p.startswith("g0000") for k in kids if k.op != "elite"
                   for p in k.parents)
    # The archive never holds more than one elite a cell, and never an invalid one.
    assert len({e.cell for e in archive.elites()}) == len(archive)


@pytest.fixture(scope="module")
def stones(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("stones")
    program = write_program(folder)
    whole = folder / "whole"
    evolve(program, "walker", "tree", out=whole, workers=1, archive_parents=0.5,
           **{**SMALL, "generations": 5})
    return program, whole


def test_parents_come_from_the_archive_across_generations(stones) -> None:
    _, whole = stones
    stats = [json.loads(line) for line in
             (whole / "generations.jsonl").read_text(encoding="utf-8").splitlines()]
    cells = [s["archive_cells"] for s in stats]
    assert cells == sorted(cells) and cells[0] > 0
    checkpoint = json.loads((whole / "checkpoint.json").read_text(encoding="utf-8"))
    assert len(checkpoint["archive"]) == cells[-1]
    # Some parent is older than the generation before: only the archive keeps one.
    older = [p for g in range(2, 5) for line in
             R.lineage_path(whole, g).read_text(encoding="utf-8").splitlines()
             for p in json.loads(line)["parents"] if int(p[1:5]) < g - 1]
    assert older


def test_a_run_with_an_archive_resumes_identically_on_more_workers(stones,
                                                                   tmp_path: Path) -> None:
    program, whole = stones
    part = tmp_path / "part"
    evolve(program, "walker", "tree", out=part, workers=1, archive_parents=0.5,
           **{**SMALL, "generations": 2})
    subprocess.run([sys.executable, "-m", "gpdsl", "evolve", "--resume", str(part),
                    "--generations", "5", "-q", "--workers", "2"], check=True)
    assert snapshot(part) == snapshot(whole)


def test_resume_refuses_a_checkpoint_whose_archive_was_damaged(stones,
                                                               tmp_path: Path) -> None:
    program, _ = stones
    part = tmp_path / "part"
    evolve(program, "walker", "tree", out=part, workers=1, archive_parents=0.5,
           **{**SMALL, "generations": 2})
    path = part / "checkpoint.json"
    checkpoint = json.loads(path.read_text(encoding="utf-8"))
    checkpoint["archive"][0]["name"] = "g0000i9999"
    path.write_text(json.dumps(checkpoint), encoding="utf-8")
    done = subprocess.run([sys.executable, "-m", "gpdsl", "evolve", "--resume", str(part),
                           "--generations", "3", "-q"], capture_output=True, text=True)
    assert done.returncode != 0 and "Traceback" not in done.stderr
    assert "bad archive: archive elite g0000i9999 is not in generation" in done.stderr


def test_without_pyribs_the_option_says_what_to_install(tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ribs", None)  # what an install without it sees
    monkeypatch.setitem(sys.modules, "ribs.archives", None)
    program = write_program(tmp_path)
    with pytest.raises(ValueError, match=r"pip install 'gpdsl\[qd\]'"):
        evolve(program, "walker", "tree", out=tmp_path / "r", workers=1,
               archive_parents=0.5, **SMALL)
    assert not (tmp_path / "r").exists()
