"""The closest approach of two flown vehicles over a run, from the simulator's truth,
against the mission's minimum separation (docs/formations.md, "Separation")."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sitl.records import Truth


@dataclass(frozen=True)
class Separation:
    """The closest two flown vehicles came over the whole run, join-up included, against
    the mission's limit: a and b, distance_m apart in 3-D, m, at time_s, s; limit_m, m
    ([mission] min_separation_m, 0 for none)."""

    limit_m: float
    a: str
    b: str
    distance_m: float
    time_s: float

    @property
    def ok(self) -> bool:
        """Whether the pair stayed at least limit_m apart."""
        return self.distance_m >= self.limit_m

    def failure_line(self) -> str:
        """The summary table's line saying which pair came how close, and when."""
        return (f"separation: {self.a} and {self.b} came {self.distance_m:.1f} m apart at t = {self.time_s:.1f} s, "
                f"closer than min_separation_m = {self.limit_m:.1f} m")


def closest_approach(truth: Truth, limit_m: float) -> Separation | None:
    """The closest any two flown vehicles came at any recorded tick, in 3-D, against
    ``limit_m``, m (None for a single vehicle or an empty record)."""
    if len(truth.names) < 2 or not len(truth.time_s):
        return None
    p = np.stack([truth.north_m, truth.east_m, truth.altitude_m], axis=2)  # (ticks, vehicles, 3)
    best = (math.inf, 0, 0, 0)
    for i in range(p.shape[1] - 1):  # one vehicle against the rest: a large fleet's (ticks, n, n) array is big
        gaps = np.linalg.norm(p[:, i + 1:, :] - p[:, i:i + 1, :], axis=2)  # (ticks, vehicles after i)
        tick, k = (int(x) for x in np.unravel_index(int(np.argmin(gaps)), gaps.shape))
        if gaps[tick, k] < best[0]:
            best = (float(gaps[tick, k]), i, i + 1 + k, tick)
    distance_m, i, j, tick = best
    return Separation(limit_m, str(truth.names[i]), str(truth.names[j]), distance_m, float(truth.time_s[tick]))
