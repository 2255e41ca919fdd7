"""Repairs at the boundaries: rotations and quaternions as files print them, projected and counted.

Robot controllers, vision packages and papers print rotation matrices and
quaternions with 4 to 6 significant digits, so what a file holds is a rotation off
by its rounding.  The boundaries of dualquat (every pose-file reader, the hand-eye
entry points, ``DualQuaternion.from_matrix(..., normalize=True)``) accept a rotation
block or a quaternion whose defect is within a limit, replace it by the nearest
rotation (the polar factor ``U Vᵀ`` of its SVD) or by ``q / |q|``, and record what they
did in a :class:`Repairs`.  The algebra itself stays strict
(:data:`dualquat._validation.UNIT_TOL`).

The defect is the one of :func:`dualquat._validation.check_defect`: for a matrix
``max(max|RᵀR - I|, |det R - 1|)`` (and, for 4 x 4, the distance of the bottom row
from ``(0, 0, 0, 1)``); for a quaternion ``| |q|² - 1 |``.

What printing can cause, and the default limit
-----------------------------------------------
An entry of a rotation matrix lies in [-1, 1]; printed with d significant digits
(``%.{d}g``, ``%.{d-1}e``) or d decimals (``%.{d}f``) it is off by at most
``ε = ½ 10⁻ᵈ``.  With ``|Δᵢⱼ| <= ε``:

- ``(R + Δ)ᵀ(R + Δ) - I = RᵀΔ + ΔᵀR + ΔᵀΔ`` and ``|(RᵀΔ)ᵢⱼ| <= ε Σₖ |Rₖᵢ| <= √3 ε``
  (a column of R is a unit vector), so ``max|RᵀR - I| <= 2√3 ε + 3ε² ≈ 3.5 ε``;
- ``det(R + Δ) - 1 = tr(RᵀΔ) + O(ε²)`` with ``|tr(RᵀΔ)| <= 3√3 ε ≈ 5.2 ε``;
- a quaternion: ``| |q + δ|² - 1 | <= 2 |q·δ| + |δ|² <= 2 ε |q|₁ + 4 ε² <= 4 ε + 4 ε²``
  (``|q|₁ <= 2`` for a unit q).

At 4 digits (ε = 5e-5) that is at most 1.7e-4, 2.6e-4 and 2.0e-4; at 6 digits 100
times less.  :data:`INPUT_TOL` = 1e-3 covers 4 digits with a margin of 4 (the shared
MoveIt and camodocal sets printed at 4 digits reach 1.4e-4).  It still refuses what
printing cannot explain: a scale s with ``|s² - 1| > 1e-3`` (0.05 % off), a shear of
more than 1e-3, and any reflection (``det R = -1``: defect 2).

The bottom row ``(0, 0, 0, 1)`` of a 4 x 4 matrix prints exactly, so printing cannot
explain a bottom row that is off: it is held to :data:`~dualquat._validation.UNIT_TOL`
whatever the limit (:func:`check_bottom_rows`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import _core
from ._validation import UNIT_TOL, at_index, first_bad_index
from .errors import DualQuatError, NotRotationError

__all__ = [
    "INPUT_TOL",
    "MAX_INPUT_TOL",
    "ROUNDING",
    "Repairs",
    "bottom_row_defects",
    "check_bottom_rows",
    "check_tolerance",
    "format_sci",
    "nearest_rotations",
    "repair_dual_quaternions",
    "repair_quaternions",
    "repair_rigid",
]

Array = NDArray[np.float64]

#: The default limit of the boundaries: rotation blocks and quaternions whose defect is
#: at most this are accepted and repaired (covers 4 significant digits, see the module
#: docstring).
INPUT_TOL = 1e-3

#: The loosest limit a caller may ask for: below 1, so that no reflection (defect 2) and
#: no matrix with ``det R <= 0.9`` can pass; beyond it the nearest rotation is a guess,
#: not the repair of a rounding.
MAX_INPUT_TOL = 0.1

#: A defect below this is float rounding (of arithmetic, or of a file written with 10 or
#: more digits), not printing: such a pose is not counted as repaired.
ROUNDING = 1e-9

RE_ORTHONORMALISED = "re-orthonormalised"
NORMALISED = "normalised"


def format_sci(x: float) -> str:
    """``3.1e-05``, ``1e-03``: two significant digits at most, exponent always shown."""
    return f"{x:.1e}".replace(".0e", "e")


@dataclass(frozen=True)
class Repairs:
    """What a boundary did to poses that were not exactly rigid transforms.

    Attributes
    ----------
    n_poses : int
        The poses checked.
    n_repaired : int
        How many of them had a defect above :data:`ROUNDING` (so beyond float
        rounding) and were replaced by the nearest rigid transform.
    max_defect : float
        The largest defect among the poses checked (0 when there were none): for
        matrices ``max(max|RᵀR - I|, |det R - 1|)``, for quaternions ``| |q|² - 1 |``.
    limit : float
        The tolerance used: poses with a larger defect are refused, not repaired.
    action : {"re-orthonormalised", "normalised"}
        What a repair was: a rotation block replaced by the nearest rotation (its
        polar factor), or a (dual) quaternion divided by its norm.
    """

    n_poses: int
    n_repaired: int
    max_defect: float
    limit: float
    action: str = RE_ORTHONORMALISED

    @classmethod
    def none(cls, n_poses: int, limit: float, action: str = RE_ORTHONORMALISED) -> Repairs:
        """The record of `n_poses` poses that needed no repair (rotation vectors, exact poses)."""
        return cls(n_poses, 0, 0.0, limit, action)

    @property
    def any(self) -> bool:
        """Whether a pose was repaired."""
        return self.n_repaired > 0

    def then(self, later: Repairs) -> Repairs:
        """The record of the same poses checked again at a later boundary (e.g. a file, then ``calibrate``).

        A pose repaired once is exactly rigid afterwards, so the two counts add up
        (at most the number of poses); the largest defect and the loosest limit are kept.
        """
        n = max(self.n_poses, later.n_poses)
        if not later.any:
            action = self.action
        elif not self.any or self.action == later.action:
            action = later.action
        else:
            action = f"{RE_ORTHONORMALISED} or {NORMALISED}"
        return Repairs(
            n_poses=n,
            n_repaired=min(n, self.n_repaired + later.n_repaired),
            max_defect=max(self.max_defect, later.max_defect),
            limit=max(self.limit, later.limit),
            action=action,
        )

    def __str__(self) -> str:
        return (
            f"{self.action} {self.n_repaired} of {self.n_poses} poses "
            f"(largest defect {format_sci(self.max_defect)}, limit {format_sci(self.limit)})"
        )

    def as_dict(self) -> dict[str, Any]:
        """The record as plain values (for result files)."""
        return {
            "poses": self.n_poses,
            "repaired": self.n_repaired,
            "action": self.action,
            "largest_defect": self.max_defect,
            "limit": self.limit,
        }


def check_tolerance(tol: Any, name: str = "tol") -> float:
    """`tol` as a float in ``[0, MAX_INPUT_TOL]``; :class:`DualQuatError` naming `name` otherwise."""
    try:
        value = float(tol)
    except (TypeError, ValueError, OverflowError):
        value = math.nan
    if isinstance(tol, bool) or not 0 <= value <= MAX_INPUT_TOL:
        raise DualQuatError(
            f"Expected `{name}` to be a number from 0 to {MAX_INPUT_TOL:g} (the largest rotation defect "
            f"to accept and repair; default {INPUT_TOL:g}), got {tol!r}."
        )
    return value


def bottom_row_defects(T: NDArray[Any]) -> Array:
    """``max|T[3] - (0, 0, 0, 1)|`` of ``(..., 4, 4)`` matrices, shape ``(...)``."""
    return np.max(np.abs(np.asarray(T)[..., 3, :] - (0.0, 0.0, 0.0, 1.0)), axis=-1)


def check_bottom_rows(T: NDArray[Any], name: str, limit: float) -> None:
    """Raise :class:`NotRotationError` naming the first ``(N, 4, 4)`` matrix whose bottom row is off.

    The bound is ``min(limit, UNIT_TOL)``: printing cannot move a bottom row.
    """
    bound = min(limit, UNIT_TOL)
    defect = bottom_row_defects(T)
    bad = ~(defect <= bound)
    if bad.any():
        index = first_bad_index(bad)
        row = ", ".join(f"{float(v):.6g}" for v in np.asarray(T)[index][3])
        raise NotRotationError(
            f"`{name}` is not a rigid transform{at_index(index)}: its bottom row is ({row}), not (0, 0, 0, 1) "
            f"(off by {float(defect[index]):.3g}, tolerance {bound:g})."
        )


def nearest_rotations(R: Array) -> Array:
    """The rotations nearest to ``(..., 3, 3)`` matrices with positive determinant (Frobenius norm).

    The polar factor ``U Vᵀ`` of the SVD ``R = U S Vᵀ``; for a matrix within
    :data:`MAX_INPUT_TOL` of a rotation, ``det(U Vᵀ) = +1``.
    """
    u, _, vt = np.linalg.svd(R)
    return np.asarray(u @ vt, dtype=np.float64)


def _record(defect: Array, limit: float, action: str) -> tuple[NDArray[np.bool_], Repairs]:
    repaired = defect > ROUNDING
    largest = float(defect.max()) if defect.size else 0.0
    return repaired, Repairs(int(defect.size), int(repaired.sum()), largest, float(limit), action)


def repair_rigid(T: Array, limit: float) -> tuple[Array, Repairs]:
    """``(N, 4, 4)`` rigid transforms, each checked to be within `limit`, repaired; and the record.

    The caller has refused every matrix whose defect exceeds `limit` (naming it as its
    boundary names things).  Rotation blocks with a defect above :data:`ROUNDING` are
    replaced by the nearest rotation; others are kept as written.  The bottom row is
    set to exactly ``(0, 0, 0, 1)``.
    """
    out = np.array(T, dtype=np.float64)
    repaired, record = _record(np.asarray(_core.rigiddefect(out), dtype=np.float64), limit, RE_ORTHONORMALISED)
    if record.any:
        out[repaired, :3, :3] = nearest_rotations(out[repaired, :3, :3])
    out[:, 3] = (0.0, 0.0, 0.0, 1.0)
    return out, record


def repair_quaternions(q: Array, limit: float) -> tuple[Array, Repairs]:
    """``(N, 4)`` quaternions, each non-zero and within `limit` of unit (checked by the caller), normalized."""
    q = np.asarray(q, dtype=np.float64)
    _, record = _record(np.asarray(_core.qunitdefect(q), dtype=np.float64), limit, NORMALISED)
    return q / np.sqrt(np.einsum("ni,ni->n", q, q))[:, None], record


def repair_dual_quaternions(dq: Array, limit: float) -> tuple[Array, Repairs]:
    """``(N, 8)`` dual quaternions, each within `limit` of unit (checked by the caller), normalized."""
    dq = np.asarray(dq, dtype=np.float64)
    _, record = _record(np.asarray(_core.dqunitdefect(dq), dtype=np.float64), limit, NORMALISED)
    return np.asarray(_core.dqnormalize(dq), dtype=np.float64), record
