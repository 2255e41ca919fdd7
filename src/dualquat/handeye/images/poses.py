"""Camera poses from images for the pose-based path: detection, PnP and covariances, and their files.

:func:`detect_poses` is ``dualquat detect``: the target's pose ``T_camera_target`` in
every image where it is found, with its covariance (:func:`~dualquat.handeye.camera.pnp_covariance`
at the pixel noise pooled over all views).  :func:`write_camera_poses` writes the poses
as a CSV pose file with an ``image`` column (``image,x,y,z,qw,qx,qy,qz``), and the
covariances as JSON::

    {"format": "dualquat pose covariances", "version": 1,
     "convention": "R -> R Exp(dw) (dw in the target frame), t -> t + dt (camera frame)",
     "components": ["dwx", "dwy", "dwz", "dtx", "dty", "dtz"],
     "units": {"rotation": "rad", "translation": "m"}, "pixel_noise_px": 0.31,
     "poses": [{"image": "0.png", "covariance": [[...6 numbers...], ... 6 rows]}, ...]}

one entry per row of the CSV file, in the same order.
"""

from __future__ import annotations

import glob
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ... import quaternion as quat
from ...errors import DegenerateMotionError, PoseFileError
from ...io._atomic import atomic_writer
from ...io._text import format_float
from ..camera import CameraIntrinsics, pnp_covariance, solve_pnp
from .board import Board
from .detect import MIN_CHARUCO_POINTS, Detection, detect_board
from .intrinsics import calibrate_intrinsics

__all__ = ["IMAGE_SUFFIXES", "DetectedPoses", "detect_poses", "list_images", "pair_images", "write_camera_poses"]

Array = NDArray[np.float64]

#: File name endings taken as images when a folder is given.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm")


def list_images(where: str | os.PathLike[str]) -> list[Path]:
    """The image files of a folder (by their endings), or those a glob pattern matches, sorted by name.

    Raises
    ------
    PoseFileError
        If nothing matches.
    """
    text = os.fspath(where)
    if Path(text).is_dir():
        files = [p for p in Path(text).iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file()]
    else:
        files = [Path(p) for p in glob.glob(text) if Path(p).is_file()]
    if not files:
        raise PoseFileError(text, None, "no image files found (a folder of .png/.jpg/... files, or a glob pattern)")
    return sorted(files, key=lambda p: _natural(p.name))


def _natural(name: str) -> list[Any]:
    """Sort key that orders ``2.png`` before ``10.png``."""
    import re

    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", name)]


def pair_images(images: Sequence[Path], column: Sequence[str] | None, robot_path: str, n_robot: int) -> list[Path]:
    """The image of each robot pose: by the robot file's ``image`` column, else in file-name order.

    Raises
    ------
    PoseFileError
        A count that differs (without an ``image`` column), or a name in the column
        that is not among `images`.
    """
    if column is None:
        if len(images) != n_robot:
            raise PoseFileError(
                robot_path,
                None,
                f"has {n_robot} poses but {len(images)} images were given; pair them one to one "
                "(in file-name order) or name each pose's image in an `image` column",
            )
        return list(images)
    by_name = {p.name: p for p in images}
    out = []
    for k, name in enumerate(column):
        p = by_name.get(Path(name).name)
        if p is None:
            raise PoseFileError(robot_path, None, f"pose {k}: image {name!r} is not among the --images files")
        out.append(p)
    return out


@dataclass(frozen=True, eq=False)
class DetectedPoses:
    """The target's pose in each image where it was found.

    Attributes
    ----------
    names : tuple of str
        The images with a pose, in input order.
    T_camera_target : ndarray, shape (K, 4, 4)
    covariance : ndarray, shape (K, 6, 6)
        Of ``(δω, δt)`` in the convention of :mod:`dualquat.handeye.model`.
    rms : ndarray, shape (K,)
        PnP reprojection RMS, pixels.
    pixel_noise : float
        The pixel noise of the covariances (pooled over the views, or given), pixels.
    camera : CameraIntrinsics
    skipped : tuple of (str, str)
        ``(image, reason)`` of every image without a pose.
    detections : tuple of Detection
        Of every image, in input order.
    """

    names: tuple[str, ...]
    T_camera_target: Array
    covariance: Array
    rms: Array
    pixel_noise: float
    camera: CameraIntrinsics
    skipped: tuple[tuple[str, str], ...]
    detections: tuple[Detection, ...]


