"""ArduPlane's parameter names per firmware version, for the few parameters a formation
needs, and the stream groups that carry the messages the guidance reads.

What changed between versions (repository ArduPilot/ardupilot):

- 4.5 renamed the limits into SI units (ArduPlane/Parameters.cpp): ``LIM_ROLL_CD``
  (centidegrees) became ``ROLL_LIMIT_DEG`` (degrees), ``ARSPD_FBW_MIN`` and
  ``ARSPD_FBW_MAX`` became ``AIRSPEED_MIN`` and ``AIRSPEED_MAX`` (m/s both), and
  ``TRIM_ARSPD_CM`` (cm/s) became ``AIRSPEED_CRUISE`` (m/s).
- master (4.7 in development) moved the system id and the stream rates out of ArduPlane
  into the GCS library: ArduPlane/Parameters.cpp keeps "SYSID_THISMAV was here" and "SR0
  through SR6 were here" and registers ``GOBJECT(_gcs, "MAV", GCS)``.
  libraries/GCS_MAVLink/GCS.cpp then names the system id ``MAV_SYSID`` (``_SYSID``) and
  each MAVLink channel's group ``MAV1_`` .. (``_chan[0]`` is group "1"), so channel n's
  rates are ``MAV{n+1}_*``; before, they were ``SR{n}_*`` (``chan_parameters[n]``).
- master adds ``GUIDED_TIMEOUT`` (ParametersG2, s, default 3, range 0..10): the seconds a
  forced roll holds after the last SET_ATTITUDE_TARGET. 4.4 to 4.6 hold a fixed 3 s
  (``ModeGuided::update`` in ArduPlane/mode_guided.cpp, ``< 3000`` ms).

Stream groups (``STREAM_*_msgs`` in ArduPlane/GCS_Mavlink.cpp, from master in
libraries/GCS_MAVLink/GCS_MAVLink_Parameters.cpp; the same in every version here):
POSITION holds GLOBAL_POSITION_INT and LOCAL_POSITION_NED, EXTRA1 ATTITUDE, EXTRA2
VFR_HUD, EXTRA3 WIND (with AHRS, SYSTEM_TIME, BATTERY_STATUS and others). The rates are
whole hertz, 0 to 50 (``@Range: 0 50``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

#: ArduPlane's ROLL_LIMIT_DEG default (ArduPlane/config.h), for an envelope without a bank limit.
DEFAULT_ROLL_LIMIT_DEG = 45.0
#: The largest stream rate a stream-group parameter takes, Hz (``@Range: 0 50``).
MAX_STREAM_RATE_HZ = 50
#: Stream group (the parameter's suffix) -> the messages the guidance reads from it.
STREAM_GROUPS: dict[str, tuple[str, ...]] = {
    "POSITION": ("LOCAL_POSITION_NED", "GLOBAL_POSITION_INT"),
    "EXTRA1": ("ATTITUDE",),
    "EXTRA2": ("VFR_HUD",),
    "EXTRA3": ("WIND",),
}


@dataclass(frozen=True)
class ArduPlaneVersion:
    """The names one ArduPlane version gives the formation's parameters.

    roll_limit: the bank limit's name; roll_units_per_deg: its value per degree (1 for
    ROLL_LIMIT_DEG, 100 for LIM_ROLL_CD). cruise_units_per_mps: the cruise airspeed's value
    per m/s (1 for AIRSPEED_CRUISE, 100 for TRIM_ARSPD_CM). guided_timeout: the name of the
    forced-roll timeout, None where the firmware holds a fixed
    :data:`~contract.wire.arduplane.GUIDED_TIMEOUT_S`.
    stream_prefix_offset: what is added to a MAVLink channel's index in its stream group's
    name (0 for SR0_, 1 for MAV1_).
    """

    name: str
    system_id: str
    stream_prefix: str
    stream_prefix_offset: int
    roll_limit: str
    roll_units_per_deg: float
    airspeed_min: str
    airspeed_max: str
    airspeed_cruise: str
    cruise_units_per_mps: float
    guided_timeout: str | None

    def stream_rate(self, channel: int, group: str) -> str:
        """The name of MAVLink channel ``channel``'s rate of stream ``group`` (e.g. SR1_POSITION)."""
        return f"{self.stream_prefix}{channel + self.stream_prefix_offset}_{group}"


_V4_6 = ArduPlaneVersion(
    "4.6", system_id="SYSID_THISMAV", stream_prefix="SR", stream_prefix_offset=0,
    roll_limit="ROLL_LIMIT_DEG", roll_units_per_deg=1.0, airspeed_min="AIRSPEED_MIN", airspeed_max="AIRSPEED_MAX",
    airspeed_cruise="AIRSPEED_CRUISE", cruise_units_per_mps=1.0, guided_timeout=None,
)
#: The versions known, oldest first.
VERSIONS: dict[str, ArduPlaneVersion] = {
    "4.4": replace(
        _V4_6, name="4.4", roll_limit="LIM_ROLL_CD", roll_units_per_deg=100.0, airspeed_min="ARSPD_FBW_MIN",
        airspeed_max="ARSPD_FBW_MAX", airspeed_cruise="TRIM_ARSPD_CM", cruise_units_per_mps=100.0,
    ),
    "4.5": replace(_V4_6, name="4.5"),
    "4.6": _V4_6,
    "master": replace(
        _V4_6, name="master", system_id="MAV_SYSID", stream_prefix="MAV", stream_prefix_offset=1,
        guided_timeout="GUIDED_TIMEOUT",
    ),
}
#: The latest stable release.
LATEST_STABLE = "4.6"


def arduplane_version(text: str) -> ArduPlaneVersion:
    """The version named ``text``: a known major.minor ("4.6"), a release of it ("4.6.2",
    "4.6.x") or "master"; ValueError naming the known ones for any other."""
    key = text.strip().lower()
    parts = key.split(".")
    if len(parts) == 3 and (parts[2] == "x" or parts[2].isdigit()):
        key = ".".join(parts[:2])
    if key not in VERSIONS:
        known = ", ".join(VERSIONS)
        raise ValueError(f"unknown ArduPlane version {text!r}; known: {known} (a release such as 4.6.2 "
                         "is its major.minor)")
    return VERSIONS[key]
