"""Tests of dualquat.quaternion and dualquat.Quaternion.

Layers (DESIGN.md, "Tests"):

1. the compiled kernels (``dualquat._core.q*``, ``mattoq``, ``rotdefect``) against short
   NumPy oracles written here from the seed's formulas, in float64 and float32, on
   non-contiguous layouts and with ``out=``;
2. group axioms on seeded random batches;
3. a round trip for every ``from_*`` / ``as_*`` pair and cross-checks against scipy;
4. curated edge cases (identity, 1e-10 rad, half turns, w near 0, every branch of
   Shepperd's method, canonical signs) and the seed's worked numbers;
5. broadcasting over 0 to 3 leading axes;
6. error classes and wording;
7. the immutable :class:`Quaternion` wrapper.

Tolerances: float64 algebra on O(1) values is checked to a few ulps of the size of the
terms (``TOL64 * scale``); float32 results against a float64 oracle to ``TOL32``.
"""

from __future__ import annotations

import copy
import pickle
import re
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from numpy.testing import assert_allclose, assert_array_equal
from scipy.spatial.transform import Rotation

from dualquat import Quaternion, _core
from dualquat import quaternion as qt
from dualquat.errors import (
    DualQuatError,
    NonFiniteError,
    NotRotationError,
    NotUnitError,
    ShapeError,
    ZeroNormError,
)

EPS = float(np.finfo(np.float64).eps)
#: a few ulps of the size of the terms; every float64 comparison below is TOL64 * scale
TOL64 = 4 * EPS
#: float32 kernels against a float64 oracle: float32 eps is 1.2e-7, a few roundings
TOL32 = 1e-6
N = 64  # batch size of the kernel tests

# ----------------------------------------------------------------------------- oracles
# Short, obviously-correct NumPy versions of each kernel, written from the seed's
# formulas (always evaluated in float64, also for float32 input).


def o_qmul(p: Any, q: Any) -> np.ndarray:
    """The seed's component formula of the Hamilton product."""
    p0, p1, p2, p3 = np.moveaxis(np.asarray(p, dtype=np.float64), -1, 0)
    q0, q1, q2, q3 = np.moveaxis(np.asarray(q, dtype=np.float64), -1, 0)
    return np.stack(
        [
            p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3,
            p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2,
            p0 * q2 + p2 * q0 + p3 * q1 - p1 * q3,
            p0 * q3 + p3 * q0 + p1 * q2 - p2 * q1,
        ],
        axis=-1,
    )


def o_qconj(q: Any) -> np.ndarray:
    return np.asarray(q, dtype=np.float64) * np.array([1.0, -1.0, -1.0, -1.0])


def o_pure(v: Any) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    return np.concatenate([np.zeros((*v.shape[:-1], 1)), v], axis=-1)


def o_qrotate(q: Any, v: Any) -> np.ndarray:
    """Vector part of the explicit product q * (0, v) * conj(q)."""
    return o_qmul(o_qmul(q, o_pure(v)), o_qconj(q))[..., 1:]


def o_qtomat(q: Any) -> np.ndarray:
    """The seed's R(q), entry by entry."""
    q0, q1, q2, q3 = np.moveaxis(np.asarray(q, dtype=np.float64), -1, 0)
    rows = [
        [q0**2 + q1**2 - q2**2 - q3**2, 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
        [2 * (q1 * q2 + q0 * q3), q0**2 + q2**2 - q1**2 - q3**2, 2 * (q2 * q3 - q0 * q1)],
        [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), q0**2 + q3**2 - q1**2 - q2**2],
    ]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def o_rotdefect(R: Any) -> np.ndarray:
    """max(max|R^T R - I|, |det R - 1|)."""
    R = np.asarray(R, dtype=np.float64)
    gram = np.swapaxes(R, -1, -2) @ R
    ortho = np.max(np.abs(gram - np.eye(3)), axis=(-2, -1))
    return np.maximum(ortho, np.abs(np.linalg.det(R) - 1))


def o_qunitdefect(q: Any) -> np.ndarray:
    q = np.asarray(q, dtype=np.float64)
    return np.abs(np.sum(q * q, axis=-1) - 1)


def o_from_rotvec(v: Any) -> np.ndarray:
    """(cos(θ/2), v sin(θ/2)/θ), directly (accurate for every θ > 0)."""
    v = np.asarray(v, dtype=np.float64)
    theta = np.linalg.norm(v, axis=-1)
    return np.concatenate([np.cos(theta / 2)[..., None], v * (np.sin(theta / 2) / theta)[..., None]], axis=-1)


def o_as_rotvec(q: Any) -> np.ndarray:
    """Axis u/|u| times angle 2 atan2(|u|, w) after choosing w >= 0 (accurate for |u| > 0)."""
    q = sign_fix(q)
    n = np.linalg.norm(q[..., 1:], axis=-1)
    return q[..., 1:] / n[..., None] * (2 * np.arctan2(n, q[..., 0]))[..., None]


def o_canonical(q: Any) -> np.ndarray:
    """Flip each quaternion so that its first non-zero component is positive (a plain loop)."""
    q = np.array(q, dtype=np.float64)
    flat = q.reshape(-1, 4)
    for row in flat:
        nonzero = [c for c in row if c != 0]
        if nonzero and nonzero[0] < 0:
            row *= -1
    return flat.reshape(q.shape)


def sign_fix(q: Any) -> np.ndarray:
    """The sign of each quaternion with w >= 0."""
    q = np.asarray(q, dtype=np.float64)
    return np.where(q[..., :1] < 0, -q, q)


