"""Lockstep throughput of the SITL bridge: 3 vehicles against a minimal client.

The client runs in its own process (as the guidance does), switches the vehicles to
GUIDED at the first tick, then answers every tick with what the guidance sends an
ArduPlane, for each vehicle a roll-only SET_ATTITUDE_TARGET and a
MAV_CMD_GUIDED_CHANGE_SPEED (every tick: the most the guidance sends), then the
TIMESYNC, and parses all telemetry (and the acknowledgements). Prints one JSON object:
ticks per wall second, the real-time factor, CPU per tick of the bridge process and of
the client, and the cost of stepping the same vehicles with no bridge around them.
Ideal unicycles by default (the bridge's own cost); ``--aircraft c172p`` flies JSBSim.

    PYTHONPATH=. python benchmarks/bridge_throughput.py [--sim-s 300] [--no-record] [--aircraft c172p]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from aircraft import JSBSimAircraft, Unicycle
from contract import envelope_for
from contract.wire import mavlink
from sitl.bridge import Bridge, BridgeConfig

# The scripted client is test support code (tests/support), shared with these benchmarks.
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "support"))

from scripted import GUIDED, ClientView, ScriptedClient, change_speed, roll_target, set_mode

N_VEHICLES = 3
GUIDANCE_HZ = 20.0
PHYSICS_DT_S = 1.0 / 120.0


def vehicles(aircraft: str | None = None) -> list:
    if aircraft is not None:
        return [
            JSBSimAircraft(f"uav{i}", aircraft, -50.0 * i, 30.0 * i, 0.0, 40.0, 300.0, physics_hz=1 / PHYSICS_DT_S)
            for i in range(N_VEHICLES)
        ]
    return [
        Unicycle(f"uav{i}", north_m=-50.0 * i, east_m=30.0 * i, airspeed_mps=40.0, altitude_m=300.0,
                 envelope=envelope_for("c172p"), physics_dt_s=PHYSICS_DT_S)
        for i in range(N_VEHICLES)
    ]


def commands(time_s: float, view: ClientView) -> list[mavlink.MAVLink_message]:
    systems = range(1, N_VEHICLES + 1)
    first = [set_mode(system_id, GUIDED) for system_id in systems] if view.tick == 1 else []
    # a bank of 0.05 rad per system id, and an airspeed that moves a little every tick
    airspeed_mps = 42.0 + 0.01 * (view.tick % 2)
    return first + [
        message
        for system_id in systems
        for message in (roll_target(system_id, 0.05 * system_id), change_speed(system_id, airspeed_mps))
    ]


class TickClock:
    """Observer noting the wall time of each tick, so the client's start-up can be left out."""

    def __init__(self) -> None:
        self.wall_s: list[float] = []
        self.cpu_s: list[float] = []

    def on_tick(self, time_s, states, failsafe) -> None:
        self.wall_s.append(time.perf_counter())
        self.cpu_s.append(time.process_time())

    def on_event(self, time_s, vehicle, kind, text) -> None:
        pass

    def close(self) -> None:
        pass


def run_client(port: int) -> None:
    ScriptedClient(port, commands, keep=False).run()


def bare_stepping_s(sim_s: float, aircraft: str | None) -> float:
    """Wall time to advance the same vehicles with no bridge around them."""
    fleet = vehicles(aircraft)
    ticks = round(sim_s * GUIDANCE_HZ)
    start_s = time.perf_counter()
    for _ in range(ticks):
        for vehicle in fleet:
            vehicle.advance(1.0 / GUIDANCE_HZ)
    return time.perf_counter() - start_s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim-s", type=float, default=300.0, help="simulated seconds")
    parser.add_argument("--no-record", action="store_true", help="skip tlogs, truth.npz and bridge.json")
    parser.add_argument("--aircraft", help="fly this JSBSim model instead of unicycles, e.g. c172p")
    parser.add_argument("--client", type=int, metavar="PORT", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.client is not None:
        run_client(args.client)
        return
    with tempfile.TemporaryDirectory() as tmp:
        config = BridgeConfig(
            duration_s=args.sim_s, guidance_hz=GUIDANCE_HZ, bind_port=0, startup_timeout_s=30.0,
            out_dir=None if args.no_record else Path(tmp),
        )
        clock = TickClock()
        bridge = Bridge(vehicles(args.aircraft), config, observers=[clock])
        client = subprocess.Popen([sys.executable, __file__, "--client", str(bridge.port)])
        try:
            result = bridge.run()
        finally:
            client.wait(timeout=30)
    bare_s = bare_stepping_s(args.sim_s, args.aircraft)
    # Tick 0 waits for the client process to start: time from tick 1 to the last one.
    ticks = len(clock.wall_s) - 2
    wall_s = clock.wall_s[-1] - clock.wall_s[1]
    cpu_s = clock.cpu_s[-1] - clock.cpu_s[1]
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    client_cpu_s = children.ru_utime + children.ru_stime
    print(json.dumps({
        "ticks": ticks,
        "wall_s": round(wall_s, 3),
        "ticks_per_s": round(ticks / wall_s, 1),
        "real_time_factor": round(ticks / GUIDANCE_HZ / wall_s, 1),
        "us_per_tick": round(wall_s / ticks * 1e6, 1),
        "bridge_cpu_us_per_tick": round(cpu_s / ticks * 1e6, 1),
        "client_cpu_us_per_tick": round(client_cpu_s / result.ticks * 1e6, 1),
        "bare_vehicle_us_per_tick": round(bare_s / result.ticks * 1e6, 1),
        "attitude_targets_flown": result.counters.attitude_targets_flown,
        "commands_accepted": result.counters.command_results.get("ACCEPTED", 0),
        "lockstep_timeouts": result.counters.lockstep_timeouts,
        "recorded": not args.no_record,
        "vehicles": args.aircraft or "unicycle",
    }))


if __name__ == "__main__":
    main()
