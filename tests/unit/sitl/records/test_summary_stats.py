"""The summary measures the formation against the air-relative track: settled-part error
statistics, the settled window, the wind entry and the wind errors of the guidance.

Constructed truth records: a made-up flight is written where the bridge would write its
record (:class:`sitl.records.truth.TruthRecorder`) and :func:`sitl.runs.summary.summarize`
reads it as it reads a flown run. The flight is flown in calm air, where the air-relative
track is the course over ground, so it reads the same from a record with or without the
``track_rad`` column.
"""

import dataclasses
import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from circling_pair import FORWARD_M, RIGHT_M, SIDESLIP_RAD, SPEED_MPS, TURN_RPS, VIRTUAL, circle, pair_mission
from constructed import vehicle_state

from aircraft import VehicleState
from contract import FlownCommand, Gust, Turbulence
from guidance.law import LeaderFrame
from guidance.mission import MissionGust, WindSpec
from sitl.mission import load_mission
from sitl.records import (
    GuidanceRecord,
    Track,
    TruthRecorder,
    error_statistics,
    load_truth,
    member_tracks,
    settled_start,
    target_distances,
    virtual_track,
    wind_errors,
    wind_rms_error_mps,
)
from sitl.runs import WindSummary, summarize, table


def calm_state(t, north_m, east_m, track_rad, yaw_rad, speed_mps, turn_rps) -> VehicleState:
    """A state in calm air: ground velocity = air velocity, so course = track."""
    vn, ve = speed_mps * math.cos(track_rad), speed_mps * math.sin(track_rad)
    return vehicle_state(time_s=t, north_m=north_m, east_m=east_m, altitude_m=100.0, heading_rad=yaw_rad,
                         airspeed_mps=speed_mps, ground_speed_mps=speed_mps, course_rad=track_rad,
                         turn_rate_rps=turn_rps, velocity_north_mps=vn, velocity_east_mps=ve, track_rad=track_rad,
                         flown=FlownCommand(speed_mps, turn_rps, 100.0))


def write_sideslip_flight(out: Path, mission, wing_error_m=lambda t: 0.0) -> None:
    """The leader circles with its nose SIDESLIP_RAD off its track; the wingman flies its
    adjoint orbit g_j g_bar_ji (eq. (19)) taken from the leader's track: at
    p_j + x_bar forward(chi_j) + y_bar right(chi_j), headed chi_j + theta_bar with
    theta_bar = atan2(omega x_bar, v - omega y_bar) (eq. (9)), moved ``wing_error_m(t)``
    to the north of it."""
    out.mkdir(parents=True, exist_ok=True)
    hz = mission.rates.guidance_hz
    ticks = round(mission.duration_s * hz) + 1
    recorder = TruthRecorder(out / "truth.npz", ["lead", "wing"], ticks)
    theta_bar = math.atan2(TURN_RPS * FORWARD_M, SPEED_MPS - TURN_RPS * RIGHT_M)
    wing_speed = math.hypot(SPEED_MPS - TURN_RPS * RIGHT_M, TURN_RPS * FORWARD_M)
    for k in range(ticks):
        t = k / hz
        n, e, chi = circle(t)
        wn = n + FORWARD_M * math.cos(chi) - RIGHT_M * math.sin(chi) + wing_error_m(t)
        we = e + FORWARD_M * math.sin(chi) + RIGHT_M * math.cos(chi)
        states = [calm_state(t, n, e, chi, chi + SIDESLIP_RAD, SPEED_MPS, TURN_RPS),
                  calm_state(t, wn, we, chi + theta_bar, chi + theta_bar, wing_speed, TURN_RPS)]
        recorder.on_tick(t, states, [False, False])
    recorder.close()


# ---- statistics and the settled window -------------------------------------------------


