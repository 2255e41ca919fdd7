"""The report's pictures as PNG bytes: per-pose residual bar charts and the 3D view of the scene.

Every function imports matplotlib when called (``import dualquat`` never does) and
draws on its own :class:`matplotlib.figure.Figure` with the Agg canvas: pyplot, its
global figure list and the caller's backend are never touched, and each figure is
cleared as soon as its PNG is written.
"""

from __future__ import annotations

import io
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ._deps import import_matplotlib

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "AXIS_COLOURS",
    "INLIER_COLOUR",
    "OUTLIER_COLOUR",
    "consistency_png",
    "reprojection_png",
    "residual_png",
    "residual_scatter_png",
    "scene_png",
    "thumbnails_png",
]

Array = NDArray[np.float64]

#: Bars of the poses the solution rests on.
INLIER_COLOUR = "#4e79a7"
#: Bars and markers of the poses left out as outliers (with a hatch, for colour-blind readers).
OUTLIER_COLOUR = "#f28e2b"
#: Colours of the x, y and z axes of every frame drawn in the 3D view.
AXIS_COLOURS = ("#d62728", "#2ca02c", "#1f77b4")
_TARGET_COLOUR = "#bfa12f"
_GREY = "#7f7f7f"
DPI = 100


def _mpl_text(text: str) -> str:
    """Text for a matplotlib label: a ``$`` is a dollar sign, not the start of mathtext."""
    return text.replace("$", r"\$")


@contextmanager
def _figure(width: float, height: float) -> Iterator[Figure]:
    """A new Agg figure of the given size (inches), cleared on exit."""
    import_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    try:
        yield fig
    finally:
        fig.clear()


def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


#: A linear chart whose outliers exceed this many times the largest inlier is cut at
#: `_CLIP_HEADROOM` times the largest inlier, so that the inliers' bars stay readable.
_CLIP_RATIO = 4.0
_CLIP_HEADROOM = 1.8
#: Up to this many poses the cut bars carry their values (beyond, the labels would overlap).
_MAX_LABELLED_POSES = 60


def _bar_chart(
    values: Array,
    inliers: NDArray[np.bool_],
    *,
    title: str,
    ylabel: str,
    reference: float | None,
    reference_label: str,
    log: bool = False,
) -> bytes:
    """Bars of `values` against the pose index, outliers in their own colour, one reference line.

    On a linear scale, bars far above every inlier are cut at the top of the chart
    and their values printed on them.
    """
    from matplotlib.patches import Patch
    from matplotlib.ticker import MaxNLocator

    n = len(values)
    index = np.arange(n)
    top: float | None = None
    if not log and inliers.any() and (~inliers).any():
        inlier_max = float(values[inliers].max())
        if inlier_max > 0 and float(values.max()) > _CLIP_RATIO * inlier_max:
            top = _CLIP_HEADROOM * inlier_max
    with _figure(11.0, 3.4) as fig:
        ax = fig.add_subplot()
        heights = np.maximum(values, np.finfo(float).tiny) if log else values
        ax.bar(index[inliers], heights[inliers], color=INLIER_COLOUR, width=0.8)
        ax.bar(index[~inliers], heights[~inliers], color=OUTLIER_COLOUR, edgecolor="#a0520c", hatch="//", width=0.8)
        handles: list[Any] = [Patch(color=INLIER_COLOUR, label=f"inlier ({int(inliers.sum())})")]
        if (~inliers).any():
            handles.append(
                Patch(
                    facecolor=OUTLIER_COLOUR,
                    edgecolor="#a0520c",
                    hatch="//",
                    label=f"outlier, left out ({int((~inliers).sum())})",
                )
            )
        if reference is not None and np.isfinite(reference) and reference > 0:
            handles.append(ax.axhline(reference, color="#333333", linestyle="--", linewidth=1, label=reference_label))
        if log:
            ax.set_yscale("log")
        if top is not None:
            ax.set_ylim(0.0, top)
            cut = np.flatnonzero(values > top)
            for i in cut if n <= _MAX_LABELLED_POSES else cut[:0]:
                ax.text(
                    float(i),
                    0.97 * top,
                    f"{values[i]:.3g}\u2191",
                    rotation=90,
                    ha="center",
                    va="top",
                    fontsize=9,
                    color="#222222",
                    bbox={"facecolor": "white", "edgecolor": "none", "alpha": 0.8, "pad": 1.0},
                )
            title += " (taller bars cut; their values printed)" if n <= _MAX_LABELLED_POSES else " (taller bars cut)"
        ax.set_xlim(-0.7, n - 0.3)
        if n <= 40:
            ax.set_xticks(index)
        else:
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_xlabel("pose index (from 0, in input order)")
        ax.set_ylabel(_mpl_text(ylabel))
        ax.set_title(_mpl_text(title), loc="left", pad=8)
        ax.grid(axis="y", color="#dddddd", linewidth=0.8)
        ax.set_axisbelow(True)
        fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=9, frameon=False)
        return _png(fig)


