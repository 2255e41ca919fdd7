"""Camera trajectories up to scale (issue 16): hand-eye calibration with the camera scale s as an unknown.

Convention: ``t_camera_metric = s * t_camera_file`` (``simulate(..., camera_scale=s)`` writes the
camera translations divided by s).  Simulated scenes of both setups (``dualquat.handeye.simulate``,
robot noise 1 mrad / 1 mm, camera noise 2 mrad / 5 mm per axis, metric), one table per part:

1. The scale and X over 20 to 200 poses and s from 0.01 to 100 (``calibrate(...,
   camera_scale="estimate")``): the share of trials whose scale error is within 3 reported
   sigma, the RMS of (s_hat - s) / sigma, and X's mean squared errors over the Cramér-Rao
   bound of the scaled model (the inverse Fisher information with log s as a 13th unknown,
   at the truth, ``fisher_information(..., scale=s)``).
2. What the unknown scale costs, s = 1: X estimated with the scale against X with the scale
   known (``camera_scale=1.0``), side by side with the square root of the ratio of the two
   models' bounds.
3. Against the linear closed form alone, 20 poses: the scaled Andreff closed form in sequence
   (the start of ``auto``; ``method="andreff", camera_scale="estimate"``) and the paper's
   homogeneous formulation (``solve_andreff_scaled(joint=True)``), each with its MSE over the
   bound, next to the refined answer.
4. Detection: metric calibration (``camera_scale=None``) of camera poses with a scale: how
   often ``result.warnings`` says they look scaled, the factor it names, the likelihood ratio;
   and the real data sets (``../shared/data``), which are metric.
5. Streams (``simulate_streams(camera_scale=s)``, ``calibrate_streams(camera_scale="estimate")``):
   the clock offset and the scale together.
6. Time: ``calibrate`` (auto) metric with the scale check, metric with the scale given as 1
   (no check), and with the scale estimated; medians and ratios side by side.

Targets are printed as MET / NOT MET, never asserted; the script exits 0.

    python benchmarks/handeye_scale.py            # the full run (about 15 minutes on 2 shared cores)
    python benchmarks/handeye_scale.py --quick    # smoke run (about a minute)
    python benchmarks/handeye_scale.py --parts 1 3
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
from _env import source_state, version
from _timing import format_seconds, measure_many

from dualquat import _core
from dualquat.handeye import calibrate, simulate
from dualquat.handeye.closed_form.andreff_scaled import solve_andreff_scaled
from dualquat.handeye.model import NoiseLevels, fisher_information
from dualquat.handeye.pairs import select_pairs
from dualquat.handeye.setups import motions
from dualquat.handeye.simulation import SimulatedPoses

Array = np.ndarray
ROBOT_NOISE = (0.001, 0.001)
CAMERA_NOISE = (0.002, 0.005)
SETUPS = ("eye-in-hand", "eye-to-hand")
SHORT = {"eye-in-hand": "EiH", "eye-to-hand": "EtH"}
POSES = (20, 50, 100, 200)
SCALES = (0.01, 0.1, 1.0, 10.0, 100.0)
DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
PARTS = (1, 2, 3, 4, 5, 6)


def progress(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def verdict(ok: bool) -> str:
    return "MET" if ok else "NOT MET"


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]

    def line(cells: list[str]) -> str:
        return "| " + " | ".join(str(c).ljust(w) for c, w in zip(cells, widths, strict=True)) + " |"

    return "\n".join([line(header), "|" + "|".join("-" * (w + 2) for w in widths) + "|", *(line(r) for r in rows)])


def x_error(X: Array, X_true: Array) -> tuple[float, float]:
    """(rotation error angle, radians; translation error length, metres) of an estimate of X."""
    c = (np.trace(X[:3, :3].T @ X_true[:3, :3]) - 1.0) / 2.0
    return float(np.arccos(np.clip(c, -1.0, 1.0))), float(np.linalg.norm(X[:3, 3] - X_true[:3, 3]))


def noise_in_file_unit(s: float) -> NoiseLevels:
    """The simulated noise as the scaled model sees it: the combined translation level in the camera file's unit."""
    nz = NoiseLevels.from_sides(ROBOT_NOISE, CAMERA_NOISE)
    return NoiseLevels(nz.camera_rotation, nz.robot_rotation, nz.translation / s)


