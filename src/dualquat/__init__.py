"""dualquat: quaternions, dual numbers, dual quaternions, screw theory and hand-eye calibration.

The maths is functions on plain float arrays that broadcast over leading axes
(:mod:`dualquat.quaternion`, :mod:`dualquat.dual_number`,
:mod:`dualquat.dual_quaternion`); the classes are thin immutable wrappers around
one such array.  Conventions: Hamilton product, scalar first ``(w, x, y, z)``,
dual quaternion ``(real, dual)`` with ``dual = ½ (0, t) real``, frames named
``T_a_b`` (pose of b in a).
"""

from . import dual_number, dual_quaternion, interpolate, quaternion, screw
from ._version import __version__
from .dual_number import DualNumber
from .dual_quaternion import DualQuaternion
from .errors import (
    DualQuatError,
    NonFiniteError,
    NotRotationError,
    NotUnitError,
    PoseFileError,
    ShapeError,
    ZeroNormError,
)
from .quaternion import Quaternion
from .screw import PlueckerLine, ScrewParameters

__all__ = [
    "DualNumber",
    "DualQuatError",
    "DualQuaternion",
    "NonFiniteError",
    "NotRotationError",
    "NotUnitError",
    "PlueckerLine",
    "PoseFileError",
    "Quaternion",
    "ScrewParameters",
    "ShapeError",
    "ZeroNormError",
    "__version__",
    "dual_number",
    "dual_quaternion",
    "interpolate",
    "quaternion",
    "screw",
]
