"""Tests of dualquat.dual_number: dual arithmetic, dual functions, dual vectors, DualNumber."""

from __future__ import annotations

import pickle
import re
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal

from dualquat.dual_number import (
    DualNumber,
    add,
    arctan2,
    conjugate,
    cos,
    divide,
    exp,
    log,
    multiply,
    power,
    scale,
    sin,
    sqrt,
    subtract,
    tan,
    vector_cross,
    vector_dot,
    vector_scale,
)
from dualquat.errors import DualQuatError, NonFiniteError, ShapeError, ZeroNormError

RTOL = 1e-12


def dual(a: Any, b: Any) -> np.ndarray:
    """Stack real and dual parts into a (..., 2) array (test helper, independent of the module)."""
    a, b = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    return np.stack((a, b), axis=-1)


def close(got: Any, want: Any) -> None:
    assert_allclose(np.asarray(got), np.asarray(want), rtol=RTOL, atol=0)


def close_sum(got: Any, terms: list[Any]) -> None:
    """`got` equals the sum of `terms` to RTOL relative to the sum of their magnitudes.

    A sum of two terms of opposite sign can cancel; the only meaningful relative error
    is then relative to the size of the terms, not of their (small) sum.
    """
    got = np.asarray(got)
    want = sum(np.asarray(t) for t in terms)
    size = sum(np.abs(np.asarray(t)) for t in terms)
    assert np.all(np.abs(got - want) <= RTOL * size), np.max(np.abs(got - want) / size)


# -- the seed ---------------------------------------------------------------------------
# dq1 = [1 2 3 4 5 6 7 8], dq2 = [2 1 4 7 1 2 3 1]: scalar parts (1, 5), (2, 1), vector parts
# [qd(2:4)', qd(6:end)'] as in myDualScalarPart / myDualVectorPart.
S1 = np.array([1.0, 5.0])
S2 = np.array([2.0, 1.0])
QV1 = np.array([[2.0, 6.0], [3.0, 7.0], [4.0, 8.0]])
QV2 = np.array([[1.0, 2.0], [4.0, 3.0], [7.0, 1.0]])


def test_seed_dual_product() -> None:
    # (a + bε)(c + dε) = ac + (ad + bc)ε
    assert_array_equal(multiply(S1, S2), [1 * 2, 1 * 1 + 5 * 2])


def test_seed_scalar_part() -> None:
    # dq3Scalar = myDualSum(myDualProd(s1, s2), -myDualDotProd(qv1, qv2)) = -40 -96
    assert_array_equal(vector_dot(QV1, QV2), [42.0, 107.0])
    assert_array_equal(add(multiply(S1, S2), -vector_dot(QV1, QV2)), [-40.0, -96.0])
    assert_array_equal(subtract(multiply(S1, S2), vector_dot(QV1, QV2)), [-40.0, -96.0])
    assert str(DualNumber.from_array(subtract(multiply(S1, S2), vector_dot(QV1, QV2)))) == "-40 - 96ε"


def test_seed_vector_part() -> None:
    # dq3Vect = s1 * qv2 + s2 * qv1 + cross(qv1, qv2) -> (10 + 0j + 20k) + ε(29 + 12j + 73k)
    got = vector_scale(S1, QV2) + vector_scale(S2, QV1) + vector_cross(QV1, QV2)
    assert_array_equal(got, [[10.0, 29.0], [0.0, 12.0], [20.0, 73.0]])
    assert got.shape == (3, 2)


def test_seed_helpers_match_loops() -> None:
    # myDualProdVect multiplies each row by the dual scalar; myDualCrossVect is the cross
    # product of dual numbers written out row by row.
    want_scale = np.array([multiply(S1, row) for row in QV2])
    assert_array_equal(vector_scale(S1, QV2), want_scale)
    x, y, z = QV1
    p, q, r = QV2
    want_cross = np.array(
        [
            multiply(y, r) - multiply(z, q),
            multiply(z, p) - multiply(x, r),
            multiply(x, q) - multiply(y, p),
        ]
    )
    assert_array_equal(vector_cross(QV1, QV2), want_cross)


