"""The documentation as the tests read it: the README (the front page) and
every page of the MkDocs site in ``docs/``, with their headed sections and code
blocks, so a test can find what it checks on whichever page it now lives."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

#: Every page, README first, then the site's pages in name order.
PAGES: dict[str, str] = {"README.md": (ROOT / "README.md").read_text(encoding="utf-8")} | {
    p.relative_to(ROOT).as_posix(): p.read_text(encoding="utf-8")
    for p in sorted((ROOT / "docs").glob("*.md"))}

README = PAGES["README.md"]

_HEADING = re.compile(r"^(#{1,6}) (.+)$", re.M)


def _headings(text: str) -> list[tuple[int, int, str]]:
    """(offset, level, title) of each heading outside code blocks."""
    out, fence = [], False
    offset = 0
    for line in text.splitlines(keepends=True):
        if line.startswith("```"):
            fence = not fence
        elif not fence and (m := _HEADING.match(line.rstrip("\n"))):
            out.append((offset, len(m.group(1)), m.group(2)))
        offset += len(line)
    return out


def section(title: str, page: str | None = None) -> str:
    """The section headed ``title`` (at any level, on exactly one page), up to the
    next heading of its level or higher."""
    found = []
    for name, text in PAGES.items():
        if page is not None and name != page:
            continue
        heads = _headings(text)
        for i, (start, level, head) in enumerate(heads):
            if head == title:
                end = next((o for o, lv, _ in heads[i + 1:] if lv <= level), len(text))
                found.append((name, text[start:end]))
    assert len(found) == 1, f"heading {title!r} is on {[n for n, _ in found] or 'no page'}"
    return found[0][1]


def blocks(text: str, lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", text, flags=re.S)


def all_blocks(lang: str, *, skip: tuple[str, ...] = ()) -> list[tuple[str, str]]:
    """(where, block) for every ``lang`` block of every page not in ``skip``."""
    return [(f"{name} {lang} block {i + 1}", block)
            for name, text in PAGES.items() if name not in skip
            for i, block in enumerate(blocks(text, lang))]


def block_commands(block: str) -> list[list[str]]:
    """The words after ``gpdsl`` of each command of one sh block."""
    out = []
    for line in block.splitlines():
        for part in line.split("#")[0].split("&&"):
            words = shlex.split(part)
            if words and words[0] == "gpdsl":
                out.append(words[1:])
    return out


def gpdsl_commands(text: str) -> list[list[str]]:
    """The words after ``gpdsl`` of each command in ``text``'s sh blocks."""
    return [words for block in blocks(text, "sh") for words in block_commands(block)]
