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
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ... import _core
from ... import quaternion as quat
from ..._rigid import invert_rigid
from ..._validation import UNIT_TOL, as_float_array, check_defect, check_positive
from ...errors import DualQuatError, NotRotationError, ShapeError
from ..setups import check_setup
from ._geometry import perturb, rotations, transforms

__all__ = ["SimulatedPoses", "facing_targets", "look_at_cameras", "simulate"]

Array = NDArray[np.float64]

_LENGTH_SCALE = {"m": 1.0, "mm": 1000.0}

# -- the scene (lengths in metres, angles in degrees) ------------------------------------
# Flange positions a ~0.85 m reach arm gets to comfortably.
_REACH = (0.30, 0.75)  # distance of the flange from the base origin
_FLANGE_Z_MIN = 0.10  # flange height above the base plane
# Consecutive stations differ by at least this rotation, so that consecutive motions
# (a common pairing) are never near-identity.
_MIN_STEP_DEG = 10.0
# eye-in-hand: the target lies on the table (z = 0, its +z axis up, random yaw) ...
_TABLE_TARGET_X = (0.40, 0.55)
_TABLE_TARGET_Y = (-0.15, 0.15)
# ... and the camera looks at it from 0.3-0.6 m, from 20-45 degrees off the vertical,
# from any azimuth; its optical axis misses the target origin by at most 15 degrees,
# its roll about the optical axis puts the image x axis within +-45 degrees of the
# base x axis (projected onto the image plane).
_VIEW_DISTANCE = (0.30, 0.60)
_VIEW_POLAR_DEG = (20.0, 45.0)
_VIEW_POINTING_DEG = 15.0
_VIEW_ROLL_DEG = 45.0
# Default X of eye-in-hand: a camera 8-12 cm from the flange, rotated by 10-50 degrees.
_CAMERA_OFFSET = (0.08, 0.12)
_CAMERA_MOUNT_ANGLE_DEG = (10.0, 50.0)
# eye-to-hand: a camera 1.0-1.5 m from the workspace centre, 10-40 degrees above it,
# within +-60 degrees of azimuth in front of the robot, aimed at the centre within
# 5 degrees, any roll ...
_WORKSPACE_CENTRE = (0.50, 0.0, 0.35)
_CAMERA_DISTANCE = (1.0, 1.5)
_CAMERA_ELEVATION_DEG = (10.0, 40.0)
_CAMERA_AZIMUTH_DEG = 60.0
_CAMERA_AIM_DEG = 5.0
# ... sees target origins in this box within 25 degrees of its optical axis; the
# target's +z axis is within 40 degrees of the line of sight to the camera, its roll
# puts its x axis within +-45 degrees of the camera's image x axis (projected).
_TARGET_BOX = ((0.30, 0.70), (-0.30, 0.30), (0.15, 0.60))
_FIELD_OF_VIEW_HALF_DEG = 25.0
_TARGET_TILT_DEG = 40.0
_TARGET_ROLL_DEG = 45.0
# Default Y of eye-to-hand: a target 5-15 cm from the flange, rotated by 10-50 degrees.
_TARGET_OFFSET = (0.05, 0.15)
_TARGET_MOUNT_ANGLE_DEG = (10.0, 50.0)
# Give up placing stations after this many candidates per requested pose.
_CANDIDATES_PER_POSE = 200

_EX = np.array([1.0, 0.0, 0.0])
_EZ = np.array([0.0, 0.0, 1.0])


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
    camera_scale: float = 1.0

    def __post_init__(self) -> None:
        for name in (
            "T_base_gripper",
            "T_camera_target",
            "T_base_gripper_true",
            "T_camera_target_true",
            "X",
            "Y",
        ):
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

    def __repr__(self) -> str:
        return (
            f"SimulatedPoses(setup={self.setup!r}, n_poses={self.n_poses}, units={self.units!r}, "
            f"robot_noise={self.robot_noise}, camera_noise={self.camera_noise}, "
            f"outliers={int(self.outliers.sum())}, seed={self.seed}"
            + (f", camera_scale={self.camera_scale:g})" if self.camera_scale != 1.0 else ")")
        )


# -- small helpers on plain arrays (metres) --------------------------------------------


def _unit_vectors(rng: np.random.Generator, n: int) -> Array:
    """n directions uniform on the sphere."""
    v = rng.standard_normal((n, 3))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _random_rotations(rng: np.random.Generator, n: int, angle_deg: tuple[float, float]) -> Array:
    """n rotations about uniform random axes by angles uniform in `angle_deg`."""
    axes = _unit_vectors(rng, n)
    angles = np.deg2rad(rng.uniform(angle_deg[0], angle_deg[1], size=n))
    return rotations(axes * angles[:, None])


