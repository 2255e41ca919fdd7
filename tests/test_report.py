"""The calibration report: one self-contained HTML file, checked by parsing it and in a headless browser."""

from __future__ import annotations

import base64
import io
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

pytest.importorskip("matplotlib")

import matplotlib.image

import dualquat
from dualquat import quaternion as quat
from dualquat.errors import DualQuatError, ShapeError
from dualquat.handeye import calibrate, simulate, solve_axxb
from dualquat.report import render_report, write_report
from dualquat.report._files import input_list

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
OUTLIER_RGB = (0xF2, 0x8E, 0x2B)
INLIER_RGB = (0x4E, 0x79, 0xA7)


# -- the data ----------------------------------------------------------------------------


@dataclass
class Case:
    name: str
    result: dualquat.handeye.HandEyeResult
    T_base_gripper: np.ndarray
    T_camera_target: np.ndarray
    unit: str
    truth_outliers: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))

    def write(self, path: Path, **kwargs: object) -> Path:
        kwargs.setdefault("length_unit", self.unit)
        return write_report(
            self.result, path, T_base_gripper=self.T_base_gripper, T_camera_target=self.T_camera_target, **kwargs
        )


def _simulated(setup: str, units: str) -> Case:
    sim = simulate(
        setup,
        20,
        robot_noise=(0.0005, 0.0005),
        camera_noise=(0.002, 0.001),
        outlier_fraction=0.15,
        units=units,
        seed=3,
    )
    result = calibrate(sim.T_base_gripper, sim.T_camera_target, setup)
    return Case(setup, result, sim.T_base_gripper, sim.T_camera_target, units, sim.outliers)


def _one_axis() -> Case:
    """Eye-in-hand stations that rotate nearly only about the gripper's z axis, solved by a closed form."""
    sim = simulate("eye-in-hand", 4, seed=5)
    rng = np.random.default_rng(0)
    n = 10
    angle = np.linspace(-1.2, 1.2, n)
    rotvec = np.column_stack([rng.normal(scale=np.radians(0.5), size=(n, 2)), angle])
    G = np.zeros((n, 4, 4))
    G[:, 3, 3] = 1.0
    G[:, :3, :3] = quat.as_matrix(quat.from_rotvec(rotvec)) @ np.diag([1.0, -1.0, -1.0])
    G[:, :3, 3] = np.column_stack([0.45 + 0.1 * np.cos(angle), 0.1 * np.sin(angle), 0.4 + 0.02 * rng.normal(size=n)])
    C = np.linalg.inv(sim.X) @ np.linalg.inv(G) @ sim.Y
    result = calibrate(G, C, "eye-in-hand", method="daniilidis")
    return Case("one-axis", result, G, C, "m")


@pytest.fixture(scope="module")
def eye_in_hand() -> Case:
    return _simulated("eye-in-hand", "m")


@pytest.fixture(scope="module")
def eye_to_hand() -> Case:
    return _simulated("eye-to-hand", "mm")


@pytest.fixture(scope="module")
def one_axis() -> Case:
    return _one_axis()


@pytest.fixture(params=["eye_in_hand", "eye_to_hand"])
def case(request: pytest.FixtureRequest) -> Case:
    return request.getfixturevalue(request.param)


@dataclass
class Written:
    """A report written once into its own directory, and its parsed page."""

    case: Case
    path: Path
    source: str
    page: Page


INPUTS = {"robot poses": "robot.csv", "camera poses": "camera.csv"}


def _written(case: Case, directory: Path) -> Written:
    path = case.write(directory / "report.html", inputs=INPUTS)
    assert path == directory / "report.html"
    source = path.read_text(encoding="utf-8")
    return Written(case, path, source, Page(source))


