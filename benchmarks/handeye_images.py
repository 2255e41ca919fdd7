"""Hand-eye calibration from images: the reprojection refinement against ``auto`` on the PnP poses, side by side.

Parts (tables of medians over seeded synthetic sets, then the real data and a timing):

1. Pixel-noise model, known intrinsics: both setups, ChArUco and chessboard, 15 and 30
   views, pixel noise 0.2 and 1 px, in two robot-noise regimes: "pixels limit"
   (robot 0.001 deg / 0.005 mm) and "robot limits" (0.02 deg / 0.1 mm).  Per condition:
   the median X error of ``auto`` (``dualquat.handeye.calibrate`` on the PnP poses of
   the same views) and of the reprojection refinement, their ratio (target <= 0.7 where
   the pixels limit), the MSE of the refinement over the Cramér-Rao bound of the
   pixel-noise model (target <= 1.2), the mean normalized error against each set's own
   bound (NEES/6: 1 for an efficient estimator, standard error about 0.1 at 30 sets), and
   the reported 1-sigma over the observed RMS error (target within 25 %).
2. Intrinsics calibrated from the same views: X's MSE over the bound of that problem
   (target <= 1.5x), the bound against the known-intrinsics bound, and the share of X's
   variance the intrinsics cause.
3. Rendered images (the project's renderer: distortion, blur, noise, uneven light) through
   detection, PnP and the refinement: the detector's error against the truth, the pixel
   noise estimated, the X errors of both estimators.
4. The real ChArUco set of industrial_calibration (``../shared/data``): reprojection RMS,
   X, Y and their sigmas beside the pose-based result, and how far each calibration's
   predicted camera-to-target poses move the detected points from per-image PnP,
   against what the PnP noise allows.
5. 30 images of 1600 x 1200 from files to report (``dualquat calibrate --images ...
   --report``, a new process), wall time.

Targets are printed as met / NOT met, never asserted.

    python benchmarks/handeye_images.py            # full run (about 15 minutes on 2 shared cores)
    python benchmarks/handeye_images.py --quick    # smoke run
    python benchmarks/handeye_images.py --parts 4 5
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _env import source_state, version

from dualquat import quaternion as quat
from dualquat.handeye import calibrate, calibrate_images
from dualquat.handeye.camera import pose_jacobian, reprojection_errors
from dualquat.handeye.images import CameraIntrinsics, detect_board, pnp_covariance, solve_pnp
from dualquat.handeye.images.calibrate import _predicted
from dualquat.handeye.images.observations import read_observations
from dualquat.handeye.images.refine import Views, _Problem, refine_reprojection, reprojection_covariance
from dualquat.handeye.images.scene import DEFAULT_BOARDS, simulate_views

DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
SETUPS = ("eye-in-hand", "eye-to-hand")
SHORT = {"eye-in-hand": "EiH", "eye-to-hand": "EtH"}
REGIMES = {"pixels limit": (np.radians(0.001), 5e-6), "robot limits": (np.radians(0.02), 1e-4)}


def errors(X: np.ndarray, Xt: np.ndarray) -> np.ndarray:
    """``(α, a)`` of X against the truth: rotation in X's frame (rad), translation (m)."""
    return np.r_[quat.as_rotvec(quat.from_matrix(Xt[:3, :3].T @ X[:3, :3])), X[:3, 3] - Xt[:3, 3]]


def views_of(sv, G: np.ndarray) -> Views:
    P = sv.board.object_points()
    return Views.from_lists(G, [P[d.ids] for d in sv.detections], [d.pixels for d in sv.detections])


