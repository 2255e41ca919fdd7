"""Simulated hand-eye calibration scenes: robot and camera poses with known X and Y.

:func:`simulate` builds a realistic scene for either setup, measures it with
Gaussian noise on both the robot and the camera side, optionally spoils a fraction
of the camera measurements with gross errors, and returns everything, truth
included, as a frozen :class:`SimulatedPoses`.  Tests, examples and benchmarks of
the hand-eye solvers use it.

Conventions: ``T_a_b`` is the pose of frame b in frame a (it maps b-coordinates
to a-coordinates), 4 x 4 homogeneous, ``T_a_c = T_a_b @ T_b_c``.

- eye-in-hand (camera on the gripper, target fixed in the world):
  ``X = T_gripper_camera``, ``Y = T_base_target`` and
  ``T_base_gripper[i] @ X @ T_camera_target[i] = Y`` for every pose i.
- eye-to-hand (camera fixed, target on the gripper):
  ``X = T_base_camera``, ``Y = T_gripper_target`` and
  ``X @ T_camera_target[i] = T_base_gripper[i] @ Y``.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Sequence
from dataclasses import dataclass, replace
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ... import _core
from ... import quaternion as quat
from ..._validation import UNIT_TOL, as_float_array, check_defect, check_positive
from ...errors import DualQuatError, NotRotationError, ShapeError
from ..camera._deps import import_opencv
from ..setups import check_setup
from ._geometry import perturb, transforms
from .arm import MIXED_FAMILIES, ArmRobot, forward_kinematics, joint_covariance
from .pnp_camera import PnPCamera
from .scene import (
    ArmScene,
    Candidates,
    ViewCheck,
    arm_candidates,
    arm_stations_at,
    base_configuration,
    camera_poses_of,
    choose_stations,
    default_frames,
    eye_in_hand_candidates,
    eye_to_hand_candidates,
    joint_subset_candidates,
    unit_vectors,
)

__all__ = ["SimulatedPoses", "simulate"]

Array = NDArray[np.float64]

_LENGTH_SCALE = {"m": 1.0, "mm": 1000.0}


@dataclass(frozen=True, eq=False, repr=False)
class SimulatedPoses:
    """A simulated hand-eye scene: noisy measurements, the noise-free poses and the truth.

    All arrays are read-only float64 (``outliers``: bool); lengths are in `units`.

    Attributes
    ----------
    T_base_gripper : ndarray, shape (N, 4, 4)
        Measured gripper (flange) poses in the robot base frame, with robot noise.
    T_camera_target : ndarray, shape (N, 4, 4)
        Measured target poses in the camera frame (what solvePnP gives), with camera
        noise and, for the poses marked in `outliers`, a gross error on top.
    T_base_gripper_true, T_camera_target_true : ndarray, shape (N, 4, 4)
        The same poses without noise or gross errors; they satisfy the setup's chain
        with `X` and `Y` to rounding.
    X, Y : ndarray, shape (4, 4)
        The truth.  eye-in-hand: ``X = T_gripper_camera``, ``Y = T_base_target``;
        eye-to-hand: ``X = T_base_camera``, ``Y = T_gripper_target``.
    setup : {"eye-in-hand", "eye-to-hand"}
    outliers : ndarray of bool, shape (N,)
        True for the poses whose camera measurement carries a gross error.
    robot_noise, camera_noise : tuple of float
        ``(rotation sigma in radians, translation sigma in metres)`` as passed to
        :func:`simulate`: the translation sigma is in metres whatever `units`; in the
        data's unit it is ``sigma * length_scale``.
    units : {"m", "mm"}
        The length unit of every translation in the arrays.
    seed : int
        The seed of the scene: ``simulate(..., seed=poses.seed)`` with the same other
        arguments rebuilds it, also when the scene was made with ``seed=None``.
    outlier_rotation_deg : float
        Rotation angle of each gross error, degrees.
    outlier_translation : float
        Translation length of each gross error, metres (as passed).
    camera_covariance : ndarray, shape (N, 6, 6), or None
        ``camera_model="pnp"``: the true covariance of each PnP pose to first order,
        :func:`dualquat.handeye.camera.pnp_covariance` at the true pose (the pixel
        noise's variance times the inverse Gauss-Newton information of the
        reprojection), ordered ``(δω, δt)``: ``R -> R Exp(δω)`` with δω in the target
        frame (radians) and ``t -> t + δt`` with δt in the camera frame (`units`).
        This is the camera-noise convention of :mod:`dualquat.handeye.model.residuals`,
        where the camera noise enters the residual with identity.  It does not cover
        the gross errors.  None for ``camera_model="pose"``.
    robot_covariance : ndarray, shape (N, 6, 6), or None
        ``robot_model="arm"``: the true covariance of each reported gripper pose to
        first order, ``J_i diag(σ_q²) J_iᵀ`` with ``J_i`` the Jacobian of the nominal
        forward kinematics at the true joint angles
        (:func:`dualquat.handeye.simulation.arm.joint_covariance`), ordered
        ``(δω, δt)``: ``R -> R Exp(δω)`` with δω in the gripper frame (radians) and
        ``t -> t + δt`` with δt in the base frame (`units`).  This is the robot-noise
        convention of :mod:`dualquat.handeye.model.residuals` (the robot-noise
        Jacobian of ``pose_residuals`` maps it into the residual).  It covers the
        joint noise only: the DH errors are a systematic error of the scene (one true
        table for every pose), not in it.  None for ``robot_model="pose"``.
    pnp : PnPCamera or None
        The PnP camera of ``camera_model="pnp"``, its `target_points` set (in `units`).
    arm : ArmRobot or None
        The arm of ``robot_model="arm"``, its nominal `dh` table set (lengths in `units`).
    pixels : ndarray, shape (N, M, 2), or None
        ``camera_model="pnp"``: the detected (noisy) pixels of the M board points each
        PnP pose was solved from.
    joint_angles, joint_angles_true : ndarray, shape (N, 6), or None
        ``robot_model="arm"``: the encoder readings (with the joint noise) and the true
        joint angles, radians.  ``T_base_gripper = FK(arm.dh, joint_angles)`` and
        ``T_base_gripper_true = FK(dh_true, joint_angles_true)``
        (:func:`~dualquat.handeye.simulation.arm.forward_kinematics`).
    dh_true : ndarray, shape (6, 4), or None
        ``robot_model="arm"``: the true DH table (the nominal one plus the DH errors;
        lengths in `units`).
    camera_scale : float
        The factor s of the camera's translations (:func:`simulate`'s `camera_scale`):
        ``T_camera_target`` and ``T_camera_target_true`` hold ``t / s``, so
        ``t_camera_metric = s * t_camera_file``; 1 for a metric camera.
    """

    T_base_gripper: Array
    T_camera_target: Array
    T_base_gripper_true: Array
    T_camera_target_true: Array
    X: Array
    Y: Array
    setup: str
    outliers: NDArray[np.bool_]
    robot_noise: tuple[float, float]
    camera_noise: tuple[float, float]
    units: str
    seed: int
    outlier_rotation_deg: float = 10.0
    outlier_translation: float = 0.05
    camera_covariance: Array | None = None
    robot_covariance: Array | None = None
    pnp: PnPCamera | None = None
    arm: ArmRobot | None = None
    pixels: Array | None = None
    joint_angles: Array | None = None
    joint_angles_true: Array | None = None
    dh_true: Array | None = None
    camera_scale: float = 1.0

    def __post_init__(self) -> None:
        for name in (
            "T_base_gripper",
            "T_camera_target",
            "T_base_gripper_true",
            "T_camera_target_true",
            "X",
            "Y",
            "camera_covariance",
            "robot_covariance",
            "pixels",
            "joint_angles",
            "joint_angles_true",
            "dh_true",
        ):
            if getattr(self, name) is None:
                continue
            arr = np.array(getattr(self, name), dtype=np.float64)
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        mask = np.array(self.outliers, dtype=bool)
        mask.flags.writeable = False
        object.__setattr__(self, "outliers", mask)

    @property
    def n_poses(self) -> int:
        """Number of poses N."""
        return int(self.T_base_gripper.shape[0])

    @property
    def length_scale(self) -> float:
        """Length of one metre in `units`: 1.0 for ``"m"``, 1000.0 for ``"mm"``."""
        return _LENGTH_SCALE[self.units]

    @property
    def camera_model(self) -> str:
        """``"pnp"`` (poses solved from noisy pixels) or ``"pose"`` (Gaussian pose noise)."""
        return "pose" if self.pnp is None else "pnp"

    @property
    def robot_model(self) -> str:
        """``"arm"`` (joint noise and DH errors) or ``"pose"`` (Gaussian pose noise)."""
        return "pose" if self.arm is None else "arm"

    def __repr__(self) -> str:
        models = "" if self.pnp is None else f", camera_model={self.pnp!r}"
        models += "" if self.arm is None else f", robot_model={self.arm!r}"
        return (
            f"SimulatedPoses(setup={self.setup!r}, n_poses={self.n_poses}, units={self.units!r}, "
            f"robot_noise={self.robot_noise}, camera_noise={self.camera_noise}, "
            f"outliers={int(self.outliers.sum())}, seed={self.seed}{models}"
            + (f", camera_scale={self.camera_scale:g})" if self.camera_scale != 1.0 else ")")
        )


# -- argument checks ---------------------------------------------------------------------


def _check_noise(value: Any, name: str, length: str = "metres") -> tuple[float, float]:
    """``(rotation sigma, translation sigma)``, finite and >= 0; `length` names the translation's unit."""
    try:
        pair = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        pair = ()
    if len(pair) != 2 or not all(math.isfinite(v) and v >= 0 for v in pair):
        raise DualQuatError(
            f"Expected `{name}` to be a pair (rotation sigma in radians, translation sigma in {length}) "
            f"of finite non-negative numbers, got {value!r}."
        )
    return pair[0], pair[1]


