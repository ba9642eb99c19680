"""A run's members as time series, and the formation geometry over them.

Each formation member (a flown vehicle from the truth record, or a virtual root integrated
as guidance integrates it) becomes a :class:`Track`; targets and relative positions over a
whole run use the same functions guidance uses at each tick (:mod:`guidance.law.adjoint`,
:mod:`guidance.law.se2`), on arrays. The heading of a flown member's unicycle is its
air-relative track angle (the direction of its velocity through the air), not its yaw:
the two differ by the sideslip, and in wind the course over ground differs from both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from guidance.law import Offset, VirtualLeader, adjoint_orbit_parts, relative_parts
from guidance.mission import Mission
from sitl.records.truth import Truth


@dataclass(frozen=True)
class Track:
    """Time series of one member (flown or virtual): pose and (v, omega), per tick.

    heading_rad: the unicycle's heading, the air-relative track angle, rad. yaw_rad: the
    nose heading, rad, for drawing the aircraft (the heading itself for a virtual root)."""

    north_m: np.ndarray
    east_m: np.ndarray
    heading_rad: np.ndarray
    speed_mps: np.ndarray
    turn_rate_rps: np.ndarray
    yaw_rad: np.ndarray | None = None

    @property
    def nose_rad(self) -> np.ndarray:
        """Where the aircraft's nose points, rad: the yaw when known, else the heading."""
        return self.heading_rad if self.yaw_rad is None else self.yaw_rad


def air_track_rad(truth: Truth) -> np.ndarray:
    """Each flown vehicle's air-relative track angle per tick, rad (the truth's ``track_rad``).

    A record written before the track was recorded falls back to the course over ground,
    the air-relative track in calm air."""
    track = getattr(truth, "track_rad", None)
    return truth.course_rad if track is None else np.asarray(track)


def true_wind_ne(truth: Truth) -> tuple[np.ndarray, np.ndarray] | None:
    """(north, east) wind at each flown vehicle per tick, m/s: the whole wind there, steady,
    gust and turbulence (the truth's ``wind_*_mps`` plus its ``turbulence_*_mps`` when it has
    them), the air the aircraft moves through; None for a record without the wind."""
    north, east = getattr(truth, "wind_north_mps", None), getattr(truth, "wind_east_mps", None)
    if north is None or east is None:
        return None
    turb_n, turb_e = getattr(truth, "turbulence_north_mps", None), getattr(truth, "turbulence_east_mps", None)
    if turb_n is None or turb_e is None:
        return np.asarray(north), np.asarray(east)
    return np.asarray(north) + np.asarray(turb_n), np.asarray(east) + np.asarray(turb_e)


def virtual_track(mission: Mission, time_s: np.ndarray) -> Track:
    """A virtual root's track at ``time_s``, integrated as guidance integrates it: in the
    mission's leader frame, an air-frame leader drifting with the mission's steady wind."""
    assert mission.virtual_root is not None
    leader = VirtualLeader(mission.formation.profile, mission.virtual_root, mission.leader_frame)
    rows = []
    for t in time_s:
        leader.advance_to(float(t), mission.wind_ne_mps)
        m = leader.motion()
        rows.append((m.north_m, m.east_m, m.heading_rad, m.speed_mps, m.turn_rate_rps))
    a = np.array(rows).reshape(-1, 5)
    return Track(*(a[:, k] for k in range(5)))


def member_tracks(mission: Mission, truth: Truth) -> dict[str, Track]:
    """Tracks of every formation member: flown ones headed along their air-relative track,
    a virtual root integrated as guidance does (:func:`virtual_track`)."""
    tracks = {}
    track_rad = air_track_rad(truth)
    for name in truth.names:
        n = truth.vehicle(name)
        tracks[name] = Track(
            truth.north_m[:, n], truth.east_m[:, n], track_rad[:, n],
            truth.airspeed_mps[:, n], truth.turn_rate_rps[:, n], truth.heading_rad[:, n],
        )
    if mission.virtual_root is not None:
        tracks[mission.tree.root.name] = virtual_track(mission, truth.time_s)
    return tracks