def one_set(
    setup: str, board_kind: str, n: int, px: float, robot: tuple[float, float], seed: int, *, intrinsics_known=True
):
    sv = simulate_views(
        setup, n, board=DEFAULT_BOARDS[(setup, board_kind)], pixel_noise=px, robot_noise=robot, seed=seed
    )
    truth_views = views_of(sv, sv.T_base_gripper_true)
    crb = reprojection_covariance(
        truth_views,
        setup,
        sv.X,
        sv.Y,
        sv.camera,
        pixel_sigma=px,
        robot_noise=robot,
        refine_intrinsics=not intrinsics_known,
    )
    if intrinsics_known:
        P = sv.board.object_points()
        C = np.array([solve_pnp(P[d.ids], d.pixels, sv.camera).T_camera_target for d in sv.detections])
        auto = calibrate(sv.T_base_gripper, C, setup)
        ref = refine_reprojection(views_of(sv, sv.T_base_gripper), setup, auto.X, auto.Y, sv.camera)
        return errors(auto.X, sv.X), errors(ref.X, sv.X), ref.covariance[:6, :6], crb[:6, :6], None
    res = calibrate_images(sv.T_base_gripper, sv.detections, sv.board, None, setup=setup)
    crb_known = reprojection_covariance(truth_views, setup, sv.X, sv.Y, sv.camera, pixel_sigma=px, robot_noise=robot)
    return None, errors(res.X, sv.X), res.covariance[:6, :6], crb[:6, :6], (crb_known[:6, :6], res)


def rms(v: np.ndarray) -> float:
    return float(np.sqrt(np.mean(v**2)))


def verdict(ok: bool) -> str:
    return "met" if ok else "NOT met"


def part1(n_sets: int, quick: bool) -> None:
    print("\n## 1. Pixel-noise model, known intrinsics: reprojection refinement vs auto on the PnP poses")
    print(f"median over {n_sets} sets; errors of X in rotation (deg) and translation (mm)")
    head = (
        f"{'regime':<13}{'setup':<5}{'board':<11}{'N':>3}{'px':>5} | {'auto R':>8}{'reproj R':>9}{'ratio':>6}"
        f"{'auto t':>8}{'reproj t':>9}{'ratio':>6} | {'MSE/CRB R':>9}{'t':>6} | {'NEES/6':>6} | "
        f"{'sig/err R':>9}{'t':>6}"
    )
    print(head)
    print("-" * len(head))
    checks = []
    for regime, robot in REGIMES.items():
        for setup in SETUPS:
            for kind in ("charuco", "chessboard"):
                # The robot-limited regime at 15 views only: it shows which noise limits which.
                for n in (15,) if quick or regime == "robot limits" else (15, 30):
                    for px in (0.2, 1.0):
                        A, R, S, B = [], [], [], []
                        for k in range(n_sets):
                            a, r, s, b, _ = one_set(setup, kind, n, px, robot, 10_000 + 97 * k + n)
                            A.append(a), R.append(r), S.append(s), B.append(b)
                        A, R, S, B = map(np.array, (A, R, S, B))
                        ar, at = np.linalg.norm(A[:, :3], axis=1), np.linalg.norm(A[:, 3:], axis=1)
                        rr, rt = np.linalg.norm(R[:, :3], axis=1), np.linalg.norm(R[:, 3:], axis=1)
                        mse_r = np.mean(rr**2) / np.mean(np.trace(B[:, :3, :3], axis1=1, axis2=2))
                        mse_t = np.mean(rt**2) / np.mean(np.trace(B[:, 3:, 3:], axis1=1, axis2=2))
                        sig_r = np.sqrt(np.mean(np.trace(S[:, :3, :3], axis1=1, axis2=2))) / rms(rr)
                        sig_t = np.sqrt(np.mean(np.trace(S[:, 3:, 3:], axis1=1, axis2=2))) / rms(rt)
                        ratio_r, ratio_t = np.median(rr) / np.median(ar), np.median(rt) / np.median(at)
                        # Normalized: each set's error against its own bound (chi-square, 6 dof, mean 6 when
                        # efficient); less noisy than MSE/CRB where the bound differs much between sets.
                        nees = float(np.mean([e @ np.linalg.solve(b, e) for e, b in zip(R, B, strict=True)])) / 6
                        print(
                            f"{regime:<13}{SHORT[setup]:<5}{kind:<11}{n:>3}{px:>5.1f} | "
                            f"{np.degrees(np.median(ar)):>8.4f}"
                            f"{np.degrees(np.median(rr)):>9.4f}{ratio_r:>6.2f}{1e3 * np.median(at):>8.3f}"
                            f"{1e3 * np.median(rt):>9.3f}{ratio_t:>6.2f} | {mse_r:>9.2f}{mse_t:>6.2f} | "
                            f"{nees:>6.2f} | {sig_r:>9.2f}{sig_t:>6.2f}"
                        )
                        if regime == "pixels limit":
                            checks.append((ratio_r, ratio_t, mse_r, mse_t, sig_r, sig_t))
    c = np.array(checks)
    print(
        f"\ntargets where the pixels limit ({len(c)} conditions): ratio <= 0.7 in rotation "
        f"{verdict(c[:, 0].max() <= 0.7)}"
        f" (worst {c[:, 0].max():.2f}), in translation {verdict(c[:, 1].max() <= 0.7)} (worst {c[:, 1].max():.2f}); "
        f"MSE <= 1.2 CRB {verdict(c[:, 2:4].max() <= 1.2)} (worst {c[:, 2:4].max():.2f}); "
        f"sigma within 25 % {verdict(np.abs(c[:, 4:] - 1).max() <= 0.25)} "
        f"(range {c[:, 4:].min():.2f}-{c[:, 4:].max():.2f})"
    )


