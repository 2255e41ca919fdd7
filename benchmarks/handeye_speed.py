"""Hand-eye speed: dualquat's default ``calibrate`` (auto) against OpenCV's Daniilidis, 20 to 10,000 poses.

For each number of poses N, one simulated eye-in-hand scene (``dualquat.handeye.simulate``,
robot noise 0.001 rad / 0.001 m, camera noise 0.002 rad / 0.005 m, seed N) is solved by

- ``calibrate(G, C, "eye-in-hand")``: the default pipeline (screening, robust start,
  maximum-likelihood refinement, covariance), from the ``(N, 4, 4)`` arrays;
- ``calibrate(G, C, "eye-in-hand", method="daniilidis")``: the seed's closed form, for reference;
- ``cv2.calibrateHandEye(..., method=cv2.CALIB_HAND_EYE_DANIILIDIS)`` on the same poses
  (the lists of 3x3 / 3x1 arrays it takes are built outside the timed region).

Every cell is the median of ``repeats`` samples (``_timing.measure_many``, interleaved);
fewer samples at the large sizes.  OpenCV forms all N(N-1)/2 station pairs into one
6K x 8 matrix, so at N = 10,000 it would need about 19 GB: it is not run there, and its
time is extrapolated from the largest size it ran at (as K, i.e. N(N-1)).  Targets (printed, never
asserted): auto no slower than OpenCV at 100 poses and more; 10,000 poses in under 5 s.
When a target fails, a cProfile of one auto call shows the hot spots.

    python benchmarks/handeye_speed.py            # 20, 100, 1,000, 10,000 poses (about 3 minutes)
    python benchmarks/handeye_speed.py --quick    # 20 and 100 poses, 3 samples (under a minute)
"""

from __future__ import annotations

import argparse
import cProfile
import datetime
import io
import os
import platform
import pstats
import sys
import warnings
from typing import Any

import numpy as np
from _env import source_state, version
from _timing import Timing, format_seconds, measure_many

from dualquat.handeye import calibrate, simulate

try:
    import cv2
except ImportError:  # pragma: no cover - optional peer
    cv2 = None

SETUP = "eye-in-hand"
ROBOT_NOISE = (0.001, 0.001)
CAMERA_NOISE = (0.002, 0.005)
SIZES = (20, 100, 1_000, 10_000)
# OpenCV's Daniilidis builds a (6 K) x 8 float64 matrix with K = N (N - 1) / 2.
OPENCV_MAX_BYTES = 2e9


def repeats_for(n: int, base: int) -> int:
    return base if n <= 100 else max(3, base - 2) if n <= 1_000 else 3


def opencv_bytes(n: int) -> float:
    return 6 * n * (n - 1) / 2 * 8 * 8


def x_error(X: np.ndarray, X_true: np.ndarray) -> tuple[float, float]:
    R = X_true[:3, :3].T @ X[:3, :3]
    s = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    angle = np.arctan2(np.linalg.norm(s), 0.5 * (np.trace(R) - 1.0))
    return float(np.degrees(angle)), float(np.linalg.norm(X[:3, 3] - X_true[:3, 3]))


def opencv_inputs(G: np.ndarray, C: np.ndarray) -> tuple[list[np.ndarray], ...]:
    def split(T: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
        return [np.ascontiguousarray(M[:3, :3]) for M in T], [np.ascontiguousarray(M[:3, 3:]) for M in T]

    return (*split(G), *split(C))


def opencv_x(args: tuple[list[np.ndarray], ...]) -> np.ndarray:
    R, t = cv2.calibrateHandEye(*args, method=cv2.CALIB_HAND_EYE_DANIILIDIS)
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = np.ravel(t)
    return X


def auto(G: np.ndarray, C: np.ndarray) -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return calibrate(G, C, SETUP)


def daniilidis(G: np.ndarray, C: np.ndarray) -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return calibrate(G, C, SETUP, method="daniilidis")


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]

    def line(cells: list[str]) -> str:
        return "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)) + " |"

    return "\n".join([line(header), "|" + "|".join("-" * (w + 2) for w in widths) + "|", *map(line, rows)])


def profile_auto(G: np.ndarray, C: np.ndarray, top: int = 12) -> str:
    auto(G, C)  # warm
    prof = cProfile.Profile()
    prof.enable()
    auto(G, C)
    prof.disable()
    out = io.StringIO()
    stats = pstats.Stats(prof, stream=out)
    stats.sort_stats("cumulative").print_stats(top)
    stats.sort_stats("tottime").print_stats(top)
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    return out.getvalue().replace(here + os.sep, "")