def _check_number(value: Any, name: str, lo: float, hi: float, hi_open: bool = False) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        x = math.nan
    ok = math.isfinite(x) and lo <= x and (x < hi if hi_open else x <= hi)
    if isinstance(value, bool) or not ok:
        interval = f"[{lo:g}, {hi:g})" if hi_open else f"[{lo:g}, {hi:g}]"
        raise DualQuatError(f"Expected `{name}` to be a number in {interval}, got {value!r}.")
    return x


def _check_frame(value: ArrayLike, name: str, scale: float) -> tuple[Array, Array]:
    """Check a rigid 4 x 4 transform (as dual_quaternion.from_matrix words it) and make it exactly rigid.

    Returns the transform in the caller's units with its rotation block replaced by
    the nearest rotation (through its unit quaternion; a change of at most about
    `UNIT_TOL`), and the same transform in metres.
    """
    arr = as_float_array(value, name)
    if arr.shape != (4, 4):
        raise ShapeError(f"Expected `{name}` to have shape (4, 4), got {arr.shape}.")
    check_defect(arr, _core.rigiddefect, name, 2, UNIT_TOL, "a rigid transform", NotRotationError)
    R = np.asarray(quat.as_matrix(quat.from_matrix(arr[:3, :3])), dtype=np.float64)
    T = transforms(R, np.array(arr[:3, 3], dtype=np.float64))
    return T, transforms(R, T[:3, 3] / scale)