def part2(n_sets: int) -> None:
    print("\n## 2. Intrinsics calibrated from the same views (none given): X against the bound of that problem")
    head = (
        f"{'setup':<5}{'board':<11}{'N':>3}{'px':>5} | {'MSE/CRB R':>9}{'t':>6} | {'sdK/sd R':>9}{'t':>6} |"
        f" {'intrinsics share R':>18}{'t':>6} | {'sig/err R':>9}{'t':>6}"
    )
    print(head)
    print("-" * len(head))
    worst = 0.0
    for setup in SETUPS:
        for kind in ("charuco", "chessboard"):
            n, px = 15, 0.5
            R, S, B, K, share = [], [], [], [], []
            for k in range(n_sets):
                _, r, s, b, (bk, res) = one_set(
                    setup, kind, n, px, REGIMES["pixels limit"], 20_000 + 89 * k, intrinsics_known=False
                )
                R.append(r), S.append(s), B.append(b), K.append(bk)
                known = res.images.X_sigma_known_intrinsics
                share.append(
                    (
                        1 - (known.rotation_deg / res.X_sigma.rotation_deg) ** 2,
                        1 - (known.translation / res.X_sigma.translation) ** 2,
                    )
                )
            R, S, B, K = map(np.array, (R, S, B, K))
            rr, rt = np.linalg.norm(R[:, :3], axis=1), np.linalg.norm(R[:, 3:], axis=1)
            tr = lambda M, sl: np.mean(np.trace(M[:, sl, sl], axis1=1, axis2=2))  # noqa: E731
            rot, tra = slice(0, 3), slice(3, 6)
            mse_r, mse_t = np.mean(rr**2) / tr(B, rot), np.mean(rt**2) / tr(B, tra)
            worst = max(worst, mse_r, mse_t)
            sh = np.median(np.array(share), axis=0)
            print(
                f"{SHORT[setup]:<5}{kind:<11}{n:>3}{px:>5.1f} | {mse_r:>9.2f}{mse_t:>6.2f} | "
                f"{np.sqrt(tr(B, rot) / tr(K, rot)):>9.1f}"
                f"{np.sqrt(tr(B, tra) / tr(K, tra)):>6.1f} | {100 * sh[0]:>17.0f}%{100 * sh[1]:>5.0f}% | "
                f"{np.sqrt(tr(S, rot)) / rms(rr):>9.2f}{np.sqrt(tr(S, tra)) / rms(rt):>6.2f}"
            )
    print("(sdK/sd: the bound's 1-sigma of X with unknown intrinsics over that with known intrinsics)")
    print(f"target MSE <= 1.5 x CRB (unknown intrinsics): {verdict(worst <= 1.5)} (worst {worst:.2f})")


