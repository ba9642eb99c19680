"""Mission files: the schema (every key and its default), a typed TOML reader that reports
every problem at once with the file, the key and what was expected, one reader per table,
the formation checks (a tree, no singular task, airspeeds inside each envelope in the
mission's wind, separation) and loading. A loaded :class:`Mission` is validated data.
Imports :mod:`guidance.law`, :mod:`guidance.motion` and :mod:`contract`; never the simulator.
"""

from guidance.mission.checks import closest_slots, default_min_separation_m, separation_text, slot_poses
from guidance.mission.links import with_command_line
from guidance.mission.load import load_mission, parse_mission
from guidance.mission.reader import Reader, type_name
from guidance.mission.schema import (
    END_MODES,
    FAULT_KEYS,
    LINK_KEYS,
    PARENT_TIMEOUT_S,
    UNICYCLE,
    Mission,
    MissionError,
    MissionGust,
    Rates,
    SitlSettings,
    VehicleSpec,
    WindSpec,
)
from guidance.mission.tables import MAX_SEED, LeaderTable

__all__ = [
    "END_MODES",
    "FAULT_KEYS",
    "LINK_KEYS",
    "MAX_SEED",
    "PARENT_TIMEOUT_S",
    "UNICYCLE",
    "LeaderTable",
    "Mission",
    "MissionError",
    "MissionGust",
    "Rates",
    "Reader",
    "SitlSettings",
    "VehicleSpec",
    "WindSpec",
    "closest_slots",
    "default_min_separation_m",
    "load_mission",
    "parse_mission",
    "separation_text",
    "slot_poses",
    "type_name",
    "with_command_line",
]
