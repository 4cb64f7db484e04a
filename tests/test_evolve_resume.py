"""Checkpoints and --resume: a run killed anywhere, even with SIGKILL in the middle
of a generation, resumes and ends byte-identical to an uninterrupted run."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from gpdsl.evolution import rundir as R
from gpdsl.evolution.engine import evolve, resume
from tests.evolve_support import (
    ROOT, assert_same_run, Crash, crash_after, reference_run, snapshot, write_program,
)

OPTIONS: dict[str, Any] = {"population": 12, "generations": 6, "seed": 11}


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """An uninterrupted run, and the program it ran."""
    return reference_run(tmp_path_factory.mktemp("reference"), OPTIONS)


@pytest.mark.parametrize("generation", [0, 2, 4])
def test_resume_after_a_crash_ends_identical(reference: tuple[Path, Path], tmp_path: Path,
                                            generation: int) -> None:
    program, expected = reference
    out = tmp_path / "run"
    with pytest.raises(Crash):
        evolve(str(program), "walker", "tree", out=out, workers=1,
               on_generation=crash_after(generation), **OPTIONS)
    assert json.loads((out / "checkpoint.json").read_text())["generation"] == generation
    result = resume(out, workers=1)
    assert result.generations == OPTIONS["generations"]
    assert_same_run(out, expected)


def test_resume_repairs_what_a_kill_leaves_behind(reference: tuple[Path, Path],
                                                  tmp_path: Path) -> None:
    """The debris of a run killed while writing generation 3: a temporary file, a
    torn population file, lineage and statistics lines ahead of the checkpoint."""
    program, expected = reference
    out = tmp_path / "run"
    with pytest.raises(Crash):
        evolve(str(program), "walker", "tree", out=out, workers=1,
               on_generation=crash_after(2), **OPTIONS)
    (out / f"{R.TMP_PREFIX}abc.tmp").write_text("half a checkpoint")
    (out / "population" / f"{R.TMP_PREFIX}x.tmp").write_text("# fitness: 1")
    R.population_path(out, 3).write_text("# fitness: 1.0\ncontroller g0003i0000 for wal")
    R.lineage_path(out, 3).write_text('{"name": "g0003i0000"}\n')
    (out / "generations.jsonl").write_text((out / "generations.jsonl").read_text() +
                                           '{"generation": 3, "be')
    resume(out, workers=1)
    assert_same_run(out, expected)


def test_killed_before_the_first_generation_restarts_from_scratch(
        reference: tuple[Path, Path], tmp_path: Path) -> None:
    program, expected = reference
    out = tmp_path / "run"
    with pytest.raises(Crash):
        evolve(str(program), "walker", "tree", out=out, workers=1,
               on_generation=crash_after(0), **OPTIONS)
    for name in ("checkpoint.json", "best.gp", "generations.jsonl", "timing.jsonl"):
        (out / name).unlink()
    R.population_path(out, 0).unlink()
    resume(out, workers=1)
    assert_same_run(out, expected)


def test_a_complete_run_resumes_to_itself_and_can_be_extended(
        reference: tuple[Path, Path], tmp_path: Path) -> None:
    program, expected = reference
    before = snapshot(expected)
    result = resume(expected, workers=1)
    assert snapshot(expected) == before
    assert result.generations == OPTIONS["generations"]
    # Extending a run gives the run that had asked for more generations from the start.
    longer = {**OPTIONS, "generations": OPTIONS["generations"] + 2}
    direct = tmp_path / "direct"
    evolve(str(program), "walker", "tree", out=direct, workers=1, **longer)
    extended = tmp_path / "extended"
    with pytest.raises(Crash):
        evolve(str(program), "walker", "tree", out=extended, workers=1,
               on_generation=crash_after(OPTIONS["generations"] - 1), **OPTIONS)
    resume(extended, workers=1, generations=longer["generations"])
    assert_same_run(extended, direct)
    with pytest.raises(R.RunError, match="would undo"):
        resume(extended, workers=1, generations=2)


def _checkpointed(out: Path) -> int:
    try:
        return json.loads((out / "checkpoint.json").read_text())["generation"]
    except (FileNotFoundError, json.JSONDecodeError, KeyError):
        return -1


def _start(args: list[str]) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": ROOT}
    return subprocess.Popen([sys.executable, "-m", "gpdsl.cli", "evolve", *args, "-q"],
                            cwd=ROOT, env=env, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _kill_during(proc: subprocess.Popen, out: Path, generation: int, delay: float) -> bool:
    """SIGKILL the process group once generation ``generation`` is checkpointed,
    ``delay`` seconds into the next one. False if the run ended first."""
    deadline = time.monotonic() + 120
    while _checkpointed(out) < generation:
        if proc.poll() is not None:
            return False
        assert time.monotonic() < deadline, "the run made no progress"
        time.sleep(0.005)
    time.sleep(delay)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    return True


def test_sigkill_mid_generation_then_resume_is_identical(tmp_path: Path) -> None:
    program = write_program(tmp_path)
    options = ["--population", "16", "--generations", "8", "--seed", "4"]
    expected = tmp_path / "expected"
    evolve(str(program), "walker", "tree", out=expected, workers=1, population=16,
           generations=8, seed=4)
    rnd = random.Random()
    first = rnd.randrange(0, 4)
    second = rnd.randrange(first + 1, 7)
    note = f"killed after generations {first} and {second}"
    out = tmp_path / "killed"
    proc = _start([str(program), "--creature", "walker", "--genome", "tree", *options,
                   "--out", str(out), "--workers", "2"])
    killed = _kill_during(proc, out, first, rnd.uniform(0.0, 0.05))
    assert killed, note
    # Resume, and kill the resumed run too, in-process evaluation this time.
    proc = _start(["--resume", str(out), "--workers", "1"])
    killed_again = _kill_during(proc, out, second, rnd.uniform(0.0, 0.05))
    proc = _start(["--resume", str(out)])
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err.decode()
    assert killed_again, note
    assert_same_run(out, expected)


def test_a_bad_checkpoint_is_an_error_that_changes_nothing(reference: tuple[Path, Path],
                                                           tmp_path: Path) -> None:
    program, _ = reference
    out = tmp_path / "run"
    with pytest.raises(Crash):
        evolve(str(program), "walker", "tree", out=out, workers=1,
               on_generation=crash_after(1), **OPTIONS)
    (out / f"{R.TMP_PREFIX}left.tmp").write_text("debris")
    checkpoint = json.loads((out / "checkpoint.json").read_text())
    for broken in ({**checkpoint, "rng": {"bit_generator": "MT19937", "state": {}}},
                   {**checkpoint, "names": checkpoint["names"][::-1]}):
        (out / "checkpoint.json").write_text(json.dumps(broken))
        before = snapshot(out)
        with pytest.raises(R.RunError):
            resume(out, workers=1, generations=9)
        assert snapshot(out) == before
