"""Tests of the default hand-eye pipeline, ``calibrate(..., method="auto")``, part by part.

Layers (issue 5): the residual model of :mod:`dualquat.handeye.model` (zero at the
truth, analytic Jacobians against central differences, the robot-noise Jacobian against
the simulator's perturbation); the noise model (whitened residuals at the truth have
unit covariance); the estimation of the noise levels (against the Cramer-Rao bound of
the variance parameters, computed here); the refinement (start independence, better than
the closed form, robust losses); the covariance (symmetric positive definite, sqrt-trace
sigmas, equal to the inverse Fisher information, agreeing with the observed spread);
the screening and the robust start of :mod:`dualquat.handeye.pipeline`; and ``calibrate``
end to end (exact data, outliers, few poses, the result's fields).

All data come from :func:`dualquat.handeye.simulate` with fixed seeds, so every
statistical check is deterministic; each tolerance is stated in standard errors of the
quantity it bounds (or in measured values where the quantity is deterministic).

Oracles are independent of the library: scipy's Rotation for Exp / log / angles, the
perturbation ``X <- [R_X Exp(α), t_X + a]`` rebuilt here, the documented
``Σ_i = diag(σ_rc² I, σ_t² I) + σ_rg² J_g,rot J_g,rotᵀ`` rebuilt here, and the Gaussian
Fisher information of the three variance parameters written out here.

Sign of the robot-noise Jacobian: the module docstring says ``J_g,i`` is the Jacobian of
``r_i`` with respect to the robot's measurement noise, i.e. ``r(G_true ⊕ δ) ≈ r(G_true) +
J_g δ`` with the simulator's ``⊕`` (``R -> R Exp(δω)``, ``t -> t + δt``); that is what
:func:`test_robot_noise_jacobian_maps_measurement_noise_into_the_residual` checks (and
that ``-J_g`` is wrong).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.spatial.transform import Rotation

import dualquat.handeye.pipeline.auto as solve_module
from dualquat import _core
from dualquat.errors import DualQuatError
from dualquat.handeye import calibrate, simulate
from dualquat.handeye.model import (
    ROUNDING_FLOOR,
    NoiseLevels,
    fisher_information,
    mahalanobis,
    pose_residuals,
    refine,
)
from dualquat.handeye.pipeline.robust_start import MAX_SAMPLES, robust_start
from dualquat.handeye.pipeline.screening import screw_consistency
from dualquat.handeye.result import HandEyeResult, Sigma
from dualquat.handeye.simulation import SimulatedPoses

Array = np.ndarray
SETUPS = ["eye-in-hand", "eye-to-hand"]
UNITS = ["m", "mm"]
# OpenCV's synthetic protocol (issue 5): camera (0.002 rad, 0.005 m), robot (0.001 rad, 0.001 m).
CAMERA_NOISE = (0.002, 0.005)
ROBOT_NOISE = (0.001, 0.001)
# The stopping rule's floor: log(1 - 0.999) / log(1 - 0.5³) = 51.7, so 52 samples.
MIN_SAMPLES = int(np.ceil(np.log(1 - 0.999) / np.log(1 - 0.5**3)))


# -- oracles and helpers -----------------------------------------------------------------------


def exp_so3(v: Array) -> Array:
    return Rotation.from_rotvec(v).as_matrix()


def angle(R: Array) -> float:
    """Rotation angle (radians) of a rotation matrix, scipy."""
    return float(Rotation.from_matrix(R).magnitude())


def update(X: Array, Y: Array, delta: Array) -> tuple[Array, Array]:
    """The documented perturbation X <- [R_X Exp(α), t_X + a], Y <- [R_Y Exp(β), t_Y + b]."""
    X2, Y2 = np.array(X, dtype=float), np.array(Y, dtype=float)
    X2[:3, :3] = X[:3, :3] @ exp_so3(delta[0:3])
    X2[:3, 3] = X[:3, 3] + delta[3:6]
    Y2[:3, :3] = Y[:3, :3] @ exp_so3(delta[6:9])
    Y2[:3, 3] = Y[:3, 3] + delta[9:12]
    return X2, Y2


def perturb_poses(T: Array, dw: Array, dt: Array) -> Array:
    """The simulator's measurement noise on every pose: R -> R Exp(δω), t -> t + δt."""
    out = np.array(T, dtype=float)
    out[:, :3, :3] = T[:, :3, :3] @ exp_so3(dw)
    out[:, :3, 3] = T[:, :3, 3] + dt
    return out


def x_error(X: Array, sim: SimulatedPoses) -> tuple[float, float]:
    """(rotation error angle in radians, translation error length in metres) of an estimate of X."""
    return angle(X[:3, :3].T @ sim.X[:3, :3]), float(np.linalg.norm(X[:3, 3] - sim.X[:3, 3])) / sim.length_scale


def unitless(J: Array, length: float, rows: int, cols: int) -> Array:
    """J with translation rows divided and translation columns multiplied by `length` (O(1) entries)."""
    r = np.where(np.arange(rows) % 6 < 3, 1.0, 1.0 / length)
    c = np.where(np.arange(cols) % 6 < 3, 1.0, length)
    return J * r[:, None] * c[None, :]


def residual_covariances(Jg: Array, noise: NoiseLevels) -> Array:
    """The documented Σ_i = diag(σ_rc² I, σ_t² I) + σ_rg² J_g,rot J_g,rotᵀ, ``(N, 6, 6)``."""
    Jr = Jg[:, :, :3]
    S = noise.robot_rotation**2 * (Jr @ np.swapaxes(Jr, -1, -2))
    S[:, :3, :3] += noise.camera_rotation**2 * np.eye(3)
    S[:, 3:, 3:] += noise.translation**2 * np.eye(3)
    return S


