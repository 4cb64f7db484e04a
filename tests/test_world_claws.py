"""The claw rule: GRIPPING on the floor pins the claw point; in the air it waits
and grips on landing; RELEASED lets go."""

from __future__ import annotations

import math

import pytest

from gpdsl.world.actuators import CLAW_REACH, ClawActuator, poll_pending
from tests.world_support import world

SLED = """
creature sled {
    bone s (0.0, 0.0) -> (60.0, 0.0)
    claw hook s.start
}
"""


def _run(w, seconds: float, force: tuple[float, float] = (0.0, 0.0)) -> list:
    """Step with a load on the bone's far end; claw points of every step."""
    body = w.bones[0].body
    claw: ClawActuator = w.claws[0]
    far = w.bones[0].local_end
    points = []
    for _ in range(round(seconds / w.dt)):
        if force != (0.0, 0.0):
            body.apply_force_at_world_point(force, body.local_to_world(far))
        if w.pending:
            poll_pending(w)
        w.space.step(w.dt)
        points.append(body.local_to_world(claw.local))
    return points


def test_gripping_claw_holds_its_point_under_load_and_releases() -> None:
    w = world(SLED)
    _run(w, 0.2)  # settle on the floor
    claw = w.claws[0]
    claw.set(0)
    assert claw.holding
    start = w.bones[0].body.local_to_world(claw.local)
    # Pull forward at the other end with twenty times the sled's weight.
    weight = w.bones[0].mass * 981.0
    points = _run(w, 2.0, force=(20 * weight, 0.0))
    assert max(math.dist(p, start) for p in points) < 0.01
    # Pull forward and up: the bone swings up about the claw (and keeps swinging,
    # undamped), while the claw stays put within the pivot's error correction.
    points = _run(w, 2.0, force=(10 * weight, 3 * weight))
    assert w.bones[0].body.angle > math.radians(10.0)
    assert max(math.dist(p, start) for p in points) < 1.0
    claw.set(1)
    assert not claw.holding and claw.pin is None
    assert claw.pin not in w.space.constraints
    points = _run(w, 1.0, force=(20 * weight, 0.0))
    assert math.dist(points[-1], start) > 20.0


def test_without_the_claw_the_same_load_drags_the_sled() -> None:
    w = world(SLED)
    _run(w, 0.2)
    start = w.bones[0].body.local_to_world(w.claws[0].local)
    weight = w.bones[0].mass * 981.0
    points = _run(w, 2.0, force=(20 * weight, 0.0))
    assert math.dist(points[-1], start) > 20.0


def test_claw_set_in_the_air_grips_when_it_lands() -> None:
    w = world("""
creature drop {
    bone s (0.0, 40.0) -> (60.0, 40.0)
    claw hook s.start
}
""")
    claw = w.claws[0]
    claw.set(0)
    assert claw.waiting and w.pending == [claw]
    seen_waiting = 0
    for _ in range(round(1.5 / w.dt)):
        if w.pending:
            seen_waiting += 1
            poll_pending(w)
        w.space.step(w.dt)
    assert seen_waiting > 10  # it did wait in the air
    assert claw.holding and not w.pending
    x, y = w.bones[0].body.local_to_world(claw.local)
    assert y - w.bones[0].radius <= CLAW_REACH
    assert claw.pin is not None


def test_release_while_waiting_cancels() -> None:
    w = world("""
creature drop {
    bone s (0.0, 40.0) -> (60.0, 40.0)
    claw hook s.start
}
""")
    claw = w.claws[0]
    claw.set(0)
    claw.set(1)
    assert not w.pending and not claw.holding
    _run(w, 1.5)
    assert not claw.holding


def test_claw_held_up_does_not_grip_while_the_bone_touches_elsewhere() -> None:
    # The bone lies slanted: its end is on the floor, the claw at its start is
    # 30 cm up. Contact alone is not enough; the claw point must be on the floor.
    w = world("""
creature ramp {
    bone s (0.0, 30.0) -> (60.0, 0.0) mass 1.0
    bone base (60.0, 0.0) -> (100.0, 0.0) mass 100.0
    joint j s.end base.start
    claw hook s.start
    gravity 0.0
}
""")
    w.space.step(w.dt)
    assert w.contacts[0] == 1
    claw = w.claws[0]
    claw.set(0)
    assert claw.waiting and not claw.holding


def test_gripping_twice_keeps_the_first_pin() -> None:
    w = world(SLED)
    _run(w, 0.2)
    claw = w.claws[0]
    claw.set(0)
    pin = claw.pin
    claw.set(0)
    assert claw.pin is pin
    assert sum(c is pin for c in w.space.constraints) == 1


@pytest.mark.parametrize("where", ["start", "mid", "end"])
def test_claw_points(where: str) -> None:
    w = world(SLED.replace("s.start", f"s.{where}"))
    offset = {"start": -30.0, "mid": 0.0, "end": 30.0}[where]
    assert w.claws[0].local == (offset, 0.0)
