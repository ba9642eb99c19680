"""``formation campaign``: every variant of a campaign flown as a Ray task, one row each.

Each run goes through the same pipeline as ``formation run`` (bridge and guidance over
MAVLink, lockstep), or with ``transport = "in_process"`` the same two in one process
(:mod:`sitl.runs.in_process`): its mission is written to ``OUT/runs/NNNN/mission.toml``
and flown from there, without a recording unless ``keep_rrd``. A run that cannot fly is
a row with its reason, not a crash.
Rows go to ``OUT/results.csv`` and ``OUT/results.parquet`` as runs finish; a run whose
``row.json`` exists is not flown again, so an interrupted campaign resumes
(docs/campaigns.md).
"""

from __future__ import annotations

import csv
import hashlib
import importlib.metadata
import json
import logging
import math
import os
import signal
import threading
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import sitl
from guidance.mission import MissionError
from sitl.campaign import toml_out
from sitl.campaign.parquet import write_parquet
from sitl.campaign.ray_cluster import ray_for
from sitl.campaign.spec import Campaign, Variant
from sitl.mission import load_mission
from sitl.runs import MISSION_COPY, RunError, run_mission, run_mission_in_process

RUNS_DIR = "runs"
ROW_NAME = "row.json"
#: What the campaign in a folder is, checked when the same folder is used again.
CAMPAIGN_RECORD = "campaign.json"
_ABSENT = object()
#: The traceback of a run that failed in a way no check foresaw.
ERROR_NAME = "error.txt"
RESULTS_CSV = "results.csv"
RESULTS_PARQUET = "results.parquet"
#: The figures of a row after the varied parameters, in the tables' column order.
FIGURES = ("status", "reason", "ok", "converged", "worst_settled_error_m", "worst_final_error_m",
           "worst_convergence_time_s", "min_stall_margin_mps", "min_separation_m", "setpoints_rejected",
           "real_time_factor", "wall_time_s")


@dataclass(frozen=True)
class CampaignResult:
    """rows: one per run, by run index; flown: how many were flown now (the rest were done
    before); failed: how many rows say the run could not fly."""

    rows: list[dict[str, Any]]
    flown: int
    failed: int


def run_folder(out_dir: Path, index: int) -> Path:
    """Run ``index``'s folder: ``OUT/runs/NNNN``."""
    return out_dir / RUNS_DIR / f"{index:04d}"


def figures(summary: dict[str, Any]) -> dict[str, Any]:
    """A row's summary figures from summary.json: the worst over followers (formation
    errors in m, convergence time in s, None when a follower never converged), the least
    airspeed margin to stall over every vehicle (m/s), the attitude targets the bridge
    ignored (counted by reason in ``mavlink.ignored``)."""
    vehicles = summary.get("vehicles", [])
    followers = [v for v in vehicles if v.get("parent") is not None]
    times = [v.get("convergence_time_s") for v in followers]
    ignored = summary.get("mavlink", {}).get("ignored")
    return {
        "status": "flown", "reason": "",
        "ok": bool(summary.get("ok")),
        "converged": bool(summary.get("checks", {}).get("converged")),
        "worst_settled_error_m": _worst(v.get("formation_error_rms_m") for v in followers),
        "worst_final_error_m": _worst(v.get("formation_error_final_m") for v in followers),
        "worst_convergence_time_s": None if None in times else _worst(times),
        "min_stall_margin_mps": min((v["min_airspeed_mps"] - v["stall_airspeed_mps"] for v in vehicles), default=None),
        "min_separation_m": summary.get("min_separation_m"),
        "setpoints_rejected": sum(ignored.values()) if isinstance(ignored, dict) else None,
        "real_time_factor": summary.get("real_time_factor"),
        "wall_time_s": summary.get("wall_time_s"),
    }


def failed_figures(reason: str) -> dict[str, Any]:
    """A row's figures for a run that could not fly: none, and why."""
    return dict.fromkeys(FIGURES) | {"status": "failed", "reason": reason}


def _worst(values: Any) -> float | None:
    known = [float(v) for v in values if v is not None]
    return max(known) if known else None


def _head(campaign: Campaign, variant: Variant) -> dict[str, Any]:
    return {"run": variant.index, "sample": variant.sample, "seed": campaign.seed, **variant.parameters}