def _check_count(n_poses: Any) -> int | None:
    if n_poses is None:
        return None
    if isinstance(n_poses, bool):
        raise DualQuatError(f"Expected `n_poses` to be an integer of at least 3, got {n_poses!r}.")
    try:
        n = operator.index(n_poses)
    except TypeError:
        raise DualQuatError(f"Expected `n_poses` to be an integer of at least 3, got {n_poses!r}.") from None
    if n < 3:
        raise DualQuatError(f"Expected `n_poses` to be at least 3, got {n}.")
    return n


def _check_stations(value: ArrayLike, scale: float) -> Array:
    """``(N, 4, 4)`` rigid gripper poses in the caller's units -> exactly rigid, in metres (N >= 3)."""
    arr = as_float_array(value, "stations")
    if arr.ndim != 3 or arr.shape[1:] != (4, 4):
        raise ShapeError(f"Expected `stations` to have shape (N, 4, 4), got {arr.shape}.")
    if len(arr) < 3:
        raise DualQuatError(f"Expected `stations` to hold at least 3 poses, got {len(arr)}.")
    check_defect(arr, _core.rigiddefect, "stations", 2, UNIT_TOL, "a rigid transform", NotRotationError)
    R = np.asarray(quat.as_matrix(quat.from_matrix(arr[:, :3, :3])), dtype=np.float64)
    return transforms(R, np.asarray(arr[:, :3, 3], dtype=np.float64) / scale)


def _check_seed(seed: Any) -> int:
    if seed is None:
        entropy = np.random.SeedSequence().entropy
        assert isinstance(entropy, int)
        return entropy
    if isinstance(seed, bool | np.bool_) or not isinstance(seed, int | np.integer) or seed < 0:
        raise DualQuatError(f"Expected `seed` to be a non-negative integer or None, got {seed!r}.")
    return int(seed)


# -- the simulator -------------------------------------------------------------------------


