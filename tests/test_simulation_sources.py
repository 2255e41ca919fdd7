"""Tests of the simulator's realistic pose sources: the PnP camera and the six-axis arm.

Layers: the arm's kinematics against an independent oracle (DH products written out with
scipy rotations; finite differences for the Jacobian; inverse kinematics round trips);
every scene of the new models satisfies the setup's chain with X and Y; the noise
statistics match the stated per-pose covariances by Monte Carlo at fixed stations (the
whitened sample covariance is the identity within 5 standard errors), also through the
residual model's robot-noise Jacobian; DH errors change the true poses but not the
reported ones; joint subsets move only those joints; every PnP view shows the whole
board; metres against millimetres; seeds; argument errors.  The camera geometry now
lives in :mod:`dualquat.handeye.camera`, re-exported by the images package.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.spatial.transform import Rotation

from dualquat.errors import DualQuatError
from dualquat.handeye.camera import CameraIntrinsics, project
from dualquat.handeye.model import pose_residuals
from dualquat.handeye.simulation import SimulatedPoses, simulate
from dualquat.handeye.simulation.arm import (
    MIXED_FAMILIES,
    UR5_DH,
    ArmRobot,
    forward_kinematics,
    inverse_kinematics,
    joint_origins,
)
from dualquat.handeye.simulation.pnp_camera import DEFAULT_INTRINSICS, PnPCamera, chessboard_points

pytest.importorskip("cv2")

SETUPS = ["eye-in-hand", "eye-to-hand"]
K = 5.0  # bounds in standard errors


# -- oracles ---------------------------------------------------------------------------------


def rigid(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def dh_oracle(dh: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``Rz(θ) Tz(d) Tx(a) Rx(α)`` multiplied out link by link, with scipy's rotations."""
    T = np.eye(4)
    for (a, alpha, d, offset), angle in zip(dh, q, strict=True):
        Rz = rigid(Rotation.from_rotvec([0, 0, angle + offset]).as_matrix(), np.zeros(3))
        Tz = rigid(np.eye(3), np.array([0, 0, d]))
        Tx = rigid(np.eye(3), np.array([a, 0, 0]))
        Rx = rigid(Rotation.from_rotvec([alpha, 0, 0]).as_matrix(), np.zeros(3))
        T = T @ Rz @ Tz @ Tx @ Rx
    return T


def pose_difference(T_true: np.ndarray, T: np.ndarray) -> np.ndarray:
    """``(log(R_trueᵀ R), t - t_true)`` ``(N, 6)``: the perturbation convention of the model (scipy log)."""
    rot = Rotation.from_matrix(np.swapaxes(T_true[..., :3, :3], -1, -2) @ T[..., :3, :3]).as_rotvec()
    return np.concatenate([rot, T[..., :3, 3] - T_true[..., :3, 3]], axis=-1)


def chain_error(sim: SimulatedPoses) -> float:
    G, C = sim.T_base_gripper_true, sim.T_camera_target_true
    r = G @ sim.X @ C - sim.Y if sim.setup == "eye-in-hand" else sim.X @ C - G @ sim.Y
    return float(np.max(np.abs(r[:, :3, :3]))), float(np.max(np.abs(r[:, :3, 3])) / sim.length_scale)


def assert_whitened_identity(d: np.ndarray, cov: np.ndarray) -> None:
    """d ``(n, 6)`` draws claimed to be N(0, cov_i): the whitened sample covariance is I within K standard errors."""
    L = np.linalg.cholesky(cov)
    w = np.linalg.solve(L, d[..., None])[..., 0]
    n = len(w)
    S = w.T @ w / n
    assert np.all(np.abs(np.diag(S) - 1) < K * math.sqrt(2 / n)), np.diag(S)
    off = S - np.diag(np.diag(S))
    assert np.max(np.abs(off)) < K / math.sqrt(n), off
    assert np.all(np.abs(w.mean(axis=0)) < K / math.sqrt(n))


# -- the arm's kinematics ----------------------------------------------------------------------


def test_forward_kinematics_matches_the_dh_products() -> None:
    rng = np.random.default_rng(1)
    q = rng.uniform(-math.pi, math.pi, size=(20, 6))
    dh = UR5_DH + rng.normal(0, 0.01, size=(6, 4))
    T = forward_kinematics(dh, q)
    for k in range(len(q)):
        assert_allclose(T[k], dh_oracle(dh, q[k]), rtol=0, atol=1e-14)
    # The origins of the DH frames: the last is the flange.
    assert_allclose(joint_origins(dh, q)[:, 5], T[:, :3, 3], rtol=0, atol=1e-15)
    # Broadcasting over leading axes
    assert forward_kinematics(dh, q.reshape(4, 5, 6)).shape == (4, 5, 4, 4)


