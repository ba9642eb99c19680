"""A mission's [link] and [[faults]] (guidance/mission/links.py): read into the bridge's link
model and faults, every mistake named by file, key and what was expected, and the
command line's --link, --fault and --mute refused in one line with exit code 2."""

import copy
import json

import pytest
from mission_tables import BASE
from pair_runs import pair_mission

from contract import Direction, Fault, FaultKind, LinkQuality
from guidance.mission import FAULT_KEYS, LINK_KEYS, MissionError
from sitl.cli import main
from sitl.mission import parse_mission


def mission(**tables):
    data = copy.deepcopy(BASE)
    data.update(tables)
    return parse_mission(data, "m.toml")


def problems(**tables):
    with pytest.raises(MissionError) as info:
        mission(**tables)
    assert str(info.value).startswith("m.toml: ")
    return info.value.problems


def test_no_link_table_is_a_perfect_link_and_no_faults():
    m = mission()
    assert m.link.perfect_for(["lead", "w1", "w2"]) and m.faults == ()


def test_the_link_table_reads_its_layers():
    m = mission(link={"loss": 0.1, "latency_s": 0.2, "jitter_s": 0.05, "seed": 7, "uplink": {"latency_s": 0.3},
                      "vehicles": {"w2": {"loss": 0.5, "downlink": {"jitter_s": 0.0}}}})
    assert m.link.seed == 7
    assert m.link.quality("w1", Direction.UPLINK) == LinkQuality(0.1, 0.3, 0.05)
    assert m.link.quality("w2", Direction.DOWNLINK) == LinkQuality(0.5, 0.2, 0.0)


def test_faults_are_read_in_file_order():
    m = mission(faults=[{"vehicle": "w1", "kind": "link_lost", "start_s": 10.0, "end_s": 20.0},
                        {"vehicle": "w2", "kind": "mode_change", "start_s": 30.0, "mode": "LOITER"},
                        {"vehicle": "lead", "kind": "engine_out", "start_s": 50}])
    assert m.faults == (Fault("w1", FaultKind.LINK_LOST, 10.0, 20.0),
                        Fault("w2", FaultKind.MODE_CHANGE, 30.0, None, "LOITER"),
                        Fault("lead", FaultKind.ENGINE_OUT, 50.0))


@pytest.mark.parametrize(("table", "key", "expected"), [
    ({"loss": 1.5}, "link.loss", "expected a probability in [0, 1], got 1.5"),
    ({"loss": "high"}, "link.loss", "expected a number, got a string"),
    ({"latency_s": -0.1}, "link.latency_s", "expected a non-negative number"),
    ({"uplink": {"jitter_s": -1}}, "link.uplink.jitter_s", "expected a non-negative number"),
    ({"uplink": {"seed": 3}}, "link.uplink.seed", "unknown key"),
    ({"delay_s": 1}, "link.delay_s", "unknown key"),
    ({"seed": -1}, "link.seed", "expected an integer in"),
    ({"vehicles": {"ghost": {"loss": 0.1}}}, "link.vehicles.ghost", "expected a flown vehicle"),
    ({"vehicles": {"w1": 0.1}}, "link.vehicles.w1", "expected a table"),
    ({"vehicles": {"w1": {"downlink": {"loss": 2}}}}, "link.vehicles.w1.downlink.loss", "expected a probability"),
])
def test_a_bad_link_table_names_the_key_and_what_was_expected(table, key, expected):
    (found_key, why), = problems(link=table)
    assert found_key == key and expected in why


def fault(**changes):
    return {"vehicle": "w1", "kind": "link_lost", "start_s": 10.0, "end_s": 20.0, **changes}


