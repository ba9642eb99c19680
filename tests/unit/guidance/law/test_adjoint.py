"""Adjoint orbits (Prop 1), positive adjoint speed (Prop 2), formation types (Props 2-4),
singular tasks, and the airspeed bounds derived from them."""

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from aircraft import Unicycle
from guidance.law import (
    FormationSpec,
    FormationTree,
    FormationType,
    LeaderProfile,
    Member,
    Motion,
    Offset,
    Pose,
    ProfileSample,
    Saturation,
    SaturationKind,
    Segment,
    SingularTaskError,
    TrackerGains,
    adjoint_orbit,
    adjoint_orbit_parts,
    adjoint_velocity,
    adjoint_velocity_vector,
    airspeed_bounds,
    classify,
    follower_target,
    is_singular,
    relative,
    steady_velocities,
    theta_bar,
    unicycle_displacement,
    wrap_angle,
)
from sitl.inprocess import simulate

speeds = st.floats(0.05, 80.0)
turn_rates = st.floats(-0.5, 0.5)
offsets = st.builds(Offset, st.floats(-300, 300), st.floats(-300, 300))


def not_singular(v, w, off):
    return math.hypot(w * off.forward_m, v - w * off.right_m) > 1e-6 * (v + 1)


@given(speeds, turn_rates, offsets)
def test_adjoint_velocity_satisfies_the_nonholonomic_constraint(v, w, off):
    assume(not_singular(v, w, off))
    # eq. (12): the lateral component of (13) vanishes with theta_bar from (9)
    omega, nu_x, nu_y = adjoint_velocity_vector(v, w, off)
    assert abs(nu_y) <= 1e-9 * (abs(v) + abs(w) * 300)
    assert omega == w
    # Prop 2: the adjoint speed is positive, and equals ||(v - w y_bar, w x_bar)|| (eq. (14))
    assert nu_x > 0
    assert nu_x == pytest.approx(math.hypot(v - w * off.right_m, w * off.forward_m), rel=1e-12)


@given(speeds, turn_rates, offsets, st.floats(-math.pi, math.pi))
def test_adjoint_orbit_moves_like_a_unicycle_with_the_adjoint_velocity(v, w, off, heading):
    assume(not_singular(v, w, off) and math.hypot(w * off.forward_m, v - w * off.right_m) > 0.01)
    # Prop 1 (ii): g_tilde = g0 g_bar_0i moves as a unicycle, eq. (10), at v_tilde along its heading
    dt = 1e-4
    g0 = Pose(heading, 10.0, -20.0)
    dn, de = unicycle_displacement(heading, v, w, dt)
    g0_next = Pose(heading + w * dt, 10.0 + dn, -20.0 + de)
    a, b = adjoint_orbit(g0, v, w, off), adjoint_orbit(g0_next, v, w, off)
    vel = adjoint_velocity(v, w, off)
    step = relative(a, b)  # the orbit's motion in its own body frame
    assert step.x_m / dt == pytest.approx(vel.speed_mps, rel=1e-3, abs=1e-6)
    assert abs(step.y_m / dt) <= 1e-3 * vel.speed_mps + 1e-6  # no sideways motion
    assert wrap_angle(b.theta_rad - a.theta_rad) / dt == pytest.approx(w, abs=1e-9)


@given(speeds, turn_rates, offsets, st.floats(-1, 1), st.floats(-0.05, 0.05))
def test_theta_bar_rate_and_speed_rate_match_finite_differences(v, w, off, a, b):
    assume(not_singular(v, w, off) and math.hypot(w * off.forward_m, v - w * off.right_m) > 0.5)
    dt = 1e-6
    vel = adjoint_velocity(v, w, off, a, b)
    ahead = adjoint_velocity(v + a * dt, w + b * dt, off)
    behind = adjoint_velocity(v - a * dt, w - b * dt, off)
    assert vel.theta_bar_rate_rps == pytest.approx(
        wrap_angle(ahead.theta_bar_rad - behind.theta_bar_rad) / (2 * dt), rel=1e-4, abs=1e-7
    )
    assert vel.acceleration_mps2 == pytest.approx((ahead.speed_mps - behind.speed_mps) / (2 * dt), rel=1e-4, abs=1e-6)
    assert vel.turn_rate_rps == pytest.approx(w + vel.theta_bar_rate_rps)


def test_theta_bar_cases_of_prop_1():
    # (iii) x_bar != 0 and omega0 != 0: theta_bar != 0; (iv) x_bar = 0 or omega0 = 0: {0, pi}
    assert theta_bar(1.0, 0.1, Offset(-5.0, 3.0)) != 0.0
    assert theta_bar(1.0, 0.1, Offset(0.0, 3.0)) == 0.0
    assert theta_bar(1.0, 0.0, Offset(-5.0, 3.0)) == 0.0
    assert theta_bar(1.0, 0.1, Offset(0.0, 20.0)) == math.pi  # beyond the turn centre: anti-parallel


def test_singular_task_on_the_turn_centre_is_reported():
    with pytest.raises(SingularTaskError, match="turn centre"):
        theta_bar(45.0, 0.15, Offset(0.0, 300.0))  # y_bar = v0/omega0 = 300 m, x_bar = 0
    tree = FormationTree((Member("lead"), Member("wing", "lead", Offset(0.0, 300.0))))
    with pytest.raises(SingularTaskError, match="'wing'"):
        steady_velocities(tree, ProfileSample(45.0, 0.15))


def test_singular_task_error_names_the_follower_in_its_data():
    tree = FormationTree((Member("lead"), Member("wing", "lead", Offset(0.0, 300.0))))
    with pytest.raises(SingularTaskError) as raised:
        steady_velocities(tree, ProfileSample(45.0, 0.15))
    assert raised.value.follower == "wing"
    with pytest.raises(SingularTaskError) as raised:
        theta_bar(45.0, 0.15, Offset(0.0, 300.0))
    assert raised.value.follower is None  # theta_bar alone does not know whose task it is


