"""Hand-eye calibration from timestamped, unsynchronised robot and camera pose streams.

:func:`calibrate_streams`: the clock offset (given, or estimated by :mod:`.offset`), the
pairs (:mod:`.pairing`), :func:`~dualquat.handeye.paired.calibrate_paired` on them, and
a covariance that allows for residuals correlated in time (:func:`serial_covariance`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..._repair import Repairs
from ...errors import DualQuatError
from ...io import PoseSeries
from ..model import pose_residuals, whiten
from ..paired import calibrate_paired, check_camera_scale
from ..result import HandEyeResult, InputRepairs, Sigma
from ..setups import check_setup, scaled_translations
from .interpolate import GAP_FACTOR, PreparedStream, _check_interpolation
from .offset import TimeOffset, estimate_time_offset
from .pairing import MAX_STREAM_POSES, check_streams, pair_streams, parse_time_offset

__all__ = ["calibrate_streams", "serial_covariance"]

Array = NDArray[np.float64]


def calibrate_streams(
    robot: PoseSeries | PreparedStream,
    camera: PoseSeries | PreparedStream,
    setup: str,
    *,
    time_offset: float | str = "auto",
    method: str = "auto",
    interpolation: str = "slerp",
    max_poses: int | None = MAX_STREAM_POSES,
    gap_factor: float = GAP_FACTOR,
    offset_options: dict[str, Any] | None = None,
    camera_scale: float | str | None = None,
    **calibrate_kwargs: Any,
) -> tuple[HandEyeResult, TimeOffset]:
    """Hand-eye calibration from a robot stream and a camera stream on different clocks.

    Parameters
    ----------
    robot : PoseSeries or PreparedStream
        ``T_base_gripper`` with times (robot clock), any order, duplicates allowed.
    camera : PoseSeries or PreparedStream
        ``T_camera_target`` with times (camera clock), same length unit.
    setup : {"eye-in-hand", "eye-to-hand"}
        As for :func:`~dualquat.handeye.calibrate`.
    time_offset : "auto" or float
        Camera clock minus robot clock, seconds; ``"auto"`` (the default) estimates it
        (:func:`estimate_time_offset`), a number is used as given (also a string
        such as ``"0.035"``, as the command line passes it).
    method : str
        The calibration method of the final calibration (default ``"auto"``).
    interpolation : {"slerp", "sclerp"}
        How the robot stream is interpolated at the camera times.
    max_poses : int or None
        Camera samples passed to ``calibrate`` at most (:data:`MAX_STREAM_POSES` =
        1000), evenly subsampled in time order; None: all.
    gap_factor : float
        See :data:`~dualquat.handeye.streams.interpolate.GAP_FACTOR`.
    offset_options : dict, optional
        Keyword arguments of :func:`estimate_time_offset` (``method``, ``bounds``,
        ``bracket``, ``max_poses``, ...).
    camera_scale : "estimate", float or None
        The camera stream's translations known up to a factor s (``t_camera_metric =
        s * t_camera_file``), as for :func:`~dualquat.handeye.calibrate`: the clock
        offset's search and the final calibration both estimate s (``"estimate"``) or
        apply a given one; the result carries ``camera_scale`` and its sigma.
    **calibrate_kwargs
        Passed on to :func:`~dualquat.handeye.calibrate` (``pairs``, ``loss``, ``seed``, ...).

    Returns
    -------
    result : HandEyeResult
        The calibration on the paired samples (residuals per pair, in time order;
        :func:`pair_streams` with the same arguments gives the pairs' times).  If
        HandEyeResult has ``time_offset`` and ``time_offset_sigma`` fields, they are
        set to the offset used.
    time_offset : TimeOffset
        The offset used, with its uncertainty (``sigma = 0`` when given).

    Raises
    ------
    DualQuatError
        For an unknown setup or option, streams without times or in different units,
        or too few camera samples with a robot pose.
    DegenerateMotionError
        If the motions cannot determine X.
    """
    check_setup(setup)
    _check_interpolation(interpolation)
    offset = parse_time_offset(time_offset)
    r, c = check_streams(robot, camera, gap_factor)
    check_camera_scale(camera_scale)
    if isinstance(offset, str):
        options = {"interpolation": interpolation, **(offset_options or {})}
        if camera_scale is not None:
            options.setdefault("camera_scale", camera_scale)
        estimate = estimate_time_offset(r, c, setup, gap_factor=gap_factor, **options)
    else:
        if offset_options:
            raise DualQuatError("`offset_options` apply only with time_offset='auto'.")
        estimate = TimeOffset.given(offset)
    pairs = pair_streams(r, c, estimate.offset, interpolation=interpolation, max_poses=max_poses, gap_factor=gap_factor)
    result = calibrate_paired(
        pairs.T_base_gripper, pairs.T_camera_target, setup, method, camera_scale=camera_scale, **calibrate_kwargs
    )
    fill: dict[str, Any] = {"time_offset": estimate.offset, "time_offset_sigma": estimate.sigma}
    if result.repairs is not None:  # what the readers repaired in the streams, then what calibrate did
        fill["repairs"] = InputRepairs(
            _then(r.series.repairs, result.repairs.robot), _then(c.series.repairs, result.repairs.camera)
        )
    if result.covariance is not None and result.noise is not None:
        cov = serial_covariance(result, np.asarray(pairs.T_base_gripper), np.asarray(pairs.T_camera_target))
        fill.update(
            covariance=cov, X_sigma=Sigma.from_covariance(cov[:6, :6]), Y_sigma=Sigma.from_covariance(cov[6:, 6:])
        )
    return dataclasses.replace(result, **fill), estimate


def _then(earlier: Repairs | None, later: Repairs) -> Repairs:
    return later if earlier is None else earlier.then(later)


def serial_covariance(result: HandEyeResult, G: Any, C: Any) -> Any:
    """The covariance of (α, a, β, b) allowing for residuals correlated in time.

    Samples of a stream are not independent: at tens of hertz the pose errors of
    neighbouring samples are correlated (a tracker's smoothing, a slow drift), and the
    Fisher information, which assumes independence, is then too optimistic.  This is the
    Newey-West (Bartlett) sandwich ``H⁻¹ S H⁻¹`` with ``H = Σ Jᵢᵀ Jᵢ`` and
    ``S = Σ_l (1 - l / (L + 1)) Σ_i (gᵢ gᵢ₊ₗᵀ + gᵢ₊ₗ gᵢᵀ) + Σ gᵢ gᵢᵀ`` over the inlier
    samples in time order, ``gᵢ = Jᵢᵀ wᵢ`` (whitened; with an estimated camera scale the
    Jacobian has the column of ``log s`` and the residuals are in the camera file's unit,
    with a given scale the camera poses are scaled first).  The bandwidth L is twice the
    last lag before the whitened residuals' mean autocorrelation falls below
    ``2 / sqrt(n)`` (capped at n / 10); with independent residuals it is 0 or 1 and the result is the
    Fisher covariance.  The larger of the two (by trace) is returned, so correlation can
    only widen the error bars.
    """
    assert result.Y is not None and result.noise is not None and result.covariance is not None
    keep = np.flatnonzero(result.inliers)
    G, C = np.asarray(G)[keep], np.asarray(C)[keep]
    estimated = result.covariance.shape[0] == 13  # log s is the 13th unknown
    if result.camera_scale is not None and not estimated:
        C = scaled_translations(C, result.camera_scale)
    scale = result.camera_scale if estimated else None
    r, J, Jg = pose_residuals(result.X, result.Y, G, C, str(result.setup), scale=scale)
    assert J is not None and Jg is not None
    w, Jw = whiten(r, J, Jg, result.noise.variances())
    assert Jw is not None
    n = len(w)
    g = np.einsum("nia,ni->na", Jw, w)
    H = np.einsum("nia,nib->ab", Jw, Jw)
    wc = w - w.mean(axis=0)
    var = np.einsum("ni,ni->i", wc, wc) / n
    cap = max(1, n // 10)
    L = cap
    for lag in range(1, cap + 1):
        rho = np.einsum("ni,ni->i", wc[:-lag], wc[lag:]) / (n * np.maximum(var, 1e-300))
        if np.mean(rho) < 2 / np.sqrt(n):
            L = min(cap, 2 * (lag - 1))  # twice the correlation length: Bartlett weights taper
            break
    S = g.T @ g
    for lag in range(1, L + 1):
        Gam = g[:-lag].T @ g[lag:]
        S += (1 - lag / (L + 1)) * (Gam + Gam.T)
    Hinv = np.linalg.inv(H)
    cov = Hinv @ S @ Hinv
    cov = 0.5 * (cov + cov.T)
    fisher = result.covariance
    return cov if np.trace(cov) >= np.trace(fisher) else fisher
