"""Reading and writing any supported pose file by format name, telling formats apart, and ``convert``.

Formats
-------
===============  =====  ==============================================  ============================================
name             sides  what                                            reader / writer
===============  =====  ==============================================  ============================================
``csv``          1      CSV whose header names the columns              read_csv / write_csv
``tum``          1      ``timestamp tx ty tz qx qy qz qw``              read_tum / write_tum
``eth``          1      ETH ASL ``t, x, y, z, qx, qy, qz, qw``          read_eth (no writer)
``json``         1      list of 4 x 4 matrices                          read_json / write_json
``opencv-yaml``  1      OpenCV YAML ``T_0`` .. ``T_{N-1}``              read_opencv_poses / write_opencv_yaml
``moveit``       2      MoveIt ``[T_base_effector, T_sensor_object]``   read_moveit_samples / write_moveit_samples
``camodocal``    2      OpenCV YAML ``frameCount``, ``T1_i``, ``T2_i``  read_camodocal_pairs / write_camodocal_pairs
===============  =====  ==============================================  ============================================

``format="auto"`` (reading) looks at the content, never guesses a column order:
a ``%YAML`` first line is OpenCV YAML (``camodocal`` if it holds ``T1_0``), a
first character ``[`` or ``{`` is JSON (``moveit`` if its items are pairs of
matrices), a ``.tum`` file is TUM, and anything else must be a CSV file with a
header.  A headerless table is an error that says to pass ``format="tum"`` or
``format="eth"``.  For writing, ``auto`` goes by the extension: ``.csv``, ``.tum``,
``.json`` (``moveit`` for pairs), ``.yml`` / ``.yaml`` (``camodocal`` for pairs).
"""

from __future__ import annotations

import os
from pathlib import Path

from .._repair import INPUT_TOL
from ..errors import DualQuatError, PoseFileError
from ._atomic import check_writable
from ._text import read_text
from .json_file import _is_pair_list, load_json, read_json, read_moveit_samples, write_json, write_moveit_samples
from .opencv_yaml import (
    parse_opencv_yaml,
    read_camodocal_pairs,
    read_opencv_poses,
    write_camodocal_pairs,
    write_opencv_yaml,
)
from .series import PoseSeries, Unit
from .table import read_csv, write_csv
from .trajectory import read_eth, read_tum, write_tum

__all__ = [
    "FORMATS",
    "PAIR_FORMATS",
    "SERIES_FORMATS",
    "convert",
    "detect_format",
    "read_pose_pairs",
    "read_poses",
    "write_pose_pairs",
    "write_poses",
]

PathLike = str | os.PathLike[str]

#: Formats that hold one pose series.
SERIES_FORMATS = ("csv", "tum", "eth", "json", "opencv-yaml")
#: Formats that hold robot and camera poses side by side.
PAIR_FORMATS = ("moveit", "camodocal")
#: Every format name (``"auto"`` aside).
FORMATS = SERIES_FORMATS + PAIR_FORMATS

_WRITE_EXT = {".csv": "csv", ".tum": "tum", ".json": "json", ".yml": "opencv-yaml", ".yaml": "opencv-yaml"}
_PAIR_OF = {"json": "moveit", "opencv-yaml": "camodocal"}


def _known(path: PathLike, fmt: str, allowed: tuple[str, ...]) -> None:
    if fmt != "auto" and fmt not in allowed:
        kind = "unknown format" if fmt not in FORMATS else "format"
        extra = "" if fmt not in FORMATS else " does not fit here"
        raise PoseFileError(path, None, f"{kind} {fmt!r}{extra}; expected one of: auto, {', '.join(allowed)}")


def detect_format(path: PathLike) -> str:
    """The format name of a pose file, from its content (and a ``.tum`` extension); see the module docstring.

    Returns ``"csv"`` for any other text: :func:`read_csv` then insists on a header.

    Raises
    ------
    PoseFileError
        If the file cannot be read, is empty, or is JSON / YAML that does not parse.
    """
    if Path(path).suffix.lower() == ".tum":
        return "tum"
    text = read_text(path)
    head = text.lstrip()
    if not head:
        raise PoseFileError(path, None, "no poses in the file (it is empty)")
    if head.startswith("%YAML"):
        entries = parse_opencv_yaml(path)
        return "camodocal" if "T1_0" in entries and "T2_0" in entries else "opencv-yaml"
    if head[0] in "[{":
        return "moveit" if _is_pair_list(load_json(path, text)) else "json"
    return "csv"


