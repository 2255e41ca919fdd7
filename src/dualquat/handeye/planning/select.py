"""Choosing poses: optimal-design criteria, greedy selection with rank-6 updates, and exchange.

A design is a set of candidate poses; its information is ``F = F_0 + Σ A_iᵀ A_i``
(``F_0`` the prior: the poses already recorded), each ``A_i`` ``(6, 12)`` the
candidate's whitened Jacobian (:mod:`.information`), and ``M = F⁻¹``.  Two criteria of
the covariance of X, ``P_X = M_XX`` (Y a nuisance parameter), are minimised:

- ``"A"``: ``tr(W P_X)`` with ``W = diag(w)``, ``w`` six weights (rotation, then
  translation): the weighted mean squared error of X;
- ``"D"``: ``log det P_X`` (often called Ds-optimality): the volume of X's
  confidence ellipsoid, blind to units.

**Rank-6 updates.**  Adding candidate i changes ``M`` by Woodbury's identity,
``M' = M - M A_iᵀ S_i⁻¹ A_i M`` with ``S_i = I_6 + A_i M A_iᵀ``.  With
``V_i = A_i M_{:,X}`` ``(6, 6)`` the criteria drop by

- A: ``tr(S_i⁻¹ V_i W V_iᵀ)``;
- D: ``log det S_i - log det(S_i - V_i P_X⁻¹ V_iᵀ)`` (Sylvester's determinant identity),
  where ``S_i - V_i P_X⁻¹ V_iᵀ = I + A_Y,i F_YY⁻¹ A_Y,iᵀ`` is formed from the
  information's Y block (no cancellation while X is barely determined),

so one 12 x 12 inverse and a batch of 6 x 6 Cholesky factorisations score every candidate.

**Greedy** selection adds, n times, the candidate with the largest drop.  It is not
enough: with 8 poses of 1,000 its designs are hardly better than the usual rule of
spreading the rotations (:func:`max_min_rotation`; calibrated X errors 0.94x to 1.07x
the rule's), because its first picks, made when X is still barely determined, are bad
members of the final set.  **Exchange**
(Fedorov 1972; Cook and Nachtsheim 1980) then visits each chosen pose in turn, takes
it out (the exact inverse of the remaining information), and puts in the candidate
that makes the criterion smallest, which may be the one taken out; it stops when a
whole pass changes nothing.  Every accepted swap lowers the criterion, so it ends at a
design no single swap can improve.  On the simulator's scenes (8 of 1,000) the
predicted sigma of the exchanged designs is 0.88-0.90x the rule's (greedy alone:
0.97x); five restarts from random designs find nothing better in most scenes, and
at most 2 % better in the criterion in the others (``benchmarks/handeye_planning.py``).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from itertools import islice

import numpy as np
from numpy.typing import NDArray

__all__ = ["CRITERIA", "Criterion", "additions", "exchange", "greedy", "max_min_rotation", "order"]

Array = NDArray[np.float64]

#: The design criteria :func:`dualquat.handeye.plan_poses` accepts.
CRITERIA = ("A", "D")
#: A swap is taken only if it lowers the criterion by more than this (relative for A,
#: absolute in log det for D): smaller changes are rounding.
IMPROVEMENT = 1e-9
#: Exchange stops after this many passes even if swaps still improve (8 of 1,000 on the
#: simulator's scenes: 2 to 4 passes, the last one swapping nothing).
MAX_PASSES = 30


@dataclass(frozen=True, eq=False)
class Criterion:
    """An optimal-design criterion of X's covariance.

    Attributes
    ----------
    kind : {"A", "D"}
    weights : ndarray, shape (6,)
        For "A": the weights of the variances of X's rotation (radians², three) and
        translation (length², three); unused by "D".
    """

    kind: str
    weights: Array

    def value(self, F: Array) -> float:
        """The criterion of the information `F` ``(12, 12)``."""
        if self.kind == "A":
            return float(self.weights @ np.diag(np.linalg.inv(F))[:6])
        # log det P_X = log det F_YY - log det F (Schur complement), without forming P_X
        return float(np.linalg.slogdet(F[6:, 6:])[1] - np.linalg.slogdet(F)[1])

    def drops(self, A: Array, F: Array) -> Array:
        """How much adding each candidate ``A`` ``(N, 6, 12)`` would lower :meth:`value` of `F`, ``(N,)``."""
        M = np.linalg.inv(F)
        # One (6N x 12) product rather than N small ones; M is symmetric, so
        # AM[:, :, :6] = A M_{:,X}.
        AM = (A.reshape(-1, 12) @ M).reshape(A.shape)
        S = AM @ np.swapaxes(A, -1, -2)
        S += np.eye(6)
        V = AM[:, :, :6]
        if self.kind == "A":
            # tr(S⁻¹ V W Vᵀ) = |L⁻¹ V W^½|², S = L Lᵀ: a batched Cholesky factorisation and
            # forward substitution take half the time of a batched general solve.
            Z = _forward_substitution(np.asarray(np.linalg.cholesky(S), dtype=np.float64), V)
            return np.asarray(np.einsum("nij,nij,j->n", Z, Z, self.weights), dtype=np.float64)
        # S - V P_X⁻¹ Vᵀ = I + A_Y F_YY⁻¹ A_Yᵀ (the Y block of the conditional covariance
        # given X is F_YY⁻¹): formed from F, it suffers no cancellation when M is huge.
        A_Y = A[:, :, 6:]
        Q = (A_Y.reshape(-1, 6) @ np.linalg.inv(F[6:, 6:])).reshape(A_Y.shape) @ np.swapaxes(A_Y, -1, -2)
        Q += np.eye(6)
        return _logdet(S) - _logdet(Q)

    def improves(self, new: float, old: float) -> bool:
        """Whether `new` is smaller than `old` by more than rounding."""
        if self.kind == "A":
            return new < old - IMPROVEMENT * abs(old)
        return new < old - IMPROVEMENT


def _forward_substitution(L: Array, V: Array) -> Array:
    """``L⁻¹ V`` for lower-triangular ``L`` ``(N, k, k)`` and ``V`` ``(N, k, m)``, row by row over the batch."""
    Z = np.empty_like(V)
    for i in range(V.shape[1]):
        row = V[:, i] - np.einsum("nk,nkc->nc", L[:, i, :i], Z[:, :i]) if i else V[:, i]
        Z[:, i] = row / L[:, i, i, None]
    return Z


def _logdet(S: Array) -> Array:
    """``log det`` of symmetric positive definite ``(N, k, k)`` matrices (Cholesky)."""
    L = np.linalg.cholesky(S)
    return np.asarray(2.0 * np.log(np.diagonal(L, axis1=-2, axis2=-1)).sum(axis=-1), dtype=np.float64)


def _information(A: Array, chosen: Sequence[int], prior: Array) -> Array:
    if not len(chosen):
        return prior.copy()
    Ac = A[np.asarray(chosen, dtype=np.intp)]
    return prior + np.einsum("nia,nib->ab", Ac, Ac)


def additions(
    A: Array,
    prior: Array,
    criterion: Criterion,
    start: Sequence[int] = (),
    allowed: NDArray[np.bool_] | None = None,
) -> Iterator[int]:
    """Greedy additions after `start`, one at a time: each the allowed candidate that lowers the criterion most.

    Parameters
    ----------
    A : ndarray, shape (N, 6, 12)
        The candidates' whitened Jacobians.
    prior : ndarray, shape (12, 12)
        Information already there; positive definite (regularise a singular one).
    criterion : Criterion
    start : sequence of int
        Candidates already chosen (never chosen again).
    allowed : ndarray of bool, shape (N,), optional
        The candidates that may be added (all by default).

    Yields
    ------
    int
        The next candidate, until none is left.
    """
    free = np.ones(len(A), dtype=bool) if allowed is None else np.array(allowed, dtype=bool)
    free[list(start)] = False
    F = _information(A, start, prior)
    while free.any():
        drops = criterion.drops(A, F)
        drops[~free] = -np.inf
        i = int(np.argmax(drops))
        free[i] = False
        F = F + A[i].T @ A[i]
        yield i


def greedy(
    A: Array,
    n: int,
    prior: Array,
    criterion: Criterion,
    start: Sequence[int] = (),
    allowed: NDArray[np.bool_] | None = None,
) -> list[int]:
    """`start` followed by `n` greedy :func:`additions` (at most the allowed candidates left), in the order added."""
    return [int(i) for i in start] + list(islice(additions(A, prior, criterion, start, allowed), n))


def exchange(
    A: Array,
    chosen: Sequence[int],
    prior: Array,
    criterion: Criterion,
    allowed: NDArray[np.bool_] | None = None,
    max_passes: int = MAX_PASSES,
) -> list[int]:
    """Improve a design by single swaps (Fedorov exchange) until no swap lowers the criterion.

    Each chosen pose in turn is taken out and replaced by the allowed candidate that
    makes the criterion smallest with the others (itself, when nothing is better).
    Returns the design in the positions of `chosen` (a swapped-in pose takes the place
    of the one it replaced); its criterion is never larger than that of `chosen`.
    """
    design = [int(i) for i in chosen]
    free = np.ones(len(A), dtype=bool) if allowed is None else np.array(allowed, dtype=bool)
    F = _information(A, design, prior)
    current = criterion.value(F)
    for _ in range(max_passes):
        swapped = False
        for pos in range(len(design)):
            j = design[pos]
            F_rest = F - A[j].T @ A[j]
            values = criterion.value(F_rest) - criterion.drops(A, F_rest)
            taken = np.array(design[:pos] + design[pos + 1 :], dtype=np.intp)
            values[taken] = np.inf
            values[~free] = np.inf
            i = int(np.argmin(values))
            if i == j:
                continue
            F_new = F_rest + A[i].T @ A[i]
            new = criterion.value(F_new)  # exact, not the rank-6 prediction
            if criterion.improves(new, current):
                design[pos], F, current, swapped = i, F_new, new, True
        if not swapped:
            break
    return design


def order(A: Array, design: Sequence[int], prior: Array, criterion: Criterion) -> list[int]:
    """The poses of `design` in the order to record them: each the best next one (greedy within the design)."""
    members = np.asarray(design, dtype=np.intp)
    local = greedy(A[members], len(members), prior, criterion)
    return [int(members[k]) for k in local]


def max_min_rotation(T_base_gripper: Array, n: int, first: int = 0) -> list[int]:
    """The usual rule, as a baseline: spread the gripper rotations by greedy farthest-point selection.

    Starting from candidate `first`, each next pose is the candidate whose smallest
    rotation angle to the poses already chosen is largest.

    Parameters
    ----------
    T_base_gripper : ndarray, shape (N, 4, 4)
    n : int
        How many to choose (at most N).
    first : int
        The first pose.

    Returns
    -------
    list of int
        The chosen indices, in the order chosen.
    """
    R = np.asarray(T_base_gripper)[:, :3, :3]
    chosen = [int(first)]
    nearest = np.full(len(R), np.inf)
    for _ in range(n - 1):
        # angle between rotations: cos = (trace(R_cᵀ R) - 1) / 2
        cos = 0.5 * (np.einsum("ij,nij->n", R[chosen[-1]], R) - 1.0)
        nearest = np.minimum(nearest, np.arccos(np.clip(cos, -1.0, 1.0)))
        nearest[chosen] = -1.0
        chosen.append(int(np.argmax(nearest)))
    return chosen
