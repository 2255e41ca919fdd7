"""Screening and a robust start: which poses agree with each other.

Screening (:func:`screw_consistency`): the rotation angle θ and the pitch d = l . t of
a motion are invariants of its screw, so for every motion ``A X = X B`` they must be
the same for A and B, whatever X is.  Each pose gets the median, over its motions
with the other poses, of the normalized disagreement; a pose with a gross error
disagrees with almost everyone.

Robust start (:func:`robust_start`): least median of squares over minimal sets.  A
minimal set is three poses (their three motions; two with non-parallel axes already
determine X).  The hypotheses are made and scored in batches, vectorized: X by
Daniilidis' closed form on the three motions of each set, all sets in one batched SVD,
Y by the mean of the three stations' estimates (:func:`_minimal_hypotheses`); each
(X, Y) is scored by the medians over all poses of the squared rotation residuals and
of the squared translation residuals (their product, so that no weight between radians and
metres is needed), computed for the whole batch by one compiled kernel.  The best set
is solved once more by :func:`~dualquat.handeye.daniilidis.solve_daniilidis` (with its
half-turn re-alignment), whose residuals define the inliers.  The
number of samples follows the standard stopping rule ``m = log(1 - P) / log(1 - w³)``
with confidence ``P = 0.999`` and ``w`` the smaller of 0.5 and the inlier fraction of
the best hypothesis so far (so at least 52 samples, enough for up to half the poses
being outliers, and more when the best hypothesis sees more outliers), capped at
`max_samples`; sets are drawn from a seeded generator with probability proportional
to the product of their poses' weights, poses that the screening finds consistent
weighing more.  The inlier threshold adapts to the data's own noise: the noise scale
is estimated from the best hypothesis's residuals (medians, so outliers do not
inflate it), and a pose is an inlier if its squared normalized residual is below the
chi-square quantile at 1 - 1e-6 with 6 degrees of freedom (:data:`CHI2_6_REJECT`).
No constant depends on the length unit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .._rigid import invert_rigid
from ..errors import DegenerateMotionError
from .daniilidis import (
    CONDITIONING_FACTOR,
    NULL_SPACE_RTOL,
    align_signs,
    solve_daniilidis,
    stack_motion_equations,
    unit_null_combination,
)
from .pairs import motions, select_pairs
from .refine import ROUNDING_FLOOR, pose_residuals

__all__ = ["CHI2_6_999", "CHI2_6_REJECT", "RobustStart", "inliers_from_residuals", "robust_start", "screw_consistency"]

Array = NDArray[np.float64]

#: A pose is rejected when its squared normalized residual exceeds the chi-square
#: quantile with 6 degrees of freedom at 1 - 1e-6.  Gross errors lie orders of magnitude
#: above it; a looser quantile (99.9 %) rejected ~4 % of good poses at 10 poses
#: (residuals of so few poses are far from independent chi-square) and cost ~15 % of
#: accuracy in simulation, with no gross error missed either way.
CHI2_6_REJECT = 38.2583
#: The chi-square 99.9 % quantile with 6 degrees of freedom (for screening statistics).
CHI2_6_999 = 22.4577
#: Medians of chi-square with 3 degrees of freedom (a 3-vector of unit Gaussians).
_CHI2_3_MEDIAN = 2.36597
CONFIDENCE = 0.999
MAX_SAMPLES = 500
MAX_SCORED = 1000


@dataclass(frozen=True, eq=False)
class RobustStart:
    """The best minimal-set hypothesis and the inliers it defines."""

    X: Array  # (4, 4)
    Y: Array  # (4, 4)
    inliers: NDArray[np.bool_]  # (N,)
    samples: int


def _invariants(dq: Array) -> tuple[Array, Array]:
    """Rotation angle θ in [0, π] and pitch d = l . t of ``(M, 8)`` motions (d = |t| for pure translations)."""
    q = np.where(dq[:, :1] < 0, -dq[:, :4], dq[:, :4])
    n = np.linalg.norm(q[:, 1:], axis=1)
    theta = 2 * np.arctan2(n, q[:, 0])
    t = _core.dqtrans(dq)
    axis = q[:, 1:] / np.where(n > 0, n, 1.0)[:, None]
    d = np.where(n > 0, np.abs(np.einsum("ij,ij->i", axis, t)), np.linalg.norm(t, axis=1))
    return theta, d


def screw_consistency(G: Array, C: Array, setup: str, max_pairs: int = 20000) -> Array:
    """Per-pose inconsistency of the screw invariants, ``(N,)``: about 1 for good poses, large for gross errors.

    Parameters
    ----------
    G, C : (N, 8) unit dual quaternions of ``T_base_gripper`` and ``T_camera_target``.
    """
    n = len(G)
    pairs = select_pairs(n, "spread", max_pairs)
    A, B = motions(G, C, pairs, setup)
    ta, da = _invariants(A)
    tb, db = _invariants(B)
    e_theta = np.abs(ta - tb)
    e_d = np.abs(da - db)
    # Robust scales over all motions (the median motion is between two good poses).
    s_theta = np.median(e_theta) or 1.0
    s_d = np.median(e_d) or 1.0
    e = np.hypot(e_theta / s_theta, e_d / s_d) / np.sqrt(2)
    # Median over each pose's motions: sort the (pose, error) list once.
    pose = np.concatenate([pairs[:, 0], pairs[:, 1]])
    err = np.concatenate([e, e])
    order = np.lexsort((err, pose))
    pose, err = pose[order], err[order]
    starts = np.searchsorted(pose, np.arange(n))
    counts = np.bincount(pose, minlength=n)
    lo = starts + (counts - 1) // 2
    hi = starts + counts // 2
    return 0.5 * (err[lo] + err[hi])


def _scales(r: Array, length: float) -> tuple[float, float]:
    """Per-component noise variances (rotation, translation) from the median residual norms.

    Never below the rounding floor of :mod:`dualquat.handeye.refine` (`length` is the
    RMS camera-to-target distance), so that exact data have no "outliers".
    """
    rot = np.einsum("ni,ni->n", r[:, :3], r[:, :3])
    tra = np.einsum("ni,ni->n", r[:, 3:], r[:, 3:])
    s_r = float(np.median(rot) / _CHI2_3_MEDIAN)
    s_t = float(np.median(tra) / _CHI2_3_MEDIAN)
    return max(s_r, ROUNDING_FLOOR**2), max(s_t, (ROUNDING_FLOOR * length) ** 2)


def inliers_from_residuals(r: Array, length: float) -> NDArray[np.bool_]:
    """Inliers from ``(N, 6)`` residuals with noise scales estimated robustly from the same residuals."""
    s_r, s_t = _scales(r, length)
    d2 = np.einsum("ni,ni->n", r[:, :3], r[:, :3]) / s_r + np.einsum("ni,ni->n", r[:, 3:], r[:, 3:]) / s_t
    return np.asarray(d2 < CHI2_6_REJECT)


def _hypothesis(G: Array, C: Array, setup: str, idx: NDArray[np.intp]) -> tuple[Array, Array] | None:
    """X and Y (4 x 4) from the poses `idx` by Daniilidis' closed form, or None if they are degenerate."""
    pairs = select_pairs(len(idx), "all")
    A, B = motions(G[idx], C[idx], pairs, setup)
    try:
        x = solve_daniilidis(A, B).X
    except DegenerateMotionError:
        return None
    X = _core.dqtomat(x)
    return X, _mean_y(X, _core.dqtomat(G[idx]), _core.dqtomat(C[idx]), setup)