# -- dual functions: f(a + bε) = f(a) + b f'(a) ε -------------------------------------------
# name, dual function, f, f', range of a
UNARY: list[tuple[str, Callable[[Any], Any], Callable[[Any], Any], Callable[[Any], Any], tuple[float, float]]] = [
    ("sqrt", sqrt, np.sqrt, lambda a: 0.5 / np.sqrt(a), (1e-3, 1e3)),
    ("sin", sin, np.sin, np.cos, (-10.0, 10.0)),
    ("cos", cos, np.cos, lambda a: -np.sin(a), (-10.0, 10.0)),
    ("tan", tan, np.tan, lambda a: 1.0 / np.cos(a) ** 2, (-1.5, 1.5)),
    ("exp", exp, np.exp, np.exp, (-20.0, 20.0)),
    ("log", log, np.log, lambda a: 1.0 / a, (1e-3, 1e3)),
    ("power 2.5", lambda x: power(x, 2.5), lambda a: a**2.5, lambda a: 2.5 * a**1.5, (1e-2, 1e2)),
    ("power -0.75", lambda x: power(x, -0.75), lambda a: a**-0.75, lambda a: -0.75 * a**-1.75, (1e-2, 1e2)),
    ("power 3", lambda x: power(x, 3), lambda a: a**3, lambda a: 3 * a**2, (-10.0, 10.0)),
    ("power -2", lambda x: power(x, -2), lambda a: a**-2.0, lambda a: -2 * a**-3.0, (0.1, 10.0)),
    ("power -2 negative a", lambda x: power(x, -2), lambda a: a**-2.0, lambda a: -2 * a**-3.0, (-10.0, -0.1)),
    (
        "power dual exponent 1.5 + 0ε",
        lambda x: power(x, DualNumber(1.5)),
        lambda a: a**1.5,
        lambda a: 1.5 * a**0.5,
        (1e-2, 1e2),
    ),
    ("arctan2(y, 0.7) in y", lambda y: arctan2(y, [0.7, 0.0]), lambda a: np.arctan2(a, 0.7),
     lambda a: 0.7 / (0.7**2 + a**2), (-5.0, 5.0)),
    ("arctan2(y, -0.3) in y", lambda y: arctan2(y, [-0.3, 0.0]), lambda a: np.arctan2(a, -0.3),
     lambda a: -0.3 / (0.3**2 + a**2), (-5.0, 5.0)),
    ("arctan2(1.3, x) in x", lambda x: arctan2([1.3, 0.0], x), lambda a: np.arctan2(1.3, a),
     lambda a: -1.3 / (1.3**2 + a**2), (-5.0, 5.0)),
    ("arctan2(-0.4, x) in x", lambda x: arctan2([-0.4, 0.0], x), lambda a: np.arctan2(-0.4, a),
     lambda a: 0.4 / (0.4**2 + a**2), (-5.0, 5.0)),
]  # fmt: skip


@pytest.mark.parametrize(("name", "f_dual", "f", "df", "bounds"), UNARY, ids=[u[0] for u in UNARY])
def test_dual_part_is_derivative(
    name: str,
    f_dual: Callable[[Any], Any],
    f: Callable[[Any], Any],
    df: Callable[[Any], Any],
    bounds: tuple[float, float],
) -> None:
    rng = np.random.default_rng(20240501)
    a = rng.uniform(bounds[0], bounds[1], size=500)
    got = np.asarray(f_dual(dual(a, 1.0)))
    assert got.shape == (500, 2)
    close(got[:, 0], f(a))
    close(got[:, 1], df(a))


@pytest.mark.parametrize(("name", "f_dual", "f", "df", "bounds"), UNARY, ids=[u[0] for u in UNARY])
def test_dual_part_is_scaled_derivative(
    name: str,
    f_dual: Callable[[Any], Any],
    f: Callable[[Any], Any],
    df: Callable[[Any], Any],
    bounds: tuple[float, float],
) -> None:
    rng = np.random.default_rng(20240502)
    a = rng.uniform(bounds[0], bounds[1], size=(20, 25))
    b = rng.normal(scale=3.0, size=(20, 25))
    got = np.asarray(f_dual(dual(a, b)))
    assert got.shape == (20, 25, 2)
    close(got[..., 0], f(a))
    close(got[..., 1], b * df(a))


def test_arctan2_both_arguments() -> None:
    # atan2(y + yb ε, x + xb ε) = atan2(y, x) + (yb ∂/∂y + xb ∂/∂x) ε
    rng = np.random.default_rng(7)
    y, x = rng.uniform(-4, 4, size=(2, 1000))
    yb, xb = rng.normal(size=(2, 1000))
    r2 = x**2 + y**2
    got = arctan2(dual(y, yb), dual(x, xb))
    close(got[:, 0], np.arctan2(y, x))
    close_sum(got[:, 1], [yb * x / r2, -xb * y / r2])


def test_arctan2_quadrants_and_scale() -> None:
    # The real part follows np.arctan2 into every quadrant and onto the axes.
    for y, x in [(1.0, 1.0), (1.0, -1.0), (-1.0, -1.0), (-1.0, 1.0), (0.0, -2.0), (0.0, 2.0), (3.0, 0.0)]:
        got = arctan2([y, 1.0], [x, 0.0])
        close(got, [np.arctan2(y, x), x / (x * x + y * y)])
    # Huge and tiny coordinates: x² + y² would overflow or underflow.
    close(arctan2([1e200, 1.0], [1e200, 0.0]), [np.pi / 4, 0.5e-200])
    close(arctan2([3e-200, 0.0], [4e-200, 1.0]), [np.arctan2(3.0, 4.0), -(3.0 / 25.0) * 1e200])


def test_power_dual_exponent() -> None:
    # x ** p = exp(p log x):  (a + bε) ** (c + dε) = a^c + (c a^(c-1) b + a^c log(a) d) ε
    rng = np.random.default_rng(11)
    a = rng.uniform(0.01, 20.0, size=800)
    c = rng.uniform(-3.0, 3.0, size=800)
    b, d = rng.normal(size=(2, 800))
    # derivative in the exponent alone: d/dc a^c = a^c log a
    got = power(dual(a, 0.0), dual(c, 1.0), dual_exponent=True)
    close(got[:, 0], a**c)
    close(got[:, 1], a**c * np.log(a))
    got = power(DualNumber(a, b), DualNumber(c, d))
    close(got[:, 0], a**c)
    close_sum(got[:, 1], [c * a ** (c - 1) * b, a**c * np.log(a) * d])
    # exp(p log x) literally
    close(got, exp(multiply(dual(c, d), log(dual(a, b)))))


