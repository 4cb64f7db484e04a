"""Genetic operators over shared subexpressions (``let``), in the style of
Koza's automatically defined functions (1994) without arguments.

A tree controller's lets are subexpressions every tree (and every later let)
may read by name, computed once per control tick. These operators create,
remove, exchange and re-aim them, so that evolution can find a condition once
(a trot's ``angle(fl_hip) < -90``) and let all eight trees use it:

* :func:`encapsulate` names a random subtree: it becomes a new let, and it and
  every equal subtree that can see the let are replaced by a reference;
* :func:`inline` replaces a random reference by its let's body, dropping the
  let once nothing uses it;
* :func:`let_crossover` exchanges let bodies of one type between two parents,
  or crosses a subtree of one with a subtree of the other;
* :func:`repoint` points a random reference at another let of its type;
* :func:`point_mutate` is :func:`gpdsl.genome.tree.mutate_controller` that
  also turns a terminal into a reference (or a reference to another let);
* :func:`subtree_mutate` grows a random subtree whose terminals include the
  references in scope (:func:`gpdsl.genome.generate.random_tree`).

**How to call them.** Each is a pure function of its parent(s), an explicit
``numpy.random.Generator`` and :class:`~gpdsl.genome.limits.Limits`, and returns
new controller(s) with the parents' names, creature and ``every``, without
comments or positions; the parents are never modified (ASTs are immutable).
When an operator has nothing to work on (no reference to inline, no let of a
matching type) it returns its parent itself. Draws are made in a fixed order,
so one seed gives one child. An evolution engine would apply one of them to a
child with some probability after crossover and mutation, e.g.::

    rng = np.random.default_rng(seed)
    child = encapsulate(parent, creature, rng, limits)
    bro, sis = let_crossover(mom, dad, rng, limits)

These are not wired into :mod:`gpdsl.evolution`; an option there is to come.

**Scope.** Let ``j`` sees lets ``0 .. j-1``; every tree sees all lets. Every
operator keeps each reference inside its statement's scope, with the type of
its let, so a well-typed parent gives a well-typed child, with no name used
before its let and none left dangling.

**Limits** (see :mod:`gpdsl.genome.limits`): each let body is bounded like a
tree, and a reference is one node where it is used. An operator whose child
would break a limit (an inlined body that makes a tree too deep) returns the
parent instead, as the other operators do; and a controller gets at most
``max_lets`` lets (:data:`MAX_LETS` by default).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from gpdsl.genome.generate import random_tree
from gpdsl.genome.limits import DEFAULT_LIMITS, Limits, controller_fits, tree_fits
# Shared with the tree operators rather than copied: the pre-order index of a
# tree and a node's path (linear on deep trees, where walking paths would be
# quadratic), one node's point mutation and the creature's parts by kind.
from gpdsl.genome.tree import _index, _mutate_node, _parts, _path, cross_trees
from gpdsl.syntax import ast as A
from gpdsl.syntax.ast import Type
from gpdsl.syntax.prescan import KEYWORDS

__all__ = ["encapsulate", "inline", "let_crossover", "repoint", "point_mutate",
           "subtree_mutate", "scope_ok", "MAX_LETS"]

#: Most lets :func:`encapsulate` gives a controller.
MAX_LETS = 8


# --- statements and scopes ---------------------------------------------------------

def _exprs(ctl: A.Controller) -> list[A.Expr]:
    """The controller's statements as one list: the let bodies, then the trees."""
    return [*(lt.expr for lt in ctl.lets), *(a.expr for a in ctl.assigns)]


def _visible(ctl: A.Controller, s: int) -> list[A.Ref]:
    """References statement ``s`` (of :func:`_exprs`) may hold: the lets above it."""
    return [A.Ref(lt.name, lt.expr.type) for lt in ctl.lets[:min(s, len(ctl.lets))]]


def _make(ctl: A.Controller, lets: list[tuple[str, A.Expr]], trees: list[A.Expr]
          ) -> A.Controller:
    """A controller like ``ctl`` (name, creature, ``every``, components) with these
    lets (name, body) and these trees, in ``ctl``'s component order."""
    return A.Controller(ctl.name, ctl.creature,
                        tuple(A.Assign(a.target, t) for a, t in zip(ctl.assigns, trees)),
                        ctl.every, tuple(A.Let(n, e) for n, e in lets))


