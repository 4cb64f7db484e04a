"""`gpdsl diff`: GumTree-style structural diffs of controllers, shown as a word diff."""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

import gpdsl
import gpdsl.strategies as gs
from gpdsl.cli import main
from gpdsl.show.diff import diff_controllers, render, render_identical, render_script
from gpdsl.show.treediff import Action, diff_and_match, diff_trees, match_trees
from gpdsl.show.worddiff import TreeWords, show
from gpdsl.syntax import ast as A
from gpdsl.syntax import printer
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

#: An edit-script line of --script (never in the default output).
SCRIPT_LINE = re.compile(r"^\s*(update|move|delete|insert|replace) \(")


def controller(name: str, s: str, t: str, k: str) -> str:
    return f"controller {name} for c {{\n    s = {s}\n    t = {t}\n    k = {k}\n}}\n"


def expr(src: str) -> A.Expr:
    return gpdsl.parse(BODY + controller("x", src, "0.0", "true")).decls[1].assigns[0].expr


def write(tmp_path: Path, text: str, name: str = "p.gp") -> Path:
    path = tmp_path / name
    path.write_text(BODY + text)
    return path


def test_identical_programs_print_nothing_when_piped_and_exit_0(tmp_path: Path,
                                                                capsys) -> None:
    path = write(tmp_path, controller("one", "angle(j) * 2.0", "-1.0", "contact(a)")
                 + controller("two", "angle(j) * 2.0", "-1.0", "contact(a)"))
    for extra in ([], ["--stat"], ["--script"]):
        assert main(["diff", *extra, f"{path}:one", f"{path}:two"]) == 0
        assert capsys.readouterr().out == ""


def test_identical_says_so_and_which_comparison(tmp_path: Path) -> None:
    path = write(tmp_path, controller("one", "angle(j) - angle(j) + 1.0", "-1.0", "true")
                 + controller("two", "1.0", "-1.0", "true"))
    one, two = gpdsl.check(gpdsl.load(str(path))).controllers
    d = diff_controllers(one, two, simplify=True)
    assert d.identical
    assert render_identical(d) == ("identical (tree controllers for c, both simplified; as "
                                   "written they differ, see --as-written)\n")
    assert not diff_controllers(one, two).identical  # as written


def test_different_programs_show_each_change_once(tmp_path: Path, capsys) -> None:
    path = write(tmp_path, controller("one", "sin(angle(j)) * 2.0", "-1.0", "contact(a)")
                 + controller("two", "cos(angle(j)) * 2.0", "-1.0", "contact(a)"))
    assert main(["diff", "--color", "never", f"{path}:one", f"{path}:two"]) == 1
    out = capsys.readouterr().out
    assert out == (f"--- {path}:one\n+++ {path}:two\n"
                   "comparing tree controllers for c, both simplified\n"
                   "    s = [-sin-]{+cos+}(angle(j)) * 2.0\n"
                   "2 components unchanged: t, k\n")
    assert main(["diff", "--script", f"{path}:one", f"{path}:two"]) == 1
    script = capsys.readouterr().out
    assert "s: 1 update\n    update (0): sin -> cos\n" in script
    assert "[-" not in script


def test_simplified_by_default_as_written_on_request(tmp_path: Path, capsys) -> None:
    path = write(tmp_path, controller("one", "angle(j) * 1.0", "-1.0", "not not contact(a)")
                 + controller("two", "angle(j)", "-1.0", "contact(a)"))
    assert main(["diff", f"{path}:one", f"{path}:two"]) == 0
    assert main(["diff", "--as-written", "--color", "never", f"{path}:one",
                 f"{path}:two"]) == 1
    out = capsys.readouterr().out
    assert "comparing tree controllers for c, as written\n" in out
    assert "    s = [-angle(j) * 1.0-]{+angle(j)+}\n" in out
    assert main(["diff", "--no-simplify", "--stat", f"{path}:one", f"{path}:two"]) == 1
    assert "total edit distance 8 nodes (2 of 3 components changed)" in capsys.readouterr().out


