"""The evolution engine: parallel speed-up, the README demo's wall time, and memory.

1. **Speed-up.** The same run (the example walker, tree genome, ten-second
   evaluations) with ``--workers 1`` (in this process) and ``--workers 2`` (this
   process and a pool of one), and for reference on user-supplied pools of one
   and two processes (all work sent as wire text, the parent idle), interleaved over
   ``--rounds`` rounds (the machine is shared: medians are printed). Rates are
   simulated evaluations per second of evaluation time, generation 0 excluded
   (it pays for starting the pool). All run directories must be identical, or
   the benchmark fails. Target: ``--workers 2`` >= 1.8x ``--workers 1`` on two
   cores. What the machine itself allows is printed next to it: two processes
   against one on perfectly parallel work with no communication at all (a pure
   Python loop, and plain simulations of the walker's ``trot`` controller), so
   a shortfall can be told from a limit of the machine.
2. **README demo.** ``gpdsl evolve creatures/walker.gp --creature walker --genome
   tree --generations 30`` (default population) as a subprocess, wall time.
3. **Memory.** A 1,000-individual run over ``--memory-generations`` generations
   (one-second evaluations: memory does not depend on simulated time) with the
   parent's allocations traced (``tracemalloc``): the peak of each generation,
   which must not grow with the generation number (populations stream to the run
   directory; the evaluation cache keeps only the last two generations).

Run: ``python benchmarks/bench_evolve.py [--rounds N] [--skip-speedup] [--skip-demo]
[--skip-memory]``.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import multiprocessing
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path
from typing import Any

from gpdsl.evolution.engine import evolve

ROOT = Path(__file__).resolve().parent.parent
WALKER = ROOT / "creatures" / "walker.gp"


def _snapshot(rundir: Path) -> dict[str, bytes]:
    return {str(p.relative_to(rundir)): p.read_bytes() for p in sorted(rundir.rglob("*"))
            if p.is_file() and p.name != "timing.jsonl"}


def _rate(rundir: Path) -> float:
    lines = [json.loads(x) for x in (rundir / "timing.jsonl").read_text().splitlines()][1:]
    return sum(t["evaluations"] for t in lines) / sum(t["evaluation_seconds"] for t in lines)


def _warm(pool: cf.ProcessPoolExecutor, n: int) -> None:
    # Start every worker (and import gpdsl in it) before the clock runs.
    list(pool.map(time.sleep, [0.2] * n))


CONFIGS = ("--workers 1", "--workers 2", "pool of 1", "pool of 2")


def _spin(n: int) -> float:
    """Pure CPU work (no memory traffic, no I/O): seconds taken."""
    t0 = time.perf_counter()
    x = 0
    for i in range(n):
        x += i * i % 7
    return time.perf_counter() - t0


def _simulations(n: int) -> float:
    """``n`` evaluations of the walker's hand-written trot: seconds taken."""
    from gpdsl.syntax.parser import load
    from gpdsl.types import check
    from gpdsl.world.simulate import evaluate

    module = check(load(WALKER))
    creature, trot = module.creature("walker"), module.find("trot")
    assert creature is not None and trot is not None
    evaluate(creature, trot)  # type: ignore[arg-type]  # warm caches and imports
    t0 = time.perf_counter()
    for _ in range(n):
        evaluate(creature, trot)  # type: ignore[arg-type]
    return time.perf_counter() - t0


def machine_reference(rounds: int) -> None:
    """Two processes against one on the same fixed work, no communication: the
    most any two-worker run can gain on this machine (interleaved rounds)."""
    spawn = multiprocessing.get_context("spawn")
    work = {"pure Python loop": (_spin, 10_000_000), "walker simulations": (_simulations, 80)}
    ratios: dict[str, list[float]] = {k: [] for k in work}
    with cf.ProcessPoolExecutor(2, mp_context=spawn) as pool:
        _warm(pool, 2)
        for _ in range(rounds):
            for label, (fn, n) in work.items():
                alone = pool.submit(fn, n).result()
                pair = list(pool.map(fn, [n, n]))
                ratios[label].append(2 * alone / max(pair))
    print("machine reference: 2 processes / 1 on perfectly parallel work (no IPC), medians")
    for label, values in ratios.items():
        print(f"  {label:20s} {statistics.median(values):.2f}x  (rounds: "
              f"{', '.join(f'{x:.2f}' for x in values)})")


