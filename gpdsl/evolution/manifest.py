"""The checkpoint's manifest: what every file it vouches for holds.

Each ``checkpoint.json`` carries, under ``"manifest"``, the size and SHA-256 of
every file of the run as it stands when that generation is complete::

    "manifest": {"run.json": {"sha256": "…", "generations": 30},
                 "source.gp": {"size": 2375, "sha256": "…"}, "seeds.gp": {…},
                 "generations.jsonl": {"size": …, "sha256": …, "lines": 6},
                 "timing.jsonl": {"lines": 6},
                 "best.gp": {…},
                 "population/gen-0000.gp": {…}, "lineage/gen-0000.jsonl": {…}, …}

``--resume`` checks the directory against it (:func:`verify`) before it writes
anything, so a file deleted, shortened, replaced or edited since the checkpoint
(even a valid edit, such as a changed constant in a population) is an error
naming the file, not a run that silently diverges or ends with holes.

Three files may rightly differ from what the checkpoint says, because the
generation after it was under way when the run stopped: ``generations.jsonl``
and ``timing.jsonl`` may have more lines (the checkpoint vouches for its first
lines; the rest are trimmed), and ``best.gp`` may already hold the best of that
next generation (it names it; resume restores the checkpoint's).

``run.json`` is vouched for by the SHA-256 of its content without two entries:
``"source"``, the path the program was read from (two runs of the same program
read from different places are the same run, with the same checkpoint), and
the number of generations, which ``--resume --generations N`` changes before
the next checkpoint can record it (resume checks it against the checkpoint).

``timing.jsonl`` holds wall-clock times, which differ from run to run, while
the checkpoint must be the same for the same seed: so only its number of lines
is recorded, and each line is checked to be that generation's.

Checkpoints of older gpdsl versions have no manifest: for them only what can
be checked without one is (every population and lineage file is there, and
``generations.jsonl`` has a line for every generation).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gpdsl.evolution import rundir as R

__all__ = ["KEY", "INPUTS", "Damage", "entry", "digest", "run_entry", "build", "verify",
           "damage_error", "generation_files", "ahead_best"]

#: The checkpoint's key for the manifest.
KEY = "manifest"
#: What the run was started from: never recomputed, only checked.
INPUTS = ("run.json", "source.gp", "seeds.gp")


def digest(data: bytes) -> dict[str, Any]:
    return {"size": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def entry(path: Path) -> dict[str, Any]:
    """Size and SHA-256 of the file at ``path``."""
    return digest(path.read_bytes())


def generation_files(g: int) -> tuple[str, str]:
    """The relative paths of generation ``g``'s population and lineage."""
    return (f"population/gen-{g:04d}.gp", f"lineage/gen-{g:04d}.jsonl")


def build(root: Path, done: int) -> dict[str, Any]:
    """The manifest of the files in ``root`` as they are now, for a checkpoint of
    generation ``done`` (-1: only the files the run started from)."""
    files: dict[str, Any] = {"run.json": run_entry((root / "run.json").read_bytes())}
    files["source.gp"] = entry(root / "source.gp")
    if (root / "seeds.gp").exists():
        files["seeds.gp"] = entry(root / "seeds.gp")
    if done >= 0:
        files["generations.jsonl"] = {**_lines_digest(root / "generations.jsonl", done + 1),
                                      "lines": done + 1}
        files["timing.jsonl"] = {"lines": done + 1}
        files["best.gp"] = entry(root / "best.gp")
        for g in range(done + 1):
            for rel in generation_files(g):
                files[rel] = entry(root / rel)
    return files


def _run_content(data: bytes) -> tuple[str, int | None]:
    """SHA-256 of run.json's content without "source" and the number of
    generations (see the module notes), and that number."""
    run = json.loads(data.decode("utf-8"), parse_constant=_no_constant)
    if not isinstance(run, dict) or not isinstance(run.get("options"), dict):
        raise ValueError("not a run description")
    run = {k: v for k, v in run.items() if k != "source"}
    options = dict(run["options"])
    generations = options.pop("generations", None)
    run["options"] = options
    return hashlib.sha256(R.dumps(run).encode("utf-8")).hexdigest(), generations


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not JSON")


def run_entry(data: bytes) -> dict[str, Any]:
    """The manifest's entry for a ``run.json`` holding ``data``."""
    sha, generations = _run_content(data)
    return {"sha256": sha, "generations": generations}


def _lines_digest(path: Path, n: int) -> dict[str, Any]:
    data = path.read_bytes()
    lines = data.splitlines(keepends=True)[:n]
    return digest(b"".join(lines))


