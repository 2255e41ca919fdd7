"""Hand-eye calibration from paired poses: the closed forms and the ``auto`` pipeline behind one call.

:func:`calibrate_paired` is :func:`dualquat.handeye.calibrate` for poses already paired
one to one (station i has one robot pose and one camera pose): it checks the inputs,
forms the motions, runs the chosen method (:mod:`.closed_form` or :mod:`.pipeline`) and
builds the :class:`~dualquat.handeye.result.HandEyeResult`.  The timestamped-stream
layer (:mod:`.streams`) calls it once the streams are paired.
"""

from __future__ import annotations

import math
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
from .closed_form.andreff_scaled import solve_andreff_scaled
from .diagnostics import check_motions, check_scale_motions, diagnose_motions
from .model import LOSSES, NoiseLevels, PoseCovariances, camera_distance
from .pairs import MAX_PAIRS, select_pairs
from .pipeline import AutoOptions, Stations, conventions, run_auto
from .result import HandEyeResult, InputRepairs
from .setups import FRAMES, check_setup, mean_pose, motions, scaled_translations, station_estimates_of_y

__all__ = ["METHODS", "calibrate_paired", "check_camera_scale", "check_method", "solve_axxb"]

Array = NDArray[np.float64]

#: The solver names ``method=`` accepts: "auto" (screening, robust start, maximum-likelihood
#: refinement, covariance), the AX = XB closed forms, and the AX = YB closed forms.
METHODS = ("auto", *AXXB_SOLVERS, *AXYB_SOLVERS)


def check_method(method: str, allowed: tuple[str, ...] = METHODS) -> None:
    """Raise :class:`DualQuatError` unless `method` is one of `allowed`."""
    if method not in allowed:
        raise DualQuatError(f"Expected `method` to be one of {', '.join(allowed)}, got {method!r}.")


def check_camera_scale(value: Any, name: str = "camera_scale") -> float | str | None:
    """A user's camera scale: None (metric), ``"estimate"``, or a positive finite factor (as a float).

    Raises :class:`DualQuatError` for anything else, naming the argument.
    """
    if value is None or value == "estimate":
        return value
    number = math.nan
    if not isinstance(value, bool | str):
        try:
            number = float(value)
        except (TypeError, ValueError):
            pass
    if not (math.isfinite(number) and number > 0):
        raise DualQuatError(
            f"Expected `{name}` to be 'estimate', a positive finite factor (t_camera_metric = factor * "
            f"t_camera_file) or None, got {value!r}."
        )
    return number


def _estimated_scale(A: Array, B: Array) -> float:
    """The camera scale of the scaled linear closed form on the motions; positive, else :class:`DualQuatError`."""
    scale = solve_andreff_scaled(A, B).scale
    if not (math.isfinite(scale) and scale > 0):
        raise DualQuatError(
            f"The camera scale comes out as {scale:.3g}, not positive: the camera poses are not a scaled copy of "
            "what the robot poses predict. Check the setup (eye-in-hand or eye-to-hand) and whether a file stores "
            "inverse transforms."
        )
    return scale


def _angle_length(E: Array) -> tuple[Array, Array]:
    """Rotation angles (degrees) and translation lengths of ``(N, 8)`` unit dual quaternions."""
    q = E[:, :4]
    angle = 2 * np.arctan2(np.linalg.norm(q[:, 1:], axis=1), np.abs(q[:, 0]))
    return np.degrees(angle), np.linalg.norm(_core.dqtrans(E), axis=1)


