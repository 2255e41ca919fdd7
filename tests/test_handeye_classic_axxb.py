"""Tests of the classic AX = XB solvers: Tsai-Lenz, Park-Martin, Horaud-Dornaika, Andreff.

Layers: exact (noise-free) simulated scenes to 1e-9, both setups, metres and
millimetres, several pairings; the same answer under random sign flips of the input
dual quaternions and in millimetres as in metres under noise; the steps' building
blocks against independent oracles; OpenCV's ``calibrateHandEye`` on noisy data,
fed the same motions it builds itself; degenerate and edge-case motions (parallel
axes, no rotation, X or motions rotating by 180 degrees, two motions, pure rotations);
input errors.

Oracles are independent of the solvers: scipy's Rotation for angles and logarithms,
plain NumPy for inverses and products, ``dualquat._core.qmul`` for the quaternion
multiplication matrices.  Tolerances: rotation errors are angles in radians
(``|log(R_est^T R_true)|``); translation errors are relative to the true translation's
length.

How OpenCV builds its motions (found by experiment, and the tight comparisons below
confirm it): every pair i < j of the N stations, with ``Hg_ij = Hg_j^-1 Hg_i`` and
``Hc_ij = Hc_j Hc_i^-1`` for the poses it is given.  Eye-in-hand it is given
``Hg = T_base_gripper`` and ``Hc = T_camera_target``, so its motions are dualquat's
eye-in-hand motions of the pairs (j, i); eye-to-hand it is given
``Hg = T_base_gripper^-1`` (OpenCV's documented eye-to-hand usage) and returns
T_base_camera, and its motions are dualquat's eye-to-hand motions of the pairs (i, j).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

from dualquat import _core
from dualquat import quaternion as quat
from dualquat.errors import DegenerateMotionError, DualQuatError, NonFiniteError, ShapeError
from dualquat.handeye.closed_form.andreff import project_rotation, solve_andreff, stack_motion_equations
from dualquat.handeye.closed_form.horaud import left_matrix, right_matrix, solve_horaud
from dualquat.handeye.closed_form.park import rotation_vectors, solve_park
from dualquat.handeye.closed_form.tsai import solve_tsai
from dualquat.handeye.pairs import select_pairs
from dualquat.handeye.setups import motions
from dualquat.handeye.simulation import SimulatedPoses, simulate

Solver = Callable[[np.ndarray, np.ndarray], np.ndarray]

SOLVERS: dict[str, Solver] = {
    "tsai": solve_tsai,
    "park": solve_park,
    "horaud": solve_horaud,
    "andreff": solve_andreff,
    "andreff-joint": partial(solve_andreff, joint=True),
}
METHODS = list(SOLVERS)
SETUPS = ["eye-in-hand", "eye-to-hand"]
SCALE = {"m": 1.0, "mm": 1000.0}
#: OpenCV's own synthetic protocol (radians, metres): camera and robot pose noise.
CAMERA_NOISE = (0.002, 0.005)
ROBOT_NOISE = (0.001, 0.001)


# -- oracles and helpers ------------------------------------------------------------------


def inv(T: np.ndarray) -> np.ndarray:
    """Rigid inverse [R^T, -R^T t; 0 1], plain NumPy."""
    out = np.zeros_like(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def as_matrix(x: np.ndarray) -> np.ndarray:
    return np.asarray(_core.dqtomat(x))


def rotation_error(T: np.ndarray, T_ref: np.ndarray) -> float:
    """Angle (radians) of R^T R_ref, by scipy."""
    return float(Rotation.from_matrix(T[:3, :3].T @ T_ref[:3, :3]).magnitude())


def translation_error(T: np.ndarray, T_ref: np.ndarray) -> float:
    """|t - t_ref| / |t_ref|."""
    return float(np.linalg.norm(T[:3, 3] - T_ref[:3, 3]) / np.linalg.norm(T_ref[:3, 3]))


def sim_motions(sim: SimulatedPoses, pairs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    G = _core.mattodq(sim.T_base_gripper)
    C = _core.mattodq(sim.T_camera_target)
    return motions(G, C, pairs, sim.setup)


def dq(rotvec: ArrayLike, t: ArrayLike) -> np.ndarray:
    return np.asarray(_core.dqfromrt(quat.from_rotvec(rotvec), np.asarray(t, dtype=np.float64)))


def motions_for(X: np.ndarray, A: np.ndarray) -> np.ndarray:
    """B = X^-1 A X (unit dual quaternions), so that A X = X B exactly."""
    return np.asarray(_core.dqmul(_core.dqmul(_core.dqconj(X), A), X))


def assert_solution(x: np.ndarray, X_true: np.ndarray, tol: float = 1e-9) -> None:
    """x (8,) is a unit dual quaternion with w >= 0 within tol of the 4 x 4 X_true."""
    assert x.shape == (8,)
    assert x.dtype == np.float64
    assert np.all(np.isfinite(x))
    assert x[0] >= 0
    assert float(_core.dqunitdefect(x)) < 1e-12
    T = as_matrix(x)
    assert rotation_error(T, X_true) < tol
    assert translation_error(T, X_true) < tol


def random_flips(rng: np.random.Generator, D: np.ndarray) -> np.ndarray:
    signs = rng.choice([-1.0, 1.0], size=len(D))
    return D * signs[:, None]


# -- exact data ------------------------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("setup", SETUPS)
@pytest.mark.parametrize("units", ["m", "mm"])
@pytest.mark.parametrize(("seed", "strategy"), [(0, "spread"), (1, "consecutive"), (2, "all")])
def test_exact_data_gives_X(method: str, setup: str, units: str, seed: int, strategy: str) -> None:
    sim = simulate(setup, 12, units=units, seed=seed)
    A, B = sim_motions(sim, select_pairs(12, strategy))
    assert_solution(SOLVERS[method](A, B), sim.X)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("setup", SETUPS)
def test_exact_data_with_random_sign_flips(method: str, setup: str) -> None:
    sim = simulate(setup, 10, units="mm", seed=7)
    A, B = sim_motions(sim, select_pairs(10, "all"))
    rng = np.random.default_rng(11)
    x = SOLVERS[method](random_flips(rng, A), random_flips(rng, B))
    assert_solution(x, sim.X)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("setup", SETUPS)
def test_noisy_data_is_blind_to_sign_flips(method: str, setup: str) -> None:
    sim = simulate(setup, 10, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=3)
    A, B = sim_motions(sim, select_pairs(10, "all"))
    x = SOLVERS[method](A, B)
    rng = np.random.default_rng(5)
    for _ in range(3):
        x_flipped = SOLVERS[method](random_flips(rng, A), random_flips(rng, B))
        assert_allclose(x_flipped, x, rtol=0, atol=1e-12)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("setup", SETUPS)
def test_noisy_answer_in_mm_is_the_answer_in_m_times_1000(method: str, setup: str) -> None:
    sim_m = simulate(setup, 10, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, units="m", seed=4)
    sim_mm = simulate(setup, 10, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, units="mm", seed=4)
    T_m = as_matrix(SOLVERS[method](*sim_motions(sim_m, select_pairs(10, "all"))))
    T_mm = as_matrix(SOLVERS[method](*sim_motions(sim_mm, select_pairs(10, "all"))))
    T_m[:3, 3] *= 1000.0
    assert rotation_error(T_mm, T_m) < 1e-9
    assert translation_error(T_mm, T_m) < 1e-9


def test_joint_andreff_in_the_inputs_unit_depends_on_the_unit() -> None:
    # Why the joint solve is conditioned by default: with length_scale=1.0 (OpenCV's
    # weighting) the least squares weighs the translation rows by the unit.
    sim_m = simulate("eye-in-hand", 10, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, units="m", seed=4)
    sim_mm = simulate("eye-in-hand", 10, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, units="mm", seed=4)
    T_m = as_matrix(solve_andreff(*sim_motions(sim_m, select_pairs(10, "all")), joint=True, length_scale=1.0))
    T_mm = as_matrix(solve_andreff(*sim_motions(sim_mm, select_pairs(10, "all")), joint=True, length_scale=1.0))
    assert rotation_error(T_mm, T_m) > 1e-4


@pytest.mark.parametrize("method", METHODS)
def test_two_motions_suffice(method: str) -> None:
    # Park-Martin's M = Σ β αᵀ has rank 2 here: the paper's (MᵀM)^(-1/2) Mᵀ would divide by zero.
    sim = simulate("eye-in-hand", 3, units="mm", seed=8)
    A, B = sim_motions(sim, select_pairs(3, "consecutive"))
    assert len(A) == 2
    assert_solution(SOLVERS[method](A, B), sim.X)


# -- the steps' building blocks ------------------------------------------------------------


def test_multiplication_matrices_are_quaternion_products() -> None:
    rng = np.random.default_rng(0)
    p, q = rng.normal(size=(2, 50, 4))
    assert_allclose(np.einsum("kij,kj->ki", left_matrix(p), q), _core.qmul(p, q), rtol=0, atol=1e-14)
    assert_allclose(np.einsum("kij,kj->ki", right_matrix(p), q), _core.qmul(q, p), rtol=0, atol=1e-14)


def test_rotation_vectors_match_scipy() -> None:
    rng = np.random.default_rng(1)
    rotvec = rng.normal(size=(200, 3))
    rotvec *= (rng.uniform(0, np.pi, 200) / np.linalg.norm(rotvec, axis=1))[:, None]
    rotvec[:5] *= np.array([0.0, 1e-12, 1e-8, 1e-4, 1.0])[:, None]
    q = np.asarray(quat.from_rotvec(rotvec), dtype=np.float64)
    assert_allclose(rotation_vectors(q), Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_rotvec(), rtol=1e-13, atol=1e-15)
    # w < 0: the same rotation, the angle continued past π (2π - θ about the opposite axis, i.e. the same vector
    # up to a multiple of 2π along the axis).
    theta = np.linalg.norm(rotvec[5:], axis=1)
    flipped = rotation_vectors(-q[5:])
    assert_allclose(flipped, -rotvec[5:] * ((2 * np.pi - theta) / theta)[:, None], rtol=1e-12, atol=1e-13)


def test_tsai_rotation_formula_of_the_paper() -> None:
    # R_X = (1 - |P|²/2) I + (P Pᵀ + sqrt(4 - |P|²) Skew(P)) / 2 equals qtomat((sqrt(4 - |P|²)/2, P/2)).
    sim = simulate("eye-to-hand", 6, seed=2)
    x = solve_tsai(*sim_motions(sim, select_pairs(6, "all")))
    P = 2 * x[1:4]
    S = np.array([[0, -P[2], P[1]], [P[2], 0, -P[0]], [-P[1], P[0], 0]])
    R_paper = (1 - P @ P / 2) * np.eye(3) + (np.outer(P, P) + np.sqrt(4 - P @ P) * S) / 2
    assert_allclose(R_paper, sim.X[:3, :3], rtol=0, atol=1e-12)


def test_andreff_system_holds_for_the_true_X() -> None:
    sim = simulate("eye-in-hand", 6, seed=3)
    A, B = sim_motions(sim, select_pairs(6, "all"))
    TA, TB = as_matrix(A), as_matrix(B)
    C, d = stack_motion_equations(TA[:, :3, :3], TA[:, :3, 3], TB[:, :3, :3], TB[:, :3, 3])
    x = np.concatenate([sim.X[:3, :3].reshape(9), sim.X[:3, 3]])
    assert C.shape == (12 * len(A), 12)
    assert_allclose(C @ x, d, rtol=0, atol=1e-14)


def test_project_rotation_fixes_scale_sign_and_noise() -> None:
    R = Rotation.from_rotvec([0.3, -1.0, 2.0]).as_matrix()
    assert_allclose(project_rotation(-0.37 * R), R, rtol=0, atol=1e-15)
    noisy = R + 1e-6 * np.random.default_rng(0).normal(size=(3, 3))
    P = project_rotation(noisy)
    assert_allclose(P @ P.T, np.eye(3), rtol=0, atol=1e-15)
    assert np.linalg.det(P) > 0
    assert_allclose(P, R, rtol=0, atol=1e-5)


# -- against OpenCV ----------------------------------------------------------------------------


def opencv_X(cv2: Any, sim: SimulatedPoses, flag: int) -> np.ndarray:
    """OpenCV's calibrateHandEye on the scene's absolute poses (eye-to-hand: inverted gripper poses)."""
    T_g = sim.T_base_gripper if sim.setup == "eye-in-hand" else inv(sim.T_base_gripper)
    T_c = sim.T_camera_target
    R, t = cv2.calibrateHandEye(
        [np.ascontiguousarray(T[:3, :3]) for T in T_g],
        [np.ascontiguousarray(T[:3, 3]) for T in T_g],
        [np.ascontiguousarray(T[:3, :3]) for T in T_c],
        [np.ascontiguousarray(T[:3, 3]) for T in T_c],
        method=flag,
    )
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = np.ravel(t)
    return X


def opencv_motions(sim: SimulatedPoses) -> tuple[np.ndarray, np.ndarray]:
    """The motions OpenCV builds, in its order and direction (see the module docstring)."""
    pairs = select_pairs(sim.n_poses, "all")
    if sim.setup == "eye-in-hand":
        pairs = pairs[:, ::-1]
    return sim_motions(sim, pairs)


def opencv_tsai_motions(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    # OpenCV's Tsai (since 4.10, PR #24897) discards the motions whose modified Rodrigues
    # vectors 2 sin(θ/2) n have a length outside [0.3, 1.7] on either side (rotations of less
    # than about 17 or more than about 116 degrees); the paper (and solve_tsai) keeps every
    # motion, so feed solve_tsai the motions OpenCV keeps.
    nA = 2 * np.linalg.norm(A[:, 1:4], axis=1)
    nB = 2 * np.linalg.norm(B[:, 1:4], axis=1)
    keep = (nA >= 0.3) & (nB >= 0.3) & (nA <= 1.7) & (nB <= 1.7)
    return A[keep], B[keep]


def _cv2() -> Any:
    cv2 = pytest.importorskip("cv2")
    version = tuple(int(v) for v in cv2.__version__.split(".")[:2])
    if version < (4, 10):
        pytest.skip("OpenCV before 4.10 lacks the Tsai motion filter and the Horaud sign fix of PR #24897")
    return cv2


_OPENCV_SAME_FORMULATION: dict[str, tuple[str, Solver]] = {
    "tsai": ("CALIB_HAND_EYE_TSAI", solve_tsai),
    "park": ("CALIB_HAND_EYE_PARK", solve_park),
    "horaud": ("CALIB_HAND_EYE_HORAUD", solve_horaud),
    # The joint linear system in the inputs' own unit is exactly OpenCV's Andreff.
    "andreff-joint-unscaled": ("CALIB_HAND_EYE_ANDREFF", partial(solve_andreff, joint=True, length_scale=1.0)),
}


@pytest.mark.parametrize("name", list(_OPENCV_SAME_FORMULATION))
@pytest.mark.parametrize("setup", SETUPS)
@pytest.mark.parametrize("units", ["m", "mm"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_same_formulation_as_opencv_agrees_on_noisy_data(name: str, setup: str, units: str, seed: int) -> None:
    # Identical deterministic least squares on identical motions: agreement to rounding
    # (observed <= 1.2e-13; asserted 1e-9 rad and 1e-9 relative).
    cv2 = _cv2()
    flag_name, solver = _OPENCV_SAME_FORMULATION[name]
    sim = simulate(setup, 10, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, units=units, seed=seed)
    A, B = opencv_motions(sim)
    if name == "tsai":
        A, B = opencv_tsai_motions(A, B)
    X_cv = opencv_X(cv2, sim, getattr(cv2, flag_name))
    X = as_matrix(solver(A, B))
    assert rotation_error(X, X_cv) < 1e-9
    assert translation_error(X, X_cv) < 1e-9
    # ... and the noise is real: both are away from the truth.
    assert rotation_error(X, sim.X) > 1e-5


def test_opencv_motions_are_all_pairs_in_its_direction() -> None:
    # The experiment behind opencv_motions: with consecutive pairs, or all pairs in
    # dualquat's (i, j) eye-in-hand direction, Park-Martin no longer reproduces OpenCV.
    cv2 = _cv2()
    sim = simulate("eye-in-hand", 10, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=0)
    X_cv = opencv_X(cv2, sim, cv2.CALIB_HAND_EYE_PARK)
    X_same = as_matrix(solve_park(*opencv_motions(sim)))
    X_consecutive = as_matrix(solve_park(*sim_motions(sim, select_pairs(10, "consecutive"))))
    X_forward = as_matrix(solve_park(*sim_motions(sim, select_pairs(10, "all"))))
    assert translation_error(X_same, X_cv) < 1e-9
    assert rotation_error(X_consecutive, X_cv) > 1e-4
    # Reversing every motion leaves M = Σ β αᵀ (so the rotation) unchanged but not the translation least squares.
    assert rotation_error(X_forward, X_cv) < 1e-9
    assert translation_error(X_forward, X_cv) > 1e-4


@pytest.mark.parametrize("setup", SETUPS)
def test_default_andreff_against_opencv_andreff(setup: str) -> None:
    # The default solve_andreff solves the same Kronecker system in sequence (rotation from
    # the null space of the rotation rows, then the translation rows), OpenCV jointly in the
    # inputs' unit: a documented difference, so agreement is to the noise level.  Over 20
    # seeded trials in metres (OpenCV's best unit here): every rotation within 2.5 camera
    # rotation sigmas of OpenCV's (observed max 1.9e-3 / 2.5e-3 rad), the mean rotation error
    # within 5 % of OpenCV's (observed ratio 1.01 / 0.90) and the mean translation error
    # below it (observed ratio 0.65 / 0.55).
    cv2 = _cv2()
    ours, theirs, apart = [], [], []
    for seed in range(100, 120):
        sim = simulate(setup, 10, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=seed)
        X_cv = opencv_X(cv2, sim, cv2.CALIB_HAND_EYE_ANDREFF)
        X = as_matrix(solve_andreff(*opencv_motions(sim)))
        ours.append((rotation_error(X, sim.X), translation_error(X, sim.X)))
        theirs.append((rotation_error(X_cv, sim.X), translation_error(X_cv, sim.X)))
        apart.append(rotation_error(X, X_cv))
    ours_mean, theirs_mean = np.mean(ours, axis=0), np.mean(theirs, axis=0)
    assert max(apart) < 2.5 * CAMERA_NOISE[0]
    assert ours_mean[0] < 1.05 * theirs_mean[0]
    assert ours_mean[1] < theirs_mean[1]


@pytest.mark.parametrize("setup", SETUPS)
def test_opencv_andreff_in_mm_is_worse_than_in_m_and_ours_is_not(setup: str) -> None:
    # OpenCV's joint Andreff weighs the translation rows by the length unit; ours does not.
    cv2 = _cv2()
    cv_m: list[float] = []
    cv_mm: list[float] = []
    ours_m: list[float] = []
    ours_mm: list[float] = []
    for seed in range(100, 110):
        for units, cv_list, our_list in (("m", cv_m, ours_m), ("mm", cv_mm, ours_mm)):
            sim = simulate(setup, 10, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, units=units, seed=seed)
            cv_list.append(rotation_error(opencv_X(cv2, sim, cv2.CALIB_HAND_EYE_ANDREFF), sim.X))
            our_list.append(rotation_error(as_matrix(solve_andreff(*opencv_motions(sim))), sim.X))
    assert np.mean(cv_mm) > 2 * np.mean(cv_m)
    assert_allclose(ours_mm, ours_m, rtol=1e-6)


# -- degenerate and edge-case motions ----------------------------------------------------------


def parallel_axis_motions(X: np.ndarray, noise: float = 0.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Screw motions of A about lines parallel to one axis (random angles, offsets, pitches); B = X^-1 A X."""
    rng = np.random.default_rng(seed)
    axis = np.array([0.3, -0.4, 0.866])
    axis /= np.linalg.norm(axis)
    angles = rng.uniform(0.3, 2.5, 8)
    A = dq(angles[:, None] * axis, rng.normal(scale=0.2, size=(8, 3)))
    B = motions_for(X, A)
    if noise:  # measurement noise on both sides, so that neither A nor B is exactly degenerate
        A = np.asarray(_core.dqmul(A, dq(noise * rng.normal(size=(8, 3)), noise * rng.normal(size=(8, 3)))))
        B = np.asarray(_core.dqmul(B, dq(noise * rng.normal(size=(8, 3)), noise * rng.normal(size=(8, 3)))))
    return A, B


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("units", ["m", "mm"])
def test_rotations_about_one_axis_raise(method: str, units: str) -> None:
    X = simulate("eye-in-hand", 3, units=units, seed=0).X
    A, B = parallel_axis_motions(_core.mattodq(X))
    A[:, 4:] *= SCALE[units]
    B = motions_for(_core.mattodq(X), A)
    with pytest.raises(DegenerateMotionError, match=r"rank|null space|minimizing direction") as info:
        SOLVERS[method](A, B)
    assert "parallel" in str(info.value)
    assert "singular values relative to the largest" in str(info.value)