def adjoint_targets(parent: Track, forward_m: float, right_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(north, east, heading) of the adjoint orbit g_j g_bar_ji over time, eqs. (9), (19)."""
    heading, north, east = adjoint_orbit_parts(
        parent.heading_rad, parent.north_m, parent.east_m, parent.speed_mps, parent.turn_rate_rps,
        Offset(forward_m, right_m),
    )
    return north, east, heading


def target_distances(parent: Track, child: Track, forward_m: float, right_m: float) -> np.ndarray:
    """The child's distance to its adjoint-orbit target over time, m (the formation error)."""
    tn, te, _ = adjoint_targets(parent, forward_m, right_m)
    return np.hypot(child.north_m - tn, child.east_m - te)


def relative_positions(parent: Track, child: Track) -> np.ndarray:
    """p_ji^j = R_j^T (p_i - p_j) over time: (n, 2) of [forward, right] m."""
    _, forward, right = relative_parts(
        parent.heading_rad, parent.north_m, parent.east_m, child.heading_rad, child.north_m, child.east_m
    )
    return np.stack([forward, right], axis=1)


def convergence_time(time_s: np.ndarray, distance_m: np.ndarray, tolerance_m: float) -> float | None:
    """First time after which ``distance_m`` stays below ``tolerance_m``; None if it never does."""
    above = np.nonzero(~(distance_m < tolerance_m))[0]
    if len(above) == 0:
        return float(time_s[0])
    if above[-1] + 1 >= len(time_s):
        return None
    return float(time_s[above[-1] + 1])


def settled_start(time_s: np.ndarray) -> int:
    """First row of the settled part of a run: the start of its second half (the row the
    pair statistics' second half starts at), for every follower whether or when it
    converged, so their figures compare. From a convergence time on would leave a follower
    that only just came inside the tolerance a few seconds of statistics."""
    return (len(time_s) - 1) // 2


@dataclass(frozen=True)
class ErrorStatistics:
    """A formation error over a window, m: mean, root mean square, 95th percentile
    (linear interpolation between samples, numpy's default) and maximum."""

    mean_m: float
    rms_m: float
    p95_m: float
    max_m: float


def error_statistics(distance_m: np.ndarray) -> ErrorStatistics:
    """Statistics of the samples ``distance_m`` (m); ValueError for none."""
    if len(distance_m) == 0:
        raise ValueError("error statistics need at least one sample")
    return ErrorStatistics(
        mean_m=float(np.mean(distance_m)),
        rms_m=float(np.sqrt(np.mean(np.square(distance_m)))),
        p95_m=float(np.percentile(distance_m, 95.0)),
        max_m=float(np.max(distance_m)),
    )


def wind_rms_error_mps(
    time_s: np.ndarray, wind_ne_mps: tuple[np.ndarray, np.ndarray],
    truth_time_s: np.ndarray, true_ne_mps: tuple[np.ndarray, np.ndarray], from_s: float,
) -> float | None:
    """RMS length of the vector error of a wind series against the true wind, m/s, over
    the samples at or after ``from_s`` (s) where the series is finite; the true wind is
    taken at the series' times (guidance ticks are truth ticks). None without such samples."""
    north, east = (np.asarray(c, dtype=float) for c in wind_ne_mps)
    keep = (time_s >= from_s) & np.isfinite(north) & np.isfinite(east)
    if not keep.any():
        return None
    t = time_s[keep]
    dn = north[keep] - np.interp(t, truth_time_s, true_ne_mps[0])
    de = east[keep] - np.interp(t, truth_time_s, true_ne_mps[1])
    return float(np.sqrt(np.mean(dn * dn + de * de)))


#: guidance.npz columns the summary reads, when the run wrote them (older runs lack the winds).
GUIDANCE_COLUMNS = ("commanded_airspeed_mps", "used_wind_north_mps", "used_wind_east_mps",
                    "estimated_wind_north_mps", "estimated_wind_east_mps", "effective_parent",
                    "parent_offset_forward_m", "parent_offset_right_m", "lost")
#: The continued profile's pose and velocity in guidance.npz (1-D: one per tick).
PROFILE_COLUMNS = ("profile_north_m", "profile_east_m", "profile_heading_rad", "profile_speed_mps",
                   "profile_turn_rate_rps")
#: effective_parent's codes (guidance.guide.recorder): the acting root or a lost vehicle; the continued profile.
NO_PARENT, PROFILE_PARENT = -1, -2


@dataclass(frozen=True)
class GuidanceRecord:
    """What the summary reads of guidance.npz: tick times (s), member names, the columns
    of :data:`GUIDANCE_COLUMNS` it holds, each (ticks, members), those of
    :data:`PROFILE_COLUMNS` (ticks), and each member's parent at the end, if recorded."""

    time_s: np.ndarray
    names: list[str]
    columns: dict[str, np.ndarray]
    final_parents: dict[str, str | None] | None = None

    def column(self, key: str, name: str) -> np.ndarray | None:
        """Member ``name``'s column ``key`` over time; None if the record lacks either."""
        if key not in self.columns or name not in self.names:
            return None
        return self.columns[key][:, self.names.index(name)]


def load_guidance_record(run_dir: Path) -> GuidanceRecord | None:
    """The run's guidance.npz as a :class:`GuidanceRecord`, if the run wrote one."""
    if not (run_dir / "guidance.npz").exists():
        return None
    with np.load(run_dir / "guidance.npz") as g:
        names = [str(n) for n in g["names"]]
        finals = ({n: str(p) or None for n, p in zip(names, g["final_parent"], strict=True)}
                  if "final_parent" in g.files else None)
        return GuidanceRecord(g["time_s"].copy(), names,
                              {key: g[key].copy() for key in GUIDANCE_COLUMNS + PROFILE_COLUMNS if key in g.files},
                              finals)


def final_parent(mission: Mission, guidance: GuidanceRecord | None, name: str) -> str | None:
    """The parent ``name`` followed at the end of the run (None: the acting root, or lost;
    ``(profile)``: the root's continued profile); the mission's when the run did not say."""
    if guidance is None or guidance.final_parents is None or name not in guidance.final_parents:
        return mission.tree.member(name).parent
    return guidance.final_parents[name]


def effective_distances(name: str, truth: Truth, tracks: dict[str, Track],
                        guidance: GuidanceRecord | None) -> tuple[np.ndarray, Track] | None:
    """Member ``name``'s distance to its slot at each truth tick, m, against the parent it
    flew then and the (composed) offset from it (guidance.npz effective_parent,
    parent_offset_*; docs/leader-loss.md): 0 while it was the acting root, NaN while lost;
    with the track of its parent at the end. None when the run did not record its links or
    it was never a follower."""
    parents = None if guidance is None else guidance.column("effective_parent", name)
    if guidance is None or parents is None or name not in tracks:
        return None
    hz = 1.0 / (guidance.time_s[1] - guidance.time_s[0]) if len(guidance.time_s) > 1 else 1.0
    rows = np.clip(np.round(truth.time_s * hz).astype(int), 0, len(guidance.time_s) - 1)
    parent = parents[rows].astype(int)
    if (parent == NO_PARENT).all():
        return None
    forward = guidance.column("parent_offset_forward_m", name)
    right = guidance.column("parent_offset_right_m", name)
    lost = guidance.column("lost", name)
    assert forward is not None
    assert right is not None
    forward, right = forward[rows], right[rows]
    distance = np.zeros(len(rows))
    if lost is not None:
        distance[lost[rows].astype(bool)] = np.nan
    followed = parent != NO_PARENT
    profile = _profile_track(guidance, rows)
    for p, f, r in np.unique(np.stack([parent[followed], forward[followed], right[followed]], axis=1), axis=0):
        mask = followed & (parent == p) & (forward == f) & (right == r)
        parent_track = profile if p == PROFILE_PARENT else tracks[guidance.names[int(p)]]
        distance[mask] = target_distances(parent_track, tracks[name], float(f), float(r))[mask]
    last = int(parent[-1])
    final = profile if last == PROFILE_PARENT else tracks[guidance.names[last]] if last >= 0 else tracks[name]
    return distance, final


def _profile_track(guidance: GuidanceRecord, rows: np.ndarray) -> Track:
    """The continued profile at the truth's rows (NaN before a flown root was lost)."""
    nan = np.full(len(rows), np.nan)
    parts = [guidance.columns[key][rows] if key in guidance.columns else nan for key in PROFILE_COLUMNS]
    return Track(*parts)


def wind_errors(truth: Truth, guidance: GuidanceRecord | None, name: str, from_s: float) -> tuple[float | None, ...]:
    """(used, estimated): RMS errors of the wind guidance used for vehicle ``name`` and of its
    estimate, against the true wind from ``from_s`` (s), m/s (:func:`wind_rms_error_mps`);
    None for what the run did not record."""
    true = true_wind_ne(truth)
    if guidance is None or true is None:
        return None, None
    n = truth.vehicle(name)
    errors = []
    for kind in ("used", "estimated"):
        north = guidance.column(f"{kind}_wind_north_mps", name)
        east = guidance.column(f"{kind}_wind_east_mps", name)
        errors.append(None if north is None or east is None else wind_rms_error_mps(
            guidance.time_s, (north, east), truth.time_s, (true[0][:, n], true[1][:, n]), from_s))
    return tuple(errors)


@dataclass(frozen=True)
class FollowerFigures:
    """A follower's formation figures, all None for the root: final_m, RMS distance to the
    target over the last fifth of the run, m; statistics, (mean, RMS, p95, max) of the
    distance over the settled part, m, which starts at settled_from_s, s; convergence_s,
    s; relative_m, the final [forward, right] in the parent's frame, m."""

    final_m: float | None = None
    statistics: tuple[float | None, ...] = (None, None, None, None)
    settled_from_s: float | None = None
    convergence_s: float | None = None
    relative_m: list[float] | None = None


def follower_figures(mission: Mission, name: str, truth: Truth, tracks: dict[str, Track],
                     guidance: GuidanceRecord | None = None) -> FollowerFigures:
    """Formation figures of member ``name``, against the parents it flew (``guidance``'s
    links, :func:`effective_distances`) or else its parent in the mission: none for a root
    that never followed. Ticks while it was lost are left out of the figures, and count as
    not converged."""
    member = mission.tree.member(name)
    effective = effective_distances(name, truth, tracks, guidance)
    if effective is not None:
        distance, parent = effective
    elif member.parent is None or member.offset is None:
        return FollowerFigures()
    else:
        parent = tracks[member.parent]
        distance = target_distances(parent, tracks[name], member.offset.forward_m, member.offset.right_m)
    own = tracks[name]
    n_ticks = len(truth.time_s)
    last_fifth = distance[int(math.floor(0.8 * (n_ticks - 1))):]
    last_fifth = last_fifth[np.isfinite(last_fifth)]
    convergence = convergence_time(truth.time_s, distance, mission.tolerance_m)
    first = settled_start(truth.time_s)
    settled = distance[first:][np.isfinite(distance[first:])]
    if len(settled) == 0 or len(last_fifth) == 0:
        return FollowerFigures(settled_from_s=float(truth.time_s[first]))
    stats = error_statistics(settled)
    return FollowerFigures(
        final_m=float(np.sqrt(np.mean(last_fifth ** 2))),
        statistics=(stats.mean_m, stats.rms_m, stats.p95_m, stats.max_m),
        settled_from_s=float(truth.time_s[first]),
        convergence_s=convergence,
        relative_m=[float(x) for x in relative_positions(parent, own)[-1]],
    )
