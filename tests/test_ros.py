"""ROS bags: reading them (ROS 1, ROS 2 MCAP and sqlite3), the tf buffer, calibrating from them, bag-info.

Every bag is written here with rosbags' own writers and serializers (which the reader
does not use: it decodes the bytes itself), from the stream simulator's streams, so the
truth is known: a robot chain of 6 time-stamped links under a static ``world ->
base_link``, a static camera mount ``camera_link -> camera_color_optical_frame``, the
target on ``/tf`` (or as a PoseStamped or TransformStamped topic), noise, a clock offset
between robot and camera, and a stretch of camera messages dropped.  The same streams
written as CSV files give the reference: a bag must calibrate like its CSV files, to
rounding.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rosbags")

from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from dualquat import quaternion as quat
from dualquat._rigid import invert_rigid
from dualquat.cli import main
from dualquat.errors import DualQuatError, PoseFileError
from dualquat.handeye.streams import calibrate_streams, interpolate_series, simulate_streams
from dualquat.io import PoseSeries, read_csv, write_csv
from dualquat.io.ros import bag_info, read_streams, read_tf
from dualquat.io.ros._wire import MAX_SHAPES, MessageDecoder, WireError, decode_message

BASE_NS = 1_700_000_000 * 10**9
ROBOT_CHAIN = ["base_link", "shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link", "tool0"]
OPTICAL = "camera_color_optical_frame"
TF, TF_STATIC = "tf2_msgs/msg/TFMessage", "/tf_static"
KINDS = ("ros1", "mcap", "sqlite3")


# -- writing bags with rosbags -----------------------------------------------------------


def _typestore(kind: str) -> Any:
    if kind == "ros1":
        store = get_typestore(Stores.ROS1_NOETIC)  # has no tf2_msgs: registered from its definition
        msg = "geometry_msgs/TransformStamped[] transforms"
        store.register({**get_types_from_msg(msg, TF), **get_types_from_msg(msg, "tf/msg/tfMessage")})
        return store
    return get_typestore(Stores.ROS2_HUMBLE)


def _rotation(T: np.ndarray) -> tuple[float, float, float, float]:
    w, x, y, z = (float(v) for v in quat.from_matrix(T[:3, :3]))
    return x, y, z, w


class BagWriter:
    """Messages (as rosbags objects) written to a ROS 1 bag or a ROS 2 bag (MCAP or sqlite3)."""

    def __init__(self, path: Path, kind: str) -> None:
        self.path, self.kind = path, kind
        self.store = _typestore(kind)
        self.types = self.store.types
        if kind == "ros1":
            self.writer: Any = Writer1(path)
        else:
            plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
            self.writer = Writer2(path, version=9, storage_plugin=plugin)
        self.connections: dict[str, Any] = {}
        self.seq = 0

    def __enter__(self) -> BagWriter:
        self.writer.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.writer.close()

    def header(self, frame: str, stamp_ns: int) -> Any:
        sec, nsec = divmod(int(stamp_ns), 10**9)
        kw = {"seq": self.seq} if self.kind == "ros1" else {}
        self.seq += 1
        stamp = self.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nsec)
        return self.types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame, **kw)

    def transform_stamped(self, parent: str, child: str, stamp_ns: int, T: np.ndarray) -> Any:
        t = self.types
        x, y, z, w = _rotation(T)
        tr = t["geometry_msgs/msg/Transform"](
            translation=t["geometry_msgs/msg/Vector3"](x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
            rotation=t["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
        )
        return t["geometry_msgs/msg/TransformStamped"](
            header=self.header(parent, stamp_ns), child_frame_id=child, transform=tr
        )

    def pose_stamped(self, frame: str, stamp_ns: int, T: np.ndarray) -> Any:
        t = self.types
        x, y, z, w = _rotation(T)
        pose = t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=float(T[0, 3]), y=float(T[1, 3]), z=float(T[2, 3])),
            orientation=t["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
        )
        return t["geometry_msgs/msg/PoseStamped"](header=self.header(frame, stamp_ns), pose=pose)

    def tf_message(self, transforms: list[Any], msgtype: str = TF) -> Any:
        return self.types[msgtype](transforms=transforms)

    def write(self, topic: str, msgtype: str, log_ns: int, message: Any) -> None:
        conn = self.connections.get(topic)
        if conn is None:
            conn = self.connections[topic] = self.writer.add_connection(topic, msgtype, typestore=self.store)
        if self.kind == "ros1":
            raw = self.store.serialize_ros1(message, msgtype)
        else:
            raw = self.store.serialize_cdr(message, msgtype)
        self.writer.write(conn, int(log_ns), bytes(raw))


# -- a calibration recording -------------------------------------------------------------


@dataclass
class Scene:
    """Streams of a calibration recording, as the bag holds them and as CSV files would."""

    sim: Any
    robot_ns: np.ndarray  # header stamps, message order
    robot: np.ndarray  # T_base_tool per message
    camera_ns: np.ndarray
    camera: np.ndarray  # T_camera_target per message
    W: np.ndarray  # static world -> base_link
    S: np.ndarray  # static camera_link -> optical frame
    setup: str


def _pose(rotvec: Any, t: Any) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = quat.as_matrix(quat.from_rotvec(np.asarray(rotvec, dtype=float)))
    T[:3, 3] = t
    return T


def make_scene(
    setup: str = "eye-in-hand", *, seed: int = 4, time_offset: float = 0.04, duration: float = 20.0
) -> Scene:
    sim = simulate_streams(
        setup, duration=duration, robot_rate=200.0, camera_rate=20.0, time_offset=time_offset, seed=seed, pad=0.5
    )
    assert sim.robot.times is not None and sim.camera.times is not None
    keep = ~((sim.camera.times > 9.0) & (sim.camera.times < 12.0))  # the tracker lost the target for 3 s
    return Scene(
        sim=sim,
        robot_ns=BASE_NS + np.round(sim.robot.times * 1e9).astype(np.int64),
        robot=np.array(sim.robot.poses),
        camera_ns=BASE_NS + np.round(sim.camera.times[keep] * 1e9).astype(np.int64),
        camera=np.array(sim.camera.poses[keep]),
        W=_pose([0.0, 0.0, 0.3], [1.0, -0.5, 0.8]),
        S=_pose([-np.pi / 2, 0.0, -np.pi / 2], [0.02, 0.015, 0.0]),
        setup=setup,
    )


def robot_links(scene: Scene) -> list[np.ndarray]:
    """Six link transforms per robot message whose product is T_base_tool: five moving joints and the rest."""
    rng = np.random.default_rng(11)
    t = (scene.robot_ns - BASE_NS) / 1e9
    links, product = [], np.broadcast_to(np.eye(4), (len(t), 4, 4))
    for _ in range(5):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = rng.uniform(0.3, 1.2) * np.sin(rng.uniform(0.2, 0.6) * t + rng.uniform(0, 6))
        L = np.zeros((len(t), 4, 4))
        L[:, :3, :3] = quat.as_matrix(quat.from_rotvec(angle[:, None] * axis))
        L[:, :3, 3] = rng.normal(0.0, 0.2, 3)
        L[:, 3, 3] = 1.0
        links.append(L)
        product = product @ L
    links.append(invert_rigid(product) @ scene.robot)
    return links


def write_scene(
    path: Path,
    kind: str,
    scene: Scene,
    *,
    target: str = "tf",
    skip_link: int | None = None,
    robot_type: str = TF,
) -> Path:
    """The recording as a bag: /tf_static, the robot chain on /tf, the target as `target` says.

    target: "tf" (optical -> marker on /tf), "pose" (PoseStamped on /aruco_single/pose),
    "transform" (TransformStamped on /aruco_single/transform).
    """
    links = robot_links(scene)
    messages: list[tuple[int, int, str, str, Any]] = []
    with BagWriter(path, kind) as w:
        static = [
            w.transform_stamped("world", "base_link", 0, scene.W),
            w.transform_stamped("camera_link", OPTICAL, 0, scene.S),
        ]
        first = int(min(scene.robot_ns.min(), scene.camera_ns.min()))
        messages.append((first - 2 * 10**9, 0, TF_STATIC, TF, w.tf_message(static)))
        for i, ns in enumerate(scene.robot_ns):
            tfs = [
                w.transform_stamped(ROBOT_CHAIN[k], ROBOT_CHAIN[k + 1], int(ns), links[k][i])
                for k in range(6)
                if k != skip_link
            ]
            messages.append((int(ns) + 10**6, len(messages), "/tf", robot_type, w.tf_message(tfs, robot_type)))
        D = invert_rigid(scene.S) @ scene.camera  # optical -> marker
        for i, ns in enumerate(scene.camera_ns):
            log = int(ns) + 3 * 10**6
            if target == "tf":
                msg = w.tf_message([w.transform_stamped(OPTICAL, "marker", int(ns), D[i])])
                messages.append((log, len(messages), "/tf", TF, msg))
            elif target == "pose":
                msg = w.pose_stamped(OPTICAL, int(ns), D[i])
                messages.append((log, len(messages), "/aruco_single/pose", "geometry_msgs/msg/PoseStamped", msg))
            else:
                msg = w.transform_stamped(OPTICAL, "marker", int(ns), D[i])
                topic, msgtype = "/aruco_single/transform", "geometry_msgs/msg/TransformStamped"
                messages.append((log, len(messages), topic, msgtype, msg))
        for log, _, topic, msgtype, msg in sorted(messages, key=lambda m: (m[0], m[1])):
            w.write(topic, msgtype, log, msg)
    return path


def bag_path(tmp: Path, kind: str, name: str = "calib") -> Path:
    return tmp / (f"{name}.bag" if kind == "ros1" else f"{name}_{kind}")


def csv_streams(tmp: Path, scene: Scene, epoch_ns: int) -> tuple[Path, Path]:
    """The same streams as CSV files with a time column, seconds from the recording start."""
    robot, camera = tmp / "robot.csv", tmp / "camera.csv"
    write_csv(robot, PoseSeries(scene.robot, (scene.robot_ns - epoch_ns) / 1e9))
    write_csv(camera, PoseSeries(scene.camera, (scene.camera_ns - epoch_ns) / 1e9))
    return robot, camera


@pytest.fixture(scope="module")
def scene() -> Scene:
    return make_scene()


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory, scene: Scene) -> dict[str, Path]:
    tmp = tmp_path_factory.mktemp("bags")
    return {kind: write_scene(bag_path(tmp, kind), kind, scene) for kind in KINDS}


def _sorted_unique(ns: np.ndarray, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    order = np.argsort(ns, kind="stable")
    keep = np.concatenate([[True], np.diff(ns[order]) > 0])
    return ns[order][keep], poses[order][keep]


# -- reading -----------------------------------------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_streams_from_every_bag_format_are_the_recorded_poses(bags: dict[str, Path], scene: Scene, kind: str) -> None:
    streams = read_streams(bags[kind], ("base_link", "tool0"), ("camera_link", "marker"))
    epoch = streams.buffer.epoch_ns
    assert epoch == int(min(scene.robot_ns.min(), scene.camera_ns.min())) - 2 * 10**9  # the first record time
    ns, poses = _sorted_unique(scene.robot_ns, scene.robot)
    np.testing.assert_array_equal(streams.robot.times, (ns - epoch) / 1e9)
    np.testing.assert_allclose(streams.robot.poses, poses, rtol=0, atol=2e-14)
    np.testing.assert_array_equal(streams.camera.times, (scene.camera_ns - epoch) / 1e9)
    np.testing.assert_allclose(streams.camera.poses, scene.camera, rtol=0, atol=1e-14)
    assert streams.robot.format == "ros-bag" and streams.robot.unit == "m"
    assert streams.robot.source == str(bags[kind])


def test_ros2_single_storage_files_read_like_their_directory(bags: dict[str, Path]) -> None:
    ref = read_tf(bags["mcap"])
    for kind, suffix in (("mcap", ".mcap"), ("sqlite3", ".db3")):
        (single,) = bags[kind].glob(f"*{suffix}")
        buf = read_tf(single)
        assert buf.frames == ref.frames
        np.testing.assert_array_equal(
            buf.edge_series("base_link", "shoulder_link").poses, ref.edge_series("base_link", "shoulder_link").poses
        )


def test_tf_buffer_frames_edges_and_chains(bags: dict[str, Path], scene: Scene) -> None:
    buf = read_tf(bags["ros1"])
    assert buf.frames == tuple(sorted({*ROBOT_CHAIN, "world", "camera_link", OPTICAL, "marker"}))
    edges = {(e.parent, e.child): e for e in buf.edges()}
    assert edges[("world", "base_link")].static and edges[("camera_link", OPTICAL)].static
    e = edges[("base_link", "shoulder_link")]
    assert not e.static and e.topics == ("/tf",) and e.count == len(scene.robot_ns)
    assert e.rate == pytest.approx(200.0, rel=0.01)
    assert edges[(OPTICAL, "marker")].count == len(scene.camera_ns)
    # multi-hop through a static edge: world -> base_link -> ... -> tool0
    assert buf.describe("world", "tool0") == "world -> " + " -> ".join(ROBOT_CHAIN) + " (6 time-stamped, 1 static)"
    np.testing.assert_allclose(buf.static_transform("world", "base_link"), scene.W, atol=1e-15)
    world = buf.stream("world", "tool0")
    robot = buf.stream("base_link", "tool0")
    np.testing.assert_allclose(world.poses, scene.W @ robot.poses, atol=1e-14)
    # the other way up the tree: the inverse
    np.testing.assert_allclose(buf.stream("tool0", "world").poses, invert_rigid(world.poses), atol=1e-14)
    # a part of the chain, upwards
    up = buf.stream("wrist_2_link", "shoulder_link")
    np.testing.assert_allclose(up.poses, invert_rigid(buf.stream("shoulder_link", "wrist_2_link").poses), atol=1e-14)


def test_chain_through_a_common_ancestor(tmp_path: Path) -> None:
    # a -> b and a -> c, time-stamped at different rates: T_b_c = T_a_b^-1 T_a_c at the union of their stamps
    ns_ab = BASE_NS + np.arange(0, 21) * 100_000_000  # 0 .. 2 s every 0.1 s
    ns_ac = BASE_NS + 50_000_000 + np.arange(0, 13) * 150_000_000  # 0.05 .. 1.85 s every 0.15 s
    path = tmp_path / "tree.bag"
    with BagWriter(path, "ros1") as w:
        msgs = [(int(ns), "a", "b", _pose([0.3 * k, 0.1, 0.0], [0.1 * k, 0.0, 0.2])) for k, ns in enumerate(ns_ab)]
        msgs += [
            (int(ns), "a", "c", _pose([0.0, -0.2 * k, 0.1], [0.1, 0.01 * k * k, 0.0])) for k, ns in enumerate(ns_ac)
        ]
        for ns, p, c, T in sorted(msgs, key=lambda m: m[0]):
            w.write("/tf", TF, ns, w.tf_message([w.transform_stamped(p, c, ns, T)]))
    buf = read_tf(path)
    assert buf.epoch_ns == BASE_NS
    assert buf.describe("b", "c") == "b -> a -> c (2 time-stamped, 0 static)"
    s = buf.stream("b", "c")
    # every stamp of either edge where both can be interpolated (never extrapolated)
    union = np.union1d(ns_ab, ns_ac)
    np.testing.assert_array_equal(s.times, (union[(union >= ns_ac[0]) & (union <= ns_ac[-1])] - BASE_NS) / 1e9)
    ab = interpolate_series(buf.edge_series("a", "b"), s.times)
    ac = interpolate_series(buf.edge_series("a", "c"), s.times)
    np.testing.assert_allclose(s.poses, invert_rigid(ab.poses) @ ac.poses, rtol=0, atol=1e-14)
    # at given times, with ScLERP too; a time outside an edge's span is refused, or dropped
    q = np.array([0.3, 1.0, 1.7])
    got = buf.poses("b", "c", q, interpolation="sclerp")
    ab = interpolate_series(buf.edge_series("a", "b"), q, "sclerp")
    ac = interpolate_series(buf.edge_series("a", "c"), q, "sclerp")
    np.testing.assert_allclose(got.poses, invert_rigid(ab.poses) @ ac.poses, rtol=0, atol=1e-14)
    with pytest.raises(
        DualQuatError, match=r"^1 of 2 times lie outside the span \[0\.050000, 1\.850000\] s of the stream `a -> c`"
    ):
        buf.poses("b", "c", [0.01, 1.0])
    dropped, kept = buf.poses("b", "c", [0.01, 1.0], outside="drop")
    np.testing.assert_array_equal(kept, [1])
    np.testing.assert_array_equal(dropped.times, [1.0])


def test_frames_that_do_not_connect_are_named(tmp_path: Path, scene: Scene) -> None:
    path = write_scene(tmp_path / "broken.bag", "ros1", scene, skip_link=3)  # no forearm_link -> wrist_1_link
    frames = "base_link, camera_color_optical_frame, camera_link, forearm_link, marker, shoulder_link, tool0, "
    frames += "upper_arm_link, world, wrist_1_link, wrist_2_link"
    with pytest.raises(
        DualQuatError,
        match=r"^.*broken\.bag: frames 'base_link' and 'tool0' are not connected: 'base_link' is in the tree of "
        rf"'world', 'tool0' in that of 'wrist_1_link'; the bag's frames are: {frames}$",
    ):
        read_streams(path, ("base_link", "tool0"), ("camera_link", "marker"))
    with pytest.raises(
        DualQuatError, match=rf"broken\.bag: frame 'gripper' is not in the bag; its frames are: {frames}$"
    ):
        read_tf(path).path("base_link", "gripper")


def test_pose_stamped_and_transform_stamped_topics(tmp_path: Path, scene: Scene) -> None:
    ref = read_streams(write_scene(tmp_path / "tf", "mcap", scene), ("base_link", "tool0"), ("camera_link", "marker"))
    pose = write_scene(tmp_path / "pose.bag", "ros1", scene, target="pose")
    got = read_streams(pose, ("base_link", "tool0"), ("camera_link", "/aruco_single/pose"))
    assert got.camera_frames == ("camera_link", "aruco_single/pose")
    np.testing.assert_allclose(got.camera.poses, ref.camera.poses, atol=1e-15)
    tr = write_scene(tmp_path / "transform", "sqlite3", scene, target="transform")
    got = read_streams(tr, ("base_link", "tool0"), ("camera_link", "marker"))
    np.testing.assert_allclose(got.camera.poses, ref.camera.poses, atol=1e-15)
    assert {e.topics for e in got.buffer.edges() if e.child == "marker"} == {("/aruco_single/transform",)}


def test_ros1_tf_tfmessage(tmp_path: Path, scene: Scene) -> None:
    path = write_scene(tmp_path / "old.bag", "ros1", scene, robot_type="tf/msg/tfMessage")
    got = read_streams(path, ("base_link", "tool0"), ("camera_link", "marker"))
    _, poses = _sorted_unique(scene.robot_ns, scene.robot)
    np.testing.assert_allclose(got.robot.poses, poses, atol=2e-14)


def test_start_and_end_cut_by_record_time_but_keep_the_static_transforms(bags: dict[str, Path], scene: Scene) -> None:
    full = read_tf(bags["mcap"])
    cut = read_tf(bags["mcap"], start=5.0, end=10.0)
    assert cut.epoch_ns == full.epoch_ns
    s = cut.edge_series("base_link", "shoulder_link")
    log = (scene.robot_ns + 10**6 - full.epoch_ns) / 1e9  # the robot messages' record times
    assert len(s) == np.count_nonzero((log >= 5.0) & (log < 10.0))
    np.testing.assert_allclose(cut.static_transform("camera_link", OPTICAL), scene.S, atol=1e-15)
    with pytest.raises(DualQuatError, match=r"Expected `end` \(1\.0\) to come after `start` \(2\.0\)\."):
        read_tf(bags["mcap"], start=2.0, end=1.0)


def test_several_bags_are_read_together(tmp_path: Path, scene: Scene) -> None:
    # robot and camera recorded by two recorders (a ROS 1 bag and a ROS 2 bag)
    links = robot_links(scene)
    with BagWriter(tmp_path / "robot.bag", "ros1") as w:
        for i, ns in enumerate(scene.robot_ns):
            tfs = [w.transform_stamped(ROBOT_CHAIN[k], ROBOT_CHAIN[k + 1], int(ns), links[k][i]) for k in range(6)]
            w.write("/tf", TF, int(ns), w.tf_message(tfs))
    with BagWriter(tmp_path / "camera", "mcap") as w:
        for i, ns in enumerate(scene.camera_ns):
            w.write(
                "/marker",
                "geometry_msgs/msg/PoseStamped",
                int(ns),
                w.pose_stamped("camera_link", int(ns), scene.camera[i]),
            )
    got = read_streams([tmp_path / "robot.bag", tmp_path / "camera"], ("base_link", "tool0"), ("camera_link", "marker"))
    assert got.buffer.epoch_ns == int(min(scene.robot_ns.min(), scene.camera_ns.min()))
    np.testing.assert_allclose(got.camera.poses, scene.camera, atol=1e-15)
    assert got.robot.source == f"{tmp_path / 'robot.bag'}, {tmp_path / 'camera'}"


# -- calibrating: the same as from CSV files -----------------------------------------------


@pytest.mark.parametrize("kind", KINDS)
def test_calibration_from_a_bag_equals_the_csv_path(
    tmp_path: Path, bags: dict[str, Path], scene: Scene, kind: str
) -> None:
    streams = read_streams(bags[kind], ("base_link", "tool0"), ("camera_link", "marker"))
    robot_csv, camera_csv = csv_streams(tmp_path, scene, streams.buffer.epoch_ns)
    robot, camera = read_csv(robot_csv), read_csv(camera_csv)
    a, _ = calibrate_streams(streams.robot, streams.camera, "eye-in-hand", time_offset=0.04)
    b, _ = calibrate_streams(robot, camera, "eye-in-hand", time_offset=0.04)
    np.testing.assert_allclose(a.X, b.X, rtol=0, atol=1e-12)  # measured: 2.2e-16
    np.testing.assert_allclose(a.Y, b.Y, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(a.inliers, b.inliers)
    # and it is the truth, to the noise
    R = a.X[:3, :3].T @ scene.sim.X[:3, :3]
    assert np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))) < 0.2
    assert np.linalg.norm(a.X[:3, 3] - scene.sim.X[:3, 3]) < 0.005


def test_cli_calibrate_from_a_bag_equals_the_csv_path(
    tmp_path: Path, bags: dict[str, Path], scene: Scene, capsys: Any
) -> None:
    epoch = read_tf(bags["mcap"]).epoch_ns
    robot_csv, camera_csv = csv_streams(tmp_path, scene, epoch)
    args = ["--setup", "eye-in-hand", "--time-offset", "auto"]
    assert main(["calibrate", str(robot_csv), str(camera_csv), *args, "-o", str(tmp_path / "csv.json")]) == 0
    capsys.readouterr()
    bag_args = ["--bag", str(bags["mcap"]), "--robot-frames", "base_link", "tool0"]
    bag_args += ["--camera-frames", "camera_link", "marker"]
    assert (
        main(["calibrate", *bag_args, *args, "-o", str(tmp_path / "bag.json"), "--report", str(tmp_path / "r.html")])
        == 0
    )
    out = capsys.readouterr().out
    assert out.startswith(f"bags: {bags['mcap']}\nrobot: base_link -> shoulder_link -> ")
    assert "camera: camera_link -> camera_color_optical_frame -> marker (1 time-stamped, 1 static): " in out
    csv, bag = (json.loads((tmp_path / n).read_text()) for n in ("csv.json", "bag.json"))
    # the offset search stops within a tolerance: the two differ by rounding carried through it (5e-13 measured)
    np.testing.assert_allclose(bag["X"]["matrix_row_major"], csv["X"]["matrix_row_major"], rtol=0, atol=1e-10)
    assert bag["time_offset"]["seconds"] == pytest.approx(csv["time_offset"]["seconds"], abs=1e-10)
    assert abs(bag["time_offset"]["seconds"] - 0.04) < 0.003
    # the frames are recorded for export
    assert (bag["X"]["parent_frame"], bag["X"]["child_frame"]) == ("tool0", "camera_link")
    assert (bag["Y"]["parent_frame"], bag["Y"]["child_frame"]) == ("base_link", "marker")
    assert "parent_frame" not in csv["X"]
    assert bag["inputs"] == [str(bags["mcap"])]
    assert (tmp_path / "r.html").read_text().startswith("<!DOCTYPE html>")


def test_cli_calibrate_eye_to_hand_with_a_given_offset(tmp_path: Path) -> None:
    scene = make_scene("eye-to-hand", seed=5, time_offset=-0.02, duration=16.0)
    path = write_scene(tmp_path / "eth", "mcap", scene, target="pose")
    out = tmp_path / "r.json"
    args = ["calibrate", "--bag", str(path), "--robot-frames", "world", "tool0"]
    args += ["--camera-frames", "camera_link", "aruco_single/pose", "--setup", "eye-to-hand", "--time-offset", "-0.02"]
    assert main([*args, "-o", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["time_offset"] == {**data["time_offset"], "seconds": -0.02, "sigma_seconds": 0.0}
    # X = T_world_camera here: the robot's base is world (a static edge above base_link)
    X = np.array(data["X"]["matrix_row_major"])
    truth = scene.W @ scene.sim.X
    assert np.linalg.norm(X[:3, 3] - truth[:3, 3]) < 0.01
    assert (data["X"]["parent_frame"], data["X"]["child_frame"]) == ("world", "camera_link")
    assert (data["Y"]["parent_frame"], data["Y"]["child_frame"]) == ("tool0", "aruco_single/pose")


def test_cli_stations_auto(tmp_path: Path, capsys: Any) -> None:
    from dualquat.handeye.streams import simulate_stop_and_go

    sim = simulate_stop_and_go("eye-in-hand", 10, time_offset=0.08, seed=2)
    assert sim.robot.times is not None and sim.camera.times is not None
    scene = Scene(
        sim=sim,
        robot_ns=BASE_NS + np.round(sim.robot.times * 1e9).astype(np.int64),
        robot=np.array(sim.robot.poses),
        camera_ns=BASE_NS + np.round(sim.camera.times * 1e9).astype(np.int64),
        camera=np.array(sim.camera.poses),
        W=np.eye(4),
        S=np.eye(4),
        setup="eye-in-hand",
    )
    path = write_scene(tmp_path / "stops.bag", "ros1", scene)
    out = tmp_path / "r.json"
    args = ["calibrate", "--bag", str(path), "--robot-frames", "base_link", "tool0", "--camera-frames"]
    args += ["camera_link", "marker", "--setup", "eye-in-hand", "--stations", "auto", "-o", str(out)]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert (
        "stations: 10 stations (robot at rest for at least the minimum duration, camera still); "
        "time offset 0 assumed (--time-offset to give or estimate one)\n"
    ) in text
    assert "time offset (camera clock minus robot clock): 0.000 ms (given)" in text
    data = json.loads(out.read_text())
    assert len(data["inliers"]) == 10
    X = np.array(data["X"]["matrix_row_major"])
    assert np.linalg.norm(X[:3, 3] - sim.X[:3, 3]) < 0.002


# -- bag-info ------------------------------------------------------------------------------


def test_bag_info(bags: dict[str, Path], scene: Scene, capsys: Any) -> None:
    info = bag_info(bags["ros1"])
    assert info.frames == read_tf(bags["ros1"]).frames
    topics = {t.topic: t for t in info.topics}
    assert set(topics) == {"/tf", TF_STATIC}
    assert topics["/tf"].count == len(scene.robot_ns) + len(scene.camera_ns)
    assert topics[TF_STATIC].count == 1 and topics["/tf"].msgtype == TF
    edges = {(e.parent, e.child): e for e in info.edges}
    e = edges[("base_link", "shoulder_link")]
    assert e.count == len(scene.robot_ns) and not e.static
    assert e.start == pytest.approx((scene.robot_ns.min() - info.epoch_ns) / 1e9, abs=1e-9)
    assert e.end == pytest.approx((scene.robot_ns.max() - info.epoch_ns) / 1e9, abs=1e-9)
    assert main(["bag-info", str(bags["ros1"])]) == 0
    text = capsys.readouterr().out
    n = len(scene.robot_ns) + len(scene.camera_ns) + 1
    assert text.startswith(f"{bags['ros1']}: ROS 1 bag, {n} messages, recorded from 2023-11-14T22:13:17.500Z for ")
    sec, nsec = divmod(info.epoch_ns, 10**9)
    assert f"\ntimes are seconds from the recording start, {sec}.{nsec:09d} (Unix time)\n" in text
    assert "\n/tf_static  tf2_msgs/msg/TFMessage         1        -  0.000\n" in text
    assert "\ncamera_link -> camera_color_optical_frame  /tf_static   static        -  -\n" in text
    span = f"{e.start:.3f} .. {e.end:.3f}"
    assert f"\nbase_link -> shoulder_link                 /tf            {e.count}    {e.rate:.4g}  {span}\n" in text
    tree = text[text.index("frames (11), each under its parent:\n") :].splitlines()[1:]
    marker = edges[(OPTICAL, "marker")]
    assert tree == [
        "  camera_link",
        "    camera_color_optical_frame  static",
        f"      marker  {marker.rate:.4g} Hz",
        "  world",
        "    base_link  static",
        *(f"{'  ' * (k + 3)}{ROBOT_CHAIN[k + 1]}  {e.rate:.4g} Hz" for k in range(6)),
    ]
    assert main(["bag-info", str(bags["mcap"])]) == 0
    assert f"{bags['mcap']}: ROS 2 bag (mcap), {n} messages" in capsys.readouterr().out
    assert main(["bag-info", str(bags["sqlite3"])]) == 0
    assert f"{bags['sqlite3']}: ROS 2 bag (sqlite3), {n} messages" in capsys.readouterr().out


def test_bag_info_lists_other_topics_without_reading_them(tmp_path: Path) -> None:
    path = tmp_path / "mixed"
    with BagWriter(path, "mcap") as w:
        w.write("/chatter", "std_msgs/msg/String", BASE_NS, w.types["std_msgs/msg/String"](data="hi"))
        w.write("/tf", TF, BASE_NS + 10**9, w.tf_message([w.transform_stamped("a", "b", BASE_NS, np.eye(4))]))
    info = bag_info(path)
    chatter = next(t for t in info.topics if t.topic == "/chatter")
    assert (chatter.read, chatter.count, chatter.note) == (False, 1, "not a tf or pose type: not read")
    assert "/chatter  std_msgs/msg/String" in str(info)
    assert [(e.parent, e.child, e.count) for e in info.edges] == [("a", "b", 1)]
    only_chatter = tmp_path / "chatter"
    with BagWriter(only_chatter, "mcap") as w:
        w.write("/chatter", "std_msgs/msg/String", BASE_NS, w.types["std_msgs/msg/String"](data="hi"))
    with pytest.raises(
        PoseFileError,
        match=r"chatter: no topic of type tf2_msgs/msg/TFMessage, tf/msg/tfMessage, "
        r"geometry_msgs/msg/TransformStamped, geometry_msgs/msg/PoseStamped "
        r"\(topics: /chatter \(std_msgs/msg/String\)\)$",
    ):
        read_tf(only_chatter)
    assert "no transforms: no topic of a tf or pose type" in str(bag_info(only_chatter))


# -- errors --------------------------------------------------------------------------------


def _run(capsys: Any, *args: str) -> tuple[int, str]:
    code = main(list(args))
    err = capsys.readouterr().err
    return code, err


def test_error_policy(tmp_path: Path, bags: dict[str, Path], capsys: Any) -> None:
    frames = ["--robot-frames", "base_link", "tool0", "--camera-frames", "camera_link", "marker"]
    calib = ["calibrate", "--setup", "eye-in-hand", *frames]
    # a missing file
    code, err = _run(capsys, *calib, "--bag", str(tmp_path / "none.bag"))
    assert (code, err) == (3, f"dualquat calibrate: error: {tmp_path / 'none.bag'}: no such file or directory\n")
    # wrong frames: one line, the frames of the bag listed
    code, err = _run(
        capsys,
        "calibrate",
        "--setup",
        "eye-in-hand",
        "--bag",
        str(bags["ros1"]),
        "--robot-frames",
        "base_link",
        "flange",
        "--camera-frames",
        "camera_link",
        "marker",
    )
    assert code == 3 and err.count("\n") == 1
    assert err.startswith(
        f"dualquat calibrate: error: {bags['ros1']}: frame 'flange' is not in the bag; its frames are: base_link, "
    )
    # corrupt bags: garbage, and a good bag cut short
    junk = tmp_path / "junk.bag"
    junk.write_bytes(b"not a bag at all\n" * 10)
    code, err = _run(capsys, *calib, "--bag", str(junk))
    assert (code, err) == (3, f"dualquat calibrate: error: {junk}: cannot read the ROS 1 bag: File magic is invalid\n")
    cut = tmp_path / "cut.bag"
    cut.write_bytes(bags["ros1"].read_bytes()[: bags["ros1"].stat().st_size // 2])
    code, err = _run(capsys, "bag-info", str(cut))
    assert (
        code == 3
        and err.count("\n") == 1
        and err.startswith(f"dualquat bag-info: error: {cut}: cannot read the ROS 1 bag: ")
    )
    mcap_dir = tmp_path / "cut_mcap"
    shutil.copytree(bags["mcap"], mcap_dir)
    (mcap_file,) = mcap_dir.glob("*.mcap")
    mcap_file.write_bytes(mcap_file.read_bytes()[:-4000])
    code, err = _run(capsys, "bag-info", str(mcap_dir))
    assert (
        code == 3
        and err.count("\n") == 1
        and err.startswith(f"dualquat bag-info: error: {mcap_dir}: cannot read the ROS 2 bag: ")
    )
    # not a bag at all
    (tmp_path / "robot.csv").write_text("t,x,y,z,qw,qx,qy,qz\n")
    code, err = _run(capsys, "bag-info", str(tmp_path / "robot.csv"))
    assert (
        code == 3 and "not a ROS bag: expected a ROS 1 .bag file, a ROS 2 bag directory, or a .mcap or .db3 file" in err
    )
    # usage
    code, err = _run(capsys, "calibrate", "--setup", "eye-in-hand", "--bag", str(bags["ros1"]))
    assert code == 2 and err.endswith("error: --bag needs --robot-frames BASE TOOL and --camera-frames CAMERA TARGET\n")
    code, err = _run(capsys, *calib, "--bag", str(bags["ros1"]), "--units", "mm")
    assert code == 2 and err.endswith("error: bags are in metres (ROS REP 103): --units does not apply to --bag\n")
    code, err = _run(capsys, *calib, "--bag", str(bags["ros1"]), "--invert-camera")
    assert code == 2 and "--invert-camera does not apply to --bag (name the frames the other way round instead)" in err
    code, err = _run(capsys, "calibrate", "a.csv", "b.csv", "--setup", "eye-in-hand", "--stations", "auto")
    assert code == 2 and err.endswith("error: --stations applies to --bag only\n")
    # a traceback only with --debug
    with pytest.raises(PoseFileError):
        main([*calib, "--bag", str(junk), "--debug"])


def test_a_message_that_cannot_be_decoded_is_named(tmp_path: Path) -> None:
    path = tmp_path / "bad"
    with BagWriter(path, "mcap") as w:
        conn = w.writer.add_connection("/tf", TF, typestore=w.store)
        good = w.store.serialize_cdr(w.tf_message([w.transform_stamped("a", "b", BASE_NS, np.eye(4))]), TF)
        w.writer.write(conn, BASE_NS, bytes(good))
        w.writer.write(conn, BASE_NS + 1, bytes(good)[:-10])
    with pytest.raises(
        PoseFileError,
        match=r"/bad: /tf message 2 \(tf2_msgs/msg/TFMessage\) cannot be decoded: truncated: 82 bytes, "
        r"a field needs bytes 36\.\.92$",
    ):
        read_tf(path)


def test_a_zero_quaternion_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "zero.bag"
    with BagWriter(path, "ros1") as w:
        bad = w.transform_stamped("a", "b", BASE_NS + 5, np.eye(4))
        bad.transform.rotation.w = 0.0
        for k, msg in enumerate([w.transform_stamped("a", "b", BASE_NS, np.eye(4)), bad]):
            w.write("/tf", TF, BASE_NS + k, w.tf_message([msg]))
    with pytest.raises(
        PoseFileError,
        match=r"zero\.bag: transform a -> b \(/tf\) stamped 1700000000\.000000005: quaternion \(qw, qx, qy, qz\) "
        r"has zero norm \(not read as the identity\)$",
    ):
        read_tf(path).edge_series("a", "b")


def test_missing_rosbags_says_how_to_install_it(monkeypatch: pytest.MonkeyPatch, bags: dict[str, Path]) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "rosbags", None)
    with pytest.raises(
        DualQuatError, match=r'^Reading ROS bags needs the rosbags package: pip install "dualquat\[ros\]"$'
    ):
        read_tf(bags["ros1"])


# -- the wire decoder against rosbags' serializers -------------------------------------------


@pytest.mark.parametrize("kind", ["ros1", "cdr-le", "cdr-be"])
def test_decoder_reads_what_rosbags_writes(kind: str) -> None:
    w = BagWriter.__new__(BagWriter)
    w.kind = "ros1" if kind == "ros1" else "mcap"
    w.store = _typestore(w.kind)
    w.types = w.store.types
    w.seq = 7

    def raw(msg: Any, msgtype: str) -> bytes:
        if kind == "ros1":
            return bytes(w.store.serialize_ros1(msg, msgtype))
        return bytes(w.store.serialize_cdr(msg, msgtype, little_endian=kind == "cdr-le"))

    rng = np.random.default_rng(3)
    wire = "ros1" if kind == "ros1" else "cdr"
    decoder = MessageDecoder(wire, TF, "/tf")
    expected: dict[tuple[tuple[str, str], ...], list[np.ndarray]] = {}
    for i in range(40):
        names = [("/base", "l1"), ("l1", "l2" if i % 3 else "l3"), ("l2" if i % 3 else "l3", "")]  # equal lengths
        if i % 7 == 0:
            names = names[:1]
        T = [_pose(rng.normal(size=3), rng.normal(size=3)) for _ in names]
        ns = BASE_NS + int(rng.integers(0, 10**12))
        data = raw(w.tf_message([w.transform_stamped(p, c, ns, Ti) for (p, c), Ti in zip(names, T, strict=True)]), TF)
        decoder.decode(data)
        edges, rows = decode_message(data, wire, TF, "/tf")
        key = tuple((p.lstrip("/"), c) for p, c in names)
        assert tuple(edges) == key
        sec, nsec = divmod(ns, 10**9)
        for row, Ti in zip(rows, T, strict=True):
            x, y, z, qw = _rotation(Ti)
            np.testing.assert_array_equal(row, [sec, nsec, *Ti[:3, 3], x, y, z, qw])
        expected.setdefault(key, []).append(rows)
    blocks = dict(decoder.blocks())
    assert set(blocks) == set(expected)
    for key, block in blocks.items():
        np.testing.assert_array_equal(block, np.stack(expected[key]))
    assert decoder.count == 40 and decoder.pending == 0 and not list(decoder.blocks())
    # PoseStamped: the topic names the child frame
    pose = raw(w.pose_stamped("cam", BASE_NS + 3, np.eye(4)), "geometry_msgs/msg/PoseStamped")
    edges, rows = decode_message(pose, wire, "geometry_msgs/msg/PoseStamped", "/tracker/pose")
    assert edges == [("cam", "tracker/pose")] and rows.tolist() == [[1700000000, 3, 0, 0, 0, 0, 0, 0, 1]]
    with pytest.raises(WireError, match=r"bytes, but the message ends at byte"):
        decode_message(pose + b"\x00" * 8, wire, "geometry_msgs/msg/PoseStamped", "/p")


def test_decoder_many_shapes_of_one_length_and_errors_found_late() -> None:
    w = BagWriter.__new__(BagWriter)
    w.kind, w.store, w.seq = "mcap", _typestore("mcap"), 0
    w.types = w.store.types
    msgtype = "geometry_msgs/msg/TransformStamped"
    decoder = MessageDecoder("cdr", msgtype, "/t")
    # 10 shapes of the same length (frames a0 .. a9): MAX_SHAPES kept as shapes, the rest parsed one by one
    for i in range(30):
        T = _pose([0.01 * i, 0.0, 0.0], [i, 0.0, 0.0])
        decoder.decode(bytes(w.store.serialize_cdr(w.transform_stamped(f"a{i % 10}", "b", BASE_NS + i, T), msgtype)))
    blocks = dict(decoder.blocks())
    assert MAX_SHAPES < 10 and set(blocks) == {((f"a{k}", "b"),) for k in range(10)}
    for k in range(10):
        np.testing.assert_array_equal(blocks[((f"a{k}", "b"),)][:, 0, 1], [k, k + 10, k + 20])  # nsec = i
        np.testing.assert_array_equal(blocks[((f"a{k}", "b"),)][:, 0, 2], [k, k + 10, k + 20])  # tx = i
    # a malformed message of a length already seen is found when the buffer is decoded, and named
    good = bytes(w.store.serialize_cdr(w.transform_stamped("a", "b", BASE_NS, np.eye(4)), msgtype))
    bad = bytearray(good)
    bad[12:16] = b"\xff\xff\xff\xff"  # the length of header.frame_id
    decoder.decode(good)
    decoder.decode(bytes(bad))
    with pytest.raises(WireError, match=r"^message 32: a string of 4294967295 bytes at byte 16 runs past the end"):
        list(decoder.blocks())


def test_decoder_refuses_what_is_not_cdr() -> None:
    with pytest.raises(WireError, match=r"^not plain CDR: encapsulation 00070000 \(expected 0001 or 0000\)$"):
        decode_message(b"\x00\x07\x00\x00" + bytes(60), "cdr", TF, "/tf")
