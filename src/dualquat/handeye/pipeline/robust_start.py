"""Stage 2 of the ``auto`` pipeline, the robust start: which poses agree with each other.

Robust start (:func:`robust_start`): least median of squares over minimal sets.  A
minimal set is three poses (their three motions; two with non-parallel axes already
determine X).  The hypotheses are made and scored in batches, vectorized: X by
Daniilidis' closed form on the three motions of each set, all sets in one batched SVD,
Y by the mean of the three stations' estimates (:func:`_minimal_hypotheses`); each
(X, Y) is scored by the medians over all poses of the squared rotation residuals and
of the squared translation residuals (their product, so that no weight between radians and
metres is needed), computed for the whole batch by one compiled kernel.  The best set
is solved once more by :func:`~dualquat.handeye.closed_form.daniilidis.solve_daniilidis` (with its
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
chi-square quantile at 1 - 1e-6 with 6 degrees of freedom (:mod:`.outliers`).
No constant depends on the length unit.

With the camera's translations known up to a factor s (``scaled=True``), each minimal
set gives X and s by the scaled linear closed form
(:func:`~dualquat.handeye.closed_form.andreff_scaled.scaled_solutions`, batched), Y
from the stations with the camera translations scaled by s, and the residuals are those
of the scaled model (the translation in the camera file's unit, so the robust scales
and the inlier test are unchanged).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ... import _core
from ...errors import DegenerateMotionError
from ..closed_form._steps import align_signs
from ..closed_form.andreff_scaled import scaled_solutions, solve_andreff_scaled
from ..closed_form.daniilidis import (
    CONDITIONING_FACTOR,
    NULL_SPACE_RTOL,
    solve_daniilidis,
    stack_motion_equations,
    unit_null_combination,
)
from ..closed_form.planar import solve_planar
from ..model import camera_distance, pose_residuals
from ..pairs import evenly_spaced, select_pairs
from ..setups import mean_pose, motions, scaled_translations, station_estimates_of_y
from .outliers import inliers_from_residuals

__all__ = ["MAX_SAMPLES", "RobustStart", "robust_start"]

Array = NDArray[np.float64]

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
    #: Poses in the largest consensus: the minimal set of the hypothesis best by a low order
    #: statistic (:func:`consensus_quantile`) and the others that agree with it at that scale.  Fewer than half of
    #: the poses means that they disagree beyond what a median can resolve.
    agreeing: int
    #: The camera scale of the hypothesis (``scaled=True``), else None.
    scale: float | None = None


def _hypothesis(
    G: Array, C: Array, setup: str, idx: NDArray[np.intp], planar: bool = False, scaled: bool = False
) -> tuple[Array, Array, float | None] | None:
    """X, Y (4 x 4) and the camera scale (or None) from the poses `idx` by a closed form; None if degenerate.

    Daniilidis' (the seed's), for motions about one axis the planar closed form
    (:func:`~dualquat.handeye.closed_form.planar.solve_planar`, X's translation along the
    axis 0), or with ``scaled`` the scaled linear one (Andreff et al. 2001).
    """
    pairs = select_pairs(len(idx), "all")
    A, B = motions(G[idx], C[idx], pairs, setup)
    scale: float | None = None
    try:
        if scaled:
            x, scale = solve_andreff_scaled(A, B)
        else:
            x = solve_planar(A, B)[0] if planar else solve_daniilidis(A, B).X
    except DegenerateMotionError:
        return None
    if scale is not None and not scale > 0:
        return None
    Cs = C[idx] if scale is None else scaled_translations(C[idx], scale)
    return _core.dqtomat(x), _core.dqtomat(mean_pose(station_estimates_of_y(G[idx], Cs, x, setup))), scale


def _planar_hypotheses(
    G: Array, C: Array, setup: str, triples: NDArray[np.intp]
) -> tuple[Array, Array, NDArray[np.bool_]]:
    """X and Y ``(H, 4, 4)`` of minimal sets by the planar closed form, one set at a time, and which are usable."""
    X = np.tile(np.eye(4), (len(triples), 1, 1))
    Y = X.copy()
    usable = np.zeros(len(triples), dtype=bool)
    for k, idx in enumerate(triples):
        hyp = _hypothesis(G, C, setup, idx, planar=True)
        if hyp is not None and np.isfinite(hyp[0]).all() and np.isfinite(hyp[1]).all():
            X[k], Y[k] = hyp[0], hyp[1]
            usable[k] = True
    return X, Y, usable


def _minimal_hypotheses(
    G: Array, C: Array, setup: str, triples: NDArray[np.intp]
) -> tuple[Array, Array, NDArray[np.bool_]]:
    """X and Y ``(H, 4, 4)`` of many minimal sets at once by Daniilidis' closed form, and which are usable ``(H,)``.

    For each triple (i, j, k) of poses, the three motions between them go through the
    steps of :func:`dualquat.handeye.closed_form.daniilidis.solve_daniilidis`, vectorized over the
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
    # Unusable sets may give NaN: they are scored as the identity and never win.
    usable &= np.isfinite(x).all(axis=1)
    x[~usable] = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])
    X = _core.dqtomat(x)
    Y = _core.dqtomat(mean_pose(station_estimates_of_y(G[triples], C[triples], x, setup)))
    return X, Y, usable


