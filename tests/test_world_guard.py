"""Physical checks: the guard during a simulation, the independent audit of a
trajectory, and what the world does to prevent glitches (claw strength, the
stiffness the time step integrates)."""

from __future__ import annotations

import copy
import math
import os

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl
import gpdsl.strategies as gs
from gpdsl.syntax import ast as A
from gpdsl.world import actuators as act
from gpdsl.world.audit import audit, audit_result, declared_budget
from gpdsl.world.build import STABLE_OMEGA_DT, build
from gpdsl.world.guard import FIXES, REASONS, Guard, energy_budget
from gpdsl.world.simulate import PENALTY, evaluate
from tests.conftest import examples
from tests.world_support import EXAMPLES, example

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")


def adversarial() -> A.Module:
    return gpdsl.check(gpdsl.load(os.path.join(DATA, "adversarial.gp")))


# --- the glitch of the issue --------------------------------------------------------

def test_the_aframe_that_fell_through_the_floor_now_stays_on_it() -> None:
    m = adversarial()
    creature, fell = m.creature("aframe"), m.find("fell")
    r = evaluate(creature, fell, trajectory=True)
    assert not r.exploded and r.invalid is None
    assert abs(r.fitness) < 100.0  # it was 15,450 cm
    assert audit_result(r, creature) == []
    assert min(y for f in r.trajectory["frames"] for _, y, _ in f["bones"]) > -5.0


