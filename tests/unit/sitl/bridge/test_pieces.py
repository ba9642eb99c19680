"""The bridge's pieces on their own, without a run: control ownership, the two clock
policies against a fake inbox, the counters' keys, the config's conversions, the
observer fan-out, the run's records, an autopilot's targets and the socket wait."""

import json
import math
import socket
import time

import numpy as np
import pytest

from aircraft import Unicycle
from contract import DEFAULT_HOME, LOCKSTEP_SPIN_S, Clock, Envelope, tick_count
from contract.wire import Mode, mavlink, wait_readable
from sitl.arduplane import HostedSystem, resolve_rates_hz
from sitl.bridge import (
    FREE_RUN_AFTER_TIMEOUTS,
    LATE_DRAIN_LIMIT,
    POLL_S,
    BridgeConfig,
    ControlOwnership,
    Heard,
    LockstepClock,
    Observers,
    RealtimeClock,
    Timeout,
    Wait,
    display_request,
    tick_clock,
)
from sitl.records import BridgeCounters, BridgeResult, Ignored, RunRecords, check_record_names, load_truth

A = ("127.0.0.1", 40001)
B = ("127.0.0.1", 40002)


# ---- control ownership -----------------------------------------------------------


def test_nobody_steers_an_aircraft_until_a_peer_selects_guided():
    control = ControlOwnership(lambda: False)
    assert control.holder(1) is None
    assert not control.holds(1, A) and not control.holds(1, B)


def test_the_peer_that_last_selected_guided_steers_each_aircraft():
    control = ControlOwnership(lambda: False)
    control.selected_guided(1, A)
    assert control.holds(1, A) and not control.holds(1, B)
    assert control.holder(2) is None  # per aircraft
    control.selected_guided(1, B)  # an explicit selection hands it over
    assert control.holds(1, B) and not control.holds(1, A)
    control.released(1)  # taken out of GUIDED: nobody
    assert control.holder(1) is None
    control.restore(1, A)
    assert control.holds(1, A)
    control.restore(1, None)
    assert control.holder(1) is None


def test_the_clock_is_the_first_answerer_s_until_every_vehicle_is_in_failsafe():
    all_in_failsafe = [False]
    control = ControlOwnership(lambda: all_in_failsafe[0])
    assert control.may_clock(A) and control.may_clock(B) and control.clock is None
    control.claim_clock(A)
    assert control.clock == A and not control.may_clock(B)
    with pytest.raises(PermissionError):
        control.claim_clock(B)
    all_in_failsafe[0] = True
    assert control.may_clock(B)
    control.claim_clock(B)
    assert control.clock == B
    assert control.holder(1) is None  # the clock is not control


# ---- clocks ----------------------------------------------------------------------


class FakeInbox:
    """Answers handle_next from a script: each item is what one datagram held; None
    items (and the end of the script) mean nothing came, after waiting the timeout."""

    def __init__(self, heard=(), stop_after_calls=None):
        self.heard = list(heard)
        self.calls = []
        self.stop_after_calls = stop_after_calls

    def handle_next(self, timeout_s, spin_s=0.0):
        self.calls.append((timeout_s, spin_s))
        item = self.heard.pop(0) if self.heard else None
        if item is None and timeout_s > 0:
            time.sleep(timeout_s)
        return item

    def stopping(self):
        return self.stop_after_calls is not None and len(self.calls) >= self.stop_after_calls


def test_tick_clock_picks_the_policy():
    lockstep = tick_clock(Clock.LOCKSTEP, 0.05, 1.0, 1.0, 30.0)
    realtime = tick_clock(Clock.REALTIME, 0.05, 2.0, 1.0, 30.0)
    assert isinstance(lockstep, LockstepClock) and lockstep.sends_timesync
    assert isinstance(realtime, RealtimeClock) and not realtime.sends_timesync
    assert (lockstep.answer_timeout_s, lockstep.startup_timeout_s) == (1.0, 30.0)
    assert (realtime.tick_s, realtime.speedup) == (0.05, 2.0)


def test_lockstep_returns_at_the_answer_and_spins_for_it():
    clock = LockstepClock(answer_timeout_s=5.0, startup_timeout_s=5.0)
    inbox = FakeInbox([Heard.NOTHING, Heard.ANSWER, Heard.NOTHING])
    assert clock.serve(0, inbox) == Wait()
    assert len(inbox.calls) == 2  # the datagram after the answer waits for the next tick
    assert all(timeout_s <= POLL_S and spin_s == LOCKSTEP_SPIN_S for timeout_s, spin_s in inbox.calls)


