"""The mission's [wind] (steady wind, turbulence, seed, [[wind.gusts]]) and [leader] frame:
every key read, every mistake reported at its key path, and a formation that cannot be
flown in its wind refused before it flies, naming the vehicle and the margin."""

import copy
import math

import pytest

from aircraft import turbulence_floor_mps
from contract import DEFAULT_HOME, Gust, Turbulence, envelope_for
from guidance.law import LeaderFrame, airspeed_bounds
from guidance.mission import MAX_SEED, LeaderTable, Mission, MissionError, MissionGust, WindSpec
from sitl.cli import main
from sitl.mission import load_mission, parse_mission

from helpers import REPO_ROOT

ROOT = REPO_ROOT

K1_MPS = 5.0
V0_MPS = 45.0

#: A virtual leader flying straight at V0_MPS and two c172p followers. On a straight
#: leader the adjoint velocity (20) is the leader's, so every follower's adjoint speed is
#: V0_MPS, and with radial saturation sup||sigma|| = 1 (docs/paper.md §3).
VIRTUAL = {
    "mission": {"name": "t", "duration_s": 100.0},
    "gains": {"k1_mps": K1_MPS, "k2_rps": 0.2, "saturation": "radial", "length_scale_m": 60.0},
    "leader": {"name": "ref", "virtual": True, "altitude_m": 300.0,
               "segments": [{"duration_s": 100.0, "airspeed_mps": V0_MPS, "turn_rate_dps": 0.0}]},
    "vehicles": [
        {"name": "w1", "aircraft": "c172p", "parent": "ref", "offset_m": [-60.0, 60.0],
         "north_m": -60.0, "east_m": 60.0, "altitude_m": 300.0, "airspeed_mps": V0_MPS},
        {"name": "w2", "aircraft": "c172p", "parent": "w1", "offset_m": [-60.0, 60.0],
         "north_m": -120.0, "east_m": 120.0, "altitude_m": 300.0, "airspeed_mps": V0_MPS},
    ],
}


def parse(mutate=None, base=VIRTUAL) -> Mission:
    data = copy.deepcopy(base)
    if mutate:
        mutate(data)
    return parse_mission(data, "m.toml")


def problems(mutate, base=VIRTUAL) -> list[tuple[str, str]]:
    with pytest.raises(MissionError) as info:
        parse(mutate, base)
    assert str(info.value).startswith("m.toml: ")
    return info.value.problems


def only(mutate, base=VIRTUAL) -> tuple[str, str]:
    found = problems(mutate, base)
    assert len(found) == 1, found
    return found[0]


def wind(**table):
    return lambda d: d.__setitem__("wind", table)


def gusts(*entries, **steady):
    return lambda d: d.__setitem__("wind", {**steady, "gusts": list(entries)})


def gust(**keys) -> dict:
    return {"start_s": 10.0, "duration_s": 6.0, "north_mps": 3.0, "east_mps": -4.0, **keys}



def test_calm_by_default_with_the_windspec_defaults():
    mission = parse()
    assert mission.wind == WindSpec()
    assert mission.leader_frame is LeaderFrame.GROUND


def test_every_wind_key_is_read():
    mission = parse(wind(north_mps=3.0, east_mps=-4.0, turbulence="moderate", seed=42))
    assert mission.wind.ne_mps == (3.0, -4.0) and mission.wind_ne_mps == (3.0, -4.0)
    assert mission.wind.turbulence is Turbulence.MODERATE and mission.wind.seed == 42


@pytest.mark.parametrize("level", [t.value for t in Turbulence if t is not Turbulence.SEVERE])
def test_every_turbulence_level(level):
    # severe lifts this formation's floor above its band: refused, as the floor test shows
    assert parse(wind(turbulence=level)).wind.turbulence is Turbulence(level)


