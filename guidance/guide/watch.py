"""The formation as the guidance flies it through losses: who is alive
(:mod:`guidance.guide.liveness`), the links flown (:mod:`guidance.law.reparent`), and the root's
profile continued from a lost flown root's last pose (a virtual leader in the air mass).

Each loss, return, rejoin, re-parent and succession is an :class:`~guidance.law.reparent.Event`,
printed to stderr as one line and kept for guidance.json (docs/leader-loss.md).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from dataclasses import asdict
from typing import Any

from guidance.guide.autopilot import AutopilotSession
from guidance.guide.liveness import Liveness
from guidance.guide.telemetry import AircraftTelemetry
from guidance.law import PROFILE, Event, GuidanceCommand, LeaderFrame, Link, Motion, Reparenter, VirtualLeader
from guidance.mission import Mission
from guidance.motion import mean_wind


class FormationWatch:
    """Liveness, effective links and the continued profile of ``mission``'s formation."""

    def __init__(self, mission: Mission, echo: bool = True) -> None:
        tree = mission.tree
        self.root = tree.root.name
        self.liveness = Liveness(mission.parent_timeout_s, dict(mission.formation.altitudes_m))
        self.reparenter = Reparenter(tree, mission.formation.profile, mission.successor,
                                     flown_root=mission.virtual_root is None, tolerance_m=mission.tolerance_m)
        self.profile_leader: VirtualLeader | None = None
        self.events: list[Event] = []
        self._echo = echo
        self._last_alive: dict[str, tuple[float, Motion]] = {}
        self._slot_errors_m: dict[str, float] = {}

    def heard(self, name: str, local: Any, now_s: float) -> None:
        """A LOCAL_POSITION_NED of ``name`` came at ``now_s``, s of the guidance's time."""
        self.liveness.heard(name, local, now_s)

    def is_lost(self, name: str) -> bool:
        """Whether ``name`` is lost now (so not commanded)."""
        return name in self.reparenter.lost

    def step(
        self, time_s: float, aircraft: Mapping[str, tuple[AutopilotSession, AircraftTelemetry]],
        motions: dict[str, Motion],
    ) -> tuple[Link, ...]:
        """The links to fly at ``time_s``; adds the continued profile's motion to ``motions``
        once a flown root is lost."""
        lost = {}
        for name, (session, telemetry) in aircraft.items():
            why = self.liveness.lost_reason(name, time_s, session, telemetry)
            if why is not None:
                lost[name] = why
        events = self.reparenter.update(time_s, lost, self._slot_errors_m)
        if self.reparenter.profile_active and self.profile_leader is None:
            self._continue_profile(time_s, motions)
        for name, motion in motions.items():
            if name not in self.reparenter.lost:
                self._last_alive[name] = (time_s, motion)
        if self.profile_leader is not None:
            wind = mean_wind(m.wind_ne_mps for n, m in motions.items() if n not in self.reparenter.lost)
            self.profile_leader.advance_to(max(time_s, self.profile_leader.time_s), wind)
            motions[PROFILE] = self.profile_leader.motion()
        for event in events:
            self.events.append(event)
            if self._echo:
                print(f"formation guide: {event.line()}", file=sys.stderr)
        return self.reparenter.links

    def _continue_profile(self, time_s: float, motions: Mapping[str, Motion]) -> None:
        """Start the profile from the lost root's last pose seen alive (now, if never seen)."""
        at_s, motion = self._last_alive.get(self.root, (time_s, motions.get(self.root)))
        if motion is None:
            return  # never seen: its successor waits for a pose to continue from
        self.profile_leader = VirtualLeader(self.reparenter.profile, motion.pose, LeaderFrame.AIR, at_s,
                                            motion.wind_ne_mps)

    def observe(self, commands: Mapping[str, GuidanceCommand], motions: Mapping[str, Motion]) -> None:
        """Each follower's distance to its slot (the target of its command), m, for the next step."""
        self._slot_errors_m = {}
        for name, command in commands.items():
            own, target = motions.get(name), command.target
            if own is not None and target is not None:
                self._slot_errors_m[name] = math.hypot(own.north_m - target.north_m, own.east_m - target.east_m)

    def final_parents(self) -> dict[str, str | None]:
        """Each vehicle's effective parent at the end (None: the acting root, or lost)."""
        return {name: self.reparenter.parent_of(name) for name in self.reparenter.tree.names}

    def event_records(self) -> list[dict[str, Any]]:
        """The events as guidance.json takes them."""
        return [asdict(e) for e in self.events]
