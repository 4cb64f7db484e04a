"""gpdsl in notebooks (issue 12, item 3): ``gpdsl.play`` and ``gpdsl.Run`` display
themselves, show what the CLI writes (the player page, the report, the diff
text, byte for byte), and a run directory is opened strictly read-only, even
when it is damaged; ``docs/tour.ipynb`` runs top to bottom in a real kernel."""

from __future__ import annotations

import html
import json
import os
import shutil
import stat
import subprocess
import sys
import time
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings, strategies as st

import gpdsl
from gpdsl.cli import main
from gpdsl.evolution import rundir as R
from gpdsl.evolution.engine import evolve
from gpdsl.notebook import DamagedRunError, Diff, Individual, Lineage, Page, Population
from gpdsl.syntax import ast as A
from tests.conftest import examples
from tests.evolve_support import (
    ROOT, Crash, crash_after, crash_before_improved_checkpoint, edit_constant, reference_run,
    write_program,
)

WALKER = os.path.join(ROOT, "creatures", "walker.gp")
OPTIONS: dict[str, Any] = {"population": 6, "generations": 5, "seed": 7}
STOP_AFTER = 2  # the interrupted run's last checkpoint


# --- fixtures ---------------------------------------------------------------------------

@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished tree run of the short walker (5 generations of 6)."""
    _, out = reference_run(tmp_path_factory.mktemp("finished"), OPTIONS)
    return out


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The same run stopped after generation STOP_AFTER's checkpoint."""
    folder = tmp_path_factory.mktemp("interrupted")
    program = write_program(folder)
    out = folder / "run"
    with pytest.raises(Crash):
        evolve(str(program), "walker", "tree", out=out, workers=1,
               on_generation=crash_after(STOP_AFTER), **OPTIONS)
    return out


def _copy(run: Path, tmp_path: Path, name: str = "run") -> Path:
    out = tmp_path / name
    shutil.copytree(run, out)
    return out


def state_of(root: Path) -> dict[str, tuple[Any, ...]]:
    """Every file's bytes and every entry's mode, mtime and ctime, folders
    included: a file written, created and removed again (a lock, a temporary
    file), renamed or chmod'ed anywhere in ``root`` changes it."""
    out: dict[str, tuple[Any, ...]] = {}
    for path in [root, *sorted(root.rglob("*"))]:
        st_ = path.lstat()
        data = path.read_bytes() if path.is_file() else None
        out[str(path.relative_to(root))] = (data, st_.st_mode, st_.st_mtime_ns,
                                            st_.st_ctime_ns)
    return out


