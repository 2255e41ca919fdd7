"""Hand-eye calibration by the reprojection error of every detected target point.

Model.  View i has the robot pose ``G_i`` (measured) and the detected pixels ``u_ij``
of board points ``P_j``.  The true robot pose is ``G_i' = [R_Gi Exp(δω_i), t_Gi + δt_i]``
(the robot's noise model of :mod:`dualquat.handeye.model`), and the camera sees the
board at

- eye-in-hand, ``G X C = Y``:  ``C_i = X⁻¹ G_i'⁻¹ Y``;
- eye-to-hand, ``X C = G Y``:  ``C_i = X⁻¹ G_i' Y``,

so ``u_ij = π(K, C_i P_j) + e_ij`` with isotropic Gaussian pixel noise ``e_ij ~ N(0,
σ_px² I₂)`` and the robot's ``δω_i ~ N(0, σ_r² I₃)``, ``δt_i ~ N(0, σ_t² I₃)``.  The
unknowns are X and Y (updated on the manifold, ``X <- [R_X Exp(α), t_X + a]``, as in
:mod:`dualquat.handeye.model`), the robot corrections ``δ_i`` (a prior term: the robot
poses' noise), and optionally the intrinsics K (``fx, fy, cx, cy`` and the distortion
coefficients).  Levenberg-Marquardt minimises

    Σ_ij ρ(|π(K, C_i P_j) - u_ij|² / σ_px²) + Σ_i |δω_i|² / σ_r² + |δt_i|² / σ_t²

with ``ρ`` a robust loss on each point (Huber by default).  The robot corrections are
eliminated from every step by the Schur complement (each touches one view only), so a
step costs one solve of the size of X, Y and K.

Noise levels.  σ_px, σ_r and σ_t not given are estimated from the data by restricted
maximum likelihood, in the form of Förstner's variance-component iteration: each
level becomes its group's weighted sum of squares divided by its redundancy
``n_k - tr(H⁻¹ H_k)`` (H the Gauss-Newton information, ``H_k`` the group's share of
it), alternating with the solve until the levels change by less than 0.1 %.  Where the
robot's noise is too small to show (the pixels limit the accuracy), its estimate goes
to the floor and the robot poses are taken as exact; where it dominates, its levels
come out of the lever arm between flange and board.

Covariance.  The covariance of ``(α, a, β, b[, K])`` is the inverse of the Schur
complement ``S`` of the information at the solution; with the intrinsics refined, the
covariance of X and Y had the intrinsics been known is ``S[:12, :12]⁻¹``, and the
difference is what the intrinsics cost.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..._rigid import invert_rigid
from ...errors import DualQuatError
from ..camera import CameraIntrinsics, project
from ..camera._so3 import exp_so3, skew

__all__ = ["POINT_LOSSES", "ReprojectionRefinement", "Views", "refine_reprojection", "reprojection_covariance"]

Array = NDArray[np.float64]

#: The robust losses on each point's reprojection error.
POINT_LOSSES = ("linear", "huber", "cauchy")
#: Threshold of the robust losses, in units of σ_px on a point's 2D error (the 99 % quantile of chi with 2 dof).
LOSS_SCALE = 3.03
#: Floors of estimated noise levels: radians for the robot's rotation, times the RMS
#: camera-to-target distance for its translation, and pixels.
ROBOT_FLOOR = 1e-9
PIXEL_FLOOR = 1e-6
#: A robot noise level whose redundancy is below this share of its 3N residuals is not
#: resolved by the data (see :func:`refine_reprojection`).
RESOLVED_SHARE = 0.02


@dataclass(frozen=True, eq=False)
class Views:
    """The observations: every detected point of every used view, flattened.

    Attributes
    ----------
    G : ndarray, shape (N, 4, 4)
        Measured robot poses ``T_base_gripper`` of the N views.
    points : ndarray, shape (Q, 3)
        Board points, in the board frame.
    pixels : ndarray, shape (Q, 2)
        Their detected pixels.
    view : ndarray of int, shape (Q,)
        The view of each point, non-decreasing, every view present.
    """

    G: Array
    points: Array
    pixels: Array
    view: NDArray[np.intp]

    @classmethod
    def from_lists(cls, G: Array, points: list[Array], pixels: list[Array]) -> Views:
        view = np.concatenate([np.full(len(p), i, dtype=np.intp) for i, p in enumerate(points)])
        return cls(np.asarray(G, dtype=np.float64), np.concatenate(points), np.concatenate(pixels), view)

    @property
    def n_views(self) -> int:
        return len(self.G)

    @property
    def starts(self) -> NDArray[np.intp]:
        """Index of each view's first point (for ``np.add.reduceat``)."""
        return np.searchsorted(self.view, np.arange(self.n_views)).astype(np.intp)


