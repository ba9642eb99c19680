"""ArduPlane parameter files: every key under the names of each version, read back the way
MAVProxy reads a file (pymavlink's mavparm.MAVParmDict.load), values from the mission and
contract/envelopes.toml, GUIDED_TIMEOUT on master only, and the version names refused."""

import copy
import math

import pytest
from mission_tables import BASE
from pymavlink.mavparm import MAVParmDict

from contract import envelope_for
from contract.wire import VERSIONS, arduplane_version
from guidance.mission import load_mission, parse_mission
from guidance.parameters import NotAnArduPlaneError, parameter_file

from helpers import REPO_ROOT

MISSIONS = REPO_ROOT / "missions"
FAILSAFE_KEYS = {"FS_GCS_ENABL", "FS_SHORT_ACTN", "FS_LONG_ACTN", "FS_LONG_TIMEOUT"}
#: Each version's names (ArduPlane/Parameters.cpp of that version; master's system id and
#: stream groups from libraries/GCS_MAVLink/GCS.cpp), the streams on MAVLink channel 1.
EXPECTED_KEYS = {
    "4.4": {"SYSID_THISMAV", "ARSPD_FBW_MIN", "ARSPD_FBW_MAX", "TRIM_ARSPD_CM", "LIM_ROLL_CD",
            "SR1_POSITION", "SR1_EXTRA1", "SR1_EXTRA2", "SR1_EXTRA3"} | FAILSAFE_KEYS,
    "4.5": {"SYSID_THISMAV", "AIRSPEED_MIN", "AIRSPEED_MAX", "AIRSPEED_CRUISE", "ROLL_LIMIT_DEG",
            "SR1_POSITION", "SR1_EXTRA1", "SR1_EXTRA2", "SR1_EXTRA3"} | FAILSAFE_KEYS,
    "4.6": {"SYSID_THISMAV", "AIRSPEED_MIN", "AIRSPEED_MAX", "AIRSPEED_CRUISE", "ROLL_LIMIT_DEG",
            "SR1_POSITION", "SR1_EXTRA1", "SR1_EXTRA2", "SR1_EXTRA3"} | FAILSAFE_KEYS,
    "master": {"MAV_SYSID", "AIRSPEED_MIN", "AIRSPEED_MAX", "AIRSPEED_CRUISE", "ROLL_LIMIT_DEG",
               "MAV2_POSITION", "MAV2_EXTRA1", "MAV2_EXTRA2", "MAV2_EXTRA3", "GUIDED_TIMEOUT"} | FAILSAFE_KEYS,
}


def read_back(text, tmp_path, capsys):
    """The file's parameters as MAVProxy's reader (mavparm.MAVParmDict.load) takes them;
    it prints "Invalid line" for a line it cannot read, so its output is returned too."""
    path = tmp_path / "read_back.parm"
    path.write_text(text, encoding="utf-8")
    capsys.readouterr()
    parameters = MAVParmDict()
    assert parameters.load(str(path))
    return dict(parameters), capsys.readouterr().out


def mission_with(mutate):
    data = copy.deepcopy(BASE)
    mutate(data)
    return parse_mission(data, "m.toml")


@pytest.mark.parametrize("version", sorted(EXPECTED_KEYS))
def test_the_file_has_every_key_of_its_version_and_mavproxy_reads_every_line(version, tmp_path, capsys):
    mission = load_mission(MISSIONS / "circle_c172p.toml")
    text = parameter_file(mission, "left", arduplane_version(version), channel=1).text()
    values, said = read_back(text, tmp_path, capsys)
    assert set(values) == EXPECTED_KEYS[version]
    assert "Invalid line" not in said and f"Loaded {len(EXPECTED_KEYS[version])} parameters" in said


def test_every_value_has_a_comment_above_it_saying_where_it_comes_from():
    mission = load_mission(MISSIONS / "circle_c172p.toml")
    lines = parameter_file(mission, "lead", VERSIONS["4.6"], channel=1).text().splitlines()
    keyed = [i for i, line in enumerate(lines) if line and not line.startswith("#")]
    assert len(keyed) == len(EXPECTED_KEYS["4.6"])
    for i in keyed:
        assert lines[i - 1].startswith("# ") and len(lines[i - 1]) > 10, lines[i]
    assert "min_airspeed_mps" in lines[lines.index("AIRSPEED_MIN 30") - 1]


@pytest.mark.parametrize(("version", "key"), [("4.6", "SYSID_THISMAV"), ("master", "MAV_SYSID")])
def test_the_system_id_is_the_missions_for_each_vehicle(version, key, tmp_path, capsys):
    mission = load_mission(MISSIONS / "circle_c172p.toml")
    for vehicle in ("lead", "left", "right"):
        values, _ = read_back(parameter_file(mission, vehicle, VERSIONS[version], 1).text(), tmp_path, capsys)
        assert values[key] == mission.system_id(vehicle)
    assert [mission.system_id(v) for v in ("lead", "left", "right")] == [1, 2, 3]  # file order, index + 1


def test_limits_come_from_the_envelope_and_the_cruise_from_the_vehicles_airspeed(tmp_path, capsys):
    mission = load_mission(MISSIONS / "j3cub_circle.toml")
    cub = envelope_for("J3Cub")
    values, _ = read_back(parameter_file(mission, "right", VERSIONS["4.6"], 1).text(), tmp_path, capsys)
    assert values["AIRSPEED_MIN"] == cub.min_airspeed_mps
    assert values["AIRSPEED_MAX"] == cub.max_airspeed_mps
    assert values["ROLL_LIMIT_DEG"] == pytest.approx(math.degrees(cub.max_bank_rad), abs=1e-6)  # 40 deg, rounded
    assert values["AIRSPEED_CRUISE"] == mission.vehicle("right").airspeed_mps


