"""Checks across tables: the formation is a tree, no task is singular, every flown
vehicle's guaranteed airspeeds and steady turn rate fit its envelope in the mission's
wind, the gusts hit flown vehicles one at a time, no two flown vehicles' slots or
starts are closer than the mission's minimum separation, and every EKF origin given in
degrees lies near enough to home."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass

from contract import Home, LocalFrame, Turbulence, known_aircraft, wingspan_m
from guidance.law import (
    AirspeedBounds,
    Classification,
    FormationSpec,
    FormationTree,
    LeaderProfile,
    Pose,
    ProfileSample,
    SingularTaskError,
    airspeed_bounds,
    classify,
    compose,
    steady_velocities,
    task_pose,
    tree_problems,
)
from guidance.mission.reader import Reader
from guidance.mission.schema import MAX_ORIGIN_DISTANCE_M, UNICYCLE, MissionGust, VehicleSpec, WindSpec
from guidance.mission.vehicles import VehicleTables


def check_origins(r: Reader, fleet: VehicleTables, home: Home) -> None:
    """Every origin_lat_deg/origin_lon_deg within :data:`MAX_ORIGIN_DISTANCE_M` of ``home``."""
    frame = LocalFrame(home.lat_deg, home.lon_deg, home.alt_m)
    for spec in fleet.specs:
        if spec.origin_deg is None:
            continue
        lat_deg, lon_deg = spec.origin_deg
        north_m, east_m, _ = frame.from_geodetic(math.radians(lat_deg), math.radians(lon_deg), home.alt_m)
        distance_m = math.hypot(north_m, east_m)
        if distance_m > MAX_ORIGIN_DISTANCE_M:
            r.problem(fleet.key(spec.name, "origin_lat_deg"),
                      f"expected an EKF origin within {MAX_ORIGIN_DISTANCE_M / 1000:g} km of [home], "
                      f"got {distance_m / 1000:.1f} km away")


def build_tree(r: Reader, fleet: VehicleTables) -> FormationTree | None:
    """The formation tree of ``fleet``; None, with each fault reported at the vehicle's
    parent, when it is not a tree."""
    problems = tree_problems(fleet.members)
    for name, why in problems:
        r.problem(fleet.key(name, "parent"), why)
    return None if problems else FormationTree(fleet.members)


@dataclass(frozen=True)
class WindCase:
    """The air a formation is checked in: the steady wind's speed_mps, m/s, and whether the
    root is a virtual leader flown over the ground (``ground_root``), which widens every
    follower's airspeed band by the wind (:func:`guidance.law.formation.airspeed_bounds`)."""

    speed_mps: float = 0.0
    ground_root: bool = False

    @property
    def widens(self) -> bool:
        """Whether the wind changes the followers' airspeeds."""
        return self.ground_root and self.speed_mps > 0


def check_formation(
    r: Reader, formation: FormationSpec, fleet: VehicleTables, wind: WindCase | None = None
) -> Classification | None:
    """The formation's classification; None when a task is singular. Reports every
    flown vehicle whose envelope the formation leaves in ``wind`` (calm when None)."""
    wind = wind or WindCase()
    try:
        classification = classify(formation.tree, formation.profile)
        calm = airspeed_bounds(formation.tree, formation.profile, formation.gains)
        bounds = airspeed_bounds(formation.tree, formation.profile, formation.gains, wind.speed_mps, wind.ground_root)
    except SingularTaskError as err:
        r.problem(fleet.key(err.follower or "", "offset_m"), f"singular task: {err}")
        return None
    root = formation.tree.root.name
    margin_mps = formation.gains.k1_mps * formation.gains.position_saturation.norm_bound
    for spec in fleet.specs:
        key = fleet.key(spec.name, "offset_m")
        if spec.name == root:
            _check_root(r, spec, bounds[spec.name], formation.profile)
        elif wind.widens:
            _check_follower_in_wind(r, spec, calm[spec.name], key, wind.speed_mps, margin_mps)
            _check_turn(r, spec, bounds[spec.name], key)
        else:
            _check_follower(r, spec, bounds[spec.name], key)
    return classification


