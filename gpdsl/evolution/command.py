"""``gpdsl evolve``: evolve controllers for a creature and write a run directory.

::

    gpdsl evolve FILE [--creature NAME] [--genome tree|sequence] [options]
    gpdsl evolve --resume DIR [--workers N] [--executor ...] [--generations N]

``--creature`` defaults to the file's only creature and ``--genome`` to trees.
Mistakes in the program or the seed controllers are located
:class:`~gpdsl.errors.DslError` (exit 1); an unusable ``--out``, ``--resume``
or executor is a :class:`~gpdsl.evolution.rundir.RunError` (exit 1); option values
that make no sense are usage errors (exit 2). All of them are found before the
run directory is created. numpy, pymunk and rich load only when the command runs.
The run directory actually written is printed first and last, with the commands
that look at it.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from gpdsl.console import seconds_arg

__all__ = ["register", "OPTION_FLAGS"]

#: Options of the run (fields of gpdsl.evolution.options.Options) and their flags.
OPTION_FLAGS: dict[str, str] = {
    "population": "--population", "generations": "--generations", "seed": "--seed",
    "crossover_rate": "--crossover-rate", "mutation_rate": "--mutation-rate",
    "p_mut": "--p-mut", "tournament": "--tournament", "elitism": "--elitism",
    "max_depth": "--max-depth", "max_size": "--max-size", "max_length": "--max-length",
    "init_min_depth": "--init-min-depth", "init_max_depth": "--init-max-depth",
    "init_length": "--init-length", "seconds": "--seconds", "every": "--every",
    "root_crossover": "--root-crossover", "shared_cuts": "--shared-cuts",
    "internal_cuts": "--internal-cuts", "across_components": "--across-components",
    "no_copies": "--no-copies",
    "distinct_elites": "--distinct-elites", "evolve_every": "--evolve-every",
    "every_spread": "--every-spread",
}


def _integer(low: int, why: str = "") -> Any:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"must be at least {low}{why}, found {value}")
        return value
    return parse


def _probability(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be a probability between 0 and 1, found {text}")
    return value


def _internal(text: str) -> float | str:
    return "uniform" if text == "uniform" else _probability(text)


def executor_arg(text: str) -> str:
    """argparse type of every ``--executor``: ``process`` or ``dask://HOST:PORT``."""
    from gpdsl.evolution.executors import parse_executor

    try:
        return parse_executor(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def register(subparsers: Any) -> None:
    from gpdsl.evolution.options import GENOME_DEFAULTS, Options

    d = Options()
    p = subparsers.add_parser(
        "evolve", help="evolve controllers for a creature (a genetic algorithm)",
        description="Evolve tree controllers or sequences of commands for a creature, "
                    "writing a run directory (best.gp, populations, lineage, checkpoints).")
    p.add_argument("file", nargs="?", metavar="FILE", help="the program (creature and "
                   "seed controllers); optional with --resume")
    p.add_argument("--creature", metavar="NAME", help="the creature to evolve for "
                   "(default: the file's only creature)")
    p.add_argument("--genome", choices=("tree", "sequence"),
                   help="expression trees or sequences of commands (default tree)")
    run = p.add_argument_group("run")
    run.add_argument("--population", metavar="N",
                     type=_integer(2, " (selection needs two individuals to choose between)"),
                     help=f"individuals per generation (default {d.population})")
    run.add_argument("--generations", type=_integer(1), metavar="N",
                     help=f"generations, counting the initial one (default {d.generations})")
    run.add_argument("--seed", type=_integer(0), metavar="N",
                     help=f"seed of the random generator (default {d.seed})")
    run.add_argument("--seed-controller", action="append", metavar="SPEC",
                     dest="seed_controllers", help="a controller to put in the initial "
                     "population: a NAME in FILE, or any SPEC (OTHER.gp:NAME, RUNDIR, "
                     "RUNDIR@GEN[:NAME]); repeat it for several")
    run.add_argument("--out", metavar="DIR", help="the run directory, new or empty "
                     "(default runs/CREATURE-GENOME-seedSEED, or the first free "
                     "...-2, -3, ... if that exists; the directory used is printed)")
    run.add_argument("--resume", metavar="DIR", help="continue the run in DIR; with "
                     "--generations N, extend a finished run to N generations")
    run.add_argument("--seconds", type=seconds_arg, metavar="S",
                     help="simulated seconds per evaluation (default: the creature's "
                          "duration, 10 s)")
    run.add_argument("--every", type=seconds_arg, metavar="S",
                     help="control period of random individuals: trees read their sensors "
                          "every S seconds, sequences play one op-code per S seconds "
                          f"(default: {GENOME_DEFAULTS['tree']['every']} s for trees, "
                          f"{GENOME_DEFAULTS['sequence']['every']} s for sequences; a period below "
                          "1/120 s reads every physics step)")
    ga = p.add_argument_group("genetic algorithm")
    ga.add_argument("--crossover-rate", type=_probability, metavar="P",
                    help="probability that a pair is crossed (default: "
                         f"{GENOME_DEFAULTS['tree']['crossover_rate']} for trees, "
                         f"{GENOME_DEFAULTS['sequence']['crossover_rate']} for sequences)")
    ga.add_argument("--mutation-rate", type=_probability, metavar="P",
                    help="probability that a crossed child is also mutated; uncrossed "
                         "children are always mutated (default: "
                         f"{GENOME_DEFAULTS['tree']['mutation_rate']} for trees, "
                         f"{GENOME_DEFAULTS['sequence']['mutation_rate']} for sequences)")
    ga.add_argument("--p-mut", type=_probability, metavar="P",
                    help=f"per-node mutation probability of trees (default {d.p_mut})")
    ga.add_argument("--tournament", type=_integer(1), metavar="K",
                    help=f"tournament size (default {d.tournament})")
    ga.add_argument("--elitism", type=_integer(0), metavar="N",
                    help=f"best individuals copied unchanged (default {d.elitism})")
    ga.add_argument("--max-depth", type=_integer(1), metavar="N",
                    help=f"deepest tree, in nodes (default {d.max_depth})")
    ga.add_argument("--max-size", type=_integer(1), metavar="N",
                    help=f"most nodes per tree (default {d.max_size})")
    ga.add_argument("--max-length", type=_integer(1), metavar="N",
                    help=f"longest sequence (default {d.max_length})")
    ga.add_argument("--init-min-depth", type=_integer(1), metavar="N",
                    help=f"ramped half-and-half from this depth (default {d.init_min_depth})")
    ga.add_argument("--init-max-depth", type=_integer(1), metavar="N",
                    help="... to this depth (default "
                         f"{GENOME_DEFAULTS['tree']['init_max_depth']})")
    ga.add_argument("--init-length", type=_integer(1), metavar="N",
                    help=f"initial sequences have 1..N op-codes (default {d.init_length})")
    on = {True: "on", False: "off"}
    ga.add_argument("--root-crossover", action=argparse.BooleanOptionalAction, default=None,
                    help="trees may also be cut above the root, exchanging a whole tree "
                         f"(default {on[GENOME_DEFAULTS['tree']['root_crossover']]}; the "
                         "chapter: off)")
    ga.add_argument("--shared-cuts", action=argparse.BooleanOptionalAction, default=None,
                    help="draw mom's cut among the types dad has too, instead of giving up "
                         f"when dad has none (default {on[d.shared_cuts]}; the chapter: off)")
    ga.add_argument("--across-components", action=argparse.BooleanOptionalAction,
                    default=None, help="a tree may take its subtree from any of the other "
                    "parent's trees, not only the same component's "
                    f"(default {on[GENOME_DEFAULTS['tree']['across_components']]}; the "
                    "chapter: off)")
    ga.add_argument("--internal-cuts", type=_internal, metavar="P|uniform",
                    help="cut above an internal node with probability P, else above a leaf "
                         "(Koza: 0.9); uniform: any edge alike (default "
                         f"{'uniform' if d.internal_cuts is None else d.internal_cuts}; the "
                         "chapter: uniform)")
    copies = ga.add_mutually_exclusive_group()
    copies.add_argument("--no-copies", action="store_const", const=True, dest="no_copies",
                        help="redraw a mutation that changed nothing (up to 8 times) and "
                             "mutate a crossed child identical to a parent, so offspring "
                             "are not plain copies (default: --no-copies for sequences, "
                             "--allow-copies for trees)")
    copies.add_argument("--allow-copies", action="store_const", const=False,
                        dest="no_copies", help="the chapter's way: keep what mutation and "
                        "crossover give, copies included")
    ga.add_argument("--distinct-elites", action=argparse.BooleanOptionalAction,
                    default=None, help="elitism keeps distinct genotypes (default "
                    f"{on[d.distinct_elites]}; the chapter: off)")
    ga.add_argument("--evolve-every", action=argparse.BooleanOptionalAction, default=None,
                    help="each individual carries its own control period (0.025 to 0.8 s, "
                         "doubling), drawn at random and moved a step by one mutation in "
                         "five (default: "
                         + ", ".join(f"{on[GENOME_DEFAULTS[g]['evolve_every']]} for {g}s"
                                     for g in ("tree", "sequence")) + "; the chapter: off)")
    ga.add_argument("--every-spread", action=argparse.BooleanOptionalAction, default=None,
                    help="with --evolve-every, random individuals draw their period from "
                         "the whole ladder; --no-every-spread starts them all at --every "
                         f"(default {on[d.every_spread]})")
    ga.add_argument("--chapter", action="store_true",
                    help="the seed chapter's exact operators: no root crossover, no shared "
                         "cuts, uniform cuts, copies allowed, elites may repeat, a fixed "
                         "control period (options "
                         "given beside it still apply)")
    ex = p.add_argument_group("execution (does not change the result)")
    ex.add_argument("--workers", type=_integer(1), metavar="N",
                    help="processes of the pool (default: the usable CPUs; 1 evaluates in "
                         "this process)")
    ex.add_argument("--executor", type=executor_arg, metavar="process|dask://HOST:PORT",
                    help="where evaluations run (default process)")
    ex.add_argument("-q", "--quiet", action="store_true", help="print nothing (for scripts)")
    p.set_defaults(func=_cmd_evolve, _parser=p)


def _flags(err: ValueError) -> str:
    """An option error with the options spelled as command-line flags."""
    from gpdsl.evolution.options import OptionError

    if isinstance(err, OptionError):
        return err.spelled(lambda key: OPTION_FLAGS[key])
    return str(err)


def _given(args: argparse.Namespace) -> dict[str, Any]:
    from gpdsl.evolution.options import CHAPTER

    given = {k: getattr(args, k) for k in OPTION_FLAGS if getattr(args, k, None) is not None}
    if given.get("internal_cuts") == "uniform":
        given["internal_cuts"] = None
    if getattr(args, "chapter", False):
        given = {**CHAPTER, **given}
    return given


def _check_resume(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    """Whatever is given with --resume must agree with the run."""
    from gpdsl.evolution import rundir as R

    root = Path(args.resume)
    run = R.read_run(root)
    if args.out is not None:
        parser.error("--resume DIR continues the run in DIR; --out does not apply")
    for key, value in _given(args).items():
        if key == "generations":
            continue
        if run["options"].get(key) != value:
            parser.error(f"{OPTION_FLAGS[key]} {value} differs from the run's "
                         f"{run['options'].get(key)!r}; a resumed run keeps its options")
    if args.creature is not None and args.creature != run["creature"]:
        parser.error(f"--creature {args.creature} differs from the run's {run['creature']!r}")
    if args.genome is not None and args.genome != run["genome"]:
        parser.error(f"--genome {args.genome} differs from the run's {run['genome']!r}")
    if args.seed_controllers is not None and args.seed_controllers != run["seed_controllers"]:
        parser.error("--seed-controller differs from the run's "
                     f"{', '.join(run['seed_controllers']) or 'none'}")
    if args.file is not None:
        try:
            text = Path(args.file).read_bytes()
        except OSError as err:
            raise R.RunError(f"cannot read: {err.strerror or err}", args.file, 0, 0) from None
        if text != (root / "source.gp").read_bytes():
            raise R.RunError(f"differs from the program the run was started with "
                             f"({root / 'source.gp'})", args.file, 0, 0)


def _interrupted(target: Path) -> int:
    """Ctrl-C: one line that says how to go on (the CLI adds nothing)."""
    from gpdsl.evolution import rundir as R

    if R.is_run(target):
        print(f"interrupted; continue with: gpdsl evolve --resume {target}", file=sys.stderr)
    else:
        print("interrupted before the run directory was written", file=sys.stderr)
    return 130


def _only_creature(path: str) -> str:
    """``--creature``'s default: the file's only creature (a located error otherwise)."""
    from gpdsl.errors import DslError
    from gpdsl.syntax.parser import load
    from gpdsl.types import check

    module = check(load(path))
    names = [c.name for c in module.creatures]
    if len(names) == 1:
        return names[0]
    listing = ", ".join(f"'{n}'" for n in names) or "none"
    raise DslError(f"{len(names)} creatures to choose from ({listing}); name one with "
                   "--creature NAME", path, 0, 0)


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _seeds(file: str, specs: list[str] | None, creature: str) -> list[Any]:
    """Each ``--seed-controller``: a name declared in FILE stays a name (run.json
    records it); any other SPEC is resolved to its declaration, which must be
    written for a creature of the same name and shape."""
    from gpdsl.evolution.spec import PathError, resolve
    from gpdsl.syntax.parser import load

    if not specs:
        return []
    module = load(file)
    out: list[Any] = []
    for spec in specs:
        if spec.isidentifier() and (module.find(spec) is not None or not Path(spec).exists()):
            out.append(spec)
            continue
        target = resolve(spec)
        if target.run is None and _same_file(target.path, file):
            out.append(target.controller.name)  # FILE:NAME of FILE itself is a name
            continue
        mine = module.creature(creature)
        if target.creature.name != creature or (mine is not None and target.creature != mine):
            raise PathError(f"{target.kind} '{target.controller.name}' is written for "
                            f"creature '{target.creature.name}' of {target.path}, which is "
                            f"not the creature '{creature}' of {file}", spec)
        out.append(target.controller)
    return out


def _cmd_evolve(args: argparse.Namespace) -> int:
    parser: argparse.ArgumentParser = args._parser
    if args.workers is not None and args.executor not in (None, "process"):
        parser.error("--workers sizes the process pool; a Dask cluster has its own workers")
    from gpdsl.evolution.engine import default_out, evolve, resume
    from gpdsl.evolution.options import Options

    progress = not args.quiet
    if args.resume is not None:
        _check_resume(args, parser)
        target = Path(args.resume)
        _say(args, f"continuing {target}")
        try:
            result = resume(target, generations=args.generations, workers=args.workers,
                            executor=args.executor, progress=progress)
        except KeyboardInterrupt:
            return _interrupted(target)
        return _finish(result, args, target)
    if args.file is None:
        parser.error("FILE required (or --resume DIR)")
    creature = args.creature if args.creature is not None else _only_creature(args.file)
    genome = args.genome or "tree"
    given = _given(args)
    if "elitism" not in given and "population" in given \
            and Options().elitism >= given["population"]:
        # The default elitism (2) must not make a tiny population an error; say so.
        given["elitism"] = given["population"] - 1
        _say(args, f"note: --elitism {given['elitism']} for a population of "
                   f"{given['population']} (the default {Options().elitism} would keep "
                   "every individual)")
    try:
        options = Options(**given)
    except ValueError as err:
        parser.error(_flags(err))
    seeds = _seeds(args.file, args.seed_controllers, creature)
    wanted = default_out(creature, genome, options.seed, numbered=False)
    target = Path(args.out) if args.out is not None else default_out(
        creature, genome, options.seed)
    if args.out is None and target != wanted:
        _say(args, f"writing {target} ({wanted} holds an earlier run)")
    else:
        _say(args, f"writing {target}")
    try:
        result = evolve(args.file, creature, genome, seed_controllers=seeds, out=target,
                        workers=args.workers, executor=args.executor, progress=progress,
                        options=options)
    except ValueError as err:  # e.g. more seed controllers than the population holds
        if target.exists():
            raise
        parser.error(_flags(err))
    except KeyboardInterrupt:
        return _interrupted(target)
    return _finish(result, args, target)


def _say(args: argparse.Namespace, text: str) -> None:
    if not args.quiet:
        print(text, file=sys.stderr)


def _finish(result: Any, args: argparse.Namespace, target: Path) -> int:
    if args.quiet:
        return 0
    from gpdsl.console import cm

    n = result.generations
    span = "0" if n == 1 else f"0–{n - 1}"
    print(f"best: {cm(result.best_fitness)} cm by {result.best_name} in generation "
          f"{result.best_generation} (of {span}): {target / 'best.gp'}")
    steps = [(f"gpdsl play {target}", f"watch it: {target}-best.html and .gif"),
             (f"gpdsl report {target}", f"charts, program, player: {target / 'report.html'}")]
    if n > 1:
        steps.append((f"gpdsl diff {target}@0 {target}@{n - 1}", "what evolution changed"))
    steps.append((f"gpdsl evolve --resume {target} --generations {2 * n}",
                  "evolve it further"))
    width = max(len(command) for command, _ in steps)
    print("next:")
    for command, why in steps:
        print(f"  {command.ljust(width)}  # {why}")
    return 0
