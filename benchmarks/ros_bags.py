"""Reading large ROS bags: time and peak memory of dualquat.io.ros on 10^6 tf messages, next to rosbags' own decoding.

The bag (written in a temporary folder, deleted afterwards) is a calibration recording
of the usual shape: ``/tf`` from a robot_state_publisher at 500 Hz, each message a
``tf2_msgs/msg/TFMessage`` with the 6 moving links of a UR-style arm (about 620 bytes),
a marker tracker's ``geometry_msgs/msg/PoseStamped`` on ``/aruco_single/pose`` at 30 Hz,
and ``/tf_static`` with the camera mount.  10^6 ``/tf`` messages are 33 minutes of
recording and about 0.7 GB.  The messages are rosbags' own serialization of one template
message per topic with the numbers patched in (found by their sentinel values), so they
are byte for byte what rosbags writes; the first messages are checked against rosbags'
serializer.

Each measurement runs in a fresh interpreter, which reports its wall time, its CPU time
(user + system: on a shared machine the steadier number) and its peak resident memory
(``VmHWM`` of ``/proc/self/status``, which starts afresh at ``exec``, unlike
``ru_maxrss``, which keeps the forking parent's); the table gives medians over
``--runs`` runs, and the memory above that of an interpreter that has only imported
dualquat.io.ros, rosbags and numpy:

- ``bag-info``: :func:`dualquat.io.ros.bag_info`, every message decoded, only counts and
  spans kept (its memory should not grow with the bag);
- ``read_tf``: :func:`dualquat.io.ros.read_tf`, the tf buffer, which keeps every
  transform's numbers (9 float64 = 72 bytes per transform; 6 per /tf message);
- ``streams``: :func:`dualquat.io.ros.read_streams`, the robot and camera streams
  composed from it (``T_base_tool`` over the 6 links, ``T_camera_target``);
- peer, on the first ``--peer-messages`` /tf messages only: rosbags' ``AnyReader`` with
  its ``deserialize`` and the 6 transforms' numbers read out of the message objects,
  against ``bag-info`` on the same messages (a bag of that size).

    python benchmarks/ros_bags.py                       # 10^5 and 10^6 messages, all formats, 3 runs
    python benchmarks/ros_bags.py --quick               # 10^5 messages, 1 run
    python benchmarks/ros_bags.py --sizes 1000000 --formats mcap --runs 5

Target (printed, never asserted): 10^6 tf messages read in under 30 s, with memory that
does not grow with the number of messages beyond what is kept.  Exits 0.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shutil
import statistics
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from _env import source_state, version

HERE = Path(__file__).resolve()
LINKS = ["base_link", "shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "wrist_3_link"]
OPTICAL, TARGET_TOPIC = "camera_color_optical_frame", "/aruco_single/pose"
ROBOT_HZ, CAMERA_HZ = 500.0, 30.0
START_NS = 1_700_000_000 * 10**9
FORMATS = ("ros1", "mcap", "sqlite3")
TF, POSE = "tf2_msgs/msg/TFMessage", "geometry_msgs/msg/PoseStamped"
CHUNK = 50_000


# -- writing the bag -----------------------------------------------------------------------


def _stores(kind: str) -> Any:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    if kind == "ros1":
        store = get_typestore(Stores.ROS1_NOETIC)
        store.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", TF))
        return store
    return get_typestore(Stores.ROS2_HUMBLE)


class Template:
    """One serialized message with the byte offsets of its stamps and numbers, to patch many copies at once."""

    def __init__(self, store: Any, kind: str, msgtype: str, n: int) -> None:
        t = store.types
        extra = {"seq": 0} if kind == "ros1" else {}

        def header(frame: str, k: int) -> Any:
            stamp = t["builtin_interfaces/msg/Time"](sec=0x51000000 + k, nanosec=0x52000000 + k)
            return t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame, **extra)

        def sentinel(k: int, j: int) -> float:
            return 1000.0 + 16.0 * k + j + 0.0625  # exact in binary, distinct per field

        V, Q = t["geometry_msgs/msg/Vector3"], t["geometry_msgs/msg/Quaternion"]
        if msgtype == TF:
            msg = t[TF](
                transforms=[
                    t["geometry_msgs/msg/TransformStamped"](
                        header=header(LINKS[k], k),
                        child_frame_id=LINKS[k + 1],
                        transform=t["geometry_msgs/msg/Transform"](
                            translation=V(x=sentinel(k, 0), y=sentinel(k, 1), z=sentinel(k, 2)),
                            rotation=Q(x=sentinel(k, 3), y=sentinel(k, 4), z=sentinel(k, 5), w=sentinel(k, 6)),
                        ),
                    )
                    for k in range(n)
                ]
            )
        else:
            P = t["geometry_msgs/msg/Point"]
            pose = t["geometry_msgs/msg/Pose"](
                position=P(x=sentinel(0, 0), y=sentinel(0, 1), z=sentinel(0, 2)),
                orientation=Q(x=sentinel(0, 3), y=sentinel(0, 4), z=sentinel(0, 5), w=sentinel(0, 6)),
            )
            msg = t[POSE](header=header(OPTICAL, 0), pose=pose)
        self.store, self.kind, self.msgtype, self.n = store, kind, msgtype, n
        self.raw = bytes(store.serialize_ros1(msg, msgtype) if kind == "ros1" else store.serialize_cdr(msg, msgtype))

        def find(packed: bytes) -> int:
            at = self.raw.find(packed)
            assert at >= 0 and self.raw.find(packed, at + 1) < 0, "sentinel not found exactly once"
            return at

        self.sec = [find(struct.pack("<I", 0x51000000 + k)) for k in range(n)]
        self.nsec = [find(struct.pack("<I", 0x52000000 + k)) for k in range(n)]
        self.values = [find(struct.pack("<d", sentinel(k, 0))) for k in range(n)]  # 7 float64 from there
        for k in range(n):
            assert all(find(struct.pack("<d", sentinel(k, j))) == self.values[k] + 8 * j for j in range(7))

    def messages(self, stamps_ns: np.ndarray, values: np.ndarray) -> np.ndarray:
        """``(M, L)`` bytes of M messages: the template with stamps ``(M,)`` and values ``(M, n, 7)`` patched in."""
        out = np.tile(np.frombuffer(self.raw, dtype=np.uint8), (len(stamps_ns), 1))
        sec, nsec = np.divmod(stamps_ns, 10**9)
        for k in range(self.n):
            out[:, self.sec[k] : self.sec[k] + 4] = sec.astype("<u4").view(np.uint8).reshape(-1, 4)
            out[:, self.nsec[k] : self.nsec[k] + 4] = nsec.astype("<u4").view(np.uint8).reshape(-1, 4)
            v = np.ascontiguousarray(values[:, k, :], dtype="<f8").view(np.uint8).reshape(-1, 56)
            out[:, self.values[k] : self.values[k] + 56] = v
        return out


def _robot_values(t: np.ndarray) -> np.ndarray:
    """``(M, 6, 7)``: each link turns about its z axis with its own slow sine; fixed offsets."""
    angle = 0.8 * np.sin(0.3 * t[:, None] * np.arange(1, 7) + np.arange(6))
    out = np.zeros((len(t), 6, 7))
    out[:, :, 2] = 0.15
    out[:, :, 5] = np.sin(angle / 2)
    out[:, :, 6] = np.cos(angle / 2)
    return out


def _camera_values(t: np.ndarray) -> np.ndarray:
    out = np.zeros((len(t), 1, 7))
    out[:, 0, 0] = 0.1 * np.sin(0.2 * t)
    out[:, 0, 2] = 0.8
    out[:, 0, 3] = np.sin(0.1 * np.cos(0.3 * t))
    out[:, 0, 6] = np.cos(0.1 * np.cos(0.3 * t))
    return out


def _check_against_rosbags(tpl: Template, stamps: np.ndarray, values: np.ndarray) -> None:
    """The patched bytes must be what rosbags serializes for the same numbers (first two messages)."""
    rows = tpl.messages(stamps[:2], values[:2])
    for i in range(2):
        msg = (tpl.store.deserialize_ros1 if tpl.kind == "ros1" else tpl.store.deserialize_cdr)(
            rows[i].tobytes(), tpl.msgtype
        )
        if tpl.msgtype == TF:
            got = [[*(getattr(tr.transform.translation, a) for a in "xyz")] for tr in msg.transforms]
            got_q = [[*(getattr(tr.transform.rotation, a) for a in "xyzw")] for tr in msg.transforms]
            stamp = msg.transforms[0].header.stamp
        else:
            got = [[getattr(msg.pose.position, a) for a in "xyz"]]
            got_q = [[getattr(msg.pose.orientation, a) for a in "xyzw"]]
            stamp = msg.header.stamp
        assert np.array_equal(np.hstack([got, got_q]), values[i]), "patched numbers differ from rosbags' reading"
        assert stamp.sec * 10**9 + stamp.nanosec == stamps[i]
        again = (
            tpl.store.serialize_ros1(msg, tpl.msgtype)
            if tpl.kind == "ros1"
            else tpl.store.serialize_cdr(msg, tpl.msgtype)
        )
        assert bytes(again) == rows[i].tobytes(), "patched bytes differ from rosbags' serialization"


def write_bag(path: Path, kind: str, n_messages: int) -> None:
    """The benchmark bag with `n_messages` /tf messages (see the module docstring)."""
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2

    store = _stores(kind)
    tf_tpl, pose_tpl = Template(store, kind, TF, 6), Template(store, kind, POSE, 1)
    if kind == "ros1":
        writer: Any = Writer1(path)
    else:
        plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
        writer = Writer2(path, version=9, storage_plugin=plugin)
    robot_ns = START_NS + np.round(np.arange(n_messages) * (1e9 / ROBOT_HZ)).astype(np.int64)
    span = (robot_ns[-1] - START_NS) / 1e9
    camera_ns = START_NS + np.round(np.arange(int(span * CAMERA_HZ) + 1) * (1e9 / CAMERA_HZ)).astype(np.int64)
    _check_against_rosbags(tf_tpl, robot_ns, _robot_values((robot_ns[:2] - START_NS) / 1e9))
    _check_against_rosbags(pose_tpl, camera_ns, _camera_values((camera_ns[:2] - START_NS) / 1e9))
    with writer:
        conns = {
            topic: writer.add_connection(topic, msgtype, typestore=store)
            for topic, msgtype in (("/tf_static", TF), ("/tf", TF), (TARGET_TOPIC, POSE))
        }
        writer.write(conns["/tf_static"], START_NS - 10**6, _static_message(store, kind))
        for lo in range(0, n_messages, CHUNK):
            r_ns = robot_ns[lo : lo + CHUNK]
            end = robot_ns[lo + CHUNK] if lo + CHUNK < n_messages else r_ns[-1] + 1
            c_ns = camera_ns[(camera_ns >= r_ns[0]) & (camera_ns < end)]
            r_raw = tf_tpl.messages(r_ns, _robot_values((r_ns - START_NS) / 1e9))
            c_raw = pose_tpl.messages(c_ns, _camera_values((c_ns - START_NS) / 1e9))
            log = np.concatenate([r_ns + 200_000, c_ns + 5_000_000])
            which = np.concatenate([np.zeros(len(r_ns), dtype=np.int8), np.ones(len(c_ns), dtype=np.int8)])
            index = np.concatenate([np.arange(len(r_ns)), np.arange(len(c_ns))])
            for i in np.argsort(log, kind="stable"):
                if which[i]:
                    writer.write(conns[TARGET_TOPIC], int(log[i]), c_raw[index[i]].tobytes())
                else:
                    writer.write(conns["/tf"], int(log[i]), r_raw[index[i]].tobytes())


def _static_message(store: Any, kind: str) -> bytes:
    t = store.types
    extra = {"seq": 0} if kind == "ros1" else {}
    header = t["std_msgs/msg/Header"](
        stamp=t["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="camera_link", **extra
    )
    tr = t["geometry_msgs/msg/Transform"](
        translation=t["geometry_msgs/msg/Vector3"](x=0.05, y=0.0, z=0.02),
        rotation=t["geometry_msgs/msg/Quaternion"](x=-0.5, y=0.5, z=-0.5, w=0.5),
    )
    msg = t[TF](
        transforms=[t["geometry_msgs/msg/TransformStamped"](header=header, child_frame_id=OPTICAL, transform=tr)]
    )
    return bytes(store.serialize_ros1(msg, TF) if kind == "ros1" else store.serialize_cdr(msg, TF))


# -- measuring, each in a fresh interpreter ---------------------------------------------------


def _child(op: str, path: str, limit: int) -> dict[str, float]:
    """Run one measurement here (a child process): its wall and CPU seconds, peak RSS in MB, and what it found."""
    import rosbags  # noqa: F401  (part of the baseline)

    from dualquat.io import ros

    found: dict[str, float] = {}
    before = resource.getrusage(resource.RUSAGE_SELF)
    start = time.perf_counter()
    if op == "bag-info":
        info = ros.bag_info(path)
        found["transforms"] = float(sum(e.count for e in info.edges if not e.static))
    elif op == "read_tf":
        buf = ros.read_tf(path)
        found["transforms"] = float(sum(e.count for e in buf.edges() if not e.static))
    elif op == "streams":
        s = ros.read_streams(path, ("base_link", "wrist_3_link"), ("camera_link", TARGET_TOPIC))
        found["robot samples"] = float(len(s.robot))
    elif op == "peer-rosbags":
        found["transforms"] = float(_rosbags_decode(path, limit))
    elif op == "peer-dualquat":
        found["transforms"] = float(_dualquat_decode(path, limit))
    elif op != "baseline":
        raise SystemExit(f"unknown measurement {op!r}")
    seconds = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_SELF)
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime
    return {"seconds": seconds, "cpu": cpu, "rss_mb": _peak_mb(), **found}


def _peak_mb() -> float:
    """Peak resident memory of this process, MB (``VmHWM``; ``ru_maxrss`` where /proc is missing)."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # kB on Linux


