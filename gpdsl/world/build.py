"""A checked creature becomes a pymunk world.

Units are the language's: centimetres, seconds, and degrees in the source
(pymunk gets radians). Working in centimetres keeps pymunk's collision slop
(a length) small against a bone's thickness, so contacts are crisp.

How each part becomes physics:

* **bone**: a dynamic body at the bone's midpoint (the centre of mass of a
  uniform segment) with angle 0 and one ``Segment`` shape from ``start`` to
  ``end`` in body-local coordinates. Mass is ``mass`` or ``length * DENSITY``;
  the moment is ``pymunk.moment_for_segment``. Every shape of a creature shares
  one ``ShapeFilter`` group, so a creature's bones never collide with each other.
* **joint**: a ``PivotJoint`` at the shared point, plus a ``RotaryLimitJoint``
  when ``limit lo hi`` is declared. Limits are degrees *relative to the drawn
  pose*: the joint may bend from ``lo`` to ``hi`` degrees away from the
  angle it has in the source (a limit that excludes 0 snaps into range).
* **spring**: a ``DampedSpring`` between the two bone points; its state sets the
  rest length to ``lengths`` (contracted, relaxed, stretched), in cm.
* **angular spring**: a ``DampedRotarySpring`` across its joint's two bones; the
  state sets the rest angle to ``angles`` (degrees, relative to the drawn pose,
  positive = bone b turns counter-clockwise relative to bone a).
* **motor**: a ``SimpleMotor`` across its joint; reverse / off / forward make
  bone b turn relative to bone a at ``-speed`` / 0 / ``+speed`` degrees per second,
  forward being clockwise (the way a wheel turns when it rolls towards +x). Its
  torque is at most ``torque``; "off" holds the joint still up to that torque.
* **claw**: see :mod:`gpdsl.world.actuators`.
* The **floor** is a static segment whose top surface is the line y = 0.

**Stiffness the time step can integrate.** pymunk applies a spring's force
explicitly, once per step, so a spring too stiff for the masses it joins
oscillates faster than the step resolves and gains energy every step until the
creature flies apart (measured: a 5,000 spring on a 0.1 kg foot tore its joints
20 m apart, with no explosion flagged). A spring (angular spring) is therefore
simulated with at most the stiffness at which the two bones alone would
oscillate at ``STABLE_OMEGA_DT`` radians per step: ``k <= (STABLE_OMEGA_DT /
dt)^2 / kappa``, where ``kappa`` bounds the inverse effective mass of the pair
(``1/m_a + 1/m_b + r_a^2/I_a + r_b^2/I_b`` for a spring with anchors ``r`` from
the bones' centres, ``1/I_a + 1/I_b`` for an angular spring). Explicit
integration is stable up to 2 radians per step; the margin covers the
constraints and contacts that couple the pair to the rest of the body. None of
the example creatures comes near the bound; each clamped stiffness is recorded in
:attr:`World.notes` (``gpdsl run`` prints them).

A creature drawn partly below the floor is lifted (vertically, as a whole) until
its lowest bone surface rests on y = 0; otherwise it starts where it is drawn
and falls. Every active component starts in its middle state (index 1: relaxed,
relaxed, off, or for claws index 1: released).

Defaults of every optional property (the README repeats this table):

==========================  =====================================================
bone ``mass``               ``length * DENSITY`` (``DENSITY`` = 0.01 per cm)
bone ``radius``             ``BONE_RADIUS`` = 2 cm
bone ``friction``           ``BONE_FRICTION`` = 1.0 (multiplied by floor friction)
joint ``limit``             none (free pivot)
spring ``stiffness``        ``SPRING_STIFFNESS`` = 500 (force per cm)
spring ``damping``          ``SPRING_DAMPING`` = 20
spring ``lengths``          ``SPRING_FRACTIONS`` = (0.7, 1.0, 1.3) x the anchors'
                            distance in the drawn pose
angular ``angles``          ``ANGULAR_ANGLES`` = (-30, 0, 30) degrees
angular ``stiffness``       ``ANGULAR_STIFFNESS`` = 5e4 (torque per radian)
angular ``damping``         ``ANGULAR_DAMPING`` = 3e3
motor ``speed``             ``MOTOR_SPEED`` = 180 degrees per second
motor ``torque``            ``MOTOR_TORQUE`` = 1e5
==========================  =====================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import pymunk

from gpdsl.syntax import ast as A

__all__ = [
    "World", "BoneBody", "JointInfo", "build", "point_offset",
    "DENSITY", "BONE_RADIUS", "BONE_FRICTION", "SPRING_STIFFNESS", "SPRING_DAMPING",
    "SPRING_FRACTIONS", "ANGULAR_ANGLES", "ANGULAR_STIFFNESS", "ANGULAR_DAMPING",
    "MOTOR_SPEED", "MOTOR_TORQUE", "FRAME_DT", "SUBSTEPS", "ITERATIONS", "COLLISION_SLOP",
    "FLOOR_HALF_LENGTH", "FLOOR_TYPE", "GROUP", "STANDARD_GRAVITY", "STABLE_OMEGA_DT",
    "stable_stiffness",
]

# --- documented defaults (see the module docstring) --------------------------------
DENSITY = 0.01
BONE_RADIUS = 2.0
BONE_FRICTION = 1.0
SPRING_STIFFNESS = 500.0
SPRING_DAMPING = 20.0
SPRING_FRACTIONS = (0.7, 1.0, 1.3)
ANGULAR_ANGLES = (-30.0, 0.0, 30.0)
ANGULAR_STIFFNESS = 5.0e4
ANGULAR_DAMPING = 3.0e3
MOTOR_SPEED = 180.0
MOTOR_TORQUE = 1.0e5

# --- the world ---------------------------------------------------------------------
#: Frames (trajectory records) are 1/60 s apart; each frame is SUBSTEPS physics steps.
FRAME_DT = 1.0 / 60.0
SUBSTEPS = 2
#: Solver iterations: more than pymunk's 10 so joint chains under load stay tight.
ITERATIONS = 20
#: Allowed overlap of shapes in cm (pymunk's default is 0.1): a fortieth of a bone's
#: default radius, so resting contact is crisp but the solver does not jitter.
COLLISION_SLOP = 0.05
#: The floor runs from -FLOOR_HALF_LENGTH to +FLOOR_HALF_LENGTH cm, ten times the
#: position bound at which an evaluation counts as exploded.
FLOOR_HALF_LENGTH = 1.0e6
#: Thickness (radius) of the floor segment: thick so a fast bone cannot tunnel through.
FLOOR_RADIUS = 50.0
FLOOR_TYPE = 1
#: ShapeFilter group of the creature (one creature per space).
GROUP = 1
#: cm/s^2, the default gravity's magnitude.
STANDARD_GRAVITY = 981.0
#: Radians per physics step at which the stiffest spring a pair of bones gets
#: would oscillate (see the module notes).
STABLE_OMEGA_DT = 1.0


def stable_stiffness(kappa: float, dt: float) -> float:
    """The stiffest spring a pair with inverse effective mass ``kappa`` gets at
    time step ``dt`` (see the module notes)."""
    return (STABLE_OMEGA_DT / dt) ** 2 / kappa if kappa > 0.0 else math.inf


def point_offset(where: str, length: float) -> float:
    """Signed distance of ``start``/``mid``/``end`` from the bone's midpoint."""
    return {"start": -0.5, "mid": 0.0, "end": 0.5}[where] * length


