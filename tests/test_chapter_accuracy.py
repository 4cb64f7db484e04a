"""What gpdsl says about its source chapter is what the chapter says (issue 19,
item 11): ``--chapter`` restores the chapter's operators and nothing it does not
give; the values once taken for the chapter's are called gpdsl 0.1's; and the
quotation genome/limits.py had invented is gone."""

from __future__ import annotations

import re
import pytest

from tests.docs_support import ROOT, section

def _help(capsys) -> str:
    from gpdsl.cli import main

    with pytest.raises(SystemExit):
        main(["evolve", "--help"])
    return " ".join(capsys.readouterr().out.split())


def test_chapter_in_help_restores_the_operators_only(capsys) -> None:
    text = _help(capsys)
    chapter = text[text.index("--chapter "):]
    assert chapter.startswith("--chapter the seed chapter's operators, and only those")
    assert "the chapter gives no population, selection, rates or limits" in chapter


def test_the_docs_call_gpdsl_0_1s_values_its_own_not_the_chapters() -> None:
    text = " ".join(section("Evolution").split())
    assert "the chapter names no population, selection, rates, control period or limits" \
        in text
    said = re.search(r"Values sometimes taken for the chapter's \((.*?)\) were gpdsl 0\.1's "
                     r"defaults", text)
    assert said is not None
    for value in ("tournament 3", "crossover rate 0.9", "mutation rate 0.1",
                  "a 0.25 s tick", "initial depths 2..6"):
        assert value in said.group(1)
    # and where the chapter's words are read, the reading is said
    assert "read here as the signed displacement" in text
    assert "bro and sis are then no longer each other's complement" in text


def test_the_quotation_once_invented_is_gone() -> None:
    # genome/limits.py quoted the chapter as saying "lengths may change"; it
    # does not (its 6.3.1 cuts each parent at its own point).
    limits = (ROOT / "gpdsl" / "genome" / "limits.py").read_text(encoding="utf-8")
    assert '"lengths may change"' not in limits
    assert "cuts each parent at its own random point" in " ".join(limits.split())
