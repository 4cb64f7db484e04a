"""Evaluation: playback of both genotypes, scoring, trajectories, explosions."""

from __future__ import annotations

import hashlib
import json
import math
import os
import subprocess
import sys

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import gpdsl
from gpdsl import strategies
from gpdsl.compiler.codegen import compile as compile_controller
from gpdsl.errors import DslTypeError
from gpdsl.syntax import ast as A
from gpdsl.world.build import build
from gpdsl.world.simulate import PENALTY, SEQUENCE_PERIOD, EvalResult, evaluate, simulate
from tests.conftest import examples
from tests.world_support import ROOT, example, module

PLAY = """
creature toy {
    bone a (0.0, 20.0) -> (40.0, 20.0)
    bone b (40.0, 20.0) -> (80.0, 20.0)
    joint j a.end b.start
    spring s a.mid b.mid
    claw c a.start
}

sequence beat for toy every 0.25 {
    s.contract nop s.stretch
}

sequence plain for toy {
    s.stretch
}

sequence silent for toy {
}

controller steady for toy every 0.5 {
    s = elevation(b)
    c = contact(a)
}

controller eager for toy {
    s = elevation(b)
    c = contact(a)
}
"""


def test_sequence_plays_one_opcode_per_tick_and_loops() -> None:
    m = module(PLAY)
    toy, beat = m.creature("toy"), m.find("beat")
    r = evaluate(toy, beat, 2.0, trajectory=True)
    frames = r.trajectory["frames"]
    assert frames[0]["op"] is None and frames[0]["states"] == [1, 1]
    ticks = round(0.25 * 120)
    for f in frames[1:]:
        done = round(f["t"] * 120)
        k = (done - 1) // ticks  # ticks happen before steps 0, 30, 60, ...
        assert f["op"] == k % 3
        # op 0 contracts, op 1 is nop (keeps contracted), op 2 stretches
        assert f["states"][0] == (2 if k % 3 == 2 else 0)
        assert f["states"][1] == 1  # the claw is never commanded
    assert r.trajectory["codes"] == ["s.contract", "nop", "s.stretch"]


def test_sequence_default_period_and_empty_sequence() -> None:
    m = module(PLAY)
    toy = m.creature("toy")
    r = evaluate(toy, m.find("plain"), 1.0, trajectory=True)
    first = next(f for f in r.trajectory["frames"] if f["op"] is not None)
    assert first["t"] == pytest.approx(1 / 60)
    assert all(f["op"] == 0 for f in r.trajectory["frames"][1:])
    assert SEQUENCE_PERIOD == 0.25
    r = evaluate(toy, m.find("silent"), 1.0, trajectory=True)
    assert all(f["states"] == [1, 1] and f["op"] is None for f in r.trajectory["frames"])


class _Counting:
    """The real compiled controller, counting how often playback calls it."""

    def __init__(self, inner) -> None:
        self.inner, self.calls = inner, 0
        self.sensors, self.components = inner.sensors, inner.components

    def __call__(self, values):
        self.calls += 1
        return self.inner(values)


@pytest.mark.parametrize(("name", "calls"), [("steady", 20), ("eager", 1200)])
def test_tree_control_period(name: str, calls: int) -> None:
    m = module(PLAY)
    toy, ctl = m.creature("toy"), m.find(name)
    counting = _Counting(compile_controller(ctl, toy))
    r = simulate(build(toy), ctl, compiled=counting, seconds=10.0)
    assert counting.calls == calls
    assert r.steps == 1200
    # The counting wrapper changes nothing: the same result as a plain evaluation.
    assert r == evaluate(toy, ctl, 10.0)


def test_tree_reads_only_its_sensors() -> None:
    m = module(PLAY)
    toy, ctl = m.creature("toy"), m.find("eager")
    w = build(toy)
    simulate(w, ctl, seconds=0.1)
    # contact(a) is read; b's contact is not (a is also the claw's bone anyway).
    assert w.tracked == [True, False]


@pytest.mark.parametrize("name", ["walker"])
def test_walker_moves_forward_with_both_controllers(name: str) -> None:
    m = example(name)
    walker = m.creature(name)
    for ctl in m.controllers:
        r = gpdsl.evaluate(walker, ctl)
        assert not r.exploded
        assert r.distance > 100.0, ctl.name
        assert r.fitness == r.distance


def test_every_example_runs_both_genomes() -> None:
    for name in ("figure61", "walker", "crank"):
        m = example(name)
        kinds = {type(c) for c in m.controllers}
        assert kinds == {A.Controller, A.Sequence}
        for ctl in m.controllers:
            r = evaluate(m.creature(ctl.creature), ctl, 2.0)
            assert not r.exploded and math.isfinite(r.fitness)


def test_figure61_has_exactly_twelve_opcodes() -> None:
    c = example("figure61").creature("figure61")
    assert len(c.parts(A.Spring)) == 2 and len(c.parts(A.Claw)) == 3
    assert len(A.OpTable.of(c)) == 12


