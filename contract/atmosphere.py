"""The air an aircraft flies in beyond a steady wind: turbulence and discrete gusts.

Turbulence is JSBSim's MIL-F-8785C / MIL-HDBK-1797 Dryden model (``atmosphere/turb-type``
3). A :class:`Turbulence` level names the standard's intensity: the wind at 20 ft
(low-altitude model, below 1000 ft) and the probability-of-exceedance curve (medium and
high altitudes, above 2000 ft; JSBSim interpolates between). A :class:`Gust` is a
discrete 1-cosine gust, JSBSim's ``atmosphere/cosine-gust``: it rises over ``ramp_s``,
holds, and falls over ``ramp_s``, in the local north-east-down frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from contract.units import FT_M, KT_FPS


class Turbulence(StrEnum):
    """Turbulence intensity (MIL-F-8785C, sec. 3.7.2.1 and fig. 7)."""

    NONE = "none"
    LIGHT = "light"
    MODERATE = "moderate"
    SEVERE = "severe"

    @property
    def wind_at_20ft_kt(self) -> float:
        """The low-altitude model's wind speed at 20 ft, kt: 15, 30, 45 (0 for none)."""
        return _WIND_AT_20FT_KT[self]

    @property
    def exceedance_index(self) -> int:
        """Row of the probability-of-exceedance table (JSBSim's ``milspec/severity``):
        light 10^-2 (3), moderate 10^-3 (4), severe 10^-5 (6); 0 disables."""
        return _EXCEEDANCE_INDEX[self]

    def sigma_u_mps(self, altitude_asl_m: float) -> float:
        """The longitudinal turbulence intensity sigma_u, m/s, at ``altitude_asl_m`` above
        sea level, as JSBSim's FGWinds::Turbulence computes it: below 1000 ft the
        low-altitude model sigma_w = W20 / 10, sigma_u = sigma_w / (0.177 + 0.000823 h)^0.4
        (MIL-F-8785C fig. 11, h in ft); above 2000 ft the probability-of-exceedance curve
        (fig. 7); linear between."""
        if self is Turbulence.NONE:
            return 0.0
        h_ft = max(altitude_asl_m / FT_M, 10.0)  # JSBSim clips the height at 10 ft
        sigma_w_fps = 0.1 * self.wind_at_20ft_kt * KT_FPS
        if h_ft <= 1000.0:
            return sigma_w_fps / math.pow(0.177 + 0.000823 * h_ft, 0.4) * FT_M
        high_fps = _interpolate(h_ft, _POE_ALTITUDES_FT, _POE_SIGMA_FPS[self.exceedance_index])
        if h_ft <= 2000.0:
            return (sigma_w_fps + (h_ft - 1000.0) / 1000.0 * (high_fps - sigma_w_fps)) * FT_M
        return high_fps * FT_M


# MIL-F-8785C fig. 7 as FGWinds.cpp tabulates it: sigma (ft/s) against altitude (ft), for
# the exceedance rows the levels use.
_POE_ALTITUDES_FT = (500.0, 1750.0, 3750.0, 7500.0, 15000.0, 25000.0, 35000.0, 45000.0, 55000.0, 65000.0,
                     75000.0, 80000.0)
_POE_SIGMA_FPS = {
    3: (6.6, 6.9, 7.4, 6.7, 4.6, 2.7, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0),
    4: (8.6, 9.6, 10.6, 10.1, 8.0, 6.6, 5.0, 4.2, 2.7, 0.0, 0.0, 0.0),
    6: (15.6, 17.6, 23.0, 23.6, 22.1, 20.0, 16.0, 15.1, 12.1, 7.9, 6.2, 5.1),
}


def _interpolate(x: float, xs: tuple[float, ...], ys: tuple[float, ...]) -> float:
    """Piecewise-linear, held constant beyond the ends (as JSBSim's FGTable)."""
    if x <= xs[0]:
        return ys[0]
    for x0, x1, y0, y1 in zip(xs, xs[1:], ys, ys[1:], strict=False):
        if x <= x1:
            return y0 + (x - x0) / (x1 - x0) * (y1 - y0)
    return ys[-1]


