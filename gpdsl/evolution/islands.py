"""Islands: one population bred as several that exchange their best now and then.

A stepping stone for search: the GA's one population converges on the first
gait that scores, and every later child is bred from it. Split into
``islands`` groups that breed only among themselves, each group follows its own
line, and a line that is behind may still be the one that leads somewhere;
every ``migration_interval`` generations the ``migrants`` best of each island
join the next one (a ring: island ``i`` sends to ``i + 1``, the last to the
first), so a good find spreads without taking over at once.

Each island is bred as the one population is (:mod:`gpdsl.evolution.breed`):
its own ``elitism`` best first, then the migrants that arrive, then children of
tournaments among its own individuals. The islands are the population's
contiguous blocks (:func:`blocks`), in
order, so a run's files, its checkpoints and ``--resume`` are those of one
population: nothing beyond the population's order says which island an
individual is on, and a resumed run ends byte-identical as before. Islands are
bred one after another from the run's one generator, so the run is the same
whatever executes its evaluations: a generation's individuals of every island
are evaluated together, spread over the local workers or a Dask cluster as
any generation's are.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from gpdsl.evolution.breed import Individual
    from gpdsl.evolution.options import Options

__all__ = ["blocks", "migration", "migrates"]


def blocks(n: int, islands: int) -> list[range]:
    """The ``islands`` contiguous index ranges of a population of ``n``: sizes
    differ by at most one, the larger first."""
    size, extra = divmod(n, islands)
    out, start = [], 0
    for i in range(islands):
        end = start + size + (1 if i < extra else 0)
        out.append(range(start, end))
        start = end
    return out


def migrates(options: Options, generation: int) -> bool:
    """Whether the population of ``generation`` is made with migrants."""
    return options.islands > 1 and generation > 0 and \
        generation % options.migration_interval == 0


def _best(pop: list[Individual], k: int) -> list[Individual]:
    """The ``k`` fittest valid individuals with distinct genotypes, fittest first
    (earlier index on a tie)."""
    fitness = np.array([ind.fitness for ind in pop], dtype=float)
    order = sorted(range(len(pop)), key=lambda i: (-float(fitness[i]), i))
    out: list[Individual] = []
    seen: set[str] = set()  # membership only, never iterated
    for i in order:
        if len(out) == k:
            break
        if pop[i].invalid is None and pop[i].text not in seen:
            seen.add(pop[i].text)
            out.append(pop[i])
    return out


def migration(previous: list[Individual], options: Options, generation: int
              ) -> list[tuple[range, list[Individual]]]:
    """Each island's block of ``previous`` and the individuals that arrive on it
    for ``generation`` (none between migrations): the best of the island before
    it in the ring."""
    parts = blocks(len(previous), options.islands)
    if not migrates(options, generation):
        return [(b, []) for b in parts]
    best = [_best([previous[i] for i in b], options.migrants) for b in parts]
    return [(b, best[k - 1]) for k, b in enumerate(parts)]