@pytest.mark.parametrize(("faults", "key", "expected"), [
    ([fault(vehicle="ghost")], "faults[0].vehicle", "expected a flown vehicle"),
    ([fault(kind="gone")], "faults[0].kind", "expected one of 'link_lost'"),
    ([fault(start_s=-1.0)], "faults[0].start_s", "expected a non-negative number"),
    ([fault(start_s=100.0, end_s=None)], "faults[0].start_s", "expected a start before the run ends"),
    ([fault(end_s=5.0)], "faults[0].end_s", "expected an end after start_s"),
    ([fault(end_s=150.0)], "faults[0].end_s", "expected an end by the run's end (100 s)"),
    ([fault(mode="RTL")], "faults[0].mode", "only a mode_change fault takes a mode"),
    ([fault(kind="mode_change", mode="AUTO")], "faults[0].mode", "expected one of 'RTL', 'LOITER'"),
    ([fault(when=3)], "faults[0].when", "unknown key"),
    ([fault(), fault(start_s=15.0, end_s=25.0)], "faults[1].start_s", "overlaps fault 0"),
    ({"vehicle": "w1"}, "faults", "expected [[faults]] tables"),
])
def test_a_bad_fault_names_the_key_and_what_was_expected(faults, key, expected):
    found = problems(faults=[{k: v for k, v in f.items() if v is not None} for f in faults]
                     if isinstance(faults, list) else faults)
    (found_key, why), = found
    assert found_key == key and expected in why


def test_the_schema_lists_every_key_the_readers_take():
    assert {"loss", "latency_s", "jitter_s", "seed", "uplink", "downlink", "vehicles"} == LINK_KEYS
    assert {"vehicle", "kind", "start_s", "end_s", "mode"} == FAULT_KEYS


# ---- the command line --------------------------------------------------------------


@pytest.mark.parametrize(("extra", "expected"), [
    (["--link", "loss=2"], "formation run: --link: link loss must be in [0, 1], got 2.0"),
    (["--link", "loss"], "formation run: --link: expected KEY=VALUE pairs"),
    (["--fault", "wing:gone@1-2"], "formation run: --fault: expected NAME:KIND[=MODE]@START[-END]"),
    (["--fault", "ghost:link_lost@1-2"], "formation run: --fault ghost:link_lost@1-2: vehicle: expected a flown"),
    (["--fault", "wing:link_lost@1-20"], "formation run: --fault wing:link_lost@1-20: end_s: expected an end by"),
    (["--mute", "wing@5"], "formation run: --mute: expected NAME@START-END"),
    (["--mute", "wing@1-3", "--fault", "wing:commands_lost@2-4"], "--mute wing@1-3: start_s: overlaps fault 0"),
])
def test_bad_link_and_fault_options_are_refused_in_one_line(tmp_path, capsys, extra, expected):
    code = main(["run", str(pair_mission(tmp_path)), "--out", str(tmp_path / "run"), "--no-rerun", *extra])
    err = capsys.readouterr().err
    assert code == 2 and expected in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "run" / "bridge.json").exists()


def test_formation_sitl_refuses_them_too(tmp_path, capsys):
    assert main(["sitl", str(pair_mission(tmp_path)), "--link", "latency_s=-1"]) == 2
    assert "formation sitl: --link: link latency_s must be >= 0" in capsys.readouterr().err


@pytest.mark.sitl
def test_formation_run_passes_the_link_and_faults_to_the_bridge(tmp_path, capsys):
    code = main(["run", str(pair_mission(tmp_path)), "--out", str(tmp_path / "run"), "--no-rerun",
                 "--link", "loss=0.1,latency_s=0.1,seed=4", "--fault", "wing:telemetry_lost@2-3",
                 "--mute", "lead@4-5"])
    capsys.readouterr()
    assert code in (0, 1)
    bridge = json.loads((tmp_path / "run" / "bridge.json").read_text())
    link = bridge["counters"]["link"]
    assert link["totals"]["downlink"]["lost"] > 0 and link["totals"]["uplink"]["delayed"] > 0
    assert link["by_vehicle"]["wing"]["downlink"]["blocked"] > 0
    lead = link["by_vehicle"]["lead"]
    assert lead["uplink"]["blocked"] > 0 and lead["downlink"]["blocked"] == 0
    starts = [(e["time_s"], e["vehicle"], e["text"]) for e in bridge["events"] if e["kind"] == "fault_start"]
    assert starts == [(2.0, "wing", "telemetry_lost until 3 s"), (4.0, "lead", "commands_lost until 5 s")]
