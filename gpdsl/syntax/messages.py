"""What a syntax error says, and where.

lark reports what it expected as terminal names (``RBRACE``, ``__ANON_0``) at the
token where parsing stopped; a person wants words (``'}'``, ``a name``) at the
place the mistake is. Two mistakes get words of their own: comparisons written
as a chain (``a < b < c``), and a missing ``}``, the one case where the two
places differ: inside an open body lark's contextual lexer reads the next declaration's
keyword as a name, so :func:`syntax_error` asks the parser's own state which
declaration is still open and says so at that keyword.
"""

from __future__ import annotations

import unicodedata

from lark import Lark, Token
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from gpdsl.errors import Pos, source_lines

__all__ = ["syntax_error", "error_pos"]


def syntax_error(err: UnexpectedInput, text: str, lark: Lark) -> tuple[str, Pos]:
    """The message and position of the :class:`DslSyntaxError` for ``err``."""
    chained = _chained_comparison(err)
    if chained is not None:
        return chained, error_pos(err, text)
    open_decl = _unclosed(err)
    if open_decl is not None:
        message, before = open_decl
        if before is not None:
            return message, Pos(before.line or 0, before.column or 0, before.end_line,
                                before.end_column)
        return message, error_pos(err, text)
    return _syntax_message(err, lark), error_pos(err, text)


def _describe_terminal(name: str, lark: Lark) -> str:
    if name == "$END":
        return "end of file"
    if name == "NAME":
        return "a name"
    if name == "NUMBER":
        return "a number"
    try:
        term = lark.get_terminal(name)
    except KeyError:
        return name
    pat = term.pattern
    if pat.type == "str":
        return f"'{pat.value}'"
    return name.lower()


def _describe_token(tok: Token) -> str:
    if tok.type == "$END":
        return "end of file"
    if tok.type == "NAME":
        return f"name '{tok.value}'"
    if tok.type == "NUMBER":
        return f"number {tok.value[:40]}"
    return f"'{tok.value}'"


def _syntax_message(err: UnexpectedInput, lark: Lark) -> str:
    if isinstance(err, UnexpectedCharacters):
        ch = err.char
        shown = repr(ch) if ch.isprintable() and ch != " " else f"{ch!r} (U+{ord(ch):04X})"
        if not ch.isascii():
            name = unicodedata.name(ch, "")
            shown = f"{ch!r} (U+{ord(ch):04X}{' ' + name if name else ''})"
            if unicodedata.category(ch) == "Nd" or ch.isdigit():
                return (f"unexpected character {shown}: numbers are written with the "
                        "ASCII digits 0-9")
        return f"unexpected character {shown}"
    if isinstance(err, UnexpectedEOF):
        return "unexpected end of file"
    assert isinstance(err, UnexpectedToken)
    expected = sorted({_describe_terminal(t, lark) for t in err.expected if not t.startswith("__")})
    found = _describe_token(err.token)
    if len(expected) > 8:
        return f"unexpected {found}"
    return f"unexpected {found}; expected {' or '.join(expected) if len(expected) < 3 else ', '.join(expected)}"


_COMPARISONS = (">", ">=", "<", "<=")


def _chained_comparison(err: UnexpectedInput) -> str | None:
    """``a < b < c``: the grammar makes comparisons non-associative (a Bool is no
    number to compare), and lark would only say it did not expect the second."""
    if not (isinstance(err, UnexpectedToken) and err.token.value in _COMPARISONS):
        return None
    try:
        stack = err.interactive_parser.parser_state.value_stack
    except AttributeError:  # pragma: no cover - every LALR UnexpectedToken has one
        return None
    first = stack[-2] if len(stack) >= 2 else None
    if not (isinstance(first, Token) and first.value in _COMPARISONS):
        return None
    return (f"comparisons do not chain ('{first.value}' then '{err.token.value}'): a "
            "comparison is a Bool, not a number; join two comparisons with 'and'")


#: The keywords that open a declaration, as lark names their terminals.
_OPENERS = {"CREATURE": "creature", "CONTROLLER": "controller", "SEQUENCE": "sequence"}


def _unclosed(err: UnexpectedInput) -> tuple[str, Token | None] | None:
    """A declaration left open by a missing ``}``: the message, and the token of
    the next declaration's keyword (None: the file ended). Inside an open body
    lark's contextual lexer reads that keyword as a name (a target, a command),
    so in a controller or a sequence the mistake shows only one token later, at
    the next declaration's name; the parser's stack tells which declaration is
    still open."""
    if not isinstance(err, UnexpectedToken):
        return None
    prev = [t for t in getattr(err, "token_history", None) or [] if t is not None]
    try:
        parser = err.interactive_parser
        stack = parser.parser_state.value_stack
    except AttributeError:  # pragma: no cover - every LALR UnexpectedToken has one
        return None
    # err.expected is the lexer state's terminals, wider than what the parser
    # takes here; accepts() asks the parser itself (only on this error path).
    if err.token.type == "$END":
        if "RBRACE" not in parser.accepts():
            return None
        before = None
    elif err.token.type == "NAME" and err.token.value in _OPENERS.values():
        if "RBRACE" not in parser.accepts():  # a creature's body: no name is read there
            return None
        before = err.token
    elif prev and prev[-1].type == "NAME" and prev[-1].value in _OPENERS.values():
        before = prev[-1]
    else:
        return None
    for i in range(len(stack) - 1, -1, -1):
        opener = stack[i]
        if isinstance(opener, Token) and opener.type in _OPENERS:
            name = stack[i + 1] if i + 1 < len(stack) else None
            what = _OPENERS[opener.type]
            if isinstance(name, Token) and name.type == "NAME":
                what += f" '{name.value}'"
            where = f"before '{before.value}'" if before is not None else "at the end of the file"
            return f"expected '}}' to close {what} {where}", before
    return None


def error_pos(err: UnexpectedInput, text: str) -> Pos:
    line = getattr(err, "line", None)
    col = getattr(err, "column", None)
    if (isinstance(err, UnexpectedToken) and err.token.type == "$END") or \
            not isinstance(line, int) or line < 1:
        lines = source_lines(text)
        return Pos(len(lines), len(lines[-1]) + 1)
    return Pos(line, col if isinstance(col, int) and col > 0 else 1)
