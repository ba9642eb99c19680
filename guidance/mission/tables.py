"""One reader per top-level table of a mission file but [[vehicles]] (see
:mod:`guidance.mission.vehicles`). Each takes the whole parsed file, reports its problems to
the :class:`~guidance.mission.reader.Reader` and returns a typed value.

Defaults are read from the dataclass that owns them, never restated here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

from contract import DEFAULT_HOME, Clock, Gust, Home, Turbulence
from guidance.law import (
    FormationTree,
    LeaderFrame,
    LeaderProfile,
    Pose,
    Saturation,
    SaturationKind,
    Segment,
    TrackerGains,
)
from guidance.mission.reader import Reader, type_name
from guidance.mission.schema import (
    END_MODES,
    GAIN_KEYS,
    GUIDANCE_KEYS,
    GUST_KEYS,
    HOME_KEYS,
    LEADER_KEYS,
    MISSION_KEYS,
    RATE_KEYS,
    SEGMENT_KEYS,
    SITL_KEYS,
    WIND_KEYS,
    Mission,
    MissionGust,
    MissionTable,
    Rates,
    SitlSettings,
    WindSpec,
)
from guidance.motion import WindSource

#: Keys only a virtual leader takes: a flown root starts where its [[vehicles]] entry says,
#: and flies in the air mass.
VIRTUAL_ONLY_KEYS = ("north_m", "east_m", "heading_deg", "heading_rad", "altitude_m", "frame")
_FLOWN_ROOT_REASONS = {
    "frame": "only a virtual leader takes a frame: a flown root always flies in the air mass",
    "start": "only a virtual leader takes a start pose here; a flown root's start is in its [[vehicles]] entry",
}
#: Largest turbulence seed: JSBSim's ``simulation/randomseed`` is a C int.
MAX_SEED = 2**31 - 1


def field_default(cls: type, name: str) -> Any:
    """The declared default of field ``name`` of dataclass ``cls``."""
    return next(f.default for f in fields(cls) if f.name == name)


_DEFAULT_FRAME: LeaderFrame = field_default(Mission, "leader_frame")


@dataclass(frozen=True)
class LeaderTable:
    """The [leader] table: the root's name and profile (None when a segment is wrong).

    A virtual root also has its start pose, its altitude_m, m above home, and the frame
    its segments are flown in (a flown root always flies in the air mass).
    """

    name: str
    virtual: bool
    profile: LeaderProfile | None
    start: Pose | None = None
    altitude_m: float = 0.0
    frame: LeaderFrame = _DEFAULT_FRAME
    successor: str | None = None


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
    separation_m = None
    if "min_separation_m" in m:  # absent: derived from the fleet's wingspans once the fleet is read
        separation_m = r.number(m, "min_separation_m", "mission", non_negative=True)
    timeout_s = r.number(m, "parent_timeout_s", "mission", default=field_default(MissionTable, "parent_timeout_s"),
                         positive=True)
    default_end: str = field_default(MissionTable, "on_end")
    on_end = r.string(m, "on_end", "mission", default=default_end, choices=END_MODES)
    on_end = on_end if on_end in END_MODES else default_end  # a wrong value is already reported
    return MissionTable(name, duration_s, description, tolerance_m, clock, speedup, separation_m, timeout_s, on_end)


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


def read_wind(r: Reader, data: dict, duration_s: float) -> WindSpec:
    """[wind] and its [[wind.gusts]]; calm by default. north_mps, east_mps: the steady
    wind, the velocity of the air mass, m/s. ``duration_s`` is the mission's length, s (NaN
    when it is wrong): a gust must start within it. Which vehicles a gust hits is checked
    against the fleet by :func:`guidance.mission.checks.check_wind`."""
    w = r.section(data, "wind", WIND_KEYS)
    default = WindSpec()
    north_mps = r.number(w, "north_mps", "wind", default=default.north_mps)
    east_mps = r.number(w, "east_mps", "wind", default=default.east_mps)
    choices = [t.value for t in Turbulence]
    text = r.string(w, "turbulence", "wind", default=default.turbulence.value, choices=choices)
    turbulence = Turbulence(text) if text in choices else default.turbulence
    seed = r.integer(w, "seed", "wind", default=default.seed, low=0, high=MAX_SEED)
    independent = r.boolean(w, "independent_turbulence", "wind", default=default.independent_turbulence)
    return WindSpec(north_mps, east_mps, turbulence, seed, _read_gusts(r, w, duration_s), independent)


def _read_gusts(r: Reader, wind: dict, duration_s: float) -> tuple[MissionGust, ...]:
    """Every [[wind.gusts]] entry; none when any is wrong (each is reported), so that a
    gust's index stays its index in the file."""
    raw = wind.get("gusts", [])
    if not isinstance(raw, list) or not all(isinstance(x, dict) for x in raw):
        r.problem("wind.gusts", "expected [[wind.gusts]] tables")
        return ()
    gusts = [_read_gust(r, g, f"wind.gusts[{k}]", duration_s) for k, g in enumerate(raw)]
    read = tuple(g for g in gusts if g is not None)
    return read if len(read) == len(gusts) else ()


