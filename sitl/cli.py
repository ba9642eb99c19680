"""The ``formation`` command line: demo, validate, sitl, guide, run, plot, campaign."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from contract.clock import Clock
from sitl.campaign.command import add_campaign_parser
from contract.wire.udp import write_port_file


def _load(path: str):
    from guidance.mission.load import load_mission

    return load_mission(path)


def _endpoint(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit():
        raise argparse.ArgumentTypeError(f"expected HOST:PORT, got {text!r}")
    return host, int(port)


def _connect_url(text: str) -> str:
    """A ``--connect`` value of ``formation guide``: a pymavlink connection string, or NAME=URL."""
    from guidance.guide.links import parse_link, split_named

    try:
        parse_link(split_named(text)[1])
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return text


def _signing_key(args: argparse.Namespace, mission, command: str) -> bytes | None:
    """The key ``--signing-key`` or the mission's ``[sitl] signing_key_file`` (relative to
    the mission file) names, None for neither; SystemExit(2) with the file named if bad."""
    from contract.wire.signing import KeyFileError, read_key_file

    if args.signing_key:
        path, named = Path(args.signing_key), "--signing-key"
    elif mission.sitl.signing_key_file:
        path, named = Path(mission.path).parent / mission.sitl.signing_key_file, "[sitl] signing_key_file"
    else:
        return None
    try:
        return read_key_file(path)
    except KeyFileError as err:
        print(f"formation {command}: {named}: {err}", file=sys.stderr)
        raise SystemExit(2) from None


def _add_signing_flags(parsers: dict[str, argparse.ArgumentParser]) -> None:
    """``--signing-key`` on each of ``parsers`` (by command name; docs/security.md), and
    ``--insecure`` on ``sitl``'s."""
    for command, parser in parsers.items():
        default = "the mission's [sitl] signing_key_file"
        if command == "run":
            default += ", else a fresh key written to RUN_FOLDER/signing.key; both processes use it"
        parser.add_argument("--signing-key", metavar="FILE", help="MAVLink 2 signing key file: a one-line "
                            f"passphrase, as MAVProxy's `signing key` takes it (default: {default}; docs/security.md)")
        if command == "sitl":
            parser.add_argument("--insecure", action="store_true",
                                help="bind or send beyond loopback without a signing key (anyone there may steer)")


