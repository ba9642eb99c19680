"""The bridge against ArduPlane: parameters, stream control and what telemetry means.

As in tests/test_arduplane_contract.py: pymavlink messages to a real bridge of ideal
aircraft in the c172p's envelope; ArduPlane's behaviour from libraries/GCS_MAVLink/
GCS_Common.cpp and GCS_Param.cpp unless another file is named.
"""

import math

import numpy as np
import pytest
from arduplane_link import (
    GUIDED,
    ROLL_TOLERANCE_RAD,
    apm,
    at,
    attitude,
    do_set_mode,
    fly,
    long,
    param_read,
    param_set,
    params_heard,
    unicycle,
)

from contract import DEFAULT_HOME, EkfOrigin, Gust, LocalFrame, local_about_origin
from sitl.arduplane import EKF_WIND_TIME_CONSTANT_S

DEFAULT_HOME_TUPLE = (DEFAULT_HOME.lat_deg, DEFAULT_HOME.lon_deg, DEFAULT_HOME.alt_m)

pytestmark = pytest.mark.sitl

TICK_S = 0.05
ACCEPTED, DENIED, FAILED = apm.MAV_RESULT_ACCEPTED, apm.MAV_RESULT_DENIED, apm.MAV_RESULT_FAILED
INTERVAL = apm.MAV_CMD_SET_MESSAGE_INTERVAL
ATTITUDE_ID = apm.MAVLINK_MSG_ID_ATTITUDE
#: Telemetry streams a ground station asks for (ArduPlane/GCS_Mavlink.cpp stream tables).
STREAM_MESSAGES = {
    apm.MAV_DATA_STREAM_EXTENDED_STATUS: ("SYS_STATUS", "NAV_CONTROLLER_OUTPUT"),
    apm.MAV_DATA_STREAM_POSITION: ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"),
    apm.MAV_DATA_STREAM_EXTRA1: ("ATTITUDE",),
    apm.MAV_DATA_STREAM_EXTRA2: ("VFR_HUD",),
    apm.MAV_DATA_STREAM_EXTRA3: ("WIND",),
}
TELEMETRY = {name for names in STREAM_MESSAGES.values() for name in names}


def stream(stream_id, rate_hz, start_stop=1, system=1):
    return lambda mav: mav.request_data_stream_send(system, 1, stream_id, rate_hz, start_stop)


def counts(flight, start_s, end_s, system=1):
    """Messages per type from ``system`` heard with start_s <= tick time < end_s."""
    found = {}
    for heard in flight.heard:
        if heard.message.get_srcSystem() == system and start_s <= heard.time_s < end_s:
            found[heard.message.get_type()] = found.get(heard.message.get_type(), 0) + 1
    return found


def row_of(flight, heard):
    """Truth row of the tick a telemetry message describes: its time_boot_ms (sim time),
    or for a message without one its burst's tick, the one after the tick answered."""
    message = heard.message
    time_s = message.time_boot_ms * 1e-3 if hasattr(message, "time_boot_ms") else heard.time_s + TICK_S
    return int(np.argmin(np.abs(flight.truth.time_s - time_s)))


# ---- parameters ----------------------------------------------------------------------


def test_parameters_have_arduplane_4_5_names_and_the_envelope(tmp_path):
    # Parameters.cpp (4.5+): ROLL_LIMIT_DEG (deg), AIRSPEED_MIN / AIRSPEED_MAX (m/s),
    # SYSID_THISMAV; ParametersG2 GUIDED_TIMEOUT (s, default 3). The values are the envelope.
    names = ("ROLL_LIMIT_DEG", "AIRSPEED_MIN", "AIRSPEED_MAX", "GUIDED_TIMEOUT", "SYSID_THISMAV")
    flight = fly([unicycle("one"), unicycle("two", east_m=500.0)], tmp_path, 1.0, at({
        0.2: [param_read(name, system) for name in names for system in (1, 2)]}))
    for system in (1, 2):
        values = {name: v[-1] for name, v in params_heard(flight, system).items()}
        assert values == {"ROLL_LIMIT_DEG": 45.0, "AIRSPEED_MIN": 30.0, "AIRSPEED_MAX": 65.0,
                          "GUIDED_TIMEOUT": 3.0, "SYSID_THISMAV": float(system)}


