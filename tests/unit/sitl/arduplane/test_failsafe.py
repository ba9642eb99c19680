"""Failsafe: when a vehicle flies on its own (no forced attitude in effect: GUIDED after
GUIDED_TIMEOUT, or any other mode), how that is accounted in bridge.json and truth.npz,
and what it flies then."""

import numpy as np
import pytest
from scripted import GUIDED, LOITER, fly_scripted, roll_target, set_mode

from aircraft import Unicycle
from contract import UNBOUNDED_UNICYCLE, envelope_for
from contract.wire import Mode, mavlink
from sitl.arduplane import Change, FailsafeMonitor
from sitl.bridge import BridgeConfig
from sitl.records import load_truth

C172 = envelope_for("c172p")


def test_monitor_counts_passages_and_time():
    monitor = FailsafeMonitor([True, True, True])
    assert monitor.active == [True, True, True] and monitor.all_active()
    assert monitor.update([True, True, False]) == []  # the first commands end no failsafe worth telling
    assert monitor.active == [False, False, True] and not monitor.all_active()
    monitor.advanced(0.05)
    assert monitor.seconds == [0.0, 0.0, 0.05]
    assert monitor.update([False, True, False]) == [(0, Change.ENTERED)]
    assert monitor.update([False, True, False]) == []  # entered once
    assert monitor.update([True, True, True]) == [(0, Change.CLEARED)]
    assert monitor.entries == [1, 0, 0]
    assert [c.value for c in Change] == ["failsafe", "failsafe_cleared"]  # the event kinds


@pytest.fixture(scope="module")
def gap_flight(tmp_path_factory):
    """'gap' gets attitude targets before t = 2 s and from t = 5 s; 'steady' always; 'away'
    always, but is switched to LOITER at t = 3 s by another request (all three start in
    LOITER and are switched to GUIDED at once); 'silent' (no bank limit) starts in GUIDED
    and is never commanded."""
    out_dir = tmp_path_factory.mktemp("failsafe")
    vehicles = [
        Unicycle("gap", 0.0, 0.0, 0.0, 40.0, 300.0, C172, 1 / 120),
        Unicycle("steady", 0.0, 2000.0, 0.0, 40.0, 300.0, C172, 1 / 120),
        Unicycle("away", 0.0, 4000.0, 0.0, 40.0, 300.0, C172, 1 / 120),
        Unicycle("silent", 0.0, 6000.0, 0.0, 3.0, 50.0, UNBOUNDED_UNICYCLE, 0.01),
    ]

    def script(time_s, view):
        messages = [set_mode(1, GUIDED), set_mode(2, GUIDED), set_mode(3, GUIDED)] if view.tick == 1 else []
        if abs(time_s - 3.0) < 1e-9:
            messages.append(set_mode(3, LOITER))
        messages += [roll_target(2, 0.1), roll_target(3, 0.1)]
        if time_s < 2.0 - 1e-9 or time_s >= 5.0 - 1e-9:
            messages.append(roll_target(1, -0.1))
        return messages

    config = BridgeConfig(duration_s=7.0, bind_port=0, out_dir=out_dir, failsafe_timeout_s=1.0,
                          startup_timeout_s=10.0, lockstep_timeout_s=10.0,
                          start_modes=("LOITER", "LOITER", "LOITER", "GUIDED"))
    result, client = fly_scripted(vehicles, config, script)
    return result, client, load_truth(out_dir / "truth.npz")


@pytest.mark.sitl
def test_failsafe_starts_after_guided_timeout_and_ends_with_the_next_target(gap_flight):
    result, _, truth = gap_flight
    t = truth.time_s
    # row k shows the flags set at tick k - 1: the last target at 1.95 s timed out at 2.95 s,
    # and the next came at 5.0 s
    gap = (t > 2.95 + 1e-9) & (t < 5.0 + 1e-9)
    assert np.array_equal(truth.failsafe[:, 0], gap)
    assert result.failsafe_s["gap"] == pytest.approx(5.0 - 2.95)
    assert not truth.failsafe[:, 1].any() and result.failsafe_s["steady"] == 0.0
    # out of GUIDED at once: ArduPlane ignores attitude targets in LOITER
    assert np.array_equal(truth.failsafe[:, 2], t > 3.0 + 1e-9)
    assert result.failsafe_s["away"] == pytest.approx(7.0 - 3.0)
    # in GUIDED and never commanded: on its own once GUIDED_TIMEOUT (1 s) from the start has passed
    assert np.array_equal(truth.failsafe[:, 3], t > 1.0 + 1e-9)
    assert result.failsafe_s["silent"] == pytest.approx(7.0 - 1.0)
    assert result.failsafe_entries == {"gap": 1, "steady": 0, "away": 1, "silent": 1}
    assert result.counters.ignored["not_guided"] == round((7.0 - 3.0) * 20)  # from the tick of the switch on


@pytest.mark.sitl
def test_guided_navigation_takes_over_about_the_guided_point(gap_flight):
    _, _, truth = gap_flight
    t = truth.time_s
    alone = (t > 3.0) & (t < 5.0)
    assert not np.any(truth.flown_bank_rad[alone, 0] == truth.flown_bank_rad[10, 0])  # not the forced roll
    assert np.all(truth.mode[1:, 0] == Mode.GUIDED)
    assert np.all(truth.mode[t > 3.0 + 1e-9, 2] == Mode.LOITER)
    assert np.all(truth.flown_airspeed_mps[:, 3] == 3.0)  # AIRSPEED_CRUISE: the trim airspeed
    # the loiter is a right turn (WP_LOITER_RAD > 0), the forced roll was to the left
    assert np.all(truth.flown_bank_rad[(t > 3.5) & (t < 5.0), 0] > 0)


@pytest.mark.sitl
def test_failsafe_is_told_as_events_not_statustext(gap_flight):
    result, client, _ = gap_flight
    kinds = [(round(e.time_s, 2), e.vehicle, e.kind) for e in result.events if e.kind.startswith("failsafe")]
    assert kinds == [(1.0, "silent", "failsafe"), (2.95, "gap", "failsafe"), (3.0, "away", "failsafe"),
                     (5.0, "gap", "failsafe_cleared")]
    # ArduPlane says nothing when a forced attitude times out
    assert [m.text for m in client.of("STATUSTEXT", 1)] == ["mission end"]
    assert {m.system_status for m in client.of("HEARTBEAT", 1)} == {mavlink.MAV_STATE_ACTIVE}  # throughout
