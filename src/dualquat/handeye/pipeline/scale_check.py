"""Whether metric camera poses look scaled: a metric fit against a fit with a camera scale.

A camera trajectory from monocular SLAM or structure from motion (or a target of
unknown size, or a camera file in another length unit) has translations ``t_file``
with ``t_metric = s t_file`` for one unknown s.  Calibrated as metric, such poses
still give an answer, with a small sigma and a wrong translation.  The check
(:func:`check_camera_scale`) refits the same poses with s as an unknown (the scaled
linear closed form, then the maximum-likelihood refinement with its noise estimated,
:mod:`dualquat.handeye.model`) and compares the two fits' likelihoods of the same
measurements: ``Σ log det Σ_i + r_iᵀ Σ_i⁻¹ r_i`` of each (:func:`~dualquat.handeye.model.pose_nll`,
the camera's translations in the file's unit in both), so that ``log LR = (nll_metric -
nll_scaled) / 2``.  The metric model is the scaled one at s = 1, so without a scale
error ``2 log LR`` is about chi-square with one degree of freedom; the poses look
scaled when it is overwhelming, above :data:`LOOKS_SCALED_LOG_LR` (a chi-square tail far
below 1e-12).

A factor near a power of ten is a unit mismatch rather than a SLAM scale
(:func:`unit_mismatch`): 1000 for a robot file in millimetres and a camera file in
metres, 0.001 the other way round.  :func:`scale_warning` words it all.

The refit costs as much as the calibration itself, so the ``auto`` pipeline first asks
the score test (:func:`score_log_likelihood_ratio`, one Gauss-Newton step of the
scaled model from the metric fit, no refit): it approximates ``log LR`` (from below where
the misfit is large), and the refit runs only where it exceeds :data:`SCREEN_LOG_LR`, an
eighth of the threshold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ... import _core
from ...errors import DegenerateMotionError
from ..closed_form.andreff_scaled import solve_andreff_scaled
from ..model import NoiseLevels, pose_nll, pose_residuals, refine, whiten
from ..pairs import select_pairs
from ..setups import mean_pose, motions, scaled_translations, station_estimates_of_y

__all__ = [
    "LOOKS_SCALED_LOG_LR",
    "SCREEN_LOG_LR",
    "UNIT_RATIO_TOL",
    "ScaleCheck",
    "check_camera_scale",
    "scale_warning",
    "score_log_likelihood_ratio",
    "unit_mismatch",
]

Array = NDArray[np.float64]

#: The poses look scaled when the log likelihood ratio of the scaled fit over the metric
#: one exceeds this: ``2 log LR = 50``, where a chi-square with one degree of freedom
#: (what a metric camera gives) has a tail probability of 2e-12.
LOOKS_SCALED_LOG_LR = 25.0
#: Below this score-test ``log LR`` (an eighth of :data:`LOOKS_SCALED_LOG_LR`) the scaled
#: refit is not run.  With the noise estimated under the metric model the score test
#: approximates the likelihood ratio, and saturates below it where the misfit is large
#: (the noise level absorbs part of it): in simulations with 10 and 20 poses and s from
#: 0.8 to 2 it was 0.14 to 0.95 of ``log LR``, and 8.7 or more wherever ``log LR`` exceeded
#: 19.  Metric poses give about half a chi-square with one degree of freedom, above
#: this in about 1 % of calibrations (which then run the refit).
SCREEN_LOG_LR = LOOKS_SCALED_LOG_LR / 8
#: A factor within this relative distance of a power of ten (10 to 1000 either way) is
#: named as a unit mismatch.
UNIT_RATIO_TOL = 0.02

_UNIT_PAIRS = {
    1: ("millimetres", "centimetres"),
    2: ("centimetres", "metres"),
    3: ("millimetres", "metres"),
}


@dataclass(frozen=True)
class ScaleCheck:
    """A metric fit against the fit of the same poses with a camera scale.

    Attributes
    ----------
    factor : float
        The camera scale s of the scaled fit: ``t_camera_metric = s * t_camera_file``.
    sigma : float
        Its 1-sigma (from the scaled fit's covariance).
    log_likelihood_ratio : float
        ``log(L_scaled / L_metric)`` at each fit's estimated noise: 0 up to the one
        extra unknown's share (``2 log LR`` about chi-square(1)) for metric poses,
        large for scaled ones.
    n_poses : int
        The poses compared (the metric fit's inliers).
    """

    factor: float
    sigma: float
    log_likelihood_ratio: float
    n_poses: int

    @property
    def looks_scaled(self) -> bool:
        """Whether the scaled fit is overwhelmingly better (:data:`LOOKS_SCALED_LOG_LR`)."""
        return self.log_likelihood_ratio > LOOKS_SCALED_LOG_LR


def check_camera_scale(
    G: Array, C: Array, setup: str, X: Array, Y: Array, noise: NoiseLevels | None, *, noise_given: bool = False
) -> ScaleCheck | None:
    """Compare a metric fit (X, Y, noise) of poses G, C ``(N, 4, 4)`` with a fit that has a camera scale.

    Parameters
    ----------
    G, C : ndarray, shape (N, 4, 4)
        ``T_base_gripper`` and ``T_camera_target`` of the metric fit (its inliers).
    setup : {"eye-in-hand", "eye-to-hand"}
    X, Y : ndarray, shape (4, 4)
        The metric maximum-likelihood fit.
    noise : NoiseLevels or None
        Its noise levels (of the default model, :class:`~dualquat.handeye.model.NoiseLevels`);
        None: the metric side is refitted here from X and Y with its levels estimated.
    noise_given : bool
        The levels were given, not estimated: the scaled fit then uses them too, with
        the translation level divided by its starting scale (the file's unit).

    Returns
    -------
    ScaleCheck or None
        None when the poses cannot determine a scale (camera motions that only rotate
        about one point) or the scaled closed form finds no positive one.
    """
    if noise is None:
        metric_fit = refine(G, C, setup, X, Y)
        X, Y, noise, noise_given = metric_fit.X, metric_fit.Y, metric_fit.noise, False
    Gq, Cq = _core.mattodq(G), _core.mattodq(C)
    A, B = motions(Gq, Cq, select_pairs(len(G), "spread"), setup)
    try:
        x, s0 = solve_andreff_scaled(A, B)
    except DegenerateMotionError:
        return None
    if not (math.isfinite(s0) and s0 > 0):
        return None
    y = mean_pose(station_estimates_of_y(Gq, scaled_translations(Cq, s0), x, setup))
    # The metric fit's levels, its translation level in the file's unit: the given noise, or
    # the start of the noise estimation (close to its end for metric poses, where s0 ≈ 1).
    levels = NoiseLevels(noise.camera_rotation, noise.robot_rotation, noise.translation / s0)
    given, start = (levels, None) if noise_given else (None, levels)
    fit = refine(G, C, setup, _core.dqtomat(x), _core.dqtomat(y), noise=given, noise_start=start, scale=s0)
    assert fit.scale is not None
    r, _, Jg = pose_residuals(X, Y, G, C, setup)
    rs, _, Jgs = pose_residuals(fit.X, fit.Y, G, C, setup, scale=fit.scale)
    assert Jg is not None and Jgs is not None
    metric = float(np.sum(pose_nll(r, Jg, noise.variances())))
    scaled = float(np.sum(pose_nll(rs, Jgs, fit.noise.variances())))
    sigma = fit.scale * math.sqrt(max(float(fit.covariance[12, 12]), 0.0))
    return ScaleCheck(fit.scale, sigma, 0.5 * (metric - scaled), len(G))


def score_log_likelihood_ratio(G: Array, C: Array, setup: str, X: Array, Y: Array, noise: NoiseLevels) -> float:
    """The score test of s = 1 at the metric fit (X, Y, noise) of poses G, C ``(N, 4, 4)``, as a ``log LR``.

    Half of ``gᵀ H⁻¹ g`` with ``g`` and ``H`` the gradient and Gauss-Newton information of
    the whitened residuals of the scaled model at s = 1, ``(α, a, β, b, log s)``: the
    likelihood ratio's quadratic approximation, with no refit.
    """
    r, J, Jg = pose_residuals(X, Y, G, C, setup, scale=1.0)
    assert J is not None and Jg is not None
    w, Jw = whiten(r, J, Jg, noise.variances())
    assert Jw is not None
    Jf = Jw.reshape(-1, Jw.shape[-1])
    g = Jf.T @ w.reshape(-1)
    try:
        return 0.5 * float(g @ np.linalg.solve(Jf.T @ Jf, g))
    except np.linalg.LinAlgError:
        return math.inf  # the refit decides


def unit_mismatch(factor: float) -> str:
    """Which length units a camera scale near a power of ten (10 to 1000, either way) suggests, or ``""``.

    ``t_camera_metric = factor * t_camera_file`` with the robot file's unit as the metric
    one: 1000 is a robot file in millimetres and a camera file in metres.
    """
    if not (math.isfinite(factor) and factor > 0):
        return ""
    k = round(math.log10(factor))
    if not 1 <= abs(k) <= 3 or abs(factor / 10.0**k - 1.0) > UNIT_RATIO_TOL:
        return ""
    small, large = _UNIT_PAIRS[abs(k)]
    robot, camera = (small, large) if k > 0 else (large, small)
    return f"a factor of {10.0**k:g} is a unit mismatch: the robot poses in {robot} and the camera poses in {camera}?"


def scale_warning(check: ScaleCheck) -> str:
    """The plain-words warning of a check whose poses look scaled (see :attr:`ScaleCheck.looks_scaled`)."""
    hint = unit_mismatch(check.factor)
    units = (
        f" ({hint} Convert one file, e.g. dualquat convert --units / --to-units, or give the factor: "
        f"camera_scale={10.0 ** round(math.log10(check.factor)):g}, command line: --camera-scale "
        f"{10.0 ** round(math.log10(check.factor)):g})"
        if hint
        else ""
    )
    return (
        f"the camera poses look scaled: their translations fit far better multiplied by s = {check.factor:.4g} ± "
        f"{check.sigma:.2g} (t_camera_metric = s t_camera_file; likelihood ratio e^{check.log_likelihood_ratio:.0f} "
        f"over metric camera poses, {check.n_poses} poses){units}. If the camera's trajectory is known only up to "
        "scale (monocular SLAM, visual odometry, structure from motion, a target of unknown size), calibrate with "
        "camera_scale='estimate' (command line: --camera-scale estimate)"
    )