def test_ur5_home_pose() -> None:
    # All joints zero: the arm stretched along -x, the flange at (a2 + a3, -(d4 + d6), d1 - d5).
    T = forward_kinematics(UR5_DH, np.zeros(6))
    assert_allclose(T[:3, 3], [-0.81725, -0.19145, -0.005491], rtol=0, atol=1e-12)


def test_jacobian_is_the_derivative_in_the_model_convention() -> None:
    rng = np.random.default_rng(2)
    h = 1e-6
    for q in rng.uniform(-3, 3, size=(5, 6)):
        T, J = forward_kinematics(UR5_DH, q, jacobian=True)
        numeric = np.zeros((6, 6))
        for j in range(6):
            dq = np.zeros(6)
            dq[j] = h
            plus, minus = forward_kinematics(UR5_DH, q + dq), forward_kinematics(UR5_DH, q - dq)
            numeric[:, j] = (pose_difference(T, plus) - pose_difference(T, minus)) / (2 * h)
        assert_allclose(J, numeric, rtol=0, atol=1e-8)


def test_inverse_kinematics_round_trip() -> None:
    sim = simulate("eye-in-hand", 60, seed=3)  # reachable flange poses of the usual scene
    q, found = inverse_kinematics(UR5_DH, sim.T_base_gripper_true, min_height=0.02)
    assert found.mean() > 0.9
    assert_allclose(forward_kinematics(UR5_DH, q[found]), sim.T_base_gripper_true[found], rtol=0, atol=1e-12)
    assert np.all(joint_origins(UR5_DH, q[found])[:, :5, 2] > 0.02)
    assert np.all((q >= -math.pi) & (q < math.pi))
    # Out of reach: 2 m away
    far = np.array(sim.T_base_gripper_true[:2])
    far[:, :3, 3] = [2.0, 0.0, 0.5]
    assert not inverse_kinematics(UR5_DH, far)[1].any()


# -- every scene satisfies the chain ------------------------------------------------------------

MODELS = {
    "pnp": {"camera_model": "pnp"},
    "pnp-noisy": {"camera_model": PnPCamera(pixel_noise=0.5)},
    "arm": {"robot_model": ArmRobot(joint_noise=2e-4)},
    "arm-dh": {"robot_model": ArmRobot(joint_noise=1e-4, dh_error=(1e-3, 1e-3))},
    "wrist": {"robot_model": ArmRobot(joints=(3, 4, 5), joint_noise=1e-4)},
    "mixed": {
        "robot_model": ArmRobot(joints="mixed", dh_error=(5e-4, 5e-4)),
        "camera_model": PnPCamera(pixel_noise=0.3),
    },
}


@pytest.mark.parametrize("model", list(MODELS))
@pytest.mark.parametrize("setup", SETUPS)
def test_true_poses_satisfy_the_chain(setup: str, model: str) -> None:
    sim = simulate(setup, 30, seed=4, **MODELS[model])
    rot, tra = chain_error(sim)
    assert rot < 1e-12 and tra < 1e-12
    for T in (sim.T_base_gripper, sim.T_camera_target):
        R = T[:, :3, :3]
        assert np.max(np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3))) < 1e-12
    assert sim.camera_model == ("pnp" if "camera_model" in MODELS[model] else "pose")
    assert sim.robot_model == ("arm" if "robot_model" in MODELS[model] else "pose")
    assert (sim.camera_covariance is None) == (sim.camera_model == "pose")
    assert (sim.robot_covariance is None) == (sim.robot_model == "pose")
    if sim.arm is not None:
        assert sim.joint_angles is not None and sim.joint_angles_true is not None and sim.dh_true is not None
        assert_allclose(forward_kinematics(sim.dh_true, sim.joint_angles_true), sim.T_base_gripper_true, atol=1e-12)
        assert_allclose(forward_kinematics(sim.arm.dh, sim.joint_angles), sim.T_base_gripper, atol=1e-12)
        assert np.all(joint_origins(sim.dh_true, sim.joint_angles_true)[:, :5, 2] > 0.0)


