"""Pose files: readers, writers and conversion between them.

Every reader returns a :class:`PoseSeries` (``(N, 4, 4)`` rigid transforms
``T_a_b``, row-major, with optional times) or, for files that hold both sides of a
hand-eye calibration, a ``(robot, camera)`` pair of them.  Every writer writes to a
temporary file beside the target and renames it at the end, and never replaces an
existing file unless asked to (``overwrite=True``), nor ever a file passed in
``protect``.

There is no silent default quaternion order: a CSV file's header names its columns
(``qw, qx, qy, qz`` in any order), or the format defines them (TUM and ETH:
``qx qy qz qw``, scalar last).  Units (``unit="m" | "mm"``, ``to_unit=``) and
direction (``invert=True`` for files that store the inverse transform) are explicit
options of every reader.  Anything that is not a finite rigid transform is a
:class:`~dualquat.errors.PoseFileError` (a ``ValueError``) whose one-line message
names the file, the line and the problem::

    robot.csv:12: quaternion (qw, qx, qy, qz) has zero norm (not read as the identity)

Rotation blocks and quaternions are accepted as files print them: within ``tol``
(default 1e-3, enough for 4 significant digits) of a rotation they are replaced by
the nearest one, and the series' ``repairs`` (a :class:`Repairs` record) says how many
were and how far off the worst one was; further off is an error.

Formats: ``csv``, ``tum``, ``eth``, ``json``, ``opencv-yaml`` (one series) and
``moveit``, ``camodocal`` (pairs); see :mod:`dualquat.io.dispatch`.
"""

from .._repair import INPUT_TOL, Repairs
from ..errors import PoseFileError
from .covariances import read_pose_covariances
from .dispatch import (
    FORMATS,
    PAIR_FORMATS,
    SERIES_FORMATS,
    convert,
    detect_format,
    read_pose_pairs,
    read_poses,
    write_pose_pairs,
    write_poses,
)
from .json_file import read_json, read_moveit_samples, write_json, write_moveit_samples
from .opencv_yaml import (
    read_camodocal_pairs,
    read_opencv_poses,
    read_opencv_yaml,
    write_camodocal_pairs,
    write_opencv_yaml,
)
from .series import UNITS, PoseSeries, Unit
from .table import ACCEPTED_COLUMNS, read_csv, read_image_column, write_csv
from .timing import TimeOrderReport, sort_and_deduplicate
from .trajectory import ETH_COLUMNS, TUM_COLUMNS, read_eth, read_tum, write_tum

__all__ = [
    "ACCEPTED_COLUMNS",
    "ETH_COLUMNS",
    "FORMATS",
    "INPUT_TOL",
    "PAIR_FORMATS",
    "SERIES_FORMATS",
    "TUM_COLUMNS",
    "UNITS",
    "PoseFileError",
    "PoseSeries",
    "Repairs",
    "TimeOrderReport",
    "Unit",
    "convert",
    "detect_format",
    "read_camodocal_pairs",
    "read_csv",
    "read_eth",
    "read_image_column",
    "read_json",
    "read_moveit_samples",
    "read_opencv_poses",
    "read_opencv_yaml",
    "read_pose_covariances",
    "read_pose_pairs",
    "read_poses",
    "read_tum",
    "sort_and_deduplicate",
    "write_camodocal_pairs",
    "write_csv",
    "write_json",
    "write_moveit_samples",
    "write_opencv_yaml",
    "write_pose_pairs",
    "write_poses",
    "write_tum",
]
