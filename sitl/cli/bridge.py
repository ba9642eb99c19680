"""``formation sitl MISSION``: host a mission's vehicles as MAVLink systems, each an
ArduPlane stand-in, until the mission ends (the SITL bridge)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from contract import Clock
from contract.wire import check_exposure, write_port_file
from guidance.command import add_signing_flag, signing_key
from sitl.bridge import Bridge
from sitl.cli.options import add_link_flags, add_rerun_flags, command_line_link, endpoint, rerun_output
from sitl.mission import load_mission
from sitl.runs import bridge_config, bridge_observers, build_vehicles


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``formation sitl``."""
    parser.add_argument("mission", help="mission TOML file")
    parser.add_argument("--bind", type=endpoint,
                        help="UDP HOST:PORT to listen on (default: the mission's, 127.0.0.1:14560)")
    parser.add_argument("--output", type=endpoint, action="append",
                        help="extra HOST:PORT to send telemetry to (repeatable)")
    parser.add_argument("--clock", choices=[c.value for c in Clock], help="override the mission's clock")
    parser.add_argument("--speedup", type=float, help="real-time speed-up factor")
    parser.add_argument("--out", help="folder for tlogs, truth.npz and bridge.json")
    add_link_flags(parser)
    add_rerun_flags(parser, "write a Rerun recording of the run to PATH (.rrd)")
    parser.add_argument("--port-file", help=argparse.SUPPRESS)
    parser.add_argument("--progress-file", help=argparse.SUPPRESS)
    add_signing_flag(parser)
    parser.add_argument("--insecure", action="store_true",
                        help="bind or send beyond loopback without a signing key (anyone there may steer)")


def run(args: argparse.Namespace) -> int:
    """Host the mission's vehicles until the bridge's run ends; the exit code."""
    mission = load_mission(args.mission)
    try:
        link, faults = command_line_link(mission, args)
    except ValueError as err:
        print(f"formation sitl: {err}", file=sys.stderr)
        return 2
    observers = bridge_observers(mission, rerun_output(args, "sitl", None),
                                 Path(args.progress_file) if args.progress_file else None)
    host, port = args.bind or (mission.sitl.bind_host, mission.sitl.bind_port)
    key = signing_key(args, mission, "sitl")
    if (refusal := check_exposure(host, args.output or mission.sitl.outputs, key is not None, args.insecure)):
        print(f"formation sitl: refusing to run: {refusal}", file=sys.stderr)
        return 2
    config = bridge_config(mission, link, faults, (host, port), args.output or (), args.clock, args.speedup,
                           Path(args.out) if args.out else None)
    vehicles = build_vehicles(mission)
    try:
        bridge = Bridge(vehicles, config, observers, signing_key=key)
        if args.port_file:
            write_port_file(Path(args.port_file), bridge.port)
        signed = ", signed" if key is not None else ""
        print(f"bridge: {len(vehicles)} vehicles on udp {host}:{bridge.port} ({config.clock}{signed})",
              file=sys.stderr)
        result = bridge.run()
    finally:
        for v in vehicles:
            v.close()
    print(f"bridge: {result.sim_time_s:.1f} s simulated in {result.wall_time_s:.1f} s", file=sys.stderr)
    return 0