@pytest.mark.parametrize("method", METHODS)
def test_no_rotation_raises(method: str) -> None:
    X = _core.mattodq(simulate("eye-to-hand", 3, seed=1).X)
    A = dq(np.zeros((5, 3)), np.random.default_rng(0).normal(size=(5, 3)))
    with pytest.raises(DegenerateMotionError, match="nothing rotates"):
        SOLVERS[method](A, motions_for(X, A))


@pytest.mark.parametrize("method", METHODS)
def test_noisy_rotations_about_one_axis_give_a_finite_answer(method: str) -> None:
    # Documented: nearly degenerate noisy data give a finite (poorly determined) X, never NaN;
    # the screening of calibrate() is what flags them.
    X = _core.mattodq(simulate("eye-in-hand", 3, seed=0).X)
    A, B = parallel_axis_motions(X, noise=1e-3, seed=2)
    x = SOLVERS[method](A, B)
    assert np.all(np.isfinite(x))
    assert abs(float(_core.dqunitdefect(x))) < 1e-12


def x_rotating_by_pi() -> np.ndarray:
    return dq(np.pi * np.array([0.0, 0.6, 0.8]), [0.05, -0.02, 0.1])


def general_motions(n: int, seed: int = 0, angle: float | None = None) -> np.ndarray:
    rng = np.random.default_rng(seed)
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = rng.uniform(0.3, 2.5, n) if angle is None else np.full(n, angle)
    return dq(axes * angles[:, None], rng.normal(scale=0.2, size=(n, 3)))


