"""One aircraft's session with its autopilot: handshake, parameters, mode, acknowledgements.

At start the session waits for the autopilot's HEARTBEAT (which also says which output
dialect it speaks, :func:`guidance.dialects.registry.dialect_for`), reads the parameters that give
its roll and airspeed limits, asks for the streams the guidance reads and for its EKF
origin (GPS_GLOBAL_ORIGIN: no two autopilots' LOCAL_POSITION_NED share one) and waits for
them, then asks for the mode that takes external commands (GUIDED on ArduPlane) and checks the
answer. Nothing is commanded before that, and an aircraft that will not go raises a
:class:`HandshakeError` that names it.

Time is the caller's: simulation time when the endpoint runs lockstep (so the handshake
happens inside the ticks and repeats exactly), the guidance's own clock otherwise.

The mode is always asked for explicitly, even from an aircraft already in it: control is
handed to the peer that selects it, never taken by speaking first.

Once commandable, the session watches the HEARTBEAT: if someone else takes the aircraft out
of that mode (a ground station choosing RTL or LOITER), it is released: the guidance stops
commanding it and does not ask for the mode while it is elsewhere. When someone puts it
back in that mode, the session asks for the mode once more (so control is handed back
explicitly) and commands it again once that is answered; a refusal then leaves it released
(never an error: the aircraft is flying), until it leaves the mode and comes back again.
"""

from __future__ import annotations

from collections import defaultdict, deque
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

from contract import EkfOrigin
from contract.wire import AUTOPILOT_COMPONENT, mavlink
from guidance.dialects import Limits, OutputDialect, Packet, Target, UnsupportedAutopilotError, dialect_for

#: A HEARTBEAT out of the commanded mode within this long (s) of the answer that put the
#: aircraft in it was sent before the change: over a late link it comes after the
#: COMMAND_ACK (both are as late, and the HEARTBEAT went first). One HEARTBEAT period.
MODE_SETTLE_S = 1.0
#: ``formation guide``'s exit code when an aircraft cannot be flown (a handshake that failed).
COULD_NOT_FLY_EXIT_CODE = 4
_RESULTS = mavlink.enums["MAV_RESULT"]
_ACCEPTED = mavlink.MAV_RESULT_ACCEPTED


def result_name(result: int) -> str:
    """``ACCEPTED``, ``FAILED``, ... for a MAV_RESULT value."""
    return _RESULTS[result].name.removeprefix("MAV_RESULT_") if result in _RESULTS else str(result)


def command_name(command: int) -> str:
    """``GUIDED_CHANGE_SPEED``, ``DO_SET_MODE``, ... for a MAV_CMD value."""
    commands = mavlink.enums["MAV_CMD"]
    return commands[command].name.removeprefix("MAV_CMD_") if command in commands else str(command)


class Phase(StrEnum):
    """Where a session is: waiting for a HEARTBEAT, reading parameters and streams, asking
    for the mode, commanding, released by someone else, or ending (being switched to the
    end mode, :mod:`guidance.guide.ending`)."""

    HEARTBEAT = "heartbeat"
    CONFIGURE = "configure"
    ENGAGE = "engage"
    COMMANDING = "commanding"
    RELEASED = "released"
    ENDING = "ending"


class HandshakeError(RuntimeError):
    """An aircraft that cannot be flown: no heartbeat, missing parameters, streams or EKF
    origin, or a mode it will not enter. The message names it."""


@dataclass(frozen=True)
class Timing:
    """Handshake timing, s of the session's clock: requests are repeated every retry_s;
    heartbeat_timeout_s to hear the autopilot, step_timeout_s for each later step;
    engage_attempts refusals of the mode before giving up; ack_timeout_s for any COMMAND_ACK.

    step_timeout_s is 30 retries: over a link that loses 40 % each way a request and its
    answer both arrive 36 % of the time, so a parameter is still unread after 30 retries
    with odds 0.64^30, about 1.5e-6 (after 10, 1.2 %: a run in ten refused)."""

    retry_s: float = 1.0
    heartbeat_timeout_s: float = 30.0
    step_timeout_s: float = 30.0
    engage_attempts: int = 3
    ack_timeout_s: float = 2.0


@dataclass(frozen=True)
class Ack:
    """A COMMAND_ACK matched to a command this session sent (result None: none came in time)."""

    command: int
    result: int | None


