"""`formation run` fails loudly: a run that never converges, loses contact, stalls or
crashes exits with code 1, names the failed check on the table's last line
(``checks: FAILED <names>``) and records it in summary.json; a mission the validator
refuses exits with code 2, naming the file and the key.

Stalls and crashes cannot be flown. The validator, the envelope clamp and the
autopilot's protection (docs/aircraft.md) keep every accepted mission above stall and
off the ground, so the one real mission here is the lowest, slowest and steepest the
validator lets through, and it must pass. The stall and crash decisions are tested on
constructed truth records: a made-up flight is written where the bridge would write
its record, and the rest of ``formation run`` (summary, table, exit code) is real.
"""

import json
from pathlib import Path

import pytest
from constructed import vehicle_state
from pair_runs import pair_mission

from contract import FlownCommand
from sitl.cli import main
from sitl.cli import run as run_command
from sitl.mission import load_mission
from sitl.records import TruthRecorder
from sitl.runs import CRASH_HEIGHT_M, orchestrate, summarize

#: Two unicycles flying north at 2 m/s, the wingman 5 m behind the leader: with a
#: straight leader its adjoint orbit is that slot (eq. (19)), so it starts converged.
#: One c172p from the lowest height JSBSim trims at (20 m, aircraft/jsbsim_aircraft.py),
#: slowed to the envelope's minimum airspeed in the steepest turn a mission may ask for
#: there (45 deg of bank is g tan(45 deg) / 30 m/s = 18.7 deg/s; the validator refuses more):
#: the inner loop and its protection must keep it above stall and ground.
LOW_SLOW_STEEP = """\
[mission]
name = "low_slow_steep"
duration_s = 60.0

[gains]
k1_mps = 5.0
k2_rps = 0.15
length_scale_m = 60.0

[leader]
name = "solo"

[[leader.segments]]
duration_s = 10.0
airspeed_mps = 45.0

[[leader.segments]]
duration_s = 50.0
airspeed_mps = 30.0
turn_rate_dps = 18.5

[[vehicles]]
name = "solo"
aircraft = "c172p"
altitude_m = 20.0
airspeed_mps = 45.0
"""


def run_cli(capsys, mission: Path, out: Path, *extra: str) -> tuple[int, list[str]]:
    """``formation run MISSION --out OUT --no-rerun``, in process: exit code, failed checks."""
    code = main(["run", str(mission), "--out", str(out), "--no-rerun", *extra])
    stdout = capsys.readouterr().out
    checks = next(line for line in stdout.splitlines() if line.startswith("checks: "))
    failed = [] if checks == "checks: all passed" else checks.removeprefix("checks: FAILED ").split(", ")
    return code, failed


def summary_of(out: Path) -> dict:
    return json.loads((out / "summary.json").read_text())


def vehicle(summary: dict, name: str) -> dict:
    return next(v for v in summary["vehicles"] if v["name"] == name)


@pytest.mark.sitl
def test_the_pair_passes_every_check(tmp_path, capsys):
    # the mission the failures below are made from: each changes one thing
    code, failed = run_cli(capsys, pair_mission(tmp_path), tmp_path / "run")
    assert (code, failed) == (0, [])
    summary = summary_of(tmp_path / "run")
    assert summary["ok"] and all(summary["checks"].values())


@pytest.mark.sitl
@pytest.mark.parametrize(
    "changes",
    [
        # 60 m off its slot with 10 s to go: it closes at most |v_wing| + |v_slot| <= 4.5 m/s
        # (|u| <= v + k1 with ||sigma|| < 1), so it ends at least 15 m away
        {"wing_east_m": 60.0},
        # on its slot, but 1 nm is far below what float32 positions (LOCAL_POSITION_NED)
        # resolve: their spacing is 1.9e-6 m at 16-32 m from home
        {"tolerance_m": 1e-9},
    ],
    ids=["too_short", "tolerance_unreachable"],
)
def test_a_run_that_never_converges_fails(tmp_path, capsys, changes):
    code, failed = run_cli(capsys, pair_mission(tmp_path, **changes), tmp_path / "run")
    assert (code, failed) == (1, ["converged"])
    summary = summary_of(tmp_path / "run")
    assert summary["checks"]["converged"] is False and summary["ok"] is False
    assert vehicle(summary, "wing")["convergence_time_s"] is None


