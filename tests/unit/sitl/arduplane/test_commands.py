"""COMMAND_INT, COMMAND_LONG and SET_MODE: ArduPlane's results, what each changes, and the
acknowledgements on the wire. Expected results are read from the ArduPlane functions
named in sitl/arduplane/commands.py."""

import math

import numpy as np
import pytest
from scripted import (
    CLIENT_COMPONENT_ID,
    CLIENT_SYSTEM_ID,
    GUIDED,
    change_speed,
    command_int,
    command_long,
    fly_scripted,
    roll_target,
    set_mode,
)

from aircraft import Unicycle
from contract import envelope_for, ned_to_geodetic
from contract.wire import Mode, mavlink
from sitl.arduplane import Command, HostedSystem, commands, resolve_rates_hz
from sitl.bridge import BridgeConfig
from sitl.records import load_truth

C172 = envelope_for("c172p")
ACCEPTED, DENIED, FAILED = mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_DENIED, mavlink.MAV_RESULT_FAILED
UNSUPPORTED = mavlink.MAV_RESULT_UNSUPPORTED
RELATIVE = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
HOME = BridgeConfig(duration_s=1.0).home


def hosted(mode=Mode.GUIDED):
    vehicle = Unicycle("u0", 100.0, -50.0, 0.0, 40.0, 300.0, C172, 0.05)
    return HostedSystem(0, vehicle, BridgeConfig(duration_s=1.0), resolve_rates_hz(20.0), mode)


def cmd(command, p1=0.0, p2=0.0, p3=0.0, p4=0.0, x=0, y=0, z=0.0, frame=RELATIVE):
    return Command(command, frame, p1, p2, p3, p4, x, y, z)


# ---- mode changes --------------------------------------------------------------------


@pytest.mark.parametrize(("number", "result", "text"), [
    (Mode.LOITER, ACCEPTED, None), (Mode.RTL, ACCEPTED, None), (Mode.CIRCLE, ACCEPTED, None),
    (Mode.MANUAL, FAILED, "Flight mode change failed"), (Mode.AUTO, FAILED, "Flight mode change failed"),
    (Mode.FLY_BY_WIRE_A, FAILED, "Flight mode change failed"), (Mode.QLOITER, FAILED, "Q_ENABLE 0"),
    (9, FAILED, "No such mode 9"), (200, FAILED, "No such mode 200"),
])
def test_set_mode_results(number, result, text):
    system = hosted()
    answer = commands.set_mode(system, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, number)
    assert answer.result == result
    assert [t for _, t in answer.texts] == ([] if text is None else [text])
    assert system.mode == (number if result == ACCEPTED else Mode.GUIDED)
    assert answer.mode_changed == (result == ACCEPTED)


def test_a_base_mode_without_the_custom_flag_is_denied_and_the_same_mode_changes_nothing():
    system = hosted()
    assert commands.set_mode(system, mavlink.MAV_MODE_FLAG_SAFETY_ARMED, Mode.LOITER).result == DENIED
    system.autopilot.targets.radius_m = 500.0  # a DO_REPOSITION radius survives re-selecting GUIDED
    answer = commands.set_mode(system, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Mode.GUIDED)
    assert (answer.result, answer.mode_changed, system.autopilot.targets.radius_m) == (ACCEPTED, False, 500.0)


def test_loiter_unlim_and_return_to_launch_switch_modes():
    system = hosted()
    assert commands.handle(system, cmd(mavlink.MAV_CMD_NAV_LOITER_UNLIM)).result == ACCEPTED
    assert system.mode is Mode.LOITER
    assert system.autopilot.targets.centre_ne_m == (100.0, -50.0)  # about where it was
    assert commands.handle(system, cmd(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)).result == ACCEPTED
    assert system.mode is Mode.RTL
    assert system.autopilot.targets.centre_ne_m == (0.0, 0.0)
    assert system.autopilot.targets.altitude_m == 100.0  # RTL_ALTITUDE
    assert commands.handle(system, cmd(mavlink.MAV_CMD_DO_SET_MODE, 1.0, Mode.GUIDED)).result == ACCEPTED
    assert system.mode is Mode.GUIDED


# ---- GUIDED commands -------------------------------------------------------------------

SPEED = mavlink.MAV_CMD_GUIDED_CHANGE_SPEED
ALTITUDE = mavlink.MAV_CMD_GUIDED_CHANGE_ALTITUDE
HEADING = mavlink.MAV_CMD_GUIDED_CHANGE_HEADING


