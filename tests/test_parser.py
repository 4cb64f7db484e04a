"""The grammar and the parser: precedence, canonical constants, limits, bad input."""

from __future__ import annotations

import importlib.resources

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lark import Lark

import gpdsl
from gpdsl.errors import DslError, DslSyntaxError, DslTypeError
from gpdsl.syntax import ast as A
from gpdsl.syntax.parser import MAX_DEPTH, grammar
from tests.conftest import examples

GRAMMAR = (importlib.resources.files("gpdsl.grammars") / "gpdsl.lark").read_text()

HEAD = """creature c {
    bone a (0, 0) -> (10, 0)
    bone b (10, 0) -> (20, 0)
    joint j a.end b.start
    spring s a.mid b.mid
}
"""


def expr(src: str) -> A.Expr:
    module = gpdsl.parse(HEAD + f"controller k for c {{ s = {src} }}")
    return module.decls[1].assigns[0].expr


def test_grammar_is_conflict_free_lalr() -> None:
    # strict=True turns shift/reduce conflicts and terminal collisions into errors.
    Lark(GRAMMAR, parser="lalr", lexer="contextual", strict=True)


def test_grammar_ships_in_the_package() -> None:
    assert "creature" in GRAMMAR
    assert grammar().options.parser == "lalr"


@pytest.mark.parametrize(
    "src, dumped",
    [
        ("1 + 2 * 3", "Binary('+', Num(1.0), Binary('*', Num(2.0), Num(3.0)))"),
        ("(1 + 2) * 3", "Binary('*', Binary('+', Num(1.0), Num(2.0)), Num(3.0))"),
        ("1 - 2 - 3", "Binary('-', Binary('-', Num(1.0), Num(2.0)), Num(3.0))"),
        ("2 ** 3 ** 2", "Binary('**', Num(2.0), Binary('**', Num(3.0), Num(2.0)))"),
        ("-2 ** 2", "Unary('-', Binary('**', Num(2.0), Num(2.0)))"),
        ("2 ** -1", "Binary('**', Num(2.0), Num(-1.0))"),
        ("-1.5", "Num(-1.5)"),
        ("- 1.5", "Num(-1.5)"),
        ("-(1.5)", "Unary('-', Num(1.5))"),
        ("-(-1.5)", "Unary('-', Num(-1.5))"),
        ("--1.5", "Unary('-', Num(-1.5))"),
        ("-0.0", "Num(-0.0)"),
        ("1e3", "Num(1000.0)"),
        ("1e+16", "Num(1e+16)"),
        (".5", "Num(0.5)"),
        ("-angle(j)", "Unary('-', Sensor('angle', ('j',)))"),
        ("sin(angle(j)) * 2", "Binary('*', Unary('sin', Sensor('angle', ('j',))), Num(2.0))"),
        ("if contact(a) then 1 else -1",
         "If(Sensor('contact', ('a',)), Num(1.0), Num(-1.0))"),
        ("if true then 1 else if false then 2 else 3",
         "If(Bool(True), Num(1.0), If(Bool(False), Num(2.0), Num(3.0)))"),
        ("(if true then 1 else 2) + 3",
         "Binary('+', If(Bool(True), Num(1.0), Num(2.0)), Num(3.0))"),
    ],
)
def test_arithmetic_precedence(src: str, dumped: str) -> None:
    assert A.dump(expr(src)) == dumped


@pytest.mark.parametrize(
    "src, dumped",
    [
        ("not contact(a) and contact(b)",
         "Binary('and', Unary('not', Sensor('contact', ('a',))), Sensor('contact', ('b',)))"),
        ("true or false and true",
         "Binary('or', Bool(True), Binary('and', Bool(False), Bool(True)))"),
        ("true or false xor true",
         "Binary('or', Bool(True), Binary('xor', Bool(False), Bool(True)))"),
        ("true xor false and true",
         "Binary('xor', Bool(True), Binary('and', Bool(False), Bool(True)))"),
        ("not 1 > 2", "Unary('not', Binary('>', Num(1.0), Num(2.0)))"),
        ("1 + 2 >= 3 * 4",
         "Binary('>=', Binary('+', Num(1.0), Num(2.0)), Binary('*', Num(3.0), Num(4.0)))"),
    ],
)
def test_boolean_precedence(src: str, dumped: str) -> None:
    # The root is a Bool, which the parser accepts; the checker would reject it here.
    assert A.dump(expr(src)) == dumped


