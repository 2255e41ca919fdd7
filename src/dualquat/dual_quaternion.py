"""Dual quaternions as ``(..., 8)`` float arrays, and the :class:`DualQuaternion` wrapper.

Layout ``(rw, rx, ry, rz, dw, dx, dy, dz)``: the real quaternion q, then the dual
quaternion q', for ``q + ε q'`` with ``ε² = 0`` (the seed's ``[1 2 3 4 5 6 7 8]``).
A rigid transform ``T = [R t; 0 1]`` is the unit dual quaternion
``q + ε ½ (0, t) q`` with q the unit quaternion of R (the seed's ``dq(T)``);
``q`` and ``-q`` are the same transform.  Products compose like the matrices:
``dq(T1) * dq(T2) = dq(T1 @ T2)``.

Any ``(..., 8)`` array is a legitimate dual quaternion for the algebra (sums,
products, conjugates); functions that read one as a rigid transform
(:func:`as_matrix`, :func:`transform_points`, ...) require a unit dual quaternion,
``|q| = 1`` and ``q . q' = 0`` within :data:`dualquat._validation.UNIT_TOL`.
"""

from __future__ import annotations

from typing import Any, Literal, Self

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core, interpolate, screw
from . import quaternion as quat
from ._dual_parts import from_scalar_vector
from ._format import format_dual_quaternion
from ._rigid import dq_from_matrix
from ._validation import (
    UNIT_TOL,
    as_float_array,
    call_kernel,
    check_broadcast,
    check_core_shape,
    check_defect,
    check_finite,
    check_nonzero,
    check_representable,
)
from ._wrapper import ArrayWrapper
from .dual_number import DualNumber
from .errors import DualQuatError
from .quaternion import Quaternion
from .screw import PlueckerLine, ScrewParameters

__all__ = [
    "DualQuaternion",
    "as_matrix",
    "as_rotation_translation",
    "conjugate",
    "from_matrix",
    "from_quaternions",
    "from_rotation",
    "from_rotation_translation",
    "from_scalar_vector",
    "from_translation",
    "identity",
    "inverse",
    "is_unit",
    "multiply",
    "norm",
    "normalize",
    "scalar_part",
    "scale_dual",
    "squared_norm",
    "transform_points",
    "vector_part",
]

Array = NDArray[np.floating[Any]]
ConjugateKind = Literal["quaternion", "dual", "both"]

_DQ = ((8,),)
_DQDQ = ((8,), (8,))
# Sign patterns of the three conjugates (the "quaternion" one has its own kernel).
_CONJ_SIGNS = {
    "dual": np.array([1.0, 1, 1, 1, -1, -1, -1, -1]),
    "both": np.array([1.0, -1, -1, -1, -1, 1, 1, 1]),
}


def _dq(dq: ArrayLike, name: str = "dq") -> Array:
    arr = as_float_array(dq, name)
    check_core_shape(arr, name, (8,))
    return arr


def _check_unit(arr: Array, name: str, tol: float) -> None:
    check_defect(arr, _core.dqunitdefect, name, 1, tol, "a unit dual quaternion")


def identity(shape: tuple[int, ...] = ()) -> Array:
    """Identity dual quaternions ``(1, 0, 0, 0, 0, 0, 0, 0)``, shape ``(*shape, 8)``."""
    out = np.zeros((*shape, 8))
    out[..., 0] = 1.0
    return out


def from_quaternions(real: ArrayLike, dual: ArrayLike) -> Array:
    """``real + ε dual`` from two ``(..., 4)`` quaternion arrays (broadcast), shape ``(..., 8)``."""
    r = quat._quat(real, "real")
    d = quat._quat(dual, "dual")
    check_broadcast([r, d], ("real", "dual"), ((4,), (4,)))
    r, d = np.broadcast_arrays(r, d)
    return np.concatenate([r, d], axis=-1)


def multiply(a: ArrayLike, b: ArrayLike) -> Array:
    """Dual-quaternion product ``a * b = A C + ε (A D + B C)`` for ``a = A + εB``, ``b = C + εD``.

    Parameters
    ----------
    a, b : array_like, shape (..., 8)
        Dual quaternions; leading axes broadcast.

    Returns
    -------
    ndarray, shape (..., 8)
        For unit dual quaternions, the transform ``T_a @ T_b``.
    """
    return call_kernel(_core.dqmul, (a, b), ("a", "b"), _DQDQ)


