"""``dualquat export``: a result as ROS 2 / ROS 1 static transform publishers, a URDF joint, an easy_handeye file.

No ROS and no rosbags needed.  Every output is read back with the standard library
(``ast``, ``xml.etree``, ``shlex``) or a YAML library when one is installed, and must give
X back exactly (numbers are written with ``repr``).
"""

from __future__ import annotations

import ast
import json
import math
import re
import shlex
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dualquat import quaternion as quat
from dualquat.cli import main
from dualquat.errors import DualQuatError, PoseFileError
from dualquat.handeye import calibrate, simulate
from dualquat.handeye.export import parse_yaml, read_result, render_result, result_to_dict, to_yaml
from dualquat.io.ros import render_export, result_frames
from dualquat.io.ros.export import urdf_rpy

ROBOT, CAMERA = ("base_link", "tool0"), ("camera_link", "marker")


def _result(setup: str, unit: str = "m", frames: bool = True) -> dict[str, Any]:
    sim = simulate(setup, 12, units=unit, seed=2)
    res = calibrate(sim.T_base_gripper, sim.T_camera_target, setup)
    named = result_frames(setup, ROBOT, CAMERA) if frames else None
    return json.loads(json.dumps(result_to_dict(res, inputs=["calib.bag"], length_unit=unit, frames=named)))


@pytest.fixture(scope="module", params=["eye-in-hand", "eye-to-hand"])
def result(request: pytest.FixtureRequest) -> dict[str, Any]:
    return _result(request.param)


def _X(data: dict[str, Any]) -> np.ndarray:
    X = np.array(data["X"]["matrix_row_major"])
    if data["length_unit"] == "mm":
        X[:3, 3] /= 1000.0
    return X


def _pose(t: Any, q_xyzw: Any) -> np.ndarray:
    x, y, z, w = (float(v) for v in q_xyzw)
    T = np.eye(4)
    T[:3, :3] = quat.as_matrix([w, x, y, z])
    T[:3, 3] = [float(v) for v in t]
    return T


def _frames(data: dict[str, Any]) -> tuple[str, str]:
    return ("tool0" if data["setup"] == "eye-in-hand" else "base_link"), "camera_link"


def test_result_frames() -> None:
    assert result_frames("eye-in-hand", ROBOT, CAMERA) == {"X": ("tool0", "camera_link"), "Y": ("base_link", "marker")}
    assert result_frames("eye-to-hand", ROBOT, CAMERA) == {"X": ("base_link", "camera_link"), "Y": ("tool0", "marker")}
    with pytest.raises(DualQuatError, match=r"^Expected `setup` to be 'eye-in-hand' or 'eye-to-hand', got 'x'\.$"):
        result_frames("x", ROBOT, CAMERA)


def test_ros2_static(result: dict[str, Any]) -> None:
    text = render_export(result, "ros2-static", source="r.json")
    lines = text.splitlines()
    assert lines[0].startswith(f"# Hand-eye calibration ({result['setup']}) by dualquat ")
    command = shlex.split(next(line for line in lines if line.startswith("ros2 run")))
    assert command[:4] == ["ros2", "run", "tf2_ros", "static_transform_publisher"]
    args = dict(zip(command[4::2], command[5::2], strict=True))
    assert list(args) == ["--x", "--y", "--z", "--qx", "--qy", "--qz", "--qw", "--frame-id", "--child-frame-id"]
    assert (args["--frame-id"], args["--child-frame-id"]) == _frames(result)
    T = _pose([args[k] for k in ("--x", "--y", "--z")], [args[k] for k in ("--qx", "--qy", "--qz", "--qw")])
    np.testing.assert_allclose(T, _X(result), rtol=0, atol=1e-15)
    assert float(args["--qw"]) >= 0
    # the launch snippet is Python and passes the same arguments
    code = text[text.index("from launch import LaunchDescription") :]
    tree = ast.parse(code)
    call = next(n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "Node")
    kw = {k.arg: ast.literal_eval(k.value) for k in call.keywords}
    assert kw["package"] == "tf2_ros" and kw["executable"] == "static_transform_publisher"
    assert kw["arguments"] == command[4:]
    assert re.fullmatch(r"[a-z0-9_]+", kw["name"])