def whiten(r: Array, S: Array) -> Array:
    K = np.linalg.cholesky(S)
    return np.linalg.solve(K, r[..., None])[..., 0]


def noise_levels(sim: SimulatedPoses) -> NoiseLevels:
    """The simulator's noise in the data's length unit."""
    L = sim.length_scale
    return NoiseLevels.from_sides(
        robot=(sim.robot_noise[0], sim.robot_noise[1] * L), camera=(sim.camera_noise[0], sim.camera_noise[1] * L)
    )


def relative_crb(Jg: Array, noise: NoiseLevels) -> Array:
    """Cramer-Rao relative standard deviations of (σ_rc, σ_t, σ_rg) from zero-mean Gaussian residuals.

    For r_i ~ N(0, Σ_i(θ)) with θ = (σ_rc², σ_t², σ_rg²): I_ab = ½ Σ_i tr(Σ_i⁻¹ ∂_a Σ_i Σ_i⁻¹ ∂_b Σ_i);
    sd(σ)/σ = sd(σ²) / (2 σ²).
    """
    S = residual_covariances(Jg, noise)
    Si = np.linalg.inv(S)
    Jr = Jg[:, :, :3]
    D = np.zeros((3, *S.shape))
    D[0][:, :3, :3] = np.eye(3)
    D[1][:, 3:, 3:] = np.eye(3)
    D[2] = Jr @ np.swapaxes(Jr, -1, -2)
    P = np.einsum("nij,anjk->anik", Si, D)
    info = 0.5 * np.einsum("anij,bnji->ab", P, P)
    var = np.array([noise.camera_rotation**2, noise.translation**2, noise.robot_rotation**2])
    return np.sqrt(np.diag(np.linalg.inv(info))) / (2 * var)


def dq(T: Array) -> Array:
    return _core.mattodq(np.asarray(T))


# -- pose_residuals ------------------------------------------------------------------------------


@pytest.mark.parametrize("units", UNITS)
@pytest.mark.parametrize("setup", SETUPS)
def test_residuals_vanish_at_the_truth_on_exact_data(setup: str, units: str) -> None:
    sim = simulate(setup, 12, units=units, seed=3)
    r, J, Jg = pose_residuals(sim.X, sim.Y, sim.T_base_gripper, sim.T_camera_target, setup)
    assert r.shape == (12, 6) and J is not None and J.shape == (12, 6, 12)
    assert Jg is not None and Jg.shape == (12, 6, 6)
    # Measured: |r_rot| <= 1e-16 rad, |r_t| <= 5e-16 m (relative); 1e-13 leaves 200x for rounding.
    assert np.abs(r[:, :3]).max() < 1e-13
    assert np.abs(r[:, 3:]).max() < 1e-13 * sim.length_scale
    # ... and they are not zero away from it (0.01 rad is visible in the rotation residual).
    X2, _ = update(sim.X, sim.Y, np.r_[0.01, 0, 0, np.zeros(9)])
    r2, _, _ = pose_residuals(X2, sim.Y, sim.T_base_gripper, sim.T_camera_target, setup, jacobians=False)
    assert_allclose(np.linalg.norm(r2[:, :3], axis=1), 0.01, rtol=1e-6)


def _fd_jacobian(X: Array, Y: Array, G: Array, C: Array, setup: str, length: float) -> Array:
    """Central differences of the residual under the documented perturbation of X and Y, (N, 6, 12)."""
    cols = []
    for k in range(12):
        h = 1e-6 if k % 6 < 3 else 1e-6 * length
        d = np.zeros(12)
        d[k] = h
        rp = pose_residuals(*update(X, Y, d), G, C, setup, jacobians=False)[0]
        rm = pose_residuals(*update(X, Y, -d), G, C, setup, jacobians=False)[0]
        cols.append((rp - rm) / (2 * h))
    return np.stack(cols, axis=-1)


@pytest.mark.parametrize("where", ["truth", "away"])
@pytest.mark.parametrize("units", UNITS)
@pytest.mark.parametrize("setup", SETUPS)
def test_jacobian_matches_central_differences(setup: str, units: str, where: str) -> None:
    sim = simulate(setup, 10, units=units, seed=3, robot_noise=(0.01, 0.01), camera_noise=(0.02, 0.02))
    L = sim.length_scale
    X, Y = sim.X, sim.Y
    if where == "away":  # 3 degrees and 3 cm off, with noisy data: residual rotations up to ~0.15 rad
        off = np.r_[
            0.05, -0.03, 0.04, [0.02 * L, 0.01 * L, -0.03 * L], 0.03, 0.02, -0.05, [0.01 * L, 0.02 * L, 0.03 * L]
        ]
        X, Y = update(X, Y, off)
    G, C = sim.T_base_gripper, sim.T_camera_target
    _, J, _ = pose_residuals(X, Y, G, C, setup)
    assert J is not None
    fd = _fd_jacobian(X, Y, G, C, setup, L)
    # Unit-free entries are O(1); central differences with h = 1e-6 have truncation error
    # O(h²) ~ 1e-12 and rounding O(1e-16 / 1e-6) ~ 1e-10 (measured max 2.8e-10): 1e-7 absolute.
    assert_allclose(unitless(J, L, 6, 12), unitless(fd, L, 6, 12), rtol=0, atol=1e-7)


