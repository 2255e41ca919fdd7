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

Camera translations known up to scale (``scale=``, monocular SLAM, structure from
motion): the camera's file gives ``t_C`` in a unit of its own, ``s t_C`` metric, and s
is a 13th unknown, perturbed as ``s <- s exp(σ)`` (so it stays positive).  The residual
is then the camera measurement's, in the camera file's unit, where the camera noise
enters with identity: ``r_i = (log(R̂_iᵀ R_Ci), t_Ci - t̂_i / s)``, i.e. the chain's
residual with the camera translation scaled by s, its translation rows divided by s.
The Jacobian gains the column ``∂r_i / ∂σ = (0, t̂_i / s)``, the robot-noise Jacobian's
translation rows are divided by s, and the translation noise level ``σ_t`` is in the
camera file's unit.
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
    X: Array, Y: Array, G: Array, C: Array, setup: str, jacobians: bool = True, scale: float | Array | None = None
) -> tuple[Array, Array | None, Array | None]:
    """Residuals ``(N, 6)`` of every pose, their Jacobian ``(N, 6, 12)`` and the robot-noise Jacobian ``(N, 6, 6)``.

    The Jacobian is with respect to ``(α, a, β, b)``; the robot-noise Jacobian maps
    the robot's measurement noise ``(δω_g, δt_g)`` into the residual.  Computed by the
    compiled kernels ``_core.he_residual_*``, which broadcast: X and Y of shape
    ``(H, 1, 4, 4)`` against poses ``(N, 4, 4)`` give ``(H, N, 6)`` residuals (H
    hypotheses scored at once).

    With `scale` (the camera scale s as an unknown, a number or an array broadcasting
    against the residuals' leading axes, e.g. ``(H, 1)``): the residuals of the module
    docstring in the camera file's unit, the Jacobian ``(N, 6, 13)`` with respect to
    ``(α, a, β, b, log s)`` and the robot-noise Jacobian with its translation rows
    divided by s.
    """
    eye_in_hand = check_setup(setup) == "eye-in-hand"
    X, Y, G, C = (np.asarray(a, dtype=np.float64) for a in (X, Y, G, C))
    if not jacobians:
        kernel = _core.he_residual_only_eih if eye_in_hand else _core.he_residual_only_eth
        r = kernel(X, Y, G, C)
        return (r if scale is None else _file_unit(r, C, np.asarray(scale, dtype=np.float64))), None, None
    kernel = _core.he_residual_eih if eye_in_hand else _core.he_residual_eth
    r, J, Jg = kernel(X, Y, G, C)
    if scale is None:
        return r, J, Jg
    s = np.asarray(scale, dtype=np.float64)
    r = _file_unit(r, C, s)
    inv = 1.0 / s[..., None, None]
    J[..., 3:, :] *= inv
    Jg[..., 3:, :] *= inv
    column = np.zeros((*r.shape, 1))
    column[..., 3:, 0] = C[..., :3, 3] - r[..., 3:]  # t̂ / s = t_C - r_t
    return r, np.concatenate([J, column], axis=-1), Jg


def _file_unit(r: Array, C: Array, s: Array) -> Array:
    """The kernels' metric-chain residual ``t_C - t̂`` turned into ``t_C - t̂ / s`` (the camera file's unit).

    The kernels' rotation rows and Jacobians do not depend on ``t_C``, so the chain with
    the camera translation scaled by s needs no second kernel call: ``s t_C - t̂ = r_t +
    (s - 1) t_C``, divided by s.
    """
    out = np.array(r, dtype=np.float64)
    t_C = C[..., :3, 3]
    out[..., 3:] = t_C - (t_C - r[..., 3:]) / s[..., None]
    return out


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


def mahalanobis(
    X: Array, Y: Array, G: Array, C: Array, setup: str, noise: NoiseLevels, scale: float | None = None
) -> Array:
    """``sqrt(r_iᵀ Σ_i⁻¹ r_i)`` of every pose ``(N,)`` under the noise model (`scale`: see :func:`pose_residuals`)."""
    r, _, Jg = pose_residuals(X, Y, G, C, setup, scale=scale)
    assert Jg is not None
    w, _ = whiten(r, None, Jg, noise.variances())
    return np.sqrt(np.einsum("ni,ni->n", w, w))


def whitened_jacobians(
    X: Array, Y: Array, G: Array, C: Array, setup: str, noise: NoiseLevels, scale: float | None = None
) -> Array:
    """Each pose's whitened Jacobian ``L_i⁻¹ J_i`` ``(N, 6, 12)`` with respect to ``(α, a, β, b)``.

    ``L_i`` is the Cholesky factor of the pose's residual covariance ``Σ_i``, so pose
    i contributes the rank-6 term ``A_iᵀ A_i`` (``A_i`` its whitened Jacobian) to the
    Fisher information: :func:`fisher_information` is their sum.  Evaluated at the
    given X and Y.  With `scale` (the camera scale as an unknown, :func:`pose_residuals`):
    ``(N, 6, 13)``, the last column that of ``log s``, and `noise` in the camera file's unit.
    """
    r, J, Jg = pose_residuals(X, Y, G, C, setup, scale=scale)
    assert J is not None and Jg is not None
    _, Jw = whiten(r, J, Jg, noise.variances())
    assert Jw is not None
    return Jw


def fisher_information(
    X: Array, Y: Array, G: Array, C: Array, setup: str, noise: NoiseLevels, scale: float | None = None
) -> Array:
    """Fisher information ``(12, 12)`` of ``(α, a, β, b)`` for poses G, C under the noise model.

    Evaluated at the given X and Y (the truth, for a Cramer-Rao bound).  With `scale`
    (camera translations up to scale, :func:`pose_residuals`): ``(13, 13)`` of
    ``(α, a, β, b, log s)`` at that s, with `noise` in the camera file's unit; its
    inverse is the Cramér-Rao bound of the scaled model.
    """
    Jw = whitened_jacobians(X, Y, G, C, setup, noise, scale)
    Jf = Jw.reshape(-1, Jw.shape[-1])
    return np.asarray(Jf.T @ Jf, dtype=np.float64)
