"""The TextMate grammar of ``editors/gpdsl.tmLanguage.json``, built from the lexer's lists.

Editors (VS Code, Sublime Text, TextMate, and everything built on vscode-textmate
or syntect) colour gpdsl with this grammar; Pygments (``pygmentize``, Sphinx,
MkDocs, the pages) with :class:`~gpdsl.highlight.lexer.GpdslLexer`. Both read
the same word lists and regular expressions, and tests/test_highlight.py runs
the real TextMate engine on every example to check that every character gets
the same class from both. Each scope matches a Pygments token type:

=======================================  =========================
TextMate scope                           Pygments token type
=======================================  =========================
``comment.line.number-sign.gpdsl``       Comment.Single
``keyword.declaration.gpdsl``            Keyword.Declaration (and ``let``)
``keyword.other.part.gpdsl``             Keyword (part kinds)
``keyword.control.gpdsl``                Keyword (if, then, for...)
``keyword.other.gpdsl``                  Keyword (options, settings, nop)
``keyword.operator.word.gpdsl``          Operator.Word
``constant.language.boolean.gpdsl``      Keyword.Constant
``support.function.builtin.gpdsl``       Name.Builtin (sensors)
``support.function.math.gpdsl``          Name.Function
``entity.name.type.gpdsl``               Name.Class (declared creature, controller, sequence)
``entity.name.variable.gpdsl``           Name.Variable (declared part or let)
``variable.other.property.gpdsl``        Name.Attribute (after ``.``)
``variable.other.gpdsl``                 Name
``constant.numeric.float.gpdsl``         Number.Float
``constant.numeric.integer.gpdsl``       Number.Integer
``keyword.operator.*.gpdsl``             Operator
``punctuation.*.gpdsl``                  Punctuation
``invalid.illegal.gpdsl``                Error
=======================================  =========================

``python -m gpdsl.highlight.textmate > editors/gpdsl.tmLanguage.json`` writes
the file; a test checks that the committed one is this module's output.
"""

from __future__ import annotations

import json
import re
import sys
from typing import Any

from gpdsl.highlight import lexer as L

__all__ = ["grammar", "grammar_json", "CONTROL", "SCOPE"]

SCOPE = "source.gpdsl"
#: The reserved words that steer a program rather than describe a part.
CONTROL: tuple[str, ...] = tuple(w for w in L.OTHER_KEYWORDS
                                 if w in ("for", "every", "if", "then", "else"))
_OTHER: tuple[str, ...] = tuple(w for w in L.OTHER_KEYWORDS if w not in CONTROL)
#: A name goes on while these follow. No pattern looks behind: the engine tries
#: the patterns in the lexer's order where the last token ended, so a word starts
#: exactly where Pygments starts it.
_WORD = "[A-Za-z0-9_]"


def _alt(names: tuple[str, ...] | frozenset[str]) -> str:
    return "|".join(sorted(names, key=lambda w: (-len(w), w)))


def _word(names: tuple[str, ...] | frozenset[str]) -> str:
    return f"(?:{_alt(names)})(?!{_WORD})"


def _introduces(begin: str, begin_scope: str, name_scope: str) -> dict[str, Any]:
    """A keyword (or ``.``) and the name after it, across whitespace, comments and
    line ends; anything but a name (or a reserved word) ends it with nothing
    named, as the lexer's ``default('#pop')`` does."""
    return {"begin": f"({begin})", "beginCaptures": {"1": {"name": begin_scope}},
            "end": f"(?!(?:{_alt(L.KEYWORDS)})(?!{_WORD}))({L.NAME})|(?=[^ \\t\\r\\n#])",
            "endCaptures": {"1": {"name": name_scope}},
            "patterns": [{"include": "#comment"}]}


def _match(regex: str, name: str) -> dict[str, str]:
    return {"match": regex, "name": name}


