"""A tiny timing helper shared by the benchmarks in this folder.

``measure(fn)`` calls ``fn()`` a few times to warm up, picks a number of calls per
sample so that one sample lasts at least ``min_sample_time`` seconds (fast calls are
looped; slow calls run once per sample), then takes ``repeats`` samples and returns
their median time per call.  The garbage collector is paused while sampling, as
:mod:`timeit` does.  ``measure_many({name: fn, ...})`` does the same for several
functions with their samples interleaved (one sample of each per round), so that
load from elsewhere on a shared machine hits all of them alike.  The median is the
number to report on a shared, noisy machine; the samples are kept so that a
benchmark can show the spread too.

Used from a benchmark script in this folder as ``from _timing import measure``
(``python benchmarks/NAME.py`` puts this folder on ``sys.path``).
"""

from __future__ import annotations

import gc
import math
import statistics
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["Timing", "format_seconds", "measure", "measure_many"]


@dataclass(frozen=True)
class Timing:
    """Seconds per call: the median over the samples, every sample, and the calls per sample."""

    median: float
    samples: tuple[float, ...]
    number: int

    @property
    def spread(self) -> float:
        """``(max - min) / median`` of the samples: 0.05 means the samples lie within 5 %."""
        return (max(self.samples) - min(self.samples)) / self.median if self.median > 0 else 0.0


def _run(fn: Callable[[], Any], number: int) -> float:
    """Wall time of `number` back-to-back calls of `fn`, in seconds."""
    start = time.perf_counter()
    for _ in range(number):
        fn()
    return time.perf_counter() - start


def _calibrate(fn: Callable[[], Any], warmup: int, min_sample_time: float, max_number: int) -> int:
    """Warm up, then return the number of calls that makes one sample last `min_sample_time`."""
    last = 0.0  # no warm-up: calibrate
    for _ in range(warmup):
        last = _run(fn, 1)
    if last >= min_sample_time:
        return 1
    # Grow the loop tenfold until it lasts a tenth of a sample, then scale.
    number = 1
    while True:
        elapsed = _run(fn, number)
        if elapsed >= min_sample_time / 10 or number >= max_number:
            break
        number *= 10
    per_call = elapsed / number
    if per_call <= 0:
        return number
    return max(1, min(max_number, math.ceil(min_sample_time / per_call)))


def measure_many(
    fns: Mapping[str, Callable[[], Any]],
    *,
    repeats: int = 7,
    warmup: int = 1,
    min_sample_time: float = 0.2,
    max_number: int = 10_000_000,
) -> dict[str, Timing]:
    """:func:`measure` for several functions, with their samples interleaved.

    Each function is warmed up and calibrated first; then every round takes one
    sample of each function in turn, `repeats` rounds in all.  A burst of load
    from elsewhere on a shared machine then lands on all the functions alike
    instead of on whichever happened to be running, so their ratios stay fair.
    """
    if repeats < 1:
        raise ValueError(f"Expected `repeats` >= 1, got {repeats}.")
    gc_was_enabled = gc.isenabled()
    gc.disable()
    try:
        numbers = {key: _calibrate(fn, warmup, min_sample_time, max_number) for key, fn in fns.items()}
        samples: dict[str, list[float]] = {key: [] for key in fns}
        for _ in range(repeats):
            for key, fn in fns.items():
                samples[key].append(_run(fn, numbers[key]) / numbers[key])
    finally:
        if gc_was_enabled:
            gc.enable()
    return {
        key: Timing(median=statistics.median(s), samples=tuple(s), number=numbers[key]) for key, s in samples.items()
    }


def measure(
    fn: Callable[[], Any],
    *,
    repeats: int = 7,
    warmup: int = 1,
    min_sample_time: float = 0.2,
    max_number: int = 10_000_000,
) -> Timing:
    """Median wall time of one call of `fn`, in seconds, over `repeats` samples.

    Parameters
    ----------
    fn : callable
        Called with no arguments; its result is discarded.
    repeats : int
        Number of samples (use at least 7 on a shared machine).
    warmup : int
        Untimed calls before calibration (caches, lazy imports, first-touch pages);
        if the last one already lasts ``min_sample_time``, calibration is skipped.
    min_sample_time : float
        Each sample loops ``number`` calls so that it lasts at least this long;
        a call slower than this runs once per sample.
    max_number : int
        Upper bound on calls per sample.
    """
    timings = measure_many(
        {"fn": fn}, repeats=repeats, warmup=warmup, min_sample_time=min_sample_time, max_number=max_number
    )
    return timings["fn"]


_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}


def format_seconds(seconds: float, unit: str | None = None) -> str:
    """``seconds`` in `unit` ("s", "ms", "us", "ns"; chosen to fit if None) with about 3 significant digits."""
    if unit is None:
        unit = next((u for u, scale in _UNITS.items() if seconds >= scale), "ns")
    value = seconds / _UNITS[unit]
    if value >= 100:
        text = f"{value:.0f}"
    elif value >= 10:
        text = f"{value:.1f}"
    elif value >= 1:
        text = f"{value:.2f}"
    else:
        text = f"{value:.3f}"
    return f"{text} {unit}"
