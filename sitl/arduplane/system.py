"""One hosted MAVLink system: its vehicle and ArduPlane (:class:`~sitl.arduplane.autopilot.Autopilot`),
its parameters, encoders, telemetry streams, tlog and pending texts."""

from __future__ import annotations

import math
from typing import Protocol

from aircraft import Vehicle, VehicleCommand, VehicleState
from contract import EkfOrigin, FlownCommand, Home
from contract.wire import Mode, encoder, mavlink, system_id_of
from sitl.arduplane.autopilot import Autopilot
from sitl.arduplane.parameters import Parameters, arduplane_parameters
from sitl.arduplane.streams import TelemetrySchedule
from sitl.arduplane.telemetry import TelemetryEncoder, body_rates
from sitl.records import TlogWriter, tlog_timestamp_us


class HostSettings(Protocol):
    """What a hosted system needs of the bridge's configuration
    (:class:`sitl.bridge.config.BridgeConfig` has it all)."""

    @property
    def guidance_hz(self) -> float: ...
    @property
    def home(self) -> Home: ...
    @property
    def start_unix_s(self) -> float: ...
    @property
    def tick_s(self) -> float: ...
    @property
    def failsafe_timeout_s(self) -> float: ...
    def origin_of(self, index: int) -> EkfOrigin: ...


class HostedSystem:
    """Vehicle ``index`` as MAVLink system index + 1, starting in ``mode``.

    state: the vehicle's latest state; rates: its body rates there. request: the last
    command given to the vehicle (before clamping); flown: what it flies of it.
    """

    def __init__(
        self, index: int, vehicle: Vehicle, config: HostSettings, rates_hz: dict[str, float], mode: Mode
    ) -> None:
        self.index = index
        self.system_id = system_id_of(index)
        self.vehicle = vehicle
        self.name = vehicle.name
        self.mav = encoder(self.system_id)
        self.schedule = TelemetrySchedule(config.guidance_hz, rates_hz)
        home = config.home
        # home_*: the mission's home, the frame of the vehicle's state and of every command's
        # position; the autopilot's own home is its EKF origin (telemetry.origin)
        self.home_lat_deg, self.home_lon_deg, self.home_alt_m = home.lat_deg, home.lon_deg, home.alt_m
        origin = config.origin_of(index)
        self.telemetry = TelemetryEncoder(
            self.mav, (home.lat_deg, home.lon_deg, home.alt_m), tlog_timestamp_us(config.start_unix_s, 0.0), origin
        )
        self.tlog: TlogWriter | None = None
        self.pending: list[mavlink.MAVLink_message] = []
        self.state: VehicleState = vehicle.state
        self.rates = body_rates(None, self.state, config.tick_s)
        self.flown: FlownCommand = self.state.flown
        self.request = VehicleCommand(self.flown.airspeed_mps, self.flown.turn_rate_rps, self.flown.altitude_m)
        self.params = Parameters(arduplane_parameters(
            self.system_id, vehicle.envelope, self.flown.airspeed_mps, config.failsafe_timeout_s
        ))
        north_m, east_m, _ = self.telemetry.frame.from_geodetic(
            math.radians(origin.lat_deg), math.radians(origin.lon_deg), origin.alt_m)
        self.autopilot = Autopilot(self.params, self.state, mode, home_ne_m=(north_m, east_m))

    @property
    def mode(self) -> Mode:
        return self.autopilot.mode

    def fly(self, time_s: float, tick_s: float) -> FlownCommand:
        """Give the vehicle this tick's command from its autopilot; returns what it flies of it."""
        self.request = self.autopilot.update(time_s, tick_s, self.state)
        self.flown = self.vehicle.command(self.request)
        return self.flown

    def advance(self, tick_s: float) -> VehicleState:
        """Fly one tick; the new state and its body rates."""
        previous = self.state
        self.state = self.vehicle.advance(tick_s)
        self.rates = body_rates(previous, self.state, tick_s)
        return self.state

    def packets(self, names: list[str], time_s: float) -> list[bytes]:
        """The packets of streams ``names`` now."""
        return self.telemetry.packets(names, time_s, self.state, self.autopilot, self.rates)


def clamp_text(request: VehicleCommand, flown: FlownCommand) -> str:
    """A short description of what a clamp changed (fits a STATUSTEXT when one part changed)."""
    parts = []
    if flown.airspeed_clamped:
        parts.append(f"airspeed {request.airspeed_mps:.1f}->{flown.airspeed_mps:.1f} m/s")
    if flown.bank_clamped and request.bank_rad is not None and flown.bank_rad is not None:
        parts.append(f"bank {request.bank_rad:.3f}->{flown.bank_rad:.3f} rad")
    if flown.turn_rate_clamped:
        parts.append(f"turn {request.turn_rate_rps:.3f}->{flown.turn_rate_rps:.3f} rad/s")
    if flown.altitude_clamped:
        parts.append(f"alt {request.altitude_m:.0f}->{flown.altitude_m:.0f} m")
    if flown.rejected_non_finite:
        parts.append("non-finite part replaced")
    return "clamp " + ", ".join(parts)
