"""What is refused before lark sees a source text: too many bytes, characters
that other tools take for line breaks, and nesting deeper than the parser takes.

These checks are linear scans of the text, so a hostile input (a 100,000-deep
``if``, four gigabytes, a form feed) is refused in well under a second and at
its exact place, instead of after lark has built a tree for it. The language's
reserved words live here too, because the depth scan must tell them from names.
"""

from __future__ import annotations

import re
from typing import Any

from gpdsl.errors import Pos
from gpdsl.syntax import ast as A

__all__ = ["MAX_DEPTH", "MAX_SOURCE_BYTES", "LINE_BREAKS", "MATH_FUNCTIONS", "KEYWORDS",
           "size_error", "too_large", "bad_break", "depth_overflow", "pos_of"]

#: Deepest expression the parser accepts, in AST levels; parentheses may not nest
#: deeper either. Every pass (check, print, compare, hash, compile) handles it.
MAX_DEPTH = 10_000
#: Largest source accepted, in bytes of UTF-8 (4 MiB), so a stray multi-gigabyte
#: file fails fast.
MAX_SOURCE_BYTES = 4 * 1024 * 1024

#: Characters that ``str.splitlines``, editors or terminals may take for a line
#: break but lark does not. Not allowed anywhere in a source, not even in a
#: comment, so every tool numbers lines alike (``\r`` only when not before ``\n``).
LINE_BREAKS: dict[str, str] = {
    "\f": "form feed", "\v": "vertical tab", "\r": "carriage return not followed by a newline",
    "\x1c": "file separator", "\x1d": "group separator", "\x1e": "record separator",
    "\x85": "next line (NEL)", "\u2028": "line separator", "\u2029": "paragraph separator",
}
_BAD_BREAK = re.compile("[\f\v\x1c-\x1e\x85\u2028\u2029]|\r(?!\n)")

MATH_FUNCTIONS = ("sin", "cos", "sqrt", "log", "exp")
KEYWORDS = frozenset(
    """creature controller sequence for every bone joint spring claw angular motor
    mass radius friction limit stiffness damping lengths angles speed torque floor
    gravity duration if then else and or xor not true false nop let""".split()
) | frozenset(MATH_FUNCTIONS) | frozenset(A.SENSORS)


def pos_of(text: str, offset: int) -> Pos:
    """Line and column of a character offset, lines counted at newlines as lark does."""
    return Pos(text.count("\n", 0, offset) + 1, offset - text.rfind("\n", 0, offset))


def size_error(text: str) -> str | None:
    """Why ``text`` is too large (more than MAX_SOURCE_BYTES bytes of UTF-8), or None.
    Bytes are counted only when the characters alone do not decide it."""
    n = len(text)
    if n > MAX_SOURCE_BYTES:  # at least one byte a character: no need to encode
        return too_large(n, exact=text.isascii())
    if text.isascii() or n * 4 <= MAX_SOURCE_BYTES:  # at most four bytes a character
        return None
    size = len(text.encode("utf-8", "surrogatepass"))
    return too_large(size) if size > MAX_SOURCE_BYTES else None


def too_large(size: int, exact: bool = True) -> str:
    amount = f"{size:,} bytes" if exact else f"at least {size:,} bytes"
    return f"file is too large ({amount}; the limit is 4 MiB, {MAX_SOURCE_BYTES:,} bytes)"


def bad_break(text: str) -> tuple[str, Pos] | None:
    """The message and place of the first character of :data:`LINE_BREAKS`, or None."""
    if text.isascii() and not any(c in text for c in "\f\v\x1c\x1d\x1e\r"):
        return None  # the common case, at memchr speed
    m = _BAD_BREAK.search(text)
    if m is None:
        return None
    ch = m.group()
    return (f"{LINE_BREAKS[ch]} (U+{ord(ch):04X}) is not allowed, not even in a comment: a "
            "gpdsl line ends at a newline (\\n or \\r\\n) and nowhere else; use a space or a "
            "newline", pos_of(text, m.start()))


