"""Faults (sitl/bridge/faults.py, docs/links-and-faults.md): their text and checks, and each
kind end to end on a bridge of two unicycles flown by a scripted client that steers both
every tick: what the client hears, what the bridge flies, the events it records."""

import math

import numpy as np
import pytest
from scripted import GUIDED, LOITER, RTL, fly_scripted, roll_target, set_mode

from aircraft import DEFAULT_GLIDE_RATIO, Unicycle
from contract import Fault, FaultKind, envelope_for, fault_problems, parse_fault, parse_mute
from contract.wire import LOCKSTEP_COMPONENT_ID, LOCKSTEP_SYSTEM_ID
from sitl.bridge import Bridge, BridgeConfig, FaultSchedule
from sitl.records import load_truth

C172 = envelope_for("c172p")
HZ = 20.0
TICK_S = 1.0 / HZ
START_S, END_S = 1.0, 2.0


def fleet():
    return [Unicycle(f"u{i}", -40.0 * i, 25.0 * i, 0.1, 40.0, 300.0, C172, 1 / 120) for i in range(2)]


def config(faults, tmp_path=None, duration_s=3.0):
    return BridgeConfig(duration_s=duration_s, guidance_hz=HZ, telemetry_hz=HZ, bind_port=0, startup_timeout_s=10.0,
                        lockstep_timeout_s=10.0, start_modes=("GUIDED", "GUIDED"), failsafe_timeout_s=3.0,
                        out_dir=tmp_path, faults=tuple(faults))


def steer(time_s, view):
    """A roll for each aircraft every tick; GUIDED is selected first, since only the peer
    that selected it steers (sitl/bridge/control.py)."""
    selected = [set_mode(s, GUIDED) for s in (1, 2)] if time_s == 0.0 else []
    return selected + [roll_target(s, 0.2 * math.sin(0.5 * time_s)) for s in (1, 2)]


def heard_by_tick(client, kind, system_id):
    """Tick times (s) of the bursts in which the client heard ``kind`` from ``system_id``: a
    message heard after the lockstep TIMESYNC of tick k - 1 is of the burst of tick k."""
    tick, times = 0, []
    for m in client.messages:
        if (m.get_srcSystem(), m.get_srcComponent()) == (LOCKSTEP_SYSTEM_ID, LOCKSTEP_COMPONENT_ID):
            tick += 1
        elif m.get_type() == kind and m.get_srcSystem() == system_id:
            times.append(round(tick * TICK_S, 6))
    return times


def window(times):
    return [t for t in times if START_S - 1e-9 <= t < END_S - 1e-9]


def events(result, vehicle):
    return [(e.time_s, e.kind, e.text) for e in result.events if e.vehicle == vehicle]


# ---- text and checks ---------------------------------------------------------------


def test_fault_text_reads_as_the_command_line_writes_it():
    assert parse_fault("wing:link_lost@60-70") == Fault("wing", FaultKind.LINK_LOST, 60.0, 70.0)
    assert parse_fault("a:b:engine_out@5") == Fault("a:b", FaultKind.ENGINE_OUT, 5.0)
    fault = parse_fault("wing:mode_change=LOITER@1.5-2")
    assert (fault.mode, fault.shown) == ("LOITER", "wing:mode_change=LOITER@1.5-2")
    assert parse_fault("wing:mode_change@1").mode == "RTL"  # the default
    assert parse_mute("wing@60-70") == Fault("wing", FaultKind.COMMANDS_LOST, 60.0, 70.0)


@pytest.mark.parametrize("text", ["wing", "wing:link_lost", "wing:gone@1-2", "wing:link_lost@x", ":link_lost@1",
                                  "wing:link_lost@2-1", "wing:link_lost@-1-2", "wing:telemetry_lost=RTL@1-2",
                                  "wing:mode_change=AUTO@1-2", "wing:link_lost@1-nan"])
def test_bad_fault_text_is_refused_with_what_was_expected(text):
    with pytest.raises(ValueError, match="expected"):
        parse_fault(text)


