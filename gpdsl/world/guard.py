"""Physical checks during a simulation: what no real creature of this body can do.

Evolution finds every glitch of a physics engine that scores well (Sims 1994
and every virtual-creature system since report the same), so an evaluation is
watched for motion the body could not produce and ended as *invalid* when it
shows any. The bounds are scaled to the creature, not absolute: a 15 m fall
through the floor at 150 m/s is far inside any absolute bound a 10 m robot
would need, and far outside what a 50 cm A-frame with one spring can do.

Every :data:`CHECK_EVERY` physics steps (and after the last) the guard reads
each bone's position, heading and kinetic energy, and the evaluation ends at the
first failed check, with one of these reasons:

``exploded``
    a non-finite value (pymunk drifts to NaN when it blows up, and ``not a <=
    b`` is true for NaN) or a bone more than :data:`POSITION_BOUND` cm from the
    origin;
``floor``
    a bone's axis more than ``max(FLOOR_TOLERANCE, radius)`` below the floor's
    surface: the floor's contacts let a bone sink a little under load (about
    2 cm for the crank's paddle), but a bone that deep is going through it;
``joint``
    the two points of a joint more than ``r_a + r_b + JOINT_TOLERANCE`` apart
    (the solver lets a joint stretch a little under load; further, it has
    torn);
``energy``
    more kinetic energy in the body than its :func:`energy_budget`, all the
    energy its gravity and its actuators could ever supply. On random
    controllers of every example creature and four adversarial ones (stiff
    springs, long levers, claws on short bones, a 1e7 motor) the most measured
    was 37% of the budget; the glitch that sent a 1 kg A-frame through the floor
    had 3,400 times it.

How often: a check costs about 7 microseconds on the walker (five bones, four
joints), a physics step about 6; every 1/4 s that is 3% of an evaluation, every
1/10 s 9%. A glitch that stays inside the bounds between two checks
and leaves no trace is possible in principle; :mod:`gpdsl.world.audit` checks
recorded trajectories frame by frame, independently, and the benchmarks run it
over every evolved best.
"""

from __future__ import annotations

import math
from gpdsl.syntax import ast as A
from gpdsl.world.actuators import AngularActuator, MotorActuator, SpringActuator
from gpdsl.world.build import STANDARD_GRAVITY, World

__all__ = ["Guard", "energy_budget", "REASONS", "FIXES", "CHECK_EVERY", "POSITION_BOUND",
           "FLOOR_TOLERANCE", "JOINT_TOLERANCE"]

#: Physics steps between checks (1/4 s at 120 steps per second).
CHECK_EVERY = 30
#: cm from the origin: beyond it a world has blown up, whatever the creature.
POSITION_BOUND = 1.0e5
#: cm a bone's axis may be below the floor's surface (at least its radius).
FLOOR_TOLERANCE = 5.0
#: cm a joint's two points may be apart beyond the two bones' radii.
JOINT_TOLERANCE = 1.0

#: The reasons an evaluation is invalid, and what each means in a sentence.
REASONS: dict[str, str] = {
    "exploded": "the physics blew up (non-finite values or a bone beyond 1 km)",
    "floor": "a bone went through the floor",
    "joint": "a joint tore apart",
    "energy": "the body gained more energy than its gravity and actuators can supply",
}

#: What to change in the creature when an evaluation is invalid for each reason:
#: the forces come from the springs and claws, and what a joint or the floor
#: holds against them grows with the bones' mass.
FIXES: dict[str, str] = {
    "exploded": "lower the stiffness and damping of its springs, or give its bones "
                "more mass",
    "floor": "lower the stiffness of the springs that press the bone down, or give "
             "the bone more mass",
    "joint": "lower the stiffness of the springs pulling at that joint, or give its "
             "two bones more mass",
    "energy": "lower the stiffness of its springs, or give its bones more mass",
}


