"""The ``dualquat`` command, run in-process (``main([...])``) and as a subprocess.

Covered: ``calibrate`` on both shipped examples (summary, JSON / YAML result, HTML
report, X against the truth), ``convert`` round trips between every format, unit and
direction (and calibrating the converted files gives the same X), ``--pairs`` on the
real data sets in ``../shared/data``, pose files on both sides of options, every error
path with its exit code and its one-line message (a traceback only with ``--debug``),
that output paths are checked before calibrating, that nothing is written or left
behind on error and an input is never overwritten, that a closed stdout loses no file,
that the messages name the command's options, ``simulate`` (which refuses before
writing anything), and that progress goes to stderr only when stderr is a terminal.

Every check of a written file reads it with the standard library or numpy (plus
PyYAML when it is installed), not with the code that wrote it, except where the
pose-file readers are the thing compared (round trips).
"""

from __future__ import annotations

import contextlib
import io
import itertools
import json
import math
import os
import re
import shutil
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import dualquat
from dualquat import io as dqio
from dualquat.cli import main
from dualquat.errors import DegenerateMotionError, PoseFileError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
EXAMPLE_SETS = {
    # directory: (setup, --units)
    "eye_in_hand": ("eye-in-hand", "m"),
    "eye_to_hand": ("eye-to-hand", "mm"),
}
FRAMES = {"eye-in-hand": ("T_gripper_camera", "T_base_target"), "eye-to-hand": ("T_base_camera", "T_gripper_target")}

#: How close X must come to truth.json on the shipped examples: within 3 times the
#: reported 1-sigma and within these absolute bounds (measured: 0.077 deg / 3.1 mm
#: eye-in-hand, 0.057 deg / 2.2 mm eye-to-hand, about one sigma each).
TRUTH_ROT_DEG = 0.3
TRUTH_TRANS_M = 0.010

#: The reference answer of the MoveIt data (../shared/data/README.md), metres.
MOVEIT_REFERENCE_T = np.array([0.659, -0.249, 0.830])
MOVEIT_TOL_M = 0.002


def _data_dir() -> Path | None:
    for d in (Path(__file__).resolve().parents[2] / "shared" / "data", Path("/work/shared/data")):
        if d.is_dir():
            return d
    return None


DATA = _data_dir()


def _data_file(*parts: str) -> Path:
    if DATA is None or not DATA.joinpath(*parts).is_file():
        pytest.skip(f"real data {'/'.join(parts)} not found (expected in ../shared/data)")
    assert DATA is not None
    return DATA.joinpath(*parts)


# -- running the command ---------------------------------------------------------------


@dataclass
class Run:
    code: int
    out: str
    err: str

    @property
    def err_lines(self) -> list[str]:
        return self.err.splitlines()


def cli(capsys: pytest.CaptureFixture[str], *args: object) -> Run:
    """``main([...])`` in-process; argparse's own usage errors (SystemExit) give their code."""
    capsys.readouterr()
    try:
        code = main([str(a) for a in args])
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    out, err = capsys.readouterr()
    return Run(code, out, err)


def cli_quiet(*args: object) -> Run:
    """``main([...])`` in-process without capsys (for module-scoped fixtures)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in args])
    return Run(code, out.getvalue(), err.getvalue())


def _script() -> str | None:
    """The ``dualquat`` console script of this interpreter (beside it), else the one on PATH."""
    name = "dualquat.exe" if os.name == "nt" else "dualquat"
    beside = Path(sys.executable).parent / name
    if beside.is_file():
        return str(beside)
    return shutil.which("dualquat")


def cli_subprocess(*args: object, script: bool = False, cwd: Path | None = None) -> Run:
    """``python -m dualquat.cli ...`` (or the ``dualquat`` script) as a child process."""
    if script:
        exe = _script()
        if exe is None:
            pytest.skip("the dualquat console script is not on PATH")
        cmd = [exe]
    else:
        cmd = [sys.executable, "-m", "dualquat.cli"]
    proc = subprocess.run(
        [*cmd, *(str(a) for a in args)],
        capture_output=True,
        text=True,
        encoding="utf-8",
        cwd=cwd,
        stdin=subprocess.DEVNULL,
        timeout=120,
    )
    return Run(proc.returncode, proc.stdout, proc.stderr)


def listing(directory: Path) -> list[str]:
    """Every file and directory under `directory`, hidden temporary files included."""
    return sorted(p.relative_to(directory).as_posix() for p in directory.rglob("*"))


def snapshot(directory: Path) -> dict[str, bytes]:
    return {p.relative_to(directory).as_posix(): p.read_bytes() for p in directory.rglob("*") if p.is_file()}


# -- independent maths for the checks ----------------------------------------------------


def quat_to_matrix(w: float, x: float, y: float, z: float) -> np.ndarray:
    """Rotation matrix of a unit Hamilton quaternion (w, x, y, z), written out."""
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def hamilton(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return np.array(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ]
    )


def rotation_angle_deg(R: np.ndarray) -> np.ndarray:
    """Rotation angle(s) of (..., 3, 3) rotation matrices, degrees."""
    c = (np.trace(R, axis1=-2, axis2=-1) - 1) / 2
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def transform_error(A: np.ndarray, B: np.ndarray) -> tuple[float, float]:
    """(rotation angle in degrees, translation distance) between two 4 x 4 transforms."""
    return float(rotation_angle_deg(A[:3, :3].T @ B[:3, :3])), float(np.linalg.norm(A[:3, 3] - B[:3, 3]))


def read_csv_poses(path: Path) -> np.ndarray:
    """(N, 4, 4) poses of a CSV file with the header x,y,z,qw,qx,qy,qz (any order), read with numpy."""
    table = np.genfromtxt(path, delimiter=",", names=True)
    out = np.tile(np.eye(4), (table.size, 1, 1))
    for k, row in enumerate(np.atleast_1d(table)):
        out[k, :3, :3] = quat_to_matrix(row["qw"], row["qx"], row["qy"], row["qz"])
        out[k, :3, 3] = (row["x"], row["y"], row["z"])
    return out


def read_tum_poses(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(times, (N, 4, 4) poses) of a TUM file: ``t tx ty tz qx qy qz qw``, scalar last."""
    v = np.loadtxt(path, comments="#", ndmin=2)
    out = np.tile(np.eye(4), (len(v), 1, 1))
    for k, (_, x, y, z, qx, qy, qz, qw) in enumerate(v):
        out[k, :3, :3] = quat_to_matrix(qw, qx, qy, qz)
        out[k, :3, 3] = (x, y, z)
    return v[:, 0], out


def write_matrix_csv(path: Path, poses: np.ndarray) -> None:
    """A CSV file with the full-matrix header m00..m23 (no quaternions involved)."""
    names = [f"m{i}{j}" for i in range(3) for j in range(4)]
    rows = [",".join(repr(float(v)) for v in T[:3].ravel()) for T in poses]
    path.write_text(",".join(names) + "\n" + "\n".join(rows) + "\n", encoding="utf-8")


def rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rigid(R: np.ndarray, t: Any) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return T


def load_truth(name: str) -> dict[str, Any]:
    return json.loads((EXAMPLES / name / "truth.json").read_text(encoding="utf-8"))


def result_X(path: Path) -> np.ndarray:
    return np.array(json.loads(path.read_text(encoding="utf-8"))["X"]["matrix_row_major"])


# -- the report, parsed with the standard library --------------------------------------


