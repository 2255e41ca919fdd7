"""Pairing two timestamped streams: every camera sample with the robot pose at the same instant.

Convention: ``time_offset`` is the **camera clock minus the robot clock**, seconds: the
camera sample stamped ``t_c`` is paired with the robot pose interpolated at robot time
``t_c - time_offset`` (:func:`pair_streams`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import DualQuatError
from ...io import PoseSeries
from .interpolate import GAP_FACTOR, PreparedStream, _check_interpolation, series_or_prepared

__all__ = ["MAX_STREAM_POSES", "StreamPairs", "check_max_poses", "check_streams", "pair_streams", "parse_time_offset"]

Array = NDArray[np.float64]

#: Camera samples :func:`calibrate_streams` passes to ``calibrate`` at most: beyond
#: that they are subsampled evenly in time order (the default pipeline takes about a
#: second or two at this size; ``max_poses=`` changes it).
MAX_STREAM_POSES = 1000


def check_streams(robot: Any, camera: Any, gap_factor: float) -> tuple[PreparedStream, PreparedStream]:
    r = series_or_prepared(robot, gap_factor, "robot")
    c = series_or_prepared(camera, gap_factor, "camera")
    if r.series.unit != c.series.unit:
        raise DualQuatError(
            f"The robot stream is in {r.series.unit!r} and the camera stream in {c.series.unit!r}: "
            "convert one (PoseSeries.to_unit) so that both share a length unit."
        )
    return r, c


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


def check_max_poses(max_poses: int) -> None:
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
        See :data:`~dualquat.handeye.streams.interpolate.GAP_FACTOR`.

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
        check_max_poses(max_poses)
    offset = parse_time_offset(time_offset)
    if isinstance(offset, str):
        raise DualQuatError("pair_streams needs a number of seconds for `time_offset`; estimate it first.")
    r, c = check_streams(robot, camera, gap_factor)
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
