"""Hand-eye calibration from unsynchronised pose streams: simulated streams and the ETH ASL sets.

One run prints:

1. **Simulated streams** (``dualquat.handeye.streams.simulate_streams``: a smooth gripper
   trajectory of sums of sinusoids in rotation vector and position, 40 s, robot 500 Hz,
   camera 20 Hz, timestamp jitter 0.2 ms / 1 ms, pose noise 1e-4 rad, 0.1 mm / 2e-3 rad,
   1 mm, repeated and swapped robot messages), clock offsets from -200 to +200 ms in both
   setups: the estimated offset and its sigma, and X's error from ``calibrate_streams``
   next to X's error from ``calibrate`` on perfectly synchronised pairs (the robot
   measured at the camera's true instants).  Targets (printed, never asserted): every
   offset within 2 ms; RMS X errors within 20% of the synchronised ones.
2. **ETH ASL robot arm** (``robot_arm_w_color_camera_real``): ``base_link_sr300_hinge`` is
   the robot (the SR300 camera's hinge link in the arm's base frame, 50 Hz) and
   ``target_ir`` the camera (30 Hz; per the data README the camera's pose in the target
   frame, so read with ``invert=True`` to get T_camera_target).  The camera rides on the
   arm: eye-in-hand, X = T_hinge_camera.  The four readings (both setups, camera file as
   stored or inverted) are compared by their residuals to show that the data agree.  The
   simulated arm of the same set is shown too.
3. **ETH prime_sense sessions 1 and 2**: Vicon poses of the camera's marker body (100 Hz,
   the "robot") and the camera's pose in the target frame W (30 Hz, inverted):
   eye-in-hand, X = T_marker_camera.  Both X, their X_sigma and their difference.
4. **ETH tango triplets** (easy, hard): three phones, each with its own odometry
   (T_odom_phone, 30 Hz).  Pairwise calibrations ``calibrate_streams(phone_i,
   phone_j.inverted(), "eye-in-hand")`` give X_ij = T_phone_i_phone_j; the loop
   X12 X23 X31 should be the identity.

For the real sets a split-half check of the offset's sigma is printed too (the offset
estimated on each half of the camera stream separately: the halves should differ by about
sqrt(sigma1² + sigma2²)).

    python benchmarks/streams.py            # everything (about two minutes)
    python benchmarks/streams.py --quick    # 4 simulated runs instead of 18

Never asserts; exits 0.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
import traceback
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from dualquat.handeye import HandEyeResult, calibrate
from dualquat.handeye.model import pose_residuals
from dualquat.handeye.result import Sigma
from dualquat.handeye.streams import (
    TimeOffset,
    calibrate_streams,
    estimate_time_offset,
    pair_streams,
    prepare_stream,
    simulate_streams,
)
from dualquat.io import PoseSeries, read_eth

Array = NDArray[np.float64]

HERE = Path(__file__).resolve().parent
DEFAULT_DATA = HERE.parents[1] / "shared" / "data" / "ethz_asl"


# -- small helpers ------------------------------------------------------------------------


def environment() -> str:
    try:
        commit = subprocess.run(
            ["git", "-C", str(HERE), "rev-parse", "--short", "HEAD"], capture_output=True, text=True, timeout=10
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(HERE), "status", "--porcelain", "--", "../src"],
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
        commit += " (+ uncommitted changes in src/)" if dirty else ""
    except (OSError, subprocess.SubprocessError):
        commit = "unknown"
    import scipy

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    return (
        f"dualquat {commit}; numpy {np.__version__}, scipy {scipy.__version__}; Python {platform.python_version()}, "
        f"{platform.machine()}, os.cpu_count() = {os.cpu_count()}, load average {load:.1f}"
    )


def rotation_angle_deg(R: Array) -> float:
    return float(np.degrees(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))))


def x_error(truth: Array, X: Array) -> tuple[float, float]:
    """Rotation angle (degrees) and translation length of ``truth⁻¹ X``'s discrepancy."""
    return rotation_angle_deg(truth[:3, :3].T @ X[:3, :3]), float(np.linalg.norm(truth[:3, 3] - X[:3, 3]))


