"""JSBSim turbulence and gusts: repeatable from a seed, independent across seeds, the
MIL-F-8785C intensity, and 1-cosine gusts at the right times with the right shape."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aircraft import JSBSimAircraft, VehicleCommand, tuning_for, turbulence_floor_mps
from contract import DEFAULT_HOME, FT_M, Gust, Turbulence, envelope_for

pytestmark = pytest.mark.jsbsim

# MIL-F-8785C fig. 7 as FGWinds.cpp tabulates it: sigma (ft/s) against altitude (ft) for
# the exceedance rows used here; JSBSim interpolates linearly in altitude above sea level.
POE_ALTITUDES_FT = (500.0, 1750.0, 3750.0, 7500.0)
POE_SIGMA_FPS = {3: (6.6, 6.9, 7.4, 6.7), 4: (8.6, 9.6, 10.6, 10.1), 6: (15.6, 17.6, 23.0, 23.6)}
SCALE_LENGTH_FT = 1750.0  # L_u = L_w above 2000 ft (MIL-F-8785C sec. 3.7.2.1)


def fly(aircraft: JSBSimAircraft, seconds: float, tick_s: float = 0.25):
    return [aircraft.advance(tick_s) for _ in range(round(seconds / tick_s))]


def test_the_same_seed_repeats_bit_for_bit_and_another_seed_differs():
    runs = {}
    for label, seed in (("a", 11), ("b", 11), ("c", 12)):
        aircraft = JSBSimAircraft(label)
        aircraft.set_turbulence(Turbulence.SEVERE, seed)
        runs[label] = [(s.north_m, s.east_m, s.airspeed_mps, s.turbulence_north_mps, s.bank_rad)
                       for s in fly(aircraft, 20.0)]
        aircraft.close()
    assert runs["a"] == runs["b"]  # exact equality: every float of every state
    differences = np.abs(np.array(runs["a"]) - np.array(runs["c"]))
    assert differences[:, 3].max() > 1.0  # m/s: independent draws of a 6 m/s process


def test_turbulence_is_the_part_the_state_keeps_apart():
    aircraft = JSBSimAircraft("a")
    aircraft.set_wind(3.0, -2.0)
    aircraft.set_turbulence(Turbulence.MODERATE, 5)
    states = fly(aircraft, 30.0)
    assert all((s.wind_north_mps, s.wind_east_mps) == pytest.approx((3.0, -2.0), abs=1e-9) for s in states)
    assert max(abs(s.turbulence_east_mps) for s in states) > 1.0
    aircraft.set_turbulence(Turbulence.NONE, 5)
    assert aircraft.advance(0.05).turbulence_north_mps == 0.0


@pytest.mark.parametrize("level", [Turbulence.LIGHT, Turbulence.SEVERE])
def test_the_turbulence_rms_is_mil_f_8785c_sigma(level):
    # Above 2000 ft ASL sigma_u = sigma_v = the POE table at the altitude. Horizontal
    # components north = xi_u and east = xi_v (no steady wind: FGWinds' psiw is 0),
    # first-order processes of correlation times tau = L / V and tau / 2 (MIL-HDBK-1797
    # forms, eqs. (30), (31) of FGWinds.cpp). The sample variance of such a process over
    # T has relative variance 2 tau / T; averaging u and v over N independent seeds gives
    # relative variance (2 tau + tau) / (4 T N) for sigma^2, a quarter of it for the RMS.
    seeds, seconds = range(1, 13), 600.0
    squares, airspeeds, altitudes_ft = [], [], []
    for seed in seeds:
        aircraft = JSBSimAircraft("a")
        aircraft.set_turbulence(level, seed)
        aircraft.advance(60.0)  # the filters start at zero
        for s in fly(aircraft, seconds):
            squares += [s.turbulence_north_mps**2, s.turbulence_east_mps**2]
            airspeeds.append(s.airspeed_mps)
        altitudes_ft.append(aircraft.altitude_msl_m / FT_M)
        aircraft.close()
    sigma_mps = np.interp(np.mean(altitudes_ft), POE_ALTITUDES_FT, POE_SIGMA_FPS[level.exceedance_index]) * FT_M
    tau_s = SCALE_LENGTH_FT * FT_M / np.mean(airspeeds)
    relative_sd = 0.5 * math.sqrt(3.0 * tau_s / (4.0 * seconds * len(seeds)))
    rms_mps = math.sqrt(np.mean(squares))
    assert rms_mps == pytest.approx(sigma_mps, rel=4.0 * relative_sd)


def test_a_gust_rises_holds_and_falls_on_time():
    aircraft = JSBSimAircraft("a")
    aircraft.set_wind(2.0, 0.0)
    gust = Gust(start_s=1.0, duration_s=3.0, north_mps=-3.0, east_mps=4.0, down_mps=1.5, ramp_s=1.0)
    aircraft.schedule_gust(gust)
    dt_s = aircraft.physics_dt_s
    # ticks of 0.07 s: not a multiple of the start, so advance must split its steps there
    states = fly(aircraft, 5.6, tick_s=7 * dt_s * 1.0)
    assert any(gust.factor(s.time_s) == 1.0 for s in states)
    for s in states:
        # The state carries the wind JSBSim applied over the step that ended at time_s,
        # computed at its start: the profile one physics step late.
        f = gust.factor(s.time_s - dt_s)
        assert (s.wind_north_mps, s.wind_east_mps, s.wind_down_mps) == pytest.approx(
            (2.0 - 3.0 * f, 4.0 * f, 1.5 * f), abs=1e-9)
    assert states[-1].wind_east_mps == pytest.approx(0.0, abs=1e-12)  # over, nothing left


def test_gust_and_seed_errors():
    aircraft = JSBSimAircraft("a")
    aircraft.schedule_gust(Gust(1.0, 2.0, 1.0, 0.0))
    with pytest.raises(ValueError, match="overlaps"):
        aircraft.schedule_gust(Gust(2.0, 2.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="overlaps"):  # JSBSim's gust needs a step to finish
        aircraft.schedule_gust(Gust(3.0, 2.0, 0.0, 1.0))
    aircraft.schedule_gust(Gust(3.1, 2.0, 0.0, 1.0))
    aircraft.advance(6.0)
    with pytest.raises(ValueError, match="in the past"):
        aircraft.schedule_gust(Gust(5.0, 2.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="seed"):
        aircraft.set_turbulence(Turbulence.LIGHT, 2**31)
    with pytest.raises(ValueError, match="not a valid Turbulence"):
        aircraft.set_turbulence("storm", 1)  # type: ignore[arg-type]


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize("turning", [False, True], ids=["straight", "turn"])
def test_severe_turbulence_at_the_lowest_airspeed_neither_stalls_nor_crashes(seed, turning):
    # The envelope's lowest airspeed is raised to 3 sigma_u of severe turbulence above the
    # stall (the tuning's margin); over 3 minutes the true airspeed stays above the 1-g stall speed,
    # the stall equivalent airspeed scaled to true airspeed by the density ratio.
    envelope = envelope_for("c172p")
    aircraft = JSBSimAircraft("a", airspeed_mps=envelope.min_airspeed_mps)
    aircraft.set_turbulence(Turbulence.SEVERE, seed)
    turn_rps = envelope.max_turn_rate_rps(envelope.min_airspeed_mps) if turning else 0.0
    flown = aircraft.command(VehicleCommand(envelope.min_airspeed_mps, turn_rps, 300.0))
    assert flown.airspeed_clamped and flown.airspeed_mps > envelope.min_airspeed_mps + 10.0
    stall_tas_mps = tuning_for("c172p").stall_equivalent_airspeed_mps / math.sqrt(aircraft._fdm["atmosphere/sigma"])
    lowest_mps, lowest_height_m, turned_rad = math.inf, math.inf, 0.0
    for s in fly(aircraft, 180.0, tick_s=0.05):
        lowest_mps = min(lowest_mps, s.airspeed_mps)
        lowest_height_m = min(lowest_height_m, aircraft.height_above_ground_m)
        turned_rad += s.turn_rate_rps * 0.05
    assert lowest_mps > stall_tas_mps
    # 300 m commanded: vertical gusts of 6 m/s RMS against a 3 m/s climb limit cost height
    # (99 m left at worst over 4 seeds, straight and turning), not the aircraft
    assert lowest_height_m > 75.0
    # The raised bank reference keeps the turn to about 1.1 g (Ve / (1.1 Vs + margin))^2:
    # still a steady turn, more than one circle in the 3 minutes, and no drift when straight.
    if turning:
        assert turned_rad > 2.0 * math.pi
    else:
        assert abs(turned_rad) < 0.5


@pytest.mark.parametrize("level", [Turbulence.LIGHT, Turbulence.MODERATE, Turbulence.SEVERE])
def test_the_validator_knows_the_floor_the_autopilot_flies(level):
    # aircraft.autopilot_tuning.turbulence_floor_mps uses the standard atmosphere, the
    # aircraft JSBSim's own: they agree to the atmosphere models' difference (1e-3)
    aircraft = JSBSimAircraft("a", altitude_m=300.0)
    aircraft.set_turbulence(level, 1)
    flown = aircraft.command(VehicleCommand(20.0, 0.0, 300.0))
    assert flown.airspeed_clamped
    assert flown.airspeed_mps == pytest.approx(turbulence_floor_mps("c172p", level, DEFAULT_HOME.alt_m + 300.0),
                                               rel=1e-3)
