"""Calibration targets: the board file, and each board's points in OpenCV's board frame.

A board file is a small YAML or JSON mapping::

    type: charuco          # chessboard | charuco | circles | asymmetric-circles
    rows: 7                # squares (chessboard, charuco) or circles (grids), along y
    cols: 5                # squares or circles along x, as OpenCV's CharucoBoard((cols, rows), ...)
    square: 0.036195       # side of a square, in the length unit of the robot poses
    marker: 0.018256       # ChArUco: side of a marker
    dictionary: DICT_6X6_250   # ChArUco: OpenCV's dictionary name (or its number, e.g. 10)
    spacing: 0.02          # circle grids: see below
    legacy: false          # ChArUco, optional: OpenCV's pre-4.6 layout (matters for an even `rows`)

The board frame is OpenCV's (x along the columns, y along the rows, z = x × y, so z
points *into* the board, away from a camera that sees its printed face; a camera
looking straight at the board has a rotation near the identity):

- ``chessboard``: origin at the first inner corner, the one next to a black corner
  square (see :mod:`dualquat.handeye.images.detect` for how detection makes that
  unambiguous); point ``k = i * (cols - 1) + j`` at ``(j, i, 0) * square``, for the
  ``(rows - 1) x (cols - 1)`` inner corners.
- ``charuco``: origin at the board's outer corner (the top left of the image OpenCV's
  ``CharucoBoard.generateImage`` draws); corner id ``k = i * (cols - 1) + j`` at
  ``(j + 1, i + 1, 0) * square``.
- ``circles``: origin at the first circle's centre; circle ``k = i * cols + j`` at
  ``(j, i, 0) * spacing`` (``spacing``: centre to centre).
- ``asymmetric-circles``: OpenCV's layout, circle ``k = i * cols + j`` at
  ``(2 j + i mod 2, i, 0) * spacing``: ``spacing`` is the distance between rows, half
  the distance between neighbours in a row; ``cols`` circles in each row.

Pictures of the four frames are in ``docs/handeye.md`` ("From images").
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...errors import DualQuatError, PoseFileError
from ._files import Fields, load_mapping

__all__ = ["BOARD_TYPES", "Board", "read_board"]

Array = NDArray[np.float64]

#: The target types a board file may name.
BOARD_TYPES = ("chessboard", "charuco", "circles", "asymmetric-circles")

_MEANING = {
    "rows": "number of squares (or circles) along the board's y axis",
    "cols": "number of squares (or circles) along the board's x axis",
    "square": "side of a square, in the length unit of the robot poses",
    "marker": "side of a ChArUco marker, in the length unit",
    "dictionary": "OpenCV ArUco dictionary, e.g. DICT_6X6_250",
    "spacing": "circle spacing, in the length unit",
}


@dataclass(frozen=True)
class Board:
    """A calibration target (see the module docstring for the frame and the point numbering).

    Attributes
    ----------
    type : {"chessboard", "charuco", "circles", "asymmetric-circles"}
    rows, cols : int
        Squares (chessboard, ChArUco) or circles (grids) along y and along x.
    square : float or None
        Side of a square (chessboard, ChArUco), in the length unit.
    marker : float or None
        ChArUco marker side.
    dictionary : str or None
        ChArUco: OpenCV's dictionary name, e.g. ``"DICT_6X6_250"``.
    spacing : float or None
        Circle grids: see the module docstring.
    legacy : bool
        ChArUco: OpenCV's layout before 4.6 (differs for an even number of rows).
    """

    type: str
    rows: int
    cols: int
    square: float | None = None
    marker: float | None = None
    dictionary: str | None = None
    spacing: float | None = None
    legacy: bool = False

    def __post_init__(self) -> None:
        if self.type not in BOARD_TYPES:
            raise DualQuatError(f"Expected the board `type` to be one of {', '.join(BOARD_TYPES)}, got {self.type!r}.")
        least = 2 if self.type in ("chessboard", "charuco") else 1
        for name in ("rows", "cols"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < least + 1:
                raise DualQuatError(
                    f"Expected the board's `{name}` to be an integer of at least {least + 1}, got {value!r}."
                )
        needed = {"chessboard": ("square",), "charuco": ("square", "marker", "dictionary")}.get(self.type, ("spacing",))
        for name in needed:
            if getattr(self, name) is None:
                raise DualQuatError(f"A {self.type} board needs `{name}` ({_MEANING[name]}).")
        for name in ("square", "marker", "spacing"):
            value = getattr(self, name)
            if value is not None and not (np.isfinite(value) and value > 0):
                raise DualQuatError(f"Expected the board's `{name}` to be a positive number, got {value!r}.")
        if (
            self.type == "charuco"
            and self.marker is not None
            and self.square is not None
            and self.marker >= self.square
        ):
            raise DualQuatError(f"A ChArUco marker ({self.marker}) must be smaller than its square ({self.square}).")

    @property
    def grid_shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of the detected points: inner corners for the squares, circles for the grids."""
        if self.type in ("chessboard", "charuco"):
            return self.rows - 1, self.cols - 1
        return self.rows, self.cols

    @property
    def n_points(self) -> int:
        """Number of points the board has (all of them are seen in a full view)."""
        r, c = self.grid_shape
        return r * c

    def object_points(self) -> Array:
        """The board's points ``(n_points, 3)`` in the board frame, row k the point with id k (z = 0)."""
        r, c = self.grid_shape
        i, j = np.divmod(np.arange(r * c), c)
        pts = np.zeros((r * c, 3))
        if self.type == "chessboard":
            assert self.square is not None
            pts[:, 0], pts[:, 1] = j * self.square, i * self.square
        elif self.type == "charuco":
            assert self.square is not None
            pts[:, 0], pts[:, 1] = (j + 1) * self.square, (i + 1) * self.square
        elif self.type == "circles":
            assert self.spacing is not None
            pts[:, 0], pts[:, 1] = j * self.spacing, i * self.spacing
        else:
            assert self.spacing is not None
            pts[:, 0], pts[:, 1] = (2 * j + i % 2) * self.spacing, i * self.spacing
        return pts

    @property
    def extent(self) -> tuple[float, float]:
        """Width (along x) and height (along y) of the printed pattern, in the length unit.

        Squares: the whole board of ``cols x rows`` squares; circle grids: the span of the
        circle centres plus one spacing of margin on each side.
        """
        if self.type in ("chessboard", "charuco"):
            assert self.square is not None
            return self.cols * self.square, self.rows * self.square
        pts = self.object_points()
        assert self.spacing is not None
        return float(pts[:, 0].max()) + 2 * self.spacing, float(pts[:, 1].max()) + 2 * self.spacing

    @property
    def pattern_origin(self) -> tuple[float, float]:
        """Board coordinates of the pattern's top-left corner (see :attr:`extent`)."""
        if self.type == "charuco":
            return 0.0, 0.0
        if self.type == "chessboard":
            assert self.square is not None
            return -self.square, -self.square
        assert self.spacing is not None
        return -self.spacing, -self.spacing


