"""Simulated robots whose motions turn about one axis, or nearly: SCARA arms and narrow cones of axes.

- :func:`scara_stations`: the flange poses of a four-axis SCARA arm (two revolute joints
  about the vertical, a vertical prismatic joint, a revolute wrist about the vertical):
  every rotation between stations is about the base's z axis, so the translation of X
  along that axis cannot be determined (HALCON's documented case);
- :func:`cone_stations`: flange poses whose rotations between stations are about axes
  within a narrow cone (half-angle a few degrees) around one direction: a
  near-degenerate set, where part of X is poorly determined.

Both return true ``T_base_gripper`` stations; :func:`simulate_planar` measures them
through :func:`dualquat.handeye.simulate` (``stations=``) with noise, X and Y of either setup.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import DualQuatError
from ..setups import check_setup
from ._geometry import rotations, transforms
from .poses import SimulatedPoses, simulate

__all__ = ["cone_stations", "scara_stations", "simulate_planar"]

Array = NDArray[np.float64]

#: Link lengths of the simulated SCARA arm (metres) and its flange height range.
SCARA_LINKS = (0.40, 0.30)
SCARA_HEIGHT = (0.20, 0.45)


def scara_stations(rng: np.random.Generator, n: int) -> Array:
    """n flange poses ``(n, 4, 4)`` of a SCARA arm: joints 1, 2 and 4 about the vertical, joint 3 vertical.

    The flange points down (its z axis is the base's -z), so every rotation between two
    stations is about the flange's z axis and the base's z axis.
    """
    a1, a2 = SCARA_LINKS
    q1 = rng.uniform(-1.2, 1.2, n)
    q2 = rng.uniform(0.4, 2.0, n) * rng.choice([-1.0, 1.0], n)
    q4 = rng.uniform(-math.pi, math.pi, n)
    z = rng.uniform(*SCARA_HEIGHT, n)
    t = np.stack([a1 * np.cos(q1) + a2 * np.cos(q1 + q2), a1 * np.sin(q1) + a2 * np.sin(q1 + q2), z], axis=-1)
    down = rotations(np.array([math.pi, 0.0, 0.0]))
    R = rotations((q1 + q2 + q4)[:, None] * np.array([0.0, 0.0, 1.0])) @ down
    return transforms(R, t)


def cone_stations(rng: np.random.Generator, n: int, half_angle_deg: float) -> Array:
    """n flange poses ``(n, 4, 4)`` whose relative rotations turn about axes within a cone of `half_angle_deg`.

    Each station is a rotation of a downward-pointing flange about an axis drawn uniformly
    in the cone around the base's z axis, by up to 180 degrees, and a position in a
    0.4 m x 0.4 m x 0.25 m box in front of the robot.
    """
    cos_max = math.cos(math.radians(half_angle_deg))
    tilt = np.arccos(1.0 - rng.uniform(size=n) * (1.0 - cos_max))
    azimuth = rng.uniform(0.0, 2 * math.pi, n)
    axis = np.stack([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), np.cos(tilt)], axis=-1)
    angle = rng.uniform(-math.pi, math.pi, n)
    down = rotations(np.array([math.pi, 0.0, 0.0]))
    R = rotations(axis * angle[:, None]) @ down
    t = np.stack([rng.uniform(0.35, 0.75, n), rng.uniform(-0.2, 0.2, n), rng.uniform(0.2, 0.45, n)], axis=-1)
    return transforms(R, t)


def _frames(setup: str) -> tuple[Array, Array]:
    """X and Y of a planar scene: a camera looking down near the flange, or down at the workspace."""
    if setup == "eye-in-hand":
        X = transforms(rotations(np.array([0.15, -0.1, 0.6])), np.array([0.06, -0.03, 0.08]))  # T_gripper_camera
        Y = transforms(rotations(np.array([0.0, 0.0, 0.4])), np.array([0.55, 0.05, -0.05]))  # T_base_target
        return X, Y
    X = transforms(rotations(np.array([math.pi - 0.2, 0.1, 0.3])), np.array([0.5, 0.1, 1.4]))  # T_base_camera
    Y = transforms(rotations(np.array([math.pi, 0.0, 0.5])), np.array([0.03, 0.02, 0.12]))  # T_gripper_target
    return X, Y


def simulate_planar(
    setup: str,
    n_poses: int = 20,
    *,
    kind: str = "scara",
    half_angle_deg: float = 5.0,
    seed: int = 0,
    **options: Any,
) -> SimulatedPoses:
    """A scene whose motions turn about one axis (``kind="scara"``) or a narrow cone of axes (``"cone"``).

    Parameters
    ----------
    setup : {"eye-in-hand", "eye-to-hand"}
    n_poses : int
    kind : {"scara", "cone"}
        The stations: :func:`scara_stations` or :func:`cone_stations`.
    half_angle_deg : float
        The cone's half-angle (``kind="cone"``), degrees, in (0, 90].
    seed : int
        Seed of the stations and of the measurement.
    **options
        Passed on to :func:`dualquat.handeye.simulate` (``robot_noise``, ``camera_noise``,
        ``outlier_fraction``, ...); X and Y are this module's unless given.

    Returns
    -------
    SimulatedPoses
        The truth and the measured poses; with ``kind="scara"`` the translations of X and
        Y along the vertical trade off exactly and only the rest is determined.
    """
    check_setup(setup)
    if kind not in ("scara", "cone"):
        raise DualQuatError(f"Expected `kind` to be 'scara' or 'cone', got {kind!r}.")
    if not (isinstance(half_angle_deg, int | float) and 0.0 < half_angle_deg <= 90.0):
        raise DualQuatError(f"Expected `half_angle_deg` to be in (0, 90], got {half_angle_deg!r}.")
    rng = np.random.default_rng(seed)
    stations = scara_stations(rng, n_poses) if kind == "scara" else cone_stations(rng, n_poses, half_angle_deg)
    X, Y = _frames(setup)
    options.setdefault("X", X)
    options.setdefault("Y", Y)
    return simulate(setup, n_poses, stations=stations, seed=seed, **options)
