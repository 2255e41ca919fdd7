"""Small helpers on ``(..., 4, 4)`` rigid-transform matrices shared by the package's modules."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._validation import as_float_array, check_core_shape, check_defect
from .errors import NotRotationError

__all__ = ["dq_from_matrix", "invert_rigid"]


def invert_rigid(T: NDArray[np.float64]) -> NDArray[np.float64]:
    """Inverse ``[Rᵀ, -Rᵀ t; 0 1]`` of rigid transforms ``(..., 4, 4)`` (exact, no general matrix inverse)."""
    out = np.zeros(np.shape(T))
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def dq_from_matrix(T: ArrayLike, name: str, tol: float) -> NDArray[np.floating[Any]]:
    """Unit dual quaternions ``(..., 8)`` (real part ``w >= 0``) of ``(..., 4, 4)`` rigid transforms.

    Raises :class:`~dualquat.errors.NotRotationError` naming `name` and the first bad
    index if a matrix is not a rigid transform within `tol` (NaN or inf:
    :class:`~dualquat.errors.NonFiniteError`).
    """
    arr = as_float_array(T, name)
    check_core_shape(arr, name, (4, 4))
    check_defect(arr, _core.rigiddefect, name, 2, tol, "a rigid transform", NotRotationError)
    return _core.mattodq(arr)
