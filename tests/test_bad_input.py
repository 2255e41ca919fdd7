"""Bad input everywhere (issue 12, part 5): each case the issue lists, and the plain-file equivalences.

Every reader and public function gives a finite rigid transform or one DualQuatError
(PoseFileError for files) naming the file, the line and the problem; never another
exception type, never a numpy RuntimeWarning (every test here turns warnings into
errors), never a traceback from the command line without ``--debug``, nothing written
on failure.  The seeded fuzzing of every reader is in ``test_fuzz_readers.py``.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dualquat import DualQuaternion, Quaternion
from dualquat import dual_quaternion as dqm
from dualquat import io as dio
from dualquat import quaternion as qt
from dualquat.cli import _parser, main
from dualquat.errors import DualQuatError, OutOfRangeError, PoseFileError
from dualquat.handeye import calibrate, simulate
from dualquat.handeye.export import render_result

pytestmark = pytest.mark.filterwarnings("error")

EYE = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]


def write(tmp_path: Path, name: str, text: str | bytes) -> Path:
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, encoding="utf-8")
    return p


def problem(fn: Any, *args: Any, **kwargs: Any) -> str:
    with pytest.raises(PoseFileError) as info:
        fn(*args, **kwargs)
    return str(info.value)


def _matrix(name: str, values: str, dt: str = "d", rows: int = 4, cols: int = 4) -> str:
    return f"{name}: !!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n   dt: {dt}\n   data: [ {values} ]\n"


IDENTITY_DATA = "1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1."


# -- JSON ------------------------------------------------------------------------------


@pytest.mark.parametrize("depth", [1100, 100_000])
def test_json_nested_too_deep(tmp_path: Path, depth: int) -> None:
    p = write(tmp_path, "deep.json", "[" * depth + "]" * depth)
    expected = f"{p}: JSON nested too deeply to be a pose file (over about 1,000 levels)"
    assert problem(dio.read_json, p) == expected
    assert problem(dio.read_poses, p) == expected  # format detection parses it too
    assert problem(dio.read_moveit_samples, p) == expected


def test_json_huge_integers(tmp_path: Path) -> None:
    # 2**64 and beyond int64 are numbers like any other (float64 holds them): here a translation
    big = [[1, 0, 0, 2**64], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    s = dio.read_json(write(tmp_path, "a.json", json.dumps([big])))
    assert s.translations[0, 0] == 2.0**64
    # more than 4,300 digits (Python's int limit) or beyond float64: named, not a ValueError
    for text, shown in (("1" * 5000, "'11111111111111111111'... (5000 characters)"), ("1e400", "1e400")):
        p = write(tmp_path, "b.json", "[[[1, 0, 0, " + text + "], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]]")
        shown_text = shown.replace("'", "") if shown.startswith("'") else shown
        got = problem(dio.read_json, p)
        assert got.startswith(f"{p}: [0][0][3]: the number ") and got.endswith(" is beyond the float64 range")
        assert shown_text.split("...")[0] in got
    # in "times" too
    p = write(tmp_path, "c.json", json.dumps({"poses": [EYE]})[:-1] + ', "times": [' + "9" * 400 + "]}")
    assert problem(dio.read_json, p).startswith(f'{p}: ["times"][0]: the number 99999999999999999999... (400 ')


def test_json_oddities_are_named(tmp_path: Path) -> None:
    p = write(tmp_path, "a.json", json.dumps({"poses": [EYE], "times": [[1]]}))
    assert problem(dio.read_json, p) == f'{p}: ["times"][0]: not a number: a list of length 1'
    p = write(tmp_path, "b.json", json.dumps([[[1, 0, 0, "x" * 100], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]]))
    assert problem(dio.read_json, p) == f'{p}: [0][0][3]: not a number: "{"x" * 40}..."'
    p = write(tmp_path, "c.json", json.dumps({f"k{i}": 1 for i in range(50)}))
    assert problem(dio.read_json, p).endswith("(keys: 'k0', 'k1', 'k2', 'k3', 'k4', 'k5', 'k6', 'k7', 'k8', 'k9', ...)")


# -- OpenCV YAML -----------------------------------------------------------------------


def test_yaml_integers_beyond_float64(tmp_path: Path) -> None:
    big = "9" * 320
    p = write(
        tmp_path, "a.yml", "%YAML:1.0\n" + _matrix("T_0", IDENTITY_DATA.replace("0., 0., 0., 1.", f"{big}, 0., 0., 1."))
    )
    assert problem(dio.read_opencv_poses, p) == (
        f"{p}:6: '99999999999999999999'... (320 characters) in the 'd' matrix 'T_0' is beyond the float64 range"
    )
    p = write(tmp_path, "b.yml", f"%YAML:1.0\nscale: {big}\nlist: [ 1, {big} ]\n")
    assert problem(dio.read_opencv_yaml, p) == (
        f"{p}:2: '99999999999999999999'... (320 characters) in the value of 'scale' is beyond the float64 range"
    )


@pytest.mark.parametrize(
    ("dt", "value", "message"),
    [
        ("u", "300", "'300' does not fit dt 'u' (uint8: 0 .. 255) of the matrix 'T_0'"),
        ("c", "-129", "'-129' does not fit dt 'c' (int8: -128 .. 127) of the matrix 'T_0'"),
        ("w", "-1", "'-1' does not fit dt 'w' (uint16: 0 .. 65535) of the matrix 'T_0'"),
        (
            "i",
            "3000000000000",
            "'3000000000000' does not fit dt 'i' (int32: -2147483648 .. 2147483647) of the matrix 'T_0'",
        ),
        ("i", "3e12", "not an integer in the 'i' matrix 'T_0': '3e12'"),
        ("f", "1e39", "'1e39' is beyond the range of dt 'f' (float32) of the matrix 'T_0'"),
    ],
)
def test_yaml_dt_is_read_as_it_says(tmp_path: Path, dt: str, value: str, message: str) -> None:
    data = ", ".join(["1", "0", "0", value, "0", "1", "0", "0", "0", "0", "1", "0", "0", "0", "0", "1"])
    p = write(tmp_path, "a.yml", "%YAML:1.0\n" + _matrix("T_0", data, dt))
    assert problem(dio.read_opencv_poses, p) == f"{p}:6: {message}"


def test_yaml_dt_values_it_holds(tmp_path: Path) -> None:
    data = "1, 0, 0, 255, 0, 1, 0, 7, 0, 0, 1, 0, 0, 0, 0, 1"
    p = write(tmp_path, "a.yml", "%YAML:1.0\n" + _matrix("T_0", data, "u"))
    entries = dio.read_opencv_yaml(p)
    assert entries["T_0"].dtype == np.uint8 and entries["T_0"][0, 3] == 255
    assert dio.read_opencv_poses(p).translations.tolist() == [[255.0, 7.0, 0.0]]
    p = write(
        tmp_path,
        "b.yml",
        "%YAML:1.0\n" + _matrix("T_0", IDENTITY_DATA.replace("0., 0., 0., 1.", "0.1, 0., 0., 1.", 1), "f"),
    )
    assert dio.read_opencv_yaml(p)["T_0"].dtype == np.float32


def test_yaml_frame_count_far_beyond_the_file(tmp_path: Path) -> None:
    body = _matrix("T1_0", IDENTITY_DATA) + _matrix("T2_0", IDENTITY_DATA)
    p = write(tmp_path, "a.yml", "%YAML:1.0\nframeCount: 1000000000000000\n" + body)
    assert problem(dio.read_camodocal_pairs, p) == f"{p}: no matrix 'T1_1' (expected T1_0 .. T1_999999999999999)"
    p = write(tmp_path, "b.yml", "%YAML:1.0\nframeCount: " + "9" * 400 + "\n" + body)
    assert problem(dio.read_camodocal_pairs, p) == (
        f"{p}:2: '99999999999999999999'... (400 characters) in the value of 'frameCount' is beyond the float64 range"
    )
    p = write(
        tmp_path, "c.yml", "%YAML:1.0\n" + _matrix("T_0", IDENTITY_DATA) + _matrix("T_" + "9" * 5000, IDENTITY_DATA)
    )
    assert len(dio.read_opencv_poses(p)) == 1  # such a key is no pose index


@pytest.mark.parametrize("times", ["abc", "'1.5'", "[ 1, x ]"])
def test_yaml_times_that_are_not_numbers(tmp_path: Path, times: str) -> None:
    p = write(tmp_path, "a.yml", "%YAML:1.0\n" + _matrix("T_0", IDENTITY_DATA) + f"times: {times}\n")
    got = problem(dio.read_opencv_poses, p)
    assert re.fullmatch(
        rf"{re.escape(str(p))}:7: (times is not a list or matrix of numbers: .*|not a number: 'x')", got
    )


# -- text tables -------------------------------------------------------------------------


def test_csv_header_with_a_raw_carriage_return_stays_on_one_line(tmp_path: Path) -> None:
    p = write(tmp_path, "a.csv", b"x,y,z,q\rw,qx,qy,qz\n0,0,0,1,0,0,0\n")
    got = problem(dio.read_csv, p)
    assert "\r" not in got and "\n" not in got
    assert got.startswith(f"{p}:1: unknown column(s) 'q\\rw'; found: x, y, z, q\\rw, qx, qy, qz; accepted: ")


def test_huge_rotation_vector_names_file_and_line(tmp_path: Path) -> None:
    p = write(tmp_path, "a.csv", "x,y,z,rx,ry,rz\n0,0,0,0,0,0\n0,0,0,1e200,0,0\n")
    assert problem(dio.read_csv, p) == (
        f"{p}:3: rotation vector (rx, ry, rz) = (1e+200, 0.0, 0.0) has an angle of 1e+200 rad, beyond 1e+09 rad "
        "(float64 rounding of such an angle decides the rotation)"
    )


def test_translation_overflowing_a_unit_conversion_or_inversion(tmp_path: Path) -> None:
    p = write(tmp_path, "a.csv", "x,y,z,qw,qx,qy,qz\n0,0,0,1,0,0,0\n1e308,0,0,1,0,0,0\n")
    assert dio.read_csv(p).translations[1, 0] == 1e308  # finite, as written
    assert problem(dio.read_csv, p, to_unit="mm") == (
        f"{p}:3: the translation (1e+308, 0.0, 0.0) overflows float64 when converted from m to mm"
    )
    p = write(tmp_path, "b.csv", "x,y,z,qw,qx,qy,qz\n1.7e308,1.7e308,0,0.9238795325112867,0,0,0.3826834323650898\n")
    assert problem(dio.read_csv, p, invert=True) == (
        f"{p}:2: the translation (1.7e+308, 1.7e+308, 0.0) overflows float64 when inverted"
    )


# -- the algebra -------------------------------------------------------------------------


def test_quaternion_inverse_over_the_whole_float64_range() -> None:
    got = qt.inverse([1e308] * 4)
    np.testing.assert_allclose(got, [2.5e-309, -2.5e-309, -2.5e-309, -2.5e-309], rtol=1e-14)  # subnormal, not 0
    np.testing.assert_allclose(qt.inverse([1e-300, 0, 0, 0]), [1e300, 0, 0, 0], rtol=1e-15)
    q = np.random.default_rng(0).normal(size=(100, 4))
    np.testing.assert_allclose(qt.multiply(q, qt.inverse(q)), np.tile([1.0, 0, 0, 0], (100, 1)), atol=1e-15)
    with pytest.raises(OutOfRangeError, match=r"^The inverse of `q` at index \(1,\) overflows float64 "):
        qt.inverse([[1, 0, 0, 0], [1e-320, 0, 0, 0]])
    with pytest.raises(OutOfRangeError):
        Quaternion([0, 1e-310, 0, 0]).inverse()


def test_dual_quaternion_inverse_over_the_whole_float64_range() -> None:
    with pytest.raises(
        OutOfRangeError,
        match=r"^The inverse of `dq` overflows float64 \(largest \|component\| of `dq` there: 1e-320\)\.$",
    ):
        dqm.inverse([1e-320, 0, 0, 0, 0, 0, 0, 0])
    with pytest.raises(OutOfRangeError):  # |q'| / |q|² overflows though |q|⁻¹ does not
        dqm.inverse([1e-200, 0, 0, 0, 1e200, 0, 0, 0])
    got = dqm.inverse([1e200, 0, 0, 0, 0, 1e200, 0, 0])
    np.testing.assert_allclose(got, [1e-200, 0, 0, 0, 0, -1e-200, 0, 0], rtol=1e-15)
    dq = np.asarray(DualQuaternion.from_matrix(np.eye(4)))
    np.testing.assert_array_equal(DualQuaternion(dq).inverse(), dq)


def test_rotation_angles_beyond_what_float64_resolves() -> None:
    with pytest.raises(
        OutOfRangeError, match=r"^`rotvec` holds a rotation angle of 1\.41e\+300 rad, beyond 1e\+09 rad"
    ):
        qt.from_rotvec([1e300, 1e300, 0])
    with pytest.raises(OutOfRangeError, match=r"rotation angle of 1\.41e\+308 rad at index \(1,\)"):
        Quaternion.from_rotvec([[0, 0, 0], [1e308, 1e308, 0]])
    with pytest.raises(OutOfRangeError, match=r"^`angle` holds an angle of 1e\+300 rad"):
        qt.from_axis_angle([0, 0, 1], 1e300)
    np.testing.assert_allclose(qt.from_rotvec([1e8, 0, 0]), [np.cos(5e7), np.sin(5e7), 0, 0], atol=1e-9)


@pytest.mark.parametrize(
    "value", [[[1, 0, 0, 0], [1, 0]], [[1, 0, 0, 0], "abcd"], [[1, 0, 0, 0], [1, 0, 0, [0]]], [10**400, 0, 0, 0]]
)
def test_ragged_and_odd_arrays_are_our_error(value: Any) -> None:
    with pytest.raises(DualQuatError, match=r"^Expected `q` to be an array of real numbers, got (a ragged|dtype)"):
        Quaternion(value)
    with pytest.raises(DualQuatError):
        qt.multiply(value, [1, 0, 0, 0])


# -- hand-eye and the result file --------------------------------------------------------


def test_a_pose_of_1e308_is_refused_before_any_work(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sim = simulate("eye-in-hand", 8, seed=1)
    G = sim.T_base_gripper.copy()
    G[5, 0, 3] = 1e308
    with pytest.raises(
        OutOfRangeError, match=r"^`T_base_gripper` has a translation component of 1e\+308 at index \(5,\)"
    ):
        calibrate(G, sim.T_camera_target, "eye-in-hand")
    robot = tmp_path / "robot.csv"
    dio.write_csv(robot, dio.PoseSeries(G))
    dio.write_csv(tmp_path / "camera.csv", dio.PoseSeries(sim.T_camera_target))
    out = tmp_path / "result.json"
    code = main(["calibrate", str(robot), str(tmp_path / "camera.csv"), "--setup", "eye-in-hand", "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 3 and not out.exists()
    assert err == (
        f"dualquat calibrate: error: {robot}: `T_base_gripper` has a translation component of 1e+308 at index (5,), "
        "beyond the 1e+30 (in any length unit) that hand-eye calibration takes.\n"
    )


def test_a_result_holding_inf_is_not_written() -> None:
    data = {"X": {"translation": {"x": 1.0, "y": float("inf")}}, "residuals": {"per_pose": [{"rotation_deg": 0.1}]}}
    for name in ("r.json", "r.yaml"):
        with pytest.raises(DualQuatError, match=r"^The result holds NaN or inf at X\.translation\.y: not written\.$"):
            render_result(name, data)
    data = {"residuals": {"per_pose": [{"rotation_deg": 0.1}, {"rotation_deg": float("nan")}]}}
    with pytest.raises(DualQuatError, match=r"at residuals\.per_pose\[1\]\.rotation_deg: not written"):
        render_result("r.json", data)
    assert json.loads(render_result("r.json", {"a": [1.0, 2.0]})) == {"a": [1.0, 2.0]}


# -- the command line --------------------------------------------------------------------


def test_simulate_refuses_conflicting_noise_options(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sim"
    code = main(
        ["simulate", str(out), "--setup", "eye-in-hand", "--noise", "0.001", "0.002", "--robot-noise", "0.5", "0.5"]
    )
    err = capsys.readouterr().err
    assert code == 2 and not out.exists()
    assert err.splitlines()[-1] == (
        "dualquat simulate: error: --noise sets both sides; give it or --robot-noise, not both"
    )
    assert main(["simulate", str(out), "--setup", "eye-in-hand", "--robot-noise", "0.003", "0.004"]) == 0
    truth = json.loads((out / "truth.json").read_text(encoding="utf-8"))
    assert truth["robot_noise"] == {"rotation_rad": 0.003, "translation_m": 0.004}
    assert truth["camera_noise"] == {"rotation_rad": 0.002, "translation_m": 0.005}  # the default, written


def _actions(parser: Any) -> list[tuple[str, Any]]:
    out = []
    for action in parser._actions:
        if action.__class__.__name__ == "_SubParsersAction":
            for name, sub in action.choices.items():
                out += [(f"{name} {a}", b) for a, b in _actions(sub)]
        else:
            out.append((action.dest, action))
    return out


def test_every_option_has_a_help_text() -> None:
    missing = [name for name, action in _actions(_parser()) if not action.help]
    assert missing == []


@pytest.mark.parametrize("command", ["calibrate", "convert"])
def test_format_options_list_the_formats(command: str) -> None:
    helps = {name: action.help for name, action in _actions(_parser())}
    key = f"{command} format" if command == "calibrate" else f"{command} from_format"
    for fmt in dio.FORMATS:
        assert fmt in helps[key]


# -- the same data however the file ends its lines -------------------------------------


def _plain_files(tmp_path: Path) -> dict[str, tuple[Path, Any]]:
    sim = simulate("eye-to-hand", 5, seed=2)
    times = np.arange(5) * 0.1 + 1.0
    robot = dio.PoseSeries(sim.T_base_gripper, times)
    camera = dio.PoseSeries(sim.T_camera_target)
    files: dict[str, tuple[Path, Any]] = {}
    for fmt, ext in (("csv", "csv"), ("tum", "tum"), ("json", "json"), ("opencv-yaml", "yml")):
        p = tmp_path / f"plain.{ext}"
        dio.write_poses(p, robot, fmt)
        files[fmt] = (p, dio.read_poses)
    eth = tmp_path / "plain_eth.csv"
    eth.write_text((tmp_path / "plain.tum").read_text().split("\n", 1)[1].replace(" ", ", "), encoding="utf-8")
    files["eth"] = (eth, lambda p: dio.read_poses(p, "eth"))
    for fmt, ext in (("moveit", "json"), ("camodocal", "yml")):
        p = tmp_path / f"pairs.{ext}"
        dio.write_pose_pairs(p, robot, camera, fmt)
        files[fmt] = (p, dio.read_pose_pairs)
    return files


@pytest.mark.parametrize("variant", ["bom", "crlf", "bom+crlf", "trailing empty line", "trailing blank lines"])
def test_bom_windows_line_endings_and_trailing_lines_read_the_same(tmp_path: Path, variant: str) -> None:
    for fmt, (plain, read) in _plain_files(tmp_path).items():
        text = plain.read_bytes()
        if "crlf" in variant:
            text = text.replace(b"\n", b"\r\n")
        if "bom" in variant:
            text = b"\xef\xbb\xbf" + text
        if variant == "trailing empty line":
            text = text + b"\n"
        if variant == "trailing blank lines":
            text = text + b"  \n\t\n\n"
        other = plain.with_name(f"variant{plain.suffix}")
        other.write_bytes(text)
        want, got = read(plain), read(other)
        for w, g in zip(
            want if isinstance(want, tuple) else (want,), got if isinstance(got, tuple) else (got,), strict=True
        ):
            np.testing.assert_array_equal(g.poses, w.poses, err_msg=f"{fmt} {variant}")
            assert (g.times is None) == (w.times is None), fmt
            if w.times is not None:
                np.testing.assert_array_equal(g.times, w.times)


def test_dual_quaternion_normalize_at_any_scale() -> None:
    dq = np.asarray(DualQuaternion.from_matrix(np.array([[0, -1, 0, 1], [1, 0, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1.0]])))
    for scale in (1e-300, 1e-10, 1.0, 1e10, 1e300):
        np.testing.assert_allclose(dqm.normalize(dq * scale), dq, rtol=0, atol=1e-15)
    with pytest.raises(OutOfRangeError, match=r"^The unit dual quaternion of `dq` overflows float64"):
        dqm.normalize([1e-300, 0, 0, 0, 1e10, 0, 0, 0])


def test_screw_angles_beyond_what_float64_resolves() -> None:
    from dualquat import screw

    with pytest.raises(OutOfRangeError, match=r"^`twist` holds a rotation angle \|ω\| of 1e\+200 rad"):
        screw.exp([1e200, 0, 0, 0, 0, 0])
    with pytest.raises(OutOfRangeError, match=r"^`theta` holds an angle of 1e\+200 rad"):
        screw.from_screw(1e200, 0, [0, 0, 1], [0, 0, 0])
