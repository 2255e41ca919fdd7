"""Hand-eye calibration entry points: :func:`solve_axxb` and :func:`calibrate`."""

from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import _core
from .._threads import with_single_threaded_blas
from .._validation import UNIT_TOL
from ..errors import DualQuatError, ShapeError
from ._poses import as_pose_dqs, check_same_count
from .daniilidis import solve_daniilidis
from .diagnostics import check_motions, diagnose_motions
from .pairs import MAX_PAIRS, SETUPS, motions, select_pairs
from .refine import LOSSES, NoiseLevels, mahalanobis, pose_residuals, refine
from .result import HandEyeResult, Sigma
from .robust import CHI2_6_REJECT, inliers_from_residuals, robust_start, screw_consistency

__all__ = ["METHODS", "calibrate", "solve_axxb"]

Array = NDArray[np.float64]
AxxbSolver = Callable[[Array, Array], tuple[Array, Array | None]]
AxybSolver = Callable[[Array, Array], tuple[Array, Array]]


def _daniilidis(A: Array, B: Array) -> tuple[Array, Array | None]:
    solution = solve_daniilidis(A, B)
    return solution.X, solution.singular_values


def _axxb(module: str, name: str) -> AxxbSolver:
    """A classic AX = XB solver ``solve_<name>(A, B) -> x``, imported when first used."""

    def solver(A: Array, B: Array) -> tuple[Array, Array | None]:
        fn = getattr(import_module(f".{module}", __package__), f"solve_{name}")
        return fn(A, B), None

    return solver


def _axyb(module: str, name: str) -> AxybSolver:
    """A robot-world / hand-eye solver ``solve_<name>(A, B) -> (x, y)`` with A_i X = Y B_i."""

    def solver(A: Array, B: Array) -> tuple[Array, Array]:
        fn = getattr(import_module(f".{module}", __package__), f"solve_{name}")
        x, y = fn(A, B)
        return x, y

    return solver


_AXXB_SOLVERS: dict[str, AxxbSolver] = {
    "daniilidis": _daniilidis,
    "tsai": _axxb("tsai", "tsai"),
    "park": _axxb("park", "park"),
    "horaud": _axxb("horaud", "horaud"),
    "andreff": _axxb("andreff", "andreff"),
}
_AXYB_SOLVERS: dict[str, AxybSolver] = {"shah": _axyb("shah", "shah"), "li": _axyb("li", "li")}

#: The solver names ``method=`` accepts: "auto" (screening, robust start, maximum-likelihood
#: refinement, covariance), the AX = XB closed forms, and the AX = YB closed forms.
METHODS = ("auto", *_AXXB_SOLVERS, *_AXYB_SOLVERS)

_FRAMES = {
    "eye-in-hand": ("T_gripper_camera", "T_base_target", "gripper"),
    "eye-to-hand": ("T_base_camera", "T_gripper_target", "base"),
}


def _check_method(method: str, allowed: tuple[str, ...]) -> None:
    if method not in allowed:
        raise DualQuatError(f"Expected `method` to be one of {', '.join(allowed)}, got {method!r}.")


def _angle_length(E: Array) -> tuple[Array, Array]:
    """Rotation angles (degrees) and translation lengths of ``(N, 8)`` unit dual quaternions."""
    q = E[:, :4]
    angle = 2 * np.arctan2(np.linalg.norm(q[:, 1:], axis=1), np.abs(q[:, 0]))
    return np.degrees(angle), np.linalg.norm(_core.dqtrans(E), axis=1)


def mean_pose(dqs: Array) -> Array:
    """The mean of ``(N, 8)`` rigid transforms: chordal mean rotation, mean translation.

    The rotation is the unit eigenvector of the largest eigenvalue of ``Σ q qᵀ``
    (blind to the signs of the q), the translation the arithmetic mean.
    """
    q = dqs[:, :4]
    _, vecs = np.linalg.eigh(q.T @ q)
    mean_q = vecs[:, -1] * np.sign(vecs[0, -1] or 1.0)
    t = _core.dqtrans(dqs).mean(axis=0)
    return _core.dqfromrt(mean_q, t)


