"""The clock: lockstep determinism, lockstep and startup timeouts, real time, stop(), and the
lockstep tick's sender."""

import math
import socket
import threading
import time

import numpy as np
import pytest
from scripted import GUIDED as GUIDED_MODE
from scripted import ScriptedClient, change_speed, fly_scripted, roll_target, set_mode

from aircraft import Unicycle
from contract import envelope_for
from sitl.bridge import Bridge, BridgeConfig
from sitl.records import ARRAY_FIELDS, load_truth

C172 = envelope_for("c172p")
GUIDED = ("GUIDED", "GUIDED", "GUIDED")


def fleet():
    return [Unicycle(f"u{i}", -40.0 * i, 25.0 * i, 0.1, 40.0, 300.0, C172, 1 / 120) for i in range(3)]


def chase(time_s, view):
    """Commands that depend on the telemetry just received, as guidance's do; GUIDED is
    selected first, since only the peer that selected it steers (sitl/bridge/control.py)."""
    messages = [set_mode(system_id, GUIDED_MODE) for system_id in (1, 2, 3)] if time_s == 0.0 else []
    for system_id in (1, 2, 3):
        position = view.latest.get((system_id, "LOCAL_POSITION_NED"))
        east_m = position.y if position is not None else 0.0
        messages += [roll_target(system_id, 0.3 * math.sin(0.3 * time_s)),
                     change_speed(system_id, 40.0 + 0.01 * east_m)]
    return messages


@pytest.mark.sitl
def test_lockstep_runs_are_identical(tmp_path):
    runs = []
    for name in ("a", "b"):
        out_dir = tmp_path / name
        config = BridgeConfig(duration_s=5.0, bind_port=0, out_dir=out_dir, startup_timeout_s=10.0,
                              lockstep_timeout_s=10.0, start_modes=GUIDED)
        result, _ = fly_scripted(fleet(), config, chase)
        assert result.counters.lockstep_timeouts == 0
        runs.append(out_dir)
    a, b = (load_truth(d / "truth.npz") for d in runs)
    assert np.ptp(a.flown_airspeed_mps[:, 1]) > 0.1  # the commands did follow the telemetry
    assert np.array_equal(a.time_s, b.time_s)
    for name in ARRAY_FIELDS:
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=name == "flown_bank_rad"), name
    for vehicle in ("u0", "u1", "u2"):
        assert (runs[0] / f"{vehicle}.tlog").read_bytes() == (runs[1] / f"{vehicle}.tlog").read_bytes()


@pytest.mark.sitl
def test_a_client_that_goes_silent_does_not_hang_the_bridge(tmp_path):
    config = BridgeConfig(duration_s=1.0, bind_port=0, out_dir=tmp_path, lockstep_timeout_s=0.05,
                          startup_timeout_s=10.0, failsafe_timeout_s=0.5, start_modes=GUIDED)
    result, client = fly_scripted(fleet(), config, chase, answer=lambda tick: tick < 5)
    assert result.ticks == 20 and result.sim_time_s == 1.0
    assert client.ticks_answered == 5
    # every tick ended by an answer or by a timeout; the 15 unanswered ones by a timeout
    # (more if a loaded machine delayed an answer past 50 ms)
    assert result.counters.lockstep_answers + result.counters.lockstep_timeouts == 20
    assert result.counters.lockstep_timeouts >= 15
    assert [e.kind for e in result.events if e.kind.endswith("timeout")] == ["lockstep_timeout"]  # rate limited


@pytest.mark.sitl
def test_without_any_client_the_startup_wait_ends_and_the_aircraft_fly_on_their_own(tmp_path):
    config = BridgeConfig(duration_s=0.5, bind_port=0, out_dir=tmp_path, startup_timeout_s=0.2,
                          lockstep_timeout_s=0.02, failsafe_timeout_s=0.2)
    result = Bridge(fleet(), config).run()
    assert result.ticks == 10
    assert result.counters.lockstep_timeouts == 10
    assert [e.kind for e in result.events if e.kind.endswith("timeout")] == ["startup_timeout", "lockstep_timeout"]
    # never commanded: on their own once GUIDED_TIMEOUT (0.2 s) from the start has passed
    assert result.failsafe_s == pytest.approx({"u0": 0.3, "u1": 0.3, "u2": 0.3})
    truth = load_truth(tmp_path / "truth.npz")
    assert truth.failsafe[-1].all()


@pytest.mark.sitl
def test_a_client_may_start_after_the_bridge():
    bridge = Bridge(fleet(), BridgeConfig(duration_s=1.0, bind_port=0, startup_timeout_s=10.0,
                                          lockstep_timeout_s=10.0, start_modes=GUIDED))
    runner = threading.Thread(target=lambda: setattr(bridge, "result", bridge.run()))
    runner.start()
    time.sleep(0.2)  # the bridge has sent tick 0 to nobody and is waiting
    client = ScriptedClient(bridge.port, chase).start()
    runner.join(30)
    client.join()
    assert bridge.result.counters.lockstep_timeouts == 0
    assert client.ticks_answered == 20


