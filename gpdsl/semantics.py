"""The numeric semantics of gpdsl expressions: one table, in one place.

Every well-typed expression is a *total* function of the sensor readings: for
every input (``+-inf``, ``NaN`` and ``+-1e308`` included) it returns a finite
float or a bool and never raises. Two rules make that true:

1. **Sensor readings are sanitised when read** (:func:`num`): ``NaN`` becomes
   ``0.0``, ``+-inf`` becomes ``+-MAX`` (the largest finite float). So every
   ``Num`` value inside an evaluation is finite.
2. **Every operator maps finite operands to a finite result** (Koza's
   protected operators): division by zero gives ``1.0``, ``sqrt`` and ``log``
   take the magnitude, overflow clamps to ``+-MAX`` (:func:`finite`).

Because of rule 1 no operator ever sees ``NaN``, so ``x - x`` is exactly
``0.0`` and ``x >= x`` is ``true`` for every ``Num`` subtree ``x``: the
simplifier relies on it. Each function here is still total on its own: a
non-finite operand is first mapped like a sensor reading.

The reference interpreter, the constant folder of the simplifier and (for the
operators it does not inline) the compiler all call these functions, so the
three cannot drift apart. ``docs/semantics.md`` is this table for users.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from typing import Any

__all__ = [
    "MAX", "EXP_SAFE", "num", "truth", "finite", "actuator_state",
    "neg", "sin", "cos", "sqrt", "log", "exp",
    "add", "sub", "mul", "div", "pow", "pow_finite",
    "gt", "ge", "lt", "le", "and_", "or_", "xor", "not_",
    "UNARY", "BINARY",
]

#: The largest finite float: the clamp bound of every Num result.
MAX: float = sys.float_info.max
#: ``math.exp(x)`` is finite for every ``x`` below this (log(MAX) = 709.7827...).
EXP_SAFE: float = 709.78


def num(x: object) -> float:
    """A Num sensor reading as the language sees it: a finite float.

    ``NaN -> 0.0``, ``+inf -> MAX``, ``-inf -> -MAX``; ints, bools and numpy
    floats are converted with ``float`` (an int too large for a float clamps).
    """
    if type(x) is not float:
        try:
            x = float(x)  # type: ignore[arg-type]
        except OverflowError:  # an int beyond float range
            return MAX if x > 0 else -MAX  # type: ignore[operator]
    if x - x:  # nonzero (NaN) exactly when x is NaN or infinite
        return 0.0 if x != x else (MAX if x > 0.0 else -MAX)
    return x


def truth(x: object) -> bool:
    """A Bool sensor reading (``contact``) as the language sees it."""
    return bool(x)


def finite(r: float) -> float:
    """Clamp an operator's raw float result into ``[-MAX, MAX]`` (``NaN -> 0.0``).

    Within an evaluation only overflow (``+-inf``) reaches this: finite
    operands of ``+ - * /`` never make ``NaN``.
    """
    if r - r:
        return 0.0 if r != r else (MAX if r > 0.0 else -MAX)
    return r


def actuator_state(value: float | bool) -> int:
    """The actuator state index a root value selects (``ast.STATES`` order).

    Num (spring, angular spring, motor): ``< -1 -> 0``, ``> 1 -> 2``, else ``1``.
    Bool (claw): ``True -> 0`` (grip), ``False -> 1`` (release).
    """
    if isinstance(value, bool):
        return 0 if value else 1
    return 0 if value < -1.0 else (2 if value > 1.0 else 1)


# --- unary Num operators ------------------------------------------------------
# The `if x - x: x = num(x)` guard costs one subtraction on finite input and
# makes each function total on its own.

def neg(x: float) -> float:
    if x - x:
        x = num(x)
    return -x


def sin(x: float) -> float:
    if x - x:
        x = num(x)
    return math.sin(x)


def cos(x: float) -> float:
    if x - x:
        x = num(x)
    return math.cos(x)


def sqrt(x: float) -> float:
    """Koza's protected square root: ``sqrt(|x|)``."""
    if x - x:
        x = num(x)
    return math.sqrt(abs(x))


