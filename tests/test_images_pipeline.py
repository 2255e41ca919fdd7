"""The calibration from images end to end: rendering, detection, the reprojection refinement, calibrate_images.

Synthetic sets come from the project's renderer and scene simulator, seeded; the real
ChArUco set of industrial_calibration from ``../shared/data`` (skipped where absent).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dualquat import quaternion as quat
from dualquat.errors import DegenerateMotionError, DualQuatError, PoseFileError, ShapeError
from dualquat.handeye import calibrate, calibrate_images
from dualquat.handeye.camera import solve_pnp
from dualquat.handeye.images import Board, CameraIntrinsics, detect_board, refine_reprojection, reprojection_covariance
from dualquat.handeye.images.observations import read_observations
from dualquat.handeye.images.refine import Views, _Problem
from dualquat.handeye.images.render import render_view, true_pixels
from dualquat.handeye.images.scene import DEFAULT_BOARDS, simulate_views

cv2 = pytest.importorskip("cv2")
pytest.importorskip("yaml")

#: A small camera for rendered tests (same field of view as the benchmark's 1280 x 960 one).
SMALL = CameraIntrinsics(560.0, 560.0, 321.4, 238.9, np.array([-0.12, 0.09, 4e-4, -3e-4, 0.0]), 640, 480)
DATA = next(
    (d for d in (Path(__file__).resolve().parents[2] / "shared" / "data", Path("/work/shared/data")) if d.is_dir()),
    None,
)
CHARUCO_SET = None if DATA is None else DATA / "industrial_calibration_charuco" / "cal_data.yaml"


def _angle_deg(A: np.ndarray, B: np.ndarray) -> float:
    return float(np.degrees(np.linalg.norm(quat.as_rotvec(quat.from_matrix(B[:3, :3].T @ A[:3, :3])))))


def _pose(rotvec: list[float], t: list[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = quat.as_matrix(quat.from_rotvec(np.array(rotvec)))
    T[:3, 3] = t
    return T


def _facing(board: Board, roll: float, tilt: tuple[float, float], distance: float) -> np.ndarray:
    """The board's centre on the optical axis at `distance`, rolled about it and tilted."""
    w, h = board.extent
    x0, y0 = board.pattern_origin
    T = _pose([tilt[0], tilt[1], roll], [0, 0, distance])
    T[:3, 3] -= T[:3, :3] @ np.array([x0 + w / 2, y0 + h / 2, 0])
    return T


# -- detection on rendered images --------------------------------------------------------------------


BOARDS = {
    "charuco": Board("charuco", 7, 9, 0.02, 0.015, "DICT_6X6_250"),
    "chessboard": Board("chessboard", 7, 10, 0.02),
    "circles": Board("circles", 6, 8, spacing=0.02),
    "asymmetric-circles": Board("asymmetric-circles", 9, 4, spacing=0.015),
}


@pytest.mark.parametrize("kind", list(BOARDS))
@pytest.mark.parametrize("roll", [0.3, 0.3 + np.pi])
def test_detection_finds_every_point_with_its_id_at_subpixel_accuracy(kind: str, roll: float) -> None:
    """Seen upside down too: the ids follow the board, not the image (except for symmetric patterns)."""
    board = BOARDS[kind]
    T = _facing(board, roll, (0.25, -0.2), 0.38)
    image = render_view(board, SMALL, T, blur=0.7, noise=2.0, rng=1)
    det = detect_board(image, board)
    if kind == "circles" and roll > np.pi:
        # A symmetric grid rolled by 197 degrees looks like one rolled by 17: its ordering follows the image.
        assert det.ok
        truth = true_pixels(board, SMALL, T @ _pose([0, 0, np.pi], [0, 0, 0]) @ _shift(board))
    else:
        assert det.ok, det.reason
        truth = true_pixels(board, SMALL, T)
    np.testing.assert_array_equal(det.ids, np.arange(board.n_points))
    err = det.pixels - truth[det.ids]
    assert np.sqrt(np.mean(np.sum(err**2, axis=1))) < 0.12