def grammar() -> dict[str, Any]:
    """The grammar as a JSON-ready dict."""
    ops = {"**": "arithmetic", "*": "arithmetic", "/": "arithmetic", "+": "arithmetic",
           "-": "arithmetic", ">=": "comparison", "<=": "comparison", ">": "comparison",
           "<": "comparison", "=": "assignment", "->": "arrow"}
    missing = set(L.OPERATORS) - set(ops)
    if missing:  # pragma: no cover - the lexer learnt an operator this table lacks
        raise ValueError(f"no scope for the operators {sorted(missing)}")
    punct = {"(": "punctuation.section.parens.begin", ")": "punctuation.section.parens.end",
             "{": "punctuation.section.braces.begin", "}": "punctuation.section.braces.end",
             ",": "punctuation.separator.comma", ";": "punctuation.terminator"}
    if set(L.PUNCTUATION) - set(punct) != {"."}:  # pragma: no cover
        raise ValueError("the lexer's punctuation changed")
    repository: dict[str, Any] = {
        "comment": {"match": "(#).*$", "name": "comment.line.number-sign.gpdsl",
                    "captures": {"1": {"name": "punctuation.definition.comment.gpdsl"}}},
        "declaration": _introduces(_word(L.DECLARATIONS), "keyword.declaration.gpdsl",
                                   "entity.name.type.gpdsl"),
        "part": _introduces(_word(L.PARTS), "keyword.other.part.gpdsl",
                            "entity.name.variable.gpdsl"),
        "let": _introduces(_word(L.LETS), "keyword.declaration.gpdsl",
                           "entity.name.variable.gpdsl"),
        "attribute": _introduces(r"\.", "punctuation.accessor.gpdsl",
                                 "variable.other.property.gpdsl"),
        "keywords": {"patterns": [
            _match(_word(L.WORD_OPERATORS), "keyword.operator.word.gpdsl"),
            _match(_word(L.CONSTANTS), "constant.language.boolean.gpdsl"),
            _match(_word(L.BUILTINS), "support.function.builtin.gpdsl"),
            _match(_word(L.FUNCTIONS), "support.function.math.gpdsl"),
            _match(_word(CONTROL), "keyword.control.gpdsl"),
            _match(_word(_OTHER), "keyword.other.gpdsl"),
        ]},
        "name": _match(L.NAME, "variable.other.gpdsl"),
        "number": {"patterns": [
            _match(L.FLOAT, "constant.numeric.float.gpdsl"),
            _match(L.INTEGER, "constant.numeric.integer.gpdsl"),
        ]},
        "operator": {"patterns": [
            _match(re.escape(op), f"keyword.operator.{ops[op]}.gpdsl") for op in L.OPERATORS]},
        "punctuation": {"patterns": [
            _match(re.escape(p), f"{punct[p]}.gpdsl") for p in L.PUNCTUATION if p != "."]},
        # the engine hands each line over with its "\n"
        "invalid": _match(r"[^ \t\r\n]", "invalid.illegal.gpdsl"),
    }
    order = ["comment", "declaration", "part", "let", "keywords", "name", "number", "attribute",
             "operator", "punctuation", "invalid"]
    return {
        "$schema": "https://raw.githubusercontent.com/martinring/tmlanguage/master/"
                   "tmlanguage.json",
        "name": "gpdsl",
        "scopeName": SCOPE,
        "fileTypes": ["gp"],
        "comment": "Generated by `python -m gpdsl.highlight.textmate` from the lexer's "
                   "word lists (gpdsl/highlight/lexer.py); edit that, not this file.",
        "patterns": [{"include": f"#{k}"} for k in order],
        "repository": repository,
    }


def grammar_json() -> str:
    """The file's text: the grammar, indented two spaces, with a final newline."""
    return json.dumps(grammar(), indent=2, ensure_ascii=False) + "\n"


if __name__ == "__main__":
    sys.stdout.write(grammar_json())
