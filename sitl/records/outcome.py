"""What a bridge run tells: its events, its counters and its result (bridge.json).

Counter names (the keys of ``counters`` in bridge.json):

- ``attitude_targets_received``: SET_ATTITUDE_TARGET messages, one per addressed system;
  ``attitude_targets_flown``: those taken as ArduPlane takes them (in GUIDED, from the
  peer in control); ``roll_limited``: of those, rolls beyond the roll limit, flown at it.
- ``commands_received``: COMMAND_INT, COMMAND_LONG and SET_MODE, one per addressed
  system; ``command_results``: their results by name (``ACCEPTED``, ``DENIED``,
  ``FAILED``, ``UNSUPPORTED``, ``TEMPORARILY_REJECTED``, ``COMMAND_INT_ONLY``), as the
  COMMAND_ACK says them (SET_MODE's too, though no COMMAND_ACK answers it).
- ``mode_changes``: flight-mode changes, by any request.
- ``ignored``: what was not acted on, by :class:`Ignored` reason (garbage bytes and
  unhandled message types included).
- ``telemetry_sent`` (by type in ``telemetry_sent_by_type``), ``heartbeats_received``,
  ``datagrams_received``, ``datagrams_sent``, ``send_errors``, ``lockstep_answers``,
  ``lockstep_timeouts``, ``lockstep_unwaited``.
- ``link``: the radio (:mod:`sitl.radio.radio`): ``link.totals.uplink`` and
  ``link.totals.downlink`` each count ``packets`` that entered the radio, of them
  ``lost`` (the link's loss draw), ``blocked`` (a fault: :mod:`sitl.bridge.faults`) and
  ``delayed`` (delivered a tick or more late); ``link.by_vehicle.NAME.uplink`` (and
  ``.downlink``) the same per vehicle. Empty and zero while no link model or fault is
  set (nothing passes through a radio then). ``link_in_flight_at_end``: packets per
  direction still held when the run ended, never delivered.
- ``packets_signed``, ``packets_verified``: with a signing key, packets sent signed and
  packets received whose signature and timestamp passed (docs/security.md); the others
  are in ``ignored`` as ``unsigned``, ``bad_signature``, ``replayed`` or ``garbage``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from enum import StrEnum

from contract.wire import mavlink
from sitl.radio import LinkCounts


class Ignored(StrEnum):
    """Why something that came in was not acted on (or only in part); the keys of ``ignored``.

    ArduPlane ignores most of these silently; the bridge counts them so a test can see them.
    """

    WRONG_TARGET = "wrong_target"  # a system the bridge does not host, or a component other than the autopilot
    NOT_GUIDED = "not_guided"  # a GUIDED-only message outside GUIDED: ArduPlane returns without acting
    NOT_IN_CONTROL = "not_in_control"  # from a peer other than the one in control (the bridge's rule)
    NON_FINITE = "non_finite"  # NaN or infinite values the bridge will not fly
    NO_ATTITUDE = "no_attitude"  # a SET_ATTITUDE_TARGET whose type_mask selects no angle and no throttle
    BODY_RATES = "body_rates"  # non-zero body rates: ArduPlane never flies them
    YAW_UNUSED = "yaw_unused"  # a forced yaw: ArduPlane stores it and never flies it
    THROTTLE_NOT_MODELLED = "throttle_not_modelled"  # a forced or cruise throttle: the vehicles take none
    GROUNDSPEED_NOT_MODELLED = "groundspeed_not_modelled"  # DO_CHANGE_SPEED's minimum ground speed
    LOCAL_FRAME = "local_frame"  # SET_POSITION_TARGET_LOCAL_NED in a frame other than LOCAL_OFFSET_NED
    GLOBAL_FRAME = "global_frame"  # SET_POSITION_TARGET_GLOBAL_INT in a frame without an altitude frame
    NOT_ALTITUDE = "not_altitude"  # position-target fields besides the altitude: ArduPlane reads only z
    GARBAGE = "garbage"  # bytes that are not MAVLink
    UNSUPPORTED = "unsupported"  # a message type the bridge does not handle
    UNSIGNED = "unsigned"  # with a signing key: a packet without a signature (docs/security.md)
    BAD_SIGNATURE = "bad_signature"  # with a signing key: a signature that does not match it
    REPLAYED = "replayed"  # with a signing key: a timestamp not newer than its stream's last


def _no_ignores() -> dict[str, int]:
    return {reason.value: 0 for reason in Ignored}


#: MAV_RESULT value -> its name without the prefix, as counted in ``command_results``.
RESULT_NAMES = {
    getattr(mavlink, name): name.removeprefix("MAV_RESULT_")
    for name in dir(mavlink)
    if name.startswith("MAV_RESULT_") and name != "MAV_RESULT_ENUM_END"
}


@dataclass(frozen=True)
class BridgeEvent:
    """Something worth telling a person: a mode change, a timeout, a clamp, an ignored message."""

    time_s: float
    vehicle: str  # "" for the bridge itself
    kind: str
    text: str


@dataclass
class BridgeCounters:
    """What came in and went out (the module docstring names every counter)."""

    attitude_targets_received: int = 0
    attitude_targets_flown: int = 0
    roll_limited: int = 0
    commands_received: int = 0
    command_results: dict[str, int] = field(default_factory=dict)
    mode_changes: int = 0
    ignored: dict[str, int] = field(default_factory=_no_ignores)
    telemetry_sent: int = 0
    telemetry_sent_by_type: dict[str, int] = field(default_factory=dict)
    heartbeats_received: int = 0
    datagrams_received: int = 0
    datagrams_sent: int = 0
    send_errors: int = 0
    lockstep_answers: int = 0
    lockstep_timeouts: int = 0
    lockstep_unwaited: int = 0  # ticks not waited for, the client having gone silent
    link: LinkCounts = field(default_factory=LinkCounts)
    link_in_flight_at_end: dict[str, int] = field(default_factory=lambda: {"uplink": 0, "downlink": 0})
    packets_signed: int = 0
    packets_verified: int = 0

    def ignore(self, reason: Ignored) -> None:
        """Count one thing ignored for ``reason``."""
        self.ignored[reason.value] += 1

    def result(self, result: int) -> None:
        """Count one COMMAND_ACK result (a MAV_RESULT value)."""
        name = RESULT_NAMES.get(result, str(result))
        self.command_results[name] = self.command_results.get(name, 0) + 1


@dataclass
class BridgeResult:
    """The outcome of ``Bridge.run``; also written as bridge.json.

    failsafe_s: per vehicle, the simulated seconds flown on its own: out of GUIDED, or in
    GUIDED without a SET_ATTITUDE_TARGET for GUIDED_TIMEOUT (before the first target, the
    run's start counts as one); failsafe_entries: how often each vehicle passed into that
    state (:mod:`sitl.arduplane.failsafe`). A vehicle commanded within GUIDED_TIMEOUT of the
    start and every tick after has 0 s; both are of the mission's duration, not of the ticks
    flown past it for the mission's end. final_modes: each vehicle's flight mode when the
    run ended; end_s: simulated seconds flown past the mission's duration for its end
    (BridgeConfig.end_mode), included in sim_time_s.
    """

    sim_time_s: float
    wall_time_s: float
    ticks: int
    counters: BridgeCounters
    failsafe_s: dict[str, float]
    failsafe_entries: dict[str, int]
    events: list[BridgeEvent]
    final_modes: dict[str, str] = field(default_factory=dict)
    end_s: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)
