"""The distributed formation law of Theorem 2 and the formation types of Props 2-4.

Follower i with parent j tracks its adjoint orbit g_tilde_i = g_j g_bar_ji (eq. (19)) with
the Theorem-1 tracker, the adjoint orbit moving with the adjoint velocity of eq. (20):

    u_i = -k1 sigma(p_i - p_tilde_i) + v_tilde_i R_tilde_i e1

This is the law of the proof of Theorem 2. The line printed in Sec. IV-C,
u_i = -k1 sigma(p_tilde_i - p_i) + v_j R_j e1, has the error's sign reversed and uses the
parent's velocity instead of the adjoint one (docs/paper.md §5); it drives a follower away.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from guidance.law.adjoint import AdjointVelocity, Offset, SingularTaskError, adjoint_velocity
from guidance.law.profile import LeaderProfile, ProfileSample, speed_ratio_is_constant
from guidance.law.se2 import Pose, compose_parts
from guidance.law.tracker import Target, TrackerGains, TrackerOutput, track
from guidance.law.tree import FormationTree


@dataclass(frozen=True)
class Motion:
    """A vehicle's pose and velocities as seen by guidance (NED, SI).

    heading_rad, north_m, east_m: pose; for an aircraft the heading is its air-relative
    track angle, the direction it moves in the air mass (not its yaw). speed_mps,
    turn_rate_rps: (v, omega), air-relative.
    acceleration_mps2, turn_acceleration_rps2: their rates; None when unknown (treated
    as 0 by the laws, estimated by the controller from successive motions).
    velocity_ne_mps: measured ground velocity, used for u' when given. sample_time_s: when
    the measurement was taken, s; rates are estimated against it (None: the time guidance
    computes at). wind_ne_mps: the velocity of the air mass the vehicle moves in, m/s
    (north, east): the wind at an aircraft as it knows it, (0, 0) for a vehicle moving
    over the ground (a ground-referenced virtual leader) or when the wind is unknown.
    """

    heading_rad: float
    north_m: float
    east_m: float
    speed_mps: float
    turn_rate_rps: float
    acceleration_mps2: float | None = None
    turn_acceleration_rps2: float | None = None
    velocity_ne_mps: tuple[float, float] | None = None
    sample_time_s: float | None = None
    wind_ne_mps: tuple[float, float] = (0.0, 0.0)

    @property
    def pose(self) -> Pose:
        """The SE(2) pose (heading, north, east)."""
        return Pose(self.heading_rad, self.north_m, self.east_m)


def measured_motion(
    heading_rad: float,
    north_m: float,
    east_m: float,
    airspeed_mps: float,
    turn_rate_rps: float,
    sample_time_s: float | None = None,
    velocity_ne_mps: tuple[float, float] | None = None,
    wind_ne_mps: tuple[float, float] = (0.0, 0.0),
) -> Motion:
    """What guidance sees of a vehicle from its measurements: the unicycle of eq. (1) in
    the air mass, with the aircraft's air-relative track angle as heading, its position,
    its airspeed as v, its track rate as omega, and the wind it flies in.

    The one place measurements become a :class:`Motion`, whether they come from MAVLink
    telemetry or straight from a simulated vehicle."""
    return Motion(
        heading_rad, north_m, east_m, airspeed_mps, turn_rate_rps,
        velocity_ne_mps=velocity_ne_mps, sample_time_s=sample_time_s, wind_ne_mps=wind_ne_mps,
    )


def follower_target(parent: Motion, offset: Offset) -> tuple[Target, AdjointVelocity]:
    """The adjoint orbit of eq. (19) and its velocity (20) for a follower of ``parent``.

    The orbit is fixed to the parent's frame, so it moves with the air mass the parent
    flies in: its drift is the parent's wind."""
    velocity = adjoint_velocity(
        parent.speed_mps,
        parent.turn_rate_rps,
        offset,
        parent.acceleration_mps2 or 0.0,
        parent.turn_acceleration_rps2 or 0.0,
    )
    heading_rad, north_m, east_m = compose_parts(
        parent.heading_rad, parent.north_m, parent.east_m, velocity.theta_bar_rad, offset.forward_m, offset.right_m
    )
    target = Target(
        heading_rad=heading_rad,
        north_m=north_m,
        east_m=east_m,
        speed_mps=velocity.speed_mps,
        turn_rate_rps=velocity.turn_rate_rps,
        acceleration_mps2=velocity.acceleration_mps2,
        drift_ne_mps=parent.wind_ne_mps,
    )
    return target, velocity


def follower_command(
    own: Motion,
    parent: Motion,
    offset: Offset,
    gains: TrackerGains,
    held_heading_rad: float | None = None,
) -> TrackerOutput:
    """Theorem 2, eqs. (21)-(22): (v_i, omega_i) from the follower's own and its parent's motion."""
    target, _ = follower_target(parent, offset)
    return track_target(own, target, gains, held_heading_rad)


def track_target(
    own: Motion, target: Target, gains: TrackerGains, held_heading_rad: float | None = None
) -> TrackerOutput:
    """Theorem 1 for a vehicle described by its :class:`Motion`."""
    return track(
        own.heading_rad,
        own.north_m,
        own.east_m,
        target,
        gains,
        velocity_ne_mps=own.velocity_ne_mps,
        held_heading_rad=held_heading_rad,
        wind_ne_mps=own.wind_ne_mps,
    )


