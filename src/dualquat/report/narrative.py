"""The report's sentences: what the motions, the outliers and the uncertainty mean, in plain words.

Plain text only (the page escapes it); no matplotlib, no HTML.
"""

from __future__ import annotations

import numpy as np

from ..handeye.diagnostics import WARN_AXIS_SPREAD, MotionDiagnostics
from ..handeye.result import HandEyeResult
from .formatting import describe_frame, format_small, frame_parts, index_list

__all__ = [
    "axis_words",
    "chain_formula",
    "motion_sentences",
    "outlier_sentences",
    "repair_sentence",
    "uncertainty_sentences",
]

_CHAINS = {
    "eye-in-hand": "Y⁻¹ · T_base_gripper_i · X · T_camera_target_i",
    "eye-to-hand": "Y⁻¹ · T_base_gripper_i⁻¹ · X · T_camera_target_i",
}


def chain_formula(setup: str) -> str:
    """The per-pose discrepancy whose rotation angle and translation length are the residuals."""
    return _CHAINS[setup]


def motion_sentences(diagnostics: MotionDiagnostics) -> tuple[list[str], bool]:
    """The motion diagnostics in words, and whether they are good.

    Returns the diagnostics' own warnings when there are any (they say what is weak
    and which motion to add), otherwise one sentence saying that the motions are
    well spread, with the numbers behind that.
    """
    d = diagnostics
    if d.warnings:
        return list(d.warnings), False
    third = (
        "and well into the third"
        if d.axis_spread_3d >= WARN_AXIS_SPREAD
        else "but hardly into the third (two directions are enough to determine X)"
    )
    return [
        f"The motions are well spread: the {d.n_motions} motions between stations rotate by "
        f"{d.min_rotation_deg:.3g} to {d.max_rotation_deg:.3g} degrees (median {d.median_rotation_deg:.3g}), "
        f"about axes that spread over two directions (axis spread σ2/σ1 = {d.axis_spread:.2f}; 1 is even, "
        f"below {WARN_AXIS_SPREAD:g} one axis dominates) {third} (σ3/σ1 = {d.axis_spread_3d:.2f}), "
        f"in the {d.axis_frame} frame."
    ], True


def repair_sentence(result: HandEyeResult) -> str:
    """What was done to input poses that were off a rotation by their printed rounding, or that nothing was."""
    repairs = result.repairs
    if repairs is None:
        return "Not recorded (a result not made by calibrate)."
    if not repairs.any:
        return f"None: every input pose was a rigid transform to float rounding (limit {repairs.robot.limit:g})."
    text = str(repairs)
    return (
        f"{text[0].upper()}{text[1:]}: their rotations were off by no more than printing with a few digits "
        "causes, and were replaced by the nearest rotations."
    )


def camera_scale_sentence(result: HandEyeResult, length_unit: str) -> str:
    """What the calibration did with a camera trajectory known up to scale, or ``""`` for metric camera poses."""
    s, sigma = result.camera_scale, result.camera_scale_sigma
    if s is None:
        return ""
    convention = "t_camera_metric = s · t_camera_file"
    if sigma == 0.0:
        return (
            f"The camera's translations were multiplied by the given camera scale s = {s:.6g} ({convention}) "
            f"before the calibration: X, Y and the residuals are in {length_unit}."
        )
    if sigma is None:
        return (
            f"The camera's translations were known only up to scale: the scaled linear closed form (Andreff et al. "
            f"2001) estimated s = {s:.6g} ({convention}; no uncertainty, closed-form method). X, Y and the "
            f"residuals are in {length_unit}."
        )
    return (
        f"The camera's translations were known only up to scale: the calibration estimated the camera scale "
        f"s = {s:.6g} ± {format_small(sigma)} (1 sigma, {100 * sigma / s:.2g} %; {convention}) with X and Y. X, Y "
        f"and the residuals are in {length_unit}; the translation noise level is in the camera file's unit."
    )


def outlier_sentences(result: HandEyeResult) -> list[str]:
    """Which poses were left out, or that the method does not look for outliers."""
    n = int(result.inliers.size)
    outliers = np.flatnonzero(~result.inliers)
    if result.consistency is None and not len(outliers):
        return [
            f"Method {result.method!r} is a closed form: it uses every pose and does not look for outliers "
            "(method 'auto' screens the poses, starts robustly and refines on the inliers)."
        ]
    if not len(outliers):
        return [f"All {n} poses agree with the calibration: none was left out as an outlier."]
    k = len(outliers)
    return [
        f"{k} of {n} poses disagree with the others and were left out of the solution: "
        f"pose{'s' if k > 1 else ''} {index_list(outliers)} (indices from 0, in the order of the input). "
        "Check the target detection and the robot pose recorded at "
        f"{'these stations' if k > 1 else 'this station'}."
    ]


def uncertainty_sentences(result: HandEyeResult, length_unit: str) -> list[str]:
    """What X_sigma and Y_sigma mean for this result, or why they are missing."""
    if result.X_sigma is None:
        return [
            f"No uncertainty was computed: method {result.method!r} is a closed form without an error model. "
            "Method 'auto' estimates the pose noise from the data and gives the 1-sigma error of X and Y."
        ]
    sentences = []
    for label, frame, sigma in (("X", result.X_frame, result.X_sigma), ("Y", result.Y_frame, result.Y_sigma)):
        if sigma is None:
            continue
        sentences.append(
            f"{label} = {frame} ({describe_frame(frame)}) is uncertain by "
            f"{format_small(sigma.rotation_deg)} degrees in rotation and {format_small(sigma.translation)} "
            f"{length_unit} in translation (1 sigma): these are the expected RMS of the angle of the rotation "
            "error and of the length of the translation error, so a repeated calibration with new poses of "
            "the same quality would typically land about this far from the truth (each axis about 1/√3 of it)."
        )
    sentences.append(
        "They come from the Fisher information of the noise model (Gaussian noise on every robot and camera "
        "pose, with the levels estimated from the inlier poses). They are the statistical error only: errors "
        "that pose data cannot reveal, such as a wrong camera intrinsic calibration, a robot kinematic error, "
        "a wrong target size or a time offset between robot and camera, come on top."
    )
    return sentences


def axis_words(frame: str) -> tuple[str, str]:
    """``("camera", "gripper")``: whose axes the rotation and translation sigmas of a frame are about."""
    parts = frame_parts(frame)
    if parts is None:
        return frame, "its parent"
    parent, child = parts
    return child, parent