def _fd_robot_noise(X: Array, Y: Array, G: Array, C: Array, setup: str, length: float) -> Array:
    """Central differences of the residual when the measured robot poses get the simulator's noise, (N, 6, 6)."""
    n = len(G)
    out = np.zeros((n, 6, 6))
    for k in range(6):
        h = 1e-6 if k < 3 else 1e-6 * length
        d = np.zeros(6)
        d[k] = h
        Gp = perturb_poses(G, np.tile(d[:3], (n, 1)), np.tile(d[3:], (n, 1)))
        Gm = perturb_poses(G, np.tile(-d[:3], (n, 1)), np.tile(-d[3:], (n, 1)))
        rp = pose_residuals(X, Y, Gp, C, setup, jacobians=False)[0]
        rm = pose_residuals(X, Y, Gm, C, setup, jacobians=False)[0]
        out[:, :, k] = (rp - rm) / (2 * h)
    return out


@pytest.mark.parametrize("units", UNITS)
@pytest.mark.parametrize("setup", SETUPS)
def test_robot_noise_jacobian_maps_measurement_noise_into_the_residual(setup: str, units: str) -> None:
    sim = simulate(setup, 10, units=units, seed=4)
    L = sim.length_scale
    G, C = sim.T_base_gripper, sim.T_camera_target
    _, _, Jg = pose_residuals(sim.X, sim.Y, G, C, setup)
    assert Jg is not None
    fd = _fd_robot_noise(sim.X, sim.Y, G, C, setup, L)
    # Measured max 2e-10 (unit-free); 1e-7 as for J.  The sign is +: J_g = ∂r/∂(δω, δt).
    assert_allclose(unitless(Jg, L, 6, 6), unitless(fd, L, 6, 6), rtol=0, atol=1e-7)
    assert np.abs(unitless(Jg + fd, L, 6, 6)).max() > 0.5  # -J_g is far off: the sign matters


@pytest.mark.parametrize("setup", SETUPS)
def test_robot_noise_jacobian_away_from_the_truth(setup: str) -> None:
    """Away from the truth the translation rows stay exact; the rotation rows omit J_l⁻¹(r_rot).

    ``log(Exp(M δ) Exp(φ)) = φ + J_l⁻¹(φ) M δ``: pose_residuals returns M (first order in
    the noise, the same as J_l⁻¹(φ) M to O(|φ|)), so the rotation rows differ by about |φ|/2.
    """
    sim = simulate(setup, 10, seed=3, robot_noise=(0.01, 0.01), camera_noise=(0.02, 0.02))
    G, C = sim.T_base_gripper, sim.T_camera_target
    off = np.r_[0.05, -0.03, 0.04, 0.02, 0.01, -0.03, 0.03, 0.02, -0.05, 0.01, 0.02, 0.03]
    X, Y = update(sim.X, sim.Y, off)
    r, _, Jg = pose_residuals(X, Y, G, C, setup)
    assert Jg is not None
    fd = _fd_robot_noise(X, Y, G, C, setup, 1.0)
    assert_allclose(Jg[:, 3:], fd[:, 3:], rtol=0, atol=1e-7)
    phi = np.linalg.norm(r[:, :3], axis=1)
    gap = np.abs(Jg[:, :3] - fd[:, :3]).max(axis=(1, 2))
    # The Jacobian of a rotation block has norm 1, so the gap is below |φ| (measured gap / |φ| <= 0.48).
    assert np.all(gap <= 0.6 * phi + 1e-7)
    assert gap.max() > 1e-3  # the omission is real (not a test artefact)


# -- the noise model ------------------------------------------------------------------------------

NOISE_SETTINGS = {
    "balanced": ((0.001, 0.001), (0.002, 0.002)),
    "robot-dominated": ((0.003, 0.0005), (0.0005, 0.002)),
    "robot-only": ((0.002, 0.003), (0.0, 0.0)),
}


@pytest.mark.parametrize("setting", list(NOISE_SETTINGS))
@pytest.mark.parametrize("setup", SETUPS)
def test_whitened_residuals_at_the_truth_have_unit_covariance(setup: str, setting: str) -> None:
    robot, camera = NOISE_SETTINGS[setting]
    n = 2000
    sim = simulate(setup, n, robot_noise=robot, camera_noise=camera, seed=11)
    noise = NoiseLevels.from_sides(robot=robot, camera=camera)
    G, C = sim.T_base_gripper, sim.T_camera_target
    r, _, Jg = pose_residuals(sim.X, sim.Y, G, C, setup)
    assert Jg is not None
    w = whiten(r, residual_covariances(Jg, noise))
    # mahalanobis() is the norm of the same whitened residual.
    assert_allclose(mahalanobis(sim.X, sim.Y, G, C, setup, noise), np.linalg.norm(w, axis=1), rtol=1e-10)
    M = w.T @ w / n
    # For unit Gaussians the entries of mean(w wᵀ) have standard errors sqrt(2/N) = 0.032
    # (diagonal) and 1/sqrt(N) = 0.022 (off-diagonal); 0.15 is 4.7 and 6.7 of them
    # (measured max deviation 0.073 over the six cases).
    assert np.abs(M - np.eye(6)).max() < 0.15
    assert np.abs(w.mean(axis=0)).max() < 0.1  # standard error 0.022
    # mean |w|² = 6 with standard error sqrt(12 / N) = 0.077.
    assert abs(np.mean(np.sum(w * w, axis=1)) - 6) < 0.4
    # The robot's rotation noise matters: leaving it out of the model fails the same check
    # (measured deviation 0.25 balanced, 37 robot-dominated).
    if noise.camera_rotation > 0:
        w0 = whiten(r, residual_covariances(Jg, dataclasses.replace(noise, robot_rotation=0.0)))
        assert np.abs(w0.T @ w0 / n - np.eye(6)).max() > 0.2


