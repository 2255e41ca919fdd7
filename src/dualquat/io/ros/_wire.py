"""Decoding the pose messages of a bag from their serialized bytes (ROS 1 and ROS 2 CDR), fast.

Messages and the edges they give (``parent -> child``, the pose of child in parent):

- ``tf2_msgs/msg/TFMessage`` and ROS 1 ``tf/msg/tfMessage``: ``TransformStamped[] transforms``,
  one edge per transform;
- ``geometry_msgs/msg/TransformStamped``: ``header.frame_id -> child_frame_id``;
- ``geometry_msgs/msg/PoseStamped``: ``header.frame_id -> TOPIC``, where TOPIC is the
  topic's name without its leading ``/`` (a pose names no child frame: the topic does).

Every transform becomes one row of :data:`ROW_FIELDS`: the header stamp (seconds and
nanoseconds) and ``tx, ty, tz, qx, qy, qz, qw`` as the message holds them (ROS
quaternions are scalar last).  Frame names lose a leading ``/``, as tf2 does.

Wire formats
------------
ROS 1: little-endian and packed; ``Header = uint32 seq, uint32 sec, uint32 nsec, string
frame_id``; a string is a ``uint32`` length and its bytes; an array a ``uint32`` count and
its elements.  ROS 2 (CDR): a 4-byte encapsulation header (``00 01`` little-endian,
``00 00`` big-endian, then 2 option bytes), after which every primitive is aligned to its
own size, counted from the end of that header; ``Time = int32 sec, uint32 nanosec``; a
string's ``uint32`` length counts its terminating NUL; up to 3 bytes of padding may follow.

Speed
-----
Where every field of a message sits depends only on its counts and its strings'
lengths, and a publisher sends the same frame names over and over.  So the decoder
only copies each message's bytes into a buffer per message length (about half a
microsecond); every few megabytes the buffer is decoded at once with numpy: the first
message of each *shape* is parsed field by field, which says at which offsets its
counts, string lengths and names (checked) and its stamps and numbers (taken) sit, and
every message of the buffer whose checked bytes equal that shape's is decoded by
slicing those offsets.  The others are tried against the next shape, up to
:data:`MAX_SHAPES` per length, beyond which they are parsed one by one.  Rows come out
per set of edges, in the order received within each shape.
"""

from __future__ import annotations

import struct
from array import array
from collections.abc import Iterator
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["MAX_SHAPES", "MESSAGE_KINDS", "ROW_FIELDS", "MessageDecoder", "WireError", "decode_message"]

#: The columns of a decoded row.
ROW_FIELDS = ("sec", "nsec", "tx", "ty", "tz", "qx", "qy", "qz", "qw")
ROW = len(ROW_FIELDS)

#: The message types read, and what they hold.
MESSAGE_KINDS = {
    "tf2_msgs/msg/TFMessage": "tf",
    "tf/msg/tfMessage": "tf",
    "geometry_msgs/msg/TransformStamped": "transform",
    "geometry_msgs/msg/PoseStamped": "pose",
}

Edge = tuple[str, str]
_CHECK, _VALUE = 0, 1


class WireError(Exception):
    """A message that cannot be decoded (the caller adds the bag and the topic).

    Attributes
    ----------
    problem : str
        What is wrong.
    number : int or None
        The message's number on its connection, counted from 1, where known.
    """

    def __init__(self, problem: str, number: int | None = None) -> None:
        self.problem = problem
        self.number = number
        super().__init__(problem if number is None else f"message {number}: {problem}")


def _frame(name: str) -> str:
    return name[1:] if name.startswith("/") else name


