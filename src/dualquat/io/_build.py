"""Checked construction of ``(N, 4, 4)`` poses from the columns a file holds, and the reader options.

A reader hands over positions with quaternions, rotation vectors or matrices,
and a ``locate(i)`` that says where pose i is in the file; anything that is not a
rigid transform becomes a :class:`~dualquat.errors.PoseFileError` naming that place
(chained to the error of dualquat's own check, :func:`dualquat._validation.check_defect`).
Rotation blocks and quaternions within the reader's `tol` of a rotation (files print
them with a few digits) are repaired and counted by :mod:`dualquat._repair`, the one
mechanism of every boundary; each builder returns the poses with that
:class:`~dualquat._repair.Repairs` record, which :func:`finish` puts in the
:class:`PoseSeries`.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .. import quaternion as quat
from .._repair import (
    MAX_INPUT_TOL,
    Repairs,
    bottom_row_defects,
    check_bottom_rows,
    check_tolerance,
    repair_quaternions,
    repair_rigid,
)
from .._rigid import invert_rigid
from .._validation import MAX_ANGLE, UNIT_TOL, check_defect, first_bad_index, safe_norm
from ..errors import DualQuatError, NotRotationError, NotUnitError, PoseFileError
from .series import PoseSeries, Unit, _scale, unit_factor

__all__ = [
    "Built",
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


def _quiet() -> np.errstate:
    """Overflow and invalid-value warnings off, where the result is checked and reported instead."""
    return np.errstate(over="ignore", invalid="ignore")


#: What a builder returns: the ``(N, 4, 4)`` poses and the record of their repairs.
Built = tuple[Array, Repairs]


def at_lines(lines: Any) -> Locate:
    """A :data:`Locate` for text tables: pose i is on line ``lines[i]``."""
    return lambda i: (int(lines[i]), "")


def _nums(values: Any) -> str:
    return ", ".join(repr(float(v)) for v in values)


def _first_bad(defect: Array, tol: float) -> int:
    return first_bad_index(~(np.asarray(defect) <= tol))[0]


def _looser(defect: float) -> str:
    """The hint for a defect a looser tolerance would accept."""
    return "; a looser tol= (--tolerance) accepts it" if defect <= MAX_INPUT_TOL else ""


def _assemble(positions: Array, rotations: NDArray[Any]) -> Array:
    out = np.zeros((len(rotations), 4, 4))
    out[:, :3, :3] = rotations
    out[:, :3, 3] = positions
    out[:, 3, 3] = 1.0
    return out


def poses_from_quaternions(path: PathLike, positions: Array, q_wxyz: Array, locate: Locate, tol: float) -> Built:
    """Poses from ``(N, 3)`` positions and ``(N, 4)`` quaternions ``(w, x, y, z)``.

    A quaternion within `tol` of unit (``| |q|^2 - 1 | <= tol``) is normalized (and
    counted when its defect is beyond rounding); a zero one, or one further off, is
    an error (never read as the identity).
    """
    q = np.asarray(q_wxyz, dtype=np.float64)
    try:
        check_defect(q, _core.qunitdefect, "q", 1, tol, "a unit quaternion", NotUnitError)
    except DualQuatError as exc:
        with _quiet():  # components near the float64 limit: an inf defect
            defect = np.asarray(_core.qunitdefect(q))
        i = _first_bad(defect, tol)
        line, at = locate(i)
        if not np.any(q[i]):
            problem = "quaternion (qw, qx, qy, qz) has zero norm (not read as the identity)"
        else:
            d = float(defect[i])
            problem = (
                f"quaternion (qw, qx, qy, qz) = ({_nums(q[i])}) is not unit: "
                f"| |q|^2 - 1 | = {d:.3g} exceeds the tolerance {tol:g}{_looser(d)}"
            )
        raise PoseFileError(path, line, at + problem) from exc
    q, repairs = repair_quaternions(q, tol)
    return _assemble(positions, quat.as_matrix(q)), repairs


def poses_from_rotvecs(path: PathLike, positions: Array, rotvecs: Array, locate: Locate, tol: float) -> Built:
    """Poses from ``(N, 3)`` positions and ``(N, 3)`` rotation vectors (axis times angle, radians).

    A rotation vector is always a rotation (nothing to repair); one whose angle exceeds
    :data:`~dualquat._validation.MAX_ANGLE` is an error.
    """
    v = np.asarray(rotvecs, dtype=np.float64)
    angles = safe_norm(v)
    if not (angles <= MAX_ANGLE).all():
        i = first_bad_index(~(angles <= MAX_ANGLE))[0]
        line, at = locate(i)
        raise PoseFileError(
            path,
            line,
            at + f"rotation vector (rx, ry, rz) = ({_nums(v[i])}) has an angle of {float(angles[i]):.3g} rad, "
            f"beyond {MAX_ANGLE:g} rad (float64 rounding of such an angle decides the rotation)",
        )
    return _assemble(positions, quat.as_matrix(quat.from_rotvec(v))), Repairs.none(len(v), tol)


def poses_from_matrices(path: PathLike, matrices: Array, locate: Locate, tol: float) -> Built:
    """Poses from ``(N, 4, 4)`` or ``(N, 3, 4)`` matrices ``[R t]``, checked to be rigid within `tol`.

    A rotation block with a defect beyond float rounding (but within `tol`) is
    replaced by the nearest rotation (the polar factor ``U V^T`` of its SVD) and
    counted; the bottom row, once checked, is set to exactly ``(0, 0, 0, 1)``.
    """
    m = np.asarray(matrices, dtype=np.float64)
    if m.shape[1] == 3:
        full = np.zeros((len(m), 4, 4))
        full[:, :3] = m
        full[:, 3, 3] = 1.0
        m = full
    try:
        check_bottom_rows(m, "T", tol)
        check_defect(m, _core.rigiddefect, "T", 2, tol, "a rigid transform", NotRotationError)
    except DualQuatError as exc:
        bottom_off = ~(bottom_row_defects(m) <= min(tol, UNIT_TOL))  # printing cannot move a bottom row
        with _quiet():  # entries near the float64 limit: an inf defect
            defect = np.asarray(_core.rigiddefect(m))
        i = int(np.flatnonzero(bottom_off | ~(defect <= tol))[0])
        line, at = locate(i)
        if bottom_off[i]:
            problem = f"not a rigid transform: the bottom row is ({_nums(m[i, 3])}), not (0, 0, 0, 1)"
        else:
            r = m[i, :3, :3]
            with _quiet():
                det = float(np.linalg.det(r))
                orth = float(np.max(np.abs(r.T @ r - np.eye(3))))
            kind = "a reflection" if det < 0 else "not a rotation"
            hint = "" if det < 0 else _looser(float(defect[i]))
            problem = (
                f"the 3 x 3 block is {kind}: det = {det:.6g}, max|R^T R - I| = {orth:.3g} (tolerance {tol:g}){hint}"
            )
        raise PoseFileError(path, line, at + problem) from exc
    return repair_rigid(m, tol)


def check_options(unit: str, to_unit: str | None, tol: float) -> Unit:
    """Check a reader's `unit`, `to_unit` and `tol` (DualQuatError if wrong); the unit of the series it returns."""
    out = unit if to_unit is None else to_unit
    unit_factor(unit, out)
    check_tolerance(tol)
    return out  # type: ignore[return-value]


