"""Engine failure (``Vehicle.set_engine_failed``): the glide, its stall margin, the throttle
demand, the restart and the climb back; the unicycle's glide; VFR_HUD's throttle.

Reference values: the Cessna 172's best glide of about 9:1 at 65 KIAS (its operating
handbook); the glide's airspeed follows from the autopilot's law (docs/aircraft.md,
"Engine failure"): the climb-rate command is -V*/L + k (V - V*), V* the target, L the
tuning's glide ratio, k glide_speed_gain (1/s), so a steady sink s settles the airspeed
at V* + (V*/L - s) / k. Measured on JSBSim 1.3.3 (c172p, 3 deg/s, 800 m above a 488 m
home), once steady: at 45 m/s sink 4.57 m/s, airspeed 45.11 m/s, glide ratio 9.8; at
35 m/s (64 KEAS) glide ratio 9.1; at 30 m/s 6.8 (behind the best glide); sinks steady to
0.1 m/s; back at 800 m 99 s after a restore at 526 m.
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from aircraft import (
    DEFAULT_GLIDE_RATIO,
    JSBSimAircraft,
    Unicycle,
    VehicleCommand,
    VehicleState,
    isa_density_ratio,
    tuning_for,
)
from contract import UNBOUNDED_UNICYCLE, envelope_for
from contract.wire import Mode, decode_datagram, encoder
from sitl.arduplane import Autopilot, BodyRates, Parameters, TelemetryEncoder, arduplane_parameters

ALTITUDE_M = 800.0  # high enough for a minute's glide well above the ground protection
TURN_RPS = math.radians(3.0)  # a gentle turn: 14 deg of bank at 45 m/s
GLIDE_S = 60.0
SETTLE_S = 20.0  # the glide is steady 20 s after the cut (measured: 10 s)


def fly(aircraft, duration_s: float) -> list[VehicleState]:
    """Every physics step's state over ``duration_s``."""
    return [aircraft.advance(aircraft.physics_dt_s) for _ in range(round(duration_s / aircraft.physics_dt_s))]


def stall_tas_mps(model: str, home_alt_m: float, state: VehicleState, margin: float = 1.0) -> float:
    """The 1-g stall true airspeed (times ``margin``) at the state's altitude, m/s."""
    eas_mps = margin * tuning_for(model).stall_equivalent_airspeed_mps
    return eas_mps / math.sqrt(isa_density_ratio(home_alt_m + state.altitude_m))


@pytest.fixture
def c172p():
    made = []

    def build(airspeed_mps: float, model: str = "c172p"):
        aircraft = JSBSimAircraft("e", model, airspeed_mps=airspeed_mps, altitude_m=ALTITUDE_M)
        made.append(aircraft)
        aircraft.command(VehicleCommand(airspeed_mps, TURN_RPS, ALTITUDE_M))
        fly(aircraft, 20.0)
        return aircraft

    yield build
    for aircraft in made:
        aircraft.close()


