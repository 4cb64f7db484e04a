"""Shared subexpressions (``let``): syntax, scoping, errors, printing, checking.

The compiler, simplifier and tooling have their own file (test_let_tools.py).
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl
import gpdsl.strategies as gs
from gpdsl.errors import DslError, DslSyntaxError, DslTypeError, Pos
from gpdsl.syntax import ast as A
from gpdsl.syntax.ast import Type
from tests.conftest import examples
from tests.test_printer import overlong

WALKER = """
creature walker {
    bone body (0.0, 50.0) -> (100.0, 50.0)
    bone fl_leg (0.0, 50.0) -> (0.0, 0.0)
    bone br_leg (100.0, 50.0) -> (100.0, 0.0)
    joint fl_hip body.start fl_leg.start
    joint br_hip body.end br_leg.start
    angular fl fl_hip
    angular br br_hip
    claw fl_foot fl_leg.end
    claw br_foot br_leg.end
}
"""

TROT = WALKER + """
controller trot for walker every 0.4 {
    let back = angle(fl_hip) < -90.0
    fl = if back then 2.0 else -2.0
    br = if back then -2.0 else 2.0
    fl_foot = not back
    br_foot = back
}
"""


#: The line of the first statement of a body given to :func:`controller` or :func:`error`.
BODY = WALKER.count("\n") + 2


def controller(body: str, creature: str = WALKER) -> A.Controller:
    module = gpdsl.parse(creature + "controller k for walker {\n" + body + "\n}\n", "k.gp")
    ctl = module.decls[-1]
    assert isinstance(ctl, A.Controller)
    return ctl


def error(body: str, cls: type[DslError] = DslTypeError, check: bool = False) -> DslError:
    """The error of a controller body, parsed (and, with ``check``, checked)."""
    with pytest.raises(cls) as info:
        module = gpdsl.parse(WALKER + "controller k for walker {\n" + body + "\n}\n", "k.gp")
        if check:
            gpdsl.check(module)
    err = info.value
    assert err.filename == "k.gp" and err.line > 0 and err.column > 0
    assert "Traceback" not in str(err)
    return err


# --- syntax and the AST ----------------------------------------------------------------

def test_the_issue_example_parses_to_lets_and_typed_references() -> None:
    module = gpdsl.check(gpdsl.parse(TROT))
    trot = module.decls[1]
    assert isinstance(trot, A.Controller)
    (back,) = trot.lets
    assert back.name == "back" and back.expr.type is Type.BOOL
    assert trot.tree("br_foot") == A.Ref("back", Type.BOOL)
    assert trot.tree("fl_foot") == A.Unary("not", A.Ref("back", Type.BOOL))
    assert A.dump(trot.tree("br_foot")) == "Ref('back', Type.BOOL)"
    assert trot.let("back") is back
    with pytest.raises(KeyError):
        trot.let("front")


def test_ref_equality_and_hash_include_name_and_type() -> None:
    a, b = A.Ref("x", Type.NUM), A.Ref("x", Type.NUM)
    assert a == b and hash(a) == hash(b)
    assert a != A.Ref("y", Type.NUM) and a != A.Ref("x", Type.BOOL)
    assert A.Ref("x", Type.NUM, Pos(1, 2)) == a  # positions never count
    assert a.type is Type.NUM and a.children == ()


def test_constructor_calls_without_lets_still_work() -> None:
    ctl = A.Controller("k", "walker", (A.Assign("fl", A.Num(1.0)),), 0.5)
    assert ctl.lets == () and ctl.every == 0.5


def test_a_let_sees_the_lets_above_it_and_the_trees_see_all() -> None:
    ctl = controller("""
    let a = angle(fl_hip)
    let b = a * 2.0
    let c = b > a
    fl = a + b
    br = -b
    fl_foot = c
    br_foot = not c
    """)
    assert [lt.name for lt in ctl.lets] == ["a", "b", "c"]
    assert ctl.let("b").expr == A.Binary("*", A.Ref("a", Type.NUM), A.Num(2.0))
    assert ctl.let("c").expr.type is Type.BOOL
    gpdsl.check(A.Module((gpdsl.parse(WALKER).creatures[0], ctl)))


def test_lets_and_assignments_may_interleave_and_print_lets_first() -> None:
    src = "fl = 1.0\nlet back = contact(fl_leg)\nbr = 2.0\nfl_foot = back\nbr_foot = back"
    ctl = controller(src)
    text = gpdsl.format(ctl)
    assert text.splitlines()[1] == "    let back = contact(fl_leg)"
    assert controller("\n".join(text.splitlines()[1:-1])) == ctl


def test_a_sensor_argument_is_a_part_even_where_a_let_has_no_such_name() -> None:
    ctl = controller("let x = elevation(body)\nfl = x\nbr = angle(br_hip)\n"
                     "fl_foot = contact(fl_leg)\nbr_foot = contact(br_leg)")
    assert ctl.let("x").expr == A.Sensor("elevation", ("body",))


# --- errors: every one a DslError at file:line:col ---------------------------------------

def test_an_unknown_name_suggests_a_close_let() -> None:
    err = error("let back = contact(fl_leg)\nfl_foot = bakc")
    assert err.message == "unknown name 'bakc'; did you mean 'back'?"
    assert (err.line, err.column) == (BODY + 1, 11)


def test_an_unknown_name_without_lets_says_what_a_bare_name_is() -> None:
    err = error("fl = fl_hip")
    assert "unknown name 'fl_hip': a bare name must be a let" in err.message
    assert "angle(joint)" in err.message


def test_a_name_used_before_its_let() -> None:
    err = error("fl_foot = back\nlet back = contact(fl_leg)")
    assert f"'back' is used before its let (on line {BODY + 1})" in err.message
    assert (err.line, err.column) == (BODY, 11)


def test_a_let_using_a_later_let() -> None:
    err = error("let a = b + 1.0\nlet b = 2.0")
    assert "'b' is used before its let" in err.message


def test_a_recursive_let() -> None:
    err = error("let a = a + 1.0")
    assert "let 'a' uses itself" in err.message and "no recursive lets" in err.message
    assert err.column == 9


def test_a_duplicate_let() -> None:
    err = error("let a = 1.0\nlet a = 2.0")
    assert err.message == f"duplicate let 'a': already defined on line {BODY}"
    assert err.line == BODY + 1


@pytest.mark.parametrize("name, kind", [("fl_hip", "joint"), ("body", "bone"),
                                        ("fl", "angular spring"), ("fl_foot", "claw")])
def test_a_let_named_like_a_part_or_component(name: str, kind: str) -> None:
    err = error(f"let {name} = 1.0", check=True)
    all_messages = [err.message, *(e.message for e in err.others)]
    assert any(f"let '{name}' has the name of the {kind} '{name}'" in m for m in all_messages)


@pytest.mark.parametrize("word", ["let", "if", "angle", "sin", "mass", "true"])
def test_reserved_words_are_no_let_names_or_references(word: str) -> None:
    error(f"let {word} = 1.0", DslSyntaxError)
    if word not in ("true", "angle", "sin"):  # those are expressions (or calls) there
        err = error(f"fl = {word}", DslSyntaxError)
        assert "reserved word" in err.message or "unexpected" in err.message


def test_a_bool_let_where_a_num_is_wanted_is_an_error_at_the_reference() -> None:
    err = error("let back = contact(fl_leg)\nfl = back + 1.0\nbr = 1.0\n"
                "fl_foot = back\nbr_foot = back", check=True)
    assert err.message == "'+' expects Num operands, found Bool on the left"
    assert (err.line, err.column) == (BODY + 1, 6)  # at 'back'


def test_a_let_of_the_wrong_type_for_a_component() -> None:
    err = error("let x = angle(fl_hip)\nfl = 1.0\nbr = 1.0\nfl_foot = x\nbr_foot = true",
                check=True)
    assert "claw 'fl_foot' takes a Bool tree" in err.message


def test_an_ill_typed_let_body_is_reported_once() -> None:
    err = error("let x = 1.0 + true\nfl = x\nbr = x\nfl_foot = true\nbr_foot = true",
                check=True)
    assert err.message == "'+' expects Num operands, found Bool on the right"
    assert err.others == []


def test_hand_built_references_are_checked() -> None:
    creature = gpdsl.parse(WALKER).creatures[0]
    rest = (A.Assign("br", A.Num(1.0)), A.Assign("fl_foot", A.Bool(True)),
            A.Assign("br_foot", A.Bool(True)))
    dangling = A.Controller("k", "walker", (A.Assign("fl", A.Ref("nope", Type.NUM)), *rest))
    with pytest.raises(DslTypeError, match="unknown name 'nope'"):
        gpdsl.types.check_controller(dangling, creature)
    lie = A.Controller("k", "walker", (A.Assign("fl", A.Ref("x", Type.NUM)), *rest),
                       lets=(A.Let("x", A.Bool(True)),))
    with pytest.raises(DslTypeError, match="reference 'x' says Num, but its let is Bool"):
        gpdsl.types.check_controller(lie, creature)
    later = A.Controller("k", "walker", (A.Assign("fl", A.Ref("b", Type.NUM)), *rest),
                         lets=(A.Let("a", A.Ref("b", Type.NUM)), A.Let("b", A.Num(1.0))))
    with pytest.raises(DslTypeError, match="unknown name 'b'"):
        gpdsl.types.check_controller(later, creature)
    twice = A.Controller("k", "walker", (A.Assign("fl", A.Num(1.0)), *rest),
                         lets=(A.Let("a", A.Num(1.0)), A.Let("a", A.Num(2.0))))
    with pytest.raises(DslTypeError, match="duplicate let 'a'"):
        gpdsl.types.check_controller(twice, creature)


# --- printing ---------------------------------------------------------------------------

def test_comments_stay_with_their_lets() -> None:
    src = WALKER + """
