"""Shared subexpressions in evolution (``--lets``, issue 18, item 1): breeding
with the let operators keeps children well typed and in scope, and a run with
them writes populations that check on their own and resumes identically."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl
import gpdsl.strategies as gs
from gpdsl.evolution import rundir as R
from gpdsl.evolution.breed import Individual, Tally, canonical, next_generation, normalise
from gpdsl.evolution.engine import evolve
from gpdsl.evolution.options import Options
from gpdsl.genome.limits import controller_fits
from gpdsl.genome.shared import scope_ok
from gpdsl.lint import warnings
from gpdsl.syntax import ast as A
from gpdsl.types import check_controller
from tests.conftest import examples
from tests.evolve_support import snapshot, write_program


@st.composite
def _population(draw: st.DrawFn) -> tuple[A.Creature, list[Individual], Options, int]:
    creature = draw(gs.creatures(max_bones=3))
    n = draw(st.integers(2, 8))
    pop = []
    for i in range(n):
        g = normalise(draw(gs.controllers(creature, max_size=10, max_lets=3)), creature)
        pop.append(Individual(R.individual_name(0, i), g, canonical(g), "random", (),
                              fitness=draw(st.floats(-100, 100))))
    options = Options(population=n, elitism=draw(st.integers(0, 1)), lets=True,
                      crossover_rate=draw(st.sampled_from([0.0, 0.5, 1.0])),
                      p_mut=draw(st.sampled_from([0.05, 0.5])), max_size=20, max_depth=8)
    return creature, pop, options, draw(st.integers(0, 2**32))


@settings(max_examples=examples(300))
@given(_population())
def test_children_bred_with_lets_are_typed_in_scope_and_within_limits(
        case: tuple[A.Creature, list[Individual], Options, int]) -> None:
    creature, pop, options, seed = case
    texts = [ind.text for ind in pop]
    names = [R.individual_name(1, i) for i in range(options.population)]
    kids = next_generation(pop, creature, options, np.random.default_rng(seed), names,
                           Tally())
    again = next_generation(pop, creature, options, np.random.default_rng(seed), names)
    assert [ind.text for ind in pop] == texts  # parents unchanged
    assert [k.text for k in kids] == [k.text for k in again]  # one seed, one generation
    limits = options.limits
    for kid in kids:
        g = kid.genotype
        assert isinstance(g, A.Controller)
        check_controller(g, creature)
        assert scope_ok(g)
        # no let is left that nothing reads, and the text is the canonical one
        assert A.needed_lets(g.lets, (a.expr for a in g.assigns)) == g.lets
        assert kid.text == canonical(g)
        fits_before = all(controller_fits(p.genotype, limits) for p in pop)
        assert controller_fits(g, limits) or not fits_before


def test_a_run_with_lets_names_subtrees_checks_and_resumes_identically(tmp_path: Path
                                                                       ) -> None:
    program = write_program(tmp_path)
    opts = {"population": 16, "generations": 5, "seed": 4, "lets": True}
    whole, part = tmp_path / "whole", tmp_path / "part"
    evolve(program, "walker", "tree", out=whole, workers=1, **opts)
    last = gpdsl.load(R.population_path(whole, 4))
    gpdsl.check(last)
    assert warnings(last) == []  # no unused let in a population
    assert any(c.lets for c in last.controllers if isinstance(c, A.Controller))
    evolve(program, "walker", "tree", out=part, workers=1, **{**opts, "generations": 3})
    subprocess.run([sys.executable, "-m", "gpdsl", "evolve", "--resume", str(part),
                    "--generations", "5", "-q", "--workers", "1"], check=True)
    assert snapshot(part) == snapshot(whole)
    best = gpdsl.load(whole / "best.gp")
    gpdsl.check(best)
