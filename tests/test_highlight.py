"""Syntax highlighting (issue 12, item 2): the Pygments lexer, the TextMate
grammar in ``editors/`` checked with the engine VS Code uses, and the pages'
coloured source.

Both highlighters must give every character of every example the same token
CLASS. :data:`PYGMENTS_CLASSES` and :data:`SCOPE_CLASSES` are the one explicit
mapping from each side's names to those classes.
"""

from __future__ import annotations

import json
import random
import re
import shutil
import subprocess
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pygments import highlight
from pygments.formatters import HtmlFormatter
from pygments.lexers import (find_lexer_class_by_name, get_lexer_by_name,
                             get_lexer_for_filename, get_lexer_for_mimetype)
from pygments.token import (Comment, Error, Keyword, Name, Number, Operator, Punctuation, Text,
                            Whitespace, _TokenType)

from gpdsl import format
from gpdsl.highlight import GpdslLexer
from gpdsl.highlight import lexer as L
from gpdsl.highlight.html import (DARK, LIGHT, highlight_css, highlight_inline, highlight_lines,
                                  line_tokens)
from gpdsl.highlight.textmate import grammar_json
from gpdsl.strategies import controllers, creatures, sequences
from gpdsl.syntax.prescan import KEYWORDS, MATH_FUNCTIONS
from tests.conftest import examples
from tests.docs_support import all_blocks

ROOT = Path(__file__).resolve().parent.parent
GRAMMAR = ROOT / "editors" / "gpdsl.tmLanguage.json"
TEXTMATE = ROOT / "tests" / "textmate"
EXAMPLES = sorted((ROOT / "creatures").glob("*.gp"))
#: Every program the repository shows: the example files and the docs' blocks.
PROGRAMS = {p.name: p.read_text(encoding="utf-8") for p in EXAMPLES} | dict(all_blocks("gp"))

#: The grammar's own keywords: the quoted words of gpdsl.lark.
GRAMMAR_WORDS = sorted(set(re.findall(
    r'"([A-Za-z_][A-Za-z0-9_]*)"',
    (ROOT / "grammars" / "gpdsl.lark").read_text(encoding="utf-8"))))

#: ... and its operators and punctuation: every other quoted literal.
GRAMMAR_SYMBOLS = sorted(set(re.findall(
    r'"([^"A-Za-z_ ]+)"',
    (ROOT / "grammars" / "gpdsl.lark").read_text(encoding="utf-8"))))

# --- the one mapping: token types and scopes to classes -----------------------------

#: Pygments token type -> class; the first entry the type is (a subtype of) wins.
PYGMENTS_CLASSES: list[tuple[_TokenType, str]] = [
    (Comment, "comment"), (Error, "error"),
    (Keyword.Declaration, "declaration-keyword"), (Keyword.Constant, "constant"),
    (Keyword, "keyword"), (Operator.Word, "word-operator"), (Operator, "operator"),
    (Number, "number"), (Name.Builtin, "builtin"), (Name.Function, "function"),
    (Name.Class, "declared-name"), (Name.Variable, "declared-name"),
    (Name.Attribute, "attribute"), (Name, "name"), (Punctuation, "punctuation"),
    (Whitespace, "whitespace"), (Text, "whitespace"),
]
#: TextMate scope prefix -> class. A comment scope anywhere in a character's stack
#: wins (the ``#`` is also punctuation.definition.comment); otherwise the innermost
#: scope with an entry decides; a character with no scope but source.gpdsl is
#: whitespace, one with only scopes this table lacks "unmapped" (a disagreement).
SCOPE_CLASSES: list[tuple[str, str]] = [
    ("invalid", "error"), ("keyword.declaration", "declaration-keyword"),
    ("keyword.operator.word", "word-operator"), ("keyword.operator", "operator"),
    ("keyword", "keyword"), ("constant.language", "constant"), ("constant.numeric", "number"),
    ("support.function.builtin", "builtin"), ("support.function", "function"),
    ("entity.name.type", "declared-name"), ("entity.name.variable", "declared-name"),
    ("variable.other.property", "attribute"), ("variable", "name"),
    ("punctuation", "punctuation"),
]
KEYWORD_CLASSES = {"keyword", "declaration-keyword", "word-operator", "constant"}


