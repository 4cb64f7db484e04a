"""The evolution engine: a generational GA over typed genotypes (seed chapter 6).

:func:`evolve` starts a run, :func:`resume` continues one; both write the run
directory described in :mod:`gpdsl.evolution.rundir` as they go.

**Determinism.** One ``numpy.random.Generator`` (PCG64, seeded with ``seed``)
makes every genetic decision, in the parent process, in the fixed order of
:mod:`gpdsl.evolution.breed`; evaluation is a pure function of (creature,
genotype, seconds) and its results are taken in submission order. So the same
file, options and seed give the same run whatever the executor and the number
of workers, and the run directory is byte-identical except ``timing.jsonl``.

**Checkpoints.** After every generation the engine writes, in this order, the
population, its lineage, ``generations.jsonl``, ``timing.jsonl``, ``best.gp``
(when it improved) and last ``checkpoint.json``: generation number, the
generator's ``bit_generator.state`` (a JSON dict; never a pickle), the best so
far and the manifest of every file it vouches for, with its size and SHA-256
(:mod:`gpdsl.evolution.manifest`). Each file is replaced atomically and its
folder flushed to disk, so whenever a run is killed (or the power goes) the
checkpoint names a generation whose files are complete; :func:`resume` checks
every file against the manifest before it writes anything, reloads that
population from its source text, restores the generator and redoes the
unfinished generation, which rewrites every file it had touched with the same
bytes. The resumed run therefore ends byte-identical to an uninterrupted one.
A file damaged since its checkpoint is an error naming it; :func:`repair
<gpdsl.evolution.repair.repair>` recomputes it from the run's seed.

**One writer.** A process that writes a run directory holds its lock
(:mod:`gpdsl.evolution.lock`) from the moment the directory is being created, or
from the start of a resume, to its end; a second writer is refused.

**Cache.** Identical genotypes are not simulated twice: results are remembered
by a 128-bit BLAKE2b digest of the canonical source (``gpdsl.format`` of the
genotype under a fixed name) for the genotypes of the last
:data:`CACHE_GENERATIONS` generations, which is where repeats come from
(elites, unchanged copies, crossovers without a compatible edge, mutations that
hit no node) and duplicates within a generation. Bounding it keeps memory flat
however long a run goes; the window is rebuilt from the population files on
resume, so hit counts are the same too.
"""

from __future__ import annotations

import collections
import concurrent.futures as cf
import dataclasses
import errno
import hashlib
import math
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from gpdsl.errors import DslError
from gpdsl.evolution import lock as L
from gpdsl.evolution import manifest as M
from gpdsl.evolution import rundir as R
from gpdsl.evolution.breed import (
    Individual, Tally, elite_order, genotype_size, initial_population, next_generation,
    normalise,
)
from gpdsl.evolution.executors import Evaluator, Result, open_evaluator
from gpdsl.evolution.options import GENOMES, Options
from gpdsl.evolution.progress import NullReporter, Reporter, RichReporter
from gpdsl.files import fsync_dir
from gpdsl.syntax import ast as A
from gpdsl.syntax.printer import format

if TYPE_CHECKING:
    from gpdsl.evolution.archive import Archive

__all__ = ["evolve", "resume", "finish_creation", "RunResult", "CACHE_GENERATIONS",
           "default_out", "prepare"]

#: Generations whose genotypes the evaluation cache remembers.
CACHE_GENERATIONS = 2

Genotype = A.Controller | A.Sequence
OnGeneration = Callable[[dict[str, Any]], None]


@dataclass(frozen=True, slots=True)
class RunResult:
    """What a finished (or already complete) run reports."""

    rundir: Path
    generations: int  # generations finished
    best_name: str
    best_generation: int
    best_fitness: float


@dataclass(frozen=True, slots=True)
class _Setup:
    source_text: str
    source_name: str
    creature: A.Creature
    genome: str
    seeds: tuple[Genotype, ...]
    #: Seeds that came from outside the program (another file, a run directory),
    #: kept in the run directory's ``seeds.gp`` so that it stays self-contained.
    foreign: tuple[Genotype, ...] = ()


def _digest(text: str) -> bytes:
    return hashlib.blake2b(text.encode("utf-8"), digest_size=16).digest()


def _names(decls: Iterable[Any]) -> str:
    return ", ".join(f"'{d.name}'" for d in decls) or "none"


