"""Evolution on creatures built to glitch: every best individual it reports must
be physically possible, as the independent audit (gpdsl.world.audit) sees it."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

import gpdsl
from gpdsl.evolution import rundir as R
from gpdsl.evolution.breed import Individual, canonical, normalise
from gpdsl.evolution.engine import _Run, evolve
from gpdsl.evolution.executors import InlineEvaluator
from gpdsl.evolution.options import Options
from gpdsl.evolution.progress import NullReporter
from gpdsl.world.audit import audit_result
from gpdsl.world.simulate import PENALTY, evaluate
from tests.test_world_guard import DATA, adversarial


@pytest.mark.parametrize("creature", ["aframe", "lever", "hopper", "snake"])
@pytest.mark.parametrize("genome", ["tree", "sequence"])
def test_every_generations_best_on_an_adversarial_creature_is_possible(
        tmp_path: Path, creature: str, genome: str) -> None:
    program = tmp_path / "adversarial.gp"
    shutil.copy(Path(DATA) / "adversarial.gp", program)
    out = tmp_path / "run"
    evolve(program, creature, genome, out=out, workers=1, population=16, generations=4,
           seed=1)
    body = adversarial().creature(creature)
    gens = [json.loads(line) for line in (out / "generations.jsonl").read_text().splitlines()]
    for g in range(4):
        _, best = R.best_of(out, g)
        r = evaluate(body, best.genotype, trajectory=True)
        if best.invalid is None:
            assert r.fitness == best.fitness
            found = audit_result(r, body)
            assert found == [], f"generation {g}'s best: {found[0]}"
        else:  # the whole generation was invalid: nothing to report as a gait
            assert gens[g]["best"] == PENALTY
    _, top = R.best_of(out)
    assert top.invalid is None


def test_a_best_that_glitches_between_checks_is_rejected() -> None:
    m = adversarial()
    creature, glitch = m.creature("hopper"), m.find("glitch")
    still = gpdsl.parse("controller still for hopper { kick = 0.0 grip = false heel = false "
                        "twist = 0.0 spin = 0.0 }").decls[0]
    options = Options(population=2, elitism=1)
    run = _Run(Path("."), creature, "tree", options, InlineEvaluator(creature, None),
               NullReporter(), None)
    pop = []
    for i, decl in enumerate((still, glitch)):
        g = normalise(decl, creature)
        r = evaluate(creature, g)
        pop.append(Individual(R.individual_name(0, i), g, canonical(g), "seed", (),
                              fitness=r.fitness, invalid=r.invalid))
    assert pop[1].invalid is None and pop[1].fitness > pop[0].fitness  # it looks best
    run.window.append({})
    assert run.confirm(pop) == 1
    assert pop[1].fitness == PENALTY and pop[1].invalid == "joint"
    assert pop[0].invalid is None  # the runner-up is confirmed in its place
    assert run.confirm(pop) == 0  # confirmed once, never replayed again
