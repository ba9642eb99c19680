"""An in-memory datagram pipe: the bridge and the guidance in one process, the same MAVLink
bytes, passed through memory instead of loopback UDP.

:class:`MemoryPipe` joins two endpoints. :class:`BridgeEnd` offers what the bridge uses of
:class:`contract.wire.udp.UdpLink` (peers heard, telemetry to every live peer); :class:`GuidanceEnd`
offers what the guidance client uses of a link (:class:`guidance.guide.links.Link`: send,
receive, wait). Datagram boundaries are kept: the bridge's batches arrive as the batches
it sent, and the guidance decodes each datagram as it would one from a socket.

Waiting blocks on a :class:`threading.Condition` and never spins, so a run whose two ends
take turns (lockstep) keeps about one core busy, where the UDP path polls on both ends.
The pipe is lossless and unbounded, like loopback UDP with large buffers; a lossy link is
the bridge's radio's business (:mod:`sitl.radio.radio`), not the transport's.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable, Container, Sequence
from typing import Any, Protocol

from contract.wire.dialect import mavlink
from contract.wire.framing import decode_or_parse
from contract.wire.udp import Address, Peer, PeerTable

#: The two ends' addresses, as the bridge sees its peer and the guidance its bridge.
BRIDGE_ADDRESS: Address = ("in-process", 1)
GUIDANCE_ADDRESS: Address = ("in-process", 2)


class PipeClosedError(ConnectionError):
    """The other end of the pipe is gone (it finished, or failed: ``reason`` says which)."""


class DatagramSigning(Protocol):
    """What a link's signing does to its datagrams (:class:`guidance.guide.links.LinkSigning`)."""

    @property
    def dropped(self) -> dict[str, int]: ...

    def outgoing(self, data: bytes) -> list[bytes]: ...

    def incoming(self, data: bytes) -> bytes: ...


class MemoryPipe:
    """Two queues of datagrams under one condition: ``to_bridge`` (with the sender's address)
    and ``to_guidance``. :meth:`bridge` and :meth:`guidance` make its two ends."""

    def __init__(self) -> None:
        self.condition = threading.Condition()
        self.to_bridge: deque[tuple[bytes, Address]] = deque()
        self.to_guidance: deque[bytes] = deque()
        self.bridge_closed = False
        self.guidance_closed = False
        self.broken: str | None = None  # why the pipe was broken, once it has been

    def bridge(self, peer_state: Callable[[], Any] = lambda: None) -> BridgeEnd:
        """The bridge's end; ``peer_state`` makes each peer's receive state (as UdpLink's)."""
        return BridgeEnd(self, peer_state)

    def guidance(self, spec: Any, signing: DatagramSigning | None = None) -> GuidanceEnd:
        """The guidance's end: ``spec`` is the link's :class:`~guidance.guide.links.LinkSpec`."""
        return GuidanceEnd(self, spec, signing)

    def break_(self, reason: str) -> None:
        """Fail both ends at once (one side raised): whoever waits wakes and stops."""
        with self.condition:
            self.broken = reason
            self.condition.notify_all()