def detect_poses(
    images: Sequence[Any],
    board: Board,
    intrinsics: CameraIntrinsics | None = None,
    *,
    pixel_noise: float | None = None,
    names: Sequence[str] | None = None,
    min_points: int = MIN_CHARUCO_POINTS,
    progress: Callable[[str, float], None] | None = None,
) -> DetectedPoses:
    """Detect the board in every image and solve PnP (see the module docstring).

    Raises
    ------
    PoseFileError
        An unreadable image.
    DegenerateMotionError
        No image with a usable detection (or fewer than 3 when the intrinsics must be calibrated).
    """
    dets = []
    for k, item in enumerate(images):
        if progress is not None:
            progress("detecting", k / max(len(images), 1))
        name = (
            str(names[k])
            if names is not None
            else os.fspath(item)
            if isinstance(item, str | os.PathLike)
            else f"image {k}"
        )
        dets.append(
            item if isinstance(item, Detection) else detect_board(item, board, name=name, min_points=min_points)
        )
    if progress is not None:
        progress("detecting", 1.0)
    P = board.object_points()
    ok = [k for k, d in enumerate(dets) if d.ok]
    if not ok or (intrinsics is None and len(ok) < 3):
        raise DegenerateMotionError(f"The target was found in {len(ok)} of {len(dets)} images; too few to go on.")
    if intrinsics is None:
        size = dets[ok[0]].image_size
        camera = calibrate_intrinsics([P[dets[k].ids] for k in ok], [dets[k].pixels for k in ok], size).camera
    else:
        camera = intrinsics
    sols = {k: solve_pnp(P[dets[k].ids], dets[k].pixels, camera) for k in ok}
    if pixel_noise is None:
        ssq = sum(float(np.sum(s.errors**2)) for s in sols.values())
        dof = sum(2 * len(s.errors) - 6 for s in sols.values())
        sigma = float(np.sqrt(ssq / max(dof, 1)))
    else:
        sigma = float(pixel_noise)
    covs = np.array([pnp_covariance(P[dets[k].ids], sols[k].T_camera_target, camera, sigma) for k in ok])
    skipped = tuple((d.name, str(d.reason)) for d in dets if not d.ok)
    return DetectedPoses(
        names=tuple(dets[k].name for k in ok),
        T_camera_target=np.array([sols[k].T_camera_target for k in ok]),
        covariance=covs,
        rms=np.array([sols[k].rms for k in ok]),
        pixel_noise=sigma,
        camera=camera,
        skipped=skipped,
        detections=tuple(dets),
    )


def camera_poses_text(poses: DetectedPoses) -> str:
    """The CSV text: ``image,x,y,z,qw,qx,qy,qz``, one row per pose (``qw >= 0``)."""
    q = quat.canonical(quat.from_matrix(poses.T_camera_target[:, :3, :3]))
    lines = ["image,x,y,z,qw,qx,qy,qz"]
    for name, T, qq in zip(poses.names, poses.T_camera_target, q, strict=True):
        lines.append(",".join([Path(name).name, *(format_float(v) for v in (*T[:3, 3], *qq))]))
    return "\n".join(lines) + "\n"


def covariances_text(poses: DetectedPoses, length_unit: str = "m") -> str:
    """The JSON text of the covariance file (see the module docstring)."""
    data = {
        "format": "dualquat pose covariances",
        "version": 1,
        "convention": "R -> R Exp(dw) (dw in the target frame), t -> t + dt (camera frame)",
        "components": ["dwx", "dwy", "dwz", "dtx", "dty", "dtz"],
        "units": {"rotation": "rad", "translation": length_unit},
        "pixel_noise_px": poses.pixel_noise,
        "poses": [
            {"image": Path(name).name, "covariance": [[float(v) for v in row] for row in C]}
            for name, C in zip(poses.names, poses.covariance, strict=True)
        ],
    }
    return json.dumps(data, indent=1) + "\n"


def write_camera_poses(
    path: str | os.PathLike[str],
    poses: DetectedPoses,
    covariance_path: str | os.PathLike[str] | None = None,
    *,
    length_unit: str = "m",
    overwrite: bool = False,
) -> None:
    """Write the poses (CSV with an ``image`` column) and, where asked, their covariances (JSON), atomically."""
    with atomic_writer(path, overwrite=overwrite) as f:
        f.write(camera_poses_text(poses))
    if covariance_path is not None:
        with atomic_writer(covariance_path, overwrite=overwrite) as f:
            f.write(covariances_text(poses, length_unit))
