"""Campaign files (sitl/campaign/spec.py, docs/campaigns.md): the variants they name (grid
points times seeded samples, each sample's draws its own), the mission keys they set by
dotted path, and every mistake reported with the file and the key, a variant that cannot
fly named with its parameters."""

import math

import numpy as np
import pytest

from guidance.mission import MissionError
from sitl.campaign import load_campaign, set_dotted

from helpers import REPO_ROOT

HEAD = """\
mission = "{mission}"
seed = {seed}
samples = {samples}
"""
MISSION = REPO_ROOT / "missions" / "circle_c172p.toml"


def write(tmp_path, body, samples=3, seed=7):
    text = "[campaign]\n" + HEAD.format(mission=MISSION, seed=seed, samples=samples) + body
    path = tmp_path / "c.toml"
    path.write_text(text)
    return path


GRID_AND_DRAWS = """
[[vary]]
key = "gains.k1_mps"
values = [4.0, 6.0]

[[vary]]
key = "vehicles.left.north_m"
uniform = [-500.0, 0.0]

[[vary]]
key = "wind.east_mps"
normal = [5.0, 1.0]
"""


def test_the_runs_are_every_grid_point_times_every_sample(tmp_path):
    variants = load_campaign(write(tmp_path, GRID_AND_DRAWS)).variants()
    assert [(v.index, v.parameters["gains.k1_mps"], v.sample) for v in variants] == [
        (0, 4.0, 0), (1, 4.0, 1), (2, 4.0, 2), (3, 6.0, 0), (4, 6.0, 1), (5, 6.0, 2)]
    assert list(variants[0].parameters) == ["gains.k1_mps", "vehicles.left.north_m", "wind.east_mps"]
    # a sample's draws are the same at every grid point, and within the uniform's bounds
    for a, b in zip(variants[:3], variants[3:], strict=True):
        assert a.parameters["vehicles.left.north_m"] == b.parameters["vehicles.left.north_m"]
    assert all(-500.0 <= v.parameters["vehicles.left.north_m"] < 0.0 for v in variants)
    assert len({v.parameters["wind.east_mps"] for v in variants[:3]}) == 3


def test_a_samples_draws_depend_on_the_seed_and_its_index_alone(tmp_path):
    few = load_campaign(write(tmp_path, GRID_AND_DRAWS, samples=2)).variants()
    many = load_campaign(write(tmp_path, GRID_AND_DRAWS, samples=50)).variants()
    assert [v.parameters for v in few[:2]] == [v.parameters for v in many[:2]]
    again = load_campaign(write(tmp_path, GRID_AND_DRAWS, samples=50)).variants()
    assert [v.parameters for v in many] == [v.parameters for v in again]
    other = load_campaign(write(tmp_path, GRID_AND_DRAWS, samples=50, seed=8)).variants()
    assert other[0].parameters != many[0].parameters


def test_a_normal_draw_has_its_mean_and_spread(tmp_path):
    # 2000 samples of N(5, 1): the mean is within 4 standard errors (4 / sqrt(2000) = 0.09)
    body = '\n[[vary]]\nkey = "wind.east_mps"\nnormal = [5.0, 1.0]\n'
    variants = load_campaign(write(tmp_path, body, samples=2000)).variants()
    assert len(variants) == 2000
    draws = [v.parameters["wind.east_mps"] for v in variants]
    mean = sum(draws) / len(draws)
    spread = (sum((d - mean) ** 2 for d in draws) / (len(draws) - 1)) ** 0.5
    assert abs(mean - 5.0) < 0.09 and abs(spread - 1.0) < 0.07  # sd of the sd: 1 / sqrt(2 * 2000) = 0.016


def test_every_variant_is_a_validated_mission_with_its_values(tmp_path):
    campaign = load_campaign(write(tmp_path, GRID_AND_DRAWS))
    missions = campaign.check()
    assert len(missions) == 6
    variant = campaign.variants()[4]
    mission = missions[4]
    assert mission.formation.gains.k1_mps == 6.0
    assert mission.wind.east_mps == variant.parameters["wind.east_mps"]
    left = next(v for v in mission.vehicles if v.name == "left")
    assert left.north_m == variant.parameters["vehicles.left.north_m"]


