"""Leader loss over MAVLink: liveness (guidance/guide/liveness.py), the mission's keys, a
released aircraft commanded again, and end to end on missions/strict_tree_c172p.toml: a
mid-tree parent and then the flown root taken out of GUIDED by a ground station and put
back (docs/leader-loss.md)."""

import copy
import dataclasses
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest
from arduplane_fake import GUIDED, LOITER, RTL, FakeArduPlane, apm, fly, short_paper_mission
from ground_station import fly_with_ground_station
from mission_tables import BASE

from contract.wire import Mode
from guidance.guide import (
    ENGINE_OUT_DEFICIT_M,
    ENGINE_OUT_HOLD_S,
    ENGINE_OUT_SINK_MPS,
    ENGINE_OUT_THROTTLE_PCT,
    AircraftTelemetry,
    Liveness,
    Phase,
)
from guidance.mission import PARENT_TIMEOUT_S, MissionError
from sitl.mission import load_mission, parse_mission
from sitl.records import effective_distances, load_guidance_record, load_truth, member_tracks, relative_positions
from sitl.runs import summarize

from helpers import REPO_ROOT

MISSIONS = REPO_ROOT / "missions"
#: docs/formations.md: every strict formation holds each follower within 0.03 m of its
#: orbit in calm air, 0.3 m the test's bound; two aircraft each within it keep their
#: relative position within twice that.
SHAPE_M = 2 * 0.3


# --- liveness ------------------------------------------------------------------------------

class _Dialect:
    def is_commandable(self, mode: int) -> bool:
        return mode == GUIDED

    def mode_name(self, mode: int) -> str:
        return {GUIDED: "GUIDED", RTL: "RTL"}.get(mode, str(mode))


def _session(mode: int = GUIDED, commandable: bool = True, phase: Phase = Phase.COMMANDING):
    return SimpleNamespace(dialect=_Dialect(), mode=mode, commandable=commandable, phase=phase)


def _telemetry(throttle: float = 60.0, climb: float = 0.0, altitude_m: float = 300.0):
    t = AircraftTelemetry()
    t.vfr = SimpleNamespace(throttle=throttle, climb=climb)
    t.local = SimpleNamespace(z=-altitude_m, time_boot_ms=0)
    return t


def _heard(live: Liveness, name: str, time_s: float) -> None:
    live.heard(name, SimpleNamespace(time_boot_ms=int(round(time_s * 1000))), time_s)


def test_silence_beyond_the_timeout_loses_an_aircraft_and_fresh_telemetry_brings_it_back():
    live = Liveness(altitudes_m={"a": 300.0})
    session, telemetry = _session(), _telemetry()
    for k in range(21):
        _heard(live, "a", 0.1 * k)
        assert live.lost_reason("a", 0.1 * k, session, telemetry) is None
    last_s = 2.0
    assert live.lost_reason("a", last_s + PARENT_TIMEOUT_S, session, telemetry) is None  # at the timeout
    assert live.lost_reason("a", last_s + PARENT_TIMEOUT_S + 0.1, session, telemetry) == "no telemetry for 2 s"
    assert live.lost() == {"a"}
    # a repeat of an old sample (a replayed datagram) is not fresh telemetry
    live.heard("a", SimpleNamespace(time_boot_ms=2000), 4.2)
    assert live.lost_reason("a", 4.2, session, telemetry) is not None
    _heard(live, "a", 4.3)
    assert live.lost_reason("a", 4.3, session, telemetry) is None and live.lost() == set()


def test_an_aircraft_out_of_guided_is_lost_until_it_is_back():
    live = Liveness()
    telemetry = _telemetry()
    _heard(live, "a", 0.0)
    assert live.lost_reason("a", 0.0, _session(), telemetry) is None
    assert live.lost_reason("a", 0.1, _session(RTL, commandable=False), telemetry) == "switched to RTL"
    assert live.lost_reason("a", 0.2, _session(), telemetry) is None
    # back in GUIDED, but the guidance's request for it refused: someone else's
    released = _session(GUIDED, commandable=False, phase=Phase.RELEASED)
    assert live.lost_reason("a", 0.3, released, telemetry) == "in the commanded mode, not handed to the guidance"


