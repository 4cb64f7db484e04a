"""An independent audit of a recorded animation: is it physically possible?

:mod:`gpdsl.world.guard` watches pymunk's own state four times a second while
an evaluation runs. This module checks the *recorded trajectory* instead, every
frame (60 per second), from nothing but the frames and the creature's source:
it shares no code with the guard, reads no pymunk object, and derives
velocities by finite differences between frames. A glitch the guard misses
between two of its checks, or a bug in the guard itself, shows up here. The
tests run it over every best individual evolved on adversarial creatures and
``benchmarks/bench_search.py`` over every run's best.

What a frame may not show (each a :class:`Finding`):

``floor``
    an end of a bone's axis more than ``max(FLOOR_DEPTH, radius)`` cm below
    the floor's surface (y = 0);
``joint``
    the two points of a joint more than the two bones' radii plus
    ``JOINT_SLACK`` cm apart;
``energy``
    more kinetic energy (from the frame-to-frame motion of each bone,
    translation and rotation) than :func:`declared_budget` allows;
``fitness``
    a reported distance that is not the centre of mass's displacement from the
    first frame to the last (checked by :func:`audit_result`);
``finite``
    a missing or non-finite number.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from gpdsl.syntax import ast as A
from gpdsl.world import build as B

__all__ = ["Finding", "audit", "audit_result", "declared_budget", "FLOOR_DEPTH",
           "JOINT_SLACK"]

#: cm an end of a bone's axis may be below the floor (at least the bone's radius).
FLOOR_DEPTH = 5.0
#: cm a joint may open beyond its two bones' radii.
JOINT_SLACK = 1.0


@dataclass(frozen=True, slots=True)
class Finding:
    """One impossible thing seen at time ``t`` (seconds)."""

    kind: str
    t: float
    message: str

    def __str__(self) -> str:
        return f"{self.t:.3f} s: {self.kind}: {self.message}"


def declared_budget(creature: A.Creature) -> float:
    """The most mechanical energy (erg) ``creature`` can have, from its source as
    written: gravity acting on the whole mass over the sum of bone lengths plus
    the highest drawn point, one full swing of every spring and angular spring
    at its declared stiffness, and every motor moving the whole mass at its
    speed times the sum of bone lengths."""
    g = max(abs(creature.setting("gravity")), B.STANDARD_GRAVITY)
    bones = creature.parts(A.Bone)
    lengths = [math.dist(b.start, b.end) for b in bones]
    mass = sum(b.mass if b.mass is not None else n * B.DENSITY
               for b, n in zip(bones, lengths))
    reach = sum(lengths)
    top = max((max(b.start[1], b.end[1]) for b in bones), default=0.0)
    low = min((min(b.start[1], b.end[1]) - (b.radius or B.BONE_RADIUS) for b in bones),
              default=0.0)
    energy = mass * g * (reach + top - min(low, 0.0))
    ends = {b.name: (b.start, b.end) for b in bones}

    def where(p: A.Point) -> tuple[float, float]:
        (x0, y0), (x1, y1) = ends[p.bone]
        f = {"start": 0.0, "mid": 0.5, "end": 1.0}[p.where]
        return (x0 + f * (x1 - x0), y0 + f * (y1 - y0))

    for part in creature.body:
        if isinstance(part, A.Spring):
            k = part.stiffness if part.stiffness is not None else B.SPRING_STIFFNESS
            if part.lengths is not None:
                swing = max(part.lengths) - min(part.lengths)
            else:
                swing = (max(B.SPRING_FRACTIONS) - min(B.SPRING_FRACTIONS)) * math.dist(
                    where(part.a), where(part.b))
            energy += 0.5 * k * swing * swing
        elif isinstance(part, A.AngularSpring):
            k = part.stiffness if part.stiffness is not None else B.ANGULAR_STIFFNESS
            angles = part.angles or B.ANGULAR_ANGLES
            swing = math.radians(max(angles) - min(angles))
            energy += 0.5 * k * swing * swing
        elif isinstance(part, A.Motor):
            speed = math.radians(abs(part.speed if part.speed is not None else B.MOTOR_SPEED))
            energy += 0.5 * mass * (speed * reach) ** 2
    return energy


def _world(x: float, y: float, angle: float, local: Iterable[float]) -> tuple[float, float]:
    lx, ly = local
    c, s = math.cos(angle), math.sin(angle)
    return (x + lx * c - ly * s, y + lx * s + ly * c)


def _finite(values: Iterable[Any]) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def audit(trajectory: dict[str, Any], creature: A.Creature, *, limit: int = 10
          ) -> list[Finding]:
    """Every impossible thing in ``trajectory`` (a :mod:`gpdsl.world.trajectory`
    dict of ``creature``), up to ``limit`` findings; an empty list for a
    physically possible animation."""
    found: list[Finding] = []
    bones = trajectory["bones"]
    joints = trajectory["joints"]
    frames = trajectory["frames"]
    dt = float(trajectory["frame_dt"])
    budget = declared_budget(creature)
    masses = [float(b["mass"]) for b in bones]
    inertia = [m * math.dist(b["start"], b["end"]) ** 2 / 12.0 for m, b in zip(masses, bones)]
    depth = [-max(FLOOR_DEPTH, float(b["radius"])) for b in bones]

    def add(kind: str, t: float, message: str) -> bool:
        found.append(Finding(kind, t, message))
        return len(found) >= limit

    previous: list[list[float]] | None = None
    for frame in frames:
        t = float(frame["t"])
        poses = frame["bones"]
        if not all(_finite(p) for p in poses):
            add("finite", t, "a bone's position is not a finite number")
            break
        for i, (x, y, angle) in enumerate(poses):
            for end in ("start", "end"):
                _, py = _world(x, y, angle, bones[i][end])
                if py < depth[i] and add("floor", t, f"bone '{bones[i]['name']}' {end} is "
                                         f"{-py:.1f} cm below the floor"):
                    return found
        for j in joints:
            a, b = j["a"], j["b"]
            (xa, ya, ta), (xb, yb, tb) = poses[a], poses[b]
            pa = _world(xa, ya, ta, j["at"][0])
            pb = _world(xb, yb, tb, j["at"][1])
            gap = math.dist(pa, pb)
            slack = float(bones[a]["radius"]) + float(bones[b]["radius"]) + JOINT_SLACK
            if gap > slack and add("joint", t, f"joint '{j['name']}' is {gap:.1f} cm open"):
                return found
        if previous is not None:
            energy = 0.0
            for i, ((x, y, angle), (x0, y0, a0)) in enumerate(zip(poses, previous)):
                v2 = ((x - x0) ** 2 + (y - y0) ** 2) / (dt * dt)
                w2 = ((angle - a0) / dt) ** 2
                energy += 0.5 * masses[i] * v2 + 0.5 * inertia[i] * w2
            if energy > budget and add("energy", t, f"kinetic energy {energy:.3g} erg is "
                                       f"more than the body can have ({budget:.3g})"):
                return found
        previous = poses
    return found


def audit_result(result: Any, creature: A.Creature, *, limit: int = 10) -> list[Finding]:
    """:func:`audit` of an :class:`~gpdsl.world.simulate.EvalResult` made with
    ``trajectory=True``, plus the check that its distance is the centre of mass's
    displacement over the frames."""
    traj = result.trajectory
    if traj is None:
        raise ValueError("audit_result needs an evaluation made with trajectory=True")
    found = audit(traj, creature, limit=limit)
    frames = traj["frames"]
    if frames and not result.exploded and len(found) < limit:
        first, last = frames[0]["com"][0], frames[-1]["com"][0]
        moved = last - first
        if not math.isclose(moved, result.distance, rel_tol=1e-6, abs_tol=1e-6):
            found.append(Finding("fitness", float(frames[-1]["t"]),
                                 f"distance {result.distance:.6g} cm reported, the centre "
                                 f"of mass moved {moved:.6g} cm"))
    return found