def conjugate(dq: ArrayLike, kind: ConjugateKind = "quaternion") -> Array:
    """One of the three conjugates of ``(..., 8)`` dual quaternions ``q + ε q'``.

    Parameters
    ----------
    kind : {"quaternion", "dual", "both"}
        ``"quaternion"``: ``q* + ε q'*`` (the seed's; the inverse of a unit dual
        quaternion). ``"dual"``: ``q - ε q'``. ``"both"``: ``q* - ε q'*`` (used to
        transform points as ``dq (1 + ε p) conj(dq, "both")``).
    """
    if kind == "quaternion":
        return call_kernel(_core.dqconj, (dq,), ("dq",), _DQ)
    try:
        signs = _CONJ_SIGNS[kind]
    except KeyError:
        raise DualQuatError(f"Expected `kind` to be 'quaternion', 'dual' or 'both', got {kind!r}.") from None
    arr = _dq(dq)
    return arr * signs.astype(arr.dtype)


def squared_norm(dq: ArrayLike) -> Array:
    """``dq * conj(dq)`` as a dual number ``(|q|², 2 q . q')``, shape ``(..., 2)``."""
    arr = _dq(dq)
    r, d = arr[..., :4], arr[..., 4:]
    out = np.empty((*arr.shape[:-1], 2), dtype=arr.dtype)
    out[..., 0] = np.einsum("...i,...i->...", r, r)
    out[..., 1] = 2 * np.einsum("...i,...i->...", r, d)
    return out


def norm(dq: ArrayLike) -> Array:
    """Dual norm ``|q| + ε (q . q') / |q|`` as a dual number, shape ``(..., 2)``.

    The square root of :func:`squared_norm`; ``1 + 0ε`` (to rounding) for unit dual quaternions.

    Raises
    ------
    ZeroNormError
        If a real part is zero (the dual norm is not defined there).
    """
    arr = _dq(dq)
    check_finite(arr, "dq", 1)
    r, d = arr[..., :4], arr[..., 4:]
    check_nonzero(np.where(np.all(r == 0, axis=-1), 0.0, 1.0), "dq", "real part")
    unit, s = quat._scaled(r)  # |q| without overflow / underflow
    nu = np.sqrt(np.einsum("...i,...i->...", unit, unit))
    return np.stack([s * nu, np.einsum("...i,...i->...", unit, d) / nu], axis=-1)


def inverse(dq: ArrayLike) -> Array:
    """Multiplicative inverse ``q⁻¹ - ε q⁻¹ q' q⁻¹`` of ``(..., 8)`` dual quaternions.

    Equal to :func:`conjugate` for unit dual quaternions, and to the inverse
    matrix for rigid transforms.

    Raises
    ------
    ZeroNormError
        If a real part is zero (such a dual quaternion has no inverse).
    OutOfRangeError
        If the inverse would overflow float64 (a real part of norm below about
        1e-308, or a dual part too large for it).
    """
    arr = _dq(dq)
    check_finite(arr, "dq", 1)
    r, d = arr[..., :4], arr[..., 4:]
    unit, s = quat._scaled(r)  # no overflow / underflow in |q|² for any finite q
    n2 = np.einsum("...i,...i->...", unit, unit)
    check_nonzero(np.where(np.all(r == 0, axis=-1), 0.0, n2), "dq", "real part")
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported below
        # The scale is divided out last; q⁻¹ q' q⁻¹ in this order overflows only when the result does.
        rinv = (_core.qconj(unit) / n2[..., None]) / s[..., None]
        dinv = -_core.qmul(_core.qmul(rinv, d), rinv)
        out = np.concatenate([rinv, dinv], axis=-1)
    check_representable(out, arr, "dq", 1, "The inverse")
    return out


