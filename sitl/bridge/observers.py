"""Who watches a run: tick observers (the truth recorder, a live viewer) and the fan-out
that calls them."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, TypeGuard, runtime_checkable

from aircraft import VehicleCommand, VehicleState


@runtime_checkable
class TickObserver(Protocol):
    """Sees every tick and event of a run (the truth recorder, a live viewer).

    An observer may also be a :class:`CommandObserver` or a :class:`ModeObserver`: it is
    then shown every vehicle's requested command, or flight mode, just before each
    ``on_tick``. Observers without those hooks cost nothing extra.
    """

    def on_tick(self, time_s: float, states: Sequence[VehicleState], failsafe: Sequence[bool]) -> None: ...

    def on_event(self, time_s: float, vehicle: str, kind: str, text: str) -> None: ...

    def close(self) -> None: ...


class CommandObserver(Protocol):
    """The optional hook of a tick observer."""

    def on_commands(self, time_s: float, requests: Sequence[VehicleCommand]) -> None:
        """Every vehicle's last requested command (before clamping; the flown one is
        ``state.flown``), just before the ``on_tick`` of ``time_s``. A bank command's
        ``turn_rate_rps`` is its coordinated-turn equivalent g tan(bank) / v at the
        requested airspeed (the vehicle is given 0.0 there, which it ignores)."""
        ...


class ModeObserver(Protocol):
    """The optional hook of a tick observer that follows flight modes."""

    def on_modes(self, time_s: float, modes: Sequence[int]) -> None:
        """Every vehicle's ArduPlane mode number, just before the ``on_tick`` of ``time_s``."""
        ...


def observes_commands(observer: object) -> TypeGuard[CommandObserver]:
    """True if ``observer`` has an ``on_commands`` hook."""
    return callable(getattr(observer, "on_commands", None))


def observes_modes(observer: object) -> TypeGuard[ModeObserver]:
    """True if ``observer`` has an ``on_modes`` hook."""
    return callable(getattr(observer, "on_modes", None))


class Observers:
    """Fan-out to tick observers, in order. Those given here are closed by :meth:`close`;
    those added with :meth:`watch` are closed by whoever made them."""

    def __init__(self, observers: Sequence[TickObserver]) -> None:
        self._owned: list[TickObserver] = list(observers)
        self._all: list[TickObserver] = list(observers)
        self._commands: list[CommandObserver] = [o for o in observers if observes_commands(o)]
        self._modes: list[ModeObserver] = [o for o in observers if observes_modes(o)]

    def watch(self, observer: TickObserver) -> None:
        """Show ``observer`` the rest of the run too, after the others."""
        self._all.append(observer)
        if observes_commands(observer):
            self._commands.append(observer)
        if observes_modes(observer):
            self._modes.append(observer)

    @property
    def wants_commands(self) -> bool:
        """True if any observer has an ``on_commands`` hook."""
        return bool(self._commands)

    def on_commands(self, time_s: float, requests: Sequence[VehicleCommand]) -> None:
        for observer in self._commands:
            observer.on_commands(time_s, requests)

    @property
    def wants_modes(self) -> bool:
        """True if any observer has an ``on_modes`` hook."""
        return bool(self._modes)

    def on_modes(self, time_s: float, modes: Sequence[int]) -> None:
        for observer in self._modes:
            observer.on_modes(time_s, modes)

    def on_tick(self, time_s: float, states: Sequence[VehicleState], failsafe: Sequence[bool]) -> None:
        for observer in self._all:
            observer.on_tick(time_s, states, failsafe)

    def on_event(self, time_s: float, vehicle: str, kind: str, text: str) -> None:
        for observer in self._all:
            observer.on_event(time_s, vehicle, kind, text)

    def close(self) -> None:
        for observer in self._owned:
            observer.close()
