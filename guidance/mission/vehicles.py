"""The [[vehicles]] tables: each flown vehicle's aircraft, start, envelope and place in
the formation tree."""

from __future__ import annotations

import math
from dataclasses import dataclass

from contract import UNBOUNDED_UNICYCLE, Envelope, envelope_for, known_aircraft
from guidance.law import Member, Offset
from guidance.mission.reader import Reader, type_name
from guidance.mission.schema import (
    DEFAULT_START_MODE,
    MAX_ORIGIN_DISTANCE_M,
    START_MODES,
    UNICYCLE,
    VEHICLE_KEYS,
    VehicleSpec,
)
from guidance.mission.tables import LeaderTable

DEFAULT_AIRCRAFT = "c172p"


@dataclass(frozen=True)
class VehicleTables:
    """What [[vehicles]] says, one entry per table in file order.

    specs: the flown vehicles. members: the formation tree's members, a virtual root
    first. altitudes_m: altitude command per member, m above home. index_of: the index
    in [[vehicles]] of the first vehicle of each name. names_ok: every name was read
    and none repeats, so the tree can be checked.
    """

    specs: tuple[VehicleSpec, ...]
    members: tuple[Member, ...]
    altitudes_m: dict[str, float]
    index_of: dict[str, int]
    names_ok: bool

    def key(self, name: str, key: str) -> str:
        """Key path of ``key`` in the [[vehicles]] entry called ``name`` ("vehicles" if none)."""
        index = self.index_of.get(name)
        return "vehicles" if index is None else f"vehicles[{index}].{key}"


def read_vehicles(r: Reader, data: dict, leader: LeaderTable) -> VehicleTables:
    """Every [[vehicles]] entry; ``leader`` says which one is the root, if any is."""
    raw = data.get("vehicles")
    if raw is None:
        r.problem("vehicles", "missing key (expected one or more [[vehicles]] tables)")
        return VehicleTables((), (), {}, {}, True)
    if not isinstance(raw, list) or not raw or not all(isinstance(x, dict) for x in raw):
        r.problem("vehicles", "expected one or more [[vehicles]] tables")
        return VehicleTables((), (), {}, {}, True)
    specs: list[VehicleSpec] = []
    members: list[Member] = [Member(leader.name)] if leader.virtual else []
    altitudes_m: dict[str, float] = {}
    index_of: dict[str, int] = {}
    names_ok = True
    models = known_aircraft()
    for k, table in enumerate(raw):
        path = f"vehicles[{k}]"
        r.unknown(table, VEHICLE_KEYS, path)
        before = len(r.problems)
        name = r.string(table, "name", path)
        repeated = bool(name) and name in index_of
        if repeated:
            r.problem(f"{path}.name", f"{name!r} is already used by vehicles[{index_of[name]}]: "
                      "no name may be used by more than one vehicle")
        elif leader.virtual and name == leader.name:
            r.problem(f"{path}.name", f"{name!r} is the virtual leader's name; a flown vehicle needs another")
        names_ok = names_ok and len(r.problems) == before
        index_of.setdefault(name, k)
        spec, member = _read_vehicle(r, table, path, name, _is_root(table, name, leader, repeated), models)
        specs.append(spec)
        members.append(member)
        altitudes_m[name] = spec.altitude_m
    if leader.virtual:
        altitudes_m[leader.name] = leader.altitude_m
    elif leader.name and leader.name not in index_of:
        r.problem("leader.name", f"no vehicle is called {leader.name!r} "
                  "(set leader.virtual = true for a leader flown by no aircraft)")
    return VehicleTables(tuple(specs), tuple(members), altitudes_m, index_of, names_ok)


def _is_root(table: dict, name: str, leader: LeaderTable, repeated: bool) -> bool:
    if repeated:  # which role a repeated name meant is unknown: hold it only to what it gives
        return "parent" not in table and "offset_m" not in table
    return name == leader.name and not leader.virtual


def _read_vehicle(
    r: Reader, table: dict, path: str, name: str, is_root: bool, models: tuple[str, ...]
) -> tuple[VehicleSpec, Member]:
    aircraft = r.string(table, "aircraft", path, default=DEFAULT_AIRCRAFT)
    if aircraft != UNICYCLE and aircraft not in models:
        known = ", ".join((*models, UNICYCLE))
        r.problem(f"{path}.aircraft", f"unknown aircraft {aircraft!r} (expected one of: {known})")
    member = _read_link(r, table, path, name, is_root)
    airspeed_mps = r.number(table, "airspeed_mps", path, positive=True)
    altitude_m = r.number(table, "altitude_m", path, default=0.0 if aircraft == UNICYCLE else None)
    heading_rad = r.angle(table, "heading", path, default=0.0)
    north_m = r.number(table, "north_m", path, default=0.0)
    east_m = r.number(table, "east_m", path, default=0.0)
    envelope = _read_envelope(r, table, path, aircraft, models)
    mode = r.string(table, "mode", path, default=DEFAULT_START_MODE, choices=START_MODES)
    origin_ne_m, origin_deg = _read_origin(r, table, path)
    spec = VehicleSpec(name, aircraft, north_m, east_m, heading_rad, altitude_m, airspeed_mps, envelope,
                       mode if mode in START_MODES else DEFAULT_START_MODE, origin_ne_m, origin_deg)
    return spec, member