def describe(T: Array) -> str:
    """A transform as rotation vector (degrees) and translation (mm)."""
    R = T[:3, :3]
    angle = rotation_angle_deg(R)
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    n = np.linalg.norm(axis)
    if n < 1e-12:  # 0 or 180 degrees: the axis from R + I
        _, v = np.linalg.eigh(R + R.T)
        axis = v[:, -1]
    else:
        axis = axis / n
    rv = np.round(axis * angle, 3)
    t = np.round(T[:3, 3] * 1e3, 2)
    return f"rotvec [{rv[0]:8.3f} {rv[1]:8.3f} {rv[2]:8.3f}] deg, t [{t[0]:9.2f} {t[1]:9.2f} {t[2]:9.2f}] mm"


def sigma_text(s: Sigma | None) -> str:
    return "n/a" if s is None else f"{s.rotation_deg:.4f} deg, {s.translation * 1e3:.3f} mm"


def offset_text(est: TimeOffset) -> str:
    text = (
        f"{est.offset * 1e3:12.3f} ms ± {est.sigma * 1e3:6.3f} ms "
        f"(coarse {est.coarse * 1e3:12.3f} ms, r {est.correlation:.3f})"
    )
    return text + (f"  WARNING: {est.warning}" if est.warning else "")


def verdict(ok: bool) -> str:
    return "MET" if ok else "NOT MET"


def section(title: str, fn: Callable[[], None]) -> None:
    print()
    print("=" * len(title))
    print(title)
    print("=" * len(title))
    t0 = time.perf_counter()
    try:
        fn()
    except Exception:  # never stop the run: print and go on
        traceback.print_exc(file=sys.stdout)
    print(f"({time.perf_counter() - t0:.1f} s)")


def residual_inflation(result: HandEyeResult, robot: PoseSeries, camera: PoseSeries, offset: float) -> float:
    """``sqrt(1 + 2 Σ_k (1 - k/(L+1)) ρ_k)`` of the inlier residuals in time order (L = 30), median over the 6 axes.

    A rough factor by which time-correlated errors make a covariance that assumes
    independent poses optimistic (1 for independent residuals).
    """
    pairs = pair_streams(robot, camera, offset)
    assert result.Y is not None and result.setup is not None
    r, _, _ = pose_residuals(result.X, result.Y, pairs.T_base_gripper, pairs.T_camera_target, result.setup, False)
    r = r[result.inliers]
    lag = 30
    factors = []
    for j in range(6):
        x = r[:, j] - r[:, j].mean()
        den = float(np.sum(x * x))
        s = sum((1 - k / (lag + 1)) * float(np.sum(x[k:] * x[:-k])) / den for k in range(1, lag + 1))
        factors.append(math.sqrt(max(1 + 2 * s, 1.0)))
    return float(np.median(factors))


def split_halves(robot: PoseSeries, camera: PoseSeries, setup: str) -> str:
    """The offset estimated on each half of the camera stream, and their difference in sigmas."""
    c = prepare_stream(camera).series
    assert c.times is not None
    mid = 0.5 * (c.times[0] + c.times[-1])
    a = estimate_time_offset(robot, c.select(c.times <= mid), setup)
    b = estimate_time_offset(robot, c.select(c.times > mid), setup)
    both = math.hypot(a.sigma, b.sigma)
    return (
        f"halves: {a.offset * 1e3:.3f} ± {a.sigma * 1e3:.3f} ms and {b.offset * 1e3:.3f} ± {b.sigma * 1e3:.3f} ms; "
        f"difference {abs(a.offset - b.offset) * 1e3:.3f} ms = {abs(a.offset - b.offset) / both:.2f} combined sigmas"
    )


def offset_sensitivity(robot: PoseSeries, camera: PoseSeries, setup: str, est: TimeOffset) -> str:
    """How much X moves when the offset moves by ± sigma (the offset's share of X's uncertainty)."""
    plus, _ = calibrate_streams(robot, camera, setup, time_offset=est.offset + est.sigma)
    minus, _ = calibrate_streams(robot, camera, setup, time_offset=est.offset - est.sigma)
    rot, trans = x_error(plus.X, minus.X)
    return f"X moves by {rot / 2:.4f} deg, {trans / 2 * 1e3:.3f} mm per sigma of the offset"


