"""Horaud & Dornaika (1995): hand-eye calibration AX = XB, the rotation as a unit quaternion.

R. Horaud and F. Dornaika, "Hand-eye calibration", The International Journal of
Robotics Research 14(3), 195-210, 1995.

With unit quaternions, the rotation part of AX = XB is ``q_A q_X = q_X q_B``; both
sides are linear in ``q_X``: ``q_A q_X = Q(q_A) q_X`` and ``q_X q_B = W(q_B) q_X`` with
the 4 x 4 left- and right-multiplication matrices Q and W of the paper's Appendix A.
The steps of :func:`solve_horaud`, one function each:

1. :func:`multiplication_matrices`: ``Q(q_A)`` and ``W(q_B)`` of every motion, from the
   quaternions with consistent signs (q and -q are the same motion, but the equation
   holds only for ``q_A q_X = q_X q_B``, not ``= -q_X q_B``;
   :func:`~dualquat.handeye.closed_form._steps.consistent_signs`).
2. :func:`solve_rotation`: the unit ``q_X`` minimizing
   ``f(q) = Σ |q_A q - q q_B|² = qᵀ (Σ (Q(q_A) - W(q_B))ᵀ (Q(q_A) - W(q_B))) q``
   is the eigenvector of the 4 x 4 symmetric matrix of the smallest eigenvalue.  It
   is computed as the last right singular vector of the stacked ``(4M, 4)`` matrix
   ``[Q(q_A) - W(q_B)]``, the same vector without squaring the condition number.
3. :func:`~dualquat.handeye.closed_form._steps.solve_translation`: the translation is the linear
   least-squares solution of ``(R_A - I) t_X = R_X t_B - t_A``.

In this formulation (OpenCV's ``CALIB_HAND_EYE_HORAUD`` uses it too) each motion
enters step 2 with the weight ``sin²(θ/2)`` of its rotation angle θ: with equal scalar
parts, ``q_A q - q q_B = sin(θ/2) (n_A q - q n_B)`` for the unit axes ``n``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._steps import check_rank, rotation_then_translation

__all__ = [
    "horaud_rotation",
    "left_matrix",
    "multiplication_matrices",
    "right_matrix",
    "solve_horaud",
    "solve_rotation",
]

Array = NDArray[np.float64]


def left_matrix(q: Array) -> Array:
    """``Q(q)`` ``(..., 4, 4)`` with ``Q(q) p = q p`` (Hamilton product, ``(w, x, y, z)``)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    rows = [
        [w, -x, -y, -z],
        [x, w, -z, y],
        [y, z, w, -x],
        [z, -y, x, w],
    ]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def right_matrix(q: Array) -> Array:
    """``W(q)`` ``(..., 4, 4)`` with ``W(q) p = p q`` (Hamilton product, ``(w, x, y, z)``)."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    rows = [
        [w, -x, -y, -z],
        [x, w, z, -y],
        [y, -z, w, x],
        [z, y, -x, w],
    ]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def multiplication_matrices(A: Array, B: Array) -> tuple[Array, Array]:
    """Step 1: ``Q(q_A)`` and ``W(q_B)`` ``(M, 4, 4)`` of sign-consistent motions' rotation quaternions."""
    return left_matrix(A[:, :4]), right_matrix(B[:, :4])


def horaud_rotation(A: Array, B: Array) -> Array:
    """Steps 1-2 on sign-consistent motions: the unit quaternion ``(4,)`` (w >= 0) of R_X."""
    return solve_rotation(*multiplication_matrices(A, B))


def solve_rotation(Q: Array, W: Array) -> Array:
    """Step 2: the unit quaternion ``(4,)`` (w >= 0) minimizing ``Σ |(Q_k - W_k) q|²``.

    Raises
    ------
    DegenerateMotionError
        If the stacked ``Q - W`` has a null space of more than one dimension (the
        two smallest singular values both near zero): all rotation axes are
        parallel (or nothing rotates), so the rotation of X about that axis is
        undetermined.
    """
    C = (Q - W).reshape(-1, 4)
    _, s, vt = np.linalg.svd(C, full_matrices=False)
    check_rank(
        s,
        3,
        "Horaud-Dornaika: the rotation system Σ |q_A q - q q_B|² has more than one minimizing direction",
        "the rotation axes of the motions are all parallel (or nothing rotates), so the rotation of X about that "
        "axis is undetermined. Add motions that rotate about at least two different axes.",
    )
    q = vt[-1]
    q = q / np.linalg.norm(q)
    return np.asarray(q if q[0] >= 0 else -q, dtype=np.float64)


def solve_horaud(A: Any, B: Any) -> Array:
    """X of ``A_k X = X B_k`` by Horaud & Dornaika (1995): quaternion eigenvector rotation, least-squares translation.

    Takes and returns what every AX = XB solver does (:func:`._steps.rotation_then_translation`).

    Raises
    ------
    DegenerateMotionError
        If the rotation's minimizer is not unique or the stacked ``R_A - I`` has
        rank < 3: all rotation axes parallel, or no rotation.  Nearly degenerate
        noisy data give a finite but poorly determined X.

    Notes
    -----
    The steps (see the module docstring): :func:`multiplication_matrices` of the
    sign-consistent quaternions (:func:`~dualquat.handeye.closed_form._steps.consistent_signs`),
    :func:`solve_rotation`, :func:`~dualquat.handeye.closed_form._steps.solve_translation`.
    """
    return rotation_then_translation(A, B, horaud_rotation, "Horaud-Dornaika")