def part3(n_sets: int) -> None:
    print(
        "\n## 3. Rendered images: detection, PnP, refinement (15 views, 1280 x 960, blur 0.8 px, noise 3 grey levels)"
    )
    head = (
        f"{'setup':<5}{'board':<11} | {'detector err':>12}{'bias':>7} | {'est. px':>8} | {'auto R':>8}{'reproj R':>9}"
        f"{'ratio':>6}{'auto t':>8}{'reproj t':>9}{'ratio':>6} | {'MSE/CRB R':>9}{'t':>6}"
    )
    print(head)
    print("-" * len(head))
    for setup in SETUPS:
        for kind in ("charuco", "chessboard"):
            A, R, B, det_err, bias, spx = [], [], [], [], [], []
            for k in range(n_sets):
                sv = simulate_views(
                    setup,
                    15,
                    board=DEFAULT_BOARDS[(setup, kind)],
                    pixel_noise=0.0,
                    robot_noise=REGIMES["pixels limit"],
                    seed=30_000 + 71 * k,
                )
                images = sv.render(supersample=2)
                dets = [detect_board(g, sv.board) for g in images]
                e = np.concatenate([d.pixels - t[d.ids] for d, t in zip(dets, sv.true_pixels, strict=True) if d.ok])
                det_err.append(rms(e) / np.sqrt(2)), bias.append(np.linalg.norm(e.mean(axis=0)))
                res = calibrate_images(sv.T_base_gripper, dets, sv.board, sv.camera, setup=setup)
                pb = res.images.pose_based
                A.append(errors(pb.X, sv.X)), R.append(errors(res.X, sv.X)), spx.append(res.pixel_noise)
                used = np.flatnonzero(res.images.used)
                P = sv.board.object_points()
                tv = Views.from_lists(
                    sv.T_base_gripper_true[used], [P[dets[k].ids] for k in used], [dets[k].pixels for k in used]
                )
                B.append(
                    reprojection_covariance(
                        tv, setup, sv.X, sv.Y, sv.camera, pixel_sigma=det_err[-1], robot_noise=REGIMES["pixels limit"]
                    )[:6, :6]
                )
            A, R, B = map(np.array, (A, R, B))
            ar, at = np.linalg.norm(A[:, :3], axis=1), np.linalg.norm(A[:, 3:], axis=1)
            rr, rt = np.linalg.norm(R[:, :3], axis=1), np.linalg.norm(R[:, 3:], axis=1)
            print(
                f"{SHORT[setup]:<5}{kind:<11} | {np.median(det_err):>12.3f}{np.median(bias):>7.3f} | "
                f"{np.median(spx):>8.3f} | "
                f"{np.degrees(np.median(ar)):>8.4f}{np.degrees(np.median(rr)):>9.4f}"
                f"{np.median(rr) / np.median(ar):>6.2f}"
                f"{1e3 * np.median(at):>8.3f}{1e3 * np.median(rt):>9.3f}{np.median(rt) / np.median(at):>6.2f} | "
                f"{np.mean(rr**2) / np.mean(np.trace(B[:, :3, :3], axis1=1, axis2=2)):>9.2f}"
                f"{np.mean(rt**2) / np.mean(np.trace(B[:, 3:, 3:], axis1=1, axis2=2)):>6.2f}"
            )
    print("(detector err: RMS per axis of the detected minus the true pixels; CRB at that noise, the used views)")


def _displacement(P, d, C_pred, C_pnp, cam) -> float:
    """RMS pixel distance between the board points projected at a predicted pose and at the PnP pose."""
    a = reprojection_errors(P[d.ids], d.pixels, C_pred, cam)
    b = reprojection_errors(P[d.ids], d.pixels, C_pnp, cam)
    return rms(np.linalg.norm(a - b, axis=1))


