"""Hover: what the thing under the cursor is, as markdown.

Only a cursor on a token, or just after one, gets a hover. In order: a
sequence command (its op-code, 0-based as in the API, and its number in the
chapter's Figure 6.1, one more); a name (the part or declaration it names,
with its canonical source line from the printer); the ``.end`` of a bone point
(which point, and where it is drawn); inside an assignment, the smallest
expression node holding the cursor and its type (found by descending from the
tree's root into the child that holds the cursor: depth steps, not a walk of
the tree), plus what a sensor, function or reserved word under the cursor is;
elsewhere, what a reserved word is, and the number after ``every`` (the
control period).
"""

from __future__ import annotations

import bisect
import dataclasses
from dataclasses import dataclass
from typing import Any, cast

from gpdsl.syntax import ast as A
from gpdsl.syntax.printer import format, format_expr
from gpdsl.types import point_xy, root_type
from gpdsl.lsp.analysis import Analysis
from gpdsl.lsp.index import KIND_NAMES, CommandAt, Occurrence, PointAt
from gpdsl.lsp.tokens import Span, keyword_terminals, span_of
from gpdsl.lsp.words import FUNCTION_DOCS, SENSOR_DOCS, WORDS, signature

__all__ = ["HoverInfo", "hover", "describe_part", "describe_let", "canonical"]

#: Longest expression (in lines of canonical text) a hover shows whole.
_SHOWN_LINES = 12
#: Expressions with more nodes than this are not printed in a hover.
_SHOWN_NODES = 5_000


@dataclass(frozen=True, slots=True)
class HoverInfo:
    span: Span
    markdown: str


def hover(analysis: Analysis, line: int, col: int) -> HoverInfo | None:
    """The hover at 0-based ``(line, col)`` (code points), or None.

    What is under the cursor (the character at ``col``) comes first; only when
    that is nothing, what ends just before it (a cursor after a word). A
    cursor on no token and touching none (blank space, past the end of the
    line) gets nothing."""
    if col > len(analysis.lines.line(line)) or analysis.lexed.in_comment(line, col) \
            or analysis.lexed.touching(line, col) is None:
        return None
    return _under(analysis, line, col, touching=False) or \
        _under(analysis, line, col, touching=True)


def _under(analysis: Analysis, line: int, col: int, touching: bool) -> HoverInfo | None:
    index = analysis.index
    cmd = index.commands.at(line, col, touching)
    if cmd is not None:
        return HoverInfo(cmd.span, _command(cmd))
    occ = index.occurrences.at(line, col, touching)
    if occ is not None:
        return HoverInfo(occ.span, _name(analysis, occ))
    point = index.points.at(line, col, touching)
    if point is not None:
        return HoverInfo(point.span, _point(analysis, point))
    word = _word_at(analysis, line, col, touching)
    at = index.assigns.at(line, col, touching)
    if at is not None:
        node = _smallest(at.assign.expr, line, col)
        if node is not None:
            text = _expression(node, at)
            if word is not None and word[1]:
                text += "\n\n---\n\n" + word[1]
            return HoverInfo(span_of(node.pos) or at.span, text)
    if word is not None and word[1]:
        return HoverInfo(word[0], word[1])
    return None


# --- sequence commands -------------------------------------------------------------

def _command(cmd: CommandAt) -> str:
    table = cmd.sequence.table
    if cmd.component is None:
        head = (f"`nop`: the \"nothing\" op-code, stored as {table.nop} (`len(table)`): "
                "a tick in which no component changes")
    else:
        c = table.commands[cmd.code] if 0 <= cmd.code < len(table) else None
        kind = KIND_NAMES.get(c.kind, c.kind) if c is not None else "component"
        head = (f"op-code {cmd.code} (Figure 6.1's command {cmd.code + 1}): {kind} "
                f"`{cmd.component}` → {cmd.state}")
    tail = (f"sequence `{cmd.sequence.name}` for creature `{cmd.sequence.creature}`: "
            f"op-codes 0–{len(table) - 1}, {table.nop} is nop" if len(table) else
            f"creature `{cmd.sequence.creature}` has no active component")
    return f"{head}\n\n{tail}"


