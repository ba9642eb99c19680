"""Reports of a run: events for the observers and the result, and STATUSTEXT for the
ground station of the system they are about."""

from __future__ import annotations

import logging

from contract.wire import mavlink
from sitl.arduplane import HostedSystem
from sitl.arduplane import statustext as make_statustext
from sitl.bridge.observers import Observers
from sitl.records import BridgeEvent

log = logging.getLogger(__name__)

#: Rate-limited reports (clamps, ignored messages, timeouts): at most one per vehicle and kind
#: in this much simulation time.
REPORT_INTERVAL_S = 5.0


class Reporter:
    """Keeps every event in :attr:`events` and shows it to ``observers``."""

    def __init__(self, observers: Observers) -> None:
        self.events: list[BridgeEvent] = []
        self._observers = observers
        self._last_report_s: dict[tuple[int, str], float] = {}

    def report(
        self,
        time_s: float,
        system: HostedSystem | None,
        kind: str,
        text: str,
        severity: int = mavlink.MAV_SEVERITY_INFO,
        rate_limited: bool = False,
        statustext: bool = True,
    ) -> None:
        """An event at ``time_s`` and, about a hosted system (None: the bridge itself) and
        when ``statustext``, a STATUSTEXT of ``severity`` in its next burst."""
        if rate_limited:
            key = (-1 if system is None else system.index, kind)
            last_s = self._last_report_s.get(key)
            if last_s is not None and time_s - last_s < REPORT_INTERVAL_S:
                return
            self._last_report_s[key] = time_s
        if system is not None and statustext:
            system.pending.append(make_statustext(severity, text))
        self.record(time_s, system, kind, text)

    def record(self, time_s: float, system: HostedSystem | None, kind: str, text: str) -> None:
        """An event only: no STATUSTEXT, never rate limited."""
        name = "" if system is None else system.name
        self.events.append(BridgeEvent(time_s, name, kind, text))
        log.debug("t=%.3f %s %s: %s", time_s, name or "bridge", kind, text)
        self._observers.on_event(time_s, name, kind, text)