def test_statistics_of_a_sinusoid():
    # 400 samples over whole periods of A sin: the mean of sin^2 over them is exactly 1/2,
    # so the RMS is A / sqrt(2); the samples include the peak (k = 100), so the max is A
    amplitude, n = 0.7, 400
    signal = amplitude * np.sin(2 * np.pi * 4 * np.arange(n) / n)
    stats = error_statistics(signal)
    assert stats.rms_m == pytest.approx(amplitude / math.sqrt(2), rel=1e-12)
    assert stats.mean_m == pytest.approx(0.0, abs=1e-12)
    assert stats.max_m == pytest.approx(amplitude, rel=1e-12)
    # the 95th percentile by numpy's linear interpolation between order statistics
    ordered = np.sort(signal)
    rank = 0.95 * (n - 1)
    expected = ordered[int(rank)] + (rank - int(rank)) * (ordered[int(rank) + 1] - ordered[int(rank)])
    assert stats.p95_m == pytest.approx(expected, rel=1e-12)
    assert stats.p95_m == pytest.approx(np.percentile(signal, 95), rel=1e-12)


def test_statistics_need_a_sample():
    with pytest.raises(ValueError, match="at least one sample"):
        error_statistics(np.zeros(0))


def test_the_settled_part_is_the_second_half_however_the_follower_converged():
    time_s = np.arange(11) * 0.5  # 0 .. 5 s
    assert settled_start(time_s) == 5  # the second half, 2.5 s on, however the follower converged
    assert settled_start(time_s[:10]) == 4  # an even count: the pair statistics' floor(0.5 (n - 1))


def test_the_summary_uses_the_settled_window_both_ways(tmp_path):
    # converged: an error of 0.2 sin(t) from the start (below the 0.5 m tolerance)
    mission = pair_mission(tmp_path, duration_s=20.0)
    write_sideslip_flight(tmp_path / "in", mission, lambda t: 0.2 * math.sin(t))
    wing = summarize(mission, tmp_path / "in").vehicles[1]
    t = np.arange(201) / 10.0
    error = np.abs(0.2 * np.sin(t))[100:]  # converged from the start: the second half
    assert wing.convergence_time_s == 0.0 and wing.settled_from_s == pytest.approx(10.0)
    assert wing.formation_error_rms_m == pytest.approx(np.sqrt(np.mean(error ** 2)), abs=1e-9)
    assert wing.formation_error_mean_m == pytest.approx(error.mean(), abs=1e-9)
    assert wing.formation_error_p95_m == pytest.approx(np.percentile(error, 95), abs=1e-9)
    assert wing.formation_error_max_m == pytest.approx(error.max(), abs=1e-9)
    # never converged: 1 m off all along, then the second half is the settled part
    write_sideslip_flight(tmp_path / "out", mission, lambda t: 1.0 + 0.1 * t)
    wing = summarize(mission, tmp_path / "out").vehicles[1]
    assert wing.convergence_time_s is None
    assert wing.settled_from_s == pytest.approx(10.0)
    settled = 1.0 + 0.1 * t[100:]
    assert wing.formation_error_mean_m == pytest.approx(settled.mean(), abs=1e-9)
    assert wing.formation_error_max_m == pytest.approx(settled.max(), abs=1e-9)
    assert not summarize(mission, tmp_path / "out").checks.converged


# ---- the air-relative track, not the yaw -------------------------------------------------


def test_a_follower_on_the_orbit_of_its_parents_track_has_no_error_although_the_yaw_differs(tmp_path):
    mission = pair_mission(tmp_path)
    write_sideslip_flight(tmp_path / "run", mission)
    summary = summarize(mission, tmp_path / "run")
    wing = summary.vehicles[1]
    assert wing.formation_error_max_m < 1e-9  # float64 round-off of 40 m sums
    assert wing.formation_error_final_m < 1e-9
    assert wing.final_relative_position_m == pytest.approx([FORWARD_M, RIGHT_M], abs=1e-9)
    # measured from the yaw, the target turns by the sideslip about the parent: the slot
    # moves by 2 |offset| sin(beta / 2)
    truth = load_truth(tmp_path / "run" / "truth.npz")
    tracks = member_tracks(mission, truth)
    lead = tracks["lead"]
    assert np.abs(lead.nose_rad - lead.heading_rad - SIDESLIP_RAD).max() < 1e-12
    by_yaw = Track(lead.north_m, lead.east_m, lead.nose_rad, lead.speed_mps, lead.turn_rate_rps)
    yaw_error = target_distances(by_yaw, tracks["wing"], FORWARD_M, RIGHT_M)
    expected_m = 2 * math.hypot(FORWARD_M, RIGHT_M) * math.sin(SIDESLIP_RAD / 2)
    np.testing.assert_allclose(yaw_error, expected_m, rtol=1e-9)


