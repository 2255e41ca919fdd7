"""Camera intrinsics: read from the files calibration tools write, or calibrated from the views.

:func:`read_intrinsics` reads

- OpenCV's calibration YAML / JSON: ``camera_matrix`` (``!!opencv-matrix``) and
  ``distortion_coefficients``, with ``image_width`` / ``image_height`` where given
  (``cameraMatrix``, ``K``, ``distCoeffs``, ``dist_coeffs``, ``D`` are read too);
- ROS ``camera_info`` YAML: ``camera_matrix: {rows, cols, data}``,
  ``distortion_model`` (``plumb_bob`` or ``rational_polynomial``),
  ``distortion_coefficients: {rows, cols, data}``, ``image_width``, ``image_height``
  (and the ROS 2 message layout ``k``, ``d``, ``width``, ``height``);
- the plain ``fx, fy, cx, cy`` block of an industrial_calibration configuration, at
  the top or under ``intrinsics:`` (a pinhole camera: no distortion).

:func:`calibrate_intrinsics` estimates OpenCV's model from the detected views (the
start of the joint refinement in :mod:`dualquat.handeye.images.refine`) and says when
the views determine it poorly.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import DegenerateMotionError, DualQuatError, PoseFileError
from ..camera import DISTORTION_NAMES, CameraIntrinsics
from ._deps import import_cv2
from ._files import Fields, load_mapping

__all__ = ["IntrinsicCalibration", "calibrate_intrinsics", "intrinsics_from_mapping", "read_intrinsics"]

Array = NDArray[np.float64]

_MATRIX_KEYS = ("camera_matrix", "cameraMatrix", "K", "k", "intrinsic_matrix")
_DISTORTION_KEYS = ("distortion_coefficients", "dist_coeffs", "distCoeffs", "distortion", "D", "d")
_WIDTH_KEYS = ("image_width", "width", "imageWidth")
_HEIGHT_KEYS = ("image_height", "height", "imageHeight")
_MODELS = ("plumb_bob", "rational_polynomial", "radtan", "opencv")


def _numbers(fields: Fields, key: str, value: Any) -> Array:
    """A flat float array from a list, a nested list, or a ``{rows, cols, data}`` matrix mapping."""
    if isinstance(value, Mapping):
        if "data" not in value:
            raise fields.error(key, f"`{key}` is a mapping without `data`")
        data = value["data"]
        rows, cols = value.get("rows"), value.get("cols")
    else:
        data, rows, cols = value, None, None
    try:
        arr = np.asarray(data, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        raise fields.error(key, f"`{key}` must hold numbers, got {data!r}") from None
    if rows is not None and cols is not None and arr.size != int(rows) * int(cols):
        raise fields.error(key, f"`{key}` has {arr.size} numbers, not rows x cols = {rows} x {cols}")
    if not np.all(np.isfinite(arr)):
        raise fields.error(key, f"`{key}` contains NaN or inf")
    return arr


def _first(fields: Fields, keys: Sequence[str]) -> str | None:
    return next((k for k in keys if fields.has(k)), None)


def intrinsics_from_mapping(fields: Fields) -> CameraIntrinsics:
    """A camera from a mapping in any of the layouts of :func:`read_intrinsics`."""
    if fields.has("intrinsics") and isinstance(fields.data["intrinsics"], Mapping):
        inner = Fields(fields.path, fields.data["intrinsics"], fields.text, fields.what)
        return intrinsics_from_mapping(inner)
    width_key, height_key = _first(fields, _WIDTH_KEYS), _first(fields, _HEIGHT_KEYS)
    width = None if width_key is None else fields.integer(width_key, "image width in pixels", 1)
    height = None if height_key is None else fields.integer(height_key, "image height in pixels", 1)
    matrix_key = _first(fields, _MATRIX_KEYS)
    if matrix_key is None:
        if not any(fields.has(k) for k in ("fx", "fy", "cx", "cy")):
            raise PoseFileError(
                fields.path,
                None,
                f"{fields.what}: no camera intrinsics: expected `camera_matrix` (OpenCV or ROS camera_info) "
                "or the fields fx, fy, cx, cy",
            )
        values = [fields.number(k, "in pixels") for k in ("fx", "fy", "cx", "cy")]
        K = np.array([[values[0], 0, values[2]], [0, values[1], values[3]], [0, 0, 1]])
    else:
        K = _numbers(fields, matrix_key, fields.data[matrix_key])
        if K.size != 9:
            raise fields.error(matrix_key, f"`{matrix_key}` must have 9 numbers (3 x 3), got {K.size}")
        K = K.reshape(3, 3)
    model = fields.data.get("distortion_model")
    if model is not None and str(model).lower() not in _MODELS:
        raise fields.error(
            "distortion_model",
            f"distortion model {model!r} is not supported; expected one of {', '.join(_MODELS)} (OpenCV's)",
        )
    dist_key = _first(fields, _DISTORTION_KEYS)
    dist = np.zeros(0) if dist_key is None else _numbers(fields, dist_key, fields.data[dist_key])
    if dist.size not in (0, 4, 5, 8, 12, 14):
        raise fields.error(dist_key or "", f"`{dist_key}` must have 0, 4, 5, 8, 12 or 14 numbers, got {dist.size}")
    try:
        return CameraIntrinsics.from_matrix(K, dist, width, height)
    except DualQuatError as exc:
        raise PoseFileError(fields.path, None, f"{fields.what}: {exc}") from None


def read_intrinsics(path: str | os.PathLike[str]) -> CameraIntrinsics:
    """Read camera intrinsics from an OpenCV, ROS ``camera_info`` or industrial_calibration file.

    Raises
    ------
    PoseFileError
        One line naming the file: unreadable, no intrinsics in it, a matrix that is
        not 3 x 3 without skew, a distortion model other than OpenCV's.
    """
    data, text = load_mapping(path)
    return intrinsics_from_mapping(Fields(path, data, text, "camera file"))


@dataclass(frozen=True, eq=False)
class IntrinsicCalibration:
    """Intrinsics calibrated from the views, with how well the views determine them.

    Attributes
    ----------
    camera : CameraIntrinsics
    sigma : ndarray, shape (4 + n_distortion,)
        1-sigma of ``camera.parameters`` (OpenCV's estimate, from the reprojection RMS).
    rms : float
        Reprojection RMS over all points, pixels.
    warnings : tuple of str
        Plain sentences when the views determine the intrinsics poorly.
    """

    camera: CameraIntrinsics
    sigma: Array
    rms: float
    warnings: tuple[str, ...]


#: The views determine the focal length poorly above this relative 1-sigma ...
FOCAL_SIGMA_WARN = 0.01
#: ... and the principal point poorly above this 1-sigma, as a fraction of the image size.
CENTRE_SIGMA_WARN = 0.02


def intrinsics_warnings(camera: CameraIntrinsics, sigma: Array, n_views: int) -> tuple[str, ...]:
    """Sentences that say which intrinsics the views determine poorly (empty if all are well determined)."""
    out = []
    rel = max(sigma[0] / camera.fx, sigma[1] / camera.fy)
    if not np.isfinite(rel) or rel > FOCAL_SIGMA_WARN:
        out.append(
            f"The {n_views} views determine the focal length only to {100 * rel:.2g} % (1 sigma): add views with "
            "the target tilted by 30 to 45 degrees about different axes, or give the intrinsics (--intrinsics)."
        )
    size = max(camera.width or 0, camera.height or 0) or 2 * max(camera.cx, camera.cy)
    centre = float(max(sigma[2], sigma[3]))
    if not np.isfinite(centre) or centre > CENTRE_SIGMA_WARN * size:
        out.append(
            f"The views determine the principal point only to {centre:.3g} px (1 sigma): add views with the target "
            "near the image corners and tilted, or give the intrinsics (--intrinsics)."
        )
    return tuple(out)


_DISTORTION_FLAGS = {0: ("FIX_K1", "FIX_K2", "FIX_K3", "ZERO_TANGENT_DIST"), 2: ("FIX_K3", "ZERO_TANGENT_DIST")}
_DISTORTION_FLAGS[4] = ("FIX_K3",)
_DISTORTION_FLAGS[5] = ()


def calibrate_intrinsics(
    object_points: Sequence[Array],
    image_points: Sequence[Array],
    image_size: tuple[int, int],
    *,
    distortion_terms: int = 5,
) -> IntrinsicCalibration:
    """OpenCV's camera calibration (``calibrateCameraExtended``) from planar views of a target.

    Parameters
    ----------
    object_points : sequence of ndarray, shape (M_i, 3)
        Board points of each view (board frame, z = 0).
    image_points : sequence of ndarray, shape (M_i, 2)
        Their detected pixels.
    image_size : (int, int)
        ``(width, height)``.
    distortion_terms : {0, 2, 4, 5}
        Distortion coefficients estimated: none, ``k1 k2``, ``k1 k2 p1 p2``, or OpenCV's
        default ``k1 k2 p1 p2 k3``.  The camera returned has 0, 4, 4 or 5 of them (the
        fixed ones at zero).

    Raises
    ------
    DegenerateMotionError
        Fewer than 3 views.
    """
    if distortion_terms not in _DISTORTION_FLAGS:
        raise DualQuatError(f"Expected `distortion_terms` to be 0, 2, 4 or 5, got {distortion_terms!r}.")
    n = len(object_points)
    if n < 3:
        raise DegenerateMotionError(
            f"Calibrating the intrinsics needs at least 3 views of the target, got {n}; give the intrinsics instead."
        )
    cv2 = import_cv2()
    flags = 0
    for name in _DISTORTION_FLAGS[distortion_terms]:
        flags |= getattr(cv2, f"CALIB_{name}")
    obj = [np.asarray(p, dtype=np.float32).reshape(-1, 1, 3) for p in object_points]
    img = [np.asarray(p, dtype=np.float32).reshape(-1, 1, 2) for p in image_points]
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    rms, K, dist, _, _, std, _, _ = cv2.calibrateCameraExtended(
        obj, img, tuple(int(s) for s in image_size), None, None, flags=flags, criteria=criteria
    )
    count = {0: 0, 2: 4, 4: 4, 5: 5}[distortion_terms]
    d = np.asarray(dist, dtype=np.float64).ravel()[:count]
    camera = CameraIntrinsics.from_matrix(K, d, int(image_size[0]), int(image_size[1]))
    sigma = np.asarray(std, dtype=np.float64).ravel()[: 4 + count]
    return IntrinsicCalibration(camera, sigma, float(rms), intrinsics_warnings(camera, sigma, n))


def describe_intrinsics(camera: CameraIntrinsics) -> dict[str, float]:
    """``{"fx": ..., "k1": ...}``: the camera's parameters by name."""
    return dict(zip(("fx", "fy", "cx", "cy", *DISTORTION_NAMES), map(float, camera.parameters), strict=False))