def test_dotted_paths_reach_tables_named_entries_and_indices():
    data = {"gains": {"k1_mps": 6.0}, "vehicles": [{"name": "a"}, {"name": "b", "north_m": 1.0}],
            "leader": {"segments": [{"duration_s": 10.0}]}}
    set_dotted(data, "gains.k1_mps", 4.0)
    set_dotted(data, "vehicles.b.north_m", -3.0)
    set_dotted(data, "leader.segments.0.ramp_s", 2.0)
    set_dotted(data, "link.loss", 0.2)  # a table the mission leaves to its defaults
    assert data["gains"]["k1_mps"] == 4.0 and data["vehicles"][1]["north_m"] == -3.0
    assert data["leader"]["segments"][0]["ramp_s"] == 2.0 and data["link"] == {"loss": 0.2}
    for key in ("vehicles.c.north_m", "leader.segments.3.ramp_s", "gains.k1_mps.x"):
        with pytest.raises(KeyError):
            set_dotted(data, key, 1.0)


def test_a_variant_that_cannot_fly_is_named_with_its_parameters(tmp_path):
    # k1 = 60 m/s leaves no positive airspeed (Theorem 1 needs v0 > k1 sup||sigma||): the
    # validator refuses the mission, and the campaign names the run and its values
    body = '\n[[vary]]\nkey = "gains.k1_mps"\nvalues = [6.0, 60.0]\n'
    campaign = load_campaign(write(tmp_path, body))
    with pytest.raises(MissionError) as info:
        campaign.check()
    assert "run 1 (gains.k1_mps=60)" in info.value.path and info.value.problems
    unknown = load_campaign(write(tmp_path, '\n[[vary]]\nkey = "vehicles.ghost.north_m"\nvalues = [1.0]\n'))
    with pytest.raises(MissionError, match=r"vehicles\.ghost\.north_m: run 0: no such mission key"):
        unknown.check()


@pytest.mark.parametrize(("body", "key", "why"), [
    ('\n[[vary]]\nkey = "gains.k1_mps"\nvalues = [1.0]\nuniform = [0.0, 1.0]\n', "vary[0]",
     "expected exactly one of values, uniform, normal, disc"),
    ('\n[[vary]]\nkey = "gains.k1_mps"\nuniform = [2.0, 1.0]\n', "vary[0].uniform", "expected low < high"),
    ('\n[[vary]]\nkey = "gains.k1_mps"\nnormal = [2.0, 0.0]\n', "vary[0].normal",
     "expected a positive standard deviation"),
    ('\n[[vary]]\nkey = "gains.k1_mps"\nvalues = []\n', "vary[0].values", "expected a non-empty array"),
    ('\n[[vary]]\nkey = "gains.k1_mps"\nvalues = [1.0]\n\n[[vary]]\nkey = "gains.k1_mps"\nvalues = [2.0]\n',
     "vary[1].key", "is varied twice"),
    ('\n[[vary]]\nvalue = [1.0]\n', "vary[0].value", "unknown key"),
    ('\n[[vary]]\nkeys = ["wind.north_mps"]\ndisc = [0.0, 1.0]\n', "vary[0].keys",
     "expected two different mission keys"),
    ('\n[[vary]]\nkeys = ["wind.north_mps", "wind.east_mps"]\ndisc = [2.0, 1.0]\n', "vary[0].disc",
     "expected radii 0 <= low < high"),
    ('\n[[vary]]\nkeys = ["wind.north_mps", "wind.east_mps"]\ndisc = [0.0, 1.0]\ncentre = [1.0]\n',
     "vary[0].centre", "expected two finite numbers"),
    ('\n[[vary]]\nkeys = ["wind.north_mps", "wind.east_mps"]\ndisc = [0.0, 1.0]\nspread = "volume"\n',
     "vary[0].spread", "expected one of 'area', 'radius'"),
    ('\n[[vary]]\nkey = "wind.north_mps"\nuniform = [0.0, 1.0]\ncentre = [1.0, 2.0]\n', "vary[0].centre",
     "belongs to a disc draw"),
    (('\n[[vary]]\nkey = "wind.north_mps"\nvalues = [1.0]\n\n[[vary]]\nkeys = ["wind.east_mps", '
      '"wind.north_mps"]\ndisc = [0.0, 1.0]\n'), "vary[1].key", "is varied twice"),
    ('\n[[vary]]\nkey = "wind.north_mps"\nkeys = ["wind.north_mps", "wind.east_mps"]\ndisc = [0.0, 1.0]\n',
     "vary[0].key", "a disc draw names its two keys in keys"),
    ('\n[campaign.x]\n', "campaign.x", "unknown key"),
    ('\n[campaign.cpus_per_run]\n', "campaign.cpus_per_run", "expected a number"),
])
def test_every_campaign_mistake_names_its_key(tmp_path, body, key, why):
    with pytest.raises(MissionError) as info:
        load_campaign(write(tmp_path, body))
    assert any(k == key and why in w for k, w in info.value.problems), info.value.problems
    assert info.value.path == str(tmp_path / "c.toml")


