"""Tests of the AX = YB (robot-world/hand-eye) closed forms: Shah (2013) and Li, Wang & Wu (2010).

Layers: exact data from :func:`dualquat.handeye.simulate` for both setups, in
metres and millimetres, with random signs of the input dual quaternions (to 1e-9,
relative for translations); the answer's form (unit, real w >= 0); the frames of
OpenCV's ``calibrateRobotWorldHandEye`` worked out on exact data; noisy data against
OpenCV's implementation of the same method; unit invariance on noisy data; degenerate
motions and argument errors.

How the setups become ``A_i X = Y B_i`` (the lead's wiring, :func:`axyb`):

- eye-in-hand, ``T_base_gripper_i X T_camera_target_i = Y``: ``A_i = T_base_gripper_i``,
  ``B_i = T_camera_target_i⁻¹``; X = T_gripper_camera, Y = T_base_target.
- eye-to-hand, ``X T_camera_target_i = T_base_gripper_i Y``: ``A_i = T_base_gripper_i``,
  ``B_i = T_camera_target_i``; the AX = YB "X" is T_gripper_target (the simulator's Y)
  and its "Y" is T_base_camera (the simulator's X).

OpenCV's frames (found on exact data, :func:`test_opencv_frames_on_exact_data`): OpenCV
solves ``A_i X = Z B_i`` with ``A_i`` = its first input pair (R_world2cam, t_world2cam,
i.e. T_cam_world), ``B_i`` = its second (R_base2gripper, i.e. T_gripper_base), and returns
``X`` as (R_base2world, t_base2world) and ``Z`` as (R_gripper2cam, t_gripper2cam).  So
passing our ``A_i`` and ``B_i`` in those two slots makes it solve exactly our equation,
and its two outputs are our X and Y (:func:`opencv_same_equation`).  The way a user
would call it for a camera (:func:`opencv_natural`) is the inverted equation:
eye-in-hand ``T_camera_target_i Y⁻¹ = X⁻¹ T_base_gripper_i⁻¹`` (world2cam =
T_camera_target, base2gripper = T_gripper_base; base2world = Y⁻¹, gripper2cam = X⁻¹);
eye-to-hand ``T_camera_target_i Y⁻¹ = X⁻¹ T_base_gripper_i`` (base2gripper =
T_base_gripper; base2world = T_target_gripper = Y⁻¹, gripper2cam = T_camera_base = X⁻¹).

Oracles: plain NumPy inverses, scipy's Rotation for rotation angles, OpenCV.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from dualquat import _core
from dualquat.errors import DegenerateMotionError, NonFiniteError, ShapeError
from dualquat.handeye.closed_form._steps import rms_translation
from dualquat.handeye.closed_form.li import solve_li
from dualquat.handeye.closed_form.shah import solve_shah
from dualquat.handeye.simulation import SimulatedPoses, simulate

Array = np.ndarray
SETUPS = ["eye-in-hand", "eye-to-hand"]
SCALE = {"m": 1.0, "mm": 1000.0}
SOLVERS: dict[str, Any] = {"shah": solve_shah, "li": solve_li}
# OpenCV's synthetic protocol (as in issue 5): camera (0.002 rad, 0.005 m), robot (0.001, 0.001).
CAMERA_NOISE = (0.002, 0.005)
ROBOT_NOISE = (0.001, 0.001)


# -- helpers ---------------------------------------------------------------------------------


def inv(T: Array) -> Array:
    """Rigid inverse [Rᵀ, -Rᵀ t; 0 1], plain NumPy."""
    out = np.zeros_like(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def axyb(sim: SimulatedPoses, measured: bool = True) -> tuple[Array, Array, Array, Array]:
    """``(A, B, X, Y)`` as 4 x 4 matrices with ``A_i X = Y B_i`` for the scene's setup (module docstring)."""
    G = sim.T_base_gripper if measured else sim.T_base_gripper_true
    C = sim.T_camera_target if measured else sim.T_camera_target_true
    if sim.setup == "eye-in-hand":
        return G, inv(C), sim.X, sim.Y
    return G, C, sim.Y, sim.X


