"""The bridge against ArduPlane: GUIDED slew commands, speed, altitude and reposition
commands, COMMAND_LONG against COMMAND_INT, and the position-target messages.

As in tests/test_arduplane_contract.py: pymavlink messages to a real bridge of ideal
aircraft in the c172p's envelope (AIRSPEED_MIN 30, AIRSPEED_MAX 65 m/s), ArduPlane's
results and behaviour from its source (ArduPlane/GCS_MAVLink_Plane.cpp unless named).
"""

import math

import numpy as np
import pytest
from arduplane_link import (
    GRAVITY_MPS2,
    GUIDED,
    LOITER,
    ORBIT_CENTRE_TOLERANCE,
    apm,
    at,
    attitude,
    command_int,
    do_set_mode,
    fly,
    long,
    orbit_centre,
    unicycle,
)

from contract import DEFAULT_HOME

pytestmark = pytest.mark.sitl

TICK_S = 0.05
HOME_ALT_M = DEFAULT_HOME.alt_m  # BridgeConfig's default home
ACCEPTED, DENIED, FAILED = apm.MAV_RESULT_ACCEPTED, apm.MAV_RESULT_DENIED, apm.MAV_RESULT_FAILED
SPEED = apm.MAV_CMD_GUIDED_CHANGE_SPEED
ALTITUDE = apm.MAV_CMD_GUIDED_CHANGE_ALTITUDE
HEADING = apm.MAV_CMD_GUIDED_CHANGE_HEADING
REL_INT = apm.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def guided(schedule):
    full = {0.5: [do_set_mode(GUIDED)]}
    for time_s, actions in schedule.items():
        full.setdefault(time_s, []).extend(actions)
    return at(full)


def flown_after(flight, field_name, time_s, vehicle=0):
    """The value flown on the tick after a command sent at ``time_s``."""
    return flight.series(field_name, vehicle)[flight.rows(time_s + TICK_S, time_s + 2 * TICK_S)][0]


@pytest.fixture(scope="module")
def baseline(tmp_path_factory):
    """GUIDED from 0.5 s, nothing else sent: what ignored messages must leave unchanged."""
    return fly([unicycle()], tmp_path_factory.mktemp("guided"), 4.0, guided({}))


def assert_same(flight, baseline, fields=("north_m", "east_m", "heading_rad", "bank_rad",
                                          "flown_airspeed_mps", "flown_altitude_m")):
    for name in fields:
        np.testing.assert_array_equal(getattr(flight.truth, name), getattr(baseline.truth, name), err_msg=name)


def home_offset_deg(north_m, east_m):
    """(lat, lon) in degrees of a point north_m, east_m from home, on WGS-84's meridian
    and prime-vertical radii (error ~ (d / 6400 km)^2 of d: micrometres at a few km)."""
    a, e2 = 6378137.0, 6.69437999014e-3
    lat_deg = DEFAULT_HOME.lat_deg
    s2 = math.sin(math.radians(lat_deg)) ** 2
    meridian = a * (1 - e2) / (1 - e2 * s2) ** 1.5
    normal = a / math.sqrt(1 - e2 * s2)
    return (lat_deg + math.degrees(north_m / meridian),
            DEFAULT_HOME.lon_deg + math.degrees(east_m / (normal * math.cos(math.radians(lat_deg)))))


# ---- MAV_CMD_GUIDED_CHANGE_SPEED (handle_command_int_guided_slew_commands) ------------


def test_guided_change_speed_is_flown_from_command_int_and_command_long(tmp_path):
    # param1 0 = airspeed, param2 m/s, param3 0 = at once; COMMAND_LONG is converted to
    # COMMAND_INT (GCS_Common.cpp try_command_long_as_command_int).
    flight = fly([unicycle()], tmp_path, 3.0, guided({
        1.0: [command_int(SPEED, 0, 0, 50.0, 0.0)], 2.0: [long(SPEED, 0, 35.0, 0.0)]}))
    assert flight.acks(SPEED) == [ACCEPTED, ACCEPTED]
    assert flown_after(flight, "flown_airspeed_mps", 1.0) == pytest.approx(50.0, abs=1e-5)
    assert flown_after(flight, "flown_airspeed_mps", 2.0) == pytest.approx(35.0, abs=1e-5)


