"""SET_ATTITUDE_TARGET: ArduPlane's type_mask reading, the roll flown for GUIDED_TIMEOUT,
what is ignored and counted, and who may send it."""

import math
import socket

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scripted import GUIDED, ScriptedClient, fly_scripted, roll_target, set_mode

from aircraft import Unicycle
from contract import GRAVITY_MPS2, UNBOUNDED_UNICYCLE, envelope_for
from contract.wire import ROLL_ONLY_TYPE_MASK, encoder, mavlink, pack
from sitl.arduplane import euler_from_quaternion, read_attitude_target
from sitl.bridge import Bridge, BridgeConfig
from sitl.records import load_truth

C172 = envelope_for("c172p")
Q_ROLL_30 = [math.cos(math.radians(15)), math.sin(math.radians(15)), 0.0, 0.0]

# ---- the type_mask, no sockets -------------------------------------------------------

# (mask, roll, pitch, yaw, throttle taken), each read by hand from handle_set_attitude_target
# (ArduPlane/GCS_MAVLink_Plane.cpp): the mask is inverted; roll needs inverted bit 7 or 0,
# pitch bit 7 or 1, yaw bit 7 or 2, throttle bit 6.
MASKS = [
    (0x00, True, True, True, True),  # everything used
    (0xC6, True, False, False, False),  # the roll-only mask: roll-rate bit clear
    (0xC5, False, True, False, False),
    (0xC3, False, False, True, False),
    (0xC7, False, False, False, False),  # every rate and the attitude ignored: nothing
    (0x87, False, False, False, True),  # throttle only
    (0x47, True, True, True, False),  # attitude used: all three angles, whatever the rate bits
    (0xFF, False, False, False, False),
]


@pytest.mark.parametrize(("mask", "roll", "pitch", "yaw", "throttle"), MASKS)
def test_type_mask_is_read_as_arduplane_reads_it(mask, roll, pitch, yaw, throttle):
    message = mavlink.MAVLink_set_attitude_target_message(0, 1, 1, mask, Q_ROLL_30, 0.0, 0.0, 0.0, 0.4)
    target = read_attitude_target(message)
    assert (target.roll_rad is not None, target.pitch_rad is not None, target.yaw_rad is not None,
            target.throttle_pct is not None) == (roll, pitch, yaw, throttle)
    if roll:
        assert target.roll_rad == pytest.approx(math.radians(30.0), abs=1e-12)
    if throttle:
        assert target.throttle_pct == pytest.approx(40.0)
    assert target.empty == (not (roll or pitch or yaw or throttle))


def test_the_shared_roll_only_mask_is_0xc6():
    assert ROLL_ONLY_TYPE_MASK == 0xC6


def test_body_rate_values_are_noticed_never_used():
    message = mavlink.MAVLink_set_attitude_target_message(0, 1, 1, 0xC6, Q_ROLL_30, 0.5, 0.0, 0.0, 0.0)
    target = read_attitude_target(message)
    assert target.body_rates
    assert target.roll_rad == pytest.approx(math.radians(30.0), abs=1e-12)  # from q, not from the rate


@given(roll=st.floats(-1.5, 1.5), pitch=st.floats(-1.5, 1.5), yaw=st.floats(-3.1, 3.1))
def test_euler_angles_of_a_quaternion_round_trip(roll, pitch, yaw):
    cr, sr, cp, sp, cy, sy = (f(a / 2) for a in (roll, pitch, yaw) for f in (math.cos, math.sin))
    q = [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
         cr * cp * sy - sr * sp * cy]
    assert euler_from_quaternion(q) == pytest.approx((roll, pitch, yaw), abs=1e-9)


def test_roll_target_builds_the_quaternion_of_its_roll_and_pitch():
    message = roll_target(1, 0.4, pitch_rad=-0.1)
    assert euler_from_quaternion(message.q) == pytest.approx((0.4, -0.1, 0.0), abs=1e-12)


# ---- flown --------------------------------------------------------------------------


def wire_roll(roll_rad, **kwargs):
    """The roll the bridge reads from roll_target(roll_rad) after the float32 wire."""
    [message] = encoder(254).parse_buffer(pack(encoder(255), roll_target(1, roll_rad, **kwargs)))
    return read_attitude_target(message).roll_rad


def config(tmp_path, duration_s=6.0, **overrides):
    values = {"duration_s": duration_s, "bind_port": 0, "out_dir": tmp_path, "startup_timeout_s": 10.0,
              "lockstep_timeout_s": 10.0, "failsafe_timeout_s": 1.0}
    values.update(overrides)
    return BridgeConfig(**values)