@pytest.mark.parametrize("text", ["wing", "wing@5", "@1-2"])
def test_bad_mute_text_is_refused(text):
    with pytest.raises(ValueError, match="expected"):
        parse_mute(text)


def test_faults_are_checked_against_the_fleet_and_the_run():
    faults = [Fault("ghost", FaultKind.LINK_LOST, 1.0, 2.0), Fault("u0", FaultKind.LINK_LOST, 20.0),
              Fault("u0", FaultKind.ENGINE_OUT, 1.0, 12.0), Fault("u1", FaultKind.LINK_LOST, 1.0, 3.0),
              Fault("u1", FaultKind.LINK_LOST, 2.0, 4.0), Fault("u1", FaultKind.COMMANDS_LOST, 2.0, 4.0)]
    problems = fault_problems(faults, ["u0", "u1"], 10.0)
    assert [(k, key) for k, key, _ in problems] == [(0, "vehicle"), (1, "start_s"), (2, "end_s"), (4, "start_s")]
    assert "overlaps fault 3" in problems[-1][2]
    with pytest.raises(ValueError, match="not hosted: ghost"):
        FaultSchedule(faults[:1], ["u0"])


def test_a_fault_holds_from_its_start_up_to_its_end():
    fault = Fault("u0", FaultKind.LINK_LOST, 1.0, 2.0)
    assert [fault.active(t) for t in (0.95, 1.0, 1.95, 2.0)] == [False, True, True, False]
    assert Fault("u0", FaultKind.LINK_LOST, 1.0).active(1e9)


# ---- end to end --------------------------------------------------------------------


@pytest.mark.sitl
def test_link_lost_silences_the_aircraft_and_its_commands_are_not_flown():
    result, client = fly_scripted(fleet(), config([Fault("u1", FaultKind.LINK_LOST, START_S, END_S)]), steer)
    assert window(heard_by_tick(client, "LOCAL_POSITION_NED", 2)) == []
    assert len(window(heard_by_tick(client, "LOCAL_POSITION_NED", 1))) == 20  # the other aircraft is heard
    assert len(heard_by_tick(client, "LOCAL_POSITION_NED", 2)) == 60 - 20 + 1  # and u1 outside it (+ the end)
    blocked = result.counters.link.by_vehicle["u1"]
    assert blocked["uplink"]["blocked"] == 20  # one roll target a tick for 1 s
    assert blocked["downlink"]["blocked"] > 0 and result.counters.link.by_vehicle["u0"]["uplink"]["blocked"] == 0
    assert result.counters.attitude_targets_flown == 2 * 60 - 20
    assert events(result, "u1")[:2] == [(1.0, "fault_start", "link_lost until 2 s"),
                                        (2.0, "fault_end", "link_lost ends")]


@pytest.mark.sitl
def test_telemetry_lost_silences_the_aircraft_but_its_commands_are_flown():
    result, client = fly_scripted(fleet(), config([Fault("u1", FaultKind.TELEMETRY_LOST, START_S, END_S)]), steer)
    assert window(heard_by_tick(client, "ATTITUDE", 2)) == []
    assert len(window(heard_by_tick(client, "ATTITUDE", 1))) == 20
    assert result.counters.attitude_targets_flown == 2 * 60
    assert result.counters.link.by_vehicle["u1"]["uplink"]["blocked"] == 0


@pytest.mark.sitl
def test_commands_lost_keeps_the_telemetry_and_drops_the_commands(tmp_path):
    result, client = fly_scripted(fleet(), config([Fault("u1", FaultKind.COMMANDS_LOST, START_S, END_S)], tmp_path),
                                  steer)
    assert len(window(heard_by_tick(client, "LOCAL_POSITION_NED", 2))) == 20
    assert result.counters.attitude_targets_received == 2 * 60 - 20
    assert result.counters.link.by_vehicle["u1"]["uplink"]["blocked"] == 20
    truth = load_truth(tmp_path / "truth.npz")
    rows = (truth.time_s > START_S + 0.2) & (truth.time_s < END_S)
    # its forced roll outlives the last target by GUIDED_TIMEOUT (3 s here), so it holds the last roll flown
    assert np.ptp(truth.flown_bank_rad[rows, 1]) < 1e-9 < np.ptp(truth.flown_bank_rad[rows, 0])


