"""Small inline SVG line charts for the run report (no chart library, no script).

A report must be one self-contained file that any browser (or a plain image
viewer, for the SVG alone) shows without running anything; a few polylines
with "nice" axis ticks is all that takes.

Explosions score a huge penalty (``gpdsl.world.simulate.PENALTY``, -1e6): one
exploded individual in a generation would stretch the axis until every other
curve is a flat line. So the axis covers the values above ``clip_below`` only;
lower values are drawn on the bottom edge and the chart says so.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["Series", "Band", "line_chart", "nice_ticks"]


@dataclass(frozen=True, slots=True)
class Series:
    name: str
    values: Sequence[float]
    color: str
    dash: str | None = None  # an SVG stroke-dasharray
    width: float = 2.0


@dataclass(frozen=True, slots=True)
class Band:
    """A shaded band between two curves (a spread: quartiles, mean ± std)."""

    lower: Sequence[float]
    upper: Sequence[float]
    color: str
    label: str = "mean ± std"


def nice_ticks(lo: float, hi: float, count: int = 5) -> list[float]:
    """About ``count`` round numbers (1, 2 or 5 times a power of ten apart) covering
    [lo, hi]."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return [0.0]
    if hi - lo <= 1e-9 * max(1.0, abs(lo), abs(hi)):
        # A flat line (or one that differs by rounding noise, down to 5e-324,
        # whose fifth underflows to 0): give it a visible range.
        hi = lo + max(abs(lo), 1.0)
    raw = (hi - lo) / max(1, count)
    mag = 10 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1, 2, 5, 10) if m * mag >= raw)
    first = math.floor(lo / step) * step
    ticks = []
    k = 0
    while True:
        t = first + k * step
        ticks.append(round(t, 12))
        if t >= hi - 1e-12 * step:
            break
        k += 1
    return ticks


def _fmt(v: float) -> str:
    if v != 0 and (abs(v) >= 1e5 or abs(v) < 1e-3):
        return f"{v:.3g}"
    return f"{v:.6g}"


