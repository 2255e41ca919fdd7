"""The calibration report: one self-contained HTML file that says whether to trust a hand-eye calibration.

:func:`write_report` writes it, :func:`render_report` returns the same page as a
string.  The page holds the summary (setup, method, X and Y as translation +
quaternion ``(qw, qx, qy, qz)`` and as 4 x 4 matrices, 1-sigma errors, residuals,
inliers and outliers, the estimated noise, input files, version, date), per-pose
residual charts with the outliers marked, a 3D view of the robot poses, the target
and the calibrated camera, the motion diagnostics in plain words, and what the
uncertainty means.  It needs no network to view: inline CSS, no script, charts as
embedded PNG images.

The charts need matplotlib (``pip install "dualquat[report]"``); it is imported
when a report is made, never by ``import dualquat``, and only through its Agg
canvas (pyplot and the caller's backend are left alone).

Examples
--------
>>> from dualquat.handeye import calibrate, simulate
>>> from dualquat.report import write_report
>>> sim = simulate("eye-in-hand", 12, camera_noise=(0.002, 0.001), outlier_fraction=0.1, seed=1)
>>> result = calibrate(sim.T_base_gripper, sim.T_camera_target, "eye-in-hand")
>>> write_report(result, "report.html", T_base_gripper=sim.T_base_gripper,
...              T_camera_target=sim.T_camera_target)  # doctest: +SKIP
PosixPath('report.html')
"""

from __future__ import annotations

import os
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .._repair import INPUT_TOL
from .._version import __version__
from ..errors import DualQuatError, ShapeError
from ..handeye._poses import as_pose_dqs
from ..handeye.result import HandEyeResult
from . import figures, sections
from ._deps import INSTALL_HINT, import_matplotlib
from ._files import Inputs, check_not_an_input, input_list, write_text_atomic
from .page import data_image, page

__all__ = ["INSTALL_HINT", "render_report", "write_report"]

Array = NDArray[np.float64]


def _check_result(result: object) -> HandEyeResult:
    if not isinstance(result, HandEyeResult):
        raise DualQuatError(f"Expected `result` to be a HandEyeResult, got {type(result).__name__}.")
    if result.setup not in ("eye-in-hand", "eye-to-hand") or result.Y is None:
        raise DualQuatError(
            "The report needs the result of `calibrate` (setup 'eye-in-hand' or 'eye-to-hand'), "
            f"got a result with setup {result.setup!r}."
        )
    return result


def _poses(poses: Any, name: str, n: int) -> Array:
    # as calibrate accepts them (its result records the repairs; the report only draws the poses)
    matrices = np.asarray(_core.dqtomat(as_pose_dqs(poses, name, INPUT_TOL)), dtype=np.float64)
    if len(matrices) != n:
        raise ShapeError(f"`{name}` has {len(matrices)} poses but the result has {n}; pass the calibrated poses.")
    return matrices


#: Thumbnails of this many worst used views, and of this many views left out.
_WORST_VIEWS, _LEFT_OUT_VIEWS = 3, 3
_THUMB_SIDE = 360


def _thumbnail(image: Any, scale: float) -> NDArray[np.uint8]:
    """The image as grey, reduced by `scale` (area averaging: drawn pixel for pixel, no resampling later)."""
    from ..handeye.images._deps import import_cv2
    from ..handeye.images.detect import as_grey, load_image

    cv2 = import_cv2()
    grey = load_image(image) if isinstance(image, str | os.PathLike) else as_grey(image)
    return np.asarray(cv2.resize(grey, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA), dtype=np.uint8)


