"""``formation parm MISSION [--vehicle NAME] [--version V] [--channel N] [--out DIR]``: the
ArduPlane parameter file of each aircraft of a mission (:mod:`guidance.parameters.arduplane`).

With ``--vehicle`` and no ``--out`` the file goes to stdout, as a generator's output does
(``formation parm M --vehicle lead > lead.parm``); otherwise each file is
``DIR/<vehicle>.parm``, DIR by default ``parms/<mission name>`` under the current folder.
Needs neither JSBSim nor Rerun."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from contract.wire import LATEST_STABLE, VERSIONS, ArduPlaneVersion, arduplane_version
from guidance.mission import load_mission
from guidance.parameters.arduplane import ParameterFile, flown_by_arduplane, parameter_file

#: The MAVLink channel whose stream rates the file sets by default: SERIAL1 on ArduPlane SITL
#: (TCP 5762 + 10 x instance), where docs/arduplane-sitl.md connects the guidance; channel 0
#: is the console MAVProxy, which sets its own rates when it connects.
DEFAULT_CHANNEL = 1


def _version(text: str) -> ArduPlaneVersion:
    try:
        return arduplane_version(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _channel(text: str) -> int:
    try:
        channel = int(text)
    except ValueError:
        channel = -1
    if channel < 0:
        raise argparse.ArgumentTypeError(f"expected a MAVLink channel number, 0 or more, got {text!r}")
    return channel


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``formation parm``."""
    parser.add_argument("mission", help="mission TOML file")
    parser.add_argument("--vehicle", metavar="NAME", help="one aircraft's file, to stdout unless --out is given "
                        "(default: every aircraft's, into --out)")
    parser.add_argument("--version", type=_version, default=VERSIONS[LATEST_STABLE], metavar="V",
                        help=f"ArduPlane version whose parameter names to write: {', '.join(VERSIONS)} "
                        f"(a release such as 4.6.2 is its major.minor; default {LATEST_STABLE}, the latest stable)")
    parser.add_argument("--channel", type=_channel, default=DEFAULT_CHANNEL, metavar="N",
                        help="MAVLink channel whose stream rates to set: the n-th serial port with a MAVLink "
                        f"protocol, counted from 0 (default {DEFAULT_CHANNEL}: SERIAL1, the guidance's port "
                        "on ArduPlane SITL)")
    parser.add_argument("--out", metavar="DIR", help="folder for <vehicle>.parm files "
                        "(default: parms/<mission name>; with --vehicle: stdout)")


def run(args: argparse.Namespace) -> int:
    """Write the parameter files of ``args.mission``; the exit code."""
    mission = load_mission(args.mission)
    flown = flown_by_arduplane(mission)
    if args.vehicle is not None:
        names = [args.vehicle]
        if args.vehicle not in {v.name for v in flown}:
            known = ", ".join(v.name for v in flown) or "none"
            unicycle = " is an ideal unicycle, which no ArduPlane flies;" if any(
                v.name == args.vehicle for v in mission.vehicles) else " is no vehicle of this mission;"
            print(f"formation parm: --vehicle {args.vehicle!r}{unicycle} expected one of: {known}", file=sys.stderr)
            return 2
    else:
        names = [v.name for v in flown]
        if not names:
            print(f"formation parm: {mission.path}: no vehicle flies an ArduPlane (all are unicycles)", file=sys.stderr)
            return 2
    files = [parameter_file(mission, name, args.version, args.channel) for name in names]
    if args.vehicle is not None and args.out is None:
        sys.stdout.write(files[0].text())
        return 0
    out_dir = Path(args.out) if args.out is not None else Path("parms") / mission.name
    return _write(files, out_dir)


def _write(files: list[ParameterFile], out_dir: Path) -> int:
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        for parameters in files:
            path = out_dir / f"{parameters.vehicle}.parm"
            path.write_text(parameters.text(), encoding="utf-8")
            print(path)
    except OSError as err:
        print(f"formation parm: --out {out_dir}: cannot write: {err.strerror or err}", file=sys.stderr)
        return 2
    return 0