def prepare(file: str | os.PathLike[str] | A.Module, creature: str | None, genome: str,
            seed_controllers: Iterable[str | Genotype] = ()) -> _Setup:
    """Read, check and resolve everything a run needs from its program, raising a
    located :class:`~gpdsl.errors.DslError` for any mistake, before anything is
    written. A seed is the name of a controller of the program, or a controller
    declaration from elsewhere (written for a creature of the same name and
    shape); those are renamed where their names would clash."""
    from gpdsl.syntax.parser import load
    from gpdsl.types import check

    if genome not in GENOMES:
        raise ValueError(f"genome must be 'tree' or 'sequence', found {genome!r}")
    module = file if isinstance(file, A.Module) else load(file)
    check(module)
    text = module.source if module.source is not None else format(module)
    filename = module.filename

    def error(message: str, pos: Any) -> DslError:
        return DslError.at(message, pos, filename, text)

    first = module.decls[0].pos if module.decls else None
    if creature is None:  # the file's only creature, as `gpdsl evolve FILE` takes it
        if len(module.creatures) != 1:
            raise error(f"{len(module.creatures)} creatures to choose from "
                        f"({_names(module.creatures)}); name one: evolve(FILE, 'NAME')",
                        first)
        creature = module.creatures[0].name
    body = module.find(creature)
    if not isinstance(body, A.Creature):
        what = "" if body is None else (
            f" ('{creature}' is a {'sequence' if isinstance(body, A.Sequence) else 'controller'}"
            ", not a creature)")
        raise error(f"no creature '{creature}' in this file{what}; creatures here: "
                    f"{_names(module.creatures)}", body.pos if body is not None else first)
    want = A.Controller if genome == "tree" else A.Sequence
    seeds: list[Genotype] = []
    foreign: list[Genotype] = []
    taken = {d.name for d in module.decls}
    for item in seed_controllers:
        if not isinstance(item, str):
            if item.creature != body.name:
                raise DslError(f"seed {_kind(item)} '{item.name}' is written for creature "
                               f"'{item.creature}', not '{body.name}'", filename, 0, 0)
            name, k = item.name, 1
            while name in taken:
                k += 1
                name = f"{item.name}_{k}"
            taken.add(name)
            item = dataclasses.replace(item, name=name)
            # Its components must be this creature's: a same-named creature of
            # another shape is a type error here, not a crash mid-run.
            from gpdsl.types import check_controller

            check_controller(item, body)
            if not isinstance(item, want):
                raise DslError(f"seed {_kind(item)} '{name}' is {_what(item)}, but --genome "
                               f"{genome} evolves {_what_genome(genome)}", filename, 0, 0)
            seeds.append(item)
            foreign.append(item)
            continue
        name = item
        decl = module.find(name)
        if not isinstance(decl, (A.Controller, A.Sequence)):
            what = "" if decl is None else f" ('{name}' is a creature)"
            raise error(f"no controller '{name}' in this file{what}; controllers here: "
                        f"{_names(module.controllers)}", decl.pos if decl else first)
        if decl.creature != body.name:
            raise error(f"seed {_kind(decl)} '{name}' is written for creature "
                        f"'{decl.creature}', not '{body.name}'", decl.pos)
        if not isinstance(decl, want):
            raise error(f"seed {_kind(decl)} '{name}' is {_what(decl)}, but --genome "
                        f"{genome} evolves {_what_genome(genome)}", decl.pos)
        seeds.append(decl)
    return _Setup(text, filename, body, genome, tuple(seeds), tuple(foreign))


def _kind(decl: Genotype) -> str:
    return "sequence" if isinstance(decl, A.Sequence) else "controller"


def _what(decl: Genotype) -> str:
    return ("a sequence of commands" if isinstance(decl, A.Sequence)
            else "a controller of expression trees")


def _what_genome(genome: str) -> str:
    return "expression trees" if genome == "tree" else "sequences of commands"


SEEDS_FILE = "seeds.gp"


def _seeds_text(setup: _Setup) -> str:
    """``seeds.gp``: the foreign seeds with the run's creature, checkable alone."""
    head = ("# Seed controllers of this run that came from outside source.gp "
            "(gpdsl evolve --seed-controller SPEC).\n")
    return head + format(A.Module((setup.creature, *setup.foreign)))


def _run_seeds(root: Path, run: dict[str, Any]) -> list[str | Genotype]:
    """The seeds a run was started with: names of source.gp, or declarations
    from its ``seeds.gp``."""
    path = root / SEEDS_FILE
    if not path.exists():
        return list(run["seed_controllers"])
    from gpdsl.syntax.parser import load
    from gpdsl.types import check

    module = check(load(path))
    out: list[str | Genotype] = []
    for name in run["seed_controllers"]:
        decl = module.find(name)
        out.append(decl if isinstance(decl, (A.Controller, A.Sequence)) else name)
    return out


def default_out(creature: str, genome: str, seed: int, root: Path = Path("runs"), *,
                numbered: bool = True) -> Path:
    """``runs/CREATURE-GENOME-seedSEED``, or (``numbered``) the first of ``...-2``,
    ``...-3``, ... that does not exist yet."""
    base = root / f"{creature}-{genome}-seed{seed}"
    if not numbered:
        return base
    path, k = base, 1
    while path.exists():
        k += 1
        path = base.with_name(f"{base.name}-{k}")
    return path


