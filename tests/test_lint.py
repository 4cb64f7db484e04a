"""gpdsl.lint: warnings about actuators that provably cannot bend a joint (issue 10,
item 1), their locations, the CLI, and the physics that justifies each rule."""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl
import gpdsl.strategies as gs
from gpdsl.cli import main
from gpdsl.errors import DslTypeError, DslWarning
from gpdsl.lint import warnings
from gpdsl.syntax import ast as A
from gpdsl.syntax.parser import load, parse
from gpdsl.syntax.printer import format
from gpdsl.types import check
from tests.conftest import examples

ROOT = Path(__file__).resolve().parent.parent

# The README's old example: its springs lie along its bones.
INCHWORM = """\
creature inchworm {
    bone head (0.0, 50.0) -> (100.0, 50.0)
    bone body (100.0, 50.0) -> (200.0, 50.0) mass 2.0
    bone tail (200.0, 50.0) -> (300.0, 50.0)
    joint neck head.end body.start limit -60.0 60.0
    joint hip body.end tail.start
    spring front head.mid body.mid stiffness 400.0
    spring back body.mid tail.mid
    claw fore head.start
    claw hind tail.end
    floor friction 0.9
}
"""

# Contract and stretch both springs, claws left alone (see test_physics_*).
PUMP = """
sequence pump for inchworm every 0.1 {
    front.contract back.stretch nop nop front.stretch back.contract nop nop
}
"""

# The same two springs with the body bent at the neck: they work.
BENT = INCHWORM.replace("(100.0, 50.0) -> (200.0, 50.0)", "(100.0, 50.0) -> (180.0, 110.0)") \
    .replace("(200.0, 50.0) -> (300.0, 50.0)", "(180.0, 110.0) -> (280.0, 110.0)")


def lint(text: str, filename: str = "c.gp") -> list[DslWarning]:
    return warnings(check(parse(text, filename=filename)))


def two_bones(extra: str, a: str = "(0.0, 20.0) -> (60.0, 20.0)",
              b: str = "(60.0, 20.0) -> (120.0, 20.0)") -> str:
    return (f"creature c {{\n    bone a {a}\n    bone b {b}\n    joint j a.end b.start\n"
            f"{extra}}}\n")


# --- the rules ------------------------------------------------------------------------


def test_inchworm_gives_exactly_its_two_springs_at_their_lines() -> None:
    found = lint(INCHWORM, "inchworm.gp")
    assert [(w.filename, w.line, w.column) for w in found] == [
        ("inchworm.gp", 7, 5), ("inchworm.gp", 8, 5)]
    assert found[0].message == (
        "spring 'front' spans the joint 'neck' in a straight line: its force passes "
        "through the pivot, so it cannot bend any joint (creature 'inchworm' lies flat, "
        "with no angular spring or motor to bend one first)")
    assert "spring 'back' spans the joint 'hip'" in found[1].message
    assert found[0].render().splitlines() == [
        f"inchworm.gp:7:5: warning: {found[0].message}",
        "        spring front head.mid body.mid stiffness 400.0",
        "        ^",
    ]


def test_spring_on_one_bone_warns() -> None:
    text = two_bones("    spring s a.start a.end\n")
    # The checker rejects it outright; lint says why it is useless anyway.
    with pytest.raises(DslTypeError, match="joins two points of bone 'a'"):
        check(parse(text))
    (w,) = warnings(parse(text))
    assert w.message == "spring 's' joins two points of the bone 'a': it cannot bend any joint"
    assert (w.line, w.column) == (5, 5)


@pytest.mark.parametrize("anchors, message", [
    ("a.end b.mid", "spring 's' is anchored at the pivot of the joint 'j', so its length "
                    "is fixed by the bone 'b': it cannot bend any joint"),
    ("a.mid b.start", "spring 's' is anchored at the pivot of the joint 'j', so its length "
                      "is fixed by the bone 'a': it cannot bend any joint"),
    ("a.end b.start", "spring 's' joins the two sides of the joint 'j': its ends never "
                      "move apart, so it cannot bend any joint"),
])
def test_spring_at_a_pivot_warns_in_any_pose(anchors: str, message: str) -> None:
    # Bent, with a motor: the length is fixed whatever else happens.
    text = two_bones(f"    spring s {anchors} lengths 1.0 2.0 3.0\n    motor m j\n",
                     b="(60.0, 20.0) -> (90.0, 70.0)")
    assert [w.message for w in lint(text)] == [message]


def test_spring_across_a_bent_joint_does_not_warn() -> None:
    assert lint(BENT) == []
    assert lint(two_bones("    spring s a.mid b.mid\n", b="(60.0, 20.0) -> (100.0, 60.0)")) == []