def test_a_read_by_name_answers_index_minus_one(tmp_path):
    # GCS_Param.cpp param_io_timer: reply.param_index = req.param_index, -1 for a read by
    # name, which the uint16 field carries as 65535.
    flight = fly([unicycle()], tmp_path, 1.0, at({0.2: [param_read("AIRSPEED_MIN")]}))
    (reply,) = [h.message for h in flight.of("PARAM_VALUE", 1)]
    assert reply.param_index == 0xFFFF and reply.param_count >= 5


def test_old_and_unknown_names_get_no_answer(tmp_path):
    # param_io_timer: AP_Param::find fails -> nothing queued. The pre-4.5 names are gone.
    flight = fly([unicycle()], tmp_path, 1.0, at({
        0.2: [param_read("LIM_ROLL_CD"), param_read("ARSPD_FBW_MIN"), param_read("NO_SUCH_PARAM"),
              param_set("NO_SUCH_PARAM", 1.0)]}))
    assert flight.of("PARAM_VALUE") == []


#: docs/mavlink.md's parameter table for a c172p-envelope aircraft trimmed at 40 m/s:
#: name -> (value, MAV_PARAM_TYPE). ArduPlane's defaults (ArduPlane/config.h,
#: Parameters.cpp) where the simulated aircraft does not set the value.
PARAMETERS = {
    "SYSID_THISMAV": (1.0, apm.MAV_PARAM_TYPE_INT16),
    "ROLL_LIMIT_DEG": (45.0, apm.MAV_PARAM_TYPE_REAL32),
    "PTCH_LIM_MAX_DEG": (20.0, apm.MAV_PARAM_TYPE_REAL32),
    "PTCH_LIM_MIN_DEG": (-25.0, apm.MAV_PARAM_TYPE_REAL32),
    "AIRSPEED_MIN": (30.0, apm.MAV_PARAM_TYPE_REAL32),
    "AIRSPEED_MAX": (65.0, apm.MAV_PARAM_TYPE_REAL32),
    "AIRSPEED_CRUISE": (40.0, apm.MAV_PARAM_TYPE_REAL32),
    "AIRSPEED_STALL": (25.0, apm.MAV_PARAM_TYPE_REAL32),
    "TECS_CLMB_MAX": (3.0, apm.MAV_PARAM_TYPE_REAL32),
    "GUIDED_TIMEOUT": (3.0, apm.MAV_PARAM_TYPE_REAL32),
    "GUIDED_P": (5000.0, apm.MAV_PARAM_TYPE_REAL32),
    "WP_LOITER_RAD": (60.0, apm.MAV_PARAM_TYPE_INT16),
    "RTL_RADIUS": (0.0, apm.MAV_PARAM_TYPE_INT16),
    "RTL_ALTITUDE": (100.0, apm.MAV_PARAM_TYPE_REAL32),
    "NAVL1_LIM_BANK": (30.0, apm.MAV_PARAM_TYPE_REAL32),
    "STALL_PREVENTION": (0.0, apm.MAV_PARAM_TYPE_INT8),
}


def test_the_parameter_list_is_indexed_and_holds_the_table(tmp_path):
    # handle_param_request_list / queued_param_send: every parameter, index 0..count-1.
    flight = fly([unicycle()], tmp_path, 2.0, at({0.2: [lambda mav: mav.param_request_list_send(1, 1)]}))
    replies = [h.message for h in flight.of("PARAM_VALUE", 1)]
    count = replies[0].param_count
    assert sorted(r.param_index for r in replies) == list(range(count))
    listed = {r.param_id: (pytest.approx(r.param_value), r.param_type) for r in replies}
    assert listed == PARAMETERS


def test_read_only_parameters_are_refused_with_their_value(tmp_path):
    # GCS_Param.cpp handle_param_set (master): a read-only parameter is answered with the
    # unchanged value.
    flight = fly([unicycle()], tmp_path, 1.0, at({
        0.2: [param_set("SYSID_THISMAV", 7.0), param_set("AIRSPEED_STALL", 20.0)]}))
    heard = params_heard(flight)
    assert (heard["SYSID_THISMAV"], heard["AIRSPEED_STALL"]) == ([1.0], [25.0])