@with_single_threaded_blas
def solve_axxb(A: Any, B: Any, method: str = "daniilidis", tol: float = UNIT_TOL) -> HandEyeResult:
    """Solve ``A_i X = X B_i`` for the rigid transform X.

    Parameters
    ----------
    A, B : (N, 4, 4) array_like, (N, 8) array_like or DualQuaternion of shape (N,)
        Relative motions with ``A_i X = X B_i``; N >= 2 and at least two of them
        must rotate about non-parallel axes.
    method : {"daniilidis", "tsai", "park", "horaud", "andreff"}
        "daniilidis" is the seed's algorithm (Daniilidis 1999, see
        :mod:`dualquat.handeye.daniilidis`); the others are the classic closed forms
        of Tsai and Lenz (1989), Park and Martin (1994), Horaud and Dornaika (1995) and
        Andreff, Horaud and Espiau (1999), each in its own module.
    tol : float
        Tolerance for accepting the inputs as rigid transforms.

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
    _check_method(method, tuple(_AXXB_SOLVERS))
    solver = _AXXB_SOLVERS[method]
    Aq = as_pose_dqs(A, "A", tol)
    Bq = as_pose_dqs(B, "B", tol)
    check_same_count(Aq, Bq, "A", "B")
    if len(Aq) < 2:
        raise ShapeError(f"AX = XB needs at least 2 motions with non-parallel rotation axes, got {len(Aq)}.")
    check_motions(Aq, "A")
    x, sv = solver(Aq, Bq)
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
    )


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
    tol: float = UNIT_TOL,
    progress: Callable[[str, float], None] | None = None,
    time_offset: float | str | None = None,
) -> HandEyeResult:
    """Hand-eye calibration from absolute poses of the robot and of the calibration target.

    Parameters
    ----------
    T_base_gripper : (N, 4, 4) array_like or DualQuaternion of shape (N,)
        The gripper (flange, tool) pose in the robot base frame at each station.
    T_camera_target : (N, 4, 4) array_like or DualQuaternion of shape (N,)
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
        (:mod:`dualquat.handeye.robust`), maximum-likelihood refinement of X and Y
        over the inlier poses with the noise of both sides estimated from the data
        (:mod:`dualquat.handeye.refine`), and the covariance of the answer.  The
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
        Tolerance for accepting the inputs as rigid transforms.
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

    Returns
    -------
    HandEyeResult
        X and Y (4 x 4, in the inputs' length unit), the pairs used, the singular
        values, per-pose residuals and motion diagnostics.

    Raises
    ------
    DegenerateMotionError
        If the motions cannot determine X.
    ShapeError, NonFiniteError, NotRotationError, DualQuatError
        For mismatched counts, fewer than 3 poses, NaN / inf, non-rigid matrices,
        or an unknown setup, method or pair strategy.
    """
    if time_offset is not None:
        from .streams import calibrate_streams

        result, _ = calibrate_streams(
            T_base_gripper,
            T_camera_target,
            setup,
            time_offset=time_offset,
            method=method,
            pairs=pairs,
            max_pairs=max_pairs,
            noise=noise,
            loss=loss,
            seed=seed,
            tol=tol,
            progress=progress,
        )
        return result
    if setup not in SETUPS:
        raise DualQuatError(f"Expected `setup` to be 'eye-in-hand' or 'eye-to-hand', got {setup!r}.")
    _check_method(method, METHODS)
    if loss not in LOSSES:
        raise DualQuatError(f"Expected `loss` to be one of {', '.join(LOSSES)}, got {loss!r}.")
    if method != "auto" and (noise is not None or loss != "linear"):
        raise DualQuatError(f"`noise` and `loss` apply to method='auto' only, not to the closed form {method!r}.")
    G = as_pose_dqs(T_base_gripper, "T_base_gripper", tol)
    C = as_pose_dqs(T_camera_target, "T_camera_target", tol)
    check_same_count(G, C, "T_base_gripper", "T_camera_target")
    if len(G) < 3:
        raise ShapeError(f"Hand-eye calibration needs at least 3 poses (2 motions), got {len(G)}.")
    x_frame, y_frame, axis_frame = _FRAMES[setup]
    idx = select_pairs(len(G), pairs, max_pairs)
    A, B = motions(G, C, idx, setup)
    check_motions(A, axis_frame)
    extra: dict[str, Any] = {}
    sv: Array | None = None
    if method == "auto":
        x, y, sv, extra = _auto(G, C, setup, idx, noise=noise, loss=loss, seed=seed, progress=progress)
    elif method in _AXYB_SOLVERS:
        AA, BB = (G, _core.dqconj(C)) if setup == "eye-in-hand" else (G, C)
        first, second = _AXYB_SOLVERS[method](AA, BB)
        # eye-in-hand: G X = Y C⁻¹ with X, Y as named; eye-to-hand: G Y = X C, the roles swap.
        x, y = (first, second) if setup == "eye-in-hand" else (second, first)
    else:
        x, sv = _AXXB_SOLVERS[method](A, B)
        y = mean_pose(_station_estimates_of_y(G, C, x, setup))
    rot, trans = _angle_length(_core.dqmul(_core.dqconj(y), _station_estimates_of_y(G, C, x, setup)))
    return HandEyeResult(
        X=_core.dqtomat(x),
        Y=_core.dqtomat(y),
        setup=setup,
        method=method,
        X_frame=x_frame,
        Y_frame=y_frame,
        pairs=idx,
        singular_values=sv,
        residual_rotation_deg=rot,
        residual_translation=trans,
        diagnostics=diagnose_motions(A, axis_frame, sv),
        **extra,
    )


def _station_estimates_of_y(G: Array, C: Array, x: Array, setup: str) -> Array:
    """Each station's Y ``(N, 8)``: ``G_i X C_i`` (eye-in-hand) or ``G_i⁻¹ X C_i`` (eye-to-hand)."""
    if setup == "eye-in-hand":
        return _core.dqmul(_core.dqmul(G, x), C)
    return _core.dqmul(_core.dqmul(_core.dqconj(G), x), C)


def _rms_length(Cm: Array) -> float:
    """RMS camera-to-target distance of ``(N, 4, 4)`` camera poses (1 if all are zero)."""
    return float(np.sqrt(np.mean(np.einsum("ni,ni->n", Cm[:, :3, 3], Cm[:, :3, 3])))) or 1.0


#: Below this many poses the robust start is skipped (every pose is an inlier).
MIN_POSES_FOR_SAMPLING = 6


def _auto(
    G: Array,
    C: Array,
    setup: str,
    idx: NDArray[np.intp],
    *,
    noise: NoiseLevels | None,
    loss: str,
    seed: int | None,
    progress: Callable[[str, float], None] | None = None,
) -> tuple[Array, Array, Array | None, dict[str, Any]]:
    """Screening, robust start, maximum-likelihood refinement on the inliers, covariance."""
    n = len(G)
    consistency = screw_consistency(G, C, setup)
    if n >= MIN_POSES_FOR_SAMPLING:
        inliers = robust_start(G, C, setup, consistency, seed=seed, progress=progress).inliers
        if inliers.sum() < 3:
            inliers = np.ones(n, dtype=bool)
    else:
        inliers = np.ones(n, dtype=bool)
    Gm, Cm = _core.dqtomat(G), _core.dqtomat(C)
    sv: Array | None = None
    start: NoiseLevels | None = None
    rounds = 4
    X0: Array | None = None
    Y0: Array | None = None
    for k in range(rounds):
        if progress is not None:
            progress("refining", k / rounds)
        sel = np.flatnonzero(inliers)
        if X0 is None or Y0 is None:
            # The closed form on the inliers starts the first round; later rounds (the
            # inliers changed) start from the previous round's answer, which is better.
            pin = select_pairs(len(sel), "spread")
            Ain, Bin = motions(G[sel], C[sel], pin, setup)
            x0, sv = solve_daniilidis(Ain, Bin)
            X0 = _core.dqtomat(x0)
            Y0 = _core.dqtomat(mean_pose(_station_estimates_of_y(G[sel], C[sel], x0, setup)))
        ref = refine(Gm[sel], Cm[sel], setup, X0, Y0, noise=noise, noise_start=start, loss=loss)
        X0, Y0 = ref.X, ref.Y
        start = ref.noise
        # A pose is an outlier only if both the noise model (Mahalanobis norm) and the
        # model-free robust scale of the residuals reject it: with few poses the split of
        # the rotation noise between robot and camera is poorly determined, and the model
        # alone can be overconfident about a good pose.
        m = mahalanobis(ref.X, ref.Y, Gm, Cm, setup, ref.noise)
        r_all, _, _ = pose_residuals(ref.X, ref.Y, Gm, Cm, setup, jacobians=False)
        new = (m**2 < CHI2_6_REJECT) | inliers_from_residuals(r_all, _rms_length(Cm))
        if new.sum() < 3 or np.array_equal(new, inliers) or k == rounds - 1:
            break  # report the poses this answer was fitted on
        inliers = new
    if progress is not None:
        progress("refining", 1.0)
    cov = ref.covariance
    extra = {
        "inliers": inliers,
        "covariance": cov,
        "X_sigma": Sigma.from_covariance(cov[:6, :6]),
        "Y_sigma": Sigma.from_covariance(cov[6:, 6:]),
        "noise": ref.noise,
        "consistency": consistency,
    }
    return _core.mattodq(ref.X), _core.mattodq(ref.Y), sv, extra