def test_power_real_exponent_array() -> None:
    rng = np.random.default_rng(12)
    a = rng.uniform(0.1, 5.0, size=(4, 6))
    b = rng.normal(size=(4, 6))
    p = rng.uniform(-2.0, 2.0, size=6)
    got = power(dual(a, b), p)
    close(got[..., 0], a**p)
    close(got[..., 1], p * a ** (p - 1) * b)


def test_power_integer_exponent_matches_products() -> None:
    rng = np.random.default_rng(13)
    x = dual(rng.uniform(-5, 5, size=100), rng.normal(size=100))
    close(power(x, 2), multiply(x, x))
    close(power(x, 3), multiply(x, multiply(x, x)))
    close(power(x, 1), x)
    close(power(x, -1), divide([1.0, 0.0], x))
    assert_array_equal(power(x, 0), dual(np.ones(100), 0.0))


def test_power_zero_real_part() -> None:
    # a == 0 with an integer exponent p >= 0 has no NaN: (bε)^1 = bε, (bε)^p = 0 for p >= 2.
    assert_array_equal(power([0.0, 2.0], 1), [0.0, 2.0])
    assert_array_equal(power([0.0, 2.0], 2), [0.0, 0.0])
    assert_array_equal(power([0.0, 2.0], 3), [0.0, 0.0])
    assert_array_equal(power([0.0, 2.0], 0), [1.0, 0.0])
    assert_array_equal(power([0.0, 0.0], 0), [1.0, 0.0])
    assert_array_equal(power([-2.0, 1.0], 3), [-8.0, 12.0])
    assert_array_equal(power([[0.0, 2.0], [3.0, 1.0]], [1, 2]), [[0.0, 2.0], [9.0, 6.0]])


def test_sqrt_values() -> None:
    assert_array_equal(sqrt([4.0, 1.0]), [2.0, 0.25])
    assert_array_equal(sqrt([0.0, 0.0]), [0.0, 0.0])
    assert_array_equal(sqrt([[9.0, 3.0], [0.0, 0.0]]), [[3.0, 0.5], [0.0, 0.0]])
    rng = np.random.default_rng(14)
    x = dual(rng.uniform(0.01, 100, size=300), rng.normal(size=300))
    r = sqrt(x)
    close(multiply(r, r), x)


def test_exp_log_inverse() -> None:
    rng = np.random.default_rng(15)
    x = dual(rng.uniform(0.01, 100, size=300), rng.normal(size=300))
    close(exp(log(x)), x)
    y = dual(rng.uniform(-5, 5, size=300), rng.normal(size=300))
    close(log(exp(y))[:, 1], y[:, 1])
    # real part: log(exp(a)) returns a up to the rounding of exp(a), an absolute error near a = 0
    assert_allclose(log(exp(y))[:, 0], y[:, 0], rtol=RTOL, atol=5e-15)


# -- algebra ------------------------------------------------------------------------------
def int_duals(rng: np.random.Generator, n: int) -> np.ndarray:
    # Small integers: every product and sum below is exact in float64.
    return rng.integers(-50, 51, size=(n, 2)).astype(float)


def test_multiply_associative_commutative_distributive() -> None:
    rng = np.random.default_rng(21)
    x, y, z = (int_duals(rng, 1000) for _ in range(3))
    assert_array_equal(multiply(multiply(x, y), z), multiply(x, multiply(y, z)))
    assert_array_equal(multiply(x, add(y, z)), add(multiply(x, y), multiply(x, z)))
    assert_array_equal(multiply(add(x, y), z), add(multiply(x, z), multiply(y, z)))
    f = rng.normal(size=(1000, 2))
    g = rng.normal(size=(1000, 2))
    assert_array_equal(multiply(f, g), multiply(g, f))


def test_multiply_identity_and_epsilon() -> None:
    rng = np.random.default_rng(22)
    x = rng.normal(size=(50, 2))
    assert_array_equal(multiply(x, [1.0, 0.0]), x)
    assert_array_equal(multiply([0.0, 1.0], [0.0, 1.0]), [0.0, 0.0])  # ε² = 0
    # x ε = a ε
    assert_array_equal(multiply(x, [0.0, 1.0]), dual(0.0, x[:, 0]))


def test_divide_inverts_multiply() -> None:
    rng = np.random.default_rng(23)
    x = int_duals(rng, 1000)
    y = int_duals(rng, 1000)
    y[y[:, 0] == 0, 0] = 7.0
    assert_array_equal(divide(multiply(x, y), y), x)
    # and with floats, where b c and a d are of the same size
    f = dual(rng.uniform(1, 2, 500), rng.uniform(1, 2, 500))
    g = dual(rng.uniform(1, 2, 500), rng.uniform(1, 2, 500))
    close(divide(multiply(f, g), g), f)
    close(multiply(divide(f, g), g), f)


