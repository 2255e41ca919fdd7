"""The frozen result object every hand-eye solver returns."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .._repair import Repairs, format_sci
from ..dual_quaternion import DualQuaternion
from .diagnostics import MotionDiagnostics
from .model import ComponentModel, NoiseLevels

__all__ = ["HandEyeResult", "InputRepairs", "Sigma"]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Sigma:
    """1-sigma uncertainty of a rigid transform.

    Attributes
    ----------
    rotation_deg : float
        ``sqrt(trace)`` of the rotation block of its covariance, in degrees: the
        expected RMS of the rotation error angle.
    translation : float
        ``sqrt(trace)`` of the translation block, in the input's length unit: the
        expected RMS of the translation error length.
    """

    rotation_deg: float
    translation: float

    @classmethod
    def from_covariance(cls, cov: Array) -> Sigma:
        """From a 6 x 6 covariance of (rotation, translation) perturbations."""
        return cls(float(np.degrees(np.sqrt(np.trace(cov[:3, :3])))), float(np.sqrt(np.trace(cov[3:, 3:]))))


@dataclass(frozen=True)
class InputRepairs:
    """What the calibration did to its inputs, per side (see :mod:`dualquat._repair`).

    Rotation blocks and quaternions within the tolerance of a rotation (as files print
    them) are replaced by the nearest rotation; this says how many, on each side, and
    how far off the worst one was.  When the inputs are pose series read from files,
    the readers' repairs are included.

    Attributes
    ----------
    robot, camera : Repairs
        The robot side (``T_base_gripper``; ``A`` for :func:`~dualquat.handeye.solve_axxb`)
        and the camera side (``T_camera_target``; ``B``).
    """

    robot: Repairs
    camera: Repairs

    @property
    def any(self) -> bool:
        """Whether a pose of either side was repaired."""
        return self.robot.any or self.camera.any

    def __str__(self) -> str:
        """One line, e.g. ``re-orthonormalised 12 of 20 robot poses and 0 camera poses (largest defect ...)``."""
        r, c = self.robot, self.camera
        first = r.action if r.any or not c.any else c.action
        robot = f"{r.n_repaired} of {r.n_poses} robot poses" if r.any else "0 robot poses"
        camera = f"{c.n_repaired} of {c.n_poses} camera poses" if c.any else "0 camera poses"
        if c.any and r.any and c.action != r.action:
            camera = f"{c.action} {camera}"
        largest, limit = format_sci(max(r.max_defect, c.max_defect)), format_sci(max(r.limit, c.limit))
        return f"{first} {robot} and {camera} (largest defect {largest}, limit {limit})"

    def as_dict(self) -> dict[str, object]:
        """Plain values for the result file."""
        return {"robot": self.robot.as_dict(), "camera": self.camera.as_dict()}


@dataclass(frozen=True, eq=False)
class HandEyeResult:
    """A hand-eye calibration: the unknown transforms, how they were found, and how well they fit.

    Attributes
    ----------
    X : ndarray, shape (4, 4)
        The hand-eye transform, named by `X_frame` (``T_gripper_camera`` for
        eye-in-hand, ``T_base_camera`` for eye-to-hand, ``X`` for plain AX = XB).
    Y : ndarray, shape (4, 4) or None
        The other unknown of the pose chain, named by `Y_frame` (``T_base_target``
        for eye-in-hand, ``T_gripper_target`` for eye-to-hand); None for AX = XB.
    setup : str or None
        ``"eye-in-hand"``, ``"eye-to-hand"``, or None for AX = XB.
    method : str
        The solver used.
    X_frame, Y_frame : str
        The frame names of X and Y.
    pairs : ndarray, shape (M, 2) or None
        Station indices (i, j) of the motions used (None for AX = XB input).
    singular_values : ndarray, shape (8,) or None
        Singular values of the Daniilidis system, largest first (conditioned, so
        unit-free); None for solvers that do not form it.
    residual_rotation_deg : ndarray, shape (N,)
        Per pose (per motion for AX = XB): the rotation angle, in degrees, of the
        discrepancy of the pose chain (eye-in-hand: ``Y⁻¹ T_base_gripper_i X T_camera_target_i``;
        eye-to-hand: ``Y⁻¹ T_base_gripper_i⁻¹ X T_camera_target_i``; AX = XB:
        ``(X B_i)⁻¹ A_i X``).
    residual_translation : ndarray, shape (N,)
        The translation length of the same discrepancy, in the input's length unit.
    diagnostics : MotionDiagnostics
        What the motions determine well and what they do not.
    inliers : ndarray of bool, shape (N,)
        The poses the answer rests on (all True for the closed forms).
    covariance : ndarray, shape (12, 12), (13, 13) or None
        Covariance of the perturbations ``(α, a, β, b)`` with ``X = [R̂ Exp(α), t̂ + a]``
        (rotation in X's own frame, radians; translation in its parent frame) and the
        same for Y, from the Fisher information of the noise model
        (:mod:`dualquat.handeye.model`); with an estimated camera scale, ``log s``
        thirteenth; None for the closed forms.
    X_sigma, Y_sigma : Sigma or None
        ``sqrt(trace)`` of the rotation (degrees) and translation blocks of X's and Y's
        covariance: the expected RMS rotation angle and translation length of the error.
    noise : NoiseLevels or None
        The pose noise the refinement estimated (or was given).
    consistency : ndarray, shape (N,) or None
        Screening score of each pose (screw invariants of its motions; about 1 for
        good poses, large for gross errors).
    time_offset, time_offset_sigma : float or None
        For pose streams (:func:`dualquat.handeye.streams.calibrate_streams`): the clock
        offset used, camera clock minus robot clock, in seconds, and its 1-sigma
        uncertainty (0 when it was given); None for paired poses.
    convention_hint : ConventionHint or None
        When the data fit markedly better under another reading of the files (a robot or
        camera file storing the inverse transforms, the other setup, files in different
        length units): which fixes, with their residuals and what X becomes with each
        (:class:`dualquat.handeye.pipeline.conventions.ConventionHint`; ``str()`` gives the
        one-line hint).  None when the given reading fits best.  The calibration itself
        always uses the reading given.
    undetermined : ndarray, shape (3,) or None
        For motions about one axis (``planar=True``): the unit direction, in the frame X's
        translation is given in (the gripper for eye-in-hand, the base for eye-to-hand;
        sign: its largest component positive), along which X's translation is not
        determined by the data; it was held at ``fixed_z`` (0 if not given), and the
        covariance is zero along it.  None otherwise.
    noise_model : ComponentModel or None
        The noise model of ``method="auto"`` when it is not the default three levels: given
        per-pose covariances, or a richer model the data supported (a camera line-of-sight
        component, a rotation of the robot about its base; :mod:`dualquat.handeye.model.components`),
        with its fitted levels (``noise_model.levels``).  None for the default model,
        whose levels are `noise`.
    warnings : tuple of str
        What the calibration found wrong with the data, in plain words (for example that
        the poses disagree too much for an outlier decision); the motion diagnostics
        have their own (:attr:`MotionDiagnostics.warnings`).
    repairs : InputRepairs or None
        How many input poses of each side were re-orthonormalised (or normalised)
        because they were off a rotation by what printing with a few digits causes,
        the largest defect and the limit used (``tol``); the readers' repairs are
        included when the inputs are pose series.  None only for results built by hand.
    reprojection_rms : ndarray, shape (N,) or None
        From images (:func:`dualquat.handeye.calibrate_images`): each image's RMS
        reprojection error (pixels) of its detected points under the calibration (NaN
        for an image without a detection); None otherwise.
    pixel_noise : float or None
        From images: the pixel noise estimated (or given), pixels per axis.
    reprojection_residuals : tuple of ndarray, each (M_i, 2), or None
        From images: projected minus detected pixels of every detected point of each
        image (empty for an image without a detection).
    images : ImageCalibration or None
        From images: the detections, the intrinsics, the status of every image and the
        pose-based start (:class:`dualquat.handeye.images.ImageCalibration`).
    camera_scale : float or None
        For camera translations known up to scale (``calibrate(..., camera_scale=...)``):
        the factor s with ``t_camera_metric = s * t_camera_file``, estimated or as
        given; X, Y and the residuals are then in the robot poses' unit.  None for
        metric camera poses.
    camera_scale_sigma : float or None
        The 1-sigma of `camera_scale` (``s`` times the 1-sigma of ``log s`` from the
        covariance, whose last row and column are then those of ``log s``); 0.0 when
        the scale was given; None when not computed (metric poses, or a closed form).
        With an estimated scale, the translation level of `noise` is in the camera
        file's unit.
    """

    X: Array
    Y: Array | None
    setup: str | None
    method: str
    X_frame: str
    Y_frame: str
    pairs: NDArray[np.intp] | None
    singular_values: Array | None
    residual_rotation_deg: Array
    residual_translation: Array
    diagnostics: MotionDiagnostics
    inliers: NDArray[np.bool_] = field(default_factory=lambda: np.ones(0, dtype=bool))
    covariance: Array | None = None
    X_sigma: Sigma | None = None
    Y_sigma: Sigma | None = None
    noise: NoiseLevels | None = None
    consistency: Array | None = None
    time_offset: float | None = None
    time_offset_sigma: float | None = None
    convention_hint: Any = None
    warnings: tuple[str, ...] = ()
    undetermined: Array | None = None
    noise_model: ComponentModel | None = None
    repairs: InputRepairs | None = None
    reprojection_rms: Array | None = None
    pixel_noise: float | None = None
    reprojection_residuals: tuple[Array, ...] | None = None
    images: Any = None
    camera_scale: float | None = None
    camera_scale_sigma: float | None = None

    def __post_init__(self) -> None:
        if self.inliers.size == 0 and self.residual_rotation_deg.size:
            object.__setattr__(self, "inliers", np.ones(self.residual_rotation_deg.shape, dtype=bool))
        for name in (
            "X",
            "Y",
            "pairs",
            "singular_values",
            "residual_rotation_deg",
            "residual_translation",
            "inliers",
            "covariance",
            "consistency",
            "undetermined",
            "reprojection_rms",
        ):
            value = getattr(self, name)
            if isinstance(value, np.ndarray):
                value.flags.writeable = False

    @property
    def X_dq(self) -> DualQuaternion:
        """X as a unit dual quaternion."""
        return DualQuaternion.from_matrix(self.X)

    @property
    def Y_dq(self) -> DualQuaternion | None:
        """Y as a unit dual quaternion (None for AX = XB)."""
        return None if self.Y is None else DualQuaternion.from_matrix(self.Y)

    @property
    def rms_rotation_deg(self) -> float:
        """Root mean square of :attr:`residual_rotation_deg`."""
        return float(np.sqrt(np.mean(self.residual_rotation_deg**2)))

    @property
    def rms_translation(self) -> float:
        """Root mean square of :attr:`residual_translation`."""
        return float(np.sqrt(np.mean(self.residual_translation**2)))
