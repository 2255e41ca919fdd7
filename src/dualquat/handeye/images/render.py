"""The project's own renderer of calibration images: a board warped into a distorted pinhole camera.

For synthetic test sets with known truth: :func:`render_view` draws what a camera
(:class:`~dualquat.handeye.camera.CameraIntrinsics`, distortion included) sees
of a board (:class:`~dualquat.handeye.images.board.Board`) at a pose
``T_camera_target``, with the optics and the sensor of a real camera: every pixel
averages ``supersample²`` rays (the pixel's area), each ray is traced back through the
lens (the exact inverse of the distortion, :func:`~dualquat.handeye.camera.undistort_normalized`)
to the board plane and samples the board's texture there; then a Gaussian blur (the
lens' point spread), uneven lighting (gain, offset, a linear gradient, vignetting),
Gaussian sensor noise and 8-bit quantization.  The true pixel of every board point is
:func:`~dualquat.handeye.camera.project` of it: the ground truth a detector is
measured against.

The board's texture is drawn here (chessboard squares, circles) or by OpenCV's
``CharucoBoard.generateImage`` (ChArUco markers; this needs OpenCV).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...errors import DualQuatError
from ..camera import CameraIntrinsics, project, undistort_normalized
from ._deps import import_cv2
from .board import Board

__all__ = ["Lighting", "board_texture", "render_view", "true_pixels"]

Array = NDArray[np.float64]

#: Reflectance of the printed black and white, and of the background behind the board.
BLACK, WHITE, BACKGROUND = 0.06, 0.92, 0.35


@dataclass(frozen=True)
class Lighting:
    """How the scene is lit and recorded (grey levels of an 8-bit sensor).

    Attributes
    ----------
    gain : float
        Grey level of a white surface at the image centre.
    offset : float
        Grey level added everywhere (sensor black level, stray light).
    gradient : (float, float)
        Relative change of the light from the left to the right edge, and from top to bottom.
    vignetting : float
        Relative fall-off of the light at the image corners.
    """

    gain: float = 220.0
    offset: float = 12.0
    gradient: tuple[float, float] = (0.0, 0.0)
    vignetting: float = 0.0


@dataclass(frozen=True, eq=False)
class Texture:
    """A board's reflectance image; texel (0, 0) covers board coordinates ``origin + [0, 1/ppu)²``."""

    image: NDArray[np.float32]
    origin: tuple[float, float]
    pixels_per_unit: float


def _square_texture(board: Board, per_square: int, margin: int) -> Texture:
    assert board.square is not None
    rows, cols = board.rows, board.cols
    i, j = np.indices((rows, cols))
    squares = np.where((i + j) % 2 == 0, BLACK, WHITE).astype(np.float32)
    pattern = np.kron(squares, np.ones((per_square, per_square), dtype=np.float32))
    if board.type == "charuco":
        cv2 = import_cv2()
        size = (cols * per_square, rows * per_square)
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, str(board.dictionary)))
        assert board.marker is not None
        cb = cv2.aruco.CharucoBoard((cols, rows), board.square, board.marker, dictionary)
        cb.setLegacyPattern(board.legacy)
        drawn = cb.generateImage(size, marginSize=0, borderBits=1).astype(np.float32) / 255.0
        pattern = (BLACK + (WHITE - BLACK) * drawn).astype(np.float32)
    image = np.pad(pattern, margin, constant_values=WHITE)
    ppu = per_square / board.square
    x0, y0 = board.pattern_origin
    return Texture(image, (x0 - margin / ppu, y0 - margin / ppu), ppu)


