"""The guidance's MAVLink links: pymavlink connection strings, one link for all aircraft
or one per aircraft.

Connection strings read as pymavlink reads them: ``udpout:HOST:PORT`` sends to HOST:PORT
and hears the replies; ``udpin:HOST:PORT`` and ``udp:HOST:PORT`` listen on HOST:PORT and
answer whoever has sent; ``tcp:HOST:PORT`` connects; ``tcpin:HOST:PORT`` listens; a serial
device is ``/dev/ttyUSB0,57600`` (device, baud). ``--connect NAME=URL`` gives aircraft NAME
its own link; a plain URL is the link of every aircraft not named.

UDP on loopback (a bridge, or a SITL on the same machine) takes the measured fast path: a
plain socket whose datagrams :func:`contract.wire.framing.decode_datagram` decodes, falling
back to pymavlink's parser only for what that cannot take. Everything else goes through
pymavlink's own transports. Nothing binds beyond loopback unless the string says so.

With a signing key (:func:`plan_connections` ``signing_key``; docs/security.md) every
link signs everything it sends and lets through only signed, verified packets: an
unsigned, badly signed or replayed LOCAL_POSITION_NED never reaches the guidance. What
is dropped is counted per link by reason (``signing_dropped``). Signature timestamps
are the wall clock, moved up to the newest verified one received (as the MAVLink
signing specification asks), strictly increasing.
"""

from __future__ import annotations

import contextlib
import importlib
import ipaddress
import re
import select
import socket
from collections.abc import Container, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, Protocol

from contract.wire import GuidanceEnd, Signer, Verifier, batch_packets, decode_or_parse, mavlink, wait_readable

_NETWORK_SCHEMES = ("udpout", "udpin", "udp", "tcp", "tcpin")
_LISTENING = ("udpin", "udp", "tcpin")
_NAME_PREFIX = re.compile(r"^([A-Za-z_][A-Za-z0-9_.-]*)=(.+)$")
_SOCKET_BUFFER_BYTES = 1 << 20



class LinkError(RuntimeError):
    """A link that could not be opened (a port in use, a host that does not answer, no device)."""


@dataclass(frozen=True)
class LinkSpec:
    """One parsed connection string.

    scheme: ``udpout``, ``udpin``, ``udp``, ``tcp``, ``tcpin`` or ``serial``; host, port for
    the network schemes; device, baud for a serial line. signing_key: the 32-byte MAVLink
    signing key the link signs and verifies with (None: neither).
    """

    scheme: str
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 0
    signing_key: bytes | None = field(default=None, compare=False, repr=False)

    @property
    def url(self) -> str:
        """The connection string, as pymavlink takes it (a serial line: its device; an
        in-process run's memory pipe, which no string opens: ``memory``)."""
        if self.scheme == "memory":
            return "memory"
        return self.device if self.scheme == "serial" else f"{self.scheme}:{self.host}:{self.port}"

    @property
    def shown(self) -> str:
        """The string as the user would write it."""
        return f"{self.device},{self.baud}" if self.scheme == "serial" else self.url

    @property
    def listens(self) -> bool:
        """Whether this end waits to be spoken to (it answers whoever spoke)."""
        return self.scheme in _LISTENING

    @property
    def fast(self) -> bool:
        """UDP on loopback: the plain-socket fast path serves it."""
        return self.scheme in ("udpout", "udpin", "udp") and _is_loopback(self.host)


def _is_loopback(host: str) -> bool:
    """An IPv4 loopback address (the fast path's socket is IPv4), or localhost."""
    if host == "localhost":
        return True
    try:
        return ipaddress.IPv4Address(host).is_loopback
    except ValueError:
        return False


def parse_link(text: str) -> LinkSpec:
    """The :class:`LinkSpec` of one connection string; ValueError saying what was expected."""
    scheme, sep, rest = text.partition(":")
    if sep and scheme in _NETWORK_SCHEMES:
        host, _, port = rest.rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ValueError(f"expected {scheme}:HOST:PORT, got {text!r}")
        return LinkSpec(scheme, host=host, port=int(port))
    device, sep, baud = text.rpartition(",")
    if sep and device and baud.isdigit() and int(baud) > 0:
        return LinkSpec("serial", device=device, baud=int(baud))
    raise ValueError(
        f"expected udpout:HOST:PORT, udpin:HOST:PORT, udp:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT "
        f"or a serial DEVICE,BAUD, got {text!r}"
    )


@dataclass(frozen=True)
class ConnectPlan:
    """Which link each aircraft is reached on: ``links`` (each opened once) and
    ``link_of`` (aircraft name -> index into ``links``)."""

    links: tuple[LinkSpec, ...]
    link_of: dict[str, int]

    def names_on(self, index: int) -> list[str]:
        """The aircraft reached on link ``index``."""
        return [name for name, i in self.link_of.items() if i == index]