def test_tsai_raises_for_X_rotating_by_pi() -> None:
    # Documented singularity of the modified Rodrigues parametrization: P'_X = tan(φ/2) u.
    X = x_rotating_by_pi()
    A = general_motions(6)
    with pytest.raises(DegenerateMotionError, match="180 degrees"):
        solve_tsai(A, motions_for(X, A))


@pytest.mark.parametrize("method", ["park", "horaud", "andreff", "andreff-joint"])
def test_other_methods_handle_X_rotating_by_pi(method: str) -> None:
    X = x_rotating_by_pi()
    A = general_motions(6)
    assert_solution(SOLVERS[method](A, motions_for(X, A)), as_matrix(X))


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("angle", [np.pi, np.pi - 1e-9, np.pi - 1e-4])
def test_motions_rotating_by_about_pi(method: str, angle: float) -> None:
    # The logarithm (Park) and the quaternions (Tsai, Horaud) must not pick opposite sides of
    # the cut at π for A and B; random sign flips on top.
    X = _core.mattodq(simulate("eye-to-hand", 3, seed=5).X)
    A = general_motions(6, seed=1, angle=angle)
    rng = np.random.default_rng(3)
    x = SOLVERS[method](random_flips(rng, A), random_flips(rng, motions_for(X, A)))
    assert_solution(x, as_matrix(X))


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("n_general", [2, 5])
def test_exact_half_turn_with_the_inconsistent_sign(method: str, n_general: int) -> None:
    # An exact half turn has w_A = w_B = 0: the scalar parts cannot tell which sign of B is
    # consistent with A, and B comes with the wrong one; the quaternion methods must still find X.
    X = dq([0.3, -0.5, 0.4], [0.05, -0.02, 0.1])
    half_turn = np.asarray(_core.dqfromrt(np.array([0.0, 1.0, 0.0, 0.0]), np.array([0.0, 0.2, 0.3])))
    A = np.vstack([general_motions(n_general, seed=n_general), half_turn])
    B = motions_for(X, A)
    assert A[-1, 0] == 0.0 and B[-1, 0] == 0.0
    B[-1] *= -1
    assert_solution(SOLVERS[method](A, B), as_matrix(X))


