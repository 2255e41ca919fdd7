"""Dual numbers ``a + b ε`` with ``ε² = 0``, as functions on float arrays and a thin class.

Conventions
-----------
- A dual number is an array of shape ``(..., 2)`` = ``(a, b)`` for ``a + b ε``; a is the
  real part, b the dual part.  Every function broadcasts over the leading (batch) axes.
- A dual vector is an array of shape ``(..., 3, 2)``: rows x, y, z, columns (real, dual),
  the layout of the seed's ``myDual*Vect`` helpers.
- A real function extends to dual numbers by ``f(a + b ε) = f(a) + b f'(a) ε`` (forward-mode
  differentiation): the dual part of ``f(a + ε)`` is the derivative ``f'(a)``.

Every array function accepts plain arrays, nested sequences or :class:`DualNumber` objects
(through ``np.asarray``) and returns an ndarray, except :func:`arctan2`, which returns a
:class:`DualNumber` when one of its arguments is one (it is the only two-argument dual
function without a method on the class).

Errors and non-finite input
---------------------------
- A wrong shape raises :class:`~dualquat.errors.ShapeError`, e.g.
  "Expected `x` to have shape (..., 2), got (5,)."; complex, object or string input is
  rejected the same way; batch shapes that do not broadcast together raise ``ShapeError``.
- Plain arithmetic (:func:`add`, :func:`subtract`, :func:`multiply`, :func:`conjugate`,
  :func:`scale`, :func:`sin`, :func:`cos`, :func:`tan`, :func:`exp`, :func:`power` with an
  integer exponent and the dual-vector functions) has no domain to check and propagates
  NaN and inf as numpy does.
- The functions that check a domain (:func:`divide`, :func:`sqrt`, :func:`log`,
  :func:`arctan2`, :func:`power` with a non-integer or dual exponent) first reject NaN and inf
  with :class:`~dualquat.errors.NonFiniteError` naming the argument and the first bad index,
  so that a NaN is never reported as a domain error.  A real part equal to zero where an
  inverse is needed raises :class:`~dualquat.errors.ZeroNormError`; any other value outside
  the domain (negative real part in :func:`sqrt`, non-positive real part in :func:`log`)
  raises :class:`~dualquat.errors.DualQuatError`.  All of them are ``ValueError``.
- Indices in messages are over the batch axes of the named argument; when a message names
  two arguments it is over their broadcast batch shape.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._format import format_dual_number
from ._validation import (
    as_float_array,
    at_index,
    broadcast_batches,
    check_core_shape,
    check_finite,
    check_nonzero,
    first_bad_index,
)
from ._wrapper import ArrayWrapper
from .errors import DualQuatError, NonFiniteError, ZeroNormError

__all__ = [
    "DualNumber",
    "add",
    "arctan2",
    "conjugate",
    "cos",
    "divide",
    "exp",
    "log",
    "multiply",
    "power",
    "scale",
    "sin",
    "sqrt",
    "subtract",
    "tan",
    "vector_cross",
    "vector_dot",
    "vector_scale",
]

FloatArray = NDArray[np.floating[Any]]

_DUAL = (2,)
_VECTOR = (3, 2)


# -- helpers ------------------------------------------------------------------------------
def _dual(value: Any, name: str) -> FloatArray:
    """Convert `value` to a float array of shape ``(..., 2)`` or raise naming `name`."""
    arr = as_float_array(value, name)
    check_core_shape(arr, name, _DUAL)
    return arr


def _vector(value: Any, name: str) -> FloatArray:
    """Convert `value` to a float array of shape ``(..., 3, 2)`` or raise naming `name`."""
    arr = as_float_array(value, name)
    check_core_shape(arr, name, _VECTOR)
    return arr


def _batch(arr: FloatArray, ncore: int) -> tuple[int, ...]:
    return tuple(arr.shape[: arr.ndim - ncore])


_broadcast = broadcast_batches


def _pack(a: Any, b: Any) -> FloatArray:
    """Stack real and dual parts into a ``(..., 2)`` array."""
    a_arr, b_arr = np.broadcast_arrays(np.asarray(a), np.asarray(b))
    return np.stack((a_arr, b_arr), axis=-1)


def _reduce_to(mask: NDArray[np.bool_], shape: tuple[int, ...]) -> NDArray[np.bool_]:
    """Reduce a mask over a broadcast batch shape to the batch `shape` of one argument."""
    m = np.asarray(mask)
    extra = m.ndim - len(shape)
    if extra:
        m = np.asarray(m.any(axis=tuple(range(extra))))
    axes = tuple(i for i, n in enumerate(shape) if n == 1 and m.shape[i] != 1)
    if axes:
        m = np.asarray(m.any(axis=axes, keepdims=True))
    return m


def _raise_at(error: type[DualQuatError], mask: NDArray[np.bool_], text: str) -> None:
    """Raise `error` with `text` (containing ``{at}``) if any of `mask` is True."""
    mask = np.asarray(mask)
    if mask.any():
        raise error(text.format(at=at_index(first_bad_index(mask))))


# -- arithmetic ---------------------------------------------------------------------------
def add(x: Any, y: Any) -> FloatArray:
    """Sum of dual numbers, ``(a + b ε) + (c + d ε) = (a + c) + (b + d) ε``.

    Parameters
    ----------
    x, y : array_like or DualNumber, shape (..., 2)
        Dual numbers ``(a, b)``; their batch shapes broadcast together.

    Returns
    -------
    ndarray, shape (..., 2)
        The sum ``(a, b)`` per element.
    """
    xa, ya = _dual(x, "x"), _dual(y, "y")
    _broadcast({"x": _batch(xa, 1), "y": _batch(ya, 1)})
    return xa + ya


def subtract(x: Any, y: Any) -> FloatArray:
    """Difference of dual numbers, ``(a + b ε) - (c + d ε) = (a - c) + (b - d) ε``.

    Parameters
    ----------
    x, y : array_like or DualNumber, shape (..., 2)
        Dual numbers ``(a, b)``; their batch shapes broadcast together.

    Returns
    -------
    ndarray, shape (..., 2)
        The difference ``(a, b)`` per element.
    """
    xa, ya = _dual(x, "x"), _dual(y, "y")
    _broadcast({"x": _batch(xa, 1), "y": _batch(ya, 1)})
    return xa - ya


def multiply(x: Any, y: Any) -> FloatArray:
    """Product of dual numbers, ``(a + b ε)(c + d ε) = ac + (ad + bc) ε`` (seed: ``myDualProd``).

    Parameters
    ----------
    x, y : array_like or DualNumber, shape (..., 2)
        Dual numbers ``(a, b)``; their batch shapes broadcast together.

    Returns
    -------
    ndarray, shape (..., 2)
        The product ``(a, b)`` per element.

    Examples
    --------
    >>> multiply([1.0, 5.0], [2.0, 1.0])
    array([ 2., 11.])
    """
    xa, ya = _dual(x, "x"), _dual(y, "y")
    _broadcast({"x": _batch(xa, 1), "y": _batch(ya, 1)})
    a, b = xa[..., 0], xa[..., 1]
    c, d = ya[..., 0], ya[..., 1]
    return _pack(a * c, a * d + b * c)


def divide(x: Any, y: Any) -> FloatArray:
    """Quotient of dual numbers, ``(a + b ε) / (c + d ε) = a/c + (bc - ad)/c² ε``.

    Parameters
    ----------
    x, y : array_like or DualNumber, shape (..., 2)
        Dual numbers ``(a, b)``; their batch shapes broadcast together.  Every real part
        of `y` must be nonzero.

    Returns
    -------
    ndarray, shape (..., 2)
        The quotient ``(a, b)`` per element.

    Raises
    ------
    NonFiniteError
        If `x` or `y` holds NaN or inf.
    ZeroNormError
        If a real part of `y` is zero (the divisor is not invertible).
    """
    xa, ya = _dual(x, "x"), _dual(y, "y")
    _broadcast({"x": _batch(xa, 1), "y": _batch(ya, 1)})
    check_finite(xa, "x", ncore=1)
    check_finite(ya, "y", ncore=1)
    check_nonzero(ya[..., 0], "y", "real part")
    a, b = xa[..., 0], xa[..., 1]
    c, d = ya[..., 0], ya[..., 1]
    return _pack(a / c, (b * c - a * d) / (c * c))


def conjugate(x: Any) -> FloatArray:
    """Dual conjugate, ``conj(a + b ε) = a - b ε``.

    Parameters
    ----------
    x : array_like or DualNumber, shape (..., 2)
        Dual numbers ``(a, b)``.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(a, -b)`` per element; ``x * conj(x) = a²`` with zero dual part.
    """
    xa = _dual(x, "x")
    return _pack(xa[..., 0], -xa[..., 1])


def scale(x: Any, s: Any) -> FloatArray:
    """Multiply dual numbers by real scalars, ``s (a + b ε) = sa + sb ε``.

    Parameters
    ----------
    x : array_like or DualNumber, shape (..., 2)
        Dual numbers ``(a, b)``.
    s : array_like, shape (...)
        Real scalars; their shape broadcasts with the batch shape of `x`.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(sa, sb)`` per element.
    """
    xa = _dual(x, "x")
    sa = as_float_array(s, "s")
    _broadcast({"x": _batch(xa, 1), "s": sa.shape})
    return xa * sa[..., np.newaxis]


# -- dual functions -----------------------------------------------------------------------
def sqrt(x: Any) -> FloatArray:
    """Dual square root, ``sqrt(a + b ε) = sqrt(a) + b / (2 sqrt(a)) ε``.

    Parameters
    ----------
    x : array_like or DualNumber, shape (..., 2)
        Dual numbers ``(a, b)`` with ``a > 0``, or ``a == b == 0`` (whose root is 0).

    Returns
    -------
    ndarray, shape (..., 2)
        The principal root ``(a, b)`` per element; it squares back to `x`.

    Raises
    ------
    NonFiniteError
        If `x` holds NaN or inf.
    DualQuatError
        If a real part is negative, or zero with a nonzero dual part (no dual number
        squares to ``0 + b ε`` with ``b != 0``).
    """
    xa = _dual(x, "x")
    check_finite(xa, "x", ncore=1)
    a, b = xa[..., 0], xa[..., 1]
    _raise_at(
        DualQuatError,
        a < 0,
        "`x` has a negative real part{at}: the dual square root needs a >= 0.",
    )
    zero = a == 0
    _raise_at(
        DualQuatError,
        zero & (b != 0),
        "`x` has a zero real part and a nonzero dual part{at}: sqrt(0 + bε) is not a dual number for b != 0.",
    )
    root = np.sqrt(a)
    with np.errstate(divide="ignore", invalid="ignore"):
        dual = np.where(zero, 0.0, b / (2.0 * root))
    return _pack(root, dual)


def sin(x: Any) -> FloatArray:
    """Dual sine, ``sin(a + b ε) = sin(a) + b cos(a) ε``.

    Parameters
    ----------
    x : array_like or DualNumber, shape (..., 2)
        Dual numbers ``(a, b)``, a in radians.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(sin a, b cos a)`` per element.
    """
    xa = _dual(x, "x")
    a, b = xa[..., 0], xa[..., 1]
    return _pack(np.sin(a), b * np.cos(a))


def cos(x: Any) -> FloatArray:
    """Dual cosine, ``cos(a + b ε) = cos(a) - b sin(a) ε``.

    Parameters
    ----------
    x : array_like or DualNumber, shape (..., 2)
        Dual numbers ``(a, b)``, a in radians.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(cos a, -b sin a)`` per element.
    """
    xa = _dual(x, "x")
    a, b = xa[..., 0], xa[..., 1]
    return _pack(np.cos(a), -b * np.sin(a))


def tan(x: Any) -> FloatArray:
    """Dual tangent, ``tan(a + b ε) = tan(a) + b (1 + tan²(a)) ε``.

    Parameters
    ----------
    x : array_like or DualNumber, shape (..., 2)
        Dual numbers ``(a, b)``, a in radians.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(tan a, b / cos² a)`` per element.
    """
    xa = _dual(x, "x")
    a, b = xa[..., 0], xa[..., 1]
    t = np.tan(a)
    return _pack(t, b * (1.0 + t * t))


def arctan2(y: Any, x: Any) -> Any:
    """Dual two-argument arctangent, the angle of the point ``(x, y)`` with dual coordinates.

    ``arctan2(y, x) = atan2(y.a, x.a) + (x.a y.b - y.a x.b) / (x.a² + y.a²) ε``.

    Parameters
    ----------
    y, x : array_like or DualNumber, shape (..., 2)
        Dual numbers ``(a, b)``; their batch shapes broadcast together.  For every
        element, ``y.a`` and ``x.a`` must not both be zero.

    Returns
    -------
    ndarray or DualNumber, shape (..., 2)
        ``(a, b)`` per element with a in ``[-pi, pi]``; a :class:`DualNumber` if `y` or `x`
        is one, else an ndarray.

    Raises
    ------
    NonFiniteError
        If `y` or `x` holds NaN or inf.
    ZeroNormError
        If both real parts are zero (the angle is undefined); the index is over the
        broadcast batch shape.
    """
    ya, xa = _dual(y, "y"), _dual(x, "x")
    _broadcast({"y": _batch(ya, 1), "x": _batch(xa, 1)})
    check_finite(ya, "y", ncore=1)
    check_finite(xa, "x", ncore=1)
    y0, y1 = ya[..., 0], ya[..., 1]
    x0, x1 = xa[..., 0], xa[..., 1]
    r = np.hypot(x0, y0)
    _raise_at(ZeroNormError, r == 0, "`y` and `x` both have a zero real part{at}.")
    # (x0 y1 - y0 x1) / r² written with x0/r and y0/r so that it neither overflows nor underflows.
    out = _pack(np.arctan2(y0, x0), ((x0 / r) * y1 - (y0 / r) * x1) / r)
    if isinstance(y, DualNumber) or isinstance(x, DualNumber):
        return DualNumber._wrap(out)
    return out


def exp(x: Any) -> FloatArray:
    """Dual exponential, ``exp(a + b ε) = exp(a) + b exp(a) ε``.

    Parameters
    ----------
    x : array_like or DualNumber, shape (..., 2)
        Dual numbers ``(a, b)``.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(exp a, b exp a)`` per element.
    """
    xa = _dual(x, "x")
    a, b = xa[..., 0], xa[..., 1]
    e = np.exp(a)
    return _pack(e, b * e)


def log(x: Any) -> FloatArray:
    """Dual natural logarithm, ``log(a + b ε) = log(a) + (b / a) ε``.

    Parameters
    ----------
    x : array_like or DualNumber, shape (..., 2)
        Dual numbers ``(a, b)`` with ``a > 0``.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(log a, b / a)`` per element; :func:`exp` maps it back to `x`.

    Raises
    ------
    NonFiniteError
        If `x` holds NaN or inf.
    DualQuatError
        If a real part is zero or negative.
    """
    xa = _dual(x, "x")
    check_finite(xa, "x", ncore=1)
    a, b = xa[..., 0], xa[..., 1]
    _raise_at(
        DualQuatError,
        a <= 0,
        "`x` has a non-positive real part{at}: the dual logarithm needs a > 0.",
    )
    return _pack(np.log(a), b / a)


def _power_real(xa: FloatArray, pa: FloatArray) -> FloatArray:
    """``x ** p`` for real exponents `pa` (already a float array)."""
    xb = _batch(xa, 1)
    _broadcast({"x": xb, "p": pa.shape})
    check_finite(pa, "p", ncore=0)
    a, b = xa[..., 0], xa[..., 1]
    fractional = pa != np.floor(pa)
    if np.any(fractional):
        # Where p is not an integer, a ** p is only real for a > 0.
        needs_domain = np.broadcast_to(fractional, np.broadcast_shapes(xb, pa.shape))
        finite = np.isfinite(a) & np.isfinite(b)
        _raise_at(
            NonFiniteError,
            _reduce_to(needs_domain & ~finite, xb),
            "`x` contains NaN or inf{at}.",
        )
        _raise_at(
            DualQuatError,
            _reduce_to(needs_domain & (a <= 0), xb),
            "`x` has a non-positive real part{at}: a dual power with a non-integer exponent needs a > 0.",
        )
    _raise_at(
        ZeroNormError,
        _reduce_to((pa < 0) & (a == 0), xb),
        "`x` has a zero real part{at}: a negative exponent needs a nonzero real part.",
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        real = np.power(a, pa)
        # p == 0 is the constant 1 (0 ** 0 == 1 as in numpy); its derivative is exactly 0
        # even where a ** (p - 1) is infinite.  For p >= 1, 0 ** (p - 1) is finite.
        dual = np.where(pa == 0, 0.0, pa * np.power(a, pa - 1.0) * b)
    return _pack(real, dual)


def _power_dual(xa: FloatArray, pa: FloatArray) -> FloatArray:
    """``x ** p = exp(p log x)`` for dual exponents `pa` of shape (..., 2)."""
    _broadcast({"x": _batch(xa, 1), "p": _batch(pa, 1)})
    check_finite(xa, "x", ncore=1)
    check_finite(pa, "p", ncore=1)
    a, b = xa[..., 0], xa[..., 1]
    c, d = pa[..., 0], pa[..., 1]
    _raise_at(
        DualQuatError,
        a <= 0,
        "`x` has a non-positive real part{at}: a dual power with a dual exponent needs a > 0.",
    )
    real = np.power(a, c)
    return _pack(real, real * (c * (b / a) + d * np.log(a)))


def power(x: Any, p: Any, *, dual_exponent: bool | None = None) -> FloatArray:
    """Dual power ``x ** p`` with a real or a dual exponent.

    Real exponent: ``(a + b ε) ** p = a**p + p a**(p - 1) b ε``.  Dual exponent
    ``p = c + d ε``: ``x ** p = exp(p log x) = a**c + a**c (c b / a + d log a) ε``.

    Parameters
    ----------
    x : array_like or DualNumber, shape (..., 2)
        Dual numbers ``(a, b)``.
    p : array_like, shape (...), or array_like or DualNumber, shape (..., 2)
        Real exponents whose shape broadcasts with the batch shape of `x`, or dual
        exponents ``(c, d)``.
    dual_exponent : bool or None, optional
        Whether `p` holds dual exponents of shape ``(..., 2)``.  The default None means
        True if `p` is a :class:`DualNumber` and False otherwise, so a plain array is
        always read as real exponents (its shape never changes its meaning); pass True
        to give dual exponents as a plain ``(..., 2)`` array.

    Returns
    -------
    ndarray, shape (..., 2)
        ``(a, b)`` per element.

    Raises
    ------
    NonFiniteError
        If a real exponent is NaN or inf; if `x` holds NaN or inf where the exponent is
        not an integer; or, for dual exponents, if `x` or `p` holds NaN or inf.
    DualQuatError
        If a real part of `x` is zero or negative where the exponent is not an integer,
        and always for a dual exponent.
    ZeroNormError
        If a real part of `x` is zero where the (integer) exponent is negative.

    Notes
    -----
    An integer exponent accepts any real part: negative ones (``(-2 + ε) ** 3``) and zero
    for ``p >= 0`` (``(0 + bε) ** 1 = bε``, ``(0 + bε) ** p = 0`` for ``p >= 2`` and
    ``(0 + bε) ** 0 = 1``, the numpy convention ``0 ** 0 == 1``).  With an integer exponent
    the function is plain arithmetic and propagates NaN in `x` like numpy.
    """
    xa = _dual(x, "x")
    if dual_exponent is None:
        dual_exponent = isinstance(p, DualNumber)
    elif not dual_exponent and isinstance(p, DualNumber):
        raise TypeError("`p` is a DualNumber but dual_exponent=False was given.")
    if dual_exponent:
        return _power_dual(xa, _dual(p, "p"))
    return _power_real(xa, as_float_array(p, "p"))


# -- dual vectors -------------------------------------------------------------------------
def vector_dot(u: Any, v: Any) -> FloatArray:
    """Dot product of dual vectors, ``u · v = ua · va + (ua · vb + ub · va) ε`` (seed: ``myDualDotProd``).

    Parameters
    ----------
    u, v : array_like, shape (..., 3, 2)
        Dual vectors: rows x, y, z; columns real part, dual part.  Their batch shapes
        broadcast together.

    Returns
    -------
    ndarray, shape (..., 2)
        The dual number ``(a, b)`` per element.
    """
    ua, va = _vector(u, "u"), _vector(v, "v")
    _broadcast({"u": _batch(ua, 2), "v": _batch(va, 2)})
    u0, u1 = ua[..., 0], ua[..., 1]
    v0, v1 = va[..., 0], va[..., 1]
    return _pack(np.sum(u0 * v0, axis=-1), np.sum(u0 * v1 + u1 * v0, axis=-1))


def vector_cross(u: Any, v: Any) -> FloatArray:
    """Cross product of dual vectors, ``u × v = ua × va + (ua × vb + ub × va) ε`` (seed: ``myDualCrossVect``).

    Parameters
    ----------
    u, v : array_like, shape (..., 3, 2)
        Dual vectors: rows x, y, z; columns real part, dual part.  Their batch shapes
        broadcast together.

    Returns
    -------
    ndarray, shape (..., 3, 2)
        The dual vector per element.
    """
    ua, va = _vector(u, "u"), _vector(v, "v")
    _broadcast({"u": _batch(ua, 2), "v": _batch(va, 2)})
    u0, u1 = ua[..., 0], ua[..., 1]
    v0, v1 = va[..., 0], va[..., 1]
    return _pack(np.cross(u0, v0), np.cross(u0, v1) + np.cross(u1, v0))


def vector_scale(s: Any, v: Any) -> FloatArray:
    """Dual scalar times dual vector, ``(sa + sb ε) v = sa va + (sa vb + sb va) ε`` (``myDualProdVect``).

    Parameters
    ----------
    s : array_like or DualNumber, shape (..., 2)
        Dual scalars ``(a, b)``.
    v : array_like, shape (..., 3, 2)
        Dual vectors: rows x, y, z; columns real part, dual part.  The batch shapes of
        `s` and `v` broadcast together.

    Returns
    -------
    ndarray, shape (..., 3, 2)
        The dual vector per element.
    """
    sa, va = _dual(s, "s"), _vector(v, "v")
    _broadcast({"s": _batch(sa, 1), "v": _batch(va, 2)})
    s0, s1 = sa[..., 0, np.newaxis], sa[..., 1, np.newaxis]
    v0, v1 = va[..., 0], va[..., 1]
    return _pack(s0 * v0, s0 * v1 + s1 * v0)


# -- class --------------------------------------------------------------------------------
def _dual_operator(fn: Callable[[Any, Any], FloatArray], reflected: bool = False) -> Callable[..., Any]:
    """The binary operator of DualNumber that applies `fn` (``fn(other, self)`` when `reflected`)."""

    def operator(self: DualNumber, other: Any) -> DualNumber:
        o = self._operand(other)
        if o is None:
            return NotImplemented
        return self._wrap(fn(o, self._data) if reflected else fn(self._data, o))

    return operator


class DualNumber(ArrayWrapper):
    """An immutable dual number ``a + b ε`` (``ε² = 0``), or a batch of them.

    Parameters
    ----------
    a : array_like
        Real part(s), real numbers.
    b : array_like, optional
        Dual part(s), real numbers; broadcasts with `a`.  Default 0.

    Notes
    -----
    The value is one read-only float array of shape ``(..., 2)`` = ``(a, b)``
    (``np.asarray(x)``); ``x.shape`` is the batch shape, ``()`` for a single number.
    A real number ``r`` in an operator means ``r + 0 ε``, on either side.

    Examples
    --------
    >>> print(DualNumber(3, 2) * DualNumber(1, -1))
    3 - 1ε
    >>> DualNumber([1, 2], 0.5).shape
    (2,)
    """

    __slots__ = ()
    _core = _DUAL
    _argname = "x"

    def __init__(self, a: Any, b: Any = 0.0) -> None:
        if isinstance(a, ArrayWrapper) or isinstance(b, ArrayWrapper):
            raise TypeError(
                "DualNumber(a, b) takes real and dual parts; use DualNumber.from_array for a (..., 2) array."
            )
        a_arr = as_float_array(a, "a")
        b_arr = as_float_array(b, "b")
        _broadcast({"a": a_arr.shape, "b": b_arr.shape})
        self._set(_pack(a_arr, b_arr))

    @classmethod
    def from_array(cls, arr: Any) -> DualNumber:
        """Dual numbers from an array of shape ``(..., 2)`` = ``(a, b)``."""
        return cls._wrap(np.array(_dual(arr, "x"), copy=True))

    # -- parts ------------------------------------------------------------------------------
    @property
    def real(self) -> FloatArray:
        """Real part a, read-only, of the batch shape."""
        return self._data[..., 0]

    @property
    def dual(self) -> FloatArray:
        """Dual part b, read-only, of the batch shape."""
        return self._data[..., 1]

    # -- operators --------------------------------------------------------------------------
    def _operand(self, other: Any) -> FloatArray | None:
        """`other` as a ``(..., 2)`` array: a DualNumber, or reals ``r + 0 ε``; None otherwise."""
        if isinstance(other, DualNumber):
            return other._data
        if isinstance(other, ArrayWrapper):
            return None
        try:
            arr = np.asarray(other)
        except Exception:  # pragma: no cover - exotic objects
            return None
        if arr.dtype.kind not in "biuf":
            return None
        arr = as_float_array(arr, "other")
        return _pack(arr, np.zeros_like(arr))

    __add__ = _dual_operator(add)
    __radd__ = _dual_operator(add, reflected=True)
    __sub__ = _dual_operator(subtract)
    __rsub__ = _dual_operator(subtract, reflected=True)
    __mul__ = _dual_operator(multiply)
    __rmul__ = _dual_operator(multiply, reflected=True)
    __truediv__ = _dual_operator(divide)
    __rtruediv__ = _dual_operator(divide, reflected=True)

    def __pow__(self, p: Any) -> DualNumber:
        if isinstance(p, ArrayWrapper) and not isinstance(p, DualNumber):
            return NotImplemented
        return self._wrap(power(self._data, p))

    def __rpow__(self, base: Any) -> DualNumber:
        o = self._operand(base)
        return NotImplemented if o is None else self._wrap(power(o, self._data, dual_exponent=True))

    # -- functions --------------------------------------------------------------------------
    def conj(self) -> DualNumber:
        """Dual conjugate ``a - b ε`` (see :func:`conjugate`)."""
        return self._wrap(conjugate(self._data))

    def sqrt(self) -> DualNumber:
        """Dual square root (see :func:`sqrt`)."""
        return self._wrap(sqrt(self._data))

    def sin(self) -> DualNumber:
        """Dual sine (see :func:`sin`)."""
        return self._wrap(sin(self._data))

    def cos(self) -> DualNumber:
        """Dual cosine (see :func:`cos`)."""
        return self._wrap(cos(self._data))

    def tan(self) -> DualNumber:
        """Dual tangent (see :func:`tan`)."""
        return self._wrap(tan(self._data))

    def exp(self) -> DualNumber:
        """Dual exponential (see :func:`exp`)."""
        return self._wrap(exp(self._data))

    def log(self) -> DualNumber:
        """Dual natural logarithm (see :func:`log`)."""
        return self._wrap(log(self._data))

    # -- display ----------------------------------------------------------------------------
    def _format_element(self, element: FloatArray) -> str:
        return format_dual_number(element.tolist())

    def __repr__(self) -> str:
        if not self.shape:
            return f"DualNumber({float(self._data[0])!r}, {float(self._data[1])!r})"
        prefix = "DualNumber.from_array("
        return prefix + np.array2string(self._data, separator=", ", prefix=prefix) + ")"
