"""How fast do expression trees evaluate? Four evaluators, side by side, in one run.

    python benchmarks/bench_eval.py [--trees 200] [--rounds 7] [--seed 3]

On the same random trees (ramped half-and-half, depths 2 to 6, the full
operator set, over a body with 3 Num sensors and 2 Bool sensors) it times:

* ``interpreter``: :func:`gpdsl.compiler.interpret.interpret`, the oracle;
* ``gpdsl``: the public compiled callable, ``ctl(values)`` (sensor
  sanitising, the tree, the actuator state: everything the simulator pays);
* ``deap``: DEAP's ``gp.compile`` lambda over a ``PrimitiveSetTyped`` with the
  same protected semantics, written as lean as it goes (builtins where they are
  already exact, no input sanitising: its inputs are pre-sanitised for free),
  so the comparison leans in DEAP's favour. Its ``if`` is a function, so it
  evaluates both branches: that is how DEAP works;
* ``hand``: hand-written Python for a few fixed trees (the speed limit).

Every evaluator's results are checked bitwise against the interpreter before
anything is timed. Timings interleave the evaluators round by round (the
machine is shared and noisy) and keep each one's fastest round per tree. The
last line is ``gpdsl/deap eval ratio: R``: the median over trees of gpdsl's
time divided by DEAP's (below 1 means gpdsl is faster).
"""

from __future__ import annotations

import argparse
import math
import operator
import os
import platform
import statistics
import struct
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

import gpdsl
from gpdsl import semantics as S
from gpdsl.compiler import codegen
from gpdsl.compiler.codegen import compile as compile_controller
from gpdsl.compiler.interpret import interpret, sensor_key
from gpdsl.syntax import ast as A

CREATURE = """
creature bench {
  bone a (0, 10) -> (20, 10)
  bone b (20, 10) -> (40, 10)
  joint j a.end b.start
  spring s a.mid b.mid
}
"""
#: DEAP's argument order, and the order the hand-written functions take.
KEYS: tuple[tuple[str, str], ...] = (
    ("angle", "j"), ("elevation", "a"), ("elevation", "b"), ("contact", "a"), ("contact", "b"),
)
STATES_PER_TREE = 32
FAST_PASSES = 20  # passes over the states per timing for the fast evaluators

# --- DEAP, with the same protected semantics --------------------------------------

M = S.MAX
_sqrt, _log, _exp = math.sqrt, math.log, math.exp


def _add(a: float, b: float) -> float:
    r = a + b
    return S.finite(r) if r > M or r < -M else r


def _sub(a: float, b: float) -> float:
    r = a - b
    return S.finite(r) if r > M or r < -M else r


def _mul(a: float, b: float) -> float:
    r = a * b
    return S.finite(r) if r > M or r < -M else r


def _div(a: float, b: float) -> float:
    if b:
        r = a / b
        return S.finite(r) if r > M or r < -M else r
    return 1.0


def _sqrt_p(x: float) -> float:
    return _sqrt(abs(x))


def _log_p(x: float) -> float:
    return _log(abs(x)) if x else 0.0


def _exp_p(x: float) -> float:
    try:
        return _exp(x)
    except OverflowError:
        return M


def _if(c: bool, a: Any, b: Any) -> Any:
    return a if c else b


def deap_pset() -> Any:
    from deap import gp  # type: ignore[import-untyped]

    pset = gp.PrimitiveSetTyped("MAIN", [float, float, float, bool, bool], float)
    prims: list[tuple[str, Callable[..., Any], list[type], type]] = [
        ("add", _add, [float, float], float), ("sub", _sub, [float, float], float),
        ("mul", _mul, [float, float], float), ("div", _div, [float, float], float),
        ("pow", S.pow_finite, [float, float], float),
        ("neg", operator.neg, [float], float), ("sin", math.sin, [float], float),
        ("cos", math.cos, [float], float), ("sqrt", _sqrt_p, [float], float),
        ("log", _log_p, [float], float), ("exp", _exp_p, [float], float),
        ("gt", operator.gt, [float, float], bool), ("ge", operator.ge, [float, float], bool),
        ("lt", operator.lt, [float, float], bool), ("le", operator.le, [float, float], bool),
        ("and_", operator.and_, [bool, bool], bool), ("or_", operator.or_, [bool, bool], bool),
        ("xor", operator.xor, [bool, bool], bool),
    ]
    for name, fn, args, ret in prims:
        pset.addPrimitive(fn, args, ret, name=name)
    pset.addPrimitive(operator.not_, [bool], bool, name="not_")
    pset.addPrimitive(_if, [bool, float, float], float, name="if_num")
    pset.addPrimitive(_if, [bool, bool, bool], bool, name="if_bool")
    return pset


