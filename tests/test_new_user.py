"""A new user's path through the CLI (issue 10): every test runs the installed
``gpdsl`` console script in a fresh temporary folder, as a user would.

One SPEC everywhere, defaults for what has one choice, the directory a run
really wrote, what to do next, checkable population files, Ctrl-C said once.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

from tests.evolve_support import WALKER2

#: A quick run: small population, two-second evaluations (WALKER2's duration).
QUICK = ["--population", "6", "--generations", "2", "--workers", "1"]


def gpdsl(cwd: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("FORCE_COLOR",)}
    env["NO_COLOR"] = "1"
    proc = subprocess.run(["gpdsl", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=env)
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """A user's folder with the walker alone in walker.gp (one creature)."""
    text = WALKER2.partition("\ncreature worm {")[0]
    (tmp_path / "walker.gp").write_text(text)
    (tmp_path / "two.gp").write_text(WALKER2)  # walker and worm
    return tmp_path


def test_creature_and_genome_default_to_the_only_choice(folder: Path) -> None:
    proc = gpdsl(folder, "evolve", "walker.gp", *QUICK)
    assert proc.returncode == 0, proc.stderr
    run = json.loads((folder / "runs/walker-tree-seed0/run.json").read_text())
    assert run["creature"] == "walker" and run["genome"] == "tree"
    assert "writing runs/walker-tree-seed0" in proc.stderr
    # With two creatures there is no default, and the error says what to do.
    proc = gpdsl(folder, "evolve", "two.gp", *QUICK)
    assert proc.returncode == 1
    assert "2 creatures to choose from ('walker', 'worm'); name one with --creature" \
        in proc.stderr


def test_a_second_run_says_which_directory_it_wrote(folder: Path) -> None:
    assert gpdsl(folder, "evolve", "walker.gp", *QUICK, "-q").returncode == 0
    proc = gpdsl(folder, "evolve", "walker.gp", *QUICK)
    assert proc.returncode == 0
    assert ("writing runs/walker-tree-seed0-2 (runs/walker-tree-seed0 holds an earlier "
            "run)") in proc.stderr
    assert "runs/walker-tree-seed0-2/best.gp" in proc.stdout


def test_seed_controller_takes_one_spec_each_in_any_order(folder: Path) -> None:
    # The FILE after a --seed-controller is the FILE, not a second seed.
    proc = gpdsl(folder, "evolve", "--creature", "walker", "--genome", "tree",
                 "--seed-controller", "trot", "walker.gp", *QUICK, "--out", "a", "-q")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((folder / "a/run.json").read_text())["seed_controllers"] == ["trot"]
    # Any SPEC: another run's best, and FILE:NAME of the program itself (a name).
    proc = gpdsl(folder, "evolve", "walker.gp", "--seed-controller", "a",
                 "--seed-controller", "walker.gp:trot", *QUICK, "--out", "b", "-q")
    assert proc.returncode == 0, proc.stderr
    run = json.loads((folder / "b/run.json").read_text())
    assert run["seed_controllers"] == ["best", "trot"]
    # The foreign seed is kept in the run directory, which checks on its own ...
    assert gpdsl(folder, "check", "b/seeds.gp").returncode == 0
    lineage = (folder / "b/lineage/gen-0000.jsonl").read_text().splitlines()
    assert [json.loads(x).get("seed_controller") for x in lineage[:2]] == ["best", "trot"]
    # ... so a resume needs nothing outside it, and ends as a longer run would.
    assert gpdsl(folder, "evolve", "--resume", "b", "--generations", "3", "-q").returncode == 0
    assert gpdsl(folder, "evolve", "walker.gp", "--seed-controller", "a",
                 "--seed-controller", "trot", *QUICK[:2], "--generations", "3",
                 "--workers", "1", "--out", "c", "-q").returncode == 0
    for name in ("population/gen-0002.gp", "best.gp", "generations.jsonl"):
        assert (folder / "b" / name).read_text() == (folder / "c" / name).read_text(), name


def test_a_seed_for_another_creature_is_refused(folder: Path) -> None:
    proc = gpdsl(folder, "evolve", "two.gp", "--creature", "walker",
                 "--seed-controller", "two.gp:wriggle", *QUICK, "--out", "x")
    assert proc.returncode == 1
    assert "written for creature 'worm', not 'walker'" in proc.stderr
    assert not (folder / "x").exists()


def test_population_files_pass_check_on_their_own(folder: Path) -> None:
    assert gpdsl(folder, "evolve", "walker.gp", *QUICK, "--out", "r", "-q").returncode == 0
    for path in sorted((folder / "r").rglob("*.gp")):
        proc = gpdsl(folder, "check", str(path))
        assert proc.returncode == 0, (path, proc.stderr)
        assert proc.stdout == "1 file(s) ok\n"


