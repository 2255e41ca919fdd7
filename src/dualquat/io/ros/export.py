"""A calibration result as ROS users put it in a launch file (``dualquat export``); needs no ROS and no rosbags.

The transform exported is X, the hand-eye transform, as the ROS edge ``parent -> child``
(tf's ``T_parent_child``, the pose of child in parent): eye-in-hand ``tool -> camera``
(X = T_gripper_camera), eye-to-hand ``base -> camera`` (X = T_base_camera).  The frame
names come from the result file when it was calibrated from a bag (``X.parent_frame``,
``X.child_frame``, see :func:`result_frames`), or from the options, which win.
Translations are written in metres (ROS's unit, REP 103) whatever the result's unit, and
every number with the shortest text that reads back as the same float64.

Formats (:data:`EXPORT_FORMATS`):

``ros2-static``
    ``ros2 run tf2_ros static_transform_publisher --x X --y Y --z Z --qx QX --qy QY --qz QZ
    --qw QW --frame-id PARENT --child-frame-id CHILD`` (the named arguments of ROS 2
    Humble and later), and the same as a ``launch_ros`` ``Node`` for a Python launch file.
``ros1-static``
    ``rosrun tf static_transform_publisher X Y Z QX QY QZ QW PARENT CHILD 100`` (the
    ``tf`` tool needs its period, ms), the ``tf2_ros`` line without it (latched on
    ``/tf_static``), and a roslaunch ``<node>``.
``urdf``
    A fixed ``<joint>`` from PARENT to CHILD with ``<origin xyz=... rpy=...>``; URDF's
    roll, pitch, yaw turn about the fixed x, y, z axes in that order, ``R = Rz(yaw)
    Ry(pitch) Rx(roll)``.
``easy-handeye``
    The YAML file easy_handeye (ROS 1, IFL-CAMP) saves in ``~/.ros/easy_handeye/`` and
    its ``publish.launch`` loads: ``parameters`` (``eye_on_hand``, ``move_group``,
    ``move_group_namespace``, ``namespace``, ``robot_base_frame``,
    ``robot_effector_frame``, ``tracking_base_frame``, ``tracking_marker_frame``) and
    ``transformation`` (``x, y, z, qx, qy, qz, qw``).  Its tracking_base_frame is the
    camera frame, tracking_marker_frame the target's, and the namespace its default,
    ``/easy_handeye_eye_on_hand/`` or ``/easy_handeye_eye_on_base/``.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping, Sequence
from typing import Any
from xml.sax.saxutils import quoteattr

import numpy as np

from ... import _core
from ... import quaternion as quat
from ..._validation import UNIT_TOL
from ...errors import DualQuatError, PoseFileError

__all__ = ["EXPORT_FORMATS", "render_export", "result_frames", "urdf_rpy"]

#: The formats :func:`render_export` writes.
EXPORT_FORMATS = ("ros2-static", "ros1-static", "urdf", "easy-handeye")

_SETUPS = ("eye-in-hand", "eye-to-hand")


def result_frames(setup: str, robot_frames: Sequence[str], camera_frames: Sequence[str]) -> dict[str, tuple[str, str]]:
    """The ROS frames ``(parent, child)`` of X and Y, from the robot's ``(base, tool)`` and ``(camera, target)``.

    eye-in-hand: X = ``T_gripper_camera`` is ``tool -> camera``, Y = ``T_base_target`` is
    ``base -> target``; eye-to-hand: X = ``T_base_camera`` is ``base -> camera``,
    Y = ``T_gripper_target`` is ``tool -> target``.
    """
    base, tool = robot_frames
    camera, target = camera_frames
    if setup == "eye-in-hand":
        return {"X": (tool, camera), "Y": (base, target)}
    if setup == "eye-to-hand":
        return {"X": (base, camera), "Y": (tool, target)}
    raise DualQuatError(f"Expected `setup` to be 'eye-in-hand' or 'eye-to-hand', got {setup!r}.")


def urdf_rpy(R: Any) -> tuple[float, float, float]:
    """URDF's ``(roll, pitch, yaw)`` of a rotation matrix: ``R = Rz(yaw) Ry(pitch) Rx(roll)``, pitch in [-pi/2, pi/2].

    At pitch = ±pi/2 (gimbal lock) roll is 0 and yaw carries the rest.
    """
    R = np.asarray(R, dtype=np.float64)
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if math.hypot(R[2, 1], R[2, 2]) < 1e-12:
        return 0.0, pitch, math.atan2(-R[0, 1], R[1, 1])
    return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])


def _num(x: float) -> str:
    """The shortest text that reads back as `x`, always with a '.' (YAML 1.1 readers such as PyYAML need one)."""
    text = repr(float(x) + 0.0)  # + 0.0: no "-0.0"
    mantissa, e, exponent = text.partition("e")
    if "." not in mantissa:
        mantissa += ".0"
    return mantissa + (e + exponent if e else "")


def _ident(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_]", "_", text).strip("_") or "frame"


class _Export:
    """The checked contents of a result file that an export needs."""

    def __init__(self, data: Mapping[str, Any], where: str, parent: str | None, child: str | None) -> None:
        def bad(problem: str) -> PoseFileError:
            return PoseFileError(where, None, problem)

        if not isinstance(data, Mapping) or not isinstance(data.get("X"), Mapping):
            raise bad("not a dualquat calibration result (no 'X' entry)")
        self.setup = data.get("setup")
        if self.setup not in _SETUPS:
            raise bad(f"'setup' is {self.setup!r}; an export needs 'eye-in-hand' or 'eye-to-hand'")
        unit = data.get("length_unit", "m")
        if unit not in ("m", "mm"):
            raise bad(f"'length_unit' is {unit!r}, expected 'm' or 'mm'")
        X = data["X"]
        try:
            T = np.array(X["matrix_row_major"], dtype=np.float64)
        except (KeyError, TypeError, ValueError):
            raise bad("'X.matrix_row_major' is not a 4 x 4 matrix of numbers") from None
        if T.shape != (4, 4) or not np.isfinite(T).all() or not float(_core.rigiddefect(T)) <= UNIT_TOL:
            raise bad("'X.matrix_row_major' is not a rigid 4 x 4 transform")
        self.translation = T[:3, 3] / (1000.0 if unit == "mm" else 1.0)
        self.q_wxyz = quat.canonical(quat.from_matrix(T[:3, :3]))
        self.R = T[:3, :3]
        self.frame = str(X.get("frame", "X"))
        self.parent = parent or X.get("parent_frame")
        self.child = child or X.get("child_frame")
        if not self.parent or not self.child:
            missing = " and ".join(n for n, v in (("parent", self.parent), ("child", self.child)) if not v)
            raise DualQuatError(
                f"{where}: the result names no ROS {missing} frame for X (it was not calibrated from a bag); "
                "give parent_frame and child_frame (command line: --parent-frame F --child-frame F)"
            )
        Y = data.get("Y")
        self.y_parent: str | None = Y.get("parent_frame") if isinstance(Y, Mapping) else None
        self.y_child: str | None = Y.get("child_frame") if isinstance(Y, Mapping) else None
        self.where = where
        self.version = data.get("dualquat_version", "")

    def comment(self) -> str:
        meaning = {
            "eye-in-hand": "the pose of the camera in the robot's tool frame",
            "eye-to-hand": "the pose of the camera in the robot's base frame",
        }[str(self.setup)]
        by = f" by dualquat {self.version}" if self.version else ""
        edge = f"{self.parent} -> {self.child}"
        return f"Hand-eye calibration ({self.setup}){by} from {self.where}: X = {self.frame}, {meaning}, as {edge}"

    def numbers(self) -> list[str]:
        w, x, y, z = (float(v) for v in self.q_wxyz)
        return [_num(v) for v in (*self.translation, x, y, z, w)]


def _ros2(e: _Export) -> str:
    names = ("--x", "--y", "--z", "--qx", "--qy", "--qz", "--qw")
    args = [a for pair in zip(names, e.numbers(), strict=True) for a in pair]
    args += ["--frame-id", str(e.parent), "--child-frame-id", str(e.child)]
    quoted = ", ".join(json.dumps(a) for a in args)
    node = f"static_tf_{_ident(str(e.parent))}_to_{_ident(str(e.child))}"
    return (
        f"# {e.comment()}\n"
        f"ros2 run tf2_ros static_transform_publisher {' '.join(args)}\n"
        "\n"
        "# The same in a Python launch file (launch_ros):\n"
        "from launch import LaunchDescription\n"
        "from launch_ros.actions import Node\n"
        "\n"
        "\n"
        "def generate_launch_description():\n"
        "    return LaunchDescription([\n"
        "        Node(\n"
        '            package="tf2_ros",\n'
        '            executable="static_transform_publisher",\n'
        f'            name="{node}",\n'
        f"            arguments=[{quoted}],\n"
        "        ),\n"
        "    ])\n"
    )


def _ros1(e: _Export) -> str:
    args = " ".join([*e.numbers(), str(e.parent), str(e.child)])
    node = f"static_tf_{_ident(str(e.parent))}_to_{_ident(str(e.child))}"
    return (
        f"# {e.comment()}\n"
        f"rosrun tf static_transform_publisher {args} 100\n"
        "# or, latched on /tf_static instead of republished every 100 ms:\n"
        f"rosrun tf2_ros static_transform_publisher {args}\n"
        "\n"
        "<!-- In a roslaunch file: -->\n"
        f'<node pkg="tf2_ros" type="static_transform_publisher" name="{node}" args={quoteattr(args)} />\n'
    )


def _urdf(e: _Export) -> str:
    xyz = " ".join(e.numbers()[:3])
    rpy = " ".join(_num(v) for v in urdf_rpy(e.R))
    name = f"{_ident(str(e.parent))}_to_{_ident(str(e.child))}"
    comment = e.comment().replace("--", "- -")  # "--" may not appear in an XML comment
    return (
        f"<!-- {comment} -->\n"
        f'<joint name="{name}" type="fixed">\n'
        f"  <parent link={quoteattr(str(e.parent))}/>\n"
        f"  <child link={quoteattr(str(e.child))}/>\n"
        f'  <origin xyz="{xyz}" rpy="{rpy}"/>\n'
        "</joint>\n"
    )


def _easy_handeye(e: _Export) -> str:
    on_hand = e.setup == "eye-in-hand"
    if on_hand:
        base, effector = e.y_parent, e.parent
    else:
        base, effector = e.parent, e.y_parent
    namespace = "/easy_handeye_eye_on_hand/" if on_hand else "/easy_handeye_eye_on_base/"

    def text(v: str | None) -> str:
        return "null" if v is None else json.dumps(str(v))

    x, y, z, qx, qy, qz, qw = e.numbers()
    return (
        f"# {e.comment()}\n"
        f"# easy_handeye loads it from ~/.ros/easy_handeye/{namespace.strip('/')}.yaml (publish.launch).\n"
        "parameters:\n"
        f"  eye_on_hand: {'true' if on_hand else 'false'}\n"
        "  move_group: manipulator\n"
        "  move_group_namespace: /\n"
        f"  namespace: {namespace}\n"
        f"  robot_base_frame: {text(base)}\n"
        f"  robot_effector_frame: {text(effector)}\n"
        f"  tracking_base_frame: {text(e.child)}\n"
        f"  tracking_marker_frame: {text(e.y_child)}\n"
        "transformation:\n"
        f"  qw: {qw}\n"
        f"  qx: {qx}\n"
        f"  qy: {qy}\n"
        f"  qz: {qz}\n"
        f"  x: {x}\n"
        f"  y: {y}\n"
        f"  z: {z}\n"
    )


_WRITERS = {"ros2-static": _ros2, "ros1-static": _ros1, "urdf": _urdf, "easy-handeye": _easy_handeye}


def render_export(
    data: Mapping[str, Any],
    to: str,
    *,
    parent_frame: str | None = None,
    child_frame: str | None = None,
    source: str = "the result",
) -> str:
    """The text of an export of a calibration result (see the module docstring for the formats).

    Parameters
    ----------
    data : mapping
        The result as :func:`dualquat.handeye.export.result_to_dict` makes it (or as read
        back from its JSON / YAML file).
    to : str
        One of :data:`EXPORT_FORMATS`.
    parent_frame, child_frame : str, optional
        The ROS frames of X, overriding those the result records.
    source : str
        The result file's name, quoted in the text's comment and in errors.

    Raises
    ------
    DualQuatError
        An unknown format, or no frame names (neither recorded nor given).
    PoseFileError
        A result without a rigid 4 x 4 X, a setup or a unit.
    """
    if to not in _WRITERS:
        raise DualQuatError(f"Expected `to` to be one of {', '.join(EXPORT_FORMATS)}, got {to!r}.")
    frames = [f.lstrip("/") if isinstance(f, str) else f for f in (parent_frame, child_frame)]
    return _WRITERS[to](_Export(data, source, frames[0], frames[1]))
