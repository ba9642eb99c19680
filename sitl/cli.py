"""The ``formation`` command line."""

from __future__ import annotations

import argparse
import sys
from typing import Sequence


def _demo(args: argparse.Namespace) -> int:
    from sitl import paper_example

    record = paper_example.run(args.duration)
    print(paper_example.report(paper_example.summarize(record)))
    return 0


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
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``formation`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not hasattr(args, "handler"):
        parser.print_help()
        return 2
    return args.handler(args)


if __name__ == "__main__":
    sys.exit(main())
