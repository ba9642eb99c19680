"""Rerun logging of a run, from the bridge's truth (docs/rerun.md lists every entity path).

:class:`RerunLogger` is a tick observer. Each tick it copies the vehicles' states and
the commands guidance asked for into a :class:`~sitl.viewer.buffer.TickBuffer` (no
Rerun call); about once a second of wall time, and when the run ends, it sends
everything new with ``send_columns`` on a ``sim_time`` timeline (seconds), one call per
entity. Targets, distances and relative positions are derived from the truth with the
mission's tree, as :mod:`sitl.runs.summary` does (headings are air-relative track
angles), so the viewer and summary.json agree; the drawn aircraft point their noses (yaw).
Where the recording goes is :mod:`sitl.viewer.output`; how it looks is
:mod:`sitl.viewer.blueprint`.

Setting Rerun up (importing it takes a few tenths of a second) starts at the first tick
in a background thread, while the guidance process is still starting; ticks are only
buffered until it is done, so the run never waits for it.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from aircraft import VehicleCommand, VehicleState
from contract import tick_count
from guidance.law import VirtualLeader
from guidance.mission import Mission
from sitl.records import Track, adjoint_targets, convergence_time, relative_positions, target_distances
from sitl.viewer.blueprint import TIMELINE, default_blueprint, length_scale_m, log_static, member_colors
from sitl.viewer.buffer import ALT, CMD_ALT, CMD_V, CMD_W, FLOWN_V, FLOWN_W, HDG, TRK, WE, WN, E, N, TickBuffer, V, W
from sitl.viewer.output import RerunOutput, open_sinks
from sitl.viewer.sdk import load_rerun

log = logging.getLogger(__name__)

APPLICATION_ID = "formation"
#: Wall seconds between sends: a live viewer updates about this often.
FLUSH_INTERVAL_S = 1.0
#: Wall seconds between sends when only a file is written: fewer, larger sends cost less,
#: and a run that is killed still leaves all but the last few seconds in the file.
FILE_FLUSH_INTERVAL_S = 5.0
#: Map and 3-D rows per second of sim time (time series keep every tick).
MAP_RATE_HZ = 10.0
#: The trail behind each vehicle: this many sim seconds, sampled at this many points.
TRAIL_S = 60.0
TRAIL_POINTS = 60
#: Wall seconds to wait for a live viewer to take the last data at the end of a run.
CLOSE_TIMEOUT_S = 5.0
#: Text-log level of each bridge event kind (others are INFO).
_EVENT_LEVELS = {
    "failsafe": "ERROR",
    "failsafe_cleared": "INFO",
    "clamp": "WARN",
    "ignored": "WARN",
    "mode": "INFO",
    "statustext": "INFO",
    "lockstep_timeout": "WARN",
    "startup_timeout": "WARN",
    "not_converged": "WARN",
}


def _plane(north: np.ndarray, east: np.ndarray) -> np.ndarray:
    """Map coordinates (east, -north): Rerun's 2-D y points down, so north is up."""
    return np.stack([east, -north], axis=-1)


def _space(north: np.ndarray, east: np.ndarray, up: np.ndarray) -> np.ndarray:
    """3-D coordinates (east, north, up), right-handed z-up."""
    return np.stack([east, north, up], axis=-1)