class _Parser:
    """Field-by-field reading of one message; records where each field is, for the layout."""

    def __init__(self, raw: bytes, wire: str) -> None:
        self.raw = raw
        self.items: list[tuple[int, str, int]] = []  # (offset, struct code, role)
        self.base: int | None = None
        self.endian = "<"
        self.pos = 0
        if wire == "cdr":
            ident = bytes(raw[:2])
            if len(raw) < 4 or ident not in (b"\x00\x00", b"\x00\x01"):
                raise WireError(
                    f"not plain CDR: encapsulation {bytes(raw[:4]).hex() or 'missing'} (expected 0001 or 0000)"
                )
            self.endian = "<" if ident == b"\x00\x01" else ">"
            self.items.append((0, "2s", _CHECK))
            self.pos = self.base = 4
        elif wire != "ros1":
            raise WireError(f"serialization format {wire!r} is not read (only ROS 1 and CDR)")

    def _align(self, n: int) -> None:
        if self.base is not None:
            self.pos += -(self.pos - self.base) % n

    def _take(self, code: str, size: int, role: int) -> tuple[Any, ...]:
        if self.pos + size > len(self.raw):
            raise WireError(f"truncated: {len(self.raw)} bytes, a field needs bytes {self.pos}..{self.pos + size}")
        value = struct.unpack_from(self.endian + code, self.raw, self.pos)
        self.items.append((self.pos, code, role))
        self.pos += size
        return value

    def uint32(self, role: int) -> int:
        self._align(4)
        return int(self._take("I", 4, role)[0])

    def int32(self, role: int) -> int:
        self._align(4)
        return int(self._take("i", 4, role)[0])

    def skip_uint32(self) -> None:
        self._align(4)
        if self.pos + 4 > len(self.raw):
            raise WireError(f"truncated: {len(self.raw)} bytes")
        self.pos += 4

    def string(self) -> str:
        n = self.uint32(_CHECK)
        if n > len(self.raw) - self.pos:
            raise WireError(f"a string of {n} bytes at byte {self.pos} runs past the end ({len(self.raw)} bytes)")
        data = bytes(self._take(f"{n}s", n, _CHECK)[0])
        if self.base is not None and data.endswith(b"\x00"):
            data = data[:-1]
        try:
            return data.decode("utf-8")
        except UnicodeDecodeError:
            raise WireError(f"a frame name is not UTF-8: {data[:40]!r}") from None

    def doubles(self, n: int) -> tuple[float, ...]:
        self._align(8)
        return tuple(float(v) for v in self._take(f"{n}d", 8 * n, _VALUE))

    def header(self) -> tuple[int, int, str]:
        if self.base is None:
            self.skip_uint32()  # ROS 1 seq
            sec = self.uint32(_VALUE)
        else:
            sec = self.int32(_VALUE)
        nsec = self.uint32(_VALUE)
        return sec, nsec, self.string()

    def finish(self) -> None:
        extra = len(self.raw) - self.pos
        if extra < 0 or extra > (0 if self.base is None else 3):
            raise WireError(f"{len(self.raw)} bytes, but the message ends at byte {self.pos}")


def _transform_stamped(p: _Parser) -> tuple[Edge, tuple[float, ...]]:
    sec, nsec, parent = p.header()
    child = p.string()
    return (_frame(parent), _frame(child)), (float(sec), float(nsec), *p.doubles(7))


def _parse(raw: bytes, wire: str, kind: str, topic_frame: str) -> tuple[_Parser, list[Edge], list[float]]:
    p = _Parser(raw, wire)
    edges: list[Edge] = []
    rows: list[float] = []
    if kind == "tf":
        for _ in range(p.uint32(_CHECK)):
            edge, row = _transform_stamped(p)
            edges.append(edge)
            rows.extend(row)
    elif kind == "transform":
        edge, row = _transform_stamped(p)
        edges.append(edge)
        rows.extend(row)
    else:
        sec, nsec, parent = p.header()
        edges.append((_frame(parent), topic_frame))
        rows.extend((float(sec), float(nsec), *p.doubles(7)))
    p.finish()
    return p, edges, rows


def decode_message(raw: bytes, wire: str, msgtype: str, topic: str) -> tuple[list[Edge], NDArray[np.float64]]:
    """The edges and ``(K, 9)`` rows of one message, parsed field by field (no cache).

    Parameters
    ----------
    raw : bytes
        The serialized message.
    wire : {"ros1", "cdr"}
    msgtype : str
        One of :data:`MESSAGE_KINDS`.
    topic : str
        The topic (names the child frame of a PoseStamped).

    Raises
    ------
    WireError
        If the bytes are not a message of that type.
    """
    _, edges, rows = _parse(raw, wire, MESSAGE_KINDS[msgtype], _frame(topic))
    return edges, np.array(rows, dtype=np.float64).reshape(len(edges), ROW)


_SIZES = {"I": 4, "i": 4, "d": 8}


