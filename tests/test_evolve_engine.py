"""The evolution engine: what a run writes, selection and variation, the cache,
seed controllers, and that evolution makes the walker walk further."""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl
import gpdsl.strategies as gs
from gpdsl.evolution import rundir as R
from gpdsl.evolution.breed import (
    KEY_NAME, REDRAWS, Individual, Tally, canonical, elite_order, next_generation, normalise,
    periods, tournament, with_every,
)
from gpdsl.evolution.engine import CACHE_GENERATIONS, evolve
from gpdsl.evolution.options import GENOME_DEFAULTS, Options, default_every
from gpdsl.genome.limits import controller_fits
from gpdsl.syntax import ast as A
from gpdsl.types import check_controller
from tests.conftest import examples
from tests.evolve_support import SMALL, WALKER2, write_program

OPS = {"random", "seed", "elite", "crossover", "mutation", "crossover+mutation"}


def _lines(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


@pytest.fixture(scope="module")
def tree_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("tree")
    program = write_program(folder)
    out = folder / "run"
    evolve(program, "walker", "tree", out=out, workers=1, seed_controllers=["trot"],
           population=12, generations=5, seed=3)
    return out


def test_run_directory_has_every_file_of_the_layout(tree_run: Path) -> None:
    names = {str(p.relative_to(tree_run)) for p in tree_run.rglob("*") if p.is_file()}
    expected = {"run.json", "source.gp", "generations.jsonl", "timing.jsonl", "best.gp",
                "checkpoint.json"}
    for g in range(5):
        expected |= {f"population/gen-{g:04d}.gp", f"lineage/gen-{g:04d}.jsonl"}
    assert names == expected
    run = json.loads((tree_run / "run.json").read_text())
    assert run["format"] == "gpdsl-run/1" and run["creature"] == "walker"
    assert run["genome"] == "tree" and run["seed_controllers"] == ["trot"]
    assert Options.from_json(run["options"], "tree") == Options(
        population=12, generations=5, seed=3).for_genome("tree")
    # what a tree run never reads is not recorded (issue 19, item 12)
    assert "max_length" not in run["options"] and "init_length" not in run["options"]
    assert run["options"]["every"] == default_every("tree")
    assert run["options"]["evolve_every"] is GENOME_DEFAULTS["tree"]["evolve_every"]
    assert (tree_run / "source.gp").read_text() == WALKER2


def test_generation_statistics_agree_with_the_populations(tree_run: Path) -> None:
    stats = _lines(tree_run / "generations.jsonl")
    assert [s["generation"] for s in stats] == list(range(5))
    for s in stats:
        _, members = R.load_generation(tree_run, s["generation"])
        lineage = _lines(R.lineage_path(tree_run, s["generation"]))
        fitness = [m.fitness for m in members]
        assert [m.name for m in members] == [R.individual_name(s["generation"], i)
                                              for i in range(12)]
        assert [e["name"] for e in lineage] == [m.name for m in members]
        assert [e["fitness"] for e in lineage] == fitness
        assert [e["exploded"] for e in lineage] == [m.exploded for m in members]
        assert s["best"] == max(fitness) and s["min"] == min(fitness)
        assert math.isclose(s["mean"], sum(fitness) / 12, rel_tol=1e-12, abs_tol=1e-9)
        assert math.isclose(s["std"], float(np.std(fitness)), rel_tol=1e-9, abs_tol=1e-9)
        best = next(m for m in members if m.name == s["best_name"])
        assert best.fitness == s["best"]
        assert s["evaluations"] + s["cache_hits"] == 12
        assert s["exploded"] == sum(m.exploded for m in members)
        reasons = [e["invalid"] for e in lineage if "invalid" in e]
        assert s["invalid"] == {r: reasons.count(r) for r in sorted(set(reasons))}
        assert [m.invalid for m in members] == [e.get("invalid") for e in lineage]
        for key in ("rejected", "mutations", "noop_mutations", "failed_crossovers",
                    "copies"):
            assert isinstance(s[key], int) and s[key] >= 0
        assert s["noop_mutations"] <= s["mutations"]
        if s["generation"] == 0:
            assert s["mutations"] == s["copies"] == 0
        assert all(e["op"] in OPS for e in lineage)


def test_lineage_names_real_parents_and_elites_are_unchanged(tree_run: Path) -> None:
    for g in range(1, 5):
        _, before = R.load_generation(tree_run, g - 1)
        _, now = R.load_generation(tree_run, g)
        by_name = {m.name: m for m in before}
        lineage = _lines(R.lineage_path(tree_run, g))
        for entry, member in zip(lineage, now):
            assert all(p in by_name for p in entry["parents"])
            expected = {"elite": 1, "mutation": 1, "crossover": 2, "crossover+mutation": 2}
            assert len(entry["parents"]) == expected[entry["op"]]
            if entry["op"] == "elite":
                parent = by_name[entry["parents"][0]]
                assert normalise(parent.genotype, _walker()) == normalise(member.genotype,
                                                                          _walker())
                assert parent.fitness == member.fitness
        # The elites are the two best distinct genotypes of the previous
        # generation, best first (distinct elites are the default).
        kept: list[int] = []
        seen: set[str] = set()
        for i in elite_order(np.array([m.fitness for m in before])):
            text = canonical(normalise(before[i].genotype, _walker()))
            if text not in seen and len(kept) < 2:
                seen.add(text)
                kept.append(i)
        assert [e["parents"] for e in lineage[:2]] == [[before[i].name] for i in kept]


def _walker() -> A.Creature:
    creature = gpdsl.check(gpdsl.parse(WALKER2)).creature("walker")
    assert creature is not None
    return creature


def test_seed_controller_opens_generation_0(tree_run: Path) -> None:
    lineage = _lines(R.lineage_path(tree_run, 0))
    assert lineage[0]["op"] == "seed" and lineage[0]["seed_controller"] == "trot"
    assert {e["op"] for e in lineage[1:]} == {"random"}
    _, members = R.load_generation(tree_run, 0)
    module = gpdsl.parse(WALKER2)
    trot = module.find("trot")
    assert isinstance(trot, A.Controller)
    assert normalise(members[0].genotype, _walker()) == normalise(trot, _walker())
    # It is evaluated like any other: the same fitness gpdsl.evaluate gives it.
    assert members[0].fitness == gpdsl.evaluate(_walker(), trot).fitness


def test_best_gp_is_checked_simplified_source_with_its_true_fitness(tree_run: Path) -> None:
    module, best = R.best_of(tree_run)
    creature = module.creature("walker")
    assert creature is not None and best.name == "best"
    text = (tree_run / "best.gp").read_text()
    assert gpdsl.format(module) == text  # canonical
    assert gpdsl.evaluate(creature, best.genotype).fitness == best.fitness
    stats = _lines(tree_run / "generations.jsonl")
    assert best.fitness == max(s["best"] for s in stats)
    checkpoint = json.loads((tree_run / "checkpoint.json").read_text())
    assert checkpoint["best"]["fitness"] == best.fitness
    assert checkpoint["best"]["name"] in text
    # best_of(gen) picks the top of that generation
    _, top = R.best_of(tree_run, 4)
    assert top.fitness == stats[4]["best"] and top.name == stats[4]["best_name"]


def test_cache_simulates_only_genotypes_not_seen_in_the_window(tree_run: Path) -> None:
    stats = _lines(tree_run / "generations.jsonl")
    window: list[set[str]] = []
    for s in stats:
        _, members = R.load_generation(tree_run, s["generation"])
        texts = [canonical(normalise(m.genotype, _walker())) for m in members]
        known = set().union(*window) if window else set()
        fresh = {t for t in texts if t not in known}
        assert s["evaluations"] == len(fresh)
        assert s["cache_hits"] == len(texts) - len(fresh)
        if s["generation"] > 0:
            assert s["cache_hits"] >= 2  # the elites at least
        window = (window + [set(texts)])[-CACHE_GENERATIONS:]


def test_evolution_walks_further_than_the_best_random_individual(tmp_path: Path) -> None:
    program = write_program(tmp_path)
    out = tmp_path / "run"
    result = evolve(program, "walker", "tree", out=out, workers=1, population=24,
                    generations=8, seed=0)
    _, gen0 = R.load_generation(out, 0)
    lineage = _lines(R.lineage_path(out, 0))
    random_best = max(m.fitness for m, e in zip(gen0, lineage) if e["op"] == "random")
    module, best = R.best_of(out)
    creature = module.creature("walker")
    assert creature is not None
    walked = gpdsl.evaluate(creature, best.genotype)
    assert not walked.exploded
    assert walked.distance > random_best
    assert walked.fitness == result.best_fitness == best.fitness


def test_sequence_genome_evolves_sequences(tmp_path: Path) -> None:
    program = write_program(tmp_path)
    out = tmp_path / "run"
    evolve(program, "walker", "sequence", out=out, workers=1, seed_controllers=["march"],
           **SMALL)
    module, members = R.load_generation(out, 3)
    assert all(isinstance(m.genotype, A.Sequence) for m in members)
    _, best = R.best_of(out)
    assert isinstance(best.genotype, A.Sequence)
    assert gpdsl.check(gpdsl.load(out / "best.gp"))
    stats = _lines(out / "generations.jsonl")
    assert stats[0]["best"] >= gpdsl.evaluate(_walker(), gpdsl.parse(WALKER2).find("march")
                                              ).fitness  # type: ignore[arg-type]


def test_same_seed_same_run_other_seed_other_run(tmp_path: Path) -> None:
    program = write_program(tmp_path)
    a, b, c = tmp_path / "a", tmp_path / "b", tmp_path / "c"
    evolve(program, "walker", "tree", out=a, workers=1, seed=5, **SMALL)
    evolve(program, "walker", "tree", out=b, workers=1, seed=5, **SMALL)
    evolve(program, "walker", "tree", out=c, workers=1, seed=6, **SMALL)
    from tests.evolve_support import snapshot

    assert snapshot(a) == snapshot(b)
    assert R.population_path(a, 0).read_bytes() != R.population_path(c, 0).read_bytes()


# --- selection and variation: properties -----------------------------------------

@st.composite
def _generations(draw: st.DrawFn) -> tuple[A.Creature, list[Individual], Options, int]:
    creature = draw(gs.creatures(max_bones=4))
    genome = draw(st.sampled_from(["tree", "sequence"]))
    n = draw(st.integers(2, 8))
    strategy: st.SearchStrategy[A.Controller | A.Sequence] = (
        gs.controllers(creature, max_size=12) if genome == "tree"
        else gs.sequences(creature, max_length=12))
    genotypes = draw(st.lists(strategy, min_size=n, max_size=n))
    fitness = draw(st.lists(st.sampled_from([-1e6, 0.0, 1.5]) | st.floats(-100, 100),
                            min_size=n, max_size=n))
    pop = []
    for i, (g, f) in enumerate(zip(genotypes, fitness)):
        g = normalise(g, creature)
        pop.append(Individual(R.individual_name(0, i), g, canonical(g), "random", (),
                              fitness=f))
    options = Options(
        population=n, elitism=draw(st.integers(0, n - 1)) if n > 1 else 0,
        tournament=draw(st.integers(1, 4)),
        crossover_rate=draw(st.sampled_from([0.0, 0.5, 1.0])),
        mutation_rate=draw(st.sampled_from([0.0, 0.5, 1.0])),
        p_mut=draw(st.sampled_from([0.0, 0.1, 1.0])),
        root_crossover=draw(st.booleans()), shared_cuts=draw(st.booleans()),
        across_components=draw(st.booleans()), internal_cuts=draw(st.sampled_from([None, 0.9])), no_copies=draw(st.booleans()),
        distinct_elites=draw(st.booleans()))
    return creature, pop, options, draw(st.integers(0, 2**32))


@settings(max_examples=examples(500))
@given(_generations())
def test_next_generation_invariants(case: tuple[A.Creature, list[Individual], Options, int]
                                    ) -> None:
    creature, pop, options, seed = case
    texts = [ind.text for ind in pop]
    names = [R.individual_name(1, i) for i in range(options.population)]
    tally = Tally()
    kids = next_generation(pop, creature, options, np.random.default_rng(seed), names, tally)
    again = next_generation(pop, creature, options, np.random.default_rng(seed), names)
    assert [ind.text for ind in pop] == texts  # parents unchanged
    assert [(k.text, k.op, k.parents) for k in kids] == \
        [(k.text, k.op, k.parents) for k in again]  # same seed, same children
    assert [k.name for k in kids] == names
    order = elite_order(np.array([p.fitness for p in pop]))
    if options.distinct_elites:
        # The fittest of each distinct genotype, best first, as many as there are.
        firsts = []
        for i in order:
            if pop[i].text not in [pop[j].text for j in firsts]:
                firsts.append(i)
        order = firsts
    elite_kids = [k for k in kids if k.op == "elite"]
    assert len(elite_kids) == min(options.elitism, len(order))
    for k, i in zip(elite_kids, order):
        assert k.op == "elite" and k.parents == (pop[i].name,) and k.text == pop[i].text
    if options.distinct_elites:
        assert len({k.text for k in elite_kids}) == len(elite_kids)
    by_name = {p.name: p for p in pop}
    offspring = [k for k in kids if k.op != "elite"]
    assert tally.copies == sum(any(k.text == by_name[p].text for p in k.parents)
                               for k in offspring)
    assert 0 <= tally.noop_mutations <= tally.mutations
    parent_names = {p.name for p in pop}
    for k in kids:
        assert k.genotype.name == KEY_NAME and k.text == gpdsl.format(k.genotype)
        check_controller(k.genotype, creature)  # well typed, right components
        assert controller_fits(k.genotype, options.limits)
        assert set(k.parents) <= parent_names
        if k.op != "elite":
            assert k.op in ({"mutation"} if options.crossover_rate == 0 else
                            {"crossover", "crossover+mutation"} if options.crossover_rate == 1
                            else {"mutation", "crossover", "crossover+mutation"})
            if options.mutation_rate == 0 and not options.no_copies:
                assert k.op != "crossover+mutation"


@settings(max_examples=examples(500))
@given(st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=20), st.integers(1, 6),
       st.integers(0, 2**32))
