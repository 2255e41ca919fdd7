"""OpenCV FileStorage YAML (``%YAML:1.0``): a small reader of our own, and writers.

The reader takes the subset of FileStorage YAML that calibration tools write, and
refuses the rest with a message naming the line:

- the first line ``%YAML:1.0`` (or ``%YAML 1.0``), optional ``---`` lines, ``#`` comments;
- top-level ``key: value`` lines with a number, a string, or a flow list of numbers
  ``[ 1., 2., ... ]`` that may run over several lines;
- ``key: !!opencv-matrix`` followed by the indented ``rows``, ``cols``, ``dt``
  (one channel: ``u c w s i f d``) and ``data: [ ... ]`` (row-major, over any
  number of lines).  OpenCV's ``.nan``, ``.inf`` and ``-.inf`` are read as such.

Pose layouts
------------
- one series (:func:`read_opencv_poses`, :func:`write_opencv_yaml`): ``frameCount: N``
  (optional when reading), ``T_0`` .. ``T_{N-1}`` 4 x 4 (or 3 x 4) matrices, and an
  optional ``times`` N x 1 matrix (seconds);
- camodocal pairs (:func:`read_camodocal_pairs`, :func:`write_camodocal_pairs`):
  ``frameCount: N``, then ``T1_i`` (robot: arm tip pose in the base) and ``T2_i``
  (camera: target pose in the camera) for i = 0 .. N-1, 4 x 4, row-major.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any, TextIO

import numpy as np
from numpy.typing import NDArray

from .._repair import INPUT_TOL
from ..errors import PoseFileError
from ._atomic import atomic_writer
from ._build import Built, Locate, check_options, check_pairs, finish, poses_from_matrices
from ._text import format_float, read_text
from .series import PoseSeries, Unit

__all__ = [
    "read_camodocal_pairs",
    "read_opencv_poses",
    "read_opencv_yaml",
    "write_camodocal_pairs",
    "write_opencv_yaml",
]

PathLike = str | os.PathLike[str]

#: OpenCV's one-letter depth codes.
DTYPES = {"u": np.uint8, "c": np.int8, "w": np.uint16, "s": np.int16, "i": np.int32, "f": np.float32, "d": np.float64}
_KEY = re.compile(r"^([A-Za-z_][\w.\-]*)\s*:(.*)$")
_SPECIAL = {".nan": np.nan, ".inf": np.inf, "+.inf": np.inf, "-.inf": -np.inf}


@dataclass(frozen=True)
class Entry:
    """A top-level value and the line of its key."""

    value: NDArray[Any]
    line: int


def _number(text: str) -> float | int | None:
    """The number `text` spells in OpenCV YAML (an int, a float, ``.nan``, ``.inf``), or None."""
    t = text.strip()
    if t.lower() in _SPECIAL:
        return _SPECIAL[t.lower()]
    if "_" in t:
        return None
    try:
        return int(t)
    except ValueError:
        pass
    try:
        return float(t)
    except ValueError:
        return None


class _Lines:
    """The file's lines with their numbers, and a cursor."""

    def __init__(self, text: str) -> None:
        self.lines = [raw.rstrip() for raw in text.split("\n")]
        self.pos = 0

    def __iter__(self) -> Iterator[tuple[int, str]]:
        while self.pos < len(self.lines):
            k = self.pos
            self.pos += 1
            yield k + 1, self.lines[k]

    def peek_indented(self) -> bool:
        """Whether the next line that is not blank or a comment is indented."""
        for raw in self.lines[self.pos :]:
            if raw.strip() and not raw.strip().startswith("#"):
                return raw[0] in " \t"
        return False


def _flow_list(path: PathLike, lines: _Lines, start: int, first: str) -> tuple[list[tuple[str, int]], int]:
    """Tokens ``(text, line)`` of a ``[ ... ]`` list that starts on line `start` with `first`; and its last line."""
    tokens: list[tuple[str, int]] = []
    part, lineno = first.strip()[1:], start
    while True:
        close = part.find("]")
        body = part if close < 0 else part[:close]
        items = [s.strip() for s in body.split(",")]
        for k, item in enumerate(items):
            if item:
                tokens.append((item, lineno))
            elif not (k == len(items) - 1 or (k == 0 and len(items) == 1)):
                raise PoseFileError(path, lineno, "an empty item in a [ ... ] list")
        if close >= 0:
            rest = part[close + 1 :].strip()
            if rest and not rest.startswith("#"):
                raise PoseFileError(path, lineno, f"unexpected text after ']': {rest!r}")
            return tokens, lineno
        nxt = next(iter(lines), None)
        if nxt is None:
            raise PoseFileError(path, start, "a '[' list that is never closed with ']'")
        lineno, part = nxt


