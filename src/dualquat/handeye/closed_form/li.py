"""Li, Wang & Wu (2010): robot-world/hand-eye calibration AX = YB, one linear system by the Kronecker product.

A. Li, L. Wang and D. Wu, "Simultaneous robot-world and hand-eye calibration using
dual-quaternions and Kronecker product", *International Journal of the Physical
Sciences* 5(10):1530-1536, 2010.

The paper gives two closed forms; this module implements its Kronecker-product one,
which solves for both rotations and both translations at once.  For absolute poses
``A_i X = Y B_i``, with the column-major ``vec`` and ``vec(P Q S) = (Sᵀ ⊗ P) vec(Q)``,

- rotations ``R_Ai R_X = R_Y R_Bi``:
  ``(I₃ ⊗ R_Ai) vec(R_X) - (R_Biᵀ ⊗ I₃) vec(R_Y) = 0`` (9 rows);
- translations ``R_Ai t_X + t_Ai = R_Y t_Bi + t_Y``:
  ``R_Ai t_X - t_Y - (t_Biᵀ ⊗ I₃) vec(R_Y) = -t_Ai`` (3 rows),

so one linear system ``M w = b`` of 12N rows in the 24 unknowns
``w = (vec(R_X), vec(R_Y), t_X, t_Y)``.  The rotation rows are homogeneous; the
translation rows fix the scale of the rotation blocks.

The steps of :func:`solve_li`, one function each:

1. :func:`linear_system`: M (12N x 24) and b, translations divided by a length scale.
2. Linear least squares for w (SVD); :func:`._steps.check_rank` raises if M is rank-deficient.
3. :func:`project_rotation`: ``unvec`` the two rotation blocks (their determinants
   must be positive) and project each onto SO(3) (nearest rotation in the Frobenius
   norm, from the SVD); ``t_X``, ``t_Y`` are read off w and multiplied by the scale.

Conditioning (a departure from the paper, which solves the raw system): the rotation
rows are unit-free and the translation rows carry lengths, so the least-squares
weighting between them, and hence the answer from noisy data, would depend on the
length unit (solved raw in millimetres, the translation rows outweigh the rotation
rows a thousandfold and the rotations degrade several times over).  All translations
are therefore divided by one length scale (by default the RMS translation of the
poses, :func:`rms_translation`) before the solve, and the answer is the same in
metres and millimetres.  ``length_scale=1.0`` solves the paper's system as written
(as OpenCV does).  Exact data give the exact answer for any scale.

The scale is a weight, and the best weight depends on the noise levels, which a
closed form does not know: in simulated eye-in-hand scenes under OpenCV's test noise
(0.002 rad / 5 mm camera, 0.001 rad / 1 mm robot) the RMS scale (about 0.47 m) gives
rotation errors about 30% larger than the raw system in metres, and about the same
translation errors; in eye-to-hand scenes (about 1.2 m) the two agree within 1%.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import DegenerateMotionError
from ._steps import as_absolute_poses, check_length_scale, check_rank, nearest_rotation, pose_dq, rms_translation

__all__ = ["linear_system", "project_rotation", "solve_li"]

Array = NDArray[np.float64]


def linear_system(RA: Array, tA: Array, RB: Array, tB: Array) -> tuple[Array, Array]:
    """Step 1: the ``(12N, 24)`` matrix M and the ``(12N,)`` right side b of the joint system.

    Unknowns ``w = (vec(R_X), vec(R_Y), t_X, t_Y)`` (column-major ``vec``); per pose,
    9 rotation rows then 3 translation rows, in the module docstring's form.
    """
    n = len(RA)
    eye = np.eye(3)
    M = np.zeros((n, 12, 24))
    # (I ⊗ R_A)[3a + q, 3c + s] = δ_ac R_A[q, s]
    M[:, :9, :9] = np.einsum("ac,nqs->naqcs", eye, RA).reshape(n, 9, 9)
    # -(R_Bᵀ ⊗ I)[3a + q, 3c + s] = -R_B[c, a] δ_qs
    M[:, :9, 9:18] = -np.einsum("nca,qs->naqcs", RB, eye).reshape(n, 9, 9)
    # -(t_Bᵀ ⊗ I)[q, 3c + s] = -t_B[c] δ_qs
    M[:, 9:, 9:18] = -np.einsum("nc,qs->nqcs", tB, eye).reshape(n, 3, 9)
    M[:, 9:, 18:21] = RA
    M[:, 9:, 21:24] = -eye
    b = np.zeros((n, 12))
    b[:, 9:] = -tA
    return M.reshape(12 * n, 24), b.reshape(12 * n)


def project_rotation(block: Array, name: str) -> Array:
    """Step 3: the rotation nearest to ``unvec(block)``, whose determinant must be positive.

    The least-squares blocks are ``c vec(R)`` with ``c ≈ 1`` fixed by the translation
    rows; a non-positive determinant means the translations did not fix it.
    """
    V = block.reshape(3, 3, order="F")
    det = float(np.linalg.det(V))
    if not det > 0:
        raise DegenerateMotionError(
            f"The linear solution for R_{name} is not near a rotation (determinant {det:.3g}): the translations "
            "of the poses do not fix the scale of the rotation unknowns in Li's system."
        )
    return nearest_rotation(V)


def solve_li(A: Any, B: Any, *, length_scale: float | None = None) -> tuple[Array, Array]:
    """X and Y of ``A_i X = Y B_i`` by the Kronecker-product method of Li, Wang & Wu (2010).

    Parameters
    ----------
    A, B : (N, 8) array_like
        Unit dual quaternions ``(rw, rx, ry, rz, dw, dx, dy, dz)`` (dual part
        ``½ (0, t) q``) of the absolute poses, with ``A_i X = Y B_i`` for every i;
        N >= 3, the rotations ``R_Ai R_Ajᵀ`` must not all share one axis, and the
        poses must translate.  Either sign of each dual quaternion is accepted.
        ``(N, 4, 4)`` rigid transforms are accepted too.
    length_scale : float, optional
        Translations are divided by it before the solve (see the module docstring).
        Default: the RMS translation of all poses of A and B (1 if they are all
        zero), which makes the answer independent of the length unit.  ``1.0``
        solves the paper's raw system.

    Returns
    -------
    X, Y : ndarray, shape (8,)
        As :func:`.shah.solve_shah` returns them.

    Raises
    ------
    DegenerateMotionError
        If the joint system is rank-deficient or its rotation blocks have a
        non-positive determinant.
    ShapeError, NonFiniteError, NotUnitError, DualQuatError
        For fewer than 3 poses, mismatched counts, NaN / inf or non-unit inputs, or a
        `length_scale` that is not a positive finite number.

    Notes
    -----
    The steps (see the module docstring): the 12N x 24 system in
    ``(vec(R_X), vec(R_Y), t_X, t_Y)`` from the Kronecker product; its linear
    least-squares solution with a rank test; both rotation blocks projected onto
    SO(3), the translations taken from the same solution.

    References
    ----------
    A. Li, L. Wang, D. Wu, "Simultaneous robot-world and hand-eye calibration using
    dual-quaternions and Kronecker product", Int. J. Phys. Sci. 5(10):1530-1536, 2010.
    """
    RA, tA, RB, tB = as_absolute_poses(A, B)
    scale = rms_translation(tA, tB) if length_scale is None else check_length_scale(length_scale)
    # Step 1: the joint system, conditioned.
    M, b = linear_system(RA, tA / scale, RB, tB / scale)
    # Step 2: linear least squares, with the rank test.
    w, _, _, sv = (np.asarray(r, dtype=np.float64) for r in np.linalg.lstsq(M, b, rcond=None))
    check_rank(
        sv,
        24,
        "The poses do not determine X and Y: the joint linear system of Li's method is rank-deficient",
        "every rotation between the poses is about one common axis, or no pose translates. Add poses that rotate "
        "about at least two different axes.",
    )
    # Step 3: rotations onto SO(3); translations from the same solution.
    RX = project_rotation(w[:9], "X")
    RY = project_rotation(w[9:18], "Y")
    return pose_dq(RX, w[18:21] * scale), pose_dq(RY, w[21:24] * scale)