# -- 1. simulated streams ---------------------------------------------------------------------


def simulated(quick: bool) -> None:
    offsets = np.linspace(-0.2, 0.2, 2 if quick else 9)
    rows = []
    print(
        f"{'setup':12} {'true ms':>9} {'est. ms':>9} {'err ms':>8} {'sigma ms':>8} {'coarse ms':>9}  "
        f"{'X rot err deg':>15}  {'X trans err mm':>15}  {'s':>5}"
    )
    print(f"{'':12} {'':>9} {'':>9} {'':>8} {'':>8} {'':>9}  {'stream / sync':>15}  {'stream / sync':>15}")
    for i, (setup, offset) in enumerate((s, o) for s in ("eye-in-hand", "eye-to-hand") for o in offsets):
        t0 = time.perf_counter()
        sim = simulate_streams(setup, time_offset=float(offset), seed=100 + i)
        result, est = calibrate_streams(sim.robot, sim.camera, setup)
        sync = calibrate(sim.robot_synchronised.poses, sim.camera.poses, setup)
        es, ey = x_error(sim.X, result.X), x_error(sim.X, sync.X)
        err = est.offset - sim.time_offset
        rows.append((err, est.sigma, *es, *ey))
        print(
            f"{setup:12} {offset * 1e3:9.2f} {est.offset * 1e3:9.3f} {err * 1e3:8.3f} {est.sigma * 1e3:8.3f} "
            f"{est.coarse * 1e3:9.2f}  {es[0]:7.4f}/{ey[0]:7.4f}  {es[1] * 1e3:7.3f}/{ey[1] * 1e3:7.3f}  "
            f"{time.perf_counter() - t0:5.1f}"
        )
    r = np.array(rows)
    max_err = float(np.abs(r[:, 0]).max())
    rms_err = float(np.sqrt(np.mean(r[:, 0] ** 2)))
    rms_sigma = float(np.sqrt(np.mean(r[:, 1] ** 2)))
    rot = float(np.sqrt(np.mean(r[:, 2] ** 2)) / np.sqrt(np.mean(r[:, 4] ** 2)))
    trans = float(np.sqrt(np.mean(r[:, 3] ** 2)) / np.sqrt(np.mean(r[:, 5] ** 2)))
    print()
    print(f"offset: max |error| {max_err * 1e3:.3f} ms (target < 2 ms: {verdict(max_err < 2e-3)}), RMS error ")
    print(f"        {rms_err * 1e3:.3f} ms, RMS reported sigma {rms_sigma * 1e3:.3f} ms: observed / reported = ")
    print(
        f"        {rms_err / rms_sigma:.2f} (1 = honest; RMS of error/sigma "
        f"{np.sqrt(np.mean((r[:, 0] / r[:, 1]) ** 2)):.2f})"
    )
    print(f"X: RMS error streams / synchronised: rotation {rot:.3f}, translation {trans:.3f} ")
    print(f"   (target <= 1.2: {verdict(rot <= 1.2 and trans <= 1.2)})")


# -- 2.-4. the ETH ASL sets ------------------------------------------------------------------------


class Data:
    """The ETH zips, unpacked into a temporary folder when first used."""

    def __init__(self, folder: Path, tmp: Path) -> None:
        self.folder = folder
        self.tmp = tmp

    def file(self, zip_name: str, member: str) -> Path:
        target = self.tmp / zip_name / member
        if not target.exists():
            with zipfile.ZipFile(self.folder / f"{zip_name}.zip") as z:
                z.extract(member, self.tmp / zip_name)
        return target


