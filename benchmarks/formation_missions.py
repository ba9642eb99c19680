"""Formation error of every shipped JSBSim mission in calm air, in a steady wind (8 m/s for
the c172p and J3Cub, 4 m/s, a quarter of the airspeed, for the skywalker) and in moderate
turbulence, one gust on one wingman, and the largest tree that still runs at
>= 10x real time.

Each mission flies through `formation run`'s code path (bridge and guidance as two
processes, lockstep), its own [wind] table replaced by each case: calm; the steady wind from
the west (toward east); moderate MIL-F-8785C turbulence with seed 7. The error of a follower
is its distance to its adjoint orbit (summary.json): ``final`` is
formation_error_final_m (RMS over the last 20 % of the run), ``rms``, ``p95`` and ``max``
are over the settled part; each figure is the largest over the followers. The gust is
missions/gust_wingman_c172p.toml as shipped. Trees are four-to-eight chained columns
behind a leader circling at 45 m/s, 0.05 rad/s, flown for --tree-seconds each.

    python benchmarks/formation_missions.py [--tree-seconds 120] [--skip-missions] [--only NAME ...]

Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from guidance.mission import MissionError  # noqa: E402
from sitl.mission import load_mission  # noqa: E402
from sitl.runs import run_mission  # noqa: E402

MISSIONS = [
    "circle_c172p", "strict_tree_c172p", "weak_star_c172p", "weak_tree_c172p", "parallel_c172p",
    "straight_line_c172p", "counterexample_c172p", "large_tree_c172p", "j3cub_circle", "ground_circle_wind_c172p",
    "circle_skywalker", "strict_tree_skywalker", "weak_star_skywalker", "weak_tree_skywalker", "parallel_skywalker",
    "straight_line_skywalker", "counterexample_skywalker", "large_tree_skywalker", "paper_example_skywalker",
    "ground_circle_wind_skywalker",
]
CASES = {
    "calm": "",
    "wind": "\n[wind]\nnorth_mps = 0.0\neast_mps = {wind_mps}\n",
    "turbulence": '\n[wind]\nturbulence = "moderate"\nseed = 7\n',
}


def wind_mps(name: str) -> float:
    """The steady wind of the ``wind`` case, m/s: a UAV's 9-22 m/s leaves room for 4."""
    return 4.0 if "skywalker" in name else 8.0
GUST_MISSION = "gust_wingman_c172p"
_WIND_TABLE = re.compile(r"^\[wind\]\n(?:(?!\[)[^\n]*\n)*", re.MULTILINE)


def in_case(text: str, case: str, name: str) -> str:
    """Mission ``name``'s text with its own [wind] table (if any) replaced by ``case``'s."""
    if "[[wind." in text:
        raise ValueError("a mission with gusts is flown as shipped")
    return _WIND_TABLE.sub("", text) + CASES[case].format(wind_mps=wind_mps(name))


def fly(text: str, folder: Path) -> dict:
    path = folder / "mission.toml"
    folder.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    mission = load_mission(path)
    return run_mission(mission, folder / "run", rerun=False).summary


def worst_error(summary: dict, figure: str = "final") -> float:
    """The largest ``formation_error_<figure>_m`` over the followers, m."""
    return max(v[f"formation_error_{figure}_m"] for v in summary["vehicles"] if v["parent"] is not None)


def stall_margin_mps(summary: dict) -> float:
    """The smallest true airspeed above the 1-g stall speed of any aircraft, m/s."""
    return min(v["min_airspeed_mps"] - v["stall_airspeed_mps"] for v in summary["vehicles"])


def case_row(summary: dict) -> dict:
    return {
        "final_m": round(worst_error(summary), 3),
        "rms_m": round(worst_error(summary, "rms"), 3),
        "p95_m": round(worst_error(summary, "p95"), 3),
        "max_m": round(worst_error(summary, "max"), 3),
        "converged": summary["checks"]["converged"],
        "stall_margin_mps": round(stall_margin_mps(summary), 2),
        "real_time_factor": round(summary["real_time_factor"], 1),
    }


