"""The canonical printer: round-trip, idempotence, minimal parentheses, comments."""

from __future__ import annotations

import math
import struct
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl
import gpdsl.strategies as gs
from gpdsl.syntax import ast as A
from tests.conftest import examples

CREATURES = sorted(Path(__file__).parent.parent.glob("creatures/*.gp"))
WIDTHS = st.sampled_from([24, 40, 60, 88, 120])


def bits(x: float) -> bytes:
    return struct.pack("<d", x)


def dump_module(m: A.Module) -> str:
    """A bitwise-exact rendering: repr of every float, so -0.0 != 0.0."""
    out = []
    for d in m.decls:
        if isinstance(d, A.Controller):
            out.append(repr((d.name, d.creature, d.every,
                             [(a.target, A.dump(a.expr)) for a in d.assigns])))
        else:
            out.append(repr(d))
    return "\n".join(out)


def example_creatures() -> list[A.Creature]:
    found = [c for p in CREATURES for c in gpdsl.load(p).creatures]
    return found


@st.composite
def programs(draw) -> A.Module:
    """A module: a creature (an example one or a random one) with a tree
    controller and a sequence for it."""
    pool = example_creatures()
    if pool and draw(st.booleans()):
        creature = draw(st.sampled_from(pool))
    else:
        creature = draw(gs.creatures())
    decls: list[A.Decl] = [creature]
    if creature.active:
        decls.append(draw(gs.controllers(creature, name="tree")))
    decls.append(draw(gs.sequences(creature, name="seq")))
    return A.Module(tuple(decls))


@settings(max_examples=examples(1000))
@given(programs(), WIDTHS)
def test_parse_format_roundtrip(module: A.Module, width: int) -> None:
    gpdsl.check(module)
    text = gpdsl.format(module, width=width)
    back = gpdsl.parse(text)
    assert back == module
    assert dump_module(back) == dump_module(module)


@settings(max_examples=examples(1000))
@given(programs(), WIDTHS, WIDTHS)
def test_format_is_idempotent(module: A.Module, width: int, other: int) -> None:
    canonical = gpdsl.format(module, width=width)
    assert gpdsl.format(gpdsl.parse(canonical), width=width) == canonical
    # A program laid out at one width reformats to the canonical text at another.
    relaid = gpdsl.format(gpdsl.parse(gpdsl.format(module, width=other)), width=width)
    assert relaid == canonical


@settings(max_examples=examples(1000))
@given(st.floats(allow_nan=False, allow_infinity=False))
def test_every_float_constant_roundtrips_bitwise(x: float) -> None:
    creature = gpdsl.parse("creature c { bone a (0, 0) -> (1, 0) claw k a.end "
                           "bone b (1, 0) -> (2, 0) joint j a.end b.start "
                           "spring s a.mid b.mid }").decls[0]
    for tree in (A.Num(x), A.Binary("**", A.Num(x), A.Num(x)), A.Unary("-", A.Num(x)),
                 A.Binary("-", A.Sensor("angle", ("j",)), A.Num(x))):
        ctl = A.Controller("k2", "c", (A.Assign("s", tree), A.Assign("k", A.Bool(True))))
        back = gpdsl.parse(gpdsl.format(A.Module((creature, ctl)))).decls[1]
        got = back.assigns[0].expr
        assert got == tree
        assert [bits(n.value) for _, n in A.walk(got) if isinstance(n, A.Num)] == \
            [bits(n.value) for _, n in A.walk(tree) if isinstance(n, A.Num)]


def test_large_floats_stay_floats() -> None:
    assert gpdsl.format(A.Num(100.0)) == "100.0"
    assert gpdsl.format(A.Num(1e16)) == "1e+16"
    assert gpdsl.format(A.Num(-0.0)) == "-0.0"
    assert gpdsl.format(A.Num(5e-324)) == "5e-324"


J = A.Sensor("angle", ("j",))
K = A.Sensor("elevation", ("a",))
C = A.Sensor("contact", ("a",))


