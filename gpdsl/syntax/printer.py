"""The canonical printer: AST -> source text.

``parse(format(a)) == a`` for every AST the parser can produce, and
``format(parse(s)) == s`` for canonical ``s``, at any width.

Parentheses are minimal, decided by precedence and associativity the way
CPython's ``ast.unparse`` does: each node has a precedence and each child slot
a minimum; a child below its slot's minimum is parenthesised. Numbers print with
``repr`` (exact round-trip, ``100.0`` stays a float, ``-0.0`` keeps its sign).

Layout is a small Wadler-style choice per node, made once, top-down, at the
column where the node starts: print the subtree flat if it fits in what is left
of the line, otherwise break it at its top level (``if``/``then``/``else`` on
their own lines, a chain of ``+``/``-``/``and``/... one operand a line, a call
or parenthesised operand as ``f(`` ... ``)``) and decide again one level down.
Every word joined in front of a child (``if ``, ``then ``, ``else ``,
``not ``, ``-``, ``+ ``...) is counted; a ``not``/``-`` whose operand cannot
start on its line opens parentheses (``not (``, ``-(``) instead.

**The width is a guarantee.** No line is longer than ``width`` unless it holds a
single item that is too long for any line: a number, a let's name or a sensor
reading such as ``elevation(b)`` (after at most the operator that joins it to the line before),
or, in a declaration, one word (a name, or a number with the ``(`` ``,`` ``)``
stuck to it). Comments are kept as written and do not count.

**Deep trees.** Indentation grows four spaces a level up to :func:`max_indent`
(half the width, rounded down to a multiple of four) and then stays there: the
levels below hang at that column. Lines so still fit however deep a tree is
(10,000 levels print, one level or a few a line), and printing takes linear
time and no recursion: the layout runs on an explicit stack.

Declarations wrap too: a creature part, a declaration header or a sequence that
does not fit continues on lines indented two levels (a part's options, a
header's ``for``/``every``), greedily, whole options first.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Union

from gpdsl.syntax import ast as A

__all__ = ["format", "format_expr", "WIDTH", "INDENT", "max_indent"]

WIDTH = 88
INDENT = "    "
#: Continuation lines of a part or a header: two levels in.
CONTINUE = INDENT * 2


def max_indent(width: int) -> int:
    """The deepest indentation (in columns) of a ``width``-wide layout: half the
    width, rounded down to a multiple of the indent; deeper levels hang there."""
    return len(INDENT) * (width // (2 * len(INDENT)))

# Precedence, loosest first (mirrors the grammar's strata).
IF, OR, XOR, AND, NOT, CMP, SUM, PROD, UNARY, POW, ATOM = range(11)

_BINARY_PREC = {
    "or": OR, "xor": XOR, "and": AND,
    ">": CMP, ">=": CMP, "<": CMP, "<=": CMP,
    "+": SUM, "-": SUM, "*": PROD, "/": PROD, "**": POW,
}


def _prec(node: A.Expr) -> int:
    if isinstance(node, A.If):
        return IF
    if isinstance(node, A.Binary):
        return _BINARY_PREC[node.op]
    if isinstance(node, A.Unary):
        if node.op == "not":
            return NOT
        if node.op == "-":
            return UNARY
        return ATOM
    if isinstance(node, A.Num) and math.copysign(1.0, node.value) < 0:
        return UNARY
    return ATOM


def _child_mins(node: A.Expr) -> tuple[int, ...]:
    """Minimum precedence each child may have without parentheses."""
    if isinstance(node, A.If):
        return (IF, IF, IF)
    if isinstance(node, A.Binary):
        p = _BINARY_PREC[node.op]
        if p == CMP:
            return (SUM, SUM)
        if p == POW:
            return (ATOM, UNARY)
        return (p, p + 1)
    if isinstance(node, A.Unary):
        if node.op == "not":
            return (NOT,)
        if node.op == "-":
            return (UNARY,)
        return (IF,)
    return ()


def _needs_parens(parent: A.Expr, index: int, child: A.Expr) -> bool:
    if isinstance(parent, A.Unary) and parent.op == "-" and isinstance(child, (A.Num,)):
        return True  # "-(1.5)" is a negation; "-1.5" would be a constant
    if isinstance(parent, A.Unary) and parent.op == "-" and isinstance(child, A.Unary) \
            and child.op == "-":
        return True  # "-(-x)" reads better than "--x"
    return _prec(child) < _child_mins(parent)[index]


def _leaf(node: A.Expr) -> str:
    if isinstance(node, A.Num):
        return repr(float(node.value))
    if isinstance(node, A.Bool):
        return "true" if node.value else "false"
    if isinstance(node, A.Sensor):
        if not node.args:  # the clock is written bare: "time"
            return node.kind
        return f"{node.kind}({', '.join(node.args)})"
    if isinstance(node, A.Ref):
        return node.name
    raise TypeError(f"not an expression node: {node!r}")


def _pieces(node: A.Expr, parens: bool = False) -> Iterable[str]:
    """The flat text of ``node`` as a stream of pieces (explicit stack)."""
    stack: list[str | A.Expr] = [node]
    if parens:
        stack = [")", node, "("]
    while stack:
        item = stack.pop()
        if isinstance(item, str):
            yield item
            continue
        kids = item.children
        if not kids:
            yield _leaf(item)
            continue
        wrapped: list[tuple[str | A.Expr, ...]] = []
        for i, k in enumerate(kids):
            if _needs_parens(item, i, k):
                wrapped.append(("(", k, ")"))
            else:
                wrapped.append((k,))
        seq: list[str | A.Expr]
        if isinstance(item, A.If):
            seq = ["if ", *wrapped[0], " then ", *wrapped[1], " else ", *wrapped[2]]
        elif isinstance(item, A.Binary):
            seq = [*wrapped[0], f" {item.op} ", *wrapped[1]]
        else:
            assert isinstance(item, A.Unary)  # the only other node with children
            if item.op == "not":
                seq = ["not ", *wrapped[0]]
            elif item.op == "-":
                seq = ["-", *wrapped[0]]
            else:
                seq = [f"{item.op}(", *kids, ")"]
        stack.extend(reversed(seq))


def _flat(node: A.Expr, parens: bool = False) -> str:
    return "".join(_pieces(node, parens))


class _Widths:
    """Flat width of every subtree and the width of its shortest possible first
    line when broken (its *head*), computed once bottom-up."""

    def __init__(self, tree: A.Expr) -> None:
        self.width: dict[int, int] = {}
        self.heads: dict[int, int] = {}

        def step(node: A.Expr, kids: list[int]) -> int:
            if not kids:
                w = h = len(_leaf(node))
            else:
                w = sum(kids) + sum(
                    2 for i, k in enumerate(node.children) if _needs_parens(node, i, k)
                )
                if isinstance(node, A.If):
                    w += len("if ") + len(" then ") + len(" else ")
                    h = len("if")
                elif isinstance(node, A.Binary):
                    w += len(node.op) + 2
                    left = node.left
                    h = 1 if _needs_parens(node, 0, left) else self.heads[id(left)]
                elif isinstance(node, A.Unary):
                    w += {"not": 4, "-": 1}.get(node.op, len(node.op) + 2)
                    # "not (" / "-(" at worst, "sin(": the rest goes below.
                    h = len(_PREFIX.get(node.op, node.op)) + 1
                else:  # pragma: no cover - every node kind is above
                    h = w
            self.width[id(node)] = w
            self.heads[id(node)] = h
            return w

        A.fold(tree, step)

    def __call__(self, node: A.Expr) -> int:
        return self.width[id(node)]

    def head(self, node: A.Expr) -> int:
        return self.heads[id(node)]


#: The unary operators printed as a prefix, not called like a function.
_PREFIX = {"not": "not ", "-": "-"}


def _chain(node: A.Binary) -> tuple[list[A.Expr], list[str]]:
    """Operands and operators of a left-associative chain at one precedence."""
    p = _BINARY_PREC[node.op]
    ops: list[str] = []
    operands: list[A.Expr] = []
    cur: A.Expr = node
    while (
        isinstance(cur, A.Binary) and _BINARY_PREC[cur.op] == p
        and not (cur is not node and _needs_parens_in_chain(cur, p))
    ):
        operands.append(cur.right)
        ops.append(cur.op)
        cur = cur.left
    operands.append(cur)
    operands.reverse()
    ops.reverse()
    return operands, ops


def _needs_parens_in_chain(node: A.Binary, p: int) -> bool:
    return p in (CMP, POW)


class _NewLine(int):
    """A layout item: start a new line indented this many columns."""


#: What :func:`_layout`'s stack holds: text, a :class:`_NewLine`, or a node with
#: the indentation of its continuation lines and whether it is parenthesised.
_Item = Union[str, _NewLine, tuple[A.Expr, int, bool]]


def _layout(node: A.Expr, indent: str, width: int, widths: _Widths, parens: bool,
            level: int = 0, col: int | None = None) -> list[str]:
    """Lines (with indentation) printing ``node`` starting at ``indent``; with
    ``col``, the first line's text is laid out to start at that column (after
    whatever the caller puts before it) and is returned after ``indent`` too.

    One pass over an explicit stack of items: text to append to the current
    line, a :class:`_NewLine`, or a node to lay out at the current column with
    the indentation its continuation lines take. (``level`` is unused; it is
    kept for callers written against the old signature.)
    """
    cap = max_indent(width)
    step = len(INDENT)
    lines: list[str] = []
    cur: list[str] = [indent]
    col = len(indent) if col is None else col
    stack: list[_Item] = [(node, len(indent), parens)]
    while stack:
        item = stack.pop()
        if isinstance(item, str):
            cur.append(item)
            col += len(item)
            continue
        if isinstance(item, _NewLine):
            lines.append("".join(cur))
            cur, col = [" " * item], int(item)
            continue
        n, ind, par = item
        if col + widths(n) + (2 if par else 0) <= width or (not n.children and not par):
            flat = _flat(n, par)
            cur.append(flat)
            col += len(flat)
            continue
        sub = _NewLine(ind + step if ind + step <= cap else ind)
        here = _NewLine(ind)
        seq: list[_Item]
        if par:
            seq = ["(", sub, (n, sub, False), here, ")"]
        elif isinstance(n, A.If):
            seq = []
            for word, i in (("if", 0), ("then", 1), ("else", 2)):
                k = n.children[i]
                pk = _needs_parens(n, i, k)
                at = col if i == 0 else ind
                if i:
                    seq.append(here)
                if at + len(word) + 1 + widths(k) + (2 if pk else 0) <= width:
                    seq += [word + " ", (k, sub, pk)]
                else:
                    seq += [word, sub, (k, sub, pk)]
        elif isinstance(n, A.Binary) and _BINARY_PREC[n.op] not in (CMP, POW):
            operands, ops = _chain(n)
            mins = _child_mins(n)
            first = operands[0]
            seq = [(first, ind, _prec(first) < mins[0])]
            for op, k in zip(ops, operands[1:]):
                seq += [here, op + " ", (k, sub, _prec(k) < mins[1])]
        elif isinstance(n, A.Binary):  # comparison or power: two operands, op between
            seq = [(n.left, ind, _needs_parens(n, 0, n.left)), here, n.op + " ",
                   (n.right, sub, _needs_parens(n, 1, n.right))]
        else:
            assert isinstance(n, A.Unary)
            (k,) = n.children
            pk = _needs_parens(n, 0, k)
            prefix = _PREFIX.get(n.op)
            if prefix is None:  # a function call
                seq = [n.op + "(", sub, (k, sub, False), here, ")"]
            elif pk or col + len(prefix) + widths.head(k) <= width:
                seq = [prefix, (k, ind, pk)]  # the operand goes on at the same indent
            else:  # the operand's first line would not fit: open a parenthesis
                seq = [prefix + "(", sub, (k, sub, False), here, ")"]
        stack.extend(reversed(seq))
    lines.append("".join(cur))
    return lines


def format_expr(tree: A.Expr, width: int = WIDTH, indent: str = "") -> str:
    """One expression, broken across lines if it does not fit in ``width``."""
    return "\n".join(_layout(tree, indent, width, _Widths(tree), False))


# --- declarations ------------------------------------------------------------------------

def _n(x: float) -> str:
    return repr(float(x))


def _point(p: A.Point) -> str:
    return f"{p.bone}.{p.where}"


def _fill(units: list[list[str]], indent: str, width: int, cont: str = CONTINUE
          ) -> list[str]:
    """Words, grouped in units (a keyword and its values), filled greedily into
    lines: the first at ``indent``, the rest at ``cont``. A unit goes whole on the
    current line if it fits, else whole on the next; one too long for a line of
    its own is filled word by word."""
    lines: list[str] = []
    cur, fresh = indent, True  # fresh: nothing on the current line yet

    def fits(text: str) -> bool:
        return len(cur) + (0 if fresh else 1) + len(text) <= width

    def newline() -> None:
        nonlocal cur, fresh
        lines.append(cur)
        cur, fresh = cont, True

    def put(text: str) -> None:
        nonlocal cur, fresh
        cur += text if fresh else " " + text
        fresh = False

    for unit in units:
        text = " ".join(unit)
        if fits(text):
            put(text)
        elif not fresh and len(cont) + len(text) <= width:
            newline()
            put(text)
        else:  # too long for a line of its own: word by word
            for word in unit:
                if not fresh and not fits(word):
                    newline()
                put(word)
    lines.append(cur)
    return lines


def _part_units(p: A.Part) -> list[list[str]]:
    """The words of a part, grouped: name, points or coordinates, each option."""
    def opt(key: str, *values: float) -> list[str]:
        return [key, *(_n(v) for v in values)]

    def coord(xy: tuple[float, float]) -> list[str]:
        return [f"({_n(xy[0])},", f"{_n(xy[1])})"]

    if isinstance(p, A.Bone):
        units = [["bone", p.name], coord(p.start), ["->", *coord(p.end)]]
        units += [opt(k, getattr(p, k)) for k in ("mass", "radius", "friction")
                  if getattr(p, k) is not None]
        return units
    if isinstance(p, A.Joint):
        units = [["joint", p.name], [_point(p.a)], [_point(p.b)]]
        if p.limit is not None:
            units.append(opt("limit", *p.limit))
        return units
    if isinstance(p, A.Spring):
        units = [["spring", p.name], [_point(p.a)], [_point(p.b)]]
        if p.stiffness is not None:
            units.append(opt("stiffness", p.stiffness))
        if p.damping is not None:
            units.append(opt("damping", p.damping))
        if p.lengths is not None:
            units.append(opt("lengths", *p.lengths))
        return units
    if isinstance(p, A.Claw):
        return [["claw", p.name], [_point(p.at)]]
    if isinstance(p, A.AngularSpring):
        units = [["angular", p.name], [p.joint]]
        if p.angles is not None:
            units.append(opt("angles", *p.angles))
        if p.stiffness is not None:
            units.append(opt("stiffness", p.stiffness))
        if p.damping is not None:
            units.append(opt("damping", p.damping))
        return units
    if isinstance(p, A.Motor):
        units = [["motor", p.name], [p.joint]]
        if p.speed is not None:
            units.append(opt("speed", p.speed))
        if p.torque is not None:
            units.append(opt("torque", p.torque))
        return units
    if isinstance(p, A.Setting):
        key = ["floor", "friction"] if p.key == "floor_friction" else [p.key]
        return [[*key, _n(p.value)]]
    raise TypeError(f"not a creature part: {p!r}")


def _part(p: A.Part) -> str:
    """A part on one line."""
    return " ".join(" ".join(u) for u in _part_units(p))


def _part_lines(p: A.Part, width: int, indent: str = INDENT) -> list[str]:
    return _fill(_part_units(p), indent, width)


def _with_comments(stmt: A.Part | A.Assign | A.Let, lines: list[str],
                   indent: str) -> list[str]:
    out = [indent + c for c in stmt.leading]
    out.extend(lines)
    if stmt.trailing:
        out[-1] += "  " + stmt.trailing
    return out


def _assign(a: A.Assign | A.Let, width: int, indent: str = INDENT) -> list[str]:
    """An assignment or a let: on one line if it fits, else the expression laid
    out below its head, one level in."""
    head = f"{indent}let {a.name} = " if isinstance(a, A.Let) else f"{indent}{a.target} = "
    widths = _Widths(a.expr)
    if len(head) + widths(a.expr) <= width:
        return [head + _flat(a.expr)]
    lines = _layout(a.expr, indent + INDENT, width, widths, False)
    return [head.rstrip(), *lines]


def _header_units(decl: A.Decl) -> list[list[str]]:
    if isinstance(decl, A.Creature):
        return [["creature", decl.name], ["{"]]
    kw = "controller" if isinstance(decl, A.Controller) else "sequence"
    units = [[kw, decl.name], ["for", decl.creature]]
    if decl.every is not None:
        units.append(["every", _n(decl.every)])
    return [*units, ["{"]]


def _header(decl: A.Decl) -> str:
    """A declaration's header on one line."""
    return " ".join(" ".join(u) for u in _header_units(decl))