def _anchored(campaign: Campaign, data: dict[str, Any]) -> dict[str, Any]:
    """The mission data with its file paths made absolute, since the copy lives elsewhere."""
    key_file = data.get("sitl", {}).get("signing_key_file")
    if isinstance(key_file, str) and key_file.strip():
        data["sitl"]["signing_key_file"] = str((Path(campaign.mission_path).parent / key_file).resolve())
    return data


def fly_variant(campaign: Campaign, variant: Variant, out_dir: Path) -> dict[str, Any]:
    """Fly one variant in ``run_folder(out_dir, index)`` and write its row.json; the row."""
    folder = run_folder(out_dir, variant.index)
    folder.mkdir(parents=True, exist_ok=True)
    row = _head(campaign, variant)
    try:
        path = toml_out.write(_anchored(campaign, campaign.data_of(variant)), folder / MISSION_COPY)
        fly = run_mission_in_process if campaign.transport == "in_process" else run_mission
        row |= figures(fly(load_mission(path), folder, rerun=campaign.keep_rrd).summary)
    except (RunError, MissionError, KeyError) as err:
        row |= failed_figures(str(err))
    except Exception as err:  # one run's surprise is its row, not the campaign's end
        (folder / ERROR_NAME).write_text(traceback.format_exc())
        row |= failed_figures(f"unexpected {type(err).__name__}: {err} (traceback in {folder / ERROR_NAME})")
    partial = folder / (ROW_NAME + ".partial")
    partial.write_text(json.dumps(row, indent=1) + "\n")
    partial.replace(folder / ROW_NAME)  # whole or absent: resuming never reads half a row
    return row


def done_rows(out_dir: Path, campaign: Campaign, variants: list[Variant]) -> dict[int, dict[str, Any]]:
    """The rows of the runs already done, by run index. MissionError when a row is not its
    variant's (the folder holds another campaign's runs, or this one's file has changed):
    resuming must never mix two campaigns' rows in one table."""
    found = {}
    for v in variants:
        path = run_folder(out_dir, v.index) / ROW_NAME
        if not path.is_file():
            continue
        row = json.loads(path.read_text())
        for key, value in _head(campaign, v).items():
            if row.get(key, _ABSENT) != value:
                raise MissionError(str(path), [(key, (f"run {v.index} was flown with {key} = {row.get(key)!r}, "
                                                     f"this campaign has {value!r}; expected the same campaign, "
                                                     f"or another --out"))])
        found[v.index] = row
    return found


def check_folder(out_dir: Path, campaign: Campaign) -> None:
    """Write ``OUT/campaign.json`` (what the campaign is: its files, seed, keys, base
    mission's digest, transport) or, when one is there, refuse a campaign that differs from
    it in what sets a run's row (MissionError naming the key)."""
    record = {"name": campaign.name, "campaign_file": str(Path(campaign.path).resolve()),
              "mission_file": str(Path(campaign.mission_path).resolve()), "seed": campaign.seed,
              "samples": campaign.samples, "keys": campaign.keys, "mission_sha256": mission_digest(campaign),
              "transport": campaign.transport, "formation_version": version_of_formation()}
    path = out_dir / CAMPAIGN_RECORD
    if path.is_file():
        before = json.loads(path.read_text())
        for key in ("seed", "keys", "mission_sha256"):
            if before.get(key) != record[key]:
                what = "base mission's content" if key == "mission_sha256" else key
                raise MissionError(str(path), [(key, (f"the runs here were flown with another {what} "
                                                     f"({before.get(key)!r}, now {record[key]!r}); expected the "
                                                     f"same campaign, or another --out"))])
    partial = out_dir / (CAMPAIGN_RECORD + ".partial")
    partial.write_text(json.dumps(record, indent=1) + "\n")
    partial.replace(path)


