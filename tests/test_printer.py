"""The canonical printer: round-trip, idempotence, minimal parentheses, comments."""

from __future__ import annotations

import math
import re
import struct
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl
import gpdsl.strategies as gs
from gpdsl.syntax import ast as A
from gpdsl.syntax import printer as P
from gpdsl.syntax.parser import MAX_DEPTH as P_MAX_DEPTH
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


# --- the width guarantee ---------------------------------------------------------------

_NUMBER = r"-?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:e[-+]?[0-9]+)?"
_SENSOR = r"[a-z]+\([A-Za-z0-9_]+(?:, [A-Za-z0-9_]+)*\)"
#: What a line longer than the width may hold: one number or sensor reading, after at
#: most the operator that joins it to the line before.
_LONG_ITEM = re.compile(rf"(?:(?:\*\*|[-+*/<>]=?|and|or|xor) )?({_NUMBER}|{_SENSOR})")


def overlong(text: str, width: int) -> list[str]:
    """The lines of ``text`` that break the width guarantee: longer than ``width``
    and not one item (an atom, or a word of a declaration) too long to fit.
    Comments are kept as written and do not count."""
    deepest = max(P.max_indent(width), len(P.CONTINUE))
    bad = []
    for line in text.split("\n"):
        line = line.split("#", 1)[0].rstrip()  # gpdsl has no strings: '#' starts a comment
        if len(line) <= width:
            continue
        body = line.strip()
        m = _LONG_ITEM.fullmatch(body)
        item = m.group(1) if m else (body if " " not in body else None)
        # Indentation is at most `deepest` and an operator at most 4 wide, so an item
        # that overflows must be too long to fit there.
        if item is None or len(item) <= width - deepest - 4:
            bad.append(line)
    return bad


def test_overlong_catches_lines_that_break_the_guarantee() -> None:
    assert overlong("x" * 50, 40) == []  # one word
    assert overlong("    + " + "1" * 40, 40) == []  # an operator and one long number
    assert overlong("    + 1.0 + " + "2" * 30, 40) != []  # two items
    assert overlong("    bone b  # " + "a long comment " * 5, 40) == []
    assert overlong("    then elevation(b) + elevation(b) + elevation(b)", 40) != []
    assert overlong(" " * 36 + "+ 12345", 40) != []  # indented past max_indent


ISSUE_EXAMPLE = (
    "creature c { bone b (0, 0) -> (1, 0) bone d (1, 0) -> (2, 0) joint j b.end d.start "
    "claw k b.end }\ncontroller q for c { k = if contact(b) then elevation(b) + elevation(b) "
    "+ elevation(b) + elevation(b) > 1234567890.12345 else false }\n")


def test_the_words_before_a_child_count_towards_the_width() -> None:
    # The issue's example: "then " joined to an 85-wide line made an 89-wide one.
    out = gpdsl.format(gpdsl.parse(ISSUE_EXAMPLE))
    assert max(len(line) for line in out.splitlines()) <= P.WIDTH, out
    assert gpdsl.parse(out) == gpdsl.parse(ISSUE_EXAMPLE)
    # "not " and "-" in front of an operand count too.
    long_sum = " + ".join(["elevation(b)"] * 6)
    for src in (f"k = not ({long_sum} > 1.0) and contact(b)",
                f"k = -sin({long_sum}) > 1.0",
                f"k = not {long_sum} > 123456789.0"):
        module = gpdsl.parse(ISSUE_EXAMPLE.split("controller")[0]
                             + "controller q for c { " + src + " }")
        for width in (40, 60, 88):
            text = gpdsl.format(module, width=width)
            assert overlong(text, width) == [], text
            assert gpdsl.parse(text) == module


@settings(max_examples=examples(1000))
@given(programs(), st.sampled_from([24, 40, 60, 88, 120]))
def test_no_line_is_longer_than_the_width(module: A.Module, width: int) -> None:
    text = gpdsl.format(module, width=width)
    assert overlong(text, width) == [], text


_OPS = [*A.ARITH_OPS, *A.COMPARE_OPS, *A.LOGIC_OPS]


@st.composite
def deep_trees(draw) -> A.Expr:
    """A random spine 25 to 150 levels deep (past the 24 the printer used to break
    at), every level a random node kind with the spine in a random slot and
    small random subtrees in the others. Types are mixed: the printer and the
    parser do not look at them."""
    creature = gpdsl.parse(HEAD_C).decls[0]
    side = st.one_of(gs.expressions(creature, A.Type.NUM, max_size=4),
                     gs.expressions(creature, A.Type.BOOL, max_size=4))
    tree = draw(side)
    for _ in range(draw(st.integers(25, 150))):
        kind = draw(st.integers(0, 2))
        if kind == 0:
            tree = A.Unary(draw(st.sampled_from([*A.UNARY_NUM_OPS, "not"])), tree)
        elif kind == 1:
            other = draw(side)
            left = draw(st.booleans())
            tree = A.Binary(draw(st.sampled_from(_OPS)), tree if left else other,
                            other if left else tree)
        else:
            kids = [draw(side), draw(side), draw(side)]
            kids[draw(st.integers(0, 2))] = tree
            tree = A.If(*kids)
    return tree