def test_a_set_airspeed_limit_is_what_guided_change_speed_checks(tmp_path):
    # handle_param_set answers PARAM_VALUE with the value held; mode_guided.cpp
    # handle_change_airspeed checks against aparm.airspeed_max.
    speed = apm.MAV_CMD_GUIDED_CHANGE_SPEED
    flight = fly([unicycle()], tmp_path, 2.0, at({
        0.2: [param_set("AIRSPEED_MAX", 55.0)], 0.5: [do_set_mode(GUIDED)],
        1.0: [long(speed, 0, 60.0)], 1.5: [long(speed, 0, 50.0)]}))
    assert params_heard(flight)["AIRSPEED_MAX"] == [55.0]
    assert flight.acks(speed) == [FAILED, ACCEPTED]


def test_a_limit_outside_the_envelope_is_refused_with_the_value_held(tmp_path):
    # The bridge only models its aircraft's envelope; a refused write is answered, as
    # ArduPlane answers a refused (read-only) one, with the unchanged value.
    flight = fly([unicycle()], tmp_path, 1.0, at({
        0.2: [param_set("AIRSPEED_MAX", 80.0), param_set("ROLL_LIMIT_DEG", 60.0)]}))
    heard = params_heard(flight)
    assert (heard["AIRSPEED_MAX"], heard["ROLL_LIMIT_DEG"]) == ([65.0], [45.0])


# ---- stream control -------------------------------------------------------------------


@pytest.mark.parametrize("stream_id", sorted(STREAM_MESSAGES))
def test_request_data_stream_starts_arduplanes_groups(tmp_path, stream_id):
    # handle_request_data_stream: ALL with start_stop 0 stops every group (HEARTBEAT is
    # in none); one group at 2 Hz brings back exactly its messages.
    flight = fly([unicycle()], tmp_path, 7.0, at({
        0.2: [stream(apm.MAV_DATA_STREAM_ALL, 0, start_stop=0)], 1.0: [stream(stream_id, 2)]}))
    quiet = counts(flight, 0.5, 1.0)
    assert TELEMETRY.isdisjoint(quiet)
    started = counts(flight, 2.0, 6.0)
    for name in TELEMETRY:
        expected = 8 if name in STREAM_MESSAGES[stream_id] else 0
        assert abs(started.get(name, 0) - expected) <= 1, name
    assert 3 <= started.get("HEARTBEAT", 0) <= 5


def test_request_data_stream_ignores_what_arduplane_ignores(tmp_path):
    # start_stop other than 0 or 1: return; an unknown stream id: return. No answer.
    flight = fly([unicycle()], tmp_path, 4.0, at({
        0.2: [stream(apm.MAV_DATA_STREAM_ALL, 0, start_stop=0)],
        1.0: [stream(apm.MAV_DATA_STREAM_POSITION, 2, start_stop=2), stream(5, 2)]}))
    assert TELEMETRY.isdisjoint(counts(flight, 0.5, 4.0))
    assert flight.of("COMMAND_ACK") == []


def test_set_message_interval_results(tmp_path):
    # handle_command_set_message_interval / set_message_interval: param3 must be 0
    # (DENIED), an unknown or unstreamable id is DENIED, -1 stops, below -1 is DENIED.
    flight = fly([unicycle()], tmp_path, 6.0, at({
        0.2: [long(INTERVAL, ATTITUDE_ID, 500_000)],
        0.3: [long(INTERVAL, ATTITUDE_ID, 500_000, 1)],
        0.4: [long(INTERVAL, apm.MAVLINK_MSG_ID_SET_MODE, 500_000)],
        0.5: [long(INTERVAL, ATTITUDE_ID, -5)],
        0.6: [long(INTERVAL, apm.MAVLINK_MSG_ID_HOME_POSITION, 1_000_000)],
        4.0: [long(INTERVAL, ATTITUDE_ID, -1)]}))
    assert flight.acks(INTERVAL) == [ACCEPTED, DENIED, DENIED, DENIED, ACCEPTED, ACCEPTED]
    between = counts(flight, 1.0, 4.0)
    assert abs(between.get("ATTITUDE", 0) - 6) <= 1 and abs(between.get("HOME_POSITION", 0) - 3) <= 1
    assert counts(flight, 4.2, 6.0).get("ATTITUDE", 0) == 0