def _facing(z: Array, ref: Array) -> Array:
    """Rotations with third column the unit vectors `z` and first column `ref` made perpendicular to z."""
    x = ref - np.einsum("...i,...i->...", ref, z)[..., None] * z
    x = x / np.linalg.norm(x, axis=-1, keepdims=True)
    return np.stack([x, np.cross(z, x), z], axis=-1)


def _tilt_roll(rng: np.random.Generator, n: int, max_tilt_deg: float, roll_deg: tuple[float, float]) -> Array:
    """Rotations ``R_tilt @ Rz(roll)``: the z axis uniform on the cap of half-angle `max_tilt_deg`
    about e_z, the roll about z uniform in ``[roll_deg[0], roll_deg[1]]``."""
    cos_max = math.cos(math.radians(max_tilt_deg))
    tilt = np.arccos(1.0 - rng.uniform(size=n) * (1.0 - cos_max))
    azimuth = rng.uniform(0.0, 2 * np.pi, size=n)
    tilt_axes = np.stack([np.cos(azimuth), np.sin(azimuth), np.zeros(n)], axis=-1)
    roll = np.deg2rad(rng.uniform(roll_deg[0], roll_deg[1], size=n))
    return rotations(tilt_axes * tilt[:, None]) @ rotations(roll[:, None] * _EZ)


# -- the two scenes ---------------------------------------------------------------------

Candidates = Callable[[int], tuple[Array, Array, NDArray[np.bool_]]]


def _default_frames(rng: np.random.Generator, setup: str) -> tuple[Array, Array]:
    """The default X and Y of a setup, in metres (always drawn, so explicit X or Y change nothing else)."""
    if setup == "eye-in-hand":
        R_x = _random_rotations(rng, 1, _CAMERA_MOUNT_ANGLE_DEG)[0]
        t_x = _unit_vectors(rng, 1)[0] * rng.uniform(*_CAMERA_OFFSET)
        yaw = rng.uniform(-np.pi, np.pi)
        t_y = np.array([rng.uniform(*_TABLE_TARGET_X), rng.uniform(*_TABLE_TARGET_Y), 0.0])
        R_y = rotations(yaw * _EZ)
    else:
        distance = rng.uniform(*_CAMERA_DISTANCE)
        elevation = math.radians(rng.uniform(*_CAMERA_ELEVATION_DEG))
        azimuth = math.radians(rng.uniform(-_CAMERA_AZIMUTH_DEG, _CAMERA_AZIMUTH_DEG))
        direction = np.array(
            [math.cos(elevation) * math.cos(azimuth), math.cos(elevation) * math.sin(azimuth), math.sin(elevation)]
        )
        t_x = np.asarray(_WORKSPACE_CENTRE) + distance * direction
        # Optical axis towards the workspace centre (within 5 degrees), any roll; the
        # reference for the image x axis is straight down, at least 50 degrees off the axis.
        R_x = _facing(-direction, -_EZ) @ _tilt_roll(rng, 1, _CAMERA_AIM_DEG, (-180.0, 180.0))[0]
        R_y = _random_rotations(rng, 1, _TARGET_MOUNT_ANGLE_DEG)[0]
        t_y = _unit_vectors(rng, 1)[0] * rng.uniform(*_TARGET_OFFSET)
    return transforms(R_x, t_x), transforms(R_y, t_y)


