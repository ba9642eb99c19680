"""The ArduPlane stand-in of one hosted aircraft: its flight modes and targets, SET_ATTITUDE_TARGET,
COMMAND_INT / COMMAND_LONG / SET_MODE and position targets read as ArduPlane reads them, its
own navigation (LOITER, CIRCLE, RTL, heading hold), parameters under ArduPlane's names,
telemetry and its streams, housekeeping answers and the GUIDED-timeout failsafe. Imports
:mod:`aircraft`, :mod:`contract`, :mod:`sitl.records` and the angle helpers of
:mod:`guidance.law`; knows no socket.
"""

from sitl.arduplane.attitude import euler_from_quaternion, read_attitude_target
from sitl.arduplane.autopilot import Autopilot, stall_prevention_limit_rad
from sitl.arduplane.commands import Command, change_mode
from sitl.arduplane.failsafe import Change, FailsafeMonitor
from sitl.arduplane.housekeeping import PARAMETER_TYPES, QUIET_TYPES, mission_count, parameter_replies
from sitl.arduplane.navigation import loiter_radius_m
from sitl.arduplane.parameters import INT16, Parameters, ParamSpec, arduplane_parameters
from sitl.arduplane.streams import STREAMS, TelemetrySchedule, resolve_rates_hz, stream_group
from sitl.arduplane.system import HostedSystem, clamp_text
from sitl.arduplane.targets import global_target, local_target
from sitl.arduplane.telemetry import (
    EKF_WIND_TIME_CONSTANT_S,
    BodyRates,
    TelemetryEncoder,
    body_rates,
    heartbeat_fields,
    pitch_estimate_rad,
    statustext,
)

__all__ = [
    "EKF_WIND_TIME_CONSTANT_S",
    "INT16",
    "PARAMETER_TYPES",
    "QUIET_TYPES",
    "STREAMS",
    "Autopilot",
    "BodyRates",
    "Change",
    "Command",
    "FailsafeMonitor",
    "HostedSystem",
    "ParamSpec",
    "Parameters",
    "TelemetryEncoder",
    "TelemetrySchedule",
    "arduplane_parameters",
    "body_rates",
    "change_mode",
    "clamp_text",
    "euler_from_quaternion",
    "global_target",
    "heartbeat_fields",
    "local_target",
    "loiter_radius_m",
    "mission_count",
    "parameter_replies",
    "pitch_estimate_rad",
    "read_attitude_target",
    "resolve_rates_hz",
    "stall_prevention_limit_rad",
    "statustext",
    "stream_group",
]
