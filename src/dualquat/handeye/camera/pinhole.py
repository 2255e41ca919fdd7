"""The pinhole camera with OpenCV's lens distortion: projection with analytic Jacobians, pure numpy.

A point ``p = (X, Y, Z)`` in the camera frame (z along the optical axis, x to the
image's right, y down) projects to the pixel ``(u, v)`` by OpenCV's model:

- ``x = X / Z``, ``y = Y / Z``, ``r² = x² + y²``;
- ``radial = (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶)``;
- ``x' = x radial + 2 p1 x y + p2 (r² + 2 x²) + s1 r² + s2 r⁴``,
  ``y' = y radial + p1 (r² + 2 y²) + 2 p2 x y + s3 r² + s4 r⁴``;
- ``u = fx x' + cx``, ``v = fy y' + cy``.

Pixel coordinates are OpenCV's: the centre of the top-left pixel is (0, 0).  The
distortion coefficients are in OpenCV's order ``(k1, k2, p1, p2[, k3[, k4, k5, k6[,
s1, s2, s3, s4]]])``: 0, 4, 5, 8 or 12 of them (the tilted-sensor terms τx, τy of
OpenCV's 14-coefficient model are not supported).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import DualQuatError

__all__ = ["DISTORTION_COUNTS", "DISTORTION_NAMES", "CameraIntrinsics", "project", "undistort_normalized"]

Array = NDArray[np.float64]

#: The names of the distortion coefficients, in OpenCV's order.
DISTORTION_NAMES = ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6", "s1", "s2", "s3", "s4")
#: How many distortion coefficients a camera may have.
DISTORTION_COUNTS = (0, 4, 5, 8, 12)


@dataclass(frozen=True, eq=False)
class CameraIntrinsics:
    """A pinhole camera with OpenCV's distortion (see the module docstring).

    Attributes
    ----------
    fx, fy : float
        Focal lengths in pixels.
    cx, cy : float
        Principal point in pixels (OpenCV's convention: pixel centres at integers).
    distortion : ndarray, shape (0,), (4,), (5,), (8,) or (12,)
        ``(k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4)``, as many as the model has.
    width, height : int or None
        The image size in pixels, where known.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    distortion: Array = field(default_factory=lambda: np.zeros(0))
    width: int | None = None
    height: int | None = None

    def __post_init__(self) -> None:
        for name in ("fx", "fy", "cx", "cy"):
            value = float(getattr(self, name))
            if not np.isfinite(value):
                raise DualQuatError(f"Expected the camera's `{name}` to be finite, got {value!r}.")
            object.__setattr__(self, name, value)
        if not (self.fx > 0 and self.fy > 0):
            raise DualQuatError(f"Expected positive focal lengths, got fx={self.fx!r}, fy={self.fy!r}.")
        d = np.array(self.distortion, dtype=np.float64).ravel()
        if d.size not in DISTORTION_COUNTS:
            counts = ", ".join(map(str, DISTORTION_COUNTS))
            raise DualQuatError(f"Expected {counts} distortion coefficients (OpenCV's order), got {d.size}.")
        if not np.all(np.isfinite(d)):
            raise DualQuatError("The camera's distortion coefficients contain NaN or inf.")
        d.flags.writeable = False
        object.__setattr__(self, "distortion", d)
        for name in ("width", "height"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, int(value))

    @property
    def matrix(self) -> Array:
        """The 3 x 3 camera matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def parameters(self) -> Array:
        """``(fx, fy, cx, cy, *distortion)``: the vector :func:`project`'s intrinsic Jacobian is for."""
        return np.concatenate([[self.fx, self.fy, self.cx, self.cy], self.distortion])

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """The names of :attr:`parameters`."""
        return ("fx", "fy", "cx", "cy", *DISTORTION_NAMES[: self.distortion.size])

    def with_parameters(self, parameters: ArrayLike) -> CameraIntrinsics:
        """The same camera with :attr:`parameters` replaced."""
        p = np.asarray(parameters, dtype=np.float64)
        return CameraIntrinsics(p[0], p[1], p[2], p[3], p[4:], self.width, self.height)

    def with_size(self, width: int, height: int) -> CameraIntrinsics:
        """The same camera with the image size set."""
        return CameraIntrinsics(self.fx, self.fy, self.cx, self.cy, self.distortion, width, height)

    @classmethod
    def from_matrix(
        cls, K: ArrayLike, distortion: ArrayLike = (), width: int | None = None, height: int | None = None
    ) -> CameraIntrinsics:
        """From a 3 x 3 camera matrix (no skew) and OpenCV's distortion vector."""
        K = np.asarray(K, dtype=np.float64)
        if K.shape != (3, 3):
            raise DualQuatError(f"Expected the camera matrix to have shape (3, 3), got {K.shape}.")
        if not np.all(np.isfinite(K)):
            raise DualQuatError("The camera matrix contains NaN or inf.")
        if abs(K[0, 1]) > 1e-9 * abs(K[0, 0]) or np.any(K[1:, 0] != 0) or K[2, 1] != 0 or K[2, 2] != 1:
            raise DualQuatError(
                f"Expected a camera matrix [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew), got {K.tolist()}."
            )
        d = np.asarray(distortion, dtype=np.float64).ravel()
        if d.size == 14:
            if np.any(d[12:] != 0):
                raise DualQuatError("The tilted-sensor distortion terms (tau_x, tau_y) are not supported.")
            d = d[:12]
        return cls(K[0, 0], K[1, 1], K[0, 2], K[1, 2], d, width, height)

    def __repr__(self) -> str:
        size = "" if self.width is None else f", {self.width}x{self.height}"
        dist = ", ".join(f"{n}={v:.6g}" for n, v in zip(DISTORTION_NAMES, self.distortion, strict=False))
        return (
            f"CameraIntrinsics(fx={self.fx:.6g}, fy={self.fy:.6g}, cx={self.cx:.6g}, cy={self.cy:.6g}"
            f"{', ' + dist if dist else ''}{size})"
        )


def _coefficients(distortion: Array) -> Array:
    """The 12 coefficients, zero-padded."""
    d = np.zeros(12)
    d[: distortion.size] = distortion
    return d


def _distort(x: Array, y: Array, d: Array) -> tuple[Array, Array, Array, Array, Array, Array, Array, Array]:
    """Distorted normalized coordinates and what their Jacobians need."""
    k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4 = d
    r2 = x * x + y * y
    r4 = r2 * r2
    r6 = r4 * r2
    a = 1 + k1 * r2 + k2 * r4 + k3 * r6
    b = 1 + k4 * r2 + k5 * r4 + k6 * r6
    radial = a / b
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x) + s1 * r2 + s2 * r4
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y + s3 * r2 + s4 * r4
    return xd, yd, r2, r4, r6, a, b, radial


