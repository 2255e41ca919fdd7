"""X of ``A_k X = X B_k`` when every motion turns about one axis (SCARA arms, planar robots): all but one component.

With every rotation of A about one direction ``a`` (in X's parent frame) and of B about
``b`` (in X's own frame), the translation of X along ``a`` leaves every equation
unchanged: it is undetermined, and no data can fix it.  Everything else is determined
when the motions also translate:

1. the axes: ``a`` and ``b`` from the sign-aligned motions' quaternion vector parts
   (their principal directions), oriented alike; ``R_X b = a``, so
   ``R_X = Rot(a, φ) R_0`` with ``R_0`` the smallest rotation taking b to a;
2. the rest of the rotation and the translation across the axis together: the
   translation equations ``(R_A - I) t_X = R_X t_B - t_A`` have no component along a;
   across it (in a basis of the plane perpendicular to a) they are linear in the two
   components of ``t_X`` and in ``(cos φ, sin φ)``, solved by least squares (two rows per
   motion), then φ from the angle of ``(cos φ, sin φ)`` and ``t_X`` once more with φ fixed;
3. the translation along a is set to 0 (the caller shifts it to a known value).

Pure rotations about the axis (no translation across it) leave φ undetermined too:
:class:`~dualquat.errors.DegenerateMotionError`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ... import _core
from ._steps import align_signs, as_motions, check_rank, from_rotation_translation, rotations_translations

__all__ = ["motion_axis", "oriented_axis", "solve_planar"]

Array = NDArray[np.float64]


def oriented_axis(v: Array) -> Array:
    """The unit direction ``(3,)`` sign-normalised so that its largest component is positive."""
    v = np.asarray(v, dtype=np.float64)
    v = v / np.linalg.norm(v)
    return -v if v[int(np.argmax(np.abs(v)))] < 0 else v


def motion_axis(vectors: Array) -> Array:
    """The principal direction ``(3,)`` of ``(M, 3)`` vectors, oriented along their sum."""
    _, _, vt = np.linalg.svd(vectors, full_matrices=False)
    axis = vt[0]
    return -axis if float(np.sum(vectors @ axis)) < 0 else axis


def _smallest_rotation(b: Array, a: Array) -> Array:
    """The rotation ``(3, 3)`` of smallest angle taking the unit vector b to the unit vector a."""
    axis = np.cross(b, a)
    s, c = float(np.linalg.norm(axis)), float(np.dot(a, b))
    if s < 1e-15:
        if c > 0:
            return np.eye(3)
        perpendicular = np.cross(b, np.eye(3)[int(np.argmin(np.abs(b)))])
        axis, angle = perpendicular / np.linalg.norm(perpendicular), np.pi
    else:
        axis, angle = axis / s, float(np.arctan2(s, c))
    return np.asarray(_core.qtomat(np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])))


def solve_planar(A: Any, B: Any) -> tuple[Array, Array]:
    """X of ``A_k X = X B_k`` for motions about one axis, with its translation along the axis set to 0.

    Parameters
    ----------
    A, B : array_like, shape (M, 8)
        Unit dual quaternions of the motions (M >= 2, either sign of each), every rotation
        of A about (nearly) one axis.

    Returns
    -------
    x : ndarray, shape (8,)
        The unit dual quaternion of X (real part ``w >= 0``), its translation along the
        axis 0.
    axis : ndarray, shape (3,)
        The common rotation axis of A in X's parent frame, the direction along which X's
        translation is undetermined (sign: its largest component positive, see
        :func:`oriented_axis`).

    Raises
    ------
    DegenerateMotionError
        If nothing rotates, or the motions do not translate across the axis (the
        rotation of X about the axis is then undetermined too).
    ShapeError, NonFiniteError
        For inputs that are not ``(M, 8)`` with M >= 2, or hold NaN or inf.
    """
    A, B = align_signs(*as_motions(A, B))
    a = motion_axis(A[:, 1:4])
    b = motion_axis(B[:, 1:4])
    R0 = _smallest_rotation(b, a)
    # A basis (e1, e2) of the plane across the axis, and the 2D coordinates of each motion.
    e1 = np.cross(a, np.eye(3)[int(np.argmin(np.abs(a)))])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    E = np.stack([e1, e2])  # (2, 3)
    R_A, t_A = rotations_translations(A)
    _, t_B = rotations_translations(B)
    M = E @ (R_A - np.eye(3)) @ E.T  # (M, 2, 2): R_A - I restricted to the plane
    v = (t_B @ R0.T) @ E.T  # (M, 2): R_0 t_B across the axis
    w = t_A @ E.T  # (M, 2)
    # Rot2D(φ) v = [[v1, -v2], [v2, v1]] (cos φ, sin φ)
    V = np.stack([np.stack([v[:, 0], -v[:, 1]], -1), np.stack([v[:, 1], v[:, 0]], -1)], axis=1)
    C = np.concatenate([M, -V], axis=2).reshape(-1, 4)
    d = -w.reshape(-1)
    _, s, _ = np.linalg.svd(C, full_matrices=False)
    check_rank(
        s,
        4,
        "planar: the translations across the common rotation axis do not determine X's rotation about it",
        "the motions must translate across the axis as well as rotate about it (a SCARA moving its arm, not "
        "only its wrist).",
    )
    z = np.linalg.lstsq(C, d, rcond=None)[0]
    phi = float(np.arctan2(z[3], z[2]))
    Rphi = np.asarray(_core.qtomat(np.concatenate([[np.cos(phi / 2)], np.sin(phi / 2) * a])))
    R_X = Rphi @ R0
    # The translation across the axis once more, with the rotation known.
    rhs = ((t_B @ R_X.T) - t_A) @ E.T  # (M, 2)
    t2 = np.linalg.lstsq(M.reshape(-1, 2), rhs.reshape(-1), rcond=None)[0]
    t_X = E.T @ t2
    q_X = np.asarray(_core.mattoq(R_X), dtype=np.float64)
    return from_rotation_translation(q_X, t_X), oriented_axis(a)
