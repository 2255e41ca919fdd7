"""Dual-quaternion algebra: dualquat against its peers, one table of medians.

Rows: the product of two batches of dual quaternions, 4x4 matrix -> dual quaternion,
dual quaternion -> 4x4 matrix, one transform per point applied to N points, ScLERP of
N pairs at one t per pair, exp (twist -> dual quaternion) and log (dual quaternion ->
twist) of N elements, N dual-quaternion blends of 4 poses each, and one product of two
single dual quaternions through the public array function.
Columns: dualquat's public functions (with their argument checks), dualquat's raw
kernels, pytransform3d's batch functions, scipy's RigidTransform (dual quaternions in
and out, and on prebuilt objects), scipy's slerp of the rotations alone (a reference
for the ScLERP row, not a peer), a product built on numpy-quaternion, and two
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
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from _env import source_state, version
from _timing import Timing, format_seconds, measure_many

import dualquat.dual_quaternion as dq
import dualquat.interpolate as dqi
import dualquat.screw as dqs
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
    from scipy.spatial.transform import Rotation, Slerp
except ImportError:  # pragma: no cover - optional peer
    Rotation = Slerp = None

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
    ("slerp", "scipy slerp (rotation only)"),
    ("npq", "numpy-quaternion"),
    ("copyto", "np.copyto"),
    ("copy", "copy floor"),
]
# Columns that compute the row's result (and so are checked); the others are floors.
COMPUTING = ("kernel", "pt3d", "scipy_dq", "scipy", "slerp", "npq")
# Cases timed in a row but printed below the table, not in a column: key -> name.
EXTRAS = {
    "add": "np.add(a, b)",
    "unaligned": "dualquat, b not sign-aligned",
    "pt3d_pair": "pytransform3d per pair",
    "slerp_class": "scipy Slerp class",
}
# Extras that compute the row's result: checked like the columns, but not counted in "checked".
CHECKED_EXTRAS = ("unaligned", "pt3d_pair", "slerp_class")
# Labels of the rows that the summary below the table reads.
PRODUCT = "dual-quaternion product"
SCLERP = "ScLERP of N pairs, one t per pair"
SINGLE = "single product dq.multiply(a, b)"
# Pairs for pytransform3d's per-pair ScLERP (a Python loop); its time is scaled linearly to N.
PAIR_SUBSET = 1000

FOOTNOTES = f"""\
What each column times (inputs are built outside the timed region; "x" = time / dualquat's time; "-" = no
equivalent, or the peer is not installed):
  dualquat        the public function: dq.multiply(a, b), dq.from_matrix(T), dq.as_matrix(a),
                  dq.transform_points(a, p), interpolate.sclerp(a, b, t) (t of shape (N,)), screw.exp(xi),
                  screw.log(a), interpolate.blend(D, w) (D (N, 4, 8), w (N, 4)), argument checks included:
                  from_matrix tests every matrix for being a rigid transform, as_matrix, transform_points,
                  sclerp, log and blend every dual quaternion for being unit, exp every twist for being finite;
                  multiply checks nothing.
  dualquat kernel the C generalized ufunc alone, no checks: _core.dqmul, mattodq, dqtomat, dqtransform, sclerp,
                  dqexp, dqlog.  Blending has no single kernel (einsums, np.where, _core.dqnormalize in Python).
  pytransform3d   pytransform3d.trajectories batch functions: batch_concatenate_dual_quaternions,
                  dual_quaternions_from_transforms, transforms_from_dual_quaternions,
                  batch_dq_prod_vector (its only batch point transform that takes one dual quaternion
                  per point), dual_quaternions_sclerp(a, b, t); exp and log go through 4x4 matrices, conversion
                  included: dual_quaternions_from_transforms(transforms_from_exponential_coordinates(xi)) and
                  exponential_coordinates_from_transforms(transforms_from_dual_quaternions(a)); no blending (DLB)
                  function; single row: pytransform3d.transformations.concatenate_dual_quaternions
                  (a, b, unit=False), i.e. without its unit check (dualquat's multiply has none).
  scipy RT (dq in/out)  dual quaternions in and out, as dualquat does:
                  product: (RT.from_dual_quat(a) * RT.from_dual_quat(b)).as_dual_quat();
                  matrix -> dq: RT.from_matrix(T).as_dual_quat(); dq -> matrix:
                  RT.from_dual_quat(a).as_matrix(); points: RT.from_dual_quat(a).apply(p);
                  exp: RT.from_exp_coords(xi).as_dual_quat(); log: RT.from_dual_quat(a).as_exp_coords()
                  (all with scalar_first=True; from_dual_quat normalizes, from_matrix orthonormalizes by SVD).
                  RigidTransform has no ScLERP; its mean() is a chordal L2 rotation mean plus a weighted
                  mean translation, a different average from DLB, so the blending row is left empty.
  scipy RT (objects)  the operation alone on RigidTransform objects built outside the timed region
                  (RT.from_dual_quat(a)): A * B, RT.from_matrix(T), A.as_matrix() (a copy of the stored
                  matrices), A.apply(p), RT.from_exp_coords(xi), A.as_exp_coords().  Results stay
                  RigidTransform objects (converted for the check only).
  scipy slerp (rotation only)  a reference, not a peer: the ScLERP row's rotations alone (the real parts of a and
                  b, quaternions in and out): ra * Rotation.from_rotvec((ra.inv() * rb).as_rotvec() * t[:, None])
                  with ra, rb = Rotation.from_quat(real parts, scalar_first=True), i.e. the two steps of
                  scipy's Slerp (its __init__ and __call__) on N pairs at once, without its time search.
                  The Slerp class itself takes one sequence of keyframes; see "scipy Slerp class" below the
                  table.  Checked against the real part of dualquat's ScLERP.
  numpy-quaternion  real and dual parts as two quaternion arrays made with quaternion.as_quat_array
                  outside the timed region (points: quaternion.from_vector_part, also outside); outputs
                  stay quaternion arrays.  product: (ar*br, ar*bd + ad*br); matrix -> dq:
                  r = from_rotation_matrix(R, nonorthogonal=False), d = 0.5*(0, t)*r; dq -> matrix:
                  as_rotation_matrix(r) and t = 2 vec(d r*) written into a 4x4; points: r p r* + 2 d r*.
                  No dual-quaternion ScLERP, exp, log or blending of its own: those rows are left empty.
  np.copyto       np.copyto(out, src) into a preallocated buffer the size of the row's output (no
                  allocation, pages already touched).
  copy floor      src.copy() of an array the size of the row's output ((N, 8) for the product, matrix -> dq,
                  ScLERP, exp and blending, (N, 4, 4), (N, 3), (N, 6) for log, (8,)): one allocation + write of
                  the output and a read of the same bytes (blending reads 4x that: its (N, 4, 8) poses).  This is
                  the floor the targets use, since every timed function allocates its result.  The product also
                  reads a second input, so np.add(a, b) is printed below as the product's exact memory traffic.
  checked         max deviation of every computing peer from dualquat (dual quaternions compared up to
                  sign), and how many peers are within 1e-9.