def _mean_y(X: Array, Gm: Array, Cm: Array, setup: str) -> Array:
    """Y ``(..., 4, 4)``: the mean of the K stations' estimates (sign-aligned quaternion sum, mean translation).

    X is ``(..., 4, 4)``, the poses Gm and Cm ``(..., K, 4, 4)``.
    """
    H = Gm if setup == "eye-in-hand" else invert_rigid(Gm)
    Ys = H @ X[..., None, :, :] @ Cm
    q = _core.mattoq(np.ascontiguousarray(Ys[..., :3, :3]))
    q = q * np.where(np.einsum("...ki,...i->...k", q, q[..., 0, :]) < 0, -1.0, 1.0)[..., None]
    qm = q.sum(axis=-2)
    Y = np.zeros((*Ys.shape[:-3], 4, 4))
    Y[..., :3, :3] = _core.qtomat(qm / np.linalg.norm(qm, axis=-1, keepdims=True))
    Y[..., :3, 3] = Ys[..., :3, 3].mean(axis=-2)
    Y[..., 3, 3] = 1.0
    return Y


def _minimal_hypotheses(G: Array, C: Array, setup: str, triples: NDArray[np.intp]) -> tuple[Array, Array, Array]:
    """X and Y ``(H, 4, 4)`` of many minimal sets at once by Daniilidis' closed form, and which are usable ``(H,)``.

    For each triple (i, j, k) of poses, the three motions between them go through the
    steps of :func:`dualquat.handeye.daniilidis.solve_daniilidis`, vectorized over the
    sets: signs aligned, translations conditioned by the set's own length scale, one
    batched SVD of the ``(H, 18, 8)`` stacked equations, the unit null combination;
    Y is the mean of the three stations' estimates.  (The re-alignment of motions near
    a half turn is left out: such a set only ranks worse.)  A set whose null space is
    more than two-dimensional (its motions share one axis) is unusable.
    """
    h = len(triples)
    pairs = triples[:, [[0, 1], [0, 2], [1, 2]]].reshape(-1, 2)
    A, B = align_signs(*motions(G, C, pairs, setup))
    t = np.concatenate([_core.dqtrans(A).reshape(h, 3, 3), _core.dqtrans(B).reshape(h, 3, 3)], axis=1)
    rms = np.sqrt(np.mean(np.einsum("hmi,hmi->hm", t, t), axis=1))
    scale = np.where(rms > 0, CONDITIONING_FACTOR * rms, 1.0)
    per_motion = np.repeat(scale, 3)[:, None]
    A = np.concatenate([A[:, :4], A[:, 4:] / per_motion], axis=1)
    B = np.concatenate([B[:, :4], B[:, 4:] / per_motion], axis=1)
    _, sv, vt = np.linalg.svd(stack_motion_equations(A, B).reshape(h, 18, 8), full_matrices=False)
    usable = (sv[:, 0] > 0) & (sv[:, 5] > NULL_SPACE_RTOL * sv[:, 0])
    x = _core.dqnormalize(unit_null_combination(vt[:, 6], vt[:, 7]))
    x = np.concatenate([x[:, :4], x[:, 4:] * scale[:, None]], axis=1)
    X = _core.dqtomat(x)
    Y = _mean_y(X, _core.dqtomat(G[triples]), _core.dqtomat(C[triples]), setup)
    return X, Y, usable & np.isfinite(X).all(axis=(1, 2))


