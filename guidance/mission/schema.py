"""What a mission file holds once read and checked: the dataclasses, their defaults, and
the keys each TOML table accepts.

    [mission]   name, description, duration_s, tolerance_m, clock ("lockstep" | "realtime"), speedup,
                min_separation_m (default: the fleet's largest wingspan, docs/formations.md),
                parent_timeout_s (silence after which an aircraft is lost, docs/leader-loss.md),
                on_end ("loiter" | "rtl" | "guided": the mode the guidance leaves every aircraft in
                when the mission ends or the guidance stops; docs/mavlink.md)
    [rates]     physics_hz, guidance_hz, telemetry_hz (default: guidance_hz)
    [gains]     k1_mps, k2_rps, saturation ("radial" | "tanh" | "algebraic"), length_scale_m, hold_speed_mps
    [guidance]  wind_source ("auto" | "message" | "estimate" | "none" | "gusts": where the guidance
                takes each aircraft's wind; ``formation run --wind-source`` overrides it)
    [wind]      north_mps, east_mps, turbulence ("none" | "light" | "moderate" | "severe"), seed,
                independent_turbulence (bool);
                [[wind.gusts]] start_s, duration_s, north_mps, east_mps, down_mps, ramp_s,
                vehicles (names; default every flown vehicle)
    [home]      lat_deg, lon_deg, alt_m
    [sitl]      bind ("127.0.0.1:14560"), outputs (["127.0.0.1:14550"]), failsafe_timeout_s,
                signing_key_file (a MAVLink signing key file, relative to the mission file;
                docs/security.md)
    [leader]    name, virtual (bool), successor (a flown root's follower that takes its place when it
                is lost; default its first child, docs/leader-loss.md); a virtual root's north_m,
                east_m, heading_deg, altitude_m and
                frame ("ground" | "air": its segments flown over the ground or in the air mass);
                [[leader.segments]] duration_s, airspeed_mps, turn_rate_rps | turn_rate_dps, ramp_s
    [[vehicles]] name, aircraft ("c172p" | "J3Cub" | "unicycle"), parent, offset_m = [forward, right],
                north_m, east_m, heading_deg | heading_rad, altitude_m, airspeed_mps,
                mode ("LOITER" | "GUIDED" | "CIRCLE" | "RTL", the ArduPlane flight mode the
                aircraft starts in, airborne; default LOITER about its start point),
                origin_m = [north, east] (its autopilot's EKF origin and home, m from [home];
                default [0, 0]) or origin_lat_deg and origin_lon_deg (both; not with origin_m),
                at [home]'s altitude (flat terrain);
                unicycles may add min_airspeed_mps, max_airspeed_mps
    [link]      loss (0..1), latency_s, jitter_s (s, >= 0), seed; [link.uplink] and [link.downlink]
                (loss, latency_s, jitter_s of one direction); [link.vehicles.NAME] (the same keys and
                its own uplink/downlink), for flown vehicles (:mod:`guidance.mission.links`)
    [[faults]]  vehicle, kind ("link_lost" | "telemetry_lost" | "commands_lost" | "mode_change" |
                "engine_out"), start_s, end_s (optional: to the end), mode ("RTL" | "LOITER",
                mode_change only; default RTL)

Every default lives in one dataclass: the home point in :class:`contract.geodesy.Home`,
the clock in :class:`sitl.bridge.clock.Clock`, the hold speed in
:class:`guidance.law.tracker.TrackerGains`, the rest here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from contract import DEFAULT_HOME, Clock, EkfOrigin, Envelope, Fault, Gust, Home, LinkModel, LocalFrame, Turbulence
from contract.wire import GUIDED_TIMEOUT_S
from guidance.law import (
    AirspeedBounds,
    Classification,
    FormationSpec,
    FormationTree,
    LeaderFrame,
    Pose,
    airspeed_bounds,
)
from guidance.motion import WindSource

#: [mission] parent_timeout_s's default, s: telemetry silence after which an aircraft is
#: lost (docs/leader-loss.md).
PARENT_TIMEOUT_S = 2.0

#: [mission] on_end's values, and the default: the ArduPlane mode every aircraft is left in
#: when the mission ends or the guidance stops ("guided" leaves it in GUIDED, circling its
#: last guided point once its roll target lapses; docs/mavlink.md).
END_MODES = ("loiter", "rtl", "guided")
DEFAULT_ON_END = "loiter"

UNICYCLE = "unicycle"
#: The ArduPlane flight modes an aircraft may start in (the bridge flies these).
START_MODES = ("LOITER", "GUIDED", "CIRCLE", "RTL")
DEFAULT_START_MODE = "LOITER"

TOP_KEYS = {"mission", "rates", "gains", "guidance", "wind", "home", "sitl", "leader", "vehicles", "link", "faults"}
MISSION_KEYS = {
    "name", "description", "duration_s", "tolerance_m", "clock", "speedup", "min_separation_m", "parent_timeout_s",
    "on_end",
}
RATE_KEYS = {"physics_hz", "guidance_hz", "telemetry_hz"}
GAIN_KEYS = {"k1_mps", "k2_rps", "saturation", "length_scale_m", "hold_speed_mps"}
GUIDANCE_KEYS = {"wind_source"}
WIND_KEYS = {"north_mps", "east_mps", "turbulence", "seed", "independent_turbulence", "gusts"}
GUST_KEYS = {"start_s", "duration_s", "north_mps", "east_mps", "down_mps", "ramp_s", "vehicles"}
HOME_KEYS = {"lat_deg", "lon_deg", "alt_m"}
LINK_DIRECTION_KEYS = {"loss", "latency_s", "jitter_s"}
LINK_VEHICLE_KEYS = LINK_DIRECTION_KEYS | {"uplink", "downlink"}
LINK_KEYS = LINK_VEHICLE_KEYS | {"seed", "vehicles"}
FAULT_KEYS = {"vehicle", "kind", "start_s", "end_s", "mode"}
SITL_KEYS = {"bind", "outputs", "failsafe_timeout_s", "signing_key_file"}
LEADER_KEYS = {
    "name", "virtual", "successor", "segments", "north_m", "east_m", "heading_deg", "heading_rad", "altitude_m",
    "frame",
}
SEGMENT_KEYS = {"duration_s", "airspeed_mps", "turn_rate_rps", "turn_rate_dps", "ramp_s"}
VEHICLE_KEYS = {
    "name", "aircraft", "parent", "offset_m", "north_m", "east_m", "heading_deg", "heading_rad",
    "altitude_m", "airspeed_mps", "min_airspeed_mps", "max_airspeed_mps", "mode", "origin_m", "origin_lat_deg",
    "origin_lon_deg",
}
#: Farthest an aircraft's EKF origin may be from [home], m: LOCAL_POSITION_NED's float32
#: metres keep 4 mm there (docs/arduplane-sitl.md).
MAX_ORIGIN_DISTANCE_M = 50_000.0


class MissionError(ValueError):
    """A mission file that cannot be flown. ``problems`` holds (key path, message) pairs."""

    def __init__(self, path: str, problems: list[tuple[str, str]]) -> None:
        self.path = path
        self.problems = problems
        lines = [f"{path}: {key}: {why}" if key else f"{path}: {why}" for key, why in problems]
        super().__init__("\n".join(lines))


@dataclass(frozen=True)
class VehicleSpec:
    """One flown vehicle: its aircraft model (or ``unicycle``), start and envelope.

    north_m, east_m, altitude_m: start position, m (altitude above home); heading_rad:
    start heading; airspeed_mps: start airspeed. mode: the ArduPlane flight mode it
    starts in (one of :data:`START_MODES`). origin_ne_m: its autopilot's EKF origin (and
    home), m north and east of the mission's home, unless origin_deg gives it as (latitude,
    longitude), deg; either at the mission home's altitude (flat terrain).
    """

    name: str
    aircraft: str
    north_m: float
    east_m: float
    heading_rad: float
    altitude_m: float
    airspeed_mps: float
    envelope: Envelope
    mode: str = DEFAULT_START_MODE
    origin_ne_m: tuple[float, float] = (0.0, 0.0)
    origin_deg: tuple[float, float] | None = None


@dataclass(frozen=True)
class Rates:
    """physics_hz: vehicle integration; guidance_hz: setpoints; telemetry_hz: pose messages."""

    physics_hz: float = 120.0
    guidance_hz: float = 20.0
    telemetry_hz: float = 20.0


@dataclass(frozen=True)
class SitlSettings:
    """Where the bridge listens and sends, and its failsafe timeout, s. signing_key_file:
    the MAVLink signing key file as written (relative to the mission file), None for none."""

    bind_host: str = "127.0.0.1"
    bind_port: int = 14560
    outputs: tuple[tuple[str, int], ...] = ()
    failsafe_timeout_s: float = GUIDED_TIMEOUT_S
    signing_key_file: str | None = None


@dataclass(frozen=True)
class MissionGust:
    """A [[wind.gusts]] entry: the gust and the flown vehicles it hits (all when empty)."""

    gust: Gust
    vehicles: tuple[str, ...] = ()

    def hits(self, name: str) -> bool:
        """Whether the gust hits vehicle ``name``."""
        return not self.vehicles or name in self.vehicles


@dataclass(frozen=True)
class WindSpec:
    """The [wind] table: the steady wind (north_mps, east_mps, the velocity of the air
    mass, m/s), the turbulence level, the seed the turbulence is drawn from, whether each
    aircraft flies its own independent turbulence (``independent_turbulence``; by default
    the formation flies through one turbulent air mass: every aircraft draws the same
    sequence, as aircraft tens of metres apart are deep inside the turbulence's scale
    length, 533 m above 2000 ft), and the discrete gusts."""

    north_mps: float = 0.0
    east_mps: float = 0.0
    turbulence: Turbulence = Turbulence.NONE
    seed: int = 1
    gusts: tuple[MissionGust, ...] = ()
    independent_turbulence: bool = False

    @property
    def ne_mps(self) -> tuple[float, float]:
        """The steady wind as (north, east), m/s."""
        return self.north_mps, self.east_mps

    @property
    def speed_mps(self) -> float:
        """The steady wind's speed, m/s."""
        return math.hypot(self.north_mps, self.east_mps)


