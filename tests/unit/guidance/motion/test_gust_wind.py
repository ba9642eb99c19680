"""guidance.motion.wind.GustWind: the WIND message's wind with the gusts it lags filled in from the nose."""

import math

import pytest

from guidance.motion import GUST_BIAS_TIME_CONSTANT_S, GustWind

AIRSPEED_MPS = 50.0
SIDESLIP_RAD = math.radians(1.0)
#: The lag of the WIND message in these flights, s (the bridge's EKF stand-in, docs/mavlink.md).
MESSAGE_LAG_S = 3.0
DT_S = 0.1


def nose_wind(true_wind, track_rad, sideslip_rad=SIDESLIP_RAD):
    """The nose's wind sample of an aircraft flying AIRSPEED_MPS along ``track_rad`` through
    ``true_wind``, its nose ``sideslip_rad`` off the track: ground velocity less the airspeed
    along the nose (guidance.motion.wind.WindEstimator.sample)."""
    yaw = track_rad - sideslip_rad
    ground = (AIRSPEED_MPS * math.cos(track_rad) + true_wind[0], AIRSPEED_MPS * math.sin(track_rad) + true_wind[1])
    return (ground[0] - AIRSPEED_MPS * math.cos(yaw), ground[1] - AIRSPEED_MPS * math.sin(yaw)), yaw


def test_the_sideslip_bias_turns_with_the_nose():
    # a steady turn in a steady wind that WIND reports exactly: the nose's error is a fixed
    # V beta across the nose, so the bias in the nose's axes takes it out from the first sample
    wind, gusts = (3.0, -4.0), GustWind()
    for k in range(600):  # 60 s at 0.08 rad/s: most of a full turn
        sample, yaw = nose_wind(wind, 0.08 * k * DT_S)
        out = gusts.update(k * DT_S, sample, yaw, wind)
        assert out == pytest.approx(wind, abs=1e-9)
    # the bias is the nose's sideslip error: -V (1 - cos beta) along, V sin beta to the right
    assert gusts.bias_mps == pytest.approx((-AIRSPEED_MPS * (1 - math.cos(SIDESLIP_RAD)),
                                            AIRSPEED_MPS * math.sin(SIDESLIP_RAD)), rel=1e-9)


def test_a_gust_is_flown_at_once_and_the_bias_takes_little_of_it():
    # a step gust g at t = 0 in straight flight; WIND follows it with a 3 s lag. The bias filter
    # (tau_b = 10 s) sees the message's lag g e^(-t/3) and takes part of it in: the wind's error
    # is then -(tau_e g / (tau_b - tau_e)) (e^(-t/tau_b) - e^(-t/tau_e)) (the two first-order
    # filters in series), largest at t* = ln(tau_b/tau_e) / (1/tau_e - 1/tau_b) = 5.2 s.
    tau_b, tau_e = GUST_BIAS_TIME_CONSTANT_S, MESSAGE_LAG_S
    gust, gusts = 4.0, GustWind()
    calm = (0.0, 0.0)
    for k in range(100):  # settled before the gust
        sample, yaw = nose_wind(calm, 0.0)
        gusts.update(-10.0 + k * DT_S, sample, yaw, calm)
    message_n = 0.0
    errors, message_errors = [], []
    for k in range(1, 300):
        t = k * DT_S
        message_n += (gust - message_n) * -math.expm1(-DT_S / tau_e)  # the EKF's lag, sampled
        sample, yaw = nose_wind((gust, 0.0), 0.0)
        out = gusts.update(t, sample, yaw, (message_n, 0.0))
        expected = -tau_e * gust / (tau_b - tau_e) * (math.exp(-t / tau_b) - math.exp(-t / tau_e))
        errors.append(out[0] - gust)
        message_errors.append(message_n - gust)
        # the discrete filters stand from the continuous ones by O(dt / tau): 3 % of the step here
        assert out[0] - gust == pytest.approx(expected, abs=0.03 * gust), t
        assert out[1] == pytest.approx(0.0, abs=1e-12)
    t_star = math.log(tau_b / tau_e) / (1 / tau_e - 1 / tau_b)
    worst = max(abs(e) for e in errors)
    peak = tau_e * gust / (tau_b - tau_e) * (math.exp(-t_star / tau_b) - math.exp(-t_star / tau_e))
    assert worst == pytest.approx(peak, rel=0.05)
    assert worst < 0.2 * gust  # against the message's whole gust at its start
    assert abs(message_errors[0]) > 0.9 * gust


def test_without_a_nose_sample_the_last_gust_stays_on_the_message():
    gusts = GustWind()
    message = (1.0, 1.0)
    sample, yaw = nose_wind(message, 0.5)
    gusts.update(0.0, sample, yaw, message)  # WIND right: the bias is the sideslip's
    sample, yaw = nose_wind((3.0, 1.0), 0.5)  # 2 m/s of gust north that WIND does not hold yet
    out = gusts.update(DT_S, sample, yaw, message)
    # the bias takes 1 - e^(-dt/tau) of the new offset, so that much of the gust is lost
    kept = math.exp(-DT_S / GUST_BIAS_TIME_CONSTANT_S)
    assert out == pytest.approx((1.0 + 2.0 * kept, 1.0), abs=1e-9)
    assert gusts.gust_ne_mps == pytest.approx((2.0 * kept, 0.0), abs=1e-9)
    assert gusts.wind_ne_mps((1.5, 1.0)) == pytest.approx((1.5 + 2.0 * kept, 1.0), abs=1e-9)


def test_time_going_back_restarts_the_bias():
    gusts = GustWind()
    sample, yaw = nose_wind((0.0, 0.0), 0.0)
    gusts.update(5.0, sample, yaw, (0.0, 0.0))
    other, yaw2 = nose_wind((0.0, 0.0), 1.0, sideslip_rad=-2.0 * SIDESLIP_RAD)
    gusts.update(1.0, other, yaw2, (0.0, 0.0))  # earlier: a new flight, its own sideslip at once
    assert gusts.bias_mps == pytest.approx((-AIRSPEED_MPS * (1 - math.cos(2 * SIDESLIP_RAD)),
                                            -AIRSPEED_MPS * math.sin(2 * SIDESLIP_RAD)), rel=1e-9)


@pytest.mark.parametrize("tau", [0.0, -1.0, math.inf, math.nan])
def test_the_time_constant_is_checked(tau):
    with pytest.raises(ValueError, match="time_constant_s"):
        GustWind(tau)
