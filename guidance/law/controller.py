"""The guidance loop's logic without I/O: one agent per follower, plus the root's profile.

Each agent sees only its own and its parent's :class:`Motion` (Theorem 2 is fully
distributed). The only state is each agent's last intermediate heading, which the
tracker holds if ||u|| ever reaches zero (remark after Theorem 1), and the pose of a
virtual root, which no aircraft flies.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum

from guidance.law.adjoint import Offset
from guidance.law.formation import Motion, follower_target, track_target
from guidance.law.profile import LeaderProfile
from guidance.law.rates import RateEstimator
from guidance.law.se2 import Pose, unicycle_displacement, wrap_angle
from guidance.law.tracker import Target, TrackerGains, TrackerOutput
from guidance.law.tree import FormationTree, Link


@dataclass(frozen=True)
class FormationSpec:
    """What guidance needs to fly a formation.

    tree: members and offsets. profile: the root's (v0, omega0) over time. gains: k1, k2
    and saturations. altitudes_m: altitude command per vehicle, m above home (missing: 0).
    rate_window_s: window of the parents' (v', omega') estimates (:mod:`guidance.law.rates`).
    """

    tree: FormationTree
    profile: LeaderProfile
    gains: TrackerGains
    altitudes_m: Mapping[str, float] = field(default_factory=dict)
    rate_window_s: float = 0.5


@dataclass(frozen=True)
class GuidanceCommand:
    """A command for one vehicle: airspeed_mps, turn_rate_rps, altitude_m, and the tracker
    output behind it (None for the root, which flies its profile)."""

    airspeed_mps: float
    turn_rate_rps: float
    altitude_m: float
    tracker: TrackerOutput | None = None
    target: Target | None = None


class LeaderFrame(StrEnum):
    """Where a virtual root's unicycle moves: over the ground, or in the air mass (drifting
    with the wind, as an aircraft flying the same profile would)."""

    GROUND = "ground"
    AIR = "air"


class VirtualLeader:
    """A root flown by no aircraft: the unicycle (1) driven by the profile, integrated exactly
    over each step with the profile's values (and, in the air frame, the wind) at the
    step's start. ``start_time_s``, s, is when it is at ``start`` (a profile continued from
    a lost root's last pose starts then), ``wind_ne_mps`` the air mass it starts in."""

    def __init__(self, profile: LeaderProfile, start: Pose, frame: LeaderFrame = LeaderFrame.GROUND,
                 start_time_s: float = 0.0, wind_ne_mps: tuple[float, float] = (0.0, 0.0)) -> None:
        self.profile = profile
        self.frame = frame
        self.time_s = start_time_s
        self.pose = start
        self.wind_ne_mps = wind_ne_mps if frame is LeaderFrame.AIR else (0.0, 0.0)

    def motion(self) -> Motion:
        """The leader's current motion, with its exact accelerations from the profile; its
        drift is the wind in the air frame, none over the ground."""
        s = self.profile.sample(self.time_s)
        return Motion(
            self.pose.theta_rad,
            self.pose.x_m,
            self.pose.y_m,
            s.speed_mps,
            s.turn_rate_rps,
            s.acceleration_mps2,
            s.turn_acceleration_rps2,
            wind_ne_mps=self.wind_ne_mps,
        )

    def advance_to(self, time_s: float, wind_ne_mps: tuple[float, float] = (0.0, 0.0)) -> None:
        """Move the leader to ``time_s`` (one zero-order-hold step); ``wind_ne_mps`` is the
        wind from now on, m/s, which an air-frame leader drifts with (a ground one ignores it)."""
        dt = time_s - self.time_s
        if dt < 0:
            raise ValueError(f"a virtual leader cannot go back in time ({self.time_s} -> {time_s})")
        s = self.profile.sample(self.time_s)
        dn, de = unicycle_displacement(self.pose.theta_rad, s.speed_mps, s.turn_rate_rps, dt)
        wn, we = self.wind_ne_mps
        self.pose = Pose(
            wrap_angle(self.pose.theta_rad + s.turn_rate_rps * dt), self.pose.x_m + dn + wn * dt,
            self.pose.y_m + de + we * dt,
        )
        self.time_s = time_s
        if self.frame is LeaderFrame.AIR:
            self.wind_ne_mps = (float(wind_ne_mps[0]), float(wind_ne_mps[1]))


def with_velocity(motion: Motion, flying: tuple[float, float] | None) -> Motion:
    """``motion`` with the (airspeed m/s, turn rate rad/s) it is flying toward, when known."""
    if flying is None:
        return motion
    return replace(motion, speed_mps=flying[0], turn_rate_rps=flying[1])


