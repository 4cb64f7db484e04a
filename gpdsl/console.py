"""What every subcommand shares at the terminal: argument types and how errors print.

It sits below every ``command.py`` module (``gpdsl/world/command.py``,
``gpdsl/evolution/command.py``, ...) and below :mod:`gpdsl.cli`, which imports
them all, so no subcommand has to import the CLI that imports it.
"""

from __future__ import annotations

import argparse
import math
import os
import sys

from gpdsl.errors import DslError

__all__ = ["seconds_arg", "use_color", "report"]


def seconds_arg(text: str) -> float:
    """argparse type of every ``--seconds``-like option: (0, 3600] seconds."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number of seconds: {text!r}") from None
    if not (math.isfinite(value) and 0 < value <= 3600):
        raise argparse.ArgumentTypeError(f"must be between 0 and 3600 seconds, found {text}")
    return value


def use_color(stream: object) -> bool:
    """Colour for a terminal, never when piped; NO_COLOR and FORCE_COLOR win."""
    if os.environ.get("NO_COLOR"):
        return False
    if os.environ.get("FORCE_COLOR"):
        return True
    return bool(getattr(stream, "isatty", lambda: False)())


def report(err: DslError, stream: object = None) -> None:
    """Print every error of ``err`` to ``stream`` (stderr by default)."""
    out = stream or sys.stderr
    color = use_color(out)
    for e in err.errors:
        text = e.render()
        if color:
            head, _, rest = text.partition("\n")
            head = head.replace(": error:", ": \x1b[1;31merror\x1b[0m:", 1)
            text = f"\x1b[1m{head}\x1b[0m" + ("\n" + rest if rest else "")
        print(text, file=out)  # type: ignore[arg-type]
