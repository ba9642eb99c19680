"""Recovery after faults (sitl/runs/recovery.py): how long each follower takes to come
back within tolerance after each fault the bridge injected, and the ``recovered`` check
that fails a run whose formation had not come back."""

import json

import numpy as np
import pytest

from sitl.cli import main
from sitl.mission import load_mission
from sitl.records import load_truth, member_tracks, target_distances
from sitl.runs import faults_from_events

from helpers import UNICYCLE_PAIR

PAIR = UNICYCLE_PAIR.format(duration_s=60.0)


def test_faults_pair_their_start_and_end_events_in_start_order():
    events = [
        {"time_s": 5.0, "vehicle": "b", "kind": "fault_start", "text": "link_lost until 9 s"},
        {"time_s": 1.0, "vehicle": "a", "kind": "fault_start", "text": "mode_change until the end"},
        {"time_s": 9.0, "vehicle": "b", "kind": "fault_end", "text": "link_lost ends"},
        {"time_s": 9.5, "vehicle": "b", "kind": "mode", "text": "mode GUIDED -> RTL"},
    ]
    assert faults_from_events(events) == [("a", "mode_change", 1.0, None), ("b", "link_lost", 5.0, 9.0)]


def fly(tmp_path, capsys, fault):
    path = tmp_path / "pair.toml"
    path.write_text(PAIR)
    out = tmp_path / "run"
    code = main(["run", str(path), "--out", str(out), "--no-rerun", "--fault", fault])
    printed = capsys.readouterr().out
    return code, printed, json.loads((out / "summary.json").read_text()), load_mission(path), out


@pytest.mark.sitl
def test_a_follower_taken_away_by_rtl_is_back_within_tolerance_when_the_summary_says(tmp_path, capsys):
    code, printed, summary, mission, out = fly(tmp_path, capsys, "wing:mode_change@10-15")
    assert code == 0 and summary["checks"]["recovered"]
    [fault] = summary["faults"]
    assert (fault["vehicle"], fault["kind"], fault["start_s"], fault["end_s"]) == ("wing", "mode_change", 10.0, 15.0)
    back_s = fault["recovered_after_s"]["wing"]
    assert back_s is not None and back_s > 0.0 and "lead" not in fault["recovered_after_s"]
    # against the truth: RTL took the wingman out of tolerance, and from end + back_s on it stays inside
    truth = load_truth(out / "truth.npz")
    tracks = member_tracks(mission, truth)
    distance = target_distances(tracks["lead"], tracks["wing"], -5.0, 0.0)
    t = truth.time_s
    assert distance[(t > 10.0) & (t < 15.0)].max() > mission.tolerance_m
    assert np.all(distance[t >= 15.0 + back_s - 1e-9] < mission.tolerance_m)
    assert distance[t < 15.0 + back_s - 1e-9][-1] >= mission.tolerance_m
    assert "fault mode_change on wing 10-15 s: back within tolerance after: wing" in printed


@pytest.mark.sitl
def test_a_run_whose_follower_is_not_back_by_the_end_fails_the_recovered_check(tmp_path, capsys):
    code, printed, summary, _, _ = fly(tmp_path, capsys, "wing:mode_change@10-58")
    assert code == 1 and not summary["checks"]["recovered"]
    assert summary["faults"][0]["recovered_after_s"]["wing"] is None
    assert "FAILED" in printed and "recovered" in printed and "wing never" in printed


@pytest.mark.sitl
def test_over_a_late_link_the_heartbeat_sent_before_the_switch_releases_nothing(tmp_path, capsys):
    # 0.5 s each way: the HEARTBEAT still in LOITER, sent just before the switch to GUIDED,
    # comes after the switch's COMMAND_ACK (guidance/guide/autopilot.py MODE_SETTLE_S). A 10 m
    # length scale keeps the loop's bandwidth, k1 / L = 0.15 rad/s, well inside what a
    # second of round trip allows (at L = 1 m, 1.5 rad/s, the wingman never settles).
    path = tmp_path / "pair.toml"
    path.write_text(PAIR.replace("length_scale_m = 1.0", "length_scale_m = 10.0"))
    out = tmp_path / "run"
    assert main(["run", str(path), "--out", str(out), "--no-rerun", "--link", "latency_s=0.5"]) == 0
    guidance = json.loads((out / "guidance.json").read_text())
    assert guidance["released"] == {} and not [e for e in guidance["events"] if e["kind"] == "lost"]
    assert "switched to" not in capsys.readouterr().err