def _shift(board: Board) -> np.ndarray:
    """The half turn about the symmetric grid's centre, as a board-frame transform."""
    P = board.object_points()
    c = (P.min(axis=0) + P.max(axis=0)) / 2
    T = np.eye(4)
    T[:3, 3] = -c
    T2 = np.eye(4)
    T2[:3, 3] = c
    return np.linalg.inv(T2) @ T  # -2c: composed after the half turn, maps the grid onto itself


def test_symmetric_grid_seen_with_its_rows_vertical_is_rejected_as_ambiguous() -> None:
    board = BOARDS["circles"]
    det = detect_board(render_view(board, SMALL, _facing(board, np.pi / 2, (0.1, 0.1), 0.38), rng=2), board)
    assert not det.ok
    assert "ambiguous ordering" in str(det.reason)


def test_no_target_and_unreadable_images(tmp_path: Path) -> None:
    board = BOARDS["charuco"]
    blank = np.full((480, 640), 128, dtype=np.uint8)
    det = detect_board(blank, board)
    assert det.reason == "no ChArUco corners found (no markers seen)"
    bad = tmp_path / "broken.png"
    bad.write_bytes(b"not a png")
    with pytest.raises(PoseFileError, match=r"broken.png: cannot read the image: not an image OpenCV can decode"):
        detect_board(bad, board)
    with pytest.raises(PoseFileError, match=r"missing.png: cannot read the image: no such file"):
        detect_board(tmp_path / "missing.png", board)


# -- the reprojection refinement -----------------------------------------------------------------------


def _views(sv: object, G: np.ndarray) -> Views:
    P = sv.board.object_points()  # type: ignore[attr-defined]
    dets = sv.detections  # type: ignore[attr-defined]
    return Views.from_lists(G, [P[d.ids] for d in dets], [d.pixels for d in dets])


@pytest.mark.parametrize("setup", ["eye-in-hand", "eye-to-hand"])
def test_model_jacobian_matches_differences(setup: str) -> None:
    sv = simulate_views(setup, 4, pixel_noise=0.0, seed=3)
    problem = _Problem(_views(sv, sv.T_base_gripper_true), setup, sv.camera.parameters.size)
    rng = np.random.default_rng(0)
    delta = 1e-4 * rng.standard_normal((4, 6))
    _, Jg, _ = problem.evaluate(sv.X, sv.Y, delta, sv.camera, True)
    from dualquat.handeye.images.refine import _apply

    h = 1e-6
    for k in range(Jg.shape[2]):
        step = np.zeros(Jg.shape[2])
        step[k] = h
        Xp, Yp, cp = _apply(sv.X, sv.Y, sv.camera, step, problem.n_camera)
        Xm, Ym, cm = _apply(sv.X, sv.Y, sv.camera, -step, problem.n_camera)
        plus = problem.evaluate(Xp, Yp, delta, cp, False)[0]
        minus = problem.evaluate(Xm, Ym, delta, cm, False)[0]
        np.testing.assert_allclose(Jg[:, :, k], (plus - minus) / (2 * h), rtol=2e-4, atol=2e-3)
    # The corrections' Jacobian is the derivative of a right perturbation of the corrected
    # robot pose: at zero corrections it is d / d delta exactly (elsewhere to first order in delta).
    _, _, Jv = problem.evaluate(sv.X, sv.Y, np.zeros((4, 6)), sv.camera, True)
    for k in range(6):
        d = np.zeros((4, 6))
        d[:, k] = h
        plus = problem.evaluate(sv.X, sv.Y, d, sv.camera, False)[0]
        minus = problem.evaluate(sv.X, sv.Y, -d, sv.camera, False)[0]
        np.testing.assert_allclose(Jv[:, :, k], (plus - minus) / (2 * h), rtol=2e-4, atol=2e-3)


