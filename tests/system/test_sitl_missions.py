"""Shipped missions through the whole MAVLink path (bridge and guidance as separate
processes, lockstep): airspeed stays positive and above stall from the simulator's
truth, formations converge, and summary.json agrees with the tlogs."""

import dataclasses
import json
import math
import socket
import threading
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavutil

from contract import EkfOrigin, LocalFrame, OriginPlacement
from contract.wire import GUIDED_TIMEOUT_S, encoder, mavlink
from guidance.dialects import roll_quaternion
from guidance.guide import GuidanceClient
from sitl.arduplane import euler_from_quaternion
from sitl.bridge import Bridge, BridgeConfig
from sitl.mission import load_mission
from sitl.records import load_truth
from sitl.runs import build_vehicles, run_mission

from helpers import REPO_ROOT, short_mission

ROOT = REPO_ROOT
MISSIONS = ROOT / "missions"
pytestmark = pytest.mark.sitl


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Each issue-4 mission flown once through ``formation run``'s code path."""
    flown = {}
    for name in ("paper_example", "circle_c172p"):
        mission = load_mission(MISSIONS / f"{name}.toml")
        out = tmp_path_factory.mktemp(name)
        result = run_mission(mission, out)
        flown[name] = (mission, out, result.summary)
    return flown


@pytest.mark.parametrize("name", ["paper_example", "circle_c172p"])
def test_airspeed_stays_positive_and_above_stall(runs, name):
    mission, out, summary = runs[name]
    truth = load_truth(out / "truth.npz")
    assert truth.time_s[-1] == pytest.approx(mission.duration_s)
    for spec in mission.vehicles:
        airspeed = truth.airspeed_mps[:, truth.vehicle(spec.name)]
        assert airspeed.min() > 0
        assert airspeed.min() > spec.envelope.stall_airspeed_mps
    assert summary["checks"]["airspeed_above_stall"] and summary["ok"]


@pytest.mark.parametrize("name", ["paper_example", "circle_c172p"])
def test_formation_converges(runs, name):
    mission, _, summary = runs[name]
    for v in summary["vehicles"]:
        if v["parent"] is None:
            continue
        assert v["convergence_time_s"] is not None and v["convergence_time_s"] < 0.8 * mission.duration_s
        assert v["formation_error_final_m"] < mission.tolerance_m
        assert v["failsafe_s"] == 0.0
    assert summary["checks"]["converged"]


def test_paper_example_steady_state_is_what_prop_1_predicts(runs):
    _, _, summary = runs["paper_example"]
    v0, w0 = 0.06, 0.05  # Sec. V-A
    v1 = math.hypot(v0 - w0 * -0.1, w0 * -0.1)  # eq. (14), p_bar_01 = (-0.1, -0.1)
    v2 = math.hypot(v1 - w0 * 0.2, 0.0)  # eq. (14), p_bar_12 = (0, 0.2)
    by_name = {v["name"]: v for v in summary["vehicles"]}
    # float32 MAVLink fields limit the match to about 1e-7 relative
    assert by_name["v1"]["final_airspeed_mps"] == pytest.approx(v1, rel=1e-5)
    assert by_name["v2"]["final_airspeed_mps"] == pytest.approx(v2, rel=1e-5)
    for name in ("v0", "v1", "v2"):
        assert by_name[name]["final_turn_rate_rps"] == pytest.approx(w0, rel=1e-5)
    assert by_name["v1"]["final_relative_position_m"] == pytest.approx([-0.1, -0.1], abs=1e-5)
    assert by_name["v2"]["final_relative_position_m"] == pytest.approx([0.0, 0.2], abs=1e-5)


def test_circle_steady_speeds_follow_prop_1(runs):
    mission, _, summary = runs["circle_c172p"]
    w0 = mission.formation.profile.segments[0].turn_rate_rps
    v0 = mission.formation.profile.segments[0].airspeed_mps
    for v in summary["vehicles"]:
        if v["parent"] is None:
            continue
        off = mission.tree.member(v["name"]).offset
        expected = math.hypot(v0 - w0 * off.right_m, w0 * off.forward_m)  # eq. (14)
        # the autopilot holds airspeed to a few tenths of a m/s (docs/aircraft.md)
        assert v["final_airspeed_mps"] == pytest.approx(expected, abs=0.5)
        assert v["final_turn_rate_rps"] == pytest.approx(w0, rel=0.05)


