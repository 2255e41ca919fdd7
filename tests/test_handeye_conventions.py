"""Wrong conventions found and named (issue 12, part 3): the check, calibrate's hint, the CLI, the report."""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from dualquat import io
from dualquat._rigid import invert_rigid
from dualquat.cli import main
from dualquat.handeye import calibrate, simulate
from dualquat.handeye._poses import as_pose_dqs
from dualquat.handeye.pipeline.conventions import check_conventions

SETUPS = ["eye-in-hand", "eye-to-hand"]
OTHER = {"eye-in-hand": "eye-to-hand", "eye-to-hand": "eye-in-hand"}
NOISE = {"robot_noise": (0.001, 0.001), "camera_noise": (0.002, 0.005)}
DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


def scene(setup: str, seed: int = 3, n: int = 20) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    sim = simulate(setup, n, seed=seed, **NOISE)
    return np.array(sim.T_base_gripper), np.array(sim.T_camera_target), np.array(sim.X)


def hint_of(G: np.ndarray, C: np.ndarray, setup: str):  # type: ignore[no-untyped-def]
    return check_conventions(as_pose_dqs(G, "G"), as_pose_dqs(C, "C"), setup)


def with_mm(T: np.ndarray) -> np.ndarray:
    out = T.copy()
    out[:, :3, 3] *= 1000.0
    return out


@pytest.mark.parametrize("setup", SETUPS)
def test_data_as_given_raise_no_hint(setup: str) -> None:
    for seed in range(6):
        for n, outliers in ((6, 0.0), (20, 0.2)):
            sim = simulate(setup, n, seed=seed, outlier_fraction=outliers, **NOISE)
            assert hint_of(np.asarray(sim.T_base_gripper), np.asarray(sim.T_camera_target), setup) is None
    G, C, _ = scene(setup)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no UserWarning either
        assert calibrate(G, C, setup).convention_hint is None


@pytest.mark.parametrize(
    "name, path",
    [
        ("moveit", "moveit_eye_to_hand/pose_samples.json"),
        ("camodocal", "camodocal_eye_to_hand/TransformPairsInput.yml"),
    ],
)
def test_real_data_raise_no_hint(name: str, path: str) -> None:
    if not (DATA / path).is_file():
        pytest.skip(f"../shared/data/{path} not found")
    robot, camera = io.read_pose_pairs(DATA / path)
    assert hint_of(robot.poses, camera.poses, "eye-to-hand") is None, name


@pytest.mark.parametrize("setup", SETUPS)
@pytest.mark.parametrize("mistake", ["robot inverted", "camera inverted", "other setup"])
def test_a_wrong_convention_is_named_with_the_truth_among_the_fixes(setup: str, mistake: str) -> None:
    G, C, X = scene(setup)
    given_setup = setup
    if mistake == "robot inverted":
        G = invert_rigid(G)
    elif mistake == "camera inverted":
        C = invert_rigid(C)
    else:
        given_setup = OTHER[setup]
    with pytest.warns(UserWarning, match="the data fit far better under another convention"):
        res = calibrate(G, C, given_setup)
    hint = res.convention_hint
    assert hint is not None and hint.factor >= 10
    # The fix that undoes the mistake is among the ones named, and gives back the true X.
    undo = {
        "robot inverted": (True, False, given_setup),
        "camera inverted": (False, True, given_setup),
        "other setup": (False, False, setup),
    }[mistake]
    (fix,) = [f for f in hint.fixes if (f.invert_robot, f.invert_camera, f.setup) == undo]
    assert fix.robot_scale == 1.0
    assert np.linalg.norm(fix.X[:3, 3] - X[:3, 3]) < 0.02
    assert fix.rotation_deg < 0.5 and hint.given.rotation_deg > 5
    # Every fix named fits as well as the best one (within 2x), and the text names them all.
    text = str(hint)
    for f in hint.fixes:
        assert " ".join(f.fixes(given_setup)) in text
    # The calibration itself used the conventions as given: never switched silently.
    assert res.setup == given_setup and np.linalg.norm(res.X[:3, 3] - X[:3, 3]) > 0.02


