"""Shared subexpressions (``let``) in the compiler, interpreter, simplifier,
linter, wire format, diff and language server."""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl
import gpdsl.strategies as gs
from gpdsl import semantics as S
from gpdsl.compiler import codegen
from gpdsl.compiler.codegen import MAX_BLOCK_DEPTH, compile_trees
from gpdsl.compiler.interpret import interpret, let_values
from gpdsl.compiler.simplify import simplify_controller
from gpdsl.lint import warnings
from gpdsl.lsp import completion, hover, navigation
from gpdsl.lsp.analysis import analyse
from gpdsl.show.diff import diff_controllers
from gpdsl.syntax import ast as A
from gpdsl.syntax import wire as W
from gpdsl.syntax.ast import Type
from tests.compile_support import CA, CB, CREATURE, EA, EB, J, STATES, chain, same
from tests.conftest import examples
from tests.test_let import TROT, WALKER

probe = gpdsl.check(gpdsl.parse(CREATURE)).creatures[0]


def probe_controller(body: str) -> A.Controller:
    module = gpdsl.check(gpdsl.parse(CREATURE + "controller c for probe {\n" + body + "\n}\n"))
    ctl = module.decls[1]
    assert isinstance(ctl, A.Controller)
    return ctl


def agree(ctl: A.Controller, creature: A.Creature, state: dict) -> None:
    """Compiled roots and states equal the interpreter's, bit for bit."""
    fn = gpdsl.compile(ctl, creature)
    env = let_values(ctl.lets, state)
    want = tuple(interpret(ctl.tree(n), state, env) for n in fn.components)
    values = [state[k] for k in fn.sensors]
    got = fn.roots(values)
    assert all(same(w, g) for w, g in zip(want, got)), (want, got, fn.source)
    assert fn(values) == tuple(S.actuator_state(w) for w in want)


# --- compiler and interpreter ---------------------------------------------------------

@pytest.fixture
def counted(monkeypatch: pytest.MonkeyPatch) -> Iterator[dict[str, int]]:
    """Generated code's sin, counting its calls (fresh compilations only)."""
    calls = {"sin": 0}

    def sin(x: float) -> float:
        calls["sin"] += 1
        return math.sin(x)

    codegen.clear_cache()
    monkeypatch.setitem(codegen._GLOBALS, "_sin", sin)
    yield calls
    codegen.clear_cache()


def test_a_let_is_computed_once_per_tick_however_often_it_is_used(counted) -> None:
    ctl = probe_controller("let w = sin(angle(j)) * 3.0\nlet v = w + w\n"
                           "s = w * v + w\nk = w > v")
    fn = gpdsl.compile(ctl, probe)
    assert fn.source.count("_sin(") == 1
    assert fn.lets == ctl.lets
    for state in STATES:
        counted["sin"] = 0
        fn([state[k] for k in fn.sensors])
        assert counted["sin"] == 1
        agree(ctl, probe, state)


def test_unused_lets_are_not_computed(counted) -> None:
    ctl = probe_controller("let unused = sin(elevation(b))\nlet w = angle(j)\ns = w\nk = true")
    fn = gpdsl.compile(ctl, probe)
    assert fn.sensors == (("angle", "j"),)  # elevation(b) is never read
    fn([1.0])
    assert counted["sin"] == 0


def test_a_constant_let_is_folded_into_its_uses() -> None:
    ctl = probe_controller("let c = 2.0 * 3.0\ns = angle(j) * c\nk = c > 5.0")
    fn = gpdsl.compile(ctl, probe)
    assert "l0" not in fn.source and "6.0" in fn.source
    for state in STATES:
        agree(ctl, probe, state)


def test_a_let_that_overflows_is_computed_exactly() -> None:
    ctl = probe_controller("let big = angle(j) * 1e308 + elevation(a) * 1e308\n"
                           "s = big - big\nk = big > 1.0")
    for state in STATES:
        agree(ctl, probe, state)


