"""Hand-eye calibration from paired poses: the closed forms and the ``auto`` pipeline behind one call.

:func:`calibrate_paired` is :func:`dualquat.handeye.calibrate` for poses already paired
one to one (station i has one robot pose and one camera pose): it checks the inputs,
forms the motions, runs the chosen method (:mod:`.closed_form` or :mod:`.pipeline`) and
builds the :class:`~dualquat.handeye.result.HandEyeResult`.  The timestamped-stream
layer (:mod:`.streams`) calls it once the streams are paired.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .._repair import INPUT_TOL
from .._threads import with_single_threaded_blas
from .._validation import check_finite_number
from ..errors import DualQuatError, ShapeError
from ._poses import check_same_count, checked_pose_dqs
from .closed_form import AXXB_SOLVERS, AXYB_SOLVERS
from .diagnostics import check_motions, diagnose_motions
from .model import LOSSES, NoiseLevels, PoseCovariances
from .pairs import MAX_PAIRS, select_pairs
from .pipeline import AutoOptions, Stations, conventions, run_auto
from .result import HandEyeResult, InputRepairs
from .setups import FRAMES, check_setup, mean_pose, motions, station_estimates_of_y

__all__ = ["METHODS", "calibrate_paired", "check_method", "solve_axxb"]

Array = NDArray[np.float64]

#: The solver names ``method=`` accepts: "auto" (screening, robust start, maximum-likelihood
#: refinement, covariance), the AX = XB closed forms, and the AX = YB closed forms.
METHODS = ("auto", *AXXB_SOLVERS, *AXYB_SOLVERS)


def check_method(method: str, allowed: tuple[str, ...] = METHODS) -> None:
    """Raise :class:`DualQuatError` unless `method` is one of `allowed`."""
    if method not in allowed:
        raise DualQuatError(f"Expected `method` to be one of {', '.join(allowed)}, got {method!r}.")


def _angle_length(E: Array) -> tuple[Array, Array]:
    """Rotation angles (degrees) and translation lengths of ``(N, 8)`` unit dual quaternions."""
    q = E[:, :4]
    angle = 2 * np.arctan2(np.linalg.norm(q[:, 1:], axis=1), np.abs(q[:, 0]))
    return np.degrees(angle), np.linalg.norm(_core.dqtrans(E), axis=1)


@with_single_threaded_blas
def solve_axxb(A: Any, B: Any, method: str = "daniilidis", tol: float = INPUT_TOL) -> HandEyeResult:
    """Solve ``A_i X = X B_i`` for the rigid transform X.

    Parameters
    ----------
    A, B : (N, 4, 4) array_like, (N, 8) array_like or DualQuaternion of shape (N,)
        Relative motions with ``A_i X = X B_i``; N >= 2 and at least two of them
        must rotate about non-parallel axes.
    method : {"daniilidis", "tsai", "park", "horaud", "andreff"}
        "daniilidis" is the seed's algorithm (Daniilidis 1999, see
        :mod:`dualquat.handeye.closed_form.daniilidis`); the others are the classic closed forms
        of Tsai and Lenz (1989), Park and Martin (1994), Horaud and Dornaika (1995) and
        Andreff, Horaud and Espiau (1999), each in its own module.
    tol : float
        The largest rotation defect of an input accepted and repaired (see
        :func:`~dualquat.handeye.calibrate`); the result's ``repairs`` counts them
        (``robot`` for A, ``camera`` for B).

    Returns
    -------
    HandEyeResult
        ``X`` (4 x 4), ``Y = None``; residuals per motion.

    Raises
    ------
    DegenerateMotionError
        If the motions cannot determine X (no rotation, or all rotations about one axis).
    ShapeError, NonFiniteError, NotRotationError
        For mismatched counts, NaN / inf, or matrices that are not rigid transforms.
    """
    check_method(method, tuple(AXXB_SOLVERS))
    Aq, repairs_a = checked_pose_dqs(A, "A", tol)
    Bq, repairs_b = checked_pose_dqs(B, "B", tol)
    check_same_count(Aq, Bq, "A", "B")
    if len(Aq) < 2:
        raise ShapeError(f"AX = XB needs at least 2 motions with non-parallel rotation axes, got {len(Aq)}.")
    check_motions(Aq, "A", suggest_planar=False)
    x, sv = AXXB_SOLVERS[method](Aq, Bq)
    E = _core.dqmul(_core.dqconj(_core.dqmul(x, Bq)), _core.dqmul(Aq, x))
    rot, trans = _angle_length(E)
    return HandEyeResult(
        X=_core.dqtomat(x),
        Y=None,
        setup=None,
        method=method,
        X_frame="X",
        Y_frame="",
        pairs=None,
        singular_values=sv,
        residual_rotation_deg=rot,
        residual_translation=trans,
        diagnostics=diagnose_motions(Aq, "A", sv),
        repairs=InputRepairs(repairs_a, repairs_b),
    )


@with_single_threaded_blas
def calibrate_paired(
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
    planar: bool = False,
    fixed_z: float | None = None,
    camera_covariance: Any = None,
    robot_covariance: Any = None,
    covariance_scale: float | str = 1.0,
    check_conventions: bool = True,
) -> HandEyeResult:
    """:func:`dualquat.handeye.calibrate` for poses paired one to one (no ``time_offset``); same arguments.

    `check_conventions` (default True) runs the convention check
    (:func:`dualquat.handeye.pipeline.conventions.check_conventions`) and, when the data
    fit markedly better under another reading, records the hint and warns
    (``UserWarning``); the clock-offset search, which calibrates hundreds of trial
    pairings, turns it off.
    """
    check_setup(setup)
    check_method(method)
    if loss not in LOSSES:
        raise DualQuatError(f"Expected `loss` to be one of {', '.join(LOSSES)}, got {loss!r}.")
    given_covariances = camera_covariance is not None or robot_covariance is not None
    if method != "auto" and (noise is not None or loss != "linear" or planar or given_covariances):
        raise DualQuatError(
            "`noise`, `loss`, `planar` and per-pose covariances apply to method='auto' only, not to the closed "
            f"form {method!r}."
        )
    if given_covariances and noise is not None:
        raise DualQuatError("Give either `noise` (levels) or per-pose covariances, not both.")
    if covariance_scale != "estimate":
        scale = check_finite_number(covariance_scale, "covariance_scale")
        if not scale > 0:
            raise DualQuatError(f"Expected `covariance_scale` to be 'estimate' or a positive number, got {scale!r}.")
    if fixed_z is not None:
        if not planar:
            raise DualQuatError("`fixed_z` (X's translation along the single rotation axis) needs planar=True.")
        fixed_z = check_finite_number(fixed_z, "fixed_z")
    G, repairs_g = checked_pose_dqs(T_base_gripper, "T_base_gripper", tol)
    C, repairs_c = checked_pose_dqs(T_camera_target, "T_camera_target", tol)
    check_same_count(G, C, "T_base_gripper", "T_camera_target")
    if len(G) < 3:
        raise ShapeError(f"Hand-eye calibration needs at least 3 poses (2 motions), got {len(G)}.")
    covariances = PoseCovariances.checked(camera_covariance, robot_covariance, len(G)) if given_covariances else None
    frames = FRAMES[setup]
    idx = select_pairs(len(G), pairs, max_pairs)
    A, B = motions(G, C, idx, setup)
    check_motions(A, frames.axes, B, planar=planar)
    extra: dict[str, Any] = {}
    sv: Array | None = None
    if method == "auto":
        options = AutoOptions(
            noise,
            loss,
            seed,
            progress,
            planar=planar,
            fixed_z=fixed_z,
            covariances=covariances,
            covariance_scale=covariance_scale,
        )
        outcome = run_auto(Stations(G, C, setup, idx, A, B), options)
        ref = outcome.fit.refinement
        x, y, sv = _core.mattodq(ref.X), _core.mattodq(ref.Y), outcome.start.singular_values
        extra = {
            "inliers": outcome.fit.inliers,
            "covariance": outcome.uncertainty.covariance,
            "X_sigma": outcome.uncertainty.X_sigma,
            "Y_sigma": outcome.uncertainty.Y_sigma,
            "noise": ref.noise,
            "consistency": outcome.consistency,
            "warnings": (*outcome.fit.warnings, *outcome.uncertainty.warnings),
            "undetermined": outcome.start.undetermined,
            "noise_model": ref.model,
        }
        diagnostics = outcome.diagnostics
    else:
        if method in AXYB_SOLVERS:
            AA, BB = (G, _core.dqconj(C)) if setup == "eye-in-hand" else (G, C)
            first, second = AXYB_SOLVERS[method](AA, BB)
            # eye-in-hand: G X = Y C⁻¹ with X, Y as named; eye-to-hand: G Y = X C, the roles swap.
            x, y = (first, second) if setup == "eye-in-hand" else (second, first)
        else:
            x, sv = AXXB_SOLVERS[method](A, B)
            y = mean_pose(station_estimates_of_y(G, C, x, setup))
        diagnostics = diagnose_motions(A, frames.axes, sv)
    if check_conventions:
        hint = conventions.check_conventions(G, C, setup, planar)
        if hint is not None:
            extra["convention_hint"] = hint
            warnings.warn(str(hint), UserWarning, stacklevel=3)
    rot, trans = _angle_length(_core.dqmul(_core.dqconj(y), station_estimates_of_y(G, C, x, setup)))
    return HandEyeResult(
        X=_core.dqtomat(x),
        Y=_core.dqtomat(y),
        setup=setup,
        method=method,
        X_frame=frames.X,
        Y_frame=frames.Y,
        pairs=idx,
        singular_values=sv,
        residual_rotation_deg=rot,
        residual_translation=trans,
        diagnostics=diagnostics,
        repairs=InputRepairs(repairs_g, repairs_c),
        **extra,
    )
