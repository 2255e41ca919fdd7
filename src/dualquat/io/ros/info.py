"""What bags hold (``dualquat bag-info``): topics, types, counts, rates and time spans, and the frame tree.

:func:`bag_info` decodes every tf and pose message (so that it can list the frames)
but keeps only counts and time spans: its memory does not grow with the bag.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime

from ._rosbags import open_bags
from ._tree import FrameTree
from .reading import PathLike, _as_paths, scan_bags
from .tf_buffer import EdgeInfo, stamp_text

__all__ = ["BagInfo", "BagSummary", "TopicSummary", "bag_info"]


@dataclass(frozen=True)
class BagSummary:
    """One bag: where it is, its storage, its messages and when they were recorded (ns since the Unix epoch)."""

    path: str
    storage: str
    message_count: int
    start_ns: int
    end_ns: int


@dataclass(frozen=True)
class TopicSummary:
    """One topic of one bag.

    Attributes
    ----------
    bag, topic, msgtype : str
    count : int
        Messages recorded (from the bag's index).
    read : bool
        Whether its messages were decoded (a tf or pose type).
    start, end : float or None
        First and last record time of the messages read, seconds from the recording start.
    note : str
        Why it was not read, if it was not.
    """

    bag: str
    topic: str
    msgtype: str
    count: int
    read: bool
    start: float | None
    end: float | None
    note: str = ""

    @property
    def rate(self) -> float | None:
        """Mean record rate of the messages read, Hz."""
        if not self.read or self.start is None or self.end is None or self.count < 2 or self.end <= self.start:
            return None
        return (self.count - 1) / (self.end - self.start)


def _table(header: Sequence[str], rows: list[list[str]], right: set[int]) -> list[str]:
    widths = [max(len(r[i]) for r in [list(header), *rows]) for i in range(len(header))]
    out = []
    for r in [list(header), *rows]:
        cells = [c.rjust(w) if i in right else c.ljust(w) for i, (c, w) in enumerate(zip(r, widths, strict=True))]
        out.append("  ".join(cells).rstrip())
    return out


def _span(start: float | None, end: float | None) -> str:
    if start is None or end is None:
        return "-"
    return f"{start:.3f}" if end == start else f"{start:.3f} .. {end:.3f}"


def _rate(rate: float | None) -> str:
    return "-" if rate is None else f"{rate:.4g}"


@dataclass(frozen=True)
class BagInfo:
    """What one or more bags hold; ``str(info)`` is the ``dualquat bag-info`` text.

    Attributes
    ----------
    bags : tuple of BagSummary
    topics : tuple of TopicSummary
    edges : tuple of EdgeInfo
        Every transform ``parent -> child`` the tf and pose topics hold (header stamps in
        seconds from the recording start).
    epoch_ns : int
        The recording start: the first record time of all the bags, ns since the Unix epoch.
    """

    bags: tuple[BagSummary, ...]
    topics: tuple[TopicSummary, ...]
    edges: tuple[EdgeInfo, ...]
    epoch_ns: int

    @property
    def frames(self) -> tuple[str, ...]:
        """Every frame of the transforms, sorted."""
        return tuple(sorted({f for e in self.edges for f in (e.parent, e.child)}))

    def __str__(self) -> str:
        lines = []
        for b in self.bags:
            when = datetime.fromtimestamp(b.start_ns / 1e9, UTC).isoformat(timespec="milliseconds")
            lines.append(
                f"{b.path}: {b.storage}, {b.message_count} messages, recorded from {when.replace('+00:00', 'Z')} "
                f"for {(b.end_ns - b.start_ns) / 1e9:.3f} s"
            )
        lines.append(f"times are seconds from the recording start, {stamp_text(self.epoch_ns)} (Unix time)")
        lines.append("")
        several = len(self.bags) > 1
        rows = []
        for t in self.topics:
            span = _span(t.start, t.end) if t.read else f"({t.note})"
            rows.append([t.topic, t.msgtype, str(t.count), _rate(t.rate), span] + ([t.bag] if several else []))
        header = ["topic", "type", "messages", "rate Hz", "recorded (s)"] + (["bag"] if several else [])
        lines.extend(_table(header, rows, {2, 3}))
        lines.append("")
        if not self.edges:
            lines.append("no transforms: no topic of a tf or pose type")
            return "\n".join(lines)
        rows = [
            [
                f"{e.parent} -> {e.child}",
                ", ".join(e.topics),
                "static" if e.static else str(e.count),
                _rate(e.rate),
                _span(e.start, e.end),
            ]
            for e in self.edges
        ]
        lines.extend(
            _table(["transform (parent -> child)", "topic", "samples", "rate Hz", "stamped (s)"], rows, {2, 3})
        )
        lines.append("")
        lines.append(f"frames ({len(self.frames)}), each under its parent:")
        label = {(e.parent, e.child): ("static" if e.static else f"{_rate(e.rate)} Hz") for e in self.edges}
        tree = FrameTree([(e.parent, e.child) for e in self.edges], ", ".join(b.path for b in self.bags))
        lines.extend("  " + line for line in tree.lines(label))
        return "\n".join(lines)


def bag_info(bags: PathLike | Sequence[PathLike]) -> BagInfo:
    """Summarise one or more bags: topics, types, counts, rates, time spans, the transforms and the frame tree.

    Raises
    ------
    DualQuatError, PoseFileError
        As :func:`dualquat.io.ros.read_tf` (except that a bag without tf or pose
        messages is fine).
    """
    paths = _as_paths(bags)
    with open_bags(paths) as opened:
        epoch, scans, sink = scan_bags(opened, keep_rows=False)
        summaries = tuple(BagSummary(b.path, b.storage, b.message_count, b.start_ns, b.end_ns) for b in opened)
    topics = []
    for s in sorted(scans, key=lambda s: (s.connection.topic, s.bag)):
        c = s.connection
        read = s.decoder is not None
        if read:
            note = ""
        elif c.wire not in ("ros1", "cdr"):
            note = f"serialization {c.wire!r}: not read"
        else:
            note = "not a tf or pose type: not read"
        start = None if s.first_ns is None else (s.first_ns - epoch) / 1e9
        end = None if s.last_ns is None else (s.last_ns - epoch) / 1e9
        topics.append(TopicSummary(s.bag, c.topic, c.msgtype, s.read if read else c.count, read, start, end, note))
    return BagInfo(summaries, tuple(topics), tuple(sink.edge_infos(epoch)), epoch)
