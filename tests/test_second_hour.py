"""A new user's second hour (issue 19): the Python API's and the SPECs' errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import gpdsl
from gpdsl.evolution import rundir as R
from tests.evolve_support import SMALL, WALKER2, write_program
from tests.world_support import example


@pytest.mark.parametrize(("args", "message"), [
    (("walker", None), r"controller must be a gpdsl Controller or Sequence \(module.find"
                       r"\(NAME\)\), not None \(is the name misspelt"),
    ((None, "trot"), r"creature must be a gpdsl Creature \(module.creature\(NAME\)\), "
                     r"not None"),
    (("walker", "'trot'"), r"not the string 'trot' \(look it up first: "
                           r"module.find\('trot'\)\)"),
    (("module", "trot"), r"creature must be a gpdsl Creature .*not a Module"),
])
def test_evaluate_says_what_it_was_given_instead_of_crashing(args, message) -> None:
    m = example("walker")
    pick = {"walker": m.creature("walker"), "trot": m.find("trot"), None: None,
            "'trot'": "trot", "module": m}
    with pytest.raises(TypeError, match=message):
        gpdsl.evaluate(pick[args[0]], pick[args[1]])


def test_evolve_takes_the_files_only_creature_as_the_cli_does(tmp_path: Path) -> None:
    one = write_program(tmp_path, WALKER2.split("\ncreature worm {")[0], "one.gp")
    result = gpdsl.evolve(one, out=tmp_path / "r", workers=1, **SMALL)
    assert R.read_run(result.rundir)["creature"] == "walker"
    two = write_program(tmp_path)  # walker and worm
    with pytest.raises(gpdsl.DslError, match=r"2 creatures to choose from \('walker', "
                                             r"'worm'\); name one: evolve\(FILE, 'NAME'\)"):
        gpdsl.evolve(two, out=tmp_path / "s", workers=1, **SMALL)
    assert not (tmp_path / "s").exists()


def test_a_spec_naming_a_damaged_run_is_refused_not_replayed(tmp_path: Path) -> None:
    program = write_program(tmp_path, WALKER2.split("\ncreature worm {")[0], "one.gp")
    rundir = tmp_path / "r"
    gpdsl.evolve(program, "walker", out=rundir, workers=1, **SMALL)
    population = R.population_path(rundir, 3)
    population.write_text(population.read_text().replace("controller ", "controller  ", 1))
    for command in (["run", f"{rundir}@3"], ["run", str(rundir)], ["play", f"{rundir}@3",
                                                                    "--out", "x.gif"]):
        done = subprocess.run([sys.executable, "-m", "gpdsl", *command], capture_output=True,
                              text=True, cwd=tmp_path)
        assert done.returncode == 1, (command, done.stdout)
        assert "the run is damaged" in done.stderr and "gen-0003.gp" in done.stderr
        assert "--repair" in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "x.gif").exists()


def test_a_sequence_runs_run_json_records_only_what_a_sequence_run_reads(
        tmp_path: Path, capsys) -> None:
    """Issue 19, item 12: no tree depths, sizes or cut options in a sequence run's
    run.json; an old run.json that has them all still resumes; a tree option
    given to a sequence run is noted, and refused with --resume."""
    import json

    from gpdsl.cli import main
    from gpdsl.evolution.options import UNUSED, Options

    program = write_program(tmp_path, WALKER2.split("\ncreature worm {")[0], "one.gp")
    rundir = tmp_path / "seq"
    argv = ["evolve", str(program), "--genome", "sequence", "--population", "8",
            "--generations", "2", "--seconds", "1", "--workers", "1", "--out", str(rundir)]
    assert main([*argv, "--init-max-depth", "5", "--p-mut", "0.2"]) == 0
    err = capsys.readouterr().err
    assert ("note: --p-mut, --init-max-depth do not apply to a sequence run and are not "
            "recorded in its run.json") in err
    options = json.loads((rundir / "run.json").read_text())["options"]
    assert set(options) == set(Options().to_json()) - UNUSED["sequence"]
    assert "init_max_depth" not in options and options["max_length"] == 1000

    with pytest.raises(SystemExit) as exit_:
        main(["evolve", "--resume", str(rundir), "--generations", "3", "--p-mut", "0.2"])
    assert exit_.value.code == 2
    assert "--p-mut does not apply to a sequence run" in capsys.readouterr().err
    assert main(["evolve", "--resume", str(rundir), "--generations", "3", "-q"]) == 0
    extended = json.loads((rundir / "run.json").read_text())["options"]
    assert extended == {**options, "generations": 3}

    # The same run with the run.json gpdsl 0.1 wrote (every option) resumes to
    # the same populations, and keeps its keys when extended.
    old = tmp_path / "old"
    assert main([*argv[:-1], str(old), "-q"]) == 0
    run = json.loads((old / "run.json").read_text())
    run["options"] = Options.from_json(run["options"], "sequence").to_json()
    assert set(run["options"]) > set(options)
    (old / "run.json").write_text(R.dumps(run) + "\n")
    (old / "checkpoint.json").unlink()  # the checkpoint vouched for the other bytes
    assert main(["evolve", "--resume", str(old), "--generations", "3", "-q"]) == 0
    again = json.loads((old / "run.json").read_text())["options"]
    assert set(again) == set(run["options"]) and again["generations"] == 3
    assert R.population_path(old, 2).read_bytes() == R.population_path(rundir, 2).read_bytes()