_WIND_AT_20FT_KT = {Turbulence.NONE: 0.0, Turbulence.LIGHT: 15.0, Turbulence.MODERATE: 30.0, Turbulence.SEVERE: 45.0}
_EXCEEDANCE_INDEX = {Turbulence.NONE: 0, Turbulence.LIGHT: 3, Turbulence.MODERATE: 4, Turbulence.SEVERE: 6}


@dataclass(frozen=True)
class Gust:
    """A discrete 1-cosine gust.

    start_s: simulation time it begins, s. duration_s: its whole length, s, ramps
    included. north_mps, east_mps, down_mps: the air's velocity at the gust's peak, m/s
    (added to the steady wind). ramp_s: rise time and fall time, s (each at most half
    the duration).
    """

    start_s: float
    duration_s: float
    north_mps: float
    east_mps: float
    down_mps: float = 0.0
    ramp_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ("start_s", "duration_s", "north_mps", "east_mps", "down_mps", "ramp_s"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"Gust.{name} must be finite, got {getattr(self, name)!r}")
        if self.start_s < 0:
            raise ValueError(f"Gust.start_s must be >= 0, got {self.start_s!r}")
        if not self.duration_s > 0:
            raise ValueError(f"Gust.duration_s must be positive, got {self.duration_s!r}")
        if not 0 < self.ramp_s <= 0.5 * self.duration_s:
            raise ValueError(f"Gust.ramp_s must be in (0, duration_s / 2], got {self.ramp_s!r}")

    @property
    def peak_mps(self) -> float:
        """The gust's peak speed, m/s."""
        return math.sqrt(self.north_mps**2 + self.east_mps**2 + self.down_mps**2)

    @property
    def end_s(self) -> float:
        """Simulation time the gust has died away, s."""
        return self.start_s + self.duration_s

    @property
    def hold_s(self) -> float:
        """Time at full strength between the ramps, s."""
        return self.duration_s - 2.0 * self.ramp_s

    def factor(self, time_s: float) -> float:
        """Fraction of the peak blowing at ``time_s``, in [0, 1]: (1 - cos(pi t / ramp)) / 2
        on the rise, 1 on the hold, the mirror image on the fall, 0 outside (JSBSim's
        ``FGWinds::CosineGustProfile``)."""
        elapsed_s = time_s - self.start_s
        if not 0.0 <= elapsed_s <= self.duration_s:
            return 0.0
        edge_s = min(elapsed_s, self.duration_s - elapsed_s)  # the fall mirrors the rise
        if edge_s >= self.ramp_s:
            return 1.0
        return 0.5 * (1.0 - math.cos(math.pi * edge_s / self.ramp_s))

    def factor_integral_s(self, time_s: float) -> float:
        """The integral of :meth:`factor` from the gust's start to ``time_s``, s: times the
        peak velocity, the distance the gust has carried the air mass."""
        elapsed_s = min(max(time_s - self.start_s, 0.0), self.duration_s)
        ramp_s = self.ramp_s

        def rise(t_s: float) -> float:  # the integral of (1 - cos(pi t / ramp)) / 2 over [0, t]
            return 0.5 * t_s - 0.5 * ramp_s / math.pi * math.sin(math.pi * t_s / ramp_s)

        if elapsed_s <= ramp_s:
            return rise(elapsed_s)
        fall_start_s = ramp_s + self.hold_s
        if elapsed_s <= fall_start_s:
            return 0.5 * ramp_s + (elapsed_s - ramp_s)
        # Over the fall, the whole rise less what remains of the mirrored ramp.
        return 0.5 * ramp_s + self.hold_s + 0.5 * ramp_s - rise(self.duration_s - elapsed_s)

    def overlaps(self, other: Gust, gap_s: float = 0.0) -> bool:
        """Whether the two gusts blow at once, or come within ``gap_s`` seconds of it."""
        return self.start_s < other.end_s + gap_s and other.start_s < self.end_s + gap_s
