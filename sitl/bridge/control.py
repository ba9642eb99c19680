"""Control of each aircraft, and of the lockstep clock (docs/mavlink.md, docs/security.md).

Control of an aircraft belongs to the peer that last selected GUIDED for it (SET_MODE,
MAV_CMD_DO_SET_MODE, or a DO_REPOSITION that switches to GUIDED), and only that peer's
attitude and position targets and steering commands are taken while it is in GUIDED. A
peer taking the aircraft out of GUIDED hands control over explicitly: nobody holds it
until someone selects GUIDED again, who then holds it. Nothing is grabbed by speaking
first: an aircraft that starts in GUIDED is held by nobody. A mode change the bridge
makes itself (a fault it injects) goes around :mod:`sitl.bridge.inbound` and keeps the
holder: :meth:`ControlOwnership.restore` puts one back if a caller needs to.

The lockstep answer is the clock, not control: it needs no hold on any aircraft, and
answering it never lets a peer steer. The first peer whose answer came keeps the clock;
another's answers count only while every vehicle flies on its own (the clock's peer has
gone quiet), so a restarted client can take the clock over.
"""

from __future__ import annotations

from collections.abc import Callable

from contract.wire import Address


class ControlOwnership:
    """Who steers each system (by MAVLink system id) and who answers the clock.

    ``all_in_failsafe`` tells whether every hosted vehicle flies on its own right now
    (:mod:`sitl.arduplane.failsafe`), which frees the clock for another peer."""

    def __init__(self, all_in_failsafe: Callable[[], bool]) -> None:
        self._all_in_failsafe = all_in_failsafe
        self._holders: dict[int, Address] = {}
        self._clock: Address | None = None

    def holder(self, system_id: int) -> Address | None:
        """The peer that steers system ``system_id``, None if nobody does."""
        return self._holders.get(system_id)

    def holds(self, system_id: int, address: Address) -> bool:
        """True if ``address`` steers system ``system_id``."""
        return self._holders.get(system_id) == address

    def selected_guided(self, system_id: int, address: Address) -> None:
        """``address`` selected GUIDED for ``system_id`` (accepted): it steers it from now on."""
        self._holders[system_id] = address

    def released(self, system_id: int) -> None:
        """A peer took ``system_id`` out of GUIDED: nobody steers it until GUIDED is selected again."""
        self._holders.pop(system_id, None)

    def restore(self, system_id: int, address: Address | None) -> None:
        """Put back ``address`` as the holder of ``system_id`` (None: nobody), e.g. after the
        bridge's own mode change went through a path that released it."""
        if address is None:
            self._holders.pop(system_id, None)
        else:
            self._holders[system_id] = address

    @property
    def clock(self) -> Address | None:
        """The peer whose lockstep answers advance the clock, None before any answered."""
        return self._clock

    def may_clock(self, address: Address) -> bool:
        """True if a lockstep answer from ``address`` may advance the clock; changes nothing."""
        return self._clock is None or address == self._clock or self._all_in_failsafe()

    def claim_clock(self, address: Address) -> None:
        """``address`` answers the clock from now on; only when :meth:`may_clock`."""
        if not self.may_clock(address):
            raise PermissionError(f"{address} may not take the clock from {self._clock}")
        self._clock = address
