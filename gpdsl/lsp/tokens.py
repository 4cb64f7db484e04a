"""Tokens, spans and lines: what every feature of the server looks positions up in.

The tokens are lark's, from the project's own grammar (``grammar().lex`` with
nothing ignored, so comments come too), never from a second tokenizer. lark's
lexer stops at the first character no terminal matches; an editor's text is
often like that while the user types, so :func:`lex` skips such a character
and lexes on from the next one, keeping every position exact. A capped number
of restarts keeps binary junk linear enough.

A :class:`Span` is 0-based ``(line, col, end_line, end_col)``, columns in code
points, the end exclusive: lark's 1-based positions minus one. Lines are
counted at ``\\n`` only, as gpdsl and lark count them (:class:`Lines`).
"""

from __future__ import annotations

import bisect
from typing import NamedTuple, cast

from lark.exceptions import UnexpectedCharacters

from gpdsl.errors import Pos
from gpdsl.syntax.parser import KEYWORDS, grammar

__all__ = ["Span", "Tok", "Lexed", "Lines", "lex", "span_of", "keyword_terminals",
           "DECL_KEYWORDS", "PART_KEYWORDS"]

#: Terminal types of the words that start a declaration and a creature part.
DECL_KEYWORDS = frozenset({"CREATURE", "CONTROLLER", "SEQUENCE"})
PART_KEYWORDS = frozenset({"BONE", "JOINT", "SPRING", "CLAW", "ANGULAR", "MOTOR"})

#: Restarts after a bad character before lexing gives up on the rest of a text.
MAX_RESTARTS = 2_000


class Span(NamedTuple):
    line: int
    col: int
    end_line: int
    end_col: int

    def contains(self, line: int, col: int) -> bool:
        """True if ``(line, col)`` is inside, or just after the end (where an
        editor's cursor is when it has just typed the last character)."""
        return (self.line, self.col) <= (line, col) <= (self.end_line, self.end_col)


def span_of(pos: Pos | None) -> Span | None:
    """A node's 1-based :class:`~gpdsl.errors.Pos` as a 0-based span."""
    if pos is None or pos.line < 1:
        return None
    end_line = pos.end_line if pos.end_line is not None else pos.line
    end_col = pos.end_column if pos.end_column is not None else pos.column
    return Span(pos.line - 1, max(0, pos.column - 1), end_line - 1, max(0, end_col - 1))


class Tok(NamedTuple):
    """One token: lark's terminal name (``NAME``, ``LPAR``, ``BONE``...), its text,
    its 0-based start and end, and its character offset in the text."""

    type: str
    value: str
    line: int
    col: int
    end_line: int
    end_col: int
    offset: int

    @property
    def span(self) -> Span:
        return Span(self.line, self.col, self.end_line, self.end_col)

    @property
    def end(self) -> int:
        return self.offset + len(self.value)


class Lexed:
    """The significant tokens of a text (no whitespace, no comments) in order,
    with lookups by start position, plus the spans of the comments."""

    __slots__ = ("tokens", "comments", "heads", "_starts", "_at", "complete")

    def __init__(self, tokens: list[Tok], comments: list[Span], complete: bool) -> None:
        self.tokens = tokens
        self.comments = comments
        #: False when lexing gave up (too many bad characters): the rest is unknown.
        self.complete = complete
        #: indices of the tokens that start a declaration
        self.heads = [i for i, t in enumerate(tokens) if t.type in DECL_KEYWORDS]
        self._starts = [(t.line, t.col) for t in tokens]
        self._at = {(t.line, t.col): i for i, t in enumerate(tokens)}

    def index_at(self, line: int, col: int) -> int | None:
        """Index of the token starting exactly at ``(line, col)``."""
        return self._at.get((line, col))

    def before(self, line: int, col: int) -> int:
        """How many tokens start before ``(line, col)``."""
        return bisect.bisect_left(self._starts, (line, col))

    def touching(self, line: int, col: int) -> int | None:
        """Index of the token under the cursor at ``(line, col)``: the one that
        contains it, else the one ending just there (the word being typed)."""
        i = bisect.bisect_right(self._starts, (line, col)) - 1
        if i >= 0:
            t = self.tokens[i]
            if (t.line, t.col) <= (line, col) <= (t.end_line, t.end_col):
                return i
        return None

    def in_comment(self, line: int, col: int) -> bool:
        i = bisect.bisect_right(self.comments, Span(line, col, 1 << 62, 0)) - 1
        return i >= 0 and self.comments[i].contains(line, col) and \
            (line, col) > (self.comments[i].line, self.comments[i].col)


