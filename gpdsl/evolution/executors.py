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

Faults, since evaluations are pure, cost time and never change a run: a pool
process that dies (killed, out of memory) has its evaluations done again on a
fresh pool (:class:`ProcessPool`; more than :data:`MAX_RESTARTS` deaths in a
generation are an :class:`EvaluationError`), a Dask worker's are redone by Dask,
a cluster left without workers is said after a few seconds and waited out, and
a lost Dask scheduler is an :class:`EvaluationError`, which the CLI prints as
one line with the command that continues the run. Pool processes die with the
process that started them, even after ``kill -9``.
"""

from __future__ import annotations

import collections
import concurrent.futures as cf
import functools
import logging
import math
import os
import threading
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, Protocol

from gpdsl.console import check_stop
from gpdsl.evolution.cluster import connect_dask
from gpdsl.evolution.pool import ProcessPool, process_pool
from gpdsl.syntax import ast as A
from gpdsl.syntax.wire import encode

if TYPE_CHECKING:
    from gpdsl.world.simulate import EvalResult

__all__ = [
    "Result", "Evaluator", "InlineEvaluator", "ExecutorEvaluator", "open_evaluator",
    "evaluate_texts", "evaluate_wire", "usable_cpus", "batch_size", "parse_executor", "executor_label",
    "connect_dask", "process_pool", "ProcessPool", "EvaluationError", "pool_size",
    "MAX_RESTARTS",
]

#: (fitness, invalid, measures) of one evaluation: ``invalid`` is None for a valid
#: one, else the reason (a key of :data:`gpdsl.world.guard.REASONS`); ``measures``
#: the behaviour of a valid one (:mod:`gpdsl.world.behaviour`), else None.
Result = tuple[float, "str | None", "tuple[float, float] | None"]


def _result(r: EvalResult) -> Result:
    return (r.fitness, r.invalid, r.measures)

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
        out.append(_result(r))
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
        out.append(_result(r))
    forget_compiled()
    return out


def forget_compiled() -> None:
    """Empty the compiler's cache of generated code. The engine never evaluates a
    genotype twice (its own cache answers repeats), so the compiler's cache
    would only hold up to 2,048 dead controllers (some 11 KiB each): emptied
    after each generation, memory stays flat from the first generation on."""
    from gpdsl.compiler.codegen import clear_cache

    clear_cache()


def _evaluate_asts(creature: A.Creature, genotypes: Sequence[A.Controller | A.Sequence],
                   seconds: float | None, strict: bool = False) -> list[Result]:
    from gpdsl.world.simulate import evaluate

    out: list[Result] = []
    for g in genotypes:
        check_stop()  # Ctrl-C, SIGTERM: stop before, never inside pymunk
        r = evaluate(creature, g, seconds, strict=strict)
        out.append(_result(r))
    return out


# --- worker processes -----------------------------------------------------------------

#: Notices of the evaluators (a worker replaced, no Dask workers): warnings of
#: the ``gpdsl`` logger, which the progress display prints (gpdsl.evolution.progress).
_log = logging.getLogger("gpdsl.evolution")




#: A generation whose pool processes died more often than this is an error.
MAX_RESTARTS = 3
#: How often a wait for results looks up (Ctrl-C, missing Dask workers), seconds.
POLL = 0.5
#: After this many seconds without a result, a wait checks for missing workers.
QUIET = 3.0



class EvaluationError(RuntimeError):
    """Evaluations that cannot be finished: worker processes that keep dying, a
    lost Dask scheduler. ``what`` happened, and ``fix`` says what to do before
    the run is continued (the CLI adds how: ``gpdsl evolve --resume DIR``)."""

    def __init__(self, what: str, fix: str) -> None:
        super().__init__(f"{what}; {fix}")
        self.what, self.fix = what, fix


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
        check_stop()
        forget_compiled()
        return out

    def close(self) -> None:
        pass


class _Dask:
    """What the evaluator needs to know of a Dask client: whether it still has a
    scheduler, and workers."""

    def __init__(self, client: Any) -> None:
        self.client = client
        self.address = str(getattr(client.scheduler, "address", "") or "the scheduler")

    def connected(self) -> bool:
        return getattr(self.client, "status", "running") == "running"

    def missing(self) -> str | None:
        """A notice when the cluster has no workers (None: it has, or cannot say)."""
        try:
            workers = len(self.client.nthreads())
        except Exception:  # noqa: BLE001 - no answer: the wait goes on, and will say more
            return None
        if workers:
            return None
        return (f"no Dask workers at {self.address}: waiting for workers to join "
                f"(start one with: dask worker {self.address})")

    def lost(self) -> EvaluationError:
        if not self.connected():
            return EvaluationError(f"lost the Dask scheduler at {self.address}",
                                   "start it again")
        return EvaluationError(f"the Dask scheduler at {self.address} cancelled an "
                               "evaluation", "see its log")


class _Deaths:
    """The worker processes that died during one :meth:`ExecutorEvaluator.evaluate`:
    broken executors caught, pools a :class:`ProcessPool` started afresh, and
    how many of them were said."""

    def __init__(self, executor: cf.Executor) -> None:
        self.executor = executor
        self.base: int | None = getattr(executor, "restarts", None)
        self.caught = 0
        self.said = 0

    def restarts(self) -> int:
        if self.base is None:
            return 0
        return int(getattr(self.executor, "restarts")) - self.base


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

    Faults: when a pool process dies, the batches it took with it (and every
    other one in flight: the pool is broken) are evaluated again on a fresh pool
    (:class:`ProcessPool`), up to :data:`MAX_RESTARTS` times per generation, then
    an :class:`EvaluationError`. Results kept are the same whoever computed them.
    A Dask worker that dies is Dask's to replace (it reruns the task); when the
    cluster has no worker left, a notice says so after :data:`QUIET` seconds and
    the wait goes on until one joins. A lost Dask scheduler is an
    :class:`EvaluationError`.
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
        client = getattr(executor, "_client", None)
        self._dask = _Dask(client) if type(executor).__name__ == "ClientExecutor" \
            and client is not None else None
        self._deaths: _Deaths | None = None

    def _submit(self, chunk: Sequence[tuple[str, A.Controller | A.Sequence]],
                done: Callable[[int], None], claim: Callable[[int], bool], index: int,
                strict: bool = False) -> cf.Future[list[Result]]:
        fut = self.executor.submit(evaluate_wire, self.creature_text, self.name,
                                   [encode(g) for _, g in chunk], self.seconds, strict)
        self._count_deaths()
        n = len(chunk)

        def finished(f: cf.Future[list[Result]]) -> None:
            # The first of this process and the pool to finish a batch counts it;
            # a failed call counts nothing (it is submitted again).
            if not f.cancelled() and f.exception() is None and claim(index):
                done(n)

        fut.add_done_callback(finished)
        return fut

    def evaluate(self, items: Sequence[tuple[str, A.Controller | A.Sequence]],
                 done: Callable[[int], None], strict: bool = False) -> list[Result]:
        check_stop()
        size = batch_size(len(items), self.workers, self._max_batch)
        batches = [items[i:i + size] for i in range(0, len(items), size)]
        results: list[list[Result] | None] = [None] * len(batches)
        counted: set[int] = set()
        lock = threading.Lock()

        def claim(i: int) -> bool:
            """True for the first caller per batch (this thread or the pool's)."""
            with lock:
                first = i not in counted
                counted.add(i)
                return first

        self._deaths = _Deaths(self.executor)
        while True:
            todo = [i for i, r in enumerate(results) if r is None]
            futures: dict[int, cf.Future[list[Result]]] = {}
            try:
                if self._share:
                    self._share_work(batches, todo, results, futures, claim, done, strict)
                else:
                    for i in todo:
                        futures[i] = self._submit(batches[i], done, claim, i, strict)
                self._collect(futures, results)
                break
            except cf.BrokenExecutor:
                for fut in futures.values():
                    fut.cancel()
                self._keep_finished(futures, results)
                # Killed with the process group (Ctrl-C, SIGTERM)? Then stop here.
                check_stop()
                self._count_deaths(caught=True)
                # Again, what is left: a ProcessPool starts afresh at the next submit.
            except BaseException:
                for fut in futures.values():
                    fut.cancel()
                raise
        check_stop()
        if self._share:
            forget_compiled()
        out = [r for batch in results for r in (batch or ())]
        if len(out) != len(items):  # pragma: no cover - a broken executor
            raise RuntimeError(f"executor returned {len(out)} results for {len(items)}")
        return out

    def _count_deaths(self, caught: bool = False) -> None:
        """Count a broken executor (``caught``) or a pool started afresh, say so,
        and end the generation with an :class:`EvaluationError` past
        :data:`MAX_RESTARTS`."""
        deaths = self._deaths
        if deaths is None:
            return
        if caught:
            deaths.caught += 1
        restarts = deaths.restarts()
        n = max(deaths.caught, restarts)
        if n > MAX_RESTARTS:
            raise EvaluationError(f"worker processes died {n} times while evaluating one "
                                  "generation", "find out what kills them (out of "
                                  "memory? see dmesg)") from None
        if restarts > deaths.said:  # a ProcessPool started afresh
            deaths.said = restarts
            _log.warning("a worker process died; its evaluations are done again on a "
                         "fresh pool (the run does not change)")
        elif caught and deaths.base is None:  # any other executor
            _log.warning("a worker process died; its evaluations are submitted again")

    def _result(self, fut: cf.Future[list[Result]]) -> list[Result]:
        try:
            got = fut.result()
        except cf.CancelledError:
            # Never cancelled here while waiting: the executor did it.
            if self._dask is not None:
                raise self._dask.lost() from None
            raise EvaluationError(f"{self.description} cancelled an evaluation",
                                  "see why") from None
        except Exception as err:
            if type(err).__name__ == "KilledWorker":  # Dask gave up on a task
                raise EvaluationError(f"Dask workers died running one evaluation ({err})",
                                      "find out what kills them (out of memory?)") from None
            raise
        # Plain Python values whatever the executor's serialisation made of them.
        return [(float(f), None if e is None else str(e),
                 None if m is None else (float(m[0]), float(m[1]))) for f, e, m in got]

    def _keep_finished(self, futures: dict[int, cf.Future[list[Result]]],
                       results: list[list[Result] | None]) -> None:
        """The results of calls that finished before the pool broke."""
        for i, fut in futures.items():
            if results[i] is None and fut.done() and not fut.cancelled() \
                    and fut.exception() is None:
                results[i] = self._result(fut)

    def _collect(self, futures: dict[int, cf.Future[list[Result]]],
                 results: list[list[Result] | None]) -> None:
        """Wait for the results not in yet, looking up every :data:`POLL` seconds:
        for a signal (:func:`gpdsl.console.check_stop`) and, after :data:`QUIET`
        seconds without a result, for a Dask cluster without workers (said once,
        and again when they are back)."""
        pending = {fut: i for i, fut in futures.items() if results[i] is None}
        quiet_since = time.monotonic()
        missing = False
        while pending:
            finished, _ = cf.wait(list(pending), timeout=POLL,
                                  return_when=cf.FIRST_COMPLETED)
            check_stop()
            for fut in finished:
                i = pending.pop(fut)
                if results[i] is None:
                    results[i] = self._result(fut)
            if finished:
                quiet_since = time.monotonic()
                if missing:
                    _log.warning("Dask workers are back: going on")
                    missing = False
            elif self._dask is not None and time.monotonic() - quiet_since >= QUIET:
                text = self._dask.missing()
                if text is not None and not missing:
                    _log.warning(text)
                missing = missing or text is not None
                quiet_since = time.monotonic()

    def _share_work(self, batches: list[Sequence[tuple[str, A.Controller | A.Sequence]]],
                    todo: list[int], results: list[list[Result] | None],
                    futures: dict[int, cf.Future[list[Result]]],
                    claim: Callable[[int], bool], done: Callable[[int], None],
                    strict: bool = False) -> None:
        """Evaluate batches from the back here while the pool takes them from the
        front, then take over unfinished pool batches (see the class notes)."""
        queue = collections.deque(todo)
        depth = IN_FLIGHT * max(1, self.workers - 1)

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





def _dask(address: str, creature: A.Creature, seconds: float | None) -> ExecutorEvaluator:
    executor, threads, description, closer = connect_dask(address)
    return ExecutorEvaluator(executor, creature, seconds, threads, description,
                             owned=False, closer=closer)


def pool_size(workers: int, population: int) -> tuple[int, str | None]:
    """The processes worth starting for ``--workers workers`` when a generation
    has ``population`` individuals, and why it is fewer (None: it is not). More
    processes than individuals would have nothing to do, more than the usable
    CPUs would only share them, and each one costs a start (~0.3 s of a CPU:
    ``--workers 1000`` for a population of 40 started 40 and took 18 s instead
    of 1 s). Two are always allowed (this process and a pool of one)."""
    cpus = max(2, usable_cpus())
    limit = min(population, cpus)
    if workers <= limit:
        return workers, None
    if population <= cpus:
        return limit, "one per individual of a generation"
    return limit, "the usable CPUs; more processes would only share them"


def open_evaluator(creature: A.Creature, seconds: float | None, *,
                   executor: str | cf.Executor | None = None,
                   workers: int | None = None) -> Evaluator:
    """The evaluator for ``executor``:

    * ``None`` or ``"process"``: ``workers`` processes (default:
      :func:`usable_cpus`): this one and a :class:`ProcessPool` of ``workers -
      1``; ``workers=1`` evaluates in this process only;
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