def look_at_cameras(
    rng: np.random.Generator,
    m: int,
    aim: Array,
    frame: Array | None = None,
    *,
    distance: tuple[float, float] = _VIEW_DISTANCE,
    polar_deg: tuple[float, float] = _VIEW_POLAR_DEG,
    pointing_deg: float = _VIEW_POINTING_DEG,
    roll_deg: tuple[float, float] = (-_VIEW_ROLL_DEG, _VIEW_ROLL_DEG),
) -> Array:
    """m camera poses ``T_base_camera`` ``(m, 4, 4)`` looking at `aim` from a spherical cap.

    The camera centre is at ``aim + d u``: d uniform in `distance`, ``u = frame @ u_f``
    with ``u_f`` at a polar angle uniform in `polar_deg` from the frame's z axis and
    a uniform azimuth.  The optical axis (camera +z) is ``-u`` tilted by up to
    `pointing_deg` (uniform on that cap), and the roll about it puts the image x axis
    at an angle uniform in `roll_deg` from the frame's x axis (projected onto the image
    plane).  `frame` ``(3, 3)`` is a rotation (its columns the cap's axes in the base
    frame; the identity by default).  The frame's x axis must stay clear of the lines of sight (polar angles
    well below 90 degrees).  The simulator's eye-in-hand stations are these cameras
    with the base frame as `frame` and the target origin as `aim`.
    """
    axes = np.eye(3) if frame is None else np.asarray(frame, dtype=np.float64)
    distances = rng.uniform(*distance, size=m)
    polar = np.deg2rad(rng.uniform(*polar_deg, size=m))
    azimuth = rng.uniform(-np.pi, np.pi, size=m)
    u = np.stack([np.sin(polar) * np.cos(azimuth), np.sin(polar) * np.sin(azimuth), np.cos(polar)], axis=-1)
    u = u @ axes.T
    centre = np.asarray(aim) + distances[:, None] * u
    R_bc = _facing(-u, axes[:, 0]) @ _tilt_roll(rng, m, pointing_deg, roll_deg)
    return transforms(R_bc, centre)


def facing_targets(
    rng: np.random.Generator,
    origins: Array,
    line_of_sight: Array,
    reference: Array,
    *,
    tilt_deg: float = _TARGET_TILT_DEG,
    roll_deg: tuple[float, float] = (-_TARGET_ROLL_DEG, _TARGET_ROLL_DEG),
) -> Array:
    """Target poses ``T_base_target`` ``(m, 4, 4)`` at `origins` ``(m, 3)`` facing along `line_of_sight`.

    The target's +z axis is the unit `line_of_sight` ``(m, 3)`` (towards the camera)
    tilted by up to `tilt_deg` (uniform on that cap); its roll about it puts its x axis
    at an angle uniform in `roll_deg` from `reference` ``(3,)`` (projected), which must
    not be parallel to a line of sight.  The simulator's eye-to-hand stations are these
    targets with the camera's image x axis as `reference`.
    """
    m = len(origins)
    R_bt = _facing(line_of_sight, reference) @ _tilt_roll(rng, m, tilt_deg, roll_deg)
    return transforms(R_bt, origins)


def _eye_in_hand_candidates(rng: np.random.Generator, X: Array, Y: Array) -> Candidates:
    X_inv = invert_rigid(X)

    def make(m: int) -> tuple[Array, Array, NDArray[np.bool_]]:
        # The line of sight is at most 45 degrees off the vertical, so at least
        # 45 degrees off the reference e_x of the image x axis.
        T_bc = look_at_cameras(rng, m, Y[:3, 3])
        T_bg = T_bc @ X_inv
        T_ct = invert_rigid(T_bc) @ Y
        return T_bg, T_ct, _reachable(T_bg)

    return make


def _eye_to_hand_candidates(rng: np.random.Generator, X: Array, Y: Array) -> Candidates:
    X_inv, Y_inv = invert_rigid(X), invert_rigid(Y)
    lo, hi = np.array(_TARGET_BOX).T
    cos_fov = math.cos(math.radians(_FIELD_OF_VIEW_HALF_DEG))

    def make(m: int) -> tuple[Array, Array, NDArray[np.bool_]]:
        origin = rng.uniform(lo, hi, size=(m, 3))
        in_camera = np.einsum("ij,...j->...i", X_inv[:3, :3], origin) + X_inv[:3, 3]
        visible = in_camera[:, 2] > cos_fov * np.linalg.norm(in_camera, axis=-1)
        # Target +z along the line of sight to the camera, tilted by at most 40 degrees;
        # the image x axis of the camera is the reference of the roll (the line of sight
        # of a visible target is at least 65 degrees off it).
        line_of_sight = np.where(visible[:, None], X[:3, 3] - origin, -X[:3, 2])
        line_of_sight = line_of_sight / np.linalg.norm(line_of_sight, axis=-1, keepdims=True)
        T_bt = facing_targets(rng, origin, line_of_sight, X[:3, 0])
        T_bg = T_bt @ Y_inv
        T_ct = X_inv @ T_bt
        return T_bg, T_ct, visible & _reachable(T_bg)

    return make


def _reachable(T_bg: Array) -> NDArray[np.bool_]:
    p = T_bg[:, :3, 3]
    r = np.linalg.norm(p, axis=-1)
    return (r >= _REACH[0]) & (r <= _REACH[1]) & (p[:, 2] > _FLANGE_Z_MIN)


