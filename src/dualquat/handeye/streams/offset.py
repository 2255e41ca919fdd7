"""The clock offset between a robot pose stream and a camera pose stream.

Convention
----------
``offset`` is the **camera clock minus the robot clock**, in seconds: an event the
robot stamps ``t_r`` is stamped ``t_r + offset`` by the camera, so the camera sample
stamped ``t_c`` is paired with the robot pose interpolated at ``t_c - offset``.

Method
------
1. **Coarse** (:func:`coarse_time_offset`): both streams are resampled on grids of the
   same step h (half the slower stream's median sampling interval) and their angular
   speed magnitudes ``|ω| = angle(R(t)⁻¹ R(t + W)) / W`` over a window W of
   :data:`SPEED_WINDOW_INTERVALS` (10) median intervals of the slower stream (a
   one-sample difference of a 30 Hz camera stream is mostly noise: on the ETH robot
   arm it correlates at 0.18 and finds a wrong peak, over 0.3 s at 0.97) are
   cross-correlated (Pearson's r at every lag, over the overlapping valid samples
   only; cells that meet a gap are left out; each speed series clipped at its 99.5th
   percentile against single wild poses).  The angular speed of two rigidly attached
   bodies is the same whatever X is, and it is the same for a pose and for its
   inverse, so no calibration is needed yet.  Every lag whose overlap is at least
   `min_overlap` of the shorter stream is tried (the offset may exceed the streams'
   durations, as between phones whose clocks differ by minutes); the peak is refined
   by a parabola through its neighbours.
2. **Refined** (:func:`estimate_time_offset`): for a candidate offset d, the robot
   stream is interpolated at the camera times minus d and
   :func:`~dualquat.handeye.calibrate` solves X and Y (``method="daniilidis"`` by
   default: a closed form, fast); the objective is the calibration residual

   .. math:: F(d) = \\sum_i \\theta_i(d)^2 / \\sigma_r^2 + \\tau_i(d)^2 / \\sigma_t^2,

   with θ_i, τ_i the rotation angle (radians) and translation length of pose i's
   chain discrepancy and σ_r², σ_t² per-axis noise variances estimated from the
   residuals (so F is a chi-square with about 6N degrees of freedom, and
   ``exp(-F/2)`` the profile likelihood of d with X and Y solved out).  The camera
   samples used are fixed for the whole search (those whose robot time stays inside
   the robot stream for every offset in the bracket; evenly subsampled to at most
   `max_poses`), so F is a smooth function of d.  Pass 1: F is scanned at 13 points
   across ``coarse ± bracket`` (the bracket moves if the smallest value sits at an
   edge) and minimised by bounded Brent (:func:`scipy.optimize.minimize_scalar`)
   around the best point, with scales from medians (robust to the coarse error and
   to outliers).  Pass 2: poses with ``θ²/σ_r² + τ²/σ_t² >`` the 99.9 % point of a
   chi-square with 6 degrees of freedom are left out, the scales are re-estimated from
   the rest, and F is minimised again near the pass-1 value.
3. **Joint refinement and uncertainty**: from the pass-2 value and the closed form's
   X and Y there, Gauss-Newton minimises the same F over (d, X, Y) together (13
   unknowns, X and Y perturbed on the right, numerical Jacobians; the d column is a
   secant over ± 2 robot sampling intervals, because the slope of one interpolation
   segment carries the robot's pose noise divided by its interval, which at 500 Hz is
   as large as the true velocity and is no information about d).  ``sigma`` is the
   sandwich (heteroscedasticity- and autocorrelation-consistent) standard deviation of
   d: ``H⁻¹ M H⁻¹`` with H the Gauss-Newton information ``Σ Jᵢᵀ Jᵢ`` and M the
   Newey-West (Bartlett) covariance of the per-sample scores ``Jᵢᵀ wᵢ`` in time order
   (lag ``floor(4 (N / 100)^(2/9))``, 5 at 400 samples), so that misweighted residuals
   and errors correlated over a few neighbouring samples do not make it optimistic.
   If Gauss-Newton fails to lower F or leaves the neighbourhood, the pass-2 value is
   kept and ``sigma = sqrt(2 / F'')`` from a central difference of F (step grown or
   shrunk until F rises by 1 to 30); `method` says which.  In simulation (robot
   500 Hz, camera 20 Hz, jitter 0.2 / 1 ms, see ``benchmarks/streams.py``) the
   observed spread of the offset is about 1.1-1.3 times the reported sigma, depending
   on the trajectory: sigma is a slightly optimistic 1-sigma, not a bound.  Errors
   correlated over longer times (tracker drift, a biased camera model) are not in it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize_scalar

from ... import _core
from ... import quaternion as quat
from ..._rigid import invert_rigid
from ...errors import DualQuatError
from ...io import PoseSeries
from ..paired import calibrate_paired, check_method
from ..pipeline.outliers import CHI2_3_MEDIAN, CHI2_6_999
from ..setups import check_setup, scaled_translations
from .interpolate import GAP_FACTOR, PreparedStream, _check_interpolation, series_or_prepared
from .pairing import check_streams

__all__ = [
    "BRACKET_INTERVALS",
    "MAX_OFFSET_POSES",
    "MIN_OVERLAP",
    "OFFSET_PAIRS",
    "SPEED_WINDOW_INTERVALS",
    "TimeOffset",
    "angular_speed",
    "coarse_time_offset",
    "estimate_time_offset",
]

Array = NDArray[np.float64]

#: Camera samples the refinement's objective uses at most (evenly subsampled beyond).
MAX_OFFSET_POSES = 400
#: ``max_pairs`` of the closed-form calibration inside the objective.
OFFSET_PAIRS = 600
#: The coarse search tries lags whose overlap is at least this fraction of the shorter stream.
MIN_OVERLAP = 0.5
#: Baseline of the angular speeds of the coarse search, in median sampling intervals of
#: the slower stream (at 20-30 Hz: 0.3-0.5 s; a one-sample difference of a noisy camera
#: stream is mostly noise).
SPEED_WINDOW_INTERVALS = 10.0
#: Half-width of the refinement's bracket around the coarse value, in median sampling
#: intervals of the slower stream.
BRACKET_INTERVALS = 3.0

_SCAN_POINTS = 13
_MAX_SHIFTS = 4


@dataclass(frozen=True)
class TimeOffset:
    """The clock offset between the two streams of a hand-eye calibration.

    Attributes
    ----------
    offset : float
        Camera clock minus robot clock, seconds: the camera sample stamped ``t_c`` is
        paired with the robot pose at robot time ``t_c - offset``.
    sigma : float
        1-sigma uncertainty of `offset`, seconds (``sqrt(2 / F'')`` of the residual
        objective, see :mod:`dualquat.handeye.streams.offset`; for the coarse estimate
        alone, the grid step; 0.0 for an offset given by the caller, which is then
        taken as exact).
    coarse : float
        The cross-correlation estimate, seconds (the given value when given).
    method : str
        ``"given"``, ``"cross-correlation"`` (coarse only) or
        ``"cross-correlation + residual (<calibration method>)"``.
    correlation : float
        Peak normalized cross-correlation of the two angular speeds (1 is a perfect
        match; below about 0.5 the coarse value deserves suspicion); NaN when given.
    n_poses : int
        Camera samples in the refinement's objective (inliers of pass 2); 0 if none.
    warning : str
        Empty, or why the value deserves suspicion (a minimum at the edge of the
        search, a flat objective).
    """

    offset: float
    sigma: float
    coarse: float
    method: str
    correlation: float = math.nan
    n_poses: int = 0
    warning: str = ""

    @classmethod
    def given(cls, offset: float) -> TimeOffset:
        """An offset the caller knows: ``sigma = 0``, ``method = "given"``."""
        return cls(float(offset), 0.0, float(offset), "given")

    def __str__(self) -> str:
        text = f"time offset {self.offset * 1e3:.3f} ms ± {self.sigma * 1e3:.3f} ms (camera clock minus robot clock"
        if self.method != "given":
            text += f"; coarse {self.coarse * 1e3:.3f} ms, correlation {self.correlation:.3f}"
        text += f"; {self.method})"
        return text + (f"; {self.warning}" if self.warning else "")

    def as_dict(self) -> dict[str, Any]:
        """Plain values for a result file: ``time_offset``, ``time_offset_sigma``, ... (seconds)."""
        return {
            "time_offset": self.offset,
            "time_offset_sigma": self.sigma,
            "time_offset_coarse": self.coarse,
            "time_offset_method": self.method,
            "time_offset_correlation": None if math.isnan(self.correlation) else self.correlation,
            "time_offset_poses": self.n_poses,
            "time_offset_warning": self.warning,
        }


def angular_speed(
    stream: PoseSeries | PreparedStream, step: float, window: float | None = None
) -> tuple[float, Array, NDArray[np.bool_]]:
    """Angular speed magnitude of a stream on a regular grid of step `step` seconds.

    Parameters
    ----------
    stream : PoseSeries or PreparedStream
        A stream with times (sorted and de-duplicated first).
    step : float
        Grid step, seconds.
    window : float, optional
        Baseline of the finite difference, seconds, rounded to a whole number m >= 1
        of steps (default one step).  Over m steps the rotation noise of the poses is
        divided by m times the interval, at the price of averaging the speed over
        the window.

    Returns
    -------
    start : float
        Time the speeds are referred to: ``speed[k]`` is
        ``angle(R(g_k)⁻¹ R(g_k+m)) / (m step)`` with ``g_k = start + k step`` (SLERP
        of the stream), radians per second.
    speed : ndarray, shape (K,)
        0 where not valid.
    valid : ndarray of bool, shape (K,)
        False where ``[g_k, g_k+m]`` meets a gap or leaves the stream.
    """
    s = series_or_prepared(stream)
    m = 1 if window is None else max(1, round(float(window) / step))
    n = math.floor((s.end - s.start) / step) + 1
    if n < m + 3:
        raise DualQuatError(f"The stream spans {s.end - s.start:.6g} s: too short for a grid step of {step:.6g} s.")
    grid: Array = s.start + step * np.arange(n, dtype=np.float64)
    ok = s.covers(grid)
    q = np.zeros((n, 4))
    q[:, 0] = 1.0
    q[ok] = s.quaternions_at(grid[ok])
    rel = _core.qmul(_core.qconj(q[:-m]), q[m:])
    angle = 2.0 * np.arctan2(np.linalg.norm(rel[:, 1:], axis=1), np.abs(rel[:, 0]))
    valid = np.asarray(ok[:-m] & ok[m:] & s.covers(grid[:-m], grid[m:]))
    speed = np.where(valid, angle / (m * step), 0.0)
    return float(grid[0]), speed, valid


def _xcorr(a: Array, b: Array, nfft: int) -> Array:
    """``c[L] = Σ_k a[k] b[k + L]`` for L = -(len(a) - 1) .. len(b) - 1."""
    c = np.fft.irfft(np.conj(np.fft.rfft(a, nfft)) * np.fft.rfft(b, nfft), nfft)
    return np.concatenate([c[nfft - (len(a) - 1) :], c[: len(b)]])


def _winsorize(x: Array, valid: NDArray[np.bool_]) -> Array:
    """Clip a speed series at its 99.5th percentile (single wild poses make huge speeds)."""
    if valid.sum() < 10:
        return x
    hi = float(np.percentile(x[valid], 99.5))
    return np.where(valid, np.minimum(x, hi), 0.0)


def coarse_time_offset(
    robot: PoseSeries | PreparedStream,
    camera: PoseSeries | PreparedStream,
    *,
    bounds: tuple[float, float] | None = None,
    min_overlap: float = MIN_OVERLAP,
    step: float | None = None,
    window: float | None = None,
    gap_factor: float = GAP_FACTOR,
) -> tuple[float, float, float]:
    """Coarse clock offset (camera minus robot) by cross-correlating angular speeds.

    Parameters
    ----------
    robot, camera : PoseSeries or PreparedStream
        The two streams, with times (any frames: only angular speeds are compared).
    bounds : (float, float), optional
        Only offsets in ``[lo, hi]`` seconds are considered (default: every lag with
        enough overlap).
    min_overlap : float
        A lag is tried only if the two resampled streams overlap on at least this
        fraction of the shorter one's valid samples.
    step : float, optional
        Grid step, seconds (default half the slower stream's median interval).
    window : float, optional
        Baseline of the angular speeds, seconds (default
        :data:`SPEED_WINDOW_INTERVALS` = 10 median intervals of the slower stream).
    gap_factor : float
        See :data:`~dualquat.handeye.streams.interpolate.GAP_FACTOR`.

    Returns
    -------
    offset : float
        Seconds, camera clock minus robot clock (parabolic refinement of the peak).
    correlation : float
        The peak's normalized cross-correlation.
    step : float
        The grid step used, seconds.

    Raises
    ------
    DualQuatError
        If no lag has enough overlap (within `bounds`), or neither stream moves.
    """
    r, c = check_streams(robot, camera, gap_factor)
    if not 0.0 < min_overlap <= 1.0:
        raise DualQuatError(f"Expected `min_overlap` to be in (0, 1], got {min_overlap!r}.")
    h = 0.5 * max(r.median_interval, c.median_interval) if step is None else float(step)
    if not (np.isfinite(h) and h > 0):
        raise DualQuatError(f"Expected `step` to be a positive number of seconds, got {step!r}.")
    slow = max(r.median_interval, c.median_interval)
    if window is None:
        window = SPEED_WINDOW_INTERVALS * slow
    ta, a, ma = angular_speed(r, h, window)
    tb, b, mb = angular_speed(c, h, window)
    a = _winsorize(a, ma)
    b = _winsorize(b, mb)
    wa, wb = ma.astype(np.float64), mb.astype(np.float64)
    if not (wa.any() and wb.any()):
        raise DualQuatError("A stream has no interval without a gap: no angular speed to correlate.")
    # Centre each series (better-conditioned sums), then Pearson's r at every lag.
    a = np.where(ma, a - a[ma].mean(), 0.0)
    b = np.where(mb, b - b[mb].mean(), 0.0)
    nfft = 1 << math.ceil(math.log2(len(a) + len(b) - 1))
    n = np.rint(_xcorr(wa, wb, nfft))
    sa, sb = _xcorr(a, wb, nfft), _xcorr(wa, b, nfft)
    saa, sbb = _xcorr(a * a, wb, nfft), _xcorr(wa, b * b, nfft)
    sab = _xcorr(a, b, nfft)
    lags = np.arange(-(len(a) - 1), len(b))
    offsets = (tb - ta) + lags * h
    need = max(3.0, min_overlap * min(wa.sum(), wb.sum()))
    with np.errstate(divide="ignore", invalid="ignore"):
        nn = np.maximum(n, 1.0)
        var_a = saa - sa * sa / nn
        var_b = sbb - sb * sb / nn
        rho = (sab - sa * sb / nn) / np.sqrt(var_a * var_b)
    ok = (n >= need) & (var_a > 1e-12 * nn) & (var_b > 1e-12 * nn) & np.isfinite(rho)
    if bounds is not None:
        lo, hi = float(bounds[0]), float(bounds[1])
        if not lo <= hi:
            raise DualQuatError(f"Expected `bounds` to be (lo, hi) with lo <= hi, got {bounds!r}.")
        ok &= (offsets >= lo - h) & (offsets <= hi + h)
    if not ok.any():
        raise DualQuatError(
            f"No clock offset{'' if bounds is None else f' in {bounds}'} lets the robot stream "
            f"[{r.start:.6f}, {r.end:.6f}] s and the camera stream [{c.start:.6f}, {c.end:.6f}] s overlap on "
            f"{min_overlap:.0%} of the shorter one while both move."
        )
    rho = np.where(ok, rho, -np.inf)
    k = int(np.argmax(rho))
    best = float(offsets[k])
    if 0 < k < len(rho) - 1 and ok[k - 1] and ok[k + 1]:
        den = rho[k - 1] - 2 * rho[k] + rho[k + 1]
        if den < 0:
            best += float(np.clip(0.5 * (rho[k - 1] - rho[k + 1]) / den, -0.5, 0.5)) * h
    if bounds is not None:
        best = min(max(best, float(bounds[0])), float(bounds[1]))
    return best, float(rho[k]), h


class _Objective:
    """``F(d)`` of the module docstring on a fixed set of camera samples."""

    def __init__(
        self,
        robot: PreparedStream,
        times: Array,
        poses: Array,
        setup: str,
        method: str,
        interpolation: str,
        max_pairs: int,
        calibrate_kwargs: dict[str, Any],
    ) -> None:
        self.robot = robot
        self.times = times
        self.poses = poses
        self.setup = setup
        self.method = method
        self.interpolation = interpolation
        self.max_pairs = max_pairs
        self.kwargs = calibrate_kwargs
        self.evaluations = 0
        length = float(np.sqrt(np.mean(np.sum(poses[:, :3, 3] ** 2, axis=1)))) or 1.0
        self.floor = (1e-24, (1e-12 * length) ** 2)

    def residuals(self, d: float, idx: NDArray[np.intp]) -> tuple[Array, Array]:
        """Rotation angles (radians) and translation lengths of every pose's chain discrepancy."""
        self.evaluations += 1
        G = self.robot_poses(d, idx)
        res = calibrate_paired(
            G,
            self.poses[idx],
            self.setup,
            self.method,
            max_pairs=self.max_pairs,
            check_conventions=False,
            **self.kwargs,
        )
        return np.radians(res.residual_rotation_deg), np.asarray(res.residual_translation)

    def robot_poses(self, d: float, idx: NDArray[np.intp]) -> Array:
        """The robot stream at the camera times minus d (never extrapolated)."""
        t = self.times[idx] - d
        if not self.robot.covers(t).all():  # pragma: no cover - the selection is padded against this
            raise DualQuatError(f"Internal error: the offset {d:.6f} s left the robot stream; please report it.")
        return self.robot.poses_at(t, self.interpolation)

    def scales(self, theta: Array, tau: Array, robust: bool) -> tuple[float, float]:
        """Per-axis variances of the rotation and translation residuals."""
        if robust:
            vr = float(np.median(theta**2)) / CHI2_3_MEDIAN
            vt = float(np.median(tau**2)) / CHI2_3_MEDIAN
        else:
            vr, vt = float(np.mean(theta**2)) / 3.0, float(np.mean(tau**2)) / 3.0
        return max(vr, self.floor[0]), max(vt, self.floor[1])

    def value(self, d: float, idx: NDArray[np.intp], var: tuple[float, float]) -> float:
        theta, tau = self.residuals(d, idx)
        return float(np.sum(theta**2) / var[0] + np.sum(tau**2) / var[1])


def _minimize(f: Any, lo: float, hi: float, xatol: float) -> tuple[float, float]:
    res = minimize_scalar(f, bounds=(lo, hi), method="bounded", options={"xatol": xatol})
    return float(res.x), float(res.fun)


def estimate_time_offset(
    robot: PoseSeries | PreparedStream,
    camera: PoseSeries | PreparedStream,
    setup: str,
    *,
    method: str = "daniilidis",
    interpolation: str = "slerp",
    refine: bool = True,
    bounds: tuple[float, float] | None = None,
    bracket: float | None = None,
    min_overlap: float = MIN_OVERLAP,
    max_poses: int = MAX_OFFSET_POSES,
    max_pairs: int = OFFSET_PAIRS,
    gap_factor: float = GAP_FACTOR,
    **calibrate_kwargs: Any,
) -> TimeOffset:
    """Estimate the clock offset between a robot stream and a camera stream (camera minus robot).

    Parameters
    ----------
    robot : PoseSeries or PreparedStream
        ``T_base_gripper`` poses with times (robot clock), any order, duplicates allowed.
    camera : PoseSeries or PreparedStream
        ``T_camera_target`` poses with times (camera clock), same length unit.
    setup : {"eye-in-hand", "eye-to-hand"}
        As for :func:`~dualquat.handeye.calibrate`.
    method : str
        The calibration method inside the refinement's objective: ``"daniilidis"``
        (the default, a closed form: fast) or any other of
        :data:`~dualquat.handeye.METHODS` (``"auto"`` is robust but some 20 times slower).
    interpolation : {"slerp", "sclerp"}
        How the robot stream is interpolated at the camera times.
    refine : bool
        Refine the coarse value by minimising the calibration residual (default);
        False returns the cross-correlation estimate alone.
    bounds : (float, float), optional
        Offsets considered, seconds (both the coarse search and the refinement).
    bracket : float, optional
        Half-width of the refinement's first bracket around the coarse value, seconds
        (default :data:`BRACKET_INTERVALS` = 3 median sampling intervals of the
        slower stream).
    min_overlap : float
        See :func:`coarse_time_offset`.
    max_poses : int
        Camera samples the objective uses at most (:data:`MAX_OFFSET_POSES`), evenly
        spread over the stream.
    max_pairs : int
        ``max_pairs`` of the calibration inside the objective (:data:`OFFSET_PAIRS`).
    gap_factor : float
        See :data:`~dualquat.handeye.streams.interpolate.GAP_FACTOR`.
    **calibrate_kwargs
        Passed on to :func:`~dualquat.handeye.calibrate` inside the objective; with
        ``camera_scale="estimate"`` (a camera trajectory up to scale) every calibration
        of the objective estimates the scale, and the joint refinement has ``log s`` as
        a 14th unknown (a given ``camera_scale`` is applied and kept fixed).

    Returns
    -------
    TimeOffset
        ``offset`` and ``sigma`` (seconds), the ``coarse`` value, the ``method``.

    Raises
    ------
    DualQuatError
        For an unknown setup, method or interpolation, streams without times or in
        different units, or too few camera samples overlapping the robot stream.
    DegenerateMotionError
        If the motions in the overlap cannot determine X.

    Notes
    -----
    See :mod:`dualquat.handeye.streams.offset` for the method and the uncertainty.
    """
    check_setup(setup)
    check_method(method)
    _check_interpolation(interpolation)
    if isinstance(max_poses, bool) or not isinstance(max_poses, int | np.integer) or max_poses < 3:
        raise DualQuatError(f"Expected `max_poses` to be an integer of at least 3, got {max_poses!r}.")
    r, c = check_streams(robot, camera, gap_factor)
    coarse, rho, step = coarse_time_offset(r, c, bounds=bounds, min_overlap=min_overlap, gap_factor=gap_factor)
    if not refine:
        return TimeOffset(coarse, step, coarse, "cross-correlation", rho, 0)
    w = BRACKET_INTERVALS * max(r.median_interval, c.median_interval) if bracket is None else float(bracket)
    if not (np.isfinite(w) and w > 0):
        raise DualQuatError(f"Expected `bracket` to be a positive number of seconds, got {bracket!r}.")
    lo_bound, hi_bound = (-math.inf, math.inf) if bounds is None else (float(bounds[0]), float(bounds[1]))
    cam_t = c.times
    cam_T = np.asarray(c.series.poses)

    def select(lo: float, hi: float) -> NDArray[np.intp]:
        # Padded by w: the refinement and the uncertainty look a little past the bracket.
        inside = np.flatnonzero(r.covers(cam_t - (hi + w), cam_t - (lo - w)))
        if len(inside) > max_poses:
            inside = inside[np.unique(np.round(np.linspace(0, len(inside) - 1, max_poses)).astype(np.intp))]
        if len(inside) < 3:
            raise DualQuatError(
                f"Only {len(inside)} camera samples have robot poses for every offset in "
                f"[{lo - w:.6f}, {hi + w:.6f}] s: too few to refine the clock offset."
            )
        return inside

    # Pass 1: robust scales at the coarse value, a scan across the bracket (moved while
    # its smallest value sits at an edge), bounded Brent around the best scan point.
    center = coarse
    warning = ""
    for shift in range(_MAX_SHIFTS + 1):
        lo, hi = max(center - w, lo_bound), min(center + w, hi_bound)
        sel = select(lo, hi)
        obj = _Objective(r, cam_t[sel], cam_T[sel], setup, method, interpolation, max_pairs, calibrate_kwargs)
        every = np.arange(len(sel))
        var = obj.scales(*obj.residuals(center, every), robust=True)
        grid = np.linspace(lo, hi, _SCAN_POINTS)
        values = np.array([obj.value(d, every, var) for d in grid])
        k = int(np.argmin(values))
        at_low, at_high = k == 0 and lo > lo_bound, k == len(grid) - 1 and hi < hi_bound
        if not (at_low or at_high):
            break
        if shift == _MAX_SHIFTS:
            warning = f"the residual kept falling towards {grid[k]:.6f} s after {_MAX_SHIFTS} moves of the bracket"
            break
        center = float(grid[k])
    spacing = float(grid[1] - grid[0])
    xatol = min(1e-5, spacing / 1e3)
    d1, _ = _minimize(
        lambda d: obj.value(d, every, var), float(grid[max(k - 1, 0)]), float(grid[min(k + 1, len(grid) - 1)]), xatol
    )

    # Pass 2: leave out the poses inconsistent at d1, scales from the rest, minimise again.
    theta, tau = obj.residuals(d1, every)
    var = obj.scales(theta, tau, robust=True)
    m2 = theta**2 / var[0] + tau**2 / var[1]
    inl = np.flatnonzero(m2 < CHI2_6_999)
    if len(inl) < 3:
        inl = every
    var = obj.scales(*obj.residuals(d1, inl), robust=False)
    d2, _ = _minimize(lambda d: obj.value(d, inl, var), max(d1 - spacing, lo_bound), min(d1 + spacing, hi_bound), xatol)

    # Joint refinement of (d, X, Y) on F, and the sandwich covariance of d.
    var = obj.scales(*obj.residuals(d2, inl), robust=False)
    joint = _joint_refinement(obj, d2, inl, var, spacing)
    if joint is None:
        sigma = _curvature_sigma(obj, d2, inl, var, spacing, w)
        method_text = f"cross-correlation + residual ({method}), curvature"
        d_hat = d2
    else:
        d_hat, sigma = joint
        unknowns = "d, X, Y, s" if calibrate_kwargs.get("camera_scale") == "estimate" else "d, X, Y"
        method_text = f"cross-correlation + residual ({method}) + joint ({unknowns}), sandwich"
    if not math.isfinite(sigma):
        warning = (warning + "; " if warning else "") + "the residual is flat in the offset (motion too slow?)"
    return TimeOffset(d_hat, sigma, coarse, method_text, rho, len(inl), warning)


def _curvature_sigma(
    obj: _Objective, d: float, idx: NDArray[np.intp], var: tuple[float, float], spacing: float, w: float
) -> float:
    """``sqrt(2 / F'')`` at d, F'' by a central difference whose step makes F rise by 1 to 30 (step <= w / 2)."""
    f0 = obj.value(d, idx, var)
    h = max(spacing / 50.0, 1e-6)
    for _ in range(12):
        rise = 0.5 * (obj.value(d + h, idx, var) + obj.value(d - h, idx, var)) - f0
        if rise < 1.0 and h < w / 6:
            h *= 3.0
        elif rise > 30.0:
            h /= 3.0
        else:
            return h / math.sqrt(rise) if rise > 0 else math.inf
    return math.inf


def _se3_right(T: Array, v: Array) -> Array:
    """``T [Exp(v[:3]), v[3:]; 0 1]`` for one 4 x 4 transform."""
    D = np.eye(4)
    D[:3, :3] = _core.qtomat(quat.from_rotvec(v[:3]))
    D[:3, 3] = v[3:]
    return T @ D


def _newey_west_lag(n: int) -> int:
    """The usual automatic Bartlett bandwidth ``floor(4 (n / 100)^(2/9))``."""
    return math.floor(4.0 * (n / 100.0) ** (2.0 / 9.0))


def _joint_refinement(
    obj: _Objective, d0: float, idx: NDArray[np.intp], var: tuple[float, float], spacing: float
) -> tuple[float, float] | None:
    """Gauss-Newton on F over (d, X, Y) from d0 and the closed form there; the sandwich sigma of d.

    With a camera scale to estimate (``camera_scale="estimate"`` among the calibration's
    options) its log is a 14th unknown, started at the closed form's; a given scale
    stays fixed.  Returns None when the step does not lower F or leaves the
    neighbourhood of d0.
    """
    C = obj.poses[idx]
    G0 = obj.robot_poses(d0, idx)
    res = calibrate_paired(G0, C, obj.setup, obj.method, max_pairs=obj.max_pairs, check_conventions=False, **obj.kwargs)
    if res.Y is None:  # pragma: no cover - calibrate always returns Y
        return None
    X, Y = np.array(res.X), np.array(res.Y)
    scale = 1.0 if res.camera_scale is None else float(res.camera_scale)
    free_scale = obj.kwargs.get("camera_scale") == "estimate"
    weights = np.repeat(1.0 / np.sqrt(np.array(var)), 3)
    length = math.sqrt(var[1] * 3.0) or 1.0

    def whitened(d: float, Xm: Array, Ym: Array, s: float = scale) -> Array:
        G = obj.robot_poses(d, idx)
        Cs = scaled_translations(C, s)
        if obj.setup == "eye-in-hand":
            E = invert_rigid(Ym) @ G @ Xm @ Cs
        else:
            E = invert_rigid(Ym) @ invert_rigid(G) @ Xm @ Cs
        r = np.concatenate([quat.as_rotvec(_core.mattoq(np.ascontiguousarray(E[:, :3, :3]))), E[:, :3, 3]], axis=1)
        return r * weights

    def jacobian(d: float, Xm: Array, Ym: Array, sm: float) -> Array:
        # The d column as a secant over +-2 robot sampling intervals: the slope of one
        # interpolation segment carries the robot's noise divided by its interval (at
        # 500 Hz as large as the true velocity), which is not information about d.
        hd = min(max(2.0 * obj.robot.median_interval, 1e-6), spacing)
        steps = [1e-6] * 3 + [1e-6 * length] * 3
        cols = [(whitened(d + hd, Xm, Ym, sm) - whitened(d - hd, Xm, Ym, sm)) / (2 * hd)]
        for which in (0, 1):
            for j in range(6):
                e = np.zeros(6)
                e[j] = steps[j]
                if which == 0:
                    plus, minus = whitened(d, _se3_right(Xm, e), Ym, sm), whitened(d, _se3_right(Xm, -e), Ym, sm)
                else:
                    plus, minus = whitened(d, Xm, _se3_right(Ym, e), sm), whitened(d, Xm, _se3_right(Ym, -e), sm)
                cols.append((plus - minus) / (2 * steps[j]))
        if free_scale:  # the column of log s
            cols.append((whitened(d, Xm, Ym, sm * math.exp(1e-6)) - whitened(d, Xm, Ym, sm * math.exp(-1e-6))) / 2e-6)
        return np.stack(cols, axis=2)  # (N, 6, 13), or 14 with the scale

    d, sc = d0, scale
    w = whitened(d, X, Y, sc)
    f = float(np.sum(w * w))
    f_start = f
    for _ in range(10):
        J = jacobian(d, X, Y, sc)
        H = np.einsum("nia,nib->ab", J, J)
        g = np.einsum("nia,ni->a", J, w)
        try:
            step = -np.linalg.solve(H, g)
        except np.linalg.LinAlgError:
            return None
        for _half in range(6):
            d_new, X_new, Y_new = d + step[0], _se3_right(X, step[1:7]), _se3_right(Y, step[7:13])
            s_new = sc * math.exp(step[13]) if free_scale else sc
            if not abs(d_new - d0) <= spacing:  # left the neighbourhood (or NaN): keep the 1-D answer
                return None
            w_new = whitened(d_new, X_new, Y_new, s_new)
            f_new = float(np.sum(w_new * w_new))
            if f_new <= f:
                break
            step = 0.5 * step
        else:
            break
        done = abs(f - f_new) <= 1e-10 * max(f, 1.0)
        d, X, Y, sc, w, f = d_new, X_new, Y_new, s_new, w_new, f_new
        if done:
            break
    if f > f_start or abs(d - d0) > spacing or not np.isfinite(d):
        return None
    J = jacobian(d, X, Y, sc)
    H = np.einsum("nia,nib->ab", J, J)
    scores = np.einsum("nia,ni->na", J, w)  # per-sample scores, time order
    meat = scores.T @ scores
    lag = _newey_west_lag(len(scores))
    for k in range(1, lag + 1):
        c = scores[k:].T @ scores[:-k]
        meat += (1.0 - k / (lag + 1.0)) * (c + c.T)
    try:
        Hinv = np.linalg.inv(H)
    except np.linalg.LinAlgError:
        return None
    cov = Hinv @ meat @ Hinv
    return float(d), float(math.sqrt(max(cov[0, 0], 0.0)))