def test_the_seed_spans_jsbsims_c_int():
    assert parse(wind(seed=0)).wind.seed == 0
    assert parse(wind(seed=MAX_SEED)).wind.seed == 2**31 - 1


def test_gusts_are_read_with_their_defaults_from_gust():
    mission = parse(gusts(
        gust(),
        gust(start_s=20.0, duration_s=4.0, down_mps=-1.5, ramp_s=2.0, vehicles=["w2"]),
    ))
    first, second = mission.wind.gusts
    assert first == MissionGust(Gust(10.0, 6.0, 3.0, -4.0), ())  # down 0, ramp Gust's default
    assert first.gust.down_mps == 0.0 and first.gust.ramp_s == Gust(0.0, 2.0, 0.0, 0.0).ramp_s
    assert second == MissionGust(Gust(20.0, 4.0, 3.0, -4.0, -1.5, 2.0), ("w2",))
    assert first.hits("w1") and first.hits("w2") and second.hits("w2") and not second.hits("w1")


def test_gusts_that_overlap_in_time_on_different_vehicles_are_accepted():
    mission = parse(gusts(gust(vehicles=["w1"]), gust(vehicles=["w2"])))
    assert len(mission.wind.gusts) == 2


def test_a_gust_may_start_where_the_previous_one_ends():
    assert len(parse(gusts(gust(), gust(start_s=16.0))).wind.gusts) == 2  # [10, 16) then [16, 22)


def test_unicycles_take_gusts_but_no_turbulence():
    def unicycles(d):
        for v in d["vehicles"]:
            v["aircraft"] = "unicycle"
            del v["altitude_m"]

    with_gust = parse(lambda d: (unicycles(d), gusts(gust())(d)))
    assert len(with_gust.wind.gusts) == 1
    assert only(lambda d: (unicycles(d), wind(turbulence="light")(d))) == (
        "wind.turbulence",
        ("expected 'none' with unicycles ('w1', 'w2'): a unicycle has no turbulence model, got 'light' "
         "(gusts are fine)"),
    )



def test_a_wrong_turbulence_level_names_the_choices():
    assert only(wind(turbulence="strong")) == (
        "wind.turbulence", "expected one of 'none', 'light', 'moderate', 'severe', got 'strong'"
    )


@pytest.mark.parametrize(("seed", "why"), [
    (-1, "expected an integer in [0, 2147483647], got -1"),
    (2**31, "expected an integer in [0, 2147483647], got 2147483648"),
    (1.5, "expected an integer, got a number"),
    (True, "expected an integer, got a boolean"),
    ("7", "expected an integer, got a string"),
])
def test_a_wrong_seed(seed, why):
    assert only(wind(seed=seed)) == ("wind.seed", why)


def test_a_wrong_steady_wind_is_reported_not_raised():
    # the validator needs the wind's speed: a wrong component must not reach it as NaN
    assert only(wind(north_mps="x")) == ("wind.north_mps", "expected a number, got a string")
    assert only(wind(east_mps=math.inf)) == ("wind.east_mps", "expected a finite number, got inf")


def test_an_unknown_wind_key():
    key, why = only(wind(speed_mps=3.0))
    assert key == "wind.speed_mps"
    assert why.startswith("unknown key (expected one of: east_mps, gusts, independent_turbulence, north_mps")


def test_gusts_must_be_tables():
    assert only(wind(gusts=3)) == ("wind.gusts", "expected [[wind.gusts]] tables")
    assert only(wind(gusts=[1.0])) == ("wind.gusts", "expected [[wind.gusts]] tables")


def test_every_gust_mistake_at_its_key_path():
    entry = {"duration_s": -1.0, "north_mps": "x", "ramp_s": 0.0, "gain": 2.0}
    found = dict(problems(gusts(gust(), entry)))
    assert found == {
        "wind.gusts[1].gain": found["wind.gusts[1].gain"],
        "wind.gusts[1].start_s": "missing key (expected a number)",
        "wind.gusts[1].duration_s": "expected a positive number, got -1",
        "wind.gusts[1].north_mps": "expected a number, got a string",
        "wind.gusts[1].east_mps": "missing key (expected a number)",
        "wind.gusts[1].ramp_s": "expected a positive number, got 0",
    }
    assert found["wind.gusts[1].gain"].startswith("unknown key (expected one of: down_mps, duration_s")


