"""The ArduPlane parameter file of one mission aircraft: what its autopilot must hold for
the guidance to fly it as the mission assumes, under the names of one firmware version
(:mod:`contract.wire.arduplane_parameters`), each value with where it comes from.

- The system id: vehicle index + 1 in file order, the id the guidance addresses.
- The airspeed limits: the envelope's (contract/envelopes.toml), which the guidance keeps
  every GUIDED_CHANGE_SPEED inside and ArduPlane refuses one outside; the cruise airspeed:
  the vehicle's start airspeed within them, what the bridge trims it at.
- The roll limit: the envelope's bank limit (45 deg, ArduPlane's default, without one).
- The stream rates of the groups holding what the guidance reads, at the mission's
  telemetry rate, on one MAVLink channel (the guidance asks for the same rates with
  SET_MESSAGE_INTERVAL; these hold from boot, and on firmware that only takes
  REQUEST_DATA_STREAM).
- The link failsafe the mission assumes: an aircraft whose guidance falls silent flies
  on its own in GUIDED after the forced-roll timeout (``[sitl] failsafe_timeout_s``, the
  bridge's GUIDED_TIMEOUT) and is flown again when it is heard from once more; an aircraft
  a failsafe takes out of GUIDED is never taken back (docs/leader-loss.md). So no failsafe
  changes the mode of an aircraft in GUIDED: FS_SHORT_ACTN 0 (no mode change in AUTO,
  GUIDED and LOITER) and FS_LONG_ACTN 0 (continue in AUTO and GUIDED), as their
  descriptions in ArduPlane/Parameters.cpp say; and no GCS failsafe, FS_GCS_ENABL 0:
  ``check_long_failsafe`` (ArduPlane/system.cpp) times the HEARTBEATs of the ground
  station's id (SYSID_MYGCS, master MAV_GCS_SYSID; 255), never the guidance's (250).
  GUIDED_TIMEOUT where the version has it, else a comment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from contract.wire import (
    DEFAULT_ROLL_LIMIT_DEG,
    GUIDED_TIMEOUT_S,
    MAX_STREAM_RATE_HZ,
    STREAM_GROUPS,
    ArduPlaneVersion,
)
from guidance.mission import UNICYCLE, Mission, VehicleSpec

#: FS_LONG_TIMEOUT's range, s (``@Range: 1 300`` in ArduPlane/Parameters.cpp).
LONG_TIMEOUT_RANGE_S = (1.0, 300.0)
#: GUIDED_TIMEOUT's range, s (``@Range: 0 10``, ParametersG2 in ArduPlane/Parameters.cpp, master).
GUIDED_TIMEOUT_RANGE_S = (0.0, 10.0)
#: FS_SHORT_ACTN 0, FS_LONG_ACTN 0 and FS_GCS_ENABL 0 (the module docstring says why).
NO_MODE_CHANGE = 0
GCS_FAILSAFE_OFF = 0


class NotAnArduPlaneError(ValueError):
    """A mission vehicle that no ArduPlane flies (an ideal unicycle)."""


@dataclass(frozen=True)
class Parameter:
    """One line of the file: ``name``, ``value`` in ArduPlane's units, and ``source``: the
    mission key or envelope entry it comes from, and why."""

    name: str
    value: float
    source: str

    @property
    def shown(self) -> str:
        """The value as the file writes it: a whole number without a decimal point."""
        return str(int(self.value)) if float(self.value).is_integer() else repr(float(self.value))


@dataclass(frozen=True)
class ParameterFile:
    """The parameters of one aircraft for one ArduPlane version; ``notes``: what the file
    says without setting a key. :meth:`text` is the file, in the ``NAME VALUE`` format of
    MAVProxy's ``param load`` and Mission Planner, comments on their own lines."""

    vehicle: str
    version: ArduPlaneVersion
    header: tuple[str, ...]
    parameters: tuple[Parameter, ...]
    notes: tuple[str, ...]

    def values(self) -> dict[str, float]:
        """Name -> value of every parameter."""
        return {p.name: p.value for p in self.parameters}

    def text(self) -> str:
        """The file's text."""
        lines = [f"# {line}" for line in self.header]
        for parameter in self.parameters:
            lines += ["", f"# {parameter.source}", f"{parameter.name} {parameter.shown}"]
        for note in self.notes:
            lines += ["", *(f"# {line}" for line in note.splitlines())]
        return "\n".join(lines) + "\n"


