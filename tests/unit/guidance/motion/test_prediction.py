"""A motion moved forward along the unicycle of eq. (1) (guidance.motion.prediction), and the rate
estimators on the irregular, gappy and duplicated samples a lossy link delivers."""

import math

import numpy as np
import pytest

from guidance.law import Motion, RateEstimator, wrap_angle
from guidance.motion import TrackRateEstimator, predict_motion

V_MPS, W_RPS = 45.0, 0.12


def closed_form(theta, north, east, v, w, t):
    """Eq. (1) integrated at constant (v, omega): the circle of radius v / omega."""
    r = v / w
    return theta + w * t, north + r * (math.sin(theta + w * t) - math.sin(theta)), \
        east - r * (math.cos(theta + w * t) - math.cos(theta))


def rk4(theta, north, east, v, w, a, alpha, t, wind=(0.0, 0.0), steps=4000):
    """Eq. (1) with v(s) = v + a s, omega(s) = w + alpha s and a wind drift, by RK4."""
    def f(s, y):
        speed = v + a * s
        return np.array([w + alpha * s, speed * math.cos(y[0]) + wind[0], speed * math.sin(y[0]) + wind[1]])
    y, h = np.array([theta, north, east]), t / steps
    for k in range(steps):
        s = k * h
        k1 = f(s, y)
        k2 = f(s + h / 2, y + h / 2 * k1)
        k3 = f(s + h / 2, y + h / 2 * k2)
        k4 = f(s + h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


@pytest.mark.parametrize("theta", [0.3, 3.0, -2.0])
@pytest.mark.parametrize("horizon_s", [0.05, 0.2, 1.5])
def test_prediction_is_the_closed_form_arc_of_eq_1(theta, horizon_s):
    motion = Motion(theta, 100.0, -50.0, V_MPS, W_RPS, sample_time_s=12.0)
    moved = predict_motion(motion, horizon_s)
    heading, north, east = closed_form(theta, 100.0, -50.0, V_MPS, W_RPS, horizon_s)
    # the closed form and the chord formula differ by rounding on metres: 1e-9 m
    assert moved.north_m == pytest.approx(north, abs=1e-9)
    assert moved.east_m == pytest.approx(east, abs=1e-9)
    assert moved.heading_rad == pytest.approx(wrap_angle(heading), abs=1e-12)
    assert moved.sample_time_s == pytest.approx(12.0 + horizon_s)
    assert (moved.speed_mps, moved.turn_rate_rps) == (V_MPS, W_RPS)


def test_straight_line_and_zero_horizon():
    motion = Motion(0.5, 0.0, 0.0, 30.0, 0.0)
    moved = predict_motion(motion, 2.0)
    assert (moved.north_m, moved.east_m) == pytest.approx((60.0 * math.cos(0.5), 60.0 * math.sin(0.5)), abs=1e-12)
    assert moved.sample_time_s is None
    assert predict_motion(motion, 0.0) is motion


@pytest.mark.parametrize("bad", [-0.1, math.nan, math.inf])
def test_a_horizon_into_the_past_or_not_finite_is_refused(bad):
    with pytest.raises(ValueError, match="horizon"):
        predict_motion(Motion(0.0, 0.0, 0.0, 30.0, 0.0), bad)


def test_wind_drifts_the_arc_and_the_ground_velocity_turns_with_it():
    wind = (3.0, -7.0)
    air = (V_MPS * math.cos(0.4), V_MPS * math.sin(0.4))
    motion = Motion(0.4, 10.0, 20.0, V_MPS, W_RPS, wind_ne_mps=wind,
                    velocity_ne_mps=(air[0] + wind[0], air[1] + wind[1]))
    moved = predict_motion(motion, 0.7)
    heading, north, east = closed_form(0.4, 10.0, 20.0, V_MPS, W_RPS, 0.7)
    assert moved.north_m == pytest.approx(north + wind[0] * 0.7, abs=1e-9)
    assert moved.east_m == pytest.approx(east + wind[1] * 0.7, abs=1e-9)
    assert moved.heading_rad == pytest.approx(heading, abs=1e-12)  # the air track: the wind does not turn it
    assert moved.velocity_ne_mps == pytest.approx(
        (V_MPS * math.cos(heading) + wind[0], V_MPS * math.sin(heading) + wind[1]), abs=1e-12)
    assert moved.wind_ne_mps == wind


@pytest.mark.parametrize(("accel", "turn_accel"), [(0.8, 0.0), (0.0, 0.01), (-1.5, -0.02)])
def test_with_rates_the_prediction_matches_a_numerical_integration(accel, turn_accel):
    wind = (2.0, 5.0)
    motion = Motion(1.0, 0.0, 0.0, V_MPS, W_RPS, accel, turn_accel, wind_ne_mps=wind)
    moved = predict_motion(motion, 1.5)
    theta, north, east = rk4(1.0, 0.0, 0.0, V_MPS, W_RPS, accel, turn_accel, 1.5, wind)
    # RK4 at 4000 steps is good to ~1e-12 m here; 8-point Gauss-Legendre to rounding
    assert (moved.north_m, moved.east_m) == pytest.approx((north, east), abs=1e-8)
    assert moved.heading_rad == pytest.approx(theta, abs=1e-12)
    assert moved.speed_mps == pytest.approx(V_MPS + 1.5 * accel)
    assert moved.turn_rate_rps == pytest.approx(W_RPS + 1.5 * turn_accel)
    assert (moved.acceleration_mps2, moved.turn_acceleration_rps2) == (accel, turn_accel)
    # and ignoring the rates would be metres off: they matter over this horizon
    flat = predict_motion(Motion(1.0, 0.0, 0.0, V_MPS, W_RPS, wind_ne_mps=wind), 1.5)
    assert math.hypot(flat.north_m - north, flat.east_m - east) > 0.2


# --- rate estimators on a lossy link's samples -------------------------------------------


def test_irregular_and_missing_samples_give_the_exact_slope_of_a_line():
    rng = np.random.default_rng(12)
    times = np.cumsum(rng.uniform(0.02, 0.3, 60))  # jittered, with some lost
    est = RateEstimator(window_s=0.5)
    slopes = [est.update(float(t), 2.0 - 0.7 * float(t)) for t in times]
    assert slopes[1:] == pytest.approx([-0.7] * (len(times) - 1), rel=1e-9)


def test_a_gap_longer_than_the_window_gives_the_secant_across_it():
    est = RateEstimator(window_s=0.5)
    for k in range(6):
        est.update(0.1 * k, 0.0)
    # 1.5 s of silence (three windows): the old window's last sample and the new one
    assert est.update(2.0, 3.0) == pytest.approx(3.0 / 1.5)
    assert est.count == 2
    assert est.update(2.1, 3.0) == pytest.approx(0.0, abs=1e-9)  # then the window slides on as usual


def test_a_silence_longer_than_max_gap_restarts_the_estimate():
    est = RateEstimator(window_s=0.5)  # max_gap_s = 2 s
    est.update(0.0, 0.0)
    est.update(0.1, 1.0)
    assert est.update(2.2, 50.0) == 0.0
    assert est.count == 1
    assert est.update(2.3, 51.0) == pytest.approx(10.0)


def test_duplicated_samples_change_nothing():
    est = RateEstimator(window_s=0.5)
    for k in range(5):
        slope = est.update(0.1 * k, 0.3 * k)
        assert est.update(0.1 * k, 0.3 * k) == slope  # the same packet twice
    assert est.count == 5


def circle_velocity(t, w=W_RPS):
    return V_MPS * math.cos(w * t + 3.0), V_MPS * math.sin(w * t + 3.0)  # crosses +-pi


def test_track_rate_across_gaps_and_the_pi_crossing_is_the_turn_rate():
    track = TrackRateEstimator(window_s=0.5)
    rng = np.random.default_rng(3)
    times = [float(t) for t in np.arange(0.0, 30.0, 0.1) if rng.uniform() > 0.3]  # 30 % lost
    times += [31.2, 31.3]  # a 1.2 s gap, over two windows
    for t in times:
        rate = track.update(t, *circle_velocity(t))
        if t > times[0]:
            assert rate == pytest.approx(W_RPS, rel=1e-9), t


def test_track_rate_after_a_long_silence_keeps_the_last_estimate_then_resumes():
    track = TrackRateEstimator(window_s=0.5)
    for k in range(10):
        track.update(0.1 * k, *circle_velocity(0.1 * k))
    # 5 s silent: beyond the gap bridged; the turn count over it is unknowable
    assert track.update(5.9, *circle_velocity(5.9, 0.3)) == pytest.approx(W_RPS, rel=1e-9)
    assert track.update(6.0, *circle_velocity(6.0, 0.3)) == pytest.approx(0.3, rel=1e-9)
