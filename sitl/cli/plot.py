"""``formation plot DIR``: PNG figures of a run folder or a campaign folder."""

from __future__ import annotations

import argparse

from sitl.plots import plot_command


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``formation plot``."""
    parser.add_argument("dir", metavar="DIR", help="a folder written by formation run, or by formation campaign "
                        "(it holds results.csv): each outcome against each varied key, success maps")
    parser.add_argument("--out", help="folder for the PNG files (default DIR/figures)")
    parser.add_argument("--map", action="append", metavar="KEY_X,KEY_Y", help="a campaign's success map over these "
                        "two varied keys (repeatable; default: every pair of the first three)")


def run(args: argparse.Namespace) -> int:
    """Write the figures; the exit code."""
    return plot_command(args.dir, args.out, args.map)