def pygments_class(ttype: _TokenType) -> str:
    for parent, cls in PYGMENTS_CLASSES:
        if ttype in parent:
            return cls
    raise AssertionError(f"no class for {ttype}")


def scope_class(scopes: list[str]) -> str:
    if any(s == "comment" or s.startswith("comment.") for s in scopes):
        return "comment"
    for scope in reversed(scopes):
        for prefix, cls in SCOPE_CLASSES:
            if scope == prefix or scope.startswith(prefix + "."):
                return cls
    return "whitespace" if list(scopes) == ["source.gpdsl"] else "unmapped"


def tokens(text: str) -> list[tuple[_TokenType, str]]:
    """The lexer's tokens, with no newline added or stripped."""
    return list(GpdslLexer(stripnl=False, ensurenl=False).get_tokens(text))


def pygments_line_classes(text: str) -> list[list[str]]:
    """Per line (split at "\\n"), the class of every character."""
    return [[pygments_class(t) for t, v in line for _ in v] for line in line_tokens(text)]


# --- the lexer ----------------------------------------------------------------------

@pytest.mark.parametrize("name", sorted(PROGRAMS))
def test_no_error_token_on_any_example(name: str) -> None:
    text = PROGRAMS[name]
    toks = tokens(text)
    assert "".join(v for _, v in toks) == text
    errors = [(v, i) for i, (t, v) in enumerate(toks) if t in Error]
    assert not errors, f"{name}: Error tokens {errors[:5]}"


@settings(max_examples=examples(300))
@given(st.text(st.characters(codec="utf-8")))
def test_the_tokens_of_any_text_join_to_it(text: str) -> None:
    lexer = GpdslLexer()
    offsets = list(lexer.get_tokens_unprocessed(text))
    assert "".join(v for _, _, v in offsets) == text
    pos = 0
    for at, _, v in offsets:
        assert at == pos and v
        pos += len(v)
    if "\r" not in text:  # get_tokens turns "\r\n" into "\n", as every Pygments lexer
        assert "".join(v for _, v in tokens(text)) == text
    assert "\n".join("".join(v for _, v in ln) for ln in line_tokens(text)) == text


@settings(max_examples=examples(300))
@given(st.text("abcdefxyz_09.#(){},;-+*/<>=> \t\n\r!@" + "".join(KEYWORDS), max_size=80)
       | st.lists(st.sampled_from(sorted(KEYWORDS) + ["x", "1", "2.5", ".5", "1e3", "->",
                                                      "#c\n", "\n", " ", ".", "{", "@"]),
                  max_size=30).map(" ".join))
def test_printable_text_round_trips_through_the_lexer(text: str) -> None:
    if "\r" not in text:
        assert "".join(v for _, v in tokens(text)) == text
    assert "".join(v for _, _, v in GpdslLexer().get_tokens_unprocessed(text)) == text


@settings(max_examples=examples(200))
@given(st.data())
def test_generated_programs_have_no_error_token(data) -> None:
    creature = data.draw(creatures(max_bones=4))
    decls = [creature]
    if creature.active:
        decls.append(data.draw(controllers(creature, max_size=30, name="ctl")))
        decls.append(data.draw(sequences(creature, max_length=20, name="seq")))
    toks = tokens("\n".join(format(d) for d in decls))
    assert not [v for t, v in toks if t in Error]
    assert [v for t, v in toks if t in Name.Class] == [d.name for d in decls]
    lets = [lt.name for lt in decls[1].lets] if len(decls) > 1 else []
    assert [v for t, v in toks if t in Name.Variable] == [
        p.name for p in creature.body if hasattr(p, "name")] + lets


