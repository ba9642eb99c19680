"""Cost of the guidance core: one Theorem-1 tracker evaluation, one Theorem-2 follower
command, and the paper's 3-vehicle example for 400 s at its 0.01 s step.

Prints one JSON object; medians over repeats. Run: python benchmarks/tracker_cost.py
"""

from __future__ import annotations

import json
import statistics
import time

from guidance.law import Motion, Offset, Saturation, SaturationKind, Target, TrackerGains, follower_command, track
from sitl.inprocess import paper_example


def per_call_us(fn, calls: int, repeats: int = 7) -> float:
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        samples.append((time.perf_counter() - t0) / calls * 1e6)
    return statistics.median(samples)


def main() -> None:
    gains = TrackerGains(5.0, 0.5, Saturation(SaturationKind.RADIAL, 100.0))
    target = Target(0.3, 120.0, -40.0, 45.0, 0.1)
    tracker_us = per_call_us(lambda: track(0.1, 0.0, 0.0, target, gains), 20000)
    own = Motion(0.1, 0.0, 0.0, 44.0, 0.09)
    parent = Motion(0.3, 120.0, -40.0, 45.0, 0.1)
    offset = Offset(-60.0, 60.0)
    follower_us = per_call_us(lambda: follower_command(own, parent, offset, gains), 20000)
    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        paper_example.run(400.0)
        runs.append(time.perf_counter() - t0)
    print(
        json.dumps(
            {
                "tracker_call_us": round(tracker_us, 2),
                "follower_command_us": round(follower_us, 2),
                "paper_example_400s_wall_s": round(statistics.median(runs), 3),
                "paper_example_ticks": int(400.0 / paper_example.STEP_S) + 1,
            }
        )
    )


if __name__ == "__main__":
    main()
