"""Mission files: TOML describing vehicles, the formation tree, the root's profile,
gains, rates, wind and clock (the keys: :mod:`guidance.mission.schema`). Loading checks
everything and reports every problem at once, each with the file, the key path and what
was expected.

The schema's names stay importable from here.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from contract import Fault, LinkModel
from guidance.law import Classification, FormationSpec, LeaderFrame
from guidance.mission.checks import (
    AirspeedFloor,
    WindCase,
    build_tree,
    check_formation,
    check_origins,
    check_separation,
    check_turbulence_floor,
    check_wind,
    default_min_separation_m,
)
from guidance.mission.links import check_faults, check_link, read_faults, read_link
from guidance.mission.reader import Reader
from guidance.mission.schema import (
    TOP_KEYS,
    UNICYCLE,
    Mission,
    MissionError,
    MissionTable,
    Rates,
    SitlSettings,
    VehicleSpec,
    WindSpec,
)
from guidance.mission.tables import (
    LeaderTable,
    check_successor,
    read_gains,
    read_guidance,
    read_home,
    read_leader,
    read_mission_table,
    read_rates,
    read_sitl,
    read_wind,
)
from guidance.mission.vehicles import VehicleTables, read_vehicles

__all__ = [
    "UNICYCLE", "Mission", "MissionError", "MissionTable", "Rates", "SitlSettings", "VehicleSpec",
    "load_mission", "parse_mission",
]


def load_mission(path: str | Path, turbulence_floor_mps: AirspeedFloor | None = None) -> Mission:
    """Load and validate a mission file; raises MissionError listing every problem. With
    ``turbulence_floor_mps`` (the simulator's autopilot), a turbulent mission is checked
    against it too."""
    path = Path(path)
    shown = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise MissionError(shown, [("", f"cannot read the file: {err.strerror or err}")]) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise MissionError(shown, [("", f"not valid TOML: {err}")]) from None
    return parse_mission(data, shown, turbulence_floor_mps)


def _check_air_and_link(r: Reader, header: MissionTable, wind: WindSpec, fleet: VehicleTables, leader: LeaderTable,
                        link: LinkModel, faults: tuple[Fault, ...]) -> None:
    """The wind against the fleet, and the link and faults against its flown vehicles."""
    check_wind(r, wind, fleet, leader.name if leader.virtual else None)
    flown = [v.name for v in fleet.specs]
    check_link(r, link, flown)
    check_faults(r, faults, flown, header.duration_s)


def _check_formation(r: Reader, formation: FormationSpec, fleet: VehicleTables, wind: WindSpec, case: WindCase,
                     home_alt_m: float, turbulence_floor_mps: AirspeedFloor | None) -> Classification | None:
    """The formation's class once it flies in every envelope (and, given the simulator's
    ``turbulence_floor_mps``, above its autopilot's floor in turbulence); None if it cannot."""
    classification = check_formation(r, formation, fleet, case)
    if classification is not None and turbulence_floor_mps is not None:
        check_turbulence_floor(r, formation, fleet, wind, case, home_alt_m, turbulence_floor_mps)
    return classification


def parse_mission(data: dict, path: str = "<mission>", turbulence_floor_mps: AirspeedFloor | None = None) -> Mission:
    """Validate a mission already parsed from TOML; ``path`` names it in messages;
    ``turbulence_floor_mps`` as for :func:`load_mission`."""
    r = Reader()
    r.unknown(data, TOP_KEYS, "")
    header = read_mission_table(r, data, default_name=Path(path).stem)
    rates = read_rates(r, data)
    gains = read_gains(r, data)
    wind_source = read_guidance(r, data)
    wind = read_wind(r, data, header.duration_s)
    home = read_home(r, data)
    sitl = read_sitl(r, data)
    leader = read_leader(r, data)
    fleet = read_vehicles(r, data, leader)
    link, faults = read_link(r, data), read_faults(r, data)
    check_origins(r, fleet, home)
    tree = build_tree(r, fleet) if fleet.names_ok else None  # a name fault would garble every tree message
    if tree is not None:
        check_successor(r, leader, tree)
    if fleet.names_ok:
        _check_air_and_link(r, header, wind, fleet, leader, link, faults)
    ground_root = leader.virtual and leader.frame is LeaderFrame.GROUND
    wind_mps = wind.speed_mps if math.isfinite(wind.speed_mps) else 0.0  # a wrong wind is already reported

    formation: FormationSpec | None = None
    classification: Classification | None = None
    if tree is not None and leader.profile is not None and gains is not None:
        formation = FormationSpec(tree, leader.profile, gains, fleet.altitudes_m)
        classification = _check_formation(r, formation, fleet, wind, WindCase(wind_mps, ground_root), home.alt_m,
                                          turbulence_floor_mps)
    separation_m = default_min_separation_m(fleet.specs) if header.min_separation_m is None else header.min_separation_m
    # NaN: a wrong value, already reported
    if formation is not None and classification is not None and math.isfinite(separation_m):
        check_separation(r, formation, fleet, separation_m)
    if r.problems or formation is None or classification is None:
        raise MissionError(path, r.problems)
    return Mission(
        path=path,
        name=header.name,
        duration_s=header.duration_s,
        tolerance_m=header.tolerance_m,
        clock=header.clock,
        speedup=header.speedup,
        rates=rates,
        formation=formation,
        vehicles=tuple(sorted(fleet.specs, key=lambda v: v.name != leader.name)),  # a flown root is system 1
        virtual_root=leader.start,
        wind=wind,
        sitl=sitl,
        classification=classification,
        home_point=home,
        description=header.description,
        leader_frame=leader.frame,
        link=link,
        faults=faults,
        min_separation_m=separation_m,
        parent_timeout_s=header.parent_timeout_s,
        successor=leader.successor,
        wind_source=wind_source,
        on_end=header.on_end,
    )
