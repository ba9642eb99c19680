"""Throughput of the whole pipeline on the 3-c172p mission, against bare JSBSim.

In one run, alternating so machine noise hits all alike:
- the pipeline: `formation run`'s code path on missions/circle_c172p.toml in lockstep
  (bridge and guidance processes, full MAVLink, tlogs, truth and summary), without and
  with Rerun logging;
- bare stepping: the same three c172p, trimmed, controls fixed, no autopilot, no
  MAVLink, stepped in one process for the same simulated time.

Prints one JSON object (medians over --repeats):
- real_time_factor: simulated s per wall s of the bridge's lockstep loop (from its first
  tick, which waits for the guidance process to start, to its last);
- real_time_factor_end_to_end: the same over the whole `formation run` (process start,
  JSBSim load and trim, summary);
- overhead_ratio: bridge loop wall / bare stepping wall;
- logging_overhead: end-to-end wall with Rerun / without.

    python benchmarks/mission_throughput.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from aircraft import new_fdm, trim_quietly  # noqa: E402
from contract import FT_M  # noqa: E402
from sitl.mission import load_mission  # noqa: E402
from sitl.runs import run_mission  # noqa: E402

MISSION = ROOT / "missions" / "circle_c172p.toml"


def bare_wall_s(mission) -> float:
    """Wall time to step the mission's aircraft, bare, for its duration."""
    dt_s = 1.0 / mission.rates.physics_hz
    home_alt_m = mission.home_point.alt_m
    fdms = []
    for spec in mission.vehicles:
        fdm = new_fdm(spec.aircraft, dt_s, autopilot=False)
        fdm["ic/terrain-elevation-ft"] = home_alt_m / FT_M
        fdm["ic/h-sl-ft"] = (home_alt_m + spec.altitude_m) / FT_M
        fdm["ic/vt-fps"] = spec.airspeed_mps / FT_M
        fdm["ic/psi-true-rad"] = spec.heading_rad
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        ok, messages = trim_quietly(fdm)
        if not ok:
            raise RuntimeError(f"{spec.name} did not trim: {messages}")
        fdms.append(fdm)
    steps_per_tick = round(mission.rates.physics_hz / mission.rates.guidance_hz)
    ticks = round(mission.duration_s * mission.rates.guidance_hz)
    start = time.perf_counter()
    for _ in range(ticks):  # the bridge's order: every aircraft one guidance period per tick
        for fdm in fdms:
            run = fdm.run
            for _ in range(steps_per_tick):
                run()
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description="pipeline throughput on the 3-c172p mission")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    mission = load_mission(MISSION)
    loop_s, run_s, run_rerun_s, bare_s = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeats):
            summary = run_mission(mission, Path(tmp) / f"plain{k}", rerun=False).summary
            bridge = json.loads((Path(tmp) / f"plain{k}" / "bridge.json").read_text())
            loop_s.append(bridge["wall_time_s"])
            run_s.append(summary["wall_time_s"])
            bare_s.append(bare_wall_s(mission))
            run_rerun_s.append(run_mission(mission, Path(tmp) / f"rerun{k}", rerun=True).summary["wall_time_s"])
    loop, run, run_rerun, bare = (statistics.median(x) for x in (loop_s, run_s, run_rerun_s, bare_s))
    print(json.dumps({
        "mission": mission.name,
        "aircraft": len(mission.vehicles),
        "sim_time_s": mission.duration_s,
        "physics_hz": mission.rates.physics_hz,
        "guidance_hz": mission.rates.guidance_hz,
        "repeats": args.repeats,
        "bridge_loop_wall_s": round(loop, 3),
        "run_wall_s": round(run, 3),
        "run_with_rerun_wall_s": round(run_rerun, 3),
        "bare_stepping_wall_s": round(bare, 3),
        "real_time_factor": round(mission.duration_s / loop, 1),
        "real_time_factor_end_to_end": round(mission.duration_s / run, 1),
        "overhead_ratio": round(loop / bare, 2),
        "logging_overhead": round(run_rerun / run, 3),
    }))


if __name__ == "__main__":
    main()
