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

Faults of the machine during a run (a full disk, a folder that turned
read-only, worker processes that keep dying, a lost Dask scheduler) are one
line saying what happened and what to do, then ``continue with: gpdsl evolve
--resume DIR`` (exit 1); the run's checkpoint is the last one written, so the
resumed run ends as an unbroken one would. Ctrl-C (exit 130) and SIGTERM (exit
143) stop the run and say the same. ``--workers`` beyond what a generation can
use (its individuals, the usable CPUs) is lowered, with a note.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
import tempfile
from collections.abc import Callable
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
    "every_spread": "--every-spread", "clock": "--clock", "islands": "--islands",
    "migration_interval": "--migration-interval", "migrants": "--migrants",
    "lets": "--lets", "archive_parents": "--archive-parents",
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
    run.add_argument("--repair", action="store_true",
                     help="with --resume: first recompute, from the run's seed, the files "
                          "that differ from what the checkpoint records, then continue")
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
    ga.add_argument("--clock", action=argparse.BooleanOptionalAction, default=None,
                    help="random trees may read the clock time, seconds since the start, "
                         "beside the sensors (default "
                         f"{on[GENOME_DEFAULTS['tree']['clock']]}; the chapter: off)")
    ga.add_argument("--lets", action=argparse.BooleanOptionalAction, default=None,
                    help="trees may name shared subexpressions: mutation also names a "
                         "subtree (a let), inlines, or points a use at another let, and "
                         "crossover exchanges let bodies (default "
                         f"{on[GENOME_DEFAULTS['tree']['lets']]}; the chapter: off)")
    ga.add_argument("--islands", type=_integer(1), metavar="K",
                    help="breed the population as K islands that exchange their best "
                         f"every --migration-interval generations (default {d.islands}: "
                         "one population, as the chapter)")
    ga.add_argument("--migration-interval", type=_integer(1), metavar="N",
                    help="generations between migrations between islands (default "
                         f"{d.migration_interval})")
    ga.add_argument("--migrants", type=_integer(1), metavar="N",
                    help="the best individuals each island sends to the next at a "
                         f"migration (default {d.migrants})")
    ga.add_argument("--archive-parents", type=_probability, metavar="P",
                    help="keep the fittest individual of each cell of a grid over two "
                         "behaviour measures (height of the centre of mass, share of bones "
                         "on the floor) and draw each parent from it with probability P: "
                         "stepping stones (needs the qd extra, pyribs; default "
                         f"{d.archive_parents}: the chapter's tournaments only)")
    ga.add_argument("--chapter", action="store_true",
                    help="the seed chapter's operators, and only those (the chapter gives "
                         "no population, selection, rates or limits): no root crossover, no "
                         "shared cuts, uniform cuts, copies allowed, elites may repeat, a "
                         "fixed control period, no clock, no lets, one population, no "
                         "archive (options given beside it still apply)")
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


def _check_resume(args: argparse.Namespace, parser: argparse.ArgumentParser
                  ) -> dict[str, Any]:
    """Whatever is given with --resume must agree with the run, whose checkpoint
    must make sense and whose directory must be writable (an OSError otherwise,
    which :func:`_cmd_evolve` says in one line). Returns its run.json."""
    from gpdsl.evolution import rundir as R
    from gpdsl.evolution.options import UNUSED

    root = Path(args.resume)
    run = R.read_run(root)
    if args.out is not None:
        parser.error("--resume DIR continues the run in DIR; --out does not apply")
    for key, value in _given(args).items():
        if key == "generations":
            continue
        if key not in run["options"] and key in UNUSED.get(run["genome"], ()):
            parser.error(f"{OPTION_FLAGS[key]} does not apply to a {run['genome']} run")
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
    checkpoint = R.read_checkpoint(root)
    if checkpoint is not None and checkpoint["generation"] < 0:
        raise R.RunError(f"'generation' is {checkpoint['generation']}, not a finished "
                         "generation (0 or more); the checkpoint is damaged",
                         str(root / "checkpoint.json"), 0, 0)
    _probe(root)
    return run


def _probe(folder: Path) -> None:
    """Raise the OSError that writing in ``folder`` would meet (read-only, full)."""
    from gpdsl.files import TMP_PREFIX

    fd, name = tempfile.mkstemp(dir=folder, prefix=TMP_PREFIX, suffix=".probe")
    os.close(fd)
    try:
        os.unlink(name)
    except FileNotFoundError:  # pragma: no cover - removed by a run's clean-up
        pass


