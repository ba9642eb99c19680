"""The in-process transport (sitl/runs/in_process.py, contract/wire/memory.py) flies what
`formation run` flies over MAVLink on loopback UDP.

Both paths run the same bridge and the same guidance client in lockstep, and a lockstep
run repeats bit for bit (docs/mavlink.md), so the summaries are compared for EXACT
equality, not to the float32 limit: every figure, except the two that time the machine
(``wall_time_s``, which the UDP path spends partly starting two Python processes, and
``real_time_factor`` = sim_time_s / wall_time_s). The truth records, the guidance records
and the tlogs (the downlink's bytes as the bridge packed them) are compared byte for byte.
The UDP run signs every packet (a fresh key, docs/security.md) and the in-process run does
not: signing changes datagrams, not what is flown.
"""

import threading
from pathlib import Path

import numpy as np
import pytest

from contract.wire import GUIDANCE_ADDRESS, MemoryPipe, PipeClosedError
from guidance.guide import GuidanceClient, LinkSpec
from sitl.bridge import Bridge
from sitl.mission import load_mission
from sitl.runs import RunError, run_mission, run_mission_in_process, write_fresh_key

from helpers import UNICYCLE_PAIR, short_mission

#: Figures that time the machine, not the flight (module docstring).
TIMED = ("wall_time_s", "real_time_factor")


def untimed(summary: dict) -> dict:
    """The summary less its wall-clock figures and the count of telemetry the guidance read:
    after the mission's end, while every aircraft is switched to its end mode, the guidance
    over UDP reads the bridge's last burst (one LOCAL_POSITION_NED, ATTITUDE, VFR_HUD and WIND
    per aircraft) before the bridge's end, in process it stops a burst earlier; the flight and
    every other count are the same."""
    out = {key: value for key, value in summary.items() if key not in TIMED}
    out["mavlink"] = {k: v for k, v in out["mavlink"].items() if k != "telemetry_received_by_guidance"}
    return out


def pair_mission(tmp_path: Path, duration_s: float = 20.0) -> Path:
    path = tmp_path / "pair.toml"
    path.write_text(UNICYCLE_PAIR.format(duration_s=duration_s))
    return path


def same_arrays(a: Path, b: Path) -> list[str]:
    """Names of the arrays that differ between two .npz files (NaN equal to NaN)."""
    left, right = np.load(a), np.load(b)
    assert left.files == right.files
    return [k for k in left.files
            if not np.array_equal(left[k], right[k], equal_nan=left[k].dtype.kind in "fc")]


def fly_both(mission_path: Path, out: Path, **options) -> tuple[dict, dict]:
    mission = load_mission(mission_path)
    udp = run_mission(mission, out / "udp", rerun=False, **options)
    memory = run_mission_in_process(mission, out / "memory", **options)
    for name in ("truth.npz", "guidance.npz"):
        assert same_arrays(out / "udp" / name, out / "memory" / name) == [], name
    for spec in mission.vehicles:
        tlog = f"{spec.name}.tlog"
        assert (out / "udp" / tlog).read_bytes() == (out / "memory" / tlog).read_bytes(), tlog
    return udp.summary, memory.summary


@pytest.mark.sitl
@pytest.mark.jsbsim
def test_the_default_mission_flies_the_same_in_process(tmp_path):
    # three JSBSim c172p in a strict circle (missions/circle_c172p.toml), cut to 30 s
    udp, memory = fly_both(short_mission(tmp_path, "circle_c172p", 30.0), tmp_path)
    assert untimed(memory) == untimed(udp)
    assert memory["mavlink"]["attitude_targets_flown"] > 0  # something was flown and compared


@pytest.mark.sitl
def test_a_unicycle_pair_over_a_lossy_late_link_flies_the_same_in_process(tmp_path):
    # ideal vehicles, a seeded radio that drops and delays packets (both ways) and a mute:
    # the bridge's radio, not the transport, decides what is lost
    udp, memory = fly_both(pair_mission(tmp_path), tmp_path, link="loss=0.2,latency_s=0.05,seed=7",
                           mutes=("wing@8-10",))
    assert untimed(memory) == untimed(udp)
    assert sum(memory["mavlink"]["ignored"].values()) + memory["mavlink"]["attitude_targets_flown"] > 0
    assert memory["faults"], "the mute is a fault the summary reports"


@pytest.mark.sitl
def test_signing_in_process_changes_no_figure_of_flight(tmp_path):
    mission = load_mission(pair_mission(tmp_path, 10.0))
    plain = run_mission_in_process(mission, tmp_path / "plain")
    signed = run_mission_in_process(mission, tmp_path / "signed",
                                    signing_key_file=write_fresh_key(tmp_path / "signing.key"))
    assert "signed" in (tmp_path / "signed" / "bridge.log").read_text()
    assert untimed(signed.summary) == untimed(plain.summary)
    assert same_arrays(tmp_path / "plain" / "truth.npz", tmp_path / "signed" / "truth.npz") == []


