"""Mission files: every kind of mistake gets its own error naming the file, the key path
and what was expected, all problems at once, and never a traceback from the CLI."""

import copy
import math
import subprocess
import sys

import pytest
from mission_tables import BASE

from contract import DEFAULT_HOME, Clock
from guidance.law import FormationType, Offset, Saturation, TrackerGains, adjoint_velocity
from guidance.mission import MissionError, Rates, SitlSettings
from guidance.motion import WindSource
from sitl.cli import main
from sitl.mission import load_mission, parse_mission

from helpers import REPO_ROOT

ROOT = REPO_ROOT



def problems(mutate) -> list[tuple[str, str]]:
    data = copy.deepcopy(BASE)
    mutate(data)
    with pytest.raises(MissionError) as info:
        parse_mission(data, "m.toml")
    assert str(info.value).startswith("m.toml: ")
    return info.value.problems


def only(mutate) -> tuple[str, str]:
    found = problems(mutate)
    assert len(found) == 1, found
    return found[0]


def test_the_base_mission_is_valid():
    mission = parse_mission(copy.deepcopy(BASE), "m.toml")
    assert [v.name for v in mission.vehicles] == ["lead", "w1", "w2"]
    assert mission.classification.kind is FormationType.STRICT
    assert mission.system_id("w2") == 3


def test_wrong_type():
    key, why = only(lambda d: d["mission"].__setitem__("duration_s", "long"))
    assert key == "mission.duration_s" and why == "expected a number, got a string"


def test_unknown_key():
    key, why = only(lambda d: d["vehicles"][1].__setitem__("wingspan_m", 11.0))
    assert key == "vehicles[1].wingspan_m" and why.startswith("unknown key (expected one of:")


def test_missing_key():
    key, why = only(lambda d: d["gains"].pop("k1_mps"))
    assert key == "gains.k1_mps" and "missing key" in why


def test_unknown_parent():
    key, why = only(lambda d: d["vehicles"][2].__setitem__("parent", "ghost"))
    assert key == "vehicles[2].parent" and "'ghost' is not a vehicle" in why


def test_cycle():
    def mutate(d):
        d["vehicles"][1]["parent"] = "w2"

    found = problems(mutate)
    assert any("cycle" in why for _, why in found)


def test_duplicate_name():
    found = problems(lambda d: d["vehicles"][2].__setitem__("name", "w1"))
    assert any("used by more than one vehicle" in why for _, why in found)


def test_unknown_aircraft():
    key, why = only(lambda d: d["vehicles"][1].__setitem__("aircraft", "concorde"))
    assert key == "vehicles[1].aircraft" and "unknown aircraft 'concorde'" in why and "c172p" in why


@pytest.mark.parametrize("key_path", [("mission", "duration_s"), ("rates", "guidance_hz")])
def test_non_positive_duration_or_rate(key_path):
    table, key = key_path

    def mutate(d):
        d.setdefault(table, {})[key] = 0.0

    k, why = problems(mutate)[0]
    assert k == f"{table}.{key}" and why == "expected a positive number, got 0"


def test_rates_must_divide():
    key, why = only(lambda d: d.__setitem__("rates", {"physics_hz": 120.0, "guidance_hz": 50.0}))
    assert key == "rates.guidance_hz" and "whole fraction" in why


def test_singular_task():
    # x_bar = 0, y_bar = v0/omega0: the turn centre (remark after Prop 2)
    radius = 45.0 / (4.0 * 3.141592653589793 / 180.0)

    def mutate(d):
        d["vehicles"][1]["offset_m"] = [0.0, radius]

    key, why = problems(mutate)[0]
    assert key == "vehicles[1].offset_m" and why.startswith("singular task")


def test_follower_outside_the_envelope():
    # the commanded airspeed lies within k1 of v_tilde (remark after Theorem 1), so
    # v_min + k1 <= v_tilde <= v_max - k1 must hold over the profile
    found = problems(lambda d: d["gains"].__setitem__("k1_mps", 20.0))
    assert [k for k, _ in found] == ["vehicles[1].offset_m", "vehicles[2].offset_m"]
    assert all("leaves the c172p envelope" in why for _, why in found)


