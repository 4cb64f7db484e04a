"""Progress of a run on the terminal (rich), or nothing at all (``--quiet``).

One bar per generation fills as evaluations finish (cache hits count at once),
with the evaluations per second of this generation and the best and mean
fitness of the last finished one; when a generation is done its bar stays
behind, with its own best and mean. Output goes to stderr, so a
script can still read stdout. Nothing here affects the run's result.

While a :class:`RichReporter` is open, the notices of the ``gpdsl`` logger (a
worker process replaced, no Dask workers; see :mod:`gpdsl.evolution.executors`)
are printed through its console, above the live bar instead of through it.
Every generation's start and end also look for an interrupt a finaliser
swallowed (:func:`gpdsl.console.check_stop`).
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any, Protocol

from gpdsl.console import check_stop

__all__ = ["Reporter", "NullReporter", "RichReporter"]


class Reporter(Protocol):
    def start(self, generation: int, generations: int, size: int, hits: int) -> None: ...
    def advance(self, n: int) -> None: ...
    def finish(self, stats: dict[str, Any], rate: float) -> None: ...
    def message(self, text: str) -> None: ...
    def close(self) -> None: ...


class NullReporter:
    def start(self, generation: int, generations: int, size: int, hits: int) -> None:
        check_stop()

    def advance(self, n: int) -> None:
        pass

    def finish(self, stats: dict[str, Any], rate: float) -> None:
        check_stop()

    def message(self, text: str) -> None:
        pass

    def close(self) -> None:
        pass


class _ConsoleHandler(logging.Handler):
    """Log records as plain lines on a rich console (above its live display)."""

    def __init__(self, console: Any) -> None:
        super().__init__(logging.INFO)
        self.console = console

    def emit(self, record: logging.LogRecord) -> None:
        try:
            self.console.print(record.getMessage(), markup=False, highlight=False,
                               soft_wrap=True)
        except Exception:  # noqa: BLE001 - a notice must never break a run
            self.handleError(record)


def _num(x: float) -> str:
    return f"{x:,.1f}" if abs(x) < 1e5 else f"{x:.3g}"


class RichReporter:
    """The rich progress bar. ``advance`` may be called from executor threads."""

    def __init__(self) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
        )

        self.console = Console(stderr=True)
        self.progress = Progress(
            TextColumn("gen {task.fields[gen]}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[rate]} evals/s"),
            TextColumn("best {task.fields[best]}  mean {task.fields[mean]}"),
            TimeElapsedColumn(),
            console=self.console, transient=True, redirect_stdout=False,
            redirect_stderr=False,
            # Not a terminal (a log file, CI): no live bar, only the finished lines.
            disable=not self.console.is_terminal,
        )
        self.progress.start()
        self._handler = _ConsoleHandler(self.console)
        logging.getLogger("gpdsl").addHandler(self._handler)
        self._task: Any = None
        self._lock = threading.Lock()
        self._done = 0
        self._t0 = 0.0
        self._best = "-"
        self._mean = "-"

    def start(self, generation: int, generations: int, size: int, hits: int) -> None:
        check_stop()
        with self._lock:
            if self._task is not None:
                self.progress.remove_task(self._task)
            self._done = 0
            self._t0 = time.perf_counter()
            self._task = self.progress.add_task(
                "", total=size, completed=hits, gen=f"{generation}/{generations - 1}",
                rate="-", best=self._best, mean=self._mean)

    def advance(self, n: int) -> None:
        with self._lock:
            self._done += n
            elapsed = time.perf_counter() - self._t0
            rate = f"{self._done / elapsed:,.1f}" if elapsed > 0 else "-"
            self.progress.update(self._task, advance=n, rate=rate)

    def finish(self, stats: dict[str, Any], rate: float) -> None:
        with self._lock:
            self._best, self._mean = _num(stats["best"]), _num(stats["mean"])
            if self._task is None:  # pragma: no cover - finish without start
                return
            self.progress.update(self._task, rate=f"{rate:,.1f}", best=self._best,
                                 mean=self._mean)
            task = next(t for t in self.progress.tasks if t.id == self._task)
            # The finished bar is printed above the live area, which then only ever
            # holds the current generation: 50 generations never overflow a terminal.
            self.progress.console.print(self.progress.make_tasks_table([task]))
            self.progress.remove_task(self._task)
            self._task = None
        check_stop()

    def message(self, text: str) -> None:
        self.progress.console.print(text)

    def close(self) -> None:
        logging.getLogger("gpdsl").removeHandler(self._handler)
        self.progress.stop()
