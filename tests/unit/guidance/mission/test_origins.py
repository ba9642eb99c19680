"""[[vehicles]] origin_m and origin_lat_deg/origin_lon_deg: each autopilot's EKF origin
(guidance/mission/vehicles.py, checks.py, Mission.ekf_origin)."""

from __future__ import annotations

import copy
import math

import pytest
from mission_tables import BASE

from contract import DEFAULT_HOME, EkfOrigin, LocalFrame
from guidance.mission import MissionError
from sitl.mission import parse_mission


def with_vehicle_keys(index: int, **keys: object) -> dict:
    data = copy.deepcopy(BASE)
    data["vehicles"][index].update(keys)
    return data


def only_problem(data: dict) -> tuple[str, str]:
    with pytest.raises(MissionError) as info:
        parse_mission(data, "m.toml")
    assert str(info.value).startswith("m.toml: ")
    assert len(info.value.problems) == 1, info.value.problems
    return info.value.problems[0]


def test_by_default_every_origin_is_home_as_the_wire_says_it():
    mission = parse_mission(copy.deepcopy(BASE), "m.toml")
    home = EkfOrigin.at(DEFAULT_HOME.lat_deg, DEFAULT_HOME.lon_deg, DEFAULT_HOME.alt_m)
    assert {mission.ekf_origin(v.name) for v in mission.vehicles} == {home}


def test_origin_m_is_metres_north_and_east_of_home_at_home_altitude():
    mission = parse_mission(with_vehicle_keys(1, origin_m=[3000.0, -4000.0]), "m.toml")
    origin = mission.ekf_origin("w1")
    frame = LocalFrame(*mission.home)
    north_m, east_m, altitude_m = frame.from_geodetic(math.radians(origin.lat_deg), math.radians(origin.lon_deg),
                                                      origin.alt_m)
    # the origin is rounded to 1e-7 deg: 1.1 cm north, 0.75 cm east at most at 47 deg
    assert north_m == pytest.approx(3000.0, abs=0.006) and east_m == pytest.approx(-4000.0, abs=0.004)
    assert altitude_m == pytest.approx(0.0, abs=5e-4)
    assert mission.ekf_origin("w2") == EkfOrigin.at(*mission.home)


def test_origin_in_degrees_is_taken_as_given():
    mission = parse_mission(with_vehicle_keys(2, origin_lat_deg=47.42, origin_lon_deg=8.5), "m.toml")
    assert mission.ekf_origin("w2") == EkfOrigin(474200000, 85000000, 488000)


@pytest.mark.parametrize(("keys", "where", "why"), [
    ({"origin_m": [1.0, 2.0], "origin_lat_deg": 47.4}, "vehicles[1].origin_m", "not both"),
    ({"origin_lat_deg": 47.4}, "vehicles[1].origin_lon_deg", "missing key (expected a number: origin_lat_deg needs"),
    ({"origin_lon_deg": 8.5}, "vehicles[1].origin_lat_deg", "missing key"),
    ({"origin_m": [1.0]}, "vehicles[1].origin_m", "expected two numbers [north_m, east_m], got [1.0]"),
    ({"origin_m": "north"}, "vehicles[1].origin_m", "expected two numbers [north_m, east_m]"),
    ({"origin_m": [60_000.0, 0.0]}, "vehicles[1].origin_m", "within 50 km of [home], got 60.0 km away"),
    ({"origin_lat_deg": 48.4, "origin_lon_deg": 8.5}, "vehicles[1].origin_lat_deg", "within 50 km of [home]"),
    ({"origin_lat_deg": 95.0, "origin_lon_deg": 8.5}, "vehicles[1].origin_lat_deg", "expected a latitude"),
    ({"origin_lat_deg": 47.4, "origin_lon_deg": "east"}, "vehicles[1].origin_lon_deg", "expected a number"),
])
def test_a_wrong_origin_is_named_with_what_was_expected(keys, where, why):
    key, message = only_problem(with_vehicle_keys(1, **keys))
    assert key == where and why in message