def log(x: float) -> float:
    """Koza's protected logarithm: ``log(|x|)``, and ``log(0) = 0``."""
    if x - x:
        x = num(x)
    return math.log(abs(x)) if x else 0.0


def exp(x: float) -> float:
    """``e**x``, clamped to ``MAX`` on overflow (underflow gives ``0.0``)."""
    if x - x:
        x = num(x)
    try:
        return math.exp(x)
    except OverflowError:
        return MAX


# --- binary Num operators -------------------------------------------------------

def add(a: float, b: float) -> float:
    if a - a:
        a = num(a)
    if b - b:
        b = num(b)
    return finite(a + b)


def sub(a: float, b: float) -> float:
    if a - a:
        a = num(a)
    if b - b:
        b = num(b)
    return finite(a - b)


def mul(a: float, b: float) -> float:
    if a - a:
        a = num(a)
    if b - b:
        b = num(b)
    return finite(a * b)


def div(a: float, b: float) -> float:
    """Koza's protected division: ``a / 0 = 1.0`` (for ``+0.0`` and ``-0.0``)."""
    if a - a:
        a = num(a)
    if b - b:
        b = num(b)
    if b == 0.0:
        return 1.0
    return finite(a / b)


def pow(a: float, b: float) -> float:  # noqa: A001 - the language's name for **
    """``a ** b``: the real power where it exists, otherwise protected.

    * ``a < 0`` with a non-integral ``b`` (no real result): ``|a| ** b``;
    * ``0 ** b`` with ``b < 0`` (a division by zero): ``1.0``, as for ``/``;
    * overflow: ``+-MAX`` with the sign of the true result (negative only for
      ``a < 0`` and an odd integral ``b``); underflow gives zero.
    """
    if a - a:
        a = num(a)
    if b - b:
        b = num(b)
    return pow_finite(a, b)


def pow_finite(a: float, b: float) -> float:
    """:func:`pow` for finite operands (what compiled code calls: its operands
    are always finite, so it skips the sanitising)."""
    try:
        return math.pow(a, b)
    except ValueError:  # a == 0 and b < 0, or a < 0 and b not integral
        if a == 0.0:
            return 1.0
        try:
            return math.pow(-a, b)
        except OverflowError:
            return MAX
    except OverflowError:
        return -MAX if a < 0.0 and b % 2.0 == 1.0 else MAX


# --- comparisons and logic ----------------------------------------------------------
# Operands are finite, so these are the ordinary IEEE comparisons (and -0.0 == 0.0).

def gt(a: float, b: float) -> bool:
    return num(a) > num(b)


def ge(a: float, b: float) -> bool:
    return num(a) >= num(b)


def lt(a: float, b: float) -> bool:
    return num(a) < num(b)


def le(a: float, b: float) -> bool:
    return num(a) <= num(b)


def and_(a: bool, b: bool) -> bool:
    return bool(a) and bool(b)


def or_(a: bool, b: bool) -> bool:
    return bool(a) or bool(b)


def xor(a: bool, b: bool) -> bool:
    return bool(a) is not bool(b)


def not_(a: bool) -> bool:
    return not a


# The operands are typed Any: a Num operator takes floats and a Bool one bools,
# which the checker guarantees per node, not a table keyed by name.

#: Unary operator name (as in ``ast.Unary.op``) -> its function.
UNARY: dict[str, Callable[[Any], float | bool]] = {
    "-": neg, "sin": sin, "cos": cos, "sqrt": sqrt, "log": log, "exp": exp,
    "not": not_,
}

#: Binary operator name (as in ``ast.Binary.op``) -> its function.
BINARY: dict[str, Callable[[Any, Any], float | bool]] = {
    "+": add, "-": sub, "*": mul, "/": div, "**": pow,
    ">": gt, ">=": ge, "<": lt, "<=": le,
    "and": and_, "or": or_, "xor": xor,
}