@pytest.mark.parametrize("setup", SETUPS)
@pytest.mark.parametrize("side", ["robot", "camera"])
def test_files_in_different_units_are_named(setup: str, side: str) -> None:
    G, C, _ = scene(setup)
    if side == "robot":
        G = with_mm(G)
    else:
        C = with_mm(C)
    hint = hint_of(G, C, setup)
    assert hint is not None
    (fix,) = hint.fixes
    assert (fix.invert_robot, fix.invert_camera, fix.setup) == (False, False, setup)
    assert fix.robot_scale == (1e-3 if side == "robot" else 1e3)
    assert fix.fixes(setup) == [f"--{side}-units mm"]
    assert "millimetres" in fix.meaning(setup)


def _write(path: Path, T: np.ndarray) -> str:
    io.write_csv(path, io.PoseSeries(T), overwrite=True)
    return str(path)


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_refuses_a_poor_fit_and_names_the_option(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    G, C, _ = scene("eye-in-hand")
    robot = _write(tmp_path / "robot.csv", invert_rigid(G))
    camera = _write(tmp_path / "camera.csv", C)
    out_file = tmp_path / "r.json"
    code, out, err = _run(capsys, "calibrate", robot, camera, "--setup", "eye-in-hand", "-o", str(out_file))
    assert code == 3 and out == "" and not out_file.exists()
    assert err.count("\n") == 1 and "poor fit" in err and "with --invert-robot (" in err
    assert "add --accept-poor-fit" in err
    # The fix works; a wrongly given inversion is named as its removal.
    code, out, err = _run(capsys, "calibrate", robot, camera, "--setup", "eye-in-hand", "--invert-robot")
    assert code == 0 and "poor fit" not in out + err
    code, _, err = _run(
        capsys, "calibrate", _write(tmp_path / "g.csv", G), camera, "--setup", "eye-in-hand", "--invert-robot"
    )
    assert code == 3 and "without --invert-robot" in err
    # --accept-poor-fit writes the result of the conventions as given, and says why it is poor first.
    code, out, err = _run(
        capsys, "calibrate", robot, camera, "--setup", "eye-in-hand", "--accept-poor-fit", "-o", str(out_file)
    )
    assert code == 0 and out_file.exists()
    assert out.splitlines()[0].startswith("warning: poor fit: the data fit far better")


def test_cli_units_per_side(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    G, C, X = scene("eye-to-hand")
    robot_mm = _write(tmp_path / "robot_mm.csv", with_mm(G))
    camera = _write(tmp_path / "camera.csv", C)
    code, _, err = _run(capsys, "calibrate", robot_mm, camera, "--setup", "eye-to-hand")
    assert code == 3 and "with --robot-units mm (" in err
    code, out, _ = _run(capsys, "calibrate", robot_mm, camera, "--setup", "eye-to-hand", "--robot-units", "mm")
    assert code == 0
    t = [float(v) for v in re.search(r"translation \(x, y, z\)\s+(\S+) (\S+) (\S+) m", out).groups()]  # type: ignore[union-attr]
    assert np.linalg.norm(np.array(t) - X[:3, 3]) < 0.02
    # With --units mm the same mistake is spelled from the other side.
    code, _, err = _run(capsys, "calibrate", robot_mm, camera, "--setup", "eye-to-hand", "--units", "mm")
    assert code == 3 and "with --camera-units m (" in err


def test_report_puts_the_hint_first(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("matplotlib")
    G, C, _ = scene("eye-in-hand")
    robot = _write(tmp_path / "robot.csv", invert_rigid(G))
    camera = _write(tmp_path / "camera.csv", C)
    report = tmp_path / "r.html"
    code, _, _ = _run(
        capsys, "calibrate", robot, camera, "--setup", "eye-in-hand", "--accept-poor-fit", "--report", str(report)
    )
    assert code == 0
    html = report.read_text(encoding="utf-8")
    assert html.index("conventions look wrong") < html.index("At a glance")
    assert "--invert-robot" in html
