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
estimated from the data by maximising the Gaussian likelihood of the residuals, with a
degrees-of-freedom correction ``6N / (6N - 12)``, alternating with the solve for X
and Y; or they are given.

Unknowns are updated on the manifold, ``X <- [R_X Exp(α), t_X + a]`` and
``Y <- [R_Y Exp(β), t_Y + b]``, by Levenberg-Marquardt with analytic Jacobians;
optional robust losses reweight whole poses by their Mahalanobis norm.  The
covariance of ``(α, a, β, b)`` is the inverse Fisher information ``(Jᵀ J)⁻¹`` of the
whitened problem at the solution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize

from .. import _core
from ..errors import DualQuatError

__all__ = ["LOSSES", "NoiseLevels", "Refinement", "fisher_information", "mahalanobis", "pose_residuals", "refine"]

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


def _skew(v: Array) -> Array:
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def _rotvec(R: Array) -> Array:
    """Rotation vectors of ``(..., 3, 3)`` rotation matrices (angle in [0, π])."""
    q = _core.mattoq(R)
    n = np.linalg.norm(q[..., 1:], axis=-1)
    angle = 2 * np.arctan2(n, q[..., 0])
    small = n < 1e-8
    scale = np.where(small, 2.0 / np.maximum(q[..., 0], 1e-300), angle / np.where(small, 1.0, n))
    return q[..., 1:] * scale[..., None]


def _exp_so3(v: Array) -> Array:
    """``Exp([v]x)`` of ``(..., 3)`` rotation vectors."""
    from ..quaternion import from_rotvec

    return _core.qtomat(from_rotvec(v))


def _left_jacobian_inv(phi: Array) -> Array:
    """``J_l⁻¹(φ)`` of SO(3), ``(..., 3, 3)``: ``log(Exp(δ) Exp(φ)) = φ + J_l⁻¹(φ) δ + O(δ²)``."""
    theta = np.linalg.norm(phi, axis=-1)
    K = _skew(phi)
    small = theta < 1e-4
    ts = np.where(small, 1.0, theta)
    coef = np.where(small, 1 / 12 + theta**2 / 720, 1 / ts**2 - (1 + np.cos(ts)) / (2 * ts * np.sin(ts)))
    return np.eye(3) - 0.5 * K + coef[..., None, None] * (K @ K)


def _split(T: Array) -> tuple[Array, Array]:
    return T[..., :3, :3], T[..., :3, 3]


def pose_residuals(
    X: Array, Y: Array, G: Array, C: Array, setup: str, jacobians: bool = True
) -> tuple[Array, Array | None, Array | None]:
    """Residuals ``(N, 6)`` of every pose, their Jacobian ``(N, 6, 12)`` and the robot-noise Jacobian ``(N, 6, 6)``.

    The Jacobian is with respect to ``(α, a, β, b)``; the robot-noise Jacobian maps
    the robot's measurement noise ``(δω_g, δt_g)`` into the residual.
    """
    RX, tX = _split(X)
    RY, tY = _split(Y)
    RG, tG = _split(G)
    RC, tC = _split(C)
    if setup == "eye-in-hand":
        Q = np.swapaxes(RG, -1, -2)  # R_G^T
        R_hat = RX.T @ Q @ RY
        d = np.einsum("nij,nj->ni", Q, tY - tG)  # target position in the gripper frame
        t_hat = np.einsum("ij,nj->ni", RX.T, d - tX)
    elif setup == "eye-to-hand":
        Q = RG
        R_hat = RX.T @ Q @ RY
        t_hat = np.einsum("ij,nj->ni", RX.T, np.einsum("nij,j->ni", RG, tY) + tG - tX)
    else:  # pragma: no cover - validated by the callers
        raise DualQuatError(f"Expected `setup` to be 'eye-in-hand' or 'eye-to-hand', got {setup!r}.")
    r_rot = _rotvec(np.swapaxes(R_hat, -1, -2) @ RC)
    r = np.concatenate([r_rot, tC - t_hat], axis=1)
    if not jacobians:
        return r, None, None
    n = len(G)
    Jl = _left_jacobian_inv(r_rot)
    J = np.zeros((n, 6, 12))
    J[:, :3, 0:3] = Jl @ np.swapaxes(R_hat, -1, -2)
    J[:, :3, 6:9] = -Jl
    J[:, 3:, 0:3] = -_skew(t_hat)
    J[:, 3:, 3:6] = RX.T
    J[:, 3:, 9:12] = -(RX.T @ Q)
    Jg = np.zeros((n, 6, 6))
    if setup == "eye-in-hand":
        Jg[:, :3, :3] = np.swapaxes(Q @ RY, -1, -2)
        Jg[:, 3:, :3] = -(RX.T @ _skew(d))
        Jg[:, 3:, 3:] = RX.T @ Q
    else:
        Jg[:, :3, :3] = -RY.T
        Jg[:, 3:, :3] = RX.T @ RG @ _skew(tY)
        Jg[:, 3:, 3:] = -RX.T
    return r, J, Jg


