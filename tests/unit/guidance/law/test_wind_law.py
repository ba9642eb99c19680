"""Theorem 1 in a wind (docs/paper.md §8): the law over the ground with a known wind, what
ignoring the wind costs, the positive-airspeed condition, virtual leaders in the ground
and air frames, and the validator's airspeed band behind a ground-referenced leader."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from guidance.law import (
    FormationTree,
    LeaderFrame,
    LeaderProfile,
    Member,
    Offset,
    Pose,
    Saturation,
    SaturationKind,
    Segment,
    Target,
    TrackerGains,
    VirtualLeader,
    airspeed_bounds,
    lyapunov,
    track,
    unicycle_displacement,
    wrap_angle,
)

L_M = 10.0
V0_MPS = 10.0
GAINS = TrackerGains(k1_mps=4.0, k2_rps=1.0, position_saturation=Saturation(SaturationKind.RADIAL, L_M))
winds = st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0))


def target_at(t: float, w0: float, drift: tuple[float, float]) -> Target:
    """A target on eq. (1) with constant (v0, omega0), from the origin heading north, its
    frame drifting at ``drift`` (m/s): the ground velocity is v0 R0 e1 + drift."""
    dn, de = unicycle_displacement(0.0, V0_MPS, w0, t)
    return Target(wrap_angle(w0 * t), dn + drift[0] * t, de + drift[1] * t, V0_MPS, w0, drift_ne_mps=drift)


def fly(state, w0, wind, drift, told_wind, duration_s, dt=0.01):
    """A unicycle in the air mass, p' = v R(theta) e1 + wind (exact steps with zero-order
    hold), tracking the target with the law told ``told_wind`` and given the vehicle's
    true ground velocity (as measured); returns the final error."""
    n, e, h = state
    speeds = []
    for k in range(int(round(duration_s / dt))):
        target = target_at(k * dt, w0, drift)
        v = track(h, n, e, target, GAINS, wind_ne_mps=told_wind).airspeed_mps
        ground = (v * math.cos(h) + wind[0], v * math.sin(h) + wind[1])
        out = track(h, n, e, target, GAINS, velocity_ne_mps=ground, wind_ne_mps=told_wind)
        speeds.append(out.airspeed_mps)
        dn, de = unicycle_displacement(h, out.airspeed_mps, out.turn_rate_rps, dt)
        n, e, h = n + dn + wind[0] * dt, e + de + wind[1] * dt, wrap_angle(h + out.turn_rate_rps * dt)
    target = target_at(duration_s, w0, drift)
    return (n - target.north_m, e - target.east_m), wrap_angle(h - target.heading_rad), speeds


def unperturbed_rates(state, t, w0, wind, drift):
    """The closed loop of the proof in a wind: the vehicle moves over the ground at exactly
    u = a + w (a = v1 calR e1 the air velocity flown), theta' = omega1."""
    n, e, h = state
    target = target_at(t, w0, drift)
    out = track(h, n, e, target, GAINS, wind_ne_mps=wind)
    gx = out.airspeed_mps * math.cos(out.intermediate_heading_rad) + wind[0]
    gy = out.airspeed_mps * math.sin(out.intermediate_heading_rad) + wind[1]
    out = track(h, n, e, target, GAINS, velocity_ne_mps=(gx, gy), wind_ne_mps=wind)
    return (gx, gy, out.turn_rate_rps), out


@settings(max_examples=10, deadline=None)
@given(st.floats(-30, 30), st.floats(-30, 30), st.floats(-3.1, 3.1), st.floats(-0.3, 0.3), winds, st.booleans())
def test_lyapunov_function_never_increases_in_a_known_wind(n0, e0, h0, w0, wind, drifts_with_the_air):
    # docs/paper.md §8: with a = u - w flown, the error equation is the calm one, so V of
    # Theorem 1's proof does not increase (eq. (8)), for a ground (d = 0) or air (d = w) target
    drift = wind if drifts_with_the_air else (0.0, 0.0)
    state, t, dt = (n0, e0, h0), 0.0, 0.005
    _, out = unperturbed_rates(state, t, w0, wind, drift)
    v_prev = lyapunov(out.position_error_m, out.heading_error_rad)
    for _ in range(600):
        k1, _ = unperturbed_rates(state, t, w0, wind, drift)
        k2, _ = unperturbed_rates(tuple(s + 0.5 * dt * k for s, k in zip(state, k1, strict=True)), t + 0.5 * dt, w0,
                                  wind, drift)
        k3, _ = unperturbed_rates(tuple(s + 0.5 * dt * k for s, k in zip(state, k2, strict=True)), t + 0.5 * dt, w0,
                                  wind, drift)
        k4, _ = unperturbed_rates(tuple(s + dt * k for s, k in zip(state, k3, strict=True)), t + dt, w0, wind, drift)
        state = tuple(s + dt / 6 * (a + 2 * b + 2 * c + d) for s, a, b, c, d in zip(state, k1, k2, k3, k4, strict=True))
        t += dt
        _, out = unperturbed_rates(state, t, w0, wind, drift)
        v = lyapunov(out.position_error_m, out.heading_error_rad)
        assert v <= v_prev + 1e-9 * max(v_prev, 1.0)
        v_prev = v


