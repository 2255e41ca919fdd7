"""Hand-eye accuracy: dualquat (auto and every closed form) against OpenCV, side by side.

One run, one table per part, every method on identical data:

1. OpenCV's own synthetic protocol (``modules/calib3d/test/test_calibration_hand_eye.cpp``),
   re-implemented in numpy: its pose generator, 10 poses per trial, its noise (camera
   0.002 rad / 0.005 m and robot 0.001 rad / 0.001 m on the Rodrigues vector and the
   translation), both setups; mean and max X errors per method, and the Cramer-Rao bound
   of that noise model.
2. The physical limit: mean squared X errors at 20 poses divided by the Cramer-Rao bound
   of the same noise model (``dualquat.handeye.model.fisher_information`` at the truth).
3. Outliers: 10 % and 30 % of the camera poses spoiled by 10 degree / 5 cm gross errors.
4. Uncertainty: ``result.X_sigma`` of the default against the observed RMS error.
5. Real data from ``../shared/data/``: MoveIt (eye-to-hand) and camodocal (eye-to-hand,
   with a gross outlier).

dualquat methods: ``calibrate(..., method=m)`` for m in auto, daniilidis, tsai, park,
horaud, andreff, shah, li.  OpenCV: ``cv2.calibrateHandEye`` (TSAI, PARK, HORAUD,
ANDREFF, DANIILIDIS) and ``cv2.calibrateRobotWorldHandEye`` (SHAH, LI); the frame
mappings are checked on exact data before anything is measured.  A method that cannot
be imported (a solver module not written yet) shows ``n/a``.  Targets are printed as
met / NOT met, never asserted; the script exits 0.

    python benchmarks/handeye_accuracy.py              # the full run (about a minute on 2 shared cores)
    python benchmarks/handeye_accuracy.py --quick      # smoke run (about 10 s)
    python benchmarks/handeye_accuracy.py --trials 20  # scaled down
    python benchmarks/handeye_accuracy.py --parts 1 5  # only parts 1 and 5 (the mapping check always runs)
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import re
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from _env import source_state, version

from dualquat import quaternion as quat
from dualquat.handeye import calibrate, simulate
from dualquat.handeye.model import NoiseLevels, fisher_information, pose_residuals

try:
    import cv2
except ImportError:  # pragma: no cover - optional peer
    cv2 = None

ROBOT_NOISE = (0.001, 0.001)  # (rad, m) on T_base_gripper, as in OpenCV's test
CAMERA_NOISE = (0.002, 0.005)  # (rad, m) on T_camera_target
SETUPS = ("eye-in-hand", "eye-to-hand")
SHORT = {"eye-in-hand": "EiH", "eye-to-hand": "EtH"}
DQ_METHODS = ("auto", "daniilidis", "tsai", "park", "horaud", "andreff", "shah", "li")
CV_HAND_EYE = ("TSAI", "PARK", "HORAUD", "ANDREFF", "DANIILIDIS")
CV_ROBOT_WORLD = ("SHAH", "LI")
LABELS = [f"dualquat {m}" for m in DQ_METHODS] + [f"OpenCV {m}" for m in (*CV_HAND_EYE, *CV_ROBOT_WORLD)]
CV_LABELS = [lab for lab in LABELS if lab.startswith("OpenCV")]
AUTO = "dualquat auto"
DATA = Path(__file__).resolve().parents[2] / "shared" / "data"
# Seeds of the scenes (trial k of a part uses base + k).
SEED_PROTOCOL = {"eye-in-hand": 10_000, "eye-to-hand": 20_000}
SEED_GAUSS = {"eye-in-hand": 30_000, "eye-to-hand": 40_000}
PARTS = (1, 2, 3, 4, 5)
MOVEIT_REFERENCE_T = np.array([0.659, -0.249, 0.830])


# -- rigid transforms on (..., 4, 4) arrays ---------------------------------------------


def rigid(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.zeros((*R.shape[:-2], 4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = np.reshape(t, (*R.shape[:-2], 3))
    T[..., 3, 3] = 1.0
    return T


def inverse(T: np.ndarray) -> np.ndarray:
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    return rigid(Rt, -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3]))


def rotation_angle(R: np.ndarray) -> np.ndarray:
    """Rotation angle in radians of ``(..., 3, 3)`` rotations, accurate near 0 and near pi."""
    s = 0.5 * np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)
    c = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    return np.arctan2(np.linalg.norm(s, axis=-1), c)


def x_error(X: np.ndarray, X_true: np.ndarray) -> tuple[float, float]:
    """(rotation angle of R_true^T R in rad, |t - t_true|) of an estimate of X."""
    return (
        float(rotation_angle(X_true[:3, :3].T @ X[:3, :3])),
        float(np.linalg.norm(X[:3, 3] - X_true[:3, 3])),
    )


def mean_transform(Ts: np.ndarray) -> np.ndarray:
    """Chordal mean rotation (eigenvector of sum q q^T) and mean translation of ``(N, 4, 4)`` transforms."""
    q = np.asarray(quat.from_matrix(Ts[:, :3, :3]), dtype=np.float64)
    _, vecs = np.linalg.eigh(q.T @ q)
    return rigid(np.asarray(quat.as_matrix(vecs[:, -1]), dtype=np.float64), Ts[:, :3, 3].mean(axis=0))


def chain_residuals(X: np.ndarray, Y: np.ndarray, G: np.ndarray, C: np.ndarray, setup: str) -> tuple[Any, Any]:
    """Per pose: rotation angle (deg) and translation length of ``Y^-1 G_i X C_i`` (EiH) or ``Y^-1 G_i^-1 X C_i``."""
    H = G if setup == "eye-in-hand" else inverse(G)
    E = inverse(Y) @ H @ X @ C
    return np.degrees(rotation_angle(E[:, :3, :3])), np.linalg.norm(E[:, :3, 3], axis=1)


def station_mean_y(X: np.ndarray, G: np.ndarray, C: np.ndarray, setup: str) -> np.ndarray:
    """Y as the mean of the stations' estimates ``G_i X C_i`` (EiH) or ``G_i^-1 X C_i`` (EtH)."""
    H = G if setup == "eye-in-hand" else inverse(G)
    return mean_transform(H @ X @ C)


# -- the solvers ------------------------------------------------------------------------


