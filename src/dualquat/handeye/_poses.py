"""Input conversion for the hand-eye solvers: pose batches as unit dual quaternions, repairs recorded.

The entry points (``calibrate``, ``solve_axxb``, ``calibrate_paired``) accept poses as
files print them: a rotation block (or quaternion) within `tol` of a rotation is
replaced by the nearest one and counted (:mod:`dualquat._repair`); anything further off
is refused with the argument's name, the pose's index, its defect and the limit.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .._repair import INPUT_TOL, Repairs, check_bottom_rows, check_tolerance, repair_dual_quaternions, repair_rigid
from .._validation import UNIT_TOL, as_float_array, at_index, check_defect, check_finite, first_bad_index
from ..dual_quaternion import DualQuaternion
from ..errors import DualQuatError, NotRotationError, OutOfRangeError, PoseFileError, ShapeError
from ..io.series import PoseSeries

__all__ = ["MAX_TRANSLATION", "as_pose_dqs", "check_same_count", "checked_pose_dqs"]

Array = NDArray[np.float64]

#: The largest translation length the hand-eye solvers take, in any unit.  Far beyond
#: any physical set-up, and far inside the range where the refinement's squares and
#: fourth powers of lengths (noise variances, their products) stay finite.
MAX_TRANSLATION = 1e30


def checked_pose_dqs(poses: Any, name: str, tol: float = INPUT_TOL) -> tuple[Array, Repairs]:
    """Unit dual quaternions ``(N, 8)`` (float64) of N poses, and the record of the repairs made.

    Parameters
    ----------
    poses : (N, 4, 4) array_like, (N, 8) array_like, DualQuaternion of shape (N,) or PoseSeries
        Rigid transforms as matrices, unit dual quaternions, or a series read from a
        file (whose own repairs are included in the record).
    name : str
        The argument's name, for error messages.
    tol : float
        The largest defect accepted (see :mod:`dualquat._repair`), from 0 to 0.1.

    Raises
    ------
    ShapeError, NonFiniteError, NotRotationError, NotUnitError
        With the argument's name and the first bad pose's index.
    OutOfRangeError
        For a translation longer than :data:`MAX_TRANSLATION`.
    DualQuatError
        For a `tol` outside 0 .. 0.1.
    """
    limit = check_tolerance(tol)
    if isinstance(poses, PoseSeries):
        try:
            dqs, repairs = _checked(poses.poses, name, limit)
        except DualQuatError as exc:
            if poses.source is None:
                raise
            raise PoseFileError(poses.source, None, str(exc)) from None
        return dqs, repairs if poses.repairs is None else poses.repairs.then(repairs)
    return _checked(poses, name, limit)


def _checked(poses: Any, name: str, limit: float) -> tuple[Array, Repairs]:
    if isinstance(poses, DualQuaternion):
        arr = np.asarray(poses, dtype=np.float64)
    else:
        arr = as_float_array(poses, name).astype(np.float64, copy=False)
    if arr.ndim == 3 and arr.shape[1:] == (4, 4):
        check_finite(arr, name, 2)
        check_bottom_rows(arr, name, limit)
        check_defect(arr, _core.rigiddefect, name, 2, limit, "a rigid transform", NotRotationError)
        _check_lengths(arr[:, :3, 3], name)
        matrices, repairs = repair_rigid(arr, limit)
        return np.asarray(_core.mattodq(matrices), dtype=np.float64), repairs
    if arr.ndim == 2 and arr.shape[1] == 8:
        check_defect(arr, _core.dqunitdefect, name, 1, limit, "a unit dual quaternion")
        dqs, repairs = repair_dual_quaternions(arr, limit)
        _check_lengths(_core.dqtrans(dqs), name)
        return dqs, repairs
    raise ShapeError(f"Expected `{name}` to have shape (N, 4, 4) (or (N, 8) dual quaternions), got {arr.shape}.")


def as_pose_dqs(poses: Any, name: str, tol: float = UNIT_TOL) -> Array:
    """Unit dual quaternions ``(N, 8)`` of N poses: :func:`checked_pose_dqs` without the record.

    Strict by default (:data:`~dualquat._validation.UNIT_TOL`): a repair nobody records
    would be a silent one.  The entry points that record repairs use :func:`checked_pose_dqs`.
    """
    return checked_pose_dqs(poses, name, tol)[0]


def _check_lengths(translations: Array, name: str) -> None:
    size = np.max(np.abs(translations), axis=1, initial=0.0)
    big = ~(size <= MAX_TRANSLATION)
    if big.any():
        index = first_bad_index(big)
        raise OutOfRangeError(
            f"`{name}` has a translation component of {float(size[index]):.3g}{at_index(index)}, beyond the "
            f"{MAX_TRANSLATION:g} (in any length unit) that hand-eye calibration takes."
        )


def check_same_count(a: Array, b: Array, name_a: str, name_b: str) -> None:
    """Raise :class:`ShapeError` unless `a` and `b` hold the same number of poses."""
    if len(a) != len(b):
        raise ShapeError(f"`{name_a}` has {len(a)} poses but `{name_b}` has {len(b)}; they must be paired one to one.")
