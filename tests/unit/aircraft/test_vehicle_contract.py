"""The Vehicle contract, checked on every implementation: the ideal unicycle and JSBSim.

Each check uses only the interface (aircraft/vehicle.py), so a new vehicle joins by adding
one factory below. Tolerances are loose enough for a real aircraft (it banks into a turn
and settles) and tight enough to catch unit or sign mistakes: knots, feet or degrees, a
left turn for a right one.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from aircraft import JSBSimAircraft, Unicycle, Vehicle, VehicleCommand, VehicleState, steps_for
from contract import FlownCommand, envelope_for

AIRSPEED_MPS = 45.0
ALTITUDE_M = 300.0


def make_unicycle(heading_rad: float = 0.0) -> Vehicle:
    return Unicycle("u", 0.0, 0.0, heading_rad, AIRSPEED_MPS, ALTITUDE_M, envelope_for("c172p"), 1 / 120)


def make_jsbsim(heading_rad: float = 0.0) -> Vehicle:
    return JSBSimAircraft("j", "c172p", 0.0, 0.0, heading_rad, AIRSPEED_MPS, ALTITUDE_M)


FACTORIES = [
    pytest.param(make_unicycle, id="unicycle"),
    pytest.param(make_jsbsim, id="jsbsim-c172p", marks=pytest.mark.jsbsim),
]


@pytest.fixture(params=FACTORIES)
def factory(request):
    made = []

    def build(heading_rad: float = 0.0) -> Vehicle:
        vehicle = request.param(heading_rad)
        made.append(vehicle)
        return vehicle

    yield build
    for vehicle in made:
        vehicle.close()


def hold(vehicle: Vehicle, command: VehicleCommand, duration_s: float) -> VehicleState:
    vehicle.command(command)
    state = vehicle.state
    for _ in range(round(duration_s / 0.05)):
        state = vehicle.advance(0.05)
    return state


def test_is_a_vehicle(factory):
    vehicle = factory()
    assert isinstance(vehicle, Vehicle)
    assert vehicle.physics_dt_s > 0
    assert vehicle.envelope.max_airspeed_mps > vehicle.envelope.min_airspeed_mps


def test_advance_moves_time_in_whole_physics_steps(factory):
    vehicle = factory()
    dt_s = vehicle.physics_dt_s
    t_s = vehicle.state.time_s
    for duration_s in (0.05, 0.013, 0.0, 1.0, 0.3 * dt_s):
        state = vehicle.advance(duration_s)
        assert state.time_s - t_s == pytest.approx(steps_for(duration_s, dt_s) * dt_s, abs=1e-9)
        assert state.time_s / dt_s == pytest.approx(round(state.time_s / dt_s), abs=1e-6)
        assert vehicle.state is state or vehicle.state == state
        t_s = state.time_s


def test_state_is_finite_and_in_si_units(factory):
    vehicle = factory(heading_rad=3.0)
    state = hold(vehicle, VehicleCommand(AIRSPEED_MPS, 0.05, ALTITUDE_M), 5.0)
    for field in dataclasses.fields(VehicleState):
        value = getattr(state, field.name)
        if field.name != "flown":
            assert math.isfinite(value), field.name
    assert isinstance(state.flown, FlownCommand)
    assert -math.pi < state.heading_rad <= math.pi
    assert -math.pi <= state.course_rad <= math.pi
    # m/s, not knots or ft/s; metres, not feet; rad/s, not deg/s.
    assert state.airspeed_mps == pytest.approx(AIRSPEED_MPS, abs=1.0)
    assert state.altitude_m == pytest.approx(ALTITUDE_M, abs=3.0)
    assert state.turn_rate_rps == pytest.approx(0.05, abs=0.005)
    assert state.ground_speed_mps == pytest.approx(math.hypot(state.velocity_north_mps, state.velocity_east_mps))
    assert abs(state.climb_rate_mps) < 1.0
    # The coordinated bank for 0.05 rad/s at 45 m/s is 12.9 deg: radians, right wing down.
    assert state.bank_rad == pytest.approx(math.atan(AIRSPEED_MPS * 0.05 / 9.80665), abs=math.radians(2.0))


@pytest.mark.parametrize("heading_deg", [0.0, 135.0, -100.0])
def test_straight_command_flies_along_the_heading(factory, heading_deg):
    vehicle = factory(heading_rad=math.radians(heading_deg))
    start = vehicle.state
    end = hold(vehicle, VehicleCommand(AIRSPEED_MPS, 0.0, ALTITUDE_M), 10.0)
    dn, de = end.north_m - start.north_m, end.east_m - start.east_m
    assert math.hypot(dn, de) == pytest.approx(AIRSPEED_MPS * 10.0, rel=0.02)
    track_error_rad = math.remainder(math.atan2(de, dn) - math.radians(heading_deg), 2 * math.pi)
    heading_error_rad = math.remainder(end.heading_rad - math.radians(heading_deg), 2 * math.pi)
    assert math.degrees(track_error_rad) == pytest.approx(0.0, abs=1.0)
    assert math.degrees(heading_error_rad) == pytest.approx(0.0, abs=1.0)


def test_positive_turn_rate_turns_right(factory):
    vehicle = factory(heading_rad=0.0)  # nose north
    start = vehicle.state
    end = hold(vehicle, VehicleCommand(AIRSPEED_MPS, 0.1, ALTITUDE_M), 6.0)
    # Clockwise seen from above: the heading grows (north toward east) ...
    turned_rad = math.remainder(end.heading_rad - start.heading_rad, 2 * math.pi)
    assert 0.3 < turned_rad < 0.65  # 0.1 rad/s for 6 s, less the roll-in of a real aircraft
    assert end.turn_rate_rps > 0
    # ... and the aircraft ends up east of its start line, banked right.
    assert end.east_m - start.east_m > 20.0
    assert end.bank_rad > 0


def test_out_of_envelope_requests_are_clamped_and_flagged(factory):
    vehicle = factory()
    env = vehicle.envelope
    flown = vehicle.command(VehicleCommand(1000.0, 0.0, ALTITUDE_M))
    assert flown.airspeed_clamped and flown.airspeed_mps == env.max_airspeed_mps
    flown = vehicle.command(VehicleCommand(AIRSPEED_MPS, 100.0, ALTITUDE_M))
    assert flown.turn_rate_clamped and flown.turn_rate_rps == pytest.approx(env.max_turn_rate_rps(AIRSPEED_MPS))
    flown = vehicle.command(VehicleCommand(-5.0, -100.0, 1e6))
    assert flown.airspeed_clamped and flown.airspeed_mps == env.min_airspeed_mps
    assert flown.turn_rate_clamped and flown.turn_rate_rps < 0
    assert flown.altitude_clamped and flown.altitude_m == env.max_altitude_m
    state = vehicle.advance(0.05)
    assert state.flown == flown and state.flown.clamped


def test_non_finite_request_is_not_flown(factory):
    vehicle = factory()
    before = vehicle.command(VehicleCommand(50.0, 0.05, 320.0))
    flown = vehicle.command(VehicleCommand(math.nan, math.inf, -math.inf))
    assert flown.rejected_non_finite and flown.clamped
    assert (flown.airspeed_mps, flown.turn_rate_rps, flown.altitude_m) == (
        before.airspeed_mps,
        before.turn_rate_rps,
        before.altitude_m,
    )
    state = hold(vehicle, VehicleCommand(math.nan, 0.05, 320.0), 1.0)
    assert state.flown.airspeed_mps == 50.0 and state.flown.rejected_non_finite
    assert all(math.isfinite(getattr(state, f.name)) for f in dataclasses.fields(VehicleState) if f.name != "flown")


def test_wind_changes_ground_velocity_not_airspeed(factory):
    vehicle = factory(heading_rad=0.0)
    calm = hold(vehicle, VehicleCommand(AIRSPEED_MPS, 0.0, ALTITUDE_M), 2.0)
    vehicle.set_wind(-10.0, 5.0)  # air moving south and east
    windy = hold(vehicle, VehicleCommand(AIRSPEED_MPS, 0.0, ALTITUDE_M), 20.0)
    assert windy.airspeed_mps == pytest.approx(calm.airspeed_mps, abs=0.3)
    # Ground velocity = air velocity along the nose + wind.
    assert windy.velocity_north_mps - windy.airspeed_mps * math.cos(windy.heading_rad) == pytest.approx(-10.0, abs=0.3)
    assert windy.velocity_east_mps - windy.airspeed_mps * math.sin(windy.heading_rad) == pytest.approx(5.0, abs=0.3)
    assert windy.ground_speed_mps == pytest.approx(
        math.hypot(windy.velocity_north_mps, windy.velocity_east_mps)
    )
    assert windy.ground_speed_mps < calm.ground_speed_mps - 5.0  # a headwind component


def test_a_bank_command_is_a_coordinated_turn_to_the_right(factory):
    vehicle = factory(heading_rad=0.0)  # nose north
    bank_rad = math.radians(15.0)
    flown = vehicle.command(VehicleCommand(AIRSPEED_MPS, 0.0, ALTITUDE_M, bank_rad=bank_rad))
    assert flown.bank_rad == bank_rad and not flown.clamped
    assert flown.turn_rate_rps == pytest.approx(9.80665 * math.tan(bank_rad) / AIRSPEED_MPS)
    end = hold(vehicle, VehicleCommand(AIRSPEED_MPS, 0.0, ALTITUDE_M, bank_rad=bank_rad), 10.0)
    # Same 2-degree bank and 10 % turn-rate slack as the track-rate check above.
    assert end.bank_rad == pytest.approx(bank_rad, abs=math.radians(2.0))
    assert end.turn_rate_rps == pytest.approx(flown.turn_rate_rps, rel=0.1)
    assert end.east_m > 20.0 and end.flown == flown


def test_a_bank_beyond_the_roll_limit_is_flown_at_the_limit(factory):
    vehicle = factory()
    limit_rad = vehicle.envelope.max_bank_rad
    assert limit_rad is not None
    flown = vehicle.command(VehicleCommand(AIRSPEED_MPS, 0.0, ALTITUDE_M, bank_rad=-1.4))
    assert flown.bank_clamped and flown.bank_rad == -limit_rad
    assert flown.turn_rate_rps == pytest.approx(-vehicle.envelope.max_turn_rate_rps(AIRSPEED_MPS))


def test_a_failed_engine_glides_down_and_a_restored_one_climbs_back(factory):
    vehicle = factory()
    straight = VehicleCommand(AIRSPEED_MPS, 0.0, ALTITUDE_M)
    before = hold(vehicle, straight, 5.0)
    assert not before.engine_failed
    vehicle.set_engine_failed(True)
    assert vehicle.state.engine_failed
    gliding = hold(vehicle, straight, 20.0)
    # No thrust: height pays for the airspeed. A c172p glides at about 9:1 (POH best
    # glide), so 45 m/s sinks 4-5 m/s; anything over 1 m/s says it is not holding height.
    assert gliding.engine_failed and gliding.climb_rate_mps < -1.0
    assert gliding.altitude_m < ALTITUDE_M - 20.0
    assert gliding.airspeed_mps == pytest.approx(AIRSPEED_MPS, rel=0.1)  # flown, not stalled
    vehicle.set_engine_failed(False)
    climbing = hold(vehicle, straight, 30.0)
    assert not climbing.engine_failed
    assert climbing.altitude_m > gliding.altitude_m + 30.0  # 3 m/s climb limit, after a start