def mission_digest(campaign: Campaign) -> str:
    """SHA-256 of the base mission's data (keys sorted): its content, not its file's bytes."""
    text = json.dumps(campaign.mission_data, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def version_of_formation() -> str:
    """The installed formation's version, or ``unknown`` when run from a source tree."""
    try:
        return importlib.metadata.version("formation")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def columns(campaign: Campaign) -> list[str]:
    """The tables' columns: run, sample, seed, the varied keys (file order), the figures."""
    return ["run", "sample", "seed", *campaign.keys, *FIGURES]


def write_tables(out_dir: Path, names: list[str], rows: list[dict[str, Any]]) -> None:
    """Write results.csv and results.parquet (each whole, through a temporary file)."""
    partial = out_dir / (RESULTS_CSV + ".partial")
    with partial.open("w", newline="") as file:
        writer = csv.DictWriter(file, names, extrasaction="ignore")
        writer.writeheader()
        writer.writerows({k: _cell(r.get(k)) for k in names} for r in rows)
    partial.replace(out_dir / RESULTS_CSV)
    partial = out_dir / (RESULTS_PARQUET + ".partial")
    write_parquet(partial, names, rows)
    partial.replace(out_dir / RESULTS_PARQUET)


def _cell(value: Any) -> Any:
    if isinstance(value, float) and math.isnan(value):
        return "nan"
    return "" if value is None else value


def _start_ray(ray: Any, address: str | None, workers: int | None) -> bool:
    """Start Ray quietly: this machine's cores (``workers`` of them) or the cluster at
    ``address``; True when this call started it (so it is also shut down here)."""
    if ray.is_initialized():
        return False
    # local workers import this copy of the code, whether or not it is installed
    paths = [str(Path(sitl.__file__).resolve().parents[1]), *filter(None, [os.environ.get("PYTHONPATH")])]
    runtime_env = None if address else {"env_vars": {"PYTHONPATH": os.pathsep.join(paths)}}
    ray.init(address=address or None, num_cpus=None if address else workers, include_dashboard=False,
             logging_level=logging.ERROR, log_to_driver=False, runtime_env=runtime_env)
    return True


def run_campaign(
    campaign: Campaign,
    out_dir: Path,
    address: str | None = None,
    workers: int | None = None,
    progress: Callable[[int, int, int], None] | None = None,
) -> CampaignResult:
    """Check every variant, then fly those not done yet in ``out_dir`` as Ray tasks.

    address: an existing Ray cluster (None: start one on this machine with ``workers``
    CPUs, all its cores by default). progress: called with (runs done, total, failed)
    whenever a run finishes. MissionError before anything flies when a variant cannot be
    a mission; RayMissingError without Ray.
    """
    campaign.check()
    ray = ray_for(local=not address)
    out_dir.mkdir(parents=True, exist_ok=True)
    check_folder(out_dir, campaign)
    variants = campaign.variants()
    rows = done_rows(out_dir, campaign, variants)
    names = columns(campaign)
    todo = [v for v in variants if v.index not in rows]
    show = progress or (lambda done, total, failed: None)
    started = _start_ray(ray, address, workers) if todo else False
    # after Ray's start, which sets its own: a batch system's SIGTERM stops us as Ctrl-C does
    previous = _stop_on_sigterm()
    try:
        task = ray.remote(num_cpus=campaign.cpus_per_run)(fly_variant)
        waiting = {task.remote(campaign, v, out_dir.resolve()): v for v in todo}
        show(len(rows), len(variants), _failed(rows))
        while waiting:
            finished, _ = ray.wait(list(waiting), num_returns=1)
            variant = waiting.pop(finished[0])
            rows[variant.index] = _row_of_task(ray, finished[0], campaign, variant)
            write_tables(out_dir, names, [rows[k] for k in sorted(rows)])
            show(len(rows), len(variants), _failed(rows))
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
        if started:
            ray.shutdown()
    if not todo:
        write_tables(out_dir, names, [rows[k] for k in sorted(rows)])
    return CampaignResult([rows[k] for k in sorted(rows)], len(todo), _failed(rows))


def _stop_on_sigterm() -> Any:
    """Have SIGTERM raise KeyboardInterrupt in the main thread; the handler it replaced
    (None off the main thread, where no handler can be set)."""
    if threading.current_thread() is not threading.main_thread():
        return None

    def interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    return signal.signal(signal.SIGTERM, interrupt)


def _row_of_task(ray: Any, ref: Any, campaign: Campaign, variant: Variant) -> dict[str, Any]:
    """The row a finished task returned; a failed row when the task itself died (its worker
    killed, say), with no row.json written, so the run is flown again on resuming."""
    try:
        return dict(ray.get(ref))
    except Exception as err:
        return _head(campaign, variant) | failed_figures(f"its Ray task failed: {type(err).__name__}: {err}")


def _failed(rows: dict[int, dict[str, Any]]) -> int:
    return sum(1 for r in rows.values() if r.get("status") == "failed")