@pytest.mark.parametrize(("r0", "bearing", "h0", "wind"), [
    (0.0, 0.0, 0.0, (0.0, 5.0)), (30.0, 2.0, -2.5, (-3.0, 4.0)), (15.0, -1.0, 3.0, (5.0, -5.0)),
])
def test_vehicle_in_wind_converges_on_a_ground_target_with_positive_airspeed(r0, bearing, h0, wind):
    state = (r0 * math.cos(bearing), r0 * math.sin(bearing), h0)
    # a straight target: the steady state is constant, and the error goes to rounding
    error, _, speeds = fly(state, 0.0, wind, (0.0, 0.0), wind, 120.0)
    assert math.hypot(*error) < 1e-6 * L_M
    # docs/paper.md §8: v1 >= ||v0 R0 e1 + d - w|| - k1 >= v0 - ||w|| - k1 > 0
    assert min(speeds) >= V0_MPS - math.hypot(*wind) - GAINS.k1_mps - 1e-9
    # a turning one: over the ground the airspeed and the air-relative turn rate vary
    # along the circle, and the zero-order hold leaves an error of first order in dt
    coarse, _, _ = fly(state, 0.06, wind, (0.0, 0.0), wind, 120.0, dt=0.02)
    fine, _, speeds = fly(state, 0.06, wind, (0.0, 0.0), wind, 120.0, dt=0.01)
    assert math.hypot(*fine) < 5e-3  # measured 3.5e-3 m at dt = 0.01 s
    assert math.hypot(*fine) == pytest.approx(0.5 * math.hypot(*coarse), rel=0.1)
    assert min(speeds) >= V0_MPS - math.hypot(*wind) - GAINS.k1_mps - 1e-9


def test_ignoring_the_wind_leaves_the_error_where_k1_sigma_cancels_it():
    # a ground target on a straight line, the vehicle in a 2 m/s crosswind, the law told
    # calm: the error settles where k1 sigma(p) = w, ||p|| = L atanh(||w|| / k1) (§8)
    wind = (0.0, 2.0)
    error, _, _ = fly((0.0, 0.0, 0.0), 0.0, wind, (0.0, 0.0), (0.0, 0.0), 200.0)
    expected_m = L_M * math.atanh(2.0 / GAINS.k1_mps)
    assert math.hypot(*error) == pytest.approx(expected_m, rel=1e-6)
    assert error[1] > 0  # blown downwind
    # told the wind, the same vehicle sits on the target
    error, _, _ = fly((0.0, 0.0, 0.0), 0.0, wind, (0.0, 0.0), wind, 200.0)
    assert math.hypot(*error) < 1e-6 * L_M


def test_a_wind_stronger_than_k1_blows_a_wind_blind_follower_away():
    wind = (0.0, 5.0)  # ||w|| > k1 = 4 m/s: k1 sigma(p) = w has no solution
    error_100, _, _ = fly((0.0, 0.0, 0.0), 0.0, wind, (0.0, 0.0), (0.0, 0.0), 100.0)
    error_200, _, _ = fly((0.0, 0.0, 0.0), 0.0, wind, (0.0, 0.0), (0.0, 0.0), 200.0)
    # it drifts at ||w|| - k1 sup||sigma|| = 1 m/s at least, once sigma saturates
    assert math.hypot(*error_200) - math.hypot(*error_100) > 0.9 * 100.0


def test_a_wind_error_leaves_an_error_of_l_atanh_of_it_over_k1():
    # §8: a wind known with an error dw settles at L atanh(||dw|| / k1)
    wind, told = (3.0, -1.0), (3.0, -0.5)
    error, _, _ = fly((5.0, 5.0, 0.5), 0.0, wind, (0.0, 0.0), told, 200.0)
    assert math.hypot(*error) == pytest.approx(L_M * math.atanh(0.5 / GAINS.k1_mps), rel=1e-6)


