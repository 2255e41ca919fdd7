"""Tests of dualquat.handeye.planning: the pose planner.

Layers: the predicted information is the calibration's (its sum is
``fisher_information``, its inverse is ``calibrate``'s covariance); the rank-6 drops
equal brute-force differences of the criteria; greedy, exchange and the rule against
brute force on small pools (exchange reaches the enumerated optimum); visibility on
hand-built poses (one pixel in, one pixel out); the candidate generators keep their
ranges; ``plan_poses`` (prior, noise from the recorded poses, tolerance and `needed`,
visibility, errors); the targets of issue 17 on simulated scenes (plans against random
poses and the rule, honest sigmas, rough guesses); ``simulate(..., stations=...)``.

Scenes are :func:`dualquat.handeye.simulate` with noise-free stations as candidates;
noise levels are the simulator's command-line defaults (robot 1 mrad / 1 mm, camera
2 mrad / 5 mm).  Everything is seeded.  Timings are in benchmarks/handeye_planning.py.
"""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from dualquat.errors import DegenerateMotionError, DualQuatError, NotRotationError, ShapeError
from dualquat.handeye import PosePlan, calibrate, plan_poses, simulate
from dualquat.handeye.model import NoiseLevels, fisher_information, pose_residuals
from dualquat.handeye.planning import Visibility, around_target, in_camera_view, read_candidates
from dualquat.handeye.planning.information import (
    candidate_factors,
    predicted_camera_poses,
    recorded_information,
    x_covariance,
    x_sigma,
)
from dualquat.handeye.planning.plan import regularised
from dualquat.handeye.planning.select import Criterion, additions, exchange, greedy, max_min_rotation, order
from dualquat.handeye.result import Sigma

SETUPS = ["eye-in-hand", "eye-to-hand"]
ROBOT = (0.001, 0.001)
CAMERA = (0.002, 0.005)
NOISE = NoiseLevels.from_sides(ROBOT, CAMERA)
K = np.array([[800.0, 0.0, 640.0], [0.0, 800.0, 480.0], [0.0, 0.0, 1.0]])


