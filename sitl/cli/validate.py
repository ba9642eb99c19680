"""``formation validate MISSION``: check a mission file without flying it, and print what
its law guarantees (each vehicle's commanded airspeeds and steady turn rate)."""

from __future__ import annotations

import argparse
import math

from contract import Turbulence
from guidance.mission import Mission, separation_text
from sitl.mission import load_mission


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``formation validate``."""
    parser.add_argument("mission", help="mission TOML file")


def wind_line(mission: Mission) -> str:
    """The mission's wind in one line: steady speed and the direction it blows from, deg."""
    wind = mission.wind
    steady = "calm"
    if wind.speed_mps > 0:
        from_deg = math.degrees(math.atan2(-wind.east_mps, -wind.north_mps)) % 360.0
        steady = f"{wind.speed_mps:.1f} m/s from {from_deg:03.0f} deg"
    seed = f" (seed {wind.seed})" if wind.turbulence is not Turbulence.NONE else ""
    gusts = len(wind.gusts)
    return f"wind {steady}, turbulence {wind.turbulence.value}{seed}, {gusts} gust{'' if gusts == 1 else 's'}"


def run(args: argparse.Namespace) -> int:
    """Load ``args.mission`` (MissionError on a problem) and print its guarantees."""
    mission = load_mission(args.mission)
    bounds = mission.airspeed_bounds()
    print(f"{mission.path}: ok: {mission.name}, {len(mission.vehicles)} flown vehicles, "
          f"{mission.classification.kind.value} ({mission.classification.reason})")
    print(f"  {wind_line(mission)}")
    if mission.virtual_root is not None:
        print(f"  leader {mission.tree.root.name}: virtual, frame {mission.leader_frame.value}")
    flown = {v.name for v in mission.vehicles}
    for name in mission.tree.names:
        b = bounds[name]
        system = f"system {mission.system_id(name):<3}" if name in flown else "virtual   "
        print(f"  {name:<10} {system} commanded airspeed {b.command_min_mps:7.2f} .. {b.command_max_mps:7.2f} m/s"
              f"   steady turn <= {b.turn_rate_max_rps:.4f} rad/s")
    print(f"  {separation_text(mission.formation, [v.name for v in mission.vehicles], mission.min_separation_m)}")
    return 0