def _read_origin(r: Reader, table: dict, path: str) -> tuple[tuple[float, float], tuple[float, float] | None]:
    """origin_m = [north, east], or origin_lat_deg with origin_lon_deg: (north, east) m and
    (lat, lon) deg or None; the home point itself when neither is given."""
    by_degrees = [key for key in ("origin_lat_deg", "origin_lon_deg") if key in table]
    if "origin_m" in table:
        if by_degrees:
            r.problem(f"{path}.origin_m", f"give origin_m or origin_lat_deg and origin_lon_deg, not both "
                      f"(got origin_m and {' and '.join(by_degrees)})")
            return (0.0, 0.0), None
        pair = r.pair(table, "origin_m", path, shape="[north_m, east_m]")
        if pair is not None and math.hypot(*pair) > MAX_ORIGIN_DISTANCE_M:
            r.problem(f"{path}.origin_m", f"expected an EKF origin within {MAX_ORIGIN_DISTANCE_M / 1000:g} km "
                      f"of [home], got {math.hypot(*pair) / 1000:.1f} km away")
            return (0.0, 0.0), None
        return pair or (0.0, 0.0), None
    if not by_degrees:
        return (0.0, 0.0), None
    if len(by_degrees) == 1:
        other = "origin_lon_deg" if by_degrees[0] == "origin_lat_deg" else "origin_lat_deg"
        r.problem(f"{path}.{other}", f"missing key (expected a number: {by_degrees[0]} needs {other} too)")
        return (0.0, 0.0), None
    before = len(r.problems)
    lat_deg = r.number(table, "origin_lat_deg", path)
    lon_deg = r.number(table, "origin_lon_deg", path)
    if len(r.problems) > before:
        return (0.0, 0.0), None
    if not -89.0 <= lat_deg <= 89.0:
        r.problem(f"{path}.origin_lat_deg", f"expected a latitude in [-89, 89], got {lat_deg:g}")
        return (0.0, 0.0), None
    if not -180.0 <= lon_deg <= 180.0:
        r.problem(f"{path}.origin_lon_deg", f"expected a longitude in [-180, 180], got {lon_deg:g}")
        return (0.0, 0.0), None
    return (0.0, 0.0), (lat_deg, lon_deg)


def _read_link(r: Reader, table: dict, path: str, name: str, is_root: bool) -> Member:
    """The vehicle's parent and offset: none for the root, both for a follower."""
    parent = table.get("parent")
    if parent is not None and not isinstance(parent, str):
        r.problem(f"{path}.parent", f"expected a vehicle name, got {type_name(parent)}")
        parent = None
    if is_root:
        if parent is not None:
            r.problem(f"{path}.parent", f"{name!r} is the leader (leader.name), so it has no parent")
        if "offset_m" in table:
            r.problem(f"{path}.offset_m", "the leader takes no offset")
        return Member(name)
    if parent is None:
        r.problem(f"{path}.parent", "missing key (expected the name of this follower's parent)")
    pair = r.pair(table, "offset_m", path)
    return Member(name, parent, Offset(*pair) if pair else None)


def _read_envelope(r: Reader, table: dict, path: str, aircraft: str, models: tuple[str, ...]) -> Envelope:
    """An aircraft's envelope from contract/envelopes.toml; a unicycle's from its own limits."""
    if aircraft != UNICYCLE:
        for key in ("min_airspeed_mps", "max_airspeed_mps"):
            if key in table:
                r.problem(f"{path}.{key}",
                          "only unicycles take airspeed limits here; aircraft use contract/envelopes.toml")
        return envelope_for(aircraft) if aircraft in models else UNBOUNDED_UNICYCLE
    before = len(r.problems)
    lo_mps = r.number(table, "min_airspeed_mps", path, default=UNBOUNDED_UNICYCLE.min_airspeed_mps, non_negative=True)
    hi_mps = r.number(table, "max_airspeed_mps", path, default=UNBOUNDED_UNICYCLE.max_airspeed_mps, positive=True)
    if not (math.isfinite(lo_mps) and math.isfinite(hi_mps)):
        return UNBOUNDED_UNICYCLE
    if lo_mps >= hi_mps:
        r.problem(f"{path}.max_airspeed_mps", f"expected more than min_airspeed_mps ({lo_mps:g}), got {hi_mps:g}")
        return UNBOUNDED_UNICYCLE
    if len(r.problems) > before:  # a negative floor: reported, and no envelope can hold it
        return UNBOUNDED_UNICYCLE
    return Envelope(0.0, lo_mps, hi_mps)