def test_tournament_winner_is_the_fittest_contestant_first_drawn(
        fitness: list[float], k: int, seed: int) -> None:
    f = np.array(fitness)
    winner = tournament(f, k, np.random.default_rng(seed))
    picks = [int(i) for i in np.random.default_rng(seed).integers(len(f), size=k)]
    assert winner in picks
    assert f[winner] == max(f[i] for i in picks)
    assert picks.index(winner) == min(j for j, i in enumerate(picks) if f[i] == f[winner])


@settings(max_examples=examples(300))
@given(gs.creatures(max_bones=4).flatmap(lambda c: st.tuples(
    st.just(c), st.lists(gs.controllers(c, max_size=10) | gs.sequences(c), max_size=5),
    st.lists(st.floats(-1e6, 1e6) | st.just(-0.0), min_size=5, max_size=5),
    st.lists(st.sampled_from([None, "exploded", "floor", "joint", "energy"]), min_size=5,
             max_size=5))), st.booleans())
def test_population_files_round_trip(case: tuple, with_creature: bool) -> None:
    creature, genotypes, fitness, invalid = case
    with tempfile.TemporaryDirectory() as folder:
        root = Path(folder)
        (root / "population").mkdir()
        R.write_text(root / "source.gp", gpdsl.format(creature))
        R.write_text(root / "run.json", R.dumps({
            "format": R.FORMAT, "source": "x.gp", "creature": creature.name,
            "genome": "tree", "options": {}, "seed_controllers": []}))
        blocks = []
        for i, g in enumerate(genotypes):
            text = canonical(normalise(g, creature))
            blocks.append(R.population_block(text, R.individual_name(7, i), fitness[i],
                                             invalid[i]))
        # Today's files end with the creature; older runs' lack it.
        tail = ("\n" + R.CREATURE_COMMENT + "\n" + gpdsl.format(creature)) if with_creature \
            else ""
        R.write_text(R.population_path(root, 7), "\n".join(blocks) + tail)
        module, members = R.load_generation(root, 7)
    assert module.creature(creature.name) == creature
    assert len(members) == len(genotypes)
    for i, (g, m) in enumerate(zip(genotypes, members)):
        assert m.name == R.individual_name(7, i)
        assert normalise(m.genotype, creature) == normalise(g, creature)
        assert m.fitness == fitness[i] and math.copysign(1, m.fitness) == \
            math.copysign(1, fitness[i])
        assert m.invalid == invalid[i] and m.exploded == (invalid[i] is not None)