def to_setup_frames(setup: str, x: Array, y: Array) -> tuple[Array, Array]:
    """The AX = YB answer (x, y) as the simulator's (X, Y) of `setup`."""
    return (x, y) if setup == "eye-in-hand" else (y, x)


def dq(T: Array) -> Array:
    return np.asarray(_core.mattodq(T))


def mat(q: Array) -> Array:
    return np.asarray(_core.dqtomat(q))


def flip_signs(q: Array, rng: np.random.Generator) -> Array:
    """q with a random sign per row (q and -q are the same transform)."""
    return q * rng.choice([-1.0, 1.0], size=(len(q), 1))


def rot_angle(T1: Array, T2: Array) -> float:
    """Angle (radians) of the rotation between two transforms (scipy)."""
    return float(Rotation.from_matrix(T1[:3, :3].T @ T2[:3, :3]).magnitude())


def trans_dist(T1: Array, T2: Array) -> float:
    return float(np.linalg.norm(T1[:3, 3] - T2[:3, 3]))


def solve(method: str, A: Array, B: Array, **kwargs: Any) -> tuple[Array, Array]:
    """Run a solver on 4 x 4 poses; return X, Y as 4 x 4 matrices."""
    x, y = SOLVERS[method](dq(A), dq(B), **kwargs)
    return mat(x), mat(y)


def _cv() -> Any:
    return pytest.importorskip("cv2")


def _cv_method(method: str) -> int:
    cv2 = _cv()
    return {"shah": cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH, "li": cv2.CALIB_ROBOT_WORLD_HAND_EYE_LI}[method]


def _transform(R: Array, t: Array, scale: float = 1.0) -> Array:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = np.ravel(t) * scale
    return T


def opencv(A1: Array, B2: Array, method: str, scale: float = 1.0) -> tuple[Array, Array]:
    """OpenCV's calibrateRobotWorldHandEye with A1 in the world2cam slot and B2 in the base2gripper slot.

    Translations are divided by `scale` on the way in and multiplied on the way out.
    Returns (base2world, gripper2cam) as 4 x 4 matrices.
    """
    cv2 = _cv()
    R1, t1, R2, t2 = cv2.calibrateRobotWorldHandEye(
        list(A1[:, :3, :3]),
        list(A1[:, :3, 3:] / scale),
        list(B2[:, :3, :3]),
        list(B2[:, :3, 3:] / scale),
        method=_cv_method(method),
    )
    return _transform(R1, t1, scale), _transform(R2, t2, scale)


def opencv_same_equation(A: Array, B: Array, method: str, scale: float = 1.0) -> tuple[Array, Array]:
    """OpenCV solving our ``A_i X = Y B_i`` itself: returns (X, Y)."""
    return opencv(A, B, method, scale)


def opencv_natural(sim: SimulatedPoses, method: str) -> tuple[Array, Array]:
    """OpenCV called as a user would for the scene's setup; returns the simulator's (X, Y)."""
    G, C = sim.T_base_gripper, sim.T_camera_target
    B2 = inv(G) if sim.setup == "eye-in-hand" else G
    base2world, gripper2cam = opencv(C, B2, method)
    return inv(gripper2cam), inv(base2world)


