"""Genotypes and their operators (seed chapter, sections 6.1 and 6.3).

* :mod:`gpdsl.genome.sequence`: sequences of op-codes, one-point crossover and
  the four mutations (swap, destroy, create, flip);
* :mod:`gpdsl.genome.tree`: typed expression trees, one-point crossover per
  component (Algorithm 4) and node-wise mutation;
* :mod:`gpdsl.genome.generate`: typed ramped half-and-half and random sequences;
* :mod:`gpdsl.genome.limits`: the depth, size and length limits all of them obey.

Every operator takes an explicit ``numpy.random.Generator`` and never modifies
its parents.
"""

from gpdsl.genome.generate import (
    random_constant, random_controller, random_sequence, random_tree, ramped_half_and_half,
)
from gpdsl.genome.limits import DEFAULT_LIMITS, Limits
from gpdsl.genome.sequence import cross_sequences, mutate_sequence, random_code
from gpdsl.genome.tree import (
    CHAPTER_CUTS, Cuts, cross_controllers, cross_trees, crossover_points, mutate_controller,
    mutate_tree,
)

__all__ = [
    "Limits", "DEFAULT_LIMITS",
    "cross_sequences", "mutate_sequence", "random_code",
    "cross_trees", "cross_controllers", "crossover_points", "mutate_tree",
    "mutate_controller", "Cuts", "CHAPTER_CUTS",
    "random_tree", "random_controller", "random_sequence", "ramped_half_and_half",
    "random_constant",
]
