"""SET_POSITION_TARGET_LOCAL_NED and SET_POSITION_TARGET_GLOBAL_INT as ArduPlane reads them:
in GUIDED only, and only their altitude; and MAVLink altitude frames as ArduPilot maps them.

- ``GCS_MAVLINK_Plane::handle_set_position_target_local_ned`` (ArduPlane/GCS_MAVLink_Plane.cpp):
  only MAV_FRAME_LOCAL_OFFSET_NED, whatever the type_mask; the target altitude moves by
  -z, and ArduPlane says "Change alt to ..." (m above home).
- ``GCS_MAVLINK_Plane::handle_set_position_target_global_int``: a frame with no altitude
  frame is refused with "Invalid coord frame in SET_POSITION_TARGET_GLOBAL_INT"; unless the
  type_mask ignores z, the target altitude becomes ``alt`` in that frame
  (``handle_change_alt_request``). Latitude, longitude, velocities, accelerations and yaw
  are never used.
- Altitude frames (``mavlink_coordinate_frame_to_location_alt_frame``): GLOBAL and GLOBAL_INT
  above sea level, GLOBAL_RELATIVE_ALT(_INT) above home, GLOBAL_TERRAIN_ALT(_INT) above the
  terrain, which is flat at home's altitude here. ArduPlane keeps altitudes in whole
  centimetres, truncated; so does the bridge.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from contract.wire import Mode, mavlink
from sitl.records import Ignored

if TYPE_CHECKING:
    from sitl.arduplane.autopilot import Autopilot

_ABOVE_SEA = frozenset({mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_INT})
_ABOVE_HOME = frozenset({
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT, mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
})
#: type_mask bits of everything but the position's z.
_NOT_Z = 0x0FFB
_Z_IGNORE = mavlink.POSITION_TARGET_TYPEMASK_Z_IGNORE


def centimetres(altitude_m: float) -> float:
    """``altitude_m`` truncated to whole centimetres, as ArduPilot's Location stores it."""
    return math.trunc(altitude_m * 100.0) / 100.0


def altitude_above_home_m(altitude_m: float, frame: int, home_alt_m: float) -> float | None:
    """``altitude_m`` in MAVLink ``frame`` as m above home; None for a frame with no altitude frame."""
    if frame in _ABOVE_SEA:
        return centimetres(altitude_m) - home_alt_m
    if frame in _ABOVE_HOME:
        return centimetres(altitude_m)
    return None


def local_target(autopilot: Autopilot, message: mavlink.MAVLink_message) -> tuple[list[Ignored], str | None]:
    """SET_POSITION_TARGET_LOCAL_NED: what was ignored, and the STATUSTEXT to send (None: none)."""
    if autopilot.mode is not Mode.GUIDED:
        return [Ignored.NOT_GUIDED], None
    if message.coordinate_frame != mavlink.MAV_FRAME_LOCAL_OFFSET_NED:
        return [Ignored.LOCAL_FRAME], None
    if not math.isfinite(message.z):
        return [Ignored.NON_FINITE], None
    targets = autopilot.targets
    targets.altitude_m = centimetres(targets.altitude_m - message.z)
    ignored = [Ignored.NOT_ALTITUDE] if (~message.type_mask) & _NOT_Z else []
    return ignored, f"Change alt to {targets.altitude_m:.1f}"


def global_target(
    autopilot: Autopilot, message: mavlink.MAVLink_message, home_alt_m: float
) -> tuple[list[Ignored], str | None]:
    """SET_POSITION_TARGET_GLOBAL_INT: what was ignored, and the STATUSTEXT to send (None: none)."""
    if autopilot.mode is not Mode.GUIDED:
        return [Ignored.NOT_GUIDED], None
    if altitude_above_home_m(0.0, message.coordinate_frame, home_alt_m) is None:
        return [Ignored.GLOBAL_FRAME], "Invalid coord frame in SET_POSITION_TARGET_GLOBAL_INT"
    ignored = [Ignored.NOT_ALTITUDE] if (~message.type_mask) & _NOT_Z else []
    if message.type_mask & _Z_IGNORE:
        return ignored, None
    if not math.isfinite(message.alt):
        return [*ignored, Ignored.NON_FINITE], None
    altitude_m = altitude_above_home_m(message.alt, message.coordinate_frame, home_alt_m)
    assert altitude_m is not None
    autopilot.targets.altitude_m = altitude_m
    return ignored, None
