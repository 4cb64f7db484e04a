"""Traces (issue 19, items 4 and 5): every control tick of an evaluation, the
evaluation itself unchanged, and what `gpdsl run` says happened."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl
import gpdsl.strategies as gs
from gpdsl.syntax import ast as A
from gpdsl.world.simulate import evaluate
from gpdsl.world.trace import sensor_label, trace
from tests.conftest import examples
from tests.world_support import CREATURES, EXAMPLES, example

ALL = (*EXAMPLES, "quadruped")


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("strict", [False, True])
def test_a_traced_evaluation_is_the_evaluation_bit_for_bit(name: str, strict: bool) -> None:
    m = example(name)
    creature = m.creature(name)
    for decl in (d for d in m.decls if isinstance(d, (A.Controller, A.Sequence))):
        played = trace(creature, decl, strict=strict)
        assert played.result == evaluate(creature, decl, strict=strict), decl.name


@settings(max_examples=examples(100), deadline=None)
@given(st.data())
def test_random_controllers_trace_as_they_evaluate_with_a_tick_each_period(data) -> None:
    creature = data.draw(gs.creatures(max_bones=3))
    every = data.draw(st.sampled_from([None, 0.05, 0.2]))
    ctl = data.draw(gs.controllers(creature, max_size=12, max_lets=2))
    ctl = A.Controller(ctl.name, ctl.creature, ctl.assigns, every, ctl.lets)
    played = trace(creature, ctl, 1.0)
    assert played.result == evaluate(creature, ctl, 1.0)
    if not played.result.exploded:
        # A tick at 0 and every period after (every physics step without one).
        period = every or 1 / 120
        assert len(played.ticks) == round(1.0 / period)
    names = {p.name: A.STATES[p.kind] for p in creature.active}
    sensors = {sensor_label(k) for k in gpdsl.compile(ctl, creature).sensors}
    for t in played.ticks:
        assert set(t.states) == set(names) and all(t.states[c] in names[c] for c in names)
        assert set(t.sensors) == sensors and t.op is None
        assert set(t.held) <= {c.name for c in creature.parts(A.Claw)}
    account = played.account()
    assert all(0.0 <= v <= 1.0 for v in (*account.held.values(), account.airborne,
                                         *account.at_limit.values()))


def test_a_sequence_records_the_op_code_each_tick_plays() -> None:
    m = example("walker")
    march = m.find("march")
    played = trace(m.creature("walker"), march, 2.0)
    assert [t.op for t in played.ticks] == [
        march.table.name(march.codes[k % len(march.codes)]) for k in range(len(played.ticks))]
    assert all(t.sensors == {} for t in played.ticks)


def test_the_account_says_what_the_hand_written_gaits_do() -> None:
    m = example("quadruped")
    account = trace(m.creature("quadruped"), m.find("trot")).account()
    # Diagonal pairs alternate: each claw holds about half the time, every
    # component switches at each 0.3 s tick, the knees work against their limits.
    assert all(0.4 < share < 0.6 for share in account.held.values())
    assert all(abs(v - 3.3) < 0.1 for v in account.changes_per_second.values())
    assert account.airborne == 0.0 and set(account.at_limit) == {
        "fl_knee", "fr_knee", "bl_knee", "br_knee"}
    assert all(share > 0.1 for share in account.at_limit.values())
    # A controller that never grips: the account says its claws never held.
    body = example("walker").creature("walker")
    trees = "".join(f"    {p.name} = {'false' if p.kind == 'claw' else '2.0'}\n"
                    for p in body.active)
    limp = gpdsl.check(gpdsl.parse(gpdsl.format(A.Module((body,))) +
                                   f"\ncontroller limp for walker {{\n{trees}}}\n"))
    still = trace(body, limp.find("limp")).account()
    assert set(still.held.values()) == {0.0}
    assert set(still.changes_per_second.values()) == {0.0}


def _gpdsl(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "gpdsl", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


def test_run_trace_writes_lines_jsonl_and_csv(tmp_path: Path) -> None:
    spec = f"{CREATURES}/walker.gp:trot"
    m = example("walker")
    played = trace(m.creature("walker"), m.find("trot"), strict=True)
    out = _gpdsl("run", spec, "--trace", cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[:len(played.ticks)] == [t.line() for t in played.ticks]
    assert lines[len(played.ticks)] == "walker / trot"
    assert "claws held (share of the time): fl_foot 45%, fr_foot 52%" in out.stdout
    assert "airborne (no bone on the floor): 0% of the time" in out.stdout
    assert _gpdsl("run", spec, "--trace", "t.jsonl", cwd=tmp_path).returncode == 0
    records = [json.loads(x) for x in (tmp_path / "t.jsonl").read_text().splitlines()]
    assert records == [json.loads(json.dumps(t.to_json())) for t in played.ticks]
    assert records[1]["held"] == ["fl_foot", "br_foot"] and "angle(fl_hip)" in \
        records[1]["sensors"]
    assert _gpdsl("run", spec, "--trace", "t.csv", cwd=tmp_path).returncode == 0
    rows = list(csv.reader((tmp_path / "t.csv").open()))
    assert rows[0][:2] == ["t", "fl_foot"] and "held:fl_foot" in rows[0]
    assert len(rows) == len(played.ticks) + 1 and float(rows[1][rows[0].index("com_x")]) \
        == played.ticks[0].com[0]
    bad = _gpdsl("run", spec, "--trace", "t.txt", cwd=tmp_path)
    assert bad.returncode == 1 and "name a .jsonl or .csv file" in bad.stderr
    assert "Traceback" not in bad.stderr and not (tmp_path / "t.txt").exists()


def test_a_flight_between_two_ticks_counts_as_airborne() -> None:
    """The README's inchworm vaults over its front foot between its 0.2 s ticks:
    at no tick is it in the air, but for about a fifth of its time it is."""
    from tests.test_docs import _language_example

    m = gpdsl.check(gpdsl.parse(_language_example()))
    played = trace(m.creature("inchworm"), m.find("vault"))
    assert not any(t.airborne for t in played.ticks)
    assert 0.15 < played.account().airborne < 0.35
    assert len(played.frames) == 601  # 60 a second, from 0 s to 10 s
