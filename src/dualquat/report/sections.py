"""The sections of the report page, each from the result (and its pictures) to :class:`Markup`."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..handeye.result import HandEyeResult, Sigma
from .formatting import (
    QUATERNION_ORDER,
    describe_frame,
    format_direction,
    format_length,
    format_small,
    format_unitless,
    frame_mapping,
    index_list,
    translation_quaternion,
)
from .narrative import (
    axis_words,
    camera_scale_sentence,
    chain_formula,
    motion_sentences,
    outlier_sentences,
    repair_sentence,
    uncertainty_sentences,
)
from .page import Markup, escape, join, table, tag

__all__ = [
    "at_a_glance",
    "footer",
    "header",
    "images_section",
    "motions_section",
    "residuals_section",
    "scene_section",
    "summary_section",
    "uncertainty_section",
]

Array = NDArray[np.float64]

_SETUP_WORDS = {
    "eye-in-hand": "eye-in-hand (camera on the gripper, target fixed in the world)",
    "eye-to-hand": "eye-to-hand (camera fixed in the world, target on the gripper)",
}


def _paragraphs(sentences: Sequence[str]) -> Markup:
    return join(tag("p", s) for s in sentences)


def _rms(values: Array) -> float:
    """RMS of the finite values (a view without a pose, from images, has NaN residuals)."""
    values = values[np.isfinite(values)]
    return float(np.sqrt(np.mean(values**2))) if values.size else float("nan")


def header(title: str, result: HandEyeResult, date: str, version: str) -> Markup:
    """The title and one line of context."""
    n = result.inliers.size
    line = f"{result.setup} · method {result.method} · {n} poses · made {date} with dualquat {version}"
    return tag("header", tag("h1", title), tag("p", line, class_="sub"))


def convention_warning(result: HandEyeResult, length_unit: str) -> Markup:
    """First on the page when the data fit far better under another convention; empty otherwise."""
    hint = result.convention_hint
    if hint is None:
        return Markup("")
    return tag(
        "div",
        tag("h3", "The files' conventions look wrong"),
        tag("p", hint.text(unit=length_unit)),
        tag(
            "p",
            "The calibration below uses the conventions as given, and its numbers are not to be trusted "
            "until the files are read as one of the fixes says.",
        ),
        class_="callout warn",
        id="conventions",
    )


def at_a_glance(result: HandEyeResult, length_unit: str) -> Markup:
    """A short verdict at the top: fit, outliers, warnings of the fit and of the motions, uncertainty."""
    inl = result.inliers
    items = [
        f"RMS residual over the {int(inl.sum())} inlier poses: "
        f"{format_small(_rms(result.residual_rotation_deg[inl]))} degrees and "
        f"{format_small(_rms(result.residual_translation[inl]))} {length_unit}.",
        *outlier_sentences(result),
    ]
    scale = camera_scale_sentence(result, length_unit)
    if scale:
        items.append(scale)
    if result.repairs is not None and result.repairs.any:
        items.append(repair_sentence(result))
    items.extend(f"Warning: {w}." for w in result.warnings)
    warnings = result.diagnostics.warnings
    if warnings:
        items.append(
            Markup(
                escape(f"{len(warnings)} warning{'s' if len(warnings) > 1 else ''} about the motions: see ")
                + tag("a", "Motion diagnostics", href="#motions")
                + escape(".")
            )
        )
    else:
        items.append("The motions are well spread (see Motion diagnostics).")
    if result.X_sigma is not None:
        items.append(
            f"X is uncertain by {format_small(result.X_sigma.rotation_deg)} degrees and "
            f"{format_small(result.X_sigma.translation)} {length_unit} (1 sigma, see Uncertainty)."
        )
    else:
        items.append("No uncertainty was computed (closed-form method).")
    kind = "warn" if warnings or result.warnings else "good"
    return tag("div", tag("h3", "At a glance"), tag("ul", *(tag("li", i) for i in items)), class_=f"callout {kind}")


def _transform_card(label: str, frame: str, T: Array, sigma: Sigma | None, length_unit: str) -> Markup:
    t, q = translation_quaternion(T)
    translation = table([[format_length(v) for v in t]], header=["x", "y", "z"], class_="matrix", row_header=False)
    quaternion = table(
        [[format_unitless(v) for v in q]], header=list(QUATERNION_ORDER), class_="matrix", row_header=False
    )
    rows = [[format_unitless(T[i, j]) if j < 3 else format_length(T[i, j]) for j in range(4)] for i in range(3)] + [
        ["0", "0", "0", "1"]
    ]
    matrix = table(rows, class_="matrix", row_header=False)
    if sigma is None:
        sigma_text = "1-sigma error: not computed (closed-form method)."
    else:
        sigma_text = (
            f"1-sigma error: {format_small(sigma.rotation_deg)} degrees in rotation, "
            f"{format_small(sigma.translation)} {length_unit} in translation."
        )
    desc = describe_frame(frame)
    mapping = frame_mapping(frame)
    return tag(
        "div",
        tag("h3", f"{label} = {frame}"),
        tag("p", f"{desc}; {mapping}." if mapping else desc, class_="desc"),
        tag("p", f"Translation [{length_unit}]:"),
        translation,
        tag("p", "Rotation as a unit quaternion, in the order (qw, qx, qy, qz), scalar first, qw ≥ 0:"),
        quaternion,
        tag("p", "As a 4 x 4 homogeneous matrix:"),
        matrix,
        tag("p", sigma_text),
        class_="card",
    )


def _scale_text(result: HandEyeResult) -> str:
    """The camera scale as the summary's facts show it."""
    s, sigma = result.camera_scale, result.camera_scale_sigma
    assert s is not None
    how = (
        "given"
        if sigma == 0.0
        else ("estimated, closed form" if sigma is None else f"± {format_small(sigma)}, estimated")
    )
    return f"s = {s:.6g} ({how}; t_camera_metric = s · t_camera_file)"


