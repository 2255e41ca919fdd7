"""Finding the target in an image (OpenCV), with its points numbered as the board file says.

:func:`detect_board` returns a :class:`Detection`: the detected pixels of the board's
points and their ids (rows of :meth:`Board.object_points`), or the reason nothing
usable was found.

- ``chessboard``: ``cv2.findChessboardCorners`` (or, where it fails,
  ``cv2.findChessboardCornersSB``) on a copy of the image reduced to at most
  :data:`DETECT_MAX_SIDE` pixels for speed, then ``cv2.cornerSubPix`` at full size in
  a window of 0.4 times the corner spacing; all inner corners or nothing.
- ``charuco``: ``cv2.aruco.CharucoDetector`` (markers, then the chessboard corners
  between them, refined to sub-pixel); partial views are kept when they have at
  least ``min_points`` corners that are not all on one line.
- ``circles``, ``asymmetric-circles``: ``cv2.findCirclesGrid`` with a blob detector
  that accepts large circles; all circles or nothing.

Numbering that the pattern alone cannot fix: OpenCV may return a grid in any of the
orderings that map the pattern onto itself (a half turn, mirrors, quarter turns for a
square grid).  Of those, the ones that put the board's printed face towards the camera
(x along the columns, y along the rows, z = x × y away from the camera: the affine map
from the board to the image keeps its orientation) are kept.  Then

- a chessboard with an odd ``rows + cols`` (the standard kind) is told apart by colour:
  the origin is the inner corner next to a black corner square;
- a pattern that looks the same after a half (or quarter) turn -- a chessboard with an
  even ``rows + cols``, a symmetric circle grid, an asymmetric grid with an even number
  of rows -- cannot be told apart by what the image shows; its ordering is the one that
  points the board's x axis towards the image's right, and a view whose x axis is
  within :data:`AMBIGUITY_MARGIN_DEG` of the boundary between two orderings is
  rejected as ambiguous (use a ChArUco board or a chessboard with ``rows + cols`` odd
  where the camera rolls a lot).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import DualQuatError, PoseFileError
from ._deps import import_cv2
from .board import Board

__all__ = ["AMBIGUITY_MARGIN_DEG", "DETECT_MAX_SIDE", "Detection", "detect_board", "load_image"]

Array = NDArray[np.float64]

#: Chessboards are searched in a copy of the image reduced to at most this many pixels
#: on its longer side (the corners are then refined in the full image).
DETECT_MAX_SIDE = 1000
#: A symmetric pattern's view is rejected when its x axis is this close (degrees) to the
#: direction where two orderings swap.
AMBIGUITY_MARGIN_DEG = 15.0
#: ChArUco views with fewer corners than this are rejected.
MIN_CHARUCO_POINTS = 6


@dataclass(frozen=True, eq=False)
class Detection:
    """The target's points found in one image, or why none could be used.

    Attributes
    ----------
    ids : ndarray of int, shape (M,)
        Board point ids (rows of :meth:`Board.object_points`), increasing.
    pixels : ndarray, shape (M, 2)
        Their pixels ``(u, v)`` (OpenCV's convention: the top-left pixel's centre is (0, 0)).
    image_size : (int, int)
        ``(width, height)`` of the image.
    reason : str or None
        None when the view is usable; otherwise why not (``"no target found"``, ...).
    name : str
        The image's file name or ``"image K"``.
    """

    ids: NDArray[np.intp]
    pixels: Array
    image_size: tuple[int, int]
    reason: str | None = None
    name: str = ""

    def __post_init__(self) -> None:
        ids = np.asarray(self.ids, dtype=np.intp).ravel()
        pixels = np.asarray(self.pixels, dtype=np.float64).reshape(-1, 2)
        if len(ids) != len(pixels):
            raise DualQuatError(f"A detection needs one id per pixel, got {len(ids)} ids and {len(pixels)} pixels.")
        order = np.argsort(ids, kind="stable")
        ids, pixels = ids[order], pixels[order]
        for arr in (ids, pixels):
            arr.flags.writeable = False
        object.__setattr__(self, "ids", ids)
        object.__setattr__(self, "pixels", pixels)
        object.__setattr__(self, "image_size", (int(self.image_size[0]), int(self.image_size[1])))

    @property
    def ok(self) -> bool:
        """Whether the view is usable."""
        return self.reason is None

    def rejected(self, reason: str) -> Detection:
        """The same points, marked unusable for `reason`."""
        return Detection(self.ids, self.pixels, self.image_size, reason, self.name)


def load_image(path: str | os.PathLike[str]) -> NDArray[np.uint8]:
    """The image at `path` as 8-bit grey ``(height, width)``.

    Raises
    ------
    PoseFileError
        One line naming the file when it does not exist or OpenCV cannot decode it.
    """
    cv2 = import_cv2()
    p = Path(path)
    if not p.is_file():
        raise PoseFileError(path, None, "cannot read the image: no such file")
    data = np.fromfile(p, dtype=np.uint8)
    image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
    if image is None:
        raise PoseFileError(path, None, "cannot read the image: not an image OpenCV can decode (or damaged)")
    return as_grey(image, os.fspath(path))


def as_grey(image: Any, name: str = "image") -> NDArray[np.uint8]:
    """An array as 8-bit grey: uint8 or uint16, grey ``(H, W)``, BGR ``(H, W, 3)`` or BGRA ``(H, W, 4)``."""
    cv2 = import_cv2()
    arr = np.asarray(image)
    if arr.dtype == np.uint16:
        arr = (arr >> 8).astype(np.uint8)
    if arr.dtype != np.uint8:
        raise DualQuatError(f"Expected `{name}` to be an 8- or 16-bit image, got dtype {arr.dtype}.")
    if arr.ndim == 3 and arr.shape[2] in (3, 4):
        arr = cv2.cvtColor(arr, cv2.COLOR_BGR2GRAY if arr.shape[2] == 3 else cv2.COLOR_BGRA2GRAY)
    elif arr.ndim == 3 and arr.shape[2] == 1:
        arr = arr[:, :, 0]
    if arr.ndim != 2:
        raise DualQuatError(f"Expected `{name}` to be a grey (H, W) or colour (H, W, 3) image, got shape {arr.shape}.")
    return np.ascontiguousarray(arr)


# -- orderings of patterns that map onto themselves ---------------------------------------


@lru_cache(maxsize=16)
def _symmetries(board: Board) -> tuple[tuple[NDArray[np.intp], bool], ...]:
    """The permutations of the point ids that map the pattern onto itself, each with whether it mirrors."""
    P = board.object_points()[:, :2]
    centre = (P.min(axis=0) + P.max(axis=0)) / 2
    scale = float(np.ptp(P, axis=0).max())
    out = []
    for quarter in range(4):
        c, s = round(math.cos(quarter * math.pi / 2)), round(math.sin(quarter * math.pi / 2))
        for mirror in (False, True):
            M = np.array([[c, -s], [s, c]], dtype=np.float64) @ (np.diag([-1.0, 1.0]) if mirror else np.eye(2))
            Q = (P - centre) @ M.T + centre
            d = np.linalg.norm(Q[:, None, :] - P[None, :, :], axis=-1)
            perm = d.argmin(axis=1)
            if d[np.arange(len(P)), perm].max() < 1e-9 * scale and len(set(perm.tolist())) == len(P):
                out.append((perm.astype(np.intp), mirror))
    return tuple(out)


def _affine(object_xy: Array, pixels: Array) -> Array:
    """Least-squares affine map ``[u v] = [X Y 1] A`` ``(3, 2)`` from board to image."""
    A = np.column_stack([object_xy, np.ones(len(object_xy))])
    return np.asarray(np.linalg.lstsq(A, pixels, rcond=None)[0], dtype=np.float64)


def _patch_mean(grey: NDArray[np.uint8], point: Array, radius: float) -> float:
    h, w = grey.shape
    r = max(1, int(radius))
    x, y = round(float(point[0])), round(float(point[1]))
    if not (r <= x < w - r and r <= y < h - r):
        return float("nan")
    return float(grey[y - r : y + r + 1, x - r : x + r + 1].mean())


def _corner_darkness(grey: NDArray[np.uint8], board: Board, by_id: Array) -> float:
    """How much darker the corner square outside inner corner 0 is than its two neighbours (grey levels)."""
    cols = board.grid_shape[1]
    g00, g01, g10 = by_id[0], by_id[1], by_id[cols]
    corner = g00 - 0.5 * (g01 - g00) - 0.5 * (g10 - g00)
    radius = 0.2 * float(min(np.linalg.norm(g01 - g00), np.linalg.norm(g10 - g00)))
    neighbours = (_patch_mean(grey, corner + (g01 - g00), radius) + _patch_mean(grey, corner + (g10 - g00), radius)) / 2
    return neighbours - _patch_mean(grey, corner, radius)


def order_grid(grey: NDArray[np.uint8], board: Board, pixels: Array) -> tuple[NDArray[np.intp] | None, str | None]:
    """Ids of a full grid detection ``(n, 2)`` given in OpenCV's order; or None and the reason for rejecting it."""
    P = board.object_points()[:, :2]
    candidates = []
    for perm, _ in _symmetries(board):
        ids = perm  # the k-th detected point is board point perm[k]
        A = _affine(P[ids], pixels)
        if np.linalg.det(A[:2, :2]) > 0:  # the printed face towards the camera
            candidates.append((ids, A))
    if not candidates:
        return None, "the grid was found seen from behind (mirrored); check the board's rows and cols"
    if len(candidates) == 1:
        return candidates[0][0], None
    if board.type == "chessboard" and (board.rows + board.cols) % 2 == 1:
        scores = []
        for ids, _ in candidates:
            by_id = np.empty_like(pixels)
            by_id[ids] = pixels
            scores.append(_corner_darkness(grey, board, by_id))
        best = int(np.nanargmax(scores)) if np.isfinite(scores).any() else -1
        if best < 0 or scores[best] < 10.0:
            return None, "cannot tell the chessboard's orientation: its corner squares are out of view or too faint"
        return candidates[best][0], None
    # Symmetric pattern: the ordering whose x axis points most to the image's right.
    angles = [math.degrees(math.atan2(A[0, 1], A[0, 0])) for _, A in candidates]
    best = int(np.argmin(np.abs(angles)))
    limit = 180.0 / len(candidates) - AMBIGUITY_MARGIN_DEG
    if abs(angles[best]) > limit:
        return None, (
            f"ambiguous ordering: the symmetric {board.type} pattern's x axis is {abs(angles[best]):.0f} degrees from "
            f"the image's right, beyond {limit:.0f} degrees (use a ChArUco board, or a chessboard with rows + cols odd)"
        )
    return candidates[best][0], None


