"""Hand-eye calibration from images: :func:`calibrate_images`, from pixels and robot poses to X and Y.

The stages, in order:

1. detection of the board in every image (:mod:`~dualquat.handeye.images.detect`);
   images without a usable detection are listed with the reason and skipped;
2. intrinsics: as given, or calibrated from the views
   (:func:`~dualquat.handeye.images.intrinsics.calibrate_intrinsics`, with warnings
   when the views determine them poorly);
3. PnP per view (:func:`~dualquat.handeye.camera.solve_pnp`); views with too few
   points or a reprojection RMS far above the others' are rejected with the reason;
4. the pose-based start: :func:`dualquat.handeye.calibrate` (``method="auto"``) on
   the PnP poses, whose screening leaves out views whose pose disagrees with the rest;
5. the refinement by reprojection error of every detected point
   (:func:`~dualquat.handeye.images.refine.refine_reprojection`): X, Y, optionally the
   intrinsics, the robot poses' noise as a prior, a robust loss on points, and the
   covariance; a view whose reprojection RMS is then far above the others' is left out
   and the refinement run again.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ... import _core
from ..._rigid import invert_rigid
from ..._validation import UNIT_TOL
from ...errors import DegenerateMotionError, DualQuatError, ShapeError
from .._poses import as_pose_dqs
from ..api import calibrate
from ..camera import CameraIntrinsics, reprojection_errors, solve_pnp
from ..result import HandEyeResult, Sigma
from .board import Board, read_board
from .detect import MIN_CHARUCO_POINTS, Detection, detect_board
from .intrinsics import calibrate_intrinsics, intrinsics_warnings, read_intrinsics
from .refine import ReprojectionRefinement, Views, refine_reprojection

__all__ = ["REJECT_RMS_FACTOR", "ImageCalibration", "calibrate_images"]

Array = NDArray[np.float64]

#: A view whose reprojection RMS exceeds this many times the median of the views is rejected.
REJECT_RMS_FACTOR = 3.0
_FRAMES = {"eye-in-hand": ("T_gripper_camera", "T_base_target"), "eye-to-hand": ("T_base_camera", "T_gripper_target")}
USED = "used"


@dataclass(frozen=True, eq=False)
class ImageCalibration:
    """What a calibration from images saw and decided, image by image (``HandEyeResult.images``).

    Attributes
    ----------
    board : Board
    camera : CameraIntrinsics
        The intrinsics the answer rests on (refined, when they were refined).
    camera_sigma : ndarray, shape (4 + n_distortion,) or None
        1-sigma of ``camera.parameters`` where they were estimated; None when given and kept.
    intrinsics_source : str
        ``"given"``, ``"given, refined"``, ``"calibrated from the views"`` or
        ``"calibrated from the views, refined"``.
    names : tuple of str
        The images, in the order of the robot poses.
    image_size : (int, int)
        ``(width, height)``.
    detections : tuple of Detection
    status : tuple of str
        ``"used"`` for the views the answer rests on, otherwise why the image was not used.
    pnp_poses : ndarray, shape (N, 4, 4)
        The PnP pose of every view (NaN where there was none).
    pnp_rms : ndarray, shape (N,)
        Its reprojection RMS, pixels (NaN where none).
    predicted_poses : ndarray, shape (N, 4, 4)
        The board's pose in each view predicted by X, Y and the measured robot pose.
    robot_noise : (float, float)
        ``(σ_r, σ_t)`` of the robot poses, radians and the length unit (estimated or given).
    X_sigma_known_intrinsics : Sigma or None
        With estimated intrinsics: X's 1-sigma had the intrinsics been known; the rest
        of ``X_sigma`` is what the intrinsics cost.
    pose_based : HandEyeResult
        ``calibrate(..., method="auto")`` on the PnP poses of the views in `pose_based_views`.
    pose_based_views : ndarray of int
        The images the pose-based result's poses come from.
    warnings : tuple of str
    """

    board: Board
    camera: CameraIntrinsics
    camera_sigma: Array | None
    intrinsics_source: str
    names: tuple[str, ...]
    image_size: tuple[int, int]
    detections: tuple[Detection, ...]
    status: tuple[str, ...]
    pnp_poses: Array
    pnp_rms: Array
    predicted_poses: Array
    robot_noise: tuple[float, float]
    X_sigma_known_intrinsics: Sigma | None
    pose_based: HandEyeResult
    pose_based_views: NDArray[np.intp]
    warnings: tuple[str, ...]

    def intrinsics_share(self, X_sigma: Sigma | None) -> tuple[float, float] | None:
        """The share of X's rotation and translation variance that the estimated intrinsics cause (None if given)."""
        known = self.X_sigma_known_intrinsics
        if known is None or X_sigma is None:
            return None
        return 1 - (known.rotation_deg / X_sigma.rotation_deg) ** 2, 1 - (known.translation / X_sigma.translation) ** 2

    @property
    def used(self) -> NDArray[np.bool_]:
        """Which images the answer rests on."""
        return np.array([s == USED for s in self.status])


