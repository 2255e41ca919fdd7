"""The public entry points of hand-eye calibration: :func:`calibrate` and :func:`solve_axxb`.

:func:`calibrate` takes paired poses (then it is :func:`~dualquat.handeye.paired.calibrate_paired`)
or, with ``time_offset``, timestamped streams on different clocks (then it is
:func:`~dualquat.handeye.streams.calibrate_streams`, which pairs them and calls
``calibrate_paired``): this module sits above both, so neither calls back up into it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .._repair import INPUT_TOL
from .._threads import with_single_threaded_blas
from ..errors import DualQuatError
from .model import NoiseLevels
from .paired import METHODS, calibrate_paired, solve_axxb
from .pairs import MAX_PAIRS
from .result import HandEyeResult
from .streams import calibrate_streams

__all__ = ["METHODS", "calibrate", "solve_axxb"]


@with_single_threaded_blas
def calibrate(
    T_base_gripper: Any,
    T_camera_target: Any,
    setup: str,
    method: str = "auto",
    *,
    pairs: str = "spread",
    max_pairs: int = MAX_PAIRS,
    noise: NoiseLevels | None = None,
    loss: str = "linear",
    seed: int | None = 0,
    tol: float = INPUT_TOL,
    progress: Callable[[str, float], None] | None = None,
    time_offset: float | str | None = None,
    planar: bool = False,
    fixed_z: float | None = None,
    camera_covariance: Any = None,
    robot_covariance: Any = None,
    covariance_scale: float | str = 1.0,
    camera_scale: float | str | None = None,
) -> HandEyeResult:
    """Hand-eye calibration from absolute poses of the robot and of the calibration target.

    Parameters
    ----------
    T_base_gripper : (N, 4, 4) array_like, DualQuaternion of shape (N,) or PoseSeries
        The gripper (flange, tool) pose in the robot base frame at each station.
    T_camera_target : (N, 4, 4) array_like, DualQuaternion of shape (N,) or PoseSeries
        The calibration target's pose in the camera frame at the same stations (what
        ``solvePnP`` gives).  Same length unit as `T_base_gripper`.
    setup : {"eye-in-hand", "eye-to-hand"}
        ``"eye-in-hand"``: the camera is on the gripper and the target fixed in the
        world; then ``T_base_gripper_i X T_camera_target_i = Y`` for every i, with
        ``X = T_gripper_camera`` and ``Y = T_base_target``.  Two stations i, j give
        ``A X = X B`` with ``A = T_base_gripper_i⁻¹ T_base_gripper_j`` (the gripper's
        motion in its own frame) and ``B = T_camera_target_i T_camera_target_j⁻¹``.

        ``"eye-to-hand"``: the camera is fixed and the target rides on the gripper;
        then ``X T_camera_target_i = T_base_gripper_i Y`` with ``X = T_base_camera``
        and ``Y = T_gripper_target``, and ``A = T_base_gripper_j T_base_gripper_i⁻¹``
        (the gripper's motion in the base frame), ``B = T_camera_target_j T_camera_target_i⁻¹``.
    method : {"auto", "daniilidis", "tsai", "park", "horaud", "andreff", "shah", "li"}
        ``"auto"`` (the default): screening of every pose by the screw invariants of
        its motions, a robust start by least median of squares over minimal sets
        (:mod:`dualquat.handeye.pipeline`), maximum-likelihood refinement of X and Y
        over the inlier poses with the noise of both sides estimated from the data
        (:mod:`dualquat.handeye.model`), and the covariance of the answer.  The
        others are closed forms, unrefined: the seed's Daniilidis (1999), Tsai and
        Lenz, Park and Martin, Horaud and Dornaika, Andreff et al. (AX = XB, Y from
        the mean of the stations' estimates), and Shah, Li et al. (AX = YB, X and Y
        together).
    pairs : {"spread", "all", "consecutive"}
        Which station pairs form motions (see :mod:`dualquat.handeye.pairs`); the
        default uses every pair up to `max_pairs`, then an evenly strided subset.
    max_pairs : int
        Cap on the number of motions for ``pairs="spread"``.
    noise : NoiseLevels, optional
        Known pose noise for ``"auto"`` (``NoiseLevels.from_sides(robot=(σ_r, σ_t),
        camera=(σ_r, σ_t))``); estimated from the data by default.
    loss : {"linear", "huber", "cauchy"}
        Robust loss of the refinement, on each pose's Mahalanobis norm.
    seed : int or None
        Seed of the robust start's sampling (fixed by default: same data, same answer).
    tol : float
        The largest rotation defect of an input pose accepted, from 0 to 0.1 (default
        1e-3): ``max(max|RᵀR - I|, |det R - 1|)`` of a matrix, ``| |q|² - 1 |`` of a dual
        quaternion's rotation.  Matrices printed with 4 or more significant digits
        stay within 1e-3 (see ``docs/handeye.md``, "Poses as files print them");
        each such pose is replaced by the nearest rigid transform and counted in
        ``result.repairs``.  A scaled, sheared or reflected matrix is refused with the
        pose's index, its defect and the limit.
    progress : callable, optional
        Called as ``progress(stage, fraction_done)`` during the long stages of
        ``"auto"`` ("sampling", "refining"); the library itself never prints.
    time_offset : "auto", float or None
        For timestamped streams on different clocks (``dualquat.io.PoseSeries`` with
        times, any rates): pair them by time, with this offset (camera clock minus robot
        clock, seconds) or ``"auto"`` to estimate it; the result carries
        ``time_offset`` and ``time_offset_sigma``.  See
        :func:`dualquat.handeye.streams.calibrate_streams`.  None (the default): the
        poses are already paired one to one.
    planar : bool
        For a robot whose motions all turn about one axis (a SCARA or planar robot, a
        wrist-only motion): X's translation along that axis cannot be determined, so it
        is held at `fixed_z` and everything else is solved (``method="auto"`` only); the
        result's ``undetermined`` names the axis.  Without it such motions raise
        :class:`DegenerateMotionError`.
    fixed_z : float, optional
        With `planar`: X's translation along the axis (``result.undetermined``, in the
        frame X's translation is given in), where it is known (a CAD value, a
        measurement); 0 by default, and the result's warnings say so.
    camera_covariance, robot_covariance : (N, 6, 6) array_like, optional
        Per-pose covariances of the measurements where they are known (``method="auto"``):
        the camera pose's ``(δω, δt)`` with ``R -> R Exp(δω)`` (δω in the target's frame)
        and ``t -> t + δt`` (camera frame), e.g. from
        :func:`dualquat.handeye.images.pnp_covariance`; the robot pose's with
        ``R -> R Exp(δω)`` (flange frame) and ``t -> t + δt`` (base frame); radians and the
        input's length unit (the camera's in the camera file's unit with a `camera_scale`;
        :class:`dualquat.handeye.model.PoseCovariances`).  The
        refinement, the outlier decision and the reported covariance use them; a side not
        given keeps its noise levels estimated.
    covariance_scale : float or "estimate"
        A factor on the given covariances (default 1: as given), or ``"estimate"`` to
        estimate it from the data (when only their shape is trusted).
    camera_scale : "estimate", float or None
        For a camera trajectory known only up to scale (monocular SLAM, visual
        odometry, structure from motion, a target of unknown size): the factor s with
        ``t_camera_metric = s * t_camera_file``, so a file whose translations are half
        the metric ones has s = 2.  ``"estimate"``: s is estimated with X and Y (by
        ``"auto"``: the scaled linear closed form of Andreff et al. 2001 for the start,
        the robust stage and maximum likelihood with s as a 13th unknown, its 1-sigma
        from the covariance; by a closed form: s from the scaled linear closed form,
        then the method on the rescaled camera poses); the result carries
        ``camera_scale`` and ``camera_scale_sigma``, and `noise` (given or
        estimated) has its translation level in the camera file's unit.  A number:
        a known s, applied to the camera translations before anything else.  None (the
        default): the camera poses are metric, in the robot poses' unit; ``"auto"``
        then checks whether they look scaled (a far better fit with a scale: a warning
        in ``result.warnings`` that names s and suggests ``camera_scale="estimate"``,
        see :mod:`dualquat.handeye.pipeline.scale_check`).  1.0 states that the poses
        are metric (no check).

    Returns
    -------
    HandEyeResult
        X and Y (4 x 4, in the inputs' length unit), the pairs used, the singular
        values, per-pose residuals, motion diagnostics and the input repairs
        (``repairs``: with PoseSeries inputs, the readers' repairs and its own).

    Raises
    ------
    DegenerateMotionError
        If the motions cannot determine X, or, with ``camera_scale="estimate"``, the
        camera's motions cannot determine s (they only rotate about one point).
    ShapeError, NonFiniteError, NotRotationError, DualQuatError
        For mismatched counts, fewer than 3 poses, NaN / inf, non-rigid matrices,
        an unknown setup, method or pair strategy, or a `camera_scale` that is not
        "estimate", a positive number or None.
    OutOfRangeError
        For a translation component beyond 1e30 (in any unit): the refinement's squares
        and products of lengths would leave float64.
    """
    options: dict[str, Any] = {
        "pairs": pairs,
        "max_pairs": max_pairs,
        "noise": noise,
        "loss": loss,
        "seed": seed,
        "tol": tol,
        "progress": progress,
        "planar": planar,
        "fixed_z": fixed_z,
        "camera_covariance": camera_covariance,
        "robot_covariance": robot_covariance,
        "covariance_scale": covariance_scale,
        "camera_scale": camera_scale,
    }
    if time_offset is None:
        return calibrate_paired(T_base_gripper, T_camera_target, setup, method, **options)
    if camera_covariance is not None or robot_covariance is not None:
        raise DualQuatError("Per-pose covariances apply to paired poses, not to streams paired by `time_offset`.")
    result, _ = calibrate_streams(
        T_base_gripper, T_camera_target, setup, time_offset=time_offset, method=method, **options
    )
    return result
