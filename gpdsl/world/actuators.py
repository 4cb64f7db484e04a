"""Active components in the world: springs, angular springs, motors and claws.

Each actuator has a ``state`` (an index into ``ast.STATES[kind]``, the same index
the op-code table and the compiled controllers use) and ``set(state)``, which
changes the physics only when the state changes.

The claw rule
-------------

A claw is a point of a bone (its ``start``, ``mid`` or ``end``).

* **GRIPPING** (state 0) while the claw *touches the floor* pins the claw point
  where it is: a ``PivotJoint`` between the static body and the bone, at the claw
  point's current world position. The claw touches the floor when its bone is in
  contact with the floor (pymunk reports a collision) **and** the claw point's
  surface is within ``CLAW_REACH`` cm of it (``y - radius <= CLAW_REACH``): a bone
  lying on its other end does not grip with a claw held up in the air.
* A claw set to GRIPPING while it does not touch the floor *waits*: it grips at the
  first physics step at which it does (it "grips when it lands").
* **RELEASED** (state 1) removes the pin (or stops waiting). Setting a claw to the
  state it already has changes nothing: a gripping claw stays pinned where it first
  gripped; it does not slide to a new point.
* A claw's **strength** is finite: its pin pulls with at most ``CLAW_STRENGTH``
  times the creature's weight (under standard gravity at least); a bigger load
  makes it slip. Why: a pinned claw point lying on the floor is held twice, by
  the pin and by the floor contact at the same place. Those constraints are
  redundant, and pymunk's iterative solver lets their warm-started impulses
  grow without bound in opposite directions (measured: a million times the
  creature's weight after a few seconds), harmless until the contact point
  vanishes and the pin's impulse lands on the bone in one step: the creature
  shot through the floor at 500 m/s. Capped, the tug of war stays bounded; no
  gait of the example creatures ever needs as much (their peak is about 160
  weights on walker, trot and march play the same as before).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import pymunk

from gpdsl.syntax import ast as A
from gpdsl.world import build as B
from gpdsl.world.sensors import track_contact

__all__ = ["Actuator", "SpringActuator", "AngularActuator", "MotorActuator",
           "ClawActuator", "CLAW_REACH", "CLAW_STRENGTH", "claw_force"]

#: How far (cm) a claw point's surface may be above the floor and still grip.
CLAW_REACH = 1.0
#: The most a gripping claw pulls, in creature weights (see the module notes).
CLAW_STRENGTH = 100.0


class Actuator(Protocol):
    name: str
    kind: str
    state: int

    def set(self, state: int) -> None: ...


def _clamped(world: B.World, what: str, name: str, stiffness: float, kappa: float,
             unit: str) -> float:
    """``stiffness``, or the stiffest the time step integrates (build.py's notes)."""
    top = B.stable_stiffness(kappa, world.dt)
    if stiffness <= top:
        return stiffness
    world.notes.append(f"{what} '{name}': stiffness {stiffness:g} is more than the "
                       f"time step integrates between its bones; simulated at {top:.4g} "
                       f"{unit}. Declare {top:.4g} or less to get what you write, or give "
                       f"its bones more mass: the stiffest spring the step integrates "
                       f"grows with them")
    return top


def _rest_angle(degrees: float) -> float:
    # DampedRotarySpring's rest angle is angle(a) - angle(b); the language's angles
    # are bone b relative to bone a, hence the sign.
    return -math.radians(degrees)


@dataclass(slots=True)
class SpringActuator:
    """A DampedSpring whose rest length is ``lengths[state]``."""

    name: str
    constraint: pymunk.DampedSpring
    lengths: tuple[float, float, float]
    bones: tuple[int, int]
    anchors: tuple[tuple[float, float], tuple[float, float]]
    state: int = 1
    kind: str = "spring"

    @classmethod
    def make(cls, world: B.World, part: A.Spring) -> SpringActuator:
        ia, ib = world.bone_index[part.a.bone], world.bone_index[part.b.bone]
        ba, bb = world.bones[ia], world.bones[ib]
        la, lb = ba.local(part.a.where), bb.local(part.b.where)
        pa, pb = ba.body.local_to_world(la), bb.body.local_to_world(lb)
        drawn = math.dist(pa, pb)
        if part.lengths is not None:
            contracted, relaxed, stretched = (float(v) for v in part.lengths)
        else:
            contracted, relaxed, stretched = (f * drawn for f in B.SPRING_FRACTIONS)
        lengths = (contracted, relaxed, stretched)
        stiffness = part.stiffness if part.stiffness is not None else B.SPRING_STIFFNESS
        kappa = 0.0
        for bone, (x, y) in ((ba, la), (bb, lb)):
            kappa += 1.0 / bone.mass + (x * x + y * y) / bone.body.moment
        stiffness = _clamped(world, "spring", part.name, stiffness, kappa, "per cm")
        damping = part.damping if part.damping is not None else B.SPRING_DAMPING
        c = pymunk.DampedSpring(ba.body, bb.body, la, lb, lengths[1], stiffness, damping)
        c.collide_bodies = False
        world.space.add(c)
        return cls(part.name, c, lengths, (ia, ib), (la, lb))

    def set(self, state: int) -> None:
        if state != self.state:
            self.state = state
            self.constraint.rest_length = self.lengths[state]


@dataclass(slots=True)
class AngularActuator:
    """A DampedRotarySpring across a joint whose rest angle is ``angles[state]``
    degrees from the drawn pose."""

    name: str
    constraint: pymunk.DampedRotarySpring
    angles: tuple[float, float, float]
    joint: int
    state: int = 1
    kind: str = "angular"

    @classmethod
    def make(cls, world: B.World, part: A.AngularSpring) -> AngularActuator:
        ji = world.joint_index[part.joint]
        j = world.joints[ji]
        contracted, relaxed, stretched = (
            float(v) for v in (part.angles or B.ANGULAR_ANGLES))
        angles = (contracted, relaxed, stretched)
        stiffness = part.stiffness if part.stiffness is not None else B.ANGULAR_STIFFNESS
        a, b = world.bones[j.a].body, world.bones[j.b].body
        stiffness = _clamped(world, "angular spring", part.name, stiffness,
                             1.0 / a.moment + 1.0 / b.moment, "per radian")
        damping = part.damping if part.damping is not None else B.ANGULAR_DAMPING
        c = pymunk.DampedRotarySpring(world.bones[j.a].body, world.bones[j.b].body,
                                      _rest_angle(angles[1]), stiffness, damping)
        c.collide_bodies = False
        world.space.add(c)
        return cls(part.name, c, angles, ji)

    def set(self, state: int) -> None:
        if state != self.state:
            self.state = state
            self.constraint.rest_angle = _rest_angle(self.angles[state])


@dataclass(slots=True)
class MotorActuator:
    """A SimpleMotor across a joint: rate -speed / 0 / +speed (radians/s inside)."""

    name: str
    constraint: pymunk.SimpleMotor
    rates: tuple[float, float, float]
    joint: int
    state: int = 1
    kind: str = "motor"

    @classmethod
    def make(cls, world: B.World, part: A.Motor) -> MotorActuator:
        ji = world.joint_index[part.joint]
        j = world.joints[ji]
        speed = math.radians(part.speed if part.speed is not None else B.MOTOR_SPEED)
        c = pymunk.SimpleMotor(world.bones[j.a].body, world.bones[j.b].body, 0.0)
        c.max_force = part.torque if part.torque is not None else B.MOTOR_TORQUE
        c.collide_bodies = False
        world.space.add(c)
        # pymunk's rate r drives angular_velocity(b) - angular_velocity(a) to -r:
        # +speed turns b clockwise relative to a, which rolls a wheel towards +x.
        return cls(part.name, c, (-speed, 0.0, speed), ji)

    def set(self, state: int) -> None:
        if state != self.state:
            self.state = state
            self.constraint.rate = self.rates[state]


def claw_force(world: B.World) -> float:
    """The most a claw of ``world`` pulls: :data:`CLAW_STRENGTH` creature weights,
    under the creature's gravity or standard gravity, whichever is stronger (a
    claw holds in a weightless world too)."""
    g = max(abs(world.creature.setting("gravity")), B.STANDARD_GRAVITY)
    return CLAW_STRENGTH * world.total_mass * g


@dataclass(slots=True, eq=False)  # identity: it is looked up in World.pending
class ClawActuator:
    """A claw (see the module docstring for the rule). ``pin`` is the PivotJoint
    holding the claw point to the floor while it grips."""

    name: str
    world: B.World = field(repr=False)
    bone: int
    local: tuple[float, float]
    strength: float = math.inf
    state: int = 1
    pin: pymunk.PivotJoint | None = None
    kind: str = "claw"

    @classmethod
    def make(cls, world: B.World, part: A.Claw) -> ClawActuator:
        i = world.bone_index[part.at.bone]
        # The rule needs the bone's floor contact, so claw bones are always tracked.
        track_contact(world, i)
        return cls(part.name, world, i, world.bones[i].local(part.at.where),
                   claw_force(world))

    @property
    def holding(self) -> bool:
        return self.pin is not None

    @property
    def waiting(self) -> bool:
        return self.state == 0 and self.pin is None

    def set(self, state: int) -> None:
        if state == self.state:
            return
        self.state = state
        pending = self.world.pending
        if state == 0:
            if not self.try_grip():
                pending.append(self)
        else:
            if self.pin is not None:
                self.world.space.remove(self.pin)
                self.pin = None
            elif self in pending:
                pending.remove(self)

    def try_grip(self) -> bool:
        """Pin the claw if it touches the floor now; True if it holds."""
        world = self.world
        if not world.contacts[self.bone]:
            return False
        bb = world.bones[self.bone]
        p = bb.body.local_to_world(self.local)
        if not p.y - bb.radius <= CLAW_REACH:  # `not <=`: a NaN world never grips
            return False
        # Both anchors given: pymunk's one-pivot form converts the point back to
        # local coordinates in Python, twice the cost, and we know them already.
        self.pin = pymunk.PivotJoint(world.space.static_body, bb.body, p, self.local)
        self.pin.max_force = self.strength
        world.space.add(self.pin)
        return True


def poll_pending(world: B.World) -> None:
    """Give every waiting claw its chance to grip (called once per physics step
    while any claw waits)."""
    pending = world.pending
    i = 0
    while i < len(pending):
        if pending[i].try_grip():
            del pending[i]
        else:
            i += 1
