"""Search quality: what evolution makes of the example creatures, over ten seeds.

Runs ``benchmarks/search.toml`` (the walker and the twelve-component quadruped,
tree and sequence genomes, seeds 0-9, gpdsl's default options, which are the
README demo's budget), one run at a time with every worker to itself, exactly
as ``gpdsl evolve creatures/walker.gp --genome GENOME --seed N`` would, then
replays every run's best through the independent physics audit
(:mod:`gpdsl.world.audit`).

Prints, per creature and configuration, the median, minimum and maximum best
distance over the seeds, the median wall time per run and the median wall time
until a run's best first reached 300 cm ("not reached" when half the seeds never
did), then each hand-written baseline, the best evolved median as a fraction
of the best hand-written controller, and the number of physically invalid bests
(must be 0); the last line is exactly ``walker tree median best over 10 seeds:
X cm``. Wall times depend on the machine and its load; the distances do not
(the runs are deterministic).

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


def _secs(value: float | None) -> str:
    return "not reached" if value is None else f"{value:.1f} s"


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
            print(f"{cell['creature']:<10} {cell['config']:<14} median {b['median']:7.1f} cm"
                  f"   min {b['min']:7.1f}   max {b['max']:7.1f}   median wall time per run "
                  f"{cell['median_seconds']:.1f} s   to {cell['threshold']:.0f} cm: "
                  f"{_secs(cell['seconds_to_threshold'])} ({cell['successes']}/{b['n']})")
        hand: dict[str, float] = {}
        for base in summary["baselines"]:
            print(f"hand-written {base['creature']}:{base['controller']} ({base['genome']}): "
                  f"{base['distance']:.1f} cm")
            hand[base["creature"]] = max(hand.get(base["creature"], base["distance"]),
                                         base["distance"])
        for creature, best_hand in hand.items():
            cells = [c for c in summary["results"] if c["creature"] == creature]
            if cells and best_hand > 0:
                ratios = ", ".join(f"{c['config']} {c['best']['median'] / best_hand:.2f}"
                                   for c in cells)
                print(f"{creature}: evolved median / best hand-written ({best_hand:.1f} cm): "
                      f"{ratios}")
        for cell in summary["results"]:
            for run in (r for r in cell["runs"] if r["audit"]):
                print(f"  invalid best ({cell['creature']} {cell['config']} seed "
                      f"{run['seed']}): {run['audit'][0]}")
        print(f"physically invalid bests (independent audit): {invalid}")
        tree = next(c for c in summary["results"]
                    if c["creature"] == "walker" and c["config"] == "tree")
        print(f"walker tree median best over {seeds} seeds: {tree['best']['median']:.1f} cm")


if __name__ == "__main__":
    main()