@dataclass(frozen=True, eq=False)
class ReprojectionRefinement:
    """What the refinement by reprojection error found.

    Attributes
    ----------
    X, Y : ndarray, shape (4, 4)
    camera : CameraIntrinsics
        The intrinsics used (refined if asked).
    covariance : ndarray, shape (12 + k, 12 + k)
        Covariance of ``(α, a, β, b)`` (and of the k refined intrinsics, in the order of
        ``camera.parameters``).
    covariance_known_intrinsics : ndarray, shape (12, 12) or None
        With refined intrinsics: the covariance of X and Y had the intrinsics been known.
    pixel_sigma : float
        σ_px, pixels (estimated or given).
    robot_noise : (float, float)
        ``(σ_r, σ_t)`` of the robot poses, radians and the length unit (estimated or given).
    residuals : ndarray, shape (Q, 2)
        Projected minus detected pixels of every point at the solution.
    weights : ndarray, shape (Q,)
        The robust loss' weight of every point (1 = fully used).
    corrections : ndarray, shape (N, 6)
        The robot pose corrections ``(δω_i, δt_i)`` at the solution.
    T_camera_target : ndarray, shape (N, 4, 4)
        The board's pose in each view predicted by X, Y and the corrected robot poses.
    iterations : int
        Levenberg-Marquardt iterations, all rounds of the noise estimation together.
    """

    X: Array
    Y: Array
    camera: CameraIntrinsics
    covariance: Array
    covariance_known_intrinsics: Array | None
    pixel_sigma: float
    robot_noise: tuple[float, float]
    residuals: Array
    weights: Array
    corrections: Array
    T_camera_target: Array
    iterations: int


