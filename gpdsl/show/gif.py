"""`gpdsl play`'s animated GIF: the player's picture, frame by frame, with Pillow.

It draws the same scene as the HTML player (:mod:`gpdsl.show.scene`: same
colours, camera track, view extent, spring zig-zags and distance marks), so a
GIF pasted into an issue shows what the page shows.

Frame count: a GIF at ``fps`` frames per second of an animation that played
``T`` seconds has exactly :func:`frame_count` ``= round(T * fps) + 1`` frames
(Python's ``round``, halves to even). ``T`` is the scene's ``seconds``, the time
of the last trajectory frame: the requested ``--seconds`` when it is a multiple
of 1/60 s (10 s gives 151 frames at 15 fps), less when the physics exploded.
The frames are at times ``k / fps`` for ``k = 0 .. round(T * fps)``, each showing the
trajectory frame nearest to that time. Both ends are included, so a GIF starts
where the animation starts and ends where it ends.

Pillow merges consecutive identical frames into one (adding their durations),
which would make the count depend on the motion (a creature at rest, a GIF too
small to show the clock). So the top-right pixel of every other frame is one
shade darker than the background: invisible, and no two neighbours are equal.
GIF delays are whole centiseconds, so each frame's delay is the difference of
the rounded start times of it and the next: the total stays exact
(``7, 7, 6, ...`` cs at 15 fps rather than ``7, 7, 7`` drifting 5 % slow).
Browsers treat delays under 2 cs as 10 cs, which is why fps stops at 50.

Pictures are drawn at twice the size and halved (anti-aliasing), then mapped to
one fixed palette (the style's colours and their blends), so every frame shares
one colour table and the file stays small.
"""

from __future__ import annotations

import io
import math
from typing import Any

from gpdsl.show.scene import (STYLE, claw_radii, display_cm, motor_glyph, ring_radius, ruler,
                              spring_path, view_scale, world_point)

__all__ = ["frame_count", "render_frames", "ruler_labels", "write_gif", "gif_bytes", "MAX_FPS",
           "MIN_SIZE", "MAX_SIZE"]

MAX_FPS = 50.0
MIN_SIZE = (32, 18)
MAX_SIZE = (3840, 2160)
_SS = 2  # supersampling factor


def frame_count(seconds: float, fps: float) -> int:
    """Frames of a GIF of an animation of ``seconds`` at ``fps``."""
    return round(seconds * fps) + 1


def _rgb(color: str) -> tuple[int, int, int]:
    c = color.lstrip("#")
    return (int(c[0:2], 16), int(c[2:4], 16), int(c[4:6], 16))


def _palette() -> tuple[Any, int]:
    """A "P" image whose palette is the style's colours (the background first) and
    their pairwise blends at 1/3 and 2/3, what anti-aliased edges between any two
    of them look like, then white and black; and the index of the marker shade
    (see the module docstring). Every blend fits: :func:`_palette_colors` checks."""
    from PIL import Image

    colors = _palette_colors()
    bg = colors[0]
    colors.append((bg[0] - 1, bg[1] - 1, bg[2] - 1))  # the marker shade
    flat = [v for c in colors for v in c]
    flat.extend([0] * (768 - len(flat)))
    pal = Image.new("P", (1, 1))
    pal.putpalette(flat)
    return pal, len(colors) - 1


def _palette_colors() -> list[tuple[int, int, int]]:
    base: list[tuple[int, int, int]] = [_rgb(STYLE["background"])]
    for v in STYLE.values():
        for c in (v if isinstance(v, list) else [v]):
            rgb = _rgb(c)
            if rgb not in base:
                base.append(rgb)
    colors = list(base)
    for i, a in enumerate(base):
        for b in base[i + 1:]:
            for f in (1 / 3, 2 / 3):
                colors.append((round(a[0] + (b[0] - a[0]) * f), round(a[1] + (b[1] - a[1]) * f),
                               round(a[2] + (b[2] - a[2]) * f)))
    colors.extend(x for x in ((255, 255, 255), (0, 0, 0)) if x not in base)
    # One entry stays free for the marker shade: a colour added to STYLE must
    # not silently cost some pair its blends.
    if len(colors) > 255:
        raise AssertionError(f"the GIF palette needs {len(colors)} + 1 entries (256 at most)")
    return colors


def _font(size: int) -> Any:
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except (TypeError, ValueError, OSError):  # Pillow without FreeType: a bitmap font
        return ImageFont.load_default()


