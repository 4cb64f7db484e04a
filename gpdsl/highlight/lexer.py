"""A Pygments lexer for gpdsl, built from the language's own word lists.

Every reserved word of the parser (:data:`gpdsl.syntax.prescan.KEYWORDS`) gets a
keyword class; which one is decided by the lists that define the language, so a
word added to the grammar is highlighted as a keyword without touching this
file:

================================  ===================  ====================================
words                             token type           from
================================  ===================  ====================================
``creature`` ``controller`` ...   Keyword.Declaration  the three declarations
``let``                           Keyword.Declaration  a controller's shared subexpression
``bone`` ``joint`` ``spring`` ... Keyword              the part classes' ``kind``
``and`` ``or`` ``xor`` ``not``    Operator.Word        ``ast.LOGIC_OPS``, ``UNARY_BOOL_OPS``
``true`` ``false``                Keyword.Constant     the grammar's two constants
``contact`` ``angle`` ...         Name.Builtin         ``ast.SENSORS``
``sin`` ``cos`` ...               Name.Function        ``prescan.MATH_FUNCTIONS``
every other reserved word         Keyword              ``prescan.KEYWORDS``
================================  ===================  ====================================

The name a declaration introduces is ``Name.Class`` (after ``creature``,
``controller``, ``sequence``) or ``Name.Variable`` (after a part kind: the
bone, joint, spring... being declared, or after ``let``: the let being
defined); the word after a ``.`` (a bone's
``start``/``mid``/``end``, a command's state) is ``Name.Attribute``; every other
name is ``Name``. Newlines carry no meaning in gpdsl, so whitespace and comments
may stand between a keyword and the name it declares. Numbers are
``Number.Float`` (with a point or an exponent) or ``Number.Integer``, exactly as
the grammar's ``NUMBER`` reads them (``-`` is always the operator).

Anything the grammar has no token for (``@``, a non-ASCII letter) is an
``Error`` token, one character each; valid programs never produce one.
"""

from __future__ import annotations

import re
from collections.abc import Iterable

from pygments.lexer import RegexLexer, default, words
from pygments.token import (Comment, Error, Keyword, Name, Number, Operator, Punctuation,
                            Whitespace)

from gpdsl.syntax.ast import ARITH_OPS, CLOCK, COMPARE_OPS, LOGIC_OPS, SENSORS, UNARY_BOOL_OPS
from gpdsl.syntax.decls import AngularSpring, Bone, Claw, Joint, Motor, Spring
from gpdsl.syntax.prescan import KEYWORDS, MATH_FUNCTIONS

__all__ = ["GpdslLexer", "DECLARATIONS", "LETS", "PARTS", "WORD_OPERATORS", "CONSTANTS",
           "BUILTINS", "FUNCTIONS", "OTHER_KEYWORDS", "OPERATORS", "PUNCTUATION", "NAME",
           "FLOAT", "INTEGER", "WHITESPACE", "COMMENT"]

#: The grammar's NAME and NUMBER (ASCII only, as in gpdsl.lark), split into the
#: float and integer forms; a name ends where the grammar's NAME would end.
NAME = r"[A-Za-z_][A-Za-z0-9_]*"
FLOAT = r"(?:[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|[0-9]+[eE][+-]?[0-9]+"
INTEGER = r"[0-9]+"
WHITESPACE = r"[ \t\r\n]+"
COMMENT = r"#[^\n]*"
_END = r"(?![A-Za-z0-9_])"

DECLARATIONS: tuple[str, ...] = ("creature", "controller", "sequence")
#: The statement that names a subexpression (the name after it is declared).
LETS: tuple[str, ...] = ("let",)
PARTS: tuple[str, ...] = tuple(
    c.kind for c in (Bone, Joint, Spring, Claw, AngularSpring, Motor))
