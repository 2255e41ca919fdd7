"""Tests of dualquat.handeye.simulation: the hand-eye scene simulator.

Layers: the chain of each setup on noise-free data (to rounding); the measurements
are exact rigid transforms; the noise model as documented, checked statistically on
2000 poses with bounds stated in standard errors; gross errors of exactly the stated
size and count; metres versus millimetres; the geometry of the scene (reach, the
camera sees the target, informative motions); seeds and the independence of the
random streams; explicit X and Y; read-only results; argument errors.

Oracles are independent of the library: scipy's Rotation for logarithms and angles,
plain NumPy for inverses and products.  Tolerances: rotation entries are of size 1
and compared to 1e-12; translations to ``1e-12 * scale`` with ``scale`` = 1 m in the
chosen unit (1 or 1000), i.e. 1e-12 relative.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.spatial.transform import Rotation

from dualquat.errors import DualQuatError, NonFiniteError, NotRotationError, ShapeError
from dualquat.handeye.simulation import SimulatedPoses, simulate

SETUPS = ["eye-in-hand", "eye-to-hand"]
SCALE = {"m": 1.0, "mm": 1000.0}
ARRAY_FIELDS = ["T_base_gripper", "T_camera_target", "T_base_gripper_true", "T_camera_target_true", "X", "Y"]


# -- oracles ---------------------------------------------------------------------------


def inv(T: np.ndarray) -> np.ndarray:
    """Rigid inverse [R^T, -R^T t; 0 1], plain NumPy."""
    out = np.zeros_like(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def body_log(R_true: np.ndarray, R_meas: np.ndarray) -> np.ndarray:
    """Body-frame rotation perturbation log(R_true^T R_meas) as rotation vectors (scipy)."""
    return Rotation.from_matrix(np.swapaxes(R_true, -1, -2) @ R_meas).as_rotvec()


def angle_deg(R: np.ndarray) -> np.ndarray:
    return np.degrees(Rotation.from_matrix(R).magnitude())


def chain_residual(sim: SimulatedPoses, measured: bool = False) -> np.ndarray:
    """Left side minus right side of the setup's chain for every pose."""
    T_bg = sim.T_base_gripper if measured else sim.T_base_gripper_true
    T_ct = sim.T_camera_target if measured else sim.T_camera_target_true
    if sim.setup == "eye-in-hand":
        return T_bg @ sim.X @ T_ct - sim.Y
    return sim.X @ T_ct - T_bg @ sim.Y


def assert_chain(sim: SimulatedPoses, tol: float = 1e-12) -> None:
    res = chain_residual(sim)
    scale = SCALE[sim.units]
    assert np.max(np.abs(res[:, :3, :3])) < tol
    assert np.max(np.abs(res[:, :3, 3])) < tol * scale
    assert_array_equal(res[:, 3], 0.0)


# -- the chain on noise-free data -------------------------------------------------------


@pytest.mark.parametrize("units", ["m", "mm"])
@pytest.mark.parametrize("setup", SETUPS)
def test_noise_free_data_satisfies_the_chain(setup: str, units: str) -> None:
    sim = simulate(setup, 50, units=units, seed=7)
    assert_chain(sim)
    # Without noise or outliers the measurements are the true poses, bit for bit.
    assert_array_equal(sim.T_base_gripper, sim.T_base_gripper_true)
    assert_array_equal(sim.T_camera_target, sim.T_camera_target_true)
    assert not sim.outliers.any()


@pytest.mark.parametrize("setup", SETUPS)
def test_relative_motions_satisfy_ax_xb(setup: str) -> None:
    sim = simulate(setup, 12, seed=11)
    T_bg, T_ct = sim.T_base_gripper_true, sim.T_camera_target_true
    if setup == "eye-in-hand":  # A = inv(T_bg_i) T_bg_j, B = T_ct_i inv(T_ct_j): A X = X B
        A, B = inv(T_bg[:-1]) @ T_bg[1:], T_ct[:-1] @ inv(T_ct[1:])
    else:  # A = inv(T_bg_i) T_bg_j, B = inv(T_ct_i) T_ct_j: A Y = Y B
        A, B = inv(T_bg[:-1]) @ T_bg[1:], inv(T_ct[:-1]) @ T_ct[1:]
    Z = sim.X if setup == "eye-in-hand" else sim.Y
    assert_allclose(A @ Z, Z @ B, rtol=0, atol=1e-12)


