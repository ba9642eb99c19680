"""The outcome of a run, from the simulator's truth: summary.json and the printed table.

Airspeeds come from the bridge's truth record, never from commands. Formation errors
are distances to each follower's adjoint orbit g_j g_bar_ji (eq. (19)), computed from
the parent's true position, air-relative track angle (the unicycle's heading) and
velocities. The summary is built as dataclasses and turned into JSON in one place
(:meth:`Summary.to_dict`).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from guidance.mission import UNICYCLE, Mission, VehicleSpec
from sitl.records import (
    GuidanceRecord,
    Track,
    Truth,
    final_parent,
    follower_figures,
    load_guidance_record,
    load_truth,
    member_tracks,
    relative_positions,
    settled_start,
    wind_errors,
)
from sitl.runs.recovery import FaultRecovery, fault_recoveries
from sitl.runs.separation import Separation, closest_approach

#: An aircraft lower than this above home has hit the ground.
CRASH_HEIGHT_M = 1.0


@dataclass(frozen=True)
class VehicleSummary:
    """One flown vehicle over the run (formation fields are None for the root).

    formation_error_final_m: RMS distance to the target over the last fifth of the run.
    formation_error_{mean,rms,p95,max}_m: the distance over the settled part, which starts
    at settled_from_s (the run's second half, for every follower). wind_used_rms_error_mps,
    wind_estimate_rms_error_mps: RMS error of the wind the guidance used and of its own
    estimate against the true wind over the settled part, m/s; None when the run did not
    record them. final_parent: the parent it followed at the end (docs/leader-loss.md).
    final_mode: the flight mode it was in when the run ended, the simulator's (bridge.json
    final_modes: what the aircraft flies, where the guidance's last HEARTBEAT may be a second
    old or lost on the link), else the guidance's last HEARTBEAT; end_result: how the
    guidance's switch to the mission's end mode went (guidance.json ``end``: confirmed,
    accepted, refused, unanswered, not_ours, left; docs/mavlink.md)."""

    name: str
    system_id: int
    parent: str | None
    aircraft: str
    stall_airspeed_mps: float
    min_airspeed_mps: float
    max_airspeed_mps: float
    final_airspeed_mps: float
    final_turn_rate_rps: float
    min_altitude_m: float
    min_commanded_airspeed_mps: float | None
    formation_error_final_m: float | None
    formation_error_mean_m: float | None
    formation_error_rms_m: float | None
    formation_error_p95_m: float | None
    formation_error_max_m: float | None
    settled_from_s: float | None
    convergence_time_s: float | None
    final_relative_position_m: list[float] | None
    failsafe_s: float
    clamped_s: float
    airspeed_above_stall: bool
    crashed: bool
    lost_contact: bool
    wind_used_rms_error_mps: float | None = None
    wind_estimate_rms_error_mps: float | None = None
    final_parent: str | None = None
    final_mode: str | None = None
    end_result: str | None = None


@dataclass(frozen=True)
class WindSummary:
    """The mission's air: steady wind (north, east, speed, m/s), turbulence level, number of
    discrete gusts, and the frame a virtual leader moves in."""

    north_mps: float
    east_mps: float
    speed_mps: float
    turbulence: str
    gusts: int
    leader_frame: str

    @classmethod
    def of(cls, mission: Mission) -> WindSummary:
        """The wind entry of ``mission``."""
        wind = mission.wind
        return cls(wind.north_mps, wind.east_mps, wind.speed_mps, wind.turbulence.value, len(wind.gusts),
                   mission.leader_frame.value)


@dataclass(frozen=True)
class PairSummary:
    """Two members over the settled half of the run (see :func:`pair_statistics`)."""

    a: str
    b: str
    distance_min_m: float
    distance_max_m: float
    b_in_a_spread_m: list[float]
    a_in_b_spread_m: list[float]
    b_in_a_mean_m: list[float]


@dataclass(frozen=True)
class MavlinkCounts:
    """What crossed the link, from the bridge's and the guidance's own counts (None: not recorded).

    attitude_targets_sent / commands_sent: the guidance's SET_ATTITUDE_TARGETs and GUIDED
    commands (change of airspeed and of altitude); the bridge's side: what it received, the
    attitude targets it flew (``roll_limited`` of them at the roll limit), each command's
    result by name, its mode changes and what it ignored, by reason."""

    attitude_targets_sent: int | None
    attitude_targets_received: int | None
    attitude_targets_flown: int | None
    roll_limited: int | None
    commands_sent: int | None
    commands_received: int | None
    command_results: dict[str, int]
    mode_changes: int | None
    ignored: dict[str, int]
    telemetry_sent: int | None
    telemetry_received_by_guidance: int | None
    lockstep_timeouts: int | None


@dataclass(frozen=True)
class Checks:
    """The pass/fail checks of a run; the run is ok when every one holds. separation: no
    two flown vehicles came closer than the mission's min_separation_m; recovered: every
    follower came back within tolerance after every fault (:mod:`sitl.runs.recovery`)."""

    airspeed_above_stall: bool
    no_crash: bool
    contact: bool
    converged: bool
    separation: bool
    recovered: bool = True

    @property
    def failed(self) -> list[str]:
        """Names of the checks that failed, in order."""
        return [name for name, ok in asdict(self).items() if not ok]


@dataclass(frozen=True)
class Processes:
    """Exit codes of the run's two processes."""

    bridge_rc: int
    guidance_rc: int