def _circle_texture(board: Board, per_spacing: int, margin: int) -> Texture:
    assert board.spacing is not None
    width, height = board.extent
    ppu = per_spacing / board.spacing
    x0, y0 = board.pattern_origin
    origin = (x0 - margin / ppu, y0 - margin / ppu)
    nx, ny = int(np.ceil(width * ppu)) + 2 * margin, int(np.ceil(height * ppu)) + 2 * margin
    gx = origin[0] + (np.arange(nx) + 0.5) / ppu
    gy = origin[1] + (np.arange(ny) + 0.5) / ppu
    radius = 0.3 * board.spacing
    dark = np.zeros((ny, nx), dtype=np.float32)
    texel = 1.0 / ppu
    for px, py, _ in board.object_points():
        xs = slice(max(int((px - radius - origin[0]) * ppu) - 2, 0), int((px + radius - origin[0]) * ppu) + 3)
        ys = slice(max(int((py - radius - origin[1]) * ppu) - 2, 0), int((py + radius - origin[1]) * ppu) + 3)
        d = np.hypot(gx[xs][None, :] - px, gy[ys][:, None] - py)
        # Coverage of each texel by the disc, from the signed distance to its rim.
        dark[ys, xs] = np.maximum(dark[ys, xs], np.clip(0.5 + (radius - d) / texel, 0.0, 1.0))
    image = (WHITE + (BLACK - WHITE) * dark).astype(np.float32)
    return Texture(image, origin, ppu)


def board_texture(board: Board, texels: int = 48) -> Texture:
    """The board's reflectance (0 black .. 1 white) with a white margin of one square (or spacing).

    `texels` is the number of texels per square (chessboard, ChArUco) or per spacing
    (circle grids); the squares' edges fall on texel edges, so that the texture puts
    every corner exactly where the board's geometry says.
    """
    if board.type in ("chessboard", "charuco"):
        return _square_texture(board, texels, texels)
    return _circle_texture(board, texels, texels)


@lru_cache(maxsize=4)
def _rays(camera_key: tuple[float, ...], width: int, height: int, supersample: int) -> NDArray[np.float32]:
    """Undistorted normalized rays ``(H s, W s, 2)`` through the sub-pixel sample points (cached per camera).

    The exact inverse of the distortion at every pixel centre (and a one-pixel margin),
    then bilinear interpolation to the sub-pixel points: over a pixel the map is
    linear to better than 1e-5 pixels for real lenses.
    """
    fx, fy, cx, cy = camera_key[:4]
    camera = CameraIntrinsics(fx, fy, cx, cy, np.array(camera_key[4:]))
    gu, gv = np.arange(-1, width + 1, dtype=np.float64), np.arange(-1, height + 1, dtype=np.float64)
    grid = undistort_normalized(np.stack(np.meshgrid(gu, gv), axis=-1), camera)
    s = supersample
    out = np.empty((height, s, width, s, 2), dtype=np.float32)
    for k, dv in enumerate((np.arange(s) + 0.5) / s - 0.5):
        r0, fv = (0, 1 + dv) if dv < 0 else (1, dv)
        rows = (1 - fv) * grid[r0 : r0 + height] + fv * grid[r0 + 1 : r0 + 1 + height]
        for m, du in enumerate((np.arange(s) + 0.5) / s - 0.5):
            c0, fu = (0, 1 + du) if du < 0 else (1, du)
            out[:, k, :, m] = (1 - fu) * rows[:, c0 : c0 + width] + fu * rows[:, c0 + 1 : c0 + 1 + width]
    return out.reshape(height * s, width * s, 2)


def true_pixels(board: Board, camera: CameraIntrinsics, T_camera_target: ArrayLike) -> Array:
    """The exact pixels ``(n_points, 2)`` of all the board's points (id order) at the pose."""
    T = np.asarray(T_camera_target, dtype=np.float64)
    p = board.object_points() @ T[:3, :3].T + T[:3, 3]
    uv = project(p, camera)
    assert isinstance(uv, np.ndarray)
    return uv


