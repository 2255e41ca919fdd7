"""Exception classes of dualquat.

Every error the library raises on purpose derives from :class:`DualQuatError`,
which is a :class:`ValueError`, so ``except ValueError`` keeps working for
callers who do not care about the details.
"""

from __future__ import annotations

__all__ = [
    "DegenerateMotionError",
    "DualQuatError",
    "NonFiniteError",
    "NotRotationError",
    "NotUnitError",
    "ShapeError",
    "ZeroNormError",
]


class DualQuatError(ValueError):
    """Base class of every error raised on purpose by dualquat."""


class ShapeError(DualQuatError):
    """An array does not have the shape an argument requires."""


class NonFiniteError(DualQuatError):
    """An argument holds NaN or inf."""


class NotUnitError(DualQuatError):
    """A unit quaternion or unit dual quaternion was required."""


class NotRotationError(DualQuatError):
    """A matrix is not a rotation (or a 4 x 4 matrix is not a rigid transform)."""


class ZeroNormError(DualQuatError):
    """A value with zero norm (or zero real part) where an inverse or unit value is needed."""


class DegenerateMotionError(DualQuatError):
    """The motions cannot determine the unknown transform (e.g. all rotations about one axis)."""