def _rerun_url(text: str) -> str:
    from sitl.viewer.output import check_connect_url

    try:
        return check_connect_url(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _rerun_output(args: argparse.Namespace, command: str, default_rrd: Path | None):
    """The Rerun output the flags ask for (None for none); warns on stderr about a viewer
    that can't be reached or spawned, and carries on with the rest."""
    from sitl.viewer.output import RerunOutput, has_display, viewer_listening

    spawn = args.spawn
    if spawn and not has_display():
        print(f"formation {command}: --spawn: no display to open a viewer on; not spawning one", file=sys.stderr)
        spawn = False
    if args.connect and not viewer_listening(args.connect):
        print(f"formation {command}: --connect: no Rerun viewer is listening at {args.connect} "
              "(start one with `rerun`); not streaming to it", file=sys.stderr)
    rrd = Path(args.rrd) if args.rrd else default_rrd
    output = RerunOutput(rrd_path=rrd, connect_url=args.connect, spawn=spawn)
    return output if output.enabled else None


def _add_rerun_flags(parser: argparse.ArgumentParser, rrd_help: str) -> None:
    from sitl.viewer.output import DEFAULT_CONNECT_URL

    parser.add_argument("--rrd", metavar="PATH", help=rrd_help)
    parser.add_argument("--connect", nargs="?", const=DEFAULT_CONNECT_URL, type=_rerun_url, metavar="URL",
                        help=f"stream the recording to a running Rerun viewer (default URL {DEFAULT_CONNECT_URL})")
    parser.add_argument("--spawn", action="store_true",
                        help="start a local Rerun viewer (loopback only) and stream to it; needs a display")


def _demo(args: argparse.Namespace) -> int:
    from sitl.inprocess import paper_example

    record = paper_example.run(args.duration)
    print(paper_example.report(paper_example.summarize(record)))
    return 0


def _validate(args: argparse.Namespace) -> int:
    from guidance.mission.checks import separation_text

    mission = _load(args.mission)
    bounds = mission.airspeed_bounds()
    print(f"{mission.path}: ok: {mission.name}, {len(mission.vehicles)} flown vehicles, "
          f"{mission.classification.kind.value} ({mission.classification.reason})")
    print(f"  {_wind_line(mission)}")
    if mission.virtual_root is not None:
        print(f"  leader {mission.tree.root.name}: virtual, frame {mission.leader_frame.value}")
    flown = {v.name for v in mission.vehicles}
    for name in mission.tree.names:
        b = bounds[name]
        system = f"system {mission.system_id(name):<3}" if name in flown else "virtual   "
        print(f"  {name:<10} {system} commanded airspeed {b.command_min_mps:7.2f} .. {b.command_max_mps:7.2f} m/s"
              f"   steady turn <= {b.turn_rate_max_rps:.4f} rad/s")
    print(f"  {separation_text(mission.formation, [v.name for v in mission.vehicles], mission.min_separation_m)}")
    return 0


def _wind_line(mission) -> str:
    """The mission's wind in one line: steady speed and the direction it blows from, deg."""
    import math

    from contract.atmosphere import Turbulence

    wind = mission.wind
    steady = "calm"
    if wind.speed_mps > 0:
        from_deg = math.degrees(math.atan2(-wind.east_mps, -wind.north_mps)) % 360.0
        steady = f"{wind.speed_mps:.1f} m/s from {from_deg:03.0f} deg"
    seed = f" (seed {wind.seed})" if wind.turbulence is not Turbulence.NONE else ""
    gusts = len(wind.gusts)
    return f"wind {steady}, turbulence {wind.turbulence.value}{seed}, {gusts} gust{'' if gusts == 1 else 's'}"


def _link_and_faults(mission, args: argparse.Namespace):
    """The mission's link and faults with the command line's ``--link``, ``--fault`` and ``--mute``."""
    from sitl.runs.assembly import link_and_faults

    return link_and_faults(mission, args.link, args.fault, args.mute)


def _add_link_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--link", metavar="loss=P,latency_s=S[,jitter_s=S][,seed=N]",
                        help="every aircraft's radio, over the mission's [link] base values (docs/links-and-faults.md)")
    parser.add_argument("--fault", action="append", default=[], metavar="NAME:KIND[=MODE]@START[-END]",
                        help="inject a fault: link_lost, telemetry_lost, commands_lost, mode_change[=RTL|LOITER] "
                        "or engine_out, from START to END s (default: the end) (repeatable)")
    parser.add_argument("--mute", action="append", default=[], metavar="NAME@START-END",
                        help="link-loss drill: no commands reach NAME in that window "
                        "(short for --fault NAME:commands_lost@START-END)")


def _sitl(args: argparse.Namespace) -> int:
    from sitl.bridge.loop import Bridge
    from sitl.runs.fleet import build_vehicles
    from sitl.runs.assembly import bridge_config, bridge_observers
    from contract.wire.signing import check_exposure

    mission = _load(args.mission)
    try:
        link, faults = _link_and_faults(mission, args)
    except ValueError as err:
        print(f"formation sitl: {err}", file=sys.stderr)
        return 2
    observers = bridge_observers(mission, _rerun_output(args, "sitl", None),
                                 Path(args.progress_file) if args.progress_file else None)
    host, port = args.bind or (mission.sitl.bind_host, mission.sitl.bind_port)
    key = _signing_key(args, mission, "sitl")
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


