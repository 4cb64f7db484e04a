"""Source text -> :class:`~gpdsl.syntax.ast.Module`.

The grammar is ``grammars/gpdsl.lark`` of the repository, package data of
``gpdsl.grammars`` through the link ``gpdsl/grammars/gpdsl.lark`` (a wheel holds
the file itself; a checkout, an editable install and a wheel all find it the
same way),
parsed LALR(1) with lark's contextual lexer. The parse tree
becomes the AST through :class:`lark.Transformer_NonRecursive`, so nesting is
limited by :data:`MAX_DEPTH`, not by Python's recursion limit. Every failure is
a :class:`~gpdsl.errors.DslError` with file, line and column.

Before lark sees the text, three linear checks fail fast on what would
otherwise be slow or ambiguous: the size in UTF-8 bytes
(:data:`MAX_SOURCE_BYTES`), characters that other tools take for line breaks
(:data:`LINE_BREAKS`; lines end at ``\n`` only, ``\r\n`` counting as ``\n``),
and expressions nested deeper than :data:`MAX_DEPTH`, found by a small
precedence scan of just the assignments long enough to be that deep (lark's
parse of a 100,000-deep ``if`` took 20 s; the scan stops at level 10,001).

Numbers are ASCII (``[0-9]``; other scripts' digits are an error), at most
``1.7976931348623157e308``, and a literal that is not zero as written may not
underflow to ``0.0`` (``1e-400`` is an error; ``3e-324`` reads as the
subnormal ``5e-324``, which prints back as itself).
"""

from __future__ import annotations

import contextlib
import difflib
import functools
import gc
import hashlib
import importlib.resources
import math
import os
import re
from collections.abc import Callable, Iterator
from typing import Any, NoReturn

from lark import Lark, Token, Transformer_NonRecursive, Tree, v_args
from lark.exceptions import (
    UnexpectedEOF,
    UnexpectedInput,
    VisitError,
)

from gpdsl.errors import DslError, DslSyntaxError, DslTypeError, Pos
from gpdsl.syntax import ast as A
from gpdsl.syntax.prescan import (KEYWORDS, LINE_BREAKS, MATH_FUNCTIONS, MAX_DEPTH,
                                  MAX_SOURCE_BYTES, bad_break, depth_overflow, size_error,
                                  too_large)
from gpdsl.syntax.comments import attach_comments
from gpdsl.syntax.messages import error_pos, syntax_error
from gpdsl.syntax.scope import BareName, ScopeError, resolve_lets

__all__ = ["parse", "load", "grammar", "MAX_DEPTH", "KEYWORDS", "MAX_SOURCE_BYTES",
           "LINE_BREAKS"]

_WHERE = ("start", "mid", "end")


def _grammar_text() -> str:
    return (importlib.resources.files("gpdsl.grammars") / "gpdsl.lark").read_text("utf-8")


def _cache_path(text: str) -> str | bool:
    """A per-user cache file for the built parser, outside any shared temp dir:
    ``$XDG_CACHE_HOME/gpdsl`` (the XDG spec ignores a relative one), else
    ``~/.cache/gpdsl``; False (no cache, the parser is built each time) when that
    folder cannot be made or written."""
    base = os.environ.get("XDG_CACHE_HOME", "")
    if not os.path.isabs(base):
        base = os.path.join(os.path.expanduser("~"), ".cache")
    folder = os.path.join(base, "gpdsl")
    try:
        os.makedirs(folder, mode=0o700, exist_ok=True)
    except (OSError, ValueError):  # ValueError: a NUL in the variable
        return False
    if not os.access(folder, os.W_OK | os.X_OK):
        return False
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    import lark

    return os.path.join(folder, f"grammar-{digest}-lark{lark.__version__}.cache")


@functools.cache
def grammar() -> Lark:
    """The project's LALR parser (built once per process, cached on disk)."""
    text = _grammar_text()
    cache = _cache_path(text)
    kwargs: dict[str, Any] = dict(
        parser="lalr", lexer="contextual", propagate_positions=True, maybe_placeholders=True,
    )
    try:
        return Lark(text, cache=cache, **kwargs)
    except Exception:  # an unreadable or stale cache file must not stop parsing
        return Lark(text, **kwargs)