def test_conjugate() -> None:
    rng = np.random.default_rng(24)
    x = rng.normal(size=(200, 2))
    assert_array_equal(conjugate(x), dual(x[:, 0], -x[:, 1]))
    assert_array_equal(multiply(x, conjugate(x)), dual(x[:, 0] ** 2, 0.0))
    assert_array_equal(conjugate(conjugate(x)), x)


def test_scale() -> None:
    assert_array_equal(scale([1.0, -2.0], 3), [3.0, -6.0])
    assert_array_equal(scale([[1.0, 2.0], [3.0, 4.0]], [2.0, -1.0]), [[2.0, 4.0], [-3.0, -4.0]])
    rng = np.random.default_rng(25)
    x, s = rng.normal(size=(30, 2)), rng.normal(size=30)
    assert_array_equal(scale(x, s), multiply(x, dual(s, 0.0)))


@settings(derandomize=True, max_examples=200, deadline=None)
@given(st.lists(st.integers(-1000, 1000), min_size=6, max_size=6))
def test_algebra_hypothesis(v: list[int]) -> None:
    x, y, z = np.array(v, dtype=float).reshape(3, 2)
    assert_array_equal(multiply(multiply(x, y), z), multiply(x, multiply(y, z)))
    assert_array_equal(multiply(x, subtract(y, z)), subtract(multiply(x, y), multiply(x, z)))
    if y[0] != 0:
        assert_array_equal(divide(multiply(x, y), y), x)


def test_dual_vector_identities() -> None:
    rng = np.random.default_rng(26)
    u, v, w = (rng.integers(-20, 21, size=(100, 3, 2)).astype(float) for _ in range(3))
    assert_array_equal(vector_dot(u, v), vector_dot(v, u))
    assert_array_equal(vector_cross(u, v), -vector_cross(v, u))
    assert_array_equal(vector_dot(u, vector_cross(u, v)), np.zeros((100, 2)))
    # triple product is cyclic
    assert_array_equal(vector_dot(u, vector_cross(v, w)), vector_dot(v, vector_cross(w, u)))
    # vector_dot is the sum of the dual products of the rows
    want = sum(multiply(u[:, i], v[:, i]) for i in range(3))
    assert_array_equal(vector_dot(u, v), want)


# -- broadcasting and memory layout -------------------------------------------------------
BATCHES = [((), ()), ((4,), ()), ((), (4,)), ((2, 3), (3,)), ((2, 1, 3), (4, 1)), ((1, 3), (2, 3))]

BINARY = {
    "add": add,
    "subtract": subtract,
    "multiply": multiply,
    "divide": divide,
    "arctan2": arctan2,
    "power dual": lambda x, y: power(x, y, dual_exponent=True),
}


@pytest.mark.parametrize(("xs", "ys"), BATCHES)
@pytest.mark.parametrize("name", list(BINARY))
def test_binary_broadcasting(name: str, xs: tuple[int, ...], ys: tuple[int, ...]) -> None:
    rng = np.random.default_rng(31)
    func = BINARY[name]
    x = rng.uniform(0.5, 2.0, size=(*xs, 2))
    y = rng.uniform(0.5, 2.0, size=(*ys, 2))
    got = np.asarray(func(x, y))
    shape = np.broadcast_shapes(xs, ys)
    assert got.shape == (*shape, 2)
    xb = np.broadcast_to(x, (*shape, 2))
    yb = np.broadcast_to(y, (*shape, 2))
    for idx in np.ndindex(*shape):
        close(got[idx], func(xb[idx], yb[idx]))


UNARY_FUNCS = {"sqrt": sqrt, "sin": sin, "cos": cos, "tan": tan, "exp": exp, "log": log, "conj": conjugate}


@pytest.mark.parametrize("batch", [(), (5,), (2, 3), (2, 3, 4)])
@pytest.mark.parametrize("name", list(UNARY_FUNCS))
def test_unary_broadcasting(name: str, batch: tuple[int, ...]) -> None:
    rng = np.random.default_rng(32)
    func = UNARY_FUNCS[name]
    x = rng.uniform(0.5, 1.5, size=(*batch, 2))
    got = func(x)
    assert got.shape == (*batch, 2)
    for idx in np.ndindex(*batch):
        close(got[idx], func(x[idx]))


@pytest.mark.parametrize("batch", [(), (5,), (2, 3), (2, 1, 4)])
def test_power_real_and_scale_broadcasting(batch: tuple[int, ...]) -> None:
    rng = np.random.default_rng(33)
    x = rng.uniform(0.5, 1.5, size=(*batch, 2))
    p = rng.uniform(-2, 2, size=batch[-1:])
    got = power(x, p)
    s = scale(x, p)
    shape = np.broadcast_shapes(batch, p.shape)
    assert got.shape == s.shape == (*shape, 2)
    xb = np.broadcast_to(x, (*shape, 2))
    pb = np.broadcast_to(p, shape)
    for idx in np.ndindex(*shape):
        close(got[idx], power(xb[idx], pb[idx]))
        close(s[idx], scale(xb[idx], pb[idx]))


