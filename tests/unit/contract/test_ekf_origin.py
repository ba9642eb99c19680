"""An EKF origin, ArduPilot's local frame about it, and placing it in a mission's frame
(contract/ekf_origin.py), against contract/geodesy.py's exact ECEF geodesy.

Error budget of a LOCAL_POSITION_NED placed in the mission frame, at mission scale
(aircraft up to ~10 km from their own origin):
- float32 fields: below 8192 m a float32's ulp is 2**-11 m (0.49 mm), up to 16384 m
  2**-10 m; rounding moves a coordinate by half an ulp, and the map's Jacobian is within
  0.2 % of 1, so a placed point moves by at most 0.5 ulp * 1.002 per axis.
- e7 quantisation of the origin: none, because the bridge flies the very integers it sends
  (EkfOrigin); had the guidance used the unquantised origin it would be off by up to
  0.5e-7 deg, 5.6 mm north.
- ArduPilot's flat-earth north/east against a tangent plane: 0.12 % long north and 0.19 %
  short east at 47 deg and 488 m (9.5 m and 15.1 m at 8 km): an error only if LOCAL_POSITION_NED were taken
  for tangent-plane metres; OriginPlacement inverts the flat map exactly instead (the last
  test measures what taking it for metres would cost).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from contract import (
    LATLON_TO_M,
    EkfOrigin,
    LocalFrame,
    OriginPlacement,
    local_about_origin,
    radii_of_curvature_m,
)

HOME = (47.397742, 8.545594, 488.0)
#: Points kilometres from the mission home in different directions (north, east m).
ORIGINS_NE_M = ((0.0, 0.0), (2000.0, 0.0), (0.0, -5000.0), (-6000.0, 5200.0), (5600.0, 5600.0))
POINTS = ((0.0, 0.0, 0.0), (150.0, -80.0, 300.0), (-2500.0, 3100.0, 120.0), (800.0, 800.0, 1500.0))
#: to_geodetic stops once its horizontal residual is below 1e-6 m; the rest is double rounding.
ROUND_TRIP_TOLERANCE_M = 2e-6


def frame_and_origin(north_m: float, east_m: float) -> tuple[LocalFrame, EkfOrigin]:
    frame = LocalFrame(*HOME)
    lat, lon, _ = frame.to_geodetic(north_m, east_m, 0.0)
    return frame, EkfOrigin.at(math.degrees(lat), math.degrees(lon), HOME[2])


def f32(x: float) -> float:
    return float(np.float32(x))


def test_origin_holds_what_gps_global_origin_can_say():
    origin = EkfOrigin.at(47.39774249, 8.54559451, 488.0004)
    assert (origin.lat_e7, origin.lon_e7, origin.alt_mm) == (473977425, 85455945, 488000)
    assert origin.lat_deg == pytest.approx(47.3977425, abs=1e-12)


@pytest.mark.parametrize("fields", [(900_000_000, 0, 0), (0, 1_800_000_001, 0), (0, 0, 1 << 31), (0.5, 0, 0)])
def test_an_origin_out_of_its_fields_is_refused(fields):
    with pytest.raises(ValueError, match="EkfOrigin"):
        EkfOrigin(*fields)


def test_a_non_finite_origin_is_refused():
    with pytest.raises(ValueError, match="alt_m must be finite"):
        EkfOrigin.at(47.0, 8.0, math.nan)


def test_one_unit_of_latitude_is_latlon_to_m_north():
    """ArduPilot's north is (lat - lat0) * LATLON_TO_M per 1e-7 deg (Location::get_distance_NE);
    its east is that times cos of the mean latitude."""
    origin = EkfOrigin(473977420, 85455940, 488000)
    lat0, lon0 = math.radians(origin.lat_deg), math.radians(origin.lon_deg)
    north, east, down = origin.local_from_geodetic(lat0 + math.radians(1e-3), lon0 + math.radians(1e-3), 498.0)
    # lat - lat0 cancels 0.83 rad down to 1.7e-5 rad: 1e-16 * 0.83 / 1.7e-5, about 5e-12 relative
    assert north == pytest.approx(1e4 * LATLON_TO_M, rel=1e-10)
    assert east == pytest.approx(1e4 * LATLON_TO_M * math.cos(lat0 + 0.5 * math.radians(1e-3)), rel=1e-10)
    assert down == pytest.approx(-10.0, abs=1e-9)  # the altitude difference, not a tangent plane's down


def test_geodetic_from_local_inverts_local_from_geodetic():
    origin = EkfOrigin(473977420, 85455940, 488000)
    lat, lon, h = math.radians(47.43), math.radians(8.49), 790.0
    back = origin.geodetic_from_local(*origin.local_from_geodetic(lat, lon, h))
    assert back == pytest.approx((lat, lon, h), abs=1e-15)


@pytest.mark.parametrize("origin_ne_m", ORIGINS_NE_M)
@pytest.mark.parametrize("point", POINTS)
def test_placement_recovers_the_mission_frame_point(origin_ne_m, point):
    """What the bridge reports about an origin km away, placed by the guidance, is the point."""
    frame, origin = frame_and_origin(*origin_ne_m)
    local = local_about_origin(frame, origin, *point, 30.0, -40.0)
    north, east, altitude, vn, ve = OriginPlacement(origin, frame).place(*local)
    assert (north, east) == pytest.approx(point[:2], abs=ROUND_TRIP_TOLERANCE_M)
    assert altitude == pytest.approx(point[2], abs=1e-9)
    assert (vn, ve) == pytest.approx((30.0, -40.0), abs=1e-12)


@pytest.mark.parametrize("origin_ne_m", ORIGINS_NE_M)
def test_placement_is_the_ecef_geodesy_of_the_point(origin_ne_m):
    """Placed from float32 fields, a point 8 km from its origin lands where LocalFrame puts its
    latitude, longitude and height, within the float32 budget (module docstring)."""
    frame, origin = frame_and_origin(*origin_ne_m)
    placement = OriginPlacement(origin, frame)
    for lat_deg, lon_deg, height_m in ((47.41, 8.53, 800.0), (47.36, 8.61, 500.0), (47.44, 8.47, 1900.0)):
        lat, lon = math.radians(lat_deg), math.radians(lon_deg)
        local = origin.local_from_geodetic(lat, lon, height_m)
        assert max(abs(c) for c in local[:2]) < 16384.0
        north, east, altitude, _, _ = placement.place(f32(local[0]), f32(local[1]), f32(local[2]), 0.0, 0.0)
        expected = frame.from_geodetic(lat, lon, height_m)
        budget_m = 0.5 * 2.0**-10 * 1.002
        assert abs(north - expected[0]) <= budget_m and abs(east - expected[1]) <= budget_m
        assert abs(altitude - expected[2]) <= 0.5 * 2.0**-10


def test_velocity_turns_by_the_meridians_convergence():
    """A velocity due local north 8 km east of home is that far from home north: the
    placed velocity's heading is LocalFrame.heading_from_local of the local one."""
    frame, origin = frame_and_origin(0.0, 8000.0)
    lat, lon, h = frame.to_geodetic(0.0, 8000.0, 300.0)
    local = origin.local_from_geodetic(lat, lon, h)
    _, _, _, vn, ve = OriginPlacement(origin, frame).place(*local, 50.0, 0.0)
    assert math.atan2(ve, vn) == pytest.approx(frame.heading_from_local(lat, lon, 0.0), abs=1e-12)
    assert abs(math.atan2(ve, vn)) > 1e-3  # 1.3 mrad at 8 km: turned, not copied
    assert math.hypot(vn, ve) == pytest.approx(50.0, rel=1e-12)