def _guide(args: argparse.Namespace) -> int:
    from guidance.guide.autopilot import COULD_NOT_FLY_EXIT_CODE, HandshakeError
    from guidance.guide.links import LinkError, plan_connections
    from sitl.runs.assembly import guidance_client

    mission = _load(args.mission)
    try:
        key = _signing_key(args, mission, "guide")
        plan = plan_connections(args.connect, [v.name for v in mission.vehicles], key)
    except ValueError as err:
        print(f"formation guide: {err}", file=sys.stderr)
        return 2
    shown = ", ".join(spec.shown for spec in plan.links)
    try:
        client = guidance_client(mission, plan, Path(args.out) if args.out else None, args.wind_source)
        if args.port_file and client.local_port is not None:
            write_port_file(Path(args.port_file), client.local_port)
        result = client.run()
    except (HandshakeError, LinkError) as err:
        print(f"formation guide: {err}", file=sys.stderr)
        return COULD_NOT_FLY_EXIT_CODE
    if result.lost_contact:
        heard = f"at {result.sim_time_s:.1f} s" if result.ticks else "before the first tick"
        print(f"formation guide: lost contact with {shown} {heard}", file=sys.stderr)
        return 3
    return 0


def _add_wind_source_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--wind-source", choices=("auto", "message", "estimate", "none", "gusts"), default=None,
                        help="each aircraft's wind: its WIND message while fresh, else an estimate from airspeed, "
                        "yaw and ground velocity (auto); only one of them; none (calm: the heading is the course "
                        "over ground); or gusts (auto, the gusts WIND lags filled in from the nose, for "
                        "turbulence). Default: the mission's [guidance] wind_source, else auto")


def _run(args: argparse.Namespace) -> int:
    from sitl.runs.orchestrate import RRD_NAME, RunError, run_mission
    from sitl.runs.progress import ProgressBar
    from sitl.runs.table import table

    mission = _load(args.mission)
    out_dir = Path(args.out) if args.out else Path("runs") / mission.name
    if args.no_rerun and (args.rrd or args.connect or args.spawn):
        print("formation run: --no-rerun contradicts --rrd, --connect and --spawn", file=sys.stderr)
        return 2
    try:
        _link_and_faults(mission, args)  # refused here, before anything starts
    except ValueError as err:
        print(f"formation run: {err}", file=sys.stderr)
        return 2
    _signing_key(args, mission, "run")  # a bad key file is told before anything starts
    rerun = None if args.no_rerun else _rerun_output(args, "run", out_dir / RRD_NAME)
    bar = ProgressBar(mission.duration_s)
    try:
        result = run_mission(mission, out_dir, port=args.port, mutes=tuple(args.mute), link=args.link,
                             faults=tuple(args.fault), rerun=rerun,
                             progress=bar if bar.enabled else None, wind_source=args.wind_source,
                             signing_key_file=Path(args.signing_key) if args.signing_key else None)
    except RunError as err:
        bar.close()
        print(f"formation run: {err}", file=sys.stderr)
        return 1
    bar.close()
    print(table(result.report))
    print(f"run folder: {out_dir}")
    if rerun is not None and rerun.rrd_path is not None:
        print(f"rerun recording: {rerun.rrd_path} (view it with: rerun {rerun.rrd_path})")
    return 0 if result.report.ok else 1


