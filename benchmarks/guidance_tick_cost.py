"""Cost of one follower's guidance tick in the guidance process, without the sockets: take
its LOCAL_POSITION_NED, ATTITUDE, VFR_HUD (and WIND, where the guidance reads it) in, make
its and its parent's motions, run the follower's law (Theorem 2), and turn the command
into a setpoint (bank, turn-efficiency calibration where there is one).

    python benchmarks/guidance_tick_cost.py [--wind-source auto|gusts|...]

Prints one JSON object: the median over repeats of microseconds per follower per tick.
``--wind-source`` (default auto) is the telemetry's wind source, where the tree has it.
It runs against whichever checkout is first on PYTHONPATH, so the same script measures
an older tree (one without WIND, turn efficiency or EKF origins skips those parts; with
them, each LOCAL_POSITION_NED is placed about its origin, as the guidance process does).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

if __name__ == "__main__" and not any(Path(p, "guidance").is_dir() for p in sys.path[1:] if p):
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

with contextlib.suppress(ImportError):  # a tree from before EKF origins has neither
    from contract import EkfOrigin, LocalFrame
from contract.wire import mavlink
from guidance.dialects import ArduPlane, Limits
from guidance.guide import AircraftOutput, AircraftTelemetry
from guidance.law import FormationController
from sitl.mission import load_mission

MISSION = Path(__file__).resolve().parent.parent / "missions" / "circle_c172p.toml"
TICKS = 2000
OMEGA_RPS = 0.0785


def messages(k: int, heading_rad: float, offset_m: float) -> list:
    """One tick's telemetry of an aircraft turning on a circle, 10 Hz."""
    t_ms = k * 100
    psi = heading_rad + OMEGA_RPS * k * 0.1
    v = 45.0
    out = [
        (mavlink.MAVLink_local_position_ned_message(t_ms, offset_m + 100.0 * math.sin(psi), 100.0 * -math.cos(psi),
                                                    -300.0, v * math.cos(psi), v * math.sin(psi), 0.0),
         mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED),
        (mavlink.MAVLink_attitude_message(t_ms, 0.34, 0.02, psi, 0.0, 0.0, OMEGA_RPS), mavlink.MAVLINK_MSG_ID_ATTITUDE),
        (mavlink.MAVLink_vfr_hud_message(v, v, int(math.degrees(psi)) % 360, 50, 300.0, 0.0),
         mavlink.MAVLINK_MSG_ID_VFR_HUD),
    ]
    if hasattr(mavlink, "MAVLINK_MSG_ID_WIND"):
        out.append((mavlink.MAVLink_wind_message(-90.0, 3.0, 0.0), mavlink.MAVLINK_MSG_ID_WIND))
    return out


def one_run(wind_source: str | None = None) -> float:
    """Microseconds per follower tick over TICKS ticks (``wind_source``: the telemetry's)."""
    mission = load_mission(MISSION)
    controller = FormationController(mission.formation)
    kwargs: dict[str, Any] = {} if wind_source is None else {"source": wind_source}
    own, parent = AircraftTelemetry(**kwargs), AircraftTelemetry(**kwargs)
    if hasattr(own, "set_origin"):  # a tree that places each aircraft about its own EKF origin
        frame = LocalFrame(*mission.home)
        own, parent = AircraftTelemetry(**kwargs, frame=frame), AircraftTelemetry(**kwargs, frame=frame)
        own.set_origin(EkfOrigin.at(*mission.home))
        parent.set_origin(EkfOrigin.at(*mission.home))
    output = AircraftOutput(ArduPlane(), Limits(math.radians(45.0), 30.0, 65.0))
    inbox = [(messages(k, 0.0, 0.0), messages(k, 0.1, -60.0)) for k in range(TICKS)]
    start = time.perf_counter()
    for k, (mine, theirs) in enumerate(inbox):
        for message, msg_id in mine:
            own.on_message(message, msg_id)
        for message, msg_id in theirs:
            parent.on_message(message, msg_id)
        me, lead = own.motion(), parent.motion()
        if me is None or lead is None:
            continue
        lead = controller.with_rates("lead", k * 0.1, lead)
        command = controller.follower("left", me, lead)
        sample = own.turn_sample() if hasattr(own, "turn_sample") else None
        if sample is not None:
            output.observe_turn(*sample)
        output.setpoint(k * 0.1, command)
    return (time.perf_counter() - start) / TICKS * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--wind-source", default=None, help="the telemetry's wind source (default: its own default)")
    args = parser.parse_args()
    runs = [one_run(args.wind_source) for _ in range(7)]
    print(json.dumps({"wind_source": args.wind_source or "default",
                      "follower_tick_us": round(statistics.median(runs), 2), "runs_us": [round(r, 1) for r in runs]}))


if __name__ == "__main__":
    main()