# -- the detectors -------------------------------------------------------------------------


@lru_cache(maxsize=8)
def _charuco_detector(board: Board) -> Any:
    cv2 = import_cv2()
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, str(board.dictionary)))
    cb = cv2.aruco.CharucoBoard((board.cols, board.rows), board.square, board.marker, dictionary)
    cb.setLegacyPattern(board.legacy)
    params = cv2.aruco.CharucoParameters()
    params.tryRefineMarkers = True
    return cv2.aruco.CharucoDetector(cb, params), cb


def _detect_charuco(grey: NDArray[np.uint8], board: Board, min_points: int) -> tuple[Any, Any, str | None]:
    detector, cb = _charuco_detector(board)
    corners, ids, _, marker_ids = detector.detectBoard(grey)
    n = 0 if ids is None else len(ids)
    if n == 0:
        markers = 0 if marker_ids is None else len(marker_ids)
        what = "no ChArUco corners found" + (f" ({markers} markers seen)" if markers else " (no markers seen)")
        return None, None, what
    ids = np.asarray(ids, dtype=np.intp).ravel()
    pixels = np.asarray(corners, dtype=np.float64).reshape(-1, 2)
    if n < min_points:
        return ids, pixels, f"{n} ChArUco corners, fewer than {min_points}"
    if cb.checkCharucoCornersCollinear(ids.reshape(-1, 1).astype(np.int32)):
        return ids, pixels, f"the {n} ChArUco corners lie on one line"
    return ids, pixels, None