def test_noise_free_pnp_gives_the_true_poses() -> None:
    sim = simulate("eye-to-hand", 10, camera_model="pnp", seed=5)
    assert_allclose(sim.T_camera_target, sim.T_camera_target_true, rtol=0, atol=1e-9)
    assert_array_equal(sim.T_base_gripper, sim.T_base_gripper_true)
    assert sim.camera_covariance is not None
    assert_array_equal(sim.camera_covariance, 0.0)


def test_old_models_have_no_covariances_and_the_same_streams() -> None:
    sim = simulate("eye-in-hand", 10, robot_noise=(0.001, 0.001), seed=6)
    for name in ("camera_covariance", "robot_covariance", "pnp", "arm", "pixels", "joint_angles", "dh_true"):
        assert getattr(sim, name) is None
    # The pose camera with the arm: the camera noise is that of the pose model with the same seed.
    a = simulate("eye-in-hand", 10, camera_noise=(0.002, 0.003), seed=6)
    b = simulate("eye-in-hand", 10, camera_noise=(0.002, 0.003), robot_model="arm", seed=6)
    assert_allclose(
        pose_difference(b.T_camera_target_true, b.T_camera_target),
        pose_difference(a.T_camera_target_true, a.T_camera_target),
        rtol=0,
        atol=1e-15,
    )


# -- the noise statistics against the stated covariances (Monte Carlo at fixed stations) --------


