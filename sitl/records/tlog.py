"""Telemetry logs in the standard .tlog format that MAVProxy, QGroundControl and
pymavlink's tools read: each raw MAVLink packet preceded by an 8-byte big-endian
timestamp in microseconds since the Unix epoch.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from pathlib import Path
from typing import BinaryIO

_TIMESTAMP = struct.Struct(">Q")
_BUFFER_BYTES = 1 << 20


def tlog_timestamp_us(start_unix_s: float, time_s: float) -> int:
    """The tlog timestamp of simulation time ``time_s`` for a run that starts at ``start_unix_s``.

    Start and offset are rounded separately, so the same simulation time always gives
    the same stamp whatever the start.
    """
    return int(round(start_unix_s * 1e6)) + int(round(time_s * 1e6))


class TlogWriter:
    """Append packets to one .tlog file; writes are buffered, not flushed per packet."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        # open for the writer's lifetime: close() ends it
        self._file: BinaryIO | None = self.path.open("wb", buffering=_BUFFER_BYTES)
        self._stamp = b""
        self._stamp_us = -1
        self.packets = 0

    def write(self, timestamp_us: int, packet: bytes) -> None:
        """Record one MAVLink packet at ``timestamp_us``."""
        self.write_many(timestamp_us, (packet,))

    def write_many(self, timestamp_us: int, packets: Sequence[bytes]) -> None:
        """Record several packets that share one timestamp (a tick's burst)."""
        if self._file is None:
            raise ValueError(f"tlog {self.path} is closed")
        if timestamp_us != self._stamp_us:  # most packets of a tick share one stamp
            self._stamp = _TIMESTAMP.pack(timestamp_us)
            self._stamp_us = timestamp_us
        stamp = self._stamp
        self._file.write(b"".join([part for packet in packets for part in (stamp, packet)]))
        self.packets += len(packets)

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