def _check_root(r: Reader, spec: VehicleSpec, b: AirspeedBounds, profile: LeaderProfile) -> None:
    """A flown root flies the profile itself, so the profile must fit its envelope: its
    airspeeds, and at each steady point its turn rate at that point's airspeed."""
    env = spec.envelope
    if b.command_min_mps < env.min_airspeed_mps or b.command_max_mps > env.max_airspeed_mps:
        r.problem(
            "leader.segments",
            f"the leader flies {b.command_min_mps:.1f}-{b.command_max_mps:.1f} m/s, outside its "
            f"{spec.aircraft} envelope {env.min_airspeed_mps:g}-{env.max_airspeed_mps:g} m/s",
        )
    # the profile is known exactly: each turn against the limit at its own airspeed
    worst = max(profile.steady_points(), key=lambda p: abs(p.turn_rate_rps) / env.max_turn_rate_rps(p.speed_mps))
    turn_limit_rps = env.max_turn_rate_rps(worst.speed_mps)
    if abs(worst.turn_rate_rps) > turn_limit_rps:
        r.problem(
            "leader.segments",
            f"the leader {spec.name!r} turns at a steady {abs(worst.turn_rate_rps):.3f} rad/s, beyond the "
            f"{spec.aircraft} bank limit ({turn_limit_rps:.3f} rad/s at {worst.speed_mps:.1f} m/s)",
        )


def _check_follower(r: Reader, spec: VehicleSpec, b: AirspeedBounds, key: str) -> None:
    """A follower's commanded airspeed lies within k1 sup||sigma|| of its adjoint speed
    (remark after Theorem 1), so that whole band must fit its envelope."""
    env = spec.envelope
    if b.command_min_mps < env.min_airspeed_mps or b.command_max_mps > env.max_airspeed_mps:
        r.problem(
            key,
            f"guaranteed commanded airspeed {b.command_min_mps:.1f}-{b.command_max_mps:.1f} m/s "
            f"(adjoint speed {b.target_min_mps:.1f}-{b.target_max_mps:.1f} +- k1) leaves the {spec.aircraft} "
            f"envelope {env.min_airspeed_mps:g}-{env.max_airspeed_mps:g} m/s; expected "
            f"v_min + k1 <= v_tilde <= v_max - k1 (reduce gains.k1_mps or change the offset)",
        )
    _check_turn(r, spec, b, key)


def _check_turn(r: Reader, spec: VehicleSpec, b: AirspeedBounds, key: str) -> None:
    turn_limit_rps = spec.envelope.max_turn_rate_rps(b.target_max_mps)
    if b.turn_rate_max_rps > turn_limit_rps:
        r.problem(
            key,
            f"steady turn rate {b.turn_rate_max_rps:.3f} rad/s exceeds the {spec.aircraft} bank limit "
            f"({turn_limit_rps:.3f} rad/s at {b.target_max_mps:.1f} m/s)",
        )


def _check_follower_in_wind(
    r: Reader, spec: VehicleSpec, calm: AirspeedBounds, key: str, wind_mps: float, margin_mps: float
) -> None:
    """Behind a ground-referenced leader the air velocity is the adjoint velocity less the
    wind, so the commanded airspeed lies in v_tilde -+ (||w|| + k1 sup||sigma||) and must be
    positive: ||p_tilde' - w|| > k1 sup||sigma|| (docs/paper.md §3, §8). ``calm`` is the
    follower's band in calm air; margin_mps is k1 sup||sigma||, m/s."""
    env = spec.envelope
    low_mps = calm.target_min_mps - wind_mps - margin_mps  # not clamped at 0: the message shows the deficit
    high_mps = calm.target_max_mps + wind_mps + margin_mps
    where = f"in the {wind_mps:.1f} m/s wind of [wind], behind a ground-referenced virtual leader"
    parts = (f"(adjoint speed {calm.target_min_mps:.1f}-{calm.target_max_mps:.1f} m/s, -+ the wind, "
             f"-+ k1 sup||sigma|| = {margin_mps:.1f} m/s)")
    fix = 'lower the wind, change the leader\'s airspeed, reduce gains.k1_mps or set leader.frame = "air"'
    if low_mps <= 0:
        r.problem(key, f"{where}, the guaranteed commanded airspeed falls to {low_mps:.1f} m/s {parts}: "
                  f"expected ||p_tilde' - w|| > k1 sup||sigma|| for a positive airspeed; {fix}")
    elif low_mps < env.min_airspeed_mps:
        r.problem(key, f"{where}, the guaranteed commanded airspeed reaches {low_mps:.1f} m/s, "
                  f"{env.min_airspeed_mps - low_mps:.1f} m/s below the {spec.aircraft} envelope's "
                  f"{env.min_airspeed_mps:g} m/s {parts}; {fix}")
    if high_mps > env.max_airspeed_mps:
        r.problem(key, f"{where}, the guaranteed commanded airspeed reaches {high_mps:.1f} m/s, "
                  f"{high_mps - env.max_airspeed_mps:.1f} m/s above the {spec.aircraft} envelope's "
                  f"{env.max_airspeed_mps:g} m/s {parts}; {fix}")