@pytest.mark.sitl
@pytest.mark.parametrize(("mode", "number"), [("RTL", RTL), ("LOITER", LOITER)])
def test_a_mode_change_shows_in_the_heartbeat_and_is_handed_back_to_guided(mode, number):
    fault = Fault("u1", FaultKind.MODE_CHANGE, START_S, END_S, mode)
    result, client = fly_scripted(fleet(), config([fault]), steer)
    modes = {}
    tick = 0
    for m in client.messages:
        if (m.get_srcSystem(), m.get_srcComponent()) == (LOCKSTEP_SYSTEM_ID, LOCKSTEP_COMPONENT_ID):
            tick += 1
        elif m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 2:
            modes.setdefault(round(tick * TICK_S, 6), m.custom_mode)
    # a HEARTBEAT at once in the burst of the tick the mode changed at (the 1 Hz one besides)
    assert modes[START_S] == number and modes[END_S] == GUIDED and modes[0.0] == GUIDED
    kinds = [(t, k, text) for t, k, text in events(result, "u1") if k in ("mode", "fault_start", "fault_end")]
    assert kinds == [(1.0, "fault_start", "mode_change until 2 s"),
                     (1.0, "mode", f"mode GUIDED -> {mode}"), (2.0, "fault_end", "mode_change ends"),
                     (2.0, "mode", f"mode {mode} -> GUIDED")]
    assert result.counters.mode_changes == 2
    assert result.counters.attitude_targets_flown == 2 * 60 - 20  # out of GUIDED, the targets are not flown


class EngineWatch(Unicycle):
    """A unicycle that records what its engine is told."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.engine_calls = []

    def set_engine_failed(self, failed: bool) -> None:
        self.engine_calls.append(failed)


@pytest.mark.sitl
def test_engine_out_fails_the_engine_at_the_start_and_restores_it_at_the_end():
    vehicles = [EngineWatch(f"u{i}", -40.0 * i, 25.0 * i, 0.1, 40.0, 300.0, C172, 1 / 120) for i in range(2)]
    result, _ = fly_scripted(vehicles, config([Fault("u1", FaultKind.ENGINE_OUT, START_S, END_S)]), steer)
    assert vehicles[1].engine_calls == [True, False] and vehicles[0].engine_calls == []
    assert [e[:2] for e in events(result, "u1")] == [(1.0, "fault_start"), (2.0, "fault_end")]


@pytest.mark.sitl
def test_engine_out_brings_a_unicycle_down(tmp_path):
    fly_scripted(fleet(), config([Fault("u1", FaultKind.ENGINE_OUT, START_S)], tmp_path), steer)
    truth = load_truth(tmp_path / "truth.npz")
    gliding = truth.time_s >= START_S
    # a unicycle with a dead engine sinks at airspeed / DEFAULT_GLIDE_RATIO from the fault on
    sink_mps = truth.airspeed_mps[gliding, 1] / DEFAULT_GLIDE_RATIO
    expected_m = 300.0 - sink_mps * (truth.time_s[gliding] - START_S)
    assert np.allclose(truth.altitude_m[gliding, 1], expected_m, atol=1e-9)
    # row k is the state at t_k, recorded before the tick's faults act: the flag shows from the next row
    failed = truth.time_s > START_S + 1e-9
    assert truth.engine_failed[failed, 1].all() and not truth.engine_failed[~failed, 1].any()
    assert np.all(truth.altitude_m[:, 0] == 300.0) and not truth.engine_failed[:, 0].any()


def test_a_bridge_refuses_faults_of_vehicles_it_does_not_host():
    with pytest.raises(ValueError, match="not hosted: ghost"):
        Bridge(fleet(), config([Fault("ghost", FaultKind.LINK_LOST, 1.0)]))