def normalize(dq: ArrayLike) -> Array:
    """Unit dual quaternions ``dq / |dq|`` (division by the dual norm), shape ``(..., 8)``.

    The result satisfies ``|q| = 1`` and ``q . q' = 0`` to rounding.  For a dual
    quaternion that was a transform with noise, this keeps the rotation direction
    and projects the dual part onto the constraint.

    Exact to rounding for any finite scale: the division by the dual norm does not
    change when both parts are scaled alike, so they are first divided by the real
    part's largest component.

    Raises
    ------
    NonFiniteError, ZeroNormError
        For NaN / inf, or a zero real part (no silent identity).
    OutOfRangeError
        If the dual part is too large for the real part (``|q'| / |q|`` beyond float64).
    """
    arr = _dq(dq)
    check_finite(arr, "dq", 1)
    check_nonzero(np.where(np.all(arr[..., :4] == 0, axis=-1), 0.0, 1.0), "dq", "real part")
    _, s = quat._scaled(arr[..., :4])
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is reported below
        out = _core.dqnormalize(arr / s[..., None])
    check_representable(out, arr, "dq", 1, "The unit dual quaternion")
    return out


def is_unit(dq: ArrayLike, tol: float = UNIT_TOL) -> NDArray[np.bool_]:
    """Whether both unit constraints hold within `tol`, shape ``(...)``.

    ``| |q|² - 1 | <= tol`` and ``|q . q'| <= tol * max(1, |q'|)`` (the second
    relative to the dual part, so that metres and millimetres behave alike).
    NaN gives False.
    """
    with np.errstate(invalid="ignore", over="ignore"):  # NaN gives False, without a warning
        defect = call_kernel(_core.dqunitdefect, (dq,), ("dq",), _DQ)
    return np.asarray(defect <= tol)


def scalar_part(dq: ArrayLike) -> Array:
    """The dual scalar ``rw + ε dw``, shape ``(..., 2)`` (the seed's ``myDualScalarPart``)."""
    arr = _dq(dq)
    return arr[..., [0, 4]]


def vector_part(dq: ArrayLike) -> Array:
    """The dual vector, shape ``(..., 3, 2)``: rows x, y, z; columns real, dual (``myDualVectorPart``)."""
    arr = _dq(dq)
    return np.stack([arr[..., 1:4], arr[..., 5:8]], axis=-1)


def scale_dual(dq: ArrayLike, x: ArrayLike) -> Array:
    """Product of ``(..., 8)`` dual quaternions with ``(..., 2)`` dual numbers ``a + bε``: ``a q + ε (a q' + b q)``."""
    arr = _dq(dq)
    s = as_float_array(x, "x")
    check_core_shape(s, "x", (2,))
    check_broadcast([arr, s], ("dq", "x"), ((8,), (2,)))
    a, b = s[..., :1], s[..., 1:]
    return np.concatenate([a * arr[..., :4], a * arr[..., 4:] + b * arr[..., :4]], axis=-1)


# -- rigid transforms ----------------------------------------------------------


def from_rotation_translation(rotation: ArrayLike, translation: ArrayLike, tol: float = UNIT_TOL) -> Array:
    """Unit dual quaternions ``q + ε ½ (0, t) q`` from unit quaternions and translations.

    Parameters
    ----------
    rotation : array_like, shape (..., 4)
        Unit quaternions ``(w, x, y, z)`` (normalized if within `tol` of unit;
        rejected otherwise).  For a rotation matrix use
        ``quaternion.from_matrix(R)`` first, or :func:`from_matrix`.
    translation : array_like, shape (..., 3)
        Translations; leading axes broadcast against the rotations'.

    Returns
    -------
    ndarray, shape (..., 8)
    """
    q = quat._quat(rotation, "rotation")
    t = as_float_array(translation, "translation")
    check_core_shape(t, "translation", (3,))
    check_finite(t, "translation", 1)
    check_defect(q, _core.qunitdefect, "rotation", 1, tol, "a unit quaternion")
    q = q / np.sqrt(np.einsum("...i,...i->...", q, q))[..., None]
    return call_kernel(_core.dqfromrt, (q, t), ("rotation", "translation"), ((4,), (3,)))


def from_rotation(rotation: ArrayLike, tol: float = UNIT_TOL) -> Array:
    """Unit dual quaternions of pure rotations ``q + ε 0`` from ``(..., 4)`` unit quaternions."""
    q = quat._quat(rotation, "rotation")
    return from_rotation_translation(q, np.zeros(3, dtype=q.dtype), tol)


