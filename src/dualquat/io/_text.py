"""Reading a pose file's text, and turning its rows of numbers into arrays, with one-line errors.

Every problem becomes a :class:`~dualquat.errors.PoseFileError` that names the
file, the 1-based line and the problem (field numbers are 1-based too).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Sequence

import numpy as np
from numpy.typing import NDArray

from ..errors import PoseFileError

__all__ = ["Rows", "data_lines", "format_float", "parse_float", "parse_rows", "read_text"]

PathLike = str | os.PathLike[str]


def read_text(path: PathLike) -> str:
    """The text of `path` (UTF-8, a leading byte-order mark dropped); OS and decoding errors as PoseFileError."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as exc:
        raise PoseFileError(path, None, f"cannot read the file: {exc.strerror or exc}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise PoseFileError(path, line, f"not UTF-8 text (byte 0x{data[exc.start]:02x})") from None
    return text


def format_float(x: float) -> str:
    """The shortest text that reads back as the same float64 (``repr``), e.g. ``0.1``, ``1e-05``."""
    return repr(float(x))


def parse_float(text: str) -> float:
    """``float(text)`` for a decimal number, NaN or inf; ValueError for anything else (``1_0`` included)."""
    if "_" in text:
        raise ValueError(text)
    return float(text)


class Rows:
    """Rows of numbers parsed from a text table, with the line each came from.

    Attributes
    ----------
    values : ndarray, shape (N, F)
        The numbers, float64, all finite.
    lines : ndarray, shape (N,)
        The 1-based line number of each row.
    """

    __slots__ = ("lines", "values")

    def __init__(self, values: NDArray[np.float64], lines: NDArray[np.int64]) -> None:
        self.values = values
        self.lines = lines

    def __len__(self) -> int:
        return len(self.lines)


def parse_rows(
    path: PathLike,
    rows: Iterable[tuple[int, str]],
    split: Callable[[str], list[str]],
    names: Sequence[str],
) -> Rows:
    """Parse numbered text rows into a :class:`Rows` table of finite floats.

    Parameters
    ----------
    path : str or path-like
        The file, for error messages.
    rows : iterable of (int, str)
        ``(line number, text)`` of each data row (comments and blank lines already dropped).
    split : callable
        Splits one row into its fields (e.g. on commas, or on whitespace).
    names : sequence of str
        The column names, for error messages; their number is the number of fields a row must have.

    Raises
    ------
    PoseFileError
        ``"{path}:{line}: expected 8 fields (t, x, ...), got 7"``,
        ``"{path}:{line}: field 3 (y) is not a number: 'abc'"``,
        ``"{path}:{line}: field 3 (y) is NaN or inf: 'nan'"``.
    """
    n = len(names)
    values: list[list[float]] = []
    lines: list[int] = []
    for lineno, text in rows:
        fields = split(text)
        if len(fields) != n:
            raise PoseFileError(path, lineno, f"expected {n} fields ({', '.join(names)}), got {len(fields)}")
        try:
            row = [parse_float(f) for f in fields]
        except ValueError:
            for k, f in enumerate(fields):
                try:
                    parse_float(f)
                except ValueError:
                    raise PoseFileError(path, lineno, f"field {k + 1} ({names[k]}) is not a number: {f!r}") from None
            raise  # pragma: no cover - some field failed above
        if not all(map(math.isfinite, row)):
            k = next(k for k, v in enumerate(row) if not math.isfinite(v))
            raise PoseFileError(path, lineno, f"field {k + 1} ({names[k]}) is NaN or inf: {fields[k]!r}")
        values.append(row)
        lines.append(lineno)
    arr = np.array(values, dtype=np.float64).reshape(len(values), n)
    return Rows(arr, np.array(lines, dtype=np.int64))


def data_lines(text: str, comment: str | None = "#") -> list[tuple[int, str]]:
    """``(line number, stripped text)`` of the non-blank, non-comment lines of `text`.

    Lines are counted at ``\n`` as editors count them (a ``\r`` before it is stripped).
    """
    out = []
    for lineno, raw in enumerate(text.split("\n"), start=1):
        line = raw.strip()
        if not line or (comment is not None and line.startswith(comment)):
            continue
        out.append((lineno, line))
    return out
