"""The compiler agrees bitwise with the interpreter, handles any depth, evaluates
only the taken branch, and keeps source text out of the code it generates."""

from __future__ import annotations

import io
from collections.abc import Iterator
import math
import re
import tokenize

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl
import gpdsl.strategies as gs
from gpdsl import semantics as S
from gpdsl.compiler import codegen
from gpdsl.compiler.analysis import MAX_EXPR_DEPTH
from gpdsl.compiler.codegen import MAX_BLOCK_DEPTH, compile_trees
from gpdsl.compiler.interpret import interpret, let_values, sensor_key
from gpdsl.errors import DslError, DslTypeError
from gpdsl.syntax import ast as A
from gpdsl.syntax.ast import Type
from tests.compile_support import CA, CB, CREATURE, EA, EB, J, STATES, chain, deep_trees, same
from tests.conftest import examples

module = gpdsl.check(gpdsl.parse(CREATURE))
creature = module.creatures[0]


def distinct_sensors(trees: tuple[A.Expr, ...]) -> list[tuple[str, str]]:
    seen: dict[tuple[str, str], None] = {}
    for tree in trees:
        for _, node in A.walk(tree):
            if isinstance(node, A.Sensor):
                seen.setdefault(sensor_key(node))
    return list(seen)


def assert_agrees(ctl: codegen.CompiledController, trees: tuple[A.Expr, ...],
                  state: dict, lets: tuple[A.Let, ...] = ()) -> None:
    values = [state[k] for k in ctl.sensors]
    env = let_values(lets, state)
    want = tuple(interpret(t, state, env) for t in trees)
    got = ctl.roots(values)
    assert len(got) == len(want)
    for w, g in zip(want, got):
        assert same(w, g), (w, g, ctl.source)
        if isinstance(w, float):
            assert math.isfinite(w)
    states = tuple(S.actuator_state(w) for w in want)
    assert ctl(values) == states
    assert ctl.from_state(state) == states


@st.composite
def controller_case(draw: st.DrawFn) -> tuple[A.Creature, A.Controller, list[dict]]:
    c = draw(gs.creatures(max_bones=4))
    ctl = draw(gs.controllers(c, max_depth=8, max_size=40))
    states = draw(st.lists(gs.sensor_states(c), min_size=1, max_size=4))
    return c, ctl, states


@settings(max_examples=examples(2000))
@given(controller_case())
def test_compiled_controllers_agree_with_the_interpreter(case: tuple) -> None:
    c, controller, states = case
    ctl = gpdsl.compile(controller, c)
    trees = tuple(controller.tree(p.name) for p in c.active)
    assert ctl.components == tuple(p.name for p in c.active)
    # The lets the trees need are computed first: their sensors come first.
    needed = A.needed_lets(controller.lets, trees)
    assert list(ctl.sensors) == distinct_sensors((*(lt.expr for lt in needed), *trees))
    for state in states:
        assert_agrees(ctl, trees, state, controller.lets)


@st.composite
def tree_case(draw: st.DrawFn) -> tuple[A.Expr, list[dict]]:
    c = draw(gs.creatures(max_bones=3))
    tree = draw(gs.expressions(c, draw(st.sampled_from(list(Type))), max_depth=12,
                               max_size=80, sensors=draw(st.booleans())))
    return tree, draw(st.lists(gs.sensor_states(c), min_size=1, max_size=4))


@settings(max_examples=examples(2000))
@given(tree_case())
def test_compiled_trees_agree_with_the_interpreter(case: tuple) -> None:
    # Bigger trees than controllers get, and constant-only trees (folding).
    tree, states = case
    ctl = compile_trees([tree])
    for state in states:
        assert_agrees(ctl, (tree,), state)


@pytest.mark.parametrize("src", [
    "angle(j) * 1e308 + elevation(a) * 1e308",  # overflow inside one expression
    "(angle(j) + elevation(a)) - elevation(a)",  # inf - inf after an overflow
    "sin(angle(j) * 1e300 * 1e300)",  # an overflow under a function that raises on inf
    "-(angle(j) * angle(j)) / 0.5",
    "sqrt(angle(j) * 4) + log(elevation(a) * 1e308)",
    "exp(angle(j) * 1000) - exp(elevation(a))",
    "if contact(a) then angle(j) * 1e308 else elevation(a) / elevation(b)",
    "angle(j) / elevation(a) * (elevation(b) - angle(j))",
    "(-8) ** (1 / 3) + 0 ** -1 + angle(j) ** 3",
    "angle(j)", "-angle(j)", "2.5", "-0.0",
    "if true then angle(j) else elevation(a)",
])
@pytest.mark.parametrize("state", STATES)
def test_examples_agree(src: str, state: dict) -> None:
    controller = gpdsl.parse(CREATURE + f"controller c for probe {{ s = {src} k = "
                             "contact(a) xor angle(j) > 1 }").decls[1]
    ctl = gpdsl.compile(controller, creature)
    assert_agrees(ctl, (controller.tree("s"), controller.tree("k")), state)


