"""Steps shared by the closed-form hand-eye solvers: input checks, signs, rank tests, least squares.

Each solver module (:mod:`.daniilidis`, :mod:`.tsai`, :mod:`.park`, :mod:`.horaud`,
:mod:`.andreff` for ``A X = X B``; :mod:`.shah`, :mod:`.li` for ``A X = Y B``) keeps the
steps of its paper; what they have in common lives here, once:

- inputs: :func:`as_motions` (``(M, 8)`` motions), :func:`as_absolute_poses` (``(N, 8)``
  poses of ``A X = Y B``), :func:`rotations_translations`;
- signs: :func:`align_signs` (the seed's step 1) and :func:`consistent_signs` (its
  re-alignment from a first estimate, for the quaternion methods);
- linear algebra: :func:`skew`, :func:`check_rank`, :func:`svd_lstsq`,
  :func:`nearest_rotation`, :func:`rms_translation` (the unit-free length scale);
- the rotation-then-translation pattern of Tsai, Park and Horaud:
  :func:`solve_translation` and :func:`rotation_then_translation`;
- camera translations known up to scale (:mod:`.andreff_scaled`):
  :func:`translation_scale_system` and :func:`solve_translation_and_scale`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ... import _core
from ..._validation import check_finite, check_positive
from ...errors import DegenerateMotionError, ShapeError
from .._poses import as_pose_dqs, check_same_count

__all__ = [
    "MAX_SIGN_PASSES",
    "RANK_RTOL",
    "SIGN_TOL",
    "align_signs",
    "as_absolute_poses",
    "as_motions",
    "check_length_scale",
    "check_rank",
    "consistent_signs",
    "from_rotation_translation",
    "nearest_rotation",
    "pose_dq",
    "rms_translation",
    "rotation_then_translation",
    "rotations_translations",
    "skew",
    "solve_translation",
    "solve_translation_and_scale",
    "svd_lstsq",
    "translation_scale_system",
]

Array = NDArray[np.float64]
RotationStep = Callable[[Array, Array], Array]


def skew(v: Array) -> Array:
    """``[v]x``: the ``(..., 3, 3)`` cross-product matrices of ``(..., 3)`` vectors (``[v]x w = v x w``)."""
    out = np.zeros((*v.shape[:-1], 3, 3), dtype=v.dtype)
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def align_signs(A: Array, B: Array) -> tuple[Array, Array]:
    """The seed's step 1: A with ``w >= 0`` and B with the sign whose real scalar part is closest to A's."""
    A = np.where(A[:, :1] < 0, -A, A)
    flip = np.abs(A[:, 0] - B[:, 0]) > np.abs(A[:, 0] + B[:, 0])
    B = np.where(flip[:, None], -B, B)
    return A, B


#: Motions whose real scalar parts are both below this in magnitude (rotations within
#: about 1e-7 degrees of a half turn) do not take part in the first rotation estimate of
#: :func:`consistent_signs`: their scalar parts cannot decide the sign of B.
SIGN_TOL = 1e-9
#: At most this many re-solves of the rotation with the signs of the last estimate.
MAX_SIGN_PASSES = 3

#: A linear system counts as rank-deficient when its smallest singular value that
#: must be nonzero is at most this fraction of its largest.  Exact degenerate data
#: give ratios near 1e-16; every system tested this way is unit-free.
RANK_RTOL = 1e-9


def as_motions(A: Any, B: Any) -> tuple[Array, Array]:
    """The motions as float64 arrays ``(M, 8)``, checked for shape, count (M >= 2) and finiteness.

    Raises
    ------
    ShapeError
        If A or B is not ``(M, 8)``, their counts differ, or M < 2.
    NonFiniteError
        If A or B holds NaN or inf (naming the first bad motion).
    """
    arrays = []
    for name, value in (("A", A), ("B", B)):
        arr = np.asarray(value, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != 8:
            raise ShapeError(f"Expected `{name}` to have shape (M, 8), got {arr.shape}.")
        check_finite(arr, name, 1)
        arrays.append(arr)
    A_arr, B_arr = arrays
    if len(A_arr) != len(B_arr):
        raise ShapeError(f"`A` has {len(A_arr)} motions but `B` has {len(B_arr)}; they must be paired one to one.")
    if len(A_arr) < 2:
        raise ShapeError(f"AX = XB needs at least 2 motions with non-parallel rotation axes, got {len(A_arr)}.")
    return A_arr, B_arr


def rotations_translations(D: Array) -> tuple[Array, Array]:
    """Rotation matrices ``(M, 3, 3)`` and translations ``(M, 3)`` of unit dual quaternions ``(M, 8)``."""
    T = _core.dqtomat(D)
    return T[:, :3, :3], T[:, :3, 3]


def check_rank(singular_values: Array, rank: int, problem: str, explanation: str) -> None:
    """Raise :class:`DegenerateMotionError` unless a system has numerical rank >= `rank`.

    `singular_values` are in descending order; the test is
    ``s[rank - 1] > RANK_RTOL * s[0]``.  The message is `problem`, the singular values
    relative to the largest, then `explanation` (the causes and the remedy).
    """
    s = singular_values
    if len(s) >= rank and s[0] > 0 and s[rank - 1] > RANK_RTOL * s[0]:
        return
    rel = s / s[0] if len(s) and s[0] > 0 else s
    values = np.array2string(rel, precision=2, max_line_width=10**6)
    raise DegenerateMotionError(f"{problem} (singular values relative to the largest: {values}): {explanation}")


def svd_lstsq(C: Array, d: Array, problem: str, explanation: str) -> tuple[Array, Array]:
    """Least-squares solution of ``C x = d`` (C of full column rank) and the singular values of C.

    Raises :class:`DegenerateMotionError` (see :func:`check_rank`) if C is rank-deficient.
    """
    u, s, vt = np.linalg.svd(C, full_matrices=False)
    check_rank(s, C.shape[1], problem, explanation)
    return vt.T @ ((u.T @ d) / s), s


def solve_translation(R_A: Array, t_A: Array, t_B: Array, R_X: Array, method: str) -> Array:
    """Step 3: the least-squares ``t_X`` of ``(R_A - I) t_X = R_X t_B - t_A`` (all M motions stacked).

    Parameters
    ----------
    R_A : (M, 3, 3) rotations of A.
    t_A, t_B : (M, 3) translations of A and B.
    R_X : (3, 3) the rotation of X found before.
    method : the method's name, for the error message.

    Raises
    ------
    DegenerateMotionError
        If the stacked ``R_A - I`` has rank < 3 (all rotation axes parallel, or no
        rotation): X's translation along the common axis is then undetermined.
    """
    C = (R_A - np.eye(3)).reshape(-1, 3)
    d = (t_B @ R_X.T - t_A).reshape(-1)
    t, _ = svd_lstsq(
        C,
        d,
        f"{method}: the translation system (R_A - I) t_X = R_X t_B - t_A is rank-deficient",
        "the rotation axes of the motions are all parallel (or nothing rotates), so the translation of X along "
        "that axis is undetermined. Add motions that rotate about at least two different axes.",
    )
    return t


def translation_scale_system(R_A: Array, t_A: Array, t_B: Array, R_X: Array) -> tuple[Array, Array, Array]:
    """The linear system ``[R_A - I | -R_X t_B / L] (t_X, s L) = -t_A`` of ``(t_X, s)`` (camera up to scale).

    With ``t_B`` in the camera's own unit and ``s t_B`` metric, the translation part
    of ``A X = X B`` is ``R_A t_X + t_A = s R_X t_B + t_X``: linear in ``(t_X, s)``
    once ``R_X`` is known.  The scale's column is divided by ``L = rms(t_B)`` (so every
    column is a length in the robot's unit or unit-free, whatever the camera's unit);
    all arrays may carry leading batch axes.

    Parameters
    ----------
    R_A : (..., M, 3, 3) rotations of A.
    t_A, t_B : (..., M, 3) translations of A (robot unit) and B (camera unit).
    R_X : (..., 3, 3) the rotation of X.

    Returns
    -------
    C : (..., 3M, 4) the matrix; d : (..., 3M) the right side; L : (...) the column scale
    (1 where every t_B is zero).
    """
    m = R_A.shape[-3]
    L = np.sqrt(np.mean(np.einsum("...mi,...mi->...m", t_B, t_B), axis=-1))
    L = np.where(L > 0, L, 1.0)
    col = -np.einsum("...ij,...mj->...mi", R_X, t_B) / L[..., None, None]
    C = np.concatenate([R_A - np.eye(3), col[..., None]], axis=-1)
    return C.reshape(*C.shape[:-3], 3 * m, 4), -t_A.reshape(*t_A.shape[:-2], 3 * m), L


def solve_translation_and_scale(R_A: Array, t_A: Array, t_B: Array, R_X: Array, method: str) -> tuple[Array, float]:
    """The least-squares ``t_X`` and camera scale s of ``R_A t_X + t_A = s R_X t_B + t_X`` (all M motions).

    The step that replaces :func:`solve_translation` when the camera's translations
    ``t_B`` are known up to a factor s (``t_metric = s t_B``); see
    :func:`translation_scale_system`.

    Raises
    ------
    DegenerateMotionError
        If the system has rank < 4: the rotation axes are all parallel (or nothing
        rotates), or the camera motions all rotate about one common point (no camera
        translation fixes s).
    """
    C, d, L = translation_scale_system(R_A, t_A, t_B, R_X)
    x, _ = svd_lstsq(
        C,
        d,
        f"{method}: the system (R_A - I) t_X - s R_X t_B = -t_A of the translation and the camera scale is "
        "rank-deficient",
        "the rotation axes of the motions are all parallel (or nothing rotates), or the camera motions all rotate "
        "about one common point (pure rotations, no translation that fixes the scale). Add motions that rotate "
        "about at least two different axes and that move the camera's centre, or give the scale.",
    )
    return x[:3], float(x[3] / L)


def consistent_signs(A: Array, B: Array, rotation: Callable[[Array, Array], Array]) -> tuple[Array, Array, Array]:
    """Step 1 of the quaternion methods: B's signs consistent with ``q_A q_X = q_X q_B``, and that ``q_X``.

    Parameters
    ----------
    A, B : (M, 8) unit dual quaternions of the motions.
    rotation : the method's rotation step: ``rotation(A, B)`` gives X's unit rotation
        quaternion ``(4,)`` from sign-consistent motions, or raises
        :class:`DegenerateMotionError`.

    Returns
    -------
    A, B, q_X
        A with ``w >= 0``, B with the consistent signs, and the rotation quaternion
        of X solved from them.

    Notes
    -----
    1. :func:`~dualquat.handeye.closed_form._steps.align_signs`: the sign of B whose real scalar
       part is closest to A's.
    2. ``q_X`` from the motions with ``max(|w_A|, |w_B|) > SIGN_TOL`` (all motions if
       there are none or these alone are degenerate).
    3. Every B takes the sign with ``(q_A q_X) · (q_X q_B) >= 0``; if any sign changed,
       ``q_X`` is solved again from all motions, and so on, at most
       :data:`MAX_SIGN_PASSES` times.
    """
    A, B = align_signs(A, B)
    decided = np.maximum(np.abs(A[:, 0]), np.abs(B[:, 0])) > SIGN_TOL
    if decided.all() or not decided.any():
        decided[:] = True
        q_X = rotation(A, B)
    else:
        try:
            q_X = rotation(A[decided], B[decided])
        except DegenerateMotionError:
            q_X = rotation(A, B)
    for _ in range(MAX_SIGN_PASSES):
        agree = np.einsum("ij,ij->i", _core.qmul(A[:, :4], q_X), _core.qmul(q_X, B[:, :4]))
        flip = agree < 0
        if not flip.any() and decided.all():
            break
        B = np.where(flip[:, None], -B, B)
        decided[:] = True
        q_X = rotation(A, B)
    return A, B, q_X


def from_rotation_translation(q: Array, t: Array) -> Array:
    """The unit dual quaternion ``(8,)`` of rotation q (unit quaternion) and translation t, with real ``w >= 0``."""
    q = q if q[0] >= 0 else -q
    return np.asarray(_core.dqfromrt(q, t), dtype=np.float64)


def rotation_then_translation(A: Any, B: Any, rotation: RotationStep, method: str) -> Array:
    """X of ``A_k X = X B_k`` from a method's rotation step, then the shared least-squares translation.

    The pattern of Tsai-Lenz, Park-Martin and Horaud-Dornaika: :func:`as_motions`,
    :func:`consistent_signs` with the method's `rotation` step, :func:`solve_translation`.

    Parameters
    ----------
    A, B : array_like, shape (M, 8)
        Unit dual quaternions ``(rw, rx, ry, rz, dw, dx, dy, dz)`` of the motions,
        ``A_k X = X B_k``, M >= 2; the sign of each is free (q and -q are the same
        motion).

    Returns
    -------
    ndarray, shape (8,)
        The unit dual quaternion of X, real part ``w >= 0``, translation in the unit
        of the inputs.

    Raises
    ------
    DegenerateMotionError
        From the rotation step, or if the translation system is rank-deficient.
    ShapeError, NonFiniteError
        For inputs that are not ``(M, 8)`` with M >= 2, or hold NaN or inf.

    Other parameters: `rotation` gives X's unit quaternion ``(4,)`` from sign-consistent
    motions; `method` names the method in error messages.
    """
    A, B = as_motions(A, B)
    A, B, q_X = consistent_signs(A, B, rotation)
    R_X = np.asarray(_core.qtomat(q_X), dtype=np.float64)
    R_A, t_A = rotations_translations(A)
    _, t_B = rotations_translations(B)
    return from_rotation_translation(q_X, solve_translation(R_A, t_A, t_B, R_X, method))


def pose_dq(R: Array, t: Array) -> Array:
    """The unit dual quaternion ``(8,)`` (real ``w >= 0``) of the rotation matrix R and translation t."""
    return np.asarray(_core.dqfromrt(_core.mattoq(R), t), dtype=np.float64)


def nearest_rotation(M: Array) -> Array:
    """The rotation closest to a 3 x 3 matrix in the Frobenius norm: ``U diag(1, 1, det(U Vᵀ)) Vᵀ``."""
    U, _, Vt = np.linalg.svd(M)
    d = np.sign(np.linalg.det(U @ Vt)) or 1.0
    return np.asarray((U * np.array([1.0, 1.0, d])) @ Vt, dtype=np.float64)


def rms_translation(*translations: Array) -> float:
    """The RMS length of all the ``(M, 3)`` translations given (1 if they are all zero)."""
    t = np.concatenate(translations)
    rms = float(np.sqrt(np.mean(np.einsum("ij,ij->i", t, t))))
    return rms if rms > 0 else 1.0


def check_length_scale(length_scale: Any) -> float:
    """A user's `length_scale`: a positive finite number, else :class:`DualQuatError`."""
    return check_positive(length_scale, "length_scale")


def as_absolute_poses(A: Any, B: Any) -> tuple[Array, Array, Array, Array]:
    """Validate the absolute poses of ``A_i X = Y B_i`` (N >= 3); their rotations and translations.

    A and B are ``(N, 8)`` unit dual quaternions or ``(N, 4, 4)`` rigid transforms.
    Returns ``R_A (N, 3, 3), t_A (N, 3), R_B, t_B``.
    """
    Aq = as_pose_dqs(A, "A")
    Bq = as_pose_dqs(B, "B")
    check_same_count(Aq, Bq, "A", "B")
    if len(Aq) < 3:
        raise ShapeError(f"AX = YB needs at least 3 poses (rotating about two different axes), got {len(Aq)}.")
    TA = _core.dqtomat(Aq)
    TB = _core.dqtomat(Bq)
    return TA[:, :3, :3], TA[:, :3, 3], TB[:, :3, :3], TB[:, :3, 3]
