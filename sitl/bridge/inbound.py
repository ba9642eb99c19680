"""Every message that comes in, handled as ArduPlane handles it, for the systems it is for.

``GCS_MAVLINK_Plane::handle_message`` (ArduPlane/GCS_MAVLink_Plane.cpp) and
``GCS_MAVLINK::handle_message`` (libraries/GCS_MAVLink/GCS_Common.cpp) decide what each
message does; :mod:`sitl.arduplane.attitude`, :mod:`sitl.arduplane.targets`,
:mod:`sitl.arduplane.commands` and :mod:`sitl.arduplane.housekeeping` do it. What is not acted on
is counted by :class:`~sitl.records.outcome.Ignored` reason.

Control (the bridge's rule, not ArduPlane's; :mod:`sitl.bridge.control`): each aircraft is
steered by the peer that last selected GUIDED for it. In GUIDED, another peer's attitude
and position targets are ignored as ``not_in_control`` and its steering commands
(:data:`~sitl.arduplane.commands.STEERING_COMMANDS`) answered MAV_RESULT_TEMPORARILY_REJECTED.
Mode changes, parameters and stream requests are taken from any peer allowed to speak
(with a signing key, only signed ones reach here: docs/security.md); a mode change out of
GUIDED is the explicit hand-over, after which nobody steers until GUIDED is selected again.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from contract.wire import Address, Mode, addressed, mavlink, mode_name, unsigned
from sitl.arduplane import (
    PARAMETER_TYPES,
    QUIET_TYPES,
    HostedSystem,
    commands,
    global_target,
    heartbeat_fields,
    local_target,
    mission_count,
    parameter_replies,
    read_attitude_target,
)
from sitl.bridge.control import ControlOwnership
from sitl.bridge.reports import Reporter
from sitl.records import BridgeCounters, Ignored


@dataclass
class TickTime:
    """The tick being served: simulation time, s; its TIMESYNC time, ns; its tlog stamp, us."""

    time_s: float = 0.0
    tick_ns: int = 0
    stamp_us: int = 0


#: Sends messages from a system to one peer (packed, counted and logged by the caller).
Reply = Callable[[HostedSystem, Sequence[mavlink.MAVLink_message], Address], None]
#: Sends stream packets of a system, by stream name, to one peer.
StreamReply = Callable[[HostedSystem, Sequence[str], Address], None]


class Inbound:
    """Handles incoming messages for ``systems``; ``tick`` is the tick being served."""

    def __init__(
        self,
        systems: Sequence[HostedSystem],
        counters: BridgeCounters,
        control: ControlOwnership,
        reporter: Reporter,
        reply: Reply,
        stream_reply: StreamReply,
        tick: TickTime,
    ) -> None:
        self._systems = systems
        self.counters = counters
        self._control = control
        self._reporter = reporter
        self._reply = reply
        self._stream_reply = stream_reply
        self._tick = tick
        self._handlers: dict[str, Callable[[mavlink.MAVLink_message, Address], None]] = {
            "SET_ATTITUDE_TARGET": self._attitude_target,
            "SET_POSITION_TARGET_LOCAL_NED": self._position_target,
            "SET_POSITION_TARGET_GLOBAL_INT": self._position_target,
            "COMMAND_INT": self._command,
            "COMMAND_LONG": self._command,
            "SET_MODE": self._set_mode,
            "REQUEST_DATA_STREAM": self._data_stream,
            "MISSION_REQUEST_LIST": self._mission,
            **dict.fromkeys(PARAMETER_TYPES, self._parameters),
        }

    def handle(self, message: mavlink.MAVLink_message, address: Address) -> None:
        """Act on one message from the peer at ``address`` (not TIMESYNC: the loop's)."""
        kind = message.get_type()
        handler = self._handlers.get(kind)
        if handler is not None:
            handler(message, address)
        elif kind == "HEARTBEAT":
            self.counters.heartbeats_received += 1
        elif kind == "BAD_DATA":
            self.counters.ignore(Ignored.GARBAGE)
        elif kind not in QUIET_TYPES:
            self.counters.ignore(Ignored.UNSUPPORTED)

    def _targets(self, message: mavlink.MAVLink_message) -> list[HostedSystem]:
        """The systems ``message`` is for (``wrong_target`` counted when none), its bytes
        (unsigned) in their tlogs."""
        ids = addressed(message, len(self._systems))
        if ids is None:
            self.counters.ignore(Ignored.WRONG_TARGET)
            return []
        systems = [self._systems[i - 1] for i in ids]
        for system in systems:
            if system.tlog is not None:
                # unsigned: the tlogs are the same with or without a key, and from run to run
                system.tlog.write(self._tick.stamp_us, unsigned(bytes(message.get_msgbuf())))
        return systems

    def _ignore(self, system: HostedSystem, kind: str, reasons: Sequence[Ignored]) -> None:
        for reason in reasons:
            self.counters.ignore(reason)
            self._reporter.report(self._tick.time_s, system, "ignored", f"{kind} ignored: {reason.value}",
                                  rate_limited=True, statustext=False)

    def _text(self, system: HostedSystem, severity: int, text: str) -> None:
        """A STATUSTEXT ArduPlane would send, in the system's next burst."""
        self._reporter.report(self._tick.time_s, system, "statustext", text, severity)

    # ---- GUIDED steering -----------------------------------------------------------

    def _attitude_target(self, message: mavlink.MAVLink_message, address: Address) -> None:
        for system in self._targets(message):
            self.counters.attitude_targets_received += 1
            autopilot = system.autopilot
            if autopilot.mode is not Mode.GUIDED:
                self._ignore(system, "SET_ATTITUDE_TARGET", [Ignored.NOT_GUIDED])
                continue
            target = read_attitude_target(message)
            reason = Ignored.NON_FINITE if not target.finite else Ignored.NO_ATTITUDE if target.empty else None
            if reason is None and not self._control.holds(system.system_id, address):
                reason = Ignored.NOT_IN_CONTROL
            if reason is not None:
                self._ignore(system, "SET_ATTITUDE_TARGET", [reason])
                continue
            self.counters.attitude_targets_flown += 1
            ignored, limited = autopilot.force(self._tick.time_s, target)
            self.counters.roll_limited += limited
            self._ignore(system, "SET_ATTITUDE_TARGET", ignored)

    def _position_target(self, message: mavlink.MAVLink_message, address: Address) -> None:
        kind = message.get_type()
        for system in self._targets(message):
            if system.mode is Mode.GUIDED and not self._control.holds(system.system_id, address):
                self._ignore(system, kind, [Ignored.NOT_IN_CONTROL])
                continue
            if kind == "SET_POSITION_TARGET_LOCAL_NED":
                ignored, text = local_target(system.autopilot, message)
            else:
                ignored, text = global_target(system.autopilot, message, system.home_alt_m)
            self._ignore(system, kind, ignored)
            if text is not None:
                self._text(system, mavlink.MAV_SEVERITY_WARNING if ignored else mavlink.MAV_SEVERITY_INFO, text)

    # ---- commands ------------------------------------------------------------------

    def _command(self, message: mavlink.MAVLink_message, address: Address) -> None:
        long = message.get_type() == "COMMAND_LONG"
        command = commands.command_from_long(message) if long else commands.command_from_int(message)
        for system in self._targets(message):
            self.counters.commands_received += 1
            if command is None:
                answer = commands.Answer(mavlink.MAV_RESULT_COMMAND_INT_ONLY)
            elif (command.command in commands.STEERING_COMMANDS and system.mode is Mode.GUIDED
                  and not self._control.holds(system.system_id, address)):
                answer = commands.Answer(mavlink.MAV_RESULT_TEMPORARILY_REJECTED, ignored=[Ignored.NOT_IN_CONTROL])
            else:
                before = system.mode
                answer = commands.handle(system, command)
                self._hand_over(system, address, answer, command.command == mavlink.MAV_CMD_DO_SET_MODE)
                if answer.mode_changed:
                    self._mode_changed(system, before)
            self._answer(system, message, message.command, answer, address)

    def _set_mode(self, message: mavlink.MAVLink_message, address: Address) -> None:
        for system in self._targets(message):
            self.counters.commands_received += 1
            before = system.mode
            answer = commands.set_mode(system, message.base_mode, message.custom_mode)
            self._hand_over(system, address, answer, True)
            if answer.mode_changed:
                self._mode_changed(system, before)
            # handle_set_mode drops the result: no COMMAND_ACK (older ArduPilot sent one)
            self.counters.result(answer.result)
            for severity, text in answer.texts:
                self._text(system, severity, text)

    def _answer(self, system: HostedSystem, message: mavlink.MAVLink_message, command: int,
                answer: commands.Answer, address: Address) -> None:
        """The COMMAND_ACK, then the replies and streams asked for, to the sender; texts for all."""
        self.counters.result(answer.result)
        ack = mavlink.MAVLink_command_ack_message(
            command, answer.result, 0, 0, message.get_srcSystem(), message.get_srcComponent()
        )
        self._reply(system, [ack, *answer.replies], address)
        if answer.streams:
            self._stream_reply(system, answer.streams, address)
        for severity, text in answer.texts:
            self._text(system, severity, text)
        self._ignore(system, "COMMAND", answer.ignored)

    def _hand_over(self, system: HostedSystem, address: Address, answer: commands.Answer, mode_request: bool) -> None:
        """Who steers ``system`` after ``address``'s accepted mode request (or a command that
        changed the mode): GUIDED selected, the requester; any other mode, nobody."""
        if answer.result != mavlink.MAV_RESULT_ACCEPTED or not (mode_request or answer.mode_changed):
            return
        if system.mode is Mode.GUIDED:
            self._control.selected_guided(system.system_id, address)
        else:
            self._control.released(system.system_id)

    def _mode_changed(self, system: HostedSystem, before: Mode) -> None:
        """Count and tell a mode change; like ArduPlane, a HEARTBEAT goes out at once (next burst)."""
        self.counters.mode_changes += 1
        text = f"mode {mode_name(before)} -> {mode_name(system.mode)}"
        self._reporter.record(self._tick.time_s, system, "mode", text)
        system.pending.append(mavlink.MAVLink_heartbeat_message(*heartbeat_fields(int(system.mode))))

    # ---- housekeeping --------------------------------------------------------------

    def _parameters(self, message: mavlink.MAVLink_message, address: Address) -> None:
        for system in self._targets(message):
            replies, text = parameter_replies(system.params, message)
            if replies:
                self._reply(system, replies, address)
            if text is not None:
                self._text(system, mavlink.MAV_SEVERITY_WARNING, text)

    def _mission(self, message: mavlink.MAVLink_message, address: Address) -> None:
        for system in self._targets(message):
            self._reply(system, [mission_count(message)], address)

    def _data_stream(self, message: mavlink.MAVLink_message, address: Address) -> None:
        for system in self._targets(message):
            system.schedule.request_data_stream(message.req_stream_id, message.req_message_rate, message.start_stop)