class _Frames(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.frames: list[dict[str, str | None]] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag == "iframe":
            self.frames.append(dict(attrs))


def srcdoc(fragment: str) -> str:
    """The page inside the one iframe of ``fragment`` (the parser unescapes it)."""
    p = _Frames()
    p.feed(fragment)
    assert len(p.frames) == 1, fragment[:200]
    frame = p.frames[0]
    assert frame.get("sandbox") == "allow-scripts"
    assert "height" in (frame.get("style") or "")
    page = frame.get("srcdoc")
    assert page is not None
    return page


def _text(fragment: str) -> str:
    """The text of an HTML fragment (tags dropped, entities resolved)."""
    import re

    return html.unescape(re.sub(r"<[^>]+>", "", fragment))


def cli_play(spec: str, out: Path, *extra: str) -> str:
    assert main(["play", spec, "--out", str(out), "--no-gif", *extra]) == 0
    return (out.parent / (out.name + ".html")).read_text(encoding="utf-8")


# --- gpdsl.play ------------------------------------------------------------------------

def test_play_is_lazy_and_exported() -> None:
    code = ("import sys, gpdsl; assert 'gpdsl.notebook' not in sys.modules; "
            "assert 'pymunk' not in sys.modules; "
            "from gpdsl.notebook import Player, Run, play; "
            "assert gpdsl.play is play and gpdsl.Player is Player and gpdsl.Run is Run")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
    assert {"play", "Player", "Run"} <= set(gpdsl.__all__)


@pytest.mark.parametrize("how", ["FILE:NAME", "FILE --controller", "FILE"])
def test_the_player_is_the_page_gpdsl_play_writes(how: str, tmp_path: Path, capsys) -> None:
    if how == "FILE":
        module = gpdsl.check(gpdsl.load(WALKER))
        one = A.Module((module.creature("walker"), module.find("trot")))
        spec = str(tmp_path / "one.gp")
        Path(spec).write_text(gpdsl.format(one), encoding="utf-8")
        player = gpdsl.play(spec, seconds=2.0)
        expected = cli_play(spec, tmp_path / "cli", "--seconds", "2")
    elif how == "FILE:NAME":
        player = gpdsl.play(f"{WALKER}:march", seconds=2.0)
        expected = cli_play(f"{WALKER}:march", tmp_path / "cli", "--seconds", "2")
    else:
        player = gpdsl.play(Path(WALKER), "trot")  # a path, and the creature's 10 s
        expected = cli_play(WALKER, tmp_path / "cli", "--controller", "trot")
    capsys.readouterr()
    assert player.html == expected
    assert srcdoc(player._repr_html_()) == expected
    assert 'id="gp-canvas"' in expected


def test_players_from_a_run_spec_are_what_gpdsl_play_writes(finished: Path, tmp_path: Path,
                                                             capsys) -> None:
    names = [m["name"] for m in map(json.loads, (finished / "lineage/gen-0003.jsonl")
                                   .read_text().splitlines())]
    for spec in (f"{finished}@2", str(finished), f"{finished}@3:{names[4]}"):
        player = gpdsl.play(spec)
        assert player.html == cli_play(spec, tmp_path / "cli")
        assert player.seconds == 2.0  # the run's creature's duration
    capsys.readouterr()
    # A name given apart, as --controller
    assert gpdsl.play(f"{finished}@3", names[4]).html == gpdsl.play(
        f"{finished}@3:{names[4]}").html


def test_players_from_objects() -> None:
    module = gpdsl.load(WALKER)
    walker = module.creature("walker")
    trot = gpdsl.check(module).find("trot")
    assert isinstance(walker, A.Creature) and isinstance(trot, A.Controller)
    by_spec = gpdsl.play(f"{WALKER}:trot", seconds=1.0).html
    assert gpdsl.play(module, "trot", seconds=1.0).html == by_spec
    assert gpdsl.play(walker, trot, seconds=1.0).html == by_spec
    assert gpdsl.play(module, trot, seconds=1.0).html == by_spec
    assert gpdsl.play(WALKER, trot, seconds=1.0).html == by_spec  # a FILE's creature
    assert gpdsl.play(walker, gpdsl.format(trot), seconds=1.0).html == by_spec
    one = A.Module((walker, trot))
    assert gpdsl.play(one, seconds=1.0).html == by_spec  # its only controller
    p = gpdsl.Player(walker, trot, 1.0)
    assert p.html == by_spec and p.creature == walker and p.controller == trot


def test_your_controller_on_a_runs_creature(finished: Path) -> None:
    """Source text or an AST played on the creature of a run (its source.gp's,
    here the two-second walker), for the run's evaluation time."""
    trot = gpdsl.check(gpdsl.load(WALKER)).find("trot")
    assert isinstance(trot, A.Controller)
    run = gpdsl.Run(finished)
    for controller in (gpdsl.format(trot), trot):
        p = gpdsl.play(str(finished), controller)
        assert p.creature == run.creature and p.seconds == 2.0
        assert p.html == gpdsl.Player(run.creature, trot, 2.0).html


def test_player_attributes_and_repr() -> None:
    p = gpdsl.play(f"{WALKER}:trot")
    assert p.seconds == 10.0
    assert p.distance == 680.4  # rounded as the CLI prints it
    assert _cm(p.result.distance) == "680.4" and p.fitness == p.result.fitness
    assert not p.exploded and p.frames == len(p.scene["frames"]["t"])
    assert repr(p) == "<gpdsl.Player walker / trot: distance 680.4 cm in 10 s>"
    assert p.creature.name == "walker" and p.controller.name == "trot"


def test_two_players_do_not_share_ids() -> None:
    a = gpdsl.play(f"{WALKER}:trot", seconds=0.5)._repr_html_()
    b = gpdsl.play(f"{WALKER}:march", seconds=0.5)._repr_html_()
    both = a + b
    # Every id is inside an iframe's escaped srcdoc, none in the notebook's page.
    assert 'id="' not in both and "<script" not in both and "<canvas" not in both
    assert srcdoc(a) != srcdoc(b)


def test_save_and_gif_write_what_the_cli_writes(tmp_path: Path, capsys) -> None:
    p = gpdsl.play(f"{WALKER}:march", seconds=1.0)
    out = p.save(tmp_path / "march.html")
    assert out == tmp_path / "march.html"
    assert out.read_text(encoding="utf-8") == p.html
    gif = p.gif(tmp_path / "march.gif", fps=10, size=(160, 90))
    assert gif == tmp_path / "march.gif"
    assert main(["play", f"{WALKER}:march", "--seconds", "1", "--out", str(tmp_path / "cli"),
                 "--no-html", "--fps", "10", "--size", "160x90"]) == 0
    capsys.readouterr()
    assert gif.read_bytes() == (tmp_path / "cli.gif").read_bytes()
    from PIL import Image

    from gpdsl.show.gif import frame_count

    with Image.open(gif) as im:
        assert im.n_frames == frame_count(1.0, 10)
    assert not [f for f in os.listdir(tmp_path) if f.startswith(R.TMP_PREFIX)]
    with pytest.raises(gpdsl.DslError, match="no such directory"):
        p.save(tmp_path / "nowhere" / "x.html")
    with pytest.raises(ValueError, match="fps"):
        p.gif(tmp_path / "x.gif", fps=0)
    with pytest.raises(ValueError, match="size"):
        p.gif(tmp_path / "x.gif", size=(1, 1))


def test_play_mistakes_are_located_errors(finished: Path) -> None:
    module = gpdsl.load(WALKER)
    walker = module.creature("walker")
    crank = gpdsl.load(os.path.join(ROOT, "creatures", "crank.gp"))
    trot = gpdsl.check(module).find("trot")
    cases = [
        (lambda: gpdsl.play(f"{WALKER}:trt"), "no controller 'trt'", "did you mean 'trot'"),
        (lambda: gpdsl.play(WALKER, "trt"), "no controller 'trt'", "did you mean 'trot'"),
        (lambda: gpdsl.play(module, "trt"), "no controller 'trt'", "did you mean 'trot'"),
        (lambda: gpdsl.play(module, "walker"), "is a creature, not a controller", ""),
        (lambda: gpdsl.play(module), "4 controllers to choose from",
         "'trot', 'march', 'pace', 'bound'"),
        (lambda: gpdsl.play(WALKER), "4 controllers to choose from", "NAME"),
        (lambda: gpdsl.play(walker), "a creature needs a controller", ""),
        (lambda: gpdsl.play(walker, "trot"), "needs the module or file", "FILE:NAME"),
        (lambda: gpdsl.play(crank.creature("crank"), trot), "written for creature 'walker'",
         "not 'crank'"),
        (lambda: gpdsl.play(crank, trot), "no creature 'walker'", "crank"),
        (lambda: gpdsl.play(walker, "controller x for walker {\n    fl = 2.0\n}\n"),
         "gives no tree for", ""),
        (lambda: gpdsl.play(walker, "controller x for worm {\n    s = 2.0\n}\n"),
         "written for creature 'worm'", "not 'walker'"),
        (lambda: gpdsl.play(walker, gpdsl.format(module)), "exactly one controller", "4"),
        (lambda: gpdsl.play(f"{finished}@9"), "no generation 9", "0–4"),
        (lambda: gpdsl.play(f"{finished}@1:nobody"), "no individual 'nobody'", ""),
        (lambda: gpdsl.play(str(finished), "trot"), "needs a generation", ""),
        (lambda: gpdsl.play(str(finished.parent)), "not a gpdsl run directory", ""),
    ]
    for call, says, also in cases:
        with pytest.raises(gpdsl.DslError) as info:
            call()
        assert says in str(info.value) and also in str(info.value), str(info.value)
        assert "Traceback" not in str(info.value)
    with pytest.raises(gpdsl.DslError, match="written for creature 'worm'") as info:
        gpdsl.play(walker, "# mine\ncontroller x for worm {\n    s = 2.0\n}\n")
    assert info.value.line == 2  # at the line you wrote
    with pytest.raises(TypeError):
        gpdsl.play(42)  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        gpdsl.play(walker, 42)  # type: ignore[arg-type]
    with pytest.raises(gpdsl.DslError, match="names a controller already"):
        gpdsl.play(f"{WALKER}:march", trot)


# --- gpdsl.Run: a finished run ---------------------------------------------------------

def test_a_finished_run(finished: Path) -> None:
    before = state_of(finished)
    run = gpdsl.Run(finished)
    assert run.state == "finished" and run.status == "finished: 5 of 5 generations"
    assert run.options == json.loads((finished / "run.json").read_text())["options"]
    assert run.options["population"] == 6 and run.seed == 7 and run.genome == "tree"
    assert run.done == run.requested == 5 and run.creature.name == "walker"
    lines = [json.loads(x) for x in (finished / "generations.jsonl").read_text().splitlines()]
    assert run.generations == lines
    run.generations[0]["best"] = "changed"  # copies: the run is not changed by it
    assert run.generations == lines
    frame = run.to_pandas()
    assert frame.index.name == "generation" and list(frame.index) == [0, 1, 2, 3, 4]
    assert {"best", "mean", "std", "min", "best_name", "best_size", "mean_size",
            "evaluations", "cache_hits", "exploded"} <= set(frame.columns)
    assert list(frame["best"]) == [g["best"] for g in lines]
    checkpoint = json.loads((finished / "checkpoint.json").read_text())
    assert repr(run) == (f"<gpdsl.Run {finished}: walker, tree genome, seed 7, 5 of 5 "
                         f"generations (finished), best "
                         f"{_cm(checkpoint['best']['fitness'])} cm "
                         f"({checkpoint['best']['name']})>")
    shown = run._repr_html_()
    assert "<svg" in shown and "fitness over generations" in shown
    for word in ("walker", "tree", "5 of 5 (finished)", checkpoint["best"]["name"]):
        assert word in _text(shown), word
    assert "<script" not in shown and "<iframe" not in shown
    assert state_of(finished) == before


def _cm(x: float) -> str:
    from gpdsl.console import cm

    return cm(x)


def test_the_best(finished: Path) -> None:
    run = gpdsl.Run(finished)
    best = run.best
    checkpoint = json.loads((finished / "checkpoint.json").read_text())["best"]
    assert isinstance(best, Individual)
    assert (best.name, best.generation, best.fitness) == (
        checkpoint["name"], checkpoint["generation"], checkpoint["fitness"])
    module = gpdsl.check(gpdsl.load(finished / "best.gp"))
    assert best.controller == module.find("best")
    assert best.op and best.parents  # from lineage/
    assert best.source == gpdsl.format(best.controller) == str(best)
    shown = best._repr_html_()
    assert "<pre" in shown and best.source in _text(shown)
    assert best.name in _text(shown) and "fitness" in _text(shown)
    assert repr(best).startswith(f"<gpdsl individual {best.name} (generation "
                                 f"{best.generation}): fitness {_cm(best.fitness)} cm")


@settings(max_examples=examples(20), deadline=None)
@given(data=st.data())
def test_any_generation_has_the_whole_population(finished: Path, data: st.DataObject) -> None:
    run = gpdsl.Run(finished)
    g = data.draw(st.integers(0, run.done - 1), label="generation")
    pop = run.population(g)
    assert isinstance(pop, Population) and pop.generation == g
    assert len(pop) == run.options["population"] == len(run.lineage(g))
    assert [m.name for m in pop] == [R.individual_name(g, i) for i in range(len(pop))]
    lineage = run.lineage(g)
    assert [m.fitness for m in pop] == [e["fitness"] for e in lineage]
    assert [m.op for m in pop] == [e["op"] for e in lineage]
    assert [list(m.parents) for m in pop] == [e["parents"] for e in lineage]
    row = run.generations[g]
    assert pop.best.name == row["best_name"] and pop.best.fitness == row["best"]
    assert pop.best.size == row["best_size"]


def test_population_and_lineage_show_themselves(finished: Path) -> None:
    run = gpdsl.Run(finished)
    pop, lineage = run.population(3), run.lineage(3)
    file = [json.loads(x) for x in (finished / "lineage/gen-0003.jsonl").read_text()
            .splitlines()]
    assert isinstance(lineage, Lineage) and list(lineage) == file
    assert sum(lineage.counts().values()) == len(file)
    for obj in (pop, lineage):
        shown = obj._repr_html_()
        assert shown.startswith('<table class="gp-table">') and shown.count("<tr>") == 7
        assert all(m["name"] in shown for m in file)
        assert "generation 3" in repr(obj) and "6 individuals" in repr(obj)
    assert f"{pop.best.name} (best)" in pop._repr_html_()
    frame = pop.to_pandas()
    assert frame.index.name == "name" and {"fitness", "size", "op", "parents"} <= set(
        frame.columns)
    assert list(lineage.to_pandas().index) == [e["name"] for e in file]
    assert pop.by_name(file[2]["name"]).fitness == file[2]["fitness"]
    assert pop[file[2]["name"]] == pop.by_name(file[2]["name"]) == pop[2]
    with pytest.raises(KeyError, match="no individual 'nobody' in generation 3"):
        pop["nobody"]


def test_bad_generations_are_clear_errors(finished: Path) -> None:
    run = gpdsl.Run(finished)
    for call in (lambda: run.population(99), lambda: run.lineage(5),
                 lambda: run.population(-1), lambda: run.play(99),
                 lambda: run.diff(0, 99), lambda: run.diff("@99", 0),
                 lambda: run.report(99)):
        with pytest.raises(gpdsl.DslError) as info:
            call()
        assert str(info.value).startswith(f"{finished}: error: generation ")
        assert "is not in this run (0–4)" in str(info.value)
    with pytest.raises(gpdsl.DslError, match="needs its generation"):
        run.play(name="g0001i0001")
    with pytest.raises(gpdsl.DslError, match="expected a generation number"):
        run.diff("3", 0)
    with pytest.raises(gpdsl.DslError, match="no individual 'nobody'"):
        run.diff("@1:nobody", 0)
    with pytest.raises(TypeError):
        run.population("3")  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        run.population(True)


# --- gpdsl.Run: what the CLI shows -------------------------------------------------------

def test_diff_is_what_gpdsl_diff_prints(finished: Path, capsys) -> None:
    run = gpdsl.Run(finished)
    name = R.individual_name(2, 3)
    for a, b, specs in ((0, 4, ("@0", "@4")), ("@2:" + name, "best", (f"@2:{name}", "")),
                        ("@1", 3, ("@1", "@3"))):
        d = run.diff(a, b)
        assert isinstance(d, Diff)
        code = main(["diff", f"{finished}{specs[0]}", f"{finished}{specs[1]}",
                     "--color", "never"])
        out = capsys.readouterr().out
        assert code == (0 if d.identical else 1)
        assert str(d) == out
        if not d.identical:
            shown = d._repr_html_()
            assert 'class="gp-diff"' in shown and ("<del>" in shown or "<ins>" in shown
                                                  or "gp-mv" in shown)
            assert "<style>" in shown and "id=" not in shown
            assert f"{finished}{specs[0]}" in repr(d)
        assert main(["diff", f"{finished}{specs[0]}", f"{finished}{specs[1]}",
                     "--script"]) == code
        assert d.script() == capsys.readouterr().out
    same = run.diff(2, "@2")
    assert same.identical and str(same) == "" and "identical" in repr(same)
    assert "identical" in same._repr_html_()


def test_report_is_the_page_gpdsl_report_writes(finished: Path, tmp_path: Path,
                                                capsys) -> None:
    before = state_of(finished)
    run = gpdsl.Run(finished)
    page = run.report()
    assert isinstance(page, Page)
    assert main(["report", str(finished), "--out", str(tmp_path / "cli.html")]) == 0
    assert page.html == (tmp_path / "cli.html").read_text(encoding="utf-8")
    assert srcdoc(page._repr_html_()) == page.html
    name = R.individual_name(3, 1)
    assert main(["report", f"{finished}@3:{name}", "--out", str(tmp_path / "one.html")]) == 0
    assert run.report(3, name).html == (tmp_path / "one.html").read_text(encoding="utf-8")
    capsys.readouterr()
    assert page.save(tmp_path / "mine.html").read_text(encoding="utf-8") == page.html
    assert repr(page).startswith(f"<gpdsl page 'gpdsl report: {finished}'")
    assert state_of(finished) == before  # built in memory: no report.html in the run


def test_run_players_are_what_gpdsl_play_writes(finished: Path, tmp_path: Path,
                                                capsys) -> None:
    run = gpdsl.Run(finished)
    name = R.individual_name(4, 2)
    assert run.play().html == cli_play(str(finished), tmp_path / "a")
    assert run.play(1).html == cli_play(f"{finished}@1", tmp_path / "b")
    assert run.play(4, name).html == cli_play(f"{finished}@4:{name}", tmp_path / "c")
    assert run.play(seconds=0.5).seconds == 0.5
    capsys.readouterr()


# --- interrupted, running, not started, damaged ------------------------------------------

def test_an_interrupted_run_opens_and_says_how_to_continue(interrupted: Path) -> None:
    before = state_of(interrupted)
    run = gpdsl.Run(interrupted)
    assert run.state == "interrupted" and run.done == STOP_AFTER + 1
    assert run.status == (f"interrupted after generation {STOP_AFTER} of 5 "
                          f"({STOP_AFTER + 1} of 5 generations done); continue with: "
                          f"gpdsl evolve --resume {interrupted}")
    assert run.status in _text(run._repr_html_())
    assert "(interrupted)" in repr(run)
    assert len(run.generations) == STOP_AFTER + 1 and len(run.to_pandas()) == STOP_AFTER + 1
    assert len(run.population(STOP_AFTER)) == 6
    with pytest.raises(gpdsl.DslError, match=f"generation {STOP_AFTER + 1} is not in this run "
                                             f"\\(0–{STOP_AFTER}\\)"):
        run.population(STOP_AFTER + 1)
    assert run.best.generation <= STOP_AFTER
    assert state_of(interrupted) == before


def test_lines_and_files_of_an_unfinished_generation_are_left_out(interrupted: Path,
                                                                  tmp_path: Path) -> None:
    """A run killed mid-generation may leave that generation's statistics line and
    population file (resume redoes them): they are not a finished generation."""
    out = _copy(interrupted, tmp_path)
    g = STOP_AFTER + 1
    line = json.loads((out / "generations.jsonl").read_text().splitlines()[-1])
    with open(out / "generations.jsonl", "a", encoding="utf-8") as f:
        f.write(json.dumps({**line, "generation": g, "best": 1e9}) + "\n")
    shutil.copy(R.population_path(out, STOP_AFTER), R.population_path(out, g))
    run = gpdsl.Run(out)
    assert [row["generation"] for row in run.generations] == list(range(g))
    with pytest.raises(gpdsl.DslError, match=f"generation {g} is not in"):
        run.population(g)


def test_best_written_before_its_checkpoint(finished: Path, tmp_path: Path,
                                            monkeypatch) -> None:
    """Stopped between best.gp and checkpoint.json of a generation that improved:
    the best is still the checkpoint's, read from its population."""
    program = write_program(tmp_path)
    out = tmp_path / "run"
    improved = crash_before_improved_checkpoint(program, finished, out, monkeypatch, OPTIONS)
    run = gpdsl.Run(out)
    best = run.best
    assert best.generation < improved and run.state == "interrupted"
    assert best == run.population(best.generation).by_name(best.name)
    assert run.play().controller == best.controller


def test_a_run_being_written_says_so(finished: Path, tmp_path: Path) -> None:
    from gpdsl.evolution.lock import LOCK_NAME

    out = _copy(finished, tmp_path)
    info = {"pid": os.getpid(), "host": os.uname().nodename, "command": "gpdsl evolve",
            "since": time.time()}
    (out / LOCK_NAME).write_text(json.dumps(info) + "\n")
    run = gpdsl.Run(out)
    assert run.state == "being written"
    assert run.status.startswith(f"being written by process {os.getpid()} (gpdsl evolve)")
    # A lock file left by a process that is gone: not being written.
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    (out / LOCK_NAME).write_text(json.dumps({**info, "pid": dead.pid}) + "\n")
    assert gpdsl.Run(out).state == "finished"


def test_a_run_with_no_finished_generation(finished: Path, tmp_path: Path) -> None:
    out = tmp_path / "new"
    out.mkdir()
    for name in ("run.json", "source.gp"):
        shutil.copy(finished / name, out / name)
    run = gpdsl.Run(out)
    assert run.state == "not started" and run.generations == [] and run.done == 0
    assert "no generation has finished yet" in run.status
    assert f"gpdsl evolve --resume {out}" in run.status
    assert "<svg" not in run._repr_html_()
    with pytest.raises(gpdsl.DslError, match="no generation has finished yet"):
        run.best
    with pytest.raises(gpdsl.DslError, match="no generation has finished yet"):
        run.population(0)
    with pytest.raises(gpdsl.DslError, match="no generation has finished yet"):
        run.play()


def test_what_is_no_run_is_refused(tmp_path: Path) -> None:
    with pytest.raises(gpdsl.DslError, match="not a gpdsl run directory"):
        gpdsl.Run(tmp_path)
    with pytest.raises(gpdsl.DslError, match="not a gpdsl run directory"):
        gpdsl.Run(tmp_path / "missing")


def _truncate(path: Path) -> None:
    path.write_text("".join(path.read_text().splitlines(keepends=True)[:2]))


DAMAGE = {
    "population deleted": (["population/gen-0002.gp"], lambda out: (
        out / "population/gen-0002.gp").unlink(), "missing"),
    "population edited": (["population/gen-0001.gp"], lambda out: (
        out / "population/gen-0001.gp").write_text(
            edit_constant((out / "population/gen-0001.gp").read_text())), "changed since"),
    "generations.jsonl truncated": (["generations.jsonl"], lambda out: _truncate(
        out / "generations.jsonl"), "shorter than the checkpoint says (2 of 5"),
    "two files": (["population/gen-0000.gp", "lineage/gen-0003.jsonl"], lambda out: (
        (out / "population/gen-0000.gp").unlink(),
        (out / "lineage/gen-0003.jsonl").write_text("")), "1 more damaged file"),
}


@pytest.mark.parametrize("damage", sorted(DAMAGE))
def test_a_damaged_run_is_refused_and_nothing_is_written(finished: Path, tmp_path: Path,
                                                         damage: str) -> None:
    names, do, says = DAMAGE[damage]
    out = _copy(finished, tmp_path)
    do(out)
    before = state_of(out)
    with pytest.raises(gpdsl.DslError) as info:
        gpdsl.Run(out)
    err = info.value
    assert isinstance(err, DamagedRunError)
    text = str(err)
    assert text.startswith(f"{out / names[0]}: error: the run is damaged: ")
    assert says in text
    for name in names:
        assert f"{out / name}: error:" in text
    assert f"gpdsl evolve --resume {out} --repair" in text
    assert "nothing was changed" in text
    assert [e.filename for e in err.errors] == [str(out / n) for n in names]
    assert state_of(out) == before


def test_a_damaged_checkpoint_says_what_to_do(finished: Path, tmp_path: Path) -> None:
    out = _copy(finished, tmp_path)
    (out / "checkpoint.json").write_text("{garbage")
    before = state_of(out)
    with pytest.raises(gpdsl.DslError, match="remove it, and gpdsl evolve --resume"):
        gpdsl.Run(out)
    assert state_of(out) == before


def _read_only(root: Path) -> None:
    for path in [root, *root.rglob("*")]:
        mode = path.stat().st_mode
        path.chmod(mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))