@pytest.mark.parametrize(("mode", "command", "result"), [
    (Mode.GUIDED, cmd(SPEED, 0, 45.0), ACCEPTED),
    (Mode.GUIDED, cmd(SPEED, 0, 30.0), ACCEPTED),  # AIRSPEED_MIN itself
    (Mode.GUIDED, cmd(SPEED, 0, 65.0), ACCEPTED),  # AIRSPEED_MAX itself
    (Mode.GUIDED, cmd(SPEED, 0, 66.0), FAILED),
    (Mode.GUIDED, cmd(SPEED, 0, 29.0), FAILED),
    (Mode.GUIDED, cmd(SPEED, 1, 45.0), DENIED),  # ground speed
    (Mode.GUIDED, cmd(SPEED, 0, math.nan), DENIED),
    (Mode.LOITER, cmd(SPEED, 0, 45.0), FAILED),
    (Mode.GUIDED, cmd(ALTITUDE, z=350.0), ACCEPTED),
    (Mode.GUIDED, cmd(ALTITUDE, z=0.0), DENIED),
    (Mode.GUIDED, cmd(ALTITUDE, z=-1.0), DENIED),
    (Mode.GUIDED, cmd(ALTITUDE, z=350.0, frame=mavlink.MAV_FRAME_LOCAL_NED), DENIED),
    (Mode.RTL, cmd(ALTITUDE, z=350.0), FAILED),
    (Mode.GUIDED, cmd(HEADING, 0, 90.0), ACCEPTED),
    (Mode.GUIDED, cmd(HEADING, 1, 359.9), ACCEPTED),
    (Mode.GUIDED, cmd(HEADING, 2, 90.0), ACCEPTED),
    (Mode.GUIDED, cmd(HEADING, 3, 90.0), DENIED),
    (Mode.GUIDED, cmd(HEADING, 0, 360.0), DENIED),
    (Mode.GUIDED, cmd(HEADING, 0, -1.0), DENIED),
    (Mode.CIRCLE, cmd(HEADING, 0, 90.0), FAILED),
])
def test_guided_slew_command_results(mode, command, result):
    system = hosted(mode)
    assert commands.handle(system, command).result == result


def test_guided_targets_are_set_as_given():
    system = hosted()
    targets = system.autopilot.targets
    commands.handle(system, cmd(SPEED, 0, 45.0, 2.0))
    assert (targets.guided_airspeed_mps, targets.guided_accel_mps2) == (45.0, 2.0)
    commands.handle(system, cmd(ALTITUDE, 0, 0, 0.0, z=350.456))
    assert targets.guided_altitude_m == 350.45  # whole centimetres, truncated
    assert targets.guided_climb_mps == 1000.0  # 0: as fast as possible
    commands.handle(system, cmd(ALTITUDE, z=HOME.alt_m + 400.0, frame=mavlink.MAV_FRAME_GLOBAL_INT))
    assert targets.guided_altitude_m == pytest.approx(400.0)  # above sea level, to above home
    commands.handle(system, cmd(HEADING, 0, 270.0, 0.01))
    assert targets.heading == commands.HeadingTarget(math.radians(-90.0), True, 0.05)  # at least 0.05 m/s/s
    commands.handle(system, cmd(HEADING, 2))
    assert targets.heading is None


@pytest.mark.parametrize(("mode", "params", "result", "airspeed"), [
    (Mode.GUIDED, (0, 50.0), ACCEPTED, 50.0),
    (Mode.GUIDED, (0, -2.0), ACCEPTED, None),  # back to AIRSPEED_CRUISE
    (Mode.GUIDED, (0, 80.0), FAILED, None),
    (Mode.GUIDED, (0, 80.0, 60.0), ACCEPTED, None),  # out of range, but a throttle: accepted
    (Mode.GUIDED, (1, 12.0), ACCEPTED, None),  # a minimum ground speed
    (Mode.LOITER, (0, 50.0), FAILED, None),
])
def test_do_change_speed(mode, params, result, airspeed):
    system = hosted(mode)
    answer = commands.handle(system, cmd(mavlink.MAV_CMD_DO_CHANGE_SPEED, *params))
    assert answer.result == result
    assert system.autopilot.targets.new_airspeed_mps == airspeed
    if airspeed is not None:
        assert answer.texts == [(mavlink.MAV_SEVERITY_INFO, "Set airspeed 50 m/s")]


