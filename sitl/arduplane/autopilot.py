"""One hosted aircraft's ArduPlane: its flight mode, its targets, and the command it flies
each tick (bank, airspeed, altitude). The MAVLink handlers (:mod:`sitl.arduplane.commands`,
:mod:`sitl.arduplane.targets`) change the targets; :meth:`Autopilot.update` turns them into
a :class:`~aircraft.vehicle.VehicleCommand`.

What each part follows in ArduPlane:

- Mode entry (``Mode::enter``, ArduPlane/mode.cpp): clears the forced attitude, the
  GUIDED airspeed, altitude and heading targets and DO_CHANGE_SPEED's airspeed. GUIDED and
  LOITER then loiter about the present position at the present altitude
  (``ModeGuided::_enter``, ``Plane::do_loiter_at_location``), RTL about the aircraft's own
  home (where it armed: its EKF origin) at RTL_ALTITUDE (``ModeRTL::_enter``,
  ``Plane::do_RTL``), CIRCLE holds the present altitude.
- Bank (``ModeGuided::update``; ``Plane::calc_nav_roll``, ArduPlane/Attitude.cpp): in
  GUIDED a forced roll younger than GUIDED_TIMEOUT, else a GUIDED_CHANGE_HEADING heading,
  else the loiter about the guided point; in LOITER and RTL the loiter; then within
  ROLL_LIMIT_DEG, and with STALL_PREVENTION within ``Plane::update_load_factor``'s limit.
- Airspeed (``Plane::calc_airspeed_errors``, ArduPlane/navigation.cpp): in GUIDED the
  GUIDED_CHANGE_SPEED target, reached at its acceleration (0: at once) within
  AIRSPEED_MIN..AIRSPEED_MAX, else DO_CHANGE_SPEED's airspeed; otherwise AIRSPEED_CRUISE;
  then within AIRSPEED_STALL (or AIRSPEED_MIN)..AIRSPEED_MAX.
- Altitude (``ModeGuided::update_target_altitude``; ``Mode::update_target_altitude``):
  in GUIDED a GUIDED_CHANGE_ALTITUDE target, approached at its rate (0: at once), else the
  guided point's altitude; a forced pitch younger than GUIDED_TIMEOUT climbs or descends
  at v sin(pitch - angle of attack) instead (the vehicles take no pitch, so the bridge
  moves their altitude command; ArduPlane would hold the pitch). ArduPlane approaches a
  GUIDED_CHANGE_ALTITUDE target from the present altitude; the bridge moves its altitude
  command at the rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from aircraft import VehicleCommand, VehicleState
from contract import GRAVITY_MPS2
from contract.wire import Mode
from sitl.arduplane.attitude import AttitudeTarget
from sitl.arduplane.navigation import (
    LOITER_RADIUS_DEFAULT_M,
    NavOutput,
    circle_bank_rad,
    course_rad,
    heading_hold,
    loiter,
    loiter_radius_m,
)
from sitl.arduplane.parameters import Parameters
from sitl.records import Ignored

#: ArduPlane's "as fast as possible" for a GUIDED_CHANGE_SPEED or _ALTITUDE rate of 0.
AS_FAST_AS_POSSIBLE = 1000.0
#: Stall prevention never limits the bank below this (``Plane::update_load_factor``).
STALL_PREVENTION_FLOOR_RAD = math.radians(25.0)
_EPSILON_S = 1e-9  # tick times are k / rate; rounding must not keep a timed-out target a tick longer


@dataclass(frozen=True)
class HeadingTarget:
    """A GUIDED_CHANGE_HEADING target: heading_rad, of the nose or (over_ground) the course,
    turned to within a lateral acceleration of accel_limit_mps2."""

    heading_rad: float
    over_ground: bool
    accel_limit_mps2: float


@dataclass
class Targets:
    """What the aircraft is flying to (ArduPlane's ``next_WP_loc``, ``guided_state`` and
    ``new_airspeed_cm``). Positions m north/east of home, altitudes m above home, times
    simulation s; None: not set."""

    centre_ne_m: tuple[float, float]
    altitude_m: float
    radius_m: float = 0.0  # the GUIDED loiter radius; 0: the parameter's
    counter_clockwise: bool = False  # DO_REPOSITION's direction
    forced_roll_rad: float = 0.0
    forced_roll_s: float | None = None
    forced_pitch_rad: float = 0.0
    forced_pitch_s: float | None = None
    guided_airspeed_mps: float | None = None
    guided_accel_mps2: float = AS_FAST_AS_POSSIBLE
    new_airspeed_mps: float | None = None
    guided_altitude_m: float | None = None
    guided_climb_mps: float = AS_FAST_AS_POSSIBLE
    heading: HeadingTarget | None = None


@dataclass
class NavReport:
    """What NAV_CONTROLLER_OUTPUT reports of the last update (degrees as ArduPlane sends them;
    airspeed_error is in cm/s, as ArduPlane fills that m/s field)."""

    nav_roll_deg: float = 0.0
    nav_pitch_deg: float = 0.0
    nav_bearing_deg: float = 0.0
    target_bearing_deg: float = 0.0
    wp_dist_m: float = 0.0
    alt_error_m: float = 0.0
    airspeed_error: float = 0.0
    xtrack_error_m: float = 0.0


@dataclass
class Autopilot:
    """ArduPlane's state for one aircraft. ``params`` are its parameters; the mode is entered
    at ``state`` (the vehicle's first state)."""

    params: Parameters
    state: VehicleState
    mode: Mode = Mode.LOITER
    #: Where it armed, m north and east of the mission's home: its own home, where RTL goes.
    home_ne_m: tuple[float, float] = (0.0, 0.0)
    targets: Targets = field(init=False)
    report: NavReport = field(default_factory=NavReport)

    def __post_init__(self) -> None:
        self.airspeed_target_mps = self.params["AIRSPEED_CRUISE"]
        self.ever_forced = False  # an attitude target has been flown
        self.altitude_command_m = self.state.altitude_m
        self.targets = Targets((self.state.north_m, self.state.east_m), self.state.altitude_m)
        self.enter(self.mode, self.state)

    def enter(self, mode: Mode, state: VehicleState) -> None:
        """Enter ``mode`` (a flown one) at ``state``, as ``Mode::enter`` and the mode's ``_enter`` do."""
        self.mode = mode
        targets = Targets(self.targets.centre_ne_m, self.targets.altitude_m)
        if mode in (Mode.GUIDED, Mode.LOITER):
            targets.centre_ne_m = (state.north_m, state.east_m)
            targets.altitude_m = state.altitude_m
        elif mode is Mode.CIRCLE:
            targets.altitude_m = state.altitude_m
        elif mode is Mode.RTL:
            rtl_altitude_m = self.params["RTL_ALTITUDE"]
            targets.centre_ne_m = self.home_ne_m
            targets.altitude_m = state.altitude_m if rtl_altitude_m == -1.0 else rtl_altitude_m
        self.targets = targets
        self.altitude_command_m = state.altitude_m

    def force(self, time_s: float, target: AttitudeTarget) -> tuple[list[Ignored], bool]:
        """Take a SET_ATTITUDE_TARGET (in GUIDED, finite, not empty) at ``time_s``, as
        ``handle_set_attitude_target`` does: what of it is not flown, and whether its roll is
        beyond the roll limit (flown at the limit)."""
        targets = self.targets
        self.ever_forced = True
        ignored = []
        limited = False
        if target.roll_rad is not None:
            targets.forced_roll_rad, targets.forced_roll_s = target.roll_rad, time_s
            limited = abs(target.roll_rad) > math.radians(self.params["ROLL_LIMIT_DEG"])
        if target.pitch_rad is not None:
            limits = (math.radians(self.params["PTCH_LIM_MIN_DEG"]), math.radians(self.params["PTCH_LIM_MAX_DEG"]))
            targets.forced_pitch_rad = min(max(target.pitch_rad, limits[0]), limits[1])
            targets.forced_pitch_s = time_s
        if target.yaw_rad is not None:
            ignored.append(Ignored.YAW_UNUSED)
        if target.throttle_pct is not None:
            ignored.append(Ignored.THROTTLE_NOT_MODELLED)
        if target.body_rates:
            ignored.append(Ignored.BODY_RATES)
        return ignored, limited

    def forced_roll_active(self, time_s: float) -> bool:
        """A forced roll is flown now: GUIDED, and the last one younger than GUIDED_TIMEOUT."""
        return self.mode is Mode.GUIDED and self._recent(self.targets.forced_roll_s, time_s)

    def commanded(self, time_s: float) -> bool:
        """In GUIDED with an attitude target younger than GUIDED_TIMEOUT; or, before the first
        target, within GUIDED_TIMEOUT of the start, whatever the mode (the bridge's failsafe
        accounting, :mod:`sitl.arduplane.failsafe`)."""
        if not self.ever_forced:
            return self._recent(0.0, time_s)
        return self.mode is Mode.GUIDED and self._recent(self.targets.forced_roll_s, time_s)

    def _recent(self, since_s: float | None, time_s: float) -> bool:
        return since_s is not None and time_s - since_s < self.params["GUIDED_TIMEOUT"] - _EPSILON_S

    # ---- the tick's command ------------------------------------------------------

    def update(self, time_s: float, tick_s: float, state: VehicleState) -> VehicleCommand:
        """The command to fly from ``state`` at ``time_s`` for the next tick of ``tick_s``."""
        self.state = state
        airspeed_mps, airspeed_rate_mps2 = self._airspeed(tick_s)
        altitude_m = self._altitude(time_s, tick_s, state)
        nav = self._navigate(state, airspeed_mps)
        bank_rad = self._limit_bank(self._demanded_bank(time_s, state, nav), state)
        self._fill_report(time_s, state, nav, bank_rad, airspeed_mps, altitude_m)
        return VehicleCommand(airspeed_mps, 0.0, altitude_m, bank_rad=bank_rad, airspeed_rate_mps2=airspeed_rate_mps2)

    def _airspeed(self, tick_s: float) -> tuple[float, float]:
        """``Plane::calc_airspeed_errors``'s target airspeed through the next tick: its value
        now, m/s, and the rate it moves at until the tick ends, m/s^2. ArduPlane slews a
        GUIDED_CHANGE_SPEED target every loop (ArduPlane/ArduPlane.cpp), so within a tick it
        is a ramp, not a step at the tick's start; a target set at once is there at once."""
        p, targets = self.params, self.targets
        low, high = p["AIRSPEED_MIN"], p["AIRSPEED_MAX"]
        stall = p["AIRSPEED_STALL"]
        floor = stall if stall > 0 else low
        now = self.airspeed_target_mps
        if self.mode is Mode.GUIDED and targets.guided_airspeed_mps is not None:
            goal = targets.guided_airspeed_mps
            step = targets.guided_accel_mps2 * tick_s
            target = min(now + step, goal) if goal >= now else max(now - step, goal)
            target = min(max(target, low, floor), high)
            self.airspeed_target_mps = target
            start = min(max(now, low, floor), high)
            if targets.guided_accel_mps2 >= AS_FAST_AS_POSSIBLE or start == target:
                return target, 0.0
            return start, (target - start) / tick_s
        if self.mode is Mode.GUIDED and targets.new_airspeed_mps is not None:
            target = targets.new_airspeed_mps
        else:
            target = p["AIRSPEED_CRUISE"]
        self.airspeed_target_mps = min(max(target, floor), high)
        return self.airspeed_target_mps, 0.0

    def _altitude(self, time_s: float, tick_s: float, state: VehicleState) -> float:
        """The altitude command, m above home (module docstring)."""
        targets = self.targets
        guided = self.mode is Mode.GUIDED
        if guided and self._recent(targets.forced_pitch_s, time_s):
            gamma = targets.forced_pitch_rad - state.angle_of_attack_rad
            self.altitude_command_m += state.airspeed_mps * math.sin(gamma) * tick_s
        elif guided and targets.guided_altitude_m is not None:
            step = targets.guided_climb_mps * tick_s
            command, goal = self.altitude_command_m, targets.guided_altitude_m
            self.altitude_command_m = min(command + step, goal) if goal >= command else max(command - step, goal)
        else:
            self.altitude_command_m = targets.altitude_m
        return self.altitude_command_m

    def loiter_circle(self, airspeed_mps: float) -> tuple[float, int]:
        """(radius m, direction +1 clockwise / -1 counter-clockwise) of the present loiter."""
        p, targets = self.params, self.targets
        wp_radius = p["WP_LOITER_RAD"]
        radius = targets.radius_m if self.mode is Mode.GUIDED else 0.0
        direction = -1 if targets.counter_clockwise or (radius <= 1.0 and wp_radius < 0) else 1
        if self.mode is Mode.RTL and p["RTL_RADIUS"] != 0:
            radius, direction = abs(p["RTL_RADIUS"]), -1 if p["RTL_RADIUS"] < 0 else 1
        if radius <= 1.0:
            radius = LOITER_RADIUS_DEFAULT_M if abs(wp_radius) <= 1.0 else abs(wp_radius)
        return loiter_radius_m(radius, airspeed_mps, math.radians(p["NAVL1_LIM_BANK"])), direction

    def _navigate(self, state: VehicleState, airspeed_mps: float) -> NavOutput:
        if self.mode is Mode.CIRCLE:
            course = course_rad(state)
            return NavOutput(circle_bank_rad(math.radians(self.params["ROLL_LIMIT_DEG"])), course, course, 0.0, 0.0)
        radius_m, direction = self.loiter_circle(airspeed_mps)
        return loiter(state, self.targets.centre_ne_m, radius_m, direction)

    def _demanded_bank(self, time_s: float, state: VehicleState, nav: NavOutput) -> float:
        targets = self.targets
        if self.mode is not Mode.GUIDED:
            return nav.bank_rad
        if self._recent(targets.forced_roll_s, time_s):
            return targets.forced_roll_rad
        heading = targets.heading
        if heading is not None:
            limit = min(math.atan(heading.accel_limit_mps2 / GRAVITY_MPS2), math.radians(self.params["ROLL_LIMIT_DEG"]))
            return heading_hold(state, heading.heading_rad, heading.over_ground, self.params["GUIDED_P"], limit)
        return nav.bank_rad

    def _limit_bank(self, bank_rad: float, state: VehicleState) -> float:
        """Within the roll limit, and with STALL_PREVENTION within the load-factor limit."""
        limit = math.radians(self.params["ROLL_LIMIT_DEG"])
        if self.params["STALL_PREVENTION"]:
            limit = min(limit, stall_prevention_limit_rad(bank_rad, state.airspeed_mps, self.params["AIRSPEED_MIN"]))
        return min(max(bank_rad, -limit), limit)

    def _fill_report(
        self, time_s: float, state: VehicleState, nav: NavOutput, bank_rad: float, airspeed_mps: float,
        altitude_m: float,
    ) -> None:
        report = self.report
        report.nav_roll_deg = math.degrees(bank_rad)
        forced_pitch = self.mode is Mode.GUIDED and self._recent(self.targets.forced_pitch_s, time_s)
        report.nav_pitch_deg = math.degrees(self.targets.forced_pitch_rad) if forced_pitch else 0.0
        report.nav_bearing_deg = math.degrees(nav.nav_bearing_rad)
        report.target_bearing_deg = math.degrees(nav.target_bearing_rad)
        report.wp_dist_m = nav.distance_m
        report.alt_error_m = altitude_m - state.altitude_m
        report.airspeed_error = (airspeed_mps - state.airspeed_mps) * 100.0
        report.xtrack_error_m = nav.xtrack_m


def stall_prevention_limit_rad(bank_rad: float, airspeed_mps: float, airspeed_min_mps: float) -> float:
    """``Plane::update_load_factor``'s bank limit: 25 deg below AIRSPEED_MIN, and where the
    demanded bank's load factor 1 / sqrt(cos(bank)) exceeds v / AIRSPEED_MIN, the bank whose
    load factor it is (never below 25 deg); no limit otherwise."""
    max_load = airspeed_mps / max(airspeed_min_mps, 1.0)
    if max_load <= 1.0:
        return STALL_PREVENTION_FLOOR_RAD
    demanded = min(abs(bank_rad), math.radians(85.0))
    if max_load < 1.0 / math.sqrt(math.cos(demanded)):
        return max(math.acos(1.0 / (max_load * max_load)), STALL_PREVENTION_FLOOR_RAD)
    return math.pi / 2