def test_comparisons_do_not_chain() -> None:
    with pytest.raises(DslSyntaxError):
        expr("1 < 2 < 3")


def test_keywords_are_reserved() -> None:
    with pytest.raises(DslSyntaxError, match="'if' is a reserved word"):
        gpdsl.parse("creature if { bone a (0, 0) -> (1, 0) }")
    with pytest.raises(DslSyntaxError, match="'sin' is a reserved word"):
        gpdsl.parse("creature c { bone sin (0, 0) -> (1, 0) }")


def test_python_keywords_are_ordinary_names() -> None:
    m = gpdsl.parse("creature lambda { bone import (0, 0) -> (1, 0) claw class import.end }")
    assert m.decls[0].name == "lambda"


def test_sequences_are_lists_of_integer_opcodes() -> None:
    m = gpdsl.parse(HEAD + "sequence q for c every 0.5 { s.contract nop s.stretch s.relax nop }")
    seq = m.decls[1]
    assert isinstance(seq, A.Sequence)
    assert seq.codes == (0, 3, 2, 1, 3)
    assert seq.table.nop == 3 and seq.every == 0.5
    # Every invalid code is canonicalised to the one NOP.
    assert A.Sequence("q", "c", seq.table, (0, 7, -2, 99)).codes == (0, 3, 3, 3)


@pytest.mark.parametrize(
    "body, message, col",
    [
        ("s.grip", "spring 's' has no state 'grip'; expected one of contract, relax, stretch", 20),
        ("a.contract", "'a' is not an active component of creature 'c'", 20),
        ("nop t.relax", "'t' is not an active component", 24),
    ],
)
def test_sequence_commands_are_resolved(body: str, message: str, col: int) -> None:
    with pytest.raises(DslTypeError) as info:
        gpdsl.parse(HEAD + f"sequence q for c {{ {body} }}")
    assert message in info.value.message
    assert (info.value.line, info.value.column) == (7, col)


def test_sequence_for_unknown_creature() -> None:
    with pytest.raises(DslTypeError, match="unknown creature 'zz'") as info:
        gpdsl.parse(HEAD + "sequence q for zz { nop }")
    assert (info.value.line, info.value.column) == (7, 16)


def test_nesting_1000_deep_is_accepted_and_every_pass_handles_it() -> None:
    src = "(" * 1000 + "angle(j)" + ")" * 1000
    minus = "-(" * 1000 + "angle(j)" + ")" * 1000
    for text in (src, minus):
        tree = expr(text)
        module = gpdsl.parse(HEAD + f"controller k for c {{ s = {text} }}")
        gpdsl.check(module)
        assert gpdsl.parse(gpdsl.format(module)) == module
        assert hash(tree) == hash(expr(text))
        assert repr(tree)


def test_deepest_accepted_nesting_roundtrips() -> None:
    text = "-(" * (MAX_DEPTH - 2) + "angle(j)" + ")" * (MAX_DEPTH - 2)
    module = gpdsl.parse(HEAD + f"controller k for c {{ s = {text} }}")
    gpdsl.check(module)
    out = gpdsl.format(module)
    assert gpdsl.parse(out) == module
    assert A.depth(module.decls[1].assigns[0].expr) == MAX_DEPTH - 1


@pytest.mark.parametrize("n", [MAX_DEPTH + 1, 100_000])
def test_too_deep_nesting_is_a_clean_error(n: int) -> None:
    with pytest.raises(DslSyntaxError, match="nested too deeply"):
        gpdsl.parse(HEAD + "controller k for c { s = " + "(" * n + "1" + ")" * n + " }")
    with pytest.raises(DslSyntaxError, match="nested too deeply"):
        gpdsl.parse(HEAD + "controller k for c { s = " + "-" * n + "1 }")


