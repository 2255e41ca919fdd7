"""Writing a file so that it is either complete or not there: a temporary file, then a rename.

The policy for existing files, the same for every writer:

- an existing file is never replaced unless ``overwrite=True``;
- a file named in ``protect`` (the inputs of a conversion) is never replaced, even
  with ``overwrite=True`` (compared as the same file on disk where it exists, as the
  same absolute path otherwise).

The text goes to a temporary file in the target's directory (so the final rename
stays on one file system and is atomic), is flushed to disk, and only then takes
the target's name: with ``os.replace`` when replacing is allowed, or with a hard
link, which fails if the name has meanwhile been taken, when it is not.  On any
error the temporary file is removed and the target is left as it was.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import TextIO

from ..errors import PoseFileError

__all__ = ["atomic_writer", "check_writable"]

PathLike = str | os.PathLike[str]


_EXISTS = "the file exists; replace it with overwrite=True (command line: --overwrite)"


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return a.resolve() == b.resolve()


def check_writable(path: PathLike, *, overwrite: bool = False, protect: tuple[PathLike, ...] = ()) -> None:
    """Raise PoseFileError if writing `path` would replace a protected file (or any file, without `overwrite`)."""
    target = Path(path)
    for p in protect:
        if _same_file(target, Path(p)):
            raise PoseFileError(path, None, "refusing to overwrite an input file")
    if target.is_dir():
        raise PoseFileError(path, None, "is a directory")
    if not overwrite and os.path.lexists(target):
        raise PoseFileError(path, None, _EXISTS)


def _default_mode(target: Path) -> int:
    try:
        return os.stat(target).st_mode & 0o7777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


@contextlib.contextmanager
def atomic_writer(path: PathLike, *, overwrite: bool = False, protect: tuple[PathLike, ...] = ()) -> Iterator[TextIO]:
    """A text file (UTF-8, ``\\n`` line ends) whose content becomes `path` only if the block ends without error.

    Parameters
    ----------
    path : str or path-like
        The file to write.
    overwrite : bool
        Replace an existing file (default: refuse, with a PoseFileError).
    protect : tuple of path-like
        Files never to replace, whatever `overwrite` says.

    Raises
    ------
    PoseFileError
        If the target is protected, exists without `overwrite`, or cannot be written
        (the OS error's text in the message).  Errors raised inside the block pass
        through unchanged; in every case no temporary file is left behind.
    """
    check_writable(path, overwrite=overwrite, protect=protect)
    target = Path(path)
    directory = target.parent
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    except OSError as exc:
        raise PoseFileError(path, None, f"cannot write in {str(directory)!r}: {exc.strerror or exc}") from None
    tmp = Path(tmp_name)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, _default_mode(target))
        _commit(tmp, target, path, overwrite)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if isinstance(exc, OSError):
            raise PoseFileError(path, None, f"cannot write the file: {exc.strerror or exc}") from exc
        raise


def _commit(tmp: Path, target: Path, path: PathLike, overwrite: bool) -> None:
    if overwrite:
        os.replace(tmp, target)
        return
    try:
        os.link(tmp, target)  # fails if the name was taken since the check
    except FileExistsError:
        raise PoseFileError(path, None, _EXISTS) from None
    except OSError:
        # No hard links on this file system: check once more, then rename.
        if os.path.lexists(target):
            raise PoseFileError(path, None, _EXISTS) from None
        os.replace(tmp, target)
        return
    tmp.unlink()