DISC = """
[[vary]]
keys = ["vehicles.left.north_m", "vehicles.left.east_m"]
disc = [100.0, 500.0]
centre = [-60.0, -60.0]
spread = "{spread}"
"""


def test_a_disc_draw_sets_two_keys_to_a_point_of_the_annulus(tmp_path):
    variants = load_campaign(write(tmp_path, DISC.format(spread="area"), samples=4000)).variants()
    points = np.array([[v.parameters["vehicles.left.north_m"], v.parameters["vehicles.left.east_m"]]
                       for v in variants])
    assert list(variants[0].parameters) == ["vehicles.left.north_m", "vehicles.left.east_m"]
    r = np.hypot(points[:, 0] + 60.0, points[:, 1] + 60.0)
    assert r.min() >= 100.0 and r.max() <= 500.0
    # evenly over the area: P(r < r_m) = (r_m^2 - 100^2) / (500^2 - 100^2) = 1/2 at r_m = 360.6 m;
    # the fraction's standard error over 4000 draws is 0.5 / sqrt(4000) = 0.008 (4 of them: 0.032)
    assert abs(np.mean(r < np.sqrt((500.0**2 + 100.0**2) / 2)) - 0.5) < 0.032
    # every direction alike: each quadrant about the centre holds a quarter (4 standard errors: 0.027)
    quadrant = (points[:, 0] > -60.0) * 2 + (points[:, 1] > -60.0)
    assert all(abs(np.mean(quadrant == q) - 0.25) < 0.027 for q in range(4))


def test_a_disc_spread_in_radius_puts_half_the_points_inside_the_mid_radius(tmp_path):
    variants = load_campaign(write(tmp_path, DISC.format(spread="radius"), samples=4000)).variants()
    r = np.hypot(*np.array([[v.parameters["vehicles.left.north_m"] + 60.0,
                             v.parameters["vehicles.left.east_m"] + 60.0] for v in variants]).T)
    assert abs(np.mean(r < 300.0) - 0.5) < 0.032  # uniform radius: the median is the mid radius


def test_how_runs_are_flown_is_read_with_the_mavlink_path_the_default(tmp_path):
    assert load_campaign(write(tmp_path, GRID_AND_DRAWS)).transport == "mavlink"
    assert not load_campaign(write(tmp_path, GRID_AND_DRAWS)).keep_rrd
    path = write(tmp_path, GRID_AND_DRAWS)
    path.write_text(path.read_text().replace("[campaign]\n", '[campaign]\ntransport = "in_process"\nkeep_rrd = true\n'))
    campaign = load_campaign(path)
    assert (campaign.transport, campaign.keep_rrd, campaign.cpus_per_run) == ("in_process", True, 1.0)
    path.write_text(path.read_text().replace("keep_rrd = true", "keep_rrd = true\ncpus_per_run = 1.5"))
    assert load_campaign(path).cpus_per_run == 1.5
    path.write_text(path.read_text().replace('"in_process"', '"pigeon"'))
    with pytest.raises(MissionError, match=r"campaign\.transport: expected one of 'mavlink', 'in_process'"):
        load_campaign(path)


def test_a_campaign_needs_its_table_and_a_readable_mission(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('[[vary]]\nkey = "gains.k1_mps"\nvalues = [1.0]\n')
    with pytest.raises(MissionError, match="campaign: missing table"):
        load_campaign(path)
    path.write_text('[campaign]\nmission = "nowhere.toml"\n')
    with pytest.raises(MissionError, match=r"campaign\.mission: cannot read"):
        load_campaign(path)
    path.write_text("[campaign\n")
    with pytest.raises(MissionError, match="not valid TOML"):
        load_campaign(path)


def test_the_shipped_join_up_campaign_is_400_flyable_runs_within_its_bounds():
    campaign = load_campaign(REPO_ROOT / "campaigns" / "joinup_c172p.toml")
    variants = campaign.variants()
    assert len(campaign.check()) == 400  # every variant validates as a mission
    assert {v.parameters["gains.k1_mps"] for v in variants} == {3.0, 6.0}
    for v in variants:
        p = v.parameters
        # each wingman within 500 m of its slot (60 m behind, 60 m aside, the leader at the origin)
        assert math.hypot(p["vehicles.left.north_m"] + 60.0, p["vehicles.left.east_m"] + 60.0) <= 500.0
        assert math.hypot(p["vehicles.right.north_m"] + 60.0, p["vehicles.right.east_m"] - 60.0) <= 500.0
        assert math.hypot(p["wind.north_mps"], p["wind.east_mps"]) <= 10.0
