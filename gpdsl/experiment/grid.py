"""Running an experiment's grid: many ordinary runs at once over one executor.

Each (configuration, creature, seed) is an ordinary run directory,
``OUT/CONFIG/CREATURE/seed-N``, made by :func:`gpdsl.evolve` or continued by
:func:`gpdsl.evolution.engine.resume`, so everything a run guarantees holds
here too: the same options and seed give the same directory whatever the
executor, and a run killed at any moment (``kill -9`` included) resumes to the
directory an unbroken run writes. Starting the experiment again therefore skips
finished runs, resumes the interrupted ones and starts the rest, and its summary
comes out the same.

Why several runs at once: a run alternates between breeding (in this process)
and evaluating a generation (in the workers). One run leaves the workers idle
while it breeds and at the end of every generation while the last evaluations
finish; several runs in threads of this process, sharing one process pool or
one Dask cluster, keep every worker busy, and a cluster is used across runs,
not only within one. The threads only breed and write (a few percent of the
work); evaluations run in the pool's processes or on the cluster.

Before anything runs, every existing run directory is checked against what the
experiment asks of it (creature, genome, seed controllers, options, program
text): a directory made with other options is an error, never silently reused.
A run may be asked for more generations than it has (it continues, as
``gpdsl evolve --resume DIR --generations N`` does). Each run is written under
its run directory's lock, as ``gpdsl evolve`` writes one, so two experiments
(or an experiment and a ``gpdsl evolve --resume``) never write one run at once:
the second is refused with an error naming the process that holds the run.
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import threading
import time
from collections.abc import Callable
from typing import Any

from gpdsl.evolution import rundir as R
from gpdsl.evolution.executors import connect_dask, process_pool, usable_cpus
from gpdsl.evolution.lock import hold
from gpdsl.experiment.spec import Experiment, ExperimentError, RunSpec

__all__ = ["run_grid", "status", "check_fits", "Stopped", "GridReporter", "NullGridReporter"]


class Stopped(Exception):
    """Raised in a run's thread to end it at a generation boundary (Ctrl-C)."""


def status(spec: RunSpec) -> tuple[str, int]:
    """``("new", 0)``, ``("partial", done)`` or ``("done", generations)`` for the run
    directory of ``spec``: ``done`` generations are finished."""
    if not R.is_run(spec.rundir):
        return "new", 0
    checkpoint = R.read_checkpoint(spec.rundir)
    finished = 0 if checkpoint is None else checkpoint["generation"] + 1
    want = spec.config.options_for(spec.seed).generations
    return ("done" if finished >= want else "partial"), finished


def check_fits(spec: RunSpec) -> None:
    """Raise an :class:`ExperimentError` if ``spec.rundir`` exists but is not the run
    ``spec`` asks for (see the module notes)."""
    d = spec.rundir
    if not d.exists():
        return
    if not R.is_run(d):
        if d.is_dir() and not any(d.iterdir()):
            return
        raise ExperimentError("exists and is not a gpdsl run directory; remove it or give "
                              "the experiment another --out", str(d))
    run = R.read_run(d)
    genome = spec.config.genome
    want = spec.config.options_for(spec.seed).to_json(genome)
    have = dict(run["options"])
    from gpdsl.evolution.options import Options

    try:
        have = Options.from_json(have, run.get("genome")).to_json(genome)
    except (TypeError, ValueError):
        pass
    differ = [k for k in want if k != "generations" and have.get(k) != want[k]]
    if run["creature"] != spec.creature.name:
        differ.insert(0, "creature")
    if run["genome"] != spec.config.genome:
        differ.insert(0, "genome")
    if list(run["seed_controllers"]) != list(spec.config.seed_controllers):
        differ.append("seed-controllers")
    if have.get("generations", 0) > want["generations"]:
        differ.append("generations (the run has more than the experiment asks for)")
    try:
        same_source = (d / "source.gp").read_bytes() == spec.creature.path.read_bytes()
    except OSError:
        same_source = False
    if not same_source:
        differ.append(f"program ({spec.creature.path.name} changed since the run started)")
    if differ:
        raise ExperimentError(
            f"was made with another {', '.join(d.replace('_', '-') for d in differ)} than "
            f"configuration '{spec.config.name}' asks for; remove it or give the "
            "experiment another --out", str(d))


class NullGridReporter:
    """Progress of a grid that shows nothing (``--quiet``, tests)."""

    def begin(self, total: int, done: int, runs: int, finished: int) -> None:
        pass

    def generation(self, spec: RunSpec, stats: dict[str, Any]) -> None:
        pass

    def finished(self, spec: RunSpec, best: float, seconds: float) -> None:
        pass

    def close(self) -> None:
        pass


class GridReporter:
    """One progress display for the whole grid (rich, on stderr): a bar of the
    grid's generations, the runs finished, and one line per finished run. Not a
    terminal (a log, CI): only the lines."""

    def __init__(self) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.console = Console(stderr=True)
        self.progress = Progress(
            TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
            TextColumn("generations · runs {task.fields[runs]}"),
            TimeElapsedColumn(), TimeRemainingColumn(),
            console=self.console, transient=True,
            disable=not self.console.is_terminal)
        self._lock = threading.Lock()
        self._task: Any = None
        self._runs = (0, 0)

    def begin(self, total: int, done: int, runs: int, finished: int) -> None:
        self._runs = (finished, runs)
        self.progress.start()
        self._task = self.progress.add_task("experiment", total=total, completed=done,
                                            runs=f"{finished}/{runs}")

    def generation(self, spec: RunSpec, stats: dict[str, Any]) -> None:
        with self._lock:
            self.progress.update(self._task, advance=1)

    def finished(self, spec: RunSpec, best: float, seconds: float) -> None:
        with self._lock:
            done, runs = self._runs
            self._runs = (done + 1, runs)
            self.progress.update(self._task, runs=f"{done + 1}/{runs}")
            self.progress.console.print(f"{spec.label}: best {best:.1f} cm ({seconds:.0f} s)")

    def close(self) -> None:
        self.progress.stop()


