"""Noise models as sums of variance components, and given per-pose covariances.

The pose model of :mod:`.residuals` puts the noise of pose i into its residual with the
covariance ``Σ_i``.  The default model has three levels (camera rotation, translation,
robot rotation; :class:`~.noise.NoiseLevels`, run by compiled kernels).  Richer sources
need more: a camera pose from PnP is far less certain along its line of sight than
across it, and an arm's joint errors move the flange by lever arms measured from the
base, not isotropically at the flange.  A :class:`ComponentModel` writes

    ``Σ_i = F_i + Σ_k v_k S_k,i``

with ``S_k,i`` the 6 x 6 shape of component k at pose i (:data:`COMPONENTS`), ``v_k`` its
variance (estimated by restricted maximum likelihood, :func:`estimate_components`), and
``F_i`` a fixed part from per-pose covariances the user gives (:class:`PoseCovariances`;
or those covariances as one more component, ``"given covariances"``, when only their
scale is to be estimated).

Components (``Jg_i`` is the robot-noise Jacobian of :func:`.residuals.pose_residuals`:
it maps the robot's body-frame rotation and base-frame translation noise into the
residual):

- ``"camera rotation"``, ``"translation"``: isotropic in the camera frame (the default
  model's; the translation is the robot's and the camera's together, which pose data
  cannot tell apart);
- ``"robot rotation"``: isotropic at the flange, through ``Jg_i``'s rotation columns;
- ``"camera line of sight"``: extra translation noise along the unit vector from the
  camera to the target's origin at each pose (PnP's depth);
- ``"robot rotation about the base"``: a rotation of the whole arm about the base origin
  (errors at the first joints), which moves the flange by ``δ x t_G``: through ``Jg_i``
  with the rotation in the body frame ``R_Gᵀ δ`` and the translation ``-[t_G]x δ``;
- ``"given covariances"``: ``C_cam,i + Jg_i C_rob,i Jg_iᵀ`` from the covariances given.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...errors import DualQuatError, ShapeError
from ..pairs import evenly_spaced
from .noise import MAX_POSES_FOR_NOISE, newton_minimize

__all__ = [
    "COMPONENTS",
    "DEFAULT_COMPONENTS",
    "ComponentModel",
    "PoseCovariances",
    "component_factors",
    "estimate_components",
    "gain_of_last_component",
    "restricted_value",
    "whiten_with",
]

Array = NDArray[np.float64]
Objective = tuple[float, Array, Array]

#: The variance components a :class:`ComponentModel` may hold (see the module docstring).
COMPONENTS = (
    "camera rotation",
    "translation",
    "robot rotation",
    "camera line of sight",
    "robot rotation about the base",
    "given covariances",
)
#: The default model's components, in the order of :meth:`NoiseLevels.variances`.
DEFAULT_COMPONENTS = ("camera rotation", "translation", "robot rotation")


@dataclass(frozen=True, eq=False)
class PoseCovariances:
    """Per-pose covariances ``(N, 6, 6)`` of the measurements, in the residual convention of :mod:`.residuals`.

    Attributes
    ----------
    camera : ndarray, shape (N, 6, 6) or None
        Of the camera pose ``T_camera_target``'s perturbation ``(δω, δt)``: rotation
        ``R -> R Exp(δω)`` (δω in the target's own frame), translation ``t -> t + δt``
        (camera frame); radians and the input's length unit.  What
        :func:`dualquat.handeye.images.pnp_covariance` returns.
    robot : ndarray, shape (N, 6, 6) or None
        Of the robot pose ``T_base_gripper``'s perturbation ``(δω, δt)``: ``R -> R Exp(δω)``
        (flange frame), ``t -> t + δt`` (base frame).
    """

    camera: Array | None = None
    robot: Array | None = None

    def __repr__(self) -> str:
        def shape(a: Array | None) -> str:
            return "None" if a is None else f"<{a.shape[0]} covariances>"

        return f"PoseCovariances(camera={shape(self.camera)}, robot={shape(self.robot)})"

    @classmethod
    def checked(cls, camera: object, robot: object, n: int) -> PoseCovariances:
        """From user input: ``(n, 6, 6)`` finite, symmetric, positive semi-definite arrays, or None."""
        out: list[Array | None] = []
        for name, value in (("camera_covariance", camera), ("robot_covariance", robot)):
            if value is None:
                out.append(None)
                continue
            arr = np.asarray(value, dtype=np.float64)
            if arr.shape != (n, 6, 6):
                raise ShapeError(f"Expected `{name}` to have shape ({n}, 6, 6) (one per pose), got {arr.shape}.")
            if not np.isfinite(arr).all():
                raise DualQuatError(f"`{name}` contains NaN or inf.")
            scale = np.maximum(np.abs(arr).max(axis=(1, 2)), 1e-300)
            asym = np.abs(arr - np.swapaxes(arr, 1, 2)).max(axis=(1, 2)) / scale
            if (asym > 1e-8).any():
                i = int(np.argmax(asym > 1e-8))
                raise DualQuatError(f"`{name}`[{i}] is not symmetric (asymmetry {asym[i]:.3g} of its largest entry).")
            low = np.linalg.eigvalsh(0.5 * (arr + np.swapaxes(arr, 1, 2)))[:, 0] / scale
            if (low < -1e-9).any():
                i = int(np.argmax(low < -1e-9))
                raise DualQuatError(f"`{name}`[{i}] is not positive semi-definite (eigenvalue {low[i]:.3g} of scale).")
            out.append(0.5 * (arr + np.swapaxes(arr, 1, 2)))
        return cls(out[0], out[1])

    def fixed_part(self, Jg: Array) -> Array:
        """``F_i = C_cam,i + Jg_i C_rob,i Jg_iᵀ`` ``(N, 6, 6)`` (zeros for a side not given)."""
        F = np.zeros((*Jg.shape[:-2], 6, 6))
        if self.camera is not None:
            F = F + self.camera
        if self.robot is not None:
            F = F + Jg @ self.robot @ np.swapaxes(Jg, -1, -2)
        return F

    def select(self, index: NDArray[np.intp]) -> PoseCovariances:
        """The covariances of the poses `index`."""
        return PoseCovariances(
            None if self.camera is None else self.camera[index], None if self.robot is None else self.robot[index]
        )


@dataclass(frozen=True, eq=False)
class ComponentModel:
    """A noise model ``Σ_i = F_i + Σ_k v_k S_k,i`` (see the module docstring).

    Attributes
    ----------
    names : tuple of str
        Its components, from :data:`COMPONENTS`.
    variances : ndarray, shape (K,)
        ``v_k`` in the order of `names` (radians², length², or a pure number for
        ``"given covariances"``).
    given : PoseCovariances or None
        The per-pose covariances: the fixed part ``F_i`` (or, with ``"given
        covariances"`` among the components, the shape of that component).
    """

    names: tuple[str, ...]
    variances: Array
    given: PoseCovariances | None = None

    def __post_init__(self) -> None:
        unknown = [n for n in self.names if n not in COMPONENTS]
        if unknown:
            raise DualQuatError(f"Unknown noise components {unknown}; expected names from {COMPONENTS}.")
        if "given covariances" in self.names and self.given is None:
            raise DualQuatError("The component 'given covariances' needs the covariances (`given`).")

    @property
    def levels(self) -> dict[str, float]:
        """Each component's standard deviation (per axis; ``"given covariances"``: the factor on their sigmas)."""
        return {n: float(np.sqrt(v)) for n, v in zip(self.names, self.variances, strict=True)}

    def describe(self, length_unit: str = "") -> str:
        """One line: each component and its level (rotations in degrees, lengths in `length_unit`)."""
        unit = f" {length_unit}" if length_unit else ""
        parts = []
        for name, level in self.levels.items():
            if name == "given covariances":
                parts.append(f"given covariances x {level:.3g}")
            elif "rotation" in name:
                parts.append(f"{name} {np.degrees(level):.3g} deg")
            else:
                parts.append(f"{name} {level:.3g}{unit}")
        if self.given is not None and "given covariances" not in self.names:
            given = [side for side, c in (("camera", self.given.camera), ("robot", self.given.robot)) if c is not None]
            parts.insert(0, f"{' and '.join(given)} covariances as given")
        return "; ".join(parts)

    def __repr__(self) -> str:
        levels = ", ".join(f"{n!r}: {v:.4g}" for n, v in self.levels.items())
        return f"ComponentModel(levels={{{levels}}}, given={self.given!r})"

    def with_variances(self, variances: Array) -> ComponentModel:
        return ComponentModel(self.names, np.asarray(variances, dtype=np.float64), self.given)

    def covariances(self, Jg: Array, G: Array, C: Array) -> Array:
        """``Σ_i`` ``(N, 6, 6)`` at the poses (robot-noise Jacobians `Jg`, poses G and C ``(N, 4, 4)``)."""
        S = component_factors(self.names, Jg, G, C, self.given)
        Sigma = np.tensordot(self.variances, S, axes=1)
        if self.given is not None and "given covariances" not in self.names:
            Sigma = Sigma + self.given.fixed_part(Jg)
        return Sigma


def _skew(v: Array) -> Array:
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return out


def component_factors(
    names: tuple[str, ...], Jg: Array, G: Array, C: Array, given: PoseCovariances | None = None
) -> Array:
    """The shapes ``S_k,i`` ``(K, N, 6, 6)`` of the components `names` at the poses (see the module docstring)."""
    n = len(Jg)
    out = np.zeros((len(names), n, 6, 6))
    for k, name in enumerate(names):
        if name == "camera rotation":
            out[k, :, :3, :3] = np.eye(3)
        elif name == "translation":
            out[k, :, 3:, 3:] = np.eye(3)
        elif name == "robot rotation":
            Jr = Jg[:, :, :3]
            out[k] = Jr @ np.swapaxes(Jr, -1, -2)
        elif name == "camera line of sight":
            t = C[:, :3, 3]
            d = t / np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)
            out[k, :, 3:, 3:] = d[:, :, None] * d[:, None, :]
        elif name == "robot rotation about the base":
            # δ about the base origin: body-frame rotation R_Gᵀ δ, base-frame translation δ x t_G.
            M = np.concatenate([np.swapaxes(G[:, :3, :3], -1, -2), -_skew(G[:, :3, 3])], axis=1)  # (N, 6, 3)
            U = Jg @ M
            out[k] = U @ np.swapaxes(U, -1, -2)
        elif name == "given covariances":
            assert given is not None
            out[k] = given.fixed_part(Jg)
    return out


def _cholesky(Sigma: Array) -> Array:
    """Batched lower Cholesky factors; a pose whose ``Σ_i`` is not positive definite is an error."""
    try:
        return np.asarray(np.linalg.cholesky(Sigma), dtype=np.float64)
    except np.linalg.LinAlgError:
        raise DualQuatError(
            "A pose's noise covariance is not positive definite: give covariances of full rank, or leave some "
            "noise levels to be estimated."
        ) from None


def whiten_with(r: Array, J: Array | None, Sigma: Array) -> tuple[Array, Array | None]:
    """``L_i⁻¹ r_i`` ``(N, 6)`` and ``L_i⁻¹ J_i`` for explicit covariances ``Σ_i = L_i L_iᵀ`` ``(N, 6, 6)``."""
    L = _cholesky(Sigma)
    if J is None:
        return np.asarray(np.linalg.solve(L, r[..., None])[..., 0], dtype=np.float64), None
    out = np.asarray(np.linalg.solve(L, np.concatenate([r[..., None], J], axis=-1)), dtype=np.float64)
    return out[..., 0], out[..., 1:]


def _restricted(r: Array, J: Array, S: Array, F: Array | None, v: Array) -> Objective:
    """REML ``Σ log det Σ_i + r_iᵀ Σ_i⁻¹ r_i + log det Σ J_iᵀ Σ_i⁻¹ J_i`` and its gradient, Hessian in ``v``.

    With ``P_i = Σ_i⁻¹``, ``a_i = P_i r_i``, ``B_i = P_i J_i`` and ``H = Σ J_iᵀ B_i``:
    ``d/dv_k = Σ tr(P S_k) - aᵀ S_k a - tr(H⁻¹ Σ B_iᵀ S_k B_i)``, and the second
    derivatives ``-tr(P S_k P S_l) + 2 aᵀ S_k P S_l a`` plus those of ``log det H``
    (``d²H/dv_k dv_l = Σ Bᵀ (S_k P S_l + S_l P S_k) B``).  Every contraction is one
    matrix product over the stacked poses.
    """
    K, n = len(v), len(r)
    Sigma = np.tensordot(v, S, axes=1) + (0.0 if F is None else F)
    try:
        Lc = np.linalg.cholesky(Sigma)
    except np.linalg.LinAlgError:
        return np.inf, np.zeros(K), np.zeros((K, K))
    P = np.linalg.inv(Sigma)
    logdet = 2.0 * np.log(np.diagonal(Lc, axis1=-2, axis2=-1)).sum()
    a = (P @ r[..., None])[..., 0]  # (N, 6)
    value = float(logdet + np.sum(r * a))
    # Every contraction over the stacked poses as one matrix product (einsum's generic
    # loops were the cost of the noise-model selection).
    PS = P[None] @ S  # (K, N, 6, 6)
    u = (S @ a[None, :, :, None])[..., 0]  # S_k a, (K, N, 6)
    Pu = (P[None] @ u[..., None])[..., 0]  # P S_k a
    g = np.trace(PS, axis1=-2, axis2=-1).sum(axis=1) - u.reshape(K, -1) @ a.reshape(-1)
    h = -(PS.reshape(K, -1) @ np.swapaxes(PS, -1, -2).reshape(K, -1).T) + 2 * (u.reshape(K, -1) @ Pu.reshape(K, -1).T)
    B = P @ J  # (N, 6, p)
    p = J.shape[-1]
    Bf = B.reshape(-1, p)
    H = J.reshape(-1, p).T @ Bf
    sign, ld = np.linalg.slogdet(H)
    if sign <= 0:
        return np.inf, np.zeros(K), np.zeros((K, K))
    Hinv = np.linalg.inv(H)
    T = (S @ B[None]).reshape(K, 6 * n, p)  # S_k B over the stacked rows
    PT = (P[None] @ (S @ B[None])).reshape(K, 6 * n, p)  # P S_k B
    dH = -(Bf.T[None] @ T)  # (K, p, p)
    # d2H[k, l] = T_kᵀ PT_l + (k <-> l), from one product of the stacked (K p, 6N) blocks.
    Tm = np.swapaxes(T, 1, 2).reshape(K * p, 6 * n)
    PTm = np.swapaxes(PT, 1, 2).reshape(K * p, 6 * n)
    d2H = (Tm @ PTm.T).reshape(K, p, K, p).transpose(0, 2, 1, 3)
    d2H = d2H + np.swapaxes(d2H, 0, 1)
    HdH = Hinv[None] @ dH  # (K, p, p)
    g = g + np.trace(HdH, axis1=-2, axis2=-1)
    h = h + (d2H * Hinv.T[None, None]).sum(axis=(2, 3)) - (HdH.reshape(K, -1) @ np.swapaxes(HdH, 1, 2).reshape(K, -1).T)
    return value + float(ld), g, 0.5 * (h + h.T)


def restricted_value(r: Array, J: Array, S: Array, F: Array | None, v: Array) -> float:
    """The restricted negative log-likelihood (up to a constant) of the residuals under ``Σ_i = F_i + Σ v_k S_k,i``."""
    return _restricted(r, J, S, F, v)[0]


def gain_of_last_component(r: Array, J: Array, S: Array, v: Array) -> float:
    """How far the restricted value would fall with the last component of `S` added, to second order.

    `v` ``(K - 1,)`` are the fitted variances of the other components; the last one
    enters at 0.  With ``g`` and ``h`` the gradient and Hessian of the value there, the
    fall is ``g² / (2 h_eff)`` along the last variance with the others refitted
    (``h_eff`` its Schur complement), and 0 when ``g >= 0`` (the component does not help
    to first order).  ``inf`` where the quadratic model says nothing (a Hessian that is
    not positive): the caller then fits the component.
    """
    value, g, h = _restricted(r, J, S, None, np.concatenate([v, [0.0]]))
    if not np.isfinite(value):
        return np.inf
    if g[-1] >= 0:
        return 0.0
    try:
        h_eff = h[-1, -1] - h[-1, :-1] @ np.linalg.solve(h[:-1, :-1], h[:-1, -1])
    except np.linalg.LinAlgError:
        return np.inf
    return float(g[-1] ** 2 / (2 * h_eff)) if h_eff > 0 else np.inf


def estimate_components(
    r: Array,
    J: Array,
    S: Array,
    F: Array | None,
    v0: Array,
    floor: Array,
    max_poses: int = MAX_POSES_FOR_NOISE,
    max_iter: int = 100,
) -> tuple[Array, float]:
    """Restricted maximum-likelihood variances ``v`` ``(K,)`` of the components `S` ``(K, N, 6, 6)``, and the value.

    Newton's method in ``log(v_k / scale_k)`` (scale: the start, floored), in a box of
    e^±30 around it; `floor` ``(K,)`` bounds each variance from below (rounding).  At
    most `max_poses` poses (evenly spaced) enter, and at most `max_iter` Newton steps.
    """
    if len(r) > max_poses:
        keep = evenly_spaced(len(r), max_poses)
        r, J, S = r[keep], J[keep], S[:, keep]
        F = None if F is None else F[keep]
    scale = np.maximum(np.asarray(v0, dtype=np.float64), floor)

    def objective(x: Array) -> Objective:
        v = scale * np.exp(x)
        value, g, h = _restricted(r, J, S, F, v)
        gx = v * g
        return value, gx, v[:, None] * h * v[None, :] + np.diag(gx)

    x = newton_minimize(objective, np.zeros(len(scale)), bound=30.0, max_iter=max_iter)
    v = np.maximum(scale * np.exp(x), floor)
    return v, restricted_value(r, J, S, F, v)


def whitener(
    model: ComponentModel, G: Array, C: Array
) -> Callable[[Array, Array | None, Array], tuple[Array, Array | None]]:
    """``whiten(r, J, Jg) -> (w, Jw)`` under `model` at the poses G, C ``(N, 4, 4)``."""

    def whiten(r: Array, J: Array | None, Jg: Array) -> tuple[Array, Array | None]:
        return whiten_with(r, J, model.covariances(Jg, G, C))

    return whiten