# --- points ---------------------------------------------------------------------------

_WHERE = {"start": "the start", "mid": "the middle", "end": "the end"}


def _point(analysis: Analysis, at: PointAt) -> str:
    """``the end of bone `back` ``, and where the drawing puts it."""
    pt = at.point
    text = f"`{pt.bone}.{pt.where}`: {_WHERE.get(pt.where, pt.where)} of bone `{pt.bone}`"
    bone = analysis.index.nodes.get(("part", at.creature, pt.bone))
    if isinstance(bone, A.Bone):
        x, y = point_xy(bone, pt.where)
        text += f", drawn at ({x!r}, {y!r})"
    return text


# --- names ----------------------------------------------------------------------------

def _name(analysis: Analysis, occ: Occurrence) -> str:
    node = analysis.index.nodes.get(occ.key)
    if occ.key[0] == "let":
        _, ctl, name = occ.key
        if not isinstance(node, A.Let):
            return f"unknown name `{name}`: controller `{ctl}` has no such let"
        return describe_let(node, ctl)
    if occ.key[0] == "part":
        _, cname, name = occ.key
        if node is None:
            if cname in analysis.broken:
                return f"`{name}` of creature `{cname}`, whose declaration does not parse"
            return (f"unknown name `{name}`: creature `{cname}` has no such part"
                    if cname in analysis.creatures else
                    f"`{name}` of creature `{cname}`, which is not declared in this file")
        # A part's key names a part (Index._add files each node under its kind).
        return describe_part(cast(A.NamedPart, node), cname)
    (_, name) = occ.key
    if node is None:
        return f"unknown creature `{name}`: no declaration of that name in this file"
    return _describe_decl(cast(A.Decl, node), analysis)  # a declaration's key, likewise


def describe_let(lt: A.Let, controller: str) -> str:
    """``let `back` : `Bool` `` and its canonical source (a long body shortened)."""
    text = f"let `{lt.name}` : `{lt.expr.type.value}` of controller `{controller}`"
    if A.size(lt.expr) > _SHOWN_NODES:
        return f"{text} ({A.size(lt.expr):,} nodes)"
    lines = canonical(lt).rstrip("\n").split("\n")
    if len(lines) > _SHOWN_LINES:
        lines = [*lines[:_SHOWN_LINES], "..."]
    shown = "\n".join(lines)
    return f"{text}, computed once per control tick\n\n```gp\n{shown}\n```"


def describe_part(part: A.NamedPart, creature: str) -> str:
    """``joint `knee` of creature `walker` `` and the part's canonical source."""
    kind = KIND_NAMES.get(part.kind, part.kind)
    text = f"{kind} `{part.name}` of creature `{creature}`"
    if isinstance(part, (A.Spring, A.Claw, A.AngularSpring, A.Motor)):
        states = ", ".join(A.STATES[part.kind])
        text += f" (states {states}; takes a {root_type(part).value} tree)"
    return f"{text}\n\n```gp\n{canonical(part)}\n```"


def canonical(node: A.Decl | A.Part | A.Let) -> str:
    """The printer's text of a part, or a declaration's header (its body left out)."""
    if isinstance(node, (A.Creature, A.Controller, A.Sequence)):
        empty: dict[str, Any] = {"body": ()} if isinstance(node, A.Creature) else \
            {"assigns": (), "lets": ()} if isinstance(node, A.Controller) else {"codes": ()}
        header = dataclasses.replace(node, leading=(), trailing=None, header=None,
                                     closing=(), **empty)
        return format(header).rstrip("\n").removesuffix("}").rstrip()
    bare = dataclasses.replace(node, leading=(), trailing=None)
    return format(bare)