def bounds(sim: SimulatedPoses, s: float) -> tuple[Array, Array]:
    """Traces of X's rotation and translation blocks of the CRB: (scaled model, metric model with s known)."""
    G, C, X, Y, setup = sim.T_base_gripper, sim.T_camera_target, sim.X, sim.Y, sim.setup
    cov = np.linalg.inv(fisher_information(X, Y, G, C, setup, noise_in_file_unit(s), scale=s))
    Cm = np.array(C)
    Cm[:, :3, 3] *= s
    cov_m = np.linalg.inv(fisher_information(X, Y, G, Cm, setup, NoiseLevels.from_sides(ROBOT_NOISE, CAMERA_NOISE)))
    trace = lambda c: np.array([np.trace(c[:3, :3]), np.trace(c[3:6, 3:6])])  # noqa: E731
    return trace(cov), trace(cov_m)


def scene(setup: str, n: int, s: float, seed: int) -> SimulatedPoses:
    return simulate(setup, n, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=seed, camera_scale=s)


def seed_of(part: int, setup: str, n: int, s: float, k: int) -> int:
    """A distinct, fixed seed per trial (so the cells of a table are independent)."""
    cell = ((2 * part + SETUPS.index(setup)) * 1000 + n) * 10 + SCALES.index(s)
    return cell * 10_000 + k


# -- part 1 ---------------------------------------------------------------------------------


def part1(trials: int) -> None:
    print(f"\n## 1. The scale and X, {trials} trials per cell (N poses x s), Gaussian noise\n")
    print(
        "within 3 sigma: share of trials with |s_hat - s| <= 3 camera_scale_sigma; z RMS: RMS of (s_hat - s) / sigma\n"
        "(1 for an honest sigma); MSE / CRB: mean squared X error over the mean trace of the scaled model's bound\n"
        "(rotation rad^2, translation m^2); rel. sigma: median camera_scale_sigma / s.\n"
    )
    within_all = []
    worst_ratio = 0.0
    for setup in SETUPS:
        rows = []
        for n in POSES:
            z, err, crb, rel = [], [], [], []
            for s in SCALES:
                for k in range(trials):
                    sim = scene(setup, n, s, seed_of(1, setup, n, s, k))
                    res = calibrate(sim.T_base_gripper, sim.T_camera_target, setup, camera_scale="estimate")
                    z.append((res.camera_scale - s) / res.camera_scale_sigma)
                    rel.append(res.camera_scale_sigma / s)
                    err.append(x_error(res.X, sim.X))
                    crb.append(bounds(sim, s)[0])
            progress(f"  part 1 {setup} N = {n} done")
            z_a, err_a, crb_a = np.array(z), np.array(err), np.array(crb)
            within = float(np.mean(np.abs(z_a) <= 3))
            within_all.append(within)
            ratio = (err_a**2).mean(axis=0) / crb_a.mean(axis=0)
            se = (err_a**2).std(axis=0, ddof=1) / np.sqrt(len(err_a)) / crb_a.mean(axis=0)
            worst_ratio = max(worst_ratio, float(ratio.max()))
            rows.append(
                [
                    str(n),
                    f"{within:.3f}",
                    f"{np.sqrt(np.mean(z_a**2)):.2f}",
                    f"{ratio[0]:.3f} +- {se[0]:.3f}",
                    f"{ratio[1]:.3f} +- {se[1]:.3f}",
                    f"{np.median(rel):.2e}",
                    f"{np.degrees(np.median(err_a[:, 0])):.4f} / {1e3 * np.median(err_a[:, 1]):.2f}",
                ]
            )
        print(f"{setup} ({len(SCALES) * trials} trials per row, s in {', '.join(f'{s:g}' for s in SCALES)}):\n")
        head = ["N", "within 3 sigma", "z RMS", "rot MSE/CRB", "t MSE/CRB", "rel. sigma", "median X err deg / mm"]
        print(markdown_table(head, rows))
        print()
    print("targets:")
    print(
        f"  scale error within 3 reported sigma in >= 95 % of trials, every row: worst {min(within_all):.3f}   "
        f"{verdict(min(within_all) >= 0.95)}"
    )
    print(
        f"  X's MSE within 1.15x the scaled model's CRB, every row: worst {worst_ratio:.3f}x   "
        f"{verdict(worst_ratio <= 1.15)}"
    )


# -- parts 2 and 3: s = 1, 20 poses -----------------------------------------------------------


