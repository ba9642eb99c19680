"""Telemetry a client receives from a lockstep bridge: every stream of the table in
docs/mavlink.md, from every system, with ArduPlane's fields and rates."""

import math
from collections import Counter

import numpy as np
import pytest
from scripted import GUIDED, change_speed, fly_scripted, roll_target, set_mode

from aircraft import Unicycle
from contract import EkfOrigin, LocalFrame, envelope_for, local_about_origin, ned_to_geodetic
from contract.wire import FLOWN_BASE_MODE, LOCKSTEP_COMPONENT_ID, Mode, mavlink
from sitl.bridge import BridgeConfig
from sitl.records import load_truth

DURATION_S = 10.0
GUIDANCE_HZ = 20.0
TELEMETRY_HZ = 10.0
N_TICKS = round(DURATION_S * GUIDANCE_HZ)
BURSTS = N_TICKS + 1  # ticks 0..N-1 plus the final state at t = duration
START_UNIX_S = 1_767_225_600.0
HOME = (47.397742, 8.545594, 488.0)
WIND_NE_MPS = (3.0, -4.0)
FRAME = LocalFrame(*HOME)
ORIGIN = EkfOrigin.at(*HOME)
STREAMS = (
    "HEARTBEAT", "SYS_STATUS", "SYSTEM_TIME", "HOME_POSITION", "GLOBAL_POSITION_INT", "GPS_RAW_INT",
    "POSITION_TARGET_GLOBAL_INT", "WIND", "LOCAL_POSITION_NED", "ATTITUDE", "VFR_HUD", "NAV_CONTROLLER_OUTPUT",
)
RATES_HZ = {"HEARTBEAT": 1.0, "SYS_STATUS": 1.0, "SYSTEM_TIME": 1.0, "HOME_POSITION": 0.2,
            "GLOBAL_POSITION_INT": 5.0, "GPS_RAW_INT": 5.0, "POSITION_TARGET_GLOBAL_INT": 1.0, "WIND": 1.0}
BANKS_RAD = {1: math.radians(30.0), 2: 0.0, 3: -0.2}


def fleet():
    envelope = envelope_for("c172p")
    vehicles = [
        Unicycle("lead", 0.0, 0.0, 0.3, 40.0, 300.0, envelope, 1 / 120),
        Unicycle("left", -80.0, -60.0, 0.3, 42.0, 310.0, envelope, 1 / 120),
        Unicycle("right", -80.0, 60.0, 0.3, 44.0, 320.0, envelope, 1 / 120),
    ]
    for vehicle in vehicles:  # WIND reports each vehicle's own wind
        vehicle.set_wind(*WIND_NE_MPS)
    return vehicles


def turning(time_s, view):
    # all switched to GUIDED at the first tick; vehicle 1 banks right, 2 holds, 3 banks left
    first = [m for sid in (1, 2, 3) for m in (set_mode(sid, GUIDED), change_speed(sid, 38.0 + 2.0 * sid))]
    return (first if view.tick == 1 else []) + [roll_target(sid, bank) for sid, bank in BANKS_RAD.items()]


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    out_dir = tmp_path_factory.mktemp("telemetry")
    config = BridgeConfig(
        duration_s=DURATION_S, guidance_hz=GUIDANCE_HZ, telemetry_hz=TELEMETRY_HZ, bind_port=0,
        out_dir=out_dir, startup_timeout_s=10.0, lockstep_timeout_s=10.0,
    )
    result, client = fly_scripted(fleet(), config, turning)
    return result, client, load_truth(out_dir / "truth.npz")


def expected_count(rate_hz):
    period = round(GUIDANCE_HZ / rate_hz)
    return len(range(0, BURSTS, period))