@pytest.mark.parametrize(("us", "vs"), BATCHES)
def test_vector_broadcasting(us: tuple[int, ...], vs: tuple[int, ...]) -> None:
    rng = np.random.default_rng(34)
    u = rng.normal(size=(*us, 3, 2))
    v = rng.normal(size=(*vs, 3, 2))
    s = rng.normal(size=(*us, 2))
    shape = np.broadcast_shapes(us, vs)
    dot, cross, sc = vector_dot(u, v), vector_cross(u, v), vector_scale(s, v)
    assert dot.shape == (*shape, 2)
    assert cross.shape == sc.shape == (*shape, 3, 2)
    ub = np.broadcast_to(u, (*shape, 3, 2))
    vb = np.broadcast_to(v, (*shape, 3, 2))
    sb = np.broadcast_to(s, (*shape, 2))
    for idx in np.ndindex(*shape):
        close(dot[idx], vector_dot(ub[idx], vb[idx]))
        close(cross[idx], vector_cross(ub[idx], vb[idx]))
        close(sc[idx], vector_scale(sb[idx], vb[idx]))


def test_non_contiguous_inputs() -> None:
    rng = np.random.default_rng(35)
    big = rng.uniform(0.5, 2.0, size=(8, 6, 4))
    x = big[::2, ::3, 1:3]  # strided view, shape (4, 2, 2)
    y = big[1::2, 1::3, ::-3]  # reversed, strided in the core axis
    assert not x.flags.c_contiguous and not y.flags.c_contiguous
    xc, yc = np.ascontiguousarray(x), np.ascontiguousarray(y)
    for binary in BINARY.values():
        close(binary(x, y), binary(xc, yc))
    for unary in UNARY_FUNCS.values():
        close(unary(x), unary(xc))
    close(power(x, 2.5), power(xc, 2.5))
    vec = rng.normal(size=(5, 2, 3, 4))[..., ::2]  # (5, 2, 3, 2), strided core
    vec_t = np.swapaxes(rng.normal(size=(5, 2, 2, 3)), -1, -2)  # (5, 2, 3, 2), transposed core
    close(vector_dot(vec, vec_t), vector_dot(np.ascontiguousarray(vec), np.ascontiguousarray(vec_t)))
    close(vector_cross(vec, vec_t), vector_cross(np.ascontiguousarray(vec), np.ascontiguousarray(vec_t)))
    close(vector_scale(x[:, 0], vec_t[:4, 0]), vector_scale(xc[:, 0], np.ascontiguousarray(vec_t[:4, 0])))


def test_inputs_not_modified_and_lists_accepted() -> None:
    x = np.array([[4.0, 1.0], [9.0, 2.0]])
    before = x.copy()
    for func in UNARY_FUNCS.values():
        func(x)
    assert_array_equal(x, before)
    assert_array_equal(multiply([1, 5], [2, 1]), [2.0, 11.0])  # integers are promoted
    assert multiply([1, 5], [2, 1]).dtype == np.float64


# -- non-finite input -----------------------------------------------------------------------
def test_plain_arithmetic_propagates_nan() -> None:
    nan = np.nan
    assert np.isnan(multiply([nan, 1.0], [1.0, 1.0])).all()
    assert np.isnan(add([nan, 1.0], [1.0, 1.0])[0])
    assert np.isnan(sin([nan, 1.0])).all()
    assert np.isnan(exp([1.0, nan])[1])
    assert np.isnan(power([nan, 1.0], 2)).all()


@pytest.mark.parametrize(
    ("func", "name"),
    [
        (sqrt, "x"),
        (log, "x"),
        (lambda x: divide(x, [1.0, 0.0]), "x"),
        (lambda y: divide([1.0, 0.0], y), "y"),
        (lambda y: arctan2(y, [1.0, 0.0]), "y"),
        (lambda x: arctan2([1.0, 0.0], x), "x"),
        (lambda x: power(x, 0.5), "x"),
        (lambda x: power(x, DualNumber(2.0, 1.0)), "x"),
    ],
)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_domain_functions_reject_non_finite(func: Callable[[Any], Any], name: str, bad: float) -> None:
    x = np.array([[4.0, 1.0], [9.0, 2.0], [1.0, 3.0]])
    x[2, 1] = bad
    with pytest.raises(NonFiniteError, match=re.escape(f"`{name}` contains NaN or inf at index (2,).")):
        func(x)


def test_nan_index_is_over_batch_axes() -> None:
    x = np.ones((2, 3, 2))
    x[1, 2, 0] = np.nan
    with pytest.raises(NonFiniteError, match=re.escape("`x` contains NaN or inf at index (1, 2).")):
        log(x)
    with pytest.raises(NonFiniteError, match=re.escape("`x` contains NaN or inf.")):
        sqrt([np.nan, 0.0])


def test_power_non_finite_exponent_and_base() -> None:
    with pytest.raises(NonFiniteError, match=re.escape("`p` contains NaN or inf at index (1,).")):
        power([2.0, 1.0], [1.0, np.nan])
    with pytest.raises(NonFiniteError, match=re.escape("`p` contains NaN or inf.")):
        power([2.0, 1.0], [np.inf, 0.0], dual_exponent=True)
    # NaN in x matters only where the exponent is not an integer
    x = np.array([[np.nan, 1.0], [4.0, 1.0]])
    assert np.isnan(power(x, [2.0, 0.5])[0]).all()
    with pytest.raises(NonFiniteError, match=re.escape("`x` contains NaN or inf at index (0,).")):
        power(x, [0.5, 2.0])


