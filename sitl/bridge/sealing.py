"""The bridge's MAVLink signing (docs/security.md): every packet it sends signed, every
datagram it receives verified before anything in it is acted on.

Signature timestamps are the wall clock, strictly increasing
(:class:`~contract.wire.signing.Signer`), in lockstep too: a lockstep run goes faster or
slower than real time, and receivers judge a new stream's first timestamp against their
own wall clock. Timestamps that followed simulation time would run ahead in a fast run
(an earlier run's capture, same key, would pass as a fresh stream and lock the real
sender out) or fall behind in a slow one (a ground station joining late would refuse
the bridge). Nothing flown or recorded depends on them: the tlogs hold packets unsigned.
"""

from __future__ import annotations

from contract.wire import Address, Signer, Verifier
from sitl.bridge.inbound import TickTime
from sitl.bridge.reports import Reporter
from sitl.records import BridgeCounters


class Sealing:
    """Signs and verifies with ``key``; ``tick`` is the tick being served (for the events);
    drops are reported to ``reporter``."""

    def __init__(self, key: bytes, tick: TickTime, reporter: Reporter) -> None:
        self._tick = tick
        self._reporter = reporter
        self.signer = Signer(key)
        self.verifier = Verifier(key)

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
