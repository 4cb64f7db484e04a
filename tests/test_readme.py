"""The README says what the tool does: its demo commands run as written and give
the numbers it quotes, its options table is `gpdsl evolve --help`'s, and its
experiment file is the one `gpdsl experiment --help` shows."""

from __future__ import annotations

import argparse
import json
import re
import shlex
import shutil
from pathlib import Path

import pytest

from gpdsl.cli import build_parser, main
from gpdsl.experiment.spec import EXAMPLE
from gpdsl.syntax.parser import load
from gpdsl.types import check

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text(encoding="utf-8")


def _section(title: str) -> str:
    start = README.index(f"## {title}\n")
    end = README.find("\n## ", start + 1)
    return README[start:end if end >= 0 else None]


def _blocks(text: str, lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", text, flags=re.S)


def _subparser(name: str) -> argparse.ArgumentParser:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[name]


def _flags(parser: argparse.ArgumentParser) -> set[str]:
    return {s for a in parser._actions for s in a.option_strings
            if s.startswith("--") and s != "--help"}


def _demo_commands() -> list[list[str]]:
    """The gpdsl commands of the set-up section, in order, without the install."""
    commands = []
    for block in _blocks(_section("Set up and run"), "sh"):
        for line in block.splitlines():
            for part in line.split("#")[0].split("&&"):
                words = shlex.split(part)
                if words and words[0] == "gpdsl":
                    commands.append(words[1:])
    return commands


def _fitness(rundir: Path) -> float:
    head = (rundir / "best.gp").read_text(encoding="utf-8")
    return float(re.search(r"# fitness: (\S+)", head).group(1))


def _quoted(genome: str) -> list[float]:
    """The distances the README's expectations table quotes for seeds 0, 1, 2."""
    row = next(line for line in _section("Set up and run").splitlines()
               if line.startswith(f"| `--genome {genome}` |"))
    return [float(x.replace(",", "")) for x in row.split("|")[4].split(", ")]


@pytest.fixture(scope="module")
def demo_folder(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("readme")
    shutil.copytree(ROOT / "creatures", folder / "creatures")
    return folder


def test_the_demo_walks_from_the_defaults_for_seeds_0_1_2(demo_folder: Path,
                                                          monkeypatch, capsys) -> None:
    monkeypatch.chdir(demo_folder)
    evolve, play = _demo_commands()[:2]
    assert evolve[0] == "evolve" and play[0] == "play"
    # The demo uses the defaults: nothing but the creature, genome and seed.
    assert [w for w in evolve if w.startswith("--")] == ["--creature", "--genome", "--seed"]
    genome = evolve[evolve.index("--genome") + 1]
    for seed, quoted in zip((0, 1, 2), _quoted(genome)):
        argv = evolve[:evolve.index("--seed") + 1] + [str(seed)]
        assert main(argv) == 0
        distance = _fitness(demo_folder / "runs" / f"walker-{genome}-seed{seed}")
        assert distance >= 100.0
        assert distance == pytest.approx(quoted, abs=0.05)
    capsys.readouterr()
    assert main(play) == 0
    assert "wrote walker.gif" in capsys.readouterr().out
    assert (demo_folder / "walker.html").is_file() and (demo_folder / "walker.gif").is_file()


def test_the_other_genome_gives_what_the_readme_quotes(demo_folder: Path,
                                                       monkeypatch) -> None:
    monkeypatch.chdir(demo_folder)
    evolve = _demo_commands()[0]
    genome = evolve[evolve.index("--genome") + 1]
    other = "tree" if genome == "sequence" else "sequence"
    for seed, quoted in zip((0, 1, 2), _quoted(other)):
        argv = [w if w != genome else other for w in evolve[:-1]] + [str(seed)]
        assert main(argv + ["-q"]) == 0
        distance = _fitness(demo_folder / "runs" / f"walker-{other}-seed{seed}")
        assert distance == pytest.approx(quoted, abs=0.05)


def test_the_seed_controller_example_runs_as_quoted(demo_folder: Path, monkeypatch) -> None:
    monkeypatch.chdir(demo_folder)
    commands = _demo_commands()
    seeded = next(c for c in commands if "--seed-controller" in c)
    assert main(seeded + ["--out", "seeded", "-q"]) == 0
    text = _section("Set up and run")
    start, found = (float(x) for x in re.search(
        r"trot \((\d+\.\d) cm\), seed 0 ends with a\s+variant that walks (\d+\.\d) cm",
        text).groups())
    first = json.loads((demo_folder / "seeded" / "generations.jsonl").read_text()
                       .splitlines()[0])
    assert round(first["best"], 1) == start  # generation 0's best is the trot itself
    assert _fitness(demo_folder / "seeded") == pytest.approx(found, abs=0.05)
    check(load(str(demo_folder / "seeded" / "best.gp")))


def test_every_evolve_option_is_in_the_readme_table_and_back() -> None:
    table = _section("Evolution")
    rows = [line for line in table.splitlines() if line.startswith("| `-")]
    documented = {f for row in rows for f in re.findall(r"`(--[a-z-]+)", row.split("|")[1])}
    assert documented == _flags(_subparser("evolve"))


def test_every_experiment_option_is_in_the_readme() -> None:
    text = _section("Experiments") + _section("Command line")
    missing = {f for f in _flags(_subparser("experiment")) if f not in text}
    assert missing == set()


def test_the_readme_experiment_file_is_the_help_example() -> None:
    assert _blocks(_section("Experiments"), "toml") == [EXAMPLE]


def test_every_subcommand_is_in_the_command_line_section() -> None:
    listed = set(re.findall(r"^gpdsl (\w+)", _section("Command line"), flags=re.M))
    sub = next(a for a in build_parser()._actions
               if isinstance(a, argparse._SubParsersAction))
    assert listed == set(sub.choices)
