"""Time to re-converge after a parent loss and after its return, per follower, on
missions/strict_tree_c172p.toml (docs/leader-loss.md): a ground station switches one
aircraft to RTL and back to GUIDED; each follower's distance to its slot (against the
parent it flies at each tick, with the composed offset) is measured from the truth.

    PYTHONPATH=. .venv/bin/python tests/leader_loss_times.py

Prints one JSON object: per case, per follower, the largest distance to its slot while
the aircraft is away, m, and the seconds after each event from which it stays within the
mission's tolerance (0: it never left it).
"""

from __future__ import annotations

import dataclasses
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from ground_station import fly_with_ground_station

from contract.wire import Mode
from sitl.mission import load_mission
from sitl.records import effective_distances, load_guidance_record, member_tracks

from helpers import REPO_ROOT

MISSION = REPO_ROOT / "missions" / "strict_tree_c172p.toml"
CASES = (("mid-tree parent", "left", 120.0, 180.0, 300.0), ("flown root", "lead", 120.0, 150.0, 400.0),
         ("flown root, 2 min away", "lead", 120.0, 240.0, 500.0))


def settle_after(time_s: np.ndarray, distance_m: np.ndarray, start_s: float, tolerance_m: float) -> float | None:
    """Seconds after start_s from which distance_m stays below tolerance_m (None: never)."""
    outside = np.nonzero((time_s >= start_s) & ~(distance_m < tolerance_m))[0]
    if len(outside) == 0:
        return 0.0
    return None if outside[-1] + 1 >= len(time_s) else round(float(time_s[outside[-1] + 1] - start_s), 1)


def measure(label: str, vehicle: str, lost_s: float, back_s: float, duration_s: float, out: Path) -> dict:
    mission = dataclasses.replace(load_mission(MISSION), duration_s=duration_s)
    sid = mission.system_id(vehicle)
    truth, guide = fly_with_ground_station(mission, out, [(lost_s, sid, Mode.RTL), (back_s, sid, Mode.GUIDED)])
    tracks, record = member_tracks(mission, truth), load_guidance_record(out)
    events = {(e["vehicle"], e["kind"]): e["time_s"] for e in guide["events"]}
    lost, returned = events[(vehicle, "lost")], events[(vehicle, "returned")]
    rejoined = events.get((vehicle, "rejoined"))
    t = truth.time_s
    away = (t >= lost) & (t < returned)
    followers = {}
    for name in mission.tree.names:
        figures = effective_distances(name, truth, tracks, record)
        if figures is None:
            continue
        d = figures[0]
        followers[name] = {
            "max_while_away_m": None if name == vehicle else round(float(np.nanmax(d[away])), 3),
            "settled_after_loss_s": None if name == vehicle else settle_after(t[t < returned], d[t < returned],
                                                                               lost, mission.tolerance_m),
            "settled_after_return_s": settle_after(t, d, returned, mission.tolerance_m),
            "settled_after_rejoin_s": None if rejoined is None else settle_after(t, d, rejoined, mission.tolerance_m),
        }
    return {"case": label, "vehicle": vehicle, "lost_s": lost, "returned_s": returned, "rejoined_s": rejoined,
            "events": [f"{e['time_s']:.1f} s {e['vehicle']} {e['kind']} {e['from_parent']} -> {e['to_parent']}"
                       for e in guide["events"]], "followers": followers}


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        results = [measure(*case, Path(tmp) / str(k)) for k, case in enumerate(CASES)]
    print(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