def _run(spec: RunSpec, executor: cf.Executor | None, workers: int,
         stop: threading.Event, reporter: Any) -> None:
    from gpdsl.evolution.engine import evolve, resume

    def on_generation(stats: dict[str, Any]) -> None:
        reporter.generation(spec, stats)
        if stop.is_set():
            raise Stopped

    options = spec.config.options_for(spec.seed)
    t0 = time.perf_counter()
    state, _ = status(spec)
    if state == "done":
        return
    kwargs: dict[str, Any] = {"executor": executor, "workers": workers,
                              "on_generation": on_generation}
    if state == "partial":
        # The run's lock (resume takes it too) from before its state is read
        # again: another writer of this run (a second `gpdsl experiment`, a
        # `gpdsl evolve --resume`) is refused, never interleaved.
        with hold(spec.rundir, "gpdsl experiment"):
            state, _ = status(spec)
            if state == "done":
                return
            result = resume(spec.rundir, generations=options.generations, **kwargs)
    else:
        # A new run is locked from its creation on (gpdsl.evolution.lock).
        spec.rundir.parent.mkdir(parents=True, exist_ok=True)
        result = evolve(spec.creature.path, spec.creature.name, spec.config.genome,
                        seed_controllers=spec.config.seed_controllers, out=spec.rundir,
                        options=options, **kwargs)
    reporter.finished(spec, result.best_fitness, time.perf_counter() - t0)


def _describe(exp: Experiment) -> dict[str, Any]:
    return {"format": "gpdsl-experiment/1", "name": exp.name, "file": str(exp.path),
            "creatures": [{"name": c.name, "file": str(c.path)} for c in exp.creatures],
            "seeds": list(exp.seeds), "thresholds": exp.thresholds,
            "baselines": list(exp.baselines),
            "configs": [{"name": c.name, "genome": c.genome,
                         "seed_controllers": list(c.seed_controllers),
                         "options": c.options_for(0).to_json(c.genome)}
                        for c in exp.configs]}


def run_grid(exp: Experiment, *, workers: int | None = None,
             executor: str | cf.Executor | None = None, parallel: int | None = None,
             reporter: Any = None,
             on_run: Callable[[RunSpec], None] | None = None) -> list[RunSpec]:
    """Make every run of ``exp`` that is not finished yet (see the module notes).

    ``executor`` is ``"process"`` (default: a pool of ``workers`` processes, the
    usable CPUs by default; ``workers=1`` runs one run at a time in this
    process), ``"dask://HOST:PORT"`` or any :class:`concurrent.futures.Executor`.
    ``parallel`` is how many runs go at once (default: one more than the
    workers); with one at a time, each run has the workers to itself, exactly
    as ``gpdsl evolve --workers N`` would. Returns the runs in the experiment's
    order.
    """
    specs = exp.runs()
    for spec in specs:
        check_fits(spec)
    reporter = reporter or NullGridReporter()
    exp.out.mkdir(parents=True, exist_ok=True)
    R.write_text(exp.out / "experiment.json", json.dumps(_describe(exp), indent=2) + "\n")

    states = [status(s) for s in specs]
    total = sum(s.config.options_for(s.seed).generations for s in specs)
    reporter.begin(total, sum(done for _, done in states), len(specs),
                   sum(st == "done" for st, _ in states))
    todo = [s for s, (st, _) in zip(specs, states) if st != "done"]

    pool: cf.Executor | None = None
    owned: Callable[[], None] | None = None
    n = workers if workers is not None else usable_cpus()
    local = executor is None or executor == "process"
    at_once = parallel if parallel is not None else (1 if local and n == 1 else n + 1)
    if isinstance(executor, cf.Executor):
        pool = executor
    elif local:
        # One run at a time owns its pool, as `gpdsl evolve` does (this process
        # evaluates its share); runs at once share one pool of `n` processes.
        if n > 1 and at_once > 1 and len(todo) > 1:
            pool = process_pool(n)
            owned = lambda: pool.shutdown(wait=True, cancel_futures=True)  # noqa: E731
    else:
        assert isinstance(executor, str)  # neither None nor "process": a dask:// address
        pool, n, _, owned = connect_dask(executor)
    stop = threading.Event()
    try:
        if at_once <= 1 or len(todo) <= 1:
            for spec in todo:
                _run(spec, pool, n, stop, reporter)
                if on_run is not None:
                    on_run(spec)
        else:
            with cf.ThreadPoolExecutor(max_workers=at_once,
                                       thread_name_prefix="gpdsl-run") as threads:
                futures = {threads.submit(_run, spec, pool, n, stop, reporter): spec
                           for spec in todo}
                try:
                    pending = set(futures)
                    while pending:
                        finished, pending = cf.wait(pending, timeout=0.5,
                                                    return_when=cf.FIRST_COMPLETED)
                        for fut in finished:
                            fut.result()  # a run's error ends the experiment
                            if on_run is not None:
                                on_run(futures[fut])
                except BaseException:
                    stop.set()
                    for fut in futures:
                        fut.cancel()
                    raise
    finally:
        reporter.close()
        if owned is not None:
            owned()
    return specs