def _rebuild(ctl: A.Controller, exprs: list[A.Expr]) -> A.Controller:
    """``ctl`` with new statement bodies (as :func:`_exprs` lists them)."""
    n = len(ctl.lets)
    return _make(ctl, [(lt.name, e) for lt, e in zip(ctl.lets, exprs)], exprs[n:])


def _kept(parent: A.Controller, child: A.Controller, limits: Limits) -> A.Controller:
    """The limits rule: a child over the limits is replaced by its parent."""
    return child if controller_fits(child, limits) or not controller_fits(parent, limits) \
        else parent


def scope_ok(ctl: A.Controller) -> bool:
    """Whether every reference names a let above it (any let, in a tree) of its
    type, and no two lets share a name: the invariant every operator keeps."""
    seen: dict[str, Type] = {}
    for lt in ctl.lets:
        if lt.name in seen or not _refs_in(lt.expr, seen):
            return False
        seen[lt.name] = lt.expr.type
    return all(_refs_in(a.expr, seen) for a in ctl.assigns)


def _refs_in(tree: A.Expr, scope: dict[str, Type]) -> bool:
    return all(scope.get(r.name) is r.type for r in A.refs(tree))


def _uses(exprs: list[A.Expr]) -> set[str]:
    return {r.name for e in exprs for r in A.refs(e)}


def _draw_node(exprs: list[A.Expr], rng: np.random.Generator,
               keep: Callable[[A.Expr], bool]) -> tuple[int, int, list] | None:
    """A node drawn uniformly among those of every statement that ``keep`` accepts:
    ``(statement, node index, index of that statement)``, or None."""
    indexes = [_index(e) for e in exprs]
    found = [(s, k) for s, ix in enumerate(indexes) for k, node in enumerate(ix[0])
             if keep(node)]
    if not found:
        return None
    s, k = found[int(rng.integers(len(found)))]
    return s, k, list(indexes[s])


def _fresh(ctl: A.Controller, creature: A.Creature) -> str:
    """A let name no let, part or reserved word has: ``shared0``, ``shared1``..."""
    taken = {lt.name for lt in ctl.lets} | {
        getattr(p, "name", "") for p in creature.body} | KEYWORDS
    k = 0
    while f"shared{k}" in taken:
        k += 1
    return f"shared{k}"


# --- encapsulate and inline -----------------------------------------------------------

def encapsulate(ctl: A.Controller, creature: A.Creature, rng: np.random.Generator,
                limits: Limits = DEFAULT_LIMITS, max_lets: int = MAX_LETS) -> A.Controller:
    """A new let named ``sharedK`` for a subtree drawn uniformly among the function
    nodes of all statements; that subtree, and every subtree equal to it in the
    statements that can see the new let, become references to it.

    A subtree of a tree gives a let after the others; a subtree of let ``j`` a
    let just before ``j`` (it may read only what ``j`` reads). The values
    computed are unchanged. Returns ``ctl`` when it has no function node or
    already ``max_lets`` lets."""
    if len(ctl.lets) >= max_lets:
        return ctl
    exprs = _exprs(ctl)
    drawn = _draw_node(exprs, rng, lambda node: bool(node.children))
    if drawn is None:
        return ctl
    s, k, (nodes, parent, slot, types) = drawn
    sub = nodes[k]
    name = _fresh(ctl, creature)
    ref = A.Ref(name, types[k])
    at = s if s < len(ctl.lets) else len(ctl.lets)  # where the new let goes
    new = list(exprs)
    new[s] = A.replace(exprs[s], _path(parent, slot, k), ref)
    for i in range(at, len(new)):  # the statements that see the new let
        new[i] = _replace_equal(new[i], sub, ref)
    n = len(ctl.lets)
    lets = [(lt.name, e) for lt, e in zip(ctl.lets, new)]
    lets.insert(at, (name, sub))
    child = _make(ctl, lets, new[n:])
    return _kept(ctl, child, limits)