# ---- virtual roots: the leader's frame ----------------------------------------------------


def test_a_virtual_root_in_the_air_frame_drifts_with_the_steady_wind(tmp_path):
    path = tmp_path / "virtual.toml"
    path.write_text(VIRTUAL)
    mission = load_mission(path)
    time_s = np.arange(0, 101) * 0.1
    windy = dataclasses.replace(mission, wind=WindSpec(north_mps=1.5, east_mps=-2.0))
    ground = virtual_track(windy, time_s)
    air = virtual_track(dataclasses.replace(windy, leader_frame=LeaderFrame.AIR), time_s)
    # the unicycle moves the same in the air mass; the air mass moves by the wind times t
    np.testing.assert_allclose(air.north_m - ground.north_m, 1.5 * time_s, atol=1e-9)
    np.testing.assert_allclose(air.east_m - ground.east_m, -2.0 * time_s, atol=1e-9)
    np.testing.assert_array_equal(air.heading_rad, ground.heading_rad)


# ---- the wind entry and the wind errors ------------------------------------------------


def test_summary_json_names_the_missions_wind(tmp_path):
    mission = pair_mission(tmp_path)
    write_sideslip_flight(tmp_path / "run", mission)
    gust = MissionGust(Gust(start_s=5.0, duration_s=4.0, north_mps=0.0, east_mps=3.0))
    windy = dataclasses.replace(
        mission, wind=WindSpec(north_mps=3.0, east_mps=-4.0, turbulence=Turbulence.LIGHT, gusts=(gust, gust)),
        leader_frame=LeaderFrame.AIR,
    )
    written = summarize(windy, tmp_path / "run").write(tmp_path / "summary.json")
    assert json.loads((tmp_path / "summary.json").read_text())["wind"] == {
        "north_mps": 3.0, "east_mps": -4.0, "speed_mps": 5.0, "turbulence": "light", "gusts": 2,
        "leader_frame": "air",
    }
    assert list(written)[:11] == ["mission", "mission_file", "formation_type", "clock", "sim_time_s", "wall_time_s",
                                  "real_time_factor", "tolerance_m", "min_separation_m", "wind", "mavlink"]
    assert WindSummary.of(mission).turbulence == "none" and WindSummary.of(mission).leader_frame == "ground"
    text = table(summarize(windy, tmp_path / "run", wall_time_s=1.0))
    assert "wind 3 m/s north, -4 m/s east; turbulence light; 2 gusts; leader frame air" in text.splitlines()
    assert not any(line.startswith("wind ") for line in table(summarize(mission, tmp_path / "run")).splitlines())


def test_a_run_without_the_wind_columns_still_reads(tmp_path):
    mission = pair_mission(tmp_path)
    write_sideslip_flight(tmp_path / "run", mission)
    ticks = round(mission.duration_s * mission.rates.guidance_hz) + 1
    np.savez(tmp_path / "run" / "guidance.npz", time_s=np.arange(ticks) / 10.0, names=np.array(["lead", "wing"]),
             commanded_airspeed_mps=np.full((ticks, 2), 2.5))
    summary = summarize(mission, tmp_path / "run")
    for v in summary.vehicles:
        assert v.wind_used_rms_error_mps is None and v.wind_estimate_rms_error_mps is None
        assert v.min_commanded_airspeed_mps == 2.5
    assert summarize(mission, tmp_path / "run").to_dict()["vehicles"][1]["wind_used_rms_error_mps"] is None