def check_out(out: Path) -> None:
    """A clear error for an ``--out`` that holds a run or anything else."""
    if R.is_run(out):
        raise R.RunError("already holds a gpdsl run; continue it with --resume "
                         f"{out}, or choose another --out", str(out), 0, 0)
    if out.exists() and not (out.is_dir() and not any(out.iterdir())):
        raise R.RunError("exists and is not a gpdsl run directory; choose another --out",
                         str(out), 0, 0)


def _create(out: Path, setup: _Setup, options: Options) -> L.RunLock:
    """Make the run directory with run.json and source.gp, all at once: built
    under a temporary name next to it, then renamed into place. Its lock is taken
    in the temporary folder and moves with it: the caller holds it. The folders
    of earlier attempts killed midway (``.gpdsl-tmp-NAME-*``) are removed."""
    from gpdsl import __version__

    out.parent.mkdir(parents=True, exist_ok=True)
    L.clean_stale_folders(out)
    tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=R.TMP_PREFIX + out.name + "-"))
    lock: L.RunLock | None = None
    try:
        lock = L.lock_run(tmp, "gpdsl evolve", shown=out)
        os.chmod(tmp, R.DIR_MODE)
        run = {"format": R.FORMAT, "gpdsl": __version__, "source": setup.source_name,
               "creature": setup.creature.name, "genome": setup.genome,
               "options": options.to_json(setup.genome),
               "seed_controllers": [s.name for s in setup.seeds]}
        (tmp / "population").mkdir()
        (tmp / "lineage").mkdir()
        if setup.foreign:
            R.write_text(tmp / SEEDS_FILE, _seeds_text(setup))
        R.write_text(tmp / "source.gp", setup.source_text)
        # run.json last: a folder that has it is complete (see finish_creation).
        R.write_text(tmp / "run.json", R.dumps(run) + "\n")
        try:
            os.rename(tmp, out)  # replaces an empty directory, fails on anything else
        except OSError as err:
            if err.errno in (errno.ENOTEMPTY, errno.EEXIST, errno.ENOTDIR, errno.EISDIR):
                raise R.RunError("appeared while this run was being set up (another gpdsl "
                                 "evolve?); choose another --out", str(out), 0, 0) from None
            raise
        lock.moved(out)
        fsync_dir(out.parent)
        return lock
    except BaseException:
        if lock is not None:
            lock.release()
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _creation_folder(name: str, folder: Path) -> bool:
    """Whether ``folder`` is one of _create's temporary folders for ``name``."""
    rest = folder.name[len(R.TMP_PREFIX) + len(name) + 1:]
    return folder.name.startswith(R.TMP_PREFIX + name + "-") and rest != "" and \
        all(c.isalnum() or c == "_" for c in rest)


def finish_creation(rundir: str | os.PathLike[str]) -> bool:
    """Finish making the run directory ``rundir`` when a ``gpdsl evolve`` was killed
    after writing its run.json and source.gp in the temporary folder but before
    renaming it into place (``rundir`` is then missing, or still empty). Then
    ``--resume`` starts the run from its first generation, as the killed command
    would have. Returns whether it did; changes nothing when there is no such
    folder, or more than one."""
    root = Path(rundir)
    if R.is_run(root) or (root.exists() and not (root.is_dir() and not any(root.iterdir()))):
        return False
    found = [f for f in L.stale_folders(root)
             if _creation_folder(root.name, f) and R.is_run(f)]
    if len(found) != 1:
        return False
    tmp = found[0]
    try:
        lock = L.lock_run(tmp, "gpdsl evolve --resume", shown=root)
    except R.RunError:
        return False  # taken meanwhile
    try:
        R.read_run(tmp)
        for sub in ("population", "lineage"):
            (tmp / sub).mkdir(exist_ok=True)
        fsync_dir(tmp)
        os.rename(tmp, root)
        lock.moved(root)
        fsync_dir(root.parent)
    except (OSError, R.RunError):
        return False
    finally:
        lock.release()
    return True


def _stats(g: int, pop: list[Individual]) -> dict[str, Any]:
    f = [ind.fitness for ind in pop]
    sizes = [genotype_size(ind.genotype) for ind in pop]
    n = len(f)
    mean = math.fsum(f) / n  # fsum: exact, the same on every machine
    std = math.sqrt(math.fsum((x - mean) ** 2 for x in f) / n)
    top = max(range(n), key=lambda i: (f[i], -i))
    reasons = collections.Counter(ind.invalid for ind in pop if ind.invalid is not None)
    return {"generation": g, "best": f[top], "mean": mean, "std": std, "min": min(f),
            "best_name": pop[top].name, "best_size": sizes[top],
            "mean_size": math.fsum(sizes) / n, "evaluations": 0, "cache_hits": 0,
            "exploded": sum(ind.exploded for ind in pop),
            "invalid": {k: reasons[k] for k in sorted(reasons)}}