def summary_section(
    result: HandEyeResult,
    length_unit: str,
    inputs: list[tuple[str, str]],
    date: str,
    version: str,
) -> Markup:
    """The result at a glance: setup, method, X and Y, residuals, outliers, noise, provenance."""
    assert result.setup is not None and result.Y is not None
    n = int(result.inliers.size)
    inl = result.inliers
    outliers = np.flatnonzero(~inl)
    if inputs:
        files: object = tag("ul", *(tag("li", f"{label}: " if label else "", tag("code", p)) for label, p in inputs))
    else:
        files = "not given"
    facts = table(
        [
            ["Setup", _SETUP_WORDS[result.setup]],
            ["Method", result.method],
            ["Poses", n],
            ["Inliers", f"{int(inl.sum())} of {n}"],
            ["Outliers (pose indices from 0)", index_list(outliers)],
            ["Motions used", f"{result.diagnostics.n_motions} (pairs of stations)"],
            ["Length unit", length_unit],
            *([["Camera scale", _scale_text(result)]] if result.camera_scale is not None else []),
            ["Input repairs", repair_sentence(result)],
            ["Input files", files],
            ["dualquat version", version],
            ["Date", date],
        ],
        class_="facts",
    )
    cards = tag(
        "div",
        _transform_card("X", result.X_frame, result.X, result.X_sigma, length_unit),
        _transform_card("Y", result.Y_frame, result.Y, result.Y_sigma, length_unit),
        class_="cards",
    )
    rot, trans = result.residual_rotation_deg, result.residual_translation
    residuals = table(
        [
            [
                "rotation [deg]",
                format_small(_rms(rot)),
                format_small(_rms(rot[inl])),
                format_small(float(rot[inl].max()) if inl.any() else float("nan")),
            ],
            [
                f"translation [{length_unit}]",
                format_small(_rms(trans)),
                format_small(_rms(trans[inl])),
                format_small(float(trans[inl].max()) if inl.any() else float("nan")),
            ],
        ],
        header=["residual", "RMS, all poses", "RMS, inliers", "largest, inliers"],
    )
    if result.noise is None:
        noise: Markup = tag("p", "Pose noise: not estimated (closed-form method).")
    else:
        estimated_scale = result.camera_scale is not None and result.camera_scale_sigma not in (None, 0.0)
        noise_unit = "camera file's unit" if estimated_scale else length_unit
        combined = float(np.degrees(np.hypot(result.noise.camera_rotation, result.noise.robot_rotation)))
        noise = join(
            [
                table(
                    [
                        ["rotation, robot and camera combined [deg]", format_small(combined)],
                        [
                            f"translation, robot and camera combined [{noise_unit}]",
                            format_small(result.noise.translation),
                        ],
                        [
                            "of the rotation: camera [deg]",
                            format_small(float(np.degrees(result.noise.camera_rotation))),
                        ],
                        ["of the rotation: robot [deg]", format_small(float(np.degrees(result.noise.robot_rotation)))],
                    ],
                    header=["estimated pose noise (1 sigma per axis)", "value"],
                ),
                tag(
                    "p",
                    "Pose data determine the combined levels well; how the rotation noise splits between "
                    "the robot and the camera they determine only weakly (barely in eye-to-hand), so read "
                    "the last two rows as a rough indication.",
                ),
            ]
        )
    return tag(
        "section",
        tag("h2", "Summary"),
        facts,
        cards,
        tag("h3", "Residuals"),
        residuals,
        tag("h3", "Noise"),
        noise,
        id="summary",
    )