def unicycles(n=2, envelope=C172):
    return [Unicycle(f"u{i}", 0.0, 500.0 * i, 0.0, 40.0, 300.0, envelope, 1 / 120) for i in range(n)]


@pytest.mark.sitl
def test_a_forced_roll_is_flown_as_a_coordinated_turn_then_guided_navigation_resumes(tmp_path):
    # u0: GUIDED, 20 deg of roll until t = 2 s; u1: the same messages while in LOITER
    def script(time_s, view):
        out = [set_mode(1, GUIDED)] if view.tick == 1 else []
        if time_s < 2.0 - 1e-9:
            out += [roll_target(1, math.radians(20.0)), roll_target(2, math.radians(20.0))]
        return out

    result, _ = fly_scripted(unicycles(), config(tmp_path), script)
    truth = load_truth(tmp_path / "truth.npz")
    t = truth.time_s
    roll = wire_roll(math.radians(20.0))
    forced = (t > 0.0) & (t < 2.0 + 1.0 - 1e-9)  # rows after tick 0, until GUIDED_TIMEOUT (1 s) after 1.95 s
    assert np.all(truth.flown_bank_rad[forced, 0] == roll)
    commanded = t < 2.0 + 1.0 - 1e-9  # row 0 too: the run's first GUIDED_TIMEOUT counts as commanded
    # the unicycle flies the bank as g tan(phi) / v, exactly (aircraft/unicycle.py)
    assert np.all(truth.turn_rate_rps[forced, 0] == GRAVITY_MPS2 * math.tan(roll) / 40.0)
    # then GUIDED navigation about the guided point: another bank
    assert not np.any(truth.flown_bank_rad[t > 3.0, 0] == roll)
    assert np.all(truth.mode[1:, 0] == GUIDED)
    assert np.array_equal(truth.failsafe[:, 0], ~commanded)
    assert np.array_equal(truth.failsafe[:, 1], t > 1.0 + 1e-9)  # LOITER: on its own after GUIDED_TIMEOUT
    assert result.failsafe_entries == {"u0": 1, "u1": 1}
    assert result.failsafe_s["u0"] == pytest.approx(6.0 - (2.95 - 0.0))
    # outside GUIDED nothing of it is flown, and each one is counted
    assert not np.any(truth.flown_bank_rad[:, 1] == roll)
    assert result.counters.attitude_targets_received == 2 * 40
    assert result.counters.attitude_targets_flown == 40
    assert result.counters.ignored["not_guided"] == 40
    assert [e.kind for e in result.events if e.vehicle == "u0" and e.kind.startswith("failsafe")] == ["failsafe"]


@pytest.mark.sitl
def test_guided_timeout_is_the_parameter_in_force(tmp_path):
    # GUIDED_TIMEOUT set to 0.5 s during the run: the roll gives way 0.5 s after the last one
    def script(time_s, view):
        out = [set_mode(1, GUIDED), mavlink.MAVLink_param_set_message(1, 1, b"GUIDED_TIMEOUT", 0.5,
                                                                      mavlink.MAV_PARAM_TYPE_REAL32)]
        return (out if view.tick == 1 else []) + ([roll_target(1, 0.2)] if time_s < 1.0 - 1e-9 else [])

    fly_scripted(unicycles(1), config(tmp_path, 3.0), script)
    truth = load_truth(tmp_path / "truth.npz")
    t = truth.time_s
    roll = wire_roll(0.2)
    assert np.all(truth.flown_bank_rad[(t > 0) & (t < 1.45 - 1e-9), 0] == roll)
    assert not np.any(truth.flown_bank_rad[t > 1.5 - 1e-9, 0] == roll)


@pytest.mark.sitl
def test_rolls_beyond_the_roll_limit_fly_at_it_and_nan_is_never_flown(tmp_path):
    def script(time_s, view):
        out = [set_mode(1, GUIDED), set_mode(2, GUIDED)] if view.tick == 1 else []
        nan_q = mavlink.MAVLink_set_attitude_target_message(0, 2, 1, 0xC6, [math.nan] * 4, 0, 0, 0, 0)
        return [*out, roll_target(1, math.radians(70.0)), roll_target(2, 0.1), nan_q]

    result, _ = fly_scripted(unicycles(), config(tmp_path, 2.0), script)
    truth = load_truth(tmp_path / "truth.npz")
    assert np.allclose(truth.flown_bank_rad[1:, 0], math.radians(45.0), rtol=0, atol=1e-12)  # ROLL_LIMIT_DEG
    assert result.counters.roll_limited == result.ticks
    assert np.all(truth.flown_bank_rad[1:, 1] == wire_roll(0.1))
    assert result.counters.ignored["non_finite"] == result.ticks