def _tops(pop: list[Individual], k: int) -> list[int]:
    """Indices of the ``k`` fittest valid individuals with distinct genotypes: the
    ones evolution confirms with strict checks (they become elites and bests)."""
    fitness = np.array([ind.fitness for ind in pop], dtype=float)
    found: list[int] = []
    seen: set[str] = set()  # membership only, never iterated
    for i in elite_order(fitness):
        if len(found) == k:
            break
        ind = pop[i]
        if ind.invalid is None and ind.text not in seen:
            seen.add(ind.text)
            found.append(i)
    return found


class _Run:
    """One run in progress: its directory, generator, cache window and best."""

    def __init__(self, rundir: Path, creature: A.Creature, genome: str, options: Options,
                 evaluator: Evaluator, reporter: Reporter,
                 on_generation: OnGeneration | None) -> None:
        self.rundir, self.creature, self.genome = rundir, creature, genome
        self.creature_text = format(A.Module((creature,)))
        self.options, self.evaluator, self.reporter = options, evaluator, reporter
        self.on_generation = on_generation
        self.rng = np.random.default_rng(options.seed)
        self.window: collections.deque[dict[bytes, Result]] = collections.deque(
            maxlen=CACHE_GENERATIONS)
        self.window_gens: collections.deque[int] = collections.deque(maxlen=CACHE_GENERATIONS)
        self.best: dict[str, Any] | None = None
        # Digests of the genotypes strict checks confirmed valid (see confirm()).
        self.confirmed: set[bytes] = set()  # membership only, never iterated
        # The manifest: the files the run started from (read when the first
        # checkpoint is written), and each generation's.
        self._inputs: dict[str, Any] | None = None
        self.generation_files: dict[str, Any] = {}
        # Indices of the individuals the last evaluate() evaluated afresh.
        self.fresh: list[int] = []
        # Stepping stones (options.archive_parents): the elites of behaviour.
        self.archive: Archive | None = None
        if options.archive_parents > 0:
            from gpdsl.evolution.archive import Archive

            self.archive = Archive()

    @property
    def inputs(self) -> dict[str, Any]:
        if self._inputs is None:
            self._inputs = M.build(self.rundir, -1)
        return self._inputs

    # -- evaluation ---------------------------------------------------------------
    def _lookup(self, key: bytes) -> Result | None:
        for entries in reversed(self.window):
            hit = entries.get(key)
            if hit is not None:
                return hit
        return None

    def evaluate(self, g: int, pop: list[Individual]) -> tuple[int, int, float]:
        keys = [_digest(ind.text) for ind in pop]
        results: list[Result | None] = [self._lookup(k) for k in keys]
        todo: list[int] = []
        seen: set[bytes] = set()
        for i, k in enumerate(keys):
            if results[i] is None and k not in seen:
                seen.add(k)
                todo.append(i)
        hits = len(pop) - len(todo)
        self.reporter.start(g, self.options.generations, len(pop), hits)
        t0 = time.perf_counter()
        got = self.evaluator.evaluate([(pop[i].text, pop[i].genotype) for i in todo],
                                      self.reporter.advance)
        seconds = time.perf_counter() - t0
        fresh: dict[bytes, Result] = {}
        for i, (fitness, invalid, measures) in zip(todo, got):
            if not math.isfinite(fitness):  # never expected: the simulator scores blow-ups
                from gpdsl.world.simulate import PENALTY

                fitness, invalid, measures = PENALTY, "exploded", None
            fresh[keys[i]] = (fitness, invalid, measures)
        entries: dict[bytes, Result] = {}
        for i, k in enumerate(keys):
            r = results[i] if results[i] is not None else fresh[k]
            assert r is not None
            pop[i].fitness, pop[i].invalid, pop[i].measures = r
            entries[k] = r
        self.fresh = todo
        self.window.append(entries)
        self.window_gens.append(g)
        return len(todo), hits, seconds

    def confirm(self, pop: list[Individual]) -> int:
        """Replay the fittest individuals with strict checks (after every physics
        step, :func:`gpdsl.world.simulate.simulate`) and reject the ones that
        glitched between two of the regular checks: those score the penalty, in
        this generation and in the cache. The fittest ``max(1, elitism)``
        distinct valid genotypes are confirmed, redrawing after each rejection,
        so elites and bests are always confirmed. Strict checks only read the
        world, so a confirmed individual keeps its fitness exactly. Returns the
        number rejected."""
        from gpdsl.world.simulate import PENALTY

        k = max(1, self.options.elitism)
        rejected = 0
        while True:
            todo = [i for i in _tops(pop, k) if _digest(pop[i].text) not in self.confirmed]
            if not todo:
                return rejected
            got = self.evaluator.evaluate([(pop[i].text, pop[i].genotype) for i in todo],
                                          lambda n: None, strict=True)
            for i, (_, invalid, _) in zip(todo, got):
                key = _digest(pop[i].text)
                if invalid is None:
                    self.confirmed.add(key)
                    continue
                # Not remembered: if it comes back after the cache forgot it, its
                # regular evaluation scores the glitch again and it is rejected again.
                rejected += 1
                for ind in pop:
                    if ind.text == pop[i].text:
                        ind.fitness, ind.invalid, ind.measures = PENALTY, invalid, None
                self.window[-1][key] = (PENALTY, invalid, None)

    def remember_confirmed(self, pop: list[Individual]) -> None:
        """What :meth:`confirm` had confirmed in a generation read back on resume."""
        for i in _tops(pop, max(1, self.options.elitism)):
            self.confirmed.add(_digest(pop[i].text))

    # -- writing ------------------------------------------------------------------
    def _write_best(self, ind: Individual, g: int) -> None:
        R.write_text(self.rundir / "best.gp", self.best_text(ind, g))

    def best_text(self, ind: Individual, g: int) -> str:
        """``best.gp`` for ``ind`` of generation ``g``."""
        from gpdsl.compiler.simplify import simplify_controller
        from gpdsl.world.simulate import evaluate

        c = self.creature
        g0 = ind.genotype
        if isinstance(g0, A.Controller):
            s0 = simplify_controller(g0)
            simple: Genotype = A.Controller("best", c.name, s0.assigns, g0.every, s0.lets)
            plain: Genotype = A.Controller("best", c.name, g0.assigns, g0.every, g0.lets)
        else:
            simple = plain = A.Sequence("best", c.name, g0.table, g0.codes, g0.every)
        note = ("simplified with gpdsl.simplify" if isinstance(g0, A.Controller)
                else "as evolved")
        if simple is not plain:
            # simplify is exact, so this always holds; checked so best.gp never lies.
            r = evaluate(c, simple, self.options.seconds)
            if (r.fitness, r.invalid) != (ind.fitness, ind.invalid):  # pragma: no cover
                simple, note = plain, "not simplified (the simplified form scored differently)"
        seconds = self.options.seconds or c.setting("duration")
        lead = [f"# fitness: {ind.fitness!r} (generation {g}, individual {ind.name}; "
                f"{seconds!r} s evaluations)",
                f"# evolved by gpdsl evolve ({self.genome} genome, seed "
                f"{self.options.seed}); {note}"]
        if ind.invalid is not None:
            lead.append(R.invalid_comment(ind.invalid))
        if isinstance(simple, A.Controller):
            decl: Genotype = A.Controller(simple.name, simple.creature, simple.assigns,
                                          simple.every, simple.lets, leading=tuple(lead))
        else:
            decl = A.Sequence(simple.name, simple.creature, simple.table, simple.codes,
                              simple.every, leading=tuple(lead))
        return format(A.Module((c, decl)))

    def _rewrite_lines(self, name: str, g: int, line: str) -> None:
        path = self.rundir / name
        R.write_lines(path, R.read_lines(path)[:g] + [line])

    def write(self, g: int, pop: list[Individual], stats: dict[str, Any],
              timing: dict[str, Any]) -> None:
        d = self.rundir
        with R.atomic_file(R.population_path(d, g)) as f:
            for i, ind in enumerate(pop):
                if i:
                    f.write("\n")
                f.write(R.population_block(ind.text, ind.name, ind.fitness, ind.invalid))
            # The creature too, so that `gpdsl check` and any reader accept the file
            # on its own; after the population, so its line numbers start at 1.
            f.write("\n" + R.CREATURE_COMMENT + "\n" + self.creature_text)
        with R.atomic_file(R.lineage_path(d, g)) as f:
            for ind in pop:
                entry: dict[str, Any] = {"name": ind.name, "op": ind.op,
                                         "parents": list(ind.parents),
                                         "fitness": ind.fitness, "exploded": ind.exploded}
                if ind.invalid is not None:
                    entry["invalid"] = ind.invalid
                if ind.seed_controller is not None:
                    entry["seed_controller"] = ind.seed_controller
                f.write(R.dumps(entry) + "\n")
        self._rewrite_lines("generations.jsonl", g, R.dumps(stats))
        self._rewrite_lines("timing.jsonl", g, R.dumps(timing))
        top = next(ind for ind in pop if ind.name == stats["best_name"])
        if self.best is None or top.fitness > self.best["fitness"]:
            self._write_best(top, g)
            self.best = {"name": top.name, "generation": g, "fitness": top.fitness}
        for rel in M.generation_files(g):
            self.generation_files[rel] = M.entry(d / rel)
        files = dict(self.inputs)
        files["generations.jsonl"] = {**M.entry(d / "generations.jsonl"), "lines": g + 1}
        files["timing.jsonl"] = {"lines": g + 1}
        files["best.gp"] = M.entry(d / "best.gp")
        files.update(self.generation_files)
        checkpoint = {"format": R.CHECKPOINT_FORMAT, "generation": g,
                      "rng": self.rng.bit_generator.state,
                      "population": str(R.population_path(Path("."), g)),
                      "names": [ind.name for ind in pop], "best": self.best,
                      "cache": {"generations": list(self.window_gens)},
                      M.KEY: files}
        if self.archive is not None:
            checkpoint["archive"] = self.archive.to_json()
        R.write_text(d / "checkpoint.json", R.dumps(checkpoint) + "\n")

    # -- the loop -------------------------------------------------------------------
    def run(self, start: int, pop: list[Individual] | None, seeds: tuple[Genotype, ...],
            until: int | None = None) -> RunResult:
        """Generations ``start`` to the last (or to ``until``, included)."""
        opts = self.options
        end = opts.generations if until is None else until + 1
        for g in range(start, end):
            t0 = time.perf_counter()
            names = [R.individual_name(g, i) for i in range(opts.population)]
            tally = Tally()
            if g == 0:
                pop = initial_population(self.creature, self.genome, list(seeds), opts,
                                         self.rng, names)
            else:
                assert pop is not None
                pop = next_generation(pop, self.creature, opts, self.rng, names, tally,
                                      generation=g, archive=self.archive)
            evaluations, hits, eval_seconds = self.evaluate(g, pop)
            rejected = self.confirm(pop)
            stats = _stats(g, pop)
            if self.archive is not None:
                # After the strict replays, so a rejected glitch never takes a cell.
                stats["archive_new"] = self.archive.offer([pop[i] for i in self.fresh], g)
                stats["archive_cells"] = len(self.archive)
            stats["evaluations"], stats["cache_hits"] = evaluations, hits
            stats["rejected"] = rejected
            stats.update(tally.to_json())
            rate = evaluations / eval_seconds if eval_seconds > 0 else 0.0
            timing = {"generation": g, "seconds": time.perf_counter() - t0,
                      "evaluation_seconds": eval_seconds, "evaluations": evaluations,
                      "evaluations_per_second": rate, "workers": self.evaluator.workers,
                      "executor": self.evaluator.description}
            self.write(g, pop, stats, timing)
            self.reporter.finish(stats, rate)
            if self.on_generation is not None:
                self.on_generation(stats)
        assert self.best is not None
        return RunResult(self.rundir, end, self.best["name"],
                         self.best["generation"], self.best["fitness"])