def _split(T: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
    return [np.ascontiguousarray(M[:3, :3]) for M in T], [np.ascontiguousarray(M[:3, 3:]) for M in T]


def opencv_hand_eye(G: np.ndarray, C: np.ndarray, setup: str, name: str) -> np.ndarray:
    """X from ``cv2.calibrateHandEye``.

    eye-in-hand: gripper2base = T_base_gripper, target2cam = T_camera_target; the output
    cam2gripper is T_gripper_camera = X.  eye-to-hand (OpenCV's documented use): the
    inverse robot poses T_gripper_base go in as "gripper2base"; the output is T_base_camera = X.
    """
    H = G if setup == "eye-in-hand" else inverse(G)
    R_h, t_h = _split(H)
    R_c, t_c = _split(C)
    R, t = cv2.calibrateHandEye(R_h, t_h, R_c, t_c, method=getattr(cv2, f"CALIB_HAND_EYE_{name}"))
    return rigid(np.asarray(R), np.asarray(t))


def opencv_robot_world(G: np.ndarray, C: np.ndarray, setup: str, name: str) -> np.ndarray:
    """X from ``cv2.calibrateRobotWorldHandEye`` (its equation: world2cam * base2world = gripper2cam * base2gripper).

    eye-in-hand: world2cam = T_camera_target (world = target), base2gripper = T_gripper_base;
    outputs base2world = T_target_base = Y^-1, gripper2cam = T_camera_gripper = X^-1.
    eye-to-hand: world2cam = T_target_camera (OpenCV's "camera" is the target, its "world"
    our camera), base2gripper = T_gripper_base; outputs base2world = T_camera_base = X^-1,
    gripper2cam = T_target_gripper = Y^-1.
    """
    A = C if setup == "eye-in-hand" else inverse(C)
    R_a, t_a = _split(A)
    R_b, t_b = _split(inverse(G))
    R_bw, t_bw, R_gc, t_gc = cv2.calibrateRobotWorldHandEye(
        R_a, t_a, R_b, t_b, method=getattr(cv2, f"CALIB_ROBOT_WORLD_HAND_EYE_{name}")
    )
    base2world = rigid(np.asarray(R_bw), np.asarray(t_bw))
    gripper2cam = rigid(np.asarray(R_gc), np.asarray(t_gc))
    return inverse(gripper2cam) if setup == "eye-in-hand" else inverse(base2world)


class Unavailable(Exception):
    """A method that cannot be called at all in this tree (module not written yet, OpenCV missing)."""


def run_method(label: str, G: np.ndarray, C: np.ndarray, setup: str) -> tuple[np.ndarray, Any]:
    """(X, dualquat result or None) of one method; Unavailable if it cannot be called."""
    lib, name = label.split(" ", 1)
    if lib == "dualquat":
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                res = calibrate(G, C, setup, method=name)
        except (ImportError, AttributeError, NotImplementedError) as exc:
            raise Unavailable(f"{type(exc).__name__}: {exc}") from exc
        return np.asarray(res.X), res
    if cv2 is None:
        raise Unavailable("OpenCV is not installed")
    if name in CV_HAND_EYE:
        return opencv_hand_eye(G, C, setup, name), None
    return opencv_robot_world(G, C, setup, name), None


@dataclass
class Runner:
    """Calls every method on every scene; remembers unavailable methods and failed trials."""

    unavailable: dict[str, str] = field(default_factory=dict)
    failures: dict[str, int] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)

    def __call__(self, label: str, G: np.ndarray, C: np.ndarray, setup: str) -> tuple[np.ndarray | None, Any]:
        if label in self.unavailable:
            return None, None
        start = time.perf_counter()
        try:
            out = run_method(label, G, C, setup)
        except Unavailable as exc:
            self.unavailable[label] = str(exc)
            return None, None
        except Exception:  # a failed trial (degenerate data, a solver bug): counted, shown as NaN
            self.failures[label] = self.failures.get(label, 0) + 1
            return None, None
        finally:
            self.seconds[label] = self.seconds.get(label, 0.0) + time.perf_counter() - start
        return out


# -- the scenes -------------------------------------------------------------------------


# OpenCV's protocol (modules/calib3d/test/test_calibration_hand_eye.cpp, OpenCV 4.x / 5.x),
# re-implemented in numpy.  Its names -> dualquat's: gripper2base = T_base_gripper = G_i,
# target2cam = T_camera_target = C_i; eye-in-hand cam2gripper = T_gripper_camera = X and
# target2base = T_base_target = Y (G_i X C_i = Y); eye-to-hand cam2base = T_base_camera = X
# and target2gripper = T_gripper_target = Y (X C_i = G_i Y).
# generatePose ranges: (theta min, max in degrees, translation component min, max in metres).
PROTOCOL_POSES = {
    "eye-in-hand": {"X": (10.0, 50.0, 0.05, 0.5), "Y": (5.0, 85.0, 0.5, 3.5)},
    "eye-to-hand": {"X": (10.0, 50.0, 0.5, 3.5), "Y": (5.0, 85.0, 0.05, 0.5)},
}
PROTOCOL_ROBOT_POSE = (5.0, 45.0, 0.5, 1.5)
PROTOCOL_POSES_PER_TRIAL = 10


