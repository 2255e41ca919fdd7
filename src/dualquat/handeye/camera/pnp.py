"""The target's pose in one view (PnP) and its covariance from the reprojection Jacobian.

Perturbation convention (the residual convention of :mod:`dualquat.handeye.model`):
the camera measurement ``T_camera_target = [R t; 0 1]`` is perturbed as
``R -> R Exp(δω)`` (δω in the target's own frame: a right perturbation) and
``t -> t + δt`` (in the camera frame); a 6-vector or 6 x 6 covariance is ordered
``(δω, δt)``, radians and the length unit of the board.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import DegenerateMotionError, DualQuatError
from ._deps import import_opencv
from ._so3 import exp_so3, skew
from .pinhole import CameraIntrinsics, project

__all__ = ["PnPSolution", "pnp_covariance", "pose_jacobian", "refine_pose", "reprojection_errors", "solve_pnp"]

Array = NDArray[np.float64]


def _check_points(object_points: ArrayLike, pixels: ArrayLike | None = None) -> tuple[Array, Array | None]:
    P = np.asarray(object_points, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3:
        raise DualQuatError(f"Expected `object_points` to have shape (M, 3), got {P.shape}.")
    if not np.all(np.isfinite(P)):
        raise DualQuatError("`object_points` contains NaN or inf.")
    if pixels is None:
        return P, None
    uv = np.asarray(pixels, dtype=np.float64)
    if uv.shape != (len(P), 2):
        raise DualQuatError(f"Expected `pixels` to have shape ({len(P)}, 2), got {uv.shape}.")
    if not np.all(np.isfinite(uv)):
        raise DualQuatError("`pixels` contains NaN or inf.")
    return P, uv


def pose_jacobian(object_points: ArrayLike, T_camera_target: ArrayLike, camera: CameraIntrinsics) -> Array:
    """``d(u, v) / d(δω, δt)`` ``(M, 2, 6)`` of the board points' pixels at the pose (convention of the module)."""
    P, _ = _check_points(object_points)
    T = np.asarray(T_camera_target, dtype=np.float64)
    R = T[:3, :3]
    pc = P @ R.T + T[:3, 3]
    _, J_point, _ = project(pc, camera, jacobians=True)
    # p_c = R Exp(δω) P + t + δt:  d p_c = -R [P]x δω + δt
    dp = np.concatenate([-R @ skew(P), np.broadcast_to(np.eye(3), (len(P), 3, 3))], axis=-1)
    return np.asarray(J_point @ dp)


def reprojection_errors(
    object_points: ArrayLike, pixels: ArrayLike, T_camera_target: ArrayLike, camera: CameraIntrinsics
) -> Array:
    """Projected minus detected pixels ``(M, 2)``."""
    P, uv = _check_points(object_points, pixels)
    assert uv is not None
    T = np.asarray(T_camera_target, dtype=np.float64)
    pred = project(P @ T[:3, :3].T + T[:3, 3], camera)
    assert isinstance(pred, np.ndarray)
    return pred - uv


def _sigma_per_point(pixel_sigma: ArrayLike, m: int) -> Array:
    s = np.asarray(pixel_sigma, dtype=np.float64)
    if s.ndim == 0:
        s = np.full(m, float(s))
    if s.shape != (m,):
        raise DualQuatError(f"Expected `pixel_sigma` to be a number or to have shape ({m},), got {s.shape}.")
    if not np.all(np.isfinite(s) & (s > 0)):
        raise DualQuatError("Expected `pixel_sigma` to be positive and finite.")
    return s


def pnp_covariance(
    object_points: ArrayLike, T_camera_target: ArrayLike, intrinsics: CameraIntrinsics, pixel_sigma: ArrayLike
) -> Array:
    """Covariance ``(6, 6)`` of a PnP pose from the target's points, the intrinsics and the pixel noise.

    The inverse of the Gauss-Newton information ``Σ_j J_jᵀ J_j / σ_j²`` of the
    reprojection error, ``J_j = d(u_j, v_j) / d(δω, δt)`` at the pose: the Cramér-Rao
    bound of the pose for independent Gaussian pixel noise (isotropic, σ_j per point),
    and the covariance of the maximum-likelihood PnP estimate to first order.

    Parameters
    ----------
    object_points : array_like, shape (M, 3)
        The board points seen in the view, in the board frame.
    T_camera_target : array_like, shape (4, 4)
        The target's pose in the camera frame (the estimate, or the truth for a bound).
    intrinsics : CameraIntrinsics
    pixel_sigma : float or array_like, shape (M,)
        Standard deviation of the pixel noise per axis, pixels.

    Returns
    -------
    ndarray, shape (6, 6)
        Covariance of ``(δω, δt)``: ``R -> R Exp(δω)`` (target frame, radians),
        ``t -> t + δt`` (camera frame, the board's length unit), the convention of
        :mod:`dualquat.handeye.model`.

    Raises
    ------
    DegenerateMotionError
        If the points do not determine the pose (fewer than 4, or on one line).
    """
    P, _ = _check_points(object_points)
    sigma = _sigma_per_point(pixel_sigma, len(P))
    J = pose_jacobian(P, T_camera_target, intrinsics) / sigma[:, None, None]
    H = np.einsum("mia,mib->ab", J, J)
    if len(P) < 4 or np.linalg.cond(H) > 1e14:
        raise DegenerateMotionError(f"The {len(P)} points do not determine the pose (too few, or on one line).")
    cov = np.linalg.inv(H)
    return 0.5 * (cov + cov.T)


