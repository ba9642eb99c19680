"""Turn rates from the measured track: the direction of LOCAL_POSITION_NED's velocity over
irregular, time-stamped samples, unwrapped across +-pi."""

import math

import numpy as np
import pytest

from contract.wire import mavlink
from guidance.guide import TRACK_RATE_WINDOW_S, AircraftTelemetry
from guidance.motion import TrackRateEstimator


def _circle(times_s, speed_mps, turn_rate_rps, course0_rad):
    course = course0_rad + turn_rate_rps * np.asarray(times_s)
    return speed_mps * np.cos(course), speed_mps * np.sin(course)


def test_a_steady_turn_across_pi_gives_its_rate_from_irregular_samples():
    rng = np.random.default_rng(10)
    times = np.cumsum(rng.uniform(0.02, 0.09, 200))  # jittered stream, 11-50 Hz
    w = 0.12
    vn, ve = _circle(times, 45.0, w, math.pi - 1.0)  # the course crosses +-pi about 8 s in
    est = TrackRateEstimator(window_s=0.5)
    rates = [est.update(t, n, e) for t, n, e in zip(times, vn, ve, strict=True)]
    # the unwrapped course is a straight line in time: the least-squares slope is exact
    assert rates[3:] == pytest.approx([w] * (len(rates) - 3), abs=1e-9)


def test_a_left_turn_is_negative_and_a_straight_track_is_zero():
    times = np.arange(20) * 0.05
    est = TrackRateEstimator()
    for t, n, e in zip(times, *_circle(times, 30.0, -0.2, -3.0), strict=True):
        rate = est.update(t, n, e)
    assert rate == pytest.approx(-0.2, abs=1e-9)
    est = TrackRateEstimator()
    assert [est.update(t, 30.0, 0.0) for t in times][-1] == 0.0


def test_float32_velocities_give_the_rate_within_their_rounding():
    # LOCAL_POSITION_NED carries vx, vy as float32: each is off by at most 2^-24 of itself, so
    # the course by at most e = 2^-24 sqrt(2) rad, and a least-squares slope through samples
    # at t_i by at most e sum|t_i - t_bar| / sum (t_i - t_bar)^2.
    rng = np.random.default_rng(3)
    times = np.cumsum(rng.uniform(0.04, 0.06, 400))
    w = 0.05
    vn, ve = _circle(times, 0.06, w, 0.3)  # the paper's unicycle: 0.06 m/s
    vn32, ve32 = vn.astype(np.float32).astype(float), ve.astype(np.float32).astype(float)
    est = TrackRateEstimator(window_s=0.5)
    worst = 0.0
    for k, (t, n, e) in enumerate(zip(times, vn32, ve32, strict=True)):
        rate = est.update(t, n, e)
        window = times[(times >= t - 0.5) & (times <= t)]
        if k < 20:
            continue
        dt = window - window.mean()
        bound = 2.0**-24 * math.sqrt(2.0) * np.abs(dt).sum() / (dt**2).sum()
        worst = max(worst, abs(rate - w) / bound)
    assert worst <= 1.0


def test_time_going_back_starts_afresh_and_a_standstill_keeps_the_last_estimate():
    est = TrackRateEstimator()
    times = np.arange(10) * 0.1
    for t, n, e in zip(times, *_circle(times, 20.0, 0.3, 0.0), strict=True):
        est.update(t, n, e)
    assert est.turn_rate_rps == pytest.approx(0.3)
    assert est.update(0.95, 0.0, 0.0) == pytest.approx(0.3)  # no direction at rest: skipped
    assert est.update(0.0, 20.0, 0.0) == 0.0  # a new run: one sample, no slope yet
    assert est.update(0.1, 20.0 * math.cos(-0.05), 20.0 * math.sin(-0.05)) == pytest.approx(-0.5)


def test_the_telemetry_turn_rate_is_the_tracks_not_the_body_yaw_rate():
    # a 30 degree coordinated turn: the body yaw rate r = psi' cos(phi) is 13 % low; the
    # guidance reads the track (LOCAL_POSITION_NED's velocity), so r does not matter
    w = 9.80665 * math.tan(math.radians(30.0)) / 40.0
    telemetry = AircraftTelemetry()
    for k in range(int(2 * TRACK_RATE_WINDOW_S / 0.05)):
        t_ms = 50 * k
        course = w * t_ms / 1000.0
        telemetry.on_message(mavlink.MAVLink_local_position_ned_message(
            t_ms, 0.0, 0.0, -300.0, 40.0 * math.cos(course), 40.0 * math.sin(course), 0.0),
            mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED)
        telemetry.on_message(mavlink.MAVLink_attitude_message(
            t_ms, math.radians(30.0), 0.0, course, 0.0, 0.0, w * math.cos(math.radians(30.0))),
            mavlink.MAVLINK_MSG_ID_ATTITUDE)
        telemetry.on_message(mavlink.MAVLink_vfr_hud_message(40.0, 40.0, 0, 50, 300.0, 0.0),
                             mavlink.MAVLINK_MSG_ID_VFR_HUD)
    motion = telemetry.motion()
    assert motion is not None
    assert motion.turn_rate_rps == pytest.approx(w, rel=1e-5)  # float32 velocities
    assert motion.sample_time_s == pytest.approx(0.05 * (k))
