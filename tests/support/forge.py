"""The datagrams a hostile MAVLink peer sends, drawn from a seeded generator (no sockets).

Each datagram holds one thing of one :class:`Kind`: bytes that are not MAVLink, a MAVLink 2
frame cut short or with a byte changed, a well-formed message (valid CRC) an attacker
would send to take or disturb control of an aircraft, telemetry forged as if from an
aircraft's own system id, a lockstep answer, or a replay of a packet captured on the
network. With ``bad_signature`` every forged message is signed, with a key that is not the
mission's: the frame is a valid signed MAVLink 2 frame whose signature does not verify.
"""

from __future__ import annotations

import math
import random
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from enum import StrEnum

from contract.wire import LOCKSTEP_COMPONENT_ID, LOCKSTEP_SYSTEM_ID, encoder, mavlink

#: ArduPlane custom modes an attacker switches to (ArduPlane/mode.h, Mode::Number):
#: MANUAL, CIRCLE, FBWA, RTL, LOITER, GUIDED.
ATTACK_MODES = (0, 1, 5, 11, 12, 15)
#: Parameters an attacker would change (ArduPlane's names): limits and the failsafe.
ATTACK_PARAMETERS = ("GUIDED_TIMEOUT", "AIRSPEED_MIN", "AIRSPEED_MAX", "ROLL_LIMIT_DEG", "SYSID_THISMAV")
#: The attacker's own identity when it pretends to be a ground station.
ATTACKER_SYSTEM_ID = 255
ATTACKER_COMPONENT_ID = mavlink.MAV_COMP_ID_MISSIONPLANNER
#: Signing timestamps count 10 us since 2015-01-01 (MAVLink 2 signing); fixed, so the bytes
#: repeat for a seed: 2026-01-01.
SIGNING_EPOCH_10US = 347_155_200 * 100_000
MAX_CAPTURED = 512
_HEADER_BYTES = 10  # MAVLink 2: start, length, flags (2), sequence, system, component, message id (3)


class Kind(StrEnum):
    """What one hostile datagram is; the keys of :attr:`Forge.sent`."""

    RANDOM_BYTES = "random_bytes"
    TRUNCATED = "truncated"  # a well-formed MAVLink 2 frame cut short
    CORRUPTED = "corrupted"  # a well-formed frame with a byte of its payload or CRC changed: its CRC fails
    ATTITUDE_TARGET = "set_attitude_target"
    POSITION_TARGET = "set_position_target"  # LOCAL_NED or GLOBAL_INT
    COMMAND_LONG = "command_long"  # DO_SET_MODE, DO_CHANGE_SPEED, GUIDED_CHANGE_*
    COMMAND_INT = "command_int"
    SET_MODE = "set_mode"
    PARAM_SET = "param_set"
    TIMESYNC_ANSWER = "timesync_answer"  # TIMESYNC(tc1 = ts1): a lockstep answer
    SPOOFED_TELEMETRY = "spoofed_telemetry"  # from an aircraft's system id, for the guidance
    REPLAY = "replay"  # a packet captured on the network (or given), sent again unchanged


#: The kinds that are forged, well-formed messages (signed when ``bad_signature``).
FORGED = frozenset(Kind) - {Kind.RANDOM_BYTES, Kind.TRUNCATED, Kind.CORRUPTED, Kind.REPLAY}
#: The kinds no MAVLink parser can read as a message.
GARBAGE = frozenset({Kind.RANDOM_BYTES, Kind.TRUNCATED, Kind.CORRUPTED})
_COMMANDS = (
    mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_CMD_DO_CHANGE_SPEED, mavlink.MAV_CMD_GUIDED_CHANGE_SPEED,
    mavlink.MAV_CMD_GUIDED_CHANGE_ALTITUDE, mavlink.MAV_CMD_GUIDED_CHANGE_HEADING,
)


@dataclass(frozen=True)
class ForgeConfig:
    """What to forge. system_ids: the aircraft's MAVLink system ids, targeted by commands
    (or 0, every system) and worn by spoofed telemetry. kinds: the kinds drawn, each
    equally likely (a replay only once something was captured or given). seed: the
    generator's seed. bad_signature: sign every forged message with ``wrong_key`` (32
    bytes), never the mission's. replays: packets to replay besides those captured."""

    system_ids: tuple[int, ...] = (1,)
    kinds: tuple[Kind, ...] = tuple(Kind)
    seed: int = 1
    bad_signature: bool = False
    wrong_key: bytes = bytes(range(32))
    replays: tuple[bytes, ...] = ()

    def __post_init__(self) -> None:
        if not self.system_ids or not all(1 <= s <= 255 for s in self.system_ids):
            raise ValueError(f"system_ids must be one or more MAVLink system ids 1-255, got {self.system_ids!r}")
        if not self.kinds:
            raise ValueError("kinds must name at least one Kind")
        if len(self.wrong_key) != 32:
            raise ValueError(f"wrong_key must be 32 bytes (a MAVLink 2 signing key), got {len(self.wrong_key)}")


