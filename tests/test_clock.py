"""The clock ``time``: a Num terminal beyond the chapter, the seconds since an
evaluation started (issue 18, item 3).

It is written bare, parses, checks, prints and round-trips like any terminal,
reads simulated time in the world (never a wall clock), and random trees use
it only when evolution is asked to (``--clock``; never with ``--chapter``).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl
from gpdsl import strategies as gs
from gpdsl.compiler.interpret import interpret
from gpdsl.errors import DslError
from gpdsl.genome.generate import ramped_half_and_half, random_tree, sensor_terminals
from gpdsl.syntax import ast as A
from gpdsl.syntax import wire
from gpdsl.syntax.ast import Type
from tests.conftest import examples

ROOT = Path(__file__).resolve().parent.parent
WALKER = ROOT / "creatures" / "walker.gp"

ARM = """
creature arm {
    bone base (0.0, 0.0) -> (40.0, 0.0) mass 5.0
    bone arm (40.0, 0.0) -> (80.0, 0.0)
    joint elbow base.end arm.start
    angular bend elbow
    claw hand arm.end
}
"""

CLOCK = A.Sensor(A.CLOCK, ())


def uses_clock(tree: A.Expr) -> bool:
    return any(node == CLOCK for _, node in A.walk(tree))


# --- the language ------------------------------------------------------------------

def test_time_parses_bare_as_the_clock_and_prints_back() -> None:
    src = ARM + "\ncontroller c for arm {\n    bend = sin(time * 6.0) * 2.0\n    hand = time < 1.5\n}\n"
    module = gpdsl.check(gpdsl.parse(src))
    ctl = module.controllers[0]
    assert ctl.tree("hand") == A.Binary("<", CLOCK, A.Num(1.5))
    assert CLOCK.type is Type.NUM
    assert gpdsl.format(module) == src.lstrip("\n")
    assert gpdsl.parse(gpdsl.format(module)) == module


@pytest.mark.parametrize(("src", "message"), [
    ("bend = time() * 2.0\n    hand = true", "unexpected '('"),
    ("bend = 2.0\n    hand = time", "takes a Bool tree"),
    ("bend = time(elbow)\n    hand = true", "unexpected '('"),
])
def test_time_is_a_bare_num_terminal(src: str, message: str) -> None:
    with pytest.raises(DslError) as err:
        gpdsl.check(gpdsl.parse(ARM + "controller c for arm {\n    " + src + "\n}\n"))
    assert message in str(err.value)
    assert err.value.line is not None


def test_time_is_reserved() -> None:
    with pytest.raises(DslError, match="time"):
        gpdsl.parse("creature c { bone time (0.0, 0.0) -> (1.0, 0.0) }")


def test_the_depth_limit_still_holds_around_the_clock() -> None:
    deep = "(" * 10_001 + "time" + ")" * 10_001
    with pytest.raises(DslError, match="nested too deeply"):
        gpdsl.parse(ARM + f"controller c for arm {{ bend = {deep} hand = true }}")


def test_wire_round_trips_the_clock() -> None:
    tree = A.Binary("+", CLOCK, A.Unary("sin", CLOCK))
    assert wire.decode_tree(wire.encode_tree(tree)) == tree


@settings(max_examples=examples(300))
@given(st.floats(0.0, 1e6), st.floats(-1e3, 1e3))
def test_the_interpreter_and_the_compiler_read_the_same_clock(t: float, k: float) -> None:
    module = gpdsl.check(gpdsl.parse(
        ARM + f"controller c for arm {{ bend = sin(time * {k!r}) * 3.0 hand = time > {k!r} }}"))
    creature, ctl = module.creatures[0], module.controllers[0]
    compiled = gpdsl.compile(ctl, creature)
    assert compiled.sensors == ((A.CLOCK, ""),)
    state = {(A.CLOCK, ""): t}
    expected = []
    for name in compiled.components:
        value = interpret(ctl.tree(name), state)
        if name == "hand":
            expected.append(0 if value else 1)  # grip, release
        else:
            expected.append(0 if value < -1.0 else 2 if value > 1.0 else 1)
    assert compiled([t]) == tuple(expected)


# --- the world ---------------------------------------------------------------------

def _first_grip(src: str) -> float:
    module = gpdsl.check(gpdsl.parse(ARM + src))
    result = gpdsl.evaluate(module.creatures[0], module.controllers[0], seconds=4.0,
                            trajectory=True)
    assert result.trajectory is not None
    hand = [c["name"] for c in result.trajectory["components"]].index("hand")
    for frame in result.trajectory["frames"]:
        if frame["states"][hand] == 0:  # grip
            return float(frame["t"])
    raise AssertionError("the hand never gripped")


def test_the_clock_reads_simulated_seconds_at_every_physics_step() -> None:
    # A tick on physics step i reads i / 120 s; frames are recorded after a step,
    # at (i + 1) / 120 s, every second step: the first frame that shows the grip
    # comes just after 2.5 s.
    t = _first_grip("controller c for arm { bend = 0.0 hand = time >= 2.5 }")
    assert 2.5 < t <= 2.5 + 1 / 60 + 1e-9


def test_the_clock_reads_the_tick_time_of_a_control_period() -> None:
    t = _first_grip("controller c for arm every 0.5 { bend = 0.0 hand = time > 2.4 }")
    assert 2.5 < t <= 2.5 + 1 / 60 + 1e-9


def test_a_clock_controller_is_deterministic_across_processes() -> None:
    src = ("controller sway for walker every 0.1 { fl = sin(time * 5.0) * 3.0 "
           "fr = cos(time * 5.0) * 3.0 bl = -sin(time * 5.0) * 3.0 "
           "br = -cos(time * 5.0) * 3.0 fl_foot = sin(time * 5.0) > 0.0 "
           "fr_foot = sin(time * 5.0) <= 0.0 bl_foot = sin(time * 5.0) <= 0.0 "
           "br_foot = sin(time * 5.0) > 0.0 }")
    text = WALKER.read_text(encoding="utf-8") + src
    module = gpdsl.check(gpdsl.parse(text))
    here = gpdsl.evaluate(module.creature("walker"), module.controllers[-1])
    code = ("import sys, gpdsl; m = gpdsl.check(gpdsl.parse(sys.stdin.read())); "
            "print(gpdsl.evaluate(m.creature('walker'), m.controllers[-1]).to_json())")
    out = subprocess.run([sys.executable, "-c", code], input=text, capture_output=True,
                         text=True, check=True).stdout
    assert json.loads(out) == json.loads(here.to_json())
    assert here.invalid is None and abs(here.distance) > 1.0


# --- generation and options --------------------------------------------------------

def test_the_clock_is_a_num_terminal_only_when_asked_for() -> None:
    walker = gpdsl.load(str(WALKER)).creature("walker")
    assert CLOCK not in sensor_terminals(walker, Type.NUM)
    assert sensor_terminals(walker, Type.NUM, clock=True)[0] == CLOCK
    assert CLOCK not in sensor_terminals(walker, Type.BOOL, clock=True)


@settings(max_examples=examples(200))
@given(gs.creatures(), st.integers(0, 2**32 - 1), st.sampled_from(list(Type)))
def test_random_trees_use_the_clock_only_with_it(creature: A.Creature, seed: int,
                                                  t: Type) -> None:
    without = random_tree(creature, t, np.random.default_rng(seed), 5, "full")
    assert not uses_clock(without)
    with_it = random_tree(creature, t, np.random.default_rng(seed), 5, "full", clock=True)
    assert with_it.type is t


def test_a_population_with_the_clock_reads_it_and_passes_the_checker() -> None:
    walker = gpdsl.load(str(WALKER)).creature("walker")
    pop = ramped_half_and_half(walker, np.random.default_rng(0), 50, 2, 4, clock=True)
    assert sum(any(uses_clock(a.expr) for a in c.assigns) for c in pop) >= 10
    for ctl in pop:
        gpdsl.check(gpdsl.parse(gpdsl.format(A.Module((walker, ctl)))))
    plain = ramped_half_and_half(walker, np.random.default_rng(0), 50, 2, 4)
    assert not any(uses_clock(a.expr) for c in plain for a in c.assigns)


def _evolve(tmp_path: Path, *flags: str) -> dict:
    out = tmp_path / "run"
    subprocess.run([sys.executable, "-m", "gpdsl", "evolve", str(WALKER), "--population", "6",
                    "--generations", "2", "--seconds", "1", "--workers", "1", "-q",
                    "--out", str(out), *flags], check=True)
    return json.loads((out / "run.json").read_text(encoding="utf-8"))


@pytest.mark.parametrize(("flags", "clock"), [
    (("--clock",), True), (("--no-clock",), False), (("--clock", "--chapter"), True),
    (("--chapter",), False),
])
def test_gpdsl_evolve_records_the_clock(tmp_path: Path, flags: tuple[str, ...],
                                        clock: bool) -> None:
    assert _evolve(tmp_path, *flags)["options"]["clock"] is clock


# --- editors -------------------------------------------------------------------------

def test_the_language_server_explains_and_offers_the_clock() -> None:
    from gpdsl.lsp.analysis import analyse
    from gpdsl.lsp.completion import complete
    from gpdsl.lsp.hover import hover

    src = WALKER.read_text(encoding="utf-8") + \
        "controller c for walker { fl = sin(time * 2.0) fr = "
    analysis = analyse(src)
    last = src.split("\n")[-1]
    line = src.count("\n")
    found = hover(analysis, line, last.index("time") + 1)
    assert found is not None and "seconds since the evaluation started" in found.markdown
    labels = [item.label for item in complete(analysis, line, len(last))]
    assert "time" in labels and "angle" in labels


def test_time_is_highlighted_as_a_reserved_word() -> None:
    from pygments.token import Keyword

    from gpdsl.highlight.lexer import GpdslLexer

    tokens = [(t, v) for t, v in GpdslLexer().get_tokens("x = sin(time * 2.0)") if v == "time"]
    assert tokens and all(t in Keyword for t, _ in tokens)


def test_the_readme_clock_example_is_walker_gp_pace_and_walks_as_quoted() -> None:
    import re

    from tests.docs_support import section as doc_section

    text = " ".join(doc_section("The clock").split())
    walker = gpdsl.load(str(WALKER))
    body = walker.creature("walker")
    pace = next(c for c in walker.controllers if c.name == "pace")
    trot = next(c for c in walker.controllers if c.name == "trot")
    # "the trot above with let behind = ... (and every 0.1)": the README's trot
    # with that let is pace, tick for tick
    (let_line,) = re.findall(r"`(let behind = [^`]*)`", text)
    language = doc_section("The language")
    lets = language[language.index("**Shared subexpressions.**"):]
    block = lets.split("```gp\n")[1].split("```")[0]
    old_let = re.search(r"let behind = [^\n]*", block)
    assert old_let is not None
    changed = block.replace(old_let.group(0), let_line).replace("every 0.4", "every 0.1")
    timed = next(c for c in gpdsl.check(gpdsl.parse(changed)).controllers if c.name == "trot")
    a = gpdsl.evaluate(body, timed, trajectory=True)
    b = gpdsl.evaluate(body, pace, strict=True, trajectory=True)
    assert a.trajectory is not None and b.trajectory is not None
    assert [f["states"] for f in a.trajectory["frames"]] == \
        [f["states"] for f in b.trajectory["frames"]]
    distance = re.search(r"walker\.gp:pace` walks ([\d,.]+) cm", text)
    assert distance is not None and b.invalid is None
    assert f"{b.distance:,.1f}" == distance.group(1)
    assert b.distance > gpdsl.evaluate(body, trot).distance
