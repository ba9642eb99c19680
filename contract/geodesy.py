"""The local NED frame about a home point, on the WGS84 ellipsoid, and the latitude and
longitude of its points (MAVLink's 1e-7 degrees) for ground stations' maps.

North and east are coordinates in the plane tangent to the ellipsoid at home (an
Earth-fixed Cartesian frame, so horizontal distances and bearings from home are exact to
well under a centimetre over 10 km). Altitude is the height above the ellipsoid minus
the home height, not minus the tangent-plane down coordinate: 10 km from home the plane
lies 7.8 m above the ground, and aircraft fly heights, not planes. Velocities are
rotated from ECEF into the home frame (so the position's rate of change is the velocity
exactly) and headings measured from local north are corrected by the convergence of the
meridians.

An autopilot's own local frame, about its EKF origin, is not this frame:
:mod:`contract.ekf_origin` places its points here.

All angles in radians unless a name says ``_deg``; lengths in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

WGS84_SEMI_MAJOR_AXIS_M = 6378137.0
WGS84_FLATTENING = 1.0 / 298.257223563
WGS84_ECCENTRICITY_SQ = WGS84_FLATTENING * (2.0 - WGS84_FLATTENING)

Vector3 = tuple[float, float, float]


@dataclass(frozen=True)
class Home:
    """The origin of the local NED frame: geodetic latitude and longitude, degrees, and
    the height of home (and of the terrain) above the ellipsoid, m."""

    lat_deg: float = 47.397742
    lon_deg: float = 8.545594
    alt_m: float = 488.0

    def __post_init__(self) -> None:
        if not (-90.0 <= self.lat_deg <= 90.0 and -180.0 <= self.lon_deg <= 180.0):
            raise ValueError(
                "home must be a latitude in [-90, 90] and a longitude in [-180, 180], "
                f"got {self.lat_deg}, {self.lon_deg}"
            )
        if not math.isfinite(self.alt_m):
            raise ValueError(f"home altitude must be finite, got {self.alt_m!r}")


#: Where every mission flies unless its [home] table says otherwise.
DEFAULT_HOME = Home()


def geodetic_to_ecef(lat_rad: float, lon_rad: float, height_m: float) -> Vector3:
    """Earth-centred Earth-fixed position, m, of a geodetic latitude, longitude and height."""
    sin_lat, cos_lat = math.sin(lat_rad), math.cos(lat_rad)
    prime_vertical_m = WGS84_SEMI_MAJOR_AXIS_M / math.sqrt(1.0 - WGS84_ECCENTRICITY_SQ * sin_lat * sin_lat)
    r_m = (prime_vertical_m + height_m) * cos_lat
    return (
        r_m * math.cos(lon_rad),
        r_m * math.sin(lon_rad),
        (prime_vertical_m * (1.0 - WGS84_ECCENTRICITY_SQ) + height_m) * sin_lat,
    )


def ecef_to_geodetic(x_m: float, y_m: float, z_m: float) -> Vector3:
    """Geodetic (latitude rad, longitude rad, height m) of an ECEF position, m.

    Fixed-point iteration on the latitude; converges to below 1e-12 rad in a few steps
    anywhere near the surface.
    """
    lon_rad = math.atan2(y_m, x_m)
    p_m = math.hypot(x_m, y_m)
    lat_rad = math.atan2(z_m, p_m * (1.0 - WGS84_ECCENTRICITY_SQ))
    height_m = 0.0
    for _ in range(8):
        sin_lat = math.sin(lat_rad)
        prime_vertical_m = WGS84_SEMI_MAJOR_AXIS_M / math.sqrt(1.0 - WGS84_ECCENTRICITY_SQ * sin_lat * sin_lat)
        height_m = p_m / math.cos(lat_rad) - prime_vertical_m
        lat_next = math.atan2(
            z_m, p_m * (1.0 - WGS84_ECCENTRICITY_SQ * prime_vertical_m / (prime_vertical_m + height_m))
        )
        if abs(lat_next - lat_rad) < 1e-14:
            lat_rad = lat_next
            break
        lat_rad = lat_next
    return lat_rad, lon_rad, height_m


def ecef_to_ned_rotation(lat_rad: float, lon_rad: float) -> tuple[Vector3, Vector3, Vector3]:
    """Rows of the rotation taking ECEF vectors to NED vectors at (lat, lon)."""
    sin_lat, cos_lat = math.sin(lat_rad), math.cos(lat_rad)
    sin_lon, cos_lon = math.sin(lon_rad), math.cos(lon_rad)
    return (
        (-sin_lat * cos_lon, -sin_lat * sin_lon, cos_lat),
        (-sin_lon, cos_lon, 0.0),
        (-cos_lat * cos_lon, -cos_lat * sin_lon, -sin_lat),
    )


def _apply(rows: tuple[Vector3, Vector3, Vector3], v: Vector3) -> Vector3:
    return (
        rows[0][0] * v[0] + rows[0][1] * v[1] + rows[0][2] * v[2],
        rows[1][0] * v[0] + rows[1][1] * v[1] + rows[1][2] * v[2],
        rows[2][0] * v[0] + rows[2][1] * v[1] + rows[2][2] * v[2],
    )


def _apply_transposed(rows: tuple[Vector3, Vector3, Vector3], v: Vector3) -> Vector3:
    return (
        rows[0][0] * v[0] + rows[1][0] * v[1] + rows[2][0] * v[2],
        rows[0][1] * v[0] + rows[1][1] * v[1] + rows[2][1] * v[2],
        rows[0][2] * v[0] + rows[1][2] * v[1] + rows[2][2] * v[2],
    )


class LocalFrame:
    """The NED frame tangent to the WGS84 ellipsoid at a home point (lat, lon in degrees,
    height in metres above the ellipsoid)."""

    def __init__(self, home_lat_deg: float, home_lon_deg: float, home_alt_m: float) -> None:
        for name, value in (("home_lat_deg", home_lat_deg), ("home_lon_deg", home_lon_deg), ("home_alt_m", home_alt_m)):
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value!r}")
        if not -90.0 < home_lat_deg < 90.0:
            raise ValueError(f"home_lat_deg must lie strictly between -90 and 90, got {home_lat_deg}")
        self.home_lat_rad = math.radians(home_lat_deg)
        self.home_lon_rad = math.radians(home_lon_deg)
        self.home_alt_m = float(home_alt_m)
        self._home_ecef = geodetic_to_ecef(self.home_lat_rad, self.home_lon_rad, self.home_alt_m)
        self._to_home_ned = ecef_to_ned_rotation(self.home_lat_rad, self.home_lon_rad)

    def ned_from_ecef(self, x_m: float, y_m: float, z_m: float) -> Vector3:
        """Tangent-plane (north, east, down), m, of an ECEF position."""
        h = self._home_ecef
        return _apply(self._to_home_ned, (x_m - h[0], y_m - h[1], z_m - h[2]))

    def heading_from_local(self, lat_rad: float, lon_rad: float, heading_rad: float) -> float:
        """A heading measured from local north at (lat, lon), measured from home north.

        They differ by the convergence of the meridians, (lon - lon_home) times the sine
        of the mean latitude: about 1.7 mrad 10 km east or west of home at 47 deg. The
        formula agrees with projecting the heading onto the home plane to 1e-6 rad within
        10 km of home (1e-5 rad within 30 km) and costs one sine.
        """
        return heading_rad - (lon_rad - self.home_lon_rad) * math.sin(0.5 * (lat_rad + self.home_lat_rad))

    def heading_to_local(self, lat_rad: float, lon_rad: float, heading_rad: float) -> float:
        """Inverse of :meth:`heading_from_local`."""
        return heading_rad + (lon_rad - self.home_lon_rad) * math.sin(0.5 * (lat_rad + self.home_lat_rad))

    def ecef_to_ned_affine(self, scale: float = 1.0) -> tuple[Vector3, Vector3, Vector3, Vector3]:
        """(rows of the ECEF-to-home-NED rotation times ``scale``, and the home-NED offset)
        so that ``ned = rows @ (scale * ecef_in_other_units) - offset``: lets a caller map
        positions given in another length unit with one multiply-add per term."""
        rows = tuple(tuple(scale * c for c in row) for row in self._to_home_ned)
        offset = _apply(self._to_home_ned, self._home_ecef)
        return rows[0], rows[1], rows[2], offset  # type: ignore[return-value]

    def from_geodetic(self, lat_rad: float, lon_rad: float, height_m: float) -> Vector3:
        """(north m, east m, altitude above home m) of a geodetic position."""
        n, e, _ = self.ned_from_ecef(*geodetic_to_ecef(lat_rad, lon_rad, height_m))
        return n, e, height_m - self.home_alt_m

    def to_geodetic(self, north_m: float, east_m: float, altitude_m: float,
                    near: tuple[float, float] | None = None) -> Vector3:
        """(latitude rad, longitude rad, height above the ellipsoid m) of the point at
        tangent-plane north and east and altitude above home; inverse of :meth:`from_geodetic`.

        Starts from the tangent-plane point (or from ``near``, a (lat, lon) rad close by: a
        moving point's last answer, which saves the first guess's cost) and corrects latitude
        and longitude with the local radii of curvature until the horizontal residual is
        below a micrometre.
        """
        height_m = self.home_alt_m + altitude_m
        if near is None:
            h = self._home_ecef
            dx, dy, dz = _apply_transposed(self._to_home_ned, (north_m, east_m, -altitude_m))
            lat_rad, lon_rad, _ = ecef_to_geodetic(h[0] + dx, h[1] + dy, h[2] + dz)
        else:
            lat_rad, lon_rad = near
        for _ in range(20):
            n, e, _ = self.from_geodetic(lat_rad, lon_rad, height_m)
            north_err_m, east_err_m = north_m - n, east_m - e
            if abs(north_err_m) < 1e-6 and abs(east_err_m) < 1e-6:
                break
            sin_lat = math.sin(lat_rad)
            w = math.sqrt(1.0 - WGS84_ECCENTRICITY_SQ * sin_lat * sin_lat)
            meridian_m = WGS84_SEMI_MAJOR_AXIS_M * (1.0 - WGS84_ECCENTRICITY_SQ) / (w * w * w) + height_m
            prime_vertical_m = WGS84_SEMI_MAJOR_AXIS_M / w + height_m
            lat_rad += north_err_m / meridian_m
            lon_rad += east_err_m / (prime_vertical_m * math.cos(lat_rad))
        return lat_rad, lon_rad, height_m

def radii_of_curvature_m(lat_deg: float) -> tuple[float, float]:
    """(meridional, normal) radii of curvature of the WGS-84 ellipsoid at ``lat_deg``, m."""
    w_sq = 1.0 - WGS84_ECCENTRICITY_SQ * math.sin(math.radians(lat_deg)) ** 2
    normal_m = WGS84_SEMI_MAJOR_AXIS_M / math.sqrt(w_sq)
    return normal_m * (1.0 - WGS84_ECCENTRICITY_SQ) / w_sq, normal_m


def ned_to_geodetic(
    north_m: float, east_m: float, home_lat_deg: float, home_lon_deg: float
) -> tuple[float, float]:
    """(lat_deg, lon_deg) of the tangent-plane point ``north_m``, ``east_m`` from home."""
    lat0, lon0 = math.radians(home_lat_deg), math.radians(home_lon_deg)
    home = geodetic_to_ecef(lat0, lon0, 0.0)
    n_row, e_row, _ = ecef_to_ned_rotation(lat0, lon0)
    lat, lon, _ = ecef_to_geodetic(*(home[i] + n_row[i] * north_m + e_row[i] * east_m for i in range(3)))
    return math.degrees(lat), math.degrees(lon)


def geodetic_to_ned(
    lat_deg: float, lon_deg: float, home_lat_deg: float, home_lon_deg: float
) -> tuple[float, float]:
    """(north_m, east_m) of the tangent-plane point above or below (lat, lon): where the
    ellipsoid's normal there meets the plane. The inverse of :func:`ned_to_geodetic`."""
    lat0, lon0 = math.radians(home_lat_deg), math.radians(home_lon_deg)
    lat, lon = math.radians(lat_deg), math.radians(lon_deg)
    home = geodetic_to_ecef(lat0, lon0, 0.0)
    foot = geodetic_to_ecef(lat, lon, 0.0)
    up = (math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat))
    n_row, e_row, d_row = ecef_to_ned_rotation(lat0, lon0)
    delta = [foot[i] - home[i] for i in range(3)]
    # points along the normal keep their latitude and longitude: slide to the plane (down = 0)
    height = -sum(d_row[i] * delta[i] for i in range(3)) / sum(d_row[i] * up[i] for i in range(3))
    on_plane = [delta[i] + height * up[i] for i in range(3)]
    return sum(n_row[i] * on_plane[i] for i in range(3)), sum(e_row[i] * on_plane[i] for i in range(3))


def degrees_e7(angle_deg: float) -> int:
    """MAVLink's integer degrees times 1e7."""
    return int(round(angle_deg * 1e7))
