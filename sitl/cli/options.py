"""Command-line options of the simulator's commands: endpoints, the radio and injected
faults (docs/links-and-faults.md) and where a Rerun recording goes (docs/rerun.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from contract import Fault, LinkModel
from guidance.mission import Mission
from sitl.runs import link_and_faults
from sitl.viewer import DEFAULT_CONNECT_URL, RerunOutput, check_connect_url, has_display, viewer_listening


def endpoint(text: str) -> tuple[str, int]:
    """A ``HOST:PORT`` argument as (host, port)."""
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit():
        raise argparse.ArgumentTypeError(f"expected HOST:PORT, got {text!r}")
    return host, int(port)


def add_link_flags(parser: argparse.ArgumentParser) -> None:
    """``--link``, ``--fault`` and ``--mute`` on ``parser``."""
    parser.add_argument("--link", metavar="loss=P,latency_s=S[,jitter_s=S][,seed=N]",
                        help="every aircraft's radio, over the mission's [link] base values (docs/links-and-faults.md)")
    parser.add_argument("--fault", action="append", default=[], metavar="NAME:KIND[=MODE]@START[-END]",
                        help="inject a fault: link_lost, telemetry_lost, commands_lost, mode_change[=RTL|LOITER] "
                        "or engine_out, from START to END s (default: the end) (repeatable)")
    parser.add_argument("--mute", action="append", default=[], metavar="NAME@START-END",
                        help="link-loss drill: no commands reach NAME in that window "
                        "(short for --fault NAME:commands_lost@START-END)")


def command_line_link(mission: Mission, args: argparse.Namespace) -> tuple[LinkModel, tuple[Fault, ...]]:
    """The mission's link and faults with the command line's ``--link``, ``--fault`` and ``--mute``."""
    return link_and_faults(mission, args.link, args.fault, args.mute)


def _rerun_url(text: str) -> str:
    try:
        return check_connect_url(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def add_rerun_flags(parser: argparse.ArgumentParser, rrd_help: str) -> None:
    """``--rrd``, ``--connect`` and ``--spawn`` on ``parser``."""
    parser.add_argument("--rrd", metavar="PATH", help=rrd_help)
    parser.add_argument("--connect", nargs="?", const=DEFAULT_CONNECT_URL, type=_rerun_url, metavar="URL",
                        help=f"stream the recording to a running Rerun viewer (default URL {DEFAULT_CONNECT_URL})")
    parser.add_argument("--spawn", action="store_true",
                        help="start a local Rerun viewer (loopback only) and stream to it; needs a display")


def rerun_output(args: argparse.Namespace, command: str, default_rrd: Path | None) -> RerunOutput | None:
    """The Rerun output the flags ask for (None for none); warns on stderr about a viewer
    that can't be reached or spawned, and carries on with the rest."""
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