@dataclass(frozen=True)
class Summary:
    """Everything summary.json holds."""

    mission: str
    mission_file: str
    formation_type: str
    clock: str
    sim_time_s: float
    wall_time_s: float
    real_time_factor: float | None
    tolerance_m: float
    min_separation_m: float | None
    wind: WindSummary
    mavlink: MavlinkCounts
    checks: Checks
    vehicles: list[VehicleSummary]
    pairs: list[PairSummary]
    processes: Processes | None = None
    separation: Separation | None = None
    faults: list[FaultRecovery] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when every check passed."""
        return not self.checks.failed

    def to_dict(self) -> dict[str, Any]:
        """The JSON form, keys in summary.json's order."""
        fields = asdict(self)
        processes = fields.pop("processes")
        ordered = {key: fields[key] for key in ("mission", "mission_file", "formation_type", "clock", "sim_time_s",
                                                "wall_time_s", "real_time_factor", "tolerance_m", "min_separation_m",
                                                "wind", "mavlink", "checks")}
        ordered["separation"] = fields["separation"]
        ordered["faults"] = fields["faults"]
        ordered["ok"] = self.ok
        ordered["vehicles"] = fields["vehicles"]
        ordered["pairs"] = fields["pairs"]
        if processes is not None:
            ordered["processes"] = processes
        return ordered

    def write(self, path: Path) -> dict[str, Any]:
        """Write summary.json; returns what was written."""
        content = self.to_dict()
        path.write_text(json.dumps(content, indent=2) + "\n")
        return content


def _load_json(path: Path) -> dict[str, Any]:
    return json.loads(path.read_text()) if path.exists() else {}


def vehicle_summary(
    mission: Mission,
    spec: VehicleSpec,
    truth: Truth,
    tracks: dict[str, Track],
    guidance: GuidanceRecord | None,
    failsafe_s: float,
) -> VehicleSummary:
    """One flown vehicle's figures (see :class:`VehicleSummary` for the windows)."""
    n = truth.vehicle(spec.name)
    airspeed = truth.airspeed_mps[:, n]
    min_commanded = None
    commanded = None if guidance is None else guidance.column("commanded_airspeed_mps", spec.name)
    if commanded is not None and np.isfinite(commanded).any():
        min_commanded = float(np.nanmin(commanded))
    formation = follower_figures(mission, spec.name, truth, tracks, guidance)
    settled_from_s = formation.settled_from_s
    if settled_from_s is None:
        settled_from_s = float(truth.time_s[settled_start(truth.time_s)])
    used_error, estimate_error = wind_errors(truth, guidance, spec.name, settled_from_s)
    mean_m, rms_m, p95_m, max_m = formation.statistics
    min_airspeed = float(airspeed.min())
    min_altitude = float(truth.altitude_m[:, n].min())
    return VehicleSummary(
        name=spec.name,
        system_id=mission.system_id(spec.name),
        parent=mission.tree.member(spec.name).parent,
        aircraft=spec.aircraft,
        stall_airspeed_mps=spec.envelope.stall_airspeed_mps,
        min_airspeed_mps=min_airspeed,
        max_airspeed_mps=float(airspeed.max()),
        final_airspeed_mps=float(airspeed[-1]),
        final_turn_rate_rps=float(truth.turn_rate_rps[-1, n]),
        min_altitude_m=min_altitude,
        min_commanded_airspeed_mps=min_commanded,
        formation_error_final_m=formation.final_m,
        formation_error_mean_m=mean_m,
        formation_error_rms_m=rms_m,
        formation_error_p95_m=p95_m,
        formation_error_max_m=max_m,
        settled_from_s=formation.settled_from_s,
        convergence_time_s=formation.convergence_s,
        final_relative_position_m=formation.relative_m,
        failsafe_s=failsafe_s,
        clamped_s=float(truth.clamped[:, n].sum() / mission.rates.guidance_hz),
        airspeed_above_stall=bool(min_airspeed > spec.envelope.stall_airspeed_mps) and bool(airspeed.min() > 0),
        crashed=spec.aircraft != UNICYCLE and min_altitude < CRASH_HEIGHT_M,
        lost_contact=bool(truth.failsafe[-1, n]) or failsafe_s >= mission.duration_s - 1e-9,
        wind_used_rms_error_mps=used_error,
        wind_estimate_rms_error_mps=estimate_error,
        final_parent=final_parent(mission, guidance, spec.name),
    )


