"""Subcommands that show programs: ``gpdsl diff`` (and the player and report)."""

from __future__ import annotations

import argparse
import json
import os
import sys

from gpdsl.errors import DslError
from gpdsl.syntax import ast as A

__all__ = ["register", "resolve_controller"]


def resolve_controller(spec: str) -> tuple[A.Module, A.Controller | A.Sequence]:
    """``FILE`` (its only controller) or ``FILE:NAME``."""
    from gpdsl.syntax.parser import load
    from gpdsl.types import check

    path, name = spec, None
    if not os.path.exists(spec) and ":" in spec:
        path, _, name = spec.rpartition(":")
    module = check(load(path))
    ctls = module.controllers
    if name is None:
        if len(ctls) != 1:
            names = ", ".join(c.name for c in ctls) or "none"
            raise DslError(f"{path} has {len(ctls)} controllers ({names}); name one as "
                           f"{path}:NAME", path, 0, 0)
        return module, ctls[0]
    found = module.find(name)
    if not isinstance(found, (A.Controller, A.Sequence)):
        names = ", ".join(c.name for c in ctls) or "none"
        raise DslError(f"no controller or sequence '{name}' in {path} (there are: {names})",
                       path, 0, 0)
    return module, found


def _cmd_diff(args: argparse.Namespace) -> int:
    from gpdsl.cli import _color, report
    from gpdsl.show.diff import diff_controllers, render, render_stat

    try:
        _, old = resolve_controller(args.old)
        _, new = resolve_controller(args.new)
        d = diff_controllers(old, new)
    except DslError as err:
        report(err)
        return 2  # like diff(1): trouble is 2, "different" is 1
    if d.identical:
        if args.json:
            print(json.dumps(d.to_json(), indent=2))
        return 0
    if args.json:
        print(json.dumps(d.to_json(), indent=2))
    elif args.stat:
        sys.stdout.write(render_stat(d))
    else:
        color = {"always": True, "never": False}.get(args.color, _color(sys.stdout))
        sys.stdout.write(render(d, color=color))
    return 1


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "diff", help="structural diff of two controllers (exit 0 same, 1 different)",
        description="Compare two controllers of one creature node by node. A and B are "
                    "FILE (its only controller) or FILE:NAME.",
    )
    p.add_argument("old", metavar="A")
    p.add_argument("new", metavar="B")
    p.add_argument("--stat", action="store_true", help="edit counts and distance per component")
    p.add_argument("--json", action="store_true", help="the edit script as JSON")
    p.add_argument("--color", choices=("auto", "always", "never"), default="auto")
    p.set_defaults(func=_cmd_diff)
