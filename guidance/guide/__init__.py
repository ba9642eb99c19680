"""The guidance process a real fleet runs: a MAVLink client with one agent per follower. Its
links (pymavlink connection strings, one for all aircraft or one per aircraft), one session
per autopilot (handshake, parameters, mode, acknowledgements), what it reads of each
aircraft, each sample's age and the prediction to when the command acts, who is alive and
the re-parented formation, the per-tick GUIDED commands, the end of the flight (every
aircraft it holds switched to the mission's end mode), and what it records.
Imports :mod:`guidance.law`, :mod:`guidance.motion`, :mod:`guidance.mission`,
:mod:`guidance.dialects` and :mod:`contract`; never ``sitl``, ``aircraft``, JSBSim or Rerun.
"""

from guidance.guide.autopilot import COULD_NOT_FLY_EXIT_CODE, HandshakeError, Phase, Timing
from guidance.guide.client import GuidanceClient
from guidance.guide.commands import AircraftOutput, AirspeedRule, AirspeedSender, AirspeedSlew
from guidance.guide.ending import AircraftEnd, EndOutcome, EndReason, EndResult
from guidance.guide.latency import DELAY_BOUND_S, STALE_S, LatencyCompensation
from guidance.guide.links import (
    ConnectPlan,
    FastUdpLink,
    LinkError,
    LinkSigning,
    LinkSpec,
    PymavlinkLink,
    open_link,
    parse_link,
    plan_connections,
    split_named,
)
from guidance.guide.liveness import (
    ENGINE_OUT_DEFICIT_M,
    ENGINE_OUT_HOLD_S,
    ENGINE_OUT_SINK_MPS,
    ENGINE_OUT_THROTTLE_PCT,
    Liveness,
)
from guidance.guide.recorder import UNSEEN_SOURCE, GuideRecorder, GuideResult
from guidance.guide.telemetry import TRACK_RATE_WINDOW_S, AircraftTelemetry, WindObservation, WindUsed

__all__ = [
    "COULD_NOT_FLY_EXIT_CODE",
    "DELAY_BOUND_S",
    "ENGINE_OUT_DEFICIT_M",
    "ENGINE_OUT_HOLD_S",
    "ENGINE_OUT_SINK_MPS",
    "ENGINE_OUT_THROTTLE_PCT",
    "STALE_S",
    "TRACK_RATE_WINDOW_S",
    "UNSEEN_SOURCE",
    "AircraftEnd",
    "AircraftOutput",
    "AircraftTelemetry",
    "AirspeedRule",
    "AirspeedSender",
    "AirspeedSlew",
    "ConnectPlan",
    "EndOutcome",
    "EndReason",
    "EndResult",
    "FastUdpLink",
    "GuidanceClient",
    "GuideRecorder",
    "GuideResult",
    "HandshakeError",
    "LatencyCompensation",
    "LinkError",
    "LinkSigning",
    "LinkSpec",
    "Liveness",
    "Phase",
    "PymavlinkLink",
    "Timing",
    "WindObservation",
    "WindUsed",
    "open_link",
    "parse_link",
    "plan_connections",
    "split_named",
]
