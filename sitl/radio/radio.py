"""The radio between each hosted aircraft and the ground: loss, latency and jitter per
direction and per vehicle, seeded, in simulation time (docs/links-and-faults.md).

Each aircraft has its own radio, with two directions:

- downlink (aircraft -> ground): every packet a hosted system sends, telemetry, texts
  and replies alike;
- uplink (ground -> aircraft): every message addressed to a hosted system.

Each packet is lost with probability ``loss``; a packet that gets through is delayed by
``latency_s`` plus a uniform draw in [0, ``jitter_s``], so jitter reorders packets. The
draws come from one random stream per (vehicle, direction), seeded from the mission's
``[link] seed``, the vehicle's name and the direction: adding a vehicle changes no other
vehicle's draws, and the same seed gives the same run. Every packet of a lossy or late
link takes two draws (loss, then jitter), whatever the verdict, so a fault that blocks a
packet does not shift the draws of the packets after it.

Delays are in simulation time and so quantised to the guidance tick: a downlink packet
sent at tick time t with delay d goes out in the first burst at or after t + d; an uplink
message that arrives during tick k with delay d is acted on at the first tick whose
command step is at or after t_k + d.

Faults (:mod:`sitl.bridge.faults`) block a direction outright while they last, judged at
the time a packet enters the radio: a downlink packet when sent, an uplink one when it
arrives.
"""

from __future__ import annotations

import copy
import heapq
import itertools
import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

from contract import Direction, LinkModel
from contract.wire import addressed

#: Tick times are k / rate: a delay landing on a tick must not slip to the next by rounding.
_EPSILON_S = 1e-9


class Verdict(Enum):
    """What the radio does with one packet."""

    NOW = "now"  # delivered at once
    LATER = "later"  # held, delivered when due
    LOST = "lost"  # lost by the link's draw
    BLOCKED = "blocked"  # dropped by a fault


def _no_counts() -> dict[str, int]:
    return {"packets": 0, "lost": 0, "blocked": 0, "delayed": 0}


@dataclass
class LinkCounts:
    """Per direction (and per vehicle and direction): packets that entered the radio, those
    lost by its draws, those blocked by a fault, and those delivered late."""

    totals: dict[str, dict[str, int]] = field(default_factory=lambda: {d.value: _no_counts() for d in Direction})
    by_vehicle: dict[str, dict[str, dict[str, int]]] = field(default_factory=dict)

    def count(self, name: str, direction: Direction, verdict: Verdict) -> None:
        """Count one packet of ``name``'s ``direction`` and what became of it."""
        if name not in self.by_vehicle:
            self.by_vehicle[name] = {d.value: _no_counts() for d in Direction}
        mine = self.by_vehicle[name][direction.value]
        total = self.totals[direction.value]
        mine["packets"] += 1
        total["packets"] += 1
        if verdict is not Verdict.NOW:
            key = _COUNTED[verdict]
            mine[key] += 1
            total[key] += 1


_COUNTED = {Verdict.LATER: "delayed", Verdict.LOST: "lost", Verdict.BLOCKED: "blocked"}


#: (vehicle index, direction, time s) -> whether a fault blocks that direction then.
Blocked = Callable[[int, Direction, float], bool]


