"""The end of a flight: every aircraft the guidance flew is switched to the mission's end
mode (``[mission] on_end``: LOITER or RTL), so that none is left in GUIDED circling its
last guided point once its roll target lapses. ArduPilot's plane_follow.lua
(libraries/AP_Scripting/applets/plane_follow.lua) does the same when it loses its target:
it switches the follower to LOITER, or the mode it is configured with.

The request is the one that engaged GUIDED (:mod:`guidance.guide.autopilot`): MAV_CMD_DO_SET_MODE
as COMMAND_LONG, param1 = MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, param2 = the custom mode,
which ArduPlane answers ACCEPTED once the mode has changed, or FAILED
(``GCS_MAVLINK::_set_mode_common``, libraries/GCS_MAVLink/GCS_Common.cpp); an autopilot
that answers UNSUPPORTED is asked with SET_MODE, which it never acknowledges. It is sent
again every ``retry_s`` until answered ACCEPTED, up to ``engage_attempts`` times, and
each aircraft's outcome is settled (:class:`EndResult`):

- confirmed: its HEARTBEAT showed the mode after it was asked;
- accepted: answered ACCEPTED, but no HEARTBEAT showed it within ``ack_timeout_s``
  (one HEARTBEAT period is 1 s);
- refused: every attempt answered with something else (the last answer is kept);
- unanswered: no answer within ``ack_timeout_s`` of the last attempt.

Aircraft the guidance never took (still in their handshake) or that someone else took out
of GUIDED are not asked (``not_ours``); with ``on_end = "guided"`` nothing is sent
(``left``). Time is the caller's, as for the session.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from contract.wire import mavlink
from guidance.dialects import OutputDialect, Packet, Target
from guidance.guide.autopilot import Timing, result_name


class EndResult(StrEnum):
    """How one aircraft's end went (module docstring)."""

    CONFIRMED = "confirmed"
    ACCEPTED = "accepted"
    REFUSED = "refused"
    UNANSWERED = "unanswered"
    NOT_OURS = "not_ours"
    LEFT = "left"


class EndReason(StrEnum):
    """Why the guidance ended: the mission's duration, the simulator's end, a signal (or
    KeyboardInterrupt), nothing heard from any aircraft for the link timeout, or an
    aircraft that could not be flown."""

    MISSION = "mission"
    BRIDGE = "bridge"
    SIGNAL = "signal"
    LINK_LOST = "link_lost"
    ERROR = "error"  # an aircraft that could not be flown


@dataclass
class EndOutcome:
    """One aircraft's end, as guidance.json records it: the mode asked for (None: none), the
    result, attempts sent, when it settled (s of the guidance's clock), the last answer's
    name and the mode its last HEARTBEAT showed."""

    mode: str | None
    result: str | None = None
    attempts: int = 0
    settled_s: float | None = None
    answer: str | None = None
    heartbeat_mode: str | None = None


class AircraftEnd:
    """One aircraft's switch to ``mode_name`` (module docstring); ``step`` gives what to send."""

    def __init__(self, dialect: OutputDialect, target: Target, mode_name: str, timing: Timing, start_s: float) -> None:
        self.dialect = dialect
        self.target = target
        self.mode = dialect.mode_number(mode_name)
        self.timing = timing
        self.outcome = EndOutcome(mode_name)
        self._start_s = start_s
        self._last_sent_s = -float("inf")
        self._accepted_s: float | None = None
        self._fallback = False

    @property
    def settled(self) -> bool:
        return self.outcome.result is not None

    def step(self, mav: mavlink.MAVLink, now_s: float) -> list[Packet]:
        """The request due at ``now_s``, if any; settles the outcome when its time is up."""
        if self.settled:
            return []
        if self._accepted_s is not None:
            if now_s - self._accepted_s >= self.timing.ack_timeout_s - 1e-9:
                self._settle(EndResult.ACCEPTED, now_s)
            return []
        if self.outcome.attempts >= self.timing.engage_attempts:
            if now_s - self._last_sent_s >= self.timing.ack_timeout_s - 1e-9:
                refused = self.outcome.answer is not None and not self._fallback
                self._settle(EndResult.REFUSED if refused else EndResult.UNANSWERED, now_s)
            return []
        if now_s - self._last_sent_s < self.timing.retry_s - 1e-9:
            return []
        self._last_sent_s = now_s
        self.outcome.attempts += 1
        if self._fallback:
            return self.dialect.set_mode_fallback(mav, self.target, self.mode)
        return self.dialect.set_mode(mav, self.target, self.mode, self.outcome.attempts - 1)

    def on_ack(self, result: int, now_s: float) -> None:
        """A COMMAND_ACK to one of its DO_SET_MODE requests."""
        if self.settled:
            return
        self.outcome.answer = result_name(result)
        if result == mavlink.MAV_RESULT_ACCEPTED:
            self._accepted_s = now_s if self._accepted_s is None else self._accepted_s
        elif result == mavlink.MAV_RESULT_UNSUPPORTED and not self._fallback:
            self._fallback = True  # ask with SET_MODE at the next retry
            self._last_sent_s = -float("inf")

    def on_heartbeat(self, custom_mode: int, now_s: float) -> None:
        """Its autopilot's HEARTBEAT: the proof once it shows the mode."""
        self.outcome.heartbeat_mode = self.dialect.mode_name(custom_mode)
        if not self.settled and custom_mode == self.mode and self.outcome.attempts > 0:
            self._settle(EndResult.CONFIRMED, now_s)

    def give_up(self, now_s: float) -> None:
        """Settle now with what is known (the other end has gone)."""
        if not self.settled:
            self._settle(EndResult.ACCEPTED if self._accepted_s is not None else EndResult.UNANSWERED, now_s)

    def _settle(self, result: EndResult, now_s: float) -> None:
        self.outcome.result = result.value
        self.outcome.settled_s = now_s
