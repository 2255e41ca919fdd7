"""Maximum-likelihood refinement of X and Y over the absolute poses, with its covariance.

The model and its residuals are :mod:`.residuals`; the noise levels and their
estimation :mod:`.noise`.  Unknowns are updated on the manifold, ``X <- [R_X Exp(α),
t_X + a]`` and ``Y <- [R_Y Exp(β), t_Y + b]``, by Levenberg-Marquardt with analytic
Jacobians, alternating with the noise estimation when the levels are not given;
optional robust losses reweight whole poses by their Mahalanobis norm.  The
covariance of ``(α, a, β, b)`` is the inverse Fisher information ``(Jᵀ J)⁻¹`` of the
whitened problem at the solution.  With a camera scale (``scale=``, camera translations
known up to a factor) s is a 13th unknown, updated as ``s <- s exp(σ)``, and the
covariance is that of ``(α, a, β, b, log s)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...errors import DualQuatError
from .components import ComponentModel, component_factors, estimate_components, whitener
from .noise import ROUNDING_FLOOR, NoiseLevels, estimate_variances, variance_floor
from .residuals import camera_distance, pose_residuals, whiten

__all__ = ["LOSSES", "Refinement", "component_floor", "default_levels", "free_basis", "refine"]

Array = NDArray[np.float64]

LOSSES = ("linear", "huber", "cauchy")


@dataclass(frozen=True, eq=False)
class Refinement:
    """The refined X, Y and what the refinement learnt.

    Attributes
    ----------
    X, Y : ndarray, shape (4, 4)
    covariance : ndarray, shape (12, 12), or (13, 13) with a camera scale
        Covariance of the perturbations ``(α, a, β, b)`` of X and Y (rotation of X in
        its own frame, radians; translation of X; the same for Y), and of ``log s``.
    noise : NoiseLevels
        With a camera scale, the translation level is in the camera file's unit.
    residuals : ndarray, shape (N, 6)
        ``(log(R̂ᵀ R_C), t_C - t̂)`` of every pose at the solution (``t_C - t̂ / s``,
        in the camera file's unit, with a camera scale).
    mahalanobis : ndarray, shape (N,)
        ``sqrt(r_iᵀ Σ_i⁻¹ r_i)``: about chi with 6 degrees of freedom for inliers.
    iterations : int
    model : ComponentModel or None
        The noise model with its fitted levels, when it is not the default three-level
        one (given per-pose covariances, or a richer model, :mod:`.components`); then
        `noise` holds the default levels where the model has them (0 otherwise).
    scale : float or None
        The camera scale s (``t_camera_metric = s t_camera_file``) when it was
        estimated; None for metric camera poses.
    """

    X: Array
    Y: Array
    covariance: Array
    noise: NoiseLevels
    residuals: Array
    mahalanobis: Array
    iterations: int
    model: ComponentModel | None = None
    scale: float | None = None


def _exp_so3(v: Array) -> Array:
    """``Exp([v]x)`` of one rotation vector ``(3,)``, by Rodrigues' formula.

    Called twice per Levenberg-Marquardt trial step: the lean formula, not the
    validated :func:`dualquat.quaternion.from_rotvec` (the same matrix to rounding).
    """
    K = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    theta = float(np.sqrt(v @ v))
    if theta < 1e-8:  # second order: the next terms are below rounding
        return np.eye(3) + K + 0.5 * (K @ K)
    return np.eye(3) + (np.sin(theta) / theta) * K + ((1.0 - np.cos(theta)) / theta**2) * (K @ K)


def _robust_weights(m2: Array, loss: str) -> Array:
    """IRLS weights of whole poses from their squared Mahalanobis norms (scale: chi², 6 dof, 95 %)."""
    if loss == "linear":
        return np.ones_like(m2)
    c2 = 12.59  # chi-square 95 % quantile with 6 degrees of freedom
    if loss == "huber":
        return np.where(m2 <= c2, 1.0, np.sqrt(c2 / np.maximum(m2, 1e-300)))
    return 1.0 / (1.0 + m2 / c2)  # cauchy


def _update(X: Array, Y: Array, scale: float | None, delta: Array) -> tuple[Array, Array, float | None]:
    X2, Y2 = X.copy(), Y.copy()
    X2[:3, :3] = X[:3, :3] @ _exp_so3(delta[0:3])
    X2[:3, 3] = X[:3, 3] + delta[3:6]
    Y2[:3, :3] = Y[:3, :3] @ _exp_so3(delta[6:9])
    Y2[:3, 3] = Y[:3, 3] + delta[9:12]
    return X2, Y2, None if scale is None else scale * float(np.exp(delta[12]))


class _NormalEquations(NamedTuple):
    r: Array  # (N, 6) residuals
    m2: Array  # (N,) squared Mahalanobis norms
    cost: float  # Σ ρ(m2)
    H: Array  # (12, 12) Gauss-Newton information, robust weights included (13 with a scale)
    g: Array  # (12,) gradient


def free_basis(fixed: Array | None) -> Array | None:
    """An orthonormal basis ``(12, 12 - k)`` of the perturbations that keep the ``(k, 12)`` functionals `fixed`."""
    if fixed is None:
        return None
    F = np.atleast_2d(np.asarray(fixed, dtype=np.float64))
    _, s, vt = np.linalg.svd(F)
    rank = int(np.sum(s > 1e-12 * s[0]))
    return np.asarray(vt[rank:].T, dtype=np.float64)


def _with_scale(basis: Array | None, scale: float | None) -> Array | None:
    """`basis` ``(12, p)`` extended by the camera scale's free coordinate ``(13, p + 1)`` when there is a scale."""
    if basis is None or scale is None:
        return basis
    out = np.zeros((13, basis.shape[1] + 1))
    out[:12, :-1] = basis
    out[12, -1] = 1.0
    return out


#: ``whiten(r, J, Jg) -> (L⁻¹ r, L⁻¹ J)`` under the noise model of a refinement.
Whitener = Callable[[Array, Array | None, Array], tuple[Array, Array | None]]


def _levels_whitener(var: Array) -> Whitener:
    """The default model's whitening (compiled kernels) at the variances ``(σ_rc², σ_t², σ_rg²)``."""
    return lambda r, J, Jg: whiten(r, J, Jg, var)


def _normal_equations(
    X: Array,
    Y: Array,
    G: Array,
    C: Array,
    setup: str,
    white: Whitener,
    loss: str,
    basis: Array | None = None,
    scale: float | None = None,
) -> _NormalEquations:
    """The whitened, robustly weighted Gauss-Newton system at X, Y (and the scale), in `basis` coordinates if given."""
    r, J, Jg = pose_residuals(X, Y, G, C, setup, scale=scale)
    assert J is not None and Jg is not None
    w, Jw = white(r, J, Jg)
    assert Jw is not None
    if basis is not None:
        Jw = Jw @ basis
    m2 = np.einsum("ni,ni->n", w, w)
    wt = _robust_weights(m2, loss)
    # One matrix product each over the stacked rows (einsum's loops cost more than the kernels).
    p = Jw.shape[-1]
    Jf = Jw.reshape(-1, p)
    wJ = (Jw * wt[:, None, None]).reshape(-1, p)
    H = wJ.T @ Jf
    g = wJ.T @ w.reshape(-1)
    return _NormalEquations(r, m2, float(np.sum(wt * m2)), H, g)


def _solve_xy(
    X: Array,
    Y: Array,
    G: Array,
    C: Array,
    setup: str,
    white: Whitener,
    loss: str,
    max_iter: int,
    basis: Array | None = None,
    scale: float | None = None,
) -> tuple[Array, Array, float | None, int]:
    """Levenberg-Marquardt on ``Σ ρ(|w_i|²)`` for a fixed noise model (steps within `basis` if given).

    With a camera `scale`, ``log s`` is the 13th unknown (and `basis` is 13 rows tall).
    """

    def cost_of(Xc: Array, Yc: Array, sc: float | None) -> float:
        r, _, Jg = pose_residuals(Xc, Yc, G, C, setup, scale=sc)
        assert Jg is not None
        w, _ = white(r, None, Jg)
        m2 = np.einsum("ni,ni->n", w, w)
        return float(np.sum(_robust_weights(m2, loss) * m2))

    lam = 1e-3
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - the count is returned
        eq = _normal_equations(X, Y, G, C, setup, white, loss, basis, scale)
        cost, H, g = eq.cost, eq.H, eq.g
        accepted = False
        for _ in range(20):
            delta = np.asarray(np.linalg.solve(H + lam * np.diag(np.diag(H)), -g), dtype=np.float64)
            if basis is not None:
                delta = basis @ delta
            X2, Y2, s2 = _update(X, Y, scale, delta)
            new_cost = cost_of(X2, Y2, s2)
            if new_cost <= cost:
                X, Y, scale, lam = X2, Y2, s2, max(lam / 10, 1e-12)
                accepted = True
                break
            lam *= 10
        # Converged when no step lowers the cost, or one lowers it by less than a
        # relative 1e-12 (the parameters are then within ~1e-5 of their standard
        # deviations of the optimum), or the rotation steps reach rounding.
        if not accepted or cost - new_cost <= 1e-12 * cost:
            break
        if np.abs(delta[[0, 1, 2, 6, 7, 8, *range(12, len(delta))]]).max() < 1e-13:
            break
    return X, Y, scale, it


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
    fixed: Array | None = None,
    model: ComponentModel | None = None,
    scale: float | None = None,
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
    fixed : ndarray, shape (k, 12), optional
        Linear functionals of the perturbation ``(α, a, β, b)`` held at their starting
        values: the steps stay in the null space of these rows (for motions about one
        axis, X's translation along the axis, which the data do not determine).  The
        covariance is then zero along them and the noise's restricted likelihood counts
        ``12 - k`` unknowns.
    model : ComponentModel, optional
        A noise model of variance components (:mod:`.components`): per-pose covariances
        given, or a richer model than the default; its variances are the start and are
        estimated from the data by restricted maximum likelihood (all of them: a model
        with no components, given covariances only, is used as it is).
    scale : float, optional
        The camera's translations are known up to a factor (``t_metric = s t_C``):
        the starting value of s (positive, e.g. from
        :func:`~dualquat.handeye.closed_form.andreff_scaled.solve_andreff_scaled`),
        estimated with X and Y as a 13th unknown.  `noise` (given or estimated) and the
        translation-like levels of `model` are then in the camera file's unit.  None
        (the default): C is metric.
    """
    if loss not in LOSSES:
        raise DualQuatError(f"Expected `loss` to be one of {', '.join(LOSSES)}, got {loss!r}.")
    if scale is not None and not (np.isfinite(scale) and scale > 0):
        raise DualQuatError(f"Expected `scale` to be a positive finite number, got {scale!r}.")
    s = None if scale is None else float(scale)
    basis = _with_scale(free_basis(fixed), s)
    X, Y = np.array(X0, dtype=np.float64), np.array(Y0, dtype=np.float64)
    if model is not None:
        if noise is not None:
            raise DualQuatError("Give either `noise` (the default model's levels) or a `model`, not both.")
        return _refine_components(G, C, setup, X, Y, model, loss, max_iter, noise_rounds, basis, s)
    if noise is not None:
        var = noise.variances()
        X, Y, s, iters = _solve_xy(X, Y, G, C, setup, _levels_whitener(var), loss, max_iter, basis, s)
    else:
        r, _, Jg = pose_residuals(X, Y, G, C, setup, scale=s)
        floor = variance_floor(camera_distance(C))
        if noise_start is not None:
            var = noise_start.variances()
        else:
            var = np.array([np.mean(r[:, :3] ** 2), np.mean(r[:, 3:] ** 2), 0.0])
            var[2] = 0.25 * var[0]
        var = np.maximum(var, floor)
        iters = 0
        for _ in range(noise_rounds):
            X, Y, s, it = _solve_xy(X, Y, G, C, setup, _levels_whitener(var), loss, max_iter, basis, s)
            iters += it
            r, J, Jg = pose_residuals(X, Y, G, C, setup, scale=s)
            assert J is not None and Jg is not None
            new = estimate_variances(r, J if basis is None else J @ basis, Jg, var, floor)
            converged = np.all(np.abs(new - var) <= 0.01 * np.maximum(var, 1e-300))
            var = new
            if converged:
                break
        X, Y, s, it = _solve_xy(X, Y, G, C, setup, _levels_whitener(var), loss, max_iter, basis, s)
        iters += it
        noise = NoiseLevels(float(np.sqrt(var[0])), float(np.sqrt(var[2])), float(np.sqrt(var[1])))
    return _finish(X, Y, G, C, setup, _levels_whitener(var), loss, basis, noise, iters, None, s)


def _finish(
    X: Array,
    Y: Array,
    G: Array,
    C: Array,
    setup: str,
    white: Whitener,
    loss: str,
    basis: Array | None,
    noise: NoiseLevels,
    iters: int,
    model: ComponentModel | None,
    scale: float | None = None,
) -> Refinement:
    """The refinement's record at the solution: covariance from the Fisher information, residuals, norms."""
    eq = _normal_equations(X, Y, G, C, setup, white, loss, basis, scale)
    cov = np.linalg.inv(eq.H) if basis is None else basis @ np.linalg.inv(eq.H) @ basis.T
    return Refinement(X, Y, np.asarray(cov, dtype=np.float64), noise, eq.r, np.sqrt(eq.m2), iters, model, scale)


def component_floor(names: tuple[str, ...], length: float) -> Array:
    """The rounding floor of each component's variance (radians², lengths², or a pure number)."""
    rot, tra = ROUNDING_FLOOR**2, (ROUNDING_FLOOR * length) ** 2
    table = {"camera line of sight": tra, "translation": tra, "given covariances": 1e-20}
    return np.array([table.get(n, rot) for n in names])


def default_levels(model: ComponentModel) -> NoiseLevels:
    """The default model's levels that a component model holds (0 for those it does not)."""
    levels = model.levels
    return NoiseLevels(
        levels.get("camera rotation", 0.0), levels.get("robot rotation", 0.0), levels.get("translation", 0.0)
    )


def _refine_components(
    G: Array,
    C: Array,
    setup: str,
    X: Array,
    Y: Array,
    model: ComponentModel,
    loss: str,
    max_iter: int,
    noise_rounds: int,
    basis: Array | None,
    scale: float | None = None,
) -> Refinement:
    """:func:`refine` under a :class:`ComponentModel`: LM alternating with the components' REML estimate."""
    floor = component_floor(model.names, camera_distance(C))
    iters = 0
    for _ in range(noise_rounds if model.names else 0):
        X, Y, scale, it = _solve_xy(X, Y, G, C, setup, whitener(model, G, C), loss, max_iter, basis, scale)
        iters += it
        r, J, Jg = pose_residuals(X, Y, G, C, setup, scale=scale)
        assert J is not None and Jg is not None
        S = component_factors(model.names, Jg, G, C, model.given)
        F = None
        if model.given is not None and "given covariances" not in model.names:
            F = model.given.fixed_part(Jg)
        new, _ = estimate_components(r, J if basis is None else J @ basis, S, F, model.variances, floor)
        converged = np.all(np.abs(new - model.variances) <= 0.01 * np.maximum(model.variances, 1e-300))
        model = model.with_variances(new)
        if converged:
            break
    X, Y, scale, it = _solve_xy(X, Y, G, C, setup, whitener(model, G, C), loss, max_iter, basis, scale)
    iters += it
    white = whitener(model, G, C)
    return _finish(X, Y, G, C, setup, white, loss, basis, default_levels(model), iters, model, scale)
