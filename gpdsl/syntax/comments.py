"""Keep hand-written comments with the statements they annotate.

gpdsl has no string literals, so every ``#`` starts a comment and a regular
expression finds them all. Each comment is attached to a node by line:

* an end-of-line comment goes with the statement (or declaration) that ends on
  its line, or with the declaration whose header's ``{`` is on its line (a
  header may span lines);
* a whole-line comment goes with the next statement in the same block, or, when
  nothing follows in the block, before the block's closing ``}``; before a
  declaration it goes with that declaration, after the last one with the file;
* a comment inside a multi-line expression moves to its statement.

Comments are kept in fields that take no part in equality.
"""

from __future__ import annotations

import bisect
import dataclasses
import re
from typing import Any

from gpdsl.syntax import ast as A

__all__ = ["attach_comments", "find_comments"]

_COMMENT = re.compile(r"#[^\n]*")


def find_comments(text: str) -> list[tuple[int, int, bool, str]]:
    """``(line, column, is_end_of_line, text)`` of every comment, in order."""
    out = []
    line = 1
    last = 0
    line_start = 0
    for m in _COMMENT.finditer(text):
        start = m.start()
        nl = text.count("\n", last, start)
        if nl:
            line += nl
            line_start = text.rfind("\n", 0, start) + 1
        last = start
        before = text[line_start:start]
        out.append((line, start - line_start + 1, bool(before.strip()), m.group().rstrip()))
    return out


def _span(node: Any) -> tuple[int, int, int]:
    pos = node.pos
    if pos is None:
        return (0, 0, 0)
    return (pos.line, pos.end_line or pos.line, pos.end_column or 0)


class _Slots:
    """Mutable comment lists for one node while attaching."""

    def __init__(self) -> None:
        self.leading: list[str] = []
        self.trailing: str | None = None
        self.header: str | None = None
        self.closing: list[str] = []


def _statements(decl: A.Decl) -> tuple[Any, ...]:
    if isinstance(decl, A.Creature):
        return decl.body
    if isinstance(decl, A.Controller):
        if not decl.lets:
            return decl.assigns
        # Lets and assignments may interleave in the source: attach in source order.
        return tuple(sorted((*decl.lets, *decl.assigns), key=lambda st: _span(st)[:2]))
    return ()


_BRACE = re.compile(r"#[^\n]*|\{")


def _header_lines(decls: tuple[A.Decl, ...], text: str) -> list[int]:
    """The line of each declaration's opening ``{`` (a header may span lines)."""
    starts = [0, *(m.end() for m in re.finditer("\n", text))]
    out = []
    for decl in decls:
        line, _, _ = _span(decl)
        if not line or decl.pos is None or line > len(starts):
            out.append(line)
            continue
        off = starts[line - 1] + decl.pos.column - 1
        m = _BRACE.search(text, off)
        while m is not None and m.group() != "{":
            m = _BRACE.search(text, m.end())
        out.append(line + text.count("\n", off, m.start()) if m else line)
    return out


def attach_comments(module: A.Module, text: str) -> A.Module:
    """``module`` with every comment of ``text`` attached (see the module notes).
    Linear in the number of comments and statements: both are in source order,
    so each comment finds its declaration and statement by bisection."""
    comments = find_comments(text)
    if not comments:
        return module
    decls = module.decls
    dslots = [_Slots() for _ in decls]
    sslots = [[_Slots() for _ in _statements(d)] for d in decls]
    closing: list[str] = []
    spans = [_span(d) for d in decls]
    d_starts = [s[0] for s in spans]
    headers = _header_lines(decls, text)
    s_ends = [[_span(st)[1] for st in _statements(d)] for d in decls]
    for line, col, eol, body in comments:
        di = bisect.bisect_right(d_starts, line) - 1
        if di >= 0 and line <= spans[di][1]:
            d_start, d_end, d_end_col = spans[di]
            ends = s_ends[di]
            si = bisect.bisect_left(ends, line)  # the first statement ending at or after it
            if line == d_end and col >= d_end_col and eol:
                dslots[di].trailing = body
            elif eol and line == headers[di] and dslots[di].header is None and not (
                si < len(ends) and ends[si] == line
            ):
                dslots[di].header = body
            elif si < len(ends):
                # At the end of a statement's last line, inside a multi-line
                # statement, or just before one.
                if eol and ends[si] == line:
                    sslots[di][si].trailing = body
                else:
                    sslots[di][si].leading.append(body)
            else:
                dslots[di].closing.append(body)
            continue
        nxt = di + 1
        if nxt < len(decls):
            dslots[nxt].leading.append(body)
        else:
            closing.append(body)

    new_decls = []
    for decl, ds, ss in zip(decls, dslots, sslots):
        stmts = _statements(decl)
        if stmts:
            new_stmts = tuple(
                dataclasses.replace(st, leading=tuple(s.leading), trailing=s.trailing)
                if (s.leading or s.trailing) else st
                for st, s in zip(stmts, ss)
            )
            if isinstance(decl, A.Creature):
                decl = dataclasses.replace(decl, body=new_stmts)
            else:
                assert isinstance(decl, A.Controller)  # a sequence has no statements
                decl = dataclasses.replace(
                    decl, lets=tuple(st for st in new_stmts if isinstance(st, A.Let)),
                    assigns=tuple(st for st in new_stmts if isinstance(st, A.Assign)))
        if ds.leading or ds.trailing or ds.header or ds.closing:
            decl = dataclasses.replace(
                decl, leading=tuple(ds.leading), trailing=ds.trailing,
                header=ds.header, closing=tuple(ds.closing),
            )
        new_decls.append(decl)
    return dataclasses.replace(module, decls=tuple(new_decls), closing=tuple(closing))