def steady_velocities(tree: FormationTree, root: ProfileSample) -> dict[str, tuple[float, float]]:
    """(v, omega) of every vehicle once each flies its adjoint orbit with the root at ``root``.

    At a steady point theta_bar' = 0, so each follower turns at its parent's rate and flies
    v_tilde of eq. (14). Raises SingularTaskError naming the follower whose task is singular.
    """
    velocities = {tree.root.name: (root.speed_mps, root.turn_rate_rps)}
    for link in tree.links:
        v, w = velocities[link.parent]
        try:
            a = adjoint_velocity(v, w, link.offset)
        except SingularTaskError as err:
            raise SingularTaskError(f"follower {link.name!r}: {err}", follower=link.name) from None
        velocities[link.name] = (a.speed_mps, a.turn_rate_rps)
    return velocities


class FormationType(str, Enum):
    """The formation a task and a root profile give (Props 2 and 4, and the remark after Prop 4)."""

    STRICT = "strict_rigid_body"
    WEAK = "weak_rigid_body"
    PARALLEL = "parallel"
    STRAIGHT_LINE = "translational_straight_line"
    NOT_RIGID = "not_rigid"


@dataclass(frozen=True)
class Classification:
    """kind: the FormationType. reason: why, naming the result it rests on."""

    kind: FormationType
    reason: str


def classify(tree: FormationTree, profile: LeaderProfile) -> Classification:
    """Classify a formation task plus root profile.

    - omega0 = 0 throughout: translational straight line (Prop 2 (iii));
    - every offset has x_bar = 0: parallel, for any bounded (v0, omega0) (Prop 2 (ii));
    - v0/omega0 constant: strict rigid-body motion (Prop 2 (i), Prop 5, Theorem 2);
    - otherwise, with every follower a child of the root: weak rigid-body motion (Prop 4);
    - otherwise the chained offsets vary with theta_bar and no shape is rigid (remark
      after Prop 4).

    Raises SingularTaskError when any follower's task is singular at any profile point.
    """
    points = list(profile.steady_points())
    for p in points:
        steady_velocities(tree, p)
    if not tree.followers:
        return Classification(FormationType.STRICT, "a single vehicle is trivially rigid")
    if all(p.turn_rate_rps == 0.0 for p in points):
        return Classification(FormationType.STRAIGHT_LINE, "omega0 = 0 throughout: Prop 2 (iii)")
    if all(link.offset.forward_m == 0.0 for link in tree.links):
        return Classification(FormationType.PARALLEL, "every x_bar = 0, so theta_bar in {0, pi}: Prop 2 (ii)")
    if speed_ratio_is_constant(points):
        return Classification(FormationType.STRICT, "v0/omega0 is constant: Prop 2 (i) and Theorem 2")
    if tree.is_star:
        return Classification(FormationType.WEAK, "v0/omega0 varies and every offset is from the root: Prop 4")
    return Classification(
        FormationType.NOT_RIGID,
        "v0/omega0 varies and offsets are chained through a tree: theta_bar varies, so no rigid shape "
        "(remark after Prop 4; necessity in Prop 2 (i))",
    )


@dataclass(frozen=True)
class AirspeedBounds:
    """Guaranteed airspeeds of one vehicle over the root's profile.

    target_min_mps, target_max_mps: range of v_tilde of its adjoint orbit (14).
    command_min_mps, command_max_mps: range of the commanded ||u_i||, which lies within
    k1 sup||sigma|| of v_tilde (remark after Theorem 1). turn_rate_max_rps: largest steady
    |omega|.
    """

    target_min_mps: float
    target_max_mps: float
    command_min_mps: float
    command_max_mps: float
    turn_rate_max_rps: float


def airspeed_bounds(
    tree: FormationTree,
    profile: LeaderProfile,
    gains: TrackerGains,
    wind_mps: float = 0.0,
    ground_root: bool = False,
) -> dict[str, AirspeedBounds]:
    """Commanded-airspeed range of every vehicle (docs/paper.md §4, §8).

    The root flies the profile itself. For a child of the root the range is guaranteed at
    all times: ||u_i - v_tilde_i R_tilde_i e1|| = k1 ||sigma|| < k1 sup||sigma||. Deeper
    followers' v_tilde depends on their parent's actual motion; their range is computed
    with each parent on its adjoint orbit, which the formation converges to (Theorem 2).

    wind_mps: the steady wind's speed, m/s. In a uniform wind a flown root and an
    air-referenced virtual one carry the whole formation with the air mass, and the
    air-relative speeds are those of calm air. A ground-referenced virtual root
    (``ground_root``) moves over the ground, so its followers' air velocity is their
    ground one less the wind: ||v_tilde R_tilde e1 - w|| lies within v_tilde +- ||w||,
    and the band widens by ||w|| for every follower (exact for the root's children,
    whose headings take every direction on a turn; for deeper followers the same
    widening, their parents' speeds varying alike).
    """
    if not (math.isfinite(wind_mps) and wind_mps >= 0):
        raise ValueError(f"wind_mps must be a finite speed >= 0, got {wind_mps!r}")
    margin = gains.k1_mps * gains.position_saturation.norm_bound
    drift = wind_mps if ground_root else 0.0
    lo: dict[str, float] = {}
    hi: dict[str, float] = {}
    w_max: dict[str, float] = {}
    for p in profile.steady_points():
        for name, (v, w) in steady_velocities(tree, p).items():
            lo[name] = min(lo.get(name, math.inf), v)
            hi[name] = max(hi.get(name, -math.inf), v)
            w_max[name] = max(w_max.get(name, 0.0), abs(w))
    bounds = {}
    for name in tree.names:
        if name == tree.root.name:
            bounds[name] = AirspeedBounds(lo[name], hi[name], lo[name], hi[name], w_max[name])
            continue
        v_lo, v_hi = max(lo[name] - drift, 0.0), hi[name] + drift
        bounds[name] = AirspeedBounds(v_lo, v_hi, max(v_lo - margin, 0.0), v_hi + margin, w_max[name])
    return bounds