def test_swapped_branches_and_operands_are_moves() -> None:
    acts = diff_trees(expr("if contact(a) then angle(j) * 2.0 else elevation(b) - 1.0"),
                      expr("if contact(a) then elevation(b) - 1.0 else angle(j) * 2.0"))
    assert sorted((a.kind, a.old_path, a.new_path) for a in acts) == [
        ("move", (1,), (2,)), ("move", (2,), (1,))]
    acts = diff_trees(expr("angle(j) - elevation(a)"), expr("elevation(a) - angle(j)"))
    assert {a.kind for a in acts} == {"move"}


def test_a_replaced_parent_keeps_its_children_in_place() -> None:
    # `if` became `and` around the same two comparisons: they stay at (0) and (1),
    # so the script is one replaced node, not also "move (0) -> (0)".
    src = BODY + controller("x", "0.0", "0.0", "if angle(j) > 1.0 then elevation(a) < 2.0 "
                            "else false") + controller("y", "0.0", "0.0",
                                                       "angle(j) > 1.0 and elevation(a) < 2.0")
    m = gpdsl.parse(src)
    a, b = m.decls[1].tree("k"), m.decls[2].tree("k")
    acts, mapping = diff_and_match(a, b)
    assert [(x.kind, x.old_path, x.new_path) for x in acts] == [("replace", (), ())]
    assert mapping[(0,)] == (0,) and mapping[(1,)] == (1,)
    d = diff_controllers(m.decls[1], m.decls[2])
    assert render(d).splitlines()[3:6] == [
        "    k =",
        "        [-if angle(j) > 1.0 then elevation(a) < 2.0 else false-]",
        "        angle(j) > 1.0{+ and +}elevation(a) < 2.0"]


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
    assert render(d).splitlines()[3:] == [
        "    s = if contact(a) then [-angle(j) * 2.0-]{+elevation(b) - 4.0+} else -1.5",
        "    t = [-sin(elevation(a))-]{+exp(angle(j)) * -2.0+} + elevation(b) / 3.0",
        "    k = contact(a) and [-not contact(b)-]{+angle(j) > 10.0+}"]
    # And on the command line, through the printed files.
    path = write(tmp_path, gpdsl.format(mom) + "\n" + gpdsl.format(bro))
    assert main(["diff", "--stat", f"{path}:mom", f"{path}:bro"]) == 1
    stat = capsys.readouterr().out
    assert stat.count("replace=1") == 3


def test_a_long_change_is_wrapped_in_the_printers_layout() -> None:
    long_old = " + ".join(f"angle(j) * {k}.5" for k in range(8))
    long_new = " + ".join(f"elevation(a) * {k}.5" for k in range(8))
    m = gpdsl.parse(BODY + controller("x", long_old, "0.0", "true")
                    + controller("y", f"sin({long_new})", "0.0", "true"))
    d = diff_controllers(m.decls[1], m.decls[2])
    lines = render(d).splitlines()[3:-1]
    assert max(map(len, lines)) <= printer.WIDTH
    # The old text on lines of its own, then the new tree as `gpdsl fmt` breaks it.
    assert lines[0] == "    s ="
    assert lines[1:9] == [f"        [-{'+ ' if k else ''}angle(j) * {k}.5-]" for k in range(8)]
    new_lines = printer.format(m.decls[2]).splitlines()[1:-3]
    plain = [re.sub(r"\{\+|\+\}", "", ln) for ln in lines if "[-" not in ln]
    assert plain == new_lines


def test_sequences_align_opcodes(tmp_path: Path, capsys) -> None:
    path = write(tmp_path, "sequence p for c { s.contract nop k.grip s.relax }\n"
                           "sequence q for c { s.contract k.grip k.release s.relax }\n")
    assert main(["diff", "--color", "never", f"{path}:p", f"{path}:q"]) == 1
    out = capsys.readouterr().out
    assert out.splitlines()[2:] == ["comparing sequences for c, op-code by op-code",
                                    "    s.contract [-nop-] k.grip {+k.release+} s.relax"]


def test_a_sequences_stat_counts_op_codes_in_one_row(tmp_path: Path, capsys) -> None:
    path = write(tmp_path, "sequence p for c { s.contract nop k.grip s.relax }\n"
                           "sequence q for c { s.contract k.grip k.release s.relax }\n")
    assert main(["diff", "--stat", f"{path}:p", f"{path}:q"]) == 1
    rows = capsys.readouterr().out.splitlines()
    assert [r for r in rows if "distance" in r and "total" not in r] == [
        "  op-codes  distance    2 op-codes  delete=1 insert=1"]
    assert rows[-1] == "  total edit distance 2 op-codes"
    assert not any(" p " in r or "edits" in r for r in rows)


