"""`gpdsl play`: an HTML player and a GIF for every example, exact GIF frame counts,
run-directory specs, and every mistake a located error (exit 1, no traceback)."""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image

from gpdsl.cli import main
from gpdsl.show.gif import _durations, frame_count, gif_bytes
from gpdsl.show.scene import scene
from gpdsl.world.simulate import evaluate
from tests.conftest import examples
from tests.show_support import CREATURES, EXAMPLES, embedded_scene, example, external_refs

CASES = [(name, ctl.name, type(ctl).__name__) for name in EXAMPLES
         for ctl in example(name).controllers]


def test_every_example_has_a_tree_controller_and_a_sequence() -> None:
    for name in EXAMPLES:
        kinds = {k for n, _, k in CASES if n == name}
        assert kinds == {"Controller", "Sequence"}, name


@pytest.mark.parametrize(("name", "controller", "kind"), CASES)
def test_play_writes_a_player_and_a_gif(name: str, controller: str, kind: str,
                                        tmp_path: Path, capsys) -> None:
    out = tmp_path / f"{name}-{controller}"
    assert main(["play", os.path.join(CREATURES, f"{name}.gp"), "--creature", name,
                 "--controller", controller, "--seconds", "2", "--fps", "10",
                 "--size", "160x90", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"{out}.html" in printed and f"{out}.gif (21 frames at 10 fps" in printed

    with Image.open(f"{out}.gif") as im:
        assert im.format == "GIF" and im.size == (160, 90)
        assert im.n_frames == frame_count(2.0, 10) == 21
        assert im.info.get("loop") == 0

    page = Path(f"{out}.html").read_text(encoding="utf-8")
    assert external_refs(page) == []
    assert "http://" not in page and "https://" not in page
    assert not re.search(r"<script[^>]*\bsrc\s*=", page, re.I)
    sc = embedded_scene(page)
    assert sc["creature"] == name and sc["controller"] == controller
    assert len(sc["frames"]["t"]) == 121  # 2 s at 60 frames per second, both ends
    assert sc["genome"] == ("tree" if kind == "Controller" else "sequence")
    ctl = example(name).find(controller)
    if kind == "Sequence":
        assert page.count('class="gp-op"') == len(ctl.codes)
        assert all(op is not None for op in sc["frames"]["op"][1:])
    else:
        assert page.count('class="gp-comp"') == len(ctl.assigns)
    # every control the issue asks for is on the page
    for needle in ('id="gp-play"', 'type="range"', 'id="gp-speed"', 'value="0.25"',
                   'value="4"', 'id="gp-readout"', "<canvas"):
        assert needle in page


def _traj_scene(seconds: float) -> dict:
    m = example("figure61")
    r = evaluate(m.creature("figure61"), m.find("inch"), seconds, trajectory=True)
    return scene(r.trajectory, m.creature("figure61"))


_SCENES: dict[float, dict] = {}


@settings(max_examples=examples(60))
@given(seconds=st.sampled_from([0.0, 1 / 60, 0.1, 0.35, 1.0, 2.5]),
       fps=st.floats(0.5, 50.0) | st.sampled_from([1.0, 12.5, 15.0, 24.0, 30.0, 50.0]))
def test_gif_frame_count_is_round_seconds_times_fps_plus_one(seconds: float, fps: float) -> None:
    sc = _SCENES.get(seconds)
    if sc is None:
        sc = _SCENES[seconds] = _traj_scene(seconds)
    with Image.open(io.BytesIO(gif_bytes(sc, fps, (32, 18)))) as im:
        n = im.n_frames
        total = 0
        for k in range(n):
            im.seek(k)
            total += im.info["duration"]
    assert n == frame_count(sc["seconds"], fps) == round(seconds * fps) + 1
    # whole centiseconds, but no drift: within one centisecond of n / fps overall
    # (each delay is at least 2 cs, which only matters below 1 cs per frame)
    assert abs(total - n * 1000 / fps) <= 10


@settings(max_examples=examples(500))
@given(n=st.integers(1, 400), fps=st.floats(0.5, 50.0))
def test_gif_delays_add_up_to_the_animation_time(n: int, fps: float) -> None:
    d = _durations(n, fps)
    assert len(d) == n and all(x % 10 == 0 and x >= 20 for x in d)
    assert abs(sum(d) - n * 1000 / fps) <= 10


def test_a_still_picture_still_gets_every_frame() -> None:
    # Nothing moves, the clock and the progress bar are too small to differ: only
    # the parity pixel keeps Pillow from merging neighbouring frames.
    traj = _traj_scene(2.5)
    still = {k: [v[0]] * len(v) for k, v in traj["frames"].items()}
    sc = dict(traj, frames=still)
    with Image.open(io.BytesIO(gif_bytes(sc, 50, (32, 18)))) as im:
        assert im.n_frames == 126
        im.seek(0)
        a = im.convert("RGB")
        im.seek(1)
        b = im.convert("RGB")
    diff = [(x, y) for x in range(32) for y in range(18)
            if a.getpixel((x, y)) != b.getpixel((x, y))]
    assert (31, 0) in diff
    pa, pb = a.getpixel((31, 0)), b.getpixel((31, 0))
    assert max(abs(u - v) for u, v in zip(pa, pb)) == 1  # one shade: invisible


def test_exploded_animation_gif_stops_where_the_trajectory_stops() -> None:
    traj = _traj_scene(1.0)
    short = dict(traj, seconds=0.5, frames={k: v[:31] for k, v in traj["frames"].items()})
    with Image.open(io.BytesIO(gif_bytes(short, 10, (64, 36)))) as im:
        assert im.n_frames == 6


def test_out_with_a_gif_suffix_and_no_html(tmp_path: Path) -> None:
    out = tmp_path / "walker.gif"
    assert main(["play", os.path.join(CREATURES, "walker.gp"), "--controller", "trot",
                 "--seconds", "0.5", "--fps", "4", "--size", "64x36", "--no-html",
                 "--out", str(out)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["walker.gif"]  # no temp files left
    with Image.open(out) as im:
        assert im.n_frames == 3
    plain = tmp_path / "plain"
    plain.write_bytes(b"")  # what open() makes under this umask (mkstemp's is 0600)
    assert out.stat().st_mode & 0o777 == plain.stat().st_mode & 0o777


def test_default_out_is_creature_and_controller(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["play", os.path.join(CREATURES, "crank.gp"), "--controller", "roll",
                 "--seconds", "0.2", "--no-gif"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["crank-roll.html"]


ONE = """\
creature solo {
    bone a (0.0, 0.0) -> (10.0, 0.0)
    bone b (10.0, 0.0) -> (20.0, 0.0)
    joint j a.end b.start
    spring s a.mid b.mid
}
sequence hop for solo every 0.2 { s.contract s.stretch }
"""


def test_a_file_with_one_controller_needs_no_controller_option(tmp_path: Path) -> None:
    src = tmp_path / "solo.gp"
    src.write_text(ONE)
    assert main(["play", str(src), "--seconds", "0.5", "--no-gif",
                 "--out", str(tmp_path / "x")]) == 0
    assert (tmp_path / "x.html").exists()


def test_file_colon_name_names_the_controller(tmp_path: Path) -> None:
    out = tmp_path / "m"
    assert main(["play", f"{CREATURES}/walker.gp:march", "--seconds", "0.2", "--no-gif",
                 "--out", str(out)]) == 0
    assert embedded_scene(Path(f"{out}.html").read_text())["controller"] == "march"
    assert main(["play", f"{CREATURES}/walker.gp:march", "--controller", "trot",
                 "--no-gif", "--out", str(out)]) == 1


@pytest.mark.parametrize(("argv", "message"), [
    (["--controller", "nope"], "no controller 'nope'"),
    ([], "2 controllers to choose from (trot, march)"),
    (["--controller", "trot", "--creature", "ghost"], "no creature 'ghost'"),
    (["--controller", "trot", "--no-html", "--no-gif"], "leave nothing to write"),
    (["--controller", "trot", "--out", "/nonexistent-dir/x"], "no such directory"),
])
def test_play_mistakes_are_errors(argv: list[str], message: str, capsys) -> None:
    assert main(["play", os.path.join(CREATURES, "walker.gp"), *argv]) == 1
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


@pytest.mark.parametrize("option", [["--size", "10x10"], ["--size", "big"], ["--fps", "0"],
                                    ["--fps", "60"], ["--fps", "nan"], ["--seconds", "-1"]])
def test_bad_option_values_are_usage_errors(option: list[str], capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["play", os.path.join(CREATURES, "walker.gp"), "--controller", "trot", *option])
    assert exc.value.code == 2
    assert "error: argument" in capsys.readouterr().err


def test_syntax_error_is_located_without_traceback(tmp_path: Path) -> None:
    bad = tmp_path / "bad.gp"
    bad.write_text("creature c {\n    bone a (0.0, 0.0) -> \n}\n")
    proc = subprocess.run([sys.executable, "-m", "gpdsl.cli", "play", str(bad)],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 1
    assert re.search(r"bad\.gp:3:1: error: ", proc.stderr), proc.stderr
    assert "Traceback" not in proc.stderr
    assert list(tmp_path.iterdir()) == [bad]
