"""gpdsl experiment: the file, the grid (skip, resume after kill -9, a real Dask
cluster), and the summary's statistics checked against scipy and numpy."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.stats

from gpdsl.cli import main
from gpdsl.experiment import ExperimentError, load_experiment, parse_experiment
from gpdsl.experiment.grid import run_grid
from gpdsl.experiment.spec import EXAMPLE
from gpdsl.experiment.stats import a12, describe, holm
from gpdsl.experiment.summary import WALL_TIME_KEYS, summarize, write_summary
from tests.evolve_support import CREATURES, WALKER2, snapshot

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

GRID = """
creatures = ["walker2.gp:walker"]
seeds = 4
threshold = 3.0
baselines = ["trot"]
[options]
population = 8
generations = 3
[configs.tree]
genome = "tree"
[configs.chapter]
genome = "tree"
chapter = true
p-mut = 0.2
[configs.seq]
genome = "sequence"
every = 0.1
"""


def _write(folder: Path, text: str = GRID, name: str = "grid.toml") -> Path:
    (folder / "walker2.gp").write_text(WALKER2, encoding="utf-8")
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def _same_run(a: Path, b: Path) -> None:
    """Byte-identical run directories but for run.json's "source", the program's path."""
    sa, sb = snapshot(a), snapshot(b)
    ra, rb = json.loads(sa.pop("run.json")), json.loads(sb.pop("run.json"))
    ra.pop("source"), rb.pop("source")
    assert ra == rb and sa == sb, f"{a} and {b} differ"


def _strip(summary: Any) -> Any:
    """The summary without its wall-clock times."""
    if isinstance(summary, dict):
        return {k: _strip(v) for k, v in summary.items() if k not in WALL_TIME_KEYS}
    if isinstance(summary, list):
        return [_strip(v) for v in summary]
    return summary


@pytest.fixture(scope="module")
def grid(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    folder = tmp_path_factory.mktemp("grid")
    path = _write(folder)
    exp = load_experiment(path, folder / "out")
    run_grid(exp, workers=2)
    summary = summarize(exp)
    write_summary(exp, summary)
    return folder, summary


# --- the file -----------------------------------------------------------------------

def test_the_help_shows_an_example_that_is_a_valid_experiment(tmp_path: Path,
                                                              capsys) -> None:
    with pytest.raises(SystemExit):
        main(["experiment", "--help"])
    out = capsys.readouterr().out
    for line in EXAMPLE.splitlines():
        assert line.strip() in out
    (tmp_path / "creatures").mkdir()
    for name in ("walker.gp", "figure61.gp"):
        shutil.copy(Path(CREATURES) / name, tmp_path / "creatures" / name)
    (tmp_path / "experiments").mkdir()
    exp = parse_experiment(EXAMPLE, tmp_path / "experiments" / "example.toml")
    assert [c.name for c in exp.configs] == ["tree", "tree-chapter", "sequence"]
    assert [c.name for c in exp.creatures] == ["walker", "figure61"]
    assert exp.seeds == tuple(range(10)) and exp.out == Path("runs/example")
    assert len(exp.runs()) == 60
    chapter = exp.configs[1].options_for(3)
    assert chapter.seed == 3 and chapter.generations == 30 and not chapter.root_crossover
    assert exp.configs[2].options_for(0).every == 0.1


@pytest.mark.parametrize("text, message", [
    ("creatures = [", "not valid TOML"),
    ('creatures = ["walker2.gp"]\nseeds = 2\nthreshold = 1.0\nbogus = 1\n[configs.a]\n'
     'genome = "tree"', "unknown key(s) bogus"),
    ('creatures = ["walker2.gp"]\nseeds = 2\nthreshold = 1.0', "needs 'configs'"),
    ('creatures = ["walker2.gp:walker"]\nseeds = 2\nthreshold = 1.0\n[configs.a]\n'
     'genome = "trees"', "genome must be"),
    ('creatures = ["walker2.gp:walker"]\nseeds = 2\nthreshold = 1.0\n[configs.a]\n'
     'genome = "tree"\nseed = 4', "'seed' is not an option"),
    ('creatures = ["walker2.gp:walker"]\nseeds = 2\nthreshold = 1.0\n[configs.a]\n'
     'genome = "tree"\np-mutt = 0.1', "unknown option 'p-mutt'"),
    ('creatures = ["walker2.gp:walker"]\nseeds = 2\nthreshold = 1.0\n[configs.a]\n'
     'genome = "tree"\np-mut = 1.5', "p-mut must be a probability"),
    ('creatures = ["walker2.gp"]\nseeds = 2\nthreshold = 1.0\n[configs.a]\ngenome = "tree"',
     "has 2 creatures"),
    ('creatures = ["walker2.gp:worm"]\nseeds = [1, 1]\nthreshold = 1.0\n[configs.a]\n'
     'genome = "tree"', "seeds repeat"),
    ('creatures = ["walker2.gp:walker"]\nseeds = 2\nthreshold = { worm = 1.0 }\n'
     '[configs.a]\ngenome = "tree"', "not in the experiment"),
    ('creatures = ["walker2.gp:walker"]\nseeds = 2\nthreshold = 1.0\n[configs.a]\n'
     'genome = "tree"\nseed-controllers = ["wriggle"]', "no controller 'wriggle'"),
    ('creatures = ["walker2.gp:walker"]\nseeds = 2\nthreshold = 1.0\nbaselines = ["x"]\n'
     '[configs.a]\ngenome = "tree"', "baseline 'x'"),
    ('creatures = ["nowhere.gp"]\nseeds = 2\nthreshold = 1.0\n[configs.a]\ngenome = "tree"',
     "nowhere.gp"),
    ('creatures = ["walker2.gp:walker"]\nseeds = 2\nthreshold = 1.0\n[configs.tree-0.2]\n'
     'genome = "tree"', 'a configuration name with a dot needs quotes: [configs."tree-0.2"]'),
])
def test_mistakes_in_the_file_are_clear_errors(tmp_path: Path, text: str,
                                               message: str) -> None:
    path = _write(tmp_path, text)
    with pytest.raises(ExperimentError if "nowhere" not in text else Exception) as err:
        load_experiment(path)
    assert message in str(err.value)
    assert str(path) in str(err.value) or "nowhere" in text


def test_a_toml_syntax_error_is_located(tmp_path: Path, capsys) -> None:
    path = _write(tmp_path, 'creatures = ["walker2.gp"]\nseeds = = 3\n')
    assert main(["experiment", str(path)]) == 1
    err = capsys.readouterr().err
    assert f"{path}:2:" in err and "not valid TOML" in err and "Traceback" not in err


# --- the summary ----------------------------------------------------------------------

def test_summary_statistics_are_scipys_and_numpys(grid: tuple[Path, dict[str, Any]]) -> None:
    folder, summary = grid
    out = folder / "out"
    assert summary["runs"] == summary["finished"] == 12
    bests: dict[str, list[float]] = {}
    for cell in summary["results"]:
        values = []
        for seed in range(4):
            rundir = out / cell["config"] / "walker" / f"seed-{seed}"
            gens = [json.loads(line) for line in
                    (rundir / "generations.jsonl").read_text().splitlines()]
            values.append(max(g["best"] for g in gens))
            run = next(r for r in cell["runs"] if r["seed"] == seed)
            assert run["best"] == values[-1]
            reached = next((g["generation"] for g in gens if
                            max(h["best"] for h in gens[:g["generation"] + 1]) >= 3.0), None)
            assert run["reached"] == reached
            if reached is not None:
                assert run["evaluations_to_threshold"] == sum(
                    g["evaluations"] for g in gens[:reached + 1])
        bests[cell["config"]] = values
        b = cell["best"]
        q1, med, q3 = np.percentile(values, [25, 50, 75])
        assert (b["median"], b["q1"], b["q3"]) == (med, q1, q3)
        assert b["mean"] == pytest.approx(np.mean(values))
        assert b["sd"] == pytest.approx(np.std(values, ddof=1))
        assert (b["min"], b["max"], b["n"]) == (min(values), max(values), 4)
        assert cell["successes"] == sum(v >= 3.0 for v in values)
        assert cell["success_rate"] == cell["successes"] / 4
        assert cell["invalid_bests"] == 0
    pairs = summary["comparisons"]
    assert [(p["a"], p["b"]) for p in pairs] == [("tree", "chapter"), ("tree", "seq"),
                                                 ("chapter", "seq")]
    for p in pairs:
        u, pv = scipy.stats.mannwhitneyu(bests[p["a"]], bests[p["b"]],
                                         alternative="two-sided")
        assert p["u"] == u and p["p"] == pytest.approx(pv)
        assert p["a12"] == pytest.approx(u / 16)  # A12 is U / (n m)
    assert [p["p_holm"] for p in pairs] == holm([p["p"] for p in pairs])
    curve = summary["curves"]["walker"]["tree"]
    assert curve["x"] == [8, 16, 24]
    assert curve["median"] == sorted(curve["median"])  # best so far never drops
    assert summary["baselines"][0]["controller"] == "trot"


def test_summary_files_are_written_and_self_contained(grid) -> None:
    folder, summary = grid
    out = folder / "out"
    assert json.loads((out / "summary.json").read_text()) == summary
    md = (out / "summary.md").read_text()
    assert "## walker" in md and "| tree |" in md and "Hand-written: `trot`" in md
    # The overview: one row per configuration, median [quartiles] and successes.
    for cell in summary["results"]:
        b = cell["best"]
        assert f"| {cell['config']} | {b['median']:,.1f} [{b['q1']:,.1f}, {b['q3']:,.1f}] " \
               f"{cell['successes']}/{b['n']} |" in md
    page = (out / "summary.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and "<svg" in page and "curve-walker" in page
    assert "<script" not in page and "http://" not in page.replace(
        "http://www.w3.org", "") and "https://" not in page


def test_statistics_helpers() -> None:
    assert a12([1, 2, 3], [1, 2, 3]) == 0.5
    assert a12([5, 6], [1, 2]) == 1.0 and a12([1], [2]) == 0.0
    assert describe([])["median"] is None and describe([4.0])["sd"] is None
    assert holm([0.01, None, 0.04, 0.03]) == [0.03, None, 0.06, 0.06]


# --- the grid ---------------------------------------------------------------------------

def test_a_finished_grid_is_skipped_and_gives_the_same_summary(grid, tmp_path) -> None:
    folder, summary = grid
    exp = load_experiment(folder / "grid.toml", folder / "out")
    before = {p: p.stat().st_mtime_ns for p in (folder / "out").rglob("checkpoint.json")}
    run_grid(exp, workers=1)
    after = {p: p.stat().st_mtime_ns for p in (folder / "out").rglob("checkpoint.json")}
    assert before == after and len(before) == 12
    assert _strip(summarize(exp)) == _strip(summary)


def test_runs_made_with_other_options_are_refused(grid, tmp_path: Path) -> None:
    folder, _ = grid
    changed = GRID.replace("p-mut = 0.2", "p-mut = 0.3")
    path = _write(tmp_path, changed)
    exp = load_experiment(path, folder / "out")
    with pytest.raises(ExperimentError, match="another p-mut"):
        run_grid(exp, workers=1)


def test_more_generations_continue_the_runs(grid, tmp_path: Path) -> None:
    folder, _ = grid
    out = tmp_path / "out"
    shutil.copytree(folder / "out", out)
    path = _write(tmp_path, GRID.replace("generations = 3", "generations = 4"))
    exp = load_experiment(path, out)
    run_grid(exp, workers=1)
    fresh = tmp_path / "fresh"
    run_grid(load_experiment(path, fresh), workers=1)
    for spec in exp.runs():
        _same_run(spec.rundir, fresh / spec.rundir.relative_to(out))


def _start(args: list[str], cwd: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": ROOT}
    return subprocess.Popen([sys.executable, "-m", "gpdsl.cli", "experiment", *args, "-q"],
                            cwd=cwd, env=env, start_new_session=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _checkpoints(out: Path) -> int:
    """How many runs have a checkpoint; a run directory being written atomically
    may vanish under the walk (its temporary name is renamed), so retry."""
    while True:
        try:
            return sum(1 for _ in out.rglob("checkpoint.json"))
        except FileNotFoundError:
            continue


def test_a_killed_experiment_resumes_to_the_same_summary(grid, tmp_path: Path) -> None:
    folder, summary = grid
    path = _write(tmp_path)
    out = tmp_path / "out"
    proc = _start([str(path), "--out", str(out), "--workers", "2"], tmp_path)
    deadline = time.monotonic() + 120
    # Kill it once a few runs have checkpoints, while others are under way.
    while _checkpoints(out) < 3:
        assert proc.poll() is None, proc.communicate()[1].decode()
        assert time.monotonic() < deadline, "the experiment made no progress"
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (out / "summary.json").exists()
    proc = _start([str(path), "--out", str(out), "--workers", "1"], tmp_path)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err.decode()
    resumed = json.loads((out / "summary.json").read_text())
    assert _strip(resumed) == _strip(summary)
    for spec in load_experiment(path, out).runs():
        _same_run(spec.rundir, folder / "out" / spec.rundir.relative_to(out))


def test_a_grid_on_a_real_local_dask_cluster(grid, tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")
    folder, summary = grid
    path = _write(tmp_path)
    out = tmp_path / "out"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None,
                                  silence_logs=40) as cluster:
        address = "dask://" + cluster.scheduler_address[len("tcp://"):]
        assert main(["experiment", str(path), "--out", str(out), "--executor", address,
                     "-q"]) == 0
    assert _strip(json.loads((out / "summary.json").read_text())) == _strip(summary)
    timing = (out / "tree" / "walker" / "seed-0" / "timing.jsonl").read_text()
    assert '"executor": "ClientExecutor"' in timing  # the cluster's, shared by the runs


def test_the_command_prints_the_results_and_summary_only_runs_nothing(grid, capsys) -> None:
    folder, _ = grid
    assert main(["experiment", str(folder / "grid.toml"), "--out", str(folder / "out"),
                 "--summary-only"]) == 0
    out = capsys.readouterr().out
    assert "walker" in out and "tree" in out and "summary.html" in out


def test_a_median_that_some_runs_reached_is_not_called_never() -> None:
    from gpdsl.experiment.summary import _unreached

    assert _unreached({"successes": 0}) == "never"
    assert _unreached({"successes": 1}) == "not reached by half the runs"


# --- hostile files (the reproductions) ------------------------------------------

ONE = ('creatures = [{c}]\nseeds = 1\nthreshold = 1.0\n[options]\npopulation = 8\n'
       'generations = 1\n[configs.a]\ngenome = "tree"\n')


def _error_of(path: Path, capsys, *more: str) -> str:
    """What ``gpdsl experiment FILE`` prints for a mistake (exit 1, one message)."""
    assert main(["experiment", str(path), "--summary-only", *more]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


def test_a_nul_byte_in_a_creature_path_is_an_error(tmp_path: Path, capsys) -> None:
    path = _write(tmp_path, ONE.format(c='"../creatures/walker\\u0000.gp"'))
    err = _error_of(path, capsys)
    assert err.startswith(f"{path}: error: creatures[0]: ") and "NUL" in err


@pytest.mark.parametrize("value", ["[" * 1000 + "]" * 1000, "{a=" * 1000 + "1" + "}" * 1000])
def test_values_nested_a_thousand_deep_are_an_error(tmp_path: Path, capsys,
                                                    value: str) -> None:
    path = _write(tmp_path, f"creatures = {value}\n")
    assert "nested too deeply" in _error_of(path, capsys)


def test_a_fifo_as_creature_is_refused_without_opening_it(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "pipe.gp")
    path = _write(tmp_path, ONE.format(c='"pipe.gp"'))
    # A process of its own: opening the FIFO would block it for good.
    done = subprocess.run([sys.executable, "-c", "from gpdsl.cli import main; import sys; "
                           "sys.exit(main())", "experiment", str(path), "--summary-only"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 1
    assert done.stderr.startswith(f"{path}: error: creatures[0]: pipe.gp is a FIFO")


@pytest.mark.parametrize("creature, says", [
    ("../creatures/WALKER.GP", "cannot read ../creatures/WALKER.GP: No such file or "
                               "directory; did you mean walker.gp?"),
    ("../creatures", "../creatures is a folder"),
    ("/dev/zero", "/dev/zero is a device"),
    ("/dev/null", "/dev/null is a device"),
    ("bad.gp", "bad.gp:3:1: error: unexpected '}'"),
])
def test_a_creature_file_error_names_the_experiment_file_and_key(
        tmp_path: Path, capsys, creature: str, says: str) -> None:
    (tmp_path / "creatures").mkdir()
    (tmp_path / "creatures" / "walker.gp").write_text(WALKER2, encoding="utf-8")
    (tmp_path / "e").mkdir()
    (tmp_path / "e" / "bad.gp").write_text("creature a {\n    bone b (0.0, 0.0) -> \n}\n")
    path = tmp_path / "e" / "e.toml"
    path.write_text(ONE.format(c=f'"{creature}"'), encoding="utf-8")
    err = _error_of(path, capsys)
    assert err.startswith(f"{path}: ") and "creatures[0]: " in err.splitlines()[0]
    assert says in err


def test_an_empty_out_is_bad_usage(tmp_path: Path, capsys, monkeypatch) -> None:
    path = _write(tmp_path, ONE.format(c='"walker2.gp:walker"'))
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as stop:
        main(["experiment", str(path), "--out", ""])
    assert stop.value.code == 2
    assert "--out needs a folder name" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["grid.toml", "walker2.gp"]


@pytest.mark.parametrize("text", [
    ONE.format(c='"walker2.gp:walker"').replace("[configs.a]", '[configs."x\\n"]'),
    ONE.format(c='"walker2.gp:walker"') .replace("seeds = 1", 'seeds = 1\nname = "x\\n"'),
])
def test_a_name_with_a_final_newline_is_refused(tmp_path: Path, text: str) -> None:
    with pytest.raises(ExperimentError, match="must be letters, digits"):
        load_experiment(_write(tmp_path, text))


def test_every_gpdsl_evolve_flag_is_an_option_or_refused_with_a_reason(tmp_path: Path
                                                                       ) -> None:
    import argparse

    from gpdsl.cli import build_parser

    sub = next(a for a in build_parser()._actions
               if isinstance(a, argparse._SubParsersAction))
    flags = {o[2:] for a in sub.choices["evolve"]._actions for o in a.option_strings
             if o.startswith("--") and o != "--help"}
    for flag in sorted(flags):
        text = ONE.format(c='"walker2.gp:walker"') + f"{flag} = true\n"
        try:
            load_experiment(_write(tmp_path, text))
        except ExperimentError as err:  # a value of the wrong type, or a flag refused
            assert "unknown option" not in str(err), flag
            if "is not an option" in str(err):  # with the reason why, and what to do
                assert len(str(err).split("is not an option", 1)[1]) > 20, flag


@pytest.mark.parametrize("line, option, value", [
    ("allow-copies = true", "no_copies", False),
    ("no-every-spread = true", "every_spread", False),
    ("no-evolve-every = true", "evolve_every", False),
    ("no-distinct-elites = true", "distinct_elites", False),
    ("no-across-components = true", "across_components", False),
    ("no-across-components = false", "across_components", True),
])
def test_evolves_negative_flags_are_options(tmp_path: Path, line: str, option: str,
                                            value: bool) -> None:
    exp = load_experiment(_write(tmp_path, ONE.format(c='"walker2.gp:walker"') + line))
    assert getattr(exp.configs[0].options_for(0), option) is value


def test_seed_controller_and_a_flag_given_twice(tmp_path: Path) -> None:
    exp = load_experiment(_write(tmp_path, ONE.format(c='"walker2.gp:walker"')
                                 + 'seed-controller = "trot"\n'))
    assert exp.configs[0].seed_controllers == ("trot",)
    with pytest.raises(ExperimentError, match="given twice"):
        load_experiment(_write(tmp_path, ONE.format(c='"walker2.gp:walker"')
                               + "allow-copies = true\nno-copies = true\n"))
    with pytest.raises(ExperimentError, match="must be true or false"):
        load_experiment(_write(tmp_path, ONE.format(c='"walker2.gp:walker"')
                               + "no-evolve-every = 1\n"))


def test_a_toml_file_with_a_byte_order_mark_is_read(tmp_path: Path) -> None:
    path = _write(tmp_path, ONE.format(c='"walker2.gp:walker"'))
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    assert [c.name for c in load_experiment(path).configs] == ["a"]


def test_an_experiment_file_that_is_a_fifo_or_a_folder_is_refused(tmp_path: Path,
                                                                  capsys) -> None:
    os.mkfifo(tmp_path / "e.toml")
    done = subprocess.run([sys.executable, "-c", "from gpdsl.cli import main; import sys; "
                           "sys.exit(main())", "experiment", str(tmp_path / "e.toml")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 1 and "not a regular file" in done.stderr
    (tmp_path / "d.toml").mkdir()
    assert "a folder, not an experiment file" in _error_of(tmp_path / "d.toml", capsys)


def test_baselines_are_played_as_long_as_the_runs_beside_them(grid, tmp_path: Path) -> None:
    """Issue 19, item 1: with `seconds = 1.0` runs are evaluated for 1 s, and so is
    the hand-written controller they are compared with; the headers say so."""
    import gpdsl

    folder, summary = grid  # WALKER2's walker lasts 2 s
    md = (folder / "out" / "summary.md").read_text()
    assert "Distances in cm in 2 s (the best" in md and "ten seconds" not in md
    path = _write(tmp_path, "creatures = [\"walker2.gp:walker\"]\nseeds = 1\nthreshold = 1.0\n"
                            "baselines = [\"trot\"]\n[options]\npopulation = 4\n"
                            "generations = 1\n[configs.short]\ngenome = \"tree\"\n"
                            "seconds = 1.0\n[configs.whole]\ngenome = \"tree\"\n",
                  "short.toml")
    exp = load_experiment(path, tmp_path / "out")
    run_grid(exp, workers=1)
    got = summarize(exp, audit=False)
    write_summary(exp, got)
    module = gpdsl.check(gpdsl.load(tmp_path / "walker2.gp"))
    walker, trot = module.creature("walker"), module.find("trot")
    assert [(b["seconds"], b["distance"]) for b in got["baselines"]] == \
        [(s, gpdsl.evaluate(walker, trot, s).fitness) for s in (1.0, 2.0)]
    assert [c["seconds_per_evaluation"] for c in got["results"]] == [1.0, 2.0]
    md = (tmp_path / "out" / "summary.md").read_text()
    assert "Distances in cm in each configuration's evaluation time (1 s, 2 s)" in md
    assert " cm in 1 s, `trot` (tree) " in md and " cm in 2 s." in md
    page = (tmp_path / "out" / "summary.html").read_text()
    assert "evaluation time (1 s, 2 s)" in page and " cm in 1 s" in page
