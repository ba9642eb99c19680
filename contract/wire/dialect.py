"""The MAVLink 2 ardupilotmega dialect, imported one way for the whole project.

ardupilotmega is the common dialect plus ArduPilot's own messages (WIND among them),
which is what an ArduPlane speaks. pymavlink picks MAVLink 1 or 2 from the MAVLINK20
environment variable at import time; importing the v20 dialect module directly makes
that choice explicit.
"""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import ardupilotmega as mavlink

AUTOPILOT_COMPONENT = mavlink.MAV_COMP_ID_AUTOPILOT1
#: The simulator's lockstep clock speaks as this system and component: a TIMESYNC with
#: tc1 = 0 from here is a lockstep tick, and nothing an autopilot sends on its own comes
#: from a user component (docs/mavlink.md).
LOCKSTEP_SYSTEM_ID = 1
LOCKSTEP_COMPONENT_ID = mavlink.MAV_COMP_ID_USER1


class _NullFile:
    def write(self, data: bytes) -> None:  # pymavlink wants a file; we take the bytes from pack()
        pass


def encoder(system_id: int, component_id: int = AUTOPILOT_COMPONENT) -> mavlink.MAVLink:
    """A MAVLink 2 encoder/parser for one system (own sequence numbers)."""
    mav = mavlink.MAVLink(_NullFile(), srcSystem=system_id, srcComponent=component_id)
    mav.robust_parsing = True
    return mav


def system_id_of(vehicle_index: int) -> int:
    """MAVLink system id of vehicle ``vehicle_index`` (0 = formation root)."""
    return vehicle_index + 1


def addressed(message: mavlink.MAVLink_message, hosted: int) -> range | None:
    """System ids of ``hosted`` systems (ids 1..hosted) ``message`` is for; None when it names
    a system or component that is not there. As ``MAVLink_routing::check_and_forward``
    (libraries/GCS_MAVLink/MAVLink_routing.cpp): target_system 0 is every system, and
    target_component must be 0 or the autopilot's (1)."""
    target_system = getattr(message, "target_system", 0)
    if getattr(message, "target_component", 0) not in (0, AUTOPILOT_COMPONENT):
        return None
    if target_system == 0:
        return range(1, hosted + 1)
    return range(target_system, target_system + 1) if 1 <= target_system <= hosted else None