@pytest.mark.parametrize("setup", SETUPS)
def test_true_poses_satisfy_the_chain_also_with_noise_and_outliers(setup: str) -> None:
    sim = simulate(setup, 30, robot_noise=(0.01, 0.01), camera_noise=(0.01, 0.01), outlier_fraction=0.2, seed=2)
    assert_chain(sim)
    # and the measured ones do not
    assert np.max(np.abs(chain_residual(sim, measured=True))) > 1e-3


@pytest.mark.parametrize("units", ["m", "mm"])
@pytest.mark.parametrize("setup", SETUPS)
def test_measurements_are_exactly_rigid(setup: str, units: str) -> None:
    sim = simulate(
        setup, 200, robot_noise=(0.05, 0.01), camera_noise=(0.05, 0.01), outlier_fraction=0.2, units=units, seed=4
    )
    for name in ARRAY_FIELDS:
        T = getattr(sim, name)
        T = T if T.ndim == 3 else T[None]
        R = T[:, :3, :3]
        assert np.max(np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3))) < 1e-14, name
        assert np.max(np.abs(np.linalg.det(R) - 1)) < 1e-14, name
        assert_array_equal(T[:, 3], np.broadcast_to([0.0, 0, 0, 1], (len(T), 4)))
        assert T.dtype == np.float64


# -- the noise model --------------------------------------------------------------------

# With n samples of N(0, sigma^2) the RMS estimates sigma with a relative standard error
# 1/sqrt(2n), the mean has standard error sigma/sqrt(n), a correlation coefficient
# 1/sqrt(n), and the fraction within one sigma (p = 0.6827) sqrt(p(1-p)/n).  Every
# bound below is 5 standard errors (a false alarm about once in 1.7 million per check;
# the data are seeded, so the outcome is fixed anyway).
N_STAT = 2000
K = 5.0


def check_gaussian(samples: np.ndarray, sigma: float) -> None:
    """samples: (N, 3) draws claimed to be N(0, sigma^2 I3)."""
    n = samples.shape[0]
    flat = samples.ravel()
    # pooled RMS over the 3n values, and per axis
    assert abs(np.sqrt(np.mean(flat**2)) / sigma - 1) < K / np.sqrt(2 * flat.size)
    assert np.all(np.abs(np.sqrt(np.mean(samples**2, axis=0)) / sigma - 1) < K / np.sqrt(2 * n))
    # zero mean per axis
    assert np.all(np.abs(samples.mean(axis=0)) < K * sigma / np.sqrt(n))
    # uncorrelated axes (isotropic)
    corr = np.corrcoef(samples.T)
    assert np.max(np.abs(corr - np.eye(3))) < K / np.sqrt(n)
    # Gaussian shape: the fraction within one sigma
    p = math.erf(1 / math.sqrt(2))
    assert abs(np.mean(np.abs(flat) < sigma) - p) < K * np.sqrt(p * (1 - p) / flat.size)


@pytest.mark.parametrize("setup", SETUPS)
def test_noise_matches_the_documented_model(setup: str) -> None:
    robot, camera = (0.002, 0.004), (0.005, 0.003)
    sim = simulate(setup, N_STAT, robot_noise=robot, camera_noise=camera, seed=123)
    sides = [
        (sim.T_base_gripper_true, sim.T_base_gripper, robot),
        (sim.T_camera_target_true, sim.T_camera_target, camera),
    ]
    draws = []
    for T_true, T_meas, (sigma_r, sigma_t) in sides:
        d_omega = body_log(T_true[:, :3, :3], T_meas[:, :3, :3])
        d_t = T_meas[:, :3, 3] - T_true[:, :3, 3]
        check_gaussian(d_omega, sigma_r)
        check_gaussian(d_t, sigma_t)
        draws += [d_omega / sigma_r, d_t / sigma_t]
    # the four noise sources are mutually uncorrelated (12 normalized components)
    corr = np.corrcoef(np.concatenate(draws, axis=1).T)
    assert np.max(np.abs(corr - np.eye(12))) < K / np.sqrt(N_STAT)


