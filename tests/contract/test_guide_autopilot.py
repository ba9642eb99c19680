"""The guidance against a fake ArduPlane (tests/arduplane_fake.py): the startup handshake
(heartbeat, parameters, streams, GUIDED), what it sends each tick, a mode change made by
someone else, an aircraft that will not go, and TIMESYNCs that are not ticks."""

import dataclasses
import json
import math

import numpy as np
import pytest
from arduplane_fake import (
    GUIDED,
    LOITER,
    OLD_PARAMS,
    ROOT,
    RTL,
    FakeArduPlane,
    G,
    apm,
    euler_roll,
    fly,
    short_paper_mission,
)

from guidance.guide import HandshakeError, Timing
from sitl.cli import main
from sitl.mission import load_mission


def attitude_targets(fake: FakeArduPlane, system: int) -> list[tuple[int, object]]:
    return fake.sent("SET_ATTITUDE_TARGET", system)


def test_startup_reads_parameters_asks_for_streams_and_switches_to_guided(tmp_path):
    mission = dataclasses.replace(short_paper_mission(), on_end="guided")  # the start alone: left in GUIDED
    fake = FakeArduPlane(mission)
    client = fly(mission, fake, tmp_path)
    hz = mission.rates.telemetry_hz
    for sid, aircraft in fake.aircraft.items():
        asked = {m.param_id for _, m in fake.sent("PARAM_REQUEST_READ", sid)}
        assert {"ROLL_LIMIT_DEG", "AIRSPEED_MIN", "AIRSPEED_MAX"} <= asked
        intervals = {(int(m.param1), m.param2) for _, m in fake.sent("COMMAND_LONG", sid)
                     if m.command == apm.MAV_CMD_SET_MESSAGE_INTERVAL}
        assert intervals == {(apm.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 1e6 / hz), (apm.MAVLINK_MSG_ID_ATTITUDE, 1e6 / hz),
                             (apm.MAVLINK_MSG_ID_VFR_HUD, 1e6 / hz), (apm.MAVLINK_MSG_ID_WIND, 1e6 / hz)}
        modes = [(k, m) for k, m in fake.sent("COMMAND_LONG", sid) if m.command == apm.MAV_CMD_DO_SET_MODE]
        assert len(modes) == 1
        (mode_tick, mode), = modes
        assert (int(mode.param1), int(mode.param2)) == (apm.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, GUIDED)
        assert aircraft.mode == GUIDED
        # nothing steers an aircraft before it is in GUIDED, and the parameters came first
        first_command = min(k for k, _ in attitude_targets(fake, sid) + fake.sent("COMMAND_INT", sid))
        assert first_command > mode_tick > 0
        assert not fake.sent("SET_MODE", sid)
    result = json.loads((tmp_path / "guidance.json").read_text())
    assert result["command_failures"] == 0 and result["error"] is None and result["clock"] == "lockstep"
    assert result["commands"]["v1"]["DO_SET_MODE"] == {"ACCEPTED": 1}
    assert client.result.setpoints_sent == sum(len(attitude_targets(fake, s)) for s in fake.aircraft)


def test_each_tick_sends_a_roll_only_attitude_target_with_the_coordinated_bank(tmp_path):
    mission = short_paper_mission()
    fake = FakeArduPlane(mission)
    fly(mission, fake, tmp_path)
    with np.load(tmp_path / "guidance.npz") as g:
        names = list(g["names"])
        bank, v, w = g["commanded_bank_rad"], g["commanded_airspeed_mps"], g["commanded_turn_rate_rps"]
    for name in ("v0", "v1", "v2"):
        sid, n = mission.system_id(name), names.index(name)
        sent = attitude_targets(fake, sid)
        assert sent
        for tick, m in sent:
            assert m.type_mask == 0xC6  # ignore pitch rate, yaw rate, throttle and attitude: ArduPlane's roll only
            assert (m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate, m.thrust) == (0, 0, 0, 0)
            # float32 quaternion: the roll comes back to about 1e-7 rad
            assert euler_roll(m.q) == pytest.approx(bank[tick, n], abs=2e-7)
            assert bank[tick, n] == pytest.approx(math.atan(v[tick, n] * w[tick, n] / G), rel=1e-12)
        # one every tick from the first on
        ticks = [k for k, _ in sent]
        assert ticks == list(range(ticks[0], fake.ticks))


