"""The bridge's parts without sockets: batching, stream schedules, telemetry encoding at
the edges, the truth recorder."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from aircraft import Unicycle, VehicleCommand
from contract import UNBOUNDED_UNICYCLE, FlownCommand
from contract.wire import Mode, batch_packets, decode_datagram, encoder, mavlink
from sitl.arduplane import (
    STREAMS,
    Autopilot,
    BodyRates,
    Parameters,
    TelemetryEncoder,
    TelemetrySchedule,
    arduplane_parameters,
    body_rates,
    clamp_text,
    pitch_estimate_rad,
    resolve_rates_hz,
    stream_group,
)
from sitl.records import ARRAY_FIELDS, TruthRecorder, load_truth


@given(sizes=st.lists(st.integers(1, 280), max_size=60), limit=st.integers(300, 1500))
def test_batching_keeps_order_and_fills_each_datagram(sizes, limit):
    packets = [bytes([k % 256]) * size for k, size in enumerate(sizes)]
    datagrams = batch_packets(packets, limit)
    assert b"".join(datagrams) == b"".join(packets)
    assert all(len(d) < limit for d in datagrams)
    # greedy: the first packet of each datagram would not have fit in the one before
    starts = np.cumsum([0] + [len(d) for d in datagrams])
    offsets = np.cumsum([0, *sizes])
    for k in range(1, len(datagrams)):
        first = sizes[list(offsets).index(starts[k])]
        assert len(datagrams[k - 1]) + first >= limit


def test_schedule_in_whole_ticks():
    schedule = TelemetrySchedule(20.0, resolve_rates_hz(10.0))
    # every stream but the autopilot's own time-sync requests; GPS_GLOBAL_ORIGIN, off, at the start only
    assert set(schedule.due(0)) == set(STREAMS) - {"TIMESYNC"}
    assert schedule.due(0).index("GPS_GLOBAL_ORIGIN") < schedule.due(0).index("LOCAL_POSITION_NED")
    assert all("GPS_GLOBAL_ORIGIN" not in schedule.due(k) for k in range(1, 400))
    assert schedule.due(1) == []
    assert set(schedule.due(2)) == {"LOCAL_POSITION_NED", "ATTITUDE", "VFR_HUD", "NAV_CONTROLLER_OUTPUT"}
    assert set(schedule.due(4)) == set(schedule.due(2)) | {"GLOBAL_POSITION_INT", "GPS_RAW_INT"}
    assert "HOME_POSITION" in schedule.due(100) and "HOME_POSITION" not in schedule.due(20)
    assert schedule.interval_us("ATTITUDE") == 100_000
    schedule.set_interval_us("ATTITUDE", 1_000_000)
    assert "ATTITUDE" in schedule.due(20) and "ATTITUDE" not in schedule.due(10)
    schedule.set_interval_us("ATTITUDE", -1)
    assert schedule.interval_us("ATTITUDE") == -1 and "ATTITUDE" not in schedule.due(0)
    schedule.set_interval_us("ATTITUDE", 0)  # back to the default
    assert schedule.interval_us("ATTITUDE") == 100_000
    schedule.set_interval_us("ATTITUDE", 1)  # faster than a tick: every tick
    assert schedule.interval_us("ATTITUDE") == 50_000
    schedule.set_interval_us("ATTITUDE", 1e9)  # above 60 s: 60 s
    assert schedule.interval_us("ATTITUDE") == 60_000_000


def test_arduplanes_stream_groups():
    # STREAM_*_msgs of ArduPlane/GCS_MAVLink_Plane.cpp, for the messages the bridge streams
    assert set(stream_group(mavlink.MAV_DATA_STREAM_EXTENDED_STATUS)) == {
        "SYS_STATUS", "GPS_RAW_INT", "NAV_CONTROLLER_OUTPUT", "POSITION_TARGET_GLOBAL_INT"}
    assert set(stream_group(mavlink.MAV_DATA_STREAM_POSITION)) == {"GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"}
    assert stream_group(mavlink.MAV_DATA_STREAM_EXTRA1) == ["ATTITUDE"]
    assert stream_group(mavlink.MAV_DATA_STREAM_EXTRA2) == ["VFR_HUD"]
    assert set(stream_group(mavlink.MAV_DATA_STREAM_EXTRA3)) == {"SYSTEM_TIME", "WIND"}
    ungrouped = {"HEARTBEAT", "HOME_POSITION", "GPS_GLOBAL_ORIGIN", "TIMESYNC"}
    assert set(stream_group(mavlink.MAV_DATA_STREAM_ALL)) == set(STREAMS) - ungrouped


def test_request_data_stream_rates():
    schedule = TelemetrySchedule(20.0, resolve_rates_hz(20.0))
    schedule.request_data_stream(mavlink.MAV_DATA_STREAM_POSITION, 3, 1)  # 1000 // 3 = 333 ms: 7 ticks
    assert schedule.interval_us("LOCAL_POSITION_NED") == schedule.interval_us("GLOBAL_POSITION_INT") == 350_000
    schedule.request_data_stream(mavlink.MAV_DATA_STREAM_POSITION, 3, 2)  # neither start nor stop: nothing
    assert schedule.interval_us("LOCAL_POSITION_NED") == 350_000
    schedule.request_data_stream(mavlink.MAV_DATA_STREAM_ALL, 4, 0)
    assert schedule.interval_us("ATTITUDE") == schedule.interval_us("WIND") == -1
    assert schedule.interval_us("HEARTBEAT") == 1_000_000  # in no group: untouched


def test_rate_overrides():
    rates = resolve_rates_hz(20.0, {"GPS_RAW_INT": 0.0, "HEARTBEAT": 2.0})
    assert rates["GPS_RAW_INT"] == 0.0 and rates["HEARTBEAT"] == 2.0 and rates["ATTITUDE"] == 20.0
    assert "GPS_RAW_INT" not in TelemetrySchedule(20.0, rates).due(0)
    with pytest.raises(ValueError, match="NOPE"):
        resolve_rates_hz(20.0, {"NOPE": 1.0})


def test_extreme_states_still_encode():
    # a runaway ideal vehicle: integer fields saturate instead of failing to pack
    vehicle = Unicycle("far", 1e9, -1e9, 2.0, 5e5, 1e8, UNBOUNDED_UNICYCLE, 0.01)
    telemetry = TelemetryEncoder(encoder(1), (47.0, 8.0, 488.0), 0)
    autopilot = Autopilot(Parameters(arduplane_parameters(1, UNBOUNDED_UNICYCLE, 5e5, 3.0)), vehicle.state, Mode.RTL)
    autopilot.update(0.0, 0.05, vehicle.state)
    packets = telemetry.packets(list(STREAMS), 12.5, vehicle.state, autopilot, BodyRates())
    assert len(packets) == len(STREAMS)
    decoded = {m.get_type(): m for p in packets for m in (decode_datagram(p) or [])}
    assert decoded["GLOBAL_POSITION_INT"].vx == -32768  # heading 2 rad: flying south, fast
    assert decoded["GLOBAL_POSITION_INT"].vy == 32767
    assert decoded["GPS_RAW_INT"].vel == 65534
    assert -900_000_000 <= decoded["GLOBAL_POSITION_INT"].lat <= 900_000_000
    assert decoded["HEARTBEAT"].custom_mode == Mode.RTL
    assert 0 <= decoded["VFR_HUD"].heading <= 359
    assert decoded["NAV_CONTROLLER_OUTPUT"].wp_dist == 65535  # saturated


def test_pitch_estimate():
    level = Unicycle("u", airspeed_mps=40.0).state
    assert pitch_estimate_rad(level) == 0.0
    climbing = replace(level, climb_rate_mps=4.0, angle_of_attack_rad=0.05, bank_rad=math.radians(60.0))
    assert pitch_estimate_rad(climbing) == pytest.approx(math.asin(0.1) + 0.05 * 0.5)


def test_clamp_text_names_what_changed():
    text = clamp_text(VehicleCommand(80.0, 0.5, 100.0), FlownCommand(65.0, 0.2, 100.0, True, True, False))
    assert text == "clamp airspeed 80.0->65.0 m/s, turn 0.500->0.200 rad/s"
    bank = clamp_text(VehicleCommand(40.0, 0.0, 100.0, bank_rad=1.0),
                      FlownCommand(40.0, 0.2, 100.0, bank_rad=0.7, bank_clamped=True))
    assert bank == "clamp bank 1.000->0.700 rad"


def test_body_rates_of_a_banked_climbing_turn():
    # p = phi' - psi' sin(theta), q = theta' cos(phi) + psi' sin(phi) cos(theta),
    # r = -theta' sin(phi) + psi' cos(phi) cos(theta): the Euler-rate to body-rate map
    before = replace(Unicycle("u", airspeed_mps=40.0).state, bank_rad=0.5, turn_rate_rps=0.1)
    after = replace(before, bank_rad=0.52, climb_rate_mps=2.0)
    theta = pitch_estimate_rad(after)
    rates = body_rates(before, after, 0.05)
    theta_dot = theta / 0.05
    assert rates.p == pytest.approx(0.4 - 0.1 * math.sin(theta))
    assert rates.q == pytest.approx(theta_dot * math.cos(0.52) + 0.1 * math.sin(0.52) * math.cos(theta))
    assert rates.r == pytest.approx(-theta_dot * math.sin(0.52) + 0.1 * math.cos(0.52) * math.cos(theta))
    steady = body_rates(None, replace(before, bank_rad=math.radians(30.0)), 0.05)
    assert steady.r == pytest.approx(0.1 * math.cos(math.radians(30.0)))  # 13 % below psi' at 30 deg


def test_truth_recorder_grows_past_its_estimate(tmp_path):
    vehicles = [Unicycle("a", airspeed_mps=10.0), Unicycle("b", 5.0, 5.0, 1.0, 20.0, 50.0)]
    recorder = TruthRecorder(tmp_path / "truth.npz", [v.name for v in vehicles], expected_ticks=2)
    for k in range(5):
        if k == 2:
            vehicles[0].set_engine_failed(True)
        recorder.on_tick(0.05 * k, [v.state for v in vehicles], [k == 3, False])
        for v in vehicles:
            v.advance(0.05)
    recorder.close()
    recorder.close()  # idempotent
    truth = load_truth(tmp_path / "truth.npz")
    assert truth.names == ("a", "b") and truth.vehicle("b") == 1
    assert np.allclose(truth.time_s, 0.05 * np.arange(5))
    for name in ARRAY_FIELDS:
        assert getattr(truth, name).shape == (5, 2), name
    assert truth.failsafe[:, 0].tolist() == [False, False, False, True, False]
    assert truth.failsafe.dtype == bool and truth.clamped.dtype == bool
    assert truth.engine_failed[:, 0].tolist() == [False, False, True, True, True]
    assert not truth.engine_failed[:, 1].any() and truth.engine_failed.dtype == bool
    assert np.allclose(truth.north_m[:, 0], 10.0 * 0.05 * np.arange(5))
    assert np.all(truth.altitude_m[:, 1] == 50.0) and np.all(truth.flown_airspeed_mps[:, 1] == 20.0)
