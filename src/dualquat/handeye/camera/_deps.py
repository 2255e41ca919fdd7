"""OpenCV, imported only by the functions that use it (``pip install "dualquat[images]"``)."""

from __future__ import annotations

from types import ModuleType

from ...errors import DualQuatError

__all__ = ["INSTALL_HINT", "import_opencv"]

#: How to get OpenCV and PyYAML; every "missing" error of the camera and the images says it.
INSTALL_HINT = 'pip install "dualquat[images]"'


def import_opencv(purpose: str) -> ModuleType:
    """Import and return ``cv2``, or raise one DualQuatError saying that `purpose` needs it and how to install it."""
    try:
        import cv2
    except ImportError as exc:
        raise DualQuatError(
            f"{purpose} needs OpenCV (opencv-python-headless >= 4.8), which is not installed: {INSTALL_HINT}"
        ) from exc
    return cv2