def _writable(root: Path) -> None:
    for path in [root, *root.rglob("*")]:
        path.chmod(path.stat().st_mode | stat.S_IWUSR)


def test_a_read_only_run_opens_and_shows_everything(finished: Path, tmp_path: Path) -> None:
    """Every reader on a copy made read-only (chmod -R a-w): as root, permissions
    do not stop writes, so the proof is the unchanged state of every file and
    folder (bytes, modes, mtimes and ctimes: a lock or temporary file made and
    removed again would change its folder's)."""
    out = _copy(finished, tmp_path)
    damaged = _copy(finished, tmp_path, "damaged")
    (damaged / "population/gen-0001.gp").unlink()
    _read_only(out)
    _read_only(damaged)
    try:
        before, before_damaged = state_of(out), state_of(damaged)
        run = gpdsl.Run(out)
        run._repr_html_()
        run.to_pandas()
        run.best._repr_html_()
        for g in range(run.done):
            run.population(g)._repr_html_()
            run.lineage(g)._repr_html_()
        run.diff(0, 4)._repr_html_()
        run.play(seconds=0.5)._repr_html_()
        run.report(seconds=0.5)._repr_html_()
        with pytest.raises(DamagedRunError, match="--repair"):
            gpdsl.Run(damaged)
        assert state_of(out) == before
        assert state_of(damaged) == before_damaged
        if os.geteuid() != 0:  # permissions are a second proof where they hold
            assert not os.access(out / "run.json", os.W_OK)
    finally:
        _writable(out)
        _writable(damaged)


