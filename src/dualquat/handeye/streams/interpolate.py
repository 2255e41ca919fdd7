"""Timestamped pose streams: put in time order, find the gaps, interpolate at given times.

A *stream* is a :class:`~dualquat.io.PoseSeries` with times (what
:func:`~dualquat.io.read_tum`, :func:`~dualquat.io.read_eth` and
:func:`~dualquat.io.read_csv` with a time column return).  Before anything else a
stream is sorted by time and its repeated timestamps are dropped
(:func:`dualquat.io.sort_and_deduplicate`: the first pose of each timestamp, in file
order, is kept).

Gaps
----
A *gap* is an interval between two consecutive samples longer than
``gap_factor`` times the stream's median sampling interval (default
:data:`GAP_FACTOR` = 5: a 500 Hz robot stream has a gap where more than 10 ms pass
without a pose, a 20 Hz camera stream where more than 250 ms pass).  Nothing is
interpolated inside a gap: a time strictly inside one is treated like a time
outside the stream (its two end samples themselves are fine).

Interpolation
-------------
Between the samples ``T_k`` at ``t_k`` and ``T_k+1`` at ``t_k+1``, with
``u = (t - t_k) / (t_k+1 - t_k)`` in [0, 1]:

- ``method="slerp"``: the rotation by spherical linear interpolation of the unit
  quaternions along the shorter arc, ``q_k (q_k* q_k+1)^u``, and the translation
  linearly, ``(1 - u) p_k + u p_k+1``;
- ``method="sclerp"``: screw linear interpolation of the dual quaternions
  (:func:`dualquat.interpolate.sclerp`), a constant-velocity screw motion.

Both agree at the samples and differ by second-order terms in between; SLERP with
linear translation is what the trajectory formats' authors (TUM, ETH) assume.
Nothing is ever extrapolated past the stream's first or last sample.
"""

from __future__ import annotations

from typing import Literal, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ... import _core
from ... import quaternion as quat
from ...errors import DualQuatError, NonFiniteError, ShapeError
from ...interpolate import sclerp
from ...io import PoseSeries, sort_and_deduplicate

__all__ = [
    "GAP_FACTOR",
    "INTERPOLATIONS",
    "Interpolation",
    "PreparedStream",
    "detect_gaps",
    "interpolate_series",
    "prepare_stream",
]

Array = NDArray[np.float64]
Interpolation = Literal["slerp", "sclerp"]

#: The interpolation methods :func:`interpolate_series` accepts.
INTERPOLATIONS: tuple[str, ...] = ("slerp", "sclerp")

#: An interval between consecutive samples longer than this many median sampling
#: intervals is a gap: nothing is interpolated inside it.
GAP_FACTOR = 5.0


def _check_interpolation(method: str) -> None:
    if method not in INTERPOLATIONS:
        raise DualQuatError(f"Expected `method` to be 'slerp' or 'sclerp', got {method!r}.")


def _check_gap_factor(gap_factor: float) -> float:
    value = float(gap_factor)
    if not np.isfinite(value) or value <= 1.0:
        raise DualQuatError(f"Expected `gap_factor` to be a finite number above 1, got {gap_factor!r}.")
    return value


def _stream_name(series: PoseSeries, name: str) -> str:
    return f"`{name}` ({series.source})" if series.source else f"`{name}`"