# -- estimating the noise levels ------------------------------------------------------------------

VARIANCE_SETTINGS = {
    "camera-dominated": ((0.0005, 0.0005), (0.003, 0.003)),
    "balanced": ((0.001, 0.001), (0.002, 0.002)),
    "robot-dominated": ((0.003, 0.0005), (0.0005, 0.002)),
}
_STALL_REASON = (
    "BUG: refine's noise estimation (_estimate_variances) hands L-BFGS-B an unscaled objective "
    "(sum of N log-dets, |f| ~ 2e4, huge gradient): on robot-dominated eye-in-hand data (N=300, "
    "seed 0) it stops after one iteration at its starting guess σ_rg = σ_rc / 2 exactly "
    "(σ_rg 0.0015 vs true 0.003: 14 Cramer-Rao sd off; σ_t +16 %: 6.5 sd; the optimum's -2 log-likelihood "
    "is 142 lower); "
    "dividing the objective by |f(x0)| fixes it."
)


@pytest.mark.parametrize(
    ("setup", "setting"),
    [
        ("eye-in-hand", "camera-dominated"),
        ("eye-in-hand", "balanced"),
        pytest.param("eye-in-hand", "robot-dominated"),
        ("eye-to-hand", "camera-dominated"),
        ("eye-to-hand", "balanced"),
        ("eye-to-hand", "robot-dominated"),
    ],
)
def test_refine_estimates_the_noise_levels(setup: str, setting: str) -> None:
    robot, camera = VARIANCE_SETTINGS[setting]
    n = 300
    sim = simulate(setup, n, robot_noise=robot, camera_noise=camera, seed=0)
    truth = NoiseLevels.from_sides(robot=robot, camera=camera)
    G, C = sim.T_base_gripper, sim.T_camera_target
    ref = refine(G, C, setup, sim.X, sim.Y)
    est = ref.noise
    # Which levels the data determine depends on the geometry: the robot's rotation noise
    # is told from the camera's only through the lever arm it induces on the translation
    # residual.  The tolerance of each is 4 of its Cramer-Rao standard deviations (computed
    # from the model at the truth) plus 0.03 for the fitted unknowns (REML) and the
    # first-order model; where the bound is above 1/4 the lower side is vacuous.  Measured
    # Cramer-Rao relative sd at N = 300: translation 0.024 everywhere; σ_rc 0.05 (eye-in-hand,
    # camera-dominated) to 3.6 (eye-to-hand, robot-dominated); σ_rg 0.036 (eye-in-hand,
    # robot-dominated) to 5 (eye-to-hand, camera-dominated).
    _, _, Jg = pose_residuals(sim.X, sim.Y, G, C, setup)
    assert Jg is not None
    crb = relative_crb(Jg, truth)
    got = np.array([est.camera_rotation, est.translation, est.robot_rotation])
    want = np.array([truth.camera_rotation, truth.translation, truth.robot_rotation])
    rel = got / want - 1
    assert np.all(np.abs(rel) <= 4 * crb + 0.03), (rel, crb)
    assert crb[1] < 0.03  # the combined translation level is always well determined
    # The total rotation variance σ_rc² + σ_rg² is the variance of the 3N rotation residuals
    # (the rotation block of J_g is a rotation): relative sd 1/sqrt(6N) = 0.024; 4 sd + 0.03.
    total = np.hypot(est.camera_rotation, est.robot_rotation) / np.hypot(truth.camera_rotation, truth.robot_rotation)
    assert abs(total - 1) < 4 / np.sqrt(6 * n) + 0.03
    # Measured at these seeds: translation within 4.5 %, total rotation within 1.6 %.


def test_noise_estimate_leaves_its_starting_guess() -> None:
    """The estimate is not the initial guess σ_rg = σ_rc / 2 of refine (on data where that is wrong)."""
    sim = simulate("eye-in-hand", 300, robot_noise=(0.003, 0.0005), camera_noise=(0.0005, 0.002), seed=1)
    est = refine(sim.T_base_gripper, sim.T_camera_target, "eye-in-hand", sim.X, sim.Y).noise
    assert abs(est.robot_rotation / est.camera_rotation - 0.5) > 0.1
    assert abs(est.robot_rotation / 0.003 - 1) < 0.15  # Cramer-Rao sd 0.041; measured -0.2 %


def test_calibrate_survives_robot_dominated_noise() -> None:
    robot, camera = (0.003, 0.0005), (0.0005, 0.002)
    sim = simulate("eye-in-hand", 300, robot_noise=robot, camera_noise=camera, seed=3)
    res = calibrate(sim.T_base_gripper, sim.T_camera_target, "eye-in-hand")
    assert res.noise is not None
    assert abs(res.noise.robot_rotation / 0.003 - 1) < 0.2  # Cramer-Rao sd about 0.04


