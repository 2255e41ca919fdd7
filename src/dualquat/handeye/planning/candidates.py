"""Candidate robot poses for the planner: generated around the target or in the camera's view, or read from a file.

The generators draw the simulator's stations (:func:`dualquat.handeye.simulation.poses.look_at_cameras`,
:func:`~dualquat.handeye.simulation.poses.facing_targets`) around guesses of X and Y, in the
guesses' length unit, and keep drawing until `n` poses pass the optional checks:
the :class:`~.visibility.Visibility` of the board, and a reach (the distance of the
flange from the base origin).  They return ``T_base_gripper`` ``(n, 4, 4)``.

- eye-in-hand (:func:`around_target`): the camera looks at the board's centre from a
  spherical cap above its visible face (a distance range, a cone of view directions
  about the face's normal, a roll range about the line of sight), and the gripper
  pose follows, ``T_base_gripper = T_base_camera X⁻¹``.
- eye-to-hand (:func:`in_camera_view`): the board's centre is drawn uniformly in the
  camera's view cone within a distance range, its visible face turned towards the
  camera within a tilt and roll range, and ``T_base_gripper = T_base_target Y⁻¹``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..._rigid import invert_rigid
from ...errors import DualQuatError
from ..simulation.scene import _tilt_roll, facing_targets, look_at_cameras
from ._checks import check_count, check_distance_range, check_number, check_range, check_transform
from .visibility import FACES, Visibility

__all__ = ["around_target", "in_camera_view", "read_candidates"]

Array = NDArray[np.float64]

#: Give up after drawing this many poses per requested candidate.
DRAWS_PER_CANDIDATE = 200
#: Rotation that turns the target's -z face up: a half turn about its x axis.
_FLIP = np.diag([1.0, -1.0, -1.0])


def _check_face(face: str) -> str:
    if face not in FACES[:2]:
        raise DualQuatError(f"Expected `face` to be '+z' or '-z', got {face!r}.")
    return face


def _aim(aim: Any, visibility: Visibility | None) -> Array:
    if aim is None:
        return np.zeros(3) if visibility is None else visibility.board_centre
    arr = np.asarray(aim, dtype=np.float64)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise DualQuatError(f"Expected `aim` to be a finite point (x, y, z) in the target frame, got {aim!r}.")
    return arr


@dataclass(frozen=True)
class _Common:
    """The arguments both generators share, checked."""

    n: int
    distance: tuple[float, float]
    roll: tuple[float, float]
    flip: Array  # the half turn about x that puts the -z face up, or the identity
    aim: Array  # in the target frame
    reach: tuple[float, float] | None
    rng: np.random.Generator


def _common(
    n: Any, distance: Any, roll_deg: Any, face: str, aim: Any, visibility: Visibility | None, reach: Any, seed: Any
) -> _Common:
    dist = check_distance_range(distance, "distance")
    if not math.isfinite(dist[1]):
        raise DualQuatError(f"Expected `distance` to be a finite range, got {distance!r}.")
    return _Common(
        n=check_count(n, "n", 1),
        distance=dist,
        roll=check_range(roll_deg, "roll_deg", -180.0, 180.0),
        flip=np.eye(3) if _check_face(face) == "+z" else _FLIP,
        aim=_aim(aim, visibility),
        reach=None if reach is None else check_distance_range(reach, "reach"),
        rng=np.random.default_rng(seed),
    )


def _keep(
    T_base_gripper: Array, T_camera_target: Array, visibility: Visibility | None, reach: tuple[float, float] | None
) -> NDArray[np.bool_]:
    ok = np.ones(len(T_base_gripper), dtype=bool)
    if visibility is not None:
        ok &= visibility.visible(T_camera_target)
    if reach is not None:
        r = np.linalg.norm(T_base_gripper[:, :3, 3], axis=1)
        ok &= (r >= reach[0]) & (r <= reach[1])
    return ok


def _draw(make: Any, n: int, what: str) -> Array:
    """Call ``make(m) -> (T_base_gripper, kept mask)`` until `n` poses are kept."""
    kept: list[Array] = []
    count, drawn = 0, 0
    while count < n:
        if drawn >= DRAWS_PER_CANDIDATE * n:
            raise DualQuatError(
                f"Only {count} of {drawn} drawn {what} poses passed the visibility and reach checks, "
                f"{n} were asked for: widen the ranges, or check the guesses and the visibility limits."
            )
        m = max(256, 2 * (n - count))
        drawn += m
        T, ok = make(m)
        kept.append(T[ok][: n - count])
        count += int(ok.sum())
    return np.concatenate(kept)[:n]


def around_target(
    T_base_target: Any,
    T_gripper_camera: Any,
    n: int,
    *,
    distance: tuple[float, float],
    cone_deg: tuple[float, float] = (0.0, 45.0),
    roll_deg: tuple[float, float] = (-45.0, 45.0),
    pointing_deg: float = 5.0,
    face: str = "+z",
    aim: Any = None,
    visibility: Visibility | None = None,
    reach: tuple[float, float] | None = None,
    seed: int | None = 0,
) -> Array:
    """Eye-in-hand candidates: gripper poses whose camera looks at the board from a spherical cap.

    Parameters
    ----------
    T_base_target : array_like, shape (4, 4)
        The target's pose in the base frame (a guess of Y).
    T_gripper_camera : array_like, shape (4, 4)
        The camera's pose in the gripper frame (a guess of X).
    n : int
        How many candidates to return (>= 1).
    distance : (float, float)
        Range of the camera's distance from the aim point, in the poses' length unit.
    cone_deg : (float, float), default (0, 45)
        Range of the angle between the view direction (aim point to camera) and the
        visible face's normal, degrees, within [0, 80].
    roll_deg : (float, float), default (-45, 45)
        Range of the roll about the line of sight: the angle of the image x axis from
        the target's x axis (projected onto the image plane), degrees.
    pointing_deg : float, default 5
        The optical axis misses the aim point by up to this angle, degrees.
    face : {"+z", "-z"}, default "+z"
        The side of the board the camera looks at (see :mod:`.visibility`).
    aim : array_like, shape (3,), optional
        The point looked at, in the target frame; by default the board's centre of
        `visibility`, else the target's origin.
    visibility : Visibility, optional
        Keep only poses where the board is in view.
    reach : (float, float), optional
        Keep only poses whose flange is this far from the base origin.
    seed : int or None, default 0
        Seed of the draws.

    Returns
    -------
    ndarray, shape (n, 4, 4)
        ``T_base_gripper`` candidates.
    """
    Y = check_transform(T_base_target, "T_base_target")
    X = check_transform(T_gripper_camera, "T_gripper_camera")
    c = _common(n, distance, roll_deg, face, aim, visibility, reach, seed)
    cone = check_range(cone_deg, "cone_deg", 0.0, 80.0)
    pointing = check_number(pointing_deg, "pointing_deg", 0.0, 45.0)
    frame = Y[:3, :3] @ c.flip
    aim_base = Y[:3, :3] @ c.aim + Y[:3, 3]
    X_inv = invert_rigid(X)

    def make(m: int) -> tuple[Array, NDArray[np.bool_]]:
        T_bc = look_at_cameras(
            c.rng, m, aim_base, frame, distance=c.distance, polar_deg=cone, pointing_deg=pointing, roll_deg=c.roll
        )
        T_bg = T_bc @ X_inv
        return T_bg, _keep(T_bg, invert_rigid(T_bc) @ Y, visibility, c.reach)

    return _draw(make, c.n, "eye-in-hand")


def in_camera_view(
    T_base_camera: Any,
    T_gripper_target: Any,
    n: int,
    *,
    distance: tuple[float, float],
    half_angle_deg: float = 20.0,
    tilt_deg: float = 40.0,
    roll_deg: tuple[float, float] = (-45.0, 45.0),
    face: str = "+z",
    aim: Any = None,
    visibility: Visibility | None = None,
    reach: tuple[float, float] | None = None,
    seed: int | None = 0,
) -> Array:
    """Eye-to-hand candidates: gripper poses that show the board to the fixed camera.

    Parameters
    ----------
    T_base_camera : array_like, shape (4, 4)
        The camera's pose in the base frame (a guess of X).
    T_gripper_target : array_like, shape (4, 4)
        The target's pose in the gripper frame (a guess of Y).
    n : int
        How many candidates to return (>= 1).
    distance : (float, float)
        Range of the distance from the camera to the aim point, in the poses' unit.
    half_angle_deg : float, default 20
        The aim point is uniform in the cone of this half angle about the optical axis
        (degrees, at most 80); `visibility` then drops what leaves the image.
    tilt_deg : float, default 40
        The visible face's normal is within this angle of the line of sight to the
        camera (uniform on that cap), degrees.
    roll_deg : (float, float), default (-45, 45)
        Range of the target's roll about the line of sight: the angle of its x axis
        from the camera's image x axis (projected), degrees.
    face, aim, visibility, reach, seed
        As for :func:`around_target`.

    Returns
    -------
    ndarray, shape (n, 4, 4)
        ``T_base_gripper`` candidates.
    """
    X = check_transform(T_base_camera, "T_base_camera")
    Y = check_transform(T_gripper_target, "T_gripper_target")
    c = _common(n, distance, roll_deg, face, aim, visibility, reach, seed)
    half = check_number(half_angle_deg, "half_angle_deg", 0.0, 80.0)
    tilt = check_number(tilt_deg, "tilt_deg", 0.0, 80.0)
    X_inv, Y_inv = invert_rigid(X), invert_rigid(Y)

    def make(m: int) -> tuple[Array, NDArray[np.bool_]]:
        # Aim points uniform (in solid angle) in the view cone, uniform in distance.
        directions = _tilt_roll(c.rng, m, half, (0.0, 0.0))[:, :, 2] @ X[:3, :3].T
        centres = X[:3, 3] + c.rng.uniform(*c.distance, size=m)[:, None] * directions
        T_bt = facing_targets(c.rng, centres, -directions, X[:3, 0], tilt_deg=tilt, roll_deg=c.roll)
        T_bt[:, :3, :3] = T_bt[:, :3, :3] @ c.flip
        T_bt[:, :3, 3] = centres - T_bt[:, :3, :3] @ c.aim
        T_bg = T_bt @ Y_inv
        return T_bg, _keep(T_bg, X_inv @ T_bt, visibility, c.reach)

    return _draw(make, c.n, "eye-to-hand")


def read_candidates(
    path: str | os.PathLike[str], format: str = "auto", *, unit: str = "m", invert: bool = False
) -> Array:
    """Candidate ``T_base_gripper`` poses ``(N, 4, 4)`` from a pose file (see :func:`dualquat.io.read_poses`).

    `unit` is the file's length unit (``"m"`` or ``"mm"``); ``invert=True`` for a file
    of ``T_gripper_base``.
    """
    from ...io import read_poses
    from ...io.series import unit_factor

    unit_factor(unit, unit)  # the one wording for a bad unit
    return np.array(read_poses(path, format, unit=unit, invert=invert).poses, dtype=np.float64)  # type: ignore[arg-type]
