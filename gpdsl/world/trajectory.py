"""Trajectories: what a played animation did, frame by frame, for the players.

A trajectory is plain JSON-compatible data (dicts, lists, strings, finite
floats, ints, bools, None), so it can be written to disk and embedded in an HTML
page as text. Format ``gpdsl-trajectory/1``::

    {
      "format": "gpdsl-trajectory/1",
      "creature": NAME, "controller": NAME, "genome": "tree" | "sequence",
      "frame_dt": 1/60,                      # seconds between frames
      "bones": [{"name", "start": [x, y], "end": [x, y], "radius", "mass"}],
                                             # start/end are body-local (cm)
      "joints": [{"name", "a": bone index, "b": bone index,
                  "at": [[x, y] local to a, [x, y] local to b]}],
      "components": [{"name", "kind", "states": [state names]} + geometry],
          # springs:  "a": [bone index, [x, y] local], "b": [...]
          # claws:    "bone": index, "at": [x, y] local
          # angular springs and motors: "joint": joint index
      "codes": [op-code names] (sequences only) | null,
      "frames": [{
          "t": seconds, "com": [x, y],       # centre of mass
          "bones": [[x, y, angle], ...],     # body position (cm) and rotation
                                             # (radians, 0 = as drawn), per bone
          "states": [state index per component],
          "held": [claw indices currently pinned to the floor],
          "op": index into "codes" of the op-code playing, or null
      }, ...]
    }

A world point of bone ``i`` in a frame is ``(x, y) + rotate(local, angle)``.
"""

from __future__ import annotations

import math
from typing import Any

from gpdsl.syntax import ast as A
from gpdsl.world.actuators import AngularActuator, ClawActuator, MotorActuator, SpringActuator
from gpdsl.world.build import FRAME_DT, World

__all__ = ["Recorder", "FORMAT"]

FORMAT = "gpdsl-trajectory/1"


def _pt(p: tuple[float, float]) -> list[float]:
    return [float(p[0]), float(p[1])]


def _joint(world: World, name: str) -> dict[str, Any]:
    part = next(p for p in world.creature.parts(A.Joint) if p.name == name)
    j = world.joints[world.joint_index[name]]
    return {"name": name, "a": j.a, "b": j.b,
            "at": [_pt(world.bones[j.a].local(part.a.where)),
                   _pt(world.bones[j.b].local(part.b.where))]}


class Recorder:
    """Collects frames of ``world``; :meth:`result` gives the trajectory dict."""

    __slots__ = ("world", "frames", "header", "_claws")

    def __init__(self, world: World, controller: A.Controller | A.Sequence) -> None:
        self.world = world
        self.frames: list[dict[str, Any]] = []
        components: list[dict[str, Any]] = []
        for act in world.actuators:
            entry: dict[str, Any] = {"name": act.name, "kind": act.kind,
                                     "states": list(A.STATES[act.kind])}
            if isinstance(act, SpringActuator):
                (ia, ib), (la, lb) = act.bones, act.anchors
                entry["a"], entry["b"] = [ia, _pt(la)], [ib, _pt(lb)]
                entry["lengths"] = list(act.lengths)
            elif isinstance(act, ClawActuator):
                entry["bone"], entry["at"] = act.bone, _pt(act.local)
            elif isinstance(act, (AngularActuator, MotorActuator)):
                entry["joint"] = act.joint
            components.append(entry)
        codes = None
        if isinstance(controller, A.Sequence):
            codes = [controller.table.name(c) for c in controller.codes]
        self.header: dict[str, Any] = {
            "format": FORMAT,
            "creature": world.creature.name,
            "controller": controller.name,
            "genome": "sequence" if isinstance(controller, A.Sequence) else "tree",
            "frame_dt": FRAME_DT,
            "bones": [{"name": b.name, "start": _pt(b.local_start), "end": _pt(b.local_end),
                       "radius": b.radius, "mass": b.mass} for b in world.bones],
            "joints": [_joint(world, j.name) for j in world.joints],
            "components": components,
            "codes": codes,
        }
        self._claws = tuple((i, a) for i, a in enumerate(world.actuators)
                            if isinstance(a, ClawActuator))

    def record(self, t: float, op: int | None) -> None:
        world = self.world
        bones = []
        m = cx = cy = 0.0
        for b in world.bones:
            body = b.body
            p = body.position
            bones.append([p.x, p.y, body.angle])
            m += b.mass
            cx += b.mass * p.x
            cy += b.mass * p.y
        self.frames.append({
            "t": t,
            "com": [cx / m, cy / m],
            "bones": bones,
            "states": [a.state for a in world.actuators],
            "held": [i for i, c in self._claws if c.pin is not None],
            "op": op,
        })

    def truncate(self, t: float) -> None:
        """Drop frames later than ``t`` (after an explosion: the world was sane at
        ``t``, not after)."""
        while self.frames and self.frames[-1]["t"] > t + 1e-12:
            self.frames.pop()

    def result(self) -> dict[str, Any]:
        out = dict(self.header)
        out["frames"] = self.frames
        return _finite(out)


def _finite(data: Any) -> Any:
    """``data`` with every non-finite float replaced by None (JSON has no NaN)."""
    stack = [data]
    while stack:
        node = stack.pop()
        items = node.items() if isinstance(node, dict) else enumerate(node)
        for k, v in items:
            if isinstance(v, float):
                if not math.isfinite(v):
                    node[k] = None
            elif isinstance(v, (dict, list)):
                stack.append(v)
    return data
