"""Simulated hand-eye scenes with known truth, for tests, examples and benchmarks.

- :mod:`.poses`: :func:`simulate`, paired robot and camera poses of either setup with
  noise and gross errors (:class:`SimulatedPoses`);
- :mod:`.scene`: where the stations are (reach, view, the rotation between stations);
- :mod:`.pnp_camera`: the camera that measures by PnP on a board's noisy pixels
  (:class:`PnPCamera`, ``simulate(..., camera_model="pnp")``);
- :mod:`.arm`: the six-axis arm with joint-encoder noise and DH errors, reporting
  through its nominal kinematics (:class:`ArmRobot`, ``simulate(..., robot_model="arm")``);
- timestamped streams on different clocks are simulated by
  :func:`dualquat.handeye.streams.simulate_streams` (the stream layer).

New pose sources go beside these, one module each, as options of :func:`simulate`.
"""

from .arm import UR5_DH, ArmRobot
from .pnp_camera import PnPCamera
from .poses import SimulatedPoses, simulate

__all__ = ["UR5_DH", "ArmRobot", "PnPCamera", "SimulatedPoses", "simulate"]
