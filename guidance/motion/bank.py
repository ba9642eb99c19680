"""The bank angle that flies a turn rate: the coordinated turn of a fixed-wing aircraft.

A fixed-wing autopilot takes its lateral command as a bank angle, not a turn rate. In a
coordinated level turn at true airspeed v the lift's horizontal part turns the velocity
at omega = g tan(phi) / v, so the law's (v, omega) becomes phi = atan(v omega / g),
right wing down positive for a right (positive) turn (docs/paper.md conventions).

A real aircraft turns a little slower or faster than that at a given bank (sideslip, a
flight path not quite level, an autopilot that holds the bank a touch off): the c172p
turns 0.8 % slower. :class:`TurnEfficiency` measures the ratio kappa = omega_measured /
(g tan(phi_measured) / v) in steady turns, and the bank for a turn rate becomes
phi = atan(v omega / (kappa g)). Left alone the law's heading feedback would balance the
error with a steady heading offset (about d / (2 k2)), which the position loop turns into
a steady formation error (0.8 m on the default mission).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from contract import coordinated_bank_rad, coordinated_turn_rate_rps


@dataclass(frozen=True)
class BankCommand:
    """bank_rad: the bank to fly, rad (right wing down positive), within the roll limit;
    clamped: whether the limit cut it."""

    bank_rad: float
    clamped: bool


def bank_command(
    airspeed_mps: float, turn_rate_rps: float, roll_limit_rad: float | None, efficiency: float = 1.0
) -> BankCommand:
    """The bank for (v, omega) at turn efficiency kappa, limited to +-``roll_limit_rad``
    (None: no limit).

    A non-finite (v, omega) gives a level-wings command rather than a NaN on the wire."""
    bank_rad = coordinated_bank_rad(airspeed_mps, turn_rate_rps, efficiency)
    if not math.isfinite(bank_rad):
        return BankCommand(0.0, True)
    if roll_limit_rad is not None and abs(bank_rad) > roll_limit_rad:
        return BankCommand(math.copysign(roll_limit_rad, bank_rad), True)
    return BankCommand(bank_rad, False)


class TurnEfficiency:
    """kappa = omega_measured / (g tan(phi_measured) / v): how much of the ideal coordinated
    turn rate a bank actually flies, from an aircraft's own measurements.

    Each sample moves kappa toward the sample's ratio by a first-order filter of time
    constant ``time_constant_s`` (s; samples may come at any interval), at full weight from
    a bank of ``full_weight_bank_rad`` and at (tan phi / tan full_weight_bank_rad)^2 of it
    below, down to ``min_bank_rad``, below which a sample tells nothing and is left out.
    The ratio's error from a bank error d phi is d phi / tan phi, so a shallow turn's sample
    is worth less, but not nothing: a formation circling at 3-5 deg of bank (a UAV on a
    300-400 m circle) turns 15-20 % short on an airframe that needs more bank than the
    coordinated turn (the skywalker, docs/aircraft.md) unless kappa learns from it. Ratios
    outside ``bounds`` are not a turn-efficiency (a roll still settling, a gust) and are
    clipped to them, so no sample pulls kappa far. kappa starts at 1.
    """

    def __init__(
        self,
        time_constant_s: float = 20.0,
        min_bank_rad: float = math.radians(1.0),
        bounds: tuple[float, float] = (0.8, 1.25),
        full_weight_bank_rad: float = math.radians(5.0),
    ) -> None:
        if not (time_constant_s > 0 and 0 < min_bank_rad <= full_weight_bank_rad < 0.5 * math.pi
                and 0 < bounds[0] < 1 < bounds[1]):
            raise ValueError(f"need time_constant_s > 0, 0 < min_bank_rad <= full_weight_bank_rad < pi/2 and "
                             f"bounds around 1, got {time_constant_s!r}, {min_bank_rad!r}, "
                             f"{full_weight_bank_rad!r}, {bounds!r}")
        self.time_constant_s = time_constant_s
        self.min_bank_rad = min_bank_rad
        self.full_weight_bank_rad = full_weight_bank_rad
        self._full_weight_tan = math.tan(full_weight_bank_rad)
        self.bounds = bounds
        self.value = 1.0
        self._last_s: float | None = None

    def update(self, time_s: float, bank_rad: float, airspeed_mps: float, turn_rate_rps: float) -> float:
        """Add one measurement (s, rad, m/s, rad/s); returns kappa."""
        if not all(math.isfinite(x) for x in (time_s, bank_rad, airspeed_mps, turn_rate_rps)):
            return self.value
        if abs(bank_rad) < self.min_bank_rad or airspeed_mps <= 0 or abs(bank_rad) >= 0.5 * math.pi:
            self._last_s = time_s
            return self.value
        ratio = turn_rate_rps / coordinated_turn_rate_rps(airspeed_mps, bank_rad)
        ratio = min(max(ratio, self.bounds[0]), self.bounds[1])
        dt = 0.0 if self._last_s is None else max(time_s - self._last_s, 0.0)
        self._last_s = time_s
        weight = min(1.0, (math.tan(abs(bank_rad)) / self._full_weight_tan) ** 2)
        self.value += weight * (1.0 - math.exp(-dt / self.time_constant_s)) * (ratio - self.value)
        return self.value