@pytest.mark.parametrize(
    "tree, text",
    [
        (A.Binary("*", A.Binary("+", J, K), J), "(angle(j) + elevation(a)) * angle(j)"),
        (A.Binary("+", A.Binary("*", J, K), J), "angle(j) * elevation(a) + angle(j)"),
        (A.Binary("-", J, A.Binary("-", K, J)), "angle(j) - (elevation(a) - angle(j))"),
        (A.Binary("-", A.Binary("-", J, K), J), "angle(j) - elevation(a) - angle(j)"),
        (A.Binary("**", J, A.Binary("**", K, J)), "angle(j) ** elevation(a) ** angle(j)"),
        (A.Binary("**", A.Binary("**", J, K), J), "(angle(j) ** elevation(a)) ** angle(j)"),
        (A.Unary("-", A.Binary("**", J, K)), "-angle(j) ** elevation(a)"),
        (A.Binary("**", A.Unary("-", J), K), "(-angle(j)) ** elevation(a)"),
        (A.Binary("**", A.Num(-2.0), K), "(-2.0) ** elevation(a)"),
        (A.Binary("**", K, A.Num(-2.0)), "elevation(a) ** -2.0"),
        (A.Binary("*", K, A.Num(-2.0)), "elevation(a) * -2.0"),
        (A.Unary("-", A.Num(2.0)), "-(2.0)"),
        (A.Unary("-", A.Unary("-", J)), "-(-angle(j))"),
        (A.Unary("not", A.Binary("and", C, C)), "not (contact(a) and contact(a))"),
        (A.Binary("and", A.Unary("not", C), C), "not contact(a) and contact(a)"),
        (A.Unary("not", A.Binary(">", J, K)), "not angle(j) > elevation(a)"),
        (A.Binary("or", A.Binary("and", C, C), C), "contact(a) and contact(a) or contact(a)"),
        (A.Binary("and", A.Binary("or", C, C), C), "(contact(a) or contact(a)) and contact(a)"),
        (A.Binary("+", A.If(C, J, K), J), "(if contact(a) then angle(j) else elevation(a)) + angle(j)"),
        (A.If(C, A.If(C, J, K), A.If(C, J, K)),
         "if contact(a) then if contact(a) then angle(j) else elevation(a) "
         "else if contact(a) then angle(j) else elevation(a)"),
        (A.Unary("sin", A.Binary("+", J, K)), "sin(angle(j) + elevation(a))"),
        (A.Binary(">", A.Binary("+", J, K), A.Num(-1.0)), "angle(j) + elevation(a) > -1.0"),
    ],
)
def test_minimal_parentheses(tree: A.Expr, text: str) -> None:
    assert gpdsl.format(tree, width=200) == text


def test_long_expressions_break_readably() -> None:
    tree: A.Expr = J
    for i in range(12):
        tree = A.Binary("+" if i % 2 else "*", tree, A.Unary("sin", A.Binary("-", K, A.Num(float(i)))))
    out = gpdsl.format(A.Assign("s", tree), width=60)
    lines = out.splitlines()
    assert len(lines) > 3
    assert all(len(line) <= 60 for line in lines), out
    assert lines[0] == "s ="


def test_deep_tree_prints_flat_beyond_the_break_depth() -> None:
    tree: A.Expr = J
    for _ in range(5000):
        tree = A.Binary("+", A.Num(1.0), tree)
    out = gpdsl.format(tree, width=40)
    assert gpdsl.format(gpdsl.parse(
        "creature c { bone a (0, 0) -> (1, 0) bone b (1, 0) -> (2, 0) joint j a.end b.start "
        "spring s a.mid b.mid }\ncontroller k for c {\n    s = " + out + "\n}"
    ).decls[1].assigns[0].expr, width=40) == out


COMMENTED = """\
# A file-level comment
creature c {  # header comment
    # before the first bone
    bone a (0.0, 0.0) -> (10.0, 0.0)  # after a
    bone b (10.0, 0.0) -> (20.0, 0.0)
    joint j a.end b.start
    spring s a.mid b.mid  # the only spring
    # closing comment of c
}  # after c

# before k
controller k for c {
    # before s
    s = angle(j) * 2.0  # after s
}

sequence q for c every 0.25 {  # header of q
    s.contract s.relax nop
    # inside q
}

# the end
"""


def test_comments_survive_formatting() -> None:
    module = gpdsl.parse(COMMENTED)
    assert gpdsl.format(module) == COMMENTED
    # Comments take no part in equality.
    bare = gpdsl.parse("\n".join(line.split("#")[0] for line in COMMENTED.splitlines()))
    assert bare == module


def test_comment_inside_an_expression_moves_to_its_statement() -> None:
    src = ("creature c { bone a (0, 0) -> (1, 0) bone b (1, 0) -> (2, 0) joint j a.end b.start "
           "spring s a.mid b.mid }\ncontroller k for c {\n    s = angle(j)  # inside\n"
           "        * 2.0\n}\n")
    out = gpdsl.format(gpdsl.parse(src))
    assert "    # inside\n    s = angle(j) * 2.0\n" in out
    assert gpdsl.format(gpdsl.parse(out)) == out


def test_sequence_lines_wrap_at_width() -> None:
    module = gpdsl.parse("creature c { bone a (0, 0) -> (1, 0) bone b (1, 0) -> (2, 0) "
                         "spring s a.mid b.mid }\nsequence q for c { "
                         + "s.contract s.stretch nop " * 20 + "}")
    out = gpdsl.format(module, width=50)
    body = out.split("sequence q for c {\n")[1].splitlines()[:-1]
    assert len(body) > 5 and all(len(line) <= 50 for line in body)
    assert gpdsl.parse(out) == module


@pytest.mark.skipif(not CREATURES, reason="no example creatures yet")
@pytest.mark.parametrize("path", CREATURES, ids=lambda p: p.name)
def test_example_files_are_canonical(path: Path) -> None:
    text = path.read_text()
    assert gpdsl.format(gpdsl.parse(text)) == text


def test_nan_free_numbers_in_declarations_roundtrip() -> None:
    src = ("creature c {\n    bone a (-0.0, 1e-05) -> (1e+16, 2.5) mass 0.1 radius 3.0 "
           "friction 0.0\n    gravity -0.0\n}\n")
    m = gpdsl.parse(src)
    assert gpdsl.format(m) == src
    assert math.copysign(1.0, m.decls[0].body[0].start[0]) < 0