@settings(max_examples=examples(300))
@given(deep_trees(), st.sampled_from([24, 40, 88]))
def test_deep_random_trees_keep_the_width_and_roundtrip(tree: A.Expr, width: int) -> None:
    text = gpdsl.format(A.Assign("s", tree), width=width)
    assert overlong(text, width) == [], text
    module = gpdsl.parse(HEAD_C + "controller q for c {\n" + text + "}\n")
    assert module.decls[1].assigns[0].expr == tree
    assert gpdsl.format(module.decls[1].assigns[0], width=width) == text


def _deep(kind: str, n: int) -> A.Expr:
    tree: A.Expr = J if kind not in ("not", "if-bool") else C
    for i in range(n):
        if kind == "right-sum":
            tree = A.Binary("+", A.Num(1.0), tree)
        elif kind == "left-sum":
            tree = A.Binary("-", tree, A.Sensor("elevation", ("a",)))
        elif kind == "pow":
            tree = A.Binary("**", K, tree)
        elif kind == "neg":
            tree = A.Unary("-", tree)
        elif kind == "sin":
            tree = A.Unary("sin", tree)
        elif kind == "not":
            tree = A.Unary("not", tree)
        elif kind == "else-if":
            tree = A.If(C, A.Num(float(i)), tree)
        elif kind == "then-if":
            tree = A.If(C, tree, A.Num(float(i)))
        elif kind == "if-bool":
            tree = A.If(tree, C, A.Unary("not", C))
        elif kind == "mixed":
            tree = [A.Binary("*", tree, J), A.Unary("-", tree), A.Binary("**", J, tree),
                    A.If(C, tree, J), A.Binary("+", J, tree)][i % 5]
    return tree


HEAD_C = ("creature c { bone a (0, 0) -> (1, 0) bone b (1, 0) -> (2, 0) joint j a.end b.start "
          "spring s a.mid b.mid claw k a.end }\n")
DEEP_KINDS = ["right-sum", "left-sum", "pow", "neg", "sin", "not", "else-if", "then-if",
              "if-bool", "mixed"]


@pytest.mark.parametrize("kind", DEEP_KINDS)
def test_deep_trees_are_broken_within_the_width(kind: str) -> None:
    # Below 24 levels the printer used to print flat: one line was 18,654 wide.
    tree = _deep(kind, 2000)
    target = "k" if tree.type is A.Type.BOOL else "s"
    for width in (40, 88):
        text = gpdsl.format(A.Assign(target, tree), width=width)
        assert overlong(text, width) == [], kind
        lines = text.splitlines()
        assert max(len(ln) - len(ln.lstrip()) for ln in lines) <= P.max_indent(width)
        module = gpdsl.parse(HEAD_C + "controller q for c {\n" + text + "}\n")
        assert module.decls[1].assigns[0].expr == tree
        # Idempotent: the canonical text reformats to itself.
        assert gpdsl.format(module.decls[1].assigns[0], width=width) == text


def test_the_deepest_trees_print_in_linear_time() -> None:
    # 10,000 levels (the parser's limit) print without recursion; the layout makes one
    # choice per node, so this is quick (no timing asserted, only that it finishes).
    for kind in ("mixed", "else-if", "not"):
        tree = _deep(kind, P_MAX_DEPTH - 1)
        text = gpdsl.format(tree, width=88)
        assert overlong(text, 88) == []


def test_creature_parts_and_headers_wrap() -> None:
    src = ("creature a_rather_long_creature_name {\n"
           "    bone upper_leg (-123.456, 78.9012) -> (-123.456, 10.5) mass 2.25 radius 1.5 "
           "friction 0.75\n"
           "    bone lower_leg (-123.456, 10.5) -> (-100.0, 0.0)\n"
           "    joint knee_joint upper_leg.end lower_leg.start limit -90.0 90.0\n"
           "    spring calf_spring upper_leg.mid lower_leg.mid stiffness 300.0 damping 12.5 "
           "lengths 10.0 20.0 30.0\n"
           "    angular knee_spring knee_joint angles -30.0 0.0 30.0 stiffness 1000.0 "
           "damping 5.0\n"
           "}\n"
           "controller a_controller_with_a_long_name for a_rather_long_creature_name "
           "every 0.25 {\n    calf_spring = 1.0\n    knee_spring = 1.0\n}\n")
    module = gpdsl.parse(src)
    for width in (24, 40, 60):
        text = gpdsl.format(module, width=width)
        assert overlong(text, width) == [], text
        assert gpdsl.parse(text) == module
        assert gpdsl.format(gpdsl.parse(text), width=width) == text
    text = gpdsl.format(module, width=60)
    assert "    bone upper_leg (-123.456, 78.9012) -> (-123.456, 10.5)\n" \
           "        mass 2.25 radius 1.5 friction 0.75\n" in text
    assert "controller a_controller_with_a_long_name\n" \
           "        for a_rather_long_creature_name every 0.25 {\n" in text


def test_comments_stay_with_wrapped_parts_and_headers() -> None:
    src = ("creature c {  # the header\n"
           "    bone a (0, 0) -> (10, 0) mass 1 radius 2 friction 3  # after a\n"
           "    bone b (10, 0) -> (20, 0)\n}\n"
           "sequence a_long_sequence_name for c every 0.5 {  # seq header\n    nop\n}\n")
    module = gpdsl.parse(src)
    text = gpdsl.format(module, width=30)
    assert "friction 3.0  # after a\n" in text
    assert "every 0.5 {  # seq header\n" in text
    assert text.index("sequence a_long_sequence_name") < text.index("every 0.5 {")
    assert gpdsl.format(gpdsl.parse(text), width=30) == text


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