@settings(max_examples=50)
@given(st.floats(-50, 50), st.floats(-50, 50), st.floats(-3.1, 3.1), st.floats(-3.1, 3.1), winds)
def test_behind_an_aircraft_the_wind_cancels_out_of_the_command(n, e, h, h0, wind):
    # d = w: a = -k1 sigma + v0 R0 e1, the calm command, whatever the wind (§8); the
    # vehicle's ground velocity is its air velocity plus the wind
    air = (12.0 * math.cos(h), 12.0 * math.sin(h))
    calm = track(h, n, e, Target(h0, 0.0, 0.0, V0_MPS, 0.05), GAINS, velocity_ne_mps=air)
    windy = track(h, n, e, Target(h0, 0.0, 0.0, V0_MPS, 0.05, drift_ne_mps=wind), GAINS,
                  velocity_ne_mps=(air[0] + wind[0], air[1] + wind[1]), wind_ne_mps=wind)
    # equal to rounding: the wind is added and taken away again (a few ulps of 10 m/s)
    assert windy.airspeed_mps == pytest.approx(calm.airspeed_mps, rel=1e-12, abs=1e-12)
    assert windy.turn_rate_rps == pytest.approx(calm.turn_rate_rps, rel=1e-9, abs=1e-12)


@settings(max_examples=100)
@given(st.floats(-200, 200), st.floats(-200, 200), st.floats(-3.1, 3.1), st.floats(-3.1, 3.1), winds)
def test_airspeed_is_above_the_target_air_speed_less_k1(n, e, h, h0, wind):
    # §8: v1 >= ||v0 R0 e1 + d - w|| - k1 sup||sigma||, sup||sigma|| = 1 for the radial sigma
    out = track(h, n, e, Target(h0, 0.0, 0.0, V0_MPS, 0.0), GAINS, wind_ne_mps=wind)
    through_air = math.hypot(V0_MPS * math.cos(h0) - wind[0], V0_MPS * math.sin(h0) - wind[1])
    assert out.airspeed_mps >= through_air - GAINS.k1_mps - 1e-12
    assert out.airspeed_mps <= through_air + GAINS.k1_mps + 1e-12


PROFILE = LeaderProfile((Segment(100.0, 20.0, 0.1),))


def test_a_ground_leader_ignores_the_wind_and_an_air_leader_drifts_with_it():
    start = Pose(0.3, 10.0, -5.0)
    ground = VirtualLeader(PROFILE, start, LeaderFrame.GROUND)
    air = VirtualLeader(PROFILE, start, LeaderFrame.AIR)
    calm = VirtualLeader(PROFILE, start)
    wind = (2.0, -3.0)
    for k in range(1, 101):
        for leader in (ground, air):
            leader.advance_to(0.1 * k, wind)
        calm.advance_to(0.1 * k)
    assert ground.pose == calm.pose and ground.motion().wind_ne_mps == (0.0, 0.0)
    # the first step is taken with the wind known before it (none): 99 steps of 0.1 s drift
    assert air.pose.x_m - calm.pose.x_m == pytest.approx(wind[0] * 9.9, rel=1e-12)
    assert air.pose.y_m - calm.pose.y_m == pytest.approx(wind[1] * 9.9, rel=1e-12)
    assert air.pose.theta_rad == calm.pose.theta_rad and air.motion().wind_ne_mps == wind


def test_the_airspeed_band_widens_by_the_wind_only_behind_a_ground_leader():
    tree = FormationTree((Member("v", None, None), Member("a", "v", Offset(-20.0, 20.0)),
                          Member("b", "a", Offset(-20.0, 20.0))))
    calm = airspeed_bounds(tree, PROFILE, GAINS)
    air = airspeed_bounds(tree, PROFILE, GAINS, wind_mps=3.0)
    ground = airspeed_bounds(tree, PROFILE, GAINS, wind_mps=3.0, ground_root=True)
    assert air == calm  # a uniform wind carries an air-referenced formation whole
    for name in ("a", "b"):
        assert ground[name].target_min_mps == pytest.approx(calm[name].target_min_mps - 3.0)
        assert ground[name].target_max_mps == pytest.approx(calm[name].target_max_mps + 3.0)
        assert ground[name].command_min_mps == pytest.approx(calm[name].command_min_mps - 3.0)
    assert ground["v"] == calm["v"]
    with pytest.raises(ValueError, match="wind_mps"):
        airspeed_bounds(tree, PROFILE, GAINS, wind_mps=-1.0)