def test_every_problem_is_reported_at_once():
    def mutate(d):
        d["mission"]["duration_s"] = -1.0
        d["gains"]["saturation"] = "cubic"
        d["vehicles"][2]["parent"] = "ghost"
        d["vehicles"][1]["aircraft"] = "concorde"

    keys = {k for k, _ in problems(mutate)}
    assert {"mission.duration_s", "gains.saturation", "vehicles[2].parent", "vehicles[1].aircraft"} <= keys


def test_virtual_leader():
    def mutate(d):
        d["leader"].update({"virtual": True, "name": "ref", "heading_deg": 90.0})
        d["vehicles"][0]["parent"] = "ref"
        d["vehicles"][0]["offset_m"] = [0.0, 0.0]

    data = copy.deepcopy(BASE)
    mutate(data)
    mission = parse_mission(data, "m.toml")
    assert mission.virtual_root is not None and mission.tree.root.name == "ref"
    assert [v.name for v in mission.vehicles] == ["lead", "w1", "w2"]


def test_bad_toml_and_missing_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[mission\nname = 1")
    with pytest.raises(MissionError, match=r"bad.toml: not valid TOML"):
        load_mission(bad)
    with pytest.raises(MissionError, match=r"nope.toml: cannot read the file"):
        load_mission(tmp_path / "nope.toml")


def test_cli_reports_without_a_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[mission]\nduration_s = "x"\n')
    result = subprocess.run(
        [sys.executable, "-m", "sitl.cli", "validate", str(bad)], capture_output=True, text=True, cwd=ROOT, check=False
    )
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert f"{bad}: mission.duration_s: expected a number, got a string" in result.stderr
    assert f"{bad}: gains: missing table" in result.stderr


@pytest.mark.parametrize("path", sorted((ROOT / "missions").glob("*.toml")))
def test_shipped_missions_validate(path):
    assert load_mission(path).name


def test_a_repeated_name_is_reported_once_at_the_vehicle_that_repeats_it():
    found = problems(lambda d: d["vehicles"][2].__setitem__("name", "w1"))
    assert found == [
        ("vehicles[2].name", "'w1' is already used by vehicles[1]: no name may be used by more than one vehicle")
    ]


def test_a_repeated_leader_name_gives_only_the_repeat():
    found = problems(lambda d: d["vehicles"].append(copy.deepcopy(d["vehicles"][0])))
    assert found == [
        ("vehicles[3].name", "'lead' is already used by vehicles[0]: no name may be used by more than one vehicle")
    ]


def test_singular_task_is_reported_at_that_followers_offset():
    # w2 follows w1, which flies its adjoint orbit at the root's turn rate: w2's task is
    # singular at x_bar = 0, y_bar = v1 / omega0 (remark after Prop 2). A quote in the
    # follower's name must not change where the problem is reported.
    omega_rps = math.radians(4.0)
    v1_mps = adjoint_velocity(45.0, omega_rps, Offset(-60.0, 60.0)).speed_mps

    def mutate(d):
        d["vehicles"][2]["name"] = "o'hare"
        d["vehicles"][2]["offset_m"] = [0.0, v1_mps / omega_rps]

    key, why = only(mutate)
    assert key == "vehicles[2].offset_m" and why.startswith("singular task")


def test_a_flown_leader_turning_beyond_its_bank_limit_is_refused():
    # c172p max_bank_deg = 45 (contract/envelopes.toml): at 45 m/s the steady turn rate is
    # at most g tan(45 deg) / v = 9.80665 / 45 = 0.218 rad/s; 20 deg/s is 0.349 rad/s.
    def mutate(d):
        d["vehicles"] = d["vehicles"][:1]
        d["leader"]["segments"][0]["turn_rate_dps"] = 20.0

    assert only(mutate) == (
        "leader.segments",
        "the leader 'lead' turns at a steady 0.349 rad/s, beyond the c172p bank limit (0.218 rad/s at 45.0 m/s)",
    )


def test_a_flown_leader_within_its_bank_limit_is_accepted():
    # 12 deg/s = 0.209 rad/s, just inside the 0.218 rad/s above
    data = copy.deepcopy(BASE)
    data["vehicles"] = data["vehicles"][:1]
    data["leader"]["segments"][0]["turn_rate_dps"] = 12.0
    assert parse_mission(data, "m.toml").tree.names == ("lead",)


def test_a_flown_leader_is_held_to_the_bank_limit_at_the_airspeed_of_each_turn():
    # a fast straight leg, then a slow steep turn: 18 deg/s = 0.314 rad/s at 30 m/s needs
    # atan(30 * 0.314 / 9.80665) = 43.8 deg of bank, inside 45 deg; at the 45 m/s of the
    # other leg it would need 55 deg. Only the turn's own airspeed counts.
    data = copy.deepcopy(BASE)
    data["vehicles"] = data["vehicles"][:1]
    data["leader"]["segments"] = [
        {"duration_s": 50.0, "airspeed_mps": 45.0, "turn_rate_dps": 0.0},
        {"duration_s": 50.0, "airspeed_mps": 30.0, "turn_rate_dps": 18.0},
    ]
    assert parse_mission(data, "m.toml").tree.names == ("lead",)
    data["leader"]["segments"][1]["turn_rate_dps"] = 20.0  # 46.8 deg at 30 m/s
    with pytest.raises(MissionError, match=r"beyond the c172p bank limit \(0.327 rad/s at 30.0 m/s\)"):
        parse_mission(data, "m.toml")


def test_defaults_are_those_of_their_dataclasses():
    mission = parse_mission(copy.deepcopy(BASE), "m.toml")
    assert mission.home_point == DEFAULT_HOME
    assert mission.home == (DEFAULT_HOME.lat_deg, DEFAULT_HOME.lon_deg, DEFAULT_HOME.alt_m)
    assert mission.rates == Rates() and mission.sitl == SitlSettings()
    assert mission.clock is Clock.LOCKSTEP
    assert mission.formation.gains.hold_speed_mps == TrackerGains(1.0, 1.0, Saturation()).hold_speed_mps
    assert mission.wind_source is WindSource.AUTO


def test_clock_is_a_clock():
    data = copy.deepcopy(BASE)
    data["mission"]["clock"] = "realtime"
    assert parse_mission(data, "m.toml").clock is Clock.REALTIME
    key, why = only(lambda d: d["mission"].__setitem__("clock", "fast"))
    assert key == "mission.clock" and why == "expected one of 'lockstep', 'realtime', got 'fast'"


@pytest.mark.parametrize("source", [s.value for s in WindSource])
def test_the_guidance_table_says_where_the_wind_comes_from(source):
    data = copy.deepcopy(BASE)
    data["guidance"] = {"wind_source": source}
    assert parse_mission(data, "m.toml").wind_source is WindSource(source)


def test_a_wrong_wind_source_or_guidance_key_is_named():
    key, why = only(lambda d: d.__setitem__("guidance", {"wind_source": "forecast"}))
    assert key == "guidance.wind_source"
    assert why == "expected one of 'auto', 'message', 'estimate', 'none', 'gusts', got 'forecast'"
    key, why = only(lambda d: d.__setitem__("guidance", {"wind": "gusts"}))
    assert key == "guidance.wind" and why == "unknown key (expected one of: wind_source)"


def test_home_is_read_and_its_longitude_checked():
    data = copy.deepcopy(BASE)
    data["home"] = {"lat_deg": -33.9, "lon_deg": 151.2, "alt_m": 5.0}
    assert parse_mission(data, "m.toml").home == (-33.9, 151.2, 5.0)
    key, why = only(lambda d: d.__setitem__("home", {"lon_deg": 200.0}))
    assert key == "home.lon_deg" and why == "expected a longitude in [-180, 180], got 200"


def test_a_negative_unicycle_floor_is_reported_not_raised():
    def mutate(d):
        d["vehicles"][1].update(aircraft="unicycle", min_airspeed_mps=-1.0)

    assert only(mutate) == ("vehicles[1].min_airspeed_mps", "expected a non-negative number, got -1")


def test_validate_prints_each_vehicles_mavlink_system_id(capsys):
    # the guidance finds aircraft by system id (flown leader first, then file order), so a
    # user setting up real autopilots reads them off `formation validate`
    path = ROOT / "missions" / "strict_tree_c172p.toml"
    assert main(["validate", str(path)]) == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if "commanded airspeed" in line]
    mission = load_mission(path)
    shown = {line.split()[0]: int(line.split()[2]) for line in lines}
    assert shown == {v.name: mission.system_id(v.name) for v in mission.vehicles}