def _plot(args: argparse.Namespace) -> int:
    from sitl.plots.campaign import plot_command

    return plot_command(args.dir, args.out, args.map)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = argparse.ArgumentParser(
        prog="formation",
        description="Fixed-wing formation guidance over MAVLink: the SE(2) forward-motion tracker, "
        "adjoint orbits and tree formations, flown against JSBSim or ideal unicycles.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    demo = sub.add_parser("demo", help="fly the paper's numerical example (Sec. V-A) in process and print it")
    demo.add_argument("--duration", type=float, default=400.0, help="simulated seconds (default 400)")
    demo.set_defaults(handler=_demo)

    validate = sub.add_parser("validate", help="check a mission file without flying it")
    validate.add_argument("mission", help="mission TOML file")
    validate.set_defaults(handler=_validate)

    sitl = sub.add_parser("sitl", help="host a mission's vehicles as MAVLink systems (the SITL bridge)")
    sitl.add_argument("mission", help="mission TOML file")
    sitl.add_argument("--bind", type=_endpoint,
                      help="UDP HOST:PORT to listen on (default: the mission's, 127.0.0.1:14560)")
    sitl.add_argument("--output", type=_endpoint, action="append",
                      help="extra HOST:PORT to send telemetry to (repeatable)")
    sitl.add_argument("--clock", choices=[c.value for c in Clock], help="override the mission's clock")
    sitl.add_argument("--speedup", type=float, help="real-time speed-up factor")
    sitl.add_argument("--out", help="folder for tlogs, truth.npz and bridge.json")
    _add_link_flags(sitl)
    _add_rerun_flags(sitl, "write a Rerun recording of the run to PATH (.rrd)")
    sitl.add_argument("--port-file", help=argparse.SUPPRESS)
    sitl.add_argument("--progress-file", help=argparse.SUPPRESS)
    sitl.set_defaults(handler=_sitl)

    guide = sub.add_parser("guide", help="run the formation guidance against a MAVLink endpoint")
    guide.add_argument("mission", help="mission TOML file")
    guide.add_argument("--connect", type=_connect_url, action="append", required=True, metavar="[NAME=]URL",
                       help="pymavlink connection string: udpout:HOST:PORT (send to the bridge or a SITL), "
                       "udpin:HOST:PORT or udp:HOST:PORT (listen), tcp:HOST:PORT, or a serial DEVICE,BAUD; "
                       "NAME=URL gives aircraft NAME its own link (repeatable)")
    guide.add_argument("--out", help="folder for guidance.npz and guidance.json")
    guide.add_argument("--port-file", help=argparse.SUPPRESS)
    _add_wind_source_flag(guide)
    guide.set_defaults(handler=_guide)

    run = sub.add_parser("run", help="fly a mission: bridge + guidance over MAVLink, tlogs and summary.json")
    run.add_argument("mission", help="mission TOML file")
    run.add_argument("--out", help="run folder (default runs/MISSION_NAME)")
    run.add_argument("--port", type=int, default=0, help="bridge UDP port on 127.0.0.1 (default: a free one)")
    _add_link_flags(run)
    _add_wind_source_flag(run)
    _add_rerun_flags(run, "where to write the Rerun recording (default RUN_FOLDER/run.rrd)")
    run.add_argument("--no-rerun", action="store_true", help="record nothing for Rerun")
    run.set_defaults(handler=_run)

    plot = sub.add_parser("plot", help="write PNG figures of a run or campaign folder (needs the 'plot' extra)")
    plot.add_argument("dir", metavar="DIR", help="a folder written by formation run, or by formation campaign "
                      "(it holds results.csv): each outcome against each varied key, success maps")
    plot.add_argument("--out", help="folder for the PNG files (default DIR/figures)")
    plot.add_argument("--map", action="append", metavar="KEY_X,KEY_Y", help="a campaign's success map over these "
                      "two varied keys (repeatable; default: every pair of the first three)")
    plot.set_defaults(handler=_plot)
    add_campaign_parser(sub)
    _add_signing_flags({"sitl": sitl, "guide": guide, "run": run})
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``formation`` console script."""
    from guidance.mission.load import MissionError

    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "handler"):
        parser.print_help()
        return 2
    try:
        return args.handler(args)
    except MissionError as err:
        print(str(err), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # the reader went away (e.g. `| head`): stop quietly, as other command-line tools do
        sys.stdout = None
        return 141


if __name__ == "__main__":
    sys.exit(main())