def trials_at_one(trials: int, n: int) -> dict[str, dict[str, Array]]:
    out: dict[str, dict[str, Array]] = {}
    for setup in SETUPS:
        errs: dict[str, list[tuple[float, float]]] = {k: [] for k in ("estimate", "known", "andreff", "joint")}
        crb_s, crb_m = [], []
        for k in range(trials):
            sim = scene(setup, n, 1.0, seed_of(2, setup, n, 1.0, k))
            G, C = sim.T_base_gripper, sim.T_camera_target
            errs["estimate"].append(x_error(calibrate(G, C, setup, camera_scale="estimate").X, sim.X))
            errs["known"].append(x_error(calibrate(G, C, setup, camera_scale=1.0).X, sim.X))
            closed = calibrate(G, C, setup, method="andreff", camera_scale="estimate")
            errs["andreff"].append(x_error(closed.X, sim.X))
            A, B = motions(_core.mattodq(G), _core.mattodq(C), select_pairs(n, "spread"), setup)
            errs["joint"].append(x_error(_core.dqtomat(solve_andreff_scaled(A, B, joint=True).X), sim.X))
            b_s, b_m = bounds(sim, 1.0)
            crb_s.append(b_s)
            crb_m.append(b_m)
        progress(f"  parts 2/3 {setup} N = {n} done")
        out[setup] = {k: np.array(v) for k, v in errs.items()}
        out[setup]["crb_s"] = np.array(crb_s)
        out[setup]["crb_m"] = np.array(crb_m)
    return out


def rms(e: Array) -> Array:
    return np.sqrt(np.mean(e**2, axis=0))


def part2(data: dict[int, dict[str, dict[str, Array]]], trials: int) -> None:
    print(f"\n## 2. What the unknown scale costs: s = 1, {trials} trials per row\n")
    print(
        "RMS X error with the scale estimated (camera_scale='estimate') and known (camera_scale=1.0), their ratio,\n"
        "and sqrt(CRB_scaled / CRB_known) (mean traces of X's blocks): the ratio the unknown scale must cost.\n"
        "relative: (estimated / known) / sqrt(CRB ratio), at most 1.10 as the target.\n"
    )
    rows, worst = [], 0.0
    for n, by_setup in sorted(data.items()):
        for setup, d in by_setup.items():
            e, k = rms(d["estimate"]), rms(d["known"])
            bound = np.sqrt(d["crb_s"].mean(axis=0) / d["crb_m"].mean(axis=0))
            ratio = e / k
            relative = ratio / bound
            worst = max(worst, float(relative.max()))
            me, mk = np.median(d["estimate"], axis=0), np.median(d["known"], axis=0)
            rows.append(
                [
                    f"{SHORT[setup]} N = {n}",
                    f"{np.degrees(e[0]):.4f} / {np.degrees(k[0]):.4f}",
                    f"{1e3 * e[1]:.2f} / {1e3 * k[1]:.2f}",
                    f"{1e3 * me[1]:.2f} / {1e3 * mk[1]:.2f}",
                    f"{ratio[0]:.3f}",
                    f"{ratio[1]:.3f}",
                    f"{bound[0]:.3f}",
                    f"{bound[1]:.3f}",
                    f"{relative[0]:.3f} / {relative[1]:.3f}",
                ]
            )
    head = [
        "setup, poses",
        "RMS rot deg est / known",
        "RMS t mm est / known",
        "median t mm est / known",
        "rot ratio",
        "t ratio",
        "sqrt CRB ratio rot",
        "sqrt CRB ratio t",
        "relative rot / t",
    ]
    print(markdown_table(head, rows))
    print(f"\ntarget: X no worse than known-scale x the CRB ratio, within 10 %: worst {worst:.3f}   ", end="")
    print(verdict(worst <= 1.10))


