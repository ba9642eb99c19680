"""Rates of a parent's speed and turn rate, estimated from its samples.

Theorem 2's adjoint velocity (eq. (20)) turns at omega_j + theta_bar', and theta_bar'
needs the parent's v_j' and omega_j' (eq. (9) differentiated). Telemetry carries
(v_j, omega_j) only, so a follower's agent estimates their rates by a least-squares
line through the samples of the last ``window_s`` seconds: a short window keeps the
lag small (about half the window), a line through several samples keeps quantisation
and float32 noise out.
"""

from __future__ import annotations

from collections import deque


class RateEstimator:
    """Slope of a scalar signal over a sliding time window."""

    def __init__(self, window_s: float = 0.5) -> None:
        if not window_s > 0:
            raise ValueError(f"window_s must be positive, got {window_s!r}")
        self.window_s = window_s
        self._samples: deque[tuple[float, float]] = deque()

    def update(self, time_s: float, value: float) -> float:
        """Add a sample (a repeated time replaces the last one); returns the slope, units/s."""
        samples = self._samples
        if samples and time_s <= samples[-1][0]:
            if time_s < samples[-1][0]:
                samples.clear()  # time went back: a new run
            else:
                samples.pop()
        samples.append((time_s, value))
        while time_s - samples[0][0] > self.window_s:
            samples.popleft()
        n = len(samples)
        if n < 2:
            return 0.0
        mean_t = sum(t for t, _ in samples) / n
        mean_v = sum(v for _, v in samples) / n
        sxx = sum((t - mean_t) ** 2 for t, _ in samples)
        sxy = sum((t - mean_t) * (v - mean_v) for t, v in samples)
        return sxy / sxx if sxx > 0 else 0.0
