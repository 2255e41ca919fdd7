"""Simulated hand-eye scenes with known truth, for tests, examples and benchmarks.

- :mod:`.poses`: :func:`simulate`, paired robot and camera poses of either setup with
  noise and gross errors (:class:`SimulatedPoses`);
- timestamped streams on different clocks are simulated by
  :func:`dualquat.handeye.streams.simulate_streams` (the stream layer).

New pose sources (a camera model, a robot model) go beside :mod:`.poses`, one module each.
"""

from .poses import SimulatedPoses, simulate

__all__ = ["SimulatedPoses", "simulate"]