@pytest.mark.sitl
def test_every_stream_from_every_system_at_its_rate(flight):
    result, client, _ = flight
    counts = Counter((m.get_srcSystem(), m.get_type()) for m in client.messages)
    # the mode change to GUIDED sends one HEARTBEAT more at once, as ArduPlane does
    extra = {"HEARTBEAT": 1}
    for system_id in (1, 2, 3):
        for name in STREAMS:
            expected = expected_count(RATES_HZ.get(name, TELEMETRY_HZ)) + extra.get(name, 0)
            assert counts[(system_id, name)] == expected, (system_id, name)
    # one lockstep request per tick, from system 1's lockstep component only
    timesyncs = [m for m in client.messages if m.get_type() == "TIMESYNC"]
    assert len(timesyncs) == N_TICKS
    assert {(m.get_srcSystem(), m.get_srcComponent(), m.tc1) for m in timesyncs} == {(1, LOCKSTEP_COMPONENT_ID, 0)}
    assert {m.get_srcComponent() for m in client.messages if m.get_type() != "TIMESYNC"} == {1}
    # the bridge's own counters agree with what arrived
    for name in STREAMS:
        expected = 3 * (expected_count(RATES_HZ.get(name, TELEMETRY_HZ)) + extra.get(name, 0))
        assert result.counters.telemetry_sent_by_type[name] == expected


@pytest.mark.sitl
def test_time_boot_ms_is_simulation_time(flight):
    _, client, _ = flight
    fast_ms = [k * 100 for k in range(expected_count(TELEMETRY_HZ))]
    for system_id in (1, 2, 3):
        for name in ("LOCAL_POSITION_NED", "ATTITUDE"):
            assert [m.time_boot_ms for m in client.of(name, system_id)] == fast_ms
        assert [m.time_boot_ms for m in client.of("GLOBAL_POSITION_INT", system_id)] == list(range(0, 10001, 200))
        assert [m.time_usec for m in client.of("GPS_RAW_INT", system_id)] == list(range(0, 10_000_001, 200_000))
        system_time = client.of("SYSTEM_TIME", system_id)
        assert [m.time_boot_ms for m in system_time] == list(range(0, 10001, 1000))
        assert [m.time_unix_usec for m in system_time] == [
            int(START_UNIX_S * 1e6) + k * 1_000_000 for k in range(11)
        ]


def truth_row(truth, time_ms):
    row = round(time_ms / 1000 * GUIDANCE_HZ)
    assert math.isclose(truth.time_s[row], time_ms / 1000)
    return row


@pytest.mark.sitl
def test_local_position_attitude_and_hud_match_truth(flight):
    _, client, truth = flight
    for v, system_id in enumerate((1, 2, 3)):
        for m in client.of("LOCAL_POSITION_NED", system_id):
            k = truth_row(truth, m.time_boot_ms)
            # about the EKF origin, home as GPS_GLOBAL_ORIGIN says it, in ArduPilot's flat map:
            # within float32 of it (0.5 ulp below 512 m: 2**-15 m), 0.1 m off tangent-plane metres
            x, y, z, vx, vy = local_about_origin(FRAME, ORIGIN, truth.north_m[k, v], truth.east_m[k, v],
                                               truth.altitude_m[k, v], truth.velocity_north_mps[k, v],
                                               truth.velocity_east_mps[k, v])
            assert (m.x, m.y, m.z) == pytest.approx((x, y, z), abs=2.0**-15)
            assert (m.vx, m.vy) == pytest.approx((vx, vy), abs=1e-5)
            assert m.vz == pytest.approx(-truth.climb_rate_mps[k, v], abs=1e-5)
        for m in client.of("ATTITUDE", system_id):
            k = truth_row(truth, m.time_boot_ms)
            assert m.roll == pytest.approx(truth.bank_rad[k, v], abs=1e-6)
            assert m.pitch == 0.0  # level flight, no angle of attack: the unicycle's pitch
            assert m.yaw == pytest.approx(truth.heading_rad[k, v], abs=1e-6)
            if k >= 2:  # in a steady bank: the body rates of a heading rate psi' at bank phi
                phi, psi_dot = truth.bank_rad[k, v], truth.turn_rate_rps[k, v]
                assert m.rollspeed == pytest.approx(0.0, abs=1e-7)
                assert m.pitchspeed == pytest.approx(psi_dot * math.sin(phi), abs=1e-7)
                assert m.yawspeed == pytest.approx(psi_dot * math.cos(phi), abs=1e-7)
        huds = client.of("VFR_HUD", system_id)
        for k_fast, m in enumerate(huds):  # VFR_HUD has no time field: the n-th one is tick 2n
            k = 2 * k_fast
            assert m.airspeed == pytest.approx(truth.airspeed_mps[k, v], abs=1e-5)
            assert m.groundspeed == pytest.approx(truth.ground_speed_mps[k, v], abs=1e-5)
            assert m.heading == round(math.degrees(truth.heading_rad[k, v])) % 360
            assert m.alt == pytest.approx(HOME[2] + truth.altitude_m[k, v], abs=1e-3)
            assert m.climb == pytest.approx(truth.climb_rate_mps[k, v], abs=1e-6)
            assert 0 <= m.heading <= 359
    # the right-turning vehicle's heading swept 0.5 rad, so the comparisons above
    # covered a range of headings, not one
    assert np.ptp(np.unwrap(truth.heading_rad[:, 0])) > 0.45


