"""What the guidance reads of one aircraft, and the :class:`Motion` it makes of it.

Position from LOCAL_POSITION_NED, airspeed from VFR_HUD, the wind
from WIND, estimated, or from WIND with the gusts it lags taken from the nose
(:class:`WindSource`), and as heading the air-relative track angle:
the direction of LOCAL_POSITION_NED's ground velocity less the wind
(:func:`guidance.motion.wind.air_track_rad`), the heading of the unicycle the aircraft is. The turn
rate is that track's rate, each sample stamped with its time_boot_ms
(:class:`guidance.motion.track.TrackRateEstimator`). ATTITUDE's yaw differs from the track by the
sideslip and is only read for the wind estimate; its yawspeed is the body rate r, about
psi' cos(phi), not the turn rate of eq. (1), so it is not read.

LOCAL_POSITION_NED is about the aircraft's own EKF origin, in its autopilot's local map
(ArduPilot's flat earth), and no two aircraft share one: each sample is placed in the
mission's frame (north and east on the tangent plane at the mission's home, altitude above
it, velocities in its axes; :class:`contract.ekf_origin.OriginPlacement`, worked out once per
origin) as it comes, from the last GPS_GLOBAL_ORIGIN (:meth:`AircraftTelemetry.set_origin`).
A sample that comes before any origin cannot be placed: it is dropped and counted
(``unplaced``). A new origin (an EKF origin reset) places what comes after it; the shared
frame does not move, so nothing already taken in changes.

A LOCAL_POSITION_NED sample is taken in (wind, track, estimate) when the next one comes or
when guidance asks for the motion, whichever is first, so the ATTITUDE and VFR_HUD of the
same instant have had the chance to arrive.
A lossy link loses each of them alone: the wind estimator and the bank model's turn sample
take a LOCAL_POSITION_NED only with an ATTITUDE and a VFR_HUD of its own instant
(:data:`PAIR_TOLERANCE_MS`), never with the ones a sample older, and under ``auto`` a WIND
gone stale gives way to the estimate less the bias it had against the last fresh WIND
(:meth:`AircraftTelemetry.wind`).

Telemetry is taken by its own time. A link may lose, delay, duplicate and reorder packets:
a LOCAL_POSITION_NED or ATTITUDE older (by time_boot_ms) than the one held is dropped and
counted (``reordered``), one of the same time is a duplicate and ignored (``repeated``), so
the state never moves back in time. VFR_HUD and WIND carry no time: each is stamped with
the time_boot_ms of the timestamped message that came just before it, which is the
LOCAL_POSITION_NED or ATTITUDE of its own instant (the autopilot sends them together, in
that order, and a link delays or loses a datagram whole), and is dropped as reordered when
that stamp is older than the held one's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

from contract import EkfOrigin, LocalFrame, OriginPlacement
from contract.wire import mavlink
from guidance.law import Motion, cos_sin, measured_motion
from guidance.motion import GustWind, TrackRateEstimator, WindEstimator, WindSource, air_track_rad, wind_from_message

ID_LOCAL = mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED
ID_ATTITUDE = mavlink.MAVLINK_MSG_ID_ATTITUDE
ID_VFR = mavlink.MAVLINK_MSG_ID_VFR_HUD
ID_WIND = mavlink.MAVLINK_MSG_ID_WIND
#: The streams the guidance needs, and so asks each autopilot for and waits for.
STREAMS = (ID_LOCAL, ID_ATTITUDE, ID_VFR)
#: Streams asked for but not waited for: without WIND the wind is estimated.
OPTIONAL_STREAMS = (ID_WIND,)
#: Window of the track-rate estimate, s: long enough that float32 velocities give a turn
#: rate good to about 1e-7 rad/s on the paper's unicycles, short enough (half of it is the
#: lag) to follow an aircraft's turn reversals (see docs/mavlink.md).
TRACK_RATE_WINDOW_S = 0.5
#: A WIND message older than this (s of the aircraft's time) is stale.
WIND_FRESH_S = 2.0
#: Farthest apart, ms, an ATTITUDE or VFR_HUD and a LOCAL_POSITION_NED are taken as of one
#: instant. A yaw 100 ms old (its own ATTITUDE lost) is omega 0.1 s off the nose, 0.35 m/s
#: of false wind at 45 m/s and 4.5 deg/s in the estimator's sample; 20 ms (two streams of
#: one autopilot loop) is at most 0.07 m/s.
PAIR_TOLERANCE_MS = 20


class WindUsed(IntEnum):
    """The wind a sample was flown with (guidance.npz's ``wind_source``)."""

    NONE = 0
    MESSAGE = 1
    ESTIMATE = 2
    GUSTS = 3  # WIND with the nose's gusts


@dataclass(frozen=True)
class WindObservation:
    """One sample as the guidance took it: the wind used (m/s) and where it came from, the
    estimate (None before one), the air-relative track and the yaw, rad, and the speed
    through the air mass, m/s: the horizontal ground velocity less the wind."""

    used: WindUsed
    wind_ne_mps: tuple[float, float]
    estimate_ne_mps: tuple[float, float] | None
    track_rad: float
    yaw_rad: float
    speed_mps: float


class PlacedPosition:
    """A LOCAL_POSITION_NED placed in the mission's frame, with its fields' names: its
    time_boot_ms; x, y north and east of the mission's home, m; z down, m (minus the altitude
    above home); vx, vy, vz, m/s, in the mission frame's axes."""

    __slots__ = ("time_boot_ms", "vx", "vy", "vz", "x", "y", "z")

    def __init__(self, time_boot_ms: int, x: float, y: float, z: float, vx: float, vy: float, vz: float) -> None:
        self.time_boot_ms = time_boot_ms
        self.x, self.y, self.z = x, y, z
        self.vx, self.vy, self.vz = vx, vy, vz


class AircraftTelemetry:
    """The newest LOCAL_POSITION_NED, ATTITUDE, VFR_HUD and WIND of one system, its wind and
    its air-relative track and track rate."""

    __slots__ = ("_context_ms", "_estimate_offset", "_message_wind", "_pending", "_vfr_ms", "_wind_time_s",
                 "attitude", "estimator", "frame", "gusts",
                 "local", "observation", "placement", "reordered", "repeated", "source", "track", "unplaced", "vfr",
                 "wind_fresh_s", "with_velocity")

    def __init__(
        self,
        track_window_s: float = TRACK_RATE_WINDOW_S,
        source: WindSource = WindSource.AUTO,
        wind_fresh_s: float = WIND_FRESH_S,
        estimator: WindEstimator | None = None,
        with_velocity: bool = False,
        frame: LocalFrame | None = None,
    ) -> None:
        #: The shared frame every position is placed in (the mission's home), and how this
        #: aircraft's LOCAL_POSITION_NED is placed there (None before its origin came). Without
        #: a frame, LOCAL_POSITION_NED is taken as given: for callers that feed positions
        #: already in one frame (tests, benchmarks); the guidance process always gives one.
        self.frame = frame
        self.placement: OriginPlacement | None = None
        self.unplaced = 0
        self.local: Any = None  # a PlacedPosition (a LOCAL_POSITION_NED without a frame)
        # pymavlink's messages carry no types
        self.attitude: Any = None
        self.vfr: Any = None
        self.track = TrackRateEstimator(track_window_s)
        self.source = WindSource(source)
        self.wind_fresh_s = wind_fresh_s
        self.estimator = estimator or WindEstimator()
        self.gusts = GustWind()
        self.observation: WindObservation | None = None
        self._message_wind: tuple[float, float] | None = None
        self._wind_time_s = -math.inf
        # WIND less the estimate at the last sample flown with a fresh WIND, in the air track's
        # axes (along, right of it): the estimate's bias, which turns with the aircraft
        self._estimate_offset: tuple[float, float] | None = None
        self._pending = False
        self.with_velocity = with_velocity
        #: Messages dropped for being older than the one held, and duplicates ignored.
        self.reordered = 0
        self.repeated = 0
        self._context_ms = -1  # time_boot_ms of the newest-received timestamped message: VFR_HUD's and WIND's time
        self._vfr_ms = -1

    def on_message(self, message: Any, msg_id: int) -> bool:
        """Keep ``message`` if it is one of the streams read; returns whether it was."""
        if msg_id == ID_LOCAL:
            placement = self.placement
            if placement is None and self.frame is not None:
                self.unplaced += 1
            elif self._is_newer(message, self.local):
                self._take_sample()
                self._pending = True
                if placement is None:
                    self.local = message
                else:
                    north_m, east_m, altitude_m, vn_mps, ve_mps = placement.place(
                        message.x, message.y, message.z, message.vx, message.vy)
                    self.local = PlacedPosition(message.time_boot_ms, north_m, east_m, -altitude_m, vn_mps, ve_mps,
                                                message.vz)
        elif msg_id == ID_ATTITUDE:
            if self._is_newer(message, self.attitude):
                self.attitude = message
        elif msg_id == ID_VFR:
            if self._context_ms < self._vfr_ms:
                self.reordered += 1
            else:
                self.vfr, self._vfr_ms = message, self._context_ms
        elif msg_id == ID_WIND:
            if self._context_ms / 1000.0 < self._wind_time_s:
                self.reordered += 1
                return True
            try:
                self._message_wind = wind_from_message(message.direction, message.speed)
            except ValueError:
                return True  # a bad WIND is no wind: it goes stale
            self._wind_time_s = self._latest_time_s()
        else:
            return False
        return True

    def set_origin(self, origin: EkfOrigin) -> None:
        """Place this aircraft's LOCAL_POSITION_NED about ``origin`` in the frame from now on."""
        if self.frame is None:
            raise ValueError("an origin needs a frame to place positions in (AircraftTelemetry(frame=...))")
        if self.placement is None or self.placement.origin != origin:
            self.placement = OriginPlacement(origin, self.frame)

    def _is_newer(self, message: Any, held: Any) -> bool:
        """Whether ``message`` is later than ``held`` by time_boot_ms; counts it when not."""
        self._context_ms = int(message.time_boot_ms)
        if held is None or message.time_boot_ms > held.time_boot_ms:
            return True
        if message.time_boot_ms == held.time_boot_ms:
            self.repeated += 1
        else:
            self.reordered += 1
        return False

    def motion(self) -> Motion | None:
        """The aircraft as guidance sees it, once LOCAL_POSITION_NED, ATTITUDE and VFR_HUD
        have arrived (None before): its air-relative track, position, airspeed, track rate
        and the wind it flies in."""
        self._take_sample()
        if self.local is None or self.vfr is None or self.observation is None:
            return None
        return measured_motion(
            self.observation.track_rad,
            self.local.x,
            self.local.y,
            self.observation.speed_mps,
            self.track.turn_rate_rps,
            sample_time_s=self.local.time_boot_ms / 1000.0,
            velocity_ne_mps=(float(self.local.vx), float(self.local.vy)) if self.with_velocity else None,
            wind_ne_mps=self.observation.wind_ne_mps,
        )

    def turn_sample(self) -> tuple[float, float, float, float] | None:
        """(time s, roll rad, airspeed m/s, air-track rate rad/s) of the newest sample, for
        the bank model's turn efficiency (:class:`guidance.motion.bank.TurnEfficiency`); None
        before every stream has arrived, and when the newest ATTITUDE or VFR_HUD is not of
        the newest LOCAL_POSITION_NED's instant (see :meth:`paired`)."""
        if self.local is None or self.attitude is None or self.vfr is None or not self.paired():
            return None
        return (self.local.time_boot_ms / 1000.0, float(self.attitude.roll), float(self.vfr.airspeed),
                self.track.turn_rate_rps)

    def wind(self, time_s: float, velocity_ne_mps: tuple[float, float] | None = None
             ) -> tuple[WindUsed, tuple[float, float]]:
        """The wind to fly with at ``time_s`` (s of the aircraft's time) under ``source``.

        Under ``auto`` a stale WIND (lost packets: at 1 Hz two lost in a row leave a second
        without one) gives way to the estimate less its bias, the offset the last fresh WIND
        had from it: the raw estimate carries the sideslip's V beta (0.5 m/s on the c172p in
        calm air), and the air track would jump by that over v each time WIND went stale
        and came back, a step the track rate reads as a turn. The bias lies across the nose,
        so it turns with the aircraft: the offset is kept in the air track's axes, the track
        taken through the last WIND's air mass (``velocity_ne_mps``, the sample's ground
        velocity, m/s; without it the offset is not applied)."""
        fresh = self._message_wind is not None and time_s - self._wind_time_s <= self.wind_fresh_s
        estimate = self.estimator.wind_ne_mps
        if self.source in (WindSource.AUTO, WindSource.MESSAGE, WindSource.GUSTS) and fresh:
            assert self._message_wind is not None
            return WindUsed.MESSAGE, self._message_wind
        if self.source in (WindSource.AUTO, WindSource.ESTIMATE, WindSource.GUSTS) and estimate is not None:
            offset = self._estimate_offset
            if self.source is not WindSource.ESTIMATE and offset is not None and velocity_ne_mps is not None:
                assert self._message_wind is not None
                cos_t, sin_t = cos_sin(air_track_rad(velocity_ne_mps, self._message_wind))
                return WindUsed.ESTIMATE, (estimate[0] + cos_t * offset[0] - sin_t * offset[1],
                                           estimate[1] + sin_t * offset[0] + cos_t * offset[1])
            return WindUsed.ESTIMATE, estimate
        return WindUsed.NONE, (0.0, 0.0)

    def paired(self) -> bool:
        """Whether the held ATTITUDE and VFR_HUD are of the held LOCAL_POSITION_NED's instant,
        within :data:`PAIR_TOLERANCE_MS`: a lossy link loses each alone, and the one held is
        then a sample older."""
        if self.local is None or self.attitude is None:
            return False
        local_ms = int(self.local.time_boot_ms)
        return (abs(int(self.attitude.time_boot_ms) - local_ms) <= PAIR_TOLERANCE_MS
                and abs(self._vfr_ms - local_ms) <= PAIR_TOLERANCE_MS)

    def _latest_time_s(self) -> float:
        times = [m.time_boot_ms / 1000.0 for m in (self.local, self.attitude) if m is not None]
        return max(times, default=-math.inf)

    def _take_sample(self) -> None:
        """Take the pending LOCAL_POSITION_NED in: feed the estimator (when the ATTITUDE and
        VFR_HUD held are of its instant), pick the wind, and add the air velocity's direction
        to the track rate."""
        local, attitude = self.local, self.attitude
        if not self._pending or local is None or attitude is None or self.vfr is None:
            return
        self._pending = False
        time_s = local.time_boot_ms / 1000.0
        velocity = (float(local.vx), float(local.vy))
        nose = None
        if self.paired():
            nose = self.estimator.sample(velocity, float(self.vfr.airspeed), attitude.yaw, attitude.pitch)
            estimate = self.estimator.add(time_s, nose)
        else:
            estimate = self.estimator.wind_ne_mps
        used, wind = self.wind(time_s, velocity)
        if used is WindUsed.MESSAGE and estimate is not None:
            cos_t, sin_t = cos_sin(air_track_rad(velocity, wind))
            d_n, d_e = wind[0] - estimate[0], wind[1] - estimate[1]
            self._estimate_offset = (cos_t * d_n + sin_t * d_e, -sin_t * d_n + cos_t * d_e)
        if used is WindUsed.MESSAGE and self.source is WindSource.GUSTS:
            # without this instant's nose (its ATTITUDE lost) the last gust stays on the message's
            # wind: dropping it would step the track by the gust over v
            used = WindUsed.GUSTS
            wind = self.gusts.wind_ne_mps(wind) if nose is None else self.gusts.update(time_s, nose, attitude.yaw, wind)
        self.track.update(time_s, velocity[0] - wind[0], velocity[1] - wind[1])
        speed_mps = math.hypot(velocity[0] - wind[0], velocity[1] - wind[1])
        self.observation = WindObservation(used, wind, estimate, air_track_rad(velocity, wind), float(attitude.yaw),
                                           speed_mps)

