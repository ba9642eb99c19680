"""Every hosted ArduPlane has its own EKF origin and home (sitl/arduplane/telemetry.py,
system.py): LOCAL_POSITION_NED about it, GPS_GLOBAL_ORIGIN at start and on request,
HOME_POSITION at it, RTL to it; the truth stays in the mission frame."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scripted import command_long, fly_scripted, set_mode

from aircraft import Unicycle
from contract import EkfOrigin, LocalFrame, envelope_for, local_about_origin, ned_to_geodetic
from contract.wire import Mode, mavlink
from sitl.bridge import BridgeConfig
from sitl.records import load_truth

HOME = (47.397742, 8.545594, 488.0)
FRAME = LocalFrame(*HOME)
#: Origins km from home in two directions, where each aircraft armed.
ORIGINS_NE_M = ((-4000.0, -3000.0), (2500.0, 6000.0))
ORIGIN_ID = mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN


def origin_at(north_m: float, east_m: float) -> EkfOrigin:
    lat, lon, _ = FRAME.to_geodetic(north_m, east_m, 0.0)
    return EkfOrigin.at(math.degrees(lat), math.degrees(lon), HOME[2])


ORIGINS = tuple(origin_at(*ne) for ne in ORIGINS_NE_M)
REQUESTS = {
    2: [command_long(1, mavlink.MAV_CMD_REQUEST_MESSAGE, ORIGIN_ID),
        command_long(2, mavlink.MAV_CMD_GET_HOME_POSITION)],
    3: [set_mode(2, Mode.RTL)],
}


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    out_dir = tmp_path_factory.mktemp("origins")
    envelope = envelope_for("c172p")
    vehicles = [Unicycle("one", 100.0, -50.0, 0.4, 40.0, 300.0, envelope, 1 / 120),
                Unicycle("two", -80.0, 60.0, -0.3, 42.0, 320.0, envelope, 1 / 120)]
    config = BridgeConfig(duration_s=3.0, bind_port=0, startup_timeout_s=10.0, lockstep_timeout_s=10.0,
                          failsafe_timeout_s=100.0, out_dir=out_dir, origins=ORIGINS)
    result, client = fly_scripted(vehicles, config, lambda time_s, view: REQUESTS.get(view.tick - 1, []))
    return result, client, load_truth(out_dir / "truth.npz")


@pytest.mark.sitl
def test_local_position_is_about_the_aircrafts_own_origin(flight):
    """Each LOCAL_POSITION_NED is what ArduPilot reports about its origin of the truth's point
    (contract/ekf_origin.py), within float32: 0.5 ulp of ~5-8 km is 0.24-0.49 mm."""
    _, client, truth = flight
    times_ms = np.round(truth.time_s * 1000).astype(int)
    for v, origin in enumerate(ORIGINS):
        messages = client.of("LOCAL_POSITION_NED", v + 1)
        assert len(messages) > 20
        for m in messages:
            k = int(np.searchsorted(times_ms, m.time_boot_ms))
            expected = local_about_origin(FRAME, origin, truth.north_m[k, v], truth.east_m[k, v],
                                          truth.altitude_m[k, v], truth.velocity_north_mps[k, v],
                                          truth.velocity_east_mps[k, v])
            assert (m.x, m.y, m.z) == pytest.approx(expected[:3], abs=2.0**-11)
            assert (m.vx, m.vy) == pytest.approx(expected[3:], abs=1e-5)  # float32 of ~40 m/s: 2e-6
            # the truth is in the mission frame, kilometres from the aircraft's own
            assert math.hypot(m.x - truth.north_m[k, v], m.y - truth.east_m[k, v]) > 4000.0


@pytest.mark.sitl
def test_gps_global_origin_comes_at_start_and_on_request(flight):
    """As AP_AHRS::set_home sends MSG_ORIGIN when home is set, REQUEST_MESSAGE(49) and
    GET_HOME_POSITION (with HOME_POSITION) send it again: the very integers flown."""
    _, client, _ = flight
    for v, origin in enumerate(ORIGINS):
        origins = client.of("GPS_GLOBAL_ORIGIN", v + 1)
        assert len(origins) == 2
        assert {(m.latitude, m.longitude, m.altitude) for m in origins} == {(origin.lat_e7, origin.lon_e7,
                                                                              origin.alt_mm)}
    assert len(client.of("HOME_POSITION", 2)) == 1 + 1  # streamed at t = 0, and with GET_HOME_POSITION
    acks = {(m.get_srcSystem(), m.command): m.result for m in client.of("COMMAND_ACK")}
    assert acks[(1, mavlink.MAV_CMD_REQUEST_MESSAGE)] == mavlink.MAV_RESULT_ACCEPTED
    assert acks[(2, mavlink.MAV_CMD_GET_HOME_POSITION)] == mavlink.MAV_RESULT_ACCEPTED


@pytest.mark.sitl
def test_home_is_where_the_aircraft_armed_and_rtl_goes_there(flight):
    _, client, _ = flight
    for v, origin in enumerate(ORIGINS):
        for m in client.of("HOME_POSITION", v + 1):
            assert (m.latitude, m.longitude, m.altitude) == (origin.lat_e7, origin.lon_e7, origin.alt_mm)
    # system 2 went to RTL at tick 4: its loiter centre is its own home, not the mission's
    lat_deg, lon_deg = ned_to_geodetic(*ORIGINS_NE_M[1], HOME[0], HOME[1])
    targets = [m for m in client.of("POSITION_TARGET_GLOBAL_INT", 2) if m.time_boot_ms > 200]
    assert targets
    for m in targets:
        # the home's 1e-7 deg rounding and the tangent plane's 5 mm sag 6.5 km out: within 2e-7 deg
        assert abs(m.lat_int - lat_deg * 1e7) <= 2 and abs(m.lon_int - lon_deg * 1e7) <= 2


@pytest.mark.sitl
def test_truth_stays_in_the_mission_frame(flight):
    _, _, truth = flight
    assert (truth.north_m[0, 0], truth.east_m[0, 0]) == pytest.approx((100.0, -50.0), abs=1e-9)


def test_an_origin_that_is_not_an_ekf_origin_is_refused():
    with pytest.raises(ValueError, match=r"BridgeConfig\.origins must be EkfOrigins"):
        BridgeConfig(duration_s=1.0, origins=((47.0, 8.0, 488.0),))  # type: ignore[arg-type]