@pytest.mark.sitl
def test_global_position_and_gps_are_flat_earth_about_home(flight):
    _, client, truth = flight
    for v, system_id in enumerate((1, 2, 3)):
        gps = client.of("GPS_RAW_INT", system_id)
        for m, g in zip(client.of("GLOBAL_POSITION_INT", system_id), gps, strict=False):
            k = truth_row(truth, m.time_boot_ms)
            lat, lon = ned_to_geodetic(truth.north_m[k, v], truth.east_m[k, v], HOME[0], HOME[1])
            assert m.lat == round(lat * 1e7) and m.lon == round(lon * 1e7)
            assert m.alt == round((HOME[2] + truth.altitude_m[k, v]) * 1000)
            assert m.relative_alt == round(truth.altitude_m[k, v] * 1000)
            assert m.vx == round(truth.velocity_north_mps[k, v] * 100)
            assert m.vy == round(truth.velocity_east_mps[k, v] * 100)
            assert m.hdg == round(math.degrees(truth.heading_rad[k, v]) * 100) % 36000
            assert (g.lat, g.lon, g.alt) == (m.lat, m.lon, m.alt)
            assert g.fix_type == mavlink.GPS_FIX_TYPE_3D_FIX and g.satellites_visible == 10
            assert g.vel == round(truth.ground_speed_mps[k, v] * 100)
            assert g.cog == round(math.degrees(truth.course_rad[k, v]) * 100) % 36000
        for m in client.of("HOME_POSITION", system_id):
            assert (m.latitude, m.longitude, m.altitude) == (
                round(HOME[0] * 1e7), round(HOME[1] * 1e7), round(HOME[2] * 1000)
            )


@pytest.mark.sitl
def test_heartbeat_and_status(flight):
    _, client, _ = flight
    for system_id in (1, 2, 3):
        heartbeats = client.of("HEARTBEAT", system_id)
        for m in heartbeats:
            assert (m.type, m.autopilot) == (mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA)
            # GCS_MAVLINK_Plane::base_mode for GUIDED, LOITER, CIRCLE and RTL: 217
            assert m.base_mode == FLOWN_BASE_MODE == 217
            assert m.system_status == mavlink.MAV_STATE_ACTIVE
        # LOITER at the start, then GUIDED (the one sent at once on the change, and every second)
        assert [m.custom_mode for m in heartbeats] == [Mode.LOITER] + [Mode.GUIDED] * (len(heartbeats) - 1)
        for m in client.of("SYS_STATUS", system_id):
            assert m.onboard_control_sensors_present & mavlink.MAV_SYS_STATUS_SENSOR_GPS
            # every present sensor healthy; the absent geofence healthy too (no false breach)
            assert m.onboard_control_sensors_health == (
                m.onboard_control_sensors_present | mavlink.MAV_SYS_STATUS_GEOFENCE
            )
        texts = [m.text for m in client.of("STATUSTEXT", system_id)]
        assert texts == ["mission end"]


