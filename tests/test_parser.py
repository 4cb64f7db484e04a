"""The grammar and the parser: precedence, canonical constants, limits, bad input."""

from __future__ import annotations

import functools

import importlib.resources

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lark import Lark

from pathlib import Path

import gpdsl
from gpdsl.errors import DslError, DslSyntaxError, DslTypeError, DslWarning, Pos, source_lines
from gpdsl.syntax import ast as A
from gpdsl.syntax import parser as parser_module
from gpdsl.syntax import prescan
from gpdsl.syntax.parser import LINE_BREAKS, MAX_DEPTH, MAX_SOURCE_BYTES, grammar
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
        ("s.grip", "spring 's' has no state 'grip' (its states: contract, relax, stretch)", 20),
        ("s.strech", "spring 's' has no state 'strech'; did you mean 'stretch'?", 20),
        ("a.contract", "'a' is not an active component of creature 'c'", 20),
        ("nop t.relax", "'t' is not an active component", 24),
    ],
)
def test_sequence_commands_are_resolved(body: str, message: str, col: int) -> None:
    with pytest.raises(DslTypeError) as info:
        gpdsl.parse(HEAD + f"sequence q for c {{ {body} }}")
    assert message in info.value.message
    assert (info.value.line, info.value.column) == (7, col)


def test_every_bad_command_of_every_sequence_is_reported_in_file_order() -> None:
    text = HEAD + "sequence q for c { s.grip nop s.strech }\nsequence r for c { a.contract }"
    with pytest.raises(DslTypeError) as info:
        gpdsl.parse(text)
    found = [(e.line, e.column, e.message.split(";")[0].split(" (")[0]) for e in info.value.errors]
    assert found == [(7, 20, "spring 's' has no state 'grip'"),
                     (7, 31, "spring 's' has no state 'strech'"),
                     (8, 20, "'a' is not an active component of creature 'c'")]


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
        ("creature c { bone a (0, 0) -> (1, 0) ",
         "expected '}' to close creature 'c' at the end of the file"),
        ("creature c { bone a (0, 0) -> (1, 0 ", "unexpected end of file"),
        ("controller k for c { s = 1 + }", "unexpected '}'"),
        ("controller k for c { s = head }", "unknown name 'head': a bare name must be a let"),
        ("creature c { bone a (0, 0) -> (1, 0) claw k a.top }",
         "expected start, mid or end after 'a.', found 'top'"),
        ("creature c { bone a (0, 0) -> (1, 0) mass 1 mass 2 }", "bone sets 'mass' twice"),
        ("controller k for c { s = foo(1) }", "unknown function 'foo'"),
        ("controller k for c { s = sin(1, 2) }", "sin takes 1 argument, 2 given"),
        ("controller k for c { s = sin(a) }", "unknown name 'a'"),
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


@functools.cache
def _from_lark():  # built lazily: hypothesis.extra.lark needs the parser object
    # Built once: a Lark parser and its strategy cost some 0.3 s to make, more
    # than an example takes to draw and test.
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


# --- one definition of a line (issue 11) ----------------------------------------------

#: The issue's example: `printf 'creature c {\f\n    bone b (0.0, 0.0) -> (0.0, 0.0)\n}\n'`.
#: It used to report line 2 (a zero-length bone) and show an empty line.
PRINTF = "creature c {\f\n    bone b (0.0, 0.0) -> (0.0, 0.0)\n}\n"


def test_the_issue_example_names_the_form_feed_where_it_is() -> None:
    with pytest.raises(DslSyntaxError) as info:
        gpdsl.parse(PRINTF, filename="ff.gp")
    err = info.value
    assert (err.line, err.column) == (1, 13)
    assert err.message.startswith("form feed (U+000C) is not allowed")
    assert err.render().splitlines() == [
        f"ff.gp:1:13: error: {err.message}", "    creature c {?", "    " + " " * 12 + "^"]