def test_long_sequences_wrap_at_the_printers_width(tmp_path: Path, capsys) -> None:
    words = ["s.contract", "k.grip", "s.relax", "t.contract", "k.release"] * 12
    new = list(words)
    new[3:9] = ["nop"] * 6
    path = write(tmp_path, f"sequence p for c {{ {' '.join(words)} }}\n"
                           f"sequence q for c {{ {' '.join(new)} }}\n")
    assert main(["diff", "--color", "never", f"{path}:p", f"{path}:q"]) == 1
    lines = capsys.readouterr().out.splitlines()[3:]
    assert len(lines) > 3 and max(map(len, lines)) <= printer.WIDTH
    assert lines[0] == ("    s.contract k.grip s.relax [-t.contract-] {+nop nop nop nop nop "
                        "nop+} k.release")
    assert lines[-2:] == ["    ... 4 unchanged lines",
                          "    k.release s.contract k.grip s.relax t.contract k.release "
                          "[-s.contract k.grip-]"] or len(lines) == 8


def test_json_output(tmp_path: Path, capsys) -> None:
    path = write(tmp_path, controller("one", "1.0", "2.0", "true")
                 + controller("two", "1.5", "2.0", "true"))
    assert main(["diff", "--json", f"{path}:one", f"{path}:two"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["identical"] is False and data["simplified"] is True
    assert data["old_spec"] == f"{path}:one" and data["unchanged"] == ["t", "k"]
    assert data["components"]["s"]["actions"] == [
        {"kind": "update", "old_path": [], "new_path": [], "old": "1.0", "new": "1.5",
         "nodes": 1}]
    assert main(["diff", "--json", f"{path}:one", f"{path}:one"]) == 0
    assert json.loads(capsys.readouterr().out)["identical"] is True


def test_colour_only_on_request_or_terminal(tmp_path: Path, capsys) -> None:
    path = write(tmp_path, controller("one", "1.0", "2.0", "true")
                 + controller("two", "1.5", "2.0", "true"))
    main(["diff", f"{path}:one", f"{path}:two"])
    assert "\x1b[" not in capsys.readouterr().out  # captured output is not a terminal
    main(["diff", "--color", "always", f"{path}:one", f"{path}:two"])
    out = capsys.readouterr().out
    assert "\x1b[1;32m1.5\x1b[0m" in out and "{+" not in out


@pytest.mark.parametrize(
    "a, b, message",
    [
        ("{p}:one", "{p}:nope", "{p}:nope: error: no controller 'nope'"),
        ("{p}", "{p}:one", "{p}: error: 3 controllers to choose from"),
        ("{p}:one", "{p}:seq", "{p}:seq: error: cannot compare {p}:one (a tree controller) "
                               "with {p}:seq (a sequence)"),
        ("{p}:one", "{p}:w", "{p}:w: error: cannot compare {p}:one (a tree controller for "
                             "c) with {p}:w (a tree controller for worm)"),
    ],
)
def test_bad_arguments_exit_2_naming_the_specs(tmp_path: Path, capsys, a: str, b: str,
                                               message: str) -> None:
    path = write(tmp_path, controller("one", "1.0", "2.0", "true")
                 + "sequence seq for c { nop }\n"
                 + "creature worm {\n    bone a (0.0, 0.0) -> (9.0, 0.0)\n    claw k a.end\n}\n"
                 + "controller w for worm {\n    k = true\n}\n")
    assert main(["diff", a.format(p=path), b.format(p=path)]) == 2
    err = capsys.readouterr().err
    assert message.format(p=path) in err and "<string>" not in err


# --- properties ----------------------------------------------------------------------

def _pair_strategy():
    return gs.creatures().filter(lambda c: c.active).flatmap(
        lambda c: st.tuples(gs.controllers(c, name="x"), gs.controllers(c, name="y")))


@st.composite
def _related_trees(draw) -> tuple[A.Expr, A.Expr]:
    """A tree and a copy with a few subtrees replaced, wrapped or swapped: pairs
    that share most of their nodes, as a parent and its child do."""
    c = draw(gs.creatures().filter(lambda c: c.active))
    typ = draw(st.sampled_from([A.Type.NUM, A.Type.BOOL]))
    old = draw(gs.expressions(c, typ, max_depth=5))
    new = old
    for _ in range(draw(st.integers(0, 3))):
        path, node = draw(st.sampled_from(list(A.walk(new))))
        how = draw(st.sampled_from(["replace", "wrap", "swap"]))
        if how == "swap" and len(node.children) >= 2:
            kids = list(node.children)
            i, j = (1, 2) if isinstance(node, A.If) else (0, 1)
            kids[i], kids[j] = kids[j], kids[i]
            sub = node.with_children(tuple(kids))
        elif how == "wrap" and node.type is A.Type.NUM:
            sub = A.Unary(draw(st.sampled_from(["sin", "-", "exp"])), node)
        else:
            sub = draw(gs.expressions(c, node.type, max_depth=3))
        new = A.replace(new, path, sub)
    return old, new


def _relabel(node: A.Expr, text: str) -> A.Expr:
    """``node`` with the label an update gives it (the script's text)."""
    if isinstance(node, (A.Binary, A.Unary)):
        return dataclasses.replace(node, op=text)
    if isinstance(node, A.Num):
        return dataclasses.replace(node, value=float(text))
    if isinstance(node, A.Bool):
        return dataclasses.replace(node, value=text == "true")
    assert isinstance(node, A.Sensor)
    kind, _, args = text.partition("(")
    # The clock is written bare: `time`, no arguments.
    return dataclasses.replace(node, kind=kind,
                               args=tuple(args.rstrip(")").split(", ")) if args else ())


def _replay(old: A.Expr, new: A.Expr, actions: list[Action]) -> A.Expr:
    """The new tree rebuilt from the old one by the edit script, read the way the
    treediff docstring says: inserted and replaced subtrees come as text (taken
    from ``new`` here), moves bring old subtrees, updates relabel, and anything
    else is carried along with its parent."""
    moves = {a.new_path: a.old_path for a in actions if a.kind == "move"}
    updates = {a.new_path: a.new for a in actions if a.kind == "update"}
    tops = {a.new_path for a in actions if a.kind in ("insert", "replace")}
    used: set[A.Path] = set()

    def build(q: A.Path, origin: A.Path | None) -> A.Expr:
        if q in moves:
            origin = moves[q]
        elif q in tops:
            origin = None
        if origin is None:  # inserted text
            shell = A.get(new, q)
        else:
            used.add(origin)
            shell = A.get(old, origin)
            if q in updates:
                shell = _relabel(shell, updates[q])
        kids = tuple(build((*q, i), None if origin is None else (*origin, i))
                     for i in range(len(shell.children)))
        return shell.with_children(kids)

    out = build((), ())
    gone = [a.old_path for a in actions if a.kind in ("delete", "replace")]
    for p, _ in A.walk(old):  # what the new tree does not use was deleted
        assert p in used or any(p[:len(g)] == g for g in gone), p
    return out


@settings(max_examples=examples(300))
@given(st.one_of(_related_trees(), _pair_strategy().map(
    lambda xy: (xy[0].assigns[0].expr, xy[1].assigns[0].expr))))
def test_edit_scripts_replay_and_never_move_a_node_to_its_own_path(pair) -> None:
    old, new = pair
    acts = diff_trees(old, new)
    assert not [a for a in acts if a.kind == "move" and a.old_path == a.new_path]
    assert _replay(old, new, acts) == new
    assert (old == new) == (not acts)
    assert diff_trees(old, old) == [] and diff_trees(new, new) == []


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
    out = render(d)
    assert out == "" if d.identical else out.startswith("--- x\n+++ y\ncomparing ")
    assert not any(SCRIPT_LINE.match(ln) for ln in out.splitlines())
    if any(c.actions for c in d.components):
        assert any(SCRIPT_LINE.match(ln) for ln in render_script(d).splitlines())


@settings(max_examples=examples(300))
@given(_related_trees())
def test_the_word_diff_keeps_the_printers_width_and_shows_the_new_tree(pair) -> None:
    old, new = pair
    acts, mapping = diff_and_match(old, new)
    for markers in (True, False):  # markers when piped, colour (no width) on a terminal
        lines = [re.sub(r"\x1b\[[0-9;]*m", "", show(ln, not markers))
                 for ln in TreeWords(old, new, acts, mapping, markers).assign("s")]
        # Within the printer's width: its words in front of a child count now.
        assert max(len(ln) for ln in lines) <= printer.WIDTH
    # Without markers, dropping the old text leaves the new tree's flat text.
    words = TreeWords(old, new, acts, mapping, False)
    flat = "".join(t for t, s in words.flat((), False, None) if s != "del")
    assert flat == printer._flat(new)


_NOT3 = A.Unary("not", A.Unary("not", A.Unary("not", A.Sensor("contact", ("p0",)))))


@settings(max_examples=examples(200))
@given(_related_trees(), st.sampled_from([24, 40, 88]))
# Found in CI: room for markers kept where nothing is marked broke a line early.
@example((_NOT3, _NOT3), 24)
def test_with_nothing_changed_the_word_diff_is_the_printers_layout(pair, width) -> None:
    tree = pair[1]
    same = {p: p for p, _ in A.walk(tree)}
    lines = TreeWords(tree, tree, [], same, markers=True, width=width).assign("s")
    assert [show(ln, False) for ln in lines] == printer._assign(A.Assign("s", tree), width)


@settings(max_examples=examples(300))
@given(_pair_strategy())
def test_matching_is_one_to_one_and_keeps_types(pair) -> None:
    x, y = pair
    for a, b in zip(x.assigns, y.assigns):
        mapping = match_trees(a.expr, b.expr)
        assert len(set(mapping.values())) == len(mapping)
        for p, q in mapping.items():
            assert A.get(a.expr, p).type is A.get(b.expr, q).type


def test_deep_trees_diff_within_the_width_without_recursion() -> None:
    # The printer breaks trees at every depth now (it printed flat below 24 levels),
    # so the word diff follows it down, on an explicit stack.
    j, c = A.Sensor("angle", ("j",)), A.Sensor("contact", ("a",))
    tree: A.Expr = j
    for i in range(3000):
        tree = [A.Binary("*", tree, j), A.Unary("-", tree), A.Binary("**", j, tree),
                A.If(c, tree, j), A.Binary("+", j, tree)][i % 5]
    path = next(p for p, _ in A.walk(tree) if len(p) == 2000)
    changed = A.replace(tree, path, A.Num(-1.0))
    acts, mapping = diff_and_match(tree, changed)
    for markers in (True, False):
        lines = [re.sub(r"\x1b\[[0-9;]*m", "", show(ln, not markers))
                 for ln in TreeWords(tree, changed, acts, mapping, markers).assign("s")]
        assert max(map(len, lines)) <= printer.WIDTH
        assert any("[-" in ln or "\x1b" in ln for ln in lines) or not markers
    same = {p: p for p, _ in A.walk(changed)}
    lines = TreeWords(changed, changed, [], same, markers=True).assign("s")
    assert [show(ln, False) for ln in lines] == printer._assign(A.Assign("s", changed),
                                                                 printer.WIDTH)


def test_large_trees_diff_quickly_enough_to_run() -> None:
    tree: A.Expr = A.Sensor("angle", ("j",))
    for i in range(1500):
        tree = A.Binary("+", tree, A.Num(float(i)))
    changed = A.replace(tree, (0,) * 700 + (1,), A.Num(-1.0))
    acts = diff_trees(tree, changed)
    assert [(a.kind, a.old_path) for a in acts] == [("update", (0,) * 700 + (1,))]
    ctl = A.Controller("x", "c", (A.Assign("s", tree),))
    out = render(diff_controllers(ctl, dataclasses.replace(
        ctl, name="y", assigns=(A.Assign("s", changed),))))
    lines = out.splitlines()[3:]
    assert lines == ["    s =", "        ... 797 unchanged lines", *lines[2:5],
                     "        + [-799.0-]{+-1.0+}", *lines[6:9],
                     "        ... 697 unchanged lines"]
