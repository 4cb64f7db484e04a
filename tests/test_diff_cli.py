"""`gpdsl diff` on real run directories, through the installed console script:
what a user running ``gpdsl diff RUN@0 RUN@2`` sees (issue 10, item 6)."""

from __future__ import annotations

import json
import os
import pty
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from gpdsl.syntax.printer import WIDTH
from tests.evolve_support import CREATURES

GPDSL = shutil.which("gpdsl") or str(Path(sys.executable).parent / "gpdsl")
SCRIPT_LINE = re.compile(r"^\s*(update|move|delete|insert|replace) \(")


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with walker.gp, a tree run ``run`` and a sequence run ``seqrun``
    (8 individuals, 3 generations: about a second each)."""
    folder = tmp_path_factory.mktemp("diffruns")
    shutil.copy(os.path.join(CREATURES, "walker.gp"), folder / "walker.gp")
    for out, genome in (("run", "tree"), ("seqrun", "sequence")):
        proc = subprocess.run(
            [GPDSL, "evolve", "walker.gp", "--creature", "walker", "--genome", genome,
             "--population", "8", "--generations", "3", "--seed", "1", "--workers", "1",
             "-q", "--out", out], cwd=folder, capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
    return folder


def diff(folder: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("NO_COLOR", "FORCE_COLOR")}
    return subprocess.run([GPDSL, "diff", *args], cwd=folder, capture_output=True, text=True,
                          timeout=120, env=env)


def on_a_terminal(folder: Path, *args: str) -> tuple[int, str]:
    """Exit code and output of ``gpdsl diff`` with stdout a pseudo-terminal."""
    master, slave = pty.openpty()
    env = {k: v for k, v in os.environ.items() if k not in ("NO_COLOR", "FORCE_COLOR")}
    proc = subprocess.Popen([GPDSL, "diff", *args], cwd=folder, stdout=slave,
                            stderr=subprocess.PIPE, env=env)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # EIO: the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    code = proc.wait(timeout=120)
    return code, b"".join(chunks).decode().replace("\r\n", "\n")


def test_a_diff_shows_each_changed_component_once_within_the_width(runs: Path) -> None:
    proc = diff(runs, "run@0", "run@2")
    assert proc.returncode == 1, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("--- run@0 (g0000i") and lines[1].startswith("+++ run@2 (g0002i")
    assert lines[2] == "comparing tree controllers for walker, both simplified"
    assert max(map(len, lines)) <= WIDTH, max(lines, key=len)
    assert not [ln for ln in lines if SCRIPT_LINE.match(ln)]  # no edit script by default
    assert any("[-" in ln or "{+" in ln for ln in lines) and "\x1b[" not in proc.stdout
    # Every changed component once, each as its `name =` line of `gpdsl fmt`.
    names = [m.group(1) for ln in lines if (m := re.match(r"    (\w+) =", ln))]
    assert names and len(names) == len(set(names))


def test_the_edit_script_only_on_request(runs: Path) -> None:
    proc = diff(runs, "--script", "run@0", "run@2")
    assert proc.returncode == 1
    assert [ln for ln in proc.stdout.splitlines() if SCRIPT_LINE.match(ln)]
    assert "[-" not in proc.stdout and "{+" not in proc.stdout


def test_a_runs_best_is_the_same_as_the_individual_it_was(runs: Path) -> None:
    best = json.loads((runs / "run" / "checkpoint.json").read_text())["best"]
    last = json.loads((runs / "run" / "generations.jsonl").read_text().splitlines()[-1])
    # best.gp is stored simplified, the population as bred: like is compared with
    # like, so the individual and its last generation's best (its elite copy)
    # are the run's best.
    for spec in (f"run@{best['generation']}:{best['name']}", f"run@{last['generation']}"):
        proc = diff(runs, spec, "run")
        assert (proc.returncode, proc.stdout, proc.stderr) == (0, "", ""), spec
        proc = diff(runs, "--stat", spec, "run")
        assert (proc.returncode, proc.stdout) == (0, "")
    code, out = on_a_terminal(runs, f"run@{last['generation']}", "run")
    assert code == 0
    assert out.startswith("identical (tree controllers for walker, both simplified")
    # As written they differ when the bred tree has introns (it has, with seed 1).
    proc = diff(runs, "--as-written", "--stat", f"run@{last['generation']}", "run")
    assert proc.returncode in (0, 1)
    if proc.returncode:
        assert "comparing tree controllers for walker, as written" in proc.stdout


def test_identical_on_a_terminal_and_silent_in_a_pipe(runs: Path) -> None:
    assert diff(runs, "run@1", "run@1").stdout == ""
    code, out = on_a_terminal(runs, "run@1", "run@1")
    assert (code, out) == (0, "identical (tree controllers for walker, both simplified)\n")


def test_comparing_a_sequence_with_a_tree_names_both_specs(runs: Path) -> None:
    proc = diff(runs, "seqrun@0", "run@0")
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == ("run@0: error: cannot compare seqrun@0 (a sequence) with run@0 "
                           "(a tree controller)\n")


def test_sequences_of_a_run_are_aligned_by_command(runs: Path) -> None:
    proc = diff(runs, "seqrun@0", "seqrun@2")
    lines = proc.stdout.splitlines()
    if proc.returncode == 0:  # the best of generation 0 survived unchanged
        assert lines == []
        return
    assert proc.returncode == 1
    assert lines[2] == "comparing sequences for walker, op-code by op-code"
    assert max(map(len, lines)) <= WIDTH
    assert all(ln.startswith("    ") for ln in lines[3:])
