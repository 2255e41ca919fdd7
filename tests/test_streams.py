"""Timestamped pose streams: interpolation, gaps, the clock offset, calibration from streams."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from dualquat import dual_quaternion as dq
from dualquat import quaternion as quat
from dualquat.errors import DualQuatError, NonFiniteError, ShapeError
from dualquat.handeye import calibrate
from dualquat.handeye.streams import (
    MAX_STREAM_POSES,
    TimeOffset,
    angular_speed,
    calibrate_streams,
    coarse_time_offset,
    detect_gaps,
    estimate_time_offset,
    interpolate_series,
    pair_streams,
    parse_time_offset,
    simulate_streams,
)
from dualquat.interpolate import power
from dualquat.io import PoseSeries


def _poses(rotvecs: np.ndarray, translations: np.ndarray) -> np.ndarray:
    T = np.zeros((len(rotvecs), 4, 4))
    T[:, :3, :3] = quat.as_matrix(quat.from_rotvec(rotvecs))
    T[:, :3, 3] = translations
    T[:, 3, 3] = 1.0
    return T


def _angle_deg(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    R = np.swapaxes(A[..., :3, :3], -1, -2) @ B[..., :3, :3]
    c = (np.trace(R, axis1=-2, axis2=-1) - 1) / 2
    return np.degrees(np.arccos(np.clip(c, -1, 1)))


AXIS = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
RATE = 0.7  # rad/s
VELOCITY = np.array([0.1, -0.05, 0.02])  # m/s


def _uniform_motion(t: np.ndarray) -> np.ndarray:
    """Rotation about a fixed axis at a constant rate, translation linear in time: SLERP is exact."""
    return _poses(RATE * t[:, None] * AXIS, np.array([0.3, 0.1, 0.5]) + t[:, None] * VELOCITY)


@pytest.fixture(scope="module")
def uniform_stream() -> PoseSeries:
    t = np.sort(np.random.default_rng(3).uniform(0.0, 2.0, 40))
    t = np.concatenate([[0.0], t, [2.0]])
    return PoseSeries(_uniform_motion(t), times=t)


# -- interpolation ----------------------------------------------------------------------


def test_slerp_is_exact_for_uniform_rotation_and_linear_translation(uniform_stream: PoseSeries) -> None:
    q = np.random.default_rng(4).uniform(0.0, 2.0, 100)
    out = interpolate_series(uniform_stream, q)
    np.testing.assert_allclose(out.poses, _uniform_motion(q), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(out.times, q)  # query order kept
    assert out.unit == uniform_stream.unit


def test_sclerp_is_exact_for_a_screw_motion() -> None:
    D = dq.from_rotation_translation(quat.from_rotvec([0.3, -0.4, 0.9]), [0.2, 0.5, -0.1])
    t = np.array([0.0, 0.35, 0.9, 1.2, 2.0, 2.4, 3.0])
    stream = PoseSeries(np.asarray(dq.as_matrix(power(D, t)), dtype=np.float64), times=t)
    q = np.linspace(0.0, 3.0, 37)
    expected = dq.as_matrix(power(D, q))
    out = interpolate_series(stream, q, "sclerp")
    np.testing.assert_allclose(out.poses, expected, rtol=0, atol=1e-12)
    # SLERP + linear translation: same rotations, translations off the screw in between.
    lin = interpolate_series(stream, q, "slerp")
    np.testing.assert_allclose(lin.rotations, expected[:, :3, :3], rtol=0, atol=1e-12)
    assert np.abs(lin.translations - expected[:, :3, 3]).max() > 1e-3
    at_samples = interpolate_series(stream, t, "slerp")
    np.testing.assert_allclose(at_samples.poses, stream.poses, rtol=0, atol=1e-14)


def test_slerp_takes_the_shorter_arc_through_a_half_turn() -> None:
    angles = np.radians([170.0, 190.0])
    T = _poses(angles[:, None] * np.array([0.0, 0.0, 1.0]), np.zeros((2, 3)))
    out = interpolate_series(PoseSeries(T, times=np.array([0.0, 1.0])), [0.5])
    np.testing.assert_allclose(_angle_deg(np.eye(4), out.poses[0]), 180.0, atol=1e-9)


def test_unsorted_and_repeated_samples_are_put_in_order_first(uniform_stream: PoseSeries) -> None:
    rng = np.random.default_rng(5)
    order = rng.permutation(len(uniform_stream))
    order = np.concatenate([order, order[:7]])  # repeated messages
    messy = uniform_stream.select(order)
    q = rng.uniform(0.0, 2.0, 50)
    np.testing.assert_allclose(interpolate_series(messy, q).poses, interpolate_series(uniform_stream, q).poses, atol=0)


def test_never_extrapolates(uniform_stream: PoseSeries) -> None:
    with pytest.raises(DualQuatError, match=r"^2 of 5 times lie outside the span \[0\.000000, 2\.000000\] s"):
        interpolate_series(uniform_stream, [-0.001, 0.0, 1.0, 2.0, 2.5])
    out, kept = interpolate_series(uniform_stream, [-0.001, 0.0, 1.0, 2.0, 2.5], outside="drop")
    np.testing.assert_array_equal(kept, [1, 2, 3])
    np.testing.assert_array_equal(out.times, [0.0, 1.0, 2.0])
    none, kept = interpolate_series(uniform_stream, [5.0], outside="drop")
    assert len(none) == 0 and kept.shape == (0,)


def test_gaps_are_not_interpolated() -> None:
    t = np.concatenate([np.arange(0.0, 1.0, 0.1), np.arange(2.0, 3.05, 0.1)])  # no samples in (0.9, 2.0)
    stream = PoseSeries(_uniform_motion(t), times=t)
    np.testing.assert_allclose(detect_gaps(stream), [[0.9, 2.0]])
    assert detect_gaps(stream, gap_factor=20.0).shape == (0, 2)
    gap_text = r"1 of 3 times lie outside .* or inside one of its 1 gaps \(intervals longer"
    with pytest.raises(DualQuatError, match=gap_text):
        interpolate_series(stream, [0.5, 1.5, 2.5])
    _, kept = interpolate_series(stream, [0.5, 0.9, 1.0, 1.99, 2.0, 2.5], outside="drop")
    np.testing.assert_array_equal(kept, [0, 1, 4, 5])  # the gap's end samples themselves are fine
    out = interpolate_series(stream, [1.5], gap_factor=20.0)  # a larger factor: no gap, interpolated
    np.testing.assert_allclose(out.poses, _uniform_motion(np.array([1.5])), atol=1e-12)


UNKNOWN_OUTSIDE: Any = "clip"


def test_interpolation_errors(uniform_stream: PoseSeries) -> None:
    with pytest.raises(DualQuatError, match="has no times"):
        interpolate_series(PoseSeries(uniform_stream.poses), [0.5])
    with pytest.raises(DualQuatError, match="'slerp' or 'sclerp', got 'linear'"):
        interpolate_series(uniform_stream, [0.5], "linear")
    with pytest.raises(DualQuatError, match="'raise' or 'drop'"):
        interpolate_series(uniform_stream, [0.5], outside=UNKNOWN_OUTSIDE)
    with pytest.raises(NonFiniteError, match=r"`times` contains NaN or inf at index \(1,\)"):
        interpolate_series(uniform_stream, [0.5, math.nan])
    with pytest.raises(ShapeError, match=r"Expected `times` to have shape \(M,\), got \(2, 1\)"):
        interpolate_series(uniform_stream, [[0.5], [0.6]])
    one = PoseSeries(np.stack([np.eye(4)] * 3), times=np.ones(3))
    with pytest.raises(DualQuatError, match="at least 2 poses with distinct times, got 1"):
        interpolate_series(one, [1.0])
    with pytest.raises(DualQuatError, match="`gap_factor` to be a finite number above 1"):
        interpolate_series(uniform_stream, [0.5], gap_factor=0.5)


def test_angular_speed_of_a_uniform_rotation(uniform_stream: PoseSeries) -> None:
    for window in (None, 0.2):
        _, speed, valid = angular_speed(uniform_stream, 0.01, window)
        assert valid.all()
        np.testing.assert_allclose(speed, RATE, rtol=1e-9)


# -- clock offset on simulated streams ---------------------------------------------------

# (setup, clock offset in seconds, seed): offsets across -200 .. +200 ms, both setups.
CASES = [
    ("eye-in-hand", -0.2, 1),
    ("eye-to-hand", -0.12, 2),
    ("eye-in-hand", -0.04, 3),
    ("eye-to-hand", 0.04, 4),
    ("eye-in-hand", 0.12, 5),
    ("eye-to-hand", 0.2, 6),
]


def _x_error(truth: np.ndarray, X: np.ndarray) -> tuple[float, float]:
    return float(_angle_deg(truth, X)), float(np.linalg.norm(truth[:3, 3] - X[:3, 3]))


@pytest.fixture(scope="module")
def simulated_runs() -> list[dict[str, object]]:
    """Robot 500 Hz, camera 20 Hz, 30 s, jitter 0.2 / 1 ms, noise 1e-4 / 2e-3 rad, 0.1 / 1 mm."""
    runs = []
    for setup, offset, seed in CASES:
        sim = simulate_streams(setup, duration=30.0, time_offset=offset, seed=seed)
        result, estimate = calibrate_streams(sim.robot, sim.camera, setup)
        sync = calibrate(sim.robot_synchronised.poses, sim.camera.poses, setup)
        runs.append({"sim": sim, "result": result, "estimate": estimate, "sync": sync})
    return runs


def test_offset_within_2_ms_from_minus_to_plus_200_ms(simulated_runs: list[dict[str, object]]) -> None:
    for run in simulated_runs:
        sim, est = run["sim"], run["estimate"]
        assert isinstance(est, TimeOffset)
        error = est.offset - sim.time_offset  # type: ignore[attr-defined]
        assert abs(error) < 2e-3, (sim, est)
        # Far better than the requirement in practice (0.1-0.3 ms), and sigma is the right size.
        assert abs(error) < 1e-3
        assert 2e-5 < est.sigma < 1e-3
        assert abs(error) < 5 * est.sigma
        assert abs(est.coarse - sim.time_offset) < 20e-3  # type: ignore[attr-defined]
        assert est.correlation > 0.9 and est.warning == ""
        assert est.method == "cross-correlation + residual (daniilidis) + joint (d, X, Y), sandwich"


def test_x_as_accurate_as_with_synchronised_data(simulated_runs: list[dict[str, object]]) -> None:
    """RMS over the runs of X's rotation and translation errors: streams within 20% of synchronised pairs."""
    stream = np.array([_x_error(r["sim"].X, r["result"].X) for r in simulated_runs])  # type: ignore[attr-defined]
    sync = np.array([_x_error(r["sim"].X, r["sync"].X) for r in simulated_runs])  # type: ignore[attr-defined]
    rms_stream = np.sqrt(np.mean(stream**2, axis=0))
    rms_sync = np.sqrt(np.mean(sync**2, axis=0))
    assert np.all(rms_stream <= 1.2 * rms_sync), (rms_stream, rms_sync)
    assert rms_stream[0] < 0.05 and rms_stream[1] < 1e-3  # degrees, metres