def residuals_section(result: HandEyeResult, images: Sequence[Markup], length_unit: str) -> Markup:
    """The per-pose residual charts (and the consistency chart), with a table of the numbers."""
    assert result.setup is not None
    consistency = result.consistency
    text = [
        "For every pose: the rotation angle and the translation length of the discrepancy "
        f"{chain_formula(result.setup)} of the pose chain (the identity for a perfect fit). "
        "Outliers are the poses the solution left out.",
    ]
    if consistency is not None:
        text.append(
            "The consistency score of a pose compares the screw invariants (rotation angle and translation "
            "along the axis) of its motions on the robot side and the camera side, scaled by the noise: about "
            "1 for a good pose, much larger for a gross error."
        )
    header = ["pose", "rotation [deg]", f"translation [{length_unit}]"]
    if consistency is not None:
        header.append("consistency")
    header.append("status")
    rows = []
    for i in range(result.inliers.size):
        cells = [
            tag("th", i, scope="row"),
            tag("td", format_small(result.residual_rotation_deg[i]), class_="num"),
            tag("td", format_small(result.residual_translation[i]), class_="num"),
        ]
        if consistency is not None:
            cells.append(tag("td", format_small(consistency[i]), class_="num"))
        cells.append(tag("td", "inlier" if result.inliers[i] else "outlier"))
        rows.append(tag("tr", *cells, class_=None if result.inliers[i] else "outlier"))
    numbers = tag(
        "details",
        tag("summary", "Per-pose numbers"),
        tag("table", tag("thead", tag("tr", *(tag("th", h, scope="col") for h in header))), tag("tbody", *rows)),
    )
    return tag("section", tag("h2", "Per-pose residuals"), _paragraphs(text), *images, numbers, id="residuals")


def scene_section(setup: str, image: Markup) -> Markup:
    """The 3D view, with a legend in words."""
    if setup == "eye-in-hand":
        words = (
            "The gripper frames T_base_gripper_i (small axis triads), the calibrated camera at each pose "
            "T_base_gripper_i · X (black triangles with viewing pyramids) and the target at Y (the plate), "
            "in the robot base frame. Crosses mark where each pose's camera measurement puts the target "
            "(T_base_gripper_i · X · T_camera_target_i): on the plate when the pose agrees."
        )
    else:
        words = (
            "The gripper frames T_base_gripper_i (small axis triads), the fixed camera at X (black triangle "
            "with its viewing pyramid) and the target at each pose T_base_gripper_i · Y (the plates), in the "
            "robot base frame. Crosses mark where the camera measurement puts the target "
            "(X · T_camera_target_i): on the plate when the pose agrees."
        )
    words += " Axes: x red, y green, z blue; the same scale on all three axes; outlier poses in orange."
    return tag("section", tag("h2", "3D view"), tag("p", words), image, id="scene")


def motions_section(result: HandEyeResult) -> Markup:
    """The motion diagnostics: warnings (or why the motions are good) and the numbers."""
    d = result.diagnostics
    sentences, good = motion_sentences(d)
    callout = tag(
        "div",
        tag("ul", *(tag("li", s) for s in sentences)),
        class_="callout good" if good else "callout warn",
    )
    numbers = table(
        [
            ["motions (pairs of stations)", d.n_motions],
            [
                "rotation angle, min / median / max [deg]",
                f"{d.min_rotation_deg:.3g} / {d.median_rotation_deg:.3g} / {d.max_rotation_deg:.3g}",
            ],
            ["axis spread σ2/σ1 (0 = one axis, 1 = even)", f"{d.axis_spread:.3f}"],
            ["axis spread into the third direction σ3/σ1", f"{d.axis_spread_3d:.3f}"],
            [f"dominant rotation axis ({d.axis_frame} frame)", format_direction(d.dominant_axis)],
            ["σ7/σ6 of the Daniilidis system (near 0 = consistent)", format_small(d.null_separation)],
        ],
        header=["quantity", "value"],
    )
    return tag("section", tag("h2", "Motion diagnostics"), callout, numbers, id="motions")


