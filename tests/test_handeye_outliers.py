"""The outlier decision of ``method="auto"``: leave-one-out tests at a family-wise level (issue 12, part 2).

Layers: the statistics themselves (the deleted-residual shortcut against an explicit refit
without the pose, the F thresholds, the plausible noise models), then ``calibrate`` on
small clean sets (no good pose lost), on a single moderate outlier (found), and on data
that disagree too much for any decision (a warning, no majority dropped).
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.stats import f as f_distribution

from dualquat import quaternion as quat
from dualquat.handeye import calibrate, simulate
from dualquat.handeye.model import (
    NoiseLevels,
    camera_distance,
    plausible_variances,
    pose_residuals,
    refine,
    variance_floor,
)
from dualquat.handeye.model.noise import PROFILE_LR_BOUND, _restricted_nll, estimate_variances
from dualquat.handeye.pipeline.auto import MIN_INLIERS
from dualquat.handeye.pipeline.outliers import FAMILY_ALPHA, f_thresholds, leave_one_out, outlier_scores

SETUPS = ["eye-in-hand", "eye-to-hand"]
ROBOT = (0.001, 0.001)
CAMERA = (0.002, 0.005)
NOISE = NoiseLevels.from_sides(robot=ROBOT, camera=CAMERA)


def displaced(setup: str, seed: int, sigmas: float, n: int = 20) -> tuple[np.ndarray, np.ndarray, int]:
    """Robot and camera poses of a scene with one camera pose moved by `sigmas` (Mahalanobis, true model)."""
    sim = simulate(setup, n, robot_noise=ROBOT, camera_noise=CAMERA, seed=seed)
    rng = np.random.default_rng(seed + 1)
    i = int(rng.integers(n))
    var = NOISE.variances()
    _, _, Jg = pose_residuals(
        sim.X, sim.Y, sim.T_base_gripper_true[i : i + 1], sim.T_camera_target_true[i : i + 1], setup
    )
    S = np.diag([var[0]] * 3 + [var[1]] * 3) + var[2] * Jg[0][:, :3] @ Jg[0][:, :3].T
    u = rng.standard_normal(6)
    d = sigmas * np.linalg.cholesky(S) @ (u / np.linalg.norm(u))
    C = np.array(sim.T_camera_target)
    C[i, :3, :3] = C[i, :3, :3] @ np.asarray(quat.as_matrix(quat.from_rotvec(d[:3])))
    C[i, :3, 3] += d[3:]
    return np.asarray(sim.T_base_gripper), C, i


@pytest.mark.parametrize("setup", SETUPS)
def test_deleted_residual_matches_a_refit_without_the_pose(setup: str) -> None:
    sim = simulate(setup, 20, robot_noise=ROBOT, camera_noise=CAMERA, seed=3)
    G, C = np.asarray(sim.T_base_gripper), np.asarray(sim.T_camera_target)
    every = np.ones(20, dtype=bool)
    fit = refine(G, C, setup, sim.X, sim.Y, noise=NOISE)
    shortcut = leave_one_out(fit.X, fit.Y, G, C, setup, NOISE.variances(), every)
    for i in (0, 7, 13):
        out = every.copy()
        out[i] = False
        without = refine(G[out], C[out], setup, fit.X, fit.Y, noise=NOISE)
        exact = leave_one_out(without.X, without.Y, G, C, setup, NOISE.variances(), out)
        # The shortcut is exact for a linear model; here the model is nearly linear at this noise.
        assert shortcut.t[i] == pytest.approx(exact.t[i], rel=0.02), i
        assert shortcut.dof[i] == 6 * 20 - 18 and exact.dof[i] == 6 * 19 - 12


def test_thresholds_are_bonferroni_f_quantiles() -> None:
    dof = np.array([42, 102, 0])
    thr = f_thresholds(dof, 10, alpha=1e-3)
    assert thr[0] == pytest.approx(f_distribution.isf(1e-4, 6, 42), rel=1e-12)
    assert thr[1] == pytest.approx(f_distribution.isf(1e-4, 6, 102), rel=1e-12)
    assert thr[2] == np.inf
    # More poses, a stricter threshold per pose: the family-wise level stays the same.
    assert f_thresholds(np.array([102]), 100)[0] > f_thresholds(np.array([102]), 10)[0]
    assert 1e-4 <= FAMILY_ALPHA <= 1e-2


@pytest.mark.parametrize("setup", SETUPS)
def test_plausible_noise_models_lie_inside_the_likelihood_bound(setup: str) -> None:
    sim = simulate(setup, 10, robot_noise=ROBOT, camera_noise=CAMERA, seed=11)
    G, C = np.asarray(sim.T_base_gripper), np.asarray(sim.T_camera_target)
    fit = refine(G, C, setup, sim.X, sim.Y)
    r, J, Jg = pose_residuals(fit.X, fit.Y, G, C, setup)
    floor = variance_floor(camera_distance(C))
    var = estimate_variances(r, J, Jg, fit.noise.variances(), floor)
    models = plausible_variances(r, J, Jg, var, floor)
    scale, nll = _restricted_nll(r, J, Jg, floor)
    best = nll(np.log(var / scale))[0]
    assert 2 <= len(models) <= 4
    shares = []
    for v in models:
        assert np.all(v >= floor)
        assert nll(np.maximum(np.log(v / scale), -30.0))[0] <= best + PROFILE_LR_BOUND + 1e-6
        shares.append(v[2] / (v[0] + v[2]))
    # The split's ends bracket the estimate's share, and differ: ten poses cannot pin it down.
    share = var[2] / (var[0] + var[2])
    assert min(shares) <= share + 1e-9 and max(shares) >= share - 1e-9
    assert max(shares) - min(shares) > 0.2


@pytest.mark.parametrize("setup", SETUPS)
def test_small_clean_sets_keep_every_pose(setup: str) -> None:
    lost = []
    for seed in range(30):
        sim = simulate(setup, 10, robot_noise=ROBOT, camera_noise=CAMERA, seed=seed)
        res = calibrate(sim.T_base_gripper, sim.T_camera_target, setup)
        if not res.inliers.all():
            lost.append(seed)
    assert lost == []


@pytest.mark.parametrize("setup", SETUPS)
def test_a_moderate_outlier_is_found_and_nothing_else(setup: str) -> None:
    for seed in (1, 2, 3, 4):
        G, C, i = displaced(setup, seed, sigmas=12.0)
        res = calibrate(G, C, setup)
        assert np.flatnonzero(~res.inliers).tolist() == [i], seed
        assert res.warnings == ()


def test_outlier_scores_of_a_displaced_pose_exceed_one_and_of_the_others_do_not() -> None:
    G, C, i = displaced("eye-to-hand", 5, sigmas=15.0)
    every = np.ones(len(G), dtype=bool)
    fit = refine(G, C, "eye-to-hand", *_start(G, C, "eye-to-hand"))
    score = outlier_scores(fit.X, fit.Y, G, C, "eye-to-hand", fit.noise, every)
    assert score[i] > 1.0
    assert np.delete(score, i).max() < 1.0


def _start(G: np.ndarray, C: np.ndarray, setup: str) -> tuple[np.ndarray, np.ndarray]:
    res = calibrate(G, C, setup, method="daniilidis")
    return np.asarray(res.X), np.asarray(res.Y)


@pytest.mark.parametrize("setup", SETUPS)
def test_data_that_disagree_keep_a_majority_and_say_so(setup: str) -> None:
    sim = simulate(
        setup,
        12,
        robot_noise=ROBOT,
        camera_noise=CAMERA,
        outlier_fraction=0.6,
        outlier_rotation_deg=20.0,
        outlier_translation=0.2,
        seed=4,
    )
    res = calibrate(sim.T_base_gripper, sim.T_camera_target, setup)
    assert res.inliers.sum() >= max(MIN_INLIERS, 12 // 2 + 1)
    assert any("the poses disagree" in w for w in res.warnings), res.warnings


def test_given_noise_is_used_as_given_by_the_decision() -> None:
    # Far too small a given noise: every pose is an outlier under it, but the decision never
    # drops the majority; the noise as given is the model (no plausible alternatives).
    sim = simulate("eye-in-hand", 12, robot_noise=ROBOT, camera_noise=CAMERA, seed=2)
    tiny = NoiseLevels.from_sides(robot=(1e-6, 1e-6), camera=(1e-6, 1e-6))
    res = calibrate(sim.T_base_gripper, sim.T_camera_target, "eye-in-hand", noise=tiny)
    assert res.inliers.sum() >= 7
    assert_allclose(res.noise.variances(), tiny.variances())


def test_the_consensus_quantile_is_numpys_lower_quantile_without_each_hypothesis_own_poses() -> None:
    import warnings as _warnings

    from dualquat.handeye.pipeline.robust_start import _lower_quantile

    rng = np.random.default_rng(0)
    for _ in range(200):
        h, s = rng.integers(1, 30), rng.integers(1, 40)
        values, own, q = rng.random((h, s)), rng.random((h, s)) < 0.2, 0.5 * rng.random()
        with _warnings.catch_warnings():
            _warnings.simplefilter("ignore", RuntimeWarning)  # rows with every entry left out
            expected = np.nanquantile(np.where(own, np.nan, values), q, axis=1, method="lower")
        np.testing.assert_array_equal(_lower_quantile(values, own, q), expected)
