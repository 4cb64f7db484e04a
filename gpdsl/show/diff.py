"""`gpdsl diff`: structural differences between two controllers of one creature.

Tree controllers are compared per component with :mod:`gpdsl.show.treediff`
(GumTree-style matching, edit scripts addressed by AST path, moves included).
Like is compared with like: the CLI simplifies both sides first
(:func:`gpdsl.compiler.simplify.simplify`, as ``best.gp`` is stored), so a run's
best equals the raw individual it came from; ``--as-written`` compares the
trees as they are. Sequences are never rewritten.

:func:`render` shows each changed component once, the way ``git diff
--word-diff`` shows a line: the new tree in the canonical printer's layout (the
line breaking of ``gpdsl fmt``, :mod:`gpdsl.syntax.printer`) with what was
inserted marked ``{+new+}``, what moved ``[~moved~]``, and the old text of what
was deleted or replaced, ``[-old-]``, at the place it left; colour instead of
markers on a terminal. The layout counts the markers, so lines stay within the
printer's width wherever the canonical form does. Sequences are aligned op-code
by op-code and shown as command names, wrapped as the printer wraps them. Long
unchanged stretches of a component fold to ``... N unchanged lines``, keeping
:data:`CONTEXT` lines around each change, as a diff keeps context around its
hunks. The edit script itself is shown only by :func:`render_script` and ``to_json``;
:func:`render_stat` counts it.

:func:`tree_marks`, :func:`sequence_marks` and :func:`paint` mark the two sides
separately, for the side-by-side view of the HTML report.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from gpdsl.show.runspec import ShowError
from gpdsl.show.treediff import Action, diff_and_match
from gpdsl.show.worddiff import Line, TreeWords, opcodes, sequence_lines, show
from gpdsl.syntax import ast as A
from gpdsl.syntax.printer import flat_spans

__all__ = ["ControllerDiff", "ComponentDiff", "diff_controllers", "render", "render_script",
           "render_stat", "render_identical", "paint", "tree_marks", "sequence_marks"]


@dataclass
class ComponentDiff:
    """The edits of one component's tree (or of a whole sequence)."""

    name: str
    actions: list[Action]
    old: Any = None  # the old tree / codes
    new: Any = None
    mapping: dict[A.Path, A.Path] | None = None  # trees: matched old path -> new path

    @property
    def distance(self) -> int:
        """Nodes touched by the edit script (a move counts once)."""
        return sum(1 if a.kind in ("move", "update") else a.nodes for a in self.actions)

    def counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for a in self.actions:
            out[a.kind] = out.get(a.kind, 0) + 1
        return out


@dataclass
class ControllerDiff:
    kind: str  # "tree" | "sequence"
    old_name: str
    new_name: str
    creature: str
    components: list[ComponentDiff] = field(default_factory=list)
    header: list[str] = field(default_factory=list)  # e.g. a changed control period
    table: A.OpTable | None = None
    old_label: str = ""  # the specs as the user typed them (default: the names)
    new_label: str = ""
    simplified: bool = False
    written_identical: bool | None = None  # when simplified: are the raw trees equal?

    @property
    def identical(self) -> bool:
        return not self.header and not any(c.actions for c in self.components)

    @property
    def unchanged(self) -> list[str]:
        return [c.name for c in self.components if not c.actions]

    @property
    def comparison(self) -> str:
        """What was compared, in words, for the header and for ``identical``."""
        if self.kind == "sequence":
            return f"sequences for {self.creature}, op-code by op-code"
        how = "both simplified" if self.simplified else "as written"
        return f"tree controllers for {self.creature}, {how}"

    def to_json(self) -> dict[str, Any]:
        return {
            "kind": self.kind, "old": self.old_name, "new": self.new_name,
            "old_spec": self.old_label, "new_spec": self.new_label,
            "creature": self.creature, "simplified": self.simplified,
            "identical": self.identical, "header": self.header, "unchanged": self.unchanged,
            "components": {
                c.name: {"distance": c.distance, "counts": c.counts(),
                         "actions": [a.to_json() for a in c.actions]}
                for c in self.components if c.actions
            },
        }


def _every(x: float | None) -> str:
    return "every physics step" if x is None else f"every {x!r} s"


