"""An experiment file: which runs to make, read from TOML and checked whole.

An experiment is every named *configuration* on every *creature*, once per
*seed*; each of those is an ordinary ``gpdsl evolve`` run. Example (the one
``gpdsl experiment --help`` and the README show)::

    # Paths are relative to this file.
    creatures = ["../creatures/walker.gp", "../creatures/figure61.gp:figure61"]
    seeds = 10                  # seeds 0..9, or a list such as [3, 7, 11]
    threshold = 100.0           # required: success is a best of at least this many cm
    # threshold = { walker = 300.0, figure61 = 150.0 }   # or one per creature
    baselines = ["trot", "inch"]  # hand-written controllers shown beside
    # out = "runs/my-experiment"  # default: runs/<this file's name> in the
    #                             # current directory

    [options]                   # every configuration's options: any of
    generations = 30            # gpdsl evolve's, without the leading --

    [configs.tree]              # one table per configuration, in order
    genome = "tree"

    [configs.tree-chapter]
    genome = "tree"
    chapter = true              # the seed chapter's exact operators

    [configs.sequence]
    genome = "sequence"
    every = 0.1

An option's key is its ``gpdsl evolve`` flag without ``--`` (``p-mut``) or its
Python name (``p_mut``); ``genome``, ``seed-controllers`` (a list of names in
the creature's file) and ``chapter`` are options too. A negative flag is its
option set to false (``no-evolve-every = true``, ``allow-copies = true`` for
``no-copies = false``); ``seed-controller`` is ``seed-controllers``. ``seed``
is not an option (the seeds are the experiment's), nor are the flags of the
command rather than the configuration (``out``, ``resume``, ``workers``...):
the error says why (:data:`_NOT_OPTIONS`). Every mistake is an
:class:`ExperimentError` naming the file (and the line, for TOML syntax; the
key, for a creature file), found before any run starts, and nothing that is
not a regular file is opened (a FIFO would block the open for good).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
import re
import reprlib
import stat
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gpdsl.errors import DslError, Pos
from gpdsl.evolution.options import CHAPTER, GENOMES, Options, OptionError
from gpdsl.syntax import ast as A

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["Experiment", "Config", "CreatureRef", "RunSpec", "ExperimentError",
           "load_experiment", "parse_experiment", "EXAMPLE"]

#: The example of the module notes, as a file's text.
EXAMPLE = __doc__.split("Example (the one", 1)[1].split("::\n\n", 1)[1].split(
    "\n\nAn option's key", 1)[0]
EXAMPLE = "\n".join(line[4:] for line in EXAMPLE.splitlines()) + "\n"

_TOP_KEYS = ("creatures", "seeds", "threshold", "baselines", "out", "options", "configs",
             "name")
# fullmatch, never match with "$": "$" also matches before a final newline, and a
# configuration named "x\n" made a folder of that name.
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


class ExperimentError(DslError):
    """A mistake in an experiment file, or a run directory that does not fit it."""


class CreatureFileError(ExperimentError):
    """A creature file the experiment names cannot be used: the experiment file
    and its key first (``e.toml: creatures[0]: ``), then the creature file's own
    error, located in that file (``walker.gp:3:5: error: ...``)."""

    def __init__(self, path: Path, key: str, inner: DslError) -> None:
        super().__init__(f"{key}: {inner.message}", str(path))
        self.key = key
        self.inner = inner

    def render(self) -> str:
        return f"{self.filename}: {self.key}: {self.inner.render()}"


@dataclass(frozen=True, slots=True)
class CreatureRef:
    """A creature of the experiment: its file, its name, its checked declaration and
    the file's module (for seed controllers and baselines)."""

    path: Path
    name: str
    creature: A.Creature = field(repr=False)
    module: A.Module = field(repr=False, compare=False)


@dataclass(frozen=True, slots=True)
class Config:
    """A named configuration: its genome, seed controllers and options (without a
    seed; :meth:`options_for` adds one)."""

    name: str
    genome: str
    seed_controllers: tuple[str, ...]
    values: dict[str, Any]

    def options_for(self, seed: int) -> Options:
        return Options(**{**self.values, "seed": seed}).for_genome(self.genome)


@dataclass(frozen=True, slots=True)
class RunSpec:
    """One run of the grid: a configuration on a creature with a seed, and where
    its run directory goes."""

    config: Config
    creature: CreatureRef
    seed: int
    rundir: Path

    @property
    def label(self) -> str:
        return f"{self.config.name}/{self.creature.name}/seed-{self.seed}"


