"""MAVLink 2 message signing: the key file, signing outgoing packets and verifying incoming ones.

A signed packet (the MAVLink message signing specification, docs/security.md) has bit
0x01 of its incompat flags set and 13 bytes after its CRC: link id (1), timestamp (6,
little-endian, 10 us units since 2015-01-01 00:00 UTC) and the first 6 bytes of
SHA-256(secret key + header + payload + CRC + link id + timestamp). The CRC covers the
incompat flags, so signing an unsigned packet recomputes it.

A receiver accepts a packet only if its signature matches and its timestamp is newer
than the last accepted on its stream, (link id, system, component); the first packet
of a stream may be at most one minute older than the receiver's own timestamp. Unlike
pymavlink's ``check_signature``, a stream's timestamp moves only for a packet whose
signature matched, so a forged packet cannot lock a stream out.

Key file: one line, a passphrase of 8 to 128 printable ASCII characters without
spaces; the key is SHA-256 of it, as MAVProxy's ``signing setup PASSPHRASE`` makes it,
so a ground station given the passphrase verifies and signs as the bridge does.
"""

from __future__ import annotations

import hashlib
import ipaddress
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path

from contract.wire.framing import CRC_EXTRA, checksum

#: 2015-01-01 00:00 UTC, the origin of signature timestamps, in Unix seconds.
MAVLINK_EPOCH_UNIX_S = 1_420_070_400
#: Signature timestamp units per second (10 us units).
STAMPS_PER_S = 100_000
#: link id + timestamp + signature.
SIGNATURE_BYTES = 13
#: How much older than the receiver's timestamp a new stream's first packet may be: 1 minute.
NEW_STREAM_WINDOW = 60 * STAMPS_PER_S
SIGNED_FLAG = 0x01
_MAGIC_V2 = 253
_MAGIC_V1 = 254
_HEADER_V2 = 10
_HEADER_V1 = 6
_STAMP = struct.Struct("<Q")
_MIN_PASSPHRASE, _MAX_PASSPHRASE = 8, 128


class Dropped(StrEnum):
    """Why a received packet was dropped by the verifier."""

    UNSIGNED = "unsigned"  # no signature (MAVLink 1, or MAVLink 2 without the signed flag)
    BAD_SIGNATURE = "bad_signature"  # a signature that does not match the key
    REPLAYED = "replayed"  # not newer than its stream's last, or a new stream over a minute old
    GARBAGE = "garbage"  # bytes that are not a whole MAVLink frame


class KeyFileError(ValueError):
    """A signing key file that is missing, unreadable or malformed (the message names it)."""


def key_from_passphrase(passphrase: str) -> bytes:
    """The 32-byte secret key of ``passphrase``: SHA-256 of its UTF-8 bytes (MAVProxy's rule)."""
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def read_key_file(path: str | Path) -> bytes:
    """The secret key in the key file at ``path`` (see the module docstring); KeyFileError if bad."""
    try:
        text = Path(path).read_text(encoding="ascii")
    except FileNotFoundError:
        raise KeyFileError(f"{path}: no such signing key file") from None
    except UnicodeDecodeError:
        raise KeyFileError(f"{path}: expected one line of printable ASCII (a passphrase), got binary") from None
    except OSError as err:
        raise KeyFileError(f"{path}: cannot read the signing key file: {err.strerror or err}") from None
    lines = [line for line in text.splitlines() if line.strip()]
    if len(lines) != 1:
        raise KeyFileError(f"{path}: expected one line holding a passphrase, got {len(lines)} lines")
    passphrase = lines[0].strip()
    if not (_MIN_PASSPHRASE <= len(passphrase) <= _MAX_PASSPHRASE) or not all(33 <= ord(c) < 127 for c in passphrase):
        raise KeyFileError(
            f"{path}: expected a passphrase of {_MIN_PASSPHRASE} to {_MAX_PASSPHRASE} printable ASCII "
            f"characters without spaces, got {len(passphrase)} characters"
        )
    return key_from_passphrase(passphrase)