def test_the_names_in_generated_code_are_made_up() -> None:
    ctl = probe_controller("let __import__ = angle(j)\ns = __import__\nk = true")
    fn = gpdsl.compile(ctl, probe)
    assert "__import__" not in fn.source


def test_deep_trees_and_helpers_see_the_lets() -> None:
    # Nesting past MAX_BLOCK_DEPTH moves branches into helper functions, which
    # must receive the lets visible where they are called (a let's own body
    # too, which sees only the lets above it).
    a, b = A.Ref("p", Type.NUM), A.Ref("q", Type.NUM)
    deep_a = chain(lambda n, i: A.If(CB if i % 2 else CA, A.Binary("*", n, a),
                                     A.Num(float(i))), J, 3 * MAX_BLOCK_DEPTH)
    deep_b = chain(lambda n, i: A.If(CA if i % 2 else CB, A.Binary("-", n, b),
                                     A.Binary("+", a, EB)), EA, 3 * MAX_BLOCK_DEPTH)
    lets = (A.Let("p", A.Unary("sin", J)), A.Let("q", deep_a))
    ctl = A.Controller("c", "probe", (A.Assign("s", deep_b), A.Assign("k", A.Bool(True))),
                       lets=lets)
    gpdsl.types.check_controller(ctl, probe)
    fn = gpdsl.compile(ctl, probe)
    assert "def _h" in fn.source
    for state in STATES:
        for ca, cb in ((True, False), (False, True), (True, True)):
            agree(ctl, probe, {**state, ("contact", "a"): ca, ("contact", "b"): cb})


def test_compile_trees_takes_lets() -> None:
    tree = A.Binary("+", A.Ref("x", Type.NUM), A.Num(1.0))
    fn = compile_trees([tree], lets=[A.Let("x", J)])
    assert fn.roots([2.0]) == (3.0,)


def test_the_interpreter_reads_lets_from_its_environment() -> None:
    ctl = probe_controller("let x = angle(j) + 1.0\nlet y = x * x\ns = y\nk = x > 0.0")
    state = STATES[0]
    env = let_values(ctl.lets, state)
    assert env == {"x": 2.0, "y": 4.0}
    assert interpret(ctl.tree("s"), state, env) == 4.0
    with pytest.raises(KeyError):
        interpret(ctl.tree("s"), state)  # a reference needs its let's value


@st.composite
def cases(draw: st.DrawFn) -> tuple[A.Creature, A.Controller, list[dict]]:
    creature = draw(gs.creatures(max_bones=4).filter(lambda c: bool(c.active)))
    ctl = draw(gs.controllers(creature, max_depth=8, max_size=40, max_lets=5))
    return creature, ctl, draw(st.lists(gs.sensor_states(creature), min_size=1, max_size=4))


@settings(max_examples=examples(1000))
@given(cases())
def test_compiled_controllers_with_lets_agree_with_the_interpreter(case) -> None:
    creature, ctl, states = case
    for state in states:
        agree(ctl, creature, state)


# --- simplifier -------------------------------------------------------------------------

def test_simplify_controller_inlines_cheap_and_single_use_lets() -> None:
    ctl = probe_controller("""
    let back = angle(j) < -90.0
    let y = angle(j) * 2.0 + 0.0
    let six = 3.0 * 2.0
    let e = elevation(a)
    let once = elevation(b) * elevation(a)
    let unused = elevation(b)
    s = if back then y * six + once else e + y
    k = not back and back or back
    """)
    out = simplify_controller(ctl)
    assert gpdsl.format(out).splitlines()[1:-1] == [
        "    let back = angle(j) < -90.0",
        "    let y = angle(j) * 2.0",
        "    s = if back then y * 6.0 + elevation(b) * elevation(a) else elevation(a) + y",
        "    k = back",
    ]
    assert simplify_controller(out) == out


