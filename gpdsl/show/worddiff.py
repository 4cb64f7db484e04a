"""The word diff of `gpdsl diff`: a changed component printed once, marked in place.

Like ``git diff --word-diff``, but on trees: the *new* tree in the canonical
printer's layout (:mod:`gpdsl.syntax.printer`, the line breaking of ``gpdsl
fmt``), its inserted nodes marked ``{+...+}``, its moved subtrees ``[~...~]``,
an updated label as ``[-old-]{+new+}``, and the old text of a deleted or
replaced subtree as ``[-...-]`` just before what took its place; ANSI colour
instead of the markers on a terminal.

:class:`TreeWords` mirrors ``printer._layout`` choice for choice, measuring
styled pieces instead of flat widths: with nothing marked its lines are the
printer's exactly; a mark's markers (and an old label's text) count towards the
width, so marked lines break sooner and stay within the width wherever the
printer's lines do (an unbreakable leaf excepted). Old text that does not fit
beside the new goes on lines of its own before it, laid out by the printer too;
so does the old label of a relabelled leaf. Sequences are aligned op-code by op-code (difflib) and wrapped as
the printer wraps them.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Sequence
from typing import Any

from gpdsl.show.treediff import Action
from gpdsl.syntax import ast as A
from gpdsl.syntax import printer as P

__all__ = ["TreeWords", "sequence_lines", "show", "terminal", "opcodes", "Piece", "Line"]

_STYLE = {  # ANSI: deleted red and struck through, inserted green, moved blue
    "del": "\x1b[31;9m", "ins": "\x1b[1;32m", "move": "\x1b[1;34m",
}
_MARK = {"del": ("[-", "-]"), "ins": ("{+", "+}"), "move": ("[~", "~]")}
_RESET = "\x1b[0m"


def terminal(color: bool) -> Callable[[str, str | None], str]:
    def wrap(chunk: str, s: str | None) -> str:
        if s is None:
            return chunk
        if color:
            return f"{_STYLE[s]}{chunk}{_RESET}"
        open_, close = _MARK[s]
        return f"{open_}{chunk}{close}"

    return wrap


def opcodes(old: tuple[int, ...], new: tuple[int, ...]
            ) -> Sequence[tuple[str, int, int, int, int]]:
    return difflib.SequenceMatcher(a=list(old), b=list(new), autojunk=False).get_opcodes()


#: The unary operators printed as a prefix, not called like a function.
_PREFIX = {"not": "not ", "-": "-"}

Piece = tuple[str, "str | None"]  # text and its style (None: unchanged)
Line = tuple[str, list[Piece]]  # indentation and pieces


def _runs(pieces: list[Piece]) -> list[Piece]:
    """Adjacent pieces of one style merged (one marker pair, one colour each)."""
    out: list[tuple[list[str], str | None]] = []
    for text, s in pieces:
        if not text:
            continue
        if out and out[-1][1] == s:
            out[-1][0].append(text)
        else:
            out.append(([text], s))
    return [("".join(t), s) for t, s in out]


def _width(pieces: list[Piece], markers: bool) -> int:
    runs = _runs(pieces)
    return sum(len(t) for t, _ in runs) + (4 * sum(1 for _, s in runs if s) if markers else 0)


def show(line: Line, color: bool) -> str:
    wrap = terminal(color)
    return line[0] + "".join(wrap(t, s) for t, s in _runs(line[1]))


class TreeWords:
    """One tree component laid out as the printer lays out the new tree, with the
    diff's marks and the old text of what left. It mirrors ``printer._layout``
    (same choices, same order), measuring pieces instead of flat widths; with
    nothing marked its lines are exactly the printer's."""

    def __init__(self, old: A.Expr, new: A.Expr, actions: list[Action],
                 mapping: dict[A.Path, A.Path], markers: bool, width: int = P.WIDTH) -> None:
        self.markers, self.width = markers, width
        self.nodes = dict(A.walk(new))
        kept = set(mapping.values())
        self.status: dict[A.Path, str] = {q: "ins" for q in self.nodes if q not in kept}
        self.updates: dict[A.Path, str] = {}
        self.dels: dict[A.Path, list[tuple[A.Expr, bool]]] = {}
        for a in actions:
            if a.kind == "move":
                assert a.new_path is not None
                self.status[a.new_path] = "move"
            elif a.kind == "update":
                assert a.new_path is not None and a.old is not None
                self.updates[a.new_path] = a.old
            elif a.kind in ("delete", "replace"):
                assert a.old_path is not None
                if a.kind == "replace":
                    assert a.new_path is not None
                    at = a.new_path
                elif a.old_path:  # a fixed-arity slot of a matched parent: same slot
                    at = (*mapping[a.old_path[:-1]], a.old_path[-1])
                else:
                    at = ()
                gone = A.get(old, a.old_path)
                parent = self.nodes[at[:-1]] if at else None
                parens = parent is not None and P._needs_parens(parent, at[-1], gone)
                self.dels.setdefault(at, []).append((gone, parens))
        self._measure()

    # -- flat text, as pieces -------------------------------------------------------
    def eff(self, q: A.Path, inh: str | None) -> str | None:
        """A node's style: its own, or carried along inside a moved subtree."""
        return self.status.get(q, inh)

    def label(self, q: A.Path, text: str, s: str | None) -> list[Piece]:
        """The node's own token (operator, function name, leaf), an update shown as
        ``[-old-]{+new+}`` around the printer's spacing."""
        if q not in self.updates:
            return [(text, s)]
        core = text.strip()
        lead, trail = text[:len(text) - len(text.lstrip())], text[len(text.rstrip()):]
        return [(lead, s), (self.updates[q], "del"), (core, "ins"), (trail, s)]

    def gone(self, q: A.Path) -> list[Piece]:
        return [(P._flat(o, par), "del") for o, par in self.dels.get(q, ())]

    def flat(self, q: A.Path, parens: bool, inh: str | None, own_dels: bool = True
             ) -> list[Piece]:
        out: list[Piece] = [] if not own_dels else self.gone(q)
        # Items: (text, style) pieces, or (path, parens, inherited style, None)
        # nodes (an explicit stack: trees may be 10,000 levels deep).
        stack: list[Any] = [(q, parens, inh, None)]
        first = True
        while stack:
            item = stack.pop()
            if len(item) == 2:
                out.append(item)
                continue
            p, par, h, _ = item
            if not first:
                out.extend(self.gone(p))
            first = False
            node = self.nodes[p]
            s = self.eff(p, h)
            kid_h = "move" if s == "move" else None
            seq: list[Any] = []
            if par:
                seq.append(("(", s))
            kids = [((*p, i), P._needs_parens(node, i, k), kid_h, None)
                    for i, k in enumerate(node.children)]
            if not kids:
                seq.extend(self.label(p, P._leaf(node), s))
            elif isinstance(node, A.If):
                seq += [("if ", s), kids[0], (" then ", s), kids[1], (" else ", s), kids[2]]
            elif isinstance(node, A.Binary):
                seq += [kids[0], *self.label(p, f" {node.op} ", s), kids[1]]
            elif isinstance(node, A.Unary) and node.op in _PREFIX:
                seq += [*self.label(p, _PREFIX[node.op], s), kids[0]]
            else:
                assert isinstance(node, A.Unary)
                seq += [*self.label(p, node.op, s), ("(", s), kids[0], (")", s)]
            if par:
                seq.append((")", s))
            stack.extend(reversed(seq))
        return out

    # -- layout ---------------------------------------------------------------------
    def fits(self, indent: str, pieces: list[Piece], extra: int = 0) -> bool:
        return len(indent) + _width(pieces, self.markers) + extra <= self.width

    def _measure(self) -> None:
        """Styles and flat widths of every node, once, bottom-up: ``own[q]`` is the
        width of the node's own text (operator, keywords, leaf) and its children;
        ``kid[q]`` adds what it carries as a child (its parentheses, the old text
        of what left it). With marks, a sum of separately measured pieces is an
        upper bound of their width together (adjacent runs of one style share
        markers); with none it is exact, so the choices are the printer's."""
        def w(pieces: list[Piece]) -> int:
            return _width(pieces, self.markers)

        self.style: dict[A.Path, str | None] = {}
        order = list(self.nodes)  # pre-order: parents before children
        for q in order:
            parent = self.style.get(q[:-1]) if q else None
            self.style[q] = self.eff(q, "move" if parent == "move" else None)
        self.own: dict[A.Path, int] = {}
        self.kid: dict[A.Path, int] = {}
        # Whether a subtree shows any mark (a style, or old text that left it):
        # only then may its head need room for markers.
        self.marked: dict[A.Path, bool] = {}
        for q in reversed(order):  # children before parents
            node, s = self.nodes[q], self.style[q]
            kids = [(*q, i) for i in range(len(node.children))]
            self.marked[q] = (s is not None or q in self.dels
                              or any(self.marked[k] for k in kids))
            if not kids:
                own = w(self.label(q, P._leaf(node), s))
            elif isinstance(node, A.If):
                own = w([("if ", s)]) + w([(" then ", s)]) + w([(" else ", s)])
            elif isinstance(node, A.Binary):
                own = w(self.label(q, f" {node.op} ", s))
            elif isinstance(node, A.Unary) and node.op in _PREFIX:
                own = w(self.label(q, _PREFIX[node.op], s))
            else:
                assert isinstance(node, A.Unary)  # a function call: the last kind left
                own = w(self.label(q, node.op, s)) + w([("(", s)]) + w([(")", s)])
            self.own[q] = own + sum(self.kid[k] for k in kids)
            if q:
                par = P._needs_parens(self.nodes[q[:-1]], q[-1], node)
                self.kid[q] = self.wide(q, par, True)
        self.heads = P._Widths(self.nodes[()])

    def wide(self, q: A.Path, parens: bool, own_dels: bool) -> int:
        """The flat width of the subtree at ``q`` (see :meth:`_measure`)."""
        s = self.style[q]
        w = self.own[q]
        if parens:
            w += _width([("(", s)], self.markers) + _width([(")", s)], self.markers)
        if own_dels:
            w += sum(_width([p], self.markers) for p in self.gone(q))
        return w

    def gone_lines(self, q: A.Path, indent: str, extra: int = 0) -> list[Line]:
        """The old text of what left ``q``, on lines of its own: flat if it fits,
        else in the printer's layout of the old subtree; the first line starts
        ``extra`` columns in (after a prefix the caller joins to it)."""
        out: list[Line] = []
        mark = 4 if self.markers else 0
        for o, par in self.dels.get(q, ()):
            text = P._flat(o, par)
            col = len(indent) + (0 if out else extra)
            if col + len(text) + mark <= self.width:
                out.append((indent, [(text, "del")]))
                continue
            for ln in P._layout(o, indent, self.width - mark, P._Widths(o), par,
                                col=col):
                body = ln.lstrip()
                out.append((ln[:len(ln) - len(body)], [(body, "del")]))
        return out

    def assign(self, target: str) -> list[Line]:
        head = f"{P.INDENT}{target} = "
        root = self.flat((), False, None)
        if self.fits(head, root):
            return [(P.INDENT, [(head.lstrip(), None), *root])]
        return [(P.INDENT, [(head.strip(), None)]), *self.layout((), P.INDENT * 2)]

    def layout(self, q: A.Path, indent: str, parens: bool = False) -> list[Line]:
        """Lines printing the subtree at ``q`` from ``indent``, choice for choice as
        ``printer._layout`` makes them (the same explicit stack of items: pieces
        to append to the current line, a new line at an indent, a node to lay out
        at the current column), measuring marked pieces instead of plain text."""
        cap = P.max_indent(self.width)
        step = len(P.INDENT)
        lines: list[Line] = []
        cur_indent = indent
        cur: list[Piece] = []  # the current line
        # Items: ("text", pieces) | ("nl", indent) | ("lines", lines: the first
        # joined to the current line) | ("node", path, indent, parens, own_dels)
        stack: list[tuple[Any, ...]] = [("node", q, len(indent), parens, True)]

        def col() -> int:
            return len(cur_indent) + _width(cur, self.markers)

        while stack:
            item = stack.pop()
            tag = item[0]
            if tag == "text":
                cur.extend(item[1])
                continue
            if tag == "nl":
                lines.append((cur_indent, cur))
                cur_indent, cur = " " * item[1], []
                continue
            if tag == "lines":
                first, *rest = item[1]
                cur.extend(first[1])
                for ln in rest:
                    lines.append((cur_indent, cur))
                    cur_indent, cur = ln[0], list(ln[1])
                continue
            _, p, ind, par, own = item
            node = self.nodes[p]
            s = self.style[p]
            at = col()
            if at + self.wide(p, par, own) <= self.width:
                cur.extend(self._flat_at(p, par, own))
                continue
            if own and p in self.dels:  # the old text first, then the new subtree
                gone = self.gone_lines(p, " " * ind, at - ind)
                stack += [("node", p, ind, par, False), ("nl", ind), ("lines", gone)]
                continue
            if not node.children and p in self.updates:  # a relabelled leaf: old, then new
                flat = self._flat_at(p, par, own)
                cut = next(i for i, (_, st) in enumerate(flat) if st == "del") + 1
                stack += [("text", flat[cut:]), ("nl", ind), ("text", flat[:cut])]
                continue
            if not node.children and not par:
                cur.extend(self._flat_at(p, par, own))
                continue
            sub = ind + step if ind + step <= cap else ind
            seq: list[tuple[Any, ...]]
            if par:
                seq = [("text", [("(", s)]), ("nl", sub), ("node", p, sub, False, False),
                       ("nl", ind), ("text", [(")", s)])]
            elif isinstance(node, A.If):
                seq = []
                for word, i in (("if", 0), ("then", 1), ("else", 2)):
                    k = (*p, i)
                    pk = P._needs_parens(node, i, self.nodes[k])
                    start = at if i == 0 else ind
                    if i:
                        seq.append(("nl", ind))
                    prefix = [(f"{word} ", s)]
                    if start + _width(prefix, self.markers) + self.kid[k] <= self.width:
                        seq += [("text", prefix), ("node", k, sub, pk, True)]
                    else:
                        seq += [("text", [(word, s)]), ("nl", sub), ("node", k, sub, pk, True)]
            elif isinstance(node, A.Binary) and P._BINARY_PREC[node.op] not in (P.CMP, P.POW):
                seq = self.chain(p, ind, sub, at)
            elif isinstance(node, A.Binary):  # comparison or power: two operands, op between
                left, right = (*p, 0), (*p, 1)
                seq = [("node", left, ind, P._needs_parens(node, 0, self.nodes[left]), True),
                       ("nl", ind), ("text", [*self.label(p, node.op, s), (" ", s)]),
                       ("node", right, sub, P._needs_parens(node, 1, self.nodes[right]), True)]
            else:
                assert isinstance(node, A.Unary)
                k = (*p, 0)
                pk = P._needs_parens(node, 0, self.nodes[k])
                if node.op not in _PREFIX:  # a function call
                    seq = [("text", [*self.label(p, node.op, s), ("(", s)]), ("nl", sub),
                           ("node", k, sub, False, True), ("nl", ind), ("text", [(")", s)])]
                else:
                    prefix = self.label(p, _PREFIX[node.op], s)
                    head = self.heads.head(self.nodes[k]) + (
                        4 if self.markers and self.marked[k] else 0)
                    if pk or at + _width(prefix, self.markers) + head <= self.width:
                        seq = [("text", prefix), ("node", k, ind, pk, True)]
                    else:  # the operand's first line would not fit: open a parenthesis
                        seq = [("text", [*prefix, ("(", s)]), ("nl", sub),
                               ("node", k, sub, False, True), ("nl", ind),
                               ("text", [(")", s)])]
            stack.extend(reversed(seq))
        lines.append((cur_indent, cur))
        return lines

    def _flat_at(self, q: A.Path, parens: bool, own_dels: bool) -> list[Piece]:
        inh = "move" if q and self.style[q[:-1]] == "move" else None
        return self.flat(q, parens, inh, own_dels)

    def chain(self, q: A.Path, ind: int, sub: int, at: int) -> list[tuple[Any, ...]]:
        """A chain of one precedence (``a + b - c``), one operand a line; each
        operator belongs to its own node of the left spine, and what left an inner
        spine node goes on lines of its own before the chain."""
        top = self.nodes[q]
        assert isinstance(top, A.Binary)
        prec = P._BINARY_PREC[top.op]
        spine = [q]
        while True:
            left = self.nodes[(*spine[-1], 0)]
            if not (isinstance(left, A.Binary) and P._BINARY_PREC[left.op] == prec):
                break
            spine.append((*spine[-1], 0))
        seq: list[tuple[Any, ...]] = []
        for p in spine[1:]:
            if p in self.dels:
                extra = 0 if seq else at - ind  # the first joins the current line
                seq += [("lines", self.gone_lines(p, " " * ind, extra)), ("nl", ind)]
        mins = P._child_mins(top)
        first = (*spine[-1], 0)
        seq.append(("node", first, ind, P._prec(self.nodes[first]) < mins[0], True))
        for p in reversed(spine):
            node = self.nodes[p]
            assert isinstance(node, A.Binary)
            k = (*p, 1)
            seq += [("nl", ind), ("text", [*self.label(p, node.op, self.style[p]),
                                           (" ", self.style[p])]),
                    ("node", k, sub, P._prec(self.nodes[k]) < mins[1], True)]
        return seq


def sequence_lines(table: A.OpTable, old: tuple[int, ...], new: tuple[int, ...],
                   markers: bool, width: int = P.WIDTH) -> list[Line]:
    """The new sequence with the old op-codes that left it, word by word, wrapped
    as the printer wraps a sequence (the separator takes its neighbours' style,
    so a run of changed words is marked once)."""
    name = table.name
    words: list[Piece] = []
    for tag, i1, i2, j1, j2 in opcodes(old, new):
        if tag == "equal":
            words += [(name(x), None) for x in new[j1:j2]]
        else:
            words += [(name(x), "del") for x in old[i1:i2]]
            words += [(name(x), "ins") for x in new[j1:j2]]
    lines: list[Line] = []
    cur: list[Piece] = []
    for w in words:
        sep = [(" ", w[1] if cur and cur[-1][1] == w[1] else None)] if cur else []
        if cur and len(P.INDENT) + _width([*cur, *sep, w], markers) > width:
            lines.append((P.INDENT, cur))
            cur, sep = [], []
        cur += [*sep, w]
    if cur:
        lines.append((P.INDENT, cur))
    return lines or [(P.INDENT, [("(empty)", None)])]