@pytest.mark.parametrize("setup", ["eye-in-hand", "eye-to-hand"])
def test_noise_free_views_give_the_truth_exactly(setup: str) -> None:
    sv = simulate_views(setup, 6, pixel_noise=0.0, seed=4)
    X0, Y0 = sv.X.copy(), sv.Y.copy()
    X0[:3, 3] += 0.003
    Y0[:3, :3] = Y0[:3, :3] @ quat.as_matrix(quat.from_rotvec(np.array([0.01, -0.01, 0.005])))
    cam0 = sv.camera.with_parameters(sv.camera.parameters * (1 + np.r_[2e-3, -2e-3, 1e-3, 1e-3, 0, 0, 0, 0, 0]))
    ref = refine_reprojection(
        _views(sv, sv.T_base_gripper),
        setup,
        X0,
        Y0,
        cam0,
        refine_intrinsics=True,
        pixel_sigma=0.1,
        robot_noise=(1e-6, 1e-6),
    )
    assert _angle_deg(ref.X, sv.X) < 1e-7
    assert np.linalg.norm(ref.X[:3, 3] - sv.X[:3, 3]) < 1e-9
    np.testing.assert_allclose(ref.camera.parameters, sv.camera.parameters, rtol=1e-8, atol=1e-9)
    assert np.abs(ref.residuals).max() < 1e-6


def test_pixel_limited_sets_beat_the_pose_based_start_and_reach_the_bound() -> None:
    """12 eye-in-hand sets, 12 views, 0.5 px: X error against auto on the PnP poses, and the covariance's honesty."""
    ratio_rot, ratio_tra, maha = [], [], []
    for seed in range(12):
        sv = simulate_views("eye-in-hand", 12, pixel_noise=0.5, robot_noise=(1.7e-5, 5e-6), seed=100 + seed)
        P = sv.board.object_points()
        C = np.array([solve_pnp(P[d.ids], d.pixels, sv.camera).T_camera_target for d in sv.detections])
        auto = calibrate(sv.T_base_gripper, C, "eye-in-hand")
        ref = refine_reprojection(_views(sv, sv.T_base_gripper), "eye-in-hand", auto.X, auto.Y, sv.camera)
        ratio_rot.append(_angle_deg(ref.X, sv.X) / _angle_deg(auto.X, sv.X))
        ratio_tra.append(np.linalg.norm(ref.X[:3, 3] - sv.X[:3, 3]) / np.linalg.norm(auto.X[:3, 3] - sv.X[:3, 3]))
        e = np.r_[quat.as_rotvec(quat.from_matrix(sv.X[:3, :3].T @ ref.X[:3, :3])), ref.X[:3, 3] - sv.X[:3, 3]]
        maha.append(float(e @ np.linalg.solve(ref.covariance[:6, :6], e)))
        assert 0.45 < ref.pixel_sigma < 0.55
    assert np.median(ratio_rot) < 0.7 and np.median(ratio_tra) < 0.7
    # chi-square with 6 dof: the mean of 12 draws is 6 +- 4 standard errors (sqrt(12 / 12) = 1)
    assert 2.0 < np.mean(maha) < 10.0


def test_covariance_at_the_truth_is_the_bound_of_the_estimate_it_reports() -> None:
    sv = simulate_views("eye-to-hand", 10, pixel_noise=0.4, robot_noise=(1.7e-5, 5e-6), seed=7)
    crb = reprojection_covariance(
        _views(sv, sv.T_base_gripper_true),
        "eye-to-hand",
        sv.X,
        sv.Y,
        sv.camera,
        pixel_sigma=0.4,
        robot_noise=(1.7e-5, 5e-6),
    )
    ref = refine_reprojection(
        _views(sv, sv.T_base_gripper), "eye-to-hand", sv.X, sv.Y, sv.camera, pixel_sigma=0.4, robot_noise=(1.7e-5, 5e-6)
    )
    # the covariance at the estimate is the bound at the truth, to first order in the error
    np.testing.assert_allclose(np.sqrt(np.diag(ref.covariance)), np.sqrt(np.diag(crb)), rtol=0.02)
    # with unknown intrinsics the bound on X grows (a principal point shift is nearly a turn of the camera)
    crb_k = reprojection_covariance(
        _views(sv, sv.T_base_gripper_true),
        "eye-to-hand",
        sv.X,
        sv.Y,
        sv.camera,
        pixel_sigma=0.4,
        robot_noise=(1.7e-5, 5e-6),
        refine_intrinsics=True,
    )
    assert np.trace(crb_k[:3, :3]) > 4 * np.trace(crb[:3, :3])


