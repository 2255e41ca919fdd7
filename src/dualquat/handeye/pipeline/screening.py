"""Stage 1 of the ``auto`` pipeline, screening: which poses agree with the others, before any solve.

The rotation angle θ and the pitch d = l . t of a motion are invariants of its screw,
so for every motion ``A X = X B`` they must be the same for A and B, whatever X is.
Each pose gets the median, over its motions with the other poses, of the normalized
disagreement (:func:`screw_consistency`); a pose with a gross error disagrees with
almost everyone.  The robust start samples consistent poses more often.

With the camera's translations known up to a factor s (``scaled=True``), the pitches
compare as ``d_A = s d_B``: s is first estimated robustly from them
(:func:`pitch_scale`), then the pitches of B are scaled by it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ... import _core
from ..pairs import select_pairs
from ..setups import motions

__all__ = ["pitch_scale", "screw_consistency"]

Array = NDArray[np.float64]


def _invariants(dq: Array) -> tuple[Array, Array]:
    """Rotation angle θ in [0, π] and pitch d = l . t of ``(M, 8)`` motions (d = |t| for pure translations)."""
    q = np.where(dq[:, :1] < 0, -dq[:, :4], dq[:, :4])
    n = np.linalg.norm(q[:, 1:], axis=1)
    theta = 2 * np.arctan2(n, q[:, 0])
    t = _core.dqtrans(dq)
    axis = q[:, 1:] / np.where(n > 0, n, 1.0)[:, None]
    d = np.where(n > 0, np.abs(np.einsum("ij,ij->i", axis, t)), np.linalg.norm(t, axis=1))
    return theta, d


def pitch_scale(da: Array, db: Array) -> float:
    """The robust factor s of ``d_A = s d_B`` between the pitches of paired motions (NaN if no ``d_B`` is positive).

    The least-absolute-deviations line through the origin: the median of the ratios
    ``d_A / d_B`` weighted by ``d_B`` (minimising ``Σ |d_A - s d_B|``), which half of
    the motions being spoiled cannot move far.
    """
    keep = db > 0
    if not keep.any():
        return float("nan")
    ratio, weight = da[keep] / db[keep], db[keep]
    order = np.argsort(ratio)
    cumulative = np.cumsum(weight[order])
    return float(ratio[order][np.searchsorted(cumulative, 0.5 * cumulative[-1])])


def screw_consistency(G: Array, C: Array, setup: str, max_pairs: int = 20000, scaled: bool = False) -> Array:
    """Per-pose inconsistency of the screw invariants, ``(N,)``: about 1 for good poses, large for gross errors.

    Parameters
    ----------
    G, C : (N, 8) unit dual quaternions of ``T_base_gripper`` and ``T_camera_target``.
    scaled : bool
        The camera's translations are known up to a factor: the pitches of the camera
        motions are scaled by :func:`pitch_scale` first.
    """
    n = len(G)
    pairs = select_pairs(n, "spread", max_pairs)
    A, B = motions(G, C, pairs, setup)
    ta, da = _invariants(A)
    tb, db = _invariants(B)
    if scaled:
        factor = pitch_scale(da, db)
        db = db * (factor if np.isfinite(factor) and factor > 0 else 1.0)
    e_theta = np.abs(ta - tb)
    e_d = np.abs(da - db)
    # Robust scales over all motions (the median motion is between two good poses).
    s_theta = np.median(e_theta) or 1.0
    s_d = np.median(e_d) or 1.0
    e = np.hypot(e_theta / s_theta, e_d / s_d) / np.sqrt(2)
    # Median over each pose's motions: sort the (pose, error) list once.
    pose = np.concatenate([pairs[:, 0], pairs[:, 1]])
    err = np.concatenate([e, e])
    order = np.lexsort((err, pose))
    pose, err = pose[order], err[order]
    starts = np.searchsorted(pose, np.arange(n))
    counts = np.bincount(pose, minlength=n)
    lo = starts + (counts - 1) // 2
    hi = starts + counts // 2
    return 0.5 * (err[lo] + err[hi])