def parameter_file(mission: Mission, vehicle: str, version: ArduPlaneVersion, channel: int) -> ParameterFile:
    """The parameter file of mission vehicle ``vehicle`` for ArduPlane ``version``, its
    stream rates on MAVLink channel ``channel``; KeyError for a vehicle the mission does
    not fly, NotAnArduPlaneError for a unicycle, ValueError for a negative channel."""
    if channel < 0:
        raise ValueError(f"a MAVLink channel is 0 or more, got {channel}")
    spec = next((v for v in mission.vehicles if v.name == vehicle), None)
    if spec is None:
        raise KeyError(vehicle)
    if spec.aircraft == UNICYCLE:
        raise NotAnArduPlaneError(f"vehicle {vehicle!r} is an ideal unicycle (aircraft = \"unicycle\"): "
                                  "no ArduPlane flies it")
    index = mission.system_id(vehicle) - 1
    header = (
        f"ArduPlane {version.name} parameters of vehicle {vehicle!r} ({spec.aircraft})",
        f"in mission {mission.name!r} ({mission.path}), written by `formation parm`.",
        "Load with MAVProxy's `param load FILE`, Mission Planner's Full Parameter List",
        "(Load from file) or `sim_vehicle.py --add-param-file=FILE`.",
    )
    parameters = (
        Parameter(version.system_id, float(index + 1),
                  f"[[vehicles]] entry {index} ({vehicle!r}): MAVLink system id = vehicle index + 1, "
                  "the id the guidance addresses"),
        *_airspeeds(spec, version),
        _roll_limit(spec, version),
        *_stream_rates(mission, version, channel),
        *_failsafe(mission),
    )
    guided = _guided_timeout(mission, version)
    if isinstance(guided, Parameter):
        return ParameterFile(vehicle, version, header, (*parameters, guided), ())
    return ParameterFile(vehicle, version, header, parameters, (guided,))


def flown_by_arduplane(mission: Mission) -> tuple[VehicleSpec, ...]:
    """The mission's vehicles an ArduPlane flies (every one but the ideal unicycles)."""
    return tuple(v for v in mission.vehicles if v.aircraft != UNICYCLE)


def _airspeeds(spec: VehicleSpec, version: ArduPlaneVersion) -> tuple[Parameter, ...]:
    envelope = spec.envelope
    low, high = envelope.min_airspeed_mps, envelope.max_airspeed_mps
    cruise = min(max(spec.airspeed_mps, low), high)
    within = "" if cruise == spec.airspeed_mps else f", clamped into the envelope's {low:g}..{high:g} m/s"
    cm = "" if version.cruise_units_per_mps == 1.0 else f", in cm/s ({cruise:g} m/s x 100)"
    return (
        Parameter(version.airspeed_min, low,
                  f"envelope {spec.aircraft} min_airspeed_mps (contract/envelopes.toml), m/s: the guidance "
                  "commands no airspeed below it"),
        Parameter(version.airspeed_max, high,
                  f"envelope {spec.aircraft} max_airspeed_mps (contract/envelopes.toml), m/s: the guidance "
                  "commands no airspeed above it"),
        Parameter(version.airspeed_cruise, cruise * version.cruise_units_per_mps,
                  f"[[vehicles]] {spec.name!r} airspeed_mps, its start airspeed{within}{cm}: "
                  "LOITER's, RTL's and GUIDED's until the guidance sets one"),
    )


