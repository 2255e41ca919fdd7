"""Andreff, Horaud & Espiau (1999, 2001): hand-eye calibration AX = XB as one linear system (Kronecker products).

N. Andreff, R. Horaud and B. Espiau, "On-line hand-eye calibration", Second
International Conference on 3-D Digital Imaging and Modeling (3DIM'99), 430-436,
1999; and "Robot hand-eye calibration using structure-from-motion", The
International Journal of Robotics Research 20(3), 228-248, 2001.

With ``vec`` the row-major stacking of a 3 x 3 matrix (``vec(P Z Q) = (P ⊗ Qᵀ) vec Z``),
the rotation part ``R_A R_X R_Bᵀ = R_X`` and the translation part
``R_A t_X + t_A = R_X t_B + t_X`` of AX = XB are linear in ``(vec R_X, t_X)``::

    [ I9 - R_A ⊗ R_B     0      ] [vec R_X]   [ 0  ]
    [ I3 ⊗ t_Bᵀ        I3 - R_A ] [  t_X  ] = [ t_A]

(``(I3 ⊗ t_Bᵀ) vec R_X = R_X t_B``).  The steps of :func:`solve_andreff`, one function each:

1. :func:`stack_motion_equations`: the ``(12M, 12)`` matrix and right side above, all
   M motions stacked.
2. Solve it, in one of the two ways the formulation allows:

   - ``joint=False`` (the default), in sequence: ``vec R_X`` is the null vector of the
     stacked rotation rows ``I9 - R_A ⊗ R_B`` (their last right singular vector);
   - ``joint=True``, the papers' one-shot linear solution: least squares for all
     twelve unknowns at once, with every length divided by a length scale L (see
     Conditioning).

3. :func:`project_rotation`: the estimate of ``R_X`` is not exactly a rotation; its
   sign is fixed by ``det > 0`` and it is projected onto SO(3) by the orthogonal
   Procrustes solution ``U diag(1, 1, det(U Vᵀ)) Vᵀ`` of its SVD ``U S Vᵀ``.
4. The translation: in sequence, the least-squares solution of the translation rows
   ``(I3 - R_A) t_X = t_A - R_X t_B`` with the projected ``R_X``
   (:func:`~dualquat.handeye.closed_form._steps.solve_translation`); jointly, the ``t_X`` of the
   joint solution (times L).

**Why in sequence by default.**  The joint least squares adds squared residuals of
the rotation rows (unit-free) to those of the translation rows (lengths), so its
answer under noise depends on the length unit, and the right weighting of the two
kinds of rows depends on how the translation noise compares with the rotation
noise, which a closed form cannot know.  On the simulator's scenes (10 poses, all 45 pairs,
OpenCV's noise protocol, 100 seeded trials per setup) the mean rotation errors were,
eye-in-hand / eye-to-hand: in sequence 2.5e-3 / 2.6e-3 rad, jointly in metres
2.5e-3 / 3.2e-3, jointly in RMS units 5.3e-3 / 3.7e-3; and the mean translation
error of the sequence was a third (eye-in-hand) to a half (eye-to-hand) lower than
either joint solve's.

**Conditioning** (``joint=True``).  Every translation is divided by L (default: ten
times the RMS translation of the motions, :func:`.daniilidis.length_scale`), which
makes the answer the same in metres and millimetres; ``length_scale=1.0`` keeps the inputs' own unit, as the papers'
formulation and OpenCV's ``CALIB_HAND_EYE_ANDREFF`` do (whose answer in millimetres
differs from its answer in metres).

**The joint system needs more than the others.**  It fixes the scale of ``vec R_X``
only through the translations: if every motion of A rotates about lines through one
common point (for instance when all translations are zero), ``λ R_X`` fits for
every λ and the joint system is rank-deficient, while the rotation and the
translation are still determined in sequence; ``joint=True`` then raises and says so.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ... import _core
from ...errors import DualQuatError
from ._steps import (
    as_motions,
    check_length_scale,
    check_rank,
    from_rotation_translation,
    nearest_rotation,
    rotations_translations,
    solve_translation,
    svd_lstsq,
)
from .daniilidis import length_scale as conditioning_length

__all__ = ["project_rotation", "solve_andreff", "stack_motion_equations"]

Array = NDArray[np.float64]


def stack_motion_equations(R_A: Array, t_A: Array, R_B: Array, t_B: Array) -> tuple[Array, Array]:
    """Step 1: the ``(12M, 12)`` matrix and ``(12M,)`` right side of the joint system (module docstring).

    Unknowns ``(vec R_X, t_X)`` with ``vec`` row-major; pass the translations already
    divided by the length scale.
    """
    m = len(R_A)
    C = np.zeros((m, 12, 12))
    C[:, :9, :9] = np.eye(9) - np.einsum("kij,kab->kiajb", R_A, R_B).reshape(m, 9, 9)
    C[:, 9:, :9] = np.einsum("ij,kb->kijb", np.eye(3), t_B).reshape(m, 3, 9)
    C[:, 9:, 9:] = np.eye(3) - R_A
    d = np.zeros((m, 12))
    d[:, 9:] = t_A
    return C.reshape(12 * m, 12), d.reshape(12 * m)


def project_rotation(R: Array) -> Array:
    """Step 3: the rotation nearest (Frobenius) to ``sign(det R) R``: ``U diag(1, 1, det(U Vᵀ)) Vᵀ``.

    A linear estimate of a rotation has an arbitrary sign when it is a null vector,
    and in any case noise; ``det > 0`` picks the sign of a rotation, Procrustes the
    nearest one.  Finite for every finite R.
    """
    return nearest_rotation(-R if np.linalg.det(R) < 0 else R)


def solve_andreff(A: Any, B: Any, *, joint: bool = False, length_scale: float | None = None) -> Array:
    """X of ``A_k X = X B_k`` by Andreff, Horaud & Espiau (1999/2001): the linear Kronecker-product system.

    Parameters
    ----------
    A, B : array_like, shape (M, 8)
        Unit dual quaternions ``(rw, rx, ry, rz, dw, dx, dy, dz)`` of the motions,
        ``A_k X = X B_k``, M >= 2; the sign of each is free (the method works on the
        matrices, which do not see it).
    joint : bool, default False
        False: the rotation from the null space of the rotation rows first, then
        the translation with it.  True: least squares for ``(vec R_X, t_X)``
        together (the papers' one-shot linear solution, and OpenCV's).  See the
        module docstring for why the sequence is the default.
    length_scale : float, optional
        The length L that the translations are divided by in the joint system
        (``joint=True`` only); default ten times the RMS translation of the
        motions (:func:`.daniilidis.length_scale`), which makes the answer
        independent of the length unit.  ``1.0`` solves the system in the inputs'
        own unit, as OpenCV does.  Not allowed with ``joint=False``, whose answer
        does not depend on it.

    Returns
    -------
    ndarray, shape (8,)
        X, as every AX = XB solver returns it (:func:`._steps.rotation_then_translation`).

    Raises
    ------
    DegenerateMotionError
        If the system solved is rank-deficient: all rotation axes parallel, no
        rotation, or (``joint=True`` only) every motion of A rotating about one
        common point, such as all translations zero, where ``joint=False`` still
        works.  Nearly degenerate noisy data give a finite but poorly determined X.
    ShapeError, NonFiniteError
        For inputs that are not ``(M, 8)`` with M >= 2, or hold NaN or inf.
    DualQuatError
        For a `length_scale` that is not a positive finite number, or one given
        with ``joint=False``.

    Notes
    -----
    The steps (see the module docstring): :func:`stack_motion_equations`, the
    least-squares or null-space solve, :func:`project_rotation`, the translation.
    """
    A, B = as_motions(A, B)
    if not joint and length_scale is not None:
        raise DualQuatError("`length_scale` conditions the joint system only; pass joint=True with it.")
    if not joint:
        scale = 1.0
    else:
        scale = conditioning_length(A, B) if length_scale is None else check_length_scale(length_scale)
    R_A, t_A = rotations_translations(A)
    R_B, t_B = rotations_translations(B)
    C, d = stack_motion_equations(R_A, t_A / scale, R_B, t_B / scale)
    if joint:
        x, _ = svd_lstsq(
            C,
            d,
            "Andreff (joint): the linear system in (vec R_X, t_X) is rank-deficient",
            "the rotation axes of the motions are all parallel (or nothing rotates), or every motion of A rotates "
            "about one common point (e.g. no translation at all), which leaves the scale of vec R_X free. Add "
            "motions that rotate about at least two different axes; in the second case "
            "solve_andreff(..., joint=False) determines X.",
        )
        R_X = project_rotation(x[:9].reshape(3, 3))
        t_X = x[9:] * scale
    else:
        rot_rows = C.reshape(-1, 12, 12)[:, :9, :9].reshape(-1, 9)
        _, s, vt = np.linalg.svd(rot_rows, full_matrices=False)
        check_rank(
            s,
            8,
            "Andreff (in sequence): the rotation system (I9 - R_A ⊗ R_B) vec R_X = 0 has a null space of more "
            "than one dimension",
            "the rotation axes of the motions are all parallel (or nothing rotates), so the rotation of X about "
            "that axis is undetermined. Add motions that rotate about at least two different axes.",
        )
        R_X = project_rotation(vt[-1].reshape(3, 3))
        t_X = solve_translation(R_A, t_A, t_B, R_X, "Andreff (in sequence)")
    q_X = np.asarray(_core.mattoq(R_X), dtype=np.float64)
    return from_rotation_translation(q_X, t_X)