@pytest.mark.parametrize("units", UNITS)
@pytest.mark.parametrize("setup", SETUPS)
def test_exact_data_give_noise_at_the_rounding_floor(setup: str, units: str) -> None:
    sim = simulate(setup, 12, units=units, seed=6)
    G, C = sim.T_base_gripper, sim.T_camera_target
    ref = refine(G, C, setup, sim.X, sim.Y)
    length = np.sqrt(np.mean(np.sum(C[:, :3, 3] ** 2, axis=1)))  # RMS camera-to-target distance
    assert ref.noise.camera_rotation == pytest.approx(ROUNDING_FLOOR, rel=1e-9)
    assert ref.noise.robot_rotation == pytest.approx(ROUNDING_FLOOR, rel=1e-9)
    assert ref.noise.translation == pytest.approx(ROUNDING_FLOOR * length, rel=1e-9)
    res = calibrate(G, C, setup)
    assert res.inliers.all()
    assert res.noise is not None
    assert res.noise.translation == pytest.approx(ref.noise.translation, rel=1e-9)
    assert res.noise.camera_rotation == pytest.approx(ROUNDING_FLOOR, rel=1e-9)


# -- refinement ---------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("setup", "units", "known"),
    [(s, u, True) for s in SETUPS for u in UNITS] + [(s, "m", False) for s in SETUPS],
)
def test_refine_from_a_perturbed_start_matches_refine_from_the_truth(setup: str, units: str, known: bool) -> None:
    sim = simulate(setup, 30, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, units=units, seed=2)
    L = sim.length_scale
    G, C = sim.T_base_gripper, sim.T_camera_target
    noise = noise_levels(sim) if known else None
    # 2-4 degrees and 2-4 cm off in X and in Y.
    off = np.r_[
        np.radians([3, -2, 2]), L * np.r_[0.02, -0.01, 0.02], np.radians([-2, 3, 1]), L * np.r_[-0.02, 0.03, 0.01]
    ]
    X0, Y0 = update(sim.X, sim.Y, off)
    a = refine(G, C, setup, sim.X, sim.Y, noise=noise)
    b = refine(G, C, setup, X0, Y0, noise=noise)
    # With known noise the two ends stop up to 5e-7 rad and 3e-6 of L apart (measured; the
    # LM accepts a step only if the full cost drops, but steps along Gauss-Newton, which
    # ignores how Σ_i depends on X and Y, so it halts a little short of the Gauss-Newton
    # fixed point); with estimated noise 6e-9.  1e-5 is < 1 % of the estimate's own sigma
    # (1.2e-3 rad, 2-5e-3 of L).
    for A, B in ((a.X, b.X), (a.Y, b.Y)):
        assert angle(A[:3, :3].T @ B[:3, :3]) < 1e-5
        assert np.linalg.norm(A[:3, 3] - B[:3, 3]) < 1e-5 * L
    if not known:
        # The well-determined noise levels agree as well (measured 4e-7 relative).
        assert b.noise.translation == pytest.approx(a.noise.translation, rel=1e-3)
        tot_a = np.hypot(a.noise.camera_rotation, a.noise.robot_rotation)
        assert np.hypot(b.noise.camera_rotation, b.noise.robot_rotation) == pytest.approx(tot_a, rel=1e-3)


# 50 trials per setup (100 in all) at 20 poses under OpenCV's noise protocol, shared by the
# covariance, the closed-form comparison and the outlier tests.
N_TRIALS = 50


@pytest.fixture(scope="module")
def auto_trials() -> dict[str, dict[str, Array]]:
    truth_noise = NoiseLevels.from_sides(robot=ROBOT_NOISE, camera=CAMERA_NOISE)
    out: dict[str, dict[str, Array]] = {}
    for setup in SETUPS:
        rows = []
        for seed in range(N_TRIALS):
            sim = simulate(setup, 20, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=seed)
            G, C = sim.T_base_gripper, sim.T_camera_target
            res = calibrate(G, C, setup)
            dan = calibrate(G, C, setup, method="daniilidis")
            crb = np.linalg.inv(fisher_information(sim.X, sim.Y, G, C, setup, truth_noise))
            assert res.X_sigma is not None
            rows.append(
                (
                    *x_error(res.X, sim),
                    np.radians(res.X_sigma.rotation_deg),
                    res.X_sigma.translation,
                    *x_error(dan.X, sim),
                    np.trace(crb[:3, :3]),
                    np.trace(crb[3:6, 3:6]),
                )
            )
        a = np.array(rows)
        names = ("rot", "tra", "sig_rot", "sig_tra", "dan_rot", "dan_tra", "crb_rot", "crb_tra")
        out[setup] = dict(zip(names, a.T, strict=True))
    return out


@pytest.mark.parametrize("setup", SETUPS)
def test_auto_is_at_least_as_accurate_as_daniilidis(setup: str, auto_trials: dict[str, dict[str, Array]]) -> None:
    t = {k: v[:20] for k, v in auto_trials[setup].items()}
    # Daniilidis conditioned by ten times the RMS translation is already efficient here
    # (mean-error ratios auto / Daniilidis over these 20 seeds, measured: rotation 1.005,
    # translation 1.027 eye-in-hand; 0.901 and 0.885 eye-to-hand), so the refinement
    # can match it in eye-in-hand and improves on it in eye-to-hand.  Bounds: the
    # measured ratios plus about 2 bootstrap standard deviations (0.03-0.05).
    if setup == "eye-in-hand":
        assert t["rot"].mean() < 1.1 * t["dan_rot"].mean()
        assert t["tra"].mean() < 1.1 * t["dan_tra"].mean()
    else:
        assert t["rot"].mean() < t["dan_rot"].mean()
        assert t["tra"].mean() < t["dan_tra"].mean()


