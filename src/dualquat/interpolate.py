"""Interpolation of rigid motions: screw power, ScLERP and dual-quaternion blending.

All functions take unit dual quaternions ``(..., 8)`` (see
:mod:`dualquat.dual_quaternion`) and broadcast over leading axes.

- :func:`power`: ``dq^t = exp(t log dq)``, the screw motion scaled along its own
  axis (t = 0.5 is "half the displacement").
- :func:`sclerp`: screw linear interpolation ``a (a* b)^t`` along the shortest path
  (b's sign is chosen so that the two real parts have a non-negative dot product):
  a constant-velocity screw motion from a (t = 0) to b (t = 1).
- :func:`blend`: dual-quaternion linear blending (DLB, Kavan et al. 2008) of N poses
  with weights, as used for skinning and trajectory smoothing: the weighted sum of
  sign-aligned dual quaternions, divided by its dual norm.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._validation import (
    UNIT_TOL,
    as_float_array,
    call_kernel,
    check_core_shape,
    check_defect,
    check_finite,
    check_nonzero,
)
from .errors import ShapeError

__all__ = ["blend", "power", "sclerp"]

Array = NDArray[np.floating[Any]]


def _unit(dq: ArrayLike, name: str, tol: float) -> Array:
    arr = as_float_array(dq, name)
    check_core_shape(arr, name, (8,))
    check_defect(arr, _core.dqunitdefect, name, 1, tol, "a unit dual quaternion")
    return arr


def _fraction(t: ArrayLike) -> Array:
    arr = as_float_array(t, "t")
    check_finite(arr, "t", 0)
    return arr


def power(dq: ArrayLike, t: ArrayLike, tol: float = UNIT_TOL) -> Array:
    """Screw power ``dq^t = exp(t log dq)`` of unit dual quaternions.

    Parameters
    ----------
    dq : array_like, shape (..., 8)
        Unit dual quaternions (dq and -dq give the same result).
    t : array_like, shape (...)
        Real exponents; broadcast against dq's leading axes.

    Returns
    -------
    ndarray, shape (..., 8)
    """
    arr = _unit(dq, "dq", tol)
    return call_kernel(_core.dqpow, (arr, _fraction(t)), ("dq", "t"), ((8,), ()))


def sclerp(a: ArrayLike, b: ArrayLike, t: ArrayLike, tol: float = UNIT_TOL) -> Array:
    """Screw linear interpolation from `a` (t = 0) to `b` (t = 1) along the shortest screw.

    Parameters
    ----------
    a, b : array_like, shape (..., 8)
        Unit dual quaternions.
    t : array_like, shape (...)
        Interpolation parameters (values outside [0, 1] extrapolate along the same
        screw); leading axes of a, b and t broadcast, so ``t[:, None]`` against
        ``(N, 8)`` poses samples every pair at every t.

    Returns
    -------
    ndarray, shape (..., 8)
        ``a (a* b)^t``, with b replaced by -b where ``a_real . b_real < 0``.
    """
    aa = _unit(a, "a", tol)
    bb = _unit(b, "b", tol)
    return call_kernel(_core.sclerp, (aa, bb, _fraction(t)), ("a", "b", "t"), ((8,), (8,), ()))


def blend(dqs: ArrayLike, weights: ArrayLike, tol: float = UNIT_TOL) -> Array:
    """Dual-quaternion linear blending of N poses along the second-to-last axis.

    Parameters
    ----------
    dqs : array_like, shape (..., N, 8)
        Unit dual quaternions to blend.
    weights : array_like, shape (..., N)
        Blend weights (any real values; typically non-negative and summing to 1);
        leading axes broadcast against those of `dqs`.

    Returns
    -------
    ndarray, shape (..., 8)
        ``normalize(sum_i w_i s_i dq_i)`` where ``s_i = ±1`` aligns each real part
        with the first pose's (so that q and -q blend alike).

    Raises
    ------
    ZeroNormError
        If the weighted sum has a zero real part (e.g. all weights zero).
    """
    arr = _unit(dqs, "dqs", tol)
    if arr.ndim < 2:
        raise ShapeError(f"Expected `dqs` to have shape (..., N, 8), got {arr.shape}.")
    w = as_float_array(weights, "weights")
    check_finite(w, "weights", 0)
    if w.ndim < 1 or w.shape[-1] != arr.shape[-2]:
        raise ShapeError(f"Expected `weights` to have shape (..., {arr.shape[-2]}) to match `dqs`, got {w.shape}.")
    dots = np.einsum("...i,...i->...", arr[..., :4], arr[..., :1, :4])
    signs = np.where(dots < 0, -1.0, 1.0)
    total = np.einsum("...n,...ni->...i", w * signs, arr)
    check_nonzero(np.einsum("...i,...i->...", total[..., :4], total[..., :4]), "weights", "blended real part")
    return _core.dqnormalize(total)
