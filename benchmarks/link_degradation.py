"""Formation error of the default mission against packet loss and latency.

Each cell flies missions/circle_c172p.toml through `formation run`'s code path (bridge
and guidance as two processes, lockstep) with a `[link]` table of that loss (both
directions, every aircraft) and latency, the jitter zero and the link seed fixed, so
each cell repeats bit for bit. The error of a follower is its distance to its adjoint
orbit (summary.json): ``rms`` over the settled part (every follower's second half),
``final`` the RMS of the last 20 %, ``max`` over the settled part; each is the largest
over the followers; ``ratio`` is ``rms`` over the perfect link's, same run. A cell whose
run did not fly (the guidance refused it, say, for a handshake the link defeated) holds
the reason as ``error``.

    python benchmarks/link_degradation.py [--loss 0 0.1 0.2 0.4] [--latency 0 0.1 0.2 0.5] [--seed 1]

Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from formation_missions import fly, stall_margin_mps, worst_error  # noqa: E402  (this folder is on the path)

from sitl.runs import RunError  # noqa: E402

MISSION = ROOT / "missions" / "circle_c172p.toml"


def with_link(text: str, loss: float, latency_s: float, seed: int) -> str:
    """The mission text with a [link] table of ``loss`` and ``latency_s`` both ways."""
    if "[link" in text:
        raise ValueError(f"{MISSION.name} has its own [link] table")
    return text + f"\n[link]\nloss = {loss}\nlatency_s = {latency_s}\njitter_s = 0.0\nseed = {seed}\n"


def cell(summary: dict) -> dict:
    return {
        "rms_m": round(worst_error(summary, "rms"), 4),
        "final_m": round(worst_error(summary), 4),
        "max_m": round(worst_error(summary, "max"), 4),
        "converged": summary["checks"]["converged"],
        "stall_margin_mps": round(stall_margin_mps(summary), 2),
        "real_time_factor": round(summary["real_time_factor"], 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--loss", type=float, nargs="*", default=[0.0, 0.1, 0.2, 0.4])
    parser.add_argument("--latency", type=float, nargs="*", default=[0.0, 0.1, 0.2, 0.5])
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    text = MISSION.read_text()
    table: dict[str, dict[str, dict]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for loss in args.loss:
            row = table.setdefault(f"{loss:g}", {})
            for latency_s in args.latency:
                try:
                    summary = fly(with_link(text, loss, latency_s, args.seed), Path(tmp) / f"l{loss:g}_d{latency_s:g}")
                    row[f"{latency_s:g}"] = cell(summary)
                except RunError as err:
                    row[f"{latency_s:g}"] = {"error": str(err)}
                print(f"loss {loss:g} latency {latency_s:g} s", row[f"{latency_s:g}"], file=sys.stderr)
    perfect = table.get("0", {}).get("0")
    if perfect is not None:
        for row in table.values():
            for entry in row.values():
                if "rms_m" in entry:
                    entry["ratio"] = round(entry["rms_m"] / perfect["rms_m"], 2)
    print(json.dumps({"mission": MISSION.name, "seed": args.seed, "table": table}))


if __name__ == "__main__":
    main()