def robot_arm(data: Data) -> None:
    robot = read_eth(
        data.file(
            "robot_arm_w_color_camera_real", "robot_arm/robot_arm_complete_bag_color_and_ir_base_link_sr300_hinge.csv"
        )
    )
    cam_file = data.file("robot_arm_w_color_camera_real", "robot_arm/robot_arm_complete_bag_color_and_ir_target_ir.csv")
    stored = read_eth(cam_file)
    for name, s in (("robot (base_link -> sr300_hinge)", robot), ("camera (target_ir)", stored)):
        p = prepare_stream(s)
        print(
            f"{name}: {len(s)} poses, {p.order_report}; {1 / p.median_interval:.1f} Hz, "
            f"span {p.end - p.start:.2f} s, {p.n_gaps} gaps"
        )
    print()
    print("Which reading do the data support? (closed form, offset estimated for each)")
    for setup in ("eye-in-hand", "eye-to-hand"):
        for label, cam in (("camera file as stored", stored), ("camera file inverted", stored.inverted())):
            res, est = calibrate_streams(robot, cam, setup, method="daniilidis")
            print(
                f"  {setup:12} {label:22} residual RMS {res.rms_rotation_deg:7.3f} deg "
                f"{res.rms_translation * 1e3:8.2f} mm"
                f"   offset {est.offset * 1e3:9.3f} ms"
            )
    print("  -> eye-in-hand with the camera file inverted (T_camera_target): the camera is the SR300 on the")
    print("     arm's sr300_hinge link and target_ir holds the camera's pose in the target frame (README).")
    print("     (eye-to-hand with the file as stored is the same chain with X and Y swapped.)")
    camera = read_eth(cam_file, invert=True)
    res, est = calibrate_streams(robot, camera, "eye-in-hand")
    print()
    print(f"offset (camera - robot): {offset_text(est)}")
    print(f"  {split_halves(robot, camera, 'eye-in-hand')}")
    print(f"X = T_hinge_camera:  {describe(res.X)}")
    print(f"X_sigma:             {sigma_text(res.X_sigma)}")
    print(f"Y = T_base_target:   {describe(res.Y) if res.Y is not None else 'n/a'}")
    print(
        f"residual RMS {res.rms_rotation_deg:.3f} deg, {res.rms_translation * 1e3:.2f} mm; "
        f"{int(res.inliers.sum())} / {len(res.inliers)} inliers; "
        f"{offset_sensitivity(robot, camera, 'eye-in-hand', est)}"
    )

    sim_robot = read_eth(
        data.file("robot_arm_w_color_camera_sim", "robot_arm_w_color_camera_sim/robot_arm_sim_hand.csv")
    )
    sim_camera = read_eth(
        data.file("robot_arm_w_color_camera_sim", "robot_arm_w_color_camera_sim/robot_arm_sim_camera.csv"), invert=True
    )
    res, est = calibrate_streams(sim_robot, sim_camera, "eye-in-hand")
    print()
    print(f"simulated arm of the same set ({prepare_stream(sim_robot).order_report}):")
    print(f"  offset {offset_text(est)}")
    print(f"  X {describe(res.X)}, X_sigma {sigma_text(res.X_sigma)}")
    print(f"  residual RMS {res.rms_rotation_deg:.3f} deg, {res.rms_translation * 1e3:.2f} mm")


PRIME_SENSE = {
    1: ("prime_sense_color_w_vicon_1", "prime_sense_1/2017-04-09-18-13-10"),
    2: ("prime_sense_color_w_vicon_2", "prime_sense_2/2017-04-09-18-14-38"),
}


