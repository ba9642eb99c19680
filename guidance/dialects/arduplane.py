"""ArduPlane's output dialect: what a real ArduPlane in GUIDED accepts, and nothing else.

Facts from ArduPlane's source (ArduPilot/ardupilot, ArduPlane 4.5/4.6):

- Modes (ArduPlane/mode.h): GUIDED is custom_mode 15; external attitude, speed and
  altitude commands are taken in GUIDED only (GCS_MAVLink_Plane.cpp).
- Mode changes (libraries/GCS_MAVLink/GCS_Common.cpp, ``_set_mode_common``):
  MAV_CMD_DO_SET_MODE with param1 = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and param2 = the
  custom mode, answered ACCEPTED or FAILED; the SET_MODE message does the same but current
  firmware sends no COMMAND_ACK for it, so the HEARTBEAT's custom_mode is the proof.
- SET_ATTITUDE_TARGET (``GCS_MAVLINK_Plane::handle_set_attitude_target``): the type_mask
  is inverted and masked with 0b10000111 (attitude plus the three rate bits); the roll is
  taken when that has bit 0 or bit 7 set, the pitch for bit 1 or 7, the yaw for bit 2 or
  7, the throttle when the inverted mask has bit 6. So "ignore attitude, pitch rate, yaw
  rate and throttle" (0xC6) is roll only, read from the quaternion's Euler roll, held for
  3 s (ArduPlane/mode_guided.cpp) and limited to the roll limit there. Body rates are
  never flown.
- MAV_CMD_GUIDED_CHANGE_SPEED (``handle_command_int_guided_slew_commands``, COMMAND_INT):
  FAILED outside GUIDED, DENIED unless param1 = SPEED_TYPE_AIRSPEED; param2 = airspeed,
  m/s, FAILED outside [AIRSPEED_MIN, AIRSPEED_MAX] (``ModeGuided::handle_change_airspeed``);
  param3 = acceleration, 0 for at once: the target then slews toward param2 at it every
  loop (ArduPlane/ArduPlane.cpp ``calc_airspeed_errors``), and the same param2 again is
  ignored, its acceleration too (``ModeGuided::handle_change_airspeed``).
- MAV_CMD_GUIDED_CHANGE_ALTITUDE: FAILED outside GUIDED, DENIED for z = 0 or -1 and for a
  frame with no altitude meaning; z = altitude, m, in the command's frame; param3 = climb
  rate, 0 for as fast as it may.
- The EKF origin: MAV_CMD_REQUEST_MESSAGE with param1 = 49 (``handle_command_request_message``)
  sends GPS_GLOBAL_ORIGIN, which is in no stream group (``MSG_ORIGIN``); ArduPilot also sends
  it when home is set (``AP_AHRS::set_home``) and with MAV_CMD_GET_HOME_POSITION.
- Streams: MAV_CMD_SET_MESSAGE_INTERVAL (param1 = message id, param2 = interval, us;
  param3 must be 0), and REQUEST_DATA_STREAM by stream group for older firmware.
- Parameters (ArduPlane/Parameters.cpp, 4.5 names): ROLL_LIMIT_DEG (deg), AIRSPEED_MIN and
  AIRSPEED_MAX (m/s); before 4.5 LIM_ROLL_CD (centidegrees), ARSPD_FBW_MIN, ARSPD_FBW_MAX.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from contract.wire import ROLL_ONLY_TYPE_MASK, Mode, framer, mavlink, pack
from contract.wire import mode_name as arduplane_mode_name
from guidance.dialects.seam import Packet, ParameterQuery, Setpoint, Target

#: The stream group each message the guidance reads belongs to, for REQUEST_DATA_STREAM.
STREAM_GROUP = {
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: mavlink.MAV_DATA_STREAM_POSITION,
    mavlink.MAVLINK_MSG_ID_ATTITUDE: mavlink.MAV_DATA_STREAM_EXTRA1,
    mavlink.MAVLINK_MSG_ID_VFR_HUD: mavlink.MAV_DATA_STREAM_EXTRA2,
}
_FIXED_WING_TYPES = frozenset(
    k for k, e in mavlink.enums["MAV_TYPE"].items() if e.name == "MAV_TYPE_FIXED_WING" or "VTOL" in e.name
)
_COMMAND_INT = framer("COMMAND_INT")
_COMMAND_LONG = framer("COMMAND_LONG")
_SET_MODE = framer("SET_MODE")
_REQUEST_DATA_STREAM = framer("REQUEST_DATA_STREAM")


def roll_quaternion(bank_rad: float) -> list[float]:
    """[w, x, y, z] of a rotation by ``bank_rad`` about the body x axis (right wing down positive)."""
    half = 0.5 * bank_rad
    return [math.cos(half), math.sin(half), 0.0, 0.0]


class ArduPlane:
    """The :class:`~guidance.dialects.seam.OutputDialect` of ArduPlane."""

    name = "ArduPlane"
    commanded_mode = "GUIDED"
    airspeed_command = mavlink.MAV_CMD_GUIDED_CHANGE_SPEED
    altitude_command = mavlink.MAV_CMD_GUIDED_CHANGE_ALTITUDE
    parameters: tuple[ParameterQuery, ...] = (
        ParameterQuery("roll_limit_rad", (("ROLL_LIMIT_DEG", math.pi / 180.0), ("LIM_ROLL_CD", math.pi / 18000.0))),
        ParameterQuery("airspeed_min_mps", (("AIRSPEED_MIN", 1.0), ("ARSPD_FBW_MIN", 1.0))),
        ParameterQuery("airspeed_max_mps", (("AIRSPEED_MAX", 1.0), ("ARSPD_FBW_MAX", 1.0))),
    )

    def refuses(self, heartbeat: Any) -> str | None:
        if heartbeat.type in _FIXED_WING_TYPES:
            return None
        types = mavlink.enums["MAV_TYPE"]
        kind = types[heartbeat.type].name if heartbeat.type in types else str(heartbeat.type)
        return f"it reports {kind}, not a fixed-wing aircraft"

    def is_commandable(self, custom_mode: int) -> bool:
        return custom_mode == Mode.GUIDED

    def mode_name(self, custom_mode: int) -> str:
        name = arduplane_mode_name(custom_mode)
        return f"mode {custom_mode}" if name == str(custom_mode) else name

    def mode_number(self, name: str) -> int:
        try:
            return int(Mode[name])
        except KeyError:
            raise ValueError(f"ArduPlane has no mode called {name!r}") from None

    def set_mode(self, mav: mavlink.MAVLink, target: Target, custom_mode: int, attempt: int) -> list[Packet]:
        data = _COMMAND_LONG.frame(
            mav, target.system, target.component, mavlink.MAV_CMD_DO_SET_MODE, min(attempt, 255),
            mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode, 0, 0, 0, 0, 0,
        )
        return [Packet(data, mavlink.MAV_CMD_DO_SET_MODE)]

    def set_mode_fallback(self, mav: mavlink.MAVLink, target: Target, custom_mode: int) -> list[Packet]:
        return [Packet(_SET_MODE.frame(mav, target.system, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode))]

    def engage(self, mav: mavlink.MAVLink, target: Target, attempt: int) -> list[Packet]:
        return self.set_mode(mav, target, Mode.GUIDED, attempt)

    def engage_fallback(self, mav: mavlink.MAVLink, target: Target) -> list[Packet]:
        return self.set_mode_fallback(mav, target, Mode.GUIDED)

    def request_streams(self, mav: mavlink.MAVLink, target: Target, rates_hz: Mapping[int, float]) -> list[Packet]:
        return [
            Packet(
                _COMMAND_LONG.frame(
                    mav, target.system, target.component, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                    msg_id, round(1e6 / rate_hz), 0, 0, 0, 0, 0,
                ),
                mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
            )
            for msg_id, rate_hz in rates_hz.items()
        ]

    def request_streams_fallback(
        self, mav: mavlink.MAVLink, target: Target, rates_hz: Mapping[int, float]
    ) -> list[Packet]:
        groups: dict[int, float] = {}
        for msg_id, rate_hz in rates_hz.items():
            group = STREAM_GROUP[msg_id]
            groups[group] = max(groups.get(group, 0.0), rate_hz)
        return [
            Packet(_REQUEST_DATA_STREAM.frame(mav, target.system, target.component, group, max(1, math.ceil(rate)), 1))
            for group, rate in groups.items()
        ]

    def read_parameter(self, mav: mavlink.MAVLink, target: Target, name: str) -> Packet:
        message = mavlink.MAVLink_param_request_read_message(target.system, target.component, name.encode(), -1)
        return Packet(pack(mav, message))

    def request_origin(self, mav: mavlink.MAVLink, target: Target) -> list[Packet]:
        data = _COMMAND_LONG.frame(
            mav, target.system, target.component, mavlink.MAV_CMD_REQUEST_MESSAGE, 0,
            mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN, 0, 0, 0, 0, 0, 0,
        )
        return [Packet(data, mavlink.MAV_CMD_REQUEST_MESSAGE)]

    def sendable_altitude(self, altitude_m: float) -> bool:
        # ArduPlane refuses z = 0 and z = -1 (its "unset" value), compared as float32
        z = float(np.float32(altitude_m))
        return math.isfinite(z) and z not in (0.0, -1.0)

    def tick(self, mav: mavlink.MAVLink, target: Target, time_boot_ms: int, setpoint: Setpoint) -> list[Packet]:
        attitude = mavlink.MAVLink_set_attitude_target_message(
            time_boot_ms & 0xFFFFFFFF, target.system, target.component, ROLL_ONLY_TYPE_MASK,
            roll_quaternion(setpoint.bank_rad), 0.0, 0.0, 0.0, 0.0,
        )
        packets = [Packet(pack(mav, attitude))]
        if setpoint.airspeed_mps is not None:
            packets.append(Packet(
                _COMMAND_INT.frame(
                    mav, target.system, target.component, mavlink.MAV_FRAME_GLOBAL,
                    mavlink.MAV_CMD_GUIDED_CHANGE_SPEED, 0, 0,
                    mavlink.SPEED_TYPE_AIRSPEED, setpoint.airspeed_mps, setpoint.airspeed_accel_mps2, 0, 0, 0, 0,
                ),
                mavlink.MAV_CMD_GUIDED_CHANGE_SPEED,
            ))
        if setpoint.altitude_m is not None:
            packets.append(Packet(
                _COMMAND_INT.frame(
                    mav, target.system, target.component, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                    mavlink.MAV_CMD_GUIDED_CHANGE_ALTITUDE, 0, 0, 0, 0, 0, 0, 0, 0, setpoint.altitude_m,
                ),
                mavlink.MAV_CMD_GUIDED_CHANGE_ALTITUDE,
            ))
        return packets