@pytest.mark.parametrize("why, text", [
    # Each is a straight span that something else can bend first (module notes).
    ("tilted: falls on one end and folds",
     two_bones("    spring s a.mid b.mid\n", a="(0.0, 10.0) -> (60.0, 40.0)",
               b="(60.0, 40.0) -> (120.0, 70.0)")),
    ("standing up", two_bones("    spring s a.mid b.mid\n", a="(0.0, 0.0) -> (0.0, 60.0)",
                              b="(0.0, 60.0) -> (0.0, 120.0)")),
    ("a thicker bone lands first",
     two_bones("    spring s a.mid b.mid\n", a="(0.0, 20.0) -> (60.0, 20.0) radius 5.0")),
    ("an angular spring bends it", two_bones("    spring s a.mid b.mid\n    angular t j\n")),
    ("a motor bends it", two_bones("    spring s a.mid b.mid\n    motor m j\n")),
    ("the limit snaps the joint", two_bones("    spring s a.mid b.mid\n").replace(
        "a.end b.start", "a.end b.start limit 10.0 60.0")),
    ("a spring to another body slides it", two_bones(
        "    spring s a.mid b.mid\n    bone c (130.0, 20.0) -> (150.0, 20.0)\n"
        "    spring pull b.end c.start\n")),
])
def test_straight_spans_that_something_else_can_bend_do_not_warn(why: str, text: str) -> None:
    assert lint(text) == [], why


def test_spans_over_several_joints_and_folded_ones_warn() -> None:
    text = """\
creature worm {
    bone s1 (0.0, 2.0) -> (20.0, 2.0)
    bone s2 (20.0, 2.0) -> (40.0, 2.0)
    bone s3 (40.0, 2.0) -> (60.0, 2.0)
    bone back (40.0, 2.0) -> (56.0, 2.0)
    joint a s1.end s2.start
    joint b s2.end s3.start
    joint fold s3.start back.start
    spring long s1.mid s3.mid
    spring folded s3.end back.end
    claw c1 s1.start
}
"""
    found = lint(text)
    assert [w.line for w in found] == [9, 10]
    assert found[0].message.startswith(
        "spring 'long' spans the joints 'a' and 'b' in a straight line: its force passes "
        "through their pivots")
    assert found[1].message.startswith(
        "spring 'folded' lies folded along the straight line of the joint 'fold'")


def test_the_adversarial_snake_with_angular_springs_does_not_warn() -> None:
    # Its spring s1.mid -> s4.mid spans three joints straight, but the angular
    # springs bend them, and then the spring pulls.
    snake = load(str(ROOT / "tests" / "data" / "adversarial.gp")).creature("snake")
    assert snake is not None and any(isinstance(p, A.Spring) for p in snake.body)
    assert warnings(A.Module((snake,))) == []


def test_creature_warnings() -> None:
    flat = "creature f {\n    bone a (0.0, 5.0) -> (50.0, 5.0)\n    claw k a.end\n}\n"
    (w,) = lint(flat)
    assert (w.line, w.column) == (1, 1)
    assert w.message == ("creature 'f' lies flat and has no spring, angular spring or motor: "
                         "nothing can bend it, so no controller can make it move")
    # A tilted one can fall over and its claw decides where: no warning.
    assert lint(flat.replace("(50.0, 5.0)", "(50.0, 30.0)")) == []
    (w,) = lint("creature g {\n    bone a (0.0, 5.0) -> (50.0, 30.0)\n}\n")
    assert w.message == ("creature 'g' has no spring, claw, angular spring or motor: every "
                         "controller plays it the same way")


@pytest.mark.parametrize("path", sorted([*ROOT.glob("creatures/*.gp"),
                                         *ROOT.glob("tests/data/*.gp")]), ids=lambda p: p.name)
def test_example_and_test_creatures_give_no_warning(path: Path) -> None:
    assert warnings(check(load(str(path)))) == []


def test_warning_without_a_line_renders_like_an_error_without_one() -> None:
    assert DslWarning("m", "f.gp").render() == "f.gp: warning: m"
    assert str(DslWarning("m", "f.gp", 2, 3)) == "f.gp:2:3: warning: m"


def _flatten(creature: A.Creature) -> A.Creature:
    """The same creature with every bone moved onto one horizontal line (joints
    still touch), so the straight-span rule fires; random creatures rarely lie flat."""
    h = creature.parts(A.Bone)[0].start[1]
    body = tuple(dataclasses.replace(p, start=(p.start[0], h), end=(p.end[0], h))
                 if isinstance(p, A.Bone) else p for p in creature.body)
    return dataclasses.replace(creature, body=body)


@settings(max_examples=examples(300))
@given(st.one_of(gs.creatures(), gs.creatures().map(_flatten)))
def test_warnings_never_raise_and_point_at_declarations(creature: A.Creature) -> None:
    assert all(w.line == 0 for w in warnings(A.Module((creature,))))  # no positions: no lines
    text = format(A.Module((creature,)))
    module = check(parse(text, filename="gen.gp"))
    lines = text.splitlines()
    decls = {(creature.pos.line, creature.pos.column)
             for creature in module.creatures if creature.pos is not None}
    decls |= {(p.pos.line, p.pos.column) for c in module.creatures for p in c.body
              if p.pos is not None}
    for w in warnings(module):
        assert (w.line, w.column) in decls
        keyword = lines[w.line - 1][w.column - 1:].split()[0]
        assert keyword in ("spring", "creature")
        name = lines[w.line - 1][w.column - 1:].split()[1]
        assert f"'{name}'" in w.message


