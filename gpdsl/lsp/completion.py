"""Completion: what may be typed at the cursor, from lark's tokens before it.

The text being typed rarely parses, so the context comes from the tokens of
the current version (:func:`gpdsl.lsp.tokens.lex` never stops at bad input):
the word under the cursor is what the items replace; the last
``creature``/``controller``/``sequence`` token before it opens the declaration
the cursor is in, and its header names the creature (``for CREATURE``), whose
parts come from the last analysis in which that creature parsed (the caller
keeps those). Then:

* in a sensor call (``angle(``, ``contact(``, ``azimuth(b,``): the parts of the
  kind that argument takes (:data:`gpdsl.syntax.ast.SENSOR_ARGS`);
* in a sequence body: the creature's commands ``component.state`` in op-code
  order, and ``nop``; after ``component.`` only that component's states;
* in a creature body: bones where a point goes (``bone.start``), a bone's
  ``start``/``mid``/``end`` after its ``.``, joints for ``angular``/``motor``;
* after ``for``: the creatures of the file;
* everywhere else, lark's own LALR parser says what may come next: the
  declaration's text up to the word is fed to an interactive parser, and every
  reserved word among the terminals it accepts is offered. Where an expression
  may start, so may the sensors, the math functions and the lets defined above
  the cursor (not the one being defined: a let cannot use itself); where an
  assignment may
  start, the active components that have no tree yet in this controller; and
  where a new assignment starts (a line no deeper than the assignment before),
  not the infix words ``and``/``or``/``xor``, which the printer puts at the
  start of a tree's deeper continuation lines.

Inside a comment, or inside or just after a number, nothing is offered.

Only the current declaration is parsed, so the cost does not grow with the file.
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass

from lark.exceptions import LarkError

from gpdsl.syntax import ast as A
from gpdsl.syntax.parser import grammar
from gpdsl.syntax.prescan import MATH_FUNCTIONS
from gpdsl.types import root_type
from gpdsl.lsp.analysis import Analysis
from gpdsl.lsp.hover import canonical
from gpdsl.lsp.index import KIND_NAMES
from gpdsl.lsp.tokens import DECL_KEYWORDS, PART_KEYWORDS, Span, Tok, keyword_terminals
from gpdsl.lsp.words import FUNCTION_DOCS, SENSOR_DOCS, WORDS, signature

__all__ = ["Item", "complete"]

#: Sensors offered where an expression may start (azimuth is a type error in 2D).
_SENSORS = ("contact", "angle", "elevation")
#: Part kinds by their keyword's terminal.
_PART_OF: dict[str, type[A.NamedPart]] = {
    "BONE": A.Bone, "JOINT": A.Joint, "SPRING": A.Spring, "CLAW": A.Claw,
    "ANGULAR": A.AngularSpring, "MOTOR": A.Motor}
#: Tokens that end an expression: after one on an earlier line, a new assignment
#: may start (used when the declaration does not parse up to the cursor).
_ENDS_EXPR = frozenset({"NUMBER", "RPAR", "TRUE", "FALSE", "TIME"})
#: Infix operators that are reserved words: not offered where a new assignment starts.
_INFIX = frozenset({"AND", "OR", "XOR"})
#: What may start a creature's statement (the same fallback, in a creature body).
_STARTS_PART = PART_KEYWORDS | {"GRAVITY", "FLOOR", "DURATION", "RBRACE"}


@dataclass(frozen=True, slots=True)
class Item:
    label: str
    #: part kind (bone, joint, ...), "command", "keyword", "sensor", "function",
    #: "target", "creature", "point" or "let"
    kind: str
    detail: str
    insert: str
    replace: Span
    doc: str = ""


def complete(analysis: Analysis, line: int, col: int,
             creatures: dict[str, A.Creature] | None = None) -> list[Item]:
    """The completions at 0-based ``(line, col)``; ``creatures`` are the last good
    creatures of the document by name (default: this version's)."""
    lexed = analysis.lexed
    if lexed.in_comment(line, col):
        return []
    toks = lexed.tokens
    if not lexed.complete and (not toks or (line, col) >= (toks[-1].end_line,
                                                          toks[-1].end_col)):
        return []  # past where lexing gave up (or a file over the size limit): unknown
    i = lexed.touching(line, col)
    if i is not None and toks[i].type == "NUMBER":
        return []  # inside a number, or just after one: nothing to type there
    # touching() prefers the token starting at the cursor: in "0)" at the ")" the
    # cursor is still just after the number; and a word glued to a number ("1e")
    # is a number being typed.
    before = lexed.before(line, col) - 1
    if 0 <= before < len(toks) and toks[before].type == "NUMBER" \
            and (toks[before].end_line, toks[before].end_col) == (line, col):
        return []
    if i is not None and i > 0 and toks[i - 1].type == "NUMBER" \
            and (toks[i - 1].end_line, toks[i - 1].end_col) == (toks[i].line, toks[i].col) \
            and (toks[i].line, toks[i].col) < (line, col):
        return []
    known = creatures if creatures is not None else analysis.creatures
    ctx = _Context(analysis, line, col, known)
    return ctx.items()


class _Context:
    def __init__(self, analysis: Analysis, line: int, col: int,
                 creatures: dict[str, A.Creature]) -> None:
        self.analysis = analysis
        self.toks = analysis.lexed.tokens
        self.creatures = creatures
        # The word being typed (a name or reserved word under or just before the
        # cursor) is what the items replace; the context is what comes before it.
        i = analysis.lexed.touching(line, col)
        if i is not None and (self.toks[i].type == "NAME" or
                              self.toks[i].type in keyword_terminals()):
            t = self.toks[i]
            self.replace = Span(t.line, t.col, line, col)
            self.cut = i
            self.word: int | None = i
        else:
            self.replace = Span(line, col, line, col)
            self.cut = analysis.lexed.before(line, col)
            self.word = None
        self.line = line
        heads = analysis.lexed.heads
        h = bisect.bisect_left(heads, self.cut) - 1
        self.head = heads[h] if h >= 0 else None
        self.next_head = heads[h + 1] if h + 1 < len(heads) else len(self.toks)

    # --- tokens before the cursor ------------------------------------------------------
    def prev(self, back: int = 1) -> Tok | None:
        i = self.cut - back
        return self.toks[i] if i >= 0 and (self.head is None or i >= self.head) else None

    def prev_type(self, back: int = 1) -> str | None:
        t = self.prev(back)
        return t.type if t is not None else None

    def creature(self) -> A.Creature | None:
        h = self.head
        if h is None or h + 1 >= len(self.toks):
            return None
        if self.toks[h].type == "CREATURE":
            name = self.toks[h + 1]
            return self.creatures.get(name.value) if name.type == "NAME" else None
        if h + 3 >= len(self.toks) or self.toks[h + 2].type != "FOR" or \
                self.toks[h + 3].type != "NAME":
            return None
        return self.creatures.get(self.toks[h + 3].value)

    def body_start(self) -> int | None:
        """Index of the ``{`` opening the current declaration's body, if before the cut."""
        if self.head is None:
            return None
        for i in range(self.head, min(self.cut, self.next_head)):
            if self.toks[i].type == "LBRACE":
                return i
        return None

    def closed(self, brace: int) -> bool:
        return any(self.toks[i].type == "RBRACE" for i in range(brace + 1, self.cut))

    # --- what to offer -----------------------------------------------------------------
    def items(self) -> list[Item]:
        if self.head is None:
            return self.keywords(self.accepts_top())
        kind = self.toks[self.head].type
        brace = self.body_start()
        if brace is None:  # in the header
            if self.prev_type() == "FOR":  # the creatures declared in the text now
                toks = self.toks
                names = dict.fromkeys(
                    toks[h + 1].value for h in self.analysis.lexed.heads
                    if toks[h].type == "CREATURE" and h + 1 < len(toks)
                    and toks[h + 1].type == "NAME")
                return [self.item(n, "creature", "creature", n) for n in names]
            return self.keywords(self.accepts())
        if self.closed(brace):
            return self.keywords(self.accepts_top())
        if kind == "SEQUENCE":
            return self.commands()
        if kind == "CREATURE":
            return self.creature_body(brace)
        return self.controller_body(brace)

    def commands(self) -> list[Item]:
        c = self.creature()
        if c is None:
            return [self.keyword("nop")]
        table = A.OpTable.of(c)
        out = []
        comp = self.prev(2)
        if self.prev_type() == "DOT" and comp is not None and comp.type == "NAME":
            start = Span(comp.line, comp.col, self.replace.end_line, self.replace.end_col)
            for code, cmd in enumerate(table.commands):
                if cmd.component == comp.value:
                    out.append(self.item(str(cmd), "command", _opcode(code), str(cmd),
                                         replace=start))
            return out
        for code, cmd in enumerate(table.commands):
            out.append(self.item(str(cmd), "command", _opcode(code), str(cmd)))
        out.append(self.keyword("nop"))
        return out

    def creature_body(self, brace: int) -> list[Item]:
        if self.prev_type() == "DOT":
            return [self.item(w, "point", "bone point", w) for w in ("start", "mid", "end")]
        # The part being written: its keyword is the last one since the brace.
        kw = next((self.toks[i].type for i in range(self.cut - 1, brace, -1)
                   if self.toks[i].type in PART_KEYWORDS), None)
        accepts = self.accepts()
        if accepts is None:  # the body does not parse up to here: a part may start
            prev = self.prev()
            accepts = set(_STARTS_PART) if prev is not None and prev.end_line < self.line \
                else set()
        out: list[Item] = []
        if "NAME" in accepts and kw is not None and self.prev_type() not in PART_KEYWORDS:
            out += self.declared("JOINT" if kw in ("ANGULAR", "MOTOR") else "BONE", brace)
        return out + self.keywords(accepts)

    def declared(self, keyword: str, brace: int) -> list[Item]:
        """The bones (or joints) of the creature being written: those declared in
        its text before the cursor, then those of its last good parse."""
        want = _PART_OF[keyword]
        c = self.creature()
        assert self.head is not None  # items() asks only inside a declaration
        last = {p.name: p for p in c.body if isinstance(p, want)} if c is not None else {}
        cname = c.name if c is not None else self.toks[self.head + 1].value
        names = [self.toks[i + 1].value for i in range(brace + 1, self.cut - 1)
                 if self.toks[i].type == keyword and self.toks[i + 1].type == "NAME"]
        names += [n for n in last if n not in names]
        kind = want.kind
        return [self.item(n, kind, f"{KIND_NAMES[kind]} of {cname}", n,
                          canonical(last[n]) if n in last else "") for n in names]

    def controller_body(self, brace: int) -> list[Item]:
        c = self.creature()
        sensor = self.sensor_argument()
        if sensor is not None:
            if c is None:
                return []
            want: type[A.Bone | A.Joint] = {"bone": A.Bone, "joint": A.Joint}[sensor]
            return [self.part(p, c.name) for p in c.body if isinstance(p, want)]
        accepts = self.accepts()
        if accepts is None:  # the declaration does not parse up to here: guess
            prev = self.prev()
            start_stmt = prev is not None and (prev.type == "LBRACE" or (
                prev.type in _ENDS_EXPR and prev.end_line < self.line))
            start_expr = prev is not None and not start_stmt and prev.type not in _ENDS_EXPR \
                and prev.type != "NAME"
            accepts = {"NAME", "RBRACE"} if start_stmt else \
                {"NAME", "IF", "NOT", "TRUE", "FALSE", "TIME"} if start_expr else set()
        out: list[Item] = []
        if "NAME" in accepts and "RBRACE" in accepts:
            if c is not None:
                out += self.targets(c, brace)
            if self.new_statement(brace):
                accepts -= _INFIX
        if "IF" in accepts:
            out += self.lets(brace)
            out += [self.item(s, "sensor", signature(s) or s, s, SENSOR_DOCS[s])
                    for s in _SENSORS]
            out += [self.item(f, "function", signature(f) or f, f, FUNCTION_DOCS[f])
                    for f in MATH_FUNCTIONS]
        return out + self.keywords(accepts)

    def lets(self, brace: int) -> list[Item]:
        """The lets defined above the cursor in this controller's text (``let NAME
        =``), except the one whose body the cursor is in; with their type and
        source when the controller's last analysis has them."""
        toks = self.toks
        found = [i + 1 for i in range(brace + 1, self.cut - 2)
                 if toks[i].type == "LET" and toks[i + 1].type == "NAME"
                 and toks[i + 2].type == "EQUAL" and i + 1 != self.word]
        if found and not any(
                toks[i].type == "LET" or (toks[i].type == "NAME" and toks[i + 1].type == "EQUAL")
                for i in range(found[-1] + 2, self.cut)):
            found.pop()  # the cursor is in this let's own body
        known: dict[str, A.Let] = {}
        assert self.head is not None  # items() asks only inside a declaration
        ctl = self.analysis.module.find(toks[self.head + 1].value) \
            if self.analysis.module is not None and self.head + 1 < len(toks) else None
        if isinstance(ctl, A.Controller):
            known = {lt.name: lt for lt in ctl.lets}
        names = dict.fromkeys(toks[i].value for i in found)
        return [self.item(n, "let", f"{known[n].expr.type.value} let" if n in known else "let",
                          n, canonical(known[n]) if n in known else "") for n in names]

    def new_statement(self, brace: int) -> bool:
        """True when the cursor starts a line, after a complete assignment, no
        deeper than that assignment's target: a new assignment, not the
        continuation of the tree before (the printer indents those, and puts
        ``and``/``or``/``xor`` first)."""
        prev = self.prev()
        if prev is None or prev.end_line >= self.line:
            return False
        toks = self.toks
        for i in range(self.cut - 2, brace, -1):
            if toks[i].type == "NAME" and toks[i + 1].type == "EQUAL":
                first = toks[i - 1] if toks[i - 1].type == "LET" else toks[i]
                return self.replace.col <= first.col
        return False

    def sensor_argument(self) -> str | None:
        """The part kind the sensor argument at the cursor takes, if it is one."""
        fn = self.prev(2)
        if self.prev_type() == "LPAR" and fn is not None and fn.type == "NAME":
            kinds = A.SENSOR_ARGS.get(fn.value)
            return kinds[0] if kinds else None
        fn = self.prev(4)
        if self.prev_type() == "COMMA" and self.prev_type(2) == "NAME" and \
                self.prev_type(3) == "LPAR" and fn is not None and fn.type == "NAME":
            kinds = A.SENSOR_ARGS.get(fn.value)
            return kinds[1] if kinds and len(kinds) > 1 else None
        return None

    def targets(self, c: A.Creature, brace: int) -> list[Item]:
        """Active components with no tree yet in this controller."""
        toks = self.toks
        given = {toks[i].value for i in range(brace + 1, self.next_head - 1)
                 if i != self.word and toks[i].type == "NAME" and toks[i + 1].type == "EQUAL"}
        return [self.item(p.name, "target", f"{KIND_NAMES[p.kind]}: a "
                          f"{root_type(p).value} tree", f"{p.name} = ", canonical(p))
                for p in c.active if p.name not in given]

    # --- lark's view of what comes next --------------------------------------------------
    def accepts(self) -> set[str] | None:
        """The terminals lark's parser accepts after the declaration's text up to the
        word being typed, or None if that text does not parse."""
        text = self.analysis.text
        start = self.toks[self.head].offset if self.head is not None else 0
        end = self.analysis.lines.offset(self.replace.line, self.replace.col)
        try:
            ip = grammar().parse_interactive(text[start:end])
            ip.exhaust_lexer()
            return set(ip.accepts())
        except (LarkError, ValueError):
            return None

    def accepts_top(self) -> set[str]:
        return set(DECL_KEYWORDS)

    # --- items ---------------------------------------------------------------------------
    def item(self, label: str, kind: str, detail: str, insert: str, doc: str = "",
             replace: Span | None = None) -> Item:
        return Item(label, kind, detail, insert, replace or self.replace, doc)

    def keyword(self, word: str) -> Item:
        return self.item(word, "keyword", "keyword", word, WORDS.get(word, ""))

    def keywords(self, accepts: set[str] | None) -> list[Item]:
        words = keyword_terminals()
        found = sorted(words[t] for t in (accepts or ()) if t in words)
        return [self.keyword(w) for w in found]

    def part(self, p: A.Bone | A.Joint, creature: str) -> Item:
        return self.item(p.name, p.kind, f"{KIND_NAMES[p.kind]} of {creature}", p.name,
                         canonical(p))


def _opcode(code: int) -> str:
    return f"op-code {code} (Figure 6.1's command {code + 1})"
