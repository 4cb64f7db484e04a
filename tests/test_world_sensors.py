"""Sensors: readings on simple poses, contact counting, reading only what is listed."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gpdsl.world.sensors import normalise, read, reader, track_contact
from tests.conftest import examples
from tests.world_support import step, world

POSE = """
creature pose {
    bone body (0.0, 50.0) -> (40.0, 50.0)
    bone up (40.0, 50.0) -> (40.0, 90.0)
    bone down (40.0, 50.0) -> (40.0, 10.0)
    bone back (0.0, 50.0) -> (-40.0, 50.0)
    bone slant (-40.0, 50.0) -> (-80.0, 10.0)
    joint neck body.end up.start
    joint hip body.end down.start
    joint tail body.start back.start
    joint knee back.end slant.start
    gravity 0.0
}
"""


@pytest.mark.parametrize(("key", "expected"), [
    (("elevation", "body"), 0.0),
    (("elevation", "up"), 90.0),
    (("elevation", "down"), -90.0),
    (("elevation", "back"), 180.0),  # (-180, 180]: backward is +180, never -180
    (("elevation", "slant"), -135.0),
    (("angle", "neck"), 90.0),
    (("angle", "hip"), -90.0),
    (("angle", "tail"), 180.0),
    (("angle", "knee"), 45.0),
])
def test_readings_in_the_drawn_pose(key: tuple[str, str], expected: float) -> None:
    w = world(POSE)
    assert read(w, [key])[key] == pytest.approx(expected, abs=1e-9)


def test_readings_follow_rotation() -> None:
    w = world(POSE)
    up = w.bones[1].body
    up.angle = math.radians(-30.0)  # the neck bends forward 30 degrees
    got = read(w, [("angle", "neck"), ("elevation", "up"), ("elevation", "body")])
    assert got == pytest.approx({("angle", "neck"): 60.0, ("elevation", "up"): 60.0,
                                 ("elevation", "body"): 0.0})
    w.bones[0].body.angle = math.radians(200.0)  # wraps past 180
    got = read(w, [("elevation", "body"), ("angle", "neck")])
    assert got[("elevation", "body")] == pytest.approx(-160.0)
    assert got[("angle", "neck")] == pytest.approx(60.0 - 200.0)
    w.bones[0].body.angle = math.radians(-200.0)
    assert read(w, [("angle", "neck")])[("angle", "neck")] == pytest.approx(260.0 - 360.0)


def test_contact_counts_begin_and_separate() -> None:
    w = world("""
creature two {
    bone low (0.0, 0.0) -> (30.0, 0.0)
    bone high (0.0, 80.0) -> (30.0, 80.0)
}
""")
    fn = reader(w, [("contact", "low"), ("contact", "high")])
    assert w.tracked == [True, True]
    step(w, 0.05)
    assert fn() == (True, False)
    step(w, 1.5)  # the high bone has landed
    assert fn() == (True, True)
    w.bones[0].body.position = (15.0, 200.0)  # lift the low one off the floor
    w.bones[0].body.velocity = (0.0, 0.0)
    step(w, 0.05)
    assert fn() == (False, True)
    assert w.contacts[0] == 0


def test_reads_only_listed_sensors() -> None:
    w = world(POSE)
    fn = reader(w, [("angle", "neck")])
    assert w.tracked == [False] * 5  # no contact handler unless a contact is read
    assert len(fn()) == 1
    reader(w, [("contact", "up")])
    assert w.tracked == [False, True, False, False, False]
    assert reader(w, [])() == ()


def test_separate_at_teardown_is_harmless() -> None:
    import gc

    w = world("""
creature s {
    bone b (0.0, 0.0) -> (30.0, 0.0)
}
""")
    track_contact(w, 0)
    step(w, 0.1)
    assert w.contacts == [1]
    counts = w.contacts
    del w
    gc.collect()
    assert counts[0] in (0, 1)


def test_non_finite_angle_reads_zero_or_raises_value_error() -> None:
    w = world(POSE)
    fn = reader(w, [("elevation", "up")])
    w.bones[1].body.angle = math.nan
    assert fn() == (0.0,)
    w.bones[1].body.angle = math.inf
    with pytest.raises(ValueError):  # simulate() scores this as an explosion
        fn()


@settings(max_examples=examples(2000))
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_normalise_range_and_congruence(x: float) -> None:
    r = normalise(x)
    assert -180.0 < r <= 180.0
    if abs(x) < 1e12:
        assert math.isclose(math.remainder(r - x, 360.0), 0.0, abs_tol=1e-6)


@settings(max_examples=examples(500))
@given(st.floats(-720.0, 720.0), st.floats(-720.0, 720.0))
def test_reader_agrees_with_normalise(a: float, b: float) -> None:
    w = world(POSE)
    w.bones[0].body.angle = math.radians(a)
    w.bones[1].body.angle = math.radians(b)
    got = read(w, [("angle", "neck"), ("elevation", "up")])
    assert got[("angle", "neck")] == normalise(math.degrees(math.radians(b) - math.radians(a)
                                                            + math.pi / 2))
    assert got[("elevation", "up")] == normalise(math.degrees(math.radians(b) + math.pi / 2))
