"""The forward-motion tracker of Theorem 1 (paper Sec. III, eqs. (2)-(7)).

    u1 = -k1 sigma(p1 - p0) + v0 R0 e1                         (2)
    v1 = ||u1||                                                 (3)
    calR0 = [u1/||u1||, perp]                                   (4)
    varpi0 = (calR0^T calR0')^vee                               (5)
    omega1 = -k2 sigma((R01 - R01^T)^vee) + varpi0, R01 = calR0^T R1   (7)

In angles: calR0 = R(phi) with phi = atan2(u_y, u_x), (R01 - R01^T)^vee = 2 sin(theta1 - phi)
and varpi0 = phi' = (u_x u_y' - u_y u_x') / ||u||^2, with u' computed from the kinematics
(docs/paper.md §2), not by differencing phi.

In wind (docs/paper.md §8) the vehicle moves as p1' = v1 R1 e1 + w: it is a unicycle in an
air mass moving at w, its heading theta1 the air-relative track angle. The law then runs
over the ground: (2) gives the desired ground velocity, the target's own ground velocity
being v0 R0 e1 + d (d the velocity of the frame the target's unicycle moves in: w for an
aircraft, 0 for a ground-referenced virtual leader), and the command is the air velocity
u1 - w: v1 = ||u1 - w|| and calR0 along u1 - w. With w = d = 0 this is (2)-(7) exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from guidance.law.air_demand import air_demand
from guidance.law.saturation import Saturation, SaturationKind
from guidance.law.se2 import wrap_angle


@dataclass(frozen=True)
class TrackerGains:
    """Gains of Theorem 1.

    k1_mps: position gain k1, m/s (sigma is dimensionless, so k1 bounds the correction
    speed). k2_rps: heading gain k2, rad/s. position_saturation: sigma in (2), its scale
    in metres. heading_saturation: sigma in (7), dimensionless. hold_speed_mps: below
    this ||u1|| the tracker holds (remark after Theorem 1): it flies hold_speed_mps on the
    held intermediate attitude.
    """

    k1_mps: float
    k2_rps: float
    position_saturation: Saturation = field(default_factory=Saturation)
    heading_saturation: Saturation = field(default_factory=lambda: Saturation(SaturationKind.TANH, 1.0))
    hold_speed_mps: float = 1e-9

    def __post_init__(self) -> None:
        for name in ("k1_mps", "k2_rps", "hold_speed_mps"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"TrackerGains.{name} must be positive and finite, got {value!r}")


@dataclass(frozen=True)
class Target:
    """What is tracked: a pose moving as a unicycle.

    heading_rad, north_m, east_m: the target pose g0. speed_mps: v0 (> 0 by Assumption 1).
    turn_rate_rps: omega0. acceleration_mps2: v0', used in u1' (0 for constant speed).
    drift_ne_mps: d, the velocity of the frame the unicycle moves in, m/s (north, east):
    the wind for a target attached to an aircraft, 0 for one moving over the ground. The
    target's ground velocity is v0 R0 e1 + d.
    """

    heading_rad: float
    north_m: float
    east_m: float
    speed_mps: float
    turn_rate_rps: float
    acceleration_mps2: float = 0.0
    drift_ne_mps: tuple[float, float] = (0.0, 0.0)


@dataclass(frozen=True)
class TrackerOutput:
    """The command of Theorem 1 and the quantities behind it.

    airspeed_mps: v1 of (3). turn_rate_rps: omega1 of (7). intermediate_heading_rad: phi,
    the angle of calR0 (4). intermediate_rate_rps: varpi0 of (5). heading_error_rad:
    theta1 - phi wrapped. held: True when ||u1|| was below the hold speed and the
    previous intermediate attitude was held.
    """

    airspeed_mps: float
    turn_rate_rps: float
    intermediate_heading_rad: float
    intermediate_rate_rps: float
    heading_error_rad: float
    position_error_m: tuple[float, float]
    held: bool = False
    airspeed_rate_mps2: float = 0.0


def track(
    heading_rad: float,
    north_m: float,
    east_m: float,
    target: Target,
    gains: TrackerGains,
    velocity_ne_mps: tuple[float, float] | None = None,
    held_heading_rad: float | None = None,
    wind_ne_mps: tuple[float, float] = (0.0, 0.0),
) -> TrackerOutput:
    """Theorem 1: (v1, omega1) for a vehicle at pose (heading, north, east) tracking ``target``.

    heading_rad is the vehicle's air-relative track angle; wind_ne_mps the wind w it flies
    in, m/s (north, east); the output's airspeed and turn rate are air-relative.
    velocity_ne_mps: the vehicle's own ground velocity p1' for u1'. None uses the
    kinematics, p1' = v1 R1 e1 + w with the speed being commanded. held_heading_rad: the intermediate
    heading to hold if ||u1|| falls below gains.hold_speed_mps (the previous output's
    intermediate_heading_rad; None holds the vehicle's own heading).

    At a heading error of exactly pi, eq. (7) has an unstable equilibrium
    (tr(R01) = -2): the heading feedback is then taken as a saturated right turn so the
    vehicle leaves it.
    """
    k1 = gains.k1_mps
    sat = gains.position_saturation
    ex, ey = north_m - target.north_m, east_m - target.east_m  # p01 = p1 - p0
    sx, sy = sat.vector(ex, ey)
    c0, s0 = math.cos(target.heading_rad), math.sin(target.heading_rad)
    v0 = target.speed_mps
    wn, we = wind_ne_mps
    gx = v0 * c0 + target.drift_ne_mps[0]  # p0', the target's ground velocity
    gy = v0 * s0 + target.drift_ne_mps[1]
    ux = -k1 * sx + gx - wn  # the air velocity to fly: u1 - w
    uy = -k1 * sy + gy - we
    u_sq = ux * ux + uy * uy
    speed = math.sqrt(u_sq)

    if speed <= gains.hold_speed_mps:
        phi = heading_rad if held_heading_rad is None else held_heading_rad
        error = wrap_angle(heading_rad - phi)
        omega = -gains.k2_rps * gains.heading_saturation.scalar(2.0 * math.sin(error))
        return TrackerOutput(gains.hold_speed_mps, omega, phi, 0.0, error, (ex, ey), held=True)

    phi = math.atan2(uy, ux)
    if velocity_ne_mps is None:
        p1_dot = (speed * math.cos(heading_rad) + wn, speed * math.sin(heading_rad) + we)
    else:
        p1_dot = velocity_ne_mps
    # u1' = -k1 Dsigma(p01) (p1' - p0') + v0' R0 e1 + v0 omega0 R0 e2 (w and d constant)
    dsx, dsy = sat.vector_jvp(ex, ey, p1_dot[0] - gx, p1_dot[1] - gy)
    w0 = target.turn_rate_rps
    a0 = target.acceleration_mps2
    ux_dot = -k1 * dsx + a0 * c0 - v0 * w0 * s0
    uy_dot = -k1 * dsy + a0 * s0 + v0 * w0 * c0
    demand = air_demand((ux, uy), (ux_dot, uy_dot))
    varpi = demand.turn_rate_rps

    error = wrap_angle(heading_rad - phi)
    return TrackerOutput(speed, _heading_feedback_rps(gains, error) + varpi, phi, varpi, error, (ex, ey),
                         airspeed_rate_mps2=demand.airspeed_rate_mps2)


def _heading_feedback_rps(gains: TrackerGains, error_rad: float) -> float:
    """Theorem 1's heading feedback -k2 sigma(2 sin(theta1 - phi)), rad/s; at an error of
    exactly pi (an unstable equilibrium of eq. (7)) a saturated right turn, to leave it."""
    twice_sin = 2.0 * math.sin(error_rad)
    if abs(twice_sin) < 1e-12 and math.cos(error_rad) < 0.0:
        twice_sin = -2.0  # exactly opposite: leave the unstable equilibrium by a right turn
    return -gains.k2_rps * gains.heading_saturation.scalar(twice_sin)


def lyapunov(position_error_m: tuple[float, float], heading_error_rad: float) -> float:
    """V = 1/2 p01^T p01 + tr(I2 - R01) of the proof of Theorem 1, with tr(I - R(e)) = 2 - 2 cos e."""
    ex, ey = position_error_m
    return 0.5 * (ex * ex + ey * ey) + 2.0 - 2.0 * math.cos(heading_error_rad)