def line_chart(xs: Sequence[float], series: Sequence[Series], *, title: str,
               ylabel: str, xlabel: str = "generation",
               band: tuple[Sequence[float], Sequence[float], str] | None = None,
               clip_below: float | None = None, include_zero: bool = False,
               width: int = 620, height: int = 260,
               chart_id: str = "chart", bands: Sequence[Band] = ()) -> str:
    """An ``<svg>`` with one polyline per series, optional shaded bands (``band``
    is one as lower values, upper values, colour; ``bands`` any number), axes,
    ticks and a legend. The y axis spans the values above ``clip_below`` (and 0
    with ``include_zero``)."""
    e = html.escape
    left, right, top, bottom = 64, 16, 30, 42
    pw, ph = width - left - right, height - top - bottom
    all_bands = list(bands) + ([Band(band[0], band[1], band[2])] if band is not None else [])
    pool = [v for s in series for v in s.values]
    for b in all_bands:
        pool += list(b.lower) + list(b.upper)
    shown = [v for v in pool if math.isfinite(v) and (clip_below is None or v > clip_below)]
    clipped = len(shown) < len([v for v in pool if math.isfinite(v)])
    lo, hi = (min(shown), max(shown)) if shown else (0.0, 1.0)
    if include_zero:
        lo, hi = min(lo, 0.0), max(hi, 0.0)
    ticks = nice_ticks(lo, hi)
    y0, y1 = ticks[0], ticks[-1]
    x0, x1 = (min(xs), max(xs)) if xs else (0.0, 1.0)
    if x1 <= x0:
        x1 = x0 + 1

    def px(x: float) -> float:
        return left + (x - x0) / (x1 - x0) * pw

    def py(y: float) -> float:
        y = min(max(y, y0), y1) if math.isfinite(y) else y0
        return top + ph - (y - y0) / (y1 - y0) * ph

    parts = [f'<svg class="gp-chart" id="{e(chart_id)}" '
             f'viewBox="0 0 {width} {height}" width="{width}" height="{height}" role="img" '
             f'aria-label="{e(title)}">',
             f'<title>{e(title)}</title>',
             f'<rect x="{left}" y="{top}" width="{pw}" height="{ph}" fill="#fbfaf7" '
             f'stroke="#d8d2c6"/>']
    for t in ticks:
        y = py(t)
        parts.append(f'<line x1="{left}" x2="{left + pw}" y1="{y:.1f}" y2="{y:.1f}" '
                     f'stroke="#e6e0d4"/>')
        parts.append(f'<text x="{left - 6}" y="{y + 4:.1f}" text-anchor="end" '
                     f'font-size="11">{e(_fmt(t))}</text>')
    for t in nice_ticks(x0, x1, 8):
        if t < x0 - 1e-9 or t > x1 + 1e-9 or t != int(t):
            continue
        x = px(t)
        parts.append(f'<line x1="{x:.1f}" x2="{x:.1f}" y1="{top + ph}" y2="{top + ph + 4}" '
                     f'stroke="#6b6257"/>')
        parts.append(f'<text x="{x:.1f}" y="{top + ph + 16}" text-anchor="middle" '
                     f'font-size="11">{int(t)}</text>')
    parts.append(f'<text x="{left + pw / 2:.1f}" y="{height - 6}" text-anchor="middle" '
                 f'font-size="12">{e(xlabel)}</text>')
    parts.append(f'<text transform="translate(14 {top + ph / 2:.1f}) rotate(-90)" '
                 f'text-anchor="middle" font-size="12">{e(ylabel)}</text>')
    for b in all_bands if xs else ():
        pts = [f"{px(x):.1f},{py(v):.1f}" for x, v in zip(xs, b.upper)]
        pts += [f"{px(x):.1f},{py(v):.1f}" for x, v in reversed(list(zip(xs, b.lower)))]
        opacity = 0.25 if len(all_bands) == 1 else 0.15
        parts.append(f'<polygon class="gp-band" points="{" ".join(pts)}" '
                     f'fill="{e(b.color)}" fill-opacity="{opacity}" stroke="none"/>')
    for s in series:
        line = " ".join(f"{px(x):.1f},{py(v):.1f}" for x, v in zip(xs, s.values))
        dash = f' stroke-dasharray="{e(s.dash)}"' if s.dash else ""
        parts.append(f'<polyline class="gp-series" data-name="{e(s.name)}" points="{line}" '
                     f'fill="none" stroke="{e(s.color)}" stroke-width="{s.width}"{dash}/>')
        if len(xs) == 1:  # a single generation is a point, not a line
            parts.append(f'<circle cx="{px(xs[0]):.1f}" cy="{py(s.values[0]):.1f}" r="3" '
                         f'fill="{e(s.color)}"/>')
    lx = left + 8
    legend = list(series)
    for i, s in enumerate(legend):
        x = lx + i * 120
        dash = f' stroke-dasharray="{e(s.dash)}"' if s.dash else ""
        parts.append(f'<line x1="{x}" x2="{x + 22}" y1="16" y2="16" stroke="{e(s.color)}" '
                     f'stroke-width="{s.width}"{dash}/>')
        parts.append(f'<text x="{x + 27}" y="20" font-size="12">{e(s.name)}</text>')
    if all_bands:
        x = lx + len(legend) * 120
        color = all_bands[0].color if len(all_bands) == 1 else "#8d99ae"
        parts.append(f'<rect x="{x}" y="10" width="22" height="12" fill="{e(color)}" '
                     f'fill-opacity="0.25"/>')
        parts.append(f'<text x="{x + 27}" y="20" font-size="12">'
                     f'{e(all_bands[0].label)}</text>')
    if clipped:
        parts.append(f'<text x="{left + pw - 4}" y="{top + ph - 6}" text-anchor="end" '
                     f'font-size="11" fill="#c1121f">values below {e(_fmt(y0))} (explosion '
                     f'penalties) drawn at the bottom edge</text>')
    parts.append("</svg>")
    return "\n".join(parts)
