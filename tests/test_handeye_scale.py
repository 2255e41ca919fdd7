"""Camera trajectories up to scale (issue 16): hand-eye calibration with the unknown scale s of the camera.

Convention: ``t_camera_metric = s * t_camera_file``, so a camera file whose translations are
half the metric ones has s = 2 (``simulate(..., camera_scale=2)`` writes such a file).

Layers, bottom up: the scaled linear closed form (exact data, both variants, unit
invariance, batched against one at a time, degenerate motions); the pose model with s as
a 13th unknown (the residual's formula, the Jacobian column of log s against central
differences, the Fisher information); the refinement; ``calibrate(camera_scale=...)`` end
to end for both setups (exact data, outliers, a known factor, the closed forms,
``solve_axxb``); the degenerate and the undetermined scale; the statistics against the
Cramér-Rao bound of the scaled model; the detection of scaled poses calibrated as metric;
the simulators, the streams with their clock offset, and the command line, result file
and report.

Oracles are independent of the code under test where it matters: the scaled chain is
rebuilt here with numpy (``G X C(s) = Y`` with the camera translations multiplied by s),
the Jacobians are checked by central differences, and the statistical checks use the
Fisher information with s included at the truth.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from dualquat import _core
from dualquat.cli import main
from dualquat.errors import DegenerateMotionError, DualQuatError
from dualquat.handeye import calibrate, simulate, solve_axxb
from dualquat.handeye.closed_form.andreff_scaled import scaled_solutions, solve_andreff_scaled
from dualquat.handeye.diagnostics import check_scale_motions
from dualquat.handeye.export import result_to_dict
from dualquat.handeye.model import NoiseLevels, fisher_information, pose_residuals, refine
from dualquat.handeye.pairs import select_pairs
from dualquat.handeye.pipeline.scale_check import (
    LOOKS_SCALED_LOG_LR,
    check_camera_scale,
    scale_warning,
    unit_mismatch,
)
from dualquat.handeye.setups import motions
from dualquat.handeye.simulation import SimulatedPoses
from dualquat.handeye.streams import calibrate_streams, simulate_stop_and_go, simulate_streams

Array = np.ndarray
SETUPS = ["eye-in-hand", "eye-to-hand"]
ROBOT_NOISE = (0.001, 0.001)
CAMERA_NOISE = (0.002, 0.005)


def inv(T: Array) -> Array:
    """Inverse of ``(..., 4, 4)`` rigid transforms (numpy, not the library's)."""
    out = np.zeros_like(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def metric(C: Array, s: float) -> Array:
    """Camera poses with their translations multiplied by s (numpy)."""
    out = np.array(C, dtype=float)
    out[..., :3, 3] *= s
    return out


def x_error(X: Array, X_true: Array) -> tuple[float, float]:
    """(rotation error angle, radians; translation error length) of an estimate of X."""
    angle = float(Rotation.from_matrix(X[:3, :3].T @ X_true[:3, :3]).magnitude())
    return angle, float(np.linalg.norm(X[:3, 3] - X_true[:3, 3]))


def scaled_motions(sim: SimulatedPoses, pairs: str = "all") -> tuple[Array, Array]:
    """The motions A, B of a simulated scene (B in the camera file's unit)."""
    G, C = _core.mattodq(sim.T_base_gripper), _core.mattodq(sim.T_camera_target)
    return motions(G, C, select_pairs(len(G), pairs), sim.setup)


# -- the scaled linear closed form --------------------------------------------------------------


@pytest.mark.parametrize("joint", [False, True])
@pytest.mark.parametrize("setup", SETUPS)
@pytest.mark.parametrize("s", [0.01, 0.5, 2.0, 100.0])
def test_scaled_closed_form_is_exact_on_exact_data(setup: str, s: float, joint: bool) -> None:
    sim = simulate(setup, 8, seed=4, camera_scale=s)
    x, scale = solve_andreff_scaled(*scaled_motions(sim), joint=joint)
    assert scale == pytest.approx(s, rel=1e-10)
    assert_allclose(_core.dqtomat(x), sim.X, atol=1e-10)


@pytest.mark.parametrize("joint", [False, True])
def test_scaled_closed_form_does_not_depend_on_the_length_units(joint: bool) -> None:
    sim = simulate("eye-in-hand", 12, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=8, camera_scale=3.0)
    A, B = scaled_motions(sim)
    x1, s1 = solve_andreff_scaled(A, B, joint=joint)
    # robot in mm (A's translations x 1000) and the camera file in km (B's / 1000): s x 1e6, X's t x 1000
    A2 = np.concatenate([A[:, :4], A[:, 4:] * 1000.0], axis=1)
    B2 = np.concatenate([B[:, :4], B[:, 4:] / 1000.0], axis=1)
    x2, s2 = solve_andreff_scaled(A2, B2, joint=joint)
    assert s2 == pytest.approx(1e6 * s1, rel=1e-9)
    assert_allclose(_core.dqtomat(x2)[:3, :3], _core.dqtomat(x1)[:3, :3], atol=1e-12)
    assert_allclose(_core.dqtomat(x2)[:3, 3], 1000.0 * _core.dqtomat(x1)[:3, 3], rtol=1e-9)


def test_batched_scaled_solutions_match_one_at_a_time() -> None:
    sim = simulate("eye-to-hand", 12, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=2, camera_scale=0.3)
    A, B = scaled_motions(sim, "consecutive")
    sets_A, sets_B = A[:9].reshape(3, 3, 8), B[:9].reshape(3, 3, 8)
    x, scale, usable = scaled_solutions(sets_A, sets_B)
    assert usable.all()
    for k in range(3):
        xk, sk = solve_andreff_scaled(sets_A[k], sets_B[k])
        assert scale[k] == pytest.approx(sk, rel=1e-9)
        assert_allclose(_core.dqtomat(x[k]), _core.dqtomat(xk), atol=1e-9)


def test_batched_scaled_solutions_mark_degenerate_sets_unusable() -> None:
    sim = simulate("eye-in-hand", 8, seed=3)
    A, B = scaled_motions(sim, "consecutive")
    # a set whose motions all turn about one axis: the same motion three times
    same_A, same_B = np.repeat(A[:1], 3, axis=0)[None], np.repeat(B[:1], 3, axis=0)[None]
    good_A, good_B = A[:3][None], B[:3][None]
    _, _, usable = scaled_solutions(np.concatenate([same_A, good_A]), np.concatenate([same_B, good_B]))
    assert usable.tolist() == [False, True]


def _pure_rotation_motions(setup: str) -> tuple[Array, Array]:
    """Motions whose camera side only rotates about one fixed point (a degenerate scale)."""
    rng = np.random.default_rng(5)
    R = Rotation.random(6, random_state=rng).as_matrix()
    p, q = np.array([0.1, -0.2, 0.6]), np.array([0.05, 0.02, 0.0])
    C = np.tile(np.eye(4), (6, 1, 1))
    C[:, :3, :3] = R
    C[:, :3, 3] = p - R @ q  # every C_i maps the target point q to the camera point p
    G = np.tile(np.eye(4), (6, 1, 1))
    G[:, :3, :3] = Rotation.random(6, random_state=rng).as_matrix()
    G[:, :3, 3] = rng.uniform(-0.3, 0.3, (6, 3))
    return motions(_core.mattodq(G), _core.mattodq(C), select_pairs(6, "all"), setup)


def test_pure_rotations_of_the_camera_fix_no_scale() -> None:
    _, B = _pure_rotation_motions("eye-to-hand")
    with pytest.raises(DegenerateMotionError, match=r"camera motions fix no camera scale: they all rotate about one"):
        check_scale_motions(B)
    zero = np.array(B)
    zero[:, 4:] = 0.0  # no translation at all
    with pytest.raises(DegenerateMotionError, match=r"none of them translates.*--camera-scale VALUE"):
        check_scale_motions(zero)


def test_pure_rotations_make_the_closed_form_rank_deficient() -> None:
    # the camera turns about a point 20 cm in front of it: it moves, but fixes no scale
    stations, X = _camera_centre_stations(0.0, 3, pivot=np.array([0.0, 0.0, 0.2]))
    A, B = scaled_motions(simulate("eye-in-hand", stations=stations, X=X, seed=3))
    with pytest.raises(DegenerateMotionError, match=r"translation and the camera scale is rank-deficient"):
        solve_andreff_scaled(A, B)
    with pytest.raises(DegenerateMotionError, match=r"Andreff with scale \(joint\)"):
        solve_andreff_scaled(A, B, joint=True)


def test_translating_camera_motions_pass_the_scale_check() -> None:
    sim = simulate("eye-in-hand", 6, seed=1)
    check_scale_motions(scaled_motions(sim)[1])  # does not raise


# -- the pose model with s as an unknown --------------------------------------------------------


@pytest.mark.parametrize("setup", SETUPS)
def test_scaled_residual_is_the_chain_with_the_camera_scaled(setup: str) -> None:
    sim = simulate(setup, 10, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=6, camera_scale=4.0)
    G, C = sim.T_base_gripper, sim.T_camera_target
    s = 3.7  # not the truth: the formula holds anywhere
    r, J, Jg = pose_residuals(sim.X, sim.Y, G, C, setup, scale=s)
    r_metric, J_metric, Jg_metric = pose_residuals(sim.X, sim.Y, G, metric(C, s), setup)
    assert r is not None and J is not None and Jg is not None
    assert J_metric is not None and Jg_metric is not None
    # rotation rows unchanged; translation rows the metric chain's divided by s (the file's unit)
    assert_allclose(r[:, :3], r_metric[:, :3], atol=1e-14)
    assert_allclose(r[:, 3:], r_metric[:, 3:] / s, atol=1e-14)
    # the prediction of the camera translation, numpy: eye-in-hand X⁻¹ G⁻¹ Y, eye-to-hand X⁻¹ G Y
    H = inv(G) if setup == "eye-in-hand" else G
    t_hat = (inv(sim.X) @ H @ sim.Y)[:, :3, 3]
    assert_allclose(r[:, 3:], C[:, :3, 3] - t_hat / s, atol=1e-12)
    assert J.shape == (10, 6, 13)
    assert_allclose(J[:, :, :12], J_metric * np.r_[np.ones(3), np.full(3, 1 / s)][:, None], atol=1e-14)
    assert_allclose(Jg, Jg_metric * np.r_[np.ones(3), np.full(3, 1 / s)][:, None], atol=1e-14)


@pytest.mark.parametrize("setup", SETUPS)
def test_jacobian_of_log_scale_matches_central_differences(setup: str) -> None:
    sim = simulate(setup, 9, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=7, camera_scale=0.02)
    G, C = sim.T_base_gripper, sim.T_camera_target
    s, h = 0.021, 1e-6
    _, J, _ = pose_residuals(sim.X, sim.Y, G, C, setup, scale=s)
    plus, _, _ = pose_residuals(sim.X, sim.Y, G, C, setup, jacobians=False, scale=s * np.exp(h))
    minus, _, _ = pose_residuals(sim.X, sim.Y, G, C, setup, jacobians=False, scale=s * np.exp(-h))
    assert J is not None
    numeric = (plus - minus) / (2 * h)
    assert_allclose(J[:, :, 12], numeric, atol=1e-7 * np.abs(numeric).max())
    assert np.abs(numeric[:, 3:]).min() > 0 and np.abs(numeric[:, :3]).max() == 0.0


def test_residuals_without_jacobians_broadcast_over_scales() -> None:
    sim = simulate("eye-in-hand", 5, seed=2, camera_scale=2.0)
    scales = np.array([1.0, 2.0, 5.0])
    X = np.broadcast_to(sim.X, (3, 1, 4, 4))
    Y = np.broadcast_to(sim.Y, (3, 1, 4, 4))
    r, _, _ = pose_residuals(X, Y, sim.T_base_gripper, sim.T_camera_target, "eye-in-hand", False, scales[:, None])
    for k, s in enumerate(scales):
        one, _, _ = pose_residuals(sim.X, sim.Y, sim.T_base_gripper, sim.T_camera_target, "eye-in-hand", False, s)
        assert_allclose(r[k], one, atol=1e-14)
    assert np.abs(r[1]).max() < 1e-12  # the truth


def test_fisher_information_with_scale_extends_the_metric_one() -> None:
    sim = simulate("eye-to-hand", 15, seed=9, camera_scale=1.0)
    G, C = sim.T_base_gripper, sim.T_camera_target
    noise = NoiseLevels.from_sides(ROBOT_NOISE, CAMERA_NOISE)
    F12 = fisher_information(sim.X, sim.Y, G, C, "eye-to-hand", noise)
    F13 = fisher_information(sim.X, sim.Y, G, C, "eye-to-hand", noise, scale=1.0)
    assert F13.shape == (13, 13)
    assert_allclose(F13[:12, :12], F12, rtol=1e-12, atol=1e-9)
    assert F13[12, 12] > 0
    # an unknown scale can only widen the bound: the Schur complement shrinks X's information
    cov12, cov13 = np.linalg.inv(F12), np.linalg.inv(F13)
    assert np.trace(cov13[3:6, 3:6]) > np.trace(cov12[3:6, 3:6])
    assert np.linalg.eigvalsh(cov13[:12, :12] - cov12).min() > -1e-12 * np.abs(cov12).max()


@pytest.mark.parametrize("setup", SETUPS)
def test_refine_recovers_the_scale_on_exact_data(setup: str) -> None:
    sim = simulate(setup, 10, seed=11, camera_scale=0.25)
    X0, Y0 = np.array(sim.X), np.array(sim.Y)
    X0[:3, 3] += 0.01
    ref = refine(sim.T_base_gripper, sim.T_camera_target, setup, X0, Y0, scale=0.3)
    assert ref.scale == pytest.approx(0.25, rel=1e-9)
    assert ref.covariance.shape == (13, 13)
    assert_allclose(ref.X, sim.X, atol=1e-9)


def test_refine_refuses_a_bad_scale() -> None:
    sim = simulate("eye-in-hand", 6, seed=1)
    with pytest.raises(DualQuatError, match=r"Expected `scale` to be a positive finite number, got -1.0"):
        refine(sim.T_base_gripper, sim.T_camera_target, "eye-in-hand", sim.X, sim.Y, scale=-1.0)


# -- calibrate(camera_scale=...) ------------------------------------------------------------------


@pytest.mark.parametrize("setup", SETUPS)
@pytest.mark.parametrize("s", [0.01, 3.0, 100.0])
def test_calibrate_estimates_the_scale_on_exact_data(setup: str, s: float) -> None:
    sim = simulate(setup, 12, seed=13, camera_scale=s)
    res = calibrate(sim.T_base_gripper, sim.T_camera_target, setup, camera_scale="estimate")
    assert res.camera_scale == pytest.approx(s, rel=1e-9)
    assert res.camera_scale_sigma is not None and res.camera_scale_sigma < 1e-6 * s
    assert_allclose(res.X, sim.X, atol=1e-9)
    assert_allclose(res.Y, sim.Y, atol=1e-9)
    assert res.residual_translation.max() < 1e-9  # in the robot's unit: the camera made metric
    assert res.covariance is not None and res.covariance.shape == (13, 13)


@pytest.mark.parametrize("setup", SETUPS)
def test_calibrate_with_scale_finds_the_outliers(setup: str) -> None:
    sim = simulate(
        setup, 25, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, outlier_fraction=0.12, seed=21, camera_scale=0.05
    )
    res = calibrate(sim.T_base_gripper, sim.T_camera_target, setup, camera_scale="estimate")
    assert np.flatnonzero(~res.inliers).tolist() == np.flatnonzero(sim.outliers).tolist()
    assert res.camera_scale_sigma is not None
    assert abs(res.camera_scale - 0.05) < 3 * res.camera_scale_sigma
    rot, trans = x_error(res.X, sim.X)
    assert rot < 3 * np.radians(res.X_sigma.rotation_deg) and trans < 3 * res.X_sigma.translation


def test_estimated_noise_translation_is_in_the_camera_files_unit() -> None:
    s = 0.1  # the file's translations are ten times the metric ones: its noise too
    sims = [
        simulate("eye-to-hand", 60, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=30 + k, camera_scale=s)
        for k in range(3)
    ]
    levels = [
        calibrate(sim.T_base_gripper, sim.T_camera_target, "eye-to-hand", camera_scale="estimate").noise for sim in sims
    ]
    combined = np.hypot(ROBOT_NOISE[1], CAMERA_NOISE[1]) / s  # per axis, in the file's unit
    estimate = np.sqrt(np.mean([nz.translation**2 for nz in levels if nz is not None]))
    assert estimate == pytest.approx(combined, rel=0.15)


@pytest.mark.parametrize("setup", SETUPS)
def test_a_known_scale_is_applied_before_the_calibration(setup: str) -> None:
    sim = simulate(setup, 15, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=17, camera_scale=2.5)
    given = calibrate(sim.T_base_gripper, sim.T_camera_target, setup, camera_scale=2.5)
    by_hand = calibrate(sim.T_base_gripper, metric(sim.T_camera_target, 2.5), setup)
    assert_allclose(given.X, by_hand.X, atol=1e-12)
    assert given.camera_scale == 2.5 and given.camera_scale_sigma == 0.0
    assert by_hand.camera_scale is None and by_hand.camera_scale_sigma is None
    assert given.warnings == ()  # a given scale is not checked


@pytest.mark.parametrize("method", ["daniilidis", "andreff", "park", "shah", "li"])
def test_closed_forms_estimate_the_scale_too(method: str) -> None:
    sim = simulate("eye-in-hand", 10, seed=23, camera_scale=7.0)
    res = calibrate(sim.T_base_gripper, sim.T_camera_target, "eye-in-hand", method=method, camera_scale="estimate")
    assert res.camera_scale == pytest.approx(7.0, rel=1e-9)
    assert res.camera_scale_sigma is None  # a closed form computes no uncertainty
    assert_allclose(res.X, sim.X, atol=1e-8)


def test_solve_axxb_with_scale() -> None:
    sim = simulate("eye-to-hand", 10, seed=29, camera_scale=0.2)
    A, B = scaled_motions(sim)
    res = solve_axxb(A, B, scale="estimate")
    assert res.camera_scale == pytest.approx(0.2, rel=1e-10) and res.camera_scale_sigma is None
    assert_allclose(res.X, sim.X, atol=1e-10)
    given = solve_axxb(A, B, method="tsai", scale=0.2)
    assert given.camera_scale == 0.2 and given.camera_scale_sigma == 0.0
    assert_allclose(given.X, sim.X, atol=1e-10)
    with pytest.raises(DualQuatError, match=r"Expected `scale` to be 'estimate', a positive finite factor"):
        solve_axxb(A, B, scale=0.0)


@pytest.mark.parametrize("bad", [0, -2.0, float("nan"), float("inf"), "half", True])
def test_a_bad_camera_scale_is_refused(bad: object) -> None:
    sim = simulate("eye-in-hand", 6, seed=1)
    with pytest.raises(DualQuatError, match=r"Expected `camera_scale` to be 'estimate', a positive finite factor"):
        calibrate(sim.T_base_gripper, sim.T_camera_target, "eye-in-hand", camera_scale=bad)  # type: ignore[arg-type]


def test_a_negative_scale_is_refused_with_the_likely_causes() -> None:
    sim = simulate("eye-in-hand", 8, seed=1)
    C = metric(sim.T_camera_target, -1.0)  # every camera translation flipped: s = -1 fits exactly
    with pytest.raises(DualQuatError, match=r"camera scale comes out as .*not positive.*inverse transforms"):
        calibrate(sim.T_base_gripper, C, "eye-in-hand", method="daniilidis", camera_scale="estimate")


# -- degenerate and undetermined scales ---------------------------------------------------------------


def _camera_centre_stations(spread: float, seed: int, pivot: Array | None = None) -> tuple[Array, Array]:
    """Eye-in-hand stations (the default X) whose camera turns about one world point, within `spread` metres.

    The world point sits at `pivot` in the camera frame (the camera's centre by default):
    the camera centre is ``c - R_i pivot``, plus a uniform offset of up to `spread`.
    """
    frames = simulate("eye-in-hand", 3, seed=seed)
    rng = np.random.default_rng(seed)
    R = Rotation.from_rotvec(rng.normal(0, 0.5, (15, 3))).as_matrix() @ Rotation.from_euler("x", 180, True).as_matrix()
    p = np.zeros(3) if pivot is None else pivot
    T_bc = np.tile(np.eye(4), (15, 1, 1))
    T_bc[:, :3, :3] = R
    centre = frames.Y[:3, 3] + np.array([0.0, 0.0, 0.5])
    T_bc[:, :3, 3] = centre - R @ p + spread * rng.uniform(-1, 1, (15, 3))
    return T_bc @ inv(frames.X), frames.X


@pytest.mark.parametrize(("pivot", "how"), [(None, "none of them translates"), (0.2, "they all rotate about one")])
def test_pure_rotations_about_the_camera_centre_are_degenerate(pivot: float | None, how: str) -> None:
    stations, X = _camera_centre_stations(0.0, 3, None if pivot is None else np.array([0.0, 0.0, pivot]))
    sim = simulate("eye-in-hand", stations=stations, X=X, seed=3)
    with pytest.raises(DegenerateMotionError, match=rf"fix no camera scale: {how}.*Move the camera's centre between"):
        calibrate(sim.T_base_gripper, sim.T_camera_target, "eye-in-hand", camera_scale="estimate")
    # metric poses of the same stations calibrate
    calibrate(sim.T_base_gripper, sim.T_camera_target, "eye-in-hand")


def test_translations_too_small_for_the_noise_leave_the_scale_undetermined() -> None:
    stations, X = _camera_centre_stations(0.002, 4)  # the camera centre moves by millimetres
    sim = simulate("eye-in-hand", stations=stations, X=X, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=4)
    res = calibrate(sim.T_base_gripper, sim.T_camera_target, "eye-in-hand", camera_scale="estimate")
    assert res.camera_scale_sigma is not None and res.camera_scale_sigma > 0.1 * res.camera_scale
    assert any("camera scale is poorly determined" in w and "--camera-scale VALUE" in w for w in res.warnings)


# -- statistics against the Cramér-Rao bound of the scaled model ----------------------------------------


@pytest.fixture(scope="module")
def scale_trials() -> dict[str, dict[str, Array]]:
    """40 scenes per setup, 20 poses, s in 0.01 .. 100: errors, the reported sigmas and the bounds."""
    out: dict[str, dict[str, Array]] = {}
    scales = [0.01, 0.1, 1.0, 10.0, 100.0]
    for setup in SETUPS:
        z, err, crb = [], [], []
        for k in range(40):
            s = scales[k % len(scales)]
            sim = simulate(setup, 20, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=600 + k, camera_scale=s)
            res = calibrate(sim.T_base_gripper, sim.T_camera_target, setup, camera_scale="estimate")
            z.append((res.camera_scale - s) / res.camera_scale_sigma)
            err.append(x_error(res.X, sim.X))
            nz = NoiseLevels.from_sides(ROBOT_NOISE, CAMERA_NOISE)
            file_unit = NoiseLevels(nz.camera_rotation, nz.robot_rotation, nz.translation / s)
            F = fisher_information(sim.X, sim.Y, sim.T_base_gripper, sim.T_camera_target, setup, file_unit, scale=s)
            cov = np.linalg.inv(F)
            crb.append((np.trace(cov[:3, :3]), np.trace(cov[3:6, 3:6])))
        out[setup] = {"z": np.array(z), "err": np.array(err), "crb": np.array(crb)}
    return out


@pytest.mark.parametrize("setup", SETUPS)
def test_scale_error_is_within_three_reported_sigma(setup: str, scale_trials: dict[str, dict[str, Array]]) -> None:
    z = scale_trials[setup]["z"]
    # at least 95 % within 3 sigma (38 of 40), and the sigma neither far too small nor too large
    assert np.mean(np.abs(z) <= 3) >= 0.95
    assert 0.7 < np.sqrt(np.mean(z**2)) < 1.4


@pytest.mark.parametrize("setup", SETUPS)
def test_x_is_near_the_cramer_rao_bound_of_the_scaled_model(
    setup: str, scale_trials: dict[str, dict[str, Array]]
) -> None:
    err, crb = scale_trials[setup]["err"], scale_trials[setup]["crb"]
    sq = err**2
    ratio = sq.mean(axis=0) / crb.mean(axis=0)
    se = sq.std(axis=0, ddof=1) / np.sqrt(len(sq)) / crb.mean(axis=0)
    # within 1.15x of the bound, allowing two standard errors of 40 trials (about 0.22)
    assert (ratio <= 1.15 + 2 * se).all(), (ratio, se)
    assert (ratio >= 0.6).all()  # no estimator beats the bound by much; a wrong bound would


# -- detection of scaled poses calibrated as metric ---------------------------------------------------


@pytest.mark.parametrize("setup", SETUPS)
def test_metric_calibration_of_scaled_poses_says_they_look_scaled(setup: str) -> None:
    sim = simulate(setup, 20, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=41, camera_scale=2.0)
    res = calibrate(sim.T_base_gripper, sim.T_camera_target, setup)
    assert res.camera_scale is None
    warning = [w for w in res.warnings if "look scaled" in w]
    assert len(warning) == 1
    assert "s = 1.9" in warning[0] or "s = 2.0" in warning[0]
    assert "camera_scale='estimate' (command line: --camera-scale estimate)" in warning[0]


def test_metric_poses_do_not_look_scaled() -> None:
    for k in range(6):
        setup = SETUPS[k % 2]
        sim = simulate(setup, 20, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, outlier_fraction=0.1, seed=50 + k)
        res = calibrate(sim.T_base_gripper, sim.T_camera_target, setup)
        assert not any("look scaled" in w for w in res.warnings)


def test_a_unit_mismatch_is_named_once() -> None:
    sim = simulate("eye-to-hand", 15, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=43, units="mm")
    C = metric(sim.T_camera_target, 1e-3)  # the camera file in metres, the robot's in millimetres
    with pytest.warns(UserWarning, match=r"with --robot-units mm \(the robot file seems to be in millimetres"):
        res = calibrate(sim.T_base_gripper, C, "eye-to-hand")
    # the convention check names the unit mismatch and its fix: the scale check does not repeat it
    assert res.convention_hint is not None
    assert not any("look scaled" in w for w in res.warnings)
    # the scale check itself names it too, for a caller that runs it alone
    with pytest.warns(UserWarning, match=r"--robot-units mm"):
        metric_fit = calibrate(sim.T_base_gripper, C, "eye-to-hand", camera_scale=1.0)
    assert metric_fit.noise is not None
    check = check_camera_scale(sim.T_base_gripper, C, "eye-to-hand", metric_fit.X, metric_fit.Y, metric_fit.noise)
    assert check is not None and check.looks_scaled and abs(check.factor - 1000.0) < 3 * check.sigma
    text = scale_warning(check)
    assert "a factor of 1000 is a unit mismatch: the robot poses in millimetres and the camera poses in metres?" in text
    assert "--camera-scale 1000" in text


def test_check_camera_scale_returns_the_factor_and_the_likelihood_ratio() -> None:
    sim = simulate("eye-in-hand", 20, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=44, camera_scale=0.8)
    metric_fit = calibrate(sim.T_base_gripper, sim.T_camera_target, "eye-in-hand", camera_scale=1.0)
    assert metric_fit.noise is not None
    check = check_camera_scale(
        sim.T_base_gripper, sim.T_camera_target, "eye-in-hand", metric_fit.X, metric_fit.Y, metric_fit.noise
    )
    assert check is not None and check.looks_scaled
    assert abs(check.factor - 0.8) < 3 * check.sigma
    assert check.log_likelihood_ratio > LOOKS_SCALED_LOG_LR and check.n_poses == 20
    estimated = calibrate(sim.T_base_gripper, sim.T_camera_target, "eye-in-hand", camera_scale="estimate")
    assert check.factor == pytest.approx(estimated.camera_scale, rel=1e-6)  # the same fit on all 20 poses


@pytest.mark.parametrize(
    ("factor", "text"),
    [
        (1000.0, "a factor of 1000 is a unit mismatch: the robot poses in millimetres and the camera poses in metres?"),
        (
            0.00101,
            "a factor of 0.001 is a unit mismatch: the robot poses in metres and the camera poses in millimetres?",
        ),
        (99.0, "a factor of 100 is a unit mismatch: the robot poses in centimetres and the camera poses in metres?"),
        (
            0.1,
            "a factor of 0.1 is a unit mismatch: the robot poses in centimetres and the camera poses in millimetres?",
        ),
        (1.0, ""),
        (2.0, ""),
        (1100.0, ""),
        (1e4, ""),
        (float("nan"), ""),
    ],
)
def test_unit_mismatch_names_powers_of_ten(factor: float, text: str) -> None:
    assert unit_mismatch(factor) == text


# -- the simulators ---------------------------------------------------------------------------------


def test_simulate_divides_the_camera_translations_by_the_scale() -> None:
    a = simulate("eye-to-hand", 8, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, outlier_fraction=0.2, seed=3)
    b = simulate(
        "eye-to-hand",
        8,
        robot_noise=ROBOT_NOISE,
        camera_noise=CAMERA_NOISE,
        outlier_fraction=0.2,
        seed=3,
        camera_scale=4.0,
    )
    assert b.camera_scale == 4.0 and a.camera_scale == 1.0
    assert_allclose(b.T_camera_target[:, :3, 3], a.T_camera_target[:, :3, 3] / 4.0, rtol=1e-15)
    assert_allclose(b.T_camera_target[:, :3, :3], a.T_camera_target[:, :3, :3], rtol=0, atol=0)
    assert_allclose(b.T_base_gripper, a.T_base_gripper, rtol=0, atol=0)
    # the true chain holds with the camera made metric: X C(s) = G Y
    assert_allclose(b.X @ metric(b.T_camera_target_true, 4.0), b.T_base_gripper_true @ b.Y, atol=1e-12)
    assert "camera_scale=4" in repr(b)
    with pytest.raises(DualQuatError, match=r"Expected `camera_scale` to be a positive finite number, got 0"):
        simulate("eye-in-hand", 5, camera_scale=0)


def test_stream_simulators_scale_the_camera_stream() -> None:
    a = simulate_streams("eye-in-hand", duration=5.0, seed=2)
    b = simulate_streams("eye-in-hand", duration=5.0, seed=2, camera_scale=0.5)
    assert b.camera_scale == 0.5
    assert_allclose(b.camera.poses[:, :3, 3], a.camera.poses[:, :3, 3] / 0.5, rtol=1e-15)
    assert_allclose(b.robot.poses, a.robot.poses, rtol=0, atol=0)
    c = simulate_stop_and_go("eye-to-hand", 4, seed=1, camera_scale=3.0)
    d = simulate_stop_and_go("eye-to-hand", 4, seed=1)
    assert_allclose(c.camera.poses[:, :3, 3], d.camera.poses[:, :3, 3] / 3.0, rtol=1e-15)
    with pytest.raises(DualQuatError, match=r"Expected `camera_scale` to be a positive finite number"):
        simulate_streams("eye-in-hand", duration=5.0, camera_scale=-1.0)


# -- streams with a clock offset -----------------------------------------------------------------------


@pytest.mark.parametrize("setup", SETUPS)
def test_streams_estimate_the_clock_offset_and_the_scale(setup: str) -> None:
    sim = simulate_streams(setup, duration=20.0, time_offset=0.04, seed=3, camera_scale=0.2)
    res, offset = calibrate_streams(sim.robot, sim.camera, setup, camera_scale="estimate")
    assert "joint (d, X, Y, s)" in offset.method
    assert abs(offset.offset - 0.04) < max(4 * offset.sigma, 1e-4)
    assert res.camera_scale_sigma is not None
    assert abs(res.camera_scale - 0.2) < 3 * res.camera_scale_sigma
    rot, trans = x_error(res.X, sim.X)
    assert trans < 3 * res.X_sigma.translation and rot < 3 * np.radians(res.X_sigma.rotation_deg)
    assert res.time_offset == offset.offset
    # the public calibrate with time_offset takes the same path
    same = calibrate(sim.robot, sim.camera, setup, time_offset="auto", camera_scale="estimate")
    assert same.camera_scale == pytest.approx(res.camera_scale, rel=1e-12)


def test_streams_with_a_given_scale_and_offset() -> None:
    sim = simulate_streams("eye-in-hand", duration=15.0, time_offset=0.02, seed=4, camera_scale=5.0)
    res, offset = calibrate_streams(sim.robot, sim.camera, "eye-in-hand", time_offset=0.02, camera_scale=5.0)
    assert offset.method == "given" and res.camera_scale == 5.0 and res.camera_scale_sigma == 0.0
    assert x_error(res.X, sim.X)[1] < 3 * res.X_sigma.translation


# -- the result file, the report and the command line ------------------------------------------------------


def test_result_file_records_the_scale() -> None:
    sim = simulate("eye-in-hand", 10, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=5, camera_scale=2.0)
    est = result_to_dict(calibrate(sim.T_base_gripper, sim.T_camera_target, "eye-in-hand", camera_scale="estimate"))
    assert est["camera_scale"]["source"] == "estimated" and est["camera_scale"]["sigma"] > 0
    assert est["camera_scale"]["meaning"].startswith("t_camera_metric = factor * t_camera_file")
    assert est["estimated_noise"]["translation_unit"] == "the camera file's unit (t_camera_file)"
    given = result_to_dict(calibrate(sim.T_base_gripper, sim.T_camera_target, "eye-in-hand", camera_scale=2.0))
    assert given["camera_scale"] == {**given["camera_scale"], "factor": 2.0, "sigma": 0.0, "source": "given"}
    assert "translation_unit" not in given["estimated_noise"]
    plain = result_to_dict(calibrate(sim.T_base_gripper, metric(sim.T_camera_target, 2.0), "eye-in-hand"))
    assert "camera_scale" not in plain


def test_report_shows_the_scale_and_the_warning() -> None:
    pytest.importorskip("matplotlib")
    from dualquat.report import render_report

    sim = simulate("eye-in-hand", 12, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=6, camera_scale=2.0)
    G, C = sim.T_base_gripper, sim.T_camera_target
    html = render_report(calibrate(G, C, "eye-in-hand", camera_scale="estimate"), T_base_gripper=G, T_camera_target=C)
    assert "Camera scale" in html and "t_camera_metric = s · t_camera_file" in html
    assert "translation, robot and camera combined [camera file&#x27;s unit]" in html
    html = render_report(calibrate(G, C, "eye-in-hand"), T_base_gripper=G, T_camera_target=C)
    assert "Warning: the camera poses look scaled" in html


def _simulated_files(tmp_path: Path, s: float) -> tuple[str, str]:
    out = tmp_path / "scene"
    code = main(
        ["simulate", str(out), "--setup", "eye-in-hand", "--poses", "15", "--seed", "3", "--camera-scale", str(s)]
    )
    assert code == 0
    truth = json.loads((out / "truth.json").read_text())
    assert truth["camera_scale"] == s
    return str(out / "robot_poses.csv"), str(out / "camera_poses.csv")


def test_cli_estimates_the_scale(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    robot, camera = _simulated_files(tmp_path, 0.5)
    capsys.readouterr()
    out = tmp_path / "result.json"
    code = main(["calibrate", robot, camera, "--setup", "eye-in-hand", "--camera-scale", "estimate", "-o", str(out)])
    text = capsys.readouterr().out
    assert code == 0
    data = json.loads(out.read_text())
    factor, sigma = data["camera_scale"]["factor"], data["camera_scale"]["sigma"]
    assert abs(factor - 0.5) < 3 * sigma
    line = f"camera scale s = {factor:.6g} ± {sigma:.3g} (estimated; t_camera_metric = s * t_camera_file)"
    assert line in text.splitlines()
    assert re.search(r"^estimated pose noise .* translation [0-9.e-]+ \(the camera file's unit\)$", text, re.M)
    code = main(["calibrate", robot, camera, "--setup", "eye-in-hand", "--camera-scale", "0.5"])
    assert code == 0 and "camera scale s = 0.5 (given; t_camera_metric = s * t_camera_file)" in capsys.readouterr().out


def test_cli_says_metric_poses_look_scaled(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    robot, camera = _simulated_files(tmp_path, 3.0)
    capsys.readouterr()
    assert main(["calibrate", robot, camera, "--setup", "eye-in-hand"]) == 0
    text = capsys.readouterr().out
    assert "warning: the camera poses look scaled: their translations fit far better multiplied by s = 3" in text
    assert "--camera-scale estimate" in text


@pytest.mark.parametrize("value", ["0", "-1", "abc", "inf", "nan"])
def test_cli_refuses_a_bad_camera_scale(value: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    robot, camera = _simulated_files(tmp_path, 1.5)
    capsys.readouterr()
    assert main(["calibrate", robot, camera, "--setup", "eye-in-hand", f"--camera-scale={value}"]) == 2
    err = capsys.readouterr().err
    assert (
        f"--camera-scale expects 'estimate' or a positive number (t_camera_metric = s * t_camera_file), got {value!r}"
        in err
    )


def test_cli_pure_rotations_exit_4(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    stations, X = _camera_centre_stations(0.0, 3)
    sim = simulate("eye-in-hand", stations=stations, X=X, seed=3)
    from dualquat import io

    paths = []
    for name, poses in (("robot.csv", sim.T_base_gripper), ("camera.csv", sim.T_camera_target)):
        io.write_poses(tmp_path / name, io.PoseSeries(poses))
        paths.append(str(tmp_path / name))
    assert main(["calibrate", *paths, "--setup", "eye-in-hand", "--camera-scale", "estimate"]) == 4
    err = capsys.readouterr().err
    assert "degenerate motions: The 105 camera motions fix no camera scale" in err


@pytest.mark.parametrize("setup", ["eye-in-hand", "eye-to-hand"])
def test_given_camera_covariances_follow_the_camera_files_unit(setup: str) -> None:
    """Covariances in the camera file's unit: a known factor rescales them with the poses, exactly."""
    kw = dict(robot_noise=(1e-4, 1e-4), camera_noise=(0.0, 0.0), camera_model="pnp", seed=3)
    metric = simulate(setup, 20, **kw)
    scaled = simulate(setup, 20, camera_scale=2.0, **kw)
    np.testing.assert_allclose(scaled.camera_covariance[:, 3:, 3:] * 4, metric.camera_covariance[:, 3:, 3:])
    a = calibrate(metric.T_base_gripper, metric.T_camera_target, setup, camera_covariance=metric.camera_covariance)
    b = calibrate(
        scaled.T_base_gripper,
        scaled.T_camera_target,
        setup,
        camera_covariance=scaled.camera_covariance,
        camera_scale=2.0,
    )
    np.testing.assert_allclose(b.X, a.X, atol=1e-12)
    assert b.X_sigma.translation == pytest.approx(a.X_sigma.translation, rel=1e-9)
    est = calibrate(
        scaled.T_base_gripper,
        scaled.T_camera_target,
        setup,
        camera_covariance=scaled.camera_covariance,
        camera_scale="estimate",
    )
    assert est.camera_scale == pytest.approx(2.0, abs=5 * est.camera_scale_sigma)
    assert est.noise_model is not None and est.noise_model.given is not None
    assert "<20 covariances>" in repr(est.noise_model)


@pytest.mark.parametrize(
    ("s", "setup", "n"), [(1.0, "eye-in-hand", 10), (0.9, "eye-to-hand", 20), (2.0, "eye-in-hand", 10)]
)
def test_the_score_test_approximates_the_likelihood_ratio(s: float, setup: str, n: int) -> None:
    from dualquat.handeye.pipeline.scale_check import SCREEN_LOG_LR, score_log_likelihood_ratio

    sim = simulate(setup, n, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=60 + n, camera_scale=s)
    fit = calibrate(sim.T_base_gripper, sim.T_camera_target, setup, camera_scale=1.0)
    assert fit.noise is not None
    G, C = sim.T_base_gripper[fit.inliers], sim.T_camera_target[fit.inliers]
    score = score_log_likelihood_ratio(G, C, setup, fit.X, fit.Y, fit.noise)
    check = check_camera_scale(G, C, setup, fit.X, fit.Y, fit.noise)
    assert check is not None
    # The same size as log LR where both are chi-square noise, below it where the misfit is large.
    assert 0.0 <= score <= max(check.log_likelihood_ratio, 1.0)
    if check.looks_scaled:
        assert score > SCREEN_LOG_LR  # so the pipeline runs the refit and warns
    else:
        assert s == 1.0 or check.log_likelihood_ratio < LOOKS_SCALED_LOG_LR
    if s == 2.0:
        res = calibrate(sim.T_base_gripper, sim.T_camera_target, setup)
        assert any("look scaled" in w for w in res.warnings)