@dataclass(slots=True)
class BoneBody:
    """One bone in the world. ``local_start``/``local_end`` are body-local points;
    ``heading0`` is the drawn direction start->end, radians."""

    name: str
    body: pymunk.Body
    shape: pymunk.Segment
    length: float
    radius: float
    mass: float
    heading0: float
    local_start: tuple[float, float]
    local_end: tuple[float, float]

    def local(self, where: str) -> tuple[float, float]:
        (sx, sy), (ex, ey) = self.local_start, self.local_end
        if where == "start":
            return (sx, sy)
        if where == "end":
            return (ex, ey)
        return ((sx + ex) / 2, (sy + ey) / 2)


@dataclass(frozen=True, slots=True)
class JointInfo:
    """A joint: the indices of its bones and its drawn angle (heading of b minus
    heading of a, radians)."""

    name: str
    a: int
    b: int
    angle0: float


@dataclass(slots=True)
class World:
    """A built creature: the space, its bones in declaration order, its joints,
    and the actuators of ``creature.active`` in op-code order.

    ``contacts[i]`` counts the floor contacts of bone ``i`` for the bones whose
    contacts are tracked (claw bones always, others on request, see
    :func:`gpdsl.world.sensors.track_contact`); untracked bones read 0.
    """

    creature: A.Creature
    space: pymunk.Space
    bones: tuple[BoneBody, ...]
    joints: tuple[JointInfo, ...]
    actuators: tuple  # tuple[Actuator, ...]; typed in actuators.py (import cycle)
    claws: tuple  # tuple[ClawActuator, ...], the claws among the actuators
    contacts: list[int]
    lift: float
    dt: float = FRAME_DT / SUBSTEPS
    substeps: int = SUBSTEPS
    bone_index: dict[str, int] = field(default_factory=dict)
    joint_index: dict[str, int] = field(default_factory=dict)
    tracked: list[bool] = field(default_factory=list)
    #: Claws set to GRIPPING that do not touch the floor yet (see actuators.py).
    pending: list = field(default_factory=list)
    #: What the world changed from the creature as written, one sentence each
    #: (a spring's stiffness clamped to what the time step integrates).
    notes: list[str] = field(default_factory=list)
    #: ``clock[0]``: the simulated seconds at the start of the physics step about to
    #: run, what the ``time`` terminal reads (:func:`gpdsl.world.simulate.simulate`
    #: advances it; a one-element list so a generated reader can hold it).
    clock: list[float] = field(default_factory=lambda: [0.0])

    @property
    def total_mass(self) -> float:
        return sum(b.mass for b in self.bones)

    def centre_of_mass(self) -> tuple[float, float]:
        """The creature's centre of mass (each body's position is its bone's centroid)."""
        m = x = y = 0.0
        for b in self.bones:
            p = b.body.position
            m += b.mass
            x += b.mass * p.x
            y += b.mass * p.y
        return (x / m, y / m)

    def states(self) -> tuple[int, ...]:
        return tuple(a.state for a in self.actuators)