def part4() -> None:
    path = DATA / "industrial_calibration_charuco" / "cal_data.yaml"
    print("\n## 4. The real ChArUco set (industrial_calibration, 16 images, eye-to-hand, given pinhole intrinsics)")
    if not path.is_file():
        print("not found: ../shared/data/industrial_calibration_charuco")
        return
    ob = read_observations(path)
    for refine_k in (False, True):
        res = calibrate_images(
            ob.robot.poses, ob.images, ob.board, ob.intrinsics, setup=ob.setup, refine_intrinsics=refine_k
        )
        info = res.images
        pb = info.pose_based
        used = np.flatnonzero(info.used)
        P = ob.board.object_points()
        cam = info.camera
        pose_pred = _predicted(pb.X, pb.Y, ob.robot.poses, ob.setup)
        ours, theirs, allowed, allowed_pnp = [], [], [], []
        views = Views.from_lists(
            ob.robot.poses[used], [P[info.detections[k].ids] for k in used], [info.detections[k].pixels for k in used]
        )
        _, _, Jv = _Problem(views, ob.setup, 0).evaluate(res.X, res.Y, np.zeros((len(used), 6)), cam, True)
        Sr = np.diag([info.robot_noise[0] ** 2] * 3 + [info.robot_noise[1] ** 2] * 3)
        for i, k in enumerate(used):
            d = info.detections[k]
            C = solve_pnp(P[d.ids], d.pixels, cam).T_camera_target  # with this calibration's intrinsics
            ours.append(_displacement(P, d, info.predicted_poses[k], C, cam))
            # the pose-based result rests on PnP with the given intrinsics: compared in those
            C_given = C if not refine_k else solve_pnp(P[d.ids], d.pixels, ob.intrinsics).T_camera_target
            theirs.append(_displacement(P, d, pose_pred[k], C_given, ob.intrinsics))
            # What the noise allows: the PnP pose's own (sqrt(tr(J Σ Jᵀ) / M) at the estimated pixel
            # noise), and with it the measured robot pose's (the robot noise estimated, through the chain).
            J = pose_jacobian(P[d.ids], C, cam)
            S = pnp_covariance(P[d.ids], C, cam, res.pixel_noise)
            pnp_part = np.einsum("mia,ab,mib->", J, S, J) / len(d.ids)
            Jr = Jv[views.view == i]
            robot_part = np.einsum("mia,ab,mib->", Jr, Sr, Jr) / len(d.ids)
            allowed_pnp.append(np.sqrt(pnp_part))
            allowed.append(np.sqrt(pnp_part + robot_part))
        label = "refined intrinsics (fx fy cx cy)" if refine_k else "given intrinsics"
        print(f"\n### {label}: {len(used)} of 16 images used; not used: {[int(k) for k in np.flatnonzero(~info.used)]}")
        rms_used = res.reprojection_rms[used]
        print(
            f"reprojection RMS over the used images {rms(rms_used):.3f} px "
            f"(per image {rms_used.min():.2f}-{rms_used.max():.2f}),"
            f" estimated pixel noise {res.pixel_noise:.3f} px, robot noise {np.degrees(info.robot_noise[0]):.3g} deg /"
            f" {1e3 * info.robot_noise[1]:.3g} mm"
        )
        for name, r in (("reprojection", res), ("pose-based (auto on PnP)", pb)):
            t = r.X[:3, 3]
            ty = r.Y[:3, 3]
            print(
                f"  {name:<26} X t = ({t[0]:.5f}, {t[1]:.5f}, {t[2]:.5f}) m, 1-sigma {r.X_sigma.rotation_deg:.3f} deg /"
                f" {1e3 * r.X_sigma.translation:.2f} mm;  Y t = ({ty[0]:.5f}, {ty[1]:.5f}, {ty[2]:.5f}) m, 1-sigma"
                f" {r.Y_sigma.rotation_deg:.3f} deg / {1e3 * r.Y_sigma.translation:.2f} mm"
            )
        if refine_k:
            print(
                "  intrinsics: "
                + ", ".join(
                    f"{n} {v:.2f} ± {s:.2f}"
                    for n, v, s in zip(cam.parameter_names, cam.parameters, info.camera_sigma, strict=True)
                )
            )
        print(
            f"  predicted vs PnP board points, median over the used views: reprojection {np.median(ours):.2f} px, "
            f"pose-based {np.median(theirs):.2f} px; the PnP noise allows {np.median(allowed_pnp):.2f} px, with the "
            f"robot noise estimated {np.median(allowed):.2f} px; within that: "
            f"{verdict(np.median(ours) <= np.median(allowed))}, closer than pose-based: "
            f"{verdict(np.median(ours) < np.median(theirs))}"
        )