def _what(decl: A.Controller | A.Sequence) -> str:
    return "a sequence" if isinstance(decl, A.Sequence) else "a tree controller"


def simplified(decl: A.Controller | A.Sequence) -> A.Controller | A.Sequence:
    """A tree controller with every tree and let simplified (as ``best.gp`` stores
    it and ``gpdsl diff`` compares it by default); a sequence as it is."""
    if isinstance(decl, A.Sequence):
        return decl
    from gpdsl.compiler.simplify import simplify_controller

    return simplify_controller(decl)


def _trees(ctl: A.Controller, keep: set[tuple[str, A.Type]]
           ) -> tuple[dict[str, A.Expr], dict[str, A.Expr]]:
    """``(lets, trees)`` of ``ctl`` by name, with every let not in ``keep`` (the
    lets both sides have, by name and type) inlined where it is used: those are
    compared as lets, the rest as part of the trees that use them."""
    env: dict[str, A.Expr] = {}
    lets: dict[str, A.Expr] = {}
    for lt in ctl.lets:
        body = A.substitute(lt.expr, env)
        if (lt.name, lt.expr.type) in keep:
            lets[lt.name] = body
        else:
            env[lt.name] = body
    return lets, {a.target: A.substitute(a.expr, env) for a in ctl.assigns}


def diff_controllers(old: A.Controller | A.Sequence, new: A.Controller | A.Sequence, *,
                     simplify: bool = False, labels: tuple[str, str] | None = None,
                     ) -> ControllerDiff:
    """Diff two controllers of one creature; ``simplify`` rewrites both trees first.
    ``labels`` are the specs as typed (default: the names), used in the header and
    in the errors, a ShowError located at the second, when the two cannot be
    compared."""
    la, lb = labels or (old.name, new.name)
    where = lb
    if type(old) is not type(new):
        raise ShowError(f"cannot compare {la} ({_what(old)}) with {lb} ({_what(new)})", where)
    if old.creature != new.creature:
        raise ShowError(f"cannot compare {la} ({_what(old)} for {old.creature}) with {lb} "
                        f"({_what(new)} for {new.creature}): a diff needs two controllers "
                        f"of one creature", where)
    kind = "tree" if isinstance(old, A.Controller) else "sequence"
    out = ControllerDiff(kind, old.name, new.name, old.creature, old_label=la, new_label=lb)
    if old.every != new.every and not (
        old.every is not None and new.every is not None and math.isclose(old.every, new.every)
    ):
        out.header.append(f"control period: {_every(old.every)} -> {_every(new.every)}")
    if isinstance(old, A.Sequence):
        assert isinstance(new, A.Sequence)
        if old.table != new.table:
            raise ShowError(f"cannot compare {la} with {lb}: the sequences use different "
                            f"op-code tables", where)
        out.table = old.table
        out.components.append(ComponentDiff(old.name, _sequence_actions(old, new),
                                            old.codes, new.codes))
        return out
    assert isinstance(new, A.Controller)
    old_trees = {a.target: a.expr for a in old.assigns}
    new_trees = {a.target: a.expr for a in new.assigns}
    written_identical = old_trees == new_trees and old.lets == new.lets
    if set(old_trees) != set(new_trees):
        only = [f"only {lab}: {', '.join(sorted(set(x) - set(y)))}"
                for lab, x, y in ((la, old_trees, new_trees), (lb, new_trees, old_trees))
                if set(x) - set(y)]
        raise ShowError(f"cannot compare {la} with {lb}: they drive different components "
                        f"({'; '.join(only)})", where)
    if simplify:
        out.simplified = True
        out.written_identical = written_identical
        old, new = simplified(old), simplified(new)
        assert isinstance(old, A.Controller) and isinstance(new, A.Controller)
    shared = {(lt.name, lt.expr.type) for lt in old.lets} & {
        (lt.name, lt.expr.type) for lt in new.lets}
    (old_lets, old_trees), (new_lets, new_trees) = _trees(old, shared), _trees(new, shared)
    for name in old_lets:  # lets first, in the old order, as the printer puts them
        t1, t2 = old_lets[name], new_lets[name]
        actions, mapping = diff_and_match(t1, t2)
        out.components.append(ComponentDiff(f"let {name}", actions, t1, t2, mapping))
    for a in old.assigns:
        t1, t2 = old_trees[a.target], new_trees[a.target]
        actions, mapping = diff_and_match(t1, t2)
        out.components.append(ComponentDiff(a.target, actions, t1, t2, mapping))
    return out