@dataclass
class AckBook:
    """Commands awaiting their COMMAND_ACK (ArduPilot answers each command in order) and the
    results so far, counted by command and result name."""

    pending: dict[int, deque[float]] = field(default_factory=lambda: defaultdict(deque))
    counts: dict[str, dict[str, int]] = field(default_factory=dict)

    def expect(self, command: int, sent_s: float) -> None:
        self.pending[command].append(sent_s)

    def resolve(self, command: int, result: int) -> Ack | None:
        """The answer to the oldest such command, or None if none was awaited (someone else's)."""
        queue = self.pending.get(command)
        if not queue:
            return None
        queue.popleft()
        self._count(command, result_name(result))
        return Ack(command, result)

    def expire(self, now_s: float, timeout_s: float) -> list[Ack]:
        """The commands unanswered for ``timeout_s``, given up on."""
        lost = []
        for command, queue in self.pending.items():
            while queue and now_s - queue[0] >= timeout_s:
                queue.popleft()
                self._count(command, "unacknowledged")
                lost.append(Ack(command, None))
        return lost

    def failures(self) -> int:
        """Commands answered with anything but ACCEPTED, or not answered."""
        return sum(n for results in self.counts.values() for name, n in results.items() if name != "ACCEPTED")

    def _count(self, command: int, outcome: str) -> None:
        results = self.counts.setdefault(command_name(command), {})
        results[outcome] = results.get(outcome, 0) + 1