@dataclass(frozen=True, slots=True)
class Experiment:
    """A checked experiment file (see the module notes)."""

    path: Path
    name: str
    creatures: tuple[CreatureRef, ...]
    configs: tuple[Config, ...]
    seeds: tuple[int, ...]
    thresholds: dict[str, float]
    baselines: tuple[str, ...]
    out: Path

    def runs(self) -> list[RunSpec]:
        """Every run, configuration by configuration, creature by creature, seed by
        seed: the order they are started in and listed in the summary."""
        return [RunSpec(c, k, s, self.out / c.name / k.name / f"seed-{s}")
                for c in self.configs for k in self.creatures for s in self.seeds]

    def threshold(self, creature: str) -> float:
        return self.thresholds[creature]


def _error(path: Path, message: str, line: int = 0, column: int = 0) -> ExperimentError:
    return ExperimentError(message, str(path), line, column)


_FIELDS = {f.name: f for f in dataclasses.fields(Options)}
_EXTRA = ("genome", "seed_controllers", "chapter")


def _key(raw: str) -> str:
    return raw.replace("-", "_")


#: gpdsl evolve's flags that set an option under another name, as TOML keys:
#: the ``--no-X`` of an on/off option (``no-evolve-every = true`` is
#: ``evolve-every = false``), ``--allow-copies`` (``no-copies`` off) and the
#: singular ``--seed-controller``. Each maps to (option, negated).
_ALIASES: dict[str, tuple[str, bool]] = {
    "allow_copies": ("no_copies", True),
    # Every on/off option has its --no-X, but no_copies, whose "off" is --allow-copies.
    **{f"no_{k}": (k, True) for k, f in _FIELDS.items()
       if str(f.type) in ("bool", "bool | None") and not k.startswith("no_")},
    "seed_controller": ("seed_controllers", False),
}
#: gpdsl evolve's flags that are not options of a configuration, and why.
_NOT_OPTIONS = {
    "out": "the run directories are the experiment's (OUT/CONFIG/CREATURE/seed-N); "
           "use the top-level 'out'",
    "resume": "gpdsl experiment resumes interrupted runs itself",
    "workers": "pass --workers to gpdsl experiment",
    "executor": "pass --executor to gpdsl experiment",
    "quiet": "pass -q to gpdsl experiment",
    "creature": "the creatures are the experiment's top-level 'creatures'",
    "repair": "gpdsl experiment resumes interrupted runs itself",
}


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxstring, _REPR.maxother, _REPR.maxlist = 3, 80, 80, 8


def _show(value: Any) -> str:
    """A value of the file in a message: shortened, and never deeper than a few
    levels (a list nested a thousand deep must not overflow the stack)."""
    return _REPR.repr(value)


def _options(path: Path, where: str, table: Any) -> dict[str, Any]:
    if not isinstance(table, dict):
        raise _error(path, f"{where} must be a table of options")
    out: dict[str, Any] = {}
    out_raw: dict[str, str] = {}
    for raw, value in table.items():
        key = _key(raw)
        if key == "seed":
            raise _error(path, f"{where}: 'seed' is not an option of an experiment; list "
                               "the seeds with the top-level 'seeds'")
        if key in _ALIASES and key not in _FIELDS:
            key, negated = _ALIASES[key]
            if negated:
                if not isinstance(value, bool):
                    raise _error(path, f"{where}: {raw} must be true or false, found "
                                       f"{_show(value)}")
                value = not value
            elif isinstance(value, str):  # seed-controller = "trot": one controller
                value = [value]
        if key in _NOT_OPTIONS:
            raise _error(path, f"{where}: {raw!r} is not an option of a configuration: "
                               f"{_NOT_OPTIONS[key]}")
        if isinstance(value, dict):
            raise _error(path, f"{where}: {raw!r} is a table, not an option; a "
                               "configuration name with a dot needs quotes: "
                               f"[configs.\"{where[9:-1]}.{raw}\"]")
        if key not in _FIELDS and key not in _EXTRA:
            names = sorted(k.replace("_", "-") for k in (*_FIELDS, *_EXTRA, *_ALIASES)
                           if k != "seed")
            raise _error(path, f"{where}: unknown option {raw!r}{_did_you_mean(raw, names)}; "
                               f"options: {', '.join(names)}")
        if key in out:
            raise _error(path, f"{where}: option {raw!r} is given twice (also as "
                               f"{out_raw[key]!r})")
        out_raw[key] = raw
        out[key] = value
    return out


