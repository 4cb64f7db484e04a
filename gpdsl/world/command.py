"""``gpdsl run``: play one controller on its creature and print the score.

``gpdsl run FILE --controller NAME [--creature NAME] [--seconds S] [--json]``

Names that do not resolve, and a controller written for another creature, are
:class:`~gpdsl.errors.DslError` located at the declaration concerned (or, for a
name found nowhere, at the file's first declaration), so the CLI prints
``FILE:LINE:COL: error: ...`` and exits 1. pymunk is imported only when the
command runs.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from gpdsl.console import seconds_arg
from gpdsl.errors import DslError, Pos

__all__ = ["register", "resolve"]


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "run", help="simulate a controller on its creature and print the distance walked")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--controller", required=True, metavar="NAME",
                   help="a controller or sequence in FILE")
    p.add_argument("--creature", metavar="NAME",
                   help="the creature to play it on (default: the one it is written for)")
    p.add_argument("--seconds", type=seconds_arg, default=None, metavar="S",
                   help="simulated time (default: the creature's duration, 10 s)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=_cmd_run)


def _names(decls: Any) -> str:
    return ", ".join(f"'{d.name}'" for d in decls) or "none"


def resolve(module: Any, controller: str, creature: str | None) -> tuple[Any, Any]:
    """The (creature, controller) declarations ``run`` plays, or a located DslError."""
    from gpdsl.syntax import ast as A

    def error(message: str, pos: Any) -> DslError:
        return DslError.at(message, pos, module.filename, module.source)

    # A name found nowhere has no place of its own: point at the first declaration
    # (or the top of an empty file).
    first = module.decls[0].pos if module.decls else Pos(1, 1)
    ctl = module.find(controller)
    if not isinstance(ctl, (A.Controller, A.Sequence)):
        if ctl is not None:
            raise error(f"'{controller}' is a creature, not a controller; controllers in "
                        f"this file: {_names(module.controllers)}", ctl.pos)
        raise error(f"no controller '{controller}' in this file; controllers here: "
                    f"{_names(module.controllers)}", first)
    name = creature if creature is not None else ctl.creature
    body = module.find(name)
    if not isinstance(body, A.Creature):
        if body is not None:
            raise error(f"'{name}' is a {'sequence' if isinstance(body, A.Sequence) else 'controller'}"
                        f", not a creature; creatures in this file: "
                        f"{_names(module.creatures)}", body.pos)
        raise error(f"no creature '{name}' in this file; creatures here: "
                    f"{_names(module.creatures)}", first)
    if ctl.creature != body.name:
        kind = "sequence" if isinstance(ctl, A.Sequence) else "controller"
        raise error(f"{kind} '{ctl.name}' is written for creature '{ctl.creature}', not "
                    f"'{body.name}'", ctl.pos)
    return body, ctl


def _cmd_run(args: argparse.Namespace) -> int:
    from gpdsl.syntax.parser import load
    from gpdsl.types import check
    from gpdsl.world.build import build
    from gpdsl.world.simulate import evaluate

    module = check(load(args.file))
    creature, controller = resolve(module, args.controller, args.creature)
    # One evaluation: check the physics after every step, not four times a second.
    result = evaluate(creature, controller, args.seconds, strict=True)
    for note in build(creature).notes:
        print(f"{args.file}: note: {note}", file=sys.stderr)
    if args.json:
        print(result.to_json())
        return 0
    print(f"fitness: {result.fitness:.6g}")
    print(f"distance: {result.distance:.6g} cm in {result.seconds:.6g} s")
    print(f"exploded: {'yes' if result.exploded else 'no'}")
    if result.invalid is not None:
        print(f"invalid: {result.invalid}: {result.why}")
    return 0
