"""Tests of dualquat.interpolate: screw power, ScLERP and dual-quaternion blending.

Layers: group identities of the power; ScLERP's ends, shortest path, constant velocity
and screw-motion property; cross-checks against pytransform3d's ScLERP and scipy's
Slerp; blending against an NLERP / dual-norm oracle written in the test; batching over
leading axes; bad input.

Tolerances: unit-size components to a few ulps; dual parts (of size |t|) to
``tol * (1 + |t|)``.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.spatial.transform import Rotation, Slerp

from dualquat import DualQuaternion, interpolate, screw
from dualquat import dual_quaternion as dqm
from dualquat.errors import DualQuatError, NonFiniteError, NotUnitError, ShapeError, ZeroNormError

# -- oracles (plain NumPy) ----------------------------------------------------------------


def qmul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product of (..., 4) arrays, scalar first."""
    pw, pv = p[..., :1], p[..., 1:]
    qw, qv = q[..., :1], q[..., 1:]
    w = pw * qw - np.sum(pv * qv, axis=-1, keepdims=True)
    v = pw * qv + qw * pv + np.cross(pv, qv)
    return np.concatenate([w, v], axis=-1)


def dq_from_rt(q: np.ndarray, t: np.ndarray) -> np.ndarray:
    """q + ε ½ (0, t) q."""
    t0 = np.concatenate([np.zeros((*np.shape(t)[:-1], 1)), t], axis=-1)
    return np.concatenate([q, 0.5 * qmul(t0, q)], axis=-1)


def translation(dq: np.ndarray) -> np.ndarray:
    conj = dq[..., :4] * np.array([1.0, -1, -1, -1])
    return 2 * qmul(dq[..., 4:], conj)[..., 1:]