# --- the physics agrees -----------------------------------------------------------------


def _bend(text: str, seconds: float = 2.0) -> dict[str, float]:
    """The largest change (degrees) of every joint's angle while ``pump`` plays."""
    module = check(parse(text + PUMP))
    creature = module.creature("inchworm")
    result = gpdsl.evaluate(creature, module.find("pump"), seconds, trajectory=True)
    assert not result.exploded
    trajectory = result.trajectory
    worst = {j["name"]: 0.0 for j in trajectory["joints"]}
    for frame in trajectory["frames"]:
        for j in trajectory["joints"]:
            turned = frame["bones"][j["b"]][2] - frame["bones"][j["a"]][2]
            worst[j["name"]] = max(worst[j["name"]], abs(math.degrees(turned)))
    return worst


def test_physics_a_warned_spring_does_not_bend_its_joint() -> None:
    # The inchworm falls, lands and pumps both springs: its joints stay straight.
    assert lint(INCHWORM)
    bend = _bend(INCHWORM)
    assert max(bend.values()) < 1e-6, bend


def test_physics_the_same_springs_bend_a_bent_body() -> None:
    assert lint(BENT) == []
    bend = _bend(BENT)
    assert bend["neck"] > 1.0 and bend["hip"] > 1.0, bend


def test_physics_a_tilted_straight_span_bends_so_it_is_not_warned() -> None:
    # Why the straight-span rule asks for a flat body: drawn tilted, the same
    # chain falls on one end, folds, and then the springs bend it further.
    tilted = INCHWORM.replace("(0.0, 50.0) -> (100.0, 50.0)", "(0.0, 10.0) -> (100.0, 30.0)") \
        .replace("(100.0, 50.0) -> (200.0, 50.0)", "(100.0, 30.0) -> (200.0, 50.0)") \
        .replace("(200.0, 50.0) -> (300.0, 50.0)", "(200.0, 50.0) -> (300.0, 70.0)")
    assert lint(tilted) == []
    bend = _bend(tilted)
    assert max(bend.values()) > 5.0, bend


# --- gpdsl check ------------------------------------------------------------------------


def _console_script() -> str:
    found = Path(sys.executable).with_name("gpdsl")
    return str(found) if found.exists() else (shutil.which("gpdsl") or "gpdsl")


def test_gpdsl_check_prints_warnings_with_a_caret_and_exits_0(tmp_path: Path) -> None:
    (tmp_path / "inchworm.gp").write_text(INCHWORM)
    env = {k: v for k, v in os.environ.items() if k not in ("FORCE_COLOR", "NO_COLOR")}
    done = subprocess.run([_console_script(), "check", "inchworm.gp"], cwd=tmp_path,
                          capture_output=True, text=True, env=env, timeout=60)
    assert done.returncode == 0, done.stderr
    err = done.stderr.splitlines()
    assert err[0].startswith("inchworm.gp:7:5: warning: spring 'front' spans the joint 'neck'")
    assert err[1] == "        spring front head.mid body.mid stiffness 400.0"
    assert err[2] == "        ^"
    assert err[3].startswith("inchworm.gp:8:5: warning: spring 'back'")
    assert "\x1b[" not in done.stderr  # not a terminal: no colour
    assert done.stdout == "1 file(s) ok, 2 warnings\n"


def test_gpdsl_check_counts_warnings_beside_failures(tmp_path: Path, capsys) -> None:
    worm, bad, fine = tmp_path / "worm.gp", tmp_path / "bad.gp", tmp_path / "fine.gp"
    worm.write_text(INCHWORM)
    bad.write_text("creature")
    fine.write_text(BENT)
    assert main(["check", str(fine)]) == 0
    assert capsys.readouterr().out == "1 file(s) ok\n"
    assert main(["check", str(worm), str(bad)]) == 1
    err = capsys.readouterr().err
    assert err.count(": warning: ") == 2
    assert err.rstrip().endswith("1 of 2 file(s) failed, 2 warnings")
    # -q keeps the warnings, drops the summary
    assert main(["check", "-q", str(worm)]) == 0
    out = capsys.readouterr()
    assert out.out == "" and out.err.count(": warning: ") == 2


def test_gpdsl_check_paints_the_warning_yellow_on_a_terminal(tmp_path: Path, capsys,
                                                             monkeypatch) -> None:
    (tmp_path / "worm.gp").write_text(INCHWORM)
    monkeypatch.delenv("NO_COLOR", raising=False)
    monkeypatch.setenv("FORCE_COLOR", "1")
    assert main(["check", str(tmp_path / "worm.gp")]) == 0
    assert ": \x1b[1;33mwarning\x1b[0m: spring 'front'" in capsys.readouterr().err