def _minimal_scaled_hypotheses(
    G: Array, C: Array, setup: str, triples: NDArray[np.intp]
) -> tuple[Array, Array, Array, NDArray[np.bool_]]:
    """X, Y ``(H, 4, 4)``, the camera scale ``(H,)`` and usability ``(H,)`` of minimal sets, camera up to scale.

    The three motions of each triple through the batched scaled closed form
    (:func:`~dualquat.handeye.closed_form.andreff_scaled.scaled_solutions`); Y the mean
    of the three stations' estimates with the camera translations scaled by s.
    Unusable sets are scored as the identity with s = 1 and never win.
    """
    h = len(triples)
    pairs = triples[:, [[0, 1], [0, 2], [1, 2]]].reshape(-1, 2)
    A, B = motions(G, C, pairs, setup)
    x, scale, usable = scaled_solutions(A.reshape(h, 3, 8), B.reshape(h, 3, 8))
    x[~usable] = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])
    scale = np.where(usable, scale, 1.0)
    Cs = scaled_translations(C[triples], scale[:, None])
    Y = _core.dqtomat(mean_pose(station_estimates_of_y(G[triples], Cs, x, setup)))
    return _core.dqtomat(x), Y, scale, usable


def _lmeds_costs(
    X: Array, Y: Array, Gs: Array, Cs: Array, setup: str, own: NDArray[np.bool_], scale: Array | None = None
) -> tuple[Array, Array, Array]:
    """Costs ``(H,)`` of hypotheses by the median and by the lower quartile, and their residuals ``(H, S, 6)``.

    `own` ``(H, S)`` marks each hypothesis's own poses among the scored ones: they fit it
    exactly and are left out of the quartile (with few poses they would be all of it).
    `scale` ``(H,)``: each hypothesis's camera scale (the residuals of the scaled model).
    """
    s = None if scale is None else scale[:, None]
    r, _, _ = pose_residuals(X[:, None], Y[:, None], Gs, Cs, setup, jacobians=False, scale=s)
    # Least median of squares in rotation and in translation; their product ranks
    # hypotheses whatever the length unit (no weight between radians and metres).  The
    # lower quartile ranks them the same way for the largest consensus, which may be a
    # minority (the median cannot see one).
    rot = np.einsum("hni,hni->hn", r[..., :3], r[..., :3])
    tra = np.einsum("hni,hni->hn", r[..., 3:], r[..., 3:])
    median = np.log(np.maximum(np.median(rot, axis=1), 1e-300)) + np.log(np.maximum(np.median(tra, axis=1), 1e-300))
    q = consensus_quantile(int((~own[0]).sum()))
    rot_q, tra_q = _lower_quantile(rot, own, q), _lower_quantile(tra, own, q)
    return median, np.log(np.maximum(rot_q, 1e-300)) + np.log(np.maximum(tra_q, 1e-300)), r


def _lower_quantile(values: Array, left_out: NDArray[np.bool_], q: float) -> Array:
    """Each row's q-quantile ``(H,)`` of `values` ``(H, S)`` without its `left_out` entries (numpy's "lower").

    ``np.nanquantile(..., method="lower")`` of the entries not left out, by one sort of
    the rows (numpy's nan-aware quantile loops over the rows in Python).
    """
    ordered = np.sort(np.where(left_out, np.inf, values), axis=1)
    m = (~left_out).sum(axis=1)
    idx = np.floor(q * np.maximum(m - 1, 0)).astype(np.intp)
    out = np.take_along_axis(ordered, idx[:, None], axis=1)[:, 0]
    return np.where(m > 0, out, np.nan)