# -- domain errors ------------------------------------------------------------------------
def test_sqrt_domain() -> None:
    with pytest.raises(DualQuatError, match=re.escape("`x` has a negative real part at index (1,)")):
        sqrt([[1.0, 0.0], [-1.0, 0.0]])
    with pytest.raises(DualQuatError, match=r"`x` has a zero real part and a nonzero dual part: "):
        sqrt([0.0, 1.0])
    with pytest.raises(ValueError, match="negative real part"):
        DualNumber(-4.0, 1.0).sqrt()


def test_log_domain() -> None:
    with pytest.raises(DualQuatError, match=re.escape("`x` has a non-positive real part at index (0, 1)")):
        log([[[1.0, 0.0], [-2.0, 1.0]]])
    with pytest.raises(DualQuatError, match=re.escape("`x` has a non-positive real part")):
        log([0.0, 1.0])


def test_divide_by_zero_real_part() -> None:
    with pytest.raises(ZeroNormError, match=re.escape("`y` has zero real part at index (1,).")):
        divide([1.0, 1.0], [[2.0, 1.0], [0.0, 3.0]])
    with pytest.raises(ZeroNormError, match=re.escape("`y` has zero real part.")):
        DualNumber(3.0, 2.0) / 0
    with pytest.raises(ZeroNormError, match=re.escape("`y` has zero real part.")):
        1.0 / DualNumber(0.0, 2.0)


def test_arctan2_both_real_parts_zero() -> None:
    with pytest.raises(ZeroNormError, match=re.escape("`y` and `x` both have a zero real part at index (1,).")):
        arctan2([[1.0, 0.0], [0.0, 1.0]], [0.0, 2.0])


def test_power_domain() -> None:
    with pytest.raises(DualQuatError, match=re.escape("`x` has a non-positive real part at index (1,)")):
        power([[1.0, 0.0], [-1.0, 0.0]], 0.5)
    with pytest.raises(DualQuatError, match=re.escape("`x` has a non-positive real part")):
        power([0.0, 1.0], 1.5)
    # the index names the element of x, also when the exponent broadcasts over it
    with pytest.raises(DualQuatError, match=re.escape("`x` has a non-positive real part at index (0,)")):
        power([[-1.0, 0.0], [2.0, 1.0]], [[2.0], [0.5]])
    with pytest.raises(ZeroNormError, match=re.escape("`x` has a zero real part at index (1,)")):
        power([[1.0, 0.0], [0.0, 1.0]], -1)
    with pytest.raises(DualQuatError, match=re.escape("`x` has a non-positive real part")):
        power([-2.0, 1.0], DualNumber(2.0, 0.0))
    with pytest.raises(TypeError, match="dual_exponent=False"):
        power([2.0, 1.0], DualNumber(2.0, 0.0), dual_exponent=False)


# -- shapes and dtypes --------------------------------------------------------------------
@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: sqrt(np.zeros(5)), "Expected `x` to have shape (..., 2), got (5,)."),
        (lambda: sin(np.zeros((3, 3))), "Expected `x` to have shape (..., 2), got (3, 3)."),
        (lambda: exp(1.0), "Expected `x` to have shape (..., 2), got ()."),
        (lambda: multiply([1.0, 2.0], [1.0, 2.0, 3.0]), "Expected `y` to have shape (..., 2), got (3,)."),
        (lambda: divide(np.zeros(4), [1.0, 2.0]), "Expected `x` to have shape (..., 2), got (4,)."),
        (lambda: arctan2(np.zeros(3), [1.0, 2.0]), "Expected `y` to have shape (..., 2), got (3,)."),
        (lambda: power([1.0, 2.0], np.zeros(3), dual_exponent=True), "Expected `p` to have shape (..., 2), got (3,)."),
        (lambda: vector_dot(np.zeros(3), QV2), "Expected `u` to have shape (..., 3, 2), got (3,)."),
        (lambda: vector_cross(QV1, np.zeros((2, 3))), "Expected `v` to have shape (..., 3, 2), got (2, 3)."),
        (lambda: vector_scale(np.zeros(3), QV2), "Expected `s` to have shape (..., 2), got (3,)."),
        (lambda: DualNumber.from_array(np.zeros(5)), "Expected `x` to have shape (..., 2), got (5,)."),
        (
            lambda: add(np.zeros((3, 2)), np.zeros((4, 2))),
            "Expected `x` and `y` to have broadcastable batch shapes, got (3,) and (4,).",
        ),
        (
            lambda: power(np.zeros((3, 2)), np.ones(2)),
            "Expected `x` and `p` to have broadcastable batch shapes, got (3,) and (2,).",
        ),
        (
            lambda: DualNumber([1.0, 2.0], [1.0, 2.0, 3.0]),
            "Expected `a` and `b` to have broadcastable batch shapes, got (2,) and (3,).",
        ),
    ],
)
def test_shape_errors(call: Callable[[], Any], message: str) -> None:
    with pytest.raises(ShapeError, match=f"^{re.escape(message)}$"):
        call()