def fixed_stations(setup: str, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n copies of one usual station of a scene, with that scene's X and Y."""
    base = simulate(setup, 3, camera_model="pnp", robot_model="arm", seed=seed)
    return np.repeat(base.T_base_gripper_true[1][None], n, axis=0), base.X, base.Y


@pytest.mark.parametrize("setup", SETUPS)
def test_pnp_errors_follow_the_camera_covariance(setup: str) -> None:
    stations, X, Y = fixed_stations(setup, 400, 7)
    sim = simulate(setup, stations=stations, X=X, Y=Y, camera_model=PnPCamera(pixel_noise=0.2), seed=8)
    assert sim.camera_covariance is not None
    assert_allclose(sim.camera_covariance, np.repeat(sim.camera_covariance[:1], 400, axis=0), rtol=1e-12)
    d = pose_difference(sim.T_camera_target_true, sim.T_camera_target)
    assert_whitened_identity(d, sim.camera_covariance)
    # The PnP error is anisotropic: largest along the line of sight.
    t = sim.T_camera_target_true[0, :3, 3]
    u = t / np.linalg.norm(t)
    cov_t = sim.camera_covariance[0, 3:, 3:]
    along = u @ cov_t @ u
    assert along > 0.9 * np.linalg.eigvalsh(cov_t)[-1]
    assert along > 4 * (np.trace(cov_t) - along) / 2


def test_pixel_noise_is_as_stated() -> None:
    stations, X, Y = fixed_stations("eye-in-hand", 50, 9)
    cam = PnPCamera(pixel_noise=0.4)
    sim = simulate("eye-in-hand", stations=stations, X=X, Y=Y, camera_model=cam, seed=10)
    assert sim.pixels is not None and sim.pnp is not None
    T = sim.T_camera_target_true
    true_uv = project(np.einsum("nij,pj->npi", T[:, :3, :3], sim.pnp.target_points) + T[:, None, :3, 3], cam.camera)
    noise = (sim.pixels - true_uv).ravel()
    assert abs(np.sqrt(np.mean(noise**2)) / 0.4 - 1) < K / math.sqrt(2 * noise.size)
    assert abs(noise.mean()) < K * 0.4 / math.sqrt(noise.size)


@pytest.mark.parametrize("setup", SETUPS)
def test_joint_noise_follows_the_robot_covariance(setup: str) -> None:
    stations, X, Y = fixed_stations(setup, 3000, 11)
    arm = ArmRobot(joint_noise=[3e-4, 3e-4, 2e-4, 1e-4, 1e-4, 5e-4])
    sim = simulate(setup, stations=stations, X=X, Y=Y, robot_model=arm, seed=12)
    assert sim.robot_covariance is not None and sim.joint_angles is not None and sim.joint_angles_true is not None
    assert_whitened_identity(pose_difference(sim.T_base_gripper_true, sim.T_base_gripper), sim.robot_covariance)
    # The encoder readings are the true angles plus the stated noise, per joint.
    dq = sim.joint_angles - sim.joint_angles_true
    assert np.all(np.abs(dq.std(axis=0) / arm.joint_noise - 1) < K / math.sqrt(2 * len(dq)))


@pytest.mark.parametrize("setup", SETUPS)
def test_covariances_are_in_the_residual_convention(setup: str) -> None:
    # The residual of the model at the true X, Y: Cov(r_i) = J_g Σ_robot J_gᵀ + Σ_camera.
    stations, X, Y = fixed_stations(setup, 800, 13)
    sim = simulate(
        setup,
        stations=stations,
        X=X,
        Y=Y,
        robot_model=ArmRobot(joint_noise=2e-4),
        camera_model=PnPCamera(pixel_noise=0.2),
        seed=14,
    )
    assert sim.robot_covariance is not None and sim.camera_covariance is not None
    r, _, Jg = pose_residuals(sim.X, sim.Y, sim.T_base_gripper, sim.T_camera_target, setup)
    assert Jg is not None
    cov = np.einsum("nij,njk,nlk->nil", Jg, sim.robot_covariance, Jg) + sim.camera_covariance
    assert_whitened_identity(r, cov)


def test_covariances_scale_with_the_units() -> None:
    kwargs = {
        "robot_model": ArmRobot(joint_noise=1e-4, dh_error=(1e-3, 0.0)),
        "camera_model": PnPCamera(pixel_noise=0.3),
    }
    m = simulate("eye-in-hand", 8, seed=15, **kwargs)
    mm = simulate("eye-in-hand", 8, seed=15, units="mm", **kwargs)
    assert_allclose(mm.T_base_gripper[:, :3, 3], 1000 * m.T_base_gripper[:, :3, 3], rtol=1e-14)
    assert_allclose(mm.T_camera_target[:, :3, 3], 1000 * m.T_camera_target[:, :3, 3], rtol=1e-14)
    assert_array_equal(mm.joint_angles, m.joint_angles)
    scale = np.array([1, 1, 1, 1000, 1000, 1000.0])
    for a, b in ((mm.camera_covariance, m.camera_covariance), (mm.robot_covariance, m.robot_covariance)):
        assert_allclose(a, b * np.outer(scale, scale), rtol=1e-14)
    assert_allclose(mm.dh_true[:, [0, 2]], 1000 * m.dh_true[:, [0, 2]], rtol=1e-14)
    assert_allclose(mm.pnp.target_points, 1000 * m.pnp.target_points, rtol=1e-15)
    assert_allclose(mm.arm.dh[:, [0, 2]], 1000 * UR5_DH[:, [0, 2]], rtol=1e-15)


# -- DH errors, joint subsets, mixed sequences --------------------------------------------------


@pytest.mark.parametrize("setup", SETUPS)
def test_dh_errors_change_the_true_poses_not_the_reported_ones(setup: str) -> None:
    exact = simulate(setup, 25, robot_model=ArmRobot(joint_noise=1e-4), seed=16)
    biased = simulate(setup, 25, robot_model=ArmRobot(joint_noise=1e-4, dh_error=(1e-3, 1e-3)), seed=16)
    assert_array_equal(biased.T_base_gripper, exact.T_base_gripper)
    assert_array_equal(biased.joint_angles_true, exact.joint_angles_true)
    assert_array_equal(biased.joint_angles, exact.joint_angles)
    assert_array_equal(exact.dh_true, UR5_DH)
    moved = np.linalg.norm(biased.T_base_gripper_true[:, :3, 3] - exact.T_base_gripper_true[:, :3, 3], axis=-1)
    assert np.all(moved > 1e-4) and np.all(moved < 0.02)
    assert_array_equal(biased.X, exact.X)
    # Both scenes satisfy the chain with their own true poses.
    for sim in (exact, biased):
        assert max(chain_error(sim)) < 1e-12
    # The DH error is systematic: not in the covariance, which is that of the joint noise alone.
    assert_array_equal(biased.robot_covariance, exact.robot_covariance)


@pytest.mark.parametrize("setup", SETUPS)
def test_joint_subsets_move_only_those_joints(setup: str) -> None:
    arm = ArmRobot(joints=(3, 4, 5), joint_range_deg=25.0)
    sim = simulate(setup, 30, robot_model=arm, seed=17)
    q = sim.joint_angles_true
    assert q is not None
    assert_array_equal(q[:, :3], np.repeat(q[:1, :3], 30, axis=0))
    assert np.all(np.ptp(q[:, 3:], axis=0) > math.radians(10))
    # Within the range of a base configuration (the midpoint of the extremes is within it).
    centre = (q[:, 3:].max(axis=0) + q[:, 3:].min(axis=0)) / 2
    assert np.all(np.abs(q[:, 3:] - centre) <= math.radians(25.0) + 1e-12)
    # Consecutive stations are rotated apart as in the usual scene.
    R = sim.T_base_gripper_true[:, :3, :3]
    angles = Rotation.from_matrix(np.swapaxes(R[:-1], -1, -2) @ R[1:]).magnitude()
    assert np.all(np.degrees(angles) >= 10.0 - 1e-9)


def test_mixed_sequences_are_blocks_of_families() -> None:
    sim = simulate("eye-in-hand", 120, robot_model=ArmRobot(joints="mixed", block_size=12), seed=18)
    q = sim.joint_angles_true
    assert q is not None and sim.n_poses == 120
    seen = set()
    for start in range(0, 120, 12):
        block = q[start : start + 12]
        moving = tuple(int(j) for j in np.flatnonzero(np.ptp(block, axis=0) > 0))
        family = moving if len(moving) < 6 else None
        assert family in MIXED_FAMILIES, moving
        seen.add(family)
    assert len(seen) >= 3


# -- what the PnP camera sees -----------------------------------------------------------------


def board_pixels(sim: SimulatedPoses) -> np.ndarray:
    assert sim.pnp is not None
    T = sim.T_camera_target_true / np.array([1, 1, 1, sim.length_scale])[None, None, :]
    points = sim.pnp.target_points / sim.length_scale
    pc = np.einsum("nij,pj->npi", T[:, :3, :3], points) + T[:, None, :3, 3]
    assert np.all(pc[..., 2] > 0)
    return np.asarray(project(pc, sim.pnp.camera))


@pytest.mark.parametrize("setup", SETUPS)
def test_every_pnp_view_shows_the_whole_board(setup: str) -> None:
    narrow = CameraIntrinsics(2600.0, 2600.0, 639.5, 511.5, width=1280, height=1024)
    for cam in (PnPCamera(margin=20.0), PnPCamera(intrinsics=narrow)):
        sim = simulate(setup, 25, camera_model=cam, seed=19)
        uv = board_pixels(sim)
        lo = -0.5 + cam.margin
        assert np.all(uv >= lo)
        assert np.all(uv[..., 0] <= 1279.5 - cam.margin) and np.all(uv[..., 1] <= 1023.5 - cam.margin)
    # The narrow camera rejects some of the usual stations: the scene differs from the pose model's.
    usual = simulate(setup, 25, seed=19)
    assert not np.allclose(sim.T_base_gripper_true, usual.T_base_gripper_true)


def test_sees_board_rules() -> None:
    cam = PnPCamera()
    points = chessboard_points()
    facing = rigid(Rotation.from_rotvec([math.pi, 0, 0]).as_matrix(), np.array([0.0, 0.0, 0.5]))  # +z to the camera
    tilted = facing @ rigid(Rotation.from_rotvec([math.radians(75), 0, 0]).as_matrix(), np.zeros(3))
    aside = facing.copy()
    aside[0, 3] = 0.3  # half the board out of the image
    behind = facing.copy()
    behind[2, 3] = -0.5
    back_face = rigid(np.eye(3), np.array([0.0, 0.0, 0.5]))  # the board's +z away from the camera
    seen = cam.sees_board(np.stack([facing, tilted, aside, behind, back_face]), points)
    assert seen.tolist() == [True, False, False, False, False]


def test_given_stations_must_show_the_board() -> None:
    base = simulate("eye-in-hand", 5, camera_model="pnp", seed=20)
    stations = np.array(base.T_base_gripper_true)
    stations[2, :3, 3] += [0.0, 0.0, -0.25]  # the camera 25 cm lower: the target out of view
    with pytest.raises(
        DualQuatError, match=r"does not see the whole board from 1 of the given `stations` \(first: index 2\)"
    ):
        simulate("eye-in-hand", stations=stations, X=base.X, Y=base.Y, camera_model="pnp", seed=20)


def test_given_stations_must_be_reachable_by_the_arm() -> None:
    base = simulate("eye-to-hand", 4, seed=21)
    stations = np.array(base.T_base_gripper_true)
    stations[3, :3, 3] = [1.5, 0.0, 0.3]
    with pytest.raises(DualQuatError, match=r"arm cannot reach 1 of the given `stations` \(first: index 3\)"):
        simulate("eye-to-hand", stations=stations, X=base.X, Y=base.Y, robot_model="arm", seed=21)


# -- seeds, read-only results, errors ---------------------------------------------------------


def test_same_seed_same_scene() -> None:
    kwargs = {"robot_model": ArmRobot(joints="mixed", joint_noise=1e-4), "camera_model": PnPCamera(pixel_noise=0.3)}
    a = simulate("eye-to-hand", 24, seed=22, **kwargs)
    b = simulate("eye-to-hand", 24, seed=22, **kwargs)
    for name in ("T_base_gripper", "T_camera_target", "camera_covariance", "robot_covariance", "pixels", "dh_true"):
        assert_array_equal(getattr(a, name), getattr(b, name))
        with pytest.raises(ValueError, match="read-only"):
            getattr(a, name)[0] = 0.0
    assert "camera_model=PnPCamera(" in repr(a) and "pixel_noise=0.3" in repr(a) and "joints='mixed'" in repr(a)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"camera_model": "opencv"}, r"Expected `camera_model` to be 'pose', 'pnp' or a PnPCamera, got 'opencv'"),
        ({"robot_model": 3}, r"Expected `robot_model` to be 'pose', 'arm' or an ArmRobot, got 3"),
        (
            {"camera_model": "pnp", "camera_noise": (0.001, 0.0)},
            r"Expected `camera_noise` to be \(0, 0\) with camera_model='pnp'",
        ),
        (
            {"robot_model": "arm", "robot_noise": (0.0, 0.001)},
            r"Expected `robot_noise` to be \(0, 0\) with robot_model='arm'",
        ),
    ],
)
def test_model_argument_errors(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(DualQuatError, match=match):
        simulate("eye-in-hand", 5, seed=0, **kwargs)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (
            lambda: ArmRobot(joints=(2, 6)),
            r"`joints` to be None, 'mixed' or distinct joint indices in 0-5, got \(2, 6\)",
        ),
        (lambda: ArmRobot(joints=(1, 1)), r"distinct joint indices in 0-5, got \(1, 1\)"),
        (lambda: ArmRobot(joints="wrist"), r"got 'wrist'"),
        (lambda: ArmRobot(joint_noise=-1e-4), r"`joint_noise` to be a finite non-negative number or 6 of them"),
        (lambda: ArmRobot(joint_noise=[1e-4] * 5), r"`joint_noise` to be a finite non-negative number or 6 of them"),
        (lambda: ArmRobot(dh_error=(1e-3,)), r"`dh_error` to be a pair \(length sigma in metres, angle sigma"),
        (lambda: ArmRobot(dh=np.zeros((5, 4))), r"`dh` to have shape \(6, 4\), got \(5, 4\)"),
        (lambda: ArmRobot(joint_range_deg=0), r"`joint_range_deg` to be a number in \(0, 180\], got 0"),
        (lambda: ArmRobot(block_size=1), r"`block_size` to be an integer of at least 2, got 1"),
        (lambda: PnPCamera(pixel_noise=-0.1), r"`pixel_noise` to be a number in \[0, inf\], got -0.1"),
        (lambda: PnPCamera(target_points=np.zeros((3, 3))), r"`target_points` to have shape \(M, 3\) with M >= 4"),
        (
            lambda: PnPCamera(intrinsics=CameraIntrinsics(1000.0, 1000.0, 320.0, 240.0)),
            r"`intrinsics` to have an image size",
        ),
    ],
)
def test_model_construction_errors(make: object, match: str) -> None:
    with pytest.raises(DualQuatError, match=match):
        make()  # type: ignore[operator]


def test_missing_opencv_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "cv2", None)  # `import cv2` raises ImportError
    with pytest.raises(
        DualQuatError, match=r'simulate\(\.\.\., camera_model="pnp"\) needs OpenCV .*pip install "dualquat\[images\]"'
    ):
        simulate("eye-in-hand", 5, camera_model="pnp", seed=0)
    simulate("eye-in-hand", 5, robot_model="arm", seed=0)  # the arm needs no OpenCV


def test_importing_the_simulators_does_not_import_opencv() -> None:
    code = "import sys, dualquat.handeye.simulation, dualquat.handeye.camera; print('cv2' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_images_reexports_the_camera_geometry() -> None:
    from dualquat.handeye import camera, images

    for name in ("CameraIntrinsics", "project", "solve_pnp", "pnp_covariance", "PnPSolution"):
        assert getattr(images, name) is getattr(camera, name)
    assert DEFAULT_INTRINSICS.width == 1280 and DEFAULT_INTRINSICS.fx == 1400.0
