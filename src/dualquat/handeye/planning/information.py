"""Predicted Fisher information of candidate poses, and the covariance of X it implies.

The model is the calibration's own (:mod:`dualquat.handeye.refine`): every recorded
pose is the truth perturbed by isotropic Gaussian noise of the robot and of the camera,
and the unknowns are the perturbations ``(α, a, β, b)`` of X and Y (rotation in the
frame's own axes, radians; translation in the parent frame).  A pose i contributes the
rank-6 information ``A_iᵀ A_i`` with ``A_i = L_i⁻¹ J_i`` ``(6, 12)``, its whitened
Jacobian (:func:`~dualquat.handeye.model.whitened_jacobians`).  For a candidate robot
pose ``G_i`` the camera pose that will be measured is predicted from the guesses:

- eye-in-hand, ``G_i X C_i = Y``: ``C_i = X⁻¹ G_i⁻¹ Y``;
- eye-to-hand, ``X C_i = G_i Y``: ``C_i = X⁻¹ G_i Y``.

The covariance of X is the X block of the inverse information, with Y a nuisance
parameter: ``P_X = [F⁻¹]_XX = (F_XX - F_XY F_YY⁻¹ F_YX)⁻¹``.  One pose fixes Y from X
(``Y = G_i X C_i``), so F is singular exactly when X is undetermined.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..._rigid import invert_rigid
from ..model import NoiseLevels, fisher_information, whitened_jacobians
from ..result import Sigma

__all__ = [
    "SINGULAR_RCOND",
    "candidate_factors",
    "predicted_camera_poses",
    "recorded_information",
    "x_covariance",
    "x_sigma",
]

Array = NDArray[np.float64]

#: An information matrix whose diagonally scaled smallest eigenvalue is below this
#: fraction of its largest leaves X undetermined: its predicted covariance is infinite.
SINGULAR_RCOND = 1e-10


def predicted_camera_poses(T_base_gripper: Array, X: Array, Y: Array, setup: str) -> Array:
    """The ``T_camera_target`` ``(N, 4, 4)`` that robot poses ``(N, 4, 4)`` will show, by the chain with X and Y."""
    X_inv = invert_rigid(X)
    if setup == "eye-in-hand":
        return X_inv @ invert_rigid(T_base_gripper) @ Y
    return X_inv @ T_base_gripper @ Y


def candidate_factors(T_base_gripper: Array, X: Array, Y: Array, setup: str, noise: NoiseLevels) -> Array:
    """Whitened Jacobians ``A_i`` ``(N, 6, 12)`` of candidate robot poses ``(N, 4, 4)``, at the predicted camera poses.

    ``A_iᵀ A_i`` is the information pose i would add about ``(α, a, β, b)``.
    """
    C = predicted_camera_poses(T_base_gripper, X, Y, setup)
    return np.ascontiguousarray(whitened_jacobians(X, Y, T_base_gripper, C, setup, noise))


def recorded_information(
    T_base_gripper: Array, T_camera_target: Array, X: Array, Y: Array, setup: str, noise: NoiseLevels
) -> Array:
    """Fisher information ``(12, 12)`` of poses already recorded (both sides measured); zero for none."""
    if len(T_base_gripper) == 0:
        return np.zeros((12, 12))
    return np.asarray(fisher_information(X, Y, T_base_gripper, T_camera_target, setup, noise), dtype=np.float64)


def _is_singular(information: Array) -> bool:
    d = np.sqrt(np.diag(information))
    if not np.all(d > 0):
        return True
    scaled = information / np.outer(d, d)
    eig = np.linalg.eigvalsh(scaled)
    return bool(eig[0] <= SINGULAR_RCOND * eig[-1])


def x_covariance(information: Array) -> Array:
    """Covariance ``(6, 6)`` of X's perturbation ``(α, a)`` from the information ``(12, 12)`` of ``(α, a, β, b)``.

    Infinite (every entry ``inf``) where the information leaves X undetermined.
    """
    if _is_singular(information):
        return np.full((6, 6), np.inf)
    cov = np.linalg.inv(information)[:6, :6]
    return np.asarray(0.5 * (cov + cov.T), dtype=np.float64)


def x_sigma(covariance: Array) -> Sigma:
    """The :class:`~dualquat.handeye.result.Sigma` (degrees, length) of a ``(6, 6)`` covariance of X (inf stays inf)."""
    if not np.all(np.isfinite(covariance)):
        return Sigma(float("inf"), float("inf"))
    return Sigma.from_covariance(covariance)
