"""Minimum separation (docs/formations.md, "Separation"): the default from the fleet's
wingspans, the validator refusing slots and starts closer than it, and `formation run`
failing, naming the pair, the time and the distance, when two aircraft pass closer."""

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from contract import wingspan_m
from guidance.mission import MissionError, closest_slots, default_min_separation_m, slot_poses
from sitl.cli import main
from sitl.mission import load_mission
from sitl.records import Truth
from sitl.runs import closest_approach

from helpers import REPO_ROOT

MISSIONS = REPO_ROOT / "missions"
FT_M = 0.3048  # international foot

#: Unicycles behind a straight leader at 2 m/s: every theta_bar is 0 (eq. (9) with
#: omega0 = 0), so each slot is the sum of the offsets along the tree, in the leader's frame.
TREE = """\
[mission]
name = "tree"
duration_s = {duration_s}
{separation}

[gains]
k1_mps = 0.5
k2_rps = 0.5
length_scale_m = 1.0

[leader]
name = "lead"

[[leader.segments]]
duration_s = 10.0
airspeed_mps = 2.0

[[vehicles]]
name = "lead"
aircraft = "unicycle"
airspeed_mps = 2.0
"""

WING = """
[[vehicles]]
name = "{name}"
aircraft = "{aircraft}"
parent = "{parent}"
offset_m = [{forward}, {right}]
north_m = {north}
east_m = {east}
airspeed_mps = 2.0
"""


def mission_text(wings: list[dict], duration_s: float = 10.0, separation: str = "") -> str:
    defaults = {"aircraft": "unicycle", "parent": "lead"}
    return TREE.format(duration_s=duration_s, separation=separation) + "".join(
        WING.format(**{**defaults, **w}) for w in wings)


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "m.toml"
    path.write_text(text)
    return path


# ---- the default rule -------------------------------------------------------------


def test_wingspans_are_the_jsbsim_models():
    # <metrics><wingspan unit="FT"> of aircraft/c172p/c172p.xml (35.8) and J3Cub.xml (35.25),
    # JSBSim 1.3.3; stored to the millimetre in contract/envelopes.toml
    assert wingspan_m("c172p") == pytest.approx(35.8 * FT_M, abs=5e-4)
    assert wingspan_m("J3Cub") == pytest.approx(35.25 * FT_M, abs=5e-4)
    with pytest.raises(KeyError, match="unicycle"):
        wingspan_m("unicycle")


def test_the_default_is_the_fleets_largest_wingspan():
    assert load_mission(MISSIONS / "circle_c172p.toml").min_separation_m == wingspan_m("c172p")
    assert load_mission(MISSIONS / "j3cub_circle.toml").min_separation_m == wingspan_m("J3Cub")
    # unicycles are the paper's points: no limit, so its 0.2 m formation flies
    assert load_mission(MISSIONS / "paper_example.toml").min_separation_m == 0.0
    c172 = load_mission(MISSIONS / "circle_c172p.toml").vehicles[0]
    cub, uni = dataclasses.replace(c172, aircraft="J3Cub"), dataclasses.replace(c172, aircraft="unicycle")
    assert default_min_separation_m([cub, uni]) == wingspan_m("J3Cub")
    assert default_min_separation_m([cub, c172, uni]) == wingspan_m("c172p")
    assert default_min_separation_m([uni]) == 0.0


def test_an_explicit_min_separation_overrides_the_default(tmp_path):
    wings = [{"name": "cub", "aircraft": "unicycle", "forward": -30.0, "right": 0.0, "north": -30.0, "east": 0.0}]
    assert load_mission(write(tmp_path, mission_text(wings))).min_separation_m == 0.0
    text = mission_text(wings, separation="min_separation_m = 12.5")
    assert load_mission(write(tmp_path, text)).min_separation_m == 12.5


@pytest.mark.parametrize("value", ["-1.0", '"wide"'])
def test_a_bad_min_separation_is_refused(tmp_path, value):
    wings = [{"name": "w", "forward": -30.0, "right": 0.0, "north": -30.0, "east": 0.0}]
    with pytest.raises(MissionError) as err:
        load_mission(write(tmp_path, mission_text(wings, separation=f"min_separation_m = {value}")))
    assert [key for key, _ in err.value.problems] == ["mission.min_separation_m"]


# ---- the validator: slots and starts ----------------------------------------------