def _config(path: Path, name: str, shared: dict[str, Any], own: dict[str, Any]) -> Config:
    if not _NAME.fullmatch(name):
        raise _error(path, f"configuration name {name!r} must be letters, digits, '.', "
                           "'_' or '-' (it names a folder)")
    merged = {**shared, **own}
    genome = merged.pop("genome", None)
    if genome not in GENOMES:
        raise _error(path, f"configuration {name!r}: genome must be \"tree\" or "
                           f"\"sequence\", found {_show(genome)}")
    seeds = merged.pop("seed_controllers", [])
    if not isinstance(seeds, list) or not all(isinstance(s, str) for s in seeds):
        raise _error(path, f"configuration {name!r}: seed-controllers must be a list of "
                           "controller names")
    chapter = merged.pop("chapter", False)
    if not isinstance(chapter, bool):
        raise _error(path, f"configuration {name!r}: chapter must be true or false")
    values = {**(CHAPTER if chapter else {}), **merged}
    try:
        values = {k: v for k, v in Options(**{**values, "seed": 0}).to_json().items()
                  if k in values}
    except OptionError as err:
        raise _error(path, f"configuration {name!r}: "
                           f"{err.spelled(lambda k: k.replace('_', '-'))}") from None
    except (TypeError, ValueError) as err:
        raise _error(path, f"configuration {name!r}: {err}") from None
    return Config(name, genome, tuple(seeds), values)


def _creature(path: Path, index: int, spec: Any) -> CreatureRef:
    from gpdsl.syntax.parser import load
    from gpdsl.types import check

    key = f"creatures[{index}]"
    if not isinstance(spec, str) or not spec:
        raise _error(path, f"{key}: creatures must be strings FILE or FILE:NAME, found "
                           f"{_show(spec)}")
    file, sep, name = spec.rpartition(":")
    if not sep or not file or "/" in name or name.endswith(".gp"):
        file, name = spec, ""
    if "\0" in file:
        raise _error(path, f"{key}: {_show(file)} has a NUL character; no file is named so")
    where = (path.parent / file).resolve()
    _regular_file(path, key, file, where)
    try:
        module = check(load(where))
    except DslError as err:
        raise CreatureFileError(path, key, err) from None
    found = module.creatures
    if name:
        body = module.creature(name)
        if body is None:
            raise _error(path, f"{key}: {file} has no creature {name!r}; creatures there: "
                               f"{', '.join(c.name for c in found) or 'none'}")
    elif len(found) == 1:
        body = found[0]
    else:
        raise _error(path, f"{key}: {file} has {len(found)} creatures "
                           f"({', '.join(c.name for c in found) or 'none'}); "
                           f"write {file}:NAME")
    return CreatureRef(where, body.name, body, module)


def _regular_file(path: Path, key: str, file: str, where: Path) -> None:
    """Refuse what is not a regular file before opening it: a FIFO would block the
    open for good, a device (``/dev/zero``) never ends, a folder is no program."""
    try:
        mode = os.stat(where).st_mode
    except OSError as err:
        hint = ""
        try:  # WALKER.GP for walker.gp: a case-sensitive file system says no such file
            near = [n for n in os.listdir(where.parent) if n.lower() == where.name.lower()]
            if near:
                hint = f"; did you mean {near[0]}?"
        except OSError:
            pass
        raise _error(path, f"{key}: cannot read {file}: {err.strerror or err}{hint}") from None
    if stat.S_ISREG(mode):
        return
    what = "a folder" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode) \
        else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "not a regular file"
    raise _error(path, f"{key}: {file} is {what}, not a .gp file")


def _seeds(path: Path, value: Any) -> tuple[int, ...]:
    if isinstance(value, int) and not isinstance(value, bool):
        if not 1 <= value <= 10000:
            raise _error(path, f"seeds = N needs 1 <= N <= 10000, found {value}")
        return tuple(range(value))
    if isinstance(value, list) and value and all(
            isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in value):
        if len(set(value)) != len(value):
            raise _error(path, "seeds repeat a seed")
        return tuple(value)
    raise _error(path, f"seeds must be a count or a list of non-negative integers, "
                       f"found {_show(value)}")


def _did_you_mean(word: str, names: list[str]) -> str:
    near = difflib.get_close_matches(word.replace("_", "-"), names, n=1)
    return f" (did you mean {near[0]!r}?)" if near else ""


def _thresholds(path: Path, value: Any, names: list[str]) -> dict[str, float]:
    def number(v: Any, where: str) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise _error(path, f"{where} must be a number of cm, found {_show(v)}")
        return float(v)

    if isinstance(value, dict):
        unknown = sorted(set(value) - set(names))
        if unknown:
            raise _error(path, f"threshold names creature(s) not in the experiment: "
                               f"{', '.join(unknown)}")
        missing = [n for n in names if n not in value]
        if missing:
            raise _error(path, f"threshold has no value for {', '.join(missing)}")
        return {n: number(value[n], f"threshold.{n}") for n in names}
    t = number(value, "threshold")
    return {n: t for n in names}