def test_sign_convention_camera_clock_minus_robot_clock() -> None:
    """A camera clock 150 ms ahead of the robot's gives +0.150; pairs sit at robot time t_c - offset."""
    sim = simulate_streams("eye-in-hand", duration=20.0, time_offset=0.15, seed=21)
    coarse, rho, _ = coarse_time_offset(sim.robot, sim.camera)
    assert abs(coarse - 0.15) < 0.01 and rho > 0.9
    est = estimate_time_offset(sim.robot, sim.camera, "eye-in-hand", refine=False)
    assert est.method == "cross-correlation" and est.offset == coarse
    pairs = pair_streams(sim.robot, sim.camera, 0.15)
    np.testing.assert_allclose(pairs.camera_times - pairs.robot_times, 0.15, atol=1e-12)
    assert len(pairs) == pairs.n_camera - pairs.n_uncovered == len(sim.camera)
    # Those pairs are the truth's: the robot pose at the camera's true instant.
    truth = sim.robot_synchronised.poses[pairs.camera_index]
    assert np.median(_angle_deg(truth, pairs.T_base_gripper)) < 0.05
    wrong = pair_streams(sim.robot, sim.camera, -0.15)  # the opposite sign is far off
    assert np.median(_angle_deg(truth, wrong.T_base_gripper)) > 5 * np.median(_angle_deg(truth, pairs.T_base_gripper))


