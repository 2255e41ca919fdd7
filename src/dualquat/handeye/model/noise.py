"""The pose noise model's levels and their estimation by restricted maximum likelihood.

Only three noise combinations are identifiable from pose data: the camera's rotation
variance, the robot's rotation variance (through the lever arm it induces on the
translation residual and through the rotation-translation correlation), and the sum
of the two translation variances (both are isotropic in the camera frame); see
:mod:`.residuals` for the model.  They are estimated from the data by restricted
maximum likelihood (REML; Patterson and Thompson 1971, Harville 1977), alternating with
the solve for X and Y (:mod:`.refine`); or they are given.  REML maximises the
likelihood of the residuals with the 12 unknowns of X and Y (13 with a camera scale) integrated out:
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
from ..pairs import evenly_spaced

__all__ = [
    "MAX_POSES_FOR_NOISE",
    "ROUNDING_FLOOR",
    "NoiseLevels",
    "estimate_variances",
    "newton_minimize",
    "plausible_variances",
    "pose_nll",
    "variance_floor",
]

Array = NDArray[np.float64]
Objective = tuple[float, Array, Array]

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
    p = J.shape[-1]  # the unknowns: 12 (13 with a camera scale), fewer where some are held (planar)
    A = Sinv @ J  # (N, 6, p)
    H = J.reshape(6 * n, p).T @ A.reshape(6 * n, p)
    sign, logdet = np.linalg.slogdet(H)
    if sign <= 0:
        return np.inf, np.zeros(3), np.zeros((3, 3))
    Hinv = np.linalg.inv(H)
    Ut = np.swapaxes(U, -1, -2)
    E = Ut @ A  # (N, 9, p)
    Q = E @ Hinv @ np.swapaxes(E, -1, -2)  # (N, 9, 9)
    W = Ut @ Sinv @ U
    grad = -np.einsum("kaka->k", Q.sum(axis=0).reshape(3, 3, 3, 3))
    term1 = (W * Q).sum(axis=0).reshape(3, 3, 3, 3).sum(axis=(1, 3))
    HB = np.stack([Hinv @ (Ek.T @ Ek) for Ek in (E[:, 3 * k : 3 * k + 3].reshape(3 * n, p) for k in range(3))])
    term2 = np.einsum("kab,lba->kl", HB, HB)
    hess = 2 * term1 - term2
    return float(logdet), grad, 0.5 * (hess + hess.T)


def _restricted_nll(r: Array, J: Array, Jg: Array, floor: Array) -> tuple[Array, Callable[[Array], Objective]]:
    """The restricted likelihood of the residuals as a function of ``log(v_k / scale_k)``, and the scales.

    Returns ``scale`` ``(3,)`` and ``nll(x) -> (value, gradient, Hessian)``, the value
    ``Σ log det Σ_i + r_iᵀ Σ_i⁻¹ r_i + log det Σ J_iᵀ Σ_i⁻¹ J_i`` at the variances
    ``scale * exp(x)``.  The scales are the residuals' own mean squares (the rotation one
    for both rotation variances), so that a box ``|x| <= 30`` spans e^±30 around the
    data's level whatever the start.  At most :data:`MAX_POSES_FOR_NOISE` poses (an
    evenly spaced subset) enter.
    """
    if len(r) > MAX_POSES_FOR_NOISE:
        keep = evenly_spaced(len(r), MAX_POSES_FOR_NOISE)
        r, J, Jg = r[keep], J[keep], Jg[keep]
    r, Jg = np.ascontiguousarray(r), np.ascontiguousarray(Jg)
    rot, tra = float(np.mean(r[:, :3] ** 2)), float(np.mean(r[:, 3:] ** 2))
    scale = np.maximum(np.array([rot, tra, rot]), floor)

    U = np.zeros((len(r), 6, 9))
    U[:, :3, 0:3] = np.eye(3)
    U[:, 3:, 3:6] = np.eye(3)
    U[:, :, 6:9] = Jg[:, :, :3]

    def nll(log_rel: Array) -> Objective:
        var = scale * np.exp(log_rel)
        per_pose, grad, hess = _core.he_noise_nll(r, Jg, var)
        value, g_v, h_v = _restricted_term(J, U, var)
        # d/dx_k = v_k d/dv_k;  d²/dx_k dx_l = v_k v_l d²/dv_k dv_l + δ_kl v_k d/dv_k
        grad_r = var * g_v
        hess_r = var[:, None] * h_v * var[None, :] + np.diag(grad_r)
        return float(np.sum(per_pose)) + value, grad.sum(axis=0) + grad_r, hess.sum(axis=0) + hess_r

    return scale, nll


def pose_nll(r: Array, Jg: Array, var: Array) -> Array:
    """``log det Σ_i + r_iᵀ Σ_i⁻¹ r_i`` of every pose ``(N,)``: -2 log of its Gaussian density, less ``6 log 2π``.

    `r` ``(N, 6)``, `Jg` ``(N, 6, 6)`` as :func:`~.residuals.pose_residuals` gives them,
    `var` the variances ``(σ_rc², σ_t², σ_rg²)``.  Summed over poses, twice the
    negative log-likelihood of a fit: two fits of the same measurements (in the same
    units) compare by the difference of their sums (a likelihood ratio).
    """
    per_pose, _, _ = _core.he_noise_nll(
        np.ascontiguousarray(r), np.ascontiguousarray(Jg), np.asarray(var, dtype=np.float64)
    )
    return np.asarray(per_pose, dtype=np.float64)


def variance_floor(length: float) -> Array:
    """The rounding floor of the variances ``(σ_rc², σ_t², σ_rg²)`` for data of RMS camera distance `length`."""
    return np.array([ROUNDING_FLOOR**2, (ROUNDING_FLOOR * length) ** 2, ROUNDING_FLOOR**2])


#: The box of the log-variances (relative to the residuals' own scale): e^-30 is "zero".
_LOG_BOUND = 30.0


def estimate_variances(r: Array, J: Array, Jg: Array, var0: Array, floor: Array) -> Array:
    """Restricted maximum-likelihood ``(σ_rc², σ_t², σ_rg²)`` of the residuals (see the module docstring)."""
    scale, nll = _restricted_nll(r, J, Jg, floor)
    bound = _LOG_BOUND - 1.0
    x = newton_minimize(nll, np.clip(np.log(np.maximum(var0, 1e-300) / scale), -bound, bound), bound=_LOG_BOUND)
    # Rounding floor: data that agree to 1e-10 (relative) are exact, not noisy.
    return np.maximum(scale * np.exp(x), floor)


#: Splits of the rotation noise between robot and camera on the profile grid.
SPLIT_GRID = np.linspace(0.0, 1.0, 11)
#: Factors on the estimated levels tried for their upper confidence ends.
SCALE_GRID = (1.25, 1.5, 2.0, 3.0, 5.0)
#: A noise model is plausible when its profile restricted likelihood is within this of
#: the best (-2 log L): the chi-square 99 % quantile with one degree of freedom.
PROFILE_LR_BOUND = 3.841


def plausible_variances(r: Array, J: Array, Jg: Array, var: Array, floor: Array) -> list[Array]:
    """Noise models ``(σ_rc², σ_t², σ_rg²)`` at the ends of what the residuals support, beside the estimate.

    With few poses the variances are uncertain, and one direction is weakly determined:
    the split of the rotation noise between robot and camera (the estimate often sits at
    one end of it).  A decision that must hold under every noise model the data support
    (an outlier test) checks each of the returned models.  Along each direction the
    restricted likelihood is profiled (minimised over the other levels), and the end of
    its likelihood-ratio confidence set (:data:`PROFILE_LR_BOUND`) is taken:

    - the two ends of the share ``s = σ_rg² / (σ_rc² + σ_rg²)`` over :data:`SPLIT_GRID`;
    - the largest factor of :data:`SCALE_GRID` on the total rotation variance (split
      kept) and on the translation variance.

    `var` is the estimate (:func:`estimate_variances`) of the same residuals.
    """
    scale, nll = _restricted_nll(r, J, Jg, floor)
    x_hat = np.log(np.maximum(var, 1e-300) / scale)
    best = nll(np.maximum(x_hat, -_LOG_BOUND))[0]
    total = var[0] + var[2]
    share_hat = var[2] / total if total > 0 else 0.0

    def profile(A: Array, c: Array, start: Array) -> tuple[float, Array]:
        """Minimum over u of the likelihood at ``x = A u + c``, and the variances there."""

        def reduced(u: Array) -> Objective:
            value, g, h = nll(np.maximum(A @ u + c, -_LOG_BOUND))
            return value, A.T @ g, A.T @ h @ A

        u = newton_minimize(reduced, start, bound=_LOG_BOUND) if A.shape[1] else start
        x = np.maximum(A @ u + c, -_LOG_BOUND)
        return reduced(u)[0], np.maximum(scale * np.exp(x), floor)

    def rotation_axes(share: float, free_total: bool) -> tuple[Array, Array]:
        """x0, x2 from the log total rotation variance (u0, or fixed in c) and a share."""
        cols = 2 if free_total else 1
        A = np.zeros((3, cols))
        c = np.zeros(3)
        A[1, cols - 1] = 1.0  # the translation variance is always free
        log_total = np.log(max(total, 1e-300) / scale[0])
        for k, part in ((0, 1.0 - share), (2, share)):
            if part <= 0:
                c[k] = -_LOG_BOUND
            elif free_total:
                A[k, 0], c[k] = 1.0, np.log(part)
            else:
                c[k] = log_total + np.log(part)
        return A, c

    start2 = np.clip(np.array([np.log(max(total, 1e-300) / scale[0]), x_hat[1]]), -29.0, 29.0)
    splits = [profile(*rotation_axes(share, True), start2) for share in SPLIT_GRID]
    inside = [v for value, v in splits if value <= best + PROFILE_LR_BOUND]
    models = [inside[0], inside[-1]] if inside else []

    def upper(make: Callable[[float], tuple[Array, Array]], start: Array) -> Array | None:
        found = None
        for factor in SCALE_GRID:
            value, v = profile(*make(factor), start)
            if value > best + PROFILE_LR_BOUND:
                break
            found = v
        return found

    def rotation_scaled(factor: float) -> tuple[Array, Array]:
        A, c = rotation_axes(share_hat, False)
        c[[0, 2]] += np.where(c[[0, 2]] > -_LOG_BOUND, np.log(factor), 0.0)
        return A, c

    def translation_scaled(factor: float) -> tuple[Array, Array]:
        A, c = rotation_axes(share_hat, True)
        A = A[:, :1]
        c[1] = np.log(max(factor * var[1], 1e-300) / scale[1])
        return A, c

    for make, start in ((rotation_scaled, start2[1:]), (translation_scaled, start2[:1])):
        v = upper(make, np.clip(start, -29.0, 29.0))
        if v is not None:
            models.append(v)
    unique: list[Array] = []
    for v in models:
        if not any(np.allclose(v, w, rtol=1e-6, atol=0.0) for w in unique):
            unique.append(v)
    return unique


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
