"""The scene of the simulator: where the robot's stations are, what the camera sees (lengths in metres).

The truth X and Y of each setup (:func:`default_frames`), candidate stations
(:func:`look_at_cameras` for eye-in-hand, :func:`facing_targets` for eye-to-hand) and
the choice among them (:func:`choose_stations`): reachable, the target in view, and
consecutive stations rotated apart.  :func:`dualquat.handeye.simulate` documents the
scene in words.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..._rigid import invert_rigid
from ...errors import DualQuatError
from ._geometry import rotations, transforms
from .arm import forward_kinematics, inverse_kinematics, joint_origins

__all__ = [
    "ArmScene",
    "Candidates",
    "ViewCheck",
    "arm_candidates",
    "arm_stations_at",
    "base_configuration",
    "camera_poses_of",
    "choose_stations",
    "default_frames",
    "eye_in_hand_candidates",
    "eye_to_hand_candidates",
    "facing_targets",
    "joint_subset_candidates",
    "look_at_cameras",
    "reachable",
    "unit_vectors",
]

Array = NDArray[np.float64]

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
# The arm's joints (DH frames 1-5) stay this high above the base plane (metres).
_JOINT_Z_MIN = 0.02
# A base configuration of joint-subset motions is the roomiest view of this many usual stations.
_BASE_CHOICES = 16

_EX = np.array([1.0, 0.0, 0.0])
_EZ = np.array([0.0, 0.0, 1.0])


# -- small helpers on plain arrays (metres) --------------------------------------------


def unit_vectors(rng: np.random.Generator, n: int) -> Array:
    """n directions uniform on the sphere."""
    v = rng.standard_normal((n, 3))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _random_rotations(rng: np.random.Generator, n: int, angle_deg: tuple[float, float]) -> Array:
    """n rotations about uniform random axes by angles uniform in `angle_deg`."""
    axes = unit_vectors(rng, n)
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

#: ``make(m)``: which of m candidate stations are acceptable ``(m,)`` and their arrays ``(m, ...)``
#: (the first: the gripper poses the rotation rule between stations is checked on).
Candidates = Callable[[int], tuple[NDArray[np.bool_], tuple[Array, ...]]]


def default_frames(rng: np.random.Generator, setup: str) -> tuple[Array, Array]:
    """The default X and Y of a setup, in metres (always drawn, so explicit X or Y change nothing else)."""
    if setup == "eye-in-hand":
        R_x = _random_rotations(rng, 1, _CAMERA_MOUNT_ANGLE_DEG)[0]
        t_x = unit_vectors(rng, 1)[0] * rng.uniform(*_CAMERA_OFFSET)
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
        t_y = unit_vectors(rng, 1)[0] * rng.uniform(*_TARGET_OFFSET)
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


def eye_in_hand_candidates(rng: np.random.Generator, X: Array, Y: Array) -> Candidates:
    """Eye-in-hand candidates: cameras looking at the target (:func:`look_at_cameras`), kept where reachable."""
    X_inv = invert_rigid(X)

    def make(m: int) -> tuple[NDArray[np.bool_], tuple[Array, ...]]:
        # The line of sight is at most 45 degrees off the vertical, so at least
        # 45 degrees off the reference e_x of the image x axis.
        T_bc = look_at_cameras(rng, m, Y[:3, 3])
        T_bg = T_bc @ X_inv
        T_ct = invert_rigid(T_bc) @ Y
        return reachable(T_bg), (T_bg, T_ct)

    return make


def eye_to_hand_candidates(rng: np.random.Generator, X: Array, Y: Array) -> Candidates:
    """Eye-to-hand candidates: targets in the camera's view facing it (:func:`facing_targets`), kept where reachable."""
    X_inv, Y_inv = invert_rigid(X), invert_rigid(Y)
    lo, hi = np.array(_TARGET_BOX).T
    cos_fov = math.cos(math.radians(_FIELD_OF_VIEW_HALF_DEG))

    def make(m: int) -> tuple[NDArray[np.bool_], tuple[Array, ...]]:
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
        return visible & reachable(T_bg), (T_bg, T_ct)

    return make