def _decl(decl: A.Decl, width: int) -> list[str]:
    lines = [c for c in decl.leading]
    head = _fill(_header_units(decl), "", width)
    if decl.header:
        head[-1] += "  " + decl.header
    lines.extend(head)
    if isinstance(decl, A.Creature):
        for p in decl.body:
            lines.extend(_with_comments(p, _part_lines(p, width), INDENT))
    elif isinstance(decl, A.Controller):
        trees: tuple[A.Let | A.Assign, ...] = (*decl.lets, *decl.assigns)
        for a in trees:  # lets first: a let is seen by all below it
            lines.extend(_with_comments(a, _assign(a, width), INDENT))
    elif decl.codes:
        words = [[decl.table.name(code)] for code in decl.codes]
        lines.extend(_fill(words, INDENT, width, cont=INDENT))
    lines.extend(INDENT + c for c in decl.closing)
    lines.append("}" + ("  " + decl.trailing if decl.trailing else ""))
    return lines


def format(node: object, width: int = WIDTH) -> str:
    """Canonical source of a module, declaration, statement or expression."""
    if isinstance(node, A.Module):
        blocks = ["\n".join(_decl(d, width)) for d in node.decls]
        if node.closing:
            blocks.append("\n".join(node.closing))
        return "\n\n".join(blocks) + "\n" if blocks else ""
    if isinstance(node, (A.Creature, A.Controller, A.Sequence)):
        return "\n".join(_decl(node, width)) + "\n"
    if isinstance(node, (A.Assign, A.Let)):
        return "\n".join(_assign(node, width, indent="")) + "\n"
    if isinstance(node, A.Expr):
        return format_expr(node, width)
    if isinstance(node, (A.Bone, A.Joint, A.Spring, A.Claw, A.AngularSpring, A.Motor,
                         A.Setting)):
        return "\n".join(_part_lines(node, width, indent=""))
    raise TypeError(f"cannot format {type(node).__name__}")