def split_named(text: str) -> tuple[str | None, str]:
    """(NAME, URL) of a ``NAME=URL`` value, (None, text) of a plain URL."""
    match = _NAME_PREFIX.match(text)
    return (None, text) if match is None else (match.group(1), match.group(2))


def plan_connections(texts: Sequence[str], names: Sequence[str], signing_key: bytes | None = None) -> ConnectPlan:
    """Links for the flown aircraft ``names`` from ``--connect`` values: at most one plain
    URL (every aircraft not named) and any number of ``NAME=URL``, each signing with
    ``signing_key`` if one is given. ValueError on a mistake."""
    default: LinkSpec | None = None
    named: dict[str, LinkSpec] = {}
    for text in texts:
        name, url = split_named(text)
        if name is None:
            if default is not None:
                raise ValueError(f"two links for all aircraft ({default.shown} and {text}); name one: NAME=URL")
            default = parse_link(text)
            continue
        if name not in names:
            raise ValueError(f"{text!r}: no flown aircraft called {name!r} (flown: {', '.join(names)})")
        if name in named:
            raise ValueError(f"two links for {name!r}")
        named[name] = parse_link(url)
    missing = [n for n in names if n not in named and default is None]
    if missing:
        raise ValueError(f"no link for {', '.join(missing)}: give a URL for all, or NAME=URL for each")
    links: list[LinkSpec] = []
    link_of: dict[str, int] = {}
    for name in names:
        spec = named.get(name, default)
        assert spec is not None  # checked above
        spec = replace(spec, signing_key=signing_key)
        if spec not in links:
            links.append(spec)
        link_of[name] = links.index(spec)
    return ConnectPlan(tuple(links), link_of)


class Link(Protocol):
    """One open MAVLink connection."""

    spec: LinkSpec
    undecoded: int  # datagrams the fast decoder handed to pymavlink's parser
    signing_dropped: dict[str, int]  # packets the signature check dropped, by reason

    def fileno(self) -> int: ...

    def send(self, data: bytes) -> None: ...

    def receive(self, wanted: Container[int] | None = None) -> list[Any]: ...

    def close(self) -> None: ...


class LinkSigning:
    """One link's signer and verifier with ``key`` (module docstring)."""

    def __init__(self, key: bytes) -> None:
        self.signer = Signer(key)
        self.verifier = Verifier(key)

    @property
    def dropped(self) -> dict[str, int]:
        """Packets the verifier dropped, by reason."""
        return self.verifier.dropped

    def outgoing(self, data: bytes) -> list[bytes]:
        """The datagrams that carry ``data`` (whole MAVLink 2 frames) signed."""
        return batch_packets(self.signer.sign_datagram(data))

    def incoming(self, data: bytes) -> bytes:
        """The signed, verified frames of datagram ``data``."""
        kept = self.verifier.check(data)
        self.signer.observe(self.verifier.latest)
        return kept

    def accepts(self, message: Any) -> bool:
        """Whether a message pymavlink parsed is signed and verified (counted if not)."""
        reason = self.verifier.check_packet(bytes(message.get_msgbuf()))
        if reason is not None:
            self.verifier.dropped[reason] += 1
            return False
        self.signer.observe(self.verifier.latest)
        return True


def _dropped(signing: LinkSigning | None) -> dict[str, int]:
    return {} if signing is None else dict(signing.verifier.dropped)


