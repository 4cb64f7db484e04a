"""Stepping stones: a small MAP-Elites archive of behaviour, as a parent pool.

The GA's tournaments only ever pick by distance, so a population converges on
one way of moving and forgets the others, which may be a step away from a
better gait. With ``archive_parents`` P > 0 the run also keeps a MAP-Elites
archive (Mouret & Clune 2015): a grid over the two behaviour measures of
:mod:`gpdsl.world.behaviour` (the centre of mass's height and the share of
bones on the floor), holding the fittest individual ever evaluated in each
cell. Each parent is, with probability P, an elite drawn uniformly from the
archive, and otherwise a tournament winner of the population as before.

The grid is a pyribs :class:`ribs.archives.GridArchive` (the ``qd`` extra), so
the same archive serves galleries of many gaits. Only fresh evaluations that
passed every check are offered (a genotype the evaluation cache answered was
offered when it was evaluated; an individual the strict replay rejected is
not offered at all).

Determinism: elites are drawn in the order of their cells, never in pyribs'
storage order, and the archive is saved in ``checkpoint.json`` as the cells,
measures, fitness and name of its elites (their source is in the population
files the manifest vouches for), so a resumed run rebuilds the same archive
and draws the same parents as an uninterrupted one.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gpdsl.evolution.breed import Individual
from gpdsl.world.behaviour import RANGES

__all__ = ["Archive", "Elite", "CELLS", "missing_pyribs"]

#: Cells of the grid along each measure: 0.05 wide, so the walker's `trot`
#: (height 0.94, contact 0.73), `march` (0.98, 0.64) and `pace` (0.88, 0.79)
#: have a cell each.
CELLS: tuple[int, ...] = tuple(round((high - low) / 0.05) for low, high in RANGES)


def missing_pyribs() -> str | None:
    """Why an archive cannot be made here (pyribs is not installed), or None."""
    try:
        import ribs.archives  # noqa: F401
    except ImportError:
        return ("archive_parents needs pyribs, which is not installed: "
                "pip install 'gpdsl[qd]'")
    return None


@dataclass(frozen=True, slots=True)
class Elite:
    """The fittest individual seen in one cell: ``generation`` it was evaluated in."""

    cell: int
    measures: tuple[float, float]
    fitness: float
    generation: int
    individual: Individual


class Archive:
    """The archive of one run (see the module notes)."""

    def __init__(self) -> None:
        from ribs.archives import GridArchive

        # pyribs holds a number per elite (its solution) and decides which
        # individual keeps each cell; the individuals themselves stay here.
        self._grid = GridArchive(solution_dim=1, dims=list(CELLS),
                                 ranges=list(RANGES), solution_dtype=np.int64)
        self._members: dict[int, Elite] = {}
        # In cell order, what pick() draws from: kept, not sorted per parent.
        self._in_cells: list[Elite] = []
        self._next = 0

    def __len__(self) -> int:
        """The cells held."""
        return len(self._members)

    @property
    def cells(self) -> int:
        """The cells of the grid."""
        return int(np.prod(CELLS))

    def cell(self, measures: tuple[float, float]) -> int:
        """The cell of ``measures`` (values beyond the ranges in the edge cells)."""
        return int(self._grid.index_of(np.array([measures], dtype=np.float64))[0])

    def _add(self, elites: list[Elite]) -> None:
        ids = np.arange(self._next, self._next + len(elites), dtype=np.int64)
        self._next += len(elites)
        self._grid.add(ids.reshape(-1, 1), np.array([e.fitness for e in elites]),
                       np.array([e.measures for e in elites]))
        new = dict(zip((int(i) for i in ids), elites))
        data = self._grid.data()
        members: dict[int, Elite] = {}
        for sid in data["solution"][:, 0]:
            sid = int(sid)
            members[sid] = self._members[sid] if sid in self._members else new[sid]
        self._members = members
        self._in_cells = sorted(members.values(), key=lambda e: e.cell)

    def offer(self, individuals: Sequence[Individual], generation: int) -> int:
        """Offer evaluated individuals (valid, with measures); returns how many
        took a cell (a new one, or from a less fit elite)."""
        fit = [ind for ind in individuals
               if ind.invalid is None and ind.measures is not None]
        if not fit:
            return 0
        before = set(self._members)
        measures = np.array([ind.measures for ind in fit], dtype=np.float64)
        cells = self._grid.index_of(measures)
        self._add([Elite(int(c), (float(m[0]), float(m[1])), ind.fitness, generation, ind)
                   for ind, c, m in zip(fit, cells, measures)])
        return len(set(self._members) - before)

    def elites(self) -> list[Elite]:
        """The elites in the order of their cells."""
        return list(self._in_cells)

    def pick(self, rng: np.random.Generator) -> Individual:
        """An elite drawn uniformly (one draw of ``rng``)."""
        elites = self._in_cells
        return elites[int(rng.integers(len(elites)))].individual

    # -- the checkpoint -------------------------------------------------------------
    def to_json(self) -> list[dict[str, Any]]:
        return [{"cell": e.cell, "measures": list(e.measures), "fitness": e.fitness,
                 "generation": e.generation, "name": e.individual.name}
                for e in self.elites()]

    @classmethod
    def from_json(cls, data: Any,
                  population: Callable[[int], Sequence[Individual]]) -> Archive:
        """The archive a checkpoint saved; ``population(g)`` reads generation
        ``g``'s individuals. A ValueError says what does not fit."""
        if not isinstance(data, list):
            raise ValueError("the archive must be a list of elites")
        elites: list[Elite] = []
        for entry in data:
            try:
                g, name = int(entry["generation"]), str(entry["name"])
                measures = (float(entry["measures"][0]), float(entry["measures"][1]))
                fitness = float(entry["fitness"])
                cell = int(entry["cell"])
            except (KeyError, IndexError, TypeError, ValueError):
                raise ValueError(f"bad archive entry: {entry!r}") from None
            ind = next((m for m in population(g) if m.name == name), None)
            if ind is None:
                raise ValueError(f"archive elite {name} is not in generation {g}")
            ind = Individual(ind.name, ind.genotype, ind.text, ind.op, ind.parents,
                             fitness=fitness, measures=measures)
            elites.append(Elite(cell, measures, fitness, g, ind))
        archive = cls()
        if elites:
            cells = archive._grid.index_of(np.array([e.measures for e in elites]))
            if [int(c) for c in cells] != [e.cell for e in elites]:
                raise ValueError("an archive elite's cell does not match its measures")
            if len(set(e.cell for e in elites)) != len(elites):
                raise ValueError("two archive elites share a cell")
            archive._add(elites)
        return archive