def _pos(meta: Any) -> Pos | None:
    if getattr(meta, "empty", True):
        return None
    return Pos(meta.line, meta.column, meta.end_line, meta.end_column)


def _tpos(tok: Token) -> Pos:
    return Pos(tok.line or 0, tok.column or 0, tok.end_line, tok.end_column)


class _Located(Exception):
    """Raised inside the transformer; turned into a DslError with the filename."""

    def __init__(self, cls: type[DslError], message: str, pos: Pos | None) -> None:
        super().__init__(message)
        self.cls = cls
        self.message = message
        self.pos = pos


def _fail(message: str, pos: Pos | None,
          cls: type[DslError] = DslSyntaxError) -> NoReturn:
    raise _Located(cls, message, pos)


def _name(tok: Token) -> str:
    if tok.value in KEYWORDS:
        _fail(f"'{tok.value}' is a reserved word and cannot be used as a name", _tpos(tok))
    return str(tok.value)


def _number(tok: Token) -> float:
    value = float(tok.value)
    if not math.isfinite(value):
        _fail(f"number {tok.value[:40]!s} is too large (the largest is {_MAX_FLOAT!r})", _tpos(tok))
    if value == 0.0 and _NONZERO_DIGITS.match(tok.value):
        _fail(f"number {tok.value[:40]!s} is too small for a float: it would be read as 0.0 "
              f"(the smallest is {_MIN_FLOAT!r}); write 0.0 for zero", _tpos(tok))
    return value


_MAX_FLOAT = 1.7976931348623157e308
_MIN_FLOAT = 5e-324
#: A literal whose digits (before any exponent) are not all zeros.
_NONZERO_DIGITS = re.compile(r"[0-9.]*[1-9]")


def _options(items: list[Tree], allowed: dict[str, str], where: str) -> dict[str, Any]:
    found: dict[str, Any] = {}
    for item in items:
        key = allowed[item.data]
        if key in found:
            _fail(f"{where} sets '{key}' twice", _pos(item.meta), DslTypeError)
        vals = item.children
        found[key] = vals[0] if len(vals) == 1 else tuple(vals)
    return found


def _binary(op: str) -> Callable[[_ToAst, Any, list], A.Expr]:
    """The rule of a binary operator ``op``: a method of :class:`_ToAst`."""
    def make(self: _ToAst, meta: Any, ch: list) -> A.Expr:
        left, right = ch
        return A.Binary(op, left, right, _pos(meta))

    return make


