"""Stall protection: no command sequence brings a JSBSim aircraft below its stall speed.

Two lines of defence are tested: the envelope clamp (commands outside the envelope are
never flown), and the autopilot's own limits inside JSBSim (airspeed floor, bank limit
from the load factor, climb-to-descent speed protection, angle-of-attack limit), which
also hold with an envelope that lets everything through. Airspeed, height and bank are
sampled at every guidance tick (20 Hz).
"""

from __future__ import annotations

import math
import random

import pytest

from aircraft import JSBSimAircraft, VehicleCommand
from contract import Envelope, envelope_for

pytestmark = pytest.mark.jsbsim

TICK_S = 0.05
NAN = math.nan
INF = math.inf


def fly_sequence(aircraft: JSBSimAircraft, sequence) -> dict[str, float]:
    """Fly (airspeed, turn rate, altitude, seconds) commands; the extremes seen."""
    return fly_commands(aircraft, [(VehicleCommand(v, w, h), seconds) for v, w, h, seconds in sequence])


def fly_bank_sequence(aircraft: JSBSimAircraft, sequence) -> dict[str, float]:
    """Fly (airspeed, bank, altitude, seconds) bank-hold commands; the extremes seen."""
    return fly_commands(aircraft, [(VehicleCommand(v, 0.0, h, bank_rad=b), seconds) for v, b, h, seconds in sequence])


def fly_commands(aircraft: JSBSimAircraft, sequence) -> dict[str, float]:
    """Fly (VehicleCommand, seconds) pairs; the extremes seen, and the bank at each command's end."""
    worst = {"airspeed_mps": math.inf, "height_m": math.inf, "bank_rad": 0.0, "final_banks_rad": []}
    for command, duration_s in sequence:
        aircraft.command(command)
        for _ in range(max(1, round(duration_s / TICK_S))):
            state = aircraft.advance(TICK_S)
            worst["airspeed_mps"] = min(worst["airspeed_mps"], state.airspeed_mps)
            worst["height_m"] = min(worst["height_m"], aircraft.height_above_ground_m)
            worst["bank_rad"] = max(worst["bank_rad"], abs(state.bank_rad))
        worst["final_banks_rad"].append(state.bank_rad)
    return worst


def hostile_sequence(v: float, h: float) -> list[tuple[float, float, float, float]]:
    """Deliberately bad requests around a cruise at airspeed v and altitude h."""
    return [
        (0.0, 0.0, h, 20.0),  # airspeed zero
        (-50.0, 0.0, h + 200.0, 30.0),  # negative airspeed while climbing
        (NAN, NAN, NAN, 5.0),  # nothing finite
        (v, 50.0, h, 20.0),  # a turn rate far beyond any bank limit
        (0.0, -50.0, h + 500.0, 30.0),  # slowest, steepest, climbing: the worst corner
        (INF, -INF, -INF, 20.0),  # infinities
        (1e9, 50.0, -1e9, 20.0),  # fastest, turning, diving to the floor
        (0.0, 0.0, 1e9, 30.0),  # slow climb to the ceiling
        (0.0, 50.0, -1e9, 150.0),  # slowest, steepest turn, down to the floor and there
    ]


def random_sequence(seed: int, v: float, h: float) -> list[tuple[float, float, float, float]]:
    rng = random.Random(seed)

    def pick(low: float, high: float) -> float:
        r = rng.random()
        if r < 0.1:
            return NAN
        if r < 0.2:
            return rng.choice([0.0, -1.0, 1e9, -1e9, INF, -INF])
        return rng.uniform(low, high)

    return [
        (pick(-2 * v, 3 * v), pick(-3.0, 3.0), pick(h - 1000.0, h + 3000.0), rng.choice([0.05, 0.5, 2.0, 5.0, 15.0]))
        for _ in range(60)
    ]


CASES = [
    ("c172p", 45.0, 150.0),
    ("c172p", 40.0, 2500.0),  # thin air: the true stall speed is higher here
    ("J3Cub", 30.0, 150.0),
    ("J3Cub", 30.0, 2000.0),
]


@pytest.mark.parametrize(("model", "airspeed_mps", "altitude_m"), CASES)
def test_hostile_commands_never_stall_or_crash(model, airspeed_mps, altitude_m):
    aircraft = JSBSimAircraft("h", model=model, airspeed_mps=airspeed_mps, altitude_m=altitude_m)
    worst = fly_sequence(aircraft, hostile_sequence(airspeed_mps, altitude_m))
    env = aircraft.envelope
    assert worst["airspeed_mps"] >= env.stall_airspeed_mps
    assert worst["height_m"] > 20.0
    # Bank: the envelope's limit plus the autopilot's 5 deg margin and a small overshoot.
    assert worst["bank_rad"] < env.max_bank_rad + math.radians(10.0)


@pytest.mark.parametrize("seed", [1, 2, 3])
@pytest.mark.parametrize(("model", "airspeed_mps", "altitude_m"), CASES[::2])
def test_random_command_sequences_never_stall(model, airspeed_mps, altitude_m, seed):
    aircraft = JSBSimAircraft("r", model=model, airspeed_mps=airspeed_mps, altitude_m=altitude_m)
    worst = fly_sequence(aircraft, random_sequence(seed, airspeed_mps, altitude_m))
    assert worst["airspeed_mps"] >= aircraft.envelope.stall_airspeed_mps
    assert worst["height_m"] > 20.0


