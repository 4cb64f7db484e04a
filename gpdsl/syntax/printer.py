"""The canonical printer: AST -> source text.

``parse(format(a)) == a`` for every AST the parser can produce, and
``format(parse(s)) == s`` for canonical ``s``, at any width.

Parentheses are minimal, decided by precedence and associativity the way
CPython's ``ast.unparse`` does: each node has a precedence and each child slot
a minimum; a child below its slot's minimum is parenthesised. Numbers print with
``repr`` (exact round-trip, ``100.0`` stays a float, ``-0.0`` keeps its sign).

Layout is a small Wadler-style choice per node: print a subtree flat if it fits
in the remaining width, otherwise break it at its top level (``if``/``then``/
``else`` on their own lines, a chain of ``+``/``-``/``and``/... one operand a
line) and try again one level down. Below :data:`BREAK_DEPTH` levels subtrees
print flat, so deep trees cost linear time and no recursion.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

from gpdsl.syntax import ast as A

__all__ = ["format", "format_expr", "WIDTH", "BREAK_DEPTH"]

WIDTH = 88
BREAK_DEPTH = 24
INDENT = "    "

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
        return f"{node.kind}({', '.join(node.args)})"
    raise TypeError(f"not an expression node: {node!r}")


def _pieces(node: A.Expr, parens: bool = False) -> Iterable[str]:
    """The flat text of ``node`` as a stream of pieces (explicit stack)."""
    stack: list[object] = [node]
    if parens:
        stack = [")", node, "("]
    while stack:
        item = stack.pop()
        if isinstance(item, str):
            yield item
            continue
        assert isinstance(item, A.Expr)
        kids = item.children
        if not kids:
            yield _leaf(item)
            continue
        wrapped: list[object] = []
        for i, k in enumerate(kids):
            if _needs_parens(item, i, k):
                wrapped.append(("(", k, ")"))
            else:
                wrapped.append((k,))
        seq: list[object]
        if isinstance(item, A.If):
            seq = ["if ", *wrapped[0], " then ", *wrapped[1], " else ", *wrapped[2]]
        elif isinstance(item, A.Binary):
            seq = [*wrapped[0], f" {item.op} ", *wrapped[1]]
        elif item.op == "not":  # type: ignore[attr-defined]
            seq = ["not ", *wrapped[0]]
        elif item.op == "-":  # type: ignore[attr-defined]
            seq = ["-", *wrapped[0]]
        else:
            seq = [f"{item.op}(", *kids, ")"]  # type: ignore[attr-defined]
        stack.extend(reversed(seq))


def _flat(node: A.Expr, parens: bool = False) -> str:
    return "".join(_pieces(node, parens))


class _Widths:
    """Flat width of every subtree, computed once bottom-up."""

    def __init__(self, tree: A.Expr) -> None:
        self.width: dict[int, int] = {}

        def step(node: A.Expr, kids: list[int]) -> int:
            if not kids:
                w = len(_leaf(node))
            else:
                w = sum(kids) + sum(
                    2 for i, k in enumerate(node.children) if _needs_parens(node, i, k)
                )
                if isinstance(node, A.If):
                    w += len("if ") + len(" then ") + len(" else ")
                elif isinstance(node, A.Binary):
                    w += len(node.op) + 2
                elif isinstance(node, A.Unary):
                    w += {"not": 4, "-": 1}.get(node.op, len(node.op) + 2)
            self.width[id(node)] = w
            return w

        A.fold(tree, step)

    def __call__(self, node: A.Expr) -> int:
        return self.width[id(node)]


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


def _layout(node: A.Expr, indent: str, width: int, widths: _Widths, parens: bool,
            level: int) -> list[str]:
    """Lines (with indentation) printing ``node`` starting at ``indent``."""
    extra = 2 if parens else 0
    if len(indent) + widths(node) + extra <= width or level >= BREAK_DEPTH or not node.children:
        return [indent + _flat(node, parens)]
    if parens:
        inner = _layout(node, indent + INDENT, width, widths, False, level + 1)
        return [indent + "(", *inner, indent + ")"]
    sub = indent + INDENT

    def child(k: A.Expr, i: int, parent: A.Expr, at: str) -> list[str]:
        return _layout(k, at, width, widths, _needs_parens(parent, i, k), level + 1)

    if isinstance(node, A.If):
        out: list[str] = []
        for word, i in (("if", 0), ("then", 1), ("else", 2)):
            k = node.children[i]
            lines = child(k, i, node, sub)
            if len(lines) == 1:
                out.append(f"{indent}{word} {lines[0].lstrip()}")
            else:
                out.append(f"{indent}{word}")
                out.extend(lines)
        return out
    if isinstance(node, A.Binary) and _BINARY_PREC[node.op] not in (CMP, POW):
        operands, ops = _chain(node)
        out = []
        first = operands[0]
        out.extend(_layout(first, indent, width, widths,
                           _prec(first) < _child_mins(node)[0], level + 1))
        min_right = _child_mins(node)[1]
        for op, k in zip(ops, operands[1:]):
            lines = _layout(k, sub, width, widths, _prec(k) < min_right, level + 1)
            out.append(f"{indent}{op} {lines[0].lstrip()}")
            out.extend(lines[1:])
        return out
    if isinstance(node, A.Binary):  # comparison or power: two operands, op between
        left = child(node.left, 0, node, indent)
        right = child(node.right, 1, node, sub)
        return [*left, f"{indent}{node.op} {right[0].lstrip()}", *right[1:]]
    assert isinstance(node, A.Unary)
    if node.op in ("not", "-"):
        (k,) = node.children
        lines = child(k, 0, node, indent)
        prefix = "not " if node.op == "not" else "-"
        if len(lines) > 1 and lines[0].strip() == "(":
            return [f"{indent}{prefix}(", *lines[1:]]
        return [f"{indent}{prefix}{lines[0].lstrip()}", *lines[1:]]
    (k,) = node.children
    return [f"{indent}{node.op}(", *child(k, 0, node, sub), f"{indent})"]


def format_expr(tree: A.Expr, width: int = WIDTH, indent: str = "") -> str:
    """One expression, broken across lines if it does not fit in ``width``."""
    return "\n".join(_layout(tree, indent, width, _Widths(tree), False, 0))


# --- declarations ------------------------------------------------------------------------

def _n(x: float) -> str:
    return repr(float(x))


def _point(p: A.Point) -> str:
    return f"{p.bone}.{p.where}"


def _part(p: A.Part) -> str:
    if isinstance(p, A.Bone):
        s = f"bone {p.name} ({_n(p.start[0])}, {_n(p.start[1])}) -> ({_n(p.end[0])}, {_n(p.end[1])})"
        for key in ("mass", "radius", "friction"):
            v = getattr(p, key)
            if v is not None:
                s += f" {key} {_n(v)}"
        return s
    if isinstance(p, A.Joint):
        s = f"joint {p.name} {_point(p.a)} {_point(p.b)}"
        if p.limit is not None:
            s += f" limit {_n(p.limit[0])} {_n(p.limit[1])}"
        return s
    if isinstance(p, A.Spring):
        s = f"spring {p.name} {_point(p.a)} {_point(p.b)}"
        if p.stiffness is not None:
            s += f" stiffness {_n(p.stiffness)}"
        if p.damping is not None:
            s += f" damping {_n(p.damping)}"
        if p.lengths is not None:
            s += " lengths " + " ".join(_n(v) for v in p.lengths)
        return s
    if isinstance(p, A.Claw):
        return f"claw {p.name} {_point(p.at)}"
    if isinstance(p, A.AngularSpring):
        s = f"angular {p.name} {p.joint}"
        if p.angles is not None:
            s += " angles " + " ".join(_n(v) for v in p.angles)
        if p.stiffness is not None:
            s += f" stiffness {_n(p.stiffness)}"
        if p.damping is not None:
            s += f" damping {_n(p.damping)}"
        return s
    if isinstance(p, A.Motor):
        s = f"motor {p.name} {p.joint}"
        if p.speed is not None:
            s += f" speed {_n(p.speed)}"
        if p.torque is not None:
            s += f" torque {_n(p.torque)}"
        return s
    if isinstance(p, A.Setting):
        key = "floor friction" if p.key == "floor_friction" else p.key
        return f"{key} {_n(p.value)}"
    raise TypeError(f"not a creature part: {p!r}")


def _with_comments(stmt: A._Stmt, lines: list[str], indent: str) -> list[str]:
    out = [indent + c for c in stmt.leading]
    out.extend(lines)
    if stmt.trailing:
        out[-1] += "  " + stmt.trailing
    return out


def _assign(a: A.Assign, width: int, indent: str = INDENT) -> list[str]:
    head = f"{indent}{a.target} = "
    widths = _Widths(a.expr)
    if len(head) + widths(a.expr) <= width:
        return [head + _flat(a.expr)]
    lines = _layout(a.expr, indent + INDENT, width, widths, False, 0)
    return [head.rstrip(), *lines]


def _header(decl: A.Decl) -> str:
    if isinstance(decl, A.Creature):
        return f"creature {decl.name} {{"
    kw = "controller" if isinstance(decl, A.Controller) else "sequence"
    every = f" every {_n(decl.every)}" if decl.every is not None else ""
    return f"{kw} {decl.name} for {decl.creature}{every} {{"


def _decl(decl: A.Decl, width: int) -> list[str]:
    head = _header(decl)
    if decl.header:
        head += "  " + decl.header
    lines = [c for c in decl.leading]
    lines.append(head)
    if isinstance(decl, A.Creature):
        for p in decl.body:
            lines.extend(_with_comments(p, [INDENT + _part(p)], INDENT))
    elif isinstance(decl, A.Controller):
        for a in decl.assigns:
            lines.extend(_with_comments(a, _assign(a, width), INDENT))
    else:
        cur = ""
        for code in decl.codes:
            word = decl.table.name(code)
            if cur and len(INDENT) + len(cur) + 1 + len(word) > width:
                lines.append(INDENT + cur)
                cur = word
            else:
                cur = f"{cur} {word}" if cur else word
        if cur:
            lines.append(INDENT + cur)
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
    if isinstance(node, A.Assign):
        return "\n".join(_assign(node, width, indent="")) + "\n"
    if isinstance(node, A.Expr):
        return format_expr(node, width)
    if isinstance(node, (A.Bone, A.Joint, A.Spring, A.Claw, A.AngularSpring, A.Motor,
                         A.Setting)):
        return _part(node)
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
            sub = [("node", k, (*path, i))]
            if _needs_parens(node, i, k):
                sub = [("text", "(", None), *sub, ("text", ")", None)]
            parts.append(sub)
        seq: list[tuple]
        if isinstance(node, A.If):
            seq = [("text", "if ", path), *parts[0], ("text", " then ", None), *parts[1],
                   ("text", " else ", None), *parts[2]]
        elif isinstance(node, A.Binary):
            seq = [*parts[0], ("text", f" {node.op} ", path), *parts[1]]
        elif node.op == "not":  # type: ignore[attr-defined]
            seq = [("text", "not ", path), *parts[0]]
        elif node.op == "-":  # type: ignore[attr-defined]
            seq = [("text", "-", path), *parts[0]]
        else:
            seq = [("text", node.op, path), ("text", "(", None), *parts[0],  # type: ignore[attr-defined]
                   ("text", ")", None)]
        stack.append(("close", path))
        stack.extend(reversed(seq))
        stack.append(("open", path))
    return "".join(out), spans, labels
