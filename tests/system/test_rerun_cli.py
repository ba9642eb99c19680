"""`formation run`'s Rerun options and its progress bar: the default .rrd in the run
folder, --rrd, --no-rerun, --spawn without a display; one updating line on a terminal
and nothing otherwise; the logging-overhead measurement."""

import io

import pytest

from sitl.cli import main
from sitl.mission import load_mission
from sitl.runs import ProgressBar, ProgressFile, format_progress, logging_overhead, read_progress, run_mission
from sitl.viewer import read_recording

from helpers import quick_mission, short_mission


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


# ---- progress ----------------------------------------------------------------------


def test_progress_bar_draws_one_line_on_a_terminal_and_erases_it():
    screen = Terminal()
    bar = ProgressBar(300.0, stream=screen, show_after_s=0.0)
    assert bar.enabled
    bar(30.0, 0.5)
    bar(30.0, 0.5)  # unchanged: not drawn again
    bar(150.0, 1.5)
    bar.close()
    text = screen.getvalue()
    assert "\n" not in text
    assert text.count("\r") == 2 + 2  # two draws, then an erase (\r blanks \r)
    assert "150.0 / 300.0 s sim   50%  100.0x real time" in text
    assert text.endswith("\r") and text.rsplit("\r", 2)[1].strip() == ""  # erased before the table


def test_progress_bar_is_silent_off_a_terminal_and_on_short_runs():
    piped = io.StringIO()
    bar = ProgressBar(300.0, stream=piped, show_after_s=0.0)
    assert not bar.enabled
    bar(30.0, 0.5)
    bar.close()
    assert piped.getvalue() == ""
    screen = Terminal()
    short = ProgressBar(300.0, stream=screen, show_after_s=60.0)
    short(30.0, 0.5)
    short.close()
    assert screen.getvalue() == ""


def test_format_progress():
    assert format_progress(0.0, 100.0, 0.0).startswith("[" + "." * 30 + "]")
    assert format_progress(100.0, 100.0, 2.0) == "[" + "#" * 30 + "]   100.0 / 100.0 s sim  100%  50.0x real time"


def test_progress_file_round_trip(tmp_path):
    path = tmp_path / "progress"
    assert read_progress(path) is None
    writer = ProgressFile(path, interval_s=0.0)
    writer.on_tick(0.0, (), ())
    writer.on_tick(12.5, (), ())
    sim_s, wall_s = read_progress(path)
    assert sim_s == 12.5 and wall_s >= 0.0
    path.write_text("half a li")
    assert read_progress(path) is None


@pytest.mark.sitl
def test_run_reports_progress_while_it_flies(tmp_path):
    mission = load_mission(short_mission(tmp_path, "paper_example", 60.0))
    seen: list[tuple[float, float]] = []
    run_mission(mission, tmp_path / "run", rerun=False, progress=lambda sim_s, wall_s: seen.append((sim_s, wall_s)))
    assert seen, "no progress reported"
    sims = [s for s, _ in seen]
    assert sims == sorted(sims) and sims[0] >= 0.0 and sims[-1] <= 60.0
    assert not (tmp_path / "run" / "run.rrd").exists()


# ---- the command line --------------------------------------------------------------

@pytest.mark.sitl
def test_run_records_run_rrd_by_default_and_says_so(tmp_path, capsys):
    mission = quick_mission(tmp_path, 10.0)
    out = tmp_path / "run"
    assert main(["run", str(mission), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"rerun recording: {out / 'run.rrd'}" in printed
    assert "[" not in printed.split("\n")[0]  # no progress bar when stdout is not a terminal
    recording = read_recording(out / "run.rrd")
    assert len(recording.scalars("vehicles/v0/airspeed_mps/truth")[0]) == 201


@pytest.mark.sitl
def test_run_rrd_path_and_no_rerun(tmp_path, capsys):
    mission = quick_mission(tmp_path, 5.0)
    elsewhere = tmp_path / "elsewhere" / "flight.rrd"
    assert main(["run", str(mission), "--out", str(tmp_path / "a"), "--rrd", str(elsewhere)]) == 0
    assert elsewhere.exists() and not (tmp_path / "a" / "run.rrd").exists()
    assert f"rerun recording: {elsewhere}" in capsys.readouterr().out
    assert main(["run", str(mission), "--out", str(tmp_path / "b"), "--no-rerun"]) == 0
    assert not (tmp_path / "b" / "run.rrd").exists() and (tmp_path / "b" / "summary.json").exists()
    assert "rerun recording" not in capsys.readouterr().out
    assert main(["run", str(mission), "--no-rerun", "--rrd", str(elsewhere)]) == 2
    assert "--no-rerun" in capsys.readouterr().err


@pytest.mark.sitl
def test_spawn_without_a_display_writes_the_file_and_warns(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    mission = quick_mission(tmp_path, 5.0)
    out = tmp_path / "run"
    assert main(["run", str(mission), "--out", str(out), "--spawn"]) == 0
    assert "no display" in capsys.readouterr().err
    assert (out / "run.rrd").exists()


def test_bad_connect_url_is_refused(tmp_path, capsys):
    mission = quick_mission(tmp_path, 5.0)
    with pytest.raises(SystemExit) as exit_info:
        main(["run", str(mission), "--connect", "http://127.0.0.1:9876"])
    assert exit_info.value.code == 2
    assert "rerun+http://127.0.0.1:9876/proxy" in capsys.readouterr().err


@pytest.mark.sitl
def test_logging_overhead_runs_the_same_mission_both_ways(tmp_path):
    mission = load_mission(short_mission(tmp_path, "paper_example", 10.0))
    report = logging_overhead(mission, tmp_path / "bench", repeats=1)
    assert (tmp_path / "bench" / "with_rerun" / "run.rrd").exists()
    assert not (tmp_path / "bench" / "without_rerun" / "run.rrd").exists()
    ratio = report["wall_with_rerun_s"][0] / report["wall_without_rerun_s"][0]
    assert report["logging_overhead"] == pytest.approx(ratio)
    assert report["logging_overhead"] > 0
