"""The skywalker model against the coefficients it is built from (ArduPilot's
libraries/SITL/SIM_Plane.h, docs/aircraft.md "The skywalker"), and its autopilot holding
commands inside ArduPlane's 9-22 m/s."""

from __future__ import annotations

import math

import pytest

from aircraft import JSBSimAircraft, VehicleCommand, new_fdm, start_engines, trim_quietly
from contract import FT_M, GRAVITY_MPS2, envelope_for

pytestmark = pytest.mark.jsbsim

CL0, CL_ALPHA = 0.56, 6.9  # SIM_Plane.h c_lift_0, c_lift_a (per rad)
WING_AREA_M2, MASS_KG = 0.45, 2.0  # SIM_Plane.h s; SIM_Plane.cpp mass
LBF_N = 4.4482216152605  # pound-force in newtons
SLUG_FT2_KG_M2 = 1.3558179483314  # JSBSim's inertia unit


def trimmed(airspeed_mps: float, altitude_m: float = 300.0):
    fdm = new_fdm("skywalker", 1.0 / 120.0, autopilot=False)
    fdm["ic/terrain-elevation-ft"] = 488.0 / FT_M
    fdm["ic/h-sl-ft"] = (488.0 + altitude_m) / FT_M
    fdm["ic/vt-fps"] = airspeed_mps / FT_M
    fdm.run_ic()
    start_engines(fdm)
    ok, messages = trim_quietly(fdm)
    assert ok, messages
    return fdm


@pytest.mark.parametrize("airspeed_mps", [9.0, 12.0, 15.0, 22.0])
def test_lift_below_the_stall_is_the_published_linear_lift_curve(airspeed_mps):
    fdm = trimmed(airspeed_mps)
    alpha = fdm["aero/alpha-rad"]
    assert abs(fdm["aero/beta-rad"]) < 1e-3
    # JSBSim reports the wind-axis lift as forces/fwz-aero-lbs, up positive; with no
    # sideslip these are SIM_Plane's stability axes.
    cl = fdm["forces/fwz-aero-lbs"] / (fdm["aero/qbar-psf"] * fdm["metrics/Sw-sqft"])
    # Below the stall the sigmoid's weight is under exp(-50 (0.4712 - alpha)) < 1e-7 at
    # alpha < 0.15 rad; beta below 1e-3 rad turns lift into side force by under 1e-6 of it.
    assert alpha < 0.15
    assert cl == pytest.approx(CL0 + CL_ALPHA * alpha, abs=1e-5)


@pytest.mark.parametrize("airspeed_mps", [9.0, 15.0, 22.0])
def test_trimmed_alpha_carries_the_weight_on_the_published_lift_curve(airspeed_mps):
    fdm = trimmed(airspeed_mps)
    rho = fdm["atmosphere/rho-slugs_ft3"] * 515.378818  # slug/ft^3 to kg/m^3
    qs_n = 0.5 * rho * airspeed_mps**2 * WING_AREA_M2
    alpha = fdm["aero/alpha-rad"]
    # Level flight: lift = weight (JSBSim's local gravity) less the thrust's share along it.
    thrust_n = fdm["propulsion/engine/thrust-lbs"] * LBF_N
    gravity_mps2 = fdm["accelerations/gravity-ft_sec2"] * FT_M
    expected_alpha = ((MASS_KG * gravity_mps2 - thrust_n * math.sin(alpha)) / qs_n - CL0) / CL_ALPHA
    # JSBSim flies on the rotating Earth: the centrifugal acceleration Omega^2 R cos(lat)
    # (0.023 m/s^2 at the default home's 47.4 deg) is the lift the formula leaves out.
    centrifugal_mps2 = 7.2921e-5**2 * 6.371e6 * math.cos(fdm["position/lat-geod-rad"])
    assert alpha == pytest.approx(expected_alpha, abs=MASS_KG * centrifugal_mps2 / (qs_n * CL_ALPHA))