def test_an_aircraft_never_alive_is_not_lost():
    live = Liveness()
    # still in its handshake, in LOITER and silent: nothing to lose yet
    assert live.lost_reason("a", 5.0, _session(RTL, commandable=False), _telemetry()) is None
    assert live.lost() == set()


def test_a_dead_engine_is_full_throttle_sinking_below_the_commanded_altitude_for_a_while():
    live = Liveness(altitudes_m={"a": 300.0})
    session = _session()
    low = 300.0 - ENGINE_OUT_DEFICIT_M - 1.0
    dead = _telemetry(ENGINE_OUT_THROTTLE_PCT, ENGINE_OUT_SINK_MPS - 0.5, low)
    t = 0.0
    for _ in range(int(round(ENGINE_OUT_HOLD_S / 0.1))):
        _heard(live, "a", t)
        assert live.lost_reason("a", t, session, dead) is None
        t += 0.1
    _heard(live, "a", t)
    assert live.lost_reason("a", t, session, dead) == "descending with a dead engine"
    # each condition alone is a healthy aircraft: climbing back at full throttle, sinking at
    # part throttle (a descent it was told to make), or sinking near its altitude
    for healthy in (_telemetry(100.0, 2.0, low), _telemetry(ENGINE_OUT_THROTTLE_PCT - 5.0, -3.0, low),
                    _telemetry(100.0, -3.0, 300.0 - ENGINE_OUT_DEFICIT_M + 1.0)):
        fresh = Liveness(altitudes_m={"a": 300.0})
        for k in range(40):
            _heard(fresh, "a", 0.1 * k)
            assert fresh.lost_reason("a", 0.1 * k, session, healthy) is None
    # the engine back: alive again at once
    t += 0.1
    _heard(live, "a", t)
    assert live.lost_reason("a", t, session, _telemetry()) is None


def test_the_timeout_must_be_positive():
    with pytest.raises(ValueError, match="parent_timeout_s must be a positive time"):
        Liveness(0.0)


# --- the mission's keys ---------------------------------------------------------------------

def _mission(mutate):
    data = copy.deepcopy(BASE)
    mutate(data)
    return parse_mission(data, "m.toml")


def test_parent_timeout_and_successor_are_read_and_default():
    plain = _mission(lambda d: None)
    assert plain.parent_timeout_s == PARENT_TIMEOUT_S and plain.successor is None
    m = _mission(lambda d: (d["mission"].update(parent_timeout_s=3.5), d["leader"].update(successor="w1")))
    assert m.parent_timeout_s == 3.5 and m.successor == "w1"


@pytest.mark.parametrize(("mutate", "key", "why"), [
    (lambda d: d["leader"].update(successor="w2"), "leader.successor",
     "expected the name of a vehicle whose parent is 'lead' (w1), got 'w2'"),
    (lambda d: d["leader"].update(successor="ghost"), "leader.successor", "got 'ghost'"),
    (lambda d: d["leader"].update(successor=3), "leader.successor", "expected a string, got an integer"),
    (lambda d: d["mission"].update(parent_timeout_s=0.0), "mission.parent_timeout_s", "expected"),
])
def test_a_bad_successor_or_timeout_is_refused_naming_the_key(mutate, key, why):
    with pytest.raises(MissionError) as info:
        _mission(mutate)
    assert info.value.path == "m.toml"
    assert any(k == key and why in w for k, w in info.value.problems), info.value.problems


def test_a_virtual_leader_takes_no_successor():
    def mutate(d):
        d["leader"].update(virtual=True, successor="w1")
        d["vehicles"] = [v for v in d["vehicles"] if v["name"] != "lead"]
        d["vehicles"][0]["parent"] = "lead"

    with pytest.raises(MissionError) as info:
        _mission(mutate)
    assert ("leader.successor", "a virtual leader is never lost, so it takes no successor") in info.value.problems


