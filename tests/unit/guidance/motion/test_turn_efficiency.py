"""The bank model's turn efficiency (guidance.motion.bank.TurnEfficiency): kappa = omega_measured /
(g tan(phi_measured) / v), filtered, and the bank atan(v omega / (kappa g)) it gives."""

import math

import pytest

from contract import GRAVITY_MPS2, coordinated_turn_rate_rps
from guidance.motion import TurnEfficiency, bank_command


def feed(efficiency: TurnEfficiency, kappa: float, seconds: float, dt: float = 0.1, bank_rad: float = 0.35,
         airspeed_mps: float = 45.0, start_s: float = 0.0) -> float:
    """Samples of an aircraft whose bank turns it at kappa times the coordinated rate."""
    value = efficiency.value
    for k in range(int(round(seconds / dt)) + 1):
        value = efficiency.update(start_s + k * dt, bank_rad, airspeed_mps,
                                  kappa * coordinated_turn_rate_rps(airspeed_mps, bank_rad))
    return value


def test_kappa_converges_to_the_ratio_as_a_first_order_filter():
    # the c172p turns 0.8 % slow at its bank (docs/formations.md): kappa -> 0.992
    efficiency = TurnEfficiency(time_constant_s=20.0)
    after_one_tau = feed(efficiency, 0.992, 20.0)
    # 1 - e^-1 of the way after one time constant, from kappa = 1
    assert after_one_tau == pytest.approx(1.0 + (0.992 - 1.0) * (1.0 - math.exp(-1.0)), rel=1e-12)
    assert feed(efficiency, 0.992, 400.0, start_s=20.1) == pytest.approx(0.992, rel=1e-9)


def test_the_filter_does_not_depend_on_the_sampling_interval():
    fast, slow = TurnEfficiency(), TurnEfficiency()
    assert feed(fast, 1.1, 30.0, dt=0.05) == pytest.approx(feed(slow, 1.1, 30.0, dt=0.5), rel=1e-12)


def test_level_flight_and_bad_samples_leave_kappa_alone():
    efficiency = TurnEfficiency(min_bank_rad=math.radians(1.0))
    feed(efficiency, 0.9, 10.0, bank_rad=math.radians(0.9))  # below the bank that tells anything
    assert efficiency.value == 1.0
    for sample in ((1.0, math.nan, 45.0, 0.1), (1.1, 0.3, math.inf, 0.1), (1.2, 0.3, 0.0, 0.1), (1.3, 1.6, 45.0, 0.1)):
        assert efficiency.update(*sample) == 1.0


def test_a_shallow_turn_teaches_kappa_at_its_weight():
    # below full_weight_bank_rad a sample counts (tan phi / tan 5 deg)^2: at 3.2 deg (a
    # skywalker on a 400 m circle at 15.5 m/s) 0.41, a first-order filter 1 / 0.41 times slower
    # that still reaches the ratio: the skywalker's 0.85 (docs/aircraft.md)
    efficiency = TurnEfficiency(time_constant_s=20.0, full_weight_bank_rad=math.radians(5.0))
    bank_rad = math.radians(3.2)
    weight = (math.tan(bank_rad) / math.tan(math.radians(5.0))) ** 2
    value = feed(efficiency, 0.85, 20.0, bank_rad=bank_rad, airspeed_mps=15.5)
    # each 0.1 s step moves weight * (1 - e^(-0.1/20)) of the way; 200 steps after the first
    assert value == pytest.approx(1.0 + (0.85 - 1.0) * (1.0 - (1.0 - weight * (1.0 - math.exp(-0.1 / 20.0))) ** 200),
                                  rel=1e-12)
    assert feed(efficiency, 0.85, 600.0, bank_rad=bank_rad, airspeed_mps=15.5, start_s=20.1) == pytest.approx(
        0.85, rel=1e-6)
    # from the full-weight bank on, the weight is one: the filter of the test above
    steep = TurnEfficiency(time_constant_s=20.0)
    assert feed(steep, 0.85, 20.0, bank_rad=math.radians(5.0)) == pytest.approx(
        1.0 + (0.85 - 1.0) * (1.0 - math.exp(-1.0)), rel=1e-12)


def test_a_wild_ratio_is_clipped_to_the_bounds():
    # a roll still settling, a gust: 3x the coordinated rate is not an efficiency
    efficiency = TurnEfficiency(time_constant_s=1.0, bounds=(0.8, 1.25))
    assert feed(efficiency, 3.0, 60.0) == pytest.approx(1.25, rel=1e-12)
    assert feed(efficiency, 0.1, 60.0, start_s=60.1) == pytest.approx(0.8, rel=1e-12)


def test_the_bank_for_a_turn_rate_divides_by_kappa():
    v, omega = 45.0, 0.0785
    ideal = bank_command(v, omega, math.radians(45.0))
    slow = bank_command(v, omega, math.radians(45.0), efficiency=0.992)
    assert math.tan(ideal.bank_rad) == pytest.approx(v * omega / GRAVITY_MPS2, rel=1e-12)
    assert math.tan(slow.bank_rad) == pytest.approx(v * omega / (0.992 * GRAVITY_MPS2), rel=1e-12)
    # flown by an aircraft of that efficiency, the bank turns at the rate asked for
    assert 0.992 * coordinated_turn_rate_rps(v, slow.bank_rad) == pytest.approx(omega, rel=1e-12)


def test_bad_settings_are_refused():
    for kwargs in ({"time_constant_s": 0.0}, {"min_bank_rad": -0.1}, {"bounds": (1.0, 1.2)}, {"bounds": (0.8, 0.9)},
                   {"min_bank_rad": 0.2, "full_weight_bank_rad": 0.1}):
        with pytest.raises(ValueError, match="time_constant_s"):
            TurnEfficiency(**kwargs)
