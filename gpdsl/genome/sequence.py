"""Operators on the sequence-of-commands genotype (seed chapter, 6.1.1 and 6.3.1).

A genotype is a :class:`~gpdsl.syntax.ast.Sequence`: a variable-length list of
integer op-codes numbered by the creature's :class:`~gpdsl.syntax.ast.OpTable`.
Codes ``0 .. N-1`` are the ``N`` valid commands; every other integer is the
"nothing" op-code, stored canonically as ``table.nop == N``.

**Drawing a new op-code** (for *create*, and for generation in
:mod:`gpdsl.genome.generate`): uniform over ``range(N + 1)``, so each valid
command and "nothing" are equally likely; "nothing" comes up with probability
``1 / (N + 1)`` (1/13 for the chapter's Figure 6.1 creature, always for a body
without active components). *Flip* draws uniformly from the same ``N + 1``
codes *minus the current one*, so it always changes the code: "nothing" with
probability ``1 / N`` when the old code was valid, never when it was already
"nothing".

Every operator leaves its parents alone (sequences are immutable) and returns
fresh :class:`~gpdsl.syntax.ast.Sequence` objects carrying the parent's name,
creature, table and ``every``, without its comments or source positions. All
randomness comes from the ``numpy.random.Generator`` passed in.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from gpdsl.genome.limits import DEFAULT_LIMITS, Limits
from gpdsl.syntax import ast as A

__all__ = ["cross_sequences", "mutate_sequence", "applicable_mutations", "random_code",
           "MUTATIONS"]

#: The four mutation methods of section 6.3.1, in the order they are numbered.
MUTATIONS: tuple[str, ...] = ("swap", "destroy", "create", "flip")


def random_code(table: A.OpTable, rng: np.random.Generator) -> int:
    """A new random op-code: uniform over ``range(len(table) + 1)``; the last of
    them is ``table.nop``, so "nothing" has probability ``1 / (len(table) + 1)``."""
    return int(rng.integers(len(table) + 1))


def _child(parent: A.Sequence, codes: Iterable[int]) -> A.Sequence:
    return A.Sequence(parent.name, parent.creature, parent.table, tuple(codes), parent.every)


def _same_body(mom: A.Sequence, dad: A.Sequence) -> None:
    if mom.creature != dad.creature or mom.table != dad.table:
        raise ValueError(
            f"cannot cross sequence '{mom.name}' (for creature '{mom.creature}') with "
            f"sequence '{dad.name}' (for creature '{dad.creature}'): their op-codes mean "
            "different commands")


def cross_sequences(mom: A.Sequence, dad: A.Sequence, rng: np.random.Generator,
                    limits: Limits = DEFAULT_LIMITS) -> tuple[A.Sequence, A.Sequence]:
    """One-point crossover (section 6.3.1, Figure 6.4): ``(bro, sis)``.

    ``mom`` is cut before position ``i``, drawn uniformly from ``0 .. len(mom)``,
    and ``dad`` before ``j``, drawn from ``0 .. len(dad)`` (each parent at its own
    point, so the children's lengths may differ from the parents'; a cut at
    either end is allowed, which is the only cut an empty sequence has). Then
    ``bro = mom[:i] + dad[j:]`` and ``sis = dad[:j] + mom[i:]``: together the
    children hold exactly the parents' op-codes.

    A child longer than ``limits.max_length`` is replaced by its corresponding
    parent (``bro`` by ``mom``, ``sis`` by ``dad``). Raises ``ValueError`` if the
    parents are for different bodies.
    """
    _same_body(mom, dad)
    i = int(rng.integers(len(mom.codes) + 1))
    j = int(rng.integers(len(dad.codes) + 1))
    bro_codes = mom.codes[:i] + dad.codes[j:]
    sis_codes = dad.codes[:j] + mom.codes[i:]
    bro = _child(mom, bro_codes) if len(bro_codes) <= limits.max_length else mom
    sis = _child(dad, sis_codes) if len(sis_codes) <= limits.max_length else dad
    return bro, sis


def applicable_mutations(seq: A.Sequence, limits: Limits = DEFAULT_LIMITS) -> tuple[str, ...]:
    """The methods that can change ``seq``: *swap* needs two op-codes, *destroy*
    one, *flip* one and a second code to flip to, *create* room under
    ``limits.max_length``. Never empty: an empty sequence can always grow."""
    n = len(seq.codes)
    found = []
    if n >= 2:
        found.append("swap")
    if n >= 1:
        found.append("destroy")
    if n < limits.max_length:
        found.append("create")
    if n >= 1 and len(seq.table) >= 1:
        found.append("flip")
    return tuple(found)


def mutate_sequence(seq: A.Sequence, rng: np.random.Generator,
                    limits: Limits = DEFAULT_LIMITS, *, method: str | None = None,
                    ) -> A.Sequence:
    """Mutation (section 6.3.1): one of the four methods, chosen uniformly among
    those :func:`applicable_mutations` allows (so an empty sequence always gets
    *create*, a one-code sequence never *swap*, a full one never *create*):

    * **swap**: two distinct positions exchange their op-codes;
    * **destroy**: one op-code is removed (a one-code sequence becomes empty);
    * **create**: a new random op-code (:func:`random_code`, valid or "nothing")
      is inserted at a position drawn from ``0 .. len(seq)`` (``len`` appends);
    * **flip**: one op-code is replaced by a different random one (valid or
      "nothing", see the module notes for the odds).

    ``method`` forces one of :data:`MUTATIONS` (``ValueError`` if it cannot
    apply). A mutant longer than ``limits.max_length`` (only possible when
    ``seq`` already is) is replaced by ``seq`` itself.
    """
    allowed = applicable_mutations(seq, limits)
    if method is None:
        method = allowed[int(rng.integers(len(allowed)))]
    elif method not in MUTATIONS:
        raise ValueError(f"unknown sequence mutation {method!r}; expected one of "
                         f"{', '.join(MUTATIONS)}")
    elif method not in allowed:
        raise ValueError(f"cannot {method} a sequence of {len(seq.codes)} op-code(s) "
                         f"(max_length {limits.max_length}, {len(seq.table)} valid codes)")
    codes = list(seq.codes)
    n = len(codes)
    if method == "swap":
        i = int(rng.integers(n))
        j = int(rng.integers(n - 1))
        j += j >= i  # a second position, different from the first
        codes[i], codes[j] = codes[j], codes[i]
    elif method == "destroy":
        del codes[int(rng.integers(n))]
    elif method == "create":
        at = int(rng.integers(n + 1))
        codes.insert(at, random_code(seq.table, rng))
    else:  # flip
        i = int(rng.integers(n))
        old = codes[i]  # canonical: 0 .. N
        new = int(rng.integers(len(seq.table)))  # one of the N other codes
        codes[i] = new + (new >= old)
    if len(codes) > limits.max_length:
        return seq
    return _child(seq, codes)
