"""What every subcommand shares at the terminal: argument types and how errors print.

It sits below every ``command.py`` module (``gpdsl/evolution/command.py``,
``gpdsl/show/command.py``, ...) and below :mod:`gpdsl.cli`, which imports
them all, so no subcommand has to import the CLI that imports it.

**Exit codes** of every command: 0 ok, 1 an error in a program or a run (a
located diagnostic or one line saying what happened and what to do), 2 bad
usage (argparse), 130 interrupted (SIGINT, Ctrl-C), 143 terminated (SIGTERM).

**Signals.** :func:`signals_handled` (what :func:`gpdsl.cli.main` runs every
command in) turns SIGTERM into :class:`Terminated`, a :class:`KeyboardInterrupt`,
so both stop a command the same way: whatever cleans up after Ctrl-C cleans up
after SIGTERM, and the command says how to go on. While a run evolves
(:func:`interrupts_deferred`), a signal is only noted, and :func:`check_stop`
raises it where the run can stop cleanly: before every evaluation in this
process, and every half second while results are awaited. An exception raised
at any instant would land in pymunk's code as often as not, and there it is
lost: Python drops an exception raised in a finaliser or a C callback (pymunk
frees its spaces in both; "Exception ignored ..." was printed and the run went
on, 2 Ctrl-C in 50), and pymunk's clean-up, cut short, can then crash the
process (SIGSEGV). A second signal raises at once, for a run stuck elsewhere.
Interrupts dropped by a finaliser outside a run are not printed.

**Faults** of the machine rather than of the input (a full disk, a read-only
folder, worker processes that keep dying, a lost Dask scheduler) are printed as
one line, :func:`fault_line`: what happened, what to do, and the command that
continues.
"""

from __future__ import annotations

import argparse
import errno
import math
import os
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from decimal import ROUND_HALF_UP, Context, Decimal
from typing import Any, TextIO

from gpdsl.errors import DslError

__all__ = ["seconds_arg", "use_color", "report", "cm", "Terminated", "EXIT_INTERRUPTED",
           "EXIT_TERMINATED", "exit_code", "interruption", "signals_handled", "check_stop",
           "stop_requested", "interrupts_deferred", "fault_line", "os_fault",
           "quiet_notices"]

#: Exit codes of an interrupted command: 128 + the signal's number, as shells report.
EXIT_INTERRUPTED = 128 + signal.SIGINT  # 130
EXIT_TERMINATED = 128 + signal.SIGTERM  # 143


def seconds_arg(text: str) -> float:
    """argparse type of every ``--seconds``-like option: (0, 3600] seconds."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None
    if not (math.isfinite(value) and 0 < value <= 3600):
        raise argparse.ArgumentTypeError(f"must be above 0 and at most 3600 seconds, "
                                         f"found {text}")
    return value


def use_color(stream: object) -> bool:
    """Colour for a terminal, never when piped; NO_COLOR and FORCE_COLOR win."""
    if os.environ.get("NO_COLOR"):
        return False
    if os.environ.get("FORCE_COLOR"):
        return True
    return bool(getattr(stream, "isatty", lambda: False)())


def report(err: DslError, stream: TextIO | None = None) -> None:
    """Print every error of ``err`` to ``stream`` (stderr by default)."""
    out = stream or sys.stderr
    color = use_color(out)
    for e in err.errors:
        text = e.render()
        if color:
            head, _, rest = text.partition("\n")
            head = head.replace(": error:", ": \x1b[1;31merror\x1b[0m:", 1)
            text = f"\x1b[1m{head}\x1b[0m" + ("\n" + rest if rest else "")
        print(text, file=out)


def cm(value: float, *, grouping: bool = True) -> str:
    """A distance for people, as the CLI, every page and the GIF show it: to
    0.1 cm, and never ``-0.0`` (a creature that did not move went -6.5e-09 cm,
    which is 0.0 cm to anyone reading). Halves round away from zero on the
    float's exact value, as JavaScript's ``toFixed`` does, so the player's
    read-out and the GIF never disagree on a frame (``f"{x:.1f}"`` would round
    0.25 to even)."""
    x = float(value)
    if not math.isfinite(x):
        return str(x)
    # Precision for every digit of the largest float.
    exact = Decimal(x).quantize(Decimal("0.1"), context=Context(prec=400,
                                                                rounding=ROUND_HALF_UP))
    text = f"{exact:,}" if grouping else str(exact)
    return "0.0" if text == "-0.0" else text


# --- signals ------------------------------------------------------------------------

class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where Ctrl-C raises :class:`KeyboardInterrupt` (it is one,
    so every ``except KeyboardInterrupt`` cleans up after it too)."""


#: The signals received since :func:`signals_handled` began (SIGINT, SIGTERM).
_received: list[int] = []
#: Depth of :func:`interrupts_deferred` blocks.
_deferring = [0]


