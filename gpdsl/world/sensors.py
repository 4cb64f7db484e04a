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
* ``("time", "")``: the clock, seconds since the evaluation started (the time
  of the physics step about to run, ``world.clock[0]``); not in the chapter.

:func:`reader` builds a function that reads exactly the keys a compiled
controller lists in ``.sensors``, in that order, and nothing else.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import pymunk

    from gpdsl.world.build import World

__all__ = ["track_contact", "reader", "read", "normalise", "raw_angle", "SensorKey"]

#: (kind, part name), the project's sensor key (the same type as the compiler's).
SensorKey = tuple[str, str]

_DEG = 180.0 / math.pi


def normalise(degrees: float) -> float:
    """``degrees`` folded into (-180, 180].

    A non-finite angle (only an exploding world has one, and the evaluation is
    about to be stopped) reads 0, so controllers only ever see finite readings.
    """
    try:
        r = math.remainder(degrees, 360.0)
    except ValueError:  # inf
        return 0.0
    if r != r:  # NaN
        return 0.0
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


def raw_angle(body: pymunk.Body) -> tuple[Callable[[Any], float], Any]:
    """``(get, handle)`` with ``get(handle) == body.angle``, minus a Python property
    call: the reader calls it on every control step. Falls back to the public
    property if pymunk's internals (pinned 7.3.1) ever differ."""
    try:
        from pymunk._chipmunk_cffi import lib

        return lib.cpBodyGetAngle, body._body
    except (ImportError, AttributeError):  # pragma: no cover - another pymunk
        return (lambda b: b.angle), body


def _source(world: World, keys: Sequence[SensorKey], env: dict[str, Any]) -> str:
    """Straight-line Python for a reader of ``keys``, its constants put in ``env``.

    The text holds only names made up here (``b0``, ``k0``, ``r0``, ...), integer
    indices and fixed templates: no part name or number from a source file."""
    lines: list[str] = []
    handles: dict[int, str] = {}

    def handle(bone: int) -> str:
        if bone not in handles:
            name = f"b{len(handles)}"
            get, env[name] = raw_angle(world.bones[bone].body)
            env["_ga"] = get
            handles[bone] = name
        return handles[bone]

    out: list[str] = []
    for n, (kind, part) in enumerate(keys):
        r = f"r{n}"
        if kind == "time":
            env["_t"] = world.clock
            out.append("_t[0]")
            continue
        if kind == "contact":
            i = world.bone_index[part]
            track_contact(world, i)
            out.append(f"_c[{int(i)}] > 0")
            continue
        if kind == "elevation":
            bb = world.bones[world.bone_index[part]]
            env[f"k{n}"] = bb.heading0
            angle = f"_ga({handle(world.bone_index[part])})"
        elif kind == "angle":
            j = world.joints[world.joint_index[part]]
            env[f"k{n}"] = j.angle0
            angle = f"_ga({handle(j.b)}) - _ga({handle(j.a)})"
        else:
            raise KeyError(f"no sensor {kind!r} in a 2D world")
        # remainder() raises on inf (only an exploding world has one; simulate
        # treats the error as the explosion it is); NaN reads 0.
        lines.append(f"    {r} = _rem(({angle} + k{n}) * _DEG, 360.0)")
        lines.append(f"    if {r} != {r}: {r} = 0.0")
        lines.append(f"    elif {r} == -180.0: {r} = 180.0")
        out.append(r)
    params = ", ".join(f"{k}={k}" for k in env)
    body = "\n".join(lines)
    ret = ", ".join(out) + ("," if len(out) == 1 else "")
    return f"def _read({params}):\n{body}\n    return ({ret})\n"


def reader(world: World, keys: Sequence[SensorKey]) -> Callable[[], tuple[float | bool, ...]]:
    """A function returning the readings of ``keys``, in order, each time it is called.

    It is generated straight-line code (one expression per sensor, every constant
    bound as a default argument), because it runs on every control step and a
    loop over per-sensor closures costs several times more. Contact sensors start
    being tracked when the reader is made, so make it before the first step.
    """
    if not keys:
        return tuple
    env: dict[str, Any] = {"_rem": math.remainder, "_DEG": _DEG, "_c": world.contacts}
    source = _source(world, keys, env)
    namespace: dict[str, Any] = {"__builtins__": {}, **env}
    exec(compile(source, "<gpdsl sensor reader>", "exec"), namespace)  # noqa: S102  # gen-ok: generated names only
    fn: Callable[[], tuple[float | bool, ...]] = namespace["_read"]
    return fn


def read(world: World, keys: Sequence[SensorKey]) -> dict[SensorKey, float | bool]:
    """Readings of ``keys`` as a mapping (for tests and tools; not the hot path)."""
    fn = reader(world, keys)
    return dict(zip(keys, fn()))