@pytest.mark.sitl
def test_a_run_that_ends_without_contact_fails(tmp_path, capsys):
    # the leader hears nothing from 5 s on, so it is in failsafe when the run ends; a
    # unicycle's loiter holds what it flew, so the wingman stays converged
    code, failed = run_cli(capsys, pair_mission(tmp_path), tmp_path / "run", "--mute", "lead@5-10")
    assert (code, failed) == (1, ["contact"])
    summary = summary_of(tmp_path / "run")
    assert summary["checks"]["contact"] is False and summary["ok"] is False
    assert vehicle(summary, "lead")["lost_contact"] and not vehicle(summary, "wing")["lost_contact"]
    # the last setpoint at 4.95 s, the failsafe 1 s later, to the end at 10 s
    assert vehicle(summary, "lead")["failsafe_s"] == pytest.approx(10.0 - 5.95, abs=1e-9)


@pytest.mark.parametrize("command", ["run", "validate"])
@pytest.mark.parametrize(
    ("changes", "key"),
    [({"tolerance_m": -1.0}, "mission.tolerance_m"), ({"wing_aircraft": "glider"}, "vehicles[1].aircraft")],
)
def test_a_refused_mission_exits_2_naming_the_file_and_key(tmp_path, capsys, command, changes, key):
    mission = pair_mission(tmp_path, **changes)
    out = tmp_path / "run"
    args = [command, str(mission)] + (["--out", str(out), "--no-rerun"] if command == "run" else [])
    assert main(args) == 2
    captured = capsys.readouterr()
    assert f"{mission}: {key}: " in captured.err
    assert captured.out == "" and not out.exists()  # nothing flown, nothing written


# ---- stall and crash -----------------------------------------------------------------


def write_constructed_truth(path: Path, mission, altitude_m, airspeed_mps) -> None:
    """A made-up truth record of ``mission``: every vehicle flies north from its start at
    its start airspeed, except that ``altitude_m(name, t)`` and ``airspeed_mps(name, t)``
    say its height and airspeed."""
    hz = mission.rates.guidance_hz
    n_ticks = round(mission.duration_s * hz)
    recorder = TruthRecorder(path, [v.name for v in mission.vehicles], n_ticks + 1)
    for k in range(n_ticks + 1):
        t = k / hz
        states = []
        for spec in mission.vehicles:
            v, h = airspeed_mps(spec.name, t), altitude_m(spec.name, t)
            flown = FlownCommand(spec.airspeed_mps, 0.0, spec.altitude_m)
            # calm air, flying north: heading, course and air-relative track are all 0
            states.append(vehicle_state(time_s=t, north_m=spec.north_m + spec.airspeed_mps * t, east_m=spec.east_m,
                                        altitude_m=h, airspeed_mps=v, ground_speed_mps=v, velocity_north_mps=v,
                                        flown=flown))
        recorder.on_tick(t, states, [False] * len(states))
    recorder.close()


def run_constructed(monkeypatch, capsys, tmp_path, mission_path, altitude_m, airspeed_mps):
    """``formation run`` with the constructed record in place of the flight: exit code,
    failed checks and the summary."""
    mission = load_mission(mission_path)

    def constructed_flight(mission, out_dir, **_):
        out_dir.mkdir(parents=True, exist_ok=True)
        write_constructed_truth(out_dir / "truth.npz", mission, altitude_m, airspeed_mps)
        report = summarize(mission, out_dir, wall_time_s=1.0)
        return orchestrate.RunResult(report.to_dict(), 0, 0, report)

    monkeypatch.setattr(run_command, "run_mission", constructed_flight)  # what `formation run` calls
    out = tmp_path / "run"
    code, failed = run_cli(capsys, mission_path, out)
    return code, failed, summarize(mission, out).to_dict()


def solo_c172p(tmp_path: Path) -> Path:
    path = tmp_path / "solo.toml"
    path.write_text(LOW_SLOW_STEEP.replace("altitude_m = 20.0", "altitude_m = 300.0"))
    return path


