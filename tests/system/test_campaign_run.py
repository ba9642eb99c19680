"""Campaigns flown on local Ray (sitl/campaign/runner.py, docs/campaigns.md): eight runs of a
two-unicycle mission end to end over MAVLink with two workers, one row per run with the
parameters its variant says; a second command flies nothing and gives the same table; an
interrupted campaign flies only the runs it lacks; a variant that cannot be a mission is
refused before anything flies; a run that cannot fly is a row; without Ray, a clear message."""

import csv
import json
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from guidance.mission import MissionError
from sitl.campaign import ROW_NAME, figures, fly_variant, load_campaign, ray_cluster, run_campaign, run_folder, runner
from sitl.cli import main
from sitl.runs import RunError

from helpers import UNICYCLE_PAIR

# the wingman 5 m behind a straight-flying leader, 20 s long
PAIR = UNICYCLE_PAIR.format(duration_s=20.0)

CAMPAIGN = """\
[campaign]
mission = "pair.toml"
seed = 11
samples = 4

[[vary]]
key = "gains.k1_mps"
values = [{k1}]

[[vary]]
key = "vehicles.wing.north_m"
uniform = [90.0, 99.0]
"""
KEYS = ["gains.k1_mps", "vehicles.wing.north_m"]


def write_campaign(folder, k1="1.0, 2.0"):
    (folder / "pair.toml").write_text(PAIR)
    path = folder / "c.toml"
    path.write_text(CAMPAIGN.format(k1=k1))
    return path


def table_rows(out):
    with (out / "results.csv").open() as file:
        return list(csv.DictReader(file))


def without_clock(rows):
    """The rows without what the wall clock sets: a lockstep run repeats everything else."""
    return [{k: v for k, v in r.items() if k not in ("real_time_factor", "wall_time_s")} for r in rows]


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    folder = tmp_path_factory.mktemp("campaign")
    path = write_campaign(folder)
    out = folder / "out"
    seen = []
    result = run_campaign(load_campaign(path), out, workers=2, progress=lambda *a: seen.append(a))
    return path, out, result, seen


@pytest.mark.sitl
def test_eight_runs_fly_on_two_workers_with_the_parameters_their_variants_say(flown):
    path, out, result, seen = flown
    variants = load_campaign(path).variants()
    assert len(variants) == 8 and result.flown == 8 and result.failed == 0
    assert [r["run"] for r in result.rows] == list(range(8))
    for row, variant in zip(result.rows, variants, strict=True):
        assert {k: row[k] for k in KEYS} == variant.parameters
        assert (row["sample"], row["seed"], row["status"]) == (variant.sample, 11, "flown")
        # the run flew the mission its folder holds, with the variant's values in it
        mission = tomllib.loads((run_folder(out, variant.index) / "mission.toml").read_text())
        assert mission["gains"]["k1_mps"] == variant.parameters["gains.k1_mps"]
        assert mission["vehicles"][1]["north_m"] == variant.parameters["vehicles.wing.north_m"]
        summary = json.loads((run_folder(out, variant.index) / "summary.json").read_text())
        assert row == {**row, **figures(summary)}
        assert not (run_folder(out, variant.index) / "run.rrd").exists()
    # the wingman starts 1-10 m short of its slot and closes it: every run converges (PAIR's test)
    assert all(r["ok"] and r["converged"] for r in result.rows)
    assert seen[0] == (0, 8, 0) and seen[-1] == (8, 8, 0) and len(seen) == 9


@pytest.mark.sitl
def test_results_csv_and_parquet_hold_the_same_rows(flown):
    _, out, result, _ = flown
    parquet = pq.read_table(out / "results.parquet").to_pylist()
    assert parquet == result.rows
    csv_rows = table_rows(out)
    assert list(csv_rows[0]) == runner.columns(load_campaign(flown[0]))
    for text, row in zip(csv_rows, result.rows, strict=True):
        assert float(text["vehicles.wing.north_m"]) == row["vehicles.wing.north_m"]  # repr round-trips
        assert float(text["worst_settled_error_m"]) == row["worst_settled_error_m"]