class _Painter:
    """Draws scene frames onto one reused canvas (fonts and palette built once)."""

    def __init__(self, scene: dict[str, Any], width: int, height: int) -> None:
        from PIL import Image, ImageDraw

        self.scene = scene
        self.w, self.h = width * _SS, height * _SS
        self.size = (width, height)
        self.im = Image.new("RGB", (self.w, self.h))
        self.draw = ImageDraw.Draw(self.im)
        # One pixel of the player's 640x360 design, in output pixels (never less
        # than one, so small GIFs keep legible labels), times the supersampling.
        self.u = max(1.0, height / 360) * _SS
        self.scale = view_scale(scene["view"], self.w, self.h)
        self.floor_y = self.h * (1 - scene["view"]["floor"])
        self.small = _font(max(8, round(11 * self.u)))
        self.hud = _font(max(8, round(13 * self.u)))
        self.pal, self.mark = _palette()
        self.c: dict[str, Any] = {k: (_rgb(v) if isinstance(v, str) else [_rgb(x) for x in v])
                  for k, v in STYLE.items()}
        #: The distance labels of the last frame drawn, with their boxes in output
        #: pixels (see :func:`ruler_labels`).
        self.labels: list[tuple[str, tuple[float, ...]]] = []

    def _measure(self, text: str) -> tuple[float, float, float, float]:
        l, t, r, b = self.small.getbbox(text, anchor="mt")
        return float(l), float(t), float(r), float(b)

    def _px(self, p: tuple[float, float], cam: float) -> tuple[float, float]:
        return ((p[0] - cam) * self.scale + self.w / 2, self.floor_y - p[1] * self.scale)

    def _disc(self, p: tuple[float, float], r: float, fill: Any = None, outline: Any = None,
              width: float = 1) -> None:
        self.draw.ellipse((p[0] - r, p[1] - r, p[0] + r, p[1] + r), fill=fill,
                          outline=outline, width=max(1, round(width)))

    def _capsule(self, a: tuple[float, float], b: tuple[float, float], r: float,
                 color: Any) -> None:
        self.draw.line((a, b), fill=color, width=max(1, round(2 * r)))
        self._disc(a, r, fill=color)
        self._disc(b, r, fill=color)

    def frame(self, k: int, progress: float, parity: bool) -> Any:
        sc, c, d, u, s = self.scene, self.c, self.draw, self.u, self.scale
        fr = sc["frames"]
        w, h, fy = self.w, self.h, self.floor_y
        cam, pose = fr["cam"][k], fr["bones"][k]
        states, held = fr["states"][k], set(fr["held"][k])
        d.rectangle((0, 0, w, h), fill=c["background"])
        d.rectangle((0, fy, w, h), fill=c["floor"])
        d.line(((0, fy), (w, fy)), fill=c["floor_line"], width=round(2 * u))
        # distance marks from the centre of mass at t = 0, as in the player
        start = sc["start"]
        self.labels = []
        for mk in ruler(start, cam, w, fy, s, u, self._measure):
            d.line(((mk.x, fy), (mk.x, fy + (9 if mk.major else 4) * u)), fill=c["marks"],
                   width=max(1, round((1.5 if mk.major else 1) * u)))
            if mk.label is not None and mk.box is not None:
                d.text((mk.x, fy + 11 * u), mk.label, fill=c["marks"], font=self.small,
                       anchor="mt")
                self.labels.append((mk.label, tuple(v / _SS for v in mk.box)))
        sx = (start - cam) * s + w / 2
        y = 0.0
        while y < fy:  # the start line, dashed
            d.line(((sx, y), (sx, min(fy, y + 4 * u))), fill=c["start"], width=round(u))
            y += 8 * u
        bones = sc["bones"]
        ends = [(self._px(world_point(pose, i, b["a"]), cam),
                 self._px(world_point(pose, i, b["b"]), cam)) for i, b in enumerate(bones)]
        for color, extra in ((c["bone_edge"], 1.25 * u), (c["bone"], 0.0)):
            for (a, b), bone in zip(ends, bones):
                self._capsule(a, b, max(u, bone["r"] * s) + extra, color)
        joints = [self._px(world_point(pose, j["bone"], j["at"]), cam) for j in sc["joints"]]
        comps = sc["components"]
        for i, comp in enumerate(comps):
            st = states[i] if 0 <= states[i] < 3 else 1
            if comp["kind"] == "spring":
                a = self._px(world_point(pose, comp["a"][0], comp["a"][1]), cam)
                b = self._px(world_point(pose, comp["b"][0], comp["b"][1]), cam)
                d.line(spring_path(a, b, max(6 * u, 3 * s)), fill=c["states"][st],
                       width=max(1, round(2.5 * u)), joint="curve")
            elif comp["kind"] == "angular":
                self._disc(joints[comp["joint"]], ring_radius(comp.get("ring", 0), u, s),
                           outline=c["states"][st], width=3 * u)
            elif comp["kind"] == "motor":
                arc, head = motor_glyph(joints[comp["joint"]],
                                        ring_radius(comp.get("ring", 0), u, s), st)
                d.line(arc, fill=c["motor"][st], width=max(1, round(3 * u)), joint="curve")
                if head:
                    d.polygon(head, fill=c["motor"][st])
        for p in joints:
            self._disc(p, max(2 * u, 1.2 * s), fill=c["joint"], outline=c["bone_edge"], width=u)
        claws = [(i, comp) for i, comp in enumerate(comps) if comp["kind"] == "claw"]
        # Gripping discs first, largest first, then released circles: claws that
        # share a place (the walker's left and right feet) all stay visible.
        claws.sort(key=lambda ic: (states[ic[0]] != 0, -ic[1].get("ring", 0)))
        for i, comp in claws:
            p = self._px(world_point(pose, comp["bone"], comp["at"]), cam)
            grip_r, release_r = claw_radii(comp.get("ring", 0), u, s)
            rad = claw_radii(0, u, s)[0]
            if i in held:
                for t in (-1, 0, 1):
                    d.line(((p[0] + t * rad * 0.7, p[1]), (p[0] + t * rad * 1.4, p[1] + rad * 1.8)),
                           fill=c["claw_edge"], width=round(2 * u))
            if states[i] == 0:
                self._disc(p, grip_r, fill=c["claw_grip"], outline=c["claw_edge"], width=1.5 * u)
            else:
                self._disc(p, release_r, outline=c["claw_edge"], width=1.5 * u)
        cx = (fr["com"][k][0] - cam) * s + w / 2
        d.polygon(((cx, fy - 1), (cx - 5 * u, fy - 9 * u), (cx + 5 * u, fy - 9 * u)),
                  fill=c["com"])
        dist = fr["com"][k][0] - start
        d.text((8 * u, 8 * u), f"t {fr['t'][k]:.2f} s   {display_cm(dist)}", fill=c["text"],
               font=self.hud)
        d.rectangle((0, h - 3 * u, w * progress, h), fill=c["bone"])
        small = self.im.reduce(_SS) if _SS > 1 else self.im.copy()
        from PIL import Image

        out = small.quantize(palette=self.pal, dither=Image.Dither.NONE)
        # The marker: frame parity in the top-right pixel (background or a shade
        # one unit darker), so no two consecutive frames are ever identical.
        out.putpixel((self.size[0] - 1, 0), self.mark if parity else 0)
        return out


