"""Flat-earth conversion between local NED metres about home and latitude/longitude.

Good to well under a metre within tens of kilometres of home, which is all a ground
station's map needs; guidance reads positions from LOCAL_POSITION_NED, never from these.
"""

from __future__ import annotations

import math

#: WGS-84 equatorial radius, m.
EARTH_RADIUS_M = 6_378_137.0


def ned_to_geodetic(
    north_m: float, east_m: float, home_lat_deg: float, home_lon_deg: float
) -> tuple[float, float]:
    """(lat_deg, lon_deg) of a point ``north_m``, ``east_m`` from home."""
    lat_deg = home_lat_deg + math.degrees(north_m / EARTH_RADIUS_M)
    # Scale east by the cosine of the home latitude, so the inverse is exact.
    lon_deg = home_lon_deg + math.degrees(east_m / (EARTH_RADIUS_M * math.cos(math.radians(home_lat_deg))))
    return lat_deg, lon_deg


def geodetic_to_ned(
    lat_deg: float, lon_deg: float, home_lat_deg: float, home_lon_deg: float
) -> tuple[float, float]:
    """(north_m, east_m) of a point from home; the inverse of :func:`ned_to_geodetic`."""
    north_m = math.radians(lat_deg - home_lat_deg) * EARTH_RADIUS_M
    east_m = math.radians(lon_deg - home_lon_deg) * EARTH_RADIUS_M * math.cos(math.radians(home_lat_deg))
    return north_m, east_m


def degrees_e7(angle_deg: float) -> int:
    """MAVLink's integer degrees times 1e7."""
    return int(round(angle_deg * 1e7))
