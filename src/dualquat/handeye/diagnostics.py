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

from .. import _core
from ..errors import DegenerateMotionError, DualQuatError
from .closed_form._steps import align_signs

__all__ = [
    "PLANAR_NOISE_RATIO",
    "MotionDiagnostics",
    "check_motions",
    "check_scale_motions",
    "diagnose_motions",
    "planar_ratio",
    "rotation_angles_axes",
]

Array = NDArray[np.float64]

#: A motion rotating by less than this (radians) counts as a pure translation.
MIN_ROTATION = 1e-9
#: Rotation axes whose scatter has σ2/σ1 below this are parallel (a degenerate set).
PARALLEL_RTOL = 1e-7
#: Camera motions whose system ``[I - R_B | t_B]`` has σ4/σ1 below this all rotate about
#: one common point: they fix no camera scale (exact data give ratios near 1e-16).
SCALE_RTOL = 1e-9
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


#: The motions turn about one axis within their noise when the scatter of their axes is
#: below this many times what the noise of the rotation angles predicts (see :func:`planar_ratio`).
PLANAR_NOISE_RATIO = 2.0


def planar_ratio(A: Array, B: Array) -> float:
    """How far the motions' axes scatter beyond what their noise explains: about 1 or less for motions about one axis.

    For sign-aligned motions ``A_k X = X B_k`` (``(M, 8)``), the quaternion vector parts
    ``v = sin(θ/2) l`` of A (and of B) lie on one line when every rotation is about one
    axis; noise moves them off it by about as much as it moves the rotation angles of A
    and B apart (the angle is a screw invariant: ``θ_A = θ_B`` without noise).  The ratio
    is ``median(|v_A⊥|² + |v_B⊥|²) / median((θ_A - θ_B)²)``: measured 0.15 to 1.3 for a
    simulated SCARA arm at every noise level, 2.5 and more for axes within a cone of
    0.5 degrees, tens of thousands for well-spread motions; inf for noise-free data.
    """
    A, B = align_signs(A, B)
    ratio_parts = []
    for D in (A, B):
        v = D[:, 1:4]
        _, _, vt = np.linalg.svd(v, full_matrices=False)
        ratio_parts.append(np.sum((v - np.outer(v @ vt[0], vt[0])) ** 2, axis=1))
    theta = [2 * np.arctan2(np.linalg.norm(D[:, 1:4], axis=1), D[:, 0]) for D in (A, B)]
    spread = float(np.median(ratio_parts[0] + ratio_parts[1]))
    noise = float(np.median((theta[0] - theta[1]) ** 2))
    return spread / noise if noise > 0 else np.inf


def check_motions(
    A: Array, axis_frame: str = "A", B: Array | None = None, planar: bool = False, suggest_planar: bool = True
) -> None:
    """Raise :class:`DegenerateMotionError` if the motions ``(M, 8)`` cannot determine X.

    With `B` (the camera's motions), motions whose axes are parallel within their noise
    (:func:`planar_ratio` below :data:`PLANAR_NOISE_RATIO`) count as turning about one
    axis.  Such motions leave X's translation along the axis undetermined: they raise
    unless `planar` is set (the calibration then solves the rest, see
    :func:`dualquat.handeye.calibrate`); `planar` set for motions about several axes is a
    :class:`DualQuatError`.
    """
    angles, axes = rotation_angles_axes(A)
    rotating = angles > MIN_ROTATION
    if not rotating.any():
        raise DegenerateMotionError(
            f"None of the {len(A)} motions rotates (largest rotation {np.degrees(angles.max()):.3g} degrees): "
            "the rotation of X is undetermined, and with it its translation. "
            "Add motions that rotate about two different axes, by 30 degrees or more."
        )
    s, vt = _axis_scatter(angles[rotating], axes[rotating])
    axis = _clean(vt[0])
    one_axis = s[1] <= PARALLEL_RTOL * s[0]
    if not one_axis and B is not None:
        one_axis = planar_ratio(A[rotating], B[rotating]) < PLANAR_NOISE_RATIO
    if one_axis and not planar:
        within = "" if s[1] <= PARALLEL_RTOL * s[0] else " (within their noise)"
        planar_text = (
            "; or, for a robot that turns about one axis only (a SCARA or planar robot), calibrate with "
            "planar=True (command line: --planar) to solve everything else, and give X's translation along the "
            "axis with fixed_z= (--fixed-z) if it is known."
            if suggest_planar
            else "."
        )
        raise DegenerateMotionError(
            f"All {int(rotating.sum())} rotating motions turn about one axis{within}, "
            f"{np.array2string(axis, precision=3)} in the {axis_frame} frame: the translation of X along that axis "
            "is undetermined (and its rotation about it, unless the motions also translate across it). "
            f"Add a motion that rotates about a perpendicular axis, e.g. about {_most_perpendicular(axis)}"
            + planar_text
        )
    if planar and not one_axis and s[1] / s[0] >= WARN_AXIS_SPREAD:
        raise DualQuatError(
            f"planar=True (--planar) is for motions about one axis, but these turn about several (axis spread "
            f"{s[1] / s[0]:.2g}, {np.array2string(axis, precision=3)} dominant in the {axis_frame} frame): "
            "calibrate without it."
        )


def check_scale_motions(B: Array, length: float | None = None) -> None:
    """Raise :class:`DegenerateMotionError` if the camera motions ``(M, 8)`` cannot fix a camera scale.

    With the camera's translations known up to a factor s (``t_metric = s t_file``),
    only the translations of the camera motions B fix s.  If every motion is a pure
    rotation about one common point p (``t_B = (I - R_B) p``, e.g. the camera turning
    about its own centre, p = 0), scaling p by s fits every s: s and X's translation
    are then undetermined together.  The test is the rank of the stacked
    ``[I - R_B | t_B / L]`` (3M x 4): σ4/σ1 at most :data:`SCALE_RTOL`.  `length` is L,
    the length the translations are measured against: the RMS camera-to-target distance
    of the poses the motions come from, so that translations at rounding level (a camera
    turning exactly about its centre) count as none; by default the RMS of the motions'
    own translations (all that motions alone tell).
    """
    T = np.asarray(_core.dqtomat(B))
    t = T[:, :3, 3]
    rms = float(np.sqrt(np.mean(np.einsum("ij,ij->i", t, t))))
    L = rms if length is None else float(length)
    s = np.zeros(4)
    if rms > 0 and L > 0:
        M = np.concatenate([np.eye(3) - T[:, :3, :3], (t / L)[:, :, None]], axis=2).reshape(-1, 4)
        s = np.linalg.svd(M, compute_uv=False)
    if s[0] > 0 and s[3] > SCALE_RTOL * s[0]:
        return
    none = rms == 0 or rms <= SCALE_RTOL * L
    how = "none of them translates" if none else "they all rotate about one common point"
    raise DegenerateMotionError(
        f"The {len(B)} camera motions fix no camera scale: {how} (pure rotations, "
        f"σ4/σ1 = {s[3] / s[0] if s[0] > 0 else 0.0:.2g} of [I - R_B | t_B]), so the scale s of the camera's "
        "translations and the translation of X are undetermined together. Move the camera's centre between "
        "stations (translate it, not only rotate it), or give the scale: camera_scale=VALUE "
        "(command line: --camera-scale VALUE)."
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