def test_evolve_prints_the_next_commands_and_they_work(folder: Path) -> None:
    proc = gpdsl(folder, "evolve", "walker.gp", *QUICK, "--out", "r")
    assert proc.returncode == 0
    commands = [line.split("#")[0].split()[1:] for line in proc.stdout.splitlines()
                if line.startswith("  gpdsl ")]
    assert [c[0] for c in commands] == ["play", "report", "diff", "evolve"]
    for command in commands:
        if command[0] != "evolve":
            assert gpdsl(folder, *command).returncode in (0, 1), command  # diff: 1
    # play wrote beside the run directory, where the hint said; report inside it.
    assert (folder / "r-best.html").is_file() and (folder / "r-best.gif").is_file()
    assert (folder / "r/report.html").is_file()
    assert not list(folder.glob("walker-*.html"))


def test_run_takes_every_spec(folder: Path) -> None:
    assert gpdsl(folder, "evolve", "walker.gp", *QUICK, "--out", "r", "-q").returncode == 0
    first = json.loads((folder / "r/lineage/gen-0000.jsonl").read_text().splitlines()[0])
    (folder / "trot.gp").write_text(
        WALKER2.partition("\ncreature worm {")[0].partition("\nsequence march")[0])
    for spec in ("r", "r@1", f"r@0:{first['name']}", "walker.gp:trot", "trot.gp",
                 "r/best.gp"):
        proc = gpdsl(folder, "run", spec)
        assert proc.returncode == 0, (spec, proc.stderr)
        assert re.search(r"^distance: -?[\d,]+\.\d cm in 2 s$", proc.stdout, re.M), proc.stdout
    proc = gpdsl(folder, "run", f"r@0:{first['name']}", "--json")
    assert json.loads(proc.stdout)["fitness"] == first["fitness"]  # the recorded score


def test_a_creature_that_stands_still_reads_zero_not_minus_tiny(folder: Path) -> None:
    text = WALKER2.partition("\ncreature worm {")[0].partition("\ncontroller trot")[0]
    (folder / "still.gp").write_text(text + "\nsequence still for walker { nop }\n")
    proc = gpdsl(folder, "run", "still.gp")
    assert proc.returncode == 0, proc.stderr
    assert "distance: 0.0 cm in 2 s" in proc.stdout and "e-" not in proc.stdout
    raw = json.loads(gpdsl(folder, "run", "still.gp", "--json").stdout)
    assert abs(raw["distance"]) < 0.05  # --json keeps every digit


@pytest.mark.parametrize(("args", "message"), [
    (["--population", "1"], "--population: must be at least 2 (selection needs two"),
    (["--population", "6", "--elitism", "6"], "--elitism (6) must be smaller than "
                                               "--population (6)"),
])
def test_populations_that_cannot_evolve_are_refused(folder: Path, args: list[str],
                                                    message: str) -> None:
    proc = gpdsl(folder, "evolve", "walker.gp", *args, "--out", "x")
    assert proc.returncode == 2 and message in proc.stderr
    assert not (folder / "x").exists()


def test_a_lowered_elitism_is_said(folder: Path) -> None:
    proc = gpdsl(folder, "evolve", "walker.gp", "--population", "2", "--generations", "1",
                 "--workers", "1", "--out", "x")
    assert proc.returncode == 0
    assert "note: --elitism 1 for a population of 2" in proc.stderr


def test_ctrl_c_says_interrupted_once(folder: Path) -> None:
    env = {**os.environ, "NO_COLOR": "1"}
    proc = subprocess.Popen(["gpdsl", "evolve", "walker.gp", "--population", "400",
                             "--workers", "1", "--out", "r"], cwd=folder, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not (folder / "r/run.json").exists():
        assert time.monotonic() < deadline and proc.poll() is None
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert err.count("interrupted") == 1, err
    assert "interrupted; continue with: gpdsl evolve --resume r" in err
    assert "Traceback" not in err


def test_the_console_script_is_installed() -> None:
    assert shutil.which("gpdsl"), "the tests run the installed console script"


def test_report_takes_every_spec(folder: Path) -> None:
    assert gpdsl(folder, "evolve", "walker.gp", *QUICK, "--out", "r", "-q").returncode == 0
    best = json.loads((folder / "r/generations.jsonl").read_text().splitlines()[1])
    cases = {
        "r": ("r/report.html", "The best program, played"),
        "r@1": (f"r-gen1-{best['best_name']}-report.html", "What changed since generation 0"),
        "walker.gp:trot": ("walker-trot-report.html", "not from a run"),
    }
    for spec, (path, heading) in cases.items():
        proc = gpdsl(folder, "report", spec)
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout == f"wrote {path}\n"
        page = (folder / path).read_text()
        assert heading in page and "<canvas" in page, spec
    # A name that is not there is refused before anything is written.
    proc = gpdsl(folder, "report", "r@1:nobody")
    assert proc.returncode == 1 and "no individual 'nobody' in generation 1" in proc.stderr
    assert not list(folder.glob("r-gen1-nobody*"))


def test_gpdsl_alone_lists_the_commands(tmp_path: Path) -> None:
    proc = gpdsl(tmp_path)
    assert proc.returncode == 2
    for command in ("check", "fmt", "run", "play", "diff", "report", "evolve", "experiment"):
        assert command in proc.stderr