def _sequence_actions(old: A.Sequence, new: A.Sequence) -> list[Action]:
    names = old.table.name
    out = []
    for tag, i1, i2, j1, j2 in opcodes(old.codes, new.codes):
        if tag == "equal":
            continue
        out.append(Action(
            tag, (i1,) if tag != "insert" else None, (j1,) if tag != "delete" else None,
            " ".join(names(c) for c in old.codes[i1:i2]) or None,
            " ".join(names(c) for c in new.codes[j1:j2]) or None,
            max(i2 - i1, j2 - j1),
        ))
    return out


# --- marks on each side (the HTML report) ------------------------------------------

def paint(text: str, marks: list[tuple[int, int, str]],
          wrap: Callable[[str, str | None], str]) -> str:
    """``text`` cut into runs of one style, each passed through ``wrap(chunk,
    style)``. Marks are (start, end, style); where they overlap the innermost
    (shortest) wins, so an update inside a moved subtree shows as an update."""
    style: list[str | None] = [None] * len(text)
    for start, end, mark in sorted(marks, key=lambda m: -(m[1] - m[0])):
        for k in range(start, end):
            style[k] = mark
    out: list[str] = []
    k = 0
    while k < len(text):
        s = style[k]
        j = k
        while j < len(text) and style[j] == s:
            j += 1
        out.append(wrap(text[k:j], s))
        k = j
    return "".join(out)


def tree_marks(tree: A.Expr, actions: list[Action], side: str
               ) -> tuple[str, list[tuple[int, int, str]]]:
    """The flat text of one side of a tree diff and the spans to highlight."""
    text, spans, labels = flat_spans(tree)
    marks: list[tuple[int, int, str]] = []
    changed = "del" if side == "old" else "ins"
    for a in actions:
        path = a.old_path if side == "old" else a.new_path
        if path is None:
            continue
        if a.kind in ("delete", "insert", "replace"):
            marks.append((*spans[path], changed))
        elif a.kind == "move":
            marks.append((*spans[path], "move"))
        elif a.kind == "update":
            marks.append((*labels[path], changed))
    return text, marks


def sequence_marks(table: A.OpTable, old: tuple[int, ...], new: tuple[int, ...]):
    """Both sides of a sequence diff as command names, with the op-codes that the
    alignment did not keep marked."""

    def layout(codes: tuple[int, ...], touched: set[int], style: str):
        text, marks, pos = [], [], 0
        for k, code in enumerate(codes):
            w = table.name(code)
            if k:
                text.append(" ")
                pos += 1
            if k in touched:
                marks.append((pos, pos + len(w), style))
            text.append(w)
            pos += len(w)
        return "".join(text) or "(empty)", marks

    t_old: set[int] = set()
    t_new: set[int] = set()
    for tag, i1, i2, j1, j2 in opcodes(old, new):
        if tag != "equal":
            t_old.update(range(i1, i2))
            t_new.update(range(j1, j2))
    old_text, old_marks = layout(old, t_old, "del")
    new_text, new_marks = layout(new, t_new, "ins")
    return old_text, old_marks, new_text, new_marks


def _head(d: ControllerDiff, color: bool) -> list[str]:
    b, r = ("\x1b[1m", "\x1b[0m") if color else ("", "")

    def side(label: str, name: str) -> str:  # RUN@3 (g0003i0001); p.gp:one as it is
        return label if label == name or label.endswith(f":{name}") else f"{label} ({name})"

    return [f"{b}--- {side(d.old_label or d.old_name, d.old_name)}{r}",
            f"{b}+++ {side(d.new_label or d.new_name, d.new_name)}{r}",
            f"comparing {d.comparison}", *d.header]


def _unchanged(d: ControllerDiff) -> list[str]:
    names = d.unchanged
    if d.kind != "tree" or not names:
        return []
    return [f"{len(names)} component{'s' if len(names) != 1 else ''} unchanged: "
            f"{', '.join(names)}"]


