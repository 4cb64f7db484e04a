"""Bare names in a controller: references to its lets, resolved once it is parsed.

The grammar reads every bare name in an expression as one rule (``NAME ->
ref``), so that it stays LALR(1) next to call arguments; the parser keeps it
as a :class:`BareName` until it knows where it stands. As a sensor's argument
(``angle(fl_hip)``) it names a part; anywhere else it refers to a let, and
:func:`resolve_lets` binds it, when the controller's statements are all known,
to a :class:`~gpdsl.syntax.ast.Ref` typed like its let's body.

A statement sees the lets above it, in source order: a let cannot use itself
or a later let, so lets never form a cycle. Every mistake is a
:class:`ScopeError` at the name, which the parser reports as a type error at
its file, line and column.
"""

from __future__ import annotations

import difflib
from typing import Any

from gpdsl.errors import Pos
from gpdsl.syntax import ast as A

__all__ = ["BareName", "ScopeError", "resolve_lets"]


class BareName(A.Expr):
    """A bare name while its controller is still being parsed. Never escapes the
    parser: it is a part name or a :class:`~gpdsl.syntax.ast.Ref` by the end."""

    __slots__ = ("name", "pos", "bare", "_hash")

    def __init__(self, name: str, pos: Pos | None, bare: bool = True) -> None:
        self.name = name
        self.pos = pos
        #: not inside parentheses: ``angle((x))`` reads an expression, no part
        self.bare = bare
        self._hash = None

    def _label(self) -> tuple[Any, ...]:
        return ("Name", self.name)


class ScopeError(Exception):
    """A name that is not a let in scope, or a let defined twice."""

    def __init__(self, message: str, pos: Pos | None) -> None:
        super().__init__(message)
        self.message = message
        self.pos = pos


def resolve_lets(statements: list[A.Let | A.Assign]
                 ) -> tuple[tuple[A.Let, ...], tuple[A.Assign, ...]]:
    """A controller's statements, in source order, split into its lets and its
    assignments, every bare name turned into a reference to the let it names.
    Raises :class:`ScopeError` at the first mistake."""
    scope: dict[str, A.Let] = {}
    later = {st.name: st for st in reversed(statements) if isinstance(st, A.Let)}
    lets: list[A.Let] = []
    assigns: list[A.Assign] = []
    for st in statements:
        if isinstance(st, A.Let):
            if st.name in scope:
                first = scope[st.name]
                line = f" on line {first.pos.line}" if first.pos else ""
                raise ScopeError(f"duplicate let '{st.name}': already defined{line}", st.pos)
            body = _resolve(st.expr, scope, later, st.name)
            st = A.Let(st.name, body, pos=st.pos)
            scope[st.name] = st
            lets.append(st)
        else:
            body = _resolve(st.expr, scope, later, None)
            assigns.append(st if body is st.expr else A.Assign(st.target, body, pos=st.pos))
    return tuple(lets), tuple(assigns)


def _resolve(tree: A.Expr, scope: dict[str, A.Let], later: dict[str, A.Let],
             defining: str | None) -> A.Expr:
    """``tree`` with its bare names bound to the lets of ``scope`` (iterative; a
    tree without bare names comes back as it is)."""
    if not any(isinstance(n, BareName) for _, n in A.walk(tree)):
        return tree

    def step(node: A.Expr, kids: list[A.Expr]) -> A.Expr:
        if isinstance(node, BareName):
            found = scope.get(node.name)
            if found is None:
                raise ScopeError(_unbound(node.name, scope, later, defining), node.pos)
            return A.Ref(node.name, found.expr.type, node.pos)
        if any(k is not c for k, c in zip(kids, node.children)):
            return node.with_children(tuple(kids))
        return node

    return A.fold(tree, step)


def _unbound(name: str, scope: dict[str, A.Let], later: dict[str, A.Let],
             defining: str | None) -> str:
    if name == defining:
        return (f"let '{name}' uses itself; a let may use only the lets defined above it "
                "(there are no recursive lets)")
    if name in later:
        at = later[name].pos
        line = f" (on line {at.line})" if at else ""
        return (f"'{name}' is used before its let{line}; a name must be defined by a "
                "'let' above its first use")
    close = difflib.get_close_matches(name, list(scope), n=1)
    if close:
        return f"unknown name '{name}'; did you mean '{close[0]}'?"
    return (f"unknown name '{name}': a bare name must be a let of this controller, "
            "defined above its use; read a part with contact(bone), angle(joint) or "
            "elevation(bone)")
