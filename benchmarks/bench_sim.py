"""Playback overhead: evaluations against bare physics, side by side in one run.

For each example creature in ``creatures/`` this times, interleaved over several
rounds (the machine is shared and noisy: medians are printed):

(a) a full ten-second evaluation with the creature's sequence controller;
(b) a full ten-second evaluation with its tree controller evaluated every physics
    step (a declared ``every`` is dropped: the per-step case is the expensive one);
(c) bare ``space.step`` of the same built world, with no controller and no sensor
    reads, for the same number of steps. "The same world" is taken literally: it
    *replays* the actuator state changes that (a), respectively (b), made, at the
    same steps (recorded in an untimed run beforehand), so it does the same physics,
    and the ratio measures what playback adds: controller calls, sensor reads, tick
    scheduling, explosion checks. A walking creature costs pymunk more than a
    standing one; that is physics, not playback, so an idle world is printed as
    well, for reference only. Each replay ends where its evaluation ended, bit for
    bit (checked), or the benchmark fails.

(a) and (b) play on freshly built worlds with the tree compiled beforehand
(build and compile times are printed separately). Targets: sequence/bare <= 1.1,
tree/bare <= 1.5. The last line is the worst tree/bare ratio over the creatures.

Run: ``python benchmarks/bench_sim.py [--rounds N]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import glob
import os
import statistics
import sys
import time
from typing import Any

from gpdsl import check, load
from gpdsl.compiler.codegen import compile as compile_controller
from gpdsl.syntax import ast as A
from gpdsl.world.actuators import poll_pending
from gpdsl.world.build import World, build
from gpdsl.world.simulate import simulate

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SECONDS = 10.0

Event = tuple[int, int, int]  # (physics step, actuator index, state)


class _Spy:
    """Stands in for an actuator during the recording run; logs every set()."""

    __slots__ = ("inner", "index", "log", "clock")

    def __init__(self, inner: Any, index: int, log: list[Event], clock: list[int]) -> None:
        self.inner, self.index, self.log, self.clock = inner, index, log, clock

    @property
    def state(self) -> int:
        return self.inner.state

    def set(self, state: int) -> None:
        if state != self.inner.state:
            self.log.append((self.clock[0], self.index, state))
        self.inner.set(state)


def record(creature: A.Creature, ctl: A.Controller | A.Sequence,
           compiled: Any) -> tuple[list[Event], int, tuple[float, float]]:
    """The state changes an evaluation makes, its step count and final position."""
    world = build(creature)
    log: list[Event] = []
    clock = [0]
    world.actuators = tuple(_Spy(a, i, log, clock) for i, a in enumerate(world.actuators))
    inner_step = world.space.step

    def step(dt: float) -> None:
        inner_step(dt)
        clock[0] += 1

    world.space.step = step  # type: ignore[method-assign]
    r = simulate(world, ctl, compiled=compiled, seconds=SECONDS)
    return log, r.steps, world.bones[0].body.position


def replay(world: World, events: list[Event], steps: int) -> float:
    """(c): bare stepping of ``world`` with the recorded state changes applied."""
    acts, pending = world.actuators, world.pending
    step, dt = world.space.step, world.dt
    events = [*events, (steps, -1, -1)]
    j = 0
    at = events[0][0]
    t = time.perf_counter()
    for i in range(steps):
        while i == at:
            acts[events[j][1]].set(events[j][2])
            j += 1
            at = events[j][0]
        if pending:
            poll_pending(world)
        step(dt)
    return time.perf_counter() - t


def played(creature: A.Creature, ctl: A.Controller | A.Sequence, compiled: Any) -> float:
    world = build(creature)
    t = time.perf_counter()
    simulate(world, ctl, compiled=compiled, seconds=SECONDS)
    return time.perf_counter() - t


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=9)
    args = ap.parse_args()
    files = sorted(glob.glob(os.path.join(ROOT, "creatures", "*.gp")))
    worst = 0.0
    print(f"python {sys.version.split()[0]}, {args.rounds} rounds, medians of 10 s evaluations")
    for path in files:
        module = check(load(path))
        for creature in module.creatures:
            ctls = [d for d in module.controllers if d.creature == creature.name]
            seq = next(d for d in ctls if isinstance(d, A.Sequence))
            tree = dataclasses.replace(next(d for d in ctls if isinstance(d, A.Controller)),
                                       every=None)
            t = time.perf_counter()
            compiled = compile_controller(tree, creature)
            t_compile = time.perf_counter() - t
            t = time.perf_counter()
            build(creature)
            t_build = time.perf_counter() - t
            ev_a, steps_a, end_a = record(creature, seq, None)
            ev_b, steps_b, end_b = record(creature, tree, compiled)
            for events, steps, end in ((ev_a, steps_a, end_a), (ev_b, steps_b, end_b)):
                w = build(creature)
                replay(w, events, steps)
                if w.bones[0].body.position != end:
                    raise SystemExit(f"{creature.name}: the replay is not the same physics")
            ta, tb, ca, cb, idle = [], [], [], [], []
            for _ in range(args.rounds):
                ta.append(played(creature, seq, None))
                ca.append(replay(build(creature), ev_a, steps_a))
                tb.append(played(creature, tree, compiled))
                cb.append(replay(build(creature), ev_b, steps_b))
                idle.append(replay(build(creature), [], steps_a))
            a, b, c_a, c_b, c0 = (statistics.median(x) for x in (ta, tb, ca, cb, idle))
            worst = max(worst, b / c_b)
            print(f"{creature.name}: {steps_a} steps; build {t_build * 1e3:.2f} ms, compile "
                  f"{t_compile * 1e3:.2f} ms; tree reads {len(compiled.sensors)} sensor(s); "
                  f"{len(ev_a)} / {len(ev_b)} state changes")
            print(f"  sequence {a * 1e3:6.2f} ms  bare {c_a * 1e3:6.2f} ms   "
                  f"tree {b * 1e3:6.2f} ms  bare {c_b * 1e3:6.2f} ms   "
                  f"idle world {c0 * 1e3:6.2f} ms")
            print(f"  {creature.name} sequence/bare ratio: {a / c_a:.3f}   "
                  f"tree/bare ratio: {b / c_b:.3f}   (against the idle world: "
                  f"{a / c0:.2f}, {b / c0:.2f})")
    print(f"tree/bare ratio: {worst:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
