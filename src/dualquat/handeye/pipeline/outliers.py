"""Which poses are outliers: a first split from robust scales, the decision by leave-one-out tests.

Two tools, for two moments of the pipeline:

- Before any fit (the robust start), :func:`inliers_from_residuals` splits the poses by
  their residuals under a minimal-set hypothesis, with noise scales from the residuals'
  medians (so outliers do not inflate them) and the chi-square quantile with 6 degrees of
  freedom at 1 - 1e-6 (:data:`CHI2_6_REJECT`).  It is only a start: with few poses it can
  reject good ones.
- After the maximum-likelihood fit, :func:`leave_one_out` judges every pose against its
  leave-one-out prediction: the fit without the pose predicts its residual, with the
  prediction's own covariance (the noise of the pose plus the uncertainty of X and Y
  without it).  For a pose in the fit this is the deleted residual of regression
  diagnostics: with whitened residuals ``w_i``, whitened Jacobians ``Ĵ_i`` and the Fisher
  information ``H`` of the fit, ``t_i = w_iᵀ (I - Ĵ_i H⁻¹ Ĵ_iᵀ)⁻¹ w_i``; for a pose
  outside it, ``t_i = w_iᵀ (I + Ĵ_i H⁻¹ Ĵ_iᵀ)⁻¹ w_i``.  The noise level is estimated
  without the pose too (``s²`` from the other poses' Mahalanobis sum and its degrees of
  freedom, never below the model's own level), so ``F_i = t_i / (6 s²)`` is F-distributed
  with 6 and ``6 n - 18`` (or ``6 n - 12``) degrees of freedom for a good pose (one fewer
  with a camera scale among the unknowns, as many fewer as are held with a planar fit).  A pose is
  an outlier when ``F_i`` exceeds the F quantile at ``1 - α / N`` (:func:`f_thresholds`):
  Bonferroni over the N poses, so the probability that a set of good poses loses any of
  them is at most α (:data:`FAMILY_ALPHA`) whatever N, while a gross error, or a
  moderate one of 8 sigma at 20 poses, lies far above it.

No constant depends on the length unit.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.stats import chi2 as chi2_distribution
from scipy.stats import f as f_distribution

from ..model import (
    ROUNDING_FLOOR,
    NoiseLevels,
    camera_distance,
    plausible_variances,
    pose_residuals,
    variance_floor,
    whiten,
)

__all__ = [
    "CHI2_3_MEDIAN",
    "CHI2_6_999",
    "CHI2_6_REJECT",
    "FAMILY_ALPHA",
    "LeaveOneOut",
    "f_thresholds",
    "inliers_from_residuals",
    "leave_one_out",
    "outlier_scores",
    "robust_scales",
]

Array = NDArray[np.float64]
#: ``whiten(r, J, Jg) -> (L⁻¹ r, L⁻¹ J)`` under a noise model other than the default levels.
Whitener = Callable[[Array, Array | None, Array], tuple[Array, Array | None]]

#: A pose is rejected when its squared normalized residual exceeds the chi-square
#: quantile with 6 degrees of freedom at 1 - 1e-6.  Gross errors lie orders of magnitude
#: above it; a looser quantile (99.9 %) rejected ~4 % of good poses at 10 poses
#: (residuals of so few poses are far from independent chi-square) and cost ~15 % of
#: accuracy in simulation, with no gross error missed either way.
CHI2_6_REJECT = 38.2583
#: The chi-square 99.9 % quantile with 6 degrees of freedom (for screening statistics).
CHI2_6_999 = 22.4577
#: Medians of chi-square with 3 degrees of freedom (a 3-vector of unit Gaussians).
CHI2_3_MEDIAN = 2.36597


def robust_scales(r: Array, length: float, quantile: float = 0.5) -> tuple[float, float]:
    """Per-component noise variances (rotation, translation) from a quantile of the residual norms.

    The median (the default) resists up to half of the poses being outliers; a lower
    quantile resists more, at the price of more scatter, and measures how many poses
    agree at all.  Never below the rounding floor of
    :mod:`dualquat.handeye.model` (`length` is the RMS camera-to-target distance), so
    that exact data have no "outliers".
    """
    rot = np.einsum("ni,ni->n", r[:, :3], r[:, :3])
    tra = np.einsum("ni,ni->n", r[:, 3:], r[:, 3:])
    if quantile == 0.5:
        s_r, s_t = float(np.median(rot)) / CHI2_3_MEDIAN, float(np.median(tra)) / CHI2_3_MEDIAN
    else:  # an order statistic itself (no interpolation towards the next, which may be an outlier's)
        reference = float(chi2_distribution.ppf(quantile, 3))
        s_r = float(np.quantile(rot, quantile, method="lower")) / reference
        s_t = float(np.quantile(tra, quantile, method="lower")) / reference
    return max(s_r, ROUNDING_FLOOR**2), max(s_t, (ROUNDING_FLOOR * length) ** 2)


def inliers_from_residuals(r: Array, length: float, quantile: float = 0.5) -> NDArray[np.bool_]:
    """Inliers from ``(N, 6)`` residuals with noise scales estimated robustly from the same residuals."""
    s_r, s_t = robust_scales(r, length, quantile)
    d2 = np.einsum("ni,ni->n", r[:, :3], r[:, :3]) / s_r + np.einsum("ni,ni->n", r[:, 3:], r[:, 3:]) / s_t
    return np.asarray(d2 < CHI2_6_REJECT)


#: The family-wise false-alarm level of the outlier decision: a set of good poses loses
#: any pose with probability at most this, whatever the number of poses.
FAMILY_ALPHA = 2e-3


class LeaveOneOut(NamedTuple):
    """The leave-one-out statistics of every pose (see the module docstring).

    Attributes
    ----------
    F : ndarray, shape (N,)
        ``t_i / (6 s²)``: F-distributed for a good pose.
    dof : ndarray of int, shape (N,)
        Its denominator degrees of freedom.
    t : ndarray, shape (N,)
        ``t_i``, the squared norm of the whitened prediction error.
    """

    F: Array
    dof: NDArray[np.intp]
    t: Array


def leave_one_out(
    X: Array,
    Y: Array,
    G: Array,
    C: Array,
    setup: str,
    var: Array,
    inliers: NDArray[np.bool_],
    basis: Array | None = None,
    white: Whitener | None = None,
    scale: float | None = None,
) -> LeaveOneOut:
    """Leave-one-out statistics of all N poses ``(N, 4, 4)`` for a fit (X, Y) on the `inliers`.

    `var` are the noise variances ``(σ_rc², σ_t², σ_rg²)`` of the model
    (:meth:`NoiseLevels.variances`), or `white` the whitening of another model (given
    per-pose covariances); `basis` ``(12, p)`` spans the perturbations the fit was free
    to take (all 12 by default; fewer when some are held, see
    :func:`dualquat.handeye.model.refine`; 13 rows with a camera scale); `scale` the
    fit's camera scale when it is an unknown (:func:`~dualquat.handeye.model.pose_residuals`).
    """
    r, J, Jg = pose_residuals(X, Y, G, C, setup, scale=scale)
    assert J is not None and Jg is not None
    w, Jw = whiten(r, J, Jg, var) if white is None else white(r, J, Jg)
    assert Jw is not None
    if basis is not None:
        Jw = Jw @ basis
    unknowns = Jw.shape[-1]
    inl = np.asarray(inliers, dtype=bool)
    n_fit = int(inl.sum())
    Jf = Jw[inl].reshape(-1, unknowns)
    H = Jf.T @ Jf
    P = Jw @ np.linalg.solve(H, np.swapaxes(Jw, -1, -2))  # (N, 6, 6) leverages Ĵ_i H⁻¹ Ĵ_iᵀ
    eye = np.eye(6)
    M = np.where(inl[:, None, None], eye - P, eye + P)
    t = np.einsum("ni,ni->n", w, np.linalg.solve(M, w[..., None])[..., 0])
    m2 = np.einsum("ni,ni->n", w, w)
    total = float(m2[inl].sum())
    # The noise level without pose i: the Mahalanobis sum of the other fitted poses over
    # its degrees of freedom (the unknowns fitted, and 6 more for a deleted pose); never
    # below the model's own level, so that residuals smaller than the model's noise (a
    # rounding floor, a generous given noise) are no evidence against any pose.
    dof = np.where(inl, 6 * n_fit - unknowns - 6, 6 * n_fit - unknowns).astype(np.intp)
    rest = np.where(inl, total - t, total)
    s2 = np.maximum(rest / np.maximum(dof, 1), 1.0)
    return LeaveOneOut(t / (6.0 * s2), dof, t)


def outlier_scores(
    X: Array,
    Y: Array,
    G: Array,
    C: Array,
    setup: str,
    noise: NoiseLevels,
    inliers: NDArray[np.bool_],
    noise_given: bool = False,
    alpha: float = FAMILY_ALPHA,
    basis: Array | None = None,
    white: Whitener | None = None,
    scale: float | None = None,
) -> Array:
    """``F_i / threshold_i`` of every pose ``(N,)``: above 1 is an outlier at the family-wise level `alpha`.

    The noise levels of few poses are uncertain, above all the split of the rotation
    noise between robot and camera (a robot-rotation variance estimated at zero leaves
    out the translation noise it causes through the lever arm, and good poses with long
    lever arms then look like outliers).  So a pose counts as an outlier only under every
    noise model the data support: unless the noise was given, the score is the smallest
    over the estimate and the two ends of the plausible split
    (:func:`~dualquat.handeye.model.plausible_variances`), each with the fit's X and Y.
    `scale` is the fit's camera scale when it is an unknown (then `noise` is in the
    camera file's unit).
    """
    n = len(G)
    stats = leave_one_out(X, Y, G, C, setup, noise.variances(), inliers, basis, white, scale)
    score = stats.F / f_thresholds(stats.dof, n, alpha)
    if noise_given or not (score > 1).any():
        return score
    sel = np.flatnonzero(inliers)
    r, J, Jg = pose_residuals(X, Y, G[sel], C[sel], setup, scale=scale)
    assert J is not None and Jg is not None
    if basis is not None:
        J = J @ basis
    for var in plausible_variances(r, J, Jg, noise.variances(), variance_floor(camera_distance(C[sel]))):
        other = leave_one_out(X, Y, G, C, setup, var, inliers, basis, scale=scale)
        score = np.minimum(score, other.F / f_thresholds(other.dof, n, alpha))
    return score


def f_thresholds(dof: NDArray[np.intp], n: int, alpha: float = FAMILY_ALPHA) -> Array:
    """The F(6, dof) quantiles at ``1 - alpha / n`` (Bonferroni over the n poses); inf where dof < 1."""
    q = f_distribution.isf(alpha / max(n, 1), 6, np.maximum(dof, 1))
    return np.where(dof >= 1, q, np.inf)
