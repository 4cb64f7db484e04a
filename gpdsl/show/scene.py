"""What the HTML player and the GIF writer both draw: one *scene* per animation.

The player (JavaScript, :mod:`gpdsl.show.player`) and the GIF writer (Pillow,
:mod:`gpdsl.show.gif`) are two renderers of the same data, so they must agree
on everything but the pixels. Everything they share is decided here, once, in
Python: the colours (:data:`STYLE`), the camera track (a moving average of the
centre of mass, so the view follows the creature without shaking with every
step), the extent of the view (so the creature fits in every frame), the spring
zig-zag, the motors' rotor glyph, the nested rings of components drawn at one
place, the distance marks (and which labels fit), and how distances read. The scene is plain JSON data;
the player receives it inline, the GIF writer reads the same dict.

Format ``gpdsl-scene/1`` (built by :func:`scene` from a ``gpdsl-trajectory/1``)::

    {"format", "creature", "controller", "genome", "frame_dt", "codes",
     "fitness", "distance", "exploded",
     "seconds": time of the last frame, (frames - 1) * frame_dt,
     "bones": [{"name", "a": [x, y], "b": [x, y], "r"}],       # body-local, cm
     "joints": [{"name", "bone": i, "at": [x, y]}],           # anchor, bone-local
     "components": [{"name", "kind", "states", "ring", ...geometry}],
                          # as in the trajectory, plus "ring" (see glyph_rings)
     "view": {"top", "half", "floor"},                        # see view_scale()
     "start": x of the centre of mass at t = 0,
     "frames": {"t": [...], "com": [[x, y]...], "cam": [x...],
                "bones": [[x, y, angle, x, y, angle, ...]...],
                "states": [[...]...], "held": [[...]...], "op": [...]},
     "style": STYLE}

Positions are rounded to 0.01 cm and angles to 1e-4 rad: invisible at any
screen size and it halves the page.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple

from gpdsl.console import cm
from gpdsl.syntax import ast as A

__all__ = ["STYLE", "STATE_COLORS", "MOTOR_COLORS", "scene", "view_scale", "tick_step",
           "spring_path", "world_point", "mark_label", "display_cm", "glyph_rings",
           "ring_radius", "claw_radii", "motor_glyph", "ruler", "Mark", "FORMAT",
           "CAMERA_WINDOW", "RING_STEP"]

FORMAT = "gpdsl-scene/1"

#: Colours of every renderer. State colours are indexed like ``ast.STATES``:
#: 0 contract / grip, 1 relax / release, 2 stretch. Motors have colours of their
#: own (0 reverse, 1 off, 2 forward) so that a motor never looks like an angular
#: spring at the same joint; "off" reuses the marks' grey, which keeps the GIF's
#: palette of colours and their blends within 256 entries.
STYLE: dict[str, Any] = {
    "background": "#f7f5f0",
    "floor": "#ddd5c4",
    "floor_line": "#6b6257",
    "marks": "#6b6257",
    "start": "#b8ad99",
    "bone": "#3d5a80",
    "bone_edge": "#1f3047",
    "joint": "#f7f5f0",
    "states": ["#e4572e", "#98a2ad", "#2e86de"],
    "motor": ["#d08c00", "#6b6257", "#7b2cbf"],
    "claw_grip": "#2a9d8f",
    "claw_edge": "#14514a",
    "com": "#c1121f",
    "text": "#2b2b2b",
}
STATE_COLORS: tuple[str, ...] = tuple(STYLE["states"])
MOTOR_COLORS: tuple[str, ...] = tuple(STYLE["motor"])

#: Seconds each side of a frame that the camera averages the centre of mass over.
CAMERA_WINDOW = 0.5
#: The floor line sits this fraction of the view height above the bottom edge.
FLOOR_FRACTION = 0.18
#: Room left around the creature, as a fraction of its extent.
MARGIN = 1.4
#: Anchors closer than this (cm) in the first frame count as one place.
SAME_PLACE = 1.0
#: Pixels of the 640x360 design between concentric glyphs that share a place
#: (the player's ``ringRadius`` and ``clawRadii`` have it written out).
RING_STEP = 4.0


def _r(x: float | None, nd: int) -> float:
    return 0.0 if x is None else round(float(x), nd)


def world_point(pose: Sequence[float], i: int, local: Sequence[float]) -> tuple[float, float]:
    """The world position of the bone-local point ``local`` of bone ``i`` in a frame
    whose flat pose is ``[x0, y0, a0, x1, y1, a1, ...]``."""
    x, y, a = pose[3 * i], pose[3 * i + 1], pose[3 * i + 2]
    c, s = math.cos(a), math.sin(a)
    return (x + c * local[0] - s * local[1], y + s * local[0] + c * local[1])


def _camera(xs: list[float], frame_dt: float) -> list[float]:
    """A centred moving average of ``xs`` over +-CAMERA_WINDOW s (edges clamped),
    computed with running sums so a long animation costs linear time."""
    n = len(xs)
    if n == 0:
        return []
    w = max(0, round(CAMERA_WINDOW / frame_dt))
    prefix = [0.0]
    for x in xs:
        prefix.append(prefix[-1] + x)
    out = []
    for k in range(n):
        lo, hi = max(0, k - w), min(n, k + w + 1)
        out.append(round((prefix[hi] - prefix[lo]) / (hi - lo), 2))
    return out


def _joint_anchors(traj: dict[str, Any], creature: A.Creature | None) -> list[dict[str, Any]]:
    """Where each joint is, as a point of its first bone (the trajectory names the
    joint's bones but not the shared point: that is in the creature's source)."""
    bones = traj["bones"]
    index = {b["name"]: i for i, b in enumerate(bones)}
    decl = {j.name: j for j in creature.parts(A.Joint)} if creature is not None else {}
    out = []
    for j in traj["joints"]:
        i = j["a"]
        at = [0.0, 0.0]
        jd = decl.get(j["name"])
        if jd is not None and jd.a.bone in index:
            i = index[jd.a.bone]
            s, e = bones[i]["start"], bones[i]["end"]
            at = {"start": s, "end": e}.get(jd.a.where, [(s[0] + e[0]) / 2, (s[1] + e[1]) / 2])
        out.append({"name": j["name"], "bone": i, "at": [_r(at[0], 3), _r(at[1], 3)]})
    return out


def glyph_rings(components: Sequence[dict[str, Any]], joints: Sequence[dict[str, Any]],
                pose: Sequence[float]) -> list[int]:
    """Each component's ring: how many glyphs of its sort (joint rings, claws) come
    before it at the same place in the pose ``pose``, 0 for the first or only one.

    In 2D the walker's left and right legs hang from one point, so their angular
    springs (and their claws) would be drawn on top of each other and the last
    one's colour would hide the other's. Renderers draw ring ``k`` larger by
    ``k * RING_STEP`` design pixels, as concentric rings that all stay visible.
    """
    placed: dict[str, list[tuple[float, float]]] = {"joint": [], "claw": []}
    out = []
    for comp in components:
        if comp["kind"] in ("angular", "motor"):
            j = joints[comp["joint"]]
            group, p = "joint", world_point(pose, j["bone"], j["at"])
        elif comp["kind"] == "claw":
            group, p = "claw", world_point(pose, comp["bone"], comp["at"])
        else:
            out.append(0)
            continue
        out.append(sum(1 for q in placed[group] if math.dist(p, q) < SAME_PLACE))
        placed[group].append(p)
    return out


def scene(traj: dict[str, Any], creature: A.Creature | None = None, *,
          fitness: float | None = None, distance: float | None = None,
          exploded: bool = False) -> dict[str, Any]:
    """The scene of a ``gpdsl-trajectory/1`` (``creature`` places the joints)."""
    frames = traj["frames"]
    nb = len(traj["bones"])
    t: list[float] = []
    com: list[list[float]] = []
    poses: list[list[float]] = []
    states: list[list[int]] = []
    held: list[list[int]] = []
    ops: list[int | None] = []
    last_pose = [0.0] * (3 * nb)
    last_com = [0.0, 0.0]
    for f in frames:
        pose = []
        for k, (x, y, a) in enumerate(f["bones"]):
            # A non-finite value (None in JSON) keeps the last sane one: drawn, not crashed.
            pose.append(last_pose[3 * k] if x is None else _r(x, 2))
            pose.append(last_pose[3 * k + 1] if y is None else _r(y, 2))
            pose.append(last_pose[3 * k + 2] if a is None else _r(a, 4))
        last_pose = pose
        cx, cy = f["com"]
        last_com = [last_com[0] if cx is None else _r(cx, 2),
                    last_com[1] if cy is None else _r(cy, 2)]
        t.append(round(float(f["t"]), 6))
        com.append(last_com)
        poses.append(pose)
        states.append([int(s) for s in f["states"]])
        held.append([int(h) for h in f["held"]])
        ops.append(f.get("op"))
    frame_dt = float(traj["frame_dt"])
    cam = _camera([c[0] for c in com], frame_dt)
    joints = _joint_anchors(traj, creature)
    rings = glyph_rings(traj["components"], joints, poses[0] if poses else [0.0] * (3 * nb))

    # The view: tall enough for the highest point ever drawn, wide enough for the
    # farthest point from the camera.
    top, half = 10.0, 10.0
    bones = traj["bones"]
    for pose, cx in zip(poses, cam):
        for i, b in enumerate(bones):
            r = float(b["radius"])
            for local in (b["start"], b["end"]):
                x, y = world_point(pose, i, local)
                top = max(top, y + r)
                half = max(half, abs(x - cx) + r)
    return {
        "format": FORMAT,
        "creature": traj["creature"], "controller": traj["controller"],
        "genome": traj["genome"], "frame_dt": frame_dt, "codes": traj.get("codes"),
        "fitness": fitness, "distance": distance, "exploded": bool(exploded),
        # (frames - 1) / 60 as a ratio of integers: the float nearest to the true
        # time, so round(seconds * fps) gives what a person computing it gets.
        "seconds": (len(t) - 1) / round(1 / frame_dt) if t else 0.0,
        "bones": [{"name": b["name"], "a": [_r(b["start"][0], 3), _r(b["start"][1], 3)],
                   "b": [_r(b["end"][0], 3), _r(b["end"][1], 3)], "r": float(b["radius"])}
                  for b in bones],
        "joints": joints,
        "components": [dict(c, ring=k) for c, k in zip(traj["components"], rings)],
        "view": {"top": round(top * MARGIN, 2), "half": round(half * MARGIN, 2),
                 "floor": FLOOR_FRACTION},
        "start": com[0][0] if com else 0.0,
        "frames": {"t": t, "com": com, "cam": cam, "bones": poses, "states": states,
                   "held": held, "op": ops},
        "style": STYLE,
    }


def view_scale(view: dict[str, float], width: float, height: float) -> float:
    """Pixels per cm for a ``width`` x ``height`` picture: the creature's highest
    point fits above the floor line and its farthest point fits either side of the
    camera. (The player's ``scaleFor`` is the same formula.)"""
    above = height * (1.0 - view["floor"])
    return max(1e-6, min(above / view["top"], width / (2.0 * view["half"])))


#: Candidate distances between labelled floor marks, cm.
_STEPS = (5, 10, 20, 25, 50, 100, 200, 250, 500, 1000, 2000, 5000, 10000, 20000, 50000)


def tick_step(scale: float, min_px: float = 70.0) -> float:
    """The smallest mark spacing (cm) whose labels are at least ``min_px`` apart."""
    for s in _STEPS:
        if s * scale >= min_px:
            return float(s)
    return float(_STEPS[-1])


def mark_label(d: float, step: float) -> str:
    """A distance mark's label: metres once marks are a metre or more apart (the
    player's ``markLabel`` is the same)."""
    if step >= 100:
        return f"{round(d / 100, 2):g} m"
    return f"{round(d)} cm"


def spring_path(a: tuple[float, float], b: tuple[float, float], width: float,
                teeth: int = 6) -> list[tuple[float, float]]:
    """A zig-zag from ``a`` to ``b`` (any units), ``width`` across: a spring looks
    like one, and its length reads at a glance. The player draws the same points."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    length = math.hypot(dx, dy)
    if length < 1e-9:
        return [a, b]
    ux, uy = dx / length, dy / length
    nx, ny = -uy * width / 2, ux * width / 2
    lead = 0.15
    pts = [a, (a[0] + dx * lead, a[1] + dy * lead)]
    n = 2 * teeth
    for k in range(1, n):
        f = lead + (1 - 2 * lead) * k / n
        side = 1 if k % 2 else -1
        pts.append((a[0] + dx * f + side * nx, a[1] + dy * f + side * ny))
    pts.append((a[0] + dx * (1 - lead), a[1] + dy * (1 - lead)))
    pts.append(b)
    return pts


def display_cm(x: float) -> str:
    """A distance as every page and the GIF show it: :func:`gpdsl.console.cm`
    without thousands separators, with its unit. The player's ``cm`` is the same."""
    return cm(x, grouping=False) + " cm"


def ring_radius(ring: int, u: float, scale: float) -> float:
    """Radius (pixels) of an angular spring's or motor's ring ``ring`` at a joint,
    for ``u`` pixels per design pixel and ``scale`` pixels per cm."""
    return max(6 * u, 4.5 * scale) + ring * RING_STEP * u


def claw_radii(ring: int, u: float, scale: float) -> tuple[float, float]:
    """Radii of claw ``ring``'s disc when gripping and its circle when released."""
    base = max(4 * u, 3 * scale)
    extra = ring * 0.75 * RING_STEP * u
    return base + extra, 0.6 * base + extra


#: The gap at the top of a motor's rotor, radians: it tells a motor from an
#: angular spring's closed ring even in grey.
MOTOR_GAP = math.radians(60)


def motor_glyph(c: tuple[float, float], r: float, state: int, segments: int = 24
                ) -> tuple[list[tuple[float, float]], list[tuple[float, float]]]:
    """A motor's rotor in picture coordinates (y down) around the joint at ``c``:
    an arc of radius ``r`` open at the top, and an arrowhead (a triangle) at its
    leading end pointing the way the motor drives, clockwise on screen for
    forward (how it turns its second bone), anticlockwise for reverse; no
    arrowhead when it is off. The player's ``motorGlyph`` is the same."""
    a0 = -math.pi / 2 + MOTOR_GAP / 2
    a1 = a0 + 2 * math.pi - MOTOR_GAP
    arc = [(c[0] + r * math.cos(a0 + (a1 - a0) * k / segments),
            c[1] + r * math.sin(a0 + (a1 - a0) * k / segments)) for k in range(segments + 1)]
    if state not in (0, 2):
        return arc, []
    end, sign = (a1, 1.0) if state == 2 else (a0, -1.0)
    tip = end + sign * 0.55
    head = [(c[0] + 1.45 * r * math.cos(end), c[1] + 1.45 * r * math.sin(end)),
            (c[0] + r * math.cos(tip), c[1] + r * math.sin(tip)),
            (c[0] + 0.55 * r * math.cos(end), c[1] + 0.55 * r * math.sin(end))]
    return arc, head


class Mark(NamedTuple):
    """A distance mark on the floor: its x (pixels), whether it is a major one, and
    the label drawn under it with its box (x0, y0, x1, y1), or None for none."""

    x: float
    major: bool
    label: str | None
    box: tuple[float, float, float, float] | None


def ruler(start: float, cam: float, width: float, floor_y: float, scale: float, u: float,
          measure: Callable[[str], tuple[float, float, float, float]]) -> list[Mark]:
    """The distance marks of one picture ``width`` pixels wide, counted from
    ``start`` (the centre of mass at t = 0) with the camera at ``cam``.

    ``measure(text)`` is the box a label covers relative to the point it hangs
    from (the middle of its top edge). A label that would not fit wholly inside
    the picture, 2 design pixels from either edge, is left off and its tick kept:
    half a number at the edge reads as a different number. The player's ruler
    is the same.
    """
    step = tick_step(scale, 90 * u)
    minor = step / 5
    left, right = cam - width / 2 / scale, cam + width / 2 / scale
    pad, top = 2 * u, floor_y + 11 * u
    out = []
    for m in range(math.floor((left - start) / minor), math.ceil((right - start) / minor) + 1):
        major = m % 5 == 0
        if not major and minor * scale < 6 * u:
            continue
        x = (start + m * minor - cam) * scale + width / 2
        label, box = None, None
        if major:
            text = mark_label(m * minor, step)
            l, t, r, b = measure(text)
            if x + l >= pad and x + r <= width - pad:
                label, box = text, (x + l, top + t, x + r, top + b)
        out.append(Mark(x, major, label, box))
    return out
