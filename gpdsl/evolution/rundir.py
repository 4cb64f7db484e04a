"""The run directory: the only state a run has, in text formats only.

Layout (fixed by the lead, read by ``gpdsl report``, ``gpdsl diff``, ``gpdsl play``)::

    RUNDIR/run.json  source.gp  generations.jsonl  timing.jsonl  best.gp
           checkpoint.json  population/gen-NNNN.gp  lineage/gen-NNNN.jsonl

Why text only: a run directory gets shared, and loading one must never be able to
run code. So there is no pickle anywhere, JSON is read strictly (no NaN or
Infinity) and genotypes are gpdsl source read back with :func:`gpdsl.parse`.

Why every file is written atomically (temporary file in the same folder, fsync,
``os.replace``, fsync of the folder): a run may be killed at any instant, even
with ``kill -9``, or lose power, and ``--resume`` must then find every file
either as it was or as it is meant to be, never half written. Even the JSON Lines files are rewritten whole rather than
appended to, so a killed run never leaves a torn line; they are small (one line
per generation).

Each ``checkpoint.json`` also lists what every file it vouches for holds (size
and SHA-256: :mod:`gpdsl.evolution.manifest`), so that ``--resume`` finds a file
damaged since then instead of continuing from it; a directory being written is
locked (:mod:`gpdsl.evolution.lock`, the file ``.gpdsl-lock`` while it is held).

The helpers :func:`load_generation` and :func:`best_of` are what other commands
use to read a run.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gpdsl.errors import DslError
from gpdsl.files import TMP_PREFIX, atomic_file, write_atomic
from gpdsl.syntax import ast as A

__all__ = [
    "FORMAT", "CHECKPOINT_FORMAT", "TMP_PREFIX", "DIR_MODE", "RunError", "Member",
    "individual_name", "population_path", "lineage_path", "write_text", "atomic_file",
    "read_json", "read_lines", "write_lines", "read_run", "read_checkpoint", "is_run",
    "population_block", "invalid_comment", "parse_fitness", "load_generation", "best_of", "clean_stale",
]

FORMAT = "gpdsl-run/1"
CHECKPOINT_FORMAT = "gpdsl-checkpoint/1"
#: Temporary files start with this; a resumed run deletes the ones a kill left.
FITNESS_COMMENT = "# fitness: "
#: ``# invalid: REASON`` marks an invalid evaluation (a key of
#: gpdsl.world.guard.REASONS); runs of gpdsl 0.1 wrote ``# exploded``.
INVALID_COMMENT = "# invalid: "
EXPLODED_COMMENT = "# exploded"


class RunError(DslError):
    """A problem with a run directory or a run's setup rather than with a line of
    a program: rendered ``PATH: error: MESSAGE`` (no line and column to show)."""


@dataclass(frozen=True, slots=True)
class Member:
    """One individual of a generation as read back from a run directory."""

    name: str
    genotype: A.Controller | A.Sequence
    fitness: float
    invalid: str | None = None

    @property
    def exploded(self) -> bool:
        """Whether the evaluation was invalid, whatever the reason."""
        return self.invalid is not None


def individual_name(generation: int, index: int) -> str:
    return f"g{generation:04d}i{index:04d}"


def population_path(rundir: Path, generation: int) -> Path:
    return rundir / "population" / f"gen-{generation:04d}.gp"


def lineage_path(rundir: Path, generation: int) -> Path:
    return rundir / "lineage" / f"gen-{generation:04d}.jsonl"


# --- writing ----------------------------------------------------------------------

def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


#: Permissions new folders get (mkdtemp would make them private to their owner;
#: a run directory is meant to be shared). Files: see gpdsl.files.
DIR_MODE = 0o777 & ~_umask()


def write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    write_atomic(path, text)


def dumps(obj: Any) -> str:
    """One-line JSON, keys in the order given, no NaN (fitness values are finite)."""
    return json.dumps(obj, allow_nan=False, ensure_ascii=False)


def write_lines(path: Path, lines: list[str]) -> None:
    write_text(path, "".join(line + "\n" for line in lines))


# --- reading -----------------------------------------------------------------------

def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON")


def read_json(path: Path) -> Any:
    """Strict JSON from ``path`` (no NaN/Infinity); a :class:`RunError` otherwise."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise RunError(f"cannot read: {err.strerror or err}", str(path), 0, 0) from None
    except UnicodeDecodeError:
        raise RunError("not UTF-8 text", str(path), 0, 0) from None
    try:
        return json.loads(text, parse_constant=_no_constant)
    except json.JSONDecodeError as err:
        raise RunError(f"not valid JSON: {err.msg}", str(path), err.lineno, err.colno) from None
    except ValueError as err:
        raise RunError(f"not valid JSON: {err}", str(path), 0, 0) from None


