"""Experiments: many runs over seeds, creatures and configurations, summarised
with statistics (``gpdsl experiment``).

* :mod:`gpdsl.experiment.spec`: the TOML file, checked whole;
* :mod:`gpdsl.experiment.grid`: running its runs, several at once;
* :mod:`gpdsl.experiment.stats`: medians, rank tests, effect sizes;
* :mod:`gpdsl.experiment.summary`: ``summary.json``, ``summary.md``, ``summary.html``.
"""

from gpdsl.experiment.spec import Experiment, ExperimentError, load_experiment, parse_experiment

__all__ = ["Experiment", "ExperimentError", "load_experiment", "parse_experiment",
           "run_experiment"]


def run_experiment(path, *, out=None, workers=None, executor=None, parallel=None,
                   progress=False, audit=True):  # type: ignore[no-untyped-def]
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
