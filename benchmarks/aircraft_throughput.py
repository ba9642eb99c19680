"""JSBSim steps per second for 1, 3 and 10 c172p aircraft, bare and with the autopilot.

Bare: the bundled c172p as it ships (no autopilot system), trimmed, controls fixed.
Autopilot: JSBSimAircraft, a new command every 1/20 s (a slowly varying turn rate and
airspeed, as guidance would send) and a state read after every advance. Both run the
same tick structure (every aircraft advances 1/20 s of physics per tick), on fresh,
trimmed aircraft for every repeat; bare and autopilot runs alternate so machine noise
hits both, and the medians over the repeats are reported. Prints one JSON object:

    {"bare_steps_per_s": {"1": .., "3": .., "10": ..},
     "autopilot_steps_per_s": {...}, "ratio": {...}}

Usage: python benchmarks/aircraft_throughput.py [--seconds S] [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from aircraft import JSBSimAircraft, VehicleCommand, new_fdm, trim_quietly
from contract import FT_M

PHYSICS_HZ = 120.0
GUIDANCE_HZ = 20.0
COUNTS = (1, 3, 10)
AIRSPEED_MPS = 45.0
ALTITUDE_M = 300.0
HOME_ALT_M = 488.0


def bare_aircraft():
    fdm = new_fdm("c172p", 1.0 / PHYSICS_HZ, autopilot=False)
    fdm["ic/terrain-elevation-ft"] = HOME_ALT_M / FT_M
    fdm["ic/h-sl-ft"] = (HOME_ALT_M + ALTITUDE_M) / FT_M
    fdm["ic/vt-fps"] = AIRSPEED_MPS / FT_M
    fdm.run_ic()
    fdm["propulsion/set-running"] = -1
    ok, messages = trim_quietly(fdm)
    if not ok:
        raise RuntimeError(f"bare c172p did not trim: {messages}")
    return fdm


def run_bare(count: int, seconds: float) -> float:
    fdms = [bare_aircraft() for _ in range(count)]
    steps_per_tick = round(PHYSICS_HZ / GUIDANCE_HZ)
    ticks = round(seconds * GUIDANCE_HZ)
    start = time.perf_counter()
    for _ in range(ticks):
        for fdm in fdms:
            run = fdm.run
            for _ in range(steps_per_tick):
                run()
    elapsed = time.perf_counter() - start
    return count * ticks * steps_per_tick / elapsed


def run_autopilot(count: int, seconds: float) -> float:
    vehicles = [
        JSBSimAircraft(f"a{k}", airspeed_mps=AIRSPEED_MPS, altitude_m=ALTITUDE_M, physics_hz=PHYSICS_HZ)
        for k in range(count)
    ]
    dt_s = 1.0 / GUIDANCE_HZ
    ticks = round(seconds * GUIDANCE_HZ)
    steps_before = [round(v.state.time_s * PHYSICS_HZ) for v in vehicles]
    start = time.perf_counter()
    for tick in range(ticks):
        t_s = tick * dt_s
        for k, vehicle in enumerate(vehicles):
            # A gentle weave and speed change, different per aircraft.
            turn_rate_rps = 0.1 * math.sin(0.2 * t_s + k)
            airspeed_mps = AIRSPEED_MPS + 3.0 * math.sin(0.05 * t_s + k)
            vehicle.command(VehicleCommand(airspeed_mps, turn_rate_rps, ALTITUDE_M))
            vehicle.advance(dt_s)
    elapsed = time.perf_counter() - start
    steps = sum(round(v.state.time_s * PHYSICS_HZ) - s0 for v, s0 in zip(vehicles, steps_before, strict=True))
    for vehicle in vehicles:
        vehicle.close()
    return steps / elapsed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per run (default 20)")
    parser.add_argument("--repeats", type=int, default=7, help="interleaved repeats per count (default 7)")
    args = parser.parse_args(argv)
    bare: dict[str, list[float]] = {str(n): [] for n in COUNTS}
    autopilot: dict[str, list[float]] = {str(n): [] for n in COUNTS}
    for _ in range(args.repeats):
        for n in COUNTS:
            bare[str(n)].append(run_bare(n, args.seconds))
            autopilot[str(n)].append(run_autopilot(n, args.seconds))
    bare_median = {n: round(statistics.median(v)) for n, v in bare.items()}
    autopilot_median = {n: round(statistics.median(v)) for n, v in autopilot.items()}
    # The ratio of medians, and the median of the per-repeat ratios would differ little;
    # per-repeat pairs share the machine's state, so their ratio is the steadier one.
    ratio = {n: round(statistics.median(a / b for a, b in zip(autopilot[n], bare[n], strict=True)), 3) for n in bare}
    print(json.dumps({"bare_steps_per_s": bare_median, "autopilot_steps_per_s": autopilot_median, "ratio": ratio}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
