"""Tests of dualquat.dual_quaternion: the (..., 8) array functions, the C kernels and DualQuaternion.

Layers, as in DESIGN.md:
1. oracles written here from the seed (the 8 x 8 table of units, the dual scalar / dual
   vector formula, short NumPy versions of every compiled kernel), compared with
   ``dualquat._core`` on random batches, float64 and float32, with non-contiguous
   inputs and ``out=``;
2. the seed's worked numbers, to the digits it prints;
3. group axioms and rigid-transform laws, in metres and in millimetres;
4. a round trip for every ``from_*`` / ``as_*`` pair;
5. curated edge cases; 6. broadcasting; 7. error wording; 8. the class.

Tolerances are ``k * eps * scale`` where ``scale`` bounds the size of the terms that were
rounded (for a product, the sum of |a_r b_c| over the table), so translations of 1000 mm
get tolerances 1000 times those of 1 m.
"""

from __future__ import annotations

import contextlib
import pickle
import re
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from numpy.testing import assert_array_equal
from scipy.spatial.transform import Rotation

from dualquat import DualNumber, DualQuaternion, Quaternion, _core
from dualquat import dual_number as dn
from dualquat import dual_quaternion as dqm
from dualquat import quaternion as qm
from dualquat.errors import (
    DualQuatError,
    NonFiniteError,
    NotRotationError,
    NotUnitError,
    ShapeError,
    ZeroNormError,
)

EPS64 = float(np.finfo(np.float64).eps)
EPS32 = float(np.finfo(np.float32).eps)
SCALES = [pytest.param(1.0, id="metres"), pytest.param(1000.0, id="millimetres")]
DTYPES = [pytest.param(np.float64, id="float64"), pytest.param(np.float32, id="float32")]


# ============================================================================ helpers
def eps_of(dtype: Any) -> float:
    return float(np.finfo(dtype).eps)


def assert_close(actual: Any, expected: Any, scale: Any = 1.0, k: float = 16, dtype: Any = np.float64) -> None:
    """``|actual - expected| <= k * eps(dtype) * scale`` elementwise (scale broadcasts)."""
    a = np.asarray(actual, dtype=np.float64)
    e = np.asarray(expected, dtype=np.float64)
    assert a.shape == e.shape, (a.shape, e.shape)
    atol = np.broadcast_to(k * eps_of(dtype) * np.asarray(scale, dtype=np.float64), a.shape)
    err = np.abs(a - e)
    ok = err <= atol
    assert ok.all(), f"max error {err.max():.3g}, worst ratio {np.max(err / np.maximum(atol, 1e-300)):.3g} of tol"


def assert_close_up_to_sign(actual: Any, expected: Any, scale: Any = 1.0, k: float = 16) -> None:
    """Compare dual quaternions up to the global sign (q and -q are the same transform)."""
    a = np.asarray(actual, dtype=np.float64)
    e = np.asarray(expected, dtype=np.float64)
    sign = np.where(np.einsum("...i,...i->...", a[..., :4], e[..., :4]) < 0, -1.0, 1.0)[..., None]
    assert_close(a * sign, e, scale, k)


@contextlib.contextmanager
def raises_exactly(cls: type[Exception], message: str) -> Iterator[Any]:
    """``pytest.raises`` for exactly `cls` (not a subclass) with exactly `message`; all are ValueError."""
    with pytest.raises(cls, match=f"^{re.escape(message)}$") as info:
        yield info
    assert type(info.value) is cls
    assert isinstance(info.value, ValueError)
    assert isinstance(info.value, DualQuatError)


def rotx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def roty(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def rotz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def rot_axis_angle(axis: Any, angle: float) -> np.ndarray:
    """Rodrigues: ``I + sin(θ) K + (1 - cos θ) K²`` for a unit axis."""
    e = np.asarray(axis, dtype=np.float64)
    e = e / np.linalg.norm(e)
    K = np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K)