@with_single_threaded_blas
def solve_axxb(
    A: Any, B: Any, method: str = "daniilidis", tol: float = INPUT_TOL, scale: float | str | None = None
) -> HandEyeResult:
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
    scale : "estimate", float or None
        B's translations known up to a factor s (``t_metric = s t_B``): ``"estimate"``
        finds s by the scaled linear closed form
        (:func:`~dualquat.handeye.closed_form.andreff_scaled.solve_andreff_scaled`) and
        solves X with `method` on B's translations multiplied by it; a number is a
        known s; None (the default): B is in A's unit.

    Returns
    -------
    HandEyeResult
        ``X`` (4 x 4), ``Y = None``; residuals per motion (in A's unit); with `scale`,
        ``camera_scale`` (and ``camera_scale_sigma = 0.0`` for a given one).

    Raises
    ------
    DegenerateMotionError
        If the motions cannot determine X (no rotation, or all rotations about one
        axis), or, with ``scale="estimate"``, B's motions cannot determine s (they all
        rotate about one common point).
    ShapeError, NonFiniteError, NotRotationError
        For mismatched counts, NaN / inf, or matrices that are not rigid transforms.
    DualQuatError
        For a `scale` that is not "estimate", a positive number or None, or an
        estimated scale that is not positive (data that are no scaled AX = XB).
    """
    check_method(method, tuple(AXXB_SOLVERS))
    scale_option = check_camera_scale(scale, "scale")
    Aq, repairs_a = checked_pose_dqs(A, "A", tol)
    Bq, repairs_b = checked_pose_dqs(B, "B", tol)
    check_same_count(Aq, Bq, "A", "B")
    if len(Aq) < 2:
        raise ShapeError(f"AX = XB needs at least 2 motions with non-parallel rotation axes, got {len(Aq)}.")
    check_motions(Aq, "A", suggest_planar=False)
    scale_fields: dict[str, Any] = {}
    if scale_option == "estimate":
        check_scale_motions(Bq)
        factor = _estimated_scale(Aq, Bq)
        Bq = scaled_translations(Bq, factor)
        scale_fields = {"camera_scale": factor}
    elif isinstance(scale_option, float):
        Bq = scaled_translations(Bq, scale_option)
        scale_fields = {"camera_scale": scale_option, "camera_scale_sigma": 0.0}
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
        **scale_fields,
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
    camera_scale: float | str | None = None,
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
    scale_option = check_camera_scale(camera_scale)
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
    if planar and scale_option == "estimate":
        raise DualQuatError(
            "camera_scale='estimate' cannot be combined with planar=True: motions about one axis leave X's "
            "translation along it free, and with it the camera scale; give the scale (camera_scale=VALUE)."
        )
    G, repairs_g = checked_pose_dqs(T_base_gripper, "T_base_gripper", tol)
    C, repairs_c = checked_pose_dqs(T_camera_target, "T_camera_target", tol)
    check_same_count(G, C, "T_base_gripper", "T_camera_target")
    if len(G) < 3:
        raise ShapeError(f"Hand-eye calibration needs at least 3 poses (2 motions), got {len(G)}.")
    covariances = PoseCovariances.checked(camera_covariance, robot_covariance, len(G)) if given_covariances else None
    estimate = scale_option == "estimate"
    extra: dict[str, Any] = {}
    if isinstance(scale_option, float):  # a known factor: the camera poses made metric once
        C = scaled_translations(C, scale_option)
        extra = {"camera_scale": scale_option, "camera_scale_sigma": 0.0}
        if covariances is not None and covariances.camera is not None:  # given in the camera file's unit
            d = np.array([1.0, 1.0, 1.0, scale_option, scale_option, scale_option])
            covariances = PoseCovariances(covariances.camera * d[:, None] * d[None, :], covariances.robot)
    frames = FRAMES[setup]
    idx = select_pairs(len(G), pairs, max_pairs)
    A, B = motions(G, C, idx, setup)
    check_motions(A, frames.axes, B, planar=planar)
    if estimate:
        check_scale_motions(B, camera_distance(_core.dqtomat(C)))
    sv: Array | None = None
    scale_warnings: tuple[str, ...] = ()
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
            estimate_scale=estimate,
            check_scale=scale_option is None,
        )
        outcome = run_auto(Stations(G, C, setup, idx, A, B), options)
        ref = outcome.fit.refinement
        x, y, sv = _core.mattodq(ref.X), _core.mattodq(ref.Y), outcome.start.singular_values
        extra.update(
            inliers=outcome.fit.inliers,
            covariance=outcome.uncertainty.covariance,
            X_sigma=outcome.uncertainty.X_sigma,
            Y_sigma=outcome.uncertainty.Y_sigma,
            noise=ref.noise,
            consistency=outcome.consistency,
            warnings=(*outcome.fit.warnings, *outcome.uncertainty.warnings),
            undetermined=outcome.start.undetermined,
            noise_model=ref.model,
        )
        scale_warnings = outcome.scale.warnings
        if estimate:
            assert ref.scale is not None
            C = scaled_translations(C, ref.scale)
            extra.update(camera_scale=ref.scale, camera_scale_sigma=outcome.uncertainty.scale_sigma)
        diagnostics = outcome.diagnostics
    else:
        if estimate:  # the scale of the linear closed form, then the method on the rescaled camera poses
            factor = _estimated_scale(A, B)
            C, B = scaled_translations(C, factor), scaled_translations(B, factor)
            extra = {"camera_scale": factor}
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
            if any(fix.robot_scale != 1 for fix in hint.fixes):
                scale_warnings = ()  # the hint names the unit mismatch (and its fix) already
    if scale_warnings:
        extra["warnings"] = (*extra.get("warnings", ()), *scale_warnings)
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
