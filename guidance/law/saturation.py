"""Saturation functions sigma for the tracking laws (paper Sec. II-A, eqs. (2) and (7)).

The paper asks for |sigma(x)| < 1, sigma(0) = 0 and x sigma(x) > 0, and names tanh(x)
and x / sqrt(1 + x^2). Applied element-wise to a 2-vector these only give
||sigma(p)|| < sqrt(2), which breaks the remark after Theorem 1 (v1 >= v0 - k1). The
radial saturation tanh(||p|| / L) p / ||p|| keeps ||sigma(p)|| < 1 exactly.

Every saturation has a length scale L (metres for positions; 1 for the dimensionless
heading term) so that aircraft-sized errors are not saturated at a few metres. The
functions work on plain floats because the tracker runs hundreds of times per
simulated second; each returns values and the Jacobian-vector product the tracker
needs for the analytic rate of its intermediate attitude.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum


class SaturationKind(str, Enum):
    """Which sigma: the paper's element-wise examples or the radial one (docs/paper.md §3)."""

    TANH = "tanh"
    ALGEBRAIC = "algebraic"
    RADIAL = "radial"


def _scalar_value(kind: SaturationKind, z: float) -> float:
    if kind is SaturationKind.ALGEBRAIC:
        return z / math.sqrt(1.0 + z * z)
    return math.tanh(z)


def _scalar_slope(kind: SaturationKind, z: float) -> float:
    if kind is SaturationKind.ALGEBRAIC:
        return math.pow(1.0 + z * z, -1.5)  # float ** float is typed Any; the same libm pow
    t = math.tanh(z)
    return 1.0 - t * t


@dataclass(frozen=True)
class Saturation:
    """sigma(x) = s(x / L) with s one of :class:`SaturationKind`.

    kind: TANH or ALGEBRAIC act element-wise; RADIAL acts on the vector norm (for a
    scalar, RADIAL is the same as TANH). scale: the length L in the argument's unit.
    """

    kind: SaturationKind = SaturationKind.RADIAL
    scale: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", SaturationKind(self.kind))
        if not (math.isfinite(self.scale) and self.scale > 0):
            raise ValueError(f"saturation scale must be a positive length, got {self.scale!r}")

    @property
    def norm_bound(self) -> float:
        """sup ||sigma(p)|| for a 2-vector p: 1 for RADIAL, sqrt(2) element-wise."""
        return 1.0 if self.kind is SaturationKind.RADIAL else math.sqrt(2.0)

    def scalar(self, x: float) -> float:
        """sigma(x) for a scalar."""
        return _scalar_value(self.kind, x / self.scale)

    def scalar_slope(self, x: float) -> float:
        """d sigma / dx for a scalar."""
        return _scalar_slope(self.kind, x / self.scale) / self.scale

    def vector(self, x: float, y: float) -> tuple[float, float]:
        """sigma(p) for p = (x, y)."""
        L = self.scale
        if self.kind is not SaturationKind.RADIAL:
            return _scalar_value(self.kind, x / L), _scalar_value(self.kind, y / L)
        r = math.hypot(x, y)
        return x * _radial_gain(r, L), y * _radial_gain(r, L)

    def vector_jvp(self, x: float, y: float, dx: float, dy: float) -> tuple[float, float]:
        """The Jacobian of sigma at p = (x, y) applied to (dx, dy): the rate of sigma(p(t))."""
        L = self.scale
        if self.kind is not SaturationKind.RADIAL:
            return (
                _scalar_slope(self.kind, x / L) / L * dx,
                _scalar_slope(self.kind, y / L) / L * dy,
            )
        # sigma = f(r) p with f = tanh(r/L)/r, so J = f I + (f'(r)/r) p p^T.
        r = math.hypot(x, y)
        f = _radial_gain(r, L)
        g = _radial_gain_slope_over_r(r, L)
        p_dot_d = x * dx + y * dy
        return f * dx + g * x * p_dot_d, f * dy + g * y * p_dot_d


def _radial_gain(r: float, L: float) -> float:
    """tanh(r/L)/r, finite at r = 0 (limit 1/L)."""
    z = r / L
    if z < 1e-4:
        return (1.0 - z * z / 3.0) / L
    return math.tanh(z) / r


def _radial_gain_slope_over_r(r: float, L: float) -> float:
    """(d/dr)(tanh(r/L)/r) / r, finite at r = 0 (limit -2/(3 L^3))."""
    z = r / L
    if z < 1e-3:
        return (-2.0 / 3.0 + 8.0 * z * z / 15.0) / L**3
    t = math.tanh(z)
    return ((1.0 - t * t) / L / r - t / (r * r)) / r