class PreparedStream:
    """A stream in time order with its gaps found and its poses ready to interpolate.

    Built by :func:`prepare_stream`; the attributes are read-only arrays.

    Attributes
    ----------
    series : PoseSeries
        The sorted, de-duplicated series.
    times : ndarray, shape (N,)
        Strictly increasing times, seconds.
    gaps : ndarray of bool, shape (N - 1,)
        True for the intervals ``(times[k], times[k + 1])`` that are gaps.
    median_interval : float
        The median sampling interval, seconds.
    gap_factor : float
        The factor the gaps were found with.
    name : str
        How errors name the stream.
    """

    def __init__(self, series: PoseSeries, gap_factor: float = GAP_FACTOR, name: str = "series") -> None:
        if series.times is None:
            raise DualQuatError(f"The stream {_stream_name(series, name)} has no times to interpolate by.")
        if len(series) < 2:
            raise DualQuatError(
                f"The stream {_stream_name(series, name)} needs at least 2 poses with distinct times, "
                f"got {len(series)}."
            )
        ordered, report = sort_and_deduplicate(series)
        assert ordered.times is not None
        if len(ordered) < 2:
            raise DualQuatError(
                f"The stream {_stream_name(series, name)} needs at least 2 poses with distinct times, "
                f"got {len(ordered)} ({report})."
            )
        self.series = ordered
        self.order_report = report
        self.name = name
        self.gap_factor = _check_gap_factor(gap_factor)
        self.times: Array = ordered.times
        dt = np.diff(self.times)
        self.median_interval = float(np.median(dt))
        gaps = dt > self.gap_factor * self.median_interval
        gaps.flags.writeable = False
        self.gaps: NDArray[np.bool_] = gaps
        self._gap_count = np.concatenate([[0], np.cumsum(gaps)])
        q = _core.mattoq(np.ascontiguousarray(ordered.rotations))
        q.flags.writeable = False
        self.quaternions: Array = q
        self._dq: Array | None = None

    @property
    def start(self) -> float:
        """The first sample's time."""
        return float(self.times[0])

    @property
    def end(self) -> float:
        """The last sample's time."""
        return float(self.times[-1])

    @property
    def n_gaps(self) -> int:
        """How many intervals are gaps."""
        return int(self._gap_count[-1])

    @property
    def dual_quaternions(self) -> Array:
        """The ``(N, 8)`` unit dual quaternions of the poses (made when first asked for)."""
        if self._dq is None:
            self._dq = _core.mattodq(np.ascontiguousarray(self.series.poses))
        return self._dq

    def covers(self, lo: ArrayLike, hi: ArrayLike | None = None) -> NDArray[np.bool_]:
        """Whether every time in ``[lo, hi]`` (``hi = lo`` by default) can be interpolated.

        True when the window lies within ``[start, end]`` and no gap's open interval
        meets it.  Broadcasts over `lo` and `hi`.
        """
        a = np.asarray(lo, dtype=np.float64)
        b = a if hi is None else np.asarray(hi, dtype=np.float64)
        t = self.times
        # First interval with its right end > a, last interval with its left end < b.
        i0 = np.searchsorted(t, a, side="right") - 1
        i1 = np.searchsorted(t, b, side="left") - 1
        i0c = np.clip(i0, 0, len(t) - 1)
        i1c = np.clip(i1, -1, len(t) - 2)
        n_gaps = np.where(i1c >= i0c, self._gap_count[i1c + 1] - self._gap_count[i0c], 0)
        return np.asarray((a >= t[0]) & (b <= t[-1]) & (n_gaps == 0))

    def describe_outside(self, n_bad: int, n_total: int) -> str:
        """The error text for `n_bad` of `n_total` times that cannot be interpolated."""
        gaps = ""
        if self.n_gaps:
            gaps = (
                f" or inside one of its {self.n_gaps} gaps (intervals longer than {self.gap_factor:g} x the "
                f"median sampling interval {self.median_interval:.6g} s)"
            )
        return (
            f"{n_bad} of {n_total} times lie outside the span [{self.start:.6f}, {self.end:.6f}] s of the stream "
            f"{_stream_name(self.series, self.name)}{gaps}; it is never extrapolated "
            "(pass outside='drop' to skip them)."
        )

    def locate(self, times: Array) -> tuple[NDArray[np.intp], Array]:
        """Interval index k and fraction u of every time (``t_k + u (t_k+1 - t_k)``), clipped to the stream."""
        t = self.times
        k = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 2)
        u = (times - t[k]) / (t[k + 1] - t[k])
        return k, np.clip(u, 0.0, 1.0)

    def quaternions_at(self, times: Array) -> Array:
        """SLERP of the unit quaternions ``(M, 4)`` at `times` (assumed covered)."""
        k, u = self.locate(times)
        q0 = self.quaternions[k]
        q1 = self.quaternions[k + 1]
        rel = _core.qmul(_core.qconj(q0), q1)
        rotvec = quat.as_rotvec(rel)  # shorter arc: angle in [0, pi]
        return _core.qmul(q0, quat.from_rotvec(rotvec * u[:, None]))

    def poses_at(self, times: Array, method: str = "slerp") -> Array:
        """Interpolated ``(M, 4, 4)`` poses at `times` (assumed covered)."""
        k, u = self.locate(times)
        if method == "sclerp":
            dq = self.dual_quaternions
            return _core.dqtomat(sclerp(dq[k], dq[k + 1], u))
        p = self.series.translations
        out = np.zeros((len(times), 4, 4))
        out[:, :3, :3] = _core.qtomat(self.quaternions_at(times))
        out[:, :3, 3] = (1.0 - u)[:, None] * p[k] + u[:, None] * p[k + 1]
        out[:, 3, 3] = 1.0
        return out


def prepare_stream(series: PoseSeries, gap_factor: float = GAP_FACTOR, name: str = "series") -> PreparedStream:
    """Sort and de-duplicate a stream, find its gaps and get it ready to interpolate.

    Parameters
    ----------
    series : PoseSeries
        Poses with times, in any order, possibly with repeated timestamps.
    gap_factor : float
        Intervals longer than ``gap_factor`` times the median sampling interval are gaps.
    name : str
        How error messages name the stream.

    Returns
    -------
    PreparedStream

    Raises
    ------
    DualQuatError
        If the series has no times, or fewer than two distinct ones.
    """
    return series_or_prepared(series, gap_factor, name)


def series_or_prepared(
    series: PoseSeries | PreparedStream, gap_factor: float = GAP_FACTOR, name: str = "series"
) -> PreparedStream:
    """`series` itself if it is already prepared with the same gap factor, else :class:`PreparedStream`."""
    if isinstance(series, PreparedStream):
        if series.gap_factor == _check_gap_factor(gap_factor):
            return series
        series = series.series
    if not isinstance(series, PoseSeries):
        raise DualQuatError(f"Expected `{name}` to be a PoseSeries with times, got {type(series).__name__}.")
    return PreparedStream(series, gap_factor, name)