@pytest.mark.parametrize("word", GRAMMAR_WORDS)
def test_every_keyword_of_the_grammar_is_a_keyword(word: str) -> None:
    assert word in KEYWORDS  # the parser reserves it
    for text, at in ((word, 0), (f"x = {word} ", 2), (f"{word}(", 0)):
        toks = [(t, v) for t, v in tokens(text) if t not in Whitespace]
        t, v = toks[at]
        assert v == word and pygments_class(t) in KEYWORD_CLASSES, (text, t)


@pytest.mark.parametrize("symbol", GRAMMAR_SYMBOLS)
def test_every_symbol_of_the_grammar_is_one_operator_or_punctuation_token(symbol: str) -> None:
    assert tokens(symbol) == [(Punctuation if symbol in L.PUNCTUATION else Operator, symbol)]


def test_every_reserved_word_has_its_class() -> None:
    assert len(GRAMMAR_WORDS) > 30
    expected = {**{w: Keyword for w in L.OTHER_KEYWORDS + L.PARTS},
                **{w: Keyword.Declaration for w in (*L.DECLARATIONS, *L.LETS)},
                **{w: Operator.Word for w in ("and", "or", "xor", "not")},
                **{w: Keyword.Constant for w in ("true", "false")},
                **{w: Name.Builtin for w in ("contact", "angle", "elevation", "azimuth")},
                **{w: Name.Function for w in MATH_FUNCTIONS}}
    assert set(expected) == KEYWORDS
    for word, ttype in expected.items():
        assert tokens(word) == [(ttype, word)], word
        # a longer name is a name, whatever it starts or ends with
        for name in (word + "_", word + "1", "_" + word, word.upper()):
            assert tokens(name) == [(Name, name)], name


W, DECL, KW = Whitespace, Keyword.Declaration, Keyword


@pytest.mark.parametrize(("text", "expected"), [
    ("creature inchworm {", [(DECL, "creature"), (W, " "), (Name.Class, "inchworm"), (W, " "),
                             (Punctuation, "{")]),
    ("bone rear (0.0, -30) -> (4e1, .5) friction 0.3",
     [(KW, "bone"), (W, " "), (Name.Variable, "rear"), (W, " "), (Punctuation, "("),
      (Number.Float, "0.0"), (Punctuation, ","), (W, " "), (Operator, "-"),
      (Number.Integer, "30"), (Punctuation, ")"), (W, " "), (Operator, "->"), (W, " "),
      (Punctuation, "("), (Number.Float, "4e1"), (Punctuation, ","), (W, " "),
      (Number.Float, ".5"), (Punctuation, ")"), (W, " "), (KW, "friction"), (W, " "),
      (Number.Float, "0.3")]),
    ("joint hump rear.end front.start",
     [(KW, "joint"), (W, " "), (Name.Variable, "hump"), (W, " "), (Name, "rear"),
      (Punctuation, "."), (Name.Attribute, "end"), (W, " "), (Name, "front"),
      (Punctuation, "."), (Name.Attribute, "start")]),
    ("angular kick knee", [(KW, "angular"), (W, " "), (Name.Variable, "kick"), (W, " "),
                           (Name, "knee")]),
    ("hind.grip nop", [(Name, "hind"), (Punctuation, "."), (Name.Attribute, "grip"), (W, " "),
                       (KW, "nop")]),
    ("m = if angle(h) <= -7 then sqrt(2.0) ** 2 else 1.",
     [(Name, "m"), (W, " "), (Operator, "="), (W, " "), (KW, "if"), (W, " "),
      (Name.Builtin, "angle"), (Punctuation, "("), (Name, "h"), (Punctuation, ")"), (W, " "),
      (Operator, "<="), (W, " "), (Operator, "-"), (Number.Integer, "7"), (W, " "),
      (KW, "then"), (W, " "), (Name.Function, "sqrt"), (Punctuation, "("),
      (Number.Float, "2.0"), (Punctuation, ")"), (W, " "), (Operator, "**"), (W, " "),
      (Number.Integer, "2"), (W, " "), (KW, "else"), (W, " "), (Number.Float, "1.")]),
    ("c = not contact(a) xor true", [
        (Name, "c"), (W, " "), (Operator, "="), (W, " "), (Operator.Word, "not"), (W, " "),
        (Name.Builtin, "contact"), (Punctuation, "("), (Name, "a"), (Punctuation, ")"),
        (W, " "), (Operator.Word, "xor"), (W, " "), (Keyword.Constant, "true")]),
    # newlines carry no meaning: the declared name may follow a comment and a line end
    ("sequence # the gait\n  inch for w", [
        (DECL, "sequence"), (W, " "), (Comment.Single, "# the gait"), (W, "\n  "),
        (Name.Class, "inch"), (W, " "), (KW, "for"), (W, " "), (Name, "w")]),
    # a reserved word is never taken for the name being declared
    ("creature bone x", [(DECL, "creature"), (W, " "), (KW, "bone"), (W, " "),
                         (Name.Variable, "x")]),
    ("creature{", [(DECL, "creature"), (Punctuation, "{")]),
    ("x@1", [(Name, "x"), (Error, "@"), (Number.Integer, "1")]),
])
def test_exact_tokens(text: str, expected: list) -> None:
    assert tokens(text) == expected


