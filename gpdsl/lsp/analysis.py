"""Text -> diagnostics and an index: the one pass the server makes per document version.

:func:`analyse` is pure (no pygls) and never raises on any input, so it is
property-tested on random text and benchmarked in-process. It runs what
``gpdsl check`` runs: :func:`~gpdsl.syntax.parser.parse`,
:func:`~gpdsl.types.check` (every error: ``err.errors``) and
:func:`gpdsl.lint.warnings`.

**Recovery.** gpdsl's parser stops at the first syntax error, and a file being
edited has one most of the time. The text is cut into top-level declarations
at lark's ``creature``/``controller``/``sequence`` tokens (reserved words: they
start a declaration wherever they appear); the declaration holding the error
is blanked (every character but ``\\n`` becomes a space, so all positions stay)
and the rest parsed again, until it parses. An error at a declaration's first
word blames the declaration before it: it was still open, a missing ``}``
(the parser says so, ``expected '}' to close controller 'trot' before
'sequence'``, also where lark's contextual lexer read that keyword as a name
inside the open body). After a few rounds each remaining declaration is tried
on its own (one parse each, of that declaration's text only); comments before
the first declaration are not a declaration
(alone they would be an "empty program").
The syntax errors are reported with the errors and warnings of the rest;
``unknown creature`` errors about a creature whose declaration was blanked are
dropped (its own error says what is wrong). Files over the size limit and
files with a stray line-break character get that one error: past such a
character an editor numbers lines differently from gpdsl.

**Ranges.** An error or warning about a node of the program carries its end
(:attr:`~gpdsl.errors.DslError.end_line`, ``end_column``): the range is the
whole node, a tree (``angle(fl_hip) < -90.0``, with the parentheses around it
if it has some), a command, a part's declaration; for a creature, controller
or sequence it is the header (keyword and name), not the whole body. Without
an end (a syntax error, mostly) the range is the token starting there; for a
type error or warning it grows to what the message is about: a part or
declaration keyword takes its name with it (``spring front``), a sensor or
function name its parenthesised arguments (``angle(front_left)``).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field

from gpdsl.errors import DslError, DslSyntaxError, DslTypeError, DslWarning
from gpdsl.lint import warnings as lint_warnings
from gpdsl.syntax import ast as A
from gpdsl.syntax.parser import parse
from gpdsl.syntax.prescan import bad_break, size_error
from gpdsl.types import check
from gpdsl.lsp.index import Index, build_index
from gpdsl.lsp.tokens import (DECL_KEYWORDS, PART_KEYWORDS, Lexed, Lines, Span, Tok, lex)

__all__ = ["Diagnostic", "Analysis", "analyse"]

#: Rounds of "blank the declaration the error is in, parse again" before every
#: remaining declaration is tried on its own.
_ROUNDS = 3
#: How far a sensor or function call's closing parenthesis is looked for.
_CALL_TOKENS = 2_000


@dataclass(frozen=True, slots=True)
class Diagnostic:
    span: Span
    severity: str  # "error" or "warning"
    message: str
    source: str  # "syntax", "type" or "lint"


@dataclass(slots=True)
class Analysis:
    """Everything the features look up for one version of a document."""

    text: str
    lines: Lines
    lexed: Lexed
    #: The module that was checked: the whole text, or what parsed of it.
    module: A.Module | None
    #: True if the whole text parsed (only then is there something to format).
    clean: bool
    diagnostics: list[Diagnostic]
    index: Index
    #: Creatures of this version by name (the first of each name).
    creatures: dict[str, A.Creature] = field(default_factory=dict)
    #: Creatures whose declaration does not parse (blanked by the recovery).
    broken: set[str] = field(default_factory=set)


@dataclass(slots=True)
class Findings:
    """Every error and warning of one text, from every stage at once: what does
    not parse is reported and blanked, and the rest is parsed, checked and
    linted (what ``gpdsl check`` prints, and what the diagnostics are made of)."""

    module: A.Module | None
    errors: list[DslError]
    warnings: list[DslWarning]
    broken: set[str]
    clean: bool


def findings(text: str, filename: str, lexed: Lexed | None = None,
             lines: Lines | None = None) -> Findings:
    """The :class:`Findings` of ``text`` (``lexed`` and ``lines`` if made already)."""
    lines = lines if lines is not None else Lines(text)
    too_big = size_error(text) is not None
    whole = too_big or bad_break(text) is not None
    if lexed is None:
        lexed = Lexed([], [], False) if too_big else lex(text)
    module, errors, broken, clean = _parse_recovering(text, filename, lexed, lines, whole)
    warnings: list[DslWarning] = []
    if module is not None:
        try:
            check(module)
        except DslTypeError as err:
            errors += [e for e in err.errors if not _about_broken(e, broken)]
        warnings = list(lint_warnings(module))
    return Findings(module, errors, warnings, broken, clean)


def analyse(text: str, filename: str = "<lsp>") -> Analysis:
    """Diagnostics and index of ``text`` (see the module notes)."""
    lines = Lines(text)
    lexed = Lexed([], [], False) if size_error(text) is not None else lex(text)
    found = findings(text, filename, lexed, lines)
    module, broken, clean = found.module, found.broken, found.clean
    diagnostics = [_diagnostic(e, lexed, lines, "error") for e in found.errors]
    diagnostics += [_diagnostic(w, lexed, lines, "warning") for w in found.warnings]
    diagnostics.sort(key=lambda d: (d.span.line, d.span.col, d.severity != "error"))
    index = build_index(module, lexed)
    creatures: dict[str, A.Creature] = {}
    for c in module.creatures if module is not None else ():
        creatures.setdefault(c.name, c)
    return Analysis(text, lines, lexed, module, clean, diagnostics, index, creatures, broken)


# --- recovery -----------------------------------------------------------------------

def _parse_recovering(text: str, filename: str, lexed: Lexed, lines: Lines, whole: bool
                      ) -> tuple[A.Module | None, list[DslError], set[str], bool]:
    """(module, errors, names of blanked creatures, parsed whole)."""
    try:
        return parse(text, filename=filename), [], set(), True
    except DslError as err:
        first = err
    if whole or not lexed.tokens:
        return None, first.errors[:1] if whole else first.errors, set(), False
    chunks = _Chunks(text, lexed, lines)
    errors: list[DslError] = []
    pending: list[DslError] = first.errors
    rounds = 0
    while pending:
        progressed = False
        for e in pending:
            errors.append(e)  # unknown-creature errors are filtered once, at the end
            ci = chunks.blame(e)
            if ci is not None and ci not in chunks.blanked:
                chunks.blanked.add(ci)
                progressed = True
        if not progressed:
            break
        rounds += 1
        if rounds == _ROUNDS:
            errors += chunks.isolate(filename)
        if chunks.all_blank():
            break
        try:
            module = parse(chunks.text(), filename=filename)
        except DslError as err:
            pending = err.errors
            continue
        broken = chunks.broken_creatures()
        return module, [e for e in errors if not _about_broken(e, broken)], broken, False
    broken = chunks.broken_creatures()
    return None, [e for e in errors if not _about_broken(e, broken)], broken, False


def _about_broken(e: DslError, broken: set[str]) -> bool:
    """An ``unknown creature`` error about a creature whose declaration was blanked."""
    return any(e.message.startswith(f"unknown creature '{name}'") for name in broken)


class _Chunks:
    """The text cut into top-level declarations, some of them blanked."""

    def __init__(self, text: str, lexed: Lexed, lines: Lines) -> None:
        self.source = text
        self.lexed = lexed
        self.lines = lines
        toks = lexed.tokens
        #: token index of each declaration's first word
        self.heads = list(lexed.heads)
        starts = [toks[i].offset for i in self.heads]
        if not starts or starts[0] > 0:
            starts.insert(0, 0)  # what comes before the first declaration
            self.heads.insert(0, -1)
        self.starts = starts
        self.blanked: set[int] = set()

    def bounds(self, ci: int) -> tuple[int, int]:
        end = self.starts[ci + 1] if ci + 1 < len(self.starts) else len(self.source)
        return self.starts[ci], end

    def blame(self, e: DslError) -> int | None:
        """The declaration an error is in (the one before, for a syntax error at a
        declaration's first word: that one was left open)."""
        if e.line < 1:
            return None
        offset = self.lines.offset(e.line - 1, max(0, e.column - 1))
        ci = bisect.bisect_right(self.starts, offset) - 1
        if ci < 0:
            return None
        if isinstance(e, DslSyntaxError) and ci > 0 and offset == self.starts[ci] \
                and self.heads[ci] >= 0:
            return ci - 1
        return ci

    def text(self) -> str:
        """The source with the blanked declarations as spaces."""
        out = []
        for ci in range(len(self.starts)):
            a, b = self.bounds(ci)
            piece = self.source[a:b]
            out.append(_blank(piece) if ci in self.blanked else piece)
        return "".join(out)

    def all_blank(self) -> bool:
        """True when no declaration (nor junk before the first) is left to parse."""
        return all(ci in self.blanked or not self.has_tokens(ci)
                   for ci in range(len(self.heads)))

    def has_tokens(self, ci: int) -> bool:
        """True unless chunk ``ci`` is what comes before the first declaration and
        that is only comments and blank space."""
        if self.heads[ci] >= 0:
            return True
        first = self.heads[1] if len(self.heads) > 1 else len(self.lexed.tokens)
        return first > 0

    def broken_creatures(self) -> set[str]:
        toks = self.lexed.tokens
        out = set()
        for ci in self.blanked:
            h = self.heads[ci]
            if h >= 0 and toks[h].type == "CREATURE" and h + 1 < len(toks) \
                    and toks[h + 1].type == "NAME":
                out.add(toks[h + 1].value)
        return out

    def isolate(self, filename: str) -> list[DslError]:
        """Parse every declaration not yet blanked on its own (positions kept);
        blank those that do not parse and return their syntax errors. A lone
        sequence cannot find its creature, so only syntax errors count."""
        found: list[DslError] = []
        for ci in range(len(self.starts)):
            if ci in self.blanked or not self.has_tokens(ci):
                continue  # comments alone before the first declaration are no program
            a, b = self.bounds(ci)
            line, col = self.lines.position(a)
            try:
                # Parsed from its own first line (padding it with every line before
                # made isolating all declarations quadratic); errors are moved down.
                parse(" " * col + self.source[a:b], filename=filename)
            except DslSyntaxError as err:
                if err.line > 0:
                    err.line += line
                if err.end_line is not None:
                    err.end_line += line
                found.append(err)
                self.blanked.add(ci)
            except DslError:
                continue
        return found


def _blank(piece: str) -> str:
    return "\n".join(" " * len(line) for line in piece.split("\n"))


# --- ranges ---------------------------------------------------------------------------

def _diagnostic(e: object, lexed: Lexed, lines: Lines, severity: str) -> Diagnostic:
    line = getattr(e, "line", 0)
    column = getattr(e, "column", 0)
    syntax = isinstance(e, DslSyntaxError)
    source = "syntax" if syntax else "lint" if severity == "warning" else "type"
    span = _node_span(line, column, getattr(e, "end_line", None),
                      getattr(e, "end_column", None), lexed, lines)
    if span is None:
        span = _span_at(line, column, lexed, lines, grow=not syntax)
    return Diagnostic(span, severity, str(getattr(e, "message", e)), source)


def _node_span(line: int, column: int, end_line: int | None, end_column: int | None,
               lexed: Lexed, lines: Lines) -> Span | None:
    """The range of the node a diagnostic is about, from its 1-based start and
    exclusive end (None when the error has no end, or it is a declaration's:
    its header is the range then, not its whole body). Parentheses around the
    node are taken with it: ``(1.0 < 2.0)`` is the tree, not ``1.0 < 2.0``."""
    if line < 1 or end_line is None or end_column is None:
        return None
    l, c = line - 1, max(0, column - 1)
    el, ec = end_line - 1, max(0, end_column - 1)
    if (el, ec) <= (l, c) or el >= len(lines):
        return None
    ec = min(ec, len(lines.line(el)))
    toks = lexed.tokens
    i = lexed.index_at(l, c)
    if i is not None and toks[i].type in DECL_KEYWORDS:
        return None
    j = lexed.before(el, ec) - 1  # the node's last token
    if i is not None and 0 <= j < len(toks) and (toks[j].end_line, toks[j].end_col) == (el, ec):
        while i > 0 and j + 1 < len(toks) and toks[i - 1].type == "LPAR" \
                and toks[j + 1].type == "RPAR" \
                and not (i > 1 and toks[i - 2].type == "NAME"):  # a call's own parentheses
            i, j = i - 1, j + 1
        return Span(toks[i].line, toks[i].col, toks[j].end_line, toks[j].end_col)
    return Span(l, c, el, ec)


def _span_at(line: int, column: int, lexed: Lexed, lines: Lines, grow: bool) -> Span:
    """The range of a diagnostic at 1-based ``(line, column)`` (module notes)."""
    if line < 1:
        return Span(0, 0, 0, 0)
    l, c = line - 1, max(0, column - 1)
    i = lexed.index_at(l, c)
    if i is None:  # no token starts there: a bad character, or the end of the file
        width = 1 if c < len(lines.line(l)) else 0
        return Span(l, c, l, c + width)
    toks = lexed.tokens
    t = toks[i]
    end = t
    if grow:
        nxt = toks[i + 1] if i + 1 < len(toks) else None
        if t.type in DECL_KEYWORDS | PART_KEYWORDS and nxt is not None and nxt.type == "NAME":
            end = nxt
        elif t.type == "NAME" and nxt is not None and nxt.type == "LPAR":
            end = _closing(toks, i + 1) or t
    return Span(t.line, t.col, end.end_line, end.end_col)


def _closing(toks: list[Tok], i: int) -> Tok | None:
    """The ``)`` matching the ``(`` at token ``i``, within a bounded look."""
    depth = 0
    for j in range(i, min(len(toks), i + _CALL_TOKENS)):
        typ = toks[j].type
        if typ == "LPAR":
            depth += 1
        elif typ == "RPAR":
            depth -= 1
            if depth == 0:
                return toks[j]
    return None
