"""What each formation test compares, as numbers: the largest departure of a flown
mission from what the paper predicts at its steady states.

The tests in test_formations.py hold these below per-mission tolerances of about 1.5
times the values a lockstep run gives (lockstep runs repeat to the last digit). To
re-measure, from the repository root:

    PYTHONPATH=. python tests/steady_state.py [OUT_DIR]

which flies each mission into OUT_DIR/<mission> (a temporary folder if none is given;
a folder that already holds a run's summary.json is read, not flown again) and prints
every quantity below.
"""

from __future__ import annotations

import math
import sys
import tempfile
from pathlib import Path

import numpy as np
from flights import Flight

from guidance.law import wrap_angle


def theta_bar(v: float, w: float, x: float, y: float) -> float:
    """Relative heading of eq. (9), rad, for a parent at (v m/s, w rad/s) and offset (x, y) m."""
    return math.atan2(w * x, v - w * y)


def rot(a: float, p) -> np.ndarray:
    """R(a) p for a 2-vector p."""
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]) @ np.asarray(p, dtype=float)


def chained_places(f: Flight, child: str, grandchild: str) -> list[np.ndarray]:
    """grandchild's place in the root's frame at each steady state, [forward, right] m:
    p_bar_01 + R(theta_bar_01) p_bar_12 (remark after Prop 4), child a child of the root."""
    tree = f.mission.tree
    p01, p12 = tree.member(child).offset, tree.member(grandchild).offset
    segments = f.mission.formation.profile.segments[1:]
    return [
        np.array([p01.forward_m, p01.right_m])
        + rot(theta_bar(s.airspeed_mps, s.turn_rate_rps, p01.forward_m, p01.right_m), [p12.forward_m, p12.right_m])
        for s in segments
    ]


def offset_places(f: Flight, name: str) -> tuple[list[np.ndarray], np.ndarray]:
    """(name's place in its parent's frame at each steady state, its offset), [forward, right] m."""
    m = f.mission.tree.member(name)
    return [f.relative(m.parent, name, t) for t in f.segment_ends()], np.array([m.offset.forward_m, m.offset.right_m])


def place_error_m(f: Flight) -> float:
    """Largest |place - offset| (either component) of any follower in its parent's frame at a steady state."""
    worst = 0.0
    for m in f.mission.tree.followers:
        places, offset = offset_places(f, m.name)
        worst = max([worst, *(float(np.abs(p - offset).max()) for p in places)])
    return worst


def formation_error_m(f: Flight) -> float:
    """Largest summary formation_error_final_m: RMS distance to the adjoint orbit over the last 20 %."""
    return max(v["formation_error_final_m"] for v in f.summary["vehicles"] if v["parent"] is not None)


def strict(f: Flight) -> dict[str, float]:
    """pair_spread_m: largest peak-to-peak spread of any pair's relative position, in
    either's frame, over the second half (Definition 2). airspeed_mps, turn_rate_rel:
    largest departure of a final airspeed from eq. (14) along the tree, and of a final
    turn rate from omega0 (relative)."""
    seg = f.mission.formation.profile.segments[0]
    speed = {f.mission.tree.root.name: seg.airspeed_mps}
    airspeed, turn = 0.0, 0.0
    for m in f.mission.tree.followers:
        speed[m.name] = math.hypot(speed[m.parent] - seg.turn_rate_rps * m.offset.right_m,
                                   seg.turn_rate_rps * m.offset.forward_m)
        airspeed = max(airspeed, abs(f.vehicle(m.name)["final_airspeed_mps"] - speed[m.name]))
        turn = max(turn, abs(f.vehicle(m.name)["final_turn_rate_rps"] / seg.turn_rate_rps - 1.0))
    spread = max(max(p["b_in_a_spread_m"] + p["a_in_b_spread_m"]) for p in f.summary["pairs"])
    return {"pair_spread_m": spread, "airspeed_mps": airspeed, "turn_rate_rel": turn}


def follower_frame_places(f: Flight, a: str, b: str) -> list[np.ndarray]:
    """b's place in a's frame at each steady state for two children of the root:
    R(theta_bar_0a)^T (p_bar_0b - p_bar_0a) (Prop 4 (ii)), [forward, right] m."""
    oa, ob = f.mission.tree.member(a).offset, f.mission.tree.member(b).offset
    d = [ob.forward_m - oa.forward_m, ob.right_m - oa.right_m]
    segments = f.mission.formation.profile.segments[1:]
    return [rot(-theta_bar(s.airspeed_mps, s.turn_rate_rps, oa.forward_m, oa.right_m), d) for s in segments]


def weak_star(f: Flight) -> dict[str, float]:
    """place_m: Prop 4 (i), largest |place in the leader's frame - offset|; place_spread_m:
    its peak-to-peak over the steady states; distance_spread_m: Prop 4 (iii), of the
    follower-follower distances; turn_m: Prop 4 (ii), largest miss of the change of b's
    place in a's frame between consecutive steady states from the predicted change."""
    followers = [m.name for m in f.mission.tree.followers]
    ends = f.segment_ends()
    spread = max(float(np.ptp(offset_places(f, n)[0], axis=0).max()) for n in followers)
    distance, turn = 0.0, 0.0
    for i, a in enumerate(followers):
        for b in followers[i + 1:]:
            measured = [f.relative(a, b, t) for t in ends]
            distance = max(distance, float(np.ptp([np.linalg.norm(p) for p in measured])))
            predicted = follower_frame_places(f, a, b)
            for k in range(1, len(ends)):
                miss = (measured[k] - measured[k - 1]) - (predicted[k] - predicted[k - 1])
                turn = max(turn, float(np.linalg.norm(miss)))
    return {"place_m": place_error_m(f), "place_spread_m": spread, "distance_spread_m": distance, "turn_m": turn}


