"""Go to definition, find references, document symbols and renaming a let:
lookups in the index.

A name's key carries its scope (:mod:`gpdsl.lsp.index`), so ``fl_hip`` in a
controller ``for walker`` finds walker's joint and no other creature's.
"""

from __future__ import annotations

import re

from gpdsl.syntax.prescan import KEYWORDS
from gpdsl.lsp.analysis import Analysis
from gpdsl.lsp.index import Symbol
from gpdsl.lsp.tokens import Span

__all__ = ["definition", "references", "symbols", "rename", "RenameError"]

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


class RenameError(ValueError):
    """Why a rename cannot be done (shown to the user as it is)."""


def definition(analysis: Analysis, line: int, col: int) -> Span | None:
    """Where the name at ``(line, col)`` is declared (itself, on a declaration)."""
    occ = analysis.index.occurrence_at(line, col)
    if occ is None:
        return None
    found = analysis.index.definitions.get(occ.key)
    return found.span if found is not None else None


def references(analysis: Analysis, line: int, col: int,
               include_declaration: bool = True) -> list[Span]:
    """Every use of the name at ``(line, col)`` in its scope, in file order."""
    occ = analysis.index.occurrence_at(line, col)
    if occ is None:
        return []
    first = analysis.index.definitions.get(occ.key)
    return [o.span for o in analysis.index.references.get(occ.key, ())
            if include_declaration or o is not first]


def symbols(analysis: Analysis) -> list[Symbol]:
    """Declarations in file order, each with its parts or assignments."""
    return analysis.index.symbols


def rename(analysis: Analysis, line: int, col: int, new: str) -> list[Span] | None:
    """The spans to replace by ``new`` to rename the let at ``(line, col)`` (its
    definition and every reference), or None when the cursor is on no let.

    Only lets are renamed: their scope is one controller, so every use is in
    this file. Raises :class:`RenameError` when ``new`` is no name, a reserved
    word, another let of the controller or a part of its creature (a let may
    not share a part's name)."""
    occ = analysis.index.occurrence_at(line, col)
    if occ is None or occ.key[0] != "let":
        return None
    _, ctl, old = occ.key
    if not _IDENT.fullmatch(new):
        raise RenameError(f"'{new}' is not a name: a name is letters, digits and _, "
                          "not starting with a digit")
    if new in KEYWORDS:
        raise RenameError(f"'{new}' is a reserved word and cannot be used as a name")
    if new != old and ("let", ctl, new) in analysis.index.definitions:
        raise RenameError(f"controller '{ctl}' already has a let '{new}'")
    decl = analysis.module.find(ctl) if analysis.module is not None else None
    creature = analysis.creatures.get(getattr(decl, "creature", ""))
    if creature is not None and any(getattr(p, "name", None) == new for p in creature.body):
        raise RenameError(f"'{new}' is a part of creature '{creature.name}'; a let may not "
                          "share a part's name")
    return [o.span for o in analysis.index.references.get(occ.key, ())]