def test_the_wind_error_is_the_rms_vector_error_over_the_settled_part():
    time_s = np.arange(10) * 1.0
    true = (np.full(10, 2.0), np.linspace(0.0, 9.0, 10))
    north = true[0] + 3.0  # 3 m/s north and 4 east off: 5 m/s
    east = true[1] + 4.0
    north[0] = 100.0  # before the settled part
    north[7] = np.nan  # not seen at that tick
    assert wind_rms_error_mps(time_s, (north, east), time_s, true, from_s=1.0) == pytest.approx(5.0, rel=1e-12)
    assert wind_rms_error_mps(time_s, (north, east), time_s, true, from_s=0.0) > 5.0
    assert wind_rms_error_mps(time_s, (np.full(10, np.nan), east), time_s, true, from_s=0.0) is None
    assert wind_rms_error_mps(time_s, (north, east), time_s, true, from_s=20.0) is None


def test_wind_errors_read_the_guidance_columns_against_the_truths_wind():
    time_s = np.arange(5) * 0.1
    truth = SimpleNamespace(time_s=time_s, names=("lead",), vehicle=lambda name: 0,
                            wind_north_mps=np.zeros((5, 1)), wind_east_mps=np.full((5, 1), 8.0))
    columns = {"used_wind_north_mps": np.zeros((5, 1)), "used_wind_east_mps": np.full((5, 1), 8.0),
               "estimated_wind_north_mps": np.full((5, 1), 0.6), "estimated_wind_east_mps": np.full((5, 1), 8.8)}
    record = GuidanceRecord(time_s, ["lead"], columns)
    used, estimated = wind_errors(truth, record, "lead", 0.0)
    assert used == 0.0 and estimated == pytest.approx(1.0, rel=1e-12)  # (0.6, 0.8) off
    assert wind_errors(truth, None, "lead", 0.0) == (None, None)
    no_wind = SimpleNamespace(time_s=time_s, names=("lead",), vehicle=lambda name: 0)
    assert wind_errors(no_wind, record, "lead", 0.0) == (None, None)  # a record without the truth's wind


def test_the_true_wind_is_the_whole_wind_turbulence_included():
    # in turbulence the air the aircraft moves through is the steady wind and gust plus the
    # turbulence: the wind used is judged against that, not against the slow part alone
    time_s = np.arange(5) * 0.1
    truth = SimpleNamespace(time_s=time_s, names=("lead",), vehicle=lambda name: 0,
                            wind_north_mps=np.zeros((5, 1)), wind_east_mps=np.full((5, 1), 8.0),
                            turbulence_north_mps=np.full((5, 1), 0.6), turbulence_east_mps=np.full((5, 1), -0.8))
    columns = {"used_wind_north_mps": np.full((5, 1), 0.6), "used_wind_east_mps": np.full((5, 1), 7.2),
               "estimated_wind_north_mps": np.zeros((5, 1)), "estimated_wind_east_mps": np.full((5, 1), 8.0)}
    used, estimated = wind_errors(truth, GuidanceRecord(time_s, ["lead"], columns), "lead", 0.0)
    assert used == 0.0 and estimated == pytest.approx(1.0, rel=1e-12)  # the slow wind misses (0.6, -0.8)


def test_the_table_shows_the_settled_statistics_and_stays_narrow(tmp_path):
    mission = pair_mission(tmp_path)
    write_sideslip_flight(tmp_path / "run", mission, lambda t: 0.2)
    text = table(summarize(mission, tmp_path / "run", wall_time_s=1.0))
    header = text.splitlines()[1]
    assert header.index("err m") < header.index("rms m") < header.index("p95 m") < header.index("max m")
    wing = next(line for line in text.splitlines() if line.startswith("wing")).split()
    assert wing[-7:-3] == ["0.2", "0.2", "0.2", "0.2"]  # err, rms, p95, max; then conv s, failsafe, end
    assert max(len(line) for line in text.splitlines()[1:4]) < 120  # a terminal's usual width


def test_the_table_keeps_small_errors_apart(tmp_path):
    # a formed UAV's errors are millimetres: ".3g" prints 0.000977 (8 characters), which ran
    # into its neighbour when the columns were 7 wide
    mission = pair_mission(tmp_path)
    write_sideslip_flight(tmp_path / "run", mission, lambda t: 0.000977)
    text = table(summarize(mission, tmp_path / "run", wall_time_s=1.0))
    wing = next(line for line in text.splitlines() if line.startswith("wing")).split()
    assert wing[-7:-3] == ["0.000977"] * 4