@pytest.mark.parametrize(
    "text, message",
    [
        ("", "empty program"),
        ("  # only a comment\n", "empty program"),
        ("\x00\x01\x02", "unexpected character '\\x00'"),
        ("creature c { bone a (0, 0) -> (1e999, 0) }", "too large"),
        ("creature c { bone a (0, 0) -> (" + "9" * 400 + ", 0) }", "too large"),
        ("creature c @", "unexpected character '@'"),
        ("creature c { bone a (0, 0) -> (1, 0) ", "unexpected end of file"),
        ("controller k for c { s = 1 + }", "unexpected '}'"),
        ("controller k for c { s = head }", "a bare name ('head') is not an expression"),
        ("creature c { bone a (0, 0) -> (1, 0) claw k a.top }",
         "expected start, mid or end after 'a.', found 'top'"),
        ("creature c { bone a (0, 0) -> (1, 0) mass 1 mass 2 }", "bone sets 'mass' twice"),
        ("controller k for c { s = foo(1) }", "unknown function 'foo'"),
        ("controller k for c { s = sin(1, 2) }", "sin takes 1 argument, 2 given"),
        ("controller k for c { s = sin(a) }", "sin expects a number expression"),
        ("controller k for c { s = contact(1) }", "contact expects a bone name"),
        ("controller k for c { s = azimuth(a) }", "azimuth takes a bone name and a bone name"),
    ],
)
def test_bad_input_is_a_dsl_error(text: str, message: str) -> None:
    with pytest.raises(DslError) as info:
        gpdsl.parse(text, filename="bad.gp")
    err = info.value
    assert message in err.message
    assert err.filename == "bad.gp"
    assert err.line >= 1 and err.column >= 1
    assert "bad.gp:" in err.render()


def test_error_render_has_caret_under_the_column() -> None:
    with pytest.raises(DslError) as info:
        gpdsl.parse("creature c {\n    bone a (0, 0) => (1, 0)\n}", filename="x.gp")
    lines = info.value.render().splitlines()
    assert lines[0].startswith("x.gp:2:19: error: ")
    assert lines[1] == "        bone a (0, 0) => (1, 0)"
    assert lines[2] == "    " + " " * 18 + "^"


def test_load_rejects_non_utf8(tmp_path) -> None:
    path = tmp_path / "junk.gp"
    path.write_bytes(b"creature c {\n  \xff\xfe }")
    with pytest.raises(DslSyntaxError, match="not UTF-8") as info:
        gpdsl.load(path)
    assert (info.value.line, info.value.column) == (2, 3)


def test_load_missing_file(tmp_path) -> None:
    with pytest.raises(DslError, match="cannot read file"):
        gpdsl.load(tmp_path / "nope.gp")


@settings(max_examples=examples(1000))
@given(st.binary(max_size=300))
def test_random_bytes_only_raise_dsl_errors(tmp_path_factory, data: bytes) -> None:
    path = tmp_path_factory.mktemp("junk") / "junk.gp"
    path.write_bytes(data)
    try:
        gpdsl.check(gpdsl.load(path))
    except DslError:
        pass


@settings(max_examples=examples(1000))
@given(st.lists(st.sampled_from(list("(){}-+*/<>=.,#\n 0123456789eab_jsc")
                               + ["if ", "then ", "else ", "not ", "and ", "creature ",
                                  "bone ", "controller ", "for ", "sequence ", "angle(",
                                  "contact(", "**"]),
                max_size=80).map("".join))
def test_token_soup_only_raises_dsl_errors(text: str) -> None:
    try:
        gpdsl.check(gpdsl.parse(HEAD + text))
    except DslError:
        pass


def _from_lark():  # built lazily: hypothesis.extra.lark needs the parser object
    from hypothesis.extra.lark import from_lark

    lark = Lark(GRAMMAR, parser="lalr", lexer="basic")
    return from_lark(lark, explicit={"WS": st.sampled_from([" ", "\n", "  "]),
                                     "COMMENT": st.just("# c\n")})


@settings(max_examples=examples(1000))
@given(st.data())
def test_grammar_sentences_only_raise_dsl_errors(data) -> None:
    # A smoke fuzzer: from_lark ignores the contextual lexer, so many sentences
    # are invalid; whatever they are, only DslError may escape.
    text = data.draw(_from_lark())
    try:
        module = gpdsl.parse(text)
    except DslError:
        return
    try:
        gpdsl.check(module)
    except DslError:
        pass
    # Whatever parses prints back to the same program.
    assert gpdsl.parse(gpdsl.format(module)) == module