def render_frames(scene: dict[str, Any], fps: float, size: tuple[int, int]) -> list[Any]:
    """The GIF's frames as palette images (see the module docstring for which)."""
    _validate(fps, size)
    times = scene["frames"]["t"]
    n_traj = len(times)
    if n_traj == 0:
        raise ValueError("the trajectory has no frames")
    n = frame_count(scene["seconds"], fps)
    painter = _Painter(scene, *size)
    dt = scene["frame_dt"]
    out = []
    for k in range(n):
        idx = min(n_traj - 1, round(k / fps / dt))
        out.append(painter.frame(idx, k / (n - 1) if n > 1 else 1.0, k % 2 == 1))
    return out


def ruler_labels(scene: dict[str, Any], size: tuple[int, int], k: int = 0
                 ) -> list[tuple[str, tuple[float, ...]]]:
    """The distance labels trajectory frame ``k`` of a ``size`` GIF shows, each with
    the box (x0, y0, x1, y1, output pixels) it was drawn in."""
    painter = _Painter(scene, *size)
    painter.frame(k, 0.0, False)
    return painter.labels


def _durations(n: int, fps: float) -> list[int]:
    cs = [round(k * 100 / fps) for k in range(n + 1)]
    return [max(2, cs[k + 1] - cs[k]) * 10 for k in range(n)]


def _validate(fps: float, size: tuple[int, int]) -> None:
    if not (math.isfinite(fps) and 0 < fps <= MAX_FPS):
        raise ValueError(f"fps must be above 0 and at most {MAX_FPS:g}, found {fps!r}")
    w, h = size
    if not (MIN_SIZE[0] <= w <= MAX_SIZE[0] and MIN_SIZE[1] <= h <= MAX_SIZE[1]):
        raise ValueError(f"GIF size must be from {MIN_SIZE[0]}x{MIN_SIZE[1]} to "
                         f"{MAX_SIZE[0]}x{MAX_SIZE[1]}, found {w}x{h}")


def gif_bytes(scene: dict[str, Any], fps: float = 20.0, size: tuple[int, int] = (480, 270)
              ) -> bytes:
    """The animated GIF of ``scene``, looping forever."""
    frames = render_frames(scene, fps, size)
    buf = io.BytesIO()
    frames[0].save(buf, format="GIF", save_all=True, append_images=frames[1:],
                   duration=_durations(len(frames), fps), loop=0, optimize=False,
                   disposal=1)
    return buf.getvalue()


def write_gif(path: str, scene: dict[str, Any], fps: float = 20.0,
              size: tuple[int, int] = (480, 270)) -> int:
    """Write the GIF atomically; return its frame count."""
    from gpdsl.show.runspec import write_text

    write_text(path, gif_bytes(scene, fps, size))
    return frame_count(scene["seconds"], fps)
