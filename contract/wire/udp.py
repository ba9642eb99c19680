"""The bridge's UDP endpoint: one socket, the peers it has heard, and fixed outputs.

Like pymavlink's ``udpin``, telemetry goes to every peer that has sent a datagram
(until it has been silent for :data:`PEER_SILENCE_S`), plus every configured output.
Packets are batched into datagrams, since one ``sendto`` per packet is what costs.
"""

from __future__ import annotations

import logging
import select
import socket
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)

#: Datagrams stay below this many bytes (under the common 1500-byte MTU with headers).
MAX_DATAGRAM_BYTES = 1400
#: A peer silent for this long (wall seconds) no longer receives telemetry.
PEER_SILENCE_S = 10.0
_RECV_BYTES = 65535
_SOCKET_BUFFER_BYTES = 1 << 20

Address = tuple[str, int]


def batch_packets(packets: Iterable[bytes], limit_bytes: int = MAX_DATAGRAM_BYTES) -> list[bytes]:
    """Join whole packets, in order, into datagrams shorter than ``limit_bytes`` each,
    filling each one before starting the next."""
    datagrams: list[bytes] = []
    parts: list[bytes] = []
    size = 0
    for packet in packets:
        if parts and size + len(packet) >= limit_bytes:
            datagrams.append(b"".join(parts))
            parts = []
            size = 0
        parts.append(packet)
        size += len(packet)
    if parts:
        datagrams.append(b"".join(parts))
    return datagrams


def wait_readable(sock: socket.socket, timeout_s: float, spin_s: float = 0.0) -> bool:
    """Whether ``sock`` has something to read within ``timeout_s`` wall seconds.

    spin_s: poll without sleeping for this long first (at most ``timeout_s``). An
    answer expected within a millisecond then costs no scheduler wake-up (tens to
    hundreds of microseconds on these machines), at the price of that much CPU.
    A timeout of 0 or less polls once.
    """
    start_s = time.monotonic()
    spin_until_s = start_s + min(spin_s, timeout_s)
    while True:
        if select.select([sock], [], [], 0.0)[0]:
            return True
        now_s = time.monotonic()
        if now_s >= spin_until_s:
            break
    remaining_s = start_s + timeout_s - now_s
    return remaining_s > 0 and bool(select.select([sock], [], [], remaining_s)[0])


@dataclass
class Peer:
    """A remote address that has sent us datagrams, with per-peer receive state."""

    address: Address
    state: Any
    last_heard_s: float
    datagrams: int = 0  # received so far; 1 means this is its first


class PeerTable:
    """The peers an endpoint has heard, each with its receive state (made by ``peer_state``),
    forgotten after :data:`PEER_SILENCE_S` wall seconds of silence."""

    def __init__(self, peer_state: Callable[[], Any] = lambda: None) -> None:
        self._peer_state = peer_state
        self._peers: dict[Address, Peer] = {}

    @property
    def peers(self) -> list[Peer]:
        return list(self._peers.values())

    def heard(self, address: Address) -> Peer:
        """The peer at ``address``, new if it had not spoken (or had been forgotten), noted
        as heard now."""
        now_s = time.monotonic()
        peer = self._peers.get(address)
        if peer is None:
            peer = Peer(address, self._peer_state(), now_s)
            self._peers[address] = peer
            log.debug("new peer %s:%d", *address)
        peer.last_heard_s = now_s
        peer.datagrams += 1
        return peer

    def forget(self, address: Address) -> None:
        """Stop sending to peer ``address`` until it speaks again (a peer not to be answered)."""
        self._peers.pop(address, None)

    def live(self) -> list[Address]:
        """The peers heard within :data:`PEER_SILENCE_S`; forgets the others."""
        now_s = time.monotonic()
        for address in [a for a, p in self._peers.items() if now_s - p.last_heard_s > PEER_SILENCE_S]:
            log.debug("dropping silent peer %s:%d", *address)
            del self._peers[address]
        return list(self._peers)


class UdpLink:
    """A non-blocking UDP socket bound to ``host:port`` (port 0 picks a free one)."""

    def __init__(
        self,
        host: str,
        port: int,
        outputs: Sequence[Address] = (),
        peer_state: Callable[[], Any] = lambda: None,
    ) -> None:
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            for option in (socket.SO_RCVBUF, socket.SO_SNDBUF):
                self._socket.setsockopt(socket.SOL_SOCKET, option, _SOCKET_BUFFER_BYTES)
            self._socket.bind((host, port))
        except OSError:
            self._socket.close()
            raise
        self._socket.setblocking(False)
        self.port: int = self._socket.getsockname()[1]
        # Resolve once: sendto with a host name would resolve it on every call.
        self._outputs = [(socket.gethostbyname(h), int(p)) for h, p in outputs]
        self._table = PeerTable(peer_state)
        self.datagrams_sent = 0
        self.send_errors = 0

    @property
    def peers(self) -> list[Peer]:
        return self._table.peers

    def receive(self, timeout_s: float, spin_s: float = 0.0) -> tuple[bytes, Peer] | None:
        """One datagram and its peer, waiting up to ``timeout_s`` wall seconds; None if none came.

        spin_s: poll without sleeping for this long first (see :func:`wait_readable`).
        """
        start_s = time.monotonic()
        deadline_s = start_s + timeout_s
        spin_until_s = start_s + spin_s
        while True:
            try:
                data, address = self._socket.recvfrom(_RECV_BYTES)
            except BlockingIOError:
                now_s = time.monotonic()
                if not wait_readable(self._socket, deadline_s - now_s, spin_until_s - now_s):
                    return None
                continue
            except ConnectionRefusedError:
                # An earlier sendto to a closed port came back as ICMP; not a datagram.
                continue
            return data, self._table.heard(address)

    def forget(self, address: Address) -> None:
        """Stop sending to peer ``address`` until it speaks again (a peer not to be answered)."""
        self._table.forget(address)

    def destinations(self) -> list[Address]:
        """Outputs and live peers, each once; forgets peers silent for too long."""
        found = list(self._outputs)
        found.extend(a for a in self._table.live() if a not in self._outputs)
        return found

    def send(self, datagrams: Sequence[bytes], to: Sequence[Address] | None = None) -> None:
        """Send ``datagrams`` to ``to`` (default: every output and live peer)."""
        for address in self.destinations() if to is None else to:
            for datagram in datagrams:
                try:
                    self._socket.sendto(datagram, address)
                    self.datagrams_sent += 1
                except OSError as error:  # nobody listening, or a full buffer: drop, as UDP would
                    self.send_errors += 1
                    log.debug("sendto %s:%d failed: %s", address[0], address[1], error)

    def close(self) -> None:
        self._socket.close()


def write_port_file(path: Path, port: int) -> None:
    """Write ``port`` and a newline to ``path`` whole: a temporary file renamed over it, so a
    reader polling for it never sees it half written."""
    partial = path.with_name(path.name + ".partial")
    partial.write_text(f"{port}\n")
    partial.replace(path)
