"""Each hosted system's parameters, under ArduPlane's names, for what the bridge models.

Names, units and defaults follow ArduPlane/Parameters.cpp (4.5+ names) and
ArduPlane/config.h, with the bridge's values where the simulated aircraft sets them:

- SYSID_THISMAV: the system id (read-only here: the bridge never reboots).
- ROLL_LIMIT_DEG: the envelope's bank limit (45, ArduPlane's default, for an envelope
  without one); PTCH_LIM_MAX_DEG 20, PTCH_LIM_MIN_DEG -25 (config.h PITCH_MAX, PITCH_MIN).
- AIRSPEED_MIN, AIRSPEED_MAX: the envelope's commanded airspeed limits; AIRSPEED_CRUISE:
  the airspeed the vehicle was trimmed at; AIRSPEED_STALL: the envelope's stall speed
  (read-only); TECS_CLMB_MAX: the envelope's climb-rate limit (read-only; 5 without one).
- GUIDED_TIMEOUT: seconds a forced attitude holds after the last SET_ATTITUDE_TARGET
  (ParametersG2, default 3, range 0..10); the bridge starts it at its configured timeout.
- GUIDED_P: the GUIDED_CHANGE_HEADING controller's gain, 5000 centidegrees of bank per
  radian (``guidedHeading`` in ArduPlane/Parameters.h).
- WP_LOITER_RAD 60 m (negative: counter-clockwise), RTL_RADIUS 0 (0: WP_LOITER_RAD),
  RTL_ALTITUDE 100 m above home (-1: the altitude at the switch).
- NAVL1_LIM_BANK: loiter circles are widened to what the aircraft flies at its target
  airspeed within this bank (``AP_L1_Control::loiter_radius``). ArduPlane's default is 0
  (no widening); the bridge's is two thirds of the roll limit, so that WP_LOITER_RAD's
  60 m default gives a circle a c172p can fly. 0 turns the widening off.
- STALL_PREVENTION: ``Plane::update_load_factor``'s bank limit at low airspeed. ArduPlane's
  default is 1; the bridge's is 0, the envelope's minimum airspeed being the simulated
  aircraft's protection. 1 turns it on.

PARAM_SET follows ``GCS_MAVLINK::handle_param_set`` (libraries/GCS_MAVLink/GCS_Param.cpp):
an unknown name or a value that is not finite is ignored; a read-only parameter, or a
value the simulated aircraft cannot fly, is refused with "Param write denied (NAME)" and
the unchanged value; any other is stored and echoed in PARAM_VALUE. Values are kept in
double precision; integer parameters are truncated as ArduPilot stores them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from contract import Envelope
from contract.wire import DEFAULT_ROLL_LIMIT_DEG, mavlink

REAL32 = mavlink.MAV_PARAM_TYPE_REAL32
INT8 = mavlink.MAV_PARAM_TYPE_INT8
INT16 = mavlink.MAV_PARAM_TYPE_INT16
_INTEGER_TYPES = frozenset({INT8, INT16})
#: The bridge's NAVL1_LIM_BANK default, as a fraction of the roll limit.
LOITER_BANK_FRACTION = 2.0 / 3.0
#: TECS_CLMB_MAX's ArduPlane default, for an envelope without a climb limit.
DEFAULT_CLIMB_MAX_MPS = 5.0


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: its name (at most 16 characters), default value, MAV_PARAM_TYPE,
    the closed range PARAM_SET may put it in, and whether it may be set at all."""

    name: str
    value: float
    param_type: int = REAL32
    low: float = -math.inf
    high: float = math.inf
    read_only: bool = False

    def __post_init__(self) -> None:
        if not (0 < len(self.name) <= 16):
            raise ValueError(f"parameter names have 1 to 16 characters, got {self.name!r}")