class FormationController:
    """Commands for every flown vehicle from the motions guidance can see."""

    def __init__(self, spec: FormationSpec) -> None:
        self.spec = spec
        self._held: dict[str, float] = {}
        self._rates: dict[str, tuple[RateEstimator, RateEstimator]] = {}
        self._flying_source: dict[str, bool] = {}  # per parent: is its velocity the one it flies toward

    def with_rates(self, name: str, time_s: float, motion: Motion) -> Motion:
        """``motion`` with its (v', omega') estimated from this and earlier samples, unless known.

        Samples are stamped with the time they were measured (``motion.sample_time_s``), so
        telemetry slower than guidance gives the estimator each sample once, not a staircase.
        Until its samples span half the window the estimate is not used (rates 0): a slope
        through two or three samples is a difference quotient, and a parent rolling into its
        first turn, or switching between its measured and its commanded velocity, reads there
        as an omega' of about 1 rad/s^2, which through theta_bar' (eq. (9) differentiated) turns
        its follower's adjoint orbit faster than any aircraft turns, and that follower's own
        follower 20 m out onto an orbit of 29 m/s (a skywalker chain at its first ticks)."""
        if motion.acceleration_mps2 is not None and motion.turn_acceleration_rps2 is not None:
            return motion
        window = self.spec.rate_window_s
        speed, turn = self._rates.setdefault(name, (RateEstimator(window), RateEstimator(window)))
        sample_s = time_s if motion.sample_time_s is None else motion.sample_time_s
        acceleration_mps2 = speed.update(sample_s, motion.speed_mps)
        turn_acceleration_rps2 = turn.update(sample_s, motion.turn_rate_rps)
        if turn.span_s < 0.5 * window:
            acceleration_mps2 = turn_acceleration_rps2 = 0.0
        return replace(motion, acceleration_mps2=acceleration_mps2, turn_acceleration_rps2=turn_acceleration_rps2)

    def root_command(self, time_s: float) -> GuidanceCommand:
        """The root flies its profile."""
        s = self.spec.profile.sample(time_s)
        root = self.spec.tree.root.name
        return GuidanceCommand(s.speed_mps, s.turn_rate_rps, self.spec.altitudes_m.get(root, 0.0))

    def follower(self, name: str, own: Motion, parent: Motion, offset: Offset | None = None) -> GuidanceCommand:
        """The agent of follower ``name``: Theorem 2 from its own and its parent's motion, at
        ``offset`` from it (default: its offset in the tree)."""
        offset = offset or self.spec.tree.member(name).offset
        if offset is None:
            raise ValueError(f"{name!r} is the root: it flies its profile, not a follower's law")
        target, _ = follower_target(parent, offset)
        out = track_target(own, target, self.spec.gains, self._held.get(name))
        self._held[name] = out.intermediate_heading_rad
        return GuidanceCommand(out.airspeed_mps, out.turn_rate_rps, self.spec.altitudes_m.get(name, 0.0), out, target)

    def given_motions(
        self, motions: Mapping[str, Motion], flying: Mapping[str, tuple[float, float]],
        links: Sequence[Link] | None = None,
    ) -> dict[str, Motion]:
        """The motions the law is given: each parent that is flying a command of this
        guidance (``flying``: its (airspeed m/s, turn rate rad/s)) moves, for the adjoint
        orbit's velocity (20), at the velocity it is flying toward, its pose the measured one
        (docs/paper.md §9). The measured velocity carries the parent's inner-loop lag and its
        response to the air it meets, which its follower would meet a second time. When a
        parent's source changes (it starts or stops flying our command) its rate estimates
        restart: the two series differ by its inner loop. ``links``: the links flown (default
        the tree's; :mod:`guidance.law.reparent`)."""
        parents = {link.parent for link in (self.spec.tree.links if links is None else links)}
        for name in parents:
            source = name in flying
            if self._flying_source.get(name, source) != source:
                self._rates.pop(name, None)  # the two series differ by the inner loop: no slope across them
            self._flying_source[name] = source
        return {n: with_velocity(mo, flying.get(n)) if n in parents else mo for n, mo in motions.items()}

    def commands(
        self, time_s: float, motions: Mapping[str, Motion], links: Sequence[Link] | None = None
    ) -> dict[str, GuidanceCommand]:
        """Commands for the root (its profile, unless ``links`` make it a follower) and every
        follower whose parent's motion is known. ``links``: the links flown (default the
        tree's; after a loss, :mod:`guidance.law.reparent`'s)."""
        tree = self.spec.tree
        links = tree.links if links is None else links
        result = {}
        if all(link.name != tree.root.name for link in links):
            result[tree.root.name] = self.root_command(time_s)
        parents = {link.parent for link in links}
        motions = {n: self.with_rates(n, time_s, mo) if n in parents else mo for n, mo in motions.items()}
        for link in links:
            if link.name in motions and link.parent in motions:
                result[link.name] = self.follower(link.name, motions[link.name], motions[link.parent], link.offset)
        return result

