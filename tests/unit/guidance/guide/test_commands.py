"""The per-tick output policy: a bank every tick, the airspeed past a deadband or at the
refresh, the altitude when it changes, all inside what ArduPlane accepts."""

import math

import numpy as np
import pytest

from contract.wire import mavlink
from guidance.dialects import ArduPlane, Limits
from guidance.guide import AircraftOutput, AirspeedRule, AirspeedSender
from guidance.law import GuidanceCommand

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