@pytest.mark.parametrize("setup", SETUPS)
def test_rotation_and_translation_noise_are_separate(setup: str) -> None:
    # Rotation noise multiplies R on the right and leaves t alone; translation noise
    # is added to t and leaves R alone (unlike a left perturbation, which moves t).
    rot_only = simulate(setup, 20, robot_noise=(0.01, 0.0), camera_noise=(0.01, 0.0), seed=5)
    for T_true, T_meas in [
        (rot_only.T_base_gripper_true, rot_only.T_base_gripper),
        (rot_only.T_camera_target_true, rot_only.T_camera_target),
    ]:
        assert_array_equal(T_meas[:, :3, 3], T_true[:, :3, 3])
        assert np.all(angle_deg(np.swapaxes(T_true[:, :3, :3], -1, -2) @ T_meas[:, :3, :3]) > 0)
    trans_only = simulate(setup, 20, robot_noise=(0.0, 0.01), camera_noise=(0.0, 0.01), seed=5)
    for T_true, T_meas in [
        (trans_only.T_base_gripper_true, trans_only.T_base_gripper),
        (trans_only.T_camera_target_true, trans_only.T_camera_target),
    ]:
        assert_array_equal(T_meas[:, :3, :3], T_true[:, :3, :3])
        assert np.all(np.linalg.norm(T_meas[:, :3, 3] - T_true[:, :3, 3], axis=-1) > 0)


def test_noise_on_one_side_only() -> None:
    sim = simulate("eye-in-hand", 20, camera_noise=(0.01, 0.01), seed=8)
    assert_array_equal(sim.T_base_gripper, sim.T_base_gripper_true)
    assert not np.array_equal(sim.T_camera_target, sim.T_camera_target_true)
    sim = simulate("eye-to-hand", 20, robot_noise=(0.01, 0.01), seed=8)
    assert_array_equal(sim.T_camera_target, sim.T_camera_target_true)
    assert not np.array_equal(sim.T_base_gripper, sim.T_base_gripper_true)


# -- gross errors -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("setup", "n", "fraction", "count", "degrees", "length", "units"),
    [
        ("eye-in-hand", 20, 0.1, 2, 10.0, 0.05, "m"),
        ("eye-to-hand", 20, 0.3, 6, 10.0, 0.05, "m"),
        ("eye-in-hand", 10, 0.25, 3, 25.0, 0.02, "mm"),  # 2.5 rounds up
        ("eye-to-hand", 10, 0.05, 1, 90.0, 0.0, "mm"),  # 0.5 rounds up
        ("eye-in-hand", 7, 0.0, 0, 10.0, 0.05, "m"),
    ],
)
def test_outliers_have_the_stated_count_and_size(
    setup: str, n: int, fraction: float, count: int, degrees: float, length: float, units: str
) -> None:
    kwargs: dict[str, Any] = {"robot_noise": (0.001, 0.002), "camera_noise": (0.002, 0.001), "units": units, "seed": 99}
    sim = simulate(
        setup, n, outlier_fraction=fraction, outlier_rotation_deg=degrees, outlier_translation=length, **kwargs
    )
    clean = simulate(setup, n, **kwargs)  # the same scene and noise, no gross errors
    assert sim.outliers.dtype == np.bool_ and sim.outliers.shape == (n,)
    assert int(sim.outliers.sum()) == count
    out, inl = sim.outliers, ~sim.outliers
    # everything but the outliers' camera measurements is untouched
    assert_array_equal(sim.T_base_gripper, clean.T_base_gripper)
    assert_array_equal(sim.T_camera_target[inl], clean.T_camera_target[inl])
    assert_array_equal(sim.T_camera_target_true, clean.T_camera_target_true)
    # relative to the noisy-but-inlier value: exactly the stated rotation and translation
    R_in, R_out = clean.T_camera_target[out, :3, :3], sim.T_camera_target[out, :3, :3]
    if count:
        assert_allclose(angle_deg(np.swapaxes(R_in, -1, -2) @ R_out), degrees, rtol=0, atol=1e-9)
        jump = np.linalg.norm(sim.T_camera_target[out, :3, 3] - clean.T_camera_target[out, :3, 3], axis=-1)
        assert_allclose(jump, length * SCALE[units], rtol=1e-12, atol=1e-12 * SCALE[units])
    assert sim.outlier_rotation_deg == degrees and sim.outlier_translation == length