def _reporter(progress: bool | Reporter) -> Reporter:
    if progress is True:
        return RichReporter()
    if progress is False or progress is None:
        return NullReporter()
    return progress


def evolve(file: str | os.PathLike[str] | A.Module, creature: str | None = None,
           genome: str = "tree", *,
           seed_controllers: Iterable[str | Genotype] = (),
           out: str | os.PathLike[str] | None = None,
           workers: int | None = None, executor: str | cf.Executor | None = None,
           progress: bool | Reporter = False, on_generation: OnGeneration | None = None,
           options: Options | None = None, **option_values: Any) -> RunResult:
    """Evolve controllers of ``genome`` kind ("tree" or "sequence") for ``creature``
    of the program ``file`` (default: its only creature) and write the run to
    ``out`` (default :func:`default_out`).

    GA options are :class:`~gpdsl.evolution.options.Options` fields, given as
    ``options=`` or as keywords (``population=50, seed=3``). ``executor`` is
    ``"process"`` (default), ``"dask://HOST:PORT"`` or any
    :class:`concurrent.futures.Executor`; ``workers`` sizes the process pool (1:
    evaluate in this process). ``progress=True`` draws a rich progress bar on
    stderr; ``on_generation(stats)`` is called after each generation's checkpoint.

    Raises :class:`~gpdsl.errors.DslError` (located) for mistakes in the program or
    the seed controllers, :class:`~gpdsl.evolution.rundir.RunError` for an unusable
    ``out`` or executor and ``ValueError`` for invalid options, all before anything
    is written.
    """
    opts = (options or Options()).replace(**option_values) if option_values else (
        options or Options())
    if genome in GENOMES:
        opts = opts.for_genome(genome)
    seeds = list(seed_controllers)
    setup = prepare(file, creature, genome, seeds)
    if len(setup.seeds) > opts.population:
        raise ValueError(f"{len(setup.seeds)} seed controllers do not fit in a population "
                         f"of {opts.population}")
    if opts.archive_parents > 0:
        from gpdsl.evolution.archive import missing_pyribs

        why = missing_pyribs()
        if why is not None:
            raise ValueError(why)
    target = Path(out) if out is not None else default_out(setup.creature.name, genome,
                                                           opts.seed)
    check_out(target)
    evaluator = open_evaluator(setup.creature, opts.seconds, executor=executor,
                               workers=workers)
    reporter: Reporter = NullReporter()
    lock: L.RunLock | None = None
    try:
        lock = _create(target, setup, opts)
        reporter = _reporter(progress)
        run = _Run(target, setup.creature, genome, opts, evaluator, reporter, on_generation)
        return run.run(0, None, setup.seeds)
    finally:
        reporter.close()
        evaluator.close()
        if lock is not None:
            lock.release()