def flat_spans(tree: A.Expr) -> tuple[str, dict[A.Path, tuple[int, int]],
                                       dict[A.Path, tuple[int, int]]]:
    """The flat text of ``tree`` with, for every path, the character span of the
    whole subtree and of the node's own token (operator, function name, ``if``,
    or the leaf itself). The structural diff highlights changes with them."""
    out: list[str] = []
    length = 0
    spans: dict[A.Path, tuple[int, int]] = {}
    labels: dict[A.Path, tuple[int, int]] = {}
    starts: dict[A.Path, int] = {}
    # Work items: ("node", expr, path) | ("text", str, label_path | None)
    #             | ("open", path) | ("close", path)
    stack: list[tuple] = [("node", tree, ())]
    while stack:
        item = stack.pop()
        tag = item[0]
        if tag == "text":
            _, text, label = item
            if label is not None:
                lead = len(text) - len(text.lstrip())
                labels[label] = (length + lead, length + len(text.rstrip()))
            out.append(text)
            length += len(text)
            continue
        if tag == "open":
            starts[item[1]] = length
            continue
        if tag == "close":
            spans[item[1]] = (starts.pop(item[1]), length)
            continue
        node: A.Expr
        path: A.Path
        _, node, path = item
        kids = node.children
        if not kids:
            text = _leaf(node)
            spans[path] = labels[path] = (length, length + len(text))
            out.append(text)
            length += len(text)
            continue
        parts: list[list[tuple]] = []
        for i, k in enumerate(kids):
            sub: list[tuple] = [("node", k, (*path, i))]
            if _needs_parens(node, i, k):
                sub = [("text", "(", None), *sub, ("text", ")", None)]
            parts.append(sub)
        seq: list[tuple]
        if isinstance(node, A.If):
            seq = [("text", "if ", path), *parts[0], ("text", " then ", None), *parts[1],
                   ("text", " else ", None), *parts[2]]
        elif isinstance(node, A.Binary):
            seq = [*parts[0], ("text", f" {node.op} ", path), *parts[1]]
        else:
            assert isinstance(node, A.Unary)  # the only other node with children
            if node.op == "not":
                seq = [("text", "not ", path), *parts[0]]
            elif node.op == "-":
                seq = [("text", "-", path), *parts[0]]
            else:
                seq = [("text", node.op, path), ("text", "(", None), *parts[0],
                       ("text", ")", None)]
        stack.append(("close", path))
        stack.extend(reversed(seq))
        stack.append(("open", path))
    return "".join(out), spans, labels
