"""What the guidance process writes: ``guidance.npz`` (per tick and vehicle) and
``guidance.json`` (:class:`GuideResult`, the run's counters)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence, Set
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from contract import tick_count
from guidance.guide.autopilot import AutopilotSession
from guidance.guide.commands import AircraftOutput
from guidance.guide.telemetry import WindObservation
from guidance.law import PROFILE, GuidanceCommand, Link, Motion, VirtualLeader
from guidance.mission import Mission

_COLUMNS = (
    "commanded_airspeed_mps", "commanded_turn_rate_rps", "commanded_bank_rad", "sent_airspeed_mps",
    "measured_airspeed_mps", "measured_turn_rate_rps", "target_north_m", "target_east_m",
    "target_heading_rad", "target_speed_mps", "root_north_m", "root_east_m", "root_heading_rad",
    "used_wind_north_mps", "used_wind_east_mps", "estimated_wind_north_mps", "estimated_wind_east_mps",
    "measured_track_rad", "measured_yaw_rad", "turn_efficiency",
)
#: ``wind_source`` where a vehicle was not seen (else :class:`guidance.guide.telemetry.WindUsed`).
UNSEEN_SOURCE = -1
#: ``effective_parent`` of the acting root and of a lost vehicle.
NO_PARENT = -1
#: ``effective_parent`` of a follower of the root's continued profile (guidance.law.reparent.PROFILE).
PROFILE_PARENT = -2
_PROFILE_COLUMNS = ("profile_north_m", "profile_east_m", "profile_heading_rad", "profile_speed_mps",
                    "profile_turn_rate_rps")


@dataclass
class GuideResult:
    """What the guidance process did (written as guidance.json).

    ticks: guidance steps; clock: ``lockstep`` (ticked by the endpoint) or ``own`` (its own
    clock at guidance_hz). setpoints_sent: SET_ATTITUDE_TARGETs; airspeed_commands_sent,
    altitude_commands_sent: GUIDED_CHANGE_SPEED / _ALTITUDE commands. commands: per aircraft,
    per command, the COMMAND_ACK results (and ``unacknowledged``); command_failures: all
    answers but ACCEPTED, plus the unanswered. released: aircraft someone else took out of
    the commanded mode ({"time_s", "mode"}). aircraft: per aircraft, the dialect and the
    parameters read. error: why the guidance stopped early, if it did. lost_contact: the
    endpoint went silent before the end. telemetry_reordered, telemetry_repeated: telemetry
    dropped for being older than what was held, and duplicates ignored
    (:class:`guidance.guide.telemetry.AircraftTelemetry`); stale_motions: aircraft-ticks whose
    sample was too old to fly against; link_delay_s: per aircraft, the last one-way delay
    estimate, s (:mod:`guidance.guide.latency`).
    endpoint went silent before the end. events: each loss, return, rejoin, re-parent and
    succession ({"time_s", "vehicle", "kind", "from_parent", "to_parent", "why"},
    :class:`guidance.law.reparent.Event`); final_parents: each vehicle's effective parent at the
    end (None: the acting root, or lost; ``(profile)``: the root's continued profile).
    endpoint went silent before the end. signing_dropped: with a signing key, the packets
    received that were dropped unverified, by reason (``unsigned``, ``bad_signature``,
    ``replayed``, ``garbage``; docs/security.md). end_reason: why the flight ended
    (:class:`guidance.guide.ending.EndReason`: mission, bridge, signal, link_lost, error);
    end_mode: the mode every aircraft was switched to (None: left in GUIDED); stopped_by:
    the signal that stopped it, if one did; end: per aircraft, how its end went
    (:class:`guidance.guide.ending.EndOutcome`: mode, result, attempts, settled_s, answer,
    heartbeat_mode). origin_changes: EKF origin resets seen
    (a GPS_GLOBAL_ORIGIN other than the one held), each taken; ``aircraft`` holds each one's
    origin, its changes and malformed origins dropped; telemetry_unplaced: LOCAL_POSITION_NEDs
    dropped for coming before their aircraft's origin.
    """

    ticks: int = 0
    clock: str = ""
    setpoints_sent: int = 0
    airspeed_commands_sent: int = 0
    altitude_commands_sent: int = 0
    command_failures: int = 0
    origin_changes: int = 0
    telemetry_received: int = 0
    datagrams_undecoded: int = 0
    autopilot_timesync_requests: int = 0
    telemetry_reordered: int = 0
    telemetry_repeated: int = 0
    telemetry_unplaced: int = 0
    stale_motions: int = 0
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    lost_contact: bool = False
    ended_by_bridge: bool = False
    error: str | None = None
    commands: dict[str, dict[str, dict[str, int]]] = field(default_factory=dict)
    released: dict[str, dict[str, Any]] = field(default_factory=dict)
    aircraft: dict[str, dict[str, Any]] = field(default_factory=dict)
    link_delay_s: dict[str, float] = field(default_factory=dict)
    events: list[dict[str, Any]] = field(default_factory=list)
    final_parents: dict[str, str | None] = field(default_factory=dict)
    signing_dropped: dict[str, int] = field(default_factory=dict)
    end_reason: str | None = None
    end_mode: str | None = None
    stopped_by: str | None = None
    end: dict[str, dict[str, Any]] = field(default_factory=dict)

    def note_signing_drops(self, links: Iterable[Any]) -> None:
        """Set :attr:`signing_dropped` to the sum over ``links`` (each with a ``signing_dropped``)."""
        total: dict[str, int] = {}
        for link in links:
            for reason, count in link.signing_dropped.items():
                total[reason] = total.get(reason, 0) + count
        self.signing_dropped = total


class GuideRecorder:
    """Per-tick commands and targets, written to ``guidance.npz`` (root column first).

    commanded_airspeed_mps, commanded_turn_rate_rps: the law's (v, omega) for every vehicle
    it computed them for; commanded_bank_rad: the bank sent, and sent_airspeed_mps: the
    airspeed command in force, the last GUIDED_CHANGE_SPEED sent (both NaN where nothing
    was sent: before an aircraft took commands, after it was released, while muted);
    turn_efficiency: the kappa the bank was computed with (:class:`guidance.motion.bank.TurnEfficiency`).
    measured_airspeed_mps, measured_turn_rate_rps: the (v, omega) the law was given for each
    vehicle: for a parent flying this guidance's command, the velocity it flies toward
    (docs/paper.md §9); else its speed through the air mass (ground velocity less the wind)
    and its air-track rate estimate (a virtual root's profile).
    Per flown aircraft, from the sample its motion came from: used_wind_*_mps, the wind it
    was flown with (m/s toward north and east), and wind_source where it came from (int8:
    0 none, 1 WIND message, 2 estimate, -1 unseen); estimated_wind_*_mps, the estimate
    (NaN before one); measured_track_rad, the air-relative track (the heading given to the
    law); measured_yaw_rad, ATTITUDE's yaw. NaN where not seen.
    The links flown (:mod:`guidance.law.reparent`): effective_parent, per tick and follower, the
    column of its effective parent (int16; :data:`NO_PARENT` for the acting root or a lost
    vehicle, :data:`PROFILE_PARENT` for the root's continued profile), and
    parent_offset_forward_m, parent_offset_right_m the (composed) offset from it, m; lost,
    whether the vehicle was lost; profile_*: the continued profile's pose and (v, omega)
    (1-D, NaN while a flown root has not been lost)."""

    def __init__(self, mission: Mission) -> None:
        self.names = mission.tree.names
        n = tick_count(mission.duration_s, mission.rates.guidance_hz) + 1
        self.guidance_hz = mission.rates.guidance_hz
        shape = (n, len(self.names))
        self.time_s = np.arange(n) / mission.rates.guidance_hz
        self.seen = np.zeros(n, dtype=bool)
        self.arrays = {key: np.full(shape, np.nan) for key in _COLUMNS}
        self.wind_source = np.full(shape, UNSEEN_SOURCE, dtype=np.int8)
        # ticks not recorded keep the mission's own links
        self.effective_parent = np.full(shape, NO_PARENT, dtype=np.int16)
        self.lost = np.zeros(shape, dtype=bool)
        self.link_arrays = {key: np.full(shape, np.nan) for key in ("parent_offset_forward_m", "parent_offset_right_m")}
        self._column = {name: n for n, name in enumerate(self.names)} | {PROFILE: PROFILE_PARENT}
        for link in mission.tree.links:
            self._set_link(slice(None), link)
        self.profile = {key: np.full(n, np.nan) for key in _PROFILE_COLUMNS}

    def record(
        self,
        time_s: float,
        motions: Mapping[str, Motion],
        commands: Mapping[str, GuidanceCommand],
        sent: Mapping[str, tuple[float, float, float]],
        leader: VirtualLeader | None,
        observations: Mapping[str, WindObservation | None] | None = None,
    ) -> None:
        """Row round(time_s * guidance_hz): the motions the law was given, its ``commands``,
        per aircraft commanded the (bank, airspeed in force, turn efficiency) sent, and per aircraft seen the
        wind and track of its sample (``observations``); times past the end are dropped."""
        k = int(round(time_s * self.guidance_hz))
        if not 0 <= k < len(self.time_s):
            return
        self.seen[k] = True
        a = self.arrays
        for n, name in enumerate(self.names):
            observation = (observations or {}).get(name)
            if observation is not None:
                self._observe(k, n, observation)
            if name in sent:
                a["commanded_bank_rad"][k, n], a["sent_airspeed_mps"][k, n], a["turn_efficiency"][k, n] = sent[name]
            motion = motions.get(name)
            if motion is not None:
                a["measured_airspeed_mps"][k, n] = motion.speed_mps
                a["measured_turn_rate_rps"][k, n] = motion.turn_rate_rps
            cmd = commands.get(name)
            if cmd is None:
                continue
            a["commanded_airspeed_mps"][k, n] = cmd.airspeed_mps
            a["commanded_turn_rate_rps"][k, n] = cmd.turn_rate_rps
            if cmd.target is not None:
                a["target_north_m"][k, n] = cmd.target.north_m
                a["target_east_m"][k, n] = cmd.target.east_m
                a["target_heading_rad"][k, n] = cmd.target.heading_rad
                a["target_speed_mps"][k, n] = cmd.target.speed_mps
        if leader is not None:
            a["root_north_m"][k, 0], a["root_east_m"][k, 0] = leader.pose.x_m, leader.pose.y_m
            a["root_heading_rad"][k, 0] = leader.pose.theta_rad

    def record_links(self, time_s: float, links: Sequence[Link], profile: VirtualLeader | None,
                     lost: Set[str]) -> None:
        """Row round(time_s * guidance_hz) of the links flown, who is lost and the continued profile."""
        k = int(round(time_s * self.guidance_hz))
        if not 0 <= k < len(self.time_s):
            return
        self.effective_parent[k] = NO_PARENT
        for array in self.link_arrays.values():
            array[k] = np.nan
        for link in links:
            self._set_link(k, link)
        for name in lost:
            self.lost[k, self._column[name]] = True
        if profile is not None:
            m = profile.motion()
            for key, value in zip(_PROFILE_COLUMNS, (m.north_m, m.east_m, m.heading_rad, m.speed_mps,
                                                     m.turn_rate_rps), strict=True):
                self.profile[key][k] = value

    def _set_link(self, rows: int | slice, link: Link) -> None:
        n = self._column[link.name]
        self.effective_parent[rows, n] = self._column[link.parent]
        self.link_arrays["parent_offset_forward_m"][rows, n] = link.offset.forward_m
        self.link_arrays["parent_offset_right_m"][rows, n] = link.offset.right_m

    def _observe(self, k: int, n: int, observation: WindObservation) -> None:
        a = self.arrays
        a["used_wind_north_mps"][k, n], a["used_wind_east_mps"][k, n] = observation.wind_ne_mps
        if observation.estimate_ne_mps is not None:
            a["estimated_wind_north_mps"][k, n], a["estimated_wind_east_mps"][k, n] = observation.estimate_ne_mps
        a["measured_track_rad"][k, n] = observation.track_rad
        a["measured_yaw_rad"][k, n] = observation.yaw_rad
        self.wind_source[k, n] = int(observation.used)

    def save(self, path: Path, final_parents: Mapping[str, str | None] | None = None) -> None:
        """Write guidance.npz; ``final_parents``: each member's parent at the end ('' for none)."""
        finals = final_parents or {}
        columns: dict[str, Any] = {
            "final_parent": np.array([finals.get(name) or "" for name in self.names]),
            "time_s": self.time_s, "names": np.array(self.names), "seen": self.seen, **self.arrays,
            "wind_source": self.wind_source, "effective_parent": self.effective_parent, "lost": self.lost,
            **self.link_arrays, **self.profile,
        }
        np.savez(path, **columns)


def tally(result: GuideResult, aircraft: Mapping[str, tuple[AutopilotSession, AircraftOutput | None]]) -> None:
    """Fill ``result``'s per-aircraft tables and totals from each aircraft's session and output."""
    for name, (session, output) in aircraft.items():
        result.commands[name] = session.acks.counts
        if session.released is not None:
            result.released[name] = {"time_s": session.released[0], "mode": session.released[1]}
            if session.reengaged:
                result.released[name]["commanded_again_s"] = session.reengaged
        result.aircraft[name] = {
            "system": session.system_id,
            "dialect": None if session.dialect is None else session.dialect.name,
            "phase": session.phase.value,
            "parameters": session.parameter_values,
            "output": None if output is None else asdict(output.counts),
            "origin": None if session.origin is None else asdict(session.origin),
            "origin_changes": session.origin_changes,
            "bad_origins": session.bad_origins,
        }
    counts = [output.counts for _, output in aircraft.values() if output is not None]
    result.setpoints_sent = sum(c.attitude_targets for c in counts)
    result.airspeed_commands_sent = sum(c.airspeed_commands for c in counts)
    result.altitude_commands_sent = sum(c.altitude_commands for c in counts)
    result.command_failures = sum(session.acks.failures() for session, _ in aircraft.values())
    result.origin_changes = sum(session.origin_changes for session, _ in aircraft.values())
