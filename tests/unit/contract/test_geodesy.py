import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from contract import (
    WGS84_ECCENTRICITY_SQ,
    LocalFrame,
    degrees_e7,
    ecef_to_geodetic,
    ecef_to_ned_rotation,
    geodetic_to_ecef,
    geodetic_to_ned,
    ned_to_geodetic,
    radii_of_curvature_m,
)

HOME = (47.397742, 8.545594)


def test_home_maps_to_home():
    assert ned_to_geodetic(0.0, 0.0, *HOME) == HOME


def test_north_moves_latitude_only():
    lat, lon = ned_to_geodetic(1000.0, 0.0, *HOME)
    assert lon == HOME[1]
    meridional_m, _ = radii_of_curvature_m(HOME[0])
    # to first order, metres over the meridional radius (second-order terms: ~1e-7 at 1 km)
    assert math.isclose(lat - HOME[0], math.degrees(1000.0 / meridional_m), rel_tol=1e-6)


def test_radii_of_curvature_of_wgs84():
    # at the equator the meridional radius is a (1 - e^2) and the normal one a; at the pole both a / sqrt(1 - e^2)
    assert radii_of_curvature_m(0.0) == (6_378_137.0 * (1 - 6.694379990141317e-3), 6_378_137.0)
    assert math.isclose(radii_of_curvature_m(90.0)[0], radii_of_curvature_m(90.0)[1], rel_tol=1e-12)


@given(st.floats(-10_000, 10_000), st.floats(-10_000, 10_000), st.floats(-70, 70))
@settings(max_examples=100, derandomize=True)
def test_map_position_agrees_with_the_ellipsoid(north_m, east_m, home_lat_deg):
    # the simulator's NED is the plane tangent to WGS-84 at home: the ground point below a
    # tangent-plane position must land within centimetres of where the map puts it
    lat0, lon0 = math.radians(home_lat_deg), math.radians(8.5)
    home = geodetic_to_ecef(lat0, lon0, 0.0)
    rows = ecef_to_ned_rotation(lat0, lon0)
    ecef = [home[i] + rows[0][i] * north_m + rows[1][i] * east_m for i in range(3)]
    lat, lon, _ = ecef_to_geodetic(*ecef)
    map_lat, map_lon = ned_to_geodetic(north_m, east_m, home_lat_deg, 8.5)
    _, normal_m = radii_of_curvature_m(home_lat_deg)
    error_north_m = math.radians(map_lat - math.degrees(lat)) * normal_m
    error_east_m = math.radians(map_lon - math.degrees(lon)) * normal_m * math.cos(lat)
    assert math.hypot(error_north_m, error_east_m) < 0.05


@settings(max_examples=200, derandomize=True)
@given(
    north_m=st.floats(-50_000, 50_000),
    east_m=st.floats(-50_000, 50_000),
    home_lat_deg=st.floats(-80, 80),
    home_lon_deg=st.floats(-179, 179),
)
def test_round_trip(north_m, east_m, home_lat_deg, home_lon_deg):
    lat, lon = ned_to_geodetic(north_m, east_m, home_lat_deg, home_lon_deg)
    back_n, back_e = geodetic_to_ned(lat, lon, home_lat_deg, home_lon_deg)
    assert abs(back_n - north_m) < 1e-6
    assert abs(back_e - east_m) < 1e-6


def test_degrees_e7_rounds():
    assert degrees_e7(47.397742) == 473977420
    assert degrees_e7(-0.00000006) == -1


# ---- published WGS-84 values -------------------------------------------------------
# Tolerances are half a unit of the last digit published, plus the effect of rounded
# inputs where a published output is fed back in.

# NIMA TR8350.2, "Department of Defense World Geodetic System 1984", 3rd ed., Table 3.3
# (WGS 84 ellipsoid derived geometric constants), printed to 4 decimals of a metre and
# e^2 to 14 decimals.
WGS84_SEMI_MINOR_AXIS_M = 6_356_752.3142
WGS84_E2 = 6.69437999014e-3
WGS84_POLAR_RADIUS_OF_CURVATURE_M = 6_399_593.6258
WGS84_MERIDIAN_QUADRANT_M = 10_001_965.7293

# IOGP Publication 373-7-2 (EPSG Guidance Note 7-2), worked example of method 9602
# (geographic/geocentric conversions), a North Sea point on WGS 84: 53 48' 33.820" N,
# 2 07' 46.380" E, h = 73.000 m is X, Y, Z (to the millimetre), with nu, the radius of
# curvature in the prime vertical there.
NORTH_SEA_LAT_RAD = math.radians(53 + 48 / 60 + 33.820 / 3600)
NORTH_SEA_LON_RAD = math.radians(2 + 7 / 60 + 46.380 / 3600)
NORTH_SEA_ECEF_M = (3_771_793.968, 140_253.342, 5_124_304.349)
NORTH_SEA_NU_M = 6_392_088.017