def test_lockstep_times_out_first_on_the_startup_wait_then_on_the_answer_wait():
    clock = LockstepClock(answer_timeout_s=0.002, startup_timeout_s=0.004)
    assert clock.serve(0, FakeInbox()) == Wait(False, Timeout.STARTUP, 0.004)
    assert clock.serve(1, FakeInbox()) == Wait(False, Timeout.ANSWER, 0.002)
    assert clock.silent_ticks == 2
    assert [t.value for t in Timeout] == ["startup_timeout", "lockstep_timeout"]  # event kinds


def test_lockstep_stops_waiting_for_a_silent_client_until_it_answers_late():
    clock = LockstepClock(answer_timeout_s=0.002, startup_timeout_s=0.002)
    for tick in range(FREE_RUN_AFTER_TIMEOUTS):
        assert clock.serve(tick, FakeInbox()).missed is not None
    inbox = FakeInbox()
    assert clock.serve(3, inbox) == Wait(True, Timeout.ANSWER, 0.0)
    assert inbox.calls == [(0.0, 0.0)]  # polled once, no wait
    # an answer to an earlier tick, found while draining: the client is back
    assert clock.serve(4, FakeInbox([Heard.LATE_ANSWER])) == Wait(True, Timeout.ANSWER, 0.0)
    assert clock.silent_ticks == 1
    inbox = FakeInbox([Heard.ANSWER])
    assert clock.serve(5, inbox) == Wait()  # waited for again
    assert inbox.calls[0][1] == LOCKSTEP_SPIN_S and clock.silent_ticks == 0


def test_lockstep_drains_what_came_in_when_free_running():
    clock = LockstepClock(answer_timeout_s=0.002, startup_timeout_s=0.002)
    clock.silent_ticks = FREE_RUN_AFTER_TIMEOUTS
    assert clock.serve(0, FakeInbox([Heard.NOTHING, Heard.ANSWER])) == Wait(unwaited=True)
    assert clock.silent_ticks == 0


def test_lockstep_stopped_is_not_a_timeout():
    clock = LockstepClock(answer_timeout_s=10.0, startup_timeout_s=10.0)
    inbox = FakeInbox(stop_after_calls=1)
    assert clock.serve(0, inbox) == Wait()
    assert clock.silent_ticks == 0


def test_realtime_serves_until_the_next_tick_of_wall_time():
    clock = RealtimeClock(tick_s=0.02, speedup=2.0)
    with pytest.raises(RuntimeError):
        clock.serve(0, FakeInbox())
    start_s = time.monotonic()
    clock.start(start_s)
    inbox = FakeInbox([Heard.ANSWER, Heard.NOTHING])  # answers change nothing in real time
    assert clock.serve(1, inbox) == Wait()
    assert time.monotonic() >= start_s + 2 * 0.02 / 2.0
    assert all(timeout_s <= POLL_S and spin_s == 0.0 for timeout_s, spin_s in inbox.calls)


def test_realtime_running_late_handles_a_bounded_backlog_without_waiting():
    clock = RealtimeClock(tick_s=0.05, speedup=1.0)
    clock.start(time.monotonic() - 10.0)  # 200 ticks late
    inbox = FakeInbox([Heard.NOTHING] * (2 * LATE_DRAIN_LIMIT))
    assert clock.serve(0, inbox) == Wait()
    assert inbox.calls == [(0.0, 0.0)] * LATE_DRAIN_LIMIT


# ---- counters -------------------------------------------------------------------


def test_ignored_keys_and_their_order():
    # the keys and order of "ignored" in bridge.json (docs/mavlink.md)
    assert [r.value for r in Ignored] == [
        "wrong_target", "not_guided", "not_in_control", "non_finite", "no_attitude", "body_rates", "yaw_unused",
        "throttle_not_modelled", "groundspeed_not_modelled", "local_frame", "global_frame", "not_altitude",
        "garbage", "unsupported", "unsigned", "bad_signature", "replayed",
    ]
    counters = BridgeCounters()
    counters.ignore(Ignored.GARBAGE)
    counters.ignore(Ignored.GARBAGE)
    assert all(type(key) is str for key in counters.ignored)
    assert counters.ignored["garbage"] == 2 and sum(counters.ignored.values()) == 2
    assert json.loads(json.dumps(counters.ignored)) == counters.ignored