class Forge:
    """Draws hostile datagrams from ``config``; counts each by kind in :attr:`sent`."""

    def __init__(self, config: ForgeConfig) -> None:
        self.config = config
        self._rng = random.Random(config.seed)
        self._encoders: dict[tuple[int, int], mavlink.MAVLink] = {}
        self._captured: deque[bytes] = deque(config.replays, maxlen=MAX_CAPTURED + len(config.replays))
        self._parser = encoder(ATTACKER_SYSTEM_ID)
        self.last_tick_ns = 0
        self.sent: dict[str, int] = {kind.value: 0 for kind in config.kinds}
        self.signed = 0

    # ---- what was heard ----------------------------------------------------------------

    def capture(self, datagram: bytes) -> None:
        """Keep every packet of a datagram heard on the network for replay, and the newest
        lockstep tick (a TIMESYNC with tc1 = 0 from the lockstep clock) to answer."""
        for message in self._parser.parse_buffer(datagram) or ():
            if message.get_type() == "BAD_DATA":
                continue
            self._captured.append(bytes(message.get_msgbuf()))
            lockstep = (message.get_srcSystem(), message.get_srcComponent()) == (LOCKSTEP_SYSTEM_ID,
                                                                                  LOCKSTEP_COMPONENT_ID)
            if message.get_type() == "TIMESYNC" and message.tc1 == 0 and lockstep:
                self.last_tick_ns = int(message.ts1)
        self._parser = encoder(ATTACKER_SYSTEM_ID)  # a partial packet must not swallow the next datagram

    @property
    def captured(self) -> int:
        """How many packets are held for replay."""
        return len(self._captured)

    # ---- what is sent ------------------------------------------------------------------

    def next_datagram(self) -> tuple[Kind, bytes]:
        """The next hostile datagram and its kind, counted in :attr:`sent`."""
        kinds = [k for k in self.config.kinds if k is not Kind.REPLAY or self._captured]
        if not kinds:  # only replays asked for, and nothing to replay yet
            kinds = [Kind.RANDOM_BYTES]
        kind = self._rng.choice(kinds)
        data = self._draw(kind)
        self.sent[kind.value] = self.sent.get(kind.value, 0) + 1
        return kind, data

    def _draw(self, kind: Kind) -> bytes:
        rng = self._rng
        if kind is Kind.RANDOM_BYTES:
            data = bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 300)))
            return b"\xfd" + data[1:] if rng.random() < 0.5 else data  # half look like a MAVLink 2 start
        if kind is Kind.REPLAY:
            return rng.choice(self._captured)
        if kind in (Kind.TRUNCATED, Kind.CORRUPTED):
            frame = self._pack(self._message(rng.choice(sorted(FORGED))), sign=False)
            if kind is Kind.TRUNCATED:
                return frame[:rng.randint(1, len(frame) - 1)]
            # after the 10-byte header: a changed message id would read as a message of
            # unknown type, which no parser can check
            at = rng.randint(_HEADER_BYTES, len(frame) - 1)
            return frame[:at] + bytes([frame[at] ^ rng.randint(1, 255)]) + frame[at + 1:]
        return self._pack(self._message(kind), sign=self.config.bad_signature)

    def _pack(self, forged: tuple[int, int, mavlink.MAVLink_message], sign: bool) -> bytes:
        system_id, component_id, message = forged
        key = (system_id, component_id)
        if key not in self._encoders:
            mav = encoder(system_id, component_id)
            mav.signing.secret_key = self.config.wrong_key
            mav.signing.timestamp = SIGNING_EPOCH_10US
            self._encoders[key] = mav
        mav = self._encoders[key]
        mav.signing.sign_outgoing = sign
        self.signed += sign
        return bytes(message.pack(mav))

    def _target(self) -> int:
        return self._rng.choice([0, *self.config.system_ids])

    def _message(self, kind: Kind) -> tuple[int, int, mavlink.MAVLink_message]:
        """(source system, source component, message) of a forged message of ``kind``."""
        rng, gcs = self._rng, (ATTACKER_SYSTEM_ID, ATTACKER_COMPONENT_ID)
        if kind is Kind.ATTITUDE_TARGET:
            roll = rng.uniform(-0.8, 0.8)
            q = [math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0]
            return (*gcs, mavlink.MAVLink_set_attitude_target_message(0, self._target(), 1, 0xC6, q, 0, 0, 0, 0))
        if kind is Kind.POSITION_TARGET:
            return (*gcs, self._position_target())
        if kind in (Kind.COMMAND_LONG, Kind.COMMAND_INT):
            return (*gcs, self._command(kind is Kind.COMMAND_LONG))
        if kind is Kind.SET_MODE:
            mode = rng.choice(ATTACK_MODES)
            return (*gcs, mavlink.MAVLink_set_mode_message(self._target(), 1, mode))
        if kind is Kind.PARAM_SET:
            name = rng.choice(ATTACK_PARAMETERS).encode()
            value = rng.uniform(0.0, 100.0)
            return (*gcs, mavlink.MAVLink_param_set_message(self._target(), 1, name, value,
                                                            mavlink.MAV_PARAM_TYPE_REAL32))
        if kind is Kind.TIMESYNC_ANSWER:
            tick = self.last_tick_ns or rng.randrange(1, 10**12)
            return (*gcs, mavlink.MAVLink_timesync_message(tick, tick))
        return (rng.choice(self.config.system_ids), 1, self._telemetry())

    def _position_target(self) -> mavlink.MAVLink_message:
        rng = self._rng
        if rng.random() < 0.5:
            return mavlink.MAVLink_set_position_target_local_ned_message(
                0, self._target(), 1, mavlink.MAV_FRAME_LOCAL_OFFSET_NED, 0xFFF8, 0.0, 0.0,
                rng.uniform(-300.0, 300.0), 0, 0, 0, 0, 0, 0, 0, 0)
        return mavlink.MAVLink_set_position_target_global_int_message(
            0, self._target(), 1, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0xFFF8, 0, 0,
            rng.uniform(0.0, 600.0), 0, 0, 0, 0, 0, 0, 0, 0)

    def _command(self, long: bool) -> mavlink.MAVLink_message:
        rng = self._rng
        command = rng.choice(_COMMANDS)
        if command == mavlink.MAV_CMD_DO_SET_MODE:
            params = [float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(rng.choice(ATTACK_MODES)), 0.0, 0.0]
        elif command == mavlink.MAV_CMD_GUIDED_CHANGE_HEADING:
            params = [0.0, rng.uniform(0.0, 360.0), 5.0, 0.0]  # course over ground, deg
        else:  # speed (airspeed type 0 for DO_CHANGE_SPEED) or altitude
            params = [0.0, rng.uniform(15.0, 80.0), 0.0, 0.0]
            if command == mavlink.MAV_CMD_GUIDED_CHANGE_ALTITUDE:
                params = [0.0, 0.0, rng.uniform(-50.0, 600.0), 0.0]
        if long:
            return mavlink.MAVLink_command_long_message(self._target(), 1, command, 0, *params, 0.0, 0.0, 0.0)
        return mavlink.MAVLink_command_int_message(self._target(), 1, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
                                                   command, 0, 0, *params, 0, 0, 0.0)

    def _telemetry(self) -> mavlink.MAVLink_message:
        """A telemetry message as an aircraft sends it, with values steering a follower wrong."""
        rng = self._rng
        choice = rng.randrange(5)
        if choice == 0:
            n, e = rng.uniform(-2000.0, 2000.0), rng.uniform(-2000.0, 2000.0)
            return mavlink.MAVLink_local_position_ned_message(rng.randrange(1, 2**32), n, e, -300.0,
                                                              rng.uniform(-60, 60), rng.uniform(-60, 60), 0.0)
        if choice == 1:
            return mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_FIXED_WING, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                                     217, rng.choice(ATTACK_MODES), mavlink.MAV_STATE_ACTIVE, 3)
        if choice == 2:
            speed = rng.uniform(0.0, 80.0)
            return mavlink.MAVLink_vfr_hud_message(speed, speed, rng.randrange(0, 360), 50, 300.0, 0.0)
        if choice == 3:
            return mavlink.MAVLink_attitude_message(rng.randrange(1, 2**32), rng.uniform(-1, 1), 0.0,
                                                    rng.uniform(-math.pi, math.pi), 0.0, 0.0, rng.uniform(-1, 1))
        return mavlink.MAVLink_wind_message(rng.uniform(-180.0, 180.0), rng.uniform(0.0, 40.0), 0.0)


def kinds_of(names: Sequence[str]) -> tuple[Kind, ...]:
    """The kinds named (their values); raises ValueError naming an unknown one."""
    known = {k.value: k for k in Kind}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ValueError(f"unknown hostile kinds {unknown!r}; expected some of: {', '.join(known)}")
    return tuple(known[n] for n in names)