def rot(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix about a unit axis (Rodrigues), plain NumPy."""
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    Kx = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * Kx + (1 - math.cos(angle)) * Kx @ Kx


def transform(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def angle_deg(R: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip((np.trace(R, axis1=-2, axis2=-1) - 1) / 2, -1, 1)))


def x_error(truth: np.ndarray, X: np.ndarray) -> tuple[float, float]:
    return float(angle_deg(truth[:3, :3].T @ X[:3, :3])), float(np.linalg.norm(truth[:3, 3] - X[:3, 3]))


def info(A: np.ndarray, design: list[int] | np.ndarray, prior: np.ndarray | None = None) -> np.ndarray:
    Ad = A[np.asarray(design, dtype=np.intp)]
    F = np.einsum("nia,nib->ab", Ad, Ad)
    return F if prior is None else F + prior


def true_sigma(A: np.ndarray, design: list[int] | np.ndarray) -> np.ndarray:
    s = x_sigma(x_covariance(info(A, design)))
    return np.array([s.rotation_deg, s.translation])


def scene(setup: str, n: int = 300, seed: int = 3):
    sim = simulate(setup, n, seed=seed)
    return sim, candidate_factors(sim.T_base_gripper_true, sim.X, sim.Y, setup, NOISE)


# -- the information is the calibration's -------------------------------------------------


@pytest.mark.parametrize("setup", SETUPS)
def test_predicted_camera_poses_close_the_chain(setup: str) -> None:
    sim = simulate(setup, 30, seed=5)
    C = predicted_camera_poses(sim.T_base_gripper_true, sim.X, sim.Y, setup)
    assert_allclose(C, sim.T_camera_target_true, atol=1e-12)
    r, _, _ = pose_residuals(sim.X, sim.Y, sim.T_base_gripper_true, C, setup, jacobians=False)
    assert np.abs(r).max() < 1e-12


@pytest.mark.parametrize("setup", SETUPS)
def test_factors_sum_to_the_fisher_information(setup: str) -> None:
    sim = simulate(setup, 25, seed=6)
    A = candidate_factors(sim.T_base_gripper_true, sim.X, sim.Y, setup, NOISE)
    assert A.shape == (25, 6, 12)
    F = fisher_information(sim.X, sim.Y, sim.T_base_gripper_true, sim.T_camera_target_true, setup, NOISE)
    assert_allclose(np.einsum("nia,nib->ab", A, A), F, rtol=1e-12, atol=1e-9 * np.abs(F).max())


@pytest.mark.parametrize("setup", SETUPS)
def test_predicted_covariance_is_the_calibrations(setup: str) -> None:
    """x_covariance of the recorded information at calibrate's answer is calibrate's own covariance of X."""
    sim = simulate(setup, 20, robot_noise=ROBOT, camera_noise=CAMERA, seed=8)
    G, C = sim.T_base_gripper, sim.T_camera_target
    res = calibrate(G, C, setup, noise=NOISE)
    assert res.covariance is not None and res.X_sigma is not None and res.Y is not None
    cov = x_covariance(recorded_information(G[res.inliers], C[res.inliers], res.X, res.Y, setup, NOISE))
    assert_allclose(cov, res.covariance[:6, :6], rtol=1e-8, atol=1e-8 * np.abs(cov).max())
    s = x_sigma(cov)
    assert s.rotation_deg == pytest.approx(res.X_sigma.rotation_deg, rel=1e-8)
    assert s.translation == pytest.approx(res.X_sigma.translation, rel=1e-8)


def test_undetermined_x_has_infinite_sigma() -> None:
    _, A = scene("eye-in-hand", 20)
    for design in ([], [0], [0, 1]):
        cov = x_covariance(info(A, design) if design else np.zeros((12, 12)))
        assert np.all(np.isinf(cov))
        assert x_sigma(cov) == Sigma(math.inf, math.inf)
    assert np.all(np.isfinite(x_covariance(info(A, [0, 1, 2]))))


# -- criteria, rank-6 drops, greedy and exchange --------------------------------------------


def brute_value(kind: str, F: np.ndarray, weights: np.ndarray) -> float:
    P = np.linalg.inv(F)[:6, :6]
    return float(weights @ np.diag(P)) if kind == "A" else float(np.linalg.slogdet(P)[1])


@pytest.mark.parametrize("kind", ["A", "D"])
@pytest.mark.parametrize("setup", SETUPS)
def test_rank6_drops_equal_brute_force(kind: str, setup: str) -> None:
    _, A = scene(setup, 60)
    weights = np.array([3e4, 3e4, 3e4, 1.0, 2.0, 1.0]) * 1e2
    crit = Criterion(kind, weights)
    for design in ([0, 1, 2], list(range(10, 18))):
        F = info(A, design)
        assert crit.value(F) == pytest.approx(brute_value(kind, F, weights), rel=1e-10)
        brute = np.array(
            [brute_value(kind, F, weights) - brute_value(kind, F + A[i].T @ A[i], weights) for i in range(60)]
        )
        scale = np.abs(brute).max()
        assert_allclose(crit.drops(A, F), brute, rtol=1e-7, atol=1e-9 * scale)


def test_d_drops_stay_accurate_with_a_tiny_regularised_prior() -> None:
    """From a nearly empty design (the planner's ridge), the D drops match a 40-digit oracle (no cancellation)."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 40

    def logdet_px(F: np.ndarray) -> float:
        # log det P_X = log det F_YY - log det F (Schur complement), in 40 digits
        return float(
            mpmath.log(mpmath.det(mpmath.matrix(F[6:, 6:].tolist())))
            - mpmath.log(mpmath.det(mpmath.matrix(F.tolist())))
        )

    _, A = scene("eye-in-hand", 12)
    ridge = regularised(np.zeros((12, 12)), A)
    crit = Criterion("D", np.ones(6))
    for design in ([], [5], [5, 9]):
        F = info(A, design, ridge) if design else ridge
        oracle = np.array([logdet_px(F) - logdet_px(F + A[i].T @ A[i]) for i in range(12)])
        assert_allclose(crit.drops(A, F), oracle, rtol=1e-7, atol=1e-7)


@pytest.mark.parametrize("kind", ["A", "D"])
def test_greedy_is_brute_force_greedy(kind: str) -> None:
    _, A = scene("eye-to-hand", 50)
    prior = info(A, [45, 46])  # two recorded poses; start: three already chosen
    weights = np.repeat([1e5, 1e2], 3)
    crit = Criterion(kind, weights)
    allowed = np.ones(50, dtype=bool)
    allowed[10:20] = False
    got = greedy(A, 5, prior, crit, start=[0, 1, 2], allowed=allowed)
    assert got[:3] == [0, 1, 2] and len(set(got)) == 8
    F = info(A, [0, 1, 2], prior)
    for k in range(3, 8):
        values = np.array(
            [
                brute_value(kind, F + A[i].T @ A[i], weights) if allowed[i] and i not in got[:k] else np.inf
                for i in range(50)
            ]
        )
        # the pick is the brute-force best, up to rounding among near ties
        assert allowed[got[k]] and values[got[k]] <= values.min() + 1e-10 * abs(values.min())
        F = F + A[got[k]].T @ A[got[k]]


def test_additions_yield_every_allowed_candidate_once() -> None:
    _, A = scene("eye-in-hand", 12)
    crit = Criterion("A", np.ones(6))
    got = list(additions(A, info(A, [0, 1, 2]), crit, start=[0, 1, 2]))
    assert sorted(got) == list(range(3, 12))


@pytest.mark.parametrize("kind", ["A", "D"])
@pytest.mark.parametrize("setup", SETUPS)
def test_exchange_ends_where_no_single_swap_helps(kind: str, setup: str) -> None:
    _, A = scene(setup, 80, seed=11)
    ridge = regularised(np.zeros((12, 12)), A)
    weights = np.repeat([1.0 / 3e-6, 1.0 / 3e-5], 3)
    crit = Criterion(kind, weights)
    start = greedy(A, 6, ridge, crit)
    design = exchange(A, start, ridge, crit)
    assert len(set(design)) == 6
    best = crit.value(info(A, design, ridge))
    assert best <= crit.value(info(A, start, ridge))
    for pos in range(6):
        for i in set(range(80)) - set(design):
            trial = design.copy()
            trial[pos] = i
            assert crit.value(info(A, trial, ridge)) >= best - 1e-9 * abs(best)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_exchange_reaches_the_enumerated_optimum_of_a_small_pool(seed: int) -> None:
    """All 1,001 designs of 4 out of 14 candidates: exchange from greedy finds the best (measured, seeded)."""
    _, A = scene("eye-in-hand", 14, seed=seed)
    ridge = regularised(np.zeros((12, 12)), A)
    crit = Criterion("A", np.repeat([1.0 / 3e-6, 1.0 / 3e-5], 3))
    optimum = min(crit.value(info(A, list(c), ridge)) for c in combinations(range(14), 4))
    design = exchange(A, greedy(A, 4, ridge, crit), ridge, crit)
    assert crit.value(info(A, design, ridge)) == pytest.approx(optimum, rel=1e-9)


def test_order_puts_the_best_next_pose_first() -> None:
    _, A = scene("eye-to-hand", 40)
    prior = info(A, [30, 31, 32])
    crit = Criterion("A", np.repeat([1e5, 1e2], 3))
    design = [3, 17, 8, 25, 11]
    ordered = order(A, design, prior, crit)
    assert sorted(ordered) == sorted(design)
    first = min(design, key=lambda i: crit.value(prior + A[i].T @ A[i]))
    assert ordered[0] == first


def test_max_min_rotation_spreads_the_rotations() -> None:
    sim = simulate("eye-in-hand", 60, seed=2)
    G = sim.T_base_gripper_true
    chosen = max_min_rotation(G, 6, first=4)
    assert chosen[0] == 4 and len(set(chosen)) == 6
    R = G[:, :3, :3]
    for k in range(1, 6):
        nearest = [min(angle_deg(R[c].T @ R[i]) for c in chosen[:k]) for i in range(60)]
        for c in chosen[:k]:
            nearest[c] = -1.0
        assert chosen[k] == int(np.argmax(nearest))


# -- visibility -----------------------------------------------------------------------------

FLIP_X = rot([1, 0, 0], math.pi)  # target +z towards the camera, target y = -camera y


def board_view(**kw: object) -> Visibility:
    args: dict[str, object] = {
        "intrinsics": K,
        "image_size": (1280, 960),
        "board_size": (0.2, 0.1),
        "board_origin": (-0.1, -0.05),
    }
    args.update(kw)
    return Visibility(**args)  # type: ignore[arg-type]


def at(R: np.ndarray, t: list[float]) -> np.ndarray:
    return transform(R, np.array(t))[None]


def test_a_frontal_board_in_the_middle_is_visible() -> None:
    v = board_view()
    assert_allclose(v.board_centre, [0.0, 0.0, 0.0])
    assert v.visible(at(FLIP_X, [0.0, 0.0, 0.5])).tolist() == [True]


@pytest.mark.parametrize(("margin", "inside"), [(0.0, True), (1.0, False)])
def test_one_pixel_inside_or_outside_the_image(margin: float, inside: bool) -> None:
    v = board_view(margin_px=margin)
    # right edge at u = 640 + 800 (t_x + 0.1) / 0.5: 1279.5 px (in) and 1280.5 px (out)
    t_in, t_out = 0.5 * 639.5 / 800 - 0.1, 0.5 * 640.5 / 800 - 0.1
    assert v.visible(at(FLIP_X, [t_in, 0.0, 0.5])).tolist() == [inside]
    fails = v.failures(at(FLIP_X, [t_out, 0.0, 0.5]))
    assert fails["outside the image"].tolist() == [True]
    assert not fails["too oblique"].any() and not fails["behind the camera"].any()


@pytest.mark.parametrize(("tilt", "ok"), [(59.0, True), (61.0, False)])
def test_obliquity_limit(tilt: float, ok: bool) -> None:
    v = board_view(max_obliquity_deg=60)
    R = FLIP_X @ rot([1, 0, 0], math.radians(tilt))  # tilted about its own x axis, centre on the axis
    fails = v.failures(at(R, [0.0, 0.0, 0.5]))
    assert fails["too oblique"].tolist() == [not ok]
    assert not fails["outside the image"].any()


def test_behind_the_camera_and_distance_range() -> None:
    v = board_view(distance=(0.3, 0.45))
    fails = v.failures(np.concatenate([at(FLIP_X, [0.0, 0.0, -0.5]), at(FLIP_X, [0, 0, 0.5]), at(FLIP_X, [0, 0, 0.4])]))
    assert fails["behind the camera"].tolist() == [True, False, False]
    assert fails["outside the image"].tolist() == [False, False, False]  # behind: not also "outside"
    assert fails["too near or too far"].tolist() == [True, True, False]


@pytest.mark.parametrize(("face", "visible"), [("+z", [True, False]), ("-z", [False, True]), ("either", [True, True])])
def test_which_face_the_camera_must_see(face: str, visible: list[bool]) -> None:
    # +z towards the camera, then the OpenCV convention (target z along the camera's z, into the board)
    T = np.concatenate([at(FLIP_X, [0.0, 0.0, 0.5]), at(np.eye(3), [0.0, 0.0, 0.5])])
    assert board_view(face=face).visible(T).tolist() == visible


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"intrinsics": np.eye(4)}, r"Expected `intrinsics` to have shape \(3, 3\), got \(4, 4\)"),
        ({"intrinsics": np.diag([-1.0, 1.0, 1.0])}, r"Expected `intrinsics` to be a camera matrix"),
        ({"intrinsics": K + np.array([[0, 0, 0], [0, 0, 0], [0, 0.1, 0]])}, r"to be a camera matrix"),
        ({"intrinsics": K * np.nan}, r"`intrinsics` contains NaN or inf"),
        ({"image_size": (0, 960)}, r"Expected `image_size` to be a pair of positive finite numbers"),
        ({"board_size": "big"}, r"Expected `board_size` to be a pair of numbers \(width, height\), got 'big'"),
        ({"face": "z"}, r"Expected `face` to be one of \+z, -z, either, got 'z'"),
        ({"max_obliquity_deg": 100}, r"Expected `max_obliquity_deg` to be a number in \[0, 90\], got 100"),
        ({"distance": (0.5, 0.2)}, r"Expected `distance` to be a pair \(near, far\) with 0 <= near < far"),
        ({"margin_px": -1}, r"Expected `margin_px` to be a number in \[0, inf\), got -1"),
    ],
)
def test_visibility_argument_errors(kw: dict[str, object], match: str) -> None:
    with pytest.raises(DualQuatError, match=match):
        board_view(**kw)


