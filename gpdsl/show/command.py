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

from gpdsl.cli import seconds_arg
from gpdsl.errors import DslError
from gpdsl.show.runspec import ShowError
from gpdsl.syntax import ast as A

__all__ = ["register", "resolve_controller"]


def resolve_controller(spec: str) -> tuple[A.Module, A.Controller | A.Sequence]:
    """``FILE`` (its only controller), ``FILE:NAME``, or a run directory spec
    (``RUNDIR``, ``RUNDIR@GEN``, ``RUNDIR@GEN:NAME``)."""
    from gpdsl.show.runspec import resolve_spec, split_spec
    from gpdsl.syntax.parser import load
    from gpdsl.types import check

    run = split_spec(spec)
    if run is not None:
        module, _, decl, _ = resolve_spec(run)
        return module, decl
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
    """(creature, controller, seconds, default output stem) that ``play`` plays."""
    from gpdsl.show.runspec import RunSpec, resolve_spec, run_seconds, split_spec
    from gpdsl.syntax.parser import load
    from gpdsl.types import check
    from gpdsl.world.command import resolve

    run = split_spec(args.spec)
    if run is not None:
        if args.controller is not None:
            if run.name is not None:
                raise ShowError("this names an individual already; drop --controller",
                                args.spec)
            if run.generation is None:
                raise ShowError("--controller with a run directory needs a generation: "
                                "RUNDIR@GEN --controller NAME (or RUNDIR@GEN:NAME)", args.spec)
            run = RunSpec(run.rundir, run.generation, args.controller)
        module, creature, ctl, _ = resolve_spec(run)
        if args.creature is not None and args.creature != creature.name:
            raise ShowError(f"this run is for creature '{creature.name}', not "
                            f"'{args.creature}'", args.spec)
        seconds = args.seconds if args.seconds is not None else run_seconds(run.rundir)
        stem = os.path.basename(os.path.normpath(run.rundir)) or "run"
        if run.generation is not None:
            stem += f"-gen{run.generation}"
        return creature, ctl, seconds, f"{stem}-{ctl.name}"
    path, name = args.spec, args.controller
    if not os.path.exists(path) and ":" in path:  # FILE:NAME, as diff takes it
        path, _, name = path.rpartition(":")
        if args.controller is not None and args.controller != name:
            raise ShowError("the controller is named twice (FILE:NAME and --controller)",
                            args.spec)
    module = check(load(path))
    if name is None:
        ctls = module.controllers
        if args.creature is not None:
            ctls = tuple(c for c in ctls if c.creature == args.creature)
        if len(ctls) != 1:
            names = ", ".join(c.name for c in ctls) or "none"
            raise ShowError(f"{len(ctls)} controllers to choose from ({names}); name one "
                            f"with --controller", path)
        name = ctls[0].name
    creature, ctl = resolve(module, name, args.creature)
    return creature, ctl, args.seconds, f"{creature.name}-{ctl.name}"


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
    folder = os.path.dirname(os.path.abspath(stem))
    if not os.path.isdir(folder):
        raise ShowError("no such directory for --out", folder)
    result = evaluate(creature, ctl, seconds, trajectory=True)
    assert result.trajectory is not None
    sc = scene(result.trajectory, creature, fitness=result.fitness, distance=result.distance,
               exploded=result.exploded)
    frames = len(sc["frames"]["t"])
    print(f"{creature.name} / {ctl.name}: fitness {result.fitness:.6g}, distance "
          f"{result.distance:.6g} cm in {result.seconds:.6g} s"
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
    from gpdsl.show.report import build_report
    from gpdsl.show.runspec import split_spec, write_text

    run = split_spec(args.rundir)
    if run is None or run.generation is not None:
        raise ShowError("expected a run directory (one with a run.json)", args.rundir)
    out = args.out or os.path.join(args.rundir, "report.html")
    write_text(out, build_report(args.rundir, seconds=args.seconds))
    print(f"wrote {out}")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "play", help="simulate a controller and write an HTML player and an animated GIF",
        description="Simulate a controller on its creature and write PATH.html (a "
                    "self-contained player) and PATH.gif. SPEC is a FILE (with "
                    "--controller NAME, unless it has one controller), FILE:NAME, or a run "
                    "directory: RUNDIR (its best), RUNDIR@GEN (best of generation GEN) or "
                    "RUNDIR@GEN:NAME.")
    p.add_argument("spec", metavar="SPEC")
    p.add_argument("--creature", metavar="NAME",
                   help="the creature (default: the one the controller is written for)")
    p.add_argument("--controller", metavar="NAME",
                   help="a controller or sequence in FILE (needed when it has several)")
    p.add_argument("--seconds", type=seconds_arg, default=None, metavar="S",
                   help="simulated time (default: the run's, else the creature's duration)")
    p.add_argument("--out", metavar="PATH",
                   help="output path without extension (default: CREATURE-CONTROLLER)")
    p.add_argument("--fps", type=_fps, default=20.0, metavar="F",
                   help="GIF frames per second (default 20, at most 50)")
    p.add_argument("--size", type=_size, default=(480, 270), metavar="WxH",
                   help="GIF size in pixels (default 480x270)")
    p.add_argument("--no-html", action="store_true", help="write no HTML player")
    p.add_argument("--no-gif", action="store_true", help="write no GIF")
    p.set_defaults(func=_cmd_play)

    p = sub.add_parser(
        "report", help="write a run directory's report page (charts, best program, player)",
        description="Write one self-contained HTML page about a run: fitness and program "
                    "size over generations, the best program, its diff against the "
                    "previous best, and a player of it.")
    p.add_argument("rundir", metavar="RUNDIR")
    p.add_argument("--out", metavar="FILE", help="where to write (default RUNDIR/report.html)")
    p.add_argument("--seconds", type=seconds_arg, default=None, metavar="S",
                   help="simulated time of the player (default: the run's)")
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser(
        "diff", help="structural diff of two controllers (exit 0 same, 1 different)",
        description="Compare two controllers of one creature node by node. A and B are "
                    "FILE (its only controller), FILE:NAME, or a run directory spec: "
                    "RUNDIR, RUNDIR@GEN, RUNDIR@GEN:NAME.",
    )
    p.add_argument("old", metavar="A")
    p.add_argument("new", metavar="B")
    p.add_argument("--stat", action="store_true", help="edit counts and distance per component")
    p.add_argument("--json", action="store_true", help="the edit script as JSON")
    p.add_argument("--color", choices=("auto", "always", "never"), default="auto")
    p.set_defaults(func=_cmd_diff)