def energy_budget(world: World) -> float:
    """An upper bound on the mechanical energy ``world``'s creature can ever
    have, in erg (g cm^2 / s^2), from what is drawn and declared:

    * gravity: ``M g (H + h)``, the whole mass falling from the highest point it
      could reach, with ``H`` the sum of bone lengths (no point of the body is
      further than that above its lowest point) and ``h`` the drawn height;
      ``g`` is at least standard gravity;
    * each spring: ``k (L_max - L_min)^2 / 2``, what one full swing of its rest
      length stores (``k`` as simulated, see :mod:`gpdsl.world.build`);
    * each angular spring: ``k (theta_max - theta_min)^2 / 2``;
    * each motor: ``M (omega H)^2 / 2``, the whole mass moving at the fastest
      speed the motor gives a point relative to its joint.

    Springs can be pumped (stretched again at the right moment) and so in
    principle exceed one swing's energy; friction, damping and the floor take it
    away faster in every case measured (see the module notes).
    """
    c = world.creature
    g = max(abs(c.setting("gravity")), STANDARD_GRAVITY)
    mass = world.total_mass
    reach = sum(b.length for b in world.bones)
    height = max(0.0, max((b.body.position.y for b in world.bones), default=0.0))
    energy = mass * g * (reach + height)
    for a in world.actuators:
        if isinstance(a, SpringActuator):
            d = max(a.lengths) - min(a.lengths)
            energy += 0.5 * a.constraint.stiffness * d * d
        elif isinstance(a, AngularActuator):
            d = math.radians(max(a.angles) - min(a.angles))
            energy += 0.5 * a.constraint.stiffness * d * d
        elif isinstance(a, MotorActuator):
            v = max(abs(r) for r in a.rates) * reach
            energy += 0.5 * mass * v * v
    return energy


class Guard:
    """The checks of one world (see the module notes). :meth:`check` returns the
    centre of mass's x, or None once a check failed; then :attr:`reason` (a key
    of :data:`REASONS`) and :attr:`why` (a sentence) say what was seen. Make it
    before the first step: the budget's height is the drawn one."""

    __slots__ = ("reason", "why", "_limit", "_bones", "_mass", "_joints")

    def __init__(self, w: World) -> None:
        self.reason: str | None = None
        self.why: str | None = None
        # pymunk's kinetic energy is m v^2 + I w^2, twice the physical one.
        self._limit = 2.0 * energy_budget(w)
        self._bones = tuple((b.name, b.body, b.mass, b.local_end, b.radius,
                             -max(FLOOR_TOLERANCE, b.radius)) for b in w.bones)
        self._mass = w.total_mass
        joints = []
        for part in w.creature.parts(A.Joint):
            j = w.joints[w.joint_index[part.name]]
            ba, bb = w.bones[j.a], w.bones[j.b]
            joints.append((part.name, j.a, ba.local(part.a.where), j.b,
                           bb.local(part.b.where), ba.radius + bb.radius + JOINT_TOLERANCE))
        self._joints = tuple(joints)

    def _fail(self, reason: str, why: str) -> None:
        self.reason, self.why = reason, why

    def check(self, t: float) -> float | None:
        """Check the world at time ``t`` (seconds, for the message)."""
        bound = POSITION_BOUND
        x = energy = 0.0
        poses = []
        for name, body, m, (ex, ey), _, floor in self._bones:
            px, py = body.position
            angle = body.angle
            ke = body.kinetic_energy
            # `not a <= b` is True for NaN as well
            if not (abs(px) <= bound and abs(py) <= bound and abs(angle) <= 1e9
                    and ke <= math.inf):
                self._fail("exploded", f"bone '{name}' reached ({px:.4g}, {py:.4g}) "
                           f"at {t:.2f} s")
                return None
            c, s = math.cos(angle), math.sin(angle)
            # The lower end of the axis: the centre minus |the end's height offset|.
            low = py - abs(ex * s + ey * c)
            if low < floor:
                self._fail("floor", f"bone '{name}' went {-low:.1f} cm into the floor "
                           f"at {t:.2f} s")
                return None
            poses.append((px, py, c, s))
            x += m * px
            energy += ke
        if not energy <= self._limit:
            self._fail("energy", f"kinetic energy {energy / 2:.3g} erg is more than the "
                       f"{self._limit / 2:.3g} the body's gravity and actuators can supply, "
                       f"at {t:.2f} s")
            return None
        for name, ia, (ax, ay), ib, (bx, by), most in self._joints:
            pax, pay, ca, sa = poses[ia]
            pbx, pby, cb, sb = poses[ib]
            gap = math.hypot(pax + ax * ca - ay * sa - (pbx + bx * cb - by * sb),
                             pay + ax * sa + ay * ca - (pby + bx * sb + by * cb))
            if gap > most:
                self._fail("joint", f"joint '{name}' came {gap:.1f} cm apart at {t:.2f} s")
                return None
        return x / self._mass
