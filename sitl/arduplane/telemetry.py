"""Telemetry of one MAVLink system, with ArduPlane's meanings: the packets of the streams
due at a tick (:mod:`sitl.arduplane.streams` says which and when).

Every message is packed once per tick (by :mod:`contract.wire.framing` for the scalar ones);
the same bytes go to all peers and to the tlog. What each field holds, and the ArduPlane
function it follows (ArduPlane/GCS_MAVLink_Plane.cpp, libraries/GCS_MAVLink/GCS_Common.cpp):

- HEARTBEAT (``send_heartbeat``): MAV_TYPE_FIXED_WING, MAV_AUTOPILOT_ARDUPILOTMEGA, the
  base mode of :mod:`contract.wire.arduplane`, the mode number, MAV_STATE_ACTIVE (flying).
- ATTITUDE (``GCS_MAVLINK_Plane::send_attitude``): roll, pitch, yaw and the body rates
  p, q, r (the gyro), from the Euler angles and their rates: r = psi' cos(phi) cos(theta)
  - theta' sin(phi), not the heading rate psi'.
- VFR_HUD (``send_vfr_hud``): true airspeed, ground speed, heading in whole degrees,
  throttle in percent (the inner loop's demand, ``VehicleState.throttle_norm``; 0 for a
  vehicle without a throttle), altitude above sea level, climb rate.
- GLOBAL_POSITION_INT (``send_global_position_int``), GPS_RAW_INT, SYSTEM_TIME, SYS_STATUS.
- LOCAL_POSITION_NED (``send_local_position``): float metres about the aircraft's own EKF
  origin, in ArduPilot's flat-earth map of latitude and longitude (``Location::get_distance_NE``,
  :mod:`contract.ekf_origin`), down the altitude below the origin; velocities NED at the
  aircraft (the mission frame's turned by the convergence of the meridians).
- HOME_POSITION (``send_home_position``) and GPS_GLOBAL_ORIGIN (``send_gps_global_origin``):
  the aircraft's home, where it armed, is its EKF origin (as in SITL, where both are the
  start location): the same integers in both, position 0 and q identity in HOME_POSITION.
- NAV_CONTROLLER_OUTPUT (``GCS_MAVLINK_Plane::send_nav_controller_output``): the bank
  flown and commanded pitch, the desired course, the bearing to and distance from the
  target point, the altitude error, the airspeed error in cm/s (as ArduPlane fills that
  m/s field) and the distance from the loiter circle.
- POSITION_TARGET_GLOBAL_INT (``send_position_target_global_int``): the target point
  (the loiter centre) at its altitude above sea level, MAV_FRAME_GLOBAL.
- WIND (``GCS_MAVLINK_Plane::send_wind``): the wind at the aircraft as an EKF follows it
  (:class:`EstimatedWind`): the whole wind, steady, gust and turbulence, through a
  first-order lag of :data:`EKF_WIND_TIME_CONSTANT_S` (ArduPlane sends its EKF's wind
  states, a random walk fused with airspeed and GPS, which follow a change within
  seconds and the turbulence's fast part not at all): the direction it blows from,
  degrees, the length of the wind vector, vertical part included, as ``wind.length()``,
  and the vertical part, down positive (``wind.z``, NED).
- TIMESYNC, when asked for (off by default): the autopilot's own time-sync request,
  tc1 = 0, ts1 = the simulation time in ns plus the system id (``send_timesync``), from the
  autopilot component; not the lockstep tick, which comes from the lockstep component.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from aircraft import VehicleState
from contract import EkfOrigin, LocalFrame, degrees_e7, local_about_origin, ned_to_geodetic
from contract.wire import FLOWN_BASE_MODE, framer, mavlink, pack
from sitl.arduplane.autopilot import Autopilot

SENSORS = (
    mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mavlink.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE
    | mavlink.MAV_SYS_STATUS_SENSOR_GPS
    | mavlink.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | mavlink.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | mavlink.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL
)
#: Health bits: every present sensor, plus the geofence reported healthy though absent,
#: as autopilots do (a ground station reads a clear geofence health bit as a breach).
SENSORS_HEALTH = SENSORS | mavlink.MAV_SYS_STATUS_GEOFENCE
GPS_SATELLITES = 10
GPS_DOP_CENTI = 100  # HDOP/VDOP 1.0
#: POSITION_TARGET_GLOBAL_INT's type_mask: only the position (``send_position_target_global_int``).
TARGET_POSITION_ONLY = 0xFFF8
_INT32_MIN, _INT32_MAX = -(1 << 31), (1 << 31) - 1

_HEARTBEAT = framer("HEARTBEAT")
_SYS_STATUS = framer("SYS_STATUS")
_SYSTEM_TIME = framer("SYSTEM_TIME")
_GLOBAL_POSITION_INT = framer("GLOBAL_POSITION_INT")
_GPS_RAW_INT = framer("GPS_RAW_INT")
_LOCAL_POSITION_NED = framer("LOCAL_POSITION_NED")
_ATTITUDE = framer("ATTITUDE")
_VFR_HUD = framer("VFR_HUD")
_NAV_CONTROLLER_OUTPUT = framer("NAV_CONTROLLER_OUTPUT")
_POSITION_TARGET_GLOBAL_INT = framer("POSITION_TARGET_GLOBAL_INT")
_WIND = framer("WIND")
_TIMESYNC = framer("TIMESYNC")
_GPS_GLOBAL_ORIGIN = framer("GPS_GLOBAL_ORIGIN")


@dataclass(frozen=True)
class BodyRates:
    """Body angular rates, rad/s: p (roll), q (pitch), r (yaw), as a gyro measures them."""

    p: float = 0.0
    q: float = 0.0
    r: float = 0.0


def body_rates(previous: VehicleState | None, state: VehicleState, dt_s: float) -> BodyRates:
    """The body rates at ``state``, from the heading rate and the bank and pitch changed since
    ``previous`` (``dt_s`` before; None: none known, taken as steady)."""
    phi, theta = state.bank_rad, pitch_estimate_rad(state)
    phi_dot = theta_dot = 0.0
    if previous is not None and dt_s > 0:
        phi_dot = (phi - previous.bank_rad) / dt_s
        theta_dot = (theta - pitch_estimate_rad(previous)) / dt_s
    psi_dot = state.turn_rate_rps
    sin_phi, cos_phi = math.sin(phi), math.cos(phi)
    sin_theta, cos_theta = math.sin(theta), math.cos(theta)
    return BodyRates(
        phi_dot - psi_dot * sin_theta,
        theta_dot * cos_phi + psi_dot * sin_phi * cos_theta,
        -theta_dot * sin_phi + psi_dot * cos_phi * cos_theta,
    )


def _int(value: float, low: int, high: int) -> int:
    """Round into an integer field's range (non-finite -> 0)."""
    if not math.isfinite(value):
        return 0
    return min(max(int(round(value)), low), high)


