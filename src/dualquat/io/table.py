"""CSV files whose header names the columns.

The header is the first line that is not blank and not a ``#`` comment, or, when
that line already holds numbers, the ``#`` comment line just before it if it has
as many fields (so ``numpy.savetxt(..., header=...)`` files and TUM files with a
``# timestamp tx ty tz qx qy qz qw`` line read too).  Fields are separated by
commas, or by tabs, or by blanks: whichever the header uses, in that order.  Names
are case-insensitive, blanks and surrounding quotes ignored, any column order.

Accepted columns (each row is one pose)
---------------------------------------
=====================  ==================================================================
what                   names
=====================  ==================================================================
time (optional)        ``t``, ``time`` or ``timestamp`` (seconds)
position               ``x, y, z``; or ``tx, ty, tz``; or ``pos_x, pos_y, pos_z``;
                       or ``position_x, position_y, position_z``
rotation, one of:
 quaternion            ``qw, qx, qy, qz`` (any order; or ``q_w``.., ``quat_w``..):
                       Hamilton, the names say which is the scalar
 rotation vector       ``rx, ry, rz`` (or ``rotvec_x``..): axis times angle, radians
 3 x 3 matrix          ``r11, r12, r13, r21, ..., r33``: ``rij`` is row i, column j
                       (1-based), with the position columns above
full matrix            ``m00 .. m23`` (3 x 4) or ``m00 .. m33`` (4 x 4), or the same with
                       ``T`` (``T00 .. T33``): ``mij`` is row i, column j (0-based),
                       the translation is ``m03, m13, m23``; no position columns then
=====================  ==================================================================

An optional text column ``image`` (or ``image_file``, ``filename``) names the image
taken at each pose; :func:`read_csv` skips it and :func:`read_image_column` returns it
(``dualquat calibrate --images`` pairs images with robot poses by it).

There is no default column order: a file without a header, with unknown or
repeated columns, with two rotations or with an incomplete one is refused with a
message that lists the columns found and the ones accepted.  Headerless layouts
are read only by name: ``format="eth"`` or ``format="tum"``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .. import quaternion as quat
from .._repair import INPUT_TOL
from ..errors import PoseFileError
from ._atomic import atomic_writer
from ._build import at_lines, check_options, finish, poses_from_matrices, poses_from_quaternions, poses_from_rotvecs
from ._text import format_float, parse_float, parse_rows, read_text
from .series import PoseSeries, Unit

__all__ = ["ACCEPTED_COLUMNS", "IMAGE_COLUMNS", "WRITTEN_COLUMNS", "read_csv", "read_image_column", "write_csv"]

PathLike = str | os.PathLike[str]

_AXES = "xyz"
_ALIASES: dict[str, str] = {}
for _name in ("t", "time", "timestamp"):
    _ALIASES[_name] = "t"
for _a in _AXES:
    for _name in (_a, f"t{_a}", f"pos_{_a}", f"position_{_a}"):
        _ALIASES[_name] = _a
    _ALIASES[f"r{_a}"] = _ALIASES[f"rotvec_{_a}"] = f"r{_a}"
for _a in "wxyz":
    for _name in (f"q{_a}", f"q_{_a}", f"quat_{_a}"):
        _ALIASES[_name] = f"q{_a}"
for _i in range(3):
    for _j in range(3):
        _ALIASES[f"r{_i + 1}{_j + 1}"] = f"r{_i + 1}{_j + 1}"
for _i in range(4):
    for _j in range(4):
        _ALIASES[f"m{_i}{_j}"] = _ALIASES[f"t{_i}{_j}"] = f"m{_i}{_j}"

_POSITION = ("x", "y", "z")
_ROTATIONS: dict[str, tuple[str, ...]] = {
    "quaternion (qw, qx, qy, qz)": ("qw", "qx", "qy", "qz"),
    "rotation vector (rx, ry, rz)": ("rx", "ry", "rz"),
    "rotation matrix (r11 .. r33)": tuple(f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)),
    "matrix (m00 .. m23 or m00 .. m33)": tuple(f"m{i}{j}" for i in range(4) for j in range(4)),
}
_BOTTOM = ("m30", "m31", "m32", "m33")

#: One line saying which columns :func:`read_csv` accepts (used in its error messages).
ACCEPTED_COLUMNS = (
    "time t|time|timestamp (optional); position x,y,z (or tx,ty,tz, pos_x.., position_x..) with a quaternion "
    "qw,qx,qy,qz in any order (or q_w.., quat_w..), a rotation vector rx,ry,rz (or rotvec_x..) or a matrix "
    "r11..r33; or a matrix m00..m23 / m00..m33 (or T00..T33) alone; case-insensitive"
)

#: Names of the optional text column with each pose's image file.
IMAGE_COLUMNS = ("image", "image_file", "filename")

#: The header :func:`write_csv` writes (``t`` first when the poses have times).
WRITTEN_COLUMNS = ("x", "y", "z", "qw", "qx", "qy", "qz")


@dataclass(frozen=True)
class _Layout:
    """Which field holds what: index of the time column, and of each canonical name."""

    time: int | None
    index: dict[str, int]
    rotation: str  # a key of _ROTATIONS


def _splitter(header: str) -> Callable[[str], list[str]]:
    for sep in (",", "\t"):
        if sep in header:
            return lambda s, sep=sep: [f.strip() for f in s.split(sep)]  # type: ignore[misc]
    return lambda s: s.split()


def _is_numbers(fields: list[str]) -> bool:
    try:
        for f in fields:
            parse_float(f)
    except ValueError:
        return False
    return True


def _find_header(path: PathLike, text: str) -> tuple[int, str, list[tuple[int, str]]]:
    """``(header line number, header text, data rows)``; PoseFileError for a headerless or empty file."""
    lines = [(n, raw.strip()) for n, raw in enumerate(text.split("\n"), start=1)]
    lines = [(n, s) for n, s in lines if s]
    if not lines:
        raise PoseFileError(path, None, "no poses in the file (it is empty)")
    first = next((k for k, (_, s) in enumerate(lines) if not s.startswith("#")), None)
    if first is None:
        raise PoseFileError(path, None, "no poses in the file (only comment lines)")
    n, s = lines[first]
    if not _is_numbers(_splitter(s)(s)):
        rest = [(m, r) for m, r in lines[first + 1 :] if not r.startswith("#")]
        return n, s, rest
    if first > 0:
        cn, cs = lines[first - 1]
        header = cs.lstrip("#").strip()
        if header and len(_splitter(header)(header)) == len(_splitter(s)(s)):
            rest = [(m, r) for m, r in lines[first:] if not r.startswith("#")]
            return cn, header, rest
    raise PoseFileError(
        path,
        n,
        "no header: the first line holds numbers, and a CSV file must name its columns "
        "(e.g. t,x,y,z,qw,qx,qy,qz); for headerless files pass format='eth' (t, x, y, z, qx, qy, qz, qw "
        "comma-separated) or format='tum' (timestamp tx ty tz qx qy qz qw); command line: --format eth / --format tum",
    )


def _image_index(names: list[str]) -> int | None:
    keys = [n.strip().strip("\"'").strip().lower() for n in names]
    return next((k for k, key in enumerate(keys) if key in IMAGE_COLUMNS), None)


def _without(split: Callable[[str], list[str]], k: int, n: int) -> Callable[[str], list[str]]:
    """`split` with field k dropped (rows of the wrong length are left whole, for the field-count error)."""

    def drop(text: str) -> list[str]:
        fields = split(text)
        return fields[:k] + fields[k + 1 :] if len(fields) == n else fields

    return drop


def read_image_column(path: PathLike) -> list[str] | None:
    """The ``image`` column of a CSV pose file (one file name per pose, in file order), or None if it has none.

    Raises
    ------
    PoseFileError
        As :func:`read_csv` for a file without a header, or a row with the wrong number of fields.
    """
    _, header, rows = _find_header(path, read_text(path))
    split = _splitter(header)
    names = split(header)
    k = _image_index(names)
    if k is None:
        return None
    out = []
    for lineno, text in rows:
        fields = split(text)
        if len(fields) != len(names):
            raise PoseFileError(path, lineno, f"expected {len(names)} fields ({', '.join(names)}), got {len(fields)}")
        out.append(fields[k].strip().strip("\"'"))
    return out


def _layout(path: PathLike, line: int, names: list[str]) -> _Layout:
    found = ", ".join(names)
    keys = [n.strip().strip("\"'").strip().lower() for n in names]
    unknown = [names[k] for k, key in enumerate(keys) if key not in _ALIASES]
    if unknown:
        listed = ", ".join(repr(u) for u in unknown)
        raise PoseFileError(path, line, f"unknown column(s) {listed}; found: {found}; accepted: {ACCEPTED_COLUMNS}")
    index: dict[str, int] = {}
    for k, key in enumerate(keys):
        canon = _ALIASES[key]
        if canon in index:
            raise PoseFileError(path, line, f"columns {names[index[canon]]!r} and {names[k]!r} both give {canon}")
        index[canon] = k
    kinds = [kind for kind, cols in _ROTATIONS.items() if any(c in index for c in cols)]
    if not kinds:
        raise PoseFileError(path, line, f"no rotation columns; found: {found}; accepted: {ACCEPTED_COLUMNS}")
    if len(kinds) > 1:
        raise PoseFileError(path, line, f"more than one rotation: a {kinds[0]} and a {kinds[1]}; keep one")
    kind = kinds[0]
    needed = _ROTATIONS[kind]
    if kind.startswith("matrix"):
        needed = tuple(c for c in needed if c not in _BOTTOM)
        bottom = [c for c in _BOTTOM if c in index]
        if bottom and len(bottom) != 4:
            needed = _ROTATIONS[kind]
        given = [c for c in _POSITION if c in index]
        if given:
            raise PoseFileError(
                path,
                line,
                f"position column(s) {', '.join(given)} given with a full matrix, which holds the "
                "translation in m03, m13, m23; keep one",
            )
    else:
        needed = needed + _POSITION
    missing = [c for c in needed if c not in index]
    if missing:
        raise PoseFileError(path, line, f"incomplete columns: missing {', '.join(missing)}; found: {found}")
    return _Layout(time=index.get("t"), index=index, rotation=kind)


def read_csv(
    path: PathLike,
    *,
    unit: Unit = "m",
    to_unit: Unit | None = None,
    invert: bool = False,
    tol: float = INPUT_TOL,
) -> PoseSeries:
    """Read a CSV file whose header names the columns (see the module docstring for the names).

    Parameters
    ----------
    path : str or path-like
        The file.  Blank lines and ``#`` comment lines after the header are skipped.
    unit : {"m", "mm"}
        The unit the file's positions are in.
    to_unit : {"m", "mm"}, optional
        The unit of the returned series; default `unit` (no conversion).
    invert : bool
        The file stores the inverse transforms: return ``T^-1`` of each pose.
    tol : float
        The largest rotation defect accepted, from 0 to 0.1 (default 1e-3, enough for
        matrices and quaternions printed with 4 or more significant digits): a
        quaternion within ``| |q|^2 - 1 | <= tol`` is normalized, a matrix within
        ``max(max|R^T R - I|, |det R - 1|) <= tol`` is replaced by the nearest
        rotation; both are counted in the series' ``repairs``.  Further off is an error.

    Returns
    -------
    PoseSeries
        ``format="csv"``; ``times`` from the time column (in file order), or None;
        ``repairs``: what was re-orthonormalised or normalised.

    Raises
    ------
    PoseFileError
        Naming file, line and problem: no header, unknown / repeated / missing columns,
        a row with the wrong number of fields, a field that is not a number, NaN or inf,
        a zero or non-unit quaternion, a matrix that is not a rotation, no rows.
    """
    check_options(unit, to_unit, tol)
    header_line, header, rows = _find_header(path, read_text(path))
    split = _splitter(header)
    names = split(header)
    k = _image_index(names)
    if k is not None:
        split = _without(split, k, len(names))
        names = names[:k] + names[k + 1 :]
    layout = _layout(path, header_line, names)
    if not rows:
        raise PoseFileError(path, None, f"no poses after the header on line {header_line}")
    table = parse_rows(path, rows, split, names)
    v = table.values
    locate = at_lines(table.lines)

    def col(*canon: str) -> np.ndarray:
        return v[:, [layout.index[c] for c in canon]]

    if layout.rotation.startswith("quaternion"):
        poses = poses_from_quaternions(path, col(*_POSITION), col("qw", "qx", "qy", "qz"), locate, tol)
    elif layout.rotation.startswith("rotation vector"):
        poses = poses_from_rotvecs(path, col(*_POSITION), col("rx", "ry", "rz"), locate, tol)
    elif layout.rotation.startswith("rotation matrix"):
        m = np.concatenate([col(*_ROTATIONS[layout.rotation]).reshape(-1, 3, 3), col(*_POSITION)[:, :, None]], 2)
        poses = poses_from_matrices(path, m, locate, tol)
    else:
        rows_in = 4 if "m33" in layout.index else 3
        m = col(*(f"m{i}{j}" for i in range(rows_in) for j in range(4))).reshape(-1, rows_in, 4)
        poses = poses_from_matrices(path, m, locate, tol)
    times = None if layout.time is None else v[:, layout.time].copy()
    return finish(path, poses, times, "csv", unit, to_unit, invert, locate)


def write_csv(
    path: PathLike,
    series: PoseSeries,
    *,
    unit: Unit | None = None,
    overwrite: bool = False,
    protect: tuple[PathLike, ...] = (),
) -> None:
    """Write a CSV file with the header ``x,y,z,qw,qx,qy,qz`` (``t,x,y,z,qw,qx,qy,qz`` when there are times).

    Numbers are written with ``repr`` (the shortest text that reads back as the same
    float64); quaternions with ``qw >= 0``.

    Parameters
    ----------
    path : str or path-like
        The output file: written to a temporary file beside it and renamed at the end.
    series : PoseSeries
        The poses.
    unit : {"m", "mm"}, optional
        The unit to write translations in; default the series' unit.
    overwrite : bool
        Replace an existing file (default: refuse).
    protect : tuple of path-like
        Files never to replace, even with ``overwrite=True`` (the inputs of a conversion).

    Raises
    ------
    PoseFileError
        If the file exists (without `overwrite`) or is protected, or cannot be written.
    """
    s = series if unit is None else series.to_unit(unit)
    q = quat.from_matrix(s.rotations)
    header = WRITTEN_COLUMNS if s.times is None else ("t", *WRITTEN_COLUMNS)
    with atomic_writer(path, overwrite=overwrite, protect=protect) as f:
        f.write(",".join(header) + "\n")
        for k in range(len(s)):
            values = [*s.translations[k], *q[k]]
            if s.times is not None:
                values.insert(0, s.times[k])
            f.write(",".join(format_float(x) for x in values) + "\n")