def test_outlier_axes_and_directions_vary() -> None:
    sim = simulate("eye-in-hand", 100, outlier_fraction=0.5, seed=3)
    clean = simulate("eye-in-hand", 100, seed=3)
    out = sim.outliers
    axes = body_log(clean.T_camera_target[out, :3, :3], sim.T_camera_target[out, :3, :3])
    dirs = sim.T_camera_target[out, :3, 3] - clean.T_camera_target[out, :3, 3]
    for v in (axes, dirs):
        s = np.linalg.svd(v / np.linalg.norm(v, axis=-1, keepdims=True), compute_uv=False)
        assert s[2] / np.sqrt(len(v)) > 0.3  # spread over all of 3-D, not one direction
    assert np.flatnonzero(out).tolist() != list(range(50))  # chosen by the seed, not the first half


# -- units ----------------------------------------------------------------------------


@pytest.mark.parametrize("setup", SETUPS)
def test_mm_scene_is_1000_times_the_m_scene(setup: str) -> None:
    kwargs: dict[str, Any] = {
        "robot_noise": (0.001, 0.002),
        "camera_noise": (0.003, 0.001),
        "outlier_fraction": 0.2,
        "seed": 21,
    }
    m = simulate(setup, 40, units="m", **kwargs)
    mm = simulate(setup, 40, units="mm", **kwargs)
    assert (m.units, mm.units, m.length_scale, mm.length_scale) == ("m", "mm", 1.0, 1000.0)
    assert_array_equal(mm.outliers, m.outliers)
    for name in ARRAY_FIELDS:
        a, b = getattr(m, name), getattr(mm, name)
        assert_array_equal(b[..., :3, :3], a[..., :3, :3])
        assert_allclose(b[..., :3, 3], 1000 * a[..., :3, 3], rtol=1e-15, atol=0)
        assert_array_equal(b[..., 3, :], a[..., 3, :])
    # the translation noise is in metres and scaled: its RMS in mm is 1000 x sigma
    d_t = mm.T_base_gripper[:, :3, 3] - mm.T_base_gripper_true[:, :3, 3]
    assert 0.5 < np.sqrt(np.mean(d_t**2)) / (1000 * 0.002) < 1.5
    assert mm.robot_noise == (0.001, 0.002)  # stored as passed, in metres


# -- the scene --------------------------------------------------------------------------


def check_reach(sim: SimulatedPoses) -> None:
    p = sim.T_base_gripper_true[:, :3, 3] / SCALE[sim.units]
    r = np.linalg.norm(p, axis=-1)
    assert np.all((r >= 0.3) & (r <= 0.75))
    assert np.all(p[:, 2] > 0.1)


def view_angles(sim: SimulatedPoses) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance of the target from the camera, angle of the target origin off the optical
    axis, and angle between the target's +z axis and the direction to the camera (deg)."""
    t = sim.T_camera_target_true[:, :3, 3] / SCALE[sim.units]
    d = np.linalg.norm(t, axis=-1)
    off_axis = np.degrees(np.arccos(np.clip(t[:, 2] / d, -1, 1)))
    z_target = sim.T_camera_target_true[:, :3, 2]
    facing = np.degrees(np.arccos(np.clip(np.einsum("ni,ni->n", z_target, -t / d[:, None]), -1, 1)))
    return d, off_axis, facing


