"""The end of a flight against a fake ArduPlane (tests/support/arduplane_fake.py): every
aircraft the guidance flew is switched to [mission] on_end's mode with MAV_CMD_DO_SET_MODE,
as ArduPlane takes a mode change (GCS_Common.cpp ``_set_mode_common``), and each outcome
is recorded: confirmed by a HEARTBEAT, refused, or unanswered, never hung."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time

import pytest
from arduplane_fake import GUIDED, LOITER, ROOT, RTL, FakeArduPlane, apm, fly, short_paper_mission

from guidance.guide import Timing

#: Quick retries for the failure paths: 3 attempts 0.2 s apart, then 1.2 s for an answer (more
#: than the 1 s between HEARTBEATs, which confirm an accepted change).
QUICK = Timing(retry_s=0.2, ack_timeout_s=1.2)


def end_requests(fake: FakeArduPlane, system: int) -> list[tuple[int, object]]:
    """(tick, message) of every DO_SET_MODE to a mode other than GUIDED sent to ``system``."""
    return [(k, m) for k, m in fake.sent("COMMAND_LONG", system)
            if m.command == apm.MAV_CMD_DO_SET_MODE and int(m.param2) != GUIDED]


@pytest.mark.parametrize(("on_end", "mode", "name"), [("loiter", LOITER, "LOITER"), ("rtl", RTL, "RTL")])
def test_the_mission_end_switches_every_aircraft_and_a_heartbeat_confirms_it(tmp_path, on_end, mode, name):
    mission = dataclasses.replace(short_paper_mission(), on_end=on_end)
    fake = FakeArduPlane(mission)
    client = fly(mission, fake, tmp_path)
    result = json.loads((tmp_path / "guidance.json").read_text())
    assert result["end_reason"] == "mission" and result["end_mode"] == name and result["stopped_by"] is None
    for sid, aircraft in fake.aircraft.items():
        assert aircraft.mode == mode
        (tick, request), = end_requests(fake, sid)  # answered at once: asked once
        assert tick == fake.ticks  # at the first tick past the mission, not during it
        assert (int(request.param1), int(request.param2)) == (apm.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode)
    for vehicle in mission.vehicles:
        end = result["end"][vehicle.name]
        assert (end["mode"], end["result"], end["attempts"], end["answer"]) == (name, "confirmed", 1, "ACCEPTED")
        assert end["heartbeat_mode"] == name
    assert client.result.ticks == fake.ticks  # the law flew the mission's ticks only


def test_guided_leaves_them_in_guided_and_sends_nothing(tmp_path):
    mission = dataclasses.replace(short_paper_mission(), on_end="guided")
    fake = FakeArduPlane(mission)
    fly(mission, fake, tmp_path)
    result = json.loads((tmp_path / "guidance.json").read_text())
    assert result["end_mode"] is None
    for sid, aircraft in fake.aircraft.items():
        assert aircraft.mode == GUIDED and not end_requests(fake, sid)
    assert {e["result"] for e in result["end"].values()} == {"left"}


def test_a_refused_and_an_unanswered_mode_change_are_reported_and_do_not_hang(tmp_path):
    mission = short_paper_mission()
    fake = FakeArduPlane(mission, refuse_end={2}, ignore_end={3})
    started = time.monotonic()
    client = fly(mission, fake, tmp_path, timing=QUICK)
    assert time.monotonic() - started < 30  # bounded by the fake's own end window, not hung
    end = client.result.end
    assert (end["v0"]["result"], end["v0"]["attempts"]) == ("confirmed", 1)
    assert (end["v1"]["result"], end["v1"]["attempts"], end["v1"]["answer"]) == ("refused", 3, "FAILED")
    assert (end["v2"]["result"], end["v2"]["attempts"], end["v2"]["answer"]) == ("unanswered", 3, None)
    assert len(end_requests(fake, 2)) == 3 and len(end_requests(fake, 3)) == 3
    assert fake.aircraft[2].mode == GUIDED and fake.aircraft[3].mode == GUIDED  # what they did, reported
    # the refusal and the silence are counted with the other commands' answers
    assert client.result.commands["v1"]["DO_SET_MODE"]["FAILED"] == 3
    assert client.result.commands["v2"]["DO_SET_MODE"]["unacknowledged"] == 3


def test_a_guidance_that_hears_nothing_ends_every_aircraft_it_can_still_reach(tmp_path):
    mission = dataclasses.replace(short_paper_mission(duration_s=60.0))
    fake = FakeArduPlane(mission)
    fake.events[40] = lambda f: setattr(f, "silent", True)  # at 2 s: its downlink dies, its uplink works
    client = fly(mission, fake, tmp_path, idle_timeout_s=0.5, timing=QUICK)
    result = client.result
    assert result.lost_contact and result.end_reason == "link_lost"
    assert all(a.mode == LOITER for a in fake.aircraft.values())  # they heard the request
    # the guidance heard no answer: it says so, after its three attempts
    assert {(e["result"], e["attempts"]) for e in result.end.values()} == {("unanswered", 3)}


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signalled_formation_guide_leaves_its_aircraft_in_loiter(tmp_path, sig, code):
    mission_file = tmp_path / "long.toml"
    mission_file.write_text((ROOT / "missions" / "paper_example.toml").read_text())
    mission = short_paper_mission(duration_s=400.0)
    fake = FakeArduPlane(mission, lockstep=False).start()
    try:
        guide = subprocess.Popen(
            [sys.executable, "-m", "sitl.cli", "guide", str(mission_file), "--connect",
             f"udpout:127.0.0.1:{fake.port}", "--out", str(tmp_path)],
            stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        deadline = time.monotonic() + 60
        while not all(a.mode == GUIDED for a in fake.aircraft.values()):
            assert time.monotonic() < deadline and guide.poll() is None
            time.sleep(0.05)
        guide.send_signal(sig)
        _, err = guide.communicate(timeout=30)
    finally:
        fake.join()
    assert guide.returncode == code
    assert f"stopped by {sig.name}" in err and "v0 LOITER (confirmed)" in err and "Traceback" not in err
    assert all(a.mode == LOITER for a in fake.aircraft.values())
    result = json.loads((tmp_path / "guidance.json").read_text())
    assert result["stopped_by"] == sig.name and result["end_reason"] == "signal"