def parse_experiment(text: str, path: str | Path, out: str | Path | None = None
                     ) -> Experiment:
    """Check an experiment file's ``text`` (its path resolves relative paths) and
    return the experiment. ``out`` overrides the file's ``out``."""
    path = Path(path)
    # A byte-order mark is no part of the text (editors do not show it), as in .gp files.
    text = text.removeprefix("\ufeff")
    try:
        return _parse(text, path, out)
    except RecursionError:  # tomllib recurses per level of [ or {: a thousand is too deep
        raise _error(path, "not valid TOML for an experiment: values nested too deeply "
                           "(arrays or inline tables inside each other)") from None


def _parse(text: str, path: Path, out: str | Path | None) -> Experiment:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        found = re.search(r"\(at line (\d+), column (\d+)\)", str(err))
        message = re.sub(r"\s*\(at line \d+, column \d+\)", "", str(err))
        line, col = (int(found.group(1)), int(found.group(2))) if found else (0, 0)
        raise ExperimentError.at(f"not valid TOML: {message}", Pos(line, col) if line
                                 else None, str(path), text) from None
    unknown = sorted(set(data) - set(_TOP_KEYS))
    if unknown:
        hints = "".join(_did_you_mean(k, list(_TOP_KEYS)) for k in unknown)
        raise _error(path, f"unknown key(s) {', '.join(unknown)}{hints}; an experiment has "
                           f"{', '.join(_TOP_KEYS)}")
    for key in ("creatures", "seeds", "threshold", "configs"):
        if key not in data:
            raise _error(path, f"an experiment needs '{key}' (see gpdsl experiment --help)")
    if not isinstance(data["creatures"], list) or not data["creatures"]:
        raise _error(path, "creatures must be a non-empty list of FILE or FILE:NAME")
    creatures = tuple(_creature(path, i, c) for i, c in enumerate(data["creatures"]))
    names = [c.name for c in creatures]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise _error(path, f"creature(s) {', '.join(twice)} listed twice (run directories "
                           "are named by creature)")
    shared = _options(path, "[options]", data.get("options", {}))
    configs_table = data["configs"]
    if not isinstance(configs_table, dict) or not configs_table:
        raise _error(path, "configs must hold at least one [configs.NAME] table")
    configs = tuple(_config(path, name, shared, _options(path, f"[configs.{name}]", own))
                    for name, own in configs_table.items())
    for cfg in configs:
        for ref in creatures:
            for seed_name in cfg.seed_controllers:
                decl = ref.module.find(seed_name)
                if not isinstance(decl, (A.Controller, A.Sequence)) \
                        or decl.creature != ref.name:
                    raise _error(path, f"configuration {cfg.name!r}: {ref.path.name} has no "
                                       f"controller {seed_name!r} for creature {ref.name!r}")
    baselines = data.get("baselines", [])
    if not isinstance(baselines, list) or not all(isinstance(b, str) for b in baselines):
        raise _error(path, "baselines must be a list of controller names")
    for b in baselines:
        if not any(isinstance(baseline := r.module.find(b), (A.Controller, A.Sequence))
                   and baseline.creature == r.name for r in creatures):
            raise _error(path, f"baseline {b!r} is no controller of the experiment's "
                               "creatures")
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise _error(path, f"name must be letters, digits, '.', '_' or '-', found {_show(name)}")
    if out is not None:
        target = Path(out)
    elif "out" in data:
        if not isinstance(data["out"], str) or not data["out"]:
            raise _error(path, "out must be a folder name")
        target = path.parent / data["out"]
    else:
        target = Path("runs") / name
    return Experiment(path, name, creatures, configs, _seeds(path, data["seeds"]),
                      _thresholds(path, data["threshold"], names), tuple(baselines), target)


def load_experiment(path: str | Path, out: str | Path | None = None) -> Experiment:
    """Read and check the experiment file at ``path``."""
    path = Path(path)
    try:
        # Like a creature file: a FIFO or a device is refused before it is opened
        # (the open of a FIFO blocks; /dev/zero never ends).
        mode = os.stat(path).st_mode
        if not stat.S_ISREG(mode):
            raise _error(path, "a folder, not an experiment file" if stat.S_ISDIR(mode)
                         else "not a regular file (a FIFO or a device?); give a .toml file")
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise _error(path, "not UTF-8 text") from None
    except (OSError, ValueError) as err:  # ValueError: a NUL in the path
        raise _error(path, f"cannot read: {getattr(err, 'strerror', None) or err}") from None
    return parse_experiment(text, path, out)
