"""``[v]x`` and ``Exp`` on batches of rotation vectors, for the Jacobians of the images package."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ... import quaternion as quat

__all__ = ["exp_so3", "skew"]

Array = NDArray[np.float64]


def skew(v: Array) -> Array:
    """``[v]x`` ``(..., 3, 3)`` of ``(..., 3)`` vectors: ``skew(a) @ b == cross(a, b)``."""
    S = np.zeros((*v.shape[:-1], 3, 3))
    S[..., 0, 1], S[..., 0, 2] = -v[..., 2], v[..., 1]
    S[..., 1, 0], S[..., 1, 2] = v[..., 2], -v[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -v[..., 1], v[..., 0]
    return S


def exp_so3(v: Array) -> Array:
    """Rotation matrices ``Exp([v]x)`` ``(..., 3, 3)`` of rotation vectors ``(..., 3)``."""
    return np.asarray(quat.as_matrix(quat.from_rotvec(v)), dtype=np.float64)
