"""The per-tick output policy: a bank every tick, the airspeed past a deadband or at the
refresh, the altitude when it changes, all inside what ArduPlane accepts."""

import math

import numpy as np
import pytest

from contract.wire import mavlink
from guidance.dialects import ArduPlane, Limits, Setpoint, Target
from guidance.guide import AircraftOutput, AirspeedRule, AirspeedSender
from guidance.law import GuidanceCommand, TrackerOutput

LIMITS = Limits(math.radians(45.0), 30.0, 65.0)
RULE = AirspeedRule(deadband_fraction=0.001, refresh_s=1.0)


def _f32(x: float) -> float:
    return float(np.float32(x))


def test_the_airspeed_goes_at_once_past_the_deadband_and_at_the_refresh_within_it():
    sender = AirspeedSender(RULE)
    assert sender.due(0.0, 45.0)
    sender.held.mark(45.0, 0.0)
    assert not sender.due(0.1, 45.0 + 0.04)  # 0.09 % of 45 m/s: held
    assert sender.due(0.1, 45.0 + 0.05)  # 0.11 %: at once
    assert not sender.due(0.99, 45.0 + 0.04)
    assert sender.due(1.0, 45.0 + 0.04)  # a second since the last: the refresh sends it
    assert not sender.due(50.0, _f32(45.0) + 1e-9)  # no change on the wire, nothing to send


def test_output_sends_the_bank_every_tick_and_the_airspeed_only_when_due():
    output = AircraftOutput(ArduPlane(), LIMITS, RULE)
    first = output.setpoint(0.0, GuidanceCommand(45.0, 0.1, 300.0))
    assert first.setpoint.airspeed_mps == 45.0 and first.setpoint.altitude_m == 300.0
    assert first.bank_rad == pytest.approx(math.atan(45.0 * 0.1 / 9.80665))
    later = [output.setpoint(0.1 * k, GuidanceCommand(45.0 + 0.001 * k, -0.05, 300.0)) for k in range(1, 10)]
    assert all(t.setpoint.airspeed_mps is None and t.setpoint.altitude_m is None for t in later)
    assert all(t.setpoint.bank_rad == pytest.approx(math.atan(-0.05 * (45.0 + 0.001 * k) / 9.80665))
               for k, t in enumerate(later, 1))
    refreshed = output.setpoint(1.0, GuidanceCommand(45.01, -0.05, 300.0))
    assert refreshed.setpoint.airspeed_mps == 45.01
    assert output.counts.attitude_targets == 11 and output.counts.airspeed_commands == 2


def test_airspeeds_stay_inside_the_range_arduplane_accepts_and_banks_inside_the_roll_limit():
    output = AircraftOutput(ArduPlane(), LIMITS, RULE)
    slow = output.setpoint(0.0, GuidanceCommand(12.0, 2.0, 300.0))
    assert slow.setpoint.airspeed_mps == 30.0  # AIRSPEED_MIN: below it GUIDED_CHANGE_SPEED fails
    assert slow.bank_rad == math.radians(45.0)
    fast = output.setpoint(0.1, GuidanceCommand(90.0, -2.0, 300.0))
    assert fast.setpoint.airspeed_mps == 65.0 and fast.bank_rad == -math.radians(45.0)
    assert output.counts.airspeed_limited == 2 and output.counts.bank_clamped == 2


def test_the_altitude_goes_when_it_changes_and_never_as_the_zero_arduplane_refuses():
    output = AircraftOutput(ArduPlane(), LIMITS, RULE)
    sent = [output.setpoint(0.1 * k, GuidanceCommand(45.0, 0.0, alt)).setpoint.altitude_m
            for k, alt in enumerate([300.0, 300.0, 320.0, 320.0, 0.0, 0.0, -1.0, 310.0])]
    assert sent == [300.0, None, 320.0, None, None, None, None, 310.0]
    assert output.counts.altitude_commands == 3 and output.counts.altitude_unsendable == 2


def test_a_refused_or_unanswered_airspeed_is_sent_again_at_the_refresh():
    output = AircraftOutput(ArduPlane(), LIMITS, RULE)
    assert output.setpoint(0.0, GuidanceCommand(45.0, 0.0, 300.0)).setpoint.airspeed_mps == 45.0
    output.on_ack(mavlink.MAV_CMD_GUIDED_CHANGE_SPEED, accepted=False)
    assert output.setpoint(0.5, GuidanceCommand(45.0, 0.0, 300.0)).setpoint.airspeed_mps is None
    assert output.setpoint(1.0, GuidanceCommand(45.0, 0.0, 300.0)).setpoint.airspeed_mps == 45.0
    output.on_ack(mavlink.MAV_CMD_GUIDED_CHANGE_ALTITUDE, accepted=False)
    assert output.setpoint(1.1, GuidanceCommand(45.0, 0.0, 300.0)).setpoint.altitude_m == 300.0


