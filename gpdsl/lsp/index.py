"""The index of one analysed version: where every name is defined and used.

Built once per version from the checked AST and lark's tokens, so that
definition, references, hover and symbols are lookups. The AST gives each
declaration, part, assignment and expression node its position (from lark's
``propagate_positions``); a name inside one of them is the token the grammar
puts there, found by position in the token list: a declaration's name is the
token after its keyword, its creature the one after ``for``, a part's name the
token after its keyword, an ``angular``/``motor`` joint the next, a sensor's
arguments the names between its parentheses, and a sequence's commands the
tokens between its braces. Each is checked against the AST's own name, so a
token that is not what the AST says is skipped, never misread.

**Scope.** Keys are ``("decl", NAME)`` for creatures, controllers and
sequences (one namespace, as the checker has it), ``("part", CREATURE,
NAME)`` for a creature's parts: a part name in a controller or sequence refers
to the part of the creature it is ``for``, and ``("let", CONTROLLER, NAME)``
for a controller's lets, defined by ``let NAME`` and used by the references
(:class:`~gpdsl.syntax.ast.Ref`) of its trees and later lets.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from typing import NamedTuple, Union

from gpdsl.errors import Pos
from gpdsl.syntax import ast as A
from gpdsl.lsp.tokens import Lexed, Span, span_of

__all__ = ["Key", "Occurrence", "CommandAt", "AssignAt", "PointAt", "Symbol", "Index",
           "build_index", "KIND_NAMES"]

Key = tuple[str, ...]
#: What a definition names: a declaration, a part or a let.
Node = Union[A.Decl, A.NamedPart, A.Let]

#: How a part kind is said in prose.
KIND_NAMES = {"bone": "bone", "joint": "joint", "spring": "spring", "claw": "claw",
              "angular": "angular spring", "motor": "motor", "creature": "creature",
              "controller": "controller", "sequence": "sequence", "part": "part",
              "let": "let"}


class Occurrence(NamedTuple):
    span: Span
    key: Key
    #: what the name names: creature, controller, sequence, bone, joint, spring,
    #: claw, angular, motor, let, or "part" when its creature has no such part
    kind: str
    definition: bool


class CommandAt(NamedTuple):
    """A command of a sequence body: ``component.state`` or ``nop``."""

    span: Span
    sequence: A.Sequence
    code: int
    component: str | None
    state: str | None


class AssignAt(NamedTuple):
    """An assignment or a let of a controller: hover finds expressions in it."""

    span: Span
    controller: A.Controller
    assign: A.Assign | A.Let


class PointAt(NamedTuple):
    """The ``.start``, ``.mid`` or ``.end`` of a bone point in a creature's body."""

    span: Span
    creature: str
    point: A.Point


@dataclass(slots=True)
class Symbol:
    name: str
    kind: str  # creature, bone, ..., setting, controller, let, assign, sequence
    detail: str
    span: Span
    name_span: Span
    children: list[Symbol] = field(default_factory=list)


class _Sorted:
    """Items with a span, sorted by start, found by the position they cover."""

    def __init__(self, items: list) -> None:
        items.sort(key=lambda it: (it.span.line, it.span.col))
        self.items = items
        self._starts = [(it.span.line, it.span.col) for it in items]

    def at(self, line: int, col: int, touching: bool = False):
        """The item covering ``(line, col)`` (half-open), else, with ``touching``,
        one ending just there (a cursor after the last character of a word)."""
        i = bisect.bisect_right(self._starts, (line, col)) - 1
        if i < 0:
            return None
        s = self.items[i].span
        if (s.line, s.col) <= (line, col) < (s.end_line, s.end_col):
            return self.items[i]
        if touching and (line, col) == (s.end_line, s.end_col):
            return self.items[i]
        return None