#: The text after every assignment's '=' (comments skipped: a '#' hides an '=').
_ASSIGN = re.compile(r"#[^\n]*|(?<![<>])=")
#: One token of an expression, after any whitespace and comments.
_TOKEN = re.compile(
    r"(?:[ \t\r\n]+|#[^\n]*)*"
    r"(?:(?P<num>(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)"
    r"|(?P<name>[A-Za-z_][A-Za-z0-9_]*)"
    r"|(?P<op>\*\*|>=|<=|[-+*/<>(),])"
    r"|(?P<other>.|\Z))", re.S)
#: What can make a node with children (or a parenthesis): an expression with fewer
#: of these than MAX_DEPTH cannot be too deep, whatever they are.
_NODE_CHARS = tuple("+-*/<>(")
_NODE_WORDS = ("if", "not", "and", "or", "xor", *MATH_FUNCTIONS)
_BINARY = {"or": 1, "xor": 2, "and": 3, ">": 5, ">=": 5, "<": 5, "<=": 5,
           "+": 6, "-": 6, "*": 7, "/": 7, "**": 9}
_NOT, _NEG = 4, 8  # the prefix operators' precedence (the grammar's strata)


def depth_overflow(text: str) -> Pos | None:
    """Where an expression nests deeper than :data:`MAX_DEPTH` (in AST levels, or in
    parentheses), found without lark: lark's LALR parse of a 100,000-deep ``if``
    takes 20 s. Only an assignment whose text holds more than MAX_DEPTH operators
    and parentheses can be that deep; each such is scanned by :func:`_scan`."""
    if len(text) <= MAX_DEPTH:
        return None
    starts = [m.end() for m in _ASSIGN.finditer(text) if m.group() == "="]
    for a, b in zip(starts, [*starts[1:], len(text)]):
        if b - a <= MAX_DEPTH:
            continue
        bound = sum(text.count(c, a, b) for c in _NODE_CHARS) + sum(
            text.count(w, a, b) for w in _NODE_WORDS)
        if bound < MAX_DEPTH:
            continue
        at = _scan(text, a)
        if at is not None:
            return pos_of(text, at)
    return None


