"""Every creature gpdsl shows a user can move (issue 10, item 1).

Each creature in ``creatures/`` and in the README's ``gp`` blocks comes with at
least one controller that a test plays for the creature's full duration and
sees move its centre of mass 20 cm or more, with no physics check failing, and
``gpdsl check`` has no warning for it: the first creature a user copies must not
be one that cannot move.
"""

from __future__ import annotations

from pathlib import Path

import pytest

import gpdsl
from gpdsl.lint import warnings
from gpdsl.syntax import ast as A
from gpdsl.world.audit import audit_result
from tests.docs_support import all_blocks

ROOT = Path(__file__).resolve().parent.parent


def _programs() -> list[tuple[str, A.Module]]:
    out = [(p.relative_to(ROOT).as_posix(), gpdsl.check(gpdsl.load(str(p))))
           for p in sorted((ROOT / "creatures").glob("*.gp"))]
    # The tutorial's creatures do not all move: it is about why (tests/test_tutorial.py).
    for where, block in all_blocks("gp", skip=("docs/tutorial.md",)):
        module = gpdsl.check(gpdsl.parse(block, filename=where))
        if module.creatures:
            out.append((where, module))
    return out


PROGRAMS = _programs()
CASES = [(where, c.name) for where, m in PROGRAMS for c in m.creatures]


def test_the_readme_and_the_docs_show_creatures() -> None:
    assert any(where.startswith("README") for where, _ in CASES)
    assert any(where.startswith("docs/") for where, _ in CASES)


@pytest.mark.parametrize(("where", "name"), CASES)
def test_every_creature_has_a_controller_that_moves_it_20_cm(where: str, name: str) -> None:
    module = dict(PROGRAMS)[where]
    creature = module.creature(name)
    assert creature is not None
    assert warnings(gpdsl.parse(gpdsl.format(A.Module((creature,))))) == []
    moved = {}
    for ctl in module.controllers:
        if ctl.creature != name:
            continue
        result = gpdsl.evaluate(creature, ctl, strict=True, trajectory=True)
        assert result.invalid is None, (ctl.name, result.why)
        assert audit_result(result, creature) == [], ctl.name
        moved[ctl.name] = result.distance
    assert moved, f"{where}: creature '{name}' has no controller"
    assert max(moved.values()) >= 20.0, moved