def read_lines(path: Path) -> list[str]:
    """The lines of a JSON Lines file (none when it does not exist yet)."""
    try:
        return path.read_text(encoding="utf-8").splitlines()
    except FileNotFoundError:
        return []


def is_run(path: Path) -> bool:
    """Whether ``path`` looks like a run directory (it has a ``run.json``)."""
    return (path / "run.json").is_file()


def _need(data: Any, key: str, kind: type | tuple[type, ...], path: Path) -> Any:
    if not isinstance(data, dict) or key not in data or not isinstance(data[key], kind) \
            or (kind is int and isinstance(data[key], bool)):
        raise RunError(f"missing or malformed {key!r}; is this a gpdsl run directory?",
                       str(path), 0, 0)
    return data[key]


def read_run(rundir: Path) -> dict[str, Any]:
    """``run.json``, checked for the fields a run needs."""
    path = rundir / "run.json"
    if not path.is_file():
        raise RunError("not a gpdsl run directory (it has no run.json)", str(rundir), 0, 0)
    data = read_json(path)
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise RunError(f"not a {FORMAT} run description", str(path), 0, 0)
    _need(data, "creature", str, path)
    _need(data, "source", str, path)
    _need(data, "options", dict, path)
    seeds = _need(data, "seed_controllers", list, path)
    if not all(isinstance(name, str) for name in seeds):
        raise RunError("'seed_controllers' must be a list of names", str(path), 0, 0)
    if data.get("genome") not in ("tree", "sequence"):
        raise RunError("'genome' must be \"tree\" or \"sequence\"", str(path), 0, 0)
    return data


def read_checkpoint(rundir: Path) -> dict[str, Any] | None:
    """``checkpoint.json``, or None when no generation has finished yet."""
    path = rundir / "checkpoint.json"
    if not path.exists():
        return None
    data = read_json(path)
    if not isinstance(data, dict) or data.get("format") != CHECKPOINT_FORMAT:
        raise RunError(f"not a {CHECKPOINT_FORMAT} checkpoint", str(path), 0, 0)
    _need(data, "generation", int, path)
    if data["generation"] < 0:
        raise RunError(f"'generation' is {data['generation']}, not a finished generation "
                       "(0 or more); the checkpoint is damaged", str(path), 0, 0)
    _need(data, "rng", dict, path)
    _need(data, "names", list, path)
    best = _need(data, "best", dict, path)
    _need(best, "name", str, path)
    _need(best, "generation", int, path)
    _need(best, "fitness", (int, float), path)
    return data


# --- populations ----------------------------------------------------------------------

#: Heads the creature at the end of every population file.
CREATURE_COMMENT = "# The run's creature, so that this file checks on its own."


def invalid_comment(invalid: str) -> str:
    return INVALID_COMMENT + invalid


def population_block(text: str, name: str, fitness: float, invalid: str | None) -> str:
    """One individual of ``population/gen-NNNN.gp``: its fitness comment(s), then
    its canonical source. ``text`` is the canonical source under any name (the
    engine keeps it under a fixed name as its cache key); the header gets ``name``.
    """
    keyword, _, rest = text.partition(" ")
    _, _, rest = rest.partition(" ")  # drop the old name
    head = f"{FITNESS_COMMENT}{fitness!r}\n"
    if invalid is not None:
        head += invalid_comment(invalid) + "\n"
    return f"{head}{keyword} {name} {rest}"


def parse_fitness(leading: tuple[str, ...], where: str) -> tuple[float, str | None]:
    """The fitness and the invalid reason (None when valid) from an individual's
    leading comments."""
    fitness: float | None = None
    invalid: str | None = None
    for line in leading:
        if line.startswith(INVALID_COMMENT):
            invalid = line[len(INVALID_COMMENT):].strip() or "exploded"
        elif line.strip() == EXPLODED_COMMENT:
            invalid = "exploded"
        if line.startswith(FITNESS_COMMENT):
            words = line[len(FITNESS_COMMENT):].split()
            word = words[0] if words else ""
            try:
                fitness = float(word)  # float(), never eval
            except ValueError:
                raise RunError(f"malformed fitness comment {line!r}", where, 0, 0) from None
    if fitness is None:
        raise RunError("an individual without a '# fitness:' comment", where, 0, 0)
    return fitness, invalid