def exit_code(interrupt: BaseException) -> int:
    """130 for Ctrl-C, 143 for SIGTERM."""
    return EXIT_TERMINATED if isinstance(interrupt, Terminated) else EXIT_INTERRUPTED


def interruption(interrupt: BaseException) -> str:
    """The word for it: ``interrupted`` (Ctrl-C) or ``terminated`` (SIGTERM)."""
    return "terminated" if isinstance(interrupt, Terminated) else "interrupted"


def stop_requested() -> bool:
    """Whether SIGINT or SIGTERM came since :func:`signals_handled` began."""
    return bool(_received)


def check_stop() -> None:
    """Raise the interrupt a signal asked for, if one came: called where a run
    can stop cleanly (see the module notes)."""
    if _received:
        raise Terminated() if _received[0] == signal.SIGTERM else KeyboardInterrupt()


@contextmanager
def interrupts_deferred() -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM are noted for :func:`check_stop`
    rather than raised wherever the program is (a second one raises at once)."""
    _deferring[0] += 1
    try:
        yield
    finally:
        _deferring[0] -= 1


def _on_signal(signum: int, frame: Any) -> None:
    _received.append(signum)
    if _deferring[0] and len(_received) == 1:
        return
    first = _received[0]
    raise Terminated() if first == signal.SIGTERM else KeyboardInterrupt()


def _unraisable(previous: Any) -> Any:
    def hook(unraisable: Any) -> None:
        # An interrupt raised in a finaliser is dropped by Python; check_stop
        # raises it again at the next evaluation. Nothing to print.
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            return
        previous(unraisable)
    return hook


@contextmanager
def signals_handled() -> Iterator[None]:
    """Within the block: SIGTERM raises :class:`Terminated`, SIGINT
    :class:`KeyboardInterrupt` (or, in :func:`interrupts_deferred`, they are
    noted for :func:`check_stop`), and an interrupt swallowed by a finaliser
    is not printed. Handlers can only be set in the main thread; elsewhere the
    block runs with the handlers it has."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    old_hook = sys.unraisablehook
    _received.clear()
    try:
        for s in old:
            signal.signal(s, _on_signal)
        sys.unraisablehook = _unraisable(old_hook)
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler if handler is not None else signal.SIG_DFL)
        sys.unraisablehook = old_hook
        _received.clear()


# --- faults -------------------------------------------------------------------------

def fault_line(what: str, fix: str, then: str) -> str:
    """``WHAT; FIX and THEN``: e.g. ``disk full while writing runs/r; free space and
    continue with: gpdsl evolve --resume runs/r``."""
    return f"{what}; {fix} and {then}"


def _where(err: OSError, default: str | os.PathLike[str] | None) -> str:
    """The file an OSError is about: the folder of a temporary file (its random
    name means nothing to anyone), ``default`` when it names none."""
    from gpdsl.files import TMP_PREFIX

    name = err.filename
    if name is None:
        return str(default) if default is not None else "a file"
    path = os.fsdecode(name)
    if os.path.basename(path).startswith(TMP_PREFIX):
        path = os.path.dirname(path) or "."
    if os.path.isabs(path):  # as the user wrote it, when it is below here
        try:
            here = os.path.relpath(path)
        except ValueError:  # pragma: no cover - another drive (Windows)
            here = path
        if not here.startswith(os.pardir):
            path = here
    return path


def os_fault(err: OSError, where: str | os.PathLike[str] | None = None) -> tuple[str, str]:
    """What happened and what to do about an OSError of the machine (not of the
    input): ``("disk full while writing PATH", "free space")``. ``where`` is the
    folder being written when the error names no file (a failed ``write``)."""
    path = _where(err, where)
    code = err.errno
    if code in (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC)):
        what = "disk full" if code == errno.ENOSPC else "disk quota exceeded"
        return f"{what} while writing {path}", "free space"
    if code == errno.EROFS:
        return f"cannot write {path}: read-only file system", "make it writable"
    if code in (errno.EACCES, errno.EPERM):
        return f"cannot write {path}: permission denied", "make it writable"
    if code == errno.EFBIG:
        return (f"cannot write {path}: file too large for the file size limit",
                "raise the limit (ulimit -f)")
    if code == errno.EIO:
        return f"input/output error on {path}", "check the disk"
    if code in (errno.EMFILE, errno.ENFILE, errno.ENOMEM, errno.EAGAIN):
        return (f"out of resources ({err.strerror or err}) at {path}",
                "raise the limit or free memory")
    return f"{path}: {err.strerror or err}", "fix that"


@contextmanager
def quiet_notices(quiet: bool) -> Iterator[None]:
    """Within the block, with ``quiet``, the notices of :mod:`gpdsl` (the
    ``gpdsl`` logger: a worker process replaced, no Dask workers) are not shown."""
    import logging

    log = logging.getLogger("gpdsl")
    old = log.level
    if quiet:
        log.setLevel(logging.ERROR)
    try:
        yield
    finally:
        log.setLevel(old)