def test_pygments_finds_the_lexer_by_name_file_and_mimetype() -> None:
    # through the pygments.lexers entry point of pyproject.toml (an installed gpdsl)
    assert find_lexer_class_by_name("gpdsl") is GpdslLexer
    assert isinstance(get_lexer_by_name("gpdsl"), GpdslLexer)
    assert isinstance(get_lexer_for_filename("walker.gp"), GpdslLexer)
    assert isinstance(get_lexer_for_mimetype("text/x-gpdsl"), GpdslLexer)
    assert GpdslLexer.analyse_text(PROGRAMS["walker.gp"]) > 0
    assert GpdslLexer.analyse_text("def f(): pass") == 0


def test_pygmentize_highlights_a_file() -> None:
    exe = shutil.which("pygmentize")
    if exe is None:
        pytest.skip("no pygmentize on PATH")
    walker = str(ROOT / "creatures" / "walker.gp")
    out = subprocess.run([exe, "-f", "html", "-l", "gpdsl", walker], capture_output=True,
                         text=True, timeout=60, check=True).stdout
    assert '<span class="kd">creature</span>' in out and '<span class="nc">walker</span>' in out
    guessed = subprocess.run([exe, "-N", walker], capture_output=True, text=True, timeout=60,
                             check=True).stdout
    assert guessed.strip() == "gpdsl"
    assert highlight(PROGRAMS["walker.gp"], GpdslLexer(), HtmlFormatter()) == \
        subprocess.run([exe, "-f", "html", "-l", "gpdsl", walker], capture_output=True,
                       text=True, timeout=60, check=True).stdout


# --- the pages' HTML and colours ---------------------------------------------------

def _luminance(colour: str) -> float:
    def channel(c: float) -> float:
        return c / 12.92 if c <= 0.03928 else ((c + 0.055) / 1.055) ** 2.4
    r, g, b = (int(colour[i:i + 2], 16) / 255 for i in (1, 3, 5))
    return 0.2126 * channel(r) + 0.7152 * channel(g) + 0.0722 * channel(b)


def contrast(a: str, b: str) -> float:
    hi, lo = sorted((_luminance(a), _luminance(b)), reverse=True)
    return (hi + 0.05) / (lo + 0.05)