def test_get_message_interval_answers_message_interval(tmp_path):
    # handle_command_get_message_interval: MESSAGE_INTERVAL(id, us) and ACCEPTED; -1 when
    # not streamed; an unknown id: MESSAGE_INTERVAL(id, 0) and FAILED.
    get = apm.MAV_CMD_GET_MESSAGE_INTERVAL
    flight = fly([unicycle()], tmp_path, 2.0, at({
        0.2: [long(INTERVAL, ATTITUDE_ID, 250_000)], 0.4: [long(get, ATTITUDE_ID)],
        0.6: [long(INTERVAL, ATTITUDE_ID, -1)], 0.8: [long(get, ATTITUDE_ID)],
        1.0: [long(get, apm.MAVLINK_MSG_ID_SET_MODE)]}))
    assert flight.acks(get) == [ACCEPTED, ACCEPTED, FAILED]
    intervals = [(h.message.message_id, h.message.interval_us) for h in flight.of("MESSAGE_INTERVAL", 1)]
    assert intervals == [(ATTITUDE_ID, 250_000), (ATTITUDE_ID, -1), (apm.MAVLINK_MSG_ID_SET_MODE, 0)]


def test_home_position_on_request(tmp_path):
    # handle_command_request_message and handle_command_get_home_position: sent once,
    # ACCEPTED; send_home_position: lat, lon (1e7 deg), alt (mm AMSL), x, y, z from the
    # origin, which is home here.
    flight = fly([unicycle()], tmp_path, 1.0, at({
        0.2: [long(apm.MAV_CMD_REQUEST_MESSAGE, apm.MAVLINK_MSG_ID_HOME_POSITION)],
        0.4: [long(apm.MAV_CMD_GET_HOME_POSITION)]}))
    assert flight.acks(apm.MAV_CMD_REQUEST_MESSAGE) == [ACCEPTED]
    assert flight.acks(apm.MAV_CMD_GET_HOME_POSITION) == [ACCEPTED]
    homes = [h.message for h in flight.of("HOME_POSITION", 1) if h.time_s >= 0.2]
    assert len(homes) == 2
    home = homes[0]
    assert (home.latitude, home.longitude) == (round(DEFAULT_HOME.lat_deg * 1e7), round(DEFAULT_HOME.lon_deg * 1e7))
    assert home.altitude == round(DEFAULT_HOME.alt_m * 1000)
    assert (home.x, home.y, home.z) == (0.0, 0.0, 0.0)


# ---- what telemetry means -------------------------------------------------------------


@pytest.fixture(scope="module")
def turning(tmp_path_factory):
    """GUIDED, a held 30 deg bank from 1 s, every stream at 20 Hz."""
    refresh = {1.0 + k: [attitude(math.radians(30.0))] for k in range(5)}
    refresh[0.2] = [stream(apm.MAV_DATA_STREAM_ALL, 20)]
    refresh[0.5] = [do_set_mode(GUIDED)]
    return fly([unicycle()], tmp_path_factory.mktemp("turning"), 6.0, at(refresh))


def steady(flight, kind):
    """(truth row, message) of every ``kind`` from system 1 while the bank is held."""
    rows = [(row_of(flight, h), h.message) for h in flight.of(kind, 1)]
    return [(k, m) for k, m in rows if 1.5 <= flight.truth.time_s[k] <= 5.5]


def test_attitude_rates_are_body_rates(turning):
    # GCS_MAVLink_Plane.cpp send_attitude: rollspeed, pitchspeed, yawspeed = ahrs.get_gyro()
    # (p, q, r). In a level coordinated turn at bank phi and pitch theta, turning at psi':
    # p = -psi' sin(theta), q = psi' sin(phi) cos(theta), r = psi' cos(phi) cos(theta).
    truth = turning.truth
    for k, message in steady(turning, "ATTITUDE"):
        rate, phi, theta = truth.turn_rate_rps[k, 0], message.roll, message.pitch
        assert phi == pytest.approx(math.radians(30.0), abs=ROLL_TOLERANCE_RAD)
        assert message.yaw == pytest.approx(math.remainder(truth.heading_rad[k, 0], 2 * math.pi), abs=1e-6)
        np.testing.assert_allclose(
            (message.rollspeed, message.pitchspeed, message.yawspeed),
            (-rate * math.sin(theta), rate * math.sin(phi) * math.cos(theta), rate * math.cos(phi) * math.cos(theta)),
            atol=1e-6)


