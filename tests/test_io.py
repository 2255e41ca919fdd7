"""Tests of dualquat.io: pose file readers, writers, conversion and time ordering.

Layers:

1. :class:`PoseSeries` (checks, read-only arrays, units, inversion, selection);
2. a write-then-read round trip for every format, to the digits written (``repr``
   floats: matrices come back bit for bit, quaternion formats to a few ulps);
3. every CSV column layout the reader accepts, and the headers it refuses;
4. every error path, with the exact one-line wording (file, line, problem);
5. units, inversion, atomic writes and the overwrite policy;
6. :func:`sort_and_deduplicate`;
7. the real files in ``../shared/data`` (skipped where that folder is missing), with
   OpenCV's own reader as an oracle of the YAML parser where cv2 is installed.
"""

from __future__ import annotations

import os
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

import dualquat.io as dio
import dualquat.io._atomic as atomic_mod
import dualquat.io.table as table_mod
from dualquat import _core
from dualquat import quaternion as qt
from dualquat.errors import DualQuatError, NotRotationError, PoseFileError, ShapeError
from dualquat.io import PoseSeries, Repairs

EXISTS = "the file exists; replace it with overwrite=True (command line: --overwrite)"
PAIRS_HINT = "(command line: --pairs FILE)"

EPS = float(np.finfo(np.float64).eps)
#: quaternion -> matrix -> quaternion -> matrix loses a few ulps of O(1) entries
ROT_TOL = 8 * EPS


def _data_dir() -> Path | None:
    for d in (Path(__file__).resolve().parents[2] / "shared" / "data", Path("/work/shared/data")):
        if d.is_dir():
            return d
    return None


@pytest.fixture
def data() -> Path:
    d = _data_dir()
    if d is None:
        pytest.skip("the shared data folder (../shared/data) is not there")
    return d


def random_poses(n: int = 7, seed: int = 0, scale: float = 2.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    T = np.zeros((n, 4, 4))
    T[:, :3, :3] = qt.as_matrix(q)
    T[:, :3, 3] = rng.uniform(-scale, scale, (n, 3))
    T[:, 3, 3] = 1.0
    return T


def random_series(n: int = 7, seed: int = 0, times: bool = True, unit: str = "m") -> PoseSeries:
    rng = np.random.default_rng(seed + 100)
    t = 1.7e9 + np.cumsum(rng.uniform(0.001, 0.1, n)) if times else None
    return PoseSeries(random_poses(n, seed), t, unit=unit)  # type: ignore[arg-type]


def write(tmp_path: Path, name: str, text: str | bytes) -> str:
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, encoding="utf-8")
    return str(p)


def error_of(fn: Any, *args: Any, **kwargs: Any) -> str:
    with pytest.raises(PoseFileError) as info:
        fn(*args, **kwargs)
    return str(info.value)


def inverse(T: np.ndarray) -> np.ndarray:
    return np.linalg.inv(T)


# ----------------------------------------------------------------------------- PoseSeries


class TestPoseSeries:
    def test_fields_and_read_only_copies(self) -> None:
        T = random_poses(3)
        t = np.array([0.5, 1.0, 1.5])
        s = PoseSeries(T, t, source=Path("a.csv"), format="csv", unit="mm")
        assert s.poses.dtype == np.float64 and s.poses.shape == (3, 4, 4)
        assert_array_equal(s.poses, T)
        assert_array_equal(s.times, t)
        assert s.source == "a.csv" and s.format == "csv" and s.unit == "mm" and len(s) == 3
        T[0, 0, 3] = 99.0  # the series holds its own copy
        assert s.poses[0, 0, 3] != 99.0
        with pytest.raises(ValueError, match="read-only"):
            s.poses[0, 0, 0] = 1.0
        assert s.times is not None
        with pytest.raises(ValueError, match="read-only"):
            s.times[0] = 1.0
        with pytest.raises(AttributeError):
            s.unit = "m"  # type: ignore[misc]
        assert_array_equal(s.translations, s.poses[:, :3, 3])
        assert_array_equal(s.rotations, s.poses[:, :3, :3])
        assert repr(s) == "PoseSeries(3 poses, times 0.5 .. 1.5, unit='mm', format='csv', source='a.csv')"

    def test_integer_and_list_input_become_float64(self) -> None:
        s = PoseSeries([np.eye(4, dtype=int).tolist()])
        assert s.poses.dtype == np.float64 and s.times is None and s.format == "memory" and s.unit == "m"

    def test_rejects_bad_shapes_non_finite_and_non_rigid(self) -> None:
        with pytest.raises(ShapeError, match=r"Expected `poses` to have shape \(N, 4, 4\), got \(4, 4\)\."):
            PoseSeries(np.eye(4))
        with pytest.raises(ShapeError, match=r"Expected `times` to have shape \(2,\), got \(3,\)\."):
            PoseSeries(np.stack([np.eye(4)] * 2), [0.0, 1.0, 2.0])
        T = np.stack([np.eye(4)] * 2)
        T[1, 0, 0] = -1.0
        with pytest.raises(NotRotationError, match=r"`poses` is not a rigid transform at index \(1,\)"):
            PoseSeries(T)
        T[1, 0, 0] = np.nan
        with pytest.raises(DualQuatError, match=r"`poses` contains NaN or inf at index \(1,\)\."):
            PoseSeries(T)
        with pytest.raises(DualQuatError, match=r"`times` contains NaN or inf at index \(0,\)\."):
            PoseSeries(np.stack([np.eye(4)] * 2), [np.inf, 1.0])
        with pytest.raises(DualQuatError, match=r"Expected `unit` to be 'm' or 'mm', got 'cm'\."):
            PoseSeries(np.stack([np.eye(4)]), unit="cm")  # type: ignore[arg-type]

    def test_to_unit_inverted_select(self) -> None:
        s = random_series(5)
        mm = s.to_unit("mm")
        assert mm.unit == "mm"
        assert_array_equal(mm.translations, s.translations * 1000.0)
        assert_array_equal(mm.rotations, s.rotations)
        back = mm.to_unit("m")
        assert_array_equal(back.translations, mm.translations / 1000.0)
        inv = s.inverted()
        assert_allclose(inv.poses @ s.poses, np.broadcast_to(np.eye(4), (5, 4, 4)), atol=4 * EPS * 2)
        assert_array_equal(inv.times, s.times)
        part = s.select([4, 0])
        assert_array_equal(part.poses, s.poses[[4, 0]])
        assert s.times is not None
        assert_array_equal(part.times, s.times[[4, 0]])
        assert len(s.select(slice(1, 3))) == 2
        with pytest.raises(DualQuatError, match=r"Expected `unit` to be 'm' or 'mm', got 'km'\."):
            s.to_unit("km")  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- round trips

WRITERS = {
    "csv": (dio.write_csv, dio.read_csv, "poses.csv"),
    "tum": (dio.write_tum, dio.read_tum, "poses.tum"),
    "json": (dio.write_json, dio.read_json, "poses.json"),
    "opencv-yaml": (dio.write_opencv_yaml, dio.read_opencv_poses, "poses.yml"),
}
#: formats that store the matrix itself: the round trip is exact
MATRIX_FORMATS = {"json", "opencv-yaml"}


