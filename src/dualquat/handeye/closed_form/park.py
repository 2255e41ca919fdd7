"""Park & Martin (1994): hand-eye calibration AX = XB on the Euclidean group.

F. C. Park and B. J. Martin, "Robot sensor calibration: solving AX = XB on the
Euclidean group", IEEE Transactions on Robotics and Automation 10(5), 717-721, 1994.

The rotation part ``θ_A θ_X = θ_X θ_B`` of AX = XB says, through the logarithm of
SO(3), ``α = θ_X β`` for the rotation vectors ``α = log θ_A``, ``β = log θ_B`` of every
motion.  The steps of :func:`solve_park`, one function each:

1. :func:`rotation_vectors`: ``α_k``, ``β_k`` ``(M, 3)``, the logarithms of the motions'
   rotations (axis times angle).
2. :func:`solve_rotation`: ``M = Σ β_k α_kᵀ`` and ``θ_X = (MᵀM)^(-1/2) Mᵀ``, the
   rotation minimizing ``Σ |θ_X β_k - α_k|²``.  With the SVD ``M = U S Vᵀ`` this is
   ``V Uᵀ``; it is computed as ``V diag(1, 1, det(V Uᵀ)) Uᵀ``, which is the same when
   M has full rank and ``det M > 0`` (always so for consistent data) and stays the
   least-squares rotation when M has rank 2 (two motions, or all rotation axes in
   one plane, where ``(MᵀM)^(-1/2)`` does not exist) or when noise makes
   ``det M < 0`` (where ``(MᵀM)^(-1/2) Mᵀ`` is a reflection).
3. :func:`~dualquat.handeye.closed_form._steps.solve_translation`: ``b_X`` is the least-squares
   solution of ``(θ_A - I) b_X = θ_X b_B - b_A``, the paper's
   ``b_X = (CᵀC)^(-1) Cᵀ d`` with ``C = [I - θ_A]``, ``d = [b_A - θ_X b_B]`` stacked.

The logarithms of step 1 come from the unit quaternions with consistent signs
(``q_A q_X = q_X q_B``; :func:`~dualquat.handeye.closed_form._steps.consistent_signs`), so a motion
that rotates by nearly 180 degrees gives ``α`` and ``β`` on the same side of the cut
of the logarithm at π (an angle slightly above π where needed), where the matrix
logarithm would pick either side.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ... import _core
from ._steps import check_rank, rotation_then_translation

__all__ = ["park_rotation", "rotation_vectors", "solve_park", "solve_rotation"]

Array = NDArray[np.float64]


def rotation_vectors(q: Array) -> Array:
    """Rotation vectors ``2 atan2(|v|, w) v / |v|`` ``(M, 3)`` of unit quaternions ``(M, 4)`` ``(w, v)``.

    No branch at small angles: ``atan2(|v|, w) / |v|`` loses no digits as |v| -> 0,
    and at ``v = 0`` the limit ``1 / w`` is used.  A quaternion with ``w < 0`` gives
    an angle above π (the same rotation as the one below π about the opposite axis).
    """
    w, v = q[:, 0], q[:, 1:4]
    n = np.sqrt(np.einsum("ij,ij->i", v, v))
    safe = np.where(n > 0, n, 1.0)
    factor = np.where(n > 0, 2.0 * np.arctan2(n, w) / safe, 2.0 / np.where(w != 0, w, 1.0))
    return np.asarray(v * factor[:, None], dtype=np.float64)


def solve_rotation(alpha: Array, beta: Array) -> Array:
    """Step 2: the rotation matrix ``(3, 3)`` minimizing ``Σ |θ_X β_k - α_k|²``, from ``M = Σ β_k α_kᵀ``.

    Raises
    ------
    DegenerateMotionError
        If M has rank < 2: all rotation axes are parallel (or nothing rotates), so
        the rotation of X about that axis is undetermined.
    """
    M = beta.T @ alpha
    u, s, vt = np.linalg.svd(M)
    check_rank(
        s,
        2,
        "Park-Martin: M = Σ β αᵀ of the rotation logarithms has rank < 2",
        "the rotation axes of the motions are all parallel (or nothing rotates), so the rotation of X about that "
        "axis is undetermined. Add motions that rotate about at least two different axes.",
    )
    v = vt.T
    d = np.sign(np.linalg.det(v @ u.T)) or 1.0
    return np.asarray(v @ np.diag([1.0, 1.0, d]) @ u.T, dtype=np.float64)


def park_rotation(A: Array, B: Array) -> Array:
    """Steps 1-2 on sign-consistent motions: the unit quaternion ``(4,)`` (w >= 0) of θ_X."""
    R_X = solve_rotation(rotation_vectors(A[:, :4]), rotation_vectors(B[:, :4]))
    q = np.asarray(_core.mattoq(R_X), dtype=np.float64)
    return q if q[0] >= 0 else -q


def solve_park(A: Any, B: Any) -> Array:
    """X of ``A_k X = X B_k`` by Park & Martin (1994): rotation from the logarithms, then least-squares translation.

    Takes and returns what every AX = XB solver does (:func:`._steps.rotation_then_translation`).

    Raises
    ------
    DegenerateMotionError
        If ``M = Σ β αᵀ`` has rank < 2 or the stacked ``θ_A - I`` rank < 3: all
        rotation axes parallel, or no rotation.  Nearly degenerate noisy data give a
        finite but poorly determined X.

    Notes
    -----
    The steps (see the module docstring): :func:`rotation_vectors` of the
    sign-consistent quaternions (:func:`~dualquat.handeye.closed_form._steps.consistent_signs`),
    :func:`solve_rotation`, :func:`~dualquat.handeye.closed_form._steps.solve_translation`.
    Every motion enters the rotation step with the weight of its angle (``|α| = θ``),
    as in the paper; nothing is normalized.  Two motions with non-parallel axes
    suffice (M of rank 2).
    """
    return rotation_then_translation(A, B, park_rotation, "Park-Martin")