class _Problem:
    """Residuals and Jacobian blocks of the model at given parameters."""

    def __init__(self, views: Views, setup: str, n_camera: int) -> None:
        if setup not in ("eye-in-hand", "eye-to-hand"):
            raise DualQuatError(f"Expected `setup` to be 'eye-in-hand' or 'eye-to-hand', got {setup!r}.")
        self.views = views
        self.eye_in_hand = setup == "eye-in-hand"
        self.n_camera = n_camera  # intrinsics refined (0: fixed)
        self.ng = 12 + n_camera

    def corrected_robot(self, delta: Array) -> Array:
        G = self.views.G.copy()
        G[:, :3, :3] = G[:, :3, :3] @ exp_so3(delta[:, :3])
        G[:, :3, 3] += delta[:, 3:]
        return G

    def camera_poses(self, X: Array, Y: Array, delta: Array) -> Array:
        """``C_i`` ``(N, 4, 4)`` from X, Y and the corrected robot poses."""
        G = self.corrected_robot(delta)
        Xi = invert_rigid(X)
        return Xi @ (invert_rigid(G) if self.eye_in_hand else G) @ Y

    def evaluate(
        self, X: Array, Y: Array, delta: Array, camera: CameraIntrinsics, jacobians: bool
    ) -> tuple[Array, Array | None, Array | None]:
        """Pixel errors ``(Q, 2)`` and, with `jacobians`, their blocks ``(Q, 2, ng)`` and ``(Q, 2, 6)``."""
        v = self.views.view
        P = self.views.points
        Gc = self.corrected_robot(delta)
        RG, tG = Gc[v, :3, :3], Gc[v, :3, 3]
        RX, tX, RY, tY = X[:3, :3], X[:3, 3], Y[:3, :3], Y[:3, 3]
        w = P @ RY.T + tY  # the board point in the gripper (eye-to-hand) or base (eye-in-hand) frame
        if self.eye_in_hand:
            q = np.einsum("qji,qj->qi", RG, w - tG)  # G⁻¹ w: the gripper frame
        else:
            q = np.einsum("qij,qj->qi", RG, w) + tG  # G w: the base frame
        pc = (q - tX) @ RX
        if not jacobians:
            uv = project(pc, camera)
            assert isinstance(uv, np.ndarray)
            return uv - self.views.pixels, None, None
        uv, Jp, Jc = project(pc, camera, jacobians=True)
        RXt = RX.T
        Q = len(P)
        D = np.empty((Q, 3, 18))
        D[:, :, 0:3] = skew(pc)
        D[:, :, 3:6] = -RXt
        M = RXt @ (np.swapaxes(RG, 1, 2) if self.eye_in_hand else RG)  # d p_c / d w
        D[:, :, 6:9] = -M @ (RY @ skew(P))
        D[:, :, 9:12] = M
        if self.eye_in_hand:
            D[:, :, 12:15] = RXt @ skew(q)
            D[:, :, 15:18] = -M
        else:
            D[:, :, 12:15] = -RXt @ (RG @ skew(w))
            D[:, :, 15:18] = RXt
        J = Jp @ D
        Jg = J[:, :, :12] if self.n_camera == 0 else np.concatenate([J[:, :, :12], Jc[:, :, : self.n_camera]], axis=2)
        return uv - self.views.pixels, Jg, J[:, :, 12:]


def _point_weights(r2: Array, loss: str) -> Array:
    """IRLS weights of points from their squared normalized errors ``|e|² / σ²``."""
    if loss == "linear":
        return np.ones_like(r2)
    c2 = LOSS_SCALE**2
    if loss == "huber":
        return np.where(r2 <= c2, 1.0, np.sqrt(c2 / np.maximum(r2, 1e-300)))
    return 1.0 / (1.0 + r2 / c2)


def _robust_cost(r2: Array, loss: str) -> Array:
    c2 = LOSS_SCALE**2
    if loss == "linear":
        return r2
    if loss == "huber":
        return np.where(r2 <= c2, r2, 2 * np.sqrt(c2 * r2) - c2)
    return c2 * np.log1p(r2 / c2)


@dataclass
class _Normal:
    """The normal equations in blocks: globals (X, Y, K) and one 6 x 6 block per view."""

    Hgg: Array
    Hgv: Array  # (N, ng, 6)
    Hvv: Array  # (N, 6, 6), prior included
    gg: Array
    gv: Array  # (N, 6)


def _normal_equations(
    e: Array,
    Jg: Array,
    Jv: Array,
    weights: Array,
    sigma_px: float,
    prior: Array,
    delta: Array,
    starts: NDArray[np.intp],
) -> _Normal:
    s = weights / sigma_px**2
    Jgw = Jg * s[:, None, None]
    Jvw = Jv * s[:, None, None]
    Hgg = np.einsum("qia,qib->ab", Jgw, Jg)
    Hgv = np.add.reduceat(np.einsum("qia,qib->qab", Jgw, Jv), starts, axis=0)
    Hvv = np.add.reduceat(np.einsum("qia,qib->qab", Jvw, Jv), starts, axis=0)
    gg = np.einsum("qia,qi->a", Jgw, e)
    gv = np.add.reduceat(np.einsum("qia,qi->qa", Jvw, e), starts, axis=0)
    idx = np.arange(6)
    Hvv[:, idx, idx] += prior
    gv = gv + prior * delta
    return _Normal(Hgg, Hgv, Hvv, gg, gv)


