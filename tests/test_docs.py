"""The README and the documentation site say what the tool does: the README's
demo commands run as written and give the numbers it quotes, every command's
options table is that command's ``--help``, every ``gp`` program checks, every
``gpdsl ...`` command of a shell block parses and the cheap ones run, every
Python block runs, the experiment file is the one ``gpdsl experiment --help``
shows, and the site builds with warnings as errors. The tutorial's commands
run in order in ``tests/test_tutorial.py``."""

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
from tests.docs_support import PAGES, README, ROOT, all_blocks, gpdsl_commands, section
from tests.docs_support import blocks as _blocks
from tests.test_lint import INCHWORM

#: The tutorial's commands depend on each other and on its files; its own test
#: runs them in order.
TUTORIAL = "docs/tutorial.md"


def _setup() -> str:
    """The README's set-up section (the site's home page has one of its own)."""
    return section("Set up and run", "README.md")


def _subparser(name: str) -> argparse.ArgumentParser:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices[name]


def _flags(parser: argparse.ArgumentParser) -> set[str]:
    return {s for a in parser._actions for s in a.option_strings
            if s.startswith("--") and s != "--help"}


def _demo_commands() -> list[list[str]]:
    """The gpdsl commands of the set-up section, in order, without the install."""
    return gpdsl_commands(_setup())


def _fitness(rundir: Path) -> float:
    head = (rundir / "best.gp").read_text(encoding="utf-8")
    return float(re.search(r"# fitness: (\S+)", head).group(1))


def _quoted(genome: str) -> list[float]:
    """The distances the README's expectations table quotes for seeds 0, 1, 2."""
    row = next(line for line in _setup().splitlines()
               if line.startswith(f"| `--genome {genome}` |"))
    return [float(x.replace(",", "")) for x in row.split("|")[4].split(", ")]


