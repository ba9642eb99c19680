"""The end of a run (docs/mavlink.md, "The end of a flight"): when the mission's duration is
reached the guidance switches every aircraft to [mission] on_end's mode, the bridge flies
on until they are in it, and the summary reports each aircraft's final mode."""

import json

import numpy as np
import pytest
from pair_runs import pair_mission

from sitl.mission import load_mission
from sitl.records import load_truth
from sitl.runs import run_mission

pytestmark = pytest.mark.sitl


def fly(tmp_path, on_end=None):
    path = pair_mission(tmp_path)
    if on_end is not None:
        path.write_text(path.read_text().replace("[mission]\n", f'[mission]\non_end = "{on_end}"\n', 1))
    mission = load_mission(path)
    return mission, run_mission(mission, tmp_path / "run", rerun=False)


@pytest.mark.parametrize(("on_end", "mode"), [(None, "LOITER"), ("rtl", "RTL")])
def test_every_aircraft_ends_the_run_in_the_end_mode(tmp_path, on_end, mode):
    mission, result = fly(tmp_path, on_end)
    assert result.guide_rc == 0 and result.bridge_rc == 0
    assert [v["final_mode"] for v in result.summary["vehicles"]] == [mode, mode]
    assert {v["end_result"] for v in result.summary["vehicles"]} == {"confirmed"}
    run = tmp_path / "run"
    bridge = json.loads((run / "bridge.json").read_text())
    assert bridge["final_modes"] == {"lead": mode, "wing": mode}
    # the bridge's own record of the switch, after the mission's duration
    switches = [e for e in bridge["events"] if e["kind"] == "mode" and e["text"].endswith(f"-> {mode}")]
    assert sorted(e["vehicle"] for e in switches) == ["lead", "wing"]
    assert all(e["time_s"] >= mission.duration_s for e in switches)
    # the truth record is the mission's, to its duration; the end is flown after it
    truth = load_truth(run / "truth.npz")
    assert truth.time_s[-1] == mission.duration_s and 0 < bridge["end_s"] <= 1.0 + 1e-9
    assert np.all(np.diff(truth.time_s) > 0)
    assert result.summary["checks"]["contact"]