def finish(
    path: PathLike,
    built: Built,
    times: Array | None,
    format: str,
    unit: str,
    to_unit: str | None,
    invert: bool,
    locate: Locate,
) -> PoseSeries:
    """The :class:`PoseSeries` of checked poses: converted from `unit` to `to_unit`, inverted if asked.

    Inversion and the change of unit commute, so their order does not matter.  A
    translation that either of them takes beyond float64 is an error naming its place.
    """
    poses, repairs = built
    out_unit = check_options(unit, to_unit, repairs.limit)
    if len(poses) == 0:
        raise PoseFileError(path, None, "no poses in the file (it is empty)")
    with _quiet():  # an overflow is reported below
        out = _scale(poses, unit, out_unit)
        if invert:
            out = invert_rigid(out)
    if not np.isfinite(out).all():
        i = int(np.flatnonzero(~np.isfinite(out).all(axis=(1, 2)))[0])
        line, at = locate(i)
        steps = ((f"converted from {unit} to {out_unit}", unit != out_unit), ("inverted", invert))
        what = " and ".join(w for w, on in steps if on)
        problem = f"the translation ({_nums(poses[i, :3, 3])}) overflows float64 when {what}"
        raise PoseFileError(path, line, at + problem)
    return PoseSeries(poses=out, times=times, source=os.fspath(path), format=format, unit=out_unit, repairs=repairs)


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
