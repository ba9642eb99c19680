"""How the formation came back after each fault the bridge injected (docs/links-and-faults.md).

A fault is read from the bridge's events (``fault_start`` and ``fault_end``), so faults
from the mission and from the command line count alike. For every follower, its distance
to its slot is taken against the parent it flew at each tick (guidance.npz's links,
docs/leader-loss.md; NaN while it was lost). A follower has recovered from a fault at the
first instant after the fault's end (its start, for a fault that lasts to the end of the
run) from which it stays within the mission's tolerance until the next fault starts or
the run ends; ``recovered_after_s`` is that instant less the fault's end, 0 for a follower
the fault never took out of tolerance, None for one that had not come back.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from guidance.mission import Mission
from sitl.records import GuidanceRecord, Track, Truth, convergence_time, effective_distances, target_distances

#: What a fault's events text starts with: its kind (sitl.bridge.faults.FaultKind's value).
_START, _END = "fault_start", "fault_end"


@dataclass(frozen=True)
class FaultRecovery:
    """One fault and each follower's recovery from it: ``recovered_after_s`` per follower,
    s after ``end_s`` (or after ``start_s`` when it never ended), None when not back."""

    vehicle: str
    kind: str
    start_s: float
    end_s: float | None
    recovered_after_s: dict[str, float | None]

    @property
    def recovered(self) -> bool:
        return all(v is not None for v in self.recovered_after_s.values())


def faults_from_events(events: list[dict[str, Any]]) -> list[tuple[str, str, float, float | None]]:
    """(vehicle, kind, start s, end s or None) of each fault, in start order."""
    open_faults: dict[tuple[str, str], float] = {}
    found: list[tuple[str, str, float, float | None]] = []
    for event in events:
        kind = str(event.get("text", "")).split(" ", 1)[0]
        key = (str(event.get("vehicle")), kind)
        if event.get("kind") == _START:
            open_faults[key] = float(event["time_s"])
        elif event.get("kind") == _END and key in open_faults:
            found.append((*key, open_faults.pop(key), float(event["time_s"])))
    found += [(*key, start, None) for key, start in open_faults.items()]
    return sorted(found, key=lambda f: f[2])


def follower_distances(mission: Mission, truth: Truth, tracks: dict[str, Track],
                       guidance: GuidanceRecord | None) -> dict[str, np.ndarray]:
    """Each follower's distance to its slot at each truth tick, m, against the parent it
    flew; a flown root that followed after a loss (the continued profile) is one too."""
    out = {}
    for name in mission.tree.names:
        effective = effective_distances(name, truth, tracks, guidance) if name in tracks else None
        link = next((k for k in mission.tree.links if k.name == name), None)
        if effective is not None:
            out[name] = effective[0]
        elif link is not None:
            out[name] = target_distances(tracks[link.parent], tracks[name], link.offset.forward_m,
                                         link.offset.right_m)
    return out


def fault_recoveries(mission: Mission, truth: Truth, tracks: dict[str, Track], guidance: GuidanceRecord | None,
                     events: list[dict[str, Any]]) -> list[FaultRecovery]:
    """Every follower's recovery from every fault of the run (see the module docstring)."""
    faults = faults_from_events(events)
    if not faults:
        return []
    distances = follower_distances(mission, truth, tracks, guidance)
    time_s = truth.time_s
    result = []
    for k, (vehicle, kind, start_s, end_s) in enumerate(faults):
        from_s = start_s if end_s is None else end_s
        next_start = min((f[2] for f in faults[k + 1:] if f[2] > from_s), default=np.inf)
        window = (time_s >= from_s) & (time_s < next_start)
        recovered: dict[str, float | None] = {}
        for name, distance in distances.items():
            if not window.any():
                recovered[name] = None
                continue
            back = convergence_time(time_s[window], distance[window], mission.tolerance_m)
            recovered[name] = None if back is None else max(0.0, back - from_s)
        result.append(FaultRecovery(vehicle, kind, start_s, end_s, recovered))
    return result
