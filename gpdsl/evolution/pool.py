"""The process pool that evaluates in worker processes, and how its workers die
with their parent.

A :class:`ProcessPool` is a :class:`concurrent.futures.ProcessPoolExecutor` whose
workers ignore Ctrl-C and SIGTERM (the parent handles them and shuts the pool
down) and watch a pipe only the parent can write to: when the parent is gone,
even after ``kill -9``, they read end-of-file and exit, so nothing is left
holding its stdout. (``PR_SET_PDEATHSIG`` would fire when the creating *thread*
exits, and experiments start pools from threads.) A broken pool starts afresh at
the next submit; :mod:`gpdsl.evolution.executors` re-runs what was lost.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import threading
from collections.abc import Callable
from typing import Any

__all__ = ["ProcessPool", "process_pool"]


def _worker_init(parent: Any) -> None:
    """Initializer of every pool process. Ctrl-C and SIGTERM are the parent's to
    handle (it shuts the pool down; sent to the whole process group they would
    otherwise kill the workers mid-task, and the parent would see a broken pool).
    And the worker dies with its parent: ``parent`` is the reading end of a pipe
    whose only writing end the parent holds, so it reads end-of-file the moment
    the parent is gone, even after ``kill -9`` (see :class:`ProcessPool`)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    threading.Thread(target=_exit_with_parent, args=(parent,), daemon=True,
                     name="gpdsl-parent-watch").start()


def _exit_with_parent(parent: Any) -> None:
    try:
        parent.recv_bytes()  # nothing is ever sent: this returns when the parent is gone
    except (EOFError, OSError):
        pass
    os._exit(1)


class ProcessPool(cf.Executor):
    """A pool of processes for evaluations that replaces itself when one of them
    dies (killed, out of memory): a :class:`~concurrent.futures.ProcessPoolExecutor`
    is broken for good then, and every call in flight fails with
    :class:`~concurrent.futures.process.BrokenProcessPool`. The evaluator submits
    the lost calls again (evaluations are pure, so the run does not change) and
    the next ``submit`` starts a fresh pool; :class:`ExecutorEvaluator` bounds the
    retries.

    The processes are started with *spawn* (a fork would copy the parent's
    threads and locks, the progress bar's among them), ignore SIGINT and SIGTERM,
    and exit when this process does, however it ends: each watches a pipe that
    only this process can write to (:func:`_worker_init`). Without that, a parent
    killed with ``kill -9`` left its workers (blocked reading their task queue,
    whose writing end they hold themselves) and multiprocessing's resource
    tracker alive forever, holding the parent's stdout and stderr open.
    """

    def __init__(self, workers: int) -> None:
        self._max_workers = workers
        self._context = multiprocessing.get_context("spawn")
        self._lock = threading.Lock()
        self._closed = False
        #: Pools started to replace a broken one.
        self.restarts = 0
        self._start()

    def _start(self) -> None:
        # The reading end stays open here too: processes start on demand and
        # each gets a copy of it when it starts.
        self._reader, self._writer = self._context.Pipe(duplex=False)
        self._pool = cf.ProcessPoolExecutor(max_workers=self._max_workers,
                                            mp_context=self._context,
                                            initializer=_worker_init,
                                            initargs=(self._reader,))

    def _close_pipe(self) -> None:
        self._reader.close()
        self._writer.close()

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> cf.Future[Any]:
        with self._lock:
            try:
                return self._pool.submit(fn, *args, **kwargs)
            except cf.process.BrokenProcessPool:
                if self._closed:
                    raise
            # A process died: its pool is done for. Its other processes were
            # terminated by the pool itself; start a fresh one.
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._close_pipe()
            self.restarts += 1
            self._start()
            return self._pool.submit(fn, *args, **kwargs)

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        with self._lock:
            self._closed = True
            self._pool.shutdown(wait=wait, cancel_futures=cancel_futures)
            if wait:  # the processes are gone; without wait they still need the pipe
                self._close_pipe()


def process_pool(workers: int) -> ProcessPool:
    """A :class:`ProcessPool` of ``workers`` processes for evaluations."""
    return ProcessPool(workers)


# --- the parent side ----------------------------------------------------------------
