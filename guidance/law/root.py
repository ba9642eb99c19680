"""The flown root's turn rate, with Theorem 1's heading feedback about its profile's heading.

A follower's turn rate closes around its measured heading (eq. (7)), so whatever a bank
command gets wrong about the turn it flies is corrected by the law. The root flies its
profile and has no such loop: an aircraft whose bank hold turns 0.8 % slower than
g tan(phi) / v would take the whole formation round at 0.992 omega0. This gives it the same
loop with the profile as its target: the reference heading theta_ref(t) is the profile's
turn rate integrated from the root's own heading at its first command, and

    omega = omega0(t) - k2 sigma(2 sin(theta - theta_ref)),

eq. (7) with the intermediate attitude theta_ref and varpi = omega0. A constant turn-rate
error d then leaves a constant heading offset (k2 sigma(2 sin e) = d) and the root turns at
exactly omega0; a root that flies its commands exactly (the unicycle) sees e = 0 and flies
the profile unchanged. Airspeed is not touched.

The heading is compared with the reference of its own instant: a heading measured age_s
before the command meets theta_ref(t - age_s), the reference less the profile's turn over
the age. Against theta_ref(t) a sample one lost packet older would read as omega0 age_s
behind, and every lost telemetry packet would kick the root's turn by k2 sigma(2 omega0 age_s)
(2.4e-3 rad/s per 0.1 s at the default mission's 4.5 deg/s), a wobble its whole formation
follows.
"""

from __future__ import annotations

import math

from guidance.law.profile import LeaderProfile
from guidance.law.se2 import wrap_angle
from guidance.law.tracker import TrackerGains


class RootHeadingHold:
    """The root's (heading-corrected) turn rate for ``profile`` with the heading gain of ``gains``."""

    def __init__(self, profile: LeaderProfile, gains: TrackerGains) -> None:
        self.profile = profile
        self.gains = gains
        self.reference_rad: float | None = None
        self._time_s = 0.0
        self._turn_rate_rps = 0.0

    def turn_rate_rps(self, time_s: float, heading_rad: float, age_s: float = 0.0) -> float:
        """omega at ``time_s`` (s) for the ``heading_rad`` measured ``age_s`` (s, >= 0) before
        it, rad/s; the first call sets the reference to that heading."""
        if not (age_s >= 0.0 and math.isfinite(age_s)):
            raise ValueError(f"a heading's age must be finite and >= 0 s, got {age_s!r}")
        turn_rate = self.profile.sample(time_s).turn_rate_rps
        restart = self.reference_rad is None or time_s < self._time_s
        if not restart:
            assert self.reference_rad is not None
            # trapezoids: exact for the profile's linear ramps
            self.reference_rad += 0.5 * (self._turn_rate_rps + turn_rate) * (time_s - self._time_s)
        self._time_s, self._turn_rate_rps = time_s, turn_rate
        if restart:  # the reference of the heading's instant is the heading
            self.reference_rad = heading_rad + self._turn_since(time_s - age_s)
        assert self.reference_rad is not None
        error = wrap_angle(heading_rad - (self.reference_rad - self._turn_since(time_s - age_s)))
        return turn_rate - self.gains.k2_rps * self.gains.heading_saturation.scalar(2.0 * math.sin(error))

    def _turn_since(self, time_s: float) -> float:
        """The profile's turn from ``time_s`` (s) to the last command, rad, by one trapezoid
        (exact within a linear ramp); 0 from that command on."""
        if time_s >= self._time_s:
            return 0.0
        turn_rate = self.profile.sample(time_s).turn_rate_rps
        return 0.5 * (turn_rate + self._turn_rate_rps) * (self._time_s - time_s)