def _source(rundir: Path) -> tuple[dict[str, Any], A.Creature]:
    from gpdsl.syntax.parser import load
    from gpdsl.types import check

    run = read_run(rundir)
    module = check(load(rundir / "source.gp"))
    creature = module.creature(run["creature"])
    if creature is None:
        raise RunError(f"source.gp has no creature {run['creature']!r}",
                       str(rundir / "source.gp"), 0, 0)
    return run, creature


def load_generation(rundir: str | os.PathLike[str], generation: int
                    ) -> tuple[A.Module, list[Member]]:
    """Generation ``generation`` of a run: the parsed module (the population's
    declarations and the run's creature, so ``module.creature(name)`` and
    ``module.find("g0003i0017")`` work) and its individuals in order, with their
    fitness. Parsed with :func:`gpdsl.parse` and type-checked; nothing is eval'ed.
    Population files carry the creature; those of older runs do not, and get
    source.gp's.
    """
    from gpdsl.syntax.parser import parse
    from gpdsl.syntax.printer import format
    from gpdsl.types import check

    root = Path(rundir)
    _, creature = _source(root)
    path = population_path(root, generation)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise RunError(f"no generation {generation} in this run ({err.strerror or err})",
                       str(path), 0, 0) from None
    try:
        module: A.Module | None = parse(text, filename=str(path))
    except DslError:
        module = None  # an older run's file: its sequences name a creature it lacks
    if module is None or module.creature(creature.name) is None:
        # The creature goes *after* the population so that line numbers in errors
        # are the population file's own.
        module = parse(text + "\n" + format(creature), filename=str(path))
    elif module.creature(creature.name) != creature:
        raise RunError(f"its creature '{creature.name}' differs from source.gp's",
                       str(path), 0, 0)
    module = check(module)
    members = []
    for decl in module.decls:
        if isinstance(decl, (A.Controller, A.Sequence)):
            fitness, invalid = parse_fitness(decl.leading, f"{path}:{decl.name}")
            members.append(Member(decl.name, decl, fitness, invalid))
    return module, members


def best_of(rundir: str | os.PathLike[str], generation: int | None = None
            ) -> tuple[A.Module, Member]:
    """The best individual of ``generation`` (highest fitness, the first on a tie),
    or, with ``generation=None``, the run's ``best.gp`` (the best so far,
    simplified, named ``best``)."""
    from gpdsl.syntax.parser import load
    from gpdsl.types import check

    root = Path(rundir)
    if generation is not None:
        module, members = load_generation(root, generation)
        if not members:
            raise RunError(f"generation {generation} is empty",
                           str(population_path(root, generation)), 0, 0)
        top = members[0]
        for m in members[1:]:
            if m.fitness > top.fitness:
                top = m
        return module, top
    path = root / "best.gp"
    if not path.is_file():
        read_run(root)  # a clear error when it is no run at all
        raise RunError("no best.gp yet: no generation has finished", str(path), 0, 0)
    module = check(load(path))
    decl = module.find("best")
    if not isinstance(decl, (A.Controller, A.Sequence)):
        raise RunError("best.gp has no controller named 'best'", str(path), 0, 0)
    fitness, invalid = parse_fitness(decl.leading, str(path))
    return module, Member("best", decl, fitness, invalid)


def clean_stale(rundir: Path, done: int) -> None:
    """Remove what a killed run may have left beyond generation ``done``
    (temporary files, population and lineage files of an unfinished generation),
    so a resumed run ends with exactly the files of an uninterrupted one. Only
    the holder of the run directory's lock may call it (gpdsl.evolution.lock):
    another writer's temporary files are not debris."""
    for folder in (rundir, rundir / "population", rundir / "lineage"):
        if not folder.is_dir():
            continue
        for entry in folder.iterdir():
            if entry.name.startswith(TMP_PREFIX):
                if entry.is_dir() and not entry.is_symlink():
                    import shutil

                    shutil.rmtree(entry, ignore_errors=True)
                else:
                    entry.unlink(missing_ok=True)
                continue
            stem = entry.name.split(".")[0]
            if folder != rundir and stem.startswith("gen-") and stem[4:].isdigit() \
                    and int(stem[4:]) > done:
                entry.unlink(missing_ok=True)
