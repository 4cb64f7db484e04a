"""Faults of the machine, injected for real: a full disk (a small tmpfs, or the
file size limit where mounting is not allowed), a folder that turns read-only
under a run, ``--out`` under a regular file, a damaged checkpoint, a pool
worker killed with SIGKILL, worker processes that keep dying, a Dask scheduler
killed mid-run and a Dask cluster left without workers.

Each one is one line that says what happened and what to do, never a traceback,
exits 1 (or is weathered: a killed pool worker is replaced), and leaves the
checkpoint valid: resumed, the run ends byte-identical to an unbroken one
(``timing.jsonl`` excepted)."""

from __future__ import annotations

import json
import os
import random
import resource
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from gpdsl.cli import main
from gpdsl.evolution import rundir as R
from gpdsl.evolution.engine import evolve
from tests.evolve_support import (
    assert_same_run, checkpointed, children, cmdline, reference_run, snapshot,
    start_gpdsl, wait_for_checkpoint,
)

#: A run of about a second in this process: 12 generations of 10 two-second walkers.
OPTIONS = {"population": 10, "generations": 12, "seed": 5}
ARGS = ["--creature", "walker", "--genome", "tree", "--population", "10",
        "--generations", "12", "--seed", "5"]


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The program and its unbroken run."""
    return reference_run(tmp_path_factory.mktemp("reference"), OPTIONS)


_start = start_gpdsl


def _gpdsl(args: list[str], **kw) -> subprocess.CompletedProcess:
    proc = _start(args, **kw)
    out, err = proc.communicate(timeout=300)
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _one_line(err: str, start: str) -> str:
    """The one line of ``err`` that starts with ``start``; no traceback anywhere."""
    assert "Traceback" not in err and "Exception ignored" not in err, err
    lines = [line for line in err.splitlines() if line.startswith(start)]
    assert len(lines) == 1, err
    return lines[0]


def _resume_identical(out: Path, expected: Path, *extra: str) -> None:
    proc = _gpdsl(["evolve", "--resume", str(out), "-q", *extra])
    assert proc.returncode == 0, proc.stderr
    assert_same_run(out, expected)


# --- processes (Linux /proc) ------------------------------------------------------------


def _pool_workers(pid: int) -> list[int]:
    return [c for c in children(pid) if "spawn_main" in cmdline(c)]


needs_proc = pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs Linux /proc")


# --- a full disk --------------------------------------------------------------------------

def _mount(*args: str) -> bool:
    """``mount ARGS`` as root; False where that is not allowed."""
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return False
    return subprocess.run(["mount", *args], capture_output=True).returncode == 0


def _umount(path: Path) -> None:
    subprocess.run(["umount", "-l", str(path)], capture_output=True)


def _pages(run: Path) -> int:
    return sum(-(-p.stat().st_size // 4096) for p in run.rglob("*") if p.is_file())


@pytest.mark.parametrize("how", ["tmpfs", "ulimit"])
def test_a_full_disk_is_one_line_and_the_run_resumes_identical(reference, tmp_path: Path,
                                                                how: str) -> None:
    """A tmpfs too small for the whole run (root only), and the file size limit
    (``ulimit -f``: EFBIG): a real failed write mid-run either way."""
    program, expected = reference
    disk = tmp_path / "disk"
    disk.mkdir()
    out = disk / "run"
    command = ["evolve", str(program), *ARGS, "--workers", "1", "--out", str(out)]
    mounted = False
    try:
        if how == "tmpfs":
            # Half the pages the whole run takes: the disk fills mid-run.
            mounted = _mount("-t", "tmpfs", "-o", f"size={_pages(expected) * 4096 // 2}",
                             "tmpfs", str(disk))
            if not mounted:
                pytest.skip("mounting a tmpfs needs root (and CAP_SYS_ADMIN)")
            proc = _gpdsl(command)
            head, fix = f"disk full while writing {out}", "free space"
        else:
            # Two generations, then continued under a file size limit that every
            # population file exceeds (smaller files, run.json among them, fit).
            evolve(str(program), "walker", "tree", out=out, workers=1,
                   **{**OPTIONS, "generations": 2})
            limit = min(p.stat().st_size for p in (expected / "population").iterdir()) // 2

            def limited() -> None:
                resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

            proc = _gpdsl(["evolve", "--resume", str(out), "--generations",
                           str(OPTIONS["generations"]), "--workers", "1"],
                          preexec_fn=limited)
            head, fix = f"cannot write {out}", "raise the limit (ulimit -f)"
        assert proc.returncode == 1, proc.stderr
        line = _one_line(proc.stderr, head)
        assert line.endswith(f"; {fix} and continue with: gpdsl evolve --resume {out}"), line
        done = checkpointed(out)
        assert 0 <= done < OPTIONS["generations"] - 1, proc.stderr
        R.read_checkpoint(out)  # valid
        if mounted:  # free space
            assert _mount("-o", f"remount,size={_pages(expected) * 4096 * 4}", str(disk))
        _resume_identical(out, expected)
    finally:
        if mounted:
            _umount(disk)


# --- a read-only folder ---------------------------------------------------------------------

class _ReadOnly:
    """Make a folder read-only under a running process, for real: a read-only bind
    mount over it as root (root ignores permissions), chmod 0o555 otherwise."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.mounted = False
        self.modes: dict[Path, int] = {}

    def __enter__(self) -> "_ReadOnly":
        if os.geteuid() == 0:
            if not _mount("--bind", str(self.folder), str(self.folder)):
                pytest.skip("root ignores permissions, and bind mounts are not allowed "
                            "here: nothing can be made read-only")
            if not _mount("-o", "remount,bind,ro", str(self.folder)):
                _umount(self.folder)
                pytest.skip("cannot remount a bind mount read-only here")
            self.mounted = True
        else:
            for d in (self.folder, *[p for p in self.folder.rglob("*") if p.is_dir()]):
                self.modes[d] = d.stat().st_mode & 0o7777
                d.chmod(0o555)
        return self

    @property
    def reason(self) -> str:
        return "read-only file system" if self.mounted else "permission denied"

    def __exit__(self, *exc: object) -> None:
        if self.mounted:
            _umount(self.folder)
        for d, mode in self.modes.items():
            d.chmod(mode)