@pytest.mark.parametrize("ch", sorted(LINE_BREAKS), ids=lambda c: f"U+{ord(c):04X}")
@pytest.mark.parametrize("where", ["between words", "in a comment", "at the end"])
def test_characters_other_tools_take_for_line_breaks_are_refused(ch: str, where: str) -> None:
    # str.splitlines breaks at every one of them; lark (and so gpdsl) only at \n.
    body = "creature c {\n    bone a (0, 0) -> (1, 0)  # a comment\n}\n"
    at = {"between words": (2, 11), "in a comment": (2, 32), "at the end": (4, 1)}[where]
    lines = body.split("\n")
    line, col = at
    lines[line - 1] = lines[line - 1][: col - 1] + ch + lines[line - 1][col - 1:]
    text = "\n".join(lines)
    with pytest.raises(DslSyntaxError) as info:
        gpdsl.parse(text, filename="x.gp")
    assert (info.value.line, info.value.column) == at
    assert f"{LINE_BREAKS[ch]} (U+{ord(ch):04X})" in info.value.message
    shown = info.value.render().splitlines()
    assert len(shown) == 3 and shown[2].index("^") == 4 + col - 1


def test_a_lone_carriage_return_is_refused_but_crlf_is_a_newline() -> None:
    bad = "creature c {\r    bone b (0.0, 0.0) -> (0.0, 0.0)\n}\n"
    with pytest.raises(DslSyntaxError, match="carriage return") as info:
        gpdsl.parse(bad)
    assert (info.value.line, info.value.column) == (1, 13)
    crlf = PRINTF.replace("\f", "").replace("\n", "\r\n")
    module = gpdsl.parse(crlf, filename="crlf.gp")  # parses; the checker finds the bone
    with pytest.raises(DslTypeError) as info:
        gpdsl.check(module)
    err = info.value
    assert (err.line, err.source_line) == (2, "    bone b (0.0, 0.0) -> (0.0, 0.0)")
    assert err.render().splitlines()[1] == "    " + err.source_line
    assert gpdsl.format(module) == PRINTF.replace("\f", "")


def test_errors_and_warnings_find_lines_at_newlines_only() -> None:
    # Whatever text they are given: splitlines would have taken \x0b for a break.
    text = "one\x0bstill one\nline two\n"
    assert source_lines(text) == ["one\x0bstill one", "line two"]
    assert source_lines("a\r\nb\r\n") == ["a", "b"] and source_lines("") == [""]
    err = DslError.at("m", Pos(2, 1), "f.gp", text)
    assert err.source_line == "line two"
    warn = DslWarning.at("m", Pos(1, 5), "f.gp", text)
    assert warn.source_line == "one\x0bstill one"
    # Unprintable characters show as '?' so the caret stays under its column.
    assert warn.render().splitlines()[1:] == ["    one?still one", "        ^"]


def test_unexpected_control_characters_do_not_reach_the_terminal() -> None:
    with pytest.raises(DslSyntaxError, match="U\\+001B") as info:
        gpdsl.parse("creature c { \x1b[31m }")
    assert "\x1b" not in info.value.render()


# --- the size limit counts bytes ------------------------------------------------------

SMALL = "creature c { bone a (0, 0) -> (1, 0) }\n"


def test_the_size_limit_counts_bytes_not_characters(tmp_path) -> None:
    # 4.2 MB of 'é' (2 bytes each) in a comment: 2.1 million characters.
    text = SMALL + "# " + "é" * 2_100_000 + "\n"
    assert len(text) < MAX_SOURCE_BYTES < len(text.encode("utf-8"))
    with pytest.raises(DslSyntaxError, match="too large") as info:
        gpdsl.parse(text, filename="big.gp")
    assert f"{len(text.encode()):,} bytes" in info.value.message
    assert info.value.render().startswith("big.gp: error: file is too large")
    path = tmp_path / "big.gp"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(DslSyntaxError, match="too large") as info:
        gpdsl.load(path)
    assert f"{path.stat().st_size:,} bytes" in info.value.message