def homogeneous(R: Any, t: Any) -> np.ndarray:
    R = np.asarray(R, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)
    batch = np.broadcast_shapes(R.shape[:-2], t.shape[:-1])
    T = np.zeros((*batch, 4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def random_quaternions(rng: np.random.Generator, shape: tuple[int, ...] = ()) -> np.ndarray:
    """Unit quaternions from normalized Gaussians (uniform on SO(3), both signs of w)."""
    q = rng.standard_normal((*shape, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def random_translations(rng: np.random.Generator, shape: tuple[int, ...], scale: float) -> np.ndarray:
    return rng.uniform(-scale, scale, (*shape, 3))


def random_unit_dq(rng: np.random.Generator, shape: tuple[int, ...] = (), scale: float = 1.0) -> np.ndarray:
    return np_dq_from_qt(random_quaternions(rng, shape), random_translations(rng, shape, scale))


def random_transforms(rng: np.random.Generator, n: int, scale: float) -> np.ndarray:
    """(n, 4, 4) rigid transforms with scipy's uniform random rotations."""
    return homogeneous(Rotation.random(n, rng=rng).as_matrix(), random_translations(rng, (n,), scale))


def random_dq_any(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Arbitrary (non-unit) dual quaternions with components of mixed magnitudes 1e-3 .. 1e3."""
    mags = 10.0 ** rng.uniform(-3, 3, (*shape, 1))
    return rng.standard_normal((*shape, 8)) * mags


def random_dq_invertible(rng: np.random.Generator, shape: tuple[int, ...], scale: float = 1.0) -> np.ndarray:
    """Non-unit dual quaternions with |q| in [0.5, 2] (well conditioned) and q' of size `scale`."""
    r = random_quaternions(rng, shape) * rng.uniform(0.5, 2.0, (*shape, 1))
    d = rng.standard_normal((*shape, 4)) * scale
    return np.concatenate([r, d], axis=-1)


def dq_scale(size: Any) -> np.ndarray:
    """Rounding scale per component of ``q + ε q'`` for translations of size `size` ((..., 1) or a number).

    The real part is a unit quaternion (scale 1); the dual part is of the size of t.
    """
    s = 1 + np.asarray(size, dtype=np.float64)
    s = s if s.ndim else s[None]
    return np.concatenate([np.ones_like(s).repeat(4, axis=-1), s.repeat(4, axis=-1)], axis=-1)


def mat_scale(size: Any) -> np.ndarray:
    """Rounding scale per entry of ``[R t; 0 1]``: 1 for R and the bottom row, 1 + size for t."""
    s = 1 + np.asarray(size, dtype=np.float64)
    s = s if s.ndim else s[None]
    out = np.ones((*s.shape[:-1], 4, 4))
    out[..., :3, 3] = s
    return out


def as64(*arrays: Any) -> list[np.ndarray]:
    return [np.asarray(a, dtype=np.float64) for a in arrays]


# ============================================================================ oracles
UNITS = ("1", "i", "j", "k", "ε", "εi", "εj", "εk")

# The seed's "Multiplication table for dual quaternion units", row x column, typed in.
SEED_TABLE = """
1  | 1   i    j    k    ε    εi   εj   εk
i  | i   -1   k    -j   εi   -ε   εk   -εj
j  | j   -k   -1   i    εj   -εk  -ε   εi
k  | k   j    -i   -1   εk   εj   -εi  -ε
ε  | ε   εi   εj   εk   0    0    0    0
εi | εi  -ε   εk   -εj  0    0    0    0
εj | εj  -εk  -ε   εi   0    0    0    0
εk | εk  εj   -εi  -ε   0    0    0    0
"""


def _parse_table(text: str) -> np.ndarray:
    """M[r, c, u] = sign of unit u in (unit r) * (unit c)."""
    M = np.zeros((8, 8, 8))
    rows = [line for line in text.strip().splitlines() if line.strip()]
    assert len(rows) == 8
    for r, line in enumerate(rows):
        label, entries = line.split("|")
        assert label.strip() == UNITS[r]
        tokens = entries.split()
        assert len(tokens) == 8
        for c, token in enumerate(tokens):
            if token == "0":
                continue
            sign = -1.0 if token.startswith("-") else 1.0
            M[r, c, UNITS.index(token.lstrip("-"))] = sign
    return M


TABLE = _parse_table(SEED_TABLE)


def table_product(a: Any, b: Any) -> np.ndarray:
    """Product expanded bilinearly over the seed's table of units."""
    a, b = as64(a, b)
    return np.einsum("...r,...c,rcu->...u", a, b, TABLE)


def product_scale(a: Any, b: Any) -> np.ndarray:
    """Sum of |a_r b_c| over the table entries feeding each component: the rounding scale."""
    a, b = as64(a, b)
    return np.einsum("...r,...c,rcu->...u", np.abs(a), np.abs(b), np.abs(TABLE))


def formula_product(a: Any, b: Any) -> np.ndarray:
    """``(s1 s2 - v1.v2, s1 v2 + s2 v1 + v1 x v2)`` with dual scalars s and dual vectors v."""
    s1, v1 = dqm.scalar_part(a), dqm.vector_part(a)
    s2, v2 = dqm.scalar_part(b), dqm.vector_part(b)
    scalar = dn.subtract(dn.multiply(s1, s2), dn.vector_dot(v1, v2))
    vector = dn.vector_scale(s1, v2) + dn.vector_scale(s2, v1) + dn.vector_cross(v1, v2)
    return dqm.from_scalar_vector(scalar, vector)


def np_qmul(p: Any, q: Any) -> np.ndarray:
    """Seed: ``(p0 q0 - p.q, p0 q + q0 p + p x q)``."""
    p, q = as64(p, q)
    p0, pv, q0, qv = p[..., :1], p[..., 1:], q[..., :1], q[..., 1:]
    w = p0 * q0 - np.sum(pv * qv, axis=-1, keepdims=True)
    v = p0 * qv + q0 * pv + np.cross(pv, qv)
    return np.concatenate([np.broadcast_to(w, (*v.shape[:-1], 1)), v], axis=-1)


def np_qconj(q: Any) -> np.ndarray:
    return np.asarray(q, dtype=np.float64) * np.array([1.0, -1, -1, -1])


def np_dqconj(dq: Any) -> np.ndarray:
    return np.asarray(dq, dtype=np.float64) * np.array([1.0, -1, -1, -1, 1, -1, -1, -1])


def np_R(q: Any) -> np.ndarray:
    """The seed's R(q), entry by entry."""
    q0, q1, q2, q3 = np.moveaxis(np.asarray(q, dtype=np.float64), -1, 0)
    rows = [
        [q0**2 + q1**2 - q2**2 - q3**2, 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
        [2 * (q1 * q2 + q0 * q3), q0**2 + q2**2 - q1**2 - q3**2, 2 * (q2 * q3 - q0 * q1)],
        [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), q0**2 + q3**2 - q1**2 - q2**2],
    ]
    return np.stack([np.stack(row, axis=-1) for row in rows], axis=-2)


def np_dqtrans(dq: Any) -> np.ndarray:
    """``t = 2 vec(q' q*)``."""
    dq = np.asarray(dq, dtype=np.float64)
    return 2 * np_qmul(dq[..., 4:], np_qconj(dq[..., :4]))[..., 1:]


def np_dqtomat(dq: Any) -> np.ndarray:
    dq = np.asarray(dq, dtype=np.float64)
    return homogeneous(np_R(dq[..., :4]), np_dqtrans(dq))


def np_dq_from_qt(q: Any, t: Any) -> np.ndarray:
    """The seed's closed form ``[q, 1/2 (-qv.t, q0 t + t x qv)]``."""
    q, t = as64(q, t)
    batch = np.broadcast_shapes(q.shape[:-1], t.shape[:-1])
    q, t = np.broadcast_to(q, (*batch, 4)), np.broadcast_to(t, (*batch, 3))
    q0, qv = q[..., :1], q[..., 1:]
    dual = 0.5 * np.concatenate(
        [-np.sum(qv * t, axis=-1, keepdims=True), q0 * t + np.cross(t, qv)],
        axis=-1,
    )
    return np.concatenate([q, dual], axis=-1)


def np_mattodq(T: Any) -> np.ndarray:
    """Quaternion of R from scipy (made w >= 0), then the seed's closed form."""
    T = np.asarray(T, dtype=np.float64)
    flat = T.reshape(-1, 4, 4)
    q = Rotation.from_matrix(flat[:, :3, :3]).as_quat(scalar_first=True)
    q = q * np.where(q[:, :1] < 0, -1.0, 1.0)
    return np_dq_from_qt(q, flat[:, :3, 3]).reshape(*T.shape[:-2], 8)


def np_dqtransform(dq: Any, p: Any) -> np.ndarray:
    dq, p = as64(dq, p)
    return np.einsum("...ij,...j->...i", np_R(dq[..., :4]), p) + np_dqtrans(dq)


def np_dqnormalize(dq: Any) -> np.ndarray:
    """Division by the dual norm ``n + ε (r.d)/n``: ``r/n + ε (d/n - r (r.d)/n³)``."""
    dq = np.asarray(dq, dtype=np.float64)
    r, d = dq[..., :4], dq[..., 4:]
    n = np.linalg.norm(r, axis=-1, keepdims=True)
    rd = np.sum(r * d, axis=-1, keepdims=True)
    return np.concatenate([r / n, d / n - r * rd / n**3], axis=-1)


def np_dqunitdefect(dq: Any) -> np.ndarray:
    dq = np.asarray(dq, dtype=np.float64)
    r, d = dq[..., :4], dq[..., 4:]
    e1 = np.abs(np.sum(r * r, axis=-1) - 1)
    e2 = np.abs(np.sum(r * d, axis=-1)) / np.maximum(1.0, np.linalg.norm(d, axis=-1))
    return np.maximum(e1, e2)


def np_rigiddefect(T: Any) -> np.ndarray:
    T = np.asarray(T, dtype=np.float64)
    R = T[..., :3, :3]
    ortho = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-1, -2))
    det = np.abs(np.linalg.det(R) - 1)
    bottom = np.abs(T[..., 3, :] - [0.0, 0, 0, 1]).max(axis=-1)
    return np.maximum(np.maximum(ortho, det), bottom)


def np_inverse(dq: Any) -> np.ndarray:
    """``q⁻¹ - ε q⁻¹ q' q⁻¹`` with ``q⁻¹ = q* / |q|²``."""
    dq = np.asarray(dq, dtype=np.float64)
    r, d = dq[..., :4], dq[..., 4:]
    rinv = np_qconj(r) / np.sum(r * r, axis=-1, keepdims=True)
    return np.concatenate([rinv, -np_qmul(np_qmul(rinv, d), rinv)], axis=-1)


def rigid_inverse(T: np.ndarray) -> np.ndarray:
    """``[Rᵀ, -Rᵀ t; 0 1]``."""
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    return homogeneous(Rt, -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3]))


def l1(x: Any, axis: int = -1) -> np.ndarray:
    return np.sum(np.abs(np.asarray(x, dtype=np.float64)), axis=axis, keepdims=True)


def test_oracle_table_is_hamilton_with_dual_unit() -> None:
    """Spot checks of the typed table (so that a typo in it cannot hide a kernel bug)."""

    def unit(name: str) -> np.ndarray:
        e = np.zeros(8)
        e[UNITS.index(name)] = 1.0
        return e

    assert_array_equal(table_product(unit("i"), unit("j")), unit("k"))
    assert_array_equal(table_product(unit("j"), unit("i")), -unit("k"))
    assert_array_equal(table_product(unit("k"), unit("k")), -unit("1"))
    assert_array_equal(table_product(unit("ε"), unit("εi")), np.zeros(8))
    assert_array_equal(table_product(unit("εi"), unit("i")), -unit("ε"))
    assert_array_equal(table_product(unit("j"), unit("εk")), unit("εi"))
    # Every product of two units is one signed unit or zero, and ε commutes with everything.
    assert set(np.abs(TABLE).sum(axis=2).ravel()) == {0.0, 1.0}
    assert_array_equal(TABLE[4, :4], TABLE[:4, 4])


# ============================================================================ 1. product vs oracles
def _product_impls() -> list[Any]:
    return [
        pytest.param(lambda a, b: _core.dqmul(a, b), id="core.dqmul"),
        pytest.param(dqm.multiply, id="multiply"),
        pytest.param(lambda a, b: np.asarray(DualQuaternion(a) * DualQuaternion(b)), id="operator"),
    ]


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("impl", _product_impls())
def test_product_equals_table_and_formula_oracles(impl: Callable[..., Any], dtype: Any) -> None:
    rng = np.random.default_rng(11)
    a = random_dq_any(rng, (300,)).astype(dtype)
    b = random_dq_any(rng, (300,)).astype(dtype)
    out = impl(a, b)
    assert out.dtype == dtype
    assert out.shape == (300, 8)
    scale = product_scale(a, b)
    # Oracles in float64 on the (possibly float32) inputs: products of float32 are exact there.
    assert_close(out, table_product(a, b), scale, k=16, dtype=dtype)
    a64, b64 = as64(a, b)
    assert_close(out, formula_product(a64, b64), scale, k=16, dtype=dtype)
    # The two oracles agree with each other in float64.
    assert_close(table_product(a64, b64), formula_product(a64, b64), product_scale(a64, b64), k=16)


@pytest.mark.parametrize("impl", _product_impls())
def test_product_broadcasts_against_oracle(impl: Callable[..., Any]) -> None:
    rng = np.random.default_rng(12)
    a = random_dq_any(rng, (2, 1, 3))
    b = random_dq_any(rng, (4, 1))
    out = impl(a, b)
    assert out.shape == (2, 4, 3, 8)
    assert_close(out, table_product(a, b), product_scale(a, b))


def test_product_mixed_precision_goes_to_float64() -> None:
    rng = np.random.default_rng(13)
    a = random_dq_any(rng, (5,)).astype(np.float32)
    b = random_dq_any(rng, (5,))
    out = dqm.multiply(a, b)
    assert out.dtype == np.float64
    assert_close(out, table_product(a, b), product_scale(a, b))


def test_product_of_integer_lists_is_float64_and_exact() -> None:
    out = dqm.multiply([1, 2, 3, 4, 5, 6, 7, 8], [2, 1, 4, 7, 1, 2, 3, 1])
    assert out.dtype == np.float64
    assert_array_equal(out, [-40, 10, 0, 20, -96, 29, 12, 73])


@pytest.mark.parametrize("dtype", [np.int8, np.int16, np.uint16, np.int64, np.bool_])
def test_product_of_integer_dtypes_is_float64(dtype: Any) -> None:
    """Small integers would cast "safely" to the float32 loop; they must go to float64."""
    a = np.array([1, 0, 1, 1, 0, 1, 1, 1], dtype=dtype)
    out = dqm.multiply(a, a)
    assert out.dtype == np.float64
    assert_array_equal(out, table_product(a, a))
    if dtype in (np.int16, np.int64):
        b = np.array([30001, 2, 3, 4, 5, 6, 7, 8], dtype=dtype)
        assert_array_equal(dqm.multiply(b, b), table_product(b, b))  # 30001² - 29 = 900059972 needs float64
    assert dqm.conjugate(a).dtype == np.float64
    assert dqm.as_matrix(np.array([1, 0, 0, 0, 0, 0, 0, 0], dtype=dtype)).dtype == np.float64


def test_product_of_float16_is_float64() -> None:
    a = DQ1.astype(np.float16)
    assert dqm.multiply(a, a).dtype == np.float64


@settings(max_examples=100, deadline=None, derandomize=True)
@given(
    hnp.arrays(np.float64, (2, 8), elements=st.floats(-1e3, 1e3, allow_nan=False, allow_subnormal=False)),
)
def test_product_hypothesis(pair: np.ndarray) -> None:
    a, b = pair
    expected = table_product(a, b)
    scale = product_scale(a, b)
    assert_close(_core.dqmul(a, b), expected, scale)
    assert_close(formula_product(a, b), expected, scale)


# ============================================================================ 1. kernels vs NumPy oracles
@dataclass(frozen=True)
class KernelCase:
    name: str
    kernel: Any
    make: Callable[[np.random.Generator, int], tuple[np.ndarray, ...]]
    oracle: Callable[..., np.ndarray]
    scale: Callable[..., Any] | None  # rounding scale per output element; None: exact
    k: float = 16


def _make_dq_pair(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    return random_dq_any(rng, (n,)), random_dq_any(rng, (n,))


def _make_unit_dq(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    scales = np.where(np.arange(n) % 2 == 0, 1.0, 1000.0)[:, None]
    q = random_quaternions(rng, (n,))
    return (np_dq_from_qt(q, rng.uniform(-1, 1, (n, 3)) * scales),)


def _make_qt(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    return random_quaternions(rng, (n,)), rng.uniform(-1000, 1000, (n, 3))


def _make_T(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    T = random_transforms(rng, n, 1000.0)
    T[: n // 2, :3, 3] /= 1000.0  # half in metres
    return (T,)


def _make_dq_points(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    (dq,) = _make_unit_dq(rng, n)
    return dq, rng.uniform(-1000, 1000, (n, 3))


def _make_dq_invertible(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    return (random_dq_invertible(rng, (n,), scale=100.0),)


def _make_dq_defect(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    (unit,) = _make_unit_dq(rng, n)
    noise = 10.0 ** rng.integers(-9, 1, (n, 1))
    return (unit + rng.standard_normal((n, 8)) * noise,)


def _make_T_defect(rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    (T,) = _make_T(rng, n)
    noise = 10.0 ** rng.integers(-9, 0, (n, 1, 1))
    T = T + rng.standard_normal((n, 4, 4)) * noise
    T[::3, 3] = [0.0, 0, 0, 1]  # some with an exact bottom row, so the 3 x 3 part decides
    return (T,)


def _scale_trans(dq: np.ndarray) -> np.ndarray:
    return 2 * l1(dq[..., :4]) * l1(dq[..., 4:])


def _scale_mat(dq: np.ndarray) -> np.ndarray:
    s = l1(dq[..., :4]) ** 2 + _scale_trans(dq)
    return s[..., None]


def _scale_transform(dq: np.ndarray, p: np.ndarray) -> np.ndarray:
    return l1(dq[..., :4]) ** 2 * l1(p) + _scale_trans(dq)


def _scale_normalize(dq: np.ndarray) -> np.ndarray:
    return 1 + l1(dq[..., 4:]) / np.linalg.norm(dq[..., :4], axis=-1, keepdims=True)


def _scale_unitdefect(dq: np.ndarray) -> np.ndarray:
    r, d = dq[..., :4], dq[..., 4:]
    return (1 + l1(r) ** 2 + l1(r) * l1(d) / np.maximum(1, np.linalg.norm(d, axis=-1, keepdims=True)))[..., 0]


def _scale_rigiddefect(T: np.ndarray) -> np.ndarray:
    return np.maximum(1, np.abs(T[..., :3, :3]).max(axis=(-1, -2))) ** 3  # det is cubic in R


KERNEL_CASES = [
    KernelCase("dqmul", _core.dqmul, _make_dq_pair, table_product, product_scale),
    KernelCase("dqconj", _core.dqconj, lambda rng, n: (random_dq_any(rng, (n,)),), np_dqconj, None),
    KernelCase("dqtrans", _core.dqtrans, _make_unit_dq, np_dqtrans, _scale_trans, k=4),
    KernelCase("dqfromrt", _core.dqfromrt, _make_qt, np_dq_from_qt, lambda q, t: dq_scale(l1(q) * l1(t) / 2), k=4),
    KernelCase("dqtomat", _core.dqtomat, _make_unit_dq, np_dqtomat, _scale_mat, k=4),
    # Shepperd's method divides by the largest of four terms (>= 1/2), so q is within a few
    # eps of scipy's; the dual part then carries |t| times that.
    KernelCase("mattodq", _core.mattodq, _make_T, np_mattodq, lambda T: dq_scale(l1(T[..., :3, 3])), k=8),
    KernelCase("dqtransform", _core.dqtransform, _make_dq_points, np_dqtransform, _scale_transform, k=4),
    KernelCase("dqnormalize", _core.dqnormalize, _make_dq_invertible, np_dqnormalize, _scale_normalize),
    KernelCase("dqunitdefect", _core.dqunitdefect, _make_dq_defect, np_dqunitdefect, _scale_unitdefect, k=4),
    KernelCase("rigiddefect", _core.rigiddefect, _make_T_defect, np_rigiddefect, _scale_rigiddefect, k=8),
]
KERNEL_IDS = [c.name for c in KERNEL_CASES]


def _check_case(case: KernelCase, out: np.ndarray, inputs: tuple[np.ndarray, ...], dtype: Any) -> None:
    expected = case.oracle(*as64(*inputs))
    if case.scale is None:
        assert_array_equal(out, expected)
    else:
        assert_close(out, expected, case.scale(*as64(*inputs)), k=case.k, dtype=dtype)


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("case", KERNEL_CASES, ids=KERNEL_IDS)
def test_kernel_matches_numpy_oracle(case: KernelCase, dtype: Any) -> None:
    rng = np.random.default_rng(21)
    inputs = tuple(x.astype(dtype) for x in case.make(rng, 200))
    out = case.kernel(*inputs)
    assert out.dtype == dtype
    _check_case(case, out, inputs, dtype)


def _layouts(x: np.ndarray, ncore: int) -> Iterator[tuple[str, np.ndarray]]:
    """Views holding the same values as `x` with other memory layouts."""
    yield "C", x
    buf = np.zeros((2 * x.shape[0], *x.shape[1:]))
    buf[::2] = x
    yield "strided-batch", buf[::2]
    buf = np.zeros((*x.shape[:-1], 3 * x.shape[-1]))
    buf[..., ::3] = x
    yield "strided-core", buf[..., ::3]
    yield "fortran", np.asfortranarray(x)
    yield "negative-batch", x[::-1].copy()[::-1]
    yield "negative-core", x[..., ::-1].copy()[..., ::-1]
    if ncore == 2:
        yield "transposed-core", np.swapaxes(np.swapaxes(x, -1, -2).copy(), -1, -2)


def _core_ndim(x: np.ndarray) -> int:
    return 2 if x.shape[-2:] == (4, 4) else 1


@pytest.mark.parametrize("case", KERNEL_CASES, ids=KERNEL_IDS)
def test_kernel_non_contiguous_inputs(case: KernelCase) -> None:
    rng = np.random.default_rng(22)
    inputs = case.make(rng, 7)
    reference = case.kernel(*inputs)
    _check_case(case, reference, inputs, np.float64)
    for position in range(len(inputs)):
        for name, view in _layouts(inputs[position], _core_ndim(inputs[position])):
            assert_array_equal(view, inputs[position])
            if name != "C":
                assert not view.flags.c_contiguous or view.ndim == 1, name
            args = list(inputs)
            args[position] = view
            assert_array_equal(case.kernel(*args), reference, err_msg=name)
    # All inputs non-contiguous at once.
    views = [list(_layouts(x, _core_ndim(x)))[4][1] for x in inputs]
    assert_array_equal(case.kernel(*views), reference)


@pytest.mark.parametrize("case", KERNEL_CASES, ids=KERNEL_IDS)
def test_kernel_out_argument(case: KernelCase) -> None:
    rng = np.random.default_rng(23)
    inputs = case.make(rng, 7)
    reference = case.kernel(*inputs)
    shape = reference.shape
    outs = {
        "C": np.full(shape, np.nan),
        "fortran": np.full(shape, np.nan, order="F"),
        "strided": np.full((2 * shape[0], *shape[1:]), np.nan)[::2],
        "negative": np.full(shape, np.nan)[::-1],
        "negative-last": np.full(shape, np.nan)[..., ::-1],
    }
    for name, out in outs.items():
        returned = case.kernel(*inputs, out=out)
        assert returned is out, name
        assert_array_equal(out, reference, err_msg=name)


def test_kernels_allow_out_aliasing_an_input() -> None:
    rng = np.random.default_rng(24)
    a, b = random_dq_any(rng, (6,)), random_dq_any(rng, (6,))
    expected = _core.dqmul(a, b)
    a1 = a.copy()
    _core.dqmul(a1, b, out=a1)
    assert_array_equal(a1, expected)
    b1 = b.copy()
    _core.dqmul(a, b1, out=b1)
    assert_array_equal(b1, expected)
    c = a.copy()
    _core.dqmul(c, c, out=c)
    assert_array_equal(c, _core.dqmul(a, a))
    for kernel in (_core.dqconj, _core.dqnormalize):
        x = a.copy()
        kernel(x, out=x)
        assert_array_equal(x, kernel(a))
    (dq,) = _make_unit_dq(rng, 6)
    p = rng.standard_normal((6, 3))
    p1 = p.copy()
    _core.dqtransform(dq, p1, out=p1)
    assert_array_equal(p1, _core.dqtransform(dq, p))


def test_defect_kernels_propagate_nan_and_inf() -> None:
    dq = np.array([[1.0, 0, 0, 0, 0, 0, 0, 0]] * 3)
    dq[1, 6] = np.nan
    dq[2, 2] = np.inf
    with np.errstate(invalid="ignore"):
        d = _core.dqunitdefect(dq)
    assert d[0] == 0 and np.isnan(d[1]) and np.isnan(d[2])
    T = np.stack([np.eye(4)] * 3)
    T[1, 0, 3] = np.nan  # NaN in the translation
    T[2, 3, 1] = np.inf  # inf in the bottom row
    with np.errstate(invalid="ignore"):
        d = _core.rigiddefect(T)
    assert d[0] == 0 and np.isnan(d[1]) and np.isnan(d[2])


def test_mattodq_matches_generating_quaternion() -> None:
    """T built from a known q (w > 0) and t gives back the seed's closed form of (q, t)."""
    rng = np.random.default_rng(25)
    q = random_quaternions(rng, (500,))
    q *= np.where(q[:, :1] < 0, -1.0, 1.0)
    t = rng.uniform(-1000, 1000, (500, 3))
    out = _core.mattodq(homogeneous(np_R(q), t))
    assert_close(out, np_dq_from_qt(q, t), dq_scale(l1(t)), k=8)
    assert np.all(out[:, 0] >= 0)


# ============================================================================ 2. the seed's worked numbers
DQ1 = np.array([1.0, 2, 3, 4, 5, 6, 7, 8])
DQ2 = np.array([2.0, 1, 4, 7, 1, 2, 3, 1])
DQ3 = np.array([-40.0, 10, 0, 20, -96, 29, 12, 73])


def seed_T() -> np.ndarray:
    return homogeneous(rotx(0.1) @ roty(-0.2) @ rotz(0.3), [100.0, 200.0, 300.0])


def seed_TA() -> np.ndarray:
    return homogeneous(rotx(0.5) @ roty(1.2) @ rotz(0.1), [-200.0, 300.0, -500.0])


def test_seed_product_exact() -> None:
    assert_array_equal(_core.dqmul(DQ1, DQ2), DQ3)
    assert_array_equal(dqm.multiply(DQ1, DQ2), DQ3)
    assert_array_equal(np.asarray(DualQuaternion(DQ1) * DualQuaternion(DQ2)), DQ3)
    assert_array_equal(table_product(DQ1, DQ2), DQ3)
    assert_array_equal(formula_product(DQ1, DQ2), DQ3)  # the seed's dq31


def test_seed_display_strings() -> None:
    assert str(DualQuaternion([1, 2, 3, 4, 5, 6, 7, 8])) == "(1 + 2i + 3j + 4k) + ε(5 + 6i + 7j + 8k)"
    assert str(DualQuaternion(DQ2)) == "(2 + 1i + 4j + 7k) + ε(1 + 2i + 3j + 1k)"
    product = DualQuaternion(DQ1) * DualQuaternion(DQ2)
    assert str(product) == "(-40 + 10i + 0j + 20k) + ε(-96 + 29i + 12j + 73k)"
    assert_array_equal(np.asarray(DualQuaternion(DQ1).conj()), [1, -2, -3, -4, 5, -6, -7, -8])


def test_seed_scalar_and_vector_parts_of_product() -> None:
    dq3 = dqm.multiply(DQ1, DQ2)
    assert_array_equal(dqm.scalar_part(dq3), [-40, -96])
    assert_array_equal(dqm.vector_part(dq3), [[10, 29], [0, 12], [20, 73]])
    cls = DualQuaternion(DQ1) * DualQuaternion(DQ2)
    s = cls.scalar_part()
    assert isinstance(s, DualNumber)
    assert_array_equal(np.asarray(s), [-40, -96])
    assert_array_equal(cls.vector_part(), [[10, 29], [0, 12], [20, 73]])
    # The seed's myDualScalarPart / myDualVectorPart of the factors.
    assert_array_equal(dqm.scalar_part(DQ1), [1, 5])
    assert_array_equal(dqm.vector_part(DQ1), [[2, 6], [3, 7], [4, 8]])


def test_seed_rigid_transform_example() -> None:
    T = seed_T()
    assert_array_equal(
        np.round(T, 4),
        [[0.9363, -0.2896, -0.1987, 100], [0.2751, 0.9564, -0.0978, 200], [0.2184, 0.0370, 0.9752, 300], [0, 0, 0, 1]],
    )
    dqR = dqm.from_matrix(T)
    assert_array_equal(np.round(dqR, 4), [0.9833, 0.0343, -0.1060, 0.1436, -12.6473, 79.4277, 96.2968, 138.7740])
    # The seed's dqR = [qR, 1/2 [-qR(2:4) t, qR(1) t' + cross(t', qR(2:4)')]].
    qR = qm.from_matrix(T[:3, :3])
    closed = np_dq_from_qt(qR, T[:3, 3])
    assert_close(dqR, closed, dq_scale(600.0), k=4)
    assert_close(dqm.from_rotation_translation(qR, T[:3, 3]), closed, dq_scale(600.0), k=4)
    text = "(0.98335 + 0.034271i + -0.10602j + 0.14357k) + ε(-12.6473 + 79.4277i + 96.2968j + 138.774k)"
    assert str(DualQuaternion.from_matrix(T)) == text
    assert_close(dqm.as_matrix(dqR), T, mat_scale(600.0), k=4)
    assert_close(DualQuaternion.from_matrix(T).as_matrix(), T, mat_scale(600.0), k=4)


def test_seed_screw_form_gives_the_same_dual_quaternion() -> None:
    """The seed's [cos((θ + εd)/2), sin((θ + εd)/2) (l + ε m)] equals dq(T)."""
    T = seed_T()
    t = T[:3, 3]
    rotvec = Rotation.from_matrix(T[:3, :3]).as_rotvec()
    theta = np.linalg.norm(rotvec)
    axis = rotvec / theta
    d = axis @ t
    c = 0.5 * (t - d * axis + np.cross(axis, t) / np.tan(theta / 2))
    m = np.cross(c, axis)
    scalar = [np.cos(theta / 2), -d / 2 * np.sin(theta / 2)]
    vector = dn.vector_scale([np.sin(theta / 2), d / 2 * np.cos(theta / 2)], np.stack([axis, m], axis=-1))
    screw = dqm.from_scalar_vector(scalar, vector)
    # cot(θ/2) ~ 5.4 multiplies |t| ~ 300 in c, and m = c x l: 4 eps * 600 on the dual part.
    assert_close(screw, dqm.from_matrix(T), dq_scale(600.0), k=4)
    text = "(0.98335 + 0.034271i + -0.10602j + 0.14357k) + ε(-12.6473 + 79.4277i + 96.2968j + 138.774k)"
    assert str(DualQuaternion(screw)) == text


def test_seed_hand_eye_example() -> None:
    T, TA = seed_T(), seed_TA()
    TB = np.linalg.inv(T) @ TA @ T
    dqR = DualQuaternion.from_matrix(T)
    dqA = DualQuaternion.from_matrix(TA)
    dqB = DualQuaternion.from_matrix(TB)
    text = "(0.80167 + 0.35057i + 0.41628j + 0.24727k) + ε(-70.4932 + 178.0779i + 108.9505j + -207.3512k)"
    assert str(dqA * dqR) == text
    assert str(dqR * dqB) == text
    # TB goes through inv(T) and two matrix products with |t| ~ 600: 8 eps * 600 on the dual part.
    assert_close(np.asarray(dqA * dqR), np.asarray(dqR * dqB), dq_scale(600.0), k=8)
    # dq2tform(dqR) == dq2tform(-dqR), exactly: every entry is a product of two components.
    assert_array_equal(dqR.as_matrix(), (-dqR).as_matrix())
    assert_array_equal(dqm.as_matrix(np.asarray(dqR)), dqm.as_matrix(-np.asarray(dqR)))
    assert_array_equal(
        np.round((-dqR).as_matrix(), 4),
        [[0.9363, -0.2896, -0.1987, 100], [0.2751, 0.9564, -0.0978, 200], [0.2184, 0.0370, 0.9752, 300], [0, 0, 0, 1]],
    )


# ============================================================================ 3. group axioms and transform laws
@pytest.mark.parametrize("scale", SCALES)
def test_associativity(scale: float) -> None:
    rng = np.random.default_rng(31)
    a, b, c = (random_unit_dq(rng, (200,), scale) for _ in range(3))
    left = dqm.multiply(dqm.multiply(a, b), c)
    right = dqm.multiply(a, dqm.multiply(b, c))
    assert_close(left, right, 1 + 3 * scale, k=32)
    # Also for arbitrary (non-unit) dual quaternions, relative to the size of the terms.
    x, y, z = (random_dq_any(rng, (200,)) for _ in range(3))
    bound = product_scale(product_scale(x, y), z)  # the |x_r y_c z_s| terms of each component
    assert_close(dqm.multiply(dqm.multiply(x, y), z), dqm.multiply(x, dqm.multiply(y, z)), bound, k=32)


@pytest.mark.parametrize("scale", SCALES)
def test_product_composes_like_matrices(scale: float) -> None:
    rng = np.random.default_rng(32)
    T1, T2 = random_transforms(rng, 300, scale), random_transforms(rng, 300, scale)
    prod = dqm.multiply(dqm.from_matrix(T1), dqm.from_matrix(T2))
    assert_close_up_to_sign(dqm.from_matrix(T1 @ T2), prod, dq_scale(2 * scale), k=16)
    assert_close(dqm.as_matrix(prod), T1 @ T2, mat_scale(2 * scale), k=16)
    cls = DualQuaternion.from_matrix(T1) * DualQuaternion.from_matrix(T2)
    assert_array_equal(np.asarray(cls), prod)


@pytest.mark.parametrize("scale", SCALES)
def test_inverse_is_matrix_inverse_and_conjugate(scale: float) -> None:
    rng = np.random.default_rng(33)
    T = random_transforms(rng, 300, scale)
    dq = dqm.from_matrix(T)
    inv = dqm.inverse(dq)
    assert_close(dqm.as_matrix(inv), rigid_inverse(T), 1 + scale, k=16)
    assert_close(dqm.as_matrix(inv), np.linalg.inv(T), 1 + scale, k=32)
    assert_close(inv, dqm.conjugate(dq), 1 + scale, k=8)  # conj == inverse for unit dq
    assert_close(dqm.multiply(dq, inv), dqm.identity((300,)), 1 + scale, k=16)
    assert_close(dqm.multiply(inv, dq), dqm.identity((300,)), 1 + scale, k=16)
    assert_close(np.asarray(DualQuaternion(dq).inverse()), inv, 0.0)


def test_inverse_of_non_unit() -> None:
    rng = np.random.default_rng(34)
    dq = random_dq_invertible(rng, (300,), scale=10.0)
    inv = dqm.inverse(dq)
    # |q⁻¹| = 1/|q| and |q⁻¹ q' q⁻¹| = |q'| / |q|²: the sizes of the rounded terms.
    nr = np.linalg.norm(dq[:, :4], axis=-1, keepdims=True)
    nd = np.linalg.norm(dq[:, 4:], axis=-1, keepdims=True)
    inv_scale = np.concatenate([np.repeat(1 / nr, 4, -1), np.repeat(nd / nr**2, 4, -1)], -1)
    assert_close(inv, np_inverse(dq), inv_scale, k=16)
    one_scale = dq_scale(nd / nr)
    assert_close(dqm.multiply(dq, inv), dqm.identity((300,)), one_scale, k=16)
    assert_close(dqm.multiply(inv, dq), dqm.identity((300,)), one_scale, k=16)
    a, b = dq[:150], dq[150:]
    ab_inv = dqm.inverse(dqm.multiply(a, b))
    # (ab)⁻¹ = b⁻¹ a⁻¹; its terms are of size 1/(|a||b|) and (|a'||b| + |a||b'|) / (|a||b|)².
    na, nb, da, db = nr[:150], nr[150:], nd[:150], nd[150:]
    ab_scale = np.concatenate([np.repeat(1 / (na * nb), 4, -1), np.repeat((da / na + db / nb) / (na * nb), 4, -1)], -1)
    assert_close(ab_inv, dqm.multiply(dqm.inverse(b), dqm.inverse(a)), ab_scale, k=32)


@pytest.mark.parametrize("scale", SCALES)
def test_normalize(scale: float) -> None:
    rng = np.random.default_rng(35)
    dq = random_dq_invertible(rng, (300,), scale)
    out = dqm.normalize(dq)
    r, d = out[:, :4], out[:, 4:]
    assert_close(np.sum(r * r, axis=-1), np.ones(300), 1.0, k=8)
    assert_close(np.sum(r * d, axis=-1), np.zeros(300), 1 + l1(d)[:, 0], k=8)
    assert dqm.is_unit(out).all()
    assert_close(out, np_dqnormalize(dq), _scale_normalize(dq), k=16)
    # A unit dq times a dual scalar a + bε (a > 0) normalizes back to the unit dq.
    unit = random_unit_dq(rng, (300,), scale)
    s = np.stack([rng.uniform(0.5, 2, 300), rng.uniform(-scale, scale, 300)], axis=-1)
    assert_close(dqm.normalize(dqm.scale_dual(unit, s)), unit, 1 + 2 * scale, k=32)
    # Normalizing a unit dq changes it by rounding only.
    assert_close(dqm.normalize(unit), unit, 1 + scale, k=8)
    assert_close(np.asarray(DualQuaternion(dq).normalized()), out, 0.0)


def test_is_unit() -> None:
    rng = np.random.default_rng(36)
    unit = random_unit_dq(rng, (5,), 1000.0)
    assert dqm.is_unit(unit).shape == (5,)
    assert dqm.is_unit(unit).all()
    assert not dqm.is_unit(unit * 1.01).any()
    off = unit.copy()
    off[:, 4:] += 1e-3 * off[:, :4]  # q . q' = 1e-3: not a transform
    assert not dqm.is_unit(off).any()
    assert dqm.is_unit(off, tol=2e-3).all()
    assert not dqm.is_unit(DQ1)
    assert dqm.is_unit(dqm.identity())
    assert dqm.is_unit(dqm.identity()).shape == ()
    nan = unit.copy()
    nan[2, 3] = np.nan
    with np.errstate(invalid="ignore"):  # see test_is_unit_nan_without_warning
        assert_array_equal(dqm.is_unit(nan), [True, True, False, True, True])
        assert_array_equal(DualQuaternion(nan).is_unit(), [True, True, False, True, True])
    # The q . q' test is relative to |q'|: metres and millimetres behave alike.
    mm = np_dq_from_qt(unit[0, :4], [1e6, 0, 0])
    assert dqm.is_unit(mm)


def test_is_unit_nan_without_warning() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert not dqm.is_unit([1.0, 0, 0, np.nan, 0, 0, 0, 0])


def test_conjugate_sign_patterns_and_laws() -> None:
    rng = np.random.default_rng(37)
    a, b = random_dq_any(rng, (50,)), random_dq_any(rng, (50,))
    assert_array_equal(dqm.conjugate(a), a * [1, -1, -1, -1, 1, -1, -1, -1])
    assert_array_equal(dqm.conjugate(a, "quaternion"), a * [1, -1, -1, -1, 1, -1, -1, -1])
    assert_array_equal(dqm.conjugate(a, "dual"), a * [1, 1, 1, 1, -1, -1, -1, -1])
    assert_array_equal(dqm.conjugate(a, "both"), a * [1, -1, -1, -1, -1, 1, 1, 1])
    d = DualQuaternion(a)
    assert_array_equal(np.asarray(d.conj()), dqm.conjugate(a))
    assert_array_equal(np.asarray(d.conj("dual")), dqm.conjugate(a, "dual"))
    assert_array_equal(np.asarray(d.conj("both")), dqm.conjugate(a, "both"))
    # Involutions.
    for kind in ("quaternion", "dual", "both"):
        assert_array_equal(dqm.conjugate(dqm.conjugate(a, kind), kind), a)
    # "quaternion" and "both" reverse products; "dual" preserves them.
    ab = dqm.multiply(a, b)
    # Component by component, the rounded terms of a * b and of conj(b) * conj(a) are the same.
    scale = product_scale(a, b)
    for kind in ("quaternion", "both"):
        rev = dqm.multiply(dqm.conjugate(b, kind), dqm.conjugate(a, kind))
        assert_close(dqm.conjugate(ab, kind), rev, scale, k=16)
    assert_close(dqm.conjugate(ab, "dual"), dqm.multiply(dqm.conjugate(a, "dual"), dqm.conjugate(b, "dual")), scale)


def test_product_with_conjugate_is_dual_scalar() -> None:
    rng = np.random.default_rng(38)
    a = random_dq_any(rng, (100,))
    r, d = a[:, :4], a[:, 4:]
    expected = np.zeros((100, 8))
    expected[:, 0] = np.sum(r * r, axis=-1)
    expected[:, 4] = 2 * np.sum(r * d, axis=-1)
    scale = product_scale(a, dqm.conjugate(a))
    assert_close(dqm.multiply(a, dqm.conjugate(a)), expected, scale)
    assert_close(dqm.multiply(dqm.conjugate(a), a), expected, scale)
    sq = dqm.squared_norm(a)
    assert sq.shape == (100, 2)
    assert_close(sq, expected[:, [0, 4]], scale[:, [0, 4]])
    sqn = DualQuaternion(a).squared_norm()
    assert isinstance(sqn, DualNumber)
    assert_array_equal(np.asarray(sqn), sq)


@pytest.mark.parametrize("scale", SCALES)
def test_point_transform_three_ways(scale: float) -> None:
    rng = np.random.default_rng(39)
    T = random_transforms(rng, 200, scale)
    dq = dqm.from_matrix(T)
    p = rng.uniform(-scale, scale, (200, 3))
    expected = np.einsum("nij,nj->ni", T, np.concatenate([p, np.ones((200, 1))], axis=-1))[:, :3]
    out = dqm.transform_points(dq, p)
    assert_close(out, expected, 1 + 2 * scale, k=16)
    pure = np.zeros((200, 8))
    pure[:, 0] = 1
    pure[:, 5:] = p
    sandwich = dqm.multiply(dqm.multiply(dq, pure), dqm.conjugate(dq, "both"))
    assert_close(sandwich[:, :5], np.tile([1.0, 0, 0, 0, 0], (200, 1)), 1 + 2 * scale, k=16)
    assert_close(sandwich[:, 5:], out, 1 + 2 * scale, k=16)
    assert_array_equal(DualQuaternion(dq).transform_points(p), out)
    assert_array_equal(dqm.transform_points(-dq, p), out)  # q and -q: the same transform


@pytest.mark.parametrize("scale", SCALES)
def test_norm(scale: float) -> None:
    rng = np.random.default_rng(40)
    unit = random_unit_dq(rng, (200,), scale)
    n = dqm.norm(unit)
    assert n.shape == (200, 2)
    assert_close(n, np.tile([1.0, 0.0], (200, 1)), 1 + scale, k=8)
    assert_array_equal(dqm.norm(dqm.identity()), [1.0, 0.0])
    assert_array_equal(dqm.norm(dqm.from_translation([100.0, -200.0, 300.0])), [1.0, 0.0])
    a = random_dq_invertible(rng, (200,), scale)
    n = dqm.norm(a)
    r, d = a[:, :4], a[:, 4:]
    nr = np.linalg.norm(r, axis=-1)
    assert_close(n, np.stack([nr, np.sum(r * d, axis=-1) / nr], axis=-1), 1 + 4 * l1(d), k=8)
    # |dq|² as a dual number is the squared norm.
    assert_close(dn.multiply(n, n), dqm.squared_norm(a), 1 + 8 * l1(d), k=8)
    nn = DualQuaternion(a).norm()
    assert isinstance(nn, DualNumber)
    assert_array_equal(np.asarray(nn), n)


def test_double_cover_and_sign() -> None:
    rng = np.random.default_rng(41)
    a, b = random_unit_dq(rng, (50,), 100.0), random_unit_dq(rng, (50,), 100.0)
    assert_array_equal(dqm.as_matrix(-a), dqm.as_matrix(a))
    assert_array_equal(dqm.multiply(-a, b), -dqm.multiply(a, b))
    q, t = dqm.as_rotation_translation(-a)
    assert_array_equal(q, -a[:, :4])
    assert_array_equal(t, dqm.as_rotation_translation(a)[1])
    # from_matrix picks the real part with w >= 0, whatever sign the input dq had.
    back = dqm.from_matrix(dqm.as_matrix(a))
    assert np.all(back[:, 0] >= 0)
    assert_close_up_to_sign(back, a, 101.0, k=16)


def test_rotation_part_agrees_with_scipy() -> None:
    rng = np.random.default_rng(42)
    rot = Rotation.random(100, rng=rng)
    t = rng.uniform(-1000, 1000, (100, 3))
    dq = dqm.from_rotation_translation(rot.as_quat(scalar_first=True), t)
    M = dqm.as_matrix(dq)
    assert_close(M[:, :3, :3], rot.as_matrix(), 1.0, k=8)
    assert_close(M[:, :3, 3], t, 1000.0, k=8)
    assert_close(dqm.transform_points(dq, t), rot.apply(t) + t, 2000.0, k=16)
    back = dqm.from_matrix(homogeneous(rot.as_matrix(), t))
    assert_close_up_to_sign(back[:, :4], rot.as_quat(scalar_first=True), 1.0, k=8)


# ============================================================================ 4. round trips
@pytest.mark.parametrize("scale", SCALES)
def test_round_trip_matrix(scale: float) -> None:
    rng = np.random.default_rng(51)
    T = random_transforms(rng, 300, scale)
    dq = dqm.from_matrix(T)
    assert np.all(dq[:, 0] >= 0)
    assert_close(dqm.as_matrix(dq), T, mat_scale(3 * scale), k=8)
    unit = random_unit_dq(rng, (300,), scale)
    assert_close_up_to_sign(dqm.from_matrix(dqm.as_matrix(unit)), unit, dq_scale(3 * scale), k=8)
    cls = DualQuaternion.from_matrix(T)
    assert_array_equal(np.asarray(cls), dq)
    assert_array_equal(cls.as_matrix(), dqm.as_matrix(dq))


@pytest.mark.parametrize("scale", SCALES)
def test_round_trip_rotation_translation(scale: float) -> None:
    rng = np.random.default_rng(52)
    q = random_quaternions(rng, (300,))
    t = random_translations(rng, (300,), scale)
    dq = dqm.from_rotation_translation(q, t)
    assert_close(dq, np_dq_from_qt(q, t), dq_scale(l1(t)), k=2)
    q2, t2 = dqm.as_rotation_translation(dq)
    assert_close(q2, q, 1.0, k=2)
    assert_close(t2, t, 1 + l1(t), k=4)
    qc, tc = DualQuaternion.from_rotation_translation(Quaternion(q), t).as_rotation_translation()
    assert isinstance(qc, Quaternion)
    assert_array_equal(np.asarray(qc), q2)
    assert_array_equal(tc, t2)
    # Within tolerance of unit, the rotation is normalized.
    near = dqm.from_rotation_translation(q * (1 + 2e-7), t)
    assert_close(np.linalg.norm(near[:, :4], axis=-1), np.ones(300), 1.0, k=4)
    assert dqm.is_unit(near).all()


def test_round_trip_rotation_and_translation_alone() -> None:
    rng = np.random.default_rng(53)
    q = random_quaternions(rng, (50,))
    dq = dqm.from_rotation(q)
    assert_close(dq[:, :4], q, 1.0, k=2)
    assert_array_equal(np.abs(dq[:, 4:]), np.zeros((50, 4)))
    q2, t2 = dqm.as_rotation_translation(dq)
    assert_close(q2, q, 1.0, k=2)
    assert_close(t2, np.zeros((50, 3)), 1.0, k=2)
    assert_array_equal(np.asarray(DualQuaternion.from_rotation(q)), dq)
    t = random_translations(rng, (50,), 1000.0)
    dt = dqm.from_translation(t)
    expected = np.zeros((50, 8))
    expected[:, 0] = 1
    expected[:, 5:] = t / 2
    assert_array_equal(dt, expected)  # the seed's ((1, 0) + 1/2 ε (0, t))
    q3, t3 = dqm.as_rotation_translation(dt)
    assert_array_equal(q3, np.tile([1.0, 0, 0, 0], (50, 1)))
    assert_array_equal(t3, t)
    assert_array_equal(dqm.as_matrix(dt), homogeneous(np.eye(3), t))
    assert_array_equal(np.asarray(DualQuaternion.from_translation(t)), dt)


def test_round_trip_quaternion_parts() -> None:
    rng = np.random.default_rng(54)
    r, d = rng.standard_normal((2, 3, 4)), rng.standard_normal((2, 3, 4))
    dq = dqm.from_quaternions(r, d)
    assert dq.shape == (2, 3, 8)
    assert_array_equal(dq[..., :4], r)
    assert_array_equal(dq[..., 4:], d)
    cls = DualQuaternion.from_quaternions(Quaternion(r), Quaternion(d))
    assert isinstance(cls.real, Quaternion) and isinstance(cls.dual, Quaternion)
    assert_array_equal(np.asarray(cls.real), r)
    assert_array_equal(np.asarray(cls.dual), d)
    assert_array_equal(np.asarray(cls), dq)
    assert_array_equal(dqm.from_quaternions(r[0, 0], d), np.concatenate([np.broadcast_to(r[0, 0], d.shape), d], -1))


def test_round_trip_scalar_vector() -> None:
    rng = np.random.default_rng(55)
    dq = rng.standard_normal((2, 3, 8))
    s, v = dqm.scalar_part(dq), dqm.vector_part(dq)
    assert s.shape == (2, 3, 2) and v.shape == (2, 3, 3, 2)
    assert_array_equal(dqm.from_scalar_vector(s, v), dq)
    assert_array_equal(s, dq[..., [0, 4]])
    assert_array_equal(v[..., 0], dq[..., 1:4])
    assert_array_equal(v[..., 1], dq[..., 5:8])
    s2 = rng.standard_normal((4, 1, 2))
    v2 = rng.standard_normal((5, 3, 2))
    both = dqm.from_scalar_vector(s2, v2)
    assert both.shape == (4, 5, 8)
    assert_array_equal(dqm.scalar_part(both), np.broadcast_to(s2, (4, 5, 2)))
    assert_array_equal(dqm.vector_part(both), np.broadcast_to(v2, (4, 5, 3, 2)))
    cls = DualQuaternion.from_scalar_vector(s, v)
    assert_array_equal(np.asarray(cls), dq)
    assert_array_equal(np.asarray(cls.scalar_part()), s)
    assert_array_equal(cls.vector_part(), v)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    hnp.arrays(np.float64, 4, elements=st.floats(-1, 1)).filter(lambda q: 0.1 < np.linalg.norm(q)),
    hnp.arrays(np.float64, 3, elements=st.floats(-1000, 1000)),
)
def test_round_trip_hypothesis(q: np.ndarray, t: np.ndarray) -> None:
    q = q / np.linalg.norm(q)
    dq = dqm.from_rotation_translation(q, t)
    T = dqm.as_matrix(dq)
    assert_close(T, np_dqtomat(np_dq_from_qt(q, t)), 1 + l1(t)[0], k=16)
    assert_close_up_to_sign(dqm.from_matrix(T), dq, 1 + l1(t)[0], k=32)


# ============================================================================ 5. edge cases
def test_identity() -> None:
    e = dqm.identity()
    assert_array_equal(e, [1, 0, 0, 0, 0, 0, 0, 0])
    assert dqm.identity((2, 3)).shape == (2, 3, 8)
    assert_array_equal(dqm.from_matrix(np.eye(4)), e)
    assert_array_equal(dqm.as_matrix(e), np.eye(4))
    assert_array_equal(dqm.inverse(e), e)
    assert_array_equal(dqm.normalize(e), e)
    assert_array_equal(dqm.multiply(e, DQ1), DQ1)
    assert_array_equal(dqm.multiply(DQ1, e), DQ1)
    assert_array_equal(dqm.transform_points(e, [1.5, -2.0, 3.0]), [1.5, -2.0, 3.0])
    assert_array_equal(np.asarray(DualQuaternion.identity((2,))), dqm.identity((2,)))
    assert DualQuaternion.identity().shape == ()


@pytest.mark.parametrize("axis", [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, -2, 0.5]])
def test_tiny_rotation_angle(axis: list[float]) -> None:
    e = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    R = rot_axis_angle(e, 1e-10)
    t = np.array([100.0, -200.0, 300.0])
    dq = dqm.from_matrix(homogeneous(R, t))
    assert dq[0] == 1.0
    # The vector part keeps full relative precision at 1e-10.
    assert_close(dq[1:4], e * np.sin(5e-11), 5e-11, k=4)
    assert_close(dq, np_dq_from_qt(np.r_[np.cos(5e-11), e * np.sin(5e-11)], t), 301.0, k=4)
    assert_close(2 * np.arctan2(np.linalg.norm(dq[1:4]), dq[0]), 1e-10, 1e-10, k=8)
    assert_close(dqm.as_matrix(dq), homogeneous(R, t), 301.0, k=8)


@pytest.mark.parametrize("axis", [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1], [-1, 2, 3]])
def test_rotation_by_pi(axis: list[float]) -> None:
    e = np.asarray(axis, dtype=np.float64) / np.linalg.norm(axis)
    R = rot_axis_angle(e, np.pi)
    t = np.array([1.0, 2.0, -3.0])
    dq = dqm.from_matrix(homogeneous(R, t))
    assert dq[0] >= 0
    assert_close(dq[0], 0.0, 1.0, k=4)
    assert_close_up_to_sign(dq, np_dq_from_qt(np.r_[0.0, e], t), 4.0, k=8)
    assert_close(dqm.as_matrix(dq), homogeneous(R, t), 4.0, k=8)
    assert dqm.is_unit(dq)


def test_pure_translation() -> None:
    t = np.array([123.0, -456.0, 789.0])
    T = homogeneous(np.eye(3), t)
    dq = dqm.from_matrix(T)
    assert_array_equal(dq, [1, 0, 0, 0, 0, 61.5, -228.0, 394.5])
    assert_array_equal(dq, dqm.from_translation(t))
    assert_array_equal(dqm.as_matrix(dq), T)
    assert_array_equal(dqm.transform_points(dq, [[0, 0, 0], [1, 1, 1]]), [t, t + 1])
    assert_array_equal(dqm.inverse(dq), dqm.from_translation(-t))


def test_real_part_with_w_near_zero() -> None:
    rng = np.random.default_rng(56)
    e = random_quaternions(rng, (20,))[:, 1:]
    e /= np.linalg.norm(e, axis=-1, keepdims=True)
    w = 1e-9
    q = np.concatenate([np.full((20, 1), w), e * np.sqrt(1 - w * w)], axis=-1)
    t = random_translations(rng, (20,), 1000.0)
    dq = np_dq_from_qt(q, t)
    T = dqm.as_matrix(dq)
    back = dqm.from_matrix(T)
    assert np.all(back[:, 0] >= 0)
    assert_close(back, dq, dq_scale(l1(t)), k=4)
    assert_close(dqm.multiply(dq, dqm.inverse(dq)), dqm.identity((20,)), 1 + l1(t), k=16)
    # Exactly w = 0 (half-turns): still unit, still invertible.
    q0 = np.concatenate([np.zeros((20, 1)), e], axis=-1)
    dq0 = np_dq_from_qt(q0, t)
    assert dqm.is_unit(dq0).all()
    assert_close(dqm.as_matrix(dqm.inverse(dq0)), rigid_inverse(dqm.as_matrix(dq0)), (1 + l1(t))[..., None], k=16)


def test_negated_dual_quaternion() -> None:
    rng = np.random.default_rng(57)
    dq = random_unit_dq(rng, (30,), 1000.0)
    p = rng.uniform(-1000, 1000, (30, 3))
    assert_array_equal(dqm.as_matrix(-dq), dqm.as_matrix(dq))
    assert_array_equal(dqm.transform_points(-dq, p), dqm.transform_points(dq, p))
    assert_array_equal(dqm.inverse(-dq), -dqm.inverse(dq))
    assert_array_equal(dqm.normalize(-dq), -dqm.normalize(dq))
    assert_array_equal(np.asarray(-DualQuaternion(dq)), -dq)


SHEPPERD = [
    # (axis, angle, branch): which of tr, r00, r11, r22 is the largest.
    pytest.param([0.3, -0.5, 0.8], 0.7, "trace", id="trace"),
    pytest.param([1.0, 0.2, -0.1], np.pi - 0.3, "r00", id="r00"),
    pytest.param([0.2, 1.0, 0.1], np.pi - 0.3, "r11", id="r11"),
    pytest.param([-0.1, 0.2, 1.0], np.pi - 0.3, "r22", id="r22"),
    pytest.param([1.0, 0.0, 0.0], np.pi, "r00", id="r00-half-turn"),
    pytest.param([0.0, 1.0, 0.0], np.pi, "r11", id="r11-half-turn"),
    pytest.param([0.0, 0.0, 1.0], np.pi, "r22", id="r22-half-turn"),
    pytest.param([1.0, 1.0, 1.0], 2 * np.pi / 3, "tie", id="tie-all-zero-diagonal"),
]


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize(("axis", "angle", "branch"), SHEPPERD)
def test_shepperd_branches_inside_transforms(axis: list[float], angle: float, branch: str, scale: float) -> None:
    e = np.asarray(axis) / np.linalg.norm(axis)
    R = rot_axis_angle(e, angle)
    diag = [np.trace(R), R[0, 0], R[1, 1], R[2, 2]]
    if branch == "tie":  # a permutation matrix: all four candidates are 0 up to rounding
        assert_close(diag, np.zeros(4), 1.0, k=8)
    else:
        assert ["trace", "r00", "r11", "r22"][int(np.argmax(diag))] == branch
    t = np.array([0.1, -2.0, 3.0]) * scale
    T = homogeneous(R, t)
    q = np.r_[np.cos(angle / 2), e * np.sin(angle / 2)]
    dq = dqm.from_matrix(T)
    assert dq[0] >= 0
    assert_close_up_to_sign(dq, np_dq_from_qt(q, t), dq_scale(l1(t)), k=4)
    assert_close(dqm.as_matrix(dq), T, mat_scale(l1(t)), k=4)
    # Batch and single element agree, and a -q input gives the same canonical output.
    batch = dqm.from_matrix(np.stack([T, dqm.as_matrix(-dq)]))
    assert_array_equal(batch[0], dq)
    assert_close(batch[1], dq, 1 + l1(t), k=16)


# ============================================================================ 6. broadcasting
def _m_dq(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    return random_dq_invertible(rng, shape, 10.0)


def _m_unit(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    return random_unit_dq(rng, shape, 100.0)


def _m_q(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    return random_quaternions(rng, shape)


def _m_v3(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    return rng.uniform(-100, 100, (*shape, 3))


def _m_dual(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    return rng.standard_normal((*shape, 2))


def _m_dvec(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    return rng.standard_normal((*shape, 3, 2))


def _m_T(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    return dqm.as_matrix(random_unit_dq(rng, shape, 100.0))


# name -> (function, [input makers], [core ndim of each input])
BROADCAST_FUNCS: dict[str, tuple[Callable[..., Any], list[Any], list[int]]] = {
    "multiply": (dqm.multiply, [_m_dq, _m_dq], [1, 1]),
    "conjugate": (dqm.conjugate, [_m_dq], [1]),
    "conjugate-dual": (lambda x: dqm.conjugate(x, "dual"), [_m_dq], [1]),
    "conjugate-both": (lambda x: dqm.conjugate(x, "both"), [_m_dq], [1]),
    "squared_norm": (dqm.squared_norm, [_m_dq], [1]),
    "norm": (dqm.norm, [_m_dq], [1]),
    "inverse": (dqm.inverse, [_m_dq], [1]),
    "normalize": (dqm.normalize, [_m_dq], [1]),
    "is_unit": (dqm.is_unit, [_m_unit], [1]),
    "scalar_part": (dqm.scalar_part, [_m_dq], [1]),
    "vector_part": (dqm.vector_part, [_m_dq], [1]),
    "from_scalar_vector": (dqm.from_scalar_vector, [_m_dual, _m_dvec], [1, 2]),
    "scale_dual": (dqm.scale_dual, [_m_dq, _m_dual], [1, 1]),
    "from_quaternions": (dqm.from_quaternions, [_m_q, _m_q], [1, 1]),
    "from_rotation_translation": (dqm.from_rotation_translation, [_m_q, _m_v3], [1, 1]),
    "from_rotation": (dqm.from_rotation, [_m_q], [1]),
    "from_translation": (dqm.from_translation, [_m_v3], [1]),
    "as_rotation_translation": (lambda x: np.concatenate(dqm.as_rotation_translation(x), -1), [_m_unit], [1]),
    "from_matrix": (dqm.from_matrix, [_m_T], [2]),
    "as_matrix": (dqm.as_matrix, [_m_unit], [1]),
    "transform_points": (dqm.transform_points, [_m_unit, _m_v3], [1, 1]),
}

UNARY_SHAPES = [(), (3,), (2, 3), (2, 1, 3)]
BINARY_SHAPES = [((), ()), ((), (3,)), ((3,), ()), ((2, 3), (3,)), ((2, 1, 3), (4, 1)), ((1, 4, 1), (2, 1, 3))]


def _broadcast_cases() -> Iterator[Any]:
    for name, (_f, makers, _c) in BROADCAST_FUNCS.items():
        shapes = UNARY_SHAPES if len(makers) == 1 else BINARY_SHAPES
        for s in shapes:
            shape_pair = (s,) if len(makers) == 1 else s
            yield pytest.param(name, shape_pair, id=f"{name}-{'-'.join(str(x) for x in shape_pair)}")


@pytest.mark.parametrize(("name", "shapes"), list(_broadcast_cases()))
def test_broadcasting_over_leading_axes(name: str, shapes: tuple[tuple[int, ...], ...]) -> None:
    f, makers, cores = BROADCAST_FUNCS[name]
    rng = np.random.default_rng(61)
    inputs = [make(rng, s) for make, s in zip(makers, shapes, strict=True)]
    batch = np.broadcast_shapes(*shapes)
    out = np.asarray(f(*inputs))
    assert out.shape[: len(batch)] == batch
    full = [np.broadcast_to(x, (*batch, *x.shape[x.ndim - c :])) for x, c in zip(inputs, cores, strict=True)]
    for idx in np.ndindex(*batch):
        single = np.asarray(f(*[x[idx] for x in full]))
        assert single.shape == out.shape[len(batch) :]
        if single.dtype == bool:
            assert_array_equal(out[idx], single)
        else:
            # einsum-based functions may sum in another order in a batch: 4 eps of the terms.
            assert_close(out[idx], single, 1 + np.abs(single).max(), k=4)


def test_identity_and_class_batch_shapes() -> None:
    for shape in UNARY_SHAPES:
        assert dqm.identity(shape).shape == (*shape, 8)
        assert DualQuaternion.identity(shape).shape == shape
        assert DualQuaternion(np.zeros((*shape, 8))).shape == shape


def test_transform_points_broadcasting() -> None:
    rng = np.random.default_rng(62)
    one = random_unit_dq(rng, (), 1000.0)
    many = random_unit_dq(rng, (4,), 1000.0)
    pts = rng.uniform(-1000, 1000, (5, 3))
    T_one, T_many = np_dqtomat(one), np_dqtomat(many)
    hom = np.concatenate([pts, np.ones((5, 1))], axis=-1)
    # One transform, many points.
    out = dqm.transform_points(one, pts)
    assert out.shape == (5, 3)
    assert_close(out, (hom @ T_one.T)[:, :3], 2001.0, k=16)
    # Many transforms and as many points, pairwise.
    out = dqm.transform_points(many, pts[:4])
    assert out.shape == (4, 3)
    assert_close(out, np.einsum("nij,nj->ni", T_many, hom[:4])[:, :3], 2001.0, k=16)
    # Every transform to every point: (M, 1, 8) x (N, 3) -> (M, N, 3).
    out = dqm.transform_points(many[:, None, :], pts)
    assert out.shape == (4, 5, 3)
    assert_close(out, np.einsum("mij,nj->mni", T_many, hom)[..., :3], 2001.0, k=16)
    cls = DualQuaternion(many[:, None, :]).transform_points(pts)
    assert_array_equal(cls, out)
    # Many transforms, one point.
    out = dqm.transform_points(many, pts[0])
    assert out.shape == (4, 3)
    assert_close(out, np.einsum("nij,j->ni", T_many, hom[0])[:, :3], 2001.0, k=16)


# ============================================================================ 7. bad input
BAD8 = np.ones(5)

SHAPE_ERRORS = [
    (lambda: dqm.multiply(BAD8, DQ1), "Expected `a` to have shape (..., 8), got (5,)."),
    (lambda: dqm.multiply(DQ1, BAD8), "Expected `b` to have shape (..., 8), got (5,)."),
    (
        lambda: dqm.multiply(np.ones((2, 8)), np.ones((3, 8))),
        "Expected `a` and `b` to have broadcastable batch shapes, got (2,) and (3,).",
    ),
    (lambda: dqm.conjugate(BAD8), "Expected `dq` to have shape (..., 8), got (5,)."),
    (lambda: dqm.conjugate(BAD8, "dual"), "Expected `dq` to have shape (..., 8), got (5,)."),
    (lambda: dqm.conjugate(BAD8, "both"), "Expected `dq` to have shape (..., 8), got (5,)."),
    (lambda: dqm.squared_norm(BAD8), "Expected `dq` to have shape (..., 8), got (5,)."),
    (lambda: dqm.norm(BAD8), "Expected `dq` to have shape (..., 8), got (5,)."),
    (lambda: dqm.inverse(BAD8), "Expected `dq` to have shape (..., 8), got (5,)."),
    (lambda: dqm.normalize(BAD8), "Expected `dq` to have shape (..., 8), got (5,)."),
    (lambda: dqm.is_unit(BAD8), "Expected `dq` to have shape (..., 8), got (5,)."),
    (lambda: dqm.scalar_part(BAD8), "Expected `dq` to have shape (..., 8), got (5,)."),
    (lambda: dqm.vector_part(np.ones((2, 8, 1))), "Expected `dq` to have shape (..., 8), got (2, 8, 1)."),
    (lambda: dqm.as_matrix(BAD8), "Expected `dq` to have shape (..., 8), got (5,)."),
    (lambda: dqm.as_rotation_translation(BAD8), "Expected `dq` to have shape (..., 8), got (5,)."),
    (lambda: dqm.transform_points(BAD8, [1, 2, 3]), "Expected `dq` to have shape (..., 8), got (5,)."),
    (lambda: dqm.transform_points(dqm.identity(), np.ones(4)), "Expected `points` to have shape (..., 3), got (4,)."),
    (
        lambda: dqm.transform_points(dqm.identity((2,)), np.ones((3, 3))),
        "Expected `dq` and `points` to have broadcastable batch shapes, got (2,) and (3,).",
    ),
    (lambda: dqm.scale_dual(DQ1, np.ones(3)), "Expected `x` to have shape (..., 2), got (3,)."),
    (lambda: dqm.scale_dual(BAD8, np.ones(2)), "Expected `dq` to have shape (..., 8), got (5,)."),
    (lambda: dqm.from_matrix(np.eye(3)), "Expected `T` to have shape (..., 4, 4), got (3, 3)."),
    (lambda: dqm.from_matrix(np.ones((2, 4, 3))), "Expected `T` to have shape (..., 4, 4), got (2, 4, 3)."),
    (
        lambda: dqm.from_rotation_translation(np.ones(3), np.ones(3)),
        "Expected `rotation` to have shape (..., 4), got (3,).",
    ),
    (
        lambda: dqm.from_rotation_translation([1, 0, 0, 0], np.ones(4)),
        "Expected `translation` to have shape (..., 3), got (4,).",
    ),
    (
        lambda: dqm.from_rotation_translation(np.tile([1.0, 0, 0, 0], (2, 1)), np.ones((3, 3))),
        "Expected `rotation` and `translation` to have broadcastable batch shapes, got (2,) and (3,).",
    ),
    (lambda: dqm.from_rotation(np.ones(5)), "Expected `rotation` to have shape (..., 4), got (5,)."),
    (lambda: dqm.from_translation(np.ones(2)), "Expected `translation` to have shape (..., 3), got (2,)."),
    (lambda: dqm.from_quaternions(np.ones(3), np.ones(4)), "Expected `real` to have shape (..., 4), got (3,)."),
    (lambda: dqm.from_quaternions(np.ones(4), np.ones(8)), "Expected `dual` to have shape (..., 4), got (8,)."),
    (
        lambda: dqm.from_scalar_vector(np.ones(3), np.ones((3, 2))),
        "Expected `scalar` to have shape (..., 2), got (3,).",
    ),
    (lambda: dqm.from_scalar_vector(np.ones(2), np.ones(3)), "Expected `vector` to have shape (..., 3, 2), got (3,)."),
    (lambda: DualQuaternion(BAD8), "Expected `dq` to have shape (..., 8), got (5,)."),
    (lambda: DualQuaternion(5.0), "Expected `dq` to have shape (..., 8), got ()."),
    (lambda: dqm.as_matrix(5.0), "Expected `dq` to have shape (..., 8), got ()."),
]


@pytest.mark.parametrize(("call", "message"), SHAPE_ERRORS, ids=[m for _, m in SHAPE_ERRORS])
def test_shape_errors(call: Callable[[], Any], message: str) -> None:
    with raises_exactly(ShapeError, message):
        call()


@pytest.mark.parametrize(
    ("call", "message"),
    [
        pytest.param(
            lambda: dqm.from_quaternions(np.ones((2, 4)), np.ones((3, 4))),
            "Expected `real` and `dual` to have broadcastable batch shapes, got (2,) and (3,).",
            id="from_quaternions",
        ),
        pytest.param(
            lambda: dqm.from_scalar_vector(np.ones((2, 2)), np.ones((3, 3, 2))),
            "Expected `scalar` and `vector` to have broadcastable batch shapes, got (2,) and (3,).",
            id="from_scalar_vector",
        ),
        pytest.param(
            lambda: dqm.scale_dual(np.ones((2, 8)), np.ones((3, 2))),
            "Expected `dq` and `x` to have broadcastable batch shapes, got (2,) and (3,).",
            id="scale_dual",
        ),
    ],
)
def test_batch_mismatch_is_shape_error(call: Callable[[], Any], message: str) -> None:
    with raises_exactly(ShapeError, message):
        call()


def test_operator_batch_mismatch_is_shape_error() -> None:
    with raises_exactly(ShapeError, "Expected `a` and `b` to have broadcastable batch shapes, got (2,) and (3,)."):
        DualQuaternion(np.ones((2, 8))) * DualQuaternion(np.ones((3, 8)))


def _nan_batch() -> np.ndarray:
    x = random_unit_dq(np.random.default_rng(71), (2, 3), 10.0)
    x[1, 2, 5] = np.inf
    x[1, 1, 0] = np.nan
    return x


def _T_batch_with(value: float, where: tuple[int, ...]) -> np.ndarray:
    T = np.stack([np.eye(4)] * 3)
    T[where] = value
    return T


NONFINITE_ERRORS = [
    (lambda: dqm.inverse(_nan_batch()), "`dq` contains NaN or inf at index (1, 1)."),
    (lambda: dqm.normalize(_nan_batch()), "`dq` contains NaN or inf at index (1, 1)."),
    (lambda: dqm.norm(_nan_batch()), "`dq` contains NaN or inf at index (1, 1)."),
    (lambda: dqm.as_matrix(_nan_batch()), "`dq` contains NaN or inf at index (1, 1)."),
    (lambda: dqm.as_rotation_translation(_nan_batch()), "`dq` contains NaN or inf at index (1, 1)."),
    (lambda: dqm.transform_points(_nan_batch(), [1, 2, 3]), "`dq` contains NaN or inf at index (1, 1)."),
    (lambda: DualQuaternion(_nan_batch()).as_matrix(), "`dq` contains NaN or inf at index (1, 1)."),
    (lambda: DualQuaternion(_nan_batch()).inverse(), "`dq` contains NaN or inf at index (1, 1)."),
    (lambda: dqm.inverse([1, 0, 0, 0, 0, np.inf, 0, 0]), "`dq` contains NaN or inf."),
    (lambda: dqm.normalize([np.nan] * 8), "`dq` contains NaN or inf."),
    (lambda: dqm.from_matrix(_T_batch_with(np.nan, (2, 0, 3))), "`T` contains NaN or inf at index (2,)."),
    (lambda: dqm.from_matrix(_T_batch_with(np.inf, (1, 3, 0))), "`T` contains NaN or inf at index (1,)."),
    (lambda: dqm.from_matrix(_T_batch_with(-np.inf, (1, 1, 1))), "`T` contains NaN or inf at index (1,)."),
    (
        lambda: dqm.from_rotation_translation([[1, 0, 0, 0], [np.nan, 0, 0, 0]], [0, 0, 0]),
        "`rotation` contains NaN or inf at index (1,).",
    ),
    (
        lambda: dqm.from_rotation_translation([1, 0, 0, 0], [[0, 0, 0], [0, 0, 0], [0, np.inf, 0]]),
        "`translation` contains NaN or inf at index (2,).",
    ),
    (lambda: dqm.from_translation([[0, 0, 0], [np.nan, 0, 0]]), "`translation` contains NaN or inf at index (1,)."),
]


@pytest.mark.parametrize(("call", "message"), NONFINITE_ERRORS, ids=[m for _, m in NONFINITE_ERRORS])
def test_nonfinite_errors(call: Callable[[], Any], message: str) -> None:
    with raises_exactly(NonFiniteError, message):
        call()


def test_nan_in_zero_real_part_is_reported_as_nan() -> None:
    """Finiteness is checked before norms: a NaN is never a "zero real part"."""
    x = np.zeros((2, 8))
    x[1, 4] = np.nan
    with raises_exactly(NonFiniteError, "`dq` contains NaN or inf at index (1,)."):
        dqm.inverse(x)
    with raises_exactly(NonFiniteError, "`dq` contains NaN or inf at index (1,)."):
        dqm.normalize(x)


def _reflection() -> np.ndarray:
    return homogeneous(np.diag([1.0, 1.0, -1.0]), [1, 2, 3])


def _scaled() -> np.ndarray:
    return homogeneous(1.001 * rotz(0.4), [1, 2, 3])


def _bottom() -> np.ndarray:
    T = homogeneous(rotz(0.4), [1, 2, 3])
    T[3, 0] = 0.1
    return T


def _corner() -> np.ndarray:
    T = homogeneous(rotz(0.4), [1, 2, 3])
    T[3, 3] = 2.0
    return T


NOT_RIGID = [
    (_reflection, "2"),  # R^T R = I but det R = -1
    (lambda: homogeneous(2 * np.eye(3), [0, 0, 0]), "7"),  # det 8
    (_scaled, "0.003"),  # det 1.001³ = 1.003003
    (lambda: homogeneous([[1, 0.01, 0], [0, 1, 0], [0, 0, 1]], [0, 0, 0]), "0.01"),  # shear
    (_bottom, "0.1"),
    (_corner, "1"),
]


@pytest.mark.parametrize(
    ("make", "err"), NOT_RIGID, ids=["reflection", "scale-2", "scale-1.001", "shear", "bottom", "T33"]
)
def test_not_rigid_transform(make: Callable[[], np.ndarray], err: str) -> None:
    T = make()
    with raises_exactly(
        NotRotationError, f"`T` is not a rigid transform: constraint error {err} exceeds the tolerance 1e-06."
    ):
        dqm.from_matrix(T)
    batch = np.stack([np.eye(4), np.eye(4), T, T])
    with raises_exactly(
        NotRotationError,
        f"`T` is not a rigid transform at index (2,): constraint error {err} exceeds the tolerance 1e-06.",
    ):
        dqm.from_matrix(batch)
    with raises_exactly(
        NotRotationError,
        f"`T` is not a rigid transform at index (1, 0): constraint error {err} exceeds the tolerance 1e-06.",
    ):
        DualQuaternion.from_matrix(batch.reshape(2, 2, 4, 4))


def test_from_matrix_tolerance() -> None:
    T = seed_T()
    T[:3, :3] *= 1 + 1e-8  # within the default tolerance: accepted, normalized
    dq = dqm.from_matrix(T)
    assert_close(np.linalg.norm(dq[:4]), 1.0, 1.0, k=2)
    T2 = seed_T()
    T2[:3, :3] *= 1 + 1e-5
    with pytest.raises(NotRotationError):
        dqm.from_matrix(T2)
    assert dqm.is_unit(dqm.from_matrix(T2, tol=1e-4))


NON_UNIT = np.array([[1.0, 0, 0, 0, 0, 0, 0, 0], [1.0, 2, 3, 4, 5, 6, 7, 8]])


@pytest.mark.parametrize(
    "call",
    [
        pytest.param(lambda x: dqm.as_matrix(x), id="as_matrix"),
        pytest.param(lambda x: dqm.transform_points(x, [1, 2, 3]), id="transform_points"),
        pytest.param(lambda x: dqm.as_rotation_translation(x), id="as_rotation_translation"),
        pytest.param(lambda x: DualQuaternion(x).as_matrix(), id="method-as_matrix"),
        pytest.param(lambda x: DualQuaternion(x).transform_points([1, 2, 3]), id="method-transform_points"),
        pytest.param(lambda x: DualQuaternion(x).as_rotation_translation(), id="method-as_rotation_translation"),
    ],
)
def test_not_unit(call: Callable[[np.ndarray], Any]) -> None:
    # | |q|² - 1 | = 29 dominates |q.q'| / |q'| = 70 / sqrt(174).
    with raises_exactly(
        NotUnitError, "`dq` is not a unit dual quaternion: constraint error 29 exceeds the tolerance 1e-06."
    ):
        call(NON_UNIT[1])
    with raises_exactly(
        NotUnitError,
        "`dq` is not a unit dual quaternion at index (1,): constraint error 29 exceeds the tolerance 1e-06.",
    ):
        call(NON_UNIT)
    off = np.array([1.0, 0, 0, 0, 0.5, 0, 0, 0])  # |q| = 1 but q.q' = 0.5, |q'| = 0.5
    with raises_exactly(
        NotUnitError, "`dq` is not a unit dual quaternion: constraint error 0.5 exceeds the tolerance 1e-06."
    ):
        call(off)


def test_unit_tolerance_argument() -> None:
    dq = dqm.from_translation([1.0, 2.0, 3.0]) * (1 + 1e-5)
    with raises_exactly(
        NotUnitError, "`dq` is not a unit dual quaternion: constraint error 2e-05 exceeds the tolerance 1e-06."
    ):
        dqm.as_matrix(dq)
    # Accepted with a wider tol, and not renormalized: t = 2 vec(q' q*) carries (1 + 1e-5)².
    assert_close(dqm.as_matrix(dq, tol=1e-4)[:3, 3], (1 + 1e-5) ** 2 * np.array([1.0, 2.0, 3.0]), 3.0, k=8)
    assert dqm.transform_points(dq, [0, 0, 0], tol=1e-4).shape == (3,)
    with raises_exactly(
        NotUnitError, "`rotation` is not a unit quaternion: constraint error 1 exceeds the tolerance 1e-06."
    ):
        dqm.from_rotation_translation([1, 1, 0, 0], [0, 0, 0])
    with raises_exactly(
        NotUnitError,
        "`rotation` is not a unit quaternion at index (1,): constraint error 0.21 exceeds the tolerance 1e-06.",
    ):
        dqm.from_rotation([[1, 0, 0, 0], [1.1, 0, 0, 0]])
    assert dqm.is_unit(dqm.from_rotation([1.1, 0, 0, 0], tol=0.3))


@pytest.mark.parametrize(
    "call",
    [
        pytest.param(dqm.inverse, id="inverse"),
        pytest.param(dqm.normalize, id="normalize"),
        pytest.param(dqm.norm, id="norm"),
        pytest.param(lambda x: DualQuaternion(x).inverse(), id="method-inverse"),
        pytest.param(lambda x: DualQuaternion(x).normalized(), id="method-normalized"),
        pytest.param(lambda x: DualQuaternion(x).norm(), id="method-norm"),
    ],
)
def test_zero_real_part(call: Callable[[np.ndarray], Any]) -> None:
    zero_real = np.array([0.0, 0, 0, 0, 1, 2, 3, 4])  # a nonzero dual part does not help
    with raises_exactly(ZeroNormError, "`dq` has zero real part."):
        call(zero_real)
    with raises_exactly(ZeroNormError, "`dq` has zero real part."):
        call(np.zeros(8))
    batch = np.stack([DQ1, DQ2, DQ1, zero_real]).reshape(2, 2, 8)
    with raises_exactly(ZeroNormError, "`dq` has zero real part at index (1, 1)."):
        call(batch)


def test_unknown_conjugate_kind() -> None:
    msg = "Expected `kind` to be 'quaternion', 'dual' or 'both', got 'real'."
    with raises_exactly(DualQuatError, msg):
        dqm.conjugate(DQ1, "real")
    with raises_exactly(DualQuatError, msg):
        DualQuaternion(DQ1).conj("real")


DTYPE_ERRORS = [
    (lambda: DualQuaternion(DQ1 * 1j), "Expected `dq` to be an array of real numbers, got dtype complex128."),
    (lambda: DualQuaternion(["a"] * 8), "Expected `dq` to be an array of real numbers, got dtype <U1."),
    (lambda: dqm.multiply(DQ1 * 1j, DQ1), "Expected `a` to be an array of real numbers, got dtype complex128."),
    (
        lambda: dqm.multiply(DQ1, DQ1.astype(np.complex64)),
        "Expected `b` to be an array of real numbers, got dtype complex64.",
    ),
    (lambda: dqm.conjugate(DQ1 * 1j), "Expected `dq` to be an array of real numbers, got dtype complex128."),
    (lambda: dqm.conjugate(DQ1 * 1j, "both"), "Expected `dq` to be an array of real numbers, got dtype complex128."),
    (lambda: dqm.as_matrix(DQ1 * 1j), "Expected `dq` to be an array of real numbers, got dtype complex128."),
    (lambda: dqm.inverse(DQ1 * 1j), "Expected `dq` to be an array of real numbers, got dtype complex128."),
    (lambda: dqm.is_unit(DQ1 * 1j), "Expected `dq` to be an array of real numbers, got dtype complex128."),
    (lambda: dqm.from_matrix(np.eye(4) * 1j), "Expected `T` to be an array of real numbers, got dtype complex128."),
    (
        lambda: dqm.transform_points(dqm.identity(), np.ones(3) * 1j),
        "Expected `points` to be an array of real numbers, got dtype complex128.",
    ),
    (
        lambda: dqm.from_rotation_translation([1, 0, 0, 0], np.ones(3) * 1j),
        "Expected `translation` to be an array of real numbers, got dtype complex128.",
    ),
    (lambda: dqm.from_matrix(np.full((4, 4), None)), "Expected `T` to be an array of real numbers, got dtype object."),
]


@pytest.mark.parametrize(("call", "message"), DTYPE_ERRORS, ids=[m for _, m in DTYPE_ERRORS])
def test_dtype_errors(call: Callable[[], Any], message: str) -> None:
    with raises_exactly(DualQuatError, message):
        call()


def test_error_classes_are_value_errors() -> None:
    for cls in (DualQuatError, ShapeError, NonFiniteError, NotUnitError, NotRotationError, ZeroNormError):
        assert issubclass(cls, ValueError)
        assert issubclass(cls, DualQuatError)


@pytest.mark.parametrize("size", [1e200, 1e-170, 1e-300])
def test_extreme_magnitudes(size: float) -> None:
    """|q|² over- or underflows for these sizes, yet q / |q|, q⁻¹ and |q| are representable."""
    u = random_unit_dq(np.random.default_rng(72), (4,), 10.0)
    x = u * size
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow / underflow warnings either
        normalized = dqm.normalize(x)
        inv = dqm.inverse(x)
        n = dqm.norm(x)
    assert_close(normalized, u, dq_scale(30.0), k=8)
    assert_close(inv * size, dqm.conjugate(u), dq_scale(30.0), k=8)
    assert_close(n[:, 0] / size, np.ones(4), 1.0, k=4)
    assert_close(n[:, 1] / size, np.zeros(4), 30.0, k=4)


# ============================================================================ 8. the class
def test_class_accepts_non_unit_values() -> None:
    d = DualQuaternion([1, 2, 3, 4, 5, 6, 7, 8])
    assert d.shape == ()
    assert d.ndim == 0
    assert d.dtype == np.float64
    assert not d.is_unit()
    assert_array_equal(np.asarray(d), DQ1)
    assert DualQuaternion(np.zeros(8, dtype=np.float32)).dtype == np.float32


def test_class_immutability() -> None:
    data = np.arange(16.0).reshape(2, 8)
    d = DualQuaternion(data)
    data[0, 0] = 99.0  # the constructor copied its input
    assert np.asarray(d)[0, 0] == 0.0
    as_list = [1.0, 2, 3, 4, 5, 6, 7, 8]
    d1 = DualQuaternion(as_list)
    as_list[0] = 99.0
    assert np.asarray(d1)[0] == 1.0
    arr = np.asarray(d)
    assert not arr.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        arr[0, 0] = 1.0
    with pytest.raises(AttributeError, match="DualQuaternion objects are immutable"):
        d.foo = 1
    with pytest.raises(AttributeError, match="DualQuaternion objects are immutable"):
        d._data = np.zeros((2, 8))
    with pytest.raises(AttributeError, match="DualQuaternion objects are immutable"):
        del d._data
    for part in (d[0], d.real, d.dual, -d, d * 2.0, d * d):
        assert not np.asarray(part).flags.writeable
    # A view of an external array (indexing a DualQuaternion) does not leak.
    src = np.arange(16.0).reshape(2, 8)
    view = DualQuaternion(src[0])
    src[0, 1] = -5.0
    assert np.asarray(view)[1] == 1.0
    # Asking for a copy gives a writeable one and leaves the object alone.
    c = np.array(d, copy=True)
    c[0, 0] = 42.0
    assert np.asarray(d)[0, 0] == 0.0


def test_class_copies_read_only_input() -> None:
    """A read-only input that owns its data can be made writeable again: it must be copied too."""
    data = np.arange(8.0)
    data.flags.writeable = False
    d = DualQuaternion(data)
    data.flags.writeable = True
    data[0] = 99.0
    assert np.asarray(d)[0] == 0.0
    # Nor can the array handed out by np.asarray be made writeable again.
    arr = np.asarray(d)
    with pytest.raises(ValueError):
        arr.flags.writeable = True


def test_class_indexing_len_shape_iteration() -> None:
    data = np.arange(48.0).reshape(2, 3, 8)
    d = DualQuaternion(data)
    assert d.shape == (2, 3)
    assert d.ndim == 2
    assert len(d) == 2
    assert d[1].shape == (3,)
    assert_array_equal(np.asarray(d[1]), data[1])
    assert d[1, 2].shape == ()
    assert_array_equal(np.asarray(d[1, 2]), data[1, 2])
    assert_array_equal(np.asarray(d[-1, -1]), data[-1, -1])
    assert_array_equal(np.asarray(d[:, 1]), data[:, 1])
    assert_array_equal(np.asarray(d[..., 0]), data[:, 0])
    assert_array_equal(np.asarray(d[np.array([True, False])]), data[[0]])
    assert_array_equal(np.asarray(d[[1, 0, 1]]), data[[1, 0, 1]])
    with pytest.raises(IndexError):
        d[1, 2, 0]  # too many indices: must not reach into the 8 components
    items = list(d)
    assert len(items) == 2
    assert all(isinstance(x, DualQuaternion) and x.shape == (3,) for x in items)
    assert_array_equal(np.asarray(items[1]), data[1])
    single = DualQuaternion(DQ1)
    with pytest.raises(TypeError, match=re.escape("len() of a single DualQuaternion")):
        len(single)
    with pytest.raises(IndexError, match="a single DualQuaternion cannot be indexed"):
        single[0]
    with pytest.raises(TypeError):
        iter(single).__next__()
    empty = DualQuaternion(np.zeros((0, 8)))
    assert len(empty) == 0 and list(empty) == []


def test_class_product_operators() -> None:
    rng = np.random.default_rng(81)
    a, b = random_dq_any(rng, (3,)), random_dq_any(rng, (3,))
    A, B = DualQuaternion(a), DualQuaternion(b)
    prod = A * B
    assert isinstance(prod, DualQuaternion)
    assert_array_equal(np.asarray(prod), _core.dqmul(a, b))
    # Real scalars on either side.
    for s in (2, 2.5, np.float64(-0.5), np.int32(3)):
        assert_array_equal(np.asarray(A * s), a * float(s))
        assert_array_equal(np.asarray(s * A), a * float(s))
    # Real arrays broadcast over the batch axes.
    w = np.array([1.0, -2.0, 0.5])
    assert_array_equal(np.asarray(A * w), a * w[:, None])
    assert_array_equal(np.asarray(w * A), a * w[:, None])
    w2 = np.array([[1.0], [3.0]])
    assert (A * w2).shape == (2, 3)
    assert_array_equal(np.asarray(A * w2), a[None] * w2[..., None])
    # Dual numbers on either side, as dual scalars (they commute).
    x = DualNumber(2.0, 3.0)
    as_dq = DualQuaternion([2.0, 0, 0, 0, 3.0, 0, 0, 0])
    for out in (A * x, x * A):
        assert isinstance(out, DualQuaternion)
        assert_array_equal(np.asarray(out), dqm.scale_dual(a, [2.0, 3.0]))
        assert_close(np.asarray(out), np.asarray(A * as_dq), product_scale(a, np.asarray(as_dq)))
        assert_close(np.asarray(out), np.asarray(as_dq * A), product_scale(a, np.asarray(as_dq)))
    xs = DualNumber([1.0, 2.0, 3.0], [0.5, -1.0, 0.0])
    out = xs * A
    assert out.shape == (3,)
    assert_array_equal(np.asarray(out), dqm.scale_dual(a, np.asarray(xs)))
    assert_array_equal(np.asarray(A * xs), np.asarray(out))
    # Things that are not a product.
    for other in ("x", Quaternion([1.0, 0, 0, 0]), None):
        with pytest.raises(TypeError):
            A * other
        with pytest.raises(TypeError):
            other * A


def test_class_sum_difference_negation_division() -> None:
    rng = np.random.default_rng(82)
    a, b = random_dq_any(rng, (2, 3)), random_dq_any(rng, (3,))
    A, B = DualQuaternion(a), DualQuaternion(b)
    assert_array_equal(np.asarray(A + B), a + b)
    assert_array_equal(np.asarray(A - B), a - b)
    assert_array_equal(np.asarray(-A), -a)
    assert +A is A
    assert_array_equal(np.asarray(A / 4.0), a / 4.0)
    assert_array_equal(np.asarray(A / np.array([1.0, 2.0])[:, None]), a / np.array([1.0, 2.0])[:, None, None])
    for bad in (1, 1.0, np.ones(8), DualNumber(1.0, 0.0)):
        with pytest.raises(TypeError):
            A + bad
        with pytest.raises(TypeError):
            A - bad
    with pytest.raises(TypeError):
        A / B
    with pytest.raises(TypeError):
        2.0 / A


def test_class_float32() -> None:
    rng = np.random.default_rng(83)
    a = random_dq_any(rng, (4,)).astype(np.float32)
    A = DualQuaternion(a)
    assert (A * A).dtype == np.float32
    assert A.conj().dtype == np.float32
    assert (-A).dtype == np.float32
    assert (A + A).dtype == np.float32


def test_every_function_keeps_float32() -> None:
    """float32 in -> float32 out, with the float64 values to float32 rounding."""
    rng = np.random.default_rng(86)
    T64 = random_transforms(rng, 20, 1000.0)
    u64 = dqm.from_matrix(T64)
    a64 = random_dq_invertible(rng, (20,), 10.0)
    p64 = rng.uniform(-1000, 1000, (20, 3))
    q64, t64 = u64[:, :4], T64[:, :3, 3]
    T, u, a, p, q, t = (x.astype(np.float32) for x in (T64, u64, a64, p64, q64, t64))
    # (name, function, float32 arguments, size of the rounded terms)
    cases: list[tuple[str, Callable[..., Any], tuple[np.ndarray, ...], Any]] = [
        ("multiply", dqm.multiply, (a, a), product_scale(a64, a64)),
        ("conjugate", dqm.conjugate, (a,), 0.0),
        ("squared_norm", dqm.squared_norm, (a,), 4 * (1 + l1(a64)) ** 2),
        ("norm", dqm.norm, (a,), 4 * (1 + l1(a64))),
        ("inverse", dqm.inverse, (a,), 64 * (1 + l1(a64))),
        ("normalize", dqm.normalize, (a,), 8 * _scale_normalize(a64)),
        ("scalar_part", dqm.scalar_part, (a,), 0.0),
        ("vector_part", dqm.vector_part, (a,), 0.0),
        ("scale_dual", dqm.scale_dual, (a, a[:, :2]), 4 * (1 + l1(a64)) ** 2),
        ("from_quaternions", dqm.from_quaternions, (q, q), 0.0),
        ("from_rotation_translation", dqm.from_rotation_translation, (q, t), dq_scale(4 * l1(t64))),
        ("from_rotation", dqm.from_rotation, (q,), 4.0),
        ("from_translation", dqm.from_translation, (t,), 1 + l1(t64)),
        ("from_matrix", dqm.from_matrix, (T,), dq_scale(4 * l1(t64))),
        ("as_matrix", dqm.as_matrix, (u,), mat_scale(4 * l1(t64))),
        (
            "as_rotation_translation",
            lambda x: np.concatenate(dqm.as_rotation_translation(x), -1),
            (u,),
            4 * (1 + l1(t64)),
        ),
        ("transform_points", dqm.transform_points, (u, p), 8 * (1 + l1(t64) + l1(p64))),
    ]
    for name, f, args32, scale in cases:
        out = np.asarray(f(*args32))
        assert out.dtype == np.float32, name
        expected = np.asarray(f(*as64(*args32)))  # the same (float32-representable) inputs in float64
        # float32 rounding of every operation: k eps32 * the size of the terms.
        assert_close(out, expected, scale, k=4, dtype=np.float32)
    assert dqm.is_unit(u).all()
    assert DualQuaternion(u).as_matrix().dtype == np.float32


def test_integer_input_is_promoted_to_float64() -> None:
    assert dqm.from_matrix(np.eye(4, dtype=np.int64)).dtype == np.float64
    assert dqm.from_translation(np.array([1, 2, 3], dtype=np.int16)).dtype == np.float64
    assert dqm.from_rotation_translation([1, 0, 0, 0], [1, 2, 3]).dtype == np.float64
    assert DualQuaternion(np.arange(8, dtype=np.int8)).dtype == np.float64
    assert dqm.transform_points(dqm.identity(), np.array([1, 2, 3], dtype=np.int16)).dtype == np.float64


def test_conjugate_kinds_keep_float32() -> None:
    a = DQ1.astype(np.float32)
    for kind in ("quaternion", "dual", "both"):
        out = dqm.conjugate(a, kind)
        assert out.dtype == np.float32
        assert_array_equal(out, dqm.conjugate(DQ1, kind))
        assert DualQuaternion(a).conj(kind).dtype == np.float32


def test_scaling_float32_by_python_number_keeps_float32() -> None:
    A = DualQuaternion(DQ1.astype(np.float32))
    for s in (2.0, 3):
        assert (A * s).dtype == np.float32
        assert (s * A).dtype == np.float32
        assert (A / s).dtype == np.float32
    assert_array_equal(np.asarray(A * 0.5), (DQ1 * 0.5).astype(np.float32))


def test_class_batch_mismatch_in_sums_and_scaling() -> None:
    A, B = DualQuaternion(np.ones((2, 8))), DualQuaternion(np.ones((3, 8)))
    with raises_exactly(ShapeError, "Expected `dq` and `other` to have broadcastable batch shapes, got (2,) and (3,)."):
        A + B
    with raises_exactly(ShapeError, "Expected `dq` and `other` to have broadcastable batch shapes, got (2,) and (3,)."):
        A - B
    with raises_exactly(
        ShapeError, "Expected `dq` and `scalar` to have broadcastable batch shapes, got (2,) and (3,)."
    ):
        A * np.ones(3)
    with raises_exactly(
        ShapeError, "Expected `dq` and `scalar` to have broadcastable batch shapes, got (2,) and (3,)."
    ):
        A / np.ones(3)


def test_class_repr_and_str() -> None:
    single = DualQuaternion(DQ1)
    assert repr(single).startswith("DualQuaternion(")
    assert repr(single) == "DualQuaternion([1., 2., 3., 4., 5., 6., 7., 8.])"
    batch = DualQuaternion(np.stack([DQ1, DQ2, DQ3, DQ1]).reshape(2, 2, 8))
    assert repr(batch).startswith("DualQuaternion([[[")
    lines = str(batch).split("\n")
    assert lines == [
        "(1 + 2i + 3j + 4k) + ε(5 + 6i + 7j + 8k)",
        "(2 + 1i + 4j + 7k) + ε(1 + 2i + 3j + 1k)",
        "(-40 + 10i + 0j + 20k) + ε(-96 + 29i + 12j + 73k)",
        "(1 + 2i + 3j + 4k) + ε(5 + 6i + 7j + 8k)",
    ]
    assert str(single) == lines[0]
    assert "\n" not in str(single)


def test_class_pickle() -> None:
    for value in (DualQuaternion(DQ1), DualQuaternion(random_dq_any(np.random.default_rng(84), (2, 3)))):
        back = pickle.loads(pickle.dumps(value))
        assert type(back) is DualQuaternion
        assert back.shape == value.shape
        assert_array_equal(np.asarray(back), np.asarray(value))
        assert not np.asarray(back).flags.writeable
        assert str(back) == str(value)
    f32 = pickle.loads(pickle.dumps(DualQuaternion(DQ1.astype(np.float32))))
    assert f32.dtype == np.float32


def test_class_methods_match_functions() -> None:
    rng = np.random.default_rng(85)
    u = random_unit_dq(rng, (4,), 100.0)
    U = DualQuaternion(u)
    assert_array_equal(np.asarray(U.conj()), dqm.conjugate(u))
    assert_array_equal(np.asarray(U.inverse()), dqm.inverse(u))
    assert_array_equal(np.asarray(U.normalized()), dqm.normalize(u))
    assert_array_equal(U.as_matrix(), dqm.as_matrix(u))
    assert_array_equal(U.is_unit(), dqm.is_unit(u))
    q, t = U.as_rotation_translation()
    q2, t2 = dqm.as_rotation_translation(u)
    assert_array_equal(np.asarray(q), q2)
    assert_array_equal(t, t2)
    assert_array_equal(np.asarray(U.real), u[:, :4])
    assert_array_equal(np.asarray(U.dual), u[:, 4:])
    # The functions take DualQuaternion objects too.
    assert_array_equal(dqm.multiply(U, U), dqm.multiply(u, u))
    assert_array_equal(dqm.as_matrix(U), dqm.as_matrix(u))
    assert_array_equal(dqm.transform_points(U, [1.0, 2.0, 3.0]), dqm.transform_points(u, [1.0, 2.0, 3.0]))
