"""Parse and print a 2,000-line program: gpdsl's LALR parser against lark's Earley
on the same grammar, measured side by side in one run.

    python benchmarks/bench_parse.py

Prints the medians and the ratios; the last line is ``earley/lalr parse ratio: R``.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
from lark import Lark

import gpdsl
from gpdsl.syntax import ast as A
from gpdsl.syntax.parser import _grammar_text


def program(lines: int, seed: int = 0) -> str:
    rng = np.random.default_rng(seed)
    bones = [A.Bone(f"b{i}", (10.0 * i, 50.0), (10.0 * i + 10, 50.0)) for i in range(8)]
    joints = [A.Joint(f"j{i}", A.Point(f"b{i}", "end"), A.Point(f"b{i + 1}", "start"))
              for i in range(7)]
    springs = [A.Spring(f"s{i}", A.Point(f"b{i}", "mid"), A.Point(f"b{i + 1}", "mid"))
               for i in range(7)]
    creature = A.Creature("long", (*bones, *joints, *springs))

    def tree(depth: int) -> A.Expr:
        if depth == 0 or rng.random() < 0.2:
            if rng.random() < 0.5:
                return A.Sensor("angle", (f"j{rng.integers(7)}",))
            return A.Num(float(np.round(rng.normal() * 10, 3)))
        op = ("+", "-", "*", "/")[rng.integers(4)]
        return A.Binary(op, tree(depth - 1), tree(depth - 1))

    decls: list[A.Decl] = [creature]
    text = gpdsl.format(A.Module(tuple(decls)))
    i = 0
    while text.count("\n") < lines:
        ctl = A.Controller(f"k{i}", "long",
                           tuple(A.Assign(s.name, tree(4)) for s in springs))
        decls.append(ctl)
        i += 1
        text = gpdsl.format(A.Module(tuple(decls)))
    return text


def timed(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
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


if __name__ == "__main__":
    main()
