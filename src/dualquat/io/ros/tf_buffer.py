"""A tf buffer read from bags: the frame tree, and the pose of any frame in any other over time.

Edges come from ``/tf_static`` (static: one transform, valid at every time) and from
every other topic of a pose type (time-stamped by their header stamps).  The pose of
frame b in frame a, ``T_a_b``, is the product of the edges on the chain from a up to the
first common ancestor and down to b (an edge ``parent -> child`` holds ``T_parent_child``;
going up it is inverted).  Each time-stamped edge is interpolated at the times asked
for with the stream interpolation of :mod:`dualquat.handeye.streams.interpolate` (SLERP
with linear translation by default, or ScLERP), never extrapolated past its first or
last sample nor across its gaps.

Times are seconds from :attr:`TfBuffer.epoch_ns` (the start of the recording, in
nanoseconds since the Unix epoch), so that float64 keeps them to the nanosecond.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..._rigid import invert_rigid
from ..._validation import UNIT_TOL
from ...errors import DualQuatError, PoseFileError
from ...handeye.streams import interpolate as stream_interpolate
from .._build import poses_from_quaternions
from ..series import PoseSeries
from ..timing import sort_and_deduplicate
from ._tree import Edge, FrameTree, Step

__all__ = ["BAG_FORMAT", "EdgeInfo", "TfBuffer"]

Array = NDArray[np.float64]

#: The ``format`` of the PoseSeries a bag gives.
BAG_FORMAT = "ros-bag"


@dataclass(frozen=True)
class EdgeInfo:
    """One edge of the frame tree.

    Attributes
    ----------
    parent, child : str
        The edge holds ``T_parent_child``, the pose of `child` in `parent`.
    static : bool
        From ``/tf_static`` (valid at every time).
    topics : tuple of str
        The topics it came from.
    count : int
        Transforms received (1 for a static edge).
    start, end : float or None
        First and last header stamp, seconds from the epoch (None for a static edge).
    """

    parent: str
    child: str
    static: bool
    topics: tuple[str, ...]
    count: int
    start: float | None = None
    end: float | None = None

    @property
    def rate(self) -> float | None:
        """Mean rate of its stamps, Hz (None for a static edge or a single stamp)."""
        if self.start is None or self.end is None or self.count < 2 or self.end <= self.start:
            return None
        return (self.count - 1) / (self.end - self.start)


def stamps_ns(rows: Array) -> NDArray[np.int64]:
    """The header stamps of decoded rows, nanoseconds (columns ``sec``, ``nsec``)."""
    return rows[:, 0].astype(np.int64) * 1_000_000_000 + rows[:, 1].astype(np.int64)


def _sorted_unique(ns: NDArray[np.int64]) -> NDArray[np.int64]:
    """``np.unique`` of stamps, by sorting (stamps arrive nearly sorted; numpy's hashing unique is slower)."""
    a = np.sort(ns)
    return a[np.concatenate([[True], a[1:] != a[:-1]])] if len(a) else a


def stamp_text(ns: int) -> str:
    """A stamp as ROS prints it: ``sec.nanosec``."""
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return f"{sec}.{nsec:09d}"


class TfBuffer:
    """The transforms of one or more bags, as a tf tree with time-stamped edges.

    Made by :func:`dualquat.io.ros.read_tf`.

    Parameters
    ----------
    static : mapping
        ``(parent, child) -> (row, topic)``: the last transform of each static edge, a row of
        :data:`~dualquat.io.ros._wire.ROW_FIELDS`.
    dynamic : mapping
        ``(parent, child) -> (rows, topics)``: ``(N, 9)`` rows of each time-stamped edge, in
        the order received.
    epoch_ns : int
        Nanoseconds since the Unix epoch that time 0 stands for.
    sources : sequence of str
        The bags read (names them in errors and in the PoseSeries' ``source``).

    Attributes
    ----------
    epoch_ns : int
    sources : tuple of str
    tree : FrameTree
        The frames and their parents.
    """

    def __init__(
        self,
        static: Mapping[Edge, tuple[Array, str]],
        dynamic: Mapping[Edge, tuple[Array, Sequence[str]]],
        epoch_ns: int,
        sources: Sequence[str],
    ) -> None:
        self.epoch_ns = int(epoch_ns)
        self.sources = tuple(sources)
        self.where = ", ".join(self.sources)
        self._static = dict(static)
        self._dynamic = {
            e: (np.asarray(rows, dtype=np.float64).reshape(-1, 9), tuple(t)) for e, (rows, t) in dynamic.items()
        }
        self.tree = FrameTree([*self._static, *self._dynamic], self.where)
        both = sorted(set(self._static) & set(self._dynamic))
        self._conflicts = {e: "static and time-stamped" for e in both}

    # -- what the bags hold ------------------------------------------------------------

    @property
    def frames(self) -> tuple[str, ...]:
        """Every frame, sorted."""
        return self.tree.frames

    def edges(self) -> list[EdgeInfo]:
        """Every edge, sorted by parent and child (a static and a time-stamped edge between the same frames both)."""
        out = [EdgeInfo(p, c, True, (topic,), 1) for (p, c), (_, topic) in self._static.items()]
        for (p, c), (rows, topics) in self._dynamic.items():
            ns = stamps_ns(rows)
            start, end = float(self.seconds(ns.min())), float(self.seconds(ns.max()))
            out.append(EdgeInfo(p, c, False, topics, len(rows), start, end))
        return sorted(out, key=lambda e: (e.parent, e.child, e.static))

    def seconds(self, ns: ArrayLike) -> Array:
        """Nanoseconds since the Unix epoch as seconds from :attr:`epoch_ns`."""
        return np.asarray((np.asarray(ns, dtype=np.int64) - self.epoch_ns) / 1e9, dtype=np.float64)

    def _edge_name(self, edge: Edge) -> str:
        return f"{edge[0]} -> {edge[1]}"

    def _rows_to_poses(self, rows: Array, edge: Edge, topics: Sequence[str]) -> Array:
        where = f"transform {self._edge_name(edge)} ({', '.join(topics)})"
        ns = stamps_ns(rows)
        bad = np.flatnonzero(~np.isfinite(rows).all(axis=1))
        if len(bad):
            raise PoseFileError(self.where, None, f"{where} stamped {stamp_text(ns[bad[0]])}: NaN or inf")
        q_wxyz = rows[:, [8, 5, 6, 7]]
        # Messages carry float64 quaternions that publishers normalise: held to the algebra's
        # tolerance (float32-rounded ones pass), not to the printed-file limit.
        poses, _ = poses_from_quaternions(
            self.where, rows[:, 2:5], q_wxyz, lambda i: (None, f"{where} stamped {stamp_text(ns[i])}: "), UNIT_TOL
        )
        return poses

    def static_transform(self, parent: str, child: str) -> Array:
        """``T_parent_child`` of a static edge, ``(4, 4)``.

        Raises
        ------
        DualQuatError
            If the bags hold no static edge ``parent -> child``.
        """
        try:
            row, topic = self._static[(parent, child)]
        except KeyError:
            raise DualQuatError(f"{self.where}: no static transform {parent} -> {child}") from None
        return self._rows_to_poses(np.asarray(row, dtype=np.float64).reshape(1, 9), (parent, child), (topic,))[0]

    def edge_series(self, parent: str, child: str) -> PoseSeries:
        """The samples of a time-stamped edge: ``T_parent_child`` at its header stamps, in the order received.

        Raises
        ------
        DualQuatError
            If the bags hold no time-stamped edge ``parent -> child``.
        PoseFileError
            For a sample with NaN or inf, or a quaternion that is not unit (within
            :data:`~dualquat._validation.UNIT_TOL`; those within it are normalized).
        """
        try:
            rows, topics = self._dynamic[(parent, child)]
        except KeyError:
            raise DualQuatError(f"{self.where}: no time-stamped transform {parent} -> {child}") from None
        poses = self._rows_to_poses(rows, (parent, child), topics)
        return PoseSeries(poses, self.seconds(stamps_ns(rows)), self.where, BAG_FORMAT, "m")

    # -- chains ------------------------------------------------------------------------

    def path(self, a: str, b: str) -> list[Step]:
        """The edges from `a` to `b` in the order ``T_a_b`` multiplies them (see :meth:`FrameTree.path`)."""
        steps = self.tree.path(a, b)
        for edge, _ in steps:
            if edge in self._conflicts:
                raise DualQuatError(
                    f"{self.where}: the transform {self._edge_name(edge)} is both static (/tf_static) and "
                    "time-stamped: tf cannot tell which one holds"
                )
        return steps

    def _compose(
        self, steps: list[Step], times: Array, interpolation: str, gap_factor: float | None, strict: bool
    ) -> tuple[Array, NDArray[np.bool_]]:
        """The product of the chain's edges at `times`, and where every time-stamped edge covers them.

        Each time-stamped edge is put in time order (:func:`dualquat.io.sort_and_deduplicate`),
        taken as it is where its stamps are the times asked for (the usual case: every link
        of a message shares its stamp), else interpolated, and dropped, so that memory holds
        one edge's poses at a time.  At times an edge does not cover, its clipped value
        enters the product and is discarded with the mask.
        """
        si = stream_interpolate
        factor = si.GAP_FACTOR if gap_factor is None else gap_factor
        out = np.broadcast_to(np.eye(4), (len(times), 4, 4))
        ok = np.ones(len(times), dtype=bool)
        for edge, forward in steps:
            if edge in self._dynamic:
                ordered = self.edge_series(*edge)
                if not (np.diff(np.asarray(ordered.times)) > 0).all():  # as received is usually in order already
                    ordered, _ = sort_and_deduplicate(ordered)
                if np.array_equal(np.asarray(ordered.times), times):
                    T = ordered.poses
                else:
                    stream = si.PreparedStream(ordered, factor, name=self._edge_name(edge))
                    covered = stream.covers(times)
                    if strict and not covered.all():
                        raise DualQuatError(stream.describe_outside(int((~covered).sum()), len(times)))
                    ok &= covered
                    T = stream.poses_at(times, interpolation)
                    del stream
                del ordered
            else:
                T = self.static_transform(*edge)
            out = out @ (T if forward else invert_rigid(T))
        return out, ok

    @overload
    def poses(
        self,
        a: str,
        b: str,
        times: ArrayLike,
        *,
        interpolation: str = ...,
        outside: Literal["raise"] = ...,
        gap_factor: float = ...,
    ) -> PoseSeries: ...

    @overload
    def poses(
        self,
        a: str,
        b: str,
        times: ArrayLike,
        *,
        interpolation: str = ...,
        outside: Literal["drop"],
        gap_factor: float = ...,
    ) -> tuple[PoseSeries, NDArray[np.intp]]: ...

    def poses(
        self,
        a: str,
        b: str,
        times: ArrayLike,
        *,
        interpolation: str = "slerp",
        outside: str = "raise",
        gap_factor: float | None = None,
    ) -> PoseSeries | tuple[PoseSeries, NDArray[np.intp]]:
        """``T_a_b``, the pose of frame `b` in frame `a`, at the given times.

        Parameters
        ----------
        a, b : str
            Frames of the bag.
        times : array_like, shape (M,)
            Seconds from :attr:`epoch_ns`, header-stamp clock.
        interpolation : {"slerp", "sclerp"}
            How each time-stamped edge is interpolated.
        outside : {"raise", "drop"}
            A time at which some time-stamped edge of the chain has no sample before and
            after it (or lies inside one of its gaps): ``"raise"`` a DualQuatError, or
            ``"drop"`` it and also return the indices of the times kept.
        gap_factor : float, optional
            See :data:`~dualquat.handeye.streams.interpolate.GAP_FACTOR` (its value by default).

        Returns
        -------
        PoseSeries
            ``(M, 4, 4)`` poses at `times`, metres; with ``outside="drop"`` a tuple of
            that series (the times kept) and their ``(K,)`` indices into `times`.

        Raises
        ------
        DualQuatError
            Frames not in the bags or not connected, or a time that cannot be interpolated.
        """
        si = stream_interpolate
        si._check_interpolation(interpolation)
        if outside not in ("raise", "drop"):
            raise DualQuatError(f"Expected `outside` to be 'raise' or 'drop', got {outside!r}.")
        t = si._query_times(times)
        poses, ok = self._compose(self.path(a, b), t, interpolation, gap_factor, strict=outside == "raise")
        kept = np.flatnonzero(ok)
        series = PoseSeries(poses[kept], t[kept], self.where, BAG_FORMAT)
        return (series, kept) if outside == "drop" else series

    def stream(self, a: str, b: str, *, interpolation: str = "slerp", gap_factor: float | None = None) -> PoseSeries:
        """``T_a_b`` at every header stamp of the chain's time-stamped edges where all of them can be interpolated.

        The stamps are those of all time-stamped edges on the chain from `a` to `b`
        (usually one message carries them all with one stamp), each once, in increasing
        order; static edges are valid at every time.

        Raises
        ------
        DualQuatError
            Frames not in the bags or not connected, a chain of static edges only (it
            does not move), or time-stamped edges that never overlap in time.
        """
        stream_interpolate._check_interpolation(interpolation)
        steps = self.path(a, b)
        stamps = {e: _sorted_unique(stamps_ns(self._dynamic[e][0])) for e, _ in steps if e in self._dynamic}
        if not stamps:
            raise DualQuatError(
                f"{self.where}: the chain {a} -> {b} holds only static transforms: it does not move over time"
            )
        t = self.seconds(_sorted_unique(np.concatenate(list(stamps.values()))))
        poses, ok = self._compose(steps, t, interpolation, gap_factor, strict=False)
        if not ok.any():
            spans = "; ".join(
                f"{self._edge_name(e)} {float(self.seconds(ns[0])):.3f}..{float(self.seconds(ns[-1])):.3f} s"
                for e, ns in stamps.items()
            )
            raise DualQuatError(f"{self.where}: the time-stamped transforms of {a} -> {b} never overlap ({spans})")
        return PoseSeries(poses[ok], t[ok], self.where, BAG_FORMAT)

    def describe(self, a: str, b: str) -> str:
        """The chain from `a` to `b` in words, e.g. ``base -> link1 -> tool (2 time-stamped, 0 static)``."""
        steps = self.path(a, b)
        frames = [a] + [edge[1] if forward else edge[0] for edge, forward in steps]
        n_dyn = sum(edge in self._dynamic for edge, _ in steps)
        return f"{' -> '.join(frames)} ({n_dyn} time-stamped, {len(steps) - n_dyn} static)"