@v_args(meta=True)
class _ToAst(Transformer_NonRecursive):
    """Parse tree -> AST. Sequences keep raw command names until the module is
    complete, since their op-codes depend on the creature."""

    def __init__(self) -> None:
        super().__init__()
        # Num nodes that came straight from a literal: only those fold with a
        # leading minus into one negative constant. Keyed by id, and the dict
        # keeps each node alive so an id cannot be reused by a later node.
        self._literals: dict[int, A.Num] = {}

    # --- numbers and names ---
    def signed(self, meta: Any, ch: list) -> float:
        return _number(ch[0])

    def negative(self, meta: Any, ch: list) -> float:
        return -_number(ch[0])

    def coord(self, meta: Any, ch: list) -> tuple[float, float]:
        return (ch[0], ch[1])

    def point(self, meta: Any, ch: list) -> A.Point:
        bone, where = ch
        if where.value not in _WHERE:
            _fail(
                f"expected start, mid or end after '{bone.value}.', found '{where.value}'",
                _tpos(where),
            )
        return A.Point(_name(bone), str(where.value), pos=_tpos(bone))

    def every(self, meta: Any, ch: list) -> float:
        return ch[0]

    # --- creature parts ---
    def creature(self, meta: Any, ch: list) -> A.Creature:
        return A.Creature(_name(ch[0]), tuple(ch[1:]), pos=_pos(meta))

    def bone(self, meta: Any, ch: list) -> A.Bone:
        opts = _options(
            ch[3:],
            {"opt_mass": "mass", "opt_radius": "radius", "opt_friction": "friction"},
            "bone",
        )
        return A.Bone(_name(ch[0]), ch[1], ch[2], **opts, pos=_pos(meta))

    def joint(self, meta: Any, ch: list) -> A.Joint:
        opts = _options(ch[3:], {"opt_limit": "limit"}, "joint")
        return A.Joint(_name(ch[0]), ch[1], ch[2], **opts, pos=_pos(meta))

    def spring(self, meta: Any, ch: list) -> A.Spring:
        opts = _options(
            ch[3:],
            {"opt_stiffness": "stiffness", "opt_damping": "damping", "opt_lengths": "lengths"},
            "spring",
        )
        return A.Spring(_name(ch[0]), ch[1], ch[2], **opts, pos=_pos(meta))

    def claw(self, meta: Any, ch: list) -> A.Claw:
        return A.Claw(_name(ch[0]), ch[1], pos=_pos(meta))

    def angular(self, meta: Any, ch: list) -> A.AngularSpring:
        opts = _options(
            ch[2:],
            {"opt_angles": "angles", "opt_stiffness": "stiffness", "opt_damping": "damping"},
            "angular spring",
        )
        return A.AngularSpring(_name(ch[0]), _name(ch[1]), **opts, pos=_pos(meta))

    def motor(self, meta: Any, ch: list) -> A.Motor:
        opts = _options(ch[2:], {"opt_speed": "speed", "opt_torque": "torque"}, "motor")
        return A.Motor(_name(ch[0]), _name(ch[1]), **opts, pos=_pos(meta))

    def set_gravity(self, meta: Any, ch: list) -> A.Setting:
        return A.Setting("gravity", ch[0], pos=_pos(meta))

    def set_floor_friction(self, meta: Any, ch: list) -> A.Setting:
        return A.Setting("floor_friction", ch[0], pos=_pos(meta))

    def set_duration(self, meta: Any, ch: list) -> A.Setting:
        return A.Setting("duration", ch[0], pos=_pos(meta))

    # --- controllers ---
    def controller(self, meta: Any, ch: list) -> A.Controller:
        name, creature, every, *statements = ch
        try:
            lets, assigns = resolve_lets(statements)
        except ScopeError as err:
            _fail(err.message, err.pos, DslTypeError)
        return A.Controller(
            _name(name), _name(creature), assigns, every, lets, pos=_pos(meta)
        )

    def assign(self, meta: Any, ch: list) -> A.Assign:
        target, expr = ch
        _shallow(expr, meta)
        return A.Assign(_name(target), expr, pos=_pos(meta))

    def let(self, meta: Any, ch: list) -> A.Let:
        name, expr = ch
        _shallow(expr, meta)
        return A.Let(_name(name), expr, pos=_pos(meta))

    def sequence(self, meta: Any, ch: list) -> tuple:
        name, creature, every, *commands = ch
        return ("sequence", _name(name), _name(creature), every, commands, _pos(meta),
                _tpos(creature))

    def command(self, meta: Any, ch: list) -> tuple[str, str, Pos | None]:
        return (str(ch[0].value), str(ch[1].value), _pos(meta))

    def nop(self, meta: Any, ch: list) -> None:
        return None

    # --- expressions ---
    def number(self, meta: Any, ch: list) -> A.Num:
        node = A.Num(_number(ch[0]), _tpos(ch[0]))
        self._literals[id(node)] = node
        return node

    def true(self, meta: Any, ch: list) -> A.Bool:
        return A.Bool(True, _pos(meta))

    def false(self, meta: Any, ch: list) -> A.Bool:
        return A.Bool(False, _pos(meta))

    def time(self, meta: Any, ch: list) -> A.Sensor:
        return A.Sensor(A.CLOCK, (), _pos(meta))

    def paren(self, meta: Any, ch: list) -> A.Expr:
        (inner,) = ch
        if isinstance(inner, A.Num):
            # A fresh node: "-(1.5)" is a negation, only "-1.5" is a constant.
            return A.Num(inner.value, inner.pos)
        if isinstance(inner, BareName):  # "(x)" is an expression, never a part's name
            return BareName(inner.name, inner.pos, bare=False)
        return inner

    def neg(self, meta: Any, ch: list) -> A.Expr:
        (operand,) = ch
        if isinstance(operand, A.Num) and id(operand) in self._literals:
            return A.Num(-operand.value, _pos(meta))
        return A.Unary("-", operand, _pos(meta))

    def not_(self, meta: Any, ch: list) -> A.Expr:
        return A.Unary("not", ch[0], _pos(meta))

    or_ = _binary("or")
    xor_ = _binary("xor")
    and_ = _binary("and")
    gt = _binary(">")
    ge = _binary(">=")
    lt = _binary("<")
    le = _binary("<=")
    add = _binary("+")
    sub = _binary("-")
    mul = _binary("*")
    div = _binary("/")
    pow = _binary("**")

    def ifexpr(self, meta: Any, ch: list) -> A.Expr:
        c, t, e = ch
        return A.If(c, t, e, _pos(meta))

    def ref(self, meta: Any, ch: list) -> BareName:
        return BareName(_name(ch[0]), _tpos(ch[0]))

    def call(self, meta: Any, ch: list) -> A.Expr:
        fn, *args = ch
        args = [a for a in args if a is not None]
        name = str(fn.value)
        pos = _pos(meta)
        if name in MATH_FUNCTIONS:
            if len(args) != 1:
                _fail(f"{name} takes 1 argument, {len(args)} given", pos, DslTypeError)
            (arg,) = args
            return A.Unary(name, arg, pos)
        if name in A.SENSORS:
            kinds = A.SENSOR_ARGS[name]
            if len(args) != len(kinds):
                want = " and ".join(f"a {k} name" for k in kinds)
                _fail(f"{name} takes {want}, {len(args)} argument(s) given", pos, DslTypeError)
            names = []
            for arg, kind in zip(args, kinds):
                if not (isinstance(arg, BareName) and arg.bare):
                    _fail(f"{name} expects a {kind} name, found an expression",
                          getattr(arg, "pos", pos), DslTypeError)
                names.append(arg.name)
            return A.Sensor(name, tuple(names), pos)
        known = ", ".join((*MATH_FUNCTIONS, *A.SENSORS))
        _fail(f"unknown function '{name}'; expected one of {known}", _tpos(fn), DslTypeError)

    def start(self, meta: Any, ch: list) -> list:
        return ch