_DEAP_NAMES = {
    ("u", "-"): "neg", ("u", "sin"): "sin", ("u", "cos"): "cos", ("u", "sqrt"): "sqrt",
    ("u", "log"): "log", ("u", "exp"): "exp", ("u", "not"): "not_",
    ("b", "+"): "add", ("b", "-"): "sub", ("b", "*"): "mul", ("b", "/"): "div",
    ("b", "**"): "pow", ("b", ">"): "gt", ("b", ">="): "ge", ("b", "<"): "lt",
    ("b", "<="): "le", ("b", "and"): "and_", ("b", "or"): "or_", ("b", "xor"): "xor",
}


def to_deap(tree: A.Expr, pset: Any) -> Any:
    """The same tree as a DEAP PrimitiveTree (prefix order, iterative)."""
    from deap import gp  # type: ignore[import-untyped]

    prims = {p.name: p for ps in pset.primitives.values() for p in ps}
    args = {key: pset.mapping[f"ARG{i}"] for i, key in enumerate(KEYS)}
    out = []
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, A.Num):
            out.append(gp.Terminal(node.value, False, float))
        elif isinstance(node, A.Bool):
            out.append(gp.Terminal(node.value, False, bool))
        elif isinstance(node, A.Sensor):
            out.append(args[sensor_key(node)])
        elif isinstance(node, A.If):
            out.append(prims["if_num" if node.type is A.Type.NUM else "if_bool"])
        elif isinstance(node, A.Unary):
            out.append(prims[_DEAP_NAMES[("u", node.op)]])
        elif isinstance(node, A.Binary):
            out.append(prims[_DEAP_NAMES[("b", node.op)]])
        stack.extend(reversed(node.children))
    return gp.PrimitiveTree(out)


# --- hand-written Python for a few fixed trees ------------------------------------------

HAND_TREES = {
    "h1": "if contact(a) then angle(j) * 0.5 - elevation(b) else sin(elevation(a)) * 2",
    "h2": "(angle(j) + elevation(a)) / (elevation(b) - 1.5)",
    "h3": "if angle(j) > 30 and not contact(b) then 2 else if elevation(a) < -10 then -2 "
          "else 0",
    "h4": "sqrt(angle(j) * angle(j) + elevation(a) * elevation(a)) - exp(sin(elevation(b)))",
}


# Written as tight as a careful person would: overflow tests inline, and only
# where overflow is possible.
_sin, _cos = math.sin, math.cos


def h1(j: float, ea: float, eb: float, ca: bool, cb: bool) -> float:
    if ca:
        r = j * 0.5 - eb
        return S.finite(r) if r > M or r < -M else r
    return _sin(ea) * 2.0


def h2(j: float, ea: float, eb: float, ca: bool, cb: bool) -> float:
    d = eb - 1.5  # cannot overflow
    if not d:
        return 1.0
    n = j + ea
    if n > M or n < -M:
        n = S.finite(n)
    r = n / d
    return S.finite(r) if r > M or r < -M else r


def h3(j: float, ea: float, eb: float, ca: bool, cb: bool) -> float:
    if j > 30.0 and not cb:
        return 2.0
    return -2.0 if ea < -10.0 else 0.0


def h4(j: float, ea: float, eb: float, ca: bool, cb: bool) -> float:
    x = j * j + ea * ea  # >= 0; each part and the sum can only overflow upwards
    if x > M:
        x = min(j * j, M) + min(ea * ea, M)
        if x > M:
            x = M
    return _sqrt(x) - _exp(_sin(eb))


HAND: dict[str, Callable[..., float]] = {"h1": h1, "h2": h2, "h3": h3, "h4": h4}

# --- trees and states ----------------------------------------------------------------------


def random_trees(creature: A.Creature, rng: np.random.Generator, n: int) -> list[A.Expr]:
    from gpdsl.genome.generate import ramped_half_and_half

    population = ramped_half_and_half(creature, rng, n, 2, 6)
    return [ctl.assigns[0].expr for ctl in population]


def random_states(rng: np.random.Generator, n: int) -> list[dict[tuple[str, str], Any]]:
    states = []
    for _ in range(n):
        states.append({
            ("angle", "j"): float(rng.uniform(-180.0, 180.0)),
            ("elevation", "a"): float(rng.uniform(-180.0, 180.0)),
            ("elevation", "b"): float(rng.uniform(-180.0, 180.0)),
            ("contact", "a"): bool(rng.random() < 0.5),
            ("contact", "b"): bool(rng.random() < 0.5),
        })
    return states


