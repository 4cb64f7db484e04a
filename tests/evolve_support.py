"""Helpers shared by the tests of gpdsl.evolution (not a test module)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CREATURES = os.path.join(ROOT, "creatures")


def _short_walker() -> str:
    """creatures/walker.gp with two-second evaluations, so test runs are quick."""
    with open(os.path.join(CREATURES, "walker.gp"), encoding="utf-8") as f:
        text = f.read()
    head, sep, rest = text.partition("creature walker {\n")
    assert sep, "walker.gp changed: the tests need 'creature walker {'"
    return head + sep + "    duration 2.0\n" + rest


#: The example walker with ``duration 2.0``, its trot (trees) and march (sequence),
#: plus a second creature and a controller for it, for the seed-controller errors.
WALKER2 = _short_walker() + """
creature worm {
    bone a (0.0, 5.0) -> (20.0, 5.0)
    bone b (20.0, 5.0) -> (40.0, 5.0)
    joint j a.end b.start
    spring s a.mid b.mid
    duration 2.0
}

controller wriggle for worm {
    s = if contact(a) then 2.0 else -2.0
}
"""

#: Options of a small, fast run.
SMALL: dict[str, Any] = {"population": 12, "generations": 4}


def write_program(folder: Path, text: str = WALKER2, name: str = "walker2.gp") -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def snapshot(rundir: Path) -> dict[str, bytes]:
    """Every file of a run directory but timing.jsonl, by relative path."""
    out = {}
    for path in sorted(rundir.rglob("*")):
        if path.is_file() and path.name != "timing.jsonl":
            out[str(path.relative_to(rundir))] = path.read_bytes()
    return out


def assert_same_run(a: Path, b: Path) -> None:
    sa, sb = snapshot(a), snapshot(b)
    assert sorted(sa) == sorted(sb)
    differ = [name for name in sa if sa[name] != sb[name]]
    assert not differ, f"files differ: {differ}"
