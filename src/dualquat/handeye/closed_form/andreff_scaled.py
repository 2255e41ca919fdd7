"""Andreff, Horaud & Espiau (2001): AX = XB when the camera's translations are known only up to scale.

N. Andreff, R. Horaud and B. Espiau, "Robot hand-eye calibration using
structure-from-motion", The International Journal of Robotics Research 20(3),
228-248, 2001.

A camera tracked by monocular SLAM, visual odometry or structure from motion (or
a target of unknown size) gives its translations in a unit of its own:
``t_metric = s t_file`` with one unknown factor s for the whole trajectory.  The
rotation part of ``A X = X B`` does not see s; its translation part becomes

    ``R_A t_X + t_A = s R_X t_B + t_X``,

linear in ``(t_X, s)`` once ``R_X`` is known.  The steps of :func:`solve_andreff_scaled`:

1. The rotation, as :func:`.andreff.solve_andreff` does it in sequence: ``vec R_X`` is
   the null vector of the stacked rotation rows ``I9 - R_A ⊗ R_B`` (:func:`rotation_rows`),
   projected onto SO(3) (:func:`project_rotations`).
2. The translation and the scale: the least-squares ``(t_X, s)`` of
   ``[R_A - I | -R_X t_B] (t_X, s) = -t_A`` over all motions
   (:func:`~dualquat.handeye.closed_form._steps.solve_translation_and_scale`).

``joint=True`` is the paper's one-shot formulation instead: dividing the translation
equation by s gives the homogeneous system in 13 unknowns ::

    [ I9 - R_A ⊗ R_B     0          0    ] [ vec R_X ]
    [ I3 ⊗ t_Bᵀ        I3 - R_A    -t_A  ] [ t_X / s ] = 0,
                                           [  1 / s  ]

whose null vector is fixed up to a factor λ by ``det R_X = 1`` (λ is the cube root of
the determinant of its first nine entries); lengths are divided by the RMS of ``t_A``
and of ``t_B`` first, so the answer does not depend on either unit.  It adds the
squared residuals of the rotation rows to those of the translation rows, whose right
weighting depends on the noise (see :mod:`.andreff` for why the sequence is the default).

The scale is determined only if the camera's translations fix it: camera motions that
all rotate about one common point (``t_B = (I - R_B) p`` for every motion, such as a
camera turning about its own centre) fit every s, and both steps' systems are then
rank-deficient (:class:`~dualquat.errors.DegenerateMotionError`).

:func:`scaled_solutions` is the same in-sequence solve vectorised over many small sets
of motions at once, without raising: the robust start scores minimal sets with it.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ... import _core
from ...errors import DegenerateMotionError
from ._steps import (
    RANK_RTOL,
    as_motions,
    check_rank,
    from_rotation_translation,
    rotations_translations,
    solve_translation_and_scale,
    translation_scale_system,
)

__all__ = ["ScaledSolution", "project_rotations", "rotation_rows", "scaled_solutions", "solve_andreff_scaled"]

Array = NDArray[np.float64]


class ScaledSolution(NamedTuple):
    """X of ``A X = X B`` as a unit dual quaternion ``(8,)`` and the camera scale s (``t_metric = s t_B``)."""

    X: Array
    scale: float


def rotation_rows(R_A: Array, R_B: Array) -> Array:
    """The rotation rows ``I9 - R_A ⊗ R_B`` of ``(..., M, 3, 3)`` rotations, stacked: ``(..., 9M, 9)``.

    ``vec`` is row-major, so ``(R_A ⊗ R_B) vec R_X = vec(R_A R_X R_Bᵀ)``.
    """
    m = R_A.shape[-3]
    K = np.einsum("...kij,...kab->...kiajb", R_A, R_B).reshape(*R_A.shape[:-3], m, 9, 9)
    rows = np.eye(9) - K
    return rows.reshape(*rows.shape[:-3], 9 * m, 9)


def _right_singular(M: Array) -> tuple[Array, Array]:
    """Singular values and right singular vectors of tall ``(..., m, n)`` matrices, through their QR factor.

    ``M = Q R`` has the singular values and right singular vectors of the small R, so the
    SVD never forms the tall left factor (many motions make M thousands of rows tall).
    """
    _, s, vt = np.linalg.svd(np.linalg.qr(M, mode="r"), full_matrices=False)
    return s, vt


def project_rotations(M: Array) -> Array:
    """The rotations nearest (Frobenius) to ``sign(det M) M`` for ``(..., 3, 3)`` matrices.

    A null vector has an arbitrary sign: ``det > 0`` picks that of a rotation; then the
    orthogonal Procrustes solution ``U diag(1, 1, det(U Vᵀ)) Vᵀ`` of its SVD.
    """
    M = np.where((np.linalg.det(M) < 0)[..., None, None], -M, M)
    U, _, Vt = np.linalg.svd(M)
    d = np.sign(np.linalg.det(U @ Vt))
    d = np.where(d == 0, 1.0, d)
    U = U * np.stack([np.ones_like(d), np.ones_like(d), d], axis=-1)[..., None, :]
    return np.asarray(U @ Vt, dtype=np.float64)


def scaled_solutions(A: Array, B: Array) -> tuple[Array, Array, NDArray[np.bool_]]:
    """X ``(..., 8)``, the scale ``(...)`` and usability ``(...)`` of many sets of motions ``(..., M, 8)`` at once.

    The in-sequence solve of :func:`solve_andreff_scaled` on every set, batched (one
    SVD per step for all sets), without raising: a set whose rotation system has a
    null space of more than one dimension, whose translation-scale system is
    rank-deficient, or whose scale is not positive is marked unusable (its X and
    scale are then meaningless, possibly NaN).
    """
    A, B = np.asarray(A, dtype=np.float64), np.asarray(B, dtype=np.float64)
    TA, TB = _core.dqtomat(A), _core.dqtomat(B)
    R_A, t_A, R_B, t_B = TA[..., :3, :3], TA[..., :3, 3], TB[..., :3, :3], TB[..., :3, 3]
    sv_r, vt = _right_singular(rotation_rows(R_A, R_B))
    R_X = project_rotations(vt[..., -1, :].reshape(*vt.shape[:-2], 3, 3))
    C, d, L = translation_scale_system(R_A, t_A, t_B, R_X)
    u, sv_t, vt_t = np.linalg.svd(C, full_matrices=False)
    with np.errstate(divide="ignore", invalid="ignore"):  # unusable sets only
        coef = np.einsum("...mi,...m->...i", u, d) / sv_t
        sol = np.einsum("...ij,...i->...j", vt_t, coef)
        scale = sol[..., 3] / L
    usable = (sv_r[..., 0] > 0) & (sv_r[..., 7] > RANK_RTOL * sv_r[..., 0])
    usable &= (sv_t[..., 0] > 0) & (sv_t[..., 3] > RANK_RTOL * sv_t[..., 0])
    usable &= np.isfinite(sol).all(axis=-1) & (scale > 0)
    q = _core.mattoq(R_X)
    q = np.where(q[..., :1] < 0, -q, q)
    x = _core.dqfromrt(q, np.where(np.isfinite(sol[..., :3]), sol[..., :3], 0.0))
    return np.asarray(x, dtype=np.float64), np.asarray(scale, dtype=np.float64), np.asarray(usable)


def _joint(R_A: Array, t_A: Array, R_B: Array, t_B: Array) -> tuple[Array, Array, float]:
    """The paper's homogeneous 13-unknown system (module docstring): R_X, t_X and s."""
    m = len(R_A)
    L_A = float(np.sqrt(np.mean(np.einsum("mi,mi->m", t_A, t_A)))) or 1.0
    L_B = float(np.sqrt(np.mean(np.einsum("mi,mi->m", t_B, t_B)))) or 1.0
    C = np.zeros((m, 12, 13))
    C[:, :9, :9] = rotation_rows(R_A, R_B).reshape(m, 9, 9)
    C[:, 9:, :9] = np.einsum("ij,kb->kijb", np.eye(3), t_B / L_B).reshape(m, 3, 9)
    C[:, 9:, 9:12] = np.eye(3) - R_A
    C[:, 9:, 12] = -t_A / L_A
    s, vt = _right_singular(C.reshape(12 * m, 13))
    check_rank(
        s,
        12,
        "Andreff with scale (joint): the homogeneous system in (vec R_X, t_X / s, 1 / s) has a null space of "
        "more than one dimension",
        "the rotation axes of the motions are all parallel (or nothing rotates), or the camera motions all rotate "
        "about one common point (pure rotations: no translation fixes the scale). Add motions that rotate about "
        "at least two different axes and that move the camera's centre, or give the scale.",
    )
    v = vt[-1]
    lam = float(np.cbrt(np.linalg.det(v[:9].reshape(3, 3))))
    if lam == 0 or v[12] == 0:
        raise DegenerateMotionError(
            "Andreff with scale (joint): the null vector gives no rotation or no scale (its rotation block is "
            "singular or its last entry zero): the motions do not determine X and the camera scale. Add motions "
            "that rotate about at least two different axes and that move the camera's centre, or give the scale."
        )
    R_X = project_rotations(v[:9].reshape(3, 3) / lam)
    # v = λ (vec R_X, t_X / (s L_B), L_A / (s L_B)): s = L_A / (L_B u), t_X = w L_A / u.
    u, w = v[12] / lam, v[9:12] / lam
    return R_X, w * L_A / u, L_A / (L_B * u)


