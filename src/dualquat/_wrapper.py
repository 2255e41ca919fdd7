"""The one immutable array wrapper behind Quaternion, DualNumber and DualQuaternion.

A wrapper holds one read-only float array whose trailing axes are the element's
core shape (``(4,)``, ``(8,)`` or ``(2,)``); the leading axes are the batch shape.
A single element is just ``shape == ()``.  Indexing, iteration, ``len``,
``np.asarray`` and the elementwise vector-space operations (``+``, ``-``, scaling)
live here once; each subclass adds its own product and functions.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any, ClassVar, Self

import numpy as np
from numpy.typing import NDArray

from ._validation import as_float_array, check_broadcast, check_core_shape

__all__ = ["ArrayWrapper"]


class ArrayWrapper:
    """Base class: an immutable batch of fixed-size algebraic elements.

    Subclasses set ``_core`` (the element's trailing shape) and ``_argname``
    (the name used in error messages) and implement ``_format_element``.
    """

    __slots__ = ("_data",)
    _core: ClassVar[tuple[int, ...]] = ()
    _argname: ClassVar[str] = "value"
    # Make numpy defer to our reflected operators (``2.0 * q``, ``array * q``).
    __array_ufunc__ = None

    _data: NDArray[np.floating[Any]]

    def __init__(self, data: Any) -> None:
        arr = as_float_array(data, self._argname)
        check_core_shape(arr, self._argname, self._core)
        # A private copy: nobody else holds a reference that could mutate the value.
        self._set(np.array(arr, copy=True))

    def _set(self, arr: NDArray[np.floating[Any]]) -> None:
        base = arr.base
        if isinstance(base, np.ndarray) and base.flags.writeable:
            # A view of somebody's writeable array: own a copy instead.
            arr = np.array(arr, copy=True)
        arr.flags.writeable = False
        object.__setattr__(self, "_data", arr)

    @classmethod
    def _wrap(cls, arr: NDArray[np.floating[Any]]) -> Self:
        """Wrap a freshly computed array (or a view of another wrapper's data) without copying (internal)."""
        obj = cls.__new__(cls)
        obj._set(arr)
        return obj

    # -- immutability -------------------------------------------------------
    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"{type(self).__name__} objects are immutable")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"{type(self).__name__} objects are immutable")

    def __reduce__(self) -> tuple[Any, ...]:
        return (type(self)._wrap, (np.array(self._data),))

    # -- array protocol -----------------------------------------------------
    def __array__(self, dtype: Any = None, copy: bool | None = None) -> NDArray[Any]:
        if copy:
            return np.array(self._data, dtype=dtype, copy=True)
        # A view of the read-only data: numpy refuses to make it writeable again.
        return np.asarray(self._data.view(), dtype=dtype)

    @property
    def shape(self) -> tuple[int, ...]:
        """Batch shape: the leading axes, ``()`` for a single element."""
        return self._data.shape[: self._data.ndim - len(self._core)]

    @property
    def ndim(self) -> int:
        """Number of batch axes."""
        return len(self.shape)

    @property
    def dtype(self) -> np.dtype[Any]:
        """Floating-point type of the components."""
        return self._data.dtype

    def __len__(self) -> int:
        if not self.shape:
            raise TypeError(f"len() of a single {type(self).__name__}")
        return self.shape[0]

    def __getitem__(self, key: Any) -> Self:
        if not self.shape:
            raise IndexError(f"a single {type(self).__name__} cannot be indexed")
        idx = key if isinstance(key, tuple) else (key,)
        core = (slice(None),) * len(self._core)
        if not any(k is Ellipsis for k in idx):
            # Pin the core axes with an explicit ellipsis so that an index with
            # too many entries fails instead of reaching into the components.
            idx = (*idx, Ellipsis)
        return self._wrap(self._data[idx + core])

    def __iter__(self) -> Iterator[Self]:
        for i in range(len(self)):
            yield self[i]

    # -- vector-space operations -------------------------------------------
    def _scalars(self, other: Any) -> Any:
        """Real scalars broadcast over the batch axes, or None if `other` is not real.

        A Python number is returned as it is, so that numpy's weak promotion keeps
        float32 data in float32; an array gets trailing axes for the core.
        """
        if isinstance(other, ArrayWrapper):
            return None
        if isinstance(other, int | float) and not isinstance(other, bool):
            return other
        try:
            arr = np.asarray(other)
        except Exception:  # pragma: no cover - exotic objects
            return None
        if arr.dtype.kind not in "biuf":
            return None
        if arr.ndim:
            check_broadcast([self._data, arr], (self._argname, "scalar"), (self._core, ()))
        return arr.reshape(arr.shape + (1,) * len(self._core))

    def _elementwise(self, other: Any, op: Any) -> Any:
        if type(other) is not type(self):
            return NotImplemented
        check_broadcast([self._data, other._data], (self._argname, "other"), (self._core, self._core))
        return self._wrap(op(self._data, other._data))

    def __add__(self, other: Any) -> Self:
        return self._elementwise(other, np.add)

    def __sub__(self, other: Any) -> Self:
        return self._elementwise(other, np.subtract)

    def __neg__(self) -> Self:
        return self._wrap(-self._data)

    def __pos__(self) -> Self:
        return self

    def _scale(self, other: Any) -> Self:
        s = self._scalars(other)
        return NotImplemented if s is None else self._wrap(self._data * s)

    def __truediv__(self, other: Any) -> Self:
        s = self._scalars(other)
        return NotImplemented if s is None else self._wrap(self._data / s)

    def __rmul__(self, other: Any) -> Self:
        return self._scale(other)

    # -- display ------------------------------------------------------------
    def _format_element(self, element: NDArray[np.floating[Any]]) -> str:  # pragma: no cover
        raise NotImplementedError

    def __str__(self) -> str:
        flat = self._data.reshape((-1, *self._core))
        return "\n".join(self._format_element(e) for e in flat)

    def __repr__(self) -> str:
        body = np.array2string(self._data, separator=", ", prefix=type(self).__name__ + "(")
        return f"{type(self).__name__}({body})"
