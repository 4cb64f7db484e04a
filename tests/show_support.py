"""Helpers for the tests of gpdsl.show (not a test module).

:func:`fake_run` writes a small run directory by hand, file by file as the
lead's layout (``/tmp/gpdsl-notes/rundir.md``) describes it, text files only,
with fitness values from real simulations: so the report, ``play RUNDIR`` and
``diff RUNDIR@GEN`` can be tested independently of the evolution engine.
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

from gpdsl import check, format, load, parse
from gpdsl.syntax import ast as A

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CREATURES = os.path.join(ROOT, "creatures")
EXAMPLES = ("figure61", "walker", "crank")
SECONDS = 1.0  # simulated seconds in the fake run: cheap, still a real score


def example(name: str) -> A.Module:
    return check(load(os.path.join(CREATURES, f"{name}.gp")))


def _tree_variants(ctl: A.Controller, n: int) -> list[A.Controller]:
    """``n`` different controllers: the seed's constants shifted, and for the later
    ones a swapped if-branch (a move for the diff)."""
    out = []
    for k in range(n):
        assigns = []
        for j, a in enumerate(ctl.assigns):
            expr = a.expr
            nodes = dict(A.walk(expr))
            for path, node in nodes.items():
                if isinstance(node, A.Num) and node.value not in (2.0, -2.0):
                    expr = A.replace(expr, path, A.Num(node.value + 5.0 * k))
            if k % 2 and j == 0 and isinstance(expr, A.If):
                expr = A.If(expr.cond, expr.orelse, expr.then)
            assigns.append(dataclasses.replace(a, expr=expr))
        out.append(dataclasses.replace(ctl, assigns=tuple(assigns)))
    return out


def _sequence_variants(seq: A.Sequence, n: int) -> list[A.Sequence]:
    out = []
    for k in range(n):
        codes = list(seq.codes)
        if k:
            codes = codes[k:] + codes[:k]  # rotated: insertions and deletions
            codes[0] = seq.table.nop
        out.append(dataclasses.replace(seq, codes=tuple(codes)))
    return out


def _json_line(obj: Any) -> str:
    return json.dumps(obj, allow_nan=False)


def fake_run(root: Path, creature: str = "walker", genome: str = "tree",
             generations: int = 3, population: int = 4) -> Path:
    """A finished run directory of ``generations`` generations (layout gpdsl-run/1)."""
    from gpdsl.world.simulate import evaluate

    module = example(creature)
    body = module.creature(creature)
    assert body is not None
    seed = next(c for c in module.controllers
                if isinstance(c, A.Controller if genome == "tree" else A.Sequence))
    root.mkdir(parents=True, exist_ok=True)
    (root / "population").mkdir(exist_ok=True)
    (root / "lineage").mkdir(exist_ok=True)
    source = (module.source or "")
    (root / "source.gp").write_text(source, encoding="utf-8")
    options = {"population": population, "generations": generations, "seed": 7,
               "seconds": SECONDS, "every": None}
    (root / "run.json").write_text(json.dumps({
        "format": "gpdsl-run/1", "gpdsl": "0.1.0", "source": f"creatures/{creature}.gp",
        "creature": creature, "genome": genome, "options": options,
        "seed_controllers": [seed.name]}, indent=2), encoding="utf-8")
    variants = (_tree_variants(seed, generations * population) if genome == "tree"
                else _sequence_variants(seed, generations * population))
    # Later generations get the better variants, so the run improves (the report's
    # "previous best" exists) as an evolution would.
    scored = sorted(((evaluate(body, v, SECONDS), k, v) for k, v in enumerate(variants)),
                    key=lambda t: (t[0].fitness, t[1]))
    gen_lines, timing = [], []
    best_so_far: tuple[float, int, str, Any] | None = None
    for g in range(generations):
        members = []
        for i in range(population):
            name = f"g{g:04d}i{i:04d}"
            r, _, v = scored[g * population + i]
            decl = dataclasses.replace(v, name=name, leading=())
            members.append((name, decl, r.fitness, r.exploded))
        blocks = []
        for name, decl, fit, exploded in members:
            head = f"# fitness: {fit!r}\n" + ("# exploded\n" if exploded else "")
            blocks.append(head + format(decl))
        (root / "population" / f"gen-{g:04d}.gp").write_text("\n".join(blocks),
                                                            encoding="utf-8")
        lineage = [_json_line({"name": n, "op": "seed" if g == 0 else "mutation",
                               "parents": [] if g == 0 else [f"g{g - 1:04d}i{i:04d}"],
                               "fitness": f, "exploded": e})
                   for i, (n, _, f, e) in enumerate(members)]
        (root / "lineage" / f"gen-{g:04d}.jsonl").write_text("\n".join(lineage) + "\n",
                                                           encoding="utf-8")
        fits = [m[2] for m in members]
        top = max(range(population), key=lambda i: (fits[i], -i))
        sizes = ([sum(A.size(a.expr) for a in m[1].assigns) for m in members]
                 if genome == "tree" else [len(m[1].codes) for m in members])
        mean = sum(fits) / len(fits)
        std = (sum((f - mean) ** 2 for f in fits) / len(fits)) ** 0.5
        gen_lines.append(_json_line({
            "generation": g, "best": fits[top], "mean": mean, "std": std, "min": min(fits),
            "best_name": members[top][0], "best_size": sizes[top],
            "mean_size": sum(sizes) / len(sizes), "evaluations": population,
            "cache_hits": 0, "exploded": sum(1 for m in members if m[3])}))
        timing.append(_json_line({"generation": g, "seconds": 0.5, "evals_per_second": 8.0}))
        if best_so_far is None or fits[top] > best_so_far[0]:
            best_so_far = (fits[top], g, members[top][0], members[top][1])
        assert best_so_far is not None
        fit, bg, bname, bdecl = best_so_far
        best = dataclasses.replace(_simplify(bdecl), name="best")
        text = (format(body) + "\n" + f"# fitness: {fit!r} (generation {bg}, {bname})\n"
                + format(best))
        (root / "best.gp").write_text(text, encoding="utf-8")
        (root / "checkpoint.json").write_text(json.dumps({
            "format": "gpdsl-checkpoint/1", "generation": g, "rng": {"state": "fake"},
            "names": [m[0] for m in members],
            "best": {"name": bname, "generation": bg, "fitness": fit}}), encoding="utf-8")
    (root / "generations.jsonl").write_text("\n".join(gen_lines) + "\n", encoding="utf-8")
    (root / "timing.jsonl").write_text("\n".join(timing) + "\n", encoding="utf-8")
    check(parse((root / "best.gp").read_text(encoding="utf-8")))
    return root


def lengthen_best(rundir: Path, times: int) -> None:
    """Make the run's best program (a sequence) ``times`` times as long, as a long
    evolved program is: its text then runs to dozens of lines."""
    text = (rundir / "best.gp").read_text(encoding="utf-8")
    module = parse(text)
    best = module.find("best")
    assert isinstance(best, A.Sequence)
    longer = dataclasses.replace(best, codes=best.codes * times)
    # the creature, then the sequence with its leading "# fitness: ..." comment
    head = text[:text.index("# fitness: ")]
    (rundir / "best.gp").write_text(head + format(longer), encoding="utf-8")
    check(parse((rundir / "best.gp").read_text(encoding="utf-8")))


def _simplify(decl: Any) -> Any:
    if isinstance(decl, A.Sequence):
        return decl
    from gpdsl import simplify

    return dataclasses.replace(decl, assigns=tuple(
        dataclasses.replace(a, expr=simplify(a.expr)) for a in decl.assigns))


class _Refs(HTMLParser):
    """Collects every URL-bearing attribute and every <script> of a page."""

    def __init__(self) -> None:
        super().__init__()
        self.urls: list[tuple[str, str, str]] = []
        self.scripts: list[dict[str, str | None]] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for k, v in attrs:
            if k in ("src", "href", "action", "data", "poster", "srcset", "xlink:href"):
                self.urls.append((tag, k, v or ""))
        if tag == "script":
            self.scripts.append(dict(attrs))


def external_refs(page: str) -> list[tuple[str, str, str]]:
    """URL attributes that would make a browser fetch something: anything but an
    empty data: URL or an in-page anchor."""
    p = _Refs()
    p.feed(page)
    bad = [u for u in p.urls if not (u[2].startswith("data:") or u[2].startswith("#"))]
    bad += [("script", "src", s["src"] or "") for s in p.scripts if "src" in s]
    if re.search(r"@import|url\(\s*['\"]?(?!data:)", page):
        bad.append(("style", "url", "css import or url()"))
    return bad


def embedded_scene(page: str) -> dict[str, Any]:
    m = re.search(r'<script type="application/json" id="gpdsl-scene">(.*?)</script>', page,
                  re.S)
    assert m, "no embedded scene"
    return json.loads(m.group(1))


# --- pictures: one GIF frame, and where a world point is in it --------------------------

def still(sc: dict[str, Any], k: int = 0, **states: int) -> dict[str, Any]:
    """The scene cut to its frame ``k`` alone (a one-frame GIF), with the named
    components' states set: ``still(sc, 0, fl=0, fr=2)``."""
    frames = {key: [v[k]] for key, v in sc["frames"].items()}
    names = [c["name"] for c in sc["components"]]
    row = list(frames["states"][0])
    for name, st in states.items():
        row[names.index(name)] = st
    frames["states"] = [row]
    return dict(sc, frames=frames, seconds=0.0)