def gust_row(summary: dict) -> dict:
    """Per follower of the gust mission: its settled statistics and convergence time."""
    return {v["name"]: {"rms_m": round(v["formation_error_rms_m"], 3), "max_m": round(v["formation_error_max_m"], 3),
                        "final_m": round(v["formation_error_final_m"], 3)}
            for v in summary["vehicles"] if v["parent"] is not None}


def tree_text(n_vehicles: int, seconds: float) -> str:
    """A leader and n_vehicles - 1 followers in chained columns, 50 m apart."""
    columns = min(8, max(4, math.ceil((n_vehicles - 1) / 6)))
    lanes = [(-0.5 * (columns - 1) + c) * 50.0 for c in range(columns)]
    text = f"""[mission]
name = "tree_{n_vehicles}"
duration_s = {seconds}
tolerance_m = 6.0

[rates]
physics_hz = 120.0
guidance_hz = 10.0

[gains]
k1_mps = 5.0
k2_rps = 0.15
saturation = "radial"
length_scale_m = 60.0

[leader]
name = "lead"

[[leader.segments]]
duration_s = {seconds}
airspeed_mps = 45.0
turn_rate_rps = 0.05

[[vehicles]]
name = "lead"
aircraft = "c172p"
altitude_m = 300.0
airspeed_mps = 45.0
"""
    for k in range(n_vehicles - 1):
        column, row = k % columns, k // columns
        parent = "lead" if row == 0 else f"v{k - columns}"
        offset = (-60.0, lanes[column]) if row == 0 else (-50.0, 0.0)
        text += f"""
[[vehicles]]
name = "v{k}"
aircraft = "c172p"
parent = "{parent}"
offset_m = [{offset[0]}, {offset[1]}]
north_m = {-60.0 - 50.0 * row - 80.0}
east_m = {lanes[column]}
altitude_m = {310.0 + 5.0 * k}
airspeed_mps = 45.0
"""
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tree-seconds", type=float, default=120.0)
    parser.add_argument("--skip-missions", action="store_true")
    parser.add_argument("--skip-trees", action="store_true")
    parser.add_argument("--only", nargs="*", default=None, help="fly only these missions")
    args = parser.parse_args()
    result: dict = {"missions": {}, "trees": {}}
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        if not args.skip_missions:
            for name in args.only or MISSIONS:
                text = (ROOT / "missions" / f"{name}.toml").read_text()
                row: dict = {"wind_mps": wind_mps(name)}
                for case in CASES:
                    try:
                        summary = fly(in_case(text, case, name), tmp_path / f"{name}_{case}")
                    except MissionError as err:  # the validator refuses it in that air: an outcome
                        row[case] = {"refused": err.problems[0][1]}
                        continue
                    row.setdefault("formation_type", summary["formation_type"])
                    row[case] = case_row(summary)
                result["missions"][name] = row
                print(name, row, file=sys.stderr)
            gust_text = (ROOT / "missions" / f"{GUST_MISSION}.toml").read_text()
            result["gust"] = gust_row(fly(gust_text, tmp_path / GUST_MISSION))
            print(GUST_MISSION, result["gust"], file=sys.stderr)
        largest = None
        for n in () if args.skip_trees else (21, 41, 61, 81, 101, 121):
            summary = fly(tree_text(n, args.tree_seconds), tmp_path / f"tree_{n}")
            rtf = summary["real_time_factor"]
            result["trees"][str(n)] = {"real_time_factor": round(rtf, 1), "ok": summary["ok"],
                                       "worst_error_m": round(worst_error(summary), 2)}
            print(n, result["trees"][str(n)], file=sys.stderr)
            if rtf >= 10.0:
                largest = n
            else:
                break
        result["largest_tree_at_10x"] = largest
    print(json.dumps(result))


if __name__ == "__main__":
    main()
