"""Errors for bad input: every user mistake is a :class:`DslError` with a location.

The CLI prints them as ``FILE:LINE:COL: error: MESSAGE`` followed by the source
line and a caret, the way compilers and ruff do, and never as a traceback.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["DslError", "DslSyntaxError", "DslTypeError", "Pos"]


@dataclass(frozen=True, slots=True)
class Pos:
    """A place in a source file (1-based line and column)."""

    line: int
    column: int
    end_line: int | None = None
    end_column: int | None = None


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
        # Further errors found in the same pass (the checker reports them all).
        self.others: list[DslError] = []

    @property
    def errors(self) -> list[DslError]:
        """This error followed by every other error of the same pass."""
        return [self, *self.others]

    def render(self) -> str:
        """``FILE:LINE:COL: error: MESSAGE`` plus the source line and a caret, or
        ``FILE: error: MESSAGE`` for an error with no line (a file or a folder)."""
        if self.line <= 0:  # about a file or folder as a whole: no place to show
            return f"{self.filename}: error: {self.message}"
        head = f"{self.filename}:{self.line}:{self.column}: error: {self.message}"
        if self.source_line is None:
            return head
        text = self.source_line.rstrip("\n").expandtabs(1)
        if len(text) > 200:  # a line of binary junk must not flood the terminal
            start = max(0, self.column - 100)
            text = text[start : start + 200]
            caret_col = self.column - start
        else:
            caret_col = self.column
        caret = " " * max(0, caret_col - 1) + "^"
        return f"{head}\n    {text}\n    {caret}"

    def __str__(self) -> str:
        return self.render()

    @classmethod
    def at(
        cls, message: str, pos: Pos | None, filename: str, text: str | None
    ) -> DslError:
        """Build an error at ``pos`` in ``text`` (the whole source of ``filename``)."""
        line = pos.line if pos else 0
        column = pos.column if pos else 0
        source_line = None
        if text is not None and line > 0:
            lines = text.splitlines()
            if line <= len(lines):
                source_line = lines[line - 1]
        return cls(message, filename, line, column, source_line)


class DslSyntaxError(DslError):
    """The text is not a gpdsl program (it does not follow the grammar)."""


class DslTypeError(DslError):
    """The program parses but is ill-typed, names something unknown, or cannot be built."""
