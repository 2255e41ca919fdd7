"""How the report prints numbers, poses and frame names (plain text, no HTML).

One rule per kind of number, so that the page, its tests and a reader comparing it
with a result file agree on every digit:

- lengths (translations): 6 significant digits (``format(v, ".6g")``);
- unit-free rotation numbers (quaternion components, rotation-matrix entries):
  6 decimals (``format(v, ".6f")``);
- small quantities (residuals, uncertainties, noise levels): 3 significant digits.

A value that prints as zero never carries a minus sign.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .. import quaternion as quat

__all__ = [
    "QUATERNION_ORDER",
    "describe_frame",
    "format_direction",
    "format_length",
    "format_small",
    "format_unitless",
    "frame_mapping",
    "frame_parts",
    "index_list",
    "translation_quaternion",
]

Array = NDArray[np.float64]

#: The component order of every quaternion the report prints (scalar first).
QUATERNION_ORDER = ("qw", "qx", "qy", "qz")


def _no_negative_zero(text: str) -> str:
    if text.startswith("-") and float(text) == 0.0:
        return text[1:]
    return text


def format_length(value: float) -> str:
    """A length (a translation component), 6 significant digits."""
    return _no_negative_zero(format(float(value), ".6g"))


def format_unitless(value: float) -> str:
    """A quaternion component or rotation-matrix entry, 6 decimals."""
    return _no_negative_zero(format(float(value), ".6f"))


def format_small(value: float) -> str:
    """A residual, uncertainty or noise level, 3 significant digits (``"n/a"`` for NaN)."""
    if not np.isfinite(value):
        return "n/a"
    return _no_negative_zero(format(float(value), ".3g"))


def format_direction(vector: Array) -> str:
    """A unit direction as ``"(0.961, 0.025, 0.275)"``, 3 decimals."""
    return "(" + ", ".join(_no_negative_zero(format(float(v), ".3f")) for v in vector) + ")"


def translation_quaternion(T: Array) -> tuple[Array, Array]:
    """The translation ``(3,)`` and unit quaternion ``(4,)`` ``(qw, qx, qy, qz)`` of a 4 x 4 rigid transform.

    Of the two quaternions of the rotation the one with ``qw >= 0`` is returned
    (for a half-turn, ``qw = 0``, the one whose first non-zero component is positive).
    """
    q = quat.canonical(quat.from_matrix(T[:3, :3]))
    return np.array(T[:3, 3], dtype=np.float64), np.asarray(q, dtype=np.float64)


def frame_parts(name: str) -> tuple[str, str] | None:
    """``("gripper", "camera")`` for ``"T_gripper_camera"``; None for a name not of the form ``T_a_b``."""
    parts = name.split("_")
    if len(parts) == 3 and parts[0] == "T" and parts[1] and parts[2]:
        return parts[1], parts[2]
    return None


def describe_frame(name: str) -> str:
    """Plain words for a frame name: ``"the pose of the camera in the gripper frame"``."""
    parts = frame_parts(name)
    if parts is None:
        return name
    parent, child = parts
    return f"the pose of the {child} in the {parent} frame"


def frame_mapping(name: str) -> str:
    """What the transform does: ``"maps camera coordinates to gripper coordinates"`` (empty if unnamed)."""
    parts = frame_parts(name)
    if parts is None:
        return ""
    parent, child = parts
    return f"maps {child} coordinates to {parent} coordinates"


def index_list(indices: NDArray[np.intp]) -> str:
    """``"3, 7, 15"`` (``"none"`` when empty)."""
    return ", ".join(str(int(i)) for i in indices) if len(indices) else "none"