def lex(text: str) -> Lexed:
    """Every token of ``text`` (see the module notes: never raises on bad input)."""
    tokens: list[Tok] = []
    comments: list[Span] = []
    start = 0  # offset the current lexer run began at
    base_line, base_col = 0, 0  # its 0-based position
    restarts = 0
    g = grammar()
    while True:
        try:
            for t in g.lex(text[start:] if start else text, dont_ignore=True):
                if t.type == "WS":
                    continue
                # lark types a token's place Optional; the lexer sets all of it.
                assert t.line is not None and t.column is not None
                assert t.end_line is not None and t.end_column is not None
                assert t.start_pos is not None
                line = base_line + t.line - 1
                col = t.column - 1 + (base_col if t.line == 1 else 0)
                end_line = base_line + t.end_line - 1
                end_col = t.end_column - 1 + (base_col if t.end_line == 1 else 0)
                tok = Tok(t.type, str(t.value), line, col, end_line, end_col,
                          start + t.start_pos)
                if t.type == "COMMENT":
                    comments.append(tok.span)
                else:
                    tokens.append(tok)
            return Lexed(tokens, comments, True)
        except UnexpectedCharacters as err:
            restarts += 1
            if restarts > MAX_RESTARTS:
                return Lexed(tokens, comments, False)
            # lark declares pos_in_stream None on the base class; the lexer's
            # UnexpectedCharacters always sets it to the offset it stopped at.
            bad = start + cast(int, err.pos_in_stream)
            # Where lexing resumes, one character on (a bad "\n" cannot happen:
            # the whitespace terminal takes every newline).
            line = base_line + err.line - 1
            col = err.column - 1 + (base_col if err.line == 1 else 0)
            start, base_line, base_col = bad + 1, line, col + 1


_KEYWORD_TERMINALS: dict[str, str] | None = None


def keyword_terminals() -> dict[str, str]:
    """Terminal name -> word, for the grammar's reserved words (``IF`` -> ``if``)."""
    global _KEYWORD_TERMINALS
    if _KEYWORD_TERMINALS is None:
        _KEYWORD_TERMINALS = {
            t.name: t.pattern.value for t in grammar().terminals
            if t.pattern.type == "str" and t.pattern.value in KEYWORDS
        }
    return _KEYWORD_TERMINALS


class Lines:
    """Line starts of a text, lines ending at ``\\n`` (gpdsl's and lark's count)."""

    __slots__ = ("text", "starts")

    def __init__(self, text: str) -> None:
        self.text = text
        starts = [0]
        find = text.find
        i = find("\n")
        while i >= 0:
            starts.append(i + 1)
            i = find("\n", i + 1)
        self.starts = starts

    def __len__(self) -> int:
        return len(self.starts)

    def line(self, n: int) -> str:
        """Line ``n`` (0-based) without its line break; ``""`` past the end."""
        if not 0 <= n < len(self.starts):
            return ""
        end = self.starts[n + 1] - 1 if n + 1 < len(self.starts) else len(self.text)
        return self.text[self.starts[n]:end]

    def offset(self, line: int, col: int) -> int:
        """Character offset of ``(line, col)``, clamped into the text and its line."""
        if line < 0:
            return 0
        if line >= len(self.starts):
            return len(self.text)
        start = self.starts[line]
        end = self.starts[line + 1] - 1 if line + 1 < len(self.starts) else len(self.text)
        return start + max(0, min(col, end - start))

    def position(self, offset: int) -> tuple[int, int]:
        """0-based ``(line, col)`` of a character offset."""
        offset = max(0, min(offset, len(self.text)))
        n = bisect.bisect_right(self.starts, offset) - 1
        return n, offset - self.starts[n]

    def end(self) -> tuple[int, int]:
        """The position just after the last character."""
        return self.position(len(self.text))
