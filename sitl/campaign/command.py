"""``formation campaign CAMPAIGN.toml``: fly a campaign's variants on Ray (docs/campaigns.md).

Progress goes to stderr (:mod:`sitl.campaign.progress`: runs done of the total, failing,
the time left at the pace so far); a short table of the rows follows at the end. Exit 0 when every run
flew (a run that flew but failed its checks is a row like any other), 1 when some could
not fly, 2 for a bad campaign file or without Ray, 130 when stopped (Ctrl-C or SIGTERM:
the runs done are kept and the same command flies the rest).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from sitl.campaign.progress import CampaignProgress
from sitl.campaign.ray_cluster import RayMissingError
from sitl.campaign.runner import RESULTS_CSV, RESULTS_PARQUET, ROW_NAME, RUNS_DIR, run_campaign
from sitl.campaign.spec import load_campaign

#: Rows shown in the closing table; the rest are in results.csv.
SHOWN_ROWS = 20
#: The exit code of a campaign stopped by Ctrl-C or SIGTERM (128 + SIGINT, as shells report it).
INTERRUPTED_EXIT_CODE = 130


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``formation campaign``."""
    parser.add_argument("campaign", help="campaign TOML file (docs/campaigns.md)")
    parser.add_argument("--out", help="campaign folder (default runs/CAMPAIGN_NAME); runs done there are skipped")
    parser.add_argument("--address", help="an existing Ray cluster's address (default: start Ray on this machine)")
    parser.add_argument("--workers", type=_positive, help="runs at once on this machine (default: its cores)")


def _positive(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number of at least 1, got {text!r}")
    return int(text)


def _number(value: Any) -> str:
    if value is None or value == "":
        return "-"
    return f"{value:.3g}" if isinstance(value, float) else str(value)


def table(rows: list[dict[str, Any]], keys: list[str]) -> str:
    """The first :data:`SHOWN_ROWS` rows: run, the varied keys and the main figures."""
    names = ["run", *keys, "status", "ok", "worst_settled_error_m", "worst_convergence_time_s",
             "min_stall_margin_mps", "min_separation_m"]
    cells = [names] + [[_number(r.get(n)) for n in names] for r in rows[:SHOWN_ROWS]]
    widths = [max(len(c[i]) for c in cells) for i in range(len(names))]
    lines = ["  ".join(c.rjust(w) for c, w in zip(line, widths, strict=True)) for line in cells]
    if len(rows) > SHOWN_ROWS:
        lines.append(f"... and {len(rows) - SHOWN_ROWS} more rows")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Run ``formation campaign``; MissionError (a bad file or variant) is left to the caller."""
    campaign = load_campaign(args.campaign)
    out_dir = Path(args.out) if args.out else Path("runs") / campaign.name
    bar = CampaignProgress(campaign.name)
    try:
        result = run_campaign(campaign, out_dir, address=args.address, workers=args.workers, progress=bar)
    except RayMissingError as err:
        print(str(err), file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        bar.close()
        done = len(list((out_dir / RUNS_DIR).glob(f"*/{ROW_NAME}")))
        print(f"formation campaign: interrupted with {done} of {len(campaign.variants())} runs done in {out_dir}; "
              "the same command flies the rest", file=sys.stderr)
        return INTERRUPTED_EXIT_CODE
    finally:
        bar.close()
    print(table(result.rows, campaign.keys))
    ok = sum(1 for r in result.rows if r.get("ok"))
    print(f"{len(result.rows)} runs ({result.flown} flown now): {ok} passed every check, "
          f"{len(result.rows) - ok - result.failed} flew and failed one, {result.failed} could not fly")
    print(f"results: {out_dir / RESULTS_CSV}, {out_dir / RESULTS_PARQUET}")
    return 0 if result.failed == 0 else 1
