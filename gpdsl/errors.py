"""Errors for bad input: every user mistake is a :class:`DslError` with a location.

The CLI prints them as ``FILE:LINE:COL: error: MESSAGE`` followed by the source
line and a caret, the way compilers and ruff do, and never as a traceback.

A *line* is what lark counts: text between two ``\n`` (a ``\r`` before the ``\n``
is part of no line's shown text). :func:`source_lines` is that one definition;
``str.splitlines`` (which also breaks at ``\f``, ``\v``, ``\x1c``-``\x1e``, U+0085,
U+2028, U+2029 and a lone ``\r``) must not be used to find a line by number.

A :class:`DslWarning` (from :mod:`gpdsl.lint`) is located and printed the same
way, with ``warning`` for ``error``; it is never raised: a program with
warnings is still a valid program.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import TypeVar

__all__ = ["DslError", "DslSyntaxError", "DslTypeError", "DslWarning", "Pos", "source_lines"]


@dataclass(frozen=True, slots=True)
class Pos:
    """A place in a source file (1-based line and column)."""

    line: int
    column: int
    end_line: int | None = None
    end_column: int | None = None


def source_lines(text: str) -> list[str]:
    """The lines of ``text`` as gpdsl (and lark) number them: split at ``\n`` only,
    a final ``\n`` ending the last line rather than starting an empty one; a
    ``\r`` ending a line (``\r\n`` files) is dropped."""
    lines = text.split("\n")
    if len(lines) > 1 and lines[-1] == "":
        lines.pop()
    return [ln[:-1] if ln.endswith("\r") else ln for ln in lines]


@functools.lru_cache(maxsize=2)
def _lines_of(text: str) -> list[str]:
    # A checker reporting thousands of errors in one big file splits it once.
    return source_lines(text)


def _locate(pos: Pos | None, text: str | None) -> tuple[int, int, str | None]:
    """Line, column and source line of ``pos`` in ``text`` (0, 0, None: nowhere)."""
    line = pos.line if pos else 0
    column = pos.column if pos else 0
    source_line = None
    if text is not None and line > 0:
        lines = _lines_of(text)
        if line <= len(lines):
            source_line = lines[line - 1]
    return line, column, source_line


def _end(pos: Pos | None, line: int) -> tuple[int | None, int | None]:
    """Where the node at ``pos`` ends, when known and located at all."""
    if pos is None or pos.end_line is None or line <= 0:
        return None, None
    return pos.end_line, pos.end_column


def _render(severity: str, message: str, filename: str, line: int, column: int,
            source_line: str | None) -> str:
    """``FILE:LINE:COL: SEVERITY: MESSAGE`` plus the source line and a caret, or
    ``FILE: SEVERITY: MESSAGE`` when there is no line (a file or a folder)."""
    if line <= 0:  # about a file or folder as a whole: no place to show
        return f"{filename}: {severity}: {message}"
    head = f"{filename}:{line}:{column}: {severity}: {message}"
    if source_line is None:
        return head
    text = source_line.rstrip("\r\n")
    if len(text) > 200:  # a line of binary junk must not flood the terminal
        start = max(0, column - 100)
        text = text[start : start + 200]
        caret_col = column - start
    else:
        caret_col = column
    # Tabs count one column, as lark counts them; anything unprintable (a control
    # character, a line separator) shows as '?', so the caret stays in place and
    # the terminal is safe.
    text = "".join(c if c.isprintable() else " " if c == "\t" else "?" for c in text)
    caret = " " * max(0, caret_col - 1) + "^"
    return f"{head}\n    {text}\n    {caret}"


class DslError(Exception):
    """A mistake in a gpdsl program, located in its source."""

    def __init__(
        self,
        message: str,
        filename: str = "<string>",
        line: int = 0,
        column: int = 0,
        source_line: str | None = None,
    ) -> None:
        super().__init__(message)
        self.message = message
        self.filename = filename
        self.line = line
        self.column = column
        self.source_line = source_line
        # Where the mistake ends (1-based, exclusive column), when it is a node
        # of the program: an editor underlines all of it, not just its start.
        self.end_line: int | None = None
        self.end_column: int | None = None
        # Further errors found in the same pass (the checker reports them all).
        self.others: list[DslError] = []

    @property
    def errors(self) -> list[DslError]:
        """This error followed by every other error of the same pass."""
        return [self, *self.others]

    def render(self) -> str:
        """``FILE:LINE:COL: error: MESSAGE`` plus the source line and a caret, or
        ``FILE: error: MESSAGE`` for an error with no line (a file or a folder)."""
        return _render("error", self.message, self.filename, self.line, self.column,
                       self.source_line)

    def __str__(self) -> str:
        return self.render()

    @classmethod
    def at(
        cls: type[_E], message: str, pos: Pos | None, filename: str, text: str | None
    ) -> _E:
        """Build an error at ``pos`` in ``text`` (the whole source of ``filename``)."""
        line, column, source_line = _locate(pos, text)
        err = cls(message, filename, line, column, source_line)
        err.end_line, err.end_column = _end(pos, line)
        return err


#: ``DslTypeError.at(...)`` is a DslTypeError: :meth:`DslError.at` builds its own class.
_E = TypeVar("_E", bound=DslError)


class DslSyntaxError(DslError):
    """The text is not a gpdsl program (it does not follow the grammar)."""


class DslTypeError(DslError):
    """The program parses but is ill-typed, names something unknown, or cannot be built."""


@dataclass(frozen=True, slots=True)
class DslWarning:
    """Something legal but almost certainly a mistake, located in its source.

    Same ``filename``/``line``/``column``/``message``/``source_line`` as a
    :class:`DslError`, rendered ``FILE:LINE:COL: warning: MESSAGE`` with the
    source line and a caret. Not an exception: warnings are returned
    (:func:`gpdsl.lint.warnings`), never raised.
    """

    message: str
    filename: str = "<string>"
    line: int = 0
    column: int = 0
    source_line: str | None = field(default=None, compare=False, repr=False)
    #: where the part warned about ends (as :attr:`DslError.end_line`), if known
    end_line: int | None = field(default=None, compare=False, repr=False)
    end_column: int | None = field(default=None, compare=False, repr=False)

    def render(self) -> str:
        return _render("warning", self.message, self.filename, self.line, self.column,
                       self.source_line)

    def __str__(self) -> str:
        return self.render()

    @classmethod
    def at(cls, message: str, pos: Pos | None, filename: str,
           text: str | None) -> DslWarning:
        """A warning at ``pos`` in ``text`` (the whole source of ``filename``)."""
        line, column, source_line = _locate(pos, text)
        return cls(message, filename, line, column, source_line, *_end(pos, line))