@dataclass(frozen=True, slots=True)
class Damage:
    """A file that is not what the checkpoint says it should be."""

    path: str  # relative to the run directory
    problem: str
    #: The generation whose files are needed to recompute it (-1: none, the
    #: file is one the run was started from and cannot be recomputed).
    generation: int


def _read(path: Path) -> bytes | None:
    """The file's bytes (None: it is not there)."""
    try:
        return path.read_bytes()
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError):
        return None
    except OSError as err:
        raise R.RunError(f"cannot read: {err.strerror or err}", str(path), 0, 0) from None


def _describe(data: bytes, want: dict[str, Any], done: int) -> str | None:
    got = digest(data)
    if got["size"] != want["size"]:
        return (f"{got['size']} bytes where generation {done}'s checkpoint says "
                f"{want['size']}")
    if got["sha256"] != want["sha256"]:
        return f"changed since generation {done}'s checkpoint (sha256 differs)"
    return None


def _generations_n(n: int) -> str:
    return f"{n} generation{'s' if n != 1 else ''}"


def _check_lines(data: bytes | None, n: int, kind: str) -> str | None:
    """Each of the first ``n`` lines is JSON naming its generation."""
    if data is None:
        return "missing"
    lines = data.split(b"\n")
    complete = lines[:-1]  # the last piece has no newline (usually empty)
    if len(complete) < n:
        return (f"shorter than the checkpoint says ({len(complete)} of "
                f"{_generations_n(n)})")
    for i, line in enumerate(complete[:n]):
        try:
            item = json.loads(line.decode("utf-8"))
        except (UnicodeDecodeError, ValueError):
            item = None
        if not isinstance(item, dict) or item.get("generation") != i:
            return f"line {i + 1} is not generation {i}'s {kind}"
    return None


def _malformed(root: Path) -> R.RunError:
    return R.RunError("malformed manifest; is this a gpdsl checkpoint?",
                      str(root / "checkpoint.json"), 0, 0)


def _run_json_ok(data: bytes, want: dict[str, Any], done: int) -> str | None:
    try:
        sha, _ = _run_content(data)
    except (UnicodeDecodeError, ValueError):
        return "not a run description in valid JSON"
    if sha != want["sha256"]:
        return (f"changed since generation {done}'s checkpoint (sha256 of its content "
                "differs)")
    return None


def ahead_best(data: bytes, done: int) -> bool:
    """Whether ``best.gp`` holds an individual of generation ``done + 1``: written
    by the generation under way when the run stopped, before its checkpoint."""
    g = done + 1
    mark = f"(generation {g}, individual g{g:04d}i"
    return any(line.startswith(R.FITNESS_COMMENT) and mark in line
               for line in data.decode("utf-8", "replace").splitlines())


def verify(root: Path, checkpoint: dict[str, Any]) -> list[Damage]:
    """Every file that is not what ``checkpoint`` vouches for (none: all is well).
    Reads only; raises a :class:`RunError` for a malformed manifest."""
    done = checkpoint["generation"]
    files = checkpoint.get(KEY)
    if files is None:
        return _verify_legacy(root, done)
    if not isinstance(files, dict) or not all(
            isinstance(k, str) and _known(k) and isinstance(v, dict)
            for k, v in files.items()):
        raise _malformed(root)
    damages: list[Damage] = []
    for rel, want in files.items():
        path = root / rel
        data = _read(path)
        if rel == "timing.jsonl":
            lines = want.get("lines")
            if not isinstance(lines, int):
                raise _malformed(root)
            problem = _check_lines(data, lines, "timing")
            if problem is not None:
                damages.append(Damage(rel, problem, lines - 1))
            continue
        if rel == "run.json":
            if not isinstance(want.get("sha256"), str):
                raise _malformed(root)
            problem = "missing" if data is None else _run_json_ok(data, want, done)
            if problem is not None:
                damages.append(Damage(rel, problem, -1))
            continue
        if not isinstance(want.get("size"), int) or not isinstance(want.get("sha256"), str):
            raise _malformed(root)
        generation = _generation_of(rel, done)
        if data is None:
            damages.append(Damage(rel, "missing", generation))
            continue
        if rel == "generations.jsonl":
            problem = None
            if len(data) < want["size"] or _describe(data[:want["size"]], want, done):
                lines = want.get("lines", done + 1)
                problem = _check_lines(data, lines, "statistics") or (
                    f"changed since generation {done}'s checkpoint (sha256 of its first "
                    f"{_generations_n(lines)} differs)")
        elif rel == "best.gp":
            problem = _describe(data, want, done)
            if problem is not None and ahead_best(data, done):
                problem = None  # resume restores the checkpoint's
        else:
            problem = _describe(data, want, done)
        if problem is not None:
            damages.append(Damage(rel, problem, generation))
    for g in range(done + 1):  # a manifest that lost entries vouches for too little
        for rel in generation_files(g):
            if rel not in files:
                raise _malformed(root)
    return damages


