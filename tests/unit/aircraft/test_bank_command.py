"""Bank-angle commands: the envelope's clamp and the unicycle's coordinated turn.

A bank command (VehicleCommand.bank_rad set) is clamped to the roll limit and flown by the
unicycle as the level coordinated turn omega = g tan(phi) / v, whose circle has radius
R = v^2 / (g tan(phi)). The unicycle integrates a constant (v, omega) exactly, so these
checks hold to floating-point rounding; 1e-9 relative is about a million times that
rounding over the few hundred steps flown here and far below any modelling error.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from aircraft import Unicycle, VehicleCommand, VehicleState, clamp_request
from contract import GRAVITY_MPS2, UNBOUNDED_UNICYCLE, Envelope, FlownCommand, envelope_for

C172 = envelope_for("c172p")  # max_bank_deg = 45 in contract/envelopes.toml
ROUNDING_REL = 1e-9


def test_a_bank_within_the_limit_is_flown_as_given():
    phi = math.radians(20.0)
    flown = C172.clamp_bank(45.0, phi, 300.0, fallback=(45.0, 0.0, 300.0))
    assert flown.bank_rad == phi and not flown.bank_clamped and not flown.clamped
    # The turn rate recorded is the coordinated turn's, at the flown airspeed.
    assert flown.turn_rate_rps == GRAVITY_MPS2 * math.tan(phi) / 45.0
    assert not flown.turn_rate_clamped


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_bank_beyond_the_roll_limit_is_clamped_to_it(sign):
    assert C172.max_bank_rad is not None
    flown = C172.clamp_bank(45.0, sign * math.radians(70.0), 300.0, fallback=(45.0, 0.0, 300.0))
    assert flown.bank_rad == sign * C172.max_bank_rad
    assert flown.bank_clamped and flown.clamped
    assert flown.turn_rate_rps == pytest.approx(sign * C172.max_turn_rate_rps(45.0), rel=ROUNDING_REL)


def test_the_turn_rate_of_a_bank_is_the_flown_airspeeds():
    phi = math.radians(25.0)
    flown = C172.clamp_bank(5.0, phi, 300.0, fallback=(45.0, 0.0, 300.0))  # below the minimum airspeed
    assert flown.airspeed_clamped and flown.airspeed_mps == C172.min_airspeed_mps
    assert flown.turn_rate_rps == GRAVITY_MPS2 * math.tan(phi) / C172.min_airspeed_mps


def test_an_unbounded_envelope_keeps_the_bank_inside_a_right_angle():
    flown = UNBOUNDED_UNICYCLE.clamp_bank(10.0, 1.5, 0.0, fallback=(10.0, 0.0, 0.0))
    assert flown.bank_rad == 1.5 and not flown.bank_clamped
    flown = UNBOUNDED_UNICYCLE.clamp_bank(10.0, -2.0, 0.0, fallback=(10.0, 0.0, 0.0))
    assert flown.bank_clamped and -math.pi / 2 < flown.bank_rad < 0  # a level turn exists only below 90 deg
    assert math.isfinite(flown.turn_rate_rps) and flown.turn_rate_rps < 0


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_bank_is_never_flown(bad):
    unicycle = Unicycle("u", airspeed_mps=40.0, altitude_m=200.0, envelope=C172)
    before = unicycle.command(VehicleCommand(40.0, 0.0, 200.0, bank_rad=math.radians(15.0)))
    flown = unicycle.command(VehicleCommand(40.0, 0.0, 200.0, bank_rad=bad))
    assert flown.rejected_non_finite and flown.clamped
    assert flown.bank_rad == before.bank_rad and flown.turn_rate_rps == before.turn_rate_rps
    state = unicycle.advance(1.0)
    finite = [f.name for f in dataclasses.fields(VehicleState) if f.name != "flown"]
    assert all(math.isfinite(getattr(state, name)) for name in finite)
    assert state.bank_rad == before.bank_rad


def test_a_non_finite_bank_after_a_turn_rate_holds_that_turns_bank():
    previous = FlownCommand(40.0, 0.1, 200.0)
    flown = clamp_request(C172, VehicleCommand(40.0, 0.0, 200.0, bank_rad=math.nan), previous)
    assert flown.rejected_non_finite
    assert flown.bank_rad == math.atan(40.0 * 0.1 / GRAVITY_MPS2)
    assert flown.turn_rate_rps == pytest.approx(0.1, rel=ROUNDING_REL)


def test_a_non_finite_turn_rate_after_a_bank_holds_that_banks_turn_rate():
    previous = C172.clamp_bank(40.0, math.radians(10.0), 200.0, fallback=(40.0, 0.0, 200.0))
    flown = clamp_request(C172, VehicleCommand(40.0, math.inf, 200.0), previous)
    assert flown.rejected_non_finite and flown.bank_rad is None
    assert flown.turn_rate_rps == previous.turn_rate_rps


@pytest.mark.parametrize("bank_deg", [10.0, 30.0, -25.0])
def test_the_unicycle_flies_a_bank_as_a_circle_of_radius_v2_over_g_tan_phi(bank_deg):
    v_mps, phi = 30.0, math.radians(bank_deg)
    unicycle = Unicycle("u", airspeed_mps=v_mps, altitude_m=100.0, envelope=C172, physics_dt_s=0.01)
    flown = unicycle.command(VehicleCommand(v_mps, 0.0, 100.0, bank_rad=phi))
    radius_m = v_mps**2 / (GRAVITY_MPS2 * math.tan(abs(phi)))
    # Heading north from the origin: the centre is on the right (east) for a right bank.
    centre_east_m = math.copysign(radius_m, phi)
    period_s = 2 * math.pi / abs(flown.turn_rate_rps)
    for _ in range(40):
        state = unicycle.advance(period_s / 40)
        assert math.hypot(state.north_m, state.east_m - centre_east_m) == pytest.approx(radius_m, rel=ROUNDING_REL)
        assert state.bank_rad == phi
        assert state.turn_rate_rps == GRAVITY_MPS2 * math.tan(phi) / v_mps


def test_the_unicycle_ignores_the_turn_rate_of_a_bank_command():
    a = Unicycle("a", airspeed_mps=30.0, envelope=C172)
    b = Unicycle("b", airspeed_mps=30.0, envelope=C172)
    a.command(VehicleCommand(30.0, 0.0, 0.0, bank_rad=0.2))
    b.command(VehicleCommand(30.0, -0.3, 0.0, bank_rad=0.2))
    assert a.advance(5.0) == b.advance(5.0)


def test_a_bank_of_atan_v_omega_over_g_flies_the_track_rate_command():
    # The guidance's conversion (v, omega) -> phi = atan(v omega / g) loses only rounding.
    v_mps, omega_rps = 20.0, 0.15
    by_rate = Unicycle("r", airspeed_mps=v_mps)
    by_bank = Unicycle("b", airspeed_mps=v_mps)
    by_rate.command(VehicleCommand(v_mps, omega_rps, 0.0))
    by_bank.command(VehicleCommand(v_mps, 0.0, 0.0, bank_rad=math.atan(v_mps * omega_rps / GRAVITY_MPS2)))
    r, b = by_rate.advance(30.0), by_bank.advance(30.0)
    assert b.north_m == pytest.approx(r.north_m, rel=ROUNDING_REL, abs=1e-9)
    assert b.east_m == pytest.approx(r.east_m, rel=ROUNDING_REL, abs=1e-9)
    assert b.heading_rad == pytest.approx(r.heading_rad, abs=1e-9)


def test_the_track_rate_path_is_unchanged():
    # A command without bank_rad is exactly Envelope.clamp's, with no bank recorded.
    request = VehicleCommand(80.0, 0.5, 100.0)
    unicycle = Unicycle("u", airspeed_mps=45.0, altitude_m=100.0, envelope=C172)
    flown = unicycle.command(request)
    assert flown == C172.clamp(80.0, 0.5, 100.0, fallback=(45.0, 0.0, 100.0))
    assert flown.bank_rad is None and not flown.bank_clamped
    assert flown.turn_rate_clamped and flown.airspeed_clamped
    state = unicycle.advance(1.0)
    assert state.bank_rad == math.atan(flown.airspeed_mps * flown.turn_rate_rps / 9.80665)
    assert state.turn_rate_rps == flown.turn_rate_rps


def test_an_envelope_without_a_roll_limit_flies_any_turn_rate_unchanged():
    envelope = Envelope(stall_airspeed_mps=0.0, min_airspeed_mps=1.0, max_airspeed_mps=50.0)
    flown = envelope.clamp(10.0, 3.0, 0.0, fallback=(10.0, 0.0, 0.0))
    assert flown == FlownCommand(10.0, 3.0, 0.0)
