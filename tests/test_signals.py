"""Processes and signals, for real: pool workers (and multiprocessing's resource
tracker) die with a parent killed with ``kill -9``; SIGTERM, to the parent or to
its whole process group, stops a run like Ctrl-C (one line, exit 143, no
leaked-semaphore warning); a Ctrl-C that lands in a finaliser (where Python
drops the exception) still stops the run; Ctrl-C at random moments always
stops it; ``--workers 1000`` starts only the processes the work can use; and
``gpdsl experiment`` stops the same way."""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gpdsl.evolution.executors import usable_cpus
from tests.evolve_support import (
    ROOT, WALKER2, assert_same_run, checkpointed, children, cmdline, reference_run,
    start_gpdsl, wait_for_checkpoint,
)

OPTIONS = {"population": 10, "generations": 12, "seed": 7}
ARGS = ["--creature", "walker", "--genome", "tree", "--population", "10",
        "--generations", "12", "--seed", "7"]

pytestmark = pytest.mark.skipif(not os.path.isdir("/proc/self"),
                                reason="finds processes in Linux /proc")


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The program and its unbroken run."""
    return reference_run(tmp_path_factory.mktemp("reference"), OPTIONS)


def _start(args: list[str], **kw: object) -> subprocess.Popen:
    # Its own session, so a signal to its process group reaches only the run.
    return start_gpdsl(args, start_new_session=True, **kw)


def _alive(pid: int) -> bool:
    """Running (a zombie waiting for a parent that does not reap it is dead)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] not in ("Z", "X")


def _wait_gone(pids: list[int], seconds: float) -> list[int]:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        alive = [p for p in pids if _alive(p)]
        if not alive:
            return []
        time.sleep(0.05)
    return [p for p in pids if _alive(p)]


def _kill(pids: list[int]) -> None:
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


def _pool_started(proc: subprocess.Popen) -> list[int]:
    """The pool worker and resource tracker of ``proc``, once both run."""
    deadline = time.monotonic() + 60
    while True:
        kids = children(proc.pid)
        kinds = [cmdline(k) for k in kids]
        if any("spawn_main" in k for k in kinds) and any("resource_tracker" in k
                                                         for k in kinds):
            return kids
        assert proc.poll() is None, proc.communicate()[1]
        assert time.monotonic() < deadline, "no pool started"
        time.sleep(0.01)


# --- processes die with their parent ------------------------------------------------------

def test_pool_workers_die_with_a_parent_killed_with_sigkill(reference, tmp_path: Path
                                                            ) -> None:
    program, _ = reference
    out = tmp_path / "run"
    proc = _start(["evolve", str(program), *ARGS, "--generations", "400", "--workers", "2",
                   "--out", str(out)])
    kids: list[int] = []
    try:
        wait_for_checkpoint(proc, out, 0)
        kids = _pool_started(proc)
        os.kill(proc.pid, signal.SIGKILL)
        t0 = time.monotonic()
        # Nothing holds the parent's stdout and stderr open any more: EOF.
        proc.communicate(timeout=15)
        assert time.monotonic() - t0 < 10
        assert _wait_gone(kids, 10) == [], [cmdline(k) for k in kids]
    finally:
        _kill([*kids, proc.pid])


# --- SIGTERM --------------------------------------------------------------------------------

