"""The ideal unicycle of the paper, eq. (1): p' = v R e1, R' = R hat(omega).

Used to reproduce the paper exactly and as the reference implementation of the
vehicle interface. Integration over a step is exact for a constant (v, omega). A bank
command is flown as the coordinated turn omega = g tan(phi) / v at the flown airspeed.
The air mass moves with the steady wind plus any gust (1-cosine, :class:`Gust`), and the
unicycle drifts with it, integrated exactly; it has no turbulence model. With its engine
failed it flies the same command but sinks at airspeed / glide ratio; restored, it
climbs back at the envelope's climb limit (at once without one).
"""

from __future__ import annotations

import dataclasses
import math

from aircraft.vehicle import (
    FlownCommand,
    VehicleCommand,
    VehicleState,
    check_new_gust,
    check_turbulence_seed,
    clamp_request,
    steps_for,
)
from contract import UNBOUNDED_UNICYCLE, Envelope, Gust, Turbulence, coordinated_bank_rad
from guidance.law import unicycle_displacement, wrap_angle

#: Glide ratio (distance flown per height lost) of an engine-out unicycle: the Cessna
#: 172's best glide, about 9:1 in its operating handbook (docs/aircraft.md, "Engine failure").
DEFAULT_GLIDE_RATIO = 9.0