def _covariances(Jg: Array, var: Array) -> Array:
    """``Σ_i`` ``(N, 6, 6)`` from the robot-noise Jacobians and ``(σ_rc², σ_t², σ_rg²)``."""
    s_rc, s_t, s_rg = var
    Jr = Jg[:, :, :3]
    S = s_rg * (Jr @ np.swapaxes(Jr, -1, -2))
    S[:, :3, :3] += s_rc * np.eye(3)
    S[:, 3:, 3:] += s_t * np.eye(3)
    return S


def _whiten(r: Array, J: Array | None, S: Array) -> tuple[Array, Array | None]:
    K = np.linalg.cholesky(S)
    w = np.linalg.solve(K, r[..., None])[..., 0]
    Jw = None if J is None else np.linalg.solve(K, J)
    return w, Jw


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
        w, _ = _whiten(r, None, _covariances(Jg, var))
        m2 = np.einsum("ni,ni->n", w, w)
        return float(np.sum(_robust_weights(m2, loss) * m2))

    lam = 1e-3
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - the count is returned
        r, J, Jg = pose_residuals(X, Y, G, C, setup)
        assert J is not None and Jg is not None
        w, Jw = _whiten(r, J, _covariances(Jg, var))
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
            if cost_of(X2, Y2) <= cost:
                X, Y, lam = X2, Y2, max(lam / 10, 1e-12)
                accepted = True
                break
            lam *= 10
        step = np.abs(delta[[0, 1, 2, 6, 7, 8]]).max() if accepted else 0.0
        if not accepted or step < 1e-13:
            break
    return X, Y, it


#: The bounded quasi-Newton method of the noise estimation (scipy.optimize.minimize).
_NOISE_OPTIMIZER = "L-BFGS-B"

#: Noise levels are estimated from at most this many poses (an evenly spaced subset):
#: with 2000 poses the estimate's relative error is already about 1 %.
MAX_POSES_FOR_NOISE = 2000