class AutopilotSession:
    """The handshake and mode watch of aircraft ``name`` (MAVLink system ``system_id``).

    mav: the guidance's encoder (its system, component and sequence). stream_rates_hz: the
    message ids the guidance reads and the rate it asks for each. optional_rates_hz: ids it
    asks for the same way but does not wait for (nor asks again by stream group).
    """

    def __init__(
        self,
        name: str,
        system_id: int,
        mav: mavlink.MAVLink,
        stream_rates_hz: Mapping[int, float],
        timing: Timing = Timing(),
        optional_rates_hz: Mapping[int, float] | None = None,
    ) -> None:
        self.name = name
        self.system_id = system_id
        self._mav = mav
        self._rates_hz = dict(stream_rates_hz)
        self._optional_hz = {k: v for k, v in (optional_rates_hz or {}).items() if k not in self._rates_hz}
        self.timing = timing
        self.phase = Phase.HEARTBEAT
        self.dialect: OutputDialect | None = None
        self.target = Target(system_id, AUTOPILOT_COMPONENT)
        self.mode: int | None = None
        self.limits: Limits | None = None
        self.acks = AckBook()
        # (time, mode) when someone else last took it: the time of the first poll that saw it
        self.released: tuple[float, str] | None = None
        self._released_to: str | None = None
        self.reengaged: list[float] = []  # when it was commanded again after a release, s
        self._reengaging = False
        self._engage_asked = False
        self.parameter_values: dict[str, float] = {}  # by parameter name, as read
        #: The autopilot's EKF origin, the last GPS_GLOBAL_ORIGIN (None before one); how often
        #: it changed after the first (an EKF origin reset), and malformed ones dropped.
        self.origin: EkfOrigin | None = None
        self.origin_changes = 0
        self.bad_origins = 0
        self._seen_streams: set[int] = set()
        self._refusal: str | None = None
        self._step_start_s: float | None = None
        self._last_request_s = -float("inf")
        self._attempts = 0
        self._streams_asked = 0
        self._streams_fallback_due = False
        self._streams_fallback_sent = False
        self._fallback_engage = False

    @property
    def commandable(self) -> bool:
        """Whether the guidance commands this aircraft now."""
        return self.phase is Phase.COMMANDING

    @property
    def taken(self) -> bool:
        """Whether the guidance holds this aircraft, or has asked for the commanded mode to:
        the aircraft the end of the flight switches to the end mode."""
        asking = self.phase is Phase.ENGAGE and self._engage_asked and self._refusal is None
        return self.phase is Phase.COMMANDING or asking

    def end(self, now_s: float) -> None:
        """Stop commanding and asking: the end of the flight has the aircraft from now on
        (its HEARTBEATs still update :attr:`mode`)."""
        self._enter(Phase.ENDING, now_s)

    def describe(self) -> str:
        return f"{self.name} (system {self.system_id})"

    # --- what comes in -------------------------------------------------------------------

    def on_message(self, message: Any, now_s: float) -> Ack | None:
        """Take one message from this aircraft's system; returns the COMMAND_ACK it resolved, if any."""
        kind = message.get_msgId()
        if kind == mavlink.MAVLINK_MSG_ID_HEARTBEAT:
            self._on_heartbeat(message, now_s)
        elif kind == mavlink.MAVLINK_MSG_ID_PARAM_VALUE:
            self.parameter_values[message.param_id] = float(message.param_value)
        elif kind == mavlink.MAVLINK_MSG_ID_COMMAND_ACK:
            return self._on_ack(message, now_s)
        elif kind == mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN:
            self._on_origin(message)
        elif kind in self._rates_hz:
            self._seen_streams.add(kind)
        return None

    def _on_heartbeat(self, heartbeat: Any, now_s: float) -> None:
        if heartbeat._header.srcComponent != self.target.component and self.dialect is not None:
            return  # another component of the same system (a camera, a gimbal)
        if self.dialect is None:
            if heartbeat.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
                return  # not an autopilot
            try:
                dialect = dialect_for(heartbeat)
            except UnsupportedAutopilotError as err:
                self._refusal = str(err)
                return
            self._refusal = dialect.refuses(heartbeat)
            if self._refusal is not None:
                return
            self.dialect = dialect
            self.target = Target(self.system_id, heartbeat._header.srcComponent)
            self._enter(Phase.CONFIGURE, now_s)
        if self.phase is Phase.ENDING:
            self.mode = heartbeat.custom_mode
            return
        was_commandable = self.mode is not None and self.dialect.is_commandable(self.mode)
        commandable = self.dialect.is_commandable(heartbeat.custom_mode)
        if self.phase is Phase.COMMANDING and not commandable and not self._overdue(now_s, MODE_SETTLE_S):
            return  # sent before the change it contradicts: a late link delivers it after the answer
        self.mode = heartbeat.custom_mode
        if self.phase is Phase.ENGAGE and commandable and self._engage_asked and self._refusal is None:
            self._commanding(now_s)
        elif self.phase is Phase.COMMANDING and not commandable:
            self._released_to = self.dialect.mode_name(heartbeat.custom_mode)
            self.released = None
            self._enter(Phase.RELEASED, now_s)
        elif self.phase is Phase.ENGAGE and self._reengaging and not commandable:
            self._reengaging = False  # taken away again before we had it back
            self._released_to = self.dialect.mode_name(heartbeat.custom_mode)
            self.released = None
            self._enter(Phase.RELEASED, now_s)
        elif self.phase is Phase.RELEASED and commandable and not was_commandable:
            self._released_to = None
            self._reengaging, self._engage_asked, self._attempts, self._refusal = True, False, 0, None
            self._enter(Phase.ENGAGE, now_s)

    def _on_origin(self, message: Any) -> None:
        try:
            origin = EkfOrigin(int(message.latitude), int(message.longitude), int(message.altitude))
        except ValueError:
            self.bad_origins += 1  # a latitude beyond the poles: no origin to place anything about
            return
        if self.origin is not None and origin != self.origin:
            self.origin_changes += 1
        self.origin = origin

    def _commanding(self, now_s: float) -> None:
        if self._reengaging:
            self.reengaged.append(now_s)
        self._reengaging = False
        self._enter(Phase.COMMANDING, now_s)

    def _on_ack(self, ack: Any, now_s: float) -> Ack | None:
        if ack.target_system not in (0, self._mav.srcSystem) or ack.result == mavlink.MAV_RESULT_IN_PROGRESS:
            return None
        resolved = self.acks.resolve(ack.command, ack.result)
        if resolved is None or self.dialect is None:
            return resolved
        if ack.command == mavlink.MAV_CMD_DO_SET_MODE and self.phase is Phase.ENGAGE:
            if ack.result == _ACCEPTED:  # ArduPilot answers once the mode has changed
                self._commanding(now_s)
            elif ack.result == mavlink.MAV_RESULT_UNSUPPORTED:
                self._fallback_engage = True
            else:
                self._refusal = f"refused {self._wanted_mode()} ({result_name(ack.result)})"
        elif ack.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL and ack.result != _ACCEPTED:
            self._streams_fallback_due = not self._streams_fallback_sent  # older firmware: ask by stream group
            self._streams_fallback_sent = True
        return resolved

    # --- what goes out -------------------------------------------------------------------

    def poll(self, now_s: float) -> list[Packet]:
        """The handshake's requests due at ``now_s``; raises HandshakeError when a step fails."""
        if self._step_start_s is None:
            self._step_start_s = now_s
        if self._released_to is not None and self.released is None:
            self.released = (now_s, self._released_to)
        if self.phase is Phase.HEARTBEAT:
            self._check_heartbeat(now_s)
            return []
        if self.phase is Phase.CONFIGURE:
            return self._configure(now_s)
        if self.phase is Phase.ENGAGE:
            try:
                return self._engage(now_s)
            except HandshakeError:
                if not self._reengaging:
                    raise
                self._reengaging = False  # handed back but not to us: it stays someone else's
                self._enter(Phase.RELEASED, now_s)
        return []

    def expect(self, packets: list[Packet], now_s: float) -> None:
        """Note the commands among ``packets`` (about to be sent), to match their COMMAND_ACKs."""
        for packet in packets:
            if packet.acked_command is not None:
                self.acks.expect(packet.acked_command, now_s)

    def expire(self, now_s: float) -> list[Ack]:
        """Commands whose COMMAND_ACK did not come in time."""
        return self.acks.expire(now_s, self.timing.ack_timeout_s)

    def _enter(self, phase: Phase, now_s: float) -> None:
        self.phase = phase
        self._step_start_s = now_s
        self._last_request_s = -float("inf")

    def _overdue(self, now_s: float, timeout_s: float) -> bool:
        return self._step_start_s is not None and now_s - self._step_start_s >= timeout_s

    def _fail(self, why: str) -> HandshakeError:
        return HandshakeError(f"{self.describe()}: {why}")

    def _check_heartbeat(self, now_s: float) -> None:
        if self._refusal is not None:
            raise self._fail(f"cannot be flown: {self._refusal}")
        if self._overdue(now_s, self.timing.heartbeat_timeout_s):
            raise self._fail(f"no HEARTBEAT from its autopilot within {self.timing.heartbeat_timeout_s:g} s")

    def _configure(self, now_s: float) -> list[Packet]:
        assert self.dialect is not None
        missing = [q for q in self.dialect.parameters if not any(n in self.parameter_values for n, _ in q.names)]
        streams = [msg_id for msg_id in self._rates_hz if msg_id not in self._seen_streams]
        if not missing and not streams and self.origin is not None and self._streams_asked:
            self.limits = self._read_limits()
            self._enter(Phase.ENGAGE, now_s)
            return self._engage(now_s)
        if self._overdue(now_s, self.timing.step_timeout_s):
            absent = [f"parameter {' or '.join(n for n, _ in q.names)}" for q in missing]
            absent += [f"stream {mavlink.mavlink_map[i].msgname}" for i in streams]
            if self.origin is None:
                absent.append("GPS_GLOBAL_ORIGIN (its EKF origin, without which its LOCAL_POSITION_NED "
                              "cannot be placed)")
            raise self._fail(f"no {', no '.join(absent)} within {self.timing.step_timeout_s:g} s")
        packets: list[Packet] = []
        if self._streams_fallback_due:
            self._streams_fallback_due = False
            packets += self.dialect.request_streams_fallback(self._mav, self.target, self._rates_hz)
        if now_s - self._last_request_s >= self.timing.retry_s - 1e-9:
            self._last_request_s = now_s
            packets += [self.dialect.read_parameter(self._mav, self.target, n) for q in missing for n, _ in q.names]
            # at every retry: streams that already flow may be too slow, and a lost request
            # (for WIND, which is not waited for) would leave its stream at the default rate
            packets += self.dialect.request_streams(self._mav, self.target, self._rates_hz | self._optional_hz)
            if self.origin is None:
                packets += self.dialect.request_origin(self._mav, self.target)
            if self._streams_asked and streams:  # still silent after a retry: ask the older way too
                packets += self.dialect.request_streams_fallback(self._mav, self.target, self._rates_hz)
            self._streams_asked += 1
        self.expect(packets, now_s)
        return packets

    def _read_limits(self) -> Limits:
        assert self.dialect is not None
        values: dict[str, float] = {}
        for query in self.dialect.parameters:
            name, factor = next((n, f) for n, f in query.names if n in self.parameter_values)
            values[query.quantity] = self.parameter_values[name] * factor
        try:
            return Limits(**values)
        except ValueError as err:
            raise self._fail(f"its parameters cannot be flown: {err}") from None

    def _engage(self, now_s: float) -> list[Packet]:
        assert self.dialect is not None
        if self._refusal is not None and self._attempts >= self.timing.engage_attempts:
            raise self._fail(f"{self._refusal} {self._attempts} times; it stays in {self._mode_now()}")
        if self._overdue(now_s, self.timing.step_timeout_s):
            raise self._fail(f"did not enter {self._wanted_mode()} within {self.timing.step_timeout_s:g} s; "
                             f"it stays in {self._mode_now()}")
        if now_s - self._last_request_s < self.timing.retry_s - 1e-9:
            return []
        self._last_request_s = now_s
        if self._fallback_engage:
            packets = self.dialect.engage_fallback(self._mav, self.target)
        else:
            packets = self.dialect.engage(self._mav, self.target, self._attempts)
            self._attempts += 1
        self._engage_asked = True
        self.expect(packets, now_s)
        return packets

    def _wanted_mode(self) -> str:
        return "the commanded mode" if self.dialect is None else self.dialect.commanded_mode

    def _mode_now(self) -> str:
        return "an unknown mode" if self.mode is None or self.dialect is None else self.dialect.mode_name(self.mode)