def _schur(n: _Normal, lam: float) -> tuple[Array, Array, Array]:
    """``S``, ``A_i⁻¹`` and the Schur right-hand side, with Levenberg damping ``lam`` on the diagonals."""
    Hvv = n.Hvv + lam * np.einsum("nii->ni", n.Hvv)[:, :, None] * np.eye(6)
    Ainv = np.linalg.inv(Hvv)
    BA = n.Hgv @ Ainv  # (N, ng, 6)
    S = n.Hgg + lam * np.diag(np.diag(n.Hgg)) - np.einsum("nab,ncb->ac", BA, n.Hgv)
    rhs = n.gg - np.einsum("nab,nb->a", BA, n.gv)
    return S, Ainv, rhs


def _step(n: _Normal, lam: float) -> tuple[Array, Array]:
    S, Ainv, rhs = _schur(n, lam)
    dg = np.asarray(-np.linalg.solve(S, rhs), dtype=np.float64)
    dv = -np.einsum("nab,nb->na", Ainv, n.gv + np.einsum("nca,c->na", n.Hgv, dg))
    return dg, dv


def _apply(
    X: Array, Y: Array, camera: CameraIntrinsics, dg: Array, n_camera: int
) -> tuple[Array, Array, CameraIntrinsics]:
    X2, Y2 = X.copy(), Y.copy()
    X2[:3, :3] = X[:3, :3] @ exp_so3(dg[0:3])
    X2[:3, 3] = X[:3, 3] + dg[3:6]
    Y2[:3, :3] = Y[:3, :3] @ exp_so3(dg[6:9])
    Y2[:3, 3] = Y[:3, 3] + dg[9:12]
    if n_camera:
        p = camera.parameters.copy()
        p[:n_camera] += dg[12 : 12 + n_camera]
        camera = camera.with_parameters(p)
    return X2, Y2, camera


def _prior_vector(sigma_r: float, sigma_t: float) -> Array:
    return np.array([sigma_r**-2] * 3 + [sigma_t**-2] * 3)


def _total_cost(e: Array, delta: Array, sigma_px: float, prior: Array, loss: str) -> float:
    r2 = np.sum(e**2, axis=1) / sigma_px**2
    return float(np.sum(_robust_cost(r2, loss)) + np.sum(prior * delta**2))


def _solve(
    problem: _Problem,
    X: Array,
    Y: Array,
    delta: Array,
    camera: CameraIntrinsics,
    sigma_px: float,
    prior: Array,
    loss: str,
    max_iter: int,
) -> tuple[Array, Array, Array, CameraIntrinsics, int]:
    """Levenberg-Marquardt for fixed noise levels (IRLS weights for the robust loss)."""
    starts = problem.views.starts
    lam = 1e-4
    e, Jg, Jv = problem.evaluate(X, Y, delta, camera, True)
    cost = _total_cost(e, delta, sigma_px, prior, loss)
    it = 0
    for it in range(1, max_iter + 1):  # noqa: B007 - the count is returned
        assert Jg is not None and Jv is not None
        weights = _point_weights(np.sum(e**2, axis=1) / sigma_px**2, loss)
        n = _normal_equations(e, Jg, Jv, weights, sigma_px, prior, delta, starts)
        accepted = False
        for _ in range(12):
            dg, dv = _step(n, lam)
            X2, Y2, cam2 = _apply(X, Y, camera, dg, problem.n_camera)
            d2 = delta + dv
            e2, _, _ = problem.evaluate(X2, Y2, d2, cam2, False)
            new = _total_cost(e2, d2, sigma_px, prior, loss)
            if np.isfinite(new) and new <= cost:
                accepted = True
                break
            lam *= 10
        if not accepted:
            break
        decrease = cost - new
        X, Y, delta, camera, cost = X2, Y2, d2, cam2, new
        lam = max(lam / 10, 1e-12)
        if decrease <= 1e-12 * max(cost, 1e-300) or np.abs(dg[[0, 1, 2, 6, 7, 8]]).max() < 1e-14:
            break
        e, Jg, Jv = problem.evaluate(X, Y, delta, camera, True)
    return X, Y, delta, camera, it