def test_command_results_are_counted_by_name():
    counters = BridgeCounters()
    for result in (mavlink.MAV_RESULT_ACCEPTED, mavlink.MAV_RESULT_FAILED, mavlink.MAV_RESULT_ACCEPTED,
                   mavlink.MAV_RESULT_COMMAND_INT_ONLY):
        counters.result(result)
    assert counters.command_results == {"ACCEPTED": 2, "FAILED": 1, "COMMAND_INT_ONLY": 1}


# ---- config ----------------------------------------------------------------------


def test_config_takes_a_clock_or_its_name():
    assert BridgeConfig(duration_s=1.0).clock is Clock.LOCKSTEP
    assert BridgeConfig(duration_s=1.0, clock="realtime").clock is Clock.REALTIME
    assert BridgeConfig(duration_s=1.0, clock=Clock.REALTIME).clock is Clock.REALTIME


def test_config_home_defaults_to_the_default_home():
    config = BridgeConfig(duration_s=1.0)
    assert config.home == DEFAULT_HOME
    assert BridgeConfig(duration_s=1.0, home_alt_m=12.0).home.alt_m == 12.0


@pytest.mark.parametrize(("duration_s", "guidance_hz"), [(1.01, 20.0), (0.3, 20.0), (7.0, 50.0)])
def test_config_ticks_are_the_clock_modules_count(duration_s, guidance_hz):
    config = BridgeConfig(duration_s=duration_s, guidance_hz=guidance_hz, telemetry_hz=guidance_hz)
    assert config.n_ticks == tick_count(duration_s, guidance_hz)


# ---- observers -------------------------------------------------------------------


class Seen:
    def __init__(self, log, name):
        self.log, self.name = log, name

    def on_tick(self, time_s, states, failsafe):
        self.log.append((self.name, "tick", time_s))

    def on_event(self, time_s, vehicle, kind, text):
        self.log.append((self.name, "event", kind))

    def close(self):
        self.log.append((self.name, "close"))


class SeenWithCommands(Seen):
    def on_commands(self, time_s, requests):
        self.log.append((self.name, "commands", time_s))


class SeenWithModes(Seen):
    def on_modes(self, time_s, modes):
        self.log.append((self.name, "modes", tuple(modes)))


def test_observers_fan_out_in_order_and_close_only_their_own():
    log = []
    observers = Observers([Seen(log, "a"), SeenWithCommands(log, "b")])
    observers.watch(SeenWithCommands(log, "watched"))
    assert observers.wants_commands
    observers.on_commands(0.5, [])
    observers.on_tick(0.5, [], [])
    observers.on_event(0.5, "", "clamp", "")
    observers.close()
    assert log == [
        ("b", "commands", 0.5), ("watched", "commands", 0.5),
        ("a", "tick", 0.5), ("b", "tick", 0.5), ("watched", "tick", 0.5),
        ("a", "event", "clamp"), ("b", "event", "clamp"), ("watched", "event", "clamp"),
        ("a", "close"), ("b", "close"),
    ]
    assert not Observers([Seen([], "a")]).wants_commands


def test_mode_observers_are_told_the_modes():
    log = []
    observers = Observers([Seen(log, "a"), SeenWithModes(log, "m")])
    assert observers.wants_modes and not observers.wants_commands
    observers.on_modes(1.0, [15, 12])
    assert log == [("m", "modes", (15, 12))]


# ---- records ---------------------------------------------------------------------


def test_records_open_close_and_write_the_result(tmp_path):
    out_dir = tmp_path / "run"
    records = RunRecords(out_dir, ["u0", "u1"], n_ticks=4)
    assert [t.path.name for t in records.tlogs] == ["u0.tlog", "u1.tlog"]
    states = [Unicycle("u0").state, Unicycle("u1").state]
    records.truth.on_tick(0.0, states, [False, True])
    records.close()
    records.close()  # closing twice changes nothing
    truth = load_truth(out_dir / "truth.npz")
    assert truth.names == ("u0", "u1") and np.array_equal(truth.failsafe, [[False, True]])
    result = BridgeResult(1.0, 0.5, 4, BridgeCounters(), {"u0": 0.0}, {"u0": 0}, [])
    path = records.write_result(result)
    assert path == out_dir / "bridge.json"
    assert json.loads(path.read_text())["counters"]["ignored"] == {r.value: 0 for r in Ignored}


