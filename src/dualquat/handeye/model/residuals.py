"""The pose model: residuals of the pose chain, their Jacobians, whitening, information.

Model (the simulator's, :mod:`dualquat.handeye.simulation`): every measured pose is the
true one perturbed as ``R -> R Exp(δω)`` (body frame), ``t -> t + δt``, with isotropic
Gaussian δω, δt, independent per pose, for the robot (σ_rg, σ_tg) and the camera
(σ_rc, σ_tc).  The pose chain predicts each camera measurement from the robot's:

- eye-in-hand, ``G_i X C_i = Y``:  ``Ĉ_i = X⁻¹ G_i⁻¹ Y``;
- eye-to-hand, ``X C_i = G_i Y``:  ``Ĉ_i = X⁻¹ G_i Y``.

The residual of pose i lives in the camera measurement's tangent space, where the
camera noise enters with identity: ``r_i = (log(R̂_iᵀ R_Ci), t_Ci - t̂_i)``.  The
robot's noise is propagated to first order through the 6 x 6 Jacobian ``J_g,i`` of
``r_i`` with respect to it, so ``Cov(r_i) = Σ_i = diag(σ_rc² I, σ_tc² I) + J_g,i
diag(σ_rg² I, σ_tg² I) J_g,iᵀ``.  Minimising ``Σ_i r_iᵀ Σ_i⁻¹ r_i`` over X and Y is the
maximum-likelihood estimate (to first order in the noise); :mod:`.refine` does it.

The unknowns are perturbed on the manifold, ``X = [R_X Exp(α), t_X + a]`` and
``Y = [R_Y Exp(β), t_Y + b]``; Jacobians are with respect to ``(α, a, β, b)``.  The
per-pose work (residuals and both Jacobians, the 6 x 6 Cholesky factors of ``Σ_i``)
runs in compiled kernels (``_core.he_*``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ... import _core
from ..setups import check_setup
from .noise import NoiseLevels

__all__ = ["camera_distance", "fisher_information", "mahalanobis", "pose_residuals", "whiten", "whitened_jacobians"]

Array = NDArray[np.float64]


def camera_distance(C: Array) -> float:
    """The RMS camera-to-target distance of ``(N, 4, 4)`` camera poses (1 if all are zero).

    The length scale of the data: rounding floors and unit-free thresholds are relative to it.
    """
    return float(np.sqrt(np.mean(np.einsum("ni,ni->n", C[:, :3, 3], C[:, :3, 3])))) or 1.0


def pose_residuals(
    X: Array, Y: Array, G: Array, C: Array, setup: str, jacobians: bool = True
) -> tuple[Array, Array | None, Array | None]:
    """Residuals ``(N, 6)`` of every pose, their Jacobian ``(N, 6, 12)`` and the robot-noise Jacobian ``(N, 6, 6)``.

    The Jacobian is with respect to ``(α, a, β, b)``; the robot-noise Jacobian maps
    the robot's measurement noise ``(δω_g, δt_g)`` into the residual.  Computed by the
    compiled kernels ``_core.he_residual_*``, which broadcast: X and Y of shape
    ``(H, 1, 4, 4)`` against poses ``(N, 4, 4)`` give ``(H, N, 6)`` residuals (H
    hypotheses scored at once).
    """
    eye_in_hand = check_setup(setup) == "eye-in-hand"
    X, Y, G, C = (np.asarray(a, dtype=np.float64) for a in (X, Y, G, C))
    if not jacobians:
        kernel = _core.he_residual_only_eih if eye_in_hand else _core.he_residual_only_eth
        return kernel(X, Y, G, C), None, None
    kernel = _core.he_residual_eih if eye_in_hand else _core.he_residual_eth
    r, J, Jg = kernel(X, Y, G, C)
    return r, J, Jg


def whiten(r: Array, J: Array | None, Jg: Array, var: Array) -> tuple[Array, Array | None]:
    """``L_i⁻¹ r_i`` ``(N, 6)`` and ``L_i⁻¹ J_i`` ``(N, 6, 12)``, ``L_i`` the Cholesky factor of ``Σ_i``.

    One compiled kernel (``_core.he_whiten``) factors each 6 x 6 ``Σ_i`` and solves,
    for the residual and the Jacobian's columns together.
    """
    var = np.asarray(var, dtype=np.float64)
    if J is None:
        return _core.he_whiten(r[..., None], Jg, var)[..., 0], None
    out = _core.he_whiten(np.concatenate([r[..., None], J], axis=-1), Jg, var)
    return out[..., 0], out[..., 1:]


def mahalanobis(X: Array, Y: Array, G: Array, C: Array, setup: str, noise: NoiseLevels) -> Array:
    """``sqrt(r_iᵀ Σ_i⁻¹ r_i)`` of every pose ``(N,)`` under the noise model."""
    r, _, Jg = pose_residuals(X, Y, G, C, setup)
    assert Jg is not None
    w, _ = whiten(r, None, Jg, noise.variances())
    return np.sqrt(np.einsum("ni,ni->n", w, w))


def whitened_jacobians(X: Array, Y: Array, G: Array, C: Array, setup: str, noise: NoiseLevels) -> Array:
    """Each pose's whitened Jacobian ``L_i⁻¹ J_i`` ``(N, 6, 12)`` with respect to ``(α, a, β, b)``.

    ``L_i`` is the Cholesky factor of the pose's residual covariance ``Σ_i``, so pose
    i contributes the rank-6 term ``A_iᵀ A_i`` (``A_i`` its whitened Jacobian) to the
    Fisher information: :func:`fisher_information` is their sum.  Evaluated at the
    given X and Y.
    """
    r, J, Jg = pose_residuals(X, Y, G, C, setup)
    assert J is not None and Jg is not None
    _, Jw = whiten(r, J, Jg, noise.variances())
    assert Jw is not None
    return Jw


def fisher_information(X: Array, Y: Array, G: Array, C: Array, setup: str, noise: NoiseLevels) -> Array:
    """Fisher information ``(12, 12)`` of ``(α, a, β, b)`` for poses G, C under the noise model.

    Evaluated at the given X and Y (the truth, for a Cramer-Rao bound).
    """
    Jw = whitened_jacobians(X, Y, G, C, setup, noise)
    return np.einsum("nia,nib->ab", Jw, Jw)