def picture(sc: dict[str, Any], size: tuple[int, int] = (480, 270)) -> Any:
    """The first GIF frame of ``sc`` as an RGB image."""
    from gpdsl.show.gif import render_frames

    return render_frames(sc, 10.0, size)[0].convert("RGB")


def on_screen(sc: dict[str, Any], p: tuple[float, float], size: tuple[int, int] = (480, 270),
              k: int = 0) -> tuple[float, float]:
    """Where the world point ``p`` (cm) is drawn in frame ``k`` of a ``size`` GIF."""
    from gpdsl.show.scene import view_scale

    w, h = size
    s = view_scale(sc["view"], w, h)
    return ((p[0] - sc["frames"]["cam"][k]) * s + w / 2, h * (1 - sc["view"]["floor"]) - p[1] * s)


def joint_on_screen(sc: dict[str, Any], name: str, size: tuple[int, int] = (480, 270),
                    k: int = 0) -> tuple[float, float]:
    from gpdsl.show.scene import world_point

    j = next(j for j in sc["joints"] if j["name"] == name)
    return on_screen(sc, world_point(sc["frames"]["bones"][k], j["bone"], j["at"]), size, k)


def colours_near(im: Any, p: tuple[float, float], r: float, inside: float = 0.0
                 ) -> dict[tuple[int, int, int], int]:
    """How many pixels of each colour ``im`` has between ``inside`` and ``r`` pixels
    from ``p``."""
    out: dict[tuple[int, int, int], int] = {}
    for y in range(max(0, int(p[1] - r)), min(im.size[1], int(p[1] + r) + 2)):
        for x in range(max(0, int(p[0] - r)), min(im.size[0], int(p[0] + r) + 2)):
            if inside <= ((x + 0.5 - p[0]) ** 2 + (y + 0.5 - p[1]) ** 2) ** 0.5 <= r:
                c = im.getpixel((x, y))
                out[c] = out.get(c, 0) + 1
    return out


def rgb(color: str) -> tuple[int, int, int]:
    c = color.lstrip("#")
    return (int(c[0:2], 16), int(c[2:4], 16), int(c[4:6], 16))
