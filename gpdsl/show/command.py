"""Subcommands that show programs: ``gpdsl diff``, ``gpdsl play`` and ``gpdsl report``.

``gpdsl play SPEC [--creature NAME] [--controller NAME] [--seconds S] [--out PATH]
[--fps F] [--size WxH] [--no-html] [--no-gif]`` simulates a controller and writes
``PATH.html`` (the player) and ``PATH.gif``. SPEC is a FILE, or a run directory
spec: ``RUNDIR`` (its best), ``RUNDIR@GEN`` (the best of generation GEN) or
``RUNDIR@GEN:NAME``; ``gpdsl diff`` takes the same specs.

``gpdsl report RUNDIR [--out FILE]`` writes the run's page (default
``RUNDIR/report.html``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from gpdsl.console import seconds_arg
from gpdsl.errors import DslError
from gpdsl.show.runspec import ShowError
from gpdsl.syntax import ast as A

__all__ = ["register", "resolve_controller"]


def resolve_controller(spec: str) -> tuple[A.Module, A.Controller | A.Sequence]:
    """(module, controller) of any SPEC (see :func:`gpdsl.show.runspec.resolve`)."""
    from gpdsl.show.runspec import resolve

    target = resolve(spec)
    return target.module, target.controller


def _cmd_diff(args: argparse.Namespace) -> int:
    from gpdsl.console import report, use_color as _color
    from gpdsl.show.diff import (diff_controllers, render, render_identical, render_script,
                                 render_stat)

    try:
        _, old = resolve_controller(args.old)
        _, new = resolve_controller(args.new)
        d = diff_controllers(old, new, simplify=not args.as_written,
                             labels=(args.old, args.new))
    except DslError as err:
        report(err)
        return 2  # like diff(1): trouble is 2, "different" is 1
    if args.json:  # always a document, "identical": true included
        print(json.dumps(d.to_json(), indent=2))
    elif d.identical:
        # A person at a terminal is told; a pipe gets nothing, as from diff(1).
        if sys.stdout.isatty():
            sys.stdout.write(render_identical(d))
    elif args.stat:
        sys.stdout.write(render_stat(d))
    elif args.script:
        sys.stdout.write(render_script(d))
    else:
        color = {"always": True, "never": False}.get(args.color, _color(sys.stdout))
        sys.stdout.write(render(d, color=color))
    return 0 if d.identical else 1


def _size(text: str) -> tuple[int, int]:
    from gpdsl.show.gif import MAX_SIZE, MIN_SIZE

    w, x, h = text.lower().partition("x")
    if not (x and w.isdigit() and h.isdigit()):
        raise argparse.ArgumentTypeError(
            f"expected WIDTHxHEIGHT such as 480x270, found {text!r}")
    size = (int(w), int(h))
    if not (MIN_SIZE[0] <= size[0] <= MAX_SIZE[0] and MIN_SIZE[1] <= size[1] <= MAX_SIZE[1]):
        raise argparse.ArgumentTypeError(
            f"size must be from {MIN_SIZE[0]}x{MIN_SIZE[1]} to {MAX_SIZE[0]}x{MAX_SIZE[1]}, "
            f"found {text}")
    return size


def _fps(text: str) -> float:
    from gpdsl.show.gif import MAX_FPS

    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a frame rate: {text!r}") from None
    if not (0 < value <= MAX_FPS):  # also false for NaN
        raise argparse.ArgumentTypeError(f"fps must be above 0 and at most {MAX_FPS:g} "
                                         f"(browsers slow faster GIFs down), found {text}")
    return value


def _play_target(args: argparse.Namespace
                 ) -> tuple[A.Creature, A.Controller | A.Sequence, float | None, str]:
    """(creature, controller, seconds, default output stem) that ``play`` plays.

    The default output for a run directory goes beside it (``runs/X-best``), not
    into the current folder, which is often a repository's root; a FILE's goes
    into the current folder as ``CREATURE-CONTROLLER``."""
    from gpdsl.show.runspec import resolve

    target = resolve(args.spec, controller=args.controller, creature=args.creature)
    seconds = args.seconds if args.seconds is not None else target.seconds
    ctl = target.controller
    if target.run is not None:
        stem = os.path.normpath(target.run.rundir)
        if target.run.generation is not None:
            stem += f"-gen{target.run.generation}"
        return target.creature, ctl, seconds, f"{stem}-{ctl.name}"
    return target.creature, ctl, seconds, f"{target.creature.name}-{ctl.name}"


def _out_stem(out: str | None, default: str) -> str:
    """``--out PATH``: PATH.html and PATH.gif; a .html or .gif suffix is dropped, so
    ``--out docs/walker.gif`` writes docs/walker.gif (and docs/walker.html)."""
    if out is None:
        return default
    root, ext = os.path.splitext(out)
    return root if ext.lower() in (".html", ".htm", ".gif") else out


def _cmd_play(args: argparse.Namespace) -> int:
    from gpdsl.show.gif import frame_count, write_gif
    from gpdsl.show.player import player_page
    from gpdsl.show.runspec import write_text
    from gpdsl.show.scene import scene
    from gpdsl.world.simulate import evaluate

    if args.no_html and args.no_gif:
        raise ShowError("--no-html and --no-gif together leave nothing to write", args.spec)
    creature, ctl, seconds, default = _play_target(args)
    stem = _out_stem(args.out, default)
    _need_folder(stem)
    result = evaluate(creature, ctl, seconds, trajectory=True)
    assert result.trajectory is not None
    sc = scene(result.trajectory, creature, fitness=result.fitness, distance=result.distance,
               exploded=result.exploded)
    frames = len(sc["frames"]["t"])
    from gpdsl.console import cm

    print(f"{creature.name} / {ctl.name}: fitness {cm(result.fitness)} cm, distance "
          f"{cm(result.distance)} cm in {result.seconds:g} s"
          + (" (exploded)" if result.exploded else ""))
    if not args.no_html:
        write_text(stem + ".html", player_page(sc, ctl, creature))
        print(f"wrote {stem}.html ({frames} frames)")
    if not args.no_gif:
        write_gif(stem + ".gif", sc, args.fps, args.size)
        n = frame_count(sc["seconds"], args.fps)
        print(f"wrote {stem}.gif ({n} frames at {args.fps:g} fps, "
              f"{args.size[0]}x{args.size[1]})")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    """RUNDIR: the run's page, in it; RUNDIR@GEN[:NAME]: the same page about that
    individual, beside the run directory; FILE[:NAME]: a page of the program and
    its player, in the current folder."""
    from gpdsl.show.report import build_report, program_report
    from gpdsl.show.runspec import resolve, split_spec, write_text

    run = split_spec(args.spec)
    if run is not None and run.generation is None and run.name is None:
        out = args.out or os.path.join(args.spec, "report.html")
        text = build_report(run.rundir, seconds=args.seconds)
    elif run is not None:
        target = resolve(args.spec)  # the individual must exist before anything runs
        assert target.run is not None
        label = f"gen{run.generation}-{target.controller.name}"
        out = args.out or f"{os.path.normpath(run.rundir)}-{label}-report.html"
        text = build_report(run.rundir, seconds=args.seconds, individual=target.run)
    else:
        target = resolve(args.spec)
        out = args.out or f"{target.creature.name}-{target.controller.name}-report.html"
        text = program_report(target, seconds=args.seconds)
    _need_folder(out)
    write_text(out, text)
    print(f"wrote {out}")
    return 0


def _need_folder(path: str) -> None:
    """``--out`` into a folder that does not exist: one message for play and report."""
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ShowError("no such directory for --out", folder)


def register(sub: argparse._SubParsersAction) -> None:
    from gpdsl.show.runspec import SPEC_HELP

    p = sub.add_parser(
        "play", help="simulate a controller and write an HTML player and an animated GIF",
        description="Simulate a controller on its creature and write PATH.html (a "
                    f"self-contained player) and PATH.gif. {SPEC_HELP}.")
    p.add_argument("spec", metavar="SPEC")
    p.add_argument("--creature", metavar="NAME|FILE:NAME",
                   help="the creature to play it on: the one it is written for (default), "
                        "or another it fits (a NAME of FILE, or FILE:NAME of another file: "
                        "a body of the same shape with other masses, lengths or springs)")
    p.add_argument("--controller", metavar="NAME",
                   help="a controller or sequence of FILE, or an individual of RUNDIR@GEN "
                        "(the same as SPEC:NAME)")
    p.add_argument("--seconds", type=seconds_arg, default=None, metavar="S",
                   help="simulated time (default: the run's, else the creature's duration)")
    p.add_argument("--out", metavar="PATH",
                   help="output path without extension (default: beside a run directory "
                        "RUNDIR-CONTROLLER or RUNDIR-genGEN-CONTROLLER, for a FILE "
                        "CREATURE-CONTROLLER in the current folder)")
    p.add_argument("--fps", type=_fps, default=20.0, metavar="F",
                   help="GIF frames per second (default 20, at most 50)")
    p.add_argument("--size", type=_size, default=(480, 270), metavar="WxH",
                   help="GIF size in pixels (default 480x270)")
    p.add_argument("--no-html", action="store_true", help="write no HTML player")
    p.add_argument("--no-gif", action="store_true", help="write no GIF")
    p.set_defaults(func=_cmd_play)

    p = sub.add_parser(
        "report", help="write a run's report page (player, charts, diff, program)",
        description="Write one self-contained HTML page: for a run directory, a player "
                    "of its best, fitness and program size over generations, the diff "
                    "against the previous best and the best program; for RUNDIR@GEN[:NAME] "
                    "the same about that individual; for a FILE, its player and program. "
                    f"{SPEC_HELP}.")
    p.add_argument("spec", metavar="SPEC")
    p.add_argument("--out", metavar="FILE",
                   help="where to write (default: RUNDIR/report.html; beside the run "
                        "directory RUNDIR-genGEN-NAME-report.html for one individual; "
                        "CREATURE-CONTROLLER-report.html for a FILE)")
    p.add_argument("--seconds", type=seconds_arg, default=None, metavar="S",
                   help="simulated time of the player (default: the run's, else the "
                        "creature's duration)")
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser(
        "diff", help="structural diff of two controllers (exit 0 same, 1 different, 2 trouble)",
        description="Compare two controllers of one creature node by node, and print "
                    "each changed component once, in the layout of `gpdsl fmt`, with "
                    "the changes marked in place: colour on a terminal, [-deleted-] "
                    "{+inserted+} [~moved~] when piped. Trees are simplified first (as "
                    "a run's best.gp is), so like is compared with like; --as-written "
                    "compares them as they are. Identical: 'identical' on a terminal, "
                    "nothing when piped. A and B are SPECs: "
                    f"{SPEC_HELP.removeprefix('SPEC is ')}.",
    )
    p.add_argument("old", metavar="A")
    p.add_argument("new", metavar="B")
    shown = p.add_mutually_exclusive_group()
    shown.add_argument("--stat", action="store_true",
                       help="edit counts and edit distance per component (nodes "
                            "touched; for a sequence, one row of op-codes)")
    shown.add_argument("--script", action="store_true",
                       help="the edit script (update, move, delete, insert, replace by "
                            "AST path) instead of the marked program")
    shown.add_argument("--json", action="store_true", help="the edit script as JSON")
    p.add_argument("--as-written", "--no-simplify", dest="as_written", action="store_true",
                   help="compare the trees as written, not simplified")
    p.add_argument("--color", choices=("auto", "always", "never"), default="auto",
                   help="colour the marks (default: on a terminal, unless NO_COLOR)")
    p.set_defaults(func=_cmd_diff)