def check_wind(r: Reader, wind: WindSpec, fleet: VehicleTables, virtual_leader: str | None) -> None:
    """The gusts name flown vehicles and never overlap on one (JSBSim runs one discrete
    gust at a time per aircraft), and no unicycle is given turbulence (it has no model of
    it). ``virtual_leader``: the virtual root's name, None for a flown root."""
    flown = [spec.name for spec in fleet.specs]
    for k, gust in enumerate(wind.gusts):
        for name in gust.vehicles:
            if name in flown:
                continue
            why = ("is the virtual leader, flown by no aircraft" if name == virtual_leader
                   else "is no flown vehicle")
            r.problem(f"wind.gusts[{k}].vehicles", f"{name!r} {why} (expected some of: {', '.join(flown)})")
    _check_gust_overlaps(r, wind.gusts, flown)
    unicycles = [repr(spec.name) for spec in fleet.specs if spec.aircraft == UNICYCLE]
    if wind.turbulence is not Turbulence.NONE and unicycles:
        r.problem("wind.turbulence", f"expected 'none' with unicycles ({', '.join(unicycles)}): a unicycle has "
                  f"no turbulence model, got {wind.turbulence.value!r} (gusts are fine)")


def _check_gust_overlaps(r: Reader, gusts: tuple[MissionGust, ...], flown: list[str]) -> None:
    """Each gust that overlaps in time an earlier one (in file order) on a shared vehicle."""
    for j, later in enumerate(gusts):
        for i, earlier in enumerate(gusts[:j]):
            a, b = earlier.gust, later.gust
            shared = [name for name in flown if earlier.hits(name) and later.hits(name)]
            if shared and a.start_s < b.start_s + b.duration_s and b.start_s < a.start_s + a.duration_s:
                r.problem(
                    f"wind.gusts[{j}].start_s",
                    f"overlaps wind.gusts[{i}] ({a.start_s:g}-{a.start_s + a.duration_s:g} s) on "
                    f"{', '.join(repr(x) for x in shared)}: one discrete gust at a time per aircraft; expected "
                    f"gusts that follow one another or hit other vehicles",
                )


#: (aircraft model, turbulence level, altitude above sea level m) -> the true airspeed its
#: autopilot holds at least in that turbulence, m/s. The simulator knows its autopilot's
#: (:func:`aircraft.autopilot_tuning.turbulence_floor_mps`); a real fleet's guidance has none.
AirspeedFloor = Callable[[str, Turbulence, float], float]


def check_turbulence_floor(
    r: Reader, formation: FormationSpec, fleet: VehicleTables, wind: WindSpec, case: WindCase, home_alt_m: float,
    turbulence_floor_mps: AirspeedFloor,
) -> None:
    """In turbulence the autopilot raises its airspeed floor to stand 3 sigma_u above the
    stall (``turbulence_floor_mps``, docs/aircraft.md): report every JSBSim aircraft whose
    guaranteed commanded airspeeds reach below it, where its commands would be clamped and
    the law's guarantee lost."""
    if wind.turbulence is Turbulence.NONE:
        return
    bounds = airspeed_bounds(formation.tree, formation.profile, formation.gains, case.speed_mps, case.ground_root)
    for spec in fleet.specs:
        if spec.aircraft == UNICYCLE:
            continue
        altitude_m = max(spec.altitude_m, fleet.altitudes_m.get(spec.name, spec.altitude_m))
        floor_mps = turbulence_floor_mps(spec.aircraft, wind.turbulence, home_alt_m + altitude_m)
        lowest_mps = bounds[spec.name].command_min_mps
        if lowest_mps < floor_mps:
            is_root = spec.name == formation.tree.root.name
            key = "leader.segments" if is_root else fleet.key(spec.name, "offset_m")
            r.problem(
                key,
                f"in {wind.turbulence.value} turbulence the {spec.aircraft} autopilot holds at least "
                f"{floor_mps:.1f} m/s at {altitude_m:g} m (3 sigma_u above its stall), but {spec.name!r} is "
                f"commanded down to {lowest_mps:.1f} m/s, {floor_mps - lowest_mps:.1f} m/s below it; expected a "
                f"formation that flies faster (raise the leader's airspeed, move the offset outward, reduce "
                f"gains.k1_mps) or lighter turbulence",
            )


