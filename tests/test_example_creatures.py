"""The larger example creature and the held-out benchmark creatures.

``creatures/quadruped.gp`` is the example with knees: at least 8 bones, a knee
(a joint between two bones, neither of them the back) in every leg, at least
10 active components, and a hand-written tree controller and sequence that
each walk it well forward. ``benchmarks/creatures/*.gp`` are bodies kept out of
the examples (see that folder's README): each has a hand-written tree
controller and sequence that move it forward.

Every controller is played with the strict checks (the guard after every
physics step) and its recorded trajectory audited; each must reach a distance a
little below what it measured when written (80% of it; the measurements are in
the files' comments and in benchmarks/creatures/README.md).
"""

from __future__ import annotations

from pathlib import Path

import pytest

import gpdsl
from gpdsl.lint import warnings
from gpdsl.syntax import ast as A
from gpdsl.world.audit import audit_result

ROOT = Path(__file__).resolve().parent.parent
QUADRUPED = ROOT / "creatures" / "quadruped.gp"
BENCHMARKS = ROOT / "benchmarks" / "creatures"

#: cm in 10 s measured with `gpdsl run FILE:NAME` when each was written.
MEASURED = {
    ("creatures/quadruped.gp", "trot"): 1370.3,
    ("creatures/quadruped.gp", "amble"): 1198.5,
    ("benchmarks/creatures/ring.gp", "roll"): 1470.2,
    ("benchmarks/creatures/ring.gp", "tumble"): 2006.7,
    ("benchmarks/creatures/longlegs.gp", "trot"): 1237.1,
    ("benchmarks/creatures/longlegs.gp", "stride"): 1141.4,
    ("benchmarks/creatures/worm.gp", "crawl"): 464.7,
    ("benchmarks/creatures/worm.gp", "wave"): 153.9,
}
#: What a controller must still reach, as a fraction of its measured distance.
FRACTION = 0.8
#: The least each benchmark's hand-written controllers were asked to reach.
FLOOR = {"ring.gp": 200.0, "longlegs.gp": 200.0, "worm.gp": 50.0}


def _module(path: Path) -> A.Module:
    return gpdsl.check(gpdsl.load(str(path)))


def _where(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def _knees(creature: A.Creature, back: str) -> list[A.Joint]:
    return [j for j in creature.parts(A.Joint) if back not in (j.a.bone, j.b.bone)]


def _assert_legs_have_knees(creature: A.Creature, back: str) -> None:
    """Every foot (a claw's bone) hangs from the back by a hip and a knee: the
    foot's bone meets another non-back bone at a knee, and that bone meets the
    back at a hip."""
    knees = _knees(creature, back)
    hips = {j.b.bone if j.a.bone == back else j.a.bone
            for j in creature.parts(A.Joint) if back in (j.a.bone, j.b.bone)}
    feet = {c.at.bone for c in creature.parts(A.Claw)}
    assert len(feet) >= 4, feet
    for foot in feet:
        assert foot not in hips, f"{foot} hangs straight from the back: no knee"
        upper = [j.a.bone if j.b.bone == foot else j.b.bone
                 for j in knees if foot in (j.a.bone, j.b.bone)]
        assert len(upper) == 1 and upper[0] in hips, (foot, upper)
    assert len(knees) >= 4


# --- the bodies ---------------------------------------------------------------------

def test_the_quadruped_has_8_bones_a_knee_in_each_leg_and_10_active_components() -> None:
    creature = _module(QUADRUPED).creature("quadruped")
    assert creature is not None
    assert len(creature.parts(A.Bone)) >= 8
    _assert_legs_have_knees(creature, "back")
    assert len(creature.active) >= 10
    # walker.gp's conventions: slippery feet, and the claws at the feet
    for claw in creature.parts(A.Claw):
        bone = next(b for b in creature.parts(A.Bone) if b.name == claw.at.bone)
        assert bone.friction == 0.3 and claw.at.where == "end"


def test_the_benchmark_bodies_are_what_their_readme_says() -> None:
    ring = _module(BENCHMARKS / "ring.gp").creature("ring")
    assert ring is not None
    bones = [b.name for b in ring.parts(A.Bone)]
    assert len(bones) == 6 and not ring.parts(A.Claw)
    # a closed loop: every bone's end is jointed to the next bone's start
    ends = {(j.a.bone, j.a.where, j.b.bone, j.b.where) for j in ring.parts(A.Joint)}
    for i, name in enumerate(bones):
        assert (name, "end", bones[(i + 1) % 6], "start") in ends
    assert len(ring.parts(A.Spring)) >= 3

    longlegs = _module(BENCHMARKS / "longlegs.gp").creature("longlegs")
    quadruped = _module(QUADRUPED).creature("quadruped")
    assert longlegs is not None and quadruped is not None
    _assert_legs_have_knees(longlegs, "back")
    assert len(longlegs.active) == 12

    def proportions(c: A.Creature) -> tuple[float, float]:
        bone = {b.name: b for b in c.parts(A.Bone)}
        return (abs(bone["back"].end[0] - bone["back"].start[0]), bone["back"].start[1])

    assert proportions(longlegs) != proportions(quadruped)
    back, height = proportions(longlegs)
    assert height > back  # legs longer than the back

    worm = _module(BENCHMARKS / "worm.gp").creature("worm")
    assert worm is not None
    assert len(worm.parts(A.Bone)) == 5 and not worm.parts(A.Claw)
    assert len({b.friction for b in worm.parts(A.Bone)}) > 1  # friction differences
    assert worm.active


@pytest.mark.parametrize("path", [QUADRUPED, *sorted(BENCHMARKS.glob("*.gp"))], ids=_where)
def test_the_files_check_clean_and_are_canonical(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    module = _module(path)
    assert warnings(module) == []
    assert gpdsl.format(gpdsl.parse(text)) == text
    # one hand-written tree controller and one sequence per creature
    for creature in module.creatures:
        kinds = sorted(type(c).__name__ for c in module.controllers
                       if c.creature == creature.name)
        assert kinds == ["Controller", "Sequence"], (creature.name, kinds)


def test_every_benchmark_file_is_measured() -> None:
    listed = {where for where, _ in MEASURED}
    assert {_where(p) for p in BENCHMARKS.glob("*.gp")} | {_where(QUADRUPED)} == listed
    for (where, _), cm in MEASURED.items():
        name = Path(where).name
        if name in FLOOR:
            assert cm * FRACTION >= FLOOR[name], where


# --- the controllers ----------------------------------------------------------------

@pytest.mark.parametrize(("where", "name"), sorted(MEASURED), ids=lambda x: str(x))
def test_each_hand_written_controller_moves_its_creature_forward(where: str,
                                                                 name: str) -> None:
    module = _module(ROOT / where)
    ctl = module.find(name)
    assert isinstance(ctl, (A.Controller, A.Sequence)), name
    creature = module.creature(ctl.creature)
    assert creature is not None
    if isinstance(ctl, A.Controller):
        # reactive: the trees read the world
        assert gpdsl.compile(ctl, creature).sensors
    result = gpdsl.evaluate(creature, ctl, strict=True, trajectory=True)
    assert result.invalid is None, (name, result.why)
    assert audit_result(result, creature) == [], name
    assert result.distance >= FRACTION * MEASURED[(where, name)], (name, result.distance)