@pytest.mark.sitl
def test_in_process_runs_give_the_rows_of_the_mavlink_runs(flown, tmp_path):
    path, _, result, _ = flown
    path.write_text(path.read_text().replace("[campaign]\n", '[campaign]\ntransport = "in_process"\n'))
    try:
        again = run_campaign(load_campaign(path), tmp_path / "in_process", workers=2)
    finally:
        path.write_text(path.read_text().replace('transport = "in_process"\n', ""))
    assert again.flown == 8 and again.failed == 0
    # the same bridge and guidance, the same bytes in memory: every figure but the clock's equal
    assert without_clock(again.rows) == without_clock(result.rows)
    assert not list((tmp_path / "in_process").glob("runs/*/bridge.port"))  # no socket was bound


@pytest.mark.sitl
def test_the_same_command_again_flies_nothing_and_gives_the_same_table(flown, capsys):
    path, out, _, _ = flown
    before = table_rows(out)
    mtimes = {p: p.stat().st_mtime_ns for p in out.glob(f"runs/*/{ROW_NAME}")}
    assert len(mtimes) == 8
    assert main(["campaign", str(path), "--out", str(out), "--workers", "2"]) == 0
    printed = capsys.readouterr()
    assert "8 runs (0 flown now): 8 passed every check" in printed.out
    assert printed.err.endswith("8/8 runs, 0 failing, done\n")
    assert {p: p.stat().st_mtime_ns for p in mtimes} == mtimes
    assert table_rows(out) == before


@pytest.mark.sitl
def test_an_interrupted_campaign_flies_only_the_runs_it_lacks(flown):
    path, out, result, _ = flown
    # an interruption leaves runs without their row (never half of one: it is written whole)
    for index in (2, 5):
        (run_folder(out, index) / ROW_NAME).unlink()
    kept = {p: p.stat().st_mtime_ns for p in out.glob(f"runs/*/{ROW_NAME}")}
    again = run_campaign(load_campaign(path), out, workers=2)
    assert again.flown == 2
    assert {p: p.stat().st_mtime_ns for p in kept} == kept
    assert without_clock(again.rows) == without_clock(result.rows)  # lockstep: the same runs again


