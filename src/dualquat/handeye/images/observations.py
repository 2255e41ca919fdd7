"""ROS-Industrial industrial_calibration observation files: image + robot pose pairs in one YAML file.

The layout (``cal_data.yaml`` of industrial_calibration's examples)::

    data:
      - image: images/0.png      # paths relative to the file
        pose: poses/0.yaml       # x, y, z (metres), qx, qy, qz, qw (scalar last)
      - ...
    target_finder:               # optional: the board
      type: CharucoGridTargetFinder
      rows: 7
      cols: 5
      chessboard_dim: 0.036195
      aruco_marker_dim: 0.018256
      dictionary: 10             # cv2.aruco.DICT_6X6_250
    intrinsics: {fx: ..., fy: ..., cx: ..., cy: ...}   # optional: a pinhole camera
    static_camera: true          # optional: eye-to-hand (true) or eye-in-hand (false)

Each pose file holds the robot's pose of the target mount (eye-to-hand) or of the
camera mount (eye-in-hand) in the base frame: ``T_base_gripper``.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..._repair import INPUT_TOL
from ...io._build import poses_from_quaternions
from ...io.series import PoseSeries, Unit, unit_factor
from ..camera import CameraIntrinsics
from ._files import Fields, load_mapping
from .board import Board, board_from_mapping
from .intrinsics import intrinsics_from_mapping

__all__ = ["Observations", "is_observation_file", "read_observations"]

_FINDERS = {
    "CharucoGridTargetFinder": "charuco",
    "ModifiedCircleGridTargetFinder": "circles",
    "CircleGridTargetFinder": "circles",
}


@dataclass(frozen=True, eq=False)
class Observations:
    """What an observation file holds.

    Attributes
    ----------
    images : tuple of Path
        The image files, in the file's order.
    robot : PoseSeries
        ``T_base_gripper`` for each image.
    board : Board or None
        From ``target_finder``, when it names a supported target.
    intrinsics : CameraIntrinsics or None
        From ``intrinsics``.
    static_camera : bool or None
        True: eye-to-hand; False: eye-in-hand; None: not said.
    """

    images: tuple[Path, ...]
    robot: PoseSeries
    board: Board | None
    intrinsics: CameraIntrinsics | None
    static_camera: bool | None

    @property
    def setup(self) -> str | None:
        """``"eye-to-hand"``, ``"eye-in-hand"`` or None, from ``static_camera``."""
        return None if self.static_camera is None else ("eye-to-hand" if self.static_camera else "eye-in-hand")


def is_observation_file(path: str | os.PathLike[str]) -> bool:
    """Whether `path` is a YAML file with a ``data:`` list of image / pose pairs (read cheaply, no error)."""
    try:
        with open(path, encoding="utf-8", errors="replace") as f:
            text = f.read(65536)
    except OSError:
        return False
    return "data:" in text and "image:" in text and "pose:" in text


def _board(path: str | os.PathLike[str], finder: Mapping[str, object], text: str) -> Board | None:
    kind = _FINDERS.get(str(finder.get("type", "")))
    if kind is None:
        return None
    values = dict(finder)
    values["type"] = kind
    if kind == "charuco":
        values.setdefault("square", values.get("chessboard_dim"))
        values.setdefault("marker", values.get("aruco_marker_dim"))
    else:
        values.setdefault("spacing", values.get("spacing"))
    return board_from_mapping(Fields(path, values, text, "target_finder"))


def _pose_fields(path: Path, unit: Unit) -> tuple[np.ndarray, np.ndarray]:
    """The position ``(3,)`` (in `unit`) and the quaternion ``(w, x, y, z)`` of one pose file."""
    data, text = load_mapping(path)
    f = Fields(path, data, text, "pose file")
    t = np.array([f.number(k, "metres") for k in ("x", "y", "z")]) * unit_factor("m", unit)
    q = np.array([f.number(k, "quaternion, scalar last") for k in ("qw", "qx", "qy", "qz")])
    return t, q


def read_observations(path: str | os.PathLike[str], *, unit: Unit = "m", tol: float = INPUT_TOL) -> Observations:
    """Read an industrial_calibration observation file (see the module docstring).

    Parameters
    ----------
    path : str or path-like
    unit : {"m", "mm"}
        The length unit to return the robot poses in (the files are in metres).
    tol : float
        How far a printed quaternion may be off unit before it is an error (the
        readers' limit, :data:`dualquat._repair.INPUT_TOL`); within it, it is normalised
        and counted in the series' ``repairs``.

    Raises
    ------
    PoseFileError
        One line naming the file (or the pose file) and the problem.
    """
    data, text = load_mapping(path)
    fields = Fields(path, data, text, "observation file")
    entries = fields.require("data", "a list of {image, pose} pairs")
    if not isinstance(entries, list) or not entries:
        raise fields.error("data", "`data` must be a non-empty list of {image: ..., pose: ...} pairs")
    base = Path(path).resolve().parent
    images, pose_files, positions, quaternions = [], [], [], []
    for k, entry in enumerate(entries):
        if not isinstance(entry, Mapping) or "image" not in entry or "pose" not in entry:
            raise fields.error("data", f"`data` item {k} must have `image` and `pose`, got {entry!r}")
        images.append(base / str(entry["image"]))
        pose_files.append(base / str(entry["pose"]))
        t, q = _pose_fields(pose_files[-1], unit)
        positions.append(t)
        quaternions.append(q)
    # One checked construction for all poses, as every reader does: printed quaternions are
    # normalised within the input tolerance and counted (the series' repairs).
    poses, repairs = poses_from_quaternions(
        path, np.stack(positions), np.stack(quaternions), lambda i: (None, f"{pose_files[i].name}: "), tol
    )
    finder = data.get("target_finder")
    board = _board(path, finder, text) if isinstance(finder, Mapping) else None
    camera = intrinsics_from_mapping(fields) if isinstance(data.get("intrinsics"), Mapping) else None
    static = data.get("static_camera")
    if static is not None and not isinstance(static, bool):
        raise fields.error("static_camera", f"`static_camera` must be true or false, got {static!r}")
    robot = PoseSeries(poses, None, os.fspath(path), "industrial-calibration", unit, repairs=repairs)
    return Observations(tuple(images), robot, board, camera, static)