def test_guided_change_speed_refusals(tmp_path, baseline):
    # DENIED for a speed type other than airspeed; FAILED outside [AIRSPEED_MIN,
    # AIRSPEED_MAX] (mode_guided.cpp handle_change_airspeed) and outside GUIDED.
    flight = fly([unicycle()], tmp_path, 4.0, at({
        0.2: [long(SPEED, 0, 50.0)],
        0.5: [do_set_mode(GUIDED)],
        1.0: [long(SPEED, 1, 50.0)], 1.5: [long(SPEED, 0, 70.0)], 2.0: [long(SPEED, 0, 25.0)]}))
    assert flight.acks(SPEED) == [FAILED, DENIED, FAILED, FAILED]
    assert_same(flight, baseline)


def test_guided_change_speed_slews_at_the_acceleration(tmp_path):
    # ArduPlane/navigation.cpp Plane::calc_airspeed_errors: the target moves at param3.
    flight = fly([unicycle()], tmp_path, 8.0, guided({1.0: [long(SPEED, 0, 48.0, 2.0)]}))
    airspeed = flight.series("flown_airspeed_mps")
    time_s = flight.truth.time_s
    start = airspeed[flight.rows(1.0, 1.0 + TICK_S)][0]  # GUIDED's airspeed before the command
    ramp = flight.rows(1.0 + 2 * TICK_S, 1.0 + (48.0 - start) / 2.0 - TICK_S)
    np.testing.assert_allclose(airspeed[ramp], start + 2.0 * (time_s[ramp] - 1.0), atol=2.0 * 2 * TICK_S)
    np.testing.assert_allclose(airspeed[flight.rows(5.0 + 2 * TICK_S)], 48.0, atol=1e-5)


# ---- MAV_CMD_GUIDED_CHANGE_ALTITUDE -------------------------------------------------


def test_guided_change_altitude_frames(tmp_path):
    # COMMAND_INT: z in the frame (above home for RELATIVE_ALT, AMSL for GLOBAL);
    # COMMAND_LONG: param7, frame GLOBAL_RELATIVE_ALT (convert_COMMAND_LONG_to_COMMAND_INT).
    flight = fly([unicycle()], tmp_path, 4.0, guided({
        1.0: [command_int(ALTITUDE, REL_INT, 0, 0, 0.0, z=350.0)],
        2.0: [command_int(ALTITUDE, apm.MAV_FRAME_GLOBAL_INT, 0, 0, 0.0, z=HOME_ALT_M + 320.0)],
        3.0: [long(ALTITUDE, 0, 0, 0.0, 0, 0, 0, 330.0)]}))
    assert flight.acks(ALTITUDE) == [ACCEPTED] * 3
    for sent_s, above_home_m in ((1.0, 350.0), (2.0, 320.0), (3.0, 330.0)):
        assert flown_after(flight, "flown_altitude_m", sent_s) == pytest.approx(above_home_m, abs=1e-3)


def test_guided_change_altitude_refusals(tmp_path, baseline):
    # DENIED for z = 0, z = -1 and a frame with no altitude meaning; FAILED outside GUIDED.
    flight = fly([unicycle()], tmp_path, 4.0, at({
        0.2: [command_int(ALTITUDE, REL_INT, z=350.0)], 0.5: [do_set_mode(GUIDED)],
        1.0: [command_int(ALTITUDE, REL_INT, z=0.0)], 1.5: [command_int(ALTITUDE, REL_INT, z=-1.0)],
        2.0: [command_int(ALTITUDE, apm.MAV_FRAME_LOCAL_NED, z=350.0)]}))
    assert flight.acks(ALTITUDE) == [FAILED, DENIED, DENIED, DENIED]
    assert_same(flight, baseline)


def test_guided_change_altitude_slews_at_the_rate(tmp_path):
    # mode_guided.cpp ModeGuided::update_target_altitude: param3 m/s toward the target.
    flight = fly([unicycle()], tmp_path, 14.0, guided({1.0: [command_int(ALTITUDE, REL_INT, 0, 0, 2.0, z=320.0)]}))
    altitude = flight.series("flown_altitude_m")
    time_s = flight.truth.time_s
    ramp = flight.rows(1.0 + 2 * TICK_S, 10.0)  # GUIDED holds the 300 m it was entered at
    np.testing.assert_allclose(altitude[ramp], 300.0 + 2.0 * (time_s[ramp] - 1.0), atol=2.0 * 2 * TICK_S)
    np.testing.assert_allclose(altitude[flight.rows(11.0 + 2 * TICK_S)], 320.0, atol=1e-3)


