"""``formation guide MISSION --connect [NAME=]URL``: the guidance process a real fleet runs,
against ArduPlane SITL, real aircraft or ``formation sitl``. It needs neither JSBSim nor
Rerun: nothing here imports the simulator. The options it shares with the simulator's
commands (the signing key, docs/security.md; the wind source, docs/mavlink.md) are here too."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from contract.wire import GuidanceEnd, KeyFileError, read_key_file, write_port_file
from guidance.guide import (
    COULD_NOT_FLY_EXIT_CODE,
    ConnectPlan,
    GuidanceClient,
    HandshakeError,
    LinkError,
    parse_link,
    plan_connections,
    split_named,
)
from guidance.mission import Mission, load_mission
from guidance.motion import WindSource

#: The exit code of a guidance that lost contact with its aircraft.
LOST_CONTACT_EXIT_CODE = 3


def add_signing_flag(parser: argparse.ArgumentParser, default: str = "the mission's [sitl] signing_key_file") -> None:
    """``--signing-key FILE`` on ``parser``; ``default`` says what is used without it."""
    parser.add_argument("--signing-key", metavar="FILE", help="MAVLink 2 signing key file: a one-line "
                        f"passphrase, as MAVProxy's `signing key` takes it (default: {default}; docs/security.md)")


def signing_key(args: argparse.Namespace, mission: Mission, command: str) -> bytes | None:
    """The key ``--signing-key`` or the mission's ``[sitl] signing_key_file`` (relative to
    the mission file) names, None for neither; SystemExit(2) with the file named if bad."""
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


def add_wind_source_flag(parser: argparse.ArgumentParser) -> None:
    """``--wind-source`` on ``parser``: one of :class:`~guidance.motion.wind.WindSource`."""
    parser.add_argument("--wind-source", choices=[s.value for s in WindSource], default=None,
                        help="each aircraft's wind: its WIND message while fresh, else an estimate from airspeed, "
                        "yaw and ground velocity (auto); only one of them; none (calm: the heading is the course "
                        "over ground); or gusts (auto, the gusts WIND lags filled in from the nose, for "
                        "turbulence). Default: the mission's [guidance] wind_source, else auto")


def _connect_url(text: str) -> str:
    """A ``--connect`` value: a pymavlink connection string, or NAME=URL."""
    try:
        parse_link(split_named(text)[1])
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return text


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``formation guide``."""
    parser.add_argument("mission", help="mission TOML file")
    parser.add_argument("--connect", type=_connect_url, action="append", required=True, metavar="[NAME=]URL",
                        help="pymavlink connection string: udpout:HOST:PORT (send to the bridge or a SITL), "
                        "udpin:HOST:PORT or udp:HOST:PORT (listen), tcp:HOST:PORT, or a serial DEVICE,BAUD; "
                        "NAME=URL gives aircraft NAME its own link (repeatable)")
    parser.add_argument("--out", help="folder for guidance.npz and guidance.json")
    parser.add_argument("--port-file", help=argparse.SUPPRESS)
    add_wind_source_flag(parser)
    add_signing_flag(parser)


def guidance_client(
    mission: Mission, plan: ConnectPlan, out_dir: Path | None, wind_source: str | None = None,
    links: Sequence[GuidanceEnd] | None = None,
) -> GuidanceClient:
    """The guidance client of ``mission`` over ``plan``'s links (or ``links``, already open),
    writing guidance.npz and guidance.json into ``out_dir``; wind_source: a
    :class:`WindSource` value (auto, message, estimate, none or gusts; None: the mission's)."""
    source = mission.wind_source if wind_source is None else WindSource(wind_source)
    return GuidanceClient(mission, plan, out_dir, wind_source=source, links=links)


def run(args: argparse.Namespace) -> int:
    """Fly ``args.mission`` over the ``--connect`` links until it ends; the exit code."""
    mission = load_mission(args.mission)
    try:
        key = signing_key(args, mission, "guide")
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
        return LOST_CONTACT_EXIT_CODE
    return 0