def test_a_negative_gust_start():
    assert only(gusts(gust(start_s=-1.0))) == ("wind.gusts[0].start_s", "expected a non-negative number, got -1")


def test_a_gust_starting_after_the_mission_is_refused():
    assert only(gusts(gust(start_s=100.0))) == (
        "wind.gusts[0].start_s", "expected a start before the mission ends (mission.duration_s = 100), got 100"
    )


def test_a_ramp_longer_than_half_the_gust():
    # the gust rises over ramp_s and falls over ramp_s (contract.atmosphere.Gust)
    assert only(gusts(gust(duration_s=4.0, ramp_s=2.5))) == (
        "wind.gusts[0].ramp_s",
        "expected at most half of duration_s (2): the gust rises and falls over ramp_s each, got 2.5",
    )
    assert only(gusts(gust(duration_s=1.5))) == (
        "wind.gusts[0].duration_s",
        "expected at least twice ramp_s (default 1 s): the gust rises and falls over ramp_s each, got 1.5",
    )


@pytest.mark.parametrize("names", [[], "w1", ["w1", 2], [""]])
def test_gust_vehicles_must_be_names(names):
    key, why = only(gusts(gust(vehicles=names)))
    assert key == "wind.gusts[0].vehicles"
    assert why == ("expected an array of one or more vehicle names (leave the key out for every flown vehicle), "
                   f"got {names!r}")


def test_a_gust_names_each_vehicle_once():
    assert only(gusts(gust(vehicles=["w1", "w1"]))) == (
        "wind.gusts[0].vehicles", "expected each name once, got 'w1' more than once"
    )


def test_a_gust_on_an_unknown_vehicle_names_the_flown_ones():
    assert only(gusts(gust(), gust(start_s=50.0, vehicles=["w3"]))) == (
        "wind.gusts[1].vehicles", "'w3' is no flown vehicle (expected some of: w1, w2)"
    )


def test_a_gust_on_the_virtual_leader_is_refused():
    assert only(gusts(gust(vehicles=["ref", "w1"]))) == (
        "wind.gusts[0].vehicles", "'ref' is the virtual leader, flown by no aircraft (expected some of: w1, w2)"
    )


def test_gusts_overlapping_on_one_vehicle_are_refused():
    # [10, 16) on every vehicle and [15, 21) on w2: both on w2 at 15-16 s
    assert only(gusts(gust(), gust(start_s=15.0, vehicles=["w2"]))) == (
        "wind.gusts[1].start_s",
        ("overlaps wind.gusts[0] (10-16 s) on 'w2': one discrete gust at a time per aircraft; "
         "expected gusts that follow one another or hit other vehicles"),
    )


def test_a_gust_inside_another_is_an_overlap_too():
    key, why = only(gusts(gust(start_s=10.0, duration_s=20.0), gust(start_s=12.0, duration_s=4.0)))
    assert key == "wind.gusts[1].start_s" and why.startswith("overlaps wind.gusts[0] (10-30 s) on 'w1', 'w2'")



@pytest.mark.parametrize("frame", [f.value for f in LeaderFrame])
def test_a_virtual_leaders_frame(frame):
    mission = parse(lambda d: d["leader"].__setitem__("frame", frame))
    assert mission.leader_frame is LeaderFrame(frame)
    assert mission.ground_root is (frame == "ground")


def test_the_leader_tables_default_frame_is_the_missions():
    assert LeaderTable("x", True, None).frame is Mission.__dataclass_fields__["leader_frame"].default


