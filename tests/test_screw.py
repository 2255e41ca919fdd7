"""Tests of dualquat.screw and the screw methods of DualQuaternion.

Layers: the seed's screw example to its printed digits and against the seed's own
script steps in plain NumPy; round trips (as_screw / from_screw, exp / log); Chasles
as a property test with the 4 x 4 matrix built by hand; the special cases (identity,
pure translation, θ near 0 and near π) with continuity on both sides; the dual angle
and Pluecker lines as values; cross-checks of exp / log against scipy.linalg.expm,
scipy's RigidTransform, an mpmath oracle and pytransform3d; bad input; broadcasting.

Tolerances: values of size 1 are compared to a few ulps (1e-14 or tighter); the dual
part and the translation scale with |t|, so their absolute tolerance is
``tol * (1 + |t|)``.  Looser tolerances are explained where they are used.
"""

from __future__ import annotations

import re
from typing import Any

import mpmath
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose, assert_array_equal
from scipy.linalg import expm
from scipy.spatial.transform import RigidTransform, Rotation

from dualquat import DualNumber, DualQuaternion, PlueckerLine, ScrewParameters, screw
from dualquat import dual_quaternion as dqm
from dualquat.errors import DualQuatError, NonFiniteError, NotUnitError, ShapeError

# -- oracles written in the test (plain NumPy, independent of the library) ------------


