"""An experiment's summary: read from its run directories, written three ways.

``summary.json`` (for machines), ``summary.md`` (for docs and issues) and
``summary.html`` (one self-contained page with charts) hold, per configuration
and creature:

* n, median, quartiles, mean and standard deviation, minimum and maximum of
  each run's best distance (the best fitness of any generation, in cm);
* the success rate: runs whose best reached the creature's threshold;
* the median evaluations (simulations actually run, cache hits not counted)
  and wall time to reach the threshold, counting a run that never did as
  never (so the median is "not reached by half the runs" when half or more
  failed, and "never" when all did);
* how many runs' bests fail the independent physics audit
  (:mod:`gpdsl.world.audit`), replayed from ``best.gp``;

then, per creature, every pair of configurations compared with a rank test
and an effect size (:mod:`gpdsl.experiment.stats`), the hand-written baselines'
distances, and best-so-far curves: per configuration, the median over seeds of
the best distance found so far against the individuals evaluated so far (the
budget: population times generations), with the quartiles as a band.

Everything but wall times (``seconds`` fields) is a function of the run
directories, which are a function of the experiment file: the same file and
seeds give the same summary.
"""

from __future__ import annotations

import html
import json
import math
from pathlib import Path
from typing import Any

from gpdsl.evolution import rundir as R
from gpdsl.experiment import stats as S
from gpdsl.experiment.spec import Experiment, RunSpec

__all__ = ["collect", "summarize", "write_summary", "to_markdown", "to_html",
           "FORMAT", "WALL_TIME_KEYS"]

FORMAT = "gpdsl-experiment-summary/1"
#: Keys whose values are wall-clock times: the only ones that differ between two
#: runs of one experiment.
WALL_TIME_KEYS = ("seconds", "seconds_to_threshold", "median_seconds")

_COLORS = ("#1d4e89", "#c1121f", "#2a9d8f", "#e09f3e", "#6a4c93", "#588157", "#8d99ae",
           "#bc6c25")


def _lines(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in R.read_lines(path) if line.strip()]


def _audit(spec: RunSpec) -> list[str]:
    from gpdsl.world.audit import audit_result
    from gpdsl.world.simulate import evaluate

    module, best = R.best_of(spec.rundir)
    creature = module.creature(spec.creature.name)
    assert creature is not None
    seconds = spec.config.options_for(spec.seed).seconds
    result = evaluate(creature, best.genotype, seconds, trajectory=True)
    if result.exploded:
        return [f"best replays as invalid: {result.why}"]
    return [str(f) for f in audit_result(result, creature, limit=3)]


def collect(spec: RunSpec, threshold: float, audit: bool = True) -> dict[str, Any] | None:
    """One finished (or partly finished) run's numbers, None when it has no
    generation yet."""
    gens = _lines(spec.rundir / "generations.jsonl")
    if not gens:
        return None
    timing = _lines(spec.rundir / "timing.jsonl")
    population = spec.config.options_for(spec.seed).population
    curve: list[float] = []
    best = -math.inf
    best_generation = 0
    reached: int | None = None
    evaluations = seconds = 0.0
    evals_to = secs_to = math.inf
    for i, g in enumerate(gens):
        evaluations += g["evaluations"]
        if i < len(timing):
            seconds += timing[i]["seconds"]
        if g["best"] > best:
            best, best_generation = g["best"], g["generation"]
        curve.append(best)
        if reached is None and best >= threshold:
            reached, evals_to, secs_to = g["generation"], evaluations, seconds
    invalid = sum(sum(g.get("invalid", {}).values()) if isinstance(g.get("invalid"), dict)
                  else g.get("exploded", 0) for g in gens)
    return {"seed": spec.seed, "best": best, "best_generation": best_generation,
            "generations": len(gens), "population": population,
            "evaluations": int(evaluations), "seconds": seconds,
            "reached": reached, "evaluations_to_threshold": evals_to,
            "seconds_to_threshold": secs_to, "invalid_evaluations": invalid,
            "rejected": sum(g.get("rejected", 0) for g in gens),
            "audit": _audit(spec) if audit else [], "curve": curve}


