"""Small helpers on ``(..., 4, 4)`` rigid-transform matrices shared by the package's modules."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["invert_rigid"]


def invert_rigid(T: NDArray[np.float64]) -> NDArray[np.float64]:
    """Inverse ``[Rᵀ, -Rᵀ t; 0 1]`` of rigid transforms ``(..., 4, 4)`` (exact, no general matrix inverse)."""
    out = np.zeros(np.shape(T))
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out