class TestRoundTrip:
    @pytest.mark.parametrize(
        ("fmt", "times"), [(f, t) for f in sorted(WRITERS) for t in (True, False) if t or f != "tum"]
    )  # TUM without times is an error, tested below
    def test_write_then_read(self, tmp_path: Path, fmt: str, times: bool) -> None:
        writer, reader, name = WRITERS[fmt]
        s = random_series(9, seed=3, times=times)
        p = tmp_path / name
        writer(p, s)
        back = reader(p)
        auto = dio.read_poses(p)
        for r in (back, auto):
            assert r.format == fmt and r.source == str(p) and r.unit == "m" and len(r) == 9
            if fmt in MATRIX_FORMATS:
                assert_array_equal(r.poses, s.poses)
            else:
                assert_array_equal(r.translations, s.translations)
                assert_allclose(r.rotations, s.rotations, rtol=0, atol=ROT_TOL)
            if times:
                assert_array_equal(r.times, s.times)
            else:
                assert r.times is None

    @pytest.mark.parametrize("fmt", ["csv", "tum"])
    def test_quaternion_text_is_stable(self, tmp_path: Path, fmt: str) -> None:
        # Writing what was read gives back the numbers written, to a few ulps.
        writer, reader, name = WRITERS[fmt]
        s = random_series(20, seed=5)
        writer(tmp_path / name, s)
        writer(tmp_path / ("again" + name), reader(tmp_path / name))
        a = [line.replace(",", " ").split() for line in (tmp_path / name).read_text().splitlines()[1:]]
        b = [line.replace(",", " ").split() for line in (tmp_path / ("again" + name)).read_text().splitlines()[1:]]
        assert_allclose(np.array(a, dtype=float), np.array(b, dtype=float), rtol=0, atol=ROT_TOL)
        # times and positions are the same text
        assert [r[:4] for r in a] == [r[:4] for r in b]

    def test_written_text_csv(self, tmp_path: Path) -> None:
        T = np.eye(4)
        T[:3, 3] = (0.1, -2.5, 1e-05)
        dio.write_csv(tmp_path / "a.csv", PoseSeries([T], [1.25]))
        assert (tmp_path / "a.csv").read_text() == "t,x,y,z,qw,qx,qy,qz\n1.25,0.1,-2.5,1e-05,1.0,0.0,0.0,0.0\n"
        dio.write_csv(tmp_path / "b.csv", PoseSeries([T]))
        assert (tmp_path / "b.csv").read_text() == "x,y,z,qw,qx,qy,qz\n0.1,-2.5,1e-05,1.0,0.0,0.0,0.0\n"

    def test_written_text_tum_scalar_last_and_w_positive(self, tmp_path: Path) -> None:
        # a half turn about z written with qw >= 0: (w, x, y, z) = (0, 0, 0, 1) -> "0.0 0.0 1.0 0.0"
        T = np.diag([-1.0, -1.0, 1.0, 1.0])
        dio.write_tum(tmp_path / "a.tum", PoseSeries([T], [3.5]))
        assert (tmp_path / "a.tum").read_text() == (
            "# timestamp tx ty tz qx qy qz qw\n3.5 0.0 0.0 0.0 0.0 0.0 1.0 0.0\n"
        )

    def test_written_text_json(self, tmp_path: Path) -> None:
        T = np.eye(4)
        T[0, 3] = 0.5
        dio.write_json(tmp_path / "a.json", PoseSeries([T, np.eye(4)]))
        rows = "[[1.0, 0.0, 0.0, {}], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]"
        assert (tmp_path / "a.json").read_text() == f"[\n  {rows.format(0.5)},\n  {rows.format(0.0)}\n]\n"
        dio.write_json(tmp_path / "b.json", PoseSeries([T], [2.0]))
        assert (tmp_path / "b.json").read_text() == (
            '{\n  "times": [2.0],\n  "poses": [\n    ' + rows.format(0.5) + "\n  ]\n}\n"
        )

    def test_written_text_opencv_yaml(self, tmp_path: Path) -> None:
        dio.write_opencv_yaml(tmp_path / "a.yml", PoseSeries([np.eye(4)], [7.0]))
        assert (tmp_path / "a.yml").read_text() == (
            "%YAML:1.0\n---\nframeCount: 1\n"
            "T_0: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
            "   data: [ 1.0, 0.0, 0.0, 0.0,\n       0.0, 1.0, 0.0, 0.0,\n"
            "       0.0, 0.0, 1.0, 0.0,\n       0.0, 0.0, 0.0, 1.0 ]\n"
            "times: !!opencv-matrix\n   rows: 1\n   cols: 1\n   dt: d\n   data: [ 7.0 ]\n"
        )

    @pytest.mark.parametrize(
        ("writer", "reader", "name", "fmt"),
        [
            (dio.write_moveit_samples, dio.read_moveit_samples, "pairs.json", "moveit"),
            (dio.write_camodocal_pairs, dio.read_camodocal_pairs, "pairs.yml", "camodocal"),
        ],
    )
    def test_pairs(self, tmp_path: Path, writer: Any, reader: Any, name: str, fmt: str) -> None:
        robot, camera = random_series(6, 1, times=False), random_series(6, 2, times=False)
        writer(tmp_path / name, robot, camera)
        for r, c in (reader(tmp_path / name), dio.read_pose_pairs(tmp_path / name)):
            assert_array_equal(r.poses, robot.poses)
            assert_array_equal(c.poses, camera.poses)
            assert r.format == c.format == fmt and r.times is None
        assert dio.detect_format(tmp_path / name) == fmt

    def test_pairs_need_the_same_count(self, tmp_path: Path) -> None:
        p = str(tmp_path / "pairs.yml")
        msg = error_of(dio.write_moveit_samples, p, random_series(3), random_series(4))
        assert msg == f"{p}: the robot side has 3 poses but the camera side has 4; pairs need the same count"
        msg = error_of(dio.write_camodocal_pairs, p, random_series(3, unit="mm"), random_series(3))
        assert msg == f"{p}: the robot side is in mm but the camera side in m"
        dio.write_camodocal_pairs(p, random_series(3, unit="mm"), random_series(3), unit="m")
        r, c = dio.read_camodocal_pairs(p)
        assert_allclose(r.translations, random_series(3).translations / 1000.0, rtol=2 * EPS, atol=0)
        assert_array_equal(c.translations, random_series(3).translations)

    def test_cv2_reads_what_we_write(self, tmp_path: Path) -> None:
        cv2 = pytest.importorskip("cv2")
        s = random_series(4, seed=8)
        dio.write_opencv_yaml(tmp_path / "a.yml", s)
        fs = cv2.FileStorage(str(tmp_path / "a.yml"), cv2.FILE_STORAGE_READ)
        assert fs.getNode("frameCount").real() == 4
        for i in range(4):
            assert_array_equal(fs.getNode(f"T_{i}").mat(), s.poses[i])
        assert_array_equal(fs.getNode("times").mat().ravel(), s.times)
        fs.release()


# ----------------------------------------------------------------------------- CSV layouts


def _pose(q_wxyz: tuple[float, ...], t: tuple[float, float, float]) -> np.ndarray:
    q = np.array(q_wxyz) / np.linalg.norm(q_wxyz)
    T = np.eye(4)
    T[:3, :3] = qt.as_matrix(q)
    T[:3, 3] = t
    return T


Q1 = (0.5, 0.5, -0.5, 0.5)  # unit, exactly
Q2 = (0.0, 0.0, 0.6, 0.8)  # unit, exactly
T1 = (1.5, -0.25, 3.0)
T2 = (0.001, 2.0, -7.5)


class TestCsvLayouts:
    def expected(self) -> np.ndarray:
        return np.stack([_pose(Q1, T1), _pose(Q2, T2)])

    @pytest.mark.parametrize(
        "header",
        [
            "t,x,y,z,qw,qx,qy,qz",
            "time,tx,ty,tz,qw,qx,qy,qz",
            "Timestamp,POS_X,Pos_Y,pos_z,q_w,q_x,q_y,q_z",
            "t,position_x,position_y,position_z,quat_w,quat_x,quat_y,quat_z",
            ' "t" , "x" , "y" , "z" , qw , qx , qy , qz ',
        ],
    )
    def test_aliases(self, tmp_path: Path, header: str) -> None:
        text = header + "\n" + f"10.0,{','.join(map(str, T1 + Q1))}\n" + f"10.5,{','.join(map(str, T2 + Q2))}\n"
        s = dio.read_csv(write(tmp_path, "a.csv", text))
        assert_allclose(s.poses, self.expected(), rtol=0, atol=EPS)
        assert_array_equal(s.times, [10.0, 10.5])
        assert s.format == "csv"

    def test_any_column_order_and_no_time(self, tmp_path: Path) -> None:
        order = ["qz", "x", "qw", "y", "qy", "z", "qx"]
        values = [
            dict(zip(["x", "y", "z", "qw", "qx", "qy", "qz"], T + Q, strict=True)) for T, Q in ((T1, Q1), (T2, Q2))
        ]
        text = ",".join(order) + "\n" + "".join(",".join(repr(v[c]) for c in order) + "\n" for v in values)
        s = dio.read_csv(write(tmp_path, "a.csv", text))
        assert_allclose(s.poses, self.expected(), rtol=0, atol=EPS)
        assert s.times is None

    def test_scalar_last_header(self, tmp_path: Path) -> None:
        # the header, not a default, says where the scalar is
        text = "x,y,z,qx,qy,qz,qw\n" + ",".join(map(str, T1 + Q1[1:] + Q1[:1])) + "\n"
        s = dio.read_csv(write(tmp_path, "a.csv", text))
        assert_allclose(s.poses[0], _pose(Q1, T1), rtol=0, atol=EPS)

    def test_rotation_vector(self, tmp_path: Path) -> None:
        text = "x,y,z,rx,ry,rz\n1,2,3,0,0,1.5707963267948966\n4,5,6,0,0,0\n"
        s = dio.read_csv(write(tmp_path, "a.csv", text))
        assert_allclose(s.rotations[0], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], rtol=0, atol=2 * EPS)
        assert_array_equal(s.rotations[1], np.eye(3))
        assert_array_equal(s.translations, [[1, 2, 3], [4, 5, 6]])

    def test_rotation_matrix_r11_r33(self, tmp_path: Path) -> None:
        T = self.expected()[0]
        names = [f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)] + ["tx", "ty", "tz"]
        values = [*T[:3, :3].ravel(), *T[:3, 3]]
        s = dio.read_csv(
            write(tmp_path, "a.csv", ",".join(names) + "\n" + ",".join(repr(float(v)) for v in values) + "\n")
        )
        assert_array_equal(s.poses[0], T)

    @pytest.mark.parametrize(("prefix", "rows"), [("m", 3), ("m", 4), ("T", 4), ("t", 3)])
    def test_full_matrix(self, tmp_path: Path, prefix: str, rows: int) -> None:
        T = self.expected()
        names = [f"{prefix}{i}{j}" for i in range(rows) for j in range(4)]
        lines = ["time," + ",".join(names)] + [
            f"{k}," + ",".join(repr(float(v)) for v in T[k, :rows].ravel()) for k in range(2)
        ]
        s = dio.read_csv(write(tmp_path, "a.csv", "\n".join(lines) + "\n"))
        assert_array_equal(s.poses, T)
        assert_array_equal(s.times, [0.0, 1.0])

    def test_comment_header_blank_lines_and_comments(self, tmp_path: Path) -> None:
        # numpy.savetxt(header=...) writes "# " before the header; comments and blank lines after it are skipped
        text = f"# x y z qw qx qy qz\n\n{' '.join(map(str, T1 + Q1))}\n# a comment\n\n{' '.join(map(str, T2 + Q2))}\n"
        s = dio.read_csv(write(tmp_path, "a.txt", text))
        assert_allclose(s.poses, self.expected(), rtol=0, atol=EPS)

    def test_tab_separated_and_crlf(self, tmp_path: Path) -> None:
        text = "x\ty\tz\tqw\tqx\tqy\tqz\r\n" + "\t".join(map(str, T1 + Q1)) + "\r\n"
        s = dio.read_csv(write(tmp_path, "a.tsv", text))
        assert_allclose(s.poses[0], _pose(Q1, T1), rtol=0, atol=EPS)

    def test_tum_file_with_a_header_comment_reads_as_csv(self, tmp_path: Path) -> None:
        s = random_series(4)
        dio.write_tum(tmp_path / "a.tum", s)
        os.rename(tmp_path / "a.tum", tmp_path / "a.txt")
        r = dio.read_poses(tmp_path / "a.txt")
        assert r.format == "csv"
        assert_array_equal(r.times, s.times)
        assert_allclose(r.poses, s.poses, rtol=0, atol=ROT_TOL)


