"""Noise as real pose sources make it (issue 13): variance components, per-pose covariances, model selection.

Layers: the components' restricted likelihood (derivatives against finite differences,
the default model reproduced by the generic path), the covariance inputs and their file,
then ``calibrate`` on camera poses whose noise is much larger along the line of sight
(as PnP's is): the richer model is chosen, given covariances reach the Cramér-Rao bound
with an honest 1-sigma, and isotropic data keep the default model.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from dualquat import io
from dualquat import quaternion as quat
from dualquat.cli import main
from dualquat.errors import DualQuatError, PoseFileError, ShapeError
from dualquat.handeye import calibrate, simulate
from dualquat.handeye.model import ComponentModel, PoseCovariances, pose_residuals, refine
from dualquat.handeye.model.components import DEFAULT_COMPONENTS, _restricted, component_factors, whiten_with

SETUPS = ["eye-in-hand", "eye-to-hand"]
ROBOT = (0.0005, 0.0005)


def los_scene(setup: str, seed: int, n: int = 20, lateral: float = 0.001, depth: float = 0.006):  # type: ignore[no-untyped-def]
    """A scene whose camera noise is 6x larger along the line of sight; the true per-pose covariances."""
    sim = simulate(setup, n, robot_noise=ROBOT, camera_noise=(0.0, 0.0), seed=seed)
    rng = np.random.default_rng(seed + 123)
    C_true = np.asarray(sim.T_camera_target_true)
    d = C_true[:, :3, 3] / np.linalg.norm(C_true[:, :3, 3], axis=1, keepdims=True)
    dd = d[:, :, None] * d[:, None, :]
    S = np.zeros((n, 6, 6))
    S[:, :3, :3] = 0.002**2 * np.eye(3)
    S[:, 3:, 3:] = lateral**2 * (np.eye(3) - dd) + depth**2 * dd
    e = np.einsum("nij,nj->ni", np.linalg.cholesky(S), rng.standard_normal((n, 6)))
    C = C_true.copy()
    C[:, :3, :3] = C_true[:, :3, :3] @ np.asarray(quat.as_matrix(quat.from_rotvec(e[:, :3])))
    C[:, :3, 3] += e[:, 3:]
    S_robot = np.zeros((n, 6, 6))
    S_robot[:, :3, :3] = ROBOT[0] ** 2 * np.eye(3)
    S_robot[:, 3:, 3:] = ROBOT[1] ** 2 * np.eye(3)
    return sim, C, S, S_robot


def bound(sim, S: np.ndarray, S_robot: np.ndarray, setup: str) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The Cramér-Rao bound (traces of X's rotation and translation blocks) of the given covariances."""
    r, J, Jg = pose_residuals(sim.X, sim.Y, sim.T_base_gripper_true, sim.T_camera_target_true, setup)
    _, Jw = whiten_with(r, J, S + Jg @ S_robot @ np.swapaxes(Jg, -1, -2))
    cov = np.linalg.inv(np.einsum("nia,nib->ab", Jw, Jw))
    return np.array([np.trace(cov[:3, :3]), np.trace(cov[3:6, 3:6])])


def x_error(X: np.ndarray, X_true: np.ndarray) -> np.ndarray:
    R = X[:3, :3].T @ X_true[:3, :3]
    return np.array([np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)), np.linalg.norm(X[:3, 3] - X_true[:3, 3])])


@pytest.mark.parametrize("setup", SETUPS)
def test_restricted_likelihood_derivatives_match_finite_differences(setup: str) -> None:
    sim = simulate(setup, 25, robot_noise=(0.001, 0.001), camera_noise=(0.002, 0.005), seed=5)
    r, J, Jg = pose_residuals(sim.X, sim.Y, sim.T_base_gripper, sim.T_camera_target, setup)
    names = (*DEFAULT_COMPONENTS, "camera line of sight", "robot rotation about the base")
    S = component_factors(names, Jg, np.asarray(sim.T_base_gripper), np.asarray(sim.T_camera_target))
    v = np.array([4e-6, 2.6e-5, 1e-6, 3e-6, 2e-7])
    _, g, h = _restricted(r, J, S, None, v)
    eps = 1e-4
    for k in range(len(v)):
        up, down = v.copy(), v.copy()
        up[k] *= 1 + eps
        down[k] *= 1 - eps
        (fu, gu, _), (fd, gd, _) = _restricted(r, J, S, None, up), _restricted(r, J, S, None, down)
        assert g[k] == pytest.approx((fu - fd) / (2 * eps * v[k]), rel=1e-4)
        np.testing.assert_allclose(h[k], (gu - gd) / (2 * eps * v[k]), rtol=1e-4, atol=1e-6 * np.abs(h).max())


