"""Stations from stop-and-go streams (``--stations auto``): the rule, its thresholds, and the calibration."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dualquat.errors import DualQuatError
from dualquat.handeye import simulate
from dualquat.handeye.streams import simulate_stop_and_go
from dualquat.handeye.streams.stations import STATION_DEFAULTS, calibrate_stations, find_stations

MARGIN = STATION_DEFAULTS["margin"]


def _angle(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    R = np.swapaxes(A[..., :3, :3], -1, -2) @ B[..., :3, :3]
    return np.arccos(np.clip((np.trace(R, axis1=-2, axis2=-1) - 1) / 2, -1, 1))


@pytest.mark.parametrize("setup", ["eye-in-hand", "eye-to-hand"])
def test_every_rest_is_a_station_averaged_over_its_window(setup: str) -> None:
    sim = simulate_stop_and_go(setup, 8, seed=3)
    assert sim.rests is not None
    st = find_stations(sim.robot, sim.camera)
    assert len(st) == 8 and st.rejected == ()
    # each window: the rest shrunk by the margin, give or take where the minimum-jerk ends are slow enough
    rests = np.array(sim.rests)
    rests[0, 0] -= 0.5  # the robot streams from -pad, resting at the first station, and to pad after the last
    rests[-1, 1] += 0.5
    assert np.all(st.windows[:, 0] >= rests[:, 0] + MARGIN - 0.1)
    assert np.all(st.windows[:, 1] <= rests[:, 1] - MARGIN + 0.1)
    assert np.all(np.diff(st.windows, axis=1) >= 2.0 - 2 * MARGIN - 0.01)
    # the averages are the stations, to the noise (robot 2e-5 over ~300 samples, camera 2e-3 over ~22)
    truth = simulate(setup, 8, seed=3)
    assert np.max(_angle(st.T_base_gripper, truth.T_base_gripper_true)) < 1e-5
    assert np.max(np.linalg.norm(st.T_base_gripper[:, :3, 3] - truth.T_base_gripper_true[:, :3, 3], axis=1)) < 1e-5
    assert np.max(_angle(st.T_camera_target, truth.T_camera_target_true)) < 2e-3
    assert np.all(st.n_robot >= 250) and np.all(st.n_camera >= 20)


def test_calibration_from_stations_despite_a_clock_offset() -> None:
    sim = simulate_stop_and_go("eye-in-hand", 12, time_offset=0.15, seed=1)
    result, st = calibrate_stations(sim.robot, sim.camera, "eye-in-hand")  # offset 0 assumed: within the margin
    assert len(st) == 12 and st.time_offset == 0.0
    assert (result.time_offset, result.time_offset_sigma) == (0.0, 0.0)
    assert float(_angle(result.X, sim.X)) < np.radians(0.05)
    assert np.linalg.norm(result.X[:3, 3] - sim.X[:3, 3]) < 0.001
    assert len(result.inliers) == 12
    # estimated from the motions between the stations
    auto, _ = calibrate_stations(sim.robot, sim.camera, "eye-in-hand", time_offset="auto")
    assert auto.time_offset == pytest.approx(0.15, abs=0.01) and auto.time_offset_sigma > 0
    np.testing.assert_allclose(auto.X, result.X, atol=1e-3)


def test_short_rests_are_not_stations() -> None:
    sim = simulate_stop_and_go("eye-in-hand", 6, rest=0.8, pad=0.1, seed=2)
    assert len(find_stations(sim.robot, sim.camera)) == 0
    assert len(find_stations(sim.robot, sim.camera, min_duration=0.6)) == 6
    with pytest.raises(DualQuatError, match=r"^Found 0 stations .*: too few to calibrate \(at least 3 are needed\)\.$"):
        calibrate_stations(sim.robot, sim.camera, "eye-in-hand")


def test_rests_where_the_camera_moved_or_saw_too_little_are_left_out() -> None:
    sim = simulate_stop_and_go("eye-in-hand", 6, seed=4)
    assert sim.camera.times is not None and sim.rests is not None
    t = sim.camera.times
    C = np.array(sim.camera.poses)
    rests = sim.rests

    def in_rest(k: int) -> np.ndarray:
        return (t > rests[k, 0]) & (t < rests[k, 1])

    # station 2: the target slides 5 cm during the rest; station 4: the tracker lost it
    slide = in_rest(2)
    C[slide, :3, 3] += np.linspace(0, 0.05, slide.sum())[:, None] * np.array([1.0, 0.0, 0.0])
    keep = ~in_rest(4)
    camera = dataclasses.replace(sim.camera, poses=C[keep], times=t[keep])
    st = find_stations(sim.robot, camera)
    assert len(st) == 4
    assert [why for _, _, why in st.rejected] == ["where the camera's view moved", "with fewer than 3 camera samples"]
    assert st.describe() == (
        "4 stations (robot at rest for at least the minimum duration, camera still); rests left out: "
        "1 where the camera's view moved, 1 with fewer than 3 camera samples"
    )
    # a looser camera tolerance keeps the sliding one
    assert len(find_stations(sim.robot, camera, camera_translation=0.1)) == 5


def test_thresholds_follow_the_streams_unit() -> None:
    sim = simulate_stop_and_go("eye-to-hand", 5, seed=5)
    m = find_stations(sim.robot, sim.camera)
    mm = find_stations(sim.robot.to_unit("mm"), sim.camera.to_unit("mm"))
    np.testing.assert_array_equal(mm.windows, m.windows)
    np.testing.assert_allclose(mm.T_base_gripper[:, :3, 3], 1000 * m.T_base_gripper[:, :3, 3], rtol=1e-12)


def test_a_slow_robot_is_not_at_rest() -> None:
    # the same recording with the robot creeping at 3 mm/s during its rests: above 2 mm/s, no station
    sim = simulate_stop_and_go("eye-in-hand", 4, seed=6)
    assert sim.robot.times is not None
    G = np.array(sim.robot.poses)
    G[:, 0, 3] += 0.003 * sim.robot.times
    creeping = dataclasses.replace(sim.robot, poses=G)
    assert len(find_stations(creeping, sim.camera)) == 0
    assert len(find_stations(creeping, sim.camera, max_linear_speed=0.004)) == 4


def test_station_options_are_checked() -> None:
    sim = simulate_stop_and_go("eye-in-hand", 3, seed=0)
    with pytest.raises(DualQuatError, match=r"^Unknown station option\(s\) rest; expected speed_window, "):
        find_stations(sim.robot, sim.camera, rest=1.0)
    with pytest.raises(DualQuatError, match=r"^Expected `min_duration` \(0\.5\) to exceed twice `margin` \(0\.25\)\.$"):
        find_stations(sim.robot, sim.camera, min_duration=0.5)
    with pytest.raises(DualQuatError, match=r"^Expected `margin` to be a positive number, got -1\.0\.$"):
        find_stations(sim.robot, sim.camera, margin=-1.0)
