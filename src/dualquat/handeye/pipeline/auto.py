"""``method="auto"``: the calibration pipeline as explicit stages, run in sequence by :func:`run_auto`.

1. :func:`screen`: screw-invariant consistency of every pose (:mod:`.screening`);
2. :func:`start`: the inliers of a robust start by least median of squares over
   minimal sets (:mod:`.robust_start`), and the seed's closed form (Daniilidis) on them;
3. :func:`refine_inliers`: maximum-likelihood refinement of X and Y with the noise of
   both sides estimated (:mod:`dualquat.handeye.model`), alternating with the outlier
   decision by leave-one-out tests at a family-wise level (:mod:`.outliers`) until the
   inliers no longer change; then :func:`select_noise_model`: a richer noise model
   where the data support it;
4. :func:`uncertainty`: the covariance of X and Y and their 1-sigma errors (and of the
   camera scale, when it is estimated);
5. :func:`camera_scale`: a camera scale too poorly determined to trust, or, for metric
   camera poses, whether they look scaled (:mod:`.scale_check`);
6. :func:`diagnose`: what the motions determine well and what they do not.

Each stage takes what the stages before it produced and returns a small frozen record;
a new stage (or a changed one) is one function here and its record.

With ``AutoOptions(estimate_scale=True)`` (camera translations known up to a factor s,
``t_camera_metric = s t_camera_file``) every stage works with s as an unknown: the
screening scales the camera's screw pitches, the minimal sets and the start use the
scaled linear closed form (:mod:`~dualquat.handeye.closed_form.andreff_scaled`), the
refinement and the outlier tests have 13 unknowns, and the noise's translation level is
in the camera file's unit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ... import _core
from ...errors import DualQuatError
from ..closed_form.andreff_scaled import solve_andreff_scaled
from ..closed_form.daniilidis import solve_daniilidis
from ..closed_form.planar import solve_planar
from ..diagnostics import MotionDiagnostics, diagnose_motions
from ..model import (
    ComponentModel,
    NoiseLevels,
    PoseCovariances,
    Refinement,
    camera_distance,
    free_basis,
    pose_residuals,
    refine,
)
from ..model.components import (
    DEFAULT_COMPONENTS,
    component_factors,
    estimate_components,
    gain_of_last_component,
    restricted_value,
    whitener,
)
from ..model.noise import MAX_POSES_FOR_NOISE
from ..model.refine import component_floor
from ..pairs import evenly_spaced, select_pairs
from ..result import Sigma
from ..setups import FRAMES, mean_pose, motions, scaled_translations, station_estimates_of_y
from .outliers import outlier_scores
from .robust_start import robust_start
from .scale_check import SCREEN_LOG_LR, ScaleCheck, check_camera_scale, scale_warning, score_log_likelihood_ratio
from .screening import screw_consistency

__all__ = [
    "GROSS_FACTOR",
    "MAX_ROUNDS",
    "MIN_INLIERS",
    "MIN_POSES_FOR_SAMPLING",
    "POORLY_DETERMINED",
    "POORLY_DETERMINED_SCALE",
    "SUSPECT",
    "AutoOptions",
    "AutoOutcome",
    "Fit",
    "ScaleFinding",
    "Start",
    "Stations",
    "Uncertainty",
    "diagnose",
    "refine_inliers",
    "run_auto",
    "screen",
    "start",
    "uncertainty",
]

Array = NDArray[np.float64]
Progress = Callable[[str, float], None]

#: Below this many poses the robust start is skipped (every pose is an inlier).
MIN_POSES_FOR_SAMPLING = 6
#: Rounds of refinement and outlier decision at most (and at most N + 2).
MAX_ROUNDS = 12
#: The inliers never fall below this many (nor below half of the poses).
MIN_INLIERS = 4
#: Rejected inliers beyond this many times the threshold are gross errors and leave together.
GROSS_FACTOR = 4.0
#: An inlier whose approximate score exceeds this is tested exactly (refitted without it).
SUSPECT = 0.25
#: A direction of X is poorly determined when its 1-sigma is this many times that across it.
POORLY_DETERMINED = 5.0
#: An estimated camera scale whose relative 1-sigma exceeds this is poorly determined (a warning).
POORLY_DETERMINED_SCALE = 0.1


@dataclass(frozen=True, eq=False)
class Stations:
    """The data every stage sees: the paired poses of the N stations and the motions between them.

    Attributes
    ----------
    G, C : ndarray, shape (N, 8)
        Unit dual quaternions of ``T_base_gripper`` and ``T_camera_target``.
    setup : str
    pairs : ndarray of int, shape (M, 2)
        The station pairs (i, j) of the motions.
    A, B : ndarray, shape (M, 8)
        The motions ``A_k X = X B_k`` of those pairs.
    """

    G: Array
    C: Array
    setup: str
    pairs: NDArray[np.intp]
    A: Array
    B: Array

    @property
    def Gm(self) -> Array:
        """``T_base_gripper`` as ``(N, 4, 4)`` matrices."""
        return np.asarray(_core.dqtomat(self.G))

    @property
    def Cm(self) -> Array:
        """``T_camera_target`` as ``(N, 4, 4)`` matrices."""
        return np.asarray(_core.dqtomat(self.C))

    def __len__(self) -> int:
        return len(self.G)


@dataclass(frozen=True)
class AutoOptions:
    """The user's choices for the pipeline (see :func:`dualquat.handeye.calibrate`)."""

    noise: NoiseLevels | None = None
    loss: str = "linear"
    seed: int | None = 0
    progress: Progress | None = None
    planar: bool = False
    fixed_z: float | None = None
    #: Per-pose covariances given by the user, and whether their scale is estimated ("estimate") or a factor.
    covariances: PoseCovariances | None = None
    covariance_scale: float | str = 1.0
    #: The camera's translations are known up to a factor, estimated with X and Y
    #: (then `noise`, if given, has its translation level in the camera file's unit).
    estimate_scale: bool = False
    #: For metric camera poses: check whether they look scaled (:mod:`.scale_check`).
    check_scale: bool = False

    def base_model(self) -> ComponentModel | None:
        """The noise model of the given covariances (None without them): what is given, what is estimated.

        The covariances of a side not given are the default model's components for it
        (camera: its rotation and the translation; robot: its rotation and the
        translation); with ``covariance_scale="estimate"`` the given ones are scaled by a
        factor estimated from the data, else multiplied by the factor given.
        """
        cov = self.covariances
        if cov is None:
            return None
        names: list[str] = []
        if cov.camera is None:
            names += ["camera rotation", "translation"]
        if cov.robot is None:
            names += ["robot rotation"] + ([] if "translation" in names else ["translation"])
        start = {"camera rotation": 1e-6, "translation": 1e-6, "robot rotation": 1e-7}
        if self.covariance_scale == "estimate":
            return ComponentModel(("given covariances", *names), np.array([1.0] + [start[n] for n in names]), cov)
        c = float(self.covariance_scale)
        scaled = PoseCovariances(
            None if cov.camera is None else c * cov.camera, None if cov.robot is None else c * cov.robot
        )
        return ComponentModel(tuple(names), np.array([start[n] for n in names]), scaled)


