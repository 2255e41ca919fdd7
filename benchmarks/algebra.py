"""Dual-quaternion algebra: dualquat against its peers, one table of medians.

Rows: the product of two batches of dual quaternions, 4x4 matrix -> dual quaternion,
dual quaternion -> 4x4 matrix, one transform per point applied to N points, and one
product of two single dual quaternions through the public array function.
Columns: dualquat's public functions (with their argument checks), dualquat's raw
kernels, pytransform3d's batch functions, scipy's RigidTransform (dual quaternions in
and out, and on prebuilt objects), a product built on numpy-quaternion, and two
memory-copy floors.  Every cell is a median over ``--repeats`` samples and its ratio
to dualquat's public function (``> 1``: dualquat is faster).

Every library gets the same data (random unit dual quaternions made with dualquat,
converted as each peer needs outside the timed region), and each peer's result is
checked against dualquat's before it is timed.  Timings are reported, never asserted:
the script exits 0 whatever it measures.

    python benchmarks/algebra.py              # N = 10**6, 7 repeats
    python benchmarks/algebra.py --quick      # N = 10**4, a smoke run
    python benchmarks/algebra.py --n 100000 --repeats 11
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata
from typing import Any

import numpy as np
from _timing import Timing, format_seconds, measure_many

import dualquat.dual_quaternion as dq
from dualquat import _core

try:
    import pytransform3d.trajectories as pt3d_traj
    import pytransform3d.transformations as pt3d_tf
except ImportError:  # pragma: no cover - optional peer
    pt3d_traj = pt3d_tf = None

try:
    from scipy.spatial.transform import RigidTransform
except ImportError:  # pragma: no cover - scipy < 1.16
    RigidTransform = None

try:
    import quaternion as npq
except ImportError:  # pragma: no cover - optional peer
    npq = None

CHECK_TOL = 1e-9

# (key, header) of the timing columns, in table order.
COLUMNS = [
    ("dualquat", "dualquat"),
    ("kernel", "dualquat kernel"),
    ("pt3d", "pytransform3d"),
    ("scipy_dq", "scipy RT (dq in/out)"),
    ("scipy", "scipy RT (objects)"),
    ("npq", "numpy-quaternion"),
    ("copyto", "np.copyto"),
    ("copy", "copy floor"),
]
# Columns that compute the row's result (and so are checked); the others are floors.
COMPUTING = ("kernel", "pt3d", "scipy_dq", "scipy", "npq")

FOOTNOTES = """\
What each column times (inputs are built outside the timed region; "x" = time / dualquat's time):
  dualquat        the public function: dq.multiply(a, b), dq.from_matrix(T), dq.as_matrix(a),
                  dq.transform_points(a, p); from_matrix / as_matrix / transform_points include
                  their argument checks (rigid-transform / unit-dual-quaternion test over the batch).
  dualquat kernel the C generalized ufunc alone, no checks: _core.dqmul, mattodq, dqtomat, dqtransform.
  pytransform3d   pytransform3d.trajectories batch functions: batch_concatenate_dual_quaternions,
                  dual_quaternions_from_transforms, transforms_from_dual_quaternions,
                  batch_dq_prod_vector (its only batch point transform that takes one dual quaternion
                  per point); single row: pytransform3d.transformations.concatenate_dual_quaternions
                  (a, b, unit=False), i.e. without its unit check (dualquat's multiply has none).
  scipy RT (dq in/out)  dual quaternions in and out, as dualquat does:
                  product: (RT.from_dual_quat(a) * RT.from_dual_quat(b)).as_dual_quat();
                  matrix -> dq: RT.from_matrix(T).as_dual_quat(); dq -> matrix:
                  RT.from_dual_quat(a).as_matrix(); points: RT.from_dual_quat(a).apply(p)
                  (all with scalar_first=True; from_dual_quat normalizes, from_matrix orthonormalizes by SVD).
  scipy RT (objects)  the operation alone on RigidTransform objects built outside the timed region
                  (RT.from_dual_quat(a)): A * B, RT.from_matrix(T), A.as_matrix() (a copy of the stored
                  matrices), A.apply(p).  Results stay RigidTransform objects (converted for the check only).
  numpy-quaternion  real and dual parts as two quaternion arrays made with quaternion.as_quat_array
                  outside the timed region (points: quaternion.from_vector_part, also outside); outputs
                  stay quaternion arrays.  product: (ar*br, ar*bd + ad*br); matrix -> dq:
                  r = from_rotation_matrix(R, nonorthogonal=False), d = 0.5*(0, t)*r; dq -> matrix:
                  as_rotation_matrix(r) and t = 2 vec(d r*) written into a 4x4; points: r p r* + 2 d r*.
  np.copyto       np.copyto(out, src) into a preallocated buffer the size of the row's output (no
                  allocation, pages already touched).
  copy floor      src.copy() of an array the size of the row's output ((N, 8) for the product and
                  matrix -> dq, (N, 4, 4), (N, 3), (8,)): one allocation + write of the output and a
                  read of the same bytes.  This is the floor the targets use, since every timed function
                  allocates its result.  The product also reads a second input, so np.add(a, b) is
                  printed below as the product's exact memory traffic.
  checked         max deviation of every computing peer from dualquat (dual quaternions compared up to
                  sign), and how many peers are within 1e-9."""


@dataclass(frozen=True)
class Case:
    """One cell: the call to time, and how to turn its result into an array to check."""

    run: Callable[[], Any]
    result: Callable[[Any], np.ndarray] = np.asarray


@dataclass(frozen=True)
class Row:
    label: str
    unit: str
    cases: dict[str, Case]
    sign_free: bool  # results are dual quaternions: q and -q are equal


def random_unit_dq(rng: np.random.Generator, n: int) -> np.ndarray:
    """Random unit dual quaternions: uniform rotations, translations in [-1, 1]^3, made with dualquat."""
    q = rng.standard_normal((n, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return dq.from_rotation_translation(q, rng.uniform(-1.0, 1.0, (n, 3)))


def deviation(x: np.ndarray, ref: np.ndarray, sign_free: bool) -> float:
    """Max absolute difference; for dual quaternions, per element the smaller of ``|x - ref|``, ``|x + ref|``."""
    x = np.asarray(x, dtype=float).reshape(ref.shape)
    axes = tuple(range(1, ref.ndim)) if ref.ndim > 1 else None
    err = np.abs(x - ref).max(axis=axes)
    if sign_free:
        err = np.minimum(err, np.abs(x + ref).max(axis=axes))
    return float(np.max(err))


def npq_parts(r: Any) -> np.ndarray:
    """``(real, dual)`` quaternion arrays or scalars -> float ``(..., 8)``."""
    return np.concatenate([npq.as_float_array(r[0]), npq.as_float_array(r[1])], axis=-1)


def build_rows(n: int, seed: int = 20240613) -> list[Row]:
    """The table's rows; the product's also times ``np.add(a, b)`` (its memory traffic, key "add")."""
    rng = np.random.default_rng(seed)
    a = random_unit_dq(rng, n)
    b = random_unit_dq(rng, n)
    T = dq.as_matrix(a)
    p = rng.uniform(-10.0, 10.0, (n, 3))
    a1, b1 = random_unit_dq(rng, 1)[0], random_unit_dq(rng, 1)[0]

    out8, out44, out3, out1 = np.empty_like(a), np.empty_like(T), np.empty_like(p), np.empty_like(a1)

    product = {
        "dualquat": Case(lambda: dq.multiply(a, b)),
        "kernel": Case(lambda: _core.dqmul(a, b)),
        "copyto": Case(lambda: np.copyto(out8, a)),
        "copy": Case(lambda: a.copy()),
        "add": Case(lambda: np.add(a, b)),
    }
    to_dq = {
        "dualquat": Case(lambda: dq.from_matrix(T)),
        "kernel": Case(lambda: _core.mattodq(T)),
        "copyto": Case(lambda: np.copyto(out8, a)),
        "copy": Case(lambda: a.copy()),
    }
    to_mat = {
        "dualquat": Case(lambda: dq.as_matrix(a)),
        "kernel": Case(lambda: _core.dqtomat(a)),
        "copyto": Case(lambda: np.copyto(out44, T)),
        "copy": Case(lambda: T.copy()),
    }
    points = {
        "dualquat": Case(lambda: dq.transform_points(a, p)),
        "kernel": Case(lambda: _core.dqtransform(a, p)),
        "copyto": Case(lambda: np.copyto(out3, p)),
        "copy": Case(lambda: p.copy()),
    }
    single = {
        "dualquat": Case(lambda: dq.multiply(a1, b1)),
        "kernel": Case(lambda: _core.dqmul(a1, b1)),
        "copyto": Case(lambda: np.copyto(out1, a1)),
        "copy": Case(lambda: a1.copy()),
    }

    if pt3d_traj is not None:
        product["pt3d"] = Case(lambda: pt3d_traj.batch_concatenate_dual_quaternions(a, b))
        to_dq["pt3d"] = Case(lambda: pt3d_traj.dual_quaternions_from_transforms(T))
        to_mat["pt3d"] = Case(lambda: pt3d_traj.transforms_from_dual_quaternions(a))
        points["pt3d"] = Case(lambda: pt3d_traj.batch_dq_prod_vector(a, p))
        single["pt3d"] = Case(lambda: pt3d_tf.concatenate_dual_quaternions(a1, b1, unit=False))

    if RigidTransform is not None:
        RT = RigidTransform

        def as_dq(tf: Any) -> np.ndarray:
            return tf.as_dual_quat(scalar_first=True)

        A = RT.from_dual_quat(a, scalar_first=True)
        B = RT.from_dual_quat(b, scalar_first=True)
        A1 = RT.from_dual_quat(a1, scalar_first=True)
        B1 = RT.from_dual_quat(b1, scalar_first=True)
        product["scipy_dq"] = Case(
            lambda: as_dq(RT.from_dual_quat(a, scalar_first=True) * RT.from_dual_quat(b, scalar_first=True))
        )
        product["scipy"] = Case(lambda: A * B, as_dq)
        to_dq["scipy_dq"] = Case(lambda: as_dq(RT.from_matrix(T)))
        to_dq["scipy"] = Case(lambda: RT.from_matrix(T), as_dq)
        to_mat["scipy_dq"] = Case(lambda: RT.from_dual_quat(a, scalar_first=True).as_matrix())
        to_mat["scipy"] = Case(lambda: A.as_matrix())
        points["scipy_dq"] = Case(lambda: RT.from_dual_quat(a, scalar_first=True).apply(p))
        points["scipy"] = Case(lambda: A.apply(p))
        single["scipy_dq"] = Case(
            lambda: as_dq(RT.from_dual_quat(a1, scalar_first=True) * RT.from_dual_quat(b1, scalar_first=True))
        )
        single["scipy"] = Case(lambda: A1 * B1, as_dq)

    if npq is not None:

        def quat_parts(x: np.ndarray) -> tuple[Any, Any]:
            return npq.as_quat_array(np.ascontiguousarray(x[..., :4])), npq.as_quat_array(
                np.ascontiguousarray(x[..., 4:])
            )

        ar, ad = quat_parts(a)
        br, bd = quat_parts(b)
        pq = npq.from_vector_part(p)
        R, t = np.ascontiguousarray(T[:, :3, :3]), np.ascontiguousarray(T[:, :3, 3])
        ar1, ad1 = quat_parts(a1)
        br1, bd1 = quat_parts(b1)

        def npq_to_dq() -> tuple[Any, Any]:
            r = npq.from_rotation_matrix(R, nonorthogonal=False)
            return r, 0.5 * npq.from_vector_part(t) * r

        def npq_to_mat() -> np.ndarray:
            M = np.zeros((n, 4, 4))
            M[:, :3, :3] = npq.as_rotation_matrix(ar)
            M[:, :3, 3] = 2.0 * npq.as_vector_part(ad * ar.conjugate())
            M[:, 3, 3] = 1.0
            return M

        def npq_points() -> Any:
            rc = ar.conjugate()
            return ar * pq * rc + 2.0 * (ad * rc)

        product["npq"] = Case(lambda: (ar * br, ar * bd + ad * br), npq_parts)
        to_dq["npq"] = Case(npq_to_dq, npq_parts)
        to_mat["npq"] = Case(npq_to_mat)
        points["npq"] = Case(npq_points, npq.as_vector_part)
        single["npq"] = Case(lambda: (ar1 * br1, ar1 * bd1 + ad1 * br1), npq_parts)

    rows = [
        Row("dual-quaternion product", "ms", product, True),
        Row("4x4 matrix -> dual quaternion", "ms", to_dq, True),
        Row("dual quaternion -> 4x4 matrix", "ms", to_mat, False),
        Row("transform points (one dq per point)", "ms", points, False),
        Row("single product dq.multiply(a, b)", "us", single, True),
    ]
    return rows


def check_row(row: Row) -> tuple[dict[str, float], str]:
    """Run every computing case once and compare it with dualquat's result."""
    ref = np.asarray(row.cases["dualquat"].run(), dtype=float)
    devs = {}
    for key in COMPUTING:
        case = row.cases.get(key)
        if case is not None:
            devs[key] = deviation(case.result(case.run()), ref, row.sign_free)
    if not devs:
        return devs, "-"
    ok = sum(d <= CHECK_TOL for d in devs.values())
    text = f"{ok}/{len(devs)} ok, max {max(devs.values()):.1e}"
    bad = [dict(COLUMNS)[k] for k, d in devs.items() if not d <= CHECK_TOL]
    if bad:
        text += " FAIL: " + ", ".join(bad)
    return devs, text


