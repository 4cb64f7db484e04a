"""Shared subexpressions in a run (``--lets``): when breeding uses the operators
of :mod:`gpdsl.genome.shared`.

With ``lets`` on, a tree child's mutation is :func:`~gpdsl.genome.shared.
point_mutate` (the chapter's node-wise mutation over the let bodies too, where a
terminal may also become a reference to a let in scope), followed with
probability :data:`LET_RATE` by one structural operator: :func:`~gpdsl.genome.
shared.encapsulate` (a subtree, and every copy of it that can see the new let,
becomes a reference; half of the draws, since lets only come from it),
:func:`~gpdsl.genome.shared.inline` or :func:`~gpdsl.genome.shared.repoint` (a
quarter each). A crossed pair's children exchange let bodies of one type with
probability :data:`LET_CROSSOVER_RATE` (:func:`~gpdsl.genome.shared.
let_crossover`). Random individuals start without lets: a let is something
evolution names once it has found the subtree.

With ``lets`` off nothing here draws from the generator, so a run is the one it
was before lets existed.
"""

from __future__ import annotations

import numpy as np

from gpdsl.genome.limits import Limits
from gpdsl.genome.shared import encapsulate, inline, let_crossover, point_mutate, repoint
from gpdsl.syntax import ast as A

__all__ = ["mutate", "cross", "LET_RATE", "LET_CROSSOVER_RATE"]

#: Probability that a mutated child also gets one structural let operator.
LET_RATE = 0.3
#: Probability that a crossed pair's children also exchange let bodies.
LET_CROSSOVER_RATE = 0.5


def mutate(ctl: A.Controller, creature: A.Creature, rng: np.random.Generator,
           p_mut: float, limits: Limits) -> A.Controller:
    """``ctl`` mutated as the module notes say."""
    child = point_mutate(ctl, creature, rng, p_mut, limits)
    if rng.random() < LET_RATE:
        pick = rng.random()
        if pick < 0.5:
            child = encapsulate(child, creature, rng, limits)
        elif pick < 0.75:
            child = inline(child, rng, limits)
        else:
            child = repoint(child, rng)
    return child


def cross(bro: A.Controller, sis: A.Controller, rng: np.random.Generator,
          limits: Limits) -> tuple[A.Controller, A.Controller]:
    """A crossed pair's children, their let bodies exchanged as the notes say."""
    if rng.random() < LET_CROSSOVER_RATE:
        return let_crossover(bro, sis, rng, limits)
    return bro, sis
