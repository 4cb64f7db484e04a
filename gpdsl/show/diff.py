"""`gpdsl diff`: structural differences between two controllers of one creature.

Tree controllers are compared per component with :mod:`gpdsl.show.treediff`
(GumTree-style matching, edit scripts addressed by AST path, moves included) and
shown on the printed source, difftastic-style: only the changed nodes are
highlighted — in colour on a terminal, and with ``[-old-]`` / ``{+new+}`` /
``[~moved~]`` markers when piped. Sequences are aligned op-code by op-code
(insertions, deletions, substitutions) and printed as command names.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from gpdsl.errors import DslError
from gpdsl.show.treediff import Action, diff_trees
from gpdsl.syntax import ast as A
from gpdsl.syntax.printer import flat_spans

__all__ = ["ControllerDiff", "diff_controllers", "render", "render_stat", "paint",
           "tree_marks", "sequence_marks"]


@dataclass
class ComponentDiff:
    """The edits of one component's tree (or of a whole sequence)."""

    name: str
    actions: list[Action]
    old: Any = None  # the old tree / codes
    new: Any = None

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

    @property
    def identical(self) -> bool:
        return not self.header and not any(c.actions for c in self.components)

    def to_json(self) -> dict[str, Any]:
        return {
            "kind": self.kind, "old": self.old_name, "new": self.new_name,
            "creature": self.creature, "identical": self.identical, "header": self.header,
            "components": {
                c.name: {"distance": c.distance, "counts": c.counts(),
                         "actions": [a.to_json() for a in c.actions]}
                for c in self.components if c.actions
            },
        }


def _every(x: float | None) -> str:
    return "every physics step" if x is None else f"every {x!r} s"


def diff_controllers(old: A.Controller | A.Sequence, new: A.Controller | A.Sequence,
                     ) -> ControllerDiff:
    """Diff two controllers of the same creature (raises DslError otherwise)."""
    if type(old) is not type(new):
        raise DslError(f"cannot diff a {type(old).__name__.lower()} with a "
                       f"{type(new).__name__.lower()}")
    if old.creature != new.creature:
        raise DslError(f"'{old.name}' is for creature '{old.creature}' and '{new.name}' for "
                       f"'{new.creature}': a diff needs two controllers of one creature")
    kind = "tree" if isinstance(old, A.Controller) else "sequence"
    out = ControllerDiff(kind, old.name, new.name, old.creature)
    if old.every != new.every and not (
        old.every is not None and new.every is not None and math.isclose(old.every, new.every)
    ):
        out.header.append(f"control period: {_every(old.every)} -> {_every(new.every)}")
    if isinstance(old, A.Sequence):
        assert isinstance(new, A.Sequence)
        if old.table != new.table:
            raise DslError(f"'{old.name}' and '{new.name}' use different op-code tables")
        out.table = old.table
        out.components.append(ComponentDiff(old.name, _sequence_actions(old, new),
                                            old.codes, new.codes))
        return out
    assert isinstance(new, A.Controller)
    old_trees = {a.target: a.expr for a in old.assigns}
    new_trees = {a.target: a.expr for a in new.assigns}
    if set(old_trees) != set(new_trees):
        raise DslError(f"'{old.name}' and '{new.name}' drive different components")
    for a in old.assigns:
        t1, t2 = old_trees[a.target], new_trees[a.target]
        out.components.append(ComponentDiff(a.target, diff_trees(t1, t2), t1, t2))
    return out


def _sequence_actions(old: A.Sequence, new: A.Sequence) -> list[Action]:
    names = old.table.name
    sm = difflib.SequenceMatcher(a=list(old.codes), b=list(new.codes), autojunk=False)
    out = []
    for tag, i1, i2, j1, j2 in sm.get_opcodes():
        if tag == "equal":
            continue
        kind = {"replace": "replace", "delete": "delete", "insert": "insert"}[tag]
        out.append(Action(
            kind, (i1,) if tag != "insert" else None, (j1,) if tag != "delete" else None,
            " ".join(names(c) for c in old.codes[i1:i2]) or None,
            " ".join(names(c) for c in new.codes[j1:j2]) or None,
            max(i2 - i1, j2 - j1),
        ))
    return out