def tlog_messages(path: Path, types: list[str]) -> list:
    log = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    found = []
    while (m := log.recv_match(type=types)) is not None:
        found.append(m)
    return found


#: What the guidance sends that the bridge counts as a command (each has a result).
COMMAND_TYPES = ["COMMAND_INT", "COMMAND_LONG", "SET_MODE"]
#: The GUIDED commands the guidance counts as sent (guidance.json's airspeed and altitude commands).
GUIDED_COMMANDS = {mavutil.mavlink.MAV_CMD_GUIDED_CHANGE_SPEED, mavutil.mavlink.MAV_CMD_GUIDED_CHANGE_ALTITUDE}


def mission_part(messages: list, end_ms: int) -> list:
    """``messages`` up to the mission's end (time_boot_ms ``end_ms``): the tlogs go on through
    the end, where the guidance switches every aircraft to its end mode after the duration
    (docs/mavlink.md, "The end of a flight"), which the summary's final state is not of."""
    for k, m in enumerate(messages):
        if getattr(m, "time_boot_ms", 0) > end_ms:
            return messages[:k]
    return messages


def placed(tlog: Path, frame: LocalFrame, end_ms: int) -> tuple[float, float, float, float]:
    """The last LOCAL_POSITION_NED of ``tlog`` up to ``end_ms``, placed in the mission's frame
    about the aircraft's GPS_GLOBAL_ORIGIN as the guidance places it: (north, east, vn, ve)."""
    messages = mission_part(tlog_messages(tlog, ["GPS_GLOBAL_ORIGIN", "LOCAL_POSITION_NED"]), end_ms)
    o = next(m for m in messages if m.get_type() == "GPS_GLOBAL_ORIGIN")
    local = [m for m in messages if m.get_type() == "LOCAL_POSITION_NED"][-1]
    north_m, east_m, _, vn, ve = OriginPlacement(EkfOrigin(o.latitude, o.longitude, o.altitude), frame).place(
        local.x, local.y, local.z, local.vx, local.vy)
    return north_m, east_m, vn, ve


@pytest.mark.parametrize("name", ["paper_example", "circle_c172p"])
def test_summary_agrees_with_the_tlogs(runs, name):
    mission, out, summary = runs[name]
    frame = LocalFrame(*mission.home)
    end_ms = round(summary["sim_time_s"] * 1000)
    attitude_targets = commands = guided = 0
    for v in summary["vehicles"]:
        kinds = ["VFR_HUD", "SET_ATTITUDE_TARGET", "LOCAL_POSITION_NED", *COMMAND_TYPES]
        messages = tlog_messages(out / f"{v['name']}.tlog", kinds)
        flown = mission_part(messages, end_ms)
        hud = [m.airspeed for m in flown if m.get_type() == "VFR_HUD"]
        local = [m for m in flown if m.get_type() == "LOCAL_POSITION_NED"]
        targets = [m for m in messages if m.get_type() == "SET_ATTITUDE_TARGET"]
        received = [m for m in messages if m.get_type() in COMMAND_TYPES]
        attitude_targets += len(targets)
        commands += len(received)
        guided += sum(1 for m in received if m.get_type() == "COMMAND_INT" and m.command in GUIDED_COMMANDS)
        # VFR_HUD carries the truth airspeed as float32 at every guidance tick
        assert min(hud) == pytest.approx(v["min_airspeed_mps"], rel=1e-6)
        assert hud[-1] == pytest.approx(v["final_airspeed_mps"], rel=1e-6)
        assert local[-1].time_boot_ms == end_ms
        assert all(m.target_system == v["system_id"] for m in targets + received)
        if v["parent"] is None:
            continue
        parent = next(p for p in summary["vehicles"] if p["name"] == v["parent"])
        # both placed in the mission's frame, as the guidance places them
        own_n, own_e, _, _ = placed(out / f"{v['name']}.tlog", frame, end_ms)
        p_n, p_e, p_vn, p_ve = placed(out / f"{parent['name']}.tlog", frame, end_ms)
        dn, de = own_n - p_n, own_e - p_e
        # in the parent's frame, its heading the air-relative track: in calm air the
        # direction of its ground velocity (float32 on the wire: 1e-7 rad, 1e-5 m at 85 m)
        track_rad = math.atan2(p_ve, p_vn)
        c, s = math.cos(track_rad), math.sin(track_rad)
        scale = max(1.0, abs(p_n), abs(p_e))
        assert [c * dn + s * de, -s * dn + c * de] == pytest.approx(v["final_relative_position_m"], abs=1e-6 * scale)
    link = summary["mavlink"]
    # setpoints accepted == sent became: every attitude target in the tlogs was flown and sent
    assert attitude_targets > 0
    assert attitude_targets == link["attitude_targets_received"] == link["attitude_targets_flown"]
    assert attitude_targets == link["attitude_targets_sent"]
    # and the guidance's GUIDED commands, and every command, each answered with a result
    assert guided > 0 and guided == link["commands_sent"]
    assert commands == link["commands_received"] == sum(link["command_results"].values())
    assert sum(link["ignored"].values()) == 0