def _baselines(exp: Experiment) -> list[dict[str, Any]]:
    from gpdsl.syntax import ast as A
    from gpdsl.world.audit import audit_result
    from gpdsl.world.simulate import evaluate

    out = []
    for ref in exp.creatures:
        # Played for as long as the evolved runs they stand beside are evaluated:
        # once per duration the configurations use.
        durations = sorted({_duration(cfg, ref) for cfg in exp.configs})
        for name in exp.baselines:
            decl = ref.module.find(name)
            if not isinstance(decl, (A.Controller, A.Sequence)) or decl.creature != ref.name:
                continue
            for seconds in durations:
                r = evaluate(ref.creature, decl, seconds, trajectory=True)
                found = [str(f) for f in audit_result(r, ref.creature, limit=3)]
                out.append({"creature": ref.name, "controller": name,
                            "genome": "sequence" if isinstance(decl, A.Sequence) else "tree",
                            "seconds": seconds, "distance": r.fitness, "invalid": r.invalid,
                            "audit": found})
    return out


def _duration(cfg: Any, ref: Any) -> float:
    """Seconds per evaluation of ``cfg``'s runs on the creature of ``ref``."""
    seconds = cfg.options_for(0).seconds
    return float(seconds if seconds is not None else ref.creature.setting("duration"))


def _in_seconds(seconds: list[float]) -> str:
    """ "in 10 s", or each duration when configurations differ."""
    spans = sorted(set(seconds))
    if len(spans) == 1:
        return f"in {spans[0]:g} s"
    return "in each configuration's evaluation time (" + ", ".join(
        f"{v:g} s" for v in spans) + ")"


def _curve(runs: list[dict[str, Any]]) -> dict[str, list[float]]:
    """Median and quartiles over runs of the best so far, by budget."""
    import numpy as np

    length = min(len(r["curve"]) for r in runs)
    values = np.array([r["curve"][:length] for r in runs], dtype=float)
    q1, med, q3 = np.percentile(values, [25, 50, 75], axis=0)
    population = runs[0]["population"]
    return {"x": [population * (g + 1) for g in range(length)],
            "median": [float(v) for v in med], "q1": [float(v) for v in q1],
            "q3": [float(v) for v in q3]}


def summarize(exp: Experiment, *, audit: bool = True) -> dict[str, Any]:
    """The summary of every run of ``exp`` that has at least one generation."""
    results: list[dict[str, Any]] = []
    comparisons: list[dict[str, Any]] = []
    curves: dict[str, dict[str, Any]] = {}
    by_cell: dict[tuple[str, str], list[dict[str, Any]]] = {}
    specs = exp.runs()
    for spec in specs:
        data = collect(spec, exp.threshold(spec.creature.name), audit)
        if data is not None:
            by_cell.setdefault((spec.config.name, spec.creature.name), []).append(data)
    for ref in exp.creatures:
        cells: list[dict[str, Any]] = []
        for cfg in exp.configs:
            runs = by_cell.get((cfg.name, ref.name), [])
            if not runs:
                continue
            bests = [r["best"] for r in runs]
            threshold = exp.threshold(ref.name)
            wins = sum(b >= threshold for b in bests)
            cell = {"config": cfg.name, "creature": ref.name, "genome": cfg.genome,
                    "seconds_per_evaluation": _duration(cfg, ref), "threshold": threshold, "best": S.describe(bests),
                    "successes": wins, "success_rate": wins / len(runs),
                    "evaluations_to_threshold": S.median_or_none(
                        [r["evaluations_to_threshold"] for r in runs]),
                    "seconds_to_threshold": S.median_or_none(
                        [r["seconds_to_threshold"] for r in runs]),
                    "median_seconds": S.median_or_none([r["seconds"] for r in runs]),
                    "invalid_bests": sum(bool(r["audit"]) for r in runs),
                    "runs": [{k: (None if isinstance(v, float) and math.isinf(v) else v)
                              for k, v in r.items() if k != "curve"} for r in runs]}
            cells.append(cell)
            results.append(cell)
            curves.setdefault(ref.name, {})[cfg.name] = _curve(runs)
        pairs = []
        for i, a in enumerate(cells):
            for b in cells[i + 1:]:
                xa = [r["best"] for r in a["runs"]]
                xb = [r["best"] for r in b["runs"]]
                pairs.append({"creature": ref.name, "a": a["config"], "b": b["config"],
                              **S.compare(xa, xb)})
        for pair, adjusted in zip(pairs, S.holm([p["p"] for p in pairs])):
            pair["p_holm"] = adjusted
        comparisons.extend(pairs)
    return {"format": FORMAT, "experiment": exp.name,
            "seeds": list(exp.seeds), "creatures": [c.name for c in exp.creatures],
            "configs": [{"name": c.name, "genome": c.genome,
                         "options": c.options_for(0).to_json(c.genome) | {"seed": None},
                         "seed_controllers": list(c.seed_controllers)}
                        for c in exp.configs],
            "thresholds": exp.thresholds, "runs": len(specs),
            "finished": sum(len(v) for v in by_cell.values()),
            "results": results, "comparisons": comparisons,
            "baselines": _baselines(exp), "curves": curves}