@pytest.mark.parametrize("setup", SETUPS)
def test_the_generic_path_reproduces_the_default_model(setup: str) -> None:
    sim = simulate(setup, 30, robot_noise=(0.001, 0.001), camera_noise=(0.002, 0.005), seed=5)
    G, C = np.asarray(sim.T_base_gripper), np.asarray(sim.T_camera_target)
    start = calibrate(G, C, setup, method="daniilidis")
    default = refine(G, C, setup, start.X, start.Y)
    generic = refine(
        G, C, setup, start.X, start.Y, model=ComponentModel(DEFAULT_COMPONENTS, 1.3 * default.noise.variances())
    )
    np.testing.assert_allclose(generic.X, default.X, atol=1e-8)
    np.testing.assert_allclose(
        generic.covariance, default.covariance, rtol=1e-4, atol=1e-6 * np.abs(default.covariance).max()
    )
    assert generic.noise.translation == pytest.approx(default.noise.translation, rel=1e-4)


def test_given_covariances_are_checked() -> None:
    good = np.tile(np.eye(6) * 1e-6, (4, 1, 1))
    assert PoseCovariances.checked(good, None, 4).camera is not None
    with pytest.raises(ShapeError, match=r"Expected `camera_covariance` to have shape \(4, 6, 6\)"):
        PoseCovariances.checked(good[:3], None, 4)
    bad = good.copy()
    bad[2, 0, 0] = np.nan
    with pytest.raises(DualQuatError, match="`robot_covariance` contains NaN or inf"):
        PoseCovariances.checked(None, bad, 4)
    bad = good.copy()
    bad[1, 0, 1] = 1e-7
    with pytest.raises(DualQuatError, match=r"`camera_covariance`\[1\] is not symmetric"):
        PoseCovariances.checked(bad, None, 4)
    bad = good.copy()
    bad[3, 5, 5] = -1e-6
    with pytest.raises(DualQuatError, match=r"`camera_covariance`\[3\] is not positive semi-definite"):
        PoseCovariances.checked(bad, None, 4)
    sim = simulate("eye-in-hand", 4, seed=1)
    with pytest.raises(DualQuatError, match="apply to method='auto' only"):
        calibrate(sim.T_base_gripper, sim.T_camera_target, "eye-in-hand", "park", camera_covariance=good)


@pytest.mark.parametrize("setup", SETUPS)
def test_line_of_sight_noise_selects_the_richer_model_and_given_covariances_reach_the_bound(setup: str) -> None:
    trials = 24
    errors = {"auto": [], "given": [], "park": []}
    bounds, sigmas, chosen = [], [], 0
    for k in range(trials):
        sim, C, S, S_robot = los_scene(setup, 100 + k)
        G = sim.T_base_gripper
        auto = calibrate(G, C, setup)
        given = calibrate(G, C, setup, camera_covariance=S, robot_covariance=S_robot)
        errors["auto"].append(x_error(auto.X, sim.X))
        errors["given"].append(x_error(given.X, sim.X))
        errors["park"].append(x_error(calibrate(G, C, setup, method="park").X, sim.X))
        bounds.append(bound(sim, S, S_robot, setup))
        sigmas.append([np.radians(given.X_sigma.rotation_deg), given.X_sigma.translation])
        chosen += auto.noise_model is not None and "camera line of sight" in auto.noise_model.names
    mse = {key: np.mean(np.array(e) ** 2, axis=0) for key, e in errors.items()}
    crb = np.mean(bounds, axis=0)
    # Measured over 40 trials: the model chosen in all; MSE / CRB 0.91-1.09 (auto), 0.91-1.09 (given).
    # An MSE over 24 trials of 3-vectors scatters by about 20 % (chi-square, 72 degrees of freedom):
    # the bound below is 3 of those above 1.
    assert chosen >= trials - 1
    assert np.all(mse["auto"] / crb < 1.6) and np.all(mse["given"] / crb < 1.6)
    # The reported 1-sigma of the given-covariance fit against the observed spread (measured 0.96-1.05).
    ratio = np.sqrt(np.mean(np.array(sigmas) ** 2, axis=0) / mse["given"])
    assert np.all((ratio > 0.75) & (ratio < 1.3))
    # A closed form that weighs every pose alike is far worse in translation (measured 2.5-3.9x the bound).
    assert mse["park"][1] > 1.8 * mse["auto"][1]