@pytest.mark.parametrize("name, tree", list(deep_trees(10_000)))
def test_depth_ten_thousand_compiles_and_agrees(name: str, tree: A.Expr) -> None:
    ctl = compile_trees([tree])
    for state in STATES:
        assert_agrees(ctl, (tree,), state)


@pytest.mark.parametrize("depth", sorted({2, MAX_EXPR_DEPTH - 1, MAX_EXPR_DEPTH,
                                          MAX_EXPR_DEPTH + 1, MAX_BLOCK_DEPTH - 1,
                                          MAX_BLOCK_DEPTH, MAX_BLOCK_DEPTH + 1, 201, 3000}))
def test_depths_around_the_limits(depth: int) -> None:
    for _, tree in deep_trees(depth):
        ctl = compile_trees([tree])
        for state in STATES:
            assert_agrees(ctl, (tree,), state)


def test_deep_bool_trees() -> None:
    tree = chain(lambda n, i: A.If(CA, A.Binary("xor", n, CB), A.Binary(">", J, EA)), CB, 10_000)
    ctl = compile_trees([tree])
    for state in STATES:
        assert_agrees(ctl, (tree,), state)


# --- only the taken branch runs ------------------------------------------------------

@pytest.fixture
def counted(monkeypatch: pytest.MonkeyPatch) -> Iterator[dict[str, int]]:
    """Generated code's sin and cos, counting their calls (fresh compilations only)."""
    calls = {"sin": 0, "cos": 0}

    def sin(x: float) -> float:
        calls["sin"] += 1
        return math.sin(x)

    def cos(x: float) -> float:
        calls["cos"] += 1
        return math.cos(x)

    codegen.clear_cache()
    monkeypatch.setitem(codegen._GLOBALS, "_sin", sin)
    monkeypatch.setitem(codegen._GLOBALS, "_cos", cos)
    yield calls
    codegen.clear_cache()


def branchy(depth: int) -> A.Expr:
    """``if contact(a) then sin(..) else cos(..)`` under ``depth`` nested ifs, the
    branches big enough to be statements."""
    then = A.Binary("*", A.Unary("sin", J), A.Binary("/", EA, EB))
    orelse = A.Binary("*", A.Unary("cos", J), A.Binary("/", EB, EA))
    inner: A.Expr = A.If(CA, then, orelse)
    return chain(lambda n, i: A.If(CB, n, A.Num(float(i))), inner, depth)


@pytest.mark.parametrize("depth", [1, 10, MAX_EXPR_DEPTH + MAX_BLOCK_DEPTH + 20, 1000])
def test_only_the_taken_branch_is_evaluated(counted: dict[str, int], depth: int) -> None:
    tree = branchy(depth)
    ctl = compile_trees([tree])
    if depth > MAX_EXPR_DEPTH + MAX_BLOCK_DEPTH:
        assert "def _h" in ctl.source  # the helper-function path is the one tested
    for ca in (True, False):
        state = {**STATES[0], ("contact", "a"): ca, ("contact", "b"): True}
        counted.update(sin=0, cos=0)
        assert_agrees(ctl, (tree,), state)  # roots, states and from_state: 3 calls
        assert counted == ({"sin": 3, "cos": 0} if ca else {"sin": 0, "cos": 3})
    if depth > 1:  # contact(b) false: the outermost if returns a constant
        counted.update(sin=0, cos=0)
        ctl([STATES[0][k] if k[0] != "contact" else False for k in ctl.sensors])
        assert counted == {"sin": 0, "cos": 0}


def test_inline_if_is_lazy(counted: dict[str, int]) -> None:
    tree = A.If(CA, A.Unary("sin", J), A.Unary("cos", J))
    ctl = compile_trees([tree])
    assert "if" in ctl.source and "else:" not in ctl.source  # a conditional expression
    ctl([True, 1.0])
    assert counted == {"sin": 1, "cos": 0}


# --- source text never reaches generated code -------------------------------------------

HOSTILE = """
creature lambda {
  bone __import__ (0, 10) -> (20, 10)
  bone __class__ (20, 10) -> (40, 10)
  bone exec (40, 10) -> (60, 10)
  joint import __import__.end __class__.start
  joint class __class__.end exec.start
  spring eval __import__.mid __class__.mid
  claw os exec.end # "'; __import__('os').system('echo pwned') #
  motor __builtins__ import
  angular globals class
}
controller def for lambda {
  eval = if contact(__import__) then angle(import) * 1e308 else elevation(__class__) / 1e-308
         + angle(class) - 1.7976931348623157e308
  os = contact(exec) xor elevation(exec) > 1e308 or not contact(__class__)
  __builtins__ = 1e308 ** angle(import) + sin(elevation(exec))
  globals = -(1e-308) * log(angle(class))
}
"""
FORBIDDEN = ["lambda", "__import__", "__class__", "exec", "import", "class", "eval", "os.",
             "system", "__builtins__", "globals", "pwned", "'", '"', "#", "\\"]
#: Every name generated code may contain.
ALLOWED = re.compile(r"v|[st]\d+|_h\d+|_run|_TAB|_(sin|cos|sqrt|log|exp|abs|sexp|pow|add|sub|"
                     r"mul|div|num|clamp)|def|return|if|else|not|and|or|True|False")