def test_a_wrong_frame_names_the_choices():
    assert only(lambda d: d["leader"].__setitem__("frame", "sea")) == (
        "leader.frame", "expected one of 'ground', 'air', got 'sea'"
    )


def flown_root() -> dict:
    """VIRTUAL with w1 as the flown root."""
    flown = copy.deepcopy(VIRTUAL)
    flown["leader"] = {"name": "w1", "segments": flown["leader"]["segments"]}
    del flown["vehicles"][0]["parent"], flown["vehicles"][0]["offset_m"]
    return flown


def test_a_flown_root_takes_no_frame():
    flown = flown_root()
    flown["leader"]["frame"] = "air"
    assert only(None, flown) == (
        "leader.frame", "only a virtual leader takes a frame: a flown root always flies in the air mass"
    )
    del flown["leader"]["frame"]
    assert not parse(None, flown).ground_root


C172P = envelope_for("c172p")
WHERE = "in the {:.1f} m/s wind of [wind], behind a ground-referenced virtual leader"
FIX = 'lower the wind, change the leader\'s airspeed, reduce gains.k1_mps or set leader.frame = "air"'


def parts(adjoint_mps: float) -> str:
    return (f"(adjoint speed {adjoint_mps:.1f}-{adjoint_mps:.1f} m/s, -+ the wind, "
            f"-+ k1 sup||sigma|| = {K1_MPS:.1f} m/s)")


def test_a_wind_that_takes_the_followers_below_the_envelope_is_refused():
    # 7.2 N, 9.6 E: 12 m/s. Behind a ground leader the air velocity is the adjoint velocity
    # less the wind, so the commanded airspeed reaches v_tilde - ||w|| - k1 sup||sigma||
    # (docs/paper.md §4, §8; guidance.law.formation.airspeed_bounds): 45 - 12 - 5 = 28 m/s,
    # 2 m/s below the c172p's 30 m/s floor (contract/envelopes.toml).
    wind_mps = math.hypot(7.2, 9.6)
    low_mps = V0_MPS - wind_mps - K1_MPS
    assert C172P.min_airspeed_mps == 30.0
    found = problems(wind(north_mps=7.2, east_mps=9.6))
    expected = (f"{WHERE.format(wind_mps)}, the guaranteed commanded airspeed reaches {low_mps:.1f} m/s, "
                f"{C172P.min_airspeed_mps - low_mps:.1f} m/s below the c172p envelope's 30 m/s {parts(V0_MPS)}; {FIX}")
    assert found == [("vehicles[0].offset_m", expected), ("vehicles[1].offset_m", expected)]
    assert "reaches 28.0 m/s, 2.0 m/s below" in expected


def test_a_wind_that_takes_the_followers_above_the_envelope_is_refused():
    # a 55 m/s leader in a 6 m/s wind: 55 + 6 + 5 = 66 m/s, 1 m/s above the c172p's 65 m/s
    def mutate(d):
        d["leader"]["segments"][0]["airspeed_mps"] = 55.0
        d["wind"] = {"east_mps": -6.0}

    key, why = problems(mutate)[0]
    assert key == "vehicles[0].offset_m"
    assert why == (f"{WHERE.format(6.0)}, the guaranteed commanded airspeed reaches 66.0 m/s, 1.0 m/s above the "
                   f"c172p envelope's 65 m/s {parts(55.0)}; {FIX}")


def test_the_same_wind_is_flown_in_the_air_frame_or_behind_a_flown_root():
    # in the air mass the formation drifts with the wind and keeps its calm-air airspeeds
    mission = parse(lambda d: (d["leader"].__setitem__("frame", "air"), wind(north_mps=7.2, east_mps=9.6)(d)))
    calm = airspeed_bounds(mission.tree, mission.formation.profile, mission.formation.gains)
    assert mission.airspeed_bounds() == calm
    flown = parse(wind(north_mps=7.2, east_mps=9.6), flown_root())
    assert flown.airspeed_bounds() == airspeed_bounds(flown.tree, flown.formation.profile, flown.formation.gains)