@pytest.mark.jsbsim
@pytest.mark.parametrize("airspeed_mps", [45.0, 35.0, 30.0])  # trim, best glide, the envelope's minimum
def test_c172p_glides_at_its_airspeed_sinking_above_the_stall_and_turning(c172p, airspeed_mps):
    aircraft = c172p(airspeed_mps)
    home_alt_m = aircraft.frame.home_alt_m
    powered = aircraft.state
    assert 0.3 < powered.throttle_norm < 0.9 and not powered.engine_failed
    aircraft.set_engine_failed(True)
    glide = fly(aircraft, GLIDE_S)
    # Every physics step above the low-speed protection (1.08 Vs as equivalent airspeed),
    # which already stands above the 1-g stall.
    assert all(s.airspeed_mps > stall_tas_mps("c172p", home_alt_m, s, 1.08) for s in glide)
    steady = [s for s in glide if s.time_s - powered.time_s >= SETTLE_S]
    sinks = [-s.climb_rate_mps for s in steady]
    sink_mps = sum(sinks) / len(sinks)
    assert max(sinks) - min(sinks) < 0.3  # measured spread 0.02-0.16 m/s
    ratios = [math.sqrt(s.airspeed_mps**2 - s.climb_rate_mps**2) / -s.climb_rate_mps for s in steady]
    if airspeed_mps == 35.0:  # 64 KEAS at this height: the POH's best glide, ~9:1; measured 9.1
        assert all(r == pytest.approx(9.0, abs=0.5) for r in ratios)
    else:  # slower or faster than the best glide glides steeper (measured 6.8, 9.8)
        assert all(6.0 < r < 9.9 for r in ratios)
    # The glide law: the airspeed settles at V* + (V*/L - sink) / k (V* the command here).
    tuning = tuning_for("c172p")
    expected_mps = airspeed_mps + (airspeed_mps / tuning.glide_ratio - sink_mps) / tuning.glide_speed_gain
    assert all(s.airspeed_mps == pytest.approx(expected_mps, abs=0.1) for s in steady)
    assert all(s.airspeed_mps == pytest.approx(airspeed_mps, abs=0.5) for s in steady)
    assert all(s.turn_rate_rps == pytest.approx(TURN_RPS, rel=0.05) for s in steady)  # measured within 1 %
    # The demand: below the altitude command with no thrust, the throttle asks for all of it.
    assert all(s.throttle_norm == 1.0 and s.engine_failed for s in steady)
    assert steady[-1].altitude_m < ALTITUDE_M - 0.75 * sink_mps * (GLIDE_S - SETTLE_S)


@pytest.mark.jsbsim
def test_c172p_restarts_and_climbs_back_to_its_altitude(c172p):
    aircraft = c172p(45.0)
    home_alt_m = aircraft.frame.home_alt_m
    aircraft.set_engine_failed(True)
    low = fly(aircraft, GLIDE_S)[-1]
    aircraft.set_engine_failed(False)
    assert not aircraft.state.engine_failed
    climb = fly(aircraft, 150.0)
    lost_m = ALTITUDE_M - low.altitude_m
    back = next(s for s in climb if abs(s.altitude_m - ALTITUDE_M) < 1.0)
    # At the 3 m/s climb limit, plus the start (starter cranking a stopped propeller, ~5 s)
    # and the capture: measured 99 s for 274 m.
    climb_limit_mps = envelope_for("c172p").max_climb_rate_mps
    assert climb_limit_mps is not None
    assert back.time_s - low.time_s < lost_m / climb_limit_mps + 15.0
    # The climb-rate command stops at the limit; the aircraft overshoots it by up to 0.5 m/s
    # as the restarted engine's full throttle meets the climb (measured 3.47 m/s).
    assert max(s.climb_rate_mps for s in climb) == pytest.approx(climb_limit_mps, abs=0.6)
    assert all(s.airspeed_mps > stall_tas_mps("c172p", home_alt_m, s, 1.08) for s in climb)
    end = climb[-1]
    assert end.altitude_m == pytest.approx(ALTITUDE_M, abs=1.0)
    assert end.airspeed_mps == pytest.approx(45.0, abs=0.5)
    assert 0.3 < end.throttle_norm < 0.9  # back at the powered demand


@pytest.mark.jsbsim
def test_j3cub_glides_above_its_stall_and_restarts(c172p):
    aircraft = c172p(28.0, model="J3Cub")
    home_alt_m = aircraft.frame.home_alt_m
    aircraft.set_engine_failed(True)
    glide = fly(aircraft, 30.0)
    assert all(s.airspeed_mps > stall_tas_mps("J3Cub", home_alt_m, s, 1.08) for s in glide)
    assert glide[-1].climb_rate_mps < -1.0
    aircraft.set_engine_failed(False)
    climb = fly(aircraft, 60.0)
    assert climb[-1].altitude_m > glide[-1].altitude_m + 30.0