@pytest.mark.parametrize("setup", SETUPS)
def test_robust_losses_limit_the_influence_of_one_gross_outlier(setup: str) -> None:
    # One pose of 20 with a 10 degree / 5 cm error on the camera measurement.
    sim = simulate(setup, 20, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, outlier_fraction=0.05, seed=0)
    assert sim.outliers.sum() == 1
    G, C = sim.T_base_gripper, sim.T_camera_target
    start = calibrate(G, C, setup, method="daniilidis")
    good = ~sim.outliers
    for noise in (noise_levels(sim), None):
        clean = refine(G[good], C[good], setup, start.X, start.Y, noise=noise)

        def influence(loss: str, noise: NoiseLevels | None = noise, clean: Any = clean) -> tuple[float, float]:
            ref = refine(G, C, setup, start.X, start.Y, noise=noise, loss=loss)
            return (
                angle(ref.X[:3, :3].T @ clean.X[:3, :3]),
                float(np.linalg.norm(ref.X[:3, 3] - clean.X[:3, 3])),
            )

        lin = influence("linear")
        # With the noise known the outlier's Mahalanobis norm is ~67 and Huber / Cauchy cut
        # its pull on X (1.4-1.6 degrees, 12-43 mm with the linear loss) by 15-250x (measured
        # ratios 0.004-0.065); with the noise estimated from the same data the outlier
        # inflates the noise estimate (that estimate is not robust), its norm drops to ~9
        # and the ratios are 0.23-0.61.  Bounds: 0.3 known, 0.7 estimated.
        bound = 0.3 if noise is not None else 0.7
        assert lin[0] > 0.2 * np.pi / 180  # the outlier does pull the linear loss (> 0.2 degrees)
        for loss in ("huber", "cauchy"):
            rob = influence(loss)
            assert rob[0] < bound * lin[0], (loss, rob, lin)
            assert rob[1] < bound * lin[1], (loss, rob, lin)


def test_an_unknown_loss_is_an_error() -> None:
    sim = simulate("eye-in-hand", 8, seed=1)
    G, C = sim.T_base_gripper, sim.T_camera_target
    with pytest.raises(DualQuatError, match=r"Expected `loss` to be one of linear, huber, cauchy, got 'l2'"):
        refine(G, C, "eye-in-hand", sim.X, sim.Y, loss="l2")
    with pytest.raises(DualQuatError, match="`loss`"):
        calibrate(G, C, "eye-in-hand", loss="l2")


def test_an_unknown_loss_is_an_error_for_every_method() -> None:
    sim = simulate("eye-in-hand", 8, seed=1)
    with pytest.raises(DualQuatError, match="`loss`"):
        calibrate(sim.T_base_gripper, sim.T_camera_target, "eye-in-hand", method="park", loss="l2")


# -- covariance --------------------------------------------------------------------------------------


@pytest.mark.parametrize("setup", SETUPS)
def test_covariance_is_symmetric_positive_definite_and_sigmas_are_root_traces(setup: str) -> None:
    sim = simulate(setup, 20, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=7)
    res = calibrate(sim.T_base_gripper, sim.T_camera_target, setup)
    cov = res.covariance
    assert cov is not None and cov.shape == (12, 12)
    assert_allclose(cov, cov.T, rtol=0, atol=1e-12 * np.abs(cov).max())  # measured 5e-16 relative
    assert np.linalg.eigvalsh(0.5 * (cov + cov.T)).min() > 0
    assert res.X_sigma is not None and res.Y_sigma is not None
    for sigma, block in ((res.X_sigma, cov[:6, :6]), (res.Y_sigma, cov[6:, 6:])):
        assert sigma.rotation_deg == pytest.approx(np.degrees(np.sqrt(np.trace(block[:3, :3]))), rel=1e-12)
        assert sigma.translation == pytest.approx(np.sqrt(np.trace(block[3:, 3:])), rel=1e-12)
    assert Sigma.from_covariance(cov[:6, :6]) == res.X_sigma


@pytest.mark.parametrize("units", UNITS)
@pytest.mark.parametrize("setup", SETUPS)
def test_covariance_with_known_noise_is_the_inverse_fisher_information(setup: str, units: str) -> None:
    sim = simulate(
        setup, 20, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, outlier_fraction=0.1, units=units, seed=4
    )
    noise = noise_levels(sim)
    res = calibrate(sim.T_base_gripper, sim.T_camera_target, setup, noise=noise)
    assert res.noise == noise
    assert_array_equal(res.inliers, ~sim.outliers)
    inl = res.inliers
    info = fisher_information(res.X, res.Y, sim.T_base_gripper[inl], sim.T_camera_target[inl], setup, noise)
    assert res.covariance is not None
    # Measured 2e-15 (m) to 2e-14 (mm) of the largest entry.
    assert_allclose(res.covariance, np.linalg.inv(info), rtol=0, atol=1e-10 * np.abs(res.covariance).max())


