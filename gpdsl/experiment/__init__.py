"""Experiments: many runs over seeds, creatures and configurations, summarised
with statistics (``gpdsl experiment``).

* :mod:`gpdsl.experiment.spec`: the TOML file, checked whole;
* :mod:`gpdsl.experiment.grid`: running its runs, several at once;
* :mod:`gpdsl.experiment.stats`: medians, rank tests, effect sizes;
* :mod:`gpdsl.experiment.summary`: ``summary.json``, ``summary.md``, ``summary.html``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from gpdsl.experiment.spec import Experiment, ExperimentError, load_experiment, parse_experiment

if TYPE_CHECKING:
    import concurrent.futures as cf
    from pathlib import Path

__all__ = ["Experiment", "ExperimentError", "load_experiment", "parse_experiment",
           "run_experiment"]


def run_experiment(path: str | Path, *, out: str | Path | None = None,
                   workers: int | None = None, executor: str | cf.Executor | None = None,
                   parallel: int | None = None, progress: bool = False,
                   audit: bool = True) -> dict[str, Any]:
    """Run (or finish) the experiment in the TOML file ``path`` and write its
    summary; returns the summary dict (see :mod:`gpdsl.experiment.summary`)."""
    from gpdsl.experiment.grid import GridReporter, NullGridReporter, run_grid
    from gpdsl.experiment.summary import summarize, write_summary

    exp = load_experiment(path, out)
    reporter = GridReporter() if progress else NullGridReporter()
    run_grid(exp, workers=workers, executor=executor, parallel=parallel, reporter=reporter)
    summary = summarize(exp, audit=audit)
    write_summary(exp, summary)
    return summary
