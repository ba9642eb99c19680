"""Which output dialect flies an aircraft, from the HEARTBEAT its autopilot sends. A new
autopilot family (PX4 is next) is one more module implementing
:class:`~guidance.dialects.seam.OutputDialect` and one more branch here."""

from __future__ import annotations

from typing import Any

from contract.wire import mavlink
from guidance.dialects.arduplane import ArduPlane
from guidance.dialects.seam import OutputDialect


class UnsupportedAutopilotError(ValueError):
    """An aircraft no output dialect can fly."""


def dialect_for(heartbeat: Any) -> OutputDialect:
    """The dialect of the autopilot that sent ``heartbeat``; UnsupportedAutopilotError if none."""
    if heartbeat.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
        return ArduPlane()
    autopilots = mavlink.enums["MAV_AUTOPILOT"]
    name = autopilots[heartbeat.autopilot].name if heartbeat.autopilot in autopilots else str(heartbeat.autopilot)
    raise UnsupportedAutopilotError(f"its autopilot is {name}; the guidance speaks ArduPlane's dialect only")