@pytest.mark.parametrize("setup", SETUPS)
def test_reported_sigma_matches_the_observed_spread(setup: str, auto_trials: dict[str, dict[str, Array]]) -> None:
    t = auto_trials[setup]
    # The squared error of one trial has relative sd between sqrt(2/3) (isotropic) and sqrt(2)
    # (one dominant direction); over 50 trials the RMS error has relative sd 0.06-0.10, so
    # 25 % is 2.5-4 sd (and the noise levels are themselves estimated from 20 poses).
    # Measured ratios RMS error / mean sigma over these 50 trials: eye-in-hand rotation 1.04,
    # translation 1.01; eye-to-hand 1.11 and 1.08 (over 100 trials: 1.02, 1.03, 1.05, 1.00).
    for err, sig in (("rot", "sig_rot"), ("tra", "sig_tra")):
        rms = np.sqrt(np.mean(t[err] ** 2))
        assert rms / t[sig].mean() == pytest.approx(1.0, abs=0.25), (err, rms, t[sig].mean())
        # Per trial, normalised by its own sigma: mean (err / sigma)² about 1 (measured 1.04-1.23).
        assert np.mean((t[err] / t[sig]) ** 2) == pytest.approx(1.0, abs=0.5)


@pytest.mark.parametrize("setup", SETUPS)
def test_auto_is_near_the_cramer_rao_bound(setup: str, auto_trials: dict[str, dict[str, Array]]) -> None:
    t = auto_trials[setup]
    # MSE of X over 50 trials against the mean trace of inv(Fisher) at the truth with the
    # true noise.  Measured: eye-in-hand 1.05 (rotation), 0.94 (translation); eye-to-hand
    # 1.18 and 1.10 (100 trials: 1.00, 0.99, 1.07, 0.98).  The MSE of 50 trials has relative
    # sd 0.12-0.2; issue 5's 1.15x target belongs to the benchmark's larger runs.
    for err, crb in (("rot", "crb_rot"), ("tra", "crb_tra")):
        ratio = np.mean(t[err] ** 2) / np.mean(t[crb])
        assert 0.7 < ratio < 1.4, (err, ratio)


# -- screening ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("setup", SETUPS)
def test_screw_consistency_flags_gross_errors(setup: str) -> None:
    for seed in range(5):
        sim = simulate(setup, 20, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, outlier_fraction=0.2, seed=seed)
        score = screw_consistency(dq(sim.T_base_gripper), dq(sim.T_camera_target), setup)
        good, bad = score[~sim.outliers], score[sim.outliers]
        assert score.shape == (20,) and len(bad) == 4
        # Measured: good poses median 0.78-0.96, max 1.7; outliers min 10.1.  (With 20 % outliers
        # 36 % of the motions touch one, so the global median scale sits above the clean
        # median and good poses read a little below 1.)
        assert 0.5 < np.median(good) < 1.5
        assert good.max() < 2.5
        assert bad.min() > 3


@pytest.mark.parametrize("setup", SETUPS)
def test_screw_consistency_is_about_one_without_outliers(setup: str) -> None:
    sim = simulate(setup, 20, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=3)
    score = screw_consistency(dq(sim.T_base_gripper), dq(sim.T_camera_target), setup)
    assert 0.7 < np.median(score) < 1.6  # measured 1.2, max 2.0 (hypot of two unit-median errors / sqrt 2)
    assert score.max() < 3


# -- sampling -----------------------------------------------------------------------------------------


def _start(sim: SimulatedPoses, seed: int | None = 0, **kw: Any) -> Any:
    G, C = dq(sim.T_base_gripper), dq(sim.T_camera_target)
    return robust_start(G, C, sim.setup, screw_consistency(G, C, sim.setup), seed=seed, **kw)


@pytest.mark.parametrize("setup", SETUPS)
def test_robust_start_is_reproducible(setup: str) -> None:
    sim = simulate(setup, 20, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, outlier_fraction=0.3, seed=5)
    a, b = _start(sim, seed=42), _start(sim, seed=42)
    assert_array_equal(a.X, b.X)
    assert_array_equal(a.Y, b.Y)
    assert_array_equal(a.inliers, b.inliers)
    assert a.samples == b.samples
    c = _start(sim, seed=None)  # fresh entropy still finds the same outliers
    assert_array_equal(c.inliers, a.inliers)


@pytest.mark.parametrize("fraction", [0.1, 0.3])
@pytest.mark.parametrize("setup", SETUPS)
def test_robust_start_finds_the_outliers(setup: str, fraction: float) -> None:
    missed = false = good = 0
    for seed in range(5):
        sim = simulate(
            setup, 20, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, outlier_fraction=fraction, seed=seed
        )
        start = _start(sim, seed=seed)
        missed += int(np.sum(start.inliers & sim.outliers))
        false += int(np.sum(~start.inliers & ~sim.outliers))
        good += int(np.sum(~sim.outliers))
        assert MIN_SAMPLES <= start.samples <= MAX_SAMPLES
    assert missed == 0
    # Measured: none over these 5 seeds; over 20 seeds 4 (eye-in-hand) and 2 (eye-to-hand) of
    # 360 good poses at 10 %, 0 of 280 at 30 % -- above the 0.1 % the chi-square 99.9 % threshold
    # suggests, but the refinement re-screens every pose.
    assert false <= 0.05 * good


def test_robust_start_sample_count_follows_the_stopping_rule() -> None:
    sim = simulate("eye-in-hand", 20, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, outlier_fraction=0.3, seed=1)
    assert MIN_SAMPLES == 52
    assert _start(sim).samples >= MIN_SAMPLES
    assert _start(sim, max_samples=10).samples == 10  # the cap wins
    assert _start(sim, max_samples=MIN_SAMPLES + 100).samples <= MIN_SAMPLES + 100


# -- calibrate(method="auto") end to end ---------------------------------------------------------------


