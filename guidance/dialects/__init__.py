"""Output dialects: what the guidance needs of an autopilot family (the seam,
:class:`OutputDialect`), ArduPlane's answers (what a real ArduPlane in GUIDED accepts, and
nothing else), and which dialect flies an aircraft from its HEARTBEAT. A new family (PX4 is
next) is one more module and one more branch in :func:`dialect_for`. Imports only
:mod:`contract.wire`.
"""

from guidance.dialects.arduplane import ArduPlane, roll_quaternion
from guidance.dialects.registry import UnsupportedAutopilotError, dialect_for
from guidance.dialects.seam import Limits, OutputDialect, Packet, Setpoint, Target

__all__ = [
    "ArduPlane",
    "Limits",
    "OutputDialect",
    "Packet",
    "Setpoint",
    "Target",
    "UnsupportedAutopilotError",
    "dialect_for",
    "roll_quaternion",
]