def default_min_separation_m(specs: Iterable[VehicleSpec]) -> float:
    """The default [mission] min_separation_m, m: the largest wingspan of the flown
    aircraft (contract/envelopes.toml): side by side two aircraft touch wingtips at the
    mean of their spans, in line at about their length, which is shorter than the span for
    every model here (docs/formations.md). Unicycles are points and add nothing, so a
    unicycle fleet has no limit (0). An unknown model adds nothing either: it is refused at
    its aircraft key."""
    models = known_aircraft()
    spans = [wingspan_m(spec.aircraft) for spec in specs if spec.aircraft in models]
    return max(spans, default=0.0)


def slot_poses(formation: FormationSpec, root: ProfileSample) -> dict[str, Pose]:
    """Every member's place in the root's frame once the formation is formed with the root
    at ``root``: g_i = g_j g_bar_ji along the tree (eqs. (8), (9), (19)), the root at the
    identity. Raises SingularTaskError where a task is singular."""
    velocities = steady_velocities(formation.tree, root)
    poses = {formation.tree.root.name: Pose(0.0, 0.0, 0.0)}
    for link in formation.tree.links:  # parents before children
        v, w = velocities[link.parent]
        poses[link.name] = compose(poses[link.parent], task_pose(v, w, link.offset))
    return poses


@dataclass(frozen=True)
class Approach:
    """Two vehicles a and b distance_m apart in 3-D, m; where: the steady point or moment."""

    a: str
    b: str
    distance_m: float
    where: str = ""


def closest_slots(formation: FormationSpec, flown: list[str]) -> list[Approach]:
    """For each pair of ``flown`` vehicles their closest slots over the root's steady points,
    in 3-D with each vehicle at its altitude command, m; closest pair first."""
    altitude = formation.altitudes_m
    best: dict[tuple[str, str], Approach] = {}
    for point in formation.profile.steady_points():
        poses = slot_poses(formation, point)
        where = f"(v0 {point.speed_mps:g} m/s, omega0 {point.turn_rate_rps:g} rad/s)"
        for a, b in itertools.combinations(flown, 2):
            pa, pb = poses[a], poses[b]
            d = math.dist((pa.x_m, pa.y_m, altitude.get(a, 0.0)), (pb.x_m, pb.y_m, altitude.get(b, 0.0)))
            if (a, b) not in best or d < best[a, b].distance_m:
                best[a, b] = Approach(a, b, d, where)
    return sorted(best.values(), key=lambda x: x.distance_m)


def check_separation(r: Reader, formation: FormationSpec, fleet: VehicleTables, limit_m: float) -> None:
    """Refuse a formation whose slots (:func:`slot_poses`, every pair, on any branches) or
    whose start positions bring two flown vehicles closer than ``limit_m``, m, in 3-D."""
    if limit_m <= 0:
        return
    why = f"closer than mission.min_separation_m = {limit_m:.2f} m"
    for c in closest_slots(formation, [spec.name for spec in fleet.specs]):
        if c.distance_m < limit_m:
            r.problem(fleet.key(c.b, "offset_m"),
                      f"the slots of {c.a!r} and {c.b!r} are {c.distance_m:.2f} m apart at the steady state "
                      f"{c.where}, {why}; expected offsets (or altitudes) that keep them at least that far apart")
    for a, b in itertools.combinations(fleet.specs, 2):
        d = math.dist((a.north_m, a.east_m, a.altitude_m), (b.north_m, b.east_m, b.altitude_m))
        if d < limit_m:
            r.problem(fleet.key(b.name, "north_m"),
                      f"{a.name!r} and {b.name!r} start {d:.2f} m apart, {why}; expected start positions "
                      f"at least that far apart")


def separation_text(formation: FormationSpec, flown: list[str], limit_m: float) -> str:
    """One line for ``formation validate``: the limit, m, and the closest slots of ``flown``."""
    closest = closest_slots(formation, flown)
    limit = f"min separation {limit_m:.2f} m" if limit_m > 0 else "no min separation"
    if not closest:
        return limit
    c = closest[0]
    return f"{limit}; closest slots {c.a}, {c.b} {c.distance_m:.1f} m apart"
