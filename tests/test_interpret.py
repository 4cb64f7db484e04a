"""The reference interpreter: total, deep-safe, short-circuiting."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl
import gpdsl.strategies as gs
from gpdsl.compiler.interpret import interpret, sensor_key
from gpdsl.syntax import ast as A
from gpdsl.syntax.ast import Type
from tests.compile_support import CA, CREATURE, EA, EB, J, STATES, CountingState, chain, \
    deep_trees
from tests.conftest import examples

creature = gpdsl.check(gpdsl.parse(CREATURE)).creatures[0]


@st.composite
def tree_and_states(draw: st.DrawFn) -> tuple[A.Expr, list[dict[tuple[str, str], object]]]:
    c = draw(gs.creatures(max_bones=4))
    typ = draw(st.sampled_from(list(Type)))
    tree = draw(gs.expressions(c, typ, max_depth=8, max_size=60))
    states = draw(st.lists(gs.sensor_states(c), min_size=1, max_size=4))
    return tree, states


@settings(max_examples=examples(2000))
@given(tree_and_states())
def test_well_typed_trees_never_raise_and_stay_finite(case: tuple[A.Expr, list]) -> None:
    tree, states = case
    for state in states:
        value = interpret(tree, state)
        if tree.type is Type.NUM:
            assert type(value) is float and math.isfinite(value)
        else:
            assert type(value) is bool


def value_of(src: str, **readings: float | bool) -> float | bool:
    ctl = gpdsl.parse(CREATURE + f"controller c for probe {{ s = {src} k = true }}").decls[1]
    state = {("angle", "j"): 0.0, ("elevation", "a"): 0.0, ("elevation", "b"): 0.0,
             ("contact", "a"): False, ("contact", "b"): False}
    for name, v in readings.items():
        kind, part = name.split("_")
        state[(kind, part)] = v
    return interpret(ctl.tree("s"), state)


@pytest.mark.parametrize("src, readings, want", [
    ("angle(j) / 0", {}, 1.0),
    ("sqrt(-4) + log(0) + log(-1)", {}, 2.0),
    ("exp(1000) - exp(1000)", {}, 0.0),
    ("angle(j) + 1", {"angle_j": math.nan}, 1.0),
    ("angle(j) - angle(j)", {"angle_j": math.inf}, 0.0),
    ("elevation(a) * 2", {"elevation_a": math.inf}, 1.7976931348623157e308),
    ("sin(elevation(a))", {"elevation_a": -math.inf}, math.sin(-1.7976931348623157e308)),
    ("if contact(a) then 2 else 3", {"contact_a": True}, 2.0),
    ("(-8) ** (1 / 3)", {}, 2.0),
    ("-0.0 * 1", {}, -0.0),
])
def test_examples(src: str, readings: dict, want: float) -> None:
    got = value_of(src, **readings)
    assert got == want and math.copysign(1.0, got) == math.copysign(1.0, want)


def test_bool_example() -> None:
    assert value_of("angle(j) > 1 xor contact(b)", angle_j=2.0, contact_b=True) is False
    assert value_of("not (angle(j) < elevation(a))", angle_j=math.nan) is True  # 0 < 0 is false


@pytest.mark.parametrize("name, tree", list(deep_trees(10_000)))
def test_depth_ten_thousand(name: str, tree: A.Expr) -> None:
    assert A.depth(tree) >= 10_000
    for state in STATES:
        value = interpret(tree, state)
        assert type(value) is float and math.isfinite(value)


def test_deep_values_are_right() -> None:
    plus = chain(lambda n, i: A.Binary("+", n, A.Num(1.0)), J, 10_000)
    assert interpret(plus, {("angle", "j"): 0.5}) == 9999.5
    negs = chain(lambda n, i: A.Unary("-", n), J, 10_001)
    assert interpret(negs, {("angle", "j"): 3.0}) == 3.0
    nots = A.If(chain(lambda n, i: A.Unary("not", n), CA, 10_000), J, EA)
    assert interpret(nots, {("contact", "a"): True, ("angle", "j"): 1.0,
                            ("elevation", "a"): 2.0}) == 2.0


def test_only_the_taken_branch_is_evaluated() -> None:
    # The untaken branch is 10,000 nodes of sensor reads: none of them happen.
    heavy = chain(lambda n, i: A.Binary("+", n, EB), EB, 10_000)
    tree = A.If(CA, J, heavy)
    state = CountingState({**STATES[0], ("contact", "a"): True})
    assert interpret(tree, state) == 1.0
    assert state.read == [("contact", "a"), ("angle", "j")]
    state = CountingState({**STATES[0], ("contact", "a"): False})
    interpret(tree, state)
    assert state.read.count(("elevation", "b")) == 10_000 and ("angle", "j") not in state.read


def test_a_missing_reading_is_a_key_error() -> None:
    with pytest.raises(KeyError):
        interpret(A.Binary("+", J, EA), {("angle", "j"): 1.0})


def test_sensor_keys() -> None:
    assert sensor_key(J) == ("angle", "j") and sensor_key(CA) == ("contact", "a")


def test_not_an_expression() -> None:
    with pytest.raises(TypeError):
        interpret("x", {})  # type: ignore[arg-type]
