"""ArduPlane's facts on the wire, for the guidance that flies it and the bridge that stands
in for it: the flight modes (numbers, names, the HEARTBEAT base mode, which modes the bridge
flies, what a refused mode change says), the roll-only attitude target, and the GUIDED
timeout.

- Mode numbers: ``Mode::Number`` in ArduPlane/mode.h.
- base_mode: ``GCS_MAVLINK_Plane::base_mode`` in ArduPlane/GCS_MAVLink_Plane.cpp. For
  GUIDED, LOITER, CIRCLE and RTL it is GUIDED_ENABLED | STABILIZE_ENABLED, plus
  MANUAL_INPUT_ENABLED (STICK_MIXING defaults to fly-by-wire mixing), SAFETY_ARMED and
  CUSTOM_MODE_ENABLED: 217.
- Refusals: ``Plane::set_mode`` and ``Plane::set_mode_by_number`` in ArduPlane/system.cpp
  and ``AP_Vehicle::notify_no_such_mode``: a number that names no mode is answered with
  "No such mode N", a quadplane mode with "Q_ENABLE 0" (no quadplane here), a mode whose
  entry fails with "Flight mode change failed"; every one is MAV_RESULT_FAILED
  (``GCS_MAVLINK::_set_mode_common`` in libraries/GCS_MAVLink/GCS_Common.cpp). The bridge
  flies only GUIDED, LOITER, CIRCLE and RTL, so the others fail as an entry that fails.
- A change to the mode already flown succeeds and changes nothing (``Plane::set_mode``).
"""

from __future__ import annotations

from enum import IntEnum

from contract.wire.dialect import mavlink

#: SET_ATTITUDE_TARGET type_mask that ArduPlane reads as a roll-only target: attitude and
#: throttle ignored, pitch- and yaw-rate bits set, the roll-rate bit clear. ArduPlane
#: (handle_set_attitude_target in ArduPlane/GCS_MAVLink_Plane.cpp) reads the rate bits
#: as selectors of the quaternion's Euler angles and never flies the body rates, so this
#: mask takes the quaternion's roll and nothing else. 0xC6.
ROLL_ONLY_TYPE_MASK = (
    mavlink.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE
    | mavlink.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
    | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
    | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE
)
#: GUIDED_TIMEOUT: seconds a forced roll holds after the last SET_ATTITUDE_TARGET, then
#: GUIDED navigation resumes. ArduPlane 4.5 and 4.6 hold a fixed 3 s (``Plane::guided_state``,
#: ArduPlane/mode_guided.cpp); master makes it a parameter with that default.
GUIDED_TIMEOUT_S = 3.0


class Mode(IntEnum):
    """ArduPlane's custom_mode numbers."""

    MANUAL = 0
    CIRCLE = 1
    STABILIZE = 2
    TRAINING = 3
    ACRO = 4
    FLY_BY_WIRE_A = 5
    FLY_BY_WIRE_B = 6
    CRUISE = 7
    AUTOTUNE = 8
    AUTO = 10
    RTL = 11
    LOITER = 12
    TAKEOFF = 13
    AVOID_ADSB = 14
    GUIDED = 15
    INITIALISING = 16
    QSTABILIZE = 17
    QHOVER = 18
    QLOITER = 19
    QLAND = 20
    QRTL = 21
    QAUTOTUNE = 22
    QACRO = 23
    THERMAL = 24
    LOITER_ALT_QLAND = 25
    AUTOLAND = 26


#: The modes the bridge flies; a mission's ``mode`` key names one of these.
FLOWN_MODES = (Mode.GUIDED, Mode.LOITER, Mode.CIRCLE, Mode.RTL)
_QUADPLANE_MODES = frozenset(
    {Mode.QSTABILIZE, Mode.QHOVER, Mode.QLOITER, Mode.QLAND, Mode.QRTL, Mode.QAUTOTUNE, Mode.QACRO,
     Mode.LOITER_ALT_QLAND}
)

_BY_NUMBER = {mode.value: mode for mode in Mode}

#: HEARTBEAT base_mode in every flown mode (the module docstring says why).
FLOWN_BASE_MODE = (
    mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
    | mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
    | mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    | mavlink.MAV_MODE_FLAG_SAFETY_ARMED
)


def mode_named(name: str) -> Mode:
    """The flown mode called ``name`` (ValueError for any other)."""
    for mode in FLOWN_MODES:
        if mode.name == name:
            return mode
    raise ValueError(f"no flown mode called {name!r}; expected one of {', '.join(m.name for m in FLOWN_MODES)}")


def refusal(number: int) -> str | None:
    """The STATUSTEXT with which ArduPlane refuses mode ``number``; None for a flown mode."""
    if number in FLOWN_MODES:
        return None
    if number not in _BY_NUMBER:
        return f"No such mode {number}"
    if number in _QUADPLANE_MODES:
        return "Q_ENABLE 0"
    return "Flight mode change failed"


def mode_name(number: int) -> str:
    """ArduPlane's name of mode ``number`` (its number when it names no mode)."""
    member = _BY_NUMBER.get(number)
    return str(number) if member is None else member.name
