"""Behaviour measures: how an evaluation moved, beside how far.

Two numbers per valid evaluation, read at the guard's checks (every
:data:`~gpdsl.world.guard.CHECK_EVERY` physics steps, 4 a second, and after the
last step), so they cost next to nothing and do not depend on the worker:

* ``height``: the centre of mass's mean height over the checks, as a share of
  its drawn height. Below 1 the creature crouches, crawls or has fallen over;
  above 1 it stands taller or spends time in the air.
* ``contact``: the mean share of bones that touch the floor (their lowest point
  within :data:`TOUCH` of it), a duty factor for the whole body: a creature that
  drags its back scores high, one on the tips of two feet low, one that hops
  lower still.

These are the measures that tell gaits apart in the GIFs (a crawl and a trot
of the same distance differ in both) and that every creature has: a worm
without claws, a ring and a quadruped alike. Evolution keeps a small archive
of the best individual per cell of these two (``archive_parents``,
:mod:`gpdsl.evolution.archive`) as stepping stones.
"""

from __future__ import annotations

import math

from gpdsl.world.build import World

__all__ = ["Behaviour", "MEASURES", "RANGES", "TOUCH", "touches"]

#: The measures' names, in the order of :attr:`EvalResult.measures`.
MEASURES: tuple[str, ...] = ("height", "contact")
#: The range each measure is gridded over by the archive (values outside fall in
#: the edge cells): a worm drawn lying on the floor lifts its centre to twice its
#: drawn height when it arches, a walker's stays within 0.8-1.0 of it.
RANGES: tuple[tuple[float, float], ...] = ((0.0, 2.5), (0.0, 1.0))
#: A bone touches the floor when its lowest point is this close to it (cm).
TOUCH = 1.0


def touches(y: float, angle: float, end: tuple[float, float], radius: float) -> bool:
    """True if a bone whose body sits at height ``y``, turned by ``angle`` from as
    drawn, with its axis ending at ``end`` (body-local) and of ``radius``, has
    its lowest point (the lower end of its axis, less its radius) within
    :data:`TOUCH` of the floor."""
    ex, ey = end
    return y - abs(ex * math.sin(angle) + ey * math.cos(angle)) - radius <= TOUCH


class Behaviour:
    """Accumulates the measures of one world over its checks."""

    __slots__ = ("_bones", "_mass", "_drawn", "_height", "_contact", "_n")

    def __init__(self, world: World) -> None:
        self._bones = tuple((b.body, b.mass, b.local_end, b.radius) for b in world.bones)
        self._mass = world.total_mass
        # A creature drawn lying on the floor has a centre at about one radius;
        # the floor keeps the share finite.
        self._drawn = max(world.centre_of_mass()[1], 1.0)
        self._height = self._contact = 0.0
        self._n = 0

    def record(self) -> None:
        y = 0.0
        touching = 0
        for body, m, end, r in self._bones:
            py = body.position.y
            y += m * py
            if touches(py, body.angle, end, r):
                touching += 1
        self._height += y / self._mass
        self._contact += touching / len(self._bones)
        self._n += 1

    def measures(self) -> tuple[float, float]:
        """(height, contact) over the checks recorded so far."""
        n = max(self._n, 1)
        return (self._height / n / self._drawn, self._contact / n)
