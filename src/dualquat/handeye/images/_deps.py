"""The optional dependencies of the calibration from images, imported only when they are used.

OpenCV (``opencv-python-headless``) detects the targets and gives the first PnP and
intrinsic estimates; PyYAML reads board, camera and observation files.  Both come with
``pip install "dualquat[images]"``; ``import dualquat`` never imports either.
"""

from __future__ import annotations

from types import ModuleType

from ...errors import DualQuatError
from ..camera._deps import INSTALL_HINT

__all__ = ["INSTALL_HINT", "import_cv2", "import_yaml"]


def import_cv2() -> ModuleType:
    """Import and return OpenCV's ``cv2`` (with its ``aruco`` module), or raise one clear DualQuatError."""
    try:
        import cv2

        cv2.aruco  # noqa: B018 - present in every opencv-python(-headless) >= 4.7
    except (ImportError, AttributeError) as exc:
        raise DualQuatError(
            f"Target detection needs OpenCV (opencv-python-headless >= 4.8), which is not installed: {INSTALL_HINT}"
        ) from exc
    return cv2


def import_yaml() -> ModuleType:
    """Import and return PyYAML's ``yaml``, or raise one clear DualQuatError."""
    try:
        import yaml
    except ImportError as exc:
        raise DualQuatError(f"Reading YAML board and camera files needs PyYAML: {INSTALL_HINT}") from exc
    return yaml
