"""The one place for shape, dtype, finiteness and unit checks, and their wording.

Every public function converts and checks its arguments through these helpers so
that errors read the same everywhere::

    Expected `dq` to have shape (..., 8), got (5,).
    `q` contains NaN or inf at index (2,).
    `T` is not a rigid transform at index (0,): constraint error 0.3 exceeds the tolerance 1e-06.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from .errors import DualQuatError, NonFiniteError, NotUnitError, OutOfRangeError, ShapeError, ZeroNormError

__all__ = [
    "MAX_ANGLE",
    "UNIT_TOL",
    "as_float_array",
    "at_index",
    "broadcast_batches",
    "call_kernel",
    "check_angle",
    "check_broadcast",
    "check_core_shape",
    "check_defect",
    "check_finite",
    "check_finite_number",
    "check_nonzero",
    "check_positive",
    "check_representable",
    "first_bad_index",
    "format_index",
    "safe_norm",
    "shape_text",
]

#: Default tolerance for accepting a quaternion or dual quaternion as unit and a
#: matrix as a rotation: ``| |q|^2 - 1 | <= UNIT_TOL``, ``|q . q'| <= UNIT_TOL * max(1, |q'|)``,
#: ``max|R^T R - I| <= UNIT_TOL`` and ``|det R - 1| <= UNIT_TOL``.  It admits values
#: written to files with six or more decimals and rejects anything that is not
#: meant to be unit.
UNIT_TOL = 1e-6

#: The largest rotation angle (radians) read from a rotation vector or an angle: beyond it,
#: the float64 rounding of the angle alone (``1e9 * 2.2e-16 / 2`` rad) moves the rotation
#: by more than 1e-7 rad, and at 1e16 rad it leaves the rotation undetermined.
MAX_ANGLE = 1e9

F = TypeVar("F", bound=Callable[..., Any])


def shape_text(core: tuple[int, ...]) -> str:
    """Return the text of a core shape with leading axes, e.g. ``(..., 4, 4)``."""
    if not core:
        return "(...)"
    return "(..., " + ", ".join(str(c) for c in core) + ")"


def as_float_array(value: Any, name: str) -> NDArray[np.floating[Any]]:
    """Convert `value` to a float64 (or float32, if it is one) array.

    Integers and booleans are promoted to float64; complex, object and string input
    (Python integers beyond int64 make an object array) and a ragged nested sequence
    are rejected with a :class:`DualQuatError` naming the argument.
    """
    try:
        arr = np.asarray(value)
    except (ValueError, TypeError):  # numpy's words for a ragged nested sequence
        raise DualQuatError(
            f"Expected `{name}` to be an array of real numbers, got a ragged nested sequence "
            "(rows of different lengths)."
        ) from None
    if arr.dtype == np.float64 or arr.dtype == np.float32:
        return arr
    if arr.dtype.kind in "biuf":
        return arr.astype(np.float64)
    raise DualQuatError(f"Expected `{name}` to be an array of real numbers, got dtype {arr.dtype}.")


def check_core_shape(arr: NDArray[Any], name: str, core: tuple[int, ...]) -> None:
    """Raise :class:`ShapeError` unless ``arr.shape`` ends with `core`."""
    n = len(core)
    if arr.ndim < n or tuple(arr.shape[arr.ndim - n :]) != core:
        raise ShapeError(f"Expected `{name}` to have shape {shape_text(core)}, got {arr.shape}.")


def format_index(index: tuple[int, ...]) -> str:
    """Format a leading-axes index as numpy prints a tuple, ``()`` for a single element."""
    return "(" + ", ".join(str(int(i)) for i in index) + ("," if len(index) == 1 else "") + ")"


def at_index(index: tuple[int, ...]) -> str:
    """`` at index (i, j)`` for an element of a batch, nothing for a single element."""
    return f" at index {format_index(index)}" if index else ""


def first_bad_index(bad: NDArray[np.bool_]) -> tuple[int, ...]:
    """Return the index of the first True element of a boolean array (C order)."""
    flat = int(np.flatnonzero(bad.ravel())[0])
    return tuple(int(i) for i in np.unravel_index(flat, bad.shape))


def check_finite(arr: NDArray[Any], name: str, ncore: int) -> None:
    """Raise :class:`NonFiniteError` naming the first element (over the leading axes) with NaN or inf.

    `ncore` is the number of trailing core axes of one element, e.g. 1 for a
    ``(..., 4)`` quaternion array, 2 for ``(..., 4, 4)`` matrices.
    """
    index = _first_non_finite(arr, ncore)
    if index is not None:
        raise NonFiniteError(f"`{name}` contains NaN or inf{at_index(index)}.")


def _first_non_finite(arr: NDArray[Any], ncore: int) -> tuple[int, ...] | None:
    """The index (over the leading axes) of the first element holding NaN or inf, or None."""
    finite = np.isfinite(arr)
    if finite.all():
        return None
    if ncore:
        finite = finite.all(axis=tuple(range(-ncore, 0)))
    return first_bad_index(~np.asarray(finite))


def check_finite_number(value: Any, name: str) -> float:
    """`value` as a float if it is a finite real number (not a bool), else :class:`DualQuatError` naming `name`."""
    try:
        number = float(value)
    except (TypeError, ValueError, OverflowError):
        number = float("nan")
    if isinstance(value, bool) or not np.isfinite(number):
        raise DualQuatError(f"Expected `{name}` to be a finite number, got {value!r}.")
    return number


def check_nonzero(norms: NDArray[Any], name: str, what: str = "norm") -> None:
    """Raise :class:`ZeroNormError` if any of `norms` is zero (call after :func:`check_finite`)."""
    zero = np.asarray(norms) == 0
    if zero.any():
        index = first_bad_index(zero)
        raise ZeroNormError(f"`{name}` has zero {what}{at_index(index)}.")


def check_positive(value: Any, name: str) -> float:
    """`value` as a float if it is a positive finite number (not a bool), else :class:`DualQuatError`.

    The wording: ``Expected `name` to be a positive finite number, got -1.0.``
    """
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = float("nan")
    if isinstance(value, bool | np.bool_) or not (np.isfinite(number) and number > 0):
        raise DualQuatError(f"Expected `{name}` to be a positive finite number, got {value!r}.")
    return number


def safe_norm(v: NDArray[Any]) -> NDArray[Any]:
    """Euclidean norms over the last axis of finite vectors, without overflow or underflow (inf beyond float64)."""
    s = np.max(np.abs(v), axis=-1)
    s = np.where(s > 0, s, 1.0)
    unit = v / s[..., None]
    with np.errstate(over="ignore"):
        return s * np.sqrt(np.einsum("...i,...i->...", unit, unit))


def check_angle(angle: NDArray[Any], name: str, what: str = "an angle") -> None:
    """Raise :class:`OutOfRangeError` naming the first angle (radians, >= 0) above :data:`MAX_ANGLE`.

    ``"`rotvec` holds a rotation angle of 1.41e+300 rad at index (2,), beyond 1e+09 rad: ..."``
    """
    big = np.asarray(angle) > MAX_ANGLE
    if big.any():
        index = first_bad_index(big)
        value = float(np.asarray(angle)[index])
        raise OutOfRangeError(
            f"`{name}` holds {what} of {value:.3g} rad{at_index(index)}, beyond {MAX_ANGLE:g} rad, where "
            "float64 rounding of the angle alone moves the rotation by more than 1e-7 rad."
        )


def check_representable(out: NDArray[Any], arr: NDArray[Any], name: str, ncore: int, what: str) -> None:
    """Raise :class:`OutOfRangeError` if `out`, computed from the finite `arr`, overflowed to inf or NaN.

    ``"The inverse of `q` at index (3,) overflows float64 (largest |component| of `q` there: 1e-320)."``
    """
    index = _first_non_finite(out, ncore)
    if index is None:
        return
    size = float(np.max(np.abs(arr[index])))
    raise OutOfRangeError(
        f"{what} of `{name}`{at_index(index)} overflows {arr.dtype} "
        f"(largest |component| of `{name}` there: {size:.3g})."
    )


def check_defect(
    arr: NDArray[Any],
    kernel: Callable[[NDArray[Any]], NDArray[Any]],
    name: str,
    ncore: int,
    tol: float,
    what: str,
    error: type[DualQuatError] = NotUnitError,
) -> None:
    """Raise if any element's constraint error ``kernel(arr)`` exceeds `tol`.

    NaN or inf in `arr` is reported first, as :func:`check_finite` words it;
    otherwise `error` is raised for the first element whose defect is too large::

        `q` is not a unit quaternion at index (3,): constraint error 0.21 exceeds the tolerance 1e-06.
    """
    with np.errstate(invalid="ignore", over="ignore"):  # NaN / inf input is reported below
        defect = np.asarray(kernel(arr))
    bad = ~(defect <= tol)
    if not bad.any():
        return
    check_finite(arr, name, ncore)
    index = first_bad_index(bad)
    err = float(defect[index])
    where = at_index(index)
    if not np.isfinite(err):  # finite components so large that the constraint overflows
        size = float(np.max(np.abs(arr[index])))
        raise error(f"`{name}` is not {what}{where}: a component of {size:.3g} (the constraint overflows float64).")
    raise error(f"`{name}` is not {what}{where}: constraint error {err:.3g} exceeds the tolerance {tol:g}.")


def call_kernel(
    kernel: Callable[..., Any],
    args: tuple[Any, ...],
    names: tuple[str, ...],
    cores: tuple[tuple[int, ...], ...],
) -> Any:
    """Call a compiled kernel on `args`; on failure, say which argument is wrong and how.

    The fast path hands the arguments straight to the generalized ufunc (numpy
    converts, broadcasts and checks core sizes).  Only when that fails are the
    arguments converted and checked one by one, so the error names the argument
    and the expected shape; arguments that pass (wrapper objects, nested lists,
    integer arrays) are then retried as plain float arrays.
    """
    try:
        out = kernel(*args)
    except (ValueError, TypeError):
        pass
    else:
        # A float32 result is right only if some input was float32; small integer,
        # boolean and float16 arrays cast "safely" to the float32 loop too, and are
        # promised float64.  (One dtype comparison on the fast path.)
        if out.dtype != np.float32 or not _promotes_to_float64(args):
            return out
    arrays = [as_float_array(a, n) for a, n in zip(args, names, strict=True)]
    for arr, n, c in zip(arrays, names, cores, strict=True):
        check_core_shape(arr, n, c)
    check_broadcast(arrays, names, cores)
    return kernel(*arrays)


def _promotes_to_float64(args: tuple[Any, ...]) -> bool:
    """Whether any argument is an array that is neither float32 nor float64 (nor a float32 scalar)."""
    return any(np.asarray(a).dtype.char not in "fd" for a in args)


def broadcast_batches(named: dict[str, tuple[int, ...]]) -> tuple[int, ...]:
    """The broadcast of the named batch shapes; :class:`ShapeError` naming the arguments if they do not broadcast::

    Expected `a` and `b` to have broadcastable batch shapes, got (2,) and (3,).
    """
    try:
        return tuple(np.broadcast_shapes(*named.values()))
    except ValueError:
        names = " and ".join(f"`{n}`" for n in named)
        shapes = " and ".join(str(s) for s in named.values())
        raise ShapeError(f"Expected {names} to have broadcastable batch shapes, got {shapes}.") from None


def check_broadcast(arrays: list[NDArray[Any]], names: tuple[str, ...], cores: tuple[tuple[int, ...], ...]) -> None:
    """Raise :class:`ShapeError` unless the batch shapes (shapes less the core axes) broadcast together."""
    batches = {n: arr.shape[: arr.ndim - len(c)] for arr, n, c in zip(arrays, names, cores, strict=True)}
    broadcast_batches(batches)