def test_to_pandas_without_pandas_says_how_to_get_it(finished: Path, monkeypatch) -> None:
    run = gpdsl.Run(finished)
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas raises ImportError
    for call in (run.to_pandas, run.population(0).to_pandas, run.lineage(0).to_pandas):
        with pytest.raises(ImportError, match=r"pip install 'gpdsl\[notebook\]'"):
            call()


# --- the tour ---------------------------------------------------------------------------

#: Installed as the first cell of the tour's copy: records every write the kernel
#: makes (open for writing, mkdir, rename, remove, chmod) under the repository.
_WATCH = """
import os as _os, sys as _sys
_ROOT = {root!r}
_WRITES = []
def _watch(event, args):
    if event == "open":
        path, mode, flags = args
        writing = (isinstance(mode, str) and any(c in mode for c in "wax+")) or (
            isinstance(flags, int) and flags & (_os.O_WRONLY | _os.O_RDWR | _os.O_CREAT))
        paths = [path] if writing else []
    elif event in ("os.mkdir", "os.rename", "os.remove", "os.rmdir", "os.chmod",
                   "os.truncate", "os.link", "os.symlink", "shutil.rmtree", "os.utime"):
        paths = [a for a in args[:2] if isinstance(a, (str, bytes, _os.PathLike))]
    else:
        return
    for p in paths:
        if isinstance(p, int):
            continue
        full = _os.path.realpath(_os.fsdecode(p))
        if full.startswith(_ROOT + _os.sep) and "__pycache__" not in full:
            _WRITES.append((event, full))
_sys.addaudithook(_watch)
"""


