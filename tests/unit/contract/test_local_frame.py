"""The NED frame about home used by the JSBSim aircraft (contract/geodesy.py).

Exact references: the WGS84 meridian arc by numerical quadrature, and the heading of a
direction projected onto the home tangent plane. No JSBSim needed.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from contract import (
    WGS84_ECCENTRICITY_SQ,
    WGS84_SEMI_MAJOR_AXIS_M,
    LocalFrame,
    ecef_to_geodetic,
    ecef_to_ned_rotation,
    geodetic_to_ecef,
)

HOME = (47.397742, 8.545594, 488.0)


def meridian_arc_m(lat0_rad: float, lat1_rad: float, height_m: float, steps: int = 2000) -> float:
    """Distance along the meridian at ``height_m`` above the ellipsoid, by Simpson's rule."""

    def radius(lat: float) -> float:
        w = math.sqrt(1.0 - WGS84_ECCENTRICITY_SQ * math.sin(lat) ** 2)
        return WGS84_SEMI_MAJOR_AXIS_M * (1.0 - WGS84_ECCENTRICITY_SQ) / w**3 + height_m

    h = (lat1_rad - lat0_rad) / steps
    total = radius(lat0_rad) + radius(lat1_rad)
    total += sum((4 if k % 2 else 2) * radius(lat0_rad + k * h) for k in range(1, steps))
    return total * h / 3.0


def test_home_is_the_origin():
    frame = LocalFrame(*HOME)
    n, e, a = frame.from_geodetic(math.radians(HOME[0]), math.radians(HOME[1]), HOME[2])
    assert (n, e, a) == (pytest.approx(0.0, abs=1e-6), pytest.approx(0.0, abs=1e-6), pytest.approx(0.0, abs=1e-9))


def test_ten_kilometres_north_on_the_ground_is_the_meridian_arc_to_a_centimetre():
    frame = LocalFrame(*HOME)
    lat_rad, lon_rad, height_m = frame.to_geodetic(10_000.0, 0.0, 0.0)
    assert lon_rad == pytest.approx(math.radians(HOME[1]), abs=1e-12)
    # Home's ground is 488 m above the ellipsoid: the arc at that height (0.77 m longer
    # than at the ellipsoid over 10 km).
    arc_m = meridian_arc_m(math.radians(HOME[0]), lat_rad, HOME[2])
    # The tangent plane measures the chord's projection: shorter than the arc by
    # d^3 / (6 R^2) ~ 4 mm at 10 km.
    assert 0.0 < arc_m - 10_000.0 < 0.01
    assert height_m == HOME[2]


@given(
    north_m=st.floats(-30_000, 30_000),
    east_m=st.floats(-30_000, 30_000),
    altitude_m=st.floats(0, 3_000),
)
def test_geodetic_round_trip_to_a_micrometre(north_m, east_m, altitude_m):
    frame = LocalFrame(*HOME)
    lat, lon, h = frame.to_geodetic(north_m, east_m, altitude_m)
    n, e, a = frame.from_geodetic(lat, lon, h)
    assert abs(n - north_m) < 1e-5 and abs(e - east_m) < 1e-5 and abs(a - altitude_m) < 1e-9
    assert ecef_to_geodetic(*geodetic_to_ecef(lat, lon, h)) == (
        pytest.approx(lat, abs=1e-13),
        pytest.approx(lon, abs=1e-13),
        pytest.approx(h, abs=1e-6),
    )


@given(
    north_m=st.floats(-10_000, 10_000),
    east_m=st.floats(-10_000, 10_000),
    heading_rad=st.floats(-math.pi, math.pi),
)
def test_heading_correction_matches_the_projection_onto_the_home_plane(north_m, east_m, heading_rad):
    frame = LocalFrame(*HOME)
    lat, lon, _ = frame.to_geodetic(north_m, east_m, 0.0)
    # The local direction at (lat, lon), through ECEF, into home NED axes.
    local = (math.cos(heading_rad), math.sin(heading_rad), 0.0)
    rows_here = ecef_to_ned_rotation(lat, lon)
    ecef = [sum(rows_here[r][c] * local[r] for r in range(3)) for c in range(3)]
    rows_home = ecef_to_ned_rotation(frame.home_lat_rad, frame.home_lon_rad)
    n, e = (sum(rows_home[r][c] * ecef[c] for c in range(3)) for r in (0, 1))
    exact = math.atan2(e, n)
    from_local = frame.heading_from_local(lat, lon, heading_rad)
    assert math.remainder(from_local - exact, 2 * math.pi) == pytest.approx(0.0, abs=2e-6)
    assert frame.heading_to_local(lat, lon, from_local) == pytest.approx(heading_rad, abs=1e-12)


def test_meridians_converge_east_of_home():
    frame = LocalFrame(*HOME)
    lat, lon, _ = frame.to_geodetic(0.0, 10_000.0, 0.0)
    # Local north 10 km east of home points 1.7 mrad west of home north (47.4 deg).
    assert frame.heading_from_local(lat, lon, 0.0) == pytest.approx(-0.0017, abs=0.0001)


def test_to_geodetic_from_a_nearby_start_is_the_same_point():
    """A moving point's last answer as the start (the bridge's per-tick use) converges to
    the same latitude and longitude: both stop within a micrometre of the point."""
    frame = LocalFrame(*HOME)
    lat0, lon0, _ = frame.to_geodetic(3000.0, -5000.0, 300.0)
    cold = frame.to_geodetic(3002.5, -4998.0, 300.0)
    warm = frame.to_geodetic(3002.5, -4998.0, 300.0, near=(lat0, lon0))
    assert warm[2] == cold[2]
    assert abs(warm[0] - cold[0]) * 6.36e6 < 2e-6 and abs(warm[1] - cold[1]) * 6.39e6 * math.cos(lat0) < 2e-6
    north_m, east_m, _ = frame.from_geodetic(*warm)
    assert (north_m, east_m) == pytest.approx((3002.5, -4998.0), abs=1e-6)
