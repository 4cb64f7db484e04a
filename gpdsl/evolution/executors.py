"""Where evaluations run: in-process, in a process pool, or on a Dask cluster.

Every kind goes through the :class:`concurrent.futures.Executor` interface
(``submit`` and futures), so any executor a user brings works too. What travels
to a worker is text: the creature's canonical source (parsed once per worker
process: :func:`_creature` caches it) and each genotype in the wire form of
:mod:`gpdsl.syntax.wire` (flat JSON, decoded without a grammar: parsing gpdsl
source with lark cost a worker ~2.5 ms of a ~14 ms evaluation, the wire form
~0.2 ms). The worker type-checks the genotype against the creature, builds a
fresh pymunk world and plays it. Why text and not objects: a pymunk space
cannot be copied exactly mid-run, trees can be 10,000 levels deep (pickle
recursion would fail on them), and both texts round-trip exactly (floats by
``repr``), so a worker plays exactly the genotype the parent holds.

Why results do not depend on the executor: an evaluation is a pure function of
(creature, genotype, seconds) — the simulator reads no clock and iterates over
no set — and all genetic decisions are made in the parent process. The
evaluator maps results back in submission order, whatever order they finish in.

Work is sent in small batches (:func:`batch_size`) so per-task overhead (a
pickled call, a Dask scheduler round trip) is paid once per few simulations,
while batches stay small enough to keep every worker busy to the end of a
generation and to move the progress bar smoothly.
"""

from __future__ import annotations

import collections
import concurrent.futures as cf
import functools
import math
import multiprocessing
import os
import socket
import threading
from collections.abc import Callable, Sequence
from typing import Protocol

from gpdsl.evolution.rundir import RunError
from gpdsl.syntax import ast as A
from gpdsl.syntax.wire import encode

__all__ = [
    "Result", "Evaluator", "InlineEvaluator", "ExecutorEvaluator", "open_evaluator",
    "evaluate_texts", "evaluate_wire", "usable_cpus", "batch_size", "parse_executor", "executor_label",
    "connect_dask", "process_pool",
]

#: (fitness, invalid) of one evaluation: ``invalid`` is None for a valid one, else
#: the reason (a key of :data:`gpdsl.world.guard.REASONS`).
Result = tuple[float, "str | None"]

#: At most this many simulations per submitted task.
MAX_BATCH = 8
#: Aim for this many tasks per worker and generation (load balance at the end).
TASKS_PER_WORKER = 4
#: A local process pool costs a fraction of a millisecond per task: one simulation
#: per task balances best.
LOCAL_BATCH = 1
#: Tasks in flight per pool process while this process evaluates its share: one
#: running, two queued. This process tops the queue up only between its own
#: evaluations (~12 ms), and the executor's threads then wait for the GIL (up to
#: a 5 ms switch interval each); with one queued task the pool process ran dry
#: (93-96% busy), with two it stays ~98% busy. The end of a generation does not
#: suffer: queued tasks are redone here (see ExecutorEvaluator).
IN_FLIGHT = 3