@pytest.mark.sitl
def test_nav_controller_output_reports_the_bank_commanded(flight):
    _, client, truth = flight
    for v, system_id in enumerate((1, 2, 3)):
        navs = client.of("NAV_CONTROLLER_OUTPUT", system_id)
        for k_fast, m in enumerate(navs):  # no time field: the n-th one is tick 2n
            k = 2 * k_fast
            if k >= 1:  # row k flies the command of tick k - 1, the last one reported
                assert m.nav_roll == pytest.approx(math.degrees(truth.flown_bank_rad[k, v]), abs=1e-5)
                assert m.aspd_error == pytest.approx(0.0, abs=1e-3)  # the unicycle flies its airspeed
                assert m.alt_error == 0.0
        assert navs[-1].nav_roll == pytest.approx(math.degrees(BANKS_RAD[system_id]), abs=1e-5)


@pytest.mark.sitl
def test_wind_and_the_guided_point(flight):
    _, client, truth = flight
    for v, system_id in enumerate((1, 2, 3)):
        for m in client.of("WIND", system_id):
            # the direction the wind blows from, degrees: from the south-east toward the north-west
            assert m.direction == pytest.approx(math.degrees(math.atan2(4.0, -3.0)), abs=1e-4)
            assert (m.speed, m.speed_z) == (pytest.approx(5.0), 0.0)
        targets = client.of("POSITION_TARGET_GLOBAL_INT", system_id)
        # GUIDED was entered at the start point: the guided point, at the start altitude
        lat, lon = ned_to_geodetic(truth.north_m[0, v], truth.east_m[0, v], HOME[0], HOME[1])
        for m in targets[1:]:
            assert (m.lat_int, m.lon_int) == (round(lat * 1e7), round(lon * 1e7))
            assert m.alt == pytest.approx(HOME[2] + truth.altitude_m[0, v], abs=1e-3)
            assert m.coordinate_frame == mavlink.MAV_FRAME_GLOBAL and m.type_mask == 0xFFF8


@pytest.mark.sitl
def test_bursts_fill_datagrams_below_1400_bytes():
    # eight systems: a full burst (tick 0) is about 3 kB, so it must be split
    envelope = envelope_for("c172p")
    vehicles = [Unicycle(f"v{i}", 10.0 * i, 0.0, 0.0, 40.0, 300.0, envelope, 1 / 120) for i in range(8)]
    config = BridgeConfig(duration_s=1.0, bind_port=0, startup_timeout_s=10.0, lockstep_timeout_s=10.0)
    result, client = fly_scripted(vehicles, config)
    assert max(client.datagram_bytes) < 1400
    # the first datagram was filled until the next packet (at most 280 bytes) didn't fit
    assert client.datagram_bytes[0] >= 1400 - 280
    # more datagrams than bursts: the big ones were split
    assert len(client.datagram_bytes) > result.ticks + 1


@pytest.mark.sitl
def test_a_small_burst_is_one_datagram():
    config = BridgeConfig(duration_s=2.0, bind_port=0, startup_timeout_s=10.0, lockstep_timeout_s=10.0)
    result, client = fly_scripted([Unicycle("solo", airspeed_mps=40.0)], config)
    # one datagram per burst: 40 ticks and the final state. (Tick 0's burst went out
    # before the client had spoken; the bridge re-sent it when the client's heartbeat came.)
    assert len(client.datagram_bytes) == 41
    assert result.counters.datagrams_sent == 41