def prime_sense(data: Data) -> None:
    results: dict[int, HandEyeResult] = {}
    inflation: dict[int, float] = {}
    for k, (zip_name, stem) in PRIME_SENSE.items():
        robot = read_eth(data.file(zip_name, f"{stem}_vicon_prime_sense.csv"))
        camera = read_eth(data.file(zip_name, f"{stem}_W_camera_rgb_image_raw.csv"), invert=True)
        pr, pc = prepare_stream(robot), prepare_stream(camera)
        res, est = calibrate_streams(robot, camera, "eye-in-hand")
        results[k] = res
        inflation[k] = residual_inflation(res, robot, camera, est.offset)
        print(f"session {k}: vicon {len(robot)} poses ({pr.order_report}), {1 / pr.median_interval:.0f} Hz;")
        print(f"           camera {len(camera)} poses, {1 / pc.median_interval:.1f} Hz, {pc.n_gaps} gaps")
        print(f"  offset (camera - vicon): {offset_text(est)}")
        print(f"  {split_halves(robot, camera, 'eye-in-hand')}")
        print(f"  X = T_marker_camera: {describe(res.X)}")
        print(f"  X_sigma:             {sigma_text(res.X_sigma)}")
        print(
            f"  residual RMS {res.rms_rotation_deg:.3f} deg, {res.rms_translation * 1e3:.2f} mm; "
            f"{int(res.inliers.sum())} / {len(res.inliers)} inliers; "
            f"{len(res.inliers)} of {len(camera)} camera samples used"
        )
        print(f"  {offset_sensitivity(robot, camera, 'eye-in-hand', est)}")
        print(f"  residual autocorrelation (rough inflation factor at lag 30, for reference): {inflation[k]:.2f}")
    a, b = results[1], results[2]
    if a.X_sigma is None or b.X_sigma is None:
        return
    rot, trans = x_error(a.X, b.X)
    s_rot = math.hypot(a.X_sigma.rotation_deg, b.X_sigma.rotation_deg)
    s_trans = math.hypot(a.X_sigma.translation, b.X_sigma.translation)
    print()
    print(f"difference X1⁻¹ X2: {rot:.4f} deg, {trans * 1e3:.3f} mm")
    print(f"combined X_sigma sqrt(s1² + s2²): {s_rot:.4f} deg, {s_trans * 1e3:.3f} mm")
    print(f"difference / combined sigma: rotation {rot / s_rot:.2f}, translation {trans / s_trans:.2f}")
    print(f"  agree within the reported uncertainty (<= 1 sigma): {verdict(rot <= s_rot and trans <= s_trans)}; ")
    print(f"  within 2 sigma: {verdict(rot <= 2 * s_rot and trans <= 2 * s_trans)}")
    print(
        "  (X_sigma of a stream calibration already allows for residuals correlated in time: "
        "handeye.streams.serial_covariance)"
    )


TANGO = {
    "easy": (
        "tango_triplet_easy",
        "TANGO_exCALIBur_2",
        ("CALIGULA_2017-04-06-18-21-33", "MARS_2017-04-06-18-23-37", "NERO_2017-04-06-18-25-25"),
    ),
    "hard": (
        "tango_triplet_hard",
        "TANGO_exCALIBur_1",
        ("CALIGULA_20170405_195215", "MARS_20170405_195216", "NERO_20170405_195219"),
    ),
}


def tango(data: Data) -> None:
    for level, (zip_name, folder, names) in TANGO.items():
        phones = [read_eth(data.file(zip_name, f"{folder}/{n}.csv")) for n in names]
        short = [n.split("_")[0] for n in names]
        print(f"{level}: " + ", ".join(f"{s} {len(p)} poses" for s, p in zip(short, phones, strict=True)))
        X = []
        for i, j in ((0, 1), (1, 2), (2, 0)):
            res, est = calibrate_streams(phones[i], phones[j].inverted(), "eye-in-hand")
            X.append(res.X)
            print(f"  X{i + 1}{j + 1} = T_{short[i]}_{short[j]}: {describe(res.X)}")
            print(
                f"      offset ({short[j]} - {short[i]}) {offset_text(est)}; X_sigma {sigma_text(res.X_sigma)}; "
                f"residual RMS {res.rms_rotation_deg:.3f} deg, {res.rms_translation * 1e3:.1f} mm; "
                f"{int(res.inliers.sum())}/{len(res.inliers)} inliers"
            )
        loop = X[0] @ X[1] @ X[2]
        print(
            f"  loop X12 X23 X31 against the identity: {rotation_angle_deg(loop[:3, :3]):.4f} deg, "
            f"{np.linalg.norm(loop[:3, 3]) * 1e3:.2f} mm"
        )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--quick", action="store_true", help="4 simulated runs instead of 18")
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA, help="folder of the ETH ASL zips")
    args = parser.parse_args(argv)
    print(environment())
    t0 = time.perf_counter()
    section("1. Simulated streams: robot 500 Hz, camera 20 Hz, offsets -200 .. +200 ms", lambda: simulated(args.quick))
    if not args.data.is_dir():
        print(f"\nETH data not found in {args.data}: skipped")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        data = Data(args.data, Path(tmp))
        section("2. ETH robot_arm_w_color_camera_real (and _sim)", lambda: robot_arm(data))
        section("3. ETH prime_sense_color_w_vicon sessions 1 and 2", lambda: prime_sense(data))
        section("4. ETH tango triplets: pairwise calibrations and the loop", lambda: tango(data))
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