def _shallow(expr: A.Expr, meta: Any) -> None:
    if A.depth(expr) > MAX_DEPTH:
        _fail(f"expression nested too deeply (the limit is {MAX_DEPTH} levels)", _pos(meta))


# --- fast checks before lark ---------------------------------------------------------

def parse(text: str, filename: str = "<string>") -> A.Module:
    """Parse gpdsl source into a :class:`Module` (raises :class:`DslError`)."""
    too_large = size_error(text)
    if too_large is not None:
        raise DslSyntaxError(too_large, filename)
    bad = bad_break(text)
    if bad is not None:
        raise DslSyntaxError.at(bad[0], bad[1], filename, text)
    deep = depth_overflow(text)
    if deep is not None:
        raise DslSyntaxError.at(
            f"expression nested too deeply (the limit is {MAX_DEPTH} levels)", deep,
            filename, text)
    with _gc_paused():
        return _parse(text, filename)


@contextlib.contextmanager
def _gc_paused() -> Iterator[None]:
    """No cyclic garbage collection while parsing: a parse allocates millions of
    objects and frees almost none, so each full collection rescans everything
    allocated so far and parse time grew faster than the file (0.09 ms a line at
    1,000 lines, 0.14 at 40,000); nothing is lost, the next collection finds it."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _parse(text: str, filename: str) -> A.Module:
    try:
        tree = grammar().parse(text)
    except UnexpectedInput as err:
        message, pos = syntax_error(err, text, grammar())
        raise DslSyntaxError.at(message, pos, filename, text) from None
    except RecursionError:  # pragma: no cover - lark's LALR parser is iterative
        raise DslSyntaxError("program is nested too deeply", filename, 1, 1) from None
    try:
        items = _ToAst().transform(tree)
    except VisitError as err:
        exc = err.orig_exc
        if isinstance(exc, _Located):
            raise exc.cls.at(exc.message, exc.pos, filename, text) from None
        raise
    except _Located as exc:  # pragma: no cover - lark wraps, but be safe
        raise exc.cls.at(exc.message, exc.pos, filename, text) from None
    if not items:
        raise DslSyntaxError.at(
            "empty program: expected a creature, controller or sequence declaration",
            error_pos(UnexpectedEOF([]), text), filename, text,
        )
    decls = _resolve_sequences(items, filename, text)
    module = A.Module(tuple(decls), filename=filename, source=text)
    return attach_comments(module, text)


def _resolve_sequences(items: list, filename: str, text: str) -> list[A.Decl]:
    """Sequences' commands to op-codes. Every bad command of every sequence is
    reported at once, in file order, as the checker reports its errors."""
    creatures = {d.name: d for d in items if isinstance(d, A.Creature)}
    tables: dict[str, A.OpTable] = {}  # one per creature, however many sequences
    decls: list[A.Decl] = []
    errors: list[DslError] = []
    for d in items:
        if not (isinstance(d, tuple) and d[0] == "sequence"):
            decls.append(d)
            continue
        _, name, cname, every, commands, pos, cpos = d
        creature = creatures.get(cname)
        if creature is None:
            close = difflib.get_close_matches(cname, list(creatures), n=1)
            errors.append(DslTypeError.at(
                f"unknown creature '{cname}'"
                + (f"; did you mean '{close[0]}'?" if close else "")
                + " (a sequence's creature must be declared in the same file)",
                cpos, filename, text))
            continue
        if cname not in tables:
            tables[cname] = A.OpTable.of(creature)
        table = tables[cname]
        codes = []
        for cmd in commands:
            if cmd is None:
                codes.append(table.nop)
                continue
            comp, state, cmd_pos = cmd
            code = table.code(comp, state)
            if code is None:
                errors.append(DslTypeError.at(_bad_command(table, cname, comp, state),
                                              cmd_pos, filename, text))
                continue
            codes.append(code)
        decls.append(A.Sequence(name, cname, table, tuple(codes), every, pos=pos))
    if errors:
        errors.sort(key=lambda e: (e.line, e.column))
        errors[0].others = errors[1:]
        raise errors[0]
    return decls


def _bad_command(table: A.OpTable, cname: str, comp: str, state: str) -> str:
    parts = {c.component: c.kind for c in table.commands}
    if comp in parts:
        states = A.STATES[parts[comp]]
        close = difflib.get_close_matches(state, list(states), n=1)
        return (f"{parts[comp]} '{comp}' has no state '{state}'"
                + (f"; did you mean '{close[0]}'?" if close else "")
                + f" (its states: {', '.join(states)})")
    close = difflib.get_close_matches(comp, sorted(parts), n=1)
    return (f"'{comp}' is not an active component of creature '{cname}'"
            + (f"; did you mean '{close[0]}'?" if close else "")
            + (f" (expected one of {', '.join(sorted(parts))})" if parts else ""))


def load(path: str | os.PathLike[str]) -> A.Module:
    """Read and parse a file (UTF-8, with or without a byte-order mark). Non-UTF-8
    bytes are a :class:`DslSyntaxError`."""
    return parse(read_source(path), filename=os.fspath(path))


def read_source(path: str | os.PathLike[str]) -> str:
    """A program file's text, read as :func:`load` reads it (a file that cannot be
    read is a :class:`DslError`, one too large or not UTF-8 a
    :class:`DslSyntaxError`)."""
    name = os.fspath(path)
    try:
        with open(name, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            if size > MAX_SOURCE_BYTES:  # refuse before reading gigabytes
                raise DslSyntaxError(too_large(size), name)
            data = f.read(MAX_SOURCE_BYTES + 1)
    except OSError as err:
        raise DslError(f"cannot read file: {err.strerror or err}", name, 0, 0) from None
    if len(data) > MAX_SOURCE_BYTES:  # it grew while being read, or is no regular file
        raise DslSyntaxError(too_large(len(data), exact=False), name)
    return decode_source(data, name)


def decode_source(data: bytes, name: str) -> str:
    """Program text from bytes (UTF-8, a byte-order mark dropped; anything else a
    :class:`DslSyntaxError` at the first bad byte)."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        before = data[: err.start]
        line = before.count(b"\n") + 1
        col = err.start - (before.rfind(b"\n") + 1) + 1
        raise DslSyntaxError(
            f"file is not UTF-8 text (byte 0x{data[err.start]:02x} at offset {err.start})",
            name, line, col,
        ) from None
    # Some Windows editors start UTF-8 files with a byte-order mark; it is no
    # character of the program (editors do not show it, so columns skip it).
    return text.removeprefix("\ufeff")

