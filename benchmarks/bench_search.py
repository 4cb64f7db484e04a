"""Search quality: what evolution makes of the walker, over ten seeds.

Runs ``benchmarks/search.toml`` (the example walker, tree and sequence genomes,
seeds 0-9, gpdsl's default options, which are the README demo's budget), one
run at a time with every worker to itself, exactly as ``gpdsl evolve
creatures/walker.gp --genome GENOME --seed N`` would, then replays every run's
best through the independent physics audit (:mod:`gpdsl.world.audit`).

Prints, per genome, the median, minimum and maximum best distance over the
seeds and the median wall time per run, then the number of physically invalid
bests (must be 0); the last line is exactly ``walker tree median best over 10
seeds: X cm``. Wall times depend on the machine and its load; the distances do
not (the runs are deterministic).

Run: ``python benchmarks/bench_search.py [--out DIR] [--workers N]`` (default: a
temporary folder, the usable CPUs). An existing ``--out`` is reused: finished
runs are not made again.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from gpdsl.experiment import load_experiment
from gpdsl.experiment.grid import GridReporter, run_grid
from gpdsl.experiment.summary import summarize, write_summary

HERE = Path(__file__).resolve().parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, help="where the runs go (default: a temp folder)")
    parser.add_argument("--workers", type=int, help="processes per run (default: all CPUs)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="gpdsl-search-") as tmp:
        exp = load_experiment(HERE / "search.toml", args.out or Path(tmp) / "search")
        run_grid(exp, workers=args.workers, parallel=1, reporter=GridReporter())
        summary = summarize(exp)
        write_summary(exp, summary)
        seeds = len(exp.seeds)
        invalid = 0
        for cell in summary["results"]:
            b = cell["best"]
            invalid += cell["invalid_bests"]
            print(f"walker {cell['genome']:<8} median {b['median']:7.1f} cm   min "
                  f"{b['min']:7.1f}   max {b['max']:7.1f}   median wall time per run "
                  f"{cell['median_seconds']:.1f} s   >= 100 cm: {cell['successes']}/{b['n']}")
        for base in summary["baselines"]:
            print(f"hand-written {base['controller']} ({base['genome']}): "
                  f"{base['distance']:.1f} cm")
        for run in (r for c in summary["results"] for r in c["runs"] if r["audit"]):
            print(f"  invalid best (seed {run['seed']}): {run['audit'][0]}")
        print(f"physically invalid bests (independent audit): {invalid}")
        tree = next(c for c in summary["results"] if c["genome"] == "tree")
        print(f"walker tree median best over {seeds} seeds: {tree['best']['median']:.1f} cm")


if __name__ == "__main__":
    main()