# --- a released aircraft, against the fake ArduPlane --------------------------------------

def test_the_guidance_asks_for_guided_even_from_an_aircraft_already_in_it(tmp_path):
    mission = short_paper_mission()
    fake = FakeArduPlane(mission)
    for aircraft in fake.aircraft.values():
        aircraft.mode = GUIDED
    fly(mission, fake, tmp_path)
    for sid in fake.aircraft:
        modes = [m for _, m in fake.sent("COMMAND_LONG", sid) if m.command == apm.MAV_CMD_DO_SET_MODE]
        # GUIDED at the start, then the mission's end mode (on_end's default, LOITER)
        assert [(int(m.param1), int(m.param2)) for m in modes] == [(apm.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, GUIDED),
                                                                  (apm.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, LOITER)]
        first_mode = min(k for k, m in fake.sent("COMMAND_LONG", sid) if m.command == apm.MAV_CMD_DO_SET_MODE)
        assert min(k for k, _ in fake.sent("SET_ATTITUDE_TARGET", sid)) > first_mode


def test_a_released_aircraft_back_in_guided_is_asked_for_it_and_commanded_again(tmp_path, capsys):
    mission = short_paper_mission(9.0)
    fake = FakeArduPlane(mission)
    fake.events[50] = lambda f: setattr(f.aircraft[2], "mode", RTL)  # seen at the 3 s heartbeat
    fake.events[110] = lambda f: setattr(f.aircraft[2], "mode", GUIDED)  # seen at 6 s
    client = fly(mission, fake, tmp_path)
    modes = [k for k, m in fake.sent("COMMAND_LONG", 2) if m.command == apm.MAV_CMD_DO_SET_MODE]
    # asked again, explicitly, when seen back; then switched to the end mode at the end (9 s)
    assert len(modes) == 3 and modes[1] == 120 and modes[2] == round(mission.duration_s * fake.hz)
    to_v1 = sorted(k for k, _ in fake.sent("SET_ATTITUDE_TARGET", 2))
    assert not [k for k in to_v1 if 60 <= k < 120]  # nothing while it was someone else's
    assert [k for k in to_v1 if k > 120]  # commanded again once the mode was answered
    released = client.result.released["v1"]
    assert released["mode"] == "RTL" and released["commanded_again_s"] == [pytest.approx(6.0)]
    err = capsys.readouterr().err
    assert "v1 lost (v0 -> -): switched to RTL" in err and "v2 reparented (v1 -> v0): parent v1 lost" in err
    assert "v1 returned" in err
    events = json.loads((tmp_path / "guidance.json").read_text())["events"]
    assert [(e["vehicle"], e["kind"]) for e in events][:3] == [("v1", "lost"), ("v2", "reparented"),
                                                              ("v1", "returned")]


def test_a_refused_hand_back_leaves_the_aircraft_released_and_the_run_going(tmp_path):
    mission = short_paper_mission(20.0)
    fake = FakeArduPlane(mission)
    fake.events[50] = lambda f: setattr(f.aircraft[2], "mode", RTL)

    def back(f):
        f.aircraft[2].mode = GUIDED
        f.refuse_guided.add(2)  # someone else holds it in GUIDED and will not hand it over

    fake.events[110] = back
    client = fly(mission, fake, tmp_path)
    assert client.result.error is None and client.result.ticks == fake.ticks
    assert not [k for k, _ in fake.sent("SET_ATTITUDE_TARGET", 2) if k >= 60]
    assert "commanded_again_s" not in client.result.released["v1"]
    assert [e["vehicle"] for e in client.result.events if e["kind"] == "returned"] == []  # still lost


# --- end to end: the strict tree on the bridge, a ground station switching modes ---------------