def test_slots_compose_the_offsets_along_the_tree():
    # the remark after Prop 4: a grandchild's place in the root's frame is
    # p_bar_01 + R(theta_bar_01) p_bar_12, theta_bar_01 of eq. (9) at each steady state
    mission = load_mission(MISSIONS / "counterexample_c172p.toml")
    tree = mission.tree
    child, grandchild = "wing", "chained"
    assert tree.member(grandchild).parent == child and tree.member(child).parent == tree.root.name
    p01, p12 = tree.member(child).offset, tree.member(grandchild).offset
    for point in mission.formation.profile.steady_points():
        v, w = point.speed_mps, point.turn_rate_rps
        angle = math.atan2(w * p01.forward_m, v - w * p01.right_m)
        expected = (p01.forward_m + math.cos(angle) * p12.forward_m - math.sin(angle) * p12.right_m,
                    p01.right_m + math.sin(angle) * p12.forward_m + math.cos(angle) * p12.right_m)
        pose = slot_poses(mission.formation, point)[grandchild]
        assert (pose.x_m, pose.y_m) == pytest.approx(expected, abs=1e-9)


def test_slots_on_different_branches_too_close_are_refused(tmp_path):
    # lead -> a [-20, -20] -> c [-20, 18] ends at [-40, -2]; lead -> b [-20, 20] -> d [-20, -18]
    # at [-40, 2]: cousins 4 m apart, every parent-child pair 20-28 m apart
    wings = [
        {"name": "a", "forward": -20.0, "right": -20.0, "north": -20.0, "east": -20.0},
        {"name": "b", "forward": -20.0, "right": 20.0, "north": -20.0, "east": 20.0},
        {"name": "c", "parent": "a", "forward": -20.0, "right": 18.0, "north": -40.0, "east": -10.0},
        {"name": "d", "parent": "b", "forward": -20.0, "right": -18.0, "north": -40.0, "east": 10.0},
    ]
    path = write(tmp_path, mission_text(wings, separation="min_separation_m = 5.0"))
    with pytest.raises(MissionError) as err:
        load_mission(path)
    assert len(err.value.problems) == 1
    key, why = err.value.problems[0]
    assert key == "vehicles[4].offset_m"
    assert "'c' and 'd'" in why and "4.00 m apart" in why and "min_separation_m = 5.00 m" in why
    # at 4 m the same formation is accepted, and the closest slots are those cousins
    mission = load_mission(write(tmp_path, mission_text(wings, separation="min_separation_m = 4.0")))
    closest = closest_slots(mission.formation, [v.name for v in mission.vehicles])[0]
    assert (closest.a, closest.b, closest.distance_m) == ("c", "d", pytest.approx(4.0, abs=1e-12))


def test_altitude_separates_slots(tmp_path):
    # the same point in the plane, 30 m apart vertically: 3-D separation
    base = mission_text([{"name": "w", "forward": 0.0, "right": 0.0, "north": -40.0, "east": 0.0}],
                        separation="min_separation_m = 10.0")
    text = base.replace('name = "w"\n', 'name = "w"\naltitude_m = 30.0\n')
    assert text != base
    assert load_mission(write(tmp_path, text)).min_separation_m == 10.0
    with pytest.raises(MissionError, match=r"'lead' and 'w' are 0.00 m apart"):
        load_mission(write(tmp_path, base))


def test_starts_too_close_are_refused(tmp_path):
    wings = [{"name": "w", "forward": -30.0, "right": 0.0, "north": -3.0, "east": 4.0}]
    with pytest.raises(MissionError) as err:
        load_mission(write(tmp_path, mission_text(wings, separation="min_separation_m = 6.0")))
    why = ("'lead' and 'w' start 5.00 m apart, closer than mission.min_separation_m = 6.00 m; expected start "
           "positions at least that far apart")
    assert err.value.problems == [("vehicles[1].north_m", why)]


def test_validate_names_the_file_key_and_pair(tmp_path, capsys):
    wings = [{"name": "w", "forward": -3.0, "right": 0.0, "north": -30.0, "east": 0.0}]
    path = write(tmp_path, mission_text(wings, separation="min_separation_m = 6.0"))
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert f"{path}: vehicles[1].offset_m: the slots of 'lead' and 'w' are 3.00 m apart" in err
    assert "Traceback" not in err


def test_validate_prints_the_limit_and_the_closest_slots(capsys):
    # circle_c172p: lead at 300 m, left at [-60, -60] and 320 m: sqrt(60^2 + 60^2 + 20^2) = 87.2 m
    assert main(["validate", str(MISSIONS / "circle_c172p.toml")]) == 0
    assert capsys.readouterr().out.splitlines()[-1] == "  min separation 10.91 m; closest slots lead, left 87.2 m apart"