class RerunLogger:
    """Tick observer that logs a run to Rerun (see the module docstring and docs/rerun.md).

    ``mission`` gives the vehicles (in bridge order), the tree, offsets, envelopes and a
    virtual root. ``output`` says where the recording goes. The bridge calls
    :meth:`on_commands` before each :meth:`on_tick` with the commands guidance asked for.
    flush_interval_s: wall seconds between sends (default :data:`FLUSH_INTERVAL_S` with a
    live viewer, :data:`FILE_FLUSH_INTERVAL_S` for a file only). map_rate_hz: map and 3-D
    rows per second of sim time.
    """

    def __init__(
        self,
        mission: Mission,
        output: RerunOutput,
        flush_interval_s: float | None = None,
        map_rate_hz: float = MAP_RATE_HZ,
    ) -> None:
        if not output.enabled:
            raise ValueError("RerunLogger needs an output (an .rrd path, a viewer URL or spawn)")
        self.mission = mission
        self.output = output
        if flush_interval_s is None:
            flush_interval_s = FLUSH_INTERVAL_S if output.live else FILE_FLUSH_INTERVAL_S
        self.flush_interval_s = flush_interval_s
        self.vehicles = tuple(v.name for v in mission.vehicles)
        root = mission.tree.root.name
        self.virtual_root = root if mission.virtual_root is not None else None
        # members: flown vehicles in bridge order, then a virtual root
        self.members = self.vehicles + ((root,) if self.virtual_root else ())
        self._links = mission.tree.links
        leader = (VirtualLeader(mission.formation.profile, mission.virtual_root, mission.leader_frame)
                  if mission.virtual_root else None)
        capacity = tick_count(mission.duration_s, mission.rates.guidance_hz) + 1  # grows if a run goes on
        self._buffer = TickBuffer(self.members, len(self.vehicles), capacity, leader,
                                  mission.formation.altitudes_m.get(root, 0.0), mission.wind_ne_mps)
        self._map_stride = max(1, round(mission.rates.guidance_hz / map_rate_hz))
        self._trail_stride = max(1, round(TRAIL_S / TRAIL_POINTS * mission.rates.guidance_hz))
        self._arrow_m = 0.4 * length_scale_m(mission)
        self._sent_rows = 0  # rows [0, _sent_rows) are in the recording
        self._events: list[tuple[float, str, str, str]] = []
        self._rr: Any = None
        self._rec: Any = None
        self._setup: threading.Thread | None = None
        self._setup_error: BaseException | None = None
        self._last_flush_wall_s = 0.0
        self._closed = False

    # ---- observer ------------------------------------------------------------------

    def on_commands(self, time_s: float, requests: Sequence[VehicleCommand]) -> None:
        """The commands guidance asked for (before clamping), one per vehicle."""
        self._buffer.set_requests(requests)

    def on_tick(self, time_s: float, states: Sequence[VehicleState], failsafe: Sequence[bool]) -> None:
        """Store the tick at sim time ``time_s`` (s); send what is new when the flush interval is up."""
        setup = self._setup if self._setup is not None else self._begin_setup()
        self._buffer.append(time_s, states)
        now_s = time.monotonic()
        if now_s - self._last_flush_wall_s >= self.flush_interval_s and not setup.is_alive():
            self._flush()
            self._last_flush_wall_s = now_s

    def on_event(self, time_s: float, vehicle: str, kind: str, text: str) -> None:
        """A bridge event at sim time ``time_s`` (s), sent with the next flush."""
        self._events.append((time_s, vehicle, kind, text))

    def close(self) -> None:
        """Send what is left, the convergence events, and finish the recording."""
        if self._closed:
            return
        self._closed = True
        if self._setup is None:
            if self._buffer.rows == 0 and not self._events:
                return
            self._begin_setup()
        self._flush(final=True)
        self._log_convergence()
        self._send_events()
        try:
            self._rec.flush(timeout_sec=CLOSE_TIMEOUT_S)
        except RuntimeError as err:  # a live viewer went away; the file sink is unaffected
            log.warning("rerun: %s", err)
        self._rec.disconnect()

    # ---- setup ---------------------------------------------------------------------

    def _begin_setup(self) -> threading.Thread:
        self._setup = threading.Thread(target=self._run_setup, name="rerun-setup", daemon=True)
        self._setup.start()
        self._last_flush_wall_s = time.monotonic()
        return self._setup

    def _run_setup(self) -> None:
        try:
            self._start()
        except BaseException as err:  # handed to the bridge's thread at the first send
            self._setup_error = err

    def _ready(self) -> None:
        """Wait for the setup thread; raise what it raised."""
        assert self._setup is not None
        self._setup.join()
        if self._setup_error is not None:
            raise self._setup_error

    def _start(self) -> None:
        rr = load_rerun()
        self._rr = rr
        rec = rr.RecordingStream(APPLICATION_ID)
        rec.set_sinks(*open_sinks(self.output), default_blueprint=default_blueprint(self.mission))
        rec.send_recording_name(self.mission.name)
        self._rec = rec
        log_static(rec, self.mission, member_colors(self.mission))

    # ---- sending -------------------------------------------------------------------

    def _track(self, name: str, rows: slice | np.ndarray) -> Track:
        k = self._buffer.column(name)
        p = self._buffer.pose[rows]
        return Track(p[:, N, k], p[:, E, k], p[:, TRK, k], p[:, V, k], p[:, W, k], p[:, HDG, k])

    def _send(self, path: str, time_s: np.ndarray, columns: Any) -> None:
        self._rec.send_columns(path, indexes=[self._rr.TimeColumn(TIMELINE, duration=time_s)], columns=columns)

    def _scalars(self, path: str, time_s: np.ndarray, values: np.ndarray) -> None:
        self._send(path, time_s, self._rr.Scalars.columns(scalars=values))

    def _flush(self, final: bool = False) -> None:
        """Send rows [_sent_rows, rows) and the pending events."""
        self._ready()
        start, stop = self._sent_rows, self._buffer.rows
        if stop > start:
            self._send_series(start, stop)
            self._send_formation_series(start, stop)
            self._send_map(start, stop, final)
            self._sent_rows = stop
        self._send_events()

    def _send_series(self, start: int, stop: int) -> None:
        """Each vehicle's airspeed, turn rate and altitude: truth, flown, and the commands if reported."""
        rows = slice(start, stop)
        buffer = self._buffer
        t = buffer.time_s[rows]
        pose, cmd = buffer.pose[rows], buffer.cmd[rows]
        for k, spec in enumerate(self.mission.vehicles):
            base = f"vehicles/{spec.name}"
            airspeed = pose[:, V, k]
            self._scalars(f"{base}/airspeed_mps/truth", t, airspeed)
            self._scalars(f"{base}/airspeed_mps/flown", t, cmd[:, FLOWN_V, k])
            self._scalars(f"{base}/airspeed_mps/stall", t, np.full(len(t), spec.envelope.stall_airspeed_mps))
            self._scalars(f"{base}/stall_margin_mps", t, airspeed - spec.envelope.stall_airspeed_mps)
            self._scalars(f"{base}/turn_rate_rps/truth", t, pose[:, W, k])
            self._scalars(f"{base}/turn_rate_rps/flown", t, cmd[:, FLOWN_W, k])
            self._scalars(f"{base}/altitude_m/truth", t, pose[:, ALT, k])
            self._scalars(f"{base}/wind_mps/north", t, pose[:, WN, k])
            self._scalars(f"{base}/wind_mps/east", t, pose[:, WE, k])
            asked = ~np.isnan(cmd[:, CMD_V, k])
            if asked.any():  # only when the bridge reports commands
                ta = t[asked]
                self._scalars(f"{base}/airspeed_mps/command", ta, cmd[asked, CMD_V, k])
                self._scalars(f"{base}/turn_rate_rps/command", ta, cmd[asked, CMD_W, k])
                self._scalars(f"{base}/altitude_m/command", ta, cmd[asked, CMD_ALT, k])

    def _send_formation_series(self, start: int, stop: int) -> None:
        """Each follower's distance to its target (kept for the convergence event), its
        position in its parent's body frame, and its offset as the goal."""
        rows = slice(start, stop)
        t = self._buffer.time_s[rows]
        for link in self._links:
            parent, own = self._track(link.parent, rows), self._track(link.name, rows)
            distance = target_distances(parent, own, link.offset.forward_m, link.offset.right_m)
            self._buffer.distance_m[rows, self._buffer.column(link.name)] = distance
            relative = relative_positions(parent, own)
            base = f"vehicles/{link.name}"
            self._scalars(f"{base}/target_distance_m", t, distance)
            self._scalars(f"{base}/relative_position_m/forward", t, relative[:, 0])
            self._scalars(f"{base}/relative_position_m/right", t, relative[:, 1])
            self._scalars(f"{base}/relative_position_m/forward_goal", t, np.full(len(t), link.offset.forward_m))
            self._scalars(f"{base}/relative_position_m/right_goal", t, np.full(len(t), link.offset.right_m))

    def _map_ticks(self, start: int, stop: int, final: bool) -> np.ndarray:
        """The rows in [start, stop) that get a map row: every ``_map_stride``-th, and the last one at the end."""
        ticks = np.arange(start, stop)
        ticks = ticks[ticks % self._map_stride == 0]
        if final and (len(ticks) == 0 or ticks[-1] != stop - 1):
            ticks = np.append(ticks, stop - 1)
        return ticks

    def _send_map(self, start: int, stop: int, final: bool) -> None:
        """Poses, trails, targets and tree edges at the map rate, in 2-D (east, -north) and
        3-D (east, north, altitude)."""
        ticks = self._map_ticks(start, stop, final)
        if len(ticks) == 0:
            return
        self._send_poses(ticks)
        self._send_targets(ticks)
        self._send_edges(ticks)

    def _send_poses(self, ticks: np.ndarray) -> None:
        """Each member's nose arrow (its yaw) and its trail over the last :data:`TRAIL_S` seconds."""
        rr, p, arrow = self._rr, self._buffer.pose, self._arrow_m
        t = self._buffer.time_s[ticks]
        # trail sample rows: oldest first, the newest being the tick itself
        back = self._trail_stride * np.arange(TRAIL_POINTS, -1, -1)
        trail_rows = np.maximum(ticks[:, None] - back[None, :], 0)
        for name in self.members:
            k = self._buffer.column(name)
            n, e, h, alt = p[ticks, N, k], p[ticks, E, k], p[ticks, HDG, k], p[ticks, ALT, k]
            s, c = np.sin(h) * arrow, np.cos(h) * arrow
            self._send(f"map/{name}/pose", t, rr.Arrows2D.columns(origins=_plane(n, e), vectors=_plane(c, s)))
            self._send(f"world/{name}/pose", t, rr.Arrows3D.columns(
                origins=_space(n, e, alt), vectors=_space(c, s, np.zeros_like(c))))
            tn, te, ta = p[trail_rows, N, k], p[trail_rows, E, k], p[trail_rows, ALT, k]
            self._send(f"map/{name}/trail", t, rr.LineStrips2D.columns(strips=_plane(tn, te)))
            self._send(f"world/{name}/trail", t, rr.LineStrips3D.columns(strips=_space(tn, te, ta)))

    def _send_targets(self, ticks: np.ndarray) -> None:
        """Each follower's target: an arrow on the map, a point at the follower's altitude in 3-D."""
        rr, p, arrow = self._rr, self._buffer.pose, self._arrow_m
        t = self._buffer.time_s[ticks]
        for link in self._links:
            parent = self._track(link.parent, ticks)
            tn, te, th = adjoint_targets(parent, link.offset.forward_m, link.offset.right_m)
            alt = p[ticks, ALT, self._buffer.column(link.name)]
            self._send(f"map/{link.name}/target", t, rr.Arrows2D.columns(
                origins=_plane(tn, te), vectors=_plane(np.cos(th) * arrow, np.sin(th) * arrow)))
            self._send(f"world/{link.name}/target", t, rr.Points3D.columns(positions=_space(tn, te, alt)))

    def _send_edges(self, ticks: np.ndarray) -> None:
        """One row per tick of every tree edge as a segment parent -> child."""
        if not self._links:
            return
        rr, p = self._rr, self._buffer.pose
        t = self._buffer.time_s[ticks]
        edges_2d, edges_3d = [], []
        for link in self._links:
            k, j = self._buffer.column(link.name), self._buffer.column(link.parent)
            ends_n = np.stack([p[ticks, N, j], p[ticks, N, k]], axis=1)
            ends_e = np.stack([p[ticks, E, j], p[ticks, E, k]], axis=1)
            ends_u = np.stack([p[ticks, ALT, j], p[ticks, ALT, k]], axis=1)
            edges_2d.append(_plane(ends_n, ends_e))
            edges_3d.append(_space(ends_n, ends_e, ends_u))
        lengths = [len(self._links)] * len(ticks)
        # (ticks, edges, 2 ends, dims) -> one row of `count` strips per tick
        strips_2d = np.stack(edges_2d, axis=1).reshape(-1, 2, 2)
        strips_3d = np.stack(edges_3d, axis=1).reshape(-1, 2, 3)
        self._send("map/edges", t, rr.LineStrips2D.columns(strips=strips_2d).partition(lengths))
        self._send("world/edges", t, rr.LineStrips3D.columns(strips=strips_3d).partition(lengths))

    def _send_events(self) -> None:
        if not self._events:
            return
        by_path: dict[str, list[tuple[float, str, str]]] = {}
        for time_s, vehicle, kind, text in self._events:
            who = vehicle or "bridge"
            by_path.setdefault(f"events/{who}", []).append((time_s, f"{who}: {text}", _EVENT_LEVELS.get(kind, "INFO")))
        self._events.clear()
        for path, rows in by_path.items():
            rows.sort(key=lambda r: r[0])
            self._send(path, np.array([r[0] for r in rows]),
                       self._rr.TextLog.columns(text=[r[1] for r in rows], level=[r[2] for r in rows]))

    def _log_convergence(self) -> None:
        """One event per follower: when it entered its tolerance for good, as summary.json computes it."""
        n = self._buffer.rows
        if n == 0:
            return
        tolerance_m = self.mission.tolerance_m
        time_s = self._buffer.time_s[:n]
        for link in self._links:
            distance = self._buffer.distance_m[:n, self._buffer.column(link.name)]
            converged_s = convergence_time(time_s, distance, tolerance_m)
            if converged_s is None:
                self._events.append((float(time_s[-1]), link.name, "not_converged",
                                     f"not within {tolerance_m:g} m of its target at the end"))
            else:
                self._events.append((converged_s, link.name, "converged",
                                     f"converged: within {tolerance_m:g} m of its target from {converged_s:.2f} s on"))