# ----------------------------------------------------------------------------- errors


ACCEPTED = dio.ACCEPTED_COLUMNS
HEADERLESS = (
    "no header: the first line holds numbers, and a CSV file must name its columns (e.g. t,x,y,z,qw,qx,qy,qz); "
    "for headerless files pass format='eth' (t, x, y, z, qx, qy, qz, qw comma-separated) or format='tum' "
    "(timestamp tx ty tz qx qy qz qw); command line: --format eth / --format tum"
)


class TestCsvErrors:
    def test_accepted_columns_text(self) -> None:
        assert ACCEPTED == (
            "time t|time|timestamp (optional); position x,y,z (or tx,ty,tz, pos_x.., position_x..) with a "
            "quaternion qw,qx,qy,qz in any order (or q_w.., quat_w..), a rotation vector rx,ry,rz (or rotvec_x..) "
            "or a matrix r11..r33; or a matrix m00..m23 / m00..m33 (or T00..T33) alone; case-insensitive"
        )

    def test_headerless(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.csv", "\n1,2,3,4,5,6,7,8\n")
        assert error_of(dio.read_csv, p) == f"{p}:2: {HEADERLESS}"
        assert error_of(dio.read_poses, p) == f"{p}:2: {HEADERLESS}"

    def test_headerless_after_an_unrelated_comment(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.txt", "# ground truth\n1 2 3 4 5 6 7 8\n")
        assert error_of(dio.read_poses, p) == f"{p}:2: {HEADERLESS}"

    def test_unknown_columns(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.csv", "t,x,y,z,qw,qx,qy,qz,frame,Q5\n")
        assert error_of(dio.read_csv, p) == (
            f"{p}:1: unknown column(s) 'frame', 'Q5'; found: t, x, y, z, qw, qx, qy, qz, frame, Q5; "
            f"accepted: {ACCEPTED}"
        )

    def test_unknown_columns_of_a_comment_header(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.txt", "# ground truth trajectory of\n1 2 3 4\n")
        assert error_of(dio.read_poses, p) == (
            f"{p}:1: unknown column(s) 'ground', 'truth', 'trajectory', 'of'; "
            f"found: ground, truth, trajectory, of; accepted: {ACCEPTED}"
        )

    def test_column_given_twice(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.csv", "x,tx,y,z,qw,qx,qy,qz\n")
        assert error_of(dio.read_csv, p) == f"{p}:1: columns 'x' and 'tx' both give x"

    def test_no_rotation(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.csv", "t,x,y,z\n1,2,3,4\n")
        assert error_of(dio.read_csv, p) == f"{p}:1: no rotation columns; found: t, x, y, z; accepted: {ACCEPTED}"

    def test_two_rotations(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.csv", "x,y,z,qw,qx,qy,qz,rx,ry,rz\n")
        assert error_of(dio.read_csv, p) == (
            f"{p}:1: more than one rotation: a quaternion (qw, qx, qy, qz) and a rotation vector (rx, ry, rz); keep one"
        )

    def test_incomplete_quaternion_and_position(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.csv", "x,y,qw,qx,qy\n")
        assert error_of(dio.read_csv, p) == f"{p}:1: incomplete columns: missing qz, z; found: x, y, qw, qx, qy"

    def test_incomplete_matrix_bottom_row(self, tmp_path: Path) -> None:
        names = [f"m{i}{j}" for i in range(3) for j in range(4)] + ["m30", "m33"]
        p = write(tmp_path, "a.csv", ",".join(names) + "\n")
        assert error_of(dio.read_csv, p) == f"{p}:1: incomplete columns: missing m31, m32; found: {', '.join(names)}"

    def test_position_with_full_matrix(self, tmp_path: Path) -> None:
        names = ["x", *(f"m{i}{j}" for i in range(3) for j in range(4))]
        p = write(tmp_path, "a.csv", ",".join(names) + "\n")
        assert error_of(dio.read_csv, p) == (
            f"{p}:1: position column(s) x given with a full matrix, which holds the translation in m03, m13, m23; "
            "keep one"
        )

    def test_header_only(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.csv", "x,y,z,qw,qx,qy,qz\n\n")
        assert error_of(dio.read_csv, p) == f"{p}: no poses after the header on line 1"

    @pytest.mark.parametrize(
        ("text", "what"), [("", "it is empty"), ("\n  \n", "it is empty"), ("# x\n", "only comment lines")]
    )
    def test_empty(self, tmp_path: Path, text: str, what: str) -> None:
        p = write(tmp_path, "a.csv", text)
        assert error_of(dio.read_csv, p) == f"{p}: no poses in the file ({what})"

    def test_wrong_field_count(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.csv", "t,x,y,z,qw,qx,qy,qz\n0,0,0,0,1,0,0,0\n1,0,0,0,1,0,0\n")
        assert error_of(dio.read_csv, p) == f"{p}:3: expected 8 fields (t, x, y, z, qw, qx, qy, qz), got 7"

    @pytest.mark.parametrize("bad", ["abc", "1_0", "", "0x10", "1.5.2"])
    def test_not_a_number(self, tmp_path: Path, bad: str) -> None:
        p = write(tmp_path, "a.csv", f"x,y,z,qw,qx,qy,qz\n0,0,0,1,0,0,0\n\n0,0,{bad},1,0,0,0\n")
        assert error_of(dio.read_csv, p) == f"{p}:4: field 3 (z) is not a number: {bad!r}"

    @pytest.mark.parametrize("bad", ["nan", "NaN", "inf", "-Infinity", "1e400"])
    def test_nan_or_inf(self, tmp_path: Path, bad: str) -> None:
        p = write(tmp_path, "a.csv", f"t,x,y,z,qw,qx,qy,qz\n0,0,0,0,{bad},0,0,1\n")
        assert error_of(dio.read_csv, p) == f"{p}:2: field 5 (qw) is NaN or inf: {bad!r}"

    def test_zero_quaternion(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.csv", "x,y,z,qw,qx,qy,qz\n0,0,0,1,0,0,0\n# c\n1,2,3,0,0,0,0.0\n")
        assert (
            error_of(dio.read_csv, p) == f"{p}:4: quaternion (qw, qx, qy, qz) has zero norm (not read as the identity)"
        )

    def test_non_unit_quaternion(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.csv", "x,y,z,qx,qy,qz,qw\n0,0,0,0,0,0,1.001\n")
        assert error_of(dio.read_csv, p) == (
            f"{p}:2: quaternion (qw, qx, qy, qz) = (1.001, 0.0, 0.0, 0.0) is not unit: "
            "| |q|^2 - 1 | = 0.002 exceeds the tolerance 0.001; a looser tol= (--tolerance) accepts it"
        )
        # a looser tolerance, asked for, accepts it (normalized, and counted)
        s = dio.read_csv(p, tol=1e-2)
        assert_array_equal(s.rotations[0], np.eye(3))
        assert s.repairs == Repairs(1, 1, pytest.approx(0.002001), 1e-2, "normalised")

    def test_nearly_unit_quaternion_is_normalized(self, tmp_path: Path) -> None:
        # six printed decimals: |q|^2 - 1 ~ 1e-7, within 1e-6
        p = write(tmp_path, "a.csv", "x,y,z,qw,qx,qy,qz\n0,0,0,0.707107,0.707107,0,0\n")
        s = dio.read_csv(p)
        assert_allclose(s.rotations[0], [[1, 0, 0], [0, 0, -1], [0, 1, 0]], rtol=0, atol=2 * EPS)
        assert float(_core.rotdefect(s.rotations[0])) <= 4 * EPS

    def test_printed_matrix_is_projected_to_the_nearest_rotation(self, tmp_path: Path) -> None:
        names = ",".join(f"m{i}{j}" for i in range(3) for j in range(4))
        p = write(tmp_path, "a.csv", f"{names}\n1,0,0,1,0,1,0,2,0,0,1,3\n1.0001,0,0,5,0,1,0,6,0,0,1,7\n")
        # the default limit (1e-3) covers it: the nearest rotation, and the repair counted
        s = dio.read_csv(p)
        assert_array_equal(s.rotations[1], np.eye(3))
        assert_array_equal(s.translations[1], [5, 6, 7])
        assert s.repairs is not None
        assert (s.repairs.n_poses, s.repairs.n_repaired, s.repairs.limit) == (2, 1, 1e-3)
        assert s.repairs.max_defect == pytest.approx(2.0001e-4, rel=1e-9)
        assert str(s.repairs) == "re-orthonormalised 1 of 2 poses (largest defect 2e-04, limit 1e-03)"
        assert "re-orthonormalised 1 of 2 poses" in repr(s)
        # a stricter tolerance, asked for, refuses it
        assert error_of(dio.read_csv, p, tol=1e-6) == (
            f"{p}:3: the 3 x 3 block is not a rotation: det = 1.0001, max|R^T R - I| = 0.0002 (tolerance 1e-06)"
            "; a looser tol= (--tolerance) accepts it"
        )

    def test_reflection_and_scaled_matrix(self, tmp_path: Path) -> None:
        names = ",".join(f"m{i}{j}" for i in range(3) for j in range(4))
        p = write(tmp_path, "a.csv", f"{names}\n1,0,0,0,0,1,0,0,0,0,1,0\n1,0,0,0,0,1,0,0,0,0,-1,0\n")
        assert error_of(dio.read_csv, p) == (
            f"{p}:3: the 3 x 3 block is a reflection: det = -1, max|R^T R - I| = 0 (tolerance 0.001)"
        )
        p = write(tmp_path, "b.csv", f"{names}\n2,0,0,0,0,1,0,0,0,0,1,0\n")
        assert error_of(dio.read_csv, p) == (
            f"{p}:2: the 3 x 3 block is not a rotation: det = 2, max|R^T R - I| = 3 (tolerance 0.001)"
        )
        # scaled by 0.1 %: more than printing explains, refused at the default limit
        p = write(tmp_path, "c.csv", f"{names}\n1.001,0,0,0,0,1.001,0,0,0,0,1.001,0\n")
        assert error_of(dio.read_csv, p) == (
            f"{p}:2: the 3 x 3 block is not a rotation: det = 1.003, max|R^T R - I| = 0.002 (tolerance 0.001)"
            "; a looser tol= (--tolerance) accepts it"
        )

    def test_bad_bottom_row(self, tmp_path: Path) -> None:
        names = ",".join(f"T{i}{j}" for i in range(4) for j in range(4))
        p = write(tmp_path, "a.csv", f"{names}\n1,0,0,0,0,1,0,0,0,0,1,0,0,0,0.5,1\n")
        assert error_of(dio.read_csv, p) == (
            f"{p}:2: not a rigid transform: the bottom row is (0.0, 0.0, 0.5, 1.0), not (0, 0, 0, 1)"
        )

    def test_the_error_chains_dualquats_own_check(self, tmp_path: Path) -> None:
        names = ",".join(f"m{i}{j}" for i in range(3) for j in range(4))
        p = write(tmp_path, "a.csv", f"{names}\n1,0,0,0,0,1,0,0,0,0,-1,0\n")
        with pytest.raises(PoseFileError) as info:
            dio.read_csv(p)
        assert isinstance(info.value.__cause__, NotRotationError)
        assert info.value.path == p and info.value.line == 2
        assert info.value.problem.startswith("the 3 x 3 block is a reflection")


class TestOtherErrors:
    def test_pose_file_error(self) -> None:
        e = PoseFileError(Path("dir/a.csv"), 3, "bad")
        assert str(e) == "dir/a.csv:3: bad" and e.path == "dir/a.csv" and e.line == 3 and e.problem == "bad"
        assert str(PoseFileError("a.csv", None, "bad")) == "a.csv: bad"
        assert isinstance(e, DualQuatError) and isinstance(e, ValueError)
        e2 = pickle.loads(pickle.dumps(e))
        assert str(e2) == str(e) and e2.line == 3
        assert dio.PoseFileError is PoseFileError

    def test_missing_file(self, tmp_path: Path) -> None:
        p = str(tmp_path / "nope.csv")
        assert error_of(dio.read_poses, p) == f"{p}: cannot read the file: No such file or directory"
        assert error_of(dio.read_tum, p) == f"{p}: cannot read the file: No such file or directory"

    def test_not_utf8(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.csv", b"x,y,z,qw,qx,qy,qz\n0,0,0,1,0,0,0\n\xff\n")
        assert error_of(dio.read_csv, p) == f"{p}:3: not UTF-8 text (byte 0xff)"

    def test_unknown_format(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.csv", "x\n")
        assert error_of(dio.read_poses, p, "xyz") == (
            f"{p}: unknown format 'xyz'; expected one of: auto, csv, tum, eth, json, opencv-yaml"
        )
        assert error_of(dio.read_poses, p, "moveit") == (
            f"{p}: format 'moveit' does not fit here; expected one of: auto, csv, tum, eth, json, opencv-yaml"
        )
        assert error_of(dio.read_pose_pairs, p, "csv") == (
            f"{p}: format 'csv' does not fit here; expected one of: auto, moveit, camodocal"
        )
        assert error_of(dio.read_pose_pairs, p) == (
            f"{p}: holds one pose series (csv), not pairs; pairs are read from MoveIt JSON or camodocal YAML"
        )

    def test_unknown_unit(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.csv", "x,y,z,qw,qx,qy,qz\n0,0,0,1,0,0,0\n")
        with pytest.raises(DualQuatError, match=r"Expected `unit` to be 'm' or 'mm', got 'cm'\."):
            dio.read_csv(p, unit="cm")  # type: ignore[arg-type]
        with pytest.raises(DualQuatError, match=r"Expected `to_unit` to be 'm' or 'mm', got 'in'\."):
            dio.read_poses(p, to_unit="in")  # type: ignore[arg-type]

    def test_tum_errors(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.tum", "# timestamp tx ty tz qx qy qz qw\n1 0 0 0 0 0 0 1\n\n# c\n2 0 0 0 0 0 1\n")
        assert error_of(dio.read_tum, p) == f"{p}:5: expected 8 fields (timestamp, tx, ty, tz, qx, qy, qz, qw), got 7"
        p = write(tmp_path, "b.tum", "1 0 0 0 0 0 0 0\n")
        assert (
            error_of(dio.read_tum, p) == f"{p}:1: quaternion (qw, qx, qy, qz) has zero norm (not read as the identity)"
        )
        p = write(tmp_path, "c.tum", "1 0 0 x 0 0 0 1\n")
        assert error_of(dio.read_tum, p) == f"{p}:1: field 4 (tz) is not a number: 'x'"
        p = write(tmp_path, "d.tum", "# only a comment\n")
        assert error_of(dio.read_tum, p) == f"{p}: no poses in the file (it is empty)"
        assert error_of(dio.write_tum, str(tmp_path / "out.tum"), random_series(2, times=False)) == (
            f"{tmp_path / 'out.tum'}: a TUM file needs a timestamp on every line, and the poses have no times"
        )

    def test_eth_errors(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.csv", "1, 0, 0, 0, 0, 0, 0, 1\n2, 0, 0, 0, 0, 0, 0, inf\n")
        assert error_of(dio.read_eth, p) == f"{p}:2: field 8 (qw) is NaN or inf: 'inf'"
        p = write(tmp_path, "b.csv", "1, 0, 0, 0, 0, 0, 0, 1,\n")
        assert error_of(dio.read_eth, p) == f"{p}:1: expected 8 fields (t, x, y, z, qx, qy, qz, qw), got 9"
        p = write(tmp_path, "c.csv", "t,x,y,z,qx,qy,qz,qw\n")
        assert error_of(dio.read_eth, p) == f"{p}:1: field 1 (t) is not a number: 't'"
        p = write(tmp_path, "d.csv", "")
        assert error_of(dio.read_poses, p, "eth") == f"{p}: no poses in the file (it is empty)"

    def test_json_errors(self, tmp_path: Path) -> None:
        eye = np.eye(4).tolist()
        cases = [
            ("[\n  [[1, 0]],\n", ":3: not valid JSON: Expecting value (column 1)"),
            ("{}", " no 'poses' key in the JSON object (keys: none)"),
            ('{"a": 1, "b": 2}', " no 'poses' key in the JSON object (keys: 'a', 'b')"),
            ("[]", " no poses in the file (the list is empty)"),
            ("3", " the top level: expected a list of poses, got a number"),
            (
                f"[{eye}, [[1, 0, 0], [0, 1, 0], [0, 0, 1]]]",
                " [1]: expected a 4 x 4 matrix (a list of 4 rows of 4 numbers), got 3 rows of 3 numbers",
            ),
            (f"[{eye}, [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, true]]]", " [1][3][3]: not a number: true"),
            ('[[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, "0"], [0, 0, 0, 1]]]', ' [0][2][3]: not a number: "0"'),
            ("[[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, NaN], [0, 0, 0, 1]]]", " [0][2][3]: NaN or inf"),
            (
                f"[{eye}, [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]]]",
                " [1]: the 3 x 3 block is a reflection: det = -1, max|R^T R - I| = 0 (tolerance 0.001)",
            ),
            ('{"poses": [' + str(eye) + '], "times": [1, 2]}', ' ["times"] has 2 entries but there are 1 poses'),
            ('{"poses": [' + str(eye) + '], "times": ["1"]}', ' ["times"][0]: not a number: "1"'),
            ('{"poses": [' + str(eye) + '], "times": 1}', ' ["times"]: expected a list of numbers, got a number'),
            (
                f"[[{eye}, {eye}]]",
                " holds pairs of matrices (MoveIt samples); read it with read_moveit_samples or read_pose_pairs "
                + PAIRS_HINT,
            ),
            ("", " no poses in the file (it is empty)"),
        ]
        for k, (text, problem) in enumerate(cases):
            p = write(tmp_path, f"{k}.json", text)
            where = problem if problem.startswith(":") else ":" + problem
            assert error_of(dio.read_json, p) == f"{p}{where}", text

    def test_json_object_with_a_named_list(self, tmp_path: Path) -> None:
        T = random_poses(2)
        p = write(tmp_path, "a.json", '{"transforms": ' + str(T.tolist()) + "}")
        assert_array_equal(dio.read_json(p, key="transforms").poses, T)
        p2 = write(tmp_path, "b.json", str(T.tolist()))
        assert error_of(dio.read_json, p2, key="poses") == (
            f"{p2}: the top level is a list of length 2, not an object with the key 'poses'"
        )

    def test_moveit_errors(self, tmp_path: Path) -> None:
        eye = np.eye(4).tolist()
        bad = np.eye(4)
        bad[3, 0] = 1.0
        p = write(tmp_path, "a.json", str([[eye, eye], [eye, bad.tolist()]]))
        assert error_of(dio.read_moveit_samples, p) == (
            f"{p}: [1][1]: not a rigid transform: the bottom row is (1.0, 0.0, 0.0, 1.0), not (0, 0, 0, 1)"
        )
        p = write(tmp_path, "b.json", str([[eye, eye], [eye]]))
        assert error_of(dio.read_moveit_samples, p) == (
            f"{p}: [1]: expected a pair [T_base_effector, T_sensor_object], got a list of length 1"
        )


CAMO = """%YAML:1.0
frameCount: 2
T1_0: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [ 1., 0., 0., 0.5,
       0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1. ]
T2_0: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [ 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1. ]
T1_1: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [ 0., -1., 0., 0., 1., 0., 0., 0., 0., 0., 1., -2.5e-01, 0., 0., 0., 1. ]
T2_1: !!opencv-matrix
   rows: 4
   cols: 4
   dt: d
   data: [ 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1. ]
"""


class TestOpenCvYaml:
    def test_reads_the_subset(self, tmp_path: Path) -> None:
        text = (
            '%YAML:1.0\n---\n# comment\ncount: 3\nname: "cam 1"\nscale: -1.5e-3\nvec: [ 1, 2.,\n  .5 ]\n'
            "K: !!opencv-matrix\n   rows: 2\n   cols: 3\n   dt: f\n   data: [ 1., 2., 3., 4., 5., .Nan ]\n"
            "I: !!opencv-matrix\n   rows: 1\n   cols: 2\n   dt: i\n   data: [ 7, -8 ]\n"
            "E: !!opencv-matrix\n   rows: 0\n   cols: 0\n   dt: d\n   data: [  ]\n"
        )
        d = dio.read_opencv_yaml(write(tmp_path, "a.yml", text))
        assert list(d) == ["count", "name", "scale", "vec", "K", "I", "E"]
        assert d["count"].shape == () and d["count"].dtype.kind == "i" and int(d["count"]) == 3
        assert str(d["name"]) == "cam 1"
        assert float(d["scale"]) == -1.5e-3
        assert_array_equal(d["vec"], [1.0, 2.0, 0.5])
        assert d["K"].dtype == np.float32 and d["K"].shape == (2, 3)
        assert_array_equal(d["K"][0], [1, 2, 3]) and np.isnan(d["K"][1, 2])
        assert d["I"].dtype == np.int32 and d["I"].tolist() == [[7, -8]]
        assert d["E"].shape == (0, 0)

    def test_camodocal_layout(self, tmp_path: Path) -> None:
        r, c = dio.read_camodocal_pairs(write(tmp_path, "a.yml", CAMO))
        assert r.format == c.format == "camodocal" and len(r) == len(c) == 2
        assert_array_equal(r.translations, [[0.5, 0, 0], [0, 0, -0.25]])
        assert_array_equal(r.rotations[1], [[0, -1, 0], [1, 0, 0], [0, 0, 1]])
        assert_array_equal(c.poses, np.broadcast_to(np.eye(4), (2, 4, 4)))
        # one side of it as a series
        assert_array_equal(dio.read_opencv_poses(write(tmp_path, "b.yml", CAMO), prefix="T2").poses, c.poses)

    @pytest.mark.parametrize(
        ("text", "problem"),
        [
            (
                "frameCount: 2\n",
                "1: not an OpenCV FileStorage YAML file: the first line is 'frameCount: 2', not '%YAML:1.0'",
            ),
            ("%YAML:1.0\nx: 1\nx: 2\n", "3: the key 'x' is given twice (lines 2 and 3)"),
            ("%YAML:1.0\nm:\n  a: 1\n", "2: unsupported value of 'm': nested mappings and sequences are not read"),
            (
                "%YAML:1.0\nm: !!opencv-nd-matrix\n",
                "2: unsupported type '!!opencv-nd-matrix' of 'm' (only !!opencv-matrix)",
            ),
            ("%YAML:1.0\n  x: 1\n", "2: unexpected indented line: 'x: 1'"),
            ("%YAML:1.0\nv: [ 1, 2,\n 3\n", "2: a '[' list that is never closed with ']'"),
            ("%YAML:1.0\nv: [ 1, , 2 ]\n", "2: an empty item in a [ ... ] list"),
            ("%YAML:1.0\nv: [ 1, 2 ] x\n", "2: unexpected text after ']': 'x'"),
            ("%YAML:1.0\nv: [ 1,\n two ]\n", "3: not a number: 'two'"),
            (
                "%YAML:1.0\nM: !!opencv-matrix\n   rows: 2\n   cols: 2\n   dt: d\n   data: [ 1, 2,\n 3 ]\n",
                "6: the matrix 'M' has 3 numbers but rows x cols = 2 x 2 = 4",
            ),
            (
                "%YAML:1.0\nM: !!opencv-matrix\n   rows: 2\n   dt: d\n   data: [ 1, 2 ]\n",
                "2: the matrix 'M' has no cols",
            ),
            (
                "%YAML:1.0\nM: !!opencv-matrix\n   rows: 2\n   cols: 1\n   dt: 3d\n   data: [ 1, 2 ]\n",
                "5: unsupported dt '3d' of the matrix 'M' (one channel of ucwsifd)",
            ),
            (
                "%YAML:1.0\nM: !!opencv-matrix\n   rows: 1.5\n   cols: 1\n   dt: d\n   data: [ 1 ]\n",
                "3: rows of the matrix 'M' is not a non-negative integer: '1.5'",
            ),
            (
                "%YAML:1.0\nM: !!opencv-matrix\n   rows: 1\n   cols: 1\n   dt: i\n   data: [ 1.5 ]\n",
                "6: not an integer in the 'i' matrix 'M': '1.5'",
            ),
            (
                "%YAML:1.0\nM: !!opencv-matrix\n   rows: 1\n   cols: 1\n   step: 8\n",
                "5: unknown field 'step' in the matrix 'M' (expected rows, cols, dt, data)",
            ),
            ("%YAML:1.0\nM: !!opencv-matrix\n   rows: 1\n   rows: 1\n", "4: 'rows' given twice in the matrix 'M'"),
            (
                "%YAML:1.0\nM: !!opencv-matrix\n   rows: 1\n   cols: 1\n   dt: d\n   data: 1\n",
                "6: expected 'data: [ ... ]' in the matrix 'M'",
            ),
            ("%YAML:1.0\n- 1\n", "2: expected 'name: value' at the top level, got '- 1'"),
        ],
    )
    def test_parse_errors(self, tmp_path: Path, text: str, problem: str) -> None:
        p = write(tmp_path, "a.yml", text)
        assert error_of(dio.read_opencv_yaml, p) == f"{p}:{problem}"

    def test_empty(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.yml", "\n\n")
        assert error_of(dio.read_opencv_yaml, p) == f"{p}: no poses in the file (it is empty)"

    def test_camodocal_errors(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.yml", CAMO.replace("frameCount: 2\n", ""))
        assert error_of(dio.read_camodocal_pairs, p) == f"{p}: no 'frameCount' entry"
        p = write(tmp_path, "b.yml", CAMO.replace("frameCount: 2", "frameCount: 3"))
        assert error_of(dio.read_camodocal_pairs, p) == f"{p}: no matrix 'T1_2' (expected T1_0 .. T1_2)"
        p = write(tmp_path, "c.yml", CAMO.replace("frameCount: 2", "frameCount: 1"))
        assert error_of(dio.read_camodocal_pairs, p) == f"{p}:14: T1_1 is beyond the 1 poses that frameCount announces"
        p = write(tmp_path, "d.yml", CAMO.replace("frameCount: 2", "frameCount: two"))
        assert error_of(dio.read_camodocal_pairs, p) == f"{p}:2: frameCount is not a positive integer: 'two'"
        p = write(tmp_path, "e.yml", CAMO.replace("0., -1., 0., 0., 1., 0.,", "0., 1., 0., 0., 1., 0.,"))
        assert error_of(dio.read_camodocal_pairs, p) == (
            f"{p}:14: T1_1: the 3 x 3 block is a reflection: det = -1, max|R^T R - I| = 0 (tolerance 0.001)"
        )
        p = write(
            tmp_path,
            "f.yml",
            CAMO.replace(
                "   rows: 4\n   cols: 4\n   dt: d\n"
                "   data: [ 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1. ]\nT1_1",
                "   rows: 2\n   cols: 2\n   dt: d\n   data: [ 1., 0., 0., 1. ]\nT1_1",
            ),
        )
        assert error_of(dio.read_camodocal_pairs, p) == f"{p}:9: T2_0 is not a 4 x 4 matrix: shape (2, 2)"
        p = write(tmp_path, "g.yml", CAMO.replace("0., 0., 1., -2.5e-01", "0., 0., 1., -.inf"))
        assert error_of(dio.read_camodocal_pairs, p) == f"{p}:14: T1_1 holds NaN or inf"

    def test_series_errors(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.yml", CAMO)
        assert error_of(dio.read_poses, p, "opencv-yaml") == (
            f"{p}: no matrices T_0, T_1, ... (keys: frameCount, T1_0, T2_0, T1_1, T2_1); "
            "for camodocal pairs use read_camodocal_pairs"
        )
        assert (
            error_of(dio.read_poses, p)
            == f"{p}: holds pose pairs (camodocal); read it with read_pose_pairs {PAIRS_HINT}"
        )
        s = random_series(3)
        dio.write_opencv_yaml(tmp_path / "b.yml", s)
        text = (tmp_path / "b.yml").read_text().replace("rows: 3\n   cols: 1", "rows: 2\n   cols: 1")
        text = text.replace("   data: [ " + repr(float(s.times[0])), "   data: [ ")  # type: ignore[index]
        p = write(tmp_path, "c.yml", text.replace("[ , ", "[ "))
        line = next(k for k, t in enumerate(text.splitlines(), 1) if t.startswith("times"))
        assert error_of(dio.read_poses, p) == f"{p}:{line}: times has 2 entries but there are 3 poses"


# ----------------------------------------------------------------------------- units and direction


class TestUnitsAndInvert:
    def test_mm_to_m_and_back(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.csv", "t,x,y,z,qw,qx,qy,qz\n0,1500,-2.5,0.125,1,0,0,0\n")
        mm = dio.read_csv(p, unit="mm")
        assert mm.unit == "mm"
        assert_array_equal(mm.translations, [[1500, -2.5, 0.125]])
        m = dio.read_csv(p, unit="mm", to_unit="m")
        assert m.unit == "m"
        assert_array_equal(m.translations, [[1.5, -0.0025, 0.000125]])
        assert_array_equal(m.rotations, mm.rotations)
        back = dio.read_poses(p, unit="m", to_unit="mm")
        assert_array_equal(back.translations, [[1.5e6, -2500.0, 125.0]])

    def test_write_in_another_unit(self, tmp_path: Path) -> None:
        s = random_series(4)
        for fmt, (writer, reader, name) in WRITERS.items():
            writer(tmp_path / name, s, unit="mm")
            r = reader(tmp_path / name, unit="mm", to_unit="m")
            assert_allclose(r.translations, s.translations, rtol=2 * EPS, atol=0, err_msg=fmt)

    def test_invert(self, tmp_path: Path) -> None:
        s = random_series(6)
        for fmt, (writer, reader, name) in WRITERS.items():
            writer(tmp_path / name, s)
            inv = reader(tmp_path / name, invert=True)
            assert_allclose(inv.poses, inverse(s.poses), rtol=0, atol=16 * EPS, err_msg=fmt)
            assert_allclose(inv.poses @ s.poses, np.broadcast_to(np.eye(4), s.poses.shape), rtol=0, atol=16 * EPS)
            both = reader(tmp_path / name, invert=True, unit="m", to_unit="mm")
            assert_allclose(both.poses, inverse(s.to_unit("mm").poses), rtol=1e-14, atol=1e-12)

    def test_invert_pairs(self, tmp_path: Path) -> None:
        r, c = random_series(3, 1, times=False), random_series(3, 2, times=False)
        dio.write_moveit_samples(tmp_path / "p.json", r, c)
        r2, c2 = dio.read_pose_pairs(tmp_path / "p.json", invert_camera=True)
        assert_array_equal(r2.poses, r.poses)
        assert_allclose(c2.poses, inverse(c.poses), rtol=0, atol=16 * EPS)


# ----------------------------------------------------------------------------- atomic writes


def _listing(d: Path) -> list[str]:
    return sorted(os.listdir(d))


class TestAtomicWrites:
    def test_failure_mid_write_leaves_nothing(self, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
        calls = {"n": 0}
        real = table_mod.format_float

        def failing(x: float) -> str:
            calls["n"] += 1
            if calls["n"] > 20:  # a few rows are written, then the disk "fails"
                raise OSError(28, "No space left on device")
            return real(x)

        monkeypatch.setattr(table_mod, "format_float", failing)
        p = tmp_path / "out.csv"
        msg = error_of(dio.write_csv, p, random_series(10))
        assert msg == f"{p}: cannot write the file: No space left on device"
        assert _listing(tmp_path) == []

    def test_failure_mid_write_keeps_the_old_file(self, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
        p = tmp_path / "out.csv"
        p.write_text("old\n")
        monkeypatch.setattr(table_mod, "format_float", lambda x: 1 / 0)
        with pytest.raises(ZeroDivisionError):
            dio.write_csv(p, random_series(3), overwrite=True)
        assert p.read_text() == "old\n" and _listing(tmp_path) == ["out.csv"]

    def test_failing_rename(self, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
        p = tmp_path / "out.json"
        p.write_text("old\n")

        def no_replace(a: Any, b: Any) -> None:
            raise OSError(13, "Permission denied")

        monkeypatch.setattr(atomic_mod.os, "replace", no_replace)
        assert error_of(dio.write_json, p, random_series(3), overwrite=True) == (
            f"{p}: cannot write the file: Permission denied"
        )
        assert p.read_text() == "old\n" and _listing(tmp_path) == ["out.json"]

    def test_exception_inside_the_block(self, tmp_path: Path) -> None:
        p = tmp_path / "a.txt"
        with pytest.raises(RuntimeError, match="boom"), atomic_mod.atomic_writer(p) as f:
            f.write("half")
            raise RuntimeError("boom")
        assert _listing(tmp_path) == []

    def test_a_file_that_appears_meanwhile_is_not_replaced(self, tmp_path: Path) -> None:
        p = tmp_path / "a.txt"
        with pytest.raises(PoseFileError) as info, atomic_mod.atomic_writer(p) as f:
            f.write("new\n")
            p.write_text("theirs\n")
        assert str(info.value) == f"{p}: {EXISTS}"
        assert p.read_text() == "theirs\n" and _listing(tmp_path) == ["a.txt"]

    def test_without_hard_links(self, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
        def no_link(a: Any, b: Any) -> None:
            raise OSError(1, "Operation not permitted")

        monkeypatch.setattr(atomic_mod.os, "link", no_link)
        dio.write_csv(tmp_path / "a.csv", random_series(2))
        assert _listing(tmp_path) == ["a.csv"]
        assert len(dio.read_csv(tmp_path / "a.csv")) == 2

    def test_new_file_mode_follows_the_umask(self, tmp_path: Path) -> None:
        old = os.umask(0o022)
        try:
            dio.write_csv(tmp_path / "a.csv", random_series(2))
        finally:
            os.umask(old)
        assert (tmp_path / "a.csv").stat().st_mode & 0o777 == 0o644

    def test_refuses_to_overwrite(self, tmp_path: Path) -> None:
        p = tmp_path / "a.csv"
        p.write_text("keep\n")
        for fmt, (writer, _, _) in WRITERS.items():
            assert error_of(writer, p, random_series(2)) == f"{p}: {EXISTS}"
            assert p.read_text() == "keep\n", fmt
        dio.write_csv(p, random_series(2), overwrite=True)
        assert p.read_text().startswith("t,x,y,z,qw,qx,qy,qz\n")
        assert _listing(tmp_path) == ["a.csv"]

    def test_never_overwrites_a_protected_input(self, tmp_path: Path) -> None:
        p = tmp_path / "in.csv"
        dio.write_csv(p, random_series(2))
        text = p.read_text()
        other = tmp_path / "sub" / ".." / "in.csv"
        (tmp_path / "sub").mkdir()
        assert error_of(dio.write_csv, other, random_series(3), overwrite=True, protect=(p,)) == (
            f"{other}: refusing to overwrite an input file"
        )
        assert p.read_text() == text

    def test_directory_and_missing_directory(self, tmp_path: Path) -> None:
        assert error_of(dio.write_csv, tmp_path, random_series(2), overwrite=True) == f"{tmp_path}: is a directory"
        p = tmp_path / "no" / "a.csv"
        assert error_of(dio.write_csv, p, random_series(2)) == (
            f"{p}: cannot write in {str(tmp_path / 'no')!r}: No such file or directory"
        )


# ----------------------------------------------------------------------------- dispatch and convert


class TestDispatchAndConvert:
    def test_detect_format(self, tmp_path: Path) -> None:
        s = random_series(2)
        dio.write_csv(tmp_path / "a.csv", s)
        dio.write_tum(tmp_path / "a.tum", s)
        dio.write_json(tmp_path / "a.json", s)
        dio.write_opencv_yaml(tmp_path / "a.yaml", s)
        dio.write_moveit_samples(tmp_path / "p.json", s, s)
        dio.write_camodocal_pairs(tmp_path / "p.yml", s, s)
        got = {n: dio.detect_format(tmp_path / n) for n in ("a.csv", "a.tum", "a.json", "a.yaml", "p.json", "p.yml")}
        assert got == {
            "a.csv": "csv",
            "a.tum": "tum",
            "a.json": "json",
            "a.yaml": "opencv-yaml",
            "p.json": "moveit",
            "p.yml": "camodocal",
        }
        # the content decides, not the extension (except .tum)
        os.rename(tmp_path / "a.json", tmp_path / "a.dat")
        assert dio.detect_format(tmp_path / "a.dat") == "json"
        p = write(tmp_path, "bad.json", "[1,\n2,,]")
        assert error_of(dio.detect_format, p) == f"{p}:2: not valid JSON: Expecting value (column 3)"
        p = write(tmp_path, "empty.csv", " \n")
        assert error_of(dio.detect_format, p) == f"{p}: no poses in the file (it is empty)"

    def test_write_poses_by_extension(self, tmp_path: Path) -> None:
        s = random_series(3)
        assert [dio.write_poses(tmp_path / n, s) for n in ("a.csv", "a.tum", "a.json", "a.yml", "a.YAML")] == [
            "csv",
            "tum",
            "json",
            "opencv-yaml",
            "opencv-yaml",
        ]
        p = tmp_path / "a.txt"
        assert error_of(dio.write_poses, p, s) == (
            f"{p}: cannot tell the format from the extension '.txt'; pass one of: csv, tum, json, opencv-yaml"
        )
        assert dio.write_poses(p, s, "tum") == "tum"
        assert error_of(dio.write_poses, tmp_path / "b.csv", s, "eth") == (
            f"{tmp_path / 'b.csv'}: format 'eth' does not fit here; expected one of: auto, csv, tum, json, opencv-yaml"
        )
        assert dio.write_pose_pairs(tmp_path / "p.json", s, s) == "moveit"
        assert dio.write_pose_pairs(tmp_path / "p.yaml", s, s) == "camodocal"
        assert error_of(dio.write_pose_pairs, tmp_path / "p.csv", s, s) == (
            f"{tmp_path / 'p.csv'}: cannot tell the format from the extension '.csv'; pass one of: moveit, camodocal"
        )

    def test_convert_chain(self, tmp_path: Path) -> None:
        s = random_series(8, seed=11)
        dio.write_csv(tmp_path / "a.csv", s)
        out = dio.convert(tmp_path / "a.csv", tmp_path / "b.tum")
        assert isinstance(out, PoseSeries) and out.format == "csv"
        dio.convert(tmp_path / "b.tum", tmp_path / "c.json")
        dio.convert(tmp_path / "c.json", tmp_path / "d.yml")
        dio.convert(tmp_path / "d.yml", tmp_path / "e.csv")
        e = dio.read_poses(tmp_path / "e.csv")
        assert_array_equal(e.times, s.times)
        assert_array_equal(e.translations, s.translations)
        assert_allclose(e.rotations, s.rotations, rtol=0, atol=ROT_TOL)

    def test_convert_units_invert_and_eth(self, tmp_path: Path) -> None:
        p = write(tmp_path, "eth.csv", "1.5, 1000, 0, -250, 0, 0, 0.6, 0.8\n")
        dio.convert(p, tmp_path / "o.csv", in_format="eth", unit="mm", to_unit="m", invert=True)
        assert (tmp_path / "o.csv").read_text().splitlines()[0] == "t,x,y,z,qw,qx,qy,qz"
        o = dio.read_csv(tmp_path / "o.csv")
        R = _pose((0.8, 0, 0, 0.6), (0, 0, 0))[:3, :3]
        assert_allclose(o.rotations[0], R.T, rtol=0, atol=2 * EPS)
        assert_allclose(o.translations[0], -R.T @ [1.0, 0.0, -0.25], rtol=0, atol=2 * EPS)
        assert_array_equal(o.times, [1.5])

    def test_convert_pairs(self, tmp_path: Path) -> None:
        r, c = random_series(4, 1, times=False), random_series(4, 2, times=False)
        dio.write_moveit_samples(tmp_path / "p.json", r, c)
        out = dio.convert(tmp_path / "p.json", tmp_path / "p.yml", to_unit="mm", invert_robot=True)
        assert isinstance(out, tuple)
        r2, c2 = dio.read_camodocal_pairs(tmp_path / "p.yml", unit="mm")
        assert_allclose(r2.poses, inverse(r.to_unit("mm").poses), rtol=1e-15, atol=1e-12)
        assert_array_equal(c2.poses, c.to_unit("mm").poses)
        p = tmp_path / "q.csv"
        assert error_of(dio.convert, tmp_path / "p.json", p) == (
            f"{p}: cannot tell the format from the extension '.csv'; pass one of: moveit, camodocal"
        )
        with pytest.raises(DualQuatError, match=r"`invert` \(--invert\) applies to single-series files"):
            dio.convert(tmp_path / "p.json", tmp_path / "x.json", invert=True)
        dio.write_csv(tmp_path / "s.csv", r)
        with pytest.raises(
            DualQuatError,
            match=r"`invert_robot` / `invert_camera` \(--invert-robot / --invert-camera\) apply to pair ",
        ):
            dio.convert(tmp_path / "s.csv", tmp_path / "x.json", invert_camera=True)
        assert not (tmp_path / "x.json").exists()

    def test_convert_never_overwrites_its_input(self, tmp_path: Path) -> None:
        p = tmp_path / "a.csv"
        dio.write_csv(p, random_series(2))
        text = p.read_text()
        assert error_of(dio.convert, p, p, overwrite=True) == f"{p}: refusing to overwrite an input file"
        q = tmp_path / "b.csv"
        q.write_text("x\n")
        assert error_of(dio.convert, p, q) == f"{q}: {EXISTS}"
        assert p.read_text() == text and q.read_text() == "x\n"
        dio.convert(p, q, overwrite=True)
        assert_allclose(dio.read_csv(q).poses, dio.read_csv(p).poses, rtol=0, atol=ROT_TOL)

    def test_convert_checks_the_output_before_reading(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.csv", "not even a pose file\n")
        out = tmp_path / "b.txt"
        assert error_of(dio.convert, p, out) == (
            f"{out}: cannot tell the format from the extension '.txt'; pass one of: csv, tum, json, opencv-yaml"
        )
        assert error_of(dio.convert, p, tmp_path / "b.csv", out_format="xml") == (
            f"{tmp_path / 'b.csv'}: unknown format 'xml'; expected one of: auto, csv, tum, json, opencv-yaml"
        )
        assert _listing(tmp_path) == ["a.csv"]

    def test_convert_a_bad_input_writes_nothing(self, tmp_path: Path) -> None:
        p = write(tmp_path, "a.csv", "x,y,z,qw,qx,qy,qz\n0,0,0,1,0,0,0\n0,0,0,0,0,0,0\n")
        assert error_of(dio.convert, p, tmp_path / "b.json") == (
            f"{p}:3: quaternion (qw, qx, qy, qz) has zero norm (not read as the identity)"
        )
        assert _listing(tmp_path) == ["a.csv"]


# ----------------------------------------------------------------------------- time order


class TestSortAndDeduplicate:
    def test_sorts_and_keeps_the_first_of_each_time(self) -> None:
        T = random_poses(7, seed=4)
        T[3] = T[2]  # a repeated message: same time, same pose
        t = [0.0, 2.0, 1.0, 1.0, 3.0, 3.0, 2.5]
        s = PoseSeries(T, t, source="x.csv", format="csv", unit="mm")
        out, rep = dio.sort_and_deduplicate(s)
        assert_array_equal(out.times, [0.0, 1.0, 2.0, 2.5, 3.0])
        assert_array_equal(out.poses, T[[0, 2, 1, 6, 4]])
        assert (out.source, out.format, out.unit) == ("x.csv", "csv", "mm")
        assert rep == dio.TimeOrderReport(
            n_input=7,
            n_output=5,
            n_out_of_order=2,
            first_out_of_order=2,
            n_duplicates=2,
            n_conflicting=1,
            duplicate_times=(1.0, 3.0),
        )
        assert rep.changed
        assert str(rep) == (
            "7 poses: 2 out of time order, 2 with a repeated timestamp dropped (1 of them with a different pose); "
            "5 kept"
        )

    def test_clean_series_is_returned_as_it_is(self) -> None:
        s = random_series(5)
        out, rep = dio.sort_and_deduplicate(s)
        assert out is s and not rep.changed and rep.first_out_of_order is None
        assert str(rep) == "5 poses, in time order, no repeated timestamps"

    def test_needs_times(self) -> None:
        with pytest.raises(DualQuatError, match=r"^The series read from a\.json has no times to sort by\.$"):
            dio.sort_and_deduplicate(PoseSeries([np.eye(4)], source="a.json"))


# ----------------------------------------------------------------------------- real data


def _angle_deg(T: np.ndarray) -> np.ndarray:
    c = (np.trace(T[..., :3, :3], axis1=-2, axis2=-1) - 1) / 2
    return np.degrees(np.arccos(np.clip(c, -1, 1)))


def _motion_angle_gap(r: PoseSeries, c: PoseSeries) -> np.ndarray:
    """|angle(A_i) - angle(B_i)| of consecutive motions: 0 for perfect eye-to-hand data (a screw invariant)."""
    A = r.poses[1:] @ np.linalg.inv(r.poses[:-1])
    B = c.poses[1:] @ np.linalg.inv(c.poses[:-1])
    return np.abs(_angle_deg(A) - _angle_deg(B))


def _from_zip(tmp_path: Path, zip_path: Path, member: str) -> Path:
    with zipfile.ZipFile(zip_path) as z:
        data = z.read(member)
    out = tmp_path / Path(member).name
    out.write_bytes(data)
    return out


class TestRealData:
    def test_moveit(self, data: Path) -> None:
        p = data / "moveit_eye_to_hand" / "pose_samples.json"
        robot, camera = dio.read_moveit_samples(p)
        assert len(robot) == len(camera) == 50
        assert robot.format == "moveit" and robot.unit == "m" and robot.times is None
        assert float(np.max(_core.rigiddefect(robot.poses))) < 1e-12
        assert float(np.max(_core.rigiddefect(camera.poses))) < 1e-12
        assert robot.poses[0, 0, 0] == -0.7577318022980202 and robot.poses[0, 0, 3] == 0.263275187959874
        assert camera.poses[0, 2, 3] == 0.9215995861113058
        # consistent eye-to-hand data: robot and camera motions turn by the same angles
        assert float(np.max(_motion_angle_gap(robot, camera))) < 0.2
        assert dio.detect_format(p) == "moveit"
        r2, _ = dio.read_pose_pairs(p)
        assert_array_equal(r2.poses, robot.poses)

    def test_camodocal(self, data: Path) -> None:
        p = data / "camodocal_eye_to_hand" / "TransformPairsInput.yml"
        robot, camera = dio.read_camodocal_pairs(p)
        assert len(robot) == len(camera) == 42 and robot.format == "camodocal"
        assert robot.poses[0, 0, 0] == 6.3848318753984534e-01 and robot.poses[0, 2, 3] == 2.6138077789285857e-01
        assert camera.poses[41, 0, 0] == 1.2167610166244780e-01
        gap = _motion_angle_gap(robot, camera)
        assert float(np.median(gap)) < 2.0 and float(np.max(gap)) > 10.0  # noisy, with a gross outlier
        raw = dio.read_opencv_yaml(p)
        assert len(raw) == 85 and int(raw["frameCount"]) == 42
        x = dio.read_opencv_yaml(data / "camodocal_eye_to_hand" / "CalibratedTransform.yml")
        assert list(x) == ["ArmTipToMarkerTagTransform"]
        assert x["ArmTipToMarkerTagTransform"][1, 3] == 8.3531588496032982e-02

    def test_camodocal_against_opencv(self, data: Path) -> None:
        cv2 = pytest.importorskip("cv2")
        p = data / "camodocal_eye_to_hand" / "TransformPairsInput.yml"
        ours = dio.read_opencv_yaml(p)
        fs = cv2.FileStorage(str(p), cv2.FILE_STORAGE_READ)
        if not fs.isOpened():
            pytest.skip("this OpenCV cannot read the file")
        for key, value in ours.items():
            if value.ndim == 2:
                assert_array_equal(fs.getNode(key).mat(), value)
        fs.release()

    def test_eth_from_zip(self, data: Path, tmp_path: Path) -> None:
        z = data / "ethz_asl" / "robot_arm_w_color_camera_real.zip"
        robot = dio.read_poses(
            _from_zip(tmp_path, z, "robot_arm/robot_arm_complete_bag_color_and_ir_base_link_sr300_hinge.csv"), "eth"
        )
        camera = dio.read_eth(_from_zip(tmp_path, z, "robot_arm/robot_arm_complete_bag_color_and_ir_target_ir.csv"))
        assert len(robot) == 2817 and len(camera) == 1703 and robot.format == "eth"
        assert robot.times is not None and robot.times[0] == 1487321563.68
        assert_array_equal(robot.translations[0], [0.617706133479, 0.0325781567496, 0.89193495921])
        _, rep = dio.sort_and_deduplicate(robot)
        assert not rep.changed
        # auto never reads a headerless CSV
        p = tmp_path / "robot_arm_complete_bag_color_and_ir_target_ir.csv"
        assert error_of(dio.read_poses, p) == f"{p}:1: {HEADERLESS}"

    def test_eth_unsorted_and_duplicates(self, data: Path, tmp_path: Path) -> None:
        z = data / "ethz_asl" / "robot_arm_w_color_camera_sim.zip"
        hand = dio.read_eth(_from_zip(tmp_path, z, "robot_arm_w_color_camera_sim/robot_arm_sim_hand.csv"))
        assert len(hand) == 3488
        out, rep = dio.sort_and_deduplicate(hand)
        assert (rep.n_input, rep.n_output, rep.n_out_of_order, rep.n_duplicates, rep.n_conflicting) == (
            3488,
            2124,
            470,
            1364,
            0,
        )
        assert rep.first_out_of_order == 16
        assert out.times is not None and bool(np.all(np.diff(out.times) > 0))
        z = data / "ethz_asl" / "prime_sense_color_w_vicon_1.zip"
        vicon = dio.read_eth(_from_zip(tmp_path, z, "prime_sense_1/2017-04-09-18-13-10_vicon_prime_sense.csv"))
        _, rep = dio.sort_and_deduplicate(vicon)
        assert (rep.n_input, rep.n_output, rep.n_out_of_order, rep.n_duplicates, rep.n_conflicting) == (
            7093,
            7088,
            0,
            5,
            5,
        )
        assert rep.duplicate_times[:3] == (1491754402.09, 1491754421.66, 1491754450.21)

    def test_eth_empty_camera_file(self, data: Path, tmp_path: Path) -> None:
        z = data / "ethz_asl" / "1_falcon.zip"
        p = _from_zip(tmp_path, z, "1_falcon_merged-2017-04-07-12-16-44_W_d.csv")
        assert error_of(dio.read_eth, p) == f"{p}: no poses in the file (it is empty)"

    def test_convert_real_files(self, data: Path, tmp_path: Path) -> None:
        src = data / "camodocal_eye_to_hand" / "TransformPairsInput.yml"
        dio.convert(src, tmp_path / "pairs.json")
        r, c = dio.read_pose_pairs(tmp_path / "pairs.json")
        r0, c0 = dio.read_camodocal_pairs(src)
        assert_array_equal(r.poses, r0.poses)
        assert_array_equal(c.poses, c0.poses)
