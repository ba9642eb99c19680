"""Formations in real air, each flown end to end over MAVLink (docs/formations.md,
docs/paper.md §8): strict formations in calm air, behind a ground-referenced leader in a
steady wind, one wingman hit by a gust, and the default circle in moderate turbulence.

The targets are the issue's: in calm air every follower of a strict formation within
0.3 m of its adjoint orbit once settled; behind a ground-referenced virtual leader in a
steady wind (8 m/s for the c172p, 4 m/s, a quarter of the airspeed, for the skywalker)
within 1 m (RMS over the settled part); in moderate turbulence within
3 m RMS and no aircraft below stall. The settled part is the run's second half
(summary.json ``settled_from_s``).
"""

import math

import numpy as np
import pytest

from guidance.guide import UNSEEN_SOURCE, WindUsed
from sitl.arduplane import EKF_WIND_TIME_CONSTANT_S
from sitl.mission import load_mission
from sitl.runs import run_mission

from helpers import short_mission

pytestmark = [pytest.mark.sitl, pytest.mark.jsbsim]

#: The issue's targets, m.
CALM_STRICT_M = 0.3
GROUND_LEADER_IN_WIND_M = 1.0


def followers(summary: dict) -> list[dict]:
    return [v for v in summary["vehicles"] if v["parent"] is not None]


@pytest.mark.parametrize("name", ["circle_c172p", "strict_tree_c172p", "large_tree_c172p", "j3cub_circle",
                                  "circle_skywalker", "strict_tree_skywalker", "large_tree_skywalker",
                                  "paper_example_skywalker"])
def test_strict_formations_in_calm_air_hold_every_follower_within_0_3_m(flights, name):
    f = flights(name)
    assert f.summary["formation_type"] == "strict_rigid_body" and f.summary["ok"]
    for v in followers(f.summary):
        # the largest distance to the adjoint orbit anywhere in the settled part
        assert v["formation_error_max_m"] < CALM_STRICT_M, v["name"]


#: Each ground-circle mission's wind, m/s, and the bound on its guidance's own wind estimate:
#: the estimate takes the nose for the air-relative track, so it is off by about v beta. The
#: c172p's 0.5-1.1 deg of sideslip at 39-55 m/s: at most 55 m/s x 1.1 deg = 1.06 m/s; the
#: skywalker's at most 0.32 deg at up to 20.3 m/s in its mission (truth.npz, track less
#: heading, settled half): 0.11 m/s.
GROUND_CIRCLES = {
    "ground_circle_wind_c172p": (8.0, 55.0 * math.radians(1.1)),
    "ground_circle_wind_skywalker": (4.0, 20.3 * math.radians(0.32)),
}


@pytest.mark.parametrize("name", list(GROUND_CIRCLES))
def test_behind_a_ground_leader_in_a_steady_wind_every_follower_holds_within_1_m(flights, name):
    wind_mps, estimate_bound_mps = GROUND_CIRCLES[name]
    f = flights(name)
    assert f.mission.wind.speed_mps == wind_mps and f.mission.ground_root
    assert f.summary["ok"]
    for v in followers(f.summary):
        assert v["formation_error_rms_m"] < GROUND_LEADER_IN_WIND_M, v["name"]
        # the guidance flew with the WIND message, which reports the steady wind exactly
        assert v["wind_used_rms_error_mps"] < 1e-6, v["name"]
        assert v["wind_estimate_rms_error_mps"] < estimate_bound_mps, v["name"]
        # inside ArduPlane's AIRSPEED_MIN and AIRSPEED_MAX throughout, a quarter of it wind
        assert f.mission.vehicle(v["name"]).envelope.min_airspeed_mps <= v["min_airspeed_mps"]
        assert v["max_airspeed_mps"] <= f.mission.vehicle(v["name"]).envelope.max_airspeed_mps


def test_without_the_wind_a_ground_leader_blows_its_followers_away(tmp_path):
    # docs/paper.md §8: the correction alone would have to cancel the wind,
    # k1 sigma(e) = w, with no solution for ||w|| = 8 > k1 = 4 m/s: the follower of the
    # leader itself drifts away at least ||w|| - k1 = 4 m/s once sigma saturates
    mission = load_mission(short_mission(tmp_path, "ground_circle_wind_c172p", 200.0))
    summary = run_mission(mission, tmp_path / "calm", rerun=False, wind_source="none").summary
    slot = next(v for v in summary["vehicles"] if v["name"] == "slot")
    assert not summary["checks"]["converged"] and slot["convergence_time_s"] is None
    assert slot["formation_error_final_m"] > 100.0


