"""``dualquat calibrate --images``, ``--pairs`` with an observation file, and ``dualquat detect``, run in-process.

Synthetic images come from the project's renderer (seeded, a small camera); the real
ChArUco set from ``../shared/data`` (skipped where absent).  Every error path: one line
on stderr and the exit code of the project's policy.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from dualquat import io as dqio
from dualquat import quaternion as quat
from dualquat.cli import main
from dualquat.handeye.images import CameraIntrinsics
from dualquat.handeye.images.scene import DEFAULT_BOARDS, simulate_views

cv2 = pytest.importorskip("cv2")
pytest.importorskip("yaml")

SMALL = CameraIntrinsics(560.0, 560.0, 321.4, 238.9, np.array([-0.12, 0.09, 4e-4, -3e-4, 0.0]), 640, 480)
DATA = next(
    (d for d in (Path(__file__).resolve().parents[2] / "shared" / "data", Path("/work/shared/data")) if d.is_dir()),
    None,
)


@pytest.fixture(scope="module")
def image_set(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object]:
    """Eight rendered views (eye-to-hand, chessboard), one blank image, files as a user has them."""
    root = tmp_path_factory.mktemp("images")
    board = DEFAULT_BOARDS[("eye-to-hand", "chessboard")]
    sv = simulate_views(
        "eye-to-hand", 8, board=board, camera=SMALL, pixel_noise=0.0, robot_noise=(1.7e-5, 5e-6), seed=21
    )
    folder = root / "shots"
    folder.mkdir()
    for k, image in enumerate(sv.render(supersample=2)):
        cv2.imwrite(str(folder / f"view_{k}.png"), image)
    cv2.imwrite(str(folder / "view_8.png"), np.full((480, 640), 100, dtype=np.uint8))
    G = np.concatenate([sv.T_base_gripper, sv.T_base_gripper[:1]])
    q = quat.from_matrix(G[:, :3, :3])
    order = [3, 0, 8, 5, 1, 7, 2, 6, 4]  # rows not in file-name order: paired by the image column
    rows = ["image,x,y,z,qw,qx,qy,qz"] + [
        ",".join([f"view_{k}.png", *(repr(float(v)) for v in (*G[k, :3, 3], *q[k]))]) for k in order
    ]
    (root / "robot.csv").write_text("\n".join(rows) + "\n")
    (root / "board.yaml").write_text(
        f"type: chessboard\nrows: {board.rows}\ncols: {board.cols}\nsquare: {board.square}\n"
    )
    fs = cv2.FileStorage(str(root / "camera.yml"), cv2.FILE_STORAGE_WRITE)
    fs.write("camera_matrix", SMALL.matrix)
    fs.write("distortion_coefficients", SMALL.distortion.reshape(1, -1))
    fs.release()
    return root, sv


def _run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_calibrate_from_images_pairs_by_the_image_column(
    image_set: tuple[Path, object], capsys: pytest.CaptureFixture[str]
) -> None:
    root, sv = image_set
    code, out, err = _run(
        capsys,
        "calibrate",
        str(root / "robot.csv"),
        "--images",
        str(root / "shots"),
        "--board",
        str(root / "board.yaml"),
        "--intrinsics",
        str(root / "camera.yml"),
        "--setup",
        "eye-to-hand",
        "-o",
        str(root / "result.json"),
        "--report",
        str(root / "report.html"),
    )
    assert code == 0, err
    assert "method reprojection" in out
    assert "images: 9, used: 8, not used: [2]" in out  # the blank image is row 2 of the robot file
    assert "no 9 x 6 chessboard corner grid found" in out
    text = (root / "result.json").read_text()
    assert "NaN" not in text  # strict JSON: a view without a pose has null residuals
    data = json.loads(text)
    assert data["residuals"]["per_pose"][2]["rotation_deg"] is None
    X = np.array(data["X"]["matrix_row_major"])
    assert np.linalg.norm(X[:3, 3] - sv.X[:3, 3]) < 4 * data["uncertainty_1sigma"]["X"]["translation"] + 1e-4  # type: ignore[attr-defined]
    per_image = data["images"]["per_image"]
    assert [p["status"] == "used" for p in per_image] == [True, True, False, True, True, True, True, True, True]
    assert per_image[2]["reprojection_rms_px"] is None and per_image[2]["points"] == 0
    html = (root / "report.html").read_text()
    assert 'id="images"' in html and "Thumbnails of the worst views" in html


def test_detect_writes_poses_and_covariances(
    image_set: tuple[Path, object], capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    root, sv = image_set
    out_csv = tmp_path / "camera_poses.csv"
    code, out, err = _run(
        capsys,
        "detect",
        "--images",
        str(root / "shots" / "*.png"),
        "--board",
        str(root / "board.yaml"),
        "--intrinsics",
        str(root / "camera.yml"),
        "-o",
        str(out_csv),
    )
    assert code == 0, err
    assert "skipped" in err and "view_8.png: no 9 x 6 chessboard corner grid found" in err
    assert "target found in 8 of 9 images" in out
    series = dqio.read_csv(out_csv)
    assert dqio.read_image_column(out_csv) == [f"view_{k}.png" for k in range(8)]
    np.testing.assert_allclose(series.poses[:, :3, 3], sv.T_camera_target[:, :3, 3], atol=2e-3)  # type: ignore[attr-defined]
    cov = json.loads((tmp_path / "camera_poses.covariance.json").read_text())
    assert cov["components"] == ["dwx", "dwy", "dwz", "dtx", "dty", "dtz"]
    C = np.array([p["covariance"] for p in cov["poses"]])
    assert C.shape == (8, 6, 6) and np.all(np.linalg.eigvalsh(C) > 0)
    code, _, err = _run(
        capsys, "detect", "--images", str(root / "shots"), "--board", str(root / "board.yaml"), "-o", str(out_csv)
    )
    assert code == 3 and "the file exists" in err  # outputs are never replaced without --overwrite


def test_image_errors_are_one_line_with_the_policys_exit_codes(
    image_set: tuple[Path, object], capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    root, _ = image_set
    base = ["calibrate", str(root / "robot.csv"), "--images", str(root / "shots"), "--setup", "eye-to-hand"]
    code, _, err = _run(capsys, *base)
    assert code == 2 and err.strip().endswith("--board BOARD.yaml is needed to calibrate from images")
    bad_board = tmp_path / "board.yaml"
    bad_board.write_text("type: chessboard\nrows: 7\ncols: 10\n")
    code, _, err = _run(capsys, *base, "--board", str(bad_board))
    assert code == 3
    assert (
        err.strip() == f"dualquat calibrate: error: {bad_board}: board file: missing field `square` "
        "(side of a square, in the length unit of the robot poses)"
    )
    broken = tmp_path / "shots"
    broken.mkdir()
    for k in range(9):
        (broken / f"view_{k}.png").write_bytes((root / "shots" / f"view_{k}.png").read_bytes())
    (broken / "view_4.png").write_bytes(b"\x89PNG broken")
    code, _, err = _run(
        capsys,
        "calibrate",
        str(root / "robot.csv"),
        "--images",
        str(broken),
        "--board",
        str(root / "board.yaml"),
        "--setup",
        "eye-to-hand",
    )
    assert code == 3 and err.count("\n") == 1 and "view_4.png: cannot read the image" in err
    few = tmp_path / "few"
    few.mkdir()
    for k in range(9):
        src = root / "shots" / ("view_8.png" if k > 1 else f"view_{k}.png")
        (few / f"view_{k}.png").write_bytes(src.read_bytes())
    code, _, err = _run(
        capsys,
        "calibrate",
        str(root / "robot.csv"),
        "--images",
        str(few),
        "--board",
        str(root / "board.yaml"),
        "--intrinsics",
        str(root / "camera.yml"),
        "--setup",
        "eye-to-hand",
    )
    assert code == 4
    assert (
        "Only 2 of 9 images are usable views (at least 3 are needed): 7 x no 9 x 6 chessboard corner grid found" in err
    )
    robot2 = tmp_path / "robot2.csv"
    robot2.write_text(
        "\n".join(
            (root / "robot.csv").read_text().splitlines()[:1]
            + [",".join(r.split(",")[1:]) for r in (root / "robot.csv").read_text().splitlines()[1:4]]
        ).replace("image,", "")
        + "\n"
    )
    code, _, err = _run(
        capsys,
        "calibrate",
        str(robot2),
        "--images",
        str(root / "shots"),
        "--board",
        str(root / "board.yaml"),
        "--setup",
        "eye-to-hand",
    )
    assert code == 3 and "has 3 poses but 9 images were given" in err


def test_calibrate_pairs_reads_an_industrial_calibration_observation_file(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    path = None if DATA is None else DATA / "industrial_calibration_charuco" / "cal_data.yaml"
    if path is None or not path.is_file():
        pytest.skip("../shared/data/industrial_calibration_charuco not found")
    code, out, err = _run(
        capsys, "calibrate", "--pairs", str(path), "--setup", "eye-to-hand", "-o", str(tmp_path / "r.yaml")
    )
    assert code == 0, err
    # Views 3 and 11 (reprojection RMS 1.2-1.3 px, the median view 1.0 px) are good: the outlier test
    # of the pose-based start keeps them; 0 and 15 are predicted 5.6 and 8.7 px off and stay out.
    assert "images: 16, used: 14, not used: [0, 15]" in out and "intrinsics (given): fx 1352.03" in out
    code, _, err = _run(capsys, "calibrate", "--pairs", str(path), "--setup", "eye-in-hand")
    assert code == 2 and "says static_camera: true (eye-to-hand), not eye-in-hand" in err