def _check_out_folder(target: Path) -> None:
    """``--out`` must be able to become a folder: no file on the way to it, and a
    writable folder to make it in (an OSError otherwise)."""
    from gpdsl.evolution import rundir as R

    for parent in target.parents:  # the nearest first
        if parent.is_dir():
            _probe(parent)
            return
        if parent.exists() or parent.is_symlink():
            raise R.RunError(f"{parent} is a file, not a folder; choose another --out",
                             str(target), 0, 0)


def _resume_command(target: Path, args: argparse.Namespace) -> str:
    words = ["gpdsl", "evolve", "--resume", shlex.quote(str(target))]
    if args.executor not in (None, "process"):
        words += ["--executor", args.executor]
    return " ".join(words)


def _interrupted(target: Path, args: argparse.Namespace,
                 err: BaseException | None = None) -> int:
    """Ctrl-C or SIGTERM: one line that says how to go on (the CLI adds nothing);
    130 or 143."""
    from gpdsl.console import EXIT_INTERRUPTED, exit_code, interruption
    from gpdsl.evolution import rundir as R

    word = interruption(err) if err is not None else "interrupted"
    if R.is_run(target):
        print(f"{word}; continue with: {_resume_command(target, args)}", file=sys.stderr)
    else:
        print(f"{word} before the run directory was written", file=sys.stderr)
    return exit_code(err) if err is not None else EXIT_INTERRUPTED


def _fault(target: Path, args: argparse.Namespace, what: str, fix: str) -> int:
    """A fault of the machine: one line, what happened and what to do; exit 1."""
    from gpdsl.console import fault_line
    from gpdsl.evolution import rundir as R

    if R.is_run(target):
        line = fault_line(what, fix, f"continue with: {_resume_command(target, args)}")
    elif args.resume is None:
        line = fault_line(what, f"choose another --out, or {fix}", "run the command again")
    else:
        line = fault_line(what, fix, "run the command again")
    print(line, file=sys.stderr)
    return 1


def _guarded(target: Path, args: argparse.Namespace, run: Callable[[], Any]) -> Any:
    """``run()``'s result, or the exit code of what stopped it (an interrupt, a
    fault: each said in one line)."""
    from gpdsl.console import check_stop, interrupts_deferred, os_fault, quiet_notices
    from gpdsl.evolution.executors import EvaluationError

    try:
        with quiet_notices(args.quiet), interrupts_deferred():
            result = run()
            check_stop()  # an interrupt swallowed after the last evaluation
            return result
    except KeyboardInterrupt as err:
        return _interrupted(target, args, err)
    except EvaluationError as err:
        return _fault(target, args, err.what, err.fix)
    except OSError as err:
        return _fault(target, args, *os_fault(err, target))


def _workers(args: argparse.Namespace, population: Any) -> int | None:
    """``--workers``, lowered (with a note) to what a generation can use."""
    from gpdsl.evolution.executors import pool_size

    if args.workers is None or not isinstance(population, int) or population < 1 \
            or args.executor not in (None, "process"):
        return args.workers
    n, why = pool_size(args.workers, population)
    if why is not None:
        _say(args, f"note: --workers {args.workers}: using {n} ({why})")
    return n


def _program(path: str) -> Any:
    """FILE, read and checked once for everything ``evolve`` needs of it. A
    ``FILE:NAME`` (a SPEC, not a program) is told apart from a missing file."""
    from gpdsl.evolution.spec import PathError
    from gpdsl.syntax.parser import load
    from gpdsl.types import check

    if not os.path.exists(path) and ":" in path:
        head, _, tail = path.rpartition(":")
        if os.path.isfile(head):
            raise PathError(f"evolve takes the program FILE itself; to evolve for creature "
                            f"'{tail}' write: gpdsl evolve {head} --creature {tail} (and to "
                            f"start from a controller: --seed-controller {path})", path)
    return check(load(path))


def _creature(module: Any, name: str | None) -> str:
    """The creature to evolve for: ``--creature NAME`` (reported where it was typed
    when FILE has no such creature, with the closest name), else FILE's only one."""
    from gpdsl.errors import DslError
    from gpdsl.evolution.spec import unknown
    from gpdsl.syntax import ast as A

    path = module.filename
    if name is not None:
        # A controller's name is left to the engine, which says what it is instead.
        if module.creature(name) is None and not isinstance(module.find(name),
                                                            (A.Controller, A.Sequence)):
            raise unknown(name, "creature", module.creatures, path, f"--creature {name}")
        return name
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