def _numbers(path: PathLike, tokens: list[tuple[str, int]]) -> list[float | int]:
    out = []
    for text, lineno in tokens:
        x = _number(text)
        if x is None:
            raise PoseFileError(path, lineno, f"not a number: {text!r}")
        out.append(x)
    return out


def _matrix(path: PathLike, lines: _Lines, key: str, key_line: int) -> NDArray[Any]:
    fields: dict[str, tuple[str, int]] = {}
    data: list[tuple[str, int]] | None = None
    data_line = key_line
    while lines.peek_indented():
        lineno, raw = next(iter(lines))
        s = raw.strip()
        if not s or s.startswith("#"):
            continue
        m = _KEY.match(s)
        if m is None:
            raise PoseFileError(path, lineno, f"expected 'name: value' in the matrix {key!r}, got {s!r}")
        name, value = m.group(1), m.group(2).strip()
        if name in fields or (name == "data" and data is not None):
            raise PoseFileError(path, lineno, f"{name!r} given twice in the matrix {key!r}")
        if name == "data":
            if not value.startswith("["):
                raise PoseFileError(path, lineno, f"expected 'data: [ ... ]' in the matrix {key!r}")
            data, _ = _flow_list(path, lines, lineno, value)
            data_line = lineno
        elif name in ("rows", "cols", "dt"):
            fields[name] = (value, lineno)
        else:
            raise PoseFileError(
                path, lineno, f"unknown field {name!r} in the matrix {key!r} (expected rows, cols, dt, data)"
            )
    missing = [n for n in ("rows", "cols", "dt") if n not in fields] + (["data"] if data is None else [])
    if missing:
        raise PoseFileError(path, key_line, f"the matrix {key!r} has no {', '.join(missing)}")
    assert data is not None
    dims = []
    for n in ("rows", "cols"):
        text, lineno = fields[n]
        v = _number(text)
        if not isinstance(v, int) or v < 0:
            raise PoseFileError(path, lineno, f"{n} of the matrix {key!r} is not a non-negative integer: {text!r}")
        dims.append(v)
    dt, dt_line = fields["dt"]
    if dt not in DTYPES:
        raise PoseFileError(
            path, dt_line, f"unsupported dt {dt!r} of the matrix {key!r} (one channel of {''.join(DTYPES)})"
        )
    values = _numbers(path, data)
    if len(values) != dims[0] * dims[1]:
        raise PoseFileError(
            path,
            data_line,
            f"the matrix {key!r} has {len(values)} numbers but rows x cols = {dims[0]} x {dims[1]}"
            f" = {dims[0] * dims[1]}",
        )
    return _typed(path, data, values, dt, key).reshape(dims)


def _typed(path: PathLike, tokens: list[tuple[str, int]], values: list[float | int], dt: str, key: str) -> NDArray[Any]:
    """The numbers of a matrix as its `dt` says; PoseFileError naming the line of one it cannot hold.

    Integer depths take integers within their range (``dt: u`` is 0 .. 255: 300 is
    refused, never wrapped to 44); ``f`` takes numbers within float32's range, ``d``
    within float64's (NaN and inf are kept, for the caller to refuse).
    """
    dtype: np.dtype[Any] = np.dtype(DTYPES[dt])
    if dtype.kind in "iu":
        info = np.iinfo(dtype)
        for (text, lineno), v in zip(tokens, values, strict=True):
            if not isinstance(v, int):
                raise PoseFileError(path, lineno, f"not an integer in the {dt!r} matrix {key!r}: {_short(text)}")
            if not info.min <= v <= info.max:
                raise PoseFileError(
                    path,
                    lineno,
                    f"{_short(text)} does not fit dt {dt!r} ({dtype}: {info.min} .. {info.max}) of the matrix {key!r}",
                )
        return np.array(values, dtype=dtype)
    largest = float(np.finfo(dtype).max)
    out = _floats(path, tokens, values, f"the {dt!r} matrix {key!r}")
    with np.errstate(invalid="ignore"):
        beyond = np.isfinite(out) & (np.abs(out) > largest)
    if beyond.any():
        text, lineno = tokens[int(np.flatnonzero(beyond)[0])]
        raise PoseFileError(
            path, lineno, f"{_short(text)} is beyond the range of dt {dt!r} ({dtype}) of the matrix {key!r}"
        )
    return out.astype(dtype)


