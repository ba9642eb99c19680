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

The airspeed goes out as a ramp when the law's airspeed is moving. Behind a target that
turns over the ground in wind the law's airspeed swings every lap (at up to ||w|| Omega,
:func:`guidance.law.ground_circle_demand`); sent at once at 10 Hz it would reach the
autopilot as a staircase whose rate its inner loop can only guess, late. So the command is
GUIDED_CHANGE_SPEED's slew (ArduPlane moves its airspeed target toward the command at the
acceleration in param3, ArduPlane/ArduPlane.cpp ``calc_airspeed_errors``): the goal is the
law's airspeed one refresh ahead along its rate v1' (:attr:`TrackerOutput.airspeed_rate_mps2`),
the acceleration the one that takes the target from where it is now to that goal in a
refresh. The sender keeps the target's path as the autopilot slews it, and the deadband
and the refresh compare the law's airspeed with that path, not with the goal.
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


@dataclass(frozen=True)
class AirspeedSlew:
    """One airspeed command as a slew: the goal, m/s, and the acceleration toward it, m/s^2
    (0: at once, as GUIDED_CHANGE_SPEED's param3 means)."""

    goal_mps: float
    accel_mps2: float


class AirspeedSender:
    """Decides, tick by tick, whether an airspeed command goes out (see :class:`AirspeedRule`),
    and follows the autopilot's target as it slews toward the last one sent."""

    def __init__(self, rule: AirspeedRule) -> None:
        self.rule = rule
        self.held = HeldValue()
        self._start_mps = 0.0  # the target when the last command went out
        self._accel_mps2 = 0.0  # its slew toward held.value; 0: at once

    def target_mps(self, time_s: float) -> float | None:
        """The autopilot's airspeed target at ``time_s`` (s), m/s: on its way from where it
        was when the last command went out toward that command; None: unknown."""
        goal = self.held.value
        if goal is None or self._accel_mps2 == 0.0:
            return goal
        step = self._accel_mps2 * max(time_s - self.held.sent_s, 0.0)
        start = self._start_mps
        return min(start + step, goal) if goal >= start else max(start - step, goal)

    def due(self, time_s: float, airspeed_mps: float) -> bool:
        """Whether ``airspeed_mps`` should be sent at ``time_s`` (s)."""
        target = self.target_mps(time_s)
        refresh_due = time_s - self.held.sent_s >= self.rule.refresh_s - 1e-9
        if target is None:
            return refresh_due or self.held.sent_s == -math.inf
        change = abs(_f32(airspeed_mps) - _f32(target))
        return change > self.rule.deadband_fraction * abs(target) or (change > 0.0 and refresh_due)

    def slew(self, time_s: float, airspeed_mps: float, rate_mps2: float,
             range_mps: tuple[float, float] = (-math.inf, math.inf)) -> AirspeedSlew:
        """The command for the law's airspeed ``airspeed_mps`` (m/s) moving at ``rate_mps2``
        (m/s^2) at ``time_s``: at once when the law's airspeed is not moving or the target is
        unknown; else the goal a refresh ahead (inside ``range_mps``), reached in a refresh
        from the target now."""
        target = self.target_mps(time_s)
        if rate_mps2 == 0.0 or not math.isfinite(rate_mps2) or target is None:
            return AirspeedSlew(airspeed_mps, 0.0)
        horizon_s = self.rule.refresh_s
        goal = min(max(airspeed_mps + rate_mps2 * horizon_s, range_mps[0]), range_mps[1])
        return AirspeedSlew(goal, abs(goal - target) / horizon_s)

    def mark(self, time_s: float, slew: AirspeedSlew) -> None:
        """``slew`` went out at ``time_s``: the target slews on from where it is now."""
        target = self.target_mps(time_s)
        self._start_mps = slew.goal_mps if target is None else target
        self._accel_mps2 = slew.accel_mps2
        self.held.mark(slew.goal_mps, time_s)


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

    def __init__(self, dialect: OutputDialect, limits: Limits, rule: AirspeedRule = AirspeedRule(),
                 slew: bool = True) -> None:
        self.slew = slew  # ramps out as slews (False: every airspeed at once, as for an ideal vehicle)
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
        low, high = limits.airspeed_min_mps, limits.airspeed_max_mps
        airspeed_mps = min(max(command.airspeed_mps, low), high)
        if not math.isfinite(airspeed_mps):
            airspeed_mps = low
        send_airspeed: float | None = None
        send_accel = 0.0
        if self.airspeed.due(time_s, airspeed_mps):
            rate_mps2 = 0.0
            if self.slew and command.tracker is not None and low < airspeed_mps < high:
                rate_mps2 = command.tracker.airspeed_rate_mps2
            # ArduPlane refuses a change outside [AIRSPEED_MIN, AIRSPEED_MAX]: keep inside
            slew = self.airspeed.slew(time_s, airspeed_mps, rate_mps2, (low, high))
            self.counts.airspeed_limited += airspeed_mps != command.airspeed_mps
            if _f32(slew.goal_mps) != self.airspeed.held.value:  # ArduPlane ignores the same goal again
                self.airspeed.mark(time_s, slew)
                self.counts.airspeed_commands += 1
                send_airspeed, send_accel = slew.goal_mps, slew.accel_mps2
        send_altitude: float | None = None
        if self.altitude.value is None or _f32(command.altitude_m) != self.altitude.value:
            if self.dialect.sendable_altitude(command.altitude_m):
                self.altitude.mark(command.altitude_m, time_s)
                self.counts.altitude_commands += 1
                send_altitude = command.altitude_m
            elif self.altitude.sent_s != time_s:
                self.counts.altitude_unsendable += 1
                self.altitude.mark(command.altitude_m, time_s)  # counted once per value, not every tick
        return TickOutput(Setpoint(bank.bank_rad, send_airspeed, send_altitude, send_accel), bank.bank_rad)

    def on_ack(self, command: int, accepted: bool) -> None:
        """The answer to one of this output's commands: not accepted (refused, or no answer
        in time) means the autopilot may not hold it, so it goes again when next due."""
        if accepted:
            return
        if command == self.dialect.airspeed_command:
            self.airspeed.held.forget()
        elif command == self.dialect.altitude_command:
            self.altitude.forget()