def _reduce(grey: NDArray[np.uint8]) -> tuple[NDArray[np.uint8], float]:
    cv2 = import_cv2()
    side = max(grey.shape)
    if side <= DETECT_MAX_SIDE:
        return grey, 1.0
    scale = DETECT_MAX_SIDE / side
    small = cv2.resize(grey, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    return small, scale


def _detect_chessboard(grey: NDArray[np.uint8], board: Board) -> tuple[Array | None, str | None]:
    cv2 = import_cv2()
    rows, cols = board.grid_shape
    small, scale = _reduce(grey)
    # The classic detector is fast; the sector-based one finds boards it misses (blur, glare).
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_FAST_CHECK
    found, corners = cv2.findChessboardCorners(small, (cols, rows), flags=flags)
    if not found:
        found, corners = cv2.findChessboardCornersSB(small, (cols, rows), flags=cv2.CALIB_CB_NORMALIZE_IMAGE)
    if not found:
        return None, f"no {cols} x {rows} chessboard corner grid found"
    pts = np.asarray(corners, dtype=np.float64).reshape(-1, 2)
    pts = (pts + 0.5) / scale - 0.5  # pixel centres at integers in both images
    # Sub-pixel corners in the full image, in a window that stays inside the corner's squares.
    grid = pts.reshape(rows, cols, 2)
    spacing = min(
        float(np.linalg.norm(np.diff(grid, axis=1), axis=-1).min()),
        float(np.linalg.norm(np.diff(grid, axis=0), axis=-1).min()),
    )
    win = int(max(2, min(20, 0.4 * spacing)))
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 100, 1e-3)
    refined = cv2.cornerSubPix(grey, pts.astype(np.float32).reshape(-1, 1, 2), (win, win), (-1, -1), criteria)
    return np.asarray(refined, dtype=np.float64).reshape(-1, 2), None


