"""Atomic file writes, shared by ``gpdsl fmt``, the run directory and the player.

A file is written to a temporary file next to it, flushed to disk, then renamed
over the target, so a reader (or a run killed with ``kill -9``) only ever sees
the old file or the whole new one. The folder is flushed to disk after the
rename too (:func:`fsync_dir`), so a file that was reported written survives a
power cut, not only a killed process. The new file keeps the permissions of the
file it replaces, or gets the ones a plain ``open`` would give it (``mkstemp``
alone would make it private to its owner).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import IO, Any

__all__ = ["TMP_PREFIX", "atomic_file", "write_atomic", "fsync_dir"]

#: Name prefix of temporary files (a resumed run removes leftovers by it).
TMP_PREFIX = ".gpdsl-tmp-"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _mode(path: Path) -> int:
    try:
        return os.stat(path).st_mode & 0o7777
    except OSError:
        return 0o666 & ~_umask()


def fsync_dir(path: str | os.PathLike[str]) -> None:
    """Flush a folder's entries to disk, so that the renames and new names in it
    survive a power cut (a no-op where folders cannot be opened, as on Windows)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover - file systems that cannot sync a folder
        pass
    finally:
        os.close(fd)


@contextmanager
def atomic_file(path: str | os.PathLike[str], *, binary: bool = False) -> Iterator[IO[Any]]:
    """A stream that becomes ``path`` only when the block ends without error
    (text is UTF-8 with ``\\n`` newlines). Streaming keeps large files out of RAM."""
    target = Path(path)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=TMP_PREFIX, suffix=".tmp")
    try:
        os.chmod(fd, _mode(target))
        stream = os.fdopen(fd, "wb") if binary else os.fdopen(
            fd, "w", encoding="utf-8", newline="\n")
        with stream:
            yield stream
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(tmp, target)
    except BaseException:
        with suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    fsync_dir(target.parent)


def write_atomic(path: str | os.PathLike[str], data: str | bytes) -> None:
    """Write ``data`` (text or bytes) to ``path`` atomically."""
    with atomic_file(path, binary=isinstance(data, bytes)) as f:
        f.write(data)