class Radio:
    """The radios of the hosted vehicles ``names`` (index i is system i + 1); ``blocked``
    says when a fault blocks one. Held packets wait in two queues, by due time and arrival."""

    def __init__(self, model: LinkModel, names: Sequence[str], blocked: Blocked, counts: LinkCounts) -> None:
        self._names = list(names)
        self._blocked = blocked
        self.counts = counts
        self._quality = {(i, d): model.quality(n, d) for i, n in enumerate(self._names) for d in Direction}
        self._random = {(i, d): random.Random(f"link:{model.seed}:{n}:{d.value}")
                        for i, n in enumerate(self._names) for d in Direction}
        self._order = itertools.count()
        self._down: list[tuple[float, int, Any, bytes]] = []
        self._up: list[tuple[float, int, Any, Any]] = []

    def judge(self, index: int, direction: Direction, time_s: float) -> tuple[Verdict, float]:
        """The verdict on a packet of vehicle ``index``'s ``direction`` entering at ``time_s``, and
        its due time, s (counted)."""
        quality = self._quality[(index, direction)]
        due_s = time_s
        verdict = Verdict.NOW
        if not quality.perfect:
            draws = self._random[(index, direction)]
            lost = draws.random() < quality.loss
            due_s = time_s + quality.latency_s + quality.jitter_s * draws.random()
            verdict = Verdict.LOST if lost else Verdict.LATER if due_s > time_s + _EPSILON_S else Verdict.NOW
        if self._blocked(index, direction, time_s):
            verdict = Verdict.BLOCKED
        self.counts.count(self._names[index], direction, verdict)
        return verdict, due_s

    def send(self, index: int, time_s: float, packet: bytes, address: Any = None) -> bool:
        """A downlink packet of vehicle ``index`` at ``time_s`` to ``address`` (None: every
        peer); True when it goes out now, else it is held or dropped."""
        verdict, due_s = self.judge(index, Direction.DOWNLINK, time_s)
        if verdict is Verdict.LATER:
            heapq.heappush(self._down, (due_s, next(self._order), address, packet))
        return verdict is Verdict.NOW

    def due_packets(self, time_s: float) -> list[tuple[Any, bytes]]:
        """Held downlink packets due by ``time_s``, in due order, as (address, packet)."""
        out = []
        while self._down and self._down[0][0] <= time_s + _EPSILON_S:
            _, _, address, packet = heapq.heappop(self._down)
            out.append((address, packet))
        return out

    def hold(self, due_s: float, message: Any, address: Any) -> None:
        """Keep an uplink message judged LATER until ``due_s``."""
        heapq.heappush(self._up, (due_s, next(self._order), message, address))

    def due_messages(self, time_s: float) -> list[tuple[Any, Any]]:
        """Held uplink messages due by ``time_s``, in due order, as (message, address)."""
        out = []
        while self._up and self._up[0][0] <= time_s + _EPSILON_S:
            _, _, message, address = heapq.heappop(self._up)
            out.append((message, address))
        return out

    def receive(self, message: Any, address: Any, time_s: float, hosted: int) -> list[Any]:
        """An uplink message from ``address`` arriving at ``time_s``: what to act on now. Each
        system it is addressed to (of ``hosted``) hears it through its own radio; one of
        several hears a copy addressed to it alone. Messages that name no hosted system
        (a ground station's HEARTBEAT, a wrong target) pass as they are, for the bridge to
        count."""

        ids = addressed(message, hosted)
        if ids is None or not hasattr(message, "target_system"):
            return [message]
        verdicts = [(system_id, *self.judge(system_id - 1, Direction.UPLINK, time_s)) for system_id in ids]
        if all(verdict is Verdict.NOW for _, verdict, _ in verdicts):
            return [message]
        now = []
        for system_id, verdict, due_s in verdicts:
            if verdict in (Verdict.LOST, Verdict.BLOCKED):
                continue
            own = message if len(ids) == 1 else _readdressed(message, system_id)
            if verdict is Verdict.NOW:
                now.append(own)
            else:
                self.hold(due_s, own, address)
        return now

    @property
    def in_flight(self) -> dict[str, int]:
        """Packets still held, per direction (at the end of a run: never delivered)."""
        return {Direction.UPLINK.value: len(self._up), Direction.DOWNLINK.value: len(self._down)}


def _readdressed(message: Any, system_id: int) -> Any:
    """A copy of a message to every system, addressed to ``system_id`` alone (its bytes,
    as received, unchanged)."""
    own = copy.copy(message)
    own.target_system = system_id
    return own