@pytest.mark.sitl
def test_a_mission_the_guidance_cannot_fly_raises_run_error_in_process_too(tmp_path):
    # the wingman's radio is down from the start: no HEARTBEAT of it ever reaches the
    # guidance (the lockstep ticks bypass the radios), so its session gives up after
    # Timing.heartbeat_timeout_s (30 s of the session's clock)
    mission = load_mission(pair_mission(tmp_path, 40.0))
    faults = ("wing:link_lost@0",)
    with pytest.raises(RunError) as over_udp:
        run_mission(mission, tmp_path / "udp", rerun=False, faults=faults)
    with pytest.raises(RunError) as in_process:
        run_mission_in_process(mission, tmp_path / "memory", faults=faults)
    assert "the guidance could not fly the mission" in str(in_process.value)
    assert "no HEARTBEAT" in str(in_process.value)
    assert str(in_process.value) == str(over_udp.value)
    assert not (tmp_path / "memory" / "summary.json").exists()
    assert bridge_threads() == []


def bridge_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == "bridge"]


def within(seconds: float, call) -> BaseException | None:
    """What ``call()`` raised, from another thread; fails the test if it has not ended in
    ``seconds`` (a hung run, not a slow one: a 10 s unicycle run takes well under a second)."""
    raised: list[BaseException] = []

    def target() -> None:
        try:
            call()
        except BaseException as err:
            raised.append(err)

    runner = threading.Thread(target=target, daemon=True)
    runner.start()
    runner.join(seconds)
    assert not runner.is_alive(), "the in-process run hung"
    return raised[0] if raised else None


@pytest.mark.sitl
def test_an_exception_in_the_bridge_ends_the_run_with_run_error(tmp_path, monkeypatch):
    original = Bridge._advance

    def failing(self, tick_s):
        if self._tick.time_s >= 2.0:
            raise RuntimeError("simulated vehicle failure")
        original(self, tick_s)

    monkeypatch.setattr(Bridge, "_advance", failing)
    mission = load_mission(pair_mission(tmp_path, 10.0))
    error = within(120.0, lambda: run_mission_in_process(mission, tmp_path / "run"))
    assert isinstance(error, RunError)
    assert "the bridge failed: RuntimeError: simulated vehicle failure" in str(error)
    assert "simulated vehicle failure" in (tmp_path / "run" / "bridge.log").read_text()
    assert bridge_threads() == []


@pytest.mark.sitl
def test_an_exception_in_the_guidance_stops_the_bridge(tmp_path, monkeypatch):
    original = GuidanceClient._step

    def failing(self, time_s):
        if time_s >= 2.0:
            raise ZeroDivisionError("a bug in the guidance")
        return original(self, time_s)

    monkeypatch.setattr(GuidanceClient, "_step", failing)
    mission = load_mission(pair_mission(tmp_path, 300.0))
    error = within(120.0, lambda: run_mission_in_process(mission, tmp_path / "run"))
    assert isinstance(error, ZeroDivisionError)  # a bug is raised as itself, not as a run that cannot fly
    assert bridge_threads() == []
    # the bridge stopped soon after, not at the mission's end: its record is short
    truth_s = np.load(tmp_path / "run" / "truth.npz")["time_s"]
    assert truth_s[-1] < 300.0


# ---- the pipe ----------------------------------------------------------------------


def test_the_pipe_keeps_datagram_boundaries_and_peers():
    pipe = MemoryPipe()
    bridge, guidance = pipe.bridge(), pipe.guidance(LinkSpec("memory"))
    assert bridge.receive(0.0) is None and bridge.destinations() == []
    bridge.send([b"lost"])  # nobody has spoken yet: nowhere to go
    guidance.send(b"\x01\x02")
    guidance.send(b"\x03")
    data, peer = bridge.receive(1.0)
    assert (data, peer.address, peer.datagrams) == (b"\x01\x02", GUIDANCE_ADDRESS, 1)
    data, peer = bridge.receive(1.0)
    assert (data, peer.datagrams) == (b"\x03", 2)
    bridge.send([b"a", b"b"])
    bridge.send([b"c"], to=[("127.0.0.1", 9)])  # not the guidance: dropped, counted as sent
    assert list(pipe.to_guidance) == [b"a", b"b"]
    assert bridge.datagrams_sent == 3
    bridge.forget(GUIDANCE_ADDRESS)
    assert bridge.destinations() == []


def test_a_waiting_end_wakes_on_a_datagram_and_a_broken_pipe_raises():
    pipe = MemoryPipe()
    bridge, guidance = pipe.bridge(), pipe.guidance(LinkSpec("memory"))
    got: list = []
    waiter = threading.Thread(target=lambda: got.append(bridge.receive(60.0)))
    waiter.start()
    guidance.send(b"\xfd")
    waiter.join(60.0)
    assert got[0][0] == b"\xfd"
    assert guidance.wait(0.0) is False and guidance.receive() == []
    bridge.close()
    assert guidance.receive() == []  # a closed bridge is silent, as a socket whose bridge exited
    pipe.break_("RuntimeError: boom")
    assert guidance.wait(60.0) is True
    with pytest.raises(PipeClosedError, match="boom"):
        guidance.receive()