def _read_gust(r: Reader, g: dict, path: str, duration_s: float) -> MissionGust | None:
    before = len(r.problems)
    r.unknown(g, GUST_KEYS, path)
    start_s = r.number(g, "start_s", path, non_negative=True)
    length_s = r.number(g, "duration_s", path, positive=True)
    north_mps = r.number(g, "north_mps", path)
    east_mps = r.number(g, "east_mps", path)
    down_mps = r.number(g, "down_mps", path, default=field_default(Gust, "down_mps"))
    ramp_s = r.number(g, "ramp_s", path, default=field_default(Gust, "ramp_s"), positive=True)
    if math.isfinite(start_s) and math.isfinite(duration_s) and start_s >= duration_s:
        r.problem(f"{path}.start_s",
                  f"expected a start before the mission ends (mission.duration_s = {duration_s:g}), got {start_s:g}")
    if length_s > 0 and ramp_s > 0 and ramp_s > 0.5 * length_s:  # False for NaN: already reported
        if "ramp_s" in g:
            r.problem(f"{path}.ramp_s", f"expected at most half of duration_s ({0.5 * length_s:g}): "
                      f"the gust rises and falls over ramp_s each, got {ramp_s:g}")
        else:
            r.problem(f"{path}.duration_s", f"expected at least twice ramp_s (default {ramp_s:g} s): "
                      f"the gust rises and falls over ramp_s each, got {length_s:g}")
    vehicles = _read_gust_vehicles(r, g, path)
    if len(r.problems) > before:
        return None
    return MissionGust(Gust(start_s, length_s, north_mps, east_mps, down_mps, ramp_s), vehicles)


def _read_gust_vehicles(r: Reader, g: dict, path: str) -> tuple[str, ...]:
    """The names a gust hits, as written (checked against the fleet later); () for all."""
    if "vehicles" not in g:
        return ()
    raw = g["vehicles"]
    key = f"{path}.vehicles"
    if not isinstance(raw, list) or not raw or not all(isinstance(x, str) and x for x in raw):
        r.problem(key, f"expected an array of one or more vehicle names (leave the key out for every flown "
                  f"vehicle), got {raw!r}")
        return ()
    repeated = sorted({x for x in raw if raw.count(x) > 1})
    if repeated:
        r.problem(key, f"expected each name once, got {', '.join(repr(x) for x in repeated)} more than once")
    return tuple(raw)


def read_guidance(r: Reader, data: dict) -> WindSource:
    """[guidance]: where the guidance takes each aircraft's wind (default auto)."""
    g = r.section(data, "guidance", GUIDANCE_KEYS)
    default: WindSource = field_default(Mission, "wind_source")
    choices = [s.value for s in WindSource]
    text = r.string(g, "wind_source", "guidance", default=default.value, choices=choices)
    return WindSource(text) if text in choices else default


def read_home(r: Reader, data: dict) -> Home:
    """[home]; :data:`~contract.geodesy.DEFAULT_HOME` fills what is not given, and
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
    """[sitl]: the bridge's bind endpoint, extra outputs, failsafe timeout and signing key file."""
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
    key_file = None
    if "signing_key_file" in s:
        key_file = r.string(s, "signing_key_file", "sitl").strip() or None
        if key_file is None and isinstance(s["signing_key_file"], str):
            r.problem("sitl.signing_key_file", "expected the path of a signing key file, got an empty string")
    return SitlSettings(bind[0], bind[1], tuple(outputs), timeout_s, key_file)


def read_leader(r: Reader, data: dict) -> LeaderTable:
    """[leader] and its [[leader.segments]]."""
    t = r.section(data, "leader", LEADER_KEYS, required=True)
    name = r.string(t, "name", "leader")
    virtual = r.boolean(t, "virtual", "leader", default=False)
    profile = read_profile(r, t)
    successor = r.string(t, "successor", "leader", default="") or None
    if virtual and successor is not None:
        r.problem("leader.successor", "a virtual leader is never lost, so it takes no successor")
    if not virtual:
        for key in VIRTUAL_ONLY_KEYS:
            if key in t:
                r.problem(f"leader.{key}", _FLOWN_ROOT_REASONS.get(key, _FLOWN_ROOT_REASONS["start"]))
        return LeaderTable(name, virtual, profile, successor=successor)
    start = Pose(
        r.angle(t, "heading", "leader", default=0.0),
        r.number(t, "north_m", "leader", default=0.0),
        r.number(t, "east_m", "leader", default=0.0),
    )
    choices = [f.value for f in LeaderFrame]
    text = r.string(t, "frame", "leader", default=_DEFAULT_FRAME.value, choices=choices)
    frame = LeaderFrame(text) if text in choices else _DEFAULT_FRAME
    return LeaderTable(name, virtual, profile, start, r.number(t, "altitude_m", "leader", default=0.0), frame)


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


def check_successor(r: Reader, leader: LeaderTable, tree: FormationTree) -> None:
    """[leader] successor must be a direct follower of the root: the one that flies the
    root's profile from its own slot when the root is lost (docs/leader-loss.md)."""
    if leader.successor is None:
        return
    children = [m.name for m in tree.children(tree.root.name)]
    if leader.successor not in children:
        r.problem("leader.successor", f"expected the name of a vehicle whose parent is {tree.root.name!r} "
                  f"({', '.join(children) or 'none'}), got {leader.successor!r}")