def test_complex_dtype_rejected() -> None:
    msg = "Expected `x` to be an array of real numbers, got dtype complex128."
    with pytest.raises(DualQuatError, match=re.escape(msg)):
        sqrt(np.array([1.0 + 1j, 0.0]))
    with pytest.raises(
        DualQuatError, match=re.escape("Expected `y` to be an array of real numbers, got dtype complex")
    ):
        multiply([1.0, 0.0], [1j, 0.0])
    with pytest.raises(DualQuatError, match=re.escape("Expected `a` to be an array of real numbers")):
        DualNumber(1 + 2j)
    with pytest.raises(DualQuatError, match=re.escape("Expected `b` to be an array of real numbers")):
        DualNumber(1.0, 2j)
    with pytest.raises(DualQuatError, match=re.escape("Expected `s` to be an array of real numbers")):
        scale([1.0, 0.0], 1j)
    with pytest.raises(ValueError, match="real numbers"):
        log(np.array(["a", "b"]))


def test_errors_are_value_errors() -> None:
    for call in (lambda: sqrt([-1.0, 0.0]), lambda: log([0.0, 0.0]), lambda: divide([1.0, 0.0], [0.0, 1.0])):
        with pytest.raises(ValueError):
            call()


# -- DualNumber ---------------------------------------------------------------------------
def test_construction_forms() -> None:
    x = DualNumber(3, 2)
    assert x.shape == () and x.ndim == 0 and x.dtype == np.float64
    assert x.real == 3.0 and x.dual == 2.0
    assert_array_equal(np.asarray(x), [3.0, 2.0])
    assert_array_equal(np.asarray(DualNumber(5)), [5.0, 0.0])
    y = DualNumber([1, 2], 0.5)
    assert y.shape == (2,) and len(y) == 2
    assert_array_equal(y.real, [1.0, 2.0])
    assert_array_equal(y.dual, [0.5, 0.5])
    z = DualNumber(np.ones((2, 3)), np.arange(3))
    assert z.shape == (2, 3)
    assert_array_equal(np.asarray(z), dual(np.ones((2, 3)), np.arange(3)))
    w = DualNumber.from_array([[1.0, 2.0], [3.0, 4.0]])
    assert w.shape == (2,)
    assert_array_equal(w.real, [1.0, 3.0])
    assert_array_equal(w.dual, [2.0, 4.0])
    assert isinstance(DualNumber.from_array(np.zeros((2, 3, 2))), DualNumber)
    with pytest.raises(TypeError, match="from_array"):
        DualNumber(DualNumber(1.0, 2.0))


def test_immutability() -> None:
    arr = np.array([[1.0, 2.0], [3.0, 4.0]])
    x = DualNumber.from_array(arr)
    arr[0, 0] = 99.0  # the object owns a copy
    assert x.real[0] == 1.0
    with pytest.raises(AttributeError):
        x.foo = 1
    with pytest.raises(AttributeError):
        x._data = np.zeros((2, 2))
    with pytest.raises(AttributeError):
        del x._data
    with pytest.raises(ValueError, match="read-only"):
        np.asarray(x)[0, 0] = 5.0
    with pytest.raises(ValueError, match="read-only"):
        x.real[0] = 5.0
    with pytest.raises(ValueError, match="read-only"):
        x.dual[...] = 5.0
    with pytest.raises(AttributeError):
        x.real = np.zeros(2)  # type: ignore[misc]
    # a copy requested from np.array is writable and does not alias
    c = np.array(x)
    c[0, 0] = 7.0
    assert x.real[0] == 1.0


def test_indexing_len_iteration() -> None:
    x = DualNumber(np.arange(6.0).reshape(2, 3), 1.0)
    assert len(x) == 2 and x.shape == (2, 3)
    e = x[1, 2]
    assert isinstance(e, DualNumber) and e.shape == ()
    assert (e.real, e.dual) == (5.0, 1.0)
    assert x[0].shape == (3,)
    assert x[:, 1:].shape == (2, 2)
    assert [float(v.real) for v in x[1]] == [3.0, 4.0, 5.0]
    with pytest.raises(IndexError):
        x[0, 0, 0]
    with pytest.raises(IndexError):
        e[0]
    with pytest.raises(TypeError):
        len(e)


def test_operators_with_dual_numbers() -> None:
    x, y = DualNumber(3.0, 2.0), DualNumber(1.0, -1.0)
    assert_array_equal(np.asarray(x + y), [4.0, 1.0])
    assert_array_equal(np.asarray(x - y), [2.0, 3.0])
    assert_array_equal(np.asarray(x * y), [3.0, -1.0])
    assert_array_equal(np.asarray(x / y), [3.0, 5.0])  # (3 + 2ε)/(1 - ε) = 3 + (2 + 3)ε
    assert_array_equal(np.asarray(-x), [-3.0, -2.0])
    assert_array_equal(np.asarray(+x), [3.0, 2.0])
    assert_array_equal(np.asarray(x**2), [9.0, 12.0])
    close(np.asarray(x**0.5), [np.sqrt(3.0), 1.0 / np.sqrt(3.0)])
    close(np.asarray(x ** DualNumber(2.0, 1.0)), [9.0, 12.0 + 9.0 * np.log(3.0)])
    for result in (x + y, x * y, x**2, -x, x.conj()):
        assert isinstance(result, DualNumber)


