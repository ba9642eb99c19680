"""SET_ATTITUDE_TARGET read as ArduPlane reads it.

``GCS_MAVLINK_Plane::handle_set_attitude_target`` (ArduPlane/GCS_MAVLink_Plane.cpp): the
message is acted on only in GUIDED; the type_mask is inverted (a set bit then means
"use"), and of the inverted mask

- roll is taken when bit 7 (attitude) or bit 0 (body roll rate) is set,
- pitch when bit 7 or bit 1 (body pitch rate) is set,
- yaw when bit 7 or bit 2 (body yaw rate) is set,
- throttle when bit 6 is set (thrust x 100 %).

The angles come from the quaternion's Euler angles (ArduPilot's ``Quaternion::get_euler_*``);
the body-rate values are never used. So ``type_mask`` 0xC6 (attitude, throttle, pitch and
yaw rate ignored) takes the roll alone. ArduPlane flies the roll and pitch for
GUIDED_TIMEOUT seconds after the last one (ArduPlane/mode_guided.cpp, ``ModeGuided::update``)
and stores the yaw without flying it. ArduPlane keeps the angles in whole centidegrees;
the bridge keeps them as given, so a slow unicycle's tiny banks survive.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from contract.wire import mavlink

_ROLL_BITS = 0b10000001
_PITCH_BITS = 0b10000010
_YAW_BITS = 0b10000100
_THROTTLE_BIT = 0b01000000


@dataclass(frozen=True)
class AttitudeTarget:
    """What ArduPlane takes from one SET_ATTITUDE_TARGET (None: not taken).

    roll_rad, pitch_rad, yaw_rad: Euler angles of the quaternion, rad; throttle_pct: thrust
    x 100, %. body_rates: some body-rate value is non-zero (never flown).
    """

    roll_rad: float | None
    pitch_rad: float | None
    yaw_rad: float | None
    throttle_pct: float | None
    body_rates: bool

    @property
    def empty(self) -> bool:
        """Nothing is taken."""
        return self.roll_rad is None and self.pitch_rad is None and self.yaw_rad is None and self.throttle_pct is None

    @property
    def finite(self) -> bool:
        """Every value taken is a finite number."""
        return all(v is None or math.isfinite(v) for v in (self.roll_rad, self.pitch_rad, self.yaw_rad,
                                                          self.throttle_pct))


def euler_from_quaternion(q: Sequence[float]) -> tuple[float, float, float]:
    """(roll, pitch, yaw), rad, of quaternion ``q`` = [w, x, y, z], as ArduPilot computes them
    (an unnormalised quaternion gives what ArduPilot gives too)."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    sin_pitch = 2.0 * (w * y - z * x)
    pitch = math.nan if math.isnan(sin_pitch) else math.asin(min(max(sin_pitch, -1.0), 1.0))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def read_attitude_target(message: mavlink.MAVLink_set_attitude_target_message) -> AttitudeTarget:
    """The angles and throttle ArduPlane takes from ``message`` (module docstring)."""
    used = (message.type_mask ^ 0xFF) & 0xFF
    attitude = used & 0b10000111
    roll = pitch = yaw = None
    if attitude:
        roll_rad, pitch_rad, yaw_rad = euler_from_quaternion(message.q)
        roll = roll_rad if attitude & _ROLL_BITS else None
        pitch = pitch_rad if attitude & _PITCH_BITS else None
        yaw = yaw_rad if attitude & _YAW_BITS else None
    throttle = message.thrust * 100.0 if used & _THROTTLE_BIT else None
    rates = (message.body_roll_rate, message.body_pitch_rate, message.body_yaw_rate)
    return AttitudeTarget(roll, pitch, yaw, throttle, body_rates=any(r != 0.0 for r in rates))
