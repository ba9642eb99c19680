"""Parameters under ArduPlane's names: values from the envelope, and what PARAM_SET may
change (sitl/arduplane/parameters.py gives each one's source)."""

import math

import pytest

from contract import UNBOUNDED_UNICYCLE, envelope_for
from contract.wire import mavlink
from sitl.arduplane import INT16, Parameters, ParamSpec, arduplane_parameters

C172 = envelope_for("c172p")


def c172_parameters(cruise_mps=42.0):
    return Parameters(arduplane_parameters(3, C172, cruise_mps, 1.0))


def test_the_values_come_from_the_envelope_and_arduplanes_defaults():
    params = c172_parameters()
    # contract/envelopes.toml: c172p 30..65 m/s, 45 deg, stall 25 m/s, climb 3 m/s
    expected = {
        "SYSID_THISMAV": 3.0, "ROLL_LIMIT_DEG": 45.0, "AIRSPEED_MIN": 30.0, "AIRSPEED_MAX": 65.0,
        "AIRSPEED_CRUISE": 42.0, "AIRSPEED_STALL": 25.0, "TECS_CLMB_MAX": 3.0, "GUIDED_TIMEOUT": 1.0,
        # ArduPlane's defaults (Parameters.cpp, config.h)
        "PTCH_LIM_MAX_DEG": 20.0, "PTCH_LIM_MIN_DEG": -25.0, "WP_LOITER_RAD": 60.0, "RTL_RADIUS": 0.0,
        "RTL_ALTITUDE": 100.0, "GUIDED_P": 5000.0,
        # the bridge's own defaults (the module docstring says why)
        "NAVL1_LIM_BANK": 30.0, "STALL_PREVENTION": 0.0,
    }
    assert {name: params[name] for name in params.names} == pytest.approx(expected)
    assert all(len(name) <= 16 for name in params.names)


def test_an_envelope_without_bank_limit_takes_arduplanes_roll_limit():
    params = Parameters(arduplane_parameters(1, UNBOUNDED_UNICYCLE, 0.06, 3.0))
    assert params["ROLL_LIMIT_DEG"] == 45.0
    assert (params["AIRSPEED_MIN"], params["AIRSPEED_CRUISE"], params["AIRSPEED_MAX"]) == (0.0, 0.06, 1e6)
    assert params.set("ROLL_LIMIT_DEG", 80.0)  # up to 90 when the envelope has no limit


def test_cruise_is_kept_within_the_airspeed_limits():
    assert c172_parameters(cruise_mps=20.0)["AIRSPEED_CRUISE"] == 30.0


@pytest.mark.parametrize(("name", "value", "stored"), [
    ("ROLL_LIMIT_DEG", 30.0, True),
    ("ROLL_LIMIT_DEG", 50.0, False),  # beyond the c172p's 45 deg
    ("AIRSPEED_MAX", 60.0, True),
    ("AIRSPEED_MAX", 70.0, False),  # beyond the envelope
    ("AIRSPEED_MIN", 45.0, False),  # above AIRSPEED_CRUISE (42)
    ("AIRSPEED_CRUISE", 50.0, True),
    ("AIRSPEED_STALL", 20.0, False),  # read-only: the aircraft's
    ("SYSID_THISMAV", 7.0, False),  # read-only: the bridge never reboots
    ("GUIDED_TIMEOUT", 10.0, True),
    ("GUIDED_TIMEOUT", 11.0, False),  # ArduPlane's range is 0..10 s
    ("WP_LOITER_RAD", -250.7, True),
    ("NO_SUCH_PARAM", 1.0, None),
    ("ROLL_LIMIT_DEG", math.nan, None),
])
def test_param_set(name, value, stored):
    params = c172_parameters()
    before = dict(params.values)
    assert params.set(name, value) is stored
    if stored:
        assert params[name] == (math.trunc(value) if name == "WP_LOITER_RAD" else value)
    else:
        assert params.values == before


def test_param_value_messages():
    params = c172_parameters()
    listed = params.value_message("WP_LOITER_RAD", params.index_of("WP_LOITER_RAD"))
    assert (listed.param_id, listed.param_value, listed.param_type) == ("WP_LOITER_RAD", 60.0, INT16)
    assert listed.param_count == len(params) and listed.param_index == params.names.index("WP_LOITER_RAD")
    echo = params.value_message("ROLL_LIMIT_DEG")
    assert echo.param_index == 0xFFFF  # ArduPilot echoes a set with index -1
    assert echo.param_type == mavlink.MAV_PARAM_TYPE_REAL32
    assert params.index_of("NO_SUCH_PARAM") is None


def test_specs_are_checked():
    with pytest.raises(ValueError, match="16 characters"):
        ParamSpec("A_NAME_LONGER_THAN_16", 1.0)
    with pytest.raises(ValueError, match="repeat"):
        Parameters([ParamSpec("A", 1.0), ParamSpec("A", 2.0)])
