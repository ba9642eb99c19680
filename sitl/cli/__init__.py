"""The ``formation`` command line. Each subcommand lives in the module that owns its role
and is imported only when it runs (:data:`COMMANDS`): ``formation guide`` and
``formation parm`` load the guidance alone, never the simulator, so they run where JSBSim
and Rerun are not installed.

A command module offers ``add_arguments(parser)`` and ``run(args) -> int``.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from types import ModuleType

from guidance.mission import MissionError

__all__ = ["COMMANDS", "MissingExtraError", "main"]

#: Subcommand -> (module that implements it, one-line help). The command line's only lazy
#: imports: a command's module (and JSBSim or matplotlib behind it) is imported when that
#: command runs, so start-up stays short and the guidance stays simulator-free. (Rerun and
#: Ray load later still, on first use, in their adapters: docs/architecture.md, "Imports".)
COMMANDS: dict[str, tuple[str, str]] = {
    "demo": ("sitl.cli.demo", "fly the paper's numerical example (Sec. V-A) in process and print it"),
    "validate": ("sitl.cli.validate", "check a mission file without flying it"),
    "sitl": ("sitl.cli.bridge", "host a mission's vehicles as MAVLink systems (the SITL bridge)"),
    "guide": ("guidance.command", "run the formation guidance against a MAVLink endpoint"),
    "parm": ("guidance.parameters.command", "write each aircraft's ArduPlane parameter file (.parm) for a mission"),
    "run": ("sitl.cli.run", "fly a mission: bridge + guidance over MAVLink, tlogs and summary.json"),
    "plot": ("sitl.cli.plot", "write PNG figures of a run or campaign folder (needs the 'plot' extra)"),
    "campaign": ("sitl.campaign.command", ("fly every variant of a campaign file on Ray (needs the 'campaign' "
                                           "extra): results.csv and results.parquet")),
}
_DESCRIPTION = ("Fixed-wing formation guidance over MAVLink: the SE(2) forward-motion tracker, "
                "adjoint orbits and tree formations, flown against JSBSim or ideal unicycles.")


#: What each extra brings, for a command whose module needs a package that is not installed.
EXTRA_OF = {"jsbsim": "sim", "rerun": "sim", "matplotlib": "plot", "ray": "campaign", "pyarrow": "campaign"}


class MissingExtraError(RuntimeError):
    """A command needs a package of an extra that is not installed."""


def _command_module(name: str) -> ModuleType:
    """The module of command ``name``; MissingExtraError naming the extra to install when
    it needs a package that is not there (``pip install formation`` is the guidance alone)."""
    try:
        return importlib.import_module(COMMANDS[name][0])
    except ModuleNotFoundError as err:
        package = (err.name or "").split(".")[0]
        if package not in EXTRA_OF:
            raise
        raise MissingExtraError(f"formation {name} needs {package}, which is not installed: "
                                f"pip install 'formation[{EXTRA_OF[package]}]'") from None


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser: every subcommand listed, the arguments of ``command`` (when given) added."""
    parser = argparse.ArgumentParser(prog="formation", description=_DESCRIPTION)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (_, help_text) in COMMANDS.items():
        subparser = sub.add_parser(name, help=help_text, description=help_text)
        if name == command:
            _command_module(name).add_arguments(subparser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``formation`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    try:
        parser = build_parser(command if command in COMMANDS else None)
    except MissingExtraError as err:
        print(str(err), file=sys.stderr)
        return 2
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        return int(_command_module(args.command).run(args))
    except MissionError as err:
        print(str(err), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        # the reader went away (e.g. `| head`): stop quietly, as other command-line tools do
        sys.stdout = None
        return 141