def test_mass_and_estimated_inertias_are_those_documented():
    fdm = trimmed(15.0)
    assert fdm["inertia/mass-slugs"] * 14.593903 == pytest.approx(MASS_KG, rel=1e-6)
    # Roskam's radii of gyration on b = 1.88 m and a 1.2 m fuselage (docs/aircraft.md).
    for axis, kg_m2 in (("ixx", 0.110), ("iyy", 0.104), ("izz", 0.180)):
        assert fdm[f"inertia/{axis}-slugs_ft2"] * SLUG_FT2_KG_M2 == pytest.approx(kg_m2, rel=1e-4)


def test_elevator_runs_out_below_the_stall_speed_of_the_envelope():
    # The lowest level trim (6.9 m/s equivalent) needs almost full up elevator; 0.5 m/s
    # below it the trim fails: the stall of contract/envelopes.toml is that speed.
    fdm = trimmed(7.2)
    assert fdm["fcs/pitch-trim-cmd-norm"] < -0.9
    slow = new_fdm("skywalker", 1.0 / 120.0, autopilot=False)
    slow["ic/h-sl-ft"] = 788.0 / FT_M
    slow["ic/terrain-elevation-ft"] = 488.0 / FT_M
    slow["ic/vt-fps"] = 6.5 / FT_M
    slow.run_ic()
    start_engines(slow)
    ok, _ = trim_quietly(slow)
    assert not ok


def test_envelope_lies_inside_arduplanes_airspeed_limits():
    env = envelope_for("skywalker")
    # ArduPlane AIRSPEED_MIN 9, AIRSPEED_MAX 22 m/s, ROLL_LIMIT_DEG 45 (ArduPlane/Parameters.cpp).
    assert env.min_airspeed_mps >= 9.0 and env.max_airspeed_mps <= 22.0
    assert env.stall_airspeed_mps < env.min_airspeed_mps
    assert env.max_bank_rad == pytest.approx(math.radians(45.0))


@pytest.mark.parametrize("airspeed_mps", [12.0, 15.0, 18.0])
def test_autopilot_holds_airspeed_and_turns_above_the_stall(airspeed_mps):
    aircraft = JSBSimAircraft("t", model="skywalker", airspeed_mps=airspeed_mps, altitude_m=100.0)
    stall_mps = aircraft.envelope.stall_airspeed_mps
    lowest_mps = math.inf
    for bank_deg in (10.0, 30.0, -30.0):
        turn_rps = GRAVITY_MPS2 * math.tan(math.radians(bank_deg)) / airspeed_mps
        aircraft.command(VehicleCommand(airspeed_mps, turn_rps, 100.0))
        states = [aircraft.advance(0.05) for _ in range(400)]
        lowest_mps = min([lowest_mps, *(s.airspeed_mps for s in states)])
        steady = states[-40:]
        # The product's promises (docs/aircraft.md): 0.3 m/s, 2 % of the turn, 3 m.
        assert max(abs(s.airspeed_mps - airspeed_mps) for s in steady) <= 0.3
        assert max(abs(s.turn_rate_rps / turn_rps - 1.0) for s in steady) <= 0.02
        assert max(abs(s.altitude_m - 100.0) for s in states) <= 3.0
    assert lowest_mps > stall_mps


def test_a_slow_command_is_clamped_to_the_envelope_and_flown_above_the_stall():
    aircraft = JSBSimAircraft("t", model="skywalker", airspeed_mps=12.0, altitude_m=100.0)
    flown = aircraft.command(VehicleCommand(3.0, 0.0, 100.0))
    assert flown.airspeed_clamped and flown.airspeed_mps == aircraft.envelope.min_airspeed_mps
    states = [aircraft.advance(0.05) for _ in range(600)]
    assert min(s.airspeed_mps for s in states) > aircraft.envelope.stall_airspeed_mps
    assert states[-1].airspeed_mps == pytest.approx(aircraft.envelope.min_airspeed_mps, abs=0.3)