def test_hostile_names_and_numbers_cannot_reach_generated_code() -> None:
    hostile = gpdsl.check(gpdsl.parse(HOSTILE, "hostile.gp"))
    c, controller = hostile.decls
    ctl = gpdsl.compile(controller, c)
    for text in (ctl.source, codegen.generate(ctl.trees, raw=True)[1]):
        for word in FORBIDDEN:
            assert word not in text, word
        for tok in tokenize.generate_tokens(io.StringIO(text).readline):
            if tok.type == tokenize.NAME:
                assert ALLOWED.fullmatch(tok.string), tok.string
            elif tok.type == tokenize.NUMBER:
                assert math.isfinite(float(tok.string))
            assert tok.type != tokenize.STRING
    assert ctl.__globals__["__builtins__"] == {}  # and nothing to reach from there
    state = {k: (True if k[0] == "contact" else 1e308) for k in ctl.sensors}
    trees = tuple(controller.tree(n) for n in ctl.components)
    assert_agrees(ctl, trees, state)


def test_numbers_beyond_float_range_are_rejected_by_the_parser() -> None:
    with pytest.raises(DslError, match="too large"):
        gpdsl.parse(CREATURE + "controller c for probe { s = 1e999 k = true }")


@pytest.mark.parametrize("bad", [A.Num(math.inf), A.Num(math.nan), A.Num(3)])  # type: ignore[arg-type]
def test_non_finite_or_non_float_constants_are_refused(bad: A.Expr) -> None:
    with pytest.raises((ValueError, TypeError)):
        compile_trees([A.Binary("+", bad, J)])


@pytest.mark.parametrize("tree", [
    A.Unary("__import__('os').system('x')", J),
    A.Binary("); import os; (", J, EA),
])
def test_unknown_operators_are_refused(tree: A.Expr) -> None:
    with pytest.raises(KeyError):
        compile_trees([tree])


# --- the interface ----------------------------------------------------------------------------

def test_sensors_in_order_of_first_appearance() -> None:
    controller = gpdsl.parse(CREATURE + "controller c for probe { s = elevation(b) + "
                             "angle(j) * elevation(b) k = contact(b) or angle(j) > 0 }").decls[1]
    ctl = gpdsl.compile(controller, creature)
    assert ctl.sensors == (("elevation", "b"), ("angle", "j"), ("contact", "b"))
    assert ctl.components == ("s", "k")
    assert ctl([1.0, 2.0, False]) == (2, 0)
    assert ctl([math.nan, math.nan, False]) == (1, 1)


def test_ill_typed_controllers_are_dsl_errors() -> None:
    controller = gpdsl.parse(CREATURE + "controller c for probe { s = true k = 1 }").decls[1]
    with pytest.raises(DslTypeError):
        gpdsl.compile(controller, creature)


def test_sequences_are_not_compiled() -> None:
    seq = gpdsl.parse(CREATURE + "sequence q for probe { s.contract nop }").decls[1]
    with pytest.raises(TypeError, match="sequence"):
        gpdsl.compile(seq, creature)  # type: ignore[arg-type]


def test_gpdsl_compile_is_the_compiler_whatever_was_imported() -> None:
    import gpdsl.compiler.interpret  # noqa: F401  importing submodules rebinds nothing

    controller = gpdsl.parse(CREATURE + "controller c for probe { s = 2 k = false }").decls[1]
    assert gpdsl.compile is gpdsl.compiler.codegen.compile
    assert gpdsl.compile(controller, creature)([]) == (2, 1)


def test_from_state_converts_other_number_types() -> None:
    controller = gpdsl.parse(CREATURE + "controller c for probe { s = angle(j) * elevation(a) "
                             "k = contact(a) }").decls[1]
    ctl = gpdsl.compile(controller, creature)
    for state in ({("angle", "j"): 3, ("elevation", "a"): np.float64(-0.5), ("contact", "a"): 1},
                  {("angle", "j"): 10 ** 400, ("elevation", "a"): 2, ("contact", "a"): 0}):
        want = (S.actuator_state(interpret(controller.tree("s"), state)),
                S.actuator_state(interpret(controller.tree("k"), state)))
        assert ctl.from_state(state) == want


def test_many_components_return_plain_tuples() -> None:
    # 3**9 state combinations: more than the table of constant tuples holds.
    trees = [A.Binary("*", J, A.Num(float(i - 4))) for i in range(9)]
    ctl = compile_trees(trees)
    assert "_TAB[" not in ctl.source
    for state in STATES:
        assert_agrees(ctl, tuple(trees), state)


def test_compiled_code_is_cached_per_trees() -> None:
    a = compile_trees([A.Binary("+", J, EA)], ["x"])
    b = compile_trees([A.Binary("+", J, EA)], ["y"])
    assert a.__code__ is b.__code__  # compiled once
    assert (a.components, b.components) == (("x",), ("y",))
    with pytest.raises(ValueError):
        compile_trees([J], ["x", "y"])