def test_do_change_altitude_in_any_mode():
    system = hosted(Mode.LOITER)
    assert commands.handle(system, cmd(mavlink.MAV_CMD_DO_CHANGE_ALTITUDE, 420.0, RELATIVE)).result == ACCEPTED
    assert system.autopilot.targets.altitude_m == 420.0
    assert commands.handle(system, cmd(mavlink.MAV_CMD_DO_CHANGE_ALTITUDE, 420.0, 99)).result == DENIED


def reposition(flags=0.0, radius=0.0, ccw=0.0, north_m=1000.0, east_m=2000.0, alt=250.0, frame=RELATIVE):
    lat, lon = ned_to_geodetic(north_m, east_m, HOME.lat_deg, HOME.lon_deg)
    return cmd(mavlink.MAV_CMD_DO_REPOSITION, -1.0, flags, radius, ccw, round(lat * 1e7), round(lon * 1e7), alt, frame)


def test_do_reposition_moves_the_guided_point():
    system = hosted()
    answer = commands.handle(system, reposition(radius=400.0, ccw=1.0))
    assert answer.result == ACCEPTED
    targets = system.autopilot.targets
    # 1e-7 degree integers: about 1 cm
    assert targets.centre_ne_m == pytest.approx((1000.0, 2000.0), abs=0.02)
    assert (targets.altitude_m, targets.radius_m, targets.counter_clockwise) == (250.0, 400.0, True)
    assert system.autopilot.loiter_circle(40.0) == (pytest.approx(400.0), -1)


@pytest.mark.parametrize(("mode", "command", "result", "after"), [
    (Mode.LOITER, reposition(), FAILED, Mode.LOITER),
    (Mode.LOITER, reposition(flags=mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE), ACCEPTED, Mode.GUIDED),
    (Mode.GUIDED, cmd(mavlink.MAV_CMD_DO_REPOSITION, x=0, y=0, z=250.0), DENIED, Mode.GUIDED),  # "sanitized"
    (Mode.GUIDED, reposition(alt=math.nan), DENIED, Mode.GUIDED),
    (Mode.GUIDED, reposition(frame=mavlink.MAV_FRAME_LOCAL_NED), DENIED, Mode.GUIDED),
])
def test_do_reposition_results(mode, command, result, after):
    system = hosted(mode)
    assert commands.handle(system, command).result == result
    assert system.mode is after


def test_reposition_comes_only_as_command_int():
    message = command_long(1, mavlink.MAV_CMD_DO_REPOSITION, -1, 1, 0, 0, 47.0, 8.0, 300.0)
    assert commands.command_from_long(message) is None
    speed = commands.command_from_long(command_long(1, SPEED, 0, 45.0, 0, 0, 0, 0, 0))
    assert speed == cmd(SPEED, 0, 45.0)  # as COMMAND_INT, frame GLOBAL_RELATIVE_ALT
    altitude = commands.command_from_long(command_long(1, ALTITUDE, 0, 0, 0, 0, math.nan, 0, 350.0))
    assert (altitude.x, altitude.z) == (0, 350.0)  # a NaN param5 becomes 0


@pytest.mark.parametrize(("command", "result"), [
    (cmd(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0), ACCEPTED),
    (cmd(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0.0), FAILED),  # no disarming in flight
    (cmd(mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1.0), ACCEPTED),
    (cmd(mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 0.0), FAILED),
    (cmd(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_BATTERY_STATUS), FAILED),
    (cmd(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_BATTERY_STATUS, 1e5), DENIED),
    (cmd(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_ATTITUDE, 1e5), ACCEPTED),
    (cmd(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_ATTITUDE, 1e5, 1.0), DENIED),  # param3 != 0
    (cmd(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_ATTITUDE, -2.0), DENIED),
    (cmd(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_ATTITUDE, -1.0), ACCEPTED),
    (cmd(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_MESSAGE_INTERVAL,
         mavlink.MAVLINK_MSG_ID_ATTITUDE), ACCEPTED),
    (cmd(mavlink.MAV_CMD_DO_SET_HOME, 1.0), UNSUPPORTED),
])
def test_housekeeping_command_results(command, result):
    assert commands.handle(hosted(), command).result == result


# ---- on the wire ---------------------------------------------------------------------


def config(tmp_path, duration_s=3.0, **overrides):
    return BridgeConfig(**{"duration_s": duration_s, "bind_port": 0, "out_dir": tmp_path,
                           "startup_timeout_s": 10.0, "lockstep_timeout_s": 10.0, **overrides})


