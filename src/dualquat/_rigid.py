"""Small helpers on ``(..., 4, 4)`` rigid-transform matrices shared by the package's modules."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._repair import INPUT_TOL, check_bottom_rows, check_tolerance, repair_rigid
from ._validation import UNIT_TOL, as_float_array, check_core_shape, check_defect, check_finite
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


def dq_from_matrix(
    T: ArrayLike, name: str, tol: float | None = None, normalize: bool = False
) -> NDArray[np.floating[Any]]:
    """Unit dual quaternions ``(..., 8)`` (real part ``w >= 0``) of ``(..., 4, 4)`` rigid transforms.

    Raises :class:`~dualquat.errors.NotRotationError` naming `name` and the first bad
    index if a matrix is not a rigid transform within `tol` (NaN or inf:
    :class:`~dualquat.errors.NonFiniteError`).  `tol` defaults to
    :data:`~dualquat._validation.UNIT_TOL`, or with ``normalize=True`` to
    :data:`~dualquat._repair.INPUT_TOL`; with ``normalize=True`` each rotation block is
    first replaced by the nearest rotation (:func:`dualquat._repair.repair_rigid`).
    """
    limit = (INPUT_TOL if normalize else UNIT_TOL) if tol is None else tol
    if normalize:
        limit = check_tolerance(limit)
    arr = as_float_array(T, name)
    check_core_shape(arr, name, (4, 4))
    if normalize:
        check_finite(arr, name, 2)
        check_bottom_rows(arr.reshape(-1, 4, 4), name, limit)
    check_defect(arr, _core.rigiddefect, name, 2, limit, "a rigid transform", NotRotationError)
    if normalize:
        flat, _ = repair_rigid(np.asarray(arr, dtype=np.float64).reshape(-1, 4, 4), limit)
        arr = flat.reshape(arr.shape).astype(arr.dtype, copy=False)
    return _core.mattodq(arr)
