"""``plan_poses``: which candidate robot poses to record next, and how many are needed."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ... import _core
from ..._threads import with_single_threaded_blas
from ...errors import DegenerateMotionError, DualQuatError
from .._poses import as_pose_dqs, check_same_count
from ..api import calibrate
from ..model import NoiseLevels
from ..result import Sigma
from ..setups import check_setup
from ..simulation.poses import _check_noise
from ._checks import check_count, check_pair, check_transform
from .information import candidate_factors, predicted_camera_poses, recorded_information, x_covariance, x_sigma
from .select import CRITERIA, Criterion, additions, exchange, greedy, order
from .visibility import Visibility

__all__ = ["MAX_NEEDED", "REGULARISATION", "PosePlan", "plan_poses", "regularised"]

Array = NDArray[np.float64]

#: `needed` is looked for up to this many new poses by default.
MAX_NEEDED = 200
#: A singular prior (fewer than 3 recorded poses) is regularised by this fraction of an
#: average candidate's information (its diagonal), so that the first picks are defined;
#: it changes no reported sigma (those use the plain information).  Smaller values cost
#: accuracy in those first steps (the drops lose digits as 1/REGULARISATION²: about
#: 1e-8 relative at 1e-6, 1e-4 at 1e-8), larger ones bias the choice.
REGULARISATION = 1e-6


@dataclass(frozen=True, eq=False, repr=False)
class PosePlan:
    """The poses to record next, in order, and the predicted uncertainty of X after each.

    Attributes
    ----------
    indices : ndarray of int, shape (n,)
        Indices into the candidates, in the order to record them.
    T_base_gripper : ndarray, shape (n, 4, 4)
        Those candidates' robot poses.
    T_camera_target : ndarray, shape (n, 4, 4)
        The target poses the camera is predicted to measure there (from the guesses).
    X_sigma : tuple of Sigma, length n
        The predicted 1-sigma error of X (``sqrt(trace)`` of the rotation block in
        degrees and of the translation block in the poses' length unit, as
        :attr:`dualquat.handeye.HandEyeResult.X_sigma`) after the recorded poses and
        the first k + 1 planned ones; infinite while X is undetermined.
    X_covariance : ndarray, shape (n, 6, 6)
        The same as covariances of X's perturbation (rotation in radians, then
        translation).
    needed : int or None
        With a `tolerance`: the number of new poses, recorded in this order (and,
        beyond n, continued greedily from the candidates), after which both sigmas of
        X are within it; 0 if the recorded poses already are; None if `max_needed`
        poses do not reach it, or without a tolerance.
    recorded_sigma : Sigma or None
        The predicted sigma of X from the recorded poses alone (None without any).
    all_candidates_sigma : Sigma
        The predicted sigma of X with the recorded poses and every visible candidate:
        the floor these candidates allow.
    visible : ndarray of bool, shape (N,)
        The candidates that passed the visibility check (all without one).
    setup, criterion : str
    tolerance : (float, float) or None
        ``(rotation in degrees, translation in the poses' unit)``.
    noise : NoiseLevels
        The pose noise the prediction assumes (given, or estimated from the recorded poses).
    X_guess, Y_guess : ndarray, shape (4, 4)
        The X and Y the information was evaluated at.
    n_recorded : int
        How many recorded poses the prior rests on (the inliers, when they were calibrated).
    """

    indices: NDArray[np.intp]
    T_base_gripper: Array
    T_camera_target: Array
    X_sigma: tuple[Sigma, ...]
    X_covariance: Array
    needed: int | None
    recorded_sigma: Sigma | None
    all_candidates_sigma: Sigma
    visible: NDArray[np.bool_]
    setup: str
    criterion: str
    tolerance: tuple[float, float] | None
    noise: NoiseLevels
    X_guess: Array
    Y_guess: Array
    n_recorded: int

    def __post_init__(self) -> None:
        for name in ("indices", "T_base_gripper", "T_camera_target", "X_covariance", "visible", "X_guess", "Y_guess"):
            value = np.array(getattr(self, name))
            value.flags.writeable = False
            object.__setattr__(self, name, value)

    @property
    def n_candidates(self) -> int:
        """The number of candidates N."""
        return int(self.visible.size)

    def __repr__(self) -> str:
        last = self.X_sigma[-1]
        return (
            f"PosePlan(setup={self.setup!r}, criterion={self.criterion!r}, indices={self.indices.tolist()}, "
            f"X_sigma[-1]=({last.rotation_deg:.3g} deg, {last.translation:.3g}), needed={self.needed}, "
            f"candidates={self.n_candidates} ({int(self.visible.sum())} visible), recorded={self.n_recorded})"
        )


def _check_tolerance(value: Any) -> tuple[float, float] | None:
    if value is None:
        return None
    return check_pair(value, "tolerance", positive=True, what="rotation in degrees, translation in the poses' unit")


def _poses(value: Any, name: str) -> Array:
    return np.asarray(_core.dqtomat(as_pose_dqs(value, name)), dtype=np.float64)


def _recorded(value: Any) -> tuple[Array, Array]:
    try:
        robot, camera = value
    except (TypeError, ValueError):
        raise DualQuatError(
            "Expected `recorded` to be a pair (T_base_gripper, T_camera_target) of the poses already recorded, "
            f"got {type(value).__name__}."
        ) from None
    G = _poses(robot, "recorded[0]")
    C = _poses(camera, "recorded[1]")
    check_same_count(G, C, "recorded[0]", "recorded[1]")
    return G, C


def _meets(sigma: Sigma, tolerance: tuple[float, float]) -> bool:
    return sigma.rotation_deg <= tolerance[0] and sigma.translation <= tolerance[1]


def _not_visible_message(visibility: Visibility, C: Array, n: int) -> str:
    fails = visibility.failures(C)
    counts = ", ".join(f"{int(mask.sum())} {reason}" for reason, mask in fails.items() if mask.any())
    seen = int(visibility.visible(C).sum())
    return (
        f"Only {seen} of {len(C)} candidates see the whole board ({counts}), but n = {n} poses were asked for: "
        "check the guesses, the board size and face, the intrinsics and the limits, or give more candidates."
    )


@with_single_threaded_blas
def plan_poses(
    candidates: Any,
    setup: str,
    n: int,
    X_guess: Any = None,
    Y_guess: Any = None,
    *,
    robot_noise: Any = None,
    camera_noise: Any = None,
    noise: NoiseLevels | None = None,
    recorded: Any = None,
    criterion: str = "A",
    tolerance: Any = None,
    visibility: Visibility | None = None,
    max_needed: int = MAX_NEEDED,
) -> PosePlan:
    """Choose the next `n` robot poses to record, the ones that shrink the predicted uncertainty of X most.

    Parameters
    ----------
    candidates : (N, 4, 4) array_like or DualQuaternion of shape (N,)
        Robot poses ``T_base_gripper`` the robot can reach (any number), in the length
        unit of the guesses (see :mod:`dualquat.handeye.planning.candidates`).
    setup : {"eye-in-hand", "eye-to-hand"}
        As for :func:`dualquat.handeye.calibrate`: eye-in-hand ``X = T_gripper_camera``,
        ``Y = T_base_target``; eye-to-hand ``X = T_base_camera``, ``Y = T_gripper_target``.
    n : int
        How many poses to plan (1 to the number of visible candidates).
    X_guess, Y_guess : array_like, shape (4, 4), optional
        Rough X and Y (a CAD value, a first calibration); the plan depends little on
        them (see Notes).  Either may be None when at least 3 `recorded` poses are
        given: then it is their calibration's.
    robot_noise, camera_noise : (float, float), optional
        ``(rotation sigma in radians, translation sigma in the poses' length unit)``
        per axis of each robot and camera pose, as :func:`dualquat.handeye.simulate`
        takes them (what :meth:`~dualquat.handeye.model.NoiseLevels.from_sides` keeps
        of them matters).  Give both, or neither: then they are estimated from the
        recorded poses (``calibrate(..., method="auto").noise``).
    noise : NoiseLevels, optional
        The noise levels as :func:`dualquat.handeye.calibrate` takes and reports them
        (e.g. an earlier calibration's ``result.noise``), instead of `robot_noise` and
        `camera_noise`.
    recorded : (T_base_gripper, T_camera_target), optional
        The poses already recorded, each ``(K, 4, 4)``: their information is the
        prior.  When the noise or a guess is missing they are calibrated
        (``method="auto"``, at least 3 poses) and the prior rests on the inliers;
        otherwise every recorded pose counts (pass the inliers).
    criterion : {"A", "D"}, default "A"
        ``"A"``: minimise the sum of X's rotation and translation variances, each
        divided by the square of its `tolerance` (without one: by its value with every
        visible candidate, so that both count by their relative improvement).
        ``"D"``: minimise the determinant of X's covariance (unit-free).
    tolerance : (float, float), optional
        ``(rotation in degrees, translation in the poses' length unit)`` wanted for
        X's 1-sigma; it scales the A criterion and defines `needed`.
    visibility : Visibility, optional
        Candidates count only where the camera sees the whole board (at the camera
        pose the guesses predict); see :mod:`dualquat.handeye.planning.visibility`.
    max_needed : int, default 200
        How far (new poses) to look for `needed`.

    Returns
    -------
    PosePlan
        ``indices`` (into `candidates`, in the order to record), ``X_sigma`` after
        each, ``needed``, and what the plan assumed.

    Raises
    ------
    DualQuatError
        Bad arguments; noise neither given nor estimable (fewer than 3 recorded poses);
        fewer than `n` visible candidates (the message counts the reasons).
    DegenerateMotionError
        If even every candidate and recorded pose together leave X undetermined.
    ShapeError, NonFiniteError, NotRotationError
        For poses that are not rigid transforms.

    Notes
    -----
    **Method.**  The predicted information of a candidate is that of the calibration's
    noise model (:mod:`dualquat.handeye.refine`) at the camera pose the guesses
    predict; its X block inverted (Y a nuisance) is the predicted covariance of X
    (:mod:`.information`).  The design is chosen by greedy selection with rank-6
    updates, improved by exchange until no single swap helps (:mod:`.select`), and
    ordered so that every prefix is the best next step.  Calibrate the recorded poses
    with ``calibrate(..., method="auto")``: the prediction is its covariance.

    **Guesses.**  The information depends on X and Y through the lever arms and the
    predicted camera poses, and only weakly: on the simulator's scenes (8 poses of
    1,000 candidates, 100 scenes per setup, ``benchmarks/handeye_planning.py``) the
    poses chosen with X and Y each 10 degrees and 5 cm off have a true predicted sigma
    within 1.3 % of the plan made with the truth in every scene, and within 1.8 % at
    every level up to 45 degrees and 25 cm; their calibrated X errors (medians) are
    0.97x to 1.02x those of the true plan.  The visibility check predicts the view
    from the guesses, and that is sensitive: a rotation error θ moves the board by
    about ``f tan θ`` pixels; allow a margin, or plan from recorded poses.
    """
    check_setup(setup)
    n = check_count(n, "n", 1)
    if criterion not in CRITERIA:
        raise DualQuatError(f"Expected `criterion` to be one of {', '.join(CRITERIA)}, got {criterion!r}.")
    tol = _check_tolerance(tolerance)
    max_new = check_count(max_needed, "max_needed", 1)
    if visibility is not None and not isinstance(visibility, Visibility):
        raise DualQuatError(f"Expected `visibility` to be a Visibility or None, got {type(visibility).__name__}.")
    G_all = _poses(candidates, "candidates")
    noise = _given_noise(robot_noise, camera_noise, noise)
    G_rec, C_rec = _recorded(recorded) if recorded is not None else (np.zeros((0, 4, 4)), np.zeros((0, 4, 4)))
    X = None if X_guess is None else check_transform(X_guess, "X_guess")
    Y = None if Y_guess is None else check_transform(Y_guess, "Y_guess")
    if noise is None or X is None or Y is None:
        noise, X, Y, inliers = _from_recorded(recorded, len(G_rec), setup, noise, X, Y)
        G_rec, C_rec = G_rec[inliers], C_rec[inliers]
    if not (noise.translation > 0 and (noise.camera_rotation > 0 or noise.robot_rotation > 0)):
        raise DualQuatError(
            "The noise levels must have a positive translation sigma and a positive rotation sigma on at least "
            f"one side, got {noise}: noise-free poses would determine X exactly."
        )

    C_all = predicted_camera_poses(G_all, X, Y, setup)
    visible = np.ones(len(G_all), dtype=bool) if visibility is None else visibility.visible(C_all)
    if visibility is not None and visible.sum() < n:
        raise DualQuatError(_not_visible_message(visibility, C_all, n))
    if len(G_all) < n:
        raise DualQuatError(f"Expected `n` to be at most the number of candidates, {len(G_all)}, got {n}.")
    pool = np.flatnonzero(visible)
    A = candidate_factors(G_all[pool], X, Y, setup, noise)
    prior = recorded_information(G_rec, C_rec, X, Y, setup, noise)

    all_cov = x_covariance(prior + np.einsum("nia,nib->ab", A, A))
    if not np.all(np.isfinite(all_cov)):
        raise DegenerateMotionError(
            f"Even all {len(pool)} visible candidates together with the {len(G_rec)} recorded poses leave X "
            "undetermined: their rotations are nearly all about one axis (or none rotates). "
            "Give candidates that rotate about at least two different axes."
        )
    if tol is not None:
        weights = np.repeat([math.radians(tol[0]) ** -2, tol[1] ** -2], 3)
    else:
        weights = np.repeat([1.0 / np.trace(all_cov[:3, :3]), 1.0 / np.trace(all_cov[3:, 3:])], 3)
    crit = Criterion(criterion, weights)

    start_info = regularised(prior, A)
    design = greedy(A, n, start_info, crit)
    design = exchange(A, design, start_info, crit)
    chosen = order(A, design, start_info, crit)

    covariances, info = [], prior.copy()
    for i in chosen:
        info = info + A[i].T @ A[i]
        covariances.append(x_covariance(info))
    sigmas = tuple(x_sigma(c) for c in covariances)

    needed = None
    if tol is not None:
        needed = _needed(A, chosen, sigmas, prior, start_info, crit, tol, min(max_new, len(pool)), len(G_rec) > 0)

    indices = pool[np.asarray(chosen, dtype=np.intp)]
    return PosePlan(
        indices=indices,
        T_base_gripper=G_all[indices],
        T_camera_target=C_all[indices],
        X_sigma=sigmas,
        X_covariance=np.stack(covariances),
        needed=needed,
        recorded_sigma=x_sigma(x_covariance(prior)) if len(G_rec) else None,
        all_candidates_sigma=x_sigma(all_cov),
        visible=visible,
        setup=setup,
        criterion=criterion,
        tolerance=tol,
        noise=noise,
        X_guess=X,
        Y_guess=Y,
        n_recorded=len(G_rec),
    )


def _given_noise(robot_noise: Any, camera_noise: Any, noise: NoiseLevels | None) -> NoiseLevels | None:
    """The noise levels the caller gave, checked (None if none)."""
    if (robot_noise is None) != (camera_noise is None):
        raise DualQuatError("Give both `robot_noise` and `camera_noise`, or neither (estimated from `recorded`).")
    if noise is not None and robot_noise is not None:
        raise DualQuatError("Give the noise either as `noise` or as `robot_noise` and `camera_noise`, not both.")
    if noise is not None and not isinstance(noise, NoiseLevels):
        raise DualQuatError(f"Expected `noise` to be a NoiseLevels or None, got {type(noise).__name__}.")
    if robot_noise is None:
        return noise
    length = "the poses' length unit"
    return NoiseLevels.from_sides(
        _check_noise(robot_noise, "robot_noise", length), _check_noise(camera_noise, "camera_noise", length)
    )


def _from_recorded(
    recorded: Any, count: int, setup: str, noise: NoiseLevels | None, X: Array | None, Y: Array | None
) -> tuple[NoiseLevels, Array, Array, NDArray[np.bool_]]:
    """What is missing of the noise, X and Y, from a calibration of the recorded poses; and its inliers."""
    if count < 3:
        missing = "the noise levels" if noise is None else "X_guess and Y_guess"
        raise DualQuatError(f"Give {missing}, or at least 3 `recorded` poses to take them from (got {count} recorded).")
    robot, camera = recorded  # as given: calibrate converts them itself
    result = calibrate(robot, camera, setup, method="auto")
    assert result.noise is not None and result.Y is not None
    return (
        result.noise if noise is None else noise,
        result.X if X is None else X,
        result.Y if Y is None else Y,
        result.inliers,
    )


def _needed(
    A: Array,
    chosen: list[int],
    sigmas: tuple[Sigma, ...],
    prior: Array,
    start_info: Array,
    crit: Criterion,
    tolerance: tuple[float, float],
    limit: int,
    any_recorded: bool,
) -> int | None:
    """New poses needed for `tolerance`: 0 if the recorded ones suffice, else within the plan, else beyond it."""
    if any_recorded and _meets(x_sigma(x_covariance(prior)), tolerance):
        return 0
    for k, s in enumerate(sigmas[:limit], start=1):
        if _meets(s, tolerance):
            return k
    if len(chosen) >= limit:
        return None
    return _continue_until(A, chosen, prior, start_info, crit, tolerance, limit)


def regularised(prior: Array, A: Array) -> Array:
    """`prior` ``(12, 12)``, plus :data:`REGULARISATION` times the mean diagonal of ``AᵢᵀAᵢ`` if it is singular."""
    if np.all(np.isfinite(x_covariance(prior))):
        return prior
    return prior + REGULARISATION * np.diag(np.einsum("nia,nia->a", A, A) / len(A))


def _continue_until(
    A: Array,
    chosen: list[int],
    prior: Array,
    start_info: Array,
    crit: Criterion,
    tolerance: tuple[float, float],
    limit: int,
) -> int | None:
    """Add candidates greedily after `chosen` until X's sigma meets `tolerance`: the count, or None at `limit`."""
    info = prior + np.einsum("nia,nib->ab", A[chosen], A[chosen])
    for count, i in enumerate(additions(A, start_info, crit, chosen), start=len(chosen) + 1):
        info = info + A[i].T @ A[i]
        if _meets(x_sigma(x_covariance(info)), tolerance):
            return count
        if count >= limit:
            break
    return None
