"""The installed version of dualquat (``dualquat.__version__``), for every layer that prints it."""

from importlib.metadata import PackageNotFoundError, version

__all__ = ["__version__"]

try:
    __version__ = version("dualquat")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"