def wall_stamp() -> int:
    """The wall clock now as a signature timestamp (10 us units since 2015-01-01 UTC)."""
    return int((time.time() - MAVLINK_EPOCH_UNIX_S) * STAMPS_PER_S)


def _frame_length(data: bytes | bytearray, offset: int) -> int | None:
    """Bytes of the MAVLink frame starting at ``offset`` (signature included), None if no magic there."""
    magic = data[offset]
    if magic == _MAGIC_V2 and len(data) - offset >= 3:
        signed = data[offset + 2] & SIGNED_FLAG
        return _HEADER_V2 + data[offset + 1] + 2 + (SIGNATURE_BYTES if signed else 0)
    if magic == _MAGIC_V1 and len(data) - offset >= 2:
        return _HEADER_V1 + data[offset + 1] + 2
    return None


def unsigned(frame: bytes) -> bytes:
    """One whole MAVLink frame without its signature (flag cleared, CRC recomputed): a signed
    frame as it would have been sent unsigned; any other frame as it is."""
    if len(frame) < _HEADER_V2 + 2 + SIGNATURE_BYTES or frame[0] != _MAGIC_V2 or not frame[2] & SIGNED_FLAG:
        return frame
    msg_id = frame[7] | (frame[8] << 8) | (frame[9] << 16)
    extra = CRC_EXTRA.get(msg_id)
    if extra is None:
        return frame
    body = bytearray(frame[:-SIGNATURE_BYTES - 2])
    body[2] &= ~SIGNED_FLAG & 0xFF
    return bytes(body) + checksum(bytes(body[1:]) + extra).to_bytes(2, "little")


class Signer:
    """Signs packets with ``key`` on link ``link_id``; ``now`` gives the current timestamp
    (10 us units since 2015-01-01 UTC). Each packet's timestamp is ``now()``, or one more
    than the last one when that is not newer: strictly increasing per sender."""

    def __init__(self, key: bytes, now: Callable[[], int] = wall_stamp, link_id: int = 0) -> None:
        if len(key) != 32:
            raise ValueError(f"a MAVLink signing key has 32 bytes, got {len(key)}")
        if not 0 <= link_id <= 255:
            raise ValueError(f"link_id must be 0..255, got {link_id}")
        self._hash = hashlib.sha256(key)
        self._now = now
        self._link = bytes((link_id,))
        self.timestamp = 0  # the last one used
        self.signed = 0

    def observe(self, stamp: int) -> None:
        """Move to at least ``stamp`` (a verified incoming timestamp, as the specification asks)."""
        self.timestamp = max(self.timestamp, stamp)

    def sign(self, packet: bytes) -> bytes:
        """``packet`` (one unsigned MAVLink 2 frame) signed; ValueError for anything else."""
        if len(packet) < _HEADER_V2 + 2 or packet[0] != _MAGIC_V2 or packet[2] & SIGNED_FLAG:
            raise ValueError("only an unsigned MAVLink 2 frame can be signed")
        length = packet[1]
        if len(packet) != _HEADER_V2 + length + 2:
            raise ValueError(f"a MAVLink 2 frame of {len(packet)} bytes with a {length}-byte payload")
        msg_id = packet[7] | (packet[8] << 8) | (packet[9] << 16)
        body = bytearray(packet[:_HEADER_V2 + length])
        body[2] |= SIGNED_FLAG
        crc = checksum(bytes(body[1:]) + CRC_EXTRA[msg_id])
        self.timestamp = stamp = max(self._now(), self.timestamp + 1)
        body += crc.to_bytes(2, "little") + self._link + _STAMP.pack(stamp)[:6]
        digest = self._hash.copy()
        digest.update(body)
        body += digest.digest()[:6]
        self.signed += 1
        return bytes(body)

    def sign_datagram(self, data: bytes) -> list[bytes]:
        """Every frame of ``data`` (whole unsigned MAVLink 2 frames) signed, in order."""
        packets = []
        offset = 0
        while offset < len(data):
            length = _frame_length(data, offset)
            if length is None or offset + length > len(data):
                raise ValueError("only whole unsigned MAVLink 2 frames can be signed")
            packets.append(self.sign(data[offset:offset + length]))
            offset += length
        return packets


