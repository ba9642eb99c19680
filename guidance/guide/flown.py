"""What the guidance keeps of each aircraft it flies, and what ticks it."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from guidance.guide.autopilot import AutopilotSession
from guidance.guide.commands import AircraftOutput
from guidance.guide.telemetry import AircraftTelemetry


class GuideClock(StrEnum):
    """What ticks the guidance: the endpoint's lockstep clock, or its own."""

    LOCKSTEP = "lockstep"
    OWN = "own"


@dataclass
class FlownAircraft:
    """One flown aircraft: its link, session, telemetry and (once commandable) its output;
    ``reported``: the release last told on stderr."""

    name: str
    link: int
    session: AutopilotSession
    telemetry: AircraftTelemetry
    output: AircraftOutput | None = None
    reported: tuple[float, str] | None = None