def _seeds(module: Any, specs: list[str] | None, creature: str) -> list[Any]:
    """Each ``--seed-controller``: a name declared in FILE stays a name (run.json
    records it); any other SPEC is resolved to its declaration, which must be
    written for a creature of the same name and shape."""
    from gpdsl.evolution.spec import PathError, resolve, unknown

    if not specs:
        return []
    file = module.filename
    out: list[Any] = []
    for spec in specs:
        if spec.isidentifier() and (module.find(spec) is not None or not Path(spec).exists()):
            if module.find(spec) is None:
                raise unknown(spec, "controller", module.controllers, file,
                              f"--seed-controller {spec}")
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
    from gpdsl.evolution.options import UNUSED, Options

    progress = not args.quiet
    if args.repair and args.resume is None:
        parser.error("--repair goes with --resume DIR")
    if args.resume is not None:
        target = Path(args.resume)
        from gpdsl.evolution.engine import finish_creation

        # A kill after the new directory was written but before it was renamed
        # into place: finish that first, so the run is there to resume.
        _guarded(target, args, lambda: finish_creation(target))
        checked = _guarded(target, args, lambda: _check_resume(args, parser))
        if isinstance(checked, int):
            return checked
        workers = _workers(args, checked["options"].get("population"))
        if args.repair:
            from gpdsl.evolution.repair import repair

            fixed = _guarded(target, args, lambda: repair(
                target, workers=workers, executor=args.executor, progress=progress))
            if isinstance(fixed, int):
                return fixed
            for f in fixed:
                _say(args, f"repaired {target / f.path} ({f.problem})")
            if not fixed:
                _say(args, "nothing to repair: every file is what its checkpoint records")
        done = _finished(target)
        total = args.generations or checked["options"].get("generations")
        if done is not None and isinstance(total, int) and done + 1 >= total:
            _say(args, f"{target} has finished all {done + 1} generations; evolve it further "
                       f"with: gpdsl evolve --resume {target} --generations {2 * (done + 1)}")
        else:
            _say(args, f"continuing {target}")
        result = _guarded(target, args, lambda: resume(
            target, generations=args.generations, workers=workers, executor=args.executor,
            progress=progress))
        if isinstance(result, int):
            return result
        return _finish(result, args, target)
    if args.file is None:
        parser.error("FILE required (or --resume DIR)")
    program = _program(args.file)
    creature = _creature(program, args.creature)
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
    # --chapter brings tree options along; only what the user typed is noted.
    typed = [OPTION_FLAGS[k] for k in given
             if k in UNUSED[genome] and getattr(args, k, None) is not None]
    if typed:
        one = len(typed) == 1
        _say(args, f"note: {', '.join(typed)} {'does' if one else 'do'} not apply to a "
                   f"{genome} run and {'is' if one else 'are'} not recorded in its run.json")
    seeds = _seeds(program, args.seed_controllers, creature)
    # Every mistake in the program, its seeds and --out is found before the
    # directory is named as being written.
    from gpdsl.evolution.engine import check_out, prepare

    setup = prepare(program, creature, genome, seeds)
    wanted = default_out(creature, genome, options.seed, numbered=False)
    target = Path(args.out) if args.out is not None else default_out(
        creature, genome, options.seed)
    check_out(target)
    checked = _guarded(target, args, lambda: _check_out_folder(target))
    if isinstance(checked, int):
        return checked
    _warn(args, program, setup.creature)
    workers = _workers(args, options.population)
    if args.out is None and target != wanted:
        _say(args, f"writing {target} ({wanted} holds an earlier run)")
    else:
        _say(args, f"writing {target}")
    try:
        result = _guarded(target, args, lambda: evolve(
            program, creature, genome, seed_controllers=seeds, out=target,
            workers=workers, executor=args.executor, progress=progress, options=options))
    except ValueError as err:  # e.g. more seed controllers than the population holds
        if target.exists():
            raise
        parser.error(_flags(err))
    if isinstance(result, int):
        return result
    return _finish(result, args, target)


def _finished(target: Path) -> int | None:
    """The last generation the run's checkpoint vouches for (None: none yet)."""
    from gpdsl.evolution import rundir as R

    checkpoint = R.read_checkpoint(target)
    return None if checkpoint is None else int(checkpoint["generation"])


def _warn(args: argparse.Namespace, module: Any, creature: Any) -> None:
    """gpdsl check's warnings about the creature (a spring that cannot bend a
    joint, a creature nothing can move): evolution cannot fix those."""
    from gpdsl.lint import creature_warnings

    for w in creature_warnings(creature, module.filename, module.source):
        _say(args, w.render())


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