class FastUdpLink:
    """A plain UDP socket on loopback. ``udpout`` sends to its peer; ``udpin``/``udp`` bind
    and answer every address that has sent them a datagram (as pymavlink's udpin does)."""

    def __init__(self, spec: LinkSpec) -> None:
        self.spec = spec
        self.undecoded = 0
        self._signing = None if spec.signing_key is None else LinkSigning(spec.signing_key)
        self._parser = mavlink.MAVLink(None)
        self._parser.robust_parsing = True
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        host = socket.gethostbyname(spec.host)
        try:
            self._socket.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, _SOCKET_BUFFER_BYTES)
            self._socket.bind((host, spec.port) if spec.listens else ("127.0.0.1", 0))
        except OSError as err:
            self._socket.close()
            hint = " (udp: and udpin: listen there; udpout: sends to it)" if spec.listens else ""
            raise LinkError(f"{spec.shown}: cannot bind: {err.strerror or err}{hint}") from None
        self._socket.setblocking(False)
        self._peers: list[tuple[str, int]] = [] if spec.listens else [(host, spec.port)]

    @property
    def signing_dropped(self) -> dict[str, int]:
        return _dropped(self._signing)

    def fileno(self) -> int:
        return self._socket.fileno()

    @property
    def local_port(self) -> int:
        """The UDP port this link receives on."""
        return int(self._socket.getsockname()[1])

    def send(self, data: bytes) -> None:
        datagrams = [data] if self._signing is None else self._signing.outgoing(data)
        for peer in self._peers:
            for datagram in datagrams:
                with contextlib.suppress(OSError):  # nobody listening yet, or a full buffer: dropped, as UDP would
                    self._socket.sendto(datagram, peer)

    def receive(self, wanted: Container[int] | None = None) -> list[Any]:
        """Every message that has arrived (none waits); frames of ids not in ``wanted`` may be skipped."""
        messages: list[Any] = []
        while True:
            try:
                data, address = self._socket.recvfrom(65535)
            except (BlockingIOError, ConnectionRefusedError):
                return messages
            if self._signing is not None and not (data := self._signing.incoming(data)):
                continue  # nothing signed and verified: not even a peer to answer
            if self.spec.listens and address not in self._peers:
                self._peers.append(address)
            decoded, slow = decode_or_parse(data, wanted, self._parser)
            self.undecoded += slow
            messages.extend(decoded)

    def wait(self, timeout_s: float, spin_s: float = 0.0) -> bool:
        """Whether something is readable within ``timeout_s`` (polling ``spin_s`` first)."""
        return wait_readable(self._socket, timeout_s, spin_s)

    def close(self) -> None:
        self._socket.close()


class PymavlinkLink:
    """Any other transport, through pymavlink's ``mavlink_connection``."""

    def __init__(self, spec: LinkSpec, source_system: int, source_component: int) -> None:
        self.spec = spec
        self.undecoded = 0
        self._signing = None if spec.signing_key is None else LinkSigning(spec.signing_key)
        try:
            # pymavlink's connection module, loaded here: its import (about 0.1 s, MAVLink 1's
            # dialect with it) is start-up time a UDP link never needs
            self._connection = importlib.import_module("pymavlink.mavutil").mavlink_connection(
                spec.url, baud=spec.baud or 115200, source_system=source_system,
                source_component=source_component, dialect="ardupilotmega", autoreconnect=True,
            )
        except ModuleNotFoundError as err:  # pymavlink opens a serial line with pyserial, not a dependency
            raise LinkError(f"{spec.shown}: cannot open: {err} (serial links need pyserial)") from None
        except Exception as err:  # pymavlink raises whatever its transport raised
            raise LinkError(f"{spec.shown}: cannot open: {err}") from None

    @property
    def signing_dropped(self) -> dict[str, int]:
        return _dropped(self._signing)

    def fileno(self) -> int:
        return int(self._connection.fd)

    def send(self, data: bytes) -> None:
        datagrams = [data] if self._signing is None else self._signing.outgoing(data)
        for datagram in datagrams:
            with contextlib.suppress(OSError):  # a link that dropped: pymavlink reconnects TCP on the next write
                self._connection.write(datagram)

    def receive(self, wanted: Container[int] | None = None) -> list[Any]:
        """Every message that has arrived; with a key, only the signed and verified ones
        (pymavlink parses without the key, which checks nothing: the link checks)."""
        messages: list[Any] = []
        while (message := self._connection.recv_msg()) is not None:
            if message.get_type() == "BAD_DATA":
                if self._signing is not None:
                    self._signing.verifier.dropped["garbage"] += 1
                continue
            if self._signing is None or self._signing.accepts(message):
                messages.append(message)
        return messages

    def close(self) -> None:
        self._connection.close()


def open_link(spec: LinkSpec, source_system: int, source_component: int) -> FastUdpLink | PymavlinkLink:
    """The fast path for UDP on loopback, pymavlink's transport for the rest."""
    if spec.fast:
        return FastUdpLink(spec)
    return PymavlinkLink(spec, source_system, source_component)


def wait_any(
    links: Sequence[FastUdpLink | PymavlinkLink | GuidanceEnd], timeout_s: float, spin_s: float = 0.0
) -> None:
    """Return once any of ``links`` has something to read, or ``timeout_s`` has passed. An
    in-memory link (:mod:`contract.wire.memory`) has no file descriptor: it is its run's one link."""
    if len(links) == 1 and isinstance(links[0], FastUdpLink | GuidanceEnd):
        links[0].wait(timeout_s, spin_s)
        return
    readable = [link for link in links if not isinstance(link, GuidanceEnd)]
    if len(readable) != len(links):
        raise ValueError("an in-memory link is the only link of its run")
    select.select(readable, [], [], max(timeout_s, 0.0))
