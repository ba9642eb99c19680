"""The bridge against ArduPlane: identity, modes and SET_ATTITUDE_TARGET in GUIDED.

Every test sends what a ground station or companion computer sends, with pymavlink
(tests/arduplane_link.py), to a real bridge hosting ideal aircraft in the c172p's
envelope, and checks what the aircraft does next against ArduPlane's source (files and
functions named in each test; docs/mavlink.md has the table). A message ArduPlane ignores
must leave the flight bit for bit as it was without it (lockstep runs are deterministic).
"""

import math

import numpy as np
import pytest
from arduplane_link import (
    AUTO,
    CIRCLE,
    FBWA,
    GRAVITY_MPS2,
    GUIDED,
    LOITER,
    MANUAL,
    ORBIT_CENTRE_TOLERANCE,
    ROLL_ONLY_MASK,
    ROLL_TOLERANCE_RAD,
    RTL,
    apm,
    at,
    attitude,
    command_int,
    do_set_mode,
    fly,
    long,
    orbit_centre,
    param_read,
    param_set,
    params_heard,
    set_mode,
    unicycle,
)

from aircraft import JSBSimAircraft

pytestmark = pytest.mark.sitl

TICK_S = 0.05  # the harness's default 20 Hz lockstep
ROLL_LIMIT_RAD = math.radians(45.0)  # the c172p envelope's bank limit: ROLL_LIMIT_DEG
TWENTY_DEG = math.radians(20.0)
#: ArduPlane's base_mode in GUIDED, LOITER, RTL and CIRCLE, armed
#: (GCS_MAVLink_Plane.cpp GCS_MAVLINK_Plane::base_mode): custom mode, guided, stabilize,
#: safety armed, plus manual input when STICK_MIXING != 0 (its default is 1).
GUIDED_LIKE_BASE_MODES = {1 | 8 | 16 | 128, 1 | 8 | 16 | 64 | 128}


def guided_at_half_second(extra=None):
    schedule = {0.5: [do_set_mode(GUIDED)]}
    for time_s, actions in (extra or {}).items():
        schedule.setdefault(time_s, []).extend(actions)
    return at(schedule)


@pytest.fixture(scope="module")
def baselines(tmp_path_factory):
    """The flights the ignored-message tests compare with: LOITER, and GUIDED from 0.5 s."""
    loiter = fly([unicycle()], tmp_path_factory.mktemp("loiter"), 6.0)
    guided = fly([unicycle()], tmp_path_factory.mktemp("guided"), 6.0, guided_at_half_second())
    return {"LOITER": loiter, "GUIDED": guided}


def assert_same_flight(flight, baseline, fields=("north_m", "east_m", "heading_rad", "bank_rad",
                                                  "flown_airspeed_mps", "flown_altitude_m")):
    for name in fields:
        np.testing.assert_array_equal(getattr(flight.truth, name), getattr(baseline.truth, name), err_msg=name)


# ---- identity ----------------------------------------------------------------------


def test_heartbeat_is_an_armed_arduplane_in_loiter(tmp_path):
    # GCS_Common.cpp send_heartbeat; GCS_MAVLink_Plane.cpp frame_type, base_mode,
    # custom_mode, vehicle_system_status; mode.h (LOITER = 12). Default start mode: LOITER.
    flight = fly([unicycle()], tmp_path, 5.0)
    beats = flight.of("HEARTBEAT", 1)
    message = beats[0].message
    assert (message.type, message.autopilot) == (apm.MAV_TYPE_FIXED_WING, apm.MAV_AUTOPILOT_ARDUPILOTMEGA)
    assert message.get_srcComponent() == apm.MAV_COMP_ID_AUTOPILOT1
    assert {b.message.custom_mode for b in beats} == {LOITER}
    assert {b.message.base_mode for b in beats} <= GUIDED_LIKE_BASE_MODES
    assert {b.message.system_status for b in beats} == {apm.MAV_STATE_ACTIVE}
    assert len(beats) in (5, 6)  # 1 Hz (GCS_Common.cpp initialise_message_intervals_from_streamrates)


