"""A vehicle's turn rate from its measured track: the direction of its velocity over time.

An autopilot's body yaw rate r is not the turn rate of eq. (1): in a banked turn r is
about psi' cos(phi), 13 % low at 30 degrees of bank. The track's direction
chi = atan2(v_east, v_north) turns at the rate the formation law means, so guidance
takes omega as the slope of chi over the samples of the last ``window_s`` seconds
(:class:`guidance.law.rates.RateEstimator`), with chi unwrapped so a track that crosses
+-pi does not jump by 2 pi. Samples are stamped with the time they were measured and
may come at irregular intervals, with gaps: across a gap longer than the window the rate
is the secant of the unwrapped track (its turn count is right while the vehicle turns less
than pi in the gap, far longer than any gap a parent is still followed across), and after
a silence too long to bridge the last estimate stands until a second sample comes. In wind,
feed it the velocity through the air (ground velocity less the wind, :mod:`guidance.motion.wind`):
the unicycle's omega is the rate of the air-relative track, which a constant wind leaves
alone but which the course over ground does not follow (its rate varies around a turn).
"""

from __future__ import annotations

import math

from guidance.law import RateEstimator, wrap_angle


class TrackRateEstimator:
    """Turn rate (rad/s, right positive) of a velocity's direction over a sliding window.

    min_speed_mps: below this ground speed the direction is noise, and the sample is
    skipped (the last estimate stands).
    """

    def __init__(self, window_s: float = 0.5, min_speed_mps: float = 1e-6) -> None:
        self._rate = RateEstimator(window_s)
        self.min_speed_mps = min_speed_mps
        self._last_time_s = -math.inf
        self._last_course_rad = 0.0
        self._unwrapped_rad = 0.0
        self.turn_rate_rps = 0.0

    def update(self, time_s: float, velocity_north_mps: float, velocity_east_mps: float) -> float:
        """Add the velocity measured at ``time_s`` (s); returns the turn-rate estimate, rad/s."""
        if math.hypot(velocity_north_mps, velocity_east_mps) < self.min_speed_mps:
            return self.turn_rate_rps
        course_rad = math.atan2(velocity_east_mps, velocity_north_mps)
        went_back = time_s < self._last_time_s
        if went_back or not math.isfinite(self._last_time_s):
            self._unwrapped_rad = course_rad  # first sample, or time went back: a new run
        else:
            self._unwrapped_rad += wrap_angle(course_rad - self._last_course_rad)
        self._last_time_s = time_s
        self._last_course_rad = course_rad
        rate = self._rate.update(time_s, self._unwrapped_rad)
        if self._rate.count >= 2 or went_back:
            self.turn_rate_rps = rate  # else one sample after a long silence: the last estimate stands
        return self.turn_rate_rps