def detect_gaps(series: PoseSeries, gap_factor: float = GAP_FACTOR) -> Array:
    """The gaps of a stream: ``(K, 2)`` start and end times of the intervals that are gaps.

    Parameters
    ----------
    series : PoseSeries
        Poses with times (sorted and de-duplicated first).
    gap_factor : float
        An interval longer than ``gap_factor`` times the median sampling interval
        is a gap (default :data:`GAP_FACTOR`).

    Returns
    -------
    ndarray, shape (K, 2)
        ``[t_k, t_k+1]`` of every gap, in time order (``K = 0`` if none).
    """
    stream = PreparedStream(series, gap_factor)
    k = np.flatnonzero(stream.gaps)
    return np.stack([stream.times[k], stream.times[k + 1]], axis=1).reshape(-1, 2)


def _query_times(times: ArrayLike) -> Array:
    t = np.asarray(times, dtype=np.float64)
    if t.ndim != 1:
        raise ShapeError(f"Expected `times` to have shape (M,), got {t.shape}.")
    bad = np.flatnonzero(~np.isfinite(t))
    if len(bad):
        raise NonFiniteError(f"`times` contains NaN or inf at index ({int(bad[0])},).")
    return t


@overload
def interpolate_series(
    series: PoseSeries | PreparedStream,
    times: ArrayLike,
    method: str = ...,
    *,
    outside: Literal["raise"] = ...,
    gap_factor: float = ...,
) -> PoseSeries: ...


@overload
def interpolate_series(
    series: PoseSeries | PreparedStream,
    times: ArrayLike,
    method: str = ...,
    *,
    outside: Literal["drop"],
    gap_factor: float = ...,
) -> tuple[PoseSeries, NDArray[np.intp]]: ...


def interpolate_series(
    series: PoseSeries | PreparedStream,
    times: ArrayLike,
    method: str = "slerp",
    *,
    outside: str = "raise",
    gap_factor: float = GAP_FACTOR,
) -> PoseSeries | tuple[PoseSeries, NDArray[np.intp]]:
    """The poses of a timestamped stream at the given times, never extrapolated.

    Parameters
    ----------
    series : PoseSeries or PreparedStream
        A stream with times (``T_a_b`` poses, ``(N, 4, 4)``), in any order and
        possibly with repeated timestamps: it is sorted and de-duplicated first
        (:func:`dualquat.io.sort_and_deduplicate`), and its gaps found.
    times : array_like, shape (M,)
        Times (seconds, the stream's clock) to interpolate at, in any order.
    method : {"slerp", "sclerp"}
        ``"slerp"``: SLERP of the rotation, linear translation; ``"sclerp"``: screw
        linear interpolation of the dual quaternions (see the module docstring).
    outside : {"raise", "drop"}
        What to do with times outside ``[first, last]`` sample time or strictly
        inside a gap: ``"raise"`` (the default) a DualQuatError naming how many and
        the stream's span; ``"drop"`` leave them out and also return the indices of
        the times kept.
    gap_factor : float
        An interval longer than ``gap_factor`` times the median sampling interval is
        a gap (default :data:`GAP_FACTOR` = 5).

    Returns
    -------
    PoseSeries
        ``(M, 4, 4)`` poses with ``times`` the query times (in the order given);
        source, format and unit of the input.  With ``outside="drop"``: a tuple of
        that series (only the times kept) and the ``(K,)`` indices into `times` of
        the times kept, increasing.

    Raises
    ------
    DualQuatError
        If a time cannot be interpolated (``outside="raise"``), the stream has no
        times or fewer than two distinct ones, or an option is unknown.
    ShapeError, NonFiniteError
        If `times` is not one-dimensional or holds NaN or inf.

    Examples
    --------
    >>> import numpy as np
    >>> from dualquat.io import PoseSeries
    >>> from dualquat.handeye.streams import interpolate_series
    >>> T = np.tile(np.eye(4), (2, 1, 1)); T[1, 0, 3] = 1.0
    >>> s = PoseSeries(T, times=[0.0, 2.0])
    >>> interpolate_series(s, [0.5]).translations.tolist()
    [[0.25, 0.0, 0.0]]
    """
    _check_interpolation(method)
    if outside not in ("raise", "drop"):
        raise DualQuatError(f"Expected `outside` to be 'raise' or 'drop', got {outside!r}.")
    stream = series_or_prepared(series, gap_factor)
    t = _query_times(times)
    ok = stream.covers(t)
    if outside == "raise" and not ok.all():
        raise DualQuatError(stream.describe_outside(int((~ok).sum()), len(t)))
    kept = np.flatnonzero(ok)
    tk = t[kept]
    poses = stream.poses_at(tk, method) if len(tk) else np.zeros((0, 4, 4))
    out = stream.series.replace(poses=poses, times=tk)
    if outside == "drop":
        return out, kept
    return out
