"""The pictures of the pose-plan page: the chosen poses in 3D and the predicted sigma after each.

Drawn like :mod:`dualquat.report.figures` (its Agg figures and frame glyphs): matplotlib
is imported when a picture is made, never by ``import dualquat``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..handeye.planning import PosePlan
from .figures import (
    INLIER_COLOUR,
    _add_frustums,
    _add_lines,
    _add_plates,
    _add_triads,
    _axis_handles,
    _figure,
    _mpl_text,
    _png,
    _SceneBox,
    _segments,
)

__all__ = ["plan_scene_png", "plan_sigma_png"]

Array = NDArray[np.float64]

_CANDIDATE_COLOUR = "#c8c8c8"
_RECORDED_COLOUR = "#7f7f7f"
_TARGET = "#bfa12f"


def plan_scene_png(plan: PosePlan, candidates: Array, recorded: Array | None, length_unit: str) -> bytes:
    """The chosen gripper poses (numbered in order), the other candidates and the recorded poses, in the base frame.

    eye-in-hand: the camera at each chosen pose (``T_base_gripper X``) and the target at
    Y; eye-to-hand: the fixed camera at X and the target at each chosen pose
    (``T_base_gripper Y``); X and Y are the plan's guesses.  Equal aspect on all axes.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    G, X, Y = plan.T_base_gripper, plan.X_guess, plan.Y_guess
    fixed_camera = plan.setup == "eye-to-hand"
    cameras = X[None] if fixed_camera else G @ X
    targets = G @ Y if fixed_camera else Y[None]
    pool = candidates[:, :3, 3]
    points = np.concatenate([np.zeros((1, 3)), pool, cameras[:, :3, 3], targets[:, :3, 3]])
    box = _SceneBox.around(points, len(G))
    small, large, extent = box.small, box.large, box.extent

    with _figure(11.0, 7.5) as fig:
        ax: Any = fig.add_subplot(projection="3d")
        box.add_base(ax)
        ax.scatter(*pool.T, s=3, color=_CANDIDATE_COLOUR, depthshade=False)
        if recorded is not None and len(recorded):
            ax.scatter(*recorded[:, :3, 3].T, s=30, marker="s", color=_RECORDED_COLOUR, depthshade=False)
        _add_triads(ax, G, small, 1.2)
        mounted = targets if fixed_camera else cameras
        _add_lines(ax, _segments(G[:, :3, 3], mounted[:, :3, 3]), colors="#7f7f7f", linewidths=0.8)
        _add_lines(
            ax, _segments(cameras[:, :3, 3], targets[:, :3, 3]), colors="#999999", linewidths=0.6, linestyles="dotted"
        )
        _add_triads(ax, cameras, large if fixed_camera else small, 1.6 if fixed_camera else 1.0)
        _add_frustums(ax, cameras, (1.2 * large) if fixed_camera else (0.8 * small))
        _add_plates(ax, targets, (1.2 * small) if fixed_camera else large)
        g = G[:, :3, 3]
        ax.scatter(*g.T, s=28, color=INLIER_COLOUR, depthshade=False)
        for k, p in enumerate(g, start=1):
            ax.text(*(p + 0.02 * extent), str(k), color="#1f3b5c", fontsize=10, fontweight="bold")

        box.finish(ax, length_unit)
        ax.set_title(f"Planned poses in the robot base frame ({plan.setup})", loc="left")

        n = len(G)
        handles: list[Any] = [
            Line2D(
                [], [], color=INLIER_COLOUR, marker="o", linestyle="", label=f"planned gripper poses ({n}, numbered)"
            ),
            Line2D(
                [],
                [],
                color=_CANDIDATE_COLOUR,
                marker="o",
                markersize=3,
                linestyle="",
                label=f"candidates ({len(pool)})",
            ),
            Line2D(
                [],
                [],
                color="#222222",
                marker="^",
                linestyle="",
                label="camera, fixed (X)" if fixed_camera else "camera at each planned pose",
            ),
            Patch(
                facecolor=_TARGET,
                edgecolor="#8a7320",
                alpha=0.5,
                label="target at each planned pose" if fixed_camera else "target, fixed (Y)",
            ),
        ]
        if recorded is not None and len(recorded):
            handles.append(
                Line2D(
                    [], [], color=_RECORDED_COLOUR, marker="s", linestyle="", label=f"recorded poses ({len(recorded)})"
                )
            )
        handles.extend(_axis_handles())
        fig.legend(handles=handles, loc="outside right upper", fontsize=9)
        return _png(fig)


def plan_sigma_png(plan: PosePlan, length_unit: str) -> bytes:
    """The predicted 1-sigma of X's rotation and translation after each planned pose, with the tolerance."""
    steps = np.arange(1, len(plan.X_sigma) + 1)
    rot = np.array([s.rotation_deg for s in plan.X_sigma])
    tra = np.array([s.translation for s in plan.X_sigma])
    with _figure(11.0, 3.6) as fig:
        axes = fig.subplots(1, 2)
        for ax, values, label, k in (
            (axes[0], rot, "rotation [deg]", 0),
            (axes[1], tra, f"translation [{length_unit}]", 1),
        ):
            finite = np.isfinite(values)
            ax.plot(steps[finite], values[finite], marker="o", color=INLIER_COLOUR)
            if plan.recorded_sigma is not None:
                before = (plan.recorded_sigma.rotation_deg, plan.recorded_sigma.translation)[k]
                if np.isfinite(before):
                    ax.axhline(before, color="#7f7f7f", linestyle=":", linewidth=1, label="recorded poses alone")
            if plan.tolerance is not None:
                ax.axhline(plan.tolerance[k], color="#333333", linestyle="--", linewidth=1, label="tolerance")
            floor = (plan.all_candidates_sigma.rotation_deg, plan.all_candidates_sigma.translation)[k]
            ax.axhline(floor, color="#1a7f37", linestyle="-.", linewidth=1, label="every candidate")
            ax.set_xticks(steps if len(steps) <= 30 else steps[:: max(1, len(steps) // 15)])
            ax.set_xlabel("planned poses recorded")
            ax.set_ylabel(_mpl_text(f"X 1-sigma {label}"))
            ax.set_yscale("log")
            ax.grid(color="#dddddd", linewidth=0.8)
            ax.legend(fontsize=8, frameon=False)
        axes[0].set_title("Predicted uncertainty of X after each pose", loc="left")
        return _png(fig)