def _estimate_variances(r: Array, Jg: Array, var0: Array, floor: Array) -> Array:
    """Maximum-likelihood ``(σ_rc², σ_t², σ_rg²)`` of the residuals, with the 6N / (6N - 12) correction."""
    n = len(r)
    if n > MAX_POSES_FOR_NOISE:
        keep = np.linspace(0, n - 1, MAX_POSES_FOR_NOISE).astype(np.intp)
        r, Jg = r[keep], Jg[keep]
    scale = np.array([max(var0[0], 1e-300), max(var0[1], 1e-300), max(var0[0], 1e-300)])

    Jr = Jg[:, :, :3]
    M = np.zeros((3, len(r), 6, 6))  # dΣ_i / dv_k: Σ_i = Σ_k v_k M_k,i
    M[0, :, :3, :3] = np.eye(3)
    M[1, :, 3:, 3:] = np.eye(3)
    M[2] = Jr @ np.swapaxes(Jr, -1, -2)

    def raw_nll(log_rel: Array) -> tuple[float, Array]:
        """``Σ log det Σ_i + r_iᵀ Σ_i⁻¹ r_i`` and its gradient in the log-variances."""
        var = scale * np.exp(log_rel)
        S = np.einsum("k,knij->nij", var, M)
        try:
            K = np.linalg.cholesky(S)
        except np.linalg.LinAlgError:  # a trial point far outside: reject it
            return np.inf, np.zeros(3)
        w = np.linalg.solve(K, r[..., None])[..., 0]
        logdet = 2 * np.sum(np.log(np.abs(np.diagonal(K, axis1=1, axis2=2))))
        Sinv = np.linalg.inv(S)
        u = np.einsum("nij,nj->ni", Sinv, r)
        # d/dv_k = Σ_i tr(Σ_i⁻¹ M_k,i) - u_iᵀ M_k,i u_i; times v_k for the log-variance
        grad = var * (np.einsum("nij,knji->k", Sinv, M) - np.einsum("ni,knij,nj->k", u, M, u))
        return float(logdet + np.sum(w * w)), grad

    x0 = np.log(np.maximum(var0 / scale, 1e-6))
    # Scaled to about 1 at the start, so that the optimizer's tolerances mean something
    # whatever the number of poses.
    f0 = abs(raw_nll(x0)[0]) or 1.0

    def nll(log_rel: Array) -> tuple[float, Array]:
        value, grad = raw_nll(log_rel)
        return (value / f0, grad / f0) if np.isfinite(value) else (1e30, np.zeros(3))

    res = minimize(nll, x0, jac=True, method=_NOISE_OPTIMIZER, bounds=[(-30.0, 30.0)] * 3)
    var = scale * np.exp(res.x)
    var = var * (6 * n / max(6 * n - 12, 1))  # n: all poses, as the 12 unknowns were fitted to all
    # Rounding floor: data that agree to 1e-10 (relative) are exact, not noisy.
    return np.maximum(var, floor)


def mahalanobis(X: Array, Y: Array, G: Array, C: Array, setup: str, noise: NoiseLevels) -> Array:
    """``sqrt(r_iᵀ Σ_i⁻¹ r_i)`` of every pose ``(N,)`` under the noise model."""
    r, _, Jg = pose_residuals(X, Y, G, C, setup)
    assert Jg is not None
    w, _ = _whiten(r, None, _covariances(Jg, noise.variances()))
    return np.sqrt(np.einsum("ni,ni->n", w, w))


def fisher_information(X: Array, Y: Array, G: Array, C: Array, setup: str, noise: NoiseLevels) -> Array:
    """Fisher information ``(12, 12)`` of ``(α, a, β, b)`` for poses G, C under the noise model.

    Evaluated at the given X and Y (the truth, for a Cramer-Rao bound).
    """
    r, J, Jg = pose_residuals(X, Y, G, C, setup)
    assert J is not None and Jg is not None
    _, Jw = _whiten(r, J, _covariances(Jg, noise.variances()))
    assert Jw is not None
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
            r, _, Jg = pose_residuals(X, Y, G, C, setup)
            assert Jg is not None
            new = _estimate_variances(r, Jg, var, floor)
            converged = np.all(np.abs(new - var) <= 0.01 * np.maximum(var, 1e-300))
            var = new
            if converged:
                break
        X, Y, it = _solve_xy(X, Y, G, C, setup, var, loss, max_iter)
        iters += it
        noise = NoiseLevels(float(np.sqrt(var[0])), float(np.sqrt(var[2])), float(np.sqrt(var[1])))
    r, J, Jg = pose_residuals(X, Y, G, C, setup)
    assert J is not None and Jg is not None
    w, Jw = _whiten(r, J, _covariances(Jg, var))
    assert Jw is not None
    m2 = np.einsum("ni,ni->n", w, w)
    wt = _robust_weights(m2, loss)
    H = np.einsum("n,nia,nib->ab", wt, Jw, Jw)
    cov = np.linalg.inv(H)
    return Refinement(X, Y, cov, noise, r, np.sqrt(m2), iters)
