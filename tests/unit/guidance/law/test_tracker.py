"""Theorem 1 tracker: Lyapunov decrease, convergence, positive airspeed, and the
defined behaviour at ||u|| = 0 and at a heading error of exactly pi."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from guidance.law import (
    Saturation,
    SaturationKind,
    Target,
    TrackerGains,
    lyapunov,
    track,
    unicycle_displacement,
    wrap_angle,
)

L_M = 1.0
V0_MPS = 1.0
GAINS = TrackerGains(k1_mps=0.5, k2_rps=1.0, position_saturation=Saturation(SaturationKind.RADIAL, L_M))


def leader_at(t: float, w0: float) -> Target:
    """A leader on eq. (1) with constant (v0, omega0), starting at the origin heading north."""
    dn, de = unicycle_displacement(0.0, V0_MPS, w0, t)
    return Target(wrap_angle(w0 * t), dn, de, V0_MPS, w0)


def unperturbed_rates(state, t, w0):
    """The closed loop (6) of Theorem 1's proof: p1' = u1 exactly (Delta = 0), theta1' = omega1."""
    n, e, h = state
    target = leader_at(t, w0)
    out = track(h, n, e, target, GAINS, velocity_ne_mps=None)
    ux = out.airspeed_mps * math.cos(out.intermediate_heading_rad)
    uy = out.airspeed_mps * math.sin(out.intermediate_heading_rad)
    out = track(h, n, e, target, GAINS, velocity_ne_mps=(ux, uy))
    return (ux, uy, out.turn_rate_rps), out


@settings(max_examples=25)
@given(
    st.floats(-10, 10), st.floats(-10, 10), st.floats(-3.1, 3.1), st.floats(-0.3, 0.3)
)
def test_lyapunov_function_never_increases_along_the_unperturbed_loop(n0, e0, h0, w0):
    # V of Theorem 1's proof; dV/dt = -k1 p sigma(p) - k2 (..)sigma(..) <= 0 (eq. (8)) holds
    # only if varpi is the true rate of the intermediate attitude, so this checks (5).
    state, t, dt = (n0, e0, h0), 0.0, 0.002
    _, out = unperturbed_rates(state, t, w0)
    v_prev = lyapunov(out.position_error_m, out.heading_error_rad)
    for _ in range(2000):
        k1, _ = unperturbed_rates(state, t, w0)
        k2, _ = unperturbed_rates(tuple(s + 0.5 * dt * k for s, k in zip(state, k1, strict=False)), t + 0.5 * dt, w0)
        k3, _ = unperturbed_rates(tuple(s + 0.5 * dt * k for s, k in zip(state, k2, strict=False)), t + 0.5 * dt, w0)
        k4, _ = unperturbed_rates(tuple(s + dt * k for s, k in zip(state, k3, strict=False)), t + dt, w0)
        state = tuple(s + dt / 6 * (a + 2 * b + 2 * c + d) for s, a, b, c, d in zip(state, k1, k2, k3, k4, strict=True))
        t += dt
        _, out = unperturbed_rates(state, t, w0)
        v = lyapunov(out.position_error_m, out.heading_error_rad)
        assert v <= v_prev + 1e-9 * max(v_prev, 1.0)
        v_prev = v


@settings(max_examples=20)
@given(st.floats(-10, 10), st.floats(-10, 10), st.floats(-3.1, 3.1), st.floats(-0.2, 0.2))
def test_varpi_is_the_rate_of_the_intermediate_attitude(n0, e0, h0, w0):
    # along the real (perturbed) unicycle loop, phi(t+dt) - phi(t-dt) over 2 dt matches varpi
    n, e, h = n0, e0, h0
    for k in range(200):
        t = k * 0.01
        out = track(h, n, e, leader_at(t, w0), GAINS)
        dn, de = unicycle_displacement(h, out.airspeed_mps, out.turn_rate_rps, 0.01)
        n, e, h = n + dn, e + de, h + out.turn_rate_rps * 0.01
    t = 2.0
    out = track(h, n, e, leader_at(t, w0), GAINS)
    dt = 1e-5
    v, w = out.airspeed_mps, out.turn_rate_rps
    phis = []
    for s in (-dt, dt):
        dn, de = unicycle_displacement(h, v, w, s)
        phis.append(track(h + w * s, n + dn, e + de, leader_at(t + s, w0), GAINS).intermediate_heading_rad)
    fd = wrap_angle(phis[1] - phis[0]) / (2 * dt)
    assert out.intermediate_rate_rps == pytest.approx(fd, rel=1e-4, abs=1e-6)


def fly(n0, e0, h0, w0, gains, duration_s=150.0, dt=0.01):
    """Follower on the exact unicycle (1) with zero-order hold, leader on (1) too."""
    n, e, h = n0, e0, h0
    speeds = []
    steps = int(duration_s / dt)
    for k in range(steps):
        out = track(h, n, e, leader_at(k * dt, w0), gains)
        speeds.append(out.airspeed_mps)
        dn, de = unicycle_displacement(h, out.airspeed_mps, out.turn_rate_rps, dt)
        n, e, h = n + dn, e + de, wrap_angle(h + out.turn_rate_rps * dt)
    target = leader_at(steps * dt, w0)
    return math.hypot(n - target.north_m, e - target.east_m), abs(wrap_angle(h - target.heading_rad)), speeds