def spread(t: Timing) -> str:
    return f"{100 * t.spread:.0f} %"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=list(SIZES), help="numbers of poses")
    parser.add_argument("--repeats", type=int, default=7, help="samples at <= 100 poses (fewer above; default 7)")
    parser.add_argument("--quick", action="store_true", help="smoke run: 20 and 100 poses, 3 samples")
    parser.add_argument("--profile", action="store_true", help="always print a cProfile of auto at the largest size")
    args = parser.parse_args(argv)
    sizes = [20, 100] if args.quick else sorted(set(args.sizes))
    base = 3 if args.quick else max(1, args.repeats)
    min_sample = 0.05 if args.quick else 0.2

    import scipy

    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    print(f"{now}: python benchmarks/handeye_speed.py {' '.join(sys.argv[1:] if argv is None else argv)}".rstrip())
    cv_text = f"OpenCV {cv2.__version__} (cv2.getNumThreads() = {cv2.getNumThreads()})" if cv2 else "OpenCV missing"
    print(
        f"dualquat {version('dualquat')} ({source_state()}), numpy {np.__version__}, scipy {scipy.__version__}, "
        f"{cv_text}; Python {platform.python_version()}, {platform.machine()}, os.cpu_count() = {os.cpu_count()}"
    )
    threads = ", ".join(f"{k}={os.environ[k]}" for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS") if k in os.environ)
    print(
        f"BLAS threads: {threads or 'library defaults (OPENBLAS_NUM_THREADS / OMP_NUM_THREADS unset)'};"
        " dualquat's calibrate limits BLAS to one thread while it runs (dualquat._threads), OpenCV uses its own"
    )
    print(f"{SETUP}, robot noise {ROBOT_NOISE}, camera noise {CAMERA_NOISE} (rad, m); medians of interleaved samples\n")

    rows = []
    verdicts: list[tuple[str, bool]] = []
    first_slow: tuple[int, np.ndarray, np.ndarray] | None = None
    last_scene: tuple[int, np.ndarray, np.ndarray] | None = None
    cv_last: tuple[int, float] | None = None  # the largest N OpenCV ran at, and its time
    for n in sizes:
        sim = simulate(SETUP, n, robot_noise=ROBOT_NOISE, camera_noise=CAMERA_NOISE, seed=n)
        G, C = np.array(sim.T_base_gripper), np.array(sim.T_camera_target)
        last_scene = (n, G, C)
        fns = {"auto": lambda G=G, C=C: auto(G, C), "daniilidis": lambda G=G, C=C: daniilidis(G, C)}
        cv_args = None
        if cv2 is not None and opencv_bytes(n) <= OPENCV_MAX_BYTES:
            cv_args = opencv_inputs(G, C)
            fns["opencv"] = lambda a=cv_args: opencv_x(a)
        reps = repeats_for(n, base)
        print(f"  timing N = {n} ({reps} samples) ...", file=sys.stderr, flush=True)
        t = measure_many(fns, repeats=reps, warmup=1, min_sample_time=min_sample)
        err_auto = x_error(np.asarray(auto(G, C).X), sim.X)
        err_dan = x_error(np.asarray(daniilidis(G, C).X), sim.X)
        err_cv = x_error(opencv_x(cv_args), sim.X) if cv_args is not None else None
        if "opencv" in t:
            cv_time, cv_cell = t["opencv"].median, format_seconds(t["opencv"].median)
            cv_last = (n, cv_time)
        elif cv2 is None:
            cv_time, cv_cell = None, "-"
        else:
            est = cv_last[1] * (n * (n - 1)) / (cv_last[0] * (cv_last[0] - 1)) if cv_last else None
            cv_time = est
            cv_cell = f"not run ({opencv_bytes(n) / 1e9:.0f} GB)" + (f", est. ~{format_seconds(est)}" if est else "")
        ratio = cv_time / t["auto"].median if cv_time else None
        rows.append(
            [
                f"{n:,}",
                format_seconds(t["auto"].median),
                cv_cell,
                ("" if "opencv" in t else "est. ") + f"{ratio:.2f}x" if ratio else "-",
                format_seconds(t["daniilidis"].median),
                f"{err_auto[0]:.3f} / {err_dan[0]:.3f} / " + (f"{err_cv[0]:.3f}" if err_cv else "-"),
                f"{1000 * err_auto[1]:.2f} / {1000 * err_dan[1]:.2f} / "
                + (f"{1000 * err_cv[1]:.2f}" if err_cv else "-"),
                f"{spread(t['auto'])}" + (f" / {spread(t['opencv'])}" if "opencv" in t else ""),
            ]
        )
        if n >= 100 and ratio is not None:
            ok = ratio >= 1.0
            kind = "" if "opencv" in t else " (against the extrapolated OpenCV time)"
            verdicts.append((f"N = {n:,}: auto no slower than OpenCV Daniilidis{kind}: {ratio:.2f}x", ok))
            if not ok and first_slow is None:
                first_slow = (n, G, C)
        if n == 10_000:
            verdicts.append(
                (f"N = 10,000 in under 5 s: {format_seconds(t['auto'].median, 's')}", t["auto"].median < 5.0)
            )
    header = [
        "poses",
        "dualquat auto",
        "OpenCV Daniilidis",
        "OpenCV / auto",
        "dualquat daniilidis",
        "X rot err [deg] auto/dan/cv",
        "X t err [mm] auto/dan/cv",
        "spread auto / cv",
    ]
    print(markdown_table(header, rows))
    print("\n'OpenCV / auto' > 1x: auto is faster.  spread = (max - min) / median of the samples.")
    print("\ntargets (reported, not asserted):")
    if not verdicts:
        print("  n/a (no size >= 100 with OpenCV)")
    for text, ok in verdicts:
        print(f"  {text}   {'met' if ok else 'NOT met'}")
    if first_slow is None and args.profile and last_scene is not None:
        first_slow = last_scene
    if first_slow is not None:
        n, G, C = first_slow
        print(f"\ncProfile of one auto call at N = {n:,} (top functions, cumulative and own time):\n")
        print(profile_auto(G, C))
    return 0


if __name__ == "__main__":
    sys.exit(main())