def from_translation(translation: ArrayLike) -> Array:
    """Unit dual quaternions of pure translations ``1 + ε ½ (0, t)`` from ``(..., 3)`` vectors."""
    t = as_float_array(translation, "translation")
    check_core_shape(t, "translation", (3,))
    check_finite(t, "translation", 1)
    out = np.zeros((*t.shape[:-1], 8), dtype=t.dtype)
    out[..., 0] = 1
    out[..., 5:] = t / 2
    return out


def as_rotation_translation(dq: ArrayLike, tol: float = UNIT_TOL) -> tuple[Array, Array]:
    """Unit quaternions ``(..., 4)`` and translations ``t = 2 vec(q' q*)`` ``(..., 3)``."""
    arr = _dq(dq)
    _check_unit(arr, "dq", tol)
    return np.array(arr[..., :4]), _core.dqtrans(arr)


def from_matrix(T: ArrayLike, tol: float | None = None, *, normalize: bool = False) -> Array:
    """Unit dual quaternions (real part ``w >= 0``) of ``(..., 4, 4)`` rigid transforms (the seed's ``dq(T)``).

    Parameters
    ----------
    T : array_like, shape (..., 4, 4)
        Homogeneous rigid transforms ``[R t; 0 1]``, row-major.
    tol : float, optional
        The largest defect ``max(max|RᵀR - I|, |det R - 1|)`` (and distance of the bottom
        row from ``(0, 0, 0, 1)``) accepted.  Default :data:`~dualquat._validation.UNIT_TOL`
        (1e-6), or with ``normalize=True`` 1e-3, which covers matrices printed with 4
        or more significant digits (the bound is worked out in ``docs/handeye.md``).
    normalize : bool
        Replace each rotation block by the nearest rotation (the polar factor ``U Vᵀ``
        of its SVD) before converting: for matrices read from files or typed from a
        paper.  Without it (the default) the algebra is strict: a matrix within `tol`
        is converted as it is.

    Raises
    ------
    NotRotationError
        If the 3 x 3 block is not a rotation within `tol` (see
        :func:`dualquat.quaternion.from_matrix`) or the bottom row is not
        ``(0, 0, 0, 1)`` within `tol`: a scaled, sheared or reflected matrix.  NaN or
        inf raise NonFiniteError.
    DualQuatError
        With ``normalize=True``, if `tol` is not a number from 0 to 0.1.
    """
    return dq_from_matrix(T, "T", tol, normalize)


def as_matrix(dq: ArrayLike, tol: float = UNIT_TOL) -> Array:
    """``(..., 4, 4)`` homogeneous transforms ``[R(q) t; 0 1]`` of unit dual quaternions.

    ``as_matrix(dq) == as_matrix(-dq)``.

    Raises
    ------
    NotUnitError
        If a dual quaternion is not unit within `tol` (call :func:`normalize` first if meant).
    """
    arr = _dq(dq)
    _check_unit(arr, "dq", tol)
    return _core.dqtomat(arr)


def transform_points(dq: ArrayLike, points: ArrayLike, tol: float = UNIT_TOL) -> Array:
    """Apply unit dual quaternions to points: ``R p + t``.

    Parameters
    ----------
    dq : array_like, shape (..., 8)
        Unit dual quaternions.
    points : array_like, shape (..., 3)
        Points; leading axes broadcast, so one transform applies to a batch of
        points (``dq`` shape ``(8,)``, points ``(N, 3)``), N transforms to N points,
        or every transform to every point (``dq`` ``(M, 1, 8)``, points ``(N, 3)``).

    Returns
    -------
    ndarray, shape (broadcast batch, 3)
    """
    arr = _dq(dq)
    _check_unit(arr, "dq", tol)
    return call_kernel(_core.dqtransform, (arr, points), ("dq", "points"), ((8,), (3,)))


