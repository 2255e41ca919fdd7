"""Timestamped trajectories whose format fixes the columns: TUM and the ETH ASL CSV layout.

Both hold one pose per line, ``t x y z qx qy qz qw`` (time in seconds, position,
then a Hamilton quaternion with the scalar LAST, as these formats define it):

=======  ==============================================  ==========================
format   line                                            file
=======  ==============================================  ==========================
``tum``  ``timestamp tx ty tz qx qy qz qw``              whitespace separated;
                                                         ``#`` starts a comment line
``eth``  ``t, x, y, z, qx, qy, qz, qw``                  comma separated, no header,
                                                         no comments
=======  ==============================================  ==========================

The rows are kept in file order; :func:`dualquat.io.sort_and_deduplicate` sorts
them and removes repeated timestamps, and says what it did.
"""

from __future__ import annotations

import os
from typing import TextIO

from .. import quaternion as quat
from .._repair import INPUT_TOL
from ..errors import PoseFileError
from ._atomic import atomic_writer
from ._build import at_lines, check_options, finish, poses_from_quaternions
from ._text import data_lines, format_float, parse_rows, read_text
from .series import PoseSeries, Unit

__all__ = ["ETH_COLUMNS", "TUM_COLUMNS", "read_eth", "read_tum", "write_tum"]

PathLike = str | os.PathLike[str]

#: The columns of a TUM line, as the format names them.
TUM_COLUMNS = ("timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw")
#: The columns of an ETH ASL line (README of the data: ``t[s], x[m], y[m], z[m], qx, qy, qz, qw``).
ETH_COLUMNS = ("t", "x", "y", "z", "qx", "qy", "qz", "qw")


def _read(
    path: PathLike,
    fmt: str,
    names: tuple[str, ...],
    comment: str | None,
    sep: str | None,
    unit: Unit,
    to_unit: Unit | None,
    invert: bool,
    tol: float,
) -> PoseSeries:
    check_options(unit, to_unit, tol)
    rows = data_lines(read_text(path), comment)
    if not rows:
        raise PoseFileError(path, None, "no poses in the file (it is empty)")
    table = parse_rows(path, rows, lambda s: [f.strip() for f in s.split(sep)], names)
    v = table.values
    locate = at_lines(table.lines)
    poses = poses_from_quaternions(path, v[:, 1:4], v[:, [7, 4, 5, 6]], locate, tol)
    return finish(path, poses, v[:, 0].copy(), fmt, unit, to_unit, invert, locate)


def read_tum(
    path: PathLike, *, unit: Unit = "m", to_unit: Unit | None = None, invert: bool = False, tol: float = INPUT_TOL
) -> PoseSeries:
    """Read a TUM trajectory: ``timestamp tx ty tz qx qy qz qw`` per line, whitespace separated.

    Parameters
    ----------
    path : str or path-like
        The file.  Lines whose first non-blank character is ``#`` are comments.
    unit : {"m", "mm"}
        The unit the file's positions are in (TUM files are in metres).
    to_unit : {"m", "mm"}, optional
        The unit of the returned series; default `unit` (no conversion).
    invert : bool
        The file stores the inverse transforms: return ``T^-1`` of each pose.
    tol : float
        A quaternion within ``| |q|^2 - 1 | <= tol`` is normalized (and counted in the
        series' ``repairs`` when beyond rounding); further off is an error.  From 0 to
        0.1, default 1e-3 (quaternions printed with 4 or more significant digits).

    Returns
    -------
    PoseSeries
        ``format="tum"``, with times, in file order.

    Raises
    ------
    PoseFileError
        Naming file, line and problem: a row without 8 fields, a field that is not a
        number, NaN or inf, a zero or non-unit quaternion, an empty file.
    """
    return _read(path, "tum", TUM_COLUMNS, "#", None, unit, to_unit, invert, tol)


def read_eth(
    path: PathLike, *, unit: Unit = "m", to_unit: Unit | None = None, invert: bool = False, tol: float = INPUT_TOL
) -> PoseSeries:
    """Read the ETH ASL hand-eye CSV layout: ``t, x, y, z, qx, qy, qz, qw`` per line, no header.

    Parameters and errors as :func:`read_tum`; fields are separated by commas (blanks
    around them are ignored) and there are no comment lines.  A headerless CSV says
    nothing about its columns, so this layout is only ever read when asked for by
    name (``format="eth"``), never guessed.

    Returns
    -------
    PoseSeries
        ``format="eth"``, with times, in file order.
    """
    return _read(path, "eth", ETH_COLUMNS, None, ",", unit, to_unit, invert, tol)


def _tum_lines(f: TextIO, series: PoseSeries, unit: Unit | None) -> None:
    s = series if unit is None else series.to_unit(unit)
    assert s.times is not None
    q = quat.from_matrix(s.rotations)
    f.write("# " + " ".join(TUM_COLUMNS) + "\n")
    for t, p, (w, x, y, z) in zip(s.times, s.translations, q, strict=True):
        f.write(" ".join(format_float(v) for v in (t, *p, x, y, z, w)) + "\n")


def write_tum(
    path: PathLike,
    series: PoseSeries,
    *,
    unit: Unit | None = None,
    overwrite: bool = False,
    protect: tuple[PathLike, ...] = (),
) -> None:
    """Write a TUM trajectory: a comment line ``# timestamp tx ty tz qx qy qz qw``, then one pose per line.

    Numbers are written with ``repr`` (the shortest text that reads back as the same
    float64); quaternions with ``qw >= 0``.  The comment names the columns, so
    ``read_poses(path)`` reads the file back without being told its format.

    Parameters
    ----------
    path : str or path-like
        The output file: written to a temporary file beside it and renamed at the end.
    series : PoseSeries
        Poses with times (TUM has no line without a timestamp).
    unit : {"m", "mm"}, optional
        The unit to write translations in; default the series' unit.
    overwrite : bool
        Replace an existing file (default: refuse).
    protect : tuple of path-like
        Files never to replace, even with ``overwrite=True`` (the inputs of a conversion).

    Raises
    ------
    PoseFileError
        If the series has no times, the file exists (without `overwrite`), or is protected.
    """
    if series.times is None:
        raise PoseFileError(path, None, "a TUM file needs a timestamp on every line, and the poses have no times")
    with atomic_writer(path, overwrite=overwrite, protect=protect) as f:
        _tum_lines(f, series, unit)
