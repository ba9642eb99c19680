"""guidance.motion.wind: the WIND convention, the air-relative track and the wind estimate."""

import math

import pytest

from guidance.motion import (
    ARDUPILOT_WIND_JUMP_MPS,
    ARDUPILOT_WIND_TIME_CONSTANT_S,
    WindEstimator,
    air_track_rad,
    mean_wind,
    wind_from_message,
)

AIRSPEED_MPS = 45.0


def ground_velocity(track_rad: float, airspeed_mps: float, wind_ne_mps: tuple[float, float]) -> tuple[float, float]:
    """The wind triangle: air velocity along the track plus the wind."""
    return (airspeed_mps * math.cos(track_rad) + wind_ne_mps[0], airspeed_mps * math.sin(track_rad) + wind_ne_mps[1])


def fly_turn(est: WindEstimator, wind, times, turn_rate_rps=0.08, sideslip_rad=0.0, pitch_rad=0.0):
    """Feed a turning aircraft in ``wind``: air track chi = w t, nose at chi - sideslip."""
    for t in times:
        chi = turn_rate_rps * t
        # the horizontal airspeed is V cos(pitch) when the air velocity is along the nose's plane
        velocity = ground_velocity(chi, AIRSPEED_MPS * math.cos(pitch_rad), wind)
        est.update(t, velocity, AIRSPEED_MPS, chi - sideslip_rad, pitch_rad)
    return est.wind_ne_mps


@pytest.mark.parametrize(("direction_deg", "expected"), [
    (0.0, (-5.0, 0.0)),     # from the north: blows south
    (90.0, (0.0, -5.0)),    # from the east: blows west
    (-90.0, (0.0, 5.0)),    # from the west: blows east
    (180.0, (5.0, 0.0)),    # from the south: blows north
])
def test_wind_from_message_gives_where_the_air_blows_to(direction_deg, expected):
    # MAVLink common/ardupilotmega WIND: "direction: Wind direction (that wind is coming from)", deg
    assert wind_from_message(direction_deg, 5.0) == pytest.approx(expected, abs=1e-12)


def test_wind_from_message_inverts_the_bridges_encoding():
    # the bridge writes direction = atan2(-w_e, -w_n) (sitl/arduplane/telemetry.py, docs/mavlink.md)
    wind = (3.0, -4.0)
    direction = math.degrees(math.atan2(-wind[1], -wind[0]))
    assert wind_from_message(direction, math.hypot(*wind)) == pytest.approx(wind, abs=1e-12)


@pytest.mark.parametrize("args", [(math.nan, 3.0), (10.0, math.inf), (10.0, -1.0)])
def test_wind_from_message_refuses_bad_values(args):
    with pytest.raises(ValueError, match="WIND needs"):
        wind_from_message(*args)


def test_air_track_is_the_course_without_wind_and_the_air_velocity_with_it():
    assert air_track_rad((3.0, 4.0)) == pytest.approx(math.atan2(4.0, 3.0))
    chi = math.radians(170.0)
    wind = (-6.0, 8.0)
    assert air_track_rad(ground_velocity(chi, 40.0, wind), wind) == pytest.approx(chi, abs=1e-12)
    # across +-pi the angle stays in (-pi, pi]
    assert air_track_rad(ground_velocity(-chi, 40.0, wind), wind) == pytest.approx(-chi, abs=1e-12)


def test_mean_wind():
    assert mean_wind([]) == (0.0, 0.0)
    assert mean_wind([(1.0, 2.0), (3.0, -2.0)]) == pytest.approx((2.0, 0.0))


def test_ardupilots_filter_constant_as_a_time_constant():
    # _wind = 0.92 _wind + 0.08 wind per 5 Hz GPS sample (AP_AHRS_DCM::estimate_wind)
    assert math.exp(-0.2 / ARDUPILOT_WIND_TIME_CONSTANT_S) == pytest.approx(0.92)


