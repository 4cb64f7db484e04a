"""Quick fixes: a diagnostic that says "did you mean 'X'?" offers to write X.

Pure, like :mod:`~gpdsl.lsp.analysis`: the server turns each :class:`Fix` into
an LSP code action of kind ``quickfix`` that replaces the misspelt name (one
token, found inside the diagnostic's span among the names the message quotes)
with the name the message suggests.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from gpdsl.lsp.analysis import Analysis, Diagnostic
from gpdsl.lsp.tokens import Span

__all__ = ["Fix", "quick_fixes"]

_MEANT = re.compile(r"did you mean '([^']+)'\?")
_QUOTED = re.compile(r"'([^']+)'")


@dataclass(frozen=True, slots=True)
class Fix:
    """Replace ``span`` (one token) with ``text``; ``diagnostic`` is what it fixes."""

    title: str
    span: Span
    text: str
    diagnostic: Diagnostic


def _overlaps(a: Span, b: Span) -> bool:
    return (a.line, a.col) <= (b.end_line, b.end_col) and \
        (b.line, b.col) <= (a.end_line, a.end_col)


def quick_fixes(a: Analysis, where: Span) -> list[Fix]:
    """The fixes of the diagnostics that touch ``where`` (the editor's selection
    or cursor), in the diagnostics' order."""
    out: list[Fix] = []
    for d in a.diagnostics:
        meant = _MEANT.search(d.message)
        if meant is None or not _overlaps(d.span, where):
            continue
        want = meant.group(1)
        named = set(_QUOTED.findall(d.message[:meant.start()])) - {want}
        first = a.lexed.before(d.span.line, d.span.col)
        for tok in a.lexed.tokens[first:]:
            if (tok.line, tok.col) > (d.span.end_line, d.span.end_col):
                break
            if tok.value in named:
                out.append(Fix(f"Change '{tok.value}' to '{want}'", tok.span, want, d))
                break
    return out
