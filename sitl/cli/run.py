"""``formation run MISSION``: the bridge and the guidance as two processes over MAVLink on
loopback, then the summary table; exit 0 only when every check passed."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from guidance.command import add_signing_flag, add_wind_source_flag, signing_key
from sitl.cli.options import add_link_flags, add_rerun_flags, command_line_link, rerun_output
from sitl.mission import load_mission
from sitl.runs import RRD_NAME, ProgressBar, RunError, run_mission, table


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``formation run``."""
    parser.add_argument("mission", help="mission TOML file")
    parser.add_argument("--out", help="run folder (default runs/MISSION_NAME)")
    parser.add_argument("--port", type=int, default=0, help="bridge UDP port on 127.0.0.1 (default: a free one)")
    add_link_flags(parser)
    add_wind_source_flag(parser)
    add_rerun_flags(parser, "where to write the Rerun recording (default RUN_FOLDER/run.rrd)")
    parser.add_argument("--no-rerun", action="store_true", help="record nothing for Rerun")
    add_signing_flag(parser, "the mission's [sitl] signing_key_file, else a fresh key written to "
                     "RUN_FOLDER/signing.key; both processes use it")


def run(args: argparse.Namespace) -> int:
    """Fly ``args.mission``, print its summary; 0 when every check passed, else 1 (2: refused)."""
    mission = load_mission(args.mission)
    out_dir = Path(args.out) if args.out else Path("runs") / mission.name
    if args.no_rerun and (args.rrd or args.connect or args.spawn):
        print("formation run: --no-rerun contradicts --rrd, --connect and --spawn", file=sys.stderr)
        return 2
    try:
        command_line_link(mission, args)  # refused here, before anything starts
    except ValueError as err:
        print(f"formation run: {err}", file=sys.stderr)
        return 2
    signing_key(args, mission, "run")  # a bad key file is told before anything starts
    rerun = None if args.no_rerun else rerun_output(args, "run", out_dir / RRD_NAME)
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