@pytest.mark.parametrize("to", ["the parent", "the process group"])
def test_sigterm_stops_a_run_like_ctrl_c(reference, tmp_path: Path, to: str) -> None:
    program, expected = reference
    out = tmp_path / "run"
    proc = _start(["evolve", str(program), *ARGS, "--workers", "2", "--out", str(out)])
    kids: list[int] = []
    try:
        wait_for_checkpoint(proc, out, 1)
        kids = children(proc.pid)
        time.sleep(random.uniform(0.0, 0.05))
        if to == "the parent":
            os.kill(proc.pid, signal.SIGTERM)
        else:
            os.killpg(proc.pid, signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 143, err
        assert err.count("terminated") == 1, err
        assert f"terminated; continue with: gpdsl evolve --resume {out}\n" in err, err
        assert "Traceback" not in err and "leaked" not in err, err
        assert _wait_gone(kids, 10) == []
    finally:
        _kill([*kids, proc.pid])
    done = subprocess.run([sys.executable, "-m", "gpdsl.cli", "evolve", "--resume", str(out),
                           "-q"], cwd=ROOT, env={**os.environ, "PYTHONPATH": ROOT},
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert_same_run(out, expected)


# --- Ctrl-C ---------------------------------------------------------------------------------

#: ``gpdsl`` with a finaliser that gets the signal: the 30th evaluation drops a
#: cffi object whose ``ffi.gc`` callback (as pymunk frees its spaces) sends the
#: signal and runs on, so the signal's exception is raised inside the callback,
#: where Python prints "Exception ignored from callback for ffi.gc" and goes on.
FINALISER = """
import os, signal, sys
import cffi
import gpdsl.world.simulate as S

ffi, real, calls = cffi.FFI(), S.evaluate, [0]
SIGNAL = getattr(signal, sys.argv.pop(1))

def finaliser(_):
    os.kill(os.getpid(), SIGNAL)
    for _ in range(1000):  # the handler runs here, inside the callback
        pass

def evaluate(*args, **kw):
    calls[0] += 1
    if calls[0] == 30:
        handle = ffi.gc(ffi.new("int *"), finaliser)
        del handle
    return real(*args, **kw)

S.evaluate = evaluate
from gpdsl.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("name,code,word", [("SIGINT", 130, "interrupted"),
                                            ("SIGTERM", 143, "terminated")])
def test_an_interrupt_swallowed_by_a_finaliser_still_stops_the_run(
        reference, tmp_path: Path, name: str, code: int, word: str) -> None:
    program, expected = reference
    out = tmp_path / "run"
    proc = _start([name, "evolve", str(program), *ARGS, "--workers", "1", "--out", str(out)],
                  python=[sys.executable, "-c", FINALISER])
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    assert err.count(word) == 1, err
    assert f"{word}; continue with: gpdsl evolve --resume {out}" in err
    assert "Exception ignored" not in err and "Traceback" not in err, err
    assert checkpointed(out) < OPTIONS["generations"] - 1
    done = subprocess.run([sys.executable, "-m", "gpdsl.cli", "evolve", "--resume", str(out),
                           "-q"], cwd=ROOT, env={**os.environ, "PYTHONPATH": ROOT},
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert_same_run(out, expected)


@pytest.mark.slow
def test_ctrl_c_at_random_moments_always_stops_the_run(reference, tmp_path: Path) -> None:
    """20 runs evaluating in this process, each sent SIGINT at a random moment of
    its first two seconds: every one exits 130 with one line. (Before, 2 of 50
    went on to exit 0: the interrupt had landed in pymunk's space finaliser.)"""
    program, _ = reference
    rnd = random.Random()
    codes = []
    for k in range(20):
        out = tmp_path / f"run{k}"
        proc = _start(["evolve", str(program), *ARGS, "--generations", "1000",
                       "--workers", "1", "--out", str(out)])
        try:
            deadline = time.monotonic() + 60
            while not (out / "run.json").exists():
                assert proc.poll() is None and time.monotonic() < deadline
                time.sleep(0.002)
            time.sleep(rnd.uniform(0.0, 2.0))
            proc.send_signal(signal.SIGINT)
            _, err = proc.communicate(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
        codes.append(proc.returncode)
        assert proc.returncode == 130, (k, err)
        assert err.count("interrupted") == 1 and "Traceback" not in err, (k, err)
    assert codes == [130] * 20


# --- --workers beyond what the work can use --------------------------------------------------

def test_workers_beyond_what_a_generation_can_use_are_capped_and_said(
        reference, tmp_path: Path) -> None:
    program, _ = reference
    out = tmp_path / "run"
    population = 6
    proc = _start(["evolve", str(program), "--creature", "walker", "--population",
                   str(population), "--generations", "3", "--workers", "1000", "--out",
                   str(out)])
    most = 0
    while proc.poll() is None:
        most = max(most, len(children(proc.pid)))
        time.sleep(0.005)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    cap = min(population, max(2, usable_cpus()))
    why = "one per individual of a generation" if population <= max(2, usable_cpus()) \
        else "the usable CPUs; more processes would only share them"
    assert f"note: --workers 1000: using {cap} ({why})\n" in err, err
    # A pool of cap - 1 processes next to this one, and the resource tracker.
    assert most <= cap, most
    timing = [json.loads(line) for line in (out / "timing.jsonl").read_text().splitlines()]
    assert {t["workers"] for t in timing} == {cap}


# --- gpdsl experiment ------------------------------------------------------------------------

GRID = """
creatures = ["walker2.gp:walker"]
seeds = 3
threshold = 3.0
[options]
population = 8
generations = 40
[configs.tree]
genome = "tree"
"""


@pytest.mark.parametrize("name,code,word", [("SIGINT", 130, "interrupted"),
                                            ("SIGTERM", 143, "terminated")])
def test_an_experiment_stops_in_one_line(tmp_path: Path, name: str, code: int,
                                         word: str) -> None:
    (tmp_path / "walker2.gp").write_text(WALKER2, encoding="utf-8")
    grid = tmp_path / "grid.toml"
    grid.write_text(GRID, encoding="utf-8")
    out = tmp_path / "out"
    proc = _start(["experiment", str(grid), "--out", str(out), "--workers", "2"])
    try:
        deadline = time.monotonic() + 120
        while not list(out.glob("*/*/seed-*/checkpoint.json")):
            assert proc.poll() is None, proc.communicate()[1]
            assert time.monotonic() < deadline
            time.sleep(0.01)
        os.killpg(proc.pid, getattr(signal, name))
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, err
    assert err.count(word) == 1, err
    assert f"{word}; continue with: gpdsl experiment {grid} --out {out}\n" in err, err
    assert "Traceback" not in err and "leaked" not in err, err