def test_global_position_int_units(turning):
    # send_global_position_int: alt mm AMSL, relative_alt mm above home, vx vy vz cm/s NED,
    # hdg cdeg 0..35999. Integers: 1 unit of tolerance.
    truth = turning.truth
    for k, m in steady(turning, "GLOBAL_POSITION_INT"):
        assert abs(m.relative_alt - truth.altitude_m[k, 0] * 1000) <= 1
        assert abs(m.alt - (DEFAULT_HOME.alt_m + truth.altitude_m[k, 0]) * 1000) <= 1
        assert abs(m.vx - truth.velocity_north_mps[k, 0] * 100) <= 1
        assert abs(m.vy - truth.velocity_east_mps[k, 0] * 100) <= 1
        assert abs(m.vz + truth.climb_rate_mps[k, 0] * 100) <= 1
        assert 0 <= m.hdg < 36000
        assert abs(math.remainder(m.hdg / 100 - math.degrees(truth.heading_rad[k, 0]), 360)) <= 0.01


def test_local_position_ned_is_north_east_down_from_the_ekf_origin(turning):
    # send_local_position: from the EKF origin (home, as GPS_GLOBAL_ORIGIN says it, here), in
    # Location::get_distance_NE's flat map, down the altitude below the origin, m and m/s:
    # 0.13 % off tangent-plane metres (7 cm at 59 m north), float32 of it (atol 1e-4 m).
    truth = turning.truth
    frame, origin = LocalFrame(*DEFAULT_HOME_TUPLE), EkfOrigin.at(*DEFAULT_HOME_TUPLE)
    for k, m in steady(turning, "LOCAL_POSITION_NED"):
        expected = local_about_origin(frame, origin, truth.north_m[k, 0], truth.east_m[k, 0], truth.altitude_m[k, 0],
                                      truth.velocity_north_mps[k, 0], truth.velocity_east_mps[k, 0])
        np.testing.assert_allclose((m.x, m.y, m.z, m.vx, m.vy, m.vz), (*expected, -truth.climb_rate_mps[k, 0]),
                                   rtol=1e-6, atol=1e-4)


def test_vfr_hud_units(turning):
    # GCS_Common.cpp send_vfr_hud: airspeed, groundspeed m/s, heading deg, alt m AMSL, climb m/s.
    truth = turning.truth
    for k, m in steady(turning, "VFR_HUD"):
        assert m.airspeed == pytest.approx(truth.airspeed_mps[k, 0], rel=1e-6)
        assert m.groundspeed == pytest.approx(truth.ground_speed_mps[k, 0], rel=1e-6)
        assert abs(math.remainder(m.heading - math.degrees(truth.heading_rad[k, 0]), 360)) <= 1.0
        assert m.alt == pytest.approx(DEFAULT_HOME.alt_m + truth.altitude_m[k, 0], abs=1e-3)
        assert m.climb == pytest.approx(truth.climb_rate_mps[k, 0], abs=1e-4)


def test_nav_controller_output_shows_the_demanded_roll(turning):
    # GCS_MAVLink_Plane.cpp send_nav_controller_output: nav_roll = nav_roll_cd / 100 (deg).
    for _, m in steady(turning, "NAV_CONTROLLER_OUTPUT"):
        assert m.nav_roll == pytest.approx(30.0, abs=0.01)


