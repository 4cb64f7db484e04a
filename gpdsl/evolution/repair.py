"""Repairing a run directory whose files were damaged since their checkpoint.

``gpdsl evolve --resume DIR`` refuses a run directory whose files are not what
its checkpoint's manifest says (:mod:`gpdsl.evolution.manifest`), naming each
damaged file. :func:`repair` (``gpdsl evolve --resume DIR --repair``) puts them
back: a run is a deterministic function of its ``run.json``, ``source.gp`` (and
``seeds.gp``), so every other file can be recomputed from the seed.

How: the run is done again from generation 0, in a temporary folder next to the
run directory (``.gpdsl-tmp-NAME-repair-XXXX``), up to the last generation that
has a damaged file (the checkpoint's generation when ``generations.jsonl`` or
``timing.jsonl`` is damaged). Every file it recomputes must match the
checkpoint's manifest byte for byte, the intact ones included: otherwise the
rerun does not reproduce the run (another gpdsl or numpy version, say) and
nothing is changed. Then only the damaged files are replaced, each atomically;
``best.gp`` is recomputed from the population of its generation without any
rerun; the damaged lines of ``timing.jsonl`` (wall-clock times, which no rerun
reproduces) get the rerun's times, its intact lines stay. ``checkpoint.json`` is
not changed, and nothing beyond it either: ``--resume`` goes on from there.

``run.json``, ``source.gp`` and ``seeds.gp`` are what the run was started from
and cannot be recomputed: when one of them is damaged, the error says so and
gives its SHA-256, and nothing is changed. A damaged ``checkpoint.json`` cannot
say what the other files should hold: remove it, and ``--resume`` then redoes
the whole run from the seed. A run killed during a repair is repaired again
by the next one.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import shutil
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gpdsl.evolution import lock as L
from gpdsl.evolution import manifest as M
from gpdsl.evolution import rundir as R
from gpdsl.evolution.progress import Reporter
from gpdsl.files import write_atomic

__all__ = ["repair", "Repaired"]


@dataclass(frozen=True, slots=True)
class Repaired:
    """A file :func:`repair` recomputed, and what had been wrong with it."""

    path: str  # relative to the run directory
    problem: str


def repair(rundir: str | os.PathLike[str], *, workers: int | None = None,
           executor: str | cf.Executor | None = None,
           progress: bool | Reporter = False) -> list[Repaired]:
    """Recompute the files of the run in ``rundir`` that differ from what its
    checkpoint vouches for (see the module notes); returns them (none: nothing
    was damaged). Holds the run directory's lock. Raises a
    :class:`~gpdsl.evolution.rundir.RunError`, changing nothing, when a damaged
    file cannot be recomputed or the rerun does not reproduce the run."""
    root = Path(rundir)
    R.read_run(root)
    with L.hold(root, "gpdsl evolve --repair"):
        L.clean_stale_folders(root)
        return _repair(root, workers, executor, progress)


def _repair(root: Path, workers: int | None, executor: str | cf.Executor | None,
            progress: bool | Reporter) -> list[Repaired]:
    from gpdsl.evolution.engine import _Run, _run_seeds, prepare
    from gpdsl.evolution.options import Options

    run = R.read_run(root)
    try:
        options = Options.from_json(run["options"], run["genome"])
    except (TypeError, ValueError) as err:
        raise R.RunError(f"bad options: {err}", str(root / "run.json"), 0, 0) from None
    try:
        checkpoint = R.read_checkpoint(root)
    except R.RunError as err:
        err.message += ("; the checkpoint says what every other file should hold, so it "
                        "cannot be repaired: remove it, and gpdsl evolve --resume "
                        f"{root} redoes the run from its seed")
        raise
    if checkpoint is None:
        return []  # nothing is vouched for: --resume starts from generation 0
    done = checkpoint["generation"]
    damages = M.verify(root, checkpoint)
    if not damages:
        return []
    inputs = [d for d in damages if d.generation < 0]
    if inputs:
        raise M.damage_error(root, inputs, done)
    files: dict[str, Any] | None = checkpoint.get(M.KEY)
    setup = prepare(root / "source.gp", run["creature"], run["genome"], _run_seeds(root, run))
    damaged = {d.path for d in damages}
    until = max((d.generation for d in damages if d.path != "best.gp"), default=-1)
    from gpdsl.evolution.engine import _reporter
    from gpdsl.evolution.executors import open_evaluator

    tmp = Path(tempfile.mkdtemp(dir=root.parent, prefix=f"{R.TMP_PREFIX}{root.name}-repair-"))
    lock = L.lock_run(tmp, "gpdsl evolve --repair", shown=root)
    try:
        evaluator = open_evaluator(setup.creature, options.seconds, executor=executor,
                                   workers=workers)
        reporter = _reporter(progress) if until >= 0 else _reporter(False)
        try:
            for name in M.INPUTS:
                if (root / name).exists():
                    shutil.copyfile(root / name, tmp / name)
            (tmp / "population").mkdir()
            (tmp / "lineage").mkdir()
            state = _Run(tmp, setup.creature, setup.genome, options, evaluator, reporter, None)
            if until >= 0:
                state.run(0, None, setup.seeds, until=until)
        finally:
            reporter.close()
            evaluator.close()
        fresh = _recomputed(root, tmp, until, damaged, files)
        # Checked: now the damaged files are replaced, each atomically.
        for rel, data in fresh.items():
            write_atomic(root / rel, data)
        if "timing.jsonl" in damaged:
            R.write_lines(root / "timing.jsonl", _timing(root, tmp, done))
        if "best.gp" in damaged:
            from gpdsl.evolution.engine import _checkpoint_best

            text = _checkpoint_best(state, checkpoint, root)
            want = None if files is None else files.get("best.gp")
            if want is not None and M.digest(text.encode("utf-8")) != _plain(want):
                raise _not_reproduced(root, "best.gp")
            R.write_text(root / "best.gp", text)
    finally:
        lock.release()
        shutil.rmtree(tmp, ignore_errors=True)
    left = M.verify(root, checkpoint)
    if left:  # pragma: no cover - every damaged file was recomputed and checked
        raise M.damage_error(root, left, done)
    return [Repaired(d.path, d.problem) for d in damages]


def _plain(want: dict[str, Any]) -> dict[str, Any]:
    return {"size": want.get("size"), "sha256": want.get("sha256")}


def _not_reproduced(root: Path, rel: str) -> R.RunError:
    return R.RunError("redoing the run from its seed does not give the file its checkpoint "
                      "vouches for (was the run made with another version of gpdsl or "
                      "numpy?); nothing was changed", str(root / rel), 0, 0)


def _recomputed(root: Path, tmp: Path, until: int, damaged: set[str],
                files: dict[str, Any] | None) -> dict[str, bytes]:
    """The rerun's version of every damaged file but timing.jsonl and best.gp, after
    checking that the rerun reproduces every file it made up to ``until``."""
    made = [rel for g in range(until + 1) for rel in M.generation_files(g)]
    if "generations.jsonl" in damaged:
        made.append("generations.jsonl")
    out: dict[str, bytes] = {}
    for rel in made:
        data = (tmp / rel).read_bytes()
        if files is not None:
            if M.digest(data) != _plain(files[rel]):
                raise _not_reproduced(root, rel)
        elif rel not in damaged and (root / rel).read_bytes() != data:
            # An older checkpoint records no hashes: the intact files must agree.
            raise _not_reproduced(root, rel)
        if rel in damaged:
            out[rel] = data
    return out


def _timing(root: Path, tmp: Path, done: int) -> list[str]:
    """timing.jsonl: the intact lines kept, the rerun's where they are damaged."""
    import json

    old = R.read_lines(root / "timing.jsonl")
    new = R.read_lines(tmp / "timing.jsonl")
    lines = []
    for g in range(done + 1):
        line = old[g] if g < len(old) else ""
        try:
            item = json.loads(line)
        except ValueError:
            item = None
        lines.append(line if isinstance(item, dict) and item.get("generation") == g
                     else new[g])
    return lines
