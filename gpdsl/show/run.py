"""``gpdsl run``: play one controller on its creature and print the score.

``gpdsl run SPEC [--controller NAME] [--creature NAME] [--seconds S] [--json]
[--trace [FILE]]``

SPEC is what every command takes (:mod:`gpdsl.show.runspec`): a FILE with one
controller, ``FILE:NAME``, a run directory or one of its generations. It lives in
the show stage, beside ``play``, because a SPEC may name a run directory. The
text read-out rounds to 0.1 cm (as the player and the GIF do); ``--json`` keeps
every digit. After the score it says what happened (:class:`gpdsl.world.trace.Account`:
the claws' held shares, each component's state changes per second, the time
airborne, joints at their limits); ``--trace`` records every control tick
(:mod:`gpdsl.world.trace`). pymunk is imported only when the command runs.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from gpdsl.console import cm, seconds_arg
from gpdsl.errors import DslError

__all__ = ["register"]


def register(subparsers: Any) -> None:
    from gpdsl.show.runspec import SPEC_HELP

    p = subparsers.add_parser(
        "run", help="simulate a controller on its creature and print the distance walked",
        description=f"Simulate a controller on its creature and print the distance its "
                    f"centre of mass moved (the fitness). {SPEC_HELP}.")
    p.add_argument("spec", metavar="SPEC")
    p.add_argument("--controller", metavar="NAME",
                   help="a controller or sequence of FILE, or an individual of RUNDIR@GEN "
                        "(the same as SPEC:NAME)")
    p.add_argument("--creature", metavar="NAME|FILE:NAME",
                   help="the creature to play it on: the one it is written for (default), "
                        "or another it fits (a NAME of FILE, or FILE:NAME of another file: "
                        "a body of the same shape with other masses, lengths or springs)")
    p.add_argument("--seconds", type=seconds_arg, default=None, metavar="S",
                   help="simulated time (default: the run's, else the creature's duration, "
                        "10 s)")
    p.add_argument("--json", action="store_true",
                   help="print the result as JSON, every digit kept")
    p.add_argument("--trace", nargs="?", const="-", metavar="FILE",
                   help="record every control tick (time, each component's state, the "
                        "claws that hold, each sensor read, the centre of mass): one line "
                        "a tick on standard output, or FILE as JSON lines (.jsonl) or CSV "
                        "(.csv)")
    p.set_defaults(func=_cmd_run)


def _cmd_run(args: argparse.Namespace) -> int:
    from gpdsl.show.runspec import resolve
    from gpdsl.world.build import build
    from gpdsl.world.trace import trace

    target = resolve(args.spec, controller=args.controller, creature=args.creature)
    seconds = args.seconds if args.seconds is not None else target.seconds
    if args.trace is not None and args.trace != "-" and \
            not args.trace.endswith((".jsonl", ".csv")):
        raise DslError(f"--trace {args.trace}: name a .jsonl or .csv file, or give no "
                       "FILE for one line a tick on standard output", args.trace, 0, 0)
    # One evaluation: check the physics after every step, not four times a second;
    # the trace watches it without changing it.
    played = trace(target.creature, target.controller, seconds, strict=True)
    result = played.result
    for note in build(target.creature).notes:
        print(f"{target.path}: note: {note}", file=sys.stderr)
    if args.trace is not None:
        _write_trace(played, args.trace)
    if args.json:
        print(result.to_json())
        return 0
    print(f"{target.creature.name} / {target.controller.name}")
    print(f"fitness: {cm(result.fitness)} cm (the centre of mass's move along +x)")
    print(f"distance: {cm(result.distance)} cm in {result.seconds:g} s")
    print(f"exploded: {'yes' if result.exploded else 'no'}")
    if result.invalid is not None:
        from gpdsl.world.guard import FIXES

        print(f"invalid: {result.invalid}: {result.why}")
        print(f"to fix: {FIXES[result.invalid]}")
    if result.measures is not None:
        height, contact = result.measures
        print(f"behaviour: height {height:.2f} (the centre of mass's mean height over its "
              f"drawn), contact {contact:.2f} (the share of bones on the floor)")
    for line in played.account().lines():
        print(line)
    return 0


def _write_trace(played: Any, where: str) -> None:
    import csv
    import io
    import json

    from gpdsl.files import write_atomic

    if where == "-":
        for t in played.ticks:
            print(t.line())
        return
    if where.endswith(".csv"):
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerows(played.csv_rows())
        text = buf.getvalue()
    else:
        text = "".join(json.dumps(t.to_json(), allow_nan=False) + "\n" for t in played.ticks)
    write_atomic(where, text)
    print(f"wrote {where} ({len(played.ticks)} ticks)", file=sys.stderr)
