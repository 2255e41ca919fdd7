"""The pose-noise models of :func:`dualquat.handeye.simulate` give byte-identical scenes across changes.

Scenes of ``camera_model="pose"`` and ``robot_model="pose"`` (the defaults) are used as
fixed data by the tests, the examples and the benchmarks, so adding pose sources must
not change a single bit of them.  The digests are SHA-256 of the raw float64 / bool
bytes of every array of the scene, recorded with the simulator of commit dcf2135 (before
the PnP camera and the arm were added) on x86-64 Linux with numpy 2.4; a platform whose
libm rounds transcendental functions differently may give other digests (the same scene
to ~1e-16), and then these digests need recording again there, from that commit.
"""

from __future__ import annotations

import hashlib
from typing import Any

import numpy as np
import pytest

from dualquat.handeye.simulation import SimulatedPoses, simulate

FIELDS = ["T_base_gripper", "T_camera_target", "T_base_gripper_true", "T_camera_target_true", "X", "Y", "outliers"]


def fingerprint(sim: SimulatedPoses) -> str:
    h = hashlib.sha256()
    for name in FIELDS:
        h.update(np.ascontiguousarray(getattr(sim, name)).tobytes())
    return h.hexdigest()[:32]


def cases() -> dict[str, tuple[dict[str, Any], str]]:
    stations = simulate("eye-in-hand", 6, seed=5).T_base_gripper_true
    X_eth = simulate("eye-to-hand", 3, seed=99).X
    return {
        "eih-default": ({"setup": "eye-in-hand", "seed": 0}, "95c3eabcd11245666014c7c9351c5266"),
        "eth-default": ({"setup": "eye-to-hand", "seed": 0}, "a79afc262aa79a5a2623ed44f551b79e"),
        "eih-noise-outliers": (
            {
                "setup": "eye-in-hand",
                "n_poses": 30,
                "robot_noise": (0.001, 0.002),
                "camera_noise": (0.003, 0.004),
                "outlier_fraction": 0.2,
                "seed": 7,
            },
            "dbe7a5fe54b9781dd855aa17cda0b62e",
        ),
        "eth-noise-mm": (
            {
                "setup": "eye-to-hand",
                "n_poses": 25,
                "robot_noise": (0.001, 0.001),
                "camera_noise": (0.002, 0.005),
                "units": "mm",
                "seed": 11,
            },
            "5f3591f972b829bed697317ecf8ebc48",
        ),
        "eth-explicit-frames": (
            {"setup": "eye-to-hand", "n_poses": 12, "camera_noise": (0.001, 0.001), "X": X_eth, "seed": 3},
            "4693988cdd360b1075b71e47017675c0",
        ),
        "eih-stations": (
            {"setup": "eye-in-hand", "stations": stations, "robot_noise": (0.002, 0.001), "seed": 13},
            "f71524f2ad37924b698c74ad825ee2a8",
        ),
        "eih-large": (
            {
                "setup": "eye-in-hand",
                "n_poses": 300,
                "robot_noise": (0.001, 0.001),
                "camera_noise": (0.001, 0.001),
                "seed": 2024,
            },
            "c24bfd53e3d88b9e87741de928e58239",
        ),
    }


@pytest.mark.parametrize("name", list(cases()))
def test_pose_models_give_the_recorded_scenes(name: str) -> None:
    kwargs, digest = cases()[name]
    assert fingerprint(simulate(**kwargs)) == digest