@settings(max_examples=examples(200))
@given(st.integers(0, 2**63), st.integers(0, 50))
def test_generator_state_survives_json(seed: int, draws: int) -> None:
    rng = np.random.default_rng(seed)
    rng.random(draws)
    rng.integers(10)  # leaves a buffered 32-bit half behind
    state = json.loads(json.dumps(rng.bit_generator.state))
    other = np.random.default_rng(0)
    other.bit_generator.state = state
    assert list(other.random(5)) == list(rng.random(5))
    assert list(other.integers(1000, size=5)) == list(rng.integers(1000, size=5))


def test_options_reject_nonsense() -> None:
    for bad in ({"population": 0}, {"elitism": 12, "population": 12}, {"p_mut": 1.5},
                {"seconds": 0.0}, {"seconds": float("nan")}, {"init_max_depth": 30},
                {"tournament": 0}, {"seed": -1}, {"generations": True}):
        with pytest.raises(ValueError):
            Options(**bad)
    with pytest.raises(ValueError, match="unknown"):
        Options.from_json({**Options().to_json(), "colour": 1})


def test_gpdsl_evolve_is_the_engine(tmp_path: Path) -> None:
    import gpdsl.evolution.command  # noqa: F401  importing submodules rebinds nothing

    program = write_program(tmp_path)
    assert gpdsl.evolve is gpdsl.evolution.engine.evolve
    result = gpdsl.evolve(program, "walker", "tree", out=tmp_path / "r",
                          workers=1, population=4, generations=2)
    assert result.generations == 2 and (tmp_path / "r" / "best.gp").is_file()


