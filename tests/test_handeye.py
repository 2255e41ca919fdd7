"""Tests of dualquat.handeye: solve_axxb, calibrate, the Daniilidis steps, pairs, results.

Layers: the seed's worked example, to its printed digits and step by step (sign choice,
the stacked matrix C and its null space, the unit combination); exact simulated scenes
in both setups, with random signs of the inputs and in metres and millimetres; noisy
scenes (errors fall with the number of poses, and stated bounds for stated noise);
degenerate and special motions; bad input and its wording; pair strategies; the
frozen result object and its diagnostics.

Oracles are independent of the library: transforms, inverses and products in plain
NumPy, rotation angles and quaternions from scipy's Rotation, dq(T) from the seed's
formula ``(q, ½ (-q_v·t, q0 t + t × q_v))``.

Tolerances: exact data give X and Y to 1e-9, rotation entries absolutely (they are of
size 1) and translations relative to the scene's length scale (``1e-9 * L`` with L the
seed's |t| or one metre in the simulator's unit).  Scale changes (m -> mm) change
nothing but rounding, so they are compared to 1e-12 (relative).
"""

from __future__ import annotations

import dataclasses
import re
import warnings
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.spatial.transform import Rotation

from dualquat import DualQuaternion
from dualquat.errors import DualQuatError, NonFiniteError, NotRotationError, NotUnitError, ShapeError
from dualquat.handeye import DegenerateMotionError, HandEyeResult, calibrate, simulate, solve_axxb
from dualquat.handeye.closed_form.daniilidis import (
    CONDITIONING_FACTOR,
    align_signs,
    length_scale,
    stack_motion_equations,
    unit_null_combination,
)
from dualquat.handeye.pairs import select_pairs

SETUPS = ["eye-in-hand", "eye-to-hand"]
FRAMES = {
    "eye-in-hand": ("T_gripper_camera", "T_base_target", "gripper"),
    "eye-to-hand": ("T_base_camera", "T_gripper_target", "base"),
}
SEED_LINE = "(0.80167 + 0.35057i + 0.41628j + 0.24727k) + ε(-70.4932 + 178.0779i + 108.9505j + -207.3512k)"
NOISE = {"robot_noise": (0.001, 0.001), "camera_noise": (0.002, 0.005)}


# -- oracles ---------------------------------------------------------------------------


