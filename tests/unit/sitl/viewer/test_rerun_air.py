"""The Rerun logger draws the formation on the air-relative track: targets and relative
positions from the parent's track, the aircraft's noses from their yaw, the wind at each
aircraft, and a virtual root in the air frame drifting with the mission's wind.

float32 storage of map coordinates: each within 2**-24 of its value (relative)."""

import dataclasses
import math

import numpy as np
import pytest
from circling_pair import FORWARD_M, RIGHT_M, SIDESLIP_RAD, SPEED_MPS, TURN_RPS, VIRTUAL, circle, pair_mission
from constructed import vehicle_state

from aircraft import VehicleState
from contract import FlownCommand
from guidance.law import LeaderFrame
from guidance.mission import WindSpec
from sitl.mission import load_mission
from sitl.viewer import RerunLogger, RerunOutput, read_recording

FLOAT32_RTOL = 2.0 ** -24


def windy_state(t, north_m, east_m, track_rad, yaw_rad, speed_mps, turn_rps, wind_ne_mps) -> VehicleState:
    """A state whose air velocity is along ``track_rad``; the ground velocity adds the wind."""
    vn = speed_mps * math.cos(track_rad) + wind_ne_mps[0]
    ve = speed_mps * math.sin(track_rad) + wind_ne_mps[1]
    return vehicle_state(time_s=t, north_m=north_m, east_m=east_m, altitude_m=100.0, heading_rad=yaw_rad,
                         airspeed_mps=speed_mps, ground_speed_mps=math.hypot(vn, ve), course_rad=math.atan2(ve, vn),
                         turn_rate_rps=turn_rps, velocity_north_mps=vn, velocity_east_mps=ve, track_rad=track_rad,
                         wind_north_mps=wind_ne_mps[0], wind_east_mps=wind_ne_mps[1],
                         flown=FlownCommand(speed_mps, turn_rps, 100.0))


def test_targets_follow_the_track_and_noses_the_yaw(tmp_path):
    """The leader's nose is SIDESLIP_RAD off its track and the wind blows; the wingman sits
    on the adjoint orbit of the leader's track (eq. (19)): its distance to the target is
    zero, its relative position is the offset, the target arrow is there, the leader's
    pose arrow points along its yaw, and the wind series are the states' wind."""
    mission = pair_mission(tmp_path, duration_s=5.0)
    logger = RerunLogger(mission, RerunOutput(rrd_path=tmp_path / "a.rrd"), flush_interval_s=0.1)
    hz = mission.rates.guidance_hz
    ticks = round(mission.duration_s * hz) + 1
    wind = (1.0, -3.0)
    theta_bar = math.atan2(TURN_RPS * FORWARD_M, SPEED_MPS - TURN_RPS * RIGHT_M)
    wing_speed = math.hypot(SPEED_MPS - TURN_RPS * RIGHT_M, TURN_RPS * FORWARD_M)
    expected_targets = []
    for k in range(ticks):
        t = k / hz
        n, e, chi = circle(t)  # positions need not integrate the wind: the geometry is per tick
        wn = n + FORWARD_M * math.cos(chi) - RIGHT_M * math.sin(chi)
        we = e + FORWARD_M * math.sin(chi) + RIGHT_M * math.cos(chi)
        expected_targets.append((we, -wn))
        logger.on_tick(t, [windy_state(t, n, e, chi, chi + SIDESLIP_RAD, SPEED_MPS, TURN_RPS, wind),
                           windy_state(t, wn, we, chi + theta_bar, chi + theta_bar, wing_speed, TURN_RPS, wind)],
                       [False, False])
    logger.close()
    recording = read_recording(tmp_path / "a.rrd")

    _, distance = recording.scalars("vehicles/wing/target_distance_m")
    assert len(distance) == ticks and distance.max() < 1e-9
    _, forward = recording.scalars("vehicles/wing/relative_position_m/forward")
    _, right = recording.scalars("vehicles/wing/relative_position_m/right")
    np.testing.assert_allclose(forward, FORWARD_M, atol=1e-9)
    np.testing.assert_allclose(right, RIGHT_M, atol=1e-9)
    map_time_s, origins = recording.column("map/wing/target", "Arrows2D:origins")
    rows = np.round(map_time_s * hz).astype(int)
    np.testing.assert_allclose([o[0] for o in origins], np.array(expected_targets)[rows], rtol=FLOAT32_RTOL, atol=1e-6)
    pose_time_s, vectors = recording.column("map/lead/pose", "Arrows2D:vectors")
    vx, vy = np.array([v[0] for v in vectors], dtype=float).T
    nose = np.arctan2(vx, -vy)  # (east, -north)
    yaw = TURN_RPS * pose_time_s + SIDESLIP_RAD
    assert np.abs((nose - yaw + np.pi) % (2 * np.pi) - np.pi).max() < 1e-6
    for name in ("lead", "wing"):
        np.testing.assert_array_equal(recording.scalars(f"vehicles/{name}/wind_mps/north")[1], np.full(ticks, 1.0))
        np.testing.assert_array_equal(recording.scalars(f"vehicles/{name}/wind_mps/east")[1], np.full(ticks, -3.0))


@pytest.mark.parametrize("frame", [LeaderFrame.GROUND, LeaderFrame.AIR])
def test_a_virtual_root_drifts_with_the_wind_in_the_air_frame_only(tmp_path, frame):
    path = tmp_path / "virtual.toml"
    path.write_text(VIRTUAL)
    calm = load_mission(path)
    mission = dataclasses.replace(calm, wind=WindSpec(north_mps=0.0, east_mps=4.0), leader_frame=frame)
    positions = {}
    for label, m in (("calm", calm), ("windy", mission)):
        logger = RerunLogger(m, RerunOutput(rrd_path=tmp_path / f"{label}.rrd"))
        for k in range(11):
            t = 0.1 * k
            logger.on_tick(t, [windy_state(t, -1.0 + 2.0 * t, 0.0, 0.0, 0.0, 2.0, 0.0, (0.0, 0.0))], [False])
        logger.close()
        _, origins = read_recording(tmp_path / f"{label}.rrd").column("map/ghost/pose", "Arrows2D:origins")
        positions[label] = np.array([o[0] for o in origins], dtype=float)
    drift = positions["windy"][-1] - positions["calm"][-1]  # (east, -north) after 1 s
    expected = [4.0, 0.0] if frame is LeaderFrame.AIR else [0.0, 0.0]
    assert drift == pytest.approx(expected, abs=1e-5)