def _load_population(rundir: Path, g: int, creature: A.Creature) -> list[Individual]:
    from gpdsl.evolution.breed import canonical

    _, members = R.load_generation(rundir, g)
    pop = []
    for m in members:
        genotype = normalise(m.genotype, creature)
        pop.append(Individual(m.name, genotype, canonical(genotype), "", (),
                              fitness=m.fitness, invalid=m.invalid))
    return pop


def resume(rundir: str | os.PathLike[str], *, generations: int | None = None,
           workers: int | None = None, executor: str | cf.Executor | None = None,
           progress: bool | Reporter = False,
           on_generation: OnGeneration | None = None) -> RunResult:
    """Continue the run in ``rundir`` from its last checkpoint (or from the start
    when no generation had finished) with the options in its ``run.json``; it ends
    exactly as an uninterrupted run would. ``generations`` may raise the number of
    generations (``run.json`` is updated: the result is that of a run started with
    the larger number); a run that is already complete is left as it is.

    Holds the run directory's lock throughout (a :class:`~gpdsl.evolution.rundir.RunError`
    names the process that holds it otherwise), and checks every file against the
    checkpoint's manifest before it writes anything: a damaged file is a
    ``RunError`` naming it (:func:`gpdsl.evolution.repair.repair` recomputes it).
    A run whose ``gpdsl evolve`` was killed while creating its directory is
    finished first (:func:`finish_creation`).
    """
    root = Path(rundir)
    finish_creation(root)
    R.read_run(root)  # no lock file in what is no run directory
    with L.hold(root, "gpdsl evolve --resume"):
        return _resume(root, generations, workers, executor, progress, on_generation)