def _fly(tmp_path_factory, name: str, vehicle: str, lost_s: float, back_s: float, duration_s: float):
    mission = dataclasses.replace(load_mission(MISSIONS / "strict_tree_c172p.toml"), duration_s=duration_s)
    out = tmp_path_factory.mktemp(name)
    sid = mission.system_id(vehicle)
    _, guide = fly_with_ground_station(mission, out, [(lost_s, sid, Mode.RTL), (back_s, sid, Mode.GUIDED)])
    truth = load_truth(out / "truth.npz")
    tracks = member_tracks(mission, truth)
    distances = {n: d[0] for n in mission.tree.names
                 if (d := effective_distances(n, truth, tracks, load_guidance_record(out))) is not None}
    return SimpleNamespace(mission=mission, out=out, guide=guide, truth=truth, tracks=tracks, distances=distances,
                           summary=summarize(mission, out), lost_s=lost_s, back_s=back_s)


@pytest.fixture(scope="module")
def mid_tree_loss(tmp_path_factory):
    return _fly(tmp_path_factory, "mid_tree", "left", 120.0, 180.0, 300.0)


@pytest.fixture(scope="module")
def mid_tree_loss_to_the_end(tmp_path_factory):
    # left is switched to RTL at 120 s and never handed back (the switch back lies past the end)
    return _fly(tmp_path_factory, "mid_tree_to_the_end", "left", 120.0, 1e9, 200.0)


@pytest.fixture(scope="module")
def root_loss(tmp_path_factory):
    return _fly(tmp_path_factory, "root", "lead", 120.0, 150.0, 400.0)


def _events(run) -> list[tuple[str, str, str | None, str | None]]:
    return [(e["vehicle"], e["kind"], e["from_parent"], e["to_parent"]) for e in run.guide["events"]]


def _event_time(run, vehicle: str, kind: str) -> float:
    return next(e["time_s"] for e in run.guide["events"] if e["vehicle"] == vehicle and e["kind"] == kind)


def _rows(run, start_s: float, end_s: float) -> np.ndarray:
    t = run.truth.time_s
    return (t >= start_s) & (t <= end_s)


def _shape_change_m(run, names, before_s: float, start_s: float, end_s: float) -> float:
    """Largest change of any pair's relative position over [start_s, end_s] from before_s, m."""
    k = int(np.searchsorted(run.truth.time_s, before_s))
    rows = _rows(run, start_s, end_s)
    worst = 0.0
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            r = relative_positions(run.tracks[a], run.tracks[b])
            worst = max(worst, float(np.linalg.norm(r[rows] - r[k], axis=1).max()))
    return worst


def _converged_after(run, name: str, start_s: float) -> float | None:
    """Seconds after start_s from which name stays within the tolerance to the end."""
    t, d = run.truth.time_s, run.distances[name]
    outside = np.nonzero((t >= start_s) & ~(d < run.mission.tolerance_m))[0]
    if len(outside) == 0:
        return 0.0
    return None if outside[-1] + 1 >= len(t) else float(t[outside[-1] + 1] - start_s)


@pytest.mark.jsbsim
def test_a_mid_tree_parent_lost_gives_its_child_to_the_root_and_the_shape_holds(mid_tree_loss):
    run = mid_tree_loss
    lost_s = _event_time(run, "left", "lost")
    assert run.lost_s < lost_s <= run.lost_s + 1.0 + 0.1  # the next HEARTBEAT (1 Hz) says RTL
    assert _events(run)[:2] == [("left", "lost", "lead", None), ("left_outer", "reparented", "left", "lead")]
    # the remaining four keep their shape while left is away (Prop 5: the composed offset is exact)
    assert _shape_change_m(run, ["lead", "right", "right_inner", "left_outer"], lost_s - 1.0, lost_s,
                           run.back_s) < SHAPE_M
    # the re-parented follower never leaves its slot, and left is not commanded while away
    assert np.nanmax(run.distances["left_outer"][_rows(run, lost_s, run.back_s)]) < SHAPE_M
    with np.load(run.out / "guidance.npz") as g:
        n = list(g["names"]).index("left")
        away = (g["time_s"] > lost_s) & (g["time_s"] < run.back_s)
        assert np.isnan(g["commanded_bank_rad"][away, n]).all() and g["lost"][away, n].all()
        assert (g["effective_parent"][away, list(g["names"]).index("left_outer")] == 0).all()  # the root's column


