"""Reading the small YAML / JSON files of the calibration from images (boards, cameras, observations).

One loader, so that every such file fails the same way: one :class:`PoseFileError`
line naming the file (and the line of the offending key where it can be found).
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ...errors import PoseFileError
from ...io._text import read_text
from ._deps import import_yaml

__all__ = ["Fields", "load_mapping"]

PathLike = str | os.PathLike[str]


def load_mapping(path: PathLike) -> tuple[dict[str, Any], str]:
    """The top-level mapping of a YAML or JSON file, and the file's text.

    JSON is read by the standard library (a ``.json`` file, or text starting with
    ``{``); anything else by PyYAML.  An OpenCV FileStorage header (``%YAML:1.0``),
    which PyYAML refuses, is dropped first: such files are plain YAML otherwise.

    Raises
    ------
    PoseFileError
        If the file cannot be read, does not parse, or does not hold a mapping.
    """
    text = read_text(path)
    stripped = text.lstrip()
    if not stripped:
        raise PoseFileError(path, None, "the file is empty")
    if Path(path).suffix.lower() == ".json" or stripped.startswith("{"):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise PoseFileError(path, exc.lineno, f"not valid JSON: {exc.msg} (column {exc.colno})") from None
    else:
        yaml = import_yaml()
        body = re.sub(r"\A\s*%YAML:\d\.\d[^\n]*\n", "\n", text)  # keep the line numbers
        body = body.replace("!!opencv-matrix", "")
        try:
            data = yaml.safe_load(body)
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            line = None if mark is None else int(mark.line) + 1
            problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
            raise PoseFileError(path, line, f"not valid YAML: {problem}") from None
    if not isinstance(data, Mapping):
        raise PoseFileError(path, None, f"expected a mapping of keys to values at the top, got {type(data).__name__}")
    return dict(data), text


class Fields:
    """Typed access to the keys of a file's mapping, with one-line errors that name the file, line and key."""

    def __init__(self, path: PathLike, data: Mapping[str, Any], text: str, what: str) -> None:
        self.path = path
        self.data = data
        self.text = text
        self.what = what

    def line(self, key: str) -> int | None:
        """The first line that starts the key `key` (after indentation), or None."""
        m = re.search(rf"^[ \t-]*[\"']?{re.escape(key)}[\"']?\s*:", self.text, flags=re.MULTILINE)
        return None if m is None else self.text.count("\n", 0, m.start()) + 1

    def error(self, key: str | None, problem: str) -> PoseFileError:
        return PoseFileError(self.path, None if key is None else self.line(key), problem)

    def has(self, key: str) -> bool:
        return key in self.data and self.data[key] is not None

    def require(self, key: str, meaning: str) -> Any:
        if not self.has(key):
            raise PoseFileError(self.path, None, f"{self.what}: missing field `{key}` ({meaning})")
        return self.data[key]

    def integer(self, key: str, meaning: str, minimum: int) -> int:
        value = self.require(key, meaning)
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.error(key, f"`{key}` must be an integer of at least {minimum} ({meaning}), got {value!r}")
        return int(value)

    def positive(self, key: str, meaning: str) -> float:
        value = self.require(key, meaning)
        ok = isinstance(value, int | float) and not isinstance(value, bool) and 0 < float(value) < float("inf")
        if not ok:
            raise self.error(key, f"`{key}` must be a positive number ({meaning}), got {value!r}")
        return float(value)

    def number(self, key: str, meaning: str) -> float:
        value = self.require(key, meaning)
        ok = isinstance(value, int | float) and not isinstance(value, bool) and abs(float(value)) < float("inf")
        if not ok:
            raise self.error(key, f"`{key}` must be a finite number ({meaning}), got {value!r}")
        return float(value)