# ---- MAV_CMD_GUIDED_CHANGE_HEADING --------------------------------------------------


def test_guided_change_heading_turns_within_the_lateral_acceleration(tmp_path):
    # param1 1 = heading, param2 deg, param3 lateral acceleration: ModeGuided::update
    # banks at most atan(param3 / g) (and the roll limit) until the heading is reached.
    flight = fly([unicycle()], tmp_path, 90.0, guided({1.0: [long(HEADING, 1, 90.0, 3.0)]}),
                 guidance_hz=10.0, telemetry_hz=10.0)
    assert flight.acks(HEADING) == [ACCEPTED]
    bank = flight.series("bank_rad")[flight.rows(1.2)]
    assert np.all(np.abs(bank) <= math.atan(3.0 / GRAVITY_MPS2) + 1e-4)
    heading = flight.series("heading_rad")[flight.rows(60.0)]
    np.testing.assert_allclose(np.degrees(heading), 90.0, atol=1.0)


def test_guided_change_heading_refusals_and_cancel(tmp_path):
    # FAILED outside GUIDED; DENIED for param2 outside [0, 360) or an unknown type;
    # param1 2 (HEADING_TYPE_DEFAULT) cancels and is ACCEPTED.
    flight = fly([unicycle()], tmp_path, 3.0, at({
        0.2: [long(HEADING, 1, 90.0, 3.0)], 0.5: [do_set_mode(GUIDED)],
        1.0: [long(HEADING, 1, 360.0, 3.0)], 1.2: [long(HEADING, 1, -1.0, 3.0)],
        1.4: [long(HEADING, 7, 90.0, 3.0)], 1.6: [long(HEADING, 2, 0.0, 0.0)]}))
    assert flight.acks(HEADING) == [FAILED, DENIED, DENIED, DENIED, ACCEPTED]


def test_a_forced_roll_overrides_the_heading_hold(tmp_path):
    # ModeGuided::update tries the forced roll before the heading controller.
    flight = fly([unicycle()], tmp_path, 3.0, guided({1.0: [long(HEADING, 1, 90.0, 3.0), attitude(0.1)]}))
    np.testing.assert_allclose(flight.series("bank_rad")[flight.rows(1.0 + TICK_S, 3.0)], 0.1, atol=2e-4)


# ---- other commands -------------------------------------------------------------------


def test_do_change_speed_in_guided_only(tmp_path):
    # handle_command_DO_CHANGE_SPEED: FAILED unless guided (or AUTO); Plane::do_change_speed
    # (commands_logic.cpp): airspeed within [AIRSPEED_MIN, AIRSPEED_MAX].
    flight = fly([unicycle()], tmp_path, 3.0, at({
        0.2: [long(apm.MAV_CMD_DO_CHANGE_SPEED, 0, 45.0, 0)], 0.5: [do_set_mode(GUIDED)],
        1.0: [long(apm.MAV_CMD_DO_CHANGE_SPEED, 0, 45.0, 0)], 2.0: [long(apm.MAV_CMD_DO_CHANGE_SPEED, 0, 70.0, 0)]}))
    assert flight.acks(apm.MAV_CMD_DO_CHANGE_SPEED) == [FAILED, ACCEPTED, FAILED]
    assert flown_after(flight, "flown_airspeed_mps", 1.0) == pytest.approx(45.0, abs=1e-5)
    assert flown_after(flight, "flown_airspeed_mps", 2.0) == pytest.approx(45.0, abs=1e-5)


def test_do_change_altitude_works_in_loiter_too(tmp_path):
    # handle_command_int_DO_CHANGE_ALTITUDE: any mode; param1 m, param2 MAV_FRAME.
    flight = fly([unicycle()], tmp_path, 3.0, at({
        1.0: [long(apm.MAV_CMD_DO_CHANGE_ALTITUDE, 340.0, apm.MAV_FRAME_GLOBAL_RELATIVE_ALT)],
        2.0: [long(apm.MAV_CMD_DO_CHANGE_ALTITUDE, 360.0, apm.MAV_FRAME_LOCAL_NED)]}))
    assert flight.acks(apm.MAV_CMD_DO_CHANGE_ALTITUDE) == [ACCEPTED, DENIED]
    assert flight.mode_at(2.9) == LOITER
    assert flown_after(flight, "flown_altitude_m", 2.0) == pytest.approx(340.0, abs=1e-3)


