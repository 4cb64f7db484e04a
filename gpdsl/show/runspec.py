"""What the show stage reads from run directories: the per-generation summary,
and the SPECs of :mod:`gpdsl.evolution.spec` (re-exported here for the pages).

Reading goes through :mod:`gpdsl.evolution.rundir` (strict JSON, gpdsl source
parsed with :func:`gpdsl.parse`, nothing eval'ed), so every reader of a run
agrees on its format.
"""

from __future__ import annotations

import json
import os
from typing import Any

from gpdsl.evolution.spec import (SPEC_HELP, PathError, RunSpec, Target, resolve,
                                  resolve_spec, run_seconds, split_spec)
from gpdsl.files import write_atomic

__all__ = ["ShowError", "write_text", "RunSpec", "Target", "resolve", "split_spec",
           "resolve_spec", "read_generations", "improvements", "run_seconds", "SPEC_HELP"]

#: A mistake about a file or a directory as a whole (one class for the whole CLI).
ShowError = PathError


def write_text(path: str, text: str | bytes) -> None:
    """Write ``path`` atomically; an OS failure is a :class:`ShowError`."""
    try:
        write_atomic(path, text)
    except OSError as err:
        raise ShowError(f"cannot write: {err.strerror or err}", path) from None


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