def _image_charts(res: HandEyeResult, images: Any) -> list[Any]:
    from . import figures

    info = res.images
    assert res.reprojection_rms is not None and res.pixel_noise is not None and res.reprojection_residuals is not None
    used = info.used
    charts = [
        data_image(
            figures.reprojection_png(res.reprojection_rms, used, res.pixel_noise),
            "Bar chart: reprojection RMS in pixels for each image, images not used marked",
        )
    ]
    points = [info.detections[k].pixels for k in np.flatnonzero(used)]
    resid = [res.reprojection_residuals[k] for k in np.flatnonzero(used)]
    spread = float(np.percentile(np.abs(np.concatenate(resid)), 95)) if resid else 1.0
    scale = max(1.0, 0.04 * max(info.image_size) / max(spread, 1e-9))
    charts.append(
        data_image(
            figures.residual_scatter_png(points, resid, info.image_size, scale),
            "Residual arrows in the image plane and a scatter of the residuals",
        )
    )
    sources = list(images) if images is not None else [Path(n) if Path(n).is_file() else None for n in info.names]
    rms = np.where(np.isfinite(res.reprojection_rms), res.reprojection_rms, -1.0)
    worst = [int(k) for k in np.argsort(-np.where(used, rms, -1.0)) if used[k]][:_WORST_VIEWS]
    left = [int(k) for k in np.argsort(-np.where(~used, rms, -1.0)) if not used[k] and rms[k] >= 0][:_LEFT_OUT_VIEWS]
    views = []
    for k in worst + left:
        if k >= len(sources) or sources[k] is None:
            continue
        d = info.detections[k]
        scale_k = min(1.0, _THUMB_SIDE / max(info.image_size))
        grey = _thumbnail(sources[k], scale_k)
        e = res.reprojection_residuals[k]
        label = f"image {k}: RMS {res.reprojection_rms[k]:.3g} px" + ("" if used[k] else " (not used)")
        # pixel centres: u_thumb = (u + 0.5) * scale - 0.5
        views.append((label, grey, (d.pixels + 0.5) * scale_k - 0.5, (d.pixels + e + 0.5) * scale_k - 0.5))
    if views:
        charts.append(
            data_image(
                figures.thumbnails_png(views),
                "Thumbnails of the worst views: detected points (x) and reprojected points (o)",
            )
        )
    return charts


def _check_unit(length_unit: object) -> str:
    if not isinstance(length_unit, str) or not length_unit.strip():
        raise DualQuatError(
            f"Expected `length_unit` to be a non-empty string such as 'm' or 'mm', got {length_unit!r}."
        )
    return length_unit.strip()


def render_report(
    result: HandEyeResult,
    *,
    T_base_gripper: Any,
    T_camera_target: Any,
    title: str | None = None,
    inputs: Inputs | None = None,
    length_unit: str = "m",
    images: Any = None,
) -> str:
    """The report page as one HTML string (see :func:`write_report` for the parameters).

    Raises
    ------
    ImportError
        If matplotlib is not installed (the message says ``pip install "dualquat[report]"``).
    DualQuatError, ShapeError, NonFiniteError, NotRotationError
        For a result that is not from :func:`~dualquat.handeye.calibrate`, poses that do
        not match it or are not rigid transforms, or an empty `length_unit`.
    """
    res = _check_result(result)
    assert res.setup is not None and res.Y is not None
    unit = _check_unit(length_unit)
    n = int(res.inliers.size)
    G = _poses(T_base_gripper, "T_base_gripper", n)
    if T_camera_target is None and res.images is not None:
        # From images: the PnP pose where there is one, the calibration's prediction elsewhere.
        info = res.images
        T_camera_target = np.where(np.isfinite(info.pnp_poses), info.pnp_poses, info.predicted_poses)
    C = _poses(T_camera_target, "T_camera_target", n)
    if res.camera_scale is not None:  # a camera trajectory up to scale: the 3D view draws it metric
        C = np.array(C)
        C[:, :3, 3] *= res.camera_scale
    files = input_list(inputs)
    import_matplotlib()

    date = datetime.now().astimezone().isoformat(timespec="seconds")
    page_title = title if title is not None else f"Hand-eye calibration report ({res.setup})"
    inl = np.asarray(res.inliers, dtype=bool)

    charts = [
        data_image(
            figures.residual_png(res.residual_rotation_deg, inl, quantity="rotation", unit="deg"),
            "Bar chart: rotation residual in degrees for each pose, outliers marked",
        ),
        data_image(
            figures.residual_png(res.residual_translation, inl, quantity="translation", unit=unit),
            f"Bar chart: translation residual in {unit} for each pose, outliers marked",
        ),
    ]
    if res.consistency is not None:
        charts.append(
            data_image(
                figures.consistency_png(np.asarray(res.consistency), inl),
                "Bar chart: consistency score for each pose, outliers marked",
            )
        )
    scene = data_image(
        figures.scene_png(res.setup, res.X, res.Y, G, C, inl, unit),
        "3D view of the gripper frames, the camera and the target in the robot base frame",
    )
    image_parts = []
    if res.images is not None:
        image_parts.append(sections.images_section(res, _image_charts(res, images), unit))
    body = [
        sections.header(page_title, res, date, __version__),
        sections.convention_warning(res, unit),
        sections.at_a_glance(res, unit),
        sections.summary_section(res, unit, files, date, __version__),
        *image_parts,
        sections.residuals_section(res, charts, unit),
        sections.scene_section(res.setup, scene),
        sections.motions_section(res),
        sections.uncertainty_section(res, unit),
        sections.footer(__version__, date),
    ]
    return page(page_title, body)


