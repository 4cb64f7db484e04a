"""Building creatures into pymunk worlds: geometry, defaults, resting contact."""

from __future__ import annotations

import math

import pymunk
import pytest
from hypothesis import given, settings

from gpdsl import strategies
from gpdsl.syntax import ast as A
from gpdsl.world import build as B
from gpdsl.world.actuators import AngularActuator, MotorActuator, SpringActuator
from gpdsl.world.sensors import track_contact
from tests.conftest import examples
from tests.world_support import step, world

ONE_BONE = """
creature stick {
    bone s (0.0, 0.0) -> (100.0, 0.0)
}
"""

TWO = """
creature pair {
    bone a (0.0, 40.0) -> (40.0, 40.0)
    bone b (40.0, 40.0) -> (40.0, 0.0)
    joint j a.end b.start
    spring s a.start b.end
    angular k j
    motor m j
}
"""


def test_pymunk_is_the_pinned_version() -> None:
    # The resting test below is what would catch 7.4.0's regression; the pin is
    # what keeps it away.
    assert pymunk.version == "7.3.1"


def test_resting_bone_stays_on_the_floor_for_ten_seconds() -> None:
    w = world(ONE_BONE)
    bone = w.bones[0]
    track_contact(w, 0)
    # Drawn at y=0 with radius 2: lifted to rest exactly on the floor.
    assert w.lift == pytest.approx(B.BONE_RADIUS)
    lowest, highest, lost_contact = math.inf, -math.inf, 0
    for _ in range(round(10.0 / w.dt)):
        w.space.step(w.dt)
        y = bone.body.position.y
        lowest, highest = min(lowest, y), max(highest, y)
        lost_contact += w.contacts[0] == 0
    r = bone.radius
    # It neither sinks into the floor (beyond pymunk's allowed overlap) nor hops.
    assert lowest >= r - 2 * B.COLLISION_SLOP
    assert highest <= r + 0.01
    assert lost_contact == 0
    assert abs(bone.body.position.x - 50.0) < 0.01
    assert abs(bone.body.angle) < 1e-3


def test_dropped_bone_lands_and_stays() -> None:
    w = world("""
creature stick {
    bone s (0.0, 30.0) -> (60.0, 30.0)
}
""")
    body = w.bones[0].body
    step(w, 1.5)
    landed = body.position
    assert landed.y == pytest.approx(B.BONE_RADIUS, abs=2 * B.COLLISION_SLOP)
    step(w, 8.5)
    assert body.position.y == pytest.approx(landed.y, abs=0.01)
    assert body.position.x == pytest.approx(landed.x, abs=0.01)


def test_defaults_for_every_optional_property() -> None:
    w = world(TWO)
    a, b = w.bones
    assert a.mass == pytest.approx(40.0 * B.DENSITY)
    assert a.radius == B.BONE_RADIUS
    assert a.shape.friction == B.BONE_FRICTION
    assert a.body.moment == pytest.approx(
        pymunk.moment_for_segment(a.mass, a.local_start, a.local_end, a.radius))
    spring, angular, motor = w.actuators
    assert isinstance(spring, SpringActuator)
    drawn = math.dist((0.0, 40.0), (40.0, 0.0))
    assert spring.lengths == pytest.approx(tuple(f * drawn for f in B.SPRING_FRACTIONS))
    assert spring.constraint.stiffness == B.SPRING_STIFFNESS
    assert spring.constraint.damping == B.SPRING_DAMPING
    assert spring.constraint.rest_length == pytest.approx(drawn)  # starts relaxed
    assert isinstance(angular, AngularActuator)
    assert angular.angles == B.ANGULAR_ANGLES
    assert angular.constraint.stiffness == B.ANGULAR_STIFFNESS
    assert angular.constraint.damping == B.ANGULAR_DAMPING
    assert isinstance(motor, MotorActuator)
    assert motor.rates == pytest.approx((-math.radians(B.MOTOR_SPEED), 0.0,
                                         math.radians(B.MOTOR_SPEED)))
    assert motor.constraint.max_force == B.MOTOR_TORQUE
    assert w.states() == (1, 1, 1)
    assert w.creature.setting("gravity") == w.space.gravity.y == -981.0


