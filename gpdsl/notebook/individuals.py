"""What a run holds, one generation at a time: individuals, populations and
their lineage, each able to show itself (a program in a ``<pre>``, a table).

They are read-only views of files that :mod:`gpdsl.evolution.rundir` reads
(strict JSON, gpdsl source parsed, nothing eval'ed); nothing here writes.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, overload

from gpdsl.console import cm
from gpdsl.notebook.display import need_pandas, program_html, table_html
from gpdsl.syntax import ast as A

__all__ = ["Individual", "Population", "Lineage", "read_lineage", "made_by"]


@dataclass(frozen=True)
class Individual:
    """One controller of a run: its name (``g0003i0005``), generation, fitness
    (every digit, as the run recorded it), why its evaluation was invalid (None
    when it was valid) and its program (``controller``, an AST)."""

    name: str
    generation: int
    fitness: float
    controller: A.Controller | A.Sequence
    invalid: str | None = None
    #: How it was made (``elite``, ``crossover``, ``mutation``, ...) and from
    #: whom, as lineage/ records it (empty when unknown).
    op: str = ""
    parents: tuple[str, ...] = ()
    note: str = field(default="", compare=False)  # e.g. "best.gp: simplified"

    @property
    def source(self) -> str:
        """The canonical source of the program."""
        from gpdsl.syntax.printer import format

        return format(self.controller)

    @property
    def size(self) -> int:
        """Nodes of its trees and let bodies, or op-codes of its sequence (as
        generations.jsonl counts them: :func:`gpdsl.evolution.breed.genotype_size`)."""
        from gpdsl.evolution.breed import genotype_size

        return genotype_size(self.controller)

    def _caption(self) -> str:
        bits = [f"{self.name} (generation {self.generation})",
                f"fitness {cm(self.fitness)} cm"]
        if self.invalid is not None:
            bits.append(f"invalid: {self.invalid}")
        if self.note:
            bits.append(self.note)
        return " · ".join(bits)

    def _repr_html_(self) -> str:
        return program_html(self.source, self._caption())

    def __str__(self) -> str:
        return self.source

    def __repr__(self) -> str:
        how = f", invalid: {self.invalid}" if self.invalid is not None else ""
        return (f"<gpdsl individual {self.name} (generation {self.generation}): fitness "
                f"{cm(self.fitness)} cm, size {self.size}{how}>")


_COLUMNS = (("name", "name"), ("fitness", "fitness (cm)"), ("invalid", "invalid"),
            ("size", "size"), ("op", "made by"), ("parents", "parents"))


class Population(Sequence[Individual]):
    """The individuals of one generation, in order, with their fitness and how
    each was made; shown as a table, best first marked."""

    def __init__(self, rundir: str, generation: int, members: Sequence[Individual]) -> None:
        self.rundir = rundir
        self.generation = generation
        self.individuals: tuple[Individual, ...] = tuple(members)

    @overload
    def __getitem__(self, i: int | str) -> Individual: ...
    @overload
    def __getitem__(self, i: slice) -> Sequence[Individual]: ...

    def __getitem__(self, i: int | str | slice) -> Individual | Sequence[Individual]:
        """By position, or by name (``population["g0003i0007"]``), as the files
        and ``RUNDIR@GEN:NAME`` name them."""
        if isinstance(i, str):
            return self.by_name(i)
        return self.individuals[i]

    def __len__(self) -> int:
        return len(self.individuals)

    def __iter__(self) -> Iterator[Individual]:
        return iter(self.individuals)

    def by_name(self, name: str) -> Individual:
        for m in self.individuals:
            if m.name == name:
                return m
        raise KeyError(f"no individual {name!r} in generation {self.generation} of "
                       f"{self.rundir}")

    @property
    def best(self) -> Individual:
        """The fittest (the first of equals), as ``RUNDIR@GEN`` names it."""
        top = self.individuals[0]
        for m in self.individuals[1:]:
            if m.fitness > top.fitness:
                top = m
        return top

    def rows(self) -> list[dict[str, Any]]:
        return [{"name": m.name, "fitness": m.fitness, "invalid": m.invalid,
                 "size": m.size, "op": m.op, "parents": list(m.parents)}
                for m in self.individuals]

    def to_pandas(self) -> Any:
        """A DataFrame indexed by name: fitness, invalid, size, op, parents."""
        pd = need_pandas()
        return pd.DataFrame(self.rows()).set_index("name")

    def _repr_html_(self) -> str:
        rows = self.rows()
        best = self.best.name
        for row in rows:
            row["fitness"] = cm(row["fitness"])
            if row["name"] == best:
                row["name"] = f"{best} (best)"
        return table_html(_COLUMNS, rows, f"generation {self.generation} of {self.rundir}: "
                                          f"{len(rows)} individuals")

    def __repr__(self) -> str:
        if not self.individuals:
            return f"<gpdsl population: generation {self.generation}, empty>"
        b = self.best
        return (f"<gpdsl population: generation {self.generation} of {self.rundir}, "
                f"{len(self)} individuals, best {b.name} ({cm(b.fitness)} cm)>")


class Lineage(Sequence[dict[str, Any]]):
    """``lineage/gen-NNNN.jsonl`` of one generation: for each individual its
    name, the operator that made it (``op``) and its ``parents``, with its
    fitness; the entries are the file's own dicts."""

    def __init__(self, rundir: str, generation: int, entries: Sequence[dict[str, Any]]
                 ) -> None:
        self.rundir = rundir
        self.generation = generation
        self.entries: tuple[dict[str, Any], ...] = tuple(entries)

    @overload
    def __getitem__(self, i: int) -> dict[str, Any]: ...
    @overload
    def __getitem__(self, i: slice) -> Sequence[dict[str, Any]]: ...

    def __getitem__(self, i: int | slice) -> dict[str, Any] | Sequence[dict[str, Any]]:
        return self.entries[i]

    def __len__(self) -> int:
        return len(self.entries)

    def __iter__(self) -> Iterator[dict[str, Any]]:
        return iter(self.entries)

    def counts(self) -> dict[str, int]:
        """How many individuals each operator made."""
        out: dict[str, int] = {}
        for e in self.entries:
            op = str(e.get("op", ""))
            out[op] = out.get(op, 0) + 1
        return out

    def to_pandas(self) -> Any:
        pd = need_pandas()
        return pd.DataFrame(list(self.entries)).set_index("name")

    def _repr_html_(self) -> str:
        keys: list[str] = []
        for e in self.entries:
            keys += [k for k in e if k not in keys]
        columns = [(k, k) for k in keys]
        ops = ", ".join(f"{n} {op}" for op, n in sorted(self.counts().items()))
        return table_html(columns, self.entries, f"lineage of generation {self.generation} "
                                                 f"of {self.rundir}: {ops}")

    def __repr__(self) -> str:
        ops = ", ".join(f"{n} {op}" for op, n in sorted(self.counts().items()))
        return (f"<gpdsl lineage: generation {self.generation} of {self.rundir}, "
                f"{len(self)} individuals ({ops})>")


def made_by(entry: dict[str, Any]) -> tuple[str, tuple[str, ...]]:
    """The operator and the parents a lineage entry records ("" and () if none)."""
    parents = entry.get("parents")
    return (str(entry.get("op", "")),
            tuple(str(p) for p in parents) if isinstance(parents, list) else ())


def read_lineage(path: Any) -> list[dict[str, Any]]:
    """The entries of a lineage file, strictly (no NaN, one object per line); a
    located RunError for anything else. Missing file: no entries."""
    from gpdsl.evolution.rundir import RunError

    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return []
    except (OSError, UnicodeDecodeError) as err:
        raise RunError(f"cannot read: {err}", str(path), 0, 0) from None
    out = []
    for i, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        try:
            item = json.loads(line, parse_constant=_reject)
        except ValueError as err:
            raise RunError(f"not valid JSON: {err}", str(path), i, 1, line) from None
        if not isinstance(item, dict) or not isinstance(item.get("name"), str):
            raise RunError("a lineage entry without a name", str(path), i, 1, line)
        out.append(item)
    return out


def _reject(name: str) -> Any:
    raise ValueError(f"{name} is not JSON")