class _Page(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.tags: list[str] = []
        self.attrs: list[tuple[str, str, str | None]] = []
        self.headings: list[str] = []
        self._in_heading = False
        self.text: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append(tag)
        self.attrs.extend((tag, k, v) for k, v in attrs)
        self._in_heading = tag in ("h1", "h2")
        if self._in_heading:
            self.headings.append("")

    def handle_endtag(self, tag: str) -> None:
        if tag in ("h1", "h2"):
            self._in_heading = False

    def handle_data(self, data: str) -> None:
        self.text.append(data)
        if self._in_heading:
            self.headings[-1] += data


def check_report(path: Path, setup: str, outliers: list[int]) -> None:
    source = path.read_text(encoding="utf-8")
    assert source.startswith("<!DOCTYPE html>")
    assert not re.search(r"https?:", source), "the report must need no network"
    page = _Page()
    page.feed(source)
    page.close()
    assert "script" not in page.tags and "link" not in page.tags and "iframe" not in page.tags
    sources = [v for tag, k, v in page.attrs if k in ("src", "href") and tag != "a"]
    images = [v for tag, k, v in page.attrs if tag == "img" and k == "src"]
    assert len(images) >= 3  # two residual charts and the 3D view at least
    assert all(v is not None and v.startswith("data:image/png;base64,") for v in sources)
    hrefs = [v for tag, k, v in page.attrs if tag == "a" and k == "href"]
    assert all(v is not None and v.startswith("#") for v in hrefs)
    for heading in ("Summary", "Per-pose residuals", "3D view", "Motion diagnostics", "Uncertainty"):
        assert heading in page.headings
    text = " ".join(page.text)
    for frame in FRAMES[setup]:
        assert frame in text
    assert "1-sigma error" in text
    assert f"poses {', '.join(map(str, outliers))}" in text or f"pose {outliers[0]}" in text


# -- the result file ---------------------------------------------------------------------

TRANSFORM_KEYS = {"frame", "meaning", "matrix_row_major", "translation", "quaternion", "dual_quaternion"}


def check_transform(entry: dict[str, Any], frame: str) -> None:
    assert TRANSFORM_KEYS <= set(entry)
    assert entry["frame"] == frame
    assert list(entry["quaternion"]) == ["qw", "qx", "qy", "qz"]
    assert list(entry["translation"]) == ["x", "y", "z"]
    assert list(entry["dual_quaternion"]) == ["rw", "rx", "ry", "rz", "dw", "dx", "dy", "dz"]
    T = np.array(entry["matrix_row_major"])
    assert T.shape == (4, 4)
    np.testing.assert_array_equal(T[3], [0, 0, 0, 1])
    q = np.array(list(entry["quaternion"].values()))
    t = np.array(list(entry["translation"].values()))
    np.testing.assert_allclose(np.linalg.norm(q), 1.0, atol=1e-12)
    np.testing.assert_allclose(quat_to_matrix(*q), T[:3, :3], atol=1e-12)
    np.testing.assert_array_equal(t, T[:3, 3])
    dq = np.array(list(entry["dual_quaternion"].values()))
    np.testing.assert_allclose(dq[:4], q, atol=0)
    np.testing.assert_allclose(dq[4:], 0.5 * hamilton(np.r_[0.0, t], q), atol=1e-12 * max(1.0, np.abs(t).max()))


def check_result(data: dict[str, Any], setup: str, unit: str, inputs: list[str], n: int, outliers: list[int]) -> None:
    x_frame, y_frame = FRAMES[setup]
    assert data["dualquat_version"] == dualquat.__version__
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\+00:00", data["created"])
    assert data["setup"] == setup
    assert data["method"] == "auto"
    assert data["length_unit"] == unit
    assert data["inputs"] == inputs
    check_transform(data["X"], x_frame)
    check_transform(data["Y"], y_frame)
    sigma = data["uncertainty_1sigma"]
    for k in ("X", "Y"):
        assert sigma[k]["rotation_deg"] > 0 and sigma[k]["translation"] > 0
    per_pose = data["residuals"]["per_pose"]
    assert [p["index"] for p in per_pose] == list(range(n))
    assert all(set(p) == {"index", "rotation_deg", "translation", "inlier"} for p in per_pose)
    assert [p["index"] for p in per_pose if not p["inlier"]] == outliers
    assert data["outliers"] == outliers
    # The top-level inlier mask: one boolean per pose, the complement of the outliers.
    assert isinstance(data["inliers"], list) and all(type(v) is bool for v in data["inliers"])
    assert data["inliers"] == [p["inlier"] for p in per_pose]
    assert data["inliers"] == [i not in outliers for i in range(n)]
    assert {"n_motions", "axis_spread", "warnings"} <= set(data["diagnostics"])


def _yaml_key_lines(text: str, data: dict[str, Any]) -> None:
    """The key lines the result's YAML must hold, with the JSON's values (the check without PyYAML)."""
    lines = text.splitlines()
    assert f'setup: "{data["setup"]}"' in lines
    assert f'dualquat_version: "{data["dualquat_version"]}"' in lines
    for key in ("X:", "Y:", "uncertainty_1sigma:", "residuals:", "diagnostics:"):
        assert key in lines
    assert f'  frame: "{data["X"]["frame"]}"' in lines
    for k, v in data["X"]["quaternion"].items():
        assert f"    {k}: {v!r}" in lines
    assert sum(line.strip().startswith("- index:") for line in lines) == len(data["residuals"]["per_pose"])


def check_yaml_like_json(text: str, data: dict[str, Any]) -> None:
    """The YAML result holds the same values as the JSON one (``created`` aside)."""
    _yaml_key_lines(text, data)
    try:
        import yaml
    except ImportError:
        return
    loaded = yaml.safe_load(text)
    a = {k: v for k, v in loaded.items() if k != "created"}
    b = {k: v for k, v in data.items() if k != "created"}
    assert a == b


# -- the shipped examples ----------------------------------------------------------------


def copy_example(name: str, dest: Path) -> tuple[Path, Path]:
    for f in ("robot_poses.csv", "camera_poses.csv", "truth.json"):
        shutil.copy(EXAMPLES / name / f, dest / f)
    return dest / "robot_poses.csv", dest / "camera_poses.csv"


def summary_block(out: str, name: str) -> dict[str, list[float]]:
    """The translation, quaternion and 1-sigma numbers of X or Y in the printed summary."""
    lines = out.splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith(f"{name} = "))
    values: dict[str, list[float]] = {}
    for line in lines[start + 1 : start + 4]:
        label, _, rest = line.strip().partition("  ")
        numbers = re.findall(r"-?\d+(?:\.\d*)?(?:e[-+]?\d+)?", rest.strip())
        values[label] = [float(v) for v in numbers]
    return values