def test_a_gust_on_one_wingman_pushes_it_out_and_it_comes_back(flights):
    f = flights("gust_wingman_c172p")
    gust = f.mission.wind.gusts[0]
    assert gust.vehicles == ("left",)
    truth, t = f.truth, f.truth.time_s
    left, right = f.vehicle("left"), f.vehicle("right")
    assert f.summary["ok"]
    # the WIND of the hit wingman carried the gust (through the autopilot's lag), the
    # other's stayed calm
    with np.load(f.out / "guidance.npz") as g:
        used_east = g["used_wind_east_mps"]
        during = (g["time_s"] >= gust.gust.start_s) & (g["time_s"] <= gust.gust.end_s + 5.0)
        assert np.nanmax(used_east[during, f.guidance.column("left")]) > 0.5 * gust.gust.east_mps
        # (from the first WIND on: before it the guidance flies its own estimate)
        after_first = g["time_s"] >= 2.0
        assert np.nanmax(np.abs(used_east[after_first, f.guidance.column("right")])) < 1e-9
    assert np.abs(truth.wind_east_mps[:, truth.vehicle("right")]).max() < 1e-9
    # pushed out of its slot, back within the tolerance within a minute of the gust's end
    assert left["formation_error_max_m"] > 1.0
    assert gust.gust.start_s < left["convergence_time_s"] < gust.gust.end_s + 60.0
    assert left["formation_error_final_m"] < CALM_STRICT_M
    # the other wingman flew on as in calm air (its error as in circle_c172p's calm run)
    assert right["formation_error_max_m"] < CALM_STRICT_M
    assert (t[-1] - t[0]) > gust.gust.end_s + 60.0


#: The issue's target for the wingmen's settled RMS error in moderate turbulence, m:
#: measured 2.61 and 2.87 m with the mission's seed 7, 2.28-2.85 m with seeds 3, 5, 11, 13
#: and 21 (docs/formations.md).
TURBULENT_RMS_M = 3.0


def test_moderate_turbulence_keeps_every_aircraft_above_stall_and_the_v_together(flights):
    f = flights("circle_turbulence_c172p")
    truth = f.truth
    assert f.summary["ok"]  # every wingman converged within the mission's 10 m and stayed
    for v in followers(f.summary):
        assert v["formation_error_rms_m"] < TURBULENT_RMS_M, v["name"]
    for spec in f.mission.vehicles:
        v = f.vehicle(spec.name)
        n = truth.vehicle(spec.name)
        assert v["airspeed_above_stall"] and not v["crashed"], spec.name
        assert truth.airspeed_mps[:, n].min() > spec.envelope.stall_airspeed_mps, spec.name
        # the turbulence is there: MIL-F-8785C moderate, sigma_u about 3 m/s per axis
        horizontal = np.hypot(truth.turbulence_north_mps[:, n], truth.turbulence_east_mps[:, n])
        assert np.sqrt(np.mean(horizontal**2)) > 2.0, spec.name
    # one turbulent air mass: the aircraft meet nearly the same gusts
    lead, left = truth.vehicle("lead"), truth.vehicle("left")
    difference = truth.turbulence_north_mps[:, left] - truth.turbulence_north_mps[:, lead]
    assert np.sqrt(np.mean(difference**2)) < 0.25 * np.sqrt(np.mean(truth.turbulence_north_mps[:, lead] ** 2))


def test_in_turbulence_the_guidance_flies_the_gusts_wind_lags(flights):
    # the mission's guidance takes WIND with the gusts it lags filled in from the nose
    # ([guidance] wind_source = "gusts"): against the whole wind at each aircraft it is
    # 1.07-1.09 m/s RMS off, where WIND itself (the whole wind through the bridge's 3 s lag,
    # computed here from the truth) is 2.4-2.5 m/s off
    f = flights("circle_turbulence_c172p")
    truth, guidance = f.truth, np.load(f.out / "guidance.npz")
    settled = truth.time_s >= truth.time_s[len(truth.time_s) // 2]
    dt = float(truth.time_s[1] - truth.time_s[0])
    for spec in f.mission.vehicles:
        n = truth.vehicle(spec.name)
        sources = guidance["wind_source"][guidance["time_s"] >= truth.time_s[settled][0], n]
        seen = sources != UNSEEN_SOURCE
        assert seen.mean() > 0.99 and (sources[seen] == int(WindUsed.GUSTS)).all(), spec.name
        whole = np.stack([truth.wind_north_mps[:, n] + truth.turbulence_north_mps[:, n],
                          truth.wind_east_mps[:, n] + truth.turbulence_east_mps[:, n]], axis=1)
        lagged = whole.copy()
        gain = -math.expm1(-dt / EKF_WIND_TIME_CONSTANT_S)
        for k in range(1, len(lagged)):
            lagged[k] = lagged[k - 1] + gain * (whole[k] - lagged[k - 1])
        message_error = np.sqrt(np.mean(np.sum((lagged - whole)[settled] ** 2, axis=1)))
        assert f.vehicle(spec.name)["wind_used_rms_error_mps"] < 0.5 * message_error, spec.name


def test_the_turbulent_run_repeats_bit_for_bit(tmp_path):
    path = short_mission(tmp_path, "circle_turbulence_c172p", 30.0)
    runs = [run_mission(load_mission(path), tmp_path / f"run{k}", rerun=False) for k in range(2)]
    first, second = (np.load(tmp_path / f"run{k}" / "truth.npz") for k in range(2))
    for key in ("north_m", "east_m", "airspeed_mps", "turbulence_north_mps", "turbulence_east_mps"):
        np.testing.assert_array_equal(first[key], second[key])
    assert runs[0].summary["vehicles"] == runs[1].summary["vehicles"]