def _floats(
    path: PathLike, tokens: list[tuple[str, int]], values: list[float | int], where: str
) -> NDArray[np.float64]:
    """`values` as float64; an integer beyond the float64 range is an error naming its line."""
    out = np.empty(len(values))
    for k, ((text, lineno), v) in enumerate(zip(tokens, values, strict=True)):
        try:
            out[k] = v
        except OverflowError:
            raise PoseFileError(path, lineno, f"{_short(text)} in {where} is beyond the float64 range") from None
    return out


def _short(text: str) -> str:
    """A number's text in a message: as it is, or its start and length when it is long."""
    return repr(text) if len(text) <= 30 else f"{text[:20]!r}... ({len(text)} characters)"


def _scalar(path: PathLike, text: str, lineno: int, key: str) -> NDArray[Any]:
    x = _number(text)
    if isinstance(x, int) and not -(2**63) <= x < 2**63:  # beyond int64: a float64, if it holds it
        return _floats(path, [(text, lineno)], [x], f"the value of {key!r}").reshape(())
    if x is not None:
        return np.array(x)
    if len(text) >= 2 and text[0] == text[-1] and text[0] in "\"'":
        text = text[1:-1]
    return np.array(text)


def parse_opencv_yaml(path: PathLike) -> dict[str, Entry]:
    """The top-level entries of an OpenCV FileStorage YAML file, each with the line of its key.

    Raises
    ------
    PoseFileError
        Naming the line: not ``%YAML`` first, a construct outside the subset
        described in the module docstring, a malformed matrix, a key given twice.
    """
    lines = _Lines(read_text(path))
    out: dict[str, Entry] = {}
    seen_directive = False
    for lineno, raw in lines:
        s = raw.strip()
        if not s or s.startswith("#"):
            continue
        if not seen_directive:
            if not re.match(r"^%YAML[: ]\s*1\.\d+$", s):
                raise PoseFileError(
                    path, lineno, f"not an OpenCV FileStorage YAML file: the first line is {s!r}, not '%YAML:1.0'"
                )
            seen_directive = True
            continue
        if s in ("---", "...") or s.startswith("--- "):
            continue
        if raw[0] in " \t":
            raise PoseFileError(path, lineno, f"unexpected indented line: {s!r}")
        m = _KEY.match(s)
        if m is None:
            raise PoseFileError(path, lineno, f"expected 'name: value' at the top level, got {s!r}")
        key, value = m.group(1), m.group(2).strip()
        if key in out:
            raise PoseFileError(path, lineno, f"the key {key!r} is given twice (lines {out[key].line} and {lineno})")
        if value.startswith("!!opencv-matrix"):
            arr = _matrix(path, lines, key, lineno)
        elif value.startswith("!!"):
            raise PoseFileError(
                path, lineno, f"unsupported type {value.split()[0]!r} of {key!r} (only !!opencv-matrix)"
            )
        elif value.startswith("["):
            tokens, _ = _flow_list(path, lines, lineno, value)
            arr = _floats(path, tokens, _numbers(path, tokens), f"the list {key!r}")
        elif not value or (value.startswith(("{", "|", ">", "-")) and _number(value) is None):
            raise PoseFileError(
                path, lineno, f"unsupported value of {key!r}: nested mappings and sequences are not read"
            )
        else:
            arr = _scalar(path, value.split(" #")[0].strip(), lineno, key)
        out[key] = Entry(arr, lineno)
    if not seen_directive:
        raise PoseFileError(path, None, "no poses in the file (it is empty)")
    return out


def read_opencv_yaml(path: PathLike) -> dict[str, NDArray[Any]]:
    """Read the top-level entries of an OpenCV FileStorage YAML file (without OpenCV).

    Returns
    -------
    dict of str to ndarray
        In file order: each ``!!opencv-matrix`` as a ``(rows, cols)`` array of its
        ``dt`` (``d`` float64, ``f`` float32, ``i`` int32, ...); a ``[ ... ]`` list as a
        1-D float64 array; a number as a 0-d int64 or float64 array; a string as a 0-d
        str array.

    Raises
    ------
    PoseFileError
        Naming file, line and problem (see :func:`parse_opencv_yaml`).
    """
    return {k: e.value for k, e in parse_opencv_yaml(path).items()}