controller k for walker {
    fl = 1.0  # a tree
    # why back
    let back = contact(fl_leg)  # its line
    br = 2.0
    fl_foot = back
    br_foot = back
    # the end
}
"""
    out = gpdsl.format(gpdsl.parse(src))
    body = out.split("controller k for walker {\n")[1].splitlines()
    assert body[:3] == ["    # why back", "    let back = contact(fl_leg)  # its line",
                        "    fl = 1.0  # a tree"]
    assert body[-2:] == ["    # the end", "}"]
    assert gpdsl.format(gpdsl.parse(out)) == out


def test_a_long_let_breaks_like_an_assignment() -> None:
    total = " + ".join(["elevation(body)"] * 8)
    ctl = controller(f"let total = {total}\nfl = total\nbr = total\n"
                     "fl_foot = true\nbr_foot = true")
    text = gpdsl.format(ctl, width=60)
    lines = text.splitlines()
    assert lines[1] == "    let total ="
    assert overlong(text, 60) == []
    assert controller("\n".join(lines[1:-1])) == ctl


def test_format_of_a_let_statement_alone() -> None:
    lt = A.Let("x", A.Binary("+", A.Num(1.0), A.Ref("y", Type.NUM)))
    assert gpdsl.format(lt) == "let x = 1.0 + y\n"


# --- properties -------------------------------------------------------------------------

@st.composite
def programs(draw: st.DrawFn) -> A.Module:
    """A creature and a controller for it with at least one let."""
    creature = draw(gs.creatures(max_bones=4).filter(lambda c: bool(c.active)))
    ctl = draw(gs.controllers(creature, name="ctl", max_lets=5).filter(lambda k: bool(k.lets)))
    return A.Module((creature, ctl))


@settings(max_examples=examples(1000))
@given(programs(), st.sampled_from([24, 40, 60, 88, 120]))
def test_controllers_with_lets_round_trip_within_the_width(module: A.Module,
                                                           width: int) -> None:
    gpdsl.check(module)
    text = gpdsl.format(module, width=width)
    assert overlong(text, width) == [], text
    back = gpdsl.parse(text)
    assert back == module
    assert gpdsl.format(back, width=width) == text


def _statements(module: A.Module) -> tuple[str, list[str], list[str]]:
    """The text before the body and each let's and tree's line, at a width where
    every statement takes one line."""
    lines = gpdsl.format(module, width=10**9).splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("controller"))
    body = lines[start + 1:-1]
    lets = [x for x in body if x.startswith("    let ")]
    return "\n".join(lines[:start + 1]), lets, [x for x in body if x not in lets]


@settings(max_examples=examples(1000))
@given(programs(), st.data())
def test_no_name_is_used_before_its_let(module: A.Module, data: st.DataObject) -> None:
    ctl = module.decls[1]
    assert isinstance(ctl, A.Controller)
    # What the parser builds never refers forward ...
    back = gpdsl.parse(gpdsl.format(module)).decls[1]
    seen: set[str] = set()
    for lt in back.lets:  # type: ignore[union-attr]
        assert {r.name for r in A.refs(lt.expr)} <= seen
        seen.add(lt.name)
    assert {r.name for a in back.assigns for r in A.refs(a.expr)} <= seen  # type: ignore[union-attr]
    # ... and a statement moved above a let it uses is an error at the use.
    head, lets, trees = _statements(module)
    stmts = [*lets, *trees]
    i = data.draw(st.integers(0, len(stmts) - 1))
    j = data.draw(st.integers(0, i))
    moved = stmts[:j] + [stmts[i]] + stmts[j:i] + stmts[i + 1:]
    text = head + "\n" + "\n".join(moved) + "\n}\n"
    defined: set[str] = set()
    forward: list[str] | None = None
    for line in moved:
        name = line.split()[1] if line.startswith("    let ") else None
        used = _names_in(line)
        if forward is None and (used - defined) and (used & {lt.name for lt in ctl.lets}):
            forward = sorted(used - defined)
        if name is not None:
            defined.add(name)
    if forward is None:  # the same lets and trees, in their new order
        order = [line.split()[1] for line in moved if line.startswith("    let ")]
        targets = [line.split()[0] for line in moved if not line.startswith("    let ")]
        assigns = {a.target: a for a in ctl.assigns}
        again = dataclasses.replace(ctl, lets=tuple(ctl.let(n) for n in order),
                                    assigns=tuple(assigns[t] for t in targets))
        assert gpdsl.parse(text).decls[1] == again
    else:
        with pytest.raises(DslTypeError) as info:
            gpdsl.parse(text)
        assert "used before its let" in info.value.message or \
            "uses itself" in info.value.message


def _names_in(line: str) -> set[str]:
    """The let names a one-line statement uses (the strategies' let names end in
    a digit after one of a few prefixes; no part name looks like that)."""
    rhs = line.split("=", 1)[1]
    return set(re.findall(r"(?<![A-Za-z0-9_])((?:x|back|def_|_t|None_)[0-9]+)(?![A-Za-z0-9_(])",
                          rhs))


def test_the_issue_example_on_the_walker_names_its_clash_with_the_bone_back() -> None:
    # The issue's own example calls its let 'back', which is walker's bone: a
    # clear error at the let (the README's version calls it 'behind').
    walker = (Path(__file__).parent.parent / "creatures" / "walker.gp").read_text()
    head = walker[:walker.index("controller trot")]
    issue = head + """controller trot2 for walker every 0.4 {
    let back = angle(fl_hip) < -90.0
    fl = if back then 2.0 else -2.0
    br = if back then 2.0 else -2.0
    fr = if back then -2.0 else 2.0
    bl = if back then -2.0 else 2.0
    fl_foot = not back
    br_foot = not back
    fr_foot = back
    bl_foot = back
}
"""
    with pytest.raises(DslTypeError) as info:
        gpdsl.check(gpdsl.parse(issue, "walker.gp"))
    err = info.value
    assert err.message == ("let 'back' has the name of the bone 'back' of creature 'walker'; "
                           "choose another name")
    assert err.line == head.count("\n") + 2 and err.column == 5
    controller = issue[len(head):]
    fixed = gpdsl.check(gpdsl.parse(head + re.sub(r"\bback\b", "behind", controller)))
    assert [lt.name for lt in fixed.decls[-1].lets] == ["behind"]  # type: ignore[union-attr]


def test_a_parenthesised_name_is_an_expression_not_a_part() -> None:
    err = error("let x = 1.0\nfl = angle((fl_hip))")
    assert err.message == "angle expects a joint name, found an expression"
    ctl = controller("let x = 1.0\nfl = (x) + sin((x))\nbr = x\nfl_foot = true\n"
                     "br_foot = true")
    assert ctl.tree("fl") == A.Binary("+", A.Ref("x", Type.NUM),
                                      A.Unary("sin", A.Ref("x", Type.NUM)))
