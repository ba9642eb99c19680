"""The vehicle interface every simulated aircraft implements.

A vehicle accepts an (airspeed, turn rate or bank angle, altitude) command and exposes a planar
state in SI units, positions in local NED metres about a home point, heading measured
from north toward east (a positive turn rate is a right turn). The ideal unicycle and
the JSBSim fixed-wing aircraft both implement :class:`Vehicle`, and one contract test
(``tests/unit/aircraft/test_vehicle_contract.py``) runs against each.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from contract import Envelope, FlownCommand, Gust, Turbulence

# Envelope and FlownCommand belong to the interface: a vehicle holds one and returns the other.
__all__ = [
    "Envelope", "FlownCommand", "Gust", "Turbulence", "Vehicle", "VehicleCommand", "VehicleState",
    "check_new_gust", "check_turbulence_seed", "clamp_request", "steps_for",
]

MAX_SEED = (1 << 31) - 1  # JSBSim's atmosphere/randomseed is a C int


@dataclass(frozen=True)
class VehicleCommand:
    """What guidance asks a vehicle to fly.

    Values are raw requests: they may be out of the envelope or not finite, and the
    vehicle clamps them (see :meth:`Envelope.clamp`), never flies them as given.

    airspeed_mps: true airspeed, m/s. turn_rate_rps: air-relative track rate, rad/s,
    positive to the right. altitude_m: altitude above the home point, m. bank_rad: when
    set, the lateral command is a bank-angle hold, rad, right wing down positive, and
    ``turn_rate_rps`` is ignored (pass 0.0); None for a track-rate command.
    airspeed_rate_mps2: the rate, m/s^2, at which the airspeed command moves on from
    ``airspeed_mps`` until the next command (an autopilot slewing its target, as ArduPlane
    does for GUIDED_CHANGE_SPEED's acceleration); 0 holds it. A loop that feeds an
    acceleration forward takes it from here instead of differentiating a staircase.
    """

    airspeed_mps: float
    turn_rate_rps: float
    altitude_m: float
    bank_rad: float | None = None
    airspeed_rate_mps2: float = 0.0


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
    turbulence_north_mps, turbulence_east_mps: the turbulence part of the wind at the
    aircraft, m/s (the air moves at wind + turbulence; 0 without turbulence).
    wind_down_mps: the vertical part of the wind without turbulence (a gust's), m/s,
    down positive. throttle_norm: the inner loop's throttle demand, 0..1 (0 for a
    vehicle without one). engine_failed: the engine is failed (no thrust; the vehicle
    glides).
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
    turbulence_north_mps: float = 0.0
    turbulence_east_mps: float = 0.0
    wind_down_mps: float = 0.0
    throttle_norm: float = 0.0
    engine_failed: bool = False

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

    def set_turbulence(self, level: Turbulence, seed: int) -> None:
        """Fly in turbulence of ``level`` (NONE: none), drawn from random stream ``seed``:
        the same seed repeats the same turbulence bit for bit."""
        ...

    def schedule_gust(self, gust: Gust) -> None:
        """Blow ``gust`` (home NED axes) at its start time; raises ValueError when it starts
        before the vehicle's time or overlaps a gust already scheduled."""
        ...

    def set_engine_failed(self, failed: bool) -> None:
        """Fail the engine (True: no thrust, the vehicle glides at its commanded airspeed,
        sinking) or restore it (False: it climbs back to its commanded altitude)."""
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


def check_turbulence_seed(seed: int) -> int:
    """``seed`` when it is a usable random seed (an int in [0, 2^31 - 1]), else ValueError."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise ValueError(f"turbulence seed must be an integer in [0, {MAX_SEED}], got {seed!r}")
    return seed


def check_new_gust(gust: Gust, scheduled: list[Gust], time_s: float, gap_s: float) -> None:
    """Raise ValueError when ``gust`` starts before ``time_s`` or comes within ``gap_s`` of
    one of ``scheduled`` (one gust at a time, as JSBSim's cosine gust)."""
    if not isinstance(gust, Gust):
        raise ValueError(f"expected a Gust, got {gust!r}")
    if gust.start_s < time_s - 1e-9:
        raise ValueError(f"gust starting at {gust.start_s:g} s is in the past (vehicle time {time_s:g} s)")
    for other in scheduled:
        if gust.overlaps(other, gap_s):
            raise ValueError(
                f"gust at {gust.start_s:g}-{gust.end_s:g} s overlaps the gust at {other.start_s:g}-{other.end_s:g} s "
                f"on the same vehicle (one gust at a time, at least {gap_s:g} s apart)"
            )


def steps_for(duration_s: float, dt_s: float) -> int:
    """Whole physics steps that cover ``duration_s`` (nearest integer, at least 0)."""
    if not math.isfinite(duration_s) or duration_s < 0:
        raise ValueError(f"duration must be a finite non-negative number of seconds, got {duration_s!r}")
    return max(0, round(duration_s / dt_s))