# --- writing ------------------------------------------------------------------------

def _n(v: Any, digits: int = 1) -> str:
    if v is None:
        return "–"
    if isinstance(v, float):
        return f"{v:,.{digits}f}"
    return str(v)


def _p(v: float | None) -> str:
    if v is None:
        return "–"
    return f"{v:.2g}" if v >= 0.001 else "<0.001"


def _unreached(c: dict[str, Any]) -> str:
    """A median that failed runs make infinite: "never" only when no run got
    there; otherwise say that too few did, so 1/2 beside "never" is no riddle."""
    return "never" if not c["successes"] else "not reached by half the runs"


def _rows(summary: dict[str, Any], creature: str) -> list[list[str]]:
    rows = []
    for c in summary["results"]:
        if c["creature"] != creature:
            continue
        b = c["best"]
        rows.append([c["config"], str(b["n"]),
                     f"{_n(b['median'])} [{_n(b['q1'])}, {_n(b['q3'])}]",
                     f"{_n(b['mean'])} ± {_n(b['sd'])}",
                     f"{_n(b['min'])} – {_n(b['max'])}",
                     f"{c['successes']}/{b['n']}",
                     _n(c["evaluations_to_threshold"], 0) if c["evaluations_to_threshold"]
                     is not None else _unreached(c),
                     f"{_n(c['seconds_to_threshold'], 0)} s" if c["seconds_to_threshold"]
                     is not None else _unreached(c),
                     str(c["invalid_bests"])])
    return rows


_HEAD = ["configuration", "n", "median [q1, q3]", "mean ± sd", "min – max",
         "≥ threshold", "evaluations to threshold", "wall time to threshold",
         "invalid bests"]
_PAIR_HEAD = ["a", "b", "A12 (a beats b)", "effect", "U", "p", "p (Holm)"]


