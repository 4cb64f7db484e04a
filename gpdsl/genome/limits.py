"""Size limits on genotypes, shared by generation, crossover and mutation.

Without limits, one-point crossover of trees bloats them (Koza 1992, ch. 6) and
one-point crossover of sequences lets lengths drift without bound (the seed
chapter's 6.3.1 cuts each parent at its own random point, so a child can be
longer than both parents). One :class:`Limits` object bounds both
genotypes and every operator applies it the same way:

* **generation** never builds an over-limit genotype (the generator stops
  growing a tree when the next node would break a limit);
* **crossover and mutation** replace an over-limit child by its
  *corresponding parent*: ``bro`` by ``mom``, ``sis`` by ``dad``, a mutant by
  the individual it was mutated from (Koza's rule; DEAP's ``staticLimit``
  picks a parent at random instead, which we avoid so the replacement does
  not draw from the generator).

So a parent within the limits always gives children within the limits; a
parent already over them (a large hand-written seed controller, say) may be
passed on unchanged, but is never made larger.

**Lets.** A controller's shared subexpressions (``let``) are bounded like its
trees: each let body is a tree of its own under ``max_depth`` and
``max_size``, and a reference is one node wherever it is used (a leaf: its
let's body is not counted again in each tree that reads it). That is what a
let costs: its body is compiled and evaluated once per tick however many trees
read it, and each statement is printed and compiled on its own. Expanding
references instead would make the limits punish sharing, the very thing lets
are for (a let chain can stand for a tree exponentially larger than itself).
"""

from __future__ import annotations

from dataclasses import dataclass

from gpdsl.syntax import ast as A

__all__ = ["Limits", "DEFAULT_LIMITS", "tree_fits", "controller_fits"]


@dataclass(frozen=True, slots=True)
class Limits:
    """Bounds on genotypes.

    ``max_depth``: nodes on the longest root-to-leaf path of one tree, counted
    as :func:`gpdsl.syntax.ast.depth` counts them (a lone leaf has depth 1).
    The default 17 is Koza's and DEAP's customary limit; they count edges, so
    theirs admits one level more.

    ``max_size``: nodes in one tree (each active component's tree is bounded on
    its own). 1,000 keeps compiled controllers small while leaving room far
    beyond what ramped half-and-half starts from (a full depth-6 tree has at
    most 364 nodes).

    ``max_length``: op-codes in a sequence of commands. A sequence loops, so
    1,000 codes are already longer than a ten-second run at any sensible
    ``every``.
    """

    max_depth: int = 17
    max_size: int = 1000
    max_length: int = 1000

    def __post_init__(self) -> None:
        for key in ("max_depth", "max_size", "max_length"):
            value = getattr(self, key)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise ValueError(f"Limits.{key} must be a positive integer, found {value!r}")


DEFAULT_LIMITS = Limits()


def tree_fits(tree: A.Expr, limits: Limits) -> bool:
    """Whether ``tree`` is within ``limits`` (depth and size)."""
    # One pass for both measures; stops early once over the size limit.
    count = 0
    stack: list[tuple[A.Expr, int]] = [(tree, 1)]
    while stack:
        node, d = stack.pop()
        count += 1
        if d > limits.max_depth or count > limits.max_size:
            return False
        for k in node.children:
            stack.append((k, d + 1))
    return True


def controller_fits(ctl: A.Controller | A.Sequence, limits: Limits) -> bool:
    """Whether every tree and every let body of a controller (or the length of a
    sequence) is within ``limits``."""
    if isinstance(ctl, A.Sequence):
        return len(ctl.codes) <= limits.max_length
    stmts: tuple[A.Let | A.Assign, ...] = (*ctl.lets, *ctl.assigns)
    return all(tree_fits(st.expr, limits) for st in stmts)
