import math

from hypothesis import given, settings
from hypothesis import strategies as st

from sitl.geodesy import EARTH_RADIUS_M, degrees_e7, geodetic_to_ned, ned_to_geodetic

HOME = (47.397742, 8.545594)


def test_home_maps_to_home():
    assert ned_to_geodetic(0.0, 0.0, *HOME) == HOME


def test_north_moves_latitude_only():
    lat, lon = ned_to_geodetic(1000.0, 0.0, *HOME)
    assert lon == HOME[1]
    assert math.isclose(lat - HOME[0], math.degrees(1000.0 / EARTH_RADIUS_M), rel_tol=1e-12)


def test_east_degree_grows_with_latitude():
    # one metre east is more longitude at 60 deg than at the equator, by 1/cos(lat)
    _, lon_equator = ned_to_geodetic(0.0, 1000.0, 0.0, 0.0)
    _, lon_60 = ned_to_geodetic(0.0, 1000.0, 60.0, 0.0)
    assert math.isclose(lon_60, 2.0 * lon_equator, rel_tol=1e-12)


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
