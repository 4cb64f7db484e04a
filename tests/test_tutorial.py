"""docs/tutorial.md runs as written: in an empty folder, its file is saved, its
edits (```diff blocks) applied and its commands (```sh blocks) run in order, and
every line of each ```text block after a command is a line that command printed.
So the tutorial's story (a warning, a claw that never holds, two evolutions, a
diff) is what gpdsl does today; a change to the defaults that alters it fails
here until the page is updated."""

from __future__ import annotations

import re
from pathlib import Path

from gpdsl.cli import main
from tests.docs_support import PAGES, block_commands, gpdsl_commands

PAGE = PAGES["docs/tutorial.md"]

#: (language, body, the prose before it) of every fenced block, in order.
BLOCKS = [(m.group(2), m.group(3), m.group(1))
          for m in re.finditer(r"((?:(?!```).)*?)```(\w+)\n(.*?)```", PAGE, flags=re.S)]


def _apply(diff: str, text: str) -> str:
    lines = diff.splitlines()
    old = [ln[1:] for ln in lines if ln.startswith("-")]
    new = [ln[1:] for ln in lines if ln.startswith("+")]
    assert len(old) == len(new) >= 1, diff
    for a, b in zip(old, new):
        assert text.count(a + "\n") == 1, f"the tutorial's edit does not apply: {a!r}"
        text = text.replace(a + "\n", b + "\n")
    return text


def test_the_tutorial_has_every_step() -> None:
    kinds = [lang for lang, _, _ in BLOCKS]
    assert kinds.count("gp") == 1 and kinds.count("diff") == 2
    # each edit is one line, shown as the line to find and its replacement
    for lang, body, _ in BLOCKS:
        if lang == "diff":
            assert [ln[0] for ln in body.splitlines()] == ["-", "+"]
    commands = gpdsl_commands(PAGE)
    assert {"check", "run", "evolve", "play", "diff"} <= {c[0] for c in commands}
    assert any("--trace" in c for c in commands)
    assert any("--seed-controller" in c for c in commands)


def test_the_tutorial_runs_as_written(tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    saved: Path | None = None
    printed: list[str] | None = None
    checked = 0
    for lang, body, before in BLOCKS:
        if lang == "gp":
            name = re.search(r"Save this as\s+`([\w.-]+)`", before).group(1)
            saved = tmp_path / name
            saved.write_text(body, encoding="utf-8")
        elif lang == "diff":
            assert saved is not None
            saved.write_text(_apply(body, saved.read_text(encoding="utf-8")), encoding="utf-8")
        elif lang == "sh":
            for words in block_commands(body):
                capsys.readouterr()
                code = main(words)
                out, err = capsys.readouterr()
                # diff exits 1 when the two differ, as diff(1) does
                assert code == (1 if words[0] == "diff" else 0), (words, err)
                printed = [ln.rstrip() for ln in (out + err).splitlines()]
        elif lang == "text":
            assert printed is not None, "a quoted output before any command"
            for line in body.splitlines():
                if line.strip():
                    assert line.rstrip() in printed, (line, printed)
                    checked += 1
    assert checked >= 25
    # The files the commands wrote are where the page says.
    assert (tmp_path / "runs" / "arch-tree-seed0" / "best.gp").is_file()
    assert (tmp_path / "runs" / "arch-tree-seed0-best.gif").is_file()