def _centidegrees(angle_rad: float) -> int:
    return _int(math.degrees(angle_rad) * 100.0, -(1 << 31), 1 << 31) % 36000


def _whole_degrees(angle_deg: float) -> int:
    """An int16 degrees field, truncated as ArduPlane's int conversion does."""
    return int(angle_deg) if math.isfinite(angle_deg) else 0


#: Time constant of the wind WIND reports, s: how fast an autopilot's EKF follows the wind.
EKF_WIND_TIME_CONSTANT_S = 3.0


class EstimatedWind:
    """The wind at one aircraft as an EKF follows it: its whole wind (steady, gust and the
    horizontal turbulence) through a first-order lag of ``time_constant_s``, started at
    the first sample and stepped at whatever intervals the samples come."""

    def __init__(self, time_constant_s: float = EKF_WIND_TIME_CONSTANT_S) -> None:
        self.time_constant_s = time_constant_s
        self.ned_mps: tuple[float, float, float] | None = None
        self._time_s = 0.0

    def update(self, time_s: float, state: VehicleState) -> tuple[float, float, float]:
        """Take the state at ``time_s`` (s) in; returns the filtered (north, east, down), m/s."""
        sample = (state.wind_north_mps + state.turbulence_north_mps, state.wind_east_mps + state.turbulence_east_mps,
                  state.wind_down_mps)
        if self.ned_mps is None or time_s < self._time_s:
            self.ned_mps = sample
        else:
            gain = 1.0 - math.exp(-(time_s - self._time_s) / self.time_constant_s)
            n, e, d = self.ned_mps
            self.ned_mps = (n + gain * (sample[0] - n), e + gain * (sample[1] - e), d + gain * (sample[2] - d))
        self._time_s = time_s
        return self.ned_mps


def wind_fields(ned_mps: tuple[float, float, float]) -> tuple[float, float, float]:
    """WIND's (direction the wind comes from, deg in [-180, 180]; speed, m/s; vertical
    speed, m/s, down positive) from a NED wind vector, m/s, as
    ``GCS_MAVLINK_Plane::send_wind`` fills them."""
    north, east, down = ned_mps
    return math.degrees(math.atan2(-east, -north)), math.sqrt(north * north + east * east + down * down), down


