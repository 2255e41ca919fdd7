"""Which poses are outliers: thresholds and the robust noise scale of residuals.

A pose is an outlier when its squared normalized residual exceeds the chi-square
quantile with 6 degrees of freedom at 1 - 1e-6 (:data:`CHI2_6_REJECT`), with the noise
scale estimated from the residuals' medians (so outliers do not inflate it) or given by
the noise model.  No constant depends on the length unit.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..model import ROUNDING_FLOOR

__all__ = ["CHI2_3_MEDIAN", "CHI2_6_999", "CHI2_6_REJECT", "inliers_from_residuals", "robust_scales"]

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
CHI2_3_MEDIAN = 2.36597


def robust_scales(r: Array, length: float) -> tuple[float, float]:
    """Per-component noise variances (rotation, translation) from the median residual norms.

    Never below the rounding floor of :mod:`dualquat.handeye.model` (`length` is the
    RMS camera-to-target distance), so that exact data have no "outliers".
    """
    rot = np.einsum("ni,ni->n", r[:, :3], r[:, :3])
    tra = np.einsum("ni,ni->n", r[:, 3:], r[:, 3:])
    s_r = float(np.median(rot) / CHI2_3_MEDIAN)
    s_t = float(np.median(tra) / CHI2_3_MEDIAN)
    return max(s_r, ROUNDING_FLOOR**2), max(s_t, (ROUNDING_FLOOR * length) ** 2)


def inliers_from_residuals(r: Array, length: float) -> NDArray[np.bool_]:
    """Inliers from ``(N, 6)`` residuals with noise scales estimated robustly from the same residuals."""
    s_r, s_t = robust_scales(r, length)
    d2 = np.einsum("ni,ni->n", r[:, :3], r[:, :3]) / s_r + np.einsum("ni,ni->n", r[:, 3:], r[:, 3:]) / s_t
    return np.asarray(d2 < CHI2_6_REJECT)