def test_a_wind_the_envelope_holds_is_accepted_with_the_widened_bounds():
    # 45 - 8 - 5 = 32 >= 30 and 45 + 8 + 5 = 58 <= 65
    mission = parse(wind(north_mps=-8.0))
    b = mission.airspeed_bounds()["w1"]
    assert (b.command_min_mps, b.command_max_mps) == pytest.approx((32.0, 58.0), abs=1e-9)


def test_the_airspeed_must_stay_positive_behind_a_ground_leader():
    # unicycles have no envelope floor: the positive-airspeed condition
    # ||p_tilde' - w|| > k1 sup||sigma|| (docs/paper.md §8) refuses 10 - 6 - 5 = -1 m/s
    # and 11 - 6 - 5 = 0 m/s (not above 0); 12 - 6 - 5 = 1 m/s flies.
    def mutate(v0_mps):
        def apply(d):
            d["leader"]["segments"][0]["airspeed_mps"] = v0_mps
            d["wind"] = {"north_mps": 6.0}
            for v in d["vehicles"]:
                v.update(aircraft="unicycle", airspeed_mps=v0_mps)
                del v["altitude_m"]
        return apply

    for v0_mps in (10.0, 11.0):
        key, why = problems(mutate(v0_mps))[0]
        low_mps = v0_mps - 6.0 - K1_MPS
        assert key == "vehicles[0].offset_m"
        assert why == (f"{WHERE.format(6.0)}, the guaranteed commanded airspeed falls to {low_mps:.1f} m/s "
                       f"{parts(v0_mps)}: expected ||p_tilde' - w|| > k1 sup||sigma|| for a positive airspeed; {FIX}")
    assert parse(mutate(12.0)).airspeed_bounds()["w1"].command_min_mps == pytest.approx(1.0, abs=1e-9)


def test_a_calm_ground_leader_keeps_the_calm_message():
    def mutate(d):
        d["leader"]["segments"][0]["airspeed_mps"] = 33.0  # 33 - 5 = 28 < 30

    key, why = problems(mutate)[0]
    assert key == "vehicles[0].offset_m"
    assert why.startswith("guaranteed commanded airspeed 28.0-38.0 m/s (adjoint speed 33.0-33.0 +- k1)")
    assert "wind" not in why


WEATHER_MISSIONS = ("circle_turbulence_c172p.toml", "ground_circle_wind_c172p.toml", "gust_wingman_c172p.toml",
                    "ground_circle_wind_skywalker.toml")


CALM_MISSIONS = sorted(p for p in (ROOT / "missions").glob("*.toml") if p.name not in WEATHER_MISSIONS)


@pytest.mark.parametrize("path", CALM_MISSIONS, ids=lambda p: p.name)
def test_shipped_calm_missions_keep_their_bounds(path):
    mission = load_mission(path)
    calm = airspeed_bounds(mission.tree, mission.formation.profile, mission.formation.gains)
    assert mission.wind == WindSpec() and mission.airspeed_bounds() == calm


def test_the_shipped_weather_missions_say_their_air():
    turbulence = load_mission(ROOT / "missions" / "circle_turbulence_c172p.toml").wind
    assert turbulence.turbulence is Turbulence.MODERATE and turbulence.speed_mps == 0.0
    assert not turbulence.independent_turbulence  # one turbulent air mass
    for name, wind_mps in (("ground_circle_wind_c172p", 8.0), ("ground_circle_wind_skywalker", 4.0)):
        windy = load_mission(ROOT / "missions" / f"{name}.toml")
        assert windy.wind.ne_mps == (0.0, wind_mps) and windy.ground_root
        # docs/paper.md §8: behind a ground leader the band widens by the wind's speed
        calm = airspeed_bounds(windy.tree, windy.formation.profile, windy.formation.gains)
        assert windy.airspeed_bounds()["slot"].command_min_mps == pytest.approx(calm["slot"].command_min_mps - wind_mps)
    gusty = load_mission(ROOT / "missions" / "gust_wingman_c172p.toml").wind
    assert [g.vehicles for g in gusty.gusts] == [("left",)]