def residual_png(values: Array, inliers: NDArray[np.bool_], *, quantity: str, unit: str) -> bytes:
    """Bar chart of one per-pose residual (`quantity`, e.g. ``"rotation"``, in `unit`) with the inlier RMS."""
    rms = float(np.sqrt(np.mean(values[inliers] ** 2))) if inliers.any() else float("nan")
    return _bar_chart(
        values,
        inliers,
        title=f"{quantity.capitalize()} residual per pose",
        ylabel=f"{quantity} residual [{unit}]",
        reference=rms,
        reference_label=f"inlier RMS = {rms:.3g} {unit}",
    )


def consistency_png(consistency: Array, inliers: NDArray[np.bool_]) -> bytes:
    """Bar chart of the screening scores (about 1 for good poses), logarithmic when they span a wide range."""
    positive = consistency[consistency > 0]
    log = bool(positive.size) and float(positive.max() / positive.min()) > 30.0
    return _bar_chart(
        consistency,
        inliers,
        title="Consistency score per pose (screw invariants of its motions)",
        ylabel="score (about 1 = good)",
        reference=1.0,
        reference_label="1 = as consistent as the noise allows",
        log=log,
    )


# -- the 3D view -------------------------------------------------------------------------


def _segments(start: Array, end: Array) -> Array:
    """``(M, 2, 3)`` line segments from ``(M, 3)`` start and end points."""
    return np.stack(np.broadcast_arrays(start, end), axis=1)


def _add_lines(ax: Any, segments: Array, **style: Any) -> None:
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    ax.add_collection3d(Line3DCollection(segments, **style))


def _add_triads(ax: Any, T: Array, length: float, linewidth: float) -> None:
    """The x, y, z axes (red, green, blue) of the frames ``(M, 4, 4)``."""
    origin = T[:, :3, 3]
    for k, colour in enumerate(AXIS_COLOURS):
        _add_lines(ax, _segments(origin, origin + length * T[:, :3, k]), colors=colour, linewidths=linewidth)


def _add_frustums(ax: Any, T: Array, depth: float) -> None:
    """A small pyramid along +z (the optical axis) of each camera ``(M, 4, 4)``."""
    corners = np.array([[1, 1, 1], [-1, 1, 1], [-1, -1, 1], [1, -1, 1]], dtype=np.float64) * [0.6, 0.45, 1.0]
    points = np.einsum("mij,cj->mci", T[:, :3, :3], corners * depth) + T[:, None, :3, 3]
    apex = np.broadcast_to(T[:, None, :3, 3], points.shape)
    rim = np.roll(points, -1, axis=1)
    segments = np.concatenate(
        [_segments(apex.reshape(-1, 3), points.reshape(-1, 3)), _segments(points.reshape(-1, 3), rim.reshape(-1, 3))]
    )
    _add_lines(ax, segments, colors="#444444", linewidths=0.7)


def _add_plates(ax: Any, T: Array, size: float) -> None:
    """A square plate in the xy plane of each target frame ``(M, 4, 4)``."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    square = np.array([[1, 1, 0], [-1, 1, 0], [-1, -1, 0], [1, -1, 0]], dtype=np.float64) * (size / 2)
    plates = np.einsum("mij,cj->mci", T[:, :3, :3], square) + T[:, None, :3, 3]
    ax.add_collection3d(Poly3DCollection(list(plates), facecolors=_TARGET_COLOUR, edgecolors="#8a7320", alpha=0.35))


@dataclass(frozen=True)
class _SceneBox:
    """The cube a 3D view shows (equal aspect) and the sizes of its frame glyphs."""

    centre: Array
    half: float
    extent: float
    small: float  # gripper and camera triads
    large: float  # the base and the fixed frames

    @classmethod
    def around(cls, points: Array, n_poses: int) -> _SceneBox:
        lo, hi = points.min(axis=0), points.max(axis=0)
        extent = float((hi - lo).max()) or 1.0
        # Smaller gripper and camera triads when there are many poses, so they stay apart.
        small = 0.05 * extent * min(1.0, float(np.sqrt(20.0 / n_poses)))
        return cls((lo + hi) / 2, 0.55 * extent, extent, small, 0.1 * extent)

    def add_base(self, ax: Any) -> None:
        """The base frame's axes and label."""
        _add_triads(ax, np.eye(4)[None], self.large, 2.0)
        ax.text(0, 0, -0.04 * self.extent, "base", color="#333333", ha="center", va="top")

    def finish(self, ax: Any, length_unit: str) -> None:
        """The same range on all three axes, labels in `length_unit`, the view."""
        for setter, k in ((ax.set_xlim, 0), (ax.set_ylim, 1), (ax.set_zlim, 2)):
            setter(self.centre[k] - self.half, self.centre[k] + self.half)
        ax.set_box_aspect((1.0, 1.0, 1.0))
        unit = _mpl_text(length_unit)
        ax.set_xlabel(f"x [{unit}]")
        ax.set_ylabel(f"y [{unit}]")
        ax.set_zlabel(f"z [{unit}]")
        ax.view_init(elev=22, azim=-58)