def random_dq(rng: np.random.Generator, n: int, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """n random unit dual quaternions with random signs, and their translations."""
    q = Rotation.random(n, rng=rng).as_quat(scalar_first=True)
    q *= rng.choice([-1.0, 1.0], size=(n, 1))
    t = rng.normal(size=(n, 3)) * scale
    return dq_from_rt(q, t), t


def assert_pm(got: Any, want: Any, rtol: float, scale: Any = 1.0) -> None:
    """got == ±want per element (the same transform), to rtol * (1 + scale)."""
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    assert got.shape == want.shape, (got.shape, want.shape)
    sign = np.where(np.sum(got[..., :4] * want[..., :4], axis=-1, keepdims=True) < 0, -1.0, 1.0)
    err = np.max(np.abs(got - sign * want), axis=-1)
    bound = rtol * (1 + np.asarray(scale))
    assert np.all(err <= bound), float(np.max(err / bound))


def assert_close(got: Any, want: Any, rtol: float, scale: Any = 1.0) -> None:
    """got == want per element (same sign), to rtol * (1 + scale)."""
    got, want = np.asarray(got, dtype=float), np.asarray(want, dtype=float)
    assert got.shape == want.shape, (got.shape, want.shape)
    err = np.max(np.abs(got - want), axis=-1)
    bound = rtol * (1 + np.asarray(scale))
    assert np.all(err <= bound), float(np.max(err / bound))


def conj(dq: np.ndarray) -> np.ndarray:
    return dq * np.array([1.0, -1, -1, -1, 1, -1, -1, -1])


def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dual-quaternion product A C + ε (A D + B C) in NumPy."""
    A, B, C, D = a[..., :4], a[..., 4:], b[..., :4], b[..., 4:]
    A, B, C, D = np.broadcast_arrays(A, B, C, D)
    return np.concatenate([qmul(A, C), qmul(A, D) + qmul(B, C)], axis=-1)


def aligned(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """b with the sign for which a_real . b_real >= 0 (the shortest path)."""
    return np.where(np.sum(a[..., :4] * b[..., :4], axis=-1, keepdims=True) < 0, -b, b)


def dual_normalize(x: np.ndarray) -> np.ndarray:
    """x / |x| with the dual norm: q = r / |r|, q' = d / |r| - r (r . d) / |r|³."""
    r, d = x[..., :4], x[..., 4:]
    n = np.linalg.norm(r, axis=-1, keepdims=True)
    rd = np.sum(r * d, axis=-1, keepdims=True)
    return np.concatenate([r / n, d / n - r * rd / n**3], axis=-1)


SCALES = pytest.mark.parametrize("scale", [1.0, 1000.0], ids=["m", "mm"])

# -- power -------------------------------------------------------------------------------


@SCALES
def test_power_identities(scale: float) -> None:
    rng = np.random.default_rng(1)
    dq, t = random_dq(rng, 100, scale)
    tn = np.linalg.norm(t, axis=-1)
    assert_array_equal(interpolate.power(dq, 0.0), dqm.identity((100,)))
    assert_pm(interpolate.power(dq, 1.0), dq, 1e-14, tn)
    half = interpolate.power(dq, 0.5)
    assert_pm(mul(half, half), dq, 1e-14, tn)
    assert_pm(interpolate.power(dq, -1.0), dqm.inverse(dq), 1e-14, tn)
    assert_pm(interpolate.power(dq, 2.0), mul(dq, dq), 1e-14, tn)
    # dq and -dq are the same transform and have the same powers
    ts = rng.uniform(-2, 2, 100)
    assert_array_equal(interpolate.power(-dq, ts), interpolate.power(dq, ts))


@SCALES
def test_power_is_a_one_parameter_group(scale: float) -> None:
    rng = np.random.default_rng(2)
    dq, t = random_dq(rng, 100, scale)
    tn = np.linalg.norm(t, axis=-1)
    a, b = rng.uniform(-3, 3, 100), rng.uniform(-3, 3, 100)
    lhs = mul(interpolate.power(dq, a), interpolate.power(dq, b))
    # |a| + |b| up to 6 turns of the screw: rounding grows with the angle
    assert_pm(lhs, interpolate.power(dq, a + b), 1e-14 * 6, tn)
    # the power is the screw scaled along its own axis: (t θ, t d, l, m)
    sp = screw.screw_parameters(dq)
    for k in range(0, 100, 10):
        want = np.reshape(screw.from_screw(a[k] * sp.theta[k], a[k] * sp.d[k], sp.l[k], sp.m[k]), 8)
        assert_pm(interpolate.power(dq[k], a[k]), want, 1e-14 * 3, tn[k])


def test_power_operator_and_broadcasting() -> None:
    rng = np.random.default_rng(3)
    dq, _ = random_dq(rng, 5, 2.0)
    X = DualQuaternion(dq)
    assert isinstance(X**0.5, DualQuaternion)
    assert_array_equal(np.asarray(X**0.5), interpolate.power(dq, 0.5))
    assert_array_equal(np.asarray(X**0), dqm.identity((5,)))
    # t over the batch, and one dq to many t
    ts = np.linspace(-1, 2, 5)
    assert_array_equal(np.asarray(X**ts), np.stack([interpolate.power(dq[k], ts[k]) for k in range(5)]))
    many = interpolate.power(dq[0], np.linspace(0, 1, 7))
    assert many.shape == (7, 8)
    assert interpolate.power(dq.reshape(5, 1, 8), np.linspace(0, 1, 3)).shape == (5, 3, 8)
    assert (X[0] ** np.linspace(0, 1, 7)).shape == (7,)
    assert_pm(np.asarray(X[1] ** -1), np.asarray(X[1].inverse()), 1e-14, 2 * 4)


HALF_TURN = dq_from_rt(np.array([0.0, 0.0, 0.6, 0.8]), np.array([1.0, 2.0, 3.0]))


def test_power_of_minus_dq_at_a_half_turn() -> None:
    assert_pm(interpolate.power(-HALF_TURN, 0.5), interpolate.power(HALF_TURN, 0.5), 1e-15, 4)


# -- sclerp ------------------------------------------------------------------------------


@SCALES
def test_sclerp_ends(scale: float) -> None:
    rng = np.random.default_rng(4)
    a, ta = random_dq(rng, 200, scale)
    b, tb = random_dq(rng, 200, scale)
    tn = np.linalg.norm(ta, axis=-1) + np.linalg.norm(tb, axis=-1)
    assert_close(interpolate.sclerp(a, b, 0.0), a, 1e-15, tn)
    # at t = 1 the result is b itself when a_real . b_real >= 0, otherwise -b:
    # the kernel flips b for the shortest path before interpolating (the same transform)
    flipped = np.sum(a[:, :4] * b[:, :4], axis=-1) < 0
    assert flipped.any() and (~flipped).any()
    end = interpolate.sclerp(a, b, 1.0)
    assert_close(end, np.where(flipped[:, None], -b, b), 1e-14, tn)
    assert_close(interpolate.sclerp(a, -b, 1.0), end, 1e-14, tn)


@SCALES
def test_sclerp_takes_the_shortest_path(scale: float) -> None:
    rng = np.random.default_rng(5)
    a, _ = random_dq(rng, 100, scale)
    b, _ = random_dq(rng, 100, scale)
    t = rng.uniform(0, 1, 100)
    got = interpolate.sclerp(a, b, t)
    assert_array_equal(interpolate.sclerp(a, -b, t), got)
    # the rotation from a along the path is t times an angle of at most π
    rel_angle = screw.screw_parameters(mul(conj(a), got)).theta
    full_angle = screw.screw_parameters(mul(conj(a), b)).theta
    assert_allclose(rel_angle, t * full_angle, rtol=1e-14, atol=1e-15)
    # -a gives the same transforms
    assert_pm(interpolate.sclerp(-a, b, t), got, 1e-14, 2 * scale)


@SCALES
def test_sclerp_is_a_constant_velocity_screw_motion(scale: float) -> None:
    rng = np.random.default_rng(6)
    n = 8
    a, ta = random_dq(rng, 20, scale)
    b, tb = random_dq(rng, 20, scale)
    tn = (np.linalg.norm(ta, axis=-1) + np.linalg.norm(tb, axis=-1))[:, None]
    ts = np.arange(n + 1) / n
    path = interpolate.sclerp(a, b, ts[:, None])  # (n + 1, 20, 8)
    assert path.shape == (n + 1, 20, 8)
    bb = aligned(a, b)
    step = screw.log(mul(conj(a), bb)) / n  # the twist of one step, in a's frame
    body = mul(conj(path[:-1]), path[1:])  # s_k* s_{k+1}, every k
    # the same twist for every k, and it is log(a* b) / n
    assert_allclose(screw.log(body), np.broadcast_to(step, (n, 20, 6)), rtol=0, atol=1e-14 * (1 + tn.max()))
    # the path is a screw motion: every a* s_k has the screw axis of a* b
    axis = screw.screw_axis(mul(conj(a), bb))
    rel = mul(conj(a), path[1:])
    assert_allclose(screw.screw_axis(rel), np.broadcast_to(axis, (n, 20, 3, 2)), rtol=0, atol=1e-14 * (1 + tn.max()))
    # and in the world frame, every increment s_{k+1} s_k* is the same screw about the axis of b a*
    world = mul(path[1:], conj(path[:-1]))
    w_axis = screw.screw_axis(mul(bb, conj(a)))
    assert_allclose(screw.screw_axis(world), np.broadcast_to(w_axis, (n, 20, 3, 2)), atol=1e-14 * (1 + tn.max()))
    ws = screw.log(world)
    assert_allclose(ws, np.broadcast_to(ws[0], ws.shape), rtol=0, atol=1e-14 * (1 + tn.max()))


def test_sclerp_sign_independent_at_a_half_turn() -> None:
    a = dqm.identity()
    assert_pm(interpolate.sclerp(a, -HALF_TURN, 0.5), interpolate.sclerp(a, HALF_TURN, 0.5), 1e-15, 4)


def test_sclerp_matches_pytransform3d() -> None:
    pt = pytest.importorskip("pytransform3d.transformations")
    rng = np.random.default_rng(7)
    a, _ = random_dq(rng, 30, 5.0)
    b, _ = random_dq(rng, 30, 5.0)
    for k, t in enumerate(rng.uniform(0, 1, 30)):
        # pytransform3d interpolates a (a* b)^t without choosing the sign of b: give it the aligned b
        want = pt.dual_quaternion_sclerp(a[k], aligned(a[k], b[k]), t)
        assert_pm(interpolate.sclerp(a[k], b[k], t), want, 1e-13, 10)


def test_sclerp_rotation_is_slerp() -> None:
    rng = np.random.default_rng(8)
    a, _ = random_dq(rng, 10, 3.0)
    b, _ = random_dq(rng, 10, 3.0)
    ts = np.linspace(0, 1, 11)
    for k in range(10):
        key = Rotation.from_quat(np.stack([a[k, :4], b[k, :4]]), scalar_first=True)
        want = Slerp([0.0, 1.0], key)(ts).as_matrix()
        got = Rotation.from_quat(interpolate.sclerp(a[k], b[k], ts)[:, :4], scalar_first=True).as_matrix()
        assert_allclose(got, want, rtol=0, atol=1e-14)


def test_sclerp_pure_translation_is_linear() -> None:
    a = dqm.from_translation([1.0, 2.0, 3.0])
    b = dqm.from_translation([-3.0, 0.0, 5.0])
    ts = np.linspace(-0.5, 1.5, 9)  # extrapolates along the same screw
    got = interpolate.sclerp(a, b, ts)
    want = (1 - ts)[:, None] * [1.0, 2.0, 3.0] + ts[:, None] * [-3.0, 0.0, 5.0]
    assert_allclose(translation(got), want, rtol=0, atol=1e-14)
    assert_allclose(got[:, :4], np.tile([1.0, 0, 0, 0], (9, 1)), rtol=0, atol=0)


def test_sclerp_broadcasting() -> None:
    rng = np.random.default_rng(9)
    a, _ = random_dq(rng, 6, 1.0)
    b, _ = random_dq(rng, 6, 1.0)
    ts = np.linspace(0, 1, 4)
    grid = interpolate.sclerp(a, b, ts[:, None])
    assert grid.shape == (4, 6, 8)
    for i in range(4):
        for k in range(6):
            assert_array_equal(grid[i, k], interpolate.sclerp(a[k], b[k], ts[i]))
    assert interpolate.sclerp(a, b, 0.3).shape == (6, 8)
    assert interpolate.sclerp(a[0], b, ts[:, None]).shape == (4, 6, 8)
    assert interpolate.sclerp(a.reshape(2, 3, 8), b.reshape(2, 3, 8), np.zeros((5, 1, 1))).shape == (5, 2, 3, 8)
    # the wrapper
    A, B = DualQuaternion(a), DualQuaternion(b)
    out = A.sclerp(B, 0.25)
    assert isinstance(out, DualQuaternion) and out.shape == (6,)
    assert_array_equal(np.asarray(out), interpolate.sclerp(a, b, 0.25))


# -- blend -------------------------------------------------------------------------------


def test_blend_unit_weight_returns_the_pose() -> None:
    rng = np.random.default_rng(10)
    a, _ = random_dq(rng, 3, 5.0)
    assert_close(interpolate.blend(a, [1.0, 0.0, 0.0]), a[0], 1e-15, 10)
    assert_close(interpolate.blend(a, [0.0, 1.0, 0.0]), aligned(a[0], a[1]), 1e-15, 10)
    # scale of the weights does not matter
    assert_close(interpolate.blend(a, [0.2, 0.3, 0.5]), interpolate.blend(a, [2.0, 3.0, 5.0]), 1e-15, 10)


@SCALES
def test_blend_of_two_is_unit_and_nlerp(scale: float) -> None:
    rng = np.random.default_rng(11)
    a, ta = random_dq(rng, 100, scale)
    b, tb = random_dq(rng, 100, scale)
    tn = np.linalg.norm(ta, axis=-1) + np.linalg.norm(tb, axis=-1)
    t = rng.uniform(0, 1, 100)
    w = np.stack([1 - t, t], axis=-1)
    got = interpolate.blend(np.stack([a, b], axis=-2), w)
    assert got.shape == (100, 8)
    assert np.all(dqm.is_unit(got, 1e-14))
    nlerp = (1 - t)[:, None] * a[:, :4] + t[:, None] * aligned(a, b)[:, :4]
    assert_allclose(got[:, :4], nlerp / np.linalg.norm(nlerp, axis=-1, keepdims=True), rtol=0, atol=1e-15)
    # the dual part: the weighted sum divided by the dual norm
    total = (1 - t)[:, None] * a + t[:, None] * aligned(a, b)
    assert_close(got, dual_normalize(total), 1e-15, tn)


def test_blend_with_a_common_rotation_interpolates_translations_linearly() -> None:
    rng = np.random.default_rng(12)
    q = Rotation.random(rng=rng).as_quat(scalar_first=True)
    ts = rng.normal(size=(4, 3)) * 10
    dqs = dq_from_rt(np.tile(q, (4, 1)), ts)
    w = np.array([0.1, 0.2, 0.3, 0.4])
    got = interpolate.blend(dqs, w)
    assert_allclose(got[:4], q, rtol=0, atol=1e-15)
    assert_allclose(translation(got), w @ ts, rtol=0, atol=1e-13)


def test_blend_sign_alignment() -> None:
    rng = np.random.default_rng(13)
    dqs, _ = random_dq(rng, 4, 3.0)
    w = np.array([0.4, 0.3, 0.2, 0.1])
    got = interpolate.blend(dqs, w)
    flips = np.array([1.0, -1.0, 1.0, -1.0])[:, None]
    assert_array_equal(interpolate.blend(dqs * flips, w), got)  # -q_i for i > 0: the same result
    assert_close(interpolate.blend(-dqs, w), -got, 1e-15)  # all flipped: the same transform
    assert_pm(interpolate.blend(dqs * -flips, w), got, 1e-15, 10)


def test_blend_batched() -> None:
    rng = np.random.default_rng(14)
    B, N = 3, 4
    dqs = random_dq(rng, B * N, 2.0)[0].reshape(B, N, 8)
    w = rng.uniform(0, 1, (B, N))
    got = interpolate.blend(dqs, w)
    assert got.shape == (B, 8)
    for i in range(B):
        assert_array_equal(got[i], interpolate.blend(dqs[i], w[i]))
    shared = interpolate.blend(dqs, w[0])
    assert shared.shape == (B, 8)
    for i in range(B):
        assert_array_equal(shared[i], interpolate.blend(dqs[i], w[0]))
    deeper = interpolate.blend(dqs.reshape(1, B, N, 8), w)
    assert deeper.shape == (1, B, 8)
    assert_array_equal(deeper[0], got)


def test_blend_bad_weights() -> None:
    rng = np.random.default_rng(15)
    dqs = random_dq(rng, 3, 1.0)[0]
    with pytest.raises(ZeroNormError, match=re.escape("`weights` has zero blended real part.")):
        interpolate.blend(dqs, [0.0, 0.0, 0.0])
    with pytest.raises(ZeroNormError, match=re.escape("at index (1,)")):
        interpolate.blend(np.stack([dqs, dqs]), [[1.0, 0, 0], [0, 0, 0]])
    with pytest.raises(
        ShapeError, match=re.escape("Expected `weights` to have shape (..., 3) to match `dqs`, got (2,).")
    ):
        interpolate.blend(dqs, [0.5, 0.5])
    with pytest.raises(ShapeError, match=re.escape("Expected `dqs` to have shape (..., N, 8), got (8,).")):
        interpolate.blend(dqs[0], [1.0])
    with pytest.raises(NonFiniteError, match=re.escape("`weights` contains NaN or inf")):
        interpolate.blend(dqs, [np.nan, 0.5, 0.5])


# -- bad input ---------------------------------------------------------------------------

NOT_UNIT = np.array([1.0, 0, 0, 0.2, 0, 0, 0, 0])


def test_non_unit_inputs_are_rejected_by_name() -> None:
    good = dqm.identity()
    msg = "`{}` is not a unit dual quaternion"
    with pytest.raises(NotUnitError, match=msg.format("dq")):
        interpolate.power(NOT_UNIT, 0.5)
    with pytest.raises(NotUnitError, match=msg.format("a")):
        interpolate.sclerp(NOT_UNIT, good, 0.5)
    with pytest.raises(NotUnitError, match=msg.format("b")):
        interpolate.sclerp(good, NOT_UNIT, 0.5)
    with pytest.raises(NotUnitError, match=re.escape(msg.format("dqs") + " at index (1,)")):
        interpolate.blend(np.stack([good, NOT_UNIT]), [0.5, 0.5])
    with pytest.raises(NotUnitError):
        DualQuaternion(NOT_UNIT) ** 0.5
    with pytest.raises(NotUnitError, match=msg.format("b")):
        DualQuaternion(good).sclerp(DualQuaternion(NOT_UNIT), 0.5)


def test_nan_t_is_rejected() -> None:
    good = dqm.identity()
    with pytest.raises(NonFiniteError, match=re.escape("`t` contains NaN or inf.")):
        interpolate.sclerp(good, good, np.nan)
    with pytest.raises(NonFiniteError, match=re.escape("`t` contains NaN or inf at index (2,).")):
        interpolate.sclerp(good, good, [0.0, 0.5, np.inf])
    with pytest.raises(NonFiniteError, match=re.escape("`t` contains NaN or inf.")):
        interpolate.power(good, np.nan)
    with pytest.raises(NonFiniteError, match=re.escape("`a` contains NaN or inf.")):
        interpolate.sclerp(np.full(8, np.nan), good, 0.5)


def test_shape_errors() -> None:
    good = dqm.identity()
    with pytest.raises(ShapeError, match=re.escape("Expected `a` to have shape (..., 8), got (7,).")):
        interpolate.sclerp(np.zeros(7), good, 0.5)
    with pytest.raises(ShapeError, match=re.escape("to have broadcastable batch shapes")):
        interpolate.sclerp(dqm.identity((2,)), dqm.identity((3,)), 0.5)
    for err in (ShapeError, NotUnitError, NonFiniteError, ZeroNormError):
        assert issubclass(err, DualQuatError) and issubclass(err, ValueError)
