"""The SITL bridge's host: one tick loop for every hosted aircraft (each an
:mod:`sitl.arduplane` stand-in, one MAVLink system) on one UDP port, its lockstep and
real-time clocks, the inbox and every incoming message routed to the systems it is for,
control ownership, signing, the faults acted out, reports and observers. Imports
:mod:`sitl.arduplane`, :mod:`sitl.radio`, :mod:`sitl.records`, :mod:`aircraft` and
:mod:`contract`.
"""

from sitl.bridge.clock import (
    FREE_RUN_AFTER_TIMEOUTS,
    LATE_DRAIN_LIMIT,
    POLL_S,
    Heard,
    LockstepClock,
    RealtimeClock,
    Timeout,
    Wait,
    tick_clock,
)
from sitl.bridge.config import BridgeConfig
from sitl.bridge.control import ControlOwnership
from sitl.bridge.faults import FaultSchedule
from sitl.bridge.inbox import new_parser
from sitl.bridge.loop import Bridge, display_request
from sitl.bridge.observers import Observers, TickObserver

__all__ = [
    "FREE_RUN_AFTER_TIMEOUTS",
    "LATE_DRAIN_LIMIT",
    "POLL_S",
    "Bridge",
    "BridgeConfig",
    "ControlOwnership",
    "FaultSchedule",
    "Heard",
    "LockstepClock",
    "Observers",
    "RealtimeClock",
    "TickObserver",
    "Timeout",
    "Wait",
    "display_request",
    "new_parser",
    "tick_clock",
]