#: Unchanged lines shown around a change; longer unchanged stretches are folded.
CONTEXT = 3


def _fold(lines: list[Line], keep_first: bool) -> list[Line]:
    """Long unchanged stretches of a component folded into one ``... N unchanged
    lines`` line at their indentation, as a diff keeps only context around its
    hunks: an evolved tree of a thousand lines changed in one leaf is one screen."""
    keep = {0} if keep_first else set()  # a tree's `name =` line says what this is
    for i, (_, pieces) in enumerate(lines):
        if any(s for _, s in pieces):
            keep.update(range(i - CONTEXT, i + CONTEXT + 1))
    out: list[Line] = []
    i = 0
    while i < len(lines):
        j = i
        while j < len(lines) and j not in keep:
            j += 1
        if j - i > 1:
            out.append((lines[i][0], [(f"... {j - i} unchanged lines", None)]))
        elif j > i:  # folding one line would not make the diff shorter
            out.append(lines[i])
        if j < len(lines):
            out.append(lines[j])
        i = j + 1
    return out


def render(d: ControllerDiff, *, color: bool = False) -> str:
    """The word diff: a header naming both sides and what was compared, then each
    changed component once, marked in place; empty when they are identical."""
    if d.identical:
        return ""
    lines = _head(d, color)
    for c in d.components:
        if not c.actions:
            continue
        if d.kind == "tree":
            assert c.mapping is not None
            body = TreeWords(c.old, c.new, c.actions, c.mapping, markers=not color
                             ).assign(c.name)
        else:
            assert d.table is not None
            body = sequence_lines(d.table, c.old, c.new, markers=not color)
        lines.extend(show(ln, color) for ln in _fold(body, d.kind == "tree"))
    lines.extend(_unchanged(d))
    return "\n".join(lines) + "\n"


def render_identical(d: ControllerDiff) -> str:
    """The one line for a terminal when there is no difference."""
    note = ""
    if d.simplified and d.written_identical is False:
        note = "; as written they differ, see --as-written"
    return f"identical ({d.comparison}{note})\n"


def _describe(a: Action) -> str:
    def p(path: A.Path | None) -> str:
        return "(" + ", ".join(map(str, path)) + ")" if path is not None else "-"

    if a.kind == "update":
        return f"update {p(a.old_path)}: {a.old} -> {a.new}"
    if a.kind == "move":
        return f"move {p(a.old_path)} -> {p(a.new_path)}: {a.old}"
    if a.kind == "delete":
        return f"delete {p(a.old_path)}: {a.old}"
    if a.kind == "insert":
        return f"insert {p(a.new_path)}: {a.new}"
    return f"replace {p(a.old_path)}: {a.old} -> {a.new}"


def render_script(d: ControllerDiff) -> str:
    """The edit script, addressed by AST path (op-code index for sequences)."""
    if d.identical:
        return ""
    lines = _head(d, False)
    for c in d.components:
        if c.actions:
            counts = ", ".join(f"{n} {k}" for k, n in sorted(c.counts().items()))
            lines.append(f"{c.name}: {counts}")
            lines.extend("    " + _describe(a) for a in c.actions)
    lines.extend(_unchanged(d))
    return "\n".join(lines) + "\n"


def render_stat(d: ControllerDiff) -> str:
    """Edit counts and tree edit distance (nodes touched) per component."""
    if d.identical:
        return ""
    lines = _head(d, False)
    changed = [c for c in d.components if c.actions]
    # A sequence is one list of op-codes, not a component's tree: its row says
    # so, and its distance counts op-codes where a tree's counts nodes.
    unit = "nodes" if d.kind == "tree" else "op-codes"
    names = [c.name if d.kind == "tree" else "op-codes" for c in changed]
    width = max((len(n) for n in names), default=0)
    for name, c in zip(names, changed):
        counts = " ".join(f"{k}={n}" for k, n in sorted(c.counts().items()))
        lines.append(f"  {name:<{width}}  distance {c.distance:>4} {unit}  {counts}")
    total = sum(c.distance for c in changed)
    lines.append(f"  total edit distance {total} {unit}"
                 + (f" ({len(changed)} of {len(d.components)} components changed)"
                    if d.kind == "tree" else ""))
    return "\n".join(lines) + "\n"