def test_a_gap_in_the_robot_stream() -> None:
    """Robot messages lost for 2 s: camera samples there get no robot pose, the offset is still found."""
    sim = simulate_streams("eye-in-hand", duration=20.0, time_offset=0.08, seed=25)
    t = sim.robot.times
    assert t is not None
    robot = sim.robot.select((t < 8.0) | (t > 10.0))
    np.testing.assert_allclose(detect_gaps(robot), [[t[t < 8.0].max(), t[t > 10.0].min()]])
    est = estimate_time_offset(robot, sim.camera, "eye-in-hand")
    assert abs(est.offset - 0.08) < 2e-3 and est.warning == ""
    pairs = pair_streams(robot, sim.camera, est.offset)
    assert 35 <= pairs.n_uncovered <= 45  # 2 s of a 20 Hz camera
    assert not np.any((pairs.robot_times > t[t < 8.0].max()) & (pairs.robot_times < t[t > 10.0].min()))


def test_offsets_longer_than_the_streams() -> None:
    """Phones whose clocks differ by minutes (the ETH tango sets): any lag with enough overlap is tried."""
    sim = simulate_streams("eye-to-hand", duration=20.0, time_offset=0.0, seed=22, robot_rate=100.0)
    assert sim.camera.times is not None
    camera = sim.camera.replace(times=sim.camera.times + 127.25)
    coarse, _, _ = coarse_time_offset(sim.robot, camera)
    assert abs(coarse - 127.25) < 0.01
    with pytest.raises(DualQuatError, match=r"No clock offset in \(-1.0, 1.0\) lets the robot stream"):
        coarse_time_offset(sim.robot, camera, bounds=(-1.0, 1.0))


