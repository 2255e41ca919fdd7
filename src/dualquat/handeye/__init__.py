"""Hand-eye calibration: AX = XB from motions, and X, Y from absolute robot and camera poses.

- :func:`calibrate`: from ``T_base_gripper`` and ``T_camera_target`` pose lists, for
  ``setup="eye-in-hand"`` (X = T_gripper_camera, Y = T_base_target) or
  ``setup="eye-to-hand"`` (X = T_base_camera, Y = T_gripper_target).
- :func:`solve_axxb`: from relative motions with ``A_i X = X B_i``.
- :func:`simulate`: realistic scenes with known X and Y, noise and outliers.
- :func:`calibrate_streams`: from timestamped robot and camera streams on different
  clocks: interpolation, and the clock offset estimated with its uncertainty.
- :func:`calibrate_images`: from images of a calibration target and the robot poses,
  by the reprojection error of every detected point (:mod:`dualquat.handeye.images`;
  needs ``pip install "dualquat[images]"``).
- :func:`plan_poses`: which candidate robot poses to record next, and how many are
  needed for a tolerance (:mod:`dualquat.handeye.planning`).

The seed's method (Daniilidis 1999) is :mod:`dualquat.handeye.closed_form.daniilidis`;
the package's layers and what each module owns are in ``docs/architecture.md``.
"""

from ..errors import DegenerateMotionError
from .api import METHODS, calibrate, solve_axxb
from .diagnostics import MotionDiagnostics
from .images import calibrate_images
from .planning import PosePlan, plan_poses
from .result import HandEyeResult, InputRepairs
from .simulation import SimulatedPoses, simulate
from .streams import TimeOffset, calibrate_streams, estimate_time_offset, interpolate_series

__all__ = [
    "METHODS",
    "DegenerateMotionError",
    "HandEyeResult",
    "InputRepairs",
    "MotionDiagnostics",
    "PosePlan",
    "SimulatedPoses",
    "TimeOffset",
    "calibrate",
    "calibrate_images",
    "calibrate_streams",
    "estimate_time_offset",
    "interpolate_series",
    "plan_poses",
    "simulate",
    "solve_axxb",
]
