"""A dual quaternion from its dual scalar and dual vector parts (the seed's ``myDualQuat``).

Below both :mod:`dualquat.dual_quaternion` (which exports it) and :mod:`dualquat.screw`
(which builds dual quaternions from dual angles and Pluecker lines with it).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._validation import as_float_array, check_broadcast, check_core_shape

__all__ = ["from_scalar_vector"]

Array = NDArray[np.floating[Any]]


def from_scalar_vector(scalar: ArrayLike, vector: ArrayLike) -> Array:
    """A dual quaternion from its dual scalar ``(..., 2)`` and dual vector ``(..., 3, 2)`` (``myDualQuat``)."""
    s = as_float_array(scalar, "scalar")
    check_core_shape(s, "scalar", (2,))
    v = as_float_array(vector, "vector")
    check_core_shape(v, "vector", (3, 2))
    check_broadcast([s, v], ("scalar", "vector"), ((2,), (3, 2)))
    batch = np.broadcast_shapes(s.shape[:-1], v.shape[:-2])
    out = np.empty((*batch, 8), dtype=np.result_type(s, v))
    out[..., 0] = s[..., 0]
    out[..., 4] = s[..., 1]
    out[..., 1:4] = v[..., 0]
    out[..., 5:8] = v[..., 1]
    return out