def _distortion_jacobian(x: Array, y: Array, d: Array) -> tuple[Array, Array, Array, Array, Array, Array]:
    """``(x', y')`` and ``d(x', y') / d(x, y)`` as four arrays."""
    k1, k2, p1, p2, k3, k4, k5, k6, s1, s2, s3, s4 = d
    xd, yd, r2, r4, _, a, b, radial = _distort(x, y, d)
    da = k1 + 2 * k2 * r2 + 3 * k3 * r4
    db = k4 + 2 * k5 * r2 + 3 * k6 * r4
    drad = (da * b - a * db) / (b * b)  # d radial / d r²
    sx = s1 + 2 * s2 * r2  # d (s1 r² + s2 r⁴) / d r²
    sy = s3 + 2 * s4 * r2
    dxx = radial + 2 * x * x * drad + 2 * p1 * y + 6 * p2 * x + 2 * x * sx
    dxy = 2 * x * y * drad + 2 * p1 * x + 2 * p2 * y + 2 * y * sx
    dyx = 2 * x * y * drad + 2 * p1 * x + 2 * p2 * y + 2 * x * sy
    dyy = radial + 2 * y * y * drad + 6 * p1 * y + 2 * p2 * x + 2 * y * sy
    return xd, yd, dxx, dxy, dyx, dyy


