"""What the transport costs: the default mission (missions/circle_c172p.toml, 300 s, three
JSBSim c172p, lockstep) flown over MAVLink on loopback UDP (`formation run`: two processes,
signed) and in process (:func:`sitl.runs.in_process.run_mission_in_process`: one process,
datagrams through memory), unsigned and signed.

In one run, alternating so machine noise hits all alike, for each way: the wall time of
the whole run, and its CPU time: this process's (``time.process_time``, every thread) plus
its children's (``resource.getrusage(RUSAGE_CHILDREN)``, the two processes of a UDP run).
CPU / wall is how many cores the run keeps busy. Prints one JSON object: the medians over
--repeats, and the ratios of the in-process medians to the UDP ones.

    python benchmarks/transport_cost.py [--repeats 3] [--duration-s 300]
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from guidance.mission import Mission  # noqa: E402
from sitl.mission import load_mission  # noqa: E402
from sitl.runs import (  # noqa: E402
    run_mission,
    run_mission_in_process,
    write_fresh_key,
)

MISSION = ROOT / "missions" / "circle_c172p.toml"


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def measured(fly: Callable[[Path], object], out: Path) -> tuple[float, float]:
    """(wall s, CPU s of this process and its children) of one ``fly(out)``."""
    wall, cpu, children = time.perf_counter(), time.process_time(), _children_cpu_s()
    fly(out)
    return time.perf_counter() - wall, time.process_time() - cpu + _children_cpu_s() - children


def ways(mission: Mission, tmp: Path) -> dict[str, Callable[[Path], object]]:
    """Each way of flying ``mission``, as a call with the run folder."""
    key = write_fresh_key(tmp / "signing.key")
    return {
        "udp": lambda out: run_mission(mission, out, rerun=False),
        "in_process": lambda out: run_mission_in_process(mission, out),
        "in_process_signed": lambda out: run_mission_in_process(mission, out, signing_key_file=key),
    }


def short_copy(tmp: Path, duration_s: float) -> Path:
    """The default mission file, flying ``duration_s`` (its leader's one segment too)."""
    text = MISSION.read_text().replace("duration_s = 300.0", f"duration_s = {duration_s}")
    path = tmp / "circle_c172p.toml"
    path.write_text(text)
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description="wall and CPU time of a run over UDP and in process")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--duration-s", type=float, default=300.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        mission = load_mission(short_copy(tmp, args.duration_s) if args.duration_s != 300.0 else MISSION)
        runs = ways(mission, tmp)
        walls: dict[str, list[float]] = {name: [] for name in runs}
        cpus: dict[str, list[float]] = {name: [] for name in runs}
        for k in range(args.repeats):
            for name, fly in runs.items():
                wall_s, cpu_s = measured(fly, tmp / f"{name}{k}")
                walls[name].append(wall_s)
                cpus[name].append(cpu_s)
    result: dict[str, object] = {"mission": mission.name, "sim_s": mission.duration_s, "repeats": args.repeats}
    for name in runs:
        wall, cpu = statistics.median(walls[name]), statistics.median(cpus[name])
        result[name] = {"wall_s": round(wall, 3), "cpu_s": round(cpu, 3), "cores_busy": round(cpu / wall, 2),
                        "walls_s": [round(w, 3) for w in walls[name]], "cpus_s": [round(c, 3) for c in cpus[name]]}
    udp = result["udp"]
    assert isinstance(udp, dict)
    for name in ("in_process", "in_process_signed"):
        mine = result[name]
        assert isinstance(mine, dict)
        result[f"{name}_over_udp"] = {"wall": round(mine["wall_s"] / udp["wall_s"], 3),
                                      "cpu": round(mine["cpu_s"] / udp["cpu_s"], 3)}
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