def _lmeds_costs(X: Array, Y: Array, Gs: Array, Cs: Array, setup: str) -> tuple[Array, Array]:
    """Costs ``(H,)`` of hypotheses and their residuals ``(H, S, 6)`` on the scored poses."""
    r, _, _ = pose_residuals(X[:, None], Y[:, None], Gs, Cs, setup, jacobians=False)
    # Least median of squares in rotation and in translation; their product ranks
    # hypotheses whatever the length unit (no weight between radians and metres).
    med_rot = np.median(np.einsum("hni,hni->hn", r[..., :3], r[..., :3]), axis=1)
    med_tra = np.median(np.einsum("hni,hni->hn", r[..., 3:], r[..., 3:]), axis=1)
    return np.log(np.maximum(med_rot, 1e-300)) + np.log(np.maximum(med_tra, 1e-300)), r


def _draw_triples(rng: np.random.Generator, n: int, count: int, p: Array) -> NDArray[np.intp]:
    """`count` triples of distinct poses, drawn with probability proportional to ``p_i p_j p_k``."""
    out = rng.choice(n, size=(count, 3), p=p)
    while True:
        bad = (out[:, 0] == out[:, 1]) | (out[:, 0] == out[:, 2]) | (out[:, 1] == out[:, 2])
        if not bad.any():
            return out
        out[bad] = rng.choice(n, size=(int(bad.sum()), 3), p=p)


