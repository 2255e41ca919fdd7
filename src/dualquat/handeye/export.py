"""The machine-readable calibration result: a plain dict, written as JSON or YAML.

Every transform is given three ways, with the order of every component spelled out
in its key: the 4 x 4 matrix (row-major), the translation plus the quaternion
(``qw, qx, qy, qz``), and the dual quaternion (``rw, rx, ry, rz, dw, dx, dy, dz``).
Frames are named (``T_gripper_camera``: the camera's pose in the gripper frame); when
the poses came from a ROS bag, each transform also records its ROS frames
(``parent_frame``, ``child_frame``: the pose of child in parent).  :func:`read_result`
reads both files back.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from .. import _core
from .._version import __version__
from ..errors import DualQuatError, PoseFileError
from ..io._atomic import atomic_writer
from ..io._text import read_text
from .result import HandEyeResult

__all__ = ["parse_yaml", "read_result", "render_result", "result_to_dict", "to_yaml", "write_result"]

_FRAME_MEANING = {
    "T_gripper_camera": "pose of the camera in the gripper (flange) frame",
    "T_base_target": "pose of the calibration target in the robot base frame",
    "T_base_camera": "pose of the camera in the robot base frame",
    "T_gripper_target": "pose of the calibration target in the gripper (flange) frame",
}


def _transform(T: np.ndarray) -> dict[str, Any]:
    dq = _core.mattodq(T)
    t = T[:3, 3]
    return {
        "matrix_row_major": [[float(v) for v in row] for row in T],
        "translation": {"x": float(t[0]), "y": float(t[1]), "z": float(t[2])},
        "quaternion": {k: float(v) for k, v in zip(("qw", "qx", "qy", "qz"), dq[:4], strict=True)},
        "dual_quaternion": {
            k: float(v) for k, v in zip(("rw", "rx", "ry", "rz", "dw", "dx", "dy", "dz"), dq, strict=True)
        },
    }


def result_to_dict(
    result: HandEyeResult,
    *,
    inputs: Sequence[str] = (),
    length_unit: str = "m",
    frames: Mapping[str, tuple[str, str]] | None = None,
) -> dict[str, Any]:
    """The result as JSON-ready Python values (see the module docstring).

    `frames` gives the ROS frames ``(parent, child)`` of ``"X"`` and ``"Y"`` when the
    poses came from a bag (:func:`dualquat.io.ros.result_frames`); they are recorded as
    ``parent_frame`` and ``child_frame`` of each transform.
    """

    def named(key: str) -> dict[str, str]:
        if not frames or key not in frames:
            return {}
        parent, child = frames[key]
        return {"parent_frame": parent, "child_frame": child}

    out: dict[str, Any] = {
        "dualquat_version": __version__,
        "created": datetime.now(UTC).isoformat(timespec="seconds"),
        "inputs": list(inputs),
        "setup": result.setup,
        "method": result.method,
        "length_unit": length_unit,
        "X": {
            "frame": result.X_frame,
            "meaning": _FRAME_MEANING.get(result.X_frame, ""),
            **named("X"),
            **_transform(result.X),
        },
    }
    if result.Y is not None:
        out["Y"] = {
            "frame": result.Y_frame,
            "meaning": _FRAME_MEANING.get(result.Y_frame, ""),
            **named("Y"),
            **_transform(result.Y),
        }
    if result.X_sigma is not None:
        out["uncertainty_1sigma"] = {
            "X": {"rotation_deg": result.X_sigma.rotation_deg, "translation": result.X_sigma.translation},
            "Y": None
            if result.Y_sigma is None
            else {"rotation_deg": result.Y_sigma.rotation_deg, "translation": result.Y_sigma.translation},
            "meaning": "expected RMS of the rotation error angle and of the translation error length",
        }
    if result.time_offset is not None:
        out["time_offset"] = {
            "seconds": result.time_offset,
            "sigma_seconds": result.time_offset_sigma,
            "meaning": "camera clock minus robot clock: the camera sample at t pairs with the robot pose at t - offset",
        }
    if result.camera_scale is not None:
        sigma = result.camera_scale_sigma
        out["camera_scale"] = {
            "factor": result.camera_scale,
            "sigma": sigma,
            "source": "given" if sigma == 0.0 else "estimated",
            "meaning": "t_camera_metric = factor * t_camera_file: the camera file's translations times the factor are "
            "in length_unit",
        }
    if result.noise is not None:
        out["estimated_noise"] = {
            "camera_rotation_rad": result.noise.camera_rotation,
            "robot_rotation_rad": result.noise.robot_rotation,
            "translation": result.noise.translation,
        }
        if result.camera_scale is not None and result.camera_scale_sigma != 0.0:
            out["estimated_noise"]["translation_unit"] = "the camera file's unit (t_camera_file)"
    if result.noise_model is not None:
        model = result.noise_model
        out["noise_model"] = {
            "components": list(model.names),
            "levels": model.levels,
            "given_covariances": []
            if model.given is None
            else [side for side, c in (("camera", model.given.camera), ("robot", model.given.robot)) if c is not None],
            "meaning": "standard deviations per axis: rotations in rad, lengths in length_unit, "
            "'given covariances' a factor on their sigmas",
        }
    if result.undetermined is not None:
        out["undetermined_direction"] = [float(v) for v in result.undetermined]
    if result.convention_hint is not None:
        out["convention_hint"] = str(result.convention_hint)
    if result.warnings:
        out["warnings"] = list(result.warnings)
    # From images, a view without a PnP pose has no pose residual (NaN): null in the file,
    # left out of the RMS.
    finite = np.isfinite(result.residual_rotation_deg)
    out["residuals"] = {
        "rms_rotation_deg": _finite_or_none(np.sqrt(np.mean(result.residual_rotation_deg[finite] ** 2))),
        "rms_translation": _finite_or_none(np.sqrt(np.mean(result.residual_translation[finite] ** 2))),
        "per_pose": [
            {"index": i, "rotation_deg": _finite_or_none(r), "translation": _finite_or_none(t), "inlier": bool(k)}
            for i, (r, t, k) in enumerate(
                zip(result.residual_rotation_deg, result.residual_translation, result.inliers, strict=True)
            )
        ],
    }
    if result.images is not None:
        out["images"] = _images_dict(result)
    out["inliers"] = [bool(k) for k in result.inliers]
    out["outliers"] = [int(i) for i in np.flatnonzero(~result.inliers)]
    if result.repairs is not None:
        out["input_repairs"] = {
            **result.repairs.as_dict(),
            "meaning": "poses whose rotation was off a rotation by at most `limit` (max|R^T R - I|, |det R - 1|, "
            "or | |q|^2 - 1 |: what printing with a few digits causes) and was replaced by the nearest one",
        }
    d = result.diagnostics
    out["diagnostics"] = {
        "n_motions": d.n_motions,
        "min_rotation_deg": d.min_rotation_deg,
        "median_rotation_deg": d.median_rotation_deg,
        "max_rotation_deg": d.max_rotation_deg,
        "axis_spread": d.axis_spread,
        "warnings": list(d.warnings),
    }
    return out


def _finite_or_none(v: float) -> float | None:
    return float(v) if math.isfinite(float(v)) else None


def _images_dict(result: HandEyeResult) -> dict[str, Any]:
    """The calibration from images: pixel noise, intrinsics, robot noise and every image's status and RMS."""
    info = result.images
    cam = info.camera
    sigma = info.camera_sigma
    known = info.X_sigma_known_intrinsics
    rms = result.reprojection_rms
    assert rms is not None
    return {
        "pixel_noise_px": result.pixel_noise,
        "robot_noise": {"rotation_rad": info.robot_noise[0], "translation": info.robot_noise[1]},
        "intrinsics": {
            "source": info.intrinsics_source,
            "image_size": {"width": info.image_size[0], "height": info.image_size[1]},
            "values": {n: float(v) for n, v in zip(cam.parameter_names, cam.parameters, strict=True)},
            "sigma": None if sigma is None else {n: float(v) for n, v in zip(cam.parameter_names, sigma, strict=True)},
        },
        "X_sigma_known_intrinsics": None
        if known is None
        else {"rotation_deg": known.rotation_deg, "translation": known.translation},
        "per_image": [
            {
                "index": k,
                "image": info.names[k],
                "status": info.status[k],
                "points": len(info.detections[k].ids),
                "reprojection_rms_px": _finite_or_none(rms[k]),
                "pnp_rms_px": _finite_or_none(info.pnp_rms[k]),
            }
            for k in range(len(info.names))
        ],
        "warnings": list(info.warnings),
    }


