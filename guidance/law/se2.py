"""SE(2) and SO(2) helpers (paper Sec. II-A), as functions on floats and small arrays.

An element is g = (theta, x, y): heading theta and position p = (x, y), with
R(theta) e1 = (cos theta, sin theta). In this project x is north, y is east and theta
is the heading from north toward east, so the paper's formulas hold unchanged. The
homogeneous matrix of g is [[R, p], [0, 1]]; an algebra element xi = (omega, nu_x, nu_y)
has hat(xi) = [[hat(omega), nu], [0, 0]].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TypeVar, overload

import numpy as np
import numpy.typing as npt

TWO_PI = 2.0 * math.pi

FloatArray = npt.NDArray[np.float64]
#: A float, or an array of them: the geometry below is written once for both, so a
#: summary over a whole run computes exactly what guidance computes at each tick.
Real = TypeVar("Real", float, FloatArray)


@overload
def cos_sin(angle_rad: float) -> tuple[float, float]: ...
@overload
def cos_sin(angle_rad: FloatArray) -> tuple[FloatArray, FloatArray]: ...
def cos_sin(angle_rad: float | FloatArray) -> tuple[float, float] | tuple[FloatArray, FloatArray]:
    """(cos, sin) of an angle or of each angle of an array: :mod:`math` for a float (fast on
    the guidance hot path), numpy's ufuncs for an array."""
    if isinstance(angle_rad, np.ndarray):
        return np.cos(angle_rad), np.sin(angle_rad)
    return math.cos(angle_rad), math.sin(angle_rad)


@overload
def atan2(y: float, x: float) -> float: ...
@overload
def atan2(y: FloatArray, x: FloatArray) -> FloatArray: ...
def atan2(y: float | FloatArray, x: float | FloatArray) -> float | FloatArray:
    """atan2 of floats (:mod:`math`) or element by element of arrays (numpy)."""
    if isinstance(y, np.ndarray) or isinstance(x, np.ndarray):
        return np.arctan2(y, x)
    return math.atan2(y, x)


def wrap_angle(angle_rad: Real) -> Real:
    """Wrap an angle (or each angle of an array) to (-pi, pi]."""
    if isinstance(angle_rad, np.ndarray):
        wrapped = np.remainder(angle_rad + math.pi, TWO_PI) - math.pi  # in [-pi, pi)
        return np.where(wrapped == -math.pi, math.pi, wrapped)
    wrapped_rad = math.remainder(angle_rad, TWO_PI)  # in [-pi, pi]
    return math.pi if wrapped_rad == -math.pi else wrapped_rad


def rotation(theta_rad: float) -> np.ndarray:
    """R(theta) in SO(2), the rotation from the body frame to the inertial frame."""
    c, s = math.cos(theta_rad), math.sin(theta_rad)
    return np.array([[c, -s], [s, c]])


def so2_hat(omega: float) -> np.ndarray:
    """hat: R -> so(2), omega -> [[0, -omega], [omega, 0]]."""
    return np.array([[0.0, -omega], [omega, 0.0]])


def so2_vee(matrix: np.ndarray) -> float:
    """vee: so(2) -> R, the inverse of :func:`so2_hat` (reads the (2,1) entry).

    For a rotation R(a), (R - R^T)^vee = 2 sin(a), the quantity in eq. (7).
    """
    return float(matrix[1, 0])


def se2_hat(xi: np.ndarray) -> np.ndarray:
    """hat: R^3 -> se(2), (omega, nu_x, nu_y) -> [[hat(omega), nu], [0, 0]] (Sec. II-A)."""
    omega, nu_x, nu_y = xi
    return np.array([[0.0, -omega, nu_x], [omega, 0.0, nu_y], [0.0, 0.0, 0.0]])


def se2_vee(matrix: np.ndarray) -> np.ndarray:
    """vee: se(2) -> R^3, the inverse of :func:`se2_hat`."""
    return np.array([matrix[1, 0], matrix[0, 2], matrix[1, 2]])


