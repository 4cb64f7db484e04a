"""The lint and the type check stay in force (issue 19, item 13).

``.ci/run`` runs ``ruff check gpdsl tests benchmarks`` and then ``mypy``, both
configured in ``pyproject.toml``, before the tests. These tests fail when that
configuration regresses: mypy no longer checking gpdsl/, a gpdsl module excused
from it, or more ``# type: ignore`` comments than when mypy first passed.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent

#: ``# type: ignore`` comments in gpdsl/: 49 before mypy passed, 3 when it first
#: did (a POSIX-only import's fallback, and semantics.num taking any object
#: float() takes). This number may only go down, never up.
MAX_TYPE_IGNORES = 3


def _pyproject() -> dict[str, Any]:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def test_mypy_checks_gpdsl_strictly_enough() -> None:
    mypy = _pyproject()["tool"]["mypy"]
    assert mypy["files"] == ["gpdsl"]
    assert mypy["python_version"] == "3.11"
    for flag in ("check_untyped_defs", "warn_unused_ignores", "warn_redundant_casts"):
        assert mypy.get(flag) is True, flag


def test_no_gpdsl_module_is_excused_from_mypy() -> None:
    for override in _pyproject()["tool"]["mypy"].get("overrides", []):
        modules = override["module"]
        for module in [modules] if isinstance(modules, str) else modules:
            assert module != "gpdsl" and not module.startswith("gpdsl."), override


def test_the_test_extra_installs_mypy() -> None:
    test = _pyproject()["project"]["optional-dependencies"]["test"]
    assert any(dep.startswith("mypy") for dep in test)
    assert any(dep.startswith("ruff") for dep in test)


def test_ci_runs_ruff_then_mypy_before_the_tests() -> None:
    lines = [line.strip() for line in
             (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()]
    ruff = lines.index("ruff check gpdsl tests benchmarks")
    assert lines[ruff + 1] == "mypy"
    assert lines.index("python3 -m pytest") > ruff + 1


def test_type_ignores_only_go_down() -> None:
    found = {p.relative_to(ROOT).as_posix():
             p.read_text(encoding="utf-8").count("type: ignore")
             for p in sorted((ROOT / "gpdsl").rglob("*.py"))}
    count = sum(found.values())
    where = {path: n for path, n in found.items() if n}
    assert count <= MAX_TYPE_IGNORES, (
        f"{count} '# type: ignore' comments in gpdsl/, at most {MAX_TYPE_IGNORES} "
        f"allowed: {where}")