def test_the_colours_are_readable() -> None:
    # WCAG AA for body text (4.5:1) on the code pane (assets.PAGE_CSS's --paper) and on
    # the op-code playing (.gp-op.gp-active); the dark set on two dark backgrounds.
    from gpdsl.show.assets import PAGE_CSS, PLAYER_CSS

    paper = re.search(r"--paper: (#[0-9a-f]{6})", PAGE_CSS).group(1)
    active = re.search(r"\.gp-op\.gp-active \{ background: (#[0-9a-f]{6})", PLAYER_CSS).group(1)
    for cls, colour in LIGHT.items():
        for bg in (paper, active, "#ffffff"):
            assert contrast(colour, bg) >= 4.5, (cls, colour, bg)
    for cls, colour in DARK.items():
        for bg in ("#1e1e1e", "#0d1117"):
            assert contrast(colour, bg) >= 4.5, (cls, colour, bg)
    assert set(LIGHT) == set(DARK)
    css = highlight_css()
    assert ".gp-src .kd {" in css and f"color: {LIGHT['c1']}" in css
    assert css in PLAYER_CSS  # the pages carry the colours with them
    assert f"color: {DARK['k']}" in highlight_css(dark=True)


def test_every_token_class_the_lexer_makes_has_a_colour_or_is_plain() -> None:
    from gpdsl.highlight.html import PLAIN, css_class

    made = {t for text in PROGRAMS.values() for t, _ in tokens(text)} | {Error}
    for ttype in made:
        assert ttype in PLAIN or css_class(ttype) in LIGHT, ttype


@pytest.mark.parametrize("name", sorted(PROGRAMS))
def test_highlighted_lines_keep_the_text(name: str) -> None:
    import html

    text = PROGRAMS[name]
    out = highlight_lines(text)
    assert len(out) == text.count("\n") + 1
    assert "\n".join(html.unescape(re.sub(r"<[^>]+>", "", ln)) for ln in out) == text
    span = r'(?:<span class="[a-z0-9]+">[^<]*</span>|[^<])*'
    assert all(re.fullmatch(span, ln) for ln in out)


@pytest.mark.parametrize("name", sorted(PROGRAMS))
def test_inline_highlighting_keeps_the_text_and_colours_it(name: str) -> None:
    # A notebook's fragment carries its colours in style attributes.
    import html

    text = PROGRAMS[name]
    out = highlight_inline(text)
    assert html.unescape(re.sub(r"<[^>]+>", "", out)) == text
    assert "class=" not in out
    assert f'<span style="font-weight: 600; color: {LIGHT["kd"]};">' in out


def test_hostile_comments_are_escaped() -> None:
    (line,) = highlight_lines('# </pre><script>alert("x")</script> & <b>')
    assert line == ('<span class="c1"># &lt;/pre&gt;&lt;script&gt;alert(&quot;x&quot;)'
                    '&lt;/script&gt; &amp; &lt;b&gt;</span>')


# --- the TextMate grammar, through vscode-textmate ---------------------------------------

def test_the_committed_grammar_is_generated_from_the_lexer() -> None:
    assert GRAMMAR.read_text(encoding="utf-8") == grammar_json(), (
        "editors/gpdsl.tmLanguage.json is stale: run "
        "`python -m gpdsl.highlight.textmate > editors/gpdsl.tmLanguage.json`")
    g = json.loads(GRAMMAR.read_text(encoding="utf-8"))
    assert g["scopeName"] == "source.gpdsl" and g["fileTypes"] == ["gp"]


