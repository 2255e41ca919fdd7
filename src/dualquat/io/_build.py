"""Checked construction of ``(N, 4, 4)`` poses from the columns a file holds, and the reader options.

A reader hands over positions with quaternions, rotation vectors or matrices,
and a ``locate(i)`` that says where pose i is in the file; anything that is not a
rigid transform becomes a :class:`~dualquat.errors.PoseFileError` naming that place.
The checks are dualquat's own (:func:`dualquat._validation.check_defect` with the
library's kernels and :data:`~dualquat._validation.UNIT_TOL`).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .. import quaternion as quat
from .._rigid import invert_rigid
from .._validation import UNIT_TOL, check_defect, first_bad_index
from ..errors import DualQuatError, NotRotationError, NotUnitError, PoseFileError
from .series import PoseSeries, Unit, _scale, unit_factor

__all__ = [
    "Locate",
    "at_lines",
    "check_options",
    "check_pairs",
    "finish",
    "poses_from_matrices",
    "poses_from_quaternions",
    "poses_from_rotvecs",
]

Array = NDArray[np.float64]
PathLike = str | os.PathLike[str]

#: ``locate(i) -> (line or None, prefix)``: where pose i is, as a line number and/or
#: a prefix of the problem text (e.g. ``"[3]: "`` for the fourth element of a JSON list).
Locate = Callable[[int], tuple[int | None, str]]


def at_lines(lines: Any) -> Locate:
    """A :data:`Locate` for text tables: pose i is on line ``lines[i]``."""
    return lambda i: (int(lines[i]), "")


def _nums(values: Any) -> str:
    return ", ".join(repr(float(v)) for v in values)


def _first_bad(defect: Array, tol: float) -> int:
    return first_bad_index(~(np.asarray(defect) <= tol))[0]


def poses_from_quaternions(path: PathLike, positions: Array, q_wxyz: Array, locate: Locate, tol: float) -> Array:
    """Poses from ``(N, 3)`` positions and ``(N, 4)`` quaternions ``(w, x, y, z)``.

    A quaternion within `tol` of unit (``| |q|^2 - 1 | <= tol``) is normalized; a
    zero one, or one further off, is an error (never read as the identity).
    """
    q = np.asarray(q_wxyz, dtype=np.float64)
    try:
        check_defect(q, _core.qunitdefect, "q", 1, tol, "a unit quaternion", NotUnitError)
    except DualQuatError as exc:
        i = _first_bad(_core.qunitdefect(q), tol)
        line, at = locate(i)
        if not np.any(q[i]):
            problem = "quaternion (qw, qx, qy, qz) has zero norm (not read as the identity)"
        else:
            d = float(_core.qunitdefect(q[i]))
            problem = (
                f"quaternion (qw, qx, qy, qz) = ({_nums(q[i])}) is not unit: "
                f"| |q|^2 - 1 | = {d:.3g} exceeds the tolerance {tol:g}"
            )
        raise PoseFileError(path, line, at + problem) from exc
    q = q / np.sqrt(np.einsum("ni,ni->n", q, q))[:, None]
    out = np.zeros((len(q), 4, 4))
    out[:, :3, :3] = quat.as_matrix(q)
    out[:, :3, 3] = positions
    out[:, 3, 3] = 1.0
    return out


def poses_from_rotvecs(positions: Array, rotvecs: Array) -> Array:
    """Poses from ``(N, 3)`` positions and ``(N, 3)`` rotation vectors (axis times angle, radians)."""
    out = np.zeros((len(positions), 4, 4))
    out[:, :3, :3] = quat.as_matrix(quat.from_rotvec(np.asarray(rotvecs, dtype=np.float64)))
    out[:, :3, 3] = positions
    out[:, 3, 3] = 1.0
    return out


def poses_from_matrices(path: PathLike, matrices: Array, locate: Locate, tol: float) -> Array:
    """Poses from ``(N, 4, 4)`` or ``(N, 3, 4)`` matrices ``[R t]``, checked to be rigid within `tol`.

    A rotation block within :data:`~dualquat._validation.UNIT_TOL` is kept as written;
    one accepted only under a looser `tol` is replaced by the nearest rotation (the
    polar factor ``U V^T`` of its SVD).  The bottom row, once checked, is set to
    exactly ``(0, 0, 0, 1)``.
    """
    m = np.asarray(matrices, dtype=np.float64)
    if m.shape[1] == 3:
        full = np.zeros((len(m), 4, 4))
        full[:, :3] = m
        full[:, 3, 3] = 1.0
        m = full
    try:
        check_defect(m, _core.rigiddefect, "T", 2, tol, "a rigid transform", NotRotationError)
    except DualQuatError as exc:
        i = _first_bad(_core.rigiddefect(m), tol)
        line, at = locate(i)
        bottom = m[i, 3]
        if np.max(np.abs(bottom - (0.0, 0.0, 0.0, 1.0))) > tol:
            problem = f"not a rigid transform: the bottom row is ({_nums(bottom)}), not (0, 0, 0, 1)"
        else:
            r = m[i, :3, :3]
            det = float(np.linalg.det(r))
            orth = float(np.max(np.abs(r.T @ r - np.eye(3))))
            kind = "a reflection" if det < 0 else "not a rotation"
            problem = f"the 3 x 3 block is {kind}: det = {det:.6g}, max|R^T R - I| = {orth:.3g} (tolerance {tol:g})"
        raise PoseFileError(path, line, at + problem) from exc
    m = m.copy()
    m[:, 3] = (0.0, 0.0, 0.0, 1.0)
    loose = ~(_core.rigiddefect(m) <= UNIT_TOL)
    if loose.any():
        # Accepted only under the looser `tol` the caller asked for: the nearest rotation (polar factor).
        u, _, vt = np.linalg.svd(m[loose, :3, :3])
        m[loose, :3, :3] = u @ vt
    return m


def check_options(unit: str, to_unit: str | None) -> Unit:
    """Check a reader's `unit` and `to_unit` options (DualQuatError if unknown); the unit of the series it returns."""
    out = unit if to_unit is None else to_unit
    unit_factor(unit, out)
    return out  # type: ignore[return-value]


def finish(
    path: PathLike,
    poses: Array,
    times: Array | None,
    format: str,
    unit: str,
    to_unit: str | None,
    invert: bool,
) -> PoseSeries:
    """The :class:`PoseSeries` of checked poses: converted from `unit` to `to_unit`, inverted if asked.

    Inversion and the change of unit commute, so their order does not matter.
    """
    out_unit = check_options(unit, to_unit)
    if len(poses) == 0:
        raise PoseFileError(path, None, "no poses in the file")
    poses = _scale(poses, unit, out_unit)
    if invert:
        poses = invert_rigid(poses)
    return PoseSeries(poses=poses, times=times, source=os.fspath(path), format=format, unit=out_unit)


def check_pairs(path: PathLike, robot: PoseSeries, camera: PoseSeries) -> None:
    """Raise PoseFileError unless the two sides of a pair file have the same count and unit."""
    if len(robot) != len(camera):
        raise PoseFileError(
            path,
            None,
            f"the robot side has {len(robot)} poses but the camera side has {len(camera)}; pairs need the same count",
        )
    if robot.unit != camera.unit:
        raise PoseFileError(path, None, f"the robot side is in {robot.unit} but the camera side in {camera.unit}")
