"""Which poses to record: a planner that tells the user where to move the robot next.

:func:`plan_poses` chooses, from candidate robot poses, the next n that shrink the
predicted uncertainty of X most, given the poses already recorded and the noise, and
says how many are needed for a tolerance.  One job per module:

- :mod:`.information`: the predicted Fisher information of each candidate under the
  calibration's noise model, and the covariance of X it implies;
- :mod:`.select`: the A and D criteria, greedy selection with rank-6 updates, exchange
  until no single swap helps, and the usual rule of thumb as a baseline;
- :mod:`.visibility`: whether the camera sees the whole board at a pose;
- :mod:`.candidates`: candidate poses around the target (eye-in-hand), in the camera's
  view (eye-to-hand) or from a file;
- :mod:`.plan`: :func:`plan_poses` and its :class:`PosePlan`.
"""

from .candidates import around_target, in_camera_view, read_candidates
from .plan import PosePlan, plan_poses
from .visibility import Visibility

__all__ = ["PosePlan", "Visibility", "around_target", "in_camera_view", "plan_poses", "read_candidates"]
