"""The bridge's incoming datagrams: the inbox its clock serves, and the robust parse of
what the fast decoder does not take (:mod:`contract.wire.framing`)."""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from typing import Protocol

from contract.wire import Address, Peer, encoder, mavlink
from sitl.bridge.clock import Heard
from sitl.records import BridgeCounters, Ignored

_PARSER_SYSTEM_ID = 255


def new_parser() -> mavlink.MAVLink:
    """A peer's own pymavlink parser (its state is per peer)."""
    return encoder(_PARSER_SYSTEM_ID)


class DatagramLink(Protocol):
    """What the bridge uses of its endpoint: :class:`contract.wire.udp.UdpLink`, or the bridge
    end of an in-memory pipe (:class:`contract.wire.memory.BridgeEnd`)."""

    port: int
    datagrams_sent: int
    send_errors: int

    @property
    def peers(self) -> list[Peer]: ...

    def receive(self, timeout_s: float, spin_s: float = 0.0) -> tuple[bytes, Peer] | None: ...

    def send(self, datagrams: Sequence[bytes], to: Sequence[Address] | None = None) -> None: ...

    def destinations(self) -> list[Address]: ...

    def forget(self, address: Address) -> None: ...

    def close(self) -> None: ...


class Inbox:
    """The bridge's incoming datagrams, as its clock serves them (a clock.Inbox)."""

    def __init__(self, link: DatagramLink, handle: Callable[[bytes, Peer], Heard], stop: threading.Event) -> None:
        self._link = link
        self._handle = handle
        self._stop = stop

    def handle_next(self, timeout_s: float, spin_s: float = 0.0) -> Heard | None:
        received = self._link.receive(timeout_s, spin_s=spin_s)
        return None if received is None else self._handle(*received)

    def stopping(self) -> bool:
        return self._stop.is_set()


def parse_robustly(data: bytes, peer: Peer, counters: BridgeCounters) -> list[mavlink.MAVLink_message]:
    """The messages of a datagram by pymavlink's robust parser (BAD_DATA for garbage)."""
    parser = peer.state
    messages = list(parser.parse_buffer(data) or ())
    if parser.buf_len() > 0:
        # UDP carries whole packets: a partial one left over is garbage, and a fresh
        # parser keeps it from swallowing the start of the next datagram.
        counters.ignore(Ignored.GARBAGE)
        peer.state = new_parser()
    return messages
