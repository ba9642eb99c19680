"""What a wanted air velocity asks of an aircraft (guidance.law.air_demand): the airspeed,
its rate and the air-relative turn rate, and in closed form for a circle fixed to the
ground in a steady wind; and the tracker's airspeed rate, which is that demand's."""

import math

import numpy as np
import pytest

from guidance.law import Saturation, SaturationKind, Target, TrackerGains, air_demand, ground_circle_demand, track

#: The held-out circle of docs/formations.md: 46.5 m/s over the ground on a 576 m radius.
GROUND_SPEED_MPS = 46.5
TURN_RATE_RPS = GROUND_SPEED_MPS / 576.0
WIND_NE_MPS = (1.2, 5.4)


def test_in_calm_air_the_circle_asks_its_own_speed_and_turn_rate_and_no_ramp():
    for course in np.linspace(-math.pi, math.pi, 13):
        d = ground_circle_demand(GROUND_SPEED_MPS, TURN_RATE_RPS, float(course), (0.0, 0.0))
        assert d.airspeed_mps == pytest.approx(GROUND_SPEED_MPS, rel=1e-15)
        assert d.airspeed_rate_mps2 == pytest.approx(0.0, abs=1e-15)
        assert d.turn_rate_rps == pytest.approx(TURN_RATE_RPS, rel=1e-15)


def test_the_closed_form_is_the_vector_forms_demand_of_a_equals_ground_velocity_less_wind():
    rng = np.random.default_rng(3)
    for _ in range(50):
        v, omega, chi = rng.uniform(20, 60), rng.uniform(-0.2, 0.2), rng.uniform(-math.pi, math.pi)
        wind = tuple(rng.uniform(-10, 10, 2))
        closed = ground_circle_demand(v, omega, chi, wind)
        # a = V e_chi - w, a' = V Omega e_chi_perp (the wind is steady)
        vector = air_demand((v * math.cos(chi) - wind[0], v * math.sin(chi) - wind[1]),
                            (-v * omega * math.sin(chi), v * omega * math.cos(chi)))
        # two roundings of the same sums apart: a few ulps of each value
        assert closed.airspeed_mps == pytest.approx(vector.airspeed_mps, rel=1e-13)
        assert closed.airspeed_rate_mps2 == pytest.approx(vector.airspeed_rate_mps2, rel=1e-9, abs=1e-13)
        assert closed.turn_rate_rps == pytest.approx(vector.turn_rate_rps, rel=1e-12)


def test_the_airspeed_rate_and_the_turn_rate_are_the_rates_along_the_lap():
    # the aircraft's course moves at Omega, so v' = Omega dv/dchi and varpi = Omega d(air track)/dchi;
    # a central difference of step h errs by h^2/6 of the third derivative: with h = 1e-4 rad,
    # about 1e-9 of the value, and rounding adds eps * v / h ~ 1e-10 m/s per rad
    h = 1e-4
    for chi in np.linspace(-3.0, 3.0, 11):
        d = ground_circle_demand(GROUND_SPEED_MPS, TURN_RATE_RPS, float(chi), WIND_NE_MPS)
        speed = [ground_circle_demand(GROUND_SPEED_MPS, TURN_RATE_RPS, float(chi) + s, WIND_NE_MPS).airspeed_mps
                 for s in (-h, h)]
        track = [math.atan2(GROUND_SPEED_MPS * math.sin(chi + s) - WIND_NE_MPS[1],
                            GROUND_SPEED_MPS * math.cos(chi + s) - WIND_NE_MPS[0]) for s in (-h, h)]
        assert d.airspeed_rate_mps2 == pytest.approx(TURN_RATE_RPS * (speed[1] - speed[0]) / (2 * h), abs=1e-8)
        assert d.turn_rate_rps == pytest.approx(TURN_RATE_RPS * (track[1] - track[0]) / (2 * h), rel=1e-7)


def test_over_a_lap_the_airspeed_swings_by_the_wind_and_the_air_track_turns_once():
    chis = np.linspace(-math.pi, math.pi, 20001)
    demands = [ground_circle_demand(GROUND_SPEED_MPS, TURN_RATE_RPS, float(c), WIND_NE_MPS) for c in chis]
    speeds = np.array([d.airspeed_mps for d in demands])
    wind = math.hypot(*WIND_NE_MPS)
    # V - ||w|| downwind, V + ||w|| into it; the grid's step (3e-4 rad) misses the extremes by
    # at most ||w|| (3e-4)^2 / 2 ~ 3e-7 m/s
    assert speeds.min() == pytest.approx(GROUND_SPEED_MPS - wind, abs=1e-6)
    assert speeds.max() == pytest.approx(GROUND_SPEED_MPS + wind, abs=1e-6)
    # the largest ramp is ||w|| Omega (at the crosswind points); the grid misses it by ~1e-8
    assert max(abs(d.airspeed_rate_mps2) for d in demands) == pytest.approx(wind * TURN_RATE_RPS, rel=1e-6)
    # the air velocity turns once per lap: the mean of varpi over the lap (in course) is Omega;
    # trapezoidal on a smooth periodic integrand is exact to rounding
    turn = np.array([d.turn_rate_rps for d in demands])
    assert np.trapezoid(turn, chis) / (2 * math.pi) == pytest.approx(TURN_RATE_RPS, rel=1e-12)


def test_the_tracker_on_its_target_asks_the_circles_demand_and_its_airspeed_rate():
    # on the target with its heading, Theorem 1's u1 - w is the target's ground velocity less the
    # wind, and (3)'s rate and (5)'s varpi are the closed form's, term for term
    gains = TrackerGains(3.0, 0.15, Saturation(SaturationKind.RADIAL, 60.0))
    for chi in (-2.0, -0.5, 0.3, 1.7, 3.0):
        d = ground_circle_demand(GROUND_SPEED_MPS, TURN_RATE_RPS, chi, WIND_NE_MPS)
        target = Target(chi, 100.0, -50.0, GROUND_SPEED_MPS, TURN_RATE_RPS)
        air_track = math.atan2(GROUND_SPEED_MPS * math.sin(chi) - WIND_NE_MPS[1],
                               GROUND_SPEED_MPS * math.cos(chi) - WIND_NE_MPS[0])
        out = track(air_track, 100.0, -50.0, target, gains, wind_ne_mps=WIND_NE_MPS)
        assert out.airspeed_mps == pytest.approx(d.airspeed_mps, rel=1e-14)
        assert out.airspeed_rate_mps2 == pytest.approx(d.airspeed_rate_mps2, rel=1e-9, abs=1e-13)
        assert out.intermediate_rate_rps == pytest.approx(d.turn_rate_rps, rel=1e-12)
        assert out.turn_rate_rps == pytest.approx(d.turn_rate_rps, rel=1e-12)  # no heading error


def test_a_zero_air_velocity_has_no_demand():
    with pytest.raises(ValueError, match="no direction"):
        air_demand((0.0, 0.0), (1.0, 0.0))