# --- rendering ---------------------------------------------------------------------

_STYLE = {  # ANSI: deleted red, inserted green, moved blue; bold for the label
    "del": "\x1b[1;31m", "ins": "\x1b[1;32m", "move": "\x1b[1;34m",
}
_MARK = {"del": ("[-", "-]"), "ins": ("{+", "+}"), "move": ("[~", "~]")}
_RESET = "\x1b[0m"


def paint(text: str, marks: list[tuple[int, int, str]],
          wrap: Callable[[str, str | None], str]) -> str:
    """``text`` cut into runs of one style, each passed through ``wrap(chunk,
    style)``. Marks are (start, end, style); where they overlap the innermost
    (shortest) wins, so an update inside a moved subtree shows as an update."""
    style: list[str | None] = [None] * len(text)
    for start, end, s in sorted(marks, key=lambda m: -(m[1] - m[0])):
        for k in range(start, end):
            style[k] = s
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


def _terminal(color: bool) -> Callable[[str, str | None], str]:
    def wrap(chunk: str, s: str | None) -> str:
        if s is None:
            return chunk
        if color:
            return f"{_STYLE[s]}{chunk}{_RESET}"
        open_, close = _MARK[s]
        return f"{open_}{chunk}{close}"

    return wrap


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


def render(d: ControllerDiff, *, color: bool = False, verbose: bool = True) -> str:
    """The human-readable diff; empty when the controllers are identical."""
    if d.identical:
        return ""
    bold = ("\x1b[1m", _RESET) if color else ("", "")
    lines = [f"{bold[0]}{d.kind} {d.old_name} -> {d.new_name} (creature {d.creature}){bold[1]}"]
    lines.extend(f"  {h}" for h in d.header)
    for c in d.components:
        if not c.actions:
            continue
        counts = ", ".join(f"{n} {k}" for k, n in sorted(c.counts().items()))
        lines.append(f"{bold[0]}{c.name}{bold[1]}: {counts}")
        if d.kind == "tree":
            old_text, old_marks = tree_marks(c.old, c.actions, "old")
            new_text, new_marks = tree_marks(c.new, c.actions, "new")
        else:
            assert d.table is not None
            old_text, old_marks, new_text, new_marks = sequence_marks(d.table, c.old, c.new)
        wrap = _terminal(color)
        lines.append("  - " + paint(old_text, old_marks, wrap))
        lines.append("  + " + paint(new_text, new_marks, wrap))
        if verbose:
            lines.extend("      " + _describe(a) for a in c.actions)
    return "\n".join(lines) + "\n"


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

    sm = difflib.SequenceMatcher(a=list(old), b=list(new), autojunk=False)
    t_old: set[int] = set()
    t_new: set[int] = set()
    for tag, i1, i2, j1, j2 in sm.get_opcodes():
        if tag != "equal":
            t_old.update(range(i1, i2))
            t_new.update(range(j1, j2))
    old_text, old_marks = layout(old, t_old, "del")
    new_text, new_marks = layout(new, t_new, "ins")
    return old_text, old_marks, new_text, new_marks


def render_stat(d: ControllerDiff) -> str:
    """Edit counts and distance per component."""
    if d.identical:
        return ""
    lines = [f"{d.kind} {d.old_name} -> {d.new_name}"]
    lines.extend(f"  {h}" for h in d.header)
    width = max((len(c.name) for c in d.components), default=0)
    total = 0
    for c in d.components:
        if not c.actions:
            continue
        counts = " ".join(f"{k}={n}" for k, n in sorted(c.counts().items()))
        lines.append(f"  {c.name:<{width}}  distance {c.distance:>4}  {counts}")
        total += c.distance
    lines.append(f"  total distance {total}")
    return "\n".join(lines) + "\n"