def _roll_limit(spec: VehicleSpec, version: ArduPlaneVersion) -> Parameter:
    bank = spec.envelope.max_bank_rad
    if bank is None:
        degrees, source = DEFAULT_ROLL_LIMIT_DEG, f"envelope {spec.aircraft} has no max_bank_deg: ArduPlane's default"
    else:
        degrees = math.degrees(bank)
        source = f"envelope {spec.aircraft} max_bank_deg (contract/envelopes.toml): the guidance banks no further"
    if version.roll_units_per_deg != 1.0:
        source += f"; in centidegrees ({degrees:g} deg x 100)"
    return Parameter(version.roll_limit, round(degrees * version.roll_units_per_deg, 6), source)


def _stream_rates(mission: Mission, version: ArduPlaneVersion, channel: int) -> tuple[Parameter, ...]:
    wanted_hz = mission.rates.telemetry_hz
    rate_hz = min(math.ceil(wanted_hz - 1e-9), MAX_STREAM_RATE_HZ)
    how = "" if rate_hz == wanted_hz else (
        " (rounded up to whole Hz)" if rate_hz > wanted_hz else f" (ArduPlane's largest, {MAX_STREAM_RATE_HZ} Hz)")
    return tuple(
        Parameter(version.stream_rate(channel, group), float(rate_hz),
                  f"[rates] telemetry_hz {wanted_hz:g} Hz{how}: {', '.join(messages)} on MAVLink channel {channel}")
        for group, messages in STREAM_GROUPS.items()
    )


def _failsafe(mission: Mission) -> tuple[Parameter, ...]:
    timeout = mission.sitl.failsafe_timeout_s
    low, high = LONG_TIMEOUT_RANGE_S
    long_timeout = min(max(timeout, low), high)
    clamped = "" if long_timeout == timeout else f" ({timeout:g} s is outside ArduPlane's {low:g}..{high:g} s)"
    return (
        Parameter("FS_GCS_ENABL", GCS_FAILSAFE_OFF,
                  "no GCS failsafe: the mission's link failsafe is GUIDED flying on its own (see GUIDED_TIMEOUT), "
                  "and ArduPlane's watches SYSID_MYGCS's HEARTBEAT, a ground station's, not the guidance's"),
        Parameter("FS_SHORT_ACTN", NO_MODE_CHANGE,
                  "short failsafe: no mode change in GUIDED, so the guidance flies the aircraft again when it is back"),
        Parameter("FS_LONG_ACTN", NO_MODE_CHANGE,
                  "long failsafe: continue in GUIDED (an RTL would take the aircraft out of the formation for good)"),
        Parameter("FS_LONG_TIMEOUT", long_timeout,
                  f"[sitl] failsafe_timeout_s {timeout:g} s{clamped}: the silence after which the mission's "
                  "aircraft fly on their own"),
    )


def _guided_timeout(mission: Mission, version: ArduPlaneVersion) -> Parameter | str:
    timeout = mission.sitl.failsafe_timeout_s
    if version.guided_timeout is None:
        note = (f"GUIDED_TIMEOUT: not a parameter in ArduPlane {version.name}: a forced roll holds a fixed "
                f"{GUIDED_TIMEOUT_S:g} s after the last SET_ATTITUDE_TARGET (ArduPlane/mode_guided.cpp)")
        if timeout != GUIDED_TIMEOUT_S:
            note += (f"\nthe mission's [sitl] failsafe_timeout_s is {timeout:g} s: this firmware flies "
                     f"{GUIDED_TIMEOUT_S:g} s whatever it says (ArduPlane master has the parameter)")
        return note
    low, high = GUIDED_TIMEOUT_RANGE_S
    outside = "" if low <= timeout <= high else f" (outside ArduPlane's documented {low:g}..{high:g} s)"
    return Parameter(version.guided_timeout, timeout,
                     f"[sitl] failsafe_timeout_s {timeout:g} s{outside}: seconds a forced roll holds after the "
                     "last SET_ATTITUDE_TARGET, then GUIDED navigation resumes")