def simulate(
    setup: str = "eye-in-hand",
    n_poses: int | None = None,
    *,
    robot_noise: Sequence[float] = (0.0, 0.0),
    camera_noise: Sequence[float] = (0.0, 0.0),
    outlier_fraction: float = 0.0,
    outlier_rotation_deg: float = 10.0,
    outlier_translation: float = 0.05,
    units: str = "m",
    X: ArrayLike | None = None,
    Y: ArrayLike | None = None,
    seed: int | np.integer[Any] | None = None,
    stations: ArrayLike | None = None,
    camera_model: str | PnPCamera = "pose",
    robot_model: str | ArmRobot = "pose",
    camera_scale: float = 1.0,
) -> SimulatedPoses:
    r"""Simulate a hand-eye calibration: robot poses, camera poses and the true X and Y.

    Parameters
    ----------
    setup : {"eye-in-hand", "eye-to-hand"}, default "eye-in-hand"
        eye-in-hand: the camera rides on the gripper and the target is fixed in the
        world; ``X = T_gripper_camera``, ``Y = T_base_target`` and
        ``T_base_gripper[i] @ X @ T_camera_target[i] = Y``.
        eye-to-hand: the camera is fixed and the target rides on the gripper;
        ``X = T_base_camera``, ``Y = T_gripper_target`` and
        ``X @ T_camera_target[i] = T_base_gripper[i] @ Y``.
    n_poses : int, optional
        Number of robot stations N, at least 3; by default 20, or the number of
        `stations`.
    robot_noise, camera_noise : (float, float), default (0, 0)
        ``(sigma_r, sigma_t)``: the standard deviation of the rotation noise in radians
        (per axis) and of the translation noise in metres (per axis; scaled with
        `units`) of each measured gripper pose and each measured target pose; see
        Notes for the model.
    outlier_fraction : float in [0, 1), default 0
        ``round(outlier_fraction * N)`` (halves rounded up) poses, chosen by the seed,
        get a gross error on the camera measurement.
    outlier_rotation_deg : float in [0, 180], default 10
        The rotation angle of each gross error, degrees.
    outlier_translation : float >= 0, default 0.05
        The translation length of each gross error, metres (scaled with `units`).
    units : {"m", "mm"}, default "m"
        The length unit of every translation: the workspace, X, Y, the noise and the
        gross errors.  The same seed in ``"mm"`` gives the ``"m"`` scene times 1000.
    X, Y : array_like, shape (4, 4), optional
        The truth, in `units`; by default drawn from the seed (see Notes).  A matrix
        within :data:`dualquat._validation.UNIT_TOL` of a rigid transform is accepted
        and its rotation block replaced by the nearest rotation, so that the chain
        holds to rounding.
    seed : int, optional
        Seed of :func:`numpy.random.default_rng`: the same seed and arguments give the
        same scene.  With None, fresh entropy is drawn and recorded in the result's
        ``seed``.
    stations : array_like, shape (N, 4, 4), optional
        The true gripper poses ``T_base_gripper`` to measure, in `units`, instead of
        drawing them (N >= 3; e.g. the poses a plan chose, see
        :func:`dualquat.handeye.plan_poses`): the camera poses follow from the chain
        with X and Y, and the noise and gross errors are drawn as usual.  They are
        taken as given: neither the reach nor the view of the target is checked.
        Matrices within :data:`dualquat._validation.UNIT_TOL` of rigid transforms are
        accepted and their rotation blocks replaced by the nearest rotations.
        With ``robot_model="arm"`` they are the commanded flange poses: each is reached
        by inverse kinematics of the nominal arm (a station it cannot reach raises),
        and the true poses are those of the true arm at those joint angles.  With
        ``camera_model="pnp"`` a station whose view does not show the whole board raises.
    camera_model : {"pose", "pnp"} or PnPCamera, default "pose"
        How the camera measures the target's pose.  ``"pose"``: the true pose with
        Gaussian `camera_noise` (Notes).  ``"pnp"`` (a :class:`PnPCamera` with its
        defaults) or a :class:`PnPCamera`: the board's points projected through a
        pinhole camera, pixel noise, and PnP (:mod:`.pnp_camera`; needs OpenCV,
        ``pip install "dualquat[images]"``); `camera_noise` must then stay (0, 0), and
        stations whose view does not show the whole board are redrawn.
    robot_model : {"pose", "arm"} or ArmRobot, default "pose"
        How the robot measures the gripper's pose.  ``"pose"``: the true pose with
        Gaussian `robot_noise` (Notes).  ``"arm"`` (an :class:`ArmRobot` with its
        defaults: a UR5, no noise) or an :class:`ArmRobot`: a six-axis arm with
        joint-encoder noise and DH errors, reporting through its nominal kinematics
        (:mod:`.arm`); `robot_noise` must then stay (0, 0).  Its `joints` choose the
        motion: every joint (the usual stations, by inverse kinematics), a subset of
        joints moved from one base configuration, or ``"mixed"`` blocks of both.
    camera_scale : float > 0, default 1
        A camera trajectory known only up to scale (monocular SLAM, structure from
        motion): every camera translation, measured and true, is divided by it after
        the noise and the gross errors are applied, so that ``t_camera_metric =
        camera_scale * t_camera_file`` (a file whose translations are half the metric
        ones has ``camera_scale = 2``).  The noise and the gross errors stay as given
        (in the file's unit the camera's translation noise is ``camera_noise[1] /
        camera_scale``); the seed's draws do not depend on it.

    Returns
    -------
    SimulatedPoses
        The measured poses ``T_base_gripper``, ``T_camera_target`` (N, 4, 4), exactly
        rigid (orthonormal rotations to rounding); the noise-free
        ``T_base_gripper_true``, ``T_camera_target_true``; ``X``, ``Y``; the
        ``outliers`` mask; and the arguments.  With the PnP camera or the arm also the
        true per-pose covariances (``camera_covariance``, ``robot_covariance``), the
        pixels, the joint angles and the true DH table.

    Raises
    ------
    DualQuatError
        A ``ValueError``: an unknown `setup` or `units`, ``n_poses < 3``, a negative
        or non-finite noise level, `outlier_fraction` outside [0, 1), gross-error
        sizes out of range, a bad `seed`, an `n_poses` that differs from the number
        of `stations`, or an `X`, `Y` for which no reachable station exists; an unknown
        `camera_model` or `robot_model`, pose noise given with the PnP camera or the
        arm, given `stations` the arm cannot reach or the PnP camera cannot see the
        board from, or OpenCV missing for ``camera_model="pnp"``.  `X`,
        `Y` or `stations` of the wrong shape raise ``ShapeError``, not rigid
        ``NotRotationError``, with NaN or inf ``NonFiniteError`` (all ``ValueError``).

    Notes
    -----
    **Noise model.**  A measured pose ``T = [R t; 0 1]`` of either side (a gripper
    pose ``T_base_gripper[i]`` with ``robot_noise``, a target pose
    ``T_camera_target[i]`` with ``camera_noise``) is the true pose with

    .. math::

        R \to R \exp([\delta\omega]_\times), \qquad t \to t + \delta t, \qquad
        \delta\omega \sim N(0, \sigma_r^2 I_3), \quad \delta t \sim N(0, \sigma_t^2 I_3),

    independently for every pose, for the two sides and for rotation and translation.
    The rotation perturbation is in the body frame (the gripper frame, the target
    frame): ``log(R_true^T R_measured) = δω``.  The translation noise is added to the
    translation as given (base frame, camera frame); since it is isotropic this is
    the same distribution as ``T_true @ [exp([δω]x), δt_body; 0 1]`` with
    ``δt_body ~ N(0, σ_t² I3)``.  A gross error on pose i is applied on top of the
    camera noise, in the same way: ``R -> R exp([θ a]x)`` with θ exactly
    `outlier_rotation_deg` about a uniform random axis a, and ``t -> t + L d`` with L
    exactly `outlier_translation` along a uniform random direction d.

    **Scene** (metres; a ~0.85 m reach arm with its base at the origin, z up).
    Every flange position is 0.30-0.75 m from the base origin and above z = 0.1 m,
    and consecutive stations differ by at least 10 degrees of rotation.

    - eye-in-hand: the target lies on the table (z = 0, +z up, random yaw) at
      x in [0.40, 0.55], y in [-0.15, 0.15] (default Y).  Each station's camera is
      0.3-0.6 m from the target, 20-45 degrees off the vertical above it at any
      azimuth, its optical axis (+z) within 15 degrees of the target origin, its roll
      puts the image x axis within +-45 degrees of the base x axis (projected onto
      the image plane); ``T_base_gripper = T_base_camera @ inv(X)``.  Default X: a
      camera 8-12 cm from the flange in a random direction, rotated 10-50 degrees
      about a random axis.
    - eye-to-hand: the camera (default X) is 1.0-1.5 m from the workspace centre
      (0.5, 0, 0.35), 10-40 degrees above it, within +-60 degrees of azimuth in
      front of the robot, aimed at the centre within 5 degrees, with any roll.
      Target origins lie in the box x in [0.3, 0.7], y in [-0.3, 0.3],
      z in [0.15, 0.6] and within 25 degrees of the optical axis; the target's +z
      axis (the normal of its visible face) is within 40 degrees of the line of
      sight to the camera, its roll within +-45 degrees of the camera's;
      ``T_base_gripper = X @ T_camera_target @ inv(Y)``.  Default Y: a target 5-15 cm
      from the flange in a random direction, rotated 10-50 degrees about a random
      axis.

    **Random streams.**  ``default_rng(seed)`` is split (``Generator.spawn``) into
    independent streams for the default X and Y, the stations, the robot noise, the
    camera noise and the gross errors.  So for one seed the noise-free scene does not
    depend on the noise levels or the outliers, the noise does not depend on the
    outliers, passing X does not change the default Y (nor Y the default X), and the
    units change nothing but the scale.  Given `stations` replace the draws of the
    stations stream only: the same seed gives them the same noise as drawn stations.
    The PnP camera's pixel noise comes from the camera stream, the arm's joint noise
    from the robot stream, its DH errors from a sixth stream of their own; the stations
    are chosen in joint space through the nominal arm, so the DH errors change the
    true poses but not the joint angles nor the reported poses (except that with the
    PnP camera the view of the board is checked at the true pose).

    **PnP camera** (:class:`PnPCamera`).  Each view projects the board's points at the
    true target pose through the camera, adds ``N(0, pixel_noise²)`` to every pixel
    coordinate and solves PnP (OpenCV's IPPE, then Levenberg-Marquardt on the
    reprojection error); ``camera_covariance`` is the first-order covariance of that
    pose at the truth.  Its error is largest along the line of sight, depends on the
    pose and correlates rotation with translation.

    **Arm** (:class:`ArmRobot`).  The stations are joint angles q (reached through the
    nominal table); the true flange pose is ``FK(dh_true, q)``, the reported one
    ``FK(dh, q + δq)`` with ``δq ~ N(0, diag(joint_noise²))``, and
    ``robot_covariance`` the joint noise propagated through the nominal Jacobian.
    Every joint origin stays above the base plane.  A subset of `joints` moves from a
    base configuration (of 16 usual stations the one whose view keeps the target
    farthest inside the image); with ``camera_model="pose"`` those
    stations must then show the default PnP camera the whole default board (the
    usual stations see the target by construction).

    Examples
    --------
    >>> import numpy as np
    >>> from dualquat.handeye import simulate
    >>> sim = simulate("eye-in-hand", 10, camera_noise=(0.002, 0.001), seed=1)
    >>> sim.T_base_gripper.shape, sim.X.shape
    ((10, 4, 4), (4, 4))
    >>> chain = sim.T_base_gripper_true @ sim.X @ sim.T_camera_target_true
    >>> bool(np.allclose(chain, sim.Y, rtol=0, atol=1e-12))
    True
    """
    check_setup(setup)
    n = _check_count(n_poses)
    sigma_robot = _check_noise(robot_noise, "robot_noise")
    sigma_camera = _check_noise(camera_noise, "camera_noise")
    fraction = _check_number(outlier_fraction, "outlier_fraction", 0.0, 1.0, hi_open=True)
    outlier_deg = _check_number(outlier_rotation_deg, "outlier_rotation_deg", 0.0, 180.0)
    outlier_len = _check_number(outlier_translation, "outlier_translation", 0.0, math.inf)
    factor = check_positive(camera_scale, "camera_scale")
    if units not in _LENGTH_SCALE:
        raise DualQuatError(f"Expected `units` to be 'm' or 'mm', got {units!r}.")
    scale = _LENGTH_SCALE[units]
    seed_value = _check_seed(seed)
    pnp, arm = _check_models(camera_model, robot_model, sigma_camera, sigma_robot)
    given_stations = None
    if stations is not None:
        given_stations = _check_stations(stations, scale)
        if n is not None and n != len(given_stations):
            raise DualQuatError(
                f"Expected `n_poses` to be the number of `stations`, {len(given_stations)}, or None, got {n}."
            )
        n = len(given_stations)
    n = 20 if n is None else n

    frames_rng, stations_rng, robot_rng, camera_rng, outlier_rng, dh_rng = np.random.default_rng(seed_value).spawn(6)

    # The truth, in metres internally; explicit X and Y are kept in the caller's units.
    X_m, Y_m = default_frames(frames_rng, setup)
    X_out, Y_out = X_m.copy(), Y_m.copy()
    X_out[:3, 3] *= scale
    Y_out[:3, 3] *= scale
    if X is not None:
        X_out, X_m = _check_frame(X, "X", scale)
    if Y is not None:
        Y_out, Y_m = _check_frame(Y, "Y", scale)

    points = pnp.points_in_metres(scale) if pnp is not None else None
    q_true = dh_true = nominal = None
    if arm is not None:
        nominal = arm.nominal_table(scale)
        dh_true = arm.true_table(nominal, dh_rng)
        scene = ArmScene(nominal, dh_true, X_m, Y_m, setup, *_view_checks(pnp, points, arm))
        T_bg_true, T_ct_true, q_true = _arm_stations(arm, scene, stations_rng, n, given_stations)
    elif given_stations is not None:
        T_bg_true = given_stations
        T_ct_true = camera_poses_of(T_bg_true, X_m, Y_m, setup)
        if pnp is not None and points is not None:
            _check_views(pnp.sees_board(T_ct_true, points))
    else:
        if setup == "eye-in-hand":
            make = eye_in_hand_candidates(stations_rng, X_m, Y_m)
        else:
            make = eye_to_hand_candidates(stations_rng, X_m, Y_m)
        if pnp is not None and points is not None:
            make = _seen_by(make, pnp, points)
        T_bg_true, T_ct_true = choose_stations(make, n, setup)

    # Measurements, in metres: body-frame rotation noise, additive translation noise
    # (the pose models), or the arm's joint noise, or PnP on noisy pixels.
    robot_cov = camera_cov = pixels = q_measured = None
    if arm is None:
        T_bg = perturb(
            T_bg_true,
            sigma_robot[0] * robot_rng.standard_normal((n, 3)),
            sigma_robot[1] * robot_rng.standard_normal((n, 3)),
        )
    else:
        assert q_true is not None and nominal is not None
        q_measured = q_true + arm.joint_noise * robot_rng.standard_normal((n, 6))
        T_bg = np.asarray(forward_kinematics(nominal, q_measured))
        robot_cov = joint_covariance(nominal, q_true, arm.joint_noise)
    if pnp is None:
        T_ct = perturb(
            T_ct_true,
            sigma_camera[0] * camera_rng.standard_normal((n, 3)),
            sigma_camera[1] * camera_rng.standard_normal((n, 3)),
        )
    else:
        assert points is not None
        T_ct, pixels, camera_cov = pnp.measure(T_ct_true, points, camera_rng)

    # Gross errors on the camera side (drawn for every pose, used for the chosen ones).
    n_outliers = math.floor(fraction * n + 0.5)
    order = outlier_rng.permutation(n)
    axes = unit_vectors(outlier_rng, n)
    directions = unit_vectors(outlier_rng, n)
    outliers = np.zeros(n, dtype=bool)
    outliers[order[:n_outliers]] = True
    if n_outliers:
        T_ct[outliers] = perturb(
            T_ct[outliers],
            math.radians(outlier_deg) * axes[outliers],
            outlier_len * directions[outliers],
        )

    for T in (T_bg, T_ct, T_bg_true, T_ct_true):
        T[..., :3, 3] *= scale
    for cov in (camera_cov, robot_cov):
        if cov is not None:  # (δω, δt): the translation rows and columns scale with the unit
            cov[..., 3:, :] *= scale
            cov[..., :, 3:] *= scale
    if arm is not None and dh_true is not None and nominal is not None:
        dh_true[:, [0, 2]] *= scale
        nominal[:, [0, 2]] *= scale
        arm = replace(arm, dh=nominal)
    if pnp is not None and points is not None:
        pnp = replace(pnp, target_points=points * scale)
    for T in (T_ct, T_ct_true):
        T[..., :3, 3] /= factor
    if camera_cov is not None:  # in the camera file's unit
        camera_cov[..., 3:, :] /= factor
        camera_cov[..., :, 3:] /= factor

    return SimulatedPoses(
        T_base_gripper=T_bg,
        T_camera_target=T_ct,
        T_base_gripper_true=T_bg_true,
        T_camera_target_true=T_ct_true,
        X=X_out,
        Y=Y_out,
        setup=setup,
        outliers=outliers,
        robot_noise=sigma_robot,
        camera_noise=sigma_camera,
        units=units,
        seed=seed_value,
        outlier_rotation_deg=outlier_deg,
        outlier_translation=outlier_len,
        camera_covariance=camera_cov,
        robot_covariance=robot_cov,
        pnp=pnp,
        arm=arm,
        pixels=pixels,
        joint_angles=q_measured,
        joint_angles_true=q_true,
        dh_true=dh_true,
        camera_scale=factor,
    )


