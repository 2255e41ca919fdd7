"""Quaternions as ``(..., 4)`` float arrays ``(w, x, y, z)``, and the :class:`Quaternion` wrapper.

Conventions: scalar first, Hamilton product (``i j = k``), active rotations in
right-handed frames.  A unit quaternion ``q = (cos(θ/2), e sin(θ/2))`` rotates a
vector v by ``q (0, v) q*``, which is ``R(q) v`` with the seed document's R(q).
``q`` and ``-q`` are the same rotation.

Every function broadcasts over leading axes.  Algebra (products, conjugates,
``q v q*``) works on any quaternion and never renormalizes; functions that read a
quaternion as a rotation (:func:`as_matrix`, :func:`as_rotvec`, ...) require a unit
one within :data:`dualquat._validation.UNIT_TOL` and say so otherwise.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Self

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._format import format_quaternion
from ._validation import (
    MAX_ANGLE,
    UNIT_TOL,
    as_float_array,
    call_kernel,
    check_angle,
    check_broadcast,
    check_core_shape,
    check_defect,
    check_finite,
    check_nonzero,
    check_representable,
    safe_norm,
)
from ._wrapper import ArrayWrapper
from .errors import NotRotationError

if TYPE_CHECKING:  # pragma: no cover
    from scipy.spatial.transform import Rotation

__all__ = [
    "MAX_ANGLE",
    "Quaternion",
    "as_axis_angle",
    "as_matrix",
    "as_rotvec",
    "as_scipy",
    "canonical",
    "conjugate",
    "from_axis_angle",
    "from_matrix",
    "from_rotvec",
    "from_scipy",
    "identity",
    "inverse",
    "is_unit",
    "multiply",
    "norm",
    "normalize",
    "pure",
    "rotate",
    "squared_norm",
]

Array = NDArray[np.floating[Any]]

_Q = ((4,),)
_QQ = ((4,), (4,))


def _quat(q: ArrayLike, name: str = "q") -> Array:
    arr = as_float_array(q, name)
    check_core_shape(arr, name, (4,))
    return arr


def identity(shape: tuple[int, ...] = ()) -> Array:
    """Identity quaternions ``(1, 0, 0, 0)`` of batch shape `shape`, as a ``(*shape, 4)`` array."""
    out = np.zeros((*shape, 4))
    out[..., 0] = 1.0
    return out


def multiply(p: ArrayLike, q: ArrayLike) -> Array:
    """Hamilton product ``p * q``.

    Parameters
    ----------
    p, q : array_like, shape (..., 4)
        Quaternions ``(w, x, y, z)``; leading axes broadcast.

    Returns
    -------
    ndarray, shape (..., 4)
        ``(p0 q0 - p.q, p0 q + q0 p + p x q)``.  For unit quaternions the
        rotation ``R(p) R(q)``.
    """
    return call_kernel(_core.qmul, (p, q), ("p", "q"), _QQ)


def conjugate(q: ArrayLike) -> Array:
    """Quaternion conjugate ``q* = (w, -x, -y, -z)`` of ``(..., 4)`` quaternions."""
    return call_kernel(_core.qconj, (q,), ("q",), _Q)


def squared_norm(q: ArrayLike) -> Array:
    """``w² + x² + y² + z²`` of ``(..., 4)`` quaternions, shape ``(...)``."""
    arr = _quat(q)
    return np.einsum("...i,...i->...", arr, arr)


def _scaled(arr: Array) -> tuple[Array, Array]:
    """``(arr / s, s)`` with s the largest |component| of each element (1 where all are 0).

    Norms computed from ``arr / s`` neither overflow nor underflow for any finite input.
    """
    s = np.max(np.abs(arr), axis=-1)
    s = np.where(s > 0, s, 1.0).astype(arr.dtype)
    return arr / s[..., None], s


def norm(q: ArrayLike) -> Array:
    """Euclidean norm ``|q|`` of ``(..., 4)`` quaternions, shape ``(...)`` (no overflow for large values)."""
    unit, s = _scaled(_quat(q))
    return s * np.sqrt(np.einsum("...i,...i->...", unit, unit))


def inverse(q: ArrayLike) -> Array:
    """Multiplicative inverse ``q* / |q|²`` of ``(..., 4)`` quaternions.

    Exact to rounding over the whole float64 range (the norm is taken of ``q / max|q_i|``,
    and the division by the scale comes last, so ``|q|²`` never overflows or underflows).

    Raises
    ------
    NonFiniteError
        If `q` holds NaN or inf.
    ZeroNormError
        If a quaternion is zero.
    OutOfRangeError
        If an inverse would overflow (``|q|`` below about ``1 / 1.8e308``).
    """
    arr = _quat(q)
    check_finite(arr, "q", 1)
    unit, s = _scaled(arr)
    n2 = np.einsum("...i,...i->...", unit, unit)
    check_nonzero(np.where(np.all(arr == 0, axis=-1), 0.0, n2), "q")
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported below
        out = (conjugate(unit) / n2[..., None]) / s[..., None]
    check_representable(out, arr, "q", 1, "The inverse")
    return out


def normalize(q: ArrayLike) -> Array:
    """``q / |q|`` for ``(..., 4)`` quaternions; zero or non-finite input raises (no silent identity)."""
    arr = _quat(q)
    check_finite(arr, "q", 1)
    unit, _ = _scaled(arr)
    n = np.sqrt(np.einsum("...i,...i->...", unit, unit))
    check_nonzero(np.where(np.all(arr == 0, axis=-1), 0.0, n), "q")
    return unit / n[..., None]


def is_unit(q: ArrayLike, tol: float = UNIT_TOL) -> NDArray[np.bool_]:
    """Whether ``| |q|² - 1 | <= tol`` for each of the ``(..., 4)`` quaternions (NaN: False)."""
    with np.errstate(invalid="ignore", over="ignore"):  # NaN gives False, without a warning
        defect = call_kernel(_core.qunitdefect, (q,), ("q",), _Q)
    return np.asarray(defect <= tol)


def _check_unit(arr: Array, name: str, tol: float) -> None:
    check_defect(arr, _core.qunitdefect, name, 1, tol, "a unit quaternion")


def canonical(q: ArrayLike) -> Array:
    """The sign of each quaternion that makes its first non-zero component (in w, x, y, z order) positive.

    ``q`` and ``-q`` are the same rotation; the canonical one has ``w > 0``, or for a
    half-turn (``w = 0``) the first non-zero of x, y, z positive.
    """
    arr = _quat(q)
    first = np.argmax(arr != 0, axis=-1)
    lead = np.take_along_axis(arr, first[..., None], axis=-1)
    return np.where(lead < 0, -arr, arr)


def pure(v: ArrayLike) -> Array:
    """The pure quaternion ``(0, v)`` of ``(..., 3)`` vectors, shape ``(..., 4)``."""
    arr = as_float_array(v, "v")
    check_core_shape(arr, "v", (3,))
    out = np.zeros((*arr.shape[:-1], 4), dtype=arr.dtype)
    out[..., 1:] = arr
    return out


def rotate(q: ArrayLike, v: ArrayLike) -> Array:
    """Vector part of ``q (0, v) q*``: the vector v rotated by the unit quaternion q.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Quaternions; for a non-unit q the result is scaled by ``|q|²`` (it is the
        product the seed writes, not renormalized).
    v : array_like, shape (..., 3)
        Vectors; leading axes broadcast against those of `q`.

    Returns
    -------
    ndarray, shape (..., 3)
    """
    return call_kernel(_core.qrotate, (q, v), ("q", "v"), ((4,), (3,)))


def as_matrix(q: ArrayLike, tol: float = UNIT_TOL) -> Array:
    """The seed's rotation matrix R(q) of ``(..., 4)`` unit quaternions, shape ``(..., 3, 3)``.

    Raises
    ------
    NotUnitError
        If a quaternion is not unit within `tol` (normalize it first if that is meant).
    """
    arr = _quat(q)
    _check_unit(arr, "q", tol)
    return _core.qtomat(arr)


def from_matrix(R: ArrayLike, tol: float = UNIT_TOL) -> Array:
    """Unit quaternions (``w >= 0``) of ``(..., 3, 3)`` rotation matrices, shape ``(..., 4)``.

    Shepperd's method (no branch divides by a small number), then normalized,
    so that a matrix within `tol` of a rotation gives a unit quaternion.

    Raises
    ------
    NotRotationError
        If ``max|R^T R - I|`` or ``|det R - 1|`` exceeds `tol` (a reflection,
        a scaled or sheared matrix).  NaN or inf raise NonFiniteError.
    """
    arr = as_float_array(R, "R")
    check_core_shape(arr, "R", (3, 3))
    check_defect(arr, _core.rotdefect, "R", 2, tol, "a rotation matrix", NotRotationError)
    return _core.mattoq(arr)


def from_rotvec(rotvec: ArrayLike) -> Array:
    """Unit quaternions of ``(..., 3)`` rotation vectors (axis times angle in radians), shape ``(..., 4)``.

    Uses a series for ``sin(θ/2)/θ`` below θ = 1e-4, so tiny angles keep all digits.

    Raises
    ------
    NonFiniteError
        If `rotvec` holds NaN or inf.
    OutOfRangeError
        If an angle exceeds :data:`MAX_ANGLE` (1e9 rad), where float64 rounding of the
        angle alone moves the rotation by more than 1e-7 rad.
    """
    v = as_float_array(rotvec, "rotvec")
    check_core_shape(v, "rotvec", (3,))
    check_finite(v, "rotvec", 1)
    check_angle(safe_norm(v), "rotvec", "a rotation angle")
    theta = np.sqrt(np.einsum("...i,...i->...", v, v))
    small = theta < 1e-4
    safe = np.where(small, 1.0, theta)
    t2 = theta * theta
    k = np.where(small, 0.5 - t2 / 48.0 + t2 * t2 / 3840.0, np.sin(safe / 2) / safe)
    out = np.empty((*v.shape[:-1], 4), dtype=v.dtype)
    out[..., 0] = np.cos(theta / 2)
    out[..., 1:] = v * k[..., None]
    return out


def as_rotvec(q: ArrayLike, tol: float = UNIT_TOL) -> Array:
    """Rotation vectors (axis times angle, angle in [0, π]) of ``(..., 4)`` unit quaternions."""
    arr = _quat(q)
    _check_unit(arr, "q", tol)
    arr = np.where(arr[..., :1] < 0, -arr, arr)
    w = arr[..., 0]
    u = arr[..., 1:]
    n = np.sqrt(np.einsum("...i,...i->...", u, u))
    angle = 2 * np.arctan2(n, w)
    small = n < 1e-6 * np.maximum(w, 1e-300)
    r = n / np.where(small, w, 1.0)
    safe_n = np.where(small, 1.0, n)
    scale = np.where(small, 2 / np.where(small, w, 1.0) * (1 - r * r / 3), angle / safe_n)
    return u * scale[..., None]


def from_axis_angle(axis: ArrayLike, angle: ArrayLike) -> Array:
    """Unit quaternions ``(cos(θ/2), e sin(θ/2))`` from axes and angles (radians).

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Rotation axes; any non-zero length (they are normalized).
    angle : array_like, shape (...)
        Angles in radians, at most :data:`MAX_ANGLE` in size (OutOfRangeError beyond);
        broadcast against the axes' leading axes.
    """
    ax = as_float_array(axis, "axis")
    check_core_shape(ax, "axis", (3,))
    check_finite(ax, "axis", 1)
    th = as_float_array(angle, "angle")
    check_finite(th, "angle", 0)
    check_angle(np.abs(th), "angle")
    check_broadcast([ax, th], ("axis", "angle"), ((3,), ()))
    unit, _ = _scaled(ax)
    n = np.sqrt(np.einsum("...i,...i->...", unit, unit))
    check_nonzero(np.where(np.all(ax == 0, axis=-1), 0.0, n), "axis", "length")
    e = unit / n[..., None]
    half = np.asarray(th)[..., None] / 2
    e, half = np.broadcast_arrays(e, half)
    out = np.empty((*e.shape[:-1], 4), dtype=np.result_type(e, half))
    out[..., 0] = np.cos(half[..., 0])
    out[..., 1:] = e * np.sin(half)
    return out


def as_axis_angle(q: ArrayLike, tol: float = UNIT_TOL) -> tuple[Array, Array]:
    """Axes ``(..., 3)`` and angles ``(...)`` in [0, π] of ``(..., 4)`` unit quaternions.

    For the identity (angle 0) the axis is undefined; ``(0, 0, 1)`` is returned,
    as MATLAB's ``rotm2axang`` does.
    """
    arr = _quat(q)
    _check_unit(arr, "q", tol)
    arr = np.where(arr[..., :1] < 0, -arr, arr)
    u = arr[..., 1:]
    n = np.sqrt(np.einsum("...i,...i->...", u, u))
    angle = 2 * np.arctan2(n, arr[..., 0])
    zero = n == 0
    default = np.array([0.0, 0.0, 1.0], dtype=arr.dtype)
    axis = np.where(zero[..., None], default, u / np.where(zero, 1.0, n)[..., None])
    return axis, angle


def from_scipy(rotation: Rotation) -> Array:
    """Quaternions ``(w, x, y, z)`` of a :class:`scipy.spatial.transform.Rotation` (single or batch)."""
    return np.asarray(rotation.as_quat(scalar_first=True))


def as_scipy(q: ArrayLike, tol: float = UNIT_TOL) -> Rotation:
    """A :class:`scipy.spatial.transform.Rotation` of ``(..., 4)`` unit quaternions.

    Needs a scipy whose Rotation holds N-dimensional batches for `q` with more than
    one leading axis (scipy >= 1.15).
    """
    from scipy.spatial.transform import Rotation

    arr = _quat(q)
    _check_unit(arr, "q", tol)
    return Rotation.from_quat(arr, scalar_first=True)


class Quaternion(ArrayWrapper):
    """An immutable quaternion, or a batch of them, ``(w, x, y, z)``.

    ``Quaternion([w, x, y, z])`` takes any ``(..., 4)`` array; ``q.shape`` is the batch
    shape (``()`` for one quaternion) and ``np.asarray(q)`` the ``(..., 4)`` array.

    Examples
    --------
    >>> q = Quaternion([1, 2, 3, 4])
    >>> print(q * q.conj())
    (30 + 0i + 0j + 0k)
    """

    __slots__ = ()
    _core = (4,)
    _argname = "q"

    # -- constructors ------------------------------------------------------
    @classmethod
    def identity(cls, shape: tuple[int, ...] = ()) -> Self:
        """Identity quaternions of batch shape `shape`."""
        return cls._wrap(identity(shape))

    @classmethod
    def from_matrix(cls, R: ArrayLike, tol: float = UNIT_TOL) -> Self:
        """From ``(..., 3, 3)`` rotation matrices; see :func:`from_matrix`."""
        return cls._wrap(from_matrix(R, tol))

    @classmethod
    def from_rotvec(cls, rotvec: ArrayLike) -> Self:
        """From ``(..., 3)`` rotation vectors; see :func:`from_rotvec`."""
        return cls._wrap(from_rotvec(rotvec))

    @classmethod
    def from_axis_angle(cls, axis: ArrayLike, angle: ArrayLike) -> Self:
        """From axes ``(..., 3)`` and angles ``(...)``; see :func:`from_axis_angle`."""
        return cls._wrap(from_axis_angle(axis, angle))

    @classmethod
    def from_scipy(cls, rotation: Rotation) -> Self:
        """From a :class:`scipy.spatial.transform.Rotation`."""
        return cls._wrap(from_scipy(rotation))

    @classmethod
    def pure(cls, v: ArrayLike) -> Self:
        """The pure quaternion ``(0, v)`` of ``(..., 3)`` vectors."""
        return cls._wrap(pure(v))

    # -- parts -------------------------------------------------------------
    @property
    def w(self) -> Array:
        """Scalar part, shape ``(...)``."""
        return self._data[..., 0]

    @property
    def vector(self) -> Array:
        """Vector part ``(x, y, z)``, shape ``(..., 3)``."""
        return self._data[..., 1:]

    # -- algebra -----------------------------------------------------------
    def __mul__(self, other: Any) -> Self:
        if isinstance(other, Quaternion):
            return self._wrap(call_kernel(_core.qmul, (self._data, other._data), ("p", "q"), _QQ))
        return self._scale(other)

    def conj(self) -> Self:
        """Conjugate ``(w, -x, -y, -z)``."""
        return self._wrap(_core.qconj(self._data))

    def squared_norm(self) -> Array:
        """``|q|²``, shape ``(...)``."""
        return squared_norm(self._data)

    def norm(self) -> Array:
        """``|q|``, shape ``(...)``."""
        return norm(self._data)

    def inverse(self) -> Self:
        """``q* / |q|²``; raises for a zero quaternion."""
        return self._wrap(inverse(self._data))

    def normalized(self) -> Self:
        """``q / |q|``; raises for a zero quaternion."""
        return self._wrap(normalize(self._data))

    def is_unit(self, tol: float = UNIT_TOL) -> NDArray[np.bool_]:
        """Whether ``| |q|² - 1 | <= tol``, shape ``(...)``."""
        return is_unit(self._data, tol)

    def canonical(self) -> Self:
        """The same rotation with its first non-zero component positive; see :func:`canonical`."""
        return self._wrap(canonical(self._data))

    def rotate(self, v: ArrayLike) -> Array:
        """Rotate ``(..., 3)`` vectors: the vector part of ``q (0, v) q*``."""
        return rotate(self._data, v)

    # -- conversions -------------------------------------------------------
    def as_matrix(self, tol: float = UNIT_TOL) -> Array:
        """The seed's R(q), shape ``(..., 3, 3)``; q must be unit."""
        return as_matrix(self._data, tol)

    def as_rotvec(self, tol: float = UNIT_TOL) -> Array:
        """Rotation vectors, shape ``(..., 3)``; q must be unit."""
        return as_rotvec(self._data, tol)

    def as_axis_angle(self, tol: float = UNIT_TOL) -> tuple[Array, Array]:
        """Axes ``(..., 3)`` and angles ``(...)``; q must be unit."""
        return as_axis_angle(self._data, tol)

    def as_scipy(self, tol: float = UNIT_TOL) -> Rotation:
        """A :class:`scipy.spatial.transform.Rotation`; q must be unit."""
        return as_scipy(self._data, tol)

    def _format_element(self, element: Array) -> str:
        return format_quaternion(element.tolist())