def rotx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def roty(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rotz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


# -------------------------------------------------------------------------- test data


def rand_q(rng: np.random.Generator, shape: tuple[int, ...] = ()) -> np.ndarray:
    """General (non-unit) quaternions with O(1) components."""
    return rng.normal(size=(*shape, 4))


def unit_q(rng: np.random.Generator, shape: tuple[int, ...] = ()) -> np.ndarray:
    q = rand_q(rng, shape)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def unit_vec(rng: np.random.Generator, shape: tuple[int, ...] = ()) -> np.ndarray:
    v = rng.normal(size=(*shape, 3))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def rot_mats(rng: np.random.Generator, shape: tuple[int, ...] = ()) -> np.ndarray:
    return o_qtomat(unit_q(rng, shape))


def qnorm(q: Any) -> np.ndarray:
    """|q|, scaled by the largest component so that tiny or huge quaternions do not under/overflow."""
    q = np.asarray(q, dtype=np.float64)
    m = np.max(np.abs(q), axis=-1)
    safe = np.where(m == 0, 1.0, m)
    return m * np.linalg.norm(q / safe[..., None], axis=-1)


def assert_scaled(got: Any, want: Any, scale: Any, tol: float) -> None:
    """``|got - want| <= tol * scale`` elementwise (`scale` broadcasts; the size of the terms)."""
    got = np.asarray(got, dtype=np.float64)
    want = np.asarray(want, dtype=np.float64)
    assert got.shape == want.shape, (got.shape, want.shape)
    err = np.abs(got - want)
    bound = tol * np.asarray(scale, dtype=np.float64)
    ok = err <= bound
    assert ok.all(), f"max |err| / scale = {np.max(err / np.broadcast_to(bound, err.shape) * tol):.3g} > {tol:g}"


def assert_same_rotation(got: Any, want: Any, atol: float) -> None:
    """Equal quaternions up to the sign of each one (q and -q are the same rotation)."""
    got = np.asarray(got, dtype=np.float64)
    want = np.asarray(want, dtype=np.float64)
    d = np.minimum(np.abs(got - want).max(axis=-1), np.abs(got + want).max(axis=-1))
    assert np.all(d <= atol), f"max difference up to sign {d.max():.3g} > {atol:g}"


LAYOUTS = ["C", "strided", "fortran", "reversed", "core-outer"]


def relayout(a: np.ndarray, how: str) -> np.ndarray:
    """The same values as `a` in another memory layout (a non-contiguous view for most)."""
    if how == "C":
        out = np.ascontiguousarray(a)
    elif how == "strided":
        big = np.full(tuple(2 * n for n in a.shape), np.nan, dtype=a.dtype)
        out = big[(slice(None, None, 2),) * a.ndim]
        out[...] = a
    elif how == "fortran":
        out = np.asfortranarray(a)
    elif how == "reversed":  # every stride negative
        out = np.flip(np.flip(a).copy())
    elif how == "core-outer":  # the last (core) axis has the largest stride
        out = np.moveaxis(np.ascontiguousarray(np.moveaxis(a, -1, 0)), 0, -1)
    else:  # pragma: no cover
        raise AssertionError(how)
    assert_array_equal(out, a)
    if how != "C":
        assert not out.flags.c_contiguous
    if how == "reversed":
        assert all(s < 0 for s in out.strides)
    return out


def tol_for(dtype: type) -> float:
    return TOL64 if dtype == np.float64 else TOL32


# ====================================================== 1. compiled kernels vs oracles


@pytest.mark.parametrize("layout", LAYOUTS)
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
class TestKernelsAgainstOracles:
    def test_qmul(self, dtype: type, layout: str) -> None:
        rng = np.random.default_rng(101)
        p, q = rand_q(rng, (N,)).astype(dtype), rand_q(rng, (N,)).astype(dtype)
        want = o_qmul(p, q)
        scale = (qnorm(p) * qnorm(q))[:, None]
        for got in (_core.qmul(relayout(p, layout), relayout(q, layout)), qt.multiply(relayout(p, layout), q)):
            assert got.dtype == dtype
            assert_scaled(got, want, scale, tol_for(dtype))

    def test_qconj(self, dtype: type, layout: str) -> None:
        q = rand_q(np.random.default_rng(102), (N,)).astype(dtype)
        for got in (_core.qconj(relayout(q, layout)), qt.conjugate(relayout(q, layout))):
            assert got.dtype == dtype
            assert_array_equal(got, o_qconj(q))  # sign flips are exact

    def test_qrotate(self, dtype: type, layout: str) -> None:
        rng = np.random.default_rng(103)
        q, v = rand_q(rng, (N,)).astype(dtype), rng.normal(size=(N, 3)).astype(dtype)
        want = o_qrotate(q, v)
        # Both the kernel's (w² - u.u) v + 2 (u.v) u + 2 w u x v and the oracle's two
        # products round a handful of terms of size |q|² |v|.
        scale = (qnorm(q) ** 2 * np.linalg.norm(v, axis=-1))[:, None]
        for got in (_core.qrotate(relayout(q, layout), relayout(v, layout)), qt.rotate(q, relayout(v, layout))):
            assert got.dtype == dtype
            assert_scaled(got, want, scale, 2 * tol_for(dtype))

    def test_qtomat(self, dtype: type, layout: str) -> None:
        q = rand_q(np.random.default_rng(104), (N,)).astype(dtype)
        got = _core.qtomat(relayout(q, layout))
        assert got.dtype == dtype
        assert got.shape == (N, 3, 3)
        assert_scaled(got, o_qtomat(q), (qnorm(q) ** 2)[:, None, None], tol_for(dtype))
        # the public function needs unit quaternions
        u = (q / qnorm(q)[:, None]).astype(dtype)
        got = qt.as_matrix(relayout(u, layout))
        assert got.dtype == dtype
        assert_scaled(got, o_qtomat(u), 1.0, tol_for(dtype))

    def test_mattoq_round_trip_and_scipy(self, dtype: type, layout: str) -> None:
        rng = np.random.default_rng(105)
        q = sign_fix(unit_q(rng, (N,)))
        R = o_qtomat(q).astype(dtype)
        for got in (_core.mattoq(relayout(R, layout)), qt.from_matrix(relayout(R, layout))):
            assert got.dtype == dtype
            assert got.shape == (N, 4)
            assert np.all(got[:, 0] >= 0)
            assert_scaled(got, q, 1.0, tol_for(dtype))
            want = Rotation.from_matrix(R.astype(np.float64)).as_quat(scalar_first=True)
            assert_scaled(got, sign_fix(want), 1.0, tol_for(dtype))

    def test_rotdefect(self, dtype: type, layout: str) -> None:
        rng = np.random.default_rng(106)
        general = rng.normal(size=(N, 3, 3))
        near = rot_mats(rng, (N,)) + 1e-7 * rng.normal(size=(N, 3, 3))
        for R in (general.astype(dtype), near.astype(dtype)):
            got = _core.rotdefect(relayout(R, layout))
            assert got.dtype == dtype
            assert got.shape == (N,)
            # terms of R^T R are of size |R|², those of the determinant |R|³
            scale = 1 + np.sum(R.astype(np.float64) ** 2, axis=(-2, -1)) ** 1.5
            assert_scaled(got, o_rotdefect(R), scale, 2 * tol_for(dtype))

    def test_qunitdefect(self, dtype: type, layout: str) -> None:
        q = rand_q(np.random.default_rng(107), (N,)).astype(dtype)
        got = _core.qunitdefect(relayout(q, layout))
        assert got.dtype == dtype
        assert got.shape == (N,)
        assert_scaled(got, o_qunitdefect(q), 1 + qnorm(q) ** 2, tol_for(dtype))


def test_rotdefect_of_rotations_is_rounding_and_nan_propagates() -> None:
    rng = np.random.default_rng(108)
    R = rot_mats(rng, (200,))
    # the matrices are themselves rounded (9 entries of a rounded unit quaternion): a few ulps
    assert np.all(_core.rotdefect(R) <= 8 * EPS)
    bad = np.stack([R[0], R[1], R[2]])
    bad[1, 2, 0] = np.nan
    bad[2, 0, 1] = np.inf
    with np.errstate(invalid="ignore"):  # inf * 0 in the kernel's NaN propagation
        d = _core.rotdefect(bad)
    assert d[0] <= 8 * EPS
    assert np.isnan(d[1]) and np.isnan(d[2])
    q = unit_q(rng, (3,))
    q[1, 3] = np.inf
    d = _core.qunitdefect(q)
    assert d[0] <= 4 * EPS and np.isinf(d[1])


class TestKernelOut:
    """`out=` (preallocated, non-contiguous, aliasing an input) of the raw generalized ufuncs."""

    def test_qmul_out(self) -> None:
        rng = np.random.default_rng(111)
        p, q = rand_q(rng, (N,)), rand_q(rng, (N,))
        want = o_qmul(p, q)
        scale = (qnorm(p) * qnorm(q))[:, None]
        out = np.full((N, 8), np.nan)[:, ::2]
        res = _core.qmul(p, q, out=out)
        assert res is out
        assert_scaled(out, want, scale, TOL64)
        pa, qa = p.copy(), q.copy()
        _core.qmul(pa, q, out=pa)  # out aliases the first input
        assert_scaled(pa, want, scale, TOL64)
        _core.qmul(p, qa, out=qa)  # ... and the second
        assert_scaled(qa, want, scale, TOL64)
        pp = p.copy()
        _core.qmul(pp, pp, out=pp)  # both inputs and the output are one array
        assert_scaled(pp, o_qmul(p, p), qnorm(p)[:, None] ** 2, TOL64)
        out32 = np.empty((N, 4), dtype=np.float32)
        _core.qmul(p.astype(np.float32), q.astype(np.float32), out=out32)
        assert_scaled(out32, want, scale, TOL32)

    def test_qconj_out(self) -> None:
        q = rand_q(np.random.default_rng(112), (N,))
        out = np.asfortranarray(np.empty((N, 4)))
        assert _core.qconj(q, out=out) is out
        assert_array_equal(out, o_qconj(q))
        qa = q.copy()
        _core.qconj(qa, out=qa)
        assert_array_equal(qa, o_qconj(q))

    def test_qrotate_out(self) -> None:
        rng = np.random.default_rng(113)
        q, v = rand_q(rng, (N,)), rng.normal(size=(N, 3))
        want = o_qrotate(q, v)
        scale = (qnorm(q) ** 2 * np.linalg.norm(v, axis=-1))[:, None]
        out = np.empty((3, N)).T
        assert _core.qrotate(q, v, out=out) is out
        assert_scaled(out, want, scale, 2 * TOL64)
        va = v.copy()
        _core.qrotate(q, va, out=va)  # out aliases v
        assert_scaled(va, want, scale, 2 * TOL64)

    def test_matrix_kernels_out(self) -> None:
        rng = np.random.default_rng(114)
        q = sign_fix(unit_q(rng, (N,)))
        R = np.asfortranarray(np.empty((N, 3, 3)))
        assert _core.qtomat(q, out=R) is R
        assert_scaled(R, o_qtomat(q), 1.0, TOL64)
        Rt = np.empty((N, 3, 3)).swapaxes(-1, -2)  # transposed layout of the output
        _core.qtomat(q, out=Rt)
        assert_scaled(Rt, o_qtomat(q), 1.0, TOL64)
        qo = np.full((N, 4, 2), np.nan)[..., 0]
        assert _core.mattoq(R, out=qo) is qo
        assert_scaled(qo, q, 1.0, TOL64)
        d = np.full(2 * N, np.nan)[::-2]
        assert _core.rotdefect(R, out=d) is d
        assert np.all(d <= 8 * EPS)  # R is rounded: see test_rotdefect_of_rotations...
        du = np.empty(N)
        assert _core.qunitdefect(q, out=du) is du
        assert np.all(du <= 4 * EPS)


def test_kernel_dtype_resolution() -> None:
    p = np.array([1.0, 2.0, 3.0, 4.0])
    assert _core.qmul(p.astype(np.float32), p.astype(np.float32)).dtype == np.float32
    assert _core.qmul(p.astype(np.float32), p).dtype == np.float64
    assert _core.qmul([1, 2, 3, 4], [1, 0, 0, 0]).dtype == np.float64
    assert_array_equal(_core.qmul([1, 2, 3, 4], [1, 0, 0, 0]), p)
    for kernel in (_core.qmul, _core.qconj, _core.qrotate, _core.qtomat, _core.mattoq, _core.rotdefect):
        assert kernel.types == [
            "f" * kernel.nin + "->" + "f" * kernel.nout,
            "d" * kernel.nin + "->" + "d" * kernel.nout,
        ]
    assert _core.qmul.signature == "(4),(4)->(4)"
    assert _core.qrotate.signature == "(4),(3)->(3)"
    assert _core.qtomat.signature == "(4)->(3,3)"
    assert _core.mattoq.signature == "(3,3)->(4)"


def test_public_float32_in_float32_out() -> None:
    rng = np.random.default_rng(115)
    q = unit_q(rng, (5,)).astype(np.float32)
    v = rng.normal(size=(5, 3)).astype(np.float32)
    outs = {
        "multiply": qt.multiply(q, q),
        "conjugate": qt.conjugate(q),
        "squared_norm": qt.squared_norm(q),
        "norm": qt.norm(q),
        "inverse": qt.inverse(q),
        "normalize": qt.normalize(q),
        "canonical": qt.canonical(q),
        "pure": qt.pure(v),
        "rotate": qt.rotate(q, v),
        "as_matrix": qt.as_matrix(q),
        "from_matrix": qt.from_matrix(qt.as_matrix(q)),
        "from_rotvec": qt.from_rotvec(v),
        "as_rotvec": qt.as_rotvec(q),
        "from_axis_angle": qt.from_axis_angle(v, np.float32(0.5)),
        "as_axis_angle[angle]": qt.as_axis_angle(q)[1],
    }
    wrong = {k: o.dtype for k, o in outs.items() if o.dtype != np.float32}
    assert not wrong
    assert_scaled(qt.as_rotvec(q), o_as_rotvec(q), np.pi, TOL32)
    assert_scaled(qt.from_rotvec(v), o_from_rotvec(v), 1.0, TOL32)
    assert_scaled(qt.inverse(q), o_qconj(q) / qnorm(q)[:, None] ** 2, 1.0, TOL32)


def test_as_axis_angle_float32_axis_dtype() -> None:
    q = np.array([[0.6, 0.8, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]], dtype=np.float32)
    axis, angle = qt.as_axis_angle(q)
    assert angle.dtype == np.float32
    assert axis.dtype == np.float32


@pytest.mark.parametrize("dtype", [np.int16, np.uint8, np.bool_])
def test_small_integer_input_is_promoted_to_float64(dtype: type) -> None:
    p = np.array([1, 1, 0, 1], dtype=dtype)
    assert qt.multiply(p, p).dtype == np.float64
    assert qt.conjugate(p).dtype == np.float64
    assert qt.rotate(p, np.array([1, 0, 0], dtype=dtype)).dtype == np.float64


def test_int16_product_is_exact() -> None:
    p = np.array([4097, 1, 0, 0], dtype=np.int16)
    q = np.array([4097, 0, 0, 0], dtype=np.int16)
    # 4097**2 = 16785409 needs 25 bits: exact in float64 (what as_float_array promises for integers)
    assert_array_equal(qt.multiply(p, q), [16785409.0, 4097.0, 0.0, 0.0])


# ============================================================== 2. group axioms


@pytest.fixture(scope="module")
def batch() -> dict[str, np.ndarray]:
    rng = np.random.default_rng(201)
    n = 500
    return {
        "p": rand_q(rng, (n,)),
        "q": rand_q(rng, (n,)),
        "r": rand_q(rng, (n,)),
        "up": unit_q(rng, (n,)),
        "uq": unit_q(rng, (n,)),
        "v": rng.normal(size=(n, 3)),
    }


class TestGroupAxioms:
    def test_associativity(self, batch: dict[str, np.ndarray]) -> None:
        p, q, r = batch["p"], batch["q"], batch["r"]
        lhs = qt.multiply(qt.multiply(p, q), r)
        rhs = qt.multiply(p, qt.multiply(q, r))
        assert_scaled(lhs, rhs, (qnorm(p) * qnorm(q) * qnorm(r))[:, None], 2 * TOL64)

    def test_identity(self, batch: dict[str, np.ndarray]) -> None:
        q = batch["q"]
        one = qt.identity()
        assert_array_equal(one, [1.0, 0.0, 0.0, 0.0])
        assert_array_equal(qt.multiply(one, q), q)  # products with 1 and 0 are exact
        assert_array_equal(qt.multiply(q, one), q)
        assert_array_equal(qt.multiply(qt.identity((500,)), q), q)

    def test_inverse(self, batch: dict[str, np.ndarray]) -> None:
        q = batch["q"]
        inv = qt.inverse(q)
        assert_scaled(inv, o_qconj(q) / (qnorm(q) ** 2)[:, None], 1 / qnorm(q)[:, None], TOL64)
        one = np.broadcast_to(qt.identity(), q.shape)
        assert_scaled(qt.multiply(q, inv), one, 1.0, TOL64)
        assert_scaled(qt.multiply(inv, q), one, 1.0, TOL64)
        assert_scaled(qt.inverse(inv), q, qnorm(q)[:, None], TOL64)
        u = batch["uq"]
        assert_scaled(qt.inverse(u), qt.conjugate(u), 1.0, TOL64)

    def test_conjugate_of_product(self, batch: dict[str, np.ndarray]) -> None:
        p, q = batch["p"], batch["q"]
        lhs = qt.conjugate(qt.multiply(p, q))
        rhs = qt.multiply(qt.conjugate(q), qt.conjugate(p))
        assert_scaled(lhs, rhs, (qnorm(p) * qnorm(q))[:, None], TOL64)
        assert_array_equal(qt.conjugate(qt.conjugate(q)), q)

    def test_norm_is_multiplicative(self, batch: dict[str, np.ndarray]) -> None:
        p, q = batch["p"], batch["q"]
        assert_allclose(qt.norm(qt.multiply(p, q)), qt.norm(p) * qt.norm(q), rtol=TOL64, atol=0)
        assert_allclose(qt.squared_norm(q), np.sum(q * q, axis=-1), rtol=2 * EPS, atol=0)
        assert_allclose(qt.norm(q), np.linalg.norm(q, axis=-1), rtol=2 * EPS, atol=0)
        qq = qt.multiply(q, qt.conjugate(q))  # q q* = (|q|², 0)
        want = np.zeros_like(q)
        want[:, 0] = qnorm(q) ** 2
        assert_scaled(qq, want, (qnorm(q) ** 2)[:, None], TOL64)

    def test_normalize(self, batch: dict[str, np.ndarray]) -> None:
        q = batch["q"]
        u = qt.normalize(q)
        assert_allclose(qt.norm(u), 1.0, rtol=0, atol=2 * EPS)
        assert_scaled(u, q / qnorm(q)[:, None], 1.0, 2 * EPS)
        assert np.all(qt.is_unit(u)) and not np.any(qt.is_unit(2 * u))

    def test_double_cover(self, batch: dict[str, np.ndarray]) -> None:
        u = batch["uq"]
        assert_array_equal(qt.as_matrix(u), qt.as_matrix(-u))  # even in every entry: exact
        assert_array_equal(qt.rotate(u, batch["v"]), qt.rotate(-u, batch["v"]))

    def test_matrix_is_a_homomorphism(self, batch: dict[str, np.ndarray]) -> None:
        p, q = batch["up"], batch["uq"]
        lhs = qt.as_matrix(qt.multiply(p, q))
        rhs = qt.as_matrix(p) @ qt.as_matrix(q)
        assert_scaled(lhs, rhs, 1.0, 2 * TOL64)
        R = qt.as_matrix(q)
        # R is rounded from a rounded unit quaternion: R^T R is I to a few more ulps
        assert_scaled(np.swapaxes(R, -1, -2) @ R, np.broadcast_to(np.eye(3), R.shape), 1.0, 2 * TOL64)
        assert_allclose(np.linalg.det(R), 1.0, rtol=0, atol=4 * TOL64)  # LU of a rounded R: ~6 roundings
        assert_scaled(qt.as_matrix(qt.conjugate(q)), np.swapaxes(R, -1, -2), 1.0, TOL64)

    def test_rotation_action(self, batch: dict[str, np.ndarray]) -> None:
        q, v = batch["uq"], batch["v"]
        vn = np.linalg.norm(v, axis=-1)[:, None]
        got = qt.rotate(q, v)
        assert_scaled(got, np.einsum("nij,nj->ni", qt.as_matrix(q), v), vn, 2 * TOL64)
        assert_scaled(got, o_qrotate(q, v), vn, 2 * TOL64)
        assert_allclose(np.linalg.norm(got, axis=-1), vn[:, 0], rtol=2 * TOL64, atol=0)
        # composition acts as successive rotations
        p = batch["up"]
        assert_scaled(qt.rotate(qt.multiply(p, q), v), qt.rotate(p, qt.rotate(q, v)), vn, 4 * TOL64)
        # rotate(q, v) undoes with the conjugate
        assert_scaled(qt.rotate(qt.conjugate(q), got), v, vn, 4 * TOL64)

    def test_rotate_non_unit_scales_by_squared_norm(self, batch: dict[str, np.ndarray]) -> None:
        q, v = batch["q"], batch["v"]
        n2 = qnorm(q) ** 2
        want = n2[:, None] * np.einsum("nij,nj->ni", o_qtomat(q / qnorm(q)[:, None]), v)
        assert_scaled(qt.rotate(q, v), want, (n2 * np.linalg.norm(v, axis=-1))[:, None], 4 * TOL64)

    def test_seed_multiplication_table(self) -> None:
        one, i, j, k = np.eye(4)
        table = [
            (i, i, -one),
            (j, j, -one),
            (k, k, -one),
            (i, j, k),
            (j, k, i),
            (k, i, j),
            (j, i, -k),
            (k, j, -i),
            (i, k, -j),
        ]
        for a, b, want in table:
            assert_array_equal(qt.multiply(a, b), want)
        # the seed's vector form (p0 q0 - p.q, p0 q + q0 p + p x q) on integers: exact
        p, q = np.array([1.0, 2, 3, 4]), np.array([2.0, 1, 4, 7])
        want = np.r_[p[0] * q[0] - p[1:] @ q[1:], p[0] * q[1:] + q[0] * p[1:] + np.cross(p[1:], q[1:])]
        assert_array_equal(qt.multiply(p, q), want)
        assert_array_equal(qt.multiply(p, q), [-40.0, 10.0, 0.0, 20.0])


# Components of size 1e-100 .. 1e3 or exactly 0: |q|² neither under- nor overflows
# (see test_extreme_but_finite_magnitudes for what happens beyond).
_bounded = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False).map(lambda x: 0.0 if abs(x) < 1e-100 else x)
_quat = hnp.arrays(np.float64, (4,), elements=_bounded)