class _Shape:
    """One message shape: the bytes a message must have to be of it, and where its stamps and numbers are."""

    def __init__(self, p: _Parser, edges: list[Edge]) -> None:
        raw = np.frombuffer(bytes(p.raw), dtype=np.uint8)
        self.edges = tuple(edges)
        checks = [
            np.arange(offset, offset + (int(code[:-1]) if code[-1] == "s" else 4))
            for offset, code, role in p.items
            if role == _CHECK
        ]
        #: the byte offsets that must hold `expected`
        self.check_at = np.concatenate(checks) if checks else np.zeros(0, dtype=np.intp)
        self.expected = raw[self.check_at]
        # each transform's sec, nsec and 7 doubles, as fields of one record spanning the message
        values = [(offset, code) for offset, code, role in p.items if role == _VALUE]
        e = p.endian
        names, formats, offsets = [], [], []
        for k, ((sec, code), (nsec, _), (val, _)) in enumerate(zip(*[iter(values)] * 3, strict=True)):
            names += [f"sec{k}", f"nsec{k}", f"v{k}"]
            formats += [e + ("i4" if code == "i" else "u4"), e + "u4", (e + "f8", (7,))]
            offsets += [sec, nsec, val]
        self.record = np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": len(raw)})

    def matches(self, rows: NDArray[np.uint8]) -> NDArray[np.bool_]:
        """Which of the ``(M, L)`` messages are of this shape."""
        return np.asarray((np.take(rows, self.check_at, axis=1) == self.expected).all(axis=1))

    def decode(self, rows: NDArray[np.uint8]) -> NDArray[np.float64]:
        """``(M, K, 9)`` rows of messages of this shape."""
        rec = np.ascontiguousarray(rows).view(self.record).reshape(len(rows))
        out = np.empty((len(rows), len(self.edges), ROW))
        for k in range(len(self.edges)):
            out[:, k, 0] = rec[f"sec{k}"]
            out[:, k, 1] = rec[f"nsec{k}"]
            out[:, k, 2:] = rec[f"v{k}"]
        return out


#: Shapes kept per message length; messages of a length with more shapes are parsed one by one.
MAX_SHAPES = 8


class MessageDecoder:
    """Decodes the messages of one connection into rows per set of edges (see the module docstring).

    Parameters
    ----------
    wire : {"ros1", "cdr"}
    msgtype : str
        One of :data:`MESSAGE_KINDS`.
    topic : str
        The connection's topic.

    Attributes
    ----------
    count : int
        Messages received.
    pending : int
        Bytes received and not yet decoded by :meth:`blocks`.
    """

    def __init__(self, wire: str, msgtype: str, topic: str) -> None:
        self.wire = wire
        self.kind = MESSAGE_KINDS[msgtype]
        self.topic_frame = _frame(topic)
        self.count = 0
        self.pending = 0
        self._shapes: dict[int, list[_Shape]] = {}
        self._buffers: dict[int, tuple[bytearray, array]] = {}

    def _parse(self, raw: bytes | NDArray[np.uint8], number: int) -> tuple[_Parser, list[Edge], list[float]]:
        try:
            return _parse(bytes(raw), self.wire, self.kind, self.topic_frame)
        except WireError as exc:
            raise WireError(exc.problem, number) from None

    def decode(self, raw: bytes) -> None:
        """Take one message; a message of a length not seen before is parsed at once (WireError if malformed)."""
        self.count += 1
        buffer = self._buffers.get(len(raw))
        if buffer is None:
            p, edges, _ = self._parse(raw, self.count)
            self._shapes[len(raw)] = [_Shape(p, edges)]
            buffer = self._buffers[len(raw)] = (bytearray(), array("q"))
        buffer[0].extend(raw)
        buffer[1].append(self.count)
        self.pending += len(raw)

    def blocks(self) -> Iterator[tuple[tuple[Edge, ...], NDArray[np.float64]]]:
        """Decode what was taken: ``(edges, block)`` with ``block`` of shape ``(M, K, 9)``, K = len(edges).

        Raises
        ------
        WireError
            For a malformed message (its number, counted from 1, in the message).
        """
        loose: dict[tuple[Edge, ...], list[float]] = {}
        for length, (data, numbers) in self._buffers.items():
            if not numbers:
                continue
            rows = np.frombuffer(data, dtype=np.uint8).reshape(-1, length).copy()
            index = np.frombuffer(numbers, dtype=np.int64).copy()
            del data[:], numbers[:]
            shapes = self._shapes[length]
            todo = np.arange(len(rows))
            k = 0
            while len(todo):
                if k == len(shapes):
                    if len(shapes) == MAX_SHAPES:
                        break
                    p, found, _ = self._parse(rows[todo[0]], int(index[todo[0]]))
                    shapes.append(_Shape(p, found))
                some = rows if len(todo) == len(rows) else rows[todo]
                ok = shapes[k].matches(some)
                if ok.any() and shapes[k].edges:
                    yield shapes[k].edges, shapes[k].decode(some if ok.all() else some[ok])
                todo = todo[~ok]
                k += 1
            for i in todo:  # beyond MAX_SHAPES shapes of one length: one by one
                _, found, values = self._parse(rows[i], int(index[i]))
                loose.setdefault(tuple(found), []).extend(values)
        for key, values in loose.items():
            if key:
                yield key, np.array(values, dtype=np.float64).reshape(-1, len(key), ROW)
        self.pending = 0