def test_absolute_scores_the_magnitude() -> None:
    with open(os.path.join(ROOT, "creatures", "crank.gp")) as f:
        source = f.read()
    m = module(source + "\nsequence back for crank {\n    spin.reverse\n}\n")
    crank, back = m.creature("crank"), m.find("back")
    signed = evaluate(crank, back, 3.0)
    assert signed.distance < -1.0 and signed.fitness == signed.distance
    absolute = evaluate(crank, back, 3.0, absolute=True)
    assert absolute.fitness == -signed.distance == -absolute.distance


def test_duration_setting_and_seconds() -> None:
    m = module(PLAY.replace("claw c a.start", "claw c a.start\n    duration 2.0"))
    toy, beat = m.creature("toy"), m.find("beat")
    assert evaluate(toy, beat).steps == 240
    assert evaluate(toy, beat, 0.5).steps == 60


def test_controller_for_another_creature_is_a_dsl_error() -> None:
    m = module(PLAY)
    walker = example("walker").creature("walker")
    with pytest.raises(DslTypeError, match="is for creature 'toy'"):
        evaluate(walker, m.find("beat"))


BOOM = """
creature boom {
    bone a (0.0, 20.0) -> (50.0, 20.0)
    bone b (50.0, 20.0) -> (100.0, 40.0)
    joint j a.end b.start
    spring s a.mid b.mid stiffness 1e12 damping 0.0
    angular k j angles -90.0 0.0 90.0 stiffness 1e15 damping 0.0
    claw c a.start
}

sequence go for boom every 0.1 {
    s.contract k.stretch c.grip s.stretch k.contract
}

controller flail for boom {
    s = if contact(a) then 2.0 else -2.0
    k = angle(j) - 10.0
    c = elevation(b) > 0.0
}
"""


@pytest.mark.parametrize("name", ["go", "flail"])
def test_absurd_stiffness_explodes_and_is_scored(name: str) -> None:
    m = module(BOOM)
    r = evaluate(m.creature("boom"), m.find(name), trajectory=True)
    assert r.exploded
    assert r.fitness == PENALTY
    assert r.steps < 1200 and math.isfinite(r.distance)
    text = r.to_json()  # finite JSON: no NaN anywhere
    assert json.loads(text)["exploded"] is True
    assert all(f["t"] <= r.seconds + 1e-9 for f in r.trajectory["frames"])


def test_trajectory_contents() -> None:
    m = example("figure61")
    c = m.creature("figure61")
    r = evaluate(c, m.find("inch"), 1.0, trajectory=True)
    t = r.trajectory
    assert t["format"] == "gpdsl-trajectory/1"
    assert len(t["frames"]) == 61
    assert [b["name"] for b in t["bones"]] == [b.name for b in c.parts(A.Bone)]
    assert [x["name"] for x in t["components"]] == [p.name for p in c.active]
    f = t["frames"][-1]
    assert len(f["bones"]) == 4 and all(len(b) == 3 for b in f["bones"])
    assert f["com"][0] - t["frames"][0]["com"][0] == pytest.approx(r.distance)
    assert json.loads(json.dumps(t)) == t
    held = {i for fr in t["frames"] for i in fr["held"]}
    assert held and all(t["components"][i]["kind"] == "claw" for i in held)


def test_motor_forward_turns_b_clockwise_and_angular_spring_reaches_its_angle() -> None:
    m = module("""
creature arm {
    bone a (0.0, 200.0) -> (40.0, 200.0) mass 1000.0
    bone b (40.0, 200.0) -> (80.0, 200.0)
    joint j a.end b.start
    motor m j speed 90.0
    gravity 0.0
}

sequence go for arm {
    m.forward
}
""")
    arm = m.creature("arm")
    w = build(arm)
    simulate(w, m.find("go"), seconds=1.0)
    a, b = (x.body for x in w.bones)
    assert b.angular_velocity - a.angular_velocity == pytest.approx(-math.pi / 2, rel=1e-3)

    m = module("""
creature arm {
    bone a (0.0, 200.0) -> (40.0, 200.0) mass 1000.0
    bone b (40.0, 200.0) -> (80.0, 200.0)
    joint j a.end b.start
    angular k j angles -20.0 0.0 35.0
    gravity 0.0
}

sequence go for arm {
    k.stretch
}
""")
    w = build(m.creature("arm"))
    simulate(w, m.find("go"), seconds=3.0)
    a, b = (x.body for x in w.bones)
    assert math.degrees(b.angle - a.angle) == pytest.approx(35.0, abs=0.1)


def _hash(result: EvalResult) -> str:
    return hashlib.sha256(result.to_json().encode()).hexdigest()