def _yaml_scalar(v: Any) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return ".nan"
        if math.isinf(v):
            return ".inf" if v > 0 else "-.inf"
        return repr(v)
    return json.dumps(str(v), ensure_ascii=False)  # a double-quoted YAML string


def _yaml_lines(v: Any, indent: int) -> list[str]:
    pad = " " * indent
    if isinstance(v, dict):
        lines = []
        for k, item in v.items():
            if isinstance(item, list) and all(not isinstance(x, dict | list) for x in item):
                lines.append(f"{pad}{k}: [{', '.join(_yaml_scalar(x) for x in item)}]")
            elif isinstance(item, dict | list) and item:
                lines.append(f"{pad}{k}:")
                lines.extend(_yaml_lines(item, indent + 2))
            elif isinstance(item, dict):
                lines.append(f"{pad}{k}: {{}}")
            else:
                lines.append(f"{pad}{k}: {_yaml_scalar(item)}")
        return lines
    if isinstance(v, list):
        if all(not isinstance(x, dict | list) for x in v):
            return [f"{pad}[{', '.join(_yaml_scalar(x) for x in v)}]"]
        lines = []
        for item in v:
            sub = _yaml_lines(item, indent + 2)
            lines.append(f"{pad}- {sub[0].lstrip()}")
            lines.extend(sub[1:])
        return lines
    return [f"{pad}{_yaml_scalar(v)}"]