# -- the PnP camera's and the arm's stations -----------------------------------------------


def _check_models(
    camera_model: Any, robot_model: Any, sigma_camera: tuple[float, float], sigma_robot: tuple[float, float]
) -> tuple[PnPCamera | None, ArmRobot | None]:
    pnp: PnPCamera | None
    arm: ArmRobot | None
    if isinstance(camera_model, PnPCamera):
        pnp = camera_model
    elif isinstance(camera_model, str) and camera_model in ("pose", "pnp"):
        pnp = PnPCamera() if camera_model == "pnp" else None
    else:
        raise DualQuatError(f"Expected `camera_model` to be 'pose', 'pnp' or a PnPCamera, got {camera_model!r}.")
    if isinstance(robot_model, ArmRobot):
        arm = robot_model
    elif isinstance(robot_model, str) and robot_model in ("pose", "arm"):
        arm = ArmRobot() if robot_model == "arm" else None
    else:
        raise DualQuatError(f"Expected `robot_model` to be 'pose', 'arm' or an ArmRobot, got {robot_model!r}.")
    if pnp is not None and sigma_camera != (0.0, 0.0):
        raise DualQuatError(
            "Expected `camera_noise` to be (0, 0) with camera_model='pnp' (its noise is the PnP camera's "
            f"pixel_noise), got {sigma_camera}."
        )
    if arm is not None and sigma_robot != (0.0, 0.0):
        raise DualQuatError(
            "Expected `robot_noise` to be (0, 0) with robot_model='arm' (its noise is the arm's joint_noise "
            f"and dh_error), got {sigma_robot}."
        )
    if pnp is not None:
        import_opencv('simulate(..., camera_model="pnp")')
    return pnp, arm


