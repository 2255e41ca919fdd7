"""Matrices and quaternions as real files print them (issue 12, part 1).

One mechanism (:mod:`dualquat._repair`) at every boundary: the readers, the hand-eye
entry points and ``DualQuaternion.from_matrix(..., normalize=True)`` accept a rotation
within the limit (default 1e-3: matrices printed with 4 significant digits), replace it
by the nearest rotation, and say so (``PoseSeries.repairs``, ``HandEyeResult.repairs``,
the CLI summary, the result file, the report); beyond the limit (a scaled, sheared or
reflected matrix) the error names the pose, its defect and the limit.  The algebra stays
strict by default.  The bound of the module docstring is checked on random rotations
printed every way a program prints them, and on the shared real data sets printed with
6 and 4 significant digits.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.linalg import polar

from dualquat import DualQuaternion, _core
from dualquat import dual_quaternion as dqm
from dualquat import io as dio
from dualquat import quaternion as qt
from dualquat._repair import INPUT_TOL, ROUNDING, Repairs, check_tolerance, nearest_rotations
from dualquat.cli import main
from dualquat.errors import DualQuatError, NotRotationError, NotUnitError, PoseFileError
from dualquat.handeye import InputRepairs, calibrate, simulate, solve_axxb

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
MOVEIT = DATA / "moveit_eye_to_hand" / "pose_samples.json"
CAMODOCAL = DATA / "camodocal_eye_to_hand" / "TransformPairsInput.yml"

#: How programs print a number with 4 significant digits (or 4 decimals: the same ε for |x| <= 1).
PRINT_4 = ("{:.4g}", "{:.3e}", "{:.4f}")


def printed(x: np.ndarray, fmt: str) -> np.ndarray:
    """`x` written with `fmt` and read back, as a file would hold it."""
    return np.vectorize(lambda v: float(fmt.format(v)))(np.asarray(x, dtype=np.float64))


def random_rotations(n: int, seed: int) -> np.ndarray:
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return qt.as_matrix(q / np.linalg.norm(q, axis=1, keepdims=True))


def random_poses(n: int, seed: int) -> np.ndarray:
    T = np.zeros((n, 4, 4))
    T[:, :3, :3] = random_rotations(n, seed)
    T[:, :3, 3] = np.random.default_rng(seed + 1).uniform(-1, 1, (n, 3))
    T[:, 3, 3] = 1.0
    return T


def orth_det(R: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``max|RᵀR - I|`` and ``|det R - 1|`` of ``(N, 3, 3)`` matrices (numpy, not the kernels)."""
    orth = np.abs(np.einsum("nki,nkj->nij", R, R) - np.eye(3)).max(axis=(1, 2))
    return orth, np.abs(np.linalg.det(R) - 1)


def need(path: Path) -> Path:
    if not path.is_file():
        pytest.skip(f"real data {path} not found (../shared/data)")
    return path


# -- the bound -------------------------------------------------------------------------


@pytest.mark.parametrize("fmt", PRINT_4)
def test_four_digit_matrices_stay_within_the_derived_bound(fmt: str) -> None:
    """ε = 5e-5: max|RᵀR - I| <= 2√3 ε + 3ε², |det R - 1| <= 3√3 ε + O(ε²); both below INPUT_TOL / 3."""
    eps = 0.5e-4
    R = printed(random_rotations(20000, seed=1), fmt)
    orth, det = orth_det(R)
    assert orth.max() <= 2 * np.sqrt(3) * eps + 3 * eps**2
    assert det.max() <= 3 * np.sqrt(3) * eps + 10 * eps**2
    assert max(orth.max(), det.max()) < INPUT_TOL / 3
    # and the kernel's defect is the larger of the two
    np.testing.assert_allclose(_core.rotdefect(R), np.maximum(orth, det), rtol=1e-6, atol=1e-15)