def to_yaml(data: dict[str, Any]) -> str:
    """A small YAML emitter for the result's plain values (dicts, lists, numbers, strings)."""
    return "\n".join(_yaml_lines(data, 0)) + "\n"


def _first_non_finite(v: Any, where: str = "") -> str | None:
    """The key path of the first NaN or inf float in nested dicts and lists, or None."""
    if isinstance(v, float):
        return None if math.isfinite(v) else where or "the top level"
    items = v.items() if isinstance(v, dict) else enumerate(v) if isinstance(v, list) else ()
    for k, item in items:
        found = _first_non_finite(item, f"{where}.{k}" if isinstance(k, str) else f"{where}[{k}]")
        if found is not None:
            return found
    return None


def render_result(path: str | Path, data: dict[str, Any]) -> str:
    """The text of the result file: JSON for ``.json``, YAML for ``.yaml`` / ``.yml``.

    Raises
    ------
    DualQuatError
        For another extension, or a NaN or inf anywhere in `data` (JSON has no such
        numbers, and a result holding one is no result): the message names the key.
    """
    bad = _first_non_finite(data)
    if bad is not None:
        raise DualQuatError(f"The result holds NaN or inf at {bad.lstrip('.')}: not written.")
    suffix = Path(path).suffix.lower()
    if suffix == ".json":
        return json.dumps(data, indent=2, ensure_ascii=False, allow_nan=False) + "\n"
    if suffix in (".yaml", ".yml"):
        return to_yaml(data)
    raise DualQuatError(f"Expected the result file to end in .json, .yaml or .yml, got {str(path)!r}.")


def write_result(
    path: str | Path, data: dict[str, Any], *, protect: Sequence[str | Path] = (), overwrite: bool = True
) -> str:
    """Write the result dict as JSON (``.json``) or YAML (``.yaml`` / ``.yml``), atomically; return the format."""
    text = render_result(path, data)
    with atomic_writer(path, overwrite=overwrite, protect=tuple(protect)) as f:
        f.write(text)
    return "json" if Path(path).suffix.lower() == ".json" else "yaml"