def test_a_run_folder_turned_read_only_is_one_line_and_resumes_identical(
        reference, tmp_path: Path) -> None:
    program, expected = reference
    out = (tmp_path / "run").resolve()
    proc = _start(["evolve", str(program), *ARGS, "--workers", "1", "--out", str(out), "-q"])
    try:
        wait_for_checkpoint(proc, out, 1)
        with _ReadOnly(out) as ro:
            _, err = proc.communicate(timeout=120)
            assert proc.returncode == 1, err
            line = _one_line(err, "cannot write ")
            assert f": {ro.reason}; make it writable and continue with: gpdsl evolve " \
                   f"--resume {out}" in line, line
            assert line.startswith(f"cannot write {out}"), line
            R.read_checkpoint(out)
            # Resumed while still read-only: the same line, and nothing changes.
            before = snapshot(out)
            again = _gpdsl(["evolve", "--resume", str(out), "-q"])
            assert again.returncode == 1, again.stderr
            assert _one_line(again.stderr, "cannot write ").endswith(
                f"{ro.reason}; make it writable and continue with: gpdsl evolve "
                f"--resume {out}"), again.stderr
            assert snapshot(out) == before
    finally:
        if proc.poll() is None:
            proc.kill()
    _resume_identical(out, expected)


def test_a_new_run_in_a_read_only_folder_is_one_line(reference, tmp_path: Path) -> None:
    program, _ = reference
    folder = (tmp_path / "shared").resolve()
    folder.mkdir()
    with _ReadOnly(folder) as ro:
        proc = _gpdsl(["evolve", str(program), *ARGS, "--workers", "1", "--out",
                       str(folder / "run")])
        assert proc.returncode == 1, proc.stderr
        assert _one_line(proc.stderr, "cannot write") == (
            f"cannot write {folder}: {ro.reason}; choose another --out, or make it "
            "writable and run the command again")
    assert list(folder.iterdir()) == []


# --- --out and the checkpoint -----------------------------------------------------------------

@pytest.mark.parametrize("below", ["run", "a/b/run"])
def test_out_under_a_regular_file_is_one_line(reference, tmp_path: Path, capsys,
                                              below: str) -> None:
    program, _ = reference
    (tmp_path / "notes").write_text("not a folder")
    out = tmp_path / "notes" / below
    assert main(["evolve", str(program), *ARGS, "--workers", "1", "--out", str(out),
                 "-q"]) == 1
    err = capsys.readouterr().err
    assert err == f"{out}: error: {tmp_path / 'notes'} is a file, not a folder; choose " \
                  "another --out\n"
    assert (tmp_path / "notes").read_text() == "not a folder"


def test_a_checkpoint_of_generation_minus_one_is_one_line(reference, tmp_path: Path,
                                                          capsys) -> None:
    program, _ = reference
    out = tmp_path / "run"
    evolve(str(program), "walker", "tree", out=out, workers=1,
           **{**OPTIONS, "generations": 2})
    checkpoint = json.loads((out / "checkpoint.json").read_text())
    (out / "checkpoint.json").write_text(json.dumps({**checkpoint, "generation": -1}))
    before = snapshot(out)
    assert main(["evolve", "--resume", str(out), "--workers", "1", "-q"]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"{out / 'checkpoint.json'}: error: 'generation' is -1, not a "
                          "finished generation (0 or more)"), err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert snapshot(out) == before


# --- pool workers that die ------------------------------------------------------------------------

@needs_proc
def test_a_killed_pool_worker_is_replaced_and_the_run_is_unchanged(reference,
                                                                  tmp_path: Path) -> None:
    program, expected = reference
    out = tmp_path / "run"
    proc = _start(["evolve", str(program), *ARGS, "--workers", "2", "--out", str(out)])
    try:
        wait_for_checkpoint(proc, out, random.randrange(0, 3))
        time.sleep(random.uniform(0.0, 0.03))
        workers = _pool_workers(proc.pid)
        assert workers, "no pool worker to kill"
        for pid in workers:
            os.kill(pid, signal.SIGKILL)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    assert "a worker process died; its evaluations are done again on a fresh pool " \
           "(the run does not change)\n" in err, err
    assert_same_run(out, expected)