def test_the_tour_runs_in_a_real_kernel(tmp_path: Path) -> None:
    """docs/tour.ipynb, executed by nbclient in the python3 kernel from a
    temporary folder: no cell fails, the player and a diff are among its
    outputs, and nothing is written into the repository."""
    import nbclient
    import nbformat

    source = Path(ROOT) / "docs" / "tour.ipynb"
    original = source.read_bytes()
    nb = nbformat.reads(original.decode("utf-8"), as_version=4)
    assert all(not c.get("outputs") for c in nb.cells if c.cell_type == "code"), \
        "store the tour without outputs"
    root = os.path.realpath(ROOT)
    nb.cells.insert(0, nbformat.v4.new_code_cell(_WATCH.format(root=root)))
    nb.cells.append(nbformat.v4.new_code_cell("print(repr(_WRITES))"))
    def outputs() -> set[str]:  # what the tour would leave in the repository's root
        return {n for n in os.listdir(ROOT) if n in ("runs", "bound.html", "report.html")
                or n.startswith("gpdsl-tour") or n.endswith((".gif", ".html"))}

    left = outputs()
    t0 = time.monotonic()
    nbclient.NotebookClient(nb, timeout=180, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    took = time.monotonic() - t0
    assert took < 60, f"the tour took {took:.0f} s"
    pages = []
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            assert out.get("output_type") != "error", out
            data = out.get("data", {})
            if "text/html" in data:
                pages.append(data["text/html"])
    shown = "\n".join(pages)
    assert '<canvas id="gp-canvas"' in html.unescape(shown)  # a player, in its iframe
    assert "gpdsl-scene" in html.unescape(shown)
    assert 'class="gp-diff"' in shown  # the diff, inline
    assert "<svg" in shown and 'class="gp-table"' in shown  # the run's chart, a table
    writes = nb.cells[-1].outputs[0]["text"].strip()
    assert writes == "[]", writes
    assert source.read_bytes() == original
    assert outputs() == left
    assert not os.listdir(tmp_path)  # the tour cleans up after itself


# --- markup in names, and a run being written while it is read ---------------------------

def test_names_cannot_inject_markup(finished: Path, tmp_path: Path) -> None:
    """A run directory's name (and a program's comments) reach every display
    escaped: the notebook's page gets no element of theirs."""
    out = _copy(finished, tmp_path, 'r"><script>alert(1)</script><b x="')
    run = gpdsl.Run(out)
    shown = [run._repr_html_(), run.population(1)._repr_html_(),
             run.lineage(1)._repr_html_(), run.diff(0, 4)._repr_html_(),
             run.best._repr_html_()]
    for fragment in shown:
        assert "<script" not in fragment and "<b " not in fragment
    walker = gpdsl.load(WALKER).creature("walker")
    text = gpdsl.format(gpdsl.check(gpdsl.load(WALKER)).find("trot"))
    evil = '# "></iframe><script>alert(1)</script>\n' + text
    player = gpdsl.play(walker, evil, seconds=0.5)
    fragment = player._repr_html_()
    assert "<script" not in fragment.replace(
        "&lt;script", "") and fragment.count("<iframe") == 1
    assert srcdoc(fragment) == player.html  # the one iframe holds the whole page
    assert "&lt;/iframe&gt;&lt;script&gt;" in player.html  # escaped in the page too


def test_a_run_read_while_it_is_written(tmp_path: Path) -> None:
    """``gpdsl evolve`` writing in another process: every open sees a consistent
    checkpoint (never a false alarm about damage), says it is being written,
    and reads its generations; the writer is never disturbed."""
    from tests.evolve_support import start_gpdsl, wait_for_checkpoint

    program = write_program(tmp_path)
    out = tmp_path / "live"
    proc = start_gpdsl(["evolve", str(program), "--creature", "walker", "--population", "10",
                        "--generations", "60", "--seed", "3", "--out", str(out), "-q",
                        "--workers", "1"])
    try:
        wait_for_checkpoint(proc, out, 1)
        seen: set[str] = set()
        opened = 0
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline and proc.poll() is None:
            run = gpdsl.Run(out)
            opened += 1
            seen.add(run.state)
            assert len(run.generations) == run.done
            last = run.done - 1
            assert len(run.population(last)) == 10
            assert run.best.generation <= last
        assert opened >= 3, opened
        # "finished" once the writer let go of the run at its last generation.
        assert "being written" in seen and seen <= {"being written", "finished"}, seen
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=60)
    run = gpdsl.Run(out)
    if proc.returncode != 0:  # stopped by SIGTERM before its last generation
        assert "terminated; continue with" in err
        assert run.state == "interrupted"