@pytest.mark.jsbsim
def test_a_closed_aircraft_refuses_an_engine_failure():
    aircraft = JSBSimAircraft("e")
    aircraft.close()
    with pytest.raises(RuntimeError, match="closed"):
        aircraft.set_engine_failed(True)


def test_unicycle_sinks_at_airspeed_over_glide_ratio_exactly():
    unicycle = Unicycle("u", airspeed_mps=45.0, altitude_m=300.0, envelope=envelope_for("c172p"), physics_dt_s=0.01)
    unicycle.command(VehicleCommand(45.0, 0.05, 300.0))
    unicycle.set_engine_failed(True)
    state = unicycle.state
    assert state.engine_failed and state.altitude_m == 300.0
    assert state.climb_rate_mps == pytest.approx(-45.0 / DEFAULT_GLIDE_RATIO, rel=1e-12)
    state = unicycle.advance(10.0)
    assert state.altitude_m == pytest.approx(300.0 - 45.0 / DEFAULT_GLIDE_RATIO * 10.0, abs=1e-9)
    assert state.airspeed_mps == 45.0 and state.turn_rate_rps == 0.05  # the command flies on
    assert state.throttle_norm == 0.0  # the unicycle has no throttle


def test_unicycle_climbs_back_at_its_climb_limit_and_then_holds_the_command():
    unicycle = Unicycle("u", airspeed_mps=40.0, altitude_m=300.0, envelope=envelope_for("c172p"),
                        physics_dt_s=0.01, glide_ratio=8.0)
    unicycle.set_engine_failed(True)
    low = unicycle.advance(6.0)  # 5 m/s of sink: 30 m down
    assert low.altitude_m == pytest.approx(270.0, abs=1e-9)
    unicycle.set_engine_failed(False)
    assert unicycle.state.climb_rate_mps == 3.0 and not unicycle.state.engine_failed
    assert unicycle.advance(5.0).altitude_m == pytest.approx(285.0, abs=1e-9)  # 3 m/s
    back = unicycle.advance(6.0)
    assert back.altitude_m == 300.0 and back.climb_rate_mps == 0.0


def test_unicycle_without_a_climb_limit_is_back_at_once():
    unicycle = Unicycle("u", airspeed_mps=20.0, altitude_m=100.0, envelope=UNBOUNDED_UNICYCLE)
    unicycle.set_engine_failed(True)
    assert unicycle.advance(9.0).altitude_m == pytest.approx(80.0, abs=1e-9)
    unicycle.set_engine_failed(False)
    assert unicycle.state.altitude_m == 100.0 and unicycle.state.climb_rate_mps == 0.0


@pytest.mark.parametrize("ratio", [0.0, -3.0, math.nan, math.inf])
def test_unicycle_refuses_a_glide_ratio_that_is_not_a_positive_number(ratio):
    with pytest.raises(ValueError, match="glide_ratio"):
        Unicycle("u", glide_ratio=ratio)


@pytest.mark.parametrize(("throttle_norm", "percent"), [(0.0, 0), (0.654, 65), (1.0, 100), (1.7, 100), (math.nan, 0)])
def test_vfr_hud_reports_the_throttle_demand_in_percent(throttle_norm, percent):
    # ArduPlane's send_vfr_hud: throttle, the demand in percent (uint16).
    vehicle = Unicycle("u", airspeed_mps=40.0, altitude_m=300.0)
    state = replace(vehicle.state, throttle_norm=throttle_norm)
    telemetry = TelemetryEncoder(encoder(1), (47.0, 8.0, 488.0), 0)
    autopilot = Autopilot(Parameters(arduplane_parameters(1, UNBOUNDED_UNICYCLE, 40.0, 3.0)), state, Mode.GUIDED)
    autopilot.update(0.0, 0.05, state)
    packets = telemetry.packets(["VFR_HUD"], 1.0, state, autopilot, BodyRates())
    (hud,) = [m for p in packets for m in (decode_datagram(p) or []) if m.get_type() == "VFR_HUD"]
    assert hud.throttle == percent
