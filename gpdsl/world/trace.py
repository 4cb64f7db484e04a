"""Traces: what a controller saw and did at every control tick, for debugging gaits.

A creature that moves 30 cm where its author expected a metre usually has one
thing wrong (a claw that never holds, a spring that never switches, a joint
pinned at its limit), and the fitness does not say which. :func:`trace` plays
a controller once, exactly as :func:`gpdsl.evaluate` does (the same result, bit
for bit), and records at every control tick:

* ``t``: the simulated time of the tick (seconds);
* ``held``: the claws pinned to the floor when the tick came (before it
  changed anything: a claw the tick releases was holding up to it);
* ``sensors``: each sensor the controller reads, as written (``angle(fl_hip)``),
  with the value it read; a sequence reads none and records the op-code it
  played (``op``) instead;
* ``states``: each active component's state once the tick has set them;
* ``com``: the centre of mass (cm) at the tick.

:class:`Account` sums a trace up in the few numbers that usually point at the
fault: per claw the share of the time it held, per component its state changes
per second (from the ticks, where states change), the share of the time with no
bone on the floor, and per joint with a ``limit`` the share of the time it sat at
one end of it. The shares are read from the evaluation's frames, 60 a simulated
second, so a flight between two ticks counts (the README's inchworm vaults: 23%
of its time in the air, none of it at a tick).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

from gpdsl.syntax import ast as A
from gpdsl.types import check_controller
from gpdsl.world.actuators import ClawActuator
from gpdsl.world.behaviour import touches
from gpdsl.world.build import build
from gpdsl.world.sensors import SensorKey, reader
from gpdsl.world.simulate import EvalResult, simulate

__all__ = ["Tick", "Trace", "Account", "trace", "sensor_label", "AT_LIMIT"]

#: A joint within this many degrees of one end of its ``limit`` sits at it.
AT_LIMIT = 1.0


def sensor_label(key: SensorKey) -> str:
    """A sensor as it is written in a controller: ``angle(fl_hip)``, ``time``."""
    kind, *part = key
    return kind if kind == A.CLOCK else f"{kind}({', '.join(part)})"


@dataclass(frozen=True, slots=True)
class Tick:
    """One control tick (see the module notes)."""

    t: float
    states: dict[str, str]
    held: tuple[str, ...]
    sensors: dict[str, float | bool]
    op: str | None
    com: tuple[float, float]
    #: No bone on the floor at the tick (the account reads the frames instead).
    airborne: bool

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {"t": self.t, "states": self.states, "held": list(self.held)}
        if self.op is not None:
            out["op"] = self.op
        else:
            out["sensors"] = self.sensors
        out["com"] = list(self.com)
        return out

    def line(self) -> str:
        """One readable line."""
        states = " ".join(f"{k}={v}" for k, v in self.states.items())
        read = (f"op {self.op}" if self.op is not None else
                " ".join(f"{k}={_show(v)}" for k, v in self.sensors.items()))
        held = ",".join(self.held) or "-"
        return (f"t={self.t:.3f}  {states}  held: {held}  {read}  "
                f"com=({self.com[0]:.1f}, {self.com[1]:.1f})")


def _show(v: float | bool) -> str:
    return str(v).lower() if isinstance(v, bool) else f"{v:.1f}"


@dataclass(slots=True)
class Trace:
    """Every tick of one evaluation, and its result."""

    result: EvalResult
    ticks: list[Tick] = field(default_factory=list)
    components: tuple[str, ...] = ()
    claws: tuple[str, ...] = ()
    limited: tuple[str, ...] = ()
    #: The world 60 times a simulated second, between ticks too: (claws holding,
    #: no bone on the floor, joints at a limit). A vault's flight falls between
    #: two ticks; the shares of the account are of this time, not of the ticks.
    frames: list[tuple[frozenset[str], bool, frozenset[str]]] = field(default_factory=list)

    def account(self) -> Account:
        seen = self.frames
        n = max(len(seen), 1)
        held = {c: sum(c in h for h, _, _ in seen) / n for c in self.claws}
        changes: dict[str, float] = {}
        seconds = self.result.seconds
        for c in self.components:
            flips = sum(a.states[c] != b.states[c] for a, b in zip(self.ticks, self.ticks[1:]))
            changes[c] = flips / seconds if seconds > 0 else 0.0
        airborne = sum(air for _, air, _ in seen) / n
        limits = {j: sum(j in at for _, _, at in seen) / n for j in self.limited}
        return Account(held, changes, airborne, limits)

    def csv_rows(self) -> list[list[str]]:
        """A header and one row per tick."""
        sensors = list(self.ticks[0].sensors) if self.ticks else []
        head = ["t", *self.components, *(f"held:{c}" for c in self.claws), *sensors,
                "op", "com_x", "com_y"]
        rows = [head]
        for t in self.ticks:
            rows.append([repr(t.t), *(t.states[c] for c in self.components),
                         *(str(int(c in t.held)) for c in self.claws),
                         *(_csv(t.sensors[s]) for s in sensors), t.op or "",
                         repr(t.com[0]), repr(t.com[1])])
        return rows


def _csv(v: float | bool) -> str:
    return str(v).lower() if isinstance(v, bool) else repr(v)


@dataclass(frozen=True, slots=True)
class Account:
    """A trace summed up (see the module notes); shares are in [0, 1]."""

    held: dict[str, float]
    changes_per_second: dict[str, float]
    airborne: float
    at_limit: dict[str, float]

    def lines(self) -> list[str]:
        out = []
        if self.held:
            out.append("claws held (share of the time): " + ", ".join(
                f"{c} {share:.0%}" for c, share in self.held.items()))
        out.append("state changes per second: " + ", ".join(
            f"{c} {v:.1f}" for c, v in self.changes_per_second.items()))
        out.append(f"airborne (no bone on the floor): {self.airborne:.0%} of the time")
        if self.at_limit:
            out.append("joints at a limit (share of the time): " + ", ".join(
                f"{j} {share:.0%}" for j, share in self.at_limit.items()))
        return out


def _at_limit(radians: float, limit: tuple[float, float]) -> bool:
    """True if a joint ``radians`` from its drawn angle sits within
    :data:`AT_LIMIT` of an end of its ``limit`` (degrees relative to the drawn
    angle, as the RotaryLimitJoint's are)."""
    lo, hi = limit
    rel = math.degrees(radians)
    return rel <= lo + AT_LIMIT or rel >= hi - AT_LIMIT


def trace(creature: A.Creature, controller: A.Controller | A.Sequence,
          seconds: float | None = None, *, strict: bool = False) -> Trace:
    """Play ``controller`` on ``creature`` as :func:`gpdsl.evaluate` does and
    record every control tick (see the module notes)."""
    from gpdsl.compiler.codegen import compile as compile_controller

    check_controller(controller, creature)
    world = build(creature)
    components = tuple(p.name for p in creature.active)
    acts = world.actuators
    claws = tuple((a.name, a) for a in acts if isinstance(a, ClawActuator))
    bones = tuple((b.body, b.local_end, b.radius, b.mass) for b in world.bones)
    limited = [(part.name, world.joints[world.joint_index[part.name]], part.limit)
               for part in creature.parts(A.Joint) if part.limit is not None]
    labels: tuple[str, ...] = ()
    compiled = None
    read = None
    table: A.OpTable | None = None
    codes: tuple[int, ...] = ()
    if isinstance(controller, A.Sequence):
        table, codes = controller.table, controller.codes
    else:
        compiled = compile_controller(controller, creature, check=False)
        labels = tuple(sensor_label(k) for k in compiled.sensors)
        # Reading is pure: this reader sees what the controller's own sees.
        read = reader(world, compiled.sensors)
    dt = world.dt
    out = Trace(EvalResult(0.0, 0.0, False, 0.0, 0, creature.name, controller.name),
                components=components, claws=tuple(c for c, _ in claws),
                limited=tuple(name for name, *_ in limited))
    seen: list[Any] = []

    def tick(i: int, op: int | None, after: bool) -> None:
        if not after:
            # The world as the tick finds it: what the controller reads.
            seen[:] = [tuple(c for c, a in claws if a.pin is not None),
                       dict(zip(labels, read())) if read is not None else {}]
            return
        m = x = y = 0.0
        airborne = True
        for body, end, r, bm in bones:
            p = body.position
            x += bm * p.x
            y += bm * p.y
            m += bm
            if touches(p.y, body.angle, end, r):
                airborne = False
        played = None
        if table is not None and op is not None:
            played = table.name(codes[op])
        held, sensors = seen
        out.ticks.append(Tick(
            i * dt, {c: A.STATES[a.kind][a.state] for c, a in zip(components, acts)},
            held, sensors, played, (x / m, y / m), airborne))

    # The trajectory only reads the world: the result is the same without it.
    played = simulate(world, controller, compiled=compiled, seconds=seconds,
                      strict=strict, on_tick=tick, trajectory=True)
    assert played.trajectory is not None
    names = [c["name"] for c in played.trajectory["components"]]
    for f in played.trajectory["frames"]:
        poses = f["bones"]
        air = not any(touches(y, a, end, r)
                      for (_, y, a), (_, end, r, _) in zip(poses, bones))
        at = frozenset(name for name, j, limit in limited
                       if _at_limit(poses[j.b][2] - poses[j.a][2], limit))
        out.frames.append((frozenset(names[i] for i in f["held"]), air, at))
    out.result = dataclasses.replace(played, trajectory=None)
    if out.result.exploded:
        # Ticks after the last check that passed show a world already broken.
        out.ticks = [t for t in out.ticks if t.t <= out.result.seconds]
    return out