def rotx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def roty(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def rotz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def skew(v: np.ndarray) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def axis_angle_matrix(l: np.ndarray, theta: np.ndarray) -> np.ndarray:  # noqa: E741
    """Rodrigues: R = I + sin θ [l]x + (1 - cos θ) [l]x²."""
    K = skew(l)
    th = np.asarray(theta, dtype=float)[..., None, None]
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * (K @ K)


def chasles_matrix(theta: Any, d: Any, l: Any, c: Any) -> np.ndarray:  # noqa: E741
    """The 4 x 4 matrix of p -> R (p - c) + c + d l: rotate θ about the line (l through c), slide d along l."""
    l, c = np.asarray(l, dtype=float), np.asarray(c, dtype=float)  # noqa: E741
    R = axis_angle_matrix(l, theta)
    out = np.zeros((*R.shape[:-2], 4, 4))
    out[..., :3, :3] = R
    out[..., :3, 3] = c - np.einsum("...ij,...j->...i", R, c) + np.asarray(d, dtype=float)[..., None] * l
    out[..., 3, 3] = 1
    return out


def qmul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product of (..., 4) arrays, scalar first."""
    pw, pv = p[..., :1], p[..., 1:]
    qw, qv = q[..., :1], q[..., 1:]
    w = pw * qw - np.sum(pv * qv, axis=-1, keepdims=True)
    v = pw * qv + qw * pv + np.cross(pv, qv)
    return np.concatenate([w, v], axis=-1)


def dq_from_rt(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """q + ε ½ (0, t) q with q from scipy (w >= 0)."""
    q = Rotation.from_matrix(R).as_quat(scalar_first=True)
    q = np.where(q[..., :1] < 0, -q, q)
    t0 = np.concatenate([np.zeros((*np.shape(t)[:-1], 1)), t], axis=-1)
    return np.concatenate([q, 0.5 * qmul(t0, q)], axis=-1)


def translation(dq: np.ndarray) -> np.ndarray:
    """t = 2 vec(q' q*) of unit dual quaternions."""
    conj = dq[..., :4] * np.array([1.0, -1, -1, -1])
    return 2 * qmul(dq[..., 4:], conj)[..., 1:]


def from_screw_dual_trig(theta: Any, d: Any, l: Any, m: Any) -> np.ndarray:  # noqa: E741
    """cos(θ̂/2) + sin(θ̂/2) l̂ with the seed's dual-number trigonometry written out."""
    th, dd = np.asarray(theta, dtype=float), np.asarray(d, dtype=float)
    l, m = np.asarray(l, dtype=float), np.asarray(m, dtype=float)  # noqa: E741
    cos_r, cos_d = np.cos(th / 2), -(dd / 2) * np.sin(th / 2)  # cos((θ + εd)/2)
    sin_r, sin_d = np.sin(th / 2), (dd / 2) * np.cos(th / 2)  # sin((θ + εd)/2)
    real = np.concatenate([cos_r[..., None], sin_r[..., None] * l], axis=-1)
    dual = np.concatenate([cos_d[..., None], sin_r[..., None] * m + sin_d[..., None] * l], axis=-1)
    return np.concatenate([real, dual], axis=-1)


def se3_hat(xi: np.ndarray) -> np.ndarray:
    """The 4 x 4 se(3) matrix [[ω]x v; 0 0] of a twist (ω, v)."""
    out = np.zeros((*xi.shape[:-1], 4, 4))
    out[..., :3, :3] = skew(xi[..., :3])
    out[..., :3, 3] = xi[..., 3:]
    return out


def mp_exp(xi: np.ndarray) -> np.ndarray:
    """exp of a twist at 40 digits: cos(θ̂/2) + sin(θ̂/2) l̂, θ̂ = θ + ε ω.v/θ, l̂ = (ω + ε v) / θ̂."""
    with mpmath.workdps(40):
        w = [mpmath.mpf(float(x)) for x in xi[:3]]
        v = [mpmath.mpf(float(x)) for x in xi[3:]]
        th = mpmath.sqrt(sum(x * x for x in w))
        p = sum(a * b for a, b in zip(w, v, strict=True))
        s = mpmath.sin(th / 2) / th
        g = (th / 2 * mpmath.cos(th / 2) - mpmath.sin(th / 2)) / th**3
        out = [mpmath.cos(th / 2), *(s * x for x in w), -p / 2 * s]
        out += [s * b + p * g * a for a, b in zip(w, v, strict=True)]
        return np.array([float(x) for x in out])


def from_screw_each(theta: Any, d: Any, l: Any, m: Any) -> np.ndarray:  # noqa: E741
    """screw.from_screw called one element at a time (values only).

    Element by element, so that the value tests do not depend on from_screw's
    broadcasting (which has tests of its own).
    """
    th, dd = np.broadcast_arrays(np.asarray(theta, dtype=float), np.asarray(d, dtype=float))
    l, m = np.asarray(l, dtype=float), np.asarray(m, dtype=float)  # noqa: E741
    out = np.empty((*th.shape, 8))
    for idx in np.ndindex(th.shape):
        out[idx] = np.reshape(screw.from_screw(th[idx], dd[idx], l[idx], m[idx]), 8)
    return out


def random_transforms(rng: np.random.Generator, n: int, scale: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(R, t, dq) for n random rigid transforms with translations of size `scale`."""
    R = Rotation.random(n, rng=rng).as_matrix()
    t = rng.normal(size=(n, 3)) * scale
    return R, t, dq_from_rt(R, t)


def matrices(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.zeros((*R.shape[:-2], 4, 4))
    T[..., :3, :3], T[..., :3, 3], T[..., 3, 3] = R, t, 1
    return T


def assert_pm(got: Any, want: Any, rtol: float, scale: Any = 1.0) -> None:
    """got == ±want per element (q and -q are the same transform), to rtol * (1 + scale)."""
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    assert got.shape == want.shape
    sign = np.where(np.sum(got[..., :4] * want[..., :4], axis=-1, keepdims=True) < 0, -1.0, 1.0)
    err = np.max(np.abs(got - sign * want), axis=-1)
    bound = rtol * (1 + np.asarray(scale))
    assert np.all(err <= bound), float(np.max(err / bound))


def tnorm(t: np.ndarray) -> np.ndarray:
    return np.linalg.norm(t, axis=-1)


SCALES = pytest.mark.parametrize("scale", [1.0, 1000.0], ids=["m", "mm"])

# -- the seed's example ---------------------------------------------------------------

SEED_R = rotx(0.1) @ roty(-0.2) @ rotz(0.3)
SEED_t = np.array([100.0, 200.0, 300.0])
SEED_T = matrices(SEED_R, SEED_t)
SEED_LINE = "(0.98335 + 0.034271i + -0.10602j + 0.14357k) + ε(-12.6473 + 79.4277i + 96.2968j + 138.774k)"


def seed_script_screw() -> tuple[float, float, np.ndarray, np.ndarray, np.ndarray]:
    """The seed's MATLAB steps in NumPy: rotm2axang, d = axis' t, c = ..., m = cross(c, axis)."""
    rotvec = Rotation.from_matrix(SEED_R).as_rotvec()
    theta = float(np.linalg.norm(rotvec))
    axis = rotvec / theta
    d = float(axis @ SEED_t)
    c = 0.5 * (SEED_t - d * axis + 1 / np.tan(theta / 2) * np.cross(axis, SEED_t))
    m = np.cross(c, axis)
    return theta, d, axis, m, c


def test_seed_screw_parameters_equal_the_seed_script() -> None:
    theta, d, axis, m, c = seed_script_screw()
    sp = DualQuaternion.from_matrix(SEED_T).as_screw()
    assert isinstance(sp, ScrewParameters)
    assert_allclose(sp.theta, theta, rtol=1e-14)
    assert_allclose(sp.d, d, rtol=1e-14)
    assert_allclose(sp.l, axis, rtol=0, atol=1e-15)
    # c and m are of size ~1e3 and carry cot(θ/2) ~ 5.4: a few ulps of that.
    assert_allclose(sp.c, c, rtol=0, atol=1e-12)
    assert_allclose(sp.m, m, rtol=0, atol=1e-12)
    assert_allclose(screw.screw_parameters_from_matrix(SEED_T).m, m, rtol=0, atol=1e-12)


def test_seed_from_screw_prints_the_seed_line() -> None:
    theta, d, axis, m, _ = seed_script_screw()
    assert str(DualQuaternion.from_screw(theta, d, axis, m)) == SEED_LINE
    sp = DualQuaternion.from_matrix(SEED_T).as_screw()
    rebuilt = DualQuaternion.from_screw(sp.theta, sp.d, sp.l, sp.m)
    assert str(rebuilt) == SEED_LINE
    want = dqm.from_matrix(SEED_T)
    err = np.abs(np.reshape(np.asarray(rebuilt), 8) - want)
    assert np.all(err <= 1e-13 * np.abs(want).max()), err
    # and the seed's dual-number trigonometry written in the test gives the same
    assert_allclose(from_screw_dual_trig(theta, d, axis, m), want, rtol=0, atol=1e-13 * 300)


# -- from_screw broadcasting (bug) ----------------------------------------------------


def test_from_screw_single_element_has_shape_8() -> None:
    assert screw.from_screw(0.3, 0.5, [0, 0, 1.0], [0, -1.0, 0]).shape == (8,)
    assert DualQuaternion.from_screw(0.3, 0.5, [0, 0, 1.0], [0, -1.0, 0]).shape == ()


def test_from_screw_batch_of_n() -> None:
    rng = np.random.default_rng(11)
    _, _, dq = random_transforms(rng, 4, 1.0)
    sp = screw.screw_parameters(dq)
    got = screw.from_screw(sp.theta, sp.d, sp.l, sp.m)
    assert got.shape == (4, 8)
    assert_pm(got, dq, 1e-14, tnorm(translation(dq)))


def test_from_screw_batch_of_two_axes() -> None:
    rng = np.random.default_rng(12)
    _, _, dq = random_transforms(rng, 8, 1.0)
    dq = dq.reshape(2, 4, 8)
    sp = screw.screw_parameters(dq)
    got = screw.from_screw(sp.theta, sp.d, sp.l, sp.m)
    assert got.shape == (2, 4, 8)


def test_from_screw_rejects_nan_theta_and_d() -> None:
    with pytest.raises(NonFiniteError, match="`theta` contains NaN or inf"):
        screw.from_screw(np.nan, 0.0, [0, 0, 1.0], [0, 0, 0.0])
    with pytest.raises(NonFiniteError, match="`d` contains NaN or inf"):
        screw.from_screw(0.1, np.inf, [0, 0, 1.0], [0, 0, 0.0])


# -- round trips ------------------------------------------------------------------------


@SCALES
def test_as_screw_from_screw_round_trip(scale: float) -> None:
    rng = np.random.default_rng(1)
    _, t, dq = random_transforms(rng, 200, scale)
    sp = screw.screw_parameters(dq)
    rebuilt = from_screw_each(sp.theta, sp.d, sp.l, sp.m)
    assert_pm(rebuilt, dq, 1e-14, tnorm(t))
    # the dual-number trigonometry written out in the test gives the same
    assert_pm(from_screw_dual_trig(sp.theta, sp.d, sp.l, sp.m), dq, 1e-14, tnorm(t))
    # and the wrapper
    one = DualQuaternion(dq[3]).as_screw()
    assert_pm(np.reshape(np.asarray(DualQuaternion.from_screw(*one[:4])), 8), dq[3], 1e-14, tnorm(t[3]))


def test_from_screw_of_given_parameters_is_the_seed_formula() -> None:
    rng = np.random.default_rng(2)
    theta = rng.uniform(-4, 4, 50)
    d = rng.normal(size=50) * 10
    raw = rng.normal(size=(50, 3))
    l = raw / tnorm(raw)[:, None]  # noqa: E741
    c = rng.normal(size=(50, 3)) * 10
    m = np.cross(c, l)
    got = from_screw_each(theta, d, l, m)
    assert_allclose(got, from_screw_dual_trig(theta, d, l, m), rtol=0, atol=1e-14 * 40)
    assert_allclose(dqm.norm(got)[..., 0], 1, rtol=0, atol=1e-15)
    assert_allclose(dqm.norm(got)[..., 1], 0, rtol=0, atol=1e-13)


# -- Chasles ----------------------------------------------------------------------------


@SCALES
def test_chasles_on_random_transforms(scale: float) -> None:
    rng = np.random.default_rng(3)
    R, t, dq = random_transforms(rng, 300, scale)
    T = matrices(R, t)
    sp = DualQuaternion(dq).as_screw()
    cn = tnorm(sp.c)
    # p -> R (p - c) + c + d l rounds to ~eps (|c| + |t|), and |c| ~ |t| / θ can exceed |t|
    size = 1 + cn + tnorm(t)
    err = np.max(np.abs(chasles_matrix(sp.theta, sp.d, sp.l, sp.c) - T), axis=(-2, -1))
    assert np.all(err <= 4e-15 * size), float(np.max(err / size))
    assert np.all((sp.theta >= 0) & (sp.theta <= np.pi))
    assert_allclose(tnorm(sp.l), 1, rtol=0, atol=1e-15)
    # c is the point of the axis nearest the origin: c . l = 0, and m = c x l
    assert np.all(np.abs(np.einsum("...i,...i", sp.c, sp.l)) <= 1e-14 * (1 + cn))
    assert_array_equal(sp.m, np.cross(sp.c, sp.l))
    err = np.max(np.abs(np.cross(sp.l, sp.m) - sp.c), axis=-1)
    assert np.all(err <= 1e-14 * (1 + cn))
    err = np.abs(sp.d - np.einsum("...i,...i", sp.l, t))
    assert np.all(err <= 4e-15 * (1 + tnorm(t)))
    # the axis is fixed by T up to the slide: T c = c + d l
    Tc = np.einsum("...ij,...j->...i", R, sp.c) + t
    err = np.max(np.abs(Tc - (sp.c + sp.d[:, None] * sp.l)), axis=-1)
    assert np.all(err <= 4e-15 * size)


_unit_vec = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3).filter(lambda v: 0.1 < np.linalg.norm(v))


@settings(max_examples=60, derandomize=True, deadline=None)
@given(
    axis=_unit_vec,
    theta=st.floats(1e-6, np.pi - 1e-6),
    d=st.floats(-100, 100, allow_nan=False),
    point=st.tuples(*[st.floats(-100, 100, allow_nan=False)] * 3),
)
def test_chasles_screw_built_by_hand_is_recovered(axis: Any, theta: float, d: float, point: Any) -> None:
    l = np.asarray(axis) / np.linalg.norm(axis)  # noqa: E741
    p = np.asarray(point)
    c = p - (p @ l) * l  # the axis point nearest the origin
    T = chasles_matrix(theta, d, l, c)
    sp = screw.screw_parameters_from_matrix(T)
    scale = 1 + np.linalg.norm(T[:3, 3]) + np.linalg.norm(c)
    assert_allclose(sp.theta, theta, rtol=1e-12, atol=1e-15)
    # the axis comes from q_v = sin(θ/2) l, known to ~eps: l to ~eps / θ, d = l . t to ~eps |t| / θ
    assert_allclose(sp.l, l, rtol=0, atol=4e-15 / theta)
    assert_allclose(sp.d, d, rtol=0, atol=4e-15 * scale / theta)
    # c carries cot(θ/2) ~ 2 / θ times l x t: its conditioning is ~ |t| / θ²
    assert_allclose(sp.c, c, rtol=0, atol=8e-15 * scale / theta**2)


# -- special cases ----------------------------------------------------------------------


@SCALES
def test_pure_translation(scale: float) -> None:
    t = np.array([1.0, -2.0, 3.0]) * scale
    sp = DualQuaternion.from_translation(t).as_screw()
    assert sp.theta == 0
    assert_allclose(sp.l, t / np.linalg.norm(t), rtol=0, atol=1e-16)
    assert_allclose(sp.d, np.linalg.norm(t), rtol=1e-15)
    assert_array_equal(sp.m, 0)
    assert_array_equal(sp.c, 0)
    assert_allclose(screw.log(dqm.from_translation(t)), [0, 0, 0, *t], rtol=1e-15, atol=0)
    assert_allclose(np.reshape(screw.from_screw(sp.theta, sp.d, sp.l, sp.m), 8), dqm.from_translation(t), rtol=1e-15)


def test_identity() -> None:
    sp = DualQuaternion.identity().as_screw()
    assert sp.theta == 0 and sp.d == 0
    assert_array_equal(sp.l, [0, 0, 1])  # MATLAB's rotm2axang convention
    assert_array_equal(sp.m, 0)
    assert_array_equal(sp.c, 0)
    assert_array_equal(screw.log(dqm.identity()), np.zeros(6))
    assert_array_equal(screw.exp(np.zeros(6)), dqm.identity())
    assert_array_equal(np.reshape(screw.from_screw(0.0, 0.0, [0, 0, 1.0], [0, 0, 0.0]), 8), dqm.identity())


L0 = np.array([2.0, -1.0, 2.0]) / 3
C0 = np.array([1.0, 2.0, 0.0])  # C0 . L0 == 0
M0 = np.cross(C0, L0)
D0 = 0.7


@pytest.mark.parametrize("theta", [1e-8, 1e-12])
def test_theta_near_zero_both_sides(theta: float) -> None:
    thetas = np.array([-theta, 0.0, theta])
    T = chasles_matrix(thetas, D0, np.tile(L0, (3, 1)), np.tile(C0, (3, 1)))
    dq = dqm.from_matrix(T)
    # the transform is continuous through θ = 0 (dq differs by ~θ |c|)
    assert np.max(np.abs(dq - dq[1])) <= 10 * theta
    sp = screw.screw_parameters(dq)
    # θ, d, l are continuous (l and d flip sign with the rotation for θ < 0: the same screw)
    assert_allclose(sp.theta, [theta, 0, theta], rtol=1e-15, atol=0)
    assert_allclose(sp.d, [-D0, D0, D0], rtol=0, atol=1e-15)
    assert_allclose(sp.l, [-L0, L0, L0], rtol=0, atol=1e-15)
    # c and m are defined for θ > 0 but ill-conditioned: the perpendicular part of t is
    # of size θ |c| and is known to eps |t|, so c carries a relative error ~ eps / θ.
    assert_allclose(sp.c[[0, 2]], [C0, C0], rtol=0, atol=10 * 2.2e-16 / theta)
    # at θ = 0 exactly every parallel line is an axis: the documented choice is the one
    # through the origin (the limit c does not exist for a general screw family)
    assert_array_equal(sp.c[1], 0)
    assert_array_equal(sp.m[1], 0)
    # reconstruction is to full precision on both sides and at 0
    assert_pm(from_screw_each(sp.theta, sp.d, sp.l, sp.m), dq, 1e-15, 2)
    # the twist is continuous through θ = 0: (θ l, d l + θ m)
    xi = screw.log(dq)
    want = np.concatenate([thetas[:, None] * L0, D0 * L0 + thetas[:, None] * M0], axis=-1)
    assert_allclose(xi, want, rtol=0, atol=1e-15)
    assert_pm(screw.exp(xi), dq, 1e-15, 2)


def test_theta_near_zero_series_keeps_digits() -> None:
    """θ = 1e-10 from a quaternion: the angle and axis come out to full relative precision."""
    for theta in [1e-10, 1e-12, 1e-15]:
        q = np.array([np.cos(theta / 2), *(np.sin(theta / 2) * L0)])
        dq = dqm.from_rotation_translation(q, [0.3, -0.2, 0.1])
        sp = screw.screw_parameters(dq)
        assert_allclose(sp.theta, theta, rtol=1e-15)
        assert_allclose(sp.l, L0, rtol=0, atol=1e-15)
        assert_allclose(screw.log(dq)[:3], theta * L0, rtol=1e-15, atol=0)


@pytest.mark.parametrize("delta", [1e-9, 1e-12])
def test_theta_near_pi_both_sides(delta: float) -> None:
    thetas = np.array([np.pi - delta, np.pi, np.pi + delta])
    # rotation about the fixed axis (L0 through C0), built as a matrix and as a screw
    T = chasles_matrix(thetas, D0, np.tile(L0, (3, 1)), np.tile(C0, (3, 1)))
    dq = dqm.from_matrix(T)
    by_screw = from_screw_dual_trig(thetas, D0, np.tile(L0, (3, 1)), np.tile(M0, (3, 1)))
    assert_pm(by_screw, dq, 1e-14, 3)
    # the dual quaternion built from the screw is continuous through π
    assert np.max(np.abs(by_screw - by_screw[1])) <= 10 * delta
    sp = screw.screw_parameters(by_screw)
    assert np.all(sp.theta <= np.pi)
    # a few ulps of π (4.4e-16 each): π ± δ is itself rounded
    assert_allclose(sp.theta, [np.pi - delta, np.pi, np.pi - delta], rtol=0, atol=2e-15)
    # below π: (θ, d, l, m); above π the w >= 0 representative is (2π - θ, -d, -l, -m)
    assert_allclose(sp.d[0], D0, rtol=0, atol=1e-15)
    assert_allclose(sp.l[0], L0, rtol=0, atol=1e-15)
    assert_allclose(sp.m[0], M0, rtol=0, atol=1e-14)
    assert_allclose(sp.d[2], -D0, rtol=0, atol=1e-15)
    assert_allclose(sp.l[2], -L0, rtol=0, atol=1e-15)
    assert_allclose(sp.m[2], -M0, rtol=0, atol=1e-14)
    # at π either is legitimate
    sign = np.sign(sp.d[1])
    assert_allclose([sp.d[1], *sp.l[1], *sp.m[1]], sign * np.array([D0, *L0, *M0]), rtol=0, atol=1e-14)
    # the axis point does not depend on the sign
    assert_allclose(sp.c, np.tile(C0, (3, 1)), rtol=0, atol=1e-14)
    # and the rebuilt dual quaternion is the same transform on both sides
    assert_pm(from_screw_each(sp.theta, sp.d, sp.l, sp.m), by_screw, 1e-15, 3)


def test_theta_exactly_pi_with_either_sign_of_zero_w() -> None:
    q = np.array([0.0, 0.0, 0.6, 0.8])
    t = np.array([1.0, 2.0, 3.0])
    dq = dqm.from_rotation_translation(q, t)
    for x in (dq, -dq):
        sp = screw.screw_parameters(x)
        assert sp.theta == np.pi
        sign = np.sign(sp.l[2])
        assert_allclose(sp.l, sign * q[1:], rtol=0, atol=1e-16)
        assert_allclose(sp.d, sign * (q[1:] @ t), rtol=1e-15)
        assert_allclose(chasles_matrix(sp.theta, sp.d, sp.l, sp.c), dqm.as_matrix(dq), rtol=0, atol=1e-15 * 4)


def test_log_of_minus_dq_at_theta_exactly_pi() -> None:
    dq = dqm.from_rotation_translation([0.0, 0.0, 0.6, 0.8], [1.0, 2.0, 3.0])
    assert_allclose(screw.log(-dq), screw.log(dq), rtol=0, atol=1e-15)


# -- dual angle, Pluecker lines ---------------------------------------------------------


def test_dual_angle_and_screw_axis_are_values() -> None:
    rng = np.random.default_rng(4)
    _, _, dq = random_transforms(rng, 6, 5.0)
    x = DualQuaternion(dq.reshape(2, 3, 8))
    sp = x.as_screw()
    da = x.dual_angle()
    assert isinstance(da, DualNumber)
    assert da.shape == (2, 3)
    assert_array_equal(da.real, sp.theta)
    assert_array_equal(da.dual, sp.d)
    assert_array_equal(screw.dual_angle(dq.reshape(2, 3, 8)), np.stack([sp.theta, sp.d], axis=-1))
    ax = x.screw_axis()
    assert isinstance(ax, PlueckerLine)
    assert ax.shape == (2, 3)
    assert_array_equal(ax.direction, sp.l)
    assert_array_equal(ax.moment, sp.m)
    assert_array_equal(np.asarray(ax), screw.screw_axis(dq.reshape(2, 3, 8)))
    assert_allclose(ax.point(), sp.c, rtol=0, atol=1e-13 * (1 + tnorm(sp.c).max()))
    single = DualQuaternion.from_matrix(SEED_T)
    assert str(single.dual_angle()) == "0.3655 + 139.1837ε"
    assert str(single.screw_axis()) == "(0.18858, -0.58338, 0.79001) + ε(366.0424, 749.5455, 466.1253)"


@SCALES
def test_transform_lines_formula_sandwich_and_point_direction(scale: float) -> None:
    rng = np.random.default_rng(5)
    R, t, dq = random_transforms(rng, 40, scale)
    p = rng.normal(size=(40, 3)) * scale
    v = rng.normal(size=(40, 3))
    line = screw.line_from_point_direction(p, v)
    lv, mv = line[..., 0], line[..., 1]
    got = screw.transform_lines(dq, line)
    assert got.shape == (40, 3, 2)
    Rl = np.einsum("...ij,...j->...i", R, lv)
    Rm = np.einsum("...ij,...j->...i", R, mv)
    tol = 1e-14 * (1 + scale) ** 2  # the moment is of size |p| |l| + |t| |l|
    assert_allclose(got[..., 0], Rl, rtol=0, atol=1e-15)
    assert_allclose(got[..., 1], Rm + np.cross(t, Rl), rtol=0, atol=tol)
    # the dual-quaternion sandwich dq l̂ dq* with l̂ = (0, l) + ε (0, m)
    L = DualQuaternion(np.concatenate([np.zeros((40, 1)), lv, np.zeros((40, 1)), mv], axis=-1))
    X = DualQuaternion(dq)
    sandwich = np.asarray(X * L * X.conj())
    assert_allclose(sandwich[..., [0, 4]], 0, rtol=0, atol=tol)
    assert_allclose(sandwich[..., 1:4], got[..., 0], rtol=0, atol=1e-15)
    assert_allclose(sandwich[..., 5:8], got[..., 1], rtol=0, atol=tol)
    # the line through p along v goes to the line through T p along R v
    Tp = np.einsum("...ij,...j->...i", R, p) + t
    want = screw.line_from_point_direction(Tp, np.einsum("...ij,...j->...i", R, v))
    assert_allclose(got, want, rtol=0, atol=tol)
    # the wrapper takes a PlueckerLine and returns one
    moved = X.transform_lines(PlueckerLine(line))
    assert isinstance(moved, PlueckerLine)
    assert_array_equal(np.asarray(moved), got)


def test_transform_lines_broadcasts() -> None:
    rng = np.random.default_rng(6)
    _, _, dq = random_transforms(rng, 4, 1.0)
    line = screw.line_from_point_direction(rng.normal(size=(5, 3)), rng.normal(size=(5, 3)))
    out = screw.transform_lines(dq[:, None], line)
    assert out.shape == (4, 5, 3, 2)
    assert_allclose(out[2, 3], screw.transform_lines(dq[2], line[3]), rtol=0, atol=0)
    assert screw.transform_lines(dq[0], line).shape == (5, 3, 2)


def test_line_from_point_direction_and_line_point_round_trip() -> None:
    rng = np.random.default_rng(7)
    p = rng.normal(size=(20, 3)) * 10
    v = rng.normal(size=(20, 3)) * 3
    line = screw.line_from_point_direction(p, v)
    lv = v / tnorm(v)[:, None]
    assert_allclose(line[..., 0], lv, rtol=0, atol=1e-16)
    assert_allclose(line[..., 1], np.cross(p, lv), rtol=0, atol=1e-14)
    foot = p - np.einsum("...i,...i", p, lv)[:, None] * lv
    assert_allclose(screw.line_point(line), foot, rtol=0, atol=1e-14)
    again = screw.line_from_point_direction(screw.line_point(line), line[..., 0])
    assert_allclose(again, line, rtol=0, atol=1e-14)
    # every point of the line gives the same line
    assert_allclose(screw.line_from_point_direction(p + 2.5 * v, v), line, rtol=0, atol=1e-13)


def test_pluecker_line_class() -> None:
    line = PlueckerLine.from_point_direction([1.0, 2.0, 0.0], [0.0, 0.0, 2.0])
    assert line.shape == ()
    assert_array_equal(line.direction, [0, 0, 1])
    assert_array_equal(line.moment, [2, -1, 0])
    assert_array_equal(line.point(), [1, 2, 0])
    assert str(line) == "(0, 0, 1) + ε(2, -1, 0)"
    assert np.asarray(line).shape == (3, 2)
    same = PlueckerLine.from_direction_moment([0, 0, 1.0], [2.0, -1.0, 0])
    assert_array_equal(np.asarray(same), np.asarray(line))
    batch = PlueckerLine.from_point_direction([[1.0, 2.0, 0.0], [0.0, 0.0, 0.0]], [0.0, 0.0, 2.0])
    assert batch.shape == (2,) and len(batch) == 2
    assert str(batch) == "(0, 0, 1) + ε(2, -1, 0)\n(0, 0, 1) + ε(0, 0, 0)"
    assert_array_equal(np.asarray(batch[1]), [[0, 0], [0, 0], [1, 0]])
    with pytest.raises(AttributeError):
        line.foo = 1  # type: ignore[attr-defined]
    with pytest.raises(DualQuatError, match=re.escape("Expected `l` to be a unit direction, got length 2.")):
        PlueckerLine.from_direction_moment([0, 0, 2.0], [0, 0, 0.0])


# -- exp / log ---------------------------------------------------------------------------


def random_twists(rng: np.random.Generator, n: int, max_angle: float, scale: float) -> np.ndarray:
    w = rng.normal(size=(n, 3))
    w *= (rng.uniform(0, max_angle, n) / tnorm(w))[:, None]
    return np.concatenate([w, rng.normal(size=(n, 3)) * scale], axis=-1)


@SCALES
def test_exp_log_round_trip_random(scale: float) -> None:
    rng = np.random.default_rng(8)
    _, t, dq = random_transforms(rng, 300, scale)
    assert_pm(screw.exp(screw.log(dq)), dq, 1e-14, tnorm(t))
    assert_pm(screw.exp(screw.log(-dq)), dq, 1e-14, tnorm(t))
    assert_array_equal(screw.log(-dq), screw.log(dq))  # w < 0 is flipped before anything else


@SCALES
def test_log_exp_round_trip_below_pi(scale: float) -> None:
    rng = np.random.default_rng(9)
    xi = random_twists(rng, 300, np.pi - 1e-6, scale)
    # ω near π: v is recovered through 1 / s(θ) ~ π / 2 and θ through atan2: a few ulps
    assert_allclose(screw.log(screw.exp(xi)), xi, rtol=0, atol=1e-14 * (1 + scale))
    X = DualQuaternion.exp(xi)
    assert isinstance(X, DualQuaternion) and X.shape == (300,)
    assert_allclose(X.log(), xi, rtol=0, atol=1e-14 * (1 + scale))


def special_dqs() -> dict[str, np.ndarray]:
    t = np.array([0.3, -1.2, 2.0])
    out = {"identity": dqm.identity(), "translation": dqm.from_translation(t)}
    for name, theta in [("1e-10", 1e-10), ("pi-1e-12", np.pi - 1e-12), ("pi", np.pi)]:
        q = np.array([np.cos(theta / 2), *(np.sin(theta / 2) * L0)])
        if theta == np.pi:
            q[0] = 0.0
        out[name] = dqm.from_rotation_translation(q, t)
    return out


@pytest.mark.parametrize("name", ["identity", "translation", "1e-10", "pi-1e-12", "pi"])
def test_exp_log_at_special_cases(name: str) -> None:
    dq = special_dqs()[name]
    xi = screw.log(dq)
    assert tnorm(xi[:3]) <= np.pi
    assert_pm(screw.exp(xi), dq, 1e-15, 3)
    assert_pm(screw.exp(screw.log(-dq)), dq, 1e-15, 3)
    assert_allclose(dqm.as_matrix(screw.exp(xi)), expm(se3_hat(xi)), rtol=0, atol=1e-14 * 3)


@pytest.mark.parametrize("theta", [0.0, 1e-10, 1e-5, 1e-3, 0.1, 1 - 1e-12, 1.0, 1 + 1e-12, 2.0, 3.0, np.pi, 5.0])
def test_exp_matches_expm_and_mpmath(theta: float) -> None:
    rng = np.random.default_rng(int(theta * 1e6) % 2**32)
    for scale in (1.0, 100.0):
        w = rng.normal(size=3)
        w *= theta / np.linalg.norm(w)
        xi = np.concatenate([w, rng.normal(size=3) * scale])
        got = screw.exp(xi)
        assert_allclose(dqm.as_matrix(got), expm(se3_hat(xi)), rtol=0, atol=1e-14 * (1 + scale))
        assert_allclose(got, mp_exp(xi) if theta > 0 else dqm.from_translation(xi[3:]), rtol=0, atol=4e-16 * scale)


def test_exp_twist_series_boundary_is_continuous() -> None:
    """The kernel switches from the Taylor series of g to the closed form at θ = 1."""
    rng = np.random.default_rng(10)
    for _ in range(5):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        v = rng.normal(size=3) * 10
        h = 1e-12
        xs = np.array([np.concatenate([th * u, v]) for th in (1 - h, 1.0, 1 + h)])
        e = screw.exp(xs)
        # a jump between the two formulas would show in the second difference
        assert np.max(np.abs(e[0] - 2 * e[1] + e[2])) <= 4e-15 * 10
        for k in range(3):
            assert_allclose(e[k], mp_exp(xs[k]), rtol=0, atol=4e-16 * 10)
        assert_allclose(screw.log(e), xs, rtol=0, atol=1e-14 * 10)


def test_exp_matches_scipy_rigid_transform() -> None:
    # scipy's from_exp_coords loses digits near θ ~ 1e-3 (its small-angle switch);
    # it is compared on angles where it is accurate, and expm covers the rest above.
    rng = np.random.default_rng(13)
    xi = random_twists(rng, 200, 3.0, 10.0)
    xi = xi[tnorm(xi[:, :3]) > 0.1]
    want = RigidTransform.from_exp_coords(xi).as_matrix()
    assert_allclose(dqm.as_matrix(screw.exp(xi)), want, rtol=0, atol=1e-13)  # |v| <= ~40
    # |v| <= ~40 here: 1e-13 is a few ulps of the translation
    assert_allclose(screw.log(screw.exp(xi)), RigidTransform.from_matrix(want).as_exp_coords(), rtol=0, atol=1e-13)


def test_exp_log_match_pytransform3d() -> None:
    pt = pytest.importorskip("pytransform3d.transformations")
    # its exponential coordinates are S θ = (ω θ, v θ), rotation first, as ours
    assert "first 3 components are related to" in pt.exponential_coordinates_from_transform.__doc__
    rng = np.random.default_rng(14)
    xi = random_twists(rng, 30, 3.0, 5.0)
    for x in xi:
        T = pt.transform_from_exponential_coordinates(x)
        assert_allclose(dqm.as_matrix(screw.exp(x)), T, rtol=0, atol=3e-14)
        assert_allclose(screw.log(dqm.from_matrix(T)), pt.exponential_coordinates_from_transform(T), atol=3e-14)
        assert_pm(screw.exp(x), pt.dual_quaternion_from_transform(T), 1e-14, 10)


def test_log_is_the_screw_parameters() -> None:
    """ξ = (θ l, d l + θ m)."""
    rng = np.random.default_rng(15)
    _, t, dq = random_transforms(rng, 100, 10.0)
    sp = screw.screw_parameters(dq)
    want = np.concatenate([sp.theta[:, None] * sp.l, sp.d[:, None] * sp.l + sp.theta[:, None] * sp.m], axis=-1)
    err = np.max(np.abs(screw.log(dq) - want), axis=-1)
    assert np.all(err <= 1e-14 * (1 + tnorm(t))), err


# -- bad input ---------------------------------------------------------------------------


def test_non_unit_input_is_rejected() -> None:
    bad = np.array([1.0, 0, 0, 0.1, 0, 0, 0, 0])
    for f in (screw.screw_parameters, screw.log, screw.dual_angle, screw.screw_axis):
        with pytest.raises(NotUnitError, match=r"`dq` is not a unit dual quaternion: constraint error 0.01 exceeds"):
            f(bad)
    batch = np.stack([dqm.identity(), dqm.identity(), bad])
    with pytest.raises(NotUnitError, match=re.escape("`dq` is not a unit dual quaternion at index (2,)")):
        screw.log(batch)
    # q . q' != 0 is not unit either
    with pytest.raises(NotUnitError):
        DualQuaternion([1.0, 0, 0, 0, 0.5, 0, 0, 0]).as_screw()
    with pytest.raises(NotUnitError):
        screw.transform_lines(bad, [[0, 0], [0, 0], [1, 0]])
    with pytest.raises(ValueError):
        screw.screw_parameters_from_matrix(np.diag([1.0, 1, 2, 1]))


def test_nan_twists_are_rejected() -> None:
    with pytest.raises(NonFiniteError, match=re.escape("`twist` contains NaN or inf.")):
        screw.exp([np.nan, 0, 0, 0, 0, 0])
    xi = np.zeros((2, 3, 6))
    xi[1, 2, 4] = np.inf
    with pytest.raises(NonFiniteError, match=re.escape("`twist` contains NaN or inf at index (1, 2).")):
        screw.exp(xi)
    with pytest.raises(NonFiniteError, match=re.escape("`dq` contains NaN or inf at index (1,).")):
        screw.log(np.array([dqm.identity(), np.full(8, np.nan)]))


def test_wrong_shapes_are_rejected() -> None:
    with pytest.raises(ShapeError, match=re.escape("Expected `twist` to have shape (..., 6), got (5,).")):
        screw.exp(np.zeros(5))
    with pytest.raises(ShapeError, match=re.escape("Expected `dq` to have shape (..., 8), got (2, 6).")):
        screw.log(np.zeros((2, 6)))
    with pytest.raises(ShapeError, match=re.escape("Expected `line` to have shape (..., 3, 2), got (5, 3).")):
        screw.transform_lines(dqm.identity(), np.zeros((5, 3)))
    with pytest.raises(ShapeError, match=re.escape("Expected `l` to have shape (..., 3), got (2,).")):
        screw.from_screw(0.1, 0.0, [1.0, 0], [0, 0, 0.0])
    with pytest.raises(ShapeError, match=re.escape("Expected `point` to have shape (..., 3), got (4,).")):
        screw.line_from_point_direction(np.zeros(4), [1.0, 0, 0])


def test_from_screw_rejects_non_unit_axis_and_non_lines() -> None:
    with pytest.raises(DualQuatError, match=re.escape("Expected `l` to be a unit direction, got length 1.41421.")):
        screw.from_screw(1.0, 1.0, [1.0, 1.0, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(
        DualQuatError, match=re.escape("Expected `l` and `m` to form a Pluecker line (l . m = 0), got l . m = 1.")
    ):
        screw.from_screw(1.0, 1.0, [1.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    with pytest.raises(NonFiniteError, match=re.escape("`m` contains NaN or inf.")):
        screw.from_screw(1.0, 1.0, [1.0, 0.0, 0.0], [0.0, np.nan, 0.0])
    with pytest.raises(DualQuatError, match=re.escape("`direction` has zero length.")):
        screw.line_from_point_direction([1.0, 0, 0], [0.0, 0, 0])
    # within the tolerance, l is normalized
    got = np.reshape(screw.from_screw(0.0, 2.0, [0, 0, 1 + 1e-8], [0, 0, 0.0]), 8)
    assert_allclose(got, dqm.from_translation([0, 0, 2.0]), rtol=0, atol=1e-15)


def test_errors_are_value_errors() -> None:
    for call in (
        lambda: screw.exp(np.zeros(5)),
        lambda: screw.exp([np.nan] * 6),
        lambda: screw.log(np.ones(8)),
        lambda: screw.from_screw(1.0, 1.0, [1.0, 1.0, 0.0], [0.0, 0.0, 0.0]),
    ):
        with pytest.raises(ValueError):
            call()
    for cls in (NotUnitError, NonFiniteError, ShapeError):
        assert issubclass(cls, DualQuatError) and issubclass(cls, ValueError)


# -- broadcasting and dtypes ---------------------------------------------------------------


@pytest.mark.parametrize("shape", [(), (4,), (2, 3), (2, 1, 3)])
def test_broadcasting_over_leading_axes(shape: tuple[int, ...]) -> None:
    rng = np.random.default_rng(16)
    n = int(np.prod(shape))
    _, t, dq = random_transforms(rng, n, 2.0)
    dq, t = dq.reshape(*shape, 8), t.reshape(*shape, 3)
    xi = screw.log(dq)
    assert xi.shape == (*shape, 6)
    assert screw.exp(xi).shape == (*shape, 8)
    assert_pm(screw.exp(xi), dq, 1e-14, tnorm(t))
    sp = screw.screw_parameters(dq)
    assert np.shape(sp.theta) == shape and np.shape(sp.d) == shape
    assert sp.l.shape == sp.m.shape == sp.c.shape == (*shape, 3)
    assert sp.dual_angle.shape == (*shape, 2) and sp.line.shape == (*shape, 3, 2)
    flat = screw.screw_parameters(dq.reshape(-1, 8))
    assert_array_equal(np.reshape(sp.theta, -1), flat.theta)
    assert_array_equal(sp.m.reshape(-1, 3), flat.m)
    assert_pm(from_screw_each(sp.theta, sp.d, sp.l, sp.m), dq, 1e-14, tnorm(t))
    assert DualQuaternion(dq).dual_angle().shape == shape


def test_float32_exp_log() -> None:
    rng = np.random.default_rng(17)
    xi64 = random_twists(rng, 50, 3.0, 1.0)
    xi = xi64.astype(np.float32)
    e = screw.exp(xi)
    assert e.dtype == np.float32
    # single precision: eps32 ~ 6e-8
    assert_allclose(e, screw.exp(xi.astype(np.float64)), rtol=0, atol=1e-6)
    lg = screw.log(e)
    assert lg.dtype == np.float32
    assert_allclose(lg, xi, rtol=0, atol=2e-5)
    # the series branch in single precision
    small = np.array([1e-4, 0, 0, 0, 1, 1], dtype=np.float32)
    assert_allclose(screw.exp(small), mp_exp(small.astype(np.float64)), rtol=0, atol=1e-7)