@pytest.mark.jsbsim
def test_a_mid_tree_parent_back_rejoins_and_gets_its_child_back(mid_tree_loss):
    run = mid_tree_loss
    returned_s, rejoined_s = _event_time(run, "left", "returned"), _event_time(run, "left", "rejoined")
    assert run.back_s < returned_s <= run.back_s + 1.1
    assert ("left_outer", "reparented", "lead", "left") in _events(run)
    assert run.guide["released"]["left"]["commanded_again_s"] == [pytest.approx(returned_s, abs=0.2)]
    # left converges to its slot behind lead, and left_outer, handed back within the
    # tolerance, converges behind left again
    assert _converged_after(run, "left", returned_s) is not None
    assert _converged_after(run, "left_outer", rejoined_s) is not None
    assert np.nanmax(run.distances["left_outer"][_rows(run, rejoined_s, run.truth.time_s[-1])]) \
        < run.mission.tolerance_m
    final = {v.name: v.final_parent for v in run.summary.vehicles}
    assert final == {"lead": None, "left": "lead", "right": "lead", "left_outer": "left", "right_inner": "right"}
    assert run.summary.checks.converged


@pytest.mark.jsbsim
def test_a_lost_root_s_successor_flies_on_and_the_root_comes_back_to_lead(root_loss):
    run = root_loss
    lost_s = _event_time(run, "lead", "lost")
    assert _events(run)[:3] == [("lead", "lost", None, None), ("left", "succeeded", "lead", "(profile)"),
                                ("right", "reparented", "lead", "left")]
    # the four carry on in the same shape behind the continued profile
    assert _shape_change_m(run, ["left", "right", "left_outer", "right_inner"], lost_s - 1.0, lost_s,
                           run.back_s) < SHAPE_M
    for name in ("left", "right", "left_outer", "right_inner"):
        assert np.nanmax(run.distances[name][_rows(run, lost_s, run.back_s)]) < SHAPE_M, name
    # back in GUIDED, the root follows the profile from where it is, rejoins, takes its children back
    rejoined_s = _event_time(run, "lead", "rejoined")
    assert {("left", "reparented", "(profile)", "lead"), ("right", "reparented", "left", "lead")} <= set(_events(run))
    for name in ("left", "right", "left_outer", "right_inner"):
        assert _converged_after(run, name, rejoined_s) is not None, name
    assert _converged_after(run, "lead", _event_time(run, "lead", "returned")) is not None
    final = {v.name: v.final_parent for v in run.summary.vehicles}
    assert final == {"lead": "(profile)", "left": "lead", "right": "lead", "left_outer": "left",
                     "right_inner": "right"}
    assert run.summary.checks.converged and math.isfinite(run.summary.vehicles[0].formation_error_final_m)


@pytest.mark.jsbsim
def test_a_follower_re_parented_to_the_end_is_summarised_against_the_tree_then(mid_tree_loss_to_the_end):
    run = mid_tree_loss_to_the_end
    outer = next(v for v in run.summary.vehicles if v.name == "left_outer")
    assert outer.final_parent == "lead"
    # every sample, the last included, is measured against the parent and the composed
    # offset in force then: the last is in its slot behind lead, where it flew since 120 s
    # (left, its mission parent, is far away flying home)
    assert run.distances["left_outer"][-1] < SHAPE_M
    assert outer.formation_error_final_m < SHAPE_M
    assert outer.convergence_time_s is not None
    with np.load(run.out / "guidance.npz") as g:
        assert g["effective_parent"][-1, list(g["names"]).index("left_outer")] == 0  # the root's column