def _textmate(texts: list[str]) -> list[list[list[dict]]]:
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed: the TextMate grammar cannot be checked")
    for pkg in ("vscode-textmate", "vscode-oniguruma"):
        if not (TEXTMATE / "node_modules" / pkg).is_dir():
            pytest.skip(f"tests/textmate/node_modules/{pkg} is missing: run "
                        "`npm ci --prefix tests/textmate`")
    proc = subprocess.run([node, str(TEXTMATE / "tokenize.mjs"), str(GRAMMAR)],
                          input=json.dumps(texts), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def textmate_line_classes(text: str, lines: list[list[dict]]) -> list[list[str]]:
    out = []
    for raw, toks in zip(text.split("\n"), lines):
        classes = ["whitespace"] * len(raw)
        for t in toks:
            for i in range(t["start"], t["end"]):
                classes[i] = scope_class(t["scopes"])
        out.append(classes)
    return out


def disagreements(text: str, lines: list[list[dict]], limit: int = 8) -> list[str]:
    """Where the two highlighters disagree, readably: line:column, the character's
    word, and both classes (with the TextMate scopes)."""
    out = []
    tm = textmate_line_classes(text, lines)
    for n, (raw, py, mate, toks) in enumerate(zip(text.split("\n"),
                                                   pygments_line_classes(text), tm, lines)):
        assert len(py) == len(mate) == len(raw)
        col = 0
        while col < len(raw) and len(out) < limit:
            if py[col] == mate[col]:
                col += 1
                continue
            end = col
            while end < len(raw) and (py[end], mate[end]) == (py[col], mate[col]):
                end += 1
            scopes = next((t["scopes"] for t in toks if t["start"] <= col < t["end"]), [])
            out.append(f"line {n + 1}, columns {col + 1}-{end}: {raw[col:end]!r} is "
                       f"{py[col]} to Pygments, {mate[col]} to TextMate {scopes}")
            col = end
    return out


def _random_texts(n: int, seed: int = 12) -> list[str]:
    """Token soup: keywords, names, numbers, operators, comments and line breaks in
    any order (mostly invalid programs), where the two engines must still agree."""
    rnd = random.Random(seed)
    pieces = sorted(KEYWORDS) + list(L.OPERATORS) + list(L.PUNCTUATION) + [
        "x", "hind", "bone_1", "_a", "1", "42", "2.5", ".5", "1.", "1e3", "1.5e-3", "1e", "#",
        "# c", "# bone x", "@", "\t"]
    seps = ["", " ", " ", "\n", "  ", " # note\n"]
    return ["".join(rnd.choice(pieces) + rnd.choice(seps) for _ in range(rnd.randint(1, 40)))
            for _ in range(n)]


def test_textmate_and_pygments_agree_on_every_example() -> None:
    names = sorted(PROGRAMS)
    results = _textmate([PROGRAMS[n] for n in names])
    bad = {n: d for n, lines in zip(names, results) if (d := disagreements(PROGRAMS[n], lines))}
    assert not bad, "\n".join(f"{n}:\n  " + "\n  ".join(d) for n, d in bad.items())
    # and something of every class is in the examples, so each was compared
    seen = {c for n in names for ln in pygments_line_classes(PROGRAMS[n]) for c in ln}
    assert seen >= {"comment", "declaration-keyword", "keyword", "word-operator", "operator",
                    "number", "builtin", "declared-name", "name", "attribute", "punctuation",
                    "whitespace"}


def test_textmate_and_pygments_agree_on_token_soup_and_evolved_programs() -> None:
    import numpy as np

    from gpdsl import check, load
    from gpdsl.genome.generate import random_controller, random_sequence

    texts = _random_texts(examples(400)) + [
        "creature\n\n  # name next\n walker {", "sequence{", "bone bone x", "x . # c\n end",
        "a.5 1..2 x.y.z", "1.5and true_ nop1 iff", "controller c for w every 0.2 {\n}\n"]
    rng = np.random.default_rng(12)
    for path in EXAMPLES:
        for creature in check(load(str(path))).creatures:
            for _ in range(examples(40)):
                texts.append(format(random_controller(creature, rng, max_depth=6)))
                texts.append(format(random_sequence(creature, rng, max_length=30)))
    results = _textmate(texts)
    bad = [(t, d) for t, lines in zip(texts, results) if (d := disagreements(t, lines, 3))]
    assert not bad, f"{len(bad)} texts disagree; the first:\n" + "\n".join(
        f"{t!r}:\n  " + "\n  ".join(d) for t, d in bad[:5])


@settings(max_examples=examples(30))
@given(st.data())
def test_textmate_and_pygments_agree_on_generated_programs(data) -> None:
    creature = data.draw(creatures(max_bones=4))
    parts = [format(creature)]
    if creature.active:
        parts.append(format(data.draw(controllers(creature, max_size=40))))
        parts.append(format(data.draw(sequences(creature, max_length=30))))
    text = "\n".join(parts)
    (lines,) = _textmate([text])
    assert not disagreements(text, lines), disagreements(text, lines)
