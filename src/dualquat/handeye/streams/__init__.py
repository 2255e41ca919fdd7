"""Hand-eye calibration from timestamped, unsynchronised robot and camera pose streams.

Robots publish poses at 100-1000 Hz, cameras at 10-30 Hz, each on its own clock.
This module pairs every camera sample with the robot pose interpolated at the same
instant, after finding the clock offset between the two:

- :func:`interpolate_series`: a stream's poses at given times (SLERP + linear
  translation, or ScLERP), never extrapolated, nothing inside gaps (:mod:`.interpolate`);
- :func:`estimate_time_offset`: the clock offset, coarse by cross-correlating angular
  speeds, refined by minimising the calibration residual, with its uncertainty
  (:mod:`.offset`);
- :func:`pair_streams`: the ``(T_base_gripper, T_camera_target)`` pairs for a given
  offset (:mod:`.pairing`);
- :func:`calibrate_streams`: all of it, then the paired calibration (:mod:`.calibration`);
- :func:`find_stations`, :func:`calibrate_stations`: for stop-and-go recordings, the
  stretches where the robot rested and the camera held still, averaged, and calibrated
  as stations (:mod:`.stations`);
- :func:`simulate_streams`, :func:`simulate_stop_and_go`: simulated streams with a known
  offset (:mod:`.simulation`).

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

from .calibration import calibrate_streams, serial_covariance
from .interpolate import GAP_FACTOR, INTERPOLATIONS, PreparedStream, detect_gaps, interpolate_series, prepare_stream
from .offset import MAX_OFFSET_POSES, TimeOffset, angular_speed, coarse_time_offset, estimate_time_offset
from .pairing import MAX_STREAM_POSES, StreamPairs, pair_streams, parse_time_offset
from .simulation import SimulatedStreams, simulate_stop_and_go, simulate_streams
from .stations import Stations, calibrate_stations, find_stations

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
