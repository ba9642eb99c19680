"""Faults injected into a run: what happens to which aircraft, from when to when
(docs/links-and-faults.md). A mission's ``[[faults]]`` and ``--fault`` give them.

- ``link_lost``: nothing in or out: the aircraft's radio blocks both directions.
- ``telemetry_lost``: the downlink is blocked; commands still arrive.
- ``commands_lost``: the uplink is blocked (``--mute NAME@START-END`` is short for it).
- ``mode_change``: at the start the aircraft is switched to ``mode`` (RTL or LOITER) as a
  ground station would switch it; at the end it is switched back to GUIDED, handed back.
- ``engine_out``: the engine fails at the start (``Vehicle.set_engine_failed(True)``) and
  is restored at the end.

A fault is active for start_s <= t < end_s (to the end of the run without an end_s).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING, Protocol, cast

from sitl.bridge.radio import Direction

if TYPE_CHECKING:
    from sitl.bridge.outcome import BridgeCounters
    from sitl.bridge.reports import Reporter
    from sitl.bridge.system import HostedSystem


class FaultKind(StrEnum):
    """The kinds of fault; the values are the mission's and the command line's names."""

    LINK_LOST = "link_lost"
    TELEMETRY_LOST = "telemetry_lost"
    COMMANDS_LOST = "commands_lost"
    MODE_CHANGE = "mode_change"
    ENGINE_OUT = "engine_out"


#: The modes a ``mode_change`` fault may switch an aircraft to, and the default.
FAULT_MODES = ("RTL", "LOITER")
DEFAULT_FAULT_MODE = "RTL"
#: Which radio directions each link fault blocks.
BLOCKS = {
    FaultKind.LINK_LOST: (Direction.UPLINK, Direction.DOWNLINK),
    FaultKind.TELEMETRY_LOST: (Direction.DOWNLINK,),
    FaultKind.COMMANDS_LOST: (Direction.UPLINK,),
}
_EPSILON_S = 1e-9  # tick times are k / rate


@dataclass(frozen=True)
class Fault:
    """One fault: ``kind`` hits ``vehicle`` from ``start_s`` to ``end_s`` (None: the run's
    end), s of simulation time; ``mode`` only for a mode change (default RTL)."""

    vehicle: str
    kind: FaultKind
    start_s: float
    end_s: float | None = None
    mode: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "kind", FaultKind(self.kind))
        if not (isinstance(self.start_s, (int, float)) and math.isfinite(self.start_s) and self.start_s >= 0):
            raise ValueError(f"fault start_s must be a finite number >= 0, got {self.start_s!r}")
        if self.end_s is not None and not (math.isfinite(self.end_s) and self.end_s > self.start_s):
            raise ValueError(f"fault end_s must be after start_s ({self.start_s:g}), got {self.end_s!r}")
        if self.mode is not None and self.kind is not FaultKind.MODE_CHANGE:
            raise ValueError(f"only a mode_change fault takes a mode, not {self.kind.value}")
        if self.kind is FaultKind.MODE_CHANGE:
            mode = DEFAULT_FAULT_MODE if self.mode is None else self.mode
            if mode not in FAULT_MODES:
                raise ValueError(f"a mode_change fault switches to one of {', '.join(FAULT_MODES)}, got {mode!r}")
            object.__setattr__(self, "mode", mode)

    def active(self, time_s: float) -> bool:
        """Whether the fault holds at ``time_s``."""
        started = time_s >= self.start_s - _EPSILON_S
        return started and (self.end_s is None or time_s < self.end_s - _EPSILON_S)

    @property
    def shown(self) -> str:
        """The fault as ``--fault`` writes it."""
        kind = self.kind.value if self.mode is None else f"{self.kind.value}={self.mode}"
        end = "" if self.end_s is None else f"-{self.end_s:g}"
        return f"{self.vehicle}:{kind}@{self.start_s:g}{end}"


def parse_fault(text: str) -> Fault:
    """``NAME:KIND[=MODE]@START[-END]`` (``--fault``), seconds; ValueError saying what was expected."""
    expected = f"expected NAME:KIND[=MODE]@START[-END] with KIND one of {', '.join(FaultKind)}, got {text!r}"
    name, sep, rest = text.rpartition(":")
    what, at, window = rest.partition("@")
    kind, _, mode = what.partition("=")
    if not (name and sep and at and kind in set(FaultKind)):
        raise ValueError(expected)
    start, dash, end = window.partition("-")
    try:
        start_s, end_s = float(start), float(end) if dash else None
        return Fault(name, FaultKind(kind), start_s, end_s, mode or None)
    except ValueError as error:
        raise ValueError(f"{expected}: {error}") from None


def parse_mute(text: str) -> Fault:
    """``NAME@START-END`` (``--mute``): a ``commands_lost`` fault."""
    name, at, window = text.rpartition("@")
    if not (name and at and "-" in window):
        raise ValueError(f"expected NAME@START-END (seconds), got {text!r}")
    return parse_fault(f"{name}:{FaultKind.COMMANDS_LOST.value}@{window}")


def fault_problems(faults: Sequence[Fault], flown: Sequence[str], duration_s: float) -> list[tuple[int, str, str]]:
    """What is wrong with ``faults`` in a run of ``flown`` vehicles lasting ``duration_s``:
    (fault index, key, why) for each problem."""
    problems = []
    for k, fault in enumerate(faults):
        if fault.vehicle not in flown:
            problems.append((k, "vehicle", f"expected a flown vehicle ({', '.join(flown)}), got {fault.vehicle!r}"))
        if math.isfinite(duration_s) and fault.start_s >= duration_s:
            why = f"expected a start before the run ends ({duration_s:g} s), got {fault.start_s:g}"
            problems.append((k, "start_s", why))
        if math.isfinite(duration_s) and fault.end_s is not None and fault.end_s > duration_s + _EPSILON_S:
            problems.append((k, "end_s", f"expected an end by the run's end ({duration_s:g} s), got {fault.end_s:g}"))
        for j in range(k):
            other = faults[j]
            if (other.vehicle, other.kind) == (fault.vehicle, fault.kind) and _overlap(other, fault):
                why = f"overlaps fault {j} ({other.shown}): one {fault.kind.value} of {fault.vehicle} at a time"
                problems.append((k, "start_s", why))
    return problems


def _overlap(a: Fault, b: Fault) -> bool:
    a_end = math.inf if a.end_s is None else a.end_s
    b_end = math.inf if b.end_s is None else b.end_s
    return a.start_s < b_end and b.start_s < a_end


class _EngineFailable(Protocol):
    def set_engine_failed(self, failed: bool) -> None: ...


#: (system, mode name) -> switch the system's flight mode as a ground station's SET_MODE would.
SwitchMode = Callable[["HostedSystem", str], None]
#: (time s, system, event kind, text) -> record an event.
Record = Callable[[float, "HostedSystem", str, str], None]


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
    from sitl.bridge.commands import change_mode
    from sitl.bridge.modes import mode_name, mode_named
    from sitl.bridge.telemetry import heartbeat_fields
    from sitl.wire.dialect import mavlink

    before = system.mode
    if change_mode(system, int(mode_named(name))).mode_changed:
        counters.mode_changes += 1
        reporter.record(time_s, system, "mode", f"mode {mode_name(before)} -> {mode_name(system.mode)}")
        system.pending.append(mavlink.MAVLink_heartbeat_message(*heartbeat_fields(int(system.mode))))