# --- no-op mutations, copies and distinct elites ---------------------------------------

def _population(creature: A.Creature, texts: list[str], fitness: list[float]
                ) -> list[Individual]:
    pop = []
    for i, (text, f) in enumerate(zip(texts, fitness)):
        decl = gpdsl.parse(text + "\n" + gpdsl.format(creature)).decls[0]
        g = normalise(decl, creature)
        pop.append(Individual(R.individual_name(0, i), g, canonical(g), "random", (),
                              fitness=f))
    return pop


def test_noop_mutations_are_counted() -> None:
    creature = _walker()
    trot = gpdsl.format(gpdsl.parse(WALKER2).find("trot"))
    pop = _population(creature, [trot] * 6, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    names = [R.individual_name(1, i) for i in range(6)]
    # p_mut 0 and no lets (whose mutations name, inline and repoint whatever
    # p_mut is): every mutation changes nothing; no crossover: every child is mutated.
    chapter = Options(population=6, elitism=0, crossover_rate=0.0, p_mut=0.0, lets=False)
    tally = Tally()
    kids = next_generation(pop, creature, chapter, np.random.default_rng(1), names, tally)
    assert tally.mutations == 6 and tally.noop_mutations == 6 and tally.copies == 6
    assert all(k.op == "mutation" and k.text == pop[0].text for k in kids)
    # no_copies redraws each one REDRAWS times before it gives up.
    tally = Tally()
    next_generation(pop, creature, chapter.replace(no_copies=True),
                    np.random.default_rng(1), names, tally)
    assert tally.mutations == tally.noop_mutations == 6 * (1 + REDRAWS)


def test_no_copies_makes_every_offspring_new() -> None:
    creature = _walker()
    module = gpdsl.parse(WALKER2)
    trot = gpdsl.format(module.find("trot"))
    pop = _population(creature, [trot] * 10, [float(i) for i in range(10)])
    names = [R.individual_name(1, i) for i in range(10)]
    options = Options(population=10, elitism=0, crossover_rate=0.5, p_mut=0.02)
    copies = {False: 0, True: 0}
    for flag in (False, True):
        for seed in range(10):
            tally = Tally()
            kids = next_generation(pop, creature, options.replace(no_copies=flag),
                                   np.random.default_rng(seed), names, tally)
            copies[flag] += tally.copies
            if flag:
                assert all(k.text != pop[0].text for k in kids)
    assert copies[False] > 10 and copies[True] == 0


def test_distinct_elites_keep_the_runner_up() -> None:
    creature = _walker()
    module = gpdsl.parse(WALKER2)
    trot = gpdsl.format(module.find("trot"))
    other = trot.replace("-90.0", "-60.0")
    pop = _population(creature, [trot, trot, other, trot], [9.0, 9.0, 5.0, 1.0])
    names = [R.individual_name(1, i) for i in range(4)]
    same = next_generation(pop, creature, Options(population=4, elitism=2,
                                                  distinct_elites=False),
                           np.random.default_rng(0), names)
    assert [k.text for k in same[:2]] == [pop[0].text, pop[0].text]
    distinct = next_generation(pop, creature, Options(population=4, elitism=2,
                                                      distinct_elites=True),
                               np.random.default_rng(0), names)
    assert [k.text for k in distinct[:2]] == [pop[0].text, pop[2].text]


# --- an evolved control period ----------------------------------------------------------

@settings(max_examples=examples(300))
@given(_generations())
def test_an_evolved_period_stays_on_its_ladder_and_moves_one_rung(
        case: tuple[A.Creature, list[Individual], Options, int]) -> None:
    creature, pop, options, seed = case
    genome = "sequence" if isinstance(pop[0].genotype, A.Sequence) else "tree"
    ladder = periods(genome)
    pop = [Individual(p.name, with_every(p.genotype, ladder[i % len(ladder)]),
                      canonical(with_every(p.genotype, ladder[i % len(ladder)])), p.op,
                      p.parents, fitness=p.fitness) for i, p in enumerate(pop)]
    names = [R.individual_name(1, i) for i in range(options.population)]
    kids = next_generation(pop, creature, options.replace(evolve_every=True),
                           np.random.default_rng(seed), names)
    by_name = {p.name: p for p in pop}
    for k in kids:
        assert k.genotype.every in ladder
        if k.op == "mutation":
            rung = ladder.index(by_name[k.parents[0]].genotype.every)
            assert abs(ladder.index(k.genotype.every) - rung) <= 1
        elif k.op == "crossover":  # children keep their own parent's period
            assert k.genotype.every == by_name[k.parents[0]].genotype.every
    # Without the option, periods are never touched (sequences evolve theirs by default).
    plain = next_generation(pop, creature, options.replace(evolve_every=False),
                            np.random.default_rng(seed), names)
    assert all(k.genotype.every == by_name[k.parents[0]].genotype.every for k in plain
               if k.parents)


def test_random_individuals_draw_their_periods_from_the_ladder(tmp_path: Path) -> None:
    program = write_program(tmp_path)
    out = tmp_path / "run"
    evolve(program, "walker", "tree", out=out, workers=1, population=40, generations=1,
           seed=2, evolve_every=True)
    _, members = R.load_generation(out, 0)
    seen = {m.genotype.every for m in members}
    assert seen <= set(periods("tree")) and len(seen) >= 5
    assert None in seen  # trees may read their sensors every physics step
    fixed = tmp_path / "fixed"
    evolve(program, "walker", "tree", out=fixed, workers=1, population=40, generations=1,
           seed=2)
    _, plain = R.load_generation(fixed, 0)
    # The same trees: the periods are drawn after them.
    assert [m.genotype.assigns for m in members] == [m.genotype.assigns for m in plain]