def _skew(v: np.ndarray) -> np.ndarray:
    out = np.zeros((*v.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return out


def rodrigues(rvec: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of rotation vectors ``(..., 3)`` (cv::Rodrigues, vector -> matrix)."""
    rvec = np.asarray(rvec, dtype=np.float64)
    theta = np.linalg.norm(rvec, axis=-1)[..., None, None]
    K = _skew(rvec)
    small = theta < 1e-6
    ts = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(ts) / ts)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(ts)) / ts**2)
    return np.eye(3) + a * K + b * (K @ K)


def rodrigues_vector(R: np.ndarray) -> np.ndarray:
    """Rotation vectors ``(..., 3)``, angle in [0, pi], of rotations ``(..., 3, 3)`` (cv::Rodrigues, matrix -> vector).

    Through the quaternion (Shepperd's choice of the largest component), so it is
    accurate at every angle, pi included.
    """
    R = np.asarray(R, dtype=np.float64)
    r = lambda i, j: R[..., i, j]  # noqa: E731 - a local shorthand
    tr = r(0, 0) + r(1, 1) + r(2, 2)
    cand = np.stack(
        [
            np.stack([1 + tr, r(2, 1) - r(1, 2), r(0, 2) - r(2, 0), r(1, 0) - r(0, 1)], -1),
            np.stack([r(2, 1) - r(1, 2), 1 + r(0, 0) - r(1, 1) - r(2, 2), r(0, 1) + r(1, 0), r(0, 2) + r(2, 0)], -1),
            np.stack([r(0, 2) - r(2, 0), r(0, 1) + r(1, 0), 1 - r(0, 0) + r(1, 1) - r(2, 2), r(1, 2) + r(2, 1)], -1),
            np.stack([r(1, 0) - r(0, 1), r(0, 2) + r(2, 0), r(1, 2) + r(2, 1), 1 - r(0, 0) - r(1, 1) + r(2, 2)], -1),
        ],
        -2,
    )
    pick = np.argmax(np.stack([tr, r(0, 0), r(1, 1), r(2, 2)], -1), axis=-1)
    q = np.take_along_axis(cand, pick[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(q[..., :1] < 0, -q, q)
    n = np.linalg.norm(q[..., 1:], axis=-1)
    small = n < 1e-8
    scale = np.where(small, 2.0 / q[..., 0], 2.0 * np.arctan2(n, q[..., 0]) / np.where(small, 1.0, n))
    return q[..., 1:] * scale[..., None]


def generate_pose(rng: np.random.Generator, theta_deg: tuple[float, float], t_range: tuple[float, float]) -> np.ndarray:
    """One pose drawn as OpenCV's generatePose(..., random_sign=true), as a 4 x 4 transform.

    The axis components are uniform in (-1, 1) each and NOT normalised; theta is uniform
    in ``theta_deg`` times a random sign; rvec = theta * axis (so the rotation angle is
    theta * |axis|, |axis| in [0, sqrt(3)]).  Each translation component is uniform in
    ``t_range`` times its own random sign.  Draws in OpenCV's order.
    """
    axis = rng.uniform(-1.0, 1.0, 3)
    theta = np.radians(rng.uniform(*theta_deg)) * np.copysign(1.0, rng.uniform(-1.0, 1.0))
    t = rng.uniform(*t_range, 3)
    t = t * np.copysign(1.0, rng.uniform(-1.0, 1.0, 3))
    return rigid(rodrigues(theta * axis), t)


def perturb_rodrigues(T: np.ndarray, rng: np.random.Generator, sigma_r: float, sigma_t: float) -> np.ndarray:
    """OpenCV's test noise on ``(N, 4, 4)`` poses: rvec += N(0, sigma_r), t += N(0, sigma_t) per component."""
    n = len(T)
    rvec = rodrigues_vector(T[:, :3, :3]) + rng.normal(0.0, sigma_r, (n, 3))
    return rigid(rodrigues(rvec), T[:, :3, 3] + rng.normal(0.0, sigma_t, (n, 3)))


def protocol_chain(X: np.ndarray, Y: np.ndarray, G: np.ndarray, setup: str) -> np.ndarray:
    """T_camera_target of the chain: X^-1 G^-1 Y (eye-in-hand, G X C = Y) or X^-1 G Y (eye-to-hand, X C = G Y)."""
    H = inverse(G) if setup == "eye-in-hand" else G
    return inverse(X) @ H @ Y


@dataclass(frozen=True)
class ProtocolScene:
    """One trial of OpenCV's protocol in dualquat's names (the attributes ``simulate`` also has)."""

    setup: str
    X: np.ndarray
    Y: np.ndarray
    T_base_gripper_true: np.ndarray
    T_camera_target_true: np.ndarray
    T_base_gripper: np.ndarray  # measured
    T_camera_target: np.ndarray  # measured


def opencv_scene(setup: str, seed: int, noisy: bool = True, n: int = PROTOCOL_POSES_PER_TRIAL) -> ProtocolScene:
    """A trial of OpenCV's synthetic protocol, drawn with numpy ``default_rng``.

    Three independent streams from ``SeedSequence(seed)`` (the poses, the camera noise,
    the robot noise), so that ``noisy=False`` gives the same poses without noise.
    Noise as OpenCV's test adds it: on the camera, rvec(C_i) += N(0, 0.002) and t(C_i) +=
    N(0, 0.005) per component; on the robot, rvec and t += N(0, 0.001): eye-in-hand on
    gripper2base = G_i, eye-to-hand on base2gripper = G_i^-1 (its translation taken from the
    noise-free pose), the measured G_i being the inverse of that.
    """
    poses, cam, rob = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3))
    ranges = PROTOCOL_POSES[setup]
    X = generate_pose(poses, ranges["X"][:2], ranges["X"][2:])
    Y = generate_pose(poses, ranges["Y"][:2], ranges["Y"][2:])
    G = np.stack([generate_pose(poses, PROTOCOL_ROBOT_POSE[:2], PROTOCOL_ROBOT_POSE[2:]) for _ in range(n)])
    C = protocol_chain(X, Y, G, setup)
    G_m, C_m = G, C
    if noisy:
        C_m = perturb_rodrigues(C, cam, *CAMERA_NOISE)
        if setup == "eye-in-hand":
            G_m = perturb_rodrigues(G, rob, *ROBOT_NOISE)
        else:
            G_m = inverse(perturb_rodrigues(inverse(G), rob, *ROBOT_NOISE))
    return ProtocolScene(setup, X, Y, G, C, G_m, C_m)


# -- the Cramer-Rao bound of a pose-noise model, numerically ------------------------------


@dataclass(frozen=True)
class PoseNoiseModel:
    """Gaussian noise on the coordinates of every measured pose.

    chart "rodrigues": the noise is added to the Rodrigues vector and to the translation
    (OpenCV's test); chart "body": ``R -> R Exp(dw)``, ``t -> t + dt`` (dualquat's simulator).
    ``robot_on_inverse``: in eye-to-hand the robot's noise is on ``G_i^-1`` (OpenCV's test).
    """

    chart: str
    robot_on_inverse: bool
    robot: tuple[float, float] = ROBOT_NOISE
    camera: tuple[float, float] = CAMERA_NOISE

    def weights(self) -> np.ndarray:
        """Inverse variances of the 12 coordinates of a pose pair: robot (rot, t), camera (rot, t)."""
        s = np.repeat([self.robot[0], self.robot[1], self.camera[0], self.camera[1]], 3)
        return 1.0 / s**2


OPENCV_NOISE_MODEL = PoseNoiseModel("rodrigues", robot_on_inverse=True)
SIMULATOR_NOISE_MODEL = PoseNoiseModel("body", robot_on_inverse=False)


def _perturbed(T: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``[R Exp(d[:3]), t + d[3:]]`` (the manifold perturbation of refine.py)."""
    return rigid(T[..., :3, :3] @ rodrigues(d[..., :3]), T[..., :3, 3] + d[..., 3:])


def _coordinates(T: np.ndarray, T_ref: np.ndarray, chart: str) -> np.ndarray:
    """``(N, 6)`` noise coordinates of poses T near T_ref: (rotation, translation) in the chart."""
    if chart == "body":
        rot = rodrigues_vector(np.swapaxes(T_ref[:, :3, :3], -1, -2) @ T[:, :3, :3])
    else:  # the Rodrigues vector, on the branch nearest the reference's (continuous at pi)
        rot = rodrigues_vector(T[:, :3, :3])
        ref = rodrigues_vector(T_ref[:, :3, :3])
        theta = np.linalg.norm(rot, axis=1, keepdims=True)
        alt = rot * (1.0 - 2.0 * np.pi / np.maximum(theta, 1e-300))
        flip = np.linalg.norm(alt - ref, axis=1) < np.linalg.norm(rot - ref, axis=1)
        rot = np.where(flip[:, None], alt, rot)
    return np.concatenate([rot, T[:, :3, 3]], axis=1)


def protocol_fisher(
    X: np.ndarray, Y: np.ndarray, G: np.ndarray, setup: str, model: PoseNoiseModel, step: float = 1e-5
) -> np.ndarray:
    """Fisher information ``(12 + 6N, 12 + 6N)`` of (X, Y, true G_1..G_N) under ``model``, at the given truth.

    Parameters: manifold perturbations ``(alpha, a)`` of X, ``(beta, b)`` of Y (as in
    ``refine.fisher_information``) and of every true robot pose G_i (nuisance).
    Measurements: every measured robot pose (``G_i``, or ``G_i^-1`` when the model puts
    the robot's noise there) and camera pose ``C_i`` in the model's noise coordinates.
    The Jacobian is taken by central finite differences; F = J^T W J with W the inverse
    noise variances.  The bound for X is the (0:6, 0:6) block of ``inv(F)``.
    """
    n = len(G)
    inv_robot = model.robot_on_inverse and setup == "eye-to-hand"
    C_ref = protocol_chain(X, Y, G, setup)
    H_ref = inverse(G) if inv_robot else G

    def coords(Xp: np.ndarray, Yp: np.ndarray, Gp: np.ndarray) -> np.ndarray:
        Hp = inverse(Gp) if inv_robot else Gp
        Cp = protocol_chain(Xp, Yp, Gp, setup)
        return np.concatenate(
            [_coordinates(Hp, H_ref, model.chart), _coordinates(Cp, C_ref, model.chart)], axis=1
        )  # (N, 12)

    J = np.zeros((n, 12, 12 + 6 * n))
    for j in range(12):
        d = np.zeros(6)
        d[j % 6] = step
        if j < 6:
            plus, minus = coords(_perturbed(X, d), Y, G), coords(_perturbed(X, -d), Y, G)
        else:
            plus, minus = coords(X, _perturbed(Y, d), G), coords(X, _perturbed(Y, -d), G)
        J[:, :, j] = (plus - minus) / (2 * step)
    for j in range(6):  # pose i's measurements depend on G_i alone: perturb all at once
        d = np.zeros((n, 6))
        d[:, j] = step
        diff = (coords(X, Y, _perturbed(G, d)) - coords(X, Y, _perturbed(G, -d))) / (2 * step)
        J[np.arange(n), :, 12 + 6 * np.arange(n) + j] = diff
    return np.einsum("nka,k,nkb->ab", J, model.weights(), J)


def x_bound(F: np.ndarray) -> tuple[float, float]:
    """(trace of the rotation block, trace of the translation block) of X in ``inv(F)``."""
    cov = np.linalg.inv(F)
    return float(np.trace(cov[0:3, 0:3])), float(np.trace(cov[3:6, 3:6]))


def check_numeric_bound(scenes: int = 3) -> float:
    """Largest relative difference of the X-block traces of the numeric bound and ``fisher_information``.

    On dualquat-simulator scenes with the simulator's noise model (body-frame rotation,
    additive translation, on G_i itself), where both describe the same model; both at
    the true poses.
    """
    worst = 0.0
    noise = NoiseLevels.from_sides(ROBOT_NOISE, CAMERA_NOISE)
    for setup in SETUPS:
        for k in range(scenes):
            sim = simulate(setup, PROTOCOL_POSES_PER_TRIAL, seed=98_000 + k)
            G, C = sim.T_base_gripper_true, sim.T_camera_target_true
            ours = np.array(x_bound(protocol_fisher(sim.X, sim.Y, G, setup, SIMULATOR_NOISE_MODEL)))
            theirs = np.array(x_bound(fisher_information(sim.X, sim.Y, G, C, setup, noise)))
            worst = max(worst, float(np.max(np.abs(ours / theirs - 1.0))))
    return worst


def gauss_scene(setup: str, seed: int, outlier_fraction: float = 0.0) -> Any:
    return simulate(
        setup,
        20,
        robot_noise=ROBOT_NOISE,
        camera_noise=CAMERA_NOISE,
        outlier_fraction=outlier_fraction,
        outlier_rotation_deg=10.0,
        outlier_translation=0.05,
        seed=seed,
    )


# -- output -----------------------------------------------------------------------------


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]

    def line(cells: list[str]) -> str:
        return "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)) + " |"

    return "\n".join([line(header), "|" + "|".join("-" * (w + 2) for w in widths) + "|", *map(line, rows)])


def fmt(x: float | None, digits: int = 3) -> str:
    """`x` with `digits` significant digits, "n/a" for None / NaN."""
    if x is None or not np.isfinite(x):
        return "n/a"
    return f"{x:.{digits}g}"


def ratio_text(x: float) -> str:
    return "n/a" if not np.isfinite(x) else f"{x:.2f}"


def verdict(ok: bool) -> str:
    return "met" if ok else "NOT met"


def progress(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def header_lines(argv_text: str) -> list[str]:
    import scipy

    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    cv = cv2.__version__ if cv2 is not None else "not installed"
    return [
        f"{now}: python benchmarks/handeye_accuracy.py {argv_text}".rstrip(),
        f"dualquat {version('dualquat')} ({source_state()}), numpy {np.__version__}, scipy {scipy.__version__}, "
        f"OpenCV {cv}; Python {platform.python_version()}, {platform.machine()}, os.cpu_count() = {os.cpu_count()}",
    ]


# -- part 0: the OpenCV frame mappings on exact data -----------------------------------


def check_mappings(runner: Runner) -> None:
    print("\n## Frame mappings on exact data (OpenCV protocol scenes without noise, 3 per setup)\n")
    worst: dict[str, float] = {}
    for setup in SETUPS:
        for k in range(3):
            sim = opencv_scene(setup, 99_000 + k, noisy=False)
            for label in LABELS:
                X, _ = runner(label, sim.T_base_gripper, sim.T_camera_target, setup)
                if X is None:
                    continue
                r, t = x_error(X, sim.X)
                worst[label] = max(worst.get(label, 0.0), r, t)
    rows = []
    for label in LABELS:
        if label in runner.unavailable:
            rows.append([label, "n/a", "unavailable"])
        elif label not in worst:
            rows.append([label, "n/a", "failed"])
        else:
            rows.append([label, f"{worst[label]:.1e}", "ok" if worst[label] < 1e-8 else "NOT < 1e-8"])
    print(markdown_table(["method", "max X error (rad or m)", "< 1e-8"], rows))
    cv_ok = all(worst.get(lab, 1.0) < 1e-8 for lab in CV_LABELS if lab not in runner.unavailable)
    print()
    print("mapping checked" if cv_ok else "mapping NOT checked: an OpenCV mapping is off on exact data")


# -- part 1: OpenCV's protocol ----------------------------------------------------------


def paired_gain_se(a: np.ndarray, b: np.ndarray) -> float:
    """Standard error (in %) of ``1 - mean(a) / mean(b)`` over paired trials (delta method)."""
    ok = np.isfinite(a) & np.isfinite(b)
    a, b = a[ok], b[ok]
    ratio = a.mean() / b.mean()
    return float(100.0 * np.std(a - ratio * b, ddof=1) / np.sqrt(len(a)) / b.mean())


def part1(runner: Runner, trials: int) -> dict[str, Any]:
    n = PROTOCOL_POSES_PER_TRIAL
    print(f"\n## 1. OpenCV's synthetic protocol: {n} poses, {trials} trials per setup\n")
    errs = {s: {lab: np.full((trials, 2), np.nan) for lab in LABELS} for s in SETUPS}
    angles = {s: np.zeros((trials, 2)) for s in SETUPS}  # X's actual rotation angle, largest robot-pose angle
    crb_dq = {s: np.zeros((trials, 2)) for s in SETUPS}
    crb_cv = {s: np.zeros((trials, 2)) for s in SETUPS}
    rejected = dict.fromkeys(SETUPS, 0)
    trials_rejecting = dict.fromkeys(SETUPS, 0)
    noise = NoiseLevels.from_sides(ROBOT_NOISE, CAMERA_NOISE)
    known = {s: np.full((trials, 2), np.nan) for s in SETUPS}
    n_known = min(trials, 30)
    bound_check = check_numeric_bound()
    for setup in SETUPS:
        for k in range(trials):
            sc = opencv_scene(setup, SEED_PROTOCOL[setup] + k)
            G, C = sc.T_base_gripper, sc.T_camera_target
            angles[setup][k] = np.degrees(rotation_angle(sc.X[:3, :3])), np.degrees(rotation_angle(G[:, :3, :3])).max()
            crb_dq[setup][k] = x_bound(fisher_information(sc.X, sc.Y, G, C, setup, noise))
            crb_cv[setup][k] = x_bound(protocol_fisher(sc.X, sc.Y, sc.T_base_gripper_true, setup, OPENCV_NOISE_MODEL))
            for label in LABELS:
                X, res = runner(label, G, C, setup)
                if X is not None:
                    errs[setup][label][k] = x_error(X, sc.X)
                if label == AUTO and res is not None:
                    rejected[setup] += int(np.sum(~np.asarray(res.inliers)))
                    trials_rejecting[setup] += int(not np.all(res.inliers))
            if k < n_known and AUTO not in runner.unavailable:
                try:
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        res = calibrate(G, C, setup, noise=noise)
                    known[setup][k] = x_error(np.asarray(res.X), sc.X)
                except Exception:  # diagnostic only
                    pass
            if (k + 1) % 10 == 0:
                progress(f"  part 1 {setup}: {k + 1}/{trials}")

    def span(values: np.ndarray) -> str:
        return f"{values.min():.1f}-{values.max():.1f} (median {np.median(values):.1f})"

    def pose_text(r: tuple[float, float, float, float]) -> str:
        return f"theta {r[0]:g}-{r[1]:g} deg, t {r[2]:g}-{r[3]:g} m"

    eih, eth = PROTOCOL_POSES["eye-in-hand"], PROTOCOL_POSES["eye-to-hand"]
    text = [
        "Scenes: modules/calib3d/test/test_calibration_hand_eye.cpp re-implemented in numpy (default_rng, seeds",
        f"{SEED_PROTOCOL['eye-in-hand']} + k and {SEED_PROTOCOL['eye-to-hand']} + k).  generatePose: axis components"
        " uniform in (-1, 1), not normalised; theta",
        "uniform in [min, max] times a random sign; rvec = theta * axis; each translation component uniform in",
        "[min, max] times its own random sign.",
        f"- eye-in-hand: X = cam2gripper = T_gripper_camera ({pose_text(eih['X'])}),",
        f"  Y = target2base = T_base_target ({pose_text(eih['Y'])}),",
        f"  G_i = gripper2base = T_base_gripper ({pose_text(PROTOCOL_ROBOT_POSE)}), C_i = target2cam = X^-1 G_i^-1 Y.",
        f"- eye-to-hand: X = cam2base = T_base_camera ({pose_text(eth['X'])}),",
        f"  Y = target2gripper = T_gripper_target ({pose_text(eth['Y'])}), G_i as above, C_i = X^-1 G_i Y.",
        "- X's actual rotation angle is theta * |axis|, |axis| in [0, sqrt(3)] (the axis is not normalised), so it is",
        f"  not 10-50 degrees: over the trials {span(angles['eye-in-hand'][:, 0])} deg eye-in-hand,",
        f"  {span(angles['eye-to-hand'][:, 0])} deg eye-to-hand; likewise the robot poses' angles (theta 5-45 deg)"
        f" reach {angles['eye-in-hand'][:, 1].max():.1f} / {angles['eye-to-hand'][:, 1].max():.1f} deg.",
        f"- noise as OpenCV's test adds it: camera rvec(C_i) += N(0, {CAMERA_NOISE[0]:g}) per component (back through"
        f" Rodrigues), t(C_i) +=",
        f"  N(0, {CAMERA_NOISE[1]:g}); robot rvec += N(0, {ROBOT_NOISE[0]:g}), t += N(0, {ROBOT_NOISE[1]:g}) per"
        " component: eye-in-hand on G_i, eye-to-hand on",
        "  base2gripper = G_i^-1 (its t from the noise-free pose), G_i = the inverse of that.",
        "- errors: the angle of R_true^T R_est (OpenCV's test takes |rvec_true - rvec_est|), and |t_est - t_true|.",
    ]
    print("\n".join(text) + "\n")
    rows = []
    for label in LABELS:
        row = [label]
        for setup in SETUPS:
            e = errs[setup][label]
            ok = np.isfinite(e[:, 0])
            if not ok.any():
                row += ["n/a"] * 6
                continue
            r, t = e[ok, 0], e[ok, 1]
            row += [
                f"{r.mean():.5f}",
                f"{np.degrees(r.mean()):.3f}",
                f"{r.max():.5f}",
                f"{1000 * t.mean():.2f}",
                f"{1000 * t.max():.2f}",
                f"{ok.sum()}/{trials}",
            ]
        rows.append(row)
    head = ["method"]
    for setup in SETUPS:
        s = SHORT[setup]
        head += [f"{s} mean rot [rad]", "[deg]", "max rot [rad]", "mean t [mm]", "max t [mm]", "trials"]
    print(markdown_table(head, rows))
    print(
        "\nOpenCV's own test (simulateDataEyeInHand) writes the eye-in-hand robot noise into a local copy "
        "(T_gripper2base)\nafter the noise-free R/t were pushed, so it runs eye-in-hand without robot noise; "
        "this benchmark applies the\nnoise the protocol states.\n"
    )
    print("targets (dualquat auto against the best OpenCV method, per error):")
    wanted = {"eye-in-hand": (30.0, 25.0), "eye-to-hand": (15.0, 5.0)}
    summary: dict[str, Any] = {}
    for setup in SETUPS:
        e = errs[setup]
        means = {lab: np.nanmean(e[lab], axis=0) for lab in LABELS if np.isfinite(e[lab][:, 0]).any()}
        cv_means = {lab: m for lab, m in means.items() if lab.startswith("OpenCV")}
        if AUTO not in means or not cv_means:
            print(f"  {setup}: n/a")
            continue
        for i, (what, unit_want) in enumerate(zip(("rotation", "translation"), wanted[setup], strict=True)):
            best = min(cv_means, key=lambda lab, i=i: cv_means[lab][i])
            gain = 100.0 * (1.0 - means[AUTO][i] / cv_means[best][i])
            se = paired_gain_se(e[AUTO][:, i], e[best][:, i])
            print(
                f"  {setup:11s} mean {what:11s}: auto {fmt(means[AUTO][i], 4)} vs {best} {fmt(cv_means[best][i], 4)}"
                f" -> {gain:+.1f} % +- {se:.1f} % below (want >= {unit_want:.0f} %)   {verdict(gain >= unit_want)}"
            )
            summary[f"{setup} {what}"] = gain
    print("small clean sets (issue 12): no good pose dropped, never far worse than every OpenCV method")
    for setup in SETUPS:
        kept = trials - trials_rejecting[setup]
        print(
            f"  {setup:11s} trials with no pose rejected: {kept}/{trials} (want >= {trials - trials // 400}/{trials})"
            f"   {verdict(trials_rejecting[setup] <= trials // 400)}"
        )
        e = errs[setup]
        cv = np.stack([e[lab] for lab in CV_LABELS if np.isfinite(e[lab][:, 0]).all()])
        if cv.size and np.isfinite(e[AUTO][:, 0]).all():
            ratio = e[AUTO] / cv.max(axis=0)  # (trials, 2): auto over the worst OpenCV method of the trial
            worst = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
            over = int(np.sum(ratio.max(axis=1) > 2.0))
            print(
                f"  {setup:11s} auto / worst OpenCV method per trial: max {ratio.max():.2f}"
                f" ({'rotation' if worst[1] == 0 else 'translation'}, trial {worst[0]}); trials above 2x: {over}"
                f"   {verdict(over == 0)}"
            )
    if all(np.isfinite(errs[s][AUTO][:, 0]).any() for s in SETUPS):
        worst_r = max(np.nanmax(errs[s][AUTO][:, 0]) for s in SETUPS)
        worst_t = max(np.nanmax(errs[s][AUTO][:, 1]) for s in SETUPS)
        ok = worst_r <= 0.01 and worst_t <= 0.05
        print(
            f"  no auto trial above 0.01 rad or 0.05 m: worst {worst_r:.5f} rad, {worst_t:.5f} m   {verdict(bool(ok))}"
        )
    print("\ndiagnostics (not targets):")
    text = [
        "  Cramer-Rao bounds of X: sqrt(mean over the trials of the trace of X's rotation / translation block)",
        "  - OpenCV's noise model (the one simulated here), numerically: parameters X, Y and the true G_i (nuisance);",
        "    measurements G_i (eye-to-hand: G_i^-1) and C_i in OpenCV's noise coordinates (rvec, t); Jacobian by",
        "    central differences; F = J^T W J at the truth, W the inverse noise variances.  Checked on simulator",
        f"    scenes (body-frame noise, where the two models coincide): within {bound_check:.1e} (relative) of",
        "    fisher_information.",
        "  - dualquat's noise model: fisher_information(X_true, Y_true, G_measured, C_measured) (body-frame rotation,",
        "    additive translation, robot noise on G_i): approximate here, OpenCV's noise differs.",
    ]
    print("\n".join(text))
    for setup in SETUPS:
        e = errs[setup]
        rms = {lab: np.sqrt(np.nanmean(e[lab] ** 2, axis=0)) for lab in LABELS if np.isfinite(e[lab][:, 0]).any()}
        cv_rms = {lab: v for lab, v in rms.items() if lab.startswith("OpenCV")}
        if AUTO not in rms or not cv_rms:
            continue
        br = min(cv_rms, key=lambda lab, c=cv_rms: c[lab][0])
        bt = min(cv_rms, key=lambda lab, c=cv_rms: c[lab][1])
        print(f"  {setup}:")
        for name, crb in (("OpenCV's model", crb_cv[setup]), ("dualquat's model", crb_dq[setup])):
            bound = np.sqrt(crb.mean(axis=0))
            print(
                f"    {name + ':':17s} sqrt(CRB) {bound[0]:.5f} rad, {1000 * bound[1]:.2f} mm; RMS error / sqrt(CRB):"
                f" auto {rms[AUTO][0] / bound[0]:.2f} (rot), {rms[AUTO][1] / bound[1]:.2f} (t);"
                f"\n      best OpenCV {cv_rms[br][0] / bound[0]:.2f} (rot, {br}),"
                f" {cv_rms[bt][1] / bound[1]:.2f} (t, {bt})"
            )
        print(f"    auto rejected {rejected[setup]} of {n * trials} poses (none is an outlier here)")
        ok = np.isfinite(known[setup][:, 0])
        if ok.any():
            m_known = known[setup][ok].mean(axis=0)
            m_auto = np.nanmean(e[AUTO][ok], axis=0)
            m_cv = (
                min(np.nanmean(e[lab][ok], axis=0)[0] for lab in cv_rms),
                min(np.nanmean(e[lab][ok], axis=0)[1] for lab in cv_rms),
            )
            print(
                f"    first {int(ok.sum())} trials, mean errors: auto {m_auto[0]:.5f} rad, {1000 * m_auto[1]:.2f} mm;"
                f" auto given the protocol's nominal noise levels (noise=)\n    {m_known[0]:.5f} rad,"
                f" {1000 * m_known[1]:.2f} mm; best OpenCV {m_cv[0]:.5f} rad, {1000 * m_cv[1]:.2f} mm"
            )
    return summary


# -- parts 2 and 4: Gaussian noise at 20 poses: Cramer-Rao bound, reported sigma ----------


def gauss_trials(runner: Runner, trials: int) -> dict[str, Any]:
    noise = NoiseLevels.from_sides(ROBOT_NOISE, CAMERA_NOISE)
    out: dict[str, Any] = {}
    for setup in SETUPS:
        errs = {lab: np.full((trials, 2), np.nan) for lab in LABELS}
        crb = np.zeros((trials, 2))
        sigma = np.full((trials, 2), np.nan)
        for k in range(trials):
            sim = gauss_scene(setup, SEED_GAUSS[setup] + k)
            F = fisher_information(sim.X, sim.Y, sim.T_base_gripper, sim.T_camera_target, setup, noise)
            cov = np.linalg.inv(F)
            crb[k] = np.trace(cov[0:3, 0:3]), np.trace(cov[3:6, 3:6])
            for label in LABELS:
                X, res = runner(label, sim.T_base_gripper, sim.T_camera_target, setup)
                if X is None:
                    continue
                errs[label][k] = x_error(X, sim.X)
                if label == AUTO and res is not None and res.X_sigma is not None:
                    sigma[k] = np.radians(res.X_sigma.rotation_deg), res.X_sigma.translation
            if (k + 1) % 20 == 0:
                progress(f"  parts 2/4 {setup}: {k + 1}/{trials}")
        out[setup] = {"errs": errs, "crb": crb, "sigma": sigma}
    return out


def part2(gauss: dict[str, Any], trials: int) -> None:
    print(f"\n## 2. The physical limit: 20 poses, Gaussian noise, {trials} trials per setup\n")
    print(
        "MSE / CRB: mean over the trials of the squared X rotation angle (rad^2) and squared translation error,\n"
        "divided by the mean over the same trials of trace(rotation / translation block of inv(F)), F =\n"
        "fisher_information(X_true, Y_true, G_measured, C_measured, setup, NoiseLevels.from_sides(robot, camera)).\n"
        "+- is one standard error of the ratio (from the spread of the squared errors over the trials).\n"
    )
    head = ["method"]
    for setup in SETUPS:
        head += [f"{SHORT[setup]} rot MSE/CRB", f"{SHORT[setup]} t MSE/CRB"]
    rows = []
    for label in LABELS:
        row = [label]
        for setup in SETUPS:
            e = gauss[setup]["errs"][label]
            crb = gauss[setup]["crb"].mean(axis=0)
            ok = np.isfinite(e[:, 0])
            for i in range(2):
                if not ok.any():
                    row.append("n/a")
                    continue
                sq = e[ok, i] ** 2
                se = sq.std(ddof=1) / np.sqrt(ok.sum()) / crb[i] if ok.sum() > 1 else np.nan
                row.append(f"{sq.mean() / crb[i]:.3f} +- {se:.3f}")
        rows.append(row)
    print(markdown_table(head, rows))
    print()
    for setup in SETUPS:
        crb = gauss[setup]["crb"].mean(axis=0)
        print(f"  {setup}: sqrt(CRB) rotation {np.sqrt(crb[0]):.2e} rad, translation {1000 * np.sqrt(crb[1]):.3f} mm")
    print("targets (auto within 1.15x of the bound):")
    for setup in SETUPS:
        e = gauss[setup]["errs"][AUTO]
        crb = gauss[setup]["crb"].mean(axis=0)
        if not np.isfinite(e[:, 0]).any():
            print(f"  {setup}: n/a")
            continue
        ratios = np.nanmean(e**2, axis=0) / crb
        for what, r in zip(("rotation", "translation"), ratios, strict=True):
            print(f"  {setup:11s} {what:11s}: {r:.3f}x   {verdict(r <= 1.15)}")


def part4(gauss: dict[str, Any], trials: int) -> None:
    print(f"\n## 4. Uncertainty: reported 1-sigma of auto against the observed error, {trials} trials, 20 poses\n")
    print(
        "reported: sqrt(mean over trials of X_sigma^2) (X_sigma.rotation_deg, X_sigma.translation: the expected RMS\n"
        "of the rotation error angle and of the translation error length); observed: RMS over the trials of the\n"
        "actual errors.  z: RMS over the trials of error / reported sigma (1 if the sigmas are honest trial by\n"
        "trial).\n"
    )
    rows = []
    verdicts = []
    for setup in SETUPS:
        e = gauss[setup]["errs"][AUTO]
        s = gauss[setup]["sigma"]
        ok = np.isfinite(e[:, 0]) & np.isfinite(s[:, 0])
        for i, (what, scale, unit) in enumerate((("rotation", np.degrees(1.0), "deg"), ("translation", 1000.0, "mm"))):
            if not ok.any():
                rows.append([setup, what, "n/a", "n/a", "n/a", "n/a"])
                continue
            reported = np.sqrt(np.mean(s[ok, i] ** 2))
            observed = np.sqrt(np.mean(e[ok, i] ** 2))
            z = np.sqrt(np.mean((e[ok, i] / s[ok, i]) ** 2))
            ratio = reported / observed
            rows.append(
                [
                    setup,
                    what,
                    f"{reported * scale:.4f} {unit}",
                    f"{observed * scale:.4f} {unit}",
                    f"{ratio:.3f}",
                    f"{z:.3f}",
                ]
            )
            verdicts.append((setup, what, ratio))
    print(markdown_table(["setup", "X error", "reported 1-sigma", "observed RMS", "reported / observed", "z"], rows))
    print("\ntargets (reported / observed within 20 %):")
    for setup, what, ratio in verdicts:
        print(f"  {setup:11s} {what:11s}: {ratio:.3f}   {verdict(abs(ratio - 1.0) <= 0.2)}")


# -- part 3: outliers -----------------------------------------------------------------------


def part3(runner: Runner, gauss: dict[str, Any], trials: int) -> None:
    fractions = (0.1, 0.3)
    print(f"\n## 3. Outliers: 20 poses, gross errors of 10 degrees and 5 cm on the camera poses, {trials} trials\n")
    print(
        "The same scenes and noise as the first trials of part 2 (the simulator's streams are independent), with\n"
        "round(f * 20) camera poses spoiled; the outlier-free RMS is over the same seeds.  RMS X errors in degrees\n"
        "and millimetres; 'x clean' = RMS with outliers / RMS without.\n"
    )
    errs = {(s, f): {lab: np.full((trials, 2), np.nan) for lab in LABELS} for s in SETUPS for f in fractions}
    found = {(s, f): [0, 0, 0, 0] for s in SETUPS for f in fractions}  # outliers flagged, outliers, good rejected, good
    for setup in SETUPS:
        for f in fractions:
            for k in range(trials):
                sim = gauss_scene(setup, SEED_GAUSS[setup] + k, outlier_fraction=f)
                for label in LABELS:
                    X, res = runner(label, sim.T_base_gripper, sim.T_camera_target, setup)
                    if X is None:
                        continue
                    errs[setup, f][label][k] = x_error(X, sim.X)
                    if label == AUTO and res is not None:
                        rejected = ~np.asarray(res.inliers)
                        c = found[setup, f]
                        c[0] += int(np.sum(rejected & sim.outliers))
                        c[1] += int(np.sum(sim.outliers))
                        c[2] += int(np.sum(rejected & ~sim.outliers))
                        c[3] += int(np.sum(~sim.outliers))
                if (k + 1) % 10 == 0:
                    progress(f"  part 3 {setup} {f:.0%}: {k + 1}/{trials}")

    def rms(e: np.ndarray) -> np.ndarray:
        ok = np.isfinite(e[:, 0])
        return np.sqrt(np.mean(e[ok] ** 2, axis=0)) if ok.any() else np.array([np.nan, np.nan])

    for setup in SETUPS:
        head = ["method", "clean rot [deg]", "clean t [mm]"]
        for f in fractions:
            head += [f"{f:.0%} rot [deg]", "x clean", f"{f:.0%} t [mm]", "x clean"]
        rows = []
        for label in LABELS:
            clean = rms(gauss[setup]["errs"][label][:trials])
            row = [label, fmt(np.degrees(clean[0])), fmt(1000 * clean[1])]
            for f in fractions:
                r = rms(errs[setup, f][label])
                row += [
                    fmt(np.degrees(r[0])),
                    ratio_text(r[0] / clean[0]),
                    fmt(1000 * r[1]),
                    ratio_text(r[1] / clean[1]),
                ]
            rows.append(row)
        print(f"### {setup}\n")
        print(markdown_table(head, rows))
        print()
    print("auto's screening (result.inliers against sim.outliers) and targets (RMS within 1.5x of outlier-free):")
    for setup in SETUPS:
        clean = rms(gauss[setup]["errs"][AUTO][:trials])
        for f in fractions:
            c = found[setup, f]
            r = rms(errs[setup, f][AUTO])
            fr = c[0] / c[1] if c[1] else np.nan
            wrong = c[2] / c[3] if c[3] else np.nan
            ratio = r / clean
            cv_rms = {lab: rms(errs[setup, f][lab]) for lab in CV_LABELS}
            cv_rms = {lab: v for lab, v in cv_rms.items() if np.isfinite(v[0])}
            cv_text = ""
            if cv_rms:
                br = min(cv_rms, key=lambda lab, c=cv_rms: c[lab][0])
                bt = min(cv_rms, key=lambda lab, c=cv_rms: c[lab][1])
                cv_text = (
                    f"\n      best OpenCV with outliers: rot {np.degrees(cv_rms[br][0]):.3f} deg ({br}),"
                    f" t {1000 * cv_rms[bt][1]:.2f} mm ({bt}); auto {np.degrees(r[0]):.3f} deg, {1000 * r[1]:.2f} mm"
                )
            print(
                f"  {setup:11s} {f:.0%}: outliers found {c[0]}/{c[1]} ({fr:.1%}), good poses rejected {c[2]}/{c[3]}"
                f" ({wrong:.1%}); RMS x clean rot {ratio[0]:.2f}, t {ratio[1]:.2f}"
                f"   {verdict(bool(np.all(ratio <= 1.5)))}{cv_text}"
            )


def moderate_outlier_scene(setup: str, seed: int, sigmas: float, definition: str) -> tuple[Any, np.ndarray, int]:
    """A 20-pose scene of part 2's noise with one camera pose displaced by `sigmas` sigma of the combined noise.

    ``definition="mahalanobis"``: the displacement is `sigmas` times the unit vector of a random direction in
    the whitened residual space of that pose (its Mahalanobis norm under the true noise model is `sigmas`);
    ``"per-block"``: the rotation turns by `sigmas` times the combined rotation sigma sqrt(s_rc^2 + s_rg^2)
    about a random axis, the translation moves by `sigmas` times sqrt(s_tc^2 + s_tg^2) in a random direction.
    Returns the scene, the displaced camera poses and the displaced pose's index.
    """
    sim = gauss_scene(setup, seed)
    rng = np.random.default_rng(seed + 7_000_000)
    i = int(rng.integers(sim.n_poses))
    var = NoiseLevels.from_sides(ROBOT_NOISE, CAMERA_NOISE).variances()
    if definition == "mahalanobis":
        _, _, Jg = pose_residuals(
            sim.X, sim.Y, sim.T_base_gripper_true[i : i + 1], sim.T_camera_target_true[i : i + 1], setup
        )
        S = np.diag([var[0]] * 3 + [var[1]] * 3) + var[2] * Jg[0][:, :3] @ Jg[0][:, :3].T
        u = rng.standard_normal(6)
        d = sigmas * np.linalg.cholesky(S) @ (u / np.linalg.norm(u))
    else:
        a, b = rng.standard_normal(3), rng.standard_normal(3)
        d = np.concatenate(
            [
                sigmas * np.sqrt(var[0] + var[2]) * a / np.linalg.norm(a),
                sigmas * np.sqrt(var[1]) * b / np.linalg.norm(b),
            ]
        )
    C = np.array(sim.T_camera_target)
    C[i, :3, :3] = C[i, :3, :3] @ np.asarray(quat.as_matrix(quat.from_rotvec(d[:3])), dtype=np.float64)
    C[i, :3, 3] += d[3:]
    return sim, C, i


def part3_moderate(trials: int) -> None:
    sigmas = 8.0
    print(
        f"\n### A single moderate outlier: 20 poses, one camera pose displaced by {sigmas:g} sigma, {trials} trials\n"
    )
    print(
        "Part 2's scenes; 'mahalanobis': the displacement's Mahalanobis norm under the true noise model is 8 (the\n"
        "stricter reading); 'per-block': 8 combined sigmas in rotation and 8 in translation.  Target (issue 12):\n"
        "flagged in at least 90 % of the trials (mahalanobis), no good pose rejected with it.\n"
    )
    for definition in ("mahalanobis", "per-block"):
        for setup in SETUPS:
            flagged = good_lost = 0
            for k in range(trials):
                sim, C, i = moderate_outlier_scene(setup, SEED_GAUSS[setup] + k, sigmas, definition)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    res = calibrate(sim.T_base_gripper, C, setup)
                out = ~np.asarray(res.inliers)
                flagged += int(out[i])
                good_lost += int(np.delete(out, i).any())
            ok = definition != "mahalanobis" or flagged >= 0.9 * trials
            print(
                f"  {definition:11s} {setup:11s}: flagged {flagged}/{trials} ({flagged / trials:.0%}), trials with a"
                f" good pose rejected {good_lost}   {verdict(ok)}"
            )


# -- part 5: real data ---------------------------------------------------------------------


def load_moveit() -> tuple[np.ndarray, np.ndarray]:
    samples = json.loads((DATA / "moveit_eye_to_hand" / "pose_samples.json").read_text())
    G = np.array([s[0] for s in samples], dtype=np.float64)
    C = np.array([s[1] for s in samples], dtype=np.float64)
    return G, C


_MATRIX = re.compile(
    r"^(\w+):\s*!!opencv-matrix\s+rows:\s*(\d+)\s+cols:\s*(\d+)\s+dt:\s*\w+\s+data:\s*\[([^\]]*)\]", re.MULTILINE
)


def load_camodocal() -> tuple[np.ndarray, np.ndarray]:
    """T1_i (tip pose in base) and T2_i (tag pose in camera) from the FileStorage YAML, by regex."""
    text = (DATA / "camodocal_eye_to_hand" / "TransformPairsInput.yml").read_text()
    count = int(re.search(r"^frameCount:\s*(\d+)", text, re.MULTILINE).group(1))
    mats = {}
    for name, rows, cols, data in _MATRIX.findall(text):
        mats[name] = np.array([float(v) for v in data.replace("\n", " ").split(",")]).reshape(int(rows), int(cols))
    G = np.stack([mats[f"T1_{i}"] for i in range(count)])
    C = np.stack([mats[f"T2_{i}"] for i in range(count)])
    return G, C


def part5(runner: Runner) -> None:
    setup = "eye-to-hand"
    print("\n## 5. Real data (../shared/data/)\n")
    try:
        G, C = load_moveit()
    except OSError as exc:
        print(f"MoveIt samples not readable: {exc}")
        G = C = None
    if G is not None:
        print(f"### MoveIt eye-to-hand samples: {len(G)} poses, metres\n")
        X = {lab: runner(lab, G, C, setup) for lab in LABELS}
        closed = [f"OpenCV {m}" for m in ("DANIILIDIS", "PARK", "TSAI")]
        have = [lab for lab in closed if X[lab][0] is not None]
        ref_R = mean_transform(np.stack([X[lab][0] for lab in have]))[:3, :3] if have else None
        spread = max(
            (np.degrees(rotation_angle(X[a][0][:3, :3].T @ X[b][0][:3, :3])) for a in have for b in have if a < b),
            default=np.nan,
        )
        rows = []
        for lab in LABELS:
            Xl, res = X[lab]
            if Xl is None:
                rows.append([lab, "n/a", "n/a", "n/a", "n/a"])
                continue
            d = 1000 * np.linalg.norm(Xl[:3, 3] - MOVEIT_REFERENCE_T)
            ang = np.degrees(rotation_angle(ref_R.T @ Xl[:3, :3])) if ref_R is not None else np.nan
            flagged = str(int(np.sum(~np.asarray(res.inliers)))) if res is not None and lab == AUTO else "-"
            t_text = "(" + ", ".join(f"{v:.4f}" for v in Xl[:3, 3]) + ")"
            rows.append([lab, t_text, f"{d:.2f}", f"{ang:.3f}", flagged])
        print(
            "reference: camera translation (0.659, -0.249, 0.830) m (data README); rotation: the chordal mean of\n"
            f"OpenCV's Daniilidis, Park and Tsai (they agree within {spread:.3f} degrees of each other).\n"
        )
        print(
            markdown_table(
                ["method", "X translation [m]", "to reference [mm]", "rot. to reference [deg]", "flagged"], rows
            )
        )
        Xa = X[AUTO][0]
        print("\ntargets:")
        if Xa is None or ref_R is None:
            print("  n/a")
        else:
            d = 1000 * np.linalg.norm(Xa[:3, 3] - MOVEIT_REFERENCE_T)
            ang = np.degrees(rotation_angle(ref_R.T @ Xa[:3, :3]))
            print(f"  auto translation within 2 mm of the reference: {d:.2f} mm   {verdict(d < 2.0)}")
            print(f"  auto rotation within 0.2 degrees of the closed forms' mean: {ang:.3f} deg   {verdict(ang < 0.2)}")
        print()
    part5_camodocal(runner)


def part5_camodocal(runner: Runner) -> None:
    """The camodocal half of part 5 (also run by benchmarks/handeye_noise.py)."""
    setup = "eye-to-hand"
    try:
        G, C = load_camodocal()
    except (OSError, AttributeError, KeyError) as exc:
        print(f"camodocal pairs not readable: {exc}")
        return
    print(f"### camodocal eye-to-hand pairs: {len(G)} poses, metres\n")
    Xa, res = runner(AUTO, G, C, setup)
    Xp_cv, _ = runner("OpenCV PARK", G, C, setup)
    Xp_dq, res_p = runner("dualquat park", G, C, setup)
    if Xa is None or res is None:
        print("auto: n/a")
        return
    inl = np.asarray(res.inliers)
    flagged = np.flatnonzero(~inl)
    print(f"auto flags {len(flagged)} of {len(G)} poses as outliers: {flagged.tolist()}")
    Ya = np.asarray(res.Y)
    # The camera pose each station implies, G_i Y C_i^-1, against auto's X: how far off the consensus a pose is.
    implied = G @ Ya @ inverse(C)
    off_rot = np.degrees(rotation_angle(np.swapaxes(implied[:, :3, :3], -1, -2) @ Xa[:3, :3]))
    off_t = np.linalg.norm(implied[:, :3, 3] - Xa[:3, 3], axis=1)
    for i in flagged:
        print(
            f"  pose {i}: residual {res.residual_rotation_deg[i]:.2f} deg, {1000 * res.residual_translation[i]:.1f} mm;"
            f" the camera pose it implies (G_i Y C_i^-1) is {off_rot[i]:.1f} deg, {1000 * off_t[i]:.0f} mm off X"
        )
    good = np.asarray(res.inliers)
    print(
        f"  (the same over the inliers: median {np.median(off_rot[good]):.2f} deg,"
        f" {1000 * np.median(off_t[good]):.0f} mm)"
    )
    candidates: list[tuple[str, np.ndarray, np.ndarray]] = []
    if Xp_cv is not None:
        Y_all = station_mean_y(Xp_cv, G, C, setup)
        r_all = chain_residuals(Xp_cv, Y_all, G, C, setup)
        gross = int(np.argmax(r_all[1]))
        print(
            f"gross outlier (largest residual under OpenCV Park): pose {gross}, {r_all[0][gross]:.1f} deg, "
            f"{1000 * r_all[1][gross]:.0f} mm; flagged by auto: {'yes' if gross in flagged else 'NO'}"
        )
        candidates.append(("OpenCV PARK, all poses, Y = mean of all stations", *r_all))
        Y_in = station_mean_y(Xp_cv, G[inl], C[inl], setup)
        candidates.append(
            ("OpenCV PARK, all poses, Y = mean of auto's inlier stations", *chain_residuals(Xp_cv, Y_in, G, C, setup))
        )
        Xp_in, _ = runner("OpenCV PARK", G[inl], C[inl], setup)
        if Xp_in is not None:
            Y2 = station_mean_y(Xp_in, G[inl], C[inl], setup)
            candidates.append(("OpenCV PARK on auto's inliers only", *chain_residuals(Xp_in, Y2, G, C, setup)))
    if res_p is not None:
        candidates.append(("dualquat park (all poses)", res_p.residual_rotation_deg, res_p.residual_translation))
        check = chain_residuals(Xp_dq, np.asarray(res_p.Y), G, C, setup)
        diff = max(
            np.max(np.abs(check[0] - res_p.residual_rotation_deg)),
            np.max(np.abs(check[1] - res_p.residual_translation)),
        )
        print(f"(this script's residuals agree with HandEyeResult's to {diff:.1e})")
    rows = [["dualquat auto", *stats(res.residual_rotation_deg[inl], res.residual_translation[inl])]]
    rows += [[name, *stats(rr[inl], rt[inl])] for name, rr, rt in candidates]
    print(f"\nresiduals over auto's {int(inl.sum())} inliers (Y^-1 G_i^-1 X C_i: angle, length):\n")
    print(markdown_table(["solution", "median rot [deg]", "RMS rot [deg]", "median t [mm]", "RMS t [mm]"], rows))
    print("\ntargets:")
    if Xp_cv is None:
        print("  n/a (OpenCV Park unavailable)")
        return
    print(f"  the gross outlier (pose {gross}) flagged: {verdict(gross in flagged)}")
    a = np.array([float(v) for v in rows[0][1:]])
    for row in rows[1:3]:
        b = np.array([float(v) for v in row[1:]])
        worse = [h for h, x, y in zip(("median rot", "RMS rot", "median t", "RMS t"), a, b, strict=True) if x > y]
        text = "all four no larger" if not worse else "larger: " + ", ".join(worse)
        print(f"  auto's inlier residuals vs {row[0]}: {text}   {verdict(not worse)}")


def stats(rot: np.ndarray, tra: np.ndarray) -> list[str]:
    return [
        f"{np.median(rot):.3f}",
        f"{np.sqrt(np.mean(rot**2)):.3f}",
        f"{1000 * np.median(tra):.2f}",
        f"{1000 * np.sqrt(np.mean(tra**2)):.2f}",
    ]


# -- main ----------------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--trials",
        type=int,
        default=100,
        help="trials per setup of part 1 (default 100); parts 2 and 4 use 2x, part 3 0.5x per outlier fraction",
    )
    parser.add_argument("--quick", action="store_true", help="smoke run: 4 trials (8 in parts 2/4, 2 in part 3)")
    parser.add_argument(
        "--parts",
        type=int,
        nargs="+",
        choices=PARTS,
        default=list(PARTS),
        metavar="P",
        help="run only these parts (1-5, default all); the frame-mapping check always runs",
    )
    args = parser.parse_args(argv)
    trials = 4 if args.quick else max(1, args.trials)
    parts = sorted(set(args.parts))
    start = time.perf_counter()
    for line in header_lines(" ".join(sys.argv[1:] if argv is None else argv)):
        print(line)
    print(
        f"trials: part 1 {trials} per setup, parts 2 and 4 {2 * trials}, part 3 {max(1, trials // 2)} per fraction"
        f" (seeds fixed); parts run: {', '.join(map(str, parts))}"
    )
    runner = Runner()
    check_mappings(runner)
    if 1 in parts:
        part1(runner, trials)
    if {2, 3, 4} & set(parts):
        gauss = gauss_trials(runner, 2 * trials)
        if 2 in parts:
            part2(gauss, 2 * trials)
        if 3 in parts:
            part3(runner, gauss, max(1, trials // 2))
            part3_moderate(2 * trials)
        if 4 in parts:
            part4(gauss, 2 * trials)
    if 5 in parts:
        part5(runner)
    print("\n## Notes\n")
    if runner.unavailable:
        for label, why in runner.unavailable.items():
            print(f"- {label}: n/a ({why})")
    else:
        print("- every method was available")
    if runner.failures:
        print("- failed trials (shown as missing): " + ", ".join(f"{k} {v}" for k, v in runner.failures.items()))
    else:
        print("- no method failed on any trial")
    print("- solver time over the whole run: " + ", ".join(f"{k} {runner.seconds.get(k, 0.0):.1f} s" for k in LABELS))
    print(f"- wall time {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
