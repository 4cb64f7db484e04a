"""`gpdsl play`: an HTML player and a GIF for every example, exact GIF frame counts,
run-directory specs, and every mistake a located error (exit 1, no traceback)."""

from __future__ import annotations

import io
import math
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
from gpdsl.show.gif import _durations, frame_count, gif_bytes, render_frames, ruler_labels
from gpdsl.show.scene import (MOTOR_COLORS, STATE_COLORS, STYLE, claw_radii, display_cm,
                              ring_radius, scene, view_scale, world_point)
from gpdsl.world.simulate import evaluate
from tests.conftest import examples
from tests.show_support import (CREATURES, EXAMPLES, colours_near, embedded_scene, example,
                                external_refs, joint_on_screen, on_screen, picture, rgb, still)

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
    ([], "4 controllers to choose from ('trot', 'march', 'pace', 'bound')"),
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


# --- issue 10: motors, shared anchors, the ruler ----------------------------------------

def _scene_of(name: str, controller: str, seconds: float) -> dict:
    m = example(name)
    r = evaluate(m.creature(name), m.find(controller), seconds, trajectory=True)
    return scene(r.trajectory, m.creature(name))


SIZE = (480, 270)
U = max(1.0, SIZE[1] / 360)  # one design pixel, in output pixels


def test_the_gif_draws_a_motor_unlike_an_angular_spring() -> None:
    sc = _scene_of("crank", "roll", 0.2)
    s = view_scale(sc["view"], *SIZE)
    r = ring_radius(0, U, s) * 1.5 + 3 * U  # the ring, its stroke and the arrowhead
    hub, hip = joint_on_screen(sc, "hub"), joint_on_screen(sc, "hip")
    assert math.dist(hub, hip) > 2 * r
    # both "stretch"/"forward": the same state index, which used to mean one colour
    im = picture(still(sc, kick=2, spin=2))
    at_hub, at_hip = colours_near(im, hub, r), colours_near(im, hip, r)
    assert at_hub.get(rgb(MOTOR_COLORS[2]), 0) > 10
    assert rgb(STATE_COLORS[2]) not in at_hub
    assert at_hip.get(rgb(STATE_COLORS[2]), 0) > 10 and rgb(MOTOR_COLORS[2]) not in at_hip
    # forward, off and reverse are three different pictures, not three colours of one
    shapes = []
    for spin in (0, 1, 2):
        near = picture(still(sc, spin=spin))
        shapes.append({(x, y) for x in range(int(hub[0] - r), int(hub[0] + r) + 1)
                       for y in range(int(hub[1] - r), int(hub[1] + r) + 1)
                       if near.getpixel((x, y)) == rgb(MOTOR_COLORS[spin])})
    reverse, off, forward = shapes
    assert reverse != forward and len(off) < min(len(reverse), len(forward))
    mirrored = {(round(2 * hub[0]) - x - 1, y) for x, y in forward}
    assert len(mirrored & reverse) > 0.5 * len(reverse)  # the same arrow, turned round


def test_the_gif_keeps_both_hips_and_both_feet_of_a_pair_visible() -> None:
    sc = _scene_of("walker", "trot", 0.2)
    s = view_scale(sc["view"], *SIZE)
    # front left contracted (red), front right stretched (blue): one point in 2D
    im = picture(still(sc, fl=0, fr=2, bl=2, br=0, fl_foot=1, fr_foot=0))
    for joint in ("fl_hip", "bl_hip"):
        near = colours_near(im, joint_on_screen(sc, joint), ring_radius(1, U, s) + 3 * U)
        assert near.get(rgb(STATE_COLORS[0]), 0) > 10, joint
        assert near.get(rgb(STATE_COLORS[2]), 0) > 10, joint
    # the released left foot's circle shows inside the gripping right foot's disc
    foot = next(c for c in sc["components"] if c["name"] == "fl_foot")
    p = on_screen(sc, world_point(sc["frames"]["bones"][0], foot["bone"], foot["at"]))
    inner = colours_near(im, p, claw_radii(0, U, s)[0] - 2.5 * U)  # inside any disc's edge
    assert inner.get(rgb(STYLE["claw_edge"]), 0) > 5
    assert inner.get(rgb(STYLE["claw_grip"]), 0) > 5


def test_the_gif_ruler_labels_are_never_cut_at_the_edges() -> None:
    sc = _scene_of("walker", "march", 3.0)
    w, h = SIZE
    drawn = 0
    for k in range(0, len(sc["frames"]["t"]), 3):
        for label, (x0, y0, x1, y1) in ruler_labels(sc, SIZE, k):
            drawn += 1
            assert 0 <= x0 < x1 <= w and 0 <= y0 < y1 <= h, (k, label)
    assert drawn > 100
    # and in the pixels: no label colour in the edge columns under the floor line
    floor = rgb(STYLE["floor"])
    top = math.ceil(h * (1 - sc["view"]["floor"]) + 10 * U)
    frames = render_frames(sc, 20.0, SIZE)
    assert len(frames) == 61
    for k, frame in enumerate(frames):
        im = frame.convert("RGB")
        for x in (0, 1, w - 2, w - 1):
            for y in range(top, h - math.ceil(4 * U)):
                assert im.getpixel((x, y)) == floor, (k, x, y)


def test_the_gif_clock_never_shows_minus_zero() -> None:
    sc = _scene_of("crank", "roll", 0.1)
    assert display_cm(-0.04) == "0.0 cm"
    # a centre of mass a hair behind the start: the HUD reads 0.0 cm, like the page
    frames = dict(sc["frames"], com=[[sc["start"] - 0.04, c[1]] for c in sc["frames"]["com"]])
    a = picture(still(dict(sc, frames=frames)))
    frames["com"] = [[sc["start"], c[1]] for c in sc["frames"]["com"]]
    b = picture(still(dict(sc, frames=frames)))
    hud = (0, 0, SIZE[0] // 2, SIZE[1] // 6)
    assert a.crop(hud).tobytes() == b.crop(hud).tobytes()
