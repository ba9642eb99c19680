"""Campaigns: many variants of one mission, each a run, flown as Ray tasks
(docs/campaigns.md). Ray and pyarrow (the ``campaign`` extra) are loaded by
:mod:`sitl.campaign.ray_cluster` (when a campaign starts) and :mod:`sitl.campaign.parquet` alone.
"""

from sitl.campaign.progress import LOG_INTERVAL_S, CampaignProgress, duration_text
from sitl.campaign.ray_cluster import ray_for
from sitl.campaign.runner import (
    CAMPAIGN_RECORD,
    FIGURES,
    RESULTS_CSV,
    ROW_NAME,
    columns,
    figures,
    fly_variant,
    run_campaign,
    run_folder,
    write_tables,
)
from sitl.campaign.spec import TRANSPORTS, Campaign, load_campaign, set_dotted
from sitl.campaign.toml_out import dumps, write

__all__ = [
    "CAMPAIGN_RECORD",
    "FIGURES",
    "LOG_INTERVAL_S",
    "RESULTS_CSV",
    "ROW_NAME",
    "TRANSPORTS",
    "Campaign",
    "CampaignProgress",
    "columns",
    "dumps",
    "duration_text",
    "figures",
    "fly_variant",
    "load_campaign",
    "ray_for",
    "run_campaign",
    "run_folder",
    "set_dotted",
    "write",
    "write_tables",
]