def render_view(
    board: Board,
    camera: CameraIntrinsics,
    T_camera_target: ArrayLike,
    *,
    blur: float = 0.6,
    noise: float = 2.0,
    lighting: Lighting | None = None,
    supersample: int = 3,
    texels: int = 48,
    texture: Texture | None = None,
    rng: np.random.Generator | int | None = 0,
) -> NDArray[np.uint8]:
    """Render the board as the camera sees it at ``T_camera_target``: an 8-bit grey image ``(height, width)``.

    Parameters
    ----------
    board : Board
    camera : CameraIntrinsics
        With ``width`` and ``height`` set.
    T_camera_target : array_like, shape (4, 4)
        The board's pose in the camera frame (board frame as in :mod:`~dualquat.handeye.images.board`).
    blur : float
        Standard deviation of the Gaussian point spread, pixels (0: none).
    noise : float
        Standard deviation of the Gaussian sensor noise, grey levels.
    lighting : Lighting, optional
        Gain, offset, gradient and vignetting (default: even light, white at 232).
    supersample : int
        Rays per pixel along each axis (the pixel's area is averaged over s² rays).
    texels : int
        Texture resolution (see :func:`board_texture`); ignored when `texture` is given.
    texture : Texture, optional
        A texture made once by :func:`board_texture`, for rendering many views.
    rng : numpy Generator or int or None
        Source of the sensor noise.
    """
    if camera.width is None or camera.height is None:
        raise DualQuatError("Rendering needs the camera's image size (CameraIntrinsics width and height).")
    cv2 = import_cv2()
    light = lighting or Lighting()
    T = np.asarray(T_camera_target, dtype=np.float64)
    tex = texture or board_texture(board, texels)
    key = (camera.fx, camera.fy, camera.cx, camera.cy, *map(float, camera.distortion))
    rays = _rays(key, camera.width, camera.height, supersample)
    # Board coordinates of each ray: (X, Y, 1) ∝ [r1 r2 t]⁻¹ (x, y, 1), in front where w > 0.
    Hinv = np.linalg.inv(np.column_stack([T[:3, 0], T[:3, 1], T[:3, 3]]))
    Hinv32 = Hinv.astype(np.float32)
    x, y = rays[..., 0], rays[..., 1]
    w = Hinv32[2, 0] * x + Hinv32[2, 1] * y + Hinv32[2, 2]
    front = w > 0
    w = np.where(front, w, 1.0)
    bx = (Hinv32[0, 0] * x + Hinv32[0, 1] * y + Hinv32[0, 2]) / w
    by = (Hinv32[1, 0] * x + Hinv32[1, 1] * y + Hinv32[1, 2]) / w
    ppu = np.float32(tex.pixels_per_unit)
    mx = (bx - np.float32(tex.origin[0])) * ppu - np.float32(0.5)
    my = (by - np.float32(tex.origin[1])) * ppu - np.float32(0.5)
    mx[~front] = -1e6
    reflect = cv2.remap(tex.image, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=-1.0)
    inside = reflect >= 0
    # Texels at the texture's edge blend with the -1 border: they lie in its white margin.
    reflect = np.where(inside, np.maximum(reflect, 0.0), BACKGROUND).astype(np.float32)
    s = supersample
    h, wd = camera.height, camera.width
    albedo = reflect.reshape(h, s, wd, s).mean(axis=(1, 3))
    uu, vv = np.meshgrid((np.arange(wd) + 0.5) / wd - 0.5, (np.arange(h) + 0.5) / h - 0.5)
    illumination = 1.0 + light.gradient[0] * uu + light.gradient[1] * vv - light.vignetting * 2 * (uu**2 + vv**2)
    image = light.offset + light.gain * albedo * illumination
    if blur > 0:
        image = cv2.GaussianBlur(image.astype(np.float32), (0, 0), sigmaX=float(blur), sigmaY=float(blur))
    generator = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    if noise > 0:
        image = image + noise * generator.standard_normal(image.shape)
    return np.clip(np.rint(image), 0, 255).astype(np.uint8)