def test_do_reposition_moves_the_guided_point(tmp_path):
    # handle_command_int_do_reposition: COMMAND_INT only (COMMAND_LONG: COMMAND_INT_ONLY);
    # FAILED outside GUIDED unless param2 has MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, which
    # switches to GUIDED; DENIED for a bad latitude; the aircraft then loiters there.
    lat, lon = home_offset_deg(0.0, 1500.0)
    x, y = int(round(lat * 1e7)), int(round(lon * 1e7))
    reposition = apm.MAV_CMD_DO_REPOSITION
    flight = fly([unicycle()], tmp_path, 200.0, at({
        1.0: [command_int(reposition, REL_INT, -1, 0, 0, 0, x=x, y=y, z=300.0)],
        2.0: [long(reposition, -1, 0, 0, 0, lat, lon, 300.0)],
        3.0: [command_int(reposition, REL_INT, -1, 0, 0, 0, x=91 * 10**7, y=y, z=300.0)],
        4.0: [command_int(reposition, REL_INT, -1, apm.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, 0, 0,
                          x=x, y=y, z=300.0)]}), guidance_hz=10.0, telemetry_hz=10.0)
    assert flight.acks(reposition) == [FAILED, apm.MAV_RESULT_COMMAND_INT_ONLY, DENIED, ACCEPTED]
    assert flight.mode_at(3.9) == LOITER and flight.mode_at(5.5) == GUIDED
    last = flight.rows(120.0)
    north, east, radius = orbit_centre(flight.series("north_m")[last], flight.series("east_m")[last])
    assert math.hypot(north, east - 1500.0) < ORBIT_CENTRE_TOLERANCE * radius


def test_unknown_commands_are_unsupported_and_acks_go_to_the_sender(tmp_path):
    # GCS_Common.cpp handle_command_int_packet: UNSUPPORTED; handle_command_long /
    # handle_command_int: the ACK's target is msg.sysid / msg.compid.
    flight = fly([unicycle()], tmp_path, 2.0, at({1.0: [long(apm.MAV_CMD_DO_WINCH, 1, 0)]}))
    (ack,) = [h.message for h in flight.of("COMMAND_ACK", 1)]
    assert (ack.command, ack.result) == (apm.MAV_CMD_DO_WINCH, apm.MAV_RESULT_UNSUPPORTED)
    assert (ack.target_system, ack.target_component) == (255, apm.MAV_COMP_ID_MISSIONPLANNER)


def test_arming_and_capabilities(tmp_path):
    # GCS_Common.cpp handle_command_component_arm_disarm: already armed -> ACCEPTED; a
    # disarm in flight is refused by the arming checks (FAILED) unless forced.
    # handle_command_request_autopilot_capabilities: param1 must be 1, then AUTOPILOT_VERSION.
    arm, caps = apm.MAV_CMD_COMPONENT_ARM_DISARM, apm.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES
    flight = fly([unicycle()], tmp_path, 2.0, at({
        0.2: [long(arm, 1)], 0.4: [long(arm, 0)], 0.6: [long(caps, 1)], 0.8: [long(caps, 0)]}))
    assert flight.acks(arm) == [ACCEPTED, FAILED] and flight.acks(caps) == [ACCEPTED, FAILED]
    assert len(flight.of("AUTOPILOT_VERSION", 1)) == 1
    assert {h.message.base_mode & apm.MAV_MODE_FLAG_SAFETY_ARMED for h in flight.of("HEARTBEAT", 1)} == {
        apm.MAV_MODE_FLAG_SAFETY_ARMED}


def test_commands_reach_system_zero_and_their_own_component_only(tmp_path):
    # MAVLink_routing.cpp check_and_forward: system 0 is everyone; another component
    # than 0 or 1 is not the autopilot.
    flight = fly([unicycle("one"), unicycle("two", east_m=1000.0)], tmp_path, 3.0, at({
        1.0: [long(apm.MAV_CMD_DO_SET_MODE, 1, GUIDED, system=0)],
        2.0: [long(apm.MAV_CMD_DO_SET_MODE, 1, LOITER, system=1, component=apm.MAV_COMP_ID_CAMERA)]}))
    assert flight.acks(apm.MAV_CMD_DO_SET_MODE, 1) == [ACCEPTED]
    assert flight.acks(apm.MAV_CMD_DO_SET_MODE, 2) == [ACCEPTED]
    assert (flight.mode_at(2.9, 1), flight.mode_at(2.9, 2)) == (GUIDED, GUIDED)