def usable_cpus() -> int:
    """CPUs this process may run on (the affinity mask, not the machine's count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def batch_size(n: int, workers: int, max_batch: int = MAX_BATCH) -> int:
    """Simulations per task for ``n`` of them on ``workers`` workers."""
    return max(1, min(max_batch, math.ceil(n / (max(1, workers) * TASKS_PER_WORKER))))


# --- the worker side ----------------------------------------------------------------

@functools.lru_cache(maxsize=8)
def _creature(creature_text: str, name: str) -> A.Creature:
    from gpdsl.syntax.parser import parse
    from gpdsl.types import check

    creature = check(parse(creature_text, filename="<creature>")).creature(name)
    if creature is None:
        raise ValueError(f"the creature text sent has no creature {name!r}")
    return creature


def _is_sequence(text: str) -> bool:
    for line in text.splitlines():
        word = line.strip()
        if word and not word.startswith("#"):
            return word.startswith("sequence")
    return False


def evaluate_texts(creature_text: str, name: str, texts: Sequence[str],
                   seconds: float | None, strict: bool = False) -> list[Result]:
    """Evaluate genotypes given as canonical source on the creature given as
    canonical source (the slower, grammar-parsed twin of :func:`evaluate_wire`,
    for callers that hold only source text)."""
    from gpdsl.syntax.parser import parse
    from gpdsl.world.simulate import evaluate

    creature = _creature(creature_text, name)
    out: list[Result] = []
    for text in texts:
        # A sequence's op-codes are resolved against a creature in the same text.
        source = text + "\n" + creature_text if _is_sequence(text) else text
        decl = parse(source, filename="<genotype>").decls[0]
        assert isinstance(decl, (A.Controller, A.Sequence))
        r = evaluate(creature, decl, seconds, strict=strict)
        out.append((r.fitness, r.invalid))
    forget_compiled()
    return out


def evaluate_wire(creature_text: str, name: str, wires: Sequence[str],
                  seconds: float | None, strict: bool = False) -> list[Result]:
    """Evaluate genotypes given in the wire form (:func:`gpdsl.syntax.wire.encode`)
    on the creature given as canonical source: what every worker runs.
    Module-level, so any executor can ship it by reference."""
    from gpdsl.syntax.wire import decode
    from gpdsl.world.simulate import evaluate

    creature = _creature(creature_text, name)
    out: list[Result] = []
    for wire in wires:
        r = evaluate(creature, decode(wire), seconds, strict=strict)
        out.append((r.fitness, r.invalid))
    forget_compiled()
    return out


def forget_compiled() -> None:
    """Empty the compiler's cache of generated code. The engine never evaluates a
    genotype twice (its own cache answers repeats), so the compiler's cache
    would only hold up to 2,048 dead controllers (some 11 KiB each): emptied
    after each generation, memory stays flat from the first generation on."""
    from gpdsl.compiler.codegen import clear_cache

    clear_cache()


def _ignore_sigint() -> None:
    # Ctrl-C is the parent's to handle (it shuts the pool down); workers killed by
    # it mid-task would only print tracebacks.
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _evaluate_asts(creature: A.Creature, genotypes: Sequence[A.Controller | A.Sequence],
                   seconds: float | None, strict: bool = False) -> list[Result]:
    from gpdsl.world.simulate import evaluate

    out: list[Result] = []
    for g in genotypes:
        r = evaluate(creature, g, seconds, strict=strict)
        out.append((r.fitness, r.invalid))
    return out


# --- the parent side ----------------------------------------------------------------

class Evaluator(Protocol):
    """Evaluates a batch of genotypes; results in the order given."""

    workers: int
    description: str

    def evaluate(self, items: Sequence[tuple[str, A.Controller | A.Sequence]],
                 done: Callable[[int], None], strict: bool = False) -> list[Result]:
        """``items`` are (canonical text, genotype) pairs; ``done(n)`` is called as
        evaluations finish (from any thread). ``strict`` checks the physics
        every step (:func:`gpdsl.world.simulate.simulate`)."""

    def close(self) -> None: ...


class InlineEvaluator:
    """Evaluation in this process, on the ASTs themselves (no parsing): what
    ``--workers 1`` uses. Same results as the others, since ``parse(format(x))
    == x``."""

    def __init__(self, creature: A.Creature, seconds: float | None) -> None:
        self.creature, self.seconds = creature, seconds
        self.workers = 1
        self.description = "in-process"

    def evaluate(self, items: Sequence[tuple[str, A.Controller | A.Sequence]],
                 done: Callable[[int], None], strict: bool = False) -> list[Result]:
        out: list[Result] = []
        for _, genotype in items:
            out.extend(_evaluate_asts(self.creature, (genotype,), self.seconds, strict))
            done(1)
        forget_compiled()
        return out

    def close(self) -> None:
        pass


class ExecutorEvaluator:
    """Evaluation through any :class:`concurrent.futures.Executor`, sending text
    (the creature's source, the genotypes' wire form).

    With ``share=True`` (the local process pool) this process evaluates too:
    it would otherwise sit idle waiting for results, and it needs no decoding,
    so ``--workers 2`` is this process and one pool process. The pool takes
    batches from the front of the generation, this process from the back; each
    result lands at its batch's index, so the order is the submission order
    whoever evaluated what. Only :data:`IN_FLIGHT` batches per pool process are
    in flight at a time (one running, the others queued, so the pool does not
    wait for this busy process to hand it work), so the two ends meet with
    little waiting.

    The end of a generation: once nothing is left to hand out, this process
    would wait for every batch still in the pool, the queued ones not started
    yet: 10-20 ms of a ~350 ms generation at ``--workers 2`` measured with one
    queued. Instead it evaluates the newest unfinished pool batches
    itself (a batch already in a process pool's call queue cannot be
    cancelled) and keeps whichever result arrives first; the two are equal
    because evaluation is pure, so the run does not change. A pool process
    left finishing a duplicate does so while this process breeds the next
    generation, and its progress count is dropped.
    """

    def __init__(self, executor: cf.Executor, creature: A.Creature, seconds: float | None,
                 workers: int, description: str, *, owned: bool, share: bool = False,
                 max_batch: int = MAX_BATCH,
                 closer: Callable[[], None] | None = None) -> None:
        from gpdsl.syntax.printer import format

        self.executor = executor
        self.creature = creature
        self.creature_text = format(creature)
        self.name = creature.name
        self.seconds = seconds
        self.workers = workers
        self.description = description
        self._owned = owned
        self._share = share
        self._max_batch = max_batch
        self._closer = closer

    def _submit(self, chunk: Sequence[tuple[str, A.Controller | A.Sequence]],
                done: Callable[[int], None], claimed: Callable[[int], bool] | None = None,
                index: int = -1, strict: bool = False) -> cf.Future[list[Result]]:
        fut = self.executor.submit(evaluate_wire, self.creature_text, self.name,
                                   [encode(g) for _, g in chunk], self.seconds, strict)
        n = len(chunk)

        def finished(_: cf.Future[list[Result]]) -> None:
            # The first of this process and the pool to finish a batch counts it.
            if claimed is None or claimed(index):
                done(n)

        fut.add_done_callback(finished)
        return fut

    def evaluate(self, items: Sequence[tuple[str, A.Controller | A.Sequence]],
                 done: Callable[[int], None], strict: bool = False) -> list[Result]:
        size = batch_size(len(items), self.workers, self._max_batch)
        batches = [items[i:i + size] for i in range(0, len(items), size)]
        results: list[list[Result] | None] = [None] * len(batches)
        futures: dict[int, cf.Future[list[Result]]] = {}
        try:
            if not self._share:
                for i, chunk in enumerate(batches):
                    futures[i] = self._submit(chunk, done, strict=strict)
            else:
                self._share_work(batches, results, futures, done, strict)
            for i, fut in futures.items():
                if results[i] is None:
                    results[i] = [(float(f), None if e is None else str(e))
                                  for f, e in fut.result()]
        except BaseException:
            for fut in futures.values():
                fut.cancel()
            raise
        if self._share:
            forget_compiled()
        out = [r for batch in results for r in (batch or ())]
        if len(out) != len(items):  # pragma: no cover - a broken executor
            raise RuntimeError(f"executor returned {len(out)} results for {len(items)}")
        return out

    def _share_work(self, batches: list[Sequence[tuple[str, A.Controller | A.Sequence]]],
                    results: list[list[Result] | None],
                    futures: dict[int, cf.Future[list[Result]]],
                    done: Callable[[int], None], strict: bool = False) -> None:
        """Evaluate batches from the back here while the pool takes them from the
        front, then take over unfinished pool batches (see the class notes)."""
        queue = collections.deque(range(len(batches)))
        depth = IN_FLIGHT * max(1, self.workers - 1)
        finished: set[int] = set()
        lock = threading.Lock()

        def claim(i: int) -> bool:
            """True for the first caller per batch (this thread or the pool's)."""
            with lock:
                first = i not in finished
                finished.add(i)
                return first

        def top_up() -> None:
            while queue and sum(not f.done() for f in futures.values()) < depth:
                i = queue.popleft()
                futures[i] = self._submit(batches[i], done, claim, i, strict)

        def here(i: int) -> None:
            results[i] = _evaluate_asts(self.creature, [g for _, g in batches[i]],
                                        self.seconds, strict)
            if claim(i):
                done(len(batches[i]))

        top_up()
        while queue:
            here(queue.pop())
            top_up()
        # The oldest unfinished batches (one per pool process) are presumably
        # running and end sooner than this process could redo them; the newer
        # ones are queued behind them: redo those, newest first, looking again
        # after each (meanwhile the pool may have started the next one).
        running = max(1, self.workers - 1)
        while True:
            waiting = [i for i in sorted(futures) if not futures[i].done()
                       and results[i] is None]
            if len(waiting) <= running:
                break
            here(waiting[-1])

    def close(self) -> None:
        if self._owned:
            self.executor.shutdown(wait=True, cancel_futures=True)
        if self._closer is not None:
            self._closer()


def parse_executor(text: str) -> str:
    """Check an ``--executor`` value: ``process`` or ``dask://HOST:PORT`` (also
    ``tcp://HOST:PORT``, Dask's own spelling). Returns it unchanged; ValueError
    with a readable message otherwise."""
    if text == "process":
        return text
    for scheme in ("dask://", "tcp://"):
        if text.startswith(scheme):
            host, sep, port = text[len(scheme):].rpartition(":")
            if sep and host and port.isdigit() and 0 < int(port) < 65536:
                return text
            raise ValueError(f"expected {scheme}HOST:PORT, found {text!r}")
    raise ValueError(f"unknown executor {text!r}; expected 'process' or dask://HOST:PORT")


def connect_dask(address: str) -> tuple[cf.Executor, int, str, Callable[[], None]]:
    """Connect to the Dask scheduler at ``address`` (``dask://HOST:PORT``): its
    executor, its worker threads, a description and a function that closes the
    client. A :class:`RunError` when it cannot."""
    try:
        from dask.distributed import Client
    except ImportError:  # pragma: no cover - dask is in the test extra
        raise RunError("the Dask executor needs dask[distributed] (pip install "
                       "'dask[distributed]')", address, 0, 0) from None
    tcp = "tcp://" + address.split("://", 1)[1]
    host, _, port = address.split("://", 1)[1].rpartition(":")
    try:
        # A refused connection fails here at once; Dask would retry until timeout.
        socket.create_connection((host.strip("[]"), int(port)), timeout=10).close()
    except OSError as err:
        raise RunError(f"cannot connect to the Dask scheduler at {tcp}: "
                       f"{err.strerror or err}", address, 0, 0) from None
    try:
        client = Client(tcp, timeout="10s", set_as_default=False)
    except (OSError, TimeoutError) as err:
        raise RunError(f"cannot connect to the Dask scheduler at {tcp}: {err}",
                       address, 0, 0) from None
    threads = sum(client.nthreads().values())
    return (client.get_executor(pure=False), max(1, threads),
            f"dask {tcp} ({threads} threads)", client.close)


def _dask(address: str, creature: A.Creature, seconds: float | None) -> ExecutorEvaluator:
    executor, threads, description, closer = connect_dask(address)
    return ExecutorEvaluator(executor, creature, seconds, threads, description,
                             owned=False, closer=closer)


def process_pool(workers: int) -> cf.ProcessPoolExecutor:
    """A pool of ``workers`` processes for evaluations: started with *spawn* (a
    fork would copy the parent's threads and locks, the progress bar's among
    them), ignoring Ctrl-C (the parent shuts it down)."""
    return cf.ProcessPoolExecutor(max_workers=workers,
                                  mp_context=multiprocessing.get_context("spawn"),
                                  initializer=_ignore_sigint)


def open_evaluator(creature: A.Creature, seconds: float | None, *,
                   executor: str | cf.Executor | None = None,
                   workers: int | None = None) -> Evaluator:
    """The evaluator for ``executor``:

    * ``None`` or ``"process"``: ``workers`` processes (default:
      :func:`usable_cpus`): this one and a pool of ``workers - 1``, started with
      *spawn* (a fork would copy the parent's threads and locks, the progress
      bar's among them); ``workers=1`` evaluates in this process only;
    * ``"dask://HOST:PORT"``: the executor of a ``dask.distributed.Client``
      connected to that scheduler (its workers are the cluster's);
    * a :class:`concurrent.futures.Executor`: used as it is (``workers`` is then
      only a hint for batch sizes), and not shut down afterwards.

    Connection problems are a :class:`RunError` raised here, before a run
    directory is created.
    """
    if isinstance(executor, cf.Executor):
        n = workers or getattr(executor, "_max_workers", None) or usable_cpus()
        return ExecutorEvaluator(executor, creature, seconds, n, type(executor).__name__,
                                 owned=False)
    if executor is None or executor == "process":
        n = workers if workers is not None else usable_cpus()
        if n < 1:
            raise ValueError(f"workers must be at least 1, found {n}")
        if n == 1:
            return InlineEvaluator(creature, seconds)
        pool = process_pool(n - 1)
        return ExecutorEvaluator(pool, creature, seconds, n,
                                 f"{n} processes (this one and a pool of {n - 1})",
                                 owned=True, share=True, max_batch=LOCAL_BATCH)
    address = parse_executor(executor)
    return _dask(address, creature, seconds)


def executor_label(executor: str | cf.Executor | None) -> str:
    """How the executor is named in timing.jsonl."""
    if executor is None:
        return "process"
    if isinstance(executor, str):
        return executor
    return type(executor).__name__

