"""The formation root's motion: segments of airspeed and turn rate over time.

Each segment holds (airspeed, turn rate) for its duration; an optional ramp at its start
moves linearly from the previous segment's values, so the root's velocities stay
continuous and their rates are known exactly (Assumption 1: bounded, v0 > 0). After
the last segment its values hold.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Segment:
    """duration_s; airspeed_mps (> 0); turn_rate_rps (right positive); ramp_s: the time
    over which the values blend in from the previous segment (0 = a step)."""

    duration_s: float
    airspeed_mps: float
    turn_rate_rps: float
    ramp_s: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise ValueError(f"segment duration_s must be positive, got {self.duration_s!r}")
        if not (math.isfinite(self.airspeed_mps) and self.airspeed_mps > 0):
            raise ValueError(f"segment airspeed_mps must be positive (Assumption 1), got {self.airspeed_mps!r}")
        if not math.isfinite(self.turn_rate_rps):
            raise ValueError(f"segment turn_rate_rps must be finite, got {self.turn_rate_rps!r}")
        if not (0.0 <= self.ramp_s <= self.duration_s):
            raise ValueError(f"segment ramp_s must lie in [0, duration_s], got {self.ramp_s!r}")


@dataclass(frozen=True)
class ProfileSample:
    """The root's velocities at one time: speed_mps, turn_rate_rps and their rates."""

    speed_mps: float
    turn_rate_rps: float
    acceleration_mps2: float = 0.0
    turn_acceleration_rps2: float = 0.0


@dataclass(frozen=True)
class LeaderProfile:
    """A sequence of segments, starting at time 0."""

    segments: tuple[Segment, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "segments", tuple(self.segments))
        if not self.segments:
            raise ValueError("a leader profile needs at least one segment")
        if self.segments[0].ramp_s != 0.0:
            raise ValueError("the first segment has nothing to ramp from: its ramp_s must be 0")

    @staticmethod
    def constant(airspeed_mps: float, turn_rate_rps: float) -> LeaderProfile:
        """A profile that holds one (v0, omega0) forever."""
        return LeaderProfile((Segment(1.0, airspeed_mps, turn_rate_rps),))

    @property
    def duration_s(self) -> float:
        """Total length of the segments, s."""
        return sum(s.duration_s for s in self.segments)

    def sample(self, time_s: float) -> ProfileSample:
        """(v0, omega0, v0', omega0') at ``time_s``."""
        start = 0.0
        previous: Segment | None = None
        for segment in self.segments:
            end = start + segment.duration_s
            if time_s < end:
                into = time_s - start
                if previous is not None and segment.ramp_s > 0 and into < segment.ramp_s:
                    f = max(into, 0.0) / segment.ramp_s
                    dv = segment.airspeed_mps - previous.airspeed_mps
                    dw = segment.turn_rate_rps - previous.turn_rate_rps
                    return ProfileSample(
                        previous.airspeed_mps + f * dv,
                        previous.turn_rate_rps + f * dw,
                        dv / segment.ramp_s,
                        dw / segment.ramp_s,
                    )
                return ProfileSample(segment.airspeed_mps, segment.turn_rate_rps)
            start = end
            previous = segment
        last = self.segments[-1]
        return ProfileSample(last.airspeed_mps, last.turn_rate_rps)

    def steady_points(self) -> Iterator[ProfileSample]:
        """Every (v0, omega0) the profile holds or passes through: segment values and,
        along each ramp, a few intermediate points (the ramps are linear in both)."""
        previous: Segment | None = None
        for segment in self.segments:
            if previous is not None and segment.ramp_s > 0:
                for k in range(1, 16):
                    f = k / 16
                    yield ProfileSample(
                        previous.airspeed_mps + f * (segment.airspeed_mps - previous.airspeed_mps),
                        previous.turn_rate_rps + f * (segment.turn_rate_rps - previous.turn_rate_rps),
                    )
            yield ProfileSample(segment.airspeed_mps, segment.turn_rate_rps)
            previous = segment


def speed_ratio_is_constant(points: Sequence[ProfileSample], rel_tol: float = 1e-9) -> bool:
    """True when v0/omega0 is one constant over ``points`` (never omega0 = 0)."""
    ratios = []
    for p in points:
        if p.turn_rate_rps == 0.0:
            return False
        ratios.append(p.speed_mps / p.turn_rate_rps)
    return all(math.isclose(r, ratios[0], rel_tol=rel_tol) for r in ratios)
