"""The :class:`PoseSeries`: what every reader returns and every writer takes."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _core
from .._repair import Repairs
from .._rigid import invert_rigid
from .._validation import UNIT_TOL, check_defect, check_finite
from ..errors import DualQuatError, NotRotationError, ShapeError

__all__ = ["UNITS", "PoseSeries", "Unit", "unit_factor"]

Unit = Literal["m", "mm"]

#: The length units a pose file may be read in or written in.
UNITS: tuple[Unit, ...] = ("m", "mm")

Array = NDArray[np.float64]


def unit_factor(unit: str, to_unit: str) -> float:
    """The factor that converts lengths in `unit` to lengths in `to_unit` (``"m"`` or ``"mm"``).

    Raises
    ------
    DualQuatError
        If either unit is not one of :data:`UNITS` (a ValueError).
    """
    for name, value in (("unit", unit), ("to_unit", to_unit)):
        if value not in UNITS:
            raise DualQuatError(f"Expected `{name}` to be 'm' or 'mm', got {value!r}.")
    if unit == to_unit:
        return 1.0
    return 1000.0 if unit == "m" else 1e-3


def _scale(poses: Array, unit: str, to_unit: str) -> Array:
    out = np.array(poses, dtype=np.float64)
    if unit != to_unit:
        # Divide rather than multiply by 1e-3: mm -> m keeps every digit of "1.5 mm".
        out[:, :3, 3] = out[:, :3, 3] * 1000.0 if unit == "m" else out[:, :3, 3] / 1000.0
    return out


@dataclass(frozen=True, eq=False)
class PoseSeries:
    """A sequence of rigid transforms read from (or to be written to) a pose file.

    Parameters
    ----------
    poses : array_like, shape (N, 4, 4)
        Homogeneous rigid transforms ``[R t; 0 1]``, row-major, ``T_a_b`` (the pose
        of frame b in frame a).  Stored as a read-only float64 copy; every pose must
        be rigid within :data:`dualquat._validation.UNIT_TOL` (rotation block
        orthonormal with det +1, bottom row ``(0, 0, 0, 1)``).
    times : array_like, shape (N,), optional
        Timestamps in seconds (as written in the file), or None for files without
        a time column.  Stored read-only, in file order: see
        :func:`dualquat.io.sort_and_deduplicate`.
    source : str or None
        The file the poses were read from (None for poses made in memory).
    format : str
        The name of the file format (``"csv"``, ``"tum"``, ``"eth"``, ``"json"``,
        ``"moveit"``, ``"opencv-yaml"``, ``"camodocal"``) or ``"memory"``.
    unit : {"m", "mm"}
        The length unit of the translations held in `poses` (after any
        conversion the reader was asked for).
    repairs : Repairs or None
        What the reader did to the file's poses: how many rotation blocks were
        re-orthonormalised (or quaternions normalised) because the file printed them
        with a few digits, the largest defect and the limit used
        (:mod:`dualquat._repair`); None for poses made in memory.  It describes the
        file's poses and is kept as it is by :meth:`replace`, :meth:`select`,
        :meth:`to_unit` and :meth:`inverted`.

    Raises
    ------
    ShapeError
        If `poses` is not ``(N, 4, 4)`` or `times` not ``(N,)``.
    NonFiniteError, NotRotationError
        If a pose or a time holds NaN or inf, or a pose is not rigid.

    Notes
    -----
    Two series are equal only if they are the same object (``eq=False``): compare
    ``poses`` and ``times`` with numpy when a value comparison is meant.
    """

    poses: Array
    times: Array | None = None
    source: str | None = None
    format: str = "memory"
    unit: Unit = "m"
    repairs: Repairs | None = None

    def __post_init__(self) -> None:
        poses = np.array(self.poses, dtype=np.float64)
        if poses.ndim != 3 or poses.shape[1:] != (4, 4):
            raise ShapeError(f"Expected `poses` to have shape (N, 4, 4), got {poses.shape}.")
        check_finite(poses, "poses", 2)
        check_defect(poses, _core.rigiddefect, "poses", 2, UNIT_TOL, "a rigid transform", NotRotationError)
        poses.flags.writeable = False
        object.__setattr__(self, "poses", poses)
        if self.times is not None:
            times = np.array(self.times, dtype=np.float64)
            if times.shape != (len(poses),):
                raise ShapeError(f"Expected `times` to have shape ({len(poses)},), got {times.shape}.")
            check_finite(times, "times", 0)
            times.flags.writeable = False
            object.__setattr__(self, "times", times)
        if self.source is not None:
            object.__setattr__(self, "source", os.fspath(self.source))
        if self.unit not in UNITS:
            raise DualQuatError(f"Expected `unit` to be 'm' or 'mm', got {self.unit!r}.")
        if self.repairs is not None and not isinstance(self.repairs, Repairs):
            kind = type(self.repairs).__name__
            raise DualQuatError(f"Expected `repairs` to be a Repairs record or None, got {kind}.")

    def __len__(self) -> int:
        return len(self.poses)

    def __repr__(self) -> str:
        times = "no times" if self.times is None else f"times {float(self.times[0])!r} .. {float(self.times[-1])!r}"
        if len(self) == 0:
            times = "no times" if self.times is None else "times (empty)"
        repaired = f", {self.repairs}" if self.repairs is not None and self.repairs.any else ""
        return (
            f"PoseSeries({len(self)} poses, {times}, unit={self.unit!r}, format={self.format!r}, "
            f"source={self.source!r}{repaired})"
        )

    @property
    def rotations(self) -> Array:
        """The ``(N, 3, 3)`` rotation blocks (read-only views)."""
        return self.poses[:, :3, :3]

    @property
    def translations(self) -> Array:
        """The ``(N, 3)`` translations, in :attr:`unit` (read-only views)."""
        return self.poses[:, :3, 3]

    def replace(self, **changes: Any) -> PoseSeries:
        """A copy with some fields replaced (:func:`dataclasses.replace`), checked again."""
        return dataclasses.replace(self, **changes)

    def to_unit(self, unit: Unit) -> PoseSeries:
        """The same poses with translations in `unit` (``"m"`` or ``"mm"``)."""
        if unit not in UNITS:
            raise DualQuatError(f"Expected `unit` to be 'm' or 'mm', got {unit!r}.")
        return self.replace(poses=_scale(self.poses, self.unit, unit), unit=unit)

    def inverted(self) -> PoseSeries:
        """The inverse transforms ``T_b_a`` of the poses ``T_a_b`` (times and the rest kept)."""
        return self.replace(poses=invert_rigid(self.poses))

    def select(self, index: ArrayLike) -> PoseSeries:
        """The poses (and times) at `index`: an integer array, a boolean mask or a slice."""
        idx = index if isinstance(index, slice) else np.asarray(index)
        times = None if self.times is None else self.times[idx]
        return self.replace(poses=self.poses[idx], times=times)