def test_a_near_half_turn_station_does_not_spoil_noisy_data() -> None:
    # One station 179.9 degrees from another: its motion's scalar parts are ~1e-3, the size of
    # the noise, so they decide B's sign by chance; the second sign pass of consistent_signs
    # decides it by the rotation estimate.  More stations must not hurt on average (without the
    # pass, Tsai's mean rotation error over 40 seeds was 2.5x that of the nine other stations
    # alone; with it 0.8x, as for the other methods).
    sim = simulate("eye-in-hand", 3, seed=0)
    X, Y = sim.X, sim.Y

    def rigid(R: np.ndarray, t: ArrayLike) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, t
        return T

    errors: dict[str, list[tuple[float, float]]] = {f"{m} {k}": [] for m in METHODS for k in ("with", "without")}
    for seed in range(20):
        rng = np.random.default_rng(seed)
        R0 = Rotation.random(random_state=seed).as_matrix()
        G = [
            rigid(R0, [0.4, 0, 0.4]),
            rigid(R0 @ Rotation.from_rotvec([np.radians(179.9), 0, 0]).as_matrix(), [0.45, 0.05, 0.35]),
        ]
        G += [
            rigid(Rotation.from_rotvec(rng.normal(size=3) * 0.6).as_matrix(), rng.uniform(-0.5, 0.5, 3))
            for _ in range(8)
        ]
        T_bg = np.stack(G)
        T_ct = inv(T_bg @ X) @ Y
        for T, (sr, st) in ((T_bg, ROBOT_NOISE), (T_ct, CAMERA_NOISE)):
            T[:, :3, :3] = T[:, :3, :3] @ Rotation.from_rotvec(rng.normal(size=(10, 3)) * sr).as_matrix()
            T[:, :3, 3] += rng.normal(size=(10, 3)) * st
        Gq, Cq = _core.mattodq(T_bg), _core.mattodq(T_ct)
        for method, solver in SOLVERS.items():
            for key, first in (("with", 0), ("without", 1)):
                A, B = motions(Gq[first:], Cq[first:], select_pairs(10 - first, "all"), "eye-in-hand")
                x = as_matrix(solver(A, B))
                errors[f"{method} {key}"].append((rotation_error(x, X), translation_error(x, X)))
    for method in METHODS:
        with_it = np.mean(errors[f"{method} with"], axis=0)
        without = np.mean(errors[f"{method} without"], axis=0)
        assert np.all(with_it <= 1.2 * without), (method, with_it, without)