def _check_files(root: Path, checkpoint: dict[str, Any] | None, opts: Options) -> None:
    """The run's files are what the checkpoint vouches for (see gpdsl.evolution.manifest)."""
    if checkpoint is None:
        return
    done = checkpoint["generation"]
    damages = M.verify(root, checkpoint)
    if damages:
        raise M.damage_error(root, damages, done)
    if opts.generations < done + 1:
        raise R.RunError(f"asks for {opts.generations} generations, but the checkpoint "
                         f"has {done + 1} already", str(root / "run.json"), 0, 0)


def _checkpoint_best(state: _Run, checkpoint: dict[str, Any], root: Path) -> str:
    """``best.gp`` as the checkpoint vouches for it, recomputed from the population
    of the best individual's generation."""
    best = checkpoint["best"]
    pop = _load_population(root, best["generation"], state.creature)
    top = next((ind for ind in pop if ind.name == best["name"]), None)
    if top is None:
        raise R.RunError(f"its best individual {best['name']} is not in "
                         f"population/gen-{best['generation']:04d}.gp",
                         str(root / "checkpoint.json"), 0, 0)
    return state.best_text(top, best["generation"])


def _checkpoint_archive(root: Path, checkpoint: dict[str, Any],
                        creature: A.Creature) -> Archive:
    """The archive of stepping stones the checkpoint saved, its elites read from
    the population files (which the manifest has vouched for)."""
    from gpdsl.evolution.archive import Archive

    read: dict[int, list[Individual]] = {}

    def population(g: int) -> list[Individual]:
        if not 0 <= g <= checkpoint["generation"]:
            raise ValueError(f"archive elite of generation {g}, which the run has not made")
        if g not in read:
            read[g] = _load_population(root, g, creature)
        return read[g]

    if "archive" not in checkpoint:
        raise R.RunError("the run keeps an archive (archive_parents) but its checkpoint "
                         "has none", str(root / "checkpoint.json"), 0, 0)
    try:
        return Archive.from_json(checkpoint["archive"], population)
    except ValueError as err:
        raise R.RunError(f"bad archive: {err}", str(root / "checkpoint.json"), 0, 0) from None


