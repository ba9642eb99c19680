"""Gusts and turbulence without JSBSim: the 1-cosine profile, the unicycle's gust drift,
the per-aircraft turbulence seeds, the errors for bad input, and the truth columns."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aircraft import Unicycle
from contract import Gust, Turbulence
from guidance.mission import MissionGust, WindSpec
from sitl.records import TruthRecorder, load_truth
from sitl.runs import apply_air, turbulence_seed

GUST = Gust(start_s=2.0, duration_s=5.0, north_mps=3.0, east_mps=-4.0, down_mps=1.0, ramp_s=1.5)


def test_the_profile_rises_holds_and_falls_as_one_minus_cosine():
    # FGWinds::CosineGustProfile: (1 - cos(pi t / ramp)) / 2 on the rise, 1 on the hold,
    # (1 - cos(pi (1 - (t - ramp - hold) / ramp))) / 2 on the fall.
    assert GUST.factor(1.999) == 0.0 and GUST.factor(7.001) == 0.0
    assert GUST.factor(2.75) == pytest.approx(0.5) and GUST.factor(6.25) == pytest.approx(0.5)
    assert GUST.factor(3.5) == 1.0 and GUST.factor(5.5) == 1.0 and GUST.hold_s == pytest.approx(2.0)
    for t in np.linspace(5.5, 7.0, 7):
        fall = (1.0 - math.cos(math.pi * (1.0 - (t - 2.0 - 1.5 - 2.0) / 1.5))) / 2.0
        assert GUST.factor(t) == pytest.approx(fall, abs=1e-12)


def test_the_integral_of_the_profile_is_its_area():
    # Trapezoidal integration of the factor on a fine grid (error ~ h^2, 1e-7 here).
    times = np.linspace(0.0, 9.0, 90001)
    factors = np.array([GUST.factor(t) for t in times])
    cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (factors[1:] + factors[:-1]) * np.diff(times))])
    for k in range(0, len(times), 997):
        assert GUST.factor_integral_s(times[k]) == pytest.approx(cumulative[k], abs=1e-6)
    assert GUST.factor_integral_s(100.0) == pytest.approx(GUST.ramp_s + GUST.hold_s)  # two half ramps + hold


def test_a_unicycle_drifts_with_the_gust_exactly():
    still, gusty = Unicycle("still", airspeed_mps=20.0), Unicycle("gusty", airspeed_mps=20.0)
    gusty.schedule_gust(GUST)
    for _ in range(100):  # 10 s in ticks of 0.1 s
        a, b = still.advance(0.1), gusty.advance(0.1)
        carried_s = GUST.factor_integral_s(b.time_s)
        assert (b.north_m - a.north_m, b.east_m - a.east_m) == pytest.approx((3.0 * carried_s, -4.0 * carried_s))
        f = GUST.factor(b.time_s)
        assert (b.wind_north_mps, b.wind_east_mps, b.wind_down_mps) == pytest.approx((3.0 * f, -4.0 * f, f))
        assert b.track_rad == a.track_rad  # the air-relative track does not see the gust
    assert b.north_m - a.north_m == pytest.approx(3.0 * (GUST.ramp_s + GUST.hold_s))


def test_gust_errors_name_what_is_wrong():
    vehicle = Unicycle("u")
    vehicle.schedule_gust(GUST)
    with pytest.raises(ValueError, match="overlaps the gust at 2-7 s"):
        vehicle.schedule_gust(Gust(6.0, 2.0, 1.0, 0.0))
    vehicle.schedule_gust(Gust(7.5, 2.0, 1.0, 0.0))  # after it: fine
    vehicle.advance(10.0)
    with pytest.raises(ValueError, match="in the past"):
        vehicle.schedule_gust(Gust(9.0, 2.0, 1.0, 0.0))
    with pytest.raises(ValueError, match="expected a Gust"):
        vehicle.schedule_gust((1.0, 2.0))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="ramp_s"):
        Gust(0.0, 1.0, 1.0, 0.0, ramp_s=0.6)
    with pytest.raises(ValueError, match="duration_s"):
        Gust(0.0, 0.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="north_mps must be finite"):
        Gust(0.0, 2.0, math.nan, 0.0)


def test_a_unicycle_has_no_turbulence_model():
    vehicle = Unicycle("u")
    vehicle.set_turbulence(Turbulence.NONE, 7)  # accepted
    with pytest.raises(ValueError, match="'u' is a unicycle, which has no turbulence model"):
        vehicle.set_turbulence(Turbulence.LIGHT, 7)
    with pytest.raises(ValueError, match="turbulence seed must be an integer"):
        vehicle.set_turbulence(Turbulence.NONE, -1)
    with pytest.raises(ValueError, match="turbulence seed must be an integer"):
        vehicle.set_turbulence(Turbulence.NONE, 1.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="not a valid Turbulence"):
        vehicle.set_turbulence("gale", 7)  # type: ignore[arg-type]


def test_independent_turbulence_gives_every_aircraft_its_own_seed_and_shared_one_seed():
    seeds = {turbulence_seed(seed, system_id) for seed in (0, 1, 2, 77) for system_id in range(1, 255)}
    assert len(seeds) == 4 * 254  # distinct for every (mission seed, system id)
    assert all(0 <= s < 2**31 for s in seeds) and 0 <= turbulence_seed(2**40, 3) < 2**31
    assert {turbulence_seed(77, system_id, independent=False) for system_id in range(1, 255)} == {77}


def test_the_mission_air_reaches_the_vehicles_it_hits():
    gust = Gust(1.0, 2.0, 0.0, 5.0)
    wind = WindSpec(north_mps=2.0, gusts=(MissionGust(gust, ("b",)),))
    a, b = Unicycle("a"), Unicycle("b")
    apply_air(a, wind, 1)
    apply_air(b, wind, 2)
    a.advance(2.0), b.advance(2.0)
    assert (a.state.wind_north_mps, a.state.wind_east_mps) == (2.0, 0.0)
    assert (b.state.wind_north_mps, b.state.wind_east_mps) == pytest.approx((2.0, 5.0))
    with pytest.raises(ValueError, match="no turbulence model"):
        apply_air(Unicycle("c"), WindSpec(turbulence=Turbulence.SEVERE), 3)


def test_truth_records_the_track_and_the_wind(tmp_path):
    vehicle = Unicycle("u", heading_rad=0.5, airspeed_mps=20.0)
    vehicle.set_wind(1.0, 2.0)
    vehicle.schedule_gust(Gust(0.0, 1.0, 0.0, 3.0, ramp_s=0.5))
    recorder = TruthRecorder(tmp_path / "truth.npz", ["u"], expected_ticks=20)
    states = []
    for k in range(20):
        states.append(vehicle.advance(0.05))
        recorder.on_tick(0.05 * (k + 1), [states[-1]], [False])
    recorder.close()
    truth = load_truth(tmp_path / "truth.npz")
    assert truth.track_rad[:, 0].tolist() == [s.track_rad for s in states]
    assert truth.wind_east_mps[:, 0].tolist() == [s.wind_east_mps for s in states]
    assert max(truth.wind_east_mps[:, 0]) == pytest.approx(5.0)  # 2 steady + 3 of gust at its peak
    assert np.all(truth.wind_north_mps == 1.0)
    assert np.all(truth.turbulence_north_mps == 0.0) and np.all(truth.turbulence_east_mps == 0.0)