@dataclass(frozen=True, eq=False)
class Start:
    """Stage 2: the robust start's inliers and the closed form on them."""

    inliers: NDArray[np.bool_]
    X: Array  # (4, 4)
    Y: Array  # (4, 4)
    singular_values: Array | None  # (8,) of the Daniilidis system on the inliers (None for planar motions)
    agreeing: int  # poses that agree at the scale of the best quarter (the robust start's ``agreeing``)
    #: For motions about one axis: the axis (3,) in X's parent frame, along which X's translation is
    #: undetermined and held at ``fixed_z``; None otherwise.
    undetermined: Array | None = None
    scale: float | None = None  # the camera scale of the start (estimate_scale only)

    @property
    def fixed(self) -> Array | None:
        """The functional ``(1, 12)`` of ``(α, a, β, b)`` held by the refinement (X's translation along the axis)."""
        if self.undetermined is None:
            return None
        row = np.zeros((1, 12))
        row[0, 3:6] = self.undetermined
        return row


@dataclass(frozen=True, eq=False)
class Fit:
    """Stage 3: the refinement on the final inliers (the poses the answer rests on)."""

    refinement: Refinement
    inliers: NDArray[np.bool_]
    warnings: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class Uncertainty:
    """Stage 4: the covariance of ``(α, a, β, b)`` and the 1-sigma errors of X and Y."""

    covariance: Array  # (12, 12), or (13, 13) with the camera scale's log last
    X_sigma: Sigma
    Y_sigma: Sigma
    warnings: tuple[str, ...] = ()
    scale: float | None = None  # the estimated camera scale s
    scale_sigma: float | None = None  # its 1-sigma, ``s sqrt(Var(log s))``


