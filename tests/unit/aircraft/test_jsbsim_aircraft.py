"""JSBSimAircraft: trim across the envelope, tracking, step responses, wind, and hygiene.

Tolerances are the product's promises (docs/aircraft.md): airspeed within 0.3 m/s and
track rate within 2 % in steady flight, altitude within 3 m through turn entries. The
measured values are far inside them (see the docs); the margin absorbs JSBSim version
differences, not sloppiness.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import pytest

from aircraft import JSBSimAircraft, TrimError, VehicleCommand, jsbsim_root
from contract import GRAVITY_MPS2, envelope_for

pytestmark = pytest.mark.jsbsim

GUIDANCE_DT_S = 0.05  # commands and state reads at 20 Hz, as the bridge does


def fly(aircraft: JSBSimAircraft, command: VehicleCommand, duration_s: float) -> list:
    """Hold ``command`` for ``duration_s``, returning the state every guidance tick."""
    aircraft.command(command)
    states = []
    end_s = aircraft.state.time_s + duration_s - 1e-9
    while aircraft.state.time_s < end_s:
        states.append(aircraft.advance(GUIDANCE_DT_S))
    return states


def turn_rate_for_bank(airspeed_mps: float, bank_deg: float) -> float:
    return GRAVITY_MPS2 * math.tan(math.radians(bank_deg)) / airspeed_mps


def step_times(states, start_value: float, end_value: float, field: str) -> tuple[float, float]:
    """Seconds after the first state until ``field`` first covers 63 % and 90 % of the step."""
    t0 = states[0].time_s - GUIDANCE_DT_S
    step = end_value - start_value
    t63 = t90 = math.inf
    for s in states:
        fraction = (getattr(s, field) - start_value) / step
        if t63 == math.inf and fraction >= 0.63:
            t63 = s.time_s - t0
        if fraction >= 0.9:
            t90 = s.time_s - t0
            break
    return t63, t90


# -- trim ------------------------------------------------------------------------------


def envelope_trim_cases():
    cases = []
    for model in ("c172p", "J3Cub", "skywalker"):
        env = envelope_for(model)
        airspeeds = (env.min_airspeed_mps, 0.5 * (env.min_airspeed_mps + env.max_airspeed_mps), env.max_airspeed_mps)
        altitudes = (100.0, 1000.0, env.max_altitude_m)
        cases += [(model, v, h) for v in airspeeds for h in altitudes]
    return cases


@pytest.mark.parametrize(("model", "airspeed_mps", "altitude_m"), envelope_trim_cases())
def test_trims_and_holds_level_flight_across_the_envelope(model, airspeed_mps, altitude_m):
    aircraft = JSBSimAircraft("t", model=model, airspeed_mps=airspeed_mps, altitude_m=altitude_m)
    start = aircraft.state
    assert start.airspeed_mps == pytest.approx(airspeed_mps, abs=0.05)
    assert start.altitude_m == pytest.approx(altitude_m, abs=0.05)
    states = fly(aircraft, VehicleCommand(airspeed_mps, 0.0, altitude_m), 30.0)
    # In thin air the stall floor may lift the minimum airspeed; the flown command says so.
    flown_mps = states[-1].flown.airspeed_mps
    assert flown_mps == airspeed_mps or (flown_mps > airspeed_mps and states[-1].flown.airspeed_clamped)
    # A trim is level flight the autopilot can hold: no drift, settled on the command.
    assert max(abs(s.airspeed_mps - flown_mps) for s in states[-100:]) < 0.3
    assert max(abs(s.altitude_m - altitude_m) for s in states) < 2.0
    assert max(abs(s.bank_rad) for s in states) < math.radians(3.0)
    aircraft.close()


def test_stall_floor_lifts_the_minimum_airspeed_only_in_thin_air():
    low = JSBSimAircraft("t", airspeed_mps=30.0, altitude_m=300.0)
    high = JSBSimAircraft("t", airspeed_mps=33.0, altitude_m=3000.0)
    env = low.envelope
    assert low.command(VehicleCommand(env.min_airspeed_mps, 0.0, 300.0)).airspeed_clamped is False
    flown = high.command(VehicleCommand(env.min_airspeed_mps, 1.0, 3000.0))
    assert flown.airspeed_clamped and flown.airspeed_mps > env.min_airspeed_mps + 2.0
    # ... and the turn-rate limit follows the lifted airspeed.
    assert flown.turn_rate_rps == pytest.approx(env.max_turn_rate_rps(flown.airspeed_mps))


@pytest.mark.parametrize("airspeed_mps", [15.0, 120.0])
def test_untrimmable_airspeed_raises_trim_error_naming_the_condition(airspeed_mps):
    with pytest.raises(TrimError) as caught:
        JSBSimAircraft("t", model="c172p", airspeed_mps=airspeed_mps, altitude_m=300.0)
    message = str(caught.value)
    assert "c172p" in message and f"{airspeed_mps:g} m/s" in message and "300 m" in message
    assert isinstance(caught.value, ValueError)


def test_trim_near_the_ground_is_refused_before_jsbsim_sees_it():
    # JSBSim's trim with the wheels near the runway fails or crashes the process.
    with pytest.raises(TrimError, match=r"J3Cub at 30 m/s.*5 m above home"):
        JSBSimAircraft("t", model="J3Cub", airspeed_mps=30.0, altitude_m=5.0)


@pytest.mark.parametrize("argument", ["north_m", "airspeed_mps", "altitude_m", "physics_hz"])
def test_non_finite_arguments_are_rejected(argument):
    with pytest.raises(ValueError, match=argument):
        JSBSimAircraft("t", **{argument: math.nan})


# -- tracking --------------------------------------------------------------------------


@pytest.mark.parametrize("airspeed_mps", [35.0, 45.0, 60.0])
def test_c172p_tracks_airspeed_turn_rate_and_altitude(airspeed_mps):
    aircraft = JSBSimAircraft("t", airspeed_mps=airspeed_mps, altitude_m=300.0)
    fly(aircraft, VehicleCommand(airspeed_mps, 0.0, 300.0), 10.0)  # settle the roll trim
    worst_altitude_m = 0.0
    for bank_deg in (10.0, 20.0, 30.0, -30.0, 0.0):
        turn_rate = turn_rate_for_bank(airspeed_mps, bank_deg)
        states = fly(aircraft, VehicleCommand(airspeed_mps, turn_rate, 300.0), 20.0)
        worst_altitude_m = max([worst_altitude_m, *(abs(s.altitude_m - 300.0) for s in states)])
        steady = states[-40:]  # the last 2 s of 20
        assert max(abs(s.airspeed_mps - airspeed_mps) for s in steady) <= 0.3
        if bank_deg:
            assert max(abs(s.turn_rate_rps / turn_rate - 1.0) for s in steady) <= 0.02
            assert steady[-1].bank_rad == pytest.approx(math.radians(bank_deg), abs=math.radians(3.0))
        else:
            assert max(abs(s.turn_rate_rps) for s in steady) <= 0.002
    assert worst_altitude_m <= 3.0


def test_step_responses_settle(record_property):
    aircraft = JSBSimAircraft("t", airspeed_mps=45.0, altitude_m=300.0)
    fly(aircraft, VehicleCommand(45.0, 0.0, 300.0), 10.0)

    speed_states = fly(aircraft, VehicleCommand(55.0, 0.0, 300.0), 30.0)
    speed_t63, speed_t90 = step_times(speed_states, 45.0, 55.0, "airspeed_mps")
    overshoot_mps = max(s.airspeed_mps for s in speed_states) - 55.0

    turn_rate = turn_rate_for_bank(45.0, 20.0)
    turn_states = fly(aircraft, VehicleCommand(55.0, turn_rate, 300.0), 15.0)
    # 55 m/s at 20 deg of 45 m/s's bank: compare with the flown command.
    turn_t63, turn_t90 = step_times(turn_states, 0.0, turn_rate, "turn_rate_rps")
    for name, value in (("speed_t63_s", speed_t63), ("speed_t90_s", speed_t90),
                        ("turn_t63_s", turn_t63), ("turn_t90_s", turn_t90)):
        record_property(name, round(value, 2))
    # Airspeed: about 6 s time constant, climbing power limits the acceleration.
    assert speed_t63 < 8.0 and speed_t90 < 12.0 and overshoot_mps < 1.0
    assert abs(speed_states[-1].airspeed_mps - 55.0) < 0.1
    # Turn rate: about a second (roll rate and the bank it takes).
    assert turn_t63 < 1.5 and turn_t90 < 2.5
    assert abs(turn_states[-1].turn_rate_rps / turn_rate - 1.0) < 0.02


def test_altitude_steps_follow_the_climb_rate_limit():
    aircraft = JSBSimAircraft("t", airspeed_mps=45.0, altitude_m=300.0)
    max_climb_mps = aircraft.envelope.max_climb_rate_mps
    states = fly(aircraft, VehicleCommand(45.0, 0.0, 360.0), 40.0)
    # The limit applies to the climb-rate command; the response overshoots it by ~10 %.
    assert max(s.climb_rate_mps for s in states) <= max_climb_mps + 0.5
    assert max(s.climb_rate_mps for s in states) >= 0.9 * max_climb_mps
    assert states[-1].altitude_m == pytest.approx(360.0, abs=0.5)
    assert max(s.altitude_m for s in states) < 361.0  # no overshoot worth the name
    assert min(s.airspeed_mps for s in states) > 43.0  # the climb's power is fed forward


def test_air_relative_track_rate_follows_the_command_in_wind():
    aircraft = JSBSimAircraft("t", airspeed_mps=45.0, altitude_m=300.0)
    aircraft.set_wind(6.0, -8.0)  # 10 m/s toward the north-west
    straight = fly(aircraft, VehicleCommand(45.0, 0.0, 300.0), 15.0)
    # Wings level and without sideslip the air moves along the nose: ground velocity is
    # that plus the wind, and the airspeed is back on its command.
    for s in straight[-20:]:
        assert s.airspeed_mps == pytest.approx(45.0, abs=0.3)
        assert s.velocity_north_mps - s.airspeed_mps * math.cos(s.heading_rad) == pytest.approx(6.0, abs=0.3)
        assert s.velocity_east_mps - s.airspeed_mps * math.sin(s.heading_rad) == pytest.approx(-8.0, abs=0.3)
    turn_rate = turn_rate_for_bank(45.0, 25.0)
    fly(aircraft, VehicleCommand(45.0, turn_rate, 300.0), 5.0)
    circle = fly(aircraft, VehicleCommand(45.0, turn_rate, 300.0), 2 * math.pi / turn_rate)
    # The air-relative track rate holds through the circle although the ground track
    # rate swings with the wind.
    assert max(abs(s.turn_rate_rps / turn_rate - 1.0) for s in circle) <= 0.02
    assert max(abs(s.airspeed_mps - 45.0) for s in circle) <= 0.5
    speeds = [s.ground_speed_mps for s in circle]
    assert max(speeds) - min(speeds) == pytest.approx(20.0, abs=1.5)


# -- bank hold -------------------------------------------------------------------------
# Tolerances below are about twice the worst values measured with JSBSim 1.3.3 (c172p, last
# 2 s of 20 s per bank, 300 m): bank 0.047 deg, track rate 1.2 % below the ideal
# coordinated turn g tan(phi)/v, airspeed 0.03 m/s, altitude 0.39 m through all bank entries.
BANK_HOLD_TOLERANCE_RAD = math.radians(0.1)
BANK_TURN_RATE_TOLERANCE = 0.02
BANK_AIRSPEED_TOLERANCE_MPS = 0.1
BANK_ALTITUDE_TOLERANCE_M = 1.0


def bank_command(airspeed_mps: float, bank_deg: float, altitude_m: float = 300.0) -> VehicleCommand:
    return VehicleCommand(airspeed_mps, 0.0, altitude_m, bank_rad=math.radians(bank_deg))


@pytest.mark.parametrize("airspeed_mps", [35.0, 45.0, 60.0])
def test_c172p_holds_a_bank_command_with_airspeed_and_altitude(airspeed_mps):
    aircraft = JSBSimAircraft("t", airspeed_mps=airspeed_mps, altitude_m=300.0)
    fly(aircraft, VehicleCommand(airspeed_mps, 0.0, 300.0), 10.0)  # settle the roll trim
    worst_altitude_m = 0.0
    for bank_deg in (10.0, 20.0, 30.0, -30.0, 0.0):
        states = fly(aircraft, bank_command(airspeed_mps, bank_deg), 20.0)
        worst_altitude_m = max([worst_altitude_m, *(abs(s.altitude_m - 300.0) for s in states)])
        steady = states[-40:]  # the last 2 s of 20
        assert max(abs(s.bank_rad - math.radians(bank_deg)) for s in steady) <= BANK_HOLD_TOLERANCE_RAD
        assert max(abs(s.airspeed_mps - airspeed_mps) for s in steady) <= BANK_AIRSPEED_TOLERANCE_MPS
        assert steady[-1].flown.bank_rad == math.radians(bank_deg)
        if bank_deg:
            turn_rate = turn_rate_for_bank(airspeed_mps, bank_deg)
            assert max(abs(s.turn_rate_rps / turn_rate - 1.0) for s in steady) <= BANK_TURN_RATE_TOLERANCE
        else:
            assert max(abs(s.turn_rate_rps) for s in steady) <= 0.001  # measured 0.0003 rad/s
    assert worst_altitude_m <= BANK_ALTITUDE_TOLERANCE_M


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_bank_beyond_the_roll_limit_is_held_at_the_limit(sign):
    aircraft = JSBSimAircraft("t", airspeed_mps=45.0, altitude_m=300.0)
    limit_rad = aircraft.envelope.max_bank_rad
    assert limit_rad == pytest.approx(math.radians(45.0))
    states = fly(aircraft, bank_command(45.0, sign * 70.0), 20.0)
    assert states[-1].flown.bank_clamped and states[-1].flown.bank_rad == sign * limit_rad
    steady = states[-40:]
    # Measured at the limit: bank within 0.007 deg, track rate 1.1 % below g tan(45 deg)/v.
    assert max(abs(s.bank_rad - sign * limit_rad) for s in steady) <= BANK_HOLD_TOLERANCE_RAD
    max_rate = sign * aircraft.envelope.max_turn_rate_rps(45.0)
    assert max(abs(s.turn_rate_rps / max_rate - 1.0) for s in steady) <= BANK_TURN_RATE_TOLERANCE
    assert max(abs(s.altitude_m - 300.0) for s in states) <= BANK_ALTITUDE_TOLERANCE_M


@pytest.mark.parametrize(("model", "airspeed_mps"), [("c172p", 45.0), ("J3Cub", 30.0)])
def test_switching_between_track_rate_and_bank_hold_is_bumpless(model, airspeed_mps):
    aircraft = JSBSimAircraft("t", model=model, airspeed_mps=airspeed_mps, altitude_m=300.0)
    turn_rate = turn_rate_for_bank(airspeed_mps, 20.0)
    settled = fly(aircraft, VehicleCommand(airspeed_mps, turn_rate, 300.0), 30.0)[-1]
    # Five minutes of bank hold: the track-rate integral, whose loop is open here, would
    # wind up by about 0.5 deg of bank a minute from the 1 % bank-model error if it ran.
    held = fly(aircraft, bank_command(airspeed_mps, 20.0), 300.0)
    back = fly(aircraft, VehicleCommand(airspeed_mps, turn_rate, 300.0), 10.0)
    # Measured: the bank moves 0.16 deg (c172p) entering bank hold (the track-rate
    # correction it drops) and 0.03 deg leaving it.
    assert max(abs(s.bank_rad - settled.bank_rad) for s in held[:200]) <= math.radians(0.3)
    assert max(abs(s.bank_rad - held[-1].bank_rad) for s in back) <= math.radians(0.3)
    assert max(abs(s.altitude_m - 300.0) for s in held + back) <= BANK_ALTITUDE_TOLERANCE_M


# -- frame and extras ------------------------------------------------------------------


def test_positions_are_consistent_with_velocities_over_ten_kilometres():
    aircraft = JSBSimAircraft("t", airspeed_mps=60.0, altitude_m=500.0, heading_rad=math.radians(40.0),
                              north_m=-2000.0, east_m=3000.0)
    start = aircraft.state
    assert (start.north_m, start.east_m) == (pytest.approx(-2000.0, abs=0.01), pytest.approx(3000.0, abs=0.01))
    assert start.heading_rad == pytest.approx(math.radians(40.0), abs=1e-6)
    north_m, east_m = start.north_m, start.east_m
    previous = start
    dt_s = 0.25
    for k in range(680):  # 170 s at 60 m/s: 10 km, gently weaving (+-6 deg of heading)
        aircraft.command(VehicleCommand(60.0, 0.01 * math.sin(0.1 * k * dt_s), 500.0))
        state = aircraft.advance(dt_s)
        # The trapezoidal integral of the ground velocity is good to millimetres here.
        north_m += 0.5 * dt_s * (previous.velocity_north_mps + state.velocity_north_mps)
        east_m += 0.5 * dt_s * (previous.velocity_east_mps + state.velocity_east_mps)
        previous = state
    travelled_m = math.hypot(state.north_m - start.north_m, state.east_m - start.east_m)
    assert travelled_m > 9500.0
    assert abs(state.north_m - north_m) < 0.05 and abs(state.east_m - east_m) < 0.05
    # And the same point through latitude and longitude.
    n, e, _h = aircraft.frame.from_geodetic(
        math.radians(aircraft.latitude_deg), math.radians(aircraft.longitude_deg), aircraft.altitude_msl_m
    )
    assert (n, e) == (pytest.approx(state.north_m, abs=0.01), pytest.approx(state.east_m, abs=0.01))


def test_height_above_ground_is_altitude_above_home_on_flat_terrain():
    aircraft = JSBSimAircraft("t", airspeed_mps=45.0, altitude_m=250.0, home_alt_m=1200.0)
    fly(aircraft, VehicleCommand(45.0, 0.0, 200.0), 20.0)
    assert aircraft.height_above_ground_m == pytest.approx(aircraft.state.altitude_m, abs=0.01)
    assert aircraft.altitude_msl_m == pytest.approx(1200.0 + aircraft.state.altitude_m, abs=0.01)
    assert aircraft.state.altitude_m < 205.0  # it did descend: the property follows


def test_closed_aircraft_refuses_to_fly():
    aircraft = JSBSimAircraft("t")
    aircraft.close()
    with pytest.raises(RuntimeError, match="closed"):
        aircraft.advance(0.05)


# -- hygiene ---------------------------------------------------------------------------


def listing(root: Path) -> dict[str, float]:
    return {str(p.relative_to(root)): p.stat().st_mtime for p in root.rglob("*")}


def test_prints_nothing_and_writes_only_to_its_temporary_folder(capfd, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    package_before = listing(jsbsim_root())
    temp_root = Path(tempfile.gettempdir())
    for model, airspeed_mps in (("c172p", 45.0), ("J3Cub", 30.0)):
        aircraft = JSBSimAircraft("quiet", model=model, airspeed_mps=airspeed_mps)
        aircraft.set_wind(3.0, 4.0)
        fly(aircraft, VehicleCommand(airspeed_mps, 0.1, 320.0), 5.0)
        aircraft.close()
    with pytest.raises(TrimError):  # JSBSim's own trim failure message goes nowhere
        JSBSimAircraft("quiet", model="c172p", airspeed_mps=10.0)
    out, err = capfd.readouterr()
    assert out == "" and err == ""
    assert list(tmp_path.iterdir()) == []
    assert listing(jsbsim_root()) == package_before
    # The derived aircraft files live in a private folder under the system temp dir.
    derived = [p for p in temp_root.glob("formation-jsbsim-*") if p.is_dir()]
    assert derived and all((p / "aircraft").is_dir() for p in derived if p.stat().st_uid == os.getuid())