# ---- modes ---------------------------------------------------------------------------


def test_set_mode_message_switches_and_is_not_acknowledged(tmp_path):
    # GCS_Common.cpp handle_set_mode: the result of _set_mode_common is dropped.
    flight = fly([unicycle()], tmp_path, 3.0, at({1.0: [set_mode(GUIDED)]}))
    assert flight.mode_at(0.9) == LOITER and flight.mode_at(2.9) == GUIDED
    assert flight.of("COMMAND_ACK") == []


def test_set_mode_needs_the_custom_mode_flag(tmp_path):
    # _set_mode_common: without MAV_MODE_FLAG_CUSTOM_MODE_ENABLED nothing changes.
    flight = fly([unicycle()], tmp_path, 3.0, at({1.0: [set_mode(GUIDED, base_mode=0)]}))
    assert flight.mode_at(2.9) == LOITER and flight.of("COMMAND_ACK") == []


def test_do_set_mode_accepts_the_flown_modes_and_fails_the_others(tmp_path):
    # _set_mode_common: ACCEPTED when set_mode succeeds (also to the mode it is in), FAILED
    # when the number is unknown or the mode cannot be entered, DENIED without the custom flag.
    steps = [(GUIDED, apm.MAV_RESULT_ACCEPTED), (GUIDED, apm.MAV_RESULT_ACCEPTED),
             (FBWA, apm.MAV_RESULT_FAILED), (MANUAL, apm.MAV_RESULT_FAILED), (AUTO, apm.MAV_RESULT_FAILED),
             (9, apm.MAV_RESULT_FAILED), (99, apm.MAV_RESULT_FAILED), (CIRCLE, apm.MAV_RESULT_ACCEPTED),
             (RTL, apm.MAV_RESULT_ACCEPTED), (LOITER, apm.MAV_RESULT_ACCEPTED)]
    schedule = {1.0 + k: [do_set_mode(mode)] for k, (mode, _) in enumerate(steps)}
    schedule[11.0] = [long(apm.MAV_CMD_DO_SET_MODE, 0, GUIDED)]
    schedule[12.0] = [command_int(apm.MAV_CMD_DO_SET_MODE, 0, apm.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, GUIDED)]
    flight = fly([unicycle()], tmp_path, 13.5, at(schedule))
    results = flight.acks(apm.MAV_CMD_DO_SET_MODE, 1)
    assert results == [r for _, r in steps] + [apm.MAV_RESULT_DENIED, apm.MAV_RESULT_ACCEPTED]
    expected = [GUIDED, GUIDED, GUIDED, GUIDED, GUIDED, GUIDED, GUIDED, CIRCLE, RTL, LOITER, LOITER, GUIDED]
    assert [flight.mode_at(2.0 + k) for k in range(12)] == expected


def test_loiter_and_rtl_commands_switch_modes(tmp_path):
    # GCS_MAVLink_Plane.cpp handle_command_int_packet: NAV_LOITER_UNLIM -> set_mode(LOITER),
    # NAV_RETURN_TO_LAUNCH -> set_mode(RTL), ACCEPTED or FAILED.
    flight = fly([unicycle()], tmp_path, 4.0, at({
        0.5: [do_set_mode(GUIDED)],
        1.0: [long(apm.MAV_CMD_NAV_LOITER_UNLIM)],
        2.0: [command_int(apm.MAV_CMD_NAV_RETURN_TO_LAUNCH, apm.MAV_FRAME_GLOBAL)],
    }))
    assert flight.acks(apm.MAV_CMD_NAV_LOITER_UNLIM) == [apm.MAV_RESULT_ACCEPTED]
    assert flight.acks(apm.MAV_CMD_NAV_RETURN_TO_LAUNCH) == [apm.MAV_RESULT_ACCEPTED]
    assert (flight.mode_at(1.0), flight.mode_at(2.0), flight.mode_at(3.9)) == (GUIDED, LOITER, RTL)


