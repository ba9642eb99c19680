"""Which telemetry each hosted system streams, at what rate, and the controls ArduPlane
honours to change that: SET_MESSAGE_INTERVAL, GET_MESSAGE_INTERVAL and REQUEST_DATA_STREAM.

Rates are whole numbers of guidance ticks: a message at rate r is sent every
round(guidance_hz / r) ticks, from tick 0; an interval shorter than a tick sends every tick.

- SET_MESSAGE_INTERVAL (``GCS_MAVLINK::set_message_interval``, GCS_Common.cpp): -1 stops,
  0 restores the default, below 1 ms means 1 ms, above 60 s means 60 s
  (:mod:`sitl.arduplane.commands` refuses the rest).
- GET_MESSAGE_INTERVAL (``handle_command_get_message_interval``): MESSAGE_INTERVAL with
  the interval in microseconds, -1 when stopped; for a message not streamed, 0 and FAILED.
- REQUEST_DATA_STREAM (``GCS_MAVLINK::handle_request_data_stream``): start_stop 1 sets
  every message of the stream group to req_message_rate Hz (interval 1000 / rate ms, at
  most 60 s), start_stop 0 stops them, other values change nothing; MAV_DATA_STREAM_ALL
  sets every group; no acknowledgement. The groups are ArduPlane's
  (``STREAM_*_msgs`` in ArduPlane/GCS_MAVLink_Plane.cpp), for the messages streamed here.

The bridge has one link, so a rate set by any peer holds for every peer (ArduPlane keeps
rates per link: a router in front of it behaves as the bridge does).
"""

from __future__ import annotations

from collections.abc import Mapping

from contract.wire import mavlink

_EXT_STAT = mavlink.MAV_DATA_STREAM_EXTENDED_STATUS
_POSITION = mavlink.MAV_DATA_STREAM_POSITION
_EXTRA1 = mavlink.MAV_DATA_STREAM_EXTRA1
_EXTRA2 = mavlink.MAV_DATA_STREAM_EXTRA2
_EXTRA3 = mavlink.MAV_DATA_STREAM_EXTRA3

#: Message name -> (default rate Hz, None: the configured telemetry rate; ArduPlane's
#: stream group, None: in none). The order is the order of a tick's burst.
STREAMS: dict[str, tuple[float | None, int | None]] = {
    "HEARTBEAT": (1.0, None),
    "SYS_STATUS": (1.0, _EXT_STAT),
    "SYSTEM_TIME": (1.0, _EXTRA3),
    "HOME_POSITION": (0.2, None),
    # in no stream group (``MSG_ORIGIN``): sent when home is set, on REQUEST_MESSAGE and
    # GET_HOME_POSITION, or at a rate SET_MESSAGE_INTERVAL asks for
    "GPS_GLOBAL_ORIGIN": (0.0, None),
    "GLOBAL_POSITION_INT": (5.0, _POSITION),
    "GPS_RAW_INT": (5.0, _EXT_STAT),
    "POSITION_TARGET_GLOBAL_INT": (1.0, _EXT_STAT),
    "WIND": (1.0, _EXTRA3),
    "LOCAL_POSITION_NED": (None, _POSITION),
    "ATTITUDE": (None, _EXTRA1),
    "VFR_HUD": (None, _EXTRA2),
    "NAV_CONTROLLER_OUTPUT": (None, _EXT_STAT),
    # the autopilot's own time-sync requests (``GCS_MAVLINK::send_timesync``): off unless asked for
    "TIMESYNC": (0.0, None),
}
#: Sent in the first burst whatever their rate, in the order of STREAMS (so before the
#: first LOCAL_POSITION_NED): ArduPilot sends its origin when home is set (``AP_AHRS::set_home``).
AT_START = frozenset({"GPS_GLOBAL_ORIGIN"})
#: Message id -> name, of every stream.
STREAM_NAMES: dict[int, str] = {getattr(mavlink, f"MAVLINK_MSG_ID_{name}"): name for name in STREAMS}
_MAX_INTERVAL_MS = 60_000


def stream_group(stream_id: int) -> list[str]:
    """The streams of MAV_DATA_STREAM ``stream_id`` (all grouped ones for MAV_DATA_STREAM_ALL)."""
    if stream_id == mavlink.MAV_DATA_STREAM_ALL:
        return [name for name, (_, group) in STREAMS.items() if group is not None]
    return [name for name, (_, group) in STREAMS.items() if group == stream_id]


def period_ticks(rate_hz: float, guidance_hz: float) -> int:
    """Ticks between two sends at ``rate_hz`` (0 = never)."""
    if rate_hz == 0:
        return 0
    return max(1, round(guidance_hz / rate_hz))


def resolve_rates_hz(telemetry_hz: float, overrides_hz: Mapping[str, float] = {}) -> dict[str, float]:
    """Rate of every stream: defaults, the telemetry rate, then per-message overrides (0 = off)."""
    unknown = set(overrides_hz) - set(STREAMS)
    if unknown:
        raise ValueError(f"no telemetry stream named {sorted(unknown)}; streams: {', '.join(STREAMS)}")
    rates = {name: telemetry_hz if rate is None else rate for name, (rate, _) in STREAMS.items()}
    rates.update(overrides_hz)
    return rates


class TelemetrySchedule:
    """Which streams one system sends at each tick; rates may change during the run."""

    def __init__(self, guidance_hz: float, rates_hz: Mapping[str, float]) -> None:
        self.guidance_hz = guidance_hz
        self._defaults = dict(rates_hz)
        self._period = {name: period_ticks(rate, guidance_hz) for name, rate in rates_hz.items()}

    def due(self, tick: int) -> list[str]:
        if tick == 0:
            return [name for name, period in self._period.items() if period or name in AT_START]
        return [name for name, period in self._period.items() if period and tick % period == 0]

    def interval_us(self, name: str) -> int:
        """The stream's interval as MESSAGE_INTERVAL reports it (-1 = off)."""
        period = self._period[name]
        return -1 if period == 0 else int(round(period / self.guidance_hz * 1e6))

    def _set_interval_ms(self, name: str, interval_ms: int) -> None:
        self._period[name] = 0 if interval_ms == 0 else max(1, round(interval_ms * 1e-3 * self.guidance_hz))

    def set_interval_us(self, name: str, interval_us: float) -> None:
        """SET_MESSAGE_INTERVAL: -1 off, 0 the default, else the interval of at least 1 ms
        (module docstring)."""
        if interval_us == 0:
            self._period[name] = period_ticks(self._defaults[name], self.guidance_hz)
        elif interval_us < 0:
            self._period[name] = 0
        else:
            self._set_interval_ms(name, min(max(int(interval_us // 1000), 1), _MAX_INTERVAL_MS))

    def request_data_stream(self, stream_id: int, rate_hz: int, start_stop: int) -> None:
        """REQUEST_DATA_STREAM (module docstring)."""
        if start_stop not in (0, 1):
            return
        rate = rate_hz if start_stop == 1 else 0
        interval_ms = 0 if rate <= 0 else min(1000 // rate, _MAX_INTERVAL_MS)
        for name in stream_group(stream_id):
            self._set_interval_ms(name, interval_ms)
