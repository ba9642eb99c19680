"""The vocabulary the guidance and the simulator share, below both: ArduPlane's MAVLink
(:mod:`contract.wire`), geodesy (the local NED frame about a point, WGS-84 latitude and
longitude), EKF origins (an autopilot's own local frame and its place in the mission's),
the run's clock, the airframes' flight envelopes, the air (turbulence levels, gusts) and
what a mission says of the radio and of injected faults.

Pure data and functions on it: imports nothing of ``guidance``, ``aircraft`` or ``sitl``
(the import contracts in pyproject.toml enforce it), so a real fleet's guidance installs it
without the simulator.
"""

from contract.atmosphere import Gust, Turbulence
from contract.clock import LOCKSTEP_SPIN_S, Clock, tick_count
from contract.ekf_origin import LATLON_TO_M, EkfOrigin, OriginPlacement, local_about_origin
from contract.envelope import UNBOUNDED_UNICYCLE, Envelope, FlownCommand, envelope_for, known_aircraft, wingspan_m
from contract.faults import (
    DEFAULT_FAULT_MODE,
    FAULT_MODES,
    Fault,
    FaultKind,
    fault_problems,
    parse_fault,
    parse_mute,
)
from contract.geodesy import (
    DEFAULT_HOME,
    WGS84_ECCENTRICITY_SQ,
    WGS84_SEMI_MAJOR_AXIS_M,
    Home,
    LocalFrame,
    degrees_e7,
    ecef_to_geodetic,
    ecef_to_ned_rotation,
    geodetic_to_ecef,
    geodetic_to_ned,
    ned_to_geodetic,
    radii_of_curvature_m,
)
from contract.links import (
    DEFAULT_LINK_SEED,
    Direction,
    LinkLayer,
    LinkModel,
    LinkQuality,
    LinkSettings,
    parse_link_text,
)
from contract.units import FT_M, GRAVITY_MPS2, KT_FPS, KT_MPS, coordinated_bank_rad, coordinated_turn_rate_rps

__all__ = [
    "DEFAULT_FAULT_MODE",
    "DEFAULT_HOME",
    "DEFAULT_LINK_SEED",
    "FAULT_MODES",
    "FT_M",
    "GRAVITY_MPS2",
    "KT_FPS",
    "KT_MPS",
    "LATLON_TO_M",
    "LOCKSTEP_SPIN_S",
    "UNBOUNDED_UNICYCLE",
    "WGS84_ECCENTRICITY_SQ",
    "WGS84_SEMI_MAJOR_AXIS_M",
    "Clock",
    "Direction",
    "EkfOrigin",
    "Envelope",
    "Fault",
    "FaultKind",
    "FlownCommand",
    "Gust",
    "Home",
    "LinkLayer",
    "LinkModel",
    "LinkQuality",
    "LinkSettings",
    "LocalFrame",
    "OriginPlacement",
    "Turbulence",
    "coordinated_bank_rad",
    "coordinated_turn_rate_rps",
    "degrees_e7",
    "ecef_to_geodetic",
    "ecef_to_ned_rotation",
    "envelope_for",
    "fault_problems",
    "geodetic_to_ecef",
    "geodetic_to_ned",
    "known_aircraft",
    "local_about_origin",
    "ned_to_geodetic",
    "parse_fault",
    "parse_link_text",
    "parse_mute",
    "radii_of_curvature_m",
    "tick_count",
    "wingspan_m",
]