class Unicycle:
    """Ideal planar vehicle: flies the clamped command exactly, altitude held at the command
    (but while its engine is failed, and climbing back after)."""

    def __init__(
        self,
        name: str,
        north_m: float = 0.0,
        east_m: float = 0.0,
        heading_rad: float = 0.0,
        airspeed_mps: float = 1.0,
        altitude_m: float = 0.0,
        envelope: Envelope = UNBOUNDED_UNICYCLE,
        physics_dt_s: float = 0.01,
        glide_ratio: float = DEFAULT_GLIDE_RATIO,
    ) -> None:
        if not physics_dt_s > 0:
            raise ValueError(f"physics_dt_s must be positive, got {physics_dt_s}")
        if not (math.isfinite(glide_ratio) and glide_ratio > 0):
            raise ValueError(f"glide_ratio must be a positive number, got {glide_ratio!r}")
        self.glide_ratio = glide_ratio
        self._engine_failed = False
        # Own altitude while off the command (gliding, or climbing back); None: at the command.
        self._altitude_m: float | None = None
        self.name = name
        self.envelope = envelope
        self._dt_s = physics_dt_s
        self._time_s = 0.0
        self._north_m = north_m
        self._east_m = east_m
        self._heading_rad = heading_rad
        self._wind_ne_mps = (0.0, 0.0)
        self._gusts: list[Gust] = []
        self._flown = envelope.clamp(airspeed_mps, 0.0, altitude_m, fallback=(airspeed_mps, 0.0, altitude_m))
        self._airspeed_rate_mps2 = 0.0  # the command's ramp, flown exactly (VehicleCommand)
        self._state: VehicleState | None = None  # built on demand, dropped when anything changes

    @property
    def physics_dt_s(self) -> float:
        return self._dt_s

    def command(self, request: VehicleCommand) -> FlownCommand:
        self._flown = clamp_request(self.envelope, request, self._flown)
        ramp = request.airspeed_rate_mps2
        self._airspeed_rate_mps2 = ramp if math.isfinite(ramp) and not self._flown.airspeed_clamped else 0.0
        self._state = None
        return self._flown

    def set_wind(self, north_mps: float, east_mps: float) -> None:
        self._wind_ne_mps = (float(north_mps), float(east_mps))
        self._state = None

    def set_turbulence(self, level: Turbulence, seed: int) -> None:
        """Accepts only Turbulence.NONE: the unicycle has no turbulence model."""
        check_turbulence_seed(seed)
        if Turbulence(level) is not Turbulence.NONE:
            raise ValueError(
                f"vehicle {self.name!r} is a unicycle, which has no turbulence model: "
                f"turbulence must be 'none', got {str(level)!r}"
            )

    def schedule_gust(self, gust: Gust) -> None:
        """Drift with ``gust`` (home NED; its vertical part is ignored, the unicycle is planar)."""
        check_new_gust(gust, self._gusts, self._time_s, 0.0)
        self._gusts.append(gust)
        self._state = None

    def advance(self, duration_s: float) -> VehicleState:
        steps = steps_for(duration_s, self._dt_s)
        t = steps * self._dt_s
        v = self._flown.airspeed_mps
        if self._airspeed_rate_mps2 != 0.0:
            # on a ramp the airspeed moves on within the envelope; the mean speed carries it
            low, high = self.envelope.min_airspeed_mps, self.envelope.max_airspeed_mps
            v_end = min(max(v + self._airspeed_rate_mps2 * t, low), high)
            self._flown = dataclasses.replace(self._flown, airspeed_mps=v_end)
            v = 0.5 * (v + v_end)
        w = self._flown.turn_rate_rps
        dn, de = unicycle_displacement(self._heading_rad, v, w, t)
        gust_n_m, gust_e_m = self._gust_drift_m(self._time_s, self._time_s + t)
        self._north_m += dn + self._wind_ne_mps[0] * t + gust_n_m
        self._east_m += de + self._wind_ne_mps[1] * t + gust_e_m
        self._heading_rad = wrap_angle(self._heading_rad + w * t)
        self._advance_altitude(t)
        self._time_s += t
        self._gusts = [g for g in self._gusts if g.end_s > self._time_s]
        self._state = None
        return self.state

    def set_engine_failed(self, failed: bool) -> None:
        """Glide (True: sink at airspeed / ``glide_ratio``) or fly on the engine again (False)."""
        failed = bool(failed)
        if failed and self._altitude_m is None:
            self._altitude_m = self._flown.altitude_m
        elif not failed and self.envelope.max_climb_rate_mps is None:
            self._altitude_m = None  # no climb limit: back on the command at once
        self._engine_failed = failed
        self._state = None

    def _advance_altitude(self, t_s: float) -> None:
        if self._altitude_m is None:
            return
        if self._engine_failed:
            self._altitude_m -= self._flown.airspeed_mps / self.glide_ratio * t_s
            return
        climb_mps = self.envelope.max_climb_rate_mps
        error_m = self._flown.altitude_m - self._altitude_m
        if climb_mps is None or abs(error_m) <= climb_mps * t_s:
            self._altitude_m = None  # back on the command
        else:
            self._altitude_m += math.copysign(climb_mps * t_s, error_m)

    def _climb_rate_mps(self) -> float:
        if self._altitude_m is None:
            return 0.0
        if self._engine_failed:
            return -self._flown.airspeed_mps / self.glide_ratio
        climb_mps = self.envelope.max_climb_rate_mps
        assert climb_mps is not None  # without a limit the climb back is instant
        return math.copysign(climb_mps, self._flown.altitude_m - self._altitude_m)

    def _gust_drift_m(self, t0_s: float, t1_s: float) -> tuple[float, float]:
        """How far the gusts carry the air mass from ``t0_s`` to ``t1_s``, m (north, east)."""
        north_m = east_m = 0.0
        for gust in self._gusts:
            carried_s = gust.factor_integral_s(t1_s) - gust.factor_integral_s(t0_s)
            north_m += gust.north_mps * carried_s
            east_m += gust.east_mps * carried_s
        return north_m, east_m

    def _wind_now_ned_mps(self) -> tuple[float, float, float]:
        north_mps, east_mps = self._wind_ne_mps
        down_mps = 0.0  # reported, though the planar unicycle does not move with it
        for gust in self._gusts:
            factor = gust.factor(self._time_s)
            north_mps += gust.north_mps * factor
            east_mps += gust.east_mps * factor
            down_mps += gust.down_mps * factor
        return north_mps, east_mps, down_mps

    @property
    def state(self) -> VehicleState:
        if self._state is None:
            self._state = self._build_state()
        return self._state

    def _build_state(self) -> VehicleState:
        v = self._flown.airspeed_mps
        wind_n, wind_e, wind_d = self._wind_now_ned_mps()
        vn = v * math.cos(self._heading_rad) + wind_n
        ve = v * math.sin(self._heading_rad) + wind_e
        return VehicleState(
            time_s=self._time_s,
            north_m=self._north_m,
            east_m=self._east_m,
            altitude_m=self._flown.altitude_m if self._altitude_m is None else self._altitude_m,
            heading_rad=wrap_angle(self._heading_rad),
            airspeed_mps=v,
            ground_speed_mps=math.hypot(vn, ve),
            course_rad=math.atan2(ve, vn),
            turn_rate_rps=self._flown.turn_rate_rps,
            velocity_north_mps=vn,
            velocity_east_mps=ve,
            climb_rate_mps=self._climb_rate_mps(),
            bank_rad=self._bank_rad(),
            angle_of_attack_rad=0.0,
            track_rad=wrap_angle(self._heading_rad),
            wind_north_mps=wind_n,
            wind_east_mps=wind_e,
            flown=self._flown,
            wind_down_mps=wind_d,
            engine_failed=self._engine_failed,
        )

    def _bank_rad(self) -> float:
        # A bank command is held as given; a turn rate is flown at its coordinated bank.
        if self._flown.bank_rad is not None:
            return self._flown.bank_rad
        return coordinated_bank_rad(self._flown.airspeed_mps, self._flown.turn_rate_rps)

    def close(self) -> None:
        pass
