"""Fly a formation in one process, without MAVLink: vehicles, guidance and a record.

Guidance runs every ``guidance_dt_s``; between ticks each vehicle integrates its last
command. Tests and the paper demo use this loop; ``formation run`` puts MAVLink
between the two halves instead.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from aircraft import Vehicle, VehicleCommand, VehicleState
from contract import tick_count
from guidance.law import (
    FormationController,
    FormationSpec,
    GuidanceCommand,
    LeaderFrame,
    Motion,
    Pose,
    VirtualLeader,
    measured_motion,
)
from guidance.motion import mean_wind


def motion_of(state: VehicleState, with_velocity: bool = False) -> Motion:
    """What guidance sees of a vehicle, as the MAVLink guidance does: its air-relative
    track as heading, position, airspeed, air-relative turn rate and the wind at it. The
    state is the vehicle's at the tick itself, so its rates are sampled at the tick's time."""
    return measured_motion(
        state.track_rad,
        state.north_m,
        state.east_m,
        state.airspeed_mps,
        state.turn_rate_rps,
        velocity_ne_mps=(state.velocity_north_mps, state.velocity_east_mps) if with_velocity else None,
        wind_ne_mps=(state.wind_north_mps, state.wind_east_mps),
    )


@dataclass
class SimulationRecord:
    """Per tick k and vehicle column n (order of ``names``, root first), SI units.

    heading_rad, north_m, east_m, airspeed_mps, turn_rate_rps: truth (the virtual root's
    column holds its integrated pose). commanded_airspeed_mps, commanded_turn_rate_rps:
    what guidance asked for (NaN for a root column). target_*: each follower's adjoint
    orbit (NaN for the root).
    """

    names: tuple[str, ...]
    time_s: np.ndarray
    heading_rad: np.ndarray
    north_m: np.ndarray
    east_m: np.ndarray
    airspeed_mps: np.ndarray
    turn_rate_rps: np.ndarray
    commanded_airspeed_mps: np.ndarray
    commanded_turn_rate_rps: np.ndarray
    target_heading_rad: np.ndarray
    target_north_m: np.ndarray
    target_east_m: np.ndarray

    def column(self, name: str) -> int:
        """Column index of vehicle ``name``."""
        return self.names.index(name)

    def pose(self, name: str, k: int) -> Pose:
        """Pose of ``name`` at tick ``k``."""
        n = self.column(name)
        return Pose(float(self.heading_rad[k, n]), float(self.north_m[k, n]), float(self.east_m[k, n]))

    def distance_to_target_m(self, name: str) -> np.ndarray:
        """||p_i - p_tilde_i|| over time for follower ``name``."""
        n = self.column(name)
        return np.hypot(self.north_m[:, n] - self.target_north_m[:, n], self.east_m[:, n] - self.target_east_m[:, n])


def _observe(
    rec: SimulationRecord,
    k: int,
    vehicles: Mapping[str, Vehicle],
    leader: VirtualLeader | None,
    measured_velocity: bool,
) -> dict[str, Motion]:
    """Every member's motion at tick ``k``, recorded in row ``k`` of ``rec``."""
    motions = {}
    root = rec.names[0]
    wind = mean_wind((v.state.wind_north_mps, v.state.wind_east_mps) for v in vehicles.values())
    for n, name in enumerate(rec.names):
        if leader is not None and name == root:
            leader.advance_to(float(rec.time_s[k]), wind)
            motion = leader.motion()
            speed, turn = motion.speed_mps, motion.turn_rate_rps
        else:
            state = vehicles[name].state
            motion = motion_of(state, with_velocity=measured_velocity and name != root)
            speed, turn = state.airspeed_mps, state.turn_rate_rps
        motions[name] = motion
        rec.heading_rad[k, n], rec.north_m[k, n], rec.east_m[k, n] = motion.heading_rad, motion.north_m, motion.east_m
        rec.airspeed_mps[k, n], rec.turn_rate_rps[k, n] = speed, turn
    return motions


def _command(
    rec: SimulationRecord, k: int, vehicles: Mapping[str, Vehicle], commands: dict[str, GuidanceCommand]
) -> dict[str, tuple[float, float]]:
    """Send every flown vehicle its command and record the followers' commands and targets in
    row ``k``; returns what each vehicle flies toward, (airspeed m/s, turn rate rad/s), clamped."""
    flying = {}
    for n, name in enumerate(rec.names):
        cmd = commands[name]
        if cmd.target is not None:
            rec.commanded_airspeed_mps[k, n] = cmd.airspeed_mps
            rec.commanded_turn_rate_rps[k, n] = cmd.turn_rate_rps
            rec.target_heading_rad[k, n] = cmd.target.heading_rad
            rec.target_north_m[k, n] = cmd.target.north_m
            rec.target_east_m[k, n] = cmd.target.east_m
        if name in vehicles:
            flown = vehicles[name].command(VehicleCommand(cmd.airspeed_mps, cmd.turn_rate_rps, cmd.altitude_m))
            flying[name] = (flown.airspeed_mps, flown.turn_rate_rps)
    return flying


def simulate(
    spec: FormationSpec,
    vehicles: Mapping[str, Vehicle],
    duration_s: float,
    guidance_dt_s: float,
    virtual_root: Pose | None = None,
    measured_velocity: bool = False,
    leader_frame: LeaderFrame = LeaderFrame.GROUND,
) -> SimulationRecord:
    """Fly ``spec`` for ``duration_s``.

    vehicles: one per flown member. A root missing from ``vehicles`` is virtual and
    starts at ``virtual_root``. measured_velocity: give the tracker each follower's
    measured ground velocity for u' instead of the kinematic v R e1. leader_frame: where a
    virtual root moves; in the air it drifts with the mean of the vehicles' winds.
    """
    tree = spec.tree
    leader = None
    if tree.root.name not in vehicles:
        if virtual_root is None:
            raise ValueError(f"root {tree.root.name!r} has no vehicle, so it needs a virtual_root start pose")
        leader = VirtualLeader(spec.profile, virtual_root, leader_frame)
    missing = [m.name for m in tree.followers if m.name not in vehicles]
    if missing:
        raise ValueError(f"followers without a vehicle: {', '.join(missing)}")
    if not (math.isfinite(duration_s) and duration_s > 0 and guidance_dt_s > 0):
        raise ValueError("duration_s and guidance_dt_s must be positive")

    n_ticks = tick_count(duration_s, 1.0 / guidance_dt_s) + 1  # rows: t = 0 and after every tick
    shape = (n_ticks, len(tree.names))
    rec = SimulationRecord(
        tree.names,
        np.arange(n_ticks) * guidance_dt_s,
        *(np.full(shape, np.nan) for _ in range(10)),
    )
    controller = FormationController(spec)
    flying: dict[str, tuple[float, float]] = {}  # what each vehicle flies toward, as guidance commanded
    for k in range(n_ticks):
        motions = _observe(rec, k, vehicles, leader, measured_velocity)
        given = controller.given_motions(motions, flying)
        flying = _command(rec, k, vehicles, controller.commands(k * guidance_dt_s, given))
        if k < n_ticks - 1:
            for vehicle in vehicles.values():
                vehicle.advance(guidance_dt_s)
    return rec