_NAMES = (*INPUTS, "generations.jsonl", "timing.jsonl", "best.gp")


def _known(rel: str) -> bool:
    """Whether ``rel`` names a file of the layout (never anything outside it)."""
    if rel in _NAMES:
        return True
    folder, _, name = rel.partition("/")
    ext = {"population": ".gp", "lineage": ".jsonl"}.get(folder)
    stem = name.removesuffix(ext) if ext and name.endswith(ext) else ""
    return stem.startswith("gen-") and len(stem) >= 8 and stem[4:].isdigit()


def _generation_of(rel: str, done: int) -> int:
    if rel in INPUTS:
        return -1
    stem = rel.rsplit("/", 1)[-1].split(".")[0]
    if stem.startswith("gen-") and stem[4:].isdigit():
        return int(stem[4:])
    return done


def _verify_legacy(root: Path, done: int) -> list[Damage]:
    damages = []
    for rel in ("run.json", "source.gp"):
        if not (root / rel).is_file():
            damages.append(Damage(rel, "missing", -1))
    for g in range(done + 1):
        for rel in generation_files(g):
            if not (root / rel).is_file():
                damages.append(Damage(rel, "missing", g))
    for rel, kind in (("generations.jsonl", "statistics"), ("timing.jsonl", "timing")):
        problem = _check_lines(_read(root / rel), done + 1, kind)
        if problem is not None:
            damages.append(Damage(rel, problem, done))
    if not (root / "best.gp").is_file():
        damages.append(Damage("best.gp", "missing", done))
    return damages


def damage_error(root: Path, damages: list[Damage], done: int) -> R.RunError:
    """One error per damaged file (the first carries what to do), ready to raise."""
    fixed = [d for d in damages if d.generation < 0]
    n = len(damages)
    them = "it" if n == 1 else "them"
    if fixed:
        names = ", ".join(d.path for d in fixed)
        advice = (f"nothing was changed. {names} cannot be recomputed (the run was "
                  f"started from {'it' if len(fixed) == 1 else 'them'}): put the original "
                  "back" + ("; then " if len(fixed) < n else "."))
        if len(fixed) < n:
            advice += f"recompute the rest from the run's seed with: gpdsl evolve --resume " \
                      f"{root} --repair"
    else:
        advice = (f"nothing was changed; recompute {them} from the run's seed with: "
                  f"gpdsl evolve --resume {root} --repair")
    first, *rest = damages
    more = f" ({n - 1} more damaged file{'s' if n > 2 else ''} below)" if rest else ""
    err = R.RunError(f"{first.problem}{more}; {advice}", str(root / first.path), 0, 0)
    err.others = [R.RunError(d.problem, str(root / d.path), 0, 0) for d in rest]
    return err


class DamagedRunError(R.RunError):
    """A run directory whose files are not what its checkpoint vouches for. Its
    text names every damaged file (``.others`` lists the rest one by one)."""

    def render(self) -> str:
        return "\n".join([R.RunError.render(self), *(e.render() for e in self.others)])


def verified_checkpoint(root: Path, label: str) -> dict[str, Any] | None:
    """The checkpoint of the run in ``root`` (None before its first), with every
    file it vouches for checked, for readers (``gpdsl.Run``, SPECs naming a
    run): a :class:`DamagedRunError` names each damaged file. A run being
    written may checkpoint again while it is checked (its files then run ahead
    of the checkpoint read), so damage counts only when the checkpoint did not
    change meanwhile. ``label`` is the run as the user named it."""
    import shlex

    path = root / "checkpoint.json"
    for _ in range(5):
        before = _read(path)
        try:
            checkpoint = R.read_checkpoint(root)
        except R.RunError as err:
            if _read(path) != before:
                continue
            err.message += ("; it records what every other file should hold, so it "
                            "cannot be recomputed: remove it, and gpdsl evolve --resume "
                            f"{shlex.quote(label)} redoes the run from its seed")
            raise
        if checkpoint is None:
            return None
        damages = verify(root, checkpoint)
        if not damages:
            return checkpoint
        if _read(path) != before:
            continue
        damage = damage_error(root, damages, checkpoint["generation"])
        out = DamagedRunError(f"the run is damaged: {damage.message}", damage.filename,
                              0, 0)
        out.others = damage.others
        raise out
    raise R.RunError("its checkpoint kept changing while it was read; try again", label, 0, 0)