def _replace_equal(tree: A.Expr, sub: A.Expr, ref: A.Ref) -> A.Expr:
    """``tree`` with every subtree equal to ``sub`` replaced by ``ref`` (iterative;
    cached hashes make the unequal case cheap)."""
    target = hash(sub)

    def step(node: A.Expr, kids: list[A.Expr]) -> A.Expr:
        if hash(node) == target and node == sub:
            return ref
        if any(k is not c for k, c in zip(kids, node.children)):
            return node.with_children(tuple(kids))
        return node

    return A.fold(tree, step)


def inline(ctl: A.Controller, rng: np.random.Generator,
           limits: Limits = DEFAULT_LIMITS) -> A.Controller:
    """A reference drawn uniformly among all of them replaced by its let's body;
    the let is dropped when nothing uses it any more. The values computed are
    unchanged. Returns ``ctl`` when it has no reference, or when the inlined
    body would take its statement over the limits."""
    exprs = _exprs(ctl)
    drawn = _draw_node(exprs, rng, lambda node: isinstance(node, A.Ref))
    if drawn is None:
        return ctl
    s, k, (nodes, parent, slot, _) = drawn
    ref = nodes[k]
    assert isinstance(ref, A.Ref)
    new = list(exprs)
    new[s] = A.replace(exprs[s], _path(parent, slot, k), ctl.let(ref.name).expr)
    if not tree_fits(new[s], limits) and tree_fits(exprs[s], limits):
        return ctl
    n = len(ctl.lets)
    lets = [(lt.name, e) for lt, e in zip(ctl.lets, new)]
    if ref.name not in _uses(new):  # its last use: the let goes too
        lets = [(name, e) for name, e in lets if name != ref.name]
    return _kept(ctl, _make(ctl, lets, new[n:]), limits)


# --- crossover of lets -------------------------------------------------------------------

def let_crossover(mom: A.Controller, dad: A.Controller, rng: np.random.Generator,
                  limits: Limits = DEFAULT_LIMITS) -> tuple[A.Controller, A.Controller]:
    """``(bro, sis)``: a let of ``mom`` drawn uniformly and a let of ``dad`` of the
    same type drawn uniformly exchange their bodies (probability 1/2) or cross
    a subtree each (:func:`gpdsl.genome.tree.cross_trees`, which never cuts the
    root). ``bro`` is mom with the new body in her let, ``sis`` dad with his;
    a body that would read a let its new place cannot see (or of another
    type), or break the limits, stays as it was. Returns the parents when
    either has no let or dad has none of the type drawn; raises ``ValueError``
    for parents of different creatures."""
    if mom.creature != dad.creature:
        raise ValueError(f"cannot cross the lets of controller '{mom.name}' (for creature "
                         f"'{mom.creature}') with those of '{dad.name}' (for creature "
                         f"'{dad.creature}'): their sensors name different bodies")
    if not mom.lets or not dad.lets:
        return mom, dad
    j = int(rng.integers(len(mom.lets)))
    lm = mom.lets[j]
    want = lm.expr.type
    same = [i for i, ld in enumerate(dad.lets) if ld.expr.type is want]
    if not same:
        return mom, dad
    i = same[int(rng.integers(len(same)))]
    ld = dad.lets[i]
    if rng.random() < 0.5:
        to_m, to_d = ld.expr, lm.expr
    else:
        to_m, to_d = cross_trees(lm.expr, ld.expr, rng, limits)
    return _put(mom, j, to_m, limits), _put(dad, i, to_d, limits)


def _put(ctl: A.Controller, j: int, body: A.Expr, limits: Limits) -> A.Controller:
    """``ctl`` with let ``j``'s body replaced by ``body`` if that is in scope there
    and within the limits, else ``ctl``."""
    scope = {lt.name: lt.expr.type for lt in ctl.lets[:j]}
    if body is ctl.lets[j].expr or not _refs_in(body, scope) or not tree_fits(body, limits):
        return ctl
    exprs = _exprs(ctl)
    exprs[j] = body
    return _rebuild(ctl, exprs)


# --- references and mutation ----------------------------------------------------------------

