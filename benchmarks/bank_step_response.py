"""Bank-angle step responses of the JSBSim aircraft under the autopilot's bank hold.

Each aircraft is trimmed level 300 m above home, holds wings level (a bank command of 0)
for 10 s, then steps the bank command 0 -> +20 deg, holds it 15 s, and steps it to
-20 deg for another 15 s: the c172p at 45 m/s, the J3Cub at 30 m/s. The bank is sampled
at every physics step (1/120 s). For each step: t63 and t90, the seconds from the command
until the bank first covers 63 % and 90 % of the way from where it was to the command;
overshoot, the largest excursion beyond the command in % of the step; and the bank's
error at the end of the hold. Prints one JSON object:

    {"c172p": {"airspeed_mps": 45.0, "steps": [{"from_deg": 0.0, "to_deg": 20.0,
     "t63_s": .., "t90_s": .., "overshoot_pct": .., "final_error_deg": ..}, ...]}, ...}

Usage: python benchmarks/bank_step_response.py [--physics-hz HZ]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from aircraft import JSBSimAircraft, VehicleCommand

ALTITUDE_M = 300.0
SETTLE_S = 10.0
HOLD_S = 15.0
CASES = (("c172p", 45.0), ("J3Cub", 30.0))
STEPS_DEG = ((0.0, 20.0), (20.0, -20.0))


def step_response(times_s: list[float], banks_rad: list[float], start_rad: float, target_rad: float) -> dict:
    """t63, t90 (s after the command), overshoot (% of the step) and final error (deg)."""
    step_rad = target_rad - start_rad
    t63 = t90 = math.nan
    for t_s, bank_rad in zip(times_s, banks_rad, strict=True):
        fraction = (bank_rad - start_rad) / step_rad
        if math.isnan(t63) and fraction >= 0.63:
            t63 = t_s
        if fraction >= 0.9:
            t90 = t_s
            break
    beyond_rad = max((bank_rad - target_rad) * math.copysign(1.0, step_rad) for bank_rad in banks_rad)
    return {
        "t63_s": round(t63, 3),
        "t90_s": round(t90, 3),
        "overshoot_pct": round(max(0.0, beyond_rad) / abs(step_rad) * 100.0, 2),
        "final_error_deg": round(math.degrees(banks_rad[-1] - target_rad), 3),
    }


def hold_bank(aircraft: JSBSimAircraft, airspeed_mps: float, bank_deg: float, seconds: float):
    """Command ``bank_deg`` and fly ``seconds``; (time since the command, bank) per physics step."""
    aircraft.command(VehicleCommand(airspeed_mps, 0.0, ALTITUDE_M, bank_rad=math.radians(bank_deg)))
    dt_s = aircraft.physics_dt_s
    t0_s = aircraft.state.time_s
    times_s, banks_rad = [], []
    for _ in range(round(seconds / dt_s)):
        state = aircraft.advance(dt_s)
        times_s.append(state.time_s - t0_s)
        banks_rad.append(state.bank_rad)
    return times_s, banks_rad


def measure(model: str, airspeed_mps: float, physics_hz: float) -> dict:
    aircraft = JSBSimAircraft("bank", model=model, airspeed_mps=airspeed_mps, altitude_m=ALTITUDE_M,
                              physics_hz=physics_hz)
    try:
        hold_bank(aircraft, airspeed_mps, STEPS_DEG[0][0], SETTLE_S)
        steps = []
        for from_deg, to_deg in STEPS_DEG:
            start_rad = aircraft.state.bank_rad  # where the bank actually is, not the last command
            times_s, banks_rad = hold_bank(aircraft, airspeed_mps, to_deg, HOLD_S)
            result = step_response(times_s, banks_rad, start_rad, math.radians(to_deg))
            steps.append({"from_deg": from_deg, "to_deg": to_deg, **result})
        return {"airspeed_mps": airspeed_mps, "steps": steps}
    finally:
        aircraft.close()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--physics-hz", type=float, default=120.0, help="JSBSim integration rate, Hz")
    args = parser.parse_args(argv)
    print(json.dumps({model: measure(model, v, args.physics_hz) for model, v in CASES}))


if __name__ == "__main__":
    main()
