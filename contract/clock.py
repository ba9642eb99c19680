"""The clock a run keeps, as both ends of a lockstep link know it: the policy (lockstep or
real time), how many ticks a run has, and how long a lockstep wait spins before it sleeps.
The bridge's clocks themselves live in :mod:`sitl.bridge.clock`.
"""

from __future__ import annotations

import math
from enum import StrEnum


class Clock(StrEnum):
    """The bridge's clock policy."""

    LOCKSTEP = "lockstep"
    REALTIME = "realtime"


def tick_count(duration_s: float, rate_hz: float) -> int:
    """Ticks of 1 / ``rate_hz`` to reach ``duration_s``; the last may end past it when
    ``duration_s`` is not a whole number of ticks. A record of the run has one row more
    (the state at t = 0 and after every tick)."""
    return math.ceil(duration_s * rate_hz - 1e-9)


#: Lockstep waits poll this long before sleeping: a guidance answer takes well under it.
LOCKSTEP_SPIN_S = 0.002