def _update(T: Array, delta: Array) -> Array:
    out = T.copy()
    out[:3, :3] = T[:3, :3] @ exp_so3(delta[:3])
    out[:3, 3] = T[:3, 3] + delta[3:]
    return out


def refine_pose(
    object_points: ArrayLike, pixels: ArrayLike, camera: CameraIntrinsics, T0: ArrayLike, max_iter: int = 30
) -> Array:
    """The pose ``(4, 4)`` that minimises the squared reprojection error, by Levenberg-Marquardt from `T0`."""
    P, uv = _check_points(object_points, pixels)
    assert uv is not None
    T = np.array(T0, dtype=np.float64)
    r = reprojection_errors(P, uv, T, camera)
    cost = float(np.sum(r**2))
    lam = 1e-3
    for _ in range(max_iter):
        J = pose_jacobian(P, T, camera).reshape(-1, 6)
        H = J.T @ J
        g = J.T @ r.ravel()
        for _ in range(10):
            delta = np.asarray(np.linalg.solve(H + lam * np.diag(np.diag(H)), -g), dtype=np.float64)
            T2 = _update(T, delta)
            r2 = reprojection_errors(P, uv, T2, camera)
            cost2 = float(np.sum(r2**2))
            if cost2 <= cost:
                break
            lam *= 10
        else:
            break
        decrease = cost - cost2
        T, r, cost, lam = T2, r2, cost2, max(lam / 10, 1e-9)
        if decrease <= 1e-10 * max(cost, 1e-300) or np.abs(delta).max() < 1e-12:
            break
    return T


class PnPSolution:
    """A view's pose with its reprojection errors.

    Attributes
    ----------
    T_camera_target : ndarray, shape (4, 4)
    errors : ndarray, shape (M, 2)
        Projected minus detected pixels at the pose.
    rms : float
        RMS of the errors' lengths, pixels.
    """

    def __init__(self, T_camera_target: Array, errors: Array) -> None:
        self.T_camera_target = T_camera_target
        self.errors = errors
        self.rms = float(np.sqrt(np.mean(np.sum(errors**2, axis=1)))) if len(errors) else float("nan")


def solve_pnp(object_points: ArrayLike, pixels: ArrayLike, camera: CameraIntrinsics) -> PnPSolution:
    """The target's pose from its planar points and their pixels: OpenCV's IPPE, then Levenberg-Marquardt.

    ``cv2.solvePnPGeneric(..., SOLVEPNP_IPPE)`` gives both poses a planar target can
    have in a view; the one with the smaller reprojection error (and the target in
    front of the camera) is refined on the reprojection error by :func:`refine_pose`
    with this module's camera model.

    Raises
    ------
    DegenerateMotionError
        Fewer than 4 points, or none of OpenCV's solutions puts the target in front.
    """
    P, uv = _check_points(object_points, pixels)
    assert uv is not None
    if len(P) < 4:
        raise DegenerateMotionError(f"PnP needs at least 4 points, got {len(P)}.")
    cv2 = import_opencv("PnP (solve_pnp)")
    dist = camera.distortion if camera.distortion.size else None
    flags = cv2.SOLVEPNP_IPPE if np.ptp(P[:, 2]) == 0 else cv2.SOLVEPNP_ITERATIVE
    _, rvecs, tvecs, _ = cv2.solvePnPGeneric(P, uv, camera.matrix, dist, flags=flags)
    starts = []
    for rvec, tvec in zip(rvecs, tvecs, strict=True):
        T = np.eye(4)
        T[:3, :3] = exp_so3(np.asarray(rvec, dtype=np.float64).ravel())
        T[:3, 3] = np.asarray(tvec, dtype=np.float64).ravel()
        if np.any((P @ T[:3, :3].T + T[:3, 3])[:, 2] <= 0):
            continue
        starts.append(PnPSolution(T, reprojection_errors(P, uv, T, camera)))
    # Refine the better of the (up to two) planar solutions, and the other one only when
    # it fits nearly as well (the two-fold ambiguity of a small or distant target).
    starts.sort(key=lambda s: s.rms)
    best: PnPSolution | None = None
    for start in starts:
        if best is not None and start.rms > 2 * starts[0].rms:
            break
        T = refine_pose(P, uv, camera, start.T_camera_target)
        solution = PnPSolution(T, reprojection_errors(P, uv, T, camera))
        if best is None or solution.rms < best.rms:
            best = solution
    if best is None:
        raise DegenerateMotionError("PnP found no pose with the target in front of the camera.")
    return best
