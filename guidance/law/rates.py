"""Rates of a parent's speed and turn rate, estimated from its samples.

Theorem 2's adjoint velocity (eq. (20)) turns at omega_j + theta_bar', and theta_bar'
needs the parent's v_j' and omega_j' (eq. (9) differentiated). Telemetry carries
(v_j, omega_j) only, so a follower's agent estimates their rates by a least-squares
line through the samples of the last ``window_s`` seconds: a short window keeps the
lag small (about half the window), a line through several samples keeps quantisation
and float32 noise out.

Samples come when telemetry does: at irregular times, with some lost. The least-squares
line takes them by their own times, so uneven spacing needs nothing more. A gap longer than
the window leaves only the newest sample inside it; the one before the gap is kept with it,
so the slope is the secant across the gap, up to ``max_gap_s``; after a longer silence the
estimate restarts (no slope from one sample: :attr:`RateEstimator.count` says how many it
has). A repeated time replaces the sample (a duplicated packet changes nothing); a time
that goes back starts a new run.
"""

from __future__ import annotations

from collections import deque


class RateEstimator:
    """Slope of a scalar signal over a sliding time window.

    Keeps running sums so an update costs the same however many samples the window
    holds; times are taken from a reference inside the window, renewed as it slides, so
    the sums never lose precision to large times.
    """

    def __init__(self, window_s: float = 0.5, max_gap_s: float | None = None) -> None:
        if not window_s > 0:
            raise ValueError(f"window_s must be positive, got {window_s!r}")
        self.window_s = window_s
        #: Longest gap, s, bridged by the secant; beyond it the estimate restarts (default 4 windows).
        self.max_gap_s = 4.0 * window_s if max_gap_s is None else max_gap_s
        self._samples: deque[tuple[float, float]] = deque()
        self._rebase(0.0)

    def _rebase(self, reference_s: float) -> None:
        self._reference_s = reference_s
        self._st = self._sv = self._stt = self._stv = 0.0
        for t, v in self._samples:
            self._add(t, v, 1.0)

    def _add(self, time_s: float, value: float, sign: float) -> None:
        t = time_s - self._reference_s
        self._st += sign * t
        self._sv += sign * value
        self._stt += sign * t * t
        self._stv += sign * t * value

    @property
    def span_s(self) -> float:
        """Time from the oldest to the newest sample the estimate rests on, s (0 under two)."""
        return self._samples[-1][0] - self._samples[0][0] if len(self._samples) > 1 else 0.0

    @property
    def count(self) -> int:
        """How many samples the estimate rests on (under 2: no slope yet)."""
        return len(self._samples)

    def update(self, time_s: float, value: float) -> float:
        """Add a sample (a repeated time replaces the last one); returns the slope, units/s."""
        samples = self._samples
        if samples and (time_s < samples[-1][0] or time_s - samples[-1][0] > self.max_gap_s):
            samples.clear()  # time went back (a new run), or too long a silence to bridge
            self._rebase(time_s)
        elif samples and time_s == samples[-1][0]:
            self._add(*samples.pop(), -1.0)
        samples.append((time_s, value))
        self._add(time_s, value, 1.0)
        # keep the last sample before a gap longer than the window: the slope is the secant across it
        while len(samples) > 2 and time_s - samples[0][0] > self.window_s:
            self._add(*samples.popleft(), -1.0)
        if time_s - self._reference_s > 10.0 * self.window_s:
            self._rebase(samples[0][0])  # also clears the rounding the subtractions left
        n = len(samples)
        if n < 2:
            return 0.0
        sxx = self._stt - self._st * self._st / n
        sxy = self._stv - self._st * self._sv / n
        return sxy / sxx if sxx > 1e-12 * self.window_s**2 else 0.0