def consensus_quantile(n_others: int) -> float:
    """The order statistic that measures a consensus among `n_others` poses: the k-th smallest, k = max(2, 15 %).

    Low enough that a consensus of a few poses among many that disagree still sets the
    scale (a median would be an outlier's residual), high enough not to be one pose's luck.
    """
    k = max(2, int(np.ceil(0.15 * n_others)))
    return min((k - 0.5) / max(n_others, 1), 0.5)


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
    planar: bool = False,
    scaled: bool = False,
) -> RobustStart:
    """Least-median-of-squares hypothesis over minimal sets of three poses; see the module docstring.

    Parameters
    ----------
    G, C : (N, 8) unit dual quaternions of the poses.
    consistency : (N,) screening scores; poses with low scores are sampled more often.
    seed : seed of the sampling generator (fixed by default: the same data, the same answer).
    progress : called as ``progress("sampling", fraction_done)`` after each batch of samples.
    planar : the motions turn about one axis: the hypotheses come from the planar closed
        form (one set at a time) instead of Daniilidis' (all sets in one batched SVD).
    scaled : the camera's translations are known up to a factor, estimated with X and Y
        (the scaled linear closed form, batched; not with `planar`).
    """
    n = len(G)
    Gm, Cm = _core.dqtomat(G), _core.dqtomat(C)
    length = camera_distance(Cm)
    # Hypotheses are scored on at most MAX_SCORED poses (evenly spaced): medians of
    # a thousand residuals rank them as well as all of them would.
    scored = evenly_spaced(n, MAX_SCORED)
    Gs, Cs = Gm[scored], Cm[scored]
    position = np.full(n, -1, dtype=np.intp)  # index of a pose among the scored ones, -1 if not scored
    position[scored] = np.arange(len(scored))
    rng = np.random.default_rng(seed)
    weights = 1.0 / (1.0 + np.asarray(consistency) ** 2)
    weights /= weights.sum()
    best_cost, best_triple, best_r = np.inf, None, None
    best_quartile, agreeing_fraction = np.inf, 1.0
    needed = np.log(1 - CONFIDENCE) / np.log(1 - 0.5**3)
    samples = 0
    while samples < min(needed, max_samples):
        count = min(int(np.ceil(min(needed, max_samples))) - samples, BATCH)
        triples = _draw_triples(rng, n, count, weights)
        samples += count
        scale: Array | None = None
        if scaled:
            X, Y, scale, usable = _minimal_scaled_hypotheses(G, C, setup, triples)
        else:
            solve = _planar_hypotheses if planar else _minimal_hypotheses
            X, Y, usable = solve(G, C, setup, triples)
        if usable.any():
            own = (position[triples[usable]][:, :, None] == np.arange(len(scored))[None, None, :]).any(axis=1)
            costs, quartile, r = _lmeds_costs(
                X[usable], Y[usable], Gs, Cs, setup, own, None if scale is None else scale[usable]
            )
            q = int(np.argmin(quartile))
            if quartile[q] < best_quartile:
                best_quartile = float(quartile[q])
                others = ~own[q]
                level = consensus_quantile(int(others.sum()))
                agreeing = int(own[q].sum()) + int(inliers_from_residuals(r[q][others], length, level).sum())
                agreeing_fraction = agreeing / len(scored)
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
    hyp = _hypothesis(G, C, setup, best_triple, planar, scaled)
    if hyp is None:  # pragma: no cover - the batched solve found the set usable
        if scaled:
            X, Y, s, _ = _minimal_scaled_hypotheses(G, C, setup, best_triple[None])
            hyp = (X[0], Y[0], float(s[0]))
        else:
            X, Y, _ = _minimal_hypotheses(G, C, setup, best_triple[None])
            hyp = (X[0], Y[0], None)
    X, Y, s_hat = hyp
    r, _, _ = pose_residuals(X, Y, Gm, Cm, setup, jacobians=False, scale=s_hat)
    inliers = inliers_from_residuals(r, length)
    return RobustStart(X, Y, inliers, samples, round(agreeing_fraction * n), s_hat)