_YAML_WORDS: dict[str, Any] = {
    "null": None,
    "true": True,
    "false": False,
    ".nan": math.nan,
    ".inf": math.inf,
    "-.inf": -math.inf,
}


def _parse_scalar(text: str) -> Any:
    if text in _YAML_WORDS:
        return _YAML_WORDS[text]
    if text.startswith('"'):
        return json.loads(text)
    if text == "{}":
        return {}
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def _parse_flow_list(text: str) -> list[Any]:
    """``[a, b, "c, d"]`` of scalars, as :func:`to_yaml` writes it."""
    body = text[1:-1].strip()
    items: list[Any] = []
    decoder = json.JSONDecoder()
    pos = 0
    while pos < len(body):
        if body[pos] == '"':
            value, end = decoder.raw_decode(body, pos)
            items.append(value)
        else:
            end = body.find(",", pos)
            end = len(body) if end < 0 else end
            items.append(_parse_scalar(body[pos:end].strip()))
        pos = end
        while pos < len(body) and body[pos] in ", ":
            pos += 1
    return items


def _value(text: str) -> Any:
    return _parse_flow_list(text) if text.startswith("[") and text.endswith("]") else _parse_scalar(text)


def parse_yaml(text: str, where: str = "<yaml>") -> Any:
    """Read back what :func:`to_yaml` writes: block mappings and lists, flow lists of scalars, scalars.

    Not a general YAML reader: anchors, multi-line strings, flow mappings and the like are
    refused (a PoseFileError naming the line).
    """
    lines = [
        (n + 1, line) for n, line in enumerate(text.splitlines()) if line.strip() and not line.lstrip().startswith("#")
    ]
    pos = 0

    def fail(n: int, problem: str) -> PoseFileError:
        return PoseFileError(where, n, problem)

    def indent(line: str) -> int:
        return len(line) - len(line.lstrip(" "))

    def block(level: int) -> Any:
        nonlocal pos
        n, line = lines[pos]
        if line.lstrip().startswith("- ") or line.strip() == "-":
            items = []
            while pos < len(lines) and indent(lines[pos][1]) == level and lines[pos][1].lstrip().startswith("-"):
                n, line = lines[pos]
                rest = line.lstrip()[1:].strip()
                if ":" in rest and not rest.startswith(("[", '"')):
                    # a mapping whose first key shares the "- " line: read it as if indented
                    lines[pos] = (n, " " * (level + 2) + rest)
                    items.append(block(level + 2))
                else:
                    pos += 1
                    items.append(_value(rest))
            return items
        out: dict[str, Any] = {}
        while pos < len(lines) and indent(lines[pos][1]) == level:
            n, line = lines[pos]
            key, sep, rest = line.strip().partition(":")
            if not sep or not key or line.lstrip().startswith("-"):
                raise fail(n, f"expected 'key: value', got {line.strip()!r}")
            rest = rest.strip()
            pos += 1
            if rest:
                out[key] = _value(rest)
            elif pos < len(lines) and indent(lines[pos][1]) > level:
                out[key] = block(indent(lines[pos][1]))
            else:
                out[key] = None
        if pos < len(lines) and indent(lines[pos][1]) > level:
            raise fail(lines[pos][0], "unexpected indentation")
        return out

    if not lines:
        return None
    data = block(indent(lines[0][1]))
    if pos < len(lines):
        raise fail(lines[pos][0], "unexpected indentation")
    return data


def read_result(path: str | Path) -> dict[str, Any]:
    """A result file (JSON, or the YAML :func:`write_result` writes) as the dict :func:`result_to_dict` made.

    Raises
    ------
    PoseFileError
        If the file cannot be read, does not parse, or does not hold a mapping.
    """
    text = read_text(path)
    if Path(path).suffix.lower() in (".yaml", ".yml"):
        data = parse_yaml(text, str(path))
    else:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise PoseFileError(path, exc.lineno, f"not valid JSON: {exc.msg} (column {exc.colno})") from None
    if not isinstance(data, dict):
        raise PoseFileError(path, None, "not a calibration result (expected a mapping at the top)")
    return data
