"""Saturation properties of Sec. II-A: |sigma| < 1, sigma(0) = 0, x sigma(x) > 0, and
derivatives checked against central finite differences."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from guidance.law import Saturation, SaturationKind

kinds = st.sampled_from(list(SaturationKind))
scales = st.floats(0.05, 500.0)
values = st.floats(-1e4, 1e4)


@given(kinds, scales, values)
def test_scalar_saturation_is_bounded_odd_and_sign_preserving(kind, scale, x):
    sigma = Saturation(kind, scale)
    s = sigma.scalar(x)
    assert abs(s) <= 1.0  # < 1 mathematically; tanh rounds to 1.0 for |x/L| > ~19
    assert sigma.scalar(-x) == -s
    if x != 0:  # x sigma(x) > 0, checked by sign so tiny products cannot underflow
        assert s != 0 and math.copysign(1, s) == math.copysign(1, x)


@given(kinds, scales)
def test_saturation_is_zero_at_zero(kind, scale):
    sigma = Saturation(kind, scale)
    assert sigma.scalar(0.0) == 0.0
    assert sigma.vector(0.0, 0.0) == (0.0, 0.0)


@given(kinds, scales, values, values)
def test_vector_saturation_norm_bound(kind, scale, x, y):
    sigma = Saturation(kind, scale)
    sx, sy = sigma.vector(x, y)
    assert math.hypot(sx, sy) <= sigma.norm_bound * (1 + 1e-15)
    if (x, y) != (0.0, 0.0):  # p^T sigma(p) > 0; scaled up so subnormal inputs cannot underflow
        k = 1.0 / max(abs(x), abs(y))
        assert (x * k) * (sx * k) + (y * k) * (sy * k) > 0


def test_radial_saturation_keeps_the_norm_below_one_where_elementwise_does_not():
    # docs/paper.md §3: element-wise tanh reaches sqrt(2) on the diagonal
    p = (30.0, 30.0)
    radial = Saturation(SaturationKind.RADIAL, 1.0).vector(*p)
    elementwise = Saturation(SaturationKind.TANH, 1.0).vector(*p)
    assert math.hypot(*radial) <= 1.0
    assert math.hypot(*elementwise) > 1.4


@given(kinds, scales, st.floats(-20, 20))
def test_scalar_slope_matches_finite_difference(kind, scale, z):
    sigma = Saturation(kind, scale)
    x = z * scale
    h = 1e-6 * scale
    fd = (sigma.scalar(x + h) - sigma.scalar(x - h)) / (2 * h)
    assert math.isclose(sigma.scalar_slope(x), fd, rel_tol=1e-5, abs_tol=1e-9 / scale)


@given(kinds, scales, st.floats(-20, 20), st.floats(-20, 20), st.floats(-1, 1), st.floats(-1, 1))
def test_vector_jacobian_matches_finite_difference(kind, scale, zx, zy, dx, dy):
    sigma = Saturation(kind, scale)
    x, y = zx * scale, zy * scale
    h = 1e-6 * scale
    plus = sigma.vector(x + h * dx, y + h * dy)
    minus = sigma.vector(x - h * dx, y - h * dy)
    fd = ((plus[0] - minus[0]) / (2 * h), (plus[1] - minus[1]) / (2 * h))
    jx, jy = sigma.vector_jvp(x, y, dx, dy)
    assert math.isclose(jx, fd[0], abs_tol=1e-6 / scale)
    assert math.isclose(jy, fd[1], abs_tol=1e-6 / scale)


@given(scales, st.floats(-1e-5, 1e-5), st.floats(-1e-5, 1e-5))
def test_radial_jacobian_is_identity_over_scale_near_zero(scale, zx, zy):
    sigma = Saturation(SaturationKind.RADIAL, scale)
    jx, jy = sigma.vector_jvp(zx * scale, zy * scale, 1.0, 0.0)
    assert math.isclose(jx, 1.0 / scale, rel_tol=1e-8)
    assert abs(jy) < 1e-8 / scale


def test_scale_must_be_positive():
    with pytest.raises(ValueError, match="scale"):
        Saturation(SaturationKind.RADIAL, 0.0)