@dataclass(frozen=True, eq=False)
class ScaleFinding:
    """Stage 5: what the calibration says about the camera scale, in words and as the check it ran."""

    warnings: tuple[str, ...] = ()
    check: ScaleCheck | None = None  # metric camera poses: the comparison with a scaled fit


@dataclass(frozen=True, eq=False)
class AutoOutcome:
    """What the pipeline hands back to :func:`dualquat.handeye.calibrate`."""

    consistency: Array
    start: Start
    fit: Fit
    uncertainty: Uncertainty
    diagnostics: MotionDiagnostics
    scale: ScaleFinding = ScaleFinding()


def screen(stations: Stations, scaled: bool = False) -> Array:
    """Stage 1: the screening score of every pose ``(N,)`` (about 1 for good poses)."""
    return screw_consistency(stations.G, stations.C, stations.setup, scaled=scaled)


def _closed_form_start(G: Array, C: Array, setup: str) -> tuple[Array, Array, Array]:
    """X, Y ``(4, 4)`` by the seed's closed form on the given poses, and its singular values."""
    pairs = select_pairs(len(G), "spread")
    x, sv = solve_daniilidis(*motions(G, C, pairs, setup))
    y = mean_pose(station_estimates_of_y(G, C, x, setup))
    return _core.dqtomat(x), _core.dqtomat(y), sv


def start(stations: Stations, consistency: Array, options: AutoOptions) -> Start:
    """Stage 2: inliers of the robust start (all poses below :data:`MIN_POSES_FOR_SAMPLING`), closed form on them."""
    n = len(stations)
    inliers = np.ones(n, dtype=bool)
    agreeing = n
    found = None
    if n >= MIN_POSES_FOR_SAMPLING:
        found = robust_start(
            stations.G,
            stations.C,
            stations.setup,
            consistency,
            seed=options.seed,
            progress=options.progress,
            planar=options.planar,
            scaled=options.estimate_scale,
        )
        agreeing = found.agreeing
        if found.inliers.sum() >= 3:
            inliers = found.inliers
    sel = np.flatnonzero(inliers)
    if options.planar:
        X, Y, axis = _planar_start(stations.G[sel], stations.C[sel], stations.setup, options.fixed_z or 0.0)
        return Start(inliers, X, Y, None, agreeing, axis)
    G, C = stations.G[sel], stations.C[sel]
    scale = None
    if options.estimate_scale:
        # The scaled linear closed form's scale, then the seed's closed form on the rescaled camera poses.
        scale = solve_andreff_scaled(*motions(G, C, select_pairs(len(G), "spread"), stations.setup)).scale
        if not (np.isfinite(scale) and scale > 0):
            if found is None or found.scale is None:
                raise DualQuatError(
                    f"The camera scale comes out as {scale:.3g}, not positive: the camera poses are not a scaled "
                    "copy of what the robot poses predict. Check the setup (eye-in-hand or eye-to-hand) and whether "
                    "a file stores inverse transforms."
                )
            scale = found.scale  # the robust start's own, positive by construction
        C = scaled_translations(C, scale)
    X, Y, sv = _closed_form_start(G, C, stations.setup)
    return Start(inliers, X, Y, sv, agreeing, scale=scale)