def _frame_count(path: PathLike, entries: dict[str, Entry], required: bool) -> int | None:
    e = entries.get("frameCount")
    if e is None:
        if required:
            raise PoseFileError(path, None, "no 'frameCount' entry")
        return None
    if e.value.ndim != 0 or e.value.dtype.kind not in "iu" or int(e.value) < 1:
        raise PoseFileError(path, e.line, f"frameCount is not a positive integer: {_short(str(e.value.item()))}")
    return int(e.value)


def _indexed(path: PathLike, entries: dict[str, Entry], prefix: str) -> list[int]:
    pattern = re.compile(rf"^{re.escape(prefix)}_([0-9]{{1,18}})$")
    return sorted(int(m.group(1)) for k in entries if (m := pattern.match(k)))


def _stack(path: PathLike, entries: dict[str, Entry], prefix: str, n: int, tol: float) -> tuple[Built, Locate]:
    """The poses ``{prefix}_0 .. {prefix}_{n-1}`` (each looked up before anything is allocated), and where each is."""
    mats: list[NDArray[np.float64]] = []
    lines: list[int] = []
    for i in range(n):  # a frameCount far beyond the file ends at its first missing matrix
        key = f"{prefix}_{i}"
        e = entries.get(key)
        if e is None:
            raise PoseFileError(path, None, f"no matrix {key!r} (expected {prefix}_0 .. {prefix}_{n - 1})")
        if e.value.shape not in ((4, 4), (3, 4)) or e.value.dtype.kind not in "iuf":
            raise PoseFileError(path, e.line, f"{key} is not a 4 x 4 matrix: shape {e.value.shape}")
        full = np.eye(4)
        full[: e.value.shape[0]] = e.value
        if not np.isfinite(full).all():
            raise PoseFileError(path, e.line, f"{key} holds NaN or inf")
        mats.append(full)
        lines.append(e.line)
    extra = [i for i in _indexed(path, entries, prefix) if i >= n]
    if extra:
        key = f"{prefix}_{extra[0]}"
        raise PoseFileError(path, entries[key].line, f"{key} is beyond the {n} poses that frameCount announces")
    locate: Locate = lambda i: (lines[i], f"{prefix}_{i}: ")  # noqa: E731
    return poses_from_matrices(path, np.array(mats), locate, tol), locate


def _keys(entries: dict[str, Entry]) -> str:
    names = [k if len(k) <= 40 else k[:40] + "..." for k in list(entries)[:10]]
    return (", ".join(names) or "none") + (", ..." if len(entries) > 10 else "")


def read_opencv_poses(
    path: PathLike,
    *,
    prefix: str = "T",
    unit: Unit = "m",
    to_unit: Unit | None = None,
    invert: bool = False,
    tol: float = INPUT_TOL,
) -> PoseSeries:
    """Read one pose series from OpenCV YAML: matrices ``{prefix}_0 .. {prefix}_{N-1}`` and optional ``times``.

    Parameters
    ----------
    path : str or path-like
        The file.
    prefix : str
        The name of the matrices before ``_i``: ``"T"`` for files of
        :func:`write_opencv_yaml`; ``"T1"`` or ``"T2"`` for one side of a camodocal file.
    unit, to_unit, invert, tol
        As for :func:`dualquat.io.read_csv`.

    Returns
    -------
    PoseSeries
        ``format="opencv-yaml"``.

    Raises
    ------
    PoseFileError
        Naming file, line and problem: no such matrices, a gap in the numbering, a count
        other than ``frameCount``, a matrix that is not rigid, ``times`` of another length.
    """
    check_options(unit, to_unit, tol)
    entries = parse_opencv_yaml(path)
    found = _indexed(path, entries, prefix)
    if not found:
        keys = _keys(entries)
        hint = "; for camodocal pairs use read_camodocal_pairs" if "T1_0" in entries and prefix == "T" else ""
        raise PoseFileError(path, None, f"no matrices {prefix}_0, {prefix}_1, ... (keys: {keys}){hint}")
    count = _frame_count(path, entries, required=False)
    n = count if count is not None else found[-1] + 1
    built, locate = _stack(path, entries, prefix, n, tol)
    times = None
    e = entries.get("times")
    if e is not None:
        if e.value.dtype.kind not in "iuf":
            raise PoseFileError(path, e.line, f"times is not a list or matrix of numbers: {_short(str(e.value))}")
        times = e.value.astype(np.float64).ravel()
        if e.value.ndim == 0 or len(times) != n:
            raise PoseFileError(path, e.line, f"times has {times.size} entries but there are {n} poses")
        if not np.isfinite(times).all():
            raise PoseFileError(path, e.line, "times holds NaN or inf")
    return finish(path, built, times, "opencv-yaml", unit, to_unit, invert, locate)