def camera_poses_of(T_bg: Array, X: Array, Y: Array, setup: str) -> Array:
    """The target poses ``T_camera_target`` ``(m, 4, 4)`` the chain gives for gripper poses ``(m, 4, 4)``."""
    if setup == "eye-in-hand":  # G X C = Y
        return np.asarray(invert_rigid(X) @ invert_rigid(T_bg) @ Y)
    return np.asarray(invert_rigid(X) @ T_bg @ Y)  # X C = G Y


def reachable(T_bg: Array) -> NDArray[np.bool_]:
    """Flange positions 0.30-0.75 m from the base origin and above z = 0.1 m ``(m,)``."""
    p = T_bg[:, :3, 3]
    r = np.linalg.norm(p, axis=-1)
    return np.asarray((r >= _REACH[0]) & (r <= _REACH[1]) & (p[:, 2] > _FLANGE_Z_MIN))


def choose_stations(make: Candidates, n: int, setup: str, last: Array | None = None) -> tuple[Array, ...]:
    """Draw candidate stations and keep acceptable ones, each rotated >= 10 degrees from the last kept.

    `make(m)` gives m candidates: which are acceptable ``(m,)`` and a tuple of arrays
    ``(m, ...)``, the first of them the gripper poses the rotation rule is checked on.
    Returns those arrays ``(n, ...)`` of the kept candidates.  `last` is the rotation
    ``(3, 3)`` the first kept station must differ from (the end of an earlier block).
    """
    cos_step = math.cos(math.radians(_MIN_STEP_DEG))
    kept: list[tuple[Array, ...]] = []
    drawn = 0
    while len(kept) < n:
        if drawn >= _CANDIDATES_PER_POSE * n:
            raise DualQuatError(
                f"Could not place {n} {setup} stations: only {len(kept)} of {drawn} candidates had the flange "
                f"{_REACH[0]}-{_REACH[1]} m from the base and above z = {_FLANGE_Z_MIN} m, the target in view and "
                f"a rotation of at least {_MIN_STEP_DEG:g} degrees from the previous station; check that X and Y "
                "describe a reachable scene (lengths in the chosen units)."
            )
        m = max(64, 2 * (n - len(kept)))
        drawn += m
        ok, arrays = make(m)
        for k in np.flatnonzero(ok):
            R = arrays[0][k, :3, :3]
            # cos of the angle between rotations: (trace(R_last^T R) - 1) / 2
            if last is not None and (float(np.sum(last * R)) - 1.0) / 2.0 > cos_step:
                continue
            last = R
            kept.append(tuple(a[k] for a in arrays))
            if len(kept) == n:
                break
    return tuple(np.stack(column) for column in zip(*kept, strict=True))


# -- the arm's stations (robot_model="arm") ---------------------------------------------------


#: Which of ``(m, 4, 4)`` target poses ``T_camera_target`` (metres) the camera sees the target from ``(m,)``.
ViewCheck = Callable[[Array], NDArray[np.bool_]]


@dataclass(frozen=True, eq=False)
class ArmScene:
    """What the arm's candidate generators need: the tables (metres), the truth, the view check."""

    nominal: Array  # (6, 4) the nominal DH table
    true: Array  # (6, 4) the true DH table
    X: Array
    Y: Array
    setup: str
    sees: ViewCheck | None  # no check when None
    room: Callable[[Array], Array] | None = None  # how far inside the image the target is (m,) pixels