def _detect_circles(grey: NDArray[np.uint8], board: Board) -> tuple[Array | None, str | None]:
    cv2 = import_cv2()
    rows, cols = board.grid_shape
    params = cv2.SimpleBlobDetector_Params()
    params.minArea = 12
    params.maxArea = float(grey.shape[0] * grey.shape[1]) / 50
    params.filterByConvexity = False
    params.filterByInertia = True
    params.minInertiaRatio = 0.05
    blobs = cv2.SimpleBlobDetector_create(params)
    flag = cv2.CALIB_CB_SYMMETRIC_GRID if board.type == "circles" else cv2.CALIB_CB_ASYMMETRIC_GRID
    found, centres = cv2.findCirclesGrid(grey, (cols, rows), flags=flag, blobDetector=blobs)
    if not found:
        return None, f"no {cols} x {rows} {'circle' if board.type == 'circles' else 'asymmetric circle'} grid found"
    return np.asarray(centres, dtype=np.float64).reshape(-1, 2), None


def detect_board(image: Any, board: Board, *, name: str = "", min_points: int = MIN_CHARUCO_POINTS) -> Detection:
    """Find the board in one image.

    Parameters
    ----------
    image : path or ndarray
        An image file, or an 8/16-bit grey ``(H, W)`` or BGR ``(H, W, 3)`` array.
    board : Board
    name : str
        How to name the image in messages (default: the file name, or ``"image"``).
    min_points : int
        ChArUco: fewest corners for a usable view (grids are all or nothing).

    Returns
    -------
    Detection
        ``reason`` is None for a usable view, else says why it is not (no target, too
        few corners, an ambiguous ordering, ...); the points found are kept either way.

    Raises
    ------
    PoseFileError
        If a file cannot be read as an image.
    """
    if isinstance(image, str | os.PathLike):
        label = name or os.fspath(image)
        grey = load_image(image)
    else:
        label = name or "image"
        grey = as_grey(image, label)
    size = (grey.shape[1], grey.shape[0])
    empty = np.zeros(0, dtype=np.intp), np.zeros((0, 2))
    if board.type == "charuco":
        ids, pixels, reason = _detect_charuco(grey, board, min_points)
        if ids is None:
            return Detection(*empty, size, reason, label)
        return Detection(ids, pixels, size, reason, label)
    if board.type == "chessboard":
        pts, reason = _detect_chessboard(grey, board)
    else:
        pts, reason = _detect_circles(grey, board)
    if pts is None:
        return Detection(*empty, size, reason, label)
    ids, reason = order_grid(grey, board, pts)
    if ids is None:
        return Detection(np.arange(len(pts)), pts, size, reason, label)
    return Detection(ids, pts, size, None, label)
