"""Answers to a ground station's housekeeping: parameters, the (empty) mission, and the
systems a message is for (:func:`contract.wire.dialect.addressed`).

- PARAM_REQUEST_LIST, PARAM_REQUEST_READ (by index, or by name when the index is -1,
  answered with index -1), PARAM_SET: ``GCS_MAVLINK::handle_param_request_list``, ``handle_param_request_read``,
  ``handle_param_set`` (libraries/GCS_MAVLink/GCS_Param.cpp); an unknown parameter gets no
  answer; :mod:`sitl.arduplane.parameters` says what may be set.
- MISSION_REQUEST_LIST: MISSION_COUNT 0 of the type asked for (no mission is stored).
"""

from __future__ import annotations

from contract.wire import mavlink
from sitl.arduplane.parameters import Parameters


def _param_id(message: mavlink.MAVLink_message) -> str:
    param_id = message.param_id
    return param_id.decode("ascii", "replace") if isinstance(param_id, bytes) else param_id


def parameter_replies(
    params: Parameters, message: mavlink.MAVLink_message
) -> tuple[list[mavlink.MAVLink_message], str | None]:
    """The PARAM_VALUEs answering a parameter message, and the STATUSTEXT of a refused set."""
    kind = message.get_type()
    if kind == "PARAM_REQUEST_LIST":
        return [params.value_message(name, index) for index, name in enumerate(params.names)], None
    if kind == "PARAM_REQUEST_READ":
        index = message.param_index
        if index < 0:  # by name: ArduPilot answers with the index asked for, -1
            name = _param_id(message)
            return ([params.value_message(name)] if name in params else []), None
        return ([params.value_message(params.names[index], index)] if index < len(params) else []), None
    name = _param_id(message)  # PARAM_SET
    stored = params.set(name, message.param_value)
    if stored is None:
        return [], None
    return [params.value_message(name)], None if stored else f"Param write denied ({name})"


def mission_count(message: mavlink.MAVLink_message) -> mavlink.MAVLink_message:
    """MISSION_COUNT 0 for a MISSION_REQUEST_LIST, to its sender."""
    return mavlink.MAVLink_mission_count_message(
        message.get_srcSystem(), message.get_srcComponent(), 0, message.mission_type
    )


#: Messages handled here (replies may be empty).
PARAMETER_TYPES = frozenset({"PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"})
#: Messages that need no answer and change nothing.
QUIET_TYPES = frozenset({"MISSION_ACK", "COMMAND_ACK"})