def same(a: object, b: object) -> bool:
    if type(a) is not type(b):
        return False
    if isinstance(a, float):
        return struct.pack("<d", a) == struct.pack("<d", b)  # type: ignore[arg-type]
    return a == b


# --- timing ------------------------------------------------------------------------------


def _time(fn: Callable[[], None], calls: int) -> float:
    t0 = time.perf_counter_ns()
    fn()
    return (time.perf_counter_ns() - t0) / calls


class Case:
    """One tree and its evaluators, each a closure looping over the states."""

    def __init__(self, tree: A.Expr, creature: A.Creature, states: list[dict[Any, Any]],
                 pset: Any, hand: Callable[..., float] | None = None) -> None:
        from deap import gp  # type: ignore[import-untyped]

        self.tree = tree
        ctl = compile_controller(A.Controller("c", creature.name, (A.Assign("s", tree),)), creature)
        self.ctl = ctl
        deap_fn = gp.compile(to_deap(tree, pset), pset)
        args = [tuple(s[k] for k in KEYS) for s in states]
        values = [[s[k] for k in ctl.sensors] for s in states]
        want = [interpret(tree, s) for s in states]
        for w, v, a in zip(want, values, args):
            assert same(ctl.roots(v)[0], w), (tree, v)
            assert ctl(v) == (S.actuator_state(w),), (tree, v)
            assert same(deap_fn(*a), w), (tree, a)
            if hand is not None:
                assert same(hand(*a), w), (tree, a)
        n = len(states)

        def run_interp() -> None:
            for s in states:
                interpret(tree, s)

        def run_gpdsl() -> None:
            for _ in range(FAST_PASSES):
                for v in values:
                    ctl(v)

        def run_deap() -> None:
            for _ in range(FAST_PASSES):
                for a in args:
                    deap_fn(*a)

        self.runs: dict[str, tuple[Callable[[], None], int]] = {
            "interpreter": (run_interp, n),
            "gpdsl": (run_gpdsl, n * FAST_PASSES),
            "deap": (run_deap, n * FAST_PASSES),
        }
        if hand is not None:
            def run_hand() -> None:
                for _ in range(FAST_PASSES):
                    for a in args:
                        hand(*a)

            self.runs["hand"] = (run_hand, n * FAST_PASSES)
        self.best: dict[str, float] = {k: math.inf for k in self.runs}

    def round(self, shift: int) -> None:
        names = list(self.runs)
        names = names[shift % len(names):] + names[:shift % len(names)]
        for name in names:
            fn, calls = self.runs[name]
            self.best[name] = min(self.best[name], _time(fn, calls))


def compile_times(trees: Sequence[A.Expr], creature: A.Creature, pset: Any,
                  rounds: int) -> dict[str, list[float]]:
    """Per-tree compile time (best of ``rounds``), in ns: gpdsl from scratch with
    its type check (the default), without it (as the GA compiles), from its
    cache (a tree seen before), and DEAP's ``gp.compile``."""
    from deap import gp  # type: ignore[import-untyped]

    best = {k: [math.inf] * len(trees) for k in ("gpdsl", "gpdsl unchecked", "gpdsl cached",
                                                  "deap")}
    ctls = [A.Controller("c", creature.name, (A.Assign("s", t),)) for t in trees]
    dtrees = [to_deap(t, pset) for t in trees]
    for _ in range(rounds):
        for i, (ctl, dt) in enumerate(zip(ctls, dtrees)):
            codegen.clear_cache()
            t0 = time.perf_counter_ns()
            compile_controller(ctl, creature)
            t1 = time.perf_counter_ns()
            compile_controller(ctl, creature, check=False)
            t2 = time.perf_counter_ns()
            codegen.clear_cache()
            t3 = time.perf_counter_ns()
            compile_controller(ctl, creature, check=False)
            t4 = time.perf_counter_ns()
            gp.compile(dt, pset)
            t5 = time.perf_counter_ns()
            for key, ns in (("gpdsl", t1 - t0), ("gpdsl cached", t2 - t1),
                            ("gpdsl unchecked", t4 - t3), ("deap", t5 - t4)):
                best[key][i] = min(best[key][i], ns)
    return best


# --- depth probes ----------------------------------------------------------------------------


def spine(depth: int) -> A.Expr:
    """A tree ``depth`` nodes deep mixing every kind of node along its spine."""
    j, ea, ca = A.Sensor("angle", ("j",)), A.Sensor("elevation", ("a",)), \
        A.Sensor("contact", ("a",))
    node: A.Expr = ea
    for level in range(depth - 1):
        match level % 5:
            case 0:
                node = A.Binary("+", node, A.Num(0.5))
            case 1:
                node = A.Unary("sin", node)
            case 2:
                node = A.If(ca, node, j)
            case 3:
                node = A.Binary("*", j, node)
            case _:
                node = A.If(A.Unary("not", ca), A.Num(1.0), node)
    return node


