"""Vehicles that fly (airspeed, turn rate, altitude) commands: the ideal unicycle and
JSBSim fixed-wing aircraft behind one interface (:class:`Vehicle`), the inner-loop
autopilot (JSBSim ``<system>`` files and their tuning), and the trim sweep behind each
airframe's envelope. Imports :mod:`contract` and the math of :mod:`guidance.law`; never
``sitl``, MAVLink or Rerun.
"""

from aircraft.autopilot_tuning import isa_density_ratio, speed_climb_gain, tuning_for, turbulence_floor_mps
from aircraft.jsbsim_aircraft import JSBSimAircraft, TrimError
from aircraft.jsbsim_loader import jsbsim_root, new_fdm, start_engines, trim_quietly
from aircraft.unicycle import DEFAULT_GLIDE_RATIO, Unicycle
from aircraft.vehicle import MAX_SEED, Vehicle, VehicleCommand, VehicleState, clamp_request, steps_for

__all__ = [
    "DEFAULT_GLIDE_RATIO",
    "MAX_SEED",
    "JSBSimAircraft",
    "TrimError",
    "Unicycle",
    "Vehicle",
    "VehicleCommand",
    "VehicleState",
    "clamp_request",
    "isa_density_ratio",
    "jsbsim_root",
    "new_fdm",
    "speed_climb_gain",
    "start_engines",
    "steps_for",
    "trim_quietly",
    "tuning_for",
    "turbulence_floor_mps",
]
