"""SE(2)/SO(2) group laws and adjoint identities at random points (Sec. II-A)."""

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from guidance.law import (
    IDENTITY,
    Pose,
    adjoint,
    adjoint_matrix,
    compose,
    inverse,
    relative,
    rotation,
    se2_hat,
    se2_vee,
    so2_hat,
    so2_vee,
    unicycle_displacement,
    wrap_angle,
)

# Angles over the whole circle, with the edges +-pi and 0 drawn on purpose.
angles = st.one_of(
    st.floats(-math.pi, math.pi),
    st.sampled_from([0.0, math.pi, -math.pi, math.nextafter(math.pi, 0), -math.nextafter(math.pi, 0), 1e-12, -1e-12]),
)
coords = st.floats(-1e3, 1e3)
poses = st.builds(Pose, angles, coords, coords)
twists = st.tuples(st.floats(-5, 5), st.floats(-50, 50), st.floats(-50, 50)).map(np.array)


def assert_pose_close(a: Pose, b: Pose, tol: float = 1e-9) -> None:
    np.testing.assert_allclose(a.matrix(), b.matrix(), atol=tol * (1 + np.abs(a.matrix()).max()))


@given(st.floats(-1e4, 1e4))
def test_wrap_angle_lands_in_half_open_interval_and_keeps_the_rotation(angle):
    w = wrap_angle(angle)
    assert -math.pi < w <= math.pi
    np.testing.assert_allclose(rotation(w), rotation(angle), atol=1e-9)


def test_wrap_angle_maps_minus_pi_to_pi():
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi) == math.pi


@given(angles, angles)
def test_rotation_is_a_one_parameter_subgroup(a, b):
    r = rotation(a)
    np.testing.assert_allclose(r.T @ r, np.eye(2), atol=1e-12)
    assert abs(np.linalg.det(r) - 1) < 1e-12
    np.testing.assert_allclose(rotation(a) @ rotation(b), rotation(a + b), atol=1e-12)


@given(angles)
def test_vee_of_r_minus_rt_is_twice_the_sine(a):
    # the quantity fed to sigma in eq. (7)
    r = rotation(a)
    assert math.isclose(so2_vee(r - r.T), 2 * math.sin(a), abs_tol=1e-12)


@given(st.floats(-10, 10), twists)
def test_hat_and_vee_are_inverse(w, xi):
    assert so2_vee(so2_hat(w)) == w
    np.testing.assert_array_equal(se2_vee(se2_hat(xi)), xi)


@given(poses)
def test_identity_and_inverse(g):
    assert_pose_close(compose(g, IDENTITY), g)
    assert_pose_close(compose(IDENTITY, g), g)
    assert_pose_close(compose(g, inverse(g)), IDENTITY)
    assert_pose_close(compose(inverse(g), g), IDENTITY)


@given(poses, poses, poses)
def test_composition_is_associative_and_matches_matrices(a, b, c):
    assert_pose_close(compose(compose(a, b), c), compose(a, compose(b, c)))
    np.testing.assert_allclose(compose(a, b).matrix(), a.matrix() @ b.matrix(), atol=1e-9 * 1e3)


@given(poses, poses)
def test_relative_configuration_is_gj_inverse_gi(gj, gi):
    r = relative(gj, gi)
    assert_pose_close(r, compose(inverse(gj), gi))
    assert_pose_close(compose(gj, r), gi)  # g_j g_ji = g_i


@given(poses, twists)
def test_adjoint_map_is_conjugation(g, xi):
    # Ad_g A = g A g^-1 (Sec. II-A)
    expected = se2_vee(g.matrix() @ se2_hat(xi) @ np.linalg.inv(g.matrix()))
    np.testing.assert_allclose(adjoint(g, xi), expected, atol=1e-9 * (1 + np.abs(expected).max()))


@given(poses, poses, twists)
def test_adjoint_is_a_homomorphism(a, b, xi):
    np.testing.assert_allclose(
        adjoint_matrix(compose(a, b)), adjoint_matrix(a) @ adjoint_matrix(b), atol=1e-8 * 1e3
    )
    np.testing.assert_allclose(adjoint(inverse(a), adjoint(a, xi)), xi, atol=1e-6)


@given(angles, st.floats(0.01, 100), st.floats(-2, 2), st.floats(0.001, 10))
def test_unicycle_displacement_matches_fine_integration(heading, v, w, t):
    n = 4000
    dt = t / n
    x = y = 0.0
    for k in range(n):  # midpoint rule on the heading: second-order accurate
        h = heading + w * (k + 0.5) * dt
        x += v * math.cos(h) * dt
        y += v * math.sin(h) * dt
    dx, dy = unicycle_displacement(heading, v, w, t)
    assert math.hypot(dx - x, dy - y) <= 1e-6 * v * t + 1e-12
