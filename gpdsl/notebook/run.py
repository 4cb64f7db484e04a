"""``gpdsl.Run``: a run directory opened read-only, for a notebook.

Opening a run reads ``run.json``, ``checkpoint.json`` and ``generations.jsonl``
and checks every file the checkpoint vouches for against its manifest
(:func:`gpdsl.evolution.manifest.verify`, the check ``--resume`` makes before
it writes anything). A damaged run (a population edited or deleted,
``generations.jsonl`` shortened) is refused with an error naming every damaged
file and how to repair it; a run stopped before its last generation opens and
says how to continue it.

Read-only, strictly: nothing here writes into the run directory, and the run's
lock is never taken (not even for a moment: a writer that found it taken would
be refused). Readers need no lock, because every file of a run is replaced
atomically. Whether a process is writing the run is read from the lock file's
text and :func:`os.kill` with signal 0, which sends nothing.

A :class:`Run` is what the directory held when it was opened: the generations
the checkpoint vouched for then. Open it again to see a running run's later
generations.
"""

from __future__ import annotations

import os
import shlex
import socket
from pathlib import Path
from typing import Any

from gpdsl.console import cm
from gpdsl.errors import DslError
from gpdsl.evolution import manifest as M
from gpdsl.evolution import rundir as R
from gpdsl.notebook.compare import Diff
from gpdsl.notebook.display import (Page, esc, fitness_chart, need_pandas, table_html)
from gpdsl.notebook.individuals import (Individual, Lineage, Population, made_by,
                                        read_lineage)
from gpdsl.notebook.player import Player
from gpdsl.syntax import ast as A

__all__ = ["Run", "DamagedRunError"]


#: A run directory whose files are not what its checkpoint vouches for (its
#: text names every damaged file; ``.others`` lists the rest one by one).
DamagedRunError = M.DamagedRunError


def _writer(root: Path) -> dict[str, Any] | None:
    """What the lock file says about a living process writing the run (None: no
    one is). Only reads: the lock itself is never taken."""
    from gpdsl.evolution.lock import holder

    info = holder(root, wait=0)
    if info is None:
        return None
    if info.get("host") not in (None, socket.gethostname()):
        return info  # another machine's process: it cannot be checked from here
    try:
        os.kill(int(info["pid"]), 0)  # signal 0: only asks whether it exists
    except ProcessLookupError:
        return None  # a lock file left by a killed run
    except (PermissionError, OverflowError, ValueError):
        pass
    return info


def _range(done: int) -> str:
    if done < 0:
        return "no generation has finished yet"
    return "0" if done == 0 else f"0\u2013{done}"


