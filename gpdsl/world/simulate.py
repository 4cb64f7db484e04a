"""Evaluation: play a controller on its creature and score it (the seed's 6.2).

The score is the distance the character traversed: the signed horizontal
displacement of its centre of mass from the first to the last step, +x forward
(``absolute=True`` scores its magnitude, for "moves either way" runs).

Time: a fixed physics step of ``FRAME_DT / SUBSTEPS`` = 1/120 s; trajectories
record one frame per 1/60 s. Playback of the two genotypes:

* **Expression trees** (:class:`~gpdsl.syntax.ast.Controller`): at every control
  tick the compiled controller reads its sensors (only those it lists in
  ``.sensors``) and sets every active component's state. Ticks come every physics
  step, or every ``every`` seconds when the controller declares ``every``.
* **Sequence of commands** (:class:`~gpdsl.syntax.ast.Sequence`): one op-code per
  tick of ``every`` seconds (default :data:`SEQUENCE_PERIOD` = 0.25 s), starting
  at t = 0 and looping from the start when the list ends. A "nothing" op-code keeps
  the current states; an empty sequence does nothing.

The clock (the ``time`` terminal) reads ``i * dt`` at a tick on physics step
``i``: the simulated time at which the states it sets start acting.

Tick ``k`` happens at the first physics step whose time is at least ``k * every``;
a period shorter than one physics step means a tick every step.

Invalid evaluations: pymunk never raises when a simulation blows up, and a
glitch that stays finite (a creature shot through the floor) would score
better than any gait. Every :data:`~gpdsl.world.guard.CHECK_EVERY` physics
steps (and after the last) a :class:`~gpdsl.world.guard.Guard` checks the body
against bounds scaled to the creature: non-finite or far-away values, a bone
through the floor, a torn joint, more kinetic energy than the body can supply. A
sensor that reads an infinite angle ends the evaluation the same way. A failed
check ends the evaluation with ``exploded=True``, ``invalid`` naming the reason
(a key of :data:`~gpdsl.world.guard.REASONS`), ``why`` saying what was seen,
and ``fitness`` = :data:`PENALTY`, lower than any fitness a sane run can reach;
``distance`` is then the displacement at the last check that passed, and a
trajectory stops there too.

Determinism: the same creature and controller give bit-identical results in one
process and across processes: the world is built in declaration order, nothing
iterates over a set, and nothing reads a wall clock (the ``time``
terminal is simulated time).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from gpdsl.syntax import ast as A
from gpdsl.types import check_controller
from gpdsl.world.actuators import poll_pending
from gpdsl.world.behaviour import MEASURES, Behaviour
from gpdsl.world.build import World, build
from gpdsl.world.guard import CHECK_EVERY, POSITION_BOUND, Guard
from gpdsl.world.sensors import SensorKey, reader
from gpdsl.world.trajectory import Recorder

__all__ = ["evaluate", "simulate", "EvalResult", "CompiledLike", "PENALTY",
           "POSITION_BOUND", "CHECK_EVERY", "SEQUENCE_PERIOD"]

#: Fitness of an invalid evaluation (its physics exploded or glitched).
PENALTY = -1.0e6
#: Seconds per op-code of a sequence that does not declare ``every``.
SEQUENCE_PERIOD = 0.25


class CompiledLike(Protocol):
    """What :func:`gpdsl.compile` returns, as far as playback needs it."""

    sensors: tuple[SensorKey, ...]
    components: tuple[str, ...]

    def __call__(self, values: Sequence[float | bool]) -> tuple[int, ...]: ...


@dataclass(frozen=True, slots=True)
class EvalResult:
    """The outcome of one evaluation. ``exploded`` is true for every invalid
    evaluation; ``invalid`` is then its reason (a key of
    :data:`gpdsl.world.guard.REASONS`) and ``why`` what was seen, both None for a
    valid one. ``trajectory`` is None unless asked for (format:
    :mod:`gpdsl.world.trajectory`)."""

    fitness: float
    distance: float
    exploded: bool
    seconds: float
    steps: int
    creature: str
    controller: str
    trajectory: dict[str, Any] | None = None
    invalid: str | None = None
    why: str | None = None
    #: (height, contact) of a valid evaluation (:mod:`gpdsl.world.behaviour`), else None.
    measures: tuple[float, float] | None = None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "creature": self.creature, "controller": self.controller,
            "fitness": self.fitness, "distance": self.distance,
            "exploded": self.exploded, "invalid": self.invalid, "why": self.why,
            "seconds": self.seconds, "steps": self.steps,
            "measures": None if self.measures is None else dict(zip(MEASURES, self.measures)),
        }
        if self.trajectory is not None:
            out["trajectory"] = self.trajectory
        return out

    def to_json(self) -> str:
        """Canonical JSON text (sorted keys): equal results give equal text."""
        return json.dumps(self.to_dict(), sort_keys=True, allow_nan=False,
                          separators=(",", ":"))


def _tick_step(k: int, every: float, dt: float) -> int:
    # The small epsilon keeps k * every == i * dt from landing one step late on
    # a rounding error; the same float operations run in every process.
    return math.ceil(k * every / dt - 1e-9)


#: Called twice at each control tick: (physics step, the index of the op-code a
#: sequence plays or None, False) before the tick reads or sets anything, then
#: (the same, True) after it set its states, before the physics step.
OnTick = Callable[[int, "int | None", bool], None]


def simulate(world: World, controller: A.Controller | A.Sequence, *,
             compiled: CompiledLike | None = None, seconds: float | None = None,
             trajectory: bool = False, absolute: bool = False,
             strict: bool = False, on_tick: OnTick | None = None) -> EvalResult:
    """Play ``controller`` on a freshly built ``world`` and score it.

    ``compiled`` is the compiled form of a tree controller (compiled here with
    :func:`gpdsl.compile` when not given); it is ignored for sequences.
    ``strict`` checks the world after every physics step instead of every
    :data:`CHECK_EVERY` (about twice the cost): evolution confirms its best
    individuals this way, so a glitch between two checks cannot make a best.
    ``on_tick`` watches every control tick (:mod:`gpdsl.world.trace`); the
    result is the same with it as without.
    """
    every_check = 1 if strict else CHECK_EVERY
    creature = world.creature
    if seconds is None:
        seconds = creature.setting("duration")
    if not (math.isfinite(seconds) and seconds >= 0):
        raise ValueError(f"seconds must be finite and non-negative, found {seconds!r}")
    dt = world.dt
    n = max(0, round(seconds / dt))
    acts = world.actuators
    space_step = world.space.step
    pending = world.pending
    substeps = world.substeps
    rec = Recorder(world, controller) if trajectory else None

    op: int | None = None  # index into the sequence of the op-code playing
    if isinstance(controller, A.Sequence):
        # A period shorter than a physics step plays one op-code per step.
        every = max(controller.every or SEQUENCE_PERIOD, dt)
        # code -> (actuator, state index); None for "nothing"
        moves: list[tuple[Any, int] | None] = [None] * (controller.table.nop + 1)
        names = {p.name: i for i, p in enumerate(creature.active)}
        for code, cmd in enumerate(controller.table.commands):
            moves[code] = (acts[names[cmd.component]], cmd.index)
        codes = controller.codes
        ncodes = len(codes)
        per_step = False
        read: Callable[[], tuple[Any, ...]] = tuple
        ctl: Callable[[Sequence[Any]], tuple[int, ...]] | None = None
    else:
        tree: CompiledLike
        if compiled is None:
            from gpdsl.compiler.codegen import compile as compile_controller

            # evaluate() has checked it already; the GA's trees are typed by construction.
            tree = compile_controller(controller, creature, check=False)
        else:
            tree = compiled
        # The generated function itself when there is one: one call less per tick.
        ctl = getattr(tree, "states", tree)
        if tuple(tree.components) != tuple(p.name for p in creature.active):
            raise ValueError("compiled controller's components do not match the creature")
        read = reader(world, tree.sensors)
        every = max(controller.every or dt, dt)
        # No period, or one shorter than a physics step: the hot loop below,
        # unless ticks are watched (the other loop then ticks every step alike).
        per_step = every <= dt and on_tick is None
        codes, ncodes, moves = (), 0, []

    clock = world.clock
    guard = Guard(world)
    behaviour = Behaviour(world)
    record_behaviour = behaviour.record

    def check(t: float) -> float | None:
        x = guard.check(t)
        # Behaviour is sampled at the regular checks only, so strict replays
        # (a check every step) measure what the regular evaluation measured.
        if x is not None:
            step = round(t / dt)
            if step % CHECK_EVERY == 0 or step == n:
                record_behaviour()
        return x

    start = check(0.0)
    # A creature drawn beyond the position bound has exploded before it started.
    exploded = start is None
    start_x = 0.0 if start is None else start
    if exploded:
        n = 0
    good_x, good_t = start_x, 0.0
    if rec is not None:
        rec.record(0.0, op)

    k = 0
    next_tick = 0
    prev: tuple[int, ...] = world.states()
    last = n - 1
    next_check = min(every_check - 1, last)
    done = 0
    i = -1
    try:
        if per_step:
            # The hot loop of tree controllers: kept free of anything per-tick.
            assert ctl is not None  # only a tree controller plays every step
            for i in range(n):
                clock[0] = i * dt
                states = ctl(read())
                if states != prev:
                    for a, s in zip(acts, states):
                        a.set(s)
                    prev = states
                if pending:
                    poll_pending(world)
                space_step(dt)
                if i == next_check:
                    x = check((i + 1) * dt)
                    if x is None:
                        exploded = True
                        break
                    good_x, good_t = x, (i + 1) * dt
                    next_check = min(next_check + every_check, last)
                if rec is not None and (i + 1) % substeps == 0:
                    rec.record((i + 1) * dt, op)
        else:
            for i in range(n):
                if i == next_tick:
                    clock[0] = i * dt
                    if ncodes:
                        op = k % ncodes
                    if on_tick is not None:
                        on_tick(i, op, False)
                    if ctl is not None:
                        states = ctl(read())
                        if states != prev:
                            for a, s in zip(acts, states):
                                a.set(s)
                            prev = states
                    elif op is not None:  # a sequence with codes (op set above)
                        move = moves[codes[op]]
                        if move is not None:
                            move[0].set(move[1])
                    if on_tick is not None:
                        on_tick(i, op, True)
                    k += 1
                    next_tick = _tick_step(k, every, dt)
                if pending:
                    poll_pending(world)
                space_step(dt)
                if i == next_check:
                    x = check((i + 1) * dt)
                    if x is None:
                        exploded = True
                        break
                    good_x, good_t = x, (i + 1) * dt
                    next_check = min(next_check + every_check, last)
                if rec is not None and (i + 1) % substeps == 0:
                    rec.record((i + 1) * dt, op)
        done = i + 1
    except (ValueError, OverflowError):
        # Only non-finite physics gets here (an angle of inf has no remainder).
        exploded = True
        done = max(i, 0)
        guard.reason = "exploded"
        guard.why = f"a sensor read a non-finite value at {done * dt:.2f} s"

    if exploded:
        distance = good_x - start_x
        fitness = PENALTY
        if rec is not None:
            rec.truncate(good_t)
    else:
        distance = good_x - start_x
        fitness = abs(distance) if absolute else distance
    return EvalResult(fitness, distance, exploded, done * dt, done, creature.name,
                      controller.name, rec.result() if rec is not None else None,
                      guard.reason if exploded else None, guard.why if exploded else None,
                      None if exploded else behaviour.measures())


def evaluate(creature: A.Creature, controller: A.Controller | A.Sequence,
             seconds: float | None = None, *, trajectory: bool = False,
             absolute: bool = False, strict: bool = False) -> EvalResult:
    """Build ``creature``, play ``controller`` on it for ``seconds`` (default: the
    creature's ``duration`` setting, 10 s) and score it.

    Raises :class:`~gpdsl.errors.DslTypeError` if the controller does not fit the
    creature; never raises because the physics misbehaved.
    """
    check_controller(controller, creature)
    return simulate(build(creature), controller, seconds=seconds, trajectory=trajectory,
                    absolute=absolute, strict=strict)