def part3(data: dict[str, dict[str, Array]], trials: int) -> None:
    print(f"\n## 3. Against the linear closed form alone: 20 poses, s = 1, {trials} trials per setup\n")
    print(
        "auto: calibrate(camera_scale='estimate'); in sequence: the scaled Andreff closed form that starts it\n"
        "(calibrate(method='andreff', camera_scale='estimate')); joint: the paper's homogeneous 13-unknown system.\n"
        "MSE/CRB against the scaled model's bound; ratio = auto / closed form.\n"
    )
    rows = []
    ratios = []
    for setup, d in data.items():
        crb = d["crb_s"].mean(axis=0)
        for key, label in (
            ("estimate", "auto (refined)"),
            ("andreff", "closed form, in sequence"),
            ("joint", "closed form, joint"),
        ):
            e = d[key]
            med = np.median(e, axis=0)
            mse = np.mean(e**2, axis=0) / crb
            ratio_med = np.median(d["estimate"][:, 1]) / med[1]
            ratio_rms = rms(d["estimate"])[1] / rms(e)[1]
            if key != "estimate":
                ratios.append((setup, label, ratio_med, ratio_rms))
            rows.append(
                [
                    f"{SHORT[setup]} {label}",
                    f"{np.degrees(med[0]):.4f}",
                    f"{1e3 * med[1]:.2f}",
                    f"{1e3 * rms(e)[1]:.2f}",
                    f"{mse[0]:.2f}",
                    f"{mse[1]:.2f}",
                    "-" if key == "estimate" else f"{ratio_med:.3f} / {ratio_rms:.3f}",
                ]
            )
    head = [
        "setup, method",
        "median rot deg",
        "median t mm",
        "RMS t mm",
        "rot MSE/CRB",
        "t MSE/CRB",
        "t ratio median / RMS",
    ]
    print(markdown_table(head, rows))
    print("\ntarget: the refined translation error at most 0.5x the linear closed form's (medians):")
    for setup, label, r_med, _ in ratios:
        print(f"  {setup:11s} against the {label:25s}: {r_med:.3f}x   {verdict(r_med <= 0.5)}")
    print(
        "  (a ratio of 0.5 needs a closed form whose translation MSE is at least 4x the bound, since no unbiased\n"
        "   estimator goes below it: the t MSE/CRB column says how far each closed form is from the bound)"
    )


# -- part 4: detection ----------------------------------------------------------------------------


def part4(trials: int) -> None:
    print(f"\n## 4. Detection: metric calibration of camera poses with a scale, 20 poses, {trials} trials per s\n")
    print(
        "warned: share of trials whose result.warnings say the camera poses look scaled; factor: median s it names;\n"
        "log LR: median log likelihood ratio of the scaled fit over the metric one (the warning above 25).\n"
    )
    from dualquat.handeye.pipeline.scale_check import check_camera_scale

    rows = []
    for s in (0.001, 0.5, 0.9, 0.95, 1.0, 1.05, 1.1, 2.0, 1000.0):
        for setup in SETUPS:
            warned, factors, lrs = [], [], []
            for k in range(trials):
                sim = simulate(
                    setup, 20, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=4_000_000 + k, camera_scale=s
                )
                G, C = sim.T_base_gripper, sim.T_camera_target
                res = calibrate(G, C, setup)
                warned.append(any("look scaled" in w for w in res.warnings))
                sel = res.inliers
                assert res.noise is not None
                check = check_camera_scale(G[sel], C[sel], setup, res.X, res.Y, res.noise)
                if check is not None:
                    factors.append(check.factor)
                    lrs.append(check.log_likelihood_ratio)
            rows.append(
                [f"{s:g}", SHORT[setup], f"{np.mean(warned):.2f}", f"{np.median(factors):.4g}", f"{np.median(lrs):.1f}"]
            )
        progress(f"  part 4 s = {s:g} done")
    print(markdown_table(["s", "setup", "warned", "factor", "log LR"], rows))
    print("\nreal data (metric; calibrate with camera_scale=None, then camera_scale='estimate'):")
    try:
        from dualquat import io

        sets = (
            ("MoveIt", DATA / "moveit_eye_to_hand" / "pose_samples.json"),
            ("camodocal", DATA / "camodocal_eye_to_hand" / "TransformPairsInput.yml"),
        )
        for name, path in sets:
            if not path.exists():
                print(f"  {name}: not found ({path})")
                continue
            robot, camera = io.read_pose_pairs(path)
            res = calibrate(robot, camera, "eye-to-hand")
            sel = res.inliers
            assert res.noise is not None
            # As the pipeline does: under a richer noise model the metric side is refitted with the default one.
            noise = res.noise if res.noise_model is None else None
            check = check_camera_scale(robot.poses[sel], camera.poses[sel], "eye-to-hand", res.X, res.Y, noise)
            est = calibrate(robot, camera, "eye-to-hand", camera_scale="estimate")
            flagged = any("look scaled" in w for w in res.warnings)
            lr = "n/a" if check is None else f"{check.log_likelihood_ratio:.2f}"
            print(
                f"  {name}: estimated s = {est.camera_scale:.5f} +- {est.camera_scale_sigma:.5f}; log LR {lr}; "
                f"warned: {flagged}"
            )
    except Exception as exc:  # a benchmark reports, never stops
        print(f"  failed: {type(exc).__name__}: {exc}")


# -- part 5: streams ------------------------------------------------------------------------------


