"""Adjoint orbits and adjoint velocities (paper Sec. IV-A, Proposition 1 and eq. (13)).

A follower i holding the body-frame offset (x_bar, y_bar) from a vehicle j moving with
(v_j, omega_j) must fly the relative heading

    theta_bar = atan2(omega_j x_bar, v_j - omega_j y_bar)                  (9)

so that its adjoint orbit g_j g_bar_ji satisfies the non-holonomic constraint (12). Its
adjoint velocity (13) is then omega_j + theta_bar' and

    v_tilde = (v_j - omega_j y_bar) cos theta_bar + omega_j x_bar sin theta_bar
            = ||(v_j - omega_j y_bar, omega_j x_bar)|| > 0                  (Prop. 2, (14))
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from guidance.law.se2 import Pose, Real, atan2, compose, compose_parts


class SingularTaskError(ValueError):
    """The task puts the follower on the leader's turn centre: x_bar = 0, y_bar = v/omega.

    There atan2(0, 0) in (9) is undefined (remark after Proposition 2). ``follower`` names
    the follower whose task it is, once a caller that knows it has said so.
    """

    def __init__(self, message: str, follower: str | None = None) -> None:
        super().__init__(message)
        self.follower = follower


@dataclass(frozen=True)
class Offset:
    """A body-frame (FRD) offset of a follower from its parent: forward_m, right_m."""

    forward_m: float
    right_m: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.forward_m) and math.isfinite(self.right_m)):
            raise ValueError(f"offset must be finite, got ({self.forward_m}, {self.right_m})")


@dataclass(frozen=True)
class AdjointVelocity:
    """Velocity of an adjoint orbit, eq. (13) (its third, lateral component is zero by (9)).

    theta_bar_rad: relative heading (9). speed_mps: v_tilde. turn_rate_rps: omega_j +
    theta_bar'. theta_bar_rate_rps: theta_bar'. acceleration_mps2: v_tilde'.
    """

    theta_bar_rad: float
    speed_mps: float
    turn_rate_rps: float
    theta_bar_rate_rps: float
    acceleration_mps2: float


def _task_terms(speed_mps: float, turn_rate_rps: float, offset: Offset) -> tuple[float, float]:
    a = turn_rate_rps * offset.forward_m
    b = speed_mps - turn_rate_rps * offset.right_m
    return a, b


def is_singular(speed_mps: float, turn_rate_rps: float, offset: Offset, tolerance: float = 1e-9) -> bool:
    """True when (9) is atan2(0, 0): the follower's place is the centre of the parent's turn."""
    a, b = _task_terms(speed_mps, turn_rate_rps, offset)
    scale = max(abs(speed_mps), abs(turn_rate_rps) * math.hypot(offset.forward_m, offset.right_m), 1e-300)
    return math.hypot(a, b) <= tolerance * scale


def theta_bar(speed_mps: float, turn_rate_rps: float, offset: Offset) -> float:
    """Relative heading of Proposition 1, eq. (9); raises SingularTaskError at atan2(0, 0)."""
    if is_singular(speed_mps, turn_rate_rps, offset):
        raise SingularTaskError(
            f"offset ({offset.forward_m} m forward, {offset.right_m} m right) lies on the turn centre "
            f"of a parent flying {speed_mps} m/s at {turn_rate_rps} rad/s (x_bar = 0, y_bar = v/omega)"
        )
    return theta_bar_unchecked(speed_mps, turn_rate_rps, offset)


def theta_bar_unchecked(speed_mps: Real, turn_rate_rps: Real, offset: Offset) -> Real:
    """Eq. (9) for a float or over arrays (a parent's recorded motion), without the
    singularity check: atan2(0, 0) gives 0 here."""
    a = turn_rate_rps * offset.forward_m
    b = speed_mps - turn_rate_rps * offset.right_m
    return atan2(a, b)


def adjoint_velocity(
    speed_mps: float,
    turn_rate_rps: float,
    offset: Offset,
    acceleration_mps2: float = 0.0,
    turn_acceleration_rps2: float = 0.0,
) -> AdjointVelocity:
    """Adjoint velocity of eq. (13) for a parent moving with (v, omega, v', omega').

    theta_bar' and v_tilde' follow from differentiating a = omega x_bar and
    b = v - omega y_bar: theta_bar' = (b a' - a b') / (a^2 + b^2), v_tilde' = (a a' + b b') / v_tilde.
    """
    a, b = _task_terms(speed_mps, turn_rate_rps, offset)
    angle = theta_bar(speed_mps, turn_rate_rps, offset)
    r_sq = a * a + b * b
    r = math.sqrt(r_sq)
    a_dot = turn_acceleration_rps2 * offset.forward_m
    b_dot = acceleration_mps2 - turn_acceleration_rps2 * offset.right_m
    angle_rate = (b * a_dot - a * b_dot) / r_sq
    return AdjointVelocity(
        theta_bar_rad=angle,
        speed_mps=r,
        turn_rate_rps=turn_rate_rps + angle_rate,
        theta_bar_rate_rps=angle_rate,
        acceleration_mps2=(a * a_dot + b * b_dot) / r,
    )


def adjoint_velocity_vector(speed_mps: float, turn_rate_rps: float, offset: Offset) -> np.ndarray:
    """The printed vector (13), (omega, nu_x, nu_y), for a constant parent velocity.

    Its last component is the non-holonomic residual (12), zero when theta_bar obeys (9).
    """
    angle = theta_bar(speed_mps, turn_rate_rps, offset)
    b = speed_mps - turn_rate_rps * offset.right_m
    a = turn_rate_rps * offset.forward_m
    return np.array(
        [turn_rate_rps, b * math.cos(angle) + a * math.sin(angle), -b * math.sin(angle) + a * math.cos(angle)]
    )


def task_pose(speed_mps: float, turn_rate_rps: float, offset: Offset) -> Pose:
    """g_bar_ji of eq. (8): the offset with the relative heading theta_bar of (9)."""
    return Pose(theta_bar(speed_mps, turn_rate_rps, offset), offset.forward_m, offset.right_m)


def adjoint_orbit(parent: Pose, speed_mps: float, turn_rate_rps: float, offset: Offset) -> Pose:
    """The adjoint orbit g_tilde_i = g_j g_bar_ji of Proposition 1 (i) / eq. (19)."""
    return compose(parent, task_pose(speed_mps, turn_rate_rps, offset))


def adjoint_orbit_parts(
    heading_rad: Real, north_m: Real, east_m: Real, speed_mps: Real, turn_rate_rps: Real, offset: Offset
) -> tuple[Real, Real, Real]:
    """(heading, north, east) of the adjoint orbit g_j g_bar_ji, eqs. (9) and (19), of a parent
    given by its pose and (v, omega): floats, or arrays over a run (no singularity check)."""
    angle = theta_bar_unchecked(speed_mps, turn_rate_rps, offset)
    return compose_parts(heading_rad, north_m, east_m, angle, offset.forward_m, offset.right_m)
