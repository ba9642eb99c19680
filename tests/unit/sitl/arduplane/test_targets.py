"""Altitude targets as ArduPlane takes them: SET_POSITION_TARGET_LOCAL_NED and _GLOBAL_INT
(altitude only, GUIDED only), GUIDED_CHANGE_ALTITUDE and DO_CHANGE_ALTITUDE; a parameter
change flown at once; the autopilot's own TIMESYNC requests, which are no lockstep tick."""

import math

import numpy as np
import pytest
from scripted import GUIDED, command_int, command_long, fly_scripted, roll_target, set_mode

from aircraft import Unicycle
from contract import envelope_for
from contract.wire import Mode, mavlink
from sitl.bridge import BridgeConfig
from sitl.records import load_truth

C172 = envelope_for("c172p")
HOME_ALT_M = BridgeConfig(duration_s=1.0).home.alt_m
Z_ONLY = 0x0FFB  # every type_mask bit but z's: position x, y and the rest ignored


def local(system_id, z, frame=mavlink.MAV_FRAME_LOCAL_OFFSET_NED, mask=Z_ONLY, x=0.0):
    return mavlink.MAVLink_set_position_target_local_ned_message(0, system_id, 1, frame, mask, x, 0, z, *[0.0] * 8)


def global_int(system_id, alt, frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mask=Z_ONLY):
    return mavlink.MAVLink_set_position_target_global_int_message(0, system_id, 1, frame, mask, 0, 0, alt,
                                                                  *[0.0] * 8)


def fleet(n):
    return [Unicycle(f"u{i}", 0.0, 1000.0 * i, 0.0, 40.0, 300.0, C172, 1 / 120) for i in range(n)]


def config(tmp_path, duration_s=2.0, **overrides):
    return BridgeConfig(**{"duration_s": duration_s, "bind_port": 0, "out_dir": tmp_path, "startup_timeout_s": 10.0,
                           "lockstep_timeout_s": 10.0, **overrides})


@pytest.mark.sitl
def test_position_targets_move_only_the_altitude_and_only_in_guided(tmp_path):
    # tick 0: u0..u2 GUIDED (u3 stays in LOITER); tick 1: the targets
    requests = {
        1: [set_mode(1, GUIDED), set_mode(2, GUIDED), set_mode(3, GUIDED)],
        2: [local(1, -20.0, x=500.0, mask=0),  # 20 m up from the guided point's 300 m; x asked for, ignored
            local(2, -20.0, frame=mavlink.MAV_FRAME_LOCAL_NED),  # a frame ArduPlane ignores
            global_int(3, 350.0), global_int(3, 999.0, frame=mavlink.MAV_FRAME_BODY_NED),
            global_int(4, 350.0)],  # u3: not in GUIDED
    }

    def script(time_s, view):
        return requests.get(view.tick, [])

    result, client = fly_scripted(fleet(4), config(tmp_path), script)
    truth = load_truth(tmp_path / "truth.npz")
    # the unicycle holds its altitude command: the target altitude from the tick after the message
    assert list(truth.altitude_m[-1]) == [320.0, 300.0, 350.0, 300.0]
    assert np.allclose(truth.north_m[-1, 0], truth.north_m[-1, 1])  # x = 500 m moved nothing
    ignored = result.counters.ignored
    assert (ignored["not_altitude"], ignored["local_frame"], ignored["global_frame"], ignored["not_guided"]) == (
        1, 1, 1, 1)
    assert "Change alt to 320.0" in [m.text for m in client.of("STATUSTEXT", 1)]
    text = "Invalid coord frame in SET_POSITION_TARGET_GLOBAL_INT"[:50]  # what one STATUSTEXT holds
    assert text in [m.text for m in client.of("STATUSTEXT", 3)]


@pytest.mark.sitl
def test_altitude_commands_are_flown(tmp_path):
    guided_alt = command_int(1, mavlink.MAV_CMD_GUIDED_CHANGE_ALTITUDE, 0, 0, 1.0, z=310.0)  # at 1 m/s
    requests = {
        1: [set_mode(1, GUIDED), guided_alt,
            command_long(2, mavlink.MAV_CMD_DO_CHANGE_ALTITUDE, 280.0, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT),
            command_int(3, mavlink.MAV_CMD_DO_CHANGE_ALTITUDE, HOME_ALT_M + 250.0, mavlink.MAV_FRAME_GLOBAL)],
    }

    def script(time_s, view):
        return requests.get(view.tick, [])

    fly_scripted(fleet(3), config(tmp_path, 4.0), script)
    truth = load_truth(tmp_path / "truth.npz")
    t = truth.time_s
    # GUIDED_CHANGE_ALTITUDE: 1 m/s toward 310 m from tick 0 on (row k flies tick k - 1's command)
    assert np.allclose(truth.altitude_m[1:, 0], np.minimum(300.0 + t[1:], 310.0), rtol=0, atol=1e-9)
    # DO_CHANGE_ALTITUDE, in LOITER: the loiter's altitude, above home or above sea level
    assert truth.altitude_m[-1, 1] == 280.0
    assert truth.altitude_m[-1, 2] == pytest.approx(250.0)
    assert np.all(truth.mode[:, 1:] == Mode.LOITER)


@pytest.mark.sitl
def test_a_lower_roll_limit_is_flown_from_the_next_tick(tmp_path):
    def script(time_s, view):
        out = [set_mode(1, GUIDED)] if view.tick == 1 else []
        if view.tick == 11:
            out.append(mavlink.MAVLink_param_set_message(1, 1, b"ROLL_LIMIT_DEG", 30.0, mavlink.MAV_PARAM_TYPE_REAL32))
        return [*out, roll_target(1, math.radians(40.0))]

    result, client = fly_scripted(fleet(1), config(tmp_path, 1.0), script)
    truth = load_truth(tmp_path / "truth.npz")
    assert np.allclose(truth.flown_bank_rad[1:11, 0], math.radians(40.0), rtol=0, atol=1e-6)
    assert np.all(truth.flown_bank_rad[11:, 0] == math.radians(30.0))
    assert result.counters.roll_limited == result.ticks - 10
    assert client.of("PARAM_VALUE", 1)[-1].param_value == 30.0


@pytest.mark.sitl
def test_the_autopilots_own_timesync_requests_are_no_lockstep_tick(tmp_path):
    # TIMESYNC of every system at 1 Hz: requests tc1 = 0 from the autopilot component, which
    # the scripted client does not take for ticks (it answers only the lockstep component's)
    cfg = config(tmp_path, 3.0, message_rates_hz={"TIMESYNC": 1.0})
    result, client = fly_scripted(fleet(2), cfg)
    own = [m for m in client.of("TIMESYNC") if m.get_srcComponent() == mavlink.MAV_COMP_ID_AUTOPILOT1]
    assert [(m.get_srcSystem(), m.tc1, m.ts1) for m in own] == [
        (s, 0, round(t * 1e9) + s) for t in (0.0, 1.0, 2.0, 3.0) for s in (1, 2)]
    assert client.ticks_answered == result.ticks == 60
    assert result.counters.lockstep_answers == 60
