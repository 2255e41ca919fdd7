"""Screw theory: screw parameters, Pluecker lines, the dual angle, and exp / log.

Chasles / Mozzi: every rigid displacement is a rotation by θ about a line with
direction l through a point c, and a translation d along l.  With the Pluecker
line ``l̂ = l + ε m`` (``m = c x l``) and the dual angle ``θ̂ = θ + ε d``, the unit
dual quaternion of the displacement is (the seed, after Daniilidis 1999)::

    dq = cos(θ̂/2) + sin(θ̂/2) l̂,
    cos(θ̂/2) = cos(θ/2) - ε (d/2) sin(θ/2),   sin(θ̂/2) = sin(θ/2) + ε (d/2) cos(θ/2).

Conventions: q and -q are the same displacement; screw parameters are read from
the sign with ``w >= 0``, so θ ∈ [0, π].  Twists are rotation first,
``ξ = (ω, v) = (θ l, d l + θ m)``: the matrix logarithm of T, and
``exp(ξ) = cos(θ̂/2) + sin(θ̂/2) l̂``.

Special cases (documented once, tested on both sides):

- θ = 0 with t ≠ 0, a pure translation: the axis direction is ``t/|t|``, d = |t|;
  every parallel line is an axis, so there is no finite axis point to prefer, and
  the line through the origin is returned (m = 0, c = 0).
- The identity: θ = d = 0, l = (0, 0, 1) (as MATLAB's ``rotm2axang``), m = c = 0.
- θ near 0: ``cot(θ/2)`` is taken as ``w / |q_v|``, with no trigonometry, so
  no digits are lost; the axis point moves off to infinity as θ → 0 with a
  perpendicular translation, as it must.
- θ = π: the real part has w = 0 and both signs are legitimate; the result is
  (θ, d, l, m) for one of them and (π, -d, -l, -m) is the same screw.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Self

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from . import dual_number as dn
from ._dual_parts import from_scalar_vector
from ._format import num2str
from ._rigid import dq_from_matrix
from ._validation import (
    UNIT_TOL,
    as_float_array,
    at_index,
    call_kernel,
    check_angle,
    check_core_shape,
    check_defect,
    check_finite,
    check_nonzero,
    first_bad_index,
    safe_norm,
)
from ._wrapper import ArrayWrapper
from .errors import DualQuatError

__all__ = [
    "PlueckerLine",
    "ScrewParameters",
    "dual_angle",
    "exp",
    "from_screw",
    "line_from_point_direction",
    "line_point",
    "log",
    "screw_axis",
    "screw_parameters",
    "screw_parameters_from_matrix",
    "transform_lines",
]

Array = NDArray[np.floating[Any]]


class ScrewParameters(NamedTuple):
    """Screw parameters of rigid displacements (each field broadcasts over the batch shape).

    Attributes
    ----------
    theta : ndarray, shape (...)
        Rotation angle in [0, π], radians.
    d : ndarray, shape (...)
        Translation along the axis, ``d = l . t`` (the input's length unit).
    l : ndarray, shape (..., 3)
        Unit axis direction.
    m : ndarray, shape (..., 3)
        Moment of the axis, ``m = c x l``.
    c : ndarray, shape (..., 3)
        The point of the axis nearest the origin,
        ``c = ½ (t - d l + cot(θ/2) (l x t))``.
    """

    theta: Array
    d: Array
    l: Array  # noqa: E741 - the seed's name
    m: Array
    c: Array

    @property
    def dual_angle(self) -> Array:
        """``θ + ε d`` as a ``(..., 2)`` dual number."""
        return np.stack([self.theta, self.d], axis=-1)

    @property
    def line(self) -> Array:
        """The Pluecker line ``l + ε m`` as a ``(..., 3, 2)`` dual vector."""
        return np.stack([self.l, self.m], axis=-1)


def _unit_dq(dq: ArrayLike, tol: float) -> Array:
    arr = as_float_array(dq, "dq")
    check_core_shape(arr, "dq", (8,))
    check_defect(arr, _core.dqunitdefect, "dq", 1, tol, "a unit dual quaternion")
    return arr


def _negative_lead(q: Array) -> NDArray[np.bool_]:
    """Whether the first non-zero component of each quaternion is negative."""
    first = np.argmax(q != 0, axis=-1)
    return np.take_along_axis(q, first[..., None], axis=-1)[..., 0] < 0


def screw_parameters(dq: ArrayLike, tol: float = UNIT_TOL) -> ScrewParameters:
    """Screw parameters (θ, d, l, m, c) of ``(..., 8)`` unit dual quaternions.

    Exactly the seed's derivation: θ and l from the real part (axis-angle), t from
    ``2 q' q*``, ``d = l . t``, ``c = ½ (t - d l + cot(θ/2) (l x t))``, ``m = c x l``.
    See the module docstring for θ = 0, the identity and θ = π.

    Raises
    ------
    NotUnitError
        If a dual quaternion is not unit within `tol`.
    """
    arr = _unit_dq(dq, tol)
    # One sign of q / -q (w > 0; at a half turn the first non-zero of x, y, z > 0): θ in [0, π].
    arr = np.where(_negative_lead(arr[..., :4])[..., None], -arr, arr)
    w, u = arr[..., 0], arr[..., 1:4]
    t = _core.dqtrans(arr)
    n = np.linalg.norm(u, axis=-1)
    theta = 2 * np.arctan2(n, w)
    rotating = n > 0
    tn = np.linalg.norm(t, axis=-1)
    # Axis direction: from the rotation; for a pure translation, the translation's direction.
    fallback = np.where((tn > 0)[..., None], t / np.where(tn > 0, tn, 1.0)[..., None], np.array([0.0, 0.0, 1.0]))
    l = np.where(rotating[..., None], u / np.where(rotating, n, 1.0)[..., None], fallback)  # noqa: E741
    d = np.einsum("...i,...i->...", l, t)
    cot_half = np.where(rotating, w / np.where(rotating, n, 1.0), 0.0)
    c = 0.5 * (t - d[..., None] * l + cot_half[..., None] * np.cross(l, t))
    c = np.where(rotating[..., None], c, 0.0)
    m = np.cross(c, l)
    return ScrewParameters(theta, d, l, m, c)


def screw_parameters_from_matrix(T: ArrayLike, tol: float = UNIT_TOL) -> ScrewParameters:
    """Screw parameters of ``(..., 4, 4)`` rigid transforms; see :func:`screw_parameters`."""
    return screw_parameters(dq_from_matrix(T, "T", tol), tol)


def from_screw(theta: ArrayLike, d: ArrayLike, l: ArrayLike, m: ArrayLike, tol: float = UNIT_TOL) -> Array:  # noqa: E741
    """Unit dual quaternions ``cos(θ̂/2) + sin(θ̂/2) l̂`` from screw parameters.

    Evaluated with dual-number trigonometry of the dual angle ``θ̂ = θ + ε d``, as
    the seed does.

    Parameters
    ----------
    theta, d : array_like, shape (...)
        Rotation angle (radians) and translation along the axis.
    l : array_like, shape (..., 3)
        Axis directions, unit within `tol` (normalized).
    m : array_like, shape (..., 3)
        Moments; ``l . m = 0`` within ``tol * max(1, |m|)`` (a Pluecker line).

    Returns
    -------
    ndarray, shape (..., 8)
    """
    th = as_float_array(theta, "theta")
    check_finite(th, "theta", 0)
    check_angle(np.abs(th), "theta")
    dd = as_float_array(d, "d")
    check_finite(dd, "d", 0)
    line = _line(l, m, tol)
    half = np.stack(np.broadcast_arrays(th / 2, dd / 2), axis=-1)
    return from_scalar_vector(dn.cos(half), dn.vector_scale(dn.sin(half), line))


def _line(l: ArrayLike, m: ArrayLike, tol: float = UNIT_TOL) -> Array:  # noqa: E741
    """Validate a Pluecker line given as direction and moment; return the (..., 3, 2) dual vector."""
    la = as_float_array(l, "l")
    check_core_shape(la, "l", (3,))
    ma = as_float_array(m, "m")
    check_core_shape(ma, "m", (3,))
    check_finite(la, "l", 1)
    check_finite(ma, "m", 1)
    ln = np.linalg.norm(la, axis=-1)
    bad = ~(np.abs(ln * ln - 1) <= tol)
    if bad.any():
        raise DualQuatError(
            f"Expected `l` to be a unit direction, got length {float(ln[first_bad_index(bad)]):.6g}"
            f"{at_index(first_bad_index(bad))}."
        )
    la = la / ln[..., None]
    la, ma = np.broadcast_arrays(la, ma)
    lm = np.einsum("...i,...i->...", la, ma)
    bad = ~(np.abs(lm) <= tol * np.maximum(1.0, np.linalg.norm(ma, axis=-1)))
    if bad.any():
        raise DualQuatError(
            f"Expected `l` and `m` to form a Pluecker line (l . m = 0), got l . m = "
            f"{float(lm[first_bad_index(bad)]):.3g}{at_index(first_bad_index(bad))}."
        )
    return np.stack([la, ma], axis=-1)


def dual_angle(dq: ArrayLike, tol: float = UNIT_TOL) -> Array:
    """The dual angle ``θ + ε d`` of ``(..., 8)`` unit dual quaternions, shape ``(..., 2)``."""
    return screw_parameters(dq, tol).dual_angle


def screw_axis(dq: ArrayLike, tol: float = UNIT_TOL) -> Array:
    """The screw axis as a Pluecker line ``l + ε m``, shape ``(..., 3, 2)``."""
    return screw_parameters(dq, tol).line


def line_from_point_direction(point: ArrayLike, direction: ArrayLike) -> Array:
    """The Pluecker line ``(l, p x l)`` through points ``(..., 3)`` along directions ``(..., 3)`` (normalized)."""
    p = as_float_array(point, "point")
    check_core_shape(p, "point", (3,))
    check_finite(p, "point", 1)
    v = as_float_array(direction, "direction")
    check_core_shape(v, "direction", (3,))
    check_finite(v, "direction", 1)
    n = np.linalg.norm(v, axis=-1)
    check_nonzero(n, "direction", "length")
    lv = v / n[..., None]
    p, lv = np.broadcast_arrays(p, lv)
    return np.stack([lv, np.cross(p, lv)], axis=-1)


def line_point(line: ArrayLike) -> Array:
    """The point ``l x m`` of each Pluecker line ``(..., 3, 2)`` nearest the origin (l unit)."""
    arr = as_float_array(line, "line")
    check_core_shape(arr, "line", (3, 2))
    return np.cross(arr[..., 0], arr[..., 1])


def transform_lines(dq: ArrayLike, line: ArrayLike, tol: float = UNIT_TOL) -> Array:
    """Move Pluecker lines ``(..., 3, 2)`` by unit dual quaternions: ``(R l, R m + t x R l)``.

    Equal to the dual-quaternion product ``dq l̂ dq*`` with l̂ as a pure dual quaternion.
    """
    arr = _unit_dq(dq, tol)
    return call_kernel(_core.dqline, (arr, line), ("dq", "line"), ((8,), (3, 2)))


def exp(twist: ArrayLike) -> Array:
    """Unit dual quaternions of twists ``(ω, v)`` (rotation first), shape ``(..., 8)``.

    ``ω = θ l`` and ``v = d l + θ m``; the same transform as the matrix exponential
    of ``[[ω]x v; 0 0]``.  Exact at θ = 0 and smooth through it (series below θ = 1).

    Parameters
    ----------
    twist : array_like, shape (..., 6)
        ``|ω|`` at most :data:`~dualquat._validation.MAX_ANGLE` (1e9 rad; OutOfRangeError beyond).
    """
    xi = as_float_array(twist, "twist")
    check_core_shape(xi, "twist", (6,))
    check_finite(xi, "twist", 1)
    check_angle(safe_norm(xi[..., :3]), "twist", "a rotation angle |ω|")
    return _core.dqexp(xi)


def log(dq: ArrayLike, tol: float = UNIT_TOL) -> Array:
    """Twists ``(ω, v)`` of ``(..., 8)`` unit dual quaternions, with ``|ω| <= π`` (the shortest screw).

    ``exp(log(dq)) = ±dq``; dq and -dq give the same twist.
    """
    return _core.dqlog(_unit_dq(dq, tol))


class PlueckerLine(ArrayWrapper):
    """An immutable Pluecker line ``l + ε m`` (unit direction l, moment m = p x l), or a batch.

    Stored as the seed's dual vector, shape ``(..., 3, 2)``: rows x, y, z; columns
    direction, moment.
    """

    __slots__ = ()
    _core = (3, 2)
    _argname = "line"

    @classmethod
    def from_point_direction(cls, point: ArrayLike, direction: ArrayLike) -> Self:
        """The line through `point` along `direction` (normalized)."""
        return cls._wrap(line_from_point_direction(point, direction))

    @classmethod
    def from_direction_moment(cls, l: ArrayLike, m: ArrayLike, tol: float = UNIT_TOL) -> Self:  # noqa: E741
        """From a unit direction and a moment with ``l . m = 0``."""
        return cls._wrap(_line(l, m, tol))

    @property
    def direction(self) -> Array:
        """Unit direction l, shape ``(..., 3)``."""
        return self._data[..., 0]

    @property
    def moment(self) -> Array:
        """Moment m, shape ``(..., 3)``."""
        return self._data[..., 1]

    def point(self) -> Array:
        """The point of the line nearest the origin, ``l x m``."""
        return line_point(self._data)

    def _format_element(self, element: Array) -> str:
        l, m = element[:, 0], element[:, 1]  # noqa: E741

        def vec(v: Array) -> str:
            return "(" + ", ".join(num2str(x) for x in v) + ")"

        return f"{vec(l)} + ε{vec(m)}"
