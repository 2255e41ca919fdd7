"""Putting a timestamped series in time order: sort, drop repeated timestamps, say what was done."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import DualQuatError
from .series import PoseSeries

__all__ = ["TimeOrderReport", "sort_and_deduplicate"]


@dataclass(frozen=True)
class TimeOrderReport:
    """What :func:`sort_and_deduplicate` did to a series.

    Attributes
    ----------
    n_input : int
        Poses in the series given.
    n_output : int
        Poses kept: ``n_input - n_duplicates``.
    n_out_of_order : int
        Places in file order where a timestamp is smaller than the one before it.
    first_out_of_order : int or None
        Index (in file order, 0-based) of the first such pose, or None.
    n_duplicates : int
        Poses dropped because an earlier line (in file order) has the same timestamp.
    n_conflicting : int
        Of those, how many hold a pose different from the one kept (a real conflict,
        not a repeated message).
    duplicate_times : tuple of float
        The timestamps that occur more than once, in increasing order.
    """

    n_input: int
    n_output: int
    n_out_of_order: int
    first_out_of_order: int | None
    n_duplicates: int
    n_conflicting: int
    duplicate_times: tuple[float, ...]

    @property
    def changed(self) -> bool:
        """Whether the series was reordered or lost a pose."""
        return self.n_out_of_order > 0 or self.n_duplicates > 0

    def __str__(self) -> str:
        if not self.changed:
            return f"{self.n_input} poses, in time order, no repeated timestamps"
        return (
            f"{self.n_input} poses: {self.n_out_of_order} out of time order, {self.n_duplicates} with a repeated "
            f"timestamp dropped ({self.n_conflicting} of them with a different pose); {self.n_output} kept"
        )


def sort_and_deduplicate(series: PoseSeries) -> tuple[PoseSeries, TimeOrderReport]:
    """Sort a series by time and keep the first pose (in file order) of each timestamp.

    Parameters
    ----------
    series : PoseSeries
        A series with times (from TUM, ETH, or a CSV file with a time column).

    Returns
    -------
    series : PoseSeries
        Strictly increasing times; the same source, format and unit.  The series
        given is returned as it is when nothing needed doing.
    report : TimeOrderReport
        Counts of the out-of-order and repeated timestamps, and of the repeated
        timestamps whose poses disagree.

    Raises
    ------
    DualQuatError
        If the series has no times.
    """
    if series.times is None:
        where = f" read from {series.source}" if series.source else ""
        raise DualQuatError(f"The series{where} has no times to sort by.")
    t = series.times
    n = len(t)
    back = np.flatnonzero(np.diff(t) < 0)
    order = np.argsort(t, kind="stable")  # equal times keep their file order
    ts = t[order]
    dup = np.zeros(n, dtype=bool)
    dup[1:] = ts[1:] == ts[:-1]
    # The pose each duplicate is compared with: the first of its run of equal times.
    first = np.maximum.accumulate(np.where(dup, 0, np.arange(n)))
    ps = series.poses[order]
    differs = np.any(ps != ps[first], axis=(1, 2)) & dup
    report = TimeOrderReport(
        n_input=n,
        n_output=int(n - dup.sum()),
        n_out_of_order=len(back),
        first_out_of_order=int(back[0] + 1) if len(back) else None,
        n_duplicates=int(dup.sum()),
        n_conflicting=int(differs.sum()),
        duplicate_times=tuple(float(x) for x in np.unique(ts[dup])),
    )
    if not report.changed:
        return series, report
    return series.select(order[~dup]), report