def format_ratio(r: float) -> str:
    if r >= 100:
        return f"{r:.0f}x"
    if r >= 10:
        return f"{r:.1f}x"
    return f"{r:.2f}x"


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]

    def line(cells: list[str]) -> str:
        return "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)) + " |"

    sep = "|" + "|".join("-" * (w + 2) for w in widths) + "|"
    return "\n".join([line(header), sep, *(line(r) for r in rows)])


def version(dist: str) -> str:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return "not installed"


def source_state() -> str:
    """The commit of the dualquat tree being measured, and whether it has local changes."""
    here = os.path.dirname(os.path.abspath(__file__))
    try:
        head = subprocess.run(
            ["git", "-C", here, "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True, timeout=10
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", here, "status", "--porcelain", "--", "../src"],
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head + (" + local changes in src/" if dirty else "")


def environment_line() -> str:
    import scipy

    return (
        f"numpy {np.__version__}, scipy {scipy.__version__}, pytransform3d {version('pytransform3d')}, "
        f"numpy-quaternion {version('numpy-quaternion')}, dualquat {version('dualquat')} ({source_state()}); "
        f"Python {platform.python_version()}, {platform.machine()}, os.cpu_count() = {os.cpu_count()}"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=10**6, help="batch size N (default 10**6)")
    parser.add_argument("--repeats", type=int, default=7, help="samples per cell; the median is reported (default 7)")
    parser.add_argument("--quick", action="store_true", help="smoke run: N = 10**4 and shorter samples")
    parser.add_argument(
        "--min-sample-time",
        type=float,
        default=None,
        help="seconds per sample; fast calls are looped to fill it (default 0.2, 0.02 with --quick)",
    )
    args = parser.parse_args(argv)
    n = 10**4 if args.quick else args.n
    min_time = args.min_sample_time if args.min_sample_time is not None else (0.02 if args.quick else 0.2)

    print(f"dualquat algebra benchmark, {datetime.datetime.now().astimezone():%Y-%m-%d %H:%M %Z}")
    print(environment_line())
    print(
        f"N = {n:,}, float64, medians of {args.repeats} samples (>= {min_time} s each, after warm-up,"
        f" interleaved across a row's columns); "
        f"x = time / dualquat's time (> 1: dualquat is faster)"
    )
    peers = [("pytransform3d", pt3d_traj), ("scipy RigidTransform", RigidTransform), ("numpy-quaternion", npq)]
    missing = [name for name, mod in peers if mod is None]
    if missing:
        print("not installed (cells left empty): " + ", ".join(missing))
    sys.stdout.flush()

    rows = build_rows(n)
    header = ["operation", *(h for _, h in COLUMNS), "checked"]
    table: list[list[str]] = []
    timings: dict[tuple[str, str], Timing] = {}
    for row in rows:
        _, checked = check_row(row)
        cells = [f"{row.label} [{row.unit}]"]
        fns = {key: case.run for key, case in row.cases.items()}
        measured = measure_many(fns, repeats=args.repeats, min_sample_time=min_time)
        base = measured["dualquat"].median
        timings.update({(row.label, key): tm for key, tm in measured.items()})
        for key, _ in COLUMNS:
            tm = measured.get(key)
            if tm is None:
                cells.append("-")
                continue
            value = format_seconds(tm.median, row.unit).split()[0]
            cells.append(f"{value} ({format_ratio(tm.median / base)})")
        cells.append(checked)
        table.append(cells)
        sys.stdout.flush()
        print(f"  measured: {row.label}", file=sys.stderr, flush=True)

    print()
    print(markdown_table(header, table))
    print()
    print(FOOTNOTES)

    prod = timings[rows[0].label, "dualquat"].median
    floor = timings[rows[0].label, "copy"].median
    traffic = timings[rows[0].label, "add"].median
    single = timings[rows[4].label, "dualquat"].median
    pt3d = timings.get((rows[0].label, "pt3d"))
    (worst_row, worst_key), worst = max(timings.items(), key=lambda item: item[1].spread)
    print()
    print(
        f"product / copy floor (a.copy() of (N, 8)) = {prod / floor:.2f}x;"
        f" product / np.add(a, b) = {prod / traffic:.2f}x;"
        f" np.copyto is {timings[rows[0].label, 'copyto'].median / floor:.2f}x the copy floor"
    )
    print(
        f"noise: the widest spread is {worst.spread:.0%} of the median ((max - min) / median of the samples),"
        f" in '{worst_row}' / {dict(COLUMNS).get(worst_key, 'np.add(a, b)')}"
    )
    print()
    print("targets (reported, not asserted):")

    def verdict(ok: bool) -> str:
        return "MET" if ok else "NOT MET"

    print(f"  product within 3x of the copy floor:       {prod / floor:.2f}x   {verdict(prod <= 3 * floor)}")
    if pt3d is not None:
        speedup = pt3d.median / prod
        print(f"  product >= 10x faster than pytransform3d:  {speedup:.1f}x   {verdict(speedup >= 10)}")
    else:
        print("  product >= 10x faster than pytransform3d:  not measured (pytransform3d not installed)")
    print(f"  single product under 2 us:                 {single * 1e6:.3f} us   {verdict(single < 2e-6)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
