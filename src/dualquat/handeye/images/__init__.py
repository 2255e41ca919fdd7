"""Hand-eye calibration from images of a calibration target (optional extra: ``pip install "dualquat[images]"``).

The camera model and PnP (:class:`CameraIntrinsics`, :func:`project`, :func:`solve_pnp`,
:func:`pnp_covariance`) live one layer down in :mod:`dualquat.handeye.camera`, where the
simulators use them too; they are re-exported here.  The modules, one job each:

- :mod:`.board`: board files (YAML / JSON) and each board's points in OpenCV's frame;
- :mod:`.intrinsics`: reading OpenCV, ROS ``camera_info`` and industrial_calibration
  intrinsics, and calibrating them from the views;
- :mod:`.detect`: finding the target (OpenCV), with an unambiguous point numbering;
- :mod:`.refine`: X, Y (and the intrinsics) by the reprojection error of every point;
- :mod:`.calibrate`: :func:`calibrate_images`, the stages from images to a result;
- :mod:`.observations`: ROS-Industrial's observation files (image + pose pairs);
- :mod:`.poses`: camera poses and their covariances from images (``dualquat detect``), image lists;
- :mod:`.render`, :mod:`.scene`: the renderer and the synthetic image sets of the tests.

OpenCV and PyYAML are imported inside the functions that need them, never by
``import dualquat``.
"""

from ..camera import CameraIntrinsics, PnPSolution, pnp_covariance, project, solve_pnp
from .board import BOARD_TYPES, Board, read_board
from .calibrate import ImageCalibration, calibrate_images
from .detect import Detection, detect_board, load_image
from .intrinsics import IntrinsicCalibration, calibrate_intrinsics, read_intrinsics
from .refine import ReprojectionRefinement, refine_reprojection, reprojection_covariance

__all__ = [
    "BOARD_TYPES",
    "Board",
    "CameraIntrinsics",
    "Detection",
    "ImageCalibration",
    "IntrinsicCalibration",
    "PnPSolution",
    "ReprojectionRefinement",
    "calibrate_images",
    "calibrate_intrinsics",
    "detect_board",
    "load_image",
    "pnp_covariance",
    "project",
    "read_board",
    "read_intrinsics",
    "refine_reprojection",
    "reprojection_covariance",
    "solve_pnp",
]