class Index:
    """Lookups of one version (see the module notes)."""

    def __init__(self) -> None:
        self._occurrences: list[Occurrence] = []
        self._commands: list[CommandAt] = []
        self._assigns: list[AssignAt] = []
        self._points: list[PointAt] = []
        self.definitions: dict[Key, Occurrence] = {}
        self.references: dict[Key, list[Occurrence]] = {}
        #: the declaration or part each definition key names (the first of a name)
        self.nodes: dict[Key, Node | None] = {}
        self.symbols: list[Symbol] = []
        self.occurrences = _Sorted([])
        self.commands = _Sorted([])
        self.assigns = _Sorted([])
        self.points = _Sorted([])

    def _add(self, span: Span, key: Key, kind: str, definition: bool,
             node: Node | None = None) -> None:
        occ = Occurrence(span, key, kind, definition)
        self._occurrences.append(occ)
        self.references.setdefault(key, []).append(occ)
        if definition and key not in self.definitions:
            self.definitions[key] = occ
            self.nodes[key] = node

    def _freeze(self) -> None:
        self.occurrences = _Sorted(self._occurrences)
        self.commands = _Sorted(self._commands)
        self.assigns = _Sorted(self._assigns)
        self.points = _Sorted(self._points)
        for refs in self.references.values():
            refs.sort(key=lambda o: (o.span.line, o.span.col))

    def occurrence_at(self, line: int, col: int) -> Occurrence | None:
        return self.occurrences.at(line, col) or self.occurrences.at(line, col, touching=True)


def build_index(module: A.Module | None, lexed: Lexed) -> Index:
    """The index of ``module``, whose positions are those of ``lexed``'s text."""
    index = Index()
    if module is not None:
        _Builder(index, module, lexed).run()
    index._freeze()
    return index