def _lowest(creature: A.Creature) -> float:
    low = math.inf
    for b in creature.parts(A.Bone):
        r = b.radius if b.radius is not None else BONE_RADIUS
        low = min(low, b.start[1] - r, b.end[1] - r)
    return low


def build(creature: A.Creature) -> World:
    """Build ``creature`` (already checked) into a fresh pymunk world."""
    # Imported here: actuators.py needs World/BoneBody from this module.
    from gpdsl.world import actuators as act

    space = pymunk.Space()
    space.gravity = (0.0, creature.setting("gravity"))
    space.iterations = ITERATIONS
    space.collision_slop = COLLISION_SLOP

    floor = pymunk.Segment(space.static_body, (-FLOOR_HALF_LENGTH, -FLOOR_RADIUS),
                           (FLOOR_HALF_LENGTH, -FLOOR_RADIUS), FLOOR_RADIUS)
    floor.friction = creature.setting("floor_friction")
    floor.elasticity = 0.0
    floor.collision_type = FLOOR_TYPE
    space.add(floor)

    low = _lowest(creature)
    lift = -low if low < 0.0 else 0.0
    shape_filter = pymunk.ShapeFilter(group=GROUP)

    bones: list[BoneBody] = []
    bone_index: dict[str, int] = {}
    for bone in creature.parts(A.Bone):
        (x0, y0), (x1, y1) = bone.start, bone.end
        y0 += lift
        y1 += lift
        mx, my = (x0 + x1) / 2, (y0 + y1) / 2
        length = math.hypot(x1 - x0, y1 - y0)
        radius = bone.radius if bone.radius is not None else BONE_RADIUS
        mass = bone.mass if bone.mass is not None else length * DENSITY
        ls, le = (x0 - mx, y0 - my), (x1 - mx, y1 - my)
        body = pymunk.Body(mass, pymunk.moment_for_segment(mass, ls, le, radius))
        body.position = (mx, my)
        shape = pymunk.Segment(body, ls, le, radius)
        shape.friction = bone.friction if bone.friction is not None else BONE_FRICTION
        shape.elasticity = 0.0
        shape.filter = shape_filter
        space.add(body, shape)
        bone_index[bone.name] = len(bones)
        bones.append(BoneBody(bone.name, body, shape, length, radius, mass,
                              math.atan2(y1 - y0, x1 - x0), ls, le))

    def world_point(p: A.Point) -> tuple[float, float]:
        bb = bones[bone_index[p.bone]]
        lx, ly = bb.local(p.where)
        pos = bb.body.position
        return (pos.x + lx, pos.y + ly)

    joints: list[JointInfo] = []
    joint_index: dict[str, int] = {}
    for j in creature.parts(A.Joint):
        ia, ib = bone_index[j.a.bone], bone_index[j.b.bone]
        ba, bb = bones[ia].body, bones[ib].body
        pivot = pymunk.PivotJoint(ba, bb, world_point(j.a))
        pivot.collide_bodies = False
        space.add(pivot)
        if j.limit is not None:
            lo, hi = j.limit
            limit = pymunk.RotaryLimitJoint(ba, bb, math.radians(lo), math.radians(hi))
            limit.collide_bodies = False
            space.add(limit)
        joint_index[j.name] = len(joints)
        joints.append(JointInfo(j.name, ia, ib, bones[ib].heading0 - bones[ia].heading0))

    world = World(creature, space, tuple(bones), tuple(joints), (), (),
                  [0] * len(bones), lift, bone_index=bone_index, joint_index=joint_index,
                  tracked=[False] * len(bones))
    actuators: list[act.Actuator] = []
    for part in creature.active:
        match part:
            case A.Spring():
                actuators.append(act.SpringActuator.make(world, part))
            case A.Claw():
                actuators.append(act.ClawActuator.make(world, part))
            case A.AngularSpring():
                actuators.append(act.AngularActuator.make(world, part))
            case A.Motor():
                actuators.append(act.MotorActuator.make(world, part))
    world.actuators = tuple(actuators)
    world.claws = tuple(a for a in actuators if isinstance(a, act.ClawActuator))
    return world