# ---- SET_POSITION_TARGET_LOCAL_NED / _GLOBAL_INT --------------------------------------


def local_ned(frame, z_m, type_mask=0x0DF8, vx=10.0, yaw_rate=0.2):
    return lambda mav: mav.set_position_target_local_ned_send(
        0, 1, 1, frame, type_mask, 500.0, 200.0, z_m, vx, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, yaw_rate)


def global_int(frame, alt_m, type_mask=0x0DF8):
    lat, lon = home_offset_deg(3000.0, 3000.0)
    return lambda mav: mav.set_position_target_global_int_send(
        0, 1, 1, frame, type_mask, int(lat * 1e7), int(lon * 1e7), alt_m, 5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.3)


def test_local_ned_changes_only_the_altitude_by_minus_z(tmp_path, baseline):
    # handle_set_position_target_local_ned: GUIDED and MAV_FRAME_LOCAL_OFFSET_NED only;
    # next_WP_loc.alt += -z, type_mask not read; nothing else. No answer.
    frame = apm.MAV_FRAME_LOCAL_OFFSET_NED
    flight = fly([unicycle()], tmp_path, 4.0, guided({1.0: [local_ned(frame, -20.0)], 2.0: [local_ned(frame, -20.0)]}))
    assert flown_after(flight, "flown_altitude_m", 1.0) == pytest.approx(320.0, abs=1e-3)
    assert flown_after(flight, "flown_altitude_m", 2.0) == pytest.approx(340.0, abs=1e-3)
    assert_same(flight, baseline, ("north_m", "east_m", "heading_rad", "bank_rad", "flown_airspeed_mps"))
    assert {h.message.command for h in flight.of("COMMAND_ACK")} == {apm.MAV_CMD_DO_SET_MODE}


@pytest.mark.parametrize(("frame", "type_mask"), [
    (apm.MAV_FRAME_BODY_OFFSET_NED, 0x05C7),  # the retired private setpoint: vx, yaw_rate
    (apm.MAV_FRAME_BODY_NED, 0x05C3),
    (apm.MAV_FRAME_LOCAL_NED, 0x0DF8),
])
def test_local_ned_in_any_other_frame_is_ignored(tmp_path, baseline, frame, type_mask):
    flight = fly([unicycle()], tmp_path, 4.0, guided({
        1.0 + TICK_S * k: [local_ned(frame, -20.0, type_mask, vx=50.0, yaw_rate=0.1)] for k in range(40)}))
    assert_same(flight, baseline)
    assert flight.ignored("local_frame") == 40


def test_position_targets_are_ignored_outside_guided(tmp_path):
    # Both handlers return unless control_mode == mode_guided.
    quiet = fly([unicycle()], tmp_path / "quiet", 3.0)
    sent = fly([unicycle()], tmp_path / "sent", 3.0, at({
        1.0: [local_ned(apm.MAV_FRAME_LOCAL_OFFSET_NED, -20.0), global_int(REL_INT, 360.0)]}))
    assert_same(sent, quiet)
    assert sent.ignored("not_guided") == 2


def test_global_int_changes_only_the_altitude(tmp_path, baseline):
    # handle_set_position_target_global_int: a global frame, Z_IGNORE clear -> the altitude;
    # latitude, longitude, velocities and yaw are not read.
    flight = fly([unicycle()], tmp_path, 4.0, guided({1.0: [global_int(REL_INT, 360.0)]}))
    assert flown_after(flight, "flown_altitude_m", 1.0) == pytest.approx(360.0, abs=1e-3)
    assert_same(flight, baseline, ("north_m", "east_m", "heading_rad", "bank_rad", "flown_airspeed_mps"))


@pytest.mark.parametrize(("frame", "type_mask"), [
    (REL_INT, 0x0DF8 | apm.POSITION_TARGET_TYPEMASK_Z_IGNORE),
    (apm.MAV_FRAME_LOCAL_NED, 0x0DF8),
    (apm.MAV_FRAME_BODY_OFFSET_NED, 0x0DF8),
])
def test_global_int_without_an_altitude_is_ignored(tmp_path, baseline, frame, type_mask):
    flight = fly([unicycle()], tmp_path, 4.0, guided({1.0: [global_int(frame, 360.0, type_mask)]}))
    assert_same(flight, baseline)