def _resume(root: Path, generations: int | None, workers: int | None,
            executor: str | cf.Executor | None, progress: bool | Reporter,
            on_generation: OnGeneration | None) -> RunResult:
    run = R.read_run(root)
    try:
        started = Options.from_json(run["options"], run["genome"])
    except (TypeError, ValueError) as err:
        raise R.RunError(f"bad options: {err}", str(root / "run.json"), 0, 0) from None
    opts = started
    try:
        checkpoint = R.read_checkpoint(root)
    except R.RunError as err:
        err.message += ("; it records what every other file should hold, so it cannot be "
                        "recomputed: remove it, and --resume redoes the run from its seed")
        raise
    done = checkpoint["generation"] if checkpoint is not None else -1
    # Everything the checkpoint needs is read and checked before anything is changed.
    _check_files(root, checkpoint, started)
    if generations is not None and generations != opts.generations:
        if generations < done + 1:
            raise R.RunError(f"the run has finished {done + 1} generations already; "
                             f"--generations {generations} would undo some", str(root), 0, 0)
        opts = opts.replace(generations=generations)
    setup = prepare(root / "source.gp", run["creature"], run["genome"],
                    _run_seeds(root, run))
    rng = np.random.default_rng(opts.seed)
    window: list[tuple[int, dict[bytes, Result]]] = []
    window_pops: list[list[Individual]] = []
    pop: list[Individual] | None = None
    if checkpoint is not None:
        try:
            rng.bit_generator.state = checkpoint["rng"]
        except (TypeError, ValueError, KeyError) as err:
            raise R.RunError(f"bad generator state: {err}",
                             str(root / "checkpoint.json"), 0, 0) from None
        for g in range(max(0, done - CACHE_GENERATIONS + 1), done + 1):
            pop = _load_population(root, g, setup.creature)
            # Population files keep no measures: only fresh evaluations feed the
            # archive, and a genotype the cache still knows was offered to it already.
            window.append((g, {_digest(m.text): (m.fitness, m.invalid, None) for m in pop}))
            window_pops.append(pop)
        assert pop is not None
        if [m.name for m in pop] != checkpoint["names"]:
            raise R.RunError(f"population/gen-{done:04d}.gp does not hold the "
                             "individuals the checkpoint names",
                             str(root / "checkpoint.json"), 0, 0)
    evaluator = open_evaluator(setup.creature, opts.seconds, executor=executor,
                               workers=workers)
    reporter: Reporter = NullReporter()
    try:
        state = _Run(root, setup.creature, setup.genome, opts, evaluator, reporter,
                     on_generation)
        best_text: str | None = None
        files = checkpoint.get(M.KEY) if checkpoint is not None else None
        if checkpoint is not None and isinstance(files, dict):
            want = files.get("best.gp")
            if want is not None and M.entry(root / "best.gp") != want:
                # The next generation had written its best before its checkpoint.
                best_text = _checkpoint_best(state, checkpoint, root)
                if M.digest(best_text.encode("utf-8")) != want:
                    raise R.RunError("cannot recompute the best.gp the checkpoint vouches "
                                     "for", str(root / "best.gp"), 0, 0)
        # Checked; from here on the run directory is written.
        L.clean_stale_folders(root)
        if opts.generations != started.generations:
            # Only the count changes: a run.json of an older gpdsl keeps its keys.
            run["options"] = {**run["options"], "generations": opts.generations}
            R.write_text(root / "run.json", R.dumps(run) + "\n")
            state._inputs = M.build(root, -1)
        R.clean_stale(root, done)
        for name in ("generations.jsonl", "timing.jsonl"):
            lines = R.read_lines(root / name)
            if len(lines) > done + 1:
                R.write_lines(root / name, lines[:done + 1])
        if best_text is not None:
            R.write_text(root / "best.gp", best_text)
        if checkpoint is not None:
            if isinstance(files, dict):
                state.generation_files = {
                    rel: files[rel] for g in range(done + 1) for rel in M.generation_files(g)}
            else:  # an older checkpoint without a manifest: vouch for what is there
                state.generation_files = {
                    rel: M.entry(root / rel) for g in range(done + 1)
                    for rel in M.generation_files(g)}
        reporter = _reporter(progress)
        state.reporter = reporter
        state.rng = rng
        for (g, entries), members in zip(window, window_pops):
            state.window.append(entries)
            state.window_gens.append(g)
            state.remember_confirmed(members)
        if checkpoint is not None:
            state.best = dict(checkpoint["best"])
        if state.archive is not None and checkpoint is not None:
            state.archive = _checkpoint_archive(root, checkpoint, setup.creature)
        if done + 1 >= opts.generations:
            assert state.best is not None
            return RunResult(root, done + 1, state.best["name"], state.best["generation"],
                             state.best["fitness"])
        return state.run(done + 1, pop, setup.seeds)
    finally:
        reporter.close()
        evaluator.close()