@dataclass(frozen=True)
class MissionTable:
    """The [mission] table: name, description, run length duration_s, s, the tracking
    tolerance_m, m, the bridge's clock and its real-time speedup (dimensionless), the
    closest two flown vehicles may come, min_separation_m, m (None: the fleet's largest
    wingspan, :func:`guidance.mission.checks.default_min_separation_m`), and parent_timeout_s,
    s: telemetry silence after which an aircraft is lost (:mod:`guidance.guide.liveness` says why 2 s),
    and on_end, one of :data:`END_MODES`: the mode every aircraft is left in at the end."""

    name: str
    duration_s: float
    description: str = ""
    tolerance_m: float = 5.0
    clock: Clock = Clock.LOCKSTEP
    speedup: float = 1.0
    min_separation_m: float | None = None
    parent_timeout_s: float = PARENT_TIMEOUT_S
    on_end: str = DEFAULT_ON_END


@dataclass(frozen=True)
class Mission:
    """A loaded, validated mission.

    home_point is the origin of the local frame; ``home`` gives it as (lat_deg, lon_deg, alt_m).
    link: every aircraft's radio ([link]); faults: the [[faults]] injected.
    min_separation_m: the closest two flown vehicles may come at any time, m (0: no limit).
    parent_timeout_s: see :class:`MissionTable`. successor: who takes a lost flown root's
    place (None: its first child in file order; :mod:`guidance.law.reparent`). wind_source: where
    the guidance takes each aircraft's wind ([guidance]; docs/formations.md). on_end: the
    mode every aircraft is left in at the end (one of :data:`END_MODES`; see :attr:`end_mode`).
    """

    path: str
    name: str
    duration_s: float
    tolerance_m: float
    clock: Clock
    speedup: float
    rates: Rates
    formation: FormationSpec
    vehicles: tuple[VehicleSpec, ...]  # flown vehicles; index i is MAVLink system i + 1
    virtual_root: Pose | None
    wind: WindSpec
    sitl: SitlSettings
    classification: Classification
    home_point: Home = DEFAULT_HOME
    description: str = ""
    leader_frame: LeaderFrame = LeaderFrame.GROUND
    min_separation_m: float = 0.0
    extras: dict[str, Any] = field(default_factory=dict)
    link: LinkModel = field(default_factory=LinkModel)
    faults: tuple[Fault, ...] = ()
    parent_timeout_s: float = PARENT_TIMEOUT_S
    successor: str | None = None
    wind_source: WindSource = WindSource.AUTO
    on_end: str = DEFAULT_ON_END

    @property
    def end_mode(self) -> str | None:
        """The ArduPlane mode name every aircraft is switched to at the end ("LOITER", "RTL"),
        None when ``on_end`` is "guided" (left in GUIDED: nothing is sent)."""
        return None if self.on_end == "guided" else self.on_end.upper()

    @property
    def wind_ne_mps(self) -> tuple[float, float]:
        """The steady wind as (north, east), m/s."""
        return self.wind.ne_mps

    @property
    def ground_root(self) -> bool:
        """Whether the root is a virtual leader flown over the ground (frame "ground")."""
        return self.virtual_root is not None and self.leader_frame is LeaderFrame.GROUND

    def airspeed_bounds(self) -> dict[str, AirspeedBounds]:
        """Every vehicle's guaranteed airspeeds in the mission's steady wind, m/s
        (:func:`guidance.law.formation.airspeed_bounds`, docs/paper.md §4)."""
        f = self.formation
        return airspeed_bounds(f.tree, f.profile, f.gains, self.wind.speed_mps, self.ground_root)

    @property
    def home(self) -> tuple[float, float, float]:
        """Home as (latitude deg, longitude deg, height above the ellipsoid m)."""
        return self.home_point.lat_deg, self.home_point.lon_deg, self.home_point.alt_m

    @property
    def tree(self) -> FormationTree:
        """The formation tree."""
        return self.formation.tree

    def vehicle(self, name: str) -> VehicleSpec:
        """The flown vehicle called ``name``."""
        return next(v for v in self.vehicles if v.name == name)

    def ekf_origin(self, name: str) -> EkfOrigin:
        """The EKF origin (and home) of flown vehicle ``name``'s autopilot, as GPS_GLOBAL_ORIGIN
        carries it, at the mission home's altitude (flat terrain)."""
        spec = self.vehicle(name)
        if spec.origin_deg is not None:
            lat_deg, lon_deg = spec.origin_deg
        else:
            frame = LocalFrame(*self.home)
            lat_rad, lon_rad, _ = frame.to_geodetic(*spec.origin_ne_m, 0.0)
            lat_deg, lon_deg = math.degrees(lat_rad), math.degrees(lon_rad)
        return EkfOrigin.at(lat_deg, lon_deg, self.home_point.alt_m)

    def system_id(self, name: str) -> int:
        """MAVLink system id of flown vehicle ``name``."""
        return [v.name for v in self.vehicles].index(name) + 1
