"""Making a generation: the initial population, selection and variation.

Everything here runs in the parent process and draws from the run's one
``numpy.random.Generator``, in a fixed order, so a run depends only on its
seed and options, never on how evaluation is spread over workers:

* generation 0: the seed controllers (in the order given), then random
  individuals (:func:`gpdsl.genome.ramped_half_and_half` for trees,
  :func:`gpdsl.genome.random_sequence` for sequences);
* later generations: first the ``elitism`` best of the previous one
  (highest fitness first, earlier index on a tie; with ``distinct_elites``
  skipping genotypes already kept), unchanged; then pairs of tournament
  winners until the population is full. For each pair, in this order: mom's
  tournament, dad's tournament, one draw for crossover; if crossed, the
  operator's draws, then one draw per child for mutation (and the mutation's
  draws); if not crossed, mom's mutation, then dad's. When one slot is left,
  the pair's second child is made (the draws happen) and dropped.

**Which children are mutated**, the rule in one place: a child of a pair that is
not crossed is always mutated; a crossed child is mutated with probability
``mutation_rate``. A tree mutation visits every node of every tree with
probability ``p_mut`` (the chapter's meaning), so the per-node rate over all
offspring is ``p_mut`` times the share of mutated children (about 0.19 with the
chapter's 0.9 crossover and 0.1 mutation rates). A mutation can change nothing
(no node drawn, ``not`` has no other function, two equal op-codes swapped):
such *no-op mutations* are counted in ``generations.jsonl``; with
``no_copies`` they are redrawn (up to :data:`REDRAWS` times) and a crossed
child identical to a parent is mutated too, so offspring are not plain copies
of their parents (``copies`` counts the ones that still are). With
``evolve_every`` a mutation also moves the control period one rung of
:func:`periods` with probability :data:`PERIOD_MUTATION`.

Tournament: ``k`` contestants drawn uniformly *with replacement*; the fittest
wins, the first drawn on a tie (so no bias towards low indices). With
``archive_parents`` P > 0 and an archive that holds any elite
(:mod:`gpdsl.evolution.archive`), each parent costs one draw more first: below
P, the parent is an elite of the archive (one draw), else a tournament's
winner.

Genotypes are kept normalised: named :data:`KEY_NAME`, without comments or lets
that no tree needs, trees in the creature's active-component order. Then the canonical text
(``gpdsl.format``) of two equal genotypes is equal, which is what the
evaluation cache keys on and what is sent to workers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from gpdsl.evolution import lets as with_lets
from gpdsl.evolution.islands import migration
from gpdsl.evolution.options import Options
from gpdsl.genome.generate import ramped_half_and_half, random_sequence
from gpdsl.genome.sequence import cross_sequences, mutate_sequence
from gpdsl.genome.tree import cross_controllers, mutate_controller
from gpdsl.syntax import ast as A
from gpdsl.syntax.printer import format

__all__ = ["Individual", "KEY_NAME", "normalise", "canonical", "genotype_size",
           "initial_population", "next_generation", "tournament", "elite_order", "elites",
           "Tally", "ParentPool", "REDRAWS", "PERIODS", "PERIOD_MUTATION", "with_every", "periods"]

#: The fixed name genotypes carry in memory, in cache keys and on the wire.
KEY_NAME = "genotype"

Genotype = A.Controller | A.Sequence


@dataclass(slots=True)
class Individual:
    """One member of a generation. ``text`` is the canonical source of
    ``genotype`` (named :data:`KEY_NAME`): cache key, wire format and, renamed,
    its entry in the population file."""

    name: str
    genotype: Genotype
    text: str
    op: str
    parents: tuple[str, ...]
    seed_controller: str | None = None
    fitness: float = float("nan")
    invalid: str | None = None
    #: Behaviour of its evaluation (:mod:`gpdsl.world.behaviour`); None when invalid
    #: or when its result came from a cache rebuilt on resume.
    measures: tuple[float, float] | None = None

    @property
    def exploded(self) -> bool:
        return self.invalid is not None


def normalise(genotype: Genotype, creature: A.Creature) -> Genotype:
    """The genotype as the engine keeps it (see the module notes)."""
    if isinstance(genotype, A.Sequence):
        return A.Sequence(KEY_NAME, creature.name, A.OpTable.of(creature), genotype.codes,
                          genotype.every)
    assigns = tuple(A.Assign(p.name, genotype.tree(p.name)) for p in creature.active)
    # Without comments, and without the lets no tree needs (a repointed or
    # crossed-over reference can leave one behind): they change nothing a
    # creature does, so two controllers that differ only there are one genotype.
    lets = tuple(A.Let(lt.name, lt.expr)
                 for lt in A.needed_lets(genotype.lets, (a.expr for a in assigns)))
    return A.Controller(KEY_NAME, creature.name, assigns, genotype.every, lets)


def canonical(genotype: Genotype) -> str:
    return format(genotype)


def genotype_size(genotype: Genotype) -> int:
    """Nodes over all trees and let bodies of a controller, or op-codes of a
    sequence."""
    if isinstance(genotype, A.Sequence):
        return len(genotype.codes)
    stmts: tuple[A.Let | A.Assign, ...] = (*genotype.lets, *genotype.assigns)
    return sum(A.size(st.expr) for st in stmts)


def _make(name: str, genotype: Genotype, op: str, parents: tuple[str, ...],
          creature: A.Creature, seed: str | None = None) -> Individual:
    g = normalise(genotype, creature)
    return Individual(name, g, canonical(g), op, parents, seed)


def initial_population(creature: A.Creature, genome: str, seeds: list[Genotype],
                       options: Options, rng: np.random.Generator,
                       names: list[str]) -> list[Individual]:
    """Generation 0: the seed controllers, then random individuals."""
    options = options.for_genome(genome)
    pop = [_make(names[i], s, "seed", (), creature, s.name) for i, s in enumerate(seeds)]
    n = options.population - len(pop)
    limits = options.limits
    randoms: list[Genotype]
    if genome == "tree":
        assert options.init_max_depth is not None  # for_genome gave it the genome's
        randoms = list(ramped_half_and_half(
            creature, rng, n, options.init_min_depth, options.init_max_depth,
            every=options.every, limits=limits, clock=bool(options.clock)))
    else:
        randoms = [random_sequence(creature, rng, 1, options.init_length,
                                   every=options.every, limits=limits) for _ in range(n)]
    if options.evolve_every and options.every_spread:
        # Each random individual gets its own control period, drawn after the
        # genotypes so the genotypes are the same as without the option.
        ladder = periods(genome)
        randoms = [with_every(g, ladder[int(rng.integers(len(ladder)))]) for g in randoms]
    for g in randoms:
        pop.append(_make(names[len(pop)], g, "random", (), creature))
    return pop


#: The control periods an evolved period takes (seconds): a doubling ladder from
#: a few physics steps to most of a second; trees may also read their sensors at
#: every physics step (None), which suits some creatures best (the crank).
PERIODS: tuple[float, ...] = (0.025, 0.05, 0.1, 0.2, 0.4, 0.8)
#: Probability that a mutation also moves the period one rung up or down.
PERIOD_MUTATION = 0.2


def periods(genome: str) -> tuple[float | None, ...]:
    """The ladder of control periods of ``genome`` (see :data:`PERIODS`)."""
    return ((None, *PERIODS) if genome == "tree" else PERIODS)


def with_every(g: Genotype, every: float | None) -> Genotype:
    """``g`` with the control period ``every``."""
    if isinstance(g, A.Sequence):
        return A.Sequence(g.name, g.creature, g.table, g.codes, every)
    return A.Controller(g.name, g.creature, g.assigns, every, g.lets)


def _step_period(g: Genotype, rng: np.random.Generator) -> float | None:
    """``g``'s period moved one rung up or down its ladder (from the nearest rung;
    the ends bounce)."""
    ladder = periods("sequence" if isinstance(g, A.Sequence) else "tree")
    every = g.every

    def distance(i: int) -> float:
        rung = ladder[i]
        if rung is None or every is None:
            return 0.0 if rung is every else math.inf
        return abs(rung - every)

    here = min(range(len(ladder)), key=distance)
    rung = here + (1 if rng.random() < 0.5 else -1)
    if rung < 0 or rung >= len(ladder):
        rung = here - (rung - here)
    return ladder[rung]


def tournament(fitness: np.ndarray, k: int, rng: np.random.Generator) -> int:
    """Index of the winner of a ``k``-tournament (see the module notes)."""
    picks = rng.integers(len(fitness), size=k)
    return int(picks[int(np.argmax(fitness[picks]))])


def elite_order(fitness: np.ndarray) -> list[int]:
    """Indices by decreasing fitness, earlier index first on a tie."""
    return sorted(range(len(fitness)), key=lambda i: (-float(fitness[i]), i))


def elites(previous: list[Individual], n: int, distinct: bool) -> list[int]:
    """Indices of the ``n`` individuals elitism keeps: the fittest first; with
    ``distinct``, skipping genotypes already kept (two copies of one genotype
    in the elite slots keep one genotype twice and lose the runner-up)."""
    fitness = np.array([ind.fitness for ind in previous], dtype=float)
    order = elite_order(fitness)
    if not distinct:
        return order[:n]
    kept: list[int] = []
    seen: set[str] = set()  # membership only, never iterated
    for i in order:
        if len(kept) == n:
            break
        if previous[i].text not in seen:
            seen.add(previous[i].text)
            kept.append(i)
    return kept


#: Times a mutation that changed nothing is redrawn under ``no_copies``.
REDRAWS = 8


@dataclass(slots=True)
class Tally:
    """What breeding one generation did, for ``generations.jsonl``:
    ``mutations`` mutation calls, ``noop_mutations`` of them that changed
    nothing (redrawn under ``no_copies``), ``failed_crossovers`` crossovers
    whose children were their parents unchanged, ``copies`` offspring identical
    to a parent in the end (elites not counted)."""

    mutations: int = 0
    noop_mutations: int = 0
    failed_crossovers: int = 0
    copies: int = 0

    def to_json(self) -> dict[str, int]:
        return {"mutations": self.mutations, "noop_mutations": self.noop_mutations,
                "failed_crossovers": self.failed_crossovers, "copies": self.copies}


def next_generation(previous: list[Individual], creature: A.Creature, options: Options,
                    rng: np.random.Generator, names: list[str],
                    tally: Tally | None = None, generation: int = 1,
                    archive: ParentPool | None = None) -> list[Individual]:
    """The next population (generation number ``generation``) from an evaluated
    one (see the module notes; with ``islands``, :mod:`gpdsl.evolution.islands`;
    with ``archive_parents``, parents also come from ``archive``,
    :mod:`gpdsl.evolution.archive`)."""
    options = options.for_genome(
        "sequence" if isinstance(previous[0].genotype, A.Sequence) else "tree")
    tally = tally if tally is not None else Tally()
    if options.islands == 1:
        return _breed(previous, [], options.population, creature, options, rng, names,
                      tally, archive)
    out: list[Individual] = []
    for block, arrivals in migration(previous, options, generation):
        out += _breed([previous[i] for i in block], arrivals, len(block), creature, options,
                      rng, names[len(out):len(out) + len(block)], tally, archive)
    return out


class ParentPool(Protocol):
    """Where parents come from beside the tournaments (an
    :class:`gpdsl.evolution.archive.Archive`)."""

    def __len__(self) -> int: ...

    def pick(self, rng: np.random.Generator) -> Individual: ...


def _breed(previous: list[Individual], arrivals: list[Individual], n: int,
           creature: A.Creature, options: Options, rng: np.random.Generator,
           names: list[str], tally: Tally,
           archive: ParentPool | None = None) -> list[Individual]:
    """``n`` individuals bred from ``previous`` (one population, or one island):
    its elites, then ``arrivals`` (migrants from another island) unchanged, then
    children of its tournament winners (or of the archive's elites)."""
    # next_generation resolved the options for the genome: no rate is None.
    assert options.crossover_rate is not None and options.mutation_rate is not None
    fitness = np.array([ind.fitness for ind in previous], dtype=float)
    stones = options.archive_parents if archive is not None else 0.0
    limits = options.limits
    cuts = options.cuts
    texts = {ind.name: ind.text for ind in previous}
    out: list[Individual] = []
    for i in elites(previous, options.elitism, options.distinct_elites):
        p = previous[i]
        out.append(Individual(names[len(out)], p.genotype, p.text, "elite", (p.name,)))
    for p in arrivals:
        if len(out) < n:
            out.append(Individual(names[len(out)], p.genotype, p.text, "migrant", (p.name,)))

    def mutate_once(g: Genotype) -> Genotype:
        tally.mutations += 1
        if isinstance(g, A.Sequence):
            child: Genotype = mutate_sequence(g, rng, limits)
        elif options.lets:
            child = with_lets.mutate(g, creature, rng, options.p_mut, limits)
        else:
            child = mutate_controller(g, creature, rng, options.p_mut, limits)
        if options.evolve_every and rng.random() < PERIOD_MUTATION:
            child = with_every(child, _step_period(child, rng))
        if child == g:
            tally.noop_mutations += 1
        return child

    def mutate(g: Genotype) -> Genotype:
        child = mutate_once(g)
        if options.no_copies:
            for _ in range(REDRAWS):
                if child != g:
                    break
                child = mutate_once(g)
        return child

    def parent() -> Individual:
        # No draw at all without an archive: runs without one stay as they were.
        if stones > 0.0 and archive is not None and len(archive) and rng.random() < stones:
            p = archive.pick(rng)
            texts[p.name] = p.text
            return p
        return previous[tournament(fitness, options.tournament, rng)]

    while len(out) < n:
        mom = parent()
        dad = parent()
        made: list[tuple[Genotype, str, tuple[str, ...]]] = []
        if rng.random() < options.crossover_rate:
            pair: tuple[Genotype, Genotype]
            if isinstance(mom.genotype, A.Sequence):
                assert isinstance(dad.genotype, A.Sequence)
                pair = cross_sequences(mom.genotype, dad.genotype, rng, limits)
            else:
                assert isinstance(dad.genotype, A.Controller)
                pair = cross_controllers(mom.genotype, dad.genotype, rng, limits, cuts)
                if options.lets:
                    pair = with_lets.cross(pair[0], pair[1], rng, limits)
            if pair[0] == mom.genotype and pair[1] == dad.genotype:
                tally.failed_crossovers += 1
            crossed: list[tuple[Genotype, tuple[str, ...], Individual, Individual]] = [
                (pair[0], (mom.name, dad.name), mom, dad),
                (pair[1], (dad.name, mom.name), dad, mom)]
            for kid, parents, own, other in crossed:
                # Under no_copies a child that is one of its parents is mutated.
                copy = options.no_copies and (kid == own.genotype or kid == other.genotype)
                if copy or rng.random() < options.mutation_rate:
                    made.append((mutate(kid), "crossover+mutation", parents))
                else:
                    made.append((kid, "crossover", parents))
        else:
            made.append((mutate(mom.genotype), "mutation", (mom.name,)))
            made.append((mutate(dad.genotype), "mutation", (dad.name,)))
        for kid, op, parents in made:
            if len(out) < n:
                ind = _make(names[len(out)], kid, op, parents, creature)
                if any(ind.text == texts[name] for name in parents):
                    tally.copies += 1
                out.append(ind)
    return out