def test_robot_limited_sets_estimate_the_robot_noise() -> None:
    """Robot noise 0.02 deg / 0.1 mm with 0.2 px: the refinement finds the robot's levels, not the floor."""
    est = []
    for seed in range(6):
        sv = simulate_views("eye-in-hand", 25, pixel_noise=0.2, robot_noise=(np.radians(0.02), 1e-4), seed=200 + seed)
        ref = refine_reprojection(_views(sv, sv.T_base_gripper), "eye-in-hand", sv.X, sv.Y, sv.camera)
        est.append(ref.robot_noise)
    rot, tra = np.median(np.array(est), axis=0)
    assert 0.5 < rot / np.radians(0.02) < 1.5
    assert 0.5 < tra / 1e-4 < 1.5


# -- calibrate_images ----------------------------------------------------------------------------------------


def test_calibrate_images_from_rendered_images_with_a_bad_robot_pose_and_a_blank_image() -> None:
    board = DEFAULT_BOARDS[("eye-in-hand", "chessboard")]
    sv = simulate_views(
        "eye-in-hand", 9, board=board, camera=SMALL, pixel_noise=0.0, robot_noise=(1.7e-5, 5e-6), seed=11
    )
    images = sv.render(supersample=2)
    images.append(np.full((480, 640), 90, dtype=np.uint8))
    G = np.concatenate([sv.T_base_gripper, sv.T_base_gripper[:1]])
    G[3, :3, 3] += 0.02  # a robot pose 20 mm off
    result = calibrate_images(G, images, board, SMALL, setup="eye-in-hand")
    status = result.images.status
    assert status[9].startswith("no 9 x 6 chessboard corner grid found")
    assert status[3] != "used"
    assert status.count("used") == 8
    assert result.method == "reprojection" and result.X_frame == "T_gripper_camera"
    assert _angle_deg(result.X, sv.X) < 4 * result.X_sigma.rotation_deg + 0.01
    assert np.linalg.norm(result.X[:3, 3] - sv.X[:3, 3]) < 4 * result.X_sigma.translation + 1e-4
    assert result.pixel_noise < 0.1
    assert np.isnan(result.reprojection_rms[9]) and result.reprojection_rms[3] > 10 * result.pixel_noise
    assert len(result.reprojection_residuals[0]) == board.n_points
    assert list(result.inliers) == [s == "used" for s in status]


def test_calibrate_images_calibrates_the_intrinsics_and_says_what_they_cost() -> None:
    sv = simulate_views("eye-to-hand", 15, pixel_noise=0.3, robot_noise=(1.7e-5, 5e-6), seed=12)
    result = calibrate_images(sv.T_base_gripper, sv.detections, sv.board, None, setup="eye-to-hand")
    info = result.images
    assert info.intrinsics_source == "calibrated from the views, refined"
    # every intrinsic within 4 of its reported sigmas of the truth (k3 is 0 in the truth)
    assert np.all(np.abs(info.camera.parameters - sv.camera.parameters) < 4 * info.camera_sigma)
    assert info.X_sigma_known_intrinsics.rotation_deg < result.X_sigma.rotation_deg
    assert _angle_deg(result.X, sv.X) < 4 * result.X_sigma.rotation_deg


