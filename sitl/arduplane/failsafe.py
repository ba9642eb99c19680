"""Who is flying on their own: the bridge's accounting of ArduPlane's GUIDED timeout.

ArduPlane flies a SET_ATTITUDE_TARGET's roll for GUIDED_TIMEOUT seconds after the last one
(``ModeGuided::update``, ArduPlane/mode_guided.cpp), then its own GUIDED navigation about
the guided point; in any other mode it ignores them. A vehicle is *in failsafe* here when
its autopilot flies on its own: out of GUIDED, or in GUIDED without an attitude target for
GUIDED_TIMEOUT. Before its first target the start of the run counts as one, whatever the
mode, so a client has GUIDED_TIMEOUT to switch it to GUIDED and begin. bridge.json's
failsafe_s is the time spent in failsafe, and failsafe_entries how often a vehicle passed
into it.
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import Enum


class Change(Enum):
    """A vehicle's passage into or out of failsafe."""

    ENTERED = "failsafe"
    CLEARED = "failsafe_cleared"


class FailsafeMonitor:
    """Failsafe flags, times and entries of vehicles whose flags at the start are ``initial``."""

    def __init__(self, initial: Sequence[bool]) -> None:
        self.active = list(initial)
        self.seconds = [0.0] * len(self.active)
        self.entries = [0] * len(self.active)

    def update(self, forced: Sequence[bool]) -> list[tuple[int, Change]]:
        """Note which vehicles are commanded now (not in failsafe); the passages since the last update."""
        changes = []
        for vehicle, is_forced in enumerate(forced):
            was_active = self.active[vehicle]
            if is_forced == was_active:  # forced and in failsafe, or neither: a passage
                self.active[vehicle] = not is_forced
                if is_forced:
                    if self.entries[vehicle]:  # the first command ends no failsafe worth telling
                        changes.append((vehicle, Change.CLEARED))
                else:
                    self.entries[vehicle] += 1
                    changes.append((vehicle, Change.ENTERED))
        return changes

    def advanced(self, duration_s: float) -> None:
        """Count ``duration_s`` of flight for every vehicle now in failsafe."""
        for vehicle, active in enumerate(self.active):
            if active:
                self.seconds[vehicle] += duration_s

    def all_active(self) -> bool:
        """Every vehicle is in failsafe (the one in control has gone quiet)."""
        return all(self.active)