def test_four_digit_quaternions_stay_within_the_derived_bound() -> None:
    """| |q + δ|² - 1 | <= 4ε + 4ε² for ε = 5e-5."""
    eps = 0.5e-4
    q = np.random.default_rng(2).normal(size=(20000, 4))
    q = printed(q / np.linalg.norm(q, axis=1, keepdims=True), "{:.4f}")
    assert np.abs(np.einsum("ni,ni->n", q, q) - 1).max() <= 4 * eps + 4 * eps**2 < INPUT_TOL / 2


def test_nearest_rotation_is_the_polar_factor() -> None:
    R = printed(random_rotations(50, seed=3), "{:.4g}")
    got = nearest_rotations(R)
    for k in range(len(R)):
        u, _ = polar(R[k])
        np.testing.assert_allclose(got[k], u, rtol=0, atol=1e-14)
    orth, det = orth_det(got)
    assert orth.max() < 1e-14 and det.max() < 1e-14
    # and it moves a printed matrix by about its rounding only
    assert np.abs(got - random_rotations(50, seed=3)).max() < 2e-4


def test_check_tolerance() -> None:
    assert check_tolerance(1e-3) == 1e-3 and check_tolerance(0) == 0.0 and check_tolerance(0.1) == 0.1
    for bad in (0.5, -1e-3, float("nan"), float("inf"), "x", True, None):
        with pytest.raises(DualQuatError, match=r"^Expected `tol` to be a number from 0 to 0\.1 .*, got "):
            check_tolerance(bad)


def test_repairs_record() -> None:
    file = Repairs(20, 12, 3.14e-5, 1e-3)
    own = Repairs(20, 0, 2e-16, 1e-3)
    assert str(file) == "re-orthonormalised 12 of 20 poses (largest defect 3.1e-05, limit 1e-03)"
    assert file.then(own) == file and own.then(file) == file
    both = Repairs(20, 3, 4e-4, 1e-2, "normalised")
    assert file.then(both) == Repairs(20, 15, 4e-4, 1e-2, "re-orthonormalised or normalised")
    assert Repairs.none(5, 1e-3) == Repairs(5, 0, 0.0, 1e-3) and not Repairs.none(5, 1e-3).any
    assert file.as_dict() == {
        "poses": 20,
        "repaired": 12,
        "action": "re-orthonormalised",
        "largest_defect": 3.14e-5,
        "limit": 1e-3,
    }
    pair = InputRepairs(file, own)
    assert (
        str(pair) == "re-orthonormalised 12 of 20 robot poses and 0 camera poses (largest defect 3.1e-05, limit 1e-03)"
    )
    quats = InputRepairs(Repairs(20, 2, 1e-4, 1e-3, "normalised"), Repairs(20, 1, 1e-6, 1e-3))
    assert str(quats) == (
        "normalised 2 of 20 robot poses and re-orthonormalised 1 of 20 camera poses (largest defect 1e-04, limit 1e-03)"
    )
    assert InputRepairs(own, own).any is False and pair.any is True


# -- DualQuaternion.from_matrix --------------------------------------------------------


