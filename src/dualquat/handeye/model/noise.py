"""The pose noise model's levels and their estimation by restricted maximum likelihood.

Only three noise combinations are identifiable from pose data: the camera's rotation
variance, the robot's rotation variance (through the lever arm it induces on the
translation residual and through the rotation-translation correlation), and the sum
of the two translation variances (both are isotropic in the camera frame); see
:mod:`.residuals` for the model.  They are estimated from the data by restricted
maximum likelihood (REML; Patterson and Thompson 1971, Harville 1977), alternating with
the solve for X and Y (:mod:`.refine`); or they are given.  REML maximises the
likelihood of the residuals with the 12 unknowns of X and Y integrated out:
``Σ log det Σ_i + r_iᵀ Σ_i⁻¹ r_i + log det(Σ J_iᵀ Σ_i⁻¹ J_i)``.  Plain maximum
likelihood underestimates each variance by the share of it that fitting X and Y
absorbs, and that share differs between the components (a uniform correction such
as ``6N / (6N - 12)`` cannot undo it); with few poses this misweights rotation against
translation.  The restricted likelihood in the three log-variances is minimised by
Newton's method with its exact gradient and Hessian (the per-pose terms in the
compiled kernel ``_core.he_noise_nll``).  With few poses its optimum often puts one
of the two rotation variances at (nearly) zero: the data cannot tell them apart, and
the estimate says so rather than splitting them arbitrarily.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ... import _core

__all__ = ["MAX_POSES_FOR_NOISE", "ROUNDING_FLOOR", "NoiseLevels", "estimate_variances", "newton_minimize"]

Array = NDArray[np.float64]

#: Relative size of residuals that are rounding, not noise: estimated noise levels never
#: go below it (radians, and times the RMS camera-to-target distance for lengths).
ROUNDING_FLOOR = 1e-10


@dataclass(frozen=True)
class NoiseLevels:
    """Standard deviations of the pose noise (per axis), as estimated or as given.

    Attributes
    ----------
    camera_rotation : float
        σ_rc, radians.
    robot_rotation : float
        σ_rg, radians.
    translation : float
        ``sqrt(σ_tc² + σ_tg²)``, the combined translation noise per axis, in the
        input's length unit (the robot's and the camera's translation noise cannot be
        told apart from pose data: both are isotropic in the camera frame).
    """

    camera_rotation: float
    robot_rotation: float
    translation: float

    @classmethod
    def from_sides(cls, robot: tuple[float, float], camera: tuple[float, float]) -> NoiseLevels:
        """From (rotation σ, translation σ) of the robot and of the camera."""
        return cls(float(camera[0]), float(robot[0]), float(np.hypot(robot[1], camera[1])))

    def variances(self) -> Array:
        """``(σ_rc², σ_t², σ_rg²)``."""
        return np.array([self.camera_rotation**2, self.translation**2, self.robot_rotation**2])


#: Noise levels are estimated from at most this many poses (an evenly spaced subset):
#: with 2000 poses the estimate's relative error is already about 1 %.
MAX_POSES_FOR_NOISE = 2000


def _restricted_term(J: Array, U: Array, var: Array) -> tuple[float, Array, Array]:
    """``log det H``, ``H = Σ J_iᵀ Σ_i⁻¹ J_i``, with its gradient and Hessian in the variances ``(σ_rc², σ_t², σ_rg²)``.

    `U` ``(N, 6, 9)`` stacks the three ``6 x 3`` factors of ``dΣ_i / dv_k = U_k,i U_k,iᵀ``
    (camera rotation rows, translation rows, robot rotation Jacobian).  With
    ``E_k,i = U_k,iᵀ Σ_i⁻¹ J_i``: ``dH/dv_k = -Σ_i E_k,iᵀ E_k,i`` and ``d²H/dv_k dv_l =
    Σ_i E_k,iᵀ W_kl,i E_l,i + (k <-> l)``, ``W_kl,i = U_k,iᵀ Σ_i⁻¹ U_l,i``; so, with
    ``Q_i = E_i H⁻¹ E_iᵀ``, ``d log det H / dv_k = -Σ_i tr Q_kk,i`` and ``d² log det H /
    dv_k dv_l = 2 Σ_i <W_kl,i, Q_kl,i> - tr(H⁻¹ dH/dv_k H⁻¹ dH/dv_l)``.
    """
    n = len(J)
    S = var[2] * (U[:, :, 6:] @ np.swapaxes(U[:, :, 6:], -1, -2))
    S[:, :3, :3] += var[0] * np.eye(3)
    S[:, 3:, 3:] += var[1] * np.eye(3)
    Sinv = np.linalg.inv(S)
    A = Sinv @ J  # (N, 6, 12)
    H = J.reshape(6 * n, 12).T @ A.reshape(6 * n, 12)
    sign, logdet = np.linalg.slogdet(H)
    if sign <= 0:
        return np.inf, np.zeros(3), np.zeros((3, 3))
    Hinv = np.linalg.inv(H)
    Ut = np.swapaxes(U, -1, -2)
    E = Ut @ A  # (N, 9, 12)
    Q = E @ Hinv @ np.swapaxes(E, -1, -2)  # (N, 9, 9)
    W = Ut @ Sinv @ U
    grad = -np.einsum("kaka->k", Q.sum(axis=0).reshape(3, 3, 3, 3))
    term1 = (W * Q).sum(axis=0).reshape(3, 3, 3, 3).sum(axis=(1, 3))
    HB = np.stack([Hinv @ (Ek.T @ Ek) for Ek in (E[:, 3 * k : 3 * k + 3].reshape(3 * n, 12) for k in range(3))])
    term2 = np.einsum("kab,lba->kl", HB, HB)
    hess = 2 * term1 - term2
    return float(logdet), grad, 0.5 * (hess + hess.T)


def estimate_variances(r: Array, J: Array, Jg: Array, var0: Array, floor: Array) -> Array:
    """Restricted maximum-likelihood ``(σ_rc², σ_t², σ_rg²)`` of the residuals (see the module docstring)."""
    n = len(r)
    if n > MAX_POSES_FOR_NOISE:
        keep = np.linspace(0, n - 1, MAX_POSES_FOR_NOISE).astype(np.intp)
        r, J, Jg = r[keep], J[keep], Jg[keep]
    r, Jg = np.ascontiguousarray(r), np.ascontiguousarray(Jg)
    # The variables are log(v_k / scale_k), scale_k the residuals' own mean squares
    # (the rotation one for both rotation variances), so that the box |x| <= 30 spans
    # e^±30 around the data's level whatever the start, and the start only starts.
    rot, tra = float(np.mean(r[:, :3] ** 2)), float(np.mean(r[:, 3:] ** 2))
    scale = np.maximum(np.array([rot, tra, rot]), floor)

    U = np.zeros((len(r), 6, 9))
    U[:, :3, 0:3] = np.eye(3)
    U[:, 3:, 3:6] = np.eye(3)
    U[:, :, 6:9] = Jg[:, :, :3]

    def nll(log_rel: Array) -> tuple[float, Array, Array]:
        """``Σ log det Σ_i + r_iᵀ Σ_i⁻¹ r_i + log det Σ J_iᵀ Σ_i⁻¹ J_i``, gradient and Hessian in log-variances."""
        var = scale * np.exp(log_rel)
        per_pose, grad, hess = _core.he_noise_nll(r, Jg, var)
        value, g_v, h_v = _restricted_term(J, U, var)
        # d/dx_k = v_k d/dv_k;  d²/dx_k dx_l = v_k v_l d²/dv_k dv_l + δ_kl v_k d/dv_k
        grad_r = var * g_v
        hess_r = var[:, None] * h_v * var[None, :] + np.diag(grad_r)
        return float(np.sum(per_pose)) + value, grad.sum(axis=0) + grad_r, hess.sum(axis=0) + hess_r

    x = newton_minimize(nll, np.clip(np.log(np.maximum(var0, 1e-300) / scale), -29.0, 29.0), bound=30.0)
    var = scale * np.exp(x)
    # Rounding floor: data that agree to 1e-10 (relative) are exact, not noisy.
    return np.maximum(var, floor)


def newton_minimize(
    f: Callable[[Array], tuple[float, Array, Array]], x: Array, bound: float, max_iter: int = 100
) -> Array:
    """Minimise a smooth function of a few variables in the box ``|x_k| <= bound`` by damped Newton steps.

    `f` returns the value, the gradient and the Hessian.  Variables at a bound that the
    gradient pushes outwards are held there (an active set).  Where the Hessian is not
    positive definite it is shifted by a multiple of the identity (Levenberg); each step
    is at most 2 long (the variables are log-variances: a factor e² per step) and is
    halved until the value decreases (Armijo).  Stops when a step changes no variable
    by more than 1e-8 (a relative 1e-8 of each variance) or the value by no more than a
    relative 1e-12, or the value stops decreasing.
    """
    value, grad, hess = f(x)
    for _ in range(max_iter):
        # Variables held at a bound by a gradient pointing outwards stay there.
        free = ~(((x <= -bound) & (grad > 0)) | ((x >= bound) & (grad < 0)))
        if not free.any():
            break
        Hf = hess[np.ix_(free, free)]
        shift = 0.0
        scale = max(float(np.abs(np.diag(Hf)).max()), 1e-300)
        while True:
            try:
                K = np.linalg.cholesky(Hf + shift * np.eye(len(Hf)))
                break
            except np.linalg.LinAlgError:
                shift = max(2 * shift, 1e-10 * scale)
        step = np.zeros_like(x)
        step[free] = -np.linalg.solve(K.T, np.linalg.solve(K, grad[free]))
        length = float(np.linalg.norm(step))
        if length > 2.0:
            step *= 2.0 / length
        slope = float(grad @ step)
        t = 1.0
        for _ in range(40):
            trial = np.clip(x + t * step, -bound, bound)
            v, g, h = f(trial)
            if np.isfinite(v) and v <= value + 1e-4 * t * slope:
                break
            t *= 0.5
        else:
            return x  # no decrease along a descent direction: at the optimum to rounding
        moved = float(np.abs(trial - x).max())
        decrease = value - v
        x, value, grad, hess = trial, v, g, h
        # A step that lowers the value by a relative 1e-12 or less is rounding, not
        # progress: in a flat direction (a variance at zero) steps would otherwise
        # wander at that level until max_iter.
        if moved < 1e-8 or decrease <= 1e-12 * abs(value):
            break
    return x
