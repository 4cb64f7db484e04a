"""Structural diff of two expression trees, the way GumTree matches them.

1. **Top-down**: identical subtrees (by structural hash, then equality) are
   matched greedily from the tallest down. A subtree with several identical
   partners becomes a candidate, resolved by how similar the parents are (the
   Dice coefficient of their matched descendants).
2. **Bottom-up**: an unmatched node whose descendants are matched is matched to
   the partner sharing most of them (Dice > 0.5, roots always when they are of
   the same kind), and each new pair is *recovered*: their children are paired
   exactly first (so swapped operands become moves) and then by kind, going down.
   Trees have fixed arity, so this positional recovery is exact where the
   general algorithm needs a tree edit distance.
3. **Edit script** addressed by AST path: ``update`` (same kind, new label),
   ``move`` (a matched node under a different parent or at another child index:
   swapped then/else branches and swapped operands), ``delete`` and ``insert``
   of maximal unmatched regions, and ``replace`` where a deleted and an inserted
   region sit at the same place (what one-point crossover does), the root
   included.

What the script leaves unsaid is implied, so it can be replayed top-down on
the new tree's paths: a matched node that is not moved is either carried along
with its parent (the matched parent's child at the same index) or, when its new
parent was inserted, kept where it was (the node at the same path in the old
tree: ``x + y -> x > y`` replaces the operator node and keeps both operands, and
says no ``move (0) -> (0)``). Deleted and inserted regions count only their
unmatched nodes; their text is the whole subtree.

Everything is iterative; the cost is near-linear in the tree sizes.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

from gpdsl.syntax import ast as A
from gpdsl.syntax.printer import _flat

__all__ = ["Action", "diff_trees", "diff_and_match", "match_trees"]


@dataclass(frozen=True, slots=True)
class Action:
    """One edit. Paths are child-index tuples into the old and new trees."""

    kind: str  # "update" | "move" | "delete" | "insert" | "replace"
    old_path: A.Path | None
    new_path: A.Path | None
    old: str | None = None  # text of the old node (its label, or subtree)
    new: str | None = None
    nodes: int = 1  # nodes touched

    def to_json(self) -> dict[str, object]:
        return {
            "kind": self.kind,
            "old_path": list(self.old_path) if self.old_path is not None else None,
            "new_path": list(self.new_path) if self.new_path is not None else None,
            "old": self.old, "new": self.new, "nodes": self.nodes,
        }


def _kind(node: A.Expr) -> tuple[object, ...]:
    """What must agree for two nodes to be the same node, possibly relabelled."""
    if isinstance(node, A.Binary):
        return ("Binary", node.family)
    if isinstance(node, A.Unary):
        return ("Unary", node.operand_type)
    if isinstance(node, A.Sensor):
        return ("Sensor", node.type)
    return (type(node).__name__, node.type)


def _label(node: A.Expr) -> str:
    if isinstance(node, (A.Binary, A.Unary)):
        return node.op
    if isinstance(node, A.If):
        return "if"
    return _flat(node)


def _value(node: A.Expr) -> tuple[object, ...]:
    if isinstance(node, A.Num):
        return (node.value, math.copysign(1.0, node.value))
    if isinstance(node, (A.Binary, A.Unary)):
        return (node.op,)
    if isinstance(node, A.Bool):
        return (node.value,)
    if isinstance(node, A.Sensor):
        return (node.kind, node.args)
    if isinstance(node, A.Ref):
        return (node.name,)
    return ()


@dataclass
class _Index:
    """Pre-order arrays over one tree."""

    nodes: list[A.Expr] = field(default_factory=list)
    paths: list[A.Path] = field(default_factory=list)
    parent: list[int] = field(default_factory=list)
    children: list[list[int]] = field(default_factory=list)
    height: list[int] = field(default_factory=list)
    size: list[int] = field(default_factory=list)
    end: list[int] = field(default_factory=list)  # pre-order index past the subtree

    @classmethod
    def of(cls, tree: A.Expr) -> _Index:
        ix = cls()
        stack: list[tuple[A.Expr, A.Path, int]] = [(tree, (), -1)]
        while stack:
            node, path, parent = stack.pop()
            i = len(ix.nodes)
            ix.nodes.append(node)
            ix.paths.append(path)
            ix.parent.append(parent)
            ix.children.append([])
            if parent >= 0:
                ix.children[parent].append(i)
            kids = node.children
            for k in range(len(kids) - 1, -1, -1):
                stack.append((kids[k], (*path, k), i))
        n = len(ix.nodes)
        ix.height = [1] * n
        ix.size = [1] * n
        for i in range(n - 1, -1, -1):  # children come after parents in pre-order
            p = ix.parent[i]
            if p >= 0:
                ix.size[p] += ix.size[i]
                ix.height[p] = max(ix.height[p], ix.height[i] + 1)
        ix.end = [i + ix.size[i] for i in range(n)]
        return ix

    def descendants(self, i: int) -> range:
        return range(i + 1, self.end[i])


class _Matcher:
    MIN_HEIGHT = 2  # single leaves are matched in recovery, under matched parents
    MIN_DICE = 0.5

    def __init__(self, a: A.Expr, b: A.Expr) -> None:
        self.a, self.b = _Index.of(a), _Index.of(b)
        self.m1: dict[int, int] = {}
        self.m2: dict[int, int] = {}
        self.hash_a = [hash(n) for n in self.a.nodes]
        self.hash_b = [hash(n) for n in self.b.nodes]

    def link(self, i: int, j: int) -> None:
        self.m1[i] = j
        self.m2[j] = i

    def link_subtrees(self, i: int, j: int) -> None:
        for x, y in zip(range(i, self.a.end[i]), range(j, self.b.end[j])):
            self.link(x, y)

    def iso(self, i: int, j: int) -> bool:
        return self.hash_a[i] == self.hash_b[j] and self.a.nodes[i] == self.b.nodes[j]

    def dice(self, i: int, j: int) -> float:
        if i < 0 or j < 0:
            return 0.0
        da, db = self.a.descendants(i), self.b.descendants(j)
        if not da and not db:
            return 1.0 if self.m1.get(i) == j else 0.0
        lo, hi = db.start, db.stop
        common = sum(1 for x in da if lo <= self.m1.get(x, -1) < hi)
        return 2.0 * common / (len(da) + len(db))

    # --- phase 1 ---
    def top_down(self) -> None:
        a, b = self.a, self.b
        count_a: dict[int, int] = {}
        count_b: dict[int, int] = {}
        for h in self.hash_a:
            count_a[h] = count_a.get(h, 0) + 1
        for h in self.hash_b:
            count_b[h] = count_b.get(h, 0) + 1
        open_a, open_b = [0], [0]
        candidates: list[tuple[int, int]] = []
        while open_a and open_b:
            ha = max(a.height[i] for i in open_a)
            hb = max(b.height[j] for j in open_b)
            top = max(ha, hb)
            if top < self.MIN_HEIGHT:
                break
            if ha != hb:
                if ha > hb:
                    open_a = _expand(open_a, a, ha)
                else:
                    open_b = _expand(open_b, b, hb)
                continue
            h1 = [i for i in open_a if a.height[i] == top]
            h2 = [j for j in open_b if b.height[j] == top]
            by_hash: dict[int, list[int]] = {}
            for j in h2:
                by_hash.setdefault(self.hash_b[j], []).append(j)
            used_a: set[int] = set()
            used_b: set[int] = set()
            for i in h1:
                for j in by_hash.get(self.hash_a[i], ()):
                    if not self.iso(i, j):
                        continue
                    if count_a[self.hash_a[i]] > 1 or count_b[self.hash_b[j]] > 1:
                        candidates.append((i, j))
                    elif i not in self.m1 and j not in self.m2:
                        self.link_subtrees(i, j)
                    used_a.add(i)
                    used_b.add(j)
            open_a = [i for i in open_a if a.height[i] != top] + [
                c for i in h1 if i not in used_a for c in a.children[i]]
            open_b = [j for j in open_b if b.height[j] != top] + [
                c for j in h2 if j not in used_b for c in b.children[j]]
        # Ambiguous identical subtrees: most similar parents first, then source order.
        candidates.sort(key=lambda p: (-self.dice(a.parent[p[0]], b.parent[p[1]]),
                                       abs(p[0] - p[1]), p))
        for i, j in candidates:
            if i not in self.m1 and j not in self.m2:
                self.link_subtrees(i, j)

    # --- phase 2 ---
    def bottom_up(self) -> None:
        a, b = self.a, self.b
        if 0 not in self.m1 and 0 not in self.m2 and _kind(a.nodes[0]) == _kind(b.nodes[0]):
            self.link(0, 0)
            self.recover(0, 0)
        for i in range(len(a.nodes) - 1, -1, -1):  # post-order-ish: children first
            if i in self.m1 or not a.children[i]:
                continue
            seeds = sorted(self.m1[x] for x in a.descendants(i) if x in self.m1)
            if not seeds:
                continue
            kind = _kind(a.nodes[i])
            n_desc = len(a.descendants(i))
            best, best_dice = -1, self.MIN_DICE
            seen: set[int] = set()
            for s in seeds:
                j = b.parent[s]
                while j >= 0 and j not in seen:
                    seen.add(j)
                    if j not in self.m2 and _kind(b.nodes[j]) == kind:
                        # Dice from the sorted partners: those inside j's
                        # pre-order interval are j's descendants.
                        common = bisect.bisect_left(seeds, b.end[j]) - bisect.bisect_right(seeds, j)
                        d = 2.0 * common / (n_desc + len(b.descendants(j)))
                        if d > best_dice or (d == best_dice and best >= 0 and j < best):
                            best, best_dice = j, d
                    j = b.parent[j]
            if best >= 0:
                self.link(i, best)
                self.recover(i, best)
        # Recover below every pair matched so far (top-down pairs included).
        for i, j in sorted(self.m1.items()):
            self.recover(i, j)

    def similar(self, i: int, j: int) -> bool:
        """Do two unmatched subtrees share at least half their descendants (as a
        multiset of identical subtrees)? Evidence that one became the other,
        rather than being replaced by an unrelated subtree."""
        da, db = self.a.descendants(i), self.b.descendants(j)
        if not da or not db or len(da) + len(db) > self.MAX_SIMILAR:
            return False
        pool: dict[int, int] = {}
        for x in da:
            pool[self.hash_a[x]] = pool.get(self.hash_a[x], 0) + 1
        common = 0
        for y in db:
            h = self.hash_b[y]
            if pool.get(h, 0) > 0:
                pool[h] -= 1
                common += 1
        return 2.0 * common / (len(da) + len(db)) >= self.MIN_DICE

    MAX_SIMILAR = 4000

    def recover(self, i0: int, j0: int) -> None:
        a, b = self.a, self.b
        stack = [(i0, j0)]
        while stack:
            i, j = stack.pop()
            ca, cb = a.children[i], b.children[j]
            # 1. Identical subtrees, at the same position before another (a move).
            for same_pos in (True, False):
                for x in ca:
                    if x in self.m1:
                        continue
                    for y in cb:
                        if y in self.m2 or (ca.index(x) == cb.index(y)) != same_pos:
                            continue
                        if self.iso(x, y):
                            self.link_subtrees(x, y)
                            break
            # 2. The same kind at the same position: a leaf was relabelled, or an
            #    inner node changed with most of what is below it kept.
            # 3. The same kind elsewhere, with that evidence: a moved, edited subtree.
            for same_pos in (True, False):
                for x in ca:
                    if x in self.m1:
                        continue
                    for y in cb:
                        if y in self.m2 or _kind(a.nodes[x]) != _kind(b.nodes[y]):
                            continue
                        at_same = ca.index(x) == cb.index(y)
                        if at_same != same_pos:
                            continue
                        leaf = not a.children[x] and not b.children[y]
                        if (leaf and at_same) or self.similar(x, y):
                            self.link(x, y)
                            stack.append((x, y))
                            break
            for x in ca:  # pairs matched earlier may have free children too
                mate = self.m1.get(x)
                if mate is not None and b.parent[mate] == j and (x, mate) not in stack:
                    if any(c not in self.m1 for c in a.children[x]):
                        stack.append((x, mate))


def _expand(open_list: list[int], ix: _Index, height: int) -> list[int]:
    out = []
    for i in open_list:
        if ix.height[i] == height:
            out.extend(ix.children[i])
        else:
            out.append(i)
    return out


def match_trees(a: A.Expr, b: A.Expr) -> dict[A.Path, A.Path]:
    """The GumTree-style mapping from paths of ``a`` to paths of ``b``."""
    m = _Matcher(a, b)
    m.top_down()
    m.bottom_up()
    return {m.a.paths[i]: m.b.paths[j] for i, j in sorted(m.m1.items())}


def diff_trees(a: A.Expr, b: A.Expr) -> list[Action]:
    """The edit script turning ``a`` into ``b`` (empty when they are equal)."""
    return diff_and_match(a, b)[0]


def diff_and_match(a: A.Expr, b: A.Expr) -> tuple[list[Action], dict[A.Path, A.Path]]:
    """The edit script of :func:`diff_trees` and the mapping of :func:`match_trees`
    it was made from (what `gpdsl diff` needs to mark the nodes it kept)."""
    if a == b:
        return [], {p: p for p, _ in A.walk(a)}
    m = _Matcher(a, b)
    m.top_down()
    m.bottom_up()
    ia, ib = m.a, m.b
    actions: list[Action] = []
    # Moves: a matched node whose parent pair is not matched, or that sits at
    # another child index (trees have fixed arity, so a slot is a position:
    # swapped operands and swapped then/else branches are moves). Not a move:
    # a node at its own path under an inserted parent, the parent having been
    # replaced around it; the replay rule above keeps it in place.
    moved: set[int] = set()
    for i, j in m.m1.items():
        pa, pb = ia.parent[i], ib.parent[j]
        if pa < 0 and pb < 0:
            continue
        if pb >= 0 and pb not in m.m2 and ia.paths[i] == ib.paths[j]:
            continue
        if pa < 0 or pb < 0 or m.m1.get(pa) != pb or ia.paths[i][-1] != ib.paths[j][-1]:
            moved.add(i)
    for i in sorted(moved):
        j = m.m1[i]
        actions.append(Action("move", ia.paths[i], ib.paths[j], _flat(ia.nodes[i]),
                              _flat(ib.nodes[j]), ia.size[i]))
    for i, j in sorted(m.m1.items()):
        if _value(ia.nodes[i]) != _value(ib.nodes[j]):
            actions.append(Action("update", ia.paths[i], ib.paths[j], _label(ia.nodes[i]),
                                  _label(ib.nodes[j])))
    deleted = _regions(ia, m.m1)
    inserted = _regions(ib, m.m2)
    # A deleted and an inserted region at the same place: one replaced subtree.
    # Keyed by (old parent, child index); the two roots are the same place too.
    by_place: dict[tuple[int, int], tuple[int, int]] = {}
    for top, n in inserted:
        p = ib.parent[top]
        if p < 0:
            by_place[(-1, 0)] = (top, n)
        elif p in m.m2:
            by_place[(m.m2[p], ib.children[p].index(top))] = (top, n)
    used_ins: set[int] = set()
    for top, n in deleted:
        p = ia.parent[top]
        key = (p, ia.children[p].index(top)) if p >= 0 else (-1, 0)
        if key in by_place:
            itop, inn = by_place[key]
            used_ins.add(itop)
            actions.append(Action("replace", ia.paths[top], ib.paths[itop], _flat(ia.nodes[top]),
                                  _flat(ib.nodes[itop]), n + inn))
        else:
            actions.append(Action("delete", ia.paths[top], None, _flat(ia.nodes[top]), None, n))
    for top, n in inserted:
        if top not in used_ins:
            actions.append(Action("insert", None, ib.paths[top], None, _flat(ib.nodes[top]), n))
    order = {"replace": 0, "delete": 1, "insert": 2, "update": 3, "move": 4}
    actions.sort(key=lambda x: (x.old_path if x.old_path is not None else x.new_path or (),
                                order[x.kind]))
    return actions, {ia.paths[i]: ib.paths[j] for i, j in sorted(m.m1.items())}


def _regions(ix: _Index, mapped: dict[int, int]) -> list[tuple[int, int]]:
    """Maximal unmatched regions: (top node, number of unmatched nodes in it)."""
    out = []
    for i in range(len(ix.nodes)):
        if i in mapped:
            continue
        p = ix.parent[i]
        if p >= 0 and p not in mapped:
            continue
        count = 0
        stack = [i]
        while stack:
            x = stack.pop()
            count += 1
            stack.extend(c for c in ix.children[x] if c not in mapped)
        out.append((i, count))
    return out
