"""AircraftTelemetry places each LOCAL_POSITION_NED about its aircraft's EKF origin in the
mission's frame (guidance/guide/telemetry.py), and drops what comes before an origin."""

import pytest

from contract import EkfOrigin, LocalFrame, local_about_origin
from contract.wire import mavlink
from guidance.guide import AircraftTelemetry

HOME = (47.397742, 8.545594, 488.0)
FRAME = LocalFrame(*HOME)
ORIGIN = EkfOrigin(474337104, 85058295, 488000)  # 4 km north, 3 km west of home
#: Half a float32 ulp below 8192 m, through the map's Jacobian, plus to_geodetic's 1e-6 m stop.
TOLERANCE_M = 0.5 * 2.0**-11 * 1.002 + 2e-6


def feed(telemetry, t_ms, north_m, east_m, altitude_m):
    x, y, z, vx, vy = local_about_origin(FRAME, ORIGIN, north_m, east_m, altitude_m, 40.0, 10.0)
    telemetry.on_message(mavlink.MAVLink_local_position_ned_message(t_ms, x, y, z, vx, vy, -1.0),
                         mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED)
    telemetry.on_message(mavlink.MAVLink_attitude_message(t_ms, 0.0, 0.0, 0.24, 0.0, 0.0, 0.0),
                         mavlink.MAVLINK_MSG_ID_ATTITUDE)
    telemetry.on_message(mavlink.MAVLink_vfr_hud_message(41.0, 41.0, 14, 50, 788.0, 1.0),
                         mavlink.MAVLINK_MSG_ID_VFR_HUD)


def test_positions_before_the_origin_are_dropped_and_counted():
    telemetry = AircraftTelemetry(frame=FRAME)
    feed(telemetry, 0, 120.0, -80.0, 300.0)
    feed(telemetry, 50, 122.0, -79.5, 300.0)
    assert telemetry.unplaced == 2 and telemetry.local is None and telemetry.motion() is None


def test_once_the_origin_is_known_positions_are_placed_in_the_mission_frame():
    telemetry = AircraftTelemetry(frame=FRAME)
    telemetry.set_origin(ORIGIN)
    feed(telemetry, 0, 120.0, -80.0, 300.0)
    local = telemetry.local
    assert (local.x, local.y) == pytest.approx((120.0, -80.0), abs=TOLERANCE_M)
    assert (local.z, local.vz) == (pytest.approx(-300.0, abs=TOLERANCE_M), -1.0)
    assert (local.vx, local.vy) == pytest.approx((40.0, 10.0), abs=1e-5)  # float32 of 40 m/s: 2e-6
    assert telemetry.unplaced == 0


def test_an_origin_needs_a_frame():
    with pytest.raises(ValueError, match="needs a frame"):
        AircraftTelemetry().set_origin(ORIGIN)