def _seen_by(make: Candidates, pnp: PnPCamera, points: Array) -> Candidates:
    """The candidates of `make` (gripper poses, target poses), kept only where the PnP camera sees the board."""

    def seen(m: int) -> tuple[NDArray[np.bool_], tuple[Array, ...]]:
        ok, arrays = make(m)
        return ok & pnp.sees_board(arrays[1], points), arrays

    return seen


def _view_checks(pnp: PnPCamera | None, points: Array | None, arm: ArmRobot) -> tuple[ViewCheck | None, Any]:
    """The arm's view check and room measure: the PnP camera's; for joint subsets under the pose camera the
    default camera's; or none (the usual stations see the target by construction)."""
    if pnp is not None and points is not None:
        return partial(pnp.sees_board, points=points), partial(pnp.room, points=points)
    if arm.joints is not None:
        default = PnPCamera()
        board = default.points_in_metres()
        return partial(default.sees_board, points=board), partial(default.room, points=board)
    return None, None


def _check_views(seen: NDArray[np.bool_]) -> None:
    if not np.all(seen):
        bad = np.flatnonzero(~seen)
        raise DualQuatError(
            f"The PnP camera does not see the whole board from {len(bad)} of the given `stations` "
            f"(first: index {int(bad[0])}); give stations whose views show it."
        )