def test_version_4_4_writes_the_roll_limit_in_centidegrees_and_the_cruise_in_cm_per_s(tmp_path, capsys):
    mission = load_mission(MISSIONS / "j3cub_circle.toml")
    cub = envelope_for("J3Cub")
    values, _ = read_back(parameter_file(mission, "right", VERSIONS["4.4"], 1).text(), tmp_path, capsys)
    assert values["LIM_ROLL_CD"] == pytest.approx(100.0 * math.degrees(cub.max_bank_rad), abs=1e-4)
    assert values["TRIM_ARSPD_CM"] == 100.0 * mission.vehicle("right").airspeed_mps
    assert (values["ARSPD_FBW_MIN"], values["ARSPD_FBW_MAX"]) == (cub.min_airspeed_mps, cub.max_airspeed_mps)


def test_stream_rates_are_the_telemetry_rate_rounded_up_to_whole_hertz(tmp_path, capsys):
    mission = mission_with(lambda d: d.update(rates={"guidance_hz": 30.0, "telemetry_hz": 7.5}))
    values, _ = read_back(parameter_file(mission, "w1", VERSIONS["4.6"], 1).text(), tmp_path, capsys)
    assert {values[f"SR1_{g}"] for g in ("POSITION", "EXTRA1", "EXTRA2", "EXTRA3")} == {8.0}


@pytest.mark.parametrize(("version", "expected"), [("4.6", "SR2_POSITION"), ("master", "MAV3_POSITION")])
def test_the_channel_option_names_the_stream_group(version, expected):
    # channel n is SRn_ up to 4.6 and MAV(n+1)_ on master (GCS.cpp: _chan[0] is group "1")
    mission = load_mission(MISSIONS / "circle_c172p.toml")
    assert expected in parameter_file(mission, "lead", VERSIONS[version], channel=2).values()


def test_the_failsafe_keeps_guided_and_takes_its_timeout_from_the_mission(tmp_path, capsys):
    mission = mission_with(lambda d: d.update(sitl={"failsafe_timeout_s": 1.5}))
    values, _ = read_back(parameter_file(mission, "w2", VERSIONS["master"], 1).text(), tmp_path, capsys)
    assert (values["FS_GCS_ENABL"], values["FS_SHORT_ACTN"], values["FS_LONG_ACTN"]) == (0, 0, 0)
    assert values["FS_LONG_TIMEOUT"] == 1.5
    assert values["GUIDED_TIMEOUT"] == 1.5


def test_a_long_timeout_below_arduplanes_range_is_raised_to_its_floor(tmp_path, capsys):
    mission = mission_with(lambda d: d.update(sitl={"failsafe_timeout_s": 0.5}))
    values, _ = read_back(parameter_file(mission, "w2", VERSIONS["4.6"], 1).text(), tmp_path, capsys)
    assert values["FS_LONG_TIMEOUT"] == 1.0  # @Range: 1 300


@pytest.mark.parametrize("version", ["4.4", "4.5", "4.6"])
def test_guided_timeout_is_a_comment_where_the_firmware_fixes_it_at_3_s(version):
    mission = mission_with(lambda d: d.update(sitl={"failsafe_timeout_s": 1.5}))
    written = parameter_file(mission, "w1", VERSIONS[version], 1)
    assert "GUIDED_TIMEOUT" not in written.values()
    mentions = [line for line in written.text().splitlines() if "GUIDED_TIMEOUT" in line]
    assert mentions and all(line.startswith("# ") for line in mentions)
    note = next(line for line in mentions if line.startswith("# GUIDED_TIMEOUT:"))
    assert "fixed 3 s" in note and "mode_guided.cpp" in note
    assert "failsafe_timeout_s is 1.5 s" in written.text()


def test_a_mission_at_the_fixed_timeout_gets_no_mismatch_warning():
    mission = load_mission(MISSIONS / "circle_c172p.toml")  # failsafe_timeout_s: its 3 s default
    assert "whatever it says" not in parameter_file(mission, "lead", VERSIONS["4.6"], 1).text()


@pytest.mark.parametrize(("text", "name"), [("4.6", "4.6"), ("4.6.2", "4.6"), ("4.6.x", "4.6"), ("MASTER", "master"),
                                            ("4.4", "4.4"), ("4.5.7", "4.5")])
def test_version_names_and_releases_map_to_a_known_version(text, name):
    assert arduplane_version(text).name == name


@pytest.mark.parametrize("text", ["4.3", "5.0", "latest", "4.6.two", ""])
def test_an_unknown_version_names_the_known_ones(text):
    with pytest.raises(ValueError, match=r"known: 4\.4, 4\.5, 4\.6, master"):
        arduplane_version(text)


def test_a_unicycle_and_an_unknown_vehicle_and_a_negative_channel_are_refused():
    unicycles = load_mission(MISSIONS / "paper_example.toml")
    with pytest.raises(NotAnArduPlaneError, match="unicycle"):
        parameter_file(unicycles, "v1", VERSIONS["4.6"], 1)
    mission = load_mission(MISSIONS / "circle_c172p.toml")
    with pytest.raises(KeyError):
        parameter_file(mission, "nobody", VERSIONS["4.6"], 1)
    with pytest.raises(ValueError, match="channel"):
        parameter_file(mission, "lead", VERSIONS["4.6"], -1)
