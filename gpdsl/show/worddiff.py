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
from collections.abc import Callable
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


def opcodes(old: tuple[int, ...], new: tuple[int, ...]) -> list[tuple[str, int, int, int, int]]:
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
        # nodes (explicit stack: below BREAK_DEPTH trees are only ever flat).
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

    def extra(self, prefix: list[Piece]) -> int:
        """How much wider a prefix joined to a child's first line is than the
        printer reckons (it measures the plain new text): marks and old labels."""
        return _width(prefix, self.markers) - sum(len(t) for t, s in prefix if s != "del")

    def gone_lines(self, q: A.Path, indent: str, extra: int = 0) -> list[Line]:
        """The old text of what left ``q``, on lines of its own: flat if it fits,
        else in the printer's layout of the old subtree."""
        out: list[Line] = []
        mark = (4 if self.markers else 0) + extra  # the first line may get a prefix
        for o, par in self.dels.get(q, ()):
            text = P._flat(o, par)
            if len(indent) + len(text) + mark <= self.width:
                out.append((indent, [(text, "del")]))
                continue
            for ln in P._layout(o, indent, self.width - mark, P._Widths(o), par, 0):
                body = ln.lstrip()
                out.append((ln[:len(ln) - len(body)], [(body, "del")]))
        return out

    def assign(self, target: str) -> list[Line]:
        head = f"{P.INDENT}{target} = "
        root = self.flat((), False, None)
        if self.fits(head, root):
            return [(P.INDENT, [(head.lstrip(), None), *root])]
        return [(P.INDENT, [(head.strip(), None)]),
                *self.layout((), P.INDENT * 2, False, 0, None)]

    def join(self, indent: str, prefix: list[Piece], lines: list[Line]) -> list[Line]:
        """``prefix`` put before the first line, as the printer's ``lstrip`` does."""
        return [(indent, [*prefix, *lines[0][1]]), *lines[1:]]

    def layout(self, q: A.Path, indent: str, parens: bool, level: int, inh: str | None,
               extra: int = 0, own_dels: bool = True) -> list[Line]:
        """Lines printing the subtree at ``q`` from ``indent``, as ``printer._layout``
        does; ``extra`` is what a prefix joined to the first line adds to it."""
        node = self.nodes[q]
        flat = self.flat(q, parens, inh, own_dels)
        if self.fits(indent, flat, extra):
            return [(indent, flat)]
        if own_dels and q in self.dels:  # the old text first, then the new subtree
            return [*self.gone_lines(q, indent, extra),
                    *self.layout(q, indent, parens, level, inh, 0, False)]
        if not node.children and q in self.updates:  # a relabelled leaf: old, then new
            cut = next(i for i, (_, s) in enumerate(flat) if s == "del") + 1
            return [(indent, flat[:cut]), (indent, flat[cut:])]
        if level >= P.BREAK_DEPTH or not node.children:
            return [(indent, flat)]
        s = self.eff(q, inh)
        kid_h = "move" if s == "move" else None
        sub = indent + P.INDENT
        if parens:
            inner = self.layout(q, sub, False, level + 1, inh, 0, False)
            return [(indent, [("(", s)]), *inner, (indent, [(")", s)])]

        def child(i: int, at: str, prefix: list[Piece], more: int = 0) -> list[Line]:
            k = self.nodes[(*q, i)]
            return self.layout((*q, i), at, P._needs_parens(node, i, k), level + 1, kid_h,
                               self.extra(prefix) + more)

        if isinstance(node, A.If):
            out: list[Line] = []
            for word, i in (("if", 0), ("then", 1), ("else", 2)):
                prefix = [(f"{word} ", s)]
                lines = child(i, sub, prefix, extra if i == 0 else 0)
                if len(lines) == 1:
                    out.extend(self.join(indent, prefix, lines))
                else:
                    out.append((indent, [(word, s)]))
                    out.extend(lines)
            return out
        if isinstance(node, A.Binary) and P._BINARY_PREC[node.op] not in (P.CMP, P.POW):
            return self.chain(q, indent, level, inh, extra)
        if isinstance(node, A.Binary):  # comparison or power: two operands, op between
            prefix = [*self.label(q, node.op, s), (" ", s)]
            left = child(0, indent, [], extra)
            right = child(1, sub, prefix)
            return [*left, *self.join(indent, prefix, right)]
        assert isinstance(node, A.Unary)
        if node.op in _PREFIX:  # the printer keeps the operand at the same indent
            prefix = self.label(q, _PREFIX[node.op], s)
            return self.join(indent, prefix, child(0, indent, prefix, extra))
        return [(indent, [*self.label(q, node.op, s), ("(", s)]),
                *child(0, sub, []), (indent, [(")", s)])]

    def chain(self, q: A.Path, indent: str, level: int, inh: str | None, extra: int
              ) -> list[Line]:
        """A chain of one precedence (``a + b - c``), one operand a line; each
        operator belongs to its own node of the left spine."""
        top = self.nodes[q]
        assert isinstance(top, A.Binary)
        prec = P._BINARY_PREC[top.op]
        spine = [(q, self.eff(q, inh))]
        while True:
            p, s = spine[-1]
            left = self.nodes[(*p, 0)]
            if not (isinstance(left, A.Binary) and P._BINARY_PREC[left.op] == prec):
                break
            spine.append(((*p, 0), self.eff((*p, 0), "move" if s == "move" else None)))
        out: list[Line] = []
        for p, _ in spine[1:]:  # what left the inner spine nodes, before the chain
            out.extend(self.gone_lines(p, indent, 0 if out else extra))
        mins = P._child_mins(top)
        deepest, s_deep = spine[-1]
        first = (*deepest, 0)
        out.extend(self.layout(first, indent, P._prec(self.nodes[first]) < mins[0], level + 1,
                               "move" if s_deep == "move" else None, 0 if out else extra))
        sub = indent + P.INDENT
        for p, s in reversed(spine):
            node = self.nodes[p]
            assert isinstance(node, A.Binary)
            prefix = [*self.label(p, node.op, s), (" ", s)]
            k = (*p, 1)
            lines = self.layout(k, sub, P._prec(self.nodes[k]) < mins[1], level + 1,
                                "move" if s == "move" else None, self.extra(prefix))
            out.extend(self.join(indent, prefix, lines))
        return out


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