def _rosbags_decode(path: str, limit: int) -> int:
    """rosbags' way: AnyReader, deserialize, read the numbers out of the message objects."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    n = 0
    with AnyReader([Path(path)], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        conns = [c for c in reader.connections if c.topic == "/tf"]
        for i, (conn, _, raw) in enumerate(reader.messages(connections=conns)):
            if i >= limit:
                break
            msg = reader.deserialize(raw, conn.msgtype)
            for tr in msg.transforms:  # type: ignore[attr-defined]
                s, v, q = tr.header.stamp, tr.transform.translation, tr.transform.rotation
                _ = (s.sec, s.nanosec, tr.header.frame_id, tr.child_frame_id, v.x, v.y, v.z, q.x, q.y, q.z, q.w)
                n += 1
    return n


def _dualquat_decode(path: str, limit: int) -> int:
    """dualquat's decoder on the same messages (rosbags' container reader underneath, as in bag-info)."""
    from dualquat.io.ros._rosbags import open_bag
    from dualquat.io.ros._wire import MessageDecoder

    n = 0
    with open_bag(path) as bag:
        (conn,) = [c for c in bag.connections if c.topic == "/tf"]
        decoder = MessageDecoder(conn.wire, conn.msgtype, conn.topic)
        for i, (_, _, raw) in enumerate(bag.messages([conn])):
            if i >= limit:
                break
            decoder.decode(raw)
        for _, block in decoder.blocks():
            n += block.shape[0] * block.shape[1]
    return n


def measure(op: str, path: Path | None, runs: int, limit: int = 0) -> list[dict[str, float]]:
    out = []
    for _ in range(runs):
        proc = subprocess.run(
            [sys.executable, str(HERE), "--child", op, str(path or ""), "--limit", str(limit)],
            capture_output=True,
            text=True,
            check=False,
        )
        if proc.returncode != 0:
            raise SystemExit(f"{op} on {path} failed:\n{proc.stderr}")
        out.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    return out


def _size(path: Path) -> int:
    return path.stat().st_size if path.is_file() else sum(f.stat().st_size for f in path.rglob("*") if f.is_file())


def _median(runs: list[dict[str, float]], key: str) -> float:
    return statistics.median(r[key] for r in runs)


def _bags(tmp: Path, sizes: list[int], formats: list[str]) -> Iterator[tuple[int, str, Path, float]]:
    for n in sizes:
        for kind in formats:
            path = tmp / (f"bench_{n}.bag" if kind == "ros1" else f"bench_{n}_{kind}")
            start = time.perf_counter()
            write_bag(path, kind, n)
            yield n, kind, path, time.perf_counter() - start
            shutil.rmtree(path) if path.is_dir() else path.unlink()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", default="100000,1000000", help="numbers of /tf messages, comma separated")
    p.add_argument("--formats", default=",".join(FORMATS), help=f"bag formats, from {', '.join(FORMATS)}")
    p.add_argument("--runs", type=int, default=3, help="runs per measurement (median reported)")
    p.add_argument("--peer-messages", type=int, default=100_000, help="/tf messages of the rosbags comparison")
    p.add_argument("--tmp", help="folder for the bags (default: the system's temporary folder)")
    p.add_argument("--quick", action="store_true", help="10^5 messages, one run")
    p.add_argument("--child", nargs=2, metavar=("OP", "PATH"), help=argparse.SUPPRESS)
    p.add_argument("--limit", type=int, default=0, help=argparse.SUPPRESS)
    args = p.parse_args()
    if args.child:
        print(json.dumps(_child(args.child[0], args.child[1], args.limit)))
        return
    sizes = [100_000] if args.quick else [int(s) for s in args.sizes.split(",")]
    runs = 1 if args.quick else args.runs
    formats = [f for f in args.formats.split(",") if f]
    print(f"# ROS bag reading -- dualquat {version('dualquat')} ({source_state()}), rosbags {version('rosbags')}")
    print(f"# numpy {np.__version__}, Python {platform.python_version()}, {platform.machine()}, {os.cpu_count()} CPUs")
    print(f"# medians over {runs} run(s), each in a fresh interpreter; memory = peak RSS above the baseline")
    print(f"# load average at the start: {', '.join(f'{x:.1f}' for x in os.getloadavg())} (wall times grow with it)")
    base = _median(measure("baseline", None, runs), "rss_mb")
    print(f"# baseline (interpreter + numpy + rosbags + dualquat.io.ros): {base:.0f} MB\n")
    header = ["/tf msgs", "format", "bag MB", "write s", "measurement", "wall s", "CPU s", "CPU us/msg", "MB", "kept"]
    rows: list[list[str]] = []
    peers: list[list[str]] = []
    with tempfile.TemporaryDirectory(dir=args.tmp) as tmp:
        for n, kind, path, write_s in _bags(Path(tmp), sizes, formats):
            mb = _size(path) / 1e6
            for op in ("bag-info", "read_tf", "streams"):
                r = measure(op, path, runs)
                s, cpu, rss = _median(r, "seconds"), _median(r, "cpu"), _median(r, "rss_mb") - base
                kept = {
                    "bag-info": "counts",
                    "read_tf": f"{72 * 6 * n / 1e6:.0f} MB rows",
                    "streams": "rows + streams",
                }[op]
                rows.append(
                    [
                        f"{n:,}",
                        kind,
                        f"{mb:.0f}",
                        f"{write_s:.1f}",
                        op,
                        f"{s:.2f}",
                        f"{cpu:.2f}",
                        f"{1e6 * cpu / n:.1f}",
                        f"{rss:.0f}",
                        kept,
                    ]
                )
                print("  ".join(rows[-1]), flush=True)
            if n == min(sizes):
                limit = min(args.peer_messages, n)
                ours = measure("peer-dualquat", path, runs, limit)
                theirs = measure("peer-rosbags", path, runs, limit)
                a, b = _median(ours, "cpu"), _median(theirs, "cpu")
                peers.append([kind, f"{limit:,}", f"{1e6 * a / limit:.1f}", f"{1e6 * b / limit:.1f}", f"{b / a:.1f}x"])
    print()
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    for r in [header, *rows]:
        print("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)))
    print("\n# decoding the /tf messages: dualquat's decoder vs rosbags' deserialize (same container reader)")
    ph = ["format", "/tf msgs", "dualquat CPU us/msg", "rosbags CPU us/msg", "rosbags / dualquat"]
    widths = [max(len(r[i]) for r in [ph, *peers]) for i in range(len(ph))]
    for r in [ph, *peers]:
        print("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)))
    print("\n# target: 10^6 /tf messages read (read_tf) in under 30 s; bag-info memory flat in the bag size")


if __name__ == "__main__":
    main()
