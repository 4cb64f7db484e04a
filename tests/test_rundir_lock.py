"""One writer per run directory (issue 11): a second ``gpdsl evolve --resume``
or ``gpdsl experiment`` of a run being written is refused with a message naming
the holder's pid, never interleaved; the lock dies with its process, even by
SIGKILL. The second writers here are real processes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from gpdsl.cli import main
from gpdsl.evolution import rundir as R
from gpdsl.evolution.engine import evolve, resume
from gpdsl.evolution.lock import (
    LOCK_NAME, clean_stale_folders, hold, lock_run, stale_folders,
)
from tests.evolve_support import (
    ROOT, WALKER2, assert_same_run, reference_run, wait_for_checkpoint, write_program,
)

LONG = {"population": 10, "generations": 60, "seed": 2}
LONG_FLAGS = ["--creature", "walker", "--population", "10", "--generations", "60",
              "--seed", "2", "--workers", "1", "-q"]


def _python(code: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": ROOT}
    return subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, env=env,
                            start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)


def _gpdsl(*args: str) -> subprocess.Popen:
    return _python(f"import sys\nfrom gpdsl.cli import main\nsys.exit(main({list(args)!r}))")


def _holder(folder: Path) -> subprocess.Popen:
    """Another process that takes the lock of ``folder`` and keeps it."""
    proc = _python("import sys, time\nfrom gpdsl.evolution.lock import lock_run\n"
                   f"lock_run({str(folder)!r}, 'a test holder')\n"
                   "print('locked', flush=True)\ntime.sleep(120)\n")
    assert proc.stdout is not None
    assert proc.stdout.readline() == b"locked\n", proc.stderr.read().decode()
    return proc


def _kill(proc: subprocess.Popen) -> None:
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


@pytest.fixture(scope="module")
def long_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A run long enough to be caught writing, unbroken, and its program."""
    return reference_run(tmp_path_factory.mktemp("long"), LONG)


# --- the lock itself --------------------------------------------------------------------

def test_a_second_process_is_refused_with_the_holders_pid(tmp_path: Path) -> None:
    proc = _holder(tmp_path)
    try:
        with pytest.raises(R.RunError) as caught:
            lock_run(tmp_path, "gpdsl evolve --resume")
        text = str(caught.value)
        assert text.startswith(f"{tmp_path}: error: is being written by process {proc.pid} "
                               "(a test holder, since ")
        assert "wait for it to finish, or stop it first" in text
    finally:
        _kill(proc)
    # The kernel dropped the dead process's lock; its file is taken over and, once
    # released, removed.
    assert (tmp_path / LOCK_NAME).exists()
    with hold(tmp_path, "me") as lock:
        info = json.loads((tmp_path / LOCK_NAME).read_text())
        assert info["pid"] == os.getpid() and info["command"] == "me"
        assert lock.folder == tmp_path
    assert not (tmp_path / LOCK_NAME).exists()


def test_the_lock_is_reentrant_in_its_thread_only(tmp_path: Path) -> None:
    with hold(tmp_path, "outer"):
        with hold(tmp_path, "inner"):
            pass
        assert (tmp_path / LOCK_NAME).exists()  # still held by the outer one
        errors: list[BaseException] = []

        def other() -> None:
            try:
                lock_run(tmp_path)
            except R.RunError as err:
                errors.append(err)

        t = threading.Thread(target=other)
        t.start()
        t.join()
        assert errors and "another thread" in str(errors[0])
    assert not (tmp_path / LOCK_NAME).exists()


def test_a_removed_lock_file_is_not_taken_for_free(tmp_path: Path) -> None:
    """A writer that locked a lock file just released (and removed) sees that it
    is gone and takes the new one: two writers never both hold the lock."""
    first = lock_run(tmp_path, "first")
    fd = os.open(tmp_path / LOCK_NAME, os.O_RDWR)  # as a waiting writer would
    first.release()
    import fcntl

    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # the old, unlinked file
    with hold(tmp_path, "second"):
        proc = _python("from gpdsl.evolution.lock import lock_run\n"
                       f"lock_run({str(tmp_path)!r})\n")
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 1 and b"is being written by process" in err
    os.close(fd)


@pytest.mark.skipif(not hasattr(os, "fork") or not os.path.isdir("/proc/self/fd"),
                    reason="needs fork and /proc")
def test_forked_workers_do_not_hold_the_lock(tmp_path: Path) -> None:
    """A process pool's workers are forked while the run holds its lock: they must
    not keep it alive after the run's own process is gone."""
    with hold(tmp_path, "parent"):
        pid = os.fork()
        if pid == 0:  # the child: does any of its files name the lock?
            held = False
            for fd in os.listdir("/proc/self/fd"):
                try:
                    held |= os.readlink(f"/proc/self/fd/{fd}").endswith(LOCK_NAME)
                except OSError:
                    pass
            os._exit(1 if held else 0)
        _, status = os.waitpid(pid, 0)
        assert os.waitstatus_to_exitcode(status) == 0
        proc = _python("from gpdsl.evolution.lock import lock_run\n"
                       f"lock_run({str(tmp_path)!r})\n")
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 1 and f"process {os.getpid()}".encode() in err