def test_loiter_circles_where_it_was_commanded_not_where_the_command_points(tmp_path):
    # NAV_LOITER_UNLIM's position is not read: mode_loiter.cpp ModeLoiter::_enter loiters
    # about the current location. Fly straight north in GUIDED, then command LOITER
    # with a position 5 km east.
    straight = {0.1 * k: [attitude(0.0)] for k in range(5, 100)}
    straight[0.5].insert(0, do_set_mode(GUIDED))
    straight[10.0] = [long(apm.MAV_CMD_NAV_LOITER_UNLIM, 0, 0, 0, 0, -35.0, 149.2, 300.0)]
    flight = fly([unicycle()], tmp_path, 70.0, at(straight), guidance_hz=10.0, telemetry_hz=10.0)
    commanded = flight.rows(10.0, 10.05)
    here_n, here_e = flight.series("north_m")[commanded][0], flight.series("east_m")[commanded][0]
    last = flight.rows(50.0)
    north, east, radius = orbit_centre(flight.series("north_m")[last], flight.series("east_m")[last])
    assert math.hypot(north - here_n, east - here_e) < ORBIT_CENTRE_TOLERANCE * radius


def test_rtl_flies_home_and_circles_it(tmp_path):
    # mode_rtl.cpp ModeRTL::_enter (do_RTL: home at the RTL altitude), _navigate (loiter).
    flight = fly([unicycle(north_m=3000.0)], tmp_path, 200.0, at({1.0: [do_set_mode(RTL)]}),
                 guidance_hz=10.0, telemetry_hz=10.0)
    last = flight.rows(120.0)
    north, east, radius = orbit_centre(flight.series("north_m")[last], flight.series("east_m")[last])
    assert math.hypot(north, east) < ORBIT_CENTRE_TOLERANCE * radius


def test_circle_banks_a_third_of_the_roll_limit(tmp_path):
    # mode_circle.cpp ModeCircle::update: nav_roll_cd = roll_limit_cd / 3, no position hold.
    flight = fly([unicycle()], tmp_path, 6.0, at({1.0: [do_set_mode(CIRCLE)]}))
    bank = flight.series("bank_rad")[flight.rows(1.0 + TICK_S)]
    np.testing.assert_allclose(bank, ROLL_LIMIT_RAD / 3, atol=ROLL_TOLERANCE_RAD)


# ---- SET_ATTITUDE_TARGET -------------------------------------------------------------


def hold_rows(flight, sent_s, timeout_s):
    """Rows inside the forced-roll window, and rows after it, a tick clear of each edge
    (ArduPlane compares elapsed time with the timeout once per loop; the bridge per tick)."""
    return flight.rows(sent_s + TICK_S, sent_s + timeout_s - TICK_S), flight.rows(sent_s + timeout_s + TICK_S)


def test_roll_only_attitude_target_is_flown_for_guided_timeout(tmp_path):
    # handle_set_attitude_target (roll from q), mode_guided.cpp ModeGuided::update: the
    # forced roll holds while less than GUIDED_TIMEOUT (3 s) has passed, then GUIDED
    # navigation takes over again; airspeed and altitude stay with TECS.
    flight = fly([unicycle()], tmp_path, 8.0, guided_at_half_second({
        0.2: [param_read("GUIDED_TIMEOUT")], 1.0: [attitude(TWENTY_DEG)]}))
    assert params_heard(flight)["GUIDED_TIMEOUT"] == [3.0]
    held, after = hold_rows(flight, 1.0, 3.0)
    bank = flight.series("bank_rad")
    np.testing.assert_allclose(bank[held], TWENTY_DEG, atol=ROLL_TOLERANCE_RAD)
    assert np.all(np.abs(bank[after] - TWENTY_DEG) > ROLL_TOLERANCE_RAD)
    before = flight.rows(1.0, 1.0 + TICK_S)
    for name in ("flown_airspeed_mps", "flown_altitude_m"):
        np.testing.assert_array_equal(flight.series(name)[held], flight.series(name)[before][0])
    rolls = [h.message.roll for h in flight.of("ATTITUDE", 1) if 1.0 + TICK_S <= h.time_s < 3.9]
    np.testing.assert_allclose(rolls, TWENTY_DEG, atol=ROLL_TOLERANCE_RAD)


