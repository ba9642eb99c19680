"""Mission runs: ``formation run`` (bridge and guidance as two processes over loopback
MAVLink) and the same run in one process in lockstep, the parts both build (the bridge's
configuration and observers, the vehicles of a mission), progress, and the summary with its
checks (stall, crash, contact, convergence, separation, recovery after each fault).
"""

from sitl.runs.assembly import bridge_config, bridge_observers, link_and_faults
from sitl.runs.fleet import apply_air, build_vehicles, turbulence_seed
from sitl.runs.in_process import run_mission_in_process
from sitl.runs.orchestrate import (
    GUIDANCE_PORT_NAME,
    KEY_NAME,
    MISSION_COPY,
    RRD_NAME,
    RunError,
    logging_overhead,
    run_mission,
    write_fresh_key,
)
from sitl.runs.progress import ProgressBar, ProgressFile, bar, format_progress, read_progress
from sitl.runs.recovery import faults_from_events
from sitl.runs.separation import closest_approach
from sitl.runs.summary import CRASH_HEIGHT_M, WindSummary, summarize
from sitl.runs.table import table

__all__ = [
    "CRASH_HEIGHT_M",
    "GUIDANCE_PORT_NAME",
    "KEY_NAME",
    "MISSION_COPY",
    "RRD_NAME",
    "ProgressBar",
    "ProgressFile",
    "RunError",
    "WindSummary",
    "apply_air",
    "bar",
    "bridge_config",
    "bridge_observers",
    "build_vehicles",
    "closest_approach",
    "faults_from_events",
    "format_progress",
    "link_and_faults",
    "logging_overhead",
    "read_progress",
    "run_mission",
    "run_mission_in_process",
    "summarize",
    "table",
    "turbulence_seed",
    "write_fresh_key",
]