@pytest.mark.sitl
def test_pitch_climbs_and_yaw_throttle_and_rates_are_counted_not_flown(tmp_path):
    # mask 0x00: roll 0.1, pitch 0.05 rad, yaw 0, throttle 50 %, body rates given
    def script(time_s, view):
        out = [set_mode(1, GUIDED)] if view.tick == 1 else []
        return [*out, roll_target(1, 0.1, mask=0x00, pitch_rad=0.05, thrust=0.5, body_rates=(0.1, 0.0, 0.0))]

    result, _ = fly_scripted(unicycles(1), config(tmp_path, 2.0), script)
    truth = load_truth(tmp_path / "truth.npz")
    # the unicycle holds its altitude command, which climbs at v sin(pitch - alpha), alpha = 0,
    # from tick 0 on; the pitch read back within float32 rounding of the quaternion (1e-7 rad)
    climb_mps = 40.0 * math.sin(0.05)
    assert truth.altitude_m[-1, 0] == pytest.approx(300.0 + climb_mps * 2.0, abs=40 * 2.0 * 1e-6)
    for reason in ("yaw_unused", "throttle_not_modelled", "body_rates"):
        assert result.counters.ignored[reason] == result.ticks, reason


@pytest.mark.sitl
def test_an_unbounded_unicycle_flies_the_papers_tiny_banks(tmp_path):
    # 0.06 m/s turning at 0.05 rad/s: bank atan(v w / g) = 3.1e-4 rad, kept to float32, not to 0.01 deg
    bank = math.atan(0.06 * 0.05 / GRAVITY_MPS2)
    vehicles = [Unicycle("ideal", 0.0, 0.0, 0.0, 0.06, 0.0, UNBOUNDED_UNICYCLE, 0.01)]

    def script(time_s, view):
        return ([set_mode(1, GUIDED)] if view.tick == 1 else []) + [roll_target(1, bank)]

    fly_scripted(vehicles, config(tmp_path, 1.0), script)
    truth = load_truth(tmp_path / "truth.npz")
    # float32 of the quaternion's parts: the roll comes back within 1e-7 relative
    assert np.allclose(truth.flown_turn_rate_rps[1:, 0], 0.05, rtol=1e-6, atol=0)


@pytest.mark.sitl
def test_only_the_peer_that_selected_guided_steers_and_speaking_first_takes_nothing(tmp_path):
    # the client selects GUIDED at its first tick and rolls right until 2 s; an intruder asks
    # for a left roll (and answers the lockstep ticks) from 0.5 s on. Control belongs to the
    # peer that last selected GUIDED (sitl/bridge/control.py): the intruder's targets are
    # not_in_control throughout, even once the client has gone quiet (GUIDED_TIMEOUT, 1 s,
    # after its last target at 1.95 s), when GUIDED's own navigation flies.
    vehicles = [Unicycle(f"u{i}", airspeed_mps=40.0, physics_dt_s=0.05, envelope=C172) for i in range(2)]
    bridge = Bridge(vehicles, BridgeConfig(duration_s=5.0, bind_port=0, lockstep_timeout_s=0.05, out_dir=tmp_path,
                                           failsafe_timeout_s=1.0, start_modes=("GUIDED", "GUIDED")))
    intruder = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    intruder_mav = encoder(66, 1)

    def script(time_s, view):
        if time_s >= 0.5:
            for sid in (1, 2):
                intruder.sendto(pack(intruder_mav, roll_target(sid, -0.3)), ("127.0.0.1", bridge.port))
            tick_ns = round(time_s * 1e9)
            answer = mavlink.MAVLink_timesync_message(tick_ns, tick_ns)
            intruder.sendto(pack(intruder_mav, answer), ("127.0.0.1", bridge.port))
        selects = [set_mode(sid, GUIDED) for sid in (1, 2)] if time_s == 0.0 else []
        return selects + ([roll_target(sid, 0.3) for sid in (1, 2)] if time_s < 2.0 - 1e-9 else [])

    client = ScriptedClient(bridge.port, script).start()
    try:
        result = bridge.run()
    finally:
        bridge.close()
    client.join()  # before the intruder's socket goes: the client's script still uses it
    intruder.close()
    assert result.counters.ignored["not_in_control"] > 0
    truth = load_truth(tmp_path / "truth.npz")
    t = truth.time_s
    for v in (0, 1):
        assert np.all(truth.flown_bank_rad[(t > 0.0) & (t < 2.95 - 1e-9), v] == wire_roll(0.3))
        assert not np.any(truth.flown_bank_rad[:, v] == wire_roll(-0.3))