def _planar_start(G: Array, C: Array, setup: str, fixed_z: float) -> tuple[Array, Array, Array]:
    """X, Y ``(4, 4)`` by the planar closed form with X's translation along the axis at `fixed_z`, and the axis.

    Moving X along the axis u (in its parent frame) by z moves Y by z times ``R_G u``
    (eye-in-hand, in the base frame) or ``R_Gᵀ u`` (eye-to-hand, in the gripper frame),
    the same at every station for motions about one axis: so Y follows X exactly.
    """
    pairs = select_pairs(len(G), "spread")
    x, axis = solve_planar(*motions(G, C, pairs, setup))
    y = mean_pose(station_estimates_of_y(G, C, x, setup))
    X, Y = np.array(_core.dqtomat(x)), np.array(_core.dqtomat(y))
    R_G = np.asarray(_core.dqtomat(G))[:, :3, :3]
    follow = (R_G @ axis) if setup == "eye-in-hand" else np.einsum("nji,j->ni", R_G, axis)
    X[:3, 3] += fixed_z * axis
    Y[:3, 3] += fixed_z * follow.mean(axis=0)
    return X, Y, axis


def _enough(inliers: NDArray[np.bool_]) -> bool:
    """Whether the inliers can still carry the fit: at least :data:`MIN_INLIERS` and more than half of the poses."""
    return int(inliers.sum()) >= max(MIN_INLIERS, len(inliers) // 2 + 1)


def refine_inliers(stations: Stations, begin: Start, options: AutoOptions) -> Fit:
    """Stage 3: refinement on the inliers, and the outlier decision by leave-one-out tests, until both settle.

    Each round refines X, Y and the noise on the current inliers (from the previous
    round's answer) and scores every pose (:func:`.outliers.outlier_scores`: above 1
    is rejected at the family-wise level :data:`~.outliers.FAMILY_ALPHA`).  For a pose
    outside the fit the score is its exact leave-one-out test (the fit, noise included,
    never saw it); for a pose inside, it is the cheap deleted-residual approximation,
    whose noise the pose itself has inflated.  So, in this order, one step per round:

    1. excluded poses whose leave-one-out prediction accepts them come back;
    2. inliers beyond :data:`GROSS_FACTOR` times the threshold leave together;
    3. the inlier with the highest score, if above :data:`SUSPECT`, is refitted out of
       the fit and leaves if its exact leave-one-out test rejects it (one at a time, so
       that one outlier does not take good poses with it).

    It ends when no step applies.  The inliers never shrink to fewer than
    :data:`MIN_INLIERS` or half of the poses: where the tests would go further, the
    poses disagree, nothing more is dropped and the fit says so.
    """
    Gm, Cm, setup = stations.Gm, stations.Cm, stations.setup
    n = len(stations)
    warnings: list[str] = []
    X, Y = begin.X, begin.Y
    fits: dict[bytes, Refinement] = {}
    noise_start: list[NoiseLevels | None] = [None]

    base = options.base_model()

    def fit(inliers: NDArray[np.bool_]) -> Refinement:
        key = inliers.tobytes()
        if key not in fits:
            sel = np.flatnonzero(inliers)
            previous = fits[last[0]] if last else None
            start_X, start_Y = (previous.X, previous.Y) if previous is not None else (X, Y)
            start_scale = previous.scale if previous is not None else begin.scale
            model = None
            if base is not None:
                assert base.given is not None
                variances = model_start[0] if model_start[0] is not None else base.variances
                model = ComponentModel(base.names, variances, base.given.select(sel))
            fits[key] = refine(
                Gm[sel],
                Cm[sel],
                setup,
                start_X,
                start_Y,
                noise=options.noise,
                noise_start=noise_start[0],
                loss=options.loss,
                fixed=begin.fixed,
                model=model,
                scale=start_scale,
            )
            noise_start[0] = fits[key].noise
            fitted = fits[key].model
            if fitted is not None:
                model_start[0] = fitted.variances
        return fits[key]

    def scores(inliers: NDArray[np.bool_]) -> Array:
        ref = fit(inliers)
        white = None
        if ref.model is not None:
            white = whitener(ComponentModel(ref.model.names, ref.model.variances, options.covariances), Gm, Cm)
        return outlier_scores(
            ref.X,
            ref.Y,
            Gm,
            Cm,
            setup,
            ref.noise,
            inliers,
            noise_given=options.noise is not None or base is not None,
            basis=basis,
            white=white,
            scale=ref.scale,
        )

    model_start: list[Array | None] = [None]

    basis = free_basis(begin.fixed)
    last: list[bytes] = []
    inliers = begin.inliers
    no_majority = begin.agreeing < max(MIN_INLIERS, n // 2 + 1)
    if n >= MIN_POSES_FOR_SAMPLING and no_majority:
        warnings.append(
            f"the poses disagree: the largest set that agrees with one calibration holds only {begin.agreeing} "
            f"of {n} poses (no majority), so no pose can be called an outlier; the fit uses them all (check the "
            "setup, the frame conventions and the units of both files)"
        )
    if no_majority or not _enough(inliers):
        inliers = np.ones(n, dtype=bool)
    for k in range(MAX_ROUNDS):
        if options.progress is not None:
            options.progress("refining", k / MAX_ROUNDS)
        score = scores(inliers)
        last[:] = [inliers.tobytes()]
        if n < MIN_POSES_FOR_SAMPLING:
            break  # too few poses to tell an outlier from noise: all of them count
        readmit = ~inliers & (score <= 1.0)
        if readmit.any():
            inliers = inliers | readmit
            continue
        gross = inliers & (score > GROSS_FACTOR)
        worst = int(np.argmax(np.where(inliers, score, -np.inf)))
        if gross.any():
            trial = inliers & ~gross
        elif score[worst] > SUSPECT:
            trial = inliers.copy()
            trial[worst] = False
            if not scores(trial)[worst] > 1.0:
                break  # the most suspicious pose passes its exact test: the inliers have settled
        else:
            break
        if not _enough(trial):
            warnings.append(
                f"the poses disagree: the outlier test rejects {int((score > 1).sum())} of {n} poses, too many for "
                f"the rest to carry the fit; {int((~inliers).sum())} were left out (check the setup, the frame "
                "conventions and the units of both files)"
            )
            break
        inliers = trial
    else:
        inliers = np.frombuffer(last[0], dtype=bool).copy()
    if options.progress is not None:
        options.progress("refining", 1.0)
    return Fit(fit(inliers), inliers, tuple(warnings))


#: Richer noise models tried beside the default when the data give none (:func:`select_noise_model`).
CANDIDATE_MODELS: tuple[tuple[str, ...], ...] = (
    ("camera line of sight",),
    ("robot rotation about the base",),
    ("camera line of sight", "robot rotation about the base"),
)


def select_noise_model(stations: Stations, begin: Start, fit: Fit, options: AutoOptions) -> Fit:
    """Stage 3b: a richer noise model where the data support it, and the fit under it.

    Beside the default model (camera rotation, translation, robot rotation), the
    models of :data:`CANDIDATE_MODELS` add a camera translation component along the line
    of sight (PnP's depth) and a rotation of the robot about its base (errors at the
    first joints), or both (tried only where each alone does better than the default).
    Each is fitted by restricted maximum likelihood on the inliers'
    residuals at the default fit's X and Y, and the Bayesian information criterion
    ``-2 log L_REML + k log(6 n)`` (k the number of levels) picks one: a richer model
    is used only where the data support it.  A single component is fitted only where
    its score test (the second-order gain of the restricted likelihood from a level of
    0, :func:`~dualquat.handeye.model.components.gain_of_last_component`) reaches a
    quarter of its penalty; the comparison uses at most :data:`MAX_POSES_FOR_NOISE` poses,
    evenly spaced.  The chosen one is then refined on all inliers (X, Y and its levels
    together).  Not run when the noise or per-pose covariances are given.
    """
    if options.noise is not None or options.covariances is not None:
        return fit
    ref = fit.refinement
    sel = np.flatnonzero(fit.inliers)
    # The models are compared on one set of poses: at most MAX_POSES_FOR_NOISE, evenly spaced
    # (as the levels are estimated); the refinement under the chosen model then takes all.
    compared = sel[evenly_spaced(len(sel), MAX_POSES_FOR_NOISE)]
    G, C = stations.Gm[compared], stations.Cm[compared]
    r, J, Jg = pose_residuals(ref.X, ref.Y, G, C, stations.setup, scale=ref.scale)
    assert J is not None and Jg is not None
    basis = free_basis(begin.fixed)  # None with a camera scale (planar motions do not estimate one)
    if basis is not None:
        J = J @ basis
    penalty = float(np.log(6 * len(G)))
    length = camera_distance(C)
    var = ref.noise.variances()
    S0 = component_factors(DEFAULT_COMPONENTS, Jg, G, C)
    best_names: tuple[str, ...] = DEFAULT_COMPONENTS
    best_v = var
    best = default = restricted_value(r, J, S0, None, var) + 3 * penalty
    start = {"camera line of sight": var[1], "robot rotation about the base": 0.5 * (var[0] + var[2])}
    helped: set[str] = set()
    for extra in CANDIDATE_MODELS:
        if len(extra) > 1 and not helped.issuperset(extra):
            continue  # a combination only where each part helps on its own
        names = DEFAULT_COMPONENTS + extra
        v0 = np.concatenate([var, [start[e] for e in extra]])
        S = component_factors(names, Jg, G, C)
        # The score test first: a component whose second-order gain is far below its
        # penalty cannot win, and most candidates on data of the default model end here.
        if len(extra) == 1 and gain_of_last_component(r, J, S, var) < 0.25 * penalty:
            continue
        v, value = estimate_components(r, J, S, None, v0, component_floor(names, length), max_iter=20)
        if len(extra) == 1 and value + len(names) * penalty < default:
            helped.add(extra[0])
        if value + len(names) * penalty < best:
            best, best_names, best_v = value + len(names) * penalty, names, v
    if best_names == DEFAULT_COMPONENTS:
        return fit
    model = ComponentModel(best_names, best_v)
    G, C = stations.Gm[sel], stations.Cm[sel]
    refined = refine(
        G, C, stations.setup, ref.X, ref.Y, loss=options.loss, fixed=begin.fixed, model=model, scale=ref.scale
    )
    return Fit(refined, fit.inliers, fit.warnings)


def uncertainty(fit: Fit, stations: Stations, begin: Start, options: AutoOptions) -> Uncertainty:
    """Stage 4: the covariance of X and Y from the refinement's Fisher information, and what it leaves open.

    The warnings say, in words, which direction of X is poorly determined (its 1-sigma
    along it at least :data:`POORLY_DETERMINED` times that across it) and which motion
    would fix it; for motions about one axis, that X's translation along the axis is
    not determined at all and what it was held at.  With a camera scale, the covariance
    has ``log s`` last, and the scale's 1-sigma is s times its 1-sigma (the delta method).
    """
    cov = fit.refinement.covariance
    parent = FRAMES[stations.setup].axes
    R_X = fit.refinement.X[:3, :3]
    warnings = []
    if begin.undetermined is not None:
        u = ", ".join(f"{v:.3g}" for v in begin.undetermined)
        value = (
            "held at 0, as nothing else was known (give fixed_z= or --fixed-z with its known value)"
            if options.fixed_z is None
            else f"held at the value given, fixed_z = {options.fixed_z:g}"
        )
        warnings.append(
            f"every motion turns about one axis, ({u}) in the {parent} frame: X's translation along it is not "
            f"determined by the data and was {value}; the rest of X is determined"
        )
    for block, what, frame, to_parent in (
        (cov[3:6, 3:6], "translation along", parent, np.eye(3)),
        (cov[0:3, 0:3], "rotation about", "camera", R_X),
    ):
        values, vectors = np.linalg.eigh(0.5 * (block + block.T))
        values = np.maximum(values, 0.0)
        if values[2] <= 0 or values[2] < POORLY_DETERMINED**2 * max(values[1], 1e-300):
            continue
        direction = vectors[:, 2] * (1.0 if vectors[np.argmax(np.abs(vectors[:, 2])), 2] > 0 else -1.0)
        axis = to_parent @ direction  # the robot motion axis it needs to be crossed by, in the parent frame
        scale = np.degrees if what.startswith("rotation") else (lambda v: v)
        unit = " deg" if what.startswith("rotation") else ""
        warnings.append(
            f"X's {what} ({', '.join(f'{v:.2f}' for v in direction)}) in the {frame} frame is poorly determined: "
            f"1-sigma {scale(np.sqrt(values[2])):.3g}{unit} there against {scale(np.sqrt(values[1])):.3g}{unit} "
            f"across; add motions that rotate about an axis perpendicular to "
            f"({', '.join(f'{v:.2f}' for v in axis)}) in the {parent} frame, e.g. about its "
            f"{'xyz'[int(np.argmin(np.abs(axis)))]} axis"
        )
    X_sigma, Y_sigma = Sigma.from_covariance(cov[:6, :6]), Sigma.from_covariance(cov[6:12, 6:12])
    s = fit.refinement.scale
    if s is None:
        return Uncertainty(cov, X_sigma, Y_sigma, tuple(warnings))
    s_sigma = s * float(np.sqrt(max(cov[12, 12], 0.0)))
    return Uncertainty(cov, X_sigma, Y_sigma, tuple(warnings), s, s_sigma)


def camera_scale(stations: Stations, fit: Fit, unc: Uncertainty, options: AutoOptions) -> ScaleFinding:
    """Stage 5: a warning for an estimated scale the data leave poorly determined, or whether metric poses look scaled.

    An estimated scale whose relative 1-sigma exceeds :data:`POORLY_DETERMINED_SCALE`
    means camera translations too small for the noise.  For metric camera poses with
    ``check_scale``, the fit on the inliers is compared with a fit that has a camera
    scale (:func:`.scale_check.check_camera_scale`); an overwhelming likelihood ratio
    is a warning that names the factor (and a unit mismatch, if it looks like one).
    """
    if unc.scale is not None and unc.scale_sigma is not None:
        relative = unc.scale_sigma / unc.scale
        if not relative <= POORLY_DETERMINED_SCALE:
            return ScaleFinding(
                (
                    f"the camera scale is poorly determined: s = {unc.scale:.4g} ± {unc.scale_sigma:.2g} "
                    f"({100 * relative:.0f} % at 1 sigma): the camera's translations between stations are small "
                    "against the pose noise, and X's translation is uncertain with it. Move the camera's centre "
                    "further between stations (translate it, not only rotate it), or give the scale "
                    "(camera_scale=VALUE, command line: --camera-scale VALUE)",
                )
            )
        return ScaleFinding()
    if not options.check_scale or options.estimate_scale or options.planar or options.covariances is not None:
        return ScaleFinding()
    ref, sel = fit.refinement, np.flatnonzero(fit.inliers)
    # Under a richer noise model than the default the metric side is refitted with the default one (as the scaled).
    noise = ref.noise if ref.model is None else None
    G, C = stations.Gm[sel], stations.Cm[sel]
    if noise is not None and score_log_likelihood_ratio(G, C, stations.setup, ref.X, ref.Y, noise) < SCREEN_LOG_LR:
        return ScaleFinding()  # the score test: far from looking scaled, no refit needed
    check = check_camera_scale(G, C, stations.setup, ref.X, ref.Y, noise, noise_given=options.noise is not None)
    if check is None or not check.looks_scaled:
        return ScaleFinding((), check)
    return ScaleFinding((scale_warning(check),), check)


def diagnose(stations: Stations, begin: Start) -> MotionDiagnostics:
    """Stage 5: the motion diagnostics (axis spread, rotation range, conditioning) in words."""
    return diagnose_motions(stations.A, FRAMES[stations.setup].axes, begin.singular_values)


def run_auto(stations: Stations, options: AutoOptions) -> AutoOutcome:
    """The ``auto`` pipeline: screen -> robust start -> refine -> uncertainty -> camera scale -> diagnostics."""
    consistency = screen(stations, options.estimate_scale)
    begin = start(stations, consistency, options)
    fit = select_noise_model(stations, begin, refine_inliers(stations, begin, options), options)
    unc = uncertainty(fit, stations, begin, options)
    scale = camera_scale(stations, fit, unc, options)
    return AutoOutcome(consistency, begin, fit, unc, diagnose(stations, begin), scale)
