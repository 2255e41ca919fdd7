"""Stations from pose streams: the stretches where the robot rested and the camera held still.

People who record a calibration with a teach pendant jog the robot to a pose, wait,
and jog on, while the robot and the camera stream all along.  :func:`find_stations`
finds those rests and averages both streams over each; :func:`calibrate_stations`
calibrates from the averages as from paired stations, where a clock offset between
robot and camera hardly matters.

The rule
--------
With W = `speed_window` (default 0.2 s):

1. **Robot at rest.**  On a grid of step W/4 over the robot stream, the robot's speeds
   over a window W centred on each grid time g: the rotation angle between the poses at
   g - W/2 and g + W/2 divided by W, and the distance between their positions divided
   by W (the poses interpolated as :func:`~dualquat.handeye.interpolate_series` does).
   g is at rest when the angular speed is below `max_angular_speed` (default 0.5 deg/s)
   and the linear speed below `max_linear_speed` (default 2 mm/s); a window that meets a
   gap of the robot stream or leaves it is not at rest.
2. **Long enough.**  A rest is a maximal run of grid times at rest, widened by W/2 at
   both ends (the windows of its first and last speeds); it counts if it lasts at least
   `min_duration` (default 1.0 s).
3. **Averaging window.**  The rest shrunk by `margin` (default 0.25 s) at both ends: the
   robot may still settle, and a camera clock off by less than the margin pairs the
   same poses.
4. **Camera still.**  The camera samples whose robot time ``t_c - time_offset`` lies in
   the window: at least `min_camera_samples` (default 3), and the target must not
   have moved in the camera's view: the rotation and the translation between the mean
   of the first half of them and the mean of the second half must be below
   `camera_rotation` (default 2 deg) and `camera_translation` (default 20 mm).  These
   catch a bumped target or camera, not tracker noise, which the means average out.
5. **Station poses.**  The mean of the robot poses in the window and the mean of those
   camera poses (chordal mean rotation, mean translation).

Lengths are given in metres and converted to the streams' unit.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ... import _core
from ...errors import DualQuatError
from ...io import PoseSeries
from ...io.series import unit_factor
from ..paired import calibrate_paired
from ..result import HandEyeResult
from ..setups import mean_pose
from .interpolate import GAP_FACTOR, PreparedStream
from .offset import estimate_time_offset
from .pairing import check_streams, parse_time_offset

__all__ = ["STATION_DEFAULTS", "Stations", "calibrate_stations", "find_stations"]

Array = NDArray[np.float64]

#: The defaults of :func:`find_stations` (lengths in metres, angles in radians, times in seconds).
STATION_DEFAULTS: dict[str, float] = {
    "speed_window": 0.2,
    "max_angular_speed": float(np.radians(0.5)),
    "max_linear_speed": 0.002,
    "min_duration": 1.0,
    "margin": 0.25,
    "min_camera_samples": 3,
    "camera_rotation": float(np.radians(2.0)),
    "camera_translation": 0.020,
}


@dataclass(frozen=True, eq=False)
class Stations:
    """The stations found in a robot stream and a camera stream.

    Attributes
    ----------
    T_base_gripper : ndarray, shape (K, 4, 4)
        Mean robot pose of each station.
    T_camera_target : ndarray, shape (K, 4, 4)
        Mean camera pose of each station.
    windows : ndarray, shape (K, 2)
        The averaging window of each station, robot clock, seconds.
    n_robot, n_camera : ndarray of int, shape (K,)
        Samples averaged.
    rejected : tuple of (float, float, str)
        Rests long enough that were left out: their window and why.
    time_offset : float
        The offset used (camera clock minus robot clock), seconds.
    """

    T_base_gripper: Array
    T_camera_target: Array
    windows: Array
    n_robot: NDArray[np.intp]
    n_camera: NDArray[np.intp]
    rejected: tuple[tuple[float, float, str], ...]
    time_offset: float

    def __len__(self) -> int:
        return len(self.windows)

    def describe(self) -> str:
        """One line: how many stations, and why the other rests were left out."""
        text = f"{len(self)} stations (robot at rest for at least the minimum duration, camera still)"
        if self.rejected:
            reasons: dict[str, int] = {}
            for _, _, why in self.rejected:
                reasons[why] = reasons.get(why, 0) + 1
            text += "; rests left out: " + ", ".join(f"{n} {why}" for why, n in reasons.items())
        return text


def _options(options: dict[str, Any]) -> dict[str, float]:
    unknown = sorted(set(options) - set(STATION_DEFAULTS))
    if unknown:
        raise DualQuatError(f"Unknown station option(s) {', '.join(unknown)}; expected {', '.join(STATION_DEFAULTS)}.")
    out = {**STATION_DEFAULTS, **options}
    for name, value in out.items():
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float | np.floating)
            or not np.isfinite(value)
            or value <= 0
        ):
            raise DualQuatError(f"Expected `{name}` to be a positive number, got {value!r}.")
    if out["min_duration"] <= 2 * out["margin"]:
        raise DualQuatError(
            f"Expected `min_duration` ({out['min_duration']!r}) to exceed twice `margin` ({out['margin']!r})."
        )
    return {k: float(v) for k, v in out.items()}


def _angles(q0: Array, q1: Array) -> Array:
    rel = _core.qmul(_core.qconj(q0), q1)
    return np.asarray(2.0 * np.arctan2(np.linalg.norm(rel[:, 1:], axis=1), np.abs(rel[:, 0])))


def _rests(r: PreparedStream, o: dict[str, float], scale: float) -> list[tuple[float, float]]:
    """Intervals (robot clock) over which the robot rested, each at least min_duration long."""
    w = o["speed_window"]
    step = w / 4
    n = int(np.floor((r.end - r.start - w) / step)) + 1
    if n < 2:
        return []
    g: Array = r.start + w / 2 + step * np.arange(n, dtype=np.float64)
    lo: Array = g - w / 2
    hi: Array = g + w / 2
    ok = r.covers(lo, hi)
    rest = np.zeros(n, dtype=bool)
    if ok.any():
        angular = _angles(r.quaternions_at(lo[ok]), r.quaternions_at(hi[ok]))
        linear = np.linalg.norm(r.poses_at(hi[ok])[:, :3, 3] - r.poses_at(lo[ok])[:, :3, 3], axis=1)
        rest[ok] = (angular / w < o["max_angular_speed"]) & (linear / w < o["max_linear_speed"] * scale)
    edges = np.diff(np.concatenate([[0], rest.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    out = []
    for i0, i1 in zip(starts, ends, strict=True):
        a0, b0 = float(g[i0] - w / 2), float(g[i1] + w / 2)
        if b0 - a0 >= o["min_duration"]:
            out.append((a0, b0))
    return out


def find_stations(
    robot: PoseSeries | PreparedStream,
    camera: PoseSeries | PreparedStream,
    *,
    time_offset: float = 0.0,
    gap_factor: float = GAP_FACTOR,
    **options: float,
) -> Stations:
    """The stations of a stop-and-go recording (see the module docstring for the rule).

    Parameters
    ----------
    robot : PoseSeries or PreparedStream
        ``T_base_gripper`` with times (robot clock).
    camera : PoseSeries or PreparedStream
        ``T_camera_target`` with times (camera clock), same length unit.
    time_offset : float
        Camera clock minus robot clock, seconds.
    gap_factor : float
        See :data:`~dualquat.handeye.streams.interpolate.GAP_FACTOR`.
    **options
        Any of :data:`STATION_DEFAULTS`: ``speed_window``, ``max_angular_speed``
        (rad/s), ``max_linear_speed`` (m/s), ``min_duration``, ``margin``,
        ``min_camera_samples``, ``camera_rotation`` (rad), ``camera_translation`` (m).

    Returns
    -------
    Stations
        Possibly empty.

    Raises
    ------
    DualQuatError
        Streams without times or in different units, or a bad option.
    """
    o = _options(options)
    r, c = check_streams(robot, camera, gap_factor)
    scale = unit_factor("m", r.series.unit)
    offset = float(time_offset)
    robot_t = c.times - offset
    G, C, windows, n_r, n_c = [], [], [], [], []
    rejected: list[tuple[float, float, str]] = []
    for a, b in _rests(r, o, scale):
        lo, hi = a + o["margin"], b - o["margin"]
        ri = np.flatnonzero((r.times >= lo) & (r.times <= hi))
        ci = np.flatnonzero((robot_t >= lo) & (robot_t <= hi))
        if len(ci) < o["min_camera_samples"]:
            rejected.append((lo, hi, f"with fewer than {int(o['min_camera_samples'])} camera samples"))
            continue
        cam = _core.mattodq(np.ascontiguousarray(c.series.poses[ci]))
        half = len(ci) // 2
        first, second = mean_pose(cam[:half]), mean_pose(cam[half:])
        drift = _core.dqmul(_core.dqconj(first), second)
        angle = float(_angles(drift[None, :4], np.array([[1.0, 0.0, 0.0, 0.0]]))[0])
        shift = float(np.linalg.norm(_core.dqtrans(drift)))
        if angle > o["camera_rotation"] or shift > o["camera_translation"] * scale:
            rejected.append((lo, hi, "where the camera's view moved"))
            continue
        G.append(_core.dqtomat(mean_pose(_core.mattodq(np.ascontiguousarray(r.series.poses[ri])))))
        C.append(_core.dqtomat(mean_pose(cam)))
        windows.append((lo, hi))
        n_r.append(len(ri))
        n_c.append(len(ci))
    return Stations(
        T_base_gripper=np.array(G).reshape(-1, 4, 4),
        T_camera_target=np.array(C).reshape(-1, 4, 4),
        windows=np.array(windows, dtype=np.float64).reshape(-1, 2),
        n_robot=np.array(n_r, dtype=np.intp),
        n_camera=np.array(n_c, dtype=np.intp),
        rejected=tuple(rejected),
        time_offset=offset,
    )


def calibrate_stations(
    robot: PoseSeries | PreparedStream,
    camera: PoseSeries | PreparedStream,
    setup: str,
    *,
    time_offset: float | str = 0.0,
    method: str = "auto",
    gap_factor: float = GAP_FACTOR,
    station_options: dict[str, float] | None = None,
    **calibrate_kwargs: Any,
) -> tuple[HandEyeResult, Stations]:
    """Hand-eye calibration from the stations of a stop-and-go recording.

    Parameters
    ----------
    robot, camera : PoseSeries or PreparedStream
        As for :func:`find_stations`.
    setup : {"eye-in-hand", "eye-to-hand"}
    time_offset : float or "auto"
        Camera clock minus robot clock, seconds (default 0: only offsets larger than the
        margin matter); ``"auto"`` estimates it from the motions between the stations
        (:func:`~dualquat.handeye.estimate_time_offset`).
    method : str
        The calibration method (default ``"auto"``).
    gap_factor : float
        See :data:`~dualquat.handeye.streams.interpolate.GAP_FACTOR`.
    station_options : dict, optional
        Options of :func:`find_stations`.
    **calibrate_kwargs
        Passed on to :func:`~dualquat.handeye.calibrate` (``seed``, ``loss``,
        ``camera_scale``, ...; a camera scale also to the offset's estimation).  With a
        camera trajectory up to scale, the camera's stillness threshold
        (``camera_translation`` of `station_options`) is in the camera file's unit.

    Returns
    -------
    result : HandEyeResult
        The calibration on the stations (one residual per station), with
        ``time_offset`` and ``time_offset_sigma`` (0 when given).
    stations : Stations

    Raises
    ------
    DualQuatError
        Fewer than 3 stations (the message says why rests were left out), and the
        errors of :func:`find_stations` and :func:`~dualquat.handeye.calibrate`.
    DegenerateMotionError
        If the stations' motions cannot determine X.
    """
    offset = parse_time_offset(time_offset)
    r, c = check_streams(robot, camera, gap_factor)
    sigma = 0.0
    if isinstance(offset, str):
        scale = calibrate_kwargs.get("camera_scale")
        estimate = estimate_time_offset(r, c, setup, gap_factor=gap_factor, camera_scale=scale)
        offset, sigma = estimate.offset, estimate.sigma
    stations = find_stations(r, c, time_offset=offset, gap_factor=gap_factor, **(station_options or {}))
    if len(stations) < 3:
        raise DualQuatError(f"Found {stations.describe()}: too few to calibrate (at least 3 are needed).")
    result = calibrate_paired(stations.T_base_gripper, stations.T_camera_target, setup, method, **calibrate_kwargs)
    return dataclasses.replace(result, time_offset=offset, time_offset_sigma=sigma), stations
