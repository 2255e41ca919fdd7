"""Hand-eye calibration from timestamped, unsynchronised robot and camera pose streams.

Robots publish poses at 100-1000 Hz, cameras at 10-30 Hz, each on its own clock.
This module pairs every camera sample with the robot pose interpolated at the same
instant, after finding the clock offset between the two:

- :func:`interpolate_series`: a stream's poses at given times (SLERP + linear
  translation, or ScLERP), never extrapolated, nothing inside gaps
  (:mod:`dualquat.handeye.stream_interpolate`);
- :func:`estimate_time_offset`: the clock offset, coarse by cross-correlating angular
  speeds, refined by minimising the calibration residual, with its uncertainty
  (:mod:`dualquat.handeye.stream_offset`);
- :func:`pair_streams`: the ``(T_base_gripper, T_camera_target)`` pairs for a given
  offset;
- :func:`calibrate_streams`: all of it, then :func:`~dualquat.handeye.calibrate`;
- :func:`find_stations`, :func:`calibrate_stations`: for stop-and-go recordings, the
  stretches where the robot rested and the camera held still, averaged, and calibrated
  as stations (:mod:`dualquat.handeye.stream_stations`).

Convention
----------
``time_offset`` is the **camera clock minus the robot clock**, seconds: the camera
sample stamped ``t_c`` is paired with the robot pose interpolated at robot time
``t_c - time_offset``.  A camera whose clock runs 30 ms ahead of the robot's has
``time_offset = +0.030``.

Streams are :class:`~dualquat.io.PoseSeries` with times: the robot's
``T_base_gripper`` and the camera's ``T_camera_target`` (read a file that stores the
camera's pose in the target frame with ``invert=True``), both in the same length
unit.  Each is sorted and de-duplicated first (:func:`dualquat.io.sort_and_deduplicate`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import DualQuatError
from ..io import PoseSeries
from .pairs import SETUPS
from .result import HandEyeResult, Sigma
from .solve import calibrate
from .stream_interpolate import (
    GAP_FACTOR,
    INTERPOLATIONS,
    PreparedStream,
    _check_interpolation,
    detect_gaps,
    interpolate_series,
    prepare_stream,
)
from .stream_offset import (
    MAX_OFFSET_POSES,
    TimeOffset,
    _check_streams,
    angular_speed,
    coarse_time_offset,
    estimate_time_offset,
)
from .stream_simulate import SimulatedStreams, simulate_stop_and_go, simulate_streams
from .stream_stations import Stations, calibrate_stations, find_stations

__all__ = [
    "GAP_FACTOR",
    "INTERPOLATIONS",
    "MAX_OFFSET_POSES",
    "MAX_STREAM_POSES",
    "PreparedStream",
    "SimulatedStreams",
    "Stations",
    "StreamPairs",
    "TimeOffset",
    "angular_speed",
    "calibrate_stations",
    "calibrate_streams",
    "coarse_time_offset",
    "detect_gaps",
    "estimate_time_offset",
    "find_stations",
    "interpolate_series",
    "pair_streams",
    "parse_time_offset",
    "prepare_stream",
    "serial_covariance",
    "simulate_stop_and_go",
    "simulate_streams",
]

Array = NDArray[np.float64]

#: Camera samples :func:`calibrate_streams` passes to ``calibrate`` at most: beyond
#: that they are subsampled evenly in time order (the default pipeline takes about a
#: second or two at this size; ``max_poses=`` changes it).
MAX_STREAM_POSES = 1000


@dataclass(frozen=True, eq=False)
class StreamPairs:
    """Camera samples and the robot poses interpolated at the same instants.

    Attributes
    ----------
    T_base_gripper : ndarray, shape (N, 4, 4)
        Robot poses interpolated at ``robot_times``.
    T_camera_target : ndarray, shape (N, 4, 4)
        The camera samples (unchanged).
    camera_times : ndarray, shape (N,)
        The camera samples' stamps, camera clock.
    robot_times : ndarray, shape (N,)
        ``camera_times - time_offset``: where the robot stream was interpolated.
    camera_index : ndarray of int, shape (N,)
        Indices of the samples in the sorted, de-duplicated camera stream.
    time_offset : float
        The offset used, seconds (camera clock minus robot clock).
    n_camera : int
        Samples in the sorted, de-duplicated camera stream.
    n_uncovered : int
        Of those, how many have no robot pose (robot time outside the robot stream
        or inside one of its gaps) and were left out.
    """

    T_base_gripper: Array
    T_camera_target: Array
    camera_times: Array
    robot_times: Array
    camera_index: NDArray[np.intp]
    time_offset: float
    n_camera: int
    n_uncovered: int

    def __post_init__(self) -> None:
        for name in ("T_base_gripper", "T_camera_target", "camera_times", "robot_times", "camera_index"):
            getattr(self, name).flags.writeable = False

    def __len__(self) -> int:
        return len(self.camera_times)


def parse_time_offset(value: Any) -> float | str:
    """``"auto"`` or a finite number of seconds, from a Python value or a command-line string.

    Raises
    ------
    DualQuatError
        For anything else (with the accepted forms in the message).
    """
    if isinstance(value, str):
        text = value.strip()
        if text.lower() == "auto":
            return "auto"
        try:
            number = float(text)
        except ValueError:
            number = math.nan
    elif isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        number = math.nan
    else:
        number = float(value)
    if not math.isfinite(number):
        raise DualQuatError(f"Expected `time_offset` to be 'auto' or a finite number of seconds, got {value!r}.")
    return number


def _check_max_poses(max_poses: int) -> None:
    if isinstance(max_poses, bool) or not isinstance(max_poses, int | np.integer) or max_poses < 3:
        raise DualQuatError(f"Expected `max_poses` to be an integer of at least 3, got {max_poses!r}.")


def pair_streams(
    robot: PoseSeries | PreparedStream,
    camera: PoseSeries | PreparedStream,
    time_offset: float = 0.0,
    *,
    interpolation: str = "slerp",
    max_poses: int | None = MAX_STREAM_POSES,
    gap_factor: float = GAP_FACTOR,
) -> StreamPairs:
    """Pair every camera sample with the robot pose at robot time ``t_c - time_offset``.

    Parameters
    ----------
    robot : PoseSeries or PreparedStream
        ``T_base_gripper`` with times (robot clock).
    camera : PoseSeries or PreparedStream
        ``T_camera_target`` with times (camera clock), same length unit.
    time_offset : float
        Camera clock minus robot clock, seconds.
    interpolation : {"slerp", "sclerp"}
        See :func:`interpolate_series`.
    max_poses : int or None
        At most this many pairs, evenly subsampled in time order (None: all).
    gap_factor : float
        See :data:`~dualquat.handeye.stream_interpolate.GAP_FACTOR`.

    Returns
    -------
    StreamPairs

    Raises
    ------
    DualQuatError
        If the streams lack times, are in different units, or fewer than 3 camera
        samples have a robot pose.
    """
    _check_interpolation(interpolation)
    if max_poses is not None:
        _check_max_poses(max_poses)
    offset = parse_time_offset(time_offset)
    if isinstance(offset, str):
        raise DualQuatError("pair_streams needs a number of seconds for `time_offset`; estimate it first.")
    r, c = _check_streams(robot, camera, gap_factor)
    robot_t = c.times - offset
    ok = np.flatnonzero(r.covers(robot_t))
    if len(ok) < 3:
        raise DualQuatError(
            f"Only {len(ok)} of {len(c.times)} camera samples fall inside the robot stream "
            f"[{r.start:.6f}, {r.end:.6f}] s (robot clock) at the time offset {offset:.6f} s: too few to calibrate."
        )
    if max_poses is not None and len(ok) > max_poses:
        ok = ok[np.unique(np.round(np.linspace(0, len(ok) - 1, max_poses)).astype(np.intp))]
    G = r.poses_at(robot_t[ok], interpolation)
    return StreamPairs(
        T_base_gripper=G,
        T_camera_target=np.array(c.series.poses[ok]),
        camera_times=np.array(c.times[ok]),
        robot_times=np.array(robot_t[ok]),
        camera_index=ok.astype(np.intp),
        time_offset=offset,
        n_camera=len(c.times),
        n_uncovered=int(len(c.times) - r.covers(robot_t).sum()),
    )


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
        See :data:`~dualquat.handeye.stream_interpolate.GAP_FACTOR`.
    offset_options : dict, optional
        Keyword arguments of :func:`estimate_time_offset` (``method``, ``bounds``,
        ``bracket``, ``max_poses``, ...).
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
    if setup not in SETUPS:
        raise DualQuatError(f"Expected `setup` to be 'eye-in-hand' or 'eye-to-hand', got {setup!r}.")
    _check_interpolation(interpolation)
    offset = parse_time_offset(time_offset)
    r, c = _check_streams(robot, camera, gap_factor)
    if isinstance(offset, str):
        options = {"interpolation": interpolation, **(offset_options or {})}
        estimate = estimate_time_offset(r, c, setup, gap_factor=gap_factor, **options)
    else:
        if offset_options:
            raise DualQuatError("`offset_options` apply only with time_offset='auto'.")
        estimate = TimeOffset.given(offset)
    pairs = pair_streams(r, c, estimate.offset, interpolation=interpolation, max_poses=max_poses, gap_factor=gap_factor)
    result = calibrate(pairs.T_base_gripper, pairs.T_camera_target, setup, method, **calibrate_kwargs)
    fill: dict[str, Any] = {"time_offset": estimate.offset, "time_offset_sigma": estimate.sigma}
    if result.covariance is not None and result.noise is not None:
        cov = serial_covariance(result, np.asarray(pairs.T_base_gripper), np.asarray(pairs.T_camera_target))
        fill.update(
            covariance=cov, X_sigma=Sigma.from_covariance(cov[:6, :6]), Y_sigma=Sigma.from_covariance(cov[6:, 6:])
        )
    return dataclasses.replace(result, **fill), estimate


def serial_covariance(result: HandEyeResult, G: Any, C: Any) -> Any:
    """The covariance of (α, a, β, b) allowing for residuals correlated in time.

    Samples of a stream are not independent: at tens of hertz the pose errors of
    neighbouring samples are correlated (a tracker's smoothing, a slow drift), and the
    Fisher information, which assumes independence, is then too optimistic.  This is the
    Newey-West (Bartlett) sandwich ``H⁻¹ S H⁻¹`` with ``H = Σ Jᵢᵀ Jᵢ`` and
    ``S = Σ_l (1 - l / (L + 1)) Σ_i (gᵢ gᵢ₊ₗᵀ + gᵢ₊ₗ gᵢᵀ) + Σ gᵢ gᵢᵀ`` over the inlier
    samples in time order, ``gᵢ = Jᵢᵀ wᵢ`` (whitened).  The bandwidth L is twice the
    last lag before the whitened residuals' mean autocorrelation falls below
    ``2 / sqrt(n)`` (capped at n / 10); with independent residuals it is 0 or 1 and the result is the
    Fisher covariance.  The larger of the two (by trace) is returned, so correlation can
    only widen the error bars.
    """
    from .refine import _whiten, pose_residuals

    assert result.Y is not None and result.noise is not None and result.covariance is not None
    keep = np.flatnonzero(result.inliers)
    r, J, Jg = pose_residuals(result.X, result.Y, G[keep], C[keep], str(result.setup))
    assert J is not None and Jg is not None
    w, Jw = _whiten(r, J, Jg, result.noise.variances())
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
