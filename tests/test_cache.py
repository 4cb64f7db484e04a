"""Where every command keeps the built parser: ``$XDG_CACHE_HOME/gpdsl``, else
``~/.cache/gpdsl``, and no cache at all (but a working command) where that
folder cannot be made or written. Real ``gpdsl check`` processes, each with its
own HOME and XDG_CACHE_HOME."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
WALKER = ROOT / "creatures" / "walker.gp"


def _check(tmp_path: Path, xdg: str | None) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k != "XDG_CACHE_HOME"}
    env["HOME"] = str(tmp_path / "home")
    if xdg is not None:
        env["XDG_CACHE_HOME"] = xdg
    (tmp_path / "home").mkdir(exist_ok=True)
    done = subprocess.run([sys.executable, "-c", "import sys; from gpdsl.cli import main; "
                           "sys.exit(main())", "check", str(WALKER)], env=env,
                          cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stderr == "", done.stderr
    return done


def _caches(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.glob("grammar-*.cache")) if folder.is_dir() else []


def test_the_cache_is_in_xdg_cache_home_when_it_is_set(tmp_path: Path) -> None:
    _check(tmp_path, str(tmp_path / "xdg"))
    assert _caches(tmp_path / "xdg" / "gpdsl")
    assert not (tmp_path / "home" / ".cache").exists()


def test_the_cache_is_in_home_dot_cache_otherwise_and_a_relative_xdg_is_ignored(
        tmp_path: Path) -> None:
    _check(tmp_path, None)
    assert _caches(tmp_path / "home" / ".cache" / "gpdsl")
    other = tmp_path / "second"
    other.mkdir()
    _check(other, "relative/cache")  # the XDG spec: a relative path is invalid
    assert not (other / "relative").exists()
    assert _caches(other / "home" / ".cache" / "gpdsl")


def test_a_cache_folder_that_cannot_be_made_means_no_cache(tmp_path: Path) -> None:
    (tmp_path / "a-file").write_text("not a folder")
    _check(tmp_path, str(tmp_path / "a-file" / "cache"))  # works, and says nothing
    assert not (tmp_path / "home" / ".cache").exists()


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="root writes to any folder, so no folder is unwritable to it")
def test_a_cache_folder_that_is_not_writable_means_no_cache(tmp_path: Path) -> None:
    folder = tmp_path / "ro" / "gpdsl"
    folder.mkdir(parents=True)
    folder.chmod(0o500)
    try:
        _check(tmp_path, str(tmp_path / "ro"))
        assert _caches(folder) == []
    finally:
        folder.chmod(0o700)