def test_a_variant_that_cannot_be_a_mission_is_refused_before_anything_flies(tmp_path, capsys):
    path = write_campaign(tmp_path, k1="1.0, -2.0")
    out = tmp_path / "out"
    with pytest.raises(MissionError, match=r"run 4 \(gains.k1_mps=-2, vehicles.wing.north_m=9\d\.\d+\)"):
        run_campaign(load_campaign(path), out)
    assert not out.exists()
    assert main(["campaign", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "c.toml: run 4" in err and "gains.k1_mps: expected a positive number, got -2" in err
    assert not out.exists()


def test_a_bad_campaign_file_is_told_with_its_key(tmp_path, capsys):
    path = write_campaign(tmp_path)
    path.write_text(path.read_text().replace("uniform = [90.0, 99.0]", "uniform = [99.0, 90.0]"))
    assert main(["campaign", str(path)]) == 2
    assert "vary[1].uniform: expected low < high" in capsys.readouterr().err


def test_without_ray_the_command_says_how_to_install_it(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray now raises ImportError
    path = write_campaign(tmp_path)
    assert main(["campaign", str(path), "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err.strip() == "formation campaign needs Ray: pip install 'formation[campaign]'"
    assert not list((tmp_path / "out").glob("runs/*"))


def test_a_run_that_cannot_fly_is_a_row_with_its_reason(tmp_path, monkeypatch):
    campaign = load_campaign(write_campaign(tmp_path))
    variant = campaign.variants()[3]

    def fails(*args, **kwargs):
        raise RunError("the bridge exited with code 1; see bridge.log")

    monkeypatch.setattr(runner, "run_mission", fails)
    row = fly_variant(campaign, variant, tmp_path / "out")
    assert row["status"] == "failed" and row["reason"] == "the bridge exited with code 1; see bridge.log"
    assert row["ok"] is None and row["run"] == 3 and row["gains.k1_mps"] == 1.0
    assert json.loads((run_folder(tmp_path / "out", 3) / ROW_NAME).read_text()) == row


def test_figures_take_the_worst_follower_and_the_least_stall_margin():
    def vehicle(parent, rms, final, time_s, v_min, v_stall):
        return {"parent": parent, "formation_error_rms_m": rms, "formation_error_final_m": final,
                "convergence_time_s": time_s, "min_airspeed_mps": v_min, "stall_airspeed_mps": v_stall}

    summary = {"ok": False, "checks": {"converged": False}, "min_separation_m": 12.5, "real_time_factor": 3.0,
               "wall_time_s": 7.0, "mavlink": {"ignored": {"garbage": 2, "unsigned": 3}},
               "vehicles": [vehicle(None, None, None, None, 20.0, 15.0), vehicle("a", 1.0, 4.0, 30.0, 18.0, 15.0),
                            vehicle("a", 2.0, 3.0, None, 25.0, 15.0)]}
    got = figures(summary)
    assert (got["worst_settled_error_m"], got["worst_final_error_m"]) == (2.0, 4.0)
    assert got["worst_convergence_time_s"] is None  # a follower that never converged
    assert got["min_stall_margin_mps"] == 3.0 and got["setpoints_rejected"] == 5
    assert (got["ok"], got["converged"], got["min_separation_m"]) == (False, False, 12.5)


def test_a_run_that_fails_unforeseen_is_a_row_and_its_traceback_is_kept(tmp_path, monkeypatch):
    campaign = load_campaign(write_campaign(tmp_path))

    def breaks(*args, **kwargs):
        raise ValueError("no such figure")

    monkeypatch.setattr(runner, "run_mission", breaks)
    row = fly_variant(campaign, campaign.variants()[1], tmp_path / "out")
    folder = run_folder(tmp_path / "out", 1)
    assert row["status"] == "failed" and row["reason"].startswith("unexpected ValueError: no such figure")
    assert str(folder / runner.ERROR_NAME) in row["reason"]
    assert "raise ValueError" in (folder / runner.ERROR_NAME).read_text()
    assert json.loads((folder / ROW_NAME).read_text()) == row


def test_a_task_that_dies_is_a_failed_row_flown_again_on_resuming(tmp_path):
    campaign = load_campaign(write_campaign(tmp_path))
    variant = campaign.variants()[2]

    class DeadWorker:
        def get(self, ref):
            raise RuntimeError("the worker died")

    row = runner._row_of_task(DeadWorker(), object(), campaign, variant)
    assert row["status"] == "failed" and row["reason"] == "its Ray task failed: RuntimeError: the worker died"
    assert row["run"] == 2 and row["gains.k1_mps"] == variant.parameters["gains.k1_mps"]
    assert runner.done_rows(tmp_path / "out", campaign, [variant]) == {}  # no row.json: resuming flies it


@pytest.mark.sitl
def test_a_campaign_that_asks_keeps_each_runs_recording(tmp_path):
    path = write_campaign(tmp_path, k1="1.0")
    path.write_text(path.read_text().replace("samples = 4\n", "samples = 1\nkeep_rrd = true\n"))
    campaign = load_campaign(path)
    row = fly_variant(campaign, campaign.variants()[0], tmp_path / "out")
    assert row["status"] == "flown" and row["ok"]
    recording = run_folder(tmp_path / "out", 0) / "run.rrd"
    assert recording.is_file() and recording.stat().st_size > 0


def listening_addresses():
    """The local addresses of every listening TCP socket on this machine (/proc/net/tcp, tcp6)."""
    found = set()
    for name in ("tcp", "tcp6"):
        for line in Path(f"/proc/net/{name}").read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            if state == "0A":  # TCP_LISTEN
                found.add(local)
    return found


def is_loopback(local):
    address = local.split(":")[0]
    if len(address) == 8:  # IPv4, little-endian hex: 127.x.x.x ends in 7F
        return address.endswith("7F")
    # IPv6: ::1, or ::ffff:127.x.x.x (the IPv4-mapped loopback)
    return address == "00000000000000000000000001000000" or (
        address.startswith("0000000000000000FFFF0000") and address.endswith("7F"))


@pytest.mark.sitl
def test_ray_started_here_listens_on_the_loopback_address_only():
    before = listening_addresses()
    ray = ray_cluster.ray_for(local=True)
    assert runner._start_ray(ray, None, 1)
    try:
        opened = listening_addresses() - before
        assert opened, "Ray opened no listening socket"
        assert all(is_loopback(a) for a in opened), sorted(opened)
        assert ray.util.get_node_ip_address() == "127.0.0.1"
    finally:
        ray.shutdown()


@pytest.mark.sitl
@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM])
def test_a_campaign_stopped_midway_keeps_its_rows_and_the_same_command_flies_the_rest(tmp_path, stop):
    path, out = write_campaign(tmp_path), tmp_path / "out"
    command = [sys.executable, "-m", "sitl.cli", "campaign", str(path), "--out", str(out), "--workers", "1"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300.0
    while len(list(out.glob(f"runs/*/{ROW_NAME}"))) < 2 and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    process.send_signal(stop)
    _, err = process.communicate(timeout=120)
    done = len(list(out.glob(f"runs/*/{ROW_NAME}")))
    assert process.returncode == 130 and 2 <= done < 8, err
    assert f"interrupted with {done} of 8 runs done in {out}; the same command flies the rest" in err
    assert "Traceback" not in err
    again = run_campaign(load_campaign(path), out, workers=2)
    assert again.flown == 8 - done and again.failed == 0 and [r["run"] for r in again.rows] == list(range(8))
    assert all(r["ok"] for r in again.rows)
    assert len(table_rows(out)) == 8


def test_a_folder_of_another_campaign_is_refused_before_anything_flies(tmp_path, monkeypatch):
    path, out = write_campaign(tmp_path), tmp_path / "out"
    campaign = load_campaign(path)
    out.mkdir()
    runner.check_folder(out, campaign)
    record = json.loads((out / runner.CAMPAIGN_RECORD).read_text())
    assert (record["seed"], record["keys"], record["samples"]) == (11, KEYS, 4)
    runner.check_folder(out, campaign)  # the same campaign again: accepted
    monkeypatch.setattr(runner, "run_mission", lambda *a, **k: pytest.fail("nothing may fly"))
    # another seed: every draw differs, so no row of the folder would be its run's
    path.write_text(path.read_text().replace("seed = 11", "seed = 12"))
    with pytest.raises(MissionError) as info:
        run_campaign(load_campaign(path), out)
    assert info.value.path == str(out / runner.CAMPAIGN_RECORD)
    assert info.value.problems[0][0] == "seed" and "another --out" in info.value.problems[0][1]
    # the base mission edited: its digest differs
    path.write_text(path.read_text().replace("seed = 12", "seed = 11"))
    (tmp_path / "pair.toml").write_text(PAIR.replace("duration_s = 20.0", "duration_s = 21.0"))
    with pytest.raises(MissionError) as info:
        run_campaign(load_campaign(path), out)
    assert info.value.problems[0][0] == "mission_sha256"


def test_a_row_that_is_not_its_variants_is_refused_naming_the_run_and_key(tmp_path):
    path, out = write_campaign(tmp_path), tmp_path / "out"
    campaign = load_campaign(path)
    variant = campaign.variants()[5]
    folder = run_folder(out, 5)
    folder.mkdir(parents=True)
    row = runner._head(campaign, variant) | runner.failed_figures("test")
    (folder / ROW_NAME).write_text(json.dumps(row))
    assert runner.done_rows(out, campaign, campaign.variants())[5] == row
    # the grid changed under the folder: run 5 is now another point
    changed = load_campaign(write_campaign(tmp_path, k1="1.0, 2.5"))
    with pytest.raises(MissionError) as info:
        runner.done_rows(out, changed, changed.variants())
    assert info.value.path == str(folder / ROW_NAME)
    assert info.value.problems == [("gains.k1_mps", ("run 5 was flown with gains.k1_mps = 2.0, this campaign has "
                                                     "2.5; expected the same campaign, or another --out"))]


def test_each_task_reserves_the_cpus_the_campaign_names(tmp_path, monkeypatch):
    path = write_campaign(tmp_path)
    path.write_text(path.read_text().replace("samples = 4\n", "samples = 1\ncpus_per_run = 1.5\n"))
    campaign = load_campaign(path)

    class Task:
        def remote(self, campaign_, variant, out):
            return variant.index  # the "object ref": the run it stands for

    class RecordingRay:
        """A stand-in for Ray, already started elsewhere: records what each task asks for
        and hands back a not-flown row, so nothing flies."""

        def __init__(self):
            self.asked = []

        def is_initialized(self):
            return True

        def remote(self, **options):
            self.asked.append(options)
            return lambda function: Task()

        def wait(self, refs, num_returns):
            return refs[:1], refs[1:]

        def get(self, index):
            return runner._head(campaign, campaign.variants()[index]) | runner.failed_figures("not flown here")

    ray = RecordingRay()
    monkeypatch.setattr(runner, "ray_for", lambda local=False: ray)
    result = run_campaign(campaign, tmp_path / "out")
    assert ray.asked == [{"num_cpus": 1.5}]
    assert [r["run"] for r in result.rows] == [0, 1]
