"""The bridge past the mission's duration (sitl/bridge/loop.py): with an end mode it flies
on, as ArduPlane would, while a client switches every aircraft to it, stops after the burst
whose HEARTBEAT shows the last of them there, and keeps the truth record to the mission."""

import json

import numpy as np
from scripted import LOITER, command_long, fly_scripted

from aircraft import Unicycle
from contract import envelope_for
from contract.wire import mavlink
from sitl.bridge import BridgeConfig
from sitl.records import load_truth

C172 = envelope_for("c172p")
DURATION_S, HZ = 1.0, 20.0


def fleet():
    return [Unicycle(f"u{i}", airspeed_mps=40.0, physics_dt_s=0.05, envelope=C172) for i in range(2)]


def to_loiter_at(time_s):
    """A script that asks every system for LOITER with DO_SET_MODE at ``time_s``, as the guidance's end does."""
    def script(t, view):
        if abs(t - time_s) > 1e-9:
            return []
        return [command_long(sid, mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, LOITER)
                for sid in (1, 2)]
    return script


def config(tmp_path, **kwargs):
    return BridgeConfig(duration_s=DURATION_S, guidance_hz=HZ, telemetry_hz=HZ, bind_port=0, out_dir=tmp_path,
                        start_modes=("GUIDED", "GUIDED"), **kwargs)


def test_the_bridge_flies_past_the_mission_until_every_aircraft_shows_the_end_mode(tmp_path):
    result, client = fly_scripted(fleet(), config(tmp_path, end_mode="LOITER"), to_loiter_at(DURATION_S))
    # asked at the tick at t = duration, switched in it; the next burst carries the HEARTBEATs
    assert result.final_modes == {"u0": "LOITER", "u1": "LOITER"}
    assert result.end_s == 1 / HZ and result.sim_time_s == DURATION_S + 1 / HZ
    for sid in (1, 2):
        assert client.of("HEARTBEAT", sid)[-1].custom_mode == LOITER
    assert client.ended  # and then the mission end
    truth = load_truth(tmp_path / "truth.npz")
    assert len(truth.time_s) == round(DURATION_S * HZ) + 1 and truth.time_s[-1] == DURATION_S
    bridge = json.loads((tmp_path / "bridge.json").read_text())
    assert bridge["final_modes"] == {"u0": "LOITER", "u1": "LOITER"}
    # out of GUIDED counts as flying on its own, but not past the mission: the 1 s in GUIDED
    # is within GUIDED_TIMEOUT (3 s) of the start, so nothing
    assert bridge["failsafe_s"] == {"u0": 0.0, "u1": 0.0} and bridge["failsafe_entries"] == {"u0": 0, "u1": 0}


def test_without_an_end_mode_the_run_ends_at_its_duration_as_before(tmp_path):
    result, client = fly_scripted(fleet(), config(tmp_path), to_loiter_at(DURATION_S))
    assert result.end_s == 0.0 and result.sim_time_s == DURATION_S
    assert result.final_modes == {"u0": "GUIDED", "u1": "GUIDED"}  # the tick at duration is no tick
    assert not [m for m in client.of("TIMESYNC") if m.ts1 >= DURATION_S * 1e9]


def test_an_end_mode_nobody_asks_for_is_waited_for_the_end_window_only(tmp_path):
    result, _ = fly_scripted(fleet(), config(tmp_path, end_mode="LOITER", end_window_s=0.5))
    assert result.final_modes == {"u0": "GUIDED", "u1": "GUIDED"} and result.end_s == 0.5
    truth = load_truth(tmp_path / "truth.npz")
    assert len(truth.time_s) == round(DURATION_S * HZ) + 1
    assert np.all(np.diff(truth.time_s) > 0)


def test_aircraft_already_in_the_end_mode_end_the_run_at_once(tmp_path):
    cfg = BridgeConfig(duration_s=DURATION_S, guidance_hz=HZ, telemetry_hz=HZ, bind_port=0, out_dir=tmp_path,
                       end_mode="LOITER")  # they start in LOITER
    result, _ = fly_scripted(fleet(), cfg)
    assert result.end_s == 0.0 and result.final_modes == {"u0": "LOITER", "u1": "LOITER"}
    assert len(load_truth(tmp_path / "truth.npz").time_s) == round(DURATION_S * HZ) + 1
