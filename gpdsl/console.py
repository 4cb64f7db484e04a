"""What every subcommand shares at the terminal: argument types and how errors print.

It sits below every ``command.py`` module (``gpdsl/evolution/command.py``,
``gpdsl/show/command.py``, ...) and below :mod:`gpdsl.cli`, which imports
them all, so no subcommand has to import the CLI that imports it.
"""

from __future__ import annotations

import argparse
import math
from decimal import ROUND_HALF_UP, Context, Decimal
import os
import sys

from gpdsl.errors import DslError

__all__ = ["seconds_arg", "use_color", "report", "cm"]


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


def cm(value: float, *, grouping: bool = True) -> str:
    """A distance for people, as the CLI, every page and the GIF show it: to
    0.1 cm, and never ``-0.0`` (a creature that did not move went -6.5e-09 cm,
    which is 0.0 cm to anyone reading). Halves round away from zero on the
    float's exact value, as JavaScript's ``toFixed`` does, so the player's
    read-out and the GIF never disagree on a frame (``f"{x:.1f}"`` would round
    0.25 to even)."""
    x = float(value)
    if not math.isfinite(x):
        return str(x)
    # Precision for every digit of the largest float.
    exact = Decimal(x).quantize(Decimal("0.1"), context=Context(prec=400,
                                                                rounding=ROUND_HALF_UP))
    text = f"{exact:,}" if grouping else str(exact)
    return "0.0" if text == "-0.0" else text