def arduplane_parameters(
    system_id: int, envelope: Envelope, cruise_mps: float, guided_timeout_s: float
) -> list[ParamSpec]:
    """The parameters of system ``system_id`` flying within ``envelope`` (module docstring)."""
    bank_max_deg = 90.0 if envelope.max_bank_rad is None else math.degrees(envelope.max_bank_rad)
    roll_deg = DEFAULT_ROLL_LIMIT_DEG if envelope.max_bank_rad is None else bank_max_deg
    low, high = envelope.min_airspeed_mps, envelope.max_airspeed_mps
    climb = DEFAULT_CLIMB_MAX_MPS if envelope.max_climb_rate_mps is None else envelope.max_climb_rate_mps
    return [
        ParamSpec("SYSID_THISMAV", float(system_id), INT16, read_only=True),
        ParamSpec("ROLL_LIMIT_DEG", roll_deg, low=0.0, high=bank_max_deg),
        ParamSpec("PTCH_LIM_MAX_DEG", 20.0, low=0.0, high=90.0),
        ParamSpec("PTCH_LIM_MIN_DEG", -25.0, low=-90.0, high=0.0),
        ParamSpec("AIRSPEED_MIN", low, low=low, high=high),
        ParamSpec("AIRSPEED_MAX", high, low=low, high=high),
        ParamSpec("AIRSPEED_CRUISE", min(max(cruise_mps, low), high), low=low, high=high),
        ParamSpec("AIRSPEED_STALL", envelope.stall_airspeed_mps, read_only=True),
        ParamSpec("TECS_CLMB_MAX", climb, read_only=True),
        ParamSpec("GUIDED_TIMEOUT", guided_timeout_s, low=0.0, high=max(10.0, guided_timeout_s)),
        ParamSpec("GUIDED_P", 5000.0, low=0.0, high=1e6),
        ParamSpec("WP_LOITER_RAD", 60.0, INT16, low=-32767, high=32767),
        ParamSpec("RTL_RADIUS", 0.0, INT16, low=-32767, high=32767),
        ParamSpec("RTL_ALTITUDE", 100.0, low=-1.0, high=envelope.max_altitude_m),
        ParamSpec("NAVL1_LIM_BANK", LOITER_BANK_FRACTION * roll_deg, low=0.0, high=bank_max_deg),
        ParamSpec("STALL_PREVENTION", 0.0, INT8, low=0.0, high=1.0),
    ]


class Parameters:
    """The values of one system's parameters, in the order of their specs (the PARAM_VALUE
    index). ``values[name]`` is read by the autopilot every tick."""

    def __init__(self, specs: Sequence[ParamSpec]) -> None:
        self.specs = list(specs)
        self.names = [spec.name for spec in self.specs]
        if len(set(self.names)) != len(self.names):
            raise ValueError(f"parameter names repeat: {self.names}")
        self._by_name = {spec.name: spec for spec in self.specs}
        self.values = {spec.name: spec.value for spec in self.specs}

    def __getitem__(self, name: str) -> float:
        return self.values[name]

    def __contains__(self, name: object) -> bool:
        return name in self._by_name

    def __len__(self) -> int:
        return len(self.specs)

    def set(self, name: str, value: float) -> bool | None:
        """Store ``value``: True when stored, False when refused, None when ignored
        (an unknown name or a value that is not finite)."""
        spec = self._by_name.get(name)
        if spec is None or not math.isfinite(value):
            return None
        if spec.param_type in _INTEGER_TYPES:
            value = float(math.trunc(value))
        if spec.read_only or not spec.low <= value <= spec.high or not self._consistent(name, value):
            return False
        self.values[name] = value
        return True

    def _consistent(self, name: str, value: float) -> bool:
        """The airspeeds keep AIRSPEED_MIN <= AIRSPEED_CRUISE <= AIRSPEED_MAX, MIN < MAX."""
        speeds = {key: self.values[key] for key in ("AIRSPEED_MIN", "AIRSPEED_CRUISE", "AIRSPEED_MAX")}
        if name not in speeds:
            return True
        speeds[name] = value
        low, cruise, high = speeds["AIRSPEED_MIN"], speeds["AIRSPEED_CRUISE"], speeds["AIRSPEED_MAX"]
        return low <= cruise <= high and low < high

    def value_message(self, name: str, index: int | None = None) -> mavlink.MAVLink_param_value_message:
        """PARAM_VALUE of ``name``; ``index`` None (a PARAM_SET echo) is sent as -1, as ArduPilot does."""
        spec = self._by_name[name]
        wire_index = 0xFFFF if index is None else index
        return mavlink.MAVLink_param_value_message(
            name.encode("ascii"), self.values[name], spec.param_type, len(self.specs), wire_index
        )

    def index_of(self, name: str) -> int | None:
        """The index of ``name``; None when there is no such parameter."""
        return self.names.index(name) if name in self._by_name else None