def test_same_mission_twice_gives_the_same_summary(runs, tmp_path):
    mission, _, first = runs["paper_example"]
    second = run_mission(mission, tmp_path).summary
    wall = {"wall_time_s", "real_time_factor", "processes"}
    assert {k: v for k, v in first.items() if k not in wall} == {k: v for k, v in second.items() if k not in wall}


@pytest.mark.jsbsim
def test_a_jsbsim_mission_flown_twice_gives_identical_truth_and_tlogs(tmp_path):
    # 60 s of flight takes a few wall seconds: long enough for anything paced by the wall
    # clock (a heartbeat once a wall second, say) to land on different ticks in two runs
    mission = load_mission(short_mission(tmp_path, "circle_c172p", 60.0))
    first, second = tmp_path / "first", tmp_path / "second"
    for out in (first, second):
        run_mission(mission, out, rerun=False)
    with np.load(first / "truth.npz") as a, np.load(second / "truth.npz") as b:
        assert sorted(a.files) == sorted(b.files)
        for name in a.files:
            assert a[name].dtype == b[name].dtype and a[name].shape == b[name].shape, name
            assert a[name].tobytes() == b[name].tobytes(), name
    for spec in mission.vehicles:
        tlog = f"{spec.name}.tlog"
        assert (first / tlog).stat().st_size > 0
        assert (first / tlog).read_bytes() == (second / tlog).read_bytes(), tlog


def test_link_loss_triggers_the_failsafe_and_recovery(tmp_path):
    mission = load_mission(MISSIONS / "paper_example.toml")
    summary = run_mission(mission, tmp_path, mutes=("v1@100-110",)).summary
    v1 = next(v for v in summary["vehicles"] if v["name"] == "v1")
    # the last setpoint before the mute is at 99.95 s; the failsafe starts ArduPlane's
    # GUIDED_TIMEOUT (3 s, the mission's default) later and ends with the first setpoint at 110 s
    assert v1["failsafe_s"] == pytest.approx(110.0 - (99.95 + GUIDED_TIMEOUT_S), abs=0.06)
    events = json.loads((tmp_path / "bridge.json").read_text())["events"]
    kinds = [(e["vehicle"], e["kind"]) for e in events]
    assert ("v1", "failsafe") in kinds and ("v1", "failsafe_cleared") in kinds
    assert summary["checks"]["contact"]  # recovered before the end
    assert v1["formation_error_final_m"] < mission.tolerance_m
    for other in ("v0", "v2"):
        assert next(v for v in summary["vehicles"] if v["name"] == other)["failsafe_s"] == 0.0


