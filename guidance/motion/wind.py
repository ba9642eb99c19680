"""The wind an aircraft flies in, and the air-relative track angle it gives.

The unicycle of eq. (1) moves in the air mass: its heading is the air-relative track angle
chi_a = atan2(v_e - w_e, v_n - w_n), the direction of the velocity through the air (ground
velocity v less the wind w), neither the yaw (off by the sideslip) nor the course over the
ground (off by the wind's crab angle). An autopilot reports the wind (MAVLink WIND); where
it does not, :class:`WindEstimator` estimates it as ArduPilot does with an airspeed sensor.
In turbulence :class:`GustWind` fills in the gusts WIND lags, from the nose. All winds
here are the air mass's velocity, m/s toward north and east.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from enum import StrEnum

from guidance.law import cos_sin

#: ArduPilot's straight-flight wind filter, ``_wind = 0.92 _wind + 0.08 wind`` once per GPS
#: velocity (``AP_AHRS_DCM::estimate_wind``), at ArduPilot's default 5 Hz GPS: a time
#: constant of -0.2 s / ln(0.92) = 2.4 s.
ARDUPILOT_WIND_TIME_CONSTANT_S = -0.2 / math.log(0.92)
#: ArduPilot drops a turning-flight sample more than 20 m/s above its current estimate.
ARDUPILOT_WIND_JUMP_MPS = 20.0


class WindSource(StrEnum):
    """Where an aircraft's wind comes from: ``auto`` (the WIND message while it is fresh,
    else the estimate, once a WIND has been fresh with the offset it had from it then, else
    none), ``message``, ``estimate``, ``none`` (calm: the heading is the course over
    ground), or ``gusts``: as ``auto``, a fresh WIND with the gusts it lags filled in from
    the nose (:class:`GustWind`), for turbulence."""

    AUTO = "auto"
    MESSAGE = "message"
    ESTIMATE = "estimate"
    NONE = "none"
    GUSTS = "gusts"


def wind_from_message(direction_deg: float, speed_mps: float) -> tuple[float, float]:
    """The air mass's velocity (north, east), m/s, from a MAVLink WIND message.

    WIND's ``direction`` is where the wind comes FROM, degrees from north toward east, and
    ``speed`` its horizontal speed, m/s; the air blows the opposite way. Raises ValueError
    for a non-finite or negative speed or a non-finite direction."""
    if not (math.isfinite(direction_deg) and math.isfinite(speed_mps) and speed_mps >= 0):
        raise ValueError(f"WIND needs a finite direction and a finite speed >= 0, got {direction_deg}, {speed_mps}")
    cos_d, sin_d = cos_sin(math.radians(direction_deg))
    return (-speed_mps * cos_d, -speed_mps * sin_d)


def air_track_rad(velocity_ne_mps: tuple[float, float], wind_ne_mps: tuple[float, float] = (0.0, 0.0)) -> float:
    """The air-relative track angle, rad in (-pi, pi]: the direction of ``velocity_ne_mps``
    (ground velocity, m/s) less ``wind_ne_mps``; with no wind, the course over ground."""
    return math.atan2(velocity_ne_mps[1] - wind_ne_mps[1], velocity_ne_mps[0] - wind_ne_mps[0])


def mean_wind(winds_ne_mps: Iterable[tuple[float, float]]) -> tuple[float, float]:
    """The mean of ``winds_ne_mps`` (north, east), m/s; (0, 0) for none."""
    winds = list(winds_ne_mps)
    if not winds:
        return (0.0, 0.0)
    return (math.fsum(w[0] for w in winds) / len(winds), math.fsum(w[1] for w in winds) / len(winds))


class WindEstimator:
    """The wind from ground velocity, airspeed and attitude, as ``AP_AHRS_DCM::estimate_wind``
    estimates it with an airspeed sensor: each sample is

        w = v_ground - V_a (cos(theta) cos(psi), cos(theta) sin(psi))

    (the airspeed along the body x axis in earth axes, horizontal part), low-pass filtered
    with time constant ``time_constant_s`` against each sample's own time, so the filter
    does not depend on the telemetry rate (ArduPilot's 0.08 per 5 Hz GPS sample is the
    default). The first sample initialises the estimate.

    Bounds: a sample is ignored when any input is non-finite, the airspeed is below
    ``min_airspeed_mps`` (the nose says nothing of the track), its wind is above
    ``max_airspeed_fraction`` of the airspeed (an aircraft flying backwards over the ground
    is far more likely a bad sample), or it is more than ``max_jump_mps`` above the current
    estimate (ArduPilot's 20 m/s). The estimate is a convex mix of accepted samples, so it
    keeps the bound too. A sample older than the last starts a new estimate.

    Bias: the nose is not the direction through the air. A sideslip beta (rad) gives an
    error of about V_a |beta| across the track: 0.4-0.9 m/s for the c172p at 45 m/s with
    its 0.5-1.1 degrees of sideslip in turns.
    """

    def __init__(
        self,
        time_constant_s: float = ARDUPILOT_WIND_TIME_CONSTANT_S,
        min_airspeed_mps: float = 5.0,
        max_airspeed_fraction: float = 0.8,
        max_jump_mps: float = ARDUPILOT_WIND_JUMP_MPS,
    ) -> None:
        if not (math.isfinite(time_constant_s) and time_constant_s > 0):
            raise ValueError(f"time_constant_s must be finite and > 0, got {time_constant_s}")
        if not (math.isfinite(min_airspeed_mps) and min_airspeed_mps > 0):
            raise ValueError(f"min_airspeed_mps must be finite and > 0, got {min_airspeed_mps}")
        if not 0 < max_airspeed_fraction < 1:
            raise ValueError(f"max_airspeed_fraction must be in (0, 1), got {max_airspeed_fraction}")
        if not max_jump_mps > 0:
            raise ValueError(f"max_jump_mps must be > 0, got {max_jump_mps}")
        self.time_constant_s = time_constant_s
        self.min_airspeed_mps = min_airspeed_mps
        self.max_airspeed_fraction = max_airspeed_fraction
        self.max_jump_mps = max_jump_mps
        self.wind_ne_mps: tuple[float, float] | None = None
        self.rejected = 0
        self._time_s = -math.inf

    def update(
        self,
        time_s: float,
        velocity_ne_mps: tuple[float, float],
        airspeed_mps: float,
        yaw_rad: float,
        pitch_rad: float,
    ) -> tuple[float, float] | None:
        """Add the sample measured at ``time_s`` (s): ground velocity (m/s), true airspeed
        (m/s), yaw and pitch (rad). Returns the estimate (north, east), m/s, None before any."""
        return self.add(time_s, self.sample(velocity_ne_mps, airspeed_mps, yaw_rad, pitch_rad))

    def add(self, time_s: float, sample: tuple[float, float] | None) -> tuple[float, float] | None:
        """Filter in one :meth:`sample` taken at ``time_s`` (s); None (out of bounds) counts
        as rejected. Returns the estimate (north, east), m/s, None before any."""
        if sample is None or not math.isfinite(time_s):
            self.rejected += 1
            return self.wind_ne_mps
        if self.wind_ne_mps is None or time_s < self._time_s:
            self.wind_ne_mps, self._time_s = sample, time_s
            return self.wind_ne_mps
        if math.hypot(*sample) > math.hypot(*self.wind_ne_mps) + self.max_jump_mps:
            self.rejected += 1
            return self.wind_ne_mps
        gain = -math.expm1(-(time_s - self._time_s) / self.time_constant_s)  # 1 - exp(-dt / tau)
        n, e = self.wind_ne_mps
        self.wind_ne_mps = (n + gain * (sample[0] - n), e + gain * (sample[1] - e))
        self._time_s = time_s
        return self.wind_ne_mps

    def sample(
        self, velocity_ne_mps: tuple[float, float], airspeed_mps: float, yaw_rad: float, pitch_rad: float
    ) -> tuple[float, float] | None:
        """One sample's wind (north, east), m/s, unfiltered: ground velocity (m/s) less the
        true airspeed (m/s) along the nose (yaw and pitch, rad); None when it is out of
        bounds (non-finite, too slow, too strong for the airspeed)."""
        values = (*velocity_ne_mps, airspeed_mps, yaw_rad, pitch_rad)
        if not all(math.isfinite(x) for x in values) or airspeed_mps < self.min_airspeed_mps:
            return None
        cos_y, sin_y = cos_sin(yaw_rad)
        horizontal_mps = airspeed_mps * math.cos(pitch_rad)
        wind = (velocity_ne_mps[0] - horizontal_mps * cos_y, velocity_ne_mps[1] - horizontal_mps * sin_y)
        if math.hypot(*wind) > self.max_airspeed_fraction * airspeed_mps:
            return None
        return wind


#: Time constant of :class:`GustWind`'s sideslip bias, s: several of WIND's 3 s lag, so the
#: bias is the nose's slow offset from the track and not the gust WIND has not caught up with.
GUST_BIAS_TIME_CONSTANT_S = 10.0


class GustWind:
    """The wind with the gusts a WIND message lags filled in from the nose.

    An autopilot's EKF follows the wind within seconds (WIND lags a gust by about 3 s) and
    the fast part of turbulence not at all. The nose sees every gust at once: a sample
    ``w_nose = v_ground - V_a R(psi) e1`` (:meth:`WindEstimator.sample`) is the wind plus
    the sideslip's error, about ``V_a beta`` across the nose. That error changes slowly
    (the sideslip of a steady turn) and lies in the nose's axes, so it is taken out as a
    bias kept in those axes: ``b = lowpass(R(-psi) (w_nose - w_message))`` with time
    constant ``time_constant_s``, and the wind is

        w = w_nose - R(psi) b,

    a complementary filter: the message's wind at periods longer than the filter, the
    nose's at shorter ones. It follows the gusts; in return it carries the sideslip's fast
    part (a bank change's sideslip transient), so it suits turbulence, not smooth air.
    All winds m/s (north, east), angles rad.
    """

    def __init__(self, time_constant_s: float = GUST_BIAS_TIME_CONSTANT_S) -> None:
        if not (math.isfinite(time_constant_s) and time_constant_s > 0):
            raise ValueError(f"time_constant_s must be finite and > 0, got {time_constant_s}")
        self.time_constant_s = time_constant_s
        #: The nose's bias (along, right of the nose), m/s; None before the first sample.
        self.bias_mps: tuple[float, float] | None = None
        #: The gusts the message does not hold: the last wind less its message wind, m/s.
        self.gust_ne_mps: tuple[float, float] = (0.0, 0.0)
        self._time_s = -math.inf

    def update(self, time_s: float, nose_wind_ne_mps: tuple[float, float], yaw_rad: float,
               message_wind_ne_mps: tuple[float, float]) -> tuple[float, float]:
        """Take one nose sample (its wind, m/s, and yaw, rad, at ``time_s``, s) against the
        message's wind then; returns the wind. A sample older than the last restarts the bias."""
        cos_y, sin_y = cos_sin(yaw_rad)
        d_n = nose_wind_ne_mps[0] - message_wind_ne_mps[0]
        d_e = nose_wind_ne_mps[1] - message_wind_ne_mps[1]
        offset = (cos_y * d_n + sin_y * d_e, -sin_y * d_n + cos_y * d_e)
        if self.bias_mps is None or time_s < self._time_s:
            self.bias_mps = offset
        else:
            gain = -math.expm1(-(time_s - self._time_s) / self.time_constant_s)
            self.bias_mps = (self.bias_mps[0] + gain * (offset[0] - self.bias_mps[0]),
                             self.bias_mps[1] + gain * (offset[1] - self.bias_mps[1]))
        self._time_s = time_s
        b_a, b_r = self.bias_mps
        self.gust_ne_mps = (d_n - (cos_y * b_a - sin_y * b_r), d_e - (sin_y * b_a + cos_y * b_r))
        return self.wind_ne_mps(message_wind_ne_mps)

    def wind_ne_mps(self, message_wind_ne_mps: tuple[float, float]) -> tuple[float, float]:
        """The message's wind (m/s) with the last sample's gust on it: the wind to fly with
        when this instant's nose sample is missing (its ATTITUDE lost)."""
        return (message_wind_ne_mps[0] + self.gust_ne_mps[0], message_wind_ne_mps[1] + self.gust_ne_mps[1])
