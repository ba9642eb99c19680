"""Whether each aircraft is alive, from what the guidance hears of it over MAVLink.

An aircraft that has been alive (heard, and in the commanded mode) is lost when any of:

- silence: no new LOCAL_POSITION_NED sample (a time_boot_ms later than the newest) for more
  than ``parent_timeout_s`` of the guidance's time. The default, 2 s, is 20 samples of a
  10 Hz stream: with 20 % of the datagrams lost independently, 18 losses in a row (what
  2 s less 0.2 s of latency leaves) come with probability 0.2^18 ~ 3e-13 per sample, about
  1e-8 over a 30 minute flight of five aircraft, while a parent really gone is followed
  blind for only 2 s (90 m at 45 m/s, along the arc the law predicts it on);
- mode: its HEARTBEAT's custom_mode is not the commanded one (ArduPlane: GUIDED), whoever
  changed it, or it is back in that mode but not yet handed to the guidance (its request
  for the mode not yet answered, or refused: someone else holds it);
- a dead engine: VFR_HUD.throttle (the inner loop's demand, %) at or above
  :data:`ENGINE_OUT_THROTTLE_PCT` while VFR_HUD.climb is below :data:`ENGINE_OUT_SINK_MPS`
  and the aircraft is more than :data:`ENGINE_OUT_DEFICIT_M` below its commanded altitude,
  all for :data:`ENGINE_OUT_HOLD_S`. A healthy aircraft below its altitude at full throttle
  climbs (TECS puts the throttle up to climb); one sinking at full throttle has no thrust.
  The c172p glides at about 3.5-4 m/s of sink (a glide ratio near 9 at 35 m/s), well past
  1 m/s; the 10 m deficit is twice the altitude excursions a c172p makes in moderate
  turbulence at full throttle, and 2 s of all three together rules out a single gusty sample.

It is alive again when fresh telemetry comes, it is in the commanded mode and the engine
condition is gone. An aircraft never yet alive (still in its handshake) is not lost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from guidance.guide.autopilot import AutopilotSession
from guidance.guide.telemetry import AircraftTelemetry
from guidance.mission import PARENT_TIMEOUT_S

#: Throttle demand of a dead engine's aircraft trying to hold its altitude, % (VFR_HUD.throttle).
ENGINE_OUT_THROTTLE_PCT = 95.0
#: Climb rate below which an aircraft at full throttle is sinking, m/s (VFR_HUD.climb, up positive).
ENGINE_OUT_SINK_MPS = -1.0
#: Altitude below the commanded one, m, for a dead engine.
ENGINE_OUT_DEFICIT_M = 10.0
#: How long the three must hold together, s.
ENGINE_OUT_HOLD_S = 2.0


@dataclass
class _Watch:
    """One aircraft's evidence: the newest sample's time_boot_ms and when it came (s of the
    guidance's time), since when its engine looks dead, and whether it was ever alive."""

    sample_ms: int | None = None
    heard_s: float = -math.inf
    engine_since_s: float | None = None
    ever_alive: bool = False
    why: str | None = None


class Liveness:
    """Alive/lost per aircraft. parent_timeout_s: silence after which one is lost, s.
    altitudes_m: each aircraft's commanded altitude, m above home."""

    def __init__(self, parent_timeout_s: float = PARENT_TIMEOUT_S,
                 altitudes_m: dict[str, float] | None = None) -> None:
        if not (math.isfinite(parent_timeout_s) and parent_timeout_s > 0):
            raise ValueError(f"parent_timeout_s must be a positive time, s, got {parent_timeout_s!r}")
        self.parent_timeout_s = parent_timeout_s
        self.altitudes_m = dict(altitudes_m or {})
        self._watch: dict[str, _Watch] = {}

    def heard(self, name: str, local: Any, now_s: float) -> None:
        """A LOCAL_POSITION_NED of ``name`` came at ``now_s``: fresh if its sample is newer."""
        w = self._watch.setdefault(name, _Watch())
        if w.sample_ms is None or local.time_boot_ms > w.sample_ms:
            w.sample_ms, w.heard_s = int(local.time_boot_ms), now_s

    def lost_reason(self, name: str, now_s: float, session: AutopilotSession,
                    telemetry: AircraftTelemetry) -> str | None:
        """Why ``name`` is lost at ``now_s`` (None: alive, or never yet alive)."""
        w = self._watch.setdefault(name, _Watch())
        why = self._reason(name, w, now_s, session, telemetry)
        if why is None and session.commandable:
            w.ever_alive = True
        w.why = why if w.ever_alive else None
        return w.why

    def lost(self) -> set[str]:
        """The aircraft found lost at the last :meth:`lost_reason` of each."""
        return {name for name, w in self._watch.items() if w.why is not None}

    def _reason(self, name: str, w: _Watch, now_s: float, session: AutopilotSession,
                telemetry: AircraftTelemetry) -> str | None:
        if now_s - w.heard_s > self.parent_timeout_s + 1e-9:
            return f"no telemetry for {self.parent_timeout_s:g} s"
        dialect = session.dialect
        if dialect is not None and session.mode is not None and not dialect.is_commandable(session.mode):
            return f"switched to {dialect.mode_name(session.mode)}"
        if not session.commandable:
            return "in the commanded mode, not handed to the guidance"
        if self._engine_out(name, w, now_s, telemetry):
            return "descending with a dead engine"
        return None

    def _engine_out(self, name: str, w: _Watch, now_s: float, telemetry: AircraftTelemetry) -> bool:
        vfr, local = telemetry.vfr, telemetry.local
        commanded = self.altitudes_m.get(name)
        dead = (vfr is not None and local is not None and commanded is not None
                and vfr.throttle >= ENGINE_OUT_THROTTLE_PCT and vfr.climb < ENGINE_OUT_SINK_MPS
                and -local.z < commanded - ENGINE_OUT_DEFICIT_M)
        if not dead:
            w.engine_since_s = None
            return False
        if w.engine_since_s is None:
            w.engine_since_s = now_s
        return now_s - w.engine_since_s >= ENGINE_OUT_HOLD_S - 1e-9
