"""A campaign's progress line (sitl/campaign/progress.py): runs done, failing and the time
left at the pace of the runs flown now; redrawn on a terminal, sparse in a log."""

import io

from sitl.campaign import LOG_INTERVAL_S, CampaignProgress, duration_text


class Clock:
    def __init__(self):
        self.now_s = 100.0

    def __call__(self):
        return self.now_s


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_the_time_left_is_the_pace_of_the_runs_flown_now():
    clock = Clock()
    progress = CampaignProgress("joinup", io.StringIO(), clock)
    # resumed with 100 of 400 done: those cost nothing and set no pace
    assert progress.line(100, 400, 2) == "campaign joinup [########......................] 100/400 runs, 2 failing"
    clock.now_s += 60.0
    # 20 runs in 60 s: 3 s a run, 280 runs left: 840 s
    assert progress.line(120, 400, 3).endswith("120/400 runs, 3 failing, 14 min 00 s left")
    assert progress.line(400, 400, 3).endswith("400/400 runs, 3 failing, done")


def test_a_log_gets_a_line_every_interval_and_the_last_one():
    clock, log = Clock(), io.StringIO()
    progress = CampaignProgress("c", log, clock)
    for done in range(10):
        progress(done, 10, 0)
        clock.now_s += LOG_INTERVAL_S / 4
    progress(10, 10, 1)
    progress.close()
    lines = log.getvalue().splitlines()
    assert [line.split()[3] for line in lines] == ["0/10", "4/10", "8/10", "10/10"]
    assert lines[-1].endswith("1 failing, done")


def test_a_terminal_line_is_redrawn_in_place_and_ended_on_close():
    clock, terminal = Clock(), Terminal()
    progress = CampaignProgress("c", terminal, clock)
    progress(0, 2, 0)
    clock.now_s += 5.0
    progress(1, 2, 0)
    progress.close()
    text = terminal.getvalue()
    assert text.count("\r") == 2 and text.endswith("\n") and text.count("\n") == 1
    assert "1/2 runs, 0 failing, 5 s left" in text


def test_durations_read_as_hours_minutes_or_seconds():
    assert [duration_text(s) for s in (12.4, 460.0, 7500.0, -3.0)] == ["12 s", "7 min 40 s", "2 h 05 min", "0 s"]
