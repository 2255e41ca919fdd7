"""Which candidate poses let the camera see the whole calibration target.

A pose counts only if, at the target pose ``T_camera_target`` it predicts:

- the whole board is **in front** of the camera (every corner at positive depth);
- its four corners project **inside the image** (pinhole model with the intrinsics,
  no lens distortion, an optional margin in pixels): the board is a convex planar
  rectangle, so then all of it is in view;
- it is **not too oblique**: the angle between the board's visible normal and the line
  of sight from the board's centre to the camera is at most ``max_obliquity_deg``
  (a board seen from behind has an angle above 90 degrees);
- the distance from the camera to the board's centre is within ``distance``.

The board is the rectangle ``[x0, x0 + width] x [y0, y0 + height]`` in the target's
xy plane (``board_origin = (x0, y0)``).  Which face the camera must see is ``face``:
``"+z"`` (the target's +z axis points towards the camera, as in
:func:`dualquat.handeye.simulate`), ``"-z"`` (the z axis points into the board, away
from the camera: OpenCV's chessboard and ChArUco boards) or ``"either"``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..._validation import as_float_array, check_finite
from ...errors import DualQuatError, ShapeError
from ._checks import check_distance_range, check_number, check_pair

__all__ = ["FACES", "Visibility"]

Array = NDArray[np.float64]

#: The ``face`` values: which side of the board the camera must see.
FACES = ("+z", "-z", "either")


@dataclass(frozen=True, eq=False)
class Visibility:
    """What the camera must see of the board at a pose to count (see the module docstring).

    Parameters
    ----------
    intrinsics : array_like, shape (3, 3)
        The camera matrix ``K = [[fx, s, cx], [0, fy, cy], [0, 0, 1]]`` in pixels.
    image_size : (int, int)
        ``(width, height)`` of the image in pixels.
    board_size : (float, float)
        ``(width, height)`` of the board along the target's x and y axes, in the
        poses' length unit.
    board_origin : (float, float), default (0, 0)
        ``(x0, y0)``: the board's corner with the smallest x and y, in the target
        frame (``(-width/2, -height/2)`` for a target frame at the board's centre).
    face : {"+z", "-z", "either"}, default "+z"
        The side of the board the camera must see.
    max_obliquity_deg : float, default 60
        Largest angle between the board's visible normal and the line of sight.
    distance : (float, float), default (0, inf)
        Range of the distance from the camera to the board's centre.
    margin_px : float, default 0
        Every corner must be at least this far inside the image border.
    """

    intrinsics: Array
    image_size: tuple[float, float]
    board_size: tuple[float, float]
    board_origin: tuple[float, float] = (0.0, 0.0)
    face: str = "+z"
    max_obliquity_deg: float = 60.0
    distance: tuple[float, float] = (0.0, math.inf)
    margin_px: float = 0.0
    corners: Array = field(init=False, repr=False)

    def __post_init__(self) -> None:
        K = as_float_array(self.intrinsics, "intrinsics").astype(np.float64)
        if K.shape != (3, 3):
            raise ShapeError(f"Expected `intrinsics` to have shape (3, 3), got {K.shape}.")
        check_finite(K, "intrinsics", 2)
        if not (K[0, 0] > 0 and K[1, 1] > 0 and np.array_equal(K[2], [0.0, 0.0, 1.0]) and K[1, 0] == 0):
            raise DualQuatError(
                "Expected `intrinsics` to be a camera matrix [[fx, s, cx], [0, fy, cy], [0, 0, 1]] "
                f"with fx, fy > 0, got {K.tolist()}."
            )
        K.flags.writeable = False
        object.__setattr__(self, "intrinsics", K)
        object.__setattr__(
            self, "image_size", check_pair(self.image_size, "image_size", positive=True, what="width, height in pixels")
        )
        width, height = check_pair(self.board_size, "board_size", positive=True, what="width, height")
        x0, y0 = check_pair(self.board_origin, "board_origin", positive=False, what="x0, y0 in the target frame")
        object.__setattr__(self, "board_size", (width, height))
        object.__setattr__(self, "board_origin", (x0, y0))
        if self.face not in FACES:
            raise DualQuatError(f"Expected `face` to be one of {', '.join(FACES)}, got {self.face!r}.")
        limit = check_number(self.max_obliquity_deg, "max_obliquity_deg", 0.0, 90.0)
        object.__setattr__(self, "max_obliquity_deg", limit)
        object.__setattr__(self, "distance", check_distance_range(self.distance, "distance"))
        margin = check_number(self.margin_px, "margin_px", 0.0, math.inf, hi_open=True)
        object.__setattr__(self, "margin_px", margin)
        corners = np.array(
            [[x0, y0, 0.0], [x0 + width, y0, 0.0], [x0 + width, y0 + height, 0.0], [x0, y0 + height, 0.0]]
        )
        corners.flags.writeable = False
        object.__setattr__(self, "corners", corners)

    @property
    def board_centre(self) -> Array:
        """The board's centre ``(3,)`` in the target frame."""
        return np.asarray(self.corners.mean(axis=0), dtype=np.float64)

    def failures(self, T_camera_target: Array) -> dict[str, NDArray[np.bool_]]:
        """Which poses fail each test, ``{reason: (N,) bool}``, for ``(N, 4, 4)`` target poses in the camera frame.

        Reasons: ``"behind the camera"``, ``"outside the image"``, ``"too oblique"``,
        ``"too near or too far"``.  A corner behind the camera makes the projection
        meaningless, so such poses fail "behind the camera" only.
        """
        T = np.asarray(T_camera_target, dtype=np.float64)
        R, t = T[:, :3, :3], T[:, :3, 3]
        corners = np.einsum("nij,kj->nki", R, self.corners) + t[:, None, :]  # (N, 4, 3) in the camera frame
        behind = ~np.all(corners[:, :, 2] > 0, axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            pixels = np.einsum("ij,nkj->nki", self.intrinsics, corners)
            u, v = pixels[:, :, 0] / pixels[:, :, 2], pixels[:, :, 1] / pixels[:, :, 2]
        m = float(self.margin_px)
        width, height = self.image_size
        inside = np.all((u >= m) & (u <= width - m) & (v >= m) & (v <= height - m), axis=1)
        centre = np.einsum("nij,j->ni", R, self.board_centre) + t
        distance = np.linalg.norm(centre, axis=1)
        normal = R[:, :, 2]
        cos = -np.einsum("ni,ni->n", normal, centre) / np.maximum(distance, 1e-300)
        if self.face == "-z":
            cos = -cos
        elif self.face == "either":
            cos = np.abs(cos)
        oblique = cos < math.cos(math.radians(self.max_obliquity_deg)) - 1e-12
        near, far = self.distance
        return {
            "behind the camera": behind,
            "outside the image": ~behind & ~inside,
            "too oblique": oblique,
            "too near or too far": (distance < near) | (distance > far),
        }

    def visible(self, T_camera_target: Array) -> NDArray[np.bool_]:
        """``(N,)`` True where the pose passes every test."""
        fails = self.failures(T_camera_target)
        return ~np.logical_or.reduce(list(fails.values()))