@pytest.mark.parametrize("name", list(EXAMPLE_SETS))
def test_calibrate_example_in_process(name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    setup, unit = EXAMPLE_SETS[name]
    truth = load_truth(name)
    robot, camera = copy_example(name, tmp_path)
    before = snapshot(tmp_path)
    res = cli(
        capsys,
        "calibrate",
        robot,
        camera,
        "--setup",
        setup,
        "--units",
        unit,
        "-o",
        tmp_path / "result.json",
        "--report",
        tmp_path / "report.html",
    )
    assert res.code == 0, res.err
    assert res.err == ""  # nothing on stderr: no warnings, and no progress (not a terminal)
    x_frame, y_frame = FRAMES[setup]
    out = res.out
    assert out.startswith(f"hand-eye calibration: {setup}, method auto\n")
    n = len(read_csv_poses(robot))
    assert f"poses: {n}, inliers: {n - len(truth['outliers'])}, outliers: {truth['outliers']}" in out
    assert f"X = {x_frame} (" in out and f"Y = {y_frame} (" in out
    assert "quaternion (qw, qx, qy, qz)" in out and "translation (x, y, z)" in out
    assert f"wrote {tmp_path / 'result.json'}, {tmp_path / 'report.html'}" in out

    # The files: the inputs untouched, the result and the report new, nothing else.
    assert snapshot(tmp_path).keys() - before.keys() == {"result.json", "report.html"}
    assert all(snapshot(tmp_path)[k] == v for k, v in before.items())

    data = json.loads((tmp_path / "result.json").read_text(encoding="utf-8"))
    check_result(data, setup, unit, [str(robot), str(camera)], n, truth["outliers"])

    # The summary prints the file's numbers (6 significant digits).
    printed = summary_block(out, "X")
    t = list(data["X"]["translation"].values())
    q = list(data["X"]["quaternion"].values())
    np.testing.assert_allclose(printed["translation (x, y, z)"], t, rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(printed["quaternion (qw, qx, qy, qz)"], q, rtol=1e-5, atol=1e-9)
    sig = data["uncertainty_1sigma"]["X"]
    np.testing.assert_allclose(printed["1-sigma error"], [sig["rotation_deg"], sig["translation"]], rtol=5e-3)
    assert re.search(rf"1-sigma error +[\d.e-]+ deg, [\d.e-]+ {unit}$", out, re.MULTILINE)

    # The noise line: one rotation number (degrees) for both sides, not the poorly
    # determined camera / robot split (which the result file keeps).
    assert "estimated noise:" not in out and "camera rotation" not in out
    found = re.findall(
        r"^estimated pose noise \(per axis, robot and camera combined\): "
        rf"rotation ([\d.e+-]+) deg, translation ([\d.e+-]+) {unit}$",
        out,
        re.MULTILINE,
    )
    assert len(found) == 1, out
    noise_rot, noise_trans = (float(v) for v in found[0])
    nz = data["estimated_noise"]
    expected_rot = math.degrees(math.hypot(nz["camera_rotation_rad"], nz["robot_rotation_rad"]))
    np.testing.assert_allclose([noise_rot, noise_trans], [expected_rot, nz["translation"]], rtol=5e-3)
    # "Per axis, combined" against what the examples were simulated with (per-axis standard
    # deviations on each side): sqrt(robot^2 + camera^2), measured within 10 % of it.
    sim_rot = math.degrees(math.hypot(truth["robot_noise"]["rotation_rad"], truth["camera_noise"]["rotation_rad"]))
    m = 1000.0 if unit == "mm" else 1.0  # truth.json gives the translation noise in metres
    sim_trans = m * math.hypot(truth["robot_noise"]["translation_m"], truth["camera_noise"]["translation_m"])
    assert 0.8 <= noise_rot / sim_rot <= 1.25, (noise_rot, sim_rot)
    assert 0.8 <= noise_trans / sim_trans <= 1.25, (noise_trans, sim_trans)

    # X (and Y) within the stated tolerance of the truth.
    scale = 1000.0 if unit == "mm" else 1.0
    for key in ("X", "Y"):
        rot, trans = transform_error(np.array(data[key]["matrix_row_major"]), np.array(truth[key]["matrix_row_major"]))
        s = data["uncertainty_1sigma"][key]
        assert rot <= min(TRUTH_ROT_DEG, 3 * s["rotation_deg"]), (key, rot)
        assert trans <= min(TRUTH_TRANS_M * scale, 3 * s["translation"]), (key, trans)

    check_report(tmp_path / "report.html", setup, truth["outliers"])

    # The same calibration as YAML holds the same values.
    res = cli(capsys, "calibrate", robot, camera, "--setup", setup, "--units", unit, "-o", tmp_path / "result.yaml")
    assert res.code == 0, res.err
    check_yaml_like_json((tmp_path / "result.yaml").read_text(encoding="utf-8"), data)


@pytest.mark.parametrize(("name", "ext", "script"), [("eye_in_hand", ".yaml", False), ("eye_to_hand", ".yml", True)])
def test_calibrate_example_as_a_subprocess(name: str, ext: str, script: bool, tmp_path: Path) -> None:
    """``python -m dualquat.cli`` and the ``dualquat`` script, with relative paths from the work directory."""
    setup, unit = EXAMPLE_SETS[name]
    truth = load_truth(name)
    copy_example(name, tmp_path)
    res = cli_subprocess(
        "calibrate",
        "robot_poses.csv",
        "camera_poses.csv",
        "--setup",
        setup,
        "--units",
        unit,
        "-o",
        f"result{ext}",
        script=script,
        cwd=tmp_path,
    )
    assert res.code == 0, res.err
    assert res.err == ""
    assert f"outliers: {truth['outliers']}" in res.out
    assert f"wrote result{ext}" in res.out
    text = (tmp_path / f"result{ext}").read_text(encoding="utf-8")
    x_frame, y_frame = FRAMES[setup]
    assert f'  frame: "{x_frame}"' in text and f'  frame: "{y_frame}"' in text
    assert 'inputs: ["robot_poses.csv", "camera_poses.csv"]' in text
    try:
        import yaml
    except ImportError:
        return
    data = yaml.safe_load(text)
    n = len(read_csv_poses(tmp_path / "robot_poses.csv"))
    check_result(data, setup, unit, ["robot_poses.csv", "camera_poses.csv"], n, truth["outliers"])
    rot, trans = transform_error(np.array(data["X"]["matrix_row_major"]), np.array(truth["X"]["matrix_row_major"]))
    assert rot <= TRUTH_ROT_DEG and trans <= TRUTH_TRANS_M * (1000.0 if unit == "mm" else 1.0)


def test_version_and_help() -> None:
    res = cli_subprocess("--version")
    assert res.code == 0 and res.out.strip() == f"dualquat {dualquat.__version__}"
    if _script() is not None:
        res = cli_subprocess("--version", script=True)
        assert res.code == 0 and res.out.strip() == f"dualquat {dualquat.__version__}"
    res = cli_subprocess("calibrate", "--help")
    assert res.code == 0
    for option in ("--setup", "--pairs", "--method", "--report", "--units", "--invert-robot", "--invert-camera"):
        assert option in res.out


# -- convert: every format, unit and direction ------------------------------------------


@pytest.fixture(scope="module")
def eye_to_hand_baseline(tmp_path_factory: pytest.TempPathFactory) -> np.ndarray:
    """X of the shipped eye-to-hand example (mm), calibrated from the original CSV files."""
    d = tmp_path_factory.mktemp("baseline")
    robot, camera = copy_example("eye_to_hand", d)
    res = cli_quiet("calibrate", robot, camera, "--setup", "eye-to-hand", "--units", "mm", "-o", d / "x.json")
    assert res.code == 0, res.err
    return result_X(d / "x.json")


#: "The same X" after a round trip.  The files hold the same poses to 1e-15, but method
#: "auto" ends its iterative refinement at a tolerance: a change of 3e-16 in the poses
#: moved X by 9e-7 (measured on the TUM chain below), about 1e-3 of its 1-sigma.
SAME_X_TOL = 1e-5


def assert_same_X(A: np.ndarray, B: np.ndarray, scale: float) -> None:
    np.testing.assert_allclose(A[:3, :3], B[:3, :3], rtol=0, atol=SAME_X_TOL)
    np.testing.assert_allclose(A[:3, 3], B[:3, 3], rtol=0, atol=SAME_X_TOL * scale)


def test_convert_csv_json_yaml_csv_and_mm_to_m(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], eye_to_hand_baseline: np.ndarray
) -> None:
    robot, camera = copy_example("eye_to_hand", tmp_path)
    originals = {"robot": read_csv_poses(robot), "camera": read_csv_poses(camera)}
    for side, src in (("robot", robot), ("camera", camera)):
        steps = [
            (src, tmp_path / f"{side}_m.json", ["--units", "mm", "--to-units", "m"]),
            (tmp_path / f"{side}_m.json", tmp_path / f"{side}_m.yml", []),
            (tmp_path / f"{side}_m.yml", tmp_path / f"{side}_back.csv", ["--to-units", "mm"]),
        ]
        for a, b, extra in steps:
            res = cli(capsys, "convert", a, b, *extra)
            assert res.code == 0, res.err
            assert res.out == f"wrote {b}\n" and res.err == ""
        expected_m = originals[side].copy()
        expected_m[:, :3, 3] /= 1000.0
        matrices = np.array(json.loads((tmp_path / f"{side}_m.json").read_text(encoding="utf-8")))
        np.testing.assert_allclose(matrices, expected_m, atol=1e-12)
        assert (tmp_path / f"{side}_m.yml").read_text(encoding="utf-8").startswith("%YAML:1.0\n")
        np.testing.assert_allclose(dqio.read_poses(tmp_path / f"{side}_m.yml").poses, expected_m, atol=1e-12)
        assert (tmp_path / f"{side}_back.csv").read_text(encoding="utf-8").startswith("x,y,z,qw,qx,qy,qz\n")
        np.testing.assert_allclose(read_csv_poses(tmp_path / f"{side}_back.csv"), originals[side], atol=1e-9)

    # Calibrating the converted files (metres, OpenCV YAML) gives the same X.
    res = cli(
        capsys, "calibrate", tmp_path / "robot_m.yml", tmp_path / "camera_m.yml", "--setup", "eye-to-hand", "-o",
        tmp_path / "x_m.json",
    )  # fmt: skip
    assert res.code == 0, res.err
    X_m = result_X(tmp_path / "x_m.json")
    X_m[:3, 3] *= 1000.0
    assert_same_X(X_m, eye_to_hand_baseline, 1000.0)


def test_convert_tum_csv_json_yaml_tum(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sim = tmp_path / "sim"
    res = cli(capsys, "simulate", sim, "--setup", "eye-in-hand", "--poses", "12", "--format", "tum", "--seed", "4")
    assert res.code == 0, res.err
    chain = [".tum", ".csv", ".json", ".yaml", ".tum"]
    for side in ("robot", "camera"):
        files = [sim / f"{side}_poses.tum"] + [tmp_path / f"{side}_{k}{ext}" for k, ext in enumerate(chain[1:], 1)]
        for a, b in itertools.pairwise(files):
            res = cli(capsys, "convert", a, b)
            assert res.code == 0, res.err
        times, poses = read_tum_poses(files[0])
        np.testing.assert_array_equal(times, np.arange(12.0))
        assert files[1].read_text(encoding="utf-8").startswith("t,x,y,z,qw,qx,qy,qz\n")
        obj = json.loads(files[2].read_text(encoding="utf-8"))
        assert obj["times"] == list(times)
        np.testing.assert_allclose(np.array(obj["poses"]), poses, atol=1e-12)
        t_back, p_back = read_tum_poses(files[-1])
        np.testing.assert_array_equal(t_back, times)
        np.testing.assert_allclose(p_back, poses, atol=1e-12)
        header = files[-1].read_text(encoding="utf-8").splitlines()[0]
        assert header == "# timestamp tx ty tz qx qy qz qw"  # scalar last, as TUM defines it

    xs = []
    for k, (r, c) in enumerate(
        [(sim / "robot_poses.tum", sim / "camera_poses.tum"), (tmp_path / "robot_4.tum", tmp_path / "camera_4.tum")]
    ):
        res = cli(capsys, "calibrate", r, c, "--setup", "eye-in-hand", "-o", tmp_path / f"x{k}.json")
        assert res.code == 0, res.err
        xs.append(result_X(tmp_path / f"x{k}.json"))
    assert_same_X(xs[0], xs[1], 1.0)


def test_convert_invert_and_calibrate_with_invert_options(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], eye_to_hand_baseline: np.ndarray
) -> None:
    robot, camera = copy_example("eye_to_hand", tmp_path)
    res = cli(capsys, "convert", robot, tmp_path / "robot_inv.yml", "--invert", "--units", "mm")
    assert res.code == 0, res.err
    res = cli(capsys, "convert", camera, tmp_path / "camera_inv.json", "--invert", "--units", "mm")
    assert res.code == 0, res.err
    inv = np.array(json.loads((tmp_path / "camera_inv.json").read_text(encoding="utf-8")))
    np.testing.assert_allclose(inv @ read_csv_poses(camera), np.tile(np.eye(4), (len(inv), 1, 1)), atol=1e-9)

    # Inverting twice gives the original poses back.
    res = cli(capsys, "convert", tmp_path / "camera_inv.json", tmp_path / "camera_back.csv", "--invert")
    assert res.code == 0, res.err
    np.testing.assert_allclose(read_csv_poses(tmp_path / "camera_back.csv"), read_csv_poses(camera), atol=1e-9)

    # Without the options the inverted files give another (wrong) answer; with them, the same X.
    res = cli(
        capsys, "calibrate", tmp_path / "robot_inv.yml", tmp_path / "camera_inv.json", "--setup", "eye-to-hand",
        "--units", "mm", "--invert-robot", "--invert-camera", "-o", tmp_path / "x.json",
    )  # fmt: skip
    assert res.code == 0, res.err
    assert_same_X(result_X(tmp_path / "x.json"), eye_to_hand_baseline, 1000.0)


def test_convert_pair_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """MoveIt JSON <-> camodocal YAML, m <-> mm, --invert-robot / --invert-camera; --pairs gives the same X."""
    robot, camera = copy_example("eye_in_hand", tmp_path)
    G, C = read_csv_poses(robot), read_csv_poses(camera)
    pairs = tmp_path / "pairs.json"
    pairs.write_text(json.dumps([[g.tolist(), c.tolist()] for g, c in zip(G, C, strict=True)]), encoding="utf-8")

    res = cli(
        capsys, "convert", pairs, tmp_path / "pairs_mm.yml", "--to-units", "mm", "--invert-robot", "--invert-camera"
    )
    assert res.code == 0, res.err
    text = (tmp_path / "pairs_mm.yml").read_text(encoding="utf-8")
    assert text.startswith("%YAML:1.0\n") and f"frameCount: {len(G)}\n" in text and "T1_0:" in text and "T2_0:" in text
    res = cli(
        capsys, "convert", tmp_path / "pairs_mm.yml", tmp_path / "back.json", "--units", "mm", "--to-units", "m",
        "--invert-robot", "--invert-camera",
    )  # fmt: skip
    assert res.code == 0, res.err
    back = np.array(json.loads((tmp_path / "back.json").read_text(encoding="utf-8")))
    np.testing.assert_allclose(back[:, 0], G, atol=1e-12)
    np.testing.assert_allclose(back[:, 1], C, atol=1e-12)

    res = cli(capsys, "calibrate", "--pairs", pairs, "--setup", "eye-in-hand", "-o", tmp_path / "a.json")
    assert res.code == 0, res.err
    res = cli(
        capsys, "calibrate", "--pairs", tmp_path / "pairs_mm.yml", "--setup", "eye-in-hand", "--units", "mm",
        "--invert-robot", "--invert-camera", "-o", tmp_path / "b.json",
    )  # fmt: skip
    assert res.code == 0, res.err
    X_mm = result_X(tmp_path / "b.json")
    X_mm[:3, 3] /= 1000.0
    assert_same_X(X_mm, result_X(tmp_path / "a.json"), 1.0)
    truth = load_truth("eye_in_hand")
    assert json.loads((tmp_path / "b.json").read_text(encoding="utf-8"))["outliers"] == truth["outliers"]


# -- the real data sets ----------------------------------------------------------------


def test_moveit_pairs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _data_file("moveit_eye_to_hand", "pose_samples.json")
    res = cli(capsys, "calibrate", "--pairs", path, "--setup", "eye-to-hand", "-o", tmp_path / "x.json")
    assert res.code == 0, res.err
    assert "X = T_base_camera" in res.out
    data = json.loads((tmp_path / "x.json").read_text(encoding="utf-8"))
    assert data["inputs"] == [str(path)]
    t = np.array(data["X"]["matrix_row_major"])[:3, 3]
    assert np.abs(t - MOVEIT_REFERENCE_T).max() <= MOVEIT_TOL_M, t


def _camodocal_matrices(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """T1_i and T2_i of the camodocal file, read with a regular expression (not with dualquat)."""
    text = path.read_text(encoding="utf-8")
    found: dict[str, dict[int, np.ndarray]] = {"T1": {}, "T2": {}}
    for side, i, data in re.findall(r"^(T[12])_(\d+): !!opencv-matrix.*?data: \[(.*?)\]", text, re.M | re.S):
        found[side][int(i)] = np.array([float(v) for v in data.replace("\n", " ").split(",")]).reshape(4, 4)
    n = len(found["T1"])
    assert n == len(found["T2"]) > 0
    return np.array([found["T1"][i] for i in range(n)]), np.array([found["T2"][i] for i in range(n)])


def test_camodocal_pairs_flag_the_gross_outlier(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _data_file("camodocal_eye_to_hand", "TransformPairsInput.yml")
    res = cli(capsys, "calibrate", "--pairs", path, "--setup", "eye-to-hand", "-o", tmp_path / "auto.json")
    assert res.code == 0, res.err
    flagged = json.loads((tmp_path / "auto.json").read_text(encoding="utf-8"))["outliers"]
    assert flagged, "the data hold at least one gross outlier"
    assert f"outliers: {flagged}" in res.out

    # 1. The pose with the largest residual under the plain Daniilidis closed form is flagged.
    res = cli(
        capsys, "calibrate", "--pairs", path, "--setup", "eye-to-hand", "--method", "daniilidis", "-o",
        tmp_path / "daniilidis.json",
    )  # fmt: skip
    assert res.code == 0, res.err
    per_pose = json.loads((tmp_path / "daniilidis.json").read_text(encoding="utf-8"))["residuals"]["per_pose"]
    worst = max(per_pose, key=lambda p: p["rotation_deg"])["index"]
    assert worst in flagged

    # 2. A residual analysis of the test's own, model-free: the rotation angle of a motion is
    # the same on both sides (A = G_j G_i^-1, B = C_j C_i^-1); score each pose by the median
    # mismatch over its motions.  The worst-scoring pose is flagged.
    G, C = _camodocal_matrices(path)
    RA = G[:, None, :3, :3] @ np.swapaxes(G[None, :, :3, :3], -1, -2)
    RB = C[:, None, :3, :3] @ np.swapaxes(C[None, :, :3, :3], -1, -2)
    mismatch = np.abs(rotation_angle_deg(RA) - rotation_angle_deg(RB))
    score = np.median(mismatch, axis=1)
    assert int(np.argmax(score)) in flagged
    assert int(np.argmax(score)) == worst


# -- error paths -------------------------------------------------------------------------

HEADER = "x,y,z,qw,qx,qy,qz"
GOOD_ROW = "0.1,0.2,0.3,1,0,0,0"
IDENTITY = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]


def _one_axis_poses(d: Path) -> None:
    """Robot poses that all rotate about the base z axis, and camera poses consistent with them."""
    X = rigid(rot_z(0.3), [0.05, 0.0, 0.1])
    Y = rigid(np.eye(3), [0.5, 0.1, 0.0])
    G = np.array([rigid(rot_z(a), [0.3 + 0.1 * a, 0.05 * a * a, 0.4]) for a in np.linspace(0.0, 2.0, 8)])
    write_matrix_csv(d / "deg_robot.csv", G)
    write_matrix_csv(d / "deg_camera.csv", np.linalg.inv(X) @ np.linalg.inv(G) @ Y)


def _no_rotation_poses(d: Path) -> None:
    X = rigid(rot_z(0.3), [0.05, 0.0, 0.1])
    Y = rigid(np.eye(3), [0.5, 0.1, 0.0])
    G = np.array([rigid(np.eye(3), [0.3 + 0.1 * k, 0.02 * k * k, 0.4]) for k in range(6)])
    write_matrix_csv(d / "deg_robot.csv", G)
    write_matrix_csv(d / "deg_camera.csv", np.linalg.inv(X) @ np.linalg.inv(G) @ Y)


def _json_inputs(d: Path) -> None:
    for side in ("robot", "camera"):
        poses = read_csv_poses(d / f"{side}.csv")
        (d / f"{side}.json").write_text(json.dumps(poses.tolist()), encoding="utf-8")


def _pairs_input(d: Path) -> None:
    """pairs.json: the robot and camera poses of robot.csv and camera.csv as a MoveIt pair file."""
    G, C = read_csv_poses(d / "robot.csv"), read_csv_poses(d / "camera.csv")
    pairs = [[g.tolist(), c.tolist()] for g, c in zip(G, C, strict=True)]
    (d / "pairs.json").write_text(json.dumps(pairs), encoding="utf-8")


@dataclass
class Case:
    id: str
    args: list[str]  # "{d}" is the work directory (robot.csv and camera.csv: the eye-in-hand example)
    code: int
    message: str  # a regular expression the last stderr line must match (re.search)
    files: dict[str, str] | None = None
    setup: Callable[[Path], object] | None = None

    @property
    def param(self) -> Any:
        return pytest.param(self, id=self.id)


def _cal(robot: str = "robot.csv", camera: str = "camera.csv", *extra: str) -> list[str]:
    return ["calibrate", f"{{d}}/{robot}", f"{{d}}/{camera}", "--setup", "eye-in-hand", *extra]


E = "dualquat calibrate: error: "
CASES = [
    Case("missing file", _cal("nope.csv"), 3, E + r".*nope\.csv: cannot read the file: No such file or directory$"),
    Case(
        "malformed row",
        _cal("bad.csv"),
        3,
        E + r".*bad\.csv:3: expected 7 fields \(x, y, z, qw, qx, qy, qz\), got 6$",
        {"bad.csv": f"{HEADER}\n{GOOD_ROW}\n0.1,0.2,0.3,1,0,0\n"},
    ),
    Case(
        "not a number",
        _cal("bad.csv"),
        3,
        E + r".*bad\.csv:2: field 3 \(z\) is not a number: 'abc'$",
        {"bad.csv": f"{HEADER}\n0.1,0.2,abc,1,0,0,0\n"},
    ),
    Case(
        "NaN",
        _cal("bad.csv"),
        3,
        E + r".*bad\.csv:4: field 1 \(x\) is NaN or inf: 'nan'$",
        {"bad.csv": f"{HEADER}\n{GOOD_ROW}\n\nnan,0,0,1,0,0,0\n"},  # a blank line 3 still counts
    ),
    Case(
        "inf in JSON",
        _cal("bad.json"),
        3,
        E + r".*bad\.json: \[0\]\[1\]\[3\]: NaN or inf$",
        {"bad.json": "[[[1, 0, 0, 0], [0, 1, 0, Infinity], [0, 0, 1, 0], [0, 0, 0, 1]]]\n"},
    ),
    Case(
        "not a rotation",
        _cal("bad.csv"),
        3,
        E + r".*bad\.csv:3: the 3 x 3 block is not a rotation: det = 2",
        {"bad.csv": "x,y,z,r11,r12,r13,r21,r22,r23,r31,r32,r33\n0,0,0,1,0,0,0,1,0,0,0,1\n0,0,0,1,0,0,0,1,0,0,0,2\n"},
    ),
    Case(
        "reflection",
        _cal("bad.csv"),
        3,
        E + r".*bad\.csv:2: the 3 x 3 block is a reflection: det = -1",
        {"bad.csv": "x,y,z,r11,r12,r13,r21,r22,r23,r31,r32,r33\n0,0,0,1,0,0,0,1,0,0,0,-1\n"},
    ),
    Case(
        "not rigid (JSON bottom row)",
        _cal("bad.json"),
        3,
        E + r".*bad\.json: \[0\]: not a rigid transform: the bottom row is \(0\.0, 0\.0, 1\.0, 1\.0\)",
        {"bad.json": "[[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]]]\n"},
    ),
    Case(
        "non-unit quaternion",
        _cal("bad.csv"),
        3,
        E + r".*bad\.csv:2: quaternion \(qw, qx, qy, qz\) = \(2\.0, 0\.0, 0\.0, 0\.0\) is not unit",
        {"bad.csv": f"{HEADER}\n0,0,0,2,0,0,0\n"},
    ),
    Case(
        "zero-norm quaternion",
        _cal("bad.csv"),
        3,
        E + r".*bad\.csv:3: quaternion \(qw, qx, qy, qz\) has zero norm \(not read as the identity\)$",
        {"bad.csv": f"{HEADER}\n{GOOD_ROW}\n0.1,0.2,0.3,0,0,0,0\n"},
    ),
    Case(
        "mismatched pose counts",
        _cal("robot.csv", "short.csv"),
        3,
        E + r".*short\.csv: has 3 poses but .*robot\.csv has 20$",
        {"short.csv": f"{HEADER}\n{GOOD_ROW}\n{GOOD_ROW}\n{GOOD_ROW}\n"},
    ),
    Case(
        "empty file",
        _cal("empty.csv"),
        3,
        E + r".*empty\.csv: no poses in the file \(it is empty\)$",
        {"empty.csv": ""},
    ),
    Case(
        "header only",
        _cal("bad.csv"),
        3,
        E + r".*bad\.csv: no poses after the header on line 1$",
        {"bad.csv": HEADER + "\n"},
    ),
    Case(
        "unknown columns",
        _cal("bad.csv"),
        3,
        E + r".*bad\.csv:1: unknown column\(s\) 'foo'; found: x, y, z, foo, qx, qy, qz; accepted: ",
        {"bad.csv": "x,y,z,foo,qx,qy,qz\n0,0,0,1,0,0,0\n"},
    ),
    Case(
        "no header",
        _cal("bad.csv"),
        3,
        E + r".*bad\.csv:1: no header: the first line holds numbers",
        {"bad.csv": "0,0,0,1,0,0,0\n"},
    ),
    Case(
        "invalid JSON",
        _cal("bad.json"),
        3,
        E + r".*bad\.json:1: not valid JSON: ",
        {"bad.json": '{"poses": [1'},
    ),
    Case(
        "malformed OpenCV YAML",
        _cal("bad.yml"),
        3,
        E + r".*bad\.yml:6: the matrix 'T_0' has 2 numbers but rows x cols = 4 x 4 = 16$",
        {"bad.yml": "%YAML:1.0\nT_0: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n   data: [ 1., 2. ]\n"},
    ),
    Case(
        "unknown format",
        _cal("robot.csv", "camera.csv", "--format", "xml"),
        3,
        E + r".*robot\.csv: unknown format 'xml'; expected one of: auto, csv, tum, eth, json, opencv-yaml$",
    ),
    Case(
        "format that does not fit",
        _cal("robot.csv", "camera.csv", "--robot-format", "moveit"),
        3,
        E + r".*robot\.csv: format 'moveit' does not fit here",
    ),
    Case(
        "a pair file as one side",
        _cal("pairs.json"),
        3,
        E + r".*pairs\.json: holds pose pairs \(moveit\)",
        {"pairs.json": json.dumps([[IDENTITY, IDENTITY]])},
    ),
    Case(
        "a series file as --pairs",
        ["calibrate", "--pairs", "{d}/robot.csv", "--setup", "eye-in-hand"],
        3,
        E + r".*robot\.csv: holds one pose series \(csv\), not pairs",
    ),
    Case(
        "degenerate: one rotation axis",
        _cal("deg_robot.csv", "deg_camera.csv"),
        4,
        r"^dualquat calibrate: degenerate motions: All 28 rotating motions turn about one axis, \[0\. 0\. 1\.\] "
        r"in the gripper frame: .* Add a motion that rotates about a perpendicular axis",
        setup=_one_axis_poses,
    ),
    Case(
        "degenerate: one rotation axis, a closed form",
        _cal("deg_robot.csv", "deg_camera.csv", "--method", "tsai"),
        4,
        r"^dualquat calibrate: degenerate motions: All 28 rotating motions turn about one axis",
        setup=_one_axis_poses,
    ),
    Case(
        "degenerate: no rotation",
        _cal("deg_robot.csv", "deg_camera.csv"),
        4,
        r"^dualquat calibrate: degenerate motions: None of the 15 motions rotates",
        setup=_no_rotation_poses,
    ),
    # Outputs that cannot be written are found before calibrating (usage errors are in
    # USAGE_CASES): exit 3 with the io layer's message, nothing on stdout.
    Case(
        "-o is an input",
        _cal("robot.json", "camera.json", "-o", "{d}/robot.json"),
        3,
        E + r".*robot\.json: refusing to overwrite an input file$",
        setup=_json_inputs,
    ),
    Case(
        "-o is an input, spelled another way",
        _cal("robot.json", "camera.json", "-o", "{d}/sub/../camera.json"),
        3,
        E + r".*sub/\.\./camera\.json: refusing to overwrite an input file$",
        files={"sub/keep": ""},
        setup=_json_inputs,
    ),
    Case(
        "--report is an input",
        _cal("robot.csv", "camera.csv", "--report", "{d}/camera.csv"),
        3,
        E + r".*camera\.csv: refusing to overwrite an input file$",
    ),
    Case(
        "-o is an input of --pairs",
        ["calibrate", "--pairs", "{d}/pairs.json", "--setup", "eye-in-hand", "-o", "{d}/pairs.json"],
        3,
        E + r".*pairs\.json: refusing to overwrite an input file$",
        setup=_pairs_input,
    ),
    Case(
        "-o is a directory",
        _cal("robot.csv", "camera.csv", "-o", "{d}/dir.json"),
        3,
        E + r".*dir\.json: is a directory$",
        files={"dir.json/keep": ""},
    ),
    Case(
        "--report is a directory",
        _cal("robot.csv", "camera.csv", "-o", "{d}/result.json", "--report", "{d}/dir.html"),
        3,
        E + r".*dir\.html: is a directory$",
        files={"dir.html/keep": ""},
    ),
    # convert
    Case(
        "convert: missing input",
        ["convert", "{d}/nope.csv", "{d}/out.json"],
        3,
        r"^dualquat convert: error: .*nope\.csv: cannot read the file",
    ),
    Case(
        "convert: malformed row",
        ["convert", "{d}/bad.csv", "{d}/out.json"],
        3,
        r"^dualquat convert: error: .*bad\.csv:3: expected 7 fields",
        {"bad.csv": f"{HEADER}\n{GOOD_ROW}\n1,2\n"},
    ),
    Case(
        "convert: OUT is IN",
        ["convert", "{d}/robot.csv", "{d}/robot.csv"],
        3,
        r"^dualquat convert: error: .*robot\.csv: refusing to overwrite an input file$",
    ),
    Case(
        "convert: OUT is IN, with --overwrite",
        ["convert", "{d}/robot.csv", "{d}/sub/../robot.csv", "--overwrite"],
        3,
        r"^dualquat convert: error: .*robot\.csv: refusing to overwrite an input file$",
        files={"sub/keep": ""},
    ),
    Case(
        "convert: OUT is a symbolic link to IN, with --overwrite",
        ["convert", "{d}/robot.csv", "{d}/link.csv", "--overwrite"],
        3,
        r"^dualquat convert: error: .*link\.csv: refusing to overwrite an input file$",
        setup=lambda d: os.symlink(d / "robot.csv", d / "link.csv"),
    ),
    Case(
        "convert: OUT exists",
        ["convert", "{d}/robot.csv", "{d}/camera.csv"],
        3,
        r"^dualquat convert: error: .*camera\.csv: the file exists",
    ),
    Case(
        "convert: unknown extension",
        ["convert", "{d}/robot.csv", "{d}/out.xyz"],
        3,
        r"^dualquat convert: error: .*out\.xyz: cannot tell the format from the extension '\.xyz'",
    ),
    Case(
        "convert: unknown --to-format",
        ["convert", "{d}/robot.csv", "{d}/out.csv", "--to-format", "xml"],
        3,
        r"^dualquat convert: error: .*out\.csv: unknown format 'xml'",
    ),
    Case(
        "convert: unknown --from-format",
        ["convert", "{d}/robot.csv", "{d}/out.csv", "--from-format", "xml"],
        3,
        r"^dualquat convert: error: .*robot\.csv: unknown format 'xml'",
    ),
    Case(
        "convert: TUM needs times",
        ["convert", "{d}/robot.csv", "{d}/out.tum"],
        3,
        r"^dualquat convert: error: .*out\.tum: a TUM file needs a timestamp on every line",
    ),
    Case(
        "convert: --invert-robot on one series",
        ["convert", "{d}/robot.csv", "{d}/out.json", "--invert-robot"],
        3,
        r"^dualquat convert: error: .*apply to pair files",
    ),
    Case(
        "convert: --invert on a pair file",
        ["convert", "{d}/pairs.json", "{d}/out.yml", "--invert"],
        3,
        r"^dualquat convert: error: .*applies to single-series files",
        {"pairs.json": json.dumps([[IDENTITY, IDENTITY]])},
    ),
    Case(
        "convert: a pair file to a series format",
        ["convert", "{d}/pairs.json", "{d}/out.csv"],
        3,
        r"^dualquat convert: error: .*out\.csv: cannot tell the format from the extension '\.csv'; "
        r"pass one of: moveit, camodocal$",
        {"pairs.json": json.dumps([[IDENTITY, IDENTITY]])},
    ),
    # simulate
    Case(
        "simulate: too few poses",
        ["simulate", "{d}/sim", "--setup", "eye-in-hand", "--poses", "2"],
        3,
        r"^dualquat simulate: error: Expected `n_poses` to be at least 3, got 2\.$",
    ),
    Case(
        "simulate: outlier fraction out of range",
        ["simulate", "{d}/sim", "--setup", "eye-in-hand", "--outliers", "1.5"],
        3,
        r"^dualquat simulate: error: Expected `outlier_fraction` to be a number in \[0, 1\), got 1\.5\.$",
    ),
    Case(
        "simulate: existing files",
        ["simulate", "{d}", "--setup", "eye-in-hand", "--poses", "5"],
        3,
        r"^dualquat simulate: error: .*robot_poses\.csv: the file exists",
        setup=lambda d: shutil.copy(d / "robot.csv", d / "robot_poses.csv"),
    ),
]

USAGE_CASES = [
    Case("one pose file", ["calibrate", "{d}/robot.csv", "--setup", "eye-in-hand"], 2,
         E + r"expected ROBOT_POSES CAMERA_POSES \(or --pairs FILE\), got 1 file\(s\)$"),
    Case("three pose files", ["calibrate", "{d}/robot.csv", "{d}/camera.csv", "{d}/robot.csv", "--setup",
         "eye-in-hand"], 2,
         E + r"expected ROBOT_POSES CAMERA_POSES \(or --pairs FILE\), got 3 file\(s\)$"),
    Case("no pose file", ["calibrate", "--setup", "eye-in-hand"], 2, E + r"expected ROBOT_POSES .*got 0 file\(s\)$"),
    Case("--pairs and pose files", [*_cal(), "--pairs", "{d}/robot.csv"], 2,
         E + r"give either --pairs FILE or ROBOT_POSES CAMERA_POSES, not both$"),
    Case("unknown --setup", ["calibrate", "{d}/robot.csv", "{d}/camera.csv", "--setup", "eye-on-hand"], 2,
         E + r"argument --setup: invalid choice: 'eye-on-hand'"),
    Case("no --setup", ["calibrate", "{d}/robot.csv", "{d}/camera.csv"], 2,
         E + r"the following arguments are required: --setup$"),
    Case("unknown --method", [*_cal(), "--method", "magic"], 2, E + r"argument --method: invalid choice: 'magic'"),
    Case("unknown --units", [*_cal(), "--units", "cm"], 2, E + r"argument --units: invalid choice: 'cm'"),
    Case("three pose files, split by an option", ["calibrate", "{d}/robot.csv", "--setup", "eye-in-hand",
         "{d}/camera.csv", "{d}/robot.csv"], 2,
         E + r"expected ROBOT_POSES CAMERA_POSES \(or --pairs FILE\), got 3 file\(s\)$"),
    Case("unknown option", [*_cal(), "--frobnicate"], 2, r"^dualquat: error: unrecognized arguments: --frobnicate$"),
    Case("unknown option after a pose file given after an option", ["calibrate", "{d}/robot.csv", "--setup",
         "eye-in-hand", "{d}/camera.csv", "--frobnicate"], 2,
         r"^dualquat: error: unrecognized arguments: .*camera\.csv --frobnicate$"),
    # Output paths, checked before calibrating: nothing printed on stdout, nothing written.
    Case("-o with a bad extension", [*_cal(), "-o", "{d}/result.txt"], 2,
         E + r"the result file must end in \.json, \.yaml or \.yml, got '.*/result\.txt'$"),
    Case("-o without an extension", [*_cal(), "-o", "{d}/result"], 2,
         E + r"the result file must end in \.json, \.yaml or \.yml, got '.*/result'$"),
    Case("-o in a missing folder", [*_cal(), "-o", "{d}/nodir/result.json"], 2,
         E + r"the folder of '.*/nodir/result\.json' does not exist$"),
    Case("--report in a missing folder", [*_cal(), "-o", "{d}/result.json", "--report", "{d}/nodir/report.html"], 2,
         E + r"the folder of '.*/nodir/report\.html' does not exist$"),
    Case("-o and --report the same file", [*_cal(), "-o", "{d}/same.json", "--report", "{d}/same.json"], 2,
         E + r"-o and --report name the same file '.*/same\.json'$"),
    Case("-o and --report the same file, spelled another way",
         [*_cal(), "-o", "{d}/same.json", "--report", "{d}/sub/../same.json"], 2,
         E + r"-o and --report name the same file '.*/same\.json'$", files={"sub/keep": ""}),
    Case("-o and --report the same file through a symbolic link",
         [*_cal(), "-o", "{d}/same.json", "--report", "{d}/alias.html"], 2,
         E + r"-o and --report name the same file '.*/same\.json'$",
         setup=lambda d: os.symlink(d / "same.json", d / "alias.html")),
    Case("convert: one file", ["convert", "{d}/robot.csv"], 2,
         r"^dualquat convert: error: the following arguments are required: OUT$"),
    Case("simulate: unknown --setup", ["simulate", "{d}/sim", "--setup", "eye"], 2,
         r"^dualquat simulate: error: argument --setup: invalid choice: 'eye'"),
    Case("unknown command", ["frobnicate"], 2, r"^dualquat: error: argument COMMAND: invalid choice: 'frobnicate'"),
]  # fmt: skip


def prepare(case: Case, d: Path) -> list[str]:
    robot, camera = copy_example("eye_in_hand", d)
    robot.rename(d / "robot.csv")
    camera.rename(d / "camera.csv")
    (d / "truth.json").unlink()
    for name, text in (case.files or {}).items():
        (d / name).parent.mkdir(parents=True, exist_ok=True)
        (d / name).write_text(text, encoding="utf-8")
    if case.setup is not None:
        case.setup(d)
    return [a.replace("{d}", str(d)) for a in case.args]


@pytest.mark.parametrize("case", [c.param for c in CASES + USAGE_CASES])
def test_error_paths(case: Case, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Exit code, one line on stderr (after argparse's usage lines for exit 2), no traceback, nothing on stdout,
    nothing written."""
    args = prepare(case, tmp_path)
    before = snapshot(tmp_path)
    names = listing(tmp_path)
    res = cli(capsys, *args)
    assert res.code == case.code, res.err
    assert "Traceback" not in res.err
    lines = res.err_lines
    if case.code == 2:
        assert lines[0].startswith("usage: dualquat")
        assert all(line.startswith(" ") for line in lines[1:-1])  # continued usage lines only
    else:
        assert len(lines) == 1, res.err
    assert re.search(case.message, lines[-1]), lines[-1]
    assert res.out == ""  # no summary: every output error is found before calibrating
    # Nothing written, nothing left half-written (no temporary files), every input unchanged.
    assert listing(tmp_path) == names
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("case", [c.param for c in CASES if c.id in ("missing file", "degenerate: one rotation axis")])
def test_debug_raises_in_process(case: Case, tmp_path: Path) -> None:
    args = prepare(case, tmp_path)
    expected = DegenerateMotionError if case.code == 4 else PoseFileError
    with pytest.raises(expected):
        main([*args, "--debug"])


def test_debug_usage_error_raises_in_process(tmp_path: Path) -> None:
    args = prepare(USAGE_CASES[0], tmp_path)
    with pytest.raises(Exception, match=r"expected ROBOT_POSES CAMERA_POSES"):
        main([*args, "--debug"])


def test_errors_as_a_subprocess(tmp_path: Path) -> None:
    """One line and exit 3 without --debug; the traceback (exit 1) with it."""
    case = next(c for c in CASES if c.id == "zero-norm quaternion")
    args = prepare(case, tmp_path)
    res = cli_subprocess(*args)
    assert res.code == 3
    assert len(res.err_lines) == 1 and re.search(case.message, res.err_lines[0])
    assert res.out == ""
    res = cli_subprocess(*args, "--debug")
    assert res.code == 1
    assert "Traceback (most recent call last)" in res.err
    assert re.search(r"PoseFileError: .*bad\.csv:3: quaternion \(qw, qx, qy, qz\) has zero norm", res.err_lines[-1])


def test_a_failed_write_leaves_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A write that fails at the very end (the disk is full at fsync) leaves no result, report or temporary file,
    and prints no summary (it is printed only once every output is written)."""
    prepare(CASES[0], tmp_path)  # the good example files
    names = listing(tmp_path)

    def full(fd: int) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    for output in (
        ["-o", tmp_path / "r.json"],
        ["-o", tmp_path / "r.yaml"],
        ["--report", tmp_path / "r.html"],
        ["-o", tmp_path / "r.json", "--report", tmp_path / "r.html"],
    ):
        res = cli(
            capsys, "calibrate", tmp_path / "robot.csv", tmp_path / "camera.csv", "--setup", "eye-in-hand", *output
        )
        assert res.code == 3, res.err
        assert res.err_lines == [f"{E}{output[1]}: cannot write the file: No space left on device"], res.err
        assert res.out == ""
        assert listing(tmp_path) == names
    res = cli(capsys, "convert", tmp_path / "robot.csv", tmp_path / "robot.json")
    assert res.code == 3 and "No space left on device" in res.err
    assert listing(tmp_path) == names


@pytest.mark.parametrize("command", ["calibrate", "simulate"])
def test_a_failed_second_write_leaves_nothing(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    prepare(CASES[0], tmp_path)
    (tmp_path / "sim").mkdir()
    names = listing(tmp_path)
    real_fsync, calls = os.fsync, []

    def full_on_the_second_file(fd: int) -> None:
        calls.append(fd)
        if len(calls) == 2:
            raise OSError(28, "No space left on device")
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", full_on_the_second_file)
    if command == "calibrate":
        args: list[object] = [*_cal_args(tmp_path), "-o", tmp_path / "r.json", "--report", tmp_path / "r.html"]
    else:
        args = ["simulate", tmp_path / "sim", "--setup", "eye-in-hand", "--poses", "5"]
    res = cli(capsys, *args)
    assert res.code == 3, res.err
    assert len(res.err_lines) == 1 and res.err.endswith(": cannot write the file: No space left on device\n")
    assert res.out == ""
    assert len(calls) == 2
    assert listing(tmp_path) == names


def _cal_args(d: Path) -> list[object]:
    """``calibrate`` on the eye-in-hand example files of `prepare`."""
    return ["calibrate", d / "robot.csv", d / "camera.csv", "--setup", "eye-in-hand"]


@pytest.mark.parametrize("case", [c.param for c in CASES + USAGE_CASES if {"-o", "--report"} & set(c.args)])
def test_output_errors_are_found_before_calibrating(
    case: Case, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A bad -o or --report stops the command before the calibration starts (not after it ran)."""
    import dualquat.handeye

    calls: list[int] = []

    def calibrate_spy(*args: Any, **kwargs: Any) -> Any:
        calls.append(1)
        raise AssertionError("the calibration ran")

    monkeypatch.setattr(dualquat.handeye, "calibrate", calibrate_spy)
    args = prepare(case, tmp_path)
    res = cli(capsys, *args)
    assert res.code == case.code, res.err
    assert calls == []
    # The spy is the function the command calls: with good outputs it is reached (and its
    # unexpected exception is an internal error: one line, exit 1, the traceback with --debug).
    good = [str(a) for a in [*_cal_args(tmp_path), "-o", tmp_path / "good.json"]]
    res = cli(capsys, *good)
    assert (res.code, calls) == (1, [1])
    assert res.err == (
        "dualquat calibrate: internal error: AssertionError: the calibration ran "
        "(run again with --debug for the traceback)\n"
    )
    with pytest.raises(AssertionError, match="the calibration ran"):
        main([*good, "--debug"])
    assert calls == [1, 1]


def test_result_and_report_must_not_be_the_same_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """-o and --report naming one file (however spelled): a usage error, and an existing result is kept as it is."""
    prepare(CASES[0], tmp_path)
    (tmp_path / "sub").mkdir()
    same = tmp_path / "same.json"
    res = cli(capsys, *_cal_args(tmp_path), "-o", same)
    assert res.code == 0, res.err
    before = snapshot(tmp_path)
    for report in (same, tmp_path / "sub" / ".." / "same.json"):
        res = cli(capsys, *_cal_args(tmp_path), "-o", same, "--report", report)
        assert res.code == 2, res.err
        assert res.err_lines[0].startswith("usage: dualquat")
        assert res.err_lines[-1] == f"{E}-o and --report name the same file {str(same)!r}"
        assert res.out == ""
        assert snapshot(tmp_path) == before
    json.loads(same.read_text(encoding="utf-8"))  # still the JSON result


EXISTS = "the file exists; replace it with overwrite=True (command line: --overwrite)"


@pytest.mark.parametrize(
    ("fmt", "existing"),
    [
        ("csv", "robot_poses.csv"),
        ("csv", "camera_poses.csv"),
        ("csv", "truth.json"),
        ("tum", "camera_poses.tum"),
        ("json", "truth.json"),
    ],
)
def test_simulate_writes_nothing_when_one_file_exists(
    fmt: str, existing: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Any one of the three files present (no --overwrite): exit 3 before anything is written; then --overwrite."""
    (tmp_path / existing).write_text("keep\n", encoding="utf-8")
    before = snapshot(tmp_path)
    args = ["simulate", tmp_path, "--setup", "eye-in-hand", "--poses", "5", "--format", fmt]
    res = cli(capsys, *args)
    assert res.code == 3, res.err
    assert res.err_lines == [f"dualquat simulate: error: {tmp_path / existing}: {EXISTS}"]
    assert res.out == ""
    assert snapshot(tmp_path) == before and listing(tmp_path) == [existing]
    res = cli(capsys, *args, "--overwrite")
    assert res.code == 0, res.err
    assert listing(tmp_path) == sorted([f"robot_poses.{fmt}", f"camera_poses.{fmt}", "truth.json"])
    assert (tmp_path / existing).read_text(encoding="utf-8") != "keep\n"


PAIRS_1 = json.dumps([[IDENTITY, IDENTITY]])


@pytest.mark.parametrize(
    ("args", "files", "expected"),
    [
        pytest.param(
            ["convert", "{d}/robot.csv", "{d}/camera.csv"],
            {},
            f"camera.csv: {EXISTS}",
            id="convert: OUT exists",
        ),
        pytest.param(
            ["simulate", "{d}", "--setup", "eye-in-hand", "--poses", "5"],
            {"truth.json": "{}\n"},
            f"truth.json: {EXISTS}",
            id="simulate: a file exists",
        ),
        pytest.param(
            _cal("pairs.json"),
            {"pairs.json": PAIRS_1},
            "pairs.json: holds pose pairs (moveit); read it with read_pose_pairs (command line: --pairs FILE)",
            id="calibrate: a pair file as one side",
        ),
        pytest.param(
            _cal("pairs.json", "camera.csv", "--robot-format", "json"),
            {"pairs.json": PAIRS_1},
            "pairs.json: holds pairs of matrices (MoveIt samples); read it with read_moveit_samples or "
            "read_pose_pairs (command line: --pairs FILE)",
            id="calibrate: a pair file read as JSON",
        ),
        pytest.param(
            ["convert", "{d}/pairs.json", "{d}/out.yml", "--invert"],
            {"pairs.json": PAIRS_1},
            "`invert` (--invert) applies to single-series files; for pairs use `invert_robot` / `invert_camera` "
            "(--invert-robot / --invert-camera).",
            id="convert: --invert on a pair file",
        ),
        pytest.param(
            ["convert", "{d}/robot.csv", "{d}/out.json", "--invert-robot"],
            {},
            "`invert_robot` / `invert_camera` (--invert-robot / --invert-camera) apply to pair files; for one "
            "series use `invert` (--invert).",
            id="convert: --invert-robot on one series",
        ),
        pytest.param(
            _cal("bad.csv"),
            {"bad.csv": "0,0,0,1,0,0,0\n"},
            "for headerless files pass format='eth' (t, x, y, z, qx, qy, qz, qw comma-separated) or format='tum' "
            "(timestamp tx ty tz qx qy qz qw); command line: --format eth / --format tum",
            id="calibrate: a CSV file without a header",
        ),
    ],
)
def test_messages_name_the_command_line_options(
    args: list[str], files: dict[str, str], expected: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The io layer's advice names the Python keyword and, next to it, the option of the command that does it."""
    res = cli(capsys, *prepare(Case("", args, 3, "", files), tmp_path))
    assert res.code == 3, res.err
    assert len(res.err_lines) == 1 and res.err_lines[0].endswith(expected), res.err
    # Every option the message names is an option of this command, and every format it names exists.
    options = set(re.findall(r"(--[a-z][a-z-]*)", expected))
    assert options
    help_text = cli(capsys, args[0], "--help").out
    assert all(re.search(rf"(?<![\w-]){re.escape(o)}(?![\w-])", help_text) for o in options), (options, help_text)
    assert set(re.findall(r"--format (\w+)", expected)) <= set(dqio.SERIES_FORMATS)


def _run_with_stdout_closed(tmp_path: Path, unbuffered: bool) -> subprocess.CompletedProcess[str]:
    """``calibrate -o result.json`` with stdout a pipe whose reader is gone (as with ``| head`` or ``| true``)."""
    prepare(CASES[0], tmp_path)
    env = dict(os.environ)
    env.pop("PYTHONUNBUFFERED", None)
    if unbuffered:
        env["PYTHONUNBUFFERED"] = "1"
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        return subprocess.run(
            [sys.executable, "-m", "dualquat.cli", "calibrate", tmp_path / "robot.csv", tmp_path / "camera.csv",
             "--setup", "eye-in-hand", "-o", tmp_path / "result.json"],
            stdout=write_end, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True, env=env, timeout=120,
        )  # fmt: skip
    finally:
        os.close(write_end)


@pytest.mark.parametrize("unbuffered", [False, True], ids=["buffered", "unbuffered"])
def test_closed_stdout_still_writes_the_result(unbuffered: bool, tmp_path: Path) -> None:
    """The outputs are written before the summary is printed: a reader that went away loses no file."""
    proc = _run_with_stdout_closed(tmp_path, unbuffered)
    assert "Traceback" not in proc.stderr, proc.stderr
    data = json.loads((tmp_path / "result.json").read_text(encoding="utf-8"))
    check_result(data, "eye-in-hand", "m", [str(tmp_path / "robot.csv"), str(tmp_path / "camera.csv")], 20, [1, 18])
    assert not any(name.endswith(".tmp") for name in listing(tmp_path))


@pytest.mark.parametrize(
    "unbuffered",
    [
        pytest.param(
            False,
            id="buffered",
        ),
        pytest.param(True, id="unbuffered"),
    ],
)
def test_closed_stdout_exits_quietly(unbuffered: bool, tmp_path: Path) -> None:
    proc = _run_with_stdout_closed(tmp_path, unbuffered)
    assert (tmp_path / "result.json").is_file()
    assert (proc.returncode, proc.stderr) == (0, "")


@pytest.mark.parametrize(
    "order",
    [
        pytest.param(["{r}", "--setup", "eye-in-hand", "{c}"], id="an option between"),
        pytest.param(["{r}", "-o", "{o}", "{c}", "--setup", "eye-in-hand"], id="-o between"),
        pytest.param(["--setup", "eye-in-hand", "{r}", "--seed", "0", "{c}"], id="options before and between"),
        pytest.param(["--setup", "eye-in-hand", "-o", "{o}", "{r}", "{c}"], id="both last"),
    ],
)
def test_pose_files_on_both_sides_of_options(
    order: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``calibrate robot.csv --setup eye-in-hand camera.csv`` is ``calibrate robot.csv camera.csv --setup ...``:
    the same files in the same order (robot first), the same answer."""
    prepare(CASES[0], tmp_path)
    robot, camera = tmp_path / "robot.csv", tmp_path / "camera.csv"
    base = cli(capsys, *_cal_args(tmp_path), "-o", tmp_path / "base.json")
    assert base.code == 0, base.err
    out = tmp_path / "result.json"
    args = [a.format(r=robot, c=camera, o=out) for a in order]
    if "-o" not in args:
        args += ["-o", str(out)]
    res = cli(capsys, "calibrate", *args)
    assert res.code == 0, res.err
    assert res.err == ""
    assert res.out == base.out.replace(str(tmp_path / "base.json"), str(out))
    a, b = (json.loads(p.read_text(encoding="utf-8")) for p in (tmp_path / "base.json", out))
    assert b["inputs"] == [str(robot), str(camera)]
    assert {k: v for k, v in a.items() if k != "created"} == {k: v for k, v in b.items() if k != "created"}


def test_input_never_overwritten_by_any_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """-o and --report at every input (by its own name and through a symbolic link): refused before calibrating,
    exit 3, nothing printed, input unchanged."""
    prepare(CASES[0], tmp_path)
    _json_inputs(tmp_path)
    os.symlink(tmp_path / "robot.json", tmp_path / "alias.json")
    before = snapshot(tmp_path)
    inputs = [tmp_path / "robot.json", tmp_path / "camera.json"]
    for target in (*inputs, tmp_path / "alias.json"):
        for option in ("-o", "--report"):
            res = cli(capsys, "calibrate", *inputs, "--setup", "eye-in-hand", option, target)
            assert res.code == 3, (option, target, res.err)
            assert res.err_lines == [f"{E}{target}: refusing to overwrite an input file"], res.err
            assert res.out == ""
            assert snapshot(tmp_path) == before


# -- simulate ----------------------------------------------------------------------------


def test_simulate_writes_files_and_truth(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "new" / "dir"
    res = cli(
        capsys, "simulate", out, "--setup", "eye-to-hand", "--poses", "10", "--outliers", "0.2", "--units", "mm",
        "--seed", "5",
    )  # fmt: skip
    assert res.code == 0, res.err
    assert res.err == ""
    assert res.out == f"wrote {out / 'robot_poses.csv'}, {out / 'camera_poses.csv'}, {out / 'truth.json'}\n"
    assert listing(out) == ["camera_poses.csv", "robot_poses.csv", "truth.json"]
    truth = json.loads((out / "truth.json").read_text(encoding="utf-8"))
    assert truth["setup"] == "eye-to-hand" and truth["units"] == "mm" and truth["seed"] == 5
    assert truth["X"]["frame"] == "T_base_camera" and truth["Y"]["frame"] == "T_gripper_target"
    assert len(truth["outliers"]) == 2 and all(0 <= i < 10 for i in truth["outliers"])
    assert truth["files"] == {"T_base_gripper": "robot_poses.csv", "T_camera_target": "camera_poses.csv"}
    G, C = read_csv_poses(out / "robot_poses.csv"), read_csv_poses(out / "camera_poses.csv")
    assert G.shape == C.shape == (10, 4, 4)
    # The chain X C_i = G_i Y holds to the noise on the inliers (mm, and a few mrad).
    X, Y = np.array(truth["X"]["matrix_row_major"]), np.array(truth["Y"]["matrix_row_major"])
    inl = [i for i in range(10) if i not in truth["outliers"]]
    for i in inl:
        rot, trans = transform_error(X @ C[i], G[i] @ Y)
        assert rot < 2.0 and trans < 50.0


def test_simulate_refuses_to_overwrite_and_is_reproducible(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    for d in (a, b):
        res = cli(capsys, "simulate", d, "--setup", "eye-in-hand", "--poses", "8", "--seed", "3", "--outliers", "0.2")
        assert res.code == 0, res.err
    assert snapshot(a) == snapshot(b)  # the same seed, byte for byte

    before = snapshot(a)
    res = cli(capsys, "simulate", a, "--setup", "eye-in-hand", "--poses", "8", "--seed", "4")
    assert res.code == 3
    assert len(res.err_lines) == 1 and "the file exists" in res.err
    assert snapshot(a) == before

    res = cli(capsys, "simulate", a, "--setup", "eye-in-hand", "--poses", "8", "--seed", "4", "--overwrite")
    assert res.code == 0, res.err
    after = snapshot(a)
    assert after.keys() == before.keys()
    assert after["robot_poses.csv"] != before["robot_poses.csv"]  # another seed, another scene
    assert json.loads(after["truth.json"])["seed"] == 4
    assert not any(name.endswith(".tmp") for name in listing(a))


@pytest.mark.parametrize(
    ("name", "args"),
    [
        ("eye_in_hand", ["--setup", "eye-in-hand", "--poses", "20", "--outliers", "0.1", "--seed", "7"]),
        (
            "eye_to_hand",
            ["--setup", "eye-to-hand", "--poses", "25", "--outliers", "0.1", "--units", "mm", "--seed", "11"],
        ),
    ],
)
def test_simulate_reproduces_the_shipped_examples(
    name: str, args: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The commands docs/handeye.md gives for the examples make them again (to rounding)."""
    res = cli(capsys, "simulate", tmp_path, *args)
    assert res.code == 0, res.err
    truth, made = load_truth(name), json.loads((tmp_path / "truth.json").read_text(encoding="utf-8"))
    for k in ("X", "Y"):
        np.testing.assert_allclose(made[k].pop("matrix_row_major"), truth[k].pop("matrix_row_major"), atol=1e-9)
    assert made == truth  # setup, units, seed, noise, outliers, frames, file names
    for f in ("robot_poses.csv", "camera_poses.csv"):
        np.testing.assert_allclose(read_csv_poses(tmp_path / f), read_csv_poses(EXAMPLES / name / f), atol=1e-9)


@pytest.mark.parametrize("fmt", ["tum", "json"])
def test_simulate_formats_calibrate(fmt: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    res = cli(capsys, "simulate", tmp_path, "--setup", "eye-in-hand", "--poses", "8", "--format", fmt, "--seed", "1")
    assert res.code == 0, res.err
    assert listing(tmp_path) == sorted([f"camera_poses.{fmt}", f"robot_poses.{fmt}", "truth.json"])
    files = [tmp_path / f"robot_poses.{fmt}", tmp_path / f"camera_poses.{fmt}"]
    res = cli(capsys, "calibrate", *files, "--setup", "eye-in-hand", "--method", "daniilidis")
    assert res.code == 0, res.err


# -- progress ----------------------------------------------------------------------------


def test_no_progress_when_stderr_is_not_a_terminal(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    robot, camera = copy_example("eye_to_hand", tmp_path)
    for args in (
        ["calibrate", robot, camera, "--setup", "eye-to-hand", "--units", "mm"],
        ["simulate", tmp_path / "sim", "--setup", "eye-in-hand", "--poses", "6"],
        ["convert", robot, tmp_path / "robot.json"],
    ):
        res = cli(capsys, *args)
        assert res.code == 0, res.err
        assert res.err == ""
        assert "…" not in res.out and "sampling" not in res.out


@pytest.mark.skipif(not hasattr(os, "openpty"), reason="needs a pseudo-terminal")
def test_progress_on_stderr_when_it_is_a_terminal(tmp_path: Path) -> None:
    robot, camera = copy_example("eye_to_hand", tmp_path)
    master, slave = os.openpty()
    proc = subprocess.Popen(
        [sys.executable, "-m", "dualquat.cli", "calibrate", robot, camera, "--setup", "eye-to-hand", "--units", "mm"],
        stdout=subprocess.PIPE,
        stderr=slave,
        stdin=subprocess.DEVNULL,
    )
    os.close(slave)
    chunks = []
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:  # EIO: the child closed the terminal
            break
        if not chunk:
            break
        chunks.append(chunk)
    os.close(master)
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode == 0
    err = b"".join(chunks).decode("utf-8")
    assert "… reading pose files" in err and "… calibrating 25 poses (auto)" in err
    assert "sampling" in err
    # Each bar is redrawn in place (carriage returns); its last state is the one left on screen.
    final = {}
    for segment in re.split(r"[\r\n]+", err):
        m = re.fullmatch(r"(sampling|refining) +\[([# ]{24})\] +(\d+)%", segment.strip())
        if m:
            final[m.group(1)] = (m.group(2), int(m.group(3)))
    assert final.get("refining") == ("#" * 24, 100), final  # the refining bar ends full, at 100 %
    text = out.decode("utf-8")
    assert "…" not in text and "sampling" not in text
    assert text.startswith("hand-eye calibration: eye-to-hand")


def test_calibrate_streams_with_an_estimated_time_offset(tmp_path: Path) -> None:
    # Robot at 500 Hz and camera at 20 Hz on clocks 120 ms apart, written as TUM files:
    # --time-offset auto pairs them by time and reports the offset it found.
    from dualquat.handeye.streams import simulate_streams
    from dualquat.io import write_tum

    sim = simulate_streams("eye-in-hand", duration=30.0, time_offset=0.120, seed=3)
    robot, camera = tmp_path / "robot.tum", tmp_path / "camera.tum"
    write_tum(robot, sim.robot)
    write_tum(camera, sim.camera)
    out = tmp_path / "result.json"
    args = [str(robot), str(camera), "--setup", "eye-in-hand", "--time-offset", "auto", "-o", str(out)]
    assert main(["calibrate", *args]) == 0
    data = json.loads(out.read_text())
    # The library's stream tests bound the offset error by 2 ms; the sigma is reported.
    assert abs(data["time_offset"]["seconds"] - 0.120) < 0.002
    assert 0 < data["time_offset"]["sigma_seconds"] < 0.002
    X = np.array(data["X"]["matrix_row_major"])
    assert np.linalg.norm(X[:3, 3] - sim.X[:3, 3]) < 0.005  # 5 mm: a few X_sigma of this scene
    # A given offset is used as it is (sigma 0), and a bad value is a usage error.
    assert main(["calibrate", *args[:-4], "--time-offset", "0.120", "-o", str(tmp_path / "given.json")]) == 0
    given = json.loads((tmp_path / "given.json").read_text())["time_offset"]
    assert given["seconds"] == 0.120 and given["sigma_seconds"] == 0.0
    assert main(["calibrate", *args[:-4], "--time-offset", "soon"]) == 2


def test_calibrate_streams_with_a_report(tmp_path: Path) -> None:
    # The report of a stream calibration shows the pairs the calibration used, one per camera sample paired.
    from dualquat.handeye.streams.simulation import simulate_streams
    from dualquat.io import write_tum

    sim = simulate_streams("eye-in-hand", duration=10.0, seed=3)
    robot, camera = tmp_path / "robot.tum", tmp_path / "camera.tum"
    write_tum(robot, sim.robot)
    write_tum(camera, sim.camera)
    report, out = tmp_path / "report.html", tmp_path / "r.json"
    args = [str(robot), str(camera), "--setup", "eye-in-hand", "--time-offset", "0", "--report", str(report)]
    assert main(["calibrate", *args, "-o", str(out)]) == 0
    n = len(json.loads(out.read_text())["inliers"])
    assert n == len(sim.camera)  # every camera sample has a robot pose here
    assert f"· {n} poses ·" in report.read_text(encoding="utf-8")
