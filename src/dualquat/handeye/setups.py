"""The two hand-eye setups: their names, frames and pose chains.

- eye-in-hand (camera on the gripper, target fixed): ``G_i X C_i = Y`` with
  ``X = T_gripper_camera``, ``Y = T_base_target``;
- eye-to-hand (camera fixed, target on the gripper): ``X C_i = G_i Y`` with
  ``X = T_base_camera``, ``Y = T_gripper_target``;

where ``G_i = T_base_gripper`` and ``C_i = T_camera_target`` at station i.  Every part of
:mod:`dualquat.handeye` that depends on the setup asks this module.
"""

from __future__ import annotations

from typing import Any, Literal, NamedTuple

import numpy as np
from numpy.typing import NDArray

from .. import _core
from ..errors import DualQuatError

__all__ = [
    "FRAMES",
    "SETUPS",
    "Setup",
    "SetupFrames",
    "check_setup",
    "mean_pose",
    "motions",
    "scaled_translations",
    "station_estimates_of_y",
]

Array = NDArray[np.float64]
Setup = Literal["eye-in-hand", "eye-to-hand"]
SETUPS: tuple[Setup, ...] = ("eye-in-hand", "eye-to-hand")


class SetupFrames(NamedTuple):
    """The frame names of a setup's unknowns, and the frame its motions' rotation axes live in."""

    X: str
    Y: str
    axes: str


FRAMES = {
    "eye-in-hand": SetupFrames("T_gripper_camera", "T_base_target", "gripper"),
    "eye-to-hand": SetupFrames("T_base_camera", "T_gripper_target", "base"),
}


def check_setup(setup: Any) -> Setup:
    """`setup` if it names one of :data:`SETUPS`, else :class:`DualQuatError` (the one wording)."""
    if setup not in SETUPS:
        raise DualQuatError(f"Expected `setup` to be 'eye-in-hand' or 'eye-to-hand', got {setup!r}.")
    return setup


def motions(G: Array, C: Array, pairs: NDArray[np.intp], setup: str) -> tuple[Array, Array]:
    """Relative motions ``A_k X = X B_k`` (unit dual quaternions ``(M, 8)``) for pose pairs.

    Parameters
    ----------
    G : (N, 8) unit dual quaternions of ``T_base_gripper``.
    C : (N, 8) unit dual quaternions of ``T_camera_target``.
    pairs : (M, 2) station indices (i, j).
    setup : "eye-in-hand" or "eye-to-hand".

    Notes
    -----
    eye-in-hand, ``G_i X C_i = Y`` for all i, so ``A = G_i⁻¹ G_j`` (the gripper's
    motion in its own frame) and ``B = C_i C_j⁻¹`` (the camera's); X = T_gripper_camera.

    eye-to-hand, ``X C_i = G_i Y``, so ``A = G_j G_i⁻¹`` (the gripper's motion in the
    base frame) and ``B = C_j C_i⁻¹``; X = T_base_camera.
    """
    i, j = pairs[:, 0], pairs[:, 1]
    Gi, Gj, Ci, Cj = G[i], G[j], C[i], C[j]
    if check_setup(setup) == "eye-in-hand":
        return _core.dqmul(_core.dqconj(Gi), Gj), _core.dqmul(Ci, _core.dqconj(Cj))
    return _core.dqmul(Gj, _core.dqconj(Gi)), _core.dqmul(Cj, _core.dqconj(Ci))


def station_estimates_of_y(G: Array, C: Array, x: Array, setup: str) -> Array:
    """Each station's Y ``(..., N, 8)``: ``G_i X C_i`` (eye-in-hand) or ``G_i⁻¹ X C_i`` (eye-to-hand).

    G and C are ``(..., N, 8)``, x is ``(..., 8)`` (several hypotheses broadcast).
    """
    H = G if check_setup(setup) == "eye-in-hand" else _core.dqconj(G)
    return _core.dqmul(_core.dqmul(H, np.asarray(x)[..., None, :]), C)


def mean_pose(dqs: Array) -> Array:
    """The mean ``(..., 8)`` of ``(..., N, 8)`` rigid transforms: chordal mean rotation, mean translation.

    The rotation is the unit eigenvector of the largest eigenvalue of ``Σ q qᵀ``
    (blind to the signs of the q), with ``w >= 0``; the translation the arithmetic mean.
    """
    q = dqs[..., :4]
    _, vecs = np.linalg.eigh(np.einsum("...ni,...nj->...ij", q, q))
    mean_q = vecs[..., :, -1]
    mean_q = mean_q * np.where(mean_q[..., :1] < 0, -1.0, 1.0)
    t = _core.dqtrans(dqs).mean(axis=-2)
    return _core.dqfromrt(mean_q, t)


def scaled_translations(poses: Array, scale: float | Array) -> Array:
    """A copy of rigid transforms with every translation multiplied by `scale`; rotations unchanged.

    `poses` are ``(..., 8)`` unit dual quaternions (the dual part ``½ (0, t) q`` is
    linear in t, so it is multiplied) or ``(..., 4, 4)`` matrices.  `scale` is a
    number or an array that broadcasts against the leading axes (one factor per pose,
    or per hypothesis).  The camera poses of a trajectory known up to scale become
    metric this way: ``t_camera_metric = s * t_camera_file``.
    """
    poses = np.asarray(poses, dtype=np.float64)
    s = np.asarray(scale, dtype=np.float64)
    if poses.shape[-2:] == (4, 4):
        out = np.array(np.broadcast_to(poses, np.broadcast_shapes(poses.shape, (*s.shape, 1, 1))))
        out[..., :3, 3] *= s[..., None]
        return out
    return np.concatenate(np.broadcast_arrays(poses[..., :4], poses[..., 4:] * s[..., None]), axis=-1)
