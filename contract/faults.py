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
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum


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
