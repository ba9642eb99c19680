"""Faults acted out on the hosted aircraft: each fault of the run (:mod:`contract.faults`
says what a fault is) started and ended at its times, the radio directions a link fault
blocks, and a mode switched as a ground station would switch it."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol, cast

from contract import Direction, Fault, FaultKind
from contract.wire import mavlink, mode_name, mode_named
from sitl.arduplane import HostedSystem, change_mode, heartbeat_fields
from sitl.bridge.reports import Reporter
from sitl.records import BridgeCounters

#: Which radio directions each link fault blocks.
BLOCKS = {
    FaultKind.LINK_LOST: (Direction.UPLINK, Direction.DOWNLINK),
    FaultKind.TELEMETRY_LOST: (Direction.DOWNLINK,),
    FaultKind.COMMANDS_LOST: (Direction.UPLINK,),
}
_EPSILON_S = 1e-9  # tick times are k / rate


class _EngineFailable(Protocol):
    def set_engine_failed(self, failed: bool) -> None: ...


#: (system, mode name) -> switch the system's flight mode as a ground station's SET_MODE would.
SwitchMode = Callable[[HostedSystem, str], None]
#: (time s, system, event kind, text) -> record an event.
Record = Callable[[float, HostedSystem, str, str], None]


class FaultSchedule:
    """The faults of a run over vehicles ``names`` (index i is system i + 1)."""

    def __init__(self, faults: Sequence[Fault], names: Sequence[str]) -> None:
        index = {n: i for i, n in enumerate(names)}
        unknown = [f.vehicle for f in faults if f.vehicle not in index]
        if unknown:
            raise ValueError(f"faults name vehicles that are not hosted: {', '.join(unknown)}")
        self.faults = tuple(faults)
        self._index = [index[f.vehicle] for f in self.faults]
        self._started = [False] * len(self.faults)
        # the link faults of each (vehicle, direction): a radio asks for every packet
        self._blocking: dict[tuple[int, Direction], list[Fault]] = {}
        for i, fault in zip(self._index, self.faults, strict=True):
            for direction in BLOCKS.get(fault.kind, ()):
                self._blocking.setdefault((i, direction), []).append(fault)
        self._ended = [False] * len(self.faults)

    def blocked(self, index: int, direction: Direction, time_s: float) -> bool:
        """Whether a fault blocks vehicle ``index``'s ``direction`` at ``time_s``."""
        faults = self._blocking.get((index, direction))
        return faults is not None and any(f.active(time_s) for f in faults)

    def step(self, time_s: float, systems: Sequence[HostedSystem], switch: SwitchMode, record: Record) -> None:
        """Start and end the faults due by ``time_s``: act on the aircraft and record each."""
        for k, fault in enumerate(self.faults):
            system = systems[self._index[k]]
            if not self._started[k] and time_s >= fault.start_s - _EPSILON_S:
                self._started[k] = True
                until = "the end" if fault.end_s is None else f"{fault.end_s:g} s"
                record(time_s, system, "fault_start", f"{fault.kind.value} until {until}")
                self._act(fault, system, True, switch)
            if (self._started[k] and not self._ended[k] and fault.end_s is not None
                    and time_s >= fault.end_s - _EPSILON_S):
                self._ended[k] = True
                record(time_s, system, "fault_end", f"{fault.kind.value} ends")
                self._act(fault, system, False, switch)

    @staticmethod
    def _act(fault: Fault, system: HostedSystem, starting: bool, switch: SwitchMode) -> None:
        if fault.kind is FaultKind.MODE_CHANGE:
            assert fault.mode is not None  # set by Fault
            switch(system, fault.mode if starting else "GUIDED")
        elif fault.kind is FaultKind.ENGINE_OUT:
            cast(_EngineFailable, system.vehicle).set_engine_failed(starting)


def switch_mode(system: HostedSystem, name: str, time_s: float, counters: BridgeCounters, reporter: Reporter) -> None:
    """Switch ``system`` to flown mode ``name`` at ``time_s`` as a ground station's SET_MODE
    would (``Plane::set_mode``): counted and told like any mode change, with a HEARTBEAT in
    the next burst at once."""
    before = system.mode
    if change_mode(system, int(mode_named(name))).mode_changed:
        counters.mode_changes += 1
        reporter.record(time_s, system, "mode", f"mode {mode_name(before)} -> {mode_name(system.mode)}")
        system.pending.append(mavlink.MAVLink_heartbeat_message(*heartbeat_fields(int(system.mode))))