def _axis_handles() -> list[Any]:
    """Legend entries for the colours of the x, y and z axes."""
    from matplotlib.lines import Line2D

    return [Line2D([], [], color=c, linewidth=2, label=f"{a} axis") for a, c in zip("xyz", AXIS_COLOURS, strict=True)]


def scene_png(
    setup: str,
    X: Array,
    Y: Array,
    T_base_gripper: Array,
    T_camera_target: Array,
    inliers: NDArray[np.bool_],
    length_unit: str,
) -> bytes:
    """The robot poses, the target and the calibrated camera in the base frame, equal aspect.

    eye-in-hand: gripper frames ``T_base_gripper_i``, cameras ``T_base_gripper_i X``,
    the target at ``Y``; eye-to-hand: the fixed camera at ``X``, the target at
    ``T_base_gripper_i Y``.  Crosses mark where each pose's camera measurement puts
    the target (``T_base_gripper_i X T_camera_target_i`` or ``X T_camera_target_i``);
    they sit on the target for consistent poses.
    """
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    G = T_base_gripper
    if setup == "eye-in-hand":
        cameras = G @ X
        targets = Y[None]
        seen = (cameras @ T_camera_target)[:, :3, 3]
        mounted = cameras
    else:
        cameras = X[None]
        targets = G @ Y
        seen = (X @ T_camera_target)[:, :3, 3]
        mounted = targets
    points = np.concatenate([np.zeros((1, 3)), G[:, :3, 3], cameras[:, :3, 3], targets[:, :3, 3]])
    box = _SceneBox.around(points, len(G))
    small, large = box.small, box.large

    with _figure(11.0, 7.5) as fig:
        ax: Any = fig.add_subplot(projection="3d")
        box.add_base(ax)
        _add_triads(ax, G, small, 1.0)
        # How each gripper carries its camera (eye-in-hand) or its target (eye-to-hand).
        _add_lines(ax, _segments(G[:, :3, 3], mounted[:, :3, 3]), colors=_GREY, linewidths=0.8)
        # Lines of sight from the camera(s) to the target(s).
        _add_lines(
            ax,
            _segments(cameras[:, :3, 3], targets[:, :3, 3]),
            colors="#999999",
            linewidths=0.6,
            linestyles="dotted",
        )
        fixed_camera = setup == "eye-to-hand"
        _add_triads(ax, cameras, large if fixed_camera else small, 1.6 if fixed_camera else 1.0)
        _add_frustums(ax, cameras, (1.2 * large) if fixed_camera else (0.8 * small))
        _add_triads(ax, targets, small if fixed_camera else large, 1.0 if fixed_camera else 1.6)
        _add_plates(ax, targets, (1.2 * small) if fixed_camera else large)

        g = G[:, :3, 3]
        ax.scatter(*g[inliers].T, s=10, color=_GREY, depthshade=False)
        ax.scatter(*g[~inliers].T, s=45, color=OUTLIER_COLOUR, edgecolors="#a0520c", depthshade=False)
        c = cameras[:, :3, 3]
        ax.scatter(*c.T, s=50 if fixed_camera else 14, marker="^", color="#222222", depthshade=False)
        ax.scatter(*seen[inliers].T, s=22, marker="x", color="#6b5a10", depthshade=False)
        ax.scatter(*seen[~inliers].T, s=40, marker="x", color=OUTLIER_COLOUR, depthshade=False)

        box.finish(ax, length_unit)
        ax.set_title(f"Poses in the robot base frame ({setup})", loc="left")

        n, k_out = len(G), int((~inliers).sum())
        camera_label = "camera, fixed (X)" if fixed_camera else f"camera at each pose ({n}, via X)"
        target_label = f"target at each pose ({n}, via Y)" if fixed_camera else "target, fixed (Y)"
        handles: list[Any] = [
            Line2D([], [], color=_GREY, marker="o", markersize=4, linestyle="-", label=f"gripper frames ({n})"),
            Line2D([], [], color="#222222", marker="^", markersize=6, linestyle="", label=camera_label),
            Patch(facecolor=_TARGET_COLOUR, edgecolor="#8a7320", alpha=0.5, label=target_label),
            Line2D([], [], color="#6b5a10", marker="x", linestyle="", label="target as each pose's camera sees it"),
        ]
        if k_out:
            handles.append(
                Line2D([], [], color=OUTLIER_COLOUR, marker="o", linestyle="", label=f"outlier pose ({k_out})")
            )
        handles.extend(_axis_handles())
        fig.legend(handles=handles, loc="outside right upper", fontsize=9)
        return _png(fig)


