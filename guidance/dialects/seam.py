"""The output-dialect seam: what the guidance needs from an autopilot family, and which
family an aircraft belongs to.

The session (:mod:`guidance.guide.autopilot`) and the per-tick policy
(:mod:`guidance.guide.commands`) are the same for every autopilot; what differs is named
here: the parameters that give the roll and airspeed limits, the mode that takes
external commands and how to ask for it, how to ask for the streams, and the messages
that carry a bank angle, an airspeed and an altitude. ArduPlane's answers are in
:mod:`guidance.dialects.arduplane`; a PX4 fixed-wing offboard dialect would be one more module
implementing :class:`OutputDialect`, registered in :func:`guidance.dialects.registry.dialect_for`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from contract.wire import mavlink


@dataclass(frozen=True)
class Target:
    """The MAVLink address of one aircraft's autopilot."""

    system: int
    component: int


@dataclass(frozen=True)
class Packet:
    """Bytes to send, and the command id whose COMMAND_ACK answers them (None: no ACK)."""

    data: bytes
    acked_command: int | None = None


@dataclass(frozen=True)
class ParameterQuery:
    """One quantity read from parameters: ``names`` in order of preference, each with the
    factor that turns its value into SI (e.g. centidegrees -> rad)."""

    quantity: str
    names: tuple[tuple[str, float], ...]


@dataclass(frozen=True)
class Limits:
    """What the guidance keeps its commands within. roll_limit_rad: rad; airspeed_min_mps,
    airspeed_max_mps: the airspeed range the autopilot accepts a change to, m/s."""

    roll_limit_rad: float
    airspeed_min_mps: float
    airspeed_max_mps: float

    def __post_init__(self) -> None:
        if not (self.roll_limit_rad > 0.0 and 0.0 <= self.airspeed_min_mps <= self.airspeed_max_mps):
            raise ValueError(f"limits need a positive roll limit and min <= max airspeed, got {self}")


@dataclass(frozen=True)
class Setpoint:
    """One aircraft's output for one tick: bank_rad always; airspeed_mps and altitude_m
    only on the ticks the policy sends them (None otherwise). Altitude is above home, m.
    airspeed_accel_mps2: the acceleration the autopilot slews its airspeed target toward
    airspeed_mps at, m/s^2; 0 for at once."""

    bank_rad: float
    airspeed_mps: float | None = None
    altitude_m: float | None = None
    airspeed_accel_mps2: float = 0.0


class OutputDialect(Protocol):
    """What one autopilot family needs said, and how."""

    name: str
    commanded_mode: str  # the name of the mode that takes the guidance's commands
    airspeed_command: int  # the MAV_CMD whose COMMAND_ACK answers an airspeed setpoint
    altitude_command: int  # the same for an altitude
    parameters: tuple[ParameterQuery, ...]

    def refuses(self, heartbeat: Any) -> str | None:
        """Why an aircraft with this HEARTBEAT cannot be flown (None: it can)."""

    def is_commandable(self, custom_mode: int) -> bool:
        """Whether the aircraft takes the guidance's commands in ``custom_mode``."""

    def mode_name(self, custom_mode: int) -> str:
        """The mode's name, for reports."""

    def mode_number(self, name: str) -> int:
        """The custom_mode of the mode called ``name`` (ValueError for none)."""

    def set_mode(self, mav: mavlink.MAVLink, target: Target, custom_mode: int, attempt: int) -> list[Packet]:
        """Ask for mode ``custom_mode`` (``attempt`` counts from 0); its COMMAND_ACK answers it."""

    def set_mode_fallback(self, mav: mavlink.MAVLink, target: Target, custom_mode: int) -> list[Packet]:
        """Ask for it the other way (no COMMAND_ACK: the HEARTBEAT shows it), when the first
        way is not supported."""

    def engage(self, mav: mavlink.MAVLink, target: Target, attempt: int) -> list[Packet]:
        """Ask for the commandable mode (``attempt`` counts from 0)."""

    def engage_fallback(self, mav: mavlink.MAVLink, target: Target) -> list[Packet]:
        """Ask for it the other way, when the first way is not supported."""

    def request_streams(self, mav: mavlink.MAVLink, target: Target, rates_hz: Mapping[int, float]) -> list[Packet]:
        """Ask for each message id of ``rates_hz`` at that rate."""

    def request_streams_fallback(
        self, mav: mavlink.MAVLink, target: Target, rates_hz: Mapping[int, float]
    ) -> list[Packet]:
        """The same for firmware that refused the first way."""

    def read_parameter(self, mav: mavlink.MAVLink, target: Target, name: str) -> Packet:
        """Ask for one parameter's value."""

    def request_origin(self, mav: mavlink.MAVLink, target: Target) -> list[Packet]:
        """Ask for the autopilot's EKF origin (GPS_GLOBAL_ORIGIN), which its LOCAL_POSITION_NED is about."""

    def sendable_altitude(self, altitude_m: float) -> bool:
        """Whether an altitude command of ``altitude_m`` (above home) would be accepted."""

    def tick(self, mav: mavlink.MAVLink, target: Target, time_boot_ms: int, setpoint: Setpoint) -> list[Packet]:
        """The messages that fly ``setpoint``."""
