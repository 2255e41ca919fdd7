"""The calibration from images, its pure-numpy model: boards, the camera, intrinsics files, PnP and its covariance.

Cross-checks against OpenCV (``cv2.projectPoints``, ``CharucoBoard``, ``FileStorage``)
where OpenCV defines the convention; Jacobians against central differences; the PnP
covariance against a Monte Carlo of PnP.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from dualquat import quaternion as quat
from dualquat.errors import DegenerateMotionError, DualQuatError, PoseFileError
from dualquat.handeye.camera import pose_jacobian, solve_pnp, undistort_normalized
from dualquat.handeye.images import Board, CameraIntrinsics, pnp_covariance, project, read_board, read_intrinsics

cv2 = pytest.importorskip("cv2")
pytest.importorskip("yaml")

CAMERA = CameraIntrinsics(1000.0, 1010.0, 640.2, 479.7, np.array([-0.12, 0.09, 4e-4, -3e-4, 0.01]), 1280, 960)
CHARUCO = Board("charuco", 7, 9, 0.02, 0.015, "DICT_6X6_250")


def _pose(rotvec: list[float], t: list[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = quat.as_matrix(quat.from_rotvec(np.array(rotvec)))
    T[:3, 3] = t
    return T


# -- camera ---------------------------------------------------------------------------------


@pytest.mark.parametrize("n_dist", [0, 4, 5, 8, 12])
def test_projection_matches_opencv_and_its_jacobians_match_differences(n_dist: int) -> None:
    rng = np.random.default_rng(n_dist)
    d = 0.05 * rng.standard_normal(n_dist)
    cam = CameraIntrinsics(900.0, 905.0, 320.5, 240.25, d, 640, 480)
    p = np.column_stack([rng.uniform(-0.3, 0.3, (40, 2)), rng.uniform(0.6, 1.5, 40)])
    ref, _ = cv2.projectPoints(p, np.zeros(3), np.zeros(3), cam.matrix, d if n_dist else None)
    uv, J_point, J_camera = project(p, cam, jacobians=True)
    np.testing.assert_allclose(uv, ref[:, 0], atol=1e-9)
    h = 1e-6
    num_point = np.stack([(project(p + h * e, cam) - project(p - h * e, cam)) / (2 * h) for e in np.eye(3)], -1)
    np.testing.assert_allclose(J_point, num_point, rtol=1e-6, atol=1e-5)
    params = cam.parameters
    num_camera = np.stack(
        [
            (project(p, cam.with_parameters(params + h * e)) - project(p, cam.with_parameters(params - h * e)))
            / (2 * h)
            for e in np.eye(len(params))
        ],
        -1,
    )
    np.testing.assert_allclose(J_camera, num_camera, rtol=1e-6, atol=1e-5)
    np.testing.assert_allclose(undistort_normalized(uv, cam), p[:, :2] / p[:, 2:], atol=1e-12)


def test_camera_refuses_skew_tilt_and_bad_counts() -> None:
    with pytest.raises(DualQuatError, match="no skew"):
        CameraIntrinsics.from_matrix([[1000, 2, 320], [0, 1000, 240], [0, 0, 1]])
    with pytest.raises(DualQuatError, match="tilted-sensor"):
        CameraIntrinsics.from_matrix(np.eye(3), np.r_[np.zeros(12), 0.1, 0.0])
    with pytest.raises(DualQuatError, match="distortion coefficients"):
        CameraIntrinsics(1, 1, 0, 0, np.zeros(3))
    with pytest.raises(DualQuatError, match="positive focal lengths"):
        CameraIntrinsics(-1, 1, 0, 0)


# -- boards ---------------------------------------------------------------------------------


def test_charuco_points_are_opencvs() -> None:
    d = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_6X6_250)
    for rows, cols in ((7, 5), (5, 8), (6, 6)):
        board = Board("charuco", rows, cols, 0.036195, 0.018256, "DICT_6X6_250")
        cb = cv2.aruco.CharucoBoard((cols, rows), 0.036195, 0.018256, d)
        np.testing.assert_allclose(board.object_points(), cb.getChessboardCorners(), atol=1e-7)


def test_grid_points_follow_opencvs_layouts() -> None:
    chess = Board("chessboard", 7, 10, 0.025).object_points()
    assert chess.shape == (54, 3)
    np.testing.assert_allclose(chess[[0, 1, 9]], [[0, 0, 0], [0.025, 0, 0], [0, 0.025, 0]])
    asym = Board("asymmetric-circles", 11, 4, spacing=0.02).object_points()
    # OpenCV's calibration sample: ((2 j + i % 2) s, i s, 0)
    expected = [((2 * j + i % 2) * 0.02, i * 0.02, 0) for i in range(11) for j in range(4)]
    np.testing.assert_allclose(asym, expected)


def test_board_files_yaml_and_json(tmp_path: Path) -> None:
    y = tmp_path / "board.yaml"
    y.write_text("type: charuco\nrows: 7\ncols: 5\nsquare: 0.036195\nmarker: 0.018256\ndictionary: 10\n")
    assert read_board(y) == Board("charuco", 7, 5, 0.036195, 0.018256, "DICT_6X6_250")
    j = tmp_path / "board.json"
    j.write_text(json.dumps({"type": "asymmetric-circles", "rows": 11, "cols": 4, "spacing": 0.02}))
    assert read_board(j) == Board("asymmetric-circles", 11, 4, spacing=0.02)
    y.write_text("type: charuco\nrows: 7\ncols: 5\nsquare: 0.036\ndictionary: DICT_6X6_250\n")
    with pytest.raises(PoseFileError, match=r"board.yaml: board file: missing field `marker` \(side of a ChArUco"):
        read_board(y)
    y.write_text("type: charuco\nrows: 7\ncols: 5\nsquare: 0.036\nmarker: 0.02\ndictionary: DICT_9X9_1\n")
    with pytest.raises(PoseFileError, match=r"board.yaml:6: unknown `dictionary` 'DICT_9X9_1'"):
        read_board(y)
    y.write_text("type: hexagons\nrows: 7\ncols: 5\n")
    with pytest.raises(PoseFileError, match=r"board.yaml:1: unknown board `type` 'hexagons'"):
        read_board(y)
    y.write_text("type: chessboard\nrows: 7\ncols: 5\nsquare: -1\n")
    with pytest.raises(PoseFileError, match=r"board.yaml:4: `square` must be a positive number"):
        read_board(y)
    with pytest.raises(PoseFileError, match=r"nothere.yaml: cannot read the file"):
        read_board(tmp_path / "nothere.yaml")


# -- intrinsics files ---------------------------------------------------------------------------


def test_opencv_calibration_yaml_written_by_filestorage(tmp_path: Path) -> None:
    path = tmp_path / "camera.yml"
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 1280)
    fs.write("image_height", 960)
    fs.write("camera_matrix", CAMERA.matrix)
    fs.write("distortion_coefficients", CAMERA.distortion.reshape(1, -1))
    fs.release()
    cam = read_intrinsics(path)
    np.testing.assert_array_equal(cam.parameters, CAMERA.parameters)
    assert (cam.width, cam.height) == (1280, 960)


def test_ros_camera_info_and_industrial_calibration_blocks(tmp_path: Path) -> None:
    ros = tmp_path / "info.yaml"
    ros.write_text(
        "image_width: 640\nimage_height: 480\ncamera_name: cam\n"
        "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [500.5, 0, 320.1, 0, 501.5, 240.2, 0, 0, 1]\n"
        "distortion_model: plumb_bob\n"
        "distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [-0.1, 0.05, 0.001, -0.002, 0.0]\n"
        "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
    )
    cam = read_intrinsics(ros)
    np.testing.assert_array_equal(cam.parameters, [500.5, 501.5, 320.1, 240.2, -0.1, 0.05, 0.001, -0.002, 0.0])
    ic = tmp_path / "ic.yaml"
    ic.write_text("intrinsics:\n  fx: 1352.02747\n  fy: 1356.14287\n  cx: 789.67065\n  cy: 627.2995\n")
    np.testing.assert_array_equal(read_intrinsics(ic).parameters, [1352.02747, 1356.14287, 789.67065, 627.2995])
    ros.write_text(ros.read_text().replace("plumb_bob", "equidistant"))
    with pytest.raises(PoseFileError, match=r"info.yaml:\d+: distortion model 'equidistant' is not supported"):
        read_intrinsics(ros)
    ic.write_text("intrinsics:\n  fx: 1352.0\n  fy: 1356.1\n  cx: 789.6\n")
    with pytest.raises(PoseFileError, match=r"ic.yaml: camera file: missing field `cy`"):
        read_intrinsics(ic)


# -- PnP ------------------------------------------------------------------------------------------


def test_pose_jacobian_matches_differences_in_the_refine_convention() -> None:
    P = CHARUCO.object_points()
    T = _pose([0.3, -0.2, 0.4], [-0.08, -0.05, 0.5])
    J = pose_jacobian(P, T, CAMERA)
    h = 1e-7
    cols = []
    for k in range(6):
        d = np.zeros(6)
        d[k] = h
        Tp, Tm = T.copy(), T.copy()
        # R -> R Exp(δω) (target frame), t -> t + δt
        Tp[:3, :3] = T[:3, :3] @ quat.as_matrix(quat.from_rotvec(d[:3]))
        Tm[:3, :3] = T[:3, :3] @ quat.as_matrix(quat.from_rotvec(-d[:3]))
        Tp[:3, 3], Tm[:3, 3] = T[:3, 3] + d[3:], T[:3, 3] - d[3:]
        cols.append(
            (project(P @ Tp[:3, :3].T + Tp[:3, 3], CAMERA) - project(P @ Tm[:3, :3].T + Tm[:3, 3], CAMERA)) / (2 * h)
        )
    np.testing.assert_allclose(J, np.stack(cols, -1), rtol=1e-5, atol=1e-3)


def test_pnp_covariance_matches_a_monte_carlo_of_pnp() -> None:
    """The Mahalanobis norm of PnP errors under the predicted covariance: chi-square, 6 dof (mean 6)."""
    P = CHARUCO.object_points()
    T = _pose([0.35, -0.25, 0.5], [-0.06, -0.07, 0.55])
    sigma = 0.5
    truth = project(P @ T[:3, :3].T + T[:3, 3], CAMERA)
    rng = np.random.default_rng(2024)
    errors = []
    for _ in range(300):
        Te = solve_pnp(P, truth + sigma * rng.standard_normal(truth.shape), CAMERA).T_camera_target
        errors.append(np.r_[quat.as_rotvec(quat.from_matrix(T[:3, :3].T @ Te[:3, :3])), Te[:3, 3] - T[:3, 3]])
    E = np.array(errors)
    cov = pnp_covariance(P, T, CAMERA, sigma)
    m2 = np.einsum("ni,ij,nj->n", E, np.linalg.inv(cov), E)
    # mean of 300 chi-square(6) draws: 6 +- 4 standard errors (sqrt(12 / 300) = 0.2)
    assert abs(m2.mean() - 6.0) < 0.8
    # each axis' spread within 20 % (4 standard errors of a standard deviation from 300 draws)
    np.testing.assert_allclose(E.std(axis=0), np.sqrt(np.diag(cov)), rtol=0.2)
    # per-point sigmas: doubling every point's sigma doubles the standard deviations
    np.testing.assert_allclose(pnp_covariance(P, T, CAMERA, np.full(len(P), 2 * sigma)), 4 * cov, rtol=1e-12)


def test_pnp_errors() -> None:
    P = CHARUCO.object_points()[:3]
    with pytest.raises(DegenerateMotionError, match="at least 4 points, got 3"):
        solve_pnp(P, np.zeros((3, 2)), CAMERA)
    with pytest.raises(DegenerateMotionError, match="do not determine the pose"):
        pnp_covariance(CHARUCO.object_points()[:4] * [1, 0, 0], _pose([0, 0, 0], [0, 0, 1]), CAMERA, 1.0)
    with pytest.raises(DualQuatError, match=r"`pixel_sigma` to be a number or to have shape \(48,\)"):
        pnp_covariance(CHARUCO.object_points(), _pose([0, 0, 0], [0, 0, 1]), CAMERA, np.ones(3))
