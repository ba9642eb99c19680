"""Command-line options the guidance shares with the simulator's commands: the MAVLink
signing key (docs/security.md) and the wind source (docs/mavlink.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from contract.wire.signing import KeyFileError, read_key_file
from guidance.mission.schema import Mission
from guidance.motion.wind import WindSource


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
