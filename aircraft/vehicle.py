"""The vehicle interface every simulated aircraft implements.

A vehicle accepts an (airspeed, turn rate or bank angle, altitude) command and exposes a planar
state in SI units, positions in local NED metres about a home point, heading measured
from north toward east (a positive turn rate is a right turn). The ideal unicycle and
the JSBSim fixed-wing aircraft both implement :class:`Vehicle`, and one contract test
(``tests/test_vehicle_contract.py``) runs against each.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from aircraft.envelope import Envelope, FlownCommand

# Envelope and FlownCommand belong to the interface: a vehicle holds one and returns the other.
__all__ = ["Envelope", "FlownCommand", "Vehicle", "VehicleCommand", "VehicleState", "clamp_request", "steps_for"]


@dataclass(frozen=True)
class VehicleCommand:
    """What guidance asks a vehicle to fly.

    Values are raw requests: they may be out of the envelope or not finite, and the
    vehicle clamps them (see :meth:`Envelope.clamp`), never flies them as given.

    airspeed_mps: true airspeed, m/s. turn_rate_rps: air-relative track rate, rad/s,
    positive to the right. altitude_m: altitude above the home point, m. bank_rad: when
    set, the lateral command is a bank-angle hold, rad, right wing down positive, and
    ``turn_rate_rps`` is ignored (pass 0.0); None for a track-rate command.
    """

    airspeed_mps: float
    turn_rate_rps: float
    altitude_m: float
    bank_rad: float | None = None


@dataclass(frozen=True)
class VehicleState:
    """Planar state of one vehicle at one instant (SI units, local NED about home).

    time_s: simulation time, s. north_m, east_m: position, m. altitude_m: height above
    home, m. heading_rad: nose heading in (-pi, pi], from north toward east.
    airspeed_mps: true airspeed, m/s. ground_speed_mps: horizontal ground speed, m/s.
    course_rad: direction of the ground velocity, rad. turn_rate_rps: air-relative
    track rate, rad/s (the unicycle's omega). velocity_north_mps, velocity_east_mps:
    ground velocity, m/s. climb_rate_mps: vertical speed, up positive, m/s. bank_rad:
    roll angle, right wing down positive. angle_of_attack_rad: rad. track_rad: the
    air-relative track angle, the direction of the velocity through the air (ground
    velocity less the wind), in (-pi, pi]: the heading of the unicycle the aircraft is
    (it differs from the nose heading by the sideslip). wind_north_mps, wind_east_mps:
    the wind at the aircraft without its turbulence (steady wind plus any gust), m/s
    toward north and east. flown: the clamped command being flown.
    """

    time_s: float
    north_m: float
    east_m: float
    altitude_m: float
    heading_rad: float
    airspeed_mps: float
    ground_speed_mps: float
    course_rad: float
    turn_rate_rps: float
    velocity_north_mps: float
    velocity_east_mps: float
    climb_rate_mps: float
    bank_rad: float
    angle_of_attack_rad: float
    track_rad: float
    wind_north_mps: float
    wind_east_mps: float
    flown: FlownCommand

    def __post_init__(self) -> None:
        isfinite = math.isfinite  # one expression on the hot path; names only when it fails
        if not (
            isfinite(self.time_s) and isfinite(self.north_m) and isfinite(self.east_m)
            and isfinite(self.altitude_m) and isfinite(self.heading_rad) and isfinite(self.airspeed_mps)
        ):
            for name in ("time_s", "north_m", "east_m", "altitude_m", "heading_rad", "airspeed_mps"):
                if not isfinite(getattr(self, name)):
                    raise ValueError(f"VehicleState.{name} must be finite, got {getattr(self, name)!r}")


@runtime_checkable
class Vehicle(Protocol):
    """A simulated vehicle: commanded in (airspeed, turn rate or bank, altitude), read as a state."""

    name: str
    envelope: Envelope

    @property
    def physics_dt_s(self) -> float:
        """The integration step, s; :meth:`advance` moves time in whole steps of it."""
        ...

    @property
    def state(self) -> VehicleState:
        """The current state."""
        ...

    def command(self, request: VehicleCommand) -> FlownCommand:
        """Take a new command; returns what will be flown after clamping."""
        ...

    def advance(self, duration_s: float) -> VehicleState:
        """Integrate for ``duration_s`` (rounded to whole physics steps); returns the new state."""
        ...

    def set_wind(self, north_mps: float, east_mps: float) -> None:
        """Set a steady wind (the direction the air moves toward), m/s."""
        ...

    def close(self) -> None:
        """Release resources held by the vehicle."""
        ...


def clamp_request(envelope: Envelope, request: VehicleCommand, previous: FlownCommand) -> FlownCommand:
    """Fit ``request`` into ``envelope``; a non-finite part falls back to ``previous``.

    A track-rate request goes through :meth:`Envelope.clamp`, a bank request through
    :meth:`Envelope.clamp_bank`.
    """
    if request.bank_rad is None:
        return envelope.clamp(request.airspeed_mps, request.turn_rate_rps, request.altitude_m, previous.fallback)
    return envelope.clamp_bank(request.airspeed_mps, request.bank_rad, request.altitude_m, previous.bank_fallback)


def steps_for(duration_s: float, dt_s: float) -> int:
    """Whole physics steps that cover ``duration_s`` (nearest integer, at least 0)."""
    if not math.isfinite(duration_s) or duration_s < 0:
        raise ValueError(f"duration must be a finite non-negative number of seconds, got {duration_s!r}")
    return max(0, round(duration_s / dt_s))