def test_pure_rotations_need_the_sequence_for_andreff() -> None:
    # Every motion of A rotates about the origin of A's frame (t_A = 0): λ R_X fits the joint
    # system for every λ, the sequence (and every other method) determines X.
    X = _core.mattodq(simulate("eye-in-hand", 3, seed=6).X)
    rng = np.random.default_rng(4)
    A = dq(rng.normal(size=(6, 3)), np.zeros((6, 3)))
    B = motions_for(X, A)
    with pytest.raises(DegenerateMotionError, match=r"joint=False\) determines X"):
        solve_andreff(A, B, joint=True)
    for method in ("tsai", "park", "horaud", "andreff"):
        assert_solution(SOLVERS[method](A, B), as_matrix(X))


# -- input errors ------------------------------------------------------------------------------


@pytest.mark.parametrize("method", METHODS)
def test_input_errors(method: str) -> None:
    solver = SOLVERS[method]
    sim = simulate("eye-in-hand", 5, seed=0)
    A, B = sim_motions(sim, select_pairs(5, "all"))
    with pytest.raises(ShapeError, match=r"Expected `A` to have shape \(M, 8\), got \(10, 7\)\."):
        solver(A[:, :7], B)
    with pytest.raises(ShapeError, match=r"`A` has 10 motions but `B` has 9"):
        solver(A, B[:9])
    with pytest.raises(ShapeError, match="at least 2 motions"):
        solver(A[:1], B[:1])
    bad = B.copy()
    bad[3, 5] = np.nan
    with pytest.raises(NonFiniteError, match=r"`B` contains NaN or inf at index \(3,\)\."):
        solver(A, bad)


def test_inputs_are_not_mutated() -> None:
    sim = simulate("eye-to-hand", 6, seed=1)
    A, B = sim_motions(sim, select_pairs(6, "all"))
    A0, B0 = A.copy(), B.copy()
    for solver in SOLVERS.values():
        solver(A, B)
    np.testing.assert_array_equal(A, A0)
    np.testing.assert_array_equal(B, B0)


@pytest.mark.parametrize("value", [0.0, -1.0, np.inf, np.nan, "1 m", True])
def test_andreff_length_scale_must_be_a_positive_length(value: object) -> None:
    A, B = sim_motions(simulate("eye-in-hand", 4, seed=0), select_pairs(4, "all"))
    with pytest.raises(DualQuatError, match="positive finite number"):
        solve_andreff(A, B, joint=True, length_scale=value)  # type: ignore[arg-type]


def test_andreff_length_scale_only_with_joint() -> None:
    A, B = sim_motions(simulate("eye-in-hand", 4, seed=0), select_pairs(4, "all"))
    with pytest.raises(DualQuatError, match="joint=True"):
        solve_andreff(A, B, length_scale=1.0)