def star(*offsets):
    return FormationTree((Member("0"), *tuple(Member(str(k + 1), "0", o) for k, o in enumerate(offsets))))


def chain(*offsets):
    return FormationTree((Member("0"), *tuple(Member(str(k + 1), str(k), o) for k, o in enumerate(offsets))))


CIRCLE = LeaderProfile((Segment(100, 45.0, 0.1), Segment(100, 30.0, 30.0 / 450.0, ramp_s=10)))  # v/w = 450 m
S_TURNS = LeaderProfile((Segment(60, 45.0, 0.1), Segment(60, 45.0, -0.1, ramp_s=10)))
STRAIGHT = LeaderProfile((Segment(60, 45.0, 0.0), Segment(60, 55.0, 0.0, ramp_s=10)))


@pytest.mark.parametrize(
    ("tree", "profile", "kind"),
    [
        (chain(Offset(-60, -60), Offset(-60, 60)), CIRCLE, FormationType.STRICT),  # Prop 2 (i), Thm 2
        (star(Offset(-60, -60), Offset(-60, 60)), S_TURNS, FormationType.WEAK),  # Prop 4
        (star(Offset(0, -60), Offset(0, 60)), S_TURNS, FormationType.PARALLEL),  # Prop 2 (ii)
        (chain(Offset(-60, -60), Offset(-60, 60)), STRAIGHT, FormationType.STRAIGHT_LINE),  # Prop 2 (iii)
        (chain(Offset(-60, -60), Offset(-60, 60)), S_TURNS, FormationType.NOT_RIGID),  # remark after Prop 4
    ],
)
def test_classification(tree, profile, kind):
    assert classify(tree, profile).kind is kind


def test_bounds_of_a_root_child_are_the_adjoint_speed_plus_minus_k1():
    gains = TrackerGains(5.0, 0.5, Saturation(SaturationKind.RADIAL, 100.0))
    off = Offset(-60.0, 80.0)
    bounds = airspeed_bounds(star(off), S_TURNS, gains)["1"]
    # eq. (14) at the two turn rates of the S-turns, written out
    v_left = math.hypot(45.0 - (-0.1) * 80.0, -0.1 * -60.0)
    v_right = math.hypot(45.0 - 0.1 * 80.0, 0.1 * -60.0)
    assert bounds.target_min_mps == pytest.approx(min(v_left, v_right))
    assert bounds.target_max_mps == pytest.approx(max(v_left, v_right))
    assert bounds.command_min_mps == pytest.approx(min(v_left, v_right) - 5.0)
    assert bounds.command_max_mps == pytest.approx(max(v_left, v_right) + 5.0)
    elementwise = TrackerGains(5.0, 0.5, Saturation(SaturationKind.TANH, 100.0))
    assert airspeed_bounds(star(off), S_TURNS, elementwise)["1"].command_max_mps == pytest.approx(
        max(v_left, v_right) + 5.0 * math.sqrt(2)
    )


def test_commanded_airspeed_stays_inside_the_bounds_in_flight():
    gains = TrackerGains(5.0, 0.5, Saturation(SaturationKind.RADIAL, 100.0))
    tree = star(Offset(-60.0, 80.0), Offset(-120.0, -80.0))
    spec = FormationSpec(tree, S_TURNS, gains)
    rng = np.random.default_rng(7)
    vehicles = {
        name: Unicycle(name, *rng.uniform(-400, 400, 2), rng.uniform(-3, 3), 45.0, physics_dt_s=0.05)
        for name in tree.names
    }
    record = simulate(spec, vehicles, 120.0, 0.05)
    bounds = airspeed_bounds(tree, S_TURNS, gains)
    for m in tree.followers:
        cmd = record.commanded_airspeed_mps[:, record.column(m.name)]
        assert cmd.min() >= bounds[m.name].command_min_mps - 1e-9
        assert cmd.max() <= bounds[m.name].command_max_mps + 1e-9


@given(
    heading=st.floats(-math.pi, math.pi),
    speed=st.floats(20.0, 60.0),
    turn=st.floats(-0.3, 0.3),
    forward=st.floats(-200.0, 200.0),
    right=st.floats(-200.0, 200.0),
)
def test_adjoint_orbit_heading_is_wrapped_for_a_tick_and_for_a_run(heading, speed, turn, forward, right):
    # the target's heading psi_j + theta_bar (eqs. (9), (19)) is an angle in (-pi, pi], as
    # every heading in the project is, for a single tick and over a whole run's arrays
    offset = Offset(forward, right)
    assume(not is_singular(speed, turn, offset))
    target, velocity = follower_target(Motion(heading, 10.0, -20.0, speed, turn), offset)
    assert -math.pi < target.heading_rad <= math.pi
    # compared as angles: at +-pi two roundings of the same heading may land on either side
    assert wrap_angle(target.heading_rad - (heading + velocity.theta_bar_rad)) == pytest.approx(0.0, abs=1e-12)
    runs = adjoint_orbit_parts(np.array([heading, heading]), np.array([10.0, 10.0]), np.array([-20.0, -20.0]),
                               np.array([speed, speed]), np.array([turn, turn]), offset)
    assert np.all((-math.pi < runs[0]) & (runs[0] <= math.pi))
    assert wrap_angle(float(runs[0][0]) - target.heading_rad) == pytest.approx(0.0, abs=1e-12)
    assert (runs[1][0], runs[2][0]) == pytest.approx((target.north_m, target.east_m), abs=1e-9)
