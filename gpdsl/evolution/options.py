"""The options of a run: what ``run.json`` records and what decides its result.

Everything here changes the run's result, and nothing else is here: how it is
executed (workers, executor, progress) is not an option of the run, so the same
run on one core, two cores or a Dask cluster writes the same ``run.json``.

Defaults and why:

* ``population`` 100, ``generations`` 50: the issue's; the README demo (30
  generations) takes about a minute on two cores with them.
* ``crossover_rate`` 0.9: Koza's customary share of crossover.
* ``mutation_rate`` 0.1 and ``p_mut`` 0.05: a pair that is not crossed has both
  its members mutated (so no offspring is a plain copy: keeping the best
  unchanged is elitism's job); a crossed child is also mutated with probability
  ``mutation_rate``. Tree mutation is node-wise: each node mutates with
  probability ``p_mut`` (seed chapter 6.3.2), about four nodes of an 8-component
  controller of 10-node trees; a sequence mutates by one of the four methods.
* ``tournament`` 3 and ``elitism`` 2: mild selection pressure; the two best
  always survive, so the best fitness never drops.
* limits: :class:`gpdsl.genome.Limits` except ``max_size``, 200 nodes per tree
  rather than 1,000: bloat makes evaluation slower (the compiled controller runs
  120 times per simulated second) long before it makes a better walker.
* initial trees: ramped half-and-half over depths 2..6 (Koza's 2..6); initial
  sequences: 1..32 op-codes.
* ``seconds`` None (the creature's ``duration``, 10 s by default) and ``every``
  None (trees read their sensors every physics step; sequences play one op-code
  per 0.25 s): the simulator's own defaults.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from collections.abc import Callable
from typing import Any

from gpdsl.genome.limits import Limits
from gpdsl.genome.tree import Cuts

__all__ = ["Options", "OptionError", "GENOMES", "CHAPTER", "default_every"]

GENOMES = ("tree", "sequence")

#: The variation options at the seed chapter's exact behaviour (``--chapter``),
#: which is also what a run directory of gpdsl 0.1, written before they
#: existed, is read back with.
CHAPTER: dict[str, Any] = {
    "root_crossover": False, "shared_cuts": False, "internal_cuts": None,
    "no_copies": False, "distinct_elites": False,
}

#: Control period of random individuals when ``every`` is not given, by genome.
DEFAULT_EVERY: dict[str, float] = {"tree": 0.2, "sequence": 0.25}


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
    generations: int = 50
    seed: int = 0
    crossover_rate: float = 0.9
    mutation_rate: float = 0.1
    p_mut: float = 0.05
    tournament: int = 3
    elitism: int = 2
    max_depth: int = 17
    max_size: int = 200
    max_length: int = 1000
    init_min_depth: int = 2
    init_max_depth: int = 6
    init_length: int = 32
    seconds: float | None = None
    every: float | None = None
    root_crossover: bool = False
    shared_cuts: bool = False
    internal_cuts: float | None = None
    no_copies: bool = False
    distinct_elites: bool = False

    def __post_init__(self) -> None:
        _int("population", self.population, 1, 9999)  # names have four digits
        _int("generations", self.generations, 1, 9999)
        _int("seed", self.seed, 0)
        for key in ("crossover_rate", "mutation_rate", "p_mut"):
            _rate(key, getattr(self, key))
            object.__setattr__(self, key, float(getattr(self, key)))
        _int("tournament", self.tournament, 1)
        _int("elitism", self.elitism, 0)
        if self.population > 1 and self.elitism >= self.population:
            raise OptionError("{elitism} ({e}) must be smaller than {population} ({n}), "
                              "or no offspring is ever made", e=self.elitism, n=self.population)
        if self.population == 1 and self.elitism > 1:
            raise OptionError("{elitism} cannot exceed a {population} of 1")
        _int("max_depth", self.max_depth, 1)
        _int("max_size", self.max_size, 1)
        _int("max_length", self.max_length, 1)
        _int("init_min_depth", self.init_min_depth, 1)
        _int("init_max_depth", self.init_max_depth, self.init_min_depth)
        if self.init_max_depth > self.max_depth:
            raise OptionError("{init_max_depth} ({a}) exceeds {max_depth} ({b})",
                              a=self.init_max_depth, b=self.max_depth)
        _int("init_length", self.init_length, 1)
        if self.init_length > self.max_length:
            raise OptionError("{init_length} ({a}) exceeds {max_length} ({b})",
                              a=self.init_length, b=self.max_length)
        _seconds("seconds", self.seconds)
        _seconds("every", self.every)
        for key in ("root_crossover", "shared_cuts", "no_copies", "distinct_elites"):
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

    @property
    def cuts(self) -> Cuts:
        return Cuts(self.root_crossover, self.shared_cuts, self.internal_cuts)

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, data: Any) -> Options:
        """Options from ``run.json``; unknown or missing keys are a ValueError (a
        run written by another gpdsl version must not be half understood)."""
        if not isinstance(data, dict):
            raise ValueError("options must be a JSON object")
        names = {f.name for f in dataclasses.fields(cls)}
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
