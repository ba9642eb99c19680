"""The bridge's own navigation: the bank that GUIDED, LOITER and RTL fly about a point,
CIRCLE's constant bank, and GUIDED_CHANGE_HEADING's heading hold.

ArduPlane loiters with its L1 controller (``Plane::update_loiter``, ArduPlane/navigation.cpp;
``AP_L1_Control::update_loiter``). The bridge flies a simpler tracker of the same circle:
a vector field of desired courses about the centre (pointing at the centre from far
out, along the circle on it, ``lambda (pi/2 + atan((d - R) / R))`` from the bearing
centre-to-aircraft), a course loop with the time constant of L1's period (NAVL1_PERIOD,
17 s, over 2 pi) and the circle's feed-forward turn, turned into a bank by the
coordinated turn phi = atan(v omega / g) at the ground speed v (the path's lateral
acceleration, as L1 takes it). Its turn-rate command does not grow as the speed falls,
so it is as stable on a 0.06 m/s unicycle as on a c172p.

- Radius and direction: WP_LOITER_RAD (60 m, ArduPlane's LOITER_RADIUS_DEFAULT, when 1 m
  or less), negative for counter-clockwise (``Plane::update_loiter``); the circle is
  widened to v^2 / (g tan(NAVL1_LIM_BANK)) at the target airspeed when that is wider
  (``AP_L1_Control::loiter_radius``, which also scales with EAS2TAS; the bridge does not).
- CIRCLE: a third of the roll limit, to the right (``ModeCircle::update``,
  ArduPlane/mode_circle.cpp).
- Heading hold: GUIDED_P x heading error, within atan(a / g) for the command's lateral
  acceleration a and the roll limit (``ModeGuided::update``, ArduPlane/mode_guided.cpp).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from aircraft import VehicleState
from contract import GRAVITY_MPS2, coordinated_bank_rad
from guidance.law import wrap_angle

#: NAVL1_PERIOD's default, s: the course loop's time constant is this over 2 pi.
L1_PERIOD_S = 17.0
#: ArduPlane's LOITER_RADIUS_DEFAULT, m: the loiter radius when WP_LOITER_RAD is 1 m or less.
LOITER_RADIUS_DEFAULT_M = 60.0
#: Gain of the vector field's approach: desired course offset atan(k (d - R) / R).
APPROACH_GAIN = 1.0
_NEAR_CENTRE_M = 0.1
_SLOW_MPS = 0.1
_COURSE_TIME_CONSTANT_S = L1_PERIOD_S / (2.0 * math.pi)


@dataclass(frozen=True)
class NavOutput:
    """One navigation step: the bank to fly (before the roll limit), rad, and what
    NAV_CONTROLLER_OUTPUT reports. nav_bearing_rad: the desired course; target_bearing_rad:
    from the aircraft to the centre; distance_m: to the centre; xtrack_m: from the circle,
    outside positive."""

    bank_rad: float
    nav_bearing_rad: float
    target_bearing_rad: float
    distance_m: float
    xtrack_m: float


def course_rad(state: VehicleState) -> float:
    """The direction of the ground velocity (the heading when hardly moving), rad."""
    if math.hypot(state.velocity_north_mps, state.velocity_east_mps) < _SLOW_MPS:
        return state.heading_rad
    return math.atan2(state.velocity_east_mps, state.velocity_north_mps)


def loiter_radius_m(radius_m: float, airspeed_mps: float, limit_bank_rad: float) -> float:
    """``radius_m`` widened to the circle flown at ``airspeed_mps`` within ``limit_bank_rad``
    (no widening for a limit of 0)."""
    if limit_bank_rad <= 0.0 or limit_bank_rad >= math.pi / 2:
        return radius_m
    return max(radius_m, airspeed_mps * airspeed_mps / (GRAVITY_MPS2 * math.tan(limit_bank_rad)))


def loiter(state: VehicleState, centre_ne_m: tuple[float, float], radius_m: float, direction: int) -> NavOutput:
    """The bank that brings the aircraft onto, and keeps it on, the circle of ``radius_m``
    about ``centre_ne_m``; ``direction`` +1 clockwise (right turns), -1 counter-clockwise."""
    dn = state.north_m - centre_ne_m[0]
    de = state.east_m - centre_ne_m[1]
    distance_m = math.hypot(dn, de)
    course = course_rad(state)
    # bearing from the centre to the aircraft; on the centre, any: take the course
    outward = course if distance_m < _NEAR_CENTRE_M else math.atan2(de, dn)
    error_m = distance_m - radius_m
    desired = wrap_angle(outward + direction * (math.pi / 2 + math.atan(APPROACH_GAIN * error_m / radius_m)))
    speed = math.hypot(state.velocity_north_mps, state.velocity_east_mps)
    feed_forward = direction * speed * radius_m / max(distance_m, radius_m / 2) ** 2
    turn_rps = feed_forward + wrap_angle(desired - course) / _COURSE_TIME_CONSTANT_S
    # the course turns at the ground path's lateral acceleration v_g omega, as L1 reckons it
    bank = coordinated_bank_rad(max(speed, state.airspeed_mps if speed < _SLOW_MPS else 0.0), turn_rps)
    return NavOutput(bank, desired, wrap_angle(outward + math.pi), distance_m, error_m)


def heading_hold(
    state: VehicleState, heading_rad: float, over_ground: bool, gain_cd_per_rad: float, bank_limit_rad: float
) -> float:
    """The bank, rad, that turns the nose (or, ``over_ground``, the course) to ``heading_rad``."""
    actual = course_rad(state) if over_ground else state.heading_rad
    bank = math.radians(gain_cd_per_rad * wrap_angle(heading_rad - actual) / 100.0)
    return min(max(bank, -bank_limit_rad), bank_limit_rad)


def circle_bank_rad(roll_limit_rad: float) -> float:
    """CIRCLE's bank: a third of the roll limit, to the right."""
    return roll_limit_rad / 3.0