def test_a_let_used_only_by_an_unused_let_goes_too() -> None:
    ctl = probe_controller("let p = angle(j) * 2.0\nlet q = p + p\ns = 1.0\nk = true")
    assert simplify_controller(ctl).lets == ()


def size(ctl: A.Controller) -> int:
    return sum(A.size(st.expr) for st in (*ctl.lets, *ctl.assigns))


@settings(max_examples=examples(1000))
@given(cases())
def test_simplify_controller_keeps_meaning_and_never_grows(case) -> None:
    creature, ctl, states = case
    out = simplify_controller(ctl)
    gpdsl.types.check_controller(out, creature)
    assert size(out) <= size(ctl)
    assert simplify_controller(out) == out
    uses = {r.name for st in (*out.lets, *out.assigns) for r in A.refs(st.expr)}
    assert {lt.name for lt in out.lets} <= uses  # no unused let is left
    for state in states:
        e1, e2 = let_values(ctl.lets, state), let_values(out.lets, state)
        for a in ctl.assigns:
            v1, v2 = interpret(a.expr, state, e1), interpret(out.tree(a.target), state, e2)
            assert v1 == v2 or (S.actuator_state(v1) == S.actuator_state(v2) and v1 == v2)


# --- wire, lint, diff ---------------------------------------------------------------------

def test_wire_sends_lets_and_only_when_there_are_some() -> None:
    trot = gpdsl.parse(TROT).decls[1]
    assert isinstance(trot, A.Controller)
    text = W.encode(trot)
    assert '"lets":[["back",' in text and '["Ref","back","Bool"]' in text
    assert W.decode(text) == trot
    plain = A.Controller("k", "walker", trot.assigns[:0])
    assert "lets" not in W.encode(plain)


def test_an_unused_let_is_a_warning_at_the_let() -> None:
    src = WALKER + """
controller k for walker {
    let back = contact(fl_leg)
    let spare = angle(fl_hip)
    let spare2 = spare * 2.0
    fl = 1.0
    br = 1.0
    fl_foot = back
    br_foot = back
}
"""
    found = warnings(gpdsl.check(gpdsl.parse(src, "k.gp")))
    assert [(w.line, w.message) for w in found] == [
        (16, "let 'spare' is used only by lets that no tree uses"),
        (17, "let 'spare2' is never used"),
    ]
    assert all(w.filename == "k.gp" and w.column == 5 for w in found)
    assert warnings(gpdsl.check(gpdsl.parse(TROT))) == []


def test_diff_compares_lets_both_sides_have_and_inlines_the_others() -> None:
    old = probe_controller("let w = angle(j)\nlet z = elevation(a)\ns = w + z\nk = true")
    new = probe_controller("let w = angle(j) * 2.0\ns = w + elevation(b)\nk = true")
    d = diff_controllers(old, new)
    names = [c.name for c in d.components]
    assert names == ["let w", "s", "k"]
    assert d.components[0].actions  # angle(j) became angle(j) * 2.0
    s = d.components[1]
    assert [a.kind for a in s.actions] == ["update"]  # elevation(a) -> elevation(b)


# --- language server ----------------------------------------------------------------------

LSP_TEXT = gpdsl.format(gpdsl.parse(TROT))
LINES = LSP_TEXT.splitlines()


def at(needle: str, nth: int = 0, offset: int = 0) -> tuple[int, int]:
    """0-based (line, col) of the ``nth`` occurrence of ``needle`` (plus ``offset``)."""
    found = [(i, line.index(needle)) for i, line in enumerate(LINES) if needle in line]
    line, col = found[nth]
    return line, col + offset


def test_hover_on_a_reference_shows_its_type_and_its_let() -> None:
    a = analyse(LSP_TEXT)
    assert [d.message for d in a.diagnostics] == []
    found = hover.hover(a, *at("then", 0, -5))  # the 'back' of "if back then"
    assert found is not None
    assert found.markdown.startswith("let `back` : `Bool` of controller `trot`")
    assert "let back = angle(fl_hip) < -90.0" in found.markdown