def repoint(ctl: A.Controller, rng: np.random.Generator) -> A.Controller:
    """A reference drawn uniformly among those that have another let of their
    type in scope, pointed at one of those drawn uniformly. Size and depth are
    unchanged; a let nothing reads any more stays (the simplifier drops it).
    Returns ``ctl`` when no reference has anywhere else to point."""
    exprs = _exprs(ctl)
    scopes = [_visible(ctl, s) for s in range(len(exprs))]
    options: list[tuple[int, int, list[A.Ref]]] = []
    indexes = [_index(e) for e in exprs]
    for s, (nodes, _, _, _) in enumerate(indexes):
        for k, node in enumerate(nodes):
            if isinstance(node, A.Ref):
                alts = [r for r in scopes[s] if r.type is node.type and r.name != node.name]
                if alts:
                    options.append((s, k, alts))
    if not options:
        return ctl
    s, k, alts = options[int(rng.integers(len(options)))]
    nodes, parent, slot, _ = indexes[s]
    exprs[s] = A.replace(exprs[s], _path(parent, slot, k), alts[int(rng.integers(len(alts)))])
    return _rebuild(ctl, exprs)


def point_mutate(ctl: A.Controller, creature: A.Creature, rng: np.random.Generator,
                 p_mut: float, limits: Limits = DEFAULT_LIMITS) -> A.Controller:
    """Node-wise mutation of every statement (the let bodies first), each node
    with probability ``p_mut``, as :func:`gpdsl.genome.tree.mutate_tree` does,
    except that references take part: a reference points to another let of its
    type in scope (if there is one), and a terminal (constant or sensor) with
    such lets in scope becomes a reference to one of them with probability 1/2
    (else it mutates as a terminal does). Size and depth are unchanged."""
    if not 0.0 <= p_mut <= 1.0:
        raise ValueError(f"p_mut must be a probability between 0 and 1, found {p_mut!r}")
    parts = _parts(creature)
    exprs = _exprs(ctl)
    out = []
    for s, tree in enumerate(exprs):
        scope = _visible(ctl, s)
        hits = rng.random(A.size(tree)) < p_mut  # one draw per node, in post-order
        if not hits.any():
            out.append(tree)
            continue
        counter = [0]

        def step(node: A.Expr, kids: list[A.Expr], hits: np.ndarray = hits,
                 scope: list[A.Ref] = scope, counter: list[int] = counter) -> A.Expr:
            k = counter[0]
            counter[0] = k + 1
            if any(new is not old for new, old in zip(kids, node.children)):
                node = node.with_children(tuple(kids))
            return _mutate_one(node, rng, parts, scope) if hits[k] else node

        out.append(A.fold(tree, step))
    return _kept(ctl, _rebuild(ctl, out), limits)


def _mutate_one(node: A.Expr, rng: np.random.Generator, parts: dict[str, tuple[str, ...]],
                scope: list[A.Ref]) -> A.Expr:
    if node.children:
        return _mutate_node(node, rng, parts)
    same = [r for r in scope if r.type is node.type and r != node]
    if isinstance(node, A.Ref):
        return same[int(rng.integers(len(same)))] if same else node
    if same and rng.random() < 0.5:
        return same[int(rng.integers(len(same)))]
    return _mutate_node(node, rng, parts)


def subtree_mutate(ctl: A.Controller, creature: A.Creature, rng: np.random.Generator,
                   limits: Limits = DEFAULT_LIMITS, max_depth: int = 4) -> A.Controller:
    """A node drawn uniformly among all statements' nodes replaced by a random
    *grow* tree of its type, at most ``max_depth`` deep (drawn uniformly from
    1 .. max_depth), whose variable terminals are the sensors and the
    references in scope there. A child over the limits is replaced by ``ctl``."""
    if max_depth < 1:
        raise ValueError(f"max_depth must be at least 1, found {max_depth}")
    exprs = _exprs(ctl)
    drawn = _draw_node(exprs, rng, lambda node: True)
    if drawn is None:  # pragma: no cover - every statement has a node
        return ctl
    s, k, (nodes, parent, slot, types) = drawn
    depth = int(rng.integers(1, max_depth + 1))
    grown = random_tree(creature, types[k], rng, depth, "grow", limits,
                        refs=tuple(_visible(ctl, s)))
    exprs[s] = A.replace(exprs[s], _path(parent, slot, k), grown)
    return _kept(ctl, _rebuild(ctl, exprs), limits)
