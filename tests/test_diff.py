"""`gpdsl diff`: GumTree-style structural diffs of controllers."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import gpdsl
import gpdsl.strategies as gs
from gpdsl.cli import main
from gpdsl.show.diff import diff_controllers, render
from gpdsl.show.treediff import diff_trees, match_trees
from gpdsl.syntax import ast as A
from tests.conftest import examples

BODY = """\
creature c {
    bone a (0.0, 0.0) -> (10.0, 0.0)
    bone b (10.0, 0.0) -> (20.0, 0.0)
    joint j a.end b.start
    spring s a.mid b.mid
    spring t a.start b.end
    claw k a.start
}
"""


def controller(name: str, s: str, t: str, k: str) -> str:
    return f"controller {name} for c {{\n    s = {s}\n    t = {t}\n    k = {k}\n}}\n"


def expr(src: str) -> A.Expr:
    return gpdsl.parse(BODY + controller("x", src, "0.0", "true")).decls[1].assigns[0].expr


def write(tmp_path: Path, text: str, name: str = "p.gp") -> Path:
    path = tmp_path / name
    path.write_text(BODY + text)
    return path


def test_identical_programs_print_nothing_and_exit_0(tmp_path: Path, capsys) -> None:
    path = write(tmp_path, controller("one", "angle(j) * 2.0", "-1.0", "contact(a)")
                 + controller("two", "angle(j) * 2.0", "-1.0", "contact(a)"))
    assert main(["diff", f"{path}:one", f"{path}:two"]) == 0
    assert capsys.readouterr().out == ""


def test_different_programs_exit_1(tmp_path: Path, capsys) -> None:
    path = write(tmp_path, controller("one", "sin(angle(j)) * 2.0", "-1.0", "contact(a)")
                 + controller("two", "cos(angle(j)) * 2.0", "-1.0", "contact(a)"))
    assert main(["diff", "--color", "never", f"{path}:one", f"{path}:two"]) == 1
    out = capsys.readouterr().out
    assert "  - [-sin-](angle(j)) * 2.0" in out
    assert "  + {+cos+}(angle(j)) * 2.0" in out
    assert "update (0): sin -> cos" in out
    assert "t:" not in out  # unchanged components are not shown


def test_swapped_branches_and_operands_are_moves() -> None:
    acts = diff_trees(expr("if contact(a) then angle(j) * 2.0 else elevation(b) - 1.0"),
                      expr("if contact(a) then elevation(b) - 1.0 else angle(j) * 2.0"))
    assert sorted((a.kind, a.old_path, a.new_path) for a in acts) == [
        ("move", (1,), (2,)), ("move", (2,), (1,))]
    acts = diff_trees(expr("angle(j) - elevation(a)"), expr("elevation(a) - angle(j)"))
    assert {a.kind for a in acts} == {"move"}


def test_a_crossover_shows_one_replaced_subtree_per_component(tmp_path: Path, capsys) -> None:
    mom = gpdsl.parse(BODY + controller(
        "mom", "if contact(a) then angle(j) * 2.0 else -1.5",
        "sin(elevation(a)) + elevation(b) / 3.0", "contact(a) and not contact(b)")).decls[1]
    dad = gpdsl.parse(BODY + controller(
        "dad", "cos(elevation(b) - 4.0)", "exp(angle(j)) * -2.0",
        "contact(b) or angle(j) > 10.0")).decls[1]
    # One-point crossover of every component: graft a subtree of dad into mom.
    cuts = {"s": ((1,), (0,)), "t": ((0,), ()), "k": ((1,), (1,))}
    assigns = []
    for a in mom.assigns:
        mom_path, dad_path = cuts[a.target]
        graft = A.get(dad.tree(a.target), dad_path)
        assigns.append(A.Assign(a.target, A.replace(a.expr, mom_path, graft)))
    bro = A.Controller("bro", "c", tuple(assigns))
    d = diff_controllers(mom, bro)
    for comp in d.components:
        assert [(x.kind, x.old_path) for x in comp.actions] == [
            ("replace", cuts[comp.name][0])], comp
    # And on the command line, through the printed files.
    path = write(tmp_path, gpdsl.format(mom) + "\n" + gpdsl.format(bro))
    assert main(["diff", "--stat", f"{path}:mom", f"{path}:bro"]) == 1
    stat = capsys.readouterr().out
    assert stat.count("replace=1") == 3


def test_sequences_align_opcodes(tmp_path: Path, capsys) -> None:
    path = write(tmp_path, "sequence p for c { s.contract nop k.grip s.relax }\n"
                           "sequence q for c { s.contract k.grip k.release s.relax }\n")
    assert main(["diff", "--color", "never", f"{path}:p", f"{path}:q"]) == 1
    out = capsys.readouterr().out
    assert "  - s.contract [-nop-] k.grip s.relax" in out
    assert "  + s.contract k.grip {+k.release+} s.relax" in out


def test_json_output(tmp_path: Path, capsys) -> None:
    path = write(tmp_path, controller("one", "1.0", "2.0", "true")
                 + controller("two", "1.5", "2.0", "true"))
    assert main(["diff", "--json", f"{path}:one", f"{path}:two"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["identical"] is False
    assert data["components"]["s"]["actions"] == [
        {"kind": "update", "old_path": [], "new_path": [], "old": "1.0", "new": "1.5",
         "nodes": 1}]


def test_colour_only_on_request_or_terminal(tmp_path: Path, capsys) -> None:
    path = write(tmp_path, controller("one", "1.0", "2.0", "true")
                 + controller("two", "1.5", "2.0", "true"))
    main(["diff", f"{path}:one", f"{path}:two"])
    assert "\x1b[" not in capsys.readouterr().out  # captured output is not a terminal
    main(["diff", "--color", "always", f"{path}:one", f"{path}:two"])
    assert "\x1b[1;32m1.5\x1b[0m" in capsys.readouterr().out


@pytest.mark.parametrize(
    "a, b, message",
    [
        ("{p}:one", "{p}:nope", "no controller or sequence 'nope'"),
        ("{p}", "{p}:one", "has 2 controllers (one, seq)"),
        ("{p}:one", "{p}:seq", "cannot diff a controller with a sequence"),
    ],
)
def test_bad_arguments_exit_2(tmp_path: Path, capsys, a: str, b: str, message: str) -> None:
    path = write(tmp_path, controller("one", "1.0", "2.0", "true")
                 + "sequence seq for c { nop }\n")
    assert main(["diff", a.format(p=path), b.format(p=path)]) == 2
    assert message in capsys.readouterr().err


def _pair_strategy():
    return gs.creatures().filter(lambda c: c.active).flatmap(
        lambda c: st.tuples(gs.controllers(c, name="x"), gs.controllers(c, name="y")))


@settings(max_examples=examples(300))
@given(_pair_strategy())
def test_edit_scripts_address_real_nodes(pair) -> None:
    x, y = pair
    d = diff_controllers(x, y)
    for comp in d.components:
        old_paths = {p for p, _ in A.walk(comp.old)}
        new_paths = {p for p, _ in A.walk(comp.new)}
        for act in comp.actions:
            assert act.old_path is None or act.old_path in old_paths
            assert act.new_path is None or act.new_path in new_paths
        assert (comp.old == comp.new) == (not comp.actions)
    assert render(d) == "" if d.identical else render(d).startswith("tree x -> y")


@settings(max_examples=examples(300))
@given(_pair_strategy())
def test_matching_is_one_to_one_and_keeps_types(pair) -> None:
    x, y = pair
    for a, b in zip(x.assigns, y.assigns):
        mapping = match_trees(a.expr, b.expr)
        assert len(set(mapping.values())) == len(mapping)
        for p, q in mapping.items():
            assert A.get(a.expr, p).type is A.get(b.expr, q).type


def test_large_trees_diff_quickly_enough_to_run() -> None:
    tree: A.Expr = A.Sensor("angle", ("j",))
    for i in range(1500):
        tree = A.Binary("+", tree, A.Num(float(i)))
    changed = A.replace(tree, (0,) * 700 + (1,), A.Num(-1.0))
    acts = diff_trees(tree, changed)
    assert [(a.kind, a.old_path) for a in acts] == [("update", (0,) * 700 + (1,))]