@pytest.mark.parametrize("units", UNITS)
@pytest.mark.parametrize("setup", SETUPS)
def test_auto_on_exact_data(setup: str, units: str) -> None:
    sim = simulate(setup, 20, units=units, seed=5)
    res = calibrate(sim.T_base_gripper, sim.T_camera_target, setup)
    assert res.method == "auto"
    L = sim.length_scale
    # Measured 4.5e-16 (rotation entries) and 5.7e-16 of L (translations).
    for got, want in ((res.X, sim.X), (res.Y, sim.Y)):
        assert_allclose(got[:3, :3], want[:3, :3], rtol=0, atol=1e-9)
        assert_allclose(got[:3, 3], want[:3, 3], rtol=0, atol=1e-9 * L)
    assert res.inliers.all()
    assert res.residual_translation.max() < 1e-9 * L


@pytest.mark.parametrize("setup", SETUPS)
def test_auto_with_30_percent_outliers(setup: str, auto_trials: dict[str, dict[str, Array]]) -> None:
    rows = []
    for seed in range(10):
        sim = simulate(setup, 20, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, outlier_fraction=0.3, seed=seed)
        res = calibrate(sim.T_base_gripper, sim.T_camera_target, setup)
        assert not np.any(res.inliers & sim.outliers)  # every outlier found
        assert np.sum(~res.inliers & ~sim.outliers) <= 1
        rows.append(x_error(res.X, sim))
    err = np.array(rows)
    # The outlier-free trials of the same seeds (same scenes and noise: the simulator's
    # outlier stream is separate).
    clean = auto_trials[setup]
    for k, name in enumerate(("rot", "tra")):
        ratio = np.sqrt(np.mean(err[:, k] ** 2)) / np.sqrt(np.mean(clean[name][:10] ** 2))
        # 14 of 20 poses remain, so the ideal ratio is sqrt(20 / 14) = 1.2; issue 5's target is 1.5.
        # Measured: rotation 1.13 / 1.28, translation 1.36 / 1.30 (eye-in-hand / eye-to-hand); the
        # RMS of 10 trials has relative sd ~0.15, so this is a check of the target, not of 1.2.
        assert ratio < 1.5, (name, ratio)


@pytest.mark.parametrize("n", [3, 4, 5])
@pytest.mark.parametrize("setup", SETUPS)
def test_auto_with_few_poses_skips_sampling(setup: str, n: int, monkeypatch: pytest.MonkeyPatch) -> None:
    def no_sampling(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("robust_start called with fewer than 6 poses")

    monkeypatch.setattr(solve_module, "robust_start", no_sampling)
    exact = simulate(setup, n, seed=2)
    res = calibrate(exact.T_base_gripper, exact.T_camera_target, setup)
    assert res.inliers.all() and res.inliers.shape == (n,)
    assert_allclose(res.X[:3, :], exact.X[:3, :], rtol=0, atol=1e-9)
    assert_allclose(res.Y[:3, :], exact.Y[:3, :], rtol=0, atol=1e-9)
    noisy = simulate(setup, n, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=2)
    res = calibrate(noisy.T_base_gripper, noisy.T_camera_target, setup)
    assert res.inliers.all()
    assert res.covariance is not None and np.all(np.isfinite(res.covariance))
    rot, tra = x_error(res.X, noisy)
    # A sanity bound only (measured up to 1.3 degrees and 2.9 cm at n = 3, where the noise is
    # estimated from 6 degrees of freedom); the statistics are checked at 20 poses.
    assert rot < np.radians(2) and tra < 0.05


def test_auto_result_fields_are_present_and_read_only() -> None:
    sim = simulate("eye-to-hand", 12, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=8)
    res = calibrate(sim.T_base_gripper, sim.T_camera_target, "eye-to-hand")
    assert isinstance(res, HandEyeResult)
    assert res.inliers.dtype == bool and res.inliers.shape == (12,)
    assert res.covariance is not None and res.covariance.shape == (12, 12)
    assert isinstance(res.X_sigma, Sigma) and isinstance(res.Y_sigma, Sigma)
    assert isinstance(res.noise, NoiseLevels)
    assert res.consistency is not None and res.consistency.shape == (12,)
    for name in ("X", "Y", "inliers", "covariance", "consistency", "residual_rotation_deg", "residual_translation"):
        arr = getattr(res, name)
        assert not arr.flags.writeable, name
        with pytest.raises(ValueError, match="read-only"):
            arr.flat[0] = 0
    for obj, name in ((res, "inliers"), (res, "X_sigma"), (res.X_sigma, "rotation_deg"), (res.noise, "translation")):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(obj, name, None)


def test_auto_inliers_are_the_poses_the_answer_rests_on(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[tuple[Array, Any]] = []
    real_refine = solve_module.refine

    def spy(G: Array, C: Array, *args: Any, **kwargs: Any) -> Any:
        out = real_refine(G, C, *args, **kwargs)
        calls.append((np.array(G), out))
        return out

    monkeypatch.setattr(solve_module, "refine", spy)
    sim = simulate(
        "eye-to-hand",
        15,
        robot_noise=(0.002, 0.002),
        camera_noise=(0.003, 0.003),
        outlier_fraction=0.2,
        seed=7,
    )
    res = calibrate(sim.T_base_gripper, sim.T_camera_target, "eye-to-hand")
    assert (~res.inliers).sum() == 3 and calls
    # The refinement whose answer was returned is the one fitted on exactly the reported inliers.
    (G_used,) = [G for G, out in calls if np.allclose(out.X, res.X, rtol=0, atol=1e-12)]
    assert_allclose(G_used, sim.T_base_gripper[res.inliers], rtol=0, atol=1e-15)