@pytest.mark.sitl
def test_realtime_follows_the_wall_clock_times_speedup(tmp_path):
    config = BridgeConfig(duration_s=2.0, clock="realtime", speedup=10.0, bind_port=0, out_dir=tmp_path,
                          start_modes=GUIDED)
    result, client = fly_scripted(fleet(), config, chase)
    assert result.ticks == 40 and result.sim_time_s == 2.0
    assert result.wall_time_s >= 2.0 / 10.0 * 0.95  # never ahead of the wall clock
    assert not client.of("TIMESYNC")  # no lockstep requests in real time
    assert result.counters.attitude_targets_flown > 0
    truth = load_truth(tmp_path / "truth.npz")
    assert truth.flown_airspeed_mps[-1, 1] != 40.0  # the client's commands were flown


class StopAt:
    """A tick observer that asks the bridge to stop once sim time reaches ``time_s``."""

    def __init__(self, time_s: float) -> None:
        self.time_s = time_s
        self.bridge: Bridge | None = None

    def on_tick(self, time_s, states, failsafe) -> None:
        if time_s >= self.time_s and self.bridge is not None:
            self.bridge.stop()

    def on_event(self, time_s, vehicle, kind, text) -> None:
        pass

    def close(self) -> None:
        pass


@pytest.mark.sitl
def test_stop_ends_a_run_early(tmp_path):
    # stop() asked for during tick 10 (t = 0.5 s of 1000 s), as by another thread: that tick
    # is finished, no further one is flown, and the records are written
    config = BridgeConfig(duration_s=1000.0, clock="realtime", speedup=10.0, bind_port=0, out_dir=tmp_path)
    stop = StopAt(0.5)
    bridge = Bridge(fleet(), config, [stop])
    stop.bridge = bridge
    result = bridge.run()
    assert result.ticks == 11
    assert result.sim_time_s == pytest.approx(result.ticks / 20.0)
    truth = load_truth(tmp_path / "truth.npz")
    assert len(truth.time_s) == result.ticks + 1
    assert (tmp_path / "bridge.json").exists()


@pytest.mark.sitl
def test_an_output_nobody_listens_to_does_not_disturb_the_run():
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    closed_port = probe.getsockname()[1]
    probe.close()  # nothing listens there now: sends come back as ICMP port unreachable
    config = BridgeConfig(duration_s=2.0, bind_port=0, startup_timeout_s=10.0, lockstep_timeout_s=5.0,
                          outputs=(("127.0.0.1", closed_port),), start_modes=GUIDED)
    result, client = fly_scripted(fleet(), config, chase)
    assert result.counters.lockstep_timeouts == 0
    assert client.ticks_answered == 40
    assert result.counters.attitude_targets_flown == 3 * 40


@pytest.mark.sitl
def test_a_dead_client_costs_three_timeouts_then_the_bridge_flies_on(tmp_path):
    # docs/mavlink.md: after 3 unanswered ticks in a row the bridge stops waiting, so a
    # 1 s lockstep timeout does not turn a dead client into an hour-long run
    config = BridgeConfig(duration_s=5.0, bind_port=0, out_dir=tmp_path, lockstep_timeout_s=1.0,
                          startup_timeout_s=10.0, failsafe_timeout_s=0.5, start_modes=GUIDED)
    result, client = fly_scripted(fleet(), config, chase, answer=lambda tick: tick < 5)
    assert result.ticks == 100 and client.ticks_answered == 5
    assert result.counters.lockstep_timeouts == 95
    assert result.counters.lockstep_unwaited == 92  # every unanswered tick after the third


@pytest.mark.sitl
def test_an_answer_after_silence_brings_the_wait_back(tmp_path):
    # long enough that the bridge, running on without waiting, cannot finish before the
    # client's first late answer reaches it
    config = BridgeConfig(duration_s=120.0, bind_port=0, out_dir=tmp_path, lockstep_timeout_s=0.05,
                          startup_timeout_s=10.0, start_modes=GUIDED)
    result, _client = fly_scripted(fleet(), config, chase, answer=lambda tick: not 5 <= tick < 15)
    # the client skips its ticks 5-14: three waits, then the bridge flies on; the client's
    # next answer comes late, for a tick the bridge has left, but makes it wait again, so
    # answers are counted again (how many depends on how far the bridge ran ahead)
    assert result.counters.lockstep_unwaited >= 1
    assert result.counters.lockstep_answers > 5
    assert result.counters.lockstep_answers + result.counters.lockstep_timeouts == result.ticks == 2400