def test_given_offset_and_subsampling() -> None:
    sim = simulate_streams("eye-in-hand", duration=20.0, time_offset=-0.05, seed=23)
    result, est = calibrate_streams(sim.robot, sim.camera, "eye-in-hand", time_offset="-0.05", max_poses=150)
    assert (est.offset, est.sigma, est.coarse, est.method) == (-0.05, 0.0, -0.05, "given")
    assert isinstance(est, TimeOffset) and math.isnan(est.correlation)
    assert len(result.residual_rotation_deg) == 150
    assert _x_error(sim.X, result.X)[0] < 0.1
    result, _ = calibrate_streams(sim.robot, sim.camera, "eye-in-hand", time_offset=-0.05, method="daniilidis")
    assert result.method == "daniilidis" and len(result.residual_rotation_deg) == len(sim.camera) <= MAX_STREAM_POSES
    assert est.as_dict()["time_offset"] == -0.05 and est.as_dict()["time_offset_sigma"] == 0.0
    assert str(est) == "time offset -50.000 ms ± 0.000 ms (camera clock minus robot clock; given)"


def test_stream_errors() -> None:
    sim = simulate_streams("eye-in-hand", duration=5.0, seed=24, robot_rate=100.0)
    with pytest.raises(DualQuatError, match=r"robot stream is in 'm' and the camera stream in 'mm'"):
        calibrate_streams(sim.robot, sim.camera.to_unit("mm"), "eye-in-hand", time_offset=0.0)
    with pytest.raises(DualQuatError, match="'auto' or a finite number of seconds, got 'soon'"):
        calibrate_streams(sim.robot, sim.camera, "eye-in-hand", time_offset="soon")
    with pytest.raises(DualQuatError, match="'eye-in-hand' or 'eye-to-hand', got 'eye-on-base'"):
        calibrate_streams(sim.robot, sim.camera, "eye-on-base")
    with pytest.raises(DualQuatError, match=r"Only 0 of 100 camera samples fall inside the robot stream"):
        pair_streams(sim.robot, sim.camera, 60.0)
    with pytest.raises(DualQuatError, match="`offset_options` apply only with time_offset='auto'"):
        calibrate_streams(sim.robot, sim.camera, "eye-in-hand", time_offset=0.0, offset_options={"bracket": 0.1})
    assert parse_time_offset(" AUTO ") == "auto" and parse_time_offset("1e-3") == 0.001
    for bad in (True, math.inf, None, "nan"):
        with pytest.raises(DualQuatError, match="'auto' or a finite number"):
            parse_time_offset(bad)