def write_report(
    result: HandEyeResult,
    path: str | os.PathLike[str],
    *,
    T_base_gripper: Any,
    T_camera_target: Any,
    title: str | None = None,
    inputs: Inputs | None = None,
    length_unit: str = "m",
    images: Any = None,
) -> Path:
    """Write the calibration report: one self-contained HTML file.

    Parameters
    ----------
    result : HandEyeResult
        The result of :func:`dualquat.handeye.calibrate` (eye-in-hand or eye-to-hand).
    path : str or os.PathLike
        Where to write the page.  It is written atomically: to a temporary file in the
        same directory, then renamed over `path`, so no half-written report is ever
        left; an input file (see `inputs`) is never overwritten.
    T_base_gripper : (N, 4, 4) array_like or DualQuaternion of shape (N,)
        The robot poses the result was calibrated from (for the 3D view).
    T_camera_target : (N, 4, 4) array_like or DualQuaternion of shape (N,), or None
        The camera's target poses the result was calibrated from; None for a result of
        :func:`~dualquat.handeye.calibrate_images` (its PnP poses are used).  With a
        camera scale (``result.camera_scale``) the poses as the file gives them: the
        report multiplies their translations by it.
    title : str, optional
        The page title; by default "Hand-eye calibration report (<setup>)".
    inputs : mapping of str to path, sequence of paths, or path, optional
        The input files to list, e.g. ``{"robot poses": "robot.csv", "camera poses": "camera.csv"}``.
    length_unit : str
        The length unit of the poses (and so of X's and Y's translations, the
        residuals and the uncertainties), used in labels only; default ``"m"``.
    images : sequence of paths or arrays, optional
        For a result from images: the images, for the thumbnails of the worst views
        (default: the result's image names, where they are files).

    Returns
    -------
    pathlib.Path
        `path`.

    Raises
    ------
    ImportError
        If matplotlib is not installed (the message says ``pip install "dualquat[report]"``).
    DualQuatError
        If `path` is one of `inputs`, or for the errors of :func:`render_report`.
    FileNotFoundError
        If the directory of `path` does not exist (checked before any work).
    OSError
        If the file cannot be written (nothing is left behind).
    """
    target = Path(path)
    if not target.parent.is_dir():
        raise FileNotFoundError(
            f"Cannot write the report to {os.fspath(target)!r}: no directory {os.fspath(target.parent)!r}."
        )
    files = input_list(inputs)
    check_not_an_input(target, files)
    text = render_report(
        result,
        T_base_gripper=T_base_gripper,
        T_camera_target=T_camera_target,
        title=title,
        inputs=inputs,
        length_unit=length_unit,
        images=images,
    )
    write_text_atomic(target, text)
    return target
