"""COMMAND_INT, COMMAND_LONG and SET_MODE, answered as ArduPlane answers them.

Every handler returns an :class:`Answer`: the COMMAND_ACK result and what else follows.
Sources (ArduPlane/GCS_MAVLink_Plane.cpp unless said; GCS_Common.cpp is
libraries/GCS_MAVLink/GCS_Common.cpp):

- COMMAND_LONG becomes COMMAND_INT (``GCS_MAVLINK::try_command_long_as_command_int``,
  ``convert_COMMAND_LONG_to_COMMAND_INT``, GCS_Common.cpp): frame GLOBAL_RELATIVE_ALT,
  param5/6/7 as x/y/z; DO_REPOSITION carries a position ArduPilot has no COMMAND_LONG
  frame for, so it is MAV_RESULT_COMMAND_INT_ONLY.
- SET_MODE, DO_SET_MODE (``_set_mode_common``, GCS_Common.cpp): custom modes only, else
  DENIED; SET_MODE is not acknowledged (``handle_set_mode`` drops the result);
  NAV_LOITER_UNLIM, NAV_RETURN_TO_LAUNCH (``handle_command_int_packet``): LOITER, RTL.
  A refused mode is FAILED (:mod:`contract.wire.arduplane`).
- GUIDED_CHANGE_SPEED, _ALTITUDE, _HEADING (``handle_command_int_guided_slew_commands``;
  ``ModeGuided::handle_change_airspeed``, ArduPlane/mode_guided.cpp): FAILED outside
  GUIDED; airspeed only (else DENIED), FAILED outside AIRSPEED_MIN..AIRSPEED_MAX; an
  altitude of 0 or -1 m, or a frame without an altitude frame, DENIED; a heading outside
  [0, 360) or of an unknown type DENIED, HEADING_TYPE_DEFAULT clears the heading.
- DO_CHANGE_SPEED (``handle_command_DO_CHANGE_SPEED``, ``Plane::do_change_speed``): FAILED
  outside GUIDED and AUTO; an airspeed in the limits, or -2 (back to AIRSPEED_CRUISE), is
  taken with "Set airspeed N m/s"; a ground speed or a throttle is accepted and not modelled.
- DO_CHANGE_ALTITUDE (``handle_command_int_DO_CHANGE_ALTITUDE``): the target altitude, in
  any mode; DENIED for a frame without an altitude frame.
- DO_REPOSITION (``handle_command_int_do_reposition``): DENIED for a bad position; in GUIDED,
  or with MAV_DO_REPOSITION_FLAGS_CHANGE_MODE (switching to GUIDED), the guided point,
  its loiter radius (param3 > 0) and direction (param4 non-zero: counter-clockwise);
  else FAILED.
- SET_MESSAGE_INTERVAL (``handle_command_set_message_interval``, ``set_message_interval``):
  DENIED for a non-zero param3, a message not streamed or an interval below -1;
  GET_MESSAGE_INTERVAL (``handle_command_get_message_interval``); REQUEST_MESSAGE
  (``handle_command_request_message``: MESSAGE_INTERVAL asks for param2's interval, a
  message not streamed FAILED; GPS_GLOBAL_ORIGIN, id 49, is one), REQUEST_AUTOPILOT_CAPABILITIES,
  GET_HOME_POSITION (``handle_command_get_home_position``: HOME_POSITION and GPS_GLOBAL_ORIGIN)
  (GCS_Common.cpp); COMPONENT_ARM_DISARM: arming is accepted (always armed), disarming in
  flight FAILED. Anything else UNSUPPORTED.

Values that are not finite are DENIED: ArduPlane does not check every one, but the bridge
flies no NaN.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from contract import geodetic_to_ned
from contract.wire import Mode, mavlink, refusal
from sitl.arduplane.autopilot import AS_FAST_AS_POSSIBLE, HeadingTarget
from sitl.arduplane.streams import STREAM_NAMES
from sitl.arduplane.targets import altitude_above_home_m
from sitl.records import Ignored

if TYPE_CHECKING:
    from sitl.arduplane.system import HostedSystem

ACCEPTED, DENIED, FAILED = mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_DENIED, mavlink.MAV_RESULT_FAILED
UNSUPPORTED = mavlink.MAV_RESULT_UNSUPPORTED
INFO, WARNING = mavlink.MAV_SEVERITY_INFO, mavlink.MAV_SEVERITY_WARNING
#: Commands that steer a GUIDED aircraft: only the peer in control may send them.
STEERING_COMMANDS = frozenset({
    mavlink.MAV_CMD_GUIDED_CHANGE_SPEED, mavlink.MAV_CMD_GUIDED_CHANGE_ALTITUDE,
    mavlink.MAV_CMD_GUIDED_CHANGE_HEADING, mavlink.MAV_CMD_DO_CHANGE_SPEED,
    mavlink.MAV_CMD_DO_CHANGE_ALTITUDE, mavlink.MAV_CMD_DO_REPOSITION,
})
_COMMAND_INT_ONLY = frozenset({mavlink.MAV_CMD_DO_REPOSITION})
_LOCATION_ALT_MAX_M = 83_000.0  # ArduPilot's LOCATION_ALT_MAX_M: |z| above it is no location


@dataclass(frozen=True)
class Command:
    """A command as COMMAND_INT carries it (x, y: integer params 5 and 6; z: param 7)."""

    command: int
    frame: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float


@dataclass
class Answer:
    """The result of one command (a MAV_RESULT) and what follows it: STATUSTEXTs (severity,
    text) for every peer, messages for the sender after the ACK, streams to send it now,
    what was ignored, and whether the mode changed."""

    result: int
    texts: list[tuple[int, str]] = field(default_factory=list)
    replies: list[mavlink.MAVLink_message] = field(default_factory=list)
    streams: list[str] = field(default_factory=list)
    ignored: list[Ignored] = field(default_factory=list)
    mode_changed: bool = False


def command_from_int(message: mavlink.MAVLink_message) -> Command:
    return Command(message.command, message.frame, message.param1, message.param2, message.param3,
                   message.param4, message.x, message.y, message.z)


def command_from_long(message: mavlink.MAVLink_message) -> Command | None:
    """The COMMAND_INT ArduPilot makes of a COMMAND_LONG; None when it must come as COMMAND_INT."""
    if message.command in _COMMAND_INT_ONLY:
        return None

    def integer(value: float) -> int:
        return 0 if not math.isfinite(value) else int(value)

    return Command(message.command, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, message.param1, message.param2,
                   message.param3, message.param4, integer(message.param5), integer(message.param6), message.param7)


def _finite(*values: float) -> bool:
    return all(math.isfinite(v) for v in values)


def change_mode(system: HostedSystem, number: int) -> Answer:
    """Switch to mode ``number`` (``Plane::set_mode``)."""
    text = refusal(number)
    if text is not None:
        return Answer(FAILED, texts=[(INFO if text == "Q_ENABLE 0" else WARNING, text)])
    autopilot = system.autopilot
    if autopilot.mode == number:
        return Answer(ACCEPTED)
    autopilot.enter(Mode(number), system.state)
    return Answer(ACCEPTED, mode_changed=True)


def set_mode(system: HostedSystem, base_mode: float, custom_mode: float) -> Answer:
    """SET_MODE and DO_SET_MODE (``_set_mode_common``)."""
    if not _finite(base_mode, custom_mode) or not int(base_mode) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return Answer(DENIED)
    return change_mode(system, int(custom_mode))


def _guided_change_speed(system: HostedSystem, c: Command) -> Answer:
    autopilot = system.autopilot
    if autopilot.mode is not Mode.GUIDED:
        return Answer(FAILED)
    if not _finite(c.param1, c.param2, c.param3) or int(c.param1) != mavlink.SPEED_TYPE_AIRSPEED:
        return Answer(DENIED)
    if not autopilot.params["AIRSPEED_MIN"] <= c.param2 <= autopilot.params["AIRSPEED_MAX"]:
        return Answer(FAILED)
    targets = autopilot.targets
    if targets.guided_airspeed_mps != c.param2:  # the same airspeed again changes nothing
        targets.guided_airspeed_mps = c.param2
        targets.guided_accel_mps2 = AS_FAST_AS_POSSIBLE if c.param3 == 0 else abs(c.param3)
    return Answer(ACCEPTED)


def _guided_change_altitude(system: HostedSystem, c: Command) -> Answer:
    autopilot = system.autopilot
    if autopilot.mode is not Mode.GUIDED:
        return Answer(FAILED)
    if not _finite(c.z, c.param3) or c.z in (-1.0, 0.0):
        return Answer(DENIED)
    altitude_m = altitude_above_home_m(c.z, c.frame, system.home_alt_m)
    if altitude_m is None:
        return Answer(DENIED)
    autopilot.targets.guided_altitude_m = altitude_m
    autopilot.targets.guided_climb_mps = AS_FAST_AS_POSSIBLE if c.param3 == 0 else abs(c.param3)
    return Answer(ACCEPTED)


def _guided_change_heading(system: HostedSystem, c: Command) -> Answer:
    autopilot = system.autopilot
    if autopilot.mode is not Mode.GUIDED:
        return Answer(FAILED)
    if not _finite(c.param1, c.param2, c.param3) or not 0.0 <= c.param2 < 360.0:
        return Answer(DENIED)
    kind = int(c.param1)
    if kind == mavlink.HEADING_TYPE_DEFAULT:
        autopilot.targets.heading = None
        return Answer(ACCEPTED)
    if kind not in (mavlink.HEADING_TYPE_COURSE_OVER_GROUND, mavlink.HEADING_TYPE_HEADING):
        return Answer(DENIED)
    heading_rad = math.radians(math.remainder(c.param2, 360.0))
    over_ground = kind == mavlink.HEADING_TYPE_COURSE_OVER_GROUND
    autopilot.targets.heading = HeadingTarget(heading_rad, over_ground, max(c.param3, 0.05))
    return Answer(ACCEPTED)


def _do_change_speed(system: HostedSystem, c: Command) -> Answer:
    autopilot = system.autopilot
    if autopilot.mode is not Mode.GUIDED:  # nor AUTO, which the bridge does not fly
        return Answer(FAILED)
    if not _finite(c.param1, c.param2, c.param3):
        return Answer(DENIED)
    kind, speed, throttle = int(c.param1), c.param2, c.param3
    if kind == mavlink.SPEED_TYPE_AIRSPEED:
        if speed == -2.0:
            autopilot.targets.new_airspeed_mps = None
            return Answer(ACCEPTED)
        if autopilot.params["AIRSPEED_MIN"] <= speed <= autopilot.params["AIRSPEED_MAX"]:
            autopilot.targets.new_airspeed_mps = speed
            return Answer(ACCEPTED, texts=[(INFO, f"Set airspeed {int(speed)} m/s")])
    elif kind == mavlink.SPEED_TYPE_GROUNDSPEED:
        return Answer(ACCEPTED, texts=[(INFO, f"Set groundspeed {int(speed)}")],
                      ignored=[Ignored.GROUNDSPEED_NOT_MODELLED])
    if 0.0 < throttle <= 100.0:
        return Answer(ACCEPTED, texts=[(INFO, f"Set throttle {int(throttle)}")],
                      ignored=[Ignored.THROTTLE_NOT_MODELLED])
    return Answer(FAILED)


def _do_change_altitude(system: HostedSystem, c: Command) -> Answer:
    if not _finite(c.param1, c.param2):
        return Answer(DENIED)
    altitude_m = altitude_above_home_m(c.param1, int(c.param2), system.home_alt_m)
    if altitude_m is None:
        return Answer(DENIED)
    system.autopilot.targets.altitude_m = altitude_m
    return Answer(ACCEPTED)


def _do_reposition(system: HostedSystem, c: Command) -> Answer:
    altitude_m = altitude_above_home_m(c.z, c.frame, system.home_alt_m) if math.isfinite(c.z) else None
    on_earth = abs(c.x) <= 900_000_000 and abs(c.y) <= 1_800_000_000
    # a zero position is one ArduPilot "sanitizes", and a sanitized position is not loaded
    if altitude_m is None or abs(c.z) > _LOCATION_ALT_MAX_M or not on_earth or (c.x == 0 and c.y == 0):
        return Answer(DENIED)
    change = int(c.param2) & mavlink.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE if math.isfinite(c.param2) else 0
    autopilot = system.autopilot
    if not change and autopilot.mode is not Mode.GUIDED:
        return Answer(FAILED)
    answer = change_mode(system, Mode.GUIDED)
    targets = autopilot.targets
    targets.heading = None
    lat_deg, lon_deg = c.x * 1e-7, c.y * 1e-7
    targets.centre_ne_m = geodetic_to_ned(lat_deg, lon_deg, system.home_lat_deg, system.home_lon_deg)
    targets.altitude_m = altitude_m
    targets.counter_clockwise = not (math.isnan(c.param4) or c.param4 == 0.0)
    if math.isfinite(c.param3) and c.param3 > 0:
        targets.radius_m = min(abs(c.param3), 65535.0)
    answer.result = ACCEPTED
    return answer


def _flight_mode_command(mode: Mode) -> Callable[[HostedSystem, Command], Answer]:
    return lambda system, c: change_mode(system, mode)


HANDLERS: dict[int, Callable[[HostedSystem, Command], Answer]] = {
    mavlink.MAV_CMD_DO_SET_MODE: lambda system, c: set_mode(system, c.param1, c.param2),
    mavlink.MAV_CMD_NAV_LOITER_UNLIM: _flight_mode_command(Mode.LOITER),
    mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH: _flight_mode_command(Mode.RTL),
    mavlink.MAV_CMD_GUIDED_CHANGE_SPEED: _guided_change_speed,
    mavlink.MAV_CMD_GUIDED_CHANGE_ALTITUDE: _guided_change_altitude,
    mavlink.MAV_CMD_GUIDED_CHANGE_HEADING: _guided_change_heading,
    mavlink.MAV_CMD_DO_CHANGE_SPEED: _do_change_speed,
    mavlink.MAV_CMD_DO_CHANGE_ALTITUDE: _do_change_altitude,
    mavlink.MAV_CMD_DO_REPOSITION: _do_reposition,
}


def handle(system: HostedSystem, c: Command) -> Answer:
    """The answer of ``system`` to command ``c`` (module docstring)."""
    handler = HANDLERS.get(c.command)
    if handler is not None:
        return handler(system, c)
    return housekeeping_command(system, c)


def housekeeping_command(system: HostedSystem, c: Command) -> Answer:
    """Message intervals and requests, capabilities, home, arming."""
    msg_id = int(c.param1) if math.isfinite(c.param1) and c.param1 >= 0 else -1
    if c.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
        return _set_message_interval(system, c, STREAM_NAMES.get(msg_id))
    if c.command == mavlink.MAV_CMD_GET_MESSAGE_INTERVAL:
        return _get_message_interval(system, msg_id)
    if c.command == mavlink.MAV_CMD_REQUEST_MESSAGE:
        if msg_id == mavlink.MAVLINK_MSG_ID_MESSAGE_INTERVAL:  # param2 names the message
            return _get_message_interval(system, int(c.param2) if math.isfinite(c.param2) else -1)
        if msg_id == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return Answer(ACCEPTED, replies=[autopilot_version(system.system_id)])
        name = STREAM_NAMES.get(msg_id)
        return Answer(FAILED) if name is None else Answer(ACCEPTED, streams=[name])
    if c.command == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
        return Answer(ACCEPTED, replies=[autopilot_version(system.system_id)]) if c.param1 == 1 else Answer(FAILED)
    if c.command == mavlink.MAV_CMD_GET_HOME_POSITION:
        return Answer(ACCEPTED, streams=["HOME_POSITION", "GPS_GLOBAL_ORIGIN"])  # as handle_command_get_home_position
    if c.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
        if c.param1 == 1:
            return Answer(ACCEPTED)
        return Answer(FAILED) if c.param1 == 0 else Answer(UNSUPPORTED)
    return Answer(UNSUPPORTED)


def _set_message_interval(system: HostedSystem, c: Command, name: str | None) -> Answer:
    """``handle_command_set_message_interval``: param3 must be 0; a message not streamed,
    or an interval below -1, is DENIED."""
    if c.param3 != 0 or name is None or not math.isfinite(c.param2) or c.param2 < -1:
        return Answer(DENIED)
    system.schedule.set_interval_us(name, c.param2)
    return Answer(ACCEPTED)


def _get_message_interval(system: HostedSystem, msg_id: int) -> Answer:
    """``handle_command_get_message_interval``: MESSAGE_INTERVAL, 0 and FAILED for a message
    not streamed."""
    name = STREAM_NAMES.get(msg_id)
    interval_us = 0 if name is None else system.schedule.interval_us(name)
    reply = mavlink.MAVLink_message_interval_message(min(max(msg_id, 0), 0xFFFF), interval_us)
    return Answer(FAILED if name is None else ACCEPTED, replies=[reply])


#: AUTOPILOT_VERSION capabilities (``GCS_MAVLINK_Plane::capabilities`` and GCS_Common.cpp's).
CAPABILITIES = (
    mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
)


def autopilot_version(system_id: int) -> mavlink.MAVLink_message:
    return mavlink.MAVLink_autopilot_version_message(
        CAPABILITIES, 0, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, system_id
    )
