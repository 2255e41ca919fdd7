"""Wrong conventions found and named: does the data fit far better under another reading?

The most common mistake with hand-eye tools is a convention: a robot file that stores
``T_gripper_base`` instead of ``T_base_gripper``, a camera file that stores
``T_target_camera``, the wrong setup, or the two files in different length units.  Such
data still give an answer, with residuals far above any pose noise.  :func:`check_conventions`
refits the data under every other reading with the seed's closed form (Daniilidis, on at
most :data:`MAX_CHECKED` poses) and compares the median residuals:

- the readings: the robot poses as given or inverted, the camera poses as given or
  inverted, and either setup (eight in all, one of them the given one);
- then, for the best reading, the robot translations scaled by 1000 or by 1/1000 against
  the camera's (one file in millimetres, the other in metres).

A reading fits *markedly better* when the product of its two improvements (the given
median rotation residual over its own, times the same for translation) is at least
:data:`MARKEDLY` (10x) and neither residual is worse (beyond :data:`EQUALLY`); all
readings whose residuals are both within :data:`EQUALLY` (2x) of the best's are named, since pose data alone cannot
always tell them apart (a robot file inverted, a camera file inverted and the other setup
can fit equally well, and some of them return Y in place of X).  Nothing is switched: the
caller's reading is calibrated, and the hint says what each fix would give.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ... import _core
from ...errors import DegenerateMotionError
from ..closed_form.daniilidis import solve_daniilidis
from ..closed_form.planar import solve_planar
from ..pairs import evenly_spaced, select_pairs
from ..setups import FRAMES, SETUPS, mean_pose, motions, station_estimates_of_y

__all__ = ["EQUALLY", "MARKEDLY", "MAX_CHECKED", "ConventionHint", "Reading", "check_conventions"]

Array = NDArray[np.float64]

#: A reading fits markedly better when its two residual improvements multiply to this.
MARKEDLY = 10.0
#: Readings whose residuals are within this factor of the best fit equally well.
EQUALLY = 2.0
#: The check refits at most this many poses (evenly spaced) per reading.
MAX_CHECKED = 100
#: The robot-to-camera length ratios tried for files in different units.
UNIT_RATIOS = (1e-3, 1e3)
#: Readings in other length units are tried only where the median translation residual
#: exceeds this share of the camera's distance to the target.
UNIT_GATE = 0.01


@dataclass(frozen=True)
class Reading:
    """One way to read the two pose files, and how well the data fit under it.

    Attributes
    ----------
    invert_robot, invert_camera : bool
        Whether this reading inverts the robot (camera) poses relative to how they were given.
    setup : str
    robot_scale : float
        Factor on the robot's translations relative to the camera's (1, or 1/1000 for a
        robot file in millimetres read as metres beside a camera file in metres, ...).
    rotation_deg, translation : float
        Median rotation (degrees) and translation (input unit) residuals of the stations
        under the closed-form fit.
    X : ndarray, shape (4, 4)
        X under this reading, named by `X_frame` (with the robot's length unit).
    X_frame : str
    """

    invert_robot: bool
    invert_camera: bool
    setup: str
    robot_scale: float
    rotation_deg: float
    translation: float
    X: Array
    X_frame: str

    def fixes(self, given_setup: str) -> list[str]:
        """The changes from the given reading, as the command line spells them (its default unit metres)."""
        out = []
        if self.invert_robot:
            out.append("--invert-robot")
        if self.invert_camera:
            out.append("--invert-camera")
        if self.setup != given_setup:
            out.append(f"--setup {self.setup}")
        if self.robot_scale < 1:
            out.append("--robot-units mm")
        elif self.robot_scale > 1:
            out.append("--camera-units mm")
        return out

    def meaning(self, given_setup: str) -> str:
        """What the fix says about the files, in words."""
        parts = []
        if self.invert_robot:
            parts.append("the robot file seems to store T_gripper_base")
        if self.invert_camera:
            parts.append("the camera file seems to store T_target_camera")
        if self.setup != given_setup:
            parts.append(f"the setup seems to be {self.setup}")
        if self.robot_scale < 1:
            parts.append("the robot file seems to be in millimetres and the camera file in metres")
        elif self.robot_scale > 1:
            parts.append("the camera file seems to be in millimetres and the robot file in metres")
        return "; ".join(parts)


@dataclass(frozen=True)
class ConventionHint:
    """The data fit markedly better under another reading: which ones, and by how much.

    Attributes
    ----------
    given : Reading
        The reading as calibrated.
    fixes : tuple of Reading
        Every reading that fits markedly better, the best first, all within
        :data:`EQUALLY` of it.
    factor : float
        The best fix's improvement: the product of how many times smaller its median
        rotation and translation residuals are than as given.
    """

    given: Reading
    fixes: tuple[Reading, ...]
    factor: float

    def __str__(self) -> str:
        return self.text()

    def text(self, spell: Callable[[Reading], list[str]] | None = None, unit: str = "") -> str:
        """The hint in one line; `spell` gives a fix's options (default: :meth:`Reading.fixes`), `unit` the lengths'."""
        u = f" {unit}" if unit else ""
        setup = self.given.setup
        g = self.given
        head = (
            f"the data fit far better under another convention (median residuals as given {g.rotation_deg:.3g} deg, "
            f"{g.translation:.3g}{u})"
        )
        items = []
        for fix in self.fixes:
            options = spell(fix) if spell is not None else fix.fixes(setup)
            t = ", ".join(f"{v:.4g}" for v in fix.X[:3, 3])
            angle = float(np.degrees(np.arccos(np.clip((np.trace(fix.X[:3, :3]) - 1) / 2, -1.0, 1.0))))
            items.append(
                f"with {' '.join(options)} ({fix.meaning(setup)}): {fix.rotation_deg:.3g} deg, "
                f"{fix.translation:.3g}{u}; X = {fix.X_frame} with translation ({t}){u}, rotation {angle:.3g} deg"
            )
        if len(items) == 1:
            return f"{head}: {items[0]}"
        return f"{head}; the data cannot tell these fixes apart: " + "; or ".join(items)


def _fit(
    G: Array, C: Array, setup: str, pairs: NDArray[np.intp], planar: bool = False
) -> tuple[float, float, Array] | None:
    """Median rotation (deg) and translation residuals, and X (4 x 4), of the closed form; None if degenerate.

    The seed's closed form on the motions of `pairs`, or for motions about one axis the
    planar one (whose undetermined translation along the axis leaves the residuals
    unchanged).
    """
    try:
        A, B = motions(G, C, pairs, setup)
        x = solve_planar(A, B)[0] if planar else solve_daniilidis(A, B).X
    except DegenerateMotionError:
        return None
    stations = station_estimates_of_y(G, C, x, setup)
    E = _core.dqmul(_core.dqconj(mean_pose(stations)), stations)
    angle = 2 * np.arctan2(np.linalg.norm(E[:, 1:4], axis=1), np.abs(E[:, 0]))
    trans = np.linalg.norm(_core.dqtrans(E), axis=1)
    return float(np.degrees(np.median(angle))), float(np.median(trans)), np.asarray(_core.dqtomat(x))


def _scaled(G: Array, factor: float) -> Array:
    """Unit dual quaternions with their translations multiplied by `factor`."""
    return np.concatenate([G[:, :4], G[:, 4:] * factor], axis=1)


def _better(a: Reading, b: Reading, floor: tuple[float, float]) -> tuple[float, float]:
    """How many times smaller b's median residuals are than a's, (rotation, translation), above the floors."""
    return (
        max(a.rotation_deg, floor[0]) / max(b.rotation_deg, floor[0]),
        max(a.translation, floor[1]) / max(b.translation, floor[1]),
    )


def check_conventions(G: Array, C: Array, setup: str, planar: bool = False) -> ConventionHint | None:
    """Whether the poses ``(N, 8)`` fit markedly better under another reading (see the module docstring).

    `planar`: the motions turn about one axis (the readings are refitted by the planar
    closed form, which the seed's cannot replace there).
    """
    n = len(G)
    keep = evenly_spaced(n, MAX_CHECKED)
    G, C = G[keep], C[keep]
    length = float(np.sqrt(np.mean(np.sum(_core.dqtrans(C) ** 2, axis=1)))) or 1.0
    # Residuals below these are rounding, not evidence (degrees, and the data's length).
    floor = (1e-7, 1e-9 * length)
    pairs = select_pairs(len(G), "spread", 500)  # the same motions for every reading
    readings: list[Reading] = []
    for invert_robot in (False, True):
        for invert_camera in (False, True):
            for s in SETUPS:
                g = _core.dqconj(G) if invert_robot else G
                c = _core.dqconj(C) if invert_camera else C
                fit = _fit(g, c, s, pairs, planar)
                if fit is not None:
                    readings.append(Reading(invert_robot, invert_camera, s, 1.0, *fit, FRAMES[s].X))
    given = next((r for r in readings if not (r.invert_robot or r.invert_camera) and r.setup == setup), None)
    if given is None:
        return None

    def gain(r: Reading) -> float:
        # The product of the two improvements, if neither residual is worse (beyond EQUALLY):
        # a unit mismatch spoils the translations only, an inversion both.
        rot, tra = _better(given, r, floor)
        return rot * tra if min(rot, tra) >= 1.0 / EQUALLY else 0.0

    def near(r: Reading, best: Reading) -> bool:
        rot, tra = _better(r, best, floor)
        return rot <= EQUALLY and tra <= EQUALLY

    best = max(readings, key=gain)
    base = best if gain(best) >= MARKEDLY else given
    # Files in different length units: the rotations fit whatever the scale, the translations do
    # not.  A factor of 1000 between the sides leaves translation residuals of the order of the
    # larger side's translations; below UNIT_GATE of the camera's distance there is none to find.
    g = _core.dqconj(G) if base.invert_robot else G
    c = _core.dqconj(C) if base.invert_camera else C
    for ratio in UNIT_RATIOS if base.translation > UNIT_GATE * length else ():
        fit = _fit(_scaled(g, ratio), c, base.setup, pairs, planar)
        if fit is not None:
            r = Reading(base.invert_robot, base.invert_camera, base.setup, ratio, *fit, FRAMES[base.setup].X)
            readings.append(r)
    best = max(readings, key=gain)
    if gain(best) < MARKEDLY:
        return None
    fixes = sorted((r for r in readings if near(r, best) and gain(r) >= MARKEDLY), key=gain, reverse=True)
    return ConventionHint(given, tuple(fixes), gain(best))