@pytest.fixture(scope="module", params=["eye_in_hand", "eye_to_hand"])
def report(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Written:
    return _written(request.getfixturevalue(request.param), tmp_path_factory.mktemp(request.param))


@pytest.fixture(scope="module")
def one_axis_report(one_axis: Case, tmp_path_factory: pytest.TempPathFactory) -> Written:
    return _written(one_axis, tmp_path_factory.mktemp("one_axis"))


@pytest.fixture(scope="module")
def eye_in_hand_report(eye_in_hand: Case, tmp_path_factory: pytest.TempPathFactory) -> Written:
    return _written(eye_in_hand, tmp_path_factory.mktemp("eye_in_hand_alone"))


# -- reading the page with the standard library ----------------------------------------


class Page(HTMLParser):
    """Every start tag with its attributes, and the visible text (entities decoded)."""

    def __init__(self, source: str) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict[str, str]]] = []
        self.chunks: list[str] = []
        self._skip = 0
        self.feed(source)
        self.close()
        self.text = re.sub(r"\s+", " ", " ".join(self.chunks))

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, {k: v or "" for k, v in attrs}))
        if tag in ("style", "script"):
            self._skip += 1

    def handle_endtag(self, tag: str) -> None:
        if tag in ("style", "script"):
            self._skip -= 1

    def handle_data(self, data: str) -> None:
        if not self._skip:
            self.chunks.append(data)

    def find(self, tag: str) -> list[dict[str, str]]:
        return [attrs for name, attrs in self.tags if name == tag]


def _report(case: Case, tmp_path: Path, **kwargs: object) -> tuple[str, Page]:
    path = case.write(tmp_path / "report.html", **kwargs)
    source = path.read_text(encoding="utf-8")
    return source, Page(source)


def _colour_codes(pixels: np.ndarray) -> np.ndarray:
    """One integer per pixel for its 8-bit RGB colour (of matplotlib.image.imread's floats)."""
    rgb = np.round(pixels[..., :3] * 255).astype(np.int64)
    return ((rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]).ravel()


def _png_images(page: Page) -> list[bytes]:
    images = []
    for attrs in page.find("img"):
        src = attrs["src"]
        assert src.startswith("data:image/png;base64,")
        images.append(base64.b64decode(src.removeprefix("data:image/png;base64,"), validate=True))
    return images


# -- one self-contained file -------------------------------------------------------------


def test_one_file_and_nothing_else(report: Written) -> None:
    assert sorted(os.listdir(report.path.parent)) == ["report.html"]  # atomic: no temporary file left
    assert report.source.startswith("<!DOCTYPE html>")
    assert report.source.rstrip().endswith("</html>")


def test_no_external_references(report: Written) -> None:
    page = report.page
    names = {name for name, _ in page.tags}
    assert not names & {"link", "script", "iframe", "object", "embed", "base", "audio", "video", "source"}
    for name, attrs in page.tags:
        for key in ("src", "srcset", "poster", "data", "action", "formaction", "background"):
            if key in attrs:
                assert attrs[key].startswith("data:"), (name, key, attrs[key][:40])
        if "href" in attrs:
            assert attrs["href"].startswith("#"), attrs["href"]
    without_data = re.sub(r"data:image/png;base64,[A-Za-z0-9+/=]+", "", report.source)
    for needle in ("http:", "https:", "//", "url(", "@import", "<link", "<script", "@font-face"):
        assert needle not in without_data.lower(), needle


# -- the summary ---------------------------------------------------------------------------


