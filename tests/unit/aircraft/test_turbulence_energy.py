"""In turbulence the autopilot flies the gusts partly with height (docs/aircraft.md,
"Turbulence and gusts"): its altitude loop's climb-rate request gains
turbulence_speed_climb_gain m/s per m/s of airspeed above its target; in calm air nothing
changes."""

import pytest

from aircraft import JSBSimAircraft, VehicleCommand, speed_climb_gain, tuning_for
from contract import Turbulence

pytestmark = pytest.mark.jsbsim


@pytest.mark.parametrize("model", ["c172p", "J3Cub"])
def test_the_gain_is_the_tunings_in_turbulence_and_zero_in_calm_air(model):
    tuning = tuning_for(model)
    assert speed_climb_gain(tuning, Turbulence.NONE) == 0.0
    for level in (Turbulence.LIGHT, Turbulence.MODERATE, Turbulence.SEVERE):
        assert speed_climb_gain(tuning, level) == tuning.turbulence_speed_climb_gain > 0.0


def test_the_climb_request_trades_airspeed_for_height_only_in_turbulence():
    aircraft = JSBSimAircraft("a", airspeed_mps=52.0)
    fdm = aircraft._fdm
    assert fdm["ap/gain/speed-climb-kp"] == 0.0
    aircraft.set_turbulence(Turbulence.MODERATE, 7)
    assert fdm["ap/gain/speed-climb-kp"] == tuning_for("c172p").turbulence_speed_climb_gain
    # a faster command leaves the aircraft slow for a while: the request is a descent
    aircraft.command(VehicleCommand(56.0, 0.0, 300.0))
    aircraft.advance(0.5)
    altitude_term_fps = fdm["ap/gain/altitude-kp"] * (fdm["ap/altitude-cmd-ft"] - fdm["position/h-sl-ft"])
    speed_error_fps = fdm["velocities/vtrue-fps"] - fdm["ap/airspeed-target-fps"]
    assert speed_error_fps < -5.0
    # the request is computed at the autopilot's outer-loop rate: compare within one step's change
    expected_fps = altitude_term_fps + fdm["ap/gain/speed-climb-kp"] * speed_error_fps
    assert fdm["ap/climb-rate-request-fps"] == pytest.approx(expected_fps, abs=0.2)
    aircraft.set_turbulence(Turbulence.NONE, 7)
    assert fdm["ap/gain/speed-climb-kp"] == 0.0