def test_older_parameter_names_are_read_and_the_roll_limit_cuts_the_bank(tmp_path):
    mission = short_paper_mission()
    fake = FakeArduPlane(mission, params={**OLD_PARAMS, "LIM_ROLL_CD": 10.0})  # 0.1 degree
    client = fly(mission, fake, tmp_path)
    limit = math.radians(0.1)
    rolls = [abs(euler_roll(m.q)) for s in fake.aircraft for _, m in attitude_targets(fake, s)]
    assert max(rolls) == pytest.approx(limit, rel=1e-6)  # the followers' joins bank hard
    assert max(rolls) <= limit * (1 + 1e-6)
    out = client.result.aircraft["v1"]
    assert out["parameters"] == pytest.approx({"LIM_ROLL_CD": 10.0, "ARSPD_FBW_MIN": 0.01, "ARSPD_FBW_MAX": 1.0})
    assert out["output"]["bank_clamped"] > 0


def test_missing_parameters_stop_before_the_mode_is_touched(tmp_path):
    mission = short_paper_mission(20.0)
    fake = FakeArduPlane(mission, params={"ROLL_LIMIT_DEG": 45.0, "AIRSPEED_MIN": 0.01})
    with pytest.raises(HandshakeError, match=r"v0 \(system 1\): no parameter AIRSPEED_MAX or ARSPD_FBW_MAX within 2 s"):
        fly(mission, fake, tmp_path, timing=Timing(step_timeout_s=2.0))
    assert all(m.command != apm.MAV_CMD_DO_SET_MODE for _, m in fake.sent("COMMAND_LONG"))
    assert json.loads((tmp_path / "guidance.json").read_text())["error"].startswith("v0 (system 1)")


def test_an_aircraft_that_refuses_guided_ends_the_run_with_a_message_naming_it(tmp_path, capsys):
    mission_path = tmp_path / "paper.toml"
    text = (ROOT / "missions" / "paper_example.toml").read_text().replace("duration_s = 400.0", "duration_s = 30.0", 1)
    mission_path.write_text(text)
    mission = load_mission(mission_path)
    fake = FakeArduPlane(mission, refuse_guided={3}).start()
    try:
        rc = main(["guide", str(mission_path), "--connect", f"udpout:127.0.0.1:{fake.port}", "--out", str(tmp_path)])
    finally:
        fake.join()
    err = capsys.readouterr().err
    assert rc == 4
    assert "v2 (system 3): refused GUIDED (FAILED) 3 times; it stays in LOITER" in err
    assert "Traceback" not in err
    refusals = [m for _, m in fake.sent("COMMAND_LONG", 3) if m.command == apm.MAV_CMD_DO_SET_MODE]
    assert len(refusals) == 3


def test_an_aircraft_taken_out_of_guided_is_left_alone_and_its_child_carries_on(tmp_path, capsys):
    mission = short_paper_mission(6.0)
    fake = FakeArduPlane(mission)
    switch_tick = 50  # 2.5 s: a ground station chooses RTL for v1; its next heartbeat (3 s) says so
    fake.events[switch_tick] = lambda f: setattr(f.aircraft[2], "mode", RTL)
    client = fly(mission, fake, tmp_path)
    seen_tick = 60
    to_v1 = [k for k, _ in attitude_targets(fake, 2) + fake.sent("COMMAND_INT", 2)]
    assert max(to_v1) == seen_tick - 1  # commanded until the heartbeat showed RTL, not after
    assert [m for _, m in fake.sent("COMMAND_LONG", 2) if m.command == apm.MAV_CMD_DO_SET_MODE][1:] == []
    assert not fake.sent("SET_MODE", 2)
    assert fake.aircraft[2].mode == RTL
    child = [k for k, _ in attitude_targets(fake, 3)]
    assert child[-1] == fake.ticks - 1 and set(range(seen_tick, fake.ticks)) <= set(child)
    assert client.result.released == {"v1": {"time_s": seen_tick / mission.rates.guidance_hz, "mode": "RTL"}}
    assert "v1 (system 2) was switched to RTL at 3.00 s" in capsys.readouterr().err
    with np.load(tmp_path / "guidance.npz") as g:
        n = list(g["names"]).index("v1")
        assert np.isnan(g["commanded_bank_rad"][seen_tick:, n]).all()
        # to the last tick; the record's last row is the state after it, which no tick records
        assert np.isfinite(g["commanded_airspeed_mps"][seen_tick:-1, list(g["names"]).index("v2")]).all()