@pytest.mark.parametrize(("lowest_m", "crashed"), [(0.5, True), (1.5, False)])
def test_a_crash_in_a_constructed_truth_record_fails_the_run(monkeypatch, capsys, tmp_path, lowest_m, crashed):
    # a steady descent from 300 m to ``lowest_m`` above home; crashed means below 1 m
    def altitude(name, t):
        return 300.0 + (lowest_m - 300.0) * t / 60.0

    code, failed, summary = run_constructed(monkeypatch, capsys, tmp_path, solo_c172p(tmp_path),
                                            altitude, lambda name, t: 45.0)
    assert vehicle(summary, "solo")["min_altitude_m"] == pytest.approx(lowest_m)
    assert vehicle(summary, "solo")["crashed"] is crashed
    assert (code, failed) == ((1, ["no_crash"]) if crashed else (0, []))
    assert summary["checks"]["no_crash"] is not crashed


def test_a_unicycle_on_the_ground_in_a_constructed_truth_record_has_not_crashed(monkeypatch, capsys, tmp_path):
    # unicycles fly at 0 m (the paper's plane): a height says nothing about them
    code, failed, summary = run_constructed(monkeypatch, capsys, tmp_path, pair_mission(tmp_path),
                                            lambda name, t: 0.0, lambda name, t: 2.0)
    assert (code, failed) == (0, [])
    assert not vehicle(summary, "wing")["crashed"]


@pytest.mark.parametrize(("slowest_mps", "stalled"), [(24.9, True), (25.1, False)])
def test_a_stall_in_a_constructed_truth_record_fails_the_run(monkeypatch, capsys, tmp_path, slowest_mps, stalled):
    # one tick at ``slowest_mps``, around the c172p's 25.0 m/s stall (contract/envelopes.toml)
    def airspeed(name, t):
        return slowest_mps if t == 30.0 else 45.0

    code, failed, summary = run_constructed(monkeypatch, capsys, tmp_path, solo_c172p(tmp_path),
                                            lambda name, t: 300.0, airspeed)
    assert vehicle(summary, "solo")["stall_airspeed_mps"] == 25.0
    assert vehicle(summary, "solo")["min_airspeed_mps"] == slowest_mps
    assert (code, failed) == ((1, ["airspeed_above_stall"]) if stalled else (0, []))
    assert summary["checks"]["airspeed_above_stall"] is not stalled


def test_a_unicycle_that_stops_in_a_constructed_truth_record_fails_the_run(monkeypatch, capsys, tmp_path):
    # a unicycle's stall speed is 0, and Theorem 1 keeps every speed above it
    def airspeed(name, t):
        return 0.0 if (name, t) == ("wing", 5.0) else 2.0

    code, failed, summary = run_constructed(monkeypatch, capsys, tmp_path, pair_mission(tmp_path),
                                            lambda name, t: 0.0, airspeed)
    assert (code, failed) == (1, ["airspeed_above_stall"])
    assert not vehicle(summary, "wing")["airspeed_above_stall"] and vehicle(summary, "lead")["airspeed_above_stall"]


@pytest.mark.sitl
@pytest.mark.jsbsim
def test_the_lowest_slowest_steepest_real_mission_neither_stalls_nor_crashes(tmp_path, capsys):
    mission = tmp_path / "low_slow_steep.toml"
    mission.write_text(LOW_SLOW_STEEP)
    code, failed = run_cli(capsys, mission, tmp_path / "run")
    assert (code, failed) == (0, [])
    solo = vehicle(summary_of(tmp_path / "run"), "solo")
    assert solo["min_airspeed_mps"] > solo["stall_airspeed_mps"]
    assert solo["min_altitude_m"] > CRASH_HEIGHT_M


def test_a_leader_turning_beyond_its_bank_limit_is_refused_before_it_flies(tmp_path, capsys):
    # 25 deg/s at 30 m/s needs 53.6 deg of bank, beyond the c172p's 45 (contract/envelopes.toml)
    mission = tmp_path / "too_steep.toml"
    mission.write_text(LOW_SLOW_STEEP.replace("turn_rate_dps = 18.5", "turn_rate_dps = 25.0"))
    assert main(["run", str(mission), "--out", str(tmp_path / "run"), "--no-rerun"]) == 2
    captured = capsys.readouterr()
    assert f"{mission}: leader.segments: " in captured.err and "bank limit" in captured.err
    assert not (tmp_path / "run").exists()