def test_a_scale_of_the_given_covariances_is_estimated() -> None:
    sim, C, S, S_robot = los_scene("eye-to-hand", 7, n=40)
    res = calibrate(
        sim.T_base_gripper,
        C,
        "eye-to-hand",
        camera_covariance=S / 4,
        robot_covariance=S_robot / 4,
        covariance_scale="estimate",
    )
    assert res.noise_model is not None and res.noise_model.names == ("given covariances",)
    assert res.noise_model.levels["given covariances"] == pytest.approx(2.0, rel=0.25)  # sigma factor sqrt(4)
    fixed = calibrate(
        sim.T_base_gripper, C, "eye-to-hand", camera_covariance=S, robot_covariance=S_robot, covariance_scale=2.0
    )
    assert fixed.noise_model is not None and fixed.noise_model.names == ()


@pytest.mark.parametrize("setup", SETUPS)
def test_isotropic_data_keep_the_default_model(setup: str) -> None:
    richer = 0
    for k in range(15):
        sim = simulate(setup, 20, robot_noise=(0.001, 0.001), camera_noise=(0.002, 0.005), seed=200 + k)
        richer += calibrate(sim.T_base_gripper, sim.T_camera_target, setup).noise_model is not None
    assert richer <= 1  # measured 0 or 1 of 40


def _write_covariances(path: Path, S: np.ndarray, unit: str = "m") -> str:
    data = {"format": "dualquat pose covariances", "version": 1, "units": {"rotation": "rad", "translation": unit}}
    data["poses"] = [{"covariance": c.tolist()} for c in S]
    path.write_text(json.dumps(data), encoding="utf-8")
    return str(path)


def test_covariance_files_are_read_in_the_asked_unit(tmp_path: Path) -> None:
    S = np.tile(np.diag([1e-6, 1e-6, 1e-6, 4e-6, 4e-6, 9e-6]), (3, 1, 1))
    S[:, 0, 3] = S[:, 3, 0] = 1e-7
    path = _write_covariances(tmp_path / "c.json", S)
    np.testing.assert_allclose(io.read_pose_covariances(path), S)
    mm = io.read_pose_covariances(path, to_unit="mm")
    np.testing.assert_allclose(mm[:, 3:, 3:], S[:, 3:, 3:] * 1e6)
    np.testing.assert_allclose(mm[:, 0, 3], S[:, 0, 3] * 1e3)
    np.testing.assert_allclose(mm[:, :3, :3], S[:, :3, :3])
    np.savez(tmp_path / "c.npz", covariance=S)
    np.testing.assert_allclose(io.read_pose_covariances(tmp_path / "c.npz"), S)
    with pytest.raises(PoseFileError, match="holds 3 covariances for 4 poses"):
        io.read_pose_covariances(path, n_poses=4)
    (tmp_path / "bad.json").write_text('{"poses": [[1, 2]]}', encoding="utf-8")
    with pytest.raises(PoseFileError, match=r"expected one 6 x 6 covariance per pose, got an array of shape \(1, 2\)"):
        io.read_pose_covariances(tmp_path / "bad.json")