def _with_end(vehicle: VehicleSummary, bridge: dict[str, Any], guide: dict[str, Any]) -> VehicleSummary:
    """``vehicle`` with its final mode and end result (see :class:`VehicleSummary`)."""
    end = guide.get("end", {}).get(vehicle.name, {})
    final_mode = bridge.get("final_modes", {}).get(vehicle.name) or end.get("heartbeat_mode")
    return replace(vehicle, final_mode=final_mode, end_result=end.get("result"))


def mavlink_counts(bridge: dict[str, Any], guide: dict[str, Any]) -> MavlinkCounts:
    """The link's counts from bridge.json and guidance.json."""
    counters = bridge.get("counters", {})
    guided = [guide.get(key) for key in ("airspeed_commands_sent", "altitude_commands_sent")]
    return MavlinkCounts(
        attitude_targets_sent=guide.get("setpoints_sent"),
        attitude_targets_received=counters.get("attitude_targets_received"),
        attitude_targets_flown=counters.get("attitude_targets_flown"),
        roll_limited=counters.get("roll_limited"),
        commands_sent=None if None in guided else sum(n for n in guided if n is not None),
        commands_received=counters.get("commands_received"),
        command_results=counters.get("command_results", {}),
        mode_changes=counters.get("mode_changes"),
        ignored=counters.get("ignored", {}),
        telemetry_sent=counters.get("telemetry_sent"),
        telemetry_received_by_guidance=guide.get("telemetry_received"),
        lockstep_timeouts=counters.get("lockstep_timeouts"),
    )


def summarize(
    mission: Mission, run_dir: Path, wall_time_s: float | None = None, processes: Processes | None = None
) -> Summary:
    """Build the summary of the run whose files are in ``run_dir``. processes: the exit codes,
    when known; a guidance process that failed counts as lost contact."""
    truth = load_truth(run_dir / "truth.npz")
    bridge = _load_json(run_dir / "bridge.json")
    guide = _load_json(run_dir / "guidance.json")
    guidance = load_guidance_record(run_dir)
    tracks = member_tracks(mission, truth)
    n_ticks = len(truth.time_s)
    failsafe_s = bridge.get("failsafe_s", {})
    vehicles = [
        _with_end(vehicle_summary(mission, spec, truth, tracks, guidance, float(failsafe_s.get(spec.name, 0.0))),
                  bridge, guide)
        for spec in mission.vehicles
    ]
    pairs = pair_statistics(tracks, list(mission.tree.names), slice(int(math.floor(0.5 * (n_ticks - 1))), n_ticks))
    sim_time_s = float(truth.time_s[-1]) if n_ticks else 0.0
    wall = wall_time_s if wall_time_s is not None else bridge.get("wall_time_s", float("nan"))
    guidance_failed = processes is not None and processes.guidance_rc != 0
    separation = closest_approach(truth, mission.min_separation_m)
    faults = fault_recoveries(mission, truth, tracks, guidance, bridge.get("events", []))
    checks = Checks(
        airspeed_above_stall=all(v.airspeed_above_stall for v in vehicles),
        no_crash=not any(v.crashed for v in vehicles),
        contact=not any(v.lost_contact for v in vehicles) and not guide.get("lost_contact", False)
        and not guidance_failed,
        converged=all(v.convergence_time_s is not None for v in vehicles if v.parent is not None),
        separation=separation is None or separation.ok,
        recovered=all(f.recovered for f in faults),
    )
    return Summary(
        mission=mission.name,
        mission_file=mission.path,
        formation_type=mission.classification.kind.value,
        clock=mission.clock,
        sim_time_s=sim_time_s,
        wall_time_s=wall,
        real_time_factor=sim_time_s / wall if wall and wall > 0 else None,
        tolerance_m=mission.tolerance_m,
        min_separation_m=None if separation is None else separation.distance_m,
        wind=WindSummary.of(mission),
        mavlink=mavlink_counts(bridge, guide),
        checks=checks,
        vehicles=vehicles,
        pairs=pairs,
        processes=processes,
        separation=separation,
        faults=faults,
    )


def pair_statistics(tracks: dict[str, Track], names: list[str], window: slice) -> list[PairSummary]:
    """For every pair (a, b) over ``window``: distance range and the peak-to-peak spread
    of b's position in a's body frame and of a's in b's ([forward, right], m).

    A strict rigid-body formation (Definition 2) keeps both spreads near zero for every
    pair; a weak one (Definition 1) only for pairs with the common vehicle (Prop 4)."""
    result = []
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            ta, tb = tracks[a], tracks[b]
            distance = np.hypot(tb.north_m - ta.north_m, tb.east_m - ta.east_m)[window]
            b_in_a = relative_positions(ta, tb)[window]
            a_in_b = relative_positions(tb, ta)[window]
            result.append(PairSummary(
                a=a,
                b=b,
                distance_min_m=float(distance.min()),
                distance_max_m=float(distance.max()),
                b_in_a_spread_m=[float(x) for x in np.ptp(b_in_a, axis=0)],
                a_in_b_spread_m=[float(x) for x in np.ptp(a_in_b, axis=0)],
                b_in_a_mean_m=[float(x) for x in b_in_a.mean(axis=0)],
            ))
    return result
