"""The fast framing path must produce and accept exactly what pymavlink does: packing the
scalar telemetry, decoding every message without strings (numeric arrays included)."""

import math
import random
import struct

import pytest
from hypothesis import given
from hypothesis import strategies as st

from contract.wire import Framer, decode_datagram, encoder, framer, mavlink, pack

SCALAR_TYPES = [
    "HEARTBEAT", "SYS_STATUS", "SYSTEM_TIME", "GLOBAL_POSITION_INT", "GPS_RAW_INT", "LOCAL_POSITION_NED",
    "ATTITUDE", "VFR_HUD", "NAV_CONTROLLER_OUTPUT", "POSITION_TARGET_GLOBAL_INT", "WIND", "TIMESYNC",
    "SET_POSITION_TARGET_LOCAL_NED", "SET_POSITION_TARGET_GLOBAL_INT", "COMMAND_LONG", "COMMAND_INT",
    "COMMAND_ACK", "SET_MODE",
]
#: Numeric arrays, decoded on the fast path too (the guidance's SET_ATTITUDE_TARGET among them).
ARRAY_TYPES = ["SET_ATTITUDE_TARGET", "ATTITUDE_TARGET", "HOME_POSITION", "ATTITUDE_QUATERNION"]
_RANGES = {"B": (0, 255), "b": (-128, 127), "H": (0, 65535), "h": (-32768, 32767),
           "I": (0, 2**32 - 1), "i": (-(2**31), 2**31 - 1), "Q": (0, 2**64 - 1), "q": (-(2**63), 2**63 - 1)}
_CODES = {"float": "f", "double": "d", "uint8_t": "B", "int8_t": "b", "uint16_t": "H", "int16_t": "h",
          "uint32_t": "I", "int32_t": "i", "uint64_t": "Q", "int64_t": "q"}


def message_class(name):
    return mavlink.mavlink_map[getattr(mavlink, f"MAVLINK_MSG_ID_{name}")]


def random_value(code, rng):
    if rng.random() < 0.4:
        return 0
    if code in "fd":
        return struct.unpack("<f", struct.pack("<f", rng.uniform(-1e4, 1e4)))[0]
    low, high = _RANGES[code]
    return rng.randint(low, high)


def random_fields(cls, rng):
    """Values in the order of the message's constructor, zero often (to exercise trimming)."""
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))  # wire order
    values = []
    for name, kind in zip(cls.fieldnames, cls.fieldtypes, strict=True):  # constructor order
        if kind == "char":
            values.append(b"text"[: lengths[name]])
            continue
        code, length = _CODES[kind], lengths[name]
        values.append([random_value(code, rng) for _ in range(length)] if length else random_value(code, rng))
    return values


@pytest.mark.parametrize("name", SCALAR_TYPES)
@given(seed=st.integers(0, 2**32 - 1))
def test_framer_packs_what_pymavlink_packs(name, seed):
    rng = random.Random(seed)
    cls = message_class(name)
    fields = random_fields(cls, rng)
    ours, theirs = encoder(7, 3), encoder(7, 3)
    ours.seq = theirs.seq = rng.randint(0, 255)
    packet = framer(name).frame(ours, *fields)
    expected = cls(*fields).pack(theirs)
    assert packet == expected
    assert ours.seq == (theirs.seq + 1) % 256


@pytest.mark.parametrize("name", SCALAR_TYPES + ARRAY_TYPES)
@given(seed=st.integers(0, 2**32 - 1))
def test_decoder_reads_what_pymavlink_reads(name, seed):
    rng = random.Random(seed)
    sender = encoder(rng.randint(1, 255), rng.randint(0, 255))
    cls = message_class(name)

    def packet(fields):  # arrays are packed by pymavlink: the fast packer takes scalars only
        return framer(name).frame(sender, *fields) if name in SCALAR_TYPES else pack(sender, cls(*fields))

    datagram = b"".join(packet(random_fields(cls, rng)) for _ in range(rng.randint(1, 4)))
    ours = decode_datagram(datagram)
    theirs = encoder(255).parse_buffer(datagram)
    assert ours is not None and len(ours) == len(theirs)
    for a, b in zip(ours, theirs, strict=False):
        assert a == b  # type, crc, seq, source and every field
        assert a.get_msgbuf() == b.get_msgbuf()


def test_decoder_leaves_everything_else_to_pymavlink():
    mav = encoder(1)
    good = framer("TIMESYNC").frame(mav, 1, 2)
    statustext = mavlink.MAVLink_statustext_message(4, b"hello").pack(mav)
    broken = good[:-1] + bytes([good[-1] ^ 1])
    mav1 = mavlink.MAVLink_timesync_message(1, 2).pack(mav, force_mavlink1=True)
    assert decode_datagram(good) is not None
    for datagram in (statustext, broken, good[:-3], good + b"\x00", b"\x01" + good, mav1, good + statustext):
        assert decode_datagram(datagram) is None


def test_framer_refuses_messages_with_arrays():
    with pytest.raises(ValueError, match="STATUSTEXT has array or string fields"):
        Framer(message_class("STATUSTEXT"))
    with pytest.raises(ValueError, match="HOME_POSITION has array or string fields"):
        framer("HOME_POSITION")


def test_framed_nan_survives():
    packet = framer("ATTITUDE").frame(encoder(1), 0, math.nan, 0.0, 0.0, 0.0, 0.0, 0.0)
    [message] = decode_datagram(packet)
    assert math.isnan(message.roll)


@pytest.mark.parametrize("name", SCALAR_TYPES + ARRAY_TYPES + ["STATUSTEXT", "PARAM_VALUE"])
@given(seed=st.integers(0, 2**32 - 1))
def test_pack_is_pymavlinks_packing(name, seed):
    # scalar messages go through a Framer, the rest through pymavlink; the bytes are the same
    rng = random.Random(seed)
    cls = message_class(name)
    fields = random_fields(cls, rng)
    ours, theirs = encoder(5, 1), encoder(5, 1)
    ours.seq = theirs.seq = rng.randint(0, 255)
    assert pack(ours, cls(*fields)) == cls(*fields).pack(theirs)
    assert ours.seq == (theirs.seq + 1) % 256