# -- candidate generators ---------------------------------------------------------------------


def signed_roll_deg(R_camera: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Angle of each image x axis from `reference` projected onto the image plane, about the optical axis."""
    z, x = R_camera[:, :, 2], R_camera[:, :, 0]
    ref = reference - np.einsum("i,ni->n", reference, z)[:, None] * z
    ref /= np.linalg.norm(ref, axis=1, keepdims=True)
    return np.degrees(np.arctan2(np.einsum("ni,ni->n", np.cross(ref, x), z), np.einsum("ni,ni->n", ref, x)))


@pytest.mark.parametrize("face", ["+z", "-z"])
def test_around_target_keeps_its_ranges(face: str) -> None:
    sim = simulate("eye-in-hand", 5, seed=2)
    aim = np.array([0.02, -0.01, 0.0])
    ranges = {"distance": (0.3, 0.5), "cone_deg": (10, 40), "roll_deg": (-30, 20), "pointing_deg": 0}
    G = around_target(sim.Y, sim.X, 400, face=face, aim=aim, **ranges)  # type: ignore[arg-type]
    assert G.shape == (400, 4, 4)
    T_bc = G @ sim.X
    aim_base = sim.Y[:3, :3] @ aim + sim.Y[:3, 3]
    offset = T_bc[:, :3, 3] - aim_base
    d = np.linalg.norm(offset, axis=1)
    assert d.min() >= 0.3 and d.max() <= 0.5
    u = offset / d[:, None]
    normal = sim.Y[:3, 2] * (1 if face == "+z" else -1)
    cone = np.degrees(np.arccos(u @ normal))
    assert cone.min() >= 10 - 1e-9 and cone.max() <= 40 + 1e-9
    assert_allclose(T_bc[:, :3, 2], -u, atol=1e-12)  # pointing 0: looks straight at the aim point
    roll = signed_roll_deg(T_bc[:, :3, :3], sim.Y[:3, 0])
    assert roll.min() >= -30 - 1e-9 and roll.max() <= 20 + 1e-9
    assert roll.max() - roll.min() > 45  # the whole range is used
    assert_array_equal(G, around_target(sim.Y, sim.X, 400, face=face, aim=aim, **ranges))  # type: ignore[arg-type]


def test_around_target_with_visibility_and_reach() -> None:
    sim = simulate("eye-in-hand", 5, seed=2)
    v = board_view(distance=(0.3, 0.6), max_obliquity_deg=40)
    G = around_target(sim.Y, sim.X, 300, distance=(0.25, 0.7), cone_deg=(0, 60), visibility=v, reach=(0.3, 0.8), seed=4)
    assert len(G) == 300
    assert v.visible(predicted_camera_poses(G, sim.X, sim.Y, "eye-in-hand")).all()
    r = np.linalg.norm(G[:, :3, 3], axis=1)
    assert r.min() >= 0.3 and r.max() <= 0.8
    with pytest.raises(DualQuatError, match=r"Only 0 of \d+ drawn eye-in-hand poses passed the visibility and reach"):
        around_target(sim.Y, sim.X, 10, distance=(0.8, 0.9), visibility=v)


@pytest.mark.parametrize("face", ["+z", "-z"])
def test_in_camera_view_keeps_its_ranges(face: str) -> None:
    sim = simulate("eye-to-hand", 5, seed=3)
    aim = np.array([0.03, 0.0, 0.0])
    G = in_camera_view(sim.X, sim.Y, 400, distance=(0.8, 1.2), half_angle_deg=15, tilt_deg=30, face=face, aim=aim)
    T_bt = G @ sim.Y
    centre = np.einsum("nij,j->ni", T_bt[:, :3, :3], aim) + T_bt[:, :3, 3]
    in_camera = (centre - sim.X[:3, 3]) @ sim.X[:3, :3]
    d = np.linalg.norm(in_camera, axis=1)
    assert d.min() >= 0.8 and d.max() <= 1.2
    off_axis = np.degrees(np.arccos(in_camera[:, 2] / d))
    assert off_axis.max() <= 15 + 1e-9 and off_axis.max() > 12
    to_camera = (sim.X[:3, 3] - centre) / np.linalg.norm(sim.X[:3, 3] - centre, axis=1, keepdims=True)
    normal = T_bt[:, :3, 2] * (1 if face == "+z" else -1)
    tilt = np.degrees(np.arccos(np.clip(np.einsum("ni,ni->n", normal, to_camera), -1, 1)))
    assert tilt.max() <= 30 + 1e-9 and tilt.max() > 25


def test_read_candidates_from_a_file(tmp_path: object) -> None:
    from pathlib import Path

    from dualquat.io import PoseSeries, write_poses

    sim = simulate("eye-in-hand", 7, seed=1)
    path = Path(str(tmp_path)) / "candidates.csv"
    write_poses(path, PoseSeries(sim.T_base_gripper_true, None, None, "memory", "m"))
    assert_allclose(read_candidates(path), sim.T_base_gripper_true, atol=1e-15)
    with pytest.raises(DualQuatError, match=r"Expected `unit` to be 'm' or 'mm', got 'cm'"):
        read_candidates(path, unit="cm")


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"distance": (0.5, 0.2)}, r"Expected `distance` to be a pair \(near, far\)"),
        ({"distance": (0.5, math.inf)}, r"Expected `distance` to be a finite range"),
        ({"cone_deg": (0, 85)}, r"Expected `cone_deg` to be a pair \(low, high\) with 0 <= low <= high <= 80"),
        ({"roll_deg": (20, -20)}, r"Expected `roll_deg` to be a pair \(low, high\) with -180 <= low <= high <= 180"),
        ({"face": "either"}, r"Expected `face` to be '\+z' or '-z', got 'either'"),
        ({"aim": (0, 0)}, r"Expected `aim` to be a finite point \(x, y, z\) in the target frame"),
        ({"n": 0}, r"Expected `n` to be at least 1, got 0"),
    ],
)
def test_candidate_argument_errors(kw: dict[str, object], match: str) -> None:
    sim = simulate("eye-in-hand", 5, seed=2)
    args: dict[str, object] = {"n": 10, "distance": (0.3, 0.5)}
    args.update(kw)
    with pytest.raises(DualQuatError, match=match):
        around_target(sim.Y, sim.X, **args)  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match=r"Expected `T_base_target` to have shape \(4, 4\), got \(3, 3\)"):
        around_target(np.eye(3), sim.X, 10, distance=(0.3, 0.5))


# -- plan_poses ---------------------------------------------------------------------------------


def plan(sim, setup: str, n: int = 8, **kw: object) -> PosePlan:  # type: ignore[no-untyped-def]
    args: dict[str, object] = {"robot_noise": ROBOT, "camera_noise": CAMERA}
    args.update(kw)
    return plan_poses(sim.T_base_gripper_true, setup, n, sim.X, sim.Y, **args)  # type: ignore[arg-type]


def recorded_poses(sim, setup: str, indices: list[int], seed: int = 9) -> tuple[np.ndarray, np.ndarray]:  # type: ignore[no-untyped-def]
    meas = simulate(
        setup,
        robot_noise=ROBOT,
        camera_noise=CAMERA,
        X=sim.X,
        Y=sim.Y,
        stations=sim.T_base_gripper_true[indices],
        seed=seed,
    )
    return meas.T_base_gripper, meas.T_camera_target


@pytest.mark.parametrize("setup", SETUPS)
def test_plan_result(setup: str) -> None:
    sim, A = scene(setup, 300)
    p = plan(sim, setup)
    assert isinstance(p, PosePlan) and p.setup == setup and p.criterion == "A"
    assert p.indices.shape == (8,) and len(set(p.indices.tolist())) == 8
    assert p.indices.min() >= 0 and p.indices.max() < 300 and p.n_candidates == 300
    assert_allclose(p.T_base_gripper, sim.T_base_gripper_true[p.indices], atol=1e-12)
    assert_allclose(p.T_camera_target, sim.T_camera_target_true[p.indices], atol=1e-12)
    assert len(p.X_sigma) == 8 and p.X_covariance.shape == (8, 6, 6)
    assert p.X_sigma[0] == p.X_sigma[1] == Sigma(math.inf, math.inf)  # X undetermined by 1 or 2 poses
    rot_sig = [s.rotation_deg for s in p.X_sigma[2:]]
    tra_sig = [s.translation for s in p.X_sigma[2:]]
    assert all(np.isfinite(rot_sig)) and np.all(np.diff(rot_sig) < 0) and np.all(np.diff(tra_sig) < 0)
    assert_allclose(true_sigma(A, p.indices), [p.X_sigma[-1].rotation_deg, p.X_sigma[-1].translation], rtol=1e-10)
    assert_allclose(p.X_covariance[-1], x_covariance(info(A, p.indices)), rtol=1e-10, atol=1e-20)
    assert p.all_candidates_sigma.rotation_deg < p.X_sigma[-1].rotation_deg
    assert p.needed is None and p.recorded_sigma is None and p.n_recorded == 0 and p.tolerance is None
    assert p.noise == NOISE and p.visible.all()
    with pytest.raises(AttributeError):
        p.needed = 3  # type: ignore[misc]
    with pytest.raises(ValueError, match="read-only"):
        p.indices[0] = 1


def test_plan_of_all_candidates_is_all_of_them() -> None:
    sim, _ = scene("eye-in-hand", 9)
    p = plan(sim, "eye-in-hand", 9)
    assert sorted(p.indices.tolist()) == list(range(9))


@pytest.mark.parametrize("setup", SETUPS)
def test_recorded_poses_are_the_prior(setup: str) -> None:
    sim, A = scene(setup, 300)
    G_rec, C_rec = recorded_poses(sim, setup, [0, 1, 2, 3])
    p = plan(sim, setup, 6, recorded=(G_rec, C_rec))
    prior = recorded_information(G_rec, C_rec, sim.X, sim.Y, setup, NOISE)
    expected = x_sigma(x_covariance(prior))
    assert p.n_recorded == 4 and p.recorded_sigma is not None
    assert p.recorded_sigma.rotation_deg == pytest.approx(expected.rotation_deg, rel=1e-9)
    assert p.recorded_sigma.translation == pytest.approx(expected.translation, rel=1e-9)
    assert_allclose(p.X_covariance[-1], x_covariance(info(A, p.indices, prior)), rtol=1e-10, atol=1e-20)
    assert p.X_sigma[0].rotation_deg < p.recorded_sigma.rotation_deg  # one more pose helps
    without = plan(sim, setup, 6)
    assert p.X_sigma[-1].rotation_deg < without.X_sigma[-1].rotation_deg
    assert p.X_sigma[-1].translation < without.X_sigma[-1].translation


@pytest.mark.parametrize("setup", SETUPS)
def test_noise_and_guesses_from_the_recorded_poses(setup: str) -> None:
    sim, _ = scene(setup, 200)
    G_rec, C_rec = recorded_poses(sim, setup, list(range(0, 60, 6)))
    res = calibrate(G_rec, C_rec, setup, method="auto")
    p = plan_poses(sim.T_base_gripper_true, setup, 5, None, None, recorded=(G_rec, C_rec))
    assert p.noise == res.noise
    assert_allclose(p.X_guess, res.X, atol=1e-12)
    assert_allclose(p.Y_guess, res.Y, atol=1e-12)
    assert p.n_recorded == int(res.inliers.sum())
    # the noise estimated, the guesses given
    q = plan_poses(sim.T_base_gripper_true, setup, 5, sim.X, sim.Y, recorded=(G_rec, C_rec))
    assert q.noise == res.noise
    assert_allclose(q.X_guess, sim.X, atol=1e-15)


def test_tolerance_and_needed() -> None:
    sim, A = scene("eye-in-hand", 300)
    free = plan(sim, "eye-in-hand", 8)
    s4, s5 = free.X_sigma[4], free.X_sigma[5]
    # between the 5th and the 6th pose; the tolerance re-weights the criterion, so compare with its own plan
    tol = (0.5 * (s4.rotation_deg + s5.rotation_deg), 10.0)
    p = plan(sim, "eye-in-hand", 8, tolerance=tol)
    assert p.tolerance == tol and p.needed is not None
    k = p.needed
    assert p.X_sigma[k - 1].rotation_deg <= tol[0] and p.X_sigma[k - 1].translation <= tol[1]
    assert p.X_sigma[k - 2].rotation_deg > tol[0] or p.X_sigma[k - 2].translation > tol[1]
    # beyond n: the greedy continuation after the plan
    last = p.X_sigma[-1]
    tight = (0.7 * last.rotation_deg, 0.7 * last.translation)
    q = plan(sim, "eye-in-hand", 8, tolerance=tight)
    assert q.needed is not None and q.needed > 8
    crit = Criterion("A", np.repeat([math.radians(tight[0]) ** -2, tight[1] ** -2], 3))
    design, count = list(q.indices), 8
    for i in additions(A, np.zeros((12, 12)), crit, start=design):
        design.append(i)
        count += 1
        s = x_sigma(x_covariance(info(A, design)))
        if s.rotation_deg <= tight[0] and s.translation <= tight[1]:
            break
    assert q.needed == count
    # out of reach within max_needed
    r = plan(sim, "eye-in-hand", 8, tolerance=(1e-4, 1e-6), max_needed=20)
    assert r.needed is None


def test_needed_is_zero_when_the_recorded_poses_suffice() -> None:
    sim, _ = scene("eye-to-hand", 200)
    G_rec, C_rec = recorded_poses(sim, "eye-to-hand", list(range(0, 200, 10)))
    p = plan(sim, "eye-to-hand", 3, recorded=(G_rec, C_rec), tolerance=(1.0, 0.05))
    assert p.needed == 0


@pytest.mark.parametrize("setup", SETUPS)
def test_d_criterion_plans_beat_random_poses(setup: str) -> None:
    sim, A = scene(setup, 300)
    p = plan(sim, setup, 8, criterion="D")
    assert p.criterion == "D"
    rng = np.random.default_rng(0)
    random = np.median([true_sigma(A, rng.choice(300, 8, replace=False)) for _ in range(20)], axis=0)
    assert np.all(true_sigma(A, p.indices) < 0.8 * random)


def test_visibility_limits_the_choice() -> None:
    sim = simulate("eye-in-hand", 300, seed=3)
    v = board_view(distance=(0.0, 0.42), face="+z")
    C = predicted_camera_poses(sim.T_base_gripper_true, sim.X, sim.Y, "eye-in-hand")
    seen = v.visible(C)
    assert 20 < seen.sum() < 250  # the distance limit drops some
    p = plan(sim, "eye-in-hand", 8, visibility=v)
    assert_array_equal(p.visible, seen)
    assert seen[p.indices].all()
    with pytest.raises(
        DualQuatError,
        match=r"Only 0 of 300 candidates see the whole board \(2 outside the image, 300 too oblique\), but n = 8",
    ):
        plan(sim, "eye-in-hand", 8, visibility=board_view(face="-z"))


def rotations_about_z(n: int) -> np.ndarray:
    G = np.stack([transform(rot([0, 0, 1], 0.3 * k), np.array([0.4, 0.01 * k, 0.3])) for k in range(n)])
    return G


@pytest.mark.parametrize(
    ("kw", "error", "match"),
    [
        ({"setup": "eye-on-hand"}, DualQuatError, r"Expected `setup` to be 'eye-in-hand' or 'eye-to-hand'"),
        ({"n": 0}, DualQuatError, r"Expected `n` to be at least 1, got 0"),
        ({"n": True}, DualQuatError, r"Expected `n` to be an integer of at least 1, got True"),
        ({"n": 301}, DualQuatError, r"Expected `n` to be at most the number of candidates, 300, got 301"),
        ({"criterion": "E"}, DualQuatError, r"Expected `criterion` to be one of A, D, got 'E'"),
        (
            {"tolerance": (0.0, 1.0)},
            DualQuatError,
            r"Expected `tolerance` to be a pair of positive finite numbers \(rotation in degrees",
        ),
        ({"tolerance": "0.1deg"}, DualQuatError, r"Expected `tolerance` to be a pair of numbers \(rotation in degrees"),
        ({"camera_noise": None}, DualQuatError, r"Give both `robot_noise` and `camera_noise`, or neither"),
        ({"robot_noise": (-1, 0.1)}, DualQuatError, r"Expected `robot_noise` to be a pair \(rotation sigma in radians"),
        (
            {"robot_noise": None, "camera_noise": None},
            DualQuatError,
            r"Give the noise levels, or at least 3 `recorded`",
        ),
        ({"X_guess": None}, DualQuatError, r"Give X_guess and Y_guess, or at least 3 `recorded` poses .*got 0"),
        ({"X_guess": np.eye(3)}, ShapeError, r"Expected `X_guess` to have shape \(4, 4\), got \(3, 3\)"),
        ({"Y_guess": 2 * np.eye(4)}, NotRotationError, r"`Y_guess` is not a rigid transform"),
        (
            {"recorded": np.eye(4)},
            DualQuatError,
            r"Expected `recorded` to be a pair \(T_base_gripper, T_camera_target\)",
        ),
        ({"robot_noise": (0, 0), "camera_noise": (0, 0)}, DualQuatError, r"The noise levels must have a positive"),
        ({"visibility": "board"}, DualQuatError, r"Expected `visibility` to be a Visibility or None, got str"),
        ({"max_needed": 0}, DualQuatError, r"Expected `max_needed` to be at least 1, got 0"),
        (
            {"candidates": np.eye(4)[None] * 2},
            NotRotationError,
            r"`candidates` is not a rigid transform at index \(0,\)",
        ),
        ({"candidates": np.eye(4)}, ShapeError, r"Expected `candidates` to have shape \(N, 4, 4\)"),
        (
            {"candidates": rotations_about_z(30), "n": 5},
            DegenerateMotionError,
            r"Even all 30 visible candidates .* one axis",
        ),
    ],
)
def test_plan_argument_errors(kw: dict[str, object], error: type[Exception], match: str) -> None:
    sim = simulate("eye-in-hand", 300, seed=3)
    args: dict[str, object] = {
        "candidates": sim.T_base_gripper_true,
        "setup": "eye-in-hand",
        "n": 8,
        "X_guess": sim.X,
        "Y_guess": sim.Y,
        "robot_noise": ROBOT,
        "camera_noise": CAMERA,
    }
    args.update(kw)
    with pytest.raises(error, match=match):
        plan_poses(**args)  # type: ignore[arg-type]


def test_recorded_counts_must_match() -> None:
    sim = simulate("eye-in-hand", 20, seed=3)
    with pytest.raises(ShapeError, match=r"`recorded\[0\]` has 4 poses but `recorded\[1\]` has 3"):
        plan(sim, "eye-in-hand", 4, recorded=(sim.T_base_gripper[:4], sim.T_camera_target[:3]))


# -- simulate(..., stations=...) ------------------------------------------------------------------


@pytest.mark.parametrize("units", ["m", "mm"])
@pytest.mark.parametrize("setup", SETUPS)
def test_simulating_given_stations_draws_the_same_noise(setup: str, units: str) -> None:
    drawn = simulate(setup, 12, robot_noise=ROBOT, camera_noise=CAMERA, outlier_fraction=0.2, units=units, seed=4)
    given = simulate(
        setup,
        robot_noise=ROBOT,
        camera_noise=CAMERA,
        outlier_fraction=0.2,
        units=units,
        X=drawn.X,
        Y=drawn.Y,
        stations=drawn.T_base_gripper_true,
        seed=4,
    )
    scale = 1000.0 if units == "mm" else 1.0
    assert given.n_poses == 12
    for name in ("T_base_gripper", "T_camera_target", "T_base_gripper_true", "T_camera_target_true"):
        assert_allclose(getattr(given, name)[:, :3, :3], getattr(drawn, name)[:, :3, :3], atol=1e-12)
        assert_allclose(getattr(given, name)[:, :3, 3], getattr(drawn, name)[:, :3, 3], atol=1e-12 * scale)
    assert_array_equal(given.outliers, drawn.outliers)


@pytest.mark.parametrize(
    ("kw", "error", "match"),
    [
        (
            {"stations": np.zeros((4, 4, 3))},
            ShapeError,
            r"Expected `stations` to have shape \(N, 4, 4\), got \(4, 4, 3\)",
        ),
        (
            {"stations": np.stack([np.eye(4)] * 2)},
            DualQuatError,
            r"Expected `stations` to hold at least 3 poses, got 2",
        ),
        (
            {"stations": 2 * np.stack([np.eye(4)] * 3)},
            NotRotationError,
            r"`stations` is not a rigid transform at index \(0,\)",
        ),
        (
            {"stations": np.stack([np.eye(4)] * 3), "n_poses": 5},
            DualQuatError,
            r"Expected `n_poses` to be the number of `stations`, 3, or None, got 5",
        ),
    ],
)
def test_simulate_stations_errors(kw: dict[str, object], error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        simulate("eye-in-hand", **kw)  # type: ignore[arg-type]


# -- the targets of issue 17 on simulated scenes --------------------------------------------------
#
# 20 scenes per setup, 1,000 reachable noise-free candidates each, 8 poses; the benchmark
# (benchmarks/handeye_planning.py) runs 100 scenes and the actual-error ratios to the rule,
# which 20 scenes cannot resolve (their standard error is about 0.07).

N_SCENES, N_CANDIDATES, N_POSES, N_DRAWS = 20, 1000, 8, 3


def perturbed(T: np.ndarray, angle_deg: float, shift: float, rng: np.random.Generator) -> np.ndarray:
    axis, direction = rng.standard_normal(3), rng.standard_normal(3)
    return transform(
        T[:3, :3] @ rot(axis, math.radians(angle_deg)), T[:3, 3] + shift * direction / np.linalg.norm(direction)
    )


@pytest.fixture(scope="module", params=SETUPS)
def scenes(request: pytest.FixtureRequest) -> dict[str, object]:
    setup = request.param
    names = ("plan", "random", "rule", "guess", "far guess", "err_plan", "err_random", "sig")
    out: dict[str, list[object]] = {k: [] for k in names}
    for s in range(N_SCENES):
        sim = simulate(setup, N_CANDIDATES, seed=500 + s)
        G = sim.T_base_gripper_true
        A = candidate_factors(G, sim.X, sim.Y, setup, NOISE)
        rng = np.random.default_rng(s)
        p = plan(sim, setup, N_POSES)
        random = rng.choice(N_CANDIDATES, N_POSES, replace=False)
        for name, angle, shift in (("guess", 10.0, 0.05), ("far guess", 45.0, 0.25)):
            Xg, Yg = perturbed(sim.X, angle, shift, rng), perturbed(sim.Y, angle, shift, rng)
            guess = plan_poses(G, setup, N_POSES, Xg, Yg, robot_noise=ROBOT, camera_noise=CAMERA)
            out[name].append(true_sigma(A, guess.indices))
        out["plan"].append(true_sigma(A, p.indices))
        out["random"].append(true_sigma(A, random))
        out["rule"].append(true_sigma(A, max_min_rotation(G, N_POSES)))
        for d in range(N_DRAWS):
            meas = simulate(
                setup, robot_noise=ROBOT, camera_noise=CAMERA, X=sim.X, Y=sim.Y, stations=G, seed=10_000 * s + d
            )
            for name, design in (("err_plan", p.indices), ("err_random", random)):
                res = calibrate(meas.T_base_gripper[design], meas.T_camera_target[design], setup, method="auto")
                out[name].append(x_error(sim.X, res.X))
            out["sig"].append([p.X_sigma[-1].rotation_deg, p.X_sigma[-1].translation])
    return {"setup": setup, **{k: np.array(v) for k, v in out.items()}}


def test_planned_poses_beat_random_and_the_rule_in_predicted_sigma(scenes: dict[str, np.ndarray]) -> None:
    """Medians over the scenes of the true predicted sigma (rotation and translation): <= 0.8x random, <= 1.0x rule."""
    to_random = np.median(scenes["plan"] / scenes["random"], axis=0)
    to_rule = np.median(scenes["plan"] / scenes["rule"], axis=0)
    assert np.all(to_random <= 0.8), to_random
    assert np.all(to_rule <= 1.0), to_rule


def test_planned_poses_beat_random_poses_in_calibrated_error(scenes: dict[str, np.ndarray]) -> None:
    """calibrate(method="auto") on noisy measurements: median X error of the plan <= 0.8x that of random poses."""
    ratio = np.median(scenes["err_plan"], axis=0) / np.median(scenes["err_random"], axis=0)
    assert np.all(ratio <= 0.8), ratio


def test_predicted_sigma_is_within_20_percent_of_the_observed_spread(scenes: dict[str, np.ndarray]) -> None:
    """RMS X error of calibrate(method="auto") over scenes and draws / RMS predicted sigma, in [0.8, 1.2]."""
    ratio = np.sqrt(np.mean(scenes["err_plan"] ** 2, axis=0) / np.mean(scenes["sig"] ** 2, axis=0))
    assert np.all((ratio >= 0.8) & (ratio <= 1.2)), ratio


@pytest.mark.parametrize("which", ["guess", "far guess"])
def test_plans_from_rough_guesses(scenes: dict[str, np.ndarray], which: str) -> None:
    """Plans made with X and Y each 10 degrees and 5 cm off (and 45 degrees, 25 cm) are within 1.1x of the plan
    made with the truth, in every scene (the true predicted sigma of the chosen poses)."""
    ratio = scenes[which] / scenes["plan"]
    assert np.all(ratio.max(axis=0) <= 1.1), ratio.max(axis=0)
