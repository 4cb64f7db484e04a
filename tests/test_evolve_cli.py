"""`gpdsl evolve` on the command line: output, --quiet, and every kind of bad
input giving a clear error and exit code with nothing written."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from gpdsl.cli import main
from tests.evolve_support import ROOT, WALKER2, write_program

BASE = ["--creature", "walker", "--genome", "tree", "--population", "6",
        "--generations", "2", "--workers", "1"]


@pytest.fixture
def program(tmp_path: Path) -> Path:
    return write_program(tmp_path)


def _evolve(*args: str) -> int:
    try:
        return main(["evolve", *args])
    except SystemExit as err:  # argparse usage errors
        return int(err.code or 0)


def test_evolve_prints_progress_and_the_best(program: Path, tmp_path: Path,
                                             capsys) -> None:
    out = tmp_path / "run"
    assert _evolve(str(program), *BASE, "--out", str(out)) == 0
    captured = capsys.readouterr()
    assert "best: " in captured.out and str(out / "best.gp") in captured.out
    assert f"writing {out}" in captured.err
    assert "gen 1/1" in captured.err and "evals/s" in captured.err
    assert main(["check", str(out / "best.gp")]) == 0
    # What to do next, as commands that work on this very run directory.
    for command in (f"gpdsl play {out}", f"gpdsl report {out}",
                    f"gpdsl diff {out}@0 {out}@1", f"gpdsl evolve --resume {out}"):
        assert command in captured.out
    for line in captured.out.splitlines():
        if line.strip().startswith("gpdsl "):
            args = line.split("#")[0].split()[1:]
            if args[0] == "evolve":
                continue  # extending the run is tested in test_evolve_resume.py
            assert main(args) in (0, 1), line  # diff exits 1 when they differ


def test_quiet_prints_nothing(program: Path, tmp_path: Path, capsys) -> None:
    assert _evolve(str(program), *BASE, "--out", str(tmp_path / "run"), "-q") == 0
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""


def test_default_out_is_numbered_when_taken(program: Path, tmp_path: Path,
                                            monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert _evolve(str(program), *BASE, "-q") == 0
    assert _evolve(str(program), *BASE, "-q") == 0
    assert (tmp_path / "runs" / "walker-tree-seed0" / "best.gp").is_file()
    assert (tmp_path / "runs" / "walker-tree-seed0-2" / "best.gp").is_file()


def test_options_are_recorded_with_their_defaults(program: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert _evolve(str(program), *BASE, "--out", str(out), "-q", "--p-mut", "0.2",
                   "--every", "0.1", "--seconds", "1.5") == 0
    options = json.loads((out / "run.json").read_text())["options"]
    assert options["p_mut"] == 0.2 and options["every"] == 0.1 and options["seconds"] == 1.5
    assert options["tournament"] == 5 and options["elitism"] == 2


def test_default_elitism_fits_a_tiny_population(program: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert _evolve(str(program), "--creature", "walker", "--genome", "sequence",
                   "--population", "2", "--generations", "2", "--workers", "1",
                   "--out", str(out), "-q") == 0
    options = json.loads((out / "run.json").read_text())["options"]
    assert options["population"] == 2 and options["elitism"] == 1


MISTAKES = [
    (["--creature", "nobody"], 1, "no creature 'nobody'"),
    (["--creature", "trot"], 1, "no creature 'trot'"),
    (["--seed-controller", "nobody"], 1, "no controller 'nobody'"),
    (["--seed-controller", "walker"], 1, "'walker' is a creature"),
    (["--seed-controller", "wriggle"], 1, "written for creature 'worm', not 'walker'"),
    (["--seed-controller", "march"], 1, "is a sequence of commands, but --genome tree"),
    (["--genome", "sequence", "--seed-controller", "trot"], 1,
     "is a controller of expression trees, but --genome sequence"),
    (["--population", "1"], 2, "--population: must be at least 2 (selection needs two"),
    (["--population", "many"], 2, "not an integer"),
    (["--generations", "0"], 2, "--generations: must be at least 1"),
    (["--elitism", "6"], 2, "--elitism (6) must be smaller than --population (6)"),
    (["--p-mut", "2"], 2, "must be a probability"),
    (["--crossover-rate", "-0.1"], 2, "must be a probability"),
    (["--seconds", "0"], 2, "--seconds: must be above 0 and at most 3600"),
    (["--seconds", "nan"], 2, "--seconds: must be above 0"),
    (["--init-max-depth", "20"], 2, "--init-max-depth (20) exceeds --max-depth (17)"),
    (["--init-length", "2000"], 2, "--init-length (2000) exceeds --max-length"),
    (["--executor", "threads"], 2, "unknown executor 'threads'"),
    (["--executor", "dask://127.0.0.1:1"], 2, "--workers sizes the process pool"),
    (["--genome", "forest"], 2, "invalid choice"),
    (["--seed-controller=trot" for _ in range(7)], 2,
     "7 seed controllers do not fit in a population of 6"),
]


@pytest.mark.parametrize(("extra", "code", "message"), MISTAKES)
def test_mistakes_are_clear_errors_and_write_nothing(program: Path, tmp_path: Path,
                                                    capsys, extra: list[str], code: int,
                                                    message: str) -> None:
    out = tmp_path / "run"
    assert _evolve(str(program), *BASE, "--out", str(out), *extra) == code
    err = capsys.readouterr().err
    assert message in err, err
    assert "Traceback" not in err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == [program.name]


def test_program_errors_are_located(tmp_path: Path, capsys) -> None:
    program = write_program(tmp_path, WALKER2.replace("angle(fl_hip) < -90.0 then 2.0",
                                                      "angle(back) < -90.0 then 2.0", 1))
    assert _evolve(str(program), *BASE, "--out", str(tmp_path / "run")) == 1
    err = capsys.readouterr().err
    assert f"{program}:" in err and "error:" in err and "back" in err
    assert not (tmp_path / "run").exists()
    assert _evolve(str(tmp_path / "missing.gp"), *BASE, "--out", str(tmp_path / "r")) == 1
    assert "cannot read file" in capsys.readouterr().err


def test_out_must_be_new_empty_or_resumed(program: Path, tmp_path: Path, capsys) -> None:
    taken = tmp_path / "taken"
    taken.mkdir()
    (taken / "notes.txt").write_text("mine")
    assert _evolve(str(program), *BASE, "--out", str(taken)) == 1
    assert "exists and is not a gpdsl run" in capsys.readouterr().err
    assert sorted(p.name for p in taken.iterdir()) == ["notes.txt"]
    a_file = tmp_path / "file"
    a_file.write_text("x")
    assert _evolve(str(program), *BASE, "--out", str(a_file)) == 1
    assert a_file.read_text() == "x"
    empty = tmp_path / "empty"
    empty.mkdir()
    assert _evolve(str(program), *BASE, "--out", str(empty), "-q") == 0
    assert (empty / "best.gp").is_file()
    before = sorted(str(p) for p in empty.rglob("*"))
    assert _evolve(str(program), *BASE, "--out", str(empty)) == 1
    assert "already holds a gpdsl run; continue it with --resume" in capsys.readouterr().err
    assert sorted(str(p) for p in empty.rglob("*")) == before


def test_resume_mistakes(program: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    assert _evolve(str(program), *BASE, "--out", str(out), "-q") == 0
    capsys.readouterr()
    assert _evolve("--resume", str(tmp_path / "nowhere")) == 1
    assert "not a gpdsl run directory" in capsys.readouterr().err
    assert _evolve("--resume", str(out), "--population", "7") == 2
    assert "--population 7 differs from the run's 6" in capsys.readouterr().err
    assert _evolve("--resume", str(out), "--creature", "worm") == 2
    assert _evolve("--resume", str(out), "--out", str(tmp_path / "x")) == 2
    other = write_program(tmp_path, WALKER2 + "\n# changed\n", "other.gp")
    assert _evolve(str(other), "--resume", str(out)) == 1
    assert "differs from the program the run was started with" in capsys.readouterr().err
    (out / "checkpoint.json").write_text('{"format": "gpdsl-checkpoint/1", "generation": NaN}')
    assert _evolve("--resume", str(out)) == 1
    err = capsys.readouterr().err
    assert "checkpoint.json" in err and "Traceback" not in err
    (out / "run.json").write_text("[]")
    assert _evolve("--resume", str(out)) == 1
    assert "run.json: error: not a gpdsl-run/1" in capsys.readouterr().err
    assert _evolve() == 2
    assert "FILE required (or --resume DIR)" in capsys.readouterr().err


def test_resume_with_the_same_program_and_options_is_accepted(program: Path,
                                                              tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert _evolve(str(program), *BASE, "--out", str(out), "-q") == 0
    assert _evolve(str(program), "--resume", str(out), *BASE, "-q") == 0
    assert _evolve("--resume", str(out), "--generations", "3", "-q") == 0
    assert len((out / "generations.jsonl").read_text().splitlines()) == 3


def test_subprocess_exit_codes_and_no_traceback(program: Path, tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONPATH": ROOT}
    proc = subprocess.run([sys.executable, "-m", "gpdsl.cli", "evolve", str(program),
                           *BASE, "--seed-controller", "wriggle", "--out",
                           str(tmp_path / "r")], capture_output=True, text=True, env=env)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    assert "wriggle" in proc.stderr and not (tmp_path / "r").exists()
