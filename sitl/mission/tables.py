"""One reader per top-level table of a mission file but [[vehicles]] (see
:mod:`sitl.mission.vehicles`). Each takes the whole parsed file, reports its problems to
the :class:`~sitl.mission.reader.Reader` and returns a typed value.

Defaults are read from the dataclass that owns them, never restated here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

from aircraft.local_frame import DEFAULT_HOME, Home
from guidance.profile import LeaderProfile, Segment
from guidance.saturation import Saturation, SaturationKind
from guidance.se2 import Pose
from guidance.tracker import TrackerGains
from sitl.bridge.clock import Clock
from sitl.mission.reader import Reader, type_name
from sitl.mission.schema import (
    GAIN_KEYS,
    HOME_KEYS,
    LEADER_KEYS,
    MISSION_KEYS,
    RATE_KEYS,
    SEGMENT_KEYS,
    SITL_KEYS,
    WIND_KEYS,
    MissionTable,
    Rates,
    SitlSettings,
    WindSpec,
)

#: Keys only a virtual leader takes: a flown root starts where its [[vehicles]] entry says.
VIRTUAL_START_KEYS = ("north_m", "east_m", "heading_deg", "heading_rad", "altitude_m")


def field_default(cls: type, name: str) -> Any:
    """The declared default of field ``name`` of dataclass ``cls``."""
    return next(f.default for f in fields(cls) if f.name == name)


@dataclass(frozen=True)
class LeaderTable:
    """The [leader] table: the root's name and profile (None when a segment is wrong).

    A virtual root also has its start pose and its altitude_m, m above home.
    """

    name: str
    virtual: bool
    profile: LeaderProfile | None
    start: Pose | None = None
    altitude_m: float = 0.0


def read_mission_table(r: Reader, data: dict, default_name: str) -> MissionTable:
    """[mission]; the name defaults to ``default_name`` (the file's stem)."""
    m = r.section(data, "mission", MISSION_KEYS, required=True)
    name = r.string(m, "name", "mission", default=default_name)
    description = r.string(m, "description", "mission", default=field_default(MissionTable, "description"))
    duration_s = r.number(m, "duration_s", "mission", positive=True)
    tolerance_m = r.number(
        m, "tolerance_m", "mission", default=field_default(MissionTable, "tolerance_m"), positive=True
    )
    default_clock: Clock = field_default(MissionTable, "clock")
    choices = [c.value for c in Clock]
    clock_text = r.string(m, "clock", "mission", default=default_clock.value, choices=choices)
    clock = Clock(clock_text) if clock_text in choices else default_clock
    speedup = r.number(m, "speedup", "mission", default=field_default(MissionTable, "speedup"), positive=True)
    return MissionTable(name, duration_s, description, tolerance_m, clock, speedup)


def read_rates(r: Reader, data: dict) -> Rates:
    """[rates]; telemetry defaults to the guidance rate, and each rate divides the one above."""
    t = r.section(data, "rates", RATE_KEYS)
    default = Rates()
    physics_hz = r.number(t, "physics_hz", "rates", default=default.physics_hz, positive=True)
    guidance_hz = r.number(t, "guidance_hz", "rates", default=default.guidance_hz, positive=True)
    telemetry_default = guidance_hz if math.isfinite(guidance_hz) and guidance_hz > 0 else default.telemetry_hz
    telemetry_hz = r.number(t, "telemetry_hz", "rates", default=telemetry_default, positive=True)
    rates = Rates(physics_hz, guidance_hz, telemetry_hz)
    _check_rate_ratios(r, rates)
    return rates


def _check_rate_ratios(r: Reader, rates: Rates) -> None:
    if not all(math.isfinite(x) and x > 0 for x in (rates.physics_hz, rates.guidance_hz, rates.telemetry_hz)):
        return
    ratio = rates.physics_hz / rates.guidance_hz
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        r.problem("rates.guidance_hz",
                  f"expected a whole fraction of physics_hz ({rates.physics_hz:g}), got {rates.guidance_hz:g}")
    ratio = rates.guidance_hz / rates.telemetry_hz
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        r.problem("rates.telemetry_hz",
                  f"expected a whole fraction of guidance_hz ({rates.guidance_hz:g}), got {rates.telemetry_hz:g}")


def read_gains(r: Reader, data: dict) -> TrackerGains | None:
    """[gains]; None when any gain is wrong (each is reported)."""
    g = r.section(data, "gains", GAIN_KEYS, required=True)
    default_kind: SaturationKind = field_default(Saturation, "kind")
    kind = r.string(g, "saturation", "gains", default=default_kind.value, choices=[k.value for k in SaturationKind])
    scale_m = r.number(g, "length_scale_m", "gains", default=field_default(Saturation, "scale"), positive=True)
    k1_mps = r.number(g, "k1_mps", "gains", positive=True)
    k2_rps = r.number(g, "k2_rps", "gains", positive=True)
    hold_mps = r.number(
        g, "hold_speed_mps", "gains", default=field_default(TrackerGains, "hold_speed_mps"), positive=True
    )
    try:
        return TrackerGains(k1_mps, k2_rps, Saturation(SaturationKind(kind), scale_m), hold_speed_mps=hold_mps)
    except ValueError:
        return None  # each bad gain is already listed


def read_wind(r: Reader, data: dict) -> WindSpec:
    """[wind]; calm by default."""
    w = r.section(data, "wind", WIND_KEYS)
    return WindSpec(r.number(w, "north_mps", "wind", default=0.0), r.number(w, "east_mps", "wind", default=0.0))


def read_home(r: Reader, data: dict) -> Home:
    """[home]; :data:`~aircraft.local_frame.DEFAULT_HOME` fills what is not given, and
    stands in when something is wrong (the mission is refused then anyway)."""
    h = r.section(data, "home", HOME_KEYS)
    before = len(r.problems)
    lat_deg = r.number(h, "lat_deg", "home", default=DEFAULT_HOME.lat_deg)
    lon_deg = r.number(h, "lon_deg", "home", default=DEFAULT_HOME.lon_deg)
    alt_m = r.number(h, "alt_m", "home", default=DEFAULT_HOME.alt_m)
    if not -89.0 <= lat_deg <= 89.0:  # the local frame degenerates at the poles
        r.problem("home.lat_deg", f"expected a latitude in [-89, 89], got {lat_deg:g}")
    if math.isfinite(lon_deg) and not -180.0 <= lon_deg <= 180.0:
        r.problem("home.lon_deg", f"expected a longitude in [-180, 180], got {lon_deg:g}")
    if len(r.problems) > before:
        return DEFAULT_HOME
    return Home(lat_deg, lon_deg, alt_m)


def read_sitl(r: Reader, data: dict) -> SitlSettings:
    """[sitl]: the bridge's bind endpoint, extra outputs and failsafe timeout."""
    s = r.section(data, "sitl", SITL_KEYS)
    default = SitlSettings()
    bind = (default.bind_host, default.bind_port)
    if "bind" in s:
        bind = r.endpoint(s["bind"], "sitl.bind") or bind
    outputs_raw = s.get("outputs", list(default.outputs))
    outputs = []
    if not isinstance(outputs_raw, list):
        r.problem("sitl.outputs", f"expected an array of 'HOST:PORT' strings, got {type_name(outputs_raw)}")
    else:
        for k, item in enumerate(outputs_raw):
            endpoint = r.endpoint(item, f"sitl.outputs[{k}]")
            if endpoint:
                outputs.append(endpoint)
    timeout_s = r.number(s, "failsafe_timeout_s", "sitl", default=default.failsafe_timeout_s, positive=True)
    return SitlSettings(bind[0], bind[1], tuple(outputs), timeout_s)


def read_leader(r: Reader, data: dict) -> LeaderTable:
    """[leader] and its [[leader.segments]]."""
    t = r.section(data, "leader", LEADER_KEYS, required=True)
    name = r.string(t, "name", "leader")
    virtual = r.boolean(t, "virtual", "leader", default=False)
    profile = read_profile(r, t)
    if not virtual:
        for key in VIRTUAL_START_KEYS:
            if key in t:
                r.problem(f"leader.{key}", "only a virtual leader takes a start pose here; "
                          "a flown root's start is in its [[vehicles]] entry")
        return LeaderTable(name, virtual, profile)
    start = Pose(
        r.angle(t, "heading", "leader", default=0.0),
        r.number(t, "north_m", "leader", default=0.0),
        r.number(t, "east_m", "leader", default=0.0),
    )
    return LeaderTable(name, virtual, profile, start, r.number(t, "altitude_m", "leader", default=0.0))


def read_profile(r: Reader, leader: dict) -> LeaderProfile | None:
    """The root's profile from [[leader.segments]]; None when any segment is wrong."""
    raw = leader.get("segments")
    if raw is None:
        r.problem("leader.segments",
                  "missing key (expected [[leader.segments]] with duration_s, airspeed_mps, turn_rate_rps)")
        return None
    if not isinstance(raw, list) or not raw or not all(isinstance(x, dict) for x in raw):
        r.problem("leader.segments", "expected one or more [[leader.segments]] tables")
        return None
    segments = [_read_segment(r, seg, k) for k, seg in enumerate(raw)]
    read = [s for s in segments if s is not None]
    return LeaderProfile(tuple(read)) if len(read) == len(segments) else None


def _read_segment(r: Reader, seg: dict, k: int) -> Segment | None:
    path = f"leader.segments[{k}]"
    before = len(r.problems)
    r.unknown(seg, SEGMENT_KEYS, path)
    duration_s = r.number(seg, "duration_s", path, positive=True)
    airspeed_mps = r.number(seg, "airspeed_mps", path, positive=True)
    if "turn_rate_rps" in seg and "turn_rate_dps" in seg:
        r.problem(f"{path}.turn_rate_rps", "give turn_rate_rps or turn_rate_dps, not both")
    if "turn_rate_dps" in seg:
        turn_rate_rps = math.radians(r.number(seg, "turn_rate_dps", path))
    else:
        turn_rate_rps = r.number(seg, "turn_rate_rps", path, default=0.0)
    ramp_s = r.number(seg, "ramp_s", path, default=0.0, non_negative=True)
    if k == 0 and ramp_s > 0:
        r.problem(f"{path}.ramp_s", "expected 0: the first segment has nothing to ramp from")
    elif math.isfinite(ramp_s) and math.isfinite(duration_s) and ramp_s > duration_s:
        r.problem(f"{path}.ramp_s", f"expected at most duration_s ({duration_s:g}), got {ramp_s:g}")
    if len(r.problems) > before:
        return None
    return Segment(duration_s, airspeed_mps, turn_rate_rps, ramp_s)