def _inverse_blocks(n: _Normal) -> tuple[Array, Array]:
    """``S⁻¹`` (the globals' covariance) and the diagonal 6 x 6 blocks of ``H⁻¹`` of every view."""
    S, Ainv, _ = _schur(n, 0.0)
    Sinv = np.linalg.inv(S)
    BA = n.Hgv @ Ainv  # (N, ng, 6)
    Hvv_inv = Ainv + np.einsum("nab,ac,ncd->nbd", BA, Sinv, BA)
    return np.asarray(0.5 * (Sinv + Sinv.T), dtype=np.float64), np.asarray(Hvv_inv, dtype=np.float64)


def _check_loss(loss: str) -> None:
    if loss not in POINT_LOSSES:
        raise DualQuatError(f"Expected `loss` to be one of {', '.join(POINT_LOSSES)}, got {loss!r}.")


def refine_reprojection(
    views: Views,
    setup: str,
    X0: Array,
    Y0: Array,
    camera: CameraIntrinsics,
    *,
    refine_intrinsics: bool = False,
    pixel_sigma: float | None = None,
    robot_noise: tuple[float, float] | None = None,
    loss: str = "huber",
    max_iter: int = 50,
    noise_rounds: int = 60,
) -> ReprojectionRefinement:
    """X, Y (and the intrinsics) that minimise the reprojection error of every point (see the module docstring).

    Parameters
    ----------
    views : Views
        The robot poses and the detected points of the views used.
    setup : {"eye-in-hand", "eye-to-hand"}
    X0, Y0 : ndarray, shape (4, 4)
        The start (the pose-based calibration of the PnP poses).
    camera : CameraIntrinsics
        The intrinsics (the start, with `refine_intrinsics`).
    refine_intrinsics : bool
        Refine ``camera.parameters`` (focal lengths, principal point, distortion) too.
    pixel_sigma : float, optional
        σ_px in pixels; estimated by default.
    robot_noise : (float, float), optional
        ``(σ_r, σ_t)`` of the robot poses (radians, length unit); estimated by default.
    loss : {"huber", "cauchy", "linear"}
        Robust loss on each point's error.
    """
    _check_loss(loss)
    n_camera = camera.parameters.size if refine_intrinsics else 0
    problem = _Problem(views, setup, n_camera)
    X, Y = np.array(X0, dtype=np.float64), np.array(Y0, dtype=np.float64)
    delta = np.zeros((views.n_views, 6))
    C = problem.camera_poses(X, Y, delta)
    length = float(np.sqrt(np.mean(np.sum(C[:, :3, 3] ** 2, axis=1)))) or 1.0
    floors = (ROBOT_FLOOR, ROBOT_FLOOR * length)
    # Starting levels: the pixels' own scatter at the start, a robot far below it.
    e, _, _ = problem.evaluate(X, Y, delta, camera, False)
    spx = float(pixel_sigma) if pixel_sigma is not None else max(float(np.sqrt(np.mean(e**2))), PIXEL_FLOOR)
    if robot_noise is not None:
        sr, st = (max(float(robot_noise[0]), floors[0]), max(float(robot_noise[1]), floors[1]))
    else:
        sr, st = 1e-4, 1e-4 * length
    iterations = 0
    estimate = pixel_sigma is None or robot_noise is None
    for _ in range(noise_rounds if estimate else 1):
        prior = _prior_vector(sr, st)
        X, Y, delta, camera, it = _solve(
            problem, X, Y, delta, camera, spx, prior, loss, max_iter if not estimate else 4
        )
        iterations += it
        if not estimate:
            break
        e, Jg, Jv = problem.evaluate(X, Y, delta, camera, True)
        assert Jg is not None and Jv is not None
        r2 = np.sum(e**2, axis=1) / spx**2
        weights = _point_weights(r2, loss)
        n = _normal_equations(e, Jg, Jv, weights, spx, prior, delta, views.starts)
        _, Hvv_inv = _inverse_blocks(n)
        n_params = problem.ng + 6 * views.n_views
        used_rot = float(np.sum(np.einsum("nii->ni", Hvv_inv)[:, :3]) / sr**2)
        used_tra = float(np.sum(np.einsum("nii->ni", Hvv_inv)[:, 3:]) / st**2)
        old = np.array([spx, sr, st])
        if pixel_sigma is None:
            redundancy = 2 * len(e) - (n_params - used_rot - used_tra)
            spx = max(float(np.sqrt(np.sum(weights * np.sum(e**2, axis=1)) / max(redundancy, 1.0))), PIXEL_FLOOR)
        if robot_noise is None:
            r_rot, r_tra = 3 * views.n_views - used_rot, 3 * views.n_views - used_tra
            ss_rot, ss_tra = float(np.sum(delta[:, :3] ** 2)), float(np.sum(delta[:, 3:] ** 2))
            # A level whose redundancy is a tiny share of its group is below what the pixels
            # can see: the prior alone fixes the corrections, and lowering it further
            # changes nothing; it goes to the floor (the robot poses taken as exact).
            small = RESOLVED_SHARE * 3 * views.n_views
            sr = max(float(np.sqrt(ss_rot / r_rot)) if r_rot > small else floors[0], floors[0])
            st = max(float(np.sqrt(ss_tra / r_tra)) if r_tra > small else floors[1], floors[1])
        new = np.array([spx, sr, st])
        # Converged when every level moved by less than 0.1 % (or sits at its floor).
        moved = np.abs(new - old) > 1e-3 * old
        moved[1:] &= new[1:] > np.array(floors) * 1.001
        if not moved.any():
            break
    prior = _prior_vector(sr, st)
    X, Y, delta, camera, it = _solve(problem, X, Y, delta, camera, spx, prior, loss, max_iter)
    iterations += it
    e, Jg, Jv = problem.evaluate(X, Y, delta, camera, True)
    assert Jg is not None and Jv is not None
    weights = _point_weights(np.sum(e**2, axis=1) / spx**2, loss)
    n = _normal_equations(e, Jg, Jv, weights, spx, prior, delta, views.starts)
    cov, _ = _inverse_blocks(n)
    known = None
    if n_camera:
        S, _, _ = _schur(n, 0.0)
        inv = np.linalg.inv(S[:12, :12])
        known = np.asarray(0.5 * (inv + inv.T), dtype=np.float64)
    return ReprojectionRefinement(
        X=X,
        Y=Y,
        camera=camera,
        covariance=cov,
        covariance_known_intrinsics=known,
        pixel_sigma=spx,
        robot_noise=(sr, st),
        residuals=e,
        weights=weights,
        corrections=delta,
        T_camera_target=problem.camera_poses(X, Y, delta),
        iterations=iterations,
    )