def read_poses(
    path: PathLike,
    format: str = "auto",
    *,
    unit: Unit = "m",
    to_unit: Unit | None = None,
    invert: bool = False,
    tol: float = INPUT_TOL,
) -> PoseSeries:
    """Read one pose series from a file of any single-series format.

    Parameters
    ----------
    path : str or path-like
        The file.
    format : str
        ``"auto"`` (from the content, see the module docstring) or one of
        :data:`SERIES_FORMATS`.
    unit, to_unit, invert, tol
        As for :func:`dualquat.io.read_csv`.

    Raises
    ------
    PoseFileError
        An unknown format, a pair file (read it with :func:`read_pose_pairs`), and
        every error of the reader.
    """
    _known(path, format, SERIES_FORMATS)
    fmt = detect_format(path) if format == "auto" else format
    if fmt in PAIR_FORMATS:
        raise PoseFileError(
            path, None, f"holds pose pairs ({fmt}); read it with read_pose_pairs (command line: --pairs FILE)"
        )
    opts = {"unit": unit, "to_unit": to_unit, "invert": invert, "tol": tol}
    if fmt == "csv":
        return read_csv(path, **opts)  # type: ignore[arg-type]
    if fmt == "tum":
        return read_tum(path, **opts)  # type: ignore[arg-type]
    if fmt == "eth":
        return read_eth(path, **opts)  # type: ignore[arg-type]
    if fmt == "json":
        return read_json(path, **opts)  # type: ignore[arg-type]
    return read_opencv_poses(path, **opts)  # type: ignore[arg-type]


def read_pose_pairs(
    path: PathLike,
    format: str = "auto",
    *,
    unit: Unit = "m",
    to_unit: Unit | None = None,
    invert_robot: bool = False,
    invert_camera: bool = False,
    tol: float = INPUT_TOL,
) -> tuple[PoseSeries, PoseSeries]:
    """Read robot and camera poses from one file (MoveIt JSON or camodocal YAML).

    Parameters
    ----------
    path : str or path-like
        The file.
    format : str
        ``"auto"``, ``"moveit"`` or ``"camodocal"``.
    unit, to_unit, tol
        As for :func:`dualquat.io.read_csv`.
    invert_robot, invert_camera : bool
        That side stores the inverse transforms.

    Returns
    -------
    robot, camera : PoseSeries

    Raises
    ------
    PoseFileError
        An unknown format, a single-series file, and every error of the reader.
    """
    _known(path, format, PAIR_FORMATS)
    fmt = detect_format(path) if format == "auto" else format
    if fmt not in PAIR_FORMATS:
        raise PoseFileError(
            path, None, f"holds one pose series ({fmt}), not pairs; pairs are read from MoveIt JSON or camodocal YAML"
        )
    reader = read_moveit_samples if fmt == "moveit" else read_camodocal_pairs
    return reader(path, unit=unit, to_unit=to_unit, invert_robot=invert_robot, invert_camera=invert_camera, tol=tol)


def _out_format(path: PathLike, format: str, pairs: bool) -> str:
    allowed = PAIR_FORMATS if pairs else tuple(f for f in SERIES_FORMATS if f != "eth")
    _known(path, format, allowed)
    if format != "auto":
        return format
    ext = Path(path).suffix.lower()
    fmt = _WRITE_EXT.get(ext)
    if pairs and fmt is not None:
        fmt = _PAIR_OF.get(fmt)
    if fmt is None:
        raise PoseFileError(
            path, None, f"cannot tell the format from the extension {ext!r}; pass one of: {', '.join(allowed)}"
        )
    return fmt


def write_poses(
    path: PathLike,
    series: PoseSeries,
    format: str = "auto",
    *,
    unit: Unit | None = None,
    overwrite: bool = False,
    protect: tuple[PathLike, ...] = (),
) -> str:
    """Write one pose series in any writable single-series format; return the format name used.

    Parameters
    ----------
    path : str or path-like
        The output file (written to a temporary file beside it, then renamed).
    series : PoseSeries
        The poses.
    format : str
        ``"auto"`` (from the extension: ``.csv``, ``.tum``, ``.json``, ``.yml`` / ``.yaml``)
        or ``"csv"``, ``"tum"``, ``"json"``, ``"opencv-yaml"``.
    unit, overwrite, protect
        As for :func:`dualquat.io.write_csv`.
    """
    fmt = _out_format(path, format, pairs=False)
    writer = {"csv": write_csv, "tum": write_tum, "json": write_json, "opencv-yaml": write_opencv_yaml}[fmt]
    writer(path, series, unit=unit, overwrite=overwrite, protect=protect)
    return fmt


