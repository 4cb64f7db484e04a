"""One writer per run directory: an exclusive lock held for as long as a process
writes it.

``gpdsl evolve`` (from the moment its directory is being created), ``gpdsl
evolve --resume``, ``--repair`` and every run of ``gpdsl experiment`` hold the
lock of the run directory they write; a second writer is refused with a
:class:`~gpdsl.evolution.rundir.RunError` that names the holder's process
instead of interleaving its generations with the first one's. Readers (``gpdsl
report``, ``diff``, ``play``) take no lock: every file is replaced atomically.

How: ``fcntl.flock`` on the file ``RUNDIR/.gpdsl-lock``, which holds one line of
JSON about the holder (pid, host, command, since when). The kernel drops the
lock when its process dies, even by ``kill -9``, so a lock never outlives its
process and never needs breaking by hand. The file is removed when the lock is
released, so a finished run directory holds exactly the files of the layout; a
file left by a killed run is harmless (the next writer takes it over). Because
the file can be removed, a writer that obtains the lock checks that the file it
locked is still the one at that path, and tries again when it is not.

A new run directory is built under a temporary name next to its final one
(``.gpdsl-tmp-NAME-XXXX``) and renamed into place; its lock is taken in the
temporary folder and moves with it, so the run is locked from its first file on.
A temporary folder whose lock is free was left by a killed process:
:func:`clean_stale_folders` removes those.

Within one process the lock is re-entrant in the thread that holds it (``gpdsl
experiment`` takes it around a run's ``resume``, which takes it too).
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import socket
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

try:
    import fcntl
except ImportError:  # pragma: no cover - not a POSIX system: no locking
    fcntl = None  # type: ignore[assignment]

from gpdsl.evolution.rundir import TMP_PREFIX, RunError

__all__ = ["LOCK_NAME", "RunLock", "lock_run", "hold", "holder", "clean_stale_folders",
           "stale_folders"]

#: The lock file inside a run directory (never part of a finished run).
LOCK_NAME = ".gpdsl-lock"

#: A temporary folder without a lock file is taken for stale once it is this old
#: (its creator locks it right after making it; older gpdsl versions never did).
UNLOCKED_AGE = 60.0

_registry = threading.Lock()
_held: dict[str, RunLock] = {}


def _forget_in_child() -> None:
    """A forked child (a process pool's worker) does not hold its parent's locks:
    its copies of their files are closed, so that the lock ends with the process
    that took it even when the workers outlive it for a moment. (Closing a copy
    leaves the lock to the parent, which still has its own.)"""
    global _registry
    _registry = threading.Lock()
    for lock in list(_held.values()):
        fd, lock.fd = lock.fd, None
        if fd is not None:
            try:
                os.close(fd)
            except OSError:  # pragma: no cover
                pass
    _held.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_in_child)


def _key(folder: Path) -> str:
    return os.path.realpath(folder)


def _since(stamp: float) -> str:
    here = time.localtime(stamp)
    if time.strftime("%Y-%m-%d", here) == time.strftime("%Y-%m-%d"):
        return time.strftime("%H:%M:%S", here)
    return time.strftime("%Y-%m-%d %H:%M:%S", here)


def holder(folder: Path, *, wait: float = 0.5) -> dict[str, Any] | None:
    """What the lock file of ``folder`` says about its holder (None when it says
    nothing readable: the holder may be writing it, so this retries a little)."""
    deadline = time.monotonic() + wait
    while True:
        try:
            data = json.loads((folder / LOCK_NAME).read_text(encoding="utf-8"))
            if isinstance(data, dict) and isinstance(data.get("pid"), int):
                return data
        except (OSError, ValueError, UnicodeDecodeError):
            pass
        if time.monotonic() >= deadline:
            return None
        time.sleep(0.01)


def _refusal(folder: Path, shown: Path) -> RunError:
    info = holder(folder)
    if info is None:
        who = "by another process"
    else:
        where = "" if info.get("host") in (None, socket.gethostname()) \
            else f" on {info['host']}"
        what = [str(info["command"])] if info.get("command") else []
        if isinstance(info.get("since"), (int, float)):
            what.append(f"since {_since(info['since'])}")
        who = f"by process {info['pid']}{where}" + (f" ({', '.join(what)})" if what else "")
    return RunError(f"is being written {who}; wait for it to finish, or stop it first",
                    str(shown), 0, 0)


class RunLock:
    """The lock of one run directory, held by this process (see the module notes).
    Release it with :meth:`release` (or use :func:`hold`)."""

    def __init__(self, folder: Path, fd: int | None) -> None:
        self.folder = folder
        self.fd = fd
        self.depth = 1
        self.thread = threading.get_ident()

    @property
    def path(self) -> Path:
        return self.folder / LOCK_NAME

    def moved(self, folder: Path) -> None:
        """The locked folder was renamed to ``folder`` (the lock moved with it)."""
        with _registry:
            _held.pop(_key(self.folder), None)
            self.folder = folder
            _held[_key(folder)] = self

    def release(self) -> None:
        with _registry:
            self.depth -= 1
            if self.depth > 0:
                return
            if _held.get(_key(self.folder)) is self:
                del _held[_key(self.folder)]
        fd, self.fd = self.fd, None
        if fd is None:
            return
        try:
            # Remove the file while still holding it; a writer that locked it
            # meanwhile sees that it is gone and starts over.
            if _same_file(fd, self.path):
                os.unlink(self.path)
        except OSError:
            pass
        finally:
            os.close(fd)


def _same_file(fd: int, path: Path) -> bool:
    try:
        a, b = os.fstat(fd), os.stat(path)
    except OSError:
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def lock_run(folder: str | os.PathLike[str], command: str = "gpdsl", *,
             shown: str | os.PathLike[str] | None = None) -> RunLock:
    """Take the lock of the run directory ``folder`` now, or raise a
    :class:`RunError` naming the process that holds it. ``command`` is what the
    holder does, for the message another writer gets; ``shown`` the path to
    name in errors (default ``folder``)."""
    root = Path(folder)
    where = Path(shown) if shown is not None else root
    key = _key(root)
    with _registry:
        mine = _held.get(key)
        if mine is not None:
            if mine.thread != threading.get_ident():
                raise RunError("is being written by another thread of this process",
                               str(where), 0, 0)
            mine.depth += 1
            return mine
    if fcntl is None:  # pragma: no cover
        lock = RunLock(root, None)
    else:
        lock = RunLock(root, _acquire(root, command, where))
    with _registry:
        _held[key] = lock
    return lock


def _acquire(root: Path, command: str, where: Path) -> int:
    path = root / LOCK_NAME
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), 0o666)
        except OSError as err:
            raise RunError(f"cannot lock it for writing: {err.strerror or err}",
                           str(where), 0, 0) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as err:
            os.close(fd)
            if err.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise _refusal(root, where) from None
            raise RunError(f"cannot lock it for writing: {err.strerror or err}",
                           str(where), 0, 0) from None
        if not _same_file(fd, path):  # released and removed meanwhile: again
            os.close(fd)
            continue
        info = {"pid": os.getpid(), "host": socket.gethostname(), "command": command,
                "since": round(time.time(), 3)}
        data = (json.dumps(info) + "\n").encode("utf-8")
        os.ftruncate(fd, 0)
        os.pwrite(fd, data, 0)
        return fd


@contextmanager
def hold(folder: str | os.PathLike[str], command: str = "gpdsl", *,
         shown: str | os.PathLike[str] | None = None) -> Iterator[RunLock]:
    """:func:`lock_run` for the duration of a ``with`` block."""
    lock = lock_run(folder, command, shown=shown)
    try:
        yield lock
    finally:
        lock.release()


# --- temporary folders of directories being created -----------------------------------

def _is_locked(path: Path) -> bool | None:
    """Whether the lock file of ``path`` is held (None: there is none)."""
    if fcntl is None:  # pragma: no cover
        return None
    try:
        fd = os.open(path / LOCK_NAME, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)
    return False


def stale_folders(target: str | os.PathLike[str]) -> list[Path]:
    """The temporary folders next to ``target`` (``.gpdsl-tmp-NAME-*``) that no
    living process holds: left by a process killed while it created or repaired
    the run directory ``target``."""
    out = Path(os.path.abspath(target))
    parent = out.parent
    prefix = TMP_PREFIX + out.name + "-"
    try:
        entries = sorted(parent.iterdir())
    except OSError:
        return []
    found = []
    for entry in entries:
        # .gpdsl-tmp-NAME-XXXX or .gpdsl-tmp-NAME-repair-XXXX, not NAME-2's
        rest = entry.name[len(prefix):].removeprefix("repair-")
        if not entry.name.startswith(prefix) or not rest or \
                not all(c.isalnum() or c == "_" for c in rest):
            continue
        try:
            if not entry.is_dir() or entry.is_symlink():
                continue
            locked = _is_locked(entry)
            if locked is None and time.time() - entry.stat().st_mtime < UNLOCKED_AGE:
                continue  # perhaps just made by a process about to lock it
        except OSError:
            continue
        if not locked:
            found.append(entry)
    return found


def clean_stale_folders(target: str | os.PathLike[str]) -> list[Path]:
    """Remove :func:`stale_folders` of ``target``; returns what was removed."""
    removed = []
    for entry in stale_folders(target):
        # Hold its lock while removing it, so nobody can take it over meanwhile.
        fd = None
        if fcntl is not None:
            try:
                fd = os.open(entry / LOCK_NAME, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                if fd is not None:
                    os.close(fd)
                    continue  # taken meanwhile: not stale after all
                fd = None  # no lock file: an old unlocked folder
        try:
            shutil.rmtree(entry, ignore_errors=True)
        finally:
            if fd is not None:
                os.close(fd)
        removed.append(entry)
    return removed
