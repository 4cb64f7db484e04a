"""``gpdsl experiment``: run an experiment file's grid of runs and summarise it.

::

    gpdsl experiment FILE.toml [--out DIR] [--workers N] [--executor ...]
                               [--parallel K] [--summary-only] [--no-audit] [-q]

Starting it again continues it (finished runs are skipped, interrupted ones
resumed), so every way it can stop says so in one line: Ctrl-C (exit 130),
SIGTERM (exit 143), and the faults of the machine (a full disk, a read-only
folder, worker processes that keep dying, a lost Dask scheduler: exit 1), each
with what to do first.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from typing import Any

from gpdsl.evolution.command import executor_arg

__all__ = ["register"]


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, found {value}")
    return value


def register(subparsers: Any) -> None:
    from gpdsl.experiment.spec import EXAMPLE

    p = subparsers.add_parser(
        "experiment", help="run a grid of evolution runs over seeds and summarise it",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Run every configuration of an experiment file on every creature, once "
                    "per seed, as ordinary run directories under OUT/CONFIG/CREATURE/seed-N "
                    "(finished runs are skipped, interrupted ones resumed), several at once, "
                    "then write OUT/summary.json, summary.md and summary.html: medians, "
                    "quartiles, success rates, rank tests (Mann-Whitney U) and effect sizes "
                    "(Vargha-Delaney A12) between configurations, best-so-far curves.",
        epilog="An experiment file (TOML):\n\n" + "\n".join(
            "  " + line for line in EXAMPLE.splitlines()))
    p.add_argument("file", metavar="FILE.toml", help="the experiment")
    p.add_argument("--out", metavar="DIR", help="where its runs and summary go (default: "
                   "the file's 'out', else runs/NAME)")
    p.add_argument("--workers", type=_positive, metavar="N",
                   help="processes evaluating (default: the usable CPUs; 1 runs one run at "
                        "a time in this process)")
    p.add_argument("--executor", type=executor_arg, metavar="process|dask://HOST:PORT",
                   help="where evaluations run (default process); a Dask cluster serves "
                        "every run of the grid")
    p.add_argument("--parallel", type=_positive, metavar="K",
                   help="runs going at once (default: one more than the workers)")
    p.add_argument("--summary-only", action="store_true",
                   help="run nothing; summarise the runs that exist")
    p.add_argument("--no-audit", dest="audit", action="store_false",
                   help="do not replay each run's best through the physics audit")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=_cmd_experiment, _parser=p)


def _cmd_experiment(args: argparse.Namespace) -> int:
    parser: argparse.ArgumentParser = args._parser
    if args.out is not None and not args.out.strip():
        # An empty folder name is the current folder: the summary and every run
        # folder would land among whatever is there.
        parser.error("--out needs a folder name (it was empty)")
    if args.workers is not None and args.executor not in (None, "process"):
        parser.error("--workers sizes the process pool; a Dask cluster has its own workers")
    from gpdsl.experiment.grid import GridReporter, NullGridReporter, run_grid
    from gpdsl.experiment.spec import load_experiment
    from gpdsl.experiment.summary import summarize, write_summary

    try:
        import scipy  # noqa: F401
    except ImportError:
        from gpdsl.experiment.spec import ExperimentError

        raise ExperimentError("gpdsl experiment needs scipy for its statistics: "
                              "pip install 'gpdsl[experiment]'", args.file) from None
    exp = load_experiment(args.file, args.out)
    workers = args.workers
    if workers is not None and args.executor in (None, "process"):
        from gpdsl.evolution.executors import usable_cpus

        cpus = max(2, usable_cpus())
        if workers > cpus:
            if not args.quiet:
                print(f"note: --workers {workers}: using {cpus} (the usable CPUs; more "
                      "processes would only share them)", file=sys.stderr)
            workers = cpus
    from gpdsl.console import (
        exit_code, fault_line, interruption, interrupts_deferred, os_fault, quiet_notices,
    )
    from gpdsl.evolution.executors import EvaluationError

    again = " ".join(["gpdsl", "experiment", shlex.quote(args.file)]
                     + (["--out", shlex.quote(args.out)] if args.out else [])
                     + (["--executor", args.executor]
                        if args.executor not in (None, "process") else []))
    if not args.summary_only:
        reporter = NullGridReporter() if args.quiet else GridReporter()
        try:
            with quiet_notices(args.quiet), interrupts_deferred():
                run_grid(exp, workers=workers, executor=args.executor,
                         parallel=args.parallel, reporter=reporter)
        except KeyboardInterrupt as err:
            print(f"{interruption(err)}; continue with: {again}", file=sys.stderr)
            return exit_code(err)
        except EvaluationError as err:
            print(fault_line(err.what, err.fix, f"continue with: {again}"),
                  file=sys.stderr)
            return 1
        except OSError as err:
            print(fault_line(*os_fault(err, exp.out), f"continue with: {again}"),
                  file=sys.stderr)
            return 1
    try:
        summary = summarize(exp, audit=args.audit)
        paths = write_summary(exp, summary)
    except OSError as err:
        print(fault_line(*os_fault(err, exp.out), f"continue with: {again} --summary-only"),
              file=sys.stderr)
        return 1
    if not args.quiet:
        for cell in summary["results"]:
            b = cell["best"]
            print(f"{cell['creature']:<12} {cell['config']:<20} median {b['median']:8.1f} cm "
                  f"[{b['q1']:.1f}, {b['q3']:.1f}]  {cell['successes']}/{b['n']} >= "
                  f"{cell['threshold']:g}  invalid bests {cell['invalid_bests']}")
        print("wrote " + ", ".join(str(p) for p in paths))
    return 0