@pytest.fixture(scope="module")
def demo_folder(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("readme")
    shutil.copytree(ROOT / "creatures", folder / "creatures")
    return folder


@pytest.mark.slow
def test_the_demo_walks_from_the_defaults_for_seeds_0_1_2(demo_folder: Path,
                                                          monkeypatch, capsys) -> None:
    monkeypatch.chdir(demo_folder)
    evolve, play = _demo_commands()[:2]
    assert evolve[0] == "evolve" and play[0] == "play"
    # The demo uses the defaults: nothing but the genome and the seed.
    assert [w for w in evolve if w.startswith("--")] == ["--genome", "--seed"]
    genome = evolve[evolve.index("--genome") + 1]
    for seed, quoted in zip((0, 1, 2), _quoted(genome)):
        argv = evolve[:evolve.index("--seed") + 1] + [str(seed)]
        assert main(argv) == 0
        distance = _fitness(demo_folder / "runs" / f"walker-{genome}-seed{seed}")
        assert distance >= 100.0
        assert distance == pytest.approx(quoted, abs=0.05)
    capsys.readouterr()
    assert main(play) == 0
    out = capsys.readouterr().out
    # Beside the run directory, as the README's comment says, not in the folder.
    written = re.search(r"# writes (\S+)\.html and \.gif", _setup()).group(1)
    assert f"wrote {written}.gif" in out and f"wrote {written}.html" in out
    assert (demo_folder / f"{written}.html").is_file()
    assert not list(demo_folder.glob("*.gif"))


@pytest.mark.slow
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


@pytest.mark.slow
def test_the_seed_controller_example_runs_as_quoted(demo_folder: Path, monkeypatch) -> None:
    monkeypatch.chdir(demo_folder)
    commands = _demo_commands()
    seeded = next(c for c in commands if "--seed-controller" in c)
    assert main(seeded + ["--out", "seeded", "-q"]) == 0
    text = _setup()
    start, found = (float(x) for x in re.search(
        r"trot \((\d+\.\d) cm\), seed 0 ends with a\s+variant that walks (\d+\.\d) cm",
        text).groups())
    first = json.loads((demo_folder / "seeded" / "generations.jsonl").read_text()
                       .splitlines()[0])
    assert round(first["best"], 1) == start  # generation 0's best is the trot itself
    assert _fitness(demo_folder / "seeded") == pytest.approx(found, abs=0.05)
    check(load(str(demo_folder / "seeded" / "best.gp")))


def _table_after(heading: str) -> list[str]:
    """The option rows of the table under the heading ``heading`` of any page."""
    (text,) = [t for t in PAGES.values() if heading + "\n" in t]
    start = text.index(heading + "\n")
    end = text.find("\n#", start + 1)
    rows = text[start:end if end >= 0 else None].splitlines()
    return [r for r in rows if r.startswith("| `-")]


def _subcommands() -> dict[str, argparse.ArgumentParser]:
    sub = next(a for a in build_parser()._actions
               if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


@pytest.mark.parametrize("name", sorted(_subcommands()))
def test_every_option_of_every_command_is_in_its_readme_table_and_back(name: str) -> None:
    headings = [h for text in PAGES.values()
                for h in re.findall(rf"^#+ `gpdsl {name}\b[^`]*`$", text, flags=re.M)]
    assert len(headings) == 1, f"the docs need one '## `gpdsl {name} ...`' table"
    rows = _table_after(headings[0])
    # Flags are spelled in the first column, both forms of a switch included.
    documented = {f for row in rows for f in re.findall(r"`(--[a-z-]+)", row.split("|")[1])}
    assert documented == _flags(_subcommands()[name])


def test_every_experiment_option_is_documented() -> None:
    text = section("Running experiments") + section("Command line")
    missing = {f for f in _flags(_subparser("experiment")) if f not in text}
    assert missing == set()


def test_the_documented_experiment_file_is_the_help_example() -> None:
    assert _blocks(section("Running experiments"), "toml") == [EXAMPLE]


def test_every_subcommand_is_in_the_command_linesection() -> None:
    listed = set(re.findall(r"^gpdsl (\w+)", section("Command line"), flags=re.M))
    sub = next(a for a in build_parser()._actions
               if isinstance(a, argparse._SubParsersAction))
    assert listed == set(sub.choices)


def test_every_gp_program_in_the_docs_checks_without_warnings() -> None:
    from gpdsl.lint import warnings

    programs = all_blocks("gp", skip=(TUTORIAL,))
    assert any(w.startswith("README") for w, _ in programs), \
        "the README's programs are in ```gp blocks"
    assert len({w.split()[0] for w, _ in programs}) >= 2
    for where, block in programs:
        module = check(gpdsl_parse(block, where))
        assert warnings(module) == [], where


def gpdsl_parse(text: str, name: str):
    from gpdsl.syntax.parser import parse

    return parse(text, filename=name)


def _language_example() -> str:
    return _blocks(section("The language"), "gp")[0]


def test_the_language_example_walks_as_quoted(tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "inchworm.gp").write_text(_language_example())
    text = " ".join(section("The language").split())
    quoted = re.findall(r"`gpdsl run (inchworm\.gp:\w+)` (?:\w+ )?([\d,.]+) cm", text)
    assert len(quoted) == 2
    for spec, distance in quoted:
        assert main(["run", spec]) == 0
        out = capsys.readouterr().out
        assert f"distance: {distance} cm in 10 s" in out
        assert float(distance.replace(",", "")) >= 20.0


#: The README's first example before issue 10: it checks, and cannot move.
FLAT = INCHWORM.replace("inchworm", "flat")


def test_the_quoted_warning_is_what_check_prints(tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "flat.gp").write_text(FLAT)
    assert main(["check", "flat.gp"]) == 0
    out, err = capsys.readouterr()
    quoted = next(b for b in _blocks(section("The language"), "text") if "warning:" in b)
    for line in quoted.splitlines():
        assert line in err.splitlines()
    summary = re.search(r"\(`(\d file\(s\) ok, \d warnings)`\)",
                        " ".join(section("The language").split())).group(1)
    assert summary in out


def _shell_commands(*, skip: tuple[str, ...] = (TUTORIAL,)) -> list[tuple[str, list[str]]]:
    """Every `gpdsl ...` command of every page's sh blocks, with its page."""
    return [(name, words) for name, text in PAGES.items() if name not in skip
            for words in gpdsl_commands(text)]


def test_every_documented_command_parses() -> None:
    commands = _shell_commands(skip=())
    assert len(commands) >= 3 and {name for name, _ in commands} > {"README.md"}
    for _, words in commands:
        try:
            build_parser().parse_args(words)
        except SystemExit as exc:  # argparse's way of refusing a command line
            pytest.fail(f"`gpdsl {' '.join(words)}` does not parse ({exc.code})")


def test_the_cheap_documented_commands_run(demo_folder: Path, monkeypatch, capsys) -> None:
    """Every shell command but evolve and experiment (the demo tests run those)
    runs in the demo's folder, after the demo's runs."""
    monkeypatch.chdir(demo_folder)
    if not (demo_folder / "runs" / "walker-sequence-seed0").exists():
        assert main(_demo_commands()[0] + ["-q"]) == 0
    ran = 0
    for _, words in _shell_commands():
        if words[0] in ("evolve", "experiment"):
            continue
        assert main(words) in (0, 1) if words[0] == "diff" else main(words) == 0, words
        ran += 1
    assert ran >= 1
    capsys.readouterr()


def test_every_documented_python_block_runs(tmp_path: Path) -> None:
    """Each ```python block of every page runs as a script from the repository
    root; a block that defines Hypothesis tests has them called too."""
    import subprocess
    import sys

    blocks = all_blocks("python")
    assert len({w.split()[0] for w, _ in blocks}) >= 2
    for i, (where, block) in enumerate(blocks):
        script = tmp_path / f"block{i}.py"
        calls = "".join(f"\n{name}()\n" for name in re.findall(r"^def (test_\w+)\(", block,
                                                              flags=re.M))
        script.write_text(block + calls, encoding="utf-8")
        proc = subprocess.run([sys.executable, str(script)], cwd=ROOT, capture_output=True,
                              text=True, timeout=300)
        assert proc.returncode == 0, f"{where}:\n{proc.stderr}"


def test_the_quoted_diagnostic_is_what_check_prints(tmp_path: Path, monkeypatch,
                                                   capsys) -> None:
    text = (ROOT / "creatures" / "walker.gp").read_text(encoding="utf-8")
    line = "    fl = if angle(fl_hip) < -90.0 then 2.0 else -2.0"
    assert text.count(line) == 1, "the README's diagnostic names this line of the trot"
    monkeypatch.chdir(tmp_path)
    (tmp_path / "walker.gp").write_text(text.replace(line, line.replace("fl_hip",
                                                                        "front_left")))
    assert main(["check", "walker.gp"]) == 1
    err = capsys.readouterr().err
    quoted = next(b for b in _blocks(section("Command line"), "text") if "error:" in b)
    assert err == quoted


def test_the_readme_gif_is_what_the_quoted_command_draws(demo_folder: Path, monkeypatch,
                                                         capsys) -> None:
    """docs/walker.gif is regenerated whenever the drawing changes."""
    monkeypatch.chdir(demo_folder)
    if not (demo_folder / "runs" / "walker-sequence-seed0").exists():
        assert main(_demo_commands()[0] + ["-q"]) == 0
    text = " ".join(_setup().split())
    quoted = re.search(r"then `gpdsl (play runs/walker-sequence-seed0 --out docs/walker\.gif"
                       r"[^`]*)`", text).group(1)
    (demo_folder / "docs").mkdir(exist_ok=True)
    assert main(shlex.split(quoted)) == 0
    capsys.readouterr()
    assert (demo_folder / "docs/walker.gif").read_bytes() == \
        (ROOT / "docs/walker.gif").read_bytes()


def test_the_readme_pygmentize_commands_run(tmp_path: Path) -> None:
    """The highlighting section's `pygmentize` lines, run as written (the lexer
    found through its entry point) in a folder holding the examples."""
    import subprocess
    import sys

    shutil.copytree(ROOT / "creatures", tmp_path / "creatures")
    pygmentize = Path(sys.executable).parent / "pygmentize"
    lines = [ln.split("#")[0].strip() for _, block in all_blocks("sh")
             for ln in block.splitlines() if ln.startswith("pygmentize ")]
    assert len(lines) >= 2
    for line in lines:
        words = shlex.split(line)
        proc = subprocess.run([str(pygmentize), *words[1:]], cwd=tmp_path,
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0, f"{line}: {proc.stderr}"
        assert "creature" in proc.stdout or "-o" in words, line
    page = (tmp_path / "walker.html").read_text(encoding="utf-8")
    assert '<span class="kd">creature</span>' in page


def test_the_docs_hold_no_editing_notes() -> None:
    # HTML comments are notes to whoever edits the file; a half-merged one shows.
    for name, text in PAGES.items():
        assert "<!--" not in text and "-->" not in text, name


def test_the_readme_is_a_front_page_that_links_every_page_of_the_site() -> None:
    assert len(README.splitlines()) <= 250
    linked = set(re.findall(r"\]\(docs/([\w-]+\.md)(?:#[\w-]+)?\)", README))
    pages = {name.removeprefix("docs/") for name in PAGES if name.startswith("docs/")}
    assert pages - {"index.md"} <= linked, "every page of the site is linked from the README"
    for name in linked:
        assert (ROOT / "docs" / name).is_file(), name


def test_every_page_of_the_site_is_in_its_navigation() -> None:
    pytest.importorskip("mkdocs", reason="the site needs the docs extra: pip install -e '.[docs]'")
    import yaml  # MkDocs' own dependency reads mkdocs.yml

    class _Loader(yaml.SafeLoader):
        pass

    # mkdocs.yml may hold MkDocs' !ENV and python tags; they are not navigation.
    _Loader.add_multi_constructor("!", lambda loader, suffix, node: None)
    config = yaml.load((ROOT / "mkdocs.yml").read_text(encoding="utf-8"), Loader=_Loader)

    def files(nav) -> list[str]:
        if isinstance(nav, str):
            return [nav]
        if isinstance(nav, dict):
            return [f for v in nav.values() for f in files(v)]
        return [f for item in nav for f in files(item)]

    in_nav = files(config["nav"])
    assert sorted(in_nav) == sorted(n.removeprefix("docs/") for n in PAGES if n != "README.md")
    assert config["strict"] is True


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The documentation site as `mkdocs build --strict` writes it."""
    import os
    import subprocess
    import sys

    pytest.importorskip("mkdocs", reason="the site needs the docs extra: pip install -e '.[docs]'")
    out = tmp_path_factory.mktemp("site")
    proc = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert "WARNING" not in proc.stderr, proc.stderr[-4000:]
    return out


def test_the_site_builds_with_warnings_as_errors_and_has_every_page(site: Path) -> None:
    for name in PAGES:
        if name.startswith("docs/"):
            stem = Path(name).stem
            page = site / ("index.html" if stem == "index" else f"{stem}/index.html")
            assert page.is_file(), name
    assert (site / "walker.gif").read_bytes() == (ROOT / "docs/walker.gif").read_bytes()


def test_the_sites_gp_blocks_are_coloured_by_gpdsls_own_lexer(site: Path) -> None:
    page = (site / "language" / "index.html").read_text(encoding="utf-8")
    # Pygments' classes for gpdsl's token types: a declaration keyword, a
    # sensor (a builtin) and a part kind; a text block would have none.
    assert '<span class="kd">creature</span>' in page
    assert '<span class="nb">angle</span>' in page
    assert '<span class="k">bone</span>' in page


def test_the_sites_api_reference_is_generated_from_the_docstrings(site: Path) -> None:
    import gpdsl
    from gpdsl.world.simulate import evaluate

    page = (site / "api" / "index.html").read_text(encoding="utf-8")
    for obj in (gpdsl.parse, gpdsl.check, evaluate, gpdsl.evolve, gpdsl.play, gpdsl.Run):
        assert f'id="{obj.__module__}.{obj.__qualname__}"' in page, obj
    first = evaluate.__doc__.replace("`", "").strip().split("\n\n")[0].split()
    assert " ".join(first[:6]) in " ".join(re.sub(r"<[^>]+>", "", page).split())
    # reST roles in the docstrings are shown as code, not as literal colons.
    assert ":func:" not in page and ":class:" not in page
