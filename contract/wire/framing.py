"""Fast MAVLink 2 framing of scalar-only messages, byte for byte what pymavlink does.

pymavlink's ``message.pack(mav)`` builds a header object and strips trailing zeros
byte by byte in Python, and its parser walks a datagram one state-machine step per
message; at a few thousand ticks per second those costs dominate. :class:`Framer`
packs the hot telemetry streams, and :func:`decode_datagram` decodes a datagram made
only of clean MAVLink 2 frames of messages without strings (scalars and numeric
arrays, such as SET_ATTITUDE_TARGET's quaternion), signed or not: it checks no signature
(:mod:`contract.wire.signing` does that first). Anything else (strings, MAVLink 1,
garbage) is left to pymavlink; :class:`Framer` packs scalar messages only.
"""

from __future__ import annotations

import operator
import struct
from collections.abc import Container
from typing import Any

from contract.wire.dialect import mavlink

try:
    from fastcrc.crc16 import mcrf4xx as _mcrf4xx  # what pymavlink itself uses when present

    def _crc(data: bytes) -> int:
        return _mcrf4xx(data, 0xFFFF)

except ImportError:  # pragma: no cover - the slow pure-Python CRC of pymavlink

    def _crc(data: bytes) -> int:
        return mavlink.x25crc(data).crc


def checksum(data: bytes) -> int:
    """The MAVLink CRC-16/MCRF4XX of ``data`` (header without magic, payload, CRC_EXTRA)."""
    return _crc(data)


#: Message id -> its CRC_EXTRA byte.
CRC_EXTRA: dict[int, bytes] = {msg_id: bytes((cls.crc_extra,)) for msg_id, cls in mavlink.mavlink_map.items()}
_HEADER = struct.Struct("<BBBBBBBHB")  # magic, len, incompat, compat, seq, sys, comp, msgid low 16, high 8
_CHECKSUM = struct.Struct("<H")


class Framer:
    """Packs one message type given its field values in the order of its ``*_encode`` call."""

    def __init__(self, message_class: Any) -> None:  # a pymavlink message class (untyped)
        if any(message_class.array_lengths):
            raise ValueError(f"{message_class.msgname} has array or string fields; pack it with pymavlink")
        self.msg_id: int = message_class.id
        self._struct = message_class.unpacker
        order = [message_class.fieldnames.index(name) for name in message_class.ordered_fieldnames]
        # pymavlink sends fields sorted by size: reorder, unless the order is already that.
        self._to_wire = None if order == list(range(len(order))) else operator.itemgetter(*order)
        self._crc_extra = bytes((message_class.crc_extra,))

    def frame(self, mav: mavlink.MAVLink, *values: float) -> bytes:
        """The packet from ``mav``'s system and component; advances its sequence number."""
        if self._to_wire is not None:
            values = self._to_wire(values)
        payload = self._struct.pack(*values)
        # MAVLink 2 drops trailing zero bytes of the payload, keeping at least one.
        payload = payload.rstrip(b"\x00") or payload[:1]
        msg_id = self.msg_id
        body = _HEADER.pack(
            253, len(payload), 0, 0, mav.seq, mav.srcSystem, mav.srcComponent, msg_id & 0xFFFF, msg_id >> 16
        ) + payload
        mav.seq = (mav.seq + 1) & 0xFF
        return body + _CHECKSUM.pack(_crc(body[1:] + self._crc_extra))


class _Decoder:
    """Field layout of one message type without strings, for :func:`decode_datagram`."""

    def __init__(self, message_class: Any) -> None:  # a pymavlink message class (untyped)
        self.message_class = message_class
        self.struct = message_class.unpacker
        self.crc_extra = bytes((message_class.crc_extra,))
        lengths = message_class.lengths  # per wire-ordered field: 1, or the array's length
        starts = [sum(lengths[:k]) for k in range(len(lengths))]
        order = [message_class.ordered_fieldnames.index(name) for name in message_class.fieldnames]
        self.to_fields: Any = None
        self.arrays: tuple[tuple[int, int], ...] | None = None
        if any(message_class.array_lengths):
            # (start, length) in the unpacked tuple of each field, constructor order
            self.arrays = tuple((starts[k], lengths[k]) for k in order)
        elif order != list(range(len(order))):
            self.to_fields = operator.itemgetter(*order)

    def fields(self, values: tuple) -> Any:
        """Constructor arguments from the unpacked payload."""
        if self.arrays is not None:
            return [values[s] if n == 1 else list(values[s:s + n]) for s, n in self.arrays]
        return values if self.to_fields is None else self.to_fields(values)