def arm_candidates(scene: ArmScene, poses: Candidates) -> Candidates:
    """Candidates of every joint moving: the commanded flange poses of `poses`, reached by the nominal arm.

    Each candidate's joint angles are the inverse kinematics of its commanded pose in
    the nominal table (every joint above the base plane); the flange really is at the
    true table's pose for them.  The arrays are (commanded poses, true gripper poses,
    true target poses, joint angles).
    """

    def make(m: int) -> tuple[NDArray[np.bool_], tuple[Array, ...]]:
        ok, (T_cmd, _) = poses(m)
        if scene.sees is not None:  # a first look from the commanded pose saves inverse kinematics
            ok &= scene.sees(camera_poses_of(T_cmd, scene.X, scene.Y, scene.setup))
        q = np.zeros((m, 6))
        q[ok], solved = inverse_kinematics(scene.nominal, T_cmd[ok], min_height=_JOINT_Z_MIN)
        ok[ok] = solved
        return _arm_arrays(scene, q, T_cmd, ok)

    return make


def joint_subset_candidates(
    scene: ArmScene, rng: np.random.Generator, q0: Array, joints: tuple[int, ...], span_deg: float
) -> Candidates:
    """Candidates moving only `joints` from the configuration `q0` ``(6,)``, each by up to `span_deg` degrees."""
    span = math.radians(span_deg)

    def make(m: int) -> tuple[NDArray[np.bool_], tuple[Array, ...]]:
        q = np.repeat(q0[None], m, axis=0)
        q[:, list(joints)] += rng.uniform(-span, span, size=(m, len(joints)))
        T_cmd = forward_kinematics(scene.nominal, q)
        assert isinstance(T_cmd, np.ndarray)
        above = np.all(joint_origins(scene.nominal, q)[..., :5, 2] > _JOINT_Z_MIN, axis=-1)
        return _arm_arrays(scene, q, T_cmd, reachable(T_cmd) & above)

    return make


def arm_stations_at(scene: ArmScene, T_cmd: Array) -> tuple[NDArray[np.bool_], NDArray[np.bool_], tuple[Array, ...]]:
    """Given commanded flange poses ``(n, 4, 4)``: which the nominal arm reaches, which see the target, the arrays.

    The arrays are those of :func:`arm_candidates` (joint angles zero where unreached).
    """
    q, solved = inverse_kinematics(scene.nominal, T_cmd, min_height=_JOINT_Z_MIN)
    ok, arrays = _arm_arrays(scene, q, T_cmd, np.ones(len(T_cmd), dtype=bool))
    return solved, ok, arrays


def base_configuration(make: Candidates, scene: ArmScene) -> Array:
    """The joint angles ``(6,)`` of a base configuration: of 16 acceptable candidates of `make`, the roomiest view.

    The candidate whose view keeps the target farthest inside the image
    (``scene.room``), so that motions of a few joints from it keep the target in view.
    """
    q: list[Array] = []
    room: list[Array] = []
    for _ in range(_CANDIDATES_PER_POSE):
        ok, arrays = make(64)
        q.append(arrays[3][ok])
        room.append(scene.room(arrays[2][ok]) if scene.room is not None else np.zeros(int(ok.sum())))
        if sum(len(a) for a in q) >= _BASE_CHOICES:
            break
    if not any(len(a) for a in q):
        raise DualQuatError(
            f"Could not place the arm's base configuration of the {scene.setup} scene: no candidate was reachable "
            "with the target in view; check that X and Y describe a reachable scene (lengths in the chosen units)."
        )
    all_q, all_room = np.concatenate(q), np.concatenate(room)
    return np.asarray(all_q[int(np.argmax(all_room))])


def _arm_arrays(
    scene: ArmScene, q: Array, T_cmd: Array, ok: NDArray[np.bool_]
) -> tuple[NDArray[np.bool_], tuple[Array, ...]]:
    T_bg = forward_kinematics(scene.true, q)
    assert isinstance(T_bg, np.ndarray)
    T_ct = camera_poses_of(T_bg, scene.X, scene.Y, scene.setup)
    if scene.sees is not None:
        ok = ok & scene.sees(T_ct)
    return ok, (T_cmd, T_bg, T_ct, q)
