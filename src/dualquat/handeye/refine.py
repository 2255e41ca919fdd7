"""Maximum-likelihood refinement of X and Y over the absolute poses, with its covariance.

Model (the simulator's, :mod:`dualquat.handeye.simulate`): every measured pose is the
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
maximum-likelihood estimate (to first order in the noise).

Only three noise combinations are identifiable from pose data: the camera's rotation
variance, the robot's rotation variance (through the lever arm it induces on the
translation residual and through the rotation-translation correlation), and the sum
of the two translation variances (both are isotropic in the camera frame).  They are
estimated from the data by restricted maximum likelihood (REML; Patterson and Thompson
1971, Harville 1977), alternating with the solve for X and Y; or they are given.  REML
maximises the likelihood of the residuals with the 12 unknowns of X and Y integrated
out: ``Σ log det Σ_i + r_iᵀ Σ_i⁻¹ r_i + log det(Σ J_iᵀ Σ_i⁻¹ J_i)``.  Plain maximum
likelihood underestimates each variance by the share of it that fitting X and Y
absorbs, and that share differs between the components (a uniform correction such
as ``6N / (6N - 12)`` cannot undo it); with few poses this misweights rotation against
translation.  The restricted likelihood in the three log-variances is minimised by
Newton's method with its exact gradient and Hessian.  With few poses its optimum often
puts one of the two rotation variances at (nearly) zero: the data cannot tell them
apart, and the estimate says so rather than splitting them arbitrarily.

The per-pose work (residuals and both Jacobians, the 6 x 6 Cholesky factors of
``Σ_i``, the likelihood's derivatives) runs in compiled kernels (``_core.he_*``).

Unknowns are updated on the manifold, ``X <- [R_X Exp(α), t_X + a]`` and
``Y <- [R_Y Exp(β), t_Y + b]``, by Levenberg-Marquardt with analytic Jacobians;
optional robust losses reweight whole poses by their Mahalanobis norm.  The
covariance of ``(α, a, β, b)`` is the inverse Fisher information ``(Jᵀ J)⁻¹`` of the
whitened problem at the solution.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .. import _core
from ..errors import DualQuatError

__all__ = [
    "LOSSES",
    "NoiseLevels",
    "Refinement",
    "fisher_information",
    "mahalanobis",
    "pose_residuals",
    "refine",
    "whitened_jacobians",
]

Array = NDArray[np.float64]

LOSSES = ("linear", "huber", "cauchy")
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


@dataclass(frozen=True, eq=False)
class Refinement:
    """The refined X, Y and what the refinement learnt.

    Attributes
    ----------
    X, Y : ndarray, shape (4, 4)
    covariance : ndarray, shape (12, 12)
        Covariance of the perturbations ``(α, a, β, b)`` of X and Y (rotation of X in
        its own frame, radians; translation of X; the same for Y).
    noise : NoiseLevels
    residuals : ndarray, shape (N, 6)
        ``(log(R̂ᵀ R_C), t_C - t̂)`` of every pose at the solution.
    mahalanobis : ndarray, shape (N,)
        ``sqrt(r_iᵀ Σ_i⁻¹ r_i)``: about chi with 6 degrees of freedom for inliers.
    iterations : int
    """

    X: Array
    Y: Array
    covariance: Array
    noise: NoiseLevels
    residuals: Array
    mahalanobis: Array
    iterations: int


def _exp_so3(v: Array) -> Array:
    """``Exp([v]x)`` of ``(..., 3)`` rotation vectors."""
    from ..quaternion import from_rotvec

    return _core.qtomat(from_rotvec(v))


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
    eye_in_hand = _eye_in_hand(setup)
    X, Y, G, C = (np.asarray(a, dtype=np.float64) for a in (X, Y, G, C))
    if not jacobians:
        kernel = _core.he_residual_only_eih if eye_in_hand else _core.he_residual_only_eth
        return kernel(X, Y, G, C), None, None
    kernel = _core.he_residual_eih if eye_in_hand else _core.he_residual_eth
    r, J, Jg = kernel(X, Y, G, C)
    return r, J, Jg


def _eye_in_hand(setup: str) -> bool:
    if setup not in ("eye-in-hand", "eye-to-hand"):  # pragma: no cover - validated by the callers
        raise DualQuatError(f"Expected `setup` to be 'eye-in-hand' or 'eye-to-hand', got {setup!r}.")
    return setup == "eye-in-hand"


def _whiten(r: Array, J: Array | None, Jg: Array, var: Array) -> tuple[Array, Array | None]:
    """``L_i⁻¹ r_i`` ``(N, 6)`` and ``L_i⁻¹ J_i`` ``(N, 6, 12)``, ``L_i`` the Cholesky factor of ``Σ_i``.

    One compiled kernel (``_core.he_whiten``) factors each 6 x 6 ``Σ_i`` and solves,
    for the residual and the Jacobian's columns together.
    """
    var = np.asarray(var, dtype=np.float64)
    if J is None:
        return _core.he_whiten(r[..., None], Jg, var)[..., 0], None
    out = _core.he_whiten(np.concatenate([r[..., None], J], axis=-1), Jg, var)
    return out[..., 0], out[..., 1:]


def _robust_weights(m2: Array, loss: str) -> Array:
    """IRLS weights of whole poses from their squared Mahalanobis norms (scale: chi², 6 dof, 95 %)."""
    if loss == "linear":
        return np.ones_like(m2)
    c2 = 12.59  # chi-square 95 % quantile with 6 degrees of freedom
    if loss == "huber":
        return np.where(m2 <= c2, 1.0, np.sqrt(c2 / np.maximum(m2, 1e-300)))
    return 1.0 / (1.0 + m2 / c2)  # cauchy


def _update(X: Array, Y: Array, delta: Array) -> tuple[Array, Array]:
    X2, Y2 = X.copy(), Y.copy()
    X2[:3, :3] = X[:3, :3] @ _exp_so3(delta[0:3])
    X2[:3, 3] = X[:3, 3] + delta[3:6]
    Y2[:3, :3] = Y[:3, :3] @ _exp_so3(delta[6:9])
    Y2[:3, 3] = Y[:3, 3] + delta[9:12]
    return X2, Y2


def _solve_xy(
    X: Array, Y: Array, G: Array, C: Array, setup: str, var: Array, loss: str, max_iter: int
) -> tuple[Array, Array, int]:
    """Levenberg-Marquardt on ``Σ ρ(|w_i|²)`` for fixed noise variances."""

    def cost_of(Xc: Array, Yc: Array) -> float:
        r, _, Jg = pose_residuals(Xc, Yc, G, C, setup)
        assert Jg is not None
        w, _ = _whiten(r, None, Jg, var)
        m2 = np.einsum("ni,ni->n", w, w)
        return float(np.sum(_robust_weights(m2, loss) * m2))

    lam = 1e-3
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - the count is returned
        r, J, Jg = pose_residuals(X, Y, G, C, setup)
        assert J is not None and Jg is not None
        w, Jw = _whiten(r, J, Jg, var)
        assert Jw is not None
        m2 = np.einsum("ni,ni->n", w, w)
        wt = _robust_weights(m2, loss)
        cost = float(np.sum(wt * m2))
        H = np.einsum("n,nia,nib->ab", wt, Jw, Jw)
        g = np.einsum("n,nia,ni->a", wt, Jw, w)
        accepted = False
        for _ in range(20):
            delta = np.linalg.solve(H + lam * np.diag(np.diag(H)), -g)
            X2, Y2 = _update(X, Y, delta)
            new_cost = cost_of(X2, Y2)
            if new_cost <= cost:
                X, Y, lam = X2, Y2, max(lam / 10, 1e-12)
                accepted = True
                break
            lam *= 10
        # Converged when no step lowers the cost, or one lowers it by less than a
        # relative 1e-12 (the parameters are then within ~1e-5 of their standard
        # deviations of the optimum), or the rotation steps reach rounding.
        if not accepted or cost - new_cost <= 1e-12 * cost:
            break
        if np.abs(delta[[0, 1, 2, 6, 7, 8]]).max() < 1e-13:
            break
    return X, Y, it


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


def _estimate_variances(r: Array, J: Array, Jg: Array, var0: Array, floor: Array) -> Array:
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

    x = _newton_minimize(nll, np.clip(np.log(np.maximum(var0, 1e-300) / scale), -29.0, 29.0), bound=30.0)
    var = scale * np.exp(x)
    # Rounding floor: data that agree to 1e-10 (relative) are exact, not noisy.
    return np.maximum(var, floor)


def _newton_minimize(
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


def mahalanobis(X: Array, Y: Array, G: Array, C: Array, setup: str, noise: NoiseLevels) -> Array:
    """``sqrt(r_iᵀ Σ_i⁻¹ r_i)`` of every pose ``(N,)`` under the noise model."""
    r, _, Jg = pose_residuals(X, Y, G, C, setup)
    assert Jg is not None
    w, _ = _whiten(r, None, Jg, noise.variances())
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
    _, Jw = _whiten(r, J, Jg, noise.variances())
    assert Jw is not None
    return Jw


def fisher_information(X: Array, Y: Array, G: Array, C: Array, setup: str, noise: NoiseLevels) -> Array:
    """Fisher information ``(12, 12)`` of ``(α, a, β, b)`` for poses G, C under the noise model.

    Evaluated at the given X and Y (the truth, for a Cramer-Rao bound).
    """
    Jw = whitened_jacobians(X, Y, G, C, setup, noise)
    return np.einsum("nia,nib->ab", Jw, Jw)


def refine(
    G: Array,
    C: Array,
    setup: str,
    X0: Array,
    Y0: Array,
    *,
    noise: NoiseLevels | None = None,
    noise_start: NoiseLevels | None = None,
    loss: str = "linear",
    max_iter: int = 50,
    noise_rounds: int = 4,
) -> Refinement:
    """Maximum-likelihood X and Y from ``(N, 4, 4)`` robot poses G and camera poses C.

    Parameters
    ----------
    G, C : ndarray, shape (N, 4, 4)
        ``T_base_gripper`` and ``T_camera_target`` (the inlier poses).
    setup : {"eye-in-hand", "eye-to-hand"}
    X0, Y0 : ndarray, shape (4, 4)
        Starting point (a closed-form solution).
    noise : NoiseLevels, optional
        Known noise levels; by default they are estimated from the data.
    noise_start : NoiseLevels, optional
        Starting point of the noise estimation (e.g. from an earlier refinement).
    loss : {"linear", "huber", "cauchy"}
        Robust loss on each pose's Mahalanobis norm (IRLS); "linear" is plain
        maximum likelihood.
    """
    if loss not in LOSSES:
        raise DualQuatError(f"Expected `loss` to be one of {', '.join(LOSSES)}, got {loss!r}.")
    X, Y = np.array(X0, dtype=np.float64), np.array(Y0, dtype=np.float64)
    if noise is not None:
        var = noise.variances()
        X, Y, iters = _solve_xy(X, Y, G, C, setup, var, loss, max_iter)
    else:
        r, _, Jg = pose_residuals(X, Y, G, C, setup)
        length = float(np.sqrt(np.mean(np.einsum("ni,ni->n", C[:, :3, 3], C[:, :3, 3])))) or 1.0
        floor = np.array([ROUNDING_FLOOR**2, (ROUNDING_FLOOR * length) ** 2, ROUNDING_FLOOR**2])
        if noise_start is not None:
            var = noise_start.variances()
        else:
            var = np.array([np.mean(r[:, :3] ** 2), np.mean(r[:, 3:] ** 2), 0.0])
            var[2] = 0.25 * var[0]
        var = np.maximum(var, floor)
        iters = 0
        for _ in range(noise_rounds):
            X, Y, it = _solve_xy(X, Y, G, C, setup, var, loss, max_iter)
            iters += it
            r, J, Jg = pose_residuals(X, Y, G, C, setup)
            assert J is not None and Jg is not None
            new = _estimate_variances(r, J, Jg, var, floor)
            converged = np.all(np.abs(new - var) <= 0.01 * np.maximum(var, 1e-300))
            var = new
            if converged:
                break
        X, Y, it = _solve_xy(X, Y, G, C, setup, var, loss, max_iter)
        iters += it
        noise = NoiseLevels(float(np.sqrt(var[0])), float(np.sqrt(var[2])), float(np.sqrt(var[1])))
    r, J, Jg = pose_residuals(X, Y, G, C, setup)
    assert J is not None and Jg is not None
    w, Jw = _whiten(r, J, Jg, var)
    assert Jw is not None
    m2 = np.einsum("ni,ni->n", w, w)
    wt = _robust_weights(m2, loss)
    H = np.einsum("n,nia,nib->ab", wt, Jw, Jw)
    cov = np.linalg.inv(H)
    return Refinement(X, Y, cov, noise, r, np.sqrt(m2), iters)
