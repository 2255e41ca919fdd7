"""What the motions can and cannot tell: degeneracy checks and plain-words diagnostics.

AX = XB determines X only if at least two motions rotate about non-parallel axes:
with all axes parallel to l, a rotation of X about l and a translation of X along l
leave every equation unchanged; with no rotation at all, X's rotation (and so its
translation) is free.  :func:`check_motions` raises :class:`DegenerateMotionError`
for these, naming the lost degree of freedom and the motion to add;
:func:`diagnose_motions` measures how far from them the data are.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import DegenerateMotionError

__all__ = ["MotionDiagnostics", "check_motions", "diagnose_motions", "rotation_angles_axes"]

Array = NDArray[np.float64]

#: A motion rotating by less than this (radians) counts as a pure translation.
MIN_ROTATION = 1e-9
#: Rotation axes whose scatter has σ2/σ1 below this are parallel (a degenerate set).
PARALLEL_RTOL = 1e-7
#: Below these the diagnostics warn (near-degenerate data, results unreliable).
WARN_MAX_ROTATION_DEG = 5.0
WARN_AXIS_SPREAD = 0.1
WARN_NULL_SEPARATION = 0.3

_AXIS_NAMES = ("x", "y", "z")


@dataclass(frozen=True)
class MotionDiagnostics:
    """How well the motions determine X.

    Attributes
    ----------
    n_motions : int
        Number of relative motions used.
    min_rotation_deg, median_rotation_deg, max_rotation_deg : float
        Rotation angles of the motions, degrees.
    axis_spread : float
        σ2 / σ1 of the rotation axes' scatter (axes weighted by sin(θ/2)): 0 when all
        axes are parallel (X is not determined), 1 when they spread evenly over
        two or more directions.
    axis_spread_3d : float
        σ3 / σ1 of the same scatter: how much the axes also span the third direction.
    dominant_axis : ndarray, shape (3,)
        Unit direction of the most common rotation axis, in `axis_frame`.
    axis_frame : str
        Frame of the axes (the frame of A: the gripper for eye-in-hand, the base for
        eye-to-hand).
    null_separation : float
        σ7 / σ6 of the Daniilidis system (NaN if not computed): near 0 for consistent
        data; large values mean noisy or inconsistent data.
    warnings : tuple of str
        Plain-words warnings, empty when the motions are good.
    """

    n_motions: int
    min_rotation_deg: float
    median_rotation_deg: float
    max_rotation_deg: float
    axis_spread: float
    axis_spread_3d: float
    dominant_axis: Array
    axis_frame: str
    null_separation: float
    warnings: tuple[str, ...]

    def __post_init__(self) -> None:
        self.dominant_axis.flags.writeable = False


def rotation_angles_axes(dq: Array) -> tuple[Array, Array]:
    """Rotation angles in [0, π] ``(M,)`` and unit axes ``(M, 3)`` (zero for no rotation) of ``(M, 8)`` motions."""
    q = np.where(dq[:, :1] < 0, -dq[:, :4], dq[:, :4])
    n = np.linalg.norm(q[:, 1:], axis=1)
    angles = 2 * np.arctan2(n, q[:, 0])
    axes = q[:, 1:] / np.where(n > 0, n, 1.0)[:, None]
    return angles, axes


def _axis_scatter(angles: Array, axes: Array) -> tuple[Array, Array]:
    """Singular values (descending) and right singular vectors of the weighted axes."""
    weights = np.sin(np.minimum(angles, np.pi) / 2)
    _, s, vt = np.linalg.svd(axes * weights[:, None], full_matrices=False)
    s = np.concatenate([s, np.zeros(3 - len(s))])
    return s, vt


def _clean(axis: Array) -> Array:
    """The axis with rounding-level components set to zero and its largest component positive."""
    axis = axis * np.sign(axis[np.argmax(np.abs(axis))])
    return np.where(np.abs(axis) < 1e-9, 0.0, axis)


def _most_perpendicular(axis: Array) -> str:
    return _AXIS_NAMES[int(np.argmin(np.abs(axis)))]


def check_motions(A: Array, axis_frame: str = "A") -> None:
    """Raise :class:`DegenerateMotionError` if the motions ``(M, 8)`` cannot determine X."""
    angles, axes = rotation_angles_axes(A)
    rotating = angles > MIN_ROTATION
    if not rotating.any():
        raise DegenerateMotionError(
            f"None of the {len(A)} motions rotates (largest rotation {np.degrees(angles.max()):.3g} degrees): "
            "the rotation of X is undetermined, and with it its translation. "
            "Add motions that rotate about two different axes, by 30 degrees or more."
        )
    s, vt = _axis_scatter(angles[rotating], axes[rotating])
    if s[1] <= PARALLEL_RTOL * s[0]:
        axis = _clean(vt[0])
        raise DegenerateMotionError(
            f"All {int(rotating.sum())} rotating motions turn about one axis, "
            f"{np.array2string(axis, precision=3)} in the {axis_frame} frame: the rotation of X about that axis "
            "and the translation of X along it are undetermined. "
            f"Add a motion that rotates about a perpendicular axis, e.g. about {_most_perpendicular(axis)}."
        )


def diagnose_motions(A: Array, axis_frame: str = "A", singular_values: Array | None = None) -> MotionDiagnostics:
    """Measure the motions ``(M, 8)`` and say in words what is weak about them."""
    angles, axes = rotation_angles_axes(A)
    deg = np.degrees(angles)
    s, vt = _axis_scatter(angles, axes)
    spread = float(s[1] / s[0]) if s[0] > 0 else 0.0
    spread3 = float(s[2] / s[0]) if s[0] > 0 else 0.0
    dominant = _clean(vt[0])
    sep = float("nan")
    if singular_values is not None and singular_values[5] > 0:
        sep = float(singular_values[6] / singular_values[5])
    warnings: list[str] = []
    if deg.max() < WARN_MAX_ROTATION_DEG:
        warnings.append(
            f"The largest rotation between stations is only {deg.max():.2g} degrees: pose noise is strongly "
            "amplified. Use stations whose orientations differ by 30 degrees or more."
        )
    if spread < WARN_AXIS_SPREAD:
        warnings.append(
            f"Rotations are nearly all about one axis ({np.array2string(dominant, precision=2)} in the "
            f"{axis_frame} frame): X's rotation about it and translation along it are poorly determined. "
            f"Add rotations about {_most_perpendicular(dominant)}."
        )
    if sep > WARN_NULL_SEPARATION:
        warnings.append(
            f"The two smallest singular values are not well separated from the others (σ7/σ6 = {sep:.2g}): "
            "the data are very noisy or inconsistent. Check the setup (eye-in-hand or eye-to-hand), that the "
            "poses are paired in order, and whether a file stores inverse transforms."
        )
    return MotionDiagnostics(
        n_motions=len(A),
        min_rotation_deg=float(deg.min()),
        median_rotation_deg=float(np.median(deg)),
        max_rotation_deg=float(deg.max()),
        axis_spread=spread,
        axis_spread_3d=spread3,
        dominant_axis=dominant,
        axis_frame=axis_frame,
        null_separation=sep,
        warnings=tuple(warnings),
    )