def test_the_estimate_is_exact_without_sideslip_in_a_turn():
    # zero sideslip, exact samples: every sample is the wind, so the first already is
    est = WindEstimator()
    wind = (2.0, 8.0)
    assert fly_turn(est, wind, [0.1 * k for k in range(200)], pitch_rad=math.radians(4.0)) == pytest.approx(
        wind, abs=1e-9)


def test_the_estimate_follows_a_wind_change_with_its_time_constant_whatever_the_rate():
    # an exponential filter with gain 1 - exp(-dt / tau): after T seconds the error is
    # exp(-T / tau) of the step, whatever the sample times
    old, new = (0.0, 0.0), (3.0, -4.0)
    for times in ([0.05 * k for k in range(1, 61)], [0.3, 0.4, 1.1, 1.15, 2.0, 3.0]):
        est = WindEstimator(time_constant_s=2.0)
        fly_turn(est, old, [0.0])
        n, e = fly_turn(est, new, times)
        left = math.exp(-times[-1] / 2.0)
        assert (n, e) == pytest.approx((new[0] * (1 - left), new[1] * (1 - left)), rel=1e-9)


def test_the_estimates_bias_is_airspeed_times_sideslip_across_the_track():
    # the nose is beta off the air track: the sample is off by V (u_track - u_nose), a chord
    # of length 2 V sin(beta / 2) ~ V beta; 0.8 deg gives 0.63 m/s at 45 m/s
    beta = math.radians(0.8)
    est = WindEstimator()
    wind = (0.0, 8.0)
    n, e = fly_turn(est, wind, [0.0], sideslip_rad=beta)
    error = math.hypot(n - wind[0], e - wind[1])
    assert error == pytest.approx(2 * AIRSPEED_MPS * math.sin(beta / 2), rel=1e-9)
    assert error == pytest.approx(AIRSPEED_MPS * beta, rel=1e-4)


def test_bad_samples_are_ignored():
    est = WindEstimator()
    wind = (1.0, 2.0)
    fly_turn(est, wind, [0.0])
    before = est.wind_ne_mps
    v = ground_velocity(0.0, AIRSPEED_MPS, wind)
    est.update(0.1, (math.nan, v[1]), AIRSPEED_MPS, 0.0, 0.0)
    est.update(0.2, v, AIRSPEED_MPS, math.inf, 0.0)
    est.update(math.nan, v, AIRSPEED_MPS, 0.0, 0.0)
    est.update(0.3, (2.0, 0.0), 2.0, 0.0, 0.0)  # below min_airspeed_mps: the nose says nothing
    est.update(0.4, ground_velocity(0.0, AIRSPEED_MPS, (0.0, 40.0)), AIRSPEED_MPS, 0.0, 0.0)  # above 0.8 V
    assert est.wind_ne_mps == before
    assert est.rejected == 5


def test_a_sample_far_above_the_estimate_is_ignored():
    est = WindEstimator(max_airspeed_fraction=0.99)
    fly_turn(est, (0.0, 0.0), [0.0])
    jump = ARDUPILOT_WIND_JUMP_MPS + 1.0
    est.update(1.0, ground_velocity(0.0, AIRSPEED_MPS, (jump, 0.0)), AIRSPEED_MPS, 0.0, 0.0)
    assert est.wind_ne_mps == (0.0, 0.0)
    assert est.rejected == 1


def test_no_estimate_before_a_good_sample_and_time_going_back_starts_afresh():
    est = WindEstimator()
    assert est.update(0.0, (math.nan, 0.0), AIRSPEED_MPS, 0.0, 0.0) is None
    fly_turn(est, (5.0, 0.0), [10.0])
    assert fly_turn(est, (0.0, 5.0), [1.0]) == pytest.approx((0.0, 5.0), abs=1e-9)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"time_constant_s": 0.0}, "time_constant_s"),
    ({"min_airspeed_mps": math.nan}, "min_airspeed_mps"),
    ({"max_airspeed_fraction": 1.0}, "max_airspeed_fraction"),
    ({"max_jump_mps": -1.0}, "max_jump_mps"),
])
def test_estimator_settings_are_checked(kwargs, match):
    with pytest.raises(ValueError, match=match):
        WindEstimator(**kwargs)
