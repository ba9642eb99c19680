"""A formation whose autopilots' EKF origins lie kilometres apart flies as one whose
origins agree (docs/arduplane-sitl.md): three c172p in a strict chain (tests/support/
mission_tables.py's BASE), flown twice for 30 s, bridge and guidance in one process.

Tolerance. The guidance inverts ArduPilot's local map exactly (contract/ekf_origin.py), and
both runs use the very origin integers the wire carries, so the two runs differ only by
LOCAL_POSITION_NED's float32 rounding: half an ulp, 0.24-0.49 mm for the 4-8 km the far
origins put between each aircraft and its origin, against 0.01 mm near home. The loop
answers a position error e with k1 e / L of airspeed (5/60 of it per metre here) and
filters it through the aircraft's 4-6 s airspeed lag, so sample noise of 0.5 mm cannot
move an aircraft by more than about that: the trajectories and the formation errors
agree far inside 0.05 m, the bound asked of them (measured: 6e-5 m and 1.6e-5 m). Had
the guidance taken LOCAL_POSITION_NED for tangent-plane metres the far run would place each
aircraft 5-15 m off (contract/ekf_origin.py).
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from mission_tables import BASE
from pymavlink import mavutil

from contract import EkfOrigin, LocalFrame, local_about_origin
from sitl.mission import parse_mission
from sitl.records import load_truth
from sitl.runs import run_mission_in_process

pytestmark = [pytest.mark.sitl, pytest.mark.jsbsim]

DURATION_S = 30.0
#: Each aircraft's EKF origin, m north and east of home: 3.6, 5.1 and 7.2 km off, three ways.
FAR_ORIGINS_M = {"lead": [2000.0, 3000.0], "w1": [-5000.0, 1000.0], "w2": [4000.0, -6000.0]}
AGREE_M = 0.05


def mission_with(origins: dict[str, list[float]] | None):
    data = copy.deepcopy(BASE)
    data["mission"]["duration_s"] = DURATION_S
    data["leader"]["segments"][0]["duration_s"] = DURATION_S
    for vehicle in data["vehicles"]:
        if origins is not None:
            vehicle["origin_m"] = origins[vehicle["name"]]
    return parse_mission(data, "origins.toml")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("origins")
    flown = {}
    for label, origins in (("shared", None), ("far", FAR_ORIGINS_M)):
        mission = mission_with(origins)
        result = run_mission_in_process(mission, out / label)
        flown[label] = (mission, result.summary, load_truth(out / label / "truth.npz"), out / label)
    return flown


def test_formation_errors_agree_whatever_the_origins(runs):
    _, shared, shared_truth, _ = runs["shared"]
    _, far, far_truth, _ = runs["far"]
    for a, b in zip(shared["vehicles"], far["vehicles"], strict=True):
        assert a["name"] == b["name"]
        for key in ("formation_error_final_m", "formation_error_mean_m", "formation_error_max_m"):
            if a[key] is not None:
                assert abs(a[key] - b[key]) < AGREE_M, (a["name"], key, a[key], b[key])
    # the same flight, tick by tick, in the mission frame
    for field in ("north_m", "east_m", "altitude_m"):
        assert np.max(np.abs(getattr(shared_truth, field) - getattr(far_truth, field))) < AGREE_M, field
    for follower in far["vehicles"][1:]:  # and the law flew: 80 m from its slot at worst, 37 m at the end
        assert follower["formation_error_final_m"] < 0.6 * follower["formation_error_max_m"]


def test_tlogs_show_each_aircrafts_own_origin(runs):
    mission, _, truth, folder = runs["far"]
    frame = LocalFrame(*mission.home)
    times_ms = np.round(truth.time_s * 1000).astype(int)
    for v, spec in enumerate(mission.vehicles):
        origin = mission.ekf_origin(spec.name)
        log = mavutil.mavlink_connection(str(folder / f"{spec.name}.tlog"))
        origins, locals_ = [], []
        while (m := log.recv_match(type=["GPS_GLOBAL_ORIGIN", "LOCAL_POSITION_NED"])) is not None:
            (origins if m.get_type() == "GPS_GLOBAL_ORIGIN" else locals_).append(m)
        assert origins and {(m.latitude, m.longitude, m.altitude) for m in origins} == {
            (origin.lat_e7, origin.lon_e7, origin.alt_mm)}
        assert origin == EkfOrigin.at(*frame_point_deg(frame, *FAR_ORIGINS_M[spec.name]), mission.home[2])
        assert len(locals_) > 100
        k = truth.vehicle(spec.name)
        for m in locals_[::50]:
            row = int(np.searchsorted(times_ms, m.time_boot_ms))
            expected = local_about_origin(frame, origin, truth.north_m[row, k], truth.east_m[row, k],
                                          truth.altitude_m[row, k], 0.0, 0.0)
            assert (m.x, m.y, m.z) == pytest.approx(expected[:3], abs=2.0**-10)  # 0.5 ulp below 16384 m
            # about its own origin, 3.6-7.2 km off the mission frame's coordinates
            assert math.hypot(m.x - truth.north_m[row, k], m.y - truth.east_m[row, k]) > 3000.0
        assert v == mission.system_id(spec.name) - 1


def frame_point_deg(frame: LocalFrame, north_m: float, east_m: float) -> tuple[float, float]:
    lat, lon, _ = frame.to_geodetic(north_m, east_m, 0.0)
    return math.degrees(lat), math.degrees(lon)
