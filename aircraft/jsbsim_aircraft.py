"""A JSBSim fixed-wing aircraft behind the :class:`aircraft.vehicle.Vehicle` interface.

The aircraft is one of the models shipped with the ``jsbsim`` package (``c172p`` by
default, ``J3Cub``) or with this package (``skywalker``, a 2 kg UAV), trimmed in level
still-air flight at construction, and flown by the inner-loop autopilot of
``aircraft/systems/formation_autopilot.xml``, which runs inside JSBSim (its loops at a
half and a quarter of the physics rate). The lateral command is a track rate or, with
``VehicleCommand.bank_rad`` set, a bank-angle hold. Python only writes the command
properties when a command arrives and reads the state after each
:meth:`JSBSimAircraft.advance`. How it works and how well: docs/aircraft.md.

Positions are in the NED frame tangent to the ellipsoid at the home point
(:mod:`contract.geodesy`); altitude is above home, and home is ground level (the
terrain elevation is the home altitude). JSBSim works in feet, knots and degrees: the
conversions happen in this module only, at the property reads and writes.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from aircraft.autopilot_tuning import speed_climb_gain, tuning_for
from aircraft.jsbsim_loader import (
    STATE_PROPERTIES,
    configure_autopilot,
    cut_engine,
    engage_autopilot,
    new_fdm,
    start_cosine_gust,
    start_engines,
    trim_quietly,
    turbulence_margin_eas_mps,
    write_stall_protection,
    write_turbulence,
)
from aircraft.trim_sweep import mixture_for
from aircraft.vehicle import (
    FlownCommand,
    VehicleCommand,
    VehicleState,
    check_new_gust,
    check_turbulence_seed,
    clamp_request,
    steps_for,
)
from contract import DEFAULT_HOME, FT_M, Envelope, Gust, LocalFrame, Turbulence, coordinated_turn_rate_rps, envelope_for
from guidance.law import wrap_angle

if TYPE_CHECKING:
    from jsbsim import FGFDMExec, FGPropertyNode

MIN_TRIM_HEIGHT_M = 20.0  # JSBSim's trim fails (or crashes) with the wheels near the ground
ENGAGE_WARMUP_STEPS = 4  # steps between two runs of the slowest channel that must be current


# Written by every command: true airspeed (ft/s), track rate (rad/s), altitude above sea
# level (ft), lateral mode (0 track rate, 1 bank hold), bank angle (rad).
_COMMAND_PROPERTIES = ("ap/airspeed-cmd-fps", "ap/turn-rate-cmd-rps", "ap/altitude-cmd-ft",
                       "ap/lateral-mode", "ap/bank-angle-cmd-rad", "ap/airspeed-ramp-fps2",
                       "ap/airspeed-ramp-start-s")
TRACK_RATE_MODE = 0.0  # ap/lateral-mode values
BANK_HOLD_MODE = 1.0


class TrimError(ValueError):
    """JSBSim could not trim the aircraft in level flight at the requested condition."""


def _property_node(fdm: FGFDMExec, path: str) -> FGPropertyNode:
    node = fdm.get_property_manager().get_node(path)
    if node is None:  # the model and the autopilot's system files define every one read here
        raise RuntimeError(f"JSBSim has no property {path!r}")
    return node


def _check_start(**values: float) -> None:
    """Every start value finite, and the physics rate positive."""
    for label, value in values.items():
        if not math.isfinite(value):
            raise ValueError(f"{label} must be finite, got {value!r}")
    if not values["physics_hz"] > 0:
        raise ValueError(f"physics_hz must be positive, got {values['physics_hz']}")


class JSBSimAircraft:
    """A JSBSim aircraft flying (airspeed, turn rate or bank angle, altitude) commands.

    name: label of this vehicle. model: JSBSim model name with envelope data and an
    autopilot tuning (``c172p``, ``J3Cub``, ``skywalker``). north_m, east_m: initial position about home,
    m. heading_rad: initial heading from north toward east. airspeed_mps: initial true
    airspeed, m/s, the trim condition. altitude_m: initial altitude above home, m.
    physics_hz: JSBSim integration rate, Hz. home_lat_deg, home_lon_deg: home point,
    degrees. home_alt_m: home (and terrain) height, m. envelope: the limits commands are
    clamped to; by default the model's entry of ``contract/envelopes.toml``.

    Raises TrimError when the aircraft cannot be trimmed at the initial condition, and
    ValueError for non-finite or out-of-range arguments.
    """

    def __init__(
        self,
        name: str,
        model: str = "c172p",
        north_m: float = 0.0,
        east_m: float = 0.0,
        heading_rad: float = 0.0,
        airspeed_mps: float = 45.0,
        altitude_m: float = 300.0,
        physics_hz: float = 120.0,
        home_lat_deg: float = DEFAULT_HOME.lat_deg,
        home_lon_deg: float = DEFAULT_HOME.lon_deg,
        home_alt_m: float = DEFAULT_HOME.alt_m,
        envelope: Envelope | None = None,
    ) -> None:
        _check_start(north_m=north_m, east_m=east_m, heading_rad=heading_rad, airspeed_mps=airspeed_mps,
                     altitude_m=altitude_m, physics_hz=physics_hz)
        self.name = name
        self.model = model
        self.envelope = envelope if envelope is not None else envelope_for(model)
        self._tuning = tuning_for(model)
        self._dt_s = 1.0 / physics_hz
        self._frame = LocalFrame(home_lat_deg, home_lon_deg, home_alt_m)
        north_row, east_row, _, offset = self._frame.ecef_to_ned_affine(FT_M)
        self._ecef_ft_to_ne = (north_row, east_row, offset)
        self._steps = 0
        self._gusts: list[Gust] = []  # scheduled and not over, by start time
        self._pending: list[tuple[int, Gust]] = []  # (start step, gust) not yet started
        self._engine_failed = False
        fdm = new_fdm(model, self._dt_s)
        self._fdm: FGFDMExec | None = fdm
        # Property nodes, looked up once: a node read or write costs a fraction of a
        # lookup by name, and the state is read after every advance.
        self._state_getters: tuple[Callable[[], float], ...] = tuple(
            _property_node(fdm, name).get_double_value for name in STATE_PROPERTIES
        )
        self._command_setters: tuple[Callable[[float], bool], ...] = tuple(
            _property_node(fdm, name).set_double_value for name in _COMMAND_PROPERTIES
        )
        try:
            self._trim(north_m, east_m, heading_rad, airspeed_mps, altitude_m)
        except BaseException:
            self._fdm = None
            raise
        configure_autopilot(fdm, self._tuning, self.envelope)
        self._sigma_getter: Callable[[], float] | None = _property_node(fdm, "atmosphere/sigma").get_double_value
        self._floor_eas_mps = self._tuning.floor_stall_margin * self._tuning.stall_equivalent_airspeed_mps
        self._margin_eas_mps = 0.0  # the turbulence's margin on every stall protection
        self._flown = FlownCommand(airspeed_mps, 0.0, altitude_m)
        self._flown = self._clamp(VehicleCommand(airspeed_mps, 0.0, altitude_m), self._flown)
        self._write_command(self._flown, 0.0)
        engage_autopilot(fdm, ENGAGE_WARMUP_STEPS)
        self._state = self._read_state()

    # -- set-up ---------------------------------------------------------------------

    def _trim(self, north_m: float, east_m: float, heading_rad: float, airspeed_mps: float, altitude_m: float) -> None:
        what = f"{self.model} at {airspeed_mps:g} m/s true airspeed, {altitude_m:g} m above home"
        if altitude_m < MIN_TRIM_HEIGHT_M:
            raise TrimError(f"cannot trim {what}: below the {MIN_TRIM_HEIGHT_M:g} m minimum trim height")
        if airspeed_mps <= 0:
            raise TrimError(f"cannot trim {what}: airspeed must be positive")
        fdm = self._open_fdm()
        # Start the warm-up steps (see engage_autopilot) that far behind, so time 0 finds the
        # aircraft where it was asked to be.
        warmup_m = airspeed_mps * ENGAGE_WARMUP_STEPS * self._dt_s
        north_m -= warmup_m * math.cos(heading_rad)
        east_m -= warmup_m * math.sin(heading_rad)
        lat_rad, lon_rad, _ = self._frame.to_geodetic(north_m, east_m, altitude_m)
        home_alt_m = self._frame.home_alt_m
        fdm["ic/lat-geod-rad"] = lat_rad
        fdm["ic/long-gc-rad"] = lon_rad
        fdm["ic/terrain-elevation-ft"] = home_alt_m / FT_M
        fdm["ic/h-sl-ft"] = (home_alt_m + altitude_m) / FT_M
        fdm["ic/vt-fps"] = airspeed_mps / FT_M
        fdm["ic/gamma-rad"] = 0.0
        fdm["ic/phi-rad"] = 0.0
        fdm["ic/psi-true-rad"] = self._frame.heading_to_local(lat_rad, lon_rad, heading_rad) % (2.0 * math.pi)
        # Trim in still air: JSBSim's trim re-applies the IC wind; set_wind comes later.
        fdm["atmosphere/wind-north-fps"] = 0.0
        fdm["atmosphere/wind-east-fps"] = 0.0
        fdm["atmosphere/wind-down-fps"] = 0.0
        if not fdm.run_ic():
            raise TrimError(f"cannot trim {what}: JSBSim rejected the initial conditions")
        start_engines(fdm)
        fdm["fcs/mixture-cmd-norm"] = mixture_for(fdm["atmosphere/sigma"])
        ok, messages = trim_quietly(fdm)
        if not ok:
            detail = "; ".join(messages) if messages else "no trim solution"
            raise TrimError(f"cannot trim {what}: {detail}")

    # -- Vehicle interface ----------------------------------------------------------

    @property
    def physics_dt_s(self) -> float:
        """The JSBSim integration step, s."""
        return self._dt_s

    @property
    def state(self) -> VehicleState:
        """The state after the last :meth:`advance` (or after trim)."""
        return self._state

    def command(self, request: VehicleCommand) -> FlownCommand:
        """Clamp ``request`` into the envelope and hand it to the autopilot."""
        self._open_fdm()
        self._flown = self._clamp(request, self._flown)
        # a clamped airspeed is held where the clamp put it, not ramped on from there
        ramp = request.airspeed_rate_mps2
        self._write_command(self._flown, ramp if math.isfinite(ramp) and not self._flown.airspeed_clamped else 0.0)
        return self._flown

    def advance(self, duration_s: float) -> VehicleState:
        """Fly ``duration_s`` seconds, rounded to whole physics steps; returns the new state.

        The steps split where a scheduled gust starts, so it starts on its step."""
        fdm = self._open_fdm()
        target = self._steps + steps_for(duration_s, self._dt_s)
        run = fdm.run
        pending = self._pending
        while pending and pending[0][0] <= target:
            start_step, gust = pending.pop(0)
            for _ in range(start_step - self._steps):
                run()
            self._steps = max(self._steps, start_step)
            start_cosine_gust(fdm, gust)
        for _ in range(target - self._steps):
            run()
        self._steps = target
        self._state = self._read_state()
        return self._state

    def set_wind(self, north_mps: float, east_mps: float) -> None:
        """Steady horizontal wind, m/s: the velocity of the air mass (where it blows to)."""
        fdm = self._open_fdm()
        if not (math.isfinite(north_mps) and math.isfinite(east_mps)):
            raise ValueError(f"wind must be finite, got ({north_mps!r}, {east_mps!r})")
        fdm["atmosphere/wind-north-fps"] = north_mps / FT_M
        fdm["atmosphere/wind-east-fps"] = east_mps / FT_M
        # JSBSim turns its turbulence by the wind's azimuth, which it updates only while the
        # north component is non-zero: a stale one (pi, after a trim's round-off) would mirror
        # the turbulence of one aircraft against another's. Setting it resets it to 0 in calm air.
        fdm["atmosphere/psiw-rad"] = math.atan2(east_mps, north_mps) % (2.0 * math.pi)

    def set_turbulence(self, level: Turbulence, seed: int) -> None:
        """Fly in JSBSim's MIL-F-8785C Dryden turbulence of ``level`` (NONE switches it off).

        ``seed`` restarts its own random stream (``atmosphere/randomseed``): the same seed,
        the same turbulence bit for bit. Every stall protection rises by the tuning's
        margin of turbulence sigmas at this altitude, and gusts are flown partly with height
        (docs/aircraft.md, "Turbulence and gusts")."""
        fdm = self._open_fdm()
        level = Turbulence(level)
        write_turbulence(fdm, level, check_turbulence_seed(seed))
        margin = turbulence_margin_eas_mps(fdm, level, self._tuning)
        write_stall_protection(fdm, self._tuning, margin)
        fdm["ap/gain/speed-climb-kp"] = speed_climb_gain(self._tuning, level)
        self._floor_eas_mps += margin - self._margin_eas_mps  # the next command's floor
        self._margin_eas_mps = margin

    def schedule_gust(self, gust: Gust) -> None:
        """Blow the 1-cosine ``gust`` (JSBSim's ``atmosphere/cosine-gust``) from its start time.

        Its axes are home NED, written as the aircraft's local NED unrotated, as
        :meth:`set_wind` does: they differ by the meridians' convergence, under 2 mrad
        within 10 km of home. JSBSim runs one cosine gust at a time, so gusts on one
        aircraft must be two physics steps apart (ValueError otherwise)."""
        self._open_fdm()
        time_s = self._steps * self._dt_s
        self._gusts = [g for g in self._gusts if g.end_s + 2.0 * self._dt_s > time_s]
        check_new_gust(gust, self._gusts, time_s, 2.0 * self._dt_s)
        if gust.peak_mps == 0.0:
            return  # nothing blows (and JSBSim cannot normalise its direction)
        self._gusts.append(gust)
        self._pending.append((max(self._steps, round(gust.start_s / self._dt_s)), gust))
        self._pending.sort(key=lambda item: item[0])

    def set_engine_failed(self, failed: bool) -> None:
        """Cut the engine (True) or restore it (False), from the next physics step: the
        magnetos go off (FGPiston stops the engine, and a windmilling propeller cannot
        restart it), or an electric motor's cut-off goes on, and the autopilot flies the
        airspeed with pitch (``ap/engine-failed``); restored, the magnetos go on and the
        starter cranks a stopped propeller (a motor simply has power again)."""
        fdm = self._open_fdm()
        self._engine_failed = bool(failed)
        cut_engine(fdm, self._engine_failed)
        fdm["ap/engine-failed"] = 1.0 if self._engine_failed else 0.0
        self._state = dataclasses.replace(self._state, engine_failed=self._engine_failed)

    def close(self) -> None:
        """Release the JSBSim instance; the vehicle cannot fly afterwards."""
        self._state_getters = self._command_setters = ()
        self._sigma_getter = None
        self._fdm = None

    # -- extras ---------------------------------------------------------------------

    @property
    def height_above_ground_m(self) -> float:
        """Height of the aircraft's reference point above the terrain, m (≈ 0 after a crash)."""
        return self._open_fdm()["position/h-agl-ft"] * FT_M

    @property
    def latitude_deg(self) -> float:
        """Geodetic latitude, degrees."""
        return self._open_fdm()["position/lat-geod-deg"]

    @property
    def longitude_deg(self) -> float:
        """Longitude, degrees."""
        return self._open_fdm()["position/long-gc-deg"]

    @property
    def altitude_msl_m(self) -> float:
        """Height above sea level, m."""
        return self._open_fdm()["position/h-sl-ft"] * FT_M

    @property
    def frame(self) -> LocalFrame:
        """The local NED frame about home that positions are given in."""
        return self._frame

    # -- internals ------------------------------------------------------------------

    def _open_fdm(self) -> FGFDMExec:
        if self._fdm is None:
            raise RuntimeError(f"aircraft {self.name!r} is closed")
        return self._fdm

    def _clamp(self, request: VehicleCommand, previous: FlownCommand) -> FlownCommand:
        flown = clamp_request(self.envelope, request, previous)
        # The stall speed is an equivalent airspeed: in thin air the true airspeed floor
        # rises above the envelope's minimum (from about 1300 m above a 500 m home for
        # the c172p). The autopilot enforces the floor; the flown command says so.
        sigma = self._sigma_getter
        assert sigma is not None  # dropped only by close(), and command() checks the aircraft is open
        floor_mps = self._floor_eas_mps / math.sqrt(sigma())
        if flown.airspeed_mps < floor_mps:
            if flown.bank_rad is not None:  # the bank holds; its turn rate is the floor speed's
                turn_rps = coordinated_turn_rate_rps(flown.bank_rad, floor_mps)
                return dataclasses.replace(flown, airspeed_mps=floor_mps, airspeed_clamped=True, turn_rate_rps=turn_rps)
            max_turn_rps = self.envelope.max_turn_rate_rps(floor_mps)
            turn_rps = min(max(flown.turn_rate_rps, -max_turn_rps), max_turn_rps)
            flown = dataclasses.replace(
                flown,
                airspeed_mps=floor_mps,
                airspeed_clamped=True,
                turn_rate_rps=turn_rps,
                turn_rate_clamped=flown.turn_rate_clamped or turn_rps != flown.turn_rate_rps,
            )
        return flown

    def _write_command(self, flown: FlownCommand, airspeed_rate_mps2: float) -> None:
        set_airspeed, set_turn_rate, set_altitude, set_mode, set_bank, set_ramp, set_ramp_start = self._command_setters
        set_airspeed(flown.airspeed_mps / FT_M)
        set_ramp(airspeed_rate_mps2 / FT_M)
        set_ramp_start(self._open_fdm().get_sim_time())
        # In bank-hold mode the loop ignores the turn rate (the bank's coordinated equivalent).
        set_turn_rate(flown.turn_rate_rps)
        set_altitude((self._frame.home_alt_m + flown.altitude_m) / FT_M)
        if flown.bank_rad is None:
            set_mode(TRACK_RATE_MODE)
        else:
            set_bank(flown.bank_rad)
            set_mode(BANK_HOLD_MODE)

    def _read_state(self) -> VehicleState:
        (x_ft, y_ft, z_ft, vx_fps, vy_fps, vz_fps, lat_rad, lon_rad, psi_rad, h_sl_ft,
         vtrue_fps, track_rate_rps, h_dot_fps, phi_rad, alpha_rad, air_n_fps, air_e_fps, total_n_fps,
         total_e_fps, total_d_fps, turb_n_fps, turb_e_fps, turb_d_fps, throttle) = [g() for g in self._state_getters]
        # ECEF feet to home NED metres (rotation rows pre-scaled by FT_M, see __init__).
        (n0, n1, n2), (e0, e1, e2), offset = self._ecef_ft_to_ne
        north_m = n0 * x_ft + n1 * y_ft + n2 * z_ft - offset[0]
        east_m = e0 * x_ft + e1 * y_ft + e2 * z_ft - offset[1]
        vn_mps = n0 * vx_fps + n1 * vy_fps + n2 * vz_fps
        ve_mps = e0 * vx_fps + e1 * vy_fps + e2 * vz_fps
        # Positional, in VehicleState's field order: a third cheaper than keywords, and
        # this runs after every advance.
        return VehicleState(
            self._steps * self._dt_s,  # time_s
            north_m,
            east_m,
            h_sl_ft * FT_M - self._frame.home_alt_m,  # altitude_m
            wrap_angle(self._frame.heading_from_local(lat_rad, lon_rad, psi_rad)),  # heading_rad
            vtrue_fps * FT_M,  # airspeed_mps
            math.hypot(vn_mps, ve_mps),  # ground_speed_mps
            math.atan2(ve_mps, vn_mps),  # course_rad
            track_rate_rps,  # turn_rate_rps
            vn_mps,
            ve_mps,
            h_dot_fps * FT_M,  # climb_rate_mps
            phi_rad,  # bank_rad
            alpha_rad,  # angle_of_attack_rad
            # JSBSim's north is the aircraft's; the wind is taken as given in home axes (set_wind)
            wrap_angle(self._frame.heading_from_local(lat_rad, lon_rad, math.atan2(air_e_fps, air_n_fps))),  # track_rad
            (total_n_fps - turb_n_fps) * FT_M,  # wind_north_mps
            (total_e_fps - turb_e_fps) * FT_M,  # wind_east_mps
            self._flown,
            turb_n_fps * FT_M,  # turbulence_north_mps
            turb_e_fps * FT_M,  # turbulence_east_mps
            (total_d_fps - turb_d_fps) * FT_M,  # wind_down_mps
            throttle,  # throttle_norm
            self._engine_failed,
        )