class ControlWatch:
    """Tick observer: ``held`` is set at the first tick after the bridge flew an attitude
    target, so once some peer holds control (sitl/bridge/inbound.py: the first whose attitude
    target is flown, whose GUIDED command is accepted or whose lockstep answer comes takes it).
    While no one else speaks, that is the guidance."""

    def __init__(self) -> None:
        self.held = threading.Event()
        self.bridge: Bridge | None = None

    def on_tick(self, time_s, states, failsafe) -> None:
        if self.bridge is not None and self.bridge.counters.attitude_targets_flown > 0:
            self.held.set()

    def on_event(self, time_s, vehicle, kind, text) -> None:
        pass

    def close(self) -> None:
        pass


def fly_in_threads(mission, out: Path, hostile=None):
    """Bridge and guidance in this process (threads), with an optional hostile sender
    that starts once the guidance holds control (before that, it could take control itself)."""
    vehicles = build_vehicles(mission)
    config = BridgeConfig(duration_s=mission.duration_s, guidance_hz=mission.rates.guidance_hz,
                          telemetry_hz=mission.rates.telemetry_hz, bind_port=0, out_dir=out,
                          lockstep_timeout_s=5.0)
    watch = ControlWatch()
    bridge = Bridge(vehicles, config, [watch])
    watch.bridge = bridge
    thread = threading.Thread(target=bridge.run)
    thread.start()
    stop = threading.Event()
    attacker = None
    if hostile is not None:
        def attack() -> None:
            while not watch.held.wait(0.01):
                if stop.is_set():
                    return
            hostile(bridge.port, stop)

        attacker = threading.Thread(target=attack)
        attacker.start()
    GuidanceClient(mission, f"udpout:127.0.0.1:{bridge.port}").run()
    thread.join()
    stop.set()
    if attacker is not None:
        attacker.join()
    return load_truth(out / "truth.npz"), json.loads((out / "bridge.json").read_text())


def test_hostile_sender_changes_nothing_but_counters(tmp_path):
    mission = load_mission(MISSIONS / "paper_example.toml")
    mission = dataclasses.replace(mission, duration_s=60.0)
    rng = np.random.default_rng(2024)
    nan = float("nan")
    roll_only = 0xC6  # what the guidance sends: roll from q, no rates, no throttle

    def hostile(port, stop):
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        mav = encoder(77, 1)

        def attitude(target, q=(0.9, 0.43, 0.0, 0.0), mask=roll_only, component=1):
            return mav.set_attitude_target_encode(0, target, component, mask, list(q), 0, 0, 0, 0).pack(mav)

        def command_int(target, command, p2=nan, p3=nan):
            return mav.command_int_encode(target, 1, 0, command, 0, 0, 0.0, p2, p3, 0, 0, 0, 0.0).pack(mav)

        def command_long(target, command, p2=nan, p3=nan):
            return mav.command_long_encode(target, 1, command, 0, 0.0, p2, p3, 0, 0, 0, nan).pack(mav)

        packets = [
            attitude(9),  # wrong target system
            attitude(1, component=42),  # not the autopilot
            attitude(2, q=(nan, 0.4, 0.0, 0.0)),
            attitude(3, mask=0xC7),  # no angle, no throttle: nothing to fly
            attitude(1, q=(0.5, 0.87, 0.0, 0.0)),  # well-formed, a 120 degree bank: not in control
            command_int(2, mavlink.MAV_CMD_GUIDED_CHANGE_SPEED),  # NaN airspeed, not in control
            command_int(3, mavlink.MAV_CMD_GUIDED_CHANGE_ALTITUDE, p2=0.0, p3=nan),
            command_long(1, mavlink.MAV_CMD_GUIDED_CHANGE_SPEED, p2=500.0, p3=0.0),
            command_long(2, mavlink.MAV_CMD_DO_REPOSITION),  # COMMAND_INT only
            command_int(9, mavlink.MAV_CMD_GUIDED_CHANGE_SPEED, p2=30.0, p3=0.0),  # wrong target
        ]
        sent = 0
        while not stop.is_set() and sent < 400:
            sock.sendto(packets[sent % len(packets)], ("127.0.0.1", port))
            sock.sendto(rng.bytes(int(rng.integers(1, 300))), ("127.0.0.1", port))
            sent += 1
            stop.wait(0.002)
        sock.close()

    clean, clean_bridge = fly_in_threads(mission, tmp_path / "clean")
    attacked, attacked_bridge = fly_in_threads(mission, tmp_path / "attacked", hostile)
    for field in ("north_m", "east_m", "heading_rad", "airspeed_mps", "turn_rate_rps", "flown_airspeed_mps",
                  "flown_bank_rad", "mode"):
        np.testing.assert_array_equal(getattr(attacked, field), getattr(clean, field))
    ignored = attacked_bridge["counters"]["ignored"]
    # the old rejected reasons wrong_frame / wrong_mask / lateral_velocity name fields the
    # bridge no longer reads; their place is taken by no_attitude. A target sent outside
    # GUIDED (not_guided) needs an aircraft out of GUIDED, which changes the flight:
    # tests/test_bridge_attitude.py counts that one.
    for reason in ("wrong_target", "non_finite", "no_attitude", "not_in_control", "garbage"):
        assert ignored[reason] > 0, reason
    results = attacked_bridge["counters"]["command_results"]
    assert results.get("TEMPORARILY_REJECTED", 0) > 0 and results.get("COMMAND_INT_ONLY", 0) > 0
    assert "TEMPORARILY_REJECTED" not in clean_bridge["counters"]["command_results"]
    assert sum(clean_bridge["counters"]["ignored"].values()) == 0
    # setpoints_accepted became attitude_targets_flown; mode changes are the guidance's alone
    for counter in ("attitude_targets_flown", "mode_changes"):
        assert attacked_bridge["counters"][counter] == clean_bridge["counters"][counter], counter


