"""``formation demo``: the paper's numerical example (Sec. V-A) in process, printed."""

from __future__ import annotations

import argparse

from sitl.inprocess import paper_example


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``formation demo``."""
    parser.add_argument("--duration", type=float, default=400.0, help="simulated seconds (default 400)")


def run(args: argparse.Namespace) -> int:
    """Fly the example for ``args.duration`` s and print its report."""
    record = paper_example.run(args.duration)
    print(paper_example.report(paper_example.summarize(record)))
    return 0