def part5() -> None:
    print(
        "\n## 5. 30 images of 1600 x 1200 from files to report (dualquat calibrate --images ... --report, new process)"
    )
    import cv2

    cam = CameraIntrinsics(1375.0, 1375.0, 801.6, 598.3, np.array([-0.12, 0.09, 4e-4, -3e-4, 0.0]), 1600, 1200)
    sv = simulate_views("eye-to-hand", 30, camera=cam, pixel_noise=0.0, robot_noise=REGIMES["pixels limit"], seed=5)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "images"
        folder.mkdir()
        for k, image in enumerate(sv.render(supersample=2)):
            cv2.imwrite(str(folder / f"{k:02d}.png"), image)
        rows = ["x,y,z,qw,qx,qy,qz"]
        q = quat.from_matrix(sv.T_base_gripper[:, :3, :3])
        rows += [",".join(repr(float(v)) for v in (*T[:3, 3], *qq)) for T, qq in zip(sv.T_base_gripper, q, strict=True)]
        (Path(tmp) / "robot.csv").write_text("\n".join(rows) + "\n")
        b = sv.board
        (Path(tmp) / "board.yaml").write_text(
            f"type: charuco\nrows: {b.rows}\ncols: {b.cols}\nsquare: {b.square}\nmarker: {b.marker}\n"
            f"dictionary: {b.dictionary}\n"
        )
        fs = cv2.FileStorage(str(Path(tmp) / "camera.yml"), cv2.FILE_STORAGE_WRITE)
        fs.write("camera_matrix", cam.matrix)
        fs.write("distortion_coefficients", cam.distortion.reshape(1, -1))
        fs.release()
        cmd = [
            sys.executable,
            "-m",
            "dualquat.cli",
            "calibrate",
            "robot.csv",
            "--images",
            "images",
            "--board",
            "board.yaml",
            "--intrinsics",
            "camera.yml",
            "--setup",
            "eye-to-hand",
            "-o",
            "result.json",
            "--report",
            "report.html",
        ]
        times = []
        for _ in range(3):
            t = time.perf_counter()
            subprocess.run(cmd, cwd=tmp, check=True, capture_output=True)
            times.append(time.perf_counter() - t)
        print(
            f"wall time, median of 3 runs: {np.median(times):.2f} s (runs: {', '.join(f'{t:.2f}' for t in times)}); "
            f"target under 20 s: {verdict(np.median(times) < 20)}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--sets", type=int, default=None, help="sets per condition (default 30; --quick 4)")
    ap.add_argument("--parts", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    args = ap.parse_args()
    n_sets = args.sets or (4 if args.quick else 30)
    print(f"# benchmarks/handeye_images.py ({'quick' if args.quick else 'full'}, {n_sets} sets per condition)")
    print(
        f"dualquat {source_state()}, numpy {version('numpy')}, opencv {version('opencv-python-headless')}, "
        f"python {platform.python_version()}, {os.cpu_count()} cores"
    )
    if 1 in args.parts:
        part1(n_sets, args.quick)
    if 2 in args.parts:
        part2(max(4, n_sets // 2) if not args.quick else 3)
    if 3 in args.parts:
        part3(max(3, n_sets // 3) if not args.quick else 2)
    if 4 in args.parts:
        part4()
    if 5 in args.parts and not args.quick:
        part5()


if __name__ == "__main__":
    main()