def probe(depths: Sequence[int], creature: A.Creature, pset: Any) -> dict[str, int]:
    from deap import gp  # type: ignore[import-untyped]

    state = random_states(np.random.default_rng(0), 1)[0]
    args = tuple(state[k] for k in KEYS)
    deepest = {"interpreter": 0, "gpdsl": 0, "deap": 0}
    for d in depths:
        tree = spine(d)
        assert A.depth(tree) == d
        try:
            want = interpret(tree, state)
            deepest["interpreter"] = d
        except Exception:  # noqa: BLE001 - a probe records what fails
            continue
        try:
            ctl = compile_controller(A.Controller("c", creature.name, (A.Assign("s", tree),)),
                                creature)
            if same(ctl.roots([state[k] for k in ctl.sensors])[0], want):
                deepest["gpdsl"] = d
        except Exception:  # noqa: BLE001
            pass
        try:
            if same(gp.compile(to_deap(tree, pset), pset)(*args), want):
                deepest["deap"] = d
        except (Exception, MemoryError):  # noqa: BLE001 - DEAP raises MemoryError/SyntaxError
            pass
    return deepest


# --- main --------------------------------------------------------------------------------------


def cpu_name() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def main(argv: Sequence[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trees", type=int, default=200)
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--seed", type=int, default=3)
    opts = ap.parse_args(argv)

    module = gpdsl.check(gpdsl.parse(CREATURE))
    creature = module.creatures[0]
    rng = np.random.default_rng(opts.seed)
    trees = random_trees(creature, rng, opts.trees)
    states = random_states(rng, STATES_PER_TREE)
    pset = deap_pset()

    print(f"machine: {cpu_name()}, {os.cpu_count()} cores, "
          f"{platform.python_implementation()} {platform.python_version()}, {sys.platform}")
    sizes = [A.size(t) for t in trees]
    print(f"{len(trees)} trees (ramped half-and-half, depth 2-6): size median "
          f"{statistics.median(sizes):g}, max {max(sizes)}; {len(states)} sensor states each; "
          f"best of {opts.rounds} interleaved rounds")

    cases = [Case(t, creature, states, pset) for t in trees]
    hand_trees = {}
    for name, src in HAND_TREES.items():
        hand = gpdsl.parse(CREATURE + f"controller c for bench {{ s = {src} }}").decls[1]
        assert isinstance(hand, A.Controller)
        hand_trees[name] = hand.tree("s")
    hand_cases = {name: Case(t, creature, states, pset, HAND[name])
                  for name, t in hand_trees.items()}
    for r in range(opts.rounds):
        for i, case in enumerate([*cases, *hand_cases.values()]):
            case.round(r + i)

    def med(name: str) -> float:
        return statistics.median(c.best[name] for c in cases)

    print("per-call time, median over trees (ns):")
    for name in ("interpreter", "gpdsl", "deap"):
        print(f"  {name:<12} {med(name):10.0f}")
    ratio_gd = statistics.median(c.best["gpdsl"] / c.best["deap"] for c in cases)
    ratio_ig = statistics.median(c.best["interpreter"] / c.best["gpdsl"] for c in cases)
    worst_gd = max(c.best["gpdsl"] / c.best["deap"] for c in cases)
    print(f"interpreter/gpdsl ratio (median over trees): {ratio_ig:.1f}")
    print(f"gpdsl/deap ratio: median {ratio_gd:.3f}, worst tree {worst_gd:.3f}")

    print("hand-written trees (ns per call):  interpreter     gpdsl      deap      hand"
          "   gpdsl/hand")
    for name, case in hand_cases.items():
        b = case.best
        print(f"  {name}: {HAND_TREES[name][:40]:<40} {b['interpreter']:8.0f} "
              f"{b['gpdsl']:9.0f} {b['deap']:9.0f} {b['hand']:9.0f} "
              f"{b['gpdsl'] / b['hand']:10.2f}")

    times = compile_times(trees, creature, pset, rounds=3)
    print("compile time per tree, median (us): " + ", ".join(
        f"{k} {statistics.median(v) / 1e3:.1f}" for k, v in times.items()))

    depths = (100, 200, 1000, 10_000)
    deepest = probe(depths, creature, pset)
    print(f"deepest tree handled (probed {', '.join(map(str, depths))}): "
          + ", ".join(f"{k} {v}" for k, v in deepest.items()))
    print(f"gpdsl/deap eval ratio: {ratio_gd:.3f}")


if __name__ == "__main__":
    main()
