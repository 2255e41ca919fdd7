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

from .errors import DualQuatError, NonFiniteError, NotUnitError, ShapeError, ZeroNormError

__all__ = [
    "UNIT_TOL",
    "as_float_array",
    "at_index",
    "broadcast_batches",
    "call_kernel",
    "check_broadcast",
    "check_core_shape",
    "check_defect",
    "check_finite",
    "check_nonzero",
    "first_bad_index",
    "format_index",
    "shape_text",
]

#: Default tolerance for accepting a quaternion or dual quaternion as unit and a
#: matrix as a rotation: ``| |q|^2 - 1 | <= UNIT_TOL``, ``|q . q'| <= UNIT_TOL * max(1, |q'|)``,
#: ``max|R^T R - I| <= UNIT_TOL`` and ``|det R - 1| <= UNIT_TOL``.  It admits values
#: written to files with six or more decimals and rejects anything that is not
#: meant to be unit.
UNIT_TOL = 1e-6

F = TypeVar("F", bound=Callable[..., Any])


def shape_text(core: tuple[int, ...]) -> str:
    """Return the text of a core shape with leading axes, e.g. ``(..., 4, 4)``."""
    if not core:
        return "(...)"
    return "(..., " + ", ".join(str(c) for c in core) + ")"


def as_float_array(value: Any, name: str) -> NDArray[np.floating[Any]]:
    """Convert `value` to a float64 (or float32, if it is one) array.

    Integers and booleans are promoted to float64; complex, object and string
    input is rejected with a :class:`ValueError` naming the argument.
    """
    arr = np.asarray(value)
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
    finite = np.isfinite(arr)
    if finite.all():
        return
    if ncore:
        finite = finite.all(axis=tuple(range(-ncore, 0)))
    index = first_bad_index(~np.asarray(finite))
    raise NonFiniteError(f"`{name}` contains NaN or inf{at_index(index)}.")


def check_nonzero(norms: NDArray[Any], name: str, what: str = "norm") -> None:
    """Raise :class:`ZeroNormError` if any of `norms` is zero (call after :func:`check_finite`)."""
    zero = np.asarray(norms) == 0
    if zero.any():
        index = first_bad_index(zero)
        raise ZeroNormError(f"`{name}` has zero {what}{at_index(index)}.")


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