def _scan(text: str, pos: int, limit: int = MAX_DEPTH) -> int | None:
    """The offset where the expression starting at ``pos`` first goes deeper than
    ``limit`` levels, or None. An operator-precedence parse of the grammar's
    expressions that keeps only depths: it counts levels as the AST does (a
    parenthesis is no level, ``-1.5`` is one constant) and stops at the first
    token past the limit: an operator, ``if`` or ``(`` opening level 10,001. On
    anything that is not a well-formed expression it gives up (None) and leaves
    the error to lark."""
    # ops: [kind, precedence, offset, n]; kind "b" binary, "p" prefix (not, -),
    # "i" if (n: 1 before then, 2 before else, 3 in the else part), "(" a
    # parenthesis, "f" a math function call, "s" another call (n: commas seen).
    ops: list[list[Any]] = []
    vals: list[tuple[int, bool]] = []  # (depth, is a bare number literal)
    pending = 0  # ops that will be nodes above whatever comes next
    parens = 0
    expect = True  # an operand next (else an operator or the end)

    def reduce(entry: list[Any]) -> int:
        kind = entry[0]
        if kind == "b":
            right, left = vals.pop(), vals.pop()
            d = 1 + max(left[0], right[0])
        elif kind == "p":
            d, literal = vals.pop()
            d = 1 if (literal and entry[1] == _NEG) else d + 1  # "-1.5" is one constant
        else:  # a complete if
            e, t, c = vals.pop(), vals.pop(), vals.pop()
            d = 1 + max(c[0], t[0], e[0])
        vals.append((d, False))
        return d

    def unwind() -> int | None:
        """Reduce what an operator of the loosest kind ends: binary and prefix
        operators and finished ifs. The offset of a node that is too deep, or None."""
        nonlocal pending
        while ops and (ops[-1][0] in "bp" or (ops[-1][0] == "i" and ops[-1][3] == 3)):
            entry = ops.pop()
            pending -= 1
            if reduce(entry) > limit:
                return entry[2]
        return None

    while True:
        m = _TOKEN.match(text, pos)
        assert m is not None  # the last alternative matches anything, or the end
        kind = m.lastgroup
        tok = m.group(kind) if kind else ""
        at = m.start(kind) if kind else m.end()
        pos = m.end()
        if expect:
            opened: list[Any] | None = None
            if kind == "num":
                vals.append((1, True))
                expect = False
                continue
            if kind == "name":
                if tok in ("true", "false", A.CLOCK):  # values, like a number
                    vals.append((1, False))
                    expect = False
                    continue
                if tok == "if":
                    opened = ["i", 0, at, 1]
                elif tok == "not":
                    opened = ["p", _NOT, at, 0]
                else:
                    nxt = _TOKEN.match(text, pos)
                    if nxt is not None and nxt.lastgroup == "op" and nxt.group("op") == "(":
                        if tok in KEYWORDS and tok not in MATH_FUNCTIONS and tok not in A.SENSORS:
                            return None
                        pos = nxt.end()
                        parens += 1
                        if parens > limit:
                            return at
                        fn = tok in MATH_FUNCTIONS
                        ops.append(["f" if fn else "s", -1, at, 0])
                        pending += fn
                        if pending > limit:
                            return at
                        continue
                    if tok in KEYWORDS:
                        return None
                    vals.append((1, False))  # a bare name: a sensor's argument
                    expect = False
                    continue
            elif kind == "op":
                if tok == "-":
                    opened = ["p", _NEG, at, 0]
                elif tok == "(":
                    parens += 1
                    if parens > limit:
                        return at
                    ops.append(["(", -1, at, 0])
                    continue
                elif tok == ")" and ops and ops[-1][0] in "fs" and ops[-1][3] == 0:
                    entry = ops.pop()  # "f()": a call just opened, without arguments
                    parens -= 1
                    pending -= entry[0] == "f"
                    vals.append((1, False))
                    expect = False
                    continue
            if opened is None:
                return None
            ops.append(opened)
            pending += 1
            if pending > limit:
                return at
            continue
        # An operand is complete: an operator, then/else, a comma or ')' goes on.
        if (kind == "op" and tok in _BINARY) or (kind == "name" and tok in ("and", "or", "xor")):
            p = _BINARY[tok]
            right = tok == "**"
            while ops and ops[-1][0] in "bp" and (
                    ops[-1][1] > p or (ops[-1][1] == p and not right)):
                entry = ops.pop()
                pending -= 1
                if reduce(entry) > limit:
                    return entry[2]
            ops.append(["b", p, at, 0])
            pending += 1
            if pending > limit:
                return at
            expect = True
            continue
        if kind == "name" and tok in ("then", "else"):
            deep = unwind()
            if deep is not None:
                return deep
            want = 1 if tok == "then" else 2
            if not (ops and ops[-1][0] == "i" and ops[-1][3] == want):
                return None
            ops[-1][3] += 1
            expect = True
            continue
        if kind == "op" and tok in "),":
            deep = unwind()
            if deep is not None:
                return deep
            if not ops or ops[-1][0] not in "(fs" or (tok == "," and ops[-1][0] == "("):
                return None
            if tok == ",":
                ops[-1][3] += 1
                expect = True
                continue
            entry = ops.pop()
            parens -= 1
            if entry[0] == "(":
                vals.append((vals.pop()[0], False))  # "(1.5)" is no literal for a minus
            else:
                n = entry[3] + 1
                args = vals[-n:]
                del vals[-n:]
                fn = entry[0] == "f"
                pending -= fn
                d = 1 + max(a[0] for a in args) if fn else 1
                vals.append((d, False))
                if d > limit:
                    return entry[2]
            continue
        # Anything else ends the expression (the next statement, '}', the end).
        deep = unwind()
        if deep is not None:
            return deep
        return None


# --- entry points -------------------------------------------------------------------------