@settings(max_examples=20)
@given(
    st.floats(0, 10 * L_M),
    st.floats(-math.pi, math.pi),
    st.floats(-math.pi, math.pi).filter(lambda a: abs(a) != math.pi),
    st.floats(-0.2, 0.2),
)
def test_follower_converges_from_random_errors_with_positive_airspeed(r0, bearing, relative_heading, w0):
    n0, e0 = r0 * math.cos(bearing), r0 * math.sin(bearing)
    position_error, heading_error, speeds = fly(n0, e0, relative_heading, w0, GAINS)
    assert position_error < 1e-6 * L_M
    assert heading_error < 1e-6
    assert min(speeds) > 0
    # remark after Theorem 1 with the radial saturation (||sigma|| < 1): v1 >= v0 - k1
    assert min(speeds) >= V0_MPS - GAINS.k1_mps - 1e-12


def test_elementwise_tanh_can_break_the_v0_minus_k1_bound():
    # docs/paper.md §3: with ||sigma|| up to sqrt(2), v1 can fall below v0 - k1. A follower
    # 20 L ahead on the diagonal of a target heading north-east: sigma = (1, 1) along R0 e1.
    gains = TrackerGains(0.5, 1.0, Saturation(SaturationKind.TANH, L_M))
    target = Target(math.pi / 4, 0.0, 0.0, V0_MPS, 0.0)
    out = track(0.0, 20.0, 20.0, target, gains)
    assert out.airspeed_mps == pytest.approx(V0_MPS - math.sqrt(2) * gains.k1_mps)
    assert out.airspeed_mps < V0_MPS - gains.k1_mps
    radial = track(0.0, 20.0, 20.0, target, GAINS)
    assert radial.airspeed_mps >= V0_MPS - GAINS.k1_mps


def test_zero_virtual_input_holds_a_positive_speed_and_the_previous_attitude():
    # remark after Theorem 1: at ||u1|| = 0 hold v1 > 0 and calR0. Put the follower
    # ahead of the target where k1 sigma(p01) = v0 R0 e1 exactly cancels.
    gains = TrackerGains(2.0, 1.0, Saturation(SaturationKind.RADIAL, L_M), hold_speed_mps=1e-6)
    ahead_m = L_M * math.atanh(V0_MPS / gains.k1_mps)
    held = 0.3
    out = track(0.2, ahead_m, 0.0, Target(0.0, 0.0, 0.0, V0_MPS, 0.0), gains, held_heading_rad=held)
    assert out.held
    assert out.airspeed_mps == gains.hold_speed_mps > 0
    assert out.intermediate_heading_rad == held
    assert out.turn_rate_rps == pytest.approx(-gains.k2_rps * math.tanh(2 * math.sin(0.2 - held)))
    # away from the cancellation the tracker does not hold
    assert not track(0.2, ahead_m + 0.1, 0.0, Target(0.0, 0.0, 0.0, V0_MPS, 0.0), gains).held


def test_hold_is_left_once_the_leader_moves_on():
    gains = TrackerGains(2.0, 1.0, Saturation(SaturationKind.RADIAL, L_M), hold_speed_mps=1e-6)
    ahead_m = L_M * math.atanh(V0_MPS / gains.k1_mps)
    n, e, h, held = ahead_m, 0.0, 0.0, None
    flags = []
    for k in range(20000):
        target = Target(0.0, V0_MPS * k * 0.01, 0.0, V0_MPS, 0.0)
        out = track(h, n, e, target, gains, held_heading_rad=held)
        flags.append(out.held)
        held = out.intermediate_heading_rad
        dn, de = unicycle_displacement(h, out.airspeed_mps, out.turn_rate_rps, 0.01)
        n, e, h = n + dn, e + de, h + out.turn_rate_rps * 0.01
    assert flags[0] and not any(flags[10:])
    assert math.hypot(n - V0_MPS * 200.0, e) < 1e-6


def test_heading_error_of_exactly_pi_turns_right_instead_of_staying():
    # tr(R01) = -2: (R01 - R01^T)^vee = 0, so eq. (7) as printed would give omega1 = varpi
    # forever; the tracker turns right at the saturated rate instead.
    target = Target(0.0, 0.0, 0.0, V0_MPS, 0.0)
    out = track(math.pi, 0.0, 0.0, target, GAINS)
    assert abs(out.heading_error_rad) == math.pi
    assert out.turn_rate_rps == pytest.approx(GAINS.k2_rps * math.tanh(2.0) + out.intermediate_rate_rps)
    assert out.turn_rate_rps > 0
    position_error, heading_error, speeds = fly(0.0, 0.0, math.pi, 0.0, GAINS)
    assert position_error < 1e-6 * L_M and heading_error < 1e-6 and min(speeds) > 0


def test_gains_are_validated():
    with pytest.raises(ValueError, match="k1_mps"):
        TrackerGains(k1_mps=0.0, k2_rps=1.0)
    with pytest.raises(ValueError, match="k2_rps"):
        TrackerGains(k1_mps=1.0, k2_rps=math.nan)