# The same guidance note, worked example of methods 9836 and 9837 (geocentric and
# geographic/topocentric conversions): the topocentric origin 55 N, 5 E, h = 200 m is
# X, Y, Z (to 0.1 mm), and the North Sea point above is U (east), V (north), W (up) from
# it, to the millimetre.
ORIGIN_LAT_DEG, ORIGIN_LON_DEG, ORIGIN_H_M = 55.0, 5.0, 200.0
ORIGIN_ECEF_M = (3_652_755.3058, 319_574.6799, 5_201_547.3536)
NORTH_SEA_UVW_M = (-189_013.869, -128_642.040, -4_220.171)


def test_ellipsoid_constants_are_the_published_ones():
    assert abs(WGS84_ECCENTRICITY_SQ - WGS84_E2) <= 0.5e-14
    _, _, polar_z_m = geodetic_to_ecef(math.pi / 2, 0.0, 0.0)
    assert abs(polar_z_m - WGS84_SEMI_MINOR_AXIS_M) <= 0.5e-4


def test_radii_of_curvature_are_the_published_ones():
    meridional_m, normal_m = radii_of_curvature_m(90.0)
    assert abs(meridional_m - WGS84_POLAR_RADIUS_OF_CURVATURE_M) <= 0.5e-4
    assert abs(normal_m - WGS84_POLAR_RADIUS_OF_CURVATURE_M) <= 0.5e-4
    assert abs(radii_of_curvature_m(math.degrees(NORTH_SEA_LAT_RAD))[1] - NORTH_SEA_NU_M) <= 0.5e-3


def test_the_meridional_radius_integrates_to_the_published_meridian_quadrant():
    # equator to pole along a meridian is the integral of M dphi; 64-point Gauss-Legendre
    # is exact to far below 0.1 mm for a function this smooth
    nodes, weights = np.polynomial.legendre.leggauss(64)
    half_rad = math.radians(45.0)
    arc_m = sum(w * radii_of_curvature_m(45.0 * (x + 1.0))[0] for x, w in zip(nodes, weights, strict=False)) * half_rad
    assert abs(arc_m - WGS84_MERIDIAN_QUADRANT_M) <= 0.5e-4


def test_geodetic_to_ecef_reproduces_the_published_examples():
    computed = geodetic_to_ecef(NORTH_SEA_LAT_RAD, NORTH_SEA_LON_RAD, 73.0)
    assert all(abs(c - p) <= 0.5e-3 for c, p in zip(computed, NORTH_SEA_ECEF_M, strict=False))
    computed = geodetic_to_ecef(math.radians(ORIGIN_LAT_DEG), math.radians(ORIGIN_LON_DEG), ORIGIN_H_M)
    assert all(abs(c - p) <= 0.5e-4 for c, p in zip(computed, ORIGIN_ECEF_M, strict=False))


def test_ecef_to_geodetic_reproduces_the_published_example():
    lat_rad, lon_rad, height_m = ecef_to_geodetic(*NORTH_SEA_ECEF_M)
    # published to 0.001 arcsec; the millimetre rounding of X, Y, Z moves the point by at
    # most 0.87 mm, 3e-5 arcsec at 31 m per arcsecond
    arcsec_tolerance = 0.0005 + 3e-5
    assert abs((math.degrees(lat_rad) - 53 - 48 / 60) * 3600 - 33.820) <= arcsec_tolerance
    assert abs((math.degrees(lon_rad) - 2 - 7 / 60) * 3600 - 46.380) <= arcsec_tolerance
    assert abs(height_m - 73.0) <= 0.87e-3


def test_the_local_frame_is_the_published_topocentric_frame():
    # NED about home is the topocentric frame turned: north = V, east = U, down = -W
    east_m, north_m, up_m = NORTH_SEA_UVW_M
    frame = LocalFrame(ORIGIN_LAT_DEG, ORIGIN_LON_DEG, ORIGIN_H_M)
    computed = frame.ned_from_ecef(*NORTH_SEA_ECEF_M)
    assert all(abs(c - p) <= 0.5e-3 for c, p in zip(computed, (north_m, east_m, -up_m), strict=False))
    # geographic/topocentric (method 9837): north and east from the geographic point; the
    # altitude is above home's height, not along the plane's normal
    n_m, e_m, altitude_m = frame.from_geodetic(NORTH_SEA_LAT_RAD, NORTH_SEA_LON_RAD, 73.0)
    assert abs(n_m - north_m) <= 0.5e-3 and abs(e_m - east_m) <= 0.5e-3 and altitude_m == 73.0 - ORIGIN_H_M
    # and back: the millimetre rounding of U and V is below 2e-5 arcsec
    lat_rad, lon_rad, height_m = frame.to_geodetic(north_m, east_m, 73.0 - ORIGIN_H_M)
    assert abs((math.degrees(lat_rad) - 53 - 48 / 60) * 3600 - 33.820) <= 0.0005
    assert abs((math.degrees(lon_rad) - 2 - 7 / 60) * 3600 - 46.380) <= 0.0005
    assert height_m == 73.0