class Run:
    """A run directory, read-only: ``Run("runs/walker-tree-seed0")``.

    ``options`` (run.json's), ``generations`` (one dict per finished
    generation, from generations.jsonl; :meth:`to_pandas` as a DataFrame),
    ``best``, :meth:`population`, :meth:`lineage`, :meth:`play`,
    :meth:`report`, :meth:`diff`; ``state`` is ``"finished"``,
    ``"interrupted"``, ``"being written"`` or ``"not started"``, and
    :attr:`status` says it in a sentence.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        from gpdsl.evolution.spec import PathError
        from gpdsl.syntax.parser import load
        from gpdsl.types import check

        self.label = os.fspath(path)  # as given: how messages and diffs name it
        self.path = Path(self.label)
        if not R.is_run(self.path):
            raise PathError("not a gpdsl run directory (it has no run.json)", self.label)
        self._run = R.read_run(self.path)
        # Asked before the checkpoint is read: a writer that finishes meanwhile
        # must not make a checkpoint read while it wrote look like a stopped run.
        self._writer = _writer(self.path)
        self._checkpoint = self._verified_checkpoint()
        self._done = self._checkpoint["generation"] if self._checkpoint is not None else -1
        self._generations = self._read_generations()
        module = check(load(self.path / "source.gp"))
        creature = module.creature(self._run["creature"])
        if creature is None:
            raise R.RunError(f"source.gp has no creature '{self._run['creature']}'",
                             str(self.path / "source.gp"), 0, 0)
        self.creature: A.Creature = creature
        if self._writer is not None and self.done >= self.requested:
            self._writer = _writer(self.path)  # it may have just finished

    # --- opening ---------------------------------------------------------------------
    def _verified_checkpoint(self) -> dict[str, Any] | None:
        """The checkpoint, with every file it vouches for checked
        (:func:`gpdsl.evolution.manifest.verified_checkpoint`)."""
        return M.verified_checkpoint(self.path, self.label)

    def _read_generations(self) -> list[dict[str, Any]]:
        from gpdsl.show.runspec import read_generations

        # Lines beyond the checkpoint belong to a generation that never finished.
        return [g for g in read_generations(self.label) if g["generation"] <= self._done]

    # --- what it is ----------------------------------------------------------------
    @property
    def options(self) -> dict[str, Any]:
        """The run's options as run.json records them (a copy)."""
        return dict(self._run["options"])

    @property
    def genome(self) -> str:
        return str(self._run["genome"])

    @property
    def seed(self) -> Any:
        return self._run["options"].get("seed")

    @property
    def requested(self) -> int:
        """The number of generations the run was asked for."""
        value = self._run["options"].get("generations")
        return value if isinstance(value, int) else len(self._generations)

    @property
    def done(self) -> int:
        """The number of finished (checkpointed) generations."""
        return self._done + 1

    @property
    def generations(self) -> list[dict[str, Any]]:
        """One dict per finished generation, from generations.jsonl (copies)."""
        return [dict(g) for g in self._generations]

    @property
    def state(self) -> str:
        if self._writer is not None:
            return "being written"
        if self._done < 0:
            return "not started"
        return "finished" if self.done >= self.requested else "interrupted"

    @property
    def status(self) -> str:
        """The state in a sentence, with the command that continues a stopped run."""
        again = f"continue with: gpdsl evolve --resume {shlex.quote(self.label)}"
        n, k = self.requested, self._done
        if self._writer is not None:
            what = self._writer.get("command") or "gpdsl"
            return (f"being written by process {self._writer['pid']} ({what}); "
                    f"{self.done} of {n} generations were done when it was opened: open "
                    "it again to see more")
        if k < 0:
            return f"no generation has finished yet (0 of {n}); {again}"
        if self.done >= n:
            return f"finished: {self.done} of {n} generations"
        return (f"interrupted after generation {k} of {n} ({self.done} of {n} generations "
                f"done); {again}")

    def to_pandas(self) -> Any:
        """``generations`` as a pandas DataFrame indexed by generation (needs the
        ``notebook`` extra: ``pip install 'gpdsl[notebook]'``)."""
        pd = need_pandas()
        frame = pd.DataFrame(self.generations)
        return frame.set_index("generation") if "generation" in frame else frame

    # --- its individuals ---------------------------------------------------------------
    def _gen(self, gen: Any) -> int:
        if isinstance(gen, bool) or not isinstance(gen, int):
            raise TypeError(f"a generation is a number, not {type(gen).__name__}")
        if not 0 <= gen <= self._done:
            raise R.RunError(f"generation {gen} is not in this run ({_range(self._done)})",
                             self.label, 0, 0)
        return gen

    def _need_generation(self) -> dict[str, Any]:
        if self._checkpoint is None:
            raise R.RunError("no generation has finished yet", self.label, 0, 0)
        return self._checkpoint

    def population(self, gen: int) -> Population:
        """The individuals of generation ``gen`` with their fitness and lineage."""
        g = self._gen(gen)
        _, members = R.load_generation(self.path, g)
        made = {e["name"]: e for e in read_lineage(R.lineage_path(self.path, g))}
        out = [Individual(m.name, g, m.fitness, m.genotype, m.invalid,
                          *made_by(made.get(m.name, {}))) for m in members]
        return Population(self.label, g, out)

    def lineage(self, gen: int) -> Lineage:
        """lineage/gen-NNNN.jsonl: each individual's parents and operator."""
        g = self._gen(gen)
        return Lineage(self.label, g, read_lineage(R.lineage_path(self.path, g)))

    def _best_ahead(self) -> bool:
        """Whether best.gp already holds a generation that has not finished (a run
        stopped, or running, between writing best.gp and its checkpoint)."""
        checkpoint = self._need_generation()
        want = (checkpoint.get(M.KEY) or {}).get("best.gp")
        if not isinstance(want, dict):
            return False
        try:
            return M.entry(self.path / "best.gp") != want
        except OSError:
            return True

    @property
    def best(self) -> Individual:
        """The best individual so far: best.gp's program (simplified, as the run
        stored it) with the name, generation and fitness the checkpoint records."""
        checkpoint = self._need_generation()
        top = checkpoint["best"]
        gen, name = int(top["generation"]), str(top["name"])
        if self._best_ahead():
            return self.population(gen).by_name(name)
        _, member = R.best_of(self.path)
        e = next((x for x in read_lineage(R.lineage_path(self.path, gen))
                  if x["name"] == name), {})
        note = ("best.gp: simplified" if isinstance(member.genotype, A.Controller)
                else "best.gp")
        return Individual(name, gen, member.fitness, member.genotype, member.invalid,
                          *made_by(e), note)

    def _spec(self, gen: int | None, name: str | None) -> str:
        """The SPEC of the best (no gen), of generation gen's best, or of one of its
        individuals, spelled as the CLI takes it."""
        if gen is None:
            if name is not None:
                raise DslError(f"an individual's name ('{name}') needs its generation: "
                               "gen=GEN, name=NAME", self.label)
            self._need_generation()
            return self.label
        spec = f"{self.label}@{self._gen(gen)}"
        return spec if name is None else f"{spec}:{name}"

    # --- showing ---------------------------------------------------------------------
    def play(self, gen: int | None = None, name: str | None = None,
             seconds: float | None = None) -> Player:
        """The player of the run's best (as ``gpdsl play RUNDIR``), of generation
        ``gen``'s best, or of its individual ``name``; ``seconds`` defaults to
        the run's evaluation time."""
        from gpdsl.evolution.spec import resolve, run_seconds

        secs = seconds if seconds is not None else run_seconds(self.label)
        if gen is None and name is None and self._best_ahead():
            best = self.best
            gen, name = best.generation, best.name
        spec = self._spec(gen, name)
        target = resolve(spec)
        return Player(target.creature, target.controller, secs, label=spec)

    def report(self, gen: int | None = None, name: str | None = None,
               seconds: float | None = None) -> Page:
        """The ``gpdsl report`` page of the run (or about one individual), built in
        memory: nothing is written into the run directory; ``.save(path)``
        writes it where you choose."""
        from gpdsl.evolution.spec import resolve
        from gpdsl.show.report import build_report

        spec = self._spec(gen, name)
        if gen is None:
            text = build_report(self.label, seconds=seconds)
        else:
            target = resolve(spec)
            text = build_report(self.label, seconds=seconds, individual=target.run)
        return Page(text, f"gpdsl report: {spec}")

    def _side(self, x: Any) -> str:
        if isinstance(x, int) and not isinstance(x, bool):
            return self._spec(x, None)
        if isinstance(x, str):
            text = x.strip()
            if text == "best":
                return self._spec(None, None)
            gen, colon, name = text.removeprefix("@").partition(":")
            if text.startswith("@") and gen.isdigit() and (name or not colon):
                return self._spec(int(gen), name or None)
        raise DslError(f"expected a generation number, '@GEN', '@GEN:NAME' or 'best', "
                       f"found {x!r}", self.label)

    def diff(self, a: int | str, b: int | str) -> Diff:
        """What changed from ``a`` to ``b``: generation numbers (their bests),
        ``"@GEN"``, ``"@GEN:NAME"`` or ``"best"``. ``str()`` of it is what
        ``gpdsl diff RUNDIR@A RUNDIR@B`` prints when piped."""
        from gpdsl.evolution.spec import resolve

        sa, sb = self._side(a), self._side(b)
        return Diff(resolve(sa).controller, resolve(sb).controller, (sa, sb))

    def _summary_rows(self) -> list[dict[str, Any]]:
        o = self._run["options"]
        rows = [("creature", self.creature.name), ("genome", self.genome),
                ("seed", self.seed), ("population", o.get("population")),
                ("generations", f"{self.done} of {self.requested} ({self.state})")]
        if self._checkpoint is not None:
            top = self._checkpoint["best"]
            rows.append(("best fitness", f"{cm(top['fitness'])} cm ({top['name']}, "
                                         f"generation {top['generation']})"))
        rows.append(("source", self._run.get("source")))
        return [{"k": k, "v": v} for k, v in rows]

    def _repr_html_(self) -> str:
        from gpdsl.show.report import REPORT_CSS

        table = table_html([("k", ""), ("v", "")], self._summary_rows())
        note = "" if self.state == "finished" else (
            f'<p style="color: #8a4b00">{esc(self.status)}</p>')
        population = self._run["options"].get("population")
        chart = (fitness_chart(self._generations, population if isinstance(population, int)
                               else None) if self._generations else "")
        return (f'<div class="gp-run"><style>{REPORT_CSS}</style>'
                f"<strong>run {esc(self.label)}</strong>{table}{note}{chart}</div>")

    def __repr__(self) -> str:
        best = ""
        if self._checkpoint is not None:
            top = self._checkpoint["best"]
            best = f", best {cm(top['fitness'])} cm ({top['name']})"
        return (f"<gpdsl.Run {self.label}: {self.creature.name}, {self.genome} genome, "
                f"seed {self.seed}, {self.done} of {self.requested} generations "
                f"({self.state}){best}>")


