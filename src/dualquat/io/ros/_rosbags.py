"""The one place that imports rosbags: opening bags and iterating over their raw messages.

Only rosbags' container readers are used (``rosbags.rosbag1.Reader`` and
``rosbags.rosbag2.Reader``), not its message deserialization: the pose messages are
decoded by :mod:`dualquat.io.ros._wire`, and a bag whose other topics carry message
types rosbags cannot parse is still read.  Anything rosbags raises while opening or
reading a bag becomes a one-line :class:`~dualquat.errors.PoseFileError` naming the bag.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator, Sequence
from contextlib import ExitStack, contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ...errors import DualQuatError, PoseFileError

__all__ = ["Bag", "BagConnection", "bag_kind", "open_bag", "open_bags"]

PathLike = str | os.PathLike[str]

_INSTALL = 'pip install "dualquat[ros]"'
_STORAGES = {".mcap": "mcap", ".db3": "sqlite3"}


def import_rosbags() -> tuple[Any, Any]:
    """The modules ``rosbags.rosbag1`` and ``rosbags.rosbag2``, or a DualQuatError saying how to install them."""
    try:
        from rosbags import rosbag1, rosbag2
    except ImportError as exc:
        raise DualQuatError(f"Reading ROS bags needs the rosbags package: {_INSTALL}") from exc
    return rosbag1, rosbag2


def _msgtype(name: str) -> str:
    """``pkg/msg/Type`` for ``pkg/Type`` or ``pkg/msg/Type`` (ROS 1 and ROS 2 spellings)."""
    return re.sub(r"^([^/]+)/(?:msg/)?([^/]+)$", r"\1/msg/\2", name)


@dataclass(frozen=True, eq=False)
class BagConnection:
    """One connection (topic and type) of a bag.

    Attributes
    ----------
    id : int
        rosbags' connection id, unique within its bag.
    topic : str
    msgtype : str
        ``pkg/msg/Type``, whatever the ROS version.
    count : int
        Messages recorded on it.
    wire : str
        ``"ros1"`` or ``"cdr"`` (ROS 2), or another ROS 2 serialization format's name.
    handle : object
        rosbags' connection object.
    """

    id: int
    topic: str
    msgtype: str
    count: int
    wire: str
    handle: Any


def bag_kind(path: PathLike) -> str:
    """``"ros1"`` for a ``.bag`` file, ``"ros2"`` for a directory or a ``.mcap`` / ``.db3`` file.

    Raises
    ------
    PoseFileError
        If the path does not exist or is none of these.
    """
    p = Path(path)
    if not os.path.lexists(p):
        raise PoseFileError(path, None, "no such file or directory")
    if p.is_dir():
        return "ros2"
    suffix = p.suffix.lower()
    if suffix == ".bag":
        return "ros1"
    if suffix in (".mcap", ".db3"):
        return "ros2"
    raise PoseFileError(
        path, None, "not a ROS bag: expected a ROS 1 .bag file, a ROS 2 bag directory, or a .mcap or .db3 file"
    )


class Bag:
    """An open bag: its kind, recording span and connections, and its raw messages.

    Made by :func:`open_bag`.  Times are nanoseconds since the Unix epoch, on the
    recorder's clock (when each message was recorded, not its header stamp).
    """

    def __init__(self, path: PathLike, kind: str, reader: Any) -> None:
        self.path = os.fspath(path)
        self.kind = kind
        self._reader = reader
        with self._translated():
            self.start_ns = int(reader.start_time) if reader.message_count else 0
            self.end_ns = int(reader.end_time) if reader.message_count else 0
            self.message_count = int(reader.message_count)
            self.storage = self._storage()
            self.connections = [self._connection(c) for c in reader.connections]

    def _storage(self) -> str:
        if self.kind == "ros1":
            return "ROS 1 bag"
        p = Path(self.path)
        files = [f for f in p.iterdir()] if p.is_dir() else [p]
        names = sorted({_STORAGES[f.suffix.lower()] for f in files if f.suffix.lower() in _STORAGES})
        return f"ROS 2 bag ({', '.join(names) or 'unknown storage'})"

    def _connection(self, c: Any) -> BagConnection:
        wire = "ros1" if self.kind == "ros1" else str(getattr(c.ext, "serialization_format", "cdr"))
        return BagConnection(int(c.id), str(c.topic), _msgtype(str(c.msgtype)), int(c.msgcount), wire, c)

    def error(self, problem: str) -> PoseFileError:
        """A PoseFileError about this bag."""
        return PoseFileError(self.path, None, problem)

    @contextmanager
    def _translated(self) -> Iterator[None]:
        try:
            yield
        except DualQuatError:
            raise
        except Exception as exc:
            raise _read_error(self.path, self.kind, exc) from exc

    def messages(
        self, connections: Sequence[BagConnection], start_ns: int | None = None, stop_ns: int | None = None
    ) -> Iterator[tuple[int, int, bytes]]:
        """``(connection id, record time ns, raw bytes)`` of the messages on `connections`, in record-time order.

        Only messages recorded at or after `start_ns` and before `stop_ns` (None: no bound).
        """
        if not connections:
            return
        with self._translated():
            it = self._reader.messages(connections=[c.handle for c in connections], start=start_ns, stop=stop_ns)
        while True:
            try:
                conn, t, data = next(it)
            except StopIteration:
                return
            except Exception as exc:
                raise _read_error(self.path, self.kind, exc) from exc
            yield conn.id, t, data


def _read_error(path: str, kind: str, exc: BaseException) -> PoseFileError:
    what = "ROS 1 bag" if kind == "ros1" else "ROS 2 bag"
    detail = " ".join(str(exc).split()) or type(exc).__name__
    return PoseFileError(path, None, f"cannot read the {what}: {detail.rstrip('.')}")


@contextmanager
def open_bag(path: PathLike) -> Iterator[Bag]:
    """Open one bag (see :func:`bag_kind`) for reading.

    Raises
    ------
    DualQuatError
        If rosbags is not installed.
    PoseFileError
        If the path is not a bag or rosbags cannot open it (corrupt, unindexed, ...).
    """
    kind = bag_kind(path)
    rosbag1, rosbag2 = import_rosbags()
    module = rosbag1 if kind == "ros1" else rosbag2
    try:
        reader = module.Reader(Path(path))
        reader.open()
    except Exception as exc:
        raise _read_error(os.fspath(path), kind, exc) from exc
    try:
        yield Bag(path, kind, reader)
    finally:
        with suppress(Exception):  # a reader that failed half-way may not close cleanly
            reader.close()


@contextmanager
def open_bags(paths: Sequence[PathLike]) -> Iterator[list[Bag]]:
    """Open several bags together (see :func:`open_bag`); all are closed at the end."""
    with ExitStack() as stack:
        yield [stack.enter_context(open_bag(p)) for p in paths]