WORD_OPERATORS: tuple[str, ...] = (*LOGIC_OPS, *UNARY_BOOL_OPS)
CONSTANTS: tuple[str, ...] = ("true", "false")
#: The sensors called with parts; the clock ``time`` is a reserved word of the
#: grammar, written bare, so it is highlighted as a keyword.
BUILTINS: tuple[str, ...] = tuple(s for s in SENSORS if s != CLOCK)
FUNCTIONS: tuple[str, ...] = tuple(MATH_FUNCTIONS)
_CLASSIFIED = frozenset((*DECLARATIONS, *LETS, *PARTS, *WORD_OPERATORS, *CONSTANTS, *BUILTINS,
                         *FUNCTIONS))
#: The rest: ``for``, ``every``, ``if``/``then``/``else``, ``nop``, ``time``, the
#: options and the world settings.
OTHER_KEYWORDS: tuple[str, ...] = tuple(sorted(KEYWORDS - _CLASSIFIED))
#: Every operator of the grammar, longest first so ``**`` is not read as two ``*``.
OPERATORS: tuple[str, ...] = tuple(sorted({*ARITH_OPS, *COMPARE_OPS, "=", "->"},
                                          key=lambda s: (-len(s), s)))
PUNCTUATION = "(){},.;"

if not _CLASSIFIED <= KEYWORDS:  # pragma: no cover - a list above names a non-keyword
    raise ImportError(f"not reserved words: {sorted(_CLASSIFIED - KEYWORDS)}")

_OPERATOR_RE = "|".join(re.escape(op) for op in OPERATORS)
_NOT_KEYWORD = r"(?!(?:%s)%s)" % ("|".join(sorted(KEYWORDS, key=lambda w: (-len(w), w))), _END)


def _name_after(token: object) -> list[tuple[object, ...] | default]:
    """A state that reads the one name a keyword (or a ``.``) introduces, across
    whitespace and comments; anything else ends it untouched."""
    return [(WHITESPACE, Whitespace), (COMMENT, Comment.Single),
            (_NOT_KEYWORD + NAME, token, "#pop"), default("#pop")]


def _keywords(names: Iterable[str]) -> words:
    return words(tuple(sorted(names, key=lambda w: (-len(w), w))), suffix=_END)


class GpdslLexer(RegexLexer):
    """gpdsl: creatures, tree controllers and sequences of commands."""

    name = "gpdsl"
    aliases = ["gpdsl", "gp"]
    filenames = ["*.gp"]
    mimetypes = ["text/x-gpdsl"]

    tokens = {
        "root": [
            (WHITESPACE, Whitespace),
            (COMMENT, Comment.Single),
            (_keywords(DECLARATIONS), Keyword.Declaration, "declared-type"),
            (_keywords(PARTS), Keyword, "declared-part"),
            (_keywords(LETS), Keyword.Declaration, "declared-part"),
            (_keywords(WORD_OPERATORS), Operator.Word),
            (_keywords(CONSTANTS), Keyword.Constant),
            (_keywords(BUILTINS), Name.Builtin),
            (_keywords(FUNCTIONS), Name.Function),
            (_keywords(OTHER_KEYWORDS), Keyword),
            (NAME, Name),
            (FLOAT, Number.Float),
            (INTEGER, Number.Integer),
            (r"\.", Punctuation, "attribute"),
            (_OPERATOR_RE, Operator),
            ("[%s]" % re.escape(PUNCTUATION), Punctuation),
            (r"[^ \t\r\n]", Error),
        ],
        "declared-type": _name_after(Name.Class),
        "declared-part": _name_after(Name.Variable),
        "attribute": _name_after(Name.Attribute),
    }

    @staticmethod  # as Pygments' metaclass makes it anyway (and its stubs say)
    def analyse_text(text: str) -> float:
        """A file that starts (after comments) with a gpdsl declaration."""
        m = re.match(r"(?:\s+|#[^\n]*)*(creature|controller|sequence)\s+%s\s*(\{|for\b)" % NAME,
                     text)
        return 0.5 if m else 0.0

