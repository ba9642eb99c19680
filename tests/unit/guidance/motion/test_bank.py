"""The bank angle the guidance sends: the coordinated turn, its limit, and the roll-only
SET_ATTITUDE_TARGET as ArduPlane reads it."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from contract import GRAVITY_MPS2, coordinated_bank_rad, coordinated_turn_rate_rps
from contract import GRAVITY_MPS2 as AIRCRAFT_GRAVITY
from contract.wire import ROLL_ONLY_TYPE_MASK
from guidance.dialects import roll_quaternion
from guidance.motion import bank_command


def test_the_bank_and_the_simulators_coordinated_turn_share_one_gravity():
    # the bridge flies a bank as omega = g tan(phi) / v with contract/envelope.py's g: any other
    # value here would bias every turn by the ratio
    assert GRAVITY_MPS2 == AIRCRAFT_GRAVITY


def test_forty_five_degrees_is_a_turn_at_g_over_v():
    # tan 45 deg = 1: omega = g / v
    assert coordinated_bank_rad(40.0, GRAVITY_MPS2 / 40.0) == pytest.approx(math.pi / 4, abs=1e-15)
    assert coordinated_bank_rad(40.0, -GRAVITY_MPS2 / 40.0) == pytest.approx(-math.pi / 4, abs=1e-15)


@given(st.floats(0.01, 90.0), st.floats(-1.0, 1.0))
def test_the_coordinated_turn_of_the_bank_is_the_asked_turn_rate(airspeed_mps, turn_rate_rps):
    bank = coordinated_bank_rad(airspeed_mps, turn_rate_rps)
    assert abs(bank) < math.pi / 2
    assert coordinated_turn_rate_rps(airspeed_mps, bank) == pytest.approx(turn_rate_rps, rel=1e-12, abs=1e-15)


def test_the_roll_limit_cuts_the_bank_on_either_side_and_says_so():
    limit = math.radians(30.0)
    steep = bank_command(40.0, 0.5, limit)  # atan(20 / g) = 63.9 deg
    assert steep.bank_rad == limit and steep.clamped
    assert bank_command(40.0, -0.5, limit).bank_rad == -limit
    gentle = bank_command(40.0, 0.05, limit)
    assert gentle.bank_rad == coordinated_bank_rad(40.0, 0.05) and not gentle.clamped
    assert bank_command(40.0, 0.5, None).bank_rad == coordinated_bank_rad(40.0, 0.5)


def test_a_non_finite_command_flies_wings_level_rather_than_nan():
    for v, w in ((float("nan"), 0.1), (40.0, float("inf")), (float("inf"), 0.1)):
        command = bank_command(v, w, math.radians(30.0))
        assert math.isfinite(command.bank_rad) and abs(command.bank_rad) <= math.radians(30.0)
    assert bank_command(float("nan"), 0.1, None).bank_rad == 0.0


def _arduplane_reads(type_mask: int) -> set[str]:
    """handle_set_attitude_target in ArduPlane/GCS_MAVLink_Plane.cpp: invert, mask with
    0b10000111; roll for bit 0 or 7, pitch for bit 1 or 7, yaw for bit 2 or 7 (all three for
    the attitude alone), throttle for bit 6 of the inverted mask."""
    inverted = type_mask ^ 0xFF
    attitude = inverted & 0b10000111
    taken = set()
    for name, bit in (("roll", 0b001), ("pitch", 0b010), ("yaw", 0b100)):
        if attitude & (0b10000000 | bit) or attitude == 0b10000000:
            taken.add(name)
    if inverted & 0b01000000:
        taken.add("throttle")
    return taken


def test_the_mask_is_what_arduplane_reads_as_roll_only():
    assert ROLL_ONLY_TYPE_MASK == 0xC6
    assert _arduplane_reads(ROLL_ONLY_TYPE_MASK) == {"roll"}
    # and the reading itself: a cleared attitude bit takes every angle, as the source says
    assert _arduplane_reads(0x00) == {"roll", "pitch", "yaw", "throttle"}


@pytest.mark.parametrize("bank_deg", [-80.0, -30.0, -1e-3, 0.0, 0.0175, 12.5, 45.0, 80.0])
def test_the_quaternion_carries_the_bank_through_float32(bank_deg):
    bank = math.radians(bank_deg)
    q = [float(x) for x in np.float32(roll_quaternion(bank))]
    # AP_Math Quaternion::get_euler_roll
    roll = math.atan2(2.0 * (q[0] * q[1] + q[2] * q[3]), 1.0 - 2.0 * (q[1] ** 2 + q[2] ** 2))
    # float32 carries q to 2^-24 relative: the roll to about 1e-7 rad, and a tiny bank (the
    # paper's 0.0175 deg) to about 1e-7 of itself, since q1 = sin(phi / 2) keeps its own exponent
    assert roll == pytest.approx(bank, abs=2e-7, rel=2e-7)