@pytest.mark.parametrize("units", ["m", "mm"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_eye_in_hand_camera_sees_the_target(seed: int, units: str) -> None:
    sim = simulate("eye-in-hand", 300, units=units, seed=seed)
    check_reach(sim)
    d, off_axis, facing = view_angles(sim)
    assert np.all(sim.T_camera_target_true[:, 2, 3] > 0)  # in front of the camera
    assert np.all((d >= 0.3 - 1e-12) & (d <= 0.6 + 1e-12))
    assert np.all(off_axis <= 15 + 1e-9)
    assert np.max(off_axis) > 10  # the pointing error is really drawn
    # the target lies flat on the table (+z up) and the camera is 20-45 degrees off the vertical
    assert_allclose(sim.Y[:3, 2], [0, 0, 1], atol=1e-15)
    assert sim.Y[2, 3] == 0
    assert np.all((facing >= 20 - 1e-9) & (facing <= 45 + 1e-9))
    # default X: a camera 8-12 cm from the flange, rotated 10-50 degrees
    assert 0.08 <= np.linalg.norm(sim.X[:3, 3]) / SCALE[units] <= 0.12
    assert 10 <= angle_deg(sim.X[:3, :3]) <= 50


@pytest.mark.parametrize("units", ["m", "mm"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_eye_to_hand_camera_sees_the_target(seed: int, units: str) -> None:
    sim = simulate("eye-to-hand", 300, units=units, seed=seed)
    check_reach(sim)
    d, off_axis, facing = view_angles(sim)
    assert np.all(sim.T_camera_target_true[:, 2, 3] > 0)
    assert np.all(off_axis <= 25 + 1e-9)
    assert np.all(facing <= 40 + 1e-9)  # the target's face is turned to the camera
    assert np.max(facing) > 30  # and it is really tilted
    assert np.all((d > 0.6) & (d < 2.0))
    # the fixed camera is 1.0-1.5 m from the workspace centre and looks at it within 5 degrees
    to_centre = np.array([0.5, 0.0, 0.35]) - sim.X[:3, 3] / SCALE[units]
    assert 1.0 <= np.linalg.norm(to_centre) <= 1.5
    cos_aim = sim.X[:3, 2] @ to_centre / np.linalg.norm(to_centre)
    assert np.degrees(np.arccos(np.clip(cos_aim, -1.0, 1.0))) <= 5 + 1e-9
    # default Y: a target 5-15 cm from the flange, rotated 10-50 degrees
    assert 0.05 <= np.linalg.norm(sim.Y[:3, 3]) / SCALE[units] <= 0.15
    assert 10 <= angle_deg(sim.Y[:3, :3]) <= 50


@pytest.mark.parametrize("n", [5, 20, 200])
@pytest.mark.parametrize("setup", SETUPS)
def test_relative_motions_are_informative(setup: str, n: int) -> None:
    for seed in range(5):
        sim = simulate(setup, n, seed=seed)
        R = sim.T_base_gripper_true[:, :3, :3]
        # consecutive motions: at least 10 degrees each
        consecutive = np.swapaxes(R[:-1], -1, -2) @ R[1:]
        assert np.all(angle_deg(consecutive) >= 10 - 1e-9)
        # all pairs: the rotation angles span at least 10-60 degrees, and stay realistic
        i, j = np.triu_indices(n, 1)
        pairs = angle_deg(np.swapaxes(R[i], -1, -2) @ R[j])
        assert pairs.max() >= 60 if n >= 20 else pairs.max() >= 30
        assert np.percentile(pairs, 95) <= 120
        # the rotation axes of the consecutive motions are far from parallel
        axes = Rotation.from_matrix(consecutive).as_rotvec()
        axes /= np.linalg.norm(axes, axis=-1, keepdims=True)
        s = np.linalg.svd(axes, compute_uv=False)
        assert s[1] / np.sqrt(len(axes)) > 0.3, s
        # the camera side sees the same rotation angles (A and B are conjugate)
        C = sim.T_camera_target_true[:, :3, :3]
        cam = np.swapaxes(C[:-1], -1, -2) @ C[1:]
        assert_allclose(angle_deg(cam), angle_deg(consecutive), atol=1e-9)


def test_larger_scenes_are_fast_and_valid() -> None:
    sim = simulate("eye-to-hand", 10_000, robot_noise=(0.001, 0.001), camera_noise=(0.001, 0.001), seed=1)
    assert sim.n_poses == 10_000
    assert_chain(sim)


# -- seeds and random streams -------------------------------------------------------------


def fields_equal(a: SimulatedPoses, b: SimulatedPoses) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in [*ARRAY_FIELDS, "outliers"])


@pytest.mark.parametrize("setup", SETUPS)
def test_same_seed_same_scene_other_seed_other_scene(setup: str) -> None:
    kwargs: dict[str, Any] = {"robot_noise": (0.001, 0.001), "camera_noise": (0.002, 0.002), "outlier_fraction": 0.3}
    a = simulate(setup, 15, seed=42, **kwargs)
    b = simulate(setup, 15, seed=42, **kwargs)
    c = simulate(setup, 15, seed=43, **kwargs)
    assert fields_equal(a, b)
    for f in ARRAY_FIELDS:
        assert not np.allclose(getattr(a, f), getattr(c, f)), f
    assert (a.seed, c.seed) == (42, 43)
    assert simulate(setup, 15, seed=np.int64(42), **kwargs).seed == 42


def test_seed_none_is_recorded_and_reproduces() -> None:
    a = simulate("eye-in-hand", 10, camera_noise=(0.01, 0.01))
    b = simulate("eye-in-hand", 10, camera_noise=(0.01, 0.01))
    assert isinstance(a.seed, int) and a.seed != b.seed
    assert fields_equal(a, simulate("eye-in-hand", 10, camera_noise=(0.01, 0.01), seed=a.seed))


@pytest.mark.parametrize("setup", SETUPS)
def test_random_streams_are_independent(setup: str) -> None:
    base = simulate(setup, 25, seed=6)
    noisy = simulate(setup, 25, robot_noise=(0.01, 0.01), camera_noise=(0.01, 0.01), outlier_fraction=0.2, seed=6)
    # the noise-free scene does not depend on the noise or the outliers
    for f in ["T_base_gripper_true", "T_camera_target_true", "X", "Y"]:
        assert_array_equal(getattr(noisy, f), getattr(base, f))
    # the robot noise does not depend on the camera noise level
    other = simulate(setup, 25, robot_noise=(0.01, 0.01), camera_noise=(0.02, 0.0), seed=6)
    assert_array_equal(other.T_base_gripper, noisy.T_base_gripper)
    # passing the default X explicitly gives the same scene (to rounding) and the same Y
    same = simulate(setup, 25, X=base.X, seed=6)
    assert_array_equal(same.Y, base.Y)
    assert_allclose(same.T_base_gripper_true, base.T_base_gripper_true, rtol=0, atol=1e-14)
    assert_allclose(same.T_camera_target_true, base.T_camera_target_true, rtol=0, atol=1e-14)


# -- explicit X and Y -------------------------------------------------------------------


def rigid(rotvec: list[float], t: list[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = t
    return T


@pytest.mark.parametrize("units", ["m", "mm"])
def test_explicit_X_and_Y_eye_in_hand(units: str) -> None:
    s = SCALE[units]
    X = rigid([0.1, -0.3, 0.2], [0.02 * s, -0.05 * s, 0.09 * s])
    Y = rigid([0.0, 0.0, 1.0], [0.5 * s, 0.1 * s, 0.0])
    sim = simulate("eye-in-hand", 30, X=X, Y=Y, units=units, seed=1)
    assert_allclose(sim.X, X, rtol=0, atol=1e-15 * s)
    assert_allclose(sim.Y, Y, rtol=0, atol=1e-15 * s)
    assert_array_equal(sim.X[:3, 3], X[:3, 3])  # translations kept exactly
    assert_chain(sim)
    check_reach(sim)


def test_explicit_X_and_Y_eye_to_hand_in_mm() -> None:
    X = rigid([2.0, -0.5, 1.0], [1500.0, 300.0, 900.0])
    # a camera at (1.5, 0.3, 0.9) m looking at the workspace centre
    z = np.array([0.5, 0.0, 0.35]) - X[:3, 3] / 1000
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    X[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    Y = rigid([0.3, 0.3, 0.0], [0.0, 0.0, 120.0])
    sim = simulate("eye-to-hand", 30, X=X, Y=Y, units="mm", seed=1)
    assert_allclose(sim.X, X, rtol=0, atol=1e-12)
    assert_chain(sim)
    check_reach(sim)
    _, off_axis, facing = view_angles(sim)
    assert np.all(off_axis <= 25 + 1e-9) and np.all(facing <= 40 + 1e-9)


def test_nearly_rigid_X_is_made_exactly_rigid() -> None:
    X = rigid([0.2, 0.1, -0.4], [0.05, 0.0, 0.08])
    X_near = X.copy()
    X_near[:3, :3] += 1e-8 * np.arange(9).reshape(3, 3)  # within the 1e-6 tolerance
    sim = simulate("eye-in-hand", 10, X=X_near, seed=0)
    R = sim.X[:3, :3]
    assert np.max(np.abs(R.T @ R - np.eye(3))) < 1e-15
    assert np.max(np.abs(sim.X - X_near)) < 1e-7
    assert_chain(sim)


def test_unreachable_scene_raises() -> None:
    far = rigid([0, 0, 0], [3.0, 0.0, 0.0])
    with pytest.raises(DualQuatError, match=r"Could not place 10 eye-in-hand stations.*reachable"):
        simulate("eye-in-hand", 10, Y=far, seed=0)
    with pytest.raises(DualQuatError, match=r"Could not place 10 eye-to-hand stations"):
        simulate("eye-to-hand", 10, X=rigid([0, 0, 0], [0.5, 0.0, 2.0]), seed=0)  # above, looking up


# -- the result object ----------------------------------------------------------------------


def test_result_is_frozen_and_read_only() -> None:
    sim = simulate("eye-in-hand", 5, outlier_fraction=0.2, seed=0)
    for name in [*ARRAY_FIELDS, "outliers"]:
        arr = getattr(sim, name)
        assert not arr.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            arr[..., 0] = 0
    with pytest.raises(dataclasses.FrozenInstanceError):
        sim.X = np.eye(4)  # type: ignore[misc]
    assert sim.n_poses == 5
    assert sim.T_base_gripper.shape == sim.T_camera_target.shape == (5, 4, 4)
    assert sim.X.shape == sim.Y.shape == (4, 4)
    assert repr(sim) == (
        "SimulatedPoses(setup='eye-in-hand', n_poses=5, units='m', robot_noise=(0.0, 0.0), "
        "camera_noise=(0.0, 0.0), outliers=1, seed=0)"
    )


def test_inputs_are_not_mutated() -> None:
    X = rigid([0.1, 0.2, 0.3], [0.05, 0.05, 0.05])
    X_copy = X.copy()
    sim = simulate("eye-in-hand", 5, X=X, seed=0)
    assert_array_equal(X, X_copy)
    assert sim.X is not X


def test_minimum_number_of_poses() -> None:
    assert simulate("eye-to-hand", 3, seed=0).n_poses == 3


# -- argument errors --------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        (
            {"setup": "eye_in_hand"},
            DualQuatError,
            r"Expected `setup` to be 'eye-in-hand' or 'eye-to-hand', got 'eye_in_hand'",
        ),
        ({"n_poses": 2}, DualQuatError, r"`n_poses` to be at least 3, got 2"),
        ({"n_poses": 4.0}, DualQuatError, r"`n_poses` to be an integer of at least 3, got 4.0"),
        ({"n_poses": True}, DualQuatError, r"`n_poses` to be an integer"),
        (
            {"robot_noise": (-0.1, 0.0)},
            DualQuatError,
            r"`robot_noise` to be a pair .* non-negative numbers, got \(-0.1",
        ),
        ({"camera_noise": (0.1,)}, DualQuatError, r"`camera_noise` to be a pair"),
        ({"camera_noise": (0.1, float("nan"))}, DualQuatError, r"`camera_noise` to be a pair .*finite"),
        ({"camera_noise": 0.1}, DualQuatError, r"`camera_noise` to be a pair"),
        ({"outlier_fraction": 1.0}, DualQuatError, r"`outlier_fraction` to be a number in \[0, 1\), got 1.0"),
        ({"outlier_fraction": -0.1}, DualQuatError, r"`outlier_fraction` to be a number in \[0, 1\)"),
        ({"outlier_rotation_deg": 200}, DualQuatError, r"`outlier_rotation_deg` to be a number in \[0, 180\]"),
        ({"outlier_translation": -1}, DualQuatError, r"`outlier_translation` to be a number in \[0, inf\]"),
        ({"units": "cm"}, DualQuatError, r"Expected `units` to be 'm' or 'mm', got 'cm'"),
        ({"seed": -1}, DualQuatError, r"`seed` to be a non-negative integer or None, got -1"),
        ({"seed": 1.5}, DualQuatError, r"`seed` to be a non-negative integer or None"),
        ({"X": np.eye(3)}, ShapeError, r"Expected `X` to have shape \(4, 4\), got \(3, 3\)"),
        ({"Y": np.eye(4)[None]}, ShapeError, r"Expected `Y` to have shape \(4, 4\), got \(1, 4, 4\)"),
        ({"X": 2 * np.eye(4)}, NotRotationError, r"`X` is not a rigid transform: constraint error"),
        ({"Y": np.diag([1.0, 1, -1, 1])}, NotRotationError, r"`Y` is not a rigid transform"),
        ({"X": np.full((4, 4), np.nan)}, NonFiniteError, r"`X` contains NaN or inf"),
        ({"X": [["a"] * 4] * 4}, DualQuatError, r"`X` to be an array of real numbers"),
    ],
)
def test_argument_errors(kwargs: dict[str, object], error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        simulate(**kwargs)  # type: ignore[arg-type]
    assert issubclass(error, ValueError)