def speedup(rounds: int, population: int, generations: int) -> None:
    options: dict[str, Any] = {"population": population, "generations": generations,
                               "seed": 0}
    rates: dict[str, list[float]] = {label: [] for label in CONFIGS}
    reference: dict[str, bytes] | None = None
    spawn = multiprocessing.get_context("spawn")
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(rounds):
            for label in CONFIGS:
                out = Path(tmp) / f"{label}-{r}".replace(" ", "-")
                if label.startswith("--workers"):
                    evolve(WALKER, "walker", "tree", out=out, workers=int(label[-1]),
                           **options)
                else:
                    n = int(label[-1])
                    with cf.ProcessPoolExecutor(n, mp_context=spawn) as pool:
                        _warm(pool, n)
                        evolve(WALKER, "walker", "tree", out=out, executor=pool, workers=n,
                               **options)
                rates[label].append(_rate(out))
                snap = _snapshot(out)
                if reference is None:
                    reference = snap
                elif snap != reference:
                    raise SystemExit(f"FAIL: the {label} run differs from the first run")
    med = {k: statistics.median(v) for k, v in rates.items()}
    print(f"speed-up run: walker, tree genome, population {population}, "
          f"{generations} generations, 10 s evaluations, {rounds} round(s), medians")
    notes = {"--workers 1": "in this process, ASTs, no parsing",
             "--workers 2": "this process + a pool of 1",
             "pool of 1": "reference: wire text to one pool process, parent idle",
             "pool of 2": "reference: wire text to two pool processes, parent idle"}
    for label, value in med.items():
        print(f"  {label:12s} {value:7.1f} evaluations/s  ({notes[label]}; rounds: "
              f"{', '.join(f'{x:.1f}' for x in rates[label])})")
    print("  run directories identical across all of them: yes")
    print(f"speed-up --workers 2 / --workers 1: "
          f"{med['--workers 2'] / med['--workers 1']:.2f}x  (target >= 1.8x)")
    print(f"speed-up pool of 2 / pool of 1:     {med['pool of 2'] / med['pool of 1']:.2f}x")


def demo() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "demo"
        cmd = [sys.executable, "-m", "gpdsl.cli", "evolve", str(WALKER), "--creature",
               "walker", "--genome", "tree", "--generations", "30", "--out", str(out),
               "--quiet"]
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, cwd=ROOT)
        wall = time.perf_counter() - t0
        stats = [json.loads(x) for x in (out / "generations.jsonl").read_text().splitlines()]
    print("README demo: gpdsl evolve creatures/walker.gp --creature walker --genome tree "
          "--generations 30")
    print(f"  wall time {wall:.1f} s; best fitness {stats[0]['best']:.1f} (generation 0) "
          f"-> {max(s['best'] for s in stats):.1f} cm")


def memory(generations: int) -> None:
    peaks: list[float] = []
    rss: list[float] = []

    def record(stats: dict) -> None:
        _, peak = tracemalloc.get_traced_memory()
        peaks.append(peak / 2**20)
        rss.append(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
        tracemalloc.reset_peak()

    with tempfile.TemporaryDirectory() as tmp:
        tracemalloc.start()
        t0 = time.perf_counter()
        evolve(WALKER, "walker", "tree", out=Path(tmp) / "big", workers=2, population=1000,
               generations=generations, seed=0, seconds=1.0, on_generation=record)
        wall = time.perf_counter() - t0
        tracemalloc.stop()
        size = sum(p.stat().st_size for p in (Path(tmp) / "big").rglob("*") if p.is_file())
    print(f"memory: 1,000 individuals, {generations} generations, 1 s evaluations, "
          f"2 workers ({wall:.0f} s; run directory {size / 2**20:.1f} MiB)")
    print("  parent's traced peak per generation (MiB): "
          + ", ".join(f"{p:.1f}" for p in peaks))
    print("  parent's max RSS after each generation (MiB): "
          + ", ".join(f"{r:.0f}" for r in rss))
    later = max(peaks[2:]) if len(peaks) > 2 else peaks[-1]
    print(f"  peak of generations 2.. / peak of generation 1: {later / peaks[1]:.2f} "
          "(flat: nothing accumulates across generations)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--population", type=int, default=60)
    parser.add_argument("--generations", type=int, default=4)
    parser.add_argument("--memory-generations", type=int, default=6)
    parser.add_argument("--skip-speedup", action="store_true")
    parser.add_argument("--skip-demo", action="store_true")
    parser.add_argument("--skip-memory", action="store_true")
    args = parser.parse_args()
    print(f"load average at start: {', '.join(f'{x:.2f}' for x in os.getloadavg())} "
          f"({os.cpu_count()} CPUs)")
    if not args.skip_speedup:
        speedup(args.rounds, args.population, args.generations)
        machine_reference(args.rounds)
    if not args.skip_demo:
        demo()
    if not args.skip_memory:
        memory(args.memory_generations)
    print(f"load average at end: {', '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