def _md_table(head: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def overview(summary: dict[str, Any]) -> list[list[str]]:
    """One row per configuration, one column per creature: median [q1, q3] of the
    best distance and the runs that reached the threshold."""
    rows = []
    for cfg in summary["configs"]:
        row = [cfg["name"]]
        for creature in summary["creatures"]:
            cell = next((c for c in summary["results"] if c["config"] == cfg["name"]
                         and c["creature"] == creature), None)
            if cell is None:
                row.append("–")
                continue
            b = cell["best"]
            row.append(f"{_n(b['median'])} [{_n(b['q1'])}, {_n(b['q3'])}] "
                       f"{cell['successes']}/{b['n']}")
        rows.append(row)
    return rows


def _durations(summary: dict[str, Any]) -> list[float]:
    # Summaries written before durations were recorded were all of ten seconds.
    return [c.get("seconds_per_evaluation", 10.0) for c in summary["results"]] or [10.0]


def _baseline_seconds(summary: dict[str, Any], baseline: dict[str, Any]) -> str:
    """ " in 5 s" after a baseline's distance where the durations differ."""
    if len(set(_durations(summary))) == 1:
        return ""
    return f" in {baseline.get('seconds', 10.0):g} s"


def overview_head(summary: dict[str, Any]) -> list[str]:
    return ["configuration"] + [f"{c} (≥ {summary['thresholds'][c]:g})"
                                for c in summary["creatures"]]


def to_markdown(summary: dict[str, Any]) -> str:
    """The summary as Markdown: an overview, then one section per creature."""
    parts = [f"# Experiment {summary['experiment']}", "",
             f"{summary['finished']} of {summary['runs']} runs; seeds "
             f"{', '.join(map(str, summary['seeds']))}. Distances in cm "
             f"{_in_seconds(_durations(summary))} (the best of each run); wall times depend "
             "on the machine and on how many runs shared it.", "",
             "Median [quartiles] of the best distance, and the runs that reached the "
             "threshold:", "",
             _md_table(overview_head(summary), overview(summary)), ""]
    for creature in summary["creatures"]:
        parts += [f"## {creature} (threshold {summary['thresholds'][creature]:g} cm)", ""]
        parts += [_md_table(_HEAD, _rows(summary, creature)), ""]
        base = [b for b in summary["baselines"] if b["creature"] == creature]
        if base:
            parts.append("Hand-written: " + ", ".join(
                f"`{b['controller']}` ({b['genome']}) {_n(b['distance'])} cm"
                + _baseline_seconds(summary, b)
                + (" (invalid)" if b["invalid"] or b["audit"] else "") for b in base) + ".")
            parts.append("")
        pairs = [p for p in summary["comparisons"] if p["creature"] == creature]
        if pairs:
            parts += [_md_table(_PAIR_HEAD, [[p["a"], p["b"], f"{p['a12']:.2f}", p["effect"],
                                              f"{p['u']:g}", _p(p["p"]), _p(p["p_holm"])]
                                             for p in pairs]), ""]
    return "\n".join(parts).rstrip() + "\n"


def _html_table(head: list[str], rows: list[list[str]]) -> str:
    e = html.escape
    out = ["<table><thead><tr>" + "".join(f"<th>{e(h)}</th>" for h in head) + "</tr></thead>",
           "<tbody>"]
    out += ["<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in rows]
    out.append("</tbody></table>")
    return "\n".join(out)


def _chart(summary: dict[str, Any], creature: str) -> str:
    from gpdsl.show.chart import Band, Series, line_chart

    curves = summary["curves"].get(creature, {})
    if not curves:
        return ""
    xs = next(iter(curves.values()))["x"]
    series, bands = [], []
    for i, (name, c) in enumerate(curves.items()):
        color = _COLORS[i % len(_COLORS)]
        n = min(len(xs), len(c["x"]))
        series.append(Series(name, c["median"][:n], color))
        bands.append(Band(c["q1"][:n], c["q3"][:n], color))
    xs = xs[:min(len(c["x"]) for c in curves.values())]
    series = [Series(s.name, s.values[:len(xs)], s.color) for s in series]
    bands = [Band(b.lower[:len(xs)], b.upper[:len(xs)], b.color, "quartiles") for b in bands]
    return line_chart(xs, series, title=f"{creature}: best so far (median over seeds)",
                      ylabel="best distance (cm)", xlabel="individuals evaluated",
                      bands=bands, clip_below=-1e5, include_zero=True,
                      chart_id=f"curve-{creature}", width=720)


def to_html(summary: dict[str, Any]) -> str:
    """The summary as one self-contained page (inline SVG, no script)."""
    e = html.escape
    body = [f"<h1>Experiment {e(summary['experiment'])}</h1>",
            f"<p>{summary['finished']} of {summary['runs']} runs; seeds "
            f"{e(', '.join(map(str, summary['seeds'])))}. Distances in cm "
            f"{e(_in_seconds(_durations(summary)))} (the best of each run): median "
            "[quartiles], and the runs that reached the threshold.</p>", _html_table(overview_head(summary), overview(summary))]
    for creature in summary["creatures"]:
        body.append(f"<h2>{e(creature)} <small>threshold "
                    f"{summary['thresholds'][creature]:g} cm</small></h2>")
        body.append(_html_table(_HEAD, _rows(summary, creature)))
        base = [b for b in summary["baselines"] if b["creature"] == creature]
        if base:
            body.append("<p>Hand-written: " + ", ".join(
                f"<code>{e(b['controller'])}</code> ({e(b['genome'])}) "
                f"{_n(b['distance'])} cm{e(_baseline_seconds(summary, b))}"
                for b in base) + ".</p>")
        body.append(_chart(summary, creature))
        pairs = [p for p in summary["comparisons"] if p["creature"] == creature]
        if pairs:
            body.append(_html_table(_PAIR_HEAD, [[p["a"], p["b"], f"{p['a12']:.2f}",
                                                  p["effect"], f"{p['u']:g}", _p(p["p"]),
                                                  _p(p["p_holm"])] for p in pairs]))
    style = ("body{font-family:system-ui,sans-serif;margin:2em auto;max-width:60em;"
             "color:#222;background:#fffdf8}table{border-collapse:collapse;margin:1em 0}"
             "th,td{border:1px solid #d8d2c6;padding:.3em .6em;text-align:right}"
             "th:first-child,td:first-child{text-align:left}th{background:#f3efe6}"
             "small{color:#6b6257;font-weight:normal}")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>Experiment {e(summary['experiment'])}</title><style>{style}</style>"
            "</head><body>\n" + "\n".join(body) + "\n</body></html>\n")


def write_summary(exp: Experiment, summary: dict[str, Any]) -> list[Path]:
    """Write ``summary.json``, ``summary.md`` and ``summary.html`` (atomically) into
    the experiment's folder; returns their paths."""
    out = exp.out
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / "summary.json", out / "summary.md", out / "summary.html"]
    R.write_text(paths[0], json.dumps(summary, indent=1, allow_nan=False) + "\n")
    R.write_text(paths[1], to_markdown(summary))
    R.write_text(paths[2], to_html(summary))
    return paths