def test_cli_reads_per_pose_covariances(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sim, C, S, S_robot = los_scene("eye-in-hand", 3)
    robot, camera = str(tmp_path / "robot.csv"), str(tmp_path / "camera.csv")
    io.write_csv(robot, io.PoseSeries(sim.T_base_gripper))
    io.write_csv(camera, io.PoseSeries(C))
    cov = _write_covariances(tmp_path / "camera_cov.json", S)
    rob = _write_covariances(tmp_path / "robot_cov.json", S_robot)
    argv = ["calibrate", robot, camera, "--setup", "eye-in-hand", "--camera-covariance", cov, "--robot-covariance", rob]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "translation (x, y, z)" in out
    short = _write_covariances(tmp_path / "short.json", S[:5])
    assert main(["calibrate", robot, camera, "--setup", "eye-in-hand", "--camera-covariance", short]) == 3
    assert "holds 5 covariances for 20 poses" in capsys.readouterr().err
    assert main(["calibrate", robot, camera, "--setup", "eye-in-hand", "--covariance-scale", "estimate"]) == 2


def test_the_chosen_noise_model_is_reported_in_the_file_the_summary_and_the_report() -> None:
    pytest.importorskip("matplotlib")
    from dualquat.cli import _summary
    from dualquat.handeye.export import result_to_dict
    from dualquat.report import render_report

    sim, C, S, S_robot = los_scene("eye-in-hand", 5)
    res = calibrate(sim.T_base_gripper, C, "eye-in-hand")
    assert res.noise_model is not None and "camera line of sight" in res.noise_model.names
    line = res.noise_model.describe("m")
    assert "camera line of sight" in line and " m" in line and "deg" in line
    data = result_to_dict(res)
    assert data["noise_model"]["components"] == list(res.noise_model.names)
    assert data["noise_model"]["levels"] == pytest.approx(res.noise_model.levels)
    assert data["noise_model"]["given_covariances"] == []
    json.dumps(data)  # JSON-ready
    assert f"noise model (per axis): {line}" in _summary(res, "m")
    html = render_report(res, T_base_gripper=sim.T_base_gripper, T_camera_target=C)
    assert "Noise model:" in html and "camera line of sight" in html

    given = calibrate(sim.T_base_gripper, C, "eye-in-hand", camera_covariance=S, robot_covariance=S_robot)
    assert given.noise_model is not None
    assert given.noise_model.describe().startswith("camera and robot covariances as given")
    assert result_to_dict(given)["noise_model"]["given_covariances"] == ["camera", "robot"]
    # The default model writes no noise_model entry.
    plain = simulate("eye-in-hand", 20, seed=1)
    assert "noise_model" not in result_to_dict(calibrate(plain.T_base_gripper, plain.T_camera_target, "eye-in-hand"))


def test_the_score_of_a_component_predicts_its_gain() -> None:
    from dualquat.handeye.model.components import estimate_components, gain_of_last_component, restricted_value

    los, C_los, _, _ = los_scene("eye-in-hand", 9, n=30)
    fit = calibrate(los.T_base_gripper, C_los, "eye-in-hand")
    plain = simulate("eye-in-hand", 30, robot_noise=ROBOT, camera_noise=(0.002, 0.002), seed=9)
    cases = (
        (fit.X, fit.Y, los.T_base_gripper, C_los, True),
        (plain.X, plain.Y, plain.T_base_gripper, plain.T_camera_target, False),
    )
    for X, Y, G, C, strong in cases:
        r, J, Jg = pose_residuals(X, Y, G, C, "eye-in-hand")
        S0 = component_factors(DEFAULT_COMPONENTS, Jg, G, C)
        var, _ = estimate_components(r, J, S0, None, np.full(3, 1e-6), np.full(3, 1e-14))
        S1 = component_factors((*DEFAULT_COMPONENTS, "camera line of sight"), Jg, G, C)
        gain = gain_of_last_component(r, J, S1, var)
        _, value = estimate_components(r, J, S1, None, np.concatenate([var, [var[1]]]), np.full(4, 1e-14))
        actual = restricted_value(r, J, S0, None, var) - value
        penalty = np.log(6 * len(r))
        if strong:  # 6x the lateral noise along the line of sight: far above the penalty, as the fit says
            assert gain > penalty and actual > penalty
        else:  # isotropic: nothing to gain, and the fit agrees
            assert gain < 0.25 * penalty and actual < penalty