def weak_tree(f: Flight) -> dict[str, float]:
    """grandchild_m: largest |left_back's place in the leader's frame - p_bar_01 +
    R(theta_bar_01) p_bar_12| (either component) at a steady state; children_spread_m:
    peak-to-peak of the root's children's places over the steady states."""
    measured = [f.relative("lead", "left_back", t) for t in f.segment_ends()]
    predicted = chained_places(f, "left", "left_back")
    grandchild = max(float(np.abs(m - p).max()) for m, p in zip(measured, predicted, strict=True))
    spread = max(float(np.ptp(offset_places(f, n)[0], axis=0).max()) for n in ("left", "right"))
    return {"grandchild_m": grandchild, "children_spread_m": spread}


def parallel(f: Flight) -> dict[str, float]:
    """heading_rad: largest |heading - leader's heading| at a steady state (Prop 2 (ii));
    place_m: as :func:`place_error_m`."""
    heading = 0.0
    for t in f.segment_ends():
        h0 = f.pose("lead", t)[2]
        for m in f.mission.tree.followers:
            heading = max(heading, abs(wrap_angle(f.pose(m.name, t)[2] - h0)))
    return {"heading_rad": heading, "place_m": place_error_m(f)}


def straight_line(f: Flight) -> dict[str, float]:
    """airspeed_mps: largest |final airspeed - v0| (eq. (14) with omega0 = 0); place_m: as
    :func:`place_error_m`; ramp_spread_m: largest pair spread over the second half, ramps
    included."""
    v_final = f.mission.formation.profile.segments[-1].airspeed_mps
    airspeed = max(abs(v["final_airspeed_mps"] - v_final) for v in f.summary["vehicles"])
    spread = max(max(p["b_in_a_spread_m"]) for p in f.summary["pairs"])
    return {"airspeed_mps": airspeed, "place_m": place_error_m(f), "ramp_spread_m": spread}


def counterexample(f: Flight) -> dict[str, float]:
    """chained_place_m, chained_distance_m: largest miss of "chained"'s place in the
    leader's frame (either component) and of its distance from p_bar_01 + R(theta_bar_01)
    p_bar_12 at a steady state; direct_place_m, direct_distance_m: the same for "direct"
    against its adjoint orbit's p_bar_02 (Prop 1); direct_spread_m: peak-to-peak of its distance."""
    ends = f.segment_ends()
    chained = [f.relative("lead", "chained", t) for t in ends]
    predicted = chained_places(f, "wing", "chained")
    direct, p02 = offset_places(f, "direct")  # its parent is the leader
    return {
        "chained_place_m": max(float(np.abs(m - p).max()) for m, p in zip(chained, predicted, strict=False)),
        "chained_distance_m": max(
            abs(np.linalg.norm(m) - np.linalg.norm(p)) for m, p in zip(chained, predicted, strict=True)
        ),
        "direct_place_m": max(float(np.abs(m - p02).max()) for m in direct),
        "direct_distance_m": max(abs(np.linalg.norm(m) - np.linalg.norm(p02)) for m in direct),
        "direct_spread_m": float(np.ptp([np.linalg.norm(m) for m in direct])),
    }


#: The quantities of each mission test_formations.py checks at its steady states.
MEASURES = {
    "strict_tree_c172p": strict,
    "weak_star_c172p": weak_star,
    "weak_tree_c172p": weak_tree,
    "parallel_c172p": parallel,
    "straight_line_c172p": straight_line,
    "counterexample_c172p": counterexample,
    "large_tree_c172p": strict,
    "j3cub_circle": strict,
    "circle_skywalker": strict,
    "strict_tree_skywalker": strict,
    "weak_star_skywalker": weak_star,
    "weak_tree_skywalker": weak_tree,
    "parallel_skywalker": parallel,
    "straight_line_skywalker": straight_line,
    "counterexample_skywalker": counterexample,
    "large_tree_skywalker": strict,
    "paper_example_skywalker": strict,
}


def main(out_root: Path) -> None:
    """Fly (or read) every mission of :data:`MEASURES` under ``out_root`` and print its quantities."""
    for name, measure in MEASURES.items():
        out = out_root / name
        f = Flight(name, out, fly=not (out / "summary.json").exists())
        values = {"formation_error_m": formation_error_m(f), **measure(f)}
        print(name + ": " + ", ".join(f"{k} {v:.4g}" for k, v in values.items()), flush=True)


if __name__ == "__main__":
    if len(sys.argv) > 1:
        main(Path(sys.argv[1]))
    else:
        with tempfile.TemporaryDirectory() as tmp:
            main(Path(tmp))