def test_from_matrix_is_strict_unless_asked() -> None:
    T = random_poses(6, seed=4)
    P = T.copy()
    P[:, :3, :3] = printed(T[:, :3, :3], "{:.4g}")
    defect = float(_core.rigiddefect(P).max())
    with pytest.raises(NotRotationError, match=r"^`T` is not a rigid transform at index \(\d,\): .*tolerance 1e-06\.$"):
        dqm.from_matrix(P)
    with pytest.raises(NotRotationError, match="tolerance 1e-06"):
        DualQuaternion.from_matrix(P)
    got = DualQuaternion.from_matrix(P, normalize=True)
    assert got.is_unit(tol=4e-16).all()
    # the projection first, then the strict conversion
    exact = P.copy()
    exact[:, :3, :3] = nearest_rotations(P[:, :3, :3])
    np.testing.assert_allclose(np.asarray(got), dqm.from_matrix(exact), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(dqm.from_matrix(P, normalize=True), np.asarray(got))
    # the limit can be set either way
    with pytest.raises(NotRotationError, match=rf"constraint error {defect:.3g} exceeds the tolerance 1e-05\."):
        dqm.from_matrix(P, 1e-5, normalize=True)
    assert dqm.is_unit(dqm.from_matrix(P, tol=1e-3)).all()  # strict conversion, looser tol: as before
    with pytest.raises(DualQuatError, match=r"Expected `tol` to be a number from 0 to 0\.1"):
        dqm.from_matrix(P, 0.5, normalize=True)
    # batch shape kept, a single matrix too
    assert DualQuaternion.from_matrix(P.reshape(2, 3, 4, 4), normalize=True).shape == (2, 3)
    assert DualQuaternion.from_matrix(P[0], normalize=True).shape == ()


@pytest.mark.parametrize(
    ("change", "what"),
    [("scale", "not a rotation"), ("shear", "not a rotation"), ("reflection", "a reflection"), ("bottom", "bottom")],
)
def test_what_printing_cannot_explain_is_refused(change: str, what: str, tmp_path: Path) -> None:
    T = random_poses(5, seed=5)
    if change == "scale":
        T[2, :3, :3] *= 1.001  # 0.1 %: |s² - 1| = 2e-3
    elif change == "shear":
        T[2, 0, 1] += 3e-3
    elif change == "reflection":
        T[2, :3, :3] = T[2, :3, :3] @ np.diag([1.0, 1.0, -1.0])
    else:
        T[2, 3, 0] = 1e-4  # a bottom row cannot be off by printing: held to 1e-6
    with pytest.raises(NotRotationError, match=r"^`T` is not a rigid transform at index \(2,\): "):
        dqm.from_matrix(T, normalize=True)
    with pytest.raises(NotRotationError, match=r"^`T_base_gripper` is not a rigid transform at index \(2,\): "):
        calibrate(T, random_poses(5, seed=6), "eye-in-hand")
    names = ",".join(f"T{i}{j}" for i in range(4) for j in range(4))
    text = names + "\n" + "\n".join(",".join(repr(float(v)) for v in m.ravel()) for m in T) + "\n"
    p = tmp_path / "a.csv"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(PoseFileError, match=rf"^{p}:4: ") as info:
        dio.read_csv(p)
    assert what in info.value.problem


# -- the readers -------------------------------------------------------------------------


def _csv_matrices(T: np.ndarray, fmt: str) -> str:
    names = ",".join(f"m{i}{j}" for i in range(3) for j in range(4))
    return names + "\n" + "\n".join(",".join(fmt.format(float(v)) for v in m[:3].ravel()) for m in T) + "\n"


def _opencv(T: np.ndarray, fmt: str) -> str:
    out = ["%YAML:1.0", "---", f"frameCount: {len(T)}"]
    for i, m in enumerate(T):
        body = ", ".join(fmt.format(float(v)) for v in m.ravel())
        out += [f"T_{i}: !!opencv-matrix", "   rows: 4", "   cols: 4", "   dt: d", f"   data: [ {body} ]"]
    return "\n".join(out) + "\n"


def _json(T: np.ndarray, fmt: str) -> str:
    return (
        "["
        + ",\n".join("[" + ", ".join("[" + ", ".join(fmt.format(v) for v in r) + "]" for r in m) + "]" for m in T)
        + "]\n"
    )


@pytest.mark.parametrize("fmt", PRINT_4)
@pytest.mark.parametrize(("name", "render"), [("a.csv", _csv_matrices), ("a.yml", _opencv), ("a.json", _json)])
def test_readers_accept_matrices_printed_with_4_digits(fmt: str, name: str, render: Any, tmp_path: Path) -> None:
    T = random_poses(30, seed=7)
    p = tmp_path / name
    p.write_text(render(T, fmt), encoding="utf-8")
    s = dio.read_poses(p)
    orth, det = orth_det(s.rotations)
    assert orth.max() < 1e-14 and det.max() < 1e-14
    assert np.abs(s.poses - T).max() < 2e-4  # the rounding, nothing more
    P = printed(T, fmt)
    expected = float(_core.rigiddefect(P).max())
    assert s.repairs is not None
    assert (s.repairs.n_poses, s.repairs.limit, s.repairs.action) == (30, 1e-3, "re-orthonormalised")
    assert s.repairs.n_repaired == int((_core.rigiddefect(P) > ROUNDING).sum()) >= 28
    assert s.repairs.max_defect == pytest.approx(expected, rel=1e-12)
    # a stricter limit, asked for, refuses the same file with the place, the defect and the limit
    with pytest.raises(PoseFileError, match=r"the 3 x 3 block is not a rotation: .*\(tolerance 1e-06\)"):
        dio.read_poses(p, tol=1e-6)


def test_quaternion_files_printed_with_4_digits_are_normalised(tmp_path: Path) -> None:
    T = random_poses(25, seed=8)
    q = qt.from_matrix(T[:, :3, :3])
    lines = [" ".join(f"{v:.4f}" for v in (k, *T[k, :3, 3], *q[k, 1:], q[k, 0])) for k in range(len(T))]
    p = tmp_path / "a.tum"
    p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    s = dio.read_tum(p)
    assert s.repairs is not None and s.repairs.action == "normalised" and s.repairs.n_repaired >= 20
    assert s.repairs.max_defect <= 4 * 0.5e-4 + 4 * 0.5e-8
    assert np.abs(qt.from_matrix(s.rotations) - qt.canonical(q)).max() < 2e-4
    assert "normalised" in repr(s)


def test_full_precision_files_need_no_repair(tmp_path: Path) -> None:
    """Written with repr (17 digits): every defect is rounding, nothing counted, and written back bit for bit."""
    s = dio.PoseSeries(random_poses(12, seed=9), np.arange(12.0))
    for name in ("a.csv", "a.tum", "a.json", "a.yml"):
        dio.write_poses(tmp_path / name, s)
        back = dio.read_poses(tmp_path / name)
        assert back.repairs is not None and back.repairs.n_repaired == 0 and back.repairs.max_defect < ROUNDING
    matrices = tmp_path / "m.csv"
    matrices.write_text(_csv_matrices(s.poses, "{!r}"), encoding="utf-8")
    np.testing.assert_array_equal(dio.read_csv(matrices).poses, s.poses)


def test_rotation_vectors_need_no_repair(tmp_path: Path) -> None:
    p = tmp_path / "r.csv"
    p.write_text("x,y,z,rx,ry,rz\n0,0,0,0.1,0.2,0.3\n1,2,3,0,0,0\n", encoding="utf-8")
    assert dio.read_csv(p).repairs == Repairs(2, 0, 0.0, 1e-3, "re-orthonormalised")


def test_repairs_survive_select_units_and_inversion(tmp_path: Path) -> None:
    p = tmp_path / "a.csv"
    p.write_text(_csv_matrices(random_poses(10, seed=10), "{:.4g}"), encoding="utf-8")
    s = dio.read_csv(p)
    for other in (s.select([0, 2]), s.to_unit("mm"), s.inverted(), dio.read_csv(p, unit="mm", to_unit="m")):
        assert other.repairs == s.repairs
    assert dio.PoseSeries(s.poses).repairs is None
    with pytest.raises(DualQuatError, match="Expected `repairs` to be a Repairs record or None, got dict"):
        dio.PoseSeries(s.poses, repairs={})  # type: ignore[arg-type]


# -- the hand-eye entry points -----------------------------------------------------------


@pytest.fixture(scope="module")
def scene() -> Any:
    return simulate("eye-in-hand", 15, robot_noise=(0.0, 0.0), camera_noise=(1e-5, 1e-5), seed=11)


def test_calibrate_accepts_printed_poses_and_counts_them(scene: Any) -> None:
    G4, C6 = printed(scene.T_base_gripper, "{:.4g}"), printed(scene.T_camera_target, "{:.6g}")
    with pytest.raises(
        NotRotationError, match=r"^`T_base_gripper` is not a rigid transform at index \(0,\): .*1e-06\.$"
    ):
        calibrate(G4, C6, "eye-in-hand", tol=1e-6)
    res = calibrate(G4, C6, "eye-in-hand")
    rep = res.repairs
    assert isinstance(rep, InputRepairs)
    n_g = int((_core.rigiddefect(G4) > ROUNDING).sum())
    n_c = int((_core.rigiddefect(C6) > ROUNDING).sum())
    assert (rep.robot.n_poses, rep.robot.n_repaired, rep.camera.n_repaired) == (15, n_g, n_c)
    assert n_g >= 14 and n_c >= 1
    assert rep.robot.max_defect == pytest.approx(float(_core.rigiddefect(G4).max()), rel=1e-12)
    # the answer: the truth within 3 of its reported sigmas (the rounding of 4 digits acts as noise)
    assert res.X_sigma is not None
    assert np.linalg.norm(res.X[:3, 3] - scene.X[:3, 3]) < 3 * res.X_sigma.translation
    angle = np.degrees(np.linalg.norm(qt.as_rotvec(qt.from_matrix(res.X[:3, :3].T @ scene.X[:3, :3]))))
    assert angle < 3 * res.X_sigma.rotation_deg
    exact = calibrate(scene.T_base_gripper, scene.T_camera_target, "eye-in-hand")
    assert exact.repairs is not None and not exact.repairs.any
    assert exact.repairs.robot.max_defect < ROUNDING


def test_dual_quaternion_inputs_are_normalised(scene: Any) -> None:
    dq = np.asarray(DualQuaternion.from_matrix(scene.T_base_gripper))
    noisy = dq * (1 + 2e-4)  # |q|² - 1 = 4e-4: within 1e-3
    res = calibrate(noisy, scene.T_camera_target, "eye-in-hand")
    assert res.repairs is not None
    assert (res.repairs.robot.n_repaired, res.repairs.robot.action) == (15, "normalised")
    with pytest.raises(NotUnitError, match=r"^`T_base_gripper` is not a unit dual quaternion at index \(0,\)"):
        calibrate(dq * 1.01, scene.T_camera_target, "eye-in-hand")


def test_solve_axxb_counts_both_sides(scene: Any) -> None:
    G = scene.T_base_gripper
    A = np.linalg.inv(G[:-1]) @ G[1:]
    B = scene.T_camera_target[:-1] @ np.linalg.inv(scene.T_camera_target[1:])
    res = solve_axxb(printed(A, "{:.5g}"), B)
    assert res.repairs is not None
    assert res.repairs.robot.n_repaired >= 13 and res.repairs.camera.n_repaired == 0
    assert np.abs(res.X - scene.X).max() < 5e-5  # measured 1.1e-5: 5-digit rounding and 1e-5 noise


def test_calibrate_with_series_includes_the_files_repairs(scene: Any, tmp_path: Path) -> None:
    robot, camera = tmp_path / "robot.csv", tmp_path / "camera.csv"
    robot.write_text(_csv_matrices(scene.T_base_gripper, "{:.4g}"), encoding="utf-8")
    camera.write_text(_csv_matrices(scene.T_camera_target, "{!r}"), encoding="utf-8")
    r, c = dio.read_csv(robot), dio.read_csv(camera)
    assert r.repairs is not None and r.repairs.n_repaired >= 14
    res = calibrate(r, c, "eye-in-hand")
    assert res.repairs is not None and res.repairs.robot == r.repairs  # calibrate itself had nothing to repair
    assert not res.repairs.camera.any and res.repairs.camera.n_poses == 15
    # the same poses as arrays: calibrate saw exact rotations, so only its own (empty) record
    arrays = calibrate(r.poses, c.poses, "eye-in-hand")
    assert arrays.repairs is not None and not arrays.repairs.any
    np.testing.assert_array_equal(arrays.X, res.X)


def test_streams_carry_the_files_repairs(tmp_path: Path) -> None:
    from dualquat.handeye.streams.simulation import simulate_streams

    sim = simulate_streams("eye-in-hand", seed=3)
    q = qt.from_matrix(sim.robot.rotations)
    lines = [
        " ".join(f"{v:.5f}" if 3 < k else repr(float(v)) for k, v in enumerate((t, *p, *qq[1:], qq[0])))
        for t, p, qq in zip(sim.robot.times, sim.robot.translations, q, strict=True)
    ]
    (tmp_path / "robot.tum").write_text("\n".join(lines) + "\n", encoding="utf-8")
    robot = dio.read_tum(tmp_path / "robot.tum")
    assert robot.repairs is not None and robot.repairs.any
    res = calibrate(robot, sim.camera, "eye-in-hand", time_offset=float(sim.time_offset))
    assert res.repairs is not None and res.repairs.robot == robot.repairs and not res.repairs.camera.any


# -- the command line --------------------------------------------------------------------


def test_cli_summary_result_file_and_report_say_what_was_done(
    scene: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    robot, camera = tmp_path / "robot.csv", tmp_path / "camera.csv"
    robot.write_text(_csv_matrices(scene.T_base_gripper, "{:.4g}"), encoding="utf-8")
    camera.write_text(_csv_matrices(scene.T_camera_target, "{!r}"), encoding="utf-8")
    out, report = tmp_path / "result.json", tmp_path / "report.html"
    args = ["calibrate", str(robot), str(camera), "--setup", "eye-in-hand"]
    code = main([*args, "-o", str(out), "--report", str(report)])
    stdout = capsys.readouterr().out
    assert code == 0
    n = int((_core.rigiddefect(printed(scene.T_base_gripper, "{:.4g}")) > ROUNDING).sum())
    lines = [line for line in stdout.splitlines() if "re-orthonormalised" in line]
    assert len(lines) == 1 and lines[0].startswith(f"re-orthonormalised {n} of 15 robot poses and 0 camera poses (")
    assert lines[0].endswith(", limit 1e-03)")
    data = json.loads(out.read_text(encoding="utf-8"))
    assert data["input_repairs"]["robot"]["repaired"] == n and data["input_repairs"]["camera"]["repaired"] == 0
    assert data["input_repairs"]["robot"]["limit"] == 1e-3
    html = report.read_text(encoding="utf-8")
    assert f"Re-orthonormalised {n} of 15 robot poses" in html
    # stricter: refused, one line naming the file and the line, exit 3, nothing written
    out2 = tmp_path / "strict.json"
    code = main([*args, "--tolerance", "1e-6", "-o", str(out2)])
    err = capsys.readouterr().err
    assert code == 3 and not out2.exists()
    assert err.startswith(f"dualquat calibrate: error: {robot}:2: the 3 x 3 block is not a rotation: ")
    assert err.count("\n") == 1 and "(tolerance 1e-06)" in err
    # exact files: no such line
    robot.write_text(_csv_matrices(scene.T_base_gripper, "{!r}"), encoding="utf-8")
    assert main(args) == 0
    assert "re-orthonormalised" not in capsys.readouterr().out


@pytest.mark.parametrize("bad", ["0.5", "-1", "nan", "x"])
def test_cli_tolerance_is_checked(bad: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as info:
        main(["convert", "a.csv", str(tmp_path / "b.csv"), f"--tolerance={bad}"])
    assert info.value.code == 2
    assert "--tolerance: expected a number from 0 to 0.1" in capsys.readouterr().err


def test_cli_convert_says_what_it_repaired(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "in.csv"
    src.write_text(_csv_matrices(random_poses(8, seed=12), "{:.4g}"), encoding="utf-8")
    assert main(["convert", str(src), str(tmp_path / "out.json")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"wrote {tmp_path / 'out.json'}"
    assert out[1].startswith("poses: re-orthonormalised 8 of 8 poses (largest defect ")
    back = dio.read_json(tmp_path / "out.json")
    assert back.repairs is not None and not back.repairs.any  # what was written is exact


# -- the shared real data printed as controllers print it -------------------------------


def _moveit_text(robot: np.ndarray, camera: np.ndarray, digits: int) -> str:
    def m(T: np.ndarray) -> str:
        return "[" + ", ".join("[" + ", ".join(f"{v:.{digits}g}" for v in row) + "]" for row in T) + "]"

    return "[\n" + ",\n".join(f"  [{m(a)}, {m(b)}]" for a, b in zip(robot, camera, strict=True)) + "\n]\n"


def _camodocal_text(robot: np.ndarray, camera: np.ndarray, digits: int) -> str:
    out = ["%YAML:1.0", f"frameCount: {len(robot)}"]
    for i, (a, b) in enumerate(zip(robot, camera, strict=True)):
        for name, T in ((f"T1_{i}", a), (f"T2_{i}", b)):
            body = ", ".join(f"{v:.{digits - 1}e}" for v in T.ravel())
            out += [f"{name}: !!opencv-matrix", "   rows: 4", "   cols: 4", "   dt: d", f"   data: [ {body} ]"]
    return "\n".join(out) + "\n"


@pytest.mark.parametrize(
    ("source", "render", "name"),
    [(MOVEIT, _moveit_text, "pose_samples.json"), (CAMODOCAL, _camodocal_text, "TransformPairsInput.yml")],
    ids=["moveit", "camodocal"],
)
def test_shared_data_printed_with_6_and_4_digits(source: Path, render: Any, name: str, tmp_path: Path) -> None:
    """As stored (17 digits) nothing needs repair; printed with 6 digits the strict limit of before refuses the
    file at its first pose off by more than 1e-6, the default reads it; at 4 digits too, and the calibration
    moves by less than twice the printed rounding."""
    robot, camera = dio.read_pose_pairs(need(source))
    assert robot.repairs is not None and camera.repairs is not None
    assert not robot.repairs.any and not camera.repairs.any
    full = calibrate(robot, camera, "eye-to-hand", method="daniilidis")
    for digits in (6, 4):
        p = tmp_path / f"{digits}" / name
        p.parent.mkdir()
        p.write_text(render(robot.poses, camera.poses, digits), encoding="utf-8")
        with pytest.raises(PoseFileError, match=r"the 3 x 3 block is not a rotation: .*\(tolerance 1e-06\)"):
            dio.read_pose_pairs(p, tol=1e-6)
        r, c = dio.read_pose_pairs(p)
        assert r.repairs is not None and c.repairs is not None
        assert r.repairs.n_repaired >= len(r) // 2 and c.repairs.n_repaired >= len(c) // 2
        assert max(r.repairs.max_defect, c.repairs.max_defect) < (2e-6 if digits == 6 else 2e-4)
        res = calibrate(r, c, "eye-to-hand", method="daniilidis")
        # measured: 1e-7 and 3e-7 m at 6 digits, 1.3e-5 and 1.4e-5 m at 4 (the rotations less)
        scale = 10.0 ** (-digits)
        assert np.abs(res.X[:3, 3] - full.X[:3, 3]).max() < 2 * scale
        assert np.abs(res.X[:3, :3] - full.X[:3, :3]).max() < 2 * scale
        assert res.repairs == InputRepairs(r.repairs, c.repairs)