def _numeric(message_class: Any) -> bool:
    """No string fields: numbers and numeric arrays only. (``fieldtypes`` are in constructor
    order, ``array_lengths`` in wire order.)"""
    return "char" not in message_class.fieldtypes


_DECODERS: dict[int, _Decoder] = {
    msg_id: _Decoder(cls) for msg_id, cls in mavlink.mavlink_map.items() if _numeric(cls)
}
_HEADER_BYTES = _HEADER.size
_MAGIC_V2 = 253
_SIGNED = 0x01  # the incompat flag of a signed frame
_SIGNATURE_BYTES = 13


def decode_datagram(data: bytes, wanted: Container[int] | None = None) -> list[mavlink.MAVLink_message] | None:
    """The messages of ``data`` if it is nothing but whole, valid MAVLink 2 frames of
    messages without strings (signed or not; no signature is checked here); None
    otherwise (let pymavlink's parser have it).

    wanted: message ids to decode; frames of other ids are stepped over unchecked (a
    client that reads a few streams need not pay for the rest)."""
    messages = []
    offset = 0
    end = len(data)
    while offset < end:
        if end - offset < _HEADER_BYTES + 2 or data[offset] != _MAGIC_V2:
            return None
        _, length, incompat, compat, seq, system, component, low, high = _HEADER.unpack_from(data, offset)
        frame_end = offset + _HEADER_BYTES + length + 2 + (_SIGNATURE_BYTES if incompat == _SIGNED else 0)
        msg_id = low | (high << 16)
        if wanted is not None and msg_id not in wanted and incompat & ~_SIGNED == 0 and frame_end <= end:
            offset = frame_end
            continue
        decoder = _DECODERS.get(msg_id)
        if incompat & ~_SIGNED != 0 or frame_end > end or decoder is None:
            return None
        frame = data[offset:frame_end]
        crc = _CHECKSUM.unpack_from(frame, _HEADER_BYTES + length)[0]
        if crc != _crc(frame[1:_HEADER_BYTES + length] + decoder.crc_extra):
            return None
        payload = frame[_HEADER_BYTES:_HEADER_BYTES + length]
        size = decoder.struct.size
        # Trailing zeros were dropped when it was packed; anything beyond the known size is ignored.
        values = decoder.struct.unpack(payload[:size] if length >= size else payload + bytes(size - length))
        message = decoder.message_class(*decoder.fields(values))
        # What pymavlink's decode() sets, so the message behaves like one it parsed.
        message._header = mavlink.MAVLink_header(msg_id, incompat, compat, length, seq, system, component)
        message._msgbuf = bytearray(frame)
        message._payload = payload
        message._crc = crc
        if incompat == _SIGNED:
            message._signed = True
            message._link_id = frame[-_SIGNATURE_BYTES]
        messages.append(message)
        offset = frame_end
    return messages


_SCALAR_FRAMERS: dict[int, Framer | None] = {}


def decode_or_parse(data: bytes, wanted: Container[int] | None, parser: Any) -> tuple[list[Any], bool]:
    """The messages of a datagram: by :func:`decode_datagram`, or, where that gives up
    (garbage, a packet split across datagrams), by pymavlink's ``parser`` (a
    ``mavlink.MAVLink``), its bad data dropped. Also whether the fast path gave up."""
    decoded = decode_datagram(data, wanted)
    if decoded is not None:
        return list(decoded), False
    parsed = parser.parse_buffer(data) or []
    return [m for m in parsed if not isinstance(m, mavlink.MAVLink_bad_data)], True


def pack(mav: mavlink.MAVLink, message: mavlink.MAVLink_message) -> bytes:
    """The packet of any message from ``mav``'s system, as pymavlink packs it (by a
    :class:`Framer` for a scalar message); advances its sequence number (``message.pack``
    alone does not)."""
    msg_id = message.get_msgId()  # not .id: a field of that name (STATUSTEXT's) hides it
    if msg_id not in _SCALAR_FRAMERS:
        cls = mavlink.mavlink_map.get(msg_id)
        _SCALAR_FRAMERS[msg_id] = Framer(cls) if cls is not None and not any(cls.array_lengths) else None
    scalar = _SCALAR_FRAMERS[msg_id]
    if scalar is not None:
        return scalar.frame(mav, *[getattr(message, name) for name in message.fieldnames])
    packet = message.pack(mav)
    mav.seq = (mav.seq + 1) & 0xFF
    return packet


def framer(name: str) -> Framer:
    """The :class:`Framer` of the message called ``name`` (e.g. "ATTITUDE")."""
    return Framer(mavlink.mavlink_map[getattr(mavlink, f"MAVLINK_MSG_ID_{name}")])
