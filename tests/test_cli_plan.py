"""``dualquat plan``: the pose planner's command, run in-process (``main([...])``).

Covered: a plan from a candidate file (the printed table is the library's plan, the
pose file holds the chosen candidates in order, the HTML page is self-contained and
draws the poses), candidates generated around the target (eye-in-hand) and in the
camera's view (eye-to-hand) with the visibility check, the noise and a guess taken
from recorded poses, ``--tolerance`` with units and the "needed" line, values that
start with "-" (``--roll -30,30``), millimetres, and every error path with its exit
code and one-line message, with nothing written.

Files written by the command are read back with the standard library or numpy.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

from dualquat import io as dqio
from dualquat.cli import main
from dualquat.handeye import calibrate, plan_poses, simulate
from dualquat.handeye.planning import Visibility, around_target, in_camera_view

ROBOT, CAMERA = (0.001, 0.001), (0.002, 0.005)
NOISE_ARGS = ["--robot-noise", "0.001", "0.001", "--camera-noise", "0.002", "0.005"]


@dataclass
class Run:
    code: int
    out: str
    err: str


def cli(capsys: pytest.CaptureFixture[str], *args: object) -> Run:
    capsys.readouterr()
    try:
        code = main([str(a) for a in args])
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    out, err = capsys.readouterr()
    return Run(code, out, err)


def write(path: Path, poses: np.ndarray, unit: str = "m") -> Path:
    dqio.write_poses(path, dqio.PoseSeries(np.asarray(poses), None, None, "memory", unit), overwrite=True)
    return path


def read_csv_poses(path: Path) -> np.ndarray:
    """Poses of a CSV with columns x, y, z, qw, qx, qy, qz, read with numpy only."""
    header = path.read_text().splitlines()[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    col = {name: data[:, k] for k, name in enumerate(header)}
    w, x, y, z = col["qw"], col["qx"], col["qy"], col["qz"]
    R = np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )
    T = np.tile(np.eye(4), (len(data), 1, 1))
    T[:, :3, :3], T[:, :3, 3] = R, np.stack([col["x"], col["y"], col["z"]], -1)
    return T


@pytest.fixture
def files(tmp_path: Path) -> dict[str, Path]:
    sim = simulate("eye-in-hand", 300, seed=2)
    rec = simulate(
        "eye-in-hand",
        robot_noise=ROBOT,
        camera_noise=CAMERA,
        X=sim.X,
        Y=sim.Y,
        stations=sim.T_base_gripper_true[:6],
        seed=3,
    )
    return {
        "candidates": write(tmp_path / "candidates.csv", sim.T_base_gripper_true),
        "x": write(tmp_path / "x.csv", sim.X[None]),
        "y": write(tmp_path / "y.csv", sim.Y[None]),
        "robot": write(tmp_path / "robot.csv", rec.T_base_gripper),
        "camera": write(tmp_path / "camera.csv", rec.T_camera_target),
    }


def table_rows(out: str) -> list[tuple[int, int, str]]:
    """(step, candidate, rest of the line) of the printed table."""
    rows = []
    for line in out.splitlines():
        m = re.fullmatch(r"\s*(\d+)\s+(\d+)\s+(.*)", line)
        if m:
            rows.append((int(m[1]), int(m[2]), m[3]))
    return rows


class _Images(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.images: list[str] = []
        self.scripts = 0
        self.links: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if tag == "img":
            self.images.append(a.get("src") or "")
        if tag == "script":
            self.scripts += 1
        if tag == "link":
            self.links.append(a.get("href") or "")


def test_plan_from_a_candidate_file(files: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out, page = tmp_path / "next_poses.csv", tmp_path / "plan.html"
    res = cli(
        capsys,
        "plan", "--setup", "eye-in-hand", "--candidates", files["candidates"], "--x-guess", files["x"],
        "--y-guess", files["y"], "--poses", 8, *NOISE_ARGS, "-o", out, "--report", page,
    )  # fmt: skip
    assert res.code == 0, res.err
    sim = simulate("eye-in-hand", 300, seed=2)
    expected = plan_poses(
        sim.T_base_gripper_true, "eye-in-hand", 8, sim.X, sim.Y, robot_noise=ROBOT, camera_noise=CAMERA
    )
    rows = table_rows(res.out)
    assert [r[0] for r in rows] == list(range(1, 9))
    assert [r[1] for r in rows] == expected.indices.tolist()
    last = expected.X_sigma[-1]
    assert re.search(rf"{last.rotation_deg:.3g} deg\s+{last.translation:.3g} m", rows[-1][2])
    assert rows[0][2].split() == ["-", "-"]  # one pose does not determine X
    assert "pose plan: eye-in-hand, criterion A" in res.out
    assert "candidates: 300, with the target in view: 300" in res.out
    assert (
        "pose noise (per axis, robot and camera combined, given): rotation 0.128 deg, translation 0.0051 m" in res.out
    )
    assert res.out.strip().endswith(f"wrote {out}, {page}")
    written = read_csv_poses(out)
    np.testing.assert_allclose(written, sim.T_base_gripper_true[expected.indices], atol=1e-12)
    html = page.read_text(encoding="utf-8")
    parser = _Images()
    parser.feed(html)
    assert len(parser.images) == 2 and all(src.startswith("data:image/png;base64,") for src in parser.images)
    assert parser.scripts == 0 and parser.links == []
    assert "Poses to record, in this order" in html and "3D view" in html


def test_plan_around_the_target_with_visibility_and_recorded_poses(
    files: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """--around T_base_target; X and the noise from the recorded poses; the board must be in view."""
    out = tmp_path / "next.json"
    view = ["--intrinsics", "800,800,640,480", "--image-size", "1280,960", "--board-size", "0.2,0.15"]
    res = cli(
        capsys,
        "plan", "--setup", "eye-in-hand", "--around", files["y"], "--recorded", files["robot"], files["camera"],
        "--poses", 5, "--distance", "0.3,0.6", *view, "--board-origin", "-0.1,-0.075", "--roll", "-30,30",
        "--count", 400, "--tolerance", "0.1deg,4mm", "-o", out,
    )  # fmt: skip
    assert res.code == 0, res.err
    sim = simulate("eye-in-hand", 300, seed=2)
    robot, camera = dqio.read_poses(files["robot"]).poses, dqio.read_poses(files["camera"]).poses
    first = calibrate(robot, camera, "eye-in-hand", method="auto")
    v = Visibility(
        np.array([[800.0, 0, 640], [0, 800, 480], [0, 0, 1]]),
        (1280, 960),
        (0.2, 0.15),
        board_origin=(-0.1, -0.075),
        distance=(0.3, 0.6),
    )
    candidates = around_target(sim.Y, first.X, 400, distance=(0.3, 0.6), roll_deg=(-30, 30), visibility=v, seed=0)
    expected = plan_poses(
        candidates, "eye-in-hand", 5, None, sim.Y, recorded=(robot, camera), tolerance=(0.1, 0.004), visibility=v
    )
    assert [r[1] for r in table_rows(res.out)] == expected.indices.tolist()
    assert "estimated from the 6 recorded poses" in res.out
    assert re.search(r"recorded: \d poses, X 1-sigma [\d.]+ deg, [\d.]+ m", res.out)
    assert "tolerance 0.1 deg, 0.004 m" in res.out
    assert expected.needed is not None
    if expected.needed > 5:
        assert (
            f"needed for the tolerance: {expected.needed} poses (plan again with --poses {expected.needed}" in res.out
        )
    else:
        assert f"needed for the tolerance: the first {expected.needed} of these poses" in res.out
    import json

    matrices = np.array(json.loads(out.read_text()))
    np.testing.assert_allclose(matrices, candidates[expected.indices], atol=1e-12)


def test_plan_in_the_camera_view_in_millimetres(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sim = simulate("eye-to-hand", 5, seed=4, units="mm")
    camera, target = (
        write(tmp_path / "camera.csv", sim.X[None], "mm"),
        write(tmp_path / "target.csv", sim.Y[None], "mm"),
    )
    res = cli(
        capsys,
        "plan", "--setup", "eye-to-hand", "--around", camera, "--y-guess", target, "--poses", 6, "--units", "mm",
        "--distance", "800,1400", "--count", 500, "--criterion", "D", *NOISE_ARGS, "--tolerance", "0.2deg,0.5cm",
    )  # fmt: skip
    assert res.code == 0, res.err
    candidates = in_camera_view(sim.X, sim.Y, 500, distance=(800, 1400), seed=0)
    expected = plan_poses(
        candidates, "eye-to-hand", 6, sim.X, sim.Y, robot_noise=(0.001, 1.0), camera_noise=(0.002, 5.0),
        criterion="D", tolerance=(0.2, 5.0),
    )  # fmt: skip
    assert [r[1] for r in table_rows(res.out)] == expected.indices.tolist()
    assert "translation 5.1 mm" in res.out and "tolerance 0.2 deg, 5 mm" in res.out
    last = expected.X_sigma[-1]
    assert re.search(rf"{last.translation:.3g} mm$", table_rows(res.out)[-1][2])


def test_tolerance_units(files: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    base = ["plan", "--setup", "eye-in-hand", "--candidates", files["candidates"], "--x-guess", files["x"]]
    base += ["--y-guess", files["y"], "--poses", 3, *NOISE_ARGS]
    for text, shown in (("1.5mrad,0.002m", "0.0859 deg, 0.002 m"), ("0.001rad,3mm", "0.0573 deg, 0.003 m")):
        res = cli(capsys, *base, "--tolerance", text)
        assert res.code == 0, res.err
        assert f"tolerance {shown}" in res.out
    assert math.isclose(0.0015 * 180 / math.pi, 0.0859, rel_tol=1e-3)


@dataclass
class Case:
    id: str
    args: list[str]
    code: int
    message: str


BASE = ["plan", "--setup", "eye-in-hand", "--candidates", "{candidates}", "--x-guess", "{x}", "--y-guess", "{y}"]
CASES = [
    Case("no noise", [*BASE, "--poses", "5"], 2, r"give --robot-noise and --camera-noise, or --recorded ROBOT CAMERA"),
    Case("one noise", [*BASE, "--poses", "5", "--robot-noise", "0.1", "0.1"], 2, r"give both --robot-noise and"),
    Case(
        "no guesses",
        ["plan", "--setup", "eye-in-hand", "--candidates", "{candidates}", "--poses", "5", *NOISE_ARGS],
        2,
        r"--candidates needs --x-guess and --y-guess, or --recorded",
    ),
    Case(
        "tolerance without units", [*BASE, "--poses", "5", *NOISE_ARGS, "--tolerance", "0.1,2"], 2, r"like 0.1deg,0.5mm"
    ),
    Case("zero poses", [*BASE, "--poses", "0", *NOISE_ARGS], 2, r"--poses must be at least 1, got 0"),
    Case("bad output", [*BASE, "--poses", "5", *NOISE_ARGS, "-o", "{d}/out.tum"], 2, r"must end in .csv, .json, .yml"),
    Case(
        "half a view",
        [*BASE, "--poses", "5", *NOISE_ARGS, "--intrinsics", "800,800,640,480"],
        2,
        r"needs all three of --intrinsics, --image-size and --board-size",
    ),
    Case(
        "bad numbers",
        [*BASE, "--poses", "5", *NOISE_ARGS, "--intrinsics", "800,800", "--image-size", "1,1", "--board-size", "1,1"],
        2,
        r"--intrinsics expects 4 comma-separated numbers, got '800,800'",
    ),
    Case(
        "around without distance",
        ["plan", "--setup", "eye-in-hand", "--around", "{y}", "--x-guess", "{x}", "--poses", "5", *NOISE_ARGS],
        2,
        r"--around needs --distance NEAR,FAR",
    ),
    Case(
        "around and y-guess",
        [
            *BASE[:3],
            "--around",
            "{y}",
            "--x-guess",
            "{x}",
            "--y-guess",
            "{y}",
            "--poses",
            "5",
            "--distance",
            "0.3,0.5",
            *NOISE_ARGS,
        ],
        2,
        r"--around already gives --y-guess \(T_base_target\) for eye-in-hand",
    ),
    Case(
        "around without x",
        [*BASE[:3], "--around", "{y}", "--poses", "5", "--distance", "0.3,0.5", *NOISE_ARGS],
        2,
        r"--around for eye-in-hand needs --x-guess \(T_gripper_camera\) or --recorded",
    ),
    Case(
        "missing file", [*BASE[:4], "{d}/nope.csv", *BASE[5:], "--poses", "5", *NOISE_ARGS], 3, r"nope.csv: cannot read"
    ),
    Case(
        "guess of many poses",
        [*BASE[:6], "{candidates}", *BASE[7:], "--poses", "5", *NOISE_ARGS],
        3,
        r"candidates.csv: holds 300 poses; --x-guess takes a file with exactly one",
    ),
    Case("too many poses", [*BASE, "--poses", "301", *NOISE_ARGS], 3, r"Expected `n` to be at most the number of"),
    Case(
        "nothing in view",
        [
            *BASE,
            "--poses",
            "5",
            *NOISE_ARGS,
            "--intrinsics",
            "800,800,640,480",
            "--image-size",
            "1280,960",
            "--board-size",
            "0.2,0.15",
            "--board-face",
            "-z",
        ],
        3,
        r"Only 0 of 300 candidates see the whole board",
    ),
    Case("output is an input", [*BASE, "--poses", "5", *NOISE_ARGS, "-o", "{candidates}"], 3, r"refusing to overwrite"),
]


@pytest.mark.parametrize("case", [pytest.param(c, id=c.id) for c in CASES])
def test_error_paths(case: Case, files: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    names = {k: str(v) for k, v in files.items()} | {"d": str(tmp_path)}
    args = [a.format(**names) if "{" in a else a for a in case.args]
    before = sorted(p.name for p in tmp_path.iterdir())
    res = cli(capsys, *args)
    assert res.code == case.code, res.err
    assert "Traceback" not in res.err
    assert re.search(case.message, res.err.splitlines()[-1]), res.err
    if case.code == 3:
        assert len(res.err.splitlines()) == 1
    assert res.out == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_degenerate_candidates_exit_4(
    files: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    G = np.tile(np.eye(4), (20, 1, 1))
    for k in range(20):  # every candidate rotates about z
        c, s = math.cos(0.3 * k), math.sin(0.3 * k)
        G[k, :2, :2] = [[c, -s], [s, c]]
        G[k, :3, 3] = [0.4, 0.01 * k, 0.3]
    path = write(tmp_path / "flat.csv", G)
    res = cli(
        capsys,
        "plan", "--setup", "eye-in-hand", "--candidates", path, "--x-guess", files["x"], "--y-guess", files["y"],
        "--poses", 4, *NOISE_ARGS,
    )  # fmt: skip
    assert res.code == 4
    assert re.search(r"dualquat plan: degenerate motions: Even all 20 visible candidates", res.err)


def test_debug_raises(files: dict[str, Path]) -> None:
    with pytest.raises(Exception, match=r"give --robot-noise and --camera-noise"):
        main(["plan", "--setup", "eye-in-hand", "--candidates", str(files["candidates"]), "--x-guess", str(files["x"]),
              "--y-guess", str(files["y"]), "--poses", "5", "--debug"])  # fmt: skip
