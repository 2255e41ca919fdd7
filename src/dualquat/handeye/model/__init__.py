"""The pose model of hand-eye calibration: residuals, noise, maximum-likelihood refinement.

- :mod:`.residuals`: the pose chain's residual of every station, its Jacobians, whitening
  by the residual covariance, Mahalanobis norms and the Fisher information;
- :mod:`.noise`: the noise levels (:class:`NoiseLevels`) and their estimation by
  restricted maximum likelihood;
- :mod:`.refine`: Levenberg-Marquardt on the whitened residuals, alternating with the
  noise estimation, and the covariance of X and Y.

Camera translations known up to scale add the scale s as a 13th unknown (``scale=`` of
:func:`pose_residuals`, :func:`fisher_information` and :func:`refine`).

A new noise model is a change of :mod:`.residuals` (what ``Σ_i`` is) and :mod:`.noise`
(which levels are estimated); the pipeline and the solvers above use only these names.
"""

from .components import COMPONENTS, ComponentModel, PoseCovariances
from .noise import ROUNDING_FLOOR, NoiseLevels, plausible_variances, pose_nll, variance_floor
from .refine import LOSSES, Refinement, free_basis, refine
from .residuals import camera_distance, fisher_information, mahalanobis, pose_residuals, whiten, whitened_jacobians

__all__ = [
    "COMPONENTS",
    "LOSSES",
    "ROUNDING_FLOOR",
    "ComponentModel",
    "NoiseLevels",
    "PoseCovariances",
    "Refinement",
    "camera_distance",
    "fisher_information",
    "free_basis",
    "mahalanobis",
    "plausible_variances",
    "pose_nll",
    "pose_residuals",
    "refine",
    "variance_floor",
    "whiten",
    "whitened_jacobians",
]
