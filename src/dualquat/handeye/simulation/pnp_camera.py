"""A camera that measures the target's pose by PnP, as real cameras do: the simulator's ``camera_model="pnp"``.

The target is a planar board of points (by default the inner corners of a 9 x 6
chessboard of 25 mm squares, centred on the target's origin in its xy plane; the
target's +z axis points out of the face the camera sees).  Each view projects the
points through a pinhole camera (:mod:`dualquat.handeye.camera`, OpenCV's distortion
model; by default 1280 x 1024 pixels, a 1400 px focal length, no distortion), adds
independent Gaussian noise of ``pixel_noise`` pixels to each pixel coordinate, and
solves PnP (:func:`dualquat.handeye.camera.solve_pnp`: OpenCV's IPPE, then
Levenberg-Marquardt on the reprojection error).  The error of such a pose is what real
PnP poses have: anisotropic (largest along the line of sight), pose dependent, and
correlated between rotation and translation.  Its covariance to first order is
:func:`dualquat.handeye.camera.pnp_covariance` at the true pose, in the residual
convention of :mod:`dualquat.handeye.model`: ``(δω, δt)`` with ``R -> R Exp(δω)`` (δω in
the target frame) and ``t -> t + δt`` (δt in the camera frame).

A view counts only if the whole board is in the image (every point in front of the
camera and at least ``margin`` pixels inside the image's border) and not seen more
obliquely than ``max_obliquity_deg``; the simulator redraws the stations that fail.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import DualQuatError
from ..camera import CameraIntrinsics, pnp_covariance, project, solve_pnp

__all__ = ["DEFAULT_INTRINSICS", "PnPCamera", "chessboard_points"]

Array = NDArray[np.float64]

#: The default camera: 1280 x 1024 pixels, a 1400 px focal length (a 49 x 40 degree
#: field of view), the principal point at the image centre, no distortion.
DEFAULT_INTRINSICS = CameraIntrinsics(1400.0, 1400.0, 639.5, 511.5, width=1280, height=1024)


def chessboard_points(columns: int = 9, rows: int = 6, square: float = 0.025) -> Array:
    """The ``(columns * rows, 3)`` inner corners of a chessboard, centred on the origin of its xy plane (z = 0).

    Row-major: x (``columns`` corners, ``square`` apart) varies fastest, then y.
    """
    x = (np.arange(columns) - (columns - 1) / 2) * square
    y = (np.arange(rows) - (rows - 1) / 2) * square
    gx, gy = np.meshgrid(x, y)
    return np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size)], axis=-1)


@dataclass(frozen=True, eq=False, repr=False)
class PnPCamera:
    """The PnP camera of ``simulate(..., camera_model=PnPCamera(...))`` (``"pnp"``: all defaults).

    Attributes
    ----------
    intrinsics : CameraIntrinsics, optional
        The camera, with its image size; default :data:`DEFAULT_INTRINSICS`.
    target_points : array_like, shape (M, 3), optional
        The board's points in the target frame (at least 4, not all on one line), in
        the scene's ``units``; default the inner corners of a 9 x 6 chessboard of 25 mm
        squares centred on the target's origin (:func:`chessboard_points`).
    pixel_noise : float, default 0
        Standard deviation of each detected pixel coordinate, pixels.
    margin : float, default 5
        Every point must project at least this many pixels inside the image's border.
    max_obliquity_deg : float, default 70
        Largest angle between the board's normal and the line of sight from its origin.
    """

    intrinsics: CameraIntrinsics | None = None
    target_points: Any = None
    pixel_noise: float = 0.0
    margin: float = 5.0
    max_obliquity_deg: float = 70.0

    def __post_init__(self) -> None:
        if self.intrinsics is None:
            object.__setattr__(self, "intrinsics", DEFAULT_INTRINSICS)
        elif not isinstance(self.intrinsics, CameraIntrinsics):
            raise DualQuatError(
                "Expected the PnP camera's `intrinsics` to be a CameraIntrinsics, "
                f"got {type(self.intrinsics).__name__}."
            )
        intrinsics = self.camera
        if intrinsics.width is None or intrinsics.height is None:
            raise DualQuatError("Expected the PnP camera's `intrinsics` to have an image size (width and height).")
        if self.target_points is not None:
            points = np.array(self.target_points, dtype=np.float64)
            if points.ndim != 2 or points.shape[1] != 3 or len(points) < 4:
                raise DualQuatError(f"Expected `target_points` to have shape (M, 3) with M >= 4, got {points.shape}.")
            if not np.all(np.isfinite(points)):
                raise DualQuatError("`target_points` contains NaN or inf.")
            points.flags.writeable = False
            object.__setattr__(self, "target_points", points)
        for name, lo, hi in (
            ("pixel_noise", 0.0, math.inf),
            ("margin", 0.0, math.inf),
            ("max_obliquity_deg", 0.0, 90.0),
        ):
            value = getattr(self, name)
            x = float(value) if isinstance(value, int | float | np.floating | np.integer) else math.nan
            if isinstance(value, bool) or not (math.isfinite(x) and lo <= x <= hi):
                raise DualQuatError(
                    f"Expected the PnP camera's `{name}` to be a number in [{lo:g}, {hi:g}], got {value!r}."
                )
            object.__setattr__(self, name, x)

    @property
    def camera(self) -> CameraIntrinsics:
        """The intrinsics (never None after construction)."""
        assert self.intrinsics is not None
        return self.intrinsics

    def __repr__(self) -> str:
        board = "9x6 chessboard of 25 mm" if self.target_points is None else f"{len(self.target_points)} points"
        return (
            f"PnPCamera(intrinsics={self.camera!r}, target={board}, pixel_noise={self.pixel_noise:g}, "
            f"margin={self.margin:g}, max_obliquity_deg={self.max_obliquity_deg:g})"
        )

    def points_in_metres(self, scale: float = 1.0) -> Array:
        """The board's points in metres: `target_points` divided by `scale` (the default board is in metres)."""
        if self.target_points is None:
            return chessboard_points()
        return np.asarray(self.target_points, dtype=np.float64) / scale

    def room(self, T_camera_target: Array, points: Array) -> Array:
        """How far inside the image the board is at ``(m, 4, 4)`` target poses (metres): ``(m,)`` pixels.

        The smallest distance of a projected board point ``(M, 3)`` (metres) from the
        image's border (negative when a point is outside; -inf when one is behind the camera).
        """
        T = np.asarray(T_camera_target, dtype=np.float64)
        pc = np.einsum("mij,pj->mpi", T[:, :3, :3], points) + T[:, None, :3, 3]
        in_front = np.all(pc[..., 2] > 1e-9, axis=-1)
        # Project only what is in front (elsewhere the pinhole model means nothing).
        safe = np.where(in_front[:, None, None], pc, np.array([0.0, 0.0, 1.0]))
        uv = np.asarray(project(safe, self.camera))
        cam = self.camera
        assert cam.width is not None and cam.height is not None
        u, v = uv[..., 0] + 0.5, uv[..., 1] + 0.5  # from the border at -0.5
        inside = np.minimum(np.minimum(u, cam.width - u), np.minimum(v, cam.height - v))
        return np.where(in_front, np.min(inside, axis=-1), -np.inf)

    def sees_board(self, T_camera_target: Array, points: Array) -> NDArray[np.bool_]:
        """Which of ``(m, 4, 4)`` target poses (metres) show the whole board ``(M, 3)`` (metres): ``(m,)``.

        Every point in front of the camera and at least `margin` pixels inside the
        image (:meth:`room`), the board's normal within `max_obliquity_deg` of the line
        of sight from its origin to the camera.
        """
        T = np.asarray(T_camera_target, dtype=np.float64)
        to_camera = -T[:, :3, 3] / np.linalg.norm(T[:, :3, 3], axis=-1, keepdims=True)
        cos_view = np.einsum("mi,mi->m", T[:, :3, 2], to_camera)
        facing = cos_view >= math.cos(math.radians(self.max_obliquity_deg))
        return np.asarray((self.room(T, points) >= self.margin) & facing)

    def measure(self, T_camera_target: Array, points: Array, rng: np.random.Generator) -> tuple[Array, Array, Array]:
        """PnP poses of ``(N, 4, 4)`` true target poses (metres) from noisy pixels of the board ``(M, 3)`` (metres).

        Returns the measured poses ``(N, 4, 4)``, the noisy pixels ``(N, M, 2)`` and the
        first-order covariances ``(N, 6, 6)`` of the poses at the truth (metres, radians).
        The noise is ``pixel_noise * rng.standard_normal((N, M, 2))``, drawn at once.
        """
        T_true = np.asarray(T_camera_target, dtype=np.float64)
        n = len(T_true)
        pc = np.einsum("nij,pj->npi", T_true[:, :3, :3], points) + T_true[:, None, :3, 3]
        pixels = np.asarray(project(pc, self.camera)) + self.pixel_noise * rng.standard_normal((n, len(points), 2))
        measured = np.empty_like(T_true)
        covariance = np.empty((n, 6, 6))
        for i in range(n):
            measured[i] = solve_pnp(points, pixels[i], self.camera).T_camera_target
            covariance[i] = self.pixel_noise**2 * pnp_covariance(points, T_true[i], self.camera, 1.0)
        return measured, pixels, covariance
