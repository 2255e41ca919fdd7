"""Per-pose covariance files: one 6 x 6 covariance per pose of a pose file, in the same order.

Formats:

- JSON, as ``dualquat detect`` writes it::

      {"format": "dualquat pose covariances", "version": 1,
       "convention": "R -> R Exp(dw) (dw in the target frame), t -> t + dt (camera frame)",
       "components": ["dwx", "dwy", "dwz", "dtx", "dty", "dtz"],
       "units": {"rotation": "rad", "translation": "m"},
       "poses": [{"covariance": [[6 numbers], ... 6 rows]}, ...]}

  (``"poses"`` may also be a plain list of 6 x 6 lists, and the file a bare such list;
  ``units.translation`` is ``"m"`` or ``"mm"``, metres when absent);
- NumPy ``.npz`` with an array ``covariance`` of shape ``(N, 6, 6)`` (translation in metres
  unless a 0-d array ``translation_unit`` says ``"mm"``).

The covariance is of the perturbation ``(δω, δt)`` in the residual convention of the
hand-eye model: for a camera pose ``T_camera_target``, ``R -> R Exp(δω)`` with δω in the
target's frame and ``t -> t + δt`` in the camera frame; for a robot pose
``T_base_gripper``, δω in the flange frame and δt in the base frame.  Rotations in
radians; lengths in the file's unit, converted to the unit asked for (the translation
block scales with the square of the factor, the cross terms with it).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import PoseFileError
from ._text import read_text
from .series import UNITS, unit_factor

__all__ = ["read_pose_covariances"]

Array = NDArray[np.float64]
PathLike = str | os.PathLike[str]


def _as_stack(path: PathLike, value: Any) -> Array:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise PoseFileError(path, None, "the covariances are not all numbers (expected 6 x 6 per pose)") from None
    if arr.ndim != 3 or arr.shape[1:] != (6, 6) or len(arr) == 0:
        raise PoseFileError(path, None, f"expected one 6 x 6 covariance per pose, got an array of shape {arr.shape}")
    if not np.isfinite(arr).all():
        i = int(np.argmax(~np.isfinite(arr).all(axis=(1, 2))))
        raise PoseFileError(path, None, f"covariance {i} contains NaN or inf")
    return arr


def _rescale(arr: Array, factor: float) -> Array:
    """The covariances of ``(δω, δt)`` with δt multiplied by `factor`."""
    out = np.array(arr)
    out[:, :3, 3:] *= factor
    out[:, 3:, :3] *= factor
    out[:, 3:, 3:] *= factor * factor
    return out


def read_pose_covariances(path: PathLike, *, to_unit: str = "m", n_poses: int | None = None) -> Array:
    """The per-pose covariances ``(N, 6, 6)`` of a covariance file (see the module docstring), lengths in `to_unit`.

    Raises
    ------
    PoseFileError
        For a file that cannot be read, is not one of the formats, holds something
        other than finite 6 x 6 arrays, or (with `n_poses`) holds another number of them.
    """
    if to_unit not in UNITS:
        raise PoseFileError(path, None, f"unknown length unit {to_unit!r} (expected m or mm)")
    unit = "m"
    if Path(path).suffix.lower() == ".npz":
        try:
            with np.load(path, allow_pickle=False) as data:
                if "covariance" not in data:
                    raise PoseFileError(path, None, "an .npz covariance file needs an array named 'covariance'")
                arr = _as_stack(path, data["covariance"])
                if "translation_unit" in data:
                    unit = str(data["translation_unit"])
        except PoseFileError:
            raise
        except (OSError, ValueError) as exc:
            raise PoseFileError(path, None, f"not a readable .npz file ({exc})") from None
    else:
        try:
            data = json.loads(read_text(path))
        except RecursionError:
            raise PoseFileError(path, None, "nested too deeply to be a covariance file") from None
        except json.JSONDecodeError as exc:
            raise PoseFileError(path, exc.lineno, f"not JSON: {exc.msg}") from None
        poses = data.get("poses") if isinstance(data, dict) else data
        if isinstance(data, dict):
            units = data.get("units", {})
            unit = units.get("translation", "m") if isinstance(units, dict) else "m"
        if not isinstance(poses, list):
            raise PoseFileError(path, None, "expected a list of 6 x 6 covariances (or {'poses': [...]})")
        items = [p.get("covariance") if isinstance(p, dict) else p for p in poses]
        arr = _as_stack(path, items)
    if unit not in UNITS:
        raise PoseFileError(path, None, f"unknown translation unit {unit!r} (expected m or mm)")
    if n_poses is not None and len(arr) != n_poses:
        raise PoseFileError(path, None, f"holds {len(arr)} covariances for {n_poses} poses (one per pose, in order)")
    return _rescale(arr, unit_factor(unit, to_unit)) if unit != to_unit else arr
