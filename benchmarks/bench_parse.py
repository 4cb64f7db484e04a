"""Parse, check and print gpdsl programs: LALR against Earley, scaling, deep input.

    python benchmarks/bench_parse.py

Three parts, measured in one run:

1. a 2,000-line program parsed by gpdsl's LALR parser and by lark's Earley on the
   same grammar (``earley/lalr parse ratio: R``);
2. ``gpdsl.parse`` and ``gpdsl.check`` time per 1,000 lines of a 1,000-line and a
   40,000-line program (one creature whose size grows with the program, a tree
   for each of its springs, a sequence, comments): both must be linear, so
   ``... per-1000-lines ratio 40k/1k: X`` stays below 1.5;
3. how long rejecting a 100,000-deep expression takes, for each construct that
   nests (the limit is 10,000 levels): well under a second each.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
from lark import Lark

import gpdsl
from gpdsl.errors import DslSyntaxError
from gpdsl.syntax import ast as A
from gpdsl.syntax.parser import _grammar_text


def _tree(rng: np.random.Generator, depth: int, joints: int) -> A.Expr:
    if depth == 0 or rng.random() < 0.2:
        if rng.random() < 0.5:
            return A.Sensor("angle", (f"j{rng.integers(joints)}",))
        return A.Num(float(np.round(rng.normal() * 10, 3)))
    op = ("+", "-", "*", "/")[rng.integers(4)]
    return A.Binary(op, _tree(rng, depth - 1, joints), _tree(rng, depth - 1, joints))


def program(lines: int, seed: int = 0) -> str:
    """The 2,000-line program of part 1: a small creature, many controllers."""
    rng = np.random.default_rng(seed)
    bones = [A.Bone(f"b{i}", (10.0 * i, 50.0), (10.0 * i + 10, 50.0)) for i in range(8)]
    joints = [A.Joint(f"j{i}", A.Point(f"b{i}", "end"), A.Point(f"b{i + 1}", "start"))
              for i in range(7)]
    springs = [A.Spring(f"s{i}", A.Point(f"b{i}", "mid"), A.Point(f"b{i + 1}", "mid"))
               for i in range(7)]
    creature = A.Creature("long", (*bones, *joints, *springs))
    decls: list[A.Decl] = [creature]
    text = gpdsl.format(A.Module(tuple(decls)))
    i = 0
    while text.count("\n") < lines:
        ctl = A.Controller(f"k{i}", "long",
                           tuple(A.Assign(s.name, _tree(rng, 4, 7)) for s in springs))
        decls.append(ctl)
        i += 1
        text = gpdsl.format(A.Module(tuple(decls)))
    return text


def big_program(lines: int, seed: int = 0) -> str:
    """About ``lines`` lines: a chain creature of k segments (k + 1 bones, k joints,
    k springs), a controller with a one-line tree per spring, a sequence of 2k
    commands, and a comment every 25 lines."""
    k = max(2, round(lines / 4.6))
    rng = np.random.default_rng(seed)
    bones = [A.Bone(f"b{i}", (10.0 * i, 50.0), (10.0 * i + 10, 50.0)) for i in range(k + 1)]
    joints = [A.Joint(f"j{i}", A.Point(f"b{i}", "end"), A.Point(f"b{i + 1}", "start"))
              for i in range(k)]
    springs = [A.Spring(f"s{i}", A.Point(f"b{i}", "mid"), A.Point(f"b{i + 1}", "mid"))
               for i in range(k)]
    creature = A.Creature("chain", (*bones, *joints, *springs))
    ctl = A.Controller("k", "chain", tuple(A.Assign(s.name, _tree(rng, 2, k)) for s in springs))
    table = A.OpTable.of(creature)
    seq = A.Sequence("q", "chain", table, tuple(int(c) for c in rng.integers(0, len(table), 2 * k)))
    out = []
    for n, line in enumerate(gpdsl.format(A.Module((creature, ctl, seq))).split("\n")):
        if n % 25 == 24 and line.startswith("    ") and not line.startswith("     "):
            out.append("    # a comment, kept with the statement after it")
        out.append(line)
    return "\n".join(out)


def timed(fn, repeat: int, pick=statistics.median) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return pick(times)


DEEP = 100_000
_S = "creature c { bone a (0, 0) -> (1, 0) bone b (1, 0) -> (2, 0) joint j a.end b.start " \
     "spring s a.mid b.mid }\ncontroller k for c { s = "
DEEP_INPUTS = {
    "if (then)": "if true then " * DEEP + "1" + " else 1" * DEEP,
    "if (else)": "if true then 1 else " * DEEP + "1",
    "**": "1 ** " * DEEP + "1",
    "+ chain": "1 + " * DEEP + "1",
    "unary -": "-" * DEEP + "1",
    "not": "not " * DEEP + "true",
    "( )": "(" * DEEP + "1" + ")" * DEEP,
    "sin( )": "sin(" * DEEP + "1" + ")" * DEEP,
}


def main() -> None:
    # 1. LALR against Earley.
    text = program(2000)
    print(f"program: {text.count(chr(10))} lines, {len(text)} characters")
    earley = Lark(_grammar_text(), parser="earley", lexer="dynamic")
    lalr = gpdsl.syntax.parser.grammar()
    module = gpdsl.parse(text)
    t_lalr = timed(lambda: lalr.parse(text), 5)
    t_earley = timed(lambda: earley.parse(text), 2)
    t_parse = timed(lambda: gpdsl.parse(text), 5)
    t_check = timed(lambda: gpdsl.check(module), 5)
    t_format = timed(lambda: gpdsl.format(module), 5)
    print(f"lark LALR parse tree:      {t_lalr * 1e3:9.1f} ms")
    print(f"lark Earley parse tree:    {t_earley * 1e3:9.1f} ms")
    print(f"gpdsl.parse (to AST):      {t_parse * 1e3:9.1f} ms")
    print(f"gpdsl.check:               {t_check * 1e3:9.1f} ms")
    print(f"gpdsl.format:              {t_format * 1e3:9.1f} ms")
    print(f"earley/lalr parse ratio: {t_earley / t_lalr:.1f}")

    # 2. Linear scaling: time per 1,000 lines at 1,000 and 40,000 lines.
    print()
    per: dict[int, tuple[float, float]] = {}
    for lines, repeat in ((1_000, 7), (40_000, 3)):
        big = big_program(lines)
        n = big.count("\n") + 1
        parsed = gpdsl.parse(big)
        gpdsl.check(parsed)
        # The best of a few runs: the least disturbed by whatever else the machine does.
        tp = timed(lambda: gpdsl.parse(big), repeat, min) / n * 1000
        tc = timed(lambda: gpdsl.check(parsed), repeat, min) / n * 1000
        per[lines] = (tp, tc)
        print(f"{n:6d} lines: parse {tp * 1e3:7.1f} ms, check {tc * 1e3:6.2f} ms per 1,000 lines")
    (p1, c1), (p40, c40) = per[1_000], per[40_000]
    print(f"parse per-1000-lines ratio 40k/1k: {p40 / p1:.2f}")
    print(f"check per-1000-lines ratio 40k/1k: {c40 / c1:.2f}")

    # 3. Too-deep input is rejected before lark parses it.
    print()
    print(f"rejecting a {DEEP:,}-deep expression (the limit is "
          f"{gpdsl.syntax.parser.MAX_DEPTH:,} levels):")
    for name, body in DEEP_INPUTS.items():
        source = _S + body + " }\n"

        def reject(source: str = source) -> None:
            try:
                gpdsl.parse(source)
            except DslSyntaxError as err:
                assert "nested too deeply" in err.message, err.message
            else:  # pragma: no cover - a bug
                raise AssertionError("accepted")

        print(f"  {name:10s} {timed(reject, 3) * 1e3:7.1f} ms")


if __name__ == "__main__":
    main()