def test_the_rule_refuses_nonsense():
    with pytest.raises(ValueError, match="deadband"):
        AirspeedRule(-0.1, 1.0)
    with pytest.raises(ValueError, match="deadband"):
        AirspeedRule(0.001, 0.0)


def _moving(airspeed_mps: float, rate_mps2: float) -> GuidanceCommand:
    # the law's airspeed and its rate v1' (3), as the tracker reports them
    tracker = TrackerOutput(airspeed_mps, 0.0, 0.0, 0.0, 0.0, (0.0, 0.0), airspeed_rate_mps2=rate_mps2)
    return GuidanceCommand(airspeed_mps, 0.0, 300.0, tracker=tracker)


def test_a_moving_airspeed_goes_out_as_a_slew_toward_the_law_one_refresh_ahead():
    output = AircraftOutput(ArduPlane(), LIMITS, RULE)
    # the first command: the target is unknown, so at once
    first = output.setpoint(0.0, _moving(45.0, 0.4))
    assert (first.setpoint.airspeed_mps, first.setpoint.airspeed_accel_mps2) == (45.0, 0.0)
    # the law ramps at 0.4 m/s^2: the goal is a refresh (1 s) ahead, reached from the target in a refresh
    second = output.setpoint(0.1, _moving(45.06, 0.4))
    assert second.setpoint.airspeed_mps == pytest.approx(45.46)
    assert second.setpoint.airspeed_accel_mps2 == pytest.approx(0.46)
    # the target the autopilot slews: halfway there, then on the law's ramp a refresh later
    # (45.06 + 0.4 * 1 s), and it stops at the goal; float32 goal: within 2e-6 m/s
    assert output.airspeed.target_mps(0.6) == pytest.approx(45.0 + 0.46 * 0.5, abs=2e-6)
    assert output.airspeed.target_mps(1.1) == pytest.approx(45.46, abs=2e-6)
    assert output.airspeed.target_mps(5.0) == _f32(45.46)
    # closing on the law's ramp within the deadband: nothing is due before the refresh
    assert not output.airspeed.due(0.9, 45.06 + 0.4 * 0.8)  # 0.012 m/s off the target
    assert output.airspeed.due(0.9, 45.06 + 0.4 * 0.8 + 0.05)  # beyond the deadband: at once


def test_a_steady_or_ideal_airspeed_goes_at_once_and_a_slew_never_leaves_the_accepted_range():
    steady = AircraftOutput(ArduPlane(), LIMITS, RULE)
    steady.setpoint(0.0, _moving(45.0, 0.0))
    assert steady.setpoint(0.1, _moving(46.0, 0.0)).setpoint.airspeed_accel_mps2 == 0.0
    ideal = AircraftOutput(ArduPlane(), LIMITS, RULE, slew=False)
    ideal.setpoint(0.0, _moving(45.0, 0.4))
    assert ideal.setpoint(0.1, _moving(46.0, 0.4)).setpoint.airspeed_accel_mps2 == 0.0
    near_top = AircraftOutput(ArduPlane(), LIMITS, RULE)
    near_top.setpoint(0.0, _moving(64.5, 1.0))
    top = near_top.setpoint(0.1, _moving(64.8, 1.0)).setpoint
    assert top.airspeed_mps == 65.0 and top.airspeed_accel_mps2 == pytest.approx((65.0 - 64.5) / RULE.refresh_s)


def test_arduplane_carries_the_slew_in_guided_change_speeds_param3():
    mav = mavlink.MAVLink(None, 255, 190)
    packets = ArduPlane().tick(mav, Target(1, 1), 0, Setpoint(0.1, 45.5, None, 0.44))
    speed = [mav.parse_char(p.data) for p in packets if p.acked_command == mavlink.MAV_CMD_GUIDED_CHANGE_SPEED]
    assert len(speed) == 1
    assert (speed[0].param1, speed[0].param2) == (mavlink.SPEED_TYPE_AIRSPEED, 45.5)
    assert speed[0].param3 == pytest.approx(0.44, rel=1e-7)  # float32 on the wire
