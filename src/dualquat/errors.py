"""Exception classes of dualquat.

Every error the library raises on purpose derives from :class:`DualQuatError`,
which is a :class:`ValueError`, so ``except ValueError`` keeps working for
callers who do not care about the details.
"""

from __future__ import annotations

import os

__all__ = [
    "DegenerateMotionError",
    "DualQuatError",
    "NonFiniteError",
    "NotRotationError",
    "NotUnitError",
    "PoseFileError",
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


class PoseFileError(DualQuatError):
    """A pose file cannot be read or written as asked.

    The message is one line naming the file, the line (1-based) where the line
    is known, and the problem::

        poses.csv:7: field 3 (y) is not a number: 'abc'
        poses.json: [3][2][3]: NaN or inf

    Attributes
    ----------
    path : str
        The file, as the caller named it.
    line : int or None
        The 1-based line number, or None when no single line is at fault.
    problem : str
        The problem, without the file and line.
    """

    def __init__(self, path: str | os.PathLike[str], line: int | None, problem: str) -> None:
        self.path = os.fspath(path)
        self.line = line
        self.problem = problem
        where = self.path if line is None else f"{self.path}:{line}"
        super().__init__(f"{where}: {problem}")

    def __reduce__(self) -> tuple[type[PoseFileError], tuple[str, int | None, str]]:
        return (type(self), (self.path, self.line, self.problem))
