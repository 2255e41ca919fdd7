"""Simulated, unsynchronised robot and camera pose streams with a known clock offset.

:func:`simulate_streams` moves a robot smoothly (sums of sinusoids in the rotation
vector and in the position of the gripper), samples it on the robot's clock at a high
rate and the camera's view of the target on the camera's clock at a low rate, with a
clock offset, timestamp jitter, pose noise on both sides and a few repeated and
out-of-order robot messages, and returns everything, truth included.
:func:`simulate_stop_and_go` records the other way people calibrate: the robot rests
at stations (those of :func:`dualquat.handeye.simulate`) and moves between them, while
both stream.

Clocks: the truth lives on the robot's clock.  The robot samples the trajectory at
``τ_k = k / robot_rate - pad`` and stamps ``τ_k + N(0, robot_jitter²)``; the camera
samples it at ``τ_m = m / camera_rate + phase`` and stamps
``τ_m + time_offset + N(0, camera_jitter²)``.  So ``time_offset`` is the camera clock
minus the robot clock, the convention of :mod:`dualquat.handeye.streams.offset`.

Pose chains are those of :func:`dualquat.handeye.simulate` (which also draws the
default X and Y): eye-in-hand ``T_base_gripper X T_camera_target = Y``; eye-to-hand
``X T_camera_target = T_base_gripper Y``.  Noise is applied as there: rotation in
the body frame ``R Exp(δω)``, translation added, isotropic Gaussian.  ``camera_scale``
(a camera trajectory up to scale, as monocular SLAM gives it) divides every camera
translation by s after the noise: ``t_camera_metric = s * t_camera_file``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..._rigid import invert_rigid
from ..._validation import check_positive
from ...errors import DualQuatError
from ...io import PoseSeries
from ..setups import check_setup
from ..simulation import simulate
from ..simulation._geometry import perturb, rotations, transforms
from .interpolate import PreparedStream

__all__ = ["SimulatedStreams", "simulate_stop_and_go", "simulate_streams"]

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class SimulatedStreams:
    """Two simulated pose streams and the truth behind them (lengths in metres).

    Attributes
    ----------
    robot : PoseSeries
        Measured ``T_base_gripper`` with robot-clock stamps, in file order (a few
        repeated and swapped messages, as real logs have).
    camera : PoseSeries
        Measured ``T_camera_target`` with camera-clock stamps.
    robot_synchronised : PoseSeries
        What a perfectly synchronised robot would have reported: the robot pose
        measured (robot noise, independent draws) at each camera sample's true
        instant, one per camera pose, ``times`` = those instants (robot clock).
        ``calibrate(robot_synchronised.poses, camera.poses, setup)`` is the
        synchronised baseline.
    camera_instants : ndarray, shape (M,)
        True instants (robot clock) of the camera samples.
    X, Y : ndarray, shape (4, 4)
        The truth (as :func:`dualquat.handeye.simulate` names them for `setup`).
    time_offset : float
        Camera clock minus robot clock, seconds.
    setup : str
    seed : int
    rests : ndarray, shape (K, 2) or None
        For :func:`simulate_stop_and_go`: when the robot rests at each station (robot
        clock, seconds); None for a robot that never stops.
    camera_scale : float
        The camera stream's translations are the metric ones divided by this
        (``t_camera_metric = camera_scale * t_camera_file``); 1 for a metric camera.
    """

    robot: PoseSeries
    camera: PoseSeries
    robot_synchronised: PoseSeries
    camera_instants: Array
    X: Array
    Y: Array
    time_offset: float
    setup: str
    seed: int
    rests: Array | None = None
    camera_scale: float = 1.0


class _Trajectory:
    """Gripper poses ``T_base_gripper(τ)``: sinusoids in rotation vector and position."""

    def __init__(self, rng: np.random.Generator, setup: str) -> None:
        n = 3  # sinusoids per coordinate
        self.rot_amp = rng.uniform(0.12, 0.35, size=(n, 3)) * rng.choice([-1.0, 1.0], size=(n, 3))
        self.rot_freq = rng.uniform(0.04, 0.3, size=(n, 3))
        self.rot_phase = rng.uniform(0.0, 2 * np.pi, size=(n, 3))
        self.pos_amp = rng.uniform(0.03, 0.10, size=(n, 3))
        self.pos_freq = rng.uniform(0.04, 0.25, size=(n, 3))
        self.pos_phase = rng.uniform(0.0, 2 * np.pi, size=(n, 3))
        # A flange pointing down over the table (eye-in-hand) or into the workspace.
        self.R0 = rotations(np.array([np.pi, 0.0, 0.0])) if setup == "eye-in-hand" else np.eye(3)
        self.p0 = np.array([0.5, 0.0, 0.45])

    def __call__(self, tau: Array) -> Array:
        arg = 2 * np.pi * self.rot_freq[None] * tau[:, None, None] + self.rot_phase[None]
        rotvec = np.sum(self.rot_amp[None] * np.sin(arg), axis=1)
        arg = 2 * np.pi * self.pos_freq[None] * tau[:, None, None] + self.pos_phase[None]
        pos = self.p0 + np.sum(self.pos_amp[None] * np.sin(arg), axis=1)
        return transforms(self.R0 @ rotations(rotvec), pos)


def _camera_view(setup: str, X: Array, Y: Array, G: Array) -> Array:
    """``T_camera_target`` for gripper poses G: eye-in-hand ``G X C = Y``, eye-to-hand ``X C = G Y``."""
    if setup == "eye-in-hand":
        return invert_rigid(X) @ invert_rigid(G) @ Y
    return invert_rigid(X) @ G @ Y


def _file_unit(C: Array, camera_scale: float) -> Array:
    """Camera poses with their translations divided by the camera scale (the file's unit)."""
    out = np.array(C)
    out[:, :3, 3] /= camera_scale
    return out


def _perturb(rng: np.random.Generator, T: Array, sigma: tuple[float, float]) -> Array:
    n = len(T)
    return perturb(T, sigma[0] * rng.standard_normal((n, 3)), sigma[1] * rng.standard_normal((n, 3)))


def simulate_streams(
    setup: str = "eye-in-hand",
    *,
    duration: float = 40.0,
    robot_rate: float = 500.0,
    camera_rate: float = 20.0,
    time_offset: float = 0.0,
    robot_jitter: float = 2e-4,
    camera_jitter: float = 1e-3,
    robot_noise: tuple[float, float] = (1e-4, 1e-4),
    camera_noise: tuple[float, float] = (2e-3, 1e-3),
    pad: float = 1.0,
    n_repeated: int = 5,
    seed: int = 0,
    noise_seed: int | None = None,
    camera_scale: float = 1.0,
) -> SimulatedStreams:
    """Simulate a robot stream and a camera stream of one smooth motion, with a clock offset.

    Parameters
    ----------
    setup : {"eye-in-hand", "eye-to-hand"}
    duration : float
        Seconds the camera records.
    robot_rate, camera_rate : float
        Sampling rates, Hz.
    time_offset : float
        Camera clock minus robot clock, seconds.
    robot_jitter, camera_jitter : float
        Standard deviations of the timestamp errors, seconds.
    robot_noise, camera_noise : (float, float)
        ``(rotation σ radians, translation σ metres)`` of the pose noise.
    pad : float
        The robot records this many seconds before and after the camera.
    n_repeated : int
        Robot messages repeated (same stamp, same pose), and as many adjacent pairs swapped.
    seed : int
        Seed of everything (X and Y are those of ``simulate(setup, 3, seed=seed)``).
    noise_seed : int, optional
        If given, the seed of the timestamps, the noise and the message order
        instead, so that one trajectory can be measured again with new noise.
    camera_scale : float
        The camera stream's translations are divided by it after the noise
        (``t_camera_metric = camera_scale * t_camera_file``, monocular SLAM); 1 by default.

    Returns
    -------
    SimulatedStreams
    """
    check_setup(setup)
    factor = check_positive(camera_scale, "camera_scale")
    frames = simulate(setup, 3, seed=seed)
    X, Y = np.array(frames.X), np.array(frames.Y)
    traj_rng, time_rng, robot_rng, camera_rng, sync_rng, order_rng = np.random.default_rng(seed).spawn(6)
    if noise_seed is not None:
        time_rng, robot_rng, camera_rng, sync_rng, order_rng = np.random.default_rng([seed, noise_seed]).spawn(5)
    traj = _Trajectory(traj_rng, setup)

    tau_r = np.arange(round((duration + 2 * pad) * robot_rate) + 1) / robot_rate - pad
    tau_c = np.arange(round(duration * camera_rate)) / camera_rate + time_rng.uniform(0, 1 / camera_rate)
    stamps_r = tau_r + robot_jitter * time_rng.standard_normal(len(tau_r))
    stamps_c = tau_c + time_offset + camera_jitter * time_rng.standard_normal(len(tau_c))

    G_true = traj(tau_r)
    G = _perturb(robot_rng, G_true, robot_noise)
    C = _perturb(camera_rng, _camera_view(setup, X, Y, traj(tau_c)), camera_noise)
    G_sync = _perturb(sync_rng, traj(tau_c), robot_noise)

    # Real logs: a few messages repeated, a few adjacent pairs out of order.
    order = np.arange(len(tau_r))
    if n_repeated:
        swap = order_rng.choice(len(order) - 1, size=n_repeated, replace=False)
        order[swap], order[swap + 1] = order[swap + 1], order[swap].copy()
        order = np.insert(order, order_rng.choice(len(order), size=n_repeated, replace=False), order[:n_repeated])
    robot = PoseSeries(G[order], times=stamps_r[order], format="memory")
    camera = PoseSeries(_file_unit(C, factor), times=stamps_c, format="memory")
    robot_sync = PoseSeries(G_sync, times=tau_c, format="memory")
    inst = np.array(tau_c)
    inst.flags.writeable = False
    return SimulatedStreams(
        robot, camera, robot_sync, inst, X, Y, float(time_offset), setup, int(seed), camera_scale=factor
    )


class _StopAndGo:
    """Gripper poses that rest at each station and move to the next with minimum-jerk timing.

    The stations are a stream with two samples each (the start and the end of its rest),
    interpolated as streams are (:class:`~dualquat.handeye.streams.interpolate.PreparedStream`);
    during a move, time is warped by the minimum-jerk profile, so the gripper leaves and
    arrives with no speed and no acceleration.
    """

    def __init__(self, stations: Array, rest: float, move: float) -> None:
        self.rest, self.move = rest, move
        starts = np.arange(len(stations)) * (rest + move)
        self.rests = np.stack([starts, starts + rest], axis=1)
        series = PoseSeries(np.repeat(stations, 2, axis=0), times=self.rests.reshape(-1))
        self.keys = PreparedStream(series, gap_factor=1e12)  # rests and moves alike: no gaps

    def __call__(self, tau: Array) -> Array:
        t = np.clip(tau, self.keys.start, self.keys.end)
        k = np.clip(np.floor(t / (self.rest + self.move)).astype(int), 0, len(self.rests) - 1)
        u = np.clip((t - self.rests[k, 1]) / self.move, 0.0, 1.0)
        moving = (t > self.rests[k, 1]) & (k < len(self.rests) - 1)
        warped = np.where(moving, self.rests[k, 1] + self.move * u**3 * (10 - 15 * u + 6 * u**2), t)
        return self.keys.poses_at(warped)


def simulate_stop_and_go(
    setup: str = "eye-in-hand",
    n_stations: int = 12,
    *,
    rest: float = 2.0,
    move: float = 1.5,
    robot_rate: float = 200.0,
    camera_rate: float = 15.0,
    time_offset: float = 0.0,
    robot_noise: tuple[float, float] = (2e-5, 2e-5),
    camera_noise: tuple[float, float] = (2e-3, 1e-3),
    pad: float = 0.5,
    seed: int = 0,
    camera_scale: float = 1.0,
) -> SimulatedStreams:
    """Simulate a stop-and-go recording: the robot rests at each station and moves to the next.

    The stations are those of ``simulate(setup, n_stations, seed=seed)`` (whose X and Y are
    the truth).  Station k is held over ``[k (rest + move), k (rest + move) + rest]`` (robot
    clock); in between the gripper moves along the SLERP and straight line from one
    station to the next, timed by the minimum-jerk profile ``10 u^3 - 15 u^4 + 6 u^5``.
    The robot streams from ``-pad`` to ``pad`` after the last rest, the camera over the
    same span shifted by `time_offset` (camera clock minus robot clock), both without
    jitter or repeated messages; noise as in :func:`simulate_streams` (the robot's
    default is that of joint encoders, 2e-5 rad and 0.02 mm), and so is `camera_scale`.

    Returns
    -------
    SimulatedStreams
        ``rests`` holds the rest intervals; ``robot_synchronised`` the robot measured at
        the camera's instants.
    """
    check_setup(setup)
    if not (isinstance(n_stations, int) and n_stations >= 2) or not (rest > 0 and move > 0):
        raise DualQuatError("Expected `n_stations` >= 2 and positive `rest` and `move`.")
    factor = check_positive(camera_scale, "camera_scale")
    scene = simulate(setup, n_stations, seed=seed)
    X, Y = np.array(scene.X), np.array(scene.Y)
    traj = _StopAndGo(np.array(scene.T_base_gripper_true), rest, move)
    robot_rng, camera_rng, sync_rng = np.random.default_rng([seed, 1]).spawn(3)
    end = float(traj.rests[-1, 1]) + pad
    tau_r = np.arange(round((end + pad) * robot_rate) + 1) / robot_rate - pad
    tau_c = np.arange(round((end + pad) * camera_rate) + 1) / camera_rate - pad
    G = _perturb(robot_rng, traj(tau_r), robot_noise)
    C = _perturb(camera_rng, _camera_view(setup, X, Y, traj(tau_c)), camera_noise)
    G_sync = _perturb(sync_rng, traj(tau_c), robot_noise)
    inst = np.array(tau_c)
    inst.flags.writeable = False
    rests = np.array(traj.rests)
    rests.flags.writeable = False
    return SimulatedStreams(
        PoseSeries(G, times=tau_r),
        PoseSeries(_file_unit(C, factor), times=tau_c + time_offset),
        PoseSeries(G_sync, times=tau_c),
        inst,
        X,
        Y,
        float(time_offset),
        setup,
        int(seed),
        rests,
        factor,
    )