def project(
    points: ArrayLike, camera: CameraIntrinsics, *, jacobians: bool = False
) -> Array | tuple[Array, Array, Array]:
    """Pixels ``(..., 2)`` of camera-frame points ``(..., 3)``; with `jacobians` also their derivatives.

    Parameters
    ----------
    points : array_like, shape (..., 3)
        Points in the camera frame (in front of it: Z > 0).
    camera : CameraIntrinsics
    jacobians : bool
        Also return ``d(u, v) / d(X, Y, Z)`` ``(..., 2, 3)`` and
        ``d(u, v) / d camera.parameters`` ``(..., 2, 4 + n_distortion)``.

    Returns
    -------
    uv : ndarray, shape (..., 2)
    J_point, J_camera : ndarray, only with `jacobians`
    """
    p = np.asarray(points, dtype=np.float64)
    Z = p[..., 2]
    x, y = p[..., 0] / Z, p[..., 1] / Z
    d = _coefficients(camera.distortion)
    fx, fy = camera.fx, camera.fy
    if not jacobians:
        xd, yd = _distort(x, y, d)[:2]
        return np.stack([fx * xd + camera.cx, fy * yd + camera.cy], axis=-1)
    xd, yd, dxx, dxy, dyx, dyy = _distortion_jacobian(x, y, d)
    uv = np.stack([fx * xd + camera.cx, fy * yd + camera.cy], axis=-1)
    invZ = 1.0 / Z
    J_point = np.zeros((*x.shape, 2, 3))
    # d(x, y)/d(X, Y, Z) = [[1/Z, 0, -x/Z], [0, 1/Z, -y/Z]], then the distortion, then the focal lengths.
    J_point[..., 0, 0] = fx * dxx * invZ
    J_point[..., 0, 1] = fx * dxy * invZ
    J_point[..., 0, 2] = -fx * (dxx * x + dxy * y) * invZ
    J_point[..., 1, 0] = fy * dyx * invZ
    J_point[..., 1, 1] = fy * dyy * invZ
    J_point[..., 1, 2] = -fy * (dyx * x + dyy * y) * invZ

    nd = camera.distortion.size
    J_camera = np.zeros((*x.shape, 2, 4 + nd))
    J_camera[..., 0, 0] = xd
    J_camera[..., 1, 1] = yd
    J_camera[..., 0, 2] = 1.0
    J_camera[..., 1, 3] = 1.0
    if nd:
        _, _, r2, r4, r6, a, b, _ = _distort(x, y, d)
        columns = {
            "k1": (x * r2 / b, y * r2 / b),
            "k2": (x * r4 / b, y * r4 / b),
            "p1": (2 * x * y, r2 + 2 * y * y),
            "p2": (r2 + 2 * x * x, 2 * x * y),
            "k3": (x * r6 / b, y * r6 / b),
            "k4": (-x * a * r2 / (b * b), -y * a * r2 / (b * b)),
            "k5": (-x * a * r4 / (b * b), -y * a * r4 / (b * b)),
            "k6": (-x * a * r6 / (b * b), -y * a * r6 / (b * b)),
            "s1": (r2, np.zeros_like(x)),
            "s2": (r4, np.zeros_like(x)),
            "s3": (np.zeros_like(x), r2),
            "s4": (np.zeros_like(x), r4),
        }
        for k, name in enumerate(DISTORTION_NAMES[:nd]):
            du, dv = columns[name]
            J_camera[..., 0, 4 + k] = fx * du
            J_camera[..., 1, 4 + k] = fy * dv
    return uv, J_point, J_camera


def undistort_normalized(pixels: ArrayLike, camera: CameraIntrinsics, iterations: int = 20) -> Array:
    """Undistorted normalized ``(x, y)`` ``(..., 2)`` of pixels ``(..., 2)``: the inverse of :func:`project`.

    Newton's method on the distortion from ``(x', y')`` as the start; converges to
    rounding for the distortions of real lenses within the image.
    """
    uv = np.asarray(pixels, dtype=np.float64)
    xd = (uv[..., 0] - camera.cx) / camera.fx
    yd = (uv[..., 1] - camera.cy) / camera.fy
    if camera.distortion.size == 0 or not np.any(camera.distortion):
        return np.stack([xd, yd], axis=-1)
    d = _coefficients(camera.distortion)
    x, y = xd.copy(), yd.copy()
    for _ in range(iterations):
        fx_, fy_, a, b, c, e = _distortion_jacobian(x, y, d)
        rx, ry = fx_ - xd, fy_ - yd
        det = a * e - b * c
        dx = (e * rx - b * ry) / det
        dy = (-c * rx + a * ry) / det
        x -= dx
        y -= dy
        if float(np.max(np.abs(dx) + np.abs(dy), initial=0.0)) < 1e-14:
            break
    return np.stack([x, y], axis=-1)