class BridgeEnd:
    """The bridge's end: a :class:`~contract.wire.udp.UdpLink` whose only possible peer is the
    guidance end. Like it, it sends telemetry to a peer once the peer has spoken, until the
    peer has been silent for :data:`PEER_SILENCE_S` wall seconds."""

    port = 0  # no socket: nothing to bind, nothing for anyone outside to reach

    def __init__(self, pipe: MemoryPipe, peer_state: Callable[[], Any] = lambda: None) -> None:
        self._pipe = pipe
        self._table = PeerTable(peer_state)
        self.datagrams_sent = 0
        self.send_errors = 0

    @property
    def peers(self) -> list[Peer]:
        return self._table.peers

    def receive(self, timeout_s: float, spin_s: float = 0.0) -> tuple[bytes, Peer] | None:
        """One datagram and its peer, waiting up to ``timeout_s`` wall seconds; None if none
        came (or the pipe broke). spin_s is accepted for the UdpLink interface and unused:
        the wait blocks, and a datagram wakes it at once."""
        pipe = self._pipe
        with pipe.condition:
            if not pipe.to_bridge and timeout_s > 0:
                pipe.condition.wait_for(lambda: bool(pipe.to_bridge) or pipe.broken is not None, timeout_s)
            if not pipe.to_bridge:
                return None
            data, address = pipe.to_bridge.popleft()
        return data, self._table.heard(address)

    def forget(self, address: Address) -> None:
        """Stop sending to peer ``address`` until it speaks again."""
        self._table.forget(address)

    def destinations(self) -> list[Address]:
        """Live peers; forgets those silent for too long (as UdpLink does)."""
        return self._table.live()

    def send(self, datagrams: Sequence[bytes], to: Sequence[Address] | None = None) -> None:
        """Queue ``datagrams`` for ``to`` (default: every live peer). A datagram for an
        address that is not the guidance end, or for a closed one, is lost, as UDP to a
        port nobody listens on would be; it counts as sent, as a successful sendto does."""
        pipe = self._pipe
        addresses = self.destinations() if to is None else to
        with pipe.condition:
            for address in addresses:
                if address == GUIDANCE_ADDRESS and not pipe.guidance_closed:
                    pipe.to_guidance.extend(datagrams)
                self.datagrams_sent += len(datagrams)
            pipe.condition.notify_all()

    def close(self) -> None:
        with self._pipe.condition:
            self._pipe.bridge_closed = True
            self._pipe.condition.notify_all()


class GuidanceEnd:
    """The guidance's end: a link (:class:`guidance.guide.links.Link`) to the bridge end.

    Decodes each datagram as :class:`~guidance.guide.links.FastUdpLink` does (the fast
    decoder, pymavlink's parser for the rest); with ``signing``, signs what it sends and
    keeps only the signed, verified frames of what it receives. Once the bridge end has
    closed it is silent, as a socket whose bridge has exited is; once the pipe has broken
    (the bridge failed), receiving raises :class:`PipeClosedError` when nothing is left.
    """

    local_port = None  # no socket

    def __init__(self, pipe: MemoryPipe, spec: Any, signing: DatagramSigning | None = None) -> None:
        self.spec = spec
        self.undecoded = 0
        self._pipe = pipe
        self._signing = signing
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True

    @property
    def signing_dropped(self) -> dict[str, int]:
        return {} if self._signing is None else dict(self._signing.dropped)

    def send(self, data: bytes) -> None:
        """Queue ``data`` (whole MAVLink frames, one datagram; signed, maybe several) for the bridge."""
        datagrams = [data] if self._signing is None else self._signing.outgoing(data)
        pipe = self._pipe
        with pipe.condition:
            if not pipe.bridge_closed:  # nobody listening: dropped, as UDP would
                pipe.to_bridge.extend((d, GUIDANCE_ADDRESS) for d in datagrams)
                pipe.condition.notify_all()

    def wait(self, timeout_s: float, spin_s: float = 0.0) -> bool:
        """Whether a datagram is there within ``timeout_s`` wall seconds (blocking, never
        spinning: spin_s is unused); True at once when the pipe has broken, so the next
        :meth:`receive` says so."""
        pipe = self._pipe
        with pipe.condition:
            return pipe.condition.wait_for(self._ready, max(timeout_s, 0.0))

    def _ready(self) -> bool:
        pipe = self._pipe
        return bool(pipe.to_guidance) or pipe.broken is not None

    def receive(self, wanted: Container[int] | None = None) -> list[Any]:
        """Every message queued (none waits); frames of ids not in ``wanted`` may be skipped.
        PipeClosedError once nothing is queued and the pipe has broken."""
        pipe = self._pipe
        with pipe.condition:
            datagrams = list(pipe.to_guidance)
            pipe.to_guidance.clear()
            if not datagrams and pipe.broken is not None:
                raise PipeClosedError(pipe.broken)
        messages: list[Any] = []
        for data in datagrams:
            if self._signing is not None and not (data := self._signing.incoming(data)):
                continue
            decoded, slow = decode_or_parse(data, wanted, self._parser)
            self.undecoded += slow
            messages.extend(decoded)
        return messages

    def close(self) -> None:
        with self._pipe.condition:
            self._pipe.guidance_closed = True
            self._pipe.to_guidance.clear()
            self._pipe.condition.notify_all()