def _name(item: Any, k: int, names: Sequence[str] | None) -> str:
    if names is not None:
        return str(names[k])
    if isinstance(item, str | os.PathLike):
        return os.fspath(item)
    if isinstance(item, Detection) and item.name:
        return item.name
    return f"image {k}"


def _detect_all(
    images: Sequence[Any], board: Board, names: Sequence[str] | None, min_points: int, progress: Any
) -> list[Detection]:
    out = []
    for k, item in enumerate(images):
        if progress is not None:
            progress("detecting", k / max(len(images), 1))
        name = _name(item, k, names)
        if isinstance(item, Detection):
            det = item
        else:
            det = detect_board(item, board, name=name, min_points=min_points)
        out.append(Detection(det.ids, det.pixels, det.image_size, det.reason, name))
    if progress is not None:
        progress("detecting", 1.0)
    return out


def _chain_residuals(X: Array, Y: Array, G: Array, C: Array, setup: str) -> tuple[Array, Array]:
    """Rotation angle (deg) and translation length of the pose-chain discrepancy of every view."""
    Yi = invert_rigid(Y)
    E = Yi @ (G if setup == "eye-in-hand" else invert_rigid(G)) @ X @ C
    cos = np.clip((np.trace(E[:, :3, :3], axis1=1, axis2=2) - 1) / 2, -1.0, 1.0)
    return np.degrees(np.arccos(cos)), np.linalg.norm(E[:, :3, 3], axis=1)


def _predicted(X: Array, Y: Array, G: Array, setup: str) -> Array:
    return invert_rigid(X) @ (invert_rigid(G) if setup == "eye-in-hand" else G) @ Y


def _per_view(values: Array, counts: list[int]) -> list[Array]:
    """`values` of all points split into the views' parts."""
    return np.split(values, np.cumsum(counts)[:-1])


def _rms(e: Array) -> float:
    return float(np.sqrt(np.mean(np.sum(e**2, axis=1)))) if len(e) else float("nan")


def _resolve_inputs(board: Any, intrinsics: Any) -> tuple[Board, CameraIntrinsics | None]:
    b = board if isinstance(board, Board) else read_board(board)
    if intrinsics is None or isinstance(intrinsics, CameraIntrinsics):
        return b, intrinsics
    return b, read_intrinsics(intrinsics)


def _too_few(n_used: int, status: list[str]) -> DegenerateMotionError:
    reasons: dict[str, int] = {}
    for s in status:
        if s != USED:
            key = s.split(":")[0]
            reasons[key] = reasons.get(key, 0) + 1
    why = "; ".join(f"{v} x {k}" for k, v in reasons.items())
    return DegenerateMotionError(
        f"Only {n_used} of {len(status)} images are usable views (at least 3 are needed)" + (f": {why}" if why else "")
    )


