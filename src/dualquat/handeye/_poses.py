"""Input conversion for the hand-eye solvers: pose batches as unit dual quaternions."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .._rigid import dq_from_matrix
from .._validation import UNIT_TOL, as_float_array, check_defect
from ..dual_quaternion import DualQuaternion
from ..errors import ShapeError

__all__ = ["as_pose_dqs", "check_same_count"]

Array = NDArray[np.float64]


def as_pose_dqs(poses: Any, name: str, tol: float = UNIT_TOL) -> Array:
    """Unit dual quaternions ``(N, 8)`` (float64) of N poses.

    Parameters
    ----------
    poses : (N, 4, 4) array_like, (N, 8) array_like, or DualQuaternion of shape (N,)
        Rigid transforms as matrices, or unit dual quaternions.
    name : str
        The argument's name, for error messages.

    Raises
    ------
    ShapeError, NonFiniteError, NotRotationError, NotUnitError
        With the argument's name and the first bad pose's index.
    """
    if isinstance(poses, DualQuaternion):
        arr = np.asarray(poses, dtype=np.float64)
        kind = "dq"
    else:
        arr = as_float_array(poses, name).astype(np.float64, copy=False)
        kind = "matrix" if arr.ndim == 3 and arr.shape[1:] == (4, 4) else "dq"
    if kind == "matrix":
        return np.asarray(dq_from_matrix(arr, name, tol), dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 8:
        raise ShapeError(f"Expected `{name}` to have shape (N, 4, 4) (or (N, 8) dual quaternions), got {arr.shape}.")
    check_defect(arr, _core.dqunitdefect, name, 1, tol, "a unit dual quaternion")
    return _core.dqnormalize(arr)


def check_same_count(a: Array, b: Array, name_a: str, name_b: str) -> None:
    """Raise :class:`ShapeError` unless `a` and `b` hold the same number of poses."""
    if len(a) != len(b):
        raise ShapeError(f"`{name_a}` has {len(a)} poses but `{name_b}` has {len(b)}; they must be paired one to one.")