def test_ros1_static(result: dict[str, Any]) -> None:
    text = render_export(result, "ros1-static")
    lines = text.splitlines()
    tf = shlex.split(next(line for line in lines if line.startswith("rosrun tf ")))
    assert tf[:3] == ["rosrun", "tf", "static_transform_publisher"] and tf[-1] == "100"
    assert tuple(tf[10:12]) == _frames(result)
    np.testing.assert_allclose(_pose(tf[3:6], tf[6:10]), _X(result), rtol=0, atol=1e-15)
    tf2 = shlex.split(next(line for line in lines if line.startswith("rosrun tf2_ros ")))
    assert tf2[3:] == tf[3:-1]
    node = ET.fromstring(text[text.index("<node") :])
    assert (node.get("pkg"), node.get("type")) == ("tf2_ros", "static_transform_publisher")
    assert node.get("args", "").split() == tf2[3:]


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    def rot(axis: int, a: float) -> np.ndarray:
        return np.asarray(quat.as_matrix(quat.from_rotvec(np.eye(3)[axis] * a)))

    return rot(2, yaw) @ rot(1, pitch) @ rot(0, roll)


def test_urdf(result: dict[str, Any]) -> None:
    text = render_export(result, "urdf", source="r--1.json")
    assert text.startswith("<!-- Hand-eye calibration") and "r- -1.json" in text.splitlines()[0]
    joint = ET.fromstring(text)  # the comment before the element is allowed, and skipped
    assert joint.tag == "joint" and joint.get("type") == "fixed"
    parent, child = joint.find("parent"), joint.find("child")
    assert parent is not None and child is not None
    assert (parent.get("link"), child.get("link")) == _frames(result)
    origin = joint.find("origin")
    assert origin is not None
    T = np.eye(4)
    T[:3, :3] = _rpy_matrix(*(float(v) for v in origin.get("rpy", "").split()))
    T[:3, 3] = [float(v) for v in origin.get("xyz", "").split()]
    np.testing.assert_allclose(T, _X(result), rtol=0, atol=1e-15)


def test_urdf_rpy_round_trips_including_gimbal_lock() -> None:
    rng = np.random.default_rng(8)
    for rpy in [*rng.uniform(-np.pi, np.pi, (50, 3)) * [1, 0.5, 1], (0.3, np.pi / 2, 0.2), (0.1, -np.pi / 2, -1.0)]:
        R = _rpy_matrix(*rpy)
        np.testing.assert_allclose(_rpy_matrix(*urdf_rpy(R)), R, rtol=0, atol=1e-14)
    assert urdf_rpy(np.eye(3)) == (0.0, 0.0, 0.0)


def _load_yaml(text: str) -> Any:
    try:
        import yaml  # type: ignore[import-untyped]

        return yaml.safe_load(text)
    except ImportError:
        pass
    try:
        from ruamel.yaml import YAML
    except ImportError:
        pytest.skip("no YAML library installed")
    return YAML(typ="safe").load(text)


EASY_HANDEYE_PARAMETERS = [
    "eye_on_hand",
    "move_group",
    "move_group_namespace",
    "namespace",
    "robot_base_frame",
    "robot_effector_frame",
    "tracking_base_frame",
    "tracking_marker_frame",
]


def test_easy_handeye(result: dict[str, Any]) -> None:
    text = render_export(result, "easy-handeye")
    data = _load_yaml(text)
    assert list(data) == ["parameters", "transformation"]
    p, tr = data["parameters"], data["transformation"]
    assert list(p) == EASY_HANDEYE_PARAMETERS  # exactly the keyword arguments easy_handeye's loader accepts
    on_hand = result["setup"] == "eye-in-hand"
    assert p["eye_on_hand"] is on_hand
    assert p["namespace"] == ("/easy_handeye_eye_on_hand/" if on_hand else "/easy_handeye_eye_on_base/")
    assert (p["robot_base_frame"], p["robot_effector_frame"]) == ROBOT
    assert (p["tracking_base_frame"], p["tracking_marker_frame"]) == CAMERA
    assert list(tr) == ["qw", "qx", "qy", "qz", "x", "y", "z"]
    T = _pose([tr["x"], tr["y"], tr["z"]], [tr["qx"], tr["qy"], tr["qz"], tr["qw"]])
    np.testing.assert_allclose(T, _X(result), rtol=0, atol=1e-15)
    # YAML 1.1 (PyYAML, which easy_handeye uses) reads a number as a float only with a '.' in it
    for line in text.splitlines()[text.splitlines().index("transformation:") + 1 :]:
        assert re.fullmatch(r"  q?[wxyz]: -?\d+\.\d*(e[-+]\d+)?", line), line


