"""What a wanted air velocity asks of an aircraft: its airspeed, the airspeed's rate and the
air-relative turn rate.

The tracker (3)-(5) asks for the air velocity a = u - w (docs/paper.md §8). An aircraft
flies it as an airspeed v = ||a|| and a turn of its air-relative track at the rate of
a's direction, varpi = (a_x a'_y - a_y a'_x) / ||a||^2 (eq. (5)); the airspeed changes at
v' = (a . a') / ||a||. Behind a target that turns over the ground in a steady wind, a
swings by the wind around each lap, and so do all three: an inner loop given only v and
varpi is left to catch up with v', which is why the rate goes out with them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class AirDemand:
    """airspeed_mps: ||a||; airspeed_rate_mps2: its rate; turn_rate_rps: the rate of a's
    direction (right positive)."""

    airspeed_mps: float
    airspeed_rate_mps2: float
    turn_rate_rps: float


def air_demand(air_ne_mps: tuple[float, float], air_rate_ne_mps2: tuple[float, float]) -> AirDemand:
    """The demand of the air velocity ``air_ne_mps`` (m/s, north, east) changing at
    ``air_rate_ne_mps2`` (m/s^2): v = ||a||, v' = a . a' / ||a|| and eq. (5)'s
    varpi = (a x a') / ||a||^2. Raises ValueError for a zero air velocity (no direction)."""
    ax, ay = air_ne_mps
    dx, dy = air_rate_ne_mps2
    speed_sq = ax * ax + ay * ay
    if not speed_sq > 0.0:
        raise ValueError(f"a zero air velocity has no direction to turn: {air_ne_mps!r}")
    speed = math.sqrt(speed_sq)
    return AirDemand(speed, (ax * dx + ay * dy) / speed, (ax * dy - ay * dx) / speed_sq)


def ground_circle_demand(
    ground_speed_mps: float, turn_rate_rps: float, course_rad: float, wind_ne_mps: tuple[float, float]
) -> AirDemand:
    """The demand of flying a circle fixed to the ground (ground speed V, turning at Omega,
    on course chi) through a steady wind w: a = V (cos chi, sin chi) - w and
    a' = V Omega (-sin chi, cos chi), so in closed form

        v = sqrt(V^2 - 2 V w_chi + ||w||^2),   w_chi = w_n cos chi + w_e sin chi,
        v' = V Omega (w_n sin chi - w_e cos chi) / v,
        varpi = V Omega (V - w_chi) / v^2.

    ``wind_ne_mps`` m/s (north, east); angles rad, rates rad/s."""
    c, s = math.cos(course_rad), math.sin(course_rad)
    wn, we = wind_ne_mps
    along = wn * c + we * s  # w . e_chi
    speed_sq = ground_speed_mps * ground_speed_mps - 2.0 * ground_speed_mps * along + wn * wn + we * we
    speed = math.sqrt(speed_sq)
    v_omega = ground_speed_mps * turn_rate_rps
    return AirDemand(speed, v_omega * (wn * s - we * c) / speed, v_omega * (ground_speed_mps - along) / speed_sq)