@pytest.mark.parametrize("name", ["a/b", "a\\b", ".", ".."])
def test_record_names_are_not_paths(name):
    with pytest.raises(ValueError, match="paths"):
        check_record_names(["ok", name])


# ---- an autopilot's targets -----------------------------------------------------

# A made-up envelope whose limits are easy to check by hand.
ENVELOPE = Envelope(20.0, 25.0, 60.0, max_bank_rad=math.radians(45.0), max_climb_rate_mps=4.0)


def hosted(mode=Mode.GUIDED, altitude_m=100.0):
    vehicle = Unicycle("u0", airspeed_mps=40.0, altitude_m=altitude_m, envelope=ENVELOPE, physics_dt_s=0.05)
    return HostedSystem(0, vehicle, BridgeConfig(duration_s=1.0), resolve_rates_hz(20.0), mode)


def test_the_airspeed_target_slews_at_the_commanded_acceleration_within_the_limits():
    system = hosted()
    targets = system.autopilot.targets
    targets.guided_airspeed_mps, targets.guided_accel_mps2 = 50.0, 4.0
    commands = [system.autopilot.update(0.05 * k, 0.05, system.state) for k in range(60)]
    speeds = [c.airspeed_mps for c in commands]
    # each tick's command is the target at its start and the ramp it moves on at through it
    assert speeds[:3] == pytest.approx([40.0, 40.2, 40.4]) and speeds[-1] == 50.0
    assert [c.airspeed_rate_mps2 for c in commands[:3]] == pytest.approx([4.0, 4.0, 4.0])
    assert commands[-1].airspeed_rate_mps2 == 0.0  # reached: held
    system.params.set("AIRSPEED_MAX", 45.0)  # now beyond the limit: held at it
    assert system.autopilot.update(3.0, 0.05, system.state).airspeed_mps == 45.0


def test_do_change_speed_yields_to_a_guided_speed_and_leaving_guided_forgets_both():
    system = hosted()
    targets = system.autopilot.targets
    targets.new_airspeed_mps = 33.0
    assert system.autopilot.update(0.0, 0.05, system.state).airspeed_mps == 33.0
    targets.guided_airspeed_mps = 55.0  # calc_airspeed_errors tests the GUIDED_CHANGE_SPEED target first
    assert system.autopilot.update(0.05, 0.05, system.state).airspeed_mps == 55.0
    system.autopilot.enter(Mode.LOITER, system.state)
    assert system.autopilot.update(0.1, 0.05, system.state).airspeed_mps == 40.0  # AIRSPEED_CRUISE


def test_an_altitude_target_is_approached_at_its_rate():
    system = hosted()
    targets = system.autopilot.targets
    targets.guided_altitude_m, targets.guided_climb_mps = 110.0, 2.0
    altitudes = [system.autopilot.update(0.05 * k, 0.05, system.state).altitude_m for k in range(120)]
    assert altitudes[:2] == pytest.approx([100.1, 100.2]) and altitudes[-1] == 110.0
    system.autopilot.enter(Mode.CIRCLE, system.state)  # CIRCLE holds the altitude it was entered at
    assert system.autopilot.update(6.0, 0.05, system.state).altitude_m == system.state.altitude_m


def test_a_bank_request_is_shown_with_its_coordinated_turn_rate():
    request = hosted().autopilot.update(0.0, 0.05, hosted().state)
    assert request.bank_rad is not None and request.turn_rate_rps == 0.0  # the vehicle ignores it
    shown = display_request(request)
    assert shown.turn_rate_rps == pytest.approx(9.80665 * math.tan(request.bank_rad) / request.airspeed_mps)
    assert display_request(shown.__class__(40.0, 0.1, 100.0)).turn_rate_rps == 0.1  # a track rate as given


# ---- the socket wait -------------------------------------------------------------


def test_wait_readable():
    receiver = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        receiver.bind(("127.0.0.1", 0))
        receiver.setblocking(False)
        assert not wait_readable(receiver, 0.0)
        assert not wait_readable(receiver, -1.0, spin_s=0.01)
        start_s = time.monotonic()
        assert not wait_readable(receiver, 0.02, spin_s=0.005)
        assert time.monotonic() - start_s >= 0.02  # waited the whole timeout
        sender.sendto(b"x", receiver.getsockname())
        assert wait_readable(receiver, 5.0, spin_s=0.002)
        assert receiver.recv(16) == b"x"
    finally:
        receiver.close()
        sender.close()