class TelemetryEncoder:
    """Builds the telemetry packets of one system. Home is the mission's (lat deg, lon deg,
    alt m above sea level), the frame of the vehicle's state; origin the autopilot's EKF
    origin and home (default: the mission's home, as the wire says it)."""

    def __init__(self, mav: mavlink.MAVLink, home: tuple[float, float, float], start_unix_us: int,
                 origin: EkfOrigin | None = None) -> None:
        self.mav = mav
        self.home_lat_deg, self.home_lon_deg, self.home_alt_m = home
        self.start_unix_us = start_unix_us
        self.frame = LocalFrame(*home)
        self.origin = origin if origin is not None else EkfOrigin.at(*home)
        self.wind = EstimatedWind()
        self._local_of: VehicleState | None = None
        self._near: tuple[float, float] | None = None
        self._local: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)

    def local_position(self, state: VehicleState) -> tuple[float, float, float, float, float]:
        """(north, east, down m about the origin, velocity north and east m/s at the aircraft)
        of ``state``, worked out once per state."""
        if state is not self._local_of:
            self._local_of = state
            self._local = local_about_origin(self.frame, self.origin, state.north_m, state.east_m,
                                             state.altitude_m, state.velocity_north_mps, state.velocity_east_mps,
                                             self._near)
            lat_rad, lon_rad, _ = self.origin.geodetic_from_local(*self._local[:3])
            self._near = (lat_rad, lon_rad)  # the next state's start: within a tick's flight of it
        return self._local

    def packets(
        self, names: list[str], time_s: float, state: VehicleState, autopilot: Autopilot, rates: BodyRates
    ) -> list[bytes]:
        """Packets of the streams ``names`` at ``time_s``, in that order."""
        mav = self.mav
        time_boot_ms = int(round(time_s * 1000.0))
        self.wind.update(time_s, state)
        out = []
        for name in names:
            if name == "LOCAL_POSITION_NED":
                north_m, east_m, down_m, vn_mps, ve_mps = self.local_position(state)
                packet = _LOCAL_POSITION_NED.frame(
                    mav, time_boot_ms, north_m, east_m,
                    0.0 + down_m, vn_mps, ve_mps, 0.0 - state.climb_rate_mps,  # 0.0 +/- x: no negative zeros
                )
            elif name == "ATTITUDE":
                packet = _ATTITUDE.frame(
                    mav, time_boot_ms, state.bank_rad, pitch_estimate_rad(state), state.heading_rad,
                    rates.p, rates.q, rates.r,
                )
            elif name == "VFR_HUD":
                packet = _VFR_HUD.frame(
                    mav, state.airspeed_mps, state.ground_speed_mps,
                    _int(math.degrees(state.heading_rad), -720, 720) % 360, _int(100.0 * state.throttle_norm, 0, 100),
                    self.home_alt_m + state.altitude_m, state.climb_rate_mps,
                )
            elif name == "NAV_CONTROLLER_OUTPUT":
                packet = self._nav_controller_output(autopilot)
            else:
                packet = self._slow_packet(name, time_boot_ms, time_s, state, autopilot)
            out.append(packet)
        return out

    def _nav_controller_output(self, autopilot: Autopilot) -> bytes:
        r = autopilot.report
        return _NAV_CONTROLLER_OUTPUT.frame(
            self.mav, r.nav_roll_deg, r.nav_pitch_deg, _whole_degrees(r.nav_bearing_deg),
            _whole_degrees(r.target_bearing_deg), _int(r.wp_dist_m, 0, 65535), r.alt_error_m, r.airspeed_error,
            r.xtrack_error_m,
        )

    def _slow_packet(self, name: str, time_boot_ms: int, time_s: float, state: VehicleState,
                     autopilot: Autopilot) -> bytes:
        """The streams sent at a few Hz at most."""
        mav = self.mav
        if name in ("GLOBAL_POSITION_INT", "GPS_RAW_INT"):
            return self._position_packet(name, time_boot_ms, state, self._global_position(state))
        if name == "HEARTBEAT":
            return _HEARTBEAT.frame(mav, *heartbeat_fields(int(autopilot.mode)))
        if name == "SYS_STATUS":
            return _SYS_STATUS.frame(
                mav, SENSORS, SENSORS, SENSORS_HEALTH, 0, 0xFFFF, -1, -1, 0, 0, 0, 0, 0, 0, 0, 0, 0
            )
        if name == "SYSTEM_TIME":
            return _SYSTEM_TIME.frame(mav, self.start_unix_us + int(round(time_s * 1e6)), time_boot_ms)
        if name == "HOME_POSITION":
            return pack(mav, self.home_position(time_s))
        if name == "GPS_GLOBAL_ORIGIN":
            o = self.origin
            return _GPS_GLOBAL_ORIGIN.frame(mav, o.lat_e7, o.lon_e7, o.alt_mm, int(round(time_s * 1e6)))
        if name == "WIND":
            assert self.wind.ned_mps is not None  # packets() has taken this tick's state in
            return _WIND.frame(mav, *wind_fields(self.wind.ned_mps))
        if name == "TIMESYNC":  # ArduPilot adds its system id to tell the answers to its own requests
            return _TIMESYNC.frame(mav, 0, int(round(time_s * 1e9)) + mav.srcSystem)
        if name == "POSITION_TARGET_GLOBAL_INT":
            north_m, east_m = autopilot.targets.centre_ne_m
            lat_deg, lon_deg = ned_to_geodetic(north_m, east_m, self.home_lat_deg, self.home_lon_deg)
            return _POSITION_TARGET_GLOBAL_INT.frame(
                mav, time_boot_ms, mavlink.MAV_FRAME_GLOBAL, TARGET_POSITION_ONLY, degrees_e7(lat_deg),
                degrees_e7(lon_deg), self.home_alt_m + autopilot.targets.altitude_m, 0, 0, 0, 0, 0, 0, 0, 0,
            )
        raise ValueError(f"no telemetry stream named {name!r}")

    def _position_packet(
        self, name: str, time_boot_ms: int, state: VehicleState, global_position: tuple[int, int, int]
    ) -> bytes:
        """GLOBAL_POSITION_INT or GPS_RAW_INT, from :meth:`_global_position`'s values."""
        lat_e7, lon_e7, alt_mm = global_position
        if name == "GLOBAL_POSITION_INT":
            return _GLOBAL_POSITION_INT.frame(
                self.mav, time_boot_ms, lat_e7, lon_e7, alt_mm,
                _int(state.altitude_m * 1000.0, _INT32_MIN, _INT32_MAX),
                _int(state.velocity_north_mps * 100.0, -32768, 32767),
                _int(state.velocity_east_mps * 100.0, -32768, 32767),
                _int(-state.climb_rate_mps * 100.0, -32768, 32767),
                _centidegrees(state.heading_rad),
            )
        return _GPS_RAW_INT.frame(
            self.mav, time_boot_ms * 1000, mavlink.GPS_FIX_TYPE_3D_FIX, lat_e7, lon_e7, alt_mm,
            GPS_DOP_CENTI, GPS_DOP_CENTI, _int(state.ground_speed_mps * 100.0, 0, 65534),
            _centidegrees(state.course_rad), GPS_SATELLITES, 0, 0, 0, 0, 0, 0,
        )

    def _global_position(self, state: VehicleState) -> tuple[int, int, int]:
        """(lat 1e7 deg, lon 1e7 deg, altitude AMSL mm), shared by GLOBAL_POSITION_INT and GPS_RAW_INT."""
        lat_deg, lon_deg = ned_to_geodetic(state.north_m, state.east_m, self.home_lat_deg, self.home_lon_deg)
        return (
            _int(lat_deg * 1e7, -900_000_000, 900_000_000),
            _int(((lon_deg + 180.0) % 360.0 - 180.0) * 1e7, -1_800_000_000, 1_800_000_000),
            _int((self.home_alt_m + state.altitude_m) * 1000.0, _INT32_MIN, _INT32_MAX),
        )

    def home_position(self, time_s: float) -> mavlink.MAVLink_message:
        """HOME_POSITION: the aircraft's own home, its EKF origin."""
        o = self.origin
        return mavlink.MAVLink_home_position_message(
            o.lat_e7, o.lon_e7, o.alt_mm,
            0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, int(round(time_s * 1e6)),
        )


def heartbeat_fields(custom_mode: int) -> tuple[int, ...]:
    """HEARTBEAT fields of an ArduPlane flying in ``custom_mode``."""
    return (mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, FLOWN_BASE_MODE, custom_mode,
            mavlink.MAV_STATE_ACTIVE, 3)


def pitch_estimate_rad(state: VehicleState) -> float:
    """Pitch from what the planar state carries: flight-path angle plus the angle of
    attack seen through the bank (VehicleState has no pitch of its own)."""
    sin_gamma = state.climb_rate_mps / max(state.airspeed_mps, 1e-6)
    gamma_rad = math.asin(min(max(sin_gamma, -1.0), 1.0))
    return gamma_rad + state.angle_of_attack_rad * math.cos(state.bank_rad)


def statustext(severity: int, text: str) -> mavlink.MAVLink_message:
    """A STATUSTEXT; text is cut to the 50 characters the message holds."""
    return mavlink.MAVLink_statustext_message(severity, text.encode("ascii", "replace")[:50])
