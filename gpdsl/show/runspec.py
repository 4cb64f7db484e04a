"""Controllers named by run-directory specs, for `gpdsl play`, `diff` and `report`.

A spec (the lead's run-directory layout) is one of

* ``RUNDIR`` — the run's best controller so far (``best.gp``);
* ``RUNDIR@GEN`` — the best individual of generation ``GEN``;
* ``RUNDIR@GEN:NAME`` — the individual ``NAME`` of generation ``GEN``.

A path is a run directory when it is a directory with a ``run.json``; anything
else is left to the caller (a FILE or FILE:NAME spec). Reading goes through
:mod:`gpdsl.evolution.rundir` (strict JSON, gpdsl source parsed with
:func:`gpdsl.parse`, nothing eval'ed), so every reader of a run agrees on its
format; this module only adds the spec syntax and the per-generation summary.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gpdsl.errors import DslError
from gpdsl.files import write_atomic
from gpdsl.syntax import ast as A

__all__ = ["ShowError", "write_text", "RunSpec", "split_spec", "resolve_spec",
           "read_generations", "improvements", "run_seconds"]


class ShowError(DslError):
    """A mistake about a file or a directory as a whole (no line to point at):
    rendered ``PATH: error: MESSAGE`` rather than with a ``:0:0`` location."""


def write_text(path: str, text: str | bytes) -> None:
    """Write ``path`` atomically; an OS failure is a :class:`ShowError`."""
    try:
        write_atomic(path, text)
    except OSError as err:
        raise ShowError(f"cannot write: {err.strerror or err}", path) from None


@dataclass(frozen=True, slots=True)
class RunSpec:
    rundir: str
    generation: int | None = None
    name: str | None = None

    def __str__(self) -> str:
        out = self.rundir
        if self.generation is not None:
            out += f"@{self.generation}"
        if self.name is not None:
            out += f":{self.name}"
        return out


def _is_run(path: str) -> bool:
    return os.path.isdir(path) and os.path.isfile(os.path.join(path, "run.json"))


def split_spec(spec: str) -> RunSpec | None:
    """The run spec ``spec`` stands for, or None when it names no run directory."""
    if _is_run(spec):
        return RunSpec(spec)
    base, at, rest = spec.rpartition("@")
    if not at or not _is_run(base):
        if os.path.isdir(spec):
            raise ShowError("not a gpdsl run directory (it has no run.json)", spec)
        return None
    gen_text, colon, name = rest.partition(":")
    if not gen_text.isdigit():
        raise ShowError(f"expected RUNDIR@GEN or RUNDIR@GEN:NAME with GEN a generation "
                       f"number, found '@{rest}'", spec)
    if colon and not name:
        raise ShowError("empty individual name after ':'", spec)
    return RunSpec(base, int(gen_text), name if colon else None)


def resolve_spec(rs: RunSpec) -> tuple[A.Module, A.Creature, A.Controller | A.Sequence, float]:
    """(module, creature, controller, recorded fitness) for a run spec; the module
    holds both the creature and the controller, already type-checked."""
    from gpdsl.evolution.rundir import best_of, load_generation, read_run

    run = read_run(Path(rs.rundir))
    if rs.generation is None and rs.name is None:
        module, member = best_of(rs.rundir)
    elif rs.name is None:
        module, member = best_of(rs.rundir, rs.generation)
    else:
        assert rs.generation is not None
        module, members = load_generation(rs.rundir, rs.generation)
        found = [m for m in members if m.name == rs.name]
        if not found:
            some = ", ".join(m.name for m in members[:3])
            raise ShowError(f"no individual '{rs.name}' in generation {rs.generation} "
                           f"(it has {len(members)}: {some}{', ...' if len(members) > 3 else ''})",
                           str(rs))
        member = found[0]
    creature = module.creature(member.genotype.creature) or module.creature(run["creature"])
    if creature is None:
        raise ShowError(f"no creature '{member.genotype.creature}' for {member.name}",
                       str(rs))
    return module, creature, member.genotype, member.fitness


def run_seconds(rundir: str) -> float | None:
    """The evaluation time the run used (None: the creature's own duration)."""
    from gpdsl.evolution.rundir import read_run

    value = read_run(Path(rundir)).get("options", {}).get("seconds")
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) \
        else None


_KEYS = ("generation", "best", "mean", "std", "min", "best_name", "best_size", "mean_size")


def read_generations(rundir: str) -> list[dict[str, Any]]:
    """``generations.jsonl`` as a list of dicts in generation order, each checked
    for the keys the report draws; a located DslError for a bad line."""
    path = os.path.join(rundir, "generations.jsonl")
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
    except FileNotFoundError:
        return []
    except (OSError, UnicodeDecodeError) as err:
        raise ShowError(f"cannot read: {err}", path) from None
    out = []
    for i, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line, parse_constant=_reject)
        except (json.JSONDecodeError, ValueError) as err:
            col = getattr(err, "colno", 1)
            raise ShowError(f"not valid JSON: {getattr(err, 'msg', err)}", path, i, col,
                           line) from None
        if not isinstance(row, dict) or any(k not in row for k in _KEYS):
            missing = [k for k in _KEYS if not isinstance(row, dict) or k not in row]
            raise ShowError(f"a generation record without {', '.join(missing)}", path, i, 1,
                           line)
        for k in _KEYS:
            v = row[k]
            ok = isinstance(v, str) if k == "best_name" else (
                isinstance(v, (int, float)) and not isinstance(v, bool))
            if not ok:
                raise ShowError(f"malformed {k!r} in a generation record", path, i, 1, line)
        out.append(row)
    out.sort(key=lambda r: r["generation"])
    return out


def _reject(name: str) -> Any:
    raise ValueError(f"{name} is not JSON")


def improvements(gens: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The generations whose best beat every earlier generation's, in order: the
    last is where the run's best was found, the one before it the previous best."""
    out: list[dict[str, Any]] = []
    for row in gens:
        if not out or row["best"] > out[-1]["best"]:
            out.append(row)
    return out