def calibrate_images(
    T_base_gripper: Any,
    images: Sequence[Any],
    board: Board | str | os.PathLike[str],
    intrinsics: CameraIntrinsics | str | os.PathLike[str] | None = None,
    *,
    setup: str,
    refine_intrinsics: bool | None = None,
    pixel_noise: float | None = None,
    robot_noise: tuple[float, float] | None = None,
    loss: str = "huber",
    distortion_terms: int = 5,
    min_points: int = MIN_CHARUCO_POINTS,
    names: Sequence[str] | None = None,
    seed: int | None = 0,
    tol: float = UNIT_TOL,
    progress: Callable[[str, float], None] | None = None,
) -> HandEyeResult:
    """Hand-eye calibration from images of a calibration target and the robot poses.

    Parameters
    ----------
    T_base_gripper : (N, 4, 4) array_like or DualQuaternion of shape (N,)
        The gripper (flange) pose in the robot base frame when each image was taken,
        in the length unit of the board file.
    images : sequence of N paths, arrays or Detection
        The images in the order of the robot poses: image files, 8/16-bit grey or BGR
        arrays, or detections made already (:func:`~dualquat.handeye.images.detect_board`).
    board : Board or path
        The target, or its board file (:mod:`~dualquat.handeye.images.board`).
    intrinsics : CameraIntrinsics, path or None
        The camera (or an OpenCV / ROS ``camera_info`` / industrial_calibration file);
        None: calibrated from the same views.
    setup : {"eye-in-hand", "eye-to-hand"}
        As for :func:`dualquat.handeye.calibrate`; X and Y are named the same way.
    refine_intrinsics : bool or None
        Refine the intrinsics together with X and Y.  None (the default): only when
        they are calibrated from the views (``intrinsics=None``), where the hand-eye
        constraints add to what the views alone say; given intrinsics are kept.
    pixel_noise : float, optional
        σ of the detected points per axis, pixels; estimated by default.
    robot_noise : (float, float), optional
        ``(σ_r, σ_t)`` of the robot poses (radians, length unit), the prior of the
        refinement; estimated by default.
    loss : {"huber", "cauchy", "linear"}
        Robust loss on each point's reprojection error.
    distortion_terms : {0, 2, 4, 5}
        Distortion coefficients calibrated when `intrinsics` is None (see
        :func:`~dualquat.handeye.images.intrinsics.calibrate_intrinsics`).
    min_points : int
        ChArUco views with fewer corners are rejected.
    names : sequence of str, optional
        How to name the images in the result (default: the paths, or ``"image K"``).
    seed : int or None
        Seed of the pose-based start's sampling.
    tol : float
        Tolerance for accepting the robot poses as rigid transforms.
    progress : callable, optional
        Called as ``progress(stage, fraction_done)`` ("detecting", then the stages of
        :func:`dualquat.handeye.calibrate`, then "refining").

    Returns
    -------
    HandEyeResult
        ``method="reprojection"``; X, Y, their covariance and 1-sigma errors from the
        reprojection problem; ``inliers`` marks the images used; the per-image
        ``reprojection_rms``, ``pixel_noise`` and ``reprojection_residuals``; and
        ``images`` (:class:`ImageCalibration`) with the detections, the intrinsics,
        each image's status and the pose-based start.

    Raises
    ------
    PoseFileError
        An image, board or camera file that cannot be read (one line naming it).
    DegenerateMotionError
        Fewer than 3 usable views (the message says how many were usable and why the
        others were not), or motions that cannot determine X.
    ShapeError, DualQuatError
        A number of images that differs from the number of robot poses, images of
        different sizes, an unknown setup or loss.
    """
    if setup not in _FRAMES:
        raise DualQuatError(f"Expected `setup` to be 'eye-in-hand' or 'eye-to-hand', got {setup!r}.")
    G_all = _core.dqtomat(as_pose_dqs(T_base_gripper, "T_base_gripper", tol))
    n = len(G_all)
    if len(images) != n:
        raise ShapeError(f"`images` has {len(images)} images but `T_base_gripper` has {n} poses; pair them one to one.")
    if names is not None and len(names) != n:
        raise ShapeError(f"`names` has {len(names)} names but there are {n} images.")
    the_board, given = _resolve_inputs(board, intrinsics)
    detections = _detect_all(images, the_board, names, min_points, progress)
    sizes = {d.image_size for d in detections}
    if len(sizes) > 1:
        raise DualQuatError(f"The images differ in size ({', '.join(f'{w}x{h}' for w, h in sorted(sizes))}).")
    size = detections[0].image_size if detections else (0, 0)
    if given is not None and given.width is not None and (given.width, given.height) != size:
        raise DualQuatError(
            f"The intrinsics are for {given.width}x{given.height} images, the images are {size[0]}x{size[1]}."
        )
    status = [USED if d.ok else d.reason or "not usable" for d in detections]
    P_all = the_board.object_points()
    warnings: list[str] = []
    camera_sigma: Array | None = None

    ok = [k for k in range(n) if status[k] == USED]
    if given is None:
        if len(ok) < 3:
            raise _too_few(len(ok), status)
        ical = calibrate_intrinsics(
            [P_all[detections[k].ids] for k in ok],
            [detections[k].pixels for k in ok],
            size,
            distortion_terms=distortion_terms,
        )
        camera, camera_sigma = ical.camera, ical.sigma
        source = "calibrated from the views"
        refine_k = refine_intrinsics is not False
    else:
        camera = given if given.width is not None else given.with_size(*size)
        source = "given"
        refine_k = bool(refine_intrinsics)

    # PnP per view, and the views whose fit is far worse than the others'.
    pnp_poses = np.full((n, 4, 4), np.nan)
    pnp_rms = np.full(n, np.nan)
    for k in ok:
        d = detections[k]
        try:
            sol = solve_pnp(P_all[d.ids], d.pixels, camera)
        except DegenerateMotionError as exc:
            status[k] = f"PnP failed: {exc}"
            continue
        pnp_poses[k], pnp_rms[k] = sol.T_camera_target, sol.rms
    ok = [k for k in range(n) if status[k] == USED]
    if ok:
        median = float(np.median(pnp_rms[ok]))
        for k in ok:
            if pnp_rms[k] > REJECT_RMS_FACTOR * median:
                status[k] = (
                    f"PnP reprojection RMS {pnp_rms[k]:.3g} px, more than {REJECT_RMS_FACTOR:g} times the "
                    f"median {median:.3g} px"
                )
    ok = [k for k in range(n) if status[k] == USED]
    if len(ok) < 3:
        raise _too_few(len(ok), status)

    # The pose-based start, with its screening of views whose pose disagrees with the rest.
    start_views = np.array(ok, dtype=np.intp)
    pose_based = calibrate(G_all[start_views], pnp_poses[start_views], setup, seed=seed, progress=progress)
    for k, inlier in zip(start_views, pose_based.inliers, strict=True):
        if not inlier:
            status[k] = "left out by the pose-based screening: its PnP pose disagrees with the other views"
    ok = [k for k in range(n) if status[k] == USED]
    if len(ok) < 3:
        raise _too_few(len(ok), status)

    def run(views_idx: list[int], X0: Array, Y0: Array, cam: CameraIntrinsics) -> ReprojectionRefinement:
        views = Views.from_lists(
            G_all[views_idx], [P_all[detections[k].ids] for k in views_idx], [detections[k].pixels for k in views_idx]
        )
        return refine_reprojection(
            views,
            setup,
            X0,
            Y0,
            cam,
            refine_intrinsics=refine_k,
            pixel_sigma=pixel_noise,
            robot_noise=robot_noise,
            loss=loss,
        )

    if progress is not None:
        progress("refining", 0.0)
    assert pose_based.Y is not None
    ref = run(ok, pose_based.X, pose_based.Y, camera)
    # The pose-based screening judges PnP poses by an isotropic pose-noise model; the
    # reprojection model is the better judge: a view it left out whose points the
    # refined calibration predicts as well as the others' is taken back.
    screened = [int(k) for k in start_views if status[k].startswith("left out by the pose-based")]
    if screened:
        view_rms = np.array([_rms(part) for part in _per_view(ref.residuals, [len(detections[k].ids) for k in ok])])
        limit = REJECT_RMS_FACTOR * float(np.median(view_rms))
        cam = ref.camera
        back = []
        for k in screened:
            C = _predicted(ref.X, ref.Y, G_all[k : k + 1], setup)[0]
            r = _rms(reprojection_errors(P_all[detections[k].ids], detections[k].pixels, C, cam))
            if r <= limit:
                back.append(k)
            else:
                status[k] += f"; the calibration predicts its points {r:.3g} px off (limit {limit:.3g} px)"
        if back:
            for k in back:
                status[k] = USED
            ok = [k for k in range(n) if status[k] == USED]
            ref = run(ok, ref.X, ref.Y, cam if refine_k else camera)
    # A view the calibration fits far worse than the others (a wrong robot pose, a bad
    # detection the PnP could absorb) is left out, and the refinement run again.
    view_rms = np.array([_rms(part) for part in _per_view(ref.residuals, [len(detections[k].ids) for k in ok])])
    median = float(np.median(view_rms))
    bad = [k for k, r in zip(ok, view_rms, strict=True) if r > REJECT_RMS_FACTOR * median]
    if bad and len(ok) - len(bad) >= 3:
        for k in bad:
            r = float(view_rms[ok.index(k)])
            status[k] = (
                f"reprojection RMS {r:.3g} px under the calibration, more than {REJECT_RMS_FACTOR:g} times the "
                f"median {median:.3g} px (check its robot pose)"
            )
        ok = [k for k in range(n) if status[k] == USED]
        ref = run(ok, ref.X, ref.Y, ref.camera if refine_k else camera)
    if progress is not None:
        progress("refining", 1.0)

    camera = ref.camera
    if refine_k:
        camera_sigma = np.sqrt(np.clip(np.diag(ref.covariance)[12:], 0.0, None))
        source += ", refined"
    if camera_sigma is not None:
        warnings.extend(intrinsics_warnings(camera, camera_sigma, len(ok)))
    X, Y = ref.X, ref.Y
    predicted = _predicted(X, Y, G_all, setup)
    residuals: list[Array] = []
    rms = np.full(n, np.nan)
    # The used views' residuals come from the refinement (corrected robot poses); the others'
    # from the measured robot pose.
    used_residuals = dict(zip(ok, _per_view(ref.residuals, [len(detections[k].ids) for k in ok]), strict=True))
    for k, d in enumerate(detections):
        if k in used_residuals:
            e = used_residuals[k]
        elif len(d.ids):
            e = reprojection_errors(P_all[d.ids], d.pixels, predicted[k], camera)
        else:
            e = np.zeros((0, 2))
        residuals.append(e)
        rms[k] = _rms(e)
    rot, trans = np.full(n, np.nan), np.full(n, np.nan)
    has_pnp = np.isfinite(pnp_rms)
    rot[has_pnp], trans[has_pnp] = _chain_residuals(X, Y, G_all[has_pnp], pnp_poses[has_pnp], setup)
    inliers = np.array([s == USED for s in status])
    consistency = np.full(n, np.nan)
    if pose_based.consistency is not None:
        consistency[start_views] = pose_based.consistency
    pairs = None if pose_based.pairs is None else start_views[pose_based.pairs]
    cov = ref.covariance[:12, :12]
    known_cov = ref.covariance_known_intrinsics
    known = None if known_cov is None else Sigma.from_covariance(known_cov[:6, :6])
    info = ImageCalibration(
        board=the_board,
        camera=camera,
        camera_sigma=camera_sigma,
        intrinsics_source=source,
        names=tuple(d.name for d in detections),
        image_size=size,
        detections=tuple(detections),
        status=tuple(status),
        pnp_poses=pnp_poses,
        pnp_rms=pnp_rms,
        predicted_poses=predicted,
        robot_noise=ref.robot_noise,
        X_sigma_known_intrinsics=known,
        pose_based=pose_based,
        pose_based_views=start_views,
        warnings=tuple(warnings),
    )
    x_frame, y_frame = _FRAMES[setup]
    return HandEyeResult(
        X=X,
        Y=Y,
        setup=setup,
        method="reprojection",
        X_frame=x_frame,
        Y_frame=y_frame,
        pairs=pairs,
        singular_values=pose_based.singular_values,
        residual_rotation_deg=rot,
        residual_translation=trans,
        diagnostics=pose_based.diagnostics,
        inliers=inliers,
        covariance=cov,
        X_sigma=Sigma.from_covariance(cov[:6, :6]),
        Y_sigma=Sigma.from_covariance(cov[6:, 6:]),
        noise=None,
        consistency=consistency,
        reprojection_rms=rms,
        pixel_noise=ref.pixel_sigma,
        reprojection_residuals=tuple(residuals),
        images=info,
    )