def rotx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def roty(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rotz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotvec(v: Any) -> np.ndarray:
    return Rotation.from_rotvec(np.asarray(v, dtype=float)).as_matrix()


def transform(R: np.ndarray, t: Any) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def inv(T: np.ndarray) -> np.ndarray:
    """Rigid inverse [R^T, -R^T t; 0 1] of (..., 4, 4) transforms, plain NumPy."""
    out = np.zeros_like(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def dq_oracle(T: np.ndarray) -> np.ndarray:
    """The seed's dq(T) = (q0, q_v) + ε ½ (-q_v·t, q0 t + t × q_v), with q from scipy (w >= 0)."""
    xyzw = Rotation.from_matrix(T[:3, :3]).as_quat()
    q0, qv = xyzw[3], xyzw[:3]
    if q0 < 0:
        q0, qv = -q0, -qv
    t = T[:3, 3]
    return np.concatenate([[q0], qv, [-0.5 * qv @ t], 0.5 * (q0 * t + np.cross(t, qv))])


def angle_deg(R: np.ndarray) -> np.ndarray:
    return np.degrees(Rotation.from_matrix(R).magnitude())


def errors(T_est: np.ndarray, T_true: np.ndarray) -> tuple[float, float]:
    """Rotation error (degrees) and translation error (length unit) of an estimate."""
    rot = float(angle_deg(T_est[:3, :3].T @ T_true[:3, :3]))
    return rot, float(np.linalg.norm(T_est[:3, 3] - T_true[:3, 3]))


def assert_transform(T_est: np.ndarray, T_true: np.ndarray, length: float, rtol: float = 1e-9) -> None:
    """Rotation block to `rtol` absolutely, translation to ``rtol * length``, last row exact."""
    assert np.isfinite(T_est).all()
    assert_allclose(T_est[:3, :3], T_true[:3, :3], rtol=0, atol=rtol)
    assert_allclose(T_est[:3, 3], T_true[:3, 3], rtol=0, atol=rtol * length)
    assert_array_equal(T_est[3], [0.0, 0.0, 0.0, 1.0])


def camera_poses(G: np.ndarray, X: np.ndarray, Y: np.ndarray, setup: str) -> np.ndarray:
    """T_camera_target from T_base_gripper by the setup's chain (eye-in-hand G X C = Y, eye-to-hand X C = G Y)."""
    if setup == "eye-in-hand":
        return inv(X) @ inv(G) @ Y
    return inv(X) @ G @ Y


def motions_oracle(G: np.ndarray, C: np.ndarray, pairs: np.ndarray, setup: str) -> tuple[np.ndarray, np.ndarray]:
    """A, B (M, 4, 4) of the station pairs, as calibrate's docstring defines them."""
    i, j = pairs[:, 0], pairs[:, 1]
    if setup == "eye-in-hand":
        return inv(G[i]) @ G[j], C[i] @ inv(C[j])
    return G[j] @ inv(G[i]), C[j] @ inv(C[i])


def signed_dqs(T: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(N, 8) unit dual quaternions of T with a random sign per pose (q and -q are the same pose)."""
    dq = np.asarray(DualQuaternion.from_matrix(T))
    signs = rng.choice([-1.0, 1.0], size=len(T))
    signs[:2] = [-1.0, 1.0]  # both signs always occur
    return dq * signs[:, None]


def calibrate_d(G: Any, C: Any, setup: str, **kwargs: Any) -> HandEyeResult:
    """calibrate with the seed's closed form (the default method is "auto": screening and refinement)."""
    return calibrate(G, C, setup, method="daniilidis", **kwargs)


def readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a)
    a.flags.writeable = False
    return a


# -- the seed's example ------------------------------------------------------------------

TX = transform(rotx(0.1) @ roty(-0.2) @ rotz(0.3), [100.0, 200.0, 300.0])
TA = transform(rotx(0.5) @ roty(1.2) @ rotz(0.1), [-200.0, 300.0, -500.0])
TA2 = transform(rotz(0.8) @ rotx(-0.4), [50.0, -20.0, 10.0])  # about a different axis
TA3 = transform(roty(0.7), [5.0, 6.0, -7.0])
SEED_LENGTH = float(np.linalg.norm(TX[:3, 3]))  # |t| = 374 (the seed's unit)


def seed_motions(n: int = 2) -> tuple[np.ndarray, np.ndarray]:
    A = np.stack([TA, TA2, TA3][:n])
    return A, inv(TX) @ A @ TX


def test_seed_example_products_print_the_seeds_digits() -> None:
    dqA = DualQuaternion.from_matrix(TA)
    dqB = DualQuaternion.from_matrix(inv(TX) @ TA @ TX)
    dqX = DualQuaternion.from_matrix(TX)
    assert str(dqA * dqX) == SEED_LINE
    assert str(dqX * dqB) == SEED_LINE
    assert_allclose(np.asarray(dqA * dqX), np.asarray(dqX * dqB), rtol=0, atol=1e-12 * SEED_LENGTH)


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("kind", ["matrix", "dq", "array"])
def test_seed_example_solve_axxb_recovers_TX(n: int, kind: str) -> None:
    A, B = seed_motions(n)
    if kind != "matrix":
        rng = np.random.default_rng(n)
        A, B = signed_dqs(A, rng), signed_dqs(B, rng)
        if kind == "dq":
            A, B = DualQuaternion(A), DualQuaternion(B)
    result = solve_axxb(A, B)
    assert_transform(result.X, TX, SEED_LENGTH)
    assert result.Y is None and result.setup is None and result.pairs is None
    assert result.method == "daniilidis" and result.X_frame == "X"
    assert result.residual_rotation_deg.shape == result.residual_translation.shape == (n,)
    assert result.residual_rotation_deg.max() < 1e-9
    assert result.residual_translation.max() < 1e-9 * SEED_LENGTH
    assert result.singular_values.shape == (8,)
    assert np.all(np.diff(result.singular_values) <= 0)
    assert result.singular_values[6] < 1e-12 * result.singular_values[0]
    assert result.singular_values[5] > 1e-2 * result.singular_values[0]


def test_seed_example_steps() -> None:
    A, B = seed_motions(3)
    dqA = np.stack([dq_oracle(T) for T in A])
    dqB = -np.stack([dq_oracle(T) for T in B])  # the opposite sign of every B: the same motions
    x = dq_oracle(TX)

    # Step 1: A gets w >= 0 and B the sign that makes the real scalar parts equal (exact data).
    A1, B1 = align_signs(dqA, dqB)
    assert np.all(A1[:, 0] >= 0)
    assert_allclose(B1[:, 0], A1[:, 0], rtol=0, atol=1e-12)
    assert_allclose(B1, -dqB, rtol=0, atol=0)
    # The dual scalar parts (the pitch) are then equal too: the screw invariants of A and B.
    assert_allclose(B1[:, 4], A1[:, 4], rtol=0, atol=1e-12 * SEED_LENGTH)

    # Step 2: C (6N x 8) annihilates dq(TX), and also (0, q_X): a two-dimensional null space.
    C = stack_motion_equations(A1, B1)
    assert C.shape == (18, 8)
    n = np.concatenate([np.zeros(4), x[:4]])
    assert np.linalg.norm(C @ x) <= 1e-12 * np.linalg.norm(C) * np.linalg.norm(x)
    assert np.linalg.norm(C @ n) <= 1e-12 * np.linalg.norm(C)
    # The first block, written out from the seed's formula.
    a, b, ad, bd = A1[0, 1:4], B1[0, 1:4], A1[0, 5:8], B1[0, 5:8]
    w = np.array([0.3, -0.2, 0.5])
    assert_allclose(C[:3, :4] @ np.concatenate([[1.0], w]), (a - b) + np.cross(a + b, w), rtol=1e-14, atol=1e-14)
    assert_allclose(C[3:6, :4] @ np.concatenate([[1.0], w]), (ad - bd) + np.cross(ad + bd, w), rtol=1e-13)
    assert_allclose(C[3:6, 4:], C[:3, :4], rtol=0, atol=0)
    assert_array_equal(C[:3, 4:], 0.0)

    # Step 3: conditioned as the solver does (dual parts / RMS translation), the two smallest
    # singular values vanish and the sixth does not; they are the ones the result reports.
    scale = length_scale(A1, B1)
    rms = np.sqrt(np.mean(np.sum(np.concatenate([A, B])[:, :3, 3] ** 2, axis=1)))
    assert_allclose(scale, CONDITIONING_FACTOR * rms, rtol=1e-12)
    A2 = np.concatenate([A1[:, :4], A1[:, 4:] / scale], axis=1)
    B2 = np.concatenate([B1[:, :4], B1[:, 4:] / scale], axis=1)
    _, sv, vt = np.linalg.svd(stack_motion_equations(A2, B2), full_matrices=False)
    assert sv[6] < 1e-12 * sv[0] and sv[7] < 1e-12 * sv[0]
    assert sv[5] > 1e-2 * sv[0]
    assert_allclose(solve_axxb(A, B).singular_values, sv, rtol=1e-12, atol=1e-14 * sv[0])

    # Step 4: the unit combination of v7, v8 is a unit dual quaternion, ±dq(TX) (conditioned).
    q = unit_null_combination(vt[6], vt[7])
    assert abs(q[:4] @ q[:4] - 1) < 1e-12
    assert abs(q[:4] @ q[4:]) < 1e-12
    q = q * np.sign(q[0])
    assert_allclose(q, np.concatenate([x[:4], x[4:] / scale]), rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_unit_null_combination_of_any_basis_of_the_null_space(seed: int) -> None:
    """Any two independent combinations of x = dq(X) and n = (0, q_X) give back ±x."""
    rng = np.random.default_rng(seed)
    # Seeds 0 and 1: a pure rotation, so that q . q' = 0 exactly and the quadratic's leading
    # and constant coefficients are exactly zero (one root at infinity).
    t = np.zeros(3) if seed < 2 else rng.normal(size=3)
    x = dq_oracle(transform(rotvec(rng.normal(size=3)), t))
    n = np.concatenate([np.zeros(4), x[:4]])
    M = rng.normal(size=(2, 2))
    if seed == 0:
        M = np.eye(2)  # v7 = x, v8 = n
    elif seed == 1:
        M = np.array([[0.0, 1.0], [1.0, 0.0]])  # v7 = n, v8 = x
    elif seed == 2:
        M = np.linalg.qr(M)[0]  # orthonormal, as the SVD gives
    v7, v8 = M[0, 0] * x + M[0, 1] * n, M[1, 0] * x + M[1, 1] * n
    q = unit_null_combination(v7, v8)
    assert_allclose(q * np.sign(q[0]), x, rtol=0, atol=1e-12)


def test_identity_X_from_equal_motions() -> None:
    """A_i = B_i: X = I.  The null vectors are then exactly e0 and e4 (columns 0 and 4 of C vanish)."""
    rng = np.random.default_rng(11)
    sets = [seed_motions(2)[0], seed_motions(3)[0]]
    sets += [np.stack([transform(rotvec(rng.normal(size=3)), rng.normal(size=3)) for _ in range(k)]) for k in (2, 3, 5)]
    for A in sets:
        result = solve_axxb(A, A)
        assert_transform(result.X, np.eye(4), float(np.abs(A[:, :3, 3]).max()))


# -- exact simulated data ------------------------------------------------------------------


@pytest.mark.parametrize("units", ["m", "mm"])
@pytest.mark.parametrize("kind", ["matrix", "dq", "array"])
@pytest.mark.parametrize("setup", SETUPS)
def test_exact_simulated_data(setup: str, kind: str, units: str) -> None:
    sim = simulate(setup, 12, units=units, seed=21)
    G, C = sim.T_base_gripper, sim.T_camera_target
    if kind != "matrix":
        rng = np.random.default_rng(5)
        G, C = signed_dqs(G, rng), signed_dqs(C, rng)
        if kind == "dq":
            G, C = DualQuaternion(G), DualQuaternion(C)
    result = calibrate_d(G, C, setup)
    L = sim.length_scale
    assert_transform(result.X, sim.X, L)
    assert_transform(result.Y, sim.Y, L)
    x_frame, y_frame, axis_frame = FRAMES[setup]
    assert (result.X_frame, result.Y_frame, result.setup) == (x_frame, y_frame, setup)
    assert result.diagnostics.axis_frame == axis_frame
    assert result.method == "daniilidis"
    assert_array_equal(result.pairs, select_pairs(12, "all"))  # 66 pairs: below the cap, "spread" = all
    assert result.residual_rotation_deg.shape == result.residual_translation.shape == (12,)
    assert result.residual_rotation_deg.max() < 1e-9
    assert result.residual_translation.max() < 1e-9 * L
    assert result.diagnostics.warnings == ()


@pytest.mark.parametrize("setup", SETUPS)
def test_default_method_on_exact_data(setup: str) -> None:
    """The default calibrate (whatever its method) on exact, sign-flipped millimetre data."""
    sim = simulate(setup, 10, units="mm", seed=22)
    rng = np.random.default_rng(6)
    G, C = DualQuaternion(signed_dqs(sim.T_base_gripper, rng)), DualQuaternion(signed_dqs(sim.T_camera_target, rng))
    result = calibrate(G, C, setup)
    assert_transform(result.X, sim.X, 1000.0)
    assert_transform(result.Y, sim.Y, 1000.0)
    assert (result.X_frame, result.Y_frame, result.setup) == (*FRAMES[setup][:2], setup)
    assert result.residual_translation.max() < 1e-9 * 1000.0


@pytest.mark.parametrize("setup", SETUPS)
def test_metres_and_millimetres_give_the_same_calibration(setup: str) -> None:
    """The mm scene is the m scene x 1000: X's and Y's translations scale, nothing else changes."""
    m = simulate(setup, 15, units="m", seed=7, **NOISE)
    mm = simulate(setup, 15, units="mm", seed=7, **NOISE)
    a = calibrate_d(m.T_base_gripper, m.T_camera_target, setup)
    b = calibrate_d(mm.T_base_gripper, mm.T_camera_target, setup)
    for Ta, Tb in ((a.X, b.X), (a.Y, b.Y)):
        assert_allclose(Tb[:3, :3], Ta[:3, :3], rtol=0, atol=1e-12)
        assert_allclose(Tb[:3, 3], 1000 * Ta[:3, 3], rtol=0, atol=1e-12 * 1000)
    # Conditioning: every singular value, the two small (noisy) ones included, is unit-free.
    assert a.singular_values[6] > 1e-3 * a.singular_values[0]  # noisy data: not a rounding-level value
    assert_allclose(b.singular_values, a.singular_values, rtol=1e-12)
    assert_allclose(b.residual_rotation_deg, a.residual_rotation_deg, rtol=0, atol=1e-12)
    assert_allclose(b.residual_translation, 1000 * a.residual_translation, rtol=1e-10, atol=1e-12 * 1000)
    assert b.diagnostics.min_rotation_deg == pytest.approx(a.diagnostics.min_rotation_deg, rel=1e-12)
    assert b.diagnostics.null_separation == pytest.approx(a.diagnostics.null_separation, rel=1e-10)


# -- noisy data ------------------------------------------------------------------------------


@pytest.mark.parametrize("setup", SETUPS)
def test_errors_fall_with_the_number_of_poses(setup: str) -> None:
    """Mean X errors over 30 seeded trials at N = 10, 20, 40, 80 decrease, roughly like 1/sqrt(N).

    Each pose carries independent noise, so the error of a consistent estimator falls like
    1/sqrt(N): N = 80 vs 10 gives sqrt(10/80) = 0.35 (measured: 0.29-0.37).  The bound 0.6
    leaves room for the Monte-Carlo scatter: one error is the norm of a roughly 3-D Gaussian
    (relative std ~0.4), the mean of 30 has ~0.08, a ratio of two such means ~0.11, so 0.6 is
    more than 2 standard deviations above 0.35 + 3 x 0.11 x 0.35 ≈ 0.47; an estimator
    that stops improving with more poses (ratio ~1) fails it clearly.
    """
    means = []
    for n in (10, 20, 40, 80):
        errs = []
        for trial in range(30):
            sim = simulate(setup, n, seed=1000 + trial, **NOISE)
            result = calibrate_d(sim.T_base_gripper, sim.T_camera_target, setup)
            errs.append(errors(result.X, sim.X))
        means.append(np.mean(errs, axis=0))
    means = np.array(means)  # (4, 2): rotation (deg), translation (m)
    assert np.all(np.diff(means, axis=0) < 0), means
    assert np.all(means[-1] <= 0.6 * means[0]), means


# Measured with the test below (100 seeds, N = 20, NOISE) and written in
# docs/handeye_accuracy_notes.md; the asserted bounds are 1.5x the measured 95th percentiles.
P95_BOUNDS = {
    # setup: (X rotation deg, X translation m, Y rotation deg, Y translation m)
    "eye-in-hand": (0.68, 0.0098, 0.59, 0.0090),
    "eye-to-hand": (0.41, 0.0126, 0.35, 0.0116),
}


@pytest.mark.parametrize("setup", SETUPS)
def test_accuracy_for_the_stated_noise(setup: str) -> None:
    """95th-percentile errors of calibrate(method="daniilidis") at N = 20 over 100 seeds stay within the bounds."""
    errs = []
    for seed in range(100):
        sim = simulate(setup, 20, seed=seed, **NOISE)
        result = calibrate(sim.T_base_gripper, sim.T_camera_target, setup, method="daniilidis")
        errs.append(errors(result.X, sim.X) + errors(result.Y, sim.Y))
        assert result.diagnostics.warnings == ()
    p95 = np.percentile(np.array(errs), 95, axis=0)
    assert np.all(p95 <= P95_BOUNDS[setup]), p95


# -- degenerate and special motions ------------------------------------------------------------


def scene(setup: str, seed: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """X, Y and one station's gripper pose of a simulated scene (metres)."""
    sim = simulate(setup, 3, seed=seed)
    return sim.X, sim.Y, sim.T_base_gripper_true[0]


def one_axis_poses(setup: str, axis: Any, n: int = 8, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Stations whose motions all rotate about `axis` (in the gripper frame for eye-in-hand,
    the base frame for eye-to-hand), with translations in every direction."""
    X, Y, G0 = scene(setup)
    rng = np.random.default_rng(seed)
    steps = [transform(rotvec(np.asarray(axis) * th), rng.uniform(-0.05, 0.05, 3)) for th in np.linspace(-1, 1, n)]
    G = np.stack([G0 @ S if setup == "eye-in-hand" else S @ G0 for S in steps])
    return G, camera_poses(G, X, Y, setup)


def test_degenerate_motion_error_is_a_value_error() -> None:
    assert issubclass(DegenerateMotionError, DualQuatError)
    assert issubclass(DegenerateMotionError, ValueError)


@pytest.mark.parametrize("setup", SETUPS)
def test_rotations_about_one_axis_are_degenerate(setup: str) -> None:
    G, C = one_axis_poses(setup, [0.0, 0.0, 1.0])
    frame = FRAMES[setup][2]
    with pytest.raises(DegenerateMotionError) as info:
        calibrate(G, C, setup)
    msg = str(info.value)
    assert "All 28 rotating motions turn about one axis, [" in msg
    assert f"in the {frame} frame: the translation of X along that axis is undetermined" in msg
    assert "Add a motion that rotates about a perpendicular axis, e.g. about " in msg
    assert re.search(r"e\.g\. about [xy];", msg)  # the axis is z: x and y are perpendicular
    # The message names the planar calibration for robots that turn about one axis only.
    assert "planar=True (command line: --planar)" in msg and "fixed_z=" in msg
    with pytest.raises(ValueError, match="turn about one axis"):
        calibrate(G, C, setup, pairs="consecutive")


def test_rotations_about_one_axis_are_degenerate_for_solve_axxb() -> None:
    A = np.stack([transform(rotx(th), [th, 1.0, -2.0]) for th in (0.3, -0.7, 1.1)])
    with pytest.raises(
        DegenerateMotionError, match=r"turn about one axis, \[1\.? +0\.? +0\.?\] in the A frame"
    ) as info:
        solve_axxb(A, inv(TX) @ A @ TX)
    assert str(info.value).endswith(("about y.", "about z."))


@pytest.mark.parametrize("setup", SETUPS)
def test_pure_translations_are_degenerate(setup: str) -> None:
    X, Y, G0 = scene(setup)
    rng = np.random.default_rng(4)
    G = np.stack([transform(G0[:3, :3], G0[:3, 3] + rng.uniform(-0.1, 0.1, 3)) for _ in range(6)])
    with pytest.raises(DegenerateMotionError) as info:
        calibrate(G, camera_poses(G, X, Y, setup), setup)
    msg = str(info.value)
    assert msg.startswith("None of the 15 motions rotates (largest rotation ")
    assert "the rotation of X is undetermined, and with it its translation. " in msg
    assert "Add motions that rotate about two different axes" in msg
    A = np.stack([transform(np.eye(3), t) for t in ([1.0, 0, 0], [0, 2.0, 0], [0, 0, 3.0])])
    with pytest.raises(DegenerateMotionError, match="None of the 3 motions rotates"):
        solve_axxb(A, A)


@pytest.mark.parametrize("setup", SETUPS)
def test_nearly_parallel_axes_warn(setup: str) -> None:
    """Axes within 1 degree of one another: a result (exact data: the right X), with a warning."""
    X, Y, G0 = scene(setup)
    rng = np.random.default_rng(2)
    d = np.radians(1.0)
    axes = [[0, 0, 1], [np.sin(d), 0, np.cos(d)], [0, np.sin(0.7 * d), np.cos(0.7 * d)]] * 2
    steps = [
        transform(rotvec(np.array(a) * th), rng.uniform(-0.05, 0.05, 3))
        for a, th in zip(axes, np.linspace(-1, 1, 6), strict=True)
    ]
    G = np.stack([G0] + [G0 @ S if setup == "eye-in-hand" else S @ G0 for S in steps])
    result = calibrate_d(G, camera_poses(G, X, Y, setup), setup)
    diag = result.diagnostics
    assert diag.axis_spread < 0.02
    assert any(w.startswith("Rotations are nearly all about one axis (") for w in diag.warnings), diag.warnings
    assert any(f"in the {FRAMES[setup][2]} frame): X's rotation about it" in w for w in diag.warnings)
    # The conditioning costs ~1/spread per step; exact data still give X far below 1e-7.
    assert_transform(result.X, X, 1.0, rtol=1e-7)


def special_motions() -> tuple[np.ndarray, np.ndarray]:
    """Two good motions, a pure translation, a zero motion, and a rotation 1e-6 short of 180 degrees."""
    A = np.stack(
        [
            TA,
            TA2,
            transform(np.eye(3), [30.0, -40.0, 50.0]),
            np.eye(4),
            transform(rotvec([np.pi - 1e-6, 0, 0]), [10.0, 20.0, 30.0]),
            transform(rotvec((np.pi - 1e-6) * np.array([0.0, 0.6, 0.8])), [0.0, 0.0, 0.0]),
        ]
    )
    return A, inv(TX) @ A @ TX


@pytest.mark.parametrize("kind", ["matrix", "array"])
def test_pure_translation_zero_and_near_half_turn_motions(kind: str) -> None:
    A, B = special_motions()
    if kind == "array":
        rng = np.random.default_rng(8)
        A, B = signed_dqs(A, rng), signed_dqs(B, rng)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no division by zero or invalid values on the way
        result = solve_axxb(A, B)
    assert_transform(result.X, TX, SEED_LENGTH)
    assert np.isfinite(result.residual_rotation_deg).all() and np.isfinite(result.residual_translation).all()
    assert result.residual_translation.max() < 1e-9 * SEED_LENGTH
    diag = result.diagnostics
    assert diag.min_rotation_deg == 0.0
    assert diag.max_rotation_deg == pytest.approx(180 - np.degrees(1e-6), abs=1e-9)


def exact_half_turn_motions(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The seed's motions and an exact half turn about x (R = diag(1, -1, -1): w = 0 exactly)."""
    A = np.stack([TA, TA2, transform(np.diag([1.0, -1.0, -1.0]), [0.0, 20.0, 30.0])])
    return A, inv(X) @ A @ X


# An exact quarter turn about z: B's half turn is then exact too (diag(-1, 1, -1), w = 0 exactly),
# and with both scalar parts exactly zero the signs of dq(A), dq(B) say nothing about consistency.
XQ = transform(np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), [100.0, 200.0, 300.0])


@pytest.mark.parametrize("X", [TX, XQ], ids=["TX", "XQ"])
def test_exact_half_turn_gives_no_nan(X: np.ndarray) -> None:
    A, B = exact_half_turn_motions(X)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = solve_axxb(A, B)
    assert np.isfinite(result.X).all()
    assert np.isfinite(result.residual_translation).all()
    assert np.isfinite(result.singular_values).all()


@pytest.mark.parametrize("kind", ["matrix", "dq"])
def test_exact_half_turn_gives_the_right_X(kind: str) -> None:
    if kind == "matrix":
        # Exact arithmetic throughout: dq(A_3) = (0, 1, 0, 0, ...), dq(B_3) = (0, 0, 1, 0, ...), and
        # R_X (0, 1, 0) = (-1, 0, 0): the signs the matrices give are the inconsistent ones.
        X = XQ
        A, B = exact_half_turn_motions(X)
    else:
        # B's half turn with the sign that is not consistent with dq(A) dq(X) = dq(X) dq(B).
        X = TX
        A, B = exact_half_turn_motions(X)
        dqA, dqX = DualQuaternion.from_matrix(A), DualQuaternion.from_matrix(X)
        dqB = np.asarray(dqX.inverse() * dqA * dqX).copy()
        dqB[2] *= -1
        A, B = dqA, DualQuaternion(dqB)
    assert_transform(solve_axxb(A, B).X, X, SEED_LENGTH)


def test_exact_half_turn_station_in_calibrate() -> None:
    X, Y, _ = scene("eye-in-hand")
    for seed in range(5):  # each set of stations fails here; any one failing makes the point
        rng = np.random.default_rng(seed)
        G = [transform(np.eye(3), [0.4, 0.0, 0.4]), transform(np.diag([1.0, -1.0, -1.0]), [0.45, 0.05, 0.35])]
        G += [transform(rotvec(rng.normal(size=3) * 0.5), rng.uniform(-0.5, 0.5, 3)) for _ in range(4)]
        G = np.stack(G)
        result = calibrate_d(G, camera_poses(G, X, Y, "eye-in-hand"), "eye-in-hand", pairs="all")
        assert_transform(result.X, X, 1.0)
        assert result.diagnostics.warnings == ()


def test_a_near_half_turn_station_does_not_spoil_noisy_data() -> None:
    X, Y, _ = scene("eye-in-hand")
    with_it, without = [], []
    for seed in range(40):
        rng = np.random.default_rng(seed)
        R0 = Rotation.random(random_state=seed).as_matrix()
        G = [transform(R0, [0.4, 0, 0.4]), transform(R0 @ rotvec([np.radians(179.9), 0, 0]), [0.45, 0.05, 0.35])]
        G += [transform(rotvec(rng.normal(size=3) * 0.6), rng.uniform(-0.5, 0.5, 3)) for _ in range(8)]
        G = np.stack(G)
        C = camera_poses(G, X, Y, "eye-in-hand")
        for T, (sr, st) in ((G, NOISE["robot_noise"]), (C, NOISE["camera_noise"])):
            T[:, :3, :3] = T[:, :3, :3] @ Rotation.from_rotvec(rng.normal(size=(10, 3)) * sr).as_matrix()
            T[:, :3, 3] += rng.normal(size=(10, 3)) * st
        with_it.append(errors(calibrate_d(G, C, "eye-in-hand", pairs="all").X, X))
        without.append(errors(calibrate_d(G[1:], C[1:], "eye-in-hand", pairs="all").X, X))
    # More stations should not hurt on average (a 170-degree station: 0.116 vs 0.122 degrees).
    assert np.all(np.mean(with_it, axis=0) <= 1.2 * np.mean(without, axis=0))


# -- bad input ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def poses() -> tuple[np.ndarray, np.ndarray]:
    sim = simulate("eye-in-hand", 6, seed=1)
    return readonly(sim.T_base_gripper), readonly(sim.T_camera_target)


def test_mismatched_counts(poses: tuple[np.ndarray, np.ndarray]) -> None:
    G, C = poses
    msg = "`T_base_gripper` has 5 poses but `T_camera_target` has 6; they must be paired one to one."
    with pytest.raises(ShapeError, match=f"^{msg}$".replace("(", r"\(")):
        calibrate(G[:5], C, "eye-in-hand")
    with pytest.raises(ShapeError, match="`A` has 3 poses but `B` has 2"):
        solve_axxb(G[:3], C[:2])


@pytest.mark.parametrize(
    ("which", "index", "change"),
    [
        ("T_base_gripper", 2, "scale"),
        ("T_base_gripper", 4, "shear"),
        ("T_camera_target", 1, "reflection"),
        ("T_camera_target", 3, "bottom row"),
    ],
)
def test_non_rigid_matrices(poses: tuple[np.ndarray, np.ndarray], which: str, index: int, change: str) -> None:
    G, C = np.array(poses[0]), np.array(poses[1])
    T = G if which == "T_base_gripper" else C
    if change == "scale":
        T[index, :3, :3] *= 1.01
    elif change == "shear":
        T[index, 0, 1] += 0.01
    elif change == "reflection":
        T[index, :3, :3] = T[index, :3, :3] @ np.diag([1.0, 1.0, -1.0])
    else:
        T[index, 3, 0] = 1e-3
    with pytest.raises(NotRotationError, match=rf"^`{which}` is not a rigid transform at index \({index},\): "):
        calibrate(G, C, "eye-in-hand")


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_non_finite_input(poses: tuple[np.ndarray, np.ndarray], bad: float) -> None:
    G, C = np.array(poses[0]), np.array(poses[1])
    C[3, 0, 3] = bad
    with pytest.raises(NonFiniteError, match=r"^`T_camera_target` contains NaN or inf at index \(3,\)\.$"):
        calibrate(G, C, "eye-to-hand")
    dq = np.array(DualQuaternion.from_matrix(poses[0]))
    dq[2, 5] = bad
    with pytest.raises(NonFiniteError, match=r"^`T_base_gripper` contains NaN or inf at index \(2,\)\.$"):
        calibrate(dq, poses[1], "eye-in-hand")
    with pytest.raises(NonFiniteError, match=r"`A` contains NaN or inf at index \(2,\)"):
        solve_axxb(dq[:4], dq[:4])


def test_non_unit_dual_quaternions(poses: tuple[np.ndarray, np.ndarray]) -> None:
    dq = np.array(DualQuaternion.from_matrix(poses[1]))
    dq[4] *= 1.1
    with pytest.raises(NotUnitError, match=r"^`T_camera_target` is not a unit dual quaternion at index \(4,\)"):
        calibrate(poses[0], dq, "eye-in-hand")


def test_too_few_poses_and_motions(poses: tuple[np.ndarray, np.ndarray]) -> None:
    G, C = poses
    for n in (0, 1, 2):
        with pytest.raises(ShapeError, match=rf"^Hand-eye calibration needs at least 3 poses \(2 motions\), got {n}\."):
            calibrate(G[:n], C[:n], "eye-in-hand")
    for n in (0, 1):
        with pytest.raises(ShapeError, match=rf"^AX = XB needs at least 2 motions .*, got {n}\."):
            solve_axxb(G[:n], C[:n])


def test_unknown_strings(poses: tuple[np.ndarray, np.ndarray]) -> None:
    G, C = poses
    with pytest.raises(
        DualQuatError, match=r"^Expected `setup` to be 'eye-in-hand' or 'eye-to-hand', got 'eye_in_hand'\."
    ):
        calibrate(G, C, "eye_in_hand")
    with pytest.raises(DualQuatError, match="got None"):
        calibrate(G, C, None)  # type: ignore[arg-type]
    with pytest.raises(DualQuatError, match=r"^Expected `method` to be one of .*\bdaniilidis\b.*, got 'magic'\.$"):
        calibrate(G, C, "eye-in-hand", method="magic")
    with pytest.raises(DualQuatError, match=r"^Expected `method` to be one of .*\bdaniilidis\b.*, got 'magic'\.$"):
        solve_axxb(G, C, method="magic")
    with pytest.raises(
        DualQuatError, match=r"^Expected `pairs` to be 'spread', 'all' or 'consecutive', got 'random'\."
    ):
        calibrate(G, C, "eye-in-hand", pairs="random")
    with pytest.raises(DualQuatError, match="got 'random'"):
        select_pairs(6, "random")


@pytest.mark.parametrize(
    "shape", [(6, 3, 4), (6, 4, 3), (4, 4), (6, 16), (6, 7), (8,), (2, 6, 4, 4), (2, 3, 8)], ids=str
)
def test_wrong_shapes(poses: tuple[np.ndarray, np.ndarray], shape: tuple[int, ...]) -> None:
    bad = np.zeros(shape)
    text = rf"^Expected `T_base_gripper` to have shape \(N, 4, 4\) \(or \(N, 8\) dual quaternions\), got {shape}\."
    text = text.replace(f"{shape}", str(shape).replace("(", r"\(").replace(")", r"\)"))
    with pytest.raises(ShapeError, match=text):
        calibrate(bad, poses[1], "eye-in-hand")
    with pytest.raises(ShapeError, match="Expected `B` to have shape"):
        solve_axxb(poses[0], bad)


def test_single_dual_quaternion_is_not_a_batch(poses: tuple[np.ndarray, np.ndarray]) -> None:
    with pytest.raises(ShapeError, match=r"got \(8,\)"):
        calibrate(DualQuaternion.from_matrix(poses[0][0]), poses[1], "eye-in-hand")


@pytest.mark.parametrize("setup", SETUPS)
def test_inputs_are_never_mutated(setup: str) -> None:
    sim = simulate(setup, 8, seed=4, **NOISE)
    G, C = readonly(sim.T_base_gripper), readonly(sim.T_camera_target)
    G0, C0 = G.copy(), C.copy()
    calibrate(G, C, setup)
    calibrate_d(G, C, setup, pairs="consecutive")
    solve_axxb(G[:4], C[:4])
    assert_array_equal(G, G0)
    assert_array_equal(C, C0)
    # Writeable inputs, and (N, 8) arrays with negative signs (which the solver flips internally).
    Gw, Cw = np.array(G), -np.asarray(DualQuaternion.from_matrix(C))
    Cw0 = Cw.copy()
    calibrate(Gw, Cw, setup)
    calibrate_d(Gw, Cw, setup)
    solve_axxb(Cw[:5], Cw[:5])
    assert_array_equal(Gw, G0)
    assert_array_equal(Cw, Cw0)
    assert Gw.flags.writeable and Cw.flags.writeable


# -- pairs -----------------------------------------------------------------------------------------


def check_pairs(pairs: np.ndarray, n: int) -> None:
    assert pairs.ndim == 2 and pairs.shape[1] == 2
    assert np.issubdtype(pairs.dtype, np.integer)
    assert np.all(pairs[:, 0] < pairs[:, 1])
    assert pairs.min() >= 0 and pairs.max() < n
    assert len(np.unique(pairs, axis=0)) == len(pairs)
    assert_array_equal(np.unique(pairs), np.arange(n))  # every pose takes part


@pytest.mark.parametrize("n", [3, 7, 40])
def test_select_all_and_consecutive(n: int) -> None:
    all_pairs = select_pairs(n, "all")
    check_pairs(all_pairs, n)
    assert len(all_pairs) == n * (n - 1) // 2
    consecutive = select_pairs(n, "consecutive")
    check_pairs(consecutive, n)
    assert_array_equal(consecutive, np.stack([np.arange(n - 1), np.arange(1, n)], axis=1))
    # Below the cap, "spread" is every pair.
    assert_array_equal(select_pairs(n, "spread"), all_pairs)
    assert_array_equal(select_pairs(n), all_pairs)


def modular_strides(pairs: np.ndarray, n: int) -> np.ndarray:
    d = pairs[:, 1] - pairs[:, 0]
    return np.minimum(d, n - d)


def test_select_spread_respects_the_cap() -> None:
    pairs = select_pairs(1000, "spread", max_pairs=2000)
    check_pairs(pairs, 1000)
    assert 1000 <= len(pairs) <= 2000
    strides = modular_strides(pairs, 1000)
    assert strides.min() == 1  # short motions ...
    assert strides.max() >= 250  # ... and long ones
    assert len(select_pairs(60, "spread", max_pairs=200)) <= 200
    check_pairs(select_pairs(60, "spread", max_pairs=200), 60)


def test_select_spread_keeps_long_motions_for_many_poses() -> None:
    pairs = select_pairs(1500, "spread", max_pairs=2000)
    check_pairs(pairs, 1500)
    assert modular_strides(pairs, 1500).max() >= 1500 // 4


@pytest.mark.parametrize("strategy", ["all", "consecutive", "spread"])
@pytest.mark.parametrize("setup", SETUPS)
def test_calibrate_with_each_pair_strategy(setup: str, strategy: str) -> None:
    sim = simulate(setup, 30, seed=9)
    result = calibrate_d(sim.T_base_gripper, sim.T_camera_target, setup, pairs=strategy, max_pairs=100)
    assert_transform(result.X, sim.X, 1.0)
    assert_transform(result.Y, sim.Y, 1.0)
    expected = select_pairs(30, strategy, max_pairs=100)
    assert_array_equal(result.pairs, expected)
    assert result.diagnostics.n_motions == len(expected)
    if strategy == "spread":
        assert len(expected) <= 100


def test_ten_thousand_noisy_poses() -> None:
    sim = simulate("eye-to-hand", 10_000, seed=5, **NOISE)
    result = calibrate_d(sim.T_base_gripper, sim.T_camera_target, "eye-to-hand")
    check_pairs(result.pairs, 10_000)
    assert result.residual_rotation_deg.shape == (10_000,)
    rot, trans = errors(result.X, sim.X)
    assert rot < 0.05 and trans < 0.002  # N = 20 gives ~0.15 degrees, ~5 mm (see the notes)


# -- the result object ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def noisy_result() -> tuple[HandEyeResult, Any]:
    sim = simulate("eye-in-hand", 10, seed=12, **NOISE)
    return calibrate_d(sim.T_base_gripper, sim.T_camera_target, "eye-in-hand"), sim


def test_result_is_frozen(noisy_result: tuple[HandEyeResult, Any]) -> None:
    result, _ = noisy_result
    for name in ("X", "Y", "method", "pairs", "diagnostics", "singular_values"):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(result, name, None)
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.diagnostics.warnings = ()  # type: ignore[misc]
    for name in ("X", "Y", "pairs", "singular_values", "residual_rotation_deg", "residual_translation"):
        arr = getattr(result, name)
        assert not arr.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 0
    assert not result.diagnostics.dominant_axis.flags.writeable


def test_result_dual_quaternions(noisy_result: tuple[HandEyeResult, Any]) -> None:
    result, _ = noisy_result
    for T, dq in ((result.X, result.X_dq), (result.Y, result.Y_dq)):
        assert isinstance(dq, DualQuaternion) and dq.shape == ()
        ref = dq_oracle(T)
        assert_allclose(np.asarray(dq) * np.sign(np.asarray(dq)[0]), ref, rtol=0, atol=1e-12)
        assert_allclose(dq.as_matrix(), T, rtol=0, atol=1e-12)
    axxb = solve_axxb(*seed_motions(2))
    assert axxb.Y_dq is None
    assert_allclose(axxb.X_dq.as_matrix(), TX, rtol=0, atol=1e-9 * SEED_LENGTH)


@pytest.mark.parametrize("setup", SETUPS)
def test_residuals_and_rms(setup: str) -> None:
    """Per-pose residuals are the pose chain's discrepancy, as the docstring defines it."""
    sim = simulate(setup, 10, seed=13, **NOISE)
    G, C = sim.T_base_gripper, sim.T_camera_target
    result = calibrate_d(G, C, setup)
    if setup == "eye-in-hand":
        E = inv(result.Y) @ G @ result.X @ C
    else:
        E = inv(result.Y) @ inv(G) @ result.X @ C
    assert_allclose(result.residual_rotation_deg, angle_deg(E[:, :3, :3]), rtol=1e-9, atol=1e-12)
    assert_allclose(result.residual_translation, np.linalg.norm(E[:, :3, 3], axis=1), rtol=1e-9, atol=1e-15)
    assert result.residual_rotation_deg.min() > 0.01  # noisy data: not rounding
    assert result.rms_rotation_deg == pytest.approx(np.sqrt(np.mean(result.residual_rotation_deg**2)), rel=1e-14)
    assert result.rms_translation == pytest.approx(np.sqrt(np.mean(result.residual_translation**2)), rel=1e-14)
    # AX = XB: per motion, (X B)^-1 A X.
    A, B = motions_oracle(G, C, result.pairs, setup)
    axxb = solve_axxb(A, B)
    E = inv(axxb.X @ B) @ A @ axxb.X
    assert_allclose(axxb.residual_rotation_deg, angle_deg(E[:, :3, :3]), rtol=1e-9, atol=1e-12)
    assert_allclose(axxb.residual_translation, np.linalg.norm(E[:, :3, 3], axis=1), rtol=1e-9, atol=1e-15)
    assert_allclose(axxb.X, result.X, rtol=0, atol=1e-12)  # the same motions: the same X


@pytest.mark.parametrize("setup", SETUPS)
def test_diagnostics_match_a_direct_computation(setup: str) -> None:
    sim = simulate(setup, 9, seed=14, **NOISE)
    G, C = sim.T_base_gripper, sim.T_camera_target
    result = calibrate_d(G, C, setup, pairs="consecutive")
    diag = result.diagnostics
    A, _ = motions_oracle(G, C, result.pairs, setup)
    angles = angle_deg(A[:, :3, :3])
    assert diag.n_motions == 8 == len(result.pairs)
    assert diag.min_rotation_deg == pytest.approx(angles.min(), rel=1e-9)
    assert diag.max_rotation_deg == pytest.approx(angles.max(), rel=1e-9)
    assert diag.median_rotation_deg == pytest.approx(np.median(angles), rel=1e-9)
    assert diag.min_rotation_deg >= 10.0  # the simulator's minimum step between consecutive stations
    assert diag.axis_frame == FRAMES[setup][2]
    sv = result.singular_values
    assert diag.null_separation == pytest.approx(sv[6] / sv[5], rel=1e-12)
    assert 0.1 < diag.axis_spread <= 1.0 and 0.0 <= diag.axis_spread_3d <= diag.axis_spread
    assert np.linalg.norm(diag.dominant_axis) == pytest.approx(1.0, abs=1e-12)
    assert diag.warnings == ()
    # A small motion set: the largest rotation below 5 degrees is reported in words.
    small = np.stack([transform(rotvec(v), [0.01, 0.02, 0.0]) for v in ([0.02, 0, 0], [0, 0.03, 0], [0, 0, 0.01])])
    weak = solve_axxb(small, inv(TX) @ small @ TX).diagnostics
    assert weak.max_rotation_deg == pytest.approx(np.degrees(0.03), rel=1e-9)
    assert any(w.startswith("The largest rotation between stations is only 1.7 degrees") for w in weak.warnings)
