"""Runs per wall-clock minute of a campaign on local Ray with 1 and 2 workers, and Ray's start-up.

The campaign is flown into a fresh folder per repeat, alternating 1 and 2 workers so
machine noise hits both; each figure counts the whole command (Ray's start and shut-down
included), and Ray's start-up alone is timed on its own before. Medians over the repeats.
Prints one JSON object:

    {"campaign": .., "runs": N, "ray_start_s": .., "runs_per_min": {"1": .., "2": ..}, "speedup": ..}

Usage: python benchmarks/campaign_workers.py CAMPAIGN.toml [--repeats N] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import logging
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import ray

from sitl.campaign.runner import run_campaign
from sitl.campaign.spec import load_campaign


def ray_start_s() -> float:
    """Wall time of a quiet local ``ray.init`` (as the campaign starts it), s."""
    start = time.perf_counter()
    ray.init(num_cpus=1, include_dashboard=False, logging_level=logging.ERROR, log_to_driver=False)
    elapsed = time.perf_counter() - start
    ray.shutdown()
    return elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("campaign")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--out", help="scratch folder (default: a temporary one)")
    args = parser.parse_args()
    campaign = load_campaign(args.campaign)
    scratch = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="campaign-bench-"))
    starts = [ray_start_s() for _ in range(args.repeats)]
    rates: dict[int, list[float]] = {1: [], 2: []}
    runs = len(campaign.variants())
    for repeat in range(args.repeats):
        for workers in rates:
            out = scratch / f"w{workers}_{repeat}"
            shutil.rmtree(out, ignore_errors=True)
            start = time.perf_counter()
            run_campaign(campaign, out, workers=workers)
            rates[workers].append(runs / (time.perf_counter() - start) * 60.0)
    median = {str(w): statistics.median(r) for w, r in rates.items()}
    print(json.dumps({"campaign": campaign.path, "runs": runs, "ray_start_s": statistics.median(starts),
                      "runs_per_min": median, "speedup": median["2"] / median["1"]}))


if __name__ == "__main__":
    main()
