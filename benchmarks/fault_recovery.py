"""Time to re-converge after each fault kind, on the default mission.

Each run flies missions/circle_c172p.toml (calm, lockstep, through `formation run`'s code
path) for --duration seconds with one fault of one kind on one aircraft, from --start for
--length seconds: on the parent of both wingmen (``lead``) and on a wingman (``left``).
Per run: when the guidance saw the aircraft lost and back (guidance.json events, s after
the fault's start and end), and each follower's time back within the mission's tolerance
after the fault's end (summary.json ``faults``, sitl/runs/recovery.py; 0 when the fault
never took it out of tolerance, null when it was not back by the end).

    python benchmarks/fault_recovery.py [--start 150] [--length 20] [--duration 450] [--link loss=0.2,latency_s=0.2]

Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from contract import FaultKind  # noqa: E402
from sitl.mission import load_mission  # noqa: E402
from sitl.runs import run_mission  # noqa: E402

MISSION = ROOT / "missions" / "circle_c172p.toml"
VEHICLES = ("lead", "left")


def mission_text(duration_s: float) -> str:
    """The default mission, its run and its leader's one segment lengthened to ``duration_s``."""
    text = MISSION.read_text()
    return re.sub(r"^duration_s = 300\.0$", f"duration_s = {duration_s}", text, flags=re.MULTILINE)


def detection(events: list[dict], vehicle: str, start_s: float, end_s: float) -> dict:
    """When the guidance saw ``vehicle`` lost (s after the start) and back (s after the end)."""
    lost = [e["time_s"] for e in events if e["vehicle"] == vehicle and e["kind"] == "lost" and e["time_s"] >= start_s]
    back = [e["time_s"] for e in events if e["vehicle"] == vehicle and e["kind"] == "returned" and e["time_s"] >= end_s]
    return {"lost_after_s": round(lost[0] - start_s, 2) if lost else None,
            "back_after_s": round(back[0] - end_s, 2) if back else None}


def fly(folder: Path, text: str, fault: str, link: str | None) -> dict:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "mission.toml"
    path.write_text(text)
    run = run_mission(load_mission(path), folder / "run", rerun=False, faults=(fault,), link=link)
    guidance = json.loads((folder / "run" / "guidance.json").read_text())
    return {"summary": run.summary, "events": guidance["events"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--start", type=float, default=150.0)
    parser.add_argument("--length", type=float, default=20.0)
    parser.add_argument("--duration", type=float, default=450.0)
    parser.add_argument("--link", default=None, help="a --link value for every run, e.g. loss=0.2,latency_s=0.2")
    args = parser.parse_args()
    text = mission_text(args.duration)
    end_s = args.start + args.length
    rows: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for kind in FaultKind:
            for vehicle in VEHICLES:
                fault = f"{vehicle}:{kind.value}@{args.start:g}-{end_s:g}"
                flown = fly(Path(tmp) / f"{kind.value}_{vehicle}", text, fault, args.link)
                summary = flown["summary"]
                [recovery] = summary["faults"]
                row = {"recovered_after_s": {k: None if v is None else round(v, 1)
                                             for k, v in recovery["recovered_after_s"].items()},
                       "ok": summary["ok"], **detection(flown["events"], vehicle, args.start, end_s)}
                rows[f"{kind.value} on {vehicle}"] = row
                print(fault, row, file=sys.stderr)
    print(json.dumps({"mission": MISSION.name, "fault_s": [args.start, end_s], "link": args.link, "runs": rows}))


if __name__ == "__main__":
    main()
