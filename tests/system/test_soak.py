"""The soak (issue item 7): the default mission flown for 30 simulated minutes over a link
that loses 20 % of packets each way and delays them 200 ms, with two hostile peers (one
unsigned, one signing with a wrong key: random bytes, broken frames, forged commands,
mode changes, parameters, lockstep answers, telemetry spoofed as the aircraft, and
replays of the signed telemetry they capture) attacking the bridge and the guidance the
whole run, and the parent of both wingmen lost and restored twice (its link for 30 s,
then its engine for 30 s). Nothing hostile is flown, nothing crashes, and every follower
comes back within tolerance after each fault (sitl/runs/recovery.py)."""

import json
import re
import threading
import time
from pathlib import Path

import pytest
from hostile import hostile_peer

from sitl.mission import load_mission
from sitl.runs import GUIDANCE_PORT_NAME, run_mission

from helpers import REPO_ROOT

ROOT = REPO_ROOT
DURATION_S = 1800.0
FAULTS = """
[link]
loss = 0.2
latency_s = 0.2
seed = 11

[[faults]]
vehicle = "lead"
kind = "link_lost"
start_s = 600.0
end_s = 630.0

[[faults]]
vehicle = "lead"
kind = "engine_out"
start_s = 1200.0
end_s = 1230.0
"""


def soak_mission(tmp_path: Path) -> Path:
    text = (ROOT / "missions" / "circle_c172p.toml").read_text()
    text = re.sub(r"^duration_s = 300\.0$", f"duration_s = {DURATION_S}", text, flags=re.MULTILINE)
    path = tmp_path / "soak.toml"
    path.write_text(text + FAULTS)
    return path


def wait_for(path: Path, timeout_s: float = 120.0) -> int:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if path.exists() and path.read_text().endswith("\n"):
            return int(path.read_text())
        time.sleep(0.05)
    raise AssertionError(f"{path} never appeared")


@pytest.mark.sitl
@pytest.mark.jsbsim
def test_thirty_minutes_of_loss_latency_attack_and_a_lost_parent(tmp_path):
    mission = load_mission(soak_mission(tmp_path))
    assert mission.duration_s == DURATION_S and len(mission.faults) == 2
    out = tmp_path / "run"
    out.mkdir()
    # the hostile peers are the bridge's fixed outputs: the signed telemetry it sends them is what they replay
    peers = [hostile_peer([("127.0.0.1", 9)], [1, 2, 3], seed=seed, rate_hz=150.0, bad_signature=bad)
             for seed, bad in ((1, False), (2, True))]
    outputs = [a for p in peers for a in ("--output", f"127.0.0.1:{p.address[1]}")]
    result: dict = {}

    def fly() -> None:
        result["run"] = run_mission(mission, out, rerun=False, extra_bridge_args=tuple(outputs))

    flight = threading.Thread(target=fly)
    flight.start()
    bridge_port, guidance_port = wait_for(out / "bridge.port"), wait_for(out / GUIDANCE_PORT_NAME)
    for peer in peers:
        peer.retarget([("127.0.0.1", bridge_port), ("127.0.0.1", guidance_port)])
        peer.start()
    flight.join(timeout=3600)
    sent = [peer.stop() for peer in peers]
    assert not flight.is_alive()
    summary = result["run"].summary  # both processes exited 0: nothing crashed
    bridge = json.loads((out / "bridge.json").read_text())
    guidance = json.loads((out / "guidance.json").read_text())

    # the attack happened, and was dropped by reason: two peers at 150 Hz for the whole flight
    # send thousands of packets, more the slower the machine flies the 30 minutes (8 166 idle)
    hostile_total = sum(sum(s.values()) for s in sent)
    assert hostile_total > 2_000 and all(s["replay"] > 0 and s["spoofed_telemetry"] > 0 for s in sent)
    ignored, dropped = bridge["counters"]["ignored"], guidance["signing_dropped"]
    print(f"hostile sent {sent}; bridge dropped {ignored}; guidance dropped {dropped}")
    assert ignored["unsigned"] > 0 and ignored["bad_signature"] > 0 and ignored["replayed"] > 0
    assert dropped["unsigned"] > 0 and dropped["bad_signature"] > 0 and dropped["replayed"] > 0
    # nothing hostile was flown: a forged target that got through would be refused as
    # not_in_control (the guidance holds every aircraft), a forged mode change would show below
    assert ignored["not_in_control"] == 0 and ignored["not_guided"] == 0
    modes = [e for e in bridge["events"] if e["kind"] == "mode"]
    # each aircraft: its start into GUIDED, and nothing else while the mission flies (the
    # faults switch no modes); at its end, into the end mode (on_end's default, LOITER)
    during = [e for e in modes if e["time_s"] <= mission.duration_s]
    assert len(during) == 3 and all(e["time_s"] < 5.0 and e["text"].endswith("GUIDED") for e in during)
    assert sorted(e["text"] for e in modes if e["time_s"] > mission.duration_s) == ["mode GUIDED -> LOITER"] * 3

    # the formation held: every check, every follower back after each fault
    assert summary["ok"], summary["checks"]
    assert [(f["kind"], f["vehicle"]) for f in summary["faults"]] == [("link_lost", "lead"), ("engine_out", "lead")]
    for fault in summary["faults"]:
        assert all(s is not None for s in fault["recovered_after_s"].values()), fault
    lost = [e for e in guidance["events"] if e["kind"] == "lost"]
    assert [e["vehicle"] for e in lost] == ["lead", "lead"]