def test_stale_folders_are_those_nobody_holds(tmp_path: Path) -> None:
    target = tmp_path / "run"
    dead = tmp_path / f"{R.TMP_PREFIX}run-dead0001"
    alive = tmp_path / f"{R.TMP_PREFIX}run-alive001"
    young = tmp_path / f"{R.TMP_PREFIX}run-young001"  # no lock file, just made
    other = tmp_path / f"{R.TMP_PREFIX}walk-dead0001"
    for folder in (dead, alive, young, other):
        folder.mkdir()
    for folder in (dead, other):
        (folder / LOCK_NAME).write_text('{"pid": 1}')
    proc = _holder(alive)
    try:
        assert stale_folders(target) == [dead]
        assert clean_stale_folders(target) == [dead]
        assert not dead.exists() and alive.exists() and young.exists() and other.exists()
        old = time.time() - 3600
        os.utime(young, (old, old))
        assert clean_stale_folders(target) == [young]
    finally:
        _kill(proc)


# --- two writers of one run directory ----------------------------------------------------

def test_resume_while_the_run_is_going_is_refused(long_run: tuple[Path, Path],
                                                  tmp_path: Path, capsys) -> None:
    """The original keeps going, untouched; the second writer exits 1 with the
    original's pid (it used to crash the original or interleave generations)."""
    program, expected = long_run
    out = tmp_path / "run"
    proc = _gpdsl("evolve", str(program), *LONG_FLAGS, "--out", str(out))
    wait_for_checkpoint(proc, out, 1)
    second = _gpdsl("evolve", "--resume", str(out), "--workers", "1", "-q")
    _, err = second.communicate(timeout=120)
    assert second.returncode == 1, err.decode()
    text = err.decode()
    assert f"{out}: error: is being written by process {proc.pid} (gpdsl evolve, since " \
        in text, text
    assert "Traceback" not in text
    assert main(["evolve", "--resume", str(out), "-q"]) == 1
    assert f"is being written by process {proc.pid}" in capsys.readouterr().err
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err.decode()
    assert proc.poll() == 0
    assert_same_run(out, expected)


def test_two_resumes_of_one_directory_one_is_refused(long_run: tuple[Path, Path],
                                                     tmp_path: Path) -> None:
    program, expected = long_run
    out = tmp_path / "run"
    proc = _gpdsl("evolve", str(program), *LONG_FLAGS, "--out", str(out))
    wait_for_checkpoint(proc, out, 2)
    _kill(proc)
    resumes = [_gpdsl("evolve", "--resume", str(out), "--workers", "1", "-q")
               for _ in range(2)]
    results = [(p.communicate(timeout=300)[1].decode(), p.returncode) for p in resumes]
    codes = sorted(code for _, code in results)
    assert codes == [0, 1], results
    refused = next(err for err, code in results if code == 1)
    winner = next(p for p, (_, code) in zip(resumes, results) if code == 0)
    assert f"is being written by process {winner.pid} (gpdsl evolve --resume" in refused
    assert all("Traceback" not in err for err, _ in results)
    assert_same_run(out, expected)


# --- gpdsl experiment ------------------------------------------------------------------

GRID = """
creatures = ["walker2.gp:walker"]
seeds = 1
threshold = 3.0
[options]
population = 6
generations = {generations}
[configs.tree]
genome = "tree"
"""


def test_experiment_takes_each_runs_lock(tmp_path: Path, capsys) -> None:
    from gpdsl.experiment.grid import run_grid
    from gpdsl.experiment.spec import load_experiment

    (tmp_path / "walker2.gp").write_text(WALKER2, encoding="utf-8")
    path = tmp_path / "grid.toml"
    path.write_text(GRID.format(generations=2), encoding="utf-8")
    out = tmp_path / "out"
    run_grid(load_experiment(path, out), workers=1)
    path.write_text(GRID.format(generations=3), encoding="utf-8")
    exp = load_experiment(path, out)
    (spec,) = exp.runs()
    holder = _holder(spec.rundir)
    try:
        with pytest.raises(R.RunError, match=f"is being written by process {holder.pid}"):
            run_grid(exp, workers=1)
        assert json.loads((spec.rundir / "checkpoint.json").read_text())["generation"] == 1
        assert main(["experiment", str(path), "--out", str(out), "-q"]) == 1
        err = capsys.readouterr().err
        assert f"{spec.rundir}: error: is being written by process {holder.pid}" in err
        assert "Traceback" not in err
    finally:
        _kill(holder)
    run_grid(exp, workers=1)
    fresh = tmp_path / "fresh"
    evolve(str(tmp_path / "walker2.gp"), "walker", "tree", out=fresh, workers=1,
           options=spec.config.options_for(spec.seed))
    got = {p.relative_to(spec.rundir) for p in spec.rundir.rglob("*")}
    assert got == {p.relative_to(fresh) for p in fresh.rglob("*")}
    # The experiment's resume and `gpdsl evolve` take the same lock.
    holder = _holder(spec.rundir)
    try:
        with pytest.raises(R.RunError, match=f"process {holder.pid}"):
            resume(spec.rundir, workers=1)
    finally:
        _kill(holder)


def test_a_run_being_created_is_locked(tmp_path: Path) -> None:
    """The lock is taken in the temporary folder and moves with it: the run is
    locked from its first file to its end."""
    program = write_program(tmp_path)
    out = tmp_path / "run"
    seen: list[tuple[dict, int, bytes]] = []

    def on_generation(stats: dict) -> None:
        if stats["generation"] == 0:
            proc = _python("from gpdsl.evolution.lock import lock_run\n"
                           f"lock_run({str(out)!r})\n")
            _, err = proc.communicate(timeout=60)
            seen.append((json.loads((out / LOCK_NAME).read_text()), proc.returncode, err))

    evolve(str(program), "walker", "tree", out=out, workers=1, population=6,
           generations=2, on_generation=on_generation)
    (info, code, err), = seen
    assert info["pid"] == os.getpid() and info["command"] == "gpdsl evolve"
    assert code == 1 and f"is being written by process {os.getpid()}".encode() in err
    assert not (out / LOCK_NAME).exists()