@pytest.mark.parametrize("setup", ["eye-in-hand", "eye-to-hand"])
def test_serial_covariance_sees_through_repeated_samples(setup: str) -> None:
    # Every pose recorded 5 times in a row (errors perfectly correlated in time): the
    # Fisher covariance, which counts 5x the data, is ~5x too small in trace, while the
    # Newey-West sandwich recovers the covariance of the poses recorded once.
    from dualquat.handeye import calibrate, simulate
    from dualquat.handeye.streams import serial_covariance

    sim = simulate(setup, 30, robot_noise=(1e-3, 1e-3), camera_noise=(2e-3, 5e-3), seed=5)
    G, C = np.asarray(sim.T_base_gripper), np.asarray(sim.T_camera_target)
    once = calibrate(G, C, setup)
    Gr, Cr = np.repeat(G, 5, axis=0), np.repeat(C, 5, axis=0)
    repeated = calibrate(Gr, Cr, setup)
    assert once.covariance is not None and repeated.covariance is not None
    serial = serial_covariance(repeated, Gr, Cr)
    fisher_ratio = np.trace(repeated.covariance) / np.trace(once.covariance)
    serial_ratio = np.trace(serial) / np.trace(once.covariance)
    assert fisher_ratio < 0.3  # measured ~0.2: the naive covariance believes in 150 poses
    # Measured 0.55-0.85 over seeds 5-7 and both setups: the sandwich's "S" is estimated
    # from 30 independent blocks of 12-vectors (its sampling spread is tens of percent),
    # and Bartlett weights taper the correlated lags; bounds 0.4-1.5.
    assert 0.4 < serial_ratio < 1.5
    # With independent samples the sandwich stays near the Fisher covariance.
    assert 0.5 < np.trace(serial_covariance(once, G, C)) / np.trace(once.covariance) < 2.0


def test_calibrate_takes_streams_directly() -> None:
    # calibrate(..., time_offset=...) on PoseSeries with times is calibrate_streams.
    from dualquat.handeye import calibrate
    from dualquat.handeye.streams import simulate_streams

    sim = simulate_streams("eye-to-hand", duration=20.0, time_offset=-0.080, seed=2)
    result = calibrate(sim.robot, sim.camera, "eye-to-hand", time_offset="auto")
    assert result.time_offset is not None and result.time_offset_sigma is not None
    assert abs(result.time_offset + 0.080) < 0.002  # the 2 ms
    assert 0 < result.time_offset_sigma < 0.002
    given = calibrate(sim.robot, sim.camera, "eye-to-hand", time_offset=-0.080)
    assert given.time_offset == -0.080 and given.time_offset_sigma == 0.0
    assert np.linalg.norm(given.X[:3, 3] - sim.X[:3, 3]) < 0.01  # 10 mm: several X_sigma here