def _stations(make: Candidates, n: int, setup: str) -> tuple[Array, Array]:
    """Draw candidate stations and keep reachable ones, each rotated >= 10 degrees from the last kept."""
    cos_step = math.cos(math.radians(_MIN_STEP_DEG))
    T_bg_kept: list[Array] = []
    T_ct_kept: list[Array] = []
    last: Array | None = None
    drawn = 0
    while len(T_bg_kept) < n:
        if drawn >= _CANDIDATES_PER_POSE * n:
            raise DualQuatError(
                f"Could not place {n} {setup} stations: only {len(T_bg_kept)} of {drawn} candidates had the flange "
                f"{_REACH[0]}-{_REACH[1]} m from the base and above z = {_FLANGE_Z_MIN} m, the target in view and "
                f"a rotation of at least {_MIN_STEP_DEG:g} degrees from the previous station; check that X and Y "
                "describe a reachable scene (lengths in the chosen units)."
            )
        m = max(64, 2 * (n - len(T_bg_kept)))
        drawn += m
        T_bg, T_ct, ok = make(m)
        for k in np.flatnonzero(ok):
            R = T_bg[k, :3, :3]
            # cos of the angle between rotations: (trace(R_last^T R) - 1) / 2
            if last is not None and (float(np.sum(last * R)) - 1.0) / 2.0 > cos_step:
                continue
            last = R
            T_bg_kept.append(T_bg[k])
            T_ct_kept.append(T_ct[k])
            if len(T_bg_kept) == n:
                break
    return np.stack(T_bg_kept), np.stack(T_ct_kept)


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
        ``outliers`` mask; and the arguments.

    Raises
    ------
    DualQuatError
        A ``ValueError``: an unknown `setup` or `units`, ``n_poses < 3``, a negative
        or non-finite noise level, `outlier_fraction` outside [0, 1), gross-error
        sizes out of range, a bad `seed`, an `n_poses` that differs from the number
        of `stations`, or an `X`, `Y` for which no reachable station exists.  `X`,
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
    given_stations = None
    if stations is not None:
        given_stations = _check_stations(stations, scale)
        if n is not None and n != len(given_stations):
            raise DualQuatError(
                f"Expected `n_poses` to be the number of `stations`, {len(given_stations)}, or None, got {n}."
            )
        n = len(given_stations)
    n = 20 if n is None else n

    frames_rng, stations_rng, robot_rng, camera_rng, outlier_rng = np.random.default_rng(seed_value).spawn(5)

    # The truth, in metres internally; explicit X and Y are kept in the caller's units.
    X_m, Y_m = _default_frames(frames_rng, setup)
    X_out, Y_out = X_m.copy(), Y_m.copy()
    X_out[:3, 3] *= scale
    Y_out[:3, 3] *= scale
    if X is not None:
        X_out, X_m = _check_frame(X, "X", scale)
    if Y is not None:
        Y_out, Y_m = _check_frame(Y, "Y", scale)

    if given_stations is not None:
        T_bg_true = given_stations
        if setup == "eye-in-hand":  # G X C = Y
            T_ct_true = invert_rigid(X_m) @ invert_rigid(T_bg_true) @ Y_m
        else:  # X C = G Y
            T_ct_true = invert_rigid(X_m) @ T_bg_true @ Y_m
    else:
        if setup == "eye-in-hand":
            make = _eye_in_hand_candidates(stations_rng, X_m, Y_m)
        else:
            make = _eye_to_hand_candidates(stations_rng, X_m, Y_m)
        T_bg_true, T_ct_true = _stations(make, n, setup)

    # Measurements, in metres: body-frame rotation noise, additive translation noise.
    T_bg = perturb(
        T_bg_true,
        sigma_robot[0] * robot_rng.standard_normal((n, 3)),
        sigma_robot[1] * robot_rng.standard_normal((n, 3)),
    )
    T_ct = perturb(
        T_ct_true,
        sigma_camera[0] * camera_rng.standard_normal((n, 3)),
        sigma_camera[1] * camera_rng.standard_normal((n, 3)),
    )

    # Gross errors on the camera side (drawn for every pose, used for the chosen ones).
    n_outliers = math.floor(fraction * n + 0.5)
    order = outlier_rng.permutation(n)
    axes = _unit_vectors(outlier_rng, n)
    directions = _unit_vectors(outlier_rng, n)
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
    for T in (T_ct, T_ct_true):
        T[..., :3, 3] /= factor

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
        camera_scale=factor,
    )
