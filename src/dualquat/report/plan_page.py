"""The pose-plan page: one self-contained HTML file with the planned poses, their predicted sigmas and a 3D view.

Built from the report's parts (:mod:`dualquat.report.page`: escaped markup, inline
style sheet, PNG images as ``data:`` URIs, no script), so it needs no network to
view.  The pictures need matplotlib (``pip install "dualquat[report]"``).
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..handeye.planning import PosePlan
from ..handeye.result import Sigma
from ._deps import import_matplotlib
from ._files import Inputs, input_list
from .formatting import QUATERNION_ORDER, format_length, translation_quaternion
from .page import Markup, data_image, join, page, table, tag

__all__ = ["render_plan_page"]

Array = NDArray[np.float64]

_FRAMES = {
    "eye-in-hand": ("T_gripper_camera", "T_base_target"),
    "eye-to-hand": ("T_base_camera", "T_gripper_target"),
}


def _sigma_text(sigma: Sigma | None, unit: str) -> str:
    if sigma is None:
        return "-"
    if not np.isfinite(sigma.rotation_deg):
        return "not yet determined"
    return f"{sigma.rotation_deg:.3g} deg, {format_length(sigma.translation)} {unit}"


def _noise_text(plan: PosePlan, unit: str) -> str:
    nz = plan.noise
    return (
        f"camera rotation {nz.camera_rotation:.3g} rad, robot rotation {nz.robot_rotation:.3g} rad, "
        f"translation (both sides) {format_length(nz.translation)} {unit}"
    )


def render_plan_page(
    plan: PosePlan,
    *,
    candidates: Any,
    recorded: Any = None,
    length_unit: str = "m",
    inputs: Inputs | None = None,
    title: str | None = None,
) -> str:
    """The plan as one HTML page.

    Parameters
    ----------
    plan : PosePlan
        The result of :func:`dualquat.handeye.plan_poses`.
    candidates : ndarray, shape (N, 4, 4)
        The candidate robot poses the plan chose from (drawn as dots).
    recorded : ndarray, shape (K, 4, 4), optional
        The robot poses already recorded.
    length_unit : str
        The poses' length unit, for labels.
    inputs : mapping of str to path, sequence of paths, or path, optional
        The input files to list.
    title : str, optional
        The page title.

    Raises
    ------
    ImportError
        If matplotlib is not installed (the message says ``pip install "dualquat[report]"``).
    """
    import_matplotlib()
    from .. import __version__
    from .plan_figures import plan_scene_png, plan_sigma_png

    unit = length_unit
    q_order = "(" + ", ".join(QUATERNION_ORDER) + ")"
    G_all = np.asarray(candidates, dtype=np.float64)
    G_rec = None if recorded is None else np.asarray(recorded, dtype=np.float64)
    date = datetime.now().astimezone().isoformat(timespec="seconds")
    page_title = title if title is not None else f"Pose plan ({plan.setup})"
    x_frame, y_frame = _FRAMES[plan.setup]
    criterion = (
        "A-optimal: the sum of X's rotation and translation variances, each scaled by "
        + ("the tolerance" if plan.tolerance else "its value with every candidate")
        if plan.criterion == "A"
        else "D-optimal: the determinant of X's covariance"
    )
    summary_rows: list[list[object]] = [
        ["setup", plan.setup],
        ["criterion", criterion],
        ["candidates", f"{plan.n_candidates} ({int(plan.visible.sum())} with the target in view)"],
        ["recorded poses", f"{plan.n_recorded}: X 1-sigma {_sigma_text(plan.recorded_sigma, unit)}"],
        ["planned poses", f"{len(plan.indices)}: X 1-sigma {_sigma_text(plan.X_sigma[-1], unit)} after all of them"],
        [
            "every candidate",
            f"X 1-sigma {_sigma_text(plan.all_candidates_sigma, unit)} (the floor of these candidates)",
        ],
        ["assumed pose noise (per axis)", _noise_text(plan, unit)],
    ]
    if plan.tolerance is not None:
        tol = f"{plan.tolerance[0]:.3g} deg, {format_length(plan.tolerance[1])} {unit}"
        needed = f"{plan.needed} new poses" if plan.needed is not None else "not reached within the search (max_needed)"
        summary_rows += [["tolerance", tol], ["needed for the tolerance", needed]]
    files = input_list(inputs)
    if files:
        summary_rows.append(["input files", join((f"{label}: {p}" if label else p for label, p in files), ", ")])
    summary_rows.append(["made by", f"dualquat {__version__}, {date}"])

    step_rows = []
    for k, (i, T, s) in enumerate(zip(plan.indices, plan.T_base_gripper, plan.X_sigma, strict=True), start=1):
        t, q = translation_quaternion(T)
        step_rows.append(
            [
                str(k),
                str(int(i)),
                " ".join(format_length(v) for v in t),
                " ".join(f"{v:.6f}" for v in q),
                _sigma_text(s, unit),
            ]
        )
    guesses = [
        ["X = " + x_frame, " ".join(format_length(v) for v in plan.X_guess[:3, 3])],
        ["Y = " + y_frame, " ".join(format_length(v) for v in plan.Y_guess[:3, 3])],
    ]
    scene = data_image(
        plan_scene_png(plan, G_all, G_rec, unit),
        "3D view of the planned gripper poses, numbered in order, among the candidates, in the robot base frame",
    )
    sigma = data_image(plan_sigma_png(plan, unit), "Line charts: predicted 1-sigma of X after each planned pose")
    body: list[Markup] = [
        tag("h1", page_title),
        tag(
            "p",
            f"{len(plan.indices)} poses to record next, in order, and what they are predicted to give.",
            class_="sub",
        ),
        tag("h2", "Summary"),
        table(summary_rows),
        tag("h2", "Poses to record, in this order"),
        tag(
            "p",
            "Robot poses T_base_gripper (translation in "
            f"{unit}, quaternion {q_order}); the candidate index counts from 0 in input order; "
            "the 1-sigma is predicted for X after the recorded poses and this many planned ones.",
        ),
        table(
            step_rows,
            ["step", "candidate", f"translation (x, y, z) [{unit}]", f"quaternion {q_order}", "X 1-sigma"],
        ),
        sigma,
        tag("h2", "3D view"),
        scene,
        tag("h2", "What the plan assumed"),
        tag(
            "p",
            "The information of every candidate is that of the calibration's noise model at the camera pose the "
            "guesses below predict. The plan depends little on them; calibrate the recorded poses with "
            "method 'auto' for the uncertainty it predicts.",
        ),
        table(guesses, ["guess", f"translation (x, y, z) [{unit}]"]),
        tag("footer", f"dualquat {__version__} · {date}"),
    ]
    return page(page_title, body)
