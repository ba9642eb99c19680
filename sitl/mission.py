"""Mission files as the simulator reads them: the guidance's loader
(:mod:`guidance.mission`) with the one check only the simulator can make, its autopilot's
airspeed floor in turbulence (:func:`aircraft.autopilot_tuning.turbulence_floor_mps`).
Every ``sitl`` command that flies or validates a mission loads it here."""

from __future__ import annotations

from pathlib import Path

from aircraft import turbulence_floor_mps
from guidance.mission import Mission
from guidance.mission import load_mission as load_guided_mission
from guidance.mission import parse_mission as parse_guided_mission


def load_mission(path: str | Path) -> Mission:
    """Load and validate a mission file for the simulator; MissionError lists every problem."""
    return load_guided_mission(path, turbulence_floor_mps)


def parse_mission(data: dict, path: str = "<mission>") -> Mission:
    """Validate a mission already parsed from TOML for the simulator; ``path`` names it."""
    return parse_guided_mission(data, path, turbulence_floor_mps)
