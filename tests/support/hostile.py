"""A hostile MAVLink peer on loopback: sends what :class:`forge.Forge` draws to
the bridge's port and/or the guidance's, at a given rate, in a thread.

It binds loopback only and sends only to loopback addresses. With ``listen`` it first
sends each target a HEARTBEAT, as a ground station would, so that the bridge answers it
with the aircraft's telemetry: everything it hears is captured for replay (signed
packets included: a replay is a valid signed frame, already seen). Its datagrams are
counted by kind (:attr:`HostilePeer.sent`), so a test compares them with what the
receivers counted as dropped. The sequence of kinds and every forged message are seeded;
what a replay or a lockstep answer carries depends on what was heard by then, and the
thread's timing is the wall clock's, as an attacker's is (:meth:`HostilePeer.send` sends
on the caller's schedule instead).
"""

from __future__ import annotations

import ipaddress
import select
import socket
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

from forge import ATTACKER_COMPONENT_ID, ATTACKER_SYSTEM_ID, Forge, ForgeConfig, Kind

from contract.wire import encoder, mavlink

Address = tuple[str, int]


def _loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


@dataclass(frozen=True)
class HostileConfig:
    """targets: the (host, port) addresses attacked, loopback only. rate_hz: datagrams per
    wall second, over all targets (each datagram goes to one target, in turn). listen:
    greet each target with a HEARTBEAT first and capture what comes back. forge: what is
    sent (:class:`~forge.ForgeConfig`)."""

    targets: tuple[Address, ...]
    rate_hz: float = 200.0
    listen: bool = True
    forge: ForgeConfig = field(default_factory=ForgeConfig)

    def __post_init__(self) -> None:
        if not self.targets:
            raise ValueError("targets must name at least one (host, port)")
        for host, port in self.targets:
            if not _loopback(host):
                raise ValueError(f"the hostile peer attacks loopback only, got {host!r}")
            if not 1 <= port <= 65535:
                raise ValueError(f"expected a UDP port 1-65535, got {port}")
        if not self.rate_hz > 0:
            raise ValueError(f"rate_hz must be positive, got {self.rate_hz}")


class HostilePeer:
    """A seeded hostile UDP peer; :meth:`start` and :meth:`stop` run it in a thread, and
    :meth:`send` sends a given number of datagrams at once (the same sequence for a seed)."""

    def __init__(self, config: HostileConfig) -> None:
        self.config = config
        self.forge = Forge(config.forge)
        self._socket = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._socket.bind(("127.0.0.1", 0))
        self._socket.setblocking(False)
        self._next_target = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        self.datagrams_heard = 0
        self.send_errors = 0

    @property
    def address(self) -> Address:
        """Where the peer sends from (loopback, a free port)."""
        host, port = self._socket.getsockname()
        return str(host), int(port)

    @property
    def sent(self) -> dict[str, int]:
        """Datagrams sent so far, by kind (the :class:`~forge.Kind` values)."""
        with self._lock:
            return dict(self.forge.sent)

    def retarget(self, targets: Sequence[Address]) -> None:
        """Attack ``targets`` (loopback) instead, before :meth:`start`: the peer's own
        address may be needed first, to be made a receiver of what it will replay."""
        if self._thread is not None:
            raise RuntimeError("retarget a hostile peer before it starts")
        self.config = replace(self.config, targets=tuple(targets))

    def greet(self) -> None:
        """A HEARTBEAT to every target, as a ground station speaks first (not counted as hostile)."""
        mav = encoder(ATTACKER_SYSTEM_ID, ATTACKER_COMPONENT_ID)
        beat = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                                                 mavlink.MAV_STATE_ACTIVE, 3).pack(mav)
        for target in self.config.targets:
            self._sendto(bytes(beat), target)

    def send(self, count: int) -> dict[str, int]:
        """Send ``count`` hostile datagrams now, after capturing what has arrived; the counts by kind."""
        for _ in range(count):
            self.listen_once(0.0)
            with self._lock:
                _, data = self.forge.next_datagram()
            target = self.config.targets[self._next_target % len(self.config.targets)]
            self._next_target += 1
            self._sendto(data, target)
        return self.sent

    def listen_once(self, timeout_s: float) -> int:
        """Capture every datagram waiting (after up to ``timeout_s`` wall s); how many came."""
        heard = 0
        ready, _, _ = select.select([self._socket], [], [], max(timeout_s, 0.0))
        while ready:
            try:
                data, _ = self._socket.recvfrom(65535)
            except (BlockingIOError, ConnectionError):
                break
            heard += 1
            with self._lock:
                self.forge.capture(data)
        self.datagrams_heard += heard
        return heard

    def _sendto(self, data: bytes, target: Address) -> None:
        try:
            self._socket.sendto(data, target)
        except OSError:  # a target gone (ICMP port unreachable): counted, the drill goes on
            self.send_errors += 1

    # ---- the thread ------------------------------------------------------------------

    def start(self) -> None:
        """Greet the targets (with ``listen``) and send at ``rate_hz`` until :meth:`stop`."""
        if self._thread is not None:
            raise RuntimeError("the hostile peer is already running")
        if self.config.listen:
            self.greet()
        self._thread = threading.Thread(target=self._run, name="hostile-peer", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        period_s = 1.0 / self.config.rate_hz
        due = time.monotonic()
        while not self._stop.is_set():
            self.listen_once(max(0.0, due - time.monotonic()))
            if time.monotonic() >= due:
                self.send(1)
                due += period_s

    def stop(self) -> dict[str, int]:
        """Stop the thread and close the socket; the counts by kind."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(5.0)
        self._socket.close()
        return self.sent

    def __enter__(self) -> HostilePeer:
        self.start()
        return self

    def __exit__(self, *_: object) -> None:
        self.stop()


def hostile_peer(targets: Sequence[Address], system_ids: Sequence[int], seed: int = 1, rate_hz: float = 200.0,
                 bad_signature: bool = False, kinds: Sequence[Kind] = tuple(Kind)) -> HostilePeer:
    """A hostile peer attacking ``targets`` (loopback) as and at the aircraft ``system_ids``."""
    forge = ForgeConfig(system_ids=tuple(system_ids), kinds=tuple(kinds), seed=seed, bad_signature=bad_signature)
    return HostilePeer(HostileConfig(tuple(targets), rate_hz, True, forge))
