"""Runs per wall-clock minute of a campaign on local Ray with 1 and 2 workers, and Ray's start-up.

The campaign is flown into a fresh folder per repeat, alternating 1 and 2 workers (and,
when asked, the transports) so machine noise hits all alike; each figure counts the whole
command (Ray's start and shut-down included), and Ray's start-up alone is timed on its own
before. ``--samples S`` flies the campaign's first S samples at every grid point (each
sample's draws depend on the seed and its index alone, so these are the campaign's own
runs). Medians over the repeats. Prints one JSON object:

    {"campaign": .., "runs": N, "ray_start_s": ..,
     "TRANSPORT": {"runs_per_min": {"1": .., "2": ..}, "speedup": ..,
                   "cpu_s_per_run": {"1": .., "2": ..}}, ...}

cpu_s_per_run is the CPU time of the machine over the campaign (every process: Ray's,
the runs', this one) per run, from /proc/stat.

Usage: python benchmarks/campaign_workers.py CAMPAIGN.toml [--samples S] [--repeats N]
       [--transports mavlink,in_process] [--out DIR]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from sitl.campaign import TRANSPORTS, Campaign, load_campaign, ray_for, run_campaign


def ray_start_s() -> float:
    """Wall time of a quiet local ``ray.init`` (as the campaign starts it), s."""
    ray = ray_for(local=True)  # on the loopback address, as the campaign starts it
    start = time.perf_counter()
    ray.init(num_cpus=1, include_dashboard=False, logging_level=logging.ERROR, log_to_driver=False)
    elapsed = time.perf_counter() - start
    ray.shutdown()
    return elapsed


def machine_cpu_s() -> float:
    """CPU seconds every process of the machine has used (user, nice, system), s."""
    fields = Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:4]
    return sum(int(f) for f in fields) / os.sysconf("SC_CLK_TCK")


def fly(campaign: Campaign, out: Path, workers: int) -> tuple[float, float]:
    """Wall and machine CPU seconds of flying ``campaign`` into a fresh ``out``."""
    shutil.rmtree(out, ignore_errors=True)
    cpu, start = machine_cpu_s(), time.perf_counter()
    run_campaign(campaign, out, workers=workers)
    return time.perf_counter() - start, machine_cpu_s() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("campaign")
    parser.add_argument("--samples", type=int, help="fly the first S samples (default: all)")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--transports", default="", help="comma-separated (default: the campaign's own)")
    parser.add_argument("--out", help="scratch folder (default: a temporary one)")
    args = parser.parse_args()
    base = load_campaign(args.campaign)
    if args.samples:
        base = dataclasses.replace(base, samples=args.samples)
    transports = [t for t in args.transports.split(",") if t] or [base.transport]
    unknown = sorted(set(transports) - set(TRANSPORTS))
    if unknown:
        parser.error(f"unknown transport(s) {unknown}; expected some of {list(TRANSPORTS)}")
    scratch = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="campaign-bench-"))
    starts = [ray_start_s() for _ in range(args.repeats)]
    runs = len(base.variants())
    walls: dict[tuple[str, int], list[float]] = {(t, w): [] for t in transports for w in (1, 2)}
    cpus: dict[tuple[str, int], list[float]] = {k: [] for k in walls}
    for repeat in range(args.repeats):
        for transport, workers in walls:
            out = scratch / f"{transport}_w{workers}_{repeat}"
            wall, cpu = fly(dataclasses.replace(base, transport=transport), out, workers)
            walls[transport, workers].append(wall)
            cpus[transport, workers].append(cpu)
    report: dict = {"campaign": base.path, "runs": runs, "repeats": args.repeats,
                    "ray_start_s": statistics.median(starts)}
    for transport in transports:
        rate = {str(w): runs / statistics.median(walls[transport, w]) * 60.0 for w in (1, 2)}
        report[transport] = {"runs_per_min": rate, "speedup": rate["2"] / rate["1"],
                             "cpu_s_per_run": {str(w): statistics.median(cpus[transport, w]) / runs for w in (1, 2)}}
    print(json.dumps(report))


if __name__ == "__main__":
    main()
