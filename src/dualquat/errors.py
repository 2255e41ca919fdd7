"""Exception classes of dualquat.

Every error the library raises on purpose derives from :class:`DualQuatError`,
which is a :class:`ValueError`, so ``except ValueError`` keeps working for
callers who do not care about the details.
"""

from __future__ import annotations

import os
import re

__all__ = [
    "DegenerateMotionError",
    "DualQuatError",
    "NonFiniteError",
    "NotRotationError",
    "NotUnitError",
    "OutOfRangeError",
    "PoseFileError",
    "ShapeError",
    "ZeroNormError",
]

# Control characters (a raw CR or LF from a file's header, a tab, an escape) would break
# the one-line rule of every message or redraw the terminal: they are shown escaped.
_CONTROL = re.compile(r"[\x00-\x1f\x7f-\x9f\u2028\u2029]")


def one_line(text: str) -> str:
    """`text` with every control character (CR, LF, tab, ESC, ...) shown as an escape, e.g. ``\\r``.

    Messages quote what a file holds; this keeps each of them on one line however
    the file is written.
    """
    return _CONTROL.sub(lambda m: repr(m.group())[1:-1], text)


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


class OutOfRangeError(DualQuatError):
    """A value beyond what float64 (or the computation asked for) can hold or resolve.

    E.g. the inverse of a quaternion whose norm is below 1e-308 (it would overflow),
    or a rotation vector whose angle is so large that float64 rounding alone decides
    the rotation.
    """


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
        self.problem = one_line(problem)
        where = one_line(self.path) if line is None else f"{one_line(self.path)}:{line}"
        super().__init__(f"{where}: {self.problem}")

    def __reduce__(self) -> tuple[type[PoseFileError], tuple[str, int | None, str]]:
        return (type(self), (self.path, self.line, self.problem))
