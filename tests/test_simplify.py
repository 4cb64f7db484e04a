"""The simplifier keeps the meaning on every sensor state, never grows a tree,
and is idempotent."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl
import gpdsl.strategies as gs
from gpdsl import semantics as S
from gpdsl.compiler.interpret import interpret
from gpdsl.compiler.simplify import simplify
from gpdsl.syntax import ast as A
from gpdsl.syntax.ast import Type
from gpdsl.syntax.printer import format_expr
from tests.compile_support import CREATURE, STATES, deep_trees, same
from tests.conftest import examples

creature = gpdsl.check(gpdsl.parse(CREATURE)).creatures[0]

T, F = A.Bool(True), A.Bool(False)
ZERO, NZERO, ONE, MONE = A.Num(0.0), A.Num(-0.0), A.Num(1.0), A.Num(-1.0)

# Patterns that put the rules' redexes into random trees: a, b are Num trees,
# p, q are Bool trees.
NUM_PATTERNS = [
    lambda a, b, p, q: A.Binary("-", a, a),
    lambda a, b, p, q: A.Binary("*", a, ONE),
    lambda a, b, p, q: A.Binary("*", MONE, a),
    lambda a, b, p, q: A.Binary("*", a, NZERO),
    lambda a, b, p, q: A.Binary("+", a, ZERO),
    lambda a, b, p, q: A.Binary("+", NZERO, a),
    lambda a, b, p, q: A.Binary("-", ZERO, a),
    lambda a, b, p, q: A.Binary("-", a, A.Unary("-", b)),
    lambda a, b, p, q: A.Binary("+", A.Unary("-", a), b),
    lambda a, b, p, q: A.Binary("*", A.Unary("-", a), A.Unary("-", b)),
    lambda a, b, p, q: A.Binary("/", a, a),
    lambda a, b, p, q: A.Binary("/", a, MONE),
    lambda a, b, p, q: A.Binary("**", a, ONE),
    lambda a, b, p, q: A.Binary("**", a, NZERO),
    lambda a, b, p, q: A.Binary("**", ONE, a),
    lambda a, b, p, q: A.Unary("-", A.Unary("-", a)),
    lambda a, b, p, q: A.Unary("-", A.Binary("-", a, b)),
    lambda a, b, p, q: A.If(T, a, b),
    lambda a, b, p, q: A.If(p, a, a),
    lambda a, b, p, q: A.If(A.Unary("not", p), a, b),
    lambda a, b, p, q: A.If(p, A.If(p, a, b), b),
    lambda a, b, p, q: A.If(p, a, A.If(p, b, a)),
]
BOOL_PATTERNS = [
    lambda a, b, p, q: A.Unary("not", A.Unary("not", p)),
    lambda a, b, p, q: A.Unary("not", A.Binary(">=", a, b)),
    lambda a, b, p, q: A.Binary("and", p, T),
    lambda a, b, p, q: A.Binary("or", F, p),
    lambda a, b, p, q: A.Binary("xor", p, T),
    lambda a, b, p, q: A.Binary("xor", p, p),
    lambda a, b, p, q: A.Binary("and", p, A.Unary("not", p)),
    lambda a, b, p, q: A.Binary("or", A.Unary("not", p), p),
    lambda a, b, p, q: A.Binary("and", q, q),
    lambda a, b, p, q: A.Binary(">", a, a),
    lambda a, b, p, q: A.Binary("<=", a, a),
    lambda a, b, p, q: A.If(p, T, F),
    lambda a, b, p, q: A.If(p, F, T),
    lambda a, b, p, q: A.If(p, T, q),
    lambda a, b, p, q: A.If(p, q, F),
]


@st.composite
def redexes(draw: st.DrawFn, c: A.Creature, typ: Type, levels: int = 3) -> A.Expr:
    """Random trees with rule patterns applied, up to ``levels`` deep."""
    def sub(t: Type) -> A.Expr:
        if levels > 1 and draw(st.booleans()):
            return draw(redexes(c, t, levels - 1))
        return draw(gs.expressions(c, t, max_depth=4, max_size=12))

    a, b, p, q = sub(Type.NUM), sub(Type.NUM), sub(Type.BOOL), sub(Type.BOOL)
    patterns = NUM_PATTERNS if typ is Type.NUM else BOOL_PATTERNS
    return draw(st.sampled_from(patterns))(a, b, p, q)


@st.composite
def cases(draw: st.DrawFn) -> tuple[A.Expr, list[dict]]:
    c = draw(gs.creatures(max_bones=3))
    typ = draw(st.sampled_from(list(Type)))
    tree = draw(st.one_of(gs.expressions(c, typ, max_depth=8, max_size=60), redexes(c, typ)))
    return tree, draw(st.lists(gs.sensor_states(c), min_size=1, max_size=4))


def equivalent(a: float | bool, b: float | bool) -> bool:
    """Equal values; for a zero the sign may differ (nothing can observe it)."""
    return same(a, b) or (type(a) is float and type(b) is float and a == b == 0.0)


@settings(max_examples=examples(2000))
@given(cases())
def test_simplify_preserves_meaning_on_every_sensor_state(case: tuple) -> None:
    tree, states = case
    simple = simplify(tree)
    for state in states:
        before, after = interpret(tree, state), interpret(simple, state)
        assert equivalent(before, after), (tree, simple, state, before, after)
        assert S.actuator_state(before) == S.actuator_state(after)


@settings(max_examples=examples(2000))
@given(cases())
def test_simplify_is_idempotent_and_never_grows(case: tuple) -> None:
    tree, _ = case
    simple = simplify(tree)
    assert A.size(simple) <= A.size(tree)
    assert A.depth(simple) <= A.depth(tree)
    assert simplify(simple) == simple


@settings(max_examples=examples(500))
@given(st.data())
def test_sign_of_zero_is_not_observable(data: st.DataObject) -> None:
    # Why a rule may turn a 0.0 into -0.0: every operator (and the actuators)
    # gives equal results for equal operands, so equal values stay equal.
    x = data.draw(st.sampled_from([0.0, -0.0]))
    y = data.draw(gs.extreme_floats)
    for op in ("+", "-", "*", "/", "**"):
        for pair in ((x, y), (y, x)):
            assert equivalent(S.BINARY[op](*pair), S.BINARY[op](*(-v if v == 0 else v
                                                                      for v in pair)))
    for op in ("-", "sin", "cos", "sqrt", "log", "exp"):
        assert equivalent(S.UNARY[op](x), S.UNARY[op](-x))


def simplified(src: str) -> str:
    ctl = gpdsl.parse(CREATURE + f"controller c for probe {{ s = {src} k = true }}").decls[1]
    return format_expr(simplify(ctl.tree("s")))


@pytest.mark.parametrize("src, want", [
    ("angle(j) - angle(j)", "0.0"),
    ("elevation(a) / elevation(a)", "1.0"),
    ("2 * 3 + angle(j) * 1", "6.0 + angle(j)"),
    ("(angle(j) + 0) / (elevation(a) * 1)", "angle(j) / elevation(a)"),
    ("1 ** angle(j) + angle(j) ** 0", "2.0"),
    ("angle(j) ** 1 - 0", "angle(j)"),
    ("0 - angle(j)", "-angle(j)"),
    ("angle(j) - -elevation(a)", "angle(j) + elevation(a)"),
    ("-(angle(j) - elevation(a))", "elevation(a) - angle(j)"),
    ("- -angle(j)", "angle(j)"),
    ("-angle(j) * -elevation(a)", "angle(j) * elevation(a)"),
    ("angle(j) * -1", "-angle(j)"),
    ("angle(j) * 0", "0.0"),
    ("sqrt(-16) + log(0) + 1 / 0", "5.0"),
    ("if true then 1 else angle(j)", "1.0"),
    ("if 1 > 2 then angle(j) else elevation(a)", "elevation(a)"),
    ("if contact(a) then angle(j) else angle(j)", "angle(j)"),
    ("if not contact(a) then 1 else angle(j)", "if contact(a) then angle(j) else 1.0"),
    ("if contact(a) then (if contact(a) then 1 else 2) else 3",
     "if contact(a) then 1.0 else 3.0"),
    ("if contact(a) then 1 else (if contact(a) then 2 else 3)",
     "if contact(a) then 1.0 else 3.0"),
    ("if angle(j) > angle(j) then 1 else 2", "2.0"),
    ("if angle(j) >= angle(j) then 1 else 2", "1.0"),
])
def test_num_rules(src: str, want: str) -> None:
    assert simplified(src) == want


@pytest.mark.parametrize("src, want", [
    ("not not contact(a)", "contact(a)"),
    ("not (angle(j) < 2)", "angle(j) >= 2.0"),
    ("contact(a) and true", "contact(a)"),
    ("false or contact(a)", "contact(a)"),
    ("contact(a) and false", "false"),
    ("contact(a) xor true", "not contact(a)"),
    ("contact(a) xor contact(a)", "false"),
    ("contact(a) and not contact(a)", "false"),
    ("not contact(a) or contact(a)", "true"),
    ("if contact(a) then true else false", "contact(a)"),
    ("if contact(a) then false else true", "not contact(a)"),
    ("if contact(a) then true else contact(b)", "contact(a) or contact(b)"),
    ("if contact(a) then contact(b) else false", "contact(a) and contact(b)"),
    ("1 < 2 and 3 >= 3", "true"),
])
def test_bool_rules(src: str, want: str) -> None:
    ctl = gpdsl.parse(CREATURE + f"controller c for probe {{ s = 1 k = {src} }}").decls[1]
    assert format_expr(simplify(ctl.tree("k"))) == want


@pytest.mark.parametrize("src", [
    "angle(j) ** 2.0", "0.0 / angle(j)", "angle(j) + 0.5", "angle(j) * 2.0",
    "angle(j) - elevation(a)", "angle(j) / elevation(a)", "-angle(j)",
    "if contact(a) then angle(j) else 1.0",
])
def test_no_rule_for_these(src: str) -> None:
    # 0 / x is not 0 (0 / 0 is 1), x ** 2 is not x, and so on.
    assert simplified(src) == src


def test_x_minus_x_is_zero_even_for_nan_and_inf_readings() -> None:
    tree = A.Binary("-", A.Sensor("angle", ("j",)), A.Sensor("angle", ("j",)))
    assert simplify(tree) == A.Num(0.0)
    for reading in (math.nan, math.inf, -math.inf, 1e308):
        assert same(interpret(tree, {("angle", "j"): reading}), 0.0)


def test_unchanged_trees_are_returned_as_they_are() -> None:
    ctl = gpdsl.parse(CREATURE + "controller c for probe { s = angle(j) + 1 k = true }").decls[1]
    tree = ctl.tree("s")
    assert simplify(tree) is tree  # positions (for error messages) survive


@pytest.mark.parametrize("name, tree", list(deep_trees(10_000)))
def test_deep_trees(name: str, tree: A.Expr) -> None:
    simple = simplify(tree)
    assert A.size(simple) <= A.size(tree)
    assert simplify(simple) == simple
    for state in STATES:
        assert equivalent(interpret(tree, state), interpret(simple, state))
