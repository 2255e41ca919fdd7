"""Daniilidis (1999): hand-eye calibration AX = XB with dual quaternions, as the seed derives it.

For a motion pair ``A X = X B`` with unit dual quaternions ``a + ε a'``,
``b + ε b'`` and the unknown ``x + ε x'``, the scalar parts of a and b are equal
(the rotation angle and pitch are invariants of the screw), and the vector parts
give six linear equations in the eight unknowns::

    [ a - b     [a + b]x    0        0        ] [x  ]
    [ a' - b'   [a' + b']x  a - b    [a + b]x ] [x' ] = 0.

The steps of :func:`solve_daniilidis`, one function each:

1. :func:`align_signs`: q and -q are the same motion; take the sign of B whose real
   scalar part is closest to A's.  (For motions near a half turn both scalar parts
   are about zero and the choice is left to noise: after a first solve,
   :func:`realign_signs` re-picks each sign from the estimate and the system is
   solved once more if any changed.)
2. :func:`stack_motion_equations`: stack the 6 x 8 blocks into C (6N x 8), and take
   its SVD.
3. Exactly two singular values must be near zero (the null space is the
   two-dimensional family ``λ1 v7 + λ2 v8``); :func:`check_null_space` tests the
   third-smallest against the largest with a scale-free threshold.
4. :func:`unit_null_combination`: fix λ1, λ2 by the two unit constraints: the
   quadratic ``s² u1.v1 + s (u1.v2 + u2.v1) + u2.v2 = 0`` in ``s = λ1 / λ2``, the root
   that maximises ``s² u1.u1 + 2 s u1.u2 + u2.u2`` (divided by ``s² + 1``, which makes
   the choice scale-free; see the function), then ``λ2 = 1 / sqrt(that value)``,
   ``λ1 = s λ2``.

Conditioning: all translations are divided by one length scale (ten times their RMS,
see :func:`length_scale`) before the solve and X's translation is multiplied by it
afterwards, so that the answer (and every singular value) is the same in metres and
millimetres.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ... import _core
from ...errors import DegenerateMotionError
from ._steps import align_signs, skew

__all__ = [
    "DaniilidisSolution",
    "align_signs",
    "check_null_space",
    "length_scale",
    "realign_signs",
    "skew",
    "solve_daniilidis",
    "stack_motion_equations",
    "unit_null_combination",
]

Array = NDArray[np.float64]

#: The third-smallest singular value of the scaled C must exceed this fraction of the
#: largest; below it the null space is more than two-dimensional (the motions do not
#: determine X).  The matrix is scale-free after conditioning, so this is unit-free.
NULL_SPACE_RTOL = 1e-9


class DaniilidisSolution(NamedTuple):
    """The unit dual quaternion X of AX = XB and the singular values of the stacked system."""

    X: Array  # (8,)
    singular_values: Array  # (8,), descending, of the conditioned C


#: Translations are divided by this many times their RMS before the solve.
CONDITIONING_FACTOR = 10.0


def length_scale(A: Array, B: Array) -> float:
    """The length that conditions the problem: ten times the RMS translation of the motions ``(N, 8)``.

    Dividing by any multiple of a length of the data makes the answer unit-free.  The
    factor weights the two halves of each 6 x 8 block: the rotation rows are exact up
    to the rotation noise, while the translation rows carry the rotation noise times
    the lever arm as well, so they are given a tenth of the weight of the RMS choice.
    Measured on simulated eye-in-hand data (10 poses, OpenCV's noise protocol): the
    rotation error falls from 0.0068 to 0.0025 rad, the translation error is unchanged
    (larger factors change nothing more).  1 when all translations are zero.
    """
    t = np.concatenate([_core.dqtrans(A), _core.dqtrans(B)])
    rms = float(np.sqrt(np.mean(np.einsum("ij,ij->i", t, t))))
    return CONDITIONING_FACTOR * rms if rms > 0 else 1.0


def realign_signs(A: Array, B: Array, x: Array) -> tuple[Array, bool]:
    """Step 1 again, from an estimate x: the sign of each B that makes ``A x = x B`` hold best.

    Near a half turn the real scalar parts are both about zero and step 1's choice is
    left to rounding or noise; the estimate decides it instead.  Returns the
    realigned B and whether any sign changed.
    """
    ax = _core.dqmul(A, x)
    xb = _core.dqmul(x, B)
    flip = np.einsum("ij,ij->i", ax + xb, ax + xb) < np.einsum("ij,ij->i", ax - xb, ax - xb)
    return np.where(flip[:, None], -B, B), bool(flip.any())


def stack_motion_equations(A: Array, B: Array) -> Array:
    """Step 2: the ``(6N, 8)`` matrix C of the seed, one 6 x 8 block per motion."""
    a, ad = A[:, 1:4], A[:, 5:8]
    b, bd = B[:, 1:4], B[:, 5:8]
    n = len(A)
    C = np.zeros((n, 6, 8))
    C[:, :3, 0] = a - b
    C[:, :3, 1:4] = skew(a + b)
    C[:, 3:, 0] = ad - bd
    C[:, 3:, 1:4] = skew(ad + bd)
    C[:, 3:, 4] = a - b
    C[:, 3:, 5:8] = skew(a + b)
    return C.reshape(6 * n, 8)


def check_null_space(singular_values: Array) -> None:
    """Step 3: raise :class:`DegenerateMotionError` unless exactly two singular values are near zero."""
    s = singular_values
    if s[0] == 0 or s[5] <= NULL_SPACE_RTOL * s[0]:
        raise DegenerateMotionError(
            "The motions do not determine X: the stacked motion equations have a null space of more than "
            f"two dimensions (singular values {np.array2string(s / s[0], precision=2)} relative to the largest). "
            "Add motions that rotate about at least two different axes."
        )


def unit_null_combination(v7: Array, v8: Array) -> Array:
    """Step 4: the unit dual quaternion ``λ1 v7 + λ2 v8`` (both unit constraints hold).

    v7 and v8 are ``(..., 8)``: many null spaces are combined at once (the robust
    start solves its minimal sets together).  ``v7 = (u1, v1)``, ``v8 = (u2, v2)`` (real, dual halves).  The second unit
    constraint gives ``s² u1.v1 + s (u1.v2 + u2.v1) + u2.v2 = 0`` in ``s = λ1 / λ2``
    (solved without cancellation).  Of the two roots, the one whose combination
    ``s v7 + v8`` has the larger real part is kept; ``λ2 = 1 / sqrt(s² u1.u1 + 2 s u1.u2
    + u2.u2)`` and ``λ1 = s λ2`` then make the real part unit.

    The seed compares ``s² u1.u1 + 2 s u1.u2 + u2.u2`` itself; here it is divided by
    ``|s v7 + v8|² = s² + 1``, the real part's share of the unit null vector.  Without
    noise the choice is the same (one root's value is exactly zero); with noise the
    undivided value can favour a spurious root with a large |s| whose real part is
    nearly zero (seen in simulation: a 180-degree, kilometre-scale wrong X).  When
    ``u1.v1 = 0`` one root is at infinity, the combination v7 alone.  A slightly
    negative discriminant (noise) is taken as zero.
    """
    v7, v8 = np.asarray(v7, dtype=np.float64), np.asarray(v8, dtype=np.float64)
    u1, w1 = v7[..., :4], v7[..., 4:]
    u2, w2 = v8[..., :4], v8[..., 4:]
    a = np.einsum("...i,...i->...", u1, w1)
    b = np.einsum("...i,...i->...", u1, w2) + np.einsum("...i,...i->...", u2, w1)
    c = np.einsum("...i,...i->...", u2, w2)
    # Two candidate combinations with the second unit constraint satisfied, and which
    # of them exist: a = 0 has the root at infinity (v7 itself) and, if b != 0, -c / b;
    # otherwise the two roots q / a and c / q (Citardauq: no cancellation in either),
    # or the single root 0 when q = 0.
    disc = np.sqrt(np.maximum(b * b - 4 * a * c, 0.0))
    q = -0.5 * (b + np.copysign(disc, b))
    has_second = np.where(a == 0, b != 0, q != 0)
    with np.errstate(divide="ignore", invalid="ignore"):  # the infinite roots are not used
        s1 = np.where(a == 0, 0.0, np.where(q != 0, q / a, 0.0))
        s2 = np.where(has_second, np.where(a == 0, -c / b, c / q), 0.0)
    first = np.where((a == 0)[..., None], v7, s1[..., None] * v7 + v8)
    second = s2[..., None] * v7 + v8

    def share(x: Array) -> Array:
        return np.einsum("...i,...i->...", x[..., :4], x[..., :4]) / np.einsum("...i,...i->...", x, x)

    # The first candidate wins ties, as the first of a list would.
    pick_second = has_second & (np.where(has_second, share(second), -np.inf) > share(first))
    x = np.where(pick_second[..., None], second, first)
    # λ2 = 1 / sqrt(s² u1.u1 + 2 s u1.u2 + u2.u2): the real part's norm of s v7 + v8.
    return x / np.sqrt(np.einsum("...i,...i->...", x[..., :4], x[..., :4]))[..., None]


#: Real scalar parts below this (|cos(θ/2)| < 0.1: within ~11 degrees of a half turn)
#: leave the sign of B to noise; such motions are sign-aligned from a first estimate.
HALF_TURN_SCALAR = 0.1


def _null_solution(A: Array, B: Array) -> tuple[Array, Array]:
    """Steps 2-4 on sign-aligned, conditioned motions: the unit null combination and the singular values."""
    C = stack_motion_equations(A, B)
    _, sv, vt = np.linalg.svd(C, full_matrices=False)
    check_null_space(sv)
    return unit_null_combination(vt[6], vt[7]), sv


def solve_daniilidis(A: Any, B: Any) -> DaniilidisSolution:
    """X of ``A_i X = X B_i`` from ``(N, 8)`` unit dual quaternions of the motions (N >= 2).

    Returns the unit dual quaternion of X (real part ``w >= 0``) and the eight
    singular values of the conditioned system, largest first.
    """
    A = np.asarray(A, dtype=np.float64)
    B = np.asarray(B, dtype=np.float64)
    scale = length_scale(A, B)
    A, B = align_signs(A, B)
    A = np.concatenate([A[:, :4], A[:, 4:] / scale], axis=1)
    B = np.concatenate([B[:, :4], B[:, 4:] / scale], axis=1)
    # Motions within ~11 degrees of a half turn have real scalar parts near zero, so
    # step 1 cannot tell their signs: solve without them first when the others suffice.
    ambiguous = np.abs(A[:, 0]) < HALF_TURN_SCALAR
    if ambiguous.any() and (~ambiguous).sum() >= 2:
        try:
            x = _null_solution(A[~ambiguous], B[~ambiguous])[0]
            B, _ = realign_signs(A, B, x)
        except DegenerateMotionError:
            pass
    for _ in range(2):
        x, sv = _null_solution(A, B)
        B, changed = realign_signs(A, B, x)
        if not changed:
            break
    x = _core.dqnormalize(x)  # clears rounding only: both constraints hold already
    if x[0] < 0:
        x = -x
    x = np.concatenate([x[:4], x[4:] * scale])
    return DaniilidisSolution(x, sv)