@settings(max_examples=150, deadline=None)
@given(_quat, _quat, _quat)
def test_hypothesis_associativity_and_norm(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> None:
    scale = qnorm(p) * qnorm(q) * qnorm(r) + 1e-300
    assert_scaled(qt.multiply(qt.multiply(p, q), r), qt.multiply(p, qt.multiply(q, r)), scale, 2 * TOL64)
    assert_scaled(qt.multiply(p, q), o_qmul(p, q), qnorm(p) * qnorm(q) + 1e-300, TOL64)
    assert_scaled(qt.norm(qt.multiply(p, q)), qnorm(p) * qnorm(q), qnorm(p) * qnorm(q) + 1e-300, TOL64)


@settings(max_examples=150, deadline=None)
@given(_quat.filter(lambda q: np.linalg.norm(q) > 1e-3))
def test_hypothesis_rotation_round_trips(q: np.ndarray) -> None:
    u = qt.normalize(q)
    assert_same_rotation(qt.from_matrix(qt.as_matrix(u)), u, 8 * EPS)
    assert_same_rotation(qt.from_rotvec(qt.as_rotvec(u)), u, 8 * EPS)
    assert_same_rotation(qt.from_axis_angle(*qt.as_axis_angle(u)), u, 8 * EPS)
    c = qt.canonical(u)
    assert_array_equal(qt.canonical(-u), c)
    assert_array_equal(np.abs(c), np.abs(u))


# ===================================================== 3. round trips and scipy


@pytest.fixture(scope="module")
def rotations() -> dict[str, Any]:
    rng = np.random.default_rng(301)
    n = 300
    q = unit_q(rng, (n,))
    return {"q": q, "R": o_qtomat(q), "scipy": Rotation.from_quat(q, scalar_first=True)}


class TestRoundTrips:
    def test_matrix(self, rotations: dict[str, Any]) -> None:
        q, R = rotations["q"], rotations["R"]
        back = qt.from_matrix(qt.as_matrix(q))
        assert np.all(back[:, 0] >= 0)
        assert_scaled(back, sign_fix(q), 1.0, 2 * TOL64)
        assert_scaled(qt.as_matrix(qt.from_matrix(R)), R, 1.0, 2 * TOL64)

    def test_rotvec(self, rotations: dict[str, Any]) -> None:
        q = rotations["q"]
        rv = qt.as_rotvec(q)
        assert np.all(np.linalg.norm(rv, axis=-1) <= np.pi * (1 + EPS))
        assert_scaled(qt.from_rotvec(rv), sign_fix(q), 1.0, 2 * TOL64)
        rng = np.random.default_rng(311)
        v = unit_vec(rng, (300,)) * rng.uniform(0, np.pi - 1e-3, size=(300, 1))
        assert_scaled(qt.as_rotvec(qt.from_rotvec(v)), v, np.pi, 2 * TOL64)

    def test_axis_angle(self, rotations: dict[str, Any]) -> None:
        q = rotations["q"]
        axis, angle = qt.as_axis_angle(q)
        assert axis.shape == (300, 3) and angle.shape == (300,)
        assert_allclose(np.linalg.norm(axis, axis=-1), 1.0, rtol=0, atol=2 * EPS)
        assert np.all((angle >= 0) & (angle <= np.pi))
        assert_scaled(qt.from_axis_angle(axis, angle), sign_fix(q), 1.0, 2 * TOL64)
        rng = np.random.default_rng(312)
        e = unit_vec(rng, (300,))
        theta = rng.uniform(1e-3, np.pi - 1e-3, size=300)
        # any non-zero axis length is normalized away
        ax2, an2 = qt.as_axis_angle(qt.from_axis_angle(e * rng.uniform(0.1, 10, size=(300, 1)), theta))
        assert_scaled(ax2, e, 1.0, 4 * TOL64)
        assert_allclose(an2, theta, rtol=2 * TOL64, atol=0)

    def test_axis_angle_matches_rotvec(self, rotations: dict[str, Any]) -> None:
        q = rotations["q"]
        axis, angle = qt.as_axis_angle(q)
        assert_scaled(axis * angle[:, None], qt.as_rotvec(q), np.pi, 2 * TOL64)
        rv = qt.as_rotvec(q)
        th = np.linalg.norm(rv, axis=-1)
        assert_scaled(qt.from_axis_angle(rv, th), qt.from_rotvec(rv), 1.0, 2 * TOL64)

    def test_angles_outside_zero_pi(self, rotations: dict[str, Any]) -> None:
        rng = np.random.default_rng(313)
        e = unit_vec(rng, (100,))
        theta = rng.uniform(-3 * np.pi, 3 * np.pi, size=100)
        q = qt.from_axis_angle(e, theta)
        assert_allclose(qt.norm(q), 1.0, rtol=0, atol=2 * EPS)
        assert_array_equal(qt.from_axis_angle(-e, -theta), q)
        assert_scaled(qt.from_rotvec(e * theta[:, None]), q, 1.0, 4 * TOL64)
        _, angle = qt.as_axis_angle(q)
        want = np.abs(np.mod(theta + np.pi, 2 * np.pi) - np.pi)  # the angle folded into [0, π]
        assert_allclose(angle, want, rtol=0, atol=8 * TOL64)

    def test_scipy(self, rotations: dict[str, Any]) -> None:
        q, rot = rotations["q"], rotations["scipy"]
        got = qt.as_scipy(q)
        assert isinstance(got, Rotation) and len(got) == 300
        assert_scaled(got.as_quat(scalar_first=True), q, 1.0, TOL64)
        assert_scaled(qt.from_scipy(qt.as_scipy(q)), q, 1.0, TOL64)
        assert_scaled(qt.as_scipy(qt.from_scipy(rot)).as_matrix(), rot.as_matrix(), 1.0, TOL64)
        single = qt.as_scipy(q[0])
        assert single.single
        assert qt.from_scipy(single).shape == (4,)
        assert_scaled(qt.from_scipy(Rotation.from_quat([0.0, 0.0, 0.0, 1.0])), [1.0, 0, 0, 0], 1.0, 0)


class TestAgainstScipy:
    def test_as_matrix(self, rotations: dict[str, Any]) -> None:
        assert_scaled(qt.as_matrix(rotations["q"]), rotations["scipy"].as_matrix(), 1.0, 2 * TOL64)

    def test_as_rotvec(self, rotations: dict[str, Any]) -> None:
        assert_scaled(qt.as_rotvec(rotations["q"]), rotations["scipy"].as_rotvec(), np.pi, 2 * TOL64)

    def test_from_rotvec(self, rotations: dict[str, Any]) -> None:
        rng = np.random.default_rng(314)
        v = unit_vec(rng, (300,)) * rng.uniform(0, np.pi, size=(300, 1))
        want = Rotation.from_rotvec(v).as_quat(scalar_first=True)
        assert_scaled(qt.from_rotvec(v), want, 1.0, 2 * TOL64)
        assert_scaled(qt.from_rotvec(v), o_from_rotvec(v), 1.0, 2 * TOL64)

    def test_from_matrix(self, rotations: dict[str, Any]) -> None:
        R = rotations["scipy"].as_matrix()
        want = Rotation.from_matrix(R).as_quat(scalar_first=True)
        assert_same_rotation(qt.from_matrix(R), want, 2 * TOL64)

    def test_rotate(self, rotations: dict[str, Any]) -> None:
        rng = np.random.default_rng(315)
        v = rng.normal(size=(300, 3))
        assert_scaled(
            qt.rotate(rotations["q"], v),
            rotations["scipy"].apply(v),
            np.linalg.norm(v, axis=-1)[:, None],
            4 * TOL64,
        )

    def test_product_composes_like_scipy(self, rotations: dict[str, Any]) -> None:
        rot = rotations["scipy"]
        other = Rotation.from_quat(unit_q(np.random.default_rng(320), (300,)))
        want = (rot * other).as_quat(scalar_first=True)
        got = qt.multiply(qt.from_scipy(rot), qt.from_scipy(other))
        assert_same_rotation(got, want, 2 * TOL64)


# ============================================================== 4. edge cases


class TestEdgeCases:
    def test_identity(self) -> None:
        one = qt.identity()
        assert one.shape == (4,) and one.dtype == np.float64
        assert_array_equal(qt.as_matrix(one), np.eye(3))
        assert_array_equal(qt.from_matrix(np.eye(3)), one)
        assert_array_equal(qt.as_rotvec(one), np.zeros(3))
        assert_array_equal(qt.from_rotvec(np.zeros(3)), one)
        axis, angle = qt.as_axis_angle(one)
        assert_array_equal(axis, [0.0, 0.0, 1.0])  # undefined axis: (0, 0, 1) as rotm2axang
        assert angle == 0.0
        assert_array_equal(qt.as_axis_angle(-one)[0], [0.0, 0.0, 1.0])
        assert qt.as_axis_angle(-one)[1] == 0.0
        assert_array_equal(qt.from_axis_angle([0.0, 0.0, 2.0], 0.0), one)
        assert_array_equal(qt.inverse(one), one)
        assert_array_equal(qt.rotate(one, [1.0, 2.0, 3.0]), [1.0, 2.0, 3.0])
        assert_array_equal(qt.identity((2, 3)), np.broadcast_to(one, (2, 3, 4)))

    @pytest.mark.parametrize("angle", [1e-10, 1e-8, 1e-6, 0.99e-4, 1e-4, 1.01e-4, 1e-3])
    def test_small_angles_keep_relative_precision(self, angle: float) -> None:
        rng = np.random.default_rng(401)
        e = unit_vec(rng, (50,))
        v = angle * e
        q = qt.from_rotvec(v)
        # relative to the size of the vector part, sin(θ/2) ≈ θ/2
        assert_scaled(q[:, 1:], o_from_rotvec(v)[:, 1:], angle / 2, 2 * TOL64)
        assert_allclose(q[:, 0], np.cos(angle / 2), rtol=EPS, atol=0)
        back = qt.as_rotvec(q)
        assert_scaled(back, v, angle, TOL64)
        assert_allclose(np.linalg.norm(back, axis=-1), angle, rtol=TOL64, atol=0)
        assert_scaled(qt.as_rotvec(q), Rotation.from_quat(q, scalar_first=True).as_rotvec(), angle, 2 * TOL64)
        axis, th = qt.as_axis_angle(q)
        assert_allclose(th, angle, rtol=TOL64, atol=0)
        assert_scaled(axis, e, 1.0, TOL64)  # u / |u|: exact to rounding at any angle

    def test_tiny_rotvec_exact_digits(self) -> None:
        v = np.array([1e-10, -2e-10, 3e-10])
        q = qt.from_rotvec(v)
        assert q[0] == 1.0
        # sin(θ/2)/θ = 1/2 - θ²/48 differs from 1/2 by 3e-22: the vector part is v/2 to the last bit
        assert_array_equal(q[1:], v / 2)
        assert_allclose(qt.as_rotvec(q), v, rtol=EPS, atol=0)

    @pytest.mark.parametrize("axis", [0, 1, 2])
    def test_half_turn_about_coordinate_axis(self, axis: int) -> None:
        R = -np.eye(3)
        R[axis, axis] = 1.0
        q = qt.from_matrix(R)
        want = np.zeros(4)
        want[1 + axis] = 1.0
        assert_array_equal(q, want)
        rv = qt.as_rotvec(q)
        assert_allclose(np.abs(rv), np.pi * want[1:], rtol=0, atol=0)
        ax, angle = qt.as_axis_angle(q)
        assert angle == np.pi
        assert_array_equal(np.abs(ax), want[1:])
        assert_array_equal(qt.as_matrix(q), R)
        assert_allclose(qt.from_rotvec(np.pi * want[1:])[1:], want[1:], rtol=0, atol=EPS)
        assert abs(qt.from_rotvec(np.pi * want[1:])[0]) <= EPS

    def test_half_turns_about_random_axes(self) -> None:
        rng = np.random.default_rng(402)
        e = unit_vec(rng, (200,))
        R = 2 * e[:, :, None] * e[:, None, :] - np.eye(3)  # rotation by π about e
        q = qt.from_matrix(R)
        assert_allclose(qt.norm(q), 1.0, rtol=0, atol=2 * EPS)
        assert np.all(np.abs(q[:, 0]) <= 2 * TOL64)
        assert_same_rotation(q[:, 1:], e, 2 * TOL64)
        rv = qt.as_rotvec(q)
        assert_allclose(np.linalg.norm(rv, axis=-1), np.pi, rtol=2 * TOL64, atol=0)
        assert_same_rotation(rv / np.pi, e, 2 * TOL64)
        _, angle = qt.as_axis_angle(q)
        assert_allclose(angle, np.pi, rtol=2 * TOL64, atol=0)
        assert_scaled(qt.as_matrix(q), R, 1.0, 2 * TOL64)

    def test_w_near_zero(self) -> None:
        rng = np.random.default_rng(403)
        e = unit_vec(rng, (100,))
        for w in (1e-9, 1e-13, -1e-13, 0.0):
            q = np.concatenate([np.full((100, 1), w), e * np.sqrt(1 - w * w)], axis=-1)
            angle = 2 * np.arctan2(np.sqrt(1 - w * w), abs(w))
            rv = qt.as_rotvec(q)
            assert_allclose(np.linalg.norm(rv, axis=-1), angle, rtol=2 * TOL64, atol=0)
            assert_same_rotation(qt.from_rotvec(rv), q, 2 * TOL64)
            back = qt.from_matrix(qt.as_matrix(q))
            assert np.all(back[:, 0] >= 0)
            assert_same_rotation(back, q, 2 * TOL64)
            assert_scaled(qt.canonical(q), o_canonical(q), 1.0, 0)

    def test_negated_quaternion(self) -> None:
        q = unit_q(np.random.default_rng(404), (100,))
        assert_array_equal(qt.as_matrix(-q), qt.as_matrix(q))
        assert_array_equal(qt.as_rotvec(-q), qt.as_rotvec(q))
        ax1, an1 = qt.as_axis_angle(-q)
        ax2, an2 = qt.as_axis_angle(q)
        assert_array_equal(ax1, ax2)
        assert_array_equal(an1, an2)
        assert_array_equal(qt.canonical(-q), qt.canonical(q))
        assert_array_equal(qt.multiply(-q, q), -qt.multiply(q, q))

    def test_canonical(self) -> None:
        q = rand_q(np.random.default_rng(405), (100,))
        c = qt.canonical(q)
        assert np.all(c[:, 0] > 0)
        assert_array_equal(c, sign_fix(q))
        assert_array_equal(qt.canonical(c), c)
        cases = np.array(
            [
                [0.0, -1.0, 0.0, 0.0],
                [0.0, 0.0, -0.6, 0.8],
                [0.0, 0.0, 0.0, -1.0],
                [-0.0, -0.6, 0.8, 0.0],  # -0.0 is zero: x decides
                [0.0, 0.6, -0.8, 0.0],
                [-1e-300, 1.0, 0.0, 0.0],  # a tiny negative w still decides
                [0.0, 0.0, 0.0, 0.0],
            ]
        )
        want = np.array(
            [
                [0.0, 1.0, 0.0, 0.0],
                [0.0, 0.0, 0.6, -0.8],
                [0.0, 0.0, 0.0, 1.0],
                [0.0, 0.6, -0.8, 0.0],
                [0.0, 0.6, -0.8, 0.0],
                [1e-300, -1.0, 0.0, 0.0],
                [0.0, 0.0, 0.0, 0.0],
            ]
        )
        got = qt.canonical(cases)
        assert_array_equal(got, want)
        assert_array_equal(got, o_canonical(cases))
        assert_array_equal(qt.as_matrix(got[:5]), qt.as_matrix(cases[:5]))
        assert qt.canonical(np.array([0.0, -1, 0, 0], dtype=np.float32)).dtype == np.float32

    @pytest.mark.parametrize(
        ("branch", "axis", "angle"),
        [
            (0, [0.3, -0.5, 0.8], 0.5),  # trace largest
            (1, [0.9, 0.3, -0.3], 2.8),  # r00 largest
            (2, [-0.2, 0.95, 0.25], 2.9),  # r11 largest
            (3, [0.1, -0.3, 0.95], 3.0),  # r22 largest
            (3, [0.0, 0.0, 1.0], 3.1),  # r22 largest, w small
            (None, [1.0, 0.0, 0.0], np.pi / 2),  # tie trace = r00 = 1
            (None, [1.0, 1.0, 0.0], np.pi),  # tie r00 = r11 = 0
            (None, [0.0, 1.0, 1.0], np.pi),  # tie r11 = r22 = 0, r00 = -1
            (None, [1.0, 1.0, 1.0], 2 * np.pi / 3),  # cyclic permutation: trace = r00 = r11 = r22 = 0
        ],
    )
    def test_shepperd_branches(self, branch: int | None, axis: list[float], angle: float) -> None:
        e = np.array(axis) / np.linalg.norm(axis)
        q = np.r_[np.cos(angle / 2), np.sin(angle / 2) * e]
        R = o_qtomat(q)
        if branch is not None:
            # the kernel divides by the largest of trace, r00, r11, r22
            assert int(np.argmax([np.trace(R), R[0, 0], R[1, 1], R[2, 2]])) == branch
        got = qt.from_matrix(R)
        assert got[0] >= 0
        assert_allclose(np.linalg.norm(got), 1.0, rtol=0, atol=2 * EPS)
        assert_same_rotation(got, q, 2 * TOL64)
        assert_same_rotation(got, Rotation.from_matrix(R).as_quat(scalar_first=True), 2 * TOL64)
        assert_scaled(qt.as_matrix(got), R, 1.0, 2 * TOL64)
        got32 = _core.mattoq(R.astype(np.float32))
        assert got32.dtype == np.float32
        assert_same_rotation(got32, q, TOL32)
        # exact inputs give exact outputs where the maths allows
        if angle == np.pi and branch is None:
            assert abs(got[0]) <= EPS

    def test_exact_matrices(self) -> None:
        perm = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # 120° about (1, 1, 1)
        assert_allclose(qt.from_matrix(perm), [0.5, 0.5, 0.5, 0.5], rtol=0, atol=EPS)
        quarter = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # 90° about x
        assert_allclose(qt.from_matrix(quarter), [np.sqrt(0.5), np.sqrt(0.5), 0.0, 0.0], rtol=0, atol=EPS)
        assert_allclose(qt.as_matrix([0.5, 0.5, 0.5, 0.5]), perm, rtol=0, atol=0)

    def test_near_rotation_within_tolerance_is_normalized(self) -> None:
        rng = np.random.default_rng(406)
        q = sign_fix(unit_q(rng, (100,)))
        R = o_qtomat(q) + 1e-8 * rng.normal(size=(100, 3, 3))
        got = qt.from_matrix(R)
        assert_allclose(qt.norm(got), 1.0, rtol=0, atol=2 * EPS)  # a unit quaternion
        assert np.all(qt.is_unit(got, tol=4 * EPS))
        # the noise moves the quaternion by O(1e-8)
        assert_scaled(got, q, 1.0, 1e-7)
        # scaled by 1 + 3e-7: within the default tolerance 1e-6, accepted and normalized; Shepperd's
        # sqrt(1 + s tr) is not homogeneous in the scale s, so q moves by O(3e-7), not by rounding
        got = qt.from_matrix(o_qtomat(q) * (1 + 3e-7))
        assert_allclose(qt.norm(got), 1.0, rtol=0, atol=2 * EPS)
        assert_scaled(got, q, 1.0, 3e-7)

    def test_is_unit_boundary(self) -> None:
        q = np.array([[np.sqrt(1 + 0.9e-6), 0, 0, 0], [np.sqrt(1 + 1.1e-6), 0, 0, 0], [np.nan, 0, 0, 0]])
        assert_array_equal(qt.is_unit(q), [True, False, False])
        assert_array_equal(qt.is_unit(q, tol=2e-6), [True, True, False])
        assert qt.is_unit(np.array([0.6, 0.8, 0.0, 0.0])).shape == ()
        assert qt.is_unit([1, 0, 0, 0]).dtype == np.bool_
        # the unit tolerance is also what the as_* conversions accept
        qt.as_matrix(q[0])
        with pytest.raises(NotUnitError):
            qt.as_matrix(q[1])
        qt.as_matrix(q[1], tol=2e-6)

    def test_pure(self) -> None:
        v = np.array([[1.0, 2.0, 3.0], [-4.0, 5.0, -6.0]])
        assert_array_equal(qt.pure(v), [[0.0, 1.0, 2.0, 3.0], [0.0, -4.0, 5.0, -6.0]])
        assert_array_equal(qt.pure([1, 2, 3]), [0.0, 1.0, 2.0, 3.0])
        # q (0, v) q* via multiply equals rotate
        q = unit_q(np.random.default_rng(407), (2,))
        full = qt.multiply(qt.multiply(q, qt.pure(v)), qt.conjugate(q))
        assert_scaled(full[:, 0], np.zeros(2), np.linalg.norm(v, axis=-1), TOL64)
        assert_scaled(full[:, 1:], qt.rotate(q, v), np.linalg.norm(v, axis=-1)[:, None], 2 * TOL64)

    def test_empty_batches(self) -> None:
        e = np.zeros((0, 4))
        assert qt.multiply(e, e).shape == (0, 4)
        assert qt.inverse(e).shape == (0, 4)
        assert qt.normalize(e).shape == (0, 4)
        assert qt.as_matrix(e).shape == (0, 3, 3)
        assert qt.from_matrix(np.zeros((0, 3, 3))).shape == (0, 4)
        assert qt.as_rotvec(e).shape == (0, 3)
        assert qt.canonical(e).shape == (0, 4)
        assert Quaternion(e).shape == (0,)


class TestSeedExamples:
    """The quaternion part of the seed's worked examples (MATLAB prints four decimals)."""

    R = rotx(0.1) @ roty(-0.2) @ rotz(0.3)
    RA = rotx(0.5) @ roty(1.2) @ rotz(0.1)

    def test_rotm2quat(self) -> None:
        qR = qt.from_matrix(self.R)
        assert_array_equal(np.round(qR, 4), [0.9833, 0.0343, -0.1060, 0.1436])
        T_block = [[0.9363, -0.2896, -0.1987], [0.2751, 0.9564, -0.0978], [0.2184, 0.0370, 0.9752]]
        assert_array_equal(np.round(qt.as_matrix(qR), 4), T_block)
        assert_scaled(qt.as_matrix(qR), self.R, 1.0, 2 * TOL64)

    def test_product_of_rotations_prints_like_dqdisp(self) -> None:
        qA, qR = qt.from_matrix(self.RA), qt.from_matrix(self.R)
        assert str(Quaternion(qt.multiply(qA, qR))) == "(0.80167 + 0.35057i + 0.41628j + 0.24727k)"
        assert_same_rotation(qt.multiply(qA, qR), qt.from_matrix(self.RA @ self.R), 2 * TOL64)

    def test_docstring_example(self) -> None:
        q = Quaternion([1, 2, 3, 4])
        assert str(q * q.conj()) == "(30 + 0i + 0j + 0k)"


# ============================================================== 5. broadcasting

BATCHES = [(), (3,), (2, 3), (2, 1, 3)]


def _axis_angle_stacked(q: Any) -> np.ndarray:
    axis, angle = qt.as_axis_angle(q)
    return np.concatenate([axis, np.asarray(angle)[..., None]], axis=-1)


UNARY = {
    # name: (function, core shape of the input, kind of input, core shape of the output)
    "conjugate": (qt.conjugate, (4,), "q", (4,)),
    "squared_norm": (qt.squared_norm, (4,), "q", ()),
    "norm": (qt.norm, (4,), "q", ()),
    "inverse": (qt.inverse, (4,), "q", (4,)),
    "normalize": (qt.normalize, (4,), "q", (4,)),
    "is_unit": (qt.is_unit, (4,), "u", ()),
    "canonical": (qt.canonical, (4,), "q", (4,)),
    "as_matrix": (qt.as_matrix, (4,), "u", (3, 3)),
    "as_rotvec": (qt.as_rotvec, (4,), "u", (3,)),
    "as_axis_angle": (_axis_angle_stacked, (4,), "u", (4,)),
    "pure": (qt.pure, (3,), "v", (4,)),
    "from_rotvec": (qt.from_rotvec, (3,), "v", (4,)),
    "from_matrix": (qt.from_matrix, (3, 3), "R", (4,)),
}


def _make(kind: str, batch: tuple[int, ...], rng: np.random.Generator) -> np.ndarray:
    if kind == "q":
        return rand_q(rng, batch)
    if kind == "u":
        return unit_q(rng, batch)
    if kind == "v":
        return rng.normal(size=(*batch, 3))
    return rot_mats(rng, batch)


@pytest.mark.parametrize("batch", BATCHES, ids=str)
@pytest.mark.parametrize("name", list(UNARY))
def test_broadcasting_unary(name: str, batch: tuple[int, ...]) -> None:
    func, _core_in, kind, core_out = UNARY[name]
    rng = np.random.default_rng(501)
    x = _make(kind, batch, rng)
    out = np.asarray(func(x))
    assert out.shape == (*batch, *core_out)
    for idx in np.ndindex(*batch):
        assert_scaled(out[idx], np.asarray(func(x[idx])), 1.0 + np.abs(out[idx]), 2 * EPS)
    # nested lists are accepted as well as arrays
    assert_scaled(np.asarray(func(x.tolist())), out, 1.0 + np.abs(out), 0)


@pytest.mark.parametrize("batch", BATCHES, ids=str)
def test_broadcasting_binary(batch: tuple[int, ...]) -> None:
    rng = np.random.default_rng(502)
    p, q, u = rand_q(rng, batch), rand_q(rng, batch), unit_q(rng, batch)
    v = rng.normal(size=(*batch, 3))
    ang = rng.uniform(-4, 4, size=batch)
    got = {
        "multiply": qt.multiply(p, q),
        "rotate": qt.rotate(u, v),
        "from_axis_angle": qt.from_axis_angle(v, ang),
    }
    assert got["multiply"].shape == (*batch, 4)
    assert got["rotate"].shape == (*batch, 3)
    assert got["from_axis_angle"].shape == (*batch, 4)
    for idx in np.ndindex(*batch):
        assert_scaled(got["multiply"][idx], o_qmul(p[idx], q[idx]), qnorm(p[idx]) * qnorm(q[idx]), TOL64)
        assert_scaled(got["rotate"][idx], o_qrotate(u[idx], v[idx]), np.linalg.norm(v[idx]), 2 * TOL64)
        e = v[idx] / np.linalg.norm(v[idx])
        want = np.r_[np.cos(ang[idx] / 2), e * np.sin(ang[idx] / 2)]
        assert_scaled(got["from_axis_angle"][idx], want, 1.0, 2 * TOL64)
    # a single element against the batch, both ways round
    one = rand_q(rng)
    assert_scaled(qt.multiply(one, q), o_qmul(one, q), 1 + qnorm(q)[..., None] * qnorm(one), TOL64)
    assert_scaled(qt.multiply(q, one), o_qmul(q, one), 1 + qnorm(q)[..., None] * qnorm(one), TOL64)
    assert qt.rotate(u, [1.0, 0.0, 0.0]).shape == (*batch, 3)
    assert qt.rotate(qt.identity(), v).shape == (*batch, 3)
    assert qt.from_axis_angle([0.0, 0.0, 1.0], ang).shape == (*batch, 4)
    assert qt.from_axis_angle(v, 0.3).shape == (*batch, 4)
    assert qt.identity(batch).shape == (*batch, 4)
    assert Quaternion.identity(batch).shape == batch


def test_broadcasting_across_batches() -> None:
    rng = np.random.default_rng(503)
    p, q = rand_q(rng, (3, 1)), rand_q(rng, (5,))
    got = qt.multiply(p, q)
    assert got.shape == (3, 5, 4)
    for i in range(3):
        for j in range(5):
            assert_scaled(got[i, j], o_qmul(p[i, 0], q[j]), qnorm(p[i, 0]) * qnorm(q[j]), TOL64)
    u, v = unit_q(rng, (3, 1)), rng.normal(size=(5, 3))
    got = qt.rotate(u, v)
    assert got.shape == (3, 5, 3)
    assert_scaled(got, o_qrotate(u, v), np.linalg.norm(v, axis=-1)[:, None], 2 * TOL64)
    axis, angle = rng.normal(size=(3, 1, 3)), rng.uniform(0, 3, size=5)
    got = qt.from_axis_angle(axis, angle)
    assert got.shape == (3, 5, 4)
    assert_scaled(got, o_from_rotvec(axis / np.linalg.norm(axis, axis=-1, keepdims=True) * angle[:, None]), 1, TOL64)
    # the class broadcasts the same way
    assert (Quaternion(p) * Quaternion(q)).shape == (3, 5)
    assert_array_equal(np.asarray(Quaternion(p) * Quaternion(q)), qt.multiply(p, q))


def test_as_scipy_batches() -> None:
    u = unit_q(np.random.default_rng(504), (2, 3))
    assert qt.as_scipy(u[0, 0]).single
    assert len(qt.as_scipy(u[0])) == 3
    # scipy's Rotation holds N-dimensional batches (scipy >= 1.15)
    assert_allclose(qt.as_scipy(u).as_quat(scalar_first=True), u, rtol=0, atol=1e-15)


# ============================================================== 6. bad input


ALL_ERRORS = [DualQuatError, NonFiniteError, NotRotationError, NotUnitError, ShapeError, ZeroNormError]


@pytest.mark.parametrize("cls", ALL_ERRORS, ids=lambda c: c.__name__)
def test_error_classes_are_value_errors(cls: type) -> None:
    assert issubclass(cls, ValueError)
    assert issubclass(cls, DualQuatError)


def _expect(exc: type[Exception], message: str) -> tuple[type[Exception], str]:
    return exc, message


def _q(*rows: Any) -> np.ndarray:
    return np.array(rows, dtype=float)


def _scaled_eye(s: float) -> np.ndarray:
    return s * np.eye(3)


_reflection = np.diag([1.0, 1.0, -1.0])
_shear = np.array([[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
_bad_batch_R = np.stack([np.eye(3), -rotz(0.3)])

ERROR_CASES: dict[str, tuple[Callable[[], Any], type[Exception], str]] = {
    # --- shapes
    "multiply-p": (
        lambda: qt.multiply(np.ones(5), np.ones(4)),
        ShapeError,
        "Expected `p` to have shape (..., 4), got (5,).",
    ),
    "multiply-q": (
        lambda: qt.multiply(np.ones(4), np.ones((2, 3))),
        ShapeError,
        "Expected `q` to have shape (..., 4), got (2, 3).",
    ),
    "multiply-scalar": (
        lambda: qt.multiply(1.0, np.ones(4)),
        ShapeError,
        "Expected `p` to have shape (..., 4), got ().",
    ),
    "conjugate": (lambda: qt.conjugate(np.ones(5)), ShapeError, "Expected `q` to have shape (..., 4), got (5,)."),
    "squared_norm": (lambda: qt.squared_norm(np.ones(5)), ShapeError, "Expected `q` to have shape (..., 4), got (5,)."),
    "norm": (lambda: qt.norm(np.ones((4, 3))), ShapeError, "Expected `q` to have shape (..., 4), got (4, 3)."),
    "inverse": (lambda: qt.inverse(np.ones(5)), ShapeError, "Expected `q` to have shape (..., 4), got (5,)."),
    "normalize": (lambda: qt.normalize(np.ones(3)), ShapeError, "Expected `q` to have shape (..., 4), got (3,)."),
    "is_unit": (lambda: qt.is_unit(np.ones(5)), ShapeError, "Expected `q` to have shape (..., 4), got (5,)."),
    "canonical": (lambda: qt.canonical(np.ones(5)), ShapeError, "Expected `q` to have shape (..., 4), got (5,)."),
    "as_matrix": (lambda: qt.as_matrix(np.ones(5)), ShapeError, "Expected `q` to have shape (..., 4), got (5,)."),
    "as_rotvec": (lambda: qt.as_rotvec(np.ones(5)), ShapeError, "Expected `q` to have shape (..., 4), got (5,)."),
    "as_axis_angle": (
        lambda: qt.as_axis_angle(np.ones(5)),
        ShapeError,
        "Expected `q` to have shape (..., 4), got (5,).",
    ),
    "as_scipy": (lambda: qt.as_scipy(np.ones(5)), ShapeError, "Expected `q` to have shape (..., 4), got (5,)."),
    "rotate-q": (
        lambda: qt.rotate(np.ones(3), np.ones(3)),
        ShapeError,
        "Expected `q` to have shape (..., 4), got (3,).",
    ),
    "rotate-v": (
        lambda: qt.rotate(np.ones(4), np.ones(4)),
        ShapeError,
        "Expected `v` to have shape (..., 3), got (4,).",
    ),
    "pure": (lambda: qt.pure(np.ones(4)), ShapeError, "Expected `v` to have shape (..., 3), got (4,)."),
    "from_matrix-34": (
        lambda: qt.from_matrix(np.ones((3, 4))),
        ShapeError,
        "Expected `R` to have shape (..., 3, 3), got (3, 4).",
    ),
    "from_matrix-9": (
        lambda: qt.from_matrix(np.ones(9)),
        ShapeError,
        "Expected `R` to have shape (..., 3, 3), got (9,).",
    ),
    "from_rotvec": (
        lambda: qt.from_rotvec(np.ones(4)),
        ShapeError,
        "Expected `rotvec` to have shape (..., 3), got (4,).",
    ),
    "from_axis_angle": (
        lambda: qt.from_axis_angle(np.ones(4), 1.0),
        ShapeError,
        "Expected `axis` to have shape (..., 3), got (4,).",
    ),
    "Quaternion": (lambda: Quaternion([1.0, 2.0, 3.0]), ShapeError, "Expected `q` to have shape (..., 4), got (3,)."),
    # --- batches that do not broadcast
    "broadcast-multiply": (
        lambda: qt.multiply(np.ones((3, 4)), np.ones((5, 4))),
        ShapeError,
        "Expected `p` and `q` to have broadcastable batch shapes, got (3,) and (5,).",
    ),
    "broadcast-multiply-2d": (
        lambda: qt.multiply(np.ones((2, 3, 4)), np.ones((2, 4))),
        ShapeError,
        "Expected `p` and `q` to have broadcastable batch shapes, got (2, 3) and (2,).",
    ),
    "broadcast-rotate": (
        lambda: qt.rotate(np.ones((3, 4)), np.ones((5, 3))),
        ShapeError,
        "Expected `q` and `v` to have broadcastable batch shapes, got (3,) and (5,).",
    ),
    # --- NaN and inf: named argument, first bad index over the leading axes
    "nan-inverse": (
        lambda: qt.inverse(_q([1, 0, 0, 0], [0, 1, 0, 0], [np.nan, 0, 0, 0], [np.nan, 0, 0, 0])),
        NonFiniteError,
        "`q` contains NaN or inf at index (2,).",
    ),
    "inf-normalize-2d": (
        lambda: qt.normalize(np.where(np.arange(16).reshape(2, 2, 4) == 9, np.inf, 1.0)),
        NonFiniteError,
        "`q` contains NaN or inf at index (1, 0).",
    ),
    "nan-single": (lambda: qt.inverse([0.0, np.nan, 0.0, 0.0]), NonFiniteError, "`q` contains NaN or inf."),
    "zero-and-nan": (
        lambda: qt.normalize(_q([0, 0, 0, 0], [-np.inf, 0, 0, 0])),
        NonFiniteError,
        "`q` contains NaN or inf at index (1,).",
    ),
    "nan-as_matrix": (
        lambda: qt.as_matrix(_q([1, 0, 0, 0], [np.nan, 0, 0, 0])),
        NonFiniteError,
        "`q` contains NaN or inf at index (1,).",
    ),
    "nan-as_rotvec": (lambda: qt.as_rotvec([1.0, 0.0, np.nan, 0.0]), NonFiniteError, "`q` contains NaN or inf."),
    "inf-as_axis_angle": (
        lambda: qt.as_axis_angle(_q([1, 0, 0, 0], [1, 0, 0, 0], [0, 0, 0, np.inf])),
        NonFiniteError,
        "`q` contains NaN or inf at index (2,).",
    ),
    "nan-as_scipy": (lambda: qt.as_scipy([np.nan, 0.0, 0.0, 0.0]), NonFiniteError, "`q` contains NaN or inf."),
    "nan-from_matrix": (
        lambda: qt.from_matrix(np.stack([np.eye(3), np.where(np.eye(3) == 1, np.nan, 0.0)])),
        NonFiniteError,
        "`R` contains NaN or inf at index (1,).",
    ),
    "inf-from_matrix": (
        lambda: qt.from_matrix(np.where(np.eye(3) == 1, np.inf, 0.0)),
        NonFiniteError,
        "`R` contains NaN or inf.",
    ),
    "nan-from_rotvec": (
        lambda: qt.from_rotvec(_q([1, 0, 0], [0, 0, np.inf])),
        NonFiniteError,
        "`rotvec` contains NaN or inf at index (1,).",
    ),
    "nan-axis": (
        lambda: qt.from_axis_angle(_q([1, 0, 0], [np.nan, 0, 0]), 1.0),
        NonFiniteError,
        "`axis` contains NaN or inf at index (1,).",
    ),
    "nan-angle": (
        lambda: qt.from_axis_angle([1.0, 0.0, 0.0], [0.5, 1.0, np.nan]),
        NonFiniteError,
        "`angle` contains NaN or inf at index (2,).",
    ),
    # --- not a rotation
    "reflection": (
        lambda: qt.from_matrix(_reflection),
        NotRotationError,
        "`R` is not a rotation matrix: constraint error 2 exceeds the tolerance 1e-06.",
    ),
    "reflection-batch": (
        lambda: qt.from_matrix(_bad_batch_R),
        NotRotationError,
        "`R` is not a rotation matrix at index (1,): constraint error 2 exceeds the tolerance 1e-06.",
    ),
    "scaled": (
        lambda: qt.from_matrix(_scaled_eye(1.01)),
        NotRotationError,
        "`R` is not a rotation matrix: constraint error 0.0303 exceeds the tolerance 1e-06.",
    ),
    "sheared": (
        lambda: qt.from_matrix(_shear),
        NotRotationError,
        "`R` is not a rotation matrix: constraint error 0.1 exceeds the tolerance 1e-06.",
    ),
    "zero-matrix": (
        lambda: qt.from_matrix(np.zeros((2, 3, 3))),
        NotRotationError,
        "`R` is not a rotation matrix at index (0,): constraint error 1 exceeds the tolerance 1e-06.",
    ),
    "custom-tol": (
        lambda: qt.from_matrix(rotz(0.3) * (1 + 1e-8), tol=1e-9),
        NotRotationError,
        "`R` is not a rotation matrix: constraint error 3e-08 exceeds the tolerance 1e-09.",
    ),
    # --- zero quaternions: no silent identity
    "zero-inverse": (lambda: qt.inverse(np.zeros(4)), ZeroNormError, "`q` has zero norm."),
    "zero-inverse-batch": (
        lambda: qt.inverse(_q([1, 0, 0, 0], [0, 0, 0, 0])),
        ZeroNormError,
        "`q` has zero norm at index (1,).",
    ),
    "zero-normalize": (lambda: qt.normalize(np.zeros((2, 2, 4))), ZeroNormError, "`q` has zero norm at index (0, 0)."),
    "zero-Quaternion-inverse": (lambda: Quaternion([0, 0, 0, 0]).inverse(), ZeroNormError, "`q` has zero norm."),
    "zero-Quaternion-normalized": (lambda: Quaternion([0, 0, 0, 0]).normalized(), ZeroNormError, "`q` has zero norm."),
    "zero-axis": (lambda: qt.from_axis_angle([0.0, 0.0, 0.0], 1.0), ZeroNormError, "`axis` has zero length."),
    "zero-axis-batch": (
        lambda: qt.from_axis_angle(_q([1, 0, 0], [0, 0, 0]), 1.0),
        ZeroNormError,
        "`axis` has zero length at index (1,).",
    ),
    # --- not unit
    "as_matrix-nonunit": (
        lambda: qt.as_matrix([1.0, 1.0, 0.0, 0.0]),
        NotUnitError,
        "`q` is not a unit quaternion: constraint error 1 exceeds the tolerance 1e-06.",
    ),
    "as_matrix-nonunit-batch": (
        lambda: qt.as_matrix(_q([1, 0, 0, 0], [0, 0.6, 0.8, 0], [0.5, 0.5, 0.5, 0])),
        NotUnitError,
        "`q` is not a unit quaternion at index (2,): constraint error 0.25 exceeds the tolerance 1e-06.",
    ),
    "as_rotvec-nonunit": (
        lambda: qt.as_rotvec([2.0, 0.0, 0.0, 0.0]),
        NotUnitError,
        "`q` is not a unit quaternion: constraint error 3 exceeds the tolerance 1e-06.",
    ),
    "as_axis_angle-nonunit": (
        lambda: qt.as_axis_angle(np.zeros((1, 2, 4))),
        NotUnitError,
        "`q` is not a unit quaternion at index (0, 0): constraint error 1 exceeds the tolerance 1e-06.",
    ),
    "as_scipy-nonunit": (
        lambda: qt.as_scipy(_q([1, 0, 0, 0], [1, 0, 0, 1])),
        NotUnitError,
        "`q` is not a unit quaternion at index (1,): constraint error 1 exceeds the tolerance 1e-06.",
    ),
    "as_matrix-tol": (
        lambda: qt.as_matrix([1 + 1e-7, 0.0, 0.0, 0.0], tol=1e-9),
        NotUnitError,
        "`q` is not a unit quaternion: constraint error 2e-07 exceeds the tolerance 1e-09.",
    ),
    "Quaternion-as_matrix": (
        lambda: Quaternion([1, 2, 3, 4]).as_matrix(),
        NotUnitError,
        "`q` is not a unit quaternion: constraint error 29 exceeds the tolerance 1e-06.",
    ),
    # --- not real numbers
    "complex-conjugate": (
        lambda: qt.conjugate(np.array([1, 0, 0, 0], dtype=complex)),
        DualQuatError,
        "Expected `q` to be an array of real numbers, got dtype complex128.",
    ),
    "complex-multiply": (
        lambda: qt.multiply([1, 2, 3, 4j], [1, 0, 0, 0]),
        DualQuatError,
        "Expected `p` to be an array of real numbers, got dtype complex128.",
    ),
    "complex-inverse": (
        lambda: qt.inverse(np.array([1, 0, 0, 0], dtype=np.complex64)),
        DualQuatError,
        "Expected `q` to be an array of real numbers, got dtype complex64.",
    ),
    "complex-from_matrix": (
        lambda: qt.from_matrix(np.eye(3) * 1j),
        DualQuatError,
        "Expected `R` to be an array of real numbers, got dtype complex128.",
    ),
    "complex-from_rotvec": (
        lambda: qt.from_rotvec([1j, 0, 0]),
        DualQuatError,
        "Expected `rotvec` to be an array of real numbers, got dtype complex128.",
    ),
    "complex-rotate-v": (
        lambda: qt.rotate([1, 0, 0, 0], [1j, 0, 0]),
        DualQuatError,
        "Expected `v` to be an array of real numbers, got dtype complex128.",
    ),
    "complex-Quaternion": (
        lambda: Quaternion([1, 2, 3, 4j]),
        DualQuatError,
        "Expected `q` to be an array of real numbers, got dtype complex128.",
    ),
    "object": (
        lambda: qt.conjugate(np.array([1, 0, 0, 0], dtype=object)),
        DualQuatError,
        "Expected `q` to be an array of real numbers, got dtype object.",
    ),
    "string": (
        lambda: qt.conjugate("abcd"),
        DualQuatError,
        "Expected `q` to be an array of real numbers, got dtype <U4.",
    ),
}


@pytest.mark.parametrize("case", list(ERROR_CASES))
def test_error_wording(case: str) -> None:
    func, exc, message = ERROR_CASES[case]
    with pytest.raises(exc, match="^" + re.escape(message) + "$") as info:
        func()
    assert isinstance(info.value, ValueError)


def test_nan_is_reported_before_norms_and_units() -> None:
    # NaN together with a zero or non-unit element: the NaN is what is reported
    q = _q([0, 0, 0, 0], [2, 0, 0, 0], [np.nan, np.nan, np.nan, np.nan])
    for func in (qt.inverse, qt.normalize, qt.as_matrix, qt.as_rotvec, qt.as_axis_angle, qt.as_scipy):
        with pytest.raises(NonFiniteError, match=re.escape("at index (2,).")):
            func(q)
    R = np.stack([2 * np.eye(3), np.full((3, 3), np.nan)])
    with pytest.raises(NonFiniteError, match=re.escape("`R` contains NaN or inf at index (1,).")):
        qt.from_matrix(R)


def test_algebra_propagates_nan_without_raising() -> None:
    # products and conjugates never renormalize or check (DESIGN: algebra kernels)
    q = _q([np.nan, 0, 0, 0], [1, 0, 0, 0])
    assert np.isnan(qt.multiply(q, q)[0]).any() and not np.isnan(qt.multiply(q, q)[1]).any()
    assert np.isnan(qt.conjugate(q)[0, 0])
    assert_array_equal(qt.is_unit(q), [False, True])


def test_from_axis_angle_non_broadcastable_wording() -> None:
    with pytest.raises(
        ShapeError,
        match=re.escape("Expected `axis` and `angle` to have broadcastable batch shapes, got (2,) and (3,)."),
    ):
        qt.from_axis_angle(np.ones((2, 3)), np.ones(3))


def test_quaternion_operator_non_broadcastable_wording() -> None:
    a, b = Quaternion(np.ones((3, 4))), Quaternion(np.ones((5, 4)))
    with pytest.raises(ShapeError, match=re.escape("to have broadcastable batch shapes")):
        _ = a * b


def test_quaternion_operator_non_broadcastable_is_value_error() -> None:
    a, b = Quaternion(np.ones((3, 4))), Quaternion(np.ones((5, 4)))
    for op in (lambda: a * b, lambda: a + b, lambda: a - b, lambda: a * np.ones(5)):
        with pytest.raises(ValueError):
            op()


@pytest.mark.parametrize(
    "case",
    [
        "normalize-large",
        "normalize-small",
        "inverse-large",
        "inverse-small",
        "axis-large",
        "axis-small",
        "norm-large",
        "norm-small",
    ],
)
def test_extreme_but_finite_magnitudes(case: str) -> None:
    if case == "normalize-large":
        assert_array_equal(qt.normalize([3e200, 0.0, 4e200, 0.0]), [0.6, 0.0, 0.8, 0.0])
    elif case == "normalize-small":
        assert_array_equal(qt.normalize([3e-200, 0.0, 4e-200, 0.0]), [0.6, 0.0, 0.8, 0.0])
    elif case == "inverse-large":
        assert_allclose(qt.inverse([1e160, 0.0, 0.0, 0.0]), [1e-160, 0.0, 0.0, 0.0], rtol=EPS)
    elif case == "inverse-small":
        assert_allclose(qt.inverse([1e-170, 0.0, 0.0, 0.0]), [1e170, 0.0, 0.0, 0.0], rtol=EPS)
    elif case == "norm-large":
        assert_allclose(qt.norm([3e200, 0.0, 4e200, 0.0]), 5e200, rtol=EPS)
    elif case == "norm-small":
        assert_allclose(qt.norm([3e-200, 0.0, 4e-200, 0.0]), 5e-200, rtol=EPS)
    elif case == "axis-large":
        assert_allclose(qt.from_axis_angle([1e200, 0.0, 0.0], 1.0), [np.cos(0.5), np.sin(0.5), 0, 0], rtol=EPS)
    else:
        assert_allclose(qt.from_axis_angle([1e-200, 0.0, 0.0], 1.0), [np.cos(0.5), np.sin(0.5), 0, 0], rtol=EPS)


# ============================================================== 7. the Quaternion class


class TestQuaternionClass:
    def test_construction(self) -> None:
        q = Quaternion([1, 2, 3, 4])
        assert q.shape == () and q.ndim == 0 and q.dtype == np.float64
        assert_array_equal(np.asarray(q), [1.0, 2.0, 3.0, 4.0])
        assert_array_equal(q.w, 1.0)
        assert_array_equal(q.vector, [2.0, 3.0, 4.0])
        b = Quaternion(np.arange(24, dtype=np.float32).reshape(2, 3, 4))
        assert b.shape == (2, 3) and b.ndim == 2 and b.dtype == np.float32
        assert b.w.shape == (2, 3) and b.vector.shape == (2, 3, 3)
        assert Quaternion(np.array([1, 0, 0, 0], dtype=np.int16)).dtype == np.float64
        assert Quaternion((1, 0, 0, 0)).shape == ()
        assert_array_equal(np.asarray(Quaternion(q)), np.asarray(q))

    def test_immutability(self) -> None:
        q = Quaternion(np.arange(8.0).reshape(2, 4))
        with pytest.raises(AttributeError, match="immutable"):
            q.w = 5  # type: ignore[misc]
        with pytest.raises(AttributeError, match="immutable"):
            q._data = np.zeros((2, 4))  # type: ignore[misc]
        with pytest.raises(AttributeError, match="immutable"):
            q.anything = 1  # type: ignore[attr-defined]
        with pytest.raises(AttributeError, match="immutable"):
            del q._data
        arr = np.asarray(q)
        assert not arr.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            arr[0, 0] = 1.0
        with pytest.raises(ValueError, match="read-only"):
            q.w[0] = 1.0
        with pytest.raises(ValueError, match="read-only"):
            q.vector[...] = 0.0
        # a copy is requested explicitly: writeable, and independent
        c = np.array(q)
        c[0, 0] = 99.0
        assert np.asarray(q)[0, 0] == 0.0
        assert np.asarray(q, dtype=np.float32).dtype == np.float32

    def test_constructor_copies_its_argument(self) -> None:
        a = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
        q = Quaternion(a)
        a[0, 0] = 7.0
        assert_array_equal(np.asarray(q)[0], [1.0, 0.0, 0.0, 0.0])
        base = np.zeros((4, 4))
        view = base[:, 0]  # a view, read-only or not
        q = Quaternion(view)
        base[:, 0] = 5.0
        assert_array_equal(np.asarray(q), [0.0, 0.0, 0.0, 0.0])
        lst = [1.0, 2.0, 3.0, 4.0]
        q = Quaternion(lst)
        lst[0] = 9.0
        assert np.asarray(q)[0] == 1.0
        ro = np.zeros((2, 4))
        roview = ro[:]
        roview.flags.writeable = False
        q = Quaternion(roview)
        ro[0, 0] = 3.0
        assert np.asarray(q)[0, 0] == 0.0

    def test_constructor_copies_read_only_owner(self) -> None:
        a = np.array([1.0, 0.0, 0.0, 0.0])
        a.flags.writeable = False
        q = Quaternion(a)
        a.flags.writeable = True
        a[0] = 5.0
        assert np.asarray(q)[0] == 1.0

    def test_asarray_cannot_be_made_writeable(self) -> None:
        q = Quaternion([1.0, 0.0, 0.0, 0.0])
        arr = np.asarray(q)
        with pytest.raises(ValueError):
            arr.flags.writeable = True
        assert np.asarray(q)[0] == 1.0

    def test_indexing(self) -> None:
        data = np.arange(24.0).reshape(2, 3, 4)
        q = Quaternion(data)
        assert isinstance(q[0], Quaternion)
        assert q[0].shape == (3,)
        assert_array_equal(np.asarray(q[0]), data[0])
        assert q[1, 2].shape == ()
        assert_array_equal(np.asarray(q[1, 2]), data[1, 2])
        assert_array_equal(np.asarray(q[-1, -1]), data[-1, -1])
        assert q[1:3].shape == (1, 3)
        assert_array_equal(np.asarray(q[:, 1:3]), data[:, 1:3])
        assert q[..., 0].shape == (2,)
        assert_array_equal(np.asarray(q[..., 0]), data[:, 0])
        assert_array_equal(np.asarray(q[0, ...]), data[0])
        mask = np.array([False, True])
        assert_array_equal(np.asarray(q[mask]), data[mask])
        full = q.w > 5
        assert q[full].shape == (int(full.sum()),)
        assert_array_equal(np.asarray(q[full]), data[full])
        assert q[None].shape == (1, 2, 3)
        assert_array_equal(np.asarray(q[[1, 0, 1]]), data[[1, 0, 1]])
        assert not np.asarray(q[0]).flags.writeable
        with pytest.raises(IndexError):
            q[0, 0, 0]  # too many indices: must not reach into the components
        with pytest.raises(IndexError):
            Quaternion(data[0])[0, 0]
        with pytest.raises(IndexError):
            q[2]
        with pytest.raises(IndexError, match="a single Quaternion cannot be indexed"):
            Quaternion([1, 0, 0, 0])[0]

    def test_len_and_iteration(self) -> None:
        data = np.arange(24.0).reshape(2, 3, 4)
        q = Quaternion(data)
        assert len(q) == 2 and len(q[0]) == 3
        assert len(Quaternion(np.zeros((0, 4)))) == 0
        with pytest.raises(TypeError, match=re.escape("len() of a single Quaternion")):
            len(Quaternion([1, 0, 0, 0]))
        items = list(q[1])
        assert len(items) == 3 and all(isinstance(x, Quaternion) and x.shape == () for x in items)
        for x, row in zip(items, data[1], strict=True):
            assert_array_equal(np.asarray(x), row)
        assert [x.shape for x in q] == [(3,), (3,)]
        with pytest.raises(TypeError):
            iter(Quaternion([1, 0, 0, 0])).__next__()

    def test_operators(self) -> None:
        rng = np.random.default_rng(701)
        a, b = rand_q(rng, (3,)), rand_q(rng, (3,))
        p, q = Quaternion(a), Quaternion(b)
        results = {
            "p + q": (p + q, a + b),
            "p - q": (p - q, a - b),
            "-p": (-p, -a),
            "+p": (+p, a),
            "2 * p": (2 * p, 2 * a),
            "p * 2.5": (p * 2.5, 2.5 * a),
            "np.float32(2) * p": (np.float32(2) * p, 2 * a),
            "p / 4": (p / 4, a / 4),
            "p * [1, 2, 3]": (p * np.array([1, 2, 3]), a * np.array([1.0, 2, 3])[:, None]),
            "[1, 2, 3] * p": (np.array([1, 2, 3]) * p, a * np.array([1.0, 2, 3])[:, None]),
            "p / [1, 2, 4]": (p / np.array([1.0, 2.0, 4.0]), a / np.array([1.0, 2, 4])[:, None]),
            "p * True": (p * True, a),
        }
        for name, (got, want) in results.items():
            assert isinstance(got, Quaternion), name
            assert_array_equal(np.asarray(got), want, err_msg=name)
        # a single quaternion times an array of scalars is a batch
        one = Quaternion([1.0, 2.0, 3.0, 4.0])
        s = one * np.array([[1.0], [2.0]])
        assert s.shape == (2, 1)
        assert_array_equal(np.asarray(s), [[[1.0, 2, 3, 4]], [[2.0, 4, 6, 8]]])
        # a (2, 3) batch scaled by (3,) scalars broadcasts over the batch axes
        big = Quaternion(np.ones((2, 3, 4)))
        assert_array_equal(np.asarray(big * np.array([1.0, 2.0, 3.0]))[1, :, 0], [1.0, 2.0, 3.0])
        # the Hamilton product
        prod = p * q
        assert isinstance(prod, Quaternion)
        assert_scaled(np.asarray(prod), o_qmul(a, b), (qnorm(a) * qnorm(b))[:, None], TOL64)
        assert_array_equal(np.asarray(prod), qt.multiply(a, b))
        assert (Quaternion([1, 0, 0, 0]) * p).shape == (3,)
        f = Quaternion(np.ones(4, dtype=np.float32))
        assert (-f).dtype == np.float32 and (f * f).dtype == np.float32 and (f + f).dtype == np.float32
        assert (f * np.float32(2)).dtype == np.float32

    def test_float32_scaled_by_python_scalar_stays_float32(self) -> None:
        f = Quaternion(np.ones(4, dtype=np.float32))
        assert (2.0 * f).dtype == np.float32
        assert (f * 2).dtype == np.float32
        assert (f / 2).dtype == np.float32

    def test_unsupported_operands(self) -> None:
        p = Quaternion([1, 2, 3, 4])
        for op in (
            lambda: p + 1,
            lambda: 1 + p,
            lambda: p - 1.0,
            lambda: 1 / p,
            lambda: p / p,
            lambda: p * "x",
            lambda: p * 1j,
            lambda: p + np.ones(4),
        ):
            with pytest.raises(TypeError):
                op()

    def test_methods_match_functions(self) -> None:
        rng = np.random.default_rng(702)
        a = rand_q(rng, (4,))
        u = unit_q(rng, (4,))
        v = rng.normal(size=(4, 3))
        p, q = Quaternion(a), Quaternion(u)
        pairs = {
            "conj": (p.conj(), qt.conjugate(a)),
            "squared_norm": (p.squared_norm(), qt.squared_norm(a)),
            "norm": (p.norm(), qt.norm(a)),
            "inverse": (p.inverse(), qt.inverse(a)),
            "normalized": (p.normalized(), qt.normalize(a)),
            "is_unit": (q.is_unit(), qt.is_unit(u)),
            "canonical": (p.canonical(), qt.canonical(a)),
            "rotate": (q.rotate(v), qt.rotate(u, v)),
            "as_matrix": (q.as_matrix(), qt.as_matrix(u)),
            "as_rotvec": (q.as_rotvec(), qt.as_rotvec(u)),
            "as_axis_angle[0]": (q.as_axis_angle()[0], qt.as_axis_angle(u)[0]),
            "as_axis_angle[1]": (q.as_axis_angle()[1], qt.as_axis_angle(u)[1]),
            "as_scipy": (q.as_scipy().as_quat(), qt.as_scipy(u).as_quat()),
        }
        for name, (got, want) in pairs.items():
            assert_array_equal(np.asarray(got), want, err_msg=name)
        for name in ("conj", "inverse", "normalized", "canonical"):
            assert isinstance(pairs[name][0], Quaternion)
        assert np.all(p.inverse().is_unit() == qt.is_unit(qt.inverse(a)))
        assert_array_equal(q.is_unit(tol=0.0), qt.is_unit(u, tol=0.0))
        with pytest.raises(NotUnitError):
            p.as_rotvec()
        with pytest.raises(NotUnitError):
            p.as_axis_angle()
        with pytest.raises(NotUnitError):
            p.as_scipy()
        q2 = Quaternion(u * (1 + 2e-7))
        q2.as_matrix()
        with pytest.raises(NotUnitError, match=re.escape("exceeds the tolerance 1e-08.")):
            q2.as_matrix(tol=1e-8)

    def test_constructors_match_functions(self) -> None:
        rng = np.random.default_rng(703)
        R = rot_mats(rng, (3,))
        v = rng.normal(size=(3, 3))
        rot = Rotation.from_rotvec(v)
        pairs = {
            "identity": (Quaternion.identity((2,)), qt.identity((2,))),
            "from_matrix": (Quaternion.from_matrix(R), qt.from_matrix(R)),
            "from_rotvec": (Quaternion.from_rotvec(v), qt.from_rotvec(v)),
            "from_axis_angle": (Quaternion.from_axis_angle(v, [0.1, 0.2, 0.3]), qt.from_axis_angle(v, [0.1, 0.2, 0.3])),
            "from_scipy": (Quaternion.from_scipy(rot), qt.from_scipy(rot)),
            "pure": (Quaternion.pure(v), qt.pure(v)),
        }
        for name, (got, want) in pairs.items():
            assert isinstance(got, Quaternion), name
            assert not np.asarray(got).flags.writeable, name
            assert_array_equal(np.asarray(got), want, err_msg=name)
        assert Quaternion.identity().shape == ()
        with pytest.raises(NotRotationError):
            Quaternion.from_matrix(-np.eye(3))
        with pytest.raises(NotRotationError, match=re.escape("exceeds the tolerance 1e-12.")):
            Quaternion.from_matrix(np.eye(3) * (1 + 1e-9), tol=1e-12)
        Quaternion.from_matrix(np.eye(3) * (1 + 1e-9))

    def test_str(self) -> None:
        assert str(Quaternion([1, 2, 3, 4])) == "(1 + 2i + 3j + 4k)"
        assert str(Quaternion([1.5, -2, 0, 4.25])) == "(1.5 + -2i + 0j + 4.25k)"
        batch = Quaternion([[1, 2, 3, 4], [5, 6, 7, -8.5]])
        assert str(batch) == "(1 + 2i + 3j + 4k)\n(5 + 6i + 7j + -8.5k)"
        assert str(Quaternion(np.arange(24.0).reshape(2, 3, 4))).count("\n") == 5
        assert str(Quaternion(np.arange(24.0).reshape(2, 3, 4))).splitlines()[4] == "(16 + 17i + 18j + 19k)"
        assert str(Quaternion(np.zeros((0, 4)))) == ""
        assert str(Quaternion([0.98334744, 0.0342708, -0.10602051, 0.14357218])) == (
            "(0.98335 + 0.034271i + -0.10602j + 0.14357k)"
        )

    def test_repr(self) -> None:
        q = Quaternion([1, 2, 3, 4])
        text = repr(q)
        assert text.startswith("Quaternion(") and text.endswith(")")
        back = eval(text, {"Quaternion": Quaternion, "array": np.array})
        assert_array_equal(np.asarray(back), np.asarray(q))
        batch = Quaternion(np.arange(8.0).reshape(2, 4) / 3)
        back = eval(repr(batch), {"Quaternion": Quaternion})
        assert back.shape == (2,)
        assert_allclose(np.asarray(back), np.asarray(batch), rtol=1e-7)  # repr prints 8 digits

    def test_pickle_and_copy(self) -> None:
        for q in (
            Quaternion([1, 2, 3, 4]),
            Quaternion(np.arange(24.0).reshape(2, 3, 4) / 7),
            Quaternion(np.ones((3, 4), dtype=np.float32)),
        ):
            for back in (pickle.loads(pickle.dumps(q)), copy.copy(q), copy.deepcopy(q)):
                assert type(back) is Quaternion
                assert back.shape == q.shape and back.dtype == q.dtype
                assert_array_equal(np.asarray(back), np.asarray(q))
                assert not np.asarray(back).flags.writeable
                with pytest.raises(AttributeError):
                    back.x = 1  # type: ignore[attr-defined]

    def test_array_protocol(self) -> None:
        q = Quaternion(np.arange(8.0).reshape(2, 4))
        assert_array_equal(qt.multiply(q, q), qt.multiply(np.arange(8.0).reshape(2, 4), np.arange(8.0).reshape(2, 4)))
        assert_array_equal(qt.conjugate(q), o_qconj(np.arange(8.0).reshape(2, 4)))
        assert_array_equal(qt.rotate(Quaternion([1, 0, 0, 0]), [1.0, 2.0, 3.0]), [1.0, 2.0, 3.0])
        assert_array_equal(np.asarray(q, dtype=np.float32), np.arange(8.0, dtype=np.float32).reshape(2, 4))
        assert np.array(q, copy=True).flags.writeable