def test_validate_prints_the_wind_and_the_leaders_frame(tmp_path, capsys):
    path = tmp_path / "w.toml"
    path.write_text(
        '[mission]\nduration_s = 100.0\n'
        '[gains]\nk1_mps = 5.0\nk2_rps = 0.2\nlength_scale_m = 60.0\n'
        '[wind]\neast_mps = 5.0\nturbulence = "light"\nseed = 7\n'
        '[[wind.gusts]]\nstart_s = 10.0\nduration_s = 6.0\nnorth_mps = 3.0\neast_mps = 0.0\n'
        '[[wind.gusts]]\nstart_s = 30.0\nduration_s = 6.0\nnorth_mps = 3.0\neast_mps = 0.0\n'
        '[leader]\nname = "ref"\nvirtual = true\nframe = "air"\naltitude_m = 300.0\n'
        '[[leader.segments]]\nduration_s = 100.0\nairspeed_mps = 45.0\n'
        '[[vehicles]]\nname = "w1"\nparent = "ref"\noffset_m = [-60.0, 60.0]\naltitude_m = 300.0\n'
        'airspeed_mps = 45.0\n'
    )
    assert main(["validate", str(path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    # a wind toward the east blows from the west, 270 deg
    assert lines[1:3] == ["  wind 5.0 m/s from 270 deg, turbulence light (seed 7), 2 gusts",
                          "  leader ref: virtual, frame air"]


def test_validate_says_calm_for_a_calm_mission(capsys):
    assert main(["validate", str(ROOT / "missions" / "circle_c172p.toml")]) == 0
    assert capsys.readouterr().out.splitlines()[1] == "  wind calm, turbulence none, 0 gusts"


def test_a_formation_below_the_turbulence_floor_is_refused_naming_the_margin(tmp_path):
    # the turbulence mission's V flown at 50 m/s: its inner wingman is guaranteed no less
    # than 41.0 m/s; in severe turbulence the c172p's floor is 3 sigma_u above its
    # stall (aircraft.autopilot_tuning), 43.0 m/s at 280 m
    text = (ROOT / "missions" / "circle_turbulence_c172p.toml").read_text()
    slower = text.replace("airspeed_mps = 53.0", "airspeed_mps = 50.0")
    assert slower.count("airspeed_mps = 50.0") == 4
    (tmp_path / "moderate.toml").write_text(slower)
    severe = tmp_path / "severe.toml"
    severe.write_text(slower.replace('turbulence = "moderate"', 'turbulence = "severe"'))
    with pytest.raises(MissionError) as raised:
        load_mission(severe)
    (key, why), = raised.value.problems
    floor_mps = turbulence_floor_mps("c172p", Turbulence.SEVERE, DEFAULT_HOME.alt_m + 280.0)
    moderate = load_mission(tmp_path / "moderate.toml")
    lowest_mps = airspeed_bounds(*_formation(moderate))["right"].command_min_mps
    assert key == "vehicles[2].offset_m"
    assert f"holds at least {floor_mps:.1f} m/s at 280 m" in why
    assert f"commanded down to {lowest_mps:.1f} m/s, {floor_mps - lowest_mps:.1f} m/s below it" in why
    # in moderate turbulence the same formation stays above the floor (34.2 m/s)
    assert turbulence_floor_mps("c172p", Turbulence.MODERATE, DEFAULT_HOME.alt_m + 280.0) < lowest_mps


def _formation(mission):
    return mission.tree, mission.formation.profile, mission.formation.gains
