"""JSON pose files: lists of 4 x 4 matrices, and the MoveIt calibration sample file.

Layouts read
------------
- a list of row-major 4 x 4 matrices ``[[[r11, r12, r13, tx], ..., [0, 0, 0, 1]], ...]``;
- an object holding such a list under ``"poses"`` (or the key passed as `key`),
  with optional ``"times"`` (a list of numbers, seconds) beside it;
- MoveIt (``moveit_calibration``'s ``pose_samples.json``): a list of samples
  ``[T_base_effector, T_sensor_object]``, two 4 x 4 matrices each
  (:func:`read_moveit_samples`).

JSON does not keep line numbers once parsed, so errors name the element instead,
as a JSON path: ``poses.json: [3][1]: not a rigid transform: ...``.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any, TextIO

import numpy as np

from .._repair import INPUT_TOL
from ..errors import PoseFileError
from ._atomic import atomic_writer
from ._build import check_options, check_pairs, finish, poses_from_matrices
from ._text import format_float, read_text
from .series import PoseSeries, Unit

__all__ = ["load_json", "read_json", "read_moveit_samples", "write_json", "write_moveit_samples"]

PathLike = str | os.PathLike[str]

#: The key of the list of matrices in a JSON object, unless the caller names another.
POSES_KEY = "poses"


class _OutOfRange(str):
    """The text of a JSON number beyond the float64 range (``1e400``, an integer of 400 digits)."""


def _number(text: str) -> float | _OutOfRange:
    """Every JSON number as a float64 (integers too: no 4,300-digit limit, no int64 overflow)."""
    x = float(text)
    return x if math.isfinite(x) else _OutOfRange(text)


def load_json(path: PathLike, text: str | None = None) -> Any:
    """The parsed JSON of `path` (or of its `text`), every number a float; PoseFileError naming the line otherwise.

    A number beyond float64 is kept as its text and reported where it is used;
    ``NaN`` and ``Infinity`` (which Python's json accepts) are read as such and
    refused where they are used; nesting deeper than Python's parser goes is an error.
    """
    if text is None:
        text = read_text(path)
    if not text.strip():
        raise PoseFileError(path, None, "no poses in the file (it is empty)")
    try:
        return json.loads(text, parse_int=_number, parse_float=_number)
    except json.JSONDecodeError as exc:
        raise PoseFileError(path, exc.lineno, f"not valid JSON: {exc.msg} (column {exc.colno})") from None
    except RecursionError:
        raise PoseFileError(path, None, "JSON nested too deeply to be a pose file (over about 1,000 levels)") from None


def _is_number(x: Any) -> bool:
    return isinstance(x, float)


def _show(x: Any) -> str:
    """A JSON value in a message: short text as it is, anything long or nested described."""
    if isinstance(x, str):
        return json.dumps(x if len(x) <= 40 else x[:40] + "...")
    if isinstance(x, list | dict):
        return _describe(x)
    return json.dumps(x)


def _matrix(path: PathLike, obj: Any, where: str) -> list[list[float]]:
    """Check that `obj` is a 4 x 4 list of finite numbers; PoseFileError naming `where` otherwise."""
    if not isinstance(obj, list) or len(obj) != 4 or not all(isinstance(r, list) and len(r) == 4 for r in obj):
        raise PoseFileError(
            path, None, f"{where}: expected a 4 x 4 matrix (a list of 4 rows of 4 numbers), got {_describe(obj)}"
        )
    for i, row in enumerate(obj):
        for j, x in enumerate(row):
            _check_number(path, x, f"{where}[{i}][{j}]")
    return obj


def _check_number(path: PathLike, x: Any, where: str) -> None:
    if isinstance(x, _OutOfRange):
        shown = x if len(x) <= 30 else f"{x[:20]}... ({len(x)} characters)"
        raise PoseFileError(path, None, f"{where}: the number {shown} is beyond the float64 range")
    if not _is_number(x):
        raise PoseFileError(path, None, f"{where}: not a number: {_show(x)}")
    if not math.isfinite(x):
        raise PoseFileError(path, None, f"{where}: NaN or inf")


def _describe(obj: Any) -> str:
    """A few words on what a JSON value is, for "expected ..., got ..." messages."""
    if isinstance(obj, list):
        if obj and all(isinstance(r, list) and all(_is_number(x) for x in r) for r in obj):
            sizes = sorted({len(r) for r in obj})
            return f"{len(obj)} rows of {', '.join(map(str, sizes[:5]))}{', ...' if len(sizes) > 5 else ''} numbers"
        return f"a list of length {len(obj)}"
    if isinstance(obj, dict):
        return "an object"
    if isinstance(obj, str):
        return "a number beyond the float64 range" if isinstance(obj, _OutOfRange) else "a string"
    if isinstance(obj, bool) or obj is None:
        return json.dumps(obj)
    return "a number"


def _matrices(path: PathLike, items: Any, where: str, per_item: int) -> tuple[np.ndarray, list[str]]:
    """``(N, per_item, 4, 4)`` array from a list; and the JSON path of each matrix."""
    if not isinstance(items, list):
        raise PoseFileError(path, None, f"{where or 'the top level'}: expected a list of poses, got {_describe(items)}")
    if not items:
        raise PoseFileError(path, None, "no poses in the file (the list is empty)")
    out = np.empty((len(items), per_item, 4, 4))
    paths: list[str] = []
    for k, item in enumerate(items):
        if per_item == 1:
            out[k, 0] = _matrix(path, item, f"{where}[{k}]")
            paths.append(f"{where}[{k}]")
            continue
        if not isinstance(item, list) or len(item) != per_item:
            raise PoseFileError(
                path, None, f"{where}[{k}]: expected a pair [T_base_effector, T_sensor_object], got {_describe(item)}"
            )
        for s in range(per_item):
            out[k, s] = _matrix(path, item[s], f"{where}[{k}][{s}]")
            paths.append(f"{where}[{k}][{s}]")
    return out, paths


def _is_pair_list(obj: Any) -> bool:
    """Whether `obj` looks like MoveIt samples (a list whose first item is a list of two matrices)."""
    return (
        isinstance(obj, list)
        and bool(obj)
        and isinstance(obj[0], list)
        and len(obj[0]) == 2
        and all(isinstance(m, list) and len(m) == 4 and isinstance(m[0], list) for m in obj[0])
    )


def read_json(
    path: PathLike,
    *,
    key: str | None = None,
    unit: Unit = "m",
    to_unit: Unit | None = None,
    invert: bool = False,
    tol: float = INPUT_TOL,
) -> PoseSeries:
    """Read a JSON list of 4 x 4 matrices, or an object holding one (see the module docstring).

    Parameters
    ----------
    path : str or path-like
        The file.
    key : str, optional
        The key of the list in a JSON object; default ``"poses"``.  Times are read
        from ``"times"`` beside it when present.
    unit, to_unit, invert, tol
        As for :func:`dualquat.io.read_csv`.

    Returns
    -------
    PoseSeries
        ``format="json"``.

    Raises
    ------
    PoseFileError
        Naming the file and the element (or the line, for invalid JSON): not a list of
        4 x 4 matrices, a non-number, NaN or inf, a matrix that is not rigid, an empty
        list, a times list of another length, or a MoveIt pair file (read it with
        :func:`read_moveit_samples`).
    """
    check_options(unit, to_unit, tol)
    data = load_json(path)
    raw_times = None
    where = ""
    if isinstance(data, dict):
        name = POSES_KEY if key is None else key
        if name not in data:
            keys = ", ".join(repr(k if len(k) <= 40 else k[:40] + "...") for k in list(data)[:10]) or "none"
            keys += ", ..." if len(data) > 10 else ""
            raise PoseFileError(path, None, f"no {name!r} key in the JSON object (keys: {keys})")
        where = f"[{json.dumps(name)}]"
        raw_times = data.get("times")
        data = data[name]
    elif key is not None:
        raise PoseFileError(path, None, f"the top level is {_describe(data)}, not an object with the key {key!r}")
    if _is_pair_list(data):
        raise PoseFileError(
            path,
            None,
            "holds pairs of matrices (MoveIt samples); read it with read_moveit_samples or read_pose_pairs "
            "(command line: --pairs FILE)",
        )
    mats, paths = _matrices(path, data, where, 1)
    locate = lambda i: (None, paths[i] + ": ")  # noqa: E731
    built = poses_from_matrices(path, mats[:, 0], locate, tol)
    times = None if raw_times is None else _times(path, raw_times, len(mats))
    return finish(path, built, times, "json", unit, to_unit, invert, locate)


def _times(path: PathLike, obj: Any, n: int) -> np.ndarray:
    if not isinstance(obj, list):
        raise PoseFileError(path, None, f'["times"]: expected a list of numbers, got {_describe(obj)}')
    for k, x in enumerate(obj):
        _check_number(path, x, f'["times"][{k}]')
    if len(obj) != n:
        raise PoseFileError(path, None, f'["times"] has {len(obj)} entries but there are {n} poses')
    return np.array(obj, dtype=np.float64)


def read_moveit_samples(
    path: PathLike,
    *,
    unit: Unit = "m",
    to_unit: Unit | None = None,
    invert_robot: bool = False,
    invert_camera: bool = False,
    tol: float = INPUT_TOL,
) -> tuple[PoseSeries, PoseSeries]:
    """Read MoveIt calibration samples: a JSON list of ``[T_base_effector, T_sensor_object]``.

    Parameters
    ----------
    path : str or path-like
        The file (``pose_samples.json`` of ``moveit_calibration``).
    unit, to_unit, tol
        As for :func:`dualquat.io.read_csv` (MoveIt writes metres).
    invert_robot, invert_camera : bool
        That side stores the inverse transforms: return ``T^-1`` of its poses.

    Returns
    -------
    robot, camera : PoseSeries
        ``T_base_effector`` (effector pose in the robot base) and ``T_sensor_object``
        (target pose in the camera), ``format="moveit"``, one per sample, no times.

    Raises
    ------
    PoseFileError
        Naming the file and the element, e.g. ``[3][1]: not a rigid transform: ...``.
    """
    check_options(unit, to_unit, tol)
    data = load_json(path)
    mats, paths = _matrices(path, data, "", 2)
    sides = []
    for s, inv in ((0, invert_robot), (1, invert_camera)):
        locate = lambda i, s=s: (None, paths[2 * i + s] + ": ")  # noqa: E731
        built = poses_from_matrices(path, mats[:, s], locate, tol)
        sides.append(finish(path, built, None, "moveit", unit, to_unit, inv, locate))
    return sides[0], sides[1]


def _matrix_text(m: np.ndarray) -> str:
    return "[" + ", ".join("[" + ", ".join(format_float(x) for x in row) + "]" for row in m) + "]"


def _write_list(f: TextIO, items: list[str], indent: str) -> None:
    f.write("[\n")
    for k, item in enumerate(items):
        f.write(indent + item + (",\n" if k + 1 < len(items) else "\n"))


def write_json(
    path: PathLike,
    series: PoseSeries,
    *,
    unit: Unit | None = None,
    overwrite: bool = False,
    protect: tuple[PathLike, ...] = (),
) -> None:
    """Write the poses as a JSON list of row-major 4 x 4 matrices, one matrix per line.

    With times, the file is an object ``{"times": [...], "poses": [...]}`` instead, so
    that no timestamp is lost; :func:`read_json` reads both.  Numbers are written with
    ``repr`` (the shortest text that reads back as the same float64).

    Parameters
    ----------
    path, unit, overwrite, protect
        As for :func:`dualquat.io.write_csv`.
    series : PoseSeries
        The poses.
    """
    s = series if unit is None else series.to_unit(unit)
    items = [_matrix_text(m) for m in s.poses]
    with atomic_writer(path, overwrite=overwrite, protect=protect) as f:
        if s.times is None:
            _write_list(f, items, "  ")
            f.write("]\n")
        else:
            f.write('{\n  "times": [' + ", ".join(format_float(t) for t in s.times) + "],\n")
            f.write('  "poses": ')
            _write_list(f, items, "    ")
            f.write("  ]\n}\n")


def write_moveit_samples(
    path: PathLike,
    robot: PoseSeries,
    camera: PoseSeries,
    *,
    unit: Unit | None = None,
    overwrite: bool = False,
    protect: tuple[PathLike, ...] = (),
) -> None:
    """Write pose pairs as MoveIt samples: a JSON list of ``[T_base_effector, T_sensor_object]``, one per line.

    Parameters
    ----------
    path, unit, overwrite, protect
        As for :func:`dualquat.io.write_csv` (`unit` applies to both sides).
    robot, camera : PoseSeries
        The two sides, the same number of poses (times are not written: MoveIt has none).

    Raises
    ------
    PoseFileError
        If the two sides hold different numbers of poses, or as for writing any file.
    """
    r = robot if unit is None else robot.to_unit(unit)
    c = camera if unit is None else camera.to_unit(unit)
    check_pairs(path, r, c)
    items = ["[" + _matrix_text(a) + ", " + _matrix_text(b) + "]" for a, b in zip(r.poses, c.poses, strict=True)]
    with atomic_writer(path, overwrite=overwrite, protect=protect) as f:
        _write_list(f, items, "  ")
        f.write("]\n")
