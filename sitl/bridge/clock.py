"""How simulation time relates to wall time, and how many ticks a run has.

In lockstep the bridge waits at every tick for the client's answer, so a run goes as
fast as both ends can compute and repeats exactly; in real time it keeps pace with the
wall clock (times a speed-up) and never waits.

:class:`LockstepClock` and :class:`RealtimeClock` are the two policies behind one
interface (:class:`TickClock`): whether a tick's burst ends with a TIMESYNC, and how
incoming datagrams are served between one tick and the next.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from enum import IntEnum, StrEnum
from typing import Protocol

from contract import LOCKSTEP_SPIN_S, Clock

#: Longest single wait on the socket, wall seconds, so stop() is noticed promptly.
POLL_S = 0.1
#: After this many ticks in a row without an answer the client counts as gone: the
#: bridge stops waiting for it (its vehicles fly the failsafe) until it answers again.
FREE_RUN_AFTER_TIMEOUTS = 3
#: Datagrams handled at most per tick when real time is running late.
LATE_DRAIN_LIMIT = 1000


class Heard(IntEnum):
    """What a handled datagram held for the clock; a datagram counts as its largest."""

    NOTHING = 0
    LATE_ANSWER = 1  # the controller answering an earlier tick: it is alive
    ANSWER = 2  # this tick's lockstep answer, from the peer in control


class Timeout(StrEnum):
    """A lockstep tick that ended without its answer; the values are event kinds."""

    STARTUP = "startup_timeout"  # still waiting for the first answer
    ANSWER = "lockstep_timeout"


@dataclass(frozen=True)
class Wait:
    """How serving one tick went.

    unwaited: lockstep did not wait, the client having gone silent. missed: the
    timeout when no answer came (None when it came, or in real time). timeout_s: the
    wall seconds waited for it.
    """

    unwaited: bool = False
    missed: Timeout | None = None
    timeout_s: float = 0.0


class Inbox(Protocol):
    """The bridge's incoming side, as a clock serves it."""

    def handle_next(self, timeout_s: float, spin_s: float = 0.0) -> Heard | None:
        """Wait up to ``timeout_s`` wall seconds for one datagram and handle it; None if
        none came. spin_s: poll without sleeping this long first."""
        ...

    def stopping(self) -> bool:
        """True once the run has been asked to stop."""
        ...


class TickClock(Protocol):
    """A clock policy: what the loop calls at every tick."""

    @property
    def sends_timesync(self) -> bool:
        """Whether each tick's burst ends with ``TIMESYNC(tc1=0, ts1=t_k)``."""
        ...

    def start(self, wall_start_s: float) -> None:
        """The run starts now (``time.monotonic()`` seconds)."""
        ...

    def serve(self, tick: int, inbox: Inbox) -> Wait:
        """Handle incoming datagrams until tick ``tick`` may advance."""
        ...


class LockstepClock:
    """Waits at every tick for the client's answer, or a timeout.

    startup_timeout_s: wall seconds to wait for the first answer; answer_timeout_s:
    for every later one (and once the startup wait has passed). After
    :data:`FREE_RUN_AFTER_TIMEOUTS` missed ticks in a row it no longer waits, until the
    client answers again (even late).
    """

    sends_timesync = True

    def __init__(self, answer_timeout_s: float, startup_timeout_s: float) -> None:
        if not (answer_timeout_s > 0 and startup_timeout_s > 0):
            raise ValueError(f"lockstep timeouts must be positive, got {answer_timeout_s}, {startup_timeout_s}")
        self.answer_timeout_s = answer_timeout_s
        self.startup_timeout_s = startup_timeout_s
        self._waited_for_start = False
        self.silent_ticks = 0  # consecutive ticks without an answer

    def start(self, wall_start_s: float) -> None:
        pass

    def serve(self, tick: int, inbox: Inbox) -> Wait:
        """Handle datagrams until this tick's answer, or time out."""
        startup = not self._waited_for_start
        self._waited_for_start = True
        timeout_s = self.startup_timeout_s if startup else self.answer_timeout_s
        unwaited = self.silent_ticks >= FREE_RUN_AFTER_TIMEOUTS
        if unwaited:
            timeout_s = 0.0  # the client is gone: fly on (failsafe) without waiting, until it answers
        deadline_s = time.monotonic() + timeout_s
        while not inbox.stopping():
            remaining_s = deadline_s - time.monotonic()
            if remaining_s <= 0:
                break
            if self._answered(inbox.handle_next(min(remaining_s, POLL_S), spin_s=LOCKSTEP_SPIN_S)):
                return Wait(unwaited)
        while (heard := inbox.handle_next(0.0)) is not None:  # what came in meanwhile
            if self._answered(heard):
                return Wait(unwaited)
        if inbox.stopping():
            return Wait(unwaited)
        self.silent_ticks += 1
        return Wait(unwaited, Timeout.STARTUP if startup else Timeout.ANSWER, timeout_s)

    def _answered(self, heard: Heard | None) -> bool:
        if heard is None or heard is Heard.NOTHING:
            return False
        self.silent_ticks = 0  # any answer, even a late one, shows the client is alive
        return heard is Heard.ANSWER


class RealtimeClock:
    """Keeps pace with the wall clock: tick k ends at k + 1 ticks of wall time / speedup
    after the start, and never waits for the client."""

    sends_timesync = False

    def __init__(self, tick_s: float, speedup: float) -> None:
        if not (tick_s > 0 and speedup > 0):
            raise ValueError(f"tick and speed-up must be positive, got {tick_s}, {speedup}")
        self.tick_s = tick_s
        self.speedup = speedup
        self._wall_start_s: float | None = None

    def start(self, wall_start_s: float) -> None:
        self._wall_start_s = wall_start_s

    def serve(self, tick: int, inbox: Inbox) -> Wait:
        """Handle datagrams until the wall clock reaches the next tick."""
        if self._wall_start_s is None:
            raise RuntimeError("a real-time clock serves ticks only once started")
        deadline_wall_s = self._wall_start_s + (tick + 1) * self.tick_s / self.speedup
        while not inbox.stopping():
            remaining_s = deadline_wall_s - time.monotonic()
            if remaining_s <= 0:
                break
            inbox.handle_next(min(remaining_s, POLL_S))
        for _ in range(LATE_DRAIN_LIMIT):  # what arrived while we were late, without waiting
            if inbox.handle_next(0.0) is None:
                break
        return Wait()


def tick_clock(
    policy: Clock, tick_s: float, speedup: float, answer_timeout_s: float, startup_timeout_s: float
) -> TickClock:
    """The clock of ``policy``; tick_s and speedup set real time's pace, the timeouts
    (wall seconds) lockstep's waits."""
    if policy is Clock.LOCKSTEP:
        return LockstepClock(answer_timeout_s, startup_timeout_s)
    return RealtimeClock(tick_s, speedup)
