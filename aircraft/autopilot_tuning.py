"""Gains and protection settings of the inner-loop autopilot, per JSBSim model.

The loops themselves live in ``aircraft/systems/formation_autopilot.xml``; the
aircraft writes these numbers into its ``ap/gain/*`` and ``ap/limit/*`` properties after
loading (converted to JSBSim's feet there). How they were chosen: docs/aircraft.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from contract import Turbulence


@dataclass(frozen=True)
class AutopilotTuning:
    """One aircraft's autopilot settings (SI; control deflections normalised to [-1, 1]).

    Lateral: track_kp (rad of bank per rad/s of track-rate error), track_ki (rad of bank
    per rad of accumulated track error), roll_kp (aileron per rad of bank error), roll_ki
    (aileron per rad*s of bank error), roll_kd (aileron per rad/s of roll rate), beta_kp
    (rudder per rad of sideslip), beta_ki (rudder per rad*s of sideslip), yaw_rate_kp
    (rudder per rad/s of yaw rate beyond its coordinated-turn value).
    Speed: speed_kp (throttle per m/s of airspeed error), speed_ki (throttle per m of
    accumulated airspeed error), climb_throttle (throttle per m/s of climb-rate command,
    the power a climb takes), accel_throttle (throttle per m/s^2 of commanded
    acceleration, the rate of the airspeed command smoothed over 1 s and limited to
    max_accel_mps2).
    Vertical: altitude_kp (climb-rate command per metre of altitude error, 1/s), climb_kp
    (rad of pitch per m/s of climb-rate error), climb_ki (rad of pitch per m of accumulated
    climb-rate error), pitch_kp (elevator per rad of pitch error), pitch_ki (elevator per
    rad*s of pitch error), pitch_kd (elevator per rad/s of pitch rate).
    Integration bands, so large steps do not wind the integrators up: the track-rate
    and aileron integrals hold while the roll rate exceeds roll_rate_band_rps, the
    airspeed integral while the airspeed changes faster than speed_rate_band_mps2 (so
    none of them can stall on a steady error); the climb-rate and pitch integrals hold
    while their error exceeds climb_band_mps, pitch_band_rad.
    Protection, from the 1-g stall equivalent airspeed Vs (stall_equivalent_airspeed_mps,
    from trim sweeps): bank is reduced so that Ve >= bank_stall_margin * Vs * sqrt(n), n
    the load factor; the airspeed target never drops below floor_stall_margin * Vs (as
    equivalent airspeed); below protect_stall_margin * Vs climbs turn into descents of
    speed_protect_gain m/s per m/s of deficit, and likewise the other way above the
    envelope's maximum airspeed plus high_speed_margin_mps. Gliding (engine failed, or
    not yet restarted) the climb-rate command is at most the sink of a glide_ratio glide
    at the airspeed target (feed-forward) plus glide_speed_gain m/s per m/s of airspeed
    above the target, and never a climb: the airspeed is flown with pitch
    (docs/aircraft.md, "Engine failure"). Vertical speed commands
    never exceed max_vertical_speed_mps (nor the envelope's climb limit), and near the
    ground the descent rate is at most ground_descent_gain per second times the height
    above ground_floor_m. bank_margin_rad: the
    autopilot's bank limit above the envelope's (whose clamp is the first limit).
    alpha_protect_rad: the angle of attack the pitch command never asks beyond (and
    alpha_bank_span_rad beyond it, the bank limit reaches zero). gamma_full_bank_rad,
    gamma_zero_bank_rad: flight-path angles below which the bank limit shrinks, and
    reaches zero (spiral-dive recovery: wings level before pulling up); likewise
    sink_full_bank_mps, sink_zero_bank_mps for how far the aircraft sinks below its
    climb-rate command (the elevator cannot hold the turn). max_pitch_rad,
    min_pitch_rad: pitch command limits. turbulence_margin_sigmas: in turbulence, the
    airspeed floor stands at least this many of its sigma_u above the stall speed (the
    airspeed dips about 3 sigma below its command over minutes in it: a c172p at 47 m/s
    in severe turbulence, docs/aircraft.md); the bank reference and the low-speed
    protection rise with it. turbulence_speed_climb_gain: in turbulence, m/s of climb-rate
    command per m/s of airspeed above its target (below it, a descent): the gusts' airspeed
    is flown partly with height, as TECS splits energy between speed and height, since the
    throttle alone cannot follow them (docs/aircraft.md). calm_speed_climb_gain: the same
    in calm air (0: none), for an airframe that gains speed in any descent its idle thrust
    cannot hold back (the skywalker, docs/aircraft.md).
    """

    track_kp: float
    track_ki: float
    roll_kp: float
    roll_ki: float
    roll_kd: float
    beta_kp: float
    beta_ki: float
    yaw_rate_kp: float
    speed_kp: float
    speed_ki: float
    climb_throttle: float
    accel_throttle: float
    altitude_kp: float
    climb_kp: float
    climb_ki: float
    pitch_kp: float
    pitch_ki: float
    pitch_kd: float
    stall_equivalent_airspeed_mps: float
    roll_rate_band_rps: float = 0.05
    speed_rate_band_mps2: float = 0.2
    max_accel_mps2: float = 1.0
    climb_band_mps: float = 1.0
    pitch_band_rad: float = 0.05
    bank_margin_rad: float = 0.087
    bank_stall_margin: float = 1.1
    floor_stall_margin: float = 1.15
    protect_stall_margin: float = 1.08
    high_speed_margin_mps: float = 3.0
    speed_protect_gain: float = 1.0
    glide_speed_gain: float = 4.0
    glide_ratio: float = 9.0
    max_vertical_speed_mps: float = 5.0
    ground_floor_m: float = 10.0
    ground_descent_gain: float = 0.25
    alpha_protect_rad: float = 0.22
    alpha_bank_span_rad: float = 0.06
    gamma_full_bank_rad: float = -0.17
    gamma_zero_bank_rad: float = -0.44
    sink_full_bank_mps: float = 3.0
    sink_zero_bank_mps: float = 8.0
    max_pitch_rad: float = 0.35
    min_pitch_rad: float = -0.3
    turbulence_margin_sigmas: float = 3.0
    turbulence_speed_climb_gain: float = 0.5
    calm_speed_climb_gain: float = 0.0


# Tuned on step responses in turn rate, airspeed and altitude at 35-60 m/s (c172p),
# 25-38 m/s (J3Cub) and 9-22 m/s (skywalker), checked at 50-240 Hz physics (docs/aircraft.md).
TUNINGS: dict[str, AutopilotTuning] = {
    "c172p": AutopilotTuning(
        track_kp=0.75,
        track_ki=0.2,
        roll_kp=9.0,
        roll_ki=2.0,
        roll_kd=2.25,
        roll_rate_band_rps=0.03,
        beta_kp=6.75,
        beta_ki=1.0,
        yaw_rate_kp=5.0,
        speed_kp=0.075,
        speed_ki=0.01,
        climb_throttle=0.05,
        accel_throttle=0.25,
        altitude_kp=0.5,
        climb_kp=0.0675,
        climb_ki=0.03,
        climb_band_mps=3.0,
        pitch_kp=3.0,
        pitch_ki=2.0,
        pitch_kd=1.0,
        stall_equivalent_airspeed_mps=24.07,
    ),
    "J3Cub": AutopilotTuning(
        track_kp=0.75,
        track_ki=0.2,
        roll_kp=9.0,
        roll_ki=2.0,
        roll_kd=2.25,
        roll_rate_band_rps=0.03,
        beta_kp=6.75,
        beta_ki=1.0,
        yaw_rate_kp=5.0,
        speed_kp=0.15,
        speed_ki=0.01,
        climb_throttle=0.15,
        accel_throttle=0.4,
        altitude_kp=0.5,
        climb_kp=0.0675,
        climb_ki=0.04,
        climb_band_mps=3.0,
        pitch_kp=4.5,
        pitch_ki=3.0,
        pitch_kd=1.0,
        stall_equivalent_airspeed_mps=16.97,
    ),
    "skywalker": AutopilotTuning(
        # A 2 kg airframe turns and rolls an order of magnitude faster than the others
        # (roll mode 0.015 s): the attitude gains are a tenth of theirs, or the 60 Hz loops ring.
        track_kp=0.75,
        track_ki=0.5,
        roll_kp=1.5,
        roll_ki=0.3,
        roll_kd=0.05,
        roll_rate_band_rps=0.03,
        beta_kp=2.0,
        beta_ki=2.0,
        yaw_rate_kp=0.5,
        # Full throttle is 28 N (1.4 g) statically against a drag of about 0.5 N in cruise.
        speed_kp=0.03,
        speed_ki=0.003,
        climb_throttle=0.06,
        accel_throttle=0.1,
        altitude_kp=0.5,
        climb_kp=0.05,
        climb_ki=0.03,
        climb_band_mps=3.0,
        pitch_kp=2.0,
        pitch_ki=1.0,
        pitch_kd=0.2,
        stall_equivalent_airspeed_mps=6.9,
        calm_speed_climb_gain=1.0,
    ),
}


def tuning_for(model: str) -> AutopilotTuning:
    """The autopilot settings of ``model``; KeyError for a model without a tuning."""
    if model not in TUNINGS:
        raise KeyError(f"no autopilot tuning for aircraft {model!r}; tuned: {', '.join(sorted(TUNINGS))}")
    return TUNINGS[model]


def turbulence_margin_eas_mps(
    tuning: AutopilotTuning, level: Turbulence, altitude_asl_m: float, density_ratio: float
) -> float:
    """What turbulence of ``level`` adds to every stall protection at ``altitude_asl_m``
    (density ratio ``density_ratio``), as an equivalent airspeed, m/s: the airspeed floor
    must stand ``tuning.turbulence_margin_sigmas`` sigma_u above the stall, and the calm
    floor's own margin above the stall counts toward that."""
    needed_eas_mps = tuning.turbulence_margin_sigmas * level.sigma_u_mps(altitude_asl_m) * math.sqrt(density_ratio)
    calm_eas_mps = (tuning.floor_stall_margin - 1.0) * tuning.stall_equivalent_airspeed_mps
    return max(0.0, needed_eas_mps - calm_eas_mps)


def speed_climb_gain(tuning: AutopilotTuning, level: Turbulence) -> float:
    """The climb-rate command per airspeed error the autopilot flies in turbulence of
    ``level`` (m/s per m/s): the tuning's ``turbulence_speed_climb_gain``, its
    ``calm_speed_climb_gain`` without turbulence."""
    return tuning.calm_speed_climb_gain if level is Turbulence.NONE else tuning.turbulence_speed_climb_gain


def isa_density_ratio(altitude_asl_m: float) -> float:
    """The 1976 standard atmosphere's density over sea level's in the troposphere:
    (1 - 2.25577e-5 h)^4.25588, h in m (JSBSim's atmosphere, to 1e-4 below 11 km)."""
    return math.pow(1.0 - 2.25577e-5 * altitude_asl_m, 4.25588)


def turbulence_floor_mps(model: str, level: Turbulence, altitude_asl_m: float) -> float:
    """The true airspeed the autopilot of ``model`` holds at least in turbulence of
    ``level`` at ``altitude_asl_m`` (its floor, with :func:`turbulence_margin_eas_mps`),
    m/s, in the standard atmosphere."""
    tuning = tuning_for(model)
    sigma = isa_density_ratio(altitude_asl_m)
    floor_eas_mps = tuning.floor_stall_margin * tuning.stall_equivalent_airspeed_mps
    return (floor_eas_mps + turbulence_margin_eas_mps(tuning, level, altitude_asl_m, sigma)) / math.sqrt(sigma)