def test_summary_values(report: Written) -> None:
    case, r, page = report.case, report.case.result, report.page
    text = page.text
    cells = [c.strip() for c in page.chunks]
    for T in (r.X, r.Y):
        for v in T[:3, 3]:
            assert format(float(v), ".6g") in cells
        q = Rotation.from_matrix(T[:3, :3]).as_quat(scalar_first=True)
        q = q if q[0] >= 0 else -q
        for v in q:
            assert format(float(v), ".6f") in cells
        for v in T[:3, :3].ravel():
            printed = format(float(v), ".6f")
            assert (printed.removeprefix("-") if float(printed) == 0 else printed) in cells
    assert "(qw, qx, qy, qz)" in text
    frames = (
        ("T_gripper_camera", "T_base_target") if case.name == "eye-in-hand" else ("T_base_camera", "T_gripper_target")
    )
    assert (r.X_frame, r.Y_frame) == frames
    assert f"X = {frames[0]}" in text and f"Y = {frames[1]}" in text
    outliers = np.flatnonzero(~r.inliers)
    assert np.array_equal(outliers, np.flatnonzero(case.truth_outliers)) and len(outliers) == 3
    assert ", ".join(map(str, outliers)) in text
    assert f"{r.inliers.sum()} of {r.inliers.size}" in text
    assert r.method == "auto" and "auto" in cells
    assert case.name in text
    assert dualquat.__version__ in text
    assert "robot poses: robot.csv" in text and "camera poses: camera.csv" in text
    assert format(r.X_sigma.rotation_deg, ".3g") in text
    assert format(r.X_sigma.translation, ".3g") in text
    assert format(float(np.degrees(r.noise.camera_rotation)), ".3g") in text
    assert format(r.rms_rotation_deg, ".3g") in cells
    assert f"[{case.unit}]" in text
    assert re.search(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d", text)
    # The per-pose table marks exactly the outlier rows.
    rows = [a for a in page.find("tr") if a.get("class") == "outlier"]
    assert len(rows) == len(outliers)


def test_images_are_embedded_pngs(report: Written, one_axis_report: Written) -> None:
    images = _png_images(report.page)
    # rotation, translation and consistency charts, and the 3D view
    assert len(images) == 4
    for png in images:
        assert png.startswith(PNG_SIGNATURE)
        pixels = matplotlib.image.imread(io.BytesIO(png), format="png")
        assert pixels.shape[0] > 200 and pixels.shape[1] > 600
        assert len(np.unique(_colour_codes(pixels))) > 20
    assert all(a.get("alt") for a in report.page.find("img"))
    # A closed form has no consistency scores: three pictures.
    assert one_axis_report.case.result.consistency is None
    assert len(_png_images(one_axis_report.page)) == 3


def test_motion_diagnostics_in_words(eye_in_hand_report: Written, one_axis_report: Written) -> None:
    d = eye_in_hand_report.case.result.diagnostics
    assert d.warnings == ()
    text = eye_in_hand_report.page.text
    assert "The motions are well spread" in text
    assert f"{d.min_rotation_deg:.3g} to {d.max_rotation_deg:.3g} degrees" in text
    assert f"σ2/σ1 = {d.axis_spread:.2f}" in text

    warnings = one_axis_report.case.result.diagnostics.warnings
    assert warnings and "nearly all about one axis" in warnings[0]
    text = one_axis_report.page.text
    for w in warnings:
        assert re.sub(r"\s+", " ", w) in text
    assert re.search(r"Add rotations about [xyz]\.", text)  # says what to add
    assert "well spread" not in text.split("Motion diagnostics")[-1]
    # and the verdict at the top points at them
    assert "1 warning about the motions" in text
    assert "#motions" in [a.get("href") for a in one_axis_report.page.find("a")]


def test_uncertainty_explained(eye_in_hand_report: Written, one_axis_report: Written) -> None:
    r = eye_in_hand_report.case.result
    section = eye_in_hand_report.page.text.split("Uncertainty")[-1]
    assert "expected RMS of the angle of the rotation error and of the length of the translation error" in section
    assert f"{r.X_sigma.rotation_deg:.3g} degrees in rotation and {r.X_sigma.translation:.3g} m" in section
    assert "rotation about the camera axes" in section and "translation along the gripper axes" in section
    per_axis = np.degrees(np.sqrt(np.diag(r.covariance)[:3]))
    for v in per_axis:
        assert format(float(v), ".3g") in section
    text = one_axis_report.page.text
    assert "No uncertainty was computed" in text
    assert "does not look for outliers" in text


def test_length_unit_labels(report: Written) -> None:
    unit = report.case.unit
    assert f"Translation [{unit}]:" in report.page.text
    assert f"translation [{unit}]" in report.page.text
    distance = np.linalg.norm(report.case.result.X[:3, 3])
    # eye-to-hand is in millimetres: the camera is about a metre from the base
    assert 500 < distance < 3000 if unit == "mm" else distance < 0.2


# -- text is escaped ---------------------------------------------------------------------------


def test_every_text_is_escaped(eye_in_hand: Case, tmp_path: Path) -> None:
    title = "<script>alert('x')</script> & \"calibration\""
    inputs = {"robot <b>poses</b>": "a&b <i>.csv", "camera": 'c"d.csv'}
    source, page = _report(eye_in_hand, tmp_path, title=title, inputs=inputs)
    names = [name for name, _ in page.tags]
    assert "script" not in names and "b" not in names and "i" not in names
    assert title in page.text
    assert "a&b <i>.csv" in page.text and 'c"d.csv' in page.text
    assert [c for c in page.chunks if c == title] and page.find("title")
    assert "&lt;script&gt;" in source


def test_inputs_as_a_mapping_a_sequence_or_one_path(eye_in_hand: Case) -> None:
    assert input_list({"robot poses": Path("r.csv")}) == [("robot poses", "r.csv")]
    assert input_list([Path("robot.csv"), "camera.csv"]) == [("", "robot.csv"), ("", "camera.csv")]
    assert input_list(Path("pairs.yaml")) == input_list("pairs.yaml") == [("", "pairs.yaml")]
    assert input_list(None) == []
    page = Page(
        render_report(
            eye_in_hand.result,
            T_base_gripper=eye_in_hand.T_base_gripper,
            T_camera_target=eye_in_hand.T_camera_target,
            inputs=["robot.csv", "camera.csv"],
        )
    )
    assert "Input files robot.csv camera.csv dualquat version" in page.text


# -- the write is atomic and careful --------------------------------------------------------------


def test_replaces_an_old_report_whole(eye_in_hand: Case, tmp_path: Path) -> None:
    path = tmp_path / "report.html"
    path.write_text("old")
    eye_in_hand.write(path)
    assert path.read_text(encoding="utf-8").startswith("<!DOCTYPE html>")
    assert sorted(os.listdir(tmp_path)) == ["report.html"]


def test_a_failed_write_leaves_the_old_file_and_no_temporary(
    eye_in_hand: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "report.html"
    path.write_text("old")

    def fail(src: object, dst: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(OSError, match="disk full"):
        eye_in_hand.write(path)
    assert path.read_text() == "old"
    assert sorted(os.listdir(tmp_path)) == ["report.html"]


def test_missing_directory_creates_nothing(eye_in_hand: Case, tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="no directory"):
        eye_in_hand.write(tmp_path / "no" / "report.html")
    assert os.listdir(tmp_path) == []


def test_never_overwrites_an_input(eye_in_hand: Case, tmp_path: Path) -> None:
    robot = tmp_path / "robot.csv"
    robot.write_text("x,y,z\n")
    with pytest.raises(DualQuatError, match="it is an input file"):
        eye_in_hand.write(robot, inputs={"robot poses": robot})
    assert robot.read_text() == "x,y,z\n"
    assert sorted(os.listdir(tmp_path)) == ["robot.csv"]


# -- bad arguments -----------------------------------------------------------------------------------


def test_bad_arguments(eye_in_hand: Case, tmp_path: Path) -> None:
    r = eye_in_hand.result
    G, C = eye_in_hand.T_base_gripper, eye_in_hand.T_camera_target
    with pytest.raises(ShapeError, match=r"`T_base_gripper` has 19 poses but the result has 20"):
        write_report(r, tmp_path / "a.html", T_base_gripper=G[:-1], T_camera_target=C)
    with pytest.raises(ShapeError, match=r"`T_camera_target`"):
        write_report(r, tmp_path / "a.html", T_base_gripper=G, T_camera_target=C[:, :3])
    bad = np.array(G)
    bad[4, 0, 0] = np.nan
    with pytest.raises(ValueError, match=r"T_base_gripper"):
        write_report(r, tmp_path / "a.html", T_base_gripper=bad, T_camera_target=C)
    with pytest.raises(DualQuatError, match="length_unit"):
        write_report(r, tmp_path / "a.html", T_base_gripper=G, T_camera_target=C, length_unit=" ")
    A = np.linalg.inv(G[:-1]) @ G[1:]
    B = C[:-1] @ np.linalg.inv(C[1:])
    axxb = solve_axxb(A, B)
    with pytest.raises(DualQuatError, match="needs the result of `calibrate`"):
        write_report(axxb, tmp_path / "a.html", T_base_gripper=G, T_camera_target=C)
    with pytest.raises(DualQuatError, match="HandEyeResult"):
        write_report("result", tmp_path / "a.html", T_base_gripper=G, T_camera_target=C)  # type: ignore[arg-type]
    assert os.listdir(tmp_path) == []


def test_render_report_is_the_page(eye_in_hand: Case) -> None:
    source = render_report(
        eye_in_hand.result,
        T_base_gripper=dualquat.DualQuaternion.from_matrix(eye_in_hand.T_base_gripper),
        T_camera_target=eye_in_hand.T_camera_target,
    )
    page = Page(source)
    assert len(page.find("img")) == 4
    assert "Hand-eye calibration report (eye-in-hand)" in page.text
    assert "Input files not given" in page.text


# -- matplotlib stays optional ---------------------------------------------------------------------


def test_missing_matplotlib_says_how_to_install(
    eye_in_hand: Case, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(ImportError, match=re.escape('pip install "dualquat[report]"')):
        eye_in_hand.write(tmp_path / "report.html")
    assert os.listdir(tmp_path) == []


def test_import_dualquat_does_not_import_matplotlib_nor_pyplot(tmp_path: Path) -> None:
    code = f"""
import sys
import dualquat, dualquat.handeye, dualquat.report
assert "matplotlib" not in sys.modules, "import dualquat imported matplotlib"
from dualquat.handeye import simulate, calibrate
sim = simulate("eye-in-hand", 6, camera_noise=(0.002, 0.001), seed=2)
r = calibrate(sim.T_base_gripper, sim.T_camera_target, "eye-in-hand", method="daniilidis")
dualquat.report.write_report(r, {str(tmp_path / "r.html")!r}, T_base_gripper=sim.T_base_gripper,
                             T_camera_target=sim.T_camera_target)
assert "matplotlib" in sys.modules
assert "matplotlib.pyplot" not in sys.modules, "the report used pyplot"
"""
    subprocess.run([sys.executable, "-c", code], check=True, timeout=300)
    assert (tmp_path / "r.html").is_file()


# -- in a real browser ----------------------------------------------------------------------------------

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")


@pytest.mark.skipif(CHROMIUM is None, reason="no headless Chromium (chromium, chromium-browser, google-chrome)")
def test_renders_in_headless_chromium(report: Written, tmp_path: Path) -> None:
    assert CHROMIUM is not None
    shot = tmp_path / "shot.png"
    subprocess.run(
        [
            CHROMIUM,
            "--headless",
            "--disable-gpu",
            "--no-sandbox",
            "--hide-scrollbars",
            "--no-first-run",
            f"--user-data-dir={tmp_path / 'profile'}",
            f"--screenshot={shot}",
            "--window-size=1200,3000",
            report.path.resolve().as_uri(),
        ],
        check=True,
        timeout=180,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    data = shot.read_bytes()
    assert data.startswith(PNG_SIGNATURE)
    pixels = matplotlib.image.imread(io.BytesIO(data), format="png")
    assert pixels.shape[:2] == (3000, 1200)
    rgb = np.round(pixels[..., :3] * 255).astype(int)
    assert len(np.unique(_colour_codes(pixels))) > 500  # text, tables and charts, not a blank page
    assert (rgb.min(axis=-1) < 250).mean() > 0.05
    # The charts were decoded and drawn: their inlier and outlier bar colours are on screen.
    for colour in (INLIER_RGB, OUTLIER_RGB):
        assert (np.abs(rgb - colour).max(axis=-1) < 12).sum() > 2000