def test_guidance_flies_a_real_time_bridge_from_its_telemetry(tmp_path):
    # no TIMESYNC ticks in real time: the guidance ticks on telemetry, at any speed-up.
    # How many ticks it manages at 20x depends on the machine, so nothing here counts them.
    mission = load_mission(MISSIONS / "paper_example.toml")
    mission = dataclasses.replace(mission, duration_s=40.0)
    vehicles = build_vehicles(mission)
    config = BridgeConfig(duration_s=40.0, guidance_hz=mission.rates.guidance_hz, clock="realtime",
                          speedup=20.0, bind_port=0, out_dir=tmp_path / "bridge")
    bridge = Bridge(vehicles, config)
    guide = GuidanceClient(mission, f"udpout:127.0.0.1:{bridge.port}", tmp_path / "guide")
    client = threading.Thread(target=guide.run)
    client.start()
    result = bridge.run()
    client.join()
    assert result.counters.telemetry_sent_by_type.get("TIMESYNC", 0) == 0
    assert result.counters.attitude_targets_flown > 0  # was setpoints_accepted
    assert sum(result.counters.ignored.values()) == 0  # was rejected
    # and the bridge flew the guidance's commands: from each vehicle's first attitude target
    # on, every flown bank is one the guidance computed, as it went on the wire (the roll of
    # its quaternion in float32, read back as the bridge reads it)
    truth = load_truth(tmp_path / "bridge" / "truth.npz")
    with np.load(tmp_path / "guide" / "guidance.npz") as g:
        names = [str(name) for name in g["names"]]
        commanded_bank = g["commanded_bank_rad"].copy()
    for name in truth.names:
        n, k = truth.vehicle(name), names.index(name)
        sent = {wire_bank_rad(b) for b in commanded_bank[:, k] if np.isfinite(b)}
        from_guidance = np.array([bank in sent for bank in truth.flown_bank_rad[:, n]])
        assert from_guidance.any(), name
        first = int(np.argmax(from_guidance))
        assert from_guidance[first:].all(), name


def wire_bank_rad(bank_rad: float) -> float:
    """The bank the bridge reads from the guidance's SET_ATTITUDE_TARGET for ``bank_rad``."""
    q = [float(np.float32(c)) for c in roll_quaternion(bank_rad)]
    return euler_from_quaternion(q)[0]
