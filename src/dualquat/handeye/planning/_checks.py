"""Argument checks shared by the planning modules, worded as the rest of dualquat words them."""

from __future__ import annotations

import math
import operator
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ... import _core
from ..._validation import UNIT_TOL, as_float_array, check_defect
from ...errors import DualQuatError, NotRotationError, ShapeError
from ..simulation.poses import _check_number

__all__ = ["check_count", "check_distance_range", "check_number", "check_pair", "check_range", "check_transform"]

Array = NDArray[np.float64]

check_number = _check_number


def check_pair(value: Any, name: str, *, positive: bool, what: str) -> tuple[float, float]:
    """Two finite numbers (both > 0 with `positive`); `what` says what they are."""
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        raise DualQuatError(f"Expected `{name}` to be a pair of numbers ({what}), got {value!r}.") from None
    if not (math.isfinite(a) and math.isfinite(b)) or (positive and not (a > 0 and b > 0)):
        kind = "positive finite" if positive else "finite"
        raise DualQuatError(f"Expected `{name}` to be a pair of {kind} numbers ({what}), got {value!r}.")
    return a, b


def check_distance_range(value: Any, name: str) -> tuple[float, float]:
    """``(near, far)`` with ``0 <= near < far`` (far may be inf)."""
    try:
        near, far = (float(v) for v in value)
    except (TypeError, ValueError):
        near, far = math.nan, math.nan
    if not (math.isfinite(near) and near >= 0 and far > near):
        raise DualQuatError(
            f"Expected `{name}` to be a pair (near, far) with 0 <= near < far (far may be inf), got {value!r}."
        )
    return near, far


def check_range(value: Any, name: str, lo: float, hi: float) -> tuple[float, float]:
    """``(a, b)`` with ``lo <= a <= b <= hi`` (angles in degrees)."""
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        a, b = math.nan, math.nan
    if not (lo <= a <= b <= hi):
        raise DualQuatError(
            f"Expected `{name}` to be a pair (low, high) with {lo:g} <= low <= high <= {hi:g}, got {value!r}."
        )
    return a, b


def check_count(value: Any, name: str, least: int) -> int:
    """An integer of at least `least` (not a bool)."""
    try:
        if isinstance(value, bool):
            raise TypeError
        n = operator.index(value)
    except TypeError:
        raise DualQuatError(f"Expected `{name}` to be an integer of at least {least}, got {value!r}.") from None
    if n < least:
        raise DualQuatError(f"Expected `{name}` to be at least {least}, got {n}.")
    return n


def check_transform(value: Any, name: str) -> Array:
    """A rigid ``(4, 4)`` transform, its rotation block replaced by the nearest rotation (rounding repair)."""
    arr = as_float_array(value, name)
    if arr.shape != (4, 4):
        raise ShapeError(f"Expected `{name}` to have shape (4, 4), got {arr.shape}.")
    check_defect(arr, _core.rigiddefect, name, 2, UNIT_TOL, "a rigid transform", NotRotationError)
    return np.asarray(_core.dqtomat(_core.mattodq(arr.astype(np.float64))), dtype=np.float64)