ScLERP inputs: b is sign-aligned to a (real parts with a non-negative dot product) outside the timed region and
given to every library, so that all take the same shortest screw; dualquat on the unaligned b is printed below.
pytransform3d also has a per-pair transformations.dual_quaternion_sclerp: timed on the first {PAIR_SUBSET} pairs (all
if N is smaller) and scaled linearly to N, below the table."""


@dataclass(frozen=True)
class Case:
    """One cell: the call to time, how to turn its result into an array to check, and what to check it against.

    ``expected`` maps dualquat's result to what the case computes (None: the whole result).
    """

    run: Callable[[], Any]
    result: Callable[[Any], np.ndarray] = np.asarray
    expected: Callable[[np.ndarray], np.ndarray] | None = None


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
    # ScLERP: pairs (a, b) at one t per pair; b sign-aligned to a for every library, the raw b kept for one extra.
    ts = rng.uniform(0.0, 1.0, n)
    b_raw = b
    b_al = np.where((np.einsum("ij,ij->i", a[:, :4], b[:, :4]) < 0)[:, None], -b, b)
    # exp / log: the twists of a (|omega| <= pi, so log's answer is unique); log takes a itself.
    xi = dqs.log(a)
    # Blending: N blends of 4 poses each, positive weights summing to 1.
    poses = random_unit_dq(rng, 4 * n).reshape(n, 4, 8)
    w = rng.uniform(0.0, 1.0, (n, 4))
    w /= w.sum(axis=-1, keepdims=True)

    out8, out44, out3, out1 = np.empty_like(a), np.empty_like(T), np.empty_like(p), np.empty_like(a1)
    out6 = np.empty_like(xi)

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
    sclerp = {
        "dualquat": Case(lambda: dqi.sclerp(a, b_al, ts)),
        "kernel": Case(lambda: _core.sclerp(a, b_al, ts)),
        "copyto": Case(lambda: np.copyto(out8, a)),
        "copy": Case(lambda: a.copy()),
        "unaligned": Case(lambda: dqi.sclerp(a, b_raw, ts)),
    }
    exp = {
        "dualquat": Case(lambda: dqs.exp(xi)),
        "kernel": Case(lambda: _core.dqexp(xi)),
        "copyto": Case(lambda: np.copyto(out8, a)),
        "copy": Case(lambda: a.copy()),
    }
    log = {
        "dualquat": Case(lambda: dqs.log(a)),
        "kernel": Case(lambda: _core.dqlog(a)),
        "copyto": Case(lambda: np.copyto(out6, xi)),
        "copy": Case(lambda: xi.copy()),
    }
    blend = {
        "dualquat": Case(lambda: dqi.blend(poses, w)),
        "copyto": Case(lambda: np.copyto(out8, a)),
        "copy": Case(lambda: a.copy()),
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
        sclerp["pt3d"] = Case(lambda: pt3d_traj.dual_quaternions_sclerp(a, b_al, ts))
        exp["pt3d"] = Case(
            lambda: pt3d_traj.dual_quaternions_from_transforms(pt3d_traj.transforms_from_exponential_coordinates(xi))
        )
        log["pt3d"] = Case(
            lambda: pt3d_traj.exponential_coordinates_from_transforms(pt3d_traj.transforms_from_dual_quaternions(a))
        )
        m = min(n, PAIR_SUBSET)

        def pt3d_pairs() -> np.ndarray:
            return np.array([pt3d_tf.dual_quaternion_sclerp(a[i], b_al[i], ts[i]) for i in range(m)])

        sclerp["pt3d_pair"] = Case(pt3d_pairs, expected=lambda ref: ref[:m])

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
        exp["scipy_dq"] = Case(lambda: as_dq(RT.from_exp_coords(xi)))
        exp["scipy"] = Case(lambda: RT.from_exp_coords(xi), as_dq)
        log["scipy_dq"] = Case(lambda: RT.from_dual_quat(a, scalar_first=True).as_exp_coords())
        log["scipy"] = Case(lambda: A.as_exp_coords())

    if Rotation is not None:
        qa, qb = np.ascontiguousarray(a[:, :4]), np.ascontiguousarray(b_al[:, :4])
        tcol = ts[:, None]

        def scipy_slerp() -> np.ndarray:
            ra = Rotation.from_quat(qa, scalar_first=True)
            rb = Rotation.from_quat(qb, scalar_first=True)
            return (ra * Rotation.from_rotvec((ra.inv() * rb).as_rotvec() * tcol)).as_quat(scalar_first=True)

        # The Slerp class on one sequence of 2N keyframes a0, b0, a1, b1, ... at times 0, 1, 2, ...:
        # pair i is sampled at 2i + t[i] (N - 1 of its 2N - 1 intervals, b_i -> a_(i+1), are unused).
        keys = np.ascontiguousarray(np.stack([qa, qb], axis=1).reshape(2 * n, 4))
        key_times = np.arange(2 * n, dtype=float)
        query = 2.0 * np.arange(n) + ts

        def scipy_slerp_class() -> np.ndarray:
            return Slerp(key_times, Rotation.from_quat(keys, scalar_first=True))(query).as_quat(scalar_first=True)

        def real_part(ref: np.ndarray) -> np.ndarray:
            return ref[:, :4]

        sclerp["slerp"] = Case(scipy_slerp, expected=real_part)
        sclerp["slerp_class"] = Case(scipy_slerp_class, expected=real_part)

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
        Row(PRODUCT, "ms", product, True),
        Row("4x4 matrix -> dual quaternion", "ms", to_dq, True),
        Row("dual quaternion -> 4x4 matrix", "ms", to_mat, False),
        Row("transform points (one dq per point)", "ms", points, False),
        Row(SCLERP, "ms", sclerp, True),
        Row("exp: twist -> dual quaternion", "ms", exp, True),
        Row("log: dual quaternion -> twist", "ms", log, False),
        Row("blend N x 4 poses (DLB)", "ms", blend, True),
        Row(SINGLE, "us", single, True),
    ]
    return rows


def check_row(row: Row) -> tuple[dict[str, float], str]:
    """Run every computing case once and compare it with dualquat's result.

    Returns every deviation by key (the checked extras too) and the "checked" cell, which counts the columns only.
    """
    ref = np.asarray(row.cases["dualquat"].run(), dtype=float)
    devs = {}
    for key in (*COMPUTING, *CHECKED_EXTRAS):
        case = row.cases.get(key)
        if case is not None:
            expected = ref if case.expected is None else case.expected(ref)
            devs[key] = deviation(case.result(case.run()), expected, row.sign_free)
    extras = {key: devs.pop(key) for key in CHECKED_EXTRAS if key in devs}
    if not devs:
        return extras, "-"
    ok = sum(d <= CHECK_TOL for d in devs.values())
    text = f"{ok}/{len(devs)} ok, max {max(devs.values()):.1e}"
    bad = [dict(COLUMNS)[k] for k, d in devs.items() if not d <= CHECK_TOL]
    if bad:
        text += " FAIL: " + ", ".join(bad)
    return {**devs, **extras}, text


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
    peers = [
        ("pytransform3d", pt3d_traj),
        ("scipy RigidTransform", RigidTransform),
        ("scipy Rotation / Slerp", Rotation),
        ("numpy-quaternion", npq),
    ]
    missing = [name for name, mod in peers if mod is None]
    if missing:
        print("not installed (cells left empty): " + ", ".join(missing))
    sys.stdout.flush()

    rows = build_rows(n)
    header = ["operation", *(h for _, h in COLUMNS), "checked"]
    table: list[list[str]] = []
    timings: dict[tuple[str, str], Timing] = {}
    deviations: dict[tuple[str, str], float] = {}
    for row in rows:
        devs, checked = check_row(row)
        deviations.update({(row.label, key): d for key, d in devs.items()})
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

    product_row, sclerp_row = PRODUCT, SCLERP
    prod = timings[product_row, "dualquat"].median
    floor = timings[product_row, "copy"].median
    traffic = timings[product_row, "add"].median
    single = timings[SINGLE, "dualquat"].median
    pt3d = timings.get((product_row, "pt3d"))
    (worst_row, worst_key), worst = max(timings.items(), key=lambda item: item[1].spread)
    print()
    print(
        f"product / copy floor (a.copy() of (N, 8)) = {prod / floor:.2f}x;"
        f" product / np.add(a, b) = {prod / traffic:.2f}x;"
        f" np.copyto is {timings[product_row, 'copyto'].median / floor:.2f}x the copy floor"
    )
    sclerp_dq = timings[sclerp_row, "dualquat"].median
    unaligned = timings[sclerp_row, "unaligned"].median
    print(
        f"ScLERP, dualquat on the unaligned b (about half the pairs flipped inside the kernel):"
        f" {format_seconds(unaligned, 'ms')} ({unaligned / sclerp_dq:.2f}x the aligned b),"
        f" max deviation {deviations[sclerp_row, 'unaligned']:.1e}"
    )
    pair = timings.get((sclerp_row, "pt3d_pair"))
    if pair is not None:
        m = min(n, PAIR_SUBSET)
        scaled = pair.median * n / m
        batch = timings[sclerp_row, "pt3d"].median
        print(
            f"ScLERP, pytransform3d per pair (transformations.dual_quaternion_sclerp in a loop, {m:,} pairs"
            f" scaled to N): {format_seconds(scaled, 'ms')} ({format_ratio(scaled / sclerp_dq)} dualquat,"
            f" {format_ratio(scaled / batch)} its batch function), max deviation"
            f" {deviations[sclerp_row, 'pt3d_pair']:.1e}"
        )
    slerp_class = timings.get((sclerp_row, "slerp_class"))
    if slerp_class is not None:
        column = timings[sclerp_row, "slerp"].median
        print(
            f"ScLERP, scipy Slerp class (rotation only, one Slerp over 2N keyframes a0, b0, a1, b1, ... sampled"
            f" at 2i + t_i): {format_seconds(slerp_class.median, 'ms')} ({format_ratio(slerp_class.median / sclerp_dq)}"
            f" dualquat, {format_ratio(slerp_class.median / column)} the slerp column), max deviation"
            f" {deviations[sclerp_row, 'slerp_class']:.1e}"
        )
    names = {**dict(COLUMNS), **EXTRAS}
    print(
        f"noise: the widest spread is {worst.spread:.0%} of the median ((max - min) / median of the samples),"
        f" in '{worst_row}' / {names[worst_key]}"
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