def test_a_file_of_exactly_the_limit_is_accepted(tmp_path) -> None:
    head = SMALL + "# "
    room = MAX_SOURCE_BYTES - len(head.encode()) - 1  # the final newline
    text = head + "é" * (room // 2) + "x" * (room % 2) + "\n"
    assert len(text.encode()) == MAX_SOURCE_BYTES
    path = tmp_path / "limit.gp"
    path.write_bytes(text.encode())
    assert gpdsl.load(path).decls[0].name == "c"
    path.write_bytes(text.encode() + b"\n")
    with pytest.raises(DslSyntaxError, match="too large"):
        gpdsl.load(path)


# --- too-deep input is refused before lark parses it -----------------------------------

DEEP = 100_000
S = "controller k for c { s = "
#: construct -> (expression, offset in it of the token that opens level 10,001)
DEEP_INPUTS = {
    "if-then": ("if true then " * DEEP + "1" + " else 1" * DEEP, MAX_DEPTH * 13),
    "else-if": ("if true then 1 else " * DEEP + "1", MAX_DEPTH * 20),
    "pow": ("1 ** " * DEEP + "1", MAX_DEPTH * 5 + 2),
    "sum": ("1 + " * DEEP + "1", (MAX_DEPTH - 1) * 4 + 2),  # a left-deep chain
    "and": ("true and " * DEEP + "true", (MAX_DEPTH - 1) * 9 + 5),
    "neg": ("-" * DEEP + "1", MAX_DEPTH),
    "not": ("not " * DEEP + "true", MAX_DEPTH * 4),
    "parens": ("(" * DEEP + "1" + ")" * DEEP, MAX_DEPTH),
    "calls": ("sin(" * DEEP + "1" + ")" * DEEP, MAX_DEPTH * 4),
    # three levels a "-(1 ** (if": level 10,001 is the "**" of the 3,334th
    "mixed": ("-(1 ** (if true then " * DEEP + "1" + " else 1))" * DEEP, MAX_DEPTH // 3 * 21 + 4),
}


@pytest.mark.parametrize("kind", sorted(DEEP_INPUTS))
def test_too_deep_input_is_refused_before_lark_parses_it(monkeypatch, kind: str) -> None:
    # Rejecting a 100,000-deep 'if' took lark 21 s; now a scan stops at level 10,001.
    def no_lark() -> None:
        raise AssertionError("lark was asked to parse input nested too deeply")

    monkeypatch.setattr(parser_module, "grammar", no_lark)
    body, offset = DEEP_INPUTS[kind]
    with pytest.raises(DslSyntaxError, match="nested too deeply") as info:
        gpdsl.parse(HEAD + S + body + " }\n")
    assert (info.value.line, info.value.column) == (7, len(S) + offset + 1)


@pytest.mark.parametrize("body", ["1 ** " * (MAX_DEPTH - 1) + "1", "1 + " * (MAX_DEPTH - 1) + "1"],
                         ids=["pow", "sum"])
def test_exactly_the_deepest_expression_is_accepted(body: str) -> None:
    tree = expr(body)
    assert A.depth(tree) == MAX_DEPTH
    with pytest.raises(DslSyntaxError, match="nested too deeply"):
        expr(body.replace("1 ", "1 ** 1 ", 1) if "**" in body else "1 + " + body)


def _max_parens(text: str) -> int:
    level = best = 0
    for ch in text:
        level += (ch == "(") - (ch == ")")
        best = max(best, level)
    return best


@st.composite
def _written(draw, tree: A.Expr) -> str:
    """``tree`` as text with redundant parentheses, spaces, newlines and comments."""
    from gpdsl.syntax import printer as P

    def gap() -> str:
        return draw(st.sampled_from(["", " ", "  ", "\n  ", " # c\n"]))

    def text(node: A.Expr, parens: bool) -> str:
        kids = node.children
        if not kids:
            out = P._leaf(node)
        else:
            sub = [text(k, P._needs_parens(node, i, k) or draw(st.integers(0, 5)) == 0)
                   for i, k in enumerate(kids)]
            if isinstance(node, A.If):
                out = f"if {sub[0]} then {sub[1]} else {sub[2]}"
            elif isinstance(node, A.Binary):
                out = f"{sub[0]}{gap()} {node.op} {gap()}{sub[1]}"
            elif node.op in ("not", "-"):
                out = ("not " if node.op == "not" else "-") + gap() + sub[0]
            else:
                out = f"{node.op}({gap()}{sub[0]}{gap()})"
        return f"({gap()}{out}{gap()})" if parens else out

    return text(tree, False)


@st.composite
def _expression_texts(draw) -> str:
    import gpdsl.strategies as gs

    creature = gpdsl.parse(HEAD).decls[0]
    tree = draw(gs.expressions(creature, draw(st.sampled_from(list(A.Type))),
                               max_depth=12, max_size=60))
    return draw(_written(tree))


@settings(max_examples=examples(1000))
@given(_expression_texts())
def test_the_depth_scan_counts_levels_exactly_as_the_parser(text: str) -> None:
    # The scan that refuses deep input before lark must count as the AST does
    # (parentheses are no level but have their own limit; "-1.5" is one constant),
    # or it would refuse a program the limit allows.
    tree = expr(text)
    deepest = max(A.depth(tree), _max_parens(text))
    assert prescan._scan(text, 0, deepest) is None
    if deepest > 1:  # (a limit of 0 levels would refuse a lone leaf; it is 10,000)
        assert prescan._scan(text, 0, deepest - 1) is not None


def test_sequences_of_one_creature_share_its_opcode_table(monkeypatch) -> None:
    calls = []
    real = A.OpTable.of.__func__
    monkeypatch.setattr(A.OpTable, "of", classmethod(
        lambda cls, c: calls.append(c.name) or real(cls, c)))
    gpdsl.parse(HEAD + "".join(f"sequence q{i} for c {{ s.relax nop }}\n" for i in range(5)))
    assert calls == ["c"]


# --- numbers are ASCII, and do not underflow silently -----------------------------------

@settings(max_examples=examples(200))
@given(st.characters(categories=["Nd"]).filter(lambda c: not c.isascii()))
def test_other_scripts_digits_are_not_numbers(digit: str) -> None:
    # '١' used to read as 1.0: Python's \d matches every script's digits.
    for src in (f"creature c {{ bone b ({digit}, 0) -> (2, 0) }}",
                HEAD + f"controller k for c {{ s = 1{digit} }}"):
        with pytest.raises(DslSyntaxError, match="ASCII digits 0-9"):
            gpdsl.parse(src)


def test_the_issue_example_of_arabic_indic_digits() -> None:
    with pytest.raises(DslSyntaxError) as info:
        gpdsl.parse("creature c { bone b (١, 0) -> (٢, 0) }")
    assert (info.value.line, info.value.column) == (1, 22)
    assert "U+0661 ARABIC-INDIC DIGIT ONE" in info.value.message


@pytest.mark.parametrize("literal", ["1e-400", "2e-324", "0.0001e-321", "9e-99999", ".5e-400"])
def test_a_literal_that_underflows_to_zero_is_an_error(literal: str) -> None:
    for src in (f"creature c {{ bone b ({literal}, 0) -> (2, 0) }}",
                f"creature c {{ bone b (-{literal}, 0) -> (2, 0) }}",
                HEAD + f"controller k for c {{ s = {literal} * angle(j) }}"):
        with pytest.raises(DslSyntaxError, match="too small for a float") as info:
            gpdsl.parse(src)
        assert "write 0.0" in info.value.message


@pytest.mark.parametrize("literal, value", [
    ("0e-400", 0.0), ("0.000e5", 0.0), ("3e-324", 5e-324), ("2.5e-324", 5e-324),
    ("5e-324", 5e-324), ("1e-310", 1e-310), ("2.2250738585072014e-308", 2.2250738585072014e-308),
])
def test_zero_and_subnormal_literals_are_fine(literal: str, value: float) -> None:
    got = expr(literal)
    assert isinstance(got, A.Num) and got.value == value
    assert gpdsl.format(got) == repr(value)


WALKER_SOURCE = (Path(__file__).resolve().parent.parent / "creatures" / "walker.gp").read_text()


@pytest.mark.parametrize("kind, name, after", [
    ("creature", "walker", "controller"), ("controller", "trot", "sequence"),
])
def test_a_missing_brace_blames_the_declaration_left_open(kind: str, name: str,
                                                          after: str) -> None:
    # Inside an open body the next declaration's keyword reads as a name (a
    # target, a command), so lark's own error would point one token later.
    header = next(i for i, ln in enumerate(WALKER_SOURCE.split("\n"))
                  if ln.startswith(f"{after} "))
    lines = WALKER_SOURCE.split("\n")
    close = max(i for i in range(header) if lines[i] == "}")
    del lines[close]
    with pytest.raises(DslError) as info:
        gpdsl.parse("\n".join(lines), "walker.gp")
    err = info.value
    assert err.message == f"expected '}}' to close {kind} '{name}' before '{after}'"
    assert (err.line, err.column) == (header, 1)  # the next declaration, one line up


def test_a_missing_brace_at_the_end_names_the_open_declaration() -> None:
    text = WALKER_SOURCE.rstrip().removesuffix("}")
    with pytest.raises(DslError) as info:
        gpdsl.parse(text, "walker.gp")
    assert info.value.message == "expected '}' to close controller 'bound' at the end of the file"
    march = WALKER_SOURCE[:WALKER_SOURCE.index("# The trot again, timed by the clock")]
    with pytest.raises(DslError) as info:
        gpdsl.parse(march.rstrip().removesuffix("}"), "walker.gp")
    assert info.value.message == "expected '}' to close sequence 'march' at the end of the file"


def test_a_byte_order_mark_is_no_character_of_the_program(tmp_path: Path) -> None:
    plain = tmp_path / "plain.gp"
    plain.write_text(WALKER_SOURCE, encoding="utf-8")
    marked = tmp_path / "marked.gp"
    marked.write_bytes(b"\xef\xbb\xbf" + WALKER_SOURCE.encode("utf-8"))
    assert gpdsl.load(marked) == gpdsl.load(plain)
    marked.write_bytes(b"\xef\xbb\xbfcreature 1x {}")
    with pytest.raises(DslError) as info:
        gpdsl.load(marked)
    assert (info.value.line, info.value.column) == (1, 10)  # counted after the mark


def test_a_type_error_knows_where_its_tree_ends() -> None:
    # An editor underlines the whole tree (gpdsl lsp), not only its first token.
    text = WALKER_SOURCE.replace("fl = if angle(fl_hip) < -90.0 then 2.0 else -2.0",
                                 "fl = angle(fl_hip) < -90.0")
    with pytest.raises(DslError) as info:
        gpdsl.check(gpdsl.parse(text, "walker.gp"))
    err = info.value
    line = text.split("\n")[err.line - 1]
    assert line[err.column - 1:err.end_column - 1] == "angle(fl_hip) < -90.0"
    assert err.end_line == err.line


@pytest.mark.parametrize("expr, first, second, col", [
    ("1.0 < 2.0 < 3.0", "<", "<", 36), ("1.0 < angle(j) + 1 >= 3.0", "<", ">=", 45),
])
def test_chained_comparisons_are_named(expr: str, first: str, second: str, col: int) -> None:
    with pytest.raises(DslSyntaxError) as info:
        gpdsl.parse(f"controller k for c {{ s = {expr} }}", "t.gp")
    assert info.value.message.startswith(
        f"comparisons do not chain ('{first}' then '{second}')")
    assert (info.value.line, info.value.column) == (1, col)  # at the second operator
    gpdsl.parse("controller k for c { s = (1.0 < 2.0) and (2.0 < 3.0) }")
