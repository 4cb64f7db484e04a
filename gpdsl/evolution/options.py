"""The options of a run: what ``run.json`` records and what decides its result.

Everything here changes the run's result, and nothing else is here: how it is
executed (workers, executor, progress) is not an option of the run, so the same
run on one core, two cores or a Dask cluster writes the same ``run.json``.

Defaults and why (each decided by an experiment over ten seeds and the three
example creatures; the tables are in ``docs/experiments.md``):

* ``population`` 100, ``generations`` 30: the README demo's budget, 3,000
  evaluations, under a minute on two cores.
* trees: ``root_crossover`` and ``across_components`` on, ``crossover_rate``
  0.5, initial depths 2..4 (ramped half-and-half): together, on seeds 0-9, the
  walker's median rose from 171 to 279 cm with every seed above 100 cm, and
  figure61 and the crank stayed where they were; fresh seeds 10-19 confirmed it
  (``experiments/holdout.toml``). None of the four alone did as well.
  Sequences keep Koza's 0.9 (their one-point crossover is gentler) and have no
  trees to cut.
* ``mutation_rate``: the probability that a crossed child is also mutated (an
  uncrossed one always is; see :mod:`gpdsl.evolution.breed`). 1.0 for trees,
  so every child gets the chapter's node-wise mutation at ``p_mut`` 0.05 (it
  leaned ahead of 0.1 on figure61 and was even on the walker); 0.1 for
  sequences, whose mutation is one of the four methods of the chapter and more
  disruptive.
* ``tournament`` 5 and ``elitism`` 2 with ``distinct_elites``: tournament 5
  leaned ahead of 3 on figure61 and was even on the walker (and helped
  sequences); two different genotypes survive, so a copy of the best does not
  take the runner-up's slot.
* ``every`` (the control period of random individuals): 0.2 s for trees, which
  beat reading the sensors every physics step (gpdsl 0.1, the chapter) by 4x on
  the walker; 0.25 s for sequences, gpdsl 0.1's tick (the chapter gives none). ``evolve_every``: on
  for sequences (each individual carries its period and mutation moves it;
  evolution settles on 0.025-0.1 s, and the walker's median went from 131 to
  667 cm), off for trees (it lost to a fixed 0.2 s).
* ``no_copies``: on for sequences (a swap of two equal op-codes changes
  nothing; with it and distinct elites the walker's median rose from 667 to
  699 cm), off for trees, where it lost on the walker. ``shared_cuts`` and
  ``internal_cuts`` are off: neither won on more than one creature.
* ``lets`` on for trees (sequences have no trees to share): mutation also
  names subtrees, inlines lets and points uses at other lets, crossover
  exchanges let bodies. Ahead on the walker's seeds 0-9 and fresh seeds 10-19,
  the quadruped and the held-out long-legged quadruped (A12 0.68, 0.68, 0.70,
  0.72), even on figure61, the crank, the ring and the worm's twenty seeds.
* limits: :class:`gpdsl.genome.Limits` except ``max_size``, 200 nodes per tree
  rather than 1,000: bloat makes evaluation slower (the compiled controller runs
  120 times per simulated second) long before it makes a better walker.
* initial sequences: 1..32 op-codes.
* ``seconds`` None: the creature's ``duration``, 10 s by default.

Options whose default depends on the genome are None here until
:meth:`Options.for_genome` resolves them (:data:`GENOME_DEFAULTS`); a run
records the resolved values in ``run.json``, so changing a default never
changes the meaning of an existing run.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from collections.abc import Callable
from typing import Any

from gpdsl.genome.limits import Limits
from gpdsl.genome.tree import Cuts

__all__ = ["Options", "OptionError", "GENOMES", "CHAPTER", "GENOME_DEFAULTS",
           "default_every"]

GENOMES = ("tree", "sequence")

#: The variation options at the seed chapter's exact behaviour (``--chapter``),
#: which is also what a run directory of gpdsl 0.1, written before they
#: existed, is read back with.
CHAPTER: dict[str, Any] = {
    "root_crossover": False, "shared_cuts": False, "internal_cuts": None,
    "across_components": False,
    "no_copies": False, "distinct_elites": False, "evolve_every": False,
    "every_spread": True, "clock": False,
    # One population; the migration settings only matter with islands.
    "islands": 1, "migration_interval": 5, "migrants": 1, "lets": False,
    # Parents from the population's tournaments only, no archive of behaviour.
    "archive_parents": 0.0,
}

#: Control period of random individuals when ``every`` is not given, by genome.
DEFAULT_EVERY: dict[str, float] = {"tree": 0.2, "sequence": 0.25}
#: Options whose default depends on the genome (None in :class:`Options` until a
#: run of a genome resolves it: :meth:`Options.for_genome`).
GENOME_DEFAULTS: dict[str, dict[str, Any]] = {
    "tree": {"every": DEFAULT_EVERY["tree"], "evolve_every": False, "no_copies": False,
             "mutation_rate": 1.0, "crossover_rate": 0.5, "init_max_depth": 4,
             "root_crossover": True, "across_components": True, "clock": False,
             "lets": True},
    "sequence": {"every": DEFAULT_EVERY["sequence"], "evolve_every": True, "no_copies": True,
                 "mutation_rate": 0.1, "crossover_rate": 0.9, "init_max_depth": 6,
                 "root_crossover": False, "across_components": False, "clock": False,
                 "lets": False},
}


#: The options a run of each genome never reads. Its ``run.json`` leaves them
#: out, so what it records is what decided it: a sequence run has no tree
#: depths, a tree run no sequence lengths.
UNUSED: dict[str, frozenset[str]] = {
    "tree": frozenset({"max_length", "init_length"}),
    "sequence": frozenset({"p_mut", "max_depth", "max_size", "init_min_depth",
                           "init_max_depth", "root_crossover", "shared_cuts",
                           "internal_cuts", "across_components", "clock", "lets"}),
}


def default_every(genome: str) -> float:
    """The control period a run of ``genome`` gets when ``every`` is not given."""
    return DEFAULT_EVERY[genome]


class OptionError(ValueError):
    """An invalid option value. The message names options as ``{field}``
    placeholders so each front end spells them its own way: ``p_mut`` in
    Python, ``--p-mut`` on the command line (:meth:`spelled`)."""

    def __init__(self, template: str, **values: Any) -> None:
        self.template, self.values = template, values
        super().__init__(self.spelled(lambda key: key))

    def spelled(self, spell: Callable[[str], str]) -> str:
        names = {f.name: spell(f.name) for f in dataclasses.fields(Options)}
        return self.template.format(**names, **self.values)


def _int(name: str, value: Any, low: int, high: int | None = None) -> None:
    if not isinstance(value, int) or isinstance(value, bool):
        raise OptionError(f"{{{name}}} must be an integer, found {{v!r}}", v=value)
    if value < low or (high is not None and value > high):
        bound = f"between {low} and {high}" if high is not None else f"at least {low}"
        raise OptionError(f"{{{name}}} must be {bound}, found {{v}}", v=value)


def _rate(name: str, value: Any) -> None:
    if not isinstance(value, (int, float)) or isinstance(value, bool) \
            or not 0.0 <= value <= 1.0:
        raise OptionError(f"{{{name}}} must be a probability between 0 and 1, found {{v!r}}",
                          v=value)


def _seconds(name: str, value: Any) -> None:
    if value is None:
        return
    if not isinstance(value, (int, float)) or isinstance(value, bool) \
            or not (math.isfinite(value) and 0 < value <= 3600):
        raise OptionError(f"{{{name}}} must be a number of seconds in (0, 3600], "
                          f"found {{v!r}}", v=value)


@dataclass(frozen=True, slots=True)
class Options:
    """The options of a run (see the module notes for the defaults). Invalid
    values raise :class:`OptionError` (a ``ValueError``) naming the option."""

    population: int = 100
    generations: int = 30
    seed: int = 0
    crossover_rate: float | None = None
    mutation_rate: float | None = None
    p_mut: float = 0.05
    tournament: int = 5
    elitism: int = 2
    max_depth: int = 17
    max_size: int = 200
    max_length: int = 1000
    init_min_depth: int = 2
    init_max_depth: int | None = None
    init_length: int = 32
    seconds: float | None = None
    every: float | None = None
    root_crossover: bool | None = None
    shared_cuts: bool = False
    internal_cuts: float | None = None
    across_components: bool | None = None
    no_copies: bool | None = None
    distinct_elites: bool = True
    evolve_every: bool | None = None
    every_spread: bool = True
    clock: bool | None = None
    islands: int = 1
    migration_interval: int = 5
    migrants: int = 1
    lets: bool | None = None
    archive_parents: float = 0.0

    def __post_init__(self) -> None:
        # Two at least: selection needs something to choose between. Four digits
        # in the individuals' names.
        _int("population", self.population, 2, 9999)
        _int("generations", self.generations, 1, 9999)
        _int("seed", self.seed, 0)
        for key in ("crossover_rate", "mutation_rate", "p_mut"):
            if key in GENOME_DEFAULTS["tree"] and getattr(self, key) is None:
                continue
            _rate(key, getattr(self, key))
            object.__setattr__(self, key, float(getattr(self, key)))
        _int("tournament", self.tournament, 1)
        _rate("archive_parents", self.archive_parents)
        object.__setattr__(self, "archive_parents", float(self.archive_parents))
        _int("elitism", self.elitism, 0)
        if self.elitism >= self.population:
            raise OptionError("{elitism} ({e}) must be smaller than {population} ({n}), "
                              "or no offspring is ever made", e=self.elitism, n=self.population)
        _int("max_depth", self.max_depth, 1)
        _int("max_size", self.max_size, 1)
        _int("max_length", self.max_length, 1)
        _int("init_min_depth", self.init_min_depth, 1)
        if self.init_max_depth is not None:
            _int("init_max_depth", self.init_max_depth, self.init_min_depth)
        if self.init_max_depth is not None and self.init_max_depth > self.max_depth:
            raise OptionError("{init_max_depth} ({a}) exceeds {max_depth} ({b})",
                              a=self.init_max_depth, b=self.max_depth)
        _int("islands", self.islands, 1, 999)
        _int("migration_interval", self.migration_interval, 1)
        _int("migrants", self.migrants, 1)
        if self.islands > 1:
            smallest = self.population // self.islands
            if smallest < self.elitism + self.migrants + 2:
                raise OptionError(
                    "{islands} ({k}) leaves {s} individuals an island, too few for "
                    "{elitism} ({e}) and {migrants} ({m}) and two children; use fewer "
                    "islands or a larger {population}", k=self.islands, s=smallest,
                    e=self.elitism, m=self.migrants)
        _int("init_length", self.init_length, 1)
        if self.init_length > self.max_length:
            raise OptionError("{init_length} ({a}) exceeds {max_length} ({b})",
                              a=self.init_length, b=self.max_length)
        _seconds("seconds", self.seconds)
        _seconds("every", self.every)
        for key in ("root_crossover", "shared_cuts", "across_components", "no_copies",
                    "distinct_elites", "evolve_every", "every_spread", "clock", "lets"):
            if key in GENOME_DEFAULTS["tree"] and getattr(self, key) is None:
                continue
            if not isinstance(getattr(self, key), bool):
                raise OptionError(f"{{{key}}} must be true or false, found {{v!r}}",
                                  v=getattr(self, key))
        if self.internal_cuts is not None:
            _rate("internal_cuts", self.internal_cuts)
            object.__setattr__(self, "internal_cuts", float(self.internal_cuts))
        for key in ("seconds", "every"):
            value = getattr(self, key)
            if value is not None:
                object.__setattr__(self, key, float(value))

    @property
    def limits(self) -> Limits:
        return Limits(self.max_depth, self.max_size, self.max_length)

    def for_genome(self, genome: str) -> Options:
        """These options for a run of ``genome``: every option left at None whose
        default depends on the genome (:data:`GENOME_DEFAULTS`) gets it. What a
        new run records in ``run.json``, so a run never changes meaning when a
        default does."""
        if genome not in GENOME_DEFAULTS:
            raise ValueError(f"genome must be 'tree' or 'sequence', found {genome!r}")
        fill = {k: v for k, v in GENOME_DEFAULTS[genome].items() if getattr(self, k) is None}
        if "init_max_depth" in fill:
            # A default depth never contradicts the given minimum or maximum.
            fill["init_max_depth"] = min(max(fill["init_max_depth"], self.init_min_depth),
                                         self.max_depth)
        return self.replace(**fill) if fill else self

    @property
    def cuts(self) -> Cuts:
        # Of options a genome resolved (for_genome): these are never None then.
        assert self.root_crossover is not None and self.across_components is not None
        return Cuts(self.root_crossover, self.shared_cuts, self.internal_cuts,
                    self.across_components)

    def to_json(self, genome: str | None = None) -> dict[str, Any]:
        """Every option, or for a run of ``genome`` the ones it reads (what its
        ``run.json`` records)."""
        data = dataclasses.asdict(self)
        if genome is not None:
            data = {k: v for k, v in data.items() if k not in UNUSED[genome]}
        return data

    @classmethod
    def from_json(cls, data: Any, genome: str | None = None) -> Options:
        """Options from ``run.json``; unknown or missing keys are a ValueError (a
        run written by another gpdsl version must not be half understood). For
        a run of ``genome``, the options it never reads may be missing (gpdsl
        0.1's run.json recorded them all): they get their defaults."""
        if not isinstance(data, dict):
            raise ValueError("options must be a JSON object")
        names = {f.name for f in dataclasses.fields(cls)}
        if genome is not None:
            unused = dataclasses.asdict(cls().for_genome(genome))
            data = {**{k: unused[k] for k in UNUSED[genome] if k not in data}, **data}
        # Written before the variation options existed: the chapter's behaviour.
        data = {**{k: v for k, v in CHAPTER.items() if k not in data}, **data}
        unknown = sorted(set(data) - names)
        missing = sorted(names - set(data))
        if unknown or missing:
            raise ValueError(f"options do not match this gpdsl version (unknown: "
                             f"{', '.join(unknown) or 'none'}; missing: "
                             f"{', '.join(missing) or 'none'})")
        return cls(**data)

    def replace(self, **changes: Any) -> Options:
        return dataclasses.replace(self, **changes)