@needs_proc
def test_pool_workers_that_keep_dying_are_a_clear_error(reference, tmp_path: Path) -> None:
    program, _ = reference
    out = tmp_path / "run"
    proc = _start(["evolve", str(program), "--creature", "walker", "--population", "60",
                   "--generations", "3", "--workers", "2", "--out", str(out)])
    stop = threading.Event()

    def kill_every_worker() -> None:
        while not stop.is_set():
            for pid in _pool_workers(proc.pid):
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            time.sleep(0.002)

    killer = threading.Thread(target=kill_every_worker, daemon=True)
    killer.start()
    try:
        _, err = proc.communicate(timeout=120)
    finally:
        stop.set()
        killer.join()
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, err
    line = _one_line(err, "worker processes died ")
    assert line == ("worker processes died 4 times while evaluating one generation; find "
                    "out what kills them (out of memory? see dmesg) and continue with: "
                    f"gpdsl evolve --resume {out}"), line
    assert err.count("a worker process died; ") == 3, err
    assert R.is_run(out)
    R.read_checkpoint(out)  # valid (or none yet)


# --- Dask ------------------------------------------------------------------------------------------

class _Cluster:
    """A Dask scheduler and workers as processes of their own, so that they can be
    killed for real (a LocalCluster's scheduler lives in the test's process)."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.procs: list[subprocess.Popen] = []
        self.scheduler = self._spawn(
            ["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
             "--no-dashboard", "--scheduler-file", str(folder / "scheduler.json")])
        deadline = time.monotonic() + 60
        while True:
            try:
                self.address = json.loads((folder / "scheduler.json").read_text())["address"]
                break
            except (OSError, ValueError, KeyError):
                assert time.monotonic() < deadline, "the Dask scheduler did not start"
                assert self.scheduler.poll() is None, "the Dask scheduler died"
                time.sleep(0.05)

    def _spawn(self, args: list[str]) -> subprocess.Popen:
        proc = subprocess.Popen([sys.executable, "-m", *args], cwd=self.folder,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                start_new_session=True)
        self.procs.append(proc)
        return proc

    def worker(self) -> subprocess.Popen:
        return self._spawn(["distributed.cli.dask_worker", self.address, "--nthreads", "1",
                            "--no-nanny", "--no-dashboard"])

    def wait_for_workers(self, n: int) -> None:
        from distributed import Client

        with Client(self.address, timeout="20s") as client:
            client.wait_for_workers(n, timeout=60)

    @property
    def executor(self) -> str:
        return "dask://" + self.address[len("tcp://"):]

    def close(self) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@pytest.fixture
def cluster(tmp_path: Path) -> Iterator[_Cluster]:
    pytest.importorskip("distributed")
    c = _Cluster(tmp_path)
    try:
        yield c
    finally:
        c.close()


@pytest.mark.slow
def test_a_lost_dask_scheduler_is_one_line_and_the_run_resumes(reference, cluster,
                                                               tmp_path: Path) -> None:
    program, expected = reference
    cluster.worker()
    cluster.wait_for_workers(1)
    out = tmp_path / "run"
    proc = _start(["evolve", str(program), *ARGS, "--executor", cluster.executor,
                   "--out", str(out)])
    try:
        wait_for_checkpoint(proc, out, 1)
        os.killpg(cluster.scheduler.pid, signal.SIGKILL)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, err
    line = _one_line(err, "lost the Dask scheduler")
    assert line == (f"lost the Dask scheduler at {cluster.address}; start it again and "
                    f"continue with: gpdsl evolve --resume {out} --executor "
                    f"{cluster.executor}"), line
    R.read_checkpoint(out)
    _resume_identical(out, expected, "--workers", "1")


@pytest.mark.slow
def test_a_dask_cluster_without_workers_is_said_and_waited_out(reference, cluster,
                                                               tmp_path: Path) -> None:
    program, expected = reference
    first = cluster.worker()
    cluster.wait_for_workers(1)
    out = tmp_path / "run"
    proc = _start(["evolve", str(program), *ARGS, "--executor", cluster.executor,
                   "--out", str(out)])
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stderr), daemon=True)
    reader.start()
    try:
        wait_for_checkpoint(proc, out, 1)
        os.killpg(first.pid, signal.SIGKILL)
        first.wait()
        said = f"no Dask workers at {cluster.address}: waiting for workers to join"
        deadline = time.monotonic() + 30
        while not any(said in line for line in lines):
            assert proc.poll() is None, "".join(lines)
            assert time.monotonic() < deadline, "".join(lines)
            time.sleep(0.1)
        time.sleep(1.0)
        assert proc.poll() is None, "the run did not wait for workers"
        cluster.worker()
        proc.wait(timeout=120)
        reader.join(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    err = "".join(lines)
    assert proc.returncode == 0, err
    assert "Traceback" not in err
    assert err.count(said) == 1 and "Dask workers are back: going on" in err, err
    assert_same_run(out, expected)