def test_an_unbounded_claw_brings_the_glitch_back_and_the_guard_catches_it(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # Why claws have a finite strength: without it the pin and the floor contact
    # build up impulses until the creature is shot through the floor.
    monkeypatch.setattr(act, "CLAW_STRENGTH", math.inf)
    m = adversarial()
    creature = m.creature("aframe")
    r = evaluate(creature, m.find("fell"), trajectory=True)
    assert r.exploded and r.invalid == "floor" and r.fitness == PENALTY
    assert "into the floor" in r.why and r.seconds < 5.0
    # The trajectory stops at the last check that passed, so it audits clean.
    assert audit(r.trajectory, creature) == []


def test_a_gripping_claw_pulls_at_most_its_strength() -> None:
    w = build(example("walker").creature("walker"))
    claw = w.claws[0]
    for _ in range(30):
        w.space.step(w.dt)
    claw.set(0)
    assert claw.holding
    assert claw.pin.max_force == pytest.approx(act.CLAW_STRENGTH * w.total_mass * 981.0)


# --- prevention: stiffness the time step integrates --------------------------------

def test_springs_too_stiff_for_the_time_step_are_clamped_and_say_so() -> None:
    m = adversarial()
    w = build(m.creature("lever"))
    springs = [a for a in w.actuators if isinstance(a, act.SpringActuator)]
    assert springs and all(a.constraint.stiffness < 5000.0 for a in springs)
    assert len(w.notes) == 2 and all("stiffness 5000" in n for n in w.notes)
    # The note says what to change, not only what was simulated.
    for a, note in zip(springs, w.notes):
        top = f"{a.constraint.stiffness:.4g}"
        assert f"simulated at {top} per cm. Declare {top} or less" in note
        assert "give its bones more mass" in note
    for a in springs:
        (ia, ib), (la, lb) = a.bones, a.anchors
        kappa = sum(1.0 / w.bones[i].mass + (x * x + y * y) / w.bones[i].body.moment
                    for i, (x, y) in ((ia, la), (ib, lb)))
        assert math.sqrt(a.constraint.stiffness * kappa) * w.dt == pytest.approx(
            STABLE_OMEGA_DT)
    hopper = build(m.creature("hopper"))
    assert any("angular spring 'twist'" in n for n in hopper.notes)


@pytest.mark.parametrize("name", EXAMPLES)
def test_the_example_creatures_need_no_clamp(name: str) -> None:
    assert build(example(name).creature(name)).notes == []


def test_a_clamped_lever_no_longer_tears_itself_apart() -> None:
    m = adversarial()
    creature = m.creature("lever")
    ctl = gpdsl.parse("controller c for lever { pull = if contact(stub) then 2.0 else -2.0 "
                      "push = if contact(tip) then -2.0 else 2.0 a = true b = false }",
                      ).decls[0]
    r = evaluate(creature, ctl, trajectory=True, strict=True)
    assert r.invalid is None and audit_result(r, creature) == []


# --- the guard ------------------------------------------------------------------------

def _walker_world():
    return build(example("walker").creature("walker"))


def test_guard_reports_each_reason() -> None:
    cases = {
        "floor": lambda w: setattr(w.bones[1].body, "position", (80.0, -30.0)),
        "joint": lambda w: setattr(w.bones[0].body, "position", (40.0, 80.0)),
        "energy": lambda w: setattr(w.bones[0].body, "velocity", (1e5, 0.0)),
        "exploded": lambda w: setattr(w.bones[2].body, "position", (math.nan, 3.0)),
    }
    for reason, spoil in cases.items():
        w = _walker_world()
        guard = Guard(w)
        assert guard.check(0.0) is not None and guard.reason is None
        spoil(w)
        assert guard.check(1.5) is None
        assert guard.reason == reason and reason in REASONS and "1.50 s" in guard.why
    # Each reason comes with what to change in the creature (gpdsl run prints it).
    assert set(FIXES) == set(REASONS)
    assert all("stiffness" in fix and "more mass" in fix for fix in FIXES.values())


def test_run_says_how_to_fix_an_invalid_evaluation(monkeypatch: pytest.MonkeyPatch,
                                                   capsys) -> None:
    from gpdsl.cli import main

    monkeypatch.setattr(act, "CLAW_STRENGTH", math.inf)  # the glitch the guard catches
    assert main(["run", os.path.join(DATA, "adversarial.gp") + ":fell"]) == 0
    out = capsys.readouterr().out
    reason = out.split("invalid: ")[1].split(":")[0]
    assert reason in REASONS and f"to fix: {FIXES[reason]}\n" in out


def test_energy_budget_bounds_every_example_gait() -> None:
    for name in EXAMPLES:
        m = example(name)
        creature = m.creature(name)
        budget = energy_budget(build(creature))
        assert budget <= declared_budget(creature) * (1 + 1e-9)
        for decl in m.decls:
            if isinstance(decl, (A.Controller, A.Sequence)):
                r = evaluate(creature, decl, trajectory=True, strict=True)
                assert r.invalid is None
                assert audit_result(r, creature) == [], decl.name


def test_strict_checks_catch_a_glitch_between_two_regular_checks() -> None:
    m = adversarial()
    creature, glitch = m.creature("hopper"), m.find("glitch")
    regular = evaluate(creature, glitch, trajectory=True)
    assert regular.invalid is None
    assert any(f.kind == "joint" for f in audit_result(regular, creature))
    strict = evaluate(creature, glitch, strict=True)
    assert strict.invalid == "joint" and strict.fitness == PENALTY


@settings(max_examples=examples(200))
@given(gs.creatures().flatmap(lambda c: st.tuples(
    st.just(c), st.one_of(gs.controllers(c), gs.sequences(c)))))
def test_a_strictly_valid_evaluation_passes_the_independent_audit(pair) -> None:
    creature, controller = pair
    r = evaluate(creature, controller, 2.0, trajectory=True, strict=True)
    if r.invalid is None:
        assert audit_result(r, creature) == []
    else:
        assert r.exploded and r.fitness == PENALTY and r.why


# --- the audit on doctored trajectories -----------------------------------------------

def _trot():
    m = example("walker")
    creature = m.creature("walker")
    return creature, evaluate(creature, m.find("trot"), trajectory=True)


def test_audit_finds_each_impossible_thing() -> None:
    creature, r = _trot()
    assert audit_result(r, creature) == []
    doctored = {
        "floor": lambda f: f["bones"][1].__setitem__(1, -40.0),
        "joint": lambda f: f["bones"][0].__setitem__(1, 200.0),
        "finite": lambda f: f["bones"][0].__setitem__(0, math.nan),
    }
    for kind, spoil in doctored.items():
        t = copy.deepcopy(r.trajectory)
        spoil(t["frames"][100])
        found = audit(t, creature)
        assert found and found[0].kind == kind and found[0].t == t["frames"][100]["t"]
    t = copy.deepcopy(r.trajectory)
    for frame in t["frames"][200:]:  # everything jumps 30 m forward in 1/60 s
        for bone in frame["bones"]:
            bone[0] += 3000.0
    assert {f.kind for f in audit(t, creature)} == {"energy"}
    lying = copy.deepcopy(r)
    object.__setattr__(lying, "distance", r.distance + 100.0)
    assert [f.kind for f in audit_result(lying, creature)] == ["fitness"]