def reprojection_covariance(
    views: Views,
    setup: str,
    X: Array,
    Y: Array,
    camera: CameraIntrinsics,
    *,
    pixel_sigma: float,
    robot_noise: tuple[float, float],
    refine_intrinsics: bool = False,
) -> Array:
    """Covariance ``(12 + k, 12 + k)`` of ``(α, a, β, b[, K])`` under the model at the given parameters.

    At the truth (true X, Y, the noise-free robot poses in ``views.G``, the true camera
    and noise levels) this is the Cramér-Rao bound of the problem: no unbiased estimator
    of X and Y from these pixels and robot poses does better.
    """
    n_camera = camera.parameters.size if refine_intrinsics else 0
    problem = _Problem(views, setup, n_camera)
    delta = np.zeros((views.n_views, 6))
    e, Jg, Jv = problem.evaluate(np.asarray(X, float), np.asarray(Y, float), delta, camera, True)
    assert Jg is not None and Jv is not None
    length = float(np.sqrt(np.mean(np.sum(problem.camera_poses(X, Y, delta)[:, :3, 3] ** 2, axis=1)))) or 1.0
    prior = _prior_vector(max(robot_noise[0], ROBOT_FLOOR), max(robot_noise[1], ROBOT_FLOOR * length))
    n = _normal_equations(np.zeros_like(e), Jg, Jv, np.ones(len(e)), pixel_sigma, prior, delta, views.starts)
    cov, _ = _inverse_blocks(n)
    return cov
