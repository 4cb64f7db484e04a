"""Sensors: what a tree controller's variable terminals read from the world.

A reading is addressed by ``(kind, part_name)`` (the project's sensor keys):

* ``("contact", bone)``: True while the bone touches the floor. pymunk calls a
  collision handler's ``begin``/``separate`` only when a bone starts or stops
  touching, so counting those calls costs nothing on the steps in between. Only
  bones whose contact someone needs get a handler (:func:`track_contact`); the
  others keep pymunk's C default handler.
* ``("angle", joint)``: the angle between the joint's two bones, in degrees: the
  heading of bone b minus the heading of bone a (heading = direction from the
  bone's ``start`` to its ``end``), normalised to (-180, 180]. A straight chain
  reads 0; positive means b turns counter-clockwise from a.
* ``("elevation", bone)``: the angle between the floor and the bone, in degrees:
  the bone's heading measured from +x (the floor), normalised to (-180, 180].
  Pointing forward reads 0, straight up 90, backward 180, down -90.

:func:`reader` builds a function that reads exactly the keys a compiled
controller lists in ``.sensors``, in that order, and nothing else.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pymunk

    from gpdsl.world.build import World

__all__ = ["track_contact", "reader", "read", "normalise", "SensorKey"]

SensorKey = tuple[str, str]

_DEG = 180.0 / math.pi


def normalise(degrees: float) -> float:
    """``degrees`` folded into (-180, 180]; non-finite values pass through as NaN
    (an exploding world; the controllers' protected semantics cope with NaN)."""
    try:
        r = math.remainder(degrees, 360.0)
    except ValueError:  # inf
        return math.nan
    return 180.0 if r == -180.0 else r


def track_contact(world: World, bone: int) -> None:
    """Count the floor contacts of bone number ``bone`` in ``world.contacts``."""
    if world.tracked[bone]:
        return
    from gpdsl.world.build import FLOOR_TYPE

    world.tracked[bone] = True
    counts = world.contacts
    kind = FLOOR_TYPE + 1 + bone
    world.bones[bone].shape.collision_type = kind

    def begin(arbiter: pymunk.Arbiter, space: pymunk.Space, i: int) -> None:
        counts[i] += 1

    def separate(arbiter: pymunk.Arbiter, space: pymunk.Space, i: int) -> None:
        # pymunk also calls separate while a space is torn down, when shapes may
        # already have lost their bodies; this callback touches neither shapes nor
        # bodies, and never lets the count go negative.
        if counts[i] > 0:
            counts[i] -= 1

    world.space.on_collision(kind, FLOOR_TYPE, begin=begin, separate=separate, data=bone)


def _getter(world: World, key: SensorKey) -> Callable[[], float | bool]:
    kind, name = key
    if kind == "contact":
        i = world.bone_index[name]
        track_contact(world, i)
        counts = world.contacts
        return lambda: counts[i] > 0
    if kind == "elevation":
        bb = world.bones[world.bone_index[name]]
        body, h0 = bb.body, bb.heading0
        return lambda: normalise((body.angle + h0) * _DEG)
    if kind == "angle":
        j = world.joints[world.joint_index[name]]
        ba: pymunk.Body = world.bones[j.a].body
        bb_: pymunk.Body = world.bones[j.b].body
        a0 = j.angle0
        return lambda: normalise((bb_.angle - ba.angle + a0) * _DEG)
    raise KeyError(f"no sensor {kind!r} in a 2D world")


def reader(world: World, keys: Sequence[SensorKey]) -> Callable[[], list[float | bool]]:
    """A function returning the readings of ``keys``, in order, each time it is called.

    Contact sensors start being tracked when the reader is made, so make it
    before the first step.
    """
    getters = tuple(_getter(world, k) for k in keys)
    if not getters:
        return list
    return lambda: [g() for g in getters]


def read(world: World, keys: Sequence[SensorKey]) -> dict[SensorKey, float | bool]:
    """Readings of ``keys`` as a mapping (for tests and tools; not the hot path)."""
    fn = reader(world, keys)
    return dict(zip(keys, fn()))
