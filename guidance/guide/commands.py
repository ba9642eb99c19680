"""The per-tick output for one aircraft: the law's (v, omega, altitude) as a bank angle every
tick, an airspeed when it has changed enough, an altitude when it changes.

Why a bank angle can stand for a turn rate. Theorem 1's heading feedback,
omega_1 = -k2 sigma(2 sin(theta_1 - phi)) + varpi, is computed every tick from the heading
the aircraft's telemetry gives (its air-relative track), and the parents' turn rates come
from their measured tracks (:class:`guidance.motion.track.TrackRateEstimator`), never from what was
commanded. The bank phi = atan(v omega / (kappa g)) is a model of the turn the autopilot
will fly; whatever it gets wrong (the roll response's lag, an airspeed off its command, a
gust) is a turn-rate error d(t) the law sees as heading error: e = theta_1 - phi obeys
e' = -k2 sigma(2 sin e) + d(t), so e stays where k2 sigma(2 sin e) balances d (about
d / (2 k2) for small d) and goes back to zero when d does, and the position loop
u = -k1 sigma(p) + v0 R0 e1 takes up the slack. A steady d would leave a steady heading
offset, and so a steady formation error; the part of it that is the aircraft's own (it
turns 0.8 % slow at a given bank) is measured as the turn efficiency kappa
(:class:`guidance.motion.bank.TurnEfficiency`, from the aircraft's reported roll, airspeed and
track rate) and taken out of the bank. The flown root has no law of its own, so it gets
the same heading feedback about its profile's heading (:class:`guidance.law.root.RootHeadingHold`):
it turns at omega0 even when its bank turns it a little off.

The airspeed goes by a command that the autopilot acknowledges, so it is not sent every
tick: only when it has moved by more than :attr:`AirspeedRule.deadband_fraction` of the
last value sent, and otherwise at most every :attr:`AirspeedRule.refresh_s` seconds when it
has moved at all, so a held value never stays off for long (in a steady state the refresh
sends the exact value, and the aircraft flies what the law computed to the float32 bit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from guidance.dialects import Limits, OutputDialect, Setpoint
from guidance.law import GuidanceCommand
from guidance.motion import TurnEfficiency, bank_command


@dataclass(frozen=True)
class AirspeedRule:
    """When an airspeed command goes out. deadband_fraction: a change larger than this
    fraction of the last value sent goes at once; refresh_s: a smaller change (any change
    in float32) goes after this many seconds since the last send."""

    deadband_fraction: float = 0.0005
    refresh_s: float = 1.0

    def __post_init__(self) -> None:
        if not (self.deadband_fraction >= 0 and self.refresh_s > 0):
            raise ValueError(f"need deadband_fraction >= 0 and refresh_s > 0, got {self}")


def _f32(value: float) -> float:
    return float(np.float32(value))


class HeldValue:
    """The last value sent of one command and when, as the autopilot holds it."""

    def __init__(self) -> None:
        self.value: float | None = None  # float32, as it went on the wire; None: unknown
        self.sent_s = -math.inf

    def forget(self) -> None:
        """The autopilot may not hold it (refused, or unanswered): send again when next due."""
        self.value = None

    def mark(self, value: float, time_s: float) -> None:
        self.value = _f32(value)
        self.sent_s = time_s


class AirspeedSender:
    """Decides, tick by tick, whether an airspeed command goes out (see :class:`AirspeedRule`)."""

    def __init__(self, rule: AirspeedRule) -> None:
        self.rule = rule
        self.held = HeldValue()

    def due(self, time_s: float, airspeed_mps: float) -> bool:
        """Whether ``airspeed_mps`` should be sent at ``time_s`` (s)."""
        held = self.held.value
        refresh_due = time_s - self.held.sent_s >= self.rule.refresh_s - 1e-9
        if held is None:
            return refresh_due or self.held.sent_s == -math.inf
        change = abs(_f32(airspeed_mps) - held)
        return change > self.rule.deadband_fraction * abs(held) or (change > 0.0 and refresh_due)


@dataclass
class OutputCounts:
    """What one aircraft's output did: SET_ATTITUDE_TARGETs sent, airspeed and altitude
    commands sent, banks cut by the roll limit, airspeeds kept inside the accepted range,
    altitudes not sent because the autopilot would refuse them."""

    attitude_targets: int = 0
    airspeed_commands: int = 0
    altitude_commands: int = 0
    bank_clamped: int = 0
    airspeed_limited: int = 0
    altitude_unsendable: int = 0


@dataclass(frozen=True)
class TickOutput:
    """This tick's setpoint and the bank it carries, rad (for guidance.npz)."""

    setpoint: Setpoint
    bank_rad: float


class AircraftOutput:
    """Turns one aircraft's :class:`GuidanceCommand` into what ``dialect`` sends, within ``limits``."""

    def __init__(self, dialect: OutputDialect, limits: Limits, rule: AirspeedRule = AirspeedRule()) -> None:
        self.dialect = dialect
        self.limits = limits
        self.airspeed = AirspeedSender(rule)
        self.altitude = HeldValue()
        self.counts = OutputCounts()
        self.turn_efficiency = TurnEfficiency()

    def observe_turn(self, time_s: float, bank_rad: float, airspeed_mps: float, turn_rate_rps: float) -> None:
        """The aircraft's measured roll (rad), true airspeed (m/s) and track rate (rad/s) at
        ``time_s`` (s): they calibrate the bank model (:class:`TurnEfficiency`)."""
        self.turn_efficiency.update(time_s, bank_rad, airspeed_mps, turn_rate_rps)

    def setpoint(self, time_s: float, command: GuidanceCommand) -> TickOutput:
        """The setpoint for ``command`` at ``time_s``; marks what it sends as sent."""
        limits = self.limits
        bank = bank_command(command.airspeed_mps, command.turn_rate_rps, limits.roll_limit_rad,
                            self.turn_efficiency.value)
        self.counts.bank_clamped += bank.clamped
        self.counts.attitude_targets += 1
        airspeed_mps = min(max(command.airspeed_mps, limits.airspeed_min_mps), limits.airspeed_max_mps)
        if not math.isfinite(airspeed_mps):
            airspeed_mps = limits.airspeed_min_mps
        send_airspeed: float | None = None
        if self.airspeed.due(time_s, airspeed_mps):
            # ArduPlane refuses a change outside [AIRSPEED_MIN, AIRSPEED_MAX]: keep inside
            self.counts.airspeed_limited += airspeed_mps != command.airspeed_mps
            self.airspeed.held.mark(airspeed_mps, time_s)
            self.counts.airspeed_commands += 1
            send_airspeed = airspeed_mps
        send_altitude: float | None = None
        if self.altitude.value is None or _f32(command.altitude_m) != self.altitude.value:
            if self.dialect.sendable_altitude(command.altitude_m):
                self.altitude.mark(command.altitude_m, time_s)
                self.counts.altitude_commands += 1
                send_altitude = command.altitude_m
            elif self.altitude.sent_s != time_s:
                self.counts.altitude_unsendable += 1
                self.altitude.mark(command.altitude_m, time_s)  # counted once per value, not every tick
        return TickOutput(Setpoint(bank.bank_rad, send_airspeed, send_altitude), bank.bank_rad)

    def on_ack(self, command: int, accepted: bool) -> None:
        """The answer to one of this output's commands: not accepted (refused, or no answer
        in time) means the autopilot may not hold it, so it goes again when next due."""
        if accepted:
            return
        if command == self.dialect.airspeed_command:
            self.airspeed.held.forget()
        elif command == self.dialect.altitude_command:
            self.altitude.forget()
