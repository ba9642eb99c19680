"""A vehicle's motion moved forward in time along its arc: what guidance flies against when
its telemetry is late.

A sample taken at t_s describes the vehicle at t_s; the command computed from it acts at a
later t_a (the tick, plus the time the command takes to arrive). Between the two the vehicle
moves as the unicycle of eq. (1) in the air mass,

    x' = v cos(theta) + w_n,   y' = v sin(theta) + w_e,   theta' = omega,

so the motion is moved by tau = t_a - t_s along that path. With constant (v, omega) the path
through the air is a circular arc, integrated exactly (:func:`guidance.law.se2.unicycle_displacement`).
With known rates (v', omega') they are held constant over tau: v(s) = v + v' s and
omega(s) = omega + omega' s, so theta(s) = theta + omega s + omega' s^2 / 2 exactly and the
position is the integral of v(s) (cos theta(s), sin theta(s)), taken by Gauss-Legendre
quadrature (an analytic integrand over a fraction of a turn: good to rounding). The wind
drift adds w tau: the air mass moves the whole arc.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from guidance.law import Motion, unicycle_displacement, wrap_angle

#: Gauss-Legendre nodes on [-1, 1] and their weights; 8 integrate the arc with rates to
#: rounding for any horizon under a turn.
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(8)


def predict_motion(motion: Motion, horizon_s: float) -> Motion:
    """``motion`` moved ``horizon_s`` (s, >= 0) forward along the unicycle of eq. (1).

    heading_rad, north_m, east_m: moved along the arc, plus the wind drift
    (``motion.wind_ne_mps``, m/s) times the horizon. speed_mps, turn_rate_rps: advanced by
    their rates (acceleration_mps2, turn_acceleration_rps2; None is no rate, constant
    (v, omega)); the rates themselves are kept. velocity_ne_mps, when given: the air
    velocity turned and scaled with the arc, plus the wind. sample_time_s: moved by the
    horizon when known. A zero horizon returns ``motion`` itself.
    """
    if not (horizon_s >= 0.0 and math.isfinite(horizon_s)):
        raise ValueError(f"the prediction horizon must be finite and >= 0 s, got {horizon_s!r}")
    if horizon_s == 0.0:
        return motion
    accel = motion.acceleration_mps2 or 0.0
    turn_accel = motion.turn_acceleration_rps2 or 0.0
    theta, v, w = motion.heading_rad, motion.speed_mps, motion.turn_rate_rps
    if accel == 0.0 and turn_accel == 0.0:
        dn, de = unicycle_displacement(theta, v, w, horizon_s)
    else:
        dn, de = _arc_with_rates(theta, v, w, accel, turn_accel, horizon_s)
    wind_n, wind_e = motion.wind_ne_mps
    speed = v + accel * horizon_s
    turned = w * horizon_s + 0.5 * turn_accel * horizon_s * horizon_s
    velocity = motion.velocity_ne_mps
    if velocity is not None:
        velocity = _moved_velocity(velocity, motion.wind_ne_mps, turned, speed / v if v != 0.0 else 1.0)
    return replace(
        motion,
        heading_rad=wrap_angle(theta + turned),
        north_m=motion.north_m + dn + wind_n * horizon_s,
        east_m=motion.east_m + de + wind_e * horizon_s,
        speed_mps=speed,
        turn_rate_rps=w + turn_accel * horizon_s,
        velocity_ne_mps=velocity,
        sample_time_s=None if motion.sample_time_s is None else motion.sample_time_s + horizon_s,
    )


def _arc_with_rates(
    theta_rad: float, v_mps: float, w_rps: float, accel_mps2: float, turn_accel_rps2: float, horizon_s: float
) -> tuple[float, float]:
    """(north, east) displacement through the air, m, of eq. (1) with linear v(s) and omega(s)."""
    s = 0.5 * horizon_s * (_NODES + 1.0)
    heading = theta_rad + w_rps * s + 0.5 * turn_accel_rps2 * s * s
    speed = v_mps + accel_mps2 * s
    half = 0.5 * horizon_s
    return (float(half * np.dot(_WEIGHTS, speed * np.cos(heading))),
            float(half * np.dot(_WEIGHTS, speed * np.sin(heading))))


def _moved_velocity(
    ground_ne_mps: tuple[float, float], wind_ne_mps: tuple[float, float], turned_rad: float, scale: float
) -> tuple[float, float]:
    """A ground velocity whose air part turned by ``turned_rad`` and scaled by ``scale``."""
    air_n, air_e = ground_ne_mps[0] - wind_ne_mps[0], ground_ne_mps[1] - wind_ne_mps[1]
    c, s = math.cos(turned_rad), math.sin(turned_rad)
    return (scale * (c * air_n - s * air_e) + wind_ne_mps[0], scale * (s * air_n + c * air_e) + wind_ne_mps[1])