_CHILD = """
import hashlib, sys
from gpdsl import check, load
from gpdsl.world.simulate import evaluate
m = check(load(sys.argv[1]))
for name in sys.argv[2:]:
    ctl = m.find(name)
    r = evaluate(m.creature(ctl.creature), ctl, trajectory=True)
    print(hashlib.sha256(r.to_json().encode()).hexdigest())
"""


def test_deterministic_across_processes() -> None:
    path = os.path.join(ROOT, "creatures", "walker.gp")
    here = [_hash(evaluate(c_for(path, n), example("walker").find(n), trajectory=True))
            for n in ("trot", "march")]
    outs = []
    for seed in ("0", "12345"):
        env = {**os.environ, "PYTHONHASHSEED": seed}
        proc = subprocess.run([sys.executable, "-c", _CHILD, path, "trot", "march"],
                              capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
        assert proc.returncode == 0, proc.stderr
        outs.append(proc.stdout.split())
    assert outs[0] == outs[1] == here


def c_for(path: str, ctl_name: str) -> A.Creature:
    m = example(os.path.basename(path)[:-3])
    return m.creature(m.find(ctl_name).creature)


def test_deterministic_within_a_process() -> None:
    m = example("crank")
    crank = m.creature("crank")
    for ctl in m.controllers:
        first = evaluate(crank, ctl, trajectory=True)
        assert _hash(first) == _hash(evaluate(crank, ctl, trajectory=True))


@settings(max_examples=examples(300), suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_any_creature_and_controller_evaluates_without_raising(data: st.DataObject) -> None:
    creature = data.draw(strategies.creatures(max_bones=4))
    if creature.active and data.draw(st.booleans()):
        ctl: A.Controller | A.Sequence = data.draw(strategies.controllers(creature, max_depth=4))
    else:
        ctl = data.draw(strategies.sequences(creature))
    r = evaluate(creature, ctl, 0.5, trajectory=data.draw(st.booleans()))
    assert math.isfinite(r.fitness) and math.isfinite(r.distance)
    assert r.exploded == (r.fitness == PENALTY)
    json.loads(r.to_json())
    # And the same again: bit-identical.
    assert r == evaluate(creature, ctl, 0.5, trajectory=r.trajectory is not None)


def test_periods_shorter_than_a_step_tick_every_step() -> None:
    m = module(PLAY.replace("every 0.25", "every 0.000001").replace("every 0.5", "every 1e-9"))
    toy = m.creature("toy")
    r = evaluate(toy, m.find("beat"), 0.5, trajectory=True)
    # one op-code per physics step: after 2 steps (one frame) op 1 is playing
    assert [f["op"] for f in r.trajectory["frames"][1:4]] == [1, 0, 2]
    counting = _Counting(compile_controller(m.find("steady"), toy))
    simulate(build(toy), m.find("steady"), compiled=counting, seconds=0.5)
    assert counting.calls == 60


@pytest.mark.parametrize("seconds", [math.nan, math.inf, -1.0])
def test_bad_seconds_raise_value_error(seconds: float) -> None:
    m = module(PLAY)
    with pytest.raises(ValueError, match="seconds"):
        evaluate(m.creature("toy"), m.find("beat"), seconds)


def test_creature_beyond_the_position_bound_counts_as_exploded() -> None:
    m = module(PLAY.replace("(0.0, 20.0) -> (40.0, 20.0)", "(0.0, 2e5) -> (40.0, 2e5)")
               .replace("(40.0, 20.0) -> (80.0, 20.0)", "(40.0, 2e5) -> (80.0, 2e5)"))
    r = evaluate(m.creature("toy"), m.find("beat"))
    assert r.exploded and r.fitness == PENALTY and r.steps == 0 and r.distance == 0.0


@settings(max_examples=examples(300), suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_sequence_frames_follow_the_opcodes(data: st.DataObject) -> None:
    """Every frame's states are the fold of the op-codes played so far, looping,
    "nothing" keeping states; a claw holds only while it is set to grip."""
    creature = data.draw(strategies.creatures(max_bones=3))
    seq = data.draw(strategies.sequences(creature, max_length=12))
    r = evaluate(creature, seq, 1.0, trajectory=True)
    if r.exploded:
        return
    every = seq.every or SEQUENCE_PERIOD
    table = seq.table
    index = {p.name: i for i, p in enumerate(creature.active)}
    states = [1] * len(creature.active)
    played = 0
    for f in r.trajectory["frames"][1:]:
        done = round(f["t"] * 120)
        while seq.codes and math.ceil(played * every * 120 - 1e-9) < done:
            code = seq.codes[played % len(seq.codes)]
            if code != table.nop:
                cmd = table.commands[code]
                states[index[cmd.component]] = cmd.index
            played += 1
        assert f["states"] == states
        assert f["op"] == ((played - 1) % len(seq.codes) if seq.codes else None)
        for i in f["held"]:
            assert creature.active[i].kind == "claw" and f["states"][i] == 0
