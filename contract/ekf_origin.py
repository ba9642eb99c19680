"""An autopilot's EKF origin, the local frame ArduPilot reports about it, and where that
frame's points lie in a mission's shared :class:`~contract.geodesy.LocalFrame`.

A real autopilot sets its EKF origin where it first gets a GPS fix, so no two aircraft's
LOCAL_POSITION_NED share a frame. The origin travels as GPS_GLOBAL_ORIGIN: latitude and
longitude in int32 1e-7 degrees, altitude in int32 mm above sea level
(``GCS_MAVLINK::send_gps_global_origin``, libraries/GCS_MAVLink/GCS_Common.cpp), so an
:class:`EkfOrigin` holds exactly those integers.

ArduPilot's local north and east are not a tangent plane. ``Location::get_distance_NE``
(libraries/AP_Common/Location.cpp) maps latitude and longitude flat:

    north = (lat - lat0) * LATLON_TO_M
    east  = (lon - lon0) * LATLON_TO_M * cos((lat + lat0) / 2)

with lat, lon in 1e-7 degrees and LATLON_TO_M = 0.01113195 m (libraries/AP_Math/definitions.h:
a sphere of 6378137 m), and ``Location::offset`` is its inverse. Down is the altitude
difference to the origin (``get_vector_from_origin_NEU``: altitude above origin), not a
tangent-plane coordinate. On the WGS-84 ellipsoid at 47 deg that north is 0.13 % long and
that east 0.18 % short of metres (the meridional and normal radii are 6370.1 km and
6389.7 km), 10 m and 15 m 8 km from the origin: the guidance must invert this map, not take
it for metres. :class:`OriginPlacement` does, exactly, then places the point through ECEF.

Velocities in LOCAL_POSITION_NED are NED at the aircraft, whose north turns from the mission
home's by the convergence of the meridians (:meth:`LocalFrame.heading_from_local`, 1.7 mrad
10 km east or west at 47 deg); they are turned by it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from contract.geodesy import LocalFrame, Vector3, geodetic_to_ecef

#: Metres per 1e-7 degree of latitude in ArduPilot's flat-earth map (libraries/AP_Math/definitions.h).
LATLON_TO_M = 0.01113195
#: Radians of latitude per metre of ArduPilot's local north.
_RAD_PER_M = math.radians(1e-7) / LATLON_TO_M
_INT32_MIN, _INT32_MAX = -(1 << 31), (1 << 31) - 1


@dataclass(frozen=True)
class EkfOrigin:
    """An EKF origin as GPS_GLOBAL_ORIGIN carries it: latitude and longitude, 1e-7 deg;
    altitude above sea level, mm."""

    lat_e7: int
    lon_e7: int
    alt_mm: int

    def __post_init__(self) -> None:
        for name, value in (("lat_e7", self.lat_e7), ("lon_e7", self.lon_e7), ("alt_mm", self.alt_mm)):
            if not isinstance(value, int) or not _INT32_MIN <= value <= _INT32_MAX:
                raise ValueError(f"EkfOrigin.{name} must be an int32, got {value!r}")
        if not -900_000_000 < self.lat_e7 < 900_000_000:
            raise ValueError(f"EkfOrigin.lat_e7 must lie strictly between the poles, got {self.lat_e7}")
        if not -1_800_000_000 <= self.lon_e7 <= 1_800_000_000:
            raise ValueError(f"EkfOrigin.lon_e7 must be a longitude in [-180, 180] deg, got {self.lon_e7}")

    @classmethod
    def at(cls, lat_deg: float, lon_deg: float, alt_m: float) -> EkfOrigin:
        """The origin the wire can say nearest to (lat_deg, lon_deg, alt_m above sea level)."""
        for name, value in (("lat_deg", lat_deg), ("lon_deg", lon_deg), ("alt_m", alt_m)):
            if not math.isfinite(value):
                raise ValueError(f"an EKF origin's {name} must be finite, got {value!r}")
        return cls(int(round(lat_deg * 1e7)), int(round(lon_deg * 1e7)), int(round(alt_m * 1000.0)))

    @property
    def lat_deg(self) -> float:
        return self.lat_e7 * 1e-7

    @property
    def lon_deg(self) -> float:
        return self.lon_e7 * 1e-7

    @property
    def alt_m(self) -> float:
        return self.alt_mm * 1e-3

    def local_from_geodetic(self, lat_rad: float, lon_rad: float, height_m: float) -> Vector3:
        """ArduPilot's (north, east, down), m, about this origin of a geodetic position
        (``Location::get_distance_NE``, down the altitude below the origin's)."""
        lat0 = math.radians(self.lat_deg)
        dlon = (lon_rad - math.radians(self.lon_deg) + math.pi) % (2.0 * math.pi) - math.pi  # diff_longitude
        return ((lat_rad - lat0) / _RAD_PER_M,
                dlon / _RAD_PER_M * math.cos(0.5 * (lat_rad + lat0)),
                self.alt_m - height_m)

    def geodetic_from_local(self, north_m: float, east_m: float, down_m: float) -> Vector3:
        """(lat rad, lon rad, height m) of ArduPilot's local point; inverse of :meth:`local_from_geodetic`."""
        lat0 = math.radians(self.lat_deg)
        lat_rad = lat0 + north_m * _RAD_PER_M
        return lat_rad, math.radians(self.lon_deg) + east_m * _RAD_PER_M / math.cos(0.5 * (lat_rad + lat0)), \
            self.alt_m - down_m


class OriginPlacement:
    """Places LOCAL_POSITION_NED about ``origin`` in ``frame``: everything that depends on
    the origin and the frame alone is worked out once, here, so a sample costs one cosine
    for the longitude, the point's ECEF position and one sine for the convergence."""

    __slots__ = ("_alt0_m", "_home_alt_m", "_home_lat_rad", "_home_lon_rad", "_lat0_rad", "_lon0_rad",
                 "_offset", "_rows", "origin")

    def __init__(self, origin: EkfOrigin, frame: LocalFrame) -> None:
        self.origin = origin
        self._lat0_rad = math.radians(origin.lat_deg)
        self._lon0_rad = math.radians(origin.lon_deg)
        self._alt0_m = origin.alt_m
        north_row, east_row, _, offset = frame.ecef_to_ned_affine()
        self._rows = north_row, east_row
        self._offset = offset
        self._home_lat_rad, self._home_lon_rad = frame.home_lat_rad, frame.home_lon_rad
        self._home_alt_m = frame.home_alt_m

    def place(self, north_m: float, east_m: float, down_m: float, vn_mps: float, ve_mps: float
              ) -> tuple[float, float, float, float, float]:
        """(north m, east m, altitude m above the frame's home, velocity north and east m/s,
        in the frame's axes) of a local point and its horizontal velocity about the origin."""
        lat0 = self._lat0_rad
        lat = lat0 + north_m * _RAD_PER_M
        lon = self._lon0_rad + east_m * _RAD_PER_M / math.cos(0.5 * (lat + lat0))
        height_m = self._alt0_m - down_m
        x, y, z = geodetic_to_ecef(lat, lon, height_m)
        (n0, n1, n2), (e0, e1, e2) = self._rows
        gamma = (lon - self._home_lon_rad) * math.sin(0.5 * (lat + self._home_lat_rad))  # heading_from_local
        cos_g, sin_g = math.cos(gamma), math.sin(gamma)
        return (n0 * x + n1 * y + n2 * z - self._offset[0], e0 * x + e1 * y + e2 * z - self._offset[1],
                height_m - self._home_alt_m, cos_g * vn_mps + sin_g * ve_mps, cos_g * ve_mps - sin_g * vn_mps)


def local_about_origin(frame: LocalFrame, origin: EkfOrigin, north_m: float, east_m: float, altitude_m: float,
                       vn_mps: float, ve_mps: float, near: tuple[float, float] | None = None
                       ) -> tuple[float, float, float, float, float]:
    """What an autopilot with EKF ``origin`` reports (LOCAL_POSITION_NED's north, east, down,
    m, and velocity north and east, m/s, at the aircraft) of a point at ``frame``'s north,
    east and altitude above its home, moving at (vn, ve) in its axes: the inverse of
    :meth:`OriginPlacement.place`. near: a (lat, lon) rad close by, for
    :meth:`LocalFrame.to_geodetic`."""
    lat, lon, height_m = frame.to_geodetic(north_m, east_m, altitude_m, near)
    north_o, east_o, down_o = origin.local_from_geodetic(lat, lon, height_m)
    gamma = (lon - frame.home_lon_rad) * math.sin(0.5 * (lat + frame.home_lat_rad))  # heading_to_local
    cos_g, sin_g = math.cos(gamma), math.sin(gamma)
    return north_o, east_o, down_o, cos_g * vn_mps - sin_g * ve_mps, sin_g * vn_mps + cos_g * ve_mps