def _describe_decl(d: A.Decl, analysis: Analysis) -> str:
    if isinstance(d, A.Creature):
        sym = next((s for s in analysis.index.symbols if s.name == d.name), None)
        head = f"creature `{d.name}`" + (f": {sym.detail}" if sym and sym.detail else "")
        table = A.OpTable.of(d)
        head += f"; {len(table)} op-codes (0–{len(table) - 1})" if len(table) else ""
    elif isinstance(d, A.Controller):
        head = f"controller `{d.name}` for creature `{d.creature}`: " \
               f"{len(d.assigns)} tree{'s' if len(d.assigns) != 1 else ''}"
        if d.lets:
            head += f", {len(d.lets)} let{'s' if len(d.lets) != 1 else ''}"
    else:
        head = f"sequence `{d.name}` for creature `{d.creature}`: " \
               f"{len(d.codes)} command{'s' if len(d.codes) != 1 else ''}"
    return f"{head}\n\n```gp\n{canonical(d)}\n```"


# --- expressions ------------------------------------------------------------------------

def _covers(node: A.Expr, line: int, col: int) -> bool:
    s = span_of(node.pos)
    return s is not None and (s.line, s.col) <= (line, col) < (s.end_line, s.end_col)


def _smallest(tree: A.Expr, line: int, col: int) -> A.Expr | None:
    """The smallest node of ``tree`` whose span holds ``(line, col)``."""
    if not _covers(tree, line, col):
        s = span_of(tree.pos)
        if s is None or (line, col) != (s.end_line, s.end_col):
            return None  # a cursor just after the tree still shows the tree
    node = tree
    while True:
        for child in node.children:
            if _covers(child, line, col):
                node = child
                break
        else:
            return node


def _expression(node: A.Expr, at) -> str:
    typ = node.type.value
    if A.size(node) > _SHOWN_NODES:
        shown = f"({A.size(node):,} nodes)"
    else:
        lines = format_expr(node).split("\n")
        if len(lines) > _SHOWN_LINES:
            lines = [*lines[:_SHOWN_LINES], "..."]
        shown = "\n".join(lines)
    text = f"expression : `{typ}`\n\n```gp\n{shown}\n```"
    if node is at.assign.expr and isinstance(at.assign, A.Let):
        text += f"\n\nthe body of let `{at.assign.name}` in controller `{at.controller.name}`"
    elif node is at.assign.expr:
        text += f"\n\nthe tree of `{at.assign.target}` in controller `{at.controller.name}`"
    return text


def _word_at(analysis: Analysis, line: int, col: int, touching: bool
             ) -> tuple[Span, str] | None:
    """The token under the cursor (or, ``touching``, ending there) and what it
    is, when it is a reserved word, a sensor or a math function."""
    i = analysis.lexed.touching(line, col)
    if i is None:
        return None
    t = analysis.lexed.tokens[i]
    if not touching and (line, col) >= (t.end_line, t.end_col):
        return None
    if t.type == "NUMBER" and i > 0 and analysis.lexed.tokens[i - 1].type == "EVERY":
        return t.span, _period(analysis, i)
    if t.type in keyword_terminals():
        return t.span, f"`{t.value}`: {WORDS.get(t.value, 'a reserved word')}"
    if t.type == "NAME" and (t.value in SENSOR_DOCS or t.value in FUNCTION_DOCS):
        doc = SENSOR_DOCS.get(t.value) or FUNCTION_DOCS[t.value]
        kind = "sensor" if t.value in SENSOR_DOCS else "function"
        return t.span, f"{kind} `{signature(t.value)}`: {doc}"
    return t.span, ""


def _period(analysis: Analysis, i: int) -> str:
    """What the number after ``every`` (token ``i``) is."""
    toks = analysis.lexed.tokens
    heads = analysis.lexed.heads
    h = heads[bisect.bisect_left(heads, i) - 1] if heads and heads[0] < i else None
    seconds = toks[i].value
    text = f"`{seconds}`: the control period in seconds"
    if h is not None and h + 1 < len(toks) and toks[h + 1].type == "NAME":
        name = toks[h + 1].value
        if toks[h].type == "CONTROLLER":
            text += f": the trees of controller `{name}` are read every {seconds} s"
        elif toks[h].type == "SEQUENCE":
            text += f": sequence `{name}` plays its next command every {seconds} s"
    return text