def test_declared_properties_override_defaults() -> None:
    w = world("""
creature pair {
    bone a (0.0, 40.0) -> (40.0, 40.0) mass 3.0 radius 1.5 friction 0.25
    bone b (40.0, 40.0) -> (40.0, 0.0)
    joint j a.end b.start limit -10.0 20.0
    spring s a.start b.end stiffness 10.0 damping 2.0 lengths 10.0 20.0 30.0
    angular k j angles -5.0 1.0 5.0 stiffness 7.0 damping 3.0
    motor m j speed 90.0 torque 11.0
    gravity -100.0
    floor friction 0.5
}
""")
    a = w.bones[0]
    assert (a.mass, a.radius, a.shape.friction) == (3.0, 1.5, 0.25)
    spring, angular, motor = w.actuators
    assert spring.lengths == (10.0, 20.0, 30.0)
    assert spring.constraint.rest_length == 20.0
    assert (spring.constraint.stiffness, spring.constraint.damping) == (10.0, 2.0)
    assert angular.angles == (-5.0, 1.0, 5.0)
    assert angular.constraint.rest_angle == pytest.approx(-math.radians(1.0))
    assert motor.rates == pytest.approx((-math.pi / 2, 0.0, math.pi / 2))
    assert motor.constraint.max_force == 11.0
    assert w.space.gravity.y == -100.0
    limits = [c for c in w.space.constraints if isinstance(c, pymunk.RotaryLimitJoint)]
    assert len(limits) == 1
    assert (limits[0].min, limits[0].max) == pytest.approx((math.radians(-10), math.radians(20)))


def test_a_creature_does_not_collide_with_itself() -> None:
    # Two crossing bones, not jointed, no gravity: only a collision could move them.
    w = world("""
creature x {
    bone a (0.0, 10.0) -> (40.0, 50.0)
    bone b (0.0, 50.0) -> (40.0, 10.0)
    gravity 0.0
}
""")
    groups = {b.shape.filter.group for b in w.bones}
    assert groups == {B.GROUP}
    (sa, sb) = (b.shape for b in w.bones)
    assert sa.shapes_collide(sb).points  # they do overlap ...
    step(w, 0.5)
    for b in w.bones:  # ... and nothing pushes them apart
        assert b.body.velocity.length == 0.0 and b.body.angular_velocity == 0.0


def test_floor_top_is_y_zero_and_long() -> None:
    w = world(ONE_BONE)
    floor = next(s for s in w.space.shapes if s.body is w.space.static_body)
    assert floor.bb.top == pytest.approx(0.0)
    assert floor.bb.left <= -B.FLOOR_HALF_LENGTH and floor.bb.right >= B.FLOOR_HALF_LENGTH


def test_creature_above_floor_is_not_moved() -> None:
    w = world("""
creature up {
    bone s (0.0, 30.0) -> (10.0, 30.0)
}
""")
    assert w.lift == 0.0
    assert w.bones[0].body.position == (5.0, 30.0)


def test_joint_limit_is_relative_to_drawn_pose() -> None:
    # Bone b hangs down from a; gravity would swing a fully; the limit stops the
    # joint at 20 degrees from the drawn right angle.
    w = world("""
creature arm {
    bone a (0.0, 100.0) -> (40.0, 100.0) mass 1000.0
    bone b (40.0, 100.0) -> (80.0, 100.0)
    joint j a.end b.start limit -20.0 20.0
}
""")
    w.space.add(pymunk.PivotJoint(w.space.static_body, w.bones[0].body, (0.0, 100.0)),
                pymunk.PivotJoint(w.space.static_body, w.bones[0].body, (40.0, 100.0)))
    step(w, 2.0)
    rel = math.degrees(w.bones[1].body.angle - w.bones[0].body.angle)
    assert rel == pytest.approx(-20.0, abs=0.5)


@settings(max_examples=examples(200))
@given(strategies.creatures())
def test_every_generated_creature_builds(c: A.Creature) -> None:
    w = B.build(c)
    assert [b.name for b in w.bones] == [b.name for b in c.parts(A.Bone)]
    assert [a.name for a in w.actuators] == [p.name for p in c.active]
    # Nothing starts below the floor.
    for b in w.bones:
        for pt in (b.local_start, b.local_end):
            assert b.body.local_to_world(pt).y - b.radius >= -1e-9
    # Joints are where the source says, relative to each other.
    for j, decl in zip(w.joints, c.parts(A.Joint)):
        pa = w.bones[j.a].body.local_to_world(w.bones[j.a].local(decl.a.where))
        pb = w.bones[j.b].body.local_to_world(w.bones[j.b].local(decl.b.where))
        assert math.dist(pa, pb) < 1e-6

