"""ROS bags in, ROS configuration out: calibrate straight from a recording, hand the result back to ROS.

Reading (needs the optional extra: ``pip install "dualquat[ros]"``, which installs the
pure-Python `rosbags <https://gitlab.com/ternaris/rosbags>`_; no ROS installation):

- :func:`read_tf`: ROS 1 ``.bag`` files, ROS 2 bags (directories, or single ``.db3`` /
  ``.mcap`` files) into a :class:`TfBuffer`: the frame tree from ``/tf_static`` and the
  time-stamped transforms of ``tf2_msgs/msg/TFMessage`` (and ROS 1 ``tf/msg/tfMessage``),
  ``geometry_msgs/msg/TransformStamped`` and ``geometry_msgs/msg/PoseStamped`` topics
  (a PoseStamped on topic ``/x/pose`` is the frame ``x/pose`` in its header's frame);
  :meth:`TfBuffer.poses` gives the pose of any frame in any other at given times.
- :func:`read_streams`: the robot stream ``T_base_tool`` and the camera stream
  ``T_camera_target`` of a calibration recording, for
  :func:`dualquat.handeye.calibrate_streams` or
  :func:`dualquat.handeye.streams.stations.calibrate_stations`.
- :func:`bag_info`: topics, types, counts, rates, time spans and frames.

Messages are streamed, never all loaded (see :mod:`dualquat.io.ros.reading`).

Writing (no extra needed): :func:`render_export` turns a result file into what a ROS user
puts in a launch file: a ``static_transform_publisher`` line for ROS 2 or ROS 1, a URDF
joint, or an easy_handeye calibration file (:mod:`dualquat.io.ros.export`).
"""

from .export import EXPORT_FORMATS, render_export, result_frames
from .info import BagInfo, BagSummary, TopicSummary, bag_info
from .reading import BagStreams, read_streams, read_tf
from .tf_buffer import BAG_FORMAT, EdgeInfo, TfBuffer

__all__ = [
    "BAG_FORMAT",
    "EXPORT_FORMATS",
    "BagInfo",
    "BagStreams",
    "BagSummary",
    "EdgeInfo",
    "TfBuffer",
    "TopicSummary",
    "bag_info",
    "read_streams",
    "read_tf",
    "render_export",
    "result_frames",
]
