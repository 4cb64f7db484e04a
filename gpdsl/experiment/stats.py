"""The statistics of an experiment's summary.

Evolutionary runs give skewed, often bimodal results (a seed finds a gait or it
does not), so the summary leads with ranks: medians and quartiles per
configuration, and for each pair of configurations a Mann-Whitney U test
(``scipy.stats.mannwhitneyu``, two-sided) with the Vargha-Delaney effect size
A12, the probability that a run of the first configuration beats one of the
second (0.5: no difference; Vargha and Delaney call 0.56, 0.64 and 0.71 small,
medium and large). Means and standard deviations are given too, for readers
who expect them. p-values are also given Holm-adjusted over all the pairs of a
creature, since a grid of configurations makes many comparisons at once.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["describe", "a12", "compare", "holm", "effect_label", "median_or_none"]


def describe(values: Sequence[float]) -> dict[str, Any]:
    """n, median, quartiles (numpy's linear interpolation), mean, sample standard
    deviation (None for one value), minimum and maximum."""
    a = np.asarray(values, dtype=float)
    n = len(a)
    if n == 0:
        return {"n": 0, "median": None, "q1": None, "q3": None, "mean": None, "sd": None,
                "min": None, "max": None}
    q1, median, q3 = (float(v) for v in np.percentile(a, [25, 50, 75]))
    return {"n": n, "median": median, "q1": q1, "q3": q3, "mean": float(a.mean()),
            "sd": float(a.std(ddof=1)) if n > 1 else None,
            "min": float(a.min()), "max": float(a.max())}


def a12(a: Sequence[float], b: Sequence[float]) -> float:
    """Vargha and Delaney's A12: P(x > y) + P(x = y) / 2 for x from ``a`` and y
    from ``b``, counted over every pair."""
    if not a or not b:
        raise ValueError("A12 needs two non-empty samples")
    wins = ties = 0
    for x in a:
        for y in b:
            if x > y:
                wins += 1
            elif x == y:
                ties += 1
    return (wins + 0.5 * ties) / (len(a) * len(b))


def effect_label(value: float) -> str:
    """Vargha and Delaney's words for an A12 (either direction)."""
    d = abs(value - 0.5)
    if d < 0.06:
        return "negligible"
    if d < 0.14:
        return "small"
    if d < 0.21:
        return "medium"
    return "large"


def compare(a: Sequence[float], b: Sequence[float]) -> dict[str, Any]:
    """The rank test of ``a`` against ``b``: U (of ``a``), the two-sided p-value and
    A12. p is None when it is undefined (every value equal)."""
    from scipy.stats import mannwhitneyu

    u, p = mannwhitneyu(list(a), list(b), alternative="two-sided")
    effect = a12(a, b)
    return {"u": float(u), "p": None if not math.isfinite(p) else float(p), "a12": effect,
            "effect": effect_label(effect)}


def holm(pvalues: Sequence[float | None]) -> list[float | None]:
    """Holm's step-down adjustment of ``pvalues`` (None stays None)."""
    known = sorted((p, i) for i, p in enumerate(pvalues) if p is not None)
    m = len(known)
    out: list[float | None] = [None] * len(pvalues)
    running = 0.0
    for rank, (p, i) in enumerate(known):
        running = max(running, min(1.0, (m - rank) * p))
        out[i] = running
    return out


def median_or_none(values: Sequence[float]) -> float | None:
    """The median, counting ``inf`` as "never": None when half or more are inf."""
    if not values:
        return None
    m = float(np.median(np.asarray(values, dtype=float)))
    return m if math.isfinite(m) else None
