"""The report's file handling: the list of input files, refusing to overwrite one, the atomic write."""

from __future__ import annotations

import os
import secrets
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TypeAlias

from ..errors import DualQuatError

__all__ = ["Inputs", "check_not_an_input", "input_list", "write_text_atomic"]

PathLike: TypeAlias = "str | os.PathLike[str]"
#: Input files: a mapping ``{"robot poses": path, ...}``, a sequence of paths, or one path.
Inputs: TypeAlias = "Mapping[str, PathLike] | Sequence[PathLike] | PathLike"


def input_list(inputs: Inputs | None) -> list[tuple[str, str]]:
    """``[(label, path), ...]`` of the report's input files (label empty when not given)."""
    if inputs is None:
        return []
    if isinstance(inputs, str | os.PathLike):
        return [("", os.fspath(inputs))]
    if isinstance(inputs, Mapping):
        return [(str(label), os.fspath(p)) for label, p in inputs.items()]
    return [("", os.fspath(p)) for p in inputs]


def check_not_an_input(path: Path, inputs: list[tuple[str, str]]) -> None:
    """Raise :class:`DualQuatError` if `path` is one of the input files (the report never overwrites one)."""
    if not path.exists():
        return
    for _, p in inputs:
        try:
            same = os.path.samefile(path, p)
        except OSError:
            continue
        if same:
            raise DualQuatError(f"Refusing to write the report to {os.fspath(path)!r}: it is an input file.")


def write_text_atomic(path: Path, text: str) -> None:
    """Write `text` (UTF-8) to `path` so that readers see the old file or the whole new one, never a part.

    The text goes to a new file in the same directory (created with the usual
    permissions, i.e. the umask applies), is flushed to disk, and then replaces
    `path` with :func:`os.replace`; on any error the temporary file is removed.
    """
    data = text.encode("utf-8")
    directory = path.parent
    while True:
        tmp = directory / f".{path.name}.{secrets.token_hex(6)}.tmp"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:  # pragma: no cover - 48 random bits
            continue
        break
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
