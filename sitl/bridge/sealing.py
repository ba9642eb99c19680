"""The bridge's MAVLink signing (docs/security.md): every packet it sends signed, every
datagram it receives verified before anything in it is acted on.

Signature timestamps: in lockstep, the signing start plus simulation time, so the
signatures follow the run's own clock; in real time, the wall clock. Strictly increasing
either way (:class:`~sitl.wire.signing.Signer`). The signing start is the wall clock when
the bridge is made unless given: a ground station checks a new stream's first timestamp
against its own wall clock (a minute's leeway), which a fixed start long past would fail.
"""

from __future__ import annotations

from sitl.bridge.inbound import TickTime
from sitl.bridge.outcome import BridgeCounters
from sitl.bridge.reports import Reporter
from sitl.wire.signing import STAMPS_PER_S, Signer, Verifier, stamp_of_unix_s, wall_stamp
from sitl.wire.udp import Address


class Sealing:
    """Signs and verifies with ``key``; ``lockstep`` picks the timestamps (module
    docstring); ``tick`` is the tick being served; drops are reported to ``reporter``."""

    def __init__(self, key: bytes, lockstep: bool, tick: TickTime, reporter: Reporter,
                 start_unix_s: float | None = None) -> None:
        self._lockstep = lockstep
        self._tick = tick
        self._reporter = reporter
        self._start = wall_stamp() if start_unix_s is None else stamp_of_unix_s(start_unix_s)
        self.signer = Signer(key, self.stamp)
        self.verifier = Verifier(key, self.stamp)

    def stamp(self) -> int:
        """Now, as a signature timestamp (10 us units since 2015-01-01 UTC)."""
        if self._lockstep:
            return self._start + int(round(self._tick.time_s * STAMPS_PER_S))
        return wall_stamp()

    def sealed(self, packets: list[bytes]) -> list[bytes]:
        """``packets`` (unsigned MAVLink 2 frames), each signed."""
        sign = self.signer.sign
        return [sign(p) for p in packets]

    def verified(self, data: bytes, address: Address) -> bytes:
        """The signed, verified packets of datagram ``data`` from ``address``; the rest reported."""
        verifier = self.verifier
        before = sum(verifier.dropped.values())
        kept = verifier.check(data)
        dropped = sum(verifier.dropped.values()) - before
        if dropped:
            self._reporter.report(self._tick.time_s, None, "unauthenticated",
                                  f"{dropped} unsigned, badly signed or replayed packets from "
                                  f"{address[0]}:{address[1]} dropped", rate_limited=True, statustext=False)
        return kept

    def count(self, counters: BridgeCounters) -> None:
        """Put the signing counts into ``counters`` (once, at the end of the run)."""
        counters.packets_signed = self.signer.signed
        counters.packets_verified = self.verifier.accepted
        for reason, count in self.verifier.dropped.items():
            counters.ignored[reason] += count
