"""Reading bags: their pose messages streamed into a tf buffer, a summary of what they hold, and calibration streams.

Messages are streamed: their bytes are decoded a few megabytes at a time
(:mod:`dualquat.io.ros._wire`) and only their numbers are kept, 9 float64 per transform
in one array per edge, never the messages.  :func:`bag_info` keeps only counts and
time spans, so its memory does not grow with the bag (except for what rosbags' ROS 1
reader holds: the index of every message, about 170 bytes each).

Time
----
Header stamps date the transforms.  Times are seconds from the start of the recording
(the first message recorded in any of the bags, on the recorder's clock), so that a
float64 keeps them to the nanosecond.  ``start`` and ``end`` cut the recording by when
messages were *recorded*, in seconds from the same start; the static transforms
(topics named ``tf_static``, latched, often recorded once at the beginning) are always
read whole.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import DualQuatError, PoseFileError
from ..series import PoseSeries
from ._rosbags import Bag, BagConnection, open_bags
from ._tree import Edge
from ._wire import MESSAGE_KINDS, MessageDecoder, WireError
from .tf_buffer import EdgeInfo, TfBuffer, stamps_ns

__all__ = ["BagStreams", "is_static_topic", "read_streams", "read_tf", "recording_start", "scan_bags"]

PathLike = str | os.PathLike[str]
Array = NDArray[np.float64]

#: Bytes of messages a connection buffers before they are decoded into numpy blocks.
_FLUSH = 1 << 22
#: Rows reserved at once for an edge at most (72 MB); beyond, its array grows.
_RESERVE = 1 << 20


def is_static_topic(topic: str) -> bool:
    """Whether a topic carries static transforms: its last part is ``tf_static`` (``/tf_static``, ``/r1/tf_static``)."""
    return topic.rstrip("/").rsplit("/", 1)[-1] == "tf_static"


def _as_paths(bags: PathLike | Sequence[PathLike]) -> list[PathLike]:
    paths = [bags] if isinstance(bags, str | os.PathLike) else list(bags)
    if not paths:
        raise DualQuatError("Expected at least one bag, got none.")
    return paths


def recording_start(bags: Sequence[Bag]) -> int:
    """The first record time of the bags, ns (DualQuatError if none holds a message)."""
    starts = [b.start_ns for b in bags if b.message_count]
    if not starts:
        raise DualQuatError(f"{', '.join(b.path for b in bags)}: no messages in the bag")
    return min(starts)


def _window(epoch_ns: int, start: float | None, end: float | None) -> tuple[int | None, int | None]:
    """``start`` and ``end`` (seconds from the recording start) as record times, ns."""
    for name, value in (("start", start), ("end", end)):
        if value is not None and not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
            raise DualQuatError(
                f"Expected `{name}` to be a number of seconds >= 0 from the recording start, got {value!r}."
            )
    if start is not None and end is not None and end <= start:
        raise DualQuatError(f"Expected `end` ({end!r}) to come after `start` ({start!r}).")
    return (
        None if start is None else epoch_ns + round(start * 1e9),
        None if end is None else epoch_ns + round(end * 1e9),
    )


class _Collector:
    """Keeps what the decoders produce: the last transform of each static edge, every row of the others.

    The rows of an edge go into one array reserved at once for as many rows as its
    connection has messages (the bag's index says how many, up to :data:`_RESERVE`):
    pages that are never written take no memory, and nothing is copied or concatenated
    as the bag is read (unless an edge outgrows its reservation).
    """

    def __init__(self, keep_rows: bool) -> None:
        self.keep_rows = keep_rows
        self.static: dict[Edge, tuple[Array, str]] = {}
        self.rows: dict[Edge, list[Any]] = {}  # edge -> [array (capacity, 9), rows filled]
        self.topics: dict[Edge, list[str]] = {}
        self.count: dict[Edge, int] = {}
        self.span: dict[Edge, tuple[int, int]] = {}

    def _store(self, edge: Edge, rows: Array, reserve: int) -> None:
        entry = self.rows.get(edge)
        if entry is None:
            entry = self.rows[edge] = [np.empty((max(min(reserve, _RESERVE), len(rows)), rows.shape[1])), 0]
        data, n = entry
        if n + len(rows) > len(data):  # a second connection with this edge, or repeated edges in messages
            bigger = np.empty((max(2 * len(data), n + len(rows)), rows.shape[1]))
            bigger[:n] = data[:n]
            entry[0] = data = bigger
        data[n : n + len(rows)] = rows
        entry[1] = n + len(rows)

    def add(self, edges: tuple[Edge, ...], block: Array, topic: str, static: bool, reserve: int) -> None:
        for k, edge in enumerate(edges):
            rows = block[:, k]
            if static:
                self.static[edge] = (rows[-1].copy(), topic)
                continue
            topics = self.topics.setdefault(edge, [])
            if topic not in topics:
                topics.append(topic)
            self.count[edge] = self.count.get(edge, 0) + len(rows)
            ns = stamps_ns(rows)
            lo, hi = int(ns.min()), int(ns.max())
            old = self.span.get(edge)
            self.span[edge] = (lo, hi) if old is None else (min(old[0], lo), max(old[1], hi))
            if self.keep_rows:
                self._store(edge, rows, reserve)

    def take_rows(self, edge: Edge) -> Array:
        """The rows of a time-stamped edge (a view of its reserved array), forgetting them here."""
        data, n = self.rows.pop(edge)
        return np.asarray(data[:n])

    def edge_infos(self, epoch_ns: int) -> list[EdgeInfo]:
        out = [EdgeInfo(p, c, True, (topic,), 1) for (p, c), (_, topic) in self.static.items()]
        for edge, (lo, hi) in self.span.items():
            start, end = (lo - epoch_ns) / 1e9, (hi - epoch_ns) / 1e9
            out.append(EdgeInfo(edge[0], edge[1], False, tuple(self.topics[edge]), self.count[edge], start, end))
        return sorted(out, key=lambda e: (e.parent, e.child, e.static))


@dataclass
class TopicScan:
    """A connection as read: its decoder (None if its type is not a pose type) and its record times."""

    bag: str
    connection: BagConnection
    decoder: MessageDecoder | None
    first_ns: int | None = None
    last_ns: int | None = None
    read: int = 0


def _feed(
    bag: Bag, scans: dict[int, TopicScan], sink: _Collector, start: int | None, stop: int | None, static: bool
) -> None:
    conns = [
        s.connection for s in scans.values() if s.decoder is not None and is_static_topic(s.connection.topic) == static
    ]
    if static:
        start = stop = None  # latched, often recorded once at the start: never cut
    for cid, t, raw in bag.messages(conns, start, stop):
        scan = scans[cid]
        decoder = scan.decoder
        assert decoder is not None
        try:
            decoder.decode(raw)
        except WireError as exc:
            raise _undecodable(bag, scan, exc) from None
        if scan.first_ns is None:
            scan.first_ns = t
        scan.last_ns = t
        if decoder.pending >= _FLUSH:
            _flush(bag, scan, sink)
    for scan in scans.values():
        if scan.decoder is not None and scan.connection in conns:
            _flush(bag, scan, sink)


def _undecodable(bag: Bag, scan: TopicScan, exc: WireError) -> Exception:
    c = scan.connection
    number = "" if exc.number is None else f" message {exc.number}"
    return bag.error(f"{c.topic}{number} ({c.msgtype}) cannot be decoded: {exc.problem}")


def _flush(bag: Bag, scan: TopicScan, sink: _Collector) -> None:
    assert scan.decoder is not None
    static = is_static_topic(scan.connection.topic)
    try:
        for edges, block in scan.decoder.blocks():
            sink.add(edges, block, scan.connection.topic, static, scan.connection.count)
    except WireError as exc:
        raise _undecodable(bag, scan, exc) from None


def scan_bags(
    bags: Sequence[Bag], *, start: float | None = None, end: float | None = None, keep_rows: bool = True
) -> tuple[int, list[TopicScan], _Collector]:
    """Decode every pose message of open bags: the recording start (ns), each connection as read, what was kept."""
    epoch = recording_start(bags)
    start_ns, stop_ns = _window(epoch, start, end)
    sink = _Collector(keep_rows)
    all_scans: list[TopicScan] = []
    for bag in bags:
        scans = {}
        for c in bag.connections:
            readable = c.msgtype in MESSAGE_KINDS and c.wire in ("ros1", "cdr")
            scans[c.id] = TopicScan(bag.path, c, MessageDecoder(c.wire, c.msgtype, c.topic) if readable else None)
        _feed(bag, scans, sink, start_ns, stop_ns, static=True)
        _feed(bag, scans, sink, start_ns, stop_ns, static=False)
        for s in scans.values():
            s.read = 0 if s.decoder is None else s.decoder.count
        all_scans.extend(scans.values())
    return epoch, all_scans, sink


def read_tf(bags: PathLike | Sequence[PathLike], *, start: float | None = None, end: float | None = None) -> TfBuffer:
    """Read the transforms of one or more bags into a :class:`TfBuffer`.

    Parameters
    ----------
    bags : path or sequence of paths
        ROS 1 ``.bag`` files, ROS 2 bag directories, ``.mcap`` or ``.db3`` files
        (they may be mixed).  Every topic of type ``tf2_msgs/msg/TFMessage`` (or ROS 1
        ``tf/msg/tfMessage``), ``geometry_msgs/msg/TransformStamped`` or
        ``geometry_msgs/msg/PoseStamped`` is read (see :mod:`dualquat.io.ros._wire`).
    start, end : float, optional
        Read only the messages recorded from `start` to `end` seconds after the start
        of the recording (static transforms are always read whole).

    Returns
    -------
    TfBuffer

    Raises
    ------
    DualQuatError
        If rosbags is not installed (the message says ``pip install "dualquat[ros]"``),
        or for a bad `start` / `end`.
    PoseFileError
        A missing file, something that is not a bag, a bag rosbags cannot read, a
        message that cannot be decoded, or a bag without any tf or pose message.
    """
    paths = _as_paths(bags)
    with open_bags(paths) as opened:
        epoch, scans, sink = scan_bags(opened, start=start, end=end)
        if not any(s.decoder is not None for s in scans):
            topics = ", ".join(f"{s.connection.topic} ({s.connection.msgtype})" for s in scans) or "none"
            where = ", ".join(b.path for b in opened)
            raise PoseFileError(where, None, f"no topic of type {', '.join(MESSAGE_KINDS)} (topics: {topics})")
        dynamic = {edge: (sink.take_rows(edge), sink.topics[edge]) for edge in list(sink.rows)}
        return TfBuffer(sink.static, dynamic, epoch, [b.path for b in opened])


@dataclass(frozen=True, eq=False)
class BagStreams:
    """The two pose streams of a hand-eye calibration, read from bags.

    Attributes
    ----------
    robot : PoseSeries
        ``T_base_tool`` (the pose of the robot's tool frame in its base frame) at the
        header stamps of the robot chain, seconds from the recording start, metres.
    camera : PoseSeries
        ``T_camera_target`` at the stamps of the camera chain.
    robot_frames, camera_frames : (str, str)
        ``(base, tool)`` and ``(camera, target)``.
    buffer : TfBuffer
        Everything the bags hold, for other lookups.
    """

    robot: PoseSeries
    camera: PoseSeries
    robot_frames: tuple[str, str]
    camera_frames: tuple[str, str]
    buffer: TfBuffer


def _frame_pair(value: Any, name: str) -> tuple[str, str]:
    pair = tuple(value) if isinstance(value, list | tuple) else ()
    if len(pair) != 2 or not all(isinstance(f, str) and f.strip("/") for f in pair):
        raise DualQuatError(f"Expected `{name}` to be two frame names, got {value!r}.")
    return (pair[0].lstrip("/"), pair[1].lstrip("/"))


def read_streams(
    bags: PathLike | Sequence[PathLike],
    robot_frames: Sequence[str],
    camera_frames: Sequence[str],
    *,
    start: float | None = None,
    end: float | None = None,
    interpolation: str = "slerp",
    gap_factor: float | None = None,
) -> BagStreams:
    """The robot stream ``T_base_tool`` and the camera stream ``T_camera_target`` of bags.

    Parameters
    ----------
    bags : path or sequence of paths
        As for :func:`read_tf`.
    robot_frames : (str, str)
        ``(base, tool)``: the robot's base frame and the frame it carries (flange, tool,
        gripper), e.g. ``("base_link", "tool0")``.
    camera_frames : (str, str)
        ``(camera, target)``: the camera frame and the target's frame as the tracker
        publishes it, e.g. ``("camera_color_optical_frame", "marker")``; a PoseStamped
        topic is the frame named by the topic without its ``/`` (``aruco_single/pose``).
    start, end : float, optional
        As for :func:`read_tf`.
    interpolation : {"slerp", "sclerp"}
        How an edge is interpolated where a chain's edges are stamped at different times.
    gap_factor : float, optional
        See :data:`~dualquat.handeye.streams.interpolate.GAP_FACTOR`.

    Returns
    -------
    BagStreams
        Each stream at the stamps of its chain's time-stamped edges (:meth:`TfBuffer.stream`).

    Raises
    ------
    DualQuatError, PoseFileError
        As :func:`read_tf`; frames not in the bags or not connected (the message
        lists the bags' frames); a chain that holds no time-stamped transform.
    """
    robot = _frame_pair(robot_frames, "robot_frames")
    camera = _frame_pair(camera_frames, "camera_frames")
    buffer = read_tf(bags, start=start, end=end)
    for pair in (robot, camera):
        buffer.path(*pair)  # both chains checked before either is composed
    return BagStreams(
        robot=buffer.stream(*robot, interpolation=interpolation, gap_factor=gap_factor),
        camera=buffer.stream(*camera, interpolation=interpolation, gap_factor=gap_factor),
        robot_frames=robot,
        camera_frames=camera,
        buffer=buffer,
    )
