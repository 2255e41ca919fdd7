"""Shah (2013): robot-world/hand-eye calibration AX = YB with the Kronecker product.

M. Shah, "Solving the robot-world/hand-eye calibration problem using the Kronecker
product", *ASME Journal of Mechanisms and Robotics* 5(3), 031007, 2013.

For absolute poses ``A_i X = Y B_i`` (rotations ``R_Ai R_X = R_Y R_Bi``, translations
``R_Ai t_X + t_Ai = R_Y t_Bi + t_Y``), the rotations are found first and the
translations afterwards.  With the column-major ``vec`` and
``vec(P Q S) = (Sᵀ ⊗ P) vec(Q)``, the rotation equation ``R_Y = R_Ai R_X R_Biᵀ`` reads
``vec(R_Y) = (R_Bi ⊗ R_Ai) vec(R_X)``.  Every ``R_Bi ⊗ R_Ai`` is a 9 x 9 orthogonal
matrix, so the sum ``K = Σ_i R_Bi ⊗ R_Ai`` has largest singular value N, with right
singular vector ``vec(R_X)`` and left singular vector ``vec(R_Y)`` (both divided by
``√3``), and every other unit vector is shrunk by K.

The steps of :func:`solve_shah`, one function each:

1. :func:`kronecker_sum`: K (9 x 9), and its SVD ``K = U S Vᵀ``.
2. :func:`check_rotation_gap`: the largest singular value must be simple; when the
   rotations ``R_Ai R_Ajᵀ`` all share one axis, ``s1 = s2 = s3 = N`` and the rotations
   are not determined.
3. :func:`rotation_from_singular_vector`: ``V_X = unvec(v1)``, ``V_Y = unvec(u1)``,
   scaled by ``α = sign(det V) |det V|^(-1/3)`` so that the determinant is +1, then
   projected onto SO(3) (the nearest rotation in the Frobenius norm, from the SVD).
4. :func:`translation_system`: with R_Y known, ``R_Ai t_X - t_Y = R_Y t_Bi - t_Ai``
   stacked into a 3N x 6 linear system, solved by linear least squares (after
   :func:`._steps.check_rank`).

The rotations do not involve the translations, and the translation system is linear
and homogeneous in the length unit, so the answer is the same in metres and
millimetres (no conditioning is needed).  Rotation matrices do not see the sign of a
quaternion, so q and -q give the same answer.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import DegenerateMotionError
from ._steps import as_absolute_poses, check_rank, nearest_rotation, pose_dq

__all__ = [
    "ROTATION_GAP_RTOL",
    "check_rotation_gap",
    "kronecker_sum",
    "rotation_from_singular_vector",
    "solve_shah",
    "translation_system",
]

Array = NDArray[np.float64]

#: Step 2 raises unless ``s1 - s2 > ROTATION_GAP_RTOL * s1`` for the two largest singular
#: values of K.  The singular vectors lose about ``log10(s1 / (s1 - s2))`` digits, so this
#: is the same digit budget as :data:`dualquat.handeye.closed_form.daniilidis.NULL_SPACE_RTOL`.  The
#: gap closes quadratically in the spread of the rotation axes (``(s1 - s2) / s1`` is about
#: 4e-9 for rotations within 1e-4 rad of one common axis, rounding leaves ~1e-15 for
#: exactly one axis); it is unit-free.
ROTATION_GAP_RTOL = 1e-9


def kronecker_sum(RA: Array, RB: Array) -> Array:
    """Step 1: ``K = Σ_i R_Bi ⊗ R_Ai`` (9 x 9) from ``(N, 3, 3)`` rotations.

    ``K[3p + q, 3r + s] = Σ_i R_Bi[p, r] R_Ai[q, s]``, so that ``K vec(R_X) = Σ_i vec(R_Ai R_X R_Biᵀ)``
    with the column-major ``vec``.
    """
    return np.einsum("npr,nqs->pqrs", RB, RA).reshape(9, 9)


def check_rotation_gap(singular_values: Array) -> None:
    """Step 2: raise :class:`DegenerateMotionError` unless the largest singular value of K is simple."""
    s = singular_values
    gap = (s[0] - s[1]) / s[0] if s[0] > 0 else 0.0
    if not gap > ROTATION_GAP_RTOL:
        raise DegenerateMotionError(
            "The poses do not determine the rotations of X and Y: the two largest singular values of the "
            f"Kronecker sum differ by {gap:.2g} of the largest (at most {ROTATION_GAP_RTOL:g}), as when every "
            "rotation between the poses is about one common axis. Add poses that rotate about at least two "
            "different axes."
        )


def rotation_from_singular_vector(v: Array) -> Array:
    """Step 3: the rotation of a singular vector ``v = ±vec(R) / √3`` (column-major ``vec``).

    ``V = unvec(v)`` is scaled by ``α = sign(det V) |det V|^(-1/3)`` (Shah's
    normalisation: ``det(α V) = 1``) and then projected onto SO(3).
    """
    V = v.reshape(3, 3, order="F")
    det = float(np.linalg.det(V))
    if not np.isfinite(det) or det == 0:
        raise DegenerateMotionError(
            "The singular vector of the Kronecker sum is not the vec of a rotation (determinant "
            f"{det:.3g}); the poses do not determine the rotations of X and Y."
        )
    alpha = np.sign(det) / abs(det) ** (1.0 / 3.0)
    return nearest_rotation(alpha * V)


def translation_system(RA: Array, tA: Array, tB: Array, RY: Array) -> tuple[Array, Array]:
    """Step 4: the 3N x 6 matrix ``[R_Ai, -I]`` and right side ``R_Y t_Bi - t_Ai`` for ``(t_X, t_Y)``."""
    n = len(RA)
    M = np.zeros((n, 3, 6))
    M[:, :, :3] = RA
    M[:, :, 3:] = -np.eye(3)
    rhs = tB @ RY.T - tA
    return M.reshape(3 * n, 6), rhs.reshape(3 * n)


def solve_shah(A: Any, B: Any) -> tuple[Array, Array]:
    """X and Y of ``A_i X = Y B_i`` by Shah's Kronecker-product method (2013).

    Parameters
    ----------
    A, B : (N, 8) array_like
        Unit dual quaternions ``(rw, rx, ry, rz, dw, dx, dy, dz)`` (dual part
        ``½ (0, t) q``) of the absolute poses, with ``A_i X = Y B_i`` for every i;
        N >= 3, and the rotations ``R_Ai R_Ajᵀ`` must not all share one axis.  Either
        sign of each dual quaternion is accepted.  ``(N, 4, 4)`` rigid transforms
        are accepted too.

    Returns
    -------
    X, Y : ndarray, shape (8,)
        Unit dual quaternions of X and Y, real part ``w >= 0``, translations in the
        inputs' length unit.

    Raises
    ------
    DegenerateMotionError
        If the rotations (step 2) or the translations (step 4) are not determined.
    ShapeError, NonFiniteError, NotUnitError
        For fewer than 3 poses, mismatched counts, NaN / inf or non-unit inputs.

    Notes
    -----
    The steps (see the module docstring): Kronecker sum ``K = Σ R_Bi ⊗ R_Ai`` and its
    SVD; the gap test of its largest singular value; ``R_X``, ``R_Y`` from the right
    and left singular vectors of the largest singular value, determinant-normalised
    and projected onto SO(3); ``t_X``, ``t_Y`` by linear least squares from
    ``R_Ai t_X - t_Y = R_Y t_Bi - t_Ai``.

    References
    ----------
    M. Shah, "Solving the robot-world/hand-eye calibration problem using the
    Kronecker product", J. Mechanisms Robotics 5(3):031007, 2013.
    """
    RA, tA, RB, tB = as_absolute_poses(A, B)
    # Steps 1-2: the Kronecker sum and its largest singular value.
    U, s, Vt = np.linalg.svd(kronecker_sum(RA, RB))
    check_rotation_gap(s)
    # Step 3: K v1 = s1 u1 with v1 ~ vec(R_X), u1 ~ vec(R_Y).
    RX = rotation_from_singular_vector(Vt[0])
    RY = rotation_from_singular_vector(U[:, 0])
    # Step 4: the translations by linear least squares.
    M, rhs = translation_system(RA, tA, tB, RY)
    t, _, _, sv = (np.asarray(r, dtype=np.float64) for r in np.linalg.lstsq(M, rhs, rcond=None))
    check_rank(
        sv,
        6,
        "The poses do not determine the translations of X and Y: the translation system of Shah's method is "
        "rank-deficient",
        "the rotations of A are all about one common axis. Add poses that rotate about at least two different axes.",
    )
    return pose_dq(RX, t[:3]), pose_dq(RY, t[3:])