def test_guided_timeout_is_a_parameter(tmp_path):
    # ParametersG2 GUIDED_TIMEOUT (s, 0..10), read by ModeGuided::update (ArduPlane master).
    flight = fly([unicycle()], tmp_path, 5.0, guided_at_half_second({
        0.2: [param_set("GUIDED_TIMEOUT", 1.0)], 1.0: [attitude(TWENTY_DEG)]}))
    assert params_heard(flight)["GUIDED_TIMEOUT"] == [1.0]
    held, after = hold_rows(flight, 1.0, 1.0)
    bank = flight.series("bank_rad")
    np.testing.assert_allclose(bank[held], TWENTY_DEG, atol=ROLL_TOLERANCE_RAD)
    assert np.all(np.abs(bank[after] - TWENTY_DEG) > ROLL_TOLERANCE_RAD)


@pytest.mark.parametrize("sent_deg", [60.0, -60.0])
def test_forced_roll_is_limited_to_roll_limit_deg(tmp_path, sent_deg):
    # ModeGuided::update: constrain_int32(forced roll, -roll_limit_cd, roll_limit_cd).
    flight = fly([unicycle()], tmp_path, 3.0, guided_at_half_second({1.0: [attitude(math.radians(sent_deg))]}))
    held, _ = hold_rows(flight, 1.0, 3.0)
    np.testing.assert_allclose(flight.series("bank_rad")[held], math.copysign(ROLL_LIMIT_RAD, sent_deg),
                               atol=ROLL_TOLERANCE_RAD)
    # GUIDED's own loiter may bank at the limit too: the counters tell the forced roll's.
    counters = flight.result.counters
    assert (counters.attitude_targets_flown, counters.roll_limited) == (1, 1)


def test_a_lower_roll_limit_parameter_limits_the_forced_roll(tmp_path):
    # Parameters.cpp ROLL_LIMIT_DEG is settable; the forced roll is clamped to it.
    flight = fly([unicycle()], tmp_path, 3.0, guided_at_half_second({
        0.2: [param_set("ROLL_LIMIT_DEG", 25.0)], 1.0: [attitude(math.radians(40.0))]}))
    assert params_heard(flight)["ROLL_LIMIT_DEG"] == [25.0]
    held, _ = hold_rows(flight, 1.0, 3.0)
    np.testing.assert_allclose(flight.series("bank_rad")[held], math.radians(25.0), atol=ROLL_TOLERANCE_RAD)
    counters = flight.result.counters
    assert (counters.attitude_targets_flown, counters.roll_limited) == (1, 1)


A = apm.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE
T = apm.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
R, P, Y = (apm.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE, apm.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE,
           apm.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE)