def test_millimetres_are_written_as_metres() -> None:
    mm = _result("eye-to-hand", unit="mm")
    text = render_export(mm, "ros1-static")
    args = shlex.split(next(line for line in text.splitlines() if line.startswith("rosrun tf ")))
    X = np.array(mm["X"]["matrix_row_major"])
    np.testing.assert_allclose([float(a) for a in args[3:6]], X[:3, 3] / 1000.0, rtol=1e-15)


def test_frame_options_override_and_missing_frames(tmp_path: Path, capsys: Any) -> None:
    data = _result("eye-in-hand", frames=False)
    path = tmp_path / "r.json"
    path.write_text(json.dumps(data))
    code = main(["export", str(path), "--to", "urdf"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.endswith(
        f"error: {path} names no ROS frames for X (it was not calibrated from a bag): "
        "give --parent-frame F --child-frame F\n"
    )
    assert main(["export", str(path), "--to", "ros2-static", "--parent-frame", "/flange", "--child-frame", "cam"]) == 0
    out = capsys.readouterr().out
    assert "--frame-id flange --child-frame-id cam\n" in out
    with pytest.raises(DualQuatError, match=r"give parent_frame and child_frame \(command line: --parent-frame F"):
        render_export(data, "urdf", parent_frame="flange")
    # the options win over what the result records
    named = _result("eye-in-hand")
    assert "--frame-id tool0 --child-frame-id other\n" in render_export(named, "ros2-static", child_frame="other")


def test_cli_export_writes_files_from_json_and_yaml_results(tmp_path: Path, capsys: Any) -> None:
    data = _result("eye-to-hand")
    js, ym = tmp_path / "r.json", tmp_path / "r.yaml"
    js.write_text(render_result(js, data))
    ym.write_text(render_result(ym, data))
    out = tmp_path / "calib.launch.txt"
    assert main(["export", str(js), "--to", "ros2-static", "-o", str(out)]) == 0
    assert capsys.readouterr().out == f"wrote {out}\n"
    from_yaml = render_export(read_result(ym), "ros2-static", source=str(js))
    assert out.read_text() == from_yaml
    # an existing file only with --overwrite; never the input
    assert main(["export", str(js), "--to", "urdf", "-o", str(out)]) == 3
    assert "the file exists; replace it with overwrite=True (command line: --overwrite)" in capsys.readouterr().err
    assert main(["export", str(js), "--to", "urdf", "-o", str(out), "--overwrite"]) == 0
    assert out.read_text().startswith("<!-- Hand-eye calibration")
    assert main(["export", str(js), "--to", "urdf", "-o", str(js), "--overwrite"]) == 3
    assert "refusing to overwrite an input file" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:
        main(["export", str(js), "--to", "sdf"])
    assert exit_info.value.code == 2
    assert "argument --to: invalid choice: 'sdf'" in capsys.readouterr().err


def test_bad_result_files(tmp_path: Path, capsys: Any) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text('{"X": {"matrix_row_major": [[1, 0], [0, 1]]}, "setup": "eye-in-hand"}')
    assert main(["export", str(bad), "--to", "urdf", "--parent-frame", "a", "--child-frame", "b"]) == 3
    assert capsys.readouterr().err == (
        f"dualquat export: error: {bad}: 'X.matrix_row_major' is not a rigid 4 x 4 transform\n"
    )
    bad.write_text("[1, 2")
    assert main(["export", str(bad), "--to", "urdf"]) == 3
    assert "not valid JSON" in capsys.readouterr().err
    with pytest.raises(PoseFileError, match=r"'setup' is None; an export needs 'eye-in-hand' or 'eye-to-hand'"):
        render_export({"X": {"matrix_row_major": np.eye(4).tolist()}}, "urdf", parent_frame="a", child_frame="b")


def test_result_yaml_reads_back(result: dict[str, Any]) -> None:
    data = {
        **result,
        "extra": {"nan": math.nan, "inf": -math.inf, "none": None, "empty": {}, "list": [], "s": 'a, "b": c'},
    }
    back = parse_yaml(to_yaml(data))
    assert json.dumps(back, sort_keys=True) == json.dumps(data, sort_keys=True)
    with pytest.raises(PoseFileError, match=r"^r\.yaml:2: expected 'key: value', got 'oops'$"):
        parse_yaml("a: 1\noops\n", "r.yaml")
