"""How old each aircraft's telemetry is, when the command being computed will act, and the
motions moved forward to that time (docs/paper.md §10).

Each sample's age is the tick time less its time_boot_ms. In lockstep both are simulation
time, so the age is exact: the downlink's delay, plus the ticks the sample has waited. On
the guidance's own clock the aircraft's clock has an unknown offset; it is taken as the
smallest apparent age of its recent samples, so the ages are those beyond the least
delayed sample (the link's constant part is not seen there, its jitter and its losses are).

The uplink's delay cannot be seen from the guidance. Each aircraft's one-way delay is
estimated as the median of the ages its recent samples had on arrival, and the link is
taken as symmetric: a command sent now acts that much later. Every motion the law uses is
predicted (:func:`guidance.motion.prediction.predict_motion`) to one time, the tick plus the
largest of the aircraft's delays, so a follower and its parent are compared at the same
instant. A sample older than ``stale_s`` is not used at all: no follower computes against
it, and an aircraft whose own sample is stale gets no new command (it holds the last one).
"""

from __future__ import annotations

import math
import statistics
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from guidance.guide.recorder import GuideResult
from guidance.guide.telemetry import AircraftTelemetry
from guidance.law import FormationController, Link, Motion
from guidance.motion import predict_motion

#: A sample older than this, s, is not flown against. At 10-20 Hz telemetry that is 10-20
#: samples lost in a row, or a latency twice the longest the link model is measured with;
#: over it the parent's arc predicted with its estimated rates stays within a metre
#: (docs/paper.md §10), and it is half of the leader-loss timeout, so a follower stops
#: flying against a silent parent before the parent is declared lost.
STALE_S = 1.0
#: Upper bound of a one-way delay estimate, s: the longest latency the formation is
#: measured with. A longer estimate would extrapolate every aircraft's rates further than
#: they are known; it says the link is not one to fly close formation on.
DELAY_BOUND_S = 0.5
#: Samples the delay's median is taken over (about 2 s of telemetry at 10 Hz).
DELAY_SAMPLES = 21
#: Samples the clock offset's minimum is taken over on the guidance's own clock.
OFFSET_SAMPLES = 100
#: time_boot_ms's resolution, s: a younger age is none.
AGE_RESOLUTION_S = 0.001


@dataclass
class LinkAge:
    """One aircraft's telemetry ages: those of its samples on arrival (``arrivals``, s), the
    apparent ones for the clock offset (``apparent``, s), and its last sample's time."""

    arrivals: deque[float] = field(default_factory=lambda: deque(maxlen=DELAY_SAMPLES))
    apparent: deque[float] = field(default_factory=lambda: deque(maxlen=OFFSET_SAMPLES))
    last_sample_s: float | None = None

    def offset_s(self, synchronized: bool) -> float:
        """The aircraft's clock less the tick's, s: 0 in lockstep, else the least apparent age."""
        return 0.0 if synchronized or not self.apparent else min(self.apparent)

    def delay_s(self, bound_s: float) -> float:
        """The median age on arrival, s, within [0, ``bound_s``] (0 before any sample)."""
        return min(bound_s, statistics.median(self.arrivals)) if self.arrivals else 0.0


class LatencyCompensation:
    """Per aircraft telemetry ages and delays; the motions the law is given, predicted to
    the time its commands act (``stale_s``, ``delay_bound_s``: see :data:`STALE_S`,
    :data:`DELAY_BOUND_S`)."""

    def __init__(self, stale_s: float = STALE_S, delay_bound_s: float = DELAY_BOUND_S) -> None:
        if not (stale_s > 0 and delay_bound_s >= 0):
            raise ValueError(f"stale_s must be > 0 and delay_bound_s >= 0, got {stale_s!r}, {delay_bound_s!r}")
        self.stale_s = stale_s
        self.delay_bound_s = delay_bound_s
        self.links: dict[str, LinkAge] = {}
        #: Aircraft-ticks a motion was withheld as stale.
        self.stale_motions = 0
        #: Per aircraft, the age of its newest sample at the last tick, s (for a parent's silence).
        self.ages: dict[str, float] = {}

    def observe(self, name: str, tick_s: float, sample_s: float, synchronized: bool) -> float:
        """The age at ``tick_s`` of ``name``'s sample taken at ``sample_s`` (s of its clock),
        recording it as an arrival when the sample is new."""
        link = self.links.setdefault(name, LinkAge())
        if link.last_sample_s is None or sample_s > link.last_sample_s:
            link.last_sample_s = sample_s
            link.apparent.append(tick_s - sample_s)
            link.arrivals.append(self._clean(tick_s - sample_s - link.offset_s(synchronized)))
        return self._clean(tick_s - sample_s - link.offset_s(synchronized))

    def delay_s(self, name: str) -> float:
        """``name``'s estimated one-way delay, s (0 before it has been heard)."""
        link = self.links.get(name)
        return 0.0 if link is None else link.delay_s(self.delay_bound_s)

    def lead_s(self) -> float:
        """How long after the tick the commands being computed act, s: the largest delay."""
        return max((link.delay_s(self.delay_bound_s) for link in self.links.values()), default=0.0)

    def motions_at_action(
        self, tick_s: float, motions: Mapping[str, Motion], controller: FormationController, synchronized: bool,
        links: Sequence[Link] | None = None,
    ) -> dict[str, Motion]:
        """``motions`` (the law's input at ``tick_s``) without the stale ones, the parents'
        with their (v', omega') estimated by ``controller`` from their sample times, each
        predicted to when the commands act. ``synchronized``: the tick and time_boot_ms are
        one clock (lockstep). ``links``: the links flown (default the tree's; after a loss,
        :mod:`guidance.law.reparent`'s), which say who is a parent."""
        ages = self.ages = {}
        for name, motion in motions.items():
            if motion.sample_time_s is not None:
                ages[name] = self.observe(name, tick_s, motion.sample_time_s, synchronized)
        lead = self.lead_s()
        parents = {link.parent for link in (controller.spec.tree.links if links is None else links)}
        out = {}
        for name, motion in motions.items():
            age = ages.get(name, 0.0)
            if age > self.stale_s:
                self.stale_motions += 1
                continue
            rated = controller.with_rates(name, tick_s, motion) if name in parents else motion
            out[name] = predict_motion(rated, age + lead)
        return out

    def report(self, result: GuideResult, telemetry: Mapping[str, AircraftTelemetry]) -> None:
        """Fill ``result``'s counters: reordered and repeated telemetry, stale motions, and
        each aircraft's delay estimate."""
        result.telemetry_reordered = sum(t.reordered for t in telemetry.values())
        result.telemetry_repeated = sum(t.repeated for t in telemetry.values())
        result.telemetry_unplaced = sum(t.unplaced for t in telemetry.values())
        result.stale_motions = self.stale_motions
        result.link_delay_s = {name: self.delay_s(name) for name in self.links}

    @staticmethod
    def _clean(age_s: float) -> float:
        """An age, s, with what time_boot_ms cannot resolve (and clock rounding below 0) as none."""
        return age_s if age_s >= AGE_RESOLUTION_S and math.isfinite(age_s) else 0.0