@pytest.mark.sitl
def test_acknowledgements_go_to_the_sender_with_arduplanes_results(tmp_path):
    requests = {
        1: [set_mode(1, GUIDED), set_mode(2, 0), change_speed(1, 50.0), change_speed(2, 50.0),
            command_long(1, SPEED, 0, 70.0), command_int(1, mavlink.MAV_CMD_DO_REPOSITION, frame=RELATIVE),
            command_long(1, mavlink.MAV_CMD_DO_REPOSITION, -1, 1, 0, 0, 47.0, 8.0, 300.0),
            command_int(0, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH)],
    }

    def script(time_s, view):
        return requests.get(view.tick, [])

    vehicles = [Unicycle(f"u{i}", 0.0, 100.0 * i, 0.0, 40.0, 300.0, C172, 1 / 120) for i in range(2)]
    result, client = fly_scripted(vehicles, config(tmp_path), script)
    acks = [(m.get_srcSystem(), m.command, m.result) for m in client.of("COMMAND_ACK")]
    # SET_MODE is not acknowledged: handle_set_mode drops its result
    assert acks == [
        (1, SPEED, ACCEPTED), (2, SPEED, FAILED),  # u1 is not in GUIDED
        (1, SPEED, FAILED),  # 70 m/s is above AIRSPEED_MAX
        (1, mavlink.MAV_CMD_DO_REPOSITION, DENIED),  # latitude and longitude 0
        (1, mavlink.MAV_CMD_DO_REPOSITION, mavlink.MAV_RESULT_COMMAND_INT_ONLY),
        (1, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, ACCEPTED), (2, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, ACCEPTED),
    ]
    assert all((m.target_system, m.target_component) == (CLIENT_SYSTEM_ID, CLIENT_COMPONENT_ID)
               for m in client.of("COMMAND_ACK"))
    # counted with SET_MODE's results, though those went unanswered
    assert result.counters.command_results == {"ACCEPTED": 4, "FAILED": 3, "DENIED": 1, "COMMAND_INT_ONLY": 1}
    assert result.counters.mode_changes == 3
    assert "Flight mode change failed" in [m.text for m in client.of("STATUSTEXT", 2)]
    truth = load_truth(tmp_path / "truth.npz")
    assert list(truth.mode[:3, 0]) == [Mode.LOITER, Mode.RTL, Mode.RTL]  # GUIDED and RTL within tick 0
    # a mode change is followed by a HEARTBEAT in the next burst, as ArduPlane sends one at once
    first = [m.custom_mode for m in client.of("HEARTBEAT", 1)][:2]
    assert first == [Mode.LOITER, Mode.GUIDED]


@pytest.mark.sitl
def test_airspeed_is_reached_at_the_commanded_acceleration(tmp_path):
    # GUIDED_CHANGE_SPEED 50 m/s at 2 m/s/s from 40 m/s: the command ramps for 5 s
    def script(time_s, view):
        if view.tick == 1:
            return [set_mode(1, GUIDED), change_speed(1, 50.0, 2.0), roll_target(1, 0.0)]
        return [roll_target(1, 0.0)]

    fly_scripted([Unicycle("u", 0.0, 0.0, 0.0, 40.0, 300.0, C172, 1 / 120)], config(tmp_path, 7.0), script)
    truth = load_truth(tmp_path / "truth.npz")
    t = truth.time_s
    # row k flies tick k - 1's command; tick 0 already moved it one step
    expected = np.minimum(40.0 + 2.0 * t, 50.0)
    assert np.allclose(truth.flown_airspeed_mps[1:, 0], expected[1:], rtol=0, atol=1e-9)


@pytest.mark.sitl
def test_a_heading_is_held_over_ground(tmp_path):
    # GUIDED_CHANGE_HEADING course 90 deg: the unicycle turns east and holds it
    def script(time_s, view):
        if view.tick == 1:
            return [set_mode(1, GUIDED), command_int(1, HEADING, 0, 90.0, 5.0)]
        return []

    fly_scripted([Unicycle("u", 0.0, 0.0, 0.0, 40.0, 300.0, C172, 1 / 120)], config(tmp_path, 40.0), script)
    truth = load_truth(tmp_path / "truth.npz")
    assert truth.course_rad[-1, 0] == pytest.approx(math.pi / 2, abs=1e-3)
    # within atan(a / g) for the lateral acceleration a = 5 m/s/s
    assert np.all(np.abs(truth.flown_bank_rad[1:, 0]) <= math.atan(5.0 / 9.80665) + 1e-12)