def test_an_autopilots_own_timesync_is_not_a_tick(tmp_path):
    mission = short_paper_mission()
    fake = FakeArduPlane(mission, extra_timesync=True)
    client = fly(mission, fake, tmp_path)
    answered = len(fake.sent("TIMESYNC"))  # the mission's ticks, then those of its end
    assert answered > fake.ticks
    ticks_ns = [int(round(k * 1000 / fake.hz)) * 1_000_000 for k in range(answered)]
    answers = [m for _, m in fake.sent("TIMESYNC")]
    assert [m.ts1 for m in answers] == ticks_ns  # one answer per lockstep tick, none to the autopilot's 777
    assert all(m.tc1 == m.ts1 for m in answers)
    # one with every burst; the fake stops after its last, unanswered in its record
    assert client.result.autopilot_timesync_requests == answered + 1
    assert client.result.clock == "lockstep" and client.result.ticks == fake.ticks


def test_without_lockstep_ticks_the_guidance_runs_on_its_own_clock(tmp_path):
    mission = short_paper_mission(3.0)
    fake = FakeArduPlane(mission, lockstep=False, extra_timesync=True)
    fake.ticks = 10_000  # the fake streams until the guidance is done
    client = fly(mission, fake, tmp_path)
    assert client.result.clock == "own"
    assert client.result.ticks > 0 and client.result.sim_time_s == pytest.approx(mission.duration_s)
    assert all(a.mode == LOITER for a in fake.aircraft.values())  # switched at the end, on its own clock
    assert all(attitude_targets(fake, sid) for sid in fake.aircraft)
    assert not [m for _, m in fake.sent("TIMESYNC")]  # nothing to answer


def test_a_lockstep_run_sends_the_same_bytes_twice(tmp_path):
    runs = []
    for k in range(2):
        mission = short_paper_mission()
        fake = FakeArduPlane(mission)
        fly(mission, fake, tmp_path / str(k))
        runs.append([bytes(m.get_msgbuf()) for _, m in fake.received])
    assert runs[0] == runs[1] and len(runs[0]) > 300


def test_an_aircraft_heard_under_another_system_id_is_named_with_what_was_heard(tmp_path):
    mission = short_paper_mission(10.0)
    fake = FakeArduPlane(mission)
    fake.aircraft[7] = fake.aircraft.pop(3)  # v2's autopilot left at another SYSID_THISMAV
    fake.encoders[7] = apm.MAVLink(None, srcSystem=7, srcComponent=1)
    with pytest.raises(HandshakeError, match=r"v2 \(system 3\): no HEARTBEAT from its autopilot within 1 s; "
                       r"its link udpout:127\.0\.0\.1:\d+ hears system\(s\) 7 instead"):
        fly(mission, fake, tmp_path, timing=Timing(heartbeat_timeout_s=1.0))


def test_guidance_npz_records_the_airspeed_in_force_and_what_the_law_was_given(tmp_path):
    mission = short_paper_mission()
    fake = FakeArduPlane(mission)
    fly(mission, fake, tmp_path)
    with np.load(tmp_path / "guidance.npz") as g:
        names = list(g["names"])
        sent_v, measured_w = g["sent_airspeed_mps"], g["measured_turn_rate_rps"]
        measured_v = g["measured_airspeed_mps"]
    for name in ("v1", "v2"):
        sid, n = mission.system_id(name), names.index(name)
        speeds = {k: m.param2 for k, m in fake.sent("COMMAND_INT", sid) if m.command == apm.MAV_CMD_GUIDED_CHANGE_SPEED}
        held = math.nan
        for k in range(fake.ticks):
            held = speeds.get(k, held)
            assert sent_v[k, n] == held or (math.isnan(held) and math.isnan(sent_v[k, n])), (name, k)
        assert np.isfinite(measured_v[:-1, n]).all() and np.isfinite(measured_w[:-1, n]).all()  # all but the last row
    # the root flies a steady 0.05 rad/s turn: its track rate, once the window has filled
    root = names.index("v0")
    assert measured_w[-21:-1, root] == pytest.approx(0.05, rel=1e-5)