#: Hypotheses are generated and scored this many at a time.
BATCH = 64


def robust_start(
    G: Array,
    C: Array,
    setup: str,
    consistency: Array,
    seed: int | None = 0,
    max_samples: int = MAX_SAMPLES,
    progress: Callable[[str, float], None] | None = None,
) -> RobustStart:
    """Least-median-of-squares hypothesis over minimal sets of three poses; see the module docstring.

    Parameters
    ----------
    G, C : (N, 8) unit dual quaternions of the poses.
    consistency : (N,) screening scores; poses with low scores are sampled more often.
    seed : seed of the sampling generator (fixed by default: the same data, the same answer).
    progress : called as ``progress("sampling", fraction_done)`` after each batch of samples.
    """
    n = len(G)
    Gm, Cm = _core.dqtomat(G), _core.dqtomat(C)
    length = float(np.sqrt(np.mean(np.einsum("ni,ni->n", Cm[:, :3, 3], Cm[:, :3, 3])))) or 1.0
    # Hypotheses are scored on at most MAX_SCORED poses (evenly spaced): medians of
    # a thousand residuals rank them as well as all of them would.
    scored = np.linspace(0, n - 1, min(n, MAX_SCORED)).astype(np.intp)
    Gs, Cs = Gm[scored], Cm[scored]
    rng = np.random.default_rng(seed)
    weights = 1.0 / (1.0 + np.asarray(consistency) ** 2)
    weights /= weights.sum()
    best_cost, best_triple, best_r = np.inf, None, None
    needed = np.log(1 - CONFIDENCE) / np.log(1 - 0.5**3)
    samples = 0
    while samples < min(needed, max_samples):
        count = min(int(np.ceil(min(needed, max_samples))) - samples, BATCH)
        triples = _draw_triples(rng, n, count, weights)
        samples += count
        X, Y, usable = _minimal_hypotheses(G, C, setup, triples)
        if usable.any():
            costs, r = _lmeds_costs(X[usable], Y[usable], Gs, Cs, setup)
            k = int(np.argmin(costs))
            if costs[k] < best_cost:
                best_cost, best_triple, best_r = float(costs[k]), triples[usable][k], r[k]
                # The inlier fraction a hypothesis claims for itself is only trusted to ask
                # for more samples, never fewer than the 50 %-outlier count.
                w_inlier = min(max(float(inliers_from_residuals(best_r, length).mean()), 1e-3), 0.5)
                needed = np.log(1 - CONFIDENCE) / np.log(max(1 - w_inlier**3, 1e-12))
        if progress is not None:
            progress("sampling", min(samples / min(needed, max_samples), 1.0))
    if best_triple is None:
        raise DegenerateMotionError(
            f"No three of the {n} poses determine X (every sampled set rotates about a single axis)."
        )
    # The winning set, solved properly.
    hyp = _hypothesis(G, C, setup, best_triple)
    if hyp is None:  # pragma: no cover - the batched solve found the set usable
        X, Y, _ = _minimal_hypotheses(G, C, setup, best_triple[None])
        hyp = (X[0], Y[0])
    X, Y = hyp
    r, _, _ = pose_residuals(X, Y, Gm, Cm, setup, jacobians=False)
    return RobustStart(X, Y, inliers_from_residuals(r, length), samples)
