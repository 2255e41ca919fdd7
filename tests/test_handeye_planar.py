"""Motions that cannot determine X (issue 12, part 4): one rotation axis (planar=True), and narrow cones of axes.

Scenes from :mod:`dualquat.handeye.simulation.planar`: a simulated SCARA arm (four axes,
every rotation about the vertical) and flange rotations about axes within a narrow cone.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from dualquat import io
from dualquat.cli import main
from dualquat.errors import DegenerateMotionError, DualQuatError
from dualquat.handeye import calibrate, simulate
from dualquat.handeye._poses import as_pose_dqs
from dualquat.handeye.closed_form.planar import oriented_axis, solve_planar
from dualquat.handeye.diagnostics import PLANAR_NOISE_RATIO, planar_ratio
from dualquat.handeye.pairs import select_pairs
from dualquat.handeye.setups import motions
from dualquat.handeye.simulation.planar import simulate_planar

SETUPS = ["eye-in-hand", "eye-to-hand"]
NOISE = {"robot_noise": (0.001, 0.001), "camera_noise": (0.002, 0.005)}


def rotation_error_deg(R: np.ndarray, R_true: np.ndarray) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(R.T @ R_true) - 1) / 2, -1.0, 1.0))))


def scene_motions(sim):  # type: ignore[no-untyped-def]
    G, C = as_pose_dqs(sim.T_base_gripper, "G"), as_pose_dqs(sim.T_camera_target, "C")
    return motions(G, C, select_pairs(len(G)), sim.setup)


@pytest.mark.parametrize("setup", SETUPS)
def test_planar_closed_form_is_exact_but_for_the_translation_along_the_axis(setup: str) -> None:
    sim = simulate_planar(setup, 12, seed=4)
    x, axis = solve_planar(*scene_motions(sim))
    from dualquat import _core

    X = np.asarray(_core.dqtomat(x))
    assert_allclose(axis, [0.0, 0.0, 1.0], atol=1e-12)
    assert_allclose(X[:3, :3], sim.X[:3, :3], atol=1e-10)
    d = X[:3, 3] - sim.X[:3, 3]
    assert_allclose(d - (d @ axis) * axis, 0.0, atol=1e-10)
    assert X[:3, 3] @ axis == pytest.approx(0.0, abs=1e-12)


def test_oriented_axis_has_its_largest_component_positive() -> None:
    assert_allclose(oriented_axis(np.array([0.1, -3.0, 0.2])), np.array([-0.1, 3.0, -0.2]) / np.sqrt(9.05))


@pytest.mark.parametrize("setup", SETUPS)
def test_planar_ratio_tells_one_axis_within_noise_from_narrow_cones(setup: str) -> None:
    for seed in range(4):
        scara = simulate_planar(setup, 15, seed=seed, **NOISE)
        assert planar_ratio(*scene_motions(scara)) < PLANAR_NOISE_RATIO
        cone = simulate_planar(setup, 15, kind="cone", half_angle_deg=2.0, seed=seed, **NOISE)
        assert planar_ratio(*scene_motions(cone)) > 10 * PLANAR_NOISE_RATIO
        general = simulate(setup, 15, seed=seed, **NOISE)
        assert planar_ratio(*scene_motions(general)) > 1000


@pytest.mark.parametrize("setup", SETUPS)
def test_scara_without_planar_raises_and_names_the_planar_mode(setup: str) -> None:
    for noise in ({}, NOISE):
        sim = simulate_planar(setup, 20, seed=1, **noise)
        with pytest.raises(DegenerateMotionError, match=r"planar=True \(command line: --planar\)"):
            calibrate(sim.T_base_gripper, sim.T_camera_target, setup)


@pytest.mark.parametrize("setup", SETUPS)
def test_scara_with_planar_solves_the_determined_part_within_its_sigma(setup: str) -> None:
    across_ok = rotation_ok = 0
    trials = 12
    for seed in range(trials):
        sim = simulate_planar(setup, 20, seed=seed, **NOISE)
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # in particular no (false) convention hint
            res = calibrate(sim.T_base_gripper, sim.T_camera_target, setup, planar=True)
        u = res.undetermined
        assert u is not None and abs(u @ [0.0, 0.0, 1.0]) > 0.999
        assert res.X[:3, 3] @ u == pytest.approx(0.0, abs=1e-9)  # held at 0 when nothing is known ...
        assert any("held at 0" in w for w in res.warnings)  # ... and said so
        d = res.X[:3, 3] - sim.X[:3, 3]
        across = np.linalg.norm(d - (d @ u) * u)
        across_ok += across <= 3 * res.X_sigma.translation
        rotation_ok += rotation_error_deg(res.X[:3, :3], sim.X[:3, :3]) <= 3 * res.X_sigma.rotation_deg
        # The covariance is zero along the held direction.
        assert u @ res.covariance[3:6, 3:6] @ u == pytest.approx(0.0, abs=1e-18)
    assert across_ok == trials and rotation_ok == trials
    # With the true value given, the whole X matches.
    sim = simulate_planar(setup, 20, seed=0, **NOISE)
    u = np.array([0.0, 0.0, 1.0])
    res = calibrate(sim.T_base_gripper, sim.T_camera_target, setup, planar=True, fixed_z=float(sim.X[:3, 3] @ u))
    assert np.linalg.norm(res.X[:3, 3] - sim.X[:3, 3]) <= 3 * res.X_sigma.translation
    assert np.linalg.norm(res.Y[:3, 3] - sim.Y[:3, 3]) <= 3 * res.Y_sigma.translation
    assert any("held at the value given, fixed_z" in w for w in res.warnings)


def test_planar_options_are_checked() -> None:
    sim = simulate_planar("eye-in-hand", 10, seed=1, **NOISE)
    G, C = sim.T_base_gripper, sim.T_camera_target
    with pytest.raises(DualQuatError, match=r"`fixed_z` .* needs planar=True"):
        calibrate(G, C, "eye-in-hand", fixed_z=0.1)
    with pytest.raises(DualQuatError, match="apply to method='auto' only"):
        calibrate(G, C, "eye-in-hand", method="park", planar=True)
    with pytest.raises(DualQuatError, match="Expected `fixed_z` to be a finite number"):
        calibrate(G, C, "eye-in-hand", planar=True, fixed_z=float("nan"))
    general = simulate("eye-in-hand", 10, seed=1, **NOISE)
    with pytest.raises(DualQuatError, match=r"planar=True \(--planar\) is for motions about one axis"):
        calibrate(general.T_base_gripper, general.T_camera_target, "eye-in-hand", planar=True)


@pytest.mark.parametrize("setup", SETUPS)
@pytest.mark.parametrize("half_angle", [2.0, 5.0, 10.0])
def test_narrow_cones_report_an_honest_sigma_and_name_the_weak_direction(setup: str, half_angle: float) -> None:
    covered = named = 0
    trials = 20
    for seed in range(trials):
        sim = simulate_planar(setup, 20, kind="cone", half_angle_deg=half_angle, seed=seed, **NOISE)
        res = calibrate(sim.T_base_gripper, sim.T_camera_target, setup)
        error_t = np.linalg.norm(res.X[:3, 3] - sim.X[:3, 3])
        error_r = rotation_error_deg(res.X[:3, :3], sim.X[:3, :3])
        covered += error_t <= 3 * res.X_sigma.translation and error_r <= 3 * res.X_sigma.rotation_deg
        named += any(
            "poorly determined" in w and "add motions that rotate about an axis perpendicular" in w
            for w in res.warnings
        )
    # Measured over 60 trials per case: 59 or 60 covered, the direction named in 48 to 60.
    assert covered >= 19
    assert named >= (20 if half_angle < 10 else 14)


def test_cli_planar(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sim = simulate_planar("eye-to-hand", 20, seed=2, **NOISE)
    robot, camera = str(tmp_path / "robot.csv"), str(tmp_path / "camera.csv")
    io.write_csv(robot, io.PoseSeries(sim.T_base_gripper))
    io.write_csv(camera, io.PoseSeries(sim.T_camera_target))
    assert main(["calibrate", robot, camera, "--setup", "eye-to-hand"]) == 4
    assert "--planar" in capsys.readouterr().err
    z = float(sim.X[2, 3])
    assert main(["calibrate", robot, camera, "--setup", "eye-to-hand", "--planar", "--fixed-z", str(z)]) == 0
    out = capsys.readouterr().out
    assert "held at the value given" in out
    t = [float(v) for v in out.split("translation (x, y, z)")[1].split("m\n")[0].split()]
    assert np.linalg.norm(np.array(t) - sim.X[:3, 3]) < 0.01
    assert main(["calibrate", robot, camera, "--setup", "eye-to-hand", "--fixed-z", "0.1"]) == 2
    assert "--fixed-z" in capsys.readouterr().err
