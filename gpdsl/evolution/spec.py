"""SPECs: how every command names one controller (``run``, ``play``, ``diff``,
``report`` and ``evolve --seed-controller`` alike).

A SPEC is one of

* ``FILE`` — the file's only controller (or sequence);
* ``FILE:NAME`` — the controller or sequence ``NAME`` of ``FILE``;
* ``RUNDIR`` — a run's best controller so far (``best.gp``);
* ``RUNDIR@GEN`` — the best individual of generation ``GEN``;
* ``RUNDIR@GEN:NAME`` — the individual ``NAME`` of generation ``GEN``.

A path is a run directory when it is a directory with a ``run.json``.
:func:`resolve` turns any SPEC into a :class:`Target`; a name that resolves to
nothing is reported at the text the user typed, with the names that exist (and
the closest one). It lives in the evolution stage because a SPEC may name a run
directory (read through :mod:`gpdsl.evolution.rundir`: strict JSON, gpdsl source
parsed with :func:`gpdsl.parse`, nothing eval'ed), and ``evolve`` takes SPECs too.
"""

from __future__ import annotations

import difflib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gpdsl.errors import DslError
from gpdsl.syntax import ast as A

__all__ = ["PathError", "RunSpec", "Target", "resolve", "split_spec", "resolve_spec",
           "unknown", "run_seconds", "SPEC_HELP"]

#: One sentence for every command's --help.
SPEC_HELP = ("SPEC is FILE (its only controller), FILE:NAME, a run directory RUNDIR (its "
             "best), RUNDIR@GEN (the best of generation GEN) or RUNDIR@GEN:NAME")


class PathError(DslError):
    """A mistake about a file or a directory as a whole (no line to point at):
    rendered ``PATH: error: MESSAGE`` rather than with a ``:0:0`` location."""


@dataclass(frozen=True, slots=True)
class RunSpec:
    rundir: str
    generation: int | None = None
    name: str | None = None

    def __str__(self) -> str:
        out = self.rundir
        if self.generation is not None:
            out += f"@{self.generation}"
        if self.name is not None:
            out += f":{self.name}"
        return out


def _is_run(path: str) -> bool:
    return os.path.isdir(path) and os.path.isfile(os.path.join(path, "run.json"))


def split_spec(spec: str) -> RunSpec | None:
    """The run spec ``spec`` stands for, or None when it names no run directory."""
    if _is_run(spec):
        return RunSpec(spec)
    base, at, rest = spec.rpartition("@")
    if not at or not _is_run(base):
        if os.path.isdir(spec):
            raise PathError("not a gpdsl run directory (it has no run.json)", spec)
        return None
    gen_text, colon, name = rest.partition(":")
    if not gen_text.isdigit():
        raise PathError(f"expected RUNDIR@GEN or RUNDIR@GEN:NAME with GEN a generation "
                       f"number, found '@{rest}'", spec)
    if colon and not name:
        raise PathError("empty individual name after ':'", spec)
    return RunSpec(base, int(gen_text), name if colon else None)