def _dictionary_name(fields: Fields) -> str:
    value = fields.require("dictionary", _MEANING["dictionary"])
    names = _ARUCO_NUMBERS
    if isinstance(value, int) and not isinstance(value, bool):
        if value not in names:
            raise fields.error("dictionary", f"`dictionary` {value} is not an OpenCV predefined dictionary number")
        return names[value]
    text = str(value).strip().upper()
    if not text.startswith("DICT_"):
        text = "DICT_" + text
    canonical = {name.upper(): name for name in names.values()}
    if text not in canonical:
        raise fields.error(
            "dictionary", f"unknown `dictionary` {value!r}; expected an OpenCV name such as DICT_6X6_250"
        )
    return canonical[text]


#: OpenCV's predefined ArUco dictionaries by number (``cv2.aruco.DICT_*``), so that files
#: from tools that store the number (ROS-Industrial: ``dictionary: 10``) read without OpenCV.
_ARUCO_NUMBERS = {
    k: f"DICT_{name}"
    for k, name in enumerate(
        [f"{b}X{b}_{n}" for b in (4, 5, 6, 7) for n in (50, 100, 250, 1000)]
        + ["ARUCO_ORIGINAL", "APRILTAG_16h5", "APRILTAG_25h9", "APRILTAG_36h10", "APRILTAG_36h11", "ARUCO_MIP_36h12"]
    )
}


def board_from_mapping(fields: Fields) -> Board:
    """A :class:`Board` from a file's fields (raises PoseFileError naming the file and the key)."""
    kind = str(fields.require("type", "one of " + ", ".join(BOARD_TYPES))).strip().lower().replace("_", "-")
    if kind not in BOARD_TYPES:
        raise fields.error("type", f"unknown board `type` {kind!r}; expected one of {', '.join(BOARD_TYPES)}")
    least = 3 if kind in ("chessboard", "charuco") else 2
    rows = fields.integer("rows", _MEANING["rows"], least)
    cols = fields.integer("cols", _MEANING["cols"], least)
    values: dict[str, object] = {}
    if kind in ("chessboard", "charuco"):
        values["square"] = fields.positive("square", _MEANING["square"])
    else:
        values["spacing"] = fields.positive("spacing", _MEANING["spacing"])
    if kind == "charuco":
        values["marker"] = fields.positive("marker", _MEANING["marker"])
        values["dictionary"] = _dictionary_name(fields)
        legacy = fields.data.get("legacy", False)
        if not isinstance(legacy, bool):
            raise fields.error("legacy", f"`legacy` must be true or false, got {legacy!r}")
        values["legacy"] = legacy
    try:
        return Board(kind, rows, cols, **values)  # type: ignore[arg-type]
    except DualQuatError as exc:
        raise PoseFileError(fields.path, None, f"{fields.what}: {exc}") from None


def read_board(path: str | os.PathLike[str]) -> Board:
    """Read a board file (YAML or JSON, see the module docstring).

    Raises
    ------
    PoseFileError
        One line naming the file (and the line): unreadable, not a mapping, a missing
        field, a value of the wrong kind, an unknown type or dictionary.
    """
    data, text = load_mapping(path)
    return board_from_mapping(Fields(path, data, text, "board file"))