def solve_andreff_scaled(A: Any, B: Any, *, joint: bool = False) -> ScaledSolution:
    """X of ``A_k X = X B_k`` and the scale s of B's translations (``t_metric = s t_B``), Andreff et al. (2001).

    Parameters
    ----------
    A, B : array_like, shape (M, 8)
        Unit dual quaternions ``(rw, rx, ry, rz, dw, dx, dy, dz)`` of the motions,
        M >= 2; A's translations in the metric (robot's) unit, B's in the camera's own
        unit.  The sign of each is free.
    joint : bool, default False
        False: the rotation first, then ``(t_X, s)`` by least squares.  True: the
        paper's homogeneous system in 13 unknowns (module docstring).

    Returns
    -------
    ScaledSolution
        ``X`` ``(8,)`` (real part ``w >= 0``, translation in A's unit) and ``scale``.

    Raises
    ------
    DegenerateMotionError
        If the rotation axes are all parallel (or nothing rotates), or the camera
        motions all rotate about one common point (no translation fixes s).
    ShapeError, NonFiniteError
        For inputs that are not ``(M, 8)`` with M >= 2, or hold NaN or inf.

    Notes
    -----
    A scale that comes out negative means data that are not a scaled AX = XB (a
    camera file that stores inverse poses, a wrong setup): it is returned as it is.
    """
    A, B = as_motions(A, B)
    R_A, t_A = rotations_translations(A)
    R_B, t_B = rotations_translations(B)
    if joint:
        R_X, t_X, scale = _joint(R_A, t_A, R_B, t_B)
    else:
        s, vt = _right_singular(rotation_rows(R_A, R_B))
        check_rank(
            s,
            8,
            "Andreff with scale: the rotation system (I9 - R_A ⊗ R_B) vec R_X = 0 has a null space of more than "
            "one dimension",
            "the rotation axes of the motions are all parallel (or nothing rotates), so the rotation of X about "
            "that axis is undetermined. Add motions that rotate about at least two different axes.",
        )
        R_X = project_rotations(vt[-1].reshape(3, 3))
        t_X, scale = solve_translation_and_scale(R_A, t_A, t_B, R_X, "Andreff with scale")
    q_X = np.asarray(_core.mattoq(R_X), dtype=np.float64)
    return ScaledSolution(from_rotation_translation(q_X, np.asarray(t_X, dtype=np.float64)), float(scale))