class _Builder:
    def __init__(self, index: Index, module: A.Module, lexed: Lexed) -> None:
        self.index = index
        self.module = module
        self.lexed = lexed
        self.toks = lexed.tokens
        self.creatures: dict[str, dict[str, A.NamedPart]] = {}
        for c in module.creatures:
            if c.name not in self.creatures:
                self.creatures[c.name] = {p.name: p for p in reversed(c.body)
                                          if not isinstance(p, A.Setting)}

    # --- tokens by position -------------------------------------------------------
    def tok(self, pos: Pos | None, ahead: int = 0, typ: str = "NAME",
            value: str | None = None):
        """The token ``ahead`` places after the one where ``pos`` starts, if it has
        type ``typ`` (and text ``value``)."""
        s = span_of(pos)
        if s is None:
            return None
        i = self.lexed.index_at(s.line, s.col)
        if i is None or i + ahead >= len(self.toks):
            return None
        t = self.toks[i + ahead]
        if t.type != typ or (value is not None and t.value != value):
            return None
        return t

    def kind_in(self, creature: str, name: str) -> str:
        part = self.creatures.get(creature, {}).get(name)
        return part.kind if part is not None else "part"

    # --- declarations ---------------------------------------------------------------
    def run(self) -> None:
        for d in self.module.decls:
            span = span_of(d.pos)
            name = self.tok(d.pos, 1, value=d.name)
            if span is None or name is None:
                continue
            kind = "creature" if isinstance(d, A.Creature) else \
                "controller" if isinstance(d, A.Controller) else "sequence"
            self.index._add(name.span, ("decl", d.name), kind, True, d)
            sym = Symbol(d.name, kind, "", span, name.span)
            self.index.symbols.append(sym)
            if isinstance(d, A.Creature):
                self.creature(d, sym)
                continue
            sym.detail = f"for {d.creature}" + (f" every {d.every!r} s" if d.every else "")
            target = self.tok(d.pos, 3, value=d.creature)
            if target is not None:
                self.index._add(target.span, ("decl", d.creature), "creature", False)
            if isinstance(d, A.Controller):
                self.controller(d, sym)
            else:
                self.sequence(d, sym, span)

    def creature(self, c: A.Creature, sym: Symbol) -> None:
        counts: dict[str, int] = {}
        for p in c.body:
            span = span_of(p.pos)
            if span is None:
                continue
            counts[p.kind] = counts.get(p.kind, 0) + 1
            if isinstance(p, A.Setting):
                word = "floor friction" if p.key == "floor_friction" else p.key
                sym.children.append(Symbol(word, "setting", repr(p.value), span, span))
                continue
            name = self.tok(p.pos, 1, value=p.name)
            if name is None:
                continue
            self.index._add(name.span, ("part", c.name, p.name), p.kind, True, p)
            sym.children.append(Symbol(p.name, p.kind, KIND_NAMES[p.kind], span, name.span))
            points = (p.a, p.b) if isinstance(p, (A.Joint, A.Spring)) else \
                (p.at,) if isinstance(p, A.Claw) else ()
            for pt in points:
                s = span_of(pt.pos)
                if s is not None:
                    bone = Span(s.line, s.col, s.line, s.col + len(pt.bone))
                    self.index._add(bone, ("part", c.name, pt.bone),
                                    self.kind_in(c.name, pt.bone), False)
                    where = self.tok(pt.pos, 2, value=pt.where)
                    if where is not None:  # ".end": the dot and the word
                        self.index._points.append(PointAt(
                            Span(bone.end_line, bone.end_col, where.end_line, where.end_col),
                            c.name, pt))
            if isinstance(p, (A.AngularSpring, A.Motor)):
                joint = self.tok(p.pos, 2, value=p.joint)
                if joint is not None:
                    self.index._add(joint.span, ("part", c.name, p.joint),
                                    self.kind_in(c.name, p.joint), False)
        sym.detail = ", ".join(f"{n} {KIND_NAMES.get(k, k)}{'s' if n != 1 else ''}"
                               for k, n in counts.items() if k != "setting")

    def controller(self, ctl: A.Controller, sym: Symbol) -> None:
        cname = ctl.creature
        for lt in ctl.lets:
            span = span_of(lt.pos)
            if span is None:
                continue
            self.index._assigns.append(AssignAt(span, ctl, lt))
            name = self.tok(lt.pos, 1, value=lt.name)
            if name is not None:
                self.index._add(name.span, ("let", ctl.name, lt.name), "let", True, lt)
                sym.children.append(Symbol(lt.name, "let", f"{lt.expr.type.value} let",
                                           span, name.span))
            self.sensors(lt.expr, cname, ctl.name)
        for a in ctl.assigns:
            span = span_of(a.pos)
            if span is None:
                continue
            self.index._assigns.append(AssignAt(span, ctl, a))
            target = self.tok(a.pos, 0, value=a.target)
            if target is not None:
                self.index._add(target.span, ("part", cname, a.target),
                                self.kind_in(cname, a.target), False)
                sym.children.append(Symbol(a.target, "assign", f"{a.expr.type.value} tree",
                                           span, target.span))
            self.sensors(a.expr, cname, ctl.name)
        sym.children.sort(key=lambda c: (c.span.line, c.span.col))  # lets and trees mix

    def sensors(self, tree: A.Expr, cname: str, ctl: str) -> None:
        """The part names of the sensors of ``tree``, and its references to lets."""
        stack = [tree]
        while stack:
            node = stack.pop()
            if isinstance(node, A.Ref):
                t = self.tok(node.pos, 0, value=node.name)
                if t is not None:
                    self.index._add(t.span, ("let", ctl, node.name), "let", False)
            elif isinstance(node, A.Sensor):
                for k, arg in enumerate(node.args):
                    t = self.tok(node.pos, 2 + 2 * k, value=arg)
                    if t is not None:
                        self.index._add(t.span, ("part", cname, arg), self.kind_in(cname, arg),
                                        False)
            else:
                stack.extend(node.children)

    def sequence(self, seq: A.Sequence, sym: Symbol, span: Span) -> None:
        cname = seq.creature
        s = span_of(seq.pos)
        i = self.lexed.index_at(s.line, s.col) if s is not None else None
        if i is None:
            return
        toks = self.toks
        while i < len(toks) and toks[i].type != "LBRACE":
            i += 1
        i += 1
        n = 0
        codes = seq.codes
        while i < len(toks) and toks[i].type != "RBRACE" and n < len(codes):
            t = toks[i]
            if t.type == "NOP":
                self.index._commands.append(CommandAt(t.span, seq, codes[n], None, None))
                i += 1
            elif t.type == "NAME" and i + 2 < len(toks) and toks[i + 1].type == "DOT":
                state = toks[i + 2]
                whole = Span(t.line, t.col, state.end_line, state.end_col)
                self.index._commands.append(CommandAt(whole, seq, codes[n], t.value,
                                                      state.value))
                self.index._add(t.span, ("part", cname, t.value), self.kind_in(cname, t.value),
                                False)
                i += 3
            else:  # not a command: the AST and the tokens disagree; stop reading
                break
            n += 1
        sym.detail = f"for {cname}, {len(codes)} command{'s' if len(codes) != 1 else ''}" + (
            f" every {seq.every!r} s" if seq.every else "")
