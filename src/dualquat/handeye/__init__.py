"""Hand-eye calibration: AX = XB from motions, and X, Y from absolute robot and camera poses.

- :func:`calibrate`: from ``T_base_gripper`` and ``T_camera_target`` pose lists, for
  ``setup="eye-in-hand"`` (X = T_gripper_camera, Y = T_base_target) or
  ``setup="eye-to-hand"`` (X = T_base_camera, Y = T_gripper_target).
- :func:`solve_axxb`: from relative motions with ``A_i X = X B_i``.
- :func:`simulate`: realistic scenes with known X and Y, noise and outliers.
- :func:`calibrate_streams`: from timestamped robot and camera streams on different
  clocks: interpolation, and the clock offset estimated with its uncertainty.
- :func:`plan_poses`: which candidate robot poses to record next, and how many are
  needed for a tolerance (:mod:`dualquat.handeye.planning`).

The seed's method (Daniilidis 1999) is :mod:`dualquat.handeye.daniilidis`.
"""

from ..errors import DegenerateMotionError
from .diagnostics import MotionDiagnostics
from .planning import PosePlan, plan_poses
from .result import HandEyeResult
from .simulate import SimulatedPoses, simulate
from .solve import METHODS, calibrate, solve_axxb
from .streams import TimeOffset, calibrate_streams, estimate_time_offset, interpolate_series

__all__ = [
    "METHODS",
    "DegenerateMotionError",
    "HandEyeResult",
    "MotionDiagnostics",
    "PosePlan",
    "SimulatedPoses",
    "TimeOffset",
    "calibrate",
    "calibrate_streams",
    "estimate_time_offset",
    "interpolate_series",
    "plan_poses",
    "simulate",
    "solve_axxb",
]