@pytest.mark.parametrize(("type_mask", "roll_taken"), [
    (ROLL_ONLY_MASK, True),   # A|T|P|Y = 0xC6: the rate bits pick roll out of q
    (A | T | Y, True),        # 0xC4: roll and pitch of q
    (T | R | P | Y, True),    # 0x47: the attitude used, so all of q, rates ignored
    (0, True),                # everything used
    (A | T | R | Y, False),   # 0xC5: pitch only
    (A | T | R | P, False),   # 0xC3: yaw only
    (A | T | R | P | Y, False),  # 0xC7: nothing
])
def test_type_mask_is_read_the_way_arduplane_reads_it(tmp_path, baselines, type_mask, roll_taken):
    # handle_set_attitude_target: mask ^= 0xFF; roll taken when (mask & 0b10000001) != 0.
    flight = fly([unicycle()], tmp_path, 6.0, guided_at_half_second({1.0: [attitude(TWENTY_DEG, type_mask)]}))
    if roll_taken:
        held, _ = hold_rows(flight, 1.0, 3.0)
        np.testing.assert_allclose(flight.series("bank_rad")[held], TWENTY_DEG, atol=ROLL_TOLERANCE_RAD)
    else:
        assert_same_flight(flight, baselines["GUIDED"], ("north_m", "east_m", "heading_rad", "bank_rad"))
    assert flight.ignored("no_attitude") == (type_mask == A | T | R | P | Y)
    # a yaw is taken with the attitude or bit 4 clear, stored and never flown (ModeGuided::update)
    assert flight.ignored("yaw_unused") == (type_mask in (T | R | P | Y, 0, A | T | R | P))


def test_a_forced_pitch_climbs_and_a_forced_throttle_is_not_flown(tmp_path):
    # handle_set_attitude_target: pitch with bit 2 clear (attitude ignored), throttle with
    # bit 64 clear; ModeGuided::update holds the pitch (within PTCH_LIM_*), which the
    # bridge flies as the climb v sin(pitch) it gives (the unicycle has no angle of
    # attack); the throttle is counted, the airspeed stays.
    pitch_rad = math.radians(3.0)
    flight = fly([unicycle()], tmp_path, 3.0, guided_at_half_second({
        1.0: [attitude(0.0, A | R | Y, pitch_rad=pitch_rad, thrust=0.8)]}))
    held, _ = hold_rows(flight, 1.0, 3.0)
    altitude = flight.series("flown_altitude_m")
    climb_mps = 40.0 * math.sin(pitch_rad)
    np.testing.assert_allclose(altitude[held], 300.0 + climb_mps * (flight.truth.time_s[held] - 1.0),
                               atol=climb_mps * TICK_S)
    np.testing.assert_array_equal(flight.series("flown_airspeed_mps")[held], 40.0)
    assert flight.ignored("throttle_not_modelled") == 1


def test_stall_prevention_narrows_the_bank_near_airspeed_min(tmp_path):
    # Attitude.cpp Plane::update_load_factor (STALL_PREVENTION 1): at 31 m/s over an
    # AIRSPEED_MIN of 30 the load factor may reach 31/30, a bank of acos((30/31)^2) = 20.5
    # deg, raised to the 25 deg floor; a forced 40 deg is flown at 25.
    flight = fly([unicycle(airspeed_mps=31.0)], tmp_path, 3.0, guided_at_half_second({
        0.2: [param_set("STALL_PREVENTION", 1)], 1.0: [attitude(math.radians(40.0))]}))
    held, _ = hold_rows(flight, 1.0, 3.0)
    np.testing.assert_allclose(flight.series("bank_rad")[held], math.radians(25.0), atol=ROLL_TOLERANCE_RAD)


def test_body_rates_are_not_flown(tmp_path):
    # handle_set_attitude_target never reads body_roll_rate etc.: q says wings level.
    flight = fly([unicycle()], tmp_path, 3.0, guided_at_half_second({
        1.0: [attitude(0.0, body_rates_rps=(0.5, 0.2, 0.3))]}))
    held, _ = hold_rows(flight, 1.0, 3.0)
    np.testing.assert_allclose(flight.series("bank_rad")[held], 0.0, atol=ROLL_TOLERANCE_RAD)
    assert flight.ignored("body_rates") == 1


def test_attitude_target_is_ignored_outside_guided(tmp_path, baselines):
    # handle_set_attitude_target returns unless control_mode == mode_guided.
    flight = fly([unicycle()], tmp_path, 6.0, at({1.0 + TICK_S * k: [attitude(TWENTY_DEG)] for k in range(40)}))
    assert_same_flight(flight, baselines["LOITER"])
    assert flight.ignored("not_guided") == 40


