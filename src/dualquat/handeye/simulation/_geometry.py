"""Small helpers of the simulators on plain arrays: rotations, transforms, body-frame noise."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ... import quaternion as quat

__all__ = ["perturb", "rotations", "transforms"]

Array = NDArray[np.float64]


def rotations(rotvec: Array) -> Array:
    """Rotation matrices ``expm([rotvec]x)`` ``(..., 3, 3)`` of ``(..., 3)`` rotation vectors."""
    return np.asarray(quat.as_matrix(quat.from_rotvec(rotvec)), dtype=np.float64)


def transforms(R: Array, t: Array) -> Array:
    """``(..., 4, 4)`` homogeneous transforms ``[R t; 0 1]``."""
    T = np.zeros((*R.shape[:-2], 4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def perturb(T: Array, rotvec: Array, dt: Array) -> Array:
    """``[R t; 0 1] -> [R expm([rotvec]x), t + dt; 0 1]``: the noise model's perturbation (body frame)."""
    out = np.array(T)
    out[..., :3, :3] = T[..., :3, :3] @ rotations(rotvec)
    out[..., :3, 3] = T[..., :3, 3] + dt
    return out
