"""`gpdsl run`: every example plays; mistakes are located DslErrors, exit 1, no traceback."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from gpdsl.cli import main
from tests.world_support import CREATURES, EXAMPLES, ROOT, example

TWO = """\
creature one {
    bone a (0.0, 0.0) -> (10.0, 0.0)
    bone b (10.0, 0.0) -> (20.0, 0.0)
    joint j a.end b.start
    spring s a.mid b.mid
}

creature two {
    bone a (0.0, 0.0) -> (10.0, 0.0)
    bone b (10.0, 0.0) -> (20.0, 0.0)
    joint j a.end b.start
    spring t a.mid b.mid
}

sequence hop for one every 0.2 {
    s.contract s.stretch
}

controller think for two {
    t = angle(j) / 10.0
}
"""


def _cases() -> list[tuple[str, str]]:
    return [(name, ctl.name) for name in EXAMPLES for ctl in example(name).controllers]


@pytest.mark.parametrize(("name", "controller"), _cases())
def test_every_example_controller_runs(name: str, controller: str, capsys) -> None:
    path = os.path.join(CREATURES, f"{name}.gp")
    assert main(["run", path, "--creature", name, "--controller", controller,
                 "--seconds", "10", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["creature"] == name and out["controller"] == controller
    assert out["exploded"] is False and out["steps"] == 1200
    if name == "walker":
        assert out["distance"] > 0


def test_run_subprocess_prints_fitness() -> None:
    path = os.path.join(CREATURES, "walker.gp")
    proc = subprocess.run([sys.executable, "-m", "gpdsl.cli", "run", path, "--controller",
                           "march", "--seconds", "2"], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0] == "walker / march"
    assert lines[1].startswith("fitness: ")
    assert lines[2].startswith("distance: ") and lines[2].endswith("cm in 2 s")
    assert lines[3] == "exploded: no"
    assert lines[4].startswith("behaviour: height 0.") and "contact 0." in lines[4]


@pytest.fixture
def two(tmp_path: Path) -> Path:
    path = tmp_path / "two.gp"
    path.write_text(TWO)
    return path


@pytest.mark.parametrize(("args", "where", "message"), [
    # A name the user typed that resolves to nothing is reported at what they typed,
    # with the names that exist, not at some declaration of the file.
    (["--controller", "nope"], "--controller nope", "no controller 'nope' in {two} "
                                                    "(controllers there: 'hop', 'think')"),
    (["--controller", "thnik"], "--controller thnik", "no controller 'thnik' in {two}; "
                                                      "did you mean 'think'?"),
    (["--controller", "one"], "--controller one", "'one' is a creature, not a controller"),
    (["--controller", "hop", "--creature", "three"], "--creature three",
     "no creature 'three' in {two} (creatures there: 'one', 'two')"),
    (["--controller", "hop", "--creature", "think"], "--creature think",
     "no creature 'think' in {two}"),
])
def test_unknown_names_are_reported_where_they_were_typed(
        two: Path, args: list[str], where: str, message: str) -> None:
    proc = subprocess.run(["gpdsl", "run", str(two), *args], capture_output=True, text=True,
                          cwd=two.parent, timeout=120)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr
    assert proc.stderr.startswith(f"{where}: error: {message.format(two=two)}"), proc.stderr


@pytest.mark.parametrize(("args", "where", "message"), [
    (["--controller", "hop", "--creature", "two"], "15:1",
     "sequence 'hop' is written for creature 'one', not 'two'"),
    (["--controller", "think", "--creature", "one"], "19:1",
     "controller 'think' is written for creature 'two', not 'one'"),
    ([":think", "--creature", "one"], "19:1",
     "controller 'think' is written for creature 'two', not 'one'"),
])
def test_mismatches_are_located_at_the_declaration(
        two: Path, args: list[str], where: str, message: str) -> None:
    spec = str(two) + args[0] if args[0].startswith(":") else str(two)
    rest = args[1:] if args[0].startswith(":") else args
    proc = subprocess.run(["gpdsl", "run", spec, *rest], capture_output=True, text=True,
                          cwd=two.parent, timeout=120)
    assert proc.returncode == 1
    assert "Traceback" not in proc.stderr
    assert proc.stderr.startswith(f"{two}:{where}: error: {message}")
    assert "^" in proc.stderr  # the source line and a caret


def test_errors_in_the_file_itself(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.gp"
    bad.write_text(TWO.replace("angle(j)", "angle(a)"))
    assert main(["run", str(bad), "--controller", "think"]) == 1
    err = capsys.readouterr().err
    assert f"{bad}:20:9:" in err and "angle expects a joint" in err


def test_the_right_pair_runs(two: Path, capsys) -> None:
    assert main(["run", str(two), "--controller", "think", "--seconds", "0.5"]) == 0
    assert "exploded: no" in capsys.readouterr().out


@pytest.mark.parametrize("seconds", ["0", "-1", "nan", "inf", "abc", "4000"])
def test_bad_seconds_is_a_usage_error(two: Path, seconds: str, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["run", str(two), "--controller", "hop", "--seconds", seconds])
    assert exc.value.code == 2
    assert "seconds" in capsys.readouterr().err


def test_run_checks_the_physics_after_every_step_and_says_why(capsys) -> None:
    adversarial = os.path.join(ROOT, "tests", "data", "adversarial.gp")
    # The hopper's glitch tears a joint between two of evolution's regular checks;
    # a single `gpdsl run` checks every step, scores it the penalty and says why.
    assert main(["run", adversarial, "--controller", "glitch"]) == 0
    out, err = capsys.readouterr()
    assert "fitness: -1,000,000.0 cm" in out and "exploded: yes" in out
    assert "invalid: joint: joint 'hip' came" in out
    # Springs stiffer than the time step integrates are clamped, and the run says so.
    assert "note: spring 'kick': stiffness 20000 is more than the time step" in err
    assert main(["run", adversarial, "--controller", "fell"]) == 0
    out, _ = capsys.readouterr()
    assert "exploded: no" in out and "invalid:" not in out


def test_creature_plays_a_controller_on_another_body_of_its_shape(tmp_path: Path) -> None:
    """Issue 19, item 12: --creature FILE:NAME (or a NAME of the same file) plays the
    controller on another creature whose active components it fits: here the
    walker with a back three times as heavy, where trot barely moves."""
    walker = (Path(CREATURES) / "walker.gp").read_text()
    body = walker[walker.index("creature walker {"):]
    body = body[:body.index("\n}\n") + 3]
    heavy = body.replace("creature walker {", "creature heavy {").replace(
        "bone back (0.0, 32.0) -> (80.0, 32.0)", "bone back (0.0, 32.0) -> (80.0, 32.0) mass 3.0")
    (tmp_path / "heavy.gp").write_text(heavy)
    (tmp_path / "both.gp").write_text(walker + "\n" + heavy)
    trot = f"{CREATURES}/walker.gp:trot"

    def run(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", "gpdsl", "run", *args],
                              capture_output=True, text=True, cwd=tmp_path, timeout=120)

    import gpdsl

    m = gpdsl.check(gpdsl.parse(heavy + "\n" + gpdsl.format(
        gpdsl.check(gpdsl.load(f"{CREATURES}/walker.gp")).find("trot")).replace(
        "for walker", "for heavy")))
    want = gpdsl.evaluate(m.creature("heavy"), m.controllers[0]).fitness
    for args in ((trot, "--creature", "heavy.gp:heavy"),
                 ("both.gp:trot", "--creature", "heavy")):
        done = run(*args)
        assert done.returncode == 0, done.stderr
        lines = done.stdout.splitlines()
        assert lines[0] == "heavy / trot" and want < 200.0
        assert lines[1].startswith(f"fitness: {want:,.1f} cm")
    march = run(f"{CREATURES}/walker.gp:march", "--creature", "heavy.gp:heavy")
    assert march.returncode == 0 and march.stdout.startswith("heavy / march")
    worm = run(trot, "--creature", f"{ROOT}/benchmarks/creatures/worm.gp:worm")
    assert worm.returncode == 1 and "Traceback" not in worm.stderr
    assert "controller 'trot' does not fit creature 'worm': controller 'trot' gives no " \
           "tree for angular spring 'a1'" in worm.stderr
    missing = run(trot, "--creature", "heavy.gp:hevy")
    assert missing.returncode == 1 and "did you mean 'heavy'?" in missing.stderr