def test_attitude_target_for_another_system_or_component_is_not_handled(tmp_path):
    # MAVLink_routing.cpp check_and_forward: handled locally only for target system 0 or
    # its own, and target component 0 or its own (1).
    flight = fly([unicycle("one"), unicycle("two", east_m=1000.0)], tmp_path, 3.0, at({
        0.5: [do_set_mode(GUIDED, system=0)],
        1.0: [attitude(TWENTY_DEG, system=2), attitude(TWENTY_DEG, system=1, component=apm.MAV_COMP_ID_USER1)],
    }))
    held, _ = hold_rows(flight, 1.0, 3.0)
    np.testing.assert_allclose(flight.series("bank_rad", 1)[held], TWENTY_DEG, atol=ROLL_TOLERANCE_RAD)
    assert np.all(np.abs(flight.series("bank_rad", 0)[held] - TWENTY_DEG) > ROLL_TOLERANCE_RAD)
    assert flight.ignored("wrong_target") == 1


def test_mode_entry_clears_the_forced_roll_but_guided_again_keeps_it(tmp_path):
    # mode.cpp Mode::enter zeroes last_forced_rpy_ms; system.cpp Plane::set_mode returns at
    # once when asked for the mode it is in, so GUIDED -> GUIDED keeps the forced roll.
    kept = fly([unicycle()], tmp_path / "kept", 3.0, guided_at_half_second({
        1.0: [attitude(TWENTY_DEG)], 1.5: [do_set_mode(GUIDED)]}))
    held, _ = hold_rows(kept, 1.0, 3.0)
    np.testing.assert_allclose(kept.series("bank_rad")[held], TWENTY_DEG, atol=ROLL_TOLERANCE_RAD)
    cleared = fly([unicycle()], tmp_path / "cleared", 3.0, guided_at_half_second({
        1.0: [attitude(TWENTY_DEG)], 1.5: [do_set_mode(LOITER)], 1.6: [do_set_mode(GUIDED)]}))
    bank = cleared.series("bank_rad")[cleared.rows(1.6 + 2 * TICK_S, 3.0)]
    assert np.all(np.abs(bank - TWENTY_DEG) > ROLL_TOLERANCE_RAD)


def test_a_coordinated_turn_at_the_forced_bank(tmp_path):
    # What the guidance relies on: a held bank phi turns the track at g tan(phi) / v.
    flight = fly([unicycle()], tmp_path, 3.0, guided_at_half_second({1.0: [attitude(TWENTY_DEG)]}))
    held, _ = hold_rows(flight, 1.0, 3.0)
    airspeed = flight.series("airspeed_mps")[held]
    np.testing.assert_allclose(flight.series("turn_rate_rps")[held], GRAVITY_MPS2 * math.tan(TWENTY_DEG) / airspeed,
                               rtol=1e-6)


@pytest.mark.jsbsim
def test_a_c172p_holds_the_forced_bank_and_lets_it_go_after_the_timeout(tmp_path):
    # The same roll-only command on a JSBSim c172p, refreshed each second as a companion
    # computer would: its bank hold flies it to 0.05 deg (docs/aircraft.md, "Bank hold":
    # held banks, last 2 s of 20 s, c172p at 35-60 m/s), and 3 s after the last one
    # (GUIDED_TIMEOUT) GUIDED navigation takes the bank back.
    schedule = {1.0 + k: [attitude(TWENTY_DEG)] for k in range(20)}
    schedule[0.5] = [do_set_mode(GUIDED)]
    flight = fly([JSBSimAircraft("c172p", airspeed_mps=45.0, altitude_m=300.0)], tmp_path, 30.0, at(schedule))
    bank = flight.series("bank_rad")
    np.testing.assert_allclose(bank[flight.rows(18.0, 20.0)], TWENTY_DEG, atol=math.radians(0.05))
    assert np.all(np.abs(bank[flight.rows(26.0)] - TWENTY_DEG) > math.radians(1.0))
