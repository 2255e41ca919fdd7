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
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import ParamSpec, TypeVar

from threadpoolctl import threadpool_limits

__all__ = ["single_threaded_blas", "with_single_threaded_blas"]

P = ParamSpec("P")
R = TypeVar("R")


@contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Context manager: BLAS calls inside run on one thread; nested use is harmless.

    The loaded libraries are looked up on every entry (about 0.15 ms), so a BLAS
    loaded after the first call (scipy's, say, imported later) is limited too.
    """
    with threadpool_limits(limits=1, user_api="blas"):
        yield


def with_single_threaded_blas(func: Callable[P, R]) -> Callable[P, R]:
    """Decorator form of :func:`single_threaded_blas`."""

    @functools.wraps(func)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        with single_threaded_blas():
            return func(*args, **kwargs)

    return wrapper
