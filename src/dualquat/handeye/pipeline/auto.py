"""``method="auto"``: the calibration pipeline as explicit stages, run in sequence by :func:`run_auto`.

1. :func:`screen`: screw-invariant consistency of every pose (:mod:`.screening`);
2. :func:`start`: the inliers of a robust start by least median of squares over
   minimal sets (:mod:`.robust_start`), and the seed's closed form (Daniilidis) on them;
3. :func:`refine_inliers`: maximum-likelihood refinement of X and Y with the noise of
   both sides estimated (:mod:`dualquat.handeye.model`), alternating with the outlier
   decision (:mod:`.outliers`) until the inliers no longer change;
4. :func:`uncertainty`: the covariance of X and Y and their 1-sigma errors;
5. :func:`diagnose`: what the motions determine well and what they do not.

Each stage takes what the stages before it produced and returns a small frozen record;
a new stage (or a changed one) is one function here and its record.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ... import _core
from ..closed_form.daniilidis import solve_daniilidis
from ..diagnostics import MotionDiagnostics, diagnose_motions
from ..model import NoiseLevels, Refinement, camera_distance, mahalanobis, pose_residuals, refine
from ..pairs import select_pairs
from ..result import Sigma
from ..setups import FRAMES, mean_pose, motions, station_estimates_of_y
from .outliers import CHI2_6_REJECT, inliers_from_residuals
from .robust_start import robust_start
from .screening import screw_consistency

__all__ = [
    "MIN_POSES_FOR_SAMPLING",
    "REFINE_ROUNDS",
    "AutoOptions",
    "AutoOutcome",
    "Fit",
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
#: Rounds of refinement and outlier decision at most.
REFINE_ROUNDS = 4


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


@dataclass(frozen=True, eq=False)
class Start:
    """Stage 2: the robust start's inliers and the closed form on them."""

    inliers: NDArray[np.bool_]
    X: Array  # (4, 4)
    Y: Array  # (4, 4)
    singular_values: Array  # (8,) of the Daniilidis system on the inliers


@dataclass(frozen=True, eq=False)
class Fit:
    """Stage 3: the refinement on the final inliers (the poses the answer rests on)."""

    refinement: Refinement
    inliers: NDArray[np.bool_]


@dataclass(frozen=True, eq=False)
class Uncertainty:
    """Stage 4: the covariance of ``(α, a, β, b)`` and the 1-sigma errors of X and Y."""

    covariance: Array  # (12, 12)
    X_sigma: Sigma
    Y_sigma: Sigma


@dataclass(frozen=True, eq=False)
class AutoOutcome:
    """What the pipeline hands back to :func:`dualquat.handeye.calibrate`."""

    consistency: Array
    start: Start
    fit: Fit
    uncertainty: Uncertainty
    diagnostics: MotionDiagnostics


def screen(stations: Stations) -> Array:
    """Stage 1: the screening score of every pose ``(N,)`` (about 1 for good poses)."""
    return screw_consistency(stations.G, stations.C, stations.setup)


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
    if n >= MIN_POSES_FOR_SAMPLING:
        found = robust_start(
            stations.G, stations.C, stations.setup, consistency, seed=options.seed, progress=options.progress
        ).inliers
        if found.sum() >= 3:
            inliers = found
    sel = np.flatnonzero(inliers)
    X, Y, sv = _closed_form_start(stations.G[sel], stations.C[sel], stations.setup)
    return Start(inliers, X, Y, sv)


def refine_inliers(stations: Stations, begin: Start, options: AutoOptions) -> Fit:
    """Stage 3: refinement on the inliers, then the outlier decision on all poses, until the inliers settle.

    A pose is an outlier only if both the noise model (its Mahalanobis norm) and the
    model-free robust scale of the residuals reject it: with few poses the split of the
    rotation noise between robot and camera is poorly determined, and the model alone
    can be overconfident about a good pose.  Each round starts from the previous one's
    answer; the reported inliers are the poses the final answer was fitted on.
    """
    Gm, Cm, setup = stations.Gm, stations.Cm, stations.setup
    length = camera_distance(Cm)
    inliers, X, Y = begin.inliers, begin.X, begin.Y
    noise_start: NoiseLevels | None = None
    for k in range(REFINE_ROUNDS):
        if options.progress is not None:
            options.progress("refining", k / REFINE_ROUNDS)
        sel = np.flatnonzero(inliers)
        ref = refine(Gm[sel], Cm[sel], setup, X, Y, noise=options.noise, noise_start=noise_start, loss=options.loss)
        X, Y, noise_start = ref.X, ref.Y, ref.noise
        m = mahalanobis(ref.X, ref.Y, Gm, Cm, setup, ref.noise)
        r_all, _, _ = pose_residuals(ref.X, ref.Y, Gm, Cm, setup, jacobians=False)
        new = (m**2 < CHI2_6_REJECT) | inliers_from_residuals(r_all, length)
        if new.sum() < 3 or np.array_equal(new, inliers) or k == REFINE_ROUNDS - 1:
            break
        inliers = new
    if options.progress is not None:
        options.progress("refining", 1.0)
    return Fit(ref, inliers)


def uncertainty(fit: Fit) -> Uncertainty:
    """Stage 4: the covariance of X and Y from the refinement's Fisher information."""
    cov = fit.refinement.covariance
    return Uncertainty(cov, Sigma.from_covariance(cov[:6, :6]), Sigma.from_covariance(cov[6:, 6:]))


def diagnose(stations: Stations, begin: Start) -> MotionDiagnostics:
    """Stage 5: the motion diagnostics (axis spread, rotation range, conditioning) in words."""
    return diagnose_motions(stations.A, FRAMES[stations.setup].axes, begin.singular_values)


def run_auto(stations: Stations, options: AutoOptions) -> AutoOutcome:
    """The ``auto`` pipeline: screen -> robust start -> refine -> uncertainty -> diagnostics."""
    consistency = screen(stations)
    begin = start(stations, consistency, options)
    fit = refine_inliers(stations, begin, options)
    return AutoOutcome(consistency, begin, fit, uncertainty(fit), diagnose(stations, begin))