def test_timesync_requests_are_answered_and_lockstep_ticks_come_from_the_clock(tmp_path):
    # handle_timesync: a request (tc1 0) is answered with tc1 = the autopilot's time (ns)
    # and ts1 echoed. The lockstep tick is the bridge's own: TIMESYNC(tc1 0, ts1 t ns)
    # from system 1, component MAV_COMP_ID_USER1, once per tick (docs/mavlink.md).
    flight = fly([unicycle()], tmp_path, 2.0, at({1.0: [lambda mav: mav.timesync_send(0, 123456789)]}))
    answers = [h.message for h in flight.of("TIMESYNC") if h.message.ts1 == 123456789]
    assert answers and all(m.tc1 > 0 and m.get_srcComponent() == apm.MAV_COMP_ID_AUTOPILOT1 for m in answers)
    ticks = [h.message.ts1 for h in flight.of("TIMESYNC", 1)
             if h.message.tc1 == 0 and h.message.get_srcComponent() == apm.MAV_COMP_ID_USER1]
    assert ticks == [round(k * TICK_S * 1e9) for k in range(40)]


def test_wind_says_where_the_wind_comes_from(tmp_path):
    # GCS_MAVLink_Plane.cpp send_wind: direction = degrees(atan2(-wind_e, -wind_n)), the
    # direction it blows from; speed the length of the wind vector; speed_z its down part.
    aircraft = unicycle()
    aircraft.set_wind(3.0, 4.0)  # the air moves 3 m/s north and 4 m/s east
    flight = fly([aircraft], tmp_path, 2.0, at({0.2: [long(INTERVAL, apm.MAVLINK_MSG_ID_WIND, 200_000)]}))
    winds = [h.message for h in flight.of("WIND", 1) if h.time_s >= 0.5]
    assert winds
    for m in winds:
        assert (m.direction, m.speed, m.speed_z) == pytest.approx((math.degrees(math.atan2(-4.0, -3.0)), 5.0, 0.0))


def test_wind_follows_a_gust_through_the_ekf_lag_and_leaves_out_nothing_of_it(tmp_path):
    # send_wind from the wind vector (north, east, down): direction atan2(-e, -n), speed
    # |wind| (3-D, Vector3f::length), speed_z = down. The vector is the aircraft's wind
    # (steady + gust) through the first-order lag an EKF's wind states have
    # (EKF_WIND_TIME_CONSTANT_S), stepped at every tick. The gust blows 4 m/s west and
    # 2 m/s down at its peak, on top of a 3 m/s north wind.
    aircraft = unicycle()
    aircraft.set_wind(3.0, 0.0)
    gust = Gust(start_s=0.5, duration_s=2.0, north_mps=0.0, east_mps=-4.0, down_mps=2.0, ramp_s=0.5)
    aircraft.schedule_gust(gust)
    flight = fly([aircraft], tmp_path, 3.0, at({0.05: [long(INTERVAL, apm.MAVLINK_MSG_ID_WIND, 50_000)]}))
    winds = [h for h in flight.of("WIND", 1) if h.time_s >= 0.1]
    assert len(winds) > 40
    gain = 1.0 - math.exp(-TICK_S / EKF_WIND_TIME_CONSTANT_S)
    lagged, expected = np.array([3.0, 0.0, 0.0]), {}
    for k in range(1, int(round(3.0 / TICK_S)) + 2):
        f = gust.factor(k * TICK_S)
        lagged = lagged + gain * (np.array([3.0, -4.0 * f, 2.0 * f]) - lagged)
        expected[k] = lagged.copy()
    peak = 0.0
    for h in winds:
        north, east, down = expected[int(round(h.time_s / TICK_S)) + 1]  # the burst at t_k is stamped t_(k-1) (Heard)
        direction_error_deg = (h.message.direction - math.degrees(math.atan2(-east, -north)) + 180.0) % 360.0 - 180.0
        assert direction_error_deg == pytest.approx(0.0, abs=1e-4)  # -180 and 180 are one direction
        assert (h.message.speed, h.message.speed_z) == pytest.approx((math.sqrt(north**2 + east**2 + down**2), down),
                                                                      rel=1e-5)
        peak = max(peak, h.message.speed_z)
    # the lag keeps the 1.5 s peak below the gust's: 2 m/s down for 1 s, seen at 1 - e^(-1/3) and rising
    assert 0.4 < peak < 2.0 * (1.0 - math.exp(-2.0 / EKF_WIND_TIME_CONSTANT_S))