@pytest.mark.parametrize(("model", "airspeed_mps"), [("c172p", 45.0), ("J3Cub", 30.0)])
def test_autopilot_protects_even_when_the_envelope_lets_everything_through(model, airspeed_mps):
    # An envelope with no useful limits: whatever keeps the aircraft flying now happens
    # inside JSBSim.
    permissive = Envelope(
        stall_airspeed_mps=0.0,
        min_airspeed_mps=1.0,
        max_airspeed_mps=200.0,
        max_bank_rad=math.radians(85.0),
        max_climb_rate_mps=30.0,
        min_altitude_m=30.0,
        max_altitude_m=3000.0,
    )
    aircraft = JSBSimAircraft("p", model=model, airspeed_mps=airspeed_mps, altitude_m=300.0, envelope=permissive)
    sequence = [
        (1.0, 0.0, 300.0, 30.0),  # try to fly at 1 m/s
        (1.0, 5.0, 800.0, 40.0),  # ... in a steep turn, climbing hard
        (airspeed_mps, -5.0, 300.0, 20.0),
    ]
    worst = fly_sequence(aircraft, sequence)
    assert worst["airspeed_mps"] >= envelope_for(model).stall_airspeed_mps
    assert worst["height_m"] > 100.0
    assert worst["bank_rad"] < math.radians(75.0)


def hostile_bank_sequence(v: float, h: float) -> list[tuple[float, float, float, float]]:
    """Bad bank-hold requests (airspeed, bank, altitude, seconds) around a cruise at v, h."""
    return [
        (0.0, 1.5, h, 20.0),  # slowest, nearly knife-edge
        (NAN, NAN, NAN, 5.0),  # nothing finite
        (v, -1e9, h + 500.0, 30.0),  # a bank far beyond any limit, climbing
        (0.0, INF, -INF, 20.0),  # infinities, diving to the floor
        (1e9, -1.5, -1e9, 20.0),  # fastest, steepest, at the floor
        (0.0, 1.5, -1e9, 150.0),  # slowest, steepest, down to the floor and there
    ]


@pytest.mark.parametrize(("model", "airspeed_mps", "altitude_m"), CASES)
def test_hostile_bank_commands_never_stall_or_crash(model, airspeed_mps, altitude_m):
    aircraft = JSBSimAircraft("h", model=model, airspeed_mps=airspeed_mps, altitude_m=altitude_m)
    worst = fly_bank_sequence(aircraft, hostile_bank_sequence(airspeed_mps, altitude_m))
    # Measured: slowest 28.0 / 30.5 m/s (c172p, stall 25.0), 20.1 / 20.8 m/s (J3Cub, stall
    # 17.6); lowest 24.6-25.2 m above ground from 150 m; at most 1.3 deg past the roll limit.
    env = aircraft.envelope
    assert worst["airspeed_mps"] >= env.stall_airspeed_mps
    assert worst["height_m"] > 20.0
    assert worst["bank_rad"] < env.max_bank_rad + math.radians(10.0)  # as for turn-rate commands


PERMISSIVE = Envelope(
    stall_airspeed_mps=0.0,
    min_airspeed_mps=1.0,
    max_airspeed_mps=200.0,
    max_bank_rad=math.radians(85.0),
    max_climb_rate_mps=30.0,
    min_altitude_m=30.0,
    max_altitude_m=3000.0,
)


@pytest.mark.parametrize("envelope", [None, PERMISSIVE], ids=["envelope", "permissive"])
def test_a_steep_slow_bank_is_flown_at_the_load_factor_limit_above_the_stall(envelope):
    # c172p at its 30 m/s minimum airspeed: the envelope allows 45 deg (the permissive one
    # 85), the autopilot's load-factor limit (Ve >= 1.1 Vs_eas sqrt(n)) 33 deg (docs/aircraft.md).
    aircraft = JSBSimAircraft("s", airspeed_mps=30.0, altitude_m=300.0, envelope=envelope)
    sequence = [
        (30.0, math.radians(85.0), 300.0, 30.0),
        (30.0, -math.radians(85.0), 300.0, 30.0),
        (1.0, math.radians(85.0), 600.0, 40.0),  # and try to climb away at 1 m/s in it
        (30.0, 0.0, 300.0, 20.0),
    ]
    worst = fly_bank_sequence(aircraft, sequence)
    # Measured: 32.8 and -32.3 deg at the ends of the holds, the slowest airspeed 28.9 m/s
    # (27.8 with the permissive envelope), the steepest bank 37.2 deg in the reversal.
    right_rad, left_rad = worst["final_banks_rad"][:2]
    assert math.radians(31.0) < right_rad < math.radians(34.0)
    assert -math.radians(34.0) < left_rad < -math.radians(31.0)
    assert worst["airspeed_mps"] >= envelope_for("c172p").stall_airspeed_mps + 2.0
    assert worst["bank_rad"] < math.radians(40.0)
    assert worst["height_m"] > 100.0