def resolve_spec(rs: RunSpec) -> tuple[A.Module, A.Creature, A.Controller | A.Sequence, float]:
    """(module, creature, controller, recorded fitness) for a run spec; the module
    holds both the creature and the controller, already type-checked."""
    from gpdsl.evolution.manifest import verified_checkpoint
    from gpdsl.evolution.rundir import best_of, load_generation, read_run

    run = read_run(Path(rs.rundir))
    # What the checkpoint vouches for is checked before anything is replayed,
    # as gpdsl.Run and --resume do: a damaged run is said, not played.
    verified_checkpoint(Path(rs.rundir), rs.rundir)
    if rs.generation is not None:
        _has_generation(rs)
    if rs.generation is None and rs.name is None:
        module, member = best_of(rs.rundir)
    elif rs.name is None:
        module, member = best_of(rs.rundir, rs.generation)
    else:
        assert rs.generation is not None
        module, members = load_generation(rs.rundir, rs.generation)
        found = [m for m in members if m.name == rs.name]
        if not found:
            close = difflib.get_close_matches(rs.name, [m.name for m in members], n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise PathError(f"no individual '{rs.name}' in generation {rs.generation}{hint} "
                            f"(it has {len(members)}: {_listing(members)})", str(rs))
        member = found[0]
    creature = module.creature(member.genotype.creature) or module.creature(run["creature"])
    if creature is None:
        raise PathError(f"no creature '{member.genotype.creature}' for {member.name}",
                       str(rs))
    return module, creature, member.genotype, member.fitness


@dataclass(frozen=True, slots=True)
class Target:
    """What a SPEC names: a checked controller with its creature."""

    spec: str  # as the user typed it
    module: A.Module  # holds both the creature and the controller
    creature: A.Creature
    controller: A.Controller | A.Sequence
    path: str  # the FILE, or the run directory
    run: RunSpec | None = None
    fitness: float | None = None  # as recorded in the run directory

    @property
    def kind(self) -> str:
        return "sequence" if isinstance(self.controller, A.Sequence) else "controller"

    @property
    def seconds(self) -> float | None:
        """The evaluation time of the run it came from (None: the creature's)."""
        return run_seconds(self.run.rundir) if self.run is not None else None

    def __str__(self) -> str:
        return self.spec


def _listing(decls: Any, most: int = 6) -> str:
    """Names for a message: the first few, then how many more."""
    names = [f"'{d.name}'" for d in decls]
    if len(names) > most:
        return ", ".join(names[:most - 1]) + f", ... ({len(names) - most + 1} more)"
    return ", ".join(names) or "none"


def _has_generation(rs: RunSpec) -> None:
    """A clear error, at the SPEC, for a generation the run does not have."""
    from gpdsl.evolution.rundir import population_path

    assert rs.generation is not None
    if population_path(Path(rs.rundir), rs.generation).is_file():
        return
    folder = Path(rs.rundir) / "population"
    done = sorted(int(p.stem[4:]) for p in folder.glob("gen-*.gp") if p.stem[4:].isdigit())
    have = ("no finished generation yet" if not done else
            f"it has generation {done[0]}" if len(done) == 1 else
            f"it has generations {done[0]}–{done[-1]}")
    raise PathError(f"no generation {rs.generation} in {rs.rundir} ({have})", str(rs))


def unknown(name: str, kind: str, candidates: Any, where: str, typed: str) -> PathError:
    names = [d.name for d in candidates]
    close = difflib.get_close_matches(name, names, n=1)
    hint = f"; did you mean '{close[0]}'?" if close else ""
    return PathError(f"no {kind} '{name}' in {where}{hint} ({kind}s there: "
                     f"{_listing(candidates)})", typed)


def resolve(spec: str, *, controller: str | None = None, creature: str | None = None
            ) -> Target:
    """The controller a SPEC names. ``controller`` (``--controller NAME``) names it
    inside a FILE or a generation when the SPEC does not. ``creature``
    (``--creature NAME``, or ``FILE:NAME`` for one in another file) picks among a
    FILE's controllers, or plays the controller on another creature whose active
    components it fits (a body of the same shape with other masses, lengths or
    springs). Raises a located :class:`~gpdsl.errors.DslError`."""
    if creature is not None and ":" in creature:
        elsewhere = _foreign_creature(creature)
        target = resolve(spec, controller=controller)
        try:
            return _played_on(target, elsewhere, creature)
        except DslError as err:
            decl = target.controller
            raise DslError(f"{'sequence' if isinstance(decl, A.Sequence) else 'controller'} "
                           f"'{decl.name}' does not fit creature '{elsewhere.name}': "
                           f"{err.message}", creature, 0, 0) from None
    run = split_spec(spec)
    if run is not None:
        if controller is not None:
            if run.name is not None:
                raise PathError("this names an individual already; drop --controller", spec)
            if run.generation is None:
                raise PathError("--controller with a run directory needs a generation: "
                                "RUNDIR@GEN --controller NAME (or RUNDIR@GEN:NAME)", spec)
            run = RunSpec(run.rundir, run.generation, controller)
        module, body, decl, fitness = resolve_spec(run)
        if creature is not None and creature != body.name:
            raise PathError(f"this run is for creature '{body.name}', not '{creature}'; "
                            f"to play it on another body, give --creature FILE:{creature}",
                            spec)
        return Target(spec, module, body, decl, run.rundir, run, fitness)
    from gpdsl.syntax.parser import load
    from gpdsl.types import check

    path, name, typed = spec, controller, f"--controller {controller}"
    if not os.path.exists(spec) and ":" in spec:
        path, _, name = spec.rpartition(":")
        typed = spec
        if not name:
            raise PathError("empty controller name after ':'", spec)
        if controller is not None and controller != name:
            raise PathError(f"the controller is named twice ('{name}' here, '{controller}' "
                            "by --controller)", spec)
    if os.path.isdir(path):
        raise PathError("not a gpdsl run directory (it has no run.json)", path)
    module = check(load(path))
    ctls = module.controllers
    if creature is not None:
        if module.creature(creature) is None:
            raise unknown(creature, "creature", module.creatures, path,
                           f"--creature {creature}")
        ctls = tuple(c for c in ctls if c.creature == creature)
    if name is None:
        if len(ctls) != 1:
            what = f" for '{creature}'" if creature is not None else ""
            hint = f"{path}:NAME"
            from gpdsl.evolution.rundir import is_run

            # A population file of a run: its individuals are best named through
            # the run directory, as RUNDIR@GEN:NAME (or RUNDIR@GEN for the best).
            pop = Path(path).parent
            if pop.name == "population" and is_run(pop.parent) and \
                    Path(path).stem[4:].isdigit():
                hint += f", or use {pop.parent}@{int(Path(path).stem[4:])}[:NAME]"
            raise PathError(f"{len(ctls)} controllers{what} to choose from "
                            f"({_listing(ctls)}); name one as {hint}", path)
        decl = ctls[0]
    else:
        found = module.find(name)
        if not isinstance(found, (A.Controller, A.Sequence)):
            if isinstance(found, A.Creature):
                raise PathError(f"'{name}' is a creature, not a controller; controllers "
                                f"there: {_listing(module.controllers)}", typed)
            raise unknown(name, "controller", module.controllers, path, typed)
        decl = found
    own = module.creature(decl.creature)
    assert own is not None  # the checker resolved the controller's creature
    target = Target(spec, module, own, decl, path)
    if creature is not None and decl.creature != creature:
        other = module.creature(creature)
        assert other is not None  # looked up above
        try:
            return _played_on(target, other, creature)
        except DslError as err:
            raise DslError.at(
                f"{'sequence' if isinstance(decl, A.Sequence) else 'controller'} "
                f"'{decl.name}' is written for creature '{decl.creature}', not "
                f"'{creature}', and does not fit it: {err.message}", decl.pos,
                module.filename, module.source) from None
    return target


def _foreign_creature(typed: str) -> A.Creature:
    """``FILE:NAME``'s creature (``--creature FILE:NAME``)."""
    from gpdsl.syntax.parser import load
    from gpdsl.types import check

    path, _, name = typed.rpartition(":")
    module = check(load(path))
    found = module.creature(name)
    if found is None:
        raise unknown(name, "creature", module.creatures, path, f"--creature {typed}")
    return found


def _played_on(target: Target, other: A.Creature, typed: str) -> Target:
    """``target``'s controller played on ``other``, a creature whose active
    components it fits (a :class:`DslError` says why not)."""
    import dataclasses

    from gpdsl.types import check_controller

    decl = target.controller
    if isinstance(decl, A.Sequence):
        table = A.OpTable.of(other)
        if table != decl.table:
            raise DslError(f"its op-codes would mean other commands on '{other.name}' (its "
                           "active components differ, or come in another order)", typed, 0, 0)
        moved: A.Controller | A.Sequence = A.Sequence(
            decl.name, other.name, table, decl.codes, decl.every)
    else:
        moved = dataclasses.replace(decl, creature=other.name, leading=())
    try:
        check_controller(moved, other)
    except DslError as err:
        raise DslError(err.message, typed, 0, 0) from None
    return Target(target.spec, A.Module((other, moved)), other, moved, target.path,
                  target.run, None)


def run_seconds(rundir: str) -> float | None:
    """The evaluation time the run used (None: the creature's own duration)."""
    from gpdsl.evolution.rundir import read_run

    value = read_run(Path(rundir)).get("options", {}).get("seconds")
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) \
        else None
