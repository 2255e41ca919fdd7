"""The camera's geometry: the pinhole camera with OpenCV's distortion, PnP and its covariance.

Pure numpy (OpenCV only inside :func:`solve_pnp`), below the simulators, which project
targets through it, and the calibration from images (:mod:`dualquat.handeye.images`),
which re-exports its public names.

- :mod:`.pinhole`: :class:`CameraIntrinsics` and :func:`project` (pixels and their
  Jacobians), :func:`undistort_normalized`;
- :mod:`.pnp`: the target's pose from its points' pixels (:func:`solve_pnp`), the
  pixels' Jacobian with respect to the pose (:func:`pose_jacobian`) and the pose's
  covariance (:func:`pnp_covariance`), in the residual convention of
  :mod:`dualquat.handeye.model`.
"""

from .pinhole import DISTORTION_COUNTS, DISTORTION_NAMES, CameraIntrinsics, project, undistort_normalized
from .pnp import PnPSolution, pnp_covariance, pose_jacobian, refine_pose, reprojection_errors, solve_pnp

__all__ = [
    "DISTORTION_COUNTS",
    "DISTORTION_NAMES",
    "CameraIntrinsics",
    "PnPSolution",
    "pnp_covariance",
    "pose_jacobian",
    "project",
    "refine_pose",
    "reprojection_errors",
    "solve_pnp",
    "undistort_normalized",
]