def read_camodocal_pairs(
    path: PathLike,
    *,
    unit: Unit = "m",
    to_unit: Unit | None = None,
    invert_robot: bool = False,
    invert_camera: bool = False,
    tol: float = INPUT_TOL,
) -> tuple[PoseSeries, PoseSeries]:
    """Read camodocal hand-eye pairs: ``frameCount: N`` and 4 x 4 matrices ``T1_i``, ``T2_i``, i < N.

    Parameters
    ----------
    path : str or path-like
        The file (e.g. camodocal's ``TransformPairsInput.yml``).
    unit, to_unit, tol
        As for :func:`dualquat.io.read_csv`.
    invert_robot, invert_camera : bool
        That side stores the inverse transforms: return ``T^-1`` of its poses.

    Returns
    -------
    robot, camera : PoseSeries
        ``T1_i`` (arm tip in the robot base) and ``T2_i`` (target in the camera),
        ``format="camodocal"``, no times.

    Raises
    ------
    PoseFileError
        Naming file, line and problem: no ``frameCount``, a missing or extra ``T1_i`` /
        ``T2_i``, a matrix that is not 4 x 4 or not rigid, and any parse error.
    """
    check_options(unit, to_unit, tol)
    entries = parse_opencv_yaml(path)
    n = _frame_count(path, entries, required=True)
    assert n is not None
    sides = []
    for prefix, inv in (("T1", invert_robot), ("T2", invert_camera)):
        built, locate = _stack(path, entries, prefix, n, tol)
        sides.append(finish(path, built, None, "camodocal", unit, to_unit, inv, locate))
    return sides[0], sides[1]


def _write_matrix(f: TextIO, key: str, m: NDArray[Any], per_line: int = 4) -> None:
    values = [format_float(x) for x in np.asarray(m, dtype=np.float64).ravel()]
    rows, cols = m.shape
    f.write(f"{key}: !!opencv-matrix\n   rows: {rows}\n   cols: {cols}\n   dt: d\n   data: [ ")
    chunks = [", ".join(values[k : k + per_line]) for k in range(0, len(values), per_line)]
    f.write(",\n       ".join(chunks) + " ]\n")


def write_opencv_yaml(
    path: PathLike,
    series: PoseSeries,
    *,
    unit: Unit | None = None,
    overwrite: bool = False,
    protect: tuple[PathLike, ...] = (),
) -> None:
    """Write one series as OpenCV YAML: ``frameCount``, ``T_0`` .. ``T_{N-1}`` (4 x 4, ``dt: d``), ``times`` if any.

    OpenCV's ``cv2.FileStorage`` reads the result; numbers are written with ``repr``
    (the shortest text that reads back as the same float64).

    Parameters
    ----------
    path, unit, overwrite, protect
        As for :func:`dualquat.io.write_csv`.
    series : PoseSeries
        The poses.
    """
    s = series if unit is None else series.to_unit(unit)
    with atomic_writer(path, overwrite=overwrite, protect=protect) as f:
        f.write(f"%YAML:1.0\n---\nframeCount: {len(s)}\n")
        for i, m in enumerate(s.poses):
            _write_matrix(f, f"T_{i}", m)
        if s.times is not None:
            _write_matrix(f, "times", s.times[:, None])


def write_camodocal_pairs(
    path: PathLike,
    robot: PoseSeries,
    camera: PoseSeries,
    *,
    unit: Unit | None = None,
    overwrite: bool = False,
    protect: tuple[PathLike, ...] = (),
) -> None:
    """Write pose pairs in camodocal's layout: ``frameCount: N``, then ``T1_i`` and ``T2_i`` for each i.

    Parameters
    ----------
    path, unit, overwrite, protect
        As for :func:`dualquat.io.write_csv` (`unit` applies to both sides).
    robot, camera : PoseSeries
        The two sides, the same number of poses (times are not written).

    Raises
    ------
    PoseFileError
        If the two sides hold different numbers of poses, or as for writing any file.
    """
    r = robot if unit is None else robot.to_unit(unit)
    c = camera if unit is None else camera.to_unit(unit)
    check_pairs(path, r, c)
    with atomic_writer(path, overwrite=overwrite, protect=protect) as f:
        f.write(f"%YAML:1.0\n---\nframeCount: {len(r)}\n")
        for i, (a, b) in enumerate(zip(r.poses, c.poses, strict=True)):
            _write_matrix(f, f"T1_{i}", a)
            _write_matrix(f, f"T2_{i}", b)
