"""The numeric table: every protected operator's edge cases, and totality."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gpdsl import semantics as S
from tests.conftest import examples

MAX = S.MAX
INF, NAN = math.inf, math.nan
anything = st.floats()  # NaN and +-inf included
nasty = [INF, -INF, NAN, 1e308, -1e308, MAX, -MAX, 0.0, -0.0, 5e-324, -5e-324, 709.0, 710.0,
         -746.0, 1.0, -1.0, 2.0, -8.0]


def bits(x: float) -> tuple[float, float]:
    """Value and sign: tells -0.0 from 0.0."""
    return (x, math.copysign(1.0, x))


# --- reading sensors ------------------------------------------------------------------

@pytest.mark.parametrize("raw, read", [
    (NAN, 0.0), (INF, MAX), (-INF, -MAX), (1e308, 1e308), (-0.0, -0.0), (5e-324, 5e-324),
    (3, 3.0), (True, 1.0), (10 ** 400, MAX), (-(10 ** 400), -MAX), (np.float64(2.5), 2.5),
    (np.float64("nan"), 0.0),
])
def test_num_sanitises_readings(raw: object, read: float) -> None:
    got = S.num(raw)
    assert type(got) is float
    assert bits(got) == bits(read)


def test_truth_of_contact_readings() -> None:
    assert S.truth(True) is True and S.truth(0) is False and S.truth(np.bool_(True)) is True


def test_finite_clamps_results() -> None:
    assert S.finite(INF) == MAX and S.finite(-INF) == -MAX and bits(S.finite(NAN)) == (0.0, 1.0)
    assert bits(S.finite(-0.0)) == (-0.0, -1.0) and S.finite(1e308) == 1e308


# --- protected operators, example by example -----------------------------------------

@pytest.mark.parametrize("a, b, want", [
    (1.0, 0.0, 1.0), (1.0, -0.0, 1.0), (0.0, 0.0, 1.0), (-5.0, 0.0, 1.0),  # Koza: x/0 = 1
    (MAX, 0.5, MAX), (-MAX, 0.5, -MAX), (1e308, 1e-308, MAX), (1.0, 5e-324, MAX),
    (6.0, 3.0, 2.0), (-0.0, 3.0, -0.0), (1.0, 1e308, 1e-308),
    (INF, 1.0, MAX), (1.0, INF, 1.0 / MAX), (NAN, 2.0, 0.0), (1.0, NAN, 1.0),
])
def test_div(a: float, b: float, want: float) -> None:
    assert bits(S.div(a, b)) == bits(want)


@pytest.mark.parametrize("x, want", [
    (0.0, 0.0), (-0.0, 0.0), (math.e, 1.0), (-math.e, 1.0), (5e-324, math.log(5e-324)),
    (MAX, math.log(MAX)), (-1.0, 0.0), (INF, math.log(MAX)), (NAN, 0.0),
])
def test_log(x: float, want: float) -> None:
    assert bits(S.log(x)) == bits(want)


@pytest.mark.parametrize("x, want", [
    (4.0, 2.0), (-4.0, 2.0), (-0.0, 0.0), (0.0, 0.0), (MAX, math.sqrt(MAX)),
    (-INF, math.sqrt(MAX)), (NAN, 0.0),
])
def test_sqrt_of_magnitude(x: float, want: float) -> None:
    assert bits(S.sqrt(x)) == bits(want)


@pytest.mark.parametrize("x, want", [
    (0.0, 1.0), (709.0, math.exp(709.0)), (709.78, math.exp(709.78)), (710.0, MAX),
    (1e308, MAX), (-746.0, 0.0), (-1e308, 0.0), (INF, MAX), (-INF, 0.0), (NAN, 1.0),
])
def test_exp_clamps_overflow(x: float, want: float) -> None:
    assert bits(S.exp(x)) == bits(want)


@pytest.mark.parametrize("a, b, want", [
    (2.0, 3.0, 8.0), (-2.0, 3.0, -8.0), (-2.0, 2.0, 4.0), (4.0, 0.5, 2.0),
    (-8.0, 1.0 / 3.0, 2.0),  # no real cube root of -8 for a float exponent: |a| ** b
    (0.0, -1.0, 1.0), (-0.0, -2.0, 1.0), (0.0, -0.5, 1.0),  # 0 ** negative: as x / 0
    (0.0, 0.0, 1.0), (7.0, 0.0, 1.0), (0.0, 2.0, 0.0), (-0.0, 3.0, -0.0),
    (10.0, 309.0, MAX), (-10.0, 309.0, -MAX), (-10.0, 310.0, MAX), (10.0, -400.0, 0.0),
    (-0.5, -1075.0, -MAX), (-10.0, 308.5, MAX), (1.0, 1e308, 1.0), (2.0, 1e308, MAX),
    (INF, 2.0, MAX), (NAN, 2.0, 0.0), (2.0, NAN, 1.0), (-INF, 3.0, -MAX),
])
def test_pow(a: float, b: float, want: float) -> None:
    assert bits(S.pow(a, b)) == bits(want)
    if math.isfinite(a) and math.isfinite(b):
        assert bits(S.pow_finite(a, b)) == bits(want)


@pytest.mark.parametrize("fn, a, b, want", [
    (S.add, MAX, MAX, MAX), (S.add, -MAX, -MAX, -MAX), (S.add, MAX, -MAX, 0.0),
    (S.add, -0.0, -0.0, -0.0), (S.add, INF, -INF, 0.0), (S.add, INF, 1.0, MAX),
    (S.sub, -MAX, MAX, -MAX), (S.sub, 1.0, 1.0, 0.0), (S.sub, NAN, 1.0, -1.0),
    (S.mul, 1e200, 1e200, MAX), (S.mul, -1e200, 1e200, -MAX), (S.mul, INF, 0.0, 0.0),
    (S.mul, -0.0, 5.0, -0.0),
])
def test_arithmetic_clamps(fn, a: float, b: float, want: float) -> None:  # type: ignore[no-untyped-def]
    assert bits(fn(a, b)) == bits(want)


def test_sin_cos_of_non_finite_do_not_raise() -> None:
    # math.sin(inf) raises ValueError; the language reads inf as MAX first.
    assert S.sin(INF) == math.sin(MAX) and S.cos(-INF) == math.cos(-MAX)
    assert S.sin(NAN) == 0.0 and S.cos(NAN) == 1.0
    assert bits(S.neg(0.0)) == (-0.0, -1.0) and S.neg(NAN) == -0.0


def test_comparisons_and_logic() -> None:
    assert S.gt(INF, MAX) is False  # both read as MAX
    assert S.ge(INF, MAX) is True and S.lt(NAN, 1.0) is True and S.le(-0.0, 0.0) is True
    assert S.xor(True, False) is True and S.xor(True, True) is False
    assert S.and_(True, False) is False and S.or_(False, True) is True
    assert S.not_(False) is True


def test_operator_tables_cover_the_language() -> None:
    from gpdsl.syntax import ast as A

    assert set(S.UNARY) == set(A.UNARY_NUM_OPS) | set(A.UNARY_BOOL_OPS)
    assert set(S.BINARY) == set(A.ARITH_OPS) | set(A.COMPARE_OPS) | set(A.LOGIC_OPS)


# --- actuator states ------------------------------------------------------------------------

@pytest.mark.parametrize("value, state", [
    (-1.5, 0), (-1.0, 1), (0.0, 1), (1.0, 1), (1.0000001, 2), (-MAX, 0), (MAX, 2),
    (True, 0), (False, 1),
])
def test_actuator_state(value: float | bool, state: int) -> None:
    assert S.actuator_state(value) == state


# --- totality --------------------------------------------------------------------------------

@settings(max_examples=examples(2000))
@given(st.sampled_from(sorted(k for k in S.UNARY if k != "not")),
       st.one_of(anything, st.sampled_from(nasty)))
def test_unary_operators_are_total(op: str, x: float) -> None:
    r = S.UNARY[op](x)
    assert type(r) is float and math.isfinite(r)


@settings(max_examples=examples(2000))
@given(st.sampled_from(["+", "-", "*", "/", "**"]),
       st.one_of(anything, st.sampled_from(nasty)), st.one_of(anything, st.sampled_from(nasty)))
def test_binary_operators_are_total(op: str, a: float, b: float) -> None:
    r = S.BINARY[op](a, b)
    assert type(r) is float and math.isfinite(r)
    for cmp in (">", ">=", "<", "<="):
        assert type(S.BINARY[cmp](a, b)) is bool


@settings(max_examples=examples(2000))
@given(st.one_of(anything, st.sampled_from(nasty)))
def test_sanitised_values_cancel_exactly(x: float) -> None:
    # What lets the simplifier rewrite x - x to 0 and x / x to 1.
    v = S.num(x)
    assert bits(S.sub(v, v)) == (0.0, 1.0)
    assert S.div(v, v) == 1.0
    assert S.ge(v, v) and not S.gt(v, v)