def test_every_shipped_mission_keeps_its_slots_and_starts_apart():
    for path in sorted(MISSIONS.glob("*.toml")):
        mission = load_mission(path)  # refused otherwise
        names = [v.name for v in mission.vehicles]
        assert closest_slots(mission.formation, names)[0].distance_m >= mission.min_separation_m, path.name


# ---- the run's check --------------------------------------------------------------


def straight_truth(positions: dict[str, np.ndarray], dt_s: float = 0.05) -> Truth:
    """A truth record with the given (ticks, 3) north, east, altitude tracks, every other field 0."""
    names = tuple(positions)
    ticks = len(next(iter(positions.values())))
    stacked = np.stack([positions[n] for n in names], axis=1)
    zeros = np.zeros((ticks, len(names)))
    other = {f.name: zeros for f in dataclasses.fields(Truth) if f.name not in ("time_s", "names")}
    return Truth(**{**other, "time_s": np.arange(ticks) * dt_s, "names": names, "north_m": stacked[:, :, 0],
                    "east_m": stacked[:, :, 1], "altitude_m": stacked[:, :, 2]})


def test_closest_approach_finds_the_pair_and_the_moment():
    t = np.arange(201) * 0.05
    a = np.stack([2.0 * t, 0 * t, 100 + 0 * t], axis=1)
    # b crosses a's track 3 m above it at t = 4 s; c stays 50 m east
    b = np.stack([8.0 + 0 * t, -4.0 * (t - 4.0), 103 + 0 * t], axis=1)
    c = np.stack([2.0 * t, 50 + 0 * t, 100 + 0 * t], axis=1)
    closest = closest_approach(straight_truth({"a": a, "c": c, "b": b}), 5.0)
    assert closest is not None
    assert (closest.a, closest.b, closest.time_s) == ("a", "b", pytest.approx(4.0))
    assert closest.distance_m == pytest.approx(3.0, abs=1e-12) and closest.ok is False
    assert "a and b came 3.0 m apart at t = 4.0 s, closer than min_separation_m = 5.0 m" in closest.failure_line()
    assert closest_approach(straight_truth({"a": a, "b": b}), 3.0).ok
    assert closest_approach(straight_truth({"a": a}), 3.0) is None


def run_cli(capsys, mission: Path, out: Path) -> tuple[int, list[str]]:
    code = main(["run", str(mission), "--out", str(out), "--no-rerun"])
    return code, capsys.readouterr().out.splitlines()


@pytest.mark.sitl
def test_a_run_that_passes_close_fails(tmp_path, capsys):
    # the wing starts 10 m ahead of the leader on its track and its slot is 10 m behind:
    # a unicycle cannot reverse, so it turns back past the leader; both the slots and the
    # starts are 10 m apart, so the validator lets it through at 8 m
    wings = [{"name": "wing", "forward": -10.0, "right": 0.0, "north": 10.0, "east": 0.0}]
    path = write(tmp_path, mission_text(wings, duration_s=40.0, separation="min_separation_m = 8.0"))
    code, lines = run_cli(capsys, path, tmp_path / "run")
    assert code == 1
    checks = next(x for x in lines if x.startswith("checks: "))
    assert "separation" in checks.removeprefix("checks: FAILED ").split(", ")
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    close = summary["separation"]
    assert summary["checks"]["separation"] is False and summary["ok"] is False
    assert (close["a"], close["b"], close["limit_m"]) == ("lead", "wing", 8.0)
    assert close["distance_m"] < 8.0 and close["distance_m"] == summary["min_separation_m"]
    assert 0.0 < close["time_s"] < 40.0
    assert (f"separation: lead and wing came {close['distance_m']:.1f} m apart at t = {close['time_s']:.1f} s, "
            f"closer than min_separation_m = 8.0 m") in lines


@pytest.mark.sitl
def test_a_run_that_keeps_its_distance_passes(tmp_path, capsys):
    # on its slot 10 m behind from the start, against the same 8 m
    wings = [{"name": "wing", "forward": -10.0, "right": 0.0, "north": -10.0, "east": 0.0}]
    path = write(tmp_path, mission_text(wings, separation="min_separation_m = 8.0"))
    code, lines = run_cli(capsys, path, tmp_path / "run")
    assert code == 0 and "checks: all passed" in lines
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["checks"]["separation"] is True
    # 10 m at the start; the LOITER turns flown until the guidance takes over bring them
    # some 0.3 m closer (9.69 m measured)
    assert 8.0 < summary["separation"]["distance_m"] <= 10.0 + 1e-6