def test_operators_with_reals_on_both_sides() -> None:
    x = DualNumber(4.0, 1.0)
    cases = [
        (x + 1, [5.0, 1.0]),
        (1 + x, [5.0, 1.0]),
        (x - 1, [3.0, 1.0]),
        (1 - x, [-3.0, -1.0]),
        (x * 2, [8.0, 2.0]),
        (2 * x, [8.0, 2.0]),
        (x / 2, [2.0, 0.5]),
        (2 / x, [0.5, -0.125]),  # 2/(4 + ε) = 1/2 - 2/16 ε
        (2**x, [16.0, 16.0 * np.log(2.0)]),
        (np.float64(2.0) * x, [8.0, 2.0]),
        (x + np.int64(1), [5.0, 1.0]),
    ]
    for got, want in cases:
        assert isinstance(got, DualNumber)
        close(np.asarray(got), want)
    # a real array is a batch of reals r + 0ε, on either side
    b = np.array([1.0, 2.0])
    assert_array_equal(np.asarray(b + x), [[5.0, 1.0], [6.0, 1.0]])
    assert_array_equal(np.asarray(x * b), [[4.0, 1.0], [8.0, 2.0]])
    assert_array_equal(np.asarray(b / x), [[0.25, -1 / 16], [0.5, -2 / 16]])
    assert_array_equal(np.asarray(x**b), [[4.0, 1.0], [16.0, 8.0]])
    assert isinstance(b - x, DualNumber)
    with pytest.raises(TypeError):
        x + "a"
    with pytest.raises(TypeError):
        x * 1j


def test_batch_operators() -> None:
    rng = np.random.default_rng(41)
    a = rng.uniform(0.5, 2.0, size=(3, 2))
    c = rng.uniform(0.5, 2.0, size=(3, 2))
    x, y = DualNumber.from_array(a), DualNumber.from_array(c)
    assert_array_equal(np.asarray(x * y), multiply(a, c))
    assert_array_equal(np.asarray(x / y), divide(a, c))
    assert_array_equal(np.asarray(x - y), subtract(a, c))
    with pytest.raises(ShapeError, match="broadcastable"):
        x + DualNumber(np.ones(4))


def test_methods_match_functions() -> None:
    rng = np.random.default_rng(42)
    a = dual(rng.uniform(0.5, 2.0, size=7), rng.normal(size=7))
    x = DualNumber.from_array(a)
    for method, func in [
        (x.conj, conjugate),
        (x.sqrt, sqrt),
        (x.sin, sin),
        (x.cos, cos),
        (x.tan, tan),
        (x.exp, exp),
        (x.log, log),
    ]:
        got = method()
        assert isinstance(got, DualNumber) and got.shape == (7,)
        assert_array_equal(np.asarray(got), func(a))
    # array functions accept DualNumber objects
    assert_array_equal(sqrt(x), sqrt(a))
    assert_array_equal(multiply(x, x), multiply(a, a))
    assert_array_equal(power(x, x), power(a, a, dual_exponent=True))


def test_arctan2_accepts_dual_numbers() -> None:
    y, x = DualNumber(1.0, 2.0), DualNumber(1.0, 0.0)
    got = arctan2(y, x)
    assert isinstance(got, DualNumber)
    close(np.asarray(got), [np.pi / 4, 1.0])  # (x.a y.b - y.a x.b)/(x.a² + y.a²) = 2/2
    assert isinstance(arctan2([1.0, 2.0], x), DualNumber)
    plain = arctan2([1.0, 2.0], [1.0, 0.0])
    assert type(plain) is np.ndarray
    assert_array_equal(plain, np.asarray(got))


def test_str_and_repr() -> None:
    assert str(DualNumber(-40, -96)) == "-40 - 96ε"
    assert str(DualNumber(1, 2)) == "1 + 2ε"
    assert str(DualNumber(0.98334744, -12.64729)) == "0.98335 - 12.6473ε"
    assert str(DualNumber([1, 2], 0.5)) == "1 + 0.5ε\n2 + 0.5ε"
    assert repr(DualNumber(3, 2)) == "DualNumber(3.0, 2.0)"
    batch = DualNumber([[1.0, 2.5], [3.0, -4.0]], 0.5)
    text = repr(batch)
    assert text.startswith("DualNumber.from_array(")
    again = eval(text, {"DualNumber": DualNumber})
    assert_array_equal(np.asarray(again), np.asarray(batch))
    assert eval(repr(DualNumber(0.1, -1e-300)), {"DualNumber": DualNumber}).dual == -1e-300


def test_pickle_round_trip() -> None:
    x = DualNumber([1.0, 2.0], [3.0, 4.0])
    y = pickle.loads(pickle.dumps(x))
    assert isinstance(y, DualNumber)
    assert_array_equal(np.asarray(y), np.asarray(x))
    with pytest.raises(ValueError, match="read-only"):
        np.asarray(y)[0, 0] = 0.0
