"""What a run leaves in its folder and how it is read back: the truth record of every
vehicle at every tick, the tlogs, bridge.json (events, counters, result), and the run's
members as time series with the formation geometry over them (targets, errors, the tree in
force at each tick). Imports :mod:`sitl.radio`, :mod:`aircraft`, :mod:`guidance` and
:mod:`contract`.
"""

from sitl.records.outcome import BridgeCounters, BridgeEvent, BridgeResult, Ignored
from sitl.records.records import RunRecords, check_record_names
from sitl.records.tlog import TlogWriter, tlog_timestamp_us
from sitl.records.tracks import (
    GuidanceRecord,
    Track,
    adjoint_targets,
    convergence_time,
    effective_distances,
    error_statistics,
    final_parent,
    follower_figures,
    load_guidance_record,
    member_tracks,
    relative_positions,
    settled_start,
    target_distances,
    virtual_track,
    wind_errors,
    wind_rms_error_mps,
)
from sitl.records.truth import ARRAY_FIELDS, Truth, TruthRecorder, load_truth

__all__ = [
    "ARRAY_FIELDS",
    "BridgeCounters",
    "BridgeEvent",
    "BridgeResult",
    "GuidanceRecord",
    "Ignored",
    "RunRecords",
    "TlogWriter",
    "Track",
    "Truth",
    "TruthRecorder",
    "adjoint_targets",
    "check_record_names",
    "convergence_time",
    "effective_distances",
    "error_statistics",
    "final_parent",
    "follower_figures",
    "load_guidance_record",
    "load_truth",
    "member_tracks",
    "relative_positions",
    "settled_start",
    "target_distances",
    "tlog_timestamp_us",
    "virtual_track",
    "wind_errors",
    "wind_rms_error_mps",
]