# -- calibration from images -------------------------------------------------------------


def reprojection_png(rms: Array, used: NDArray[np.bool_], pixel_noise: float) -> bytes:
    """Bar chart of each image's reprojection RMS (pixels), the images not used marked, the pixel noise as a line."""
    values = np.where(np.isfinite(rms), rms, 0.0)
    return _bar_chart(
        values,
        used,
        title="Reprojection RMS per image (images without a detection show no bar)",
        ylabel="reprojection RMS [px]",
        reference=float(np.sqrt(2.0) * pixel_noise),
        reference_label=f"expected from the pixel noise: √2 × {pixel_noise:.3g} px",
    )


def residual_scatter_png(points: list[Array], residuals: list[Array], size: tuple[int, int], scale: float) -> bytes:
    """The used images' residuals as arrows in the image plane (magnified), and as a scatter of (du, dv)."""
    with _figure(11.0, 4.6) as fig:
        left, right = fig.subplots(1, 2, width_ratios=[1.6, 1.0])
        uv = np.concatenate(points) if points else np.zeros((0, 2))
        e = np.concatenate(residuals) if residuals else np.zeros((0, 2))
        left.quiver(
            uv[:, 0],
            uv[:, 1],
            e[:, 0],
            e[:, 1],
            angles="xy",
            scale_units="xy",
            scale=1.0 / scale,
            color=INLIER_COLOUR,
            width=0.002,
        )
        left.set_xlim(0, size[0])
        left.set_ylim(size[1], 0)
        left.set_aspect("equal")
        left.set_title(f"Residuals at the detected points, magnified {scale:.3g}x", loc="left")
        left.set_xlabel("u [px]")
        left.set_ylabel("v [px]")
        right.scatter(e[:, 0], e[:, 1], s=4, color=INLIER_COLOUR, alpha=0.5)
        lim = float(np.nanmax(np.abs(e))) * 1.1 if len(e) else 1.0
        right.set_xlim(-lim, lim)
        right.set_ylim(lim, -lim)
        right.set_aspect("equal")
        right.axhline(0, color="#999999", linewidth=0.8)
        right.axvline(0, color="#999999", linewidth=0.8)
        right.set_title("Residuals (projected − detected)", loc="left")
        right.set_xlabel("du [px]")
        right.set_ylabel("dv [px]")
        return _png(fig)


def thumbnails_png(views: list[tuple[str, NDArray[np.uint8], Array, Array]], columns: int = 3) -> bytes:
    """Small images with the detected (x) and the reprojected (o) points: ``(title, grey, detected, reprojected)``."""
    n = len(views)
    rows = (n + columns - 1) // columns
    with _figure(11.0, 3.0 * rows) as fig:
        axes = np.atleast_1d(fig.subplots(rows, columns)).ravel()
        for ax, (title, grey, detected, reprojected) in zip(axes, views, strict=False):
            ax.imshow(grey, cmap="gray", vmin=0, vmax=255, interpolation="nearest")
            ax.scatter(detected[:, 0], detected[:, 1], marker="x", s=18, color="#2ca02c", linewidths=0.9)
            ax.scatter(
                reprojected[:, 0],
                reprojected[:, 1],
                marker="o",
                s=22,
                facecolors="none",
                edgecolors=OUTLIER_COLOUR,
                linewidths=0.9,
            )
            ax.set_title(_mpl_text(title), fontsize=9, loc="left")
            ax.set_xticks([])
            ax.set_yticks([])
        for ax in axes[n:]:
            ax.set_axis_off()
        return _png(fig)