@dataclass(frozen=True)
class Pose:
    """An element of SE(2): heading theta_rad and position (x_m, y_m) = (north, east)."""

    theta_rad: float
    x_m: float
    y_m: float

    @property
    def position(self) -> np.ndarray:
        """p = (x, y), m."""
        return np.array([self.x_m, self.y_m])

    def matrix(self) -> np.ndarray:
        """The homogeneous 3x3 matrix [[R, p], [0, 1]]."""
        c, s = math.cos(self.theta_rad), math.sin(self.theta_rad)
        return np.array([[c, -s, self.x_m], [s, c, self.y_m], [0.0, 0.0, 1.0]])

    @staticmethod
    def from_matrix(matrix: np.ndarray) -> Pose:
        """The pose of a homogeneous SE(2) matrix."""
        return Pose(math.atan2(matrix[1, 0], matrix[0, 0]), float(matrix[0, 2]), float(matrix[1, 2]))

    def compose(self, other: Pose) -> Pose:
        """The group product ``self other`` (see :func:`compose`)."""
        return compose(self, other)

    def inverse(self) -> Pose:
        """The group inverse (see :func:`inverse`)."""
        return inverse(self)

    def relative(self, other: Pose) -> Pose:
        """``other`` seen from this pose, self^-1 other (see :func:`relative`)."""
        return relative(self, other)


IDENTITY = Pose(0.0, 0.0, 0.0)


def compose_parts(
    theta_a: Real, x_a: Real, y_a: Real, theta_b: Real, x_b: float, y_b: float
) -> tuple[Real, Real, Real]:
    """The group product a b of poses given by their parts, floats or arrays:
    (wrap(theta_a + theta_b), p_a + R(theta_a) p_b)."""
    c, s = cos_sin(theta_a)
    return wrap_angle(theta_a + theta_b), x_a + c * x_b - s * y_b, y_a + s * x_b + c * y_b


def compose(a: Pose, b: Pose) -> Pose:
    """The group product a b: (theta_a + theta_b, p_a + R(theta_a) p_b)."""
    return Pose(*compose_parts(a.theta_rad, a.x_m, a.y_m, b.theta_rad, b.x_m, b.y_m))


def inverse(g: Pose) -> Pose:
    """g^-1 = (-theta, -R(theta)^T p)."""
    c, s = math.cos(g.theta_rad), math.sin(g.theta_rad)
    return Pose(wrap_angle(-g.theta_rad), -(c * g.x_m + s * g.y_m), -(-s * g.x_m + c * g.y_m))


def relative_parts(
    theta_j: Real, x_j: Real, y_j: Real, theta_i: Real, x_i: Real, y_i: Real
) -> tuple[Real, Real, Real]:
    """g_j^-1 g_i of poses given by their parts, floats or arrays (see :func:`relative`)."""
    c, s = cos_sin(theta_j)
    dx, dy = x_i - x_j, y_i - y_j
    return wrap_angle(theta_i - theta_j), c * dx + s * dy, -s * dx + c * dy


def relative(g_j: Pose, g_i: Pose) -> Pose:
    """The relative configuration g_ji = g_j^-1 g_i (Sec. IV-A).

    Its position is p_ji^j = R_j^T (p_i - p_j), vehicle i seen in j's body frame, and
    its angle is theta_i - theta_j.
    """
    return Pose(*relative_parts(g_j.theta_rad, g_j.x_m, g_j.y_m, g_i.theta_rad, g_i.x_m, g_i.y_m))


def adjoint_matrix(g: Pose) -> np.ndarray:
    """The 3x3 matrix of Ad_g on xi = (omega, nu_x, nu_y): (Ad_g xi)^ = g hat(xi) g^-1.

    Ad_g = [[1, 0], [J p, R]] with J = [[0, 1], [-1, 0]] acting on p = (x, y).
    """
    c, s = math.cos(g.theta_rad), math.sin(g.theta_rad)
    return np.array([[1.0, 0.0, 0.0], [g.y_m, c, -s], [-g.x_m, s, c]])


def adjoint(g: Pose, xi: np.ndarray) -> np.ndarray:
    """Ad_g xi for a body velocity xi = (omega, nu_x, nu_y) (Sec. II-A)."""
    product: FloatArray = adjoint_matrix(g) @ np.asarray(xi, dtype=float)
    return product


def unicycle_displacement(
    heading_rad: float, airspeed_mps: float, turn_rate_rps: float, duration_s: float
) -> tuple[float, float]:
    """Exact (x, y) displacement of the unicycle, eq. (1), over ``duration_s`` at constant (v, omega).

    The path is a circular arc; its chord has length v * 2 sin(omega t / 2) / omega and
    points along the mid-arc heading, which stays well conditioned as omega -> 0.
    """
    half_turn = 0.5 * turn_rate_rps * duration_s
    if abs(half_turn) < 1e-8:
        chord_m = airspeed_mps * duration_s * (1.0 - half_turn * half_turn / 6.0)
    else:
        chord_m = airspeed_mps * duration_s * math.sin(half_turn) / half_turn
    mid_heading = heading_rad + half_turn
    return chord_m * math.cos(mid_heading), chord_m * math.sin(mid_heading)