def test_definition_references_and_rename_of_a_let() -> None:
    a = analyse(LSP_TEXT)
    use = at("br_foot = back", 0, len("br_foot = "))
    definition = at("let back", 0, 4)
    assert navigation.definition(a, *use)[:2] == definition
    refs = navigation.references(a, *use)
    assert len(refs) == 5 and refs[0][:2] == definition
    assert navigation.references(a, *use, include_declaration=False) == refs[1:]
    spans = navigation.rename(a, *use, "behind")
    assert spans == refs
    lines = list(LINES)
    for s in sorted(spans, reverse=True):
        lines[s.line] = lines[s.line][:s.col] + "behind" + lines[s.line][s.end_col:]
    renamed = gpdsl.check(gpdsl.parse("\n".join(lines)))
    assert [lt.name for lt in renamed.decls[1].lets] == ["behind"]  # type: ignore[union-attr]
    for bad, why in (("fl_hip", "part of creature"), ("if", "reserved"),
                     ("9x", "not a name")):
        with pytest.raises(navigation.RenameError, match=why):
            navigation.rename(a, *use, bad)
    assert navigation.rename(a, *at("fl_foot ="), "x") is None  # not a let


def test_document_symbols_list_lets_in_source_order() -> None:
    a = analyse(LSP_TEXT)
    trot = navigation.symbols(a)[1]
    assert [(s.name, s.kind, s.detail) for s in trot.children[:2]] == [
        ("back", "let", "Bool let"), ("fl", "assign", "Num tree")]


def test_completion_offers_the_lets_above_the_cursor() -> None:
    text = WALKER + """
controller k for walker {
    let back = contact(fl_leg)
    let far = elevation(body)
    let last = \n    fl = 1.0
}
"""
    a = analyse(text)
    lines = text.splitlines()
    row = next(i for i, line in enumerate(lines) if line.startswith("    let last ="))
    items = completion.complete(a, row, len("    let last = "))
    labels = [i.label for i in items if i.kind == "let"]
    assert labels == ["back", "far"]  # not 'last': a let cannot use itself


def test_hover_in_a_let_body_and_on_the_word_let() -> None:
    a = analyse(LSP_TEXT)
    body = hover.hover(a, *at("< -90.0"))
    assert body is not None and body.markdown.startswith("expression : `Bool`")
    assert body.markdown.endswith("the body of let `back` in controller `trot`")
    word = hover.hover(a, *at("let back"))
    assert word is not None and word.markdown.startswith("`let`: `let NAME = EXPRESSION`")


# --- a seed controller with lets through evolution ------------------------------------------

def test_a_seed_with_lets_evolves_and_its_best_keeps_them_in_scope(tmp_path) -> None:
    from gpdsl.evolution import rundir as R
    from gpdsl.evolution.engine import evolve
    from tests.evolve_support import WALKER2, write_program

    seed = WALKER2 + """
controller shared for walker every 0.4 {
    let behind = angle(fl_hip) < -90.0
    fl = if behind then 2.0 else -2.0
    br = if behind then 2.0 else -2.0
    fr = if behind then -2.0 else 2.0
    bl = if behind then -2.0 else 2.0
    fl_foot = not behind
    br_foot = not behind
    fr_foot = behind
    bl_foot = behind
}
"""
    program = write_program(tmp_path, seed)
    out = tmp_path / "run"
    evolve(program, "walker", "tree", out=out, workers=1, seed_controllers=["shared"],
           population=8, generations=3, seed=1)
    _, members = R.load_generation(out, 0)
    assert [lt.name for lt in members[0].genotype.lets] == ["behind"]  # type: ignore[union-attr]
    module, best = R.best_of(out)
    creature = module.creature("walker")
    assert creature is not None
    gpdsl.check(module)  # every reference of best.gp names a let above it
    for g in range(3):
        for m in R.load_generation(out, g)[1]:
            gpdsl.types.check_controller(m.genotype, creature)