def part5(trials: int) -> None:
    from dualquat.handeye.streams import calibrate_streams, simulate_streams

    print(f"\n## 5. Streams: clock offset and scale together, {trials} trials per cell (40 s, 500 Hz / 20 Hz)\n")
    print(
        "offset err / sigma: RMS of (offset - truth) / sigma; s z RMS: RMS of (s_hat - s) / sigma; X t err / sigma.\n"
    )
    rows = []
    for setup in SETUPS:
        for i, s in enumerate((0.05, 1.0, 20.0)):
            off_err, off_z, s_z, t_z, seconds = [], [], [], [], []
            for k in range(trials):
                truth = 0.03 * (k % 3 - 1) + 0.01
                sim = simulate_streams(setup, time_offset=truth, seed=5_000 + 100 * i + k, camera_scale=s)
                start = time.perf_counter()
                res, off = calibrate_streams(sim.robot, sim.camera, setup, camera_scale="estimate")
                seconds.append(time.perf_counter() - start)
                off_err.append(off.offset - truth)
                off_z.append((off.offset - truth) / off.sigma)
                s_z.append((res.camera_scale - s) / res.camera_scale_sigma)
                t_z.append(x_error(res.X, sim.X)[1] / res.X_sigma.translation)
            rows.append(
                [
                    SHORT[setup],
                    f"{s:g}",
                    f"{1e3 * np.sqrt(np.mean(np.square(off_err))):.3f}",
                    f"{np.sqrt(np.mean(np.square(off_z))):.2f}",
                    f"{np.sqrt(np.mean(np.square(s_z))):.2f}",
                    f"{np.sqrt(np.mean(np.square(t_z))):.2f}",
                    f"{np.median(seconds):.2f}",
                ]
            )
        progress(f"  part 5 {setup} done")
    head = ["setup", "s", "offset RMS err ms", "offset err / sigma", "s z RMS", "X t err / sigma", "median time [s]"]
    print(markdown_table(head, rows))


# -- part 6: time ----------------------------------------------------------------------------------


def part6(quick: bool) -> None:
    print("\n## 6. Time of calibrate (auto), eye-in-hand, 10 % outliers: medians of interleaved samples\n")
    rows = []
    for n in (20, 100) if quick else (20, 100, 1000):
        sim = simulate(
            "eye-in-hand", n, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, outlier_fraction=0.1, seed=7
        )
        G, C = sim.T_base_gripper, sim.T_camera_target
        t = measure_many(
            {
                "metric, checked": lambda G=G, C=C: calibrate(G, C, "eye-in-hand"),
                "metric, s given as 1": lambda G=G, C=C: calibrate(G, C, "eye-in-hand", camera_scale=1.0),
                "s estimated": lambda G=G, C=C: calibrate(G, C, "eye-in-hand", camera_scale="estimate"),
            },
            repeats=3 if quick else 7,
        )
        base = t["metric, s given as 1"].median
        rows.append([str(n)] + [f"{format_seconds(v.median, 'ms')} ({v.median / base:.2f}x)" for v in t.values()])
        progress(f"  part 6 N = {n} done")
    print(
        markdown_table(
            ["poses", "metric, with the scale check", "metric, camera_scale=1.0 (no check)", "camera_scale='estimate'"],
            rows,
        )
    )
    print("\n(ratios against camera_scale=1.0, the metric calibration without the check, as before issue 16)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--trials", type=int, default=20, help="trials per cell of part 1 (default 20); part 2/3 use 5x"
    )
    parser.add_argument("--quick", action="store_true", help="smoke run: 2 trials per cell")
    parser.add_argument("--parts", type=int, nargs="+", choices=PARTS, default=list(PARTS), metavar="P")
    args = parser.parse_args(argv)
    trials = 2 if args.quick else max(1, args.trials)
    start = time.perf_counter()
    import scipy

    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    print(f"{now}: python benchmarks/handeye_scale.py {' '.join(sys.argv[1:] if argv is None else argv)}".rstrip())
    print(
        f"dualquat {version('dualquat')} ({source_state()}), numpy {np.__version__}, scipy {scipy.__version__}; "
        f"Python {platform.python_version()}, {platform.machine()}, os.cpu_count() = {os.cpu_count()}"
    )
    parts = set(args.parts)
    if 1 in parts:
        part1(trials)
    if {2, 3} & parts:
        many = 5 * trials
        data = {20: trials_at_one(many, 20)}
        if 2 in parts and not args.quick:
            data[50] = trials_at_one(2 * trials, 50)
        if 2 in parts:
            part2(data, many)
        if 3 in parts:
            part3(data[20], many)
    if 4 in parts:
        part4(max(2, trials))
    if 5 in parts:
        part5(max(1, trials // 4))
    if 6 in parts:
        part6(args.quick)
    print(f"\nwall time {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