def test_calibrate_images_errors() -> None:
    sv = simulate_views("eye-in-hand", 4, pixel_noise=0.3, seed=13)
    with pytest.raises(ShapeError, match="`images` has 3 images but `T_base_gripper` has 4 poses"):
        calibrate_images(sv.T_base_gripper, sv.detections[:3], sv.board, sv.camera, setup="eye-in-hand")
    few = [d.rejected("no ChArUco corners found (no markers seen)") for d in sv.detections[:2]] + list(
        sv.detections[2:]
    )
    with pytest.raises(
        DegenerateMotionError, match=r"Only 2 of 4 images are usable views \(at least 3 are needed\): 2 x no ChArUco"
    ):
        calibrate_images(sv.T_base_gripper, few, sv.board, sv.camera, setup="eye-in-hand")
    with pytest.raises(DualQuatError, match="The intrinsics are for 640x480 images, the images are 1280x960"):
        calibrate_images(sv.T_base_gripper, sv.detections, sv.board, SMALL, setup="eye-in-hand")
    with pytest.raises(DualQuatError, match="Expected `setup` to be 'eye-in-hand' or 'eye-to-hand'"):
        calibrate_images(sv.T_base_gripper, sv.detections, sv.board, sv.camera, setup="hand")


# -- the real ChArUco set -----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def charuco_set() -> object:
    if CHARUCO_SET is None or not CHARUCO_SET.is_file():
        pytest.skip("../shared/data/industrial_calibration_charuco not found")
    return read_observations(CHARUCO_SET)


def test_industrial_calibration_observation_file(charuco_set: object) -> None:
    ob = charuco_set
    assert len(ob.images) == 16 and ob.setup == "eye-to-hand"  # type: ignore[attr-defined]
    assert ob.board == Board("charuco", 7, 5, 0.036195, 0.018256, "DICT_6X6_250")  # type: ignore[attr-defined]
    np.testing.assert_array_equal(ob.intrinsics.parameters, [1352.02747, 1356.14287, 789.67065, 627.2995])  # type: ignore[attr-defined]
    np.testing.assert_allclose(ob.robot.poses[0, :3, 3], [0.113074204220918, 0.5892802789268905, 0.652673790716681])  # type: ignore[attr-defined]


def test_real_charuco_set_predicts_the_detected_points_better_than_the_pose_based_result(charuco_set: object) -> None:
    ob = charuco_set
    result = calibrate_images(ob.robot.poses, ob.images, ob.board, ob.intrinsics, setup=ob.setup)  # type: ignore[attr-defined]
    info = result.images
    used = info.used
    assert used.sum() >= 10
    assert 0.3 < result.pixel_noise < 1.5
    # The camera-to-target poses the calibration predicts (X, Y and each robot pose) against the
    # detected points, per used view: closer than the pose-based result's predictions.
    P = ob.board.object_points()  # type: ignore[attr-defined]
    pb = info.pose_based
    from dualquat.handeye.camera import reprojection_errors
    from dualquat.handeye.images.calibrate import _predicted

    pose_pred = _predicted(pb.X, pb.Y, ob.robot.poses, "eye-to-hand")  # type: ignore[attr-defined]
    ours, theirs = [], []
    for k in np.flatnonzero(used):
        d = info.detections[k]
        ours.append(reprojection_errors(P[d.ids], d.pixels, info.predicted_poses[k], info.camera))
        theirs.append(reprojection_errors(P[d.ids], d.pixels, pose_pred[k], info.camera))
    # Over every detected point of the used views (measured: 3.04 px against 3.32 px for the pose-based
    # result, whose noise model has a line-of-sight component on this set; the per-view medians tie,
    # 2.32 against 2.28 px).
    rms = [float(np.sqrt(np.mean(np.concatenate(e) ** 2) * 2)) for e in (ours, theirs)]
    assert rms[0] < 0.95 * rms[1]
    # Their initial guess of the camera in the base frame (cal_data.yaml) is within 5 cm.
    assert np.linalg.norm(result.X[:3, 3] - [-0.019646, 1.27843, 0.283965]) < 0.05
