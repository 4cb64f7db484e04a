"""Operators on the expression-tree genotype (seed chapter, 6.1.2 and 6.3.2).

A genotype is a :class:`~gpdsl.syntax.ast.Controller`: one strictly typed tree
per active component. Trees are immutable, so "parents are never modified"
holds by construction; children share every subtree they did not change with
their parents, and a child that is unchanged *is* its parent object (safe to
share, nothing can mutate it). Controllers returned are fresh objects with the
parent's name, creature and ``every``, without comments or source positions.

All randomness comes from the ``numpy.random.Generator`` passed in, drawn in a
fixed order (components in their controller's order, nodes in pre-order for
crossover and post-order for mutation), so the same seed gives the same
children. Every pass is iterative: trees may be thousands of levels deep.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from gpdsl.genome.generate import random_constant
from gpdsl.genome.limits import DEFAULT_LIMITS, Limits, tree_fits
from gpdsl.syntax import ast as A
from gpdsl.syntax.ast import Path, Type

__all__ = [
    "cross_trees", "cross_controllers", "crossover_points", "mutate_tree",
    "mutate_controller", "Cuts", "CHAPTER_CUTS", "lets_scope", "refs_fit",
]


@dataclass(frozen=True, slots=True)
class Cuts:
    """Where tree crossover may cut: the chapter's rule (the default) and three
    variants, each measured in ``docs/experiments.md``.

    ``root``
        The edge above the root is a cut point too. Cutting mom there grafts her
        whole tree into dad (and makes dad's subtree bro's whole tree), so the
        kind of a component's root can change, and a one-node tree takes part
        in crossover at all. The chapter's Figure 6.5 never cuts there.
    ``shared``
        Mom's cut is drawn among her edges whose type dad has an edge of, so a
        crossover gives up only when the two trees share no type at all (DEAP's
        ``cxOnePoint`` picks a common type first, too). The chapter draws mom's
        edge first and gives up when dad has none of its type.
    ``internal``
        Koza's bias (1992, 6.4): with this probability a cut is drawn among the
        internal (function) nodes, else among the leaves, for mom and then
        among dad's compatible edges; ``None`` draws uniformly over edges, as
        the chapter does. Uniform cuts land on a leaf about two times in three,
        which mostly swaps one constant or sensor for another.
    ``across``
        A component's tree may take its subtree from *any* of the other
        parent's trees (drawn uniformly, its own component included), not only
        from the same component's: a condition one tree found (a trot's
        ``angle(fl_hip) < -90``, shared by all eight of its trees) can spread to
        the others. Types still match, so children are well typed. The chapter's
        Algorithm 4 never mixes components.
    """

    root: bool = False
    shared: bool = False
    internal: float | None = None
    across: bool = False

    def __post_init__(self) -> None:
        if self.internal is not None and not 0.0 <= self.internal <= 1.0:
            raise ValueError(f"internal must be a probability or None, found "
                             f"{self.internal!r}")


#: The chapter's crossover points: any edge below the root, mom's first.
CHAPTER_CUTS = Cuts()


# --- crossover ------------------------------------------------------------------

def _index(tree: A.Expr) -> tuple[list[A.Expr], list[int], list[int], list[Type]]:
    """Pre-order nodes of ``tree`` with each node's parent index, its slot in the
    parent and its type. Paths are rebuilt only for the nodes picked, so deep
    trees cost linear time, not depth times size."""
    nodes: list[A.Expr] = []
    parent: list[int] = []
    slot: list[int] = []
    then_of: list[int] = []  # index of an If's then-branch, else -1
    stack: list[tuple[A.Expr, int, int]] = [(tree, -1, -1)]
    while stack:
        node, up, i = stack.pop()
        k = len(nodes)
        nodes.append(node)
        parent.append(up)
        slot.append(i)
        then_of.append(-1)
        if up >= 0 and i == 1 and isinstance(nodes[up], A.If):
            then_of[up] = k
        kids = node.children
        for j in range(len(kids) - 1, -1, -1):
            stack.append((kids[j], k, j))
    # An If's type is its then-branch's; children come after parents in
    # pre-order, so one backward pass types every node without recursion.
    types: list[Type] = [Type.NUM] * len(nodes)
    for k in range(len(nodes) - 1, -1, -1):
        t = then_of[k]
        types[k] = types[t] if t >= 0 else nodes[k].type
    return nodes, parent, slot, types


def _path(parent: list[int], slot: list[int], k: int) -> Path:
    steps: list[int] = []
    while parent[k] >= 0:
        steps.append(slot[k])
        k = parent[k]
    return tuple(reversed(steps))


def _pick(candidates: Sequence[int], nodes: list[A.Expr], rng: np.random.Generator,
          internal: float | None) -> int:
    """One of ``candidates`` (indices into ``nodes``): uniformly, or with Koza's
    bias towards internal nodes (see :class:`Cuts`)."""
    if internal is not None:
        inner = [k for k in candidates if nodes[k].children]
        if inner and len(inner) < len(candidates):
            if rng.random() < internal:
                candidates = inner
            else:
                candidates = [k for k in candidates if not nodes[k].children]
    return candidates[int(rng.integers(len(candidates)))]


def crossover_points(mom: A.Expr, dad: A.Expr, rng: np.random.Generator,
                     cuts: Cuts = CHAPTER_CUTS) -> tuple[Path, Path] | None:
    """The cut of :func:`cross_trees`: ``(mom_path, dad_path)``, or None.

    An *edge* is the link from a node to its parent, so every node but the root
    has one and is named by its (non-empty) path. With the chapter's cuts (the
    default) the root is never cut, as in Figure 6.5, which keeps every child's
    root, and so its type, that of its parent. First an edge of ``mom`` is drawn
    uniformly; then, among all edges of ``dad`` whose subtree has the same type
    as mom's, one is drawn uniformly. None when ``mom`` is a lone node (it has
    no edge) or ``dad`` has no compatible edge. ``cuts`` selects the variants
    of :class:`Cuts` (with ``root``, the root's path is ``()``).
    """
    m_nodes, m_parent, m_slot, m_types = _index(mom)
    if cuts == CHAPTER_CUTS:
        # The chapter's rule, drawn exactly as gpdsl 0.1 drew it (runs resume).
        if len(m_nodes) < 2:
            return None
        km = int(rng.integers(1, len(m_nodes)))
        want = m_types[km]
        _, d_parent, d_slot, d_types = _index(dad)
        compatible = [k for k in range(1, len(d_types)) if d_types[k] is want]
        if not compatible:
            return None
        kd = compatible[int(rng.integers(len(compatible)))]
        return _path(m_parent, m_slot, km), _path(d_parent, d_slot, kd)
    first = 0 if cuts.root else 1
    d_nodes, d_parent, d_slot, d_types = _index(dad)
    mine: Sequence[int] = range(first, len(m_nodes))
    if cuts.shared:
        theirs = set(d_types[first:])
        mine = [k for k in mine if m_types[k] in theirs]
    if not mine:
        return None
    km = _pick(mine, m_nodes, rng, cuts.internal)
    want = m_types[km]
    compatible = [k for k in range(first, len(d_types)) if d_types[k] is want]
    if not compatible:
        return None
    kd = _pick(compatible, d_nodes, rng, cuts.internal)
    return _path(m_parent, m_slot, km), _path(d_parent, d_slot, kd)


def cross_trees(mom: A.Expr, dad: A.Expr, rng: np.random.Generator,
                limits: Limits = DEFAULT_LIMITS, cuts: Cuts = CHAPTER_CUTS
                ) -> tuple[A.Expr, A.Expr]:
    """Typed one-point crossover of two trees (6.3.2, Figure 6.5): ``(bro, sis)``.

    The subtrees below the edges :func:`crossover_points` picks are swapped:
    ``bro`` is ``mom`` with dad's subtree grafted at mom's cut, ``sis`` is
    ``dad`` with mom's subtree at dad's cut. Both keep their parent's root type
    and are well typed whenever the parents are. When there is no compatible
    edge the children are the parents themselves (unchanged copies).

    A child over ``limits`` (depth or size) is replaced by its corresponding
    parent: ``bro`` by ``mom``, ``sis`` by ``dad``. ``cuts`` chooses where the
    trees may be cut (:class:`Cuts`).
    """
    cut = crossover_points(mom, dad, rng, cuts)
    if cut is None:
        return mom, dad
    pm, pd = cut
    sub_m, sub_d = A.get(mom, pm), A.get(dad, pd)
    bro = A.replace(mom, pm, sub_d)
    sis = A.replace(dad, pd, sub_m)
    return (bro if tree_fits(bro, limits) else mom,
            sis if tree_fits(sis, limits) else dad)


def _same_components(mom: A.Controller, dad: A.Controller) -> dict[str, A.Expr]:
    dad_trees = {a.target: a.expr for a in dad.assigns}
    mom_targets = [a.target for a in mom.assigns]
    if mom.creature != dad.creature or sorted(mom_targets) != sorted(dad_trees) \
            or len(dad_trees) != len(dad.assigns):
        raise ValueError(
            f"cannot cross controller '{mom.name}' (for creature '{mom.creature}', trees "
            f"{', '.join(mom_targets) or 'none'}) with controller '{dad.name}' (for creature "
            f"'{dad.creature}', trees {', '.join(a.target for a in dad.assigns) or 'none'}): "
            "crossover needs one tree per component in both")
    return dad_trees


def cross_controllers(mom: A.Controller, dad: A.Controller, rng: np.random.Generator,
                      limits: Limits = DEFAULT_LIMITS, cuts: Cuts = CHAPTER_CUTS
                      ) -> tuple[A.Controller, A.Controller]:
    """CrossControllers, the chapter's Algorithm 4: for each active component,
    :func:`cross_trees` of mom's and dad's trees *for that component only*
    (trees of different components are never mixed, unless ``cuts.across``).
    Components are taken in mom's order. ``bro`` has mom's name, ``every`` and
    component order, ``sis`` dad's. Raises ``ValueError`` when the parents do not have trees for the same
    components of the same creature.
    """
    dad_trees = _same_components(mom, dad)
    bro_trees: dict[str, A.Expr] = {}
    sis_trees: dict[str, A.Expr] = {}
    if cuts.across:
        # Each child's tree is crossed with a tree of the other parent drawn
        # among all its components: bro's first (mom's order), then sis's.
        within = dataclasses.replace(cuts, across=False)
        mom_list = [a.expr for a in mom.assigns]
        dad_list = [a.expr for a in dad.assigns]
        for a in mom.assigns:
            donor = dad_list[int(rng.integers(len(dad_list)))]
            bro_trees[a.target] = cross_trees(a.expr, donor, rng, limits, within)[0]
        for a in dad.assigns:
            donor = mom_list[int(rng.integers(len(mom_list)))]
            sis_trees[a.target] = cross_trees(a.expr, donor, rng, limits, within)[0]
    else:
        for a in mom.assigns:
            bro_trees[a.target], sis_trees[a.target] = cross_trees(
                a.expr, dad_trees[a.target], rng, limits, cuts)
    bro = A.Controller(mom.name, mom.creature,
                       _in_scope(mom, bro_trees), mom.every, mom.lets)
    sis = A.Controller(dad.name, dad.creature,
                       _in_scope(dad, sis_trees), dad.every, dad.lets)
    return bro, sis


def lets_scope(ctl: A.Controller) -> dict[str, Type]:
    """What a tree of ``ctl`` may refer to: each let's name and type."""
    return {lt.name: lt.expr.type for lt in ctl.lets}


def refs_fit(tree: A.Expr, scope: dict[str, Type]) -> bool:
    """Whether every reference of ``tree`` names a let of ``scope`` of its type."""
    return all(scope.get(r.name) is r.type for r in A.refs(tree))


def _in_scope(parent: A.Controller, trees: dict[str, A.Expr]) -> tuple[A.Assign, ...]:
    """A child's trees; one whose grafted subtree refers to a let the child (which
    keeps ``parent``'s lets) lacks is replaced by ``parent``'s tree, as a child
    over the limits is: crossover never leaves a reference dangling."""
    scope = lets_scope(parent)
    return tuple(A.Assign(a.target, trees[a.target]
                          if trees[a.target] is a.expr or refs_fit(trees[a.target], scope)
                          else a.expr)
                 for a in parent.assigns)


# --- mutation -------------------------------------------------------------------

def _other(options: tuple[str, ...], current: str, rng: np.random.Generator) -> str | None:
    rest = [o for o in options if o != current]
    return rest[int(rng.integers(len(rest)))] if rest else None


def _new_constant(old: float, rng: np.random.Generator) -> float:
    for _ in range(64):  # a repeat has probability < 1/400 per draw
        value = random_constant(rng)
        if value != old:
            return value
    return 0.0 if old != 0.0 else 1.0  # pragma: no cover - odds below 1e-160


def _mutate_node(node: A.Expr, rng: np.random.Generator,
                 parts: dict[str, tuple[str, ...]]) -> A.Expr:
    """One node's mutation (the five behaviours of 6.3.2); its children are kept."""
    if isinstance(node, A.Num):
        return A.Num(_new_constant(node.value, rng))
    if isinstance(node, A.Bool):
        return A.Bool(not node.value)
    if isinstance(node, A.Sensor):
        kinds = A.SENSOR_ARGS.get(node.kind, ())
        movable = [i for i, (arg, kind) in enumerate(zip(node.args, kinds))
                   if any(p != arg for p in parts[kind])]
        if not movable:
            return node  # the only bone (joint) of its kind: nowhere else to point
        i = movable[int(rng.integers(len(movable)))]
        args = list(node.args)
        new = _other(parts[kinds[i]], args[i], rng)
        assert new is not None
        args[i] = new
        return A.Sensor(node.kind, tuple(args))
    if isinstance(node, A.If):
        return A.If(node.cond, node.orelse, node.then)
    if isinstance(node, A.Ref):
        return node  # which lets exist is the controller's business, not the tree's
    if isinstance(node, A.Unary):
        family = A.UNARY_NUM_OPS if node.op in A.UNARY_NUM_OPS else A.UNARY_BOOL_OPS
        op = _other(family, node.op, rng)
        return node if op is None else A.Unary(op, node.operand)
    if isinstance(node, A.Binary):
        how = int(rng.integers(3))  # 0: new function, 1: swap operands, 2: both
        op = node.op
        if how != 1:
            new_op = _other(node.family, node.op, rng)
            assert new_op is not None  # every family has at least three members
            op = new_op
        if how == 0:
            return A.Binary(op, node.left, node.right)
        return A.Binary(op, node.right, node.left)
    raise TypeError(f"not an expression node: {type(node).__name__}")


def _parts(creature: A.Creature) -> dict[str, tuple[str, ...]]:
    return {
        "bone": tuple(b.name for b in creature.parts(A.Bone)),
        "joint": tuple(j.name for j in creature.parts(A.Joint)),
    }


def _mutate(tree: A.Expr, rng: np.random.Generator, p_mut: float,
            parts: dict[str, tuple[str, ...]], limits: Limits) -> A.Expr:
    n = A.size(tree)
    hits = rng.random(n) < p_mut  # one draw per node, in post-order
    if not hits.any():
        return tree
    counter = [0]

    def step(node: A.Expr, kids: list[A.Expr]) -> A.Expr:
        k = counter[0]
        counter[0] = k + 1
        if any(new is not old for new, old in zip(kids, node.children)):
            node = node.with_children(tuple(kids))
        return _mutate_node(node, rng, parts) if hits[k] else node

    child = A.fold(tree, step)
    # Mutation keeps size and depth, so this holds whenever the parent fits;
    # kept so every operator applies the limits by the same rule.
    return child if tree_fits(child, limits) or not tree_fits(tree, limits) else tree


def _check_p(p_mut: float) -> None:
    if not 0.0 <= p_mut <= 1.0:
        raise ValueError(f"p_mut must be a probability between 0 and 1, found {p_mut!r}")


def mutate_tree(tree: A.Expr, creature: A.Creature, rng: np.random.Generator,
                p_mut: float, limits: Limits = DEFAULT_LIMITS) -> A.Expr:
    """Node-wise mutation (6.3.2): every node of ``tree`` mutates independently with
    probability ``p_mut``, by its kind:

    * a **variable** points to a different part of the same kind, uniformly
      (``contact(b)`` and ``elevation(b)`` to another bone, ``angle(j)`` to
      another joint); with only one such part it stays as it is;
    * a **number constant** takes a new value from
      :func:`gpdsl.genome.generate.random_constant`, redrawn until it differs;
      a **Boolean constant** flips;
    * an **if-then-else** swaps its then and else branches;
    * a **unary operator** changes its function, uniformly among the others of its
      type signature (Num to Num: ``- sin cos sqrt log exp``); ``not`` has no
      alternative and stays;
    * a **binary operator**, with probability 1/3 each: changes its function
      (uniformly among the rest of its family: arithmetic, comparator, logical),
      swaps its two operands, or both.

    A mutating node's children mutate (or not) on their own draws, before it.
    Size, depth, the root type and the multiset of node kinds (a sensor stays a
    sensor of its kind, an operator stays in its signature or family) are kept:
    only branches move, so the result is within ``limits`` whenever ``tree`` is
    (an over-limit result would be replaced by ``tree``, the corresponding
    parent). Returns ``tree`` itself when no node mutates.
    """
    _check_p(p_mut)
    return _mutate(tree, rng, p_mut, _parts(creature), limits)


def mutate_controller(ctl: A.Controller, creature: A.Creature, rng: np.random.Generator,
                      p_mut: float, limits: Limits = DEFAULT_LIMITS) -> A.Controller:
    """:func:`mutate_tree` on every let body of ``ctl`` and then every tree (in
    their order), same ``p_mut``. Returns a new controller with ``ctl``'s name,
    creature, ``every`` and lets' names (a reference is never changed: where it
    points is the business of :mod:`gpdsl.genome.shared`)."""
    _check_p(p_mut)
    if ctl.creature != creature.name:
        raise ValueError(f"controller '{ctl.name}' is for creature '{ctl.creature}', "
                         f"not '{creature.name}'")
    parts = _parts(creature)
    lets = tuple(A.Let(lt.name, _mutate(lt.expr, rng, p_mut, parts, limits))
                 for lt in ctl.lets)
    assigns = tuple(A.Assign(a.target, _mutate(a.expr, rng, p_mut, parts, limits))
                    for a in ctl.assigns)
    return A.Controller(ctl.name, ctl.creature, assigns, ctl.every, lets)