def uncertainty_section(result: HandEyeResult, length_unit: str) -> Markup:
    """What X_sigma and Y_sigma mean, and the per-axis 1-sigma errors from the covariance."""
    parts = [_paragraphs(uncertainty_sentences(result, length_unit))]
    if result.noise_model is not None:
        parts.append(
            tag(
                "p",
                "Noise model: the default levels were not the whole story, and the data chose (or were given) a "
                f"richer one: {result.noise_model.describe(length_unit)}.",
            )
        )
    cov = result.covariance
    if cov is not None:
        rows = []
        for label, frame, offset in (("X", result.X_frame, 0), ("Y", result.Y_frame, 6)):
            own, parent = axis_words(frame)
            sd = np.sqrt(np.clip(np.diag(cov)[offset : offset + 6], 0.0, None))
            rot, trans = np.degrees(sd[:3]), sd[3:]
            rows.append(
                [
                    f"{label} rotation about the {own} axes [deg]",
                    *map(format_small, rot),
                    format_small(float(np.sqrt(np.sum(rot**2)))),
                ]
            )
            rows.append(
                [
                    f"{label} translation along the {parent} axes [{length_unit}]",
                    *map(format_small, trans),
                    format_small(float(np.sqrt(np.sum(trans**2)))),
                ]
            )
        parts.append(tag("p", "Per axis (square roots of the covariance's diagonal):"))
        parts.append(table(rows, header=["1 sigma", "x", "y", "z", "total (RMS length)"]))
    return tag("section", tag("h2", "Uncertainty"), *parts, id="uncertainty")


def footer(version: str, date: str) -> Markup:
    """Provenance and the conventions in one line."""
    return tag(
        "footer",
        f"Made with dualquat {version} on {date}. Conventions: T_a_b is the pose of frame b in frame a "
        "(maps b coordinates to a coordinates), quaternions (qw, qx, qy, qz) with the Hamilton product, "
        "pose indices from 0 in input order. This file is self-contained: it needs no network to view.",
    )


def images_section(result: HandEyeResult, charts: Sequence[Markup], length_unit: str) -> Markup:
    """The calibration from images: what was used and why not, the pixels' fit, the intrinsics and what they cost."""
    info = result.images
    used = info.used
    rms = result.reprojection_rms
    assert rms is not None and result.pixel_noise is not None
    text = [
        f"{int(used.sum())} of {used.size} images were used. X and Y were refined by the reprojection error of "
        f"every detected target point, with the robot poses' noise as a prior. Estimated pixel noise: "
        f"{format_small(result.pixel_noise)} px per axis; reprojection RMS over the used images: "
        f"{format_small(_rms(rms[used]))} px (√2 times the pixel noise is what the noise alone gives).",
    ]
    sr, st = info.robot_noise
    text.append(
        f"Estimated robot pose noise: {format_small(float(np.degrees(sr)))} degrees and {format_small(st)} "
        f"{length_unit} per axis (the smallest values mean the pixels, not the robot, limit the accuracy)."
    )
    known = info.X_sigma_known_intrinsics
    share = info.intrinsics_share(result.X_sigma)
    if known is not None and share is not None:
        share_r, share_t = share
        text.append(
            f"The intrinsics were estimated ({info.intrinsics_source}): they cause {100 * share_r:.0f} % of the "
            f"variance of X's rotation and {100 * share_t:.0f} % of its translation's. With known intrinsics X's "
            f"1-sigma would be {format_small(known.rotation_deg)} degrees and {format_small(known.translation)} "
            f"{length_unit}."
        )
    cam = info.camera
    sigma = info.camera_sigma
    rows = []
    for k, name in enumerate(cam.parameter_names):
        value = float(cam.parameters[k])
        rows.append([name, f"{value:.6g}", "given" if sigma is None else format_small(float(sigma[k]))])
    intrinsics = table(rows, header=["intrinsic", "value", "1 sigma"])
    pb = info.pose_based
    angle = float(np.degrees(np.arccos(np.clip((np.trace(pb.X[:3, :3].T @ result.X[:3, :3]) - 1) / 2, -1, 1))))
    shift = float(np.linalg.norm(pb.X[:3, 3] - result.X[:3, 3]))
    start = (
        f"The pose-based start (method auto on the PnP poses) differs from this X by {format_small(angle)} degrees "
        f"and {format_small(shift)} {length_unit}"
    )
    if pb.X_sigma is not None:
        start += (
            f"; its own 1-sigma was {format_small(pb.X_sigma.rotation_deg)} degrees and "
            f"{format_small(pb.X_sigma.translation)} {length_unit}."
        )
    text.append(start)
    not_used = [[k, info.names[k], info.status[k]] for k in np.flatnonzero(~used)]
    parts: list[object] = [tag("h2", "Images"), _paragraphs(text), tag("h3", "Intrinsics"), intrinsics]
    if not_used:
        parts += [tag("h3", "Images not used"), table(not_used, header=["index", "image", "why"])]
    parts += list(charts)
    return tag("section", *parts, id="images")
