"""Semantics-preserving rewriting, to make evolved programs readable.

Evolved trees are full of introns: ``x - x``, ``if true then a else b``,
``not not c``, arithmetic on constants. :func:`simplify` removes them.

Every rule is valid under :mod:`gpdsl.semantics`, where every ``Num`` value is
finite (sensors are sanitised when read): that is what makes ``x - x -> 0``,
``x / x -> 1`` (``0 / 0`` is protected to ``1``), ``x >= x -> true`` and
``not (a < b) -> a >= b`` exact. Constants fold with the very functions the
interpreter calls. A rewrite may change the sign of a zero (``x + 0 -> x``
turns ``-0.0 + 0.0 = 0.0`` into ``-0.0``), which nothing can observe: every
operator and every actuator treats ``-0.0`` and ``0.0`` alike (``x / -0.0`` is
protected to ``1`` too), so values agree under ``==``.

Each rule makes the tree strictly smaller, so :func:`simplify` terminates and
never grows a tree. It works bottom-up (:func:`gpdsl.syntax.ast.fold`, no
recursion) and rewrites each node until no rule applies; rules only build a
new node *on top of* already simplified subtrees, so the result is a normal
form and ``simplify`` is idempotent.

:func:`simplify_controller` does the same for a whole controller and its
shared subexpressions (``let``): it simplifies each let body, inlines a let
whose body is a constant, a sensor or another reference (its references cost
no more than it) or that is used only once, and drops the lets nobody uses.
A reference is exact to replace by its let's body: lets are pure, and every
reference of one tick reads the same value. Counting a let's body once, the
controller never grows either.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import replace as _replace
from typing import TypeGuard, TypeVar

from gpdsl import semantics as S
from gpdsl.syntax import ast as A

__all__ = ["simplify", "simplify_controller"]

_S = TypeVar("_S", A.Let, A.Assign)

_NEGATED = {">": "<=", ">=": "<", "<": ">=", "<=": ">"}


def _same(a: A.Expr, b: A.Expr) -> bool:
    # Cached structural hashes make the common unequal case O(1).
    return a is b or (hash(a) == hash(b) and a == b)


def _num(e: A.Expr, *values: float) -> bool:
    """Is ``e`` a Num constant equal (==, so either zero) to one of ``values``?"""
    return isinstance(e, A.Num) and e.value in values


def _const(e: A.Expr) -> TypeGuard[A.Num | A.Bool]:
    return isinstance(e, (A.Num, A.Bool))


def _is_not(e: A.Expr, of: A.Expr) -> bool:
    return isinstance(e, A.Unary) and e.op == "not" and _same(e.operand, of)


def _constant(value: float | bool) -> A.Expr:
    return A.Bool(value) if isinstance(value, bool) else A.Num(value)


def _unary(n: A.Unary) -> A.Expr:
    x = n.operand
    if _const(x):
        return _constant(S.UNARY[n.op](x.value))
    if isinstance(x, A.Unary) and x.op == n.op and n.op in ("-", "not"):
        return x.operand  # - - x, not not x
    if n.op == "not" and isinstance(x, A.Binary) and x.op in _NEGATED:
        return A.Binary(_NEGATED[x.op], x.left, x.right, n.pos)  # no NaN: exact
    if n.op == "-" and isinstance(x, A.Binary) and x.op == "-":
        return A.Binary("-", x.right, x.left, n.pos)  # -(a - b) = b - a
    return n


def _arith(n: A.Binary) -> A.Expr:
    op, a, b = n.op, n.left, n.right
    # The operand of a negated side (``-x``), or None.
    neg_a = a.operand if isinstance(a, A.Unary) and a.op == "-" else None
    neg_b = b.operand if isinstance(b, A.Unary) and b.op == "-" else None
    if op == "+":
        if _num(b, 0.0):
            return a
        if _num(a, 0.0):
            return b
        if neg_b is not None:
            return A.Binary("-", a, neg_b, n.pos)
        if neg_a is not None:
            return A.Binary("-", b, neg_a, n.pos)
    elif op == "-":
        if _same(a, b):
            return A.Num(0.0)
        if _num(b, 0.0):
            return a
        if _num(a, 0.0):
            return A.Unary("-", b, n.pos)
        if neg_b is not None:
            return A.Binary("+", a, neg_b, n.pos)
    elif op == "*":
        if _num(b, 1.0):
            return a
        if _num(a, 1.0):
            return b
        if _num(a, 0.0) or _num(b, 0.0):
            return A.Num(0.0)  # finite * 0 is a zero
        if _num(b, -1.0):
            return A.Unary("-", a, n.pos)
        if _num(a, -1.0):
            return A.Unary("-", b, n.pos)
        if neg_a is not None and neg_b is not None:
            return A.Binary("*", neg_a, neg_b, n.pos)
    elif op == "/":
        if _same(a, b):
            return A.Num(1.0)  # x / x = 1, and 0 / 0 is protected to 1
        if _num(b, 1.0):
            return a
        if _num(b, -1.0):
            return A.Unary("-", a, n.pos)
    elif op == "**":
        if _num(b, 1.0):
            return a
        if _num(b, 0.0) or _num(a, 1.0):
            return A.Num(1.0)  # x ** 0 = 1 ** y = 1
    return n


def _compare(n: A.Binary) -> A.Expr:
    if _same(n.left, n.right):
        return A.Bool(n.op in (">=", "<="))  # finite values: x >= x, not x > x
    return n


def _logic(n: A.Binary) -> A.Expr:
    op, a, b = n.op, n.left, n.right
    for x, y in ((a, b), (b, a)):
        if isinstance(y, A.Bool):
            if op == "and":
                return x if y.value else y
            if op == "or":
                return y if y.value else x
            return A.Unary("not", x, n.pos) if y.value else x  # xor
        if _is_not(y, x):  # x op not x
            return A.Bool(op != "and")
    if _same(a, b):
        return A.Bool(False) if op == "xor" else a
    return n


def _if(n: A.If) -> A.Expr:
    c, t, e = n.cond, n.then, n.orelse
    if isinstance(c, A.Bool):
        return t if c.value else e
    if _same(t, e):
        return t
    if isinstance(c, A.Unary) and c.op == "not":
        return A.If(c.operand, e, t, n.pos)
    if isinstance(t, A.Bool):
        if isinstance(e, A.Bool):  # t != e here
            return c if t.value else A.Unary("not", c, n.pos)
        if t.value:
            return A.Binary("or", c, e, n.pos)
    if isinstance(e, A.Bool) and not e.value:
        return A.Binary("and", c, t, n.pos)
    # Dead branches: under ``if c``, an inner ``if c`` always goes the same way.
    if isinstance(t, A.If) and _same(t.cond, c):
        return A.If(c, t.then, e, n.pos)
    if isinstance(e, A.If) and _same(e.cond, c):
        return A.If(c, t, e.orelse, n.pos)
    return n


def _rewrite(node: A.Expr) -> A.Expr:
    """One rule at the root of ``node`` (whose children are simplified), or ``node``."""
    if isinstance(node, A.Unary):
        return _unary(node)
    if isinstance(node, A.Binary):
        left, right = node.left, node.right
        if _const(left) and _const(right):
            return _constant(S.BINARY[node.op](left.value, right.value))
        if node.op in A.ARITH_OPS:
            return _arith(node)
        if node.op in A.COMPARE_OPS:
            return _compare(node)
        return _logic(node)
    if isinstance(node, A.If):
        return _if(node)
    return node


def _step(node: A.Expr, kids: list[A.Expr]) -> A.Expr:
    if any(k is not old for k, old in zip(kids, node.children)):
        node = node.with_children(tuple(kids))
    while True:
        new = _rewrite(node)
        if new is node:
            return node
        node = new  # strictly smaller, so this loop ends


def simplify(tree: A.Expr) -> A.Expr:
    """An equivalent tree, never larger: ``interpret(simplify(t), s) ==
    interpret(t, s)`` for every sensor state ``s``, and ``simplify`` is idempotent."""
    return A.fold(tree, _step)


def _cheap(body: A.Expr) -> bool:
    """A body no larger than a reference to it: inlining it everywhere is free."""
    return not body.children


def simplify_controller(ctl: A.Controller) -> A.Controller:
    """``ctl`` with every let body and tree simplified, cheap lets and lets used
    once inlined, unused lets removed (see the module notes). Idempotent; the
    trees compute the same values in every sensor state. Comments and
    positions of the statements kept stay with them."""
    env: dict[str, A.Expr] = {}  # inlined lets -> their (simplified) bodies
    lets: list[A.Let] = []
    for lt in ctl.lets:
        body = simplify(A.substitute(lt.expr, env))
        if _cheap(body):
            env[lt.name] = body
        else:
            lets.append(lt if body is lt.expr else _with_expr(lt, body))
    assigns = [_with_expr(a, simplify(A.substitute(a.expr, env))) for a in ctl.assigns]
    while True:
        stmts: tuple[A.Let | A.Assign, ...] = (*lets, *assigns)
        uses = Counter(r.name for st in stmts for r in A.refs(st.expr))
        once = next((lt for lt in reversed(lets) if uses[lt.name] <= 1), None)
        if once is None:
            break
        # The last such let first: its one user is a tree or a later let.
        lets.remove(once)
        if uses[once.name]:
            sub = {once.name: once.expr}
            lets = [_with_expr(lt, simplify(A.substitute(lt.expr, sub))) for lt in lets]
            assigns = [_with_expr(a, simplify(A.substitute(a.expr, sub))) for a in assigns]
    return _replace(ctl, lets=tuple(lets), assigns=tuple(assigns))


def _with_expr(st: _S, expr: A.Expr) -> _S:
    return st if st.expr is expr else _replace(st, expr=expr)