def _arm_stations(
    arm: ArmRobot, scene: ArmScene, rng: np.random.Generator, n: int, given: Array | None
) -> tuple[Array, Array, Array]:
    """The true gripper poses, target poses and joint angles of n arm stations (metres)."""
    if given is not None:
        solved, seen, (_, T_bg, T_ct, q) = arm_stations_at(scene, given)
        if not np.all(solved):
            bad = np.flatnonzero(~solved)
            raise DualQuatError(
                f"The arm cannot reach {len(bad)} of the given `stations` (first: index {int(bad[0])}) with every "
                "joint above the base plane; give flange poses within its reach."
            )
        if scene.sees is not None:
            _check_views(seen)
        return T_bg, T_ct, q
    if scene.setup == "eye-in-hand":
        poses = eye_in_hand_candidates(rng, scene.X, scene.Y)
    else:
        poses = eye_to_hand_candidates(rng, scene.X, scene.Y)
    every_joint = arm_candidates(scene, poses)
    families: list[tuple[tuple[int, ...] | None, int]]
    if arm.joints is None:
        families = [(None, n)]
    elif arm.joints == "mixed":
        sizes = [min(arm.block_size, n - start) for start in range(0, n, arm.block_size)]
        picks = rng.integers(len(MIXED_FAMILIES), size=len(sizes))
        families = [(MIXED_FAMILIES[int(k)], size) for k, size in zip(picks, sizes, strict=True)]
    else:
        families = [(tuple(arm.joints), n)]
    blocks: list[tuple[Array, ...]] = []
    last = None
    for joints, size in families:
        if joints is None:
            make = every_joint
        else:
            q0 = base_configuration(every_joint, scene)
            make = joint_subset_candidates(scene, rng, q0, joints, arm.joint_range_deg)
        block = choose_stations(make, size, scene.setup, last=last)
        last = block[0][-1, :3, :3]
        blocks.append(block)
    _, T_bg, T_ct, q = (np.concatenate(column) for column in zip(*blocks, strict=True))
    return T_bg, T_ct, q
