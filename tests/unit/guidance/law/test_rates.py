"""The parents' rate estimates behind theta_bar' in eq. (20)."""

import math

import numpy as np
import pytest

from guidance.law import (
    FormationController,
    FormationSpec,
    FormationTree,
    LeaderProfile,
    Member,
    Motion,
    Offset,
    RateEstimator,
    TrackerGains,
)


def test_slope_of_a_line_is_exact_and_noise_is_averaged():
    est = RateEstimator(window_s=0.5)
    for k in range(20):
        slope = est.update(0.1 * k, 3.0 - 0.25 * 0.1 * k)
    assert slope == pytest.approx(-0.25)
    rng = np.random.default_rng(5)
    est = RateEstimator(window_s=0.5)
    slopes = [est.update(0.01 * k, 0.1 * 0.01 * k + rng.normal(0, 1e-4)) for k in range(200)]
    assert np.mean(slopes[100:]) == pytest.approx(0.1, abs=2e-3)


def test_constant_signal_has_zero_slope_and_first_sample_too():
    est = RateEstimator()
    assert est.update(0.0, 5.0) == 0.0
    assert est.update(0.1, 5.0) == 0.0


def test_repeated_time_replaces_and_time_going_back_restarts():
    est = RateEstimator()
    est.update(0.0, 0.0)
    est.update(0.1, 1.0)
    assert est.update(0.1, 2.0) == pytest.approx(20.0)  # the (0.1, 1.0) sample was replaced
    assert est.update(0.0, 7.0) == 0.0  # a new run


def test_controller_feeds_the_parents_estimated_turn_acceleration_into_theta_bar_rate():
    # eq. (9) differentiated: theta_bar' = (b a' - a b') / (a^2 + b^2), a = w x_bar, b = v - w y_bar
    offset = Offset(-100.0, 0.0)
    tree = FormationTree((Member("lead"), Member("wing", "lead", offset)))
    controller = FormationController(FormationSpec(tree, LeaderProfile.constant(45.0, 0.0), TrackerGains(5.0, 0.2)))
    w_dot = 0.004  # rad/s^2: the leader rolls into a turn
    command = None
    for k in range(10):
        t = 0.1 * k
        lead = Motion(0.0, 0.0, 0.0, 45.0, w_dot * t)
        wing = Motion(0.0, -100.0, 0.0, 45.0, 0.0)
        command = controller.commands(t, {"lead": lead, "wing": wing})["wing"]
    w = w_dot * 0.9
    a, b = w * -100.0, 45.0
    expected = (b * w_dot * -100.0) / (a * a + b * b)
    assert command.target.turn_rate_rps == pytest.approx(w + expected, rel=1e-6)
    assert not math.isclose(command.target.turn_rate_rps, w, rel_tol=0.1)