class DualQuaternion(ArrayWrapper):
    """An immutable dual quaternion ``q + ε q'``, or a batch of them.

    ``DualQuaternion([1, 2, 3, 4, 5, 6, 7, 8])`` takes any ``(..., 8)`` array (unit or
    not, as in the seed).  ``a * b`` is the dual-quaternion product (for rigid
    transforms, ``T_a @ T_b``); a real number or array scales; a
    :class:`DualNumber` multiplies as a dual scalar.

    Examples
    --------
    >>> dq1 = DualQuaternion([1, 2, 3, 4, 5, 6, 7, 8])
    >>> dq2 = DualQuaternion([2, 1, 4, 7, 1, 2, 3, 1])
    >>> print(dq1 * dq2)
    (-40 + 10i + 0j + 20k) + ε(-96 + 29i + 12j + 73k)
    """

    __slots__ = ()
    _core = (8,)
    _argname = "dq"

    # -- constructors ------------------------------------------------------
    @classmethod
    def identity(cls, shape: tuple[int, ...] = ()) -> Self:
        """Identity transforms of batch shape `shape`."""
        return cls._wrap(identity(shape))

    @classmethod
    def from_quaternions(cls, real: ArrayLike, dual: ArrayLike) -> Self:
        """``real + ε dual`` from two quaternions (``Quaternion`` objects or ``(..., 4)`` arrays)."""
        return cls._wrap(from_quaternions(real, dual))

    @classmethod
    def from_scalar_vector(cls, scalar: ArrayLike, vector: ArrayLike) -> Self:
        """From a dual scalar ``(..., 2)`` and a dual vector ``(..., 3, 2)``."""
        return cls._wrap(from_scalar_vector(scalar, vector))

    @classmethod
    def from_matrix(cls, T: ArrayLike, tol: float | None = None, *, normalize: bool = False) -> Self:
        """From ``(..., 4, 4)`` rigid transforms (``normalize=True``: re-orthonormalised); see :func:`from_matrix`."""
        return cls._wrap(from_matrix(T, tol, normalize=normalize))

    @classmethod
    def from_rotation_translation(cls, rotation: ArrayLike, translation: ArrayLike, tol: float = UNIT_TOL) -> Self:
        """From unit quaternions ``(..., 4)`` (or ``Quaternion``) and translations ``(..., 3)``."""
        return cls._wrap(from_rotation_translation(rotation, translation, tol))

    @classmethod
    def from_rotation(cls, rotation: ArrayLike, tol: float = UNIT_TOL) -> Self:
        """A pure rotation from unit quaternions ``(..., 4)``."""
        return cls._wrap(from_rotation(rotation, tol))

    @classmethod
    def from_translation(cls, translation: ArrayLike) -> Self:
        """A pure translation from ``(..., 3)`` vectors."""
        return cls._wrap(from_translation(translation))

    # -- parts -------------------------------------------------------------
    @property
    def real(self) -> Quaternion:
        """The real quaternion q."""
        return Quaternion._wrap(self._data[..., :4])

    @property
    def dual(self) -> Quaternion:
        """The dual quaternion q'."""
        return Quaternion._wrap(self._data[..., 4:])

    def scalar_part(self) -> DualNumber:
        """The dual scalar ``rw + ε dw``."""
        return DualNumber.from_array(scalar_part(self._data))

    def vector_part(self) -> Array:
        """The dual vector, shape ``(..., 3, 2)`` (rows x, y, z; columns real, dual)."""
        return vector_part(self._data)

    # -- algebra -----------------------------------------------------------
    def __mul__(self, other: Any) -> Self:
        if isinstance(other, DualQuaternion):
            return self._wrap(call_kernel(_core.dqmul, (self._data, other._data), ("a", "b"), _DQDQ))
        if isinstance(other, DualNumber):
            return self._wrap(scale_dual(self._data, np.asarray(other)))
        return self._scale(other)

    def __rmul__(self, other: Any) -> Self:
        if isinstance(other, DualNumber):  # dual scalars commute with dual quaternions
            return self._wrap(scale_dual(self._data, np.asarray(other)))
        return self._scale(other)

    def conj(self, kind: ConjugateKind = "quaternion") -> Self:
        """A conjugate: ``"quaternion"`` (default, the seed's), ``"dual"`` or ``"both"``; see :func:`conjugate`."""
        return self._wrap(conjugate(self._data, kind))

    def squared_norm(self) -> DualNumber:
        """``dq * dq.conj()`` as a dual number ``|q|² + ε 2 q . q'``."""
        return DualNumber.from_array(squared_norm(self._data))

    def norm(self) -> DualNumber:
        """The dual norm ``|q| + ε (q . q') / |q|``."""
        return DualNumber.from_array(norm(self._data))

    def inverse(self) -> Self:
        """The multiplicative inverse (the matrix inverse for rigid transforms)."""
        return self._wrap(inverse(self._data))

    def normalized(self) -> Self:
        """Division by the dual norm: a unit dual quaternion."""
        return self._wrap(normalize(self._data))

    def is_unit(self, tol: float = UNIT_TOL) -> NDArray[np.bool_]:
        """Whether both unit constraints hold within `tol`, shape ``(...)``."""
        return is_unit(self._data, tol)

    # -- rigid transforms --------------------------------------------------
    def as_matrix(self, tol: float = UNIT_TOL) -> Array:
        """``(..., 4, 4)`` homogeneous transforms; the dual quaternion must be unit."""
        return as_matrix(self._data, tol)

    def as_rotation_translation(self, tol: float = UNIT_TOL) -> tuple[Quaternion, Array]:
        """The rotation as a :class:`Quaternion` and the translation ``(..., 3)``."""
        q, t = as_rotation_translation(self._data, tol)
        return Quaternion._wrap(q), t

    def transform_points(self, points: ArrayLike, tol: float = UNIT_TOL) -> Array:
        """``R p + t`` for ``(..., 3)`` points; see :func:`transform_points`."""
        return transform_points(self._data, points, tol)

    # -- screws, exp / log, interpolation (dualquat.screw, dualquat.interpolate) --
    @classmethod
    def from_screw(cls, theta: ArrayLike, d: ArrayLike, l: ArrayLike, m: ArrayLike, tol: float = UNIT_TOL) -> Self:  # noqa: E741
        """From screw parameters: angle θ, translation d along the axis, axis direction l and moment m."""
        return cls._wrap(screw.from_screw(theta, d, l, m, tol))

    @classmethod
    def exp(cls, twist: ArrayLike) -> Self:
        """From twists ``(ω, v)``, rotation first, shape ``(..., 6)``; see :func:`dualquat.screw.exp`."""
        return cls._wrap(screw.exp(twist))

    def log(self, tol: float = UNIT_TOL) -> Array:
        """The shortest twist ``(ω, v)``, shape ``(..., 6)``; see :func:`dualquat.screw.log`."""
        return screw.log(self._data, tol)

    def as_screw(self, tol: float = UNIT_TOL) -> ScrewParameters:
        """Screw parameters (θ, d, l, m, c); see :func:`dualquat.screw.screw_parameters`."""
        return screw.screw_parameters(self._data, tol)

    def dual_angle(self, tol: float = UNIT_TOL) -> DualNumber:
        """The dual angle ``θ + ε d``."""
        return DualNumber.from_array(self.as_screw(tol).dual_angle)

    def screw_axis(self, tol: float = UNIT_TOL) -> PlueckerLine:
        """The screw axis as a Pluecker line ``l + ε m``."""
        return PlueckerLine._wrap(self.as_screw(tol).line)

    def transform_lines(self, lines: Any, tol: float = UNIT_TOL) -> PlueckerLine:
        """Move Pluecker lines (``PlueckerLine`` or ``(..., 3, 2)`` arrays): ``(R l, R m + t x R l)``."""
        return PlueckerLine._wrap(screw.transform_lines(self._data, np.asarray(lines), tol))

    def __pow__(self, t: Any) -> Self:
        """Screw power ``dq ** t = exp(t log dq)`` for real t (scalar or array over the batch)."""
        if isinstance(t, ArrayWrapper):
            return NotImplemented
        return self._wrap(interpolate.power(self._data, t))

    def sclerp(self, other: DualQuaternion, t: ArrayLike, tol: float = UNIT_TOL) -> Self:
        """Screw linear interpolation from self (t = 0) to `other` (t = 1); see :func:`dualquat.interpolate.sclerp`."""
        return self._wrap(interpolate.sclerp(self._data, np.asarray(other), t, tol))

    def _format_element(self, element: Array) -> str:
        return format_dual_quaternion(element.tolist())