def test_taking_the_local_frame_for_metres_would_be_metres_off():
    """The size of ArduPilot's flat map's scale error, derived from the ellipsoid's radii at
    the home's height h: north reads a/(M + h) - 1 long and east a/(N + h) - 1 short of
    metres (M at the arc's mean latitude: it grows 40 m over 4 km, 5 cm at 8 km); the
    placement has none. rel 2e-3: the tangent plane's departure from the arc, D^3/(3 R^2),
    and the origin's 5 mm quantisation, both below 1 cm of 10 m."""
    frame, origin = frame_and_origin(0.0, 0.0)
    a_m = LATLON_TO_M / math.radians(1e-7)
    h_m = HOME[2]
    placement = OriginPlacement(origin, frame)
    north_local = local_about_origin(frame, origin, 8000.0, 0.0, 0.0, 0.0, 0.0)
    east_local = local_about_origin(frame, origin, 0.0, 8000.0, 0.0, 0.0, 0.0)
    meridional_m, _ = radii_of_curvature_m(origin.lat_deg + math.degrees(4000.0 / 6.37e6))
    _, normal_m = radii_of_curvature_m(origin.lat_deg)
    assert north_local[0] - 8000.0 == pytest.approx(8000.0 * (a_m / (meridional_m + h_m) - 1.0), rel=2e-3)
    assert east_local[1] - 8000.0 == pytest.approx(8000.0 * (a_m / (normal_m + h_m) - 1.0), rel=2e-3)
    assert north_local[0] - 8000.0 > 9.0 and east_local[1] - 8000.0 < -15.0
    assert placement.place(*north_local)[0] == pytest.approx(8000.0, abs=ROUND_TRIP_TOLERANCE_M)