@dataclass
class Verifier:
    """Checks incoming packets against ``key`` (module docstring); ``now`` gives the
    receiver's own timestamp, against which a new stream may be at most a minute old.

    dropped: packets dropped so far, by :class:`Dropped` reason; accepted: those let through.
    """

    key: bytes = field(repr=False)
    now: Callable[[], int] = wall_stamp
    dropped: dict[str, int] = field(default_factory=lambda: dict.fromkeys(Dropped, 0))
    accepted: int = 0
    latest: int = 0  # the newest accepted timestamp
    _streams: dict[tuple[int, int, int], int] = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        if len(self.key) != 32:
            raise ValueError(f"a MAVLink signing key has 32 bytes, got {len(self.key)}")
        self._hash = hashlib.sha256(self.key)
        self.dropped = {Dropped(k).value: v for k, v in self.dropped.items()}

    def check_packet(self, frame: bytes) -> Dropped | None:
        """Why the one whole frame ``frame`` is dropped, None if it is accepted (and noted)."""
        if frame[0] != _MAGIC_V2 or not frame[2] & SIGNED_FLAG:
            return Dropped.UNSIGNED
        if frame[2] & ~SIGNED_FLAG:
            return Dropped.GARBAGE  # an incompat flag no MAVLink 2 implementation may ignore
        digest = self._hash.copy()
        digest.update(frame[:-6])
        if digest.digest()[:6] != frame[-6:]:
            return Dropped.BAD_SIGNATURE
        stamp = int.from_bytes(frame[-12:-6], "little")
        stream = (frame[-13], frame[5], frame[6])  # link id, system, component
        last = self._streams.get(stream)
        if last is not None and stamp <= last:
            return Dropped.REPLAYED
        if last is None and stamp + NEW_STREAM_WINDOW < max(self.now(), self.latest):
            return Dropped.REPLAYED
        self._streams[stream] = stamp
        self.latest = max(self.latest, stamp)
        self.accepted += 1
        return None

    def check(self, data: bytes) -> bytes:
        """The accepted frames of datagram ``data``, joined; the others are counted in
        :attr:`dropped` (bytes between frames once per run of them, as ``garbage``)."""
        kept: list[bytes] = []
        offset, end = 0, len(data)
        in_garbage = False
        while offset < end:
            length = _frame_length(data, offset)
            if length is None or offset + length > end:
                if not in_garbage:
                    self.dropped[Dropped.GARBAGE] += 1
                    in_garbage = True
                offset += 1
                continue
            in_garbage = False
            frame = data[offset:offset + length]
            reason = self.check_packet(frame)
            if reason is None:
                kept.append(frame)
            else:
                self.dropped[reason] += 1
            offset += length
        return b"".join(kept)


def check_exposure(host: str, outputs: list[tuple[str, int]] | tuple[tuple[str, int], ...], signed: bool,
                   insecure: bool) -> str | None:
    """Why binding ``host`` and sending to ``outputs`` must be refused, None if it may go on:
    beyond loopback only with a signing key, or when ``insecure`` says so."""
    if signed or insecure:
        return None
    beyond = [h for h in [host, *(h for h, _ in outputs)] if not is_loopback(h)]
    if not beyond:
        return None
    return (f"{', '.join(beyond)} is beyond loopback and no signing key was given: anyone on that network "
            "could steer the aircraft; give --signing-key FILE (or [sitl] signing_key_file), or --insecure")


def is_loopback(host: str) -> bool:
    """Whether ``host`` is a loopback address (127.0.0.0/8, ::1 or localhost)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False
