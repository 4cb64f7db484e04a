"""The example creatures, shipped with the package.

``creatures/`` of the repository holds them; the package reaches it as
``gpdsl/creatures`` (a link in a checkout and an editable install, the files
themselves in a wheel), so the tour notebook and the README's Python work from
any install, not only beside a checkout::

    import gpdsl
    from gpdsl import examples

    walker = examples.load("walker")            # the checked module
    path = examples.path("walker")              # its file, for gpdsl's commands
    gpdsl.evaluate(walker.creature("walker"), walker.find("trot"))
"""

from __future__ import annotations

import difflib
from pathlib import Path

from gpdsl.syntax import ast as A

__all__ = ["NAMES", "folder", "path", "load"]

#: The example creatures, each a file NAME.gp with its hand-written controllers.
NAMES: tuple[str, ...] = ("walker", "figure61", "crank", "quadruped")


def folder() -> Path:
    """The folder of the example files."""
    return Path(__file__).resolve().parent / "creatures"


def path(name: str) -> Path:
    """The file of the example ``name`` (a ValueError names the examples there are)."""
    if name not in NAMES:
        close = difflib.get_close_matches(name, NAMES, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ValueError(f"no example {name!r}{hint} (examples: {', '.join(NAMES)})")
    return folder() / f"{name}.gp"


def load(name: str) -> A.Module:
    """The example ``name``, parsed and checked."""
    from gpdsl.syntax.parser import load as load_file
    from gpdsl.types import check

    return check(load_file(path(name)))
