"""Units and the physics of steady flight that both sides rely on: standard gravity,
feet and knots (JSBSim is imperial), and the coordinated level turn, in which the lift's
horizontal part turns the velocity at omega = g tan(phi) / v."""

from __future__ import annotations

import math

#: Standard gravity, m/s^2.
GRAVITY_MPS2 = 9.80665
#: Metres per foot.
FT_M = 0.3048
#: Metres per second in a knot.
KT_MPS = 1852.0 / 3600.0
#: Feet per second in a knot.
KT_FPS = KT_MPS / FT_M


def coordinated_turn_rate_rps(airspeed_mps: float, bank_rad: float) -> float:
    """omega = g tan(phi) / v, rad/s: the track rate of a level coordinated turn at true
    airspeed ``airspeed_mps`` (m/s; a speed of 0 counts as 1e-9) and bank ``bank_rad``."""
    return GRAVITY_MPS2 * math.tan(bank_rad) / max(airspeed_mps, 1e-9)


def coordinated_bank_rad(airspeed_mps: float, turn_rate_rps: float, efficiency: float = 1.0) -> float:
    """phi = atan(v omega / (kappa g)), rad: the bank that turns at ``turn_rate_rps`` (rad/s)
    at ``airspeed_mps`` (true airspeed, m/s) in a level turn; kappa = ``efficiency`` is 1
    for the ideal coordinated turn (:class:`guidance.motion.bank.TurnEfficiency` measures it)."""
    return math.atan(airspeed_mps * turn_rate_rps / (efficiency * GRAVITY_MPS2))
