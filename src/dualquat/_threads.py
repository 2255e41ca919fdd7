"""Run the many tiny matrix operations of a solve with single-threaded BLAS.

The hand-eye solvers call LAPACK on 3 x 3 to 12 x 12 matrices and on tall, narrow
ones (6M x 8) thousands of times.  A multi-threaded BLAS (OpenBLAS by default uses
every core) gains nothing on such sizes and loses a lot when the other cores are
busy: on a shared two-core machine a 1950-motion Daniilidis SVD took 14 ms with two
threads against 0.8 ms with one.  :func:`single_threaded_blas` limits the BLAS
libraries loaded in the process to one thread for the duration of a ``with`` block
(threadpoolctl) and restores the previous setting afterwards.
"""

from __future__ import annotations

import functools
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import ParamSpec, TypeVar

from threadpoolctl import ThreadpoolController

__all__ = ["single_threaded_blas", "with_single_threaded_blas"]

P = ParamSpec("P")
R = TypeVar("R")

# Finding the loaded BLAS libraries walks every shared object of the process (about 3 ms
# with numpy, scipy and their extensions loaded), so the controller is kept and found
# again only after an import (a new module may have loaded another BLAS).
_controller: ThreadpoolController | None = None
_modules_seen = -1
_state = threading.local()


def _blas_controller() -> ThreadpoolController:
    global _controller, _modules_seen
    if _controller is None or len(sys.modules) != _modules_seen:
        _controller = ThreadpoolController()
        _modules_seen = len(sys.modules)
    return _controller


@contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Context manager: BLAS calls inside run on one thread; nested use is harmless.

    The loaded libraries are found again after any import since the last call (so a
    BLAS loaded later, scipy's say, is limited too); inner nested blocks do nothing.
    """
    depth = getattr(_state, "depth", 0)
    if depth:
        _state.depth = depth + 1
        try:
            yield
        finally:
            _state.depth = depth
        return
    _state.depth = 1
    try:
        with _blas_controller().limit(limits=1, user_api="blas"):
            yield
    finally:
        _state.depth = 0


def with_single_threaded_blas(func: Callable[P, R]) -> Callable[P, R]:
    """Decorator form of :func:`single_threaded_blas`."""

    @functools.wraps(func)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        with single_threaded_blas():
            return func(*args, **kwargs)

    return wrapper