def write_pose_pairs(
    path: PathLike,
    robot: PoseSeries,
    camera: PoseSeries,
    format: str = "auto",
    *,
    unit: Unit | None = None,
    overwrite: bool = False,
    protect: tuple[PathLike, ...] = (),
) -> str:
    """Write robot and camera poses to one file (``moveit`` JSON or ``camodocal`` YAML); return the format used."""
    fmt = _out_format(path, format, pairs=True)
    writer = write_moveit_samples if fmt == "moveit" else write_camodocal_pairs
    writer(path, robot, camera, unit=unit, overwrite=overwrite, protect=protect)
    return fmt


def convert(
    in_path: PathLike,
    out_path: PathLike,
    *,
    in_format: str = "auto",
    out_format: str = "auto",
    unit: Unit = "m",
    to_unit: Unit | None = None,
    invert: bool = False,
    invert_robot: bool = False,
    invert_camera: bool = False,
    overwrite: bool = False,
    tol: float = INPUT_TOL,
    pairs: bool | None = None,
) -> PoseSeries | tuple[PoseSeries, PoseSeries]:
    """Convert a pose file to another format, unit or direction (``dualquat convert IN OUT``).

    The output is written to a temporary file and renamed at the end, never replaces
    the input, and replaces another existing file only with ``overwrite=True``.  Poses
    stay in file order (sort with :func:`dualquat.io.sort_and_deduplicate` first if
    needed).

    Parameters
    ----------
    in_path, out_path : str or path-like
        The input and output files.
    in_format : str
        ``"auto"`` or a name of :data:`FORMATS` (see :func:`read_poses`).
    out_format : str
        ``"auto"`` (from the output's extension) or a writable format name.
    unit : {"m", "mm"}
        The unit of the input's translations.
    to_unit : {"m", "mm"}, optional
        The unit to write; default `unit`.
    invert : bool
        The input stores inverse transforms (single-series files).
    invert_robot, invert_camera : bool
        The same, for one side of a pair file.
    overwrite : bool
        Replace an existing output file.
    tol : float
        Tolerance of the rotation checks (see :func:`dualquat.io.read_csv`).
    pairs : bool, optional
        Whether the input is a pair file; default: from its format.

    Returns
    -------
    PoseSeries or (PoseSeries, PoseSeries)
        What was written.

    Raises
    ------
    PoseFileError
        Any error reading or writing, an output that is the input, an existing output
        without `overwrite`, a pair file converted to a single-series format (or the
        reverse).
    DualQuatError
        ``invert`` given for a pair file, or ``invert_robot`` / ``invert_camera`` for a
        single series.
    """
    protect = (in_path,)
    check_writable(out_path, overwrite=overwrite, protect=protect)
    if pairs is None:
        fmt = detect_format(in_path) if in_format == "auto" else in_format
        pairs = fmt in PAIR_FORMATS
    out_fmt = _out_format(out_path, out_format, pairs)  # before reading: a bad name fails at once
    if pairs:
        if invert:
            raise DualQuatError(
                "`invert` (--invert) applies to single-series files; for pairs use `invert_robot` / "
                "`invert_camera` (--invert-robot / --invert-camera)."
            )
        robot, camera = read_pose_pairs(
            in_path,
            in_format,
            unit=unit,
            to_unit=to_unit,
            invert_robot=invert_robot,
            invert_camera=invert_camera,
            tol=tol,
        )
        write_pose_pairs(out_path, robot, camera, out_fmt, overwrite=overwrite, protect=protect)
        return robot, camera
    if invert_robot or invert_camera:
        raise DualQuatError(
            "`invert_robot` / `invert_camera` (--invert-robot / --invert-camera) apply to pair files; "
            "for one series use `invert` (--invert)."
        )
    series = read_poses(in_path, in_format, unit=unit, to_unit=to_unit, invert=invert, tol=tol)
    write_poses(out_path, series, out_fmt, overwrite=overwrite, protect=protect)
    return series
