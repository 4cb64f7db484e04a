"""gpdsl loads its grammar however it is installed (issue 10, item 11).

A plain checkout on ``PYTHONPATH``, the editable install the tests run under,
and a built wheel must all find ``gpdsl/grammars/gpdsl.lark``; before, the
grammar package existed only in the wheel's package mapping, so running from
the repository root with a non-editable install failed with
``ModuleNotFoundError: No module named 'gpdsl.grammars'``.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

# Fresh virtual environments and wheel builds, tens of seconds each.
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parent.parent
PROBE = ("import gpdsl, sys; m = gpdsl.check(gpdsl.load(sys.argv[1])); "
         "print(gpdsl.__file__); print(','.join(d.name for d in m.decls))")


def _probe(cwd: Path, pythonpath: str | None) -> list[str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    # -I would drop the venv's dependencies; -P keeps cwd off sys.path only where
    # asked, so the checkout case runs from a folder outside the repository.
    proc = subprocess.run([sys.executable, "-c", PROBE, str(ROOT / "creatures/crank.gp")],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.splitlines()


def test_a_plain_checkout_on_the_path(tmp_path: Path) -> None:
    where, names = _probe(tmp_path, str(ROOT))
    assert Path(where).resolve() == ROOT / "gpdsl" / "__init__.py"
    assert "crank" in names.split(",")


def test_the_editable_install(tmp_path: Path) -> None:
    where, names = _probe(tmp_path, None)
    assert Path(where).resolve().is_relative_to(ROOT), "the tests run on an editable install"
    assert "crank" in names.split(",")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    # pip builds in isolation with pyproject.toml's build requirements, exactly
    # as `pip install .` does on a user's machine.
    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q",
                           "-w", str(out), str(ROOT)],
                          capture_output=True, text=True, timeout=300)
    if proc.returncode != 0:
        pytest.fail(f"cannot build the wheel: {proc.stderr[-2000:]}")
    (found,) = out.glob("gpdsl-*.whl")
    return found


def test_the_wheel_holds_every_package_and_the_grammar(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "gpdsl/grammars/gpdsl.lark" in names
    # grammars/gpdsl.lark is the source of truth; the package reaches it through
    # a link, and the wheel holds the file itself, never a stale copy.
    source = ROOT / "grammars" / "gpdsl.lark"
    assert source.is_file() and not source.is_symlink()
    assert (ROOT / "gpdsl" / "grammars" / "gpdsl.lark").resolve() == source
    assert zipfile.ZipFile(wheel).read("gpdsl/grammars/gpdsl.lark") == source.read_bytes()
    assert "gpdsl/py.typed" in names
    for init in (ROOT / "gpdsl").rglob("__init__.py"):
        assert init.relative_to(ROOT).as_posix() in names, f"{init} is missing from the wheel"


def test_an_installed_wheel_from_anywhere(wheel: Path, tmp_path: Path) -> None:
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                    "--target", str(site), str(wheel)], check=True, timeout=300,
                   capture_output=True)
    # From another folder the wheel's copy is imported ...
    where, names = _probe(tmp_path, str(site))
    assert Path(where).resolve().is_relative_to(site.resolve())
    assert "crank" in names.split(",")
    # ... and from the repository root the checkout shadows it, which is the case
    # that used to fail; it must work as well.
    where, names = _probe(ROOT, str(site))
    assert Path(where).resolve() == ROOT / "gpdsl" / "__init__.py"
    assert "crank" in names.split(",")


def test_an_installed_wheel_ships_the_examples_and_the_readmes_python_works(
        wheel: Path, tmp_path: Path) -> None:
    """Issue 19, item 7: gpdsl.examples and the README's Python blocks, from a
    wheel installed away from any checkout (the tour notebook uses the same)."""
    names = set(zipfile.ZipFile(wheel).namelist())
    for example in ("walker", "figure61", "crank", "quadruped"):
        assert f"gpdsl/creatures/{example}.gp" in names
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                    "--target", str(site), str(wheel)], check=True, timeout=300,
                   capture_output=True)
    env = {**{k: v for k, v in os.environ.items() if k != "PYTHONPATH"},
           "PYTHONPATH": str(site)}
    from tests.docs_support import all_blocks

    blocks = [block for _, block in all_blocks("python")]
    uses = [b for b in blocks if "gpdsl.examples" in b]
    assert len(uses) >= 3
    away = tmp_path / "away"
    away.mkdir()
    probe = ("import gpdsl; print(gpdsl.__file__); "
             "print(gpdsl.examples.load('walker').find('trot').name)")
    for code in (probe, *uses):
        proc = subprocess.run([sys.executable, "-c", code], cwd=away, env=env,
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, (code[:200], proc.stderr[-2000:])
    first = subprocess.run([sys.executable, "-c", probe], cwd=away, env=env,
                           capture_output=True, text=True, timeout=120).stdout.split()
    assert Path(first[0]).resolve().is_relative_to(site.resolve()) and first[1] == "trot"


def test_the_tour_notebook_runs_from_an_installed_wheel(wheel: Path, tmp_path: Path,
                                                       monkeypatch) -> None:
    """Issue 19's "Done when": docs/tour.ipynb, executed by nbclient in a real
    kernel whose gpdsl is the installed wheel (first on its path), from a folder
    away from any checkout: every cell runs."""
    import nbclient
    import nbformat

    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps",
                    "--target", str(site), str(wheel)], check=True, timeout=300,
                   capture_output=True)
    away = tmp_path / "away"
    away.mkdir()
    monkeypatch.setenv("PYTHONPATH", str(site))  # the kernel inherits it
    nb = nbformat.reads((ROOT / "docs" / "tour.ipynb").read_text(encoding="utf-8"),
                        as_version=4)
    nb.cells.insert(0, nbformat.v4.new_code_cell("import gpdsl; print(gpdsl.__file__)"))
    nbclient.NotebookClient(nb, timeout=180, kernel_name="python3",
                            resources={"metadata": {"path": str(away)}}).execute()
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            assert out.get("output_type") != "error", out
    where = nb.cells[0].outputs[0]["text"].strip()
    assert Path(where).resolve().is_relative_to(site.resolve()), where
    assert not os.listdir(away)  # the tour worked in a folder of its own


def test_pygmentize_highlights_gpdsl_from_a_fresh_venv(wheel: Path, tmp_path: Path) -> None:
    """The ``pygments.lexers`` entry point works after a plain ``pip install``: a
    fresh venv with only the wheel and what importing the lexer needs (Pygments
    and lark, at the versions the tests run with, so pip's cache serves them)."""
    import lark
    import pygments

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True,
                   timeout=120, capture_output=True)
    bindir = venv / ("Scripts" if os.name == "nt" else "bin")
    python = bindir / ("python.exe" if os.name == "nt" else "python")
    pip = [sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps"]
    # the wheel itself installs offline; its two dependencies come from the index
    subprocess.run([*pip, "--no-index", str(wheel)], check=True, timeout=300,
                   capture_output=True)
    proc = subprocess.run([*pip, f"lark=={lark.__version__}",
                           f"pygments=={pygments.__version__}"],
                          capture_output=True, text=True, timeout=300)
    if proc.returncode != 0:
        pytest.skip(f"cannot install Pygments and lark into a fresh venv: {proc.stderr[-800:]}")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    walker = str(ROOT / "creatures" / "walker.gp")

    def pygmentize(*args: str) -> str:
        done = subprocess.run([str(bindir / "pygmentize"), *args], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        return done.stdout

    where = subprocess.run([str(python), "-c", "import gpdsl.highlight.lexer as m; "
                            "print(m.__file__)"], cwd=tmp_path, env=env, capture_output=True,
                           text=True, timeout=120, check=True).stdout.strip()
    assert Path(where).resolve().is_relative_to(venv.resolve())
    ansi = pygmentize("-l", "gpdsl", walker)
    assert "creature" in ansi and "\x1b[" in ansi  # coloured for the terminal
    page = pygmentize("-f", "html", "-l", "gpdsl", walker)
    assert re.search(r'<span class="kd">creature</span>(<span class="w"> </span>| )'
                     r'<span class="nc">walker</span>', page)
    assert '<span class="k">bone</span>' in page and '<span class="c1">#' in page
    assert pygmentize("-N", walker).strip() == "gpdsl"