def single_axis_poses(n: int, rng: np.random.Generator, noise: float = 0.0) -> tuple[Array, Array]:
    """``A_i X = Y B_i`` with every A_i (hence every R_Ai R_Ajᵀ) rotating about the z axis.

    With ``noise > 0`` the rotations of A and of B get body-frame perturbations of that many
    radians (per axis) after B is formed, as measurement noise would.
    """
    sim = simulate("eye-in-hand", 3, seed=5)
    X, Y = sim.X, sim.Y
    rotvec = np.zeros((n, 3))
    rotvec[:, 2] = rng.uniform(-np.pi, np.pi, n)
    A = np.tile(np.eye(4), (n, 1, 1))
    A[:, :3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    A[:, :3, 3] = rng.uniform(-0.5, 0.5, (n, 3))
    B = inv(Y) @ A @ X
    if noise:
        for T in (A, B):
            T[:, :3, :3] = T[:, :3, :3] @ Rotation.from_rotvec(noise * rng.standard_normal((n, 3))).as_matrix()
    return A, B


# -- exact data ------------------------------------------------------------------------------


@pytest.mark.parametrize("units", ["m", "mm"])
@pytest.mark.parametrize("setup", SETUPS)
@pytest.mark.parametrize("method", ["shah", "li"])
def test_exact_data(method: str, setup: str, units: str) -> None:
    rng = np.random.default_rng(11)
    for seed in (1, 2, 3):
        for n in (3, 10):
            sim = simulate(setup, n, units=units, seed=seed)
            A, B, X, Y = axyb(sim)
            assert np.abs(A @ X - Y @ B).max() < 1e-12 * SCALE[units]  # the wiring holds
            x, y = SOLVERS[method](flip_signs(dq(A), rng), flip_signs(dq(B), rng))
            for q, T in ((x, X), (y, Y)):
                assert q.shape == (8,)
                assert q.dtype == np.float64
                assert q[0] >= 0
                assert abs(q[:4] @ q[:4] - 1) < 1e-12
                assert abs(q[:4] @ q[4:]) < 1e-12 * SCALE[units]
                M = mat(q)
                assert_allclose(M[:3, :3], T[:3, :3], rtol=0, atol=1e-9)
                assert trans_dist(M, T) <= 1e-9 * np.linalg.norm(T[:3, 3])


@pytest.mark.parametrize("method", ["shah", "li"])
def test_exact_data_many_poses_and_matrix_input(method: str) -> None:
    """200 poses; (N, 4, 4) matrices are accepted as well as (N, 8) dual quaternions."""
    sim = simulate("eye-to-hand", 200, seed=4)
    A, B, X, Y = axyb(sim)
    x, y = SOLVERS[method](A, B)
    x8, y8 = SOLVERS[method](dq(A), dq(B))
    assert_allclose(x, x8, rtol=0, atol=1e-12)
    assert_allclose(y, y8, rtol=0, atol=1e-12)
    assert_allclose(mat(x), X, rtol=0, atol=1e-9)
    assert_allclose(mat(y), Y, rtol=0, atol=1e-9)


@pytest.mark.parametrize("method", ["shah", "li"])
def test_inputs_not_mutated(method: str) -> None:
    sim = simulate("eye-in-hand", 8, camera_noise=CAMERA_NOISE, seed=2)
    A, B, _, _ = axyb(sim)
    Aq, Bq = dq(A), dq(B)
    Aq0, Bq0 = Aq.copy(), Bq.copy()
    SOLVERS[method](Aq, Bq)
    assert np.array_equal(Aq, Aq0)
    assert np.array_equal(Bq, Bq0)


def test_li_length_scale_changes_nothing_on_exact_data() -> None:
    sim = simulate("eye-in-hand", 10, units="mm", seed=8)
    A, B, X, Y = axyb(sim)
    for scale in (None, 1.0, 1e-3, 1e3):
        x, y = solve("li", A, B, length_scale=scale)
        assert_allclose(x[:3, :3], X[:3, :3], rtol=0, atol=1e-9)
        assert trans_dist(y, Y) <= 1e-9 * np.linalg.norm(Y[:3, 3])


# -- OpenCV: the frames, on exact data -------------------------------------------------------


@pytest.mark.parametrize("setup", SETUPS)
@pytest.mark.parametrize("method", ["shah", "li"])
def test_opencv_frames_on_exact_data(method: str, setup: str) -> None:
    """The two OpenCV mappings of the module docstring reproduce the truth on exact data."""
    sim = simulate(setup, 10, seed=3)
    A, B, X, Y = axyb(sim)
    cx, cy = opencv_same_equation(A, B, method)
    assert_allclose(cx, X, rtol=0, atol=1e-9)
    assert_allclose(cy, Y, rtol=0, atol=1e-9)
    nx, ny = opencv_natural(sim, method)
    assert_allclose(nx, sim.X, rtol=0, atol=1e-9)
    assert_allclose(ny, sim.Y, rtol=0, atol=1e-9)


# -- OpenCV: noisy data ----------------------------------------------------------------------

# Identical formulations agree to rounding: on this data the largest differences seen are
# ~5e-15 rad and ~1e-14 relative for Shah, ~2e-12 rad (Li's raw system in mm, whose
# condition number is ~1e6) for Li.  1e-9 leaves room for other LAPACKs.
TIGHT = 1e-9


def _assert_tight(ours: tuple[Array, Array], theirs: tuple[Array, Array], length: float) -> None:
    for T1, T2 in zip(ours, theirs, strict=True):
        assert rot_angle(T1, T2) <= TIGHT
        assert trans_dist(T1, T2) <= TIGHT * length


@pytest.mark.parametrize("units", ["m", "mm"])
@pytest.mark.parametrize("setup", SETUPS)
def test_shah_matches_opencv_on_noisy_data(setup: str, units: str) -> None:
    """Same formulation as OpenCV's Shah: K = Σ R_B ⊗ R_A, SVD, SO(3) projection, translations by least squares."""
    for seed in range(5):
        sim = simulate(setup, 10, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, units=units, seed=seed)
        A, B, _, _ = axyb(sim)
        _assert_tight(solve("shah", A, B), opencv_same_equation(A, B, "shah"), SCALE[units])


@pytest.mark.parametrize("units", ["m", "mm"])
@pytest.mark.parametrize("setup", SETUPS)
def test_li_matches_opencv_on_noisy_data(setup: str, units: str) -> None:
    """Li's raw system (``length_scale=1``) is OpenCV's Li; the default is OpenCV's Li on rescaled translations."""
    for seed in range(5):
        sim = simulate(setup, 10, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, units=units, seed=seed)
        A, B, _, _ = axyb(sim)
        _assert_tight(solve("li", A, B, length_scale=1.0), opencv_same_equation(A, B, "li"), SCALE[units])
        scale = rms_translation(A[:, :3, 3], B[:, :3, 3])
        _assert_tight(solve("li", A, B), opencv_same_equation(A, B, "li", scale=scale), SCALE[units])


@pytest.mark.parametrize("setup", SETUPS)
@pytest.mark.parametrize("method", ["shah", "li"])
def test_noisy_answer_independent_of_units(method: str, setup: str) -> None:
    """The same noisy scene in mm gives the metre answer times 1000 (Li thanks to its conditioning)."""
    for seed in range(3):
        kw: dict[str, Any] = {"robot_noise": ROBOT_NOISE, "camera_noise": CAMERA_NOISE, "seed": seed}
        A_m, B_m, _, _ = axyb(simulate(setup, 10, units="m", **kw))
        A_mm, B_mm, _, _ = axyb(simulate(setup, 10, units="mm", **kw))
        for T_m, T_mm in zip(solve(method, A_m, B_m), solve(method, A_mm, B_mm), strict=True):
            assert rot_angle(T_m, T_mm) <= 1e-9
            assert trans_dist(1000 * T_m, T_mm) <= 1e-9 * 1000


def test_li_raw_system_depends_on_units() -> None:
    """Why solve_li conditions: the paper's raw system (and OpenCV's Li) gives another answer in mm."""
    kw: dict[str, Any] = {"robot_noise": ROBOT_NOISE, "camera_noise": CAMERA_NOISE, "seed": 0}
    A_m, B_m, X, _ = axyb(simulate("eye-in-hand", 10, units="m", **kw))
    A_mm, B_mm, _, _ = axyb(simulate("eye-in-hand", 10, units="mm", **kw))
    x_m, _ = solve("li", A_m, B_m, length_scale=1.0)
    x_mm, _ = solve("li", A_mm, B_mm, length_scale=1.0)
    assert rot_angle(x_m, x_mm) > np.radians(0.1)  # far above rounding: the weighting changed
    # In mm the translation rows outweigh the rotation rows 1000-fold and the rotation suffers.
    assert rot_angle(x_mm, X) > 3 * rot_angle(x_m, X)


# Noise-level comparisons: 10 scenes of 10 poses under OpenCV's protocol noise.
N_TRIALS = 10


def _errors(T: Array, T_true: Array) -> tuple[float, float]:
    return rot_angle(T, T_true), trans_dist(T, T_true)


@pytest.mark.parametrize("setup", SETUPS)
def test_shah_against_opencv_called_for_a_camera(setup: str) -> None:
    """OpenCV called the usual way solves the inverted equation (module docstring).

    Shah's rotation objective ``Σ <R_Y R_B, R_A R_X>`` is the same for the inverted
    equation and the SO(3) projection commutes with transposition, so the rotations
    agree to rounding.  The translation least squares then minimises residuals in
    another frame (the camera's instead of the base's), so the translations differ
    at the noise level: about 0.9 mm RMS eye-in-hand and 0.2 mm eye-to-hand here, with
    0.005 m translation noise on the camera; both are equally close to the truth.
    """
    diffs, ours, theirs = [], [], []
    for seed in range(N_TRIALS):
        sim = simulate(setup, 10, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=seed)
        A, B, _, _ = axyb(sim)
        x, y = to_setup_frames(setup, *solve("shah", A, B))
        nx, ny = opencv_natural(sim, "shah")
        assert rot_angle(x, nx) <= TIGHT
        assert rot_angle(y, ny) <= TIGHT
        diffs.append([trans_dist(x, nx), trans_dist(y, ny)])
        ours.append([trans_dist(x, sim.X), trans_dist(y, sim.Y)])
        theirs.append([trans_dist(nx, sim.X), trans_dist(ny, sim.Y)])
    rms = lambda v: np.sqrt(np.mean(np.square(v), axis=0))  # noqa: E731
    assert np.all(rms(diffs) < 0.003)  # below the 0.005 m camera noise
    assert np.all(rms(diffs) > 1e-6)  # and really a different least-squares problem
    assert np.all(rms(ours) < 1.3 * rms(theirs))
    assert np.all(rms(theirs) < 1.3 * rms(ours))


@pytest.mark.parametrize("setup", SETUPS)
def test_li_against_opencv_called_for_a_camera(setup: str) -> None:
    """OpenCV's Li called the usual way: another equation (inverted) and no conditioning.

    Both the unknowns (inverses of ours) and the weighting of the rotation rows against
    the translation rows differ (solve_li divides translations by their RMS, 0.47 m
    eye-in-hand and 1.16 m eye-to-hand here; OpenCV by nothing, i.e. by 1 m), so the
    answers agree only to the noise level.  Over 100 such scenes (RMS errors): eye-in-hand
    ours 0.199 / 0.212 degrees for X / Y against OpenCV's 0.153 / 0.150 (the heavier
    translation rows cost rotation accuracy here), but 5.8 mm for Y's translation against
    OpenCV's 9.6 mm (its unknown is Y⁻¹, whose translation carries the rotation error
    times the 0.5 m lever arm); eye-to-hand both 0.147 / 0.152 degrees, X translation
    11.9 mm against OpenCV's 8.5 mm.  So neither dominates; ours is never more than 1.6
    times worse on any component.
    """
    diffs, ours, theirs = [], [], []
    for seed in range(N_TRIALS):
        sim = simulate(setup, 10, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=seed)
        A, B, _, _ = axyb(sim)
        x, y = to_setup_frames(setup, *solve("li", A, B))
        nx, ny = opencv_natural(sim, "li")
        diffs.append([rot_angle(x, nx), trans_dist(x, nx), rot_angle(y, ny), trans_dist(y, ny)])
        ours.append([*_errors(x, sim.X), *_errors(y, sim.Y)])
        theirs.append([*_errors(nx, sim.X), *_errors(ny, sim.Y)])
    rms = lambda v: np.sqrt(np.mean(np.square(v), axis=0))  # noqa: E731
    # Agreement at the noise level: 0.5 degrees and 3 cm (rotation noise ~0.1-0.2 degrees per pose).
    assert np.all(rms(diffs)[[0, 2]] < np.radians(0.5))
    assert np.all(rms(diffs)[[1, 3]] < 0.03)
    assert np.all(rms(diffs) > 1e-6)  # really different
    assert np.all(rms(ours) < 1.6 * rms(theirs))


# -- degenerate motions and argument errors --------------------------------------------------


@pytest.mark.parametrize("n", [3, 10, 1000])
@pytest.mark.parametrize("method", ["shah", "li"])
def test_single_axis_raises(method: str, n: int) -> None:
    A, B = single_axis_poses(n, np.random.default_rng(n))
    with pytest.raises(DegenerateMotionError, match="rotate about at least two different axes"):
        SOLVERS[method](dq(A), dq(B))


@pytest.mark.parametrize("method", ["shah", "li"])
def test_noisy_single_axis_is_finite_or_raises(method: str) -> None:
    """With noise the system is no longer exactly rank-deficient: finite, unit answers, never NaN."""
    for seed in range(5):
        A, B = single_axis_poses(10, np.random.default_rng(seed), noise=1e-3)
        try:
            x, y = SOLVERS[method](dq(A), dq(B))
        except DegenerateMotionError:
            continue
        for q in (x, y):
            assert np.all(np.isfinite(q))
            assert abs(q[:4] @ q[:4] - 1) < 1e-12
            assert q[0] >= 0


def test_pure_rotations_shah_solves_li_raises() -> None:
    """No translation anywhere: Shah's rotations and (zero) translations are determined; Li's
    translation rows cannot fix the scale of its rotation unknowns."""
    sim = simulate("eye-in-hand", 10, seed=6)
    A, B, X, Y = axyb(sim, measured=False)
    A, B, X, Y = (T.copy() for T in (A, B, X, Y))
    X[:3, 3] = Y[:3, 3] = 0.0
    A[:, :3, 3] = 0.0
    B = inv(Y) @ A @ X
    x, y = solve("shah", A, B)
    assert_allclose(x, X, rtol=0, atol=1e-9)
    assert_allclose(y, Y, rtol=0, atol=1e-9)
    with pytest.raises(DegenerateMotionError, match="rank-deficient"):
        solve("li", A, B)


@pytest.mark.parametrize("method", ["shah", "li"])
def test_argument_errors(method: str) -> None:
    sim = simulate("eye-in-hand", 5, seed=1)
    A, B, _, _ = axyb(sim)
    Aq, Bq = dq(A), dq(B)
    solver = SOLVERS[method]
    with pytest.raises(ShapeError, match="at least 3 poses"):
        solver(Aq[:2], Bq[:2])
    with pytest.raises(ShapeError, match="`A` has 5 poses but `B` has 4"):
        solver(Aq, Bq[:4])
    with pytest.raises(ShapeError, match="Expected `B` to have shape"):
        solver(Aq, Bq[:, :7])
    bad = Aq.copy()
    bad[2, 5] = np.nan
    with pytest.raises(NonFiniteError, match="`A` contains NaN or inf at index"):
        solver(bad, Bq)


def test_li_length_scale_errors() -> None:
    sim = simulate("eye-in-hand", 5, seed=1)
    A, B, _, _ = axyb(sim)
    for bad in (0.0, -1.0, np.nan, np.inf):
        with pytest.raises(ValueError, match="positive finite number"):
            solve_li(dq(A), dq(B), length_scale=bad)
